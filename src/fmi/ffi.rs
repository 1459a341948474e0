//! What both C ABI layers share: the panic guard, the instance lookup, pointer-to-slice checks
//! and the registry of live FMU-state handles. Every function here relies on the safety
//! contract of the calling layer's module (FMI 2.0.4 2.1, FMI 3.0 2.2): pointers are NULL or
//! valid for what their length arguments say, handles are NULL or ours and alive.

use super::instance::{Instance, SavedState};
use super::status::{function, Standard, Status, ERROR, OK};
use std::cell::{Cell, RefCell};
use std::collections::BTreeSet;
use std::ffi::{c_char, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;
use std::sync::Mutex;

thread_local! {
    /// Set while one of our functions runs on this thread, so that our panic hook stays silent
    /// (the guard logs the message through the importer's logger instead of stderr).
    static INSIDE_FMU: Cell<bool> = const { Cell::new(false) };
    static LAST_PANIC: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Installs, once, a panic hook that records our panics instead of printing them, and hands any
/// other panic to the hook that was there before.
pub fn install_panic_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if INSIDE_FMU.with(Cell::get) {
                LAST_PANIC.with(|p| *p.borrow_mut() = info.to_string());
            } else {
                previous(info);
            }
        }));
    });
}

/// Runs `body` with panics caught; `None` if it panicked (the message is in LAST_PANIC).
#[inline(always)]
pub fn guarded<R>(body: impl FnOnce() -> R) -> Option<R> {
    let outer = INSIDE_FMU.with(|f| f.replace(true));
    let result = catch_unwind(AssertUnwindSafe(body)).ok();
    INSIDE_FMU.with(|f| f.set(outer));
    result
}

/// The instance behind `c`, or `None` for NULL or a pointer that is not one of ours.
///
/// # Safety
/// `c` must be NULL or a pointer returned by `fmi2Instantiate` or `fmi3Instantiate*` and not
/// yet freed.
pub unsafe fn instance<'a>(c: *mut c_void) -> Option<&'a mut Instance> {
    if c.is_null() {
        return None;
    }
    // SAFETY: per this function's contract, a non-NULL `c` came from Box::into_raw in
    // an instantiate function and is still alive; the importer does not call one instance concurrently.
    let instance = unsafe { &mut *(c as *mut Instance) };
    instance.is_valid().then_some(instance)
}

/// Calls `body` on the instance behind `c` with panics caught; an instance of the other
/// standard is refused (each has its own state machine).
///
/// Inlined into every export, with the rare answers (wrong standard, a caught panic) out of
/// line, so that a call costs its checks and nothing more (BENCHMARKS.md, row 2).
///
/// # Safety
/// `c` must be NULL or a live instance of ours (the FMI contract).
#[inline(always)]
pub unsafe fn with_instance(
    standard: Standard,
    c: *mut c_void,
    function: &str,
    body: impl FnOnce(&mut Instance) -> Status,
) -> Status {
    // SAFETY: per this function's contract, `c` is NULL or a live instance of ours.
    let Some(instance) = (unsafe { instance(c) }) else {
        return ERROR;
    };
    if instance.standard() != standard {
        return other_standard(instance, standard, function);
    }
    let raw: *mut Instance = instance;
    instance.trace(|| format!("{function} called"));
    match guarded(|| body(instance)) {
        Some(status) => status,
        // SAFETY: `raw` is the live instance borrowed by `body`, which has ended.
        None => caught_panic(unsafe { &mut *raw }, function),
    }
}

/// The answer to a function of one standard called with an instance of the other.
#[cold]
#[inline(never)]
fn other_standard(instance: &mut Instance, standard: Standard, function: &str) -> Status {
    let why = format!(
        "an {} function called with an instance created by {}'s instantiate function",
        standard.name(),
        instance.standard().name()
    );
    instance.fail(function, &why)
}

/// The answer to a call whose body panicked: the panic's message, through the logger.
#[cold]
#[inline(never)]
fn caught_panic(instance: &mut Instance, function: &str) -> Status {
    let message = LAST_PANIC.with(|p| std::mem::take(&mut *p.borrow_mut()));
    instance.fail(
        function,
        &format!("internal error (please report): {message}"),
    )
}

/// `fmi2FreeInstance` and `fmi3FreeInstance`: NULL and foreign pointers are ignored.
///
/// # Safety
/// `c` must be NULL or a live instance of ours, freed once.
pub unsafe fn free_instance(c: *mut c_void) {
    // SAFETY: the FMI contract: `c` is NULL or a live instance of ours.
    if unsafe { instance(c) }.is_none() {
        return; // NULL is ignored, as the standard says
    }
    // SAFETY: `c` came from Box::into_raw in an instantiate function; the importer frees it once.
    let instance = unsafe { Box::from_raw(c as *mut Instance) };
    let _ = guarded(move || drop(instance));
}

/// A slice of `n` elements at `p`; `None` when `p` is NULL and `n > 0`.
///
/// # Safety
/// A non-NULL `p` must point to `n` valid elements for the returned lifetime.
pub unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: per this function's contract.
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// # Safety
/// As [`slice()`], for writing.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: per this function's contract.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

pub fn null_argument(instance: &mut Instance, function: &str, what: &str) -> Status {
    instance.fail(function, &format!("{what} is NULL"))
}

/// # Safety
/// `s` must be NULL or a NUL-terminated string.
pub unsafe fn string<'a>(s: *const c_char) -> Option<std::borrow::Cow<'a, str>> {
    // SAFETY: per this function's contract.
    (!s.is_null()).then(|| unsafe { CStr::from_ptr(s) }.to_string_lossy())
}

/// The addresses of the FMU states we have handed out and not yet freed: a handle is looked up
/// here before it is dereferenced, so a foreign, stale or made-up pointer is refused instead of
/// read. (States are taken rarely, so one lock per state call costs nothing that matters.)
static LIVE_STATES: Mutex<BTreeSet<usize>> = Mutex::new(BTreeSet::new());

fn live_states() -> std::sync::MutexGuard<'static, BTreeSet<usize>> {
    LIVE_STATES
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Hands out a state: registered, then returned as an opaque handle.
pub fn into_handle(saved: Box<SavedState>) -> *mut c_void {
    let handle = Box::into_raw(saved);
    live_states().insert(handle as usize);
    handle as *mut c_void
}

/// Takes a state back (for freeing or reuse); `None` if the handle is not a live state of ours.
pub fn from_handle(handle: *mut c_void) -> Option<Box<SavedState>> {
    if !live_states().remove(&(handle as usize)) {
        return None;
    }
    // SAFETY: the address was registered by `into_handle` from Box::into_raw and removed from the
    // registry just now, so it is live and this is its only owner.
    Some(unsafe { Box::from_raw(handle as *mut SavedState) })
}

/// The saved state behind a handle, or `None` for NULL or anything that is not a live state of
/// ours.
pub fn saved_state<'a>(handle: *mut c_void) -> Option<&'a SavedState> {
    if !live_states().contains(&(handle as usize)) {
        return None;
    }
    // SAFETY: registered by `into_handle`, so a live SavedState; the importer does not free a
    // state while it passes it to another call (FMI 2.0, 2.1.8).
    let saved = unsafe { &*(handle as *const SavedState) };
    saved.is_valid().then_some(saved)
}

// The FMU-state functions of both standards, written once: `standard` names the function and
// its FMU-state argument in messages; the layers pass their handles and buffers on unchanged.

/// `fmi2GetFMUstate` and `fmi3GetFMUState`: the instance's state into `*state`, reusing the
/// state already there if it is not NULL (both standards let an importer pass one back).
///
/// # Safety
/// `c` is NULL or a live instance of ours; `state` is NULL or points to a handle that is NULL or
/// one this FMU returned.
pub unsafe fn get_fmu_state(standard: Standard, c: *mut c_void, state: *mut *mut c_void) -> Status {
    let (f, argument) = (
        function::GET_FMU_STATE.name(standard),
        standard.fmu_state_argument(),
    );
    let body = |i: &mut Instance| {
        if state.is_null() {
            return null_argument(i, f, argument);
        }
        // SAFETY: checked non-NULL; the importer passes a pointer to its state handle, which
        // is NULL or a state we returned before (the standard lets us reuse it).
        let current = unsafe { *state };
        let mut slot = None;
        if !current.is_null() {
            slot = from_handle(current);
            if slot.is_none() {
                let why = format!("*{argument} is neither NULL nor a live state of this FMU");
                return i.fail(f, &why);
            }
        }
        let status = i.get_fmu_state(&mut slot);
        // SAFETY: checked non-NULL above.
        unsafe { *state = slot.map_or(ptr::null_mut(), into_handle) };
        status
    };
    // SAFETY: passed on from this function's contract.
    unsafe { with_instance(standard, c, f, body) }
}

/// Calls `body` with the instance behind `c` and the live state behind `state`, which `f` refuses
/// if it is NULL or not a state of ours.
///
/// # Safety
/// `c` is NULL or a live instance of ours.
unsafe fn with_live_state(
    standard: Standard,
    c: *mut c_void,
    f: &str,
    state: *mut c_void,
    body: impl FnOnce(&mut Instance, &SavedState) -> Status,
) -> Status {
    let body = |i: &mut Instance| match saved_state(state) {
        Some(saved) => body(i, saved),
        None => {
            let argument = standard.fmu_state_argument();
            i.fail(f, &format!("{argument} is NULL or not a state of this FMU"))
        }
    };
    // SAFETY: passed on from this function's contract.
    unsafe { with_instance(standard, c, f, body) }
}

/// `fmi2SetFMUstate` and `fmi3SetFMUState`.
///
/// # Safety
/// `c` is NULL or a live instance of ours (`state` is checked against the live states).
pub unsafe fn set_fmu_state(standard: Standard, c: *mut c_void, state: *mut c_void) -> Status {
    let f = function::SET_FMU_STATE.name(standard);
    // SAFETY: passed on from this function's contract.
    unsafe { with_live_state(standard, c, f, state, |i, saved| i.set_fmu_state(saved)) }
}

/// `fmi2FreeFMUstate` and `fmi3FreeFMUState`: `*state` freed and set to NULL; NULL is ignored.
///
/// # Safety
/// `c` is NULL or a live instance of ours; `state` is NULL or points to a handle.
pub unsafe fn free_fmu_state(
    standard: Standard,
    c: *mut c_void,
    state: *mut *mut c_void,
) -> Status {
    let f = function::FREE_FMU_STATE.name(standard);
    let body = |i: &mut Instance| {
        // SAFETY: per this function's contract, `state` is NULL or points to a handle.
        if state.is_null() || unsafe { (*state).is_null() } {
            return OK; // freeing nothing is ignored, as the standard says
        }
        // SAFETY: checked non-NULL above.
        if from_handle(unsafe { *state }).is_none() {
            let argument = standard.fmu_state_argument();
            let why = format!("*{argument} is not a live state of this FMU (or was freed already)");
            return i.fail(f, &why);
        }
        // SAFETY: checked non-NULL above.
        unsafe { *state = ptr::null_mut() };
        OK
    };
    // SAFETY: passed on from this function's contract.
    unsafe { with_instance(standard, c, f, body) }
}

/// `fmi2SerializedFMUstateSize` and `fmi3SerializedFMUStateSize`.
///
/// # Safety
/// `c` is NULL or a live instance of ours; `size` is NULL or points to one writable `size_t`.
pub unsafe fn serialized_fmu_state_size(
    standard: Standard,
    c: *mut c_void,
    state: *mut c_void,
    size: *mut usize,
) -> Status {
    let f = function::SERIALIZED_FMU_STATE_SIZE.name(standard);
    let body = |i: &mut Instance, saved: &SavedState| {
        if size.is_null() {
            return null_argument(i, f, "size");
        }
        // SAFETY: checked non-NULL; per this function's contract, one writable size_t.
        unsafe { *size = saved.serialized_size() };
        OK
    };
    // SAFETY: passed on from this function's contract.
    unsafe { with_live_state(standard, c, f, state, body) }
}

/// `fmi2SerializeFMUstate` and `fmi3SerializeFMUState`: the state's bytes into the first of
/// the `size` bytes at `buffer`.
///
/// # Safety
/// `c` is NULL or a live instance of ours; `buffer` is NULL or holds `size` writable bytes.
pub unsafe fn serialize_fmu_state(
    standard: Standard,
    c: *mut c_void,
    state: *mut c_void,
    buffer: *mut u8,
    size: usize,
) -> Status {
    let f = function::SERIALIZE_FMU_STATE.name(standard);
    let body = |i: &mut Instance, saved: &SavedState| {
        let bytes = saved.to_bytes();
        if size < bytes.len() {
            let needs = function::SERIALIZED_FMU_STATE_SIZE.name(standard);
            let why = format!(
                "size = {size} is too small: the state needs {} bytes ({needs})",
                bytes.len()
            );
            return i.fail(f, &why);
        }
        // SAFETY: per this function's contract, `buffer` holds `size` bytes.
        let Some(out) = (unsafe { slice_mut(buffer, size) }) else {
            return null_argument(i, f, "serializedState");
        };
        out[..bytes.len()].copy_from_slice(&bytes);
        OK
    };
    // SAFETY: passed on from this function's contract.
    unsafe { with_live_state(standard, c, f, state, body) }
}

/// `fmi2DeSerializeFMUstate` and `fmi3DeserializeFMUState`: a new state from the `size` bytes
/// at `bytes`, into `*state`.
///
/// # Safety
/// `c` is NULL or a live instance of ours; `bytes` is NULL or holds `size` bytes; `state` is
/// NULL or points to one writable handle.
pub unsafe fn deserialize_fmu_state(
    standard: Standard,
    c: *mut c_void,
    bytes: *const u8,
    size: usize,
    state: *mut *mut c_void,
) -> Status {
    let f = function::DESERIALIZE_FMU_STATE.name(standard);
    let body = |i: &mut Instance| {
        // SAFETY: per this function's contract, `bytes` holds `size` bytes.
        let Some(bytes) = (unsafe { slice(bytes, size) }) else {
            return null_argument(i, f, "serializedState");
        };
        if state.is_null() {
            return null_argument(i, f, standard.fmu_state_argument());
        }
        match i.deserialize_fmu_state(bytes) {
            Ok(saved) => {
                // SAFETY: checked non-NULL; the importer receives a new state it must free.
                unsafe { *state = into_handle(Box::new(saved)) };
                OK
            }
            Err(status) => status,
        }
    };
    // SAFETY: passed on from this function's contract.
    unsafe { with_instance(standard, c, f, body) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A panic inside one of our functions leaves its message for the importer's logger (the
    /// hook records it), and nothing else in LAST_PANIC once taken.
    #[test]
    fn a_caught_panic_leaves_its_message() {
        install_panic_hook();
        LAST_PANIC.with(|p| p.borrow_mut().clear());
        let result: Option<()> = guarded(|| panic!("the answer is not 42"));
        assert!(result.is_none());
        let message = LAST_PANIC.with(|p| std::mem::take(&mut *p.borrow_mut()));
        assert!(
            message.contains("the answer is not 42"),
            "recorded message: {message:?}"
        );
        assert_eq!(guarded(|| 7), Some(7));
        assert!(LAST_PANIC.with(|p| p.borrow().is_empty()));
        assert!(!INSIDE_FMU.with(Cell::get), "the guard resets the flag");
    }
}

//! SIGINT and SIGTERM end a run cleanly instead of killing the process where it stands: the
//! unpacked FMUs' temporary directories are removed by their owners' `Drop`, and the rows
//! computed so far are already written (the CSV is streamed).
//!
//! Why a flag and not a cleanup in the handler: a signal handler may only do async-signal-safe
//! things (removing a directory tree allocates and walks directories), so the handler records
//! the signal, and the co-simulation loop, which checks it once per communication step, ends
//! the run with an error; the normal return path then cleans up. The handler also restores the
//! default action, so a second Ctrl-C ends a run stuck inside an FMU call at once.
//! No crate is needed for this: `signal` is in every C library (POSIX and the Windows CRT).

use std::ffi::c_int;
use std::sync::atomic::{AtomicI32, Ordering};

const SIGINT: c_int = 2;
const SIGTERM: c_int = 15;
/// `SIG_DFL`: the default action.
const SIG_DFL: usize = 0;

static RECEIVED: AtomicI32 = AtomicI32::new(0);

extern "C" {
    /// `sighandler_t signal(int signum, sighandler_t handler)`, a handler passed as its address.
    fn signal(signum: c_int, handler: usize) -> usize;
}

extern "C" fn on_signal(signum: c_int) {
    RECEIVED.store(signum, Ordering::SeqCst);
    // SAFETY: `signal` is async-signal-safe (POSIX.1-2008, 2.4.3); SIG_DFL is a valid handler.
    unsafe { signal(signum, SIG_DFL) };
}

/// From now on, SIGINT and SIGTERM set the flag [`received`] reads (the first of each; a second
/// one has its default action).
pub fn install() {
    for signum in [SIGINT, SIGTERM] {
        // SAFETY: `on_signal` has the signature of a C signal handler and only does
        // async-signal-safe things (an atomic store and `signal`).
        unsafe { signal(signum, on_signal as extern "C" fn(c_int) as usize) };
    }
}

/// The signal received since [`install`], as `(number, name)`.
pub fn received() -> Option<(i32, &'static str)> {
    match RECEIVED.load(Ordering::Relaxed) {
        0 => None,
        SIGINT => Some((SIGINT, "SIGINT")),
        SIGTERM => Some((SIGTERM, "SIGTERM")),
        other => Some((other, "a signal")),
    }
}

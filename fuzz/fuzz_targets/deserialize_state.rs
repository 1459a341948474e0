//! Any bytes given to fmi2DeSerializeFMUstate or fmi3DeserializeFMUState are refused or give a
//! state that can be set, stepped from, taken, serialized and deserialized again, and freed;
//! nothing panics, nothing is read out of bounds. An input: the model, mode and standard
//! (`harness::open`), then the bytes to deserialize. Bit 0 of the mode byte asks for the last 8
//! bytes to be replaced by the checksum of those before (the format's FNV-1a, see
//! src/fmi/instance.rs, `SavedState::to_bytes`), so that the fuzzer reaches the checks behind it.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pendulum_fmu::fmi2::exports::*;
use pendulum_fmu::fmi2::types::*;
use pendulum_fmu::fmi3::exports::*;
use pendulum_fmu::fmi3::types::*;
use std::ffi::c_void;

#[path = "harness.rs"]
mod harness;

use harness::{Input, Standard};

const MODE_FIX_CHECKSUM: u8 = 0x01;

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, b| {
        (hash ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The serialized state's time: after the magic, the version, the GUID, the interface and state
/// codes, the start time and the stop time (`SavedState::to_bytes`); 0 if the bytes are too short.
fn time_of(bytes: &[u8]) -> f64 {
    let guid_len = bytes
        .get(12..16)
        .map_or(0, |b| u32::from_le_bytes(b.try_into().unwrap()) as usize);
    let at = 16 + guid_len + 2 + 8 + 9;
    bytes
        .get(at..at + 8)
        .map_or(0.0, |b| f64::from_le_bytes(b.try_into().unwrap()))
}

fuzz_target!(|data: &[u8]| {
    let functions = harness::callbacks();
    let Some(input) = harness::open(data, &functions) else {
        return;
    };
    let mut bytes = input.rest.to_vec();
    if input.mode & MODE_FIX_CHECKSUM != 0 && bytes.len() >= 8 {
        let body = bytes.len() - 8;
        let checksum = fnv1a(&bytes[..body]);
        bytes[body..].copy_from_slice(&checksum.to_le_bytes());
    }
    // SAFETY: the instance is live, of its standard, and freed once, here.
    unsafe {
        match input.standard {
            Standard::Fmi2 => fmi2_deserialize(&input, &bytes),
            Standard::Fmi3 => fmi3_deserialize(&input, &bytes),
        }
        harness::assert_reset_gives_a_new_instance(&input, &functions);
        harness::free_instance(&input);
    }
});

/// # Safety
/// `input.instance` is a live FMI 2.0 instance.
unsafe fn fmi2_deserialize(input: &Input, bytes: &[u8]) {
    let c = input.instance;
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    // SAFETY: `c` is live; `bytes` holds bytes.len() bytes; `state` is a valid slot.
    unsafe {
        let status = fmi2DeSerializeFMUstate(
            c,
            bytes.as_ptr() as *const fmi2Byte,
            bytes.len(),
            &mut state,
        );
        if status != fmi2OK {
            assert_eq!(status, fmi2Error);
            assert!(state.is_null());
            return;
        }
        assert!(!state.is_null());
        assert_eq!(fmi2SetFMUstate(c, state), fmi2OK);
        assert_eq!(fmi2FreeFMUstate(c, &mut state), fmi2OK);
        every_real_finite_or_refused(input);
        if input.model_exchange {
            let mut dx = [0.0; 8];
            let n = input.info.continuous_states.len().min(dx.len());
            let status = harness::assert_status(fmi2GetDerivatives(c, dx.as_mut_ptr(), n));
            assert!(
                status != fmi2OK || dx.iter().all(|d| d.is_finite()),
                "{dx:?}"
            );
        } else {
            harness::assert_status(fmi2DoStep(c, time_of(bytes), 0.01, fmi2True));
        }
        every_real_finite_or_refused(input);
        a_taken_state_reserializes(input);
    }
}

/// # Safety
/// `input.instance` is a live FMI 3.0 instance.
unsafe fn fmi3_deserialize(input: &Input, bytes: &[u8]) {
    let c = input.instance;
    let mut state: fmi3FMUState = std::ptr::null_mut();
    // SAFETY: `c` is live; `bytes` holds bytes.len() bytes; `state` is a valid slot.
    unsafe {
        let status = fmi3DeserializeFMUState(c, bytes.as_ptr(), bytes.len(), &mut state);
        if status != fmi3OK {
            assert_eq!(status, fmi3Error);
            assert!(state.is_null());
            return;
        }
        assert!(!state.is_null());
        assert_eq!(fmi3SetFMUState(c, state), fmi3OK);
        assert_eq!(fmi3FreeFMUState(c, &mut state), fmi3OK);
        every_real_finite_or_refused(input);
        let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
        let mut dx = [0.0; 8];
        let n = input.info.continuous_states.len().min(dx.len());
        if input.model_exchange {
            let status =
                harness::assert_status(fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), n));
            assert!(
                status != fmi3OK || dx.iter().all(|d| d.is_finite()),
                "{dx:?}"
            );
        } else {
            let t = time_of(bytes);
            harness::assert_status(fmi3DoStep(
                c,
                t,
                0.01,
                fmi3True,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            ));
        }
        every_real_finite_or_refused(input);
        a_taken_state_reserializes(input);
    }
}

/// A state taken now (after whatever the fuzzed state led to) is one of ours: it is taken,
/// sized, serialized and deserialized again (`fmi2OK` and `fmi3OK` are both 0), then freed.
///
/// # Safety
/// `input.instance` is a live instance of `input.standard`.
unsafe fn a_taken_state_reserializes(input: &Input) {
    let c = input.instance;
    let (mut state, mut copy, mut size) = (std::ptr::null_mut(), std::ptr::null_mut(), 0);
    let mut bytes = Vec::new();
    let mut buffer = |size: usize| {
        bytes.resize(size, 0u8);
        bytes.as_mut_ptr()
    };
    // SAFETY: `c` is live and of its standard; `state` and `copy` are valid slots, filled by the
    // calls before they are passed on; the buffer holds `size` bytes.
    let statuses = unsafe {
        match input.standard {
            Standard::Fmi2 => [
                fmi2GetFMUstate(c, &mut state),
                fmi2SerializedFMUstateSize(c, state, &mut size),
                fmi2SerializeFMUstate(c, state, buffer(size).cast(), size),
                fmi2DeSerializeFMUstate(c, bytes.as_ptr().cast(), size, &mut copy),
                fmi2FreeFMUstate(c, &mut copy),
                fmi2FreeFMUstate(c, &mut state),
            ],
            Standard::Fmi3 => [
                fmi3GetFMUState(c, &mut state),
                fmi3SerializedFMUStateSize(c, state, &mut size),
                fmi3SerializeFMUState(c, state, buffer(size), size),
                fmi3DeserializeFMUState(c, bytes.as_ptr(), size, &mut copy),
                fmi3FreeFMUState(c, &mut copy),
                fmi3FreeFMUState(c, &mut state),
            ],
        }
    };
    assert_eq!(
        statuses, [0; 6],
        "a state this FMU took: get, size, serialize, deserialize, free, free"
    );
}

/// Every variable reads as a finite number (fmi2GetReal, fmi3GetFloat64), or the read is
/// refused (a variable of another type, a state that allows no read).
///
/// # Safety
/// `input.instance` is a live instance of `input.standard`.
unsafe fn every_real_finite_or_refused(input: &Input) {
    let c: *mut c_void = input.instance;
    for v in input.info.variables {
        let (vr, mut value) = (v.value_reference, f64::NAN);
        // SAFETY: `c` is live; one reference, one value.
        let status = unsafe {
            match input.standard {
                Standard::Fmi2 => fmi2GetReal(c, &vr, 1, &mut value),
                Standard::Fmi3 => fmi3GetFloat64(c, &vr, 1, &mut value, 1),
            }
        };
        if harness::assert_status(status) == 0 {
            assert!(value.is_finite(), "{} = {value} with OK", v.name);
        }
    }
}

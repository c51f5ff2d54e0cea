//! The export layer through the real exported C functions of the Dahlquist test FMU:
//! the calling-sequence state machine, argument checks, FMU states, independence of
//! instances and use from another thread.
#![deny(clippy::undocumented_unsafe_blocks)]

use fmi2_export::abi::*;
use fmi2_test_logger::Log;
use fmu_dahlquist::fmi2_functions::*;
use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};

struct Fmu {
    c: fmi2Component,
    /// Messages the FMU logged, per instance (the environment pointer selects the log).
    log: Box<Log>,
    _callbacks: Box<fmi2CallbackFunctions>,
}

fn guid() -> CString {
    CString::new(fmi2_export::description::guid::<fmu_dahlquist::Dahlquist>().unwrap()).unwrap()
}

impl Fmu {
    fn new(name: &str) -> Fmu {
        let log = Log::new();
        let callbacks = Box::new(log.callbacks());
        let name = CString::new(name).unwrap();
        // SAFETY: the name and GUID are live C strings; the callbacks outlive the instance
        // (kept in the struct).
        let c = unsafe {
            fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, guid().as_ptr(), null(), &*callbacks, 0, 0)
        };
        assert!(!c.is_null());
        Fmu { c, log, _callbacks: callbacks }
    }

    fn last_log(&self) -> String {
        let records = self.log.records();
        // Never the message as the format: a '%' in it would read random varargs.
        assert!(records.iter().all(|r| r.format == "%s"), "{records:?}");
        records.last().map(|r| r.message.clone()).unwrap_or_default()
    }

    fn log_count(&self) -> usize {
        self.log.records().len()
    }

    /// Instantiated -> StepComplete at t = 0.
    fn initialized(name: &str) -> Fmu {
        let f = Fmu::new(name);
        // SAFETY: `f.c` is a live instance of this FMU.
        unsafe {
            assert_eq!(fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(f.c), fmi2OK);
            assert_eq!(fmi2ExitInitializationMode(f.c), fmi2OK);
        }
        f
    }

    fn real(&self, vr: u32) -> f64 {
        let mut v = 0.0;
        // SAFETY: `self.c` is live; `vr` and `v` are one-value buffers for n = 1.
        assert_eq!(unsafe { fmi2GetReal(self.c, &vr, 1, &mut v) }, fmi2OK, "{}", self.last_log());
        v
    }

    fn set_real(&self, vr: u32, v: f64) -> fmi2Status {
        // SAFETY: `self.c` is live; `vr` and `v` are one-value buffers for n = 1.
        unsafe { fmi2SetReal(self.c, &vr, 1, &v) }
    }

    /// The binary's own name for a value reference, from the table it numbers.
    fn name_of(&self, vr: u32) -> String {
        let mut vars = <fmu_dahlquist::Dahlquist as fmu_model::Model>::variables();
        fmu_model::variable::assign_value_references(&mut vars);
        vars.swap_remove(vr as usize).name
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: freed once, here, and never used after.
        unsafe { fmi2FreeInstance(self.c) };
    }
}

// Value references of the Dahlquist table (positions in Dahlquist::variables()).
const K: u32 = 0;
const X0: u32 = 1;
const U: u32 = 2;
const FROZEN: u32 = 3;
const LABEL: u32 = 4;
const X: u32 = 5;
const STEPS: u32 = 6;

/// Call every state-dependent query once; return those refused with fmi2Error.
fn refused_calls(f: &Fmu) -> Vec<&'static str> {
    let mut refused = Vec::new();
    let mut check = |name: &'static str, s: fmi2Status| {
        if s == fmi2Error {
            refused.push(name);
        }
    };
    let (mut r, mut i, mut b) = (0.0, 0, 0);
    let mut st: fmi2String = null();
    // SAFETY: `f.c` is live and every buffer has room for the one value asked.
    unsafe {
        check("GetReal", fmi2GetReal(f.c, &X, 1, &mut r));
        check("GetInteger", fmi2GetInteger(f.c, &STEPS, 1, &mut i));
        check("GetBoolean", fmi2GetBoolean(f.c, &FROZEN, 1, &mut b));
        check("GetString", fmi2GetString(f.c, &LABEL, 1, &mut st));
        check("DoStep", fmi2DoStep(f.c, 0.0, 0.1, 0));
        check("GetRealStatus", fmi2GetRealStatus(f.c, fmi2LastSuccessfulTime, &mut r));
        check("GetBooleanStatus", fmi2GetBooleanStatus(f.c, fmi2Terminated, &mut b));
    }
    refused
}

#[test]
fn calls_out_of_sequence_are_refused_and_logged() {
    let all =
        ["GetReal", "GetInteger", "GetBoolean", "GetString", "DoStep", "GetRealStatus", "GetBooleanStatus"];
    // Instantiated: no Get*, no DoStep, no status, no ExitInitializationMode, no Terminate.
    let f = Fmu::new("seq");
    assert_eq!(refused_calls(&f), all);
    // SAFETY: `f.c` is live; each call is one the state machine refuses, with valid arguments.
    unsafe {
        let n = f.log_count();
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2Error);
        assert!(f.last_log().contains("fmi2ExitInitializationMode") && f.log_count() == n + 1);
        assert_eq!(fmi2Terminate(f.c), fmi2Error);
        assert!(f.last_log().contains("fmi2Terminate"), "{}", f.last_log());
        // InitializationMode: Get/Set allowed, DoStep and SetupExperiment not.
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2OK);
        assert_eq!(refused_calls(&f), ["DoStep", "GetRealStatus", "GetBooleanStatus"]);
        assert!(f.last_log().contains("fmi2GetBooleanStatus"));
        assert_eq!(fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0), fmi2Error);
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2Error);
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2OK);
        // StepComplete: fixed parameters are frozen, inputs are not.
        assert_eq!(f.set_real(K, 2.0), fmi2Error);
        assert!(f.last_log().contains("k (fixed parameter) cannot be set"), "{}", f.last_log());
        assert_eq!(f.set_real(U, 1.0), fmi2OK);
        assert_eq!(refused_calls(&f), Vec::<&str>::new());
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2Error);
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2Error);
        // Terminated: Get* and status only.
        assert_eq!(fmi2Terminate(f.c), fmi2OK);
        assert_eq!(f.set_real(U, 1.0), fmi2Error);
        assert_eq!(refused_calls(&f), ["DoStep"]);
        assert_eq!(fmi2Terminate(f.c), fmi2Error);
        // Reset: back to Instantiated with defaults.
        assert_eq!(fmi2Reset(f.c), fmi2OK);
        assert_eq!(refused_calls(&f), all);
    }
}

#[test]
fn bad_arguments_are_refused_without_crashing() {
    let f = Fmu::initialized("args");
    let mut v = 0.0;
    // SAFETY: the NULL and bad arguments are the test: the FMU checks them before any
    // dereference; the others are live.
    unsafe {
        assert_eq!(fmi2GetReal(null_mut(), &X, 1, &mut v), fmi2Error);
        assert_eq!(fmi2GetReal(f.c, null(), 1, &mut v), fmi2Error);
        assert!(f.last_log().contains("vr is NULL"));
        assert_eq!(fmi2GetReal(f.c, &X, 1, null_mut()), fmi2Error);
        assert_eq!(fmi2GetReal(f.c, null(), 0, null_mut()), fmi2OK); // nothing asked, nothing read
        assert_eq!(fmi2GetReal(f.c, &999, 1, &mut v), fmi2Error);
        assert!(f.last_log().contains("unknown Real value reference 999"));
        assert_eq!(fmi2GetReal(f.c, &STEPS, 1, &mut v), fmi2Error);
        assert!(f.last_log().contains("steps (Integer), not a Real"), "{}", f.last_log());
        assert_eq!(f.set_real(U, f64::NAN), fmi2Error);
        assert!(f.last_log().contains("u = NaN"), "{}", f.last_log());
        assert_eq!(f.set_real(U, f64::INFINITY), fmi2Error);
        assert_eq!(fmi2DoStep(f.c, 0.0, 0.0, 0), fmi2Error);
        assert_eq!(fmi2DoStep(f.c, 0.0, -0.1, 0), fmi2Error);
        assert_eq!(fmi2DoStep(f.c, 0.0, f64::NAN, 0), fmi2Error);
        assert_eq!(fmi2DoStep(f.c, 0.5, 0.1, 0), fmi2Error);
        assert!(f.last_log().contains("instance is at t = 0"), "{}", f.last_log());
        assert_eq!(fmi2SetDebugLogging(f.c, 1, 1, [c"noSuchCategory".as_ptr()].as_ptr()), fmi2Error);
        assert!(f.last_log().contains("unknown log category"));
        assert_eq!(fmi2SetDebugLogging(f.c, 1, 1, [c"logEvents".as_ptr()].as_ptr()), fmi2OK);
        // Unsupported optional functions say so.
        assert_eq!(fmi2CancelStep(f.c), fmi2Error);
        assert!(f.last_log().contains("fmi2CancelStep: not supported"));
        fmi2FreeInstance(null_mut()); // allowed, does nothing
                                      // Still usable after all that.
        assert_eq!(fmi2DoStep(f.c, 0.0, 0.1, 0), fmi2OK);
    }
    assert_eq!(f.real(X), (-0.1f64).exp());
}

#[test]
fn wrong_guid_and_wrong_type_give_null() {
    let cb = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: null_mut(),
    };
    // SAFETY: the strings are C literals and `cb` outlives the calls.
    unsafe {
        let c =
            fmi2Instantiate(c"x".as_ptr(), fmi2CoSimulation, c"{not-the-guid}".as_ptr(), null(), &cb, 0, 0);
        assert!(c.is_null());
        let c = fmi2Instantiate(c"x".as_ptr(), fmi2ModelExchange, guid().as_ptr(), null(), &cb, 0, 0);
        assert!(c.is_null());
        let c = fmi2Instantiate(c"x".as_ptr(), fmi2Type(42), guid().as_ptr(), null(), &cb, 0, 0);
        assert!(c.is_null());
        let c = fmi2Instantiate(c"x".as_ptr(), fmi2CoSimulation, guid().as_ptr(), null(), null(), 0, 0);
        assert!(c.is_null());
        let c = fmi2Instantiate(null(), fmi2CoSimulation, guid().as_ptr(), null(), &cb, 0, 0);
        assert!(c.is_null());
    }
}

#[test]
fn communication_points_tolerate_rounding_and_respect_stop_time() {
    let f = Fmu::new("time");
    // SAFETY: `f.c` is live and the buffers match n.
    unsafe {
        assert_eq!(fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 1, 0.3), fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2OK);
        assert_eq!(fmi2DoStep(f.c, 0.0, 0.1, 0), fmi2OK);
        assert_eq!(fmi2DoStep(f.c, 0.10000000000000003, 0.1, 0), fmi2OK); // as masters send it
        assert_eq!(fmi2DoStep(f.c, 0.2, 0.2, 0), fmi2Error);
        assert!(f.last_log().contains("stop time"));
        let mut t = 0.0;
        assert_eq!(fmi2GetRealStatus(f.c, fmi2LastSuccessfulTime, &mut t), fmi2OK);
        assert!((t - 0.2).abs() < 1e-15);
    }
}

#[test]
fn two_instances_evolve_independently_also_on_another_thread() {
    let a = Fmu::initialized("a");
    let b = Fmu::initialized("b");
    assert_eq!(b.set_real(U, 3.0), fmi2OK);
    // b is stepped on another thread than the one that instantiated it (as libcosim does)
    let bc = b.c as usize;
    std::thread::spawn(move || {
        for k in 0..10 {
            // SAFETY: b's instance is freed only after this thread is joined, and no call on it
            // runs concurrently.
            assert_eq!(unsafe { fmi2DoStep(bc as fmi2Component, k as f64 * 0.1, 0.1, 0) }, fmi2OK);
        }
    })
    .join()
    .unwrap();
    for k in 0..5 {
        // SAFETY: `a.c` is live.
        assert_eq!(unsafe { fmi2DoStep(a.c, k as f64 * 0.1, 0.1, 0) }, fmi2OK);
    }
    let exact = |t: f64, u: f64| (-t).exp() + u * (1.0 - (-t).exp());
    assert!((a.real(X) - exact(0.5, 0.0)).abs() < 1e-14);
    assert!((b.real(X) - exact(1.0, 3.0)).abs() < 1e-14);
}

#[test]
fn parameters_in_initialization_and_strings_are_copied() {
    let f = Fmu::new("params");
    // SAFETY: `f.c` is live and the buffers match n.
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2OK);
        assert_eq!(f.set_real(X0, 2.0), fmi2OK);
        assert_eq!(f.real(X), 2.0); // outputs follow parameters before the first step
        assert_eq!(f.set_real(K, -1.0), fmi2Error);
        assert!(f.last_log().contains("k = -1 is out of range: allowed >= 0"), "{}", f.last_log());
        let text = CString::new("renamed").unwrap();
        assert_eq!(fmi2SetString(f.c, &LABEL, 1, &text.as_ptr()), fmi2OK);
        drop(text); // the FMU must hold its own copy
        let mut out: fmi2String = null();
        assert_eq!(fmi2GetString(f.c, &LABEL, 1, &mut out), fmi2OK);
        assert_eq!(CStr::from_ptr(out).to_str().unwrap(), "renamed");
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2OK);
    }
}

#[test]
fn fmu_state_round_trips_and_refuses_bad_blobs() {
    let f = Fmu::initialized("state");
    // SAFETY: `f.c` is live, the buffers match n and each state is freed once.
    unsafe {
        assert_eq!(fmi2DoStep(f.c, 0.0, 0.25, 0), fmi2OK);
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(fmi2GetFMUstate(f.c, &mut s), fmi2OK);
        let x_saved = f.real(X);
        assert_eq!(fmi2DoStep(f.c, 0.25, 0.25, 0), fmi2OK);
        let x_next = f.real(X);
        assert_eq!(fmi2SetFMUstate(f.c, s), fmi2OK);
        assert_eq!(f.real(X), x_saved);
        // time is restored too: the next step starts at 0.25 again
        assert_eq!(fmi2DoStep(f.c, 0.5, 0.25, 0), fmi2Error);
        assert_eq!(fmi2DoStep(f.c, 0.25, 0.25, 0), fmi2OK);
        assert_eq!(f.real(X), x_next);
        // overwrite an existing state in place
        let before = s;
        assert_eq!(fmi2GetFMUstate(f.c, &mut s), fmi2OK);
        assert_eq!(s, before);

        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(f.c, s, &mut size), fmi2OK);
        let mut blob = vec![0 as fmi2Byte; size];
        assert_eq!(fmi2SerializeFMUstate(f.c, s, blob.as_mut_ptr(), size - 1), fmi2Error);
        assert_eq!(fmi2SerializeFMUstate(f.c, s, blob.as_mut_ptr(), size), fmi2OK);
        let mut t: fmi2FMUstate = null_mut();
        assert_eq!(fmi2DeSerializeFMUstate(f.c, blob.as_ptr(), size, &mut t), fmi2OK);
        assert_eq!(fmi2SetFMUstate(f.c, t), fmi2OK);
        assert_eq!(f.real(X), x_next);
        // truncated and corrupt blobs are refused
        for bad in [&blob[..size - 3], &blob[..5], &[][..]] {
            let mut u: fmi2FMUstate = null_mut();
            assert_eq!(fmi2DeSerializeFMUstate(f.c, bad.as_ptr(), bad.len(), &mut u), fmi2Error);
            assert!(u.is_null());
        }
        let mut flipped = blob.clone();
        flipped[size / 2] ^= 0x40;
        let mut u: fmi2FMUstate = null_mut();
        assert_eq!(fmi2DeSerializeFMUstate(f.c, flipped.as_ptr(), size, &mut u), fmi2Error);
        assert!(f.last_log().contains("corrupt") || f.last_log().contains("GUID"), "{}", f.last_log());
        // free, then a double free through a stale copy of the pointer is refused
        let stale = s;
        assert_eq!(fmi2FreeFMUstate(f.c, &mut s), fmi2OK);
        assert!(s.is_null());
        let mut again = stale;
        assert_eq!(fmi2FreeFMUstate(f.c, &mut again), fmi2Error);
        assert_eq!(fmi2SetFMUstate(f.c, stale), fmi2Error);
        assert_eq!(fmi2FreeFMUstate(f.c, &mut t), fmi2OK);
    }
}

#[test]
fn the_xml_lists_the_binarys_variables() {
    let xml = fmi2_export::description::model_description::<fmu_dahlquist::Dahlquist>().unwrap();
    let f = Fmu::initialized("xml");
    let mut reader = quick_xml::Reader::from_str(&xml);
    let mut seen = 0;
    loop {
        match reader.read_event().unwrap() {
            quick_xml::events::Event::Start(e) if e.name().as_ref() == b"ScalarVariable" => {
                let attr =
                    |k: &str| e.try_get_attribute(k).unwrap().unwrap().unescape_value().unwrap().into_owned();
                let vr: u32 = attr("valueReference").parse().unwrap();
                assert_eq!(f.name_of(vr), attr("name"));
                seen += 1;
            }
            quick_xml::events::Event::Eof => break,
            _ => {}
        }
    }
    assert_eq!(seen, 7);
}

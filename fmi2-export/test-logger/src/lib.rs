//! Tests only: an FMI 2.0 logger callback that records what an FMU logs.
//!
//! The callback is C-variadic, which stable Rust can call but not define; `src/logger.c` defines
//! it, formats the message and passes it to [`Log`]'s recorder. Use [`Log::callbacks`] as the
//! `functions` argument of `fmi2Instantiate`.
#![deny(clippy::undocumented_unsafe_blocks)]

use fmi2_abi::{fmi2CallbackFunctions, fmi2ComponentEnvironment, fmi2String};
use std::ffi::CStr;
use std::os::raw::{c_char, c_int, c_void};
use std::sync::Mutex;

extern "C" {
    // src/logger.c
    fn fmi2_test_logger(
        env: fmi2ComponentEnvironment,
        instance: fmi2String,
        status: fmi2_abi::fmi2Status,
        category: fmi2String,
        format: fmi2String,
        ...
    );
}

/// One logged message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Record {
    pub status: i32,
    pub category: String,
    /// The format the FMU passed (this exporter always passes `"%s"`).
    pub format: String,
    /// The formatted message.
    pub message: String,
}

type RecordFn = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char, *const c_char);

/// What `componentEnvironment` points to. `#[repr(C)]` with `record` first: logger.c calls it.
#[repr(C)]
pub struct Log {
    record: RecordFn,
    records: Mutex<Vec<Record>>,
}

/// # Safety
///
/// `env` is the [`Log`] that [`Log::callbacks`] put in the environment (logger.c passes it on
/// unchanged); the strings are NULL or NUL-terminated and live for the call.
unsafe extern "C" fn record(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    format: *const c_char,
    message: *const c_char,
) {
    let text = |p: *const c_char| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: a non-null string from logger.c or the FMU is NUL-terminated (see above).
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    // SAFETY: env is the Log behind the callbacks, which the test keeps alive (see above).
    let log = unsafe { &*(env as *const Log) };
    let r = Record { status, category: text(category), format: text(format), message: text(message) };
    if let Ok(mut records) = log.records.lock() {
        records.push(r);
    }
}

impl Log {
    /// An empty log, boxed: the FMU keeps its address.
    pub fn new() -> Box<Log> {
        Box::new(Log { record, records: Mutex::new(Vec::new()) })
    }

    /// Callbacks that log into `self` (no memory functions). `self` must outlive the instance.
    pub fn callbacks(&self) -> fmi2CallbackFunctions {
        fmi2CallbackFunctions {
            logger: Some(fmi2_test_logger),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: self as *const Log as *mut c_void,
        }
    }

    /// Every message so far, oldest first.
    pub fn records(&self) -> Vec<Record> {
        self.records.lock().map(|r| r.clone()).unwrap_or_default()
    }
}

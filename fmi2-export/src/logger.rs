//! Logging through the environment's callback, as FMI 2.0 prescribes.

use crate::abi::*;
use std::ffi::CString;

/// Log categories this layer declares in `LogCategories`, in that order.
pub const CATEGORIES: [(&str, &str); 3] = [
    ("logEvents", "Model events: contacts, commands, state changes (OK-level, debug logging)"),
    ("logStatusWarning", "Calls that returned fmi2Warning"),
    ("logStatusError", "Calls that returned fmi2Error or fmi2Fatal, with the reason"),
];

/// The environment's logger plus which categories are on. `Copy` of the caller's callbacks:
/// the standard lets the environment free its struct after `fmi2Instantiate`.
pub struct Logger {
    callback: fmi2CallbackLogger,
    env: fmi2ComponentEnvironment,
    instance: CString,
    debug: bool,
    enabled: [bool; CATEGORIES.len()],
}

// SAFETY: the environment pointer is opaque to us and only handed back to the callback; the
// FMI standard lets an instance be called from any thread (one at a time).
unsafe impl Send for Logger {}

impl Logger {
    pub fn new(callbacks: &fmi2CallbackFunctions, instance: &str, debug: bool) -> Self {
        Logger {
            callback: callbacks.logger,
            env: callbacks.componentEnvironment,
            instance: to_cstring(instance),
            debug,
            enabled: [true; CATEGORIES.len()],
        }
    }

    /// `fmi2SetDebugLogging`: with no categories, all of them.
    pub fn set_debug(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        let mut idx = Vec::with_capacity(categories.len());
        for c in categories {
            match CATEGORIES.iter().position(|(n, _)| n == c) {
                Some(i) => idx.push(i),
                None => {
                    let known: Vec<_> = CATEGORIES.iter().map(|(n, _)| *n).collect();
                    return Err(format!("unknown log category {c:?}; known: {}", known.join(", ")));
                }
            }
        }
        self.debug = on;
        if idx.is_empty() {
            self.enabled = [on; CATEGORIES.len()];
        } else {
            for i in idx {
                self.enabled[i] = on;
            }
        }
        Ok(())
    }

    /// Errors and warnings always reach the environment (they explain a status code);
    /// OK-level messages only when debug logging is on for their category.
    pub fn log(&self, status: fmi2Status, category: &str, message: &str) {
        let Some(cb) = self.callback else { return };
        let enabled = CATEGORIES.iter().position(|(n, _)| *n == category).is_some_and(|i| self.enabled[i]);
        let always = status >= fmi2Status::fmi2Warning;
        if !(always || (self.debug && enabled)) {
            return;
        }
        let category = to_cstring(category);
        let message = to_cstring(message);
        // Never pass our text as the format: a '%' in a message would read random varargs.
        // SAFETY: the callback is the environment's logger (the FMI contract), called with its own
        // environment pointer, NUL-terminated strings that live across the call, and a "%s"
        // format that matches the one string argument.
        unsafe {
            cb(self.env, self.instance.as_ptr(), status, category.as_ptr(), c"%s".as_ptr(), message.as_ptr())
        };
    }

    pub fn error(&self, message: &str) {
        self.log(fmi2Status::fmi2Error, "logStatusError", message);
    }

    pub fn event(&self, message: &str) {
        self.log(fmi2Status::fmi2OK, "logEvents", message);
    }
}

/// A C string from Rust text; interior NULs (which C cannot carry) become spaces.
pub fn to_cstring(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).unwrap_or_default()
}

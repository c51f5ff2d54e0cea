//! Logging through the environment's callback, as FMI 2.0 prescribes.

use crate::abi::*;
use fmu_model::log::{to_cstring, Filter};
use std::ffi::CString;

/// The environment's logger plus which categories are on. `Copy` of the caller's callbacks:
/// the standard lets the environment free its struct after `fmi2Instantiate`.
pub struct Logger {
    callback: fmi2CallbackLogger,
    env: fmi2ComponentEnvironment,
    instance: CString,
    filter: Filter,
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
            filter: Filter::new(debug),
        }
    }

    /// `fmi2SetDebugLogging`: with no categories, all of them.
    pub fn set_debug(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        self.filter.set_debug(on, categories)
    }

    /// Errors and warnings always reach the environment (they explain a status code);
    /// OK-level messages only when debug logging is on for their category.
    pub fn log(&self, status: fmi2Status, category: &str, message: &str) {
        let Some(cb) = self.callback else { return };
        if !self.filter.passes(status >= fmi2Status::fmi2Warning, category) {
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

//! Logging through the importer's `logMessage` callback, as FMI 3.0 prescribes (the FMU formats
//! the message; the callback is not variadic).

use crate::abi::*;
use fmu_model::log::{to_cstring, Filter};

/// The importer's callback and environment, plus which categories are on.
#[derive(Clone, Copy)]
pub struct Logger {
    callback: fmi3LogMessageCallback,
    env: fmi3InstanceEnvironment,
    filter: Filter,
}

// SAFETY: the environment pointer is opaque to us and only handed back to the callback; the
// FMI standard lets an instance be called from any thread (one at a time).
unsafe impl Send for Logger {}

impl Logger {
    pub fn new(callback: fmi3LogMessageCallback, env: fmi3InstanceEnvironment, debug: bool) -> Self {
        Logger { callback, env, filter: Filter::new(debug) }
    }

    /// `fmi3SetDebugLogging`: with no categories, all of them.
    pub fn set_debug(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        self.filter.set_debug(on, categories)
    }

    /// Errors and warnings always reach the importer (they explain a status code); OK-level
    /// messages only when debug logging is on for their category.
    pub fn log(&self, status: fmi3Status, category: &str, message: &str) {
        let Some(cb) = self.callback else { return };
        if !self.filter.passes(status >= fmi3Warning, category) {
            return;
        }
        let category = to_cstring(category);
        let message = to_cstring(message);
        // SAFETY: the callback is the importer's logger (the FMI contract), called with its own
        // environment pointer and NUL-terminated strings that live across the call.
        unsafe { cb(self.env, status, category.as_ptr(), message.as_ptr()) };
    }

    pub fn error(&self, message: &str) {
        self.log(fmi3Error, "logStatusError", message);
    }

    pub fn event(&self, message: &str) {
        self.log(fmi3OK, "logEvents", message);
    }
}

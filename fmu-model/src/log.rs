//! What an FMU logs and when: the categories it declares in `<LogCategories>` and the filter
//! the importer's debug-logging call sets. The glue owns the callback (its C signature differs
//! between FMI 2.0 and 3.0).

use std::ffi::CString;

/// Log categories every FMU declares in `LogCategories`, in that order.
pub const CATEGORIES: [(&str, &str); 3] = [
    ("logEvents", "Model events: contacts, commands, state changes (OK-level, debug logging)"),
    ("logStatusWarning", "Calls that returned fmi2Warning"),
    ("logStatusError", "Calls that returned fmi2Error or fmi2Fatal, with the reason"),
];

/// Which messages reach the importer: errors and warnings always (they explain a status
/// code), OK-level messages only when debug logging is on for their category.
#[derive(Clone, Copy, Debug)]
pub struct Filter {
    debug: bool,
    enabled: [bool; CATEGORIES.len()],
}

impl Filter {
    /// The filter at instantiation (`loggingOn`).
    pub fn new(debug: bool) -> Filter {
        Filter { debug, enabled: [true; CATEGORIES.len()] }
    }

    /// The debug-logging call: with no categories, all of them. An unknown category is refused
    /// (nothing changes), with the known ones in the message.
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

    /// Whether a message of `category` goes out; `always` for a warning or worse.
    pub fn passes(&self, always: bool, category: &str) -> bool {
        let enabled = CATEGORIES.iter().position(|(n, _)| *n == category).is_some_and(|i| self.enabled[i]);
        always || (self.debug && enabled)
    }
}

/// A C string from Rust text; interior NULs (which C cannot carry) become spaces.
pub fn to_cstring(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).unwrap_or_default()
}

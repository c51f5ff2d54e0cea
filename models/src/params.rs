//! Parameter validation shared by all models: an error names the variable and its allowed range.

use std::fmt;

/// A parameter or input value outside its allowed range.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    /// The variable's public name (the FMU variable name, e.g. `pin[3].angle`).
    pub name: String,
    /// The rejected value.
    pub value: f64,
    /// The allowed range, in words (e.g. `> 0`, `[0, 0.005]`).
    pub allowed: String,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {} is out of range: allowed {}", self.name, self.value, self.allowed)
    }
}

impl std::error::Error for ParamError {}

/// Check `value` is finite and satisfies `ok`; otherwise a [`ParamError`] with `allowed` text.
///
/// Name and range are only turned into text on failure: inputs are checked on every step, so
/// pass `format_args!(..)` rather than `&format!(..)` there.
pub fn check(
    name: impl fmt::Display,
    value: f64,
    ok: bool,
    allowed: impl fmt::Display,
) -> Result<(), ParamError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ParamError { name: name.to_string(), value, allowed: allowed.to_string() })
    }
}

/// `value > 0`.
pub fn positive(name: impl fmt::Display, value: f64) -> Result<(), ParamError> {
    check(name, value, value > 0.0, "> 0")
}

/// `value >= 0`.
pub fn non_negative(name: impl fmt::Display, value: f64) -> Result<(), ParamError> {
    check(name, value, value >= 0.0, ">= 0")
}

/// `lo <= value <= hi`.
pub fn within(name: impl fmt::Display, value: f64, lo: f64, hi: f64) -> Result<(), ParamError> {
    check(name, value, (lo..=hi).contains(&value), format_args!("[{lo}, {hi}]"))
}

//! The four value types (FMI 2.0's base types Real, Integer, Boolean, String; FMI 3.0's Float64,
//! Int32, Boolean, String) and a value of one of them: what a get or a set moves, what a `start`
//! attribute holds. One type for the exporters and the master.

use std::fmt;

/// The `fmi2Get*`/`fmi2Set*` family a variable is accessed through (an Enumeration is an
/// Integer here).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BaseType {
    /// `fmi2Real`, `fmi3Float64`: an f64.
    Real,
    /// `fmi2Integer`, `fmi3Int32`: an i32.
    Integer,
    /// `fmi2Boolean`, `fmi3Boolean`.
    Boolean,
    /// `fmi2String`, `fmi3String`.
    String,
}

impl BaseType {
    /// The type's name, as in `fmi2GetReal` and the `<Real>` element.
    pub fn as_str(self) -> &'static str {
        match self {
            BaseType::Real => "Real",
            BaseType::Integer => "Integer",
            BaseType::Boolean => "Boolean",
            BaseType::String => "String",
        }
    }
}

impl fmt::Display for BaseType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A value of one of the four types.
#[derive(Debug, Clone, PartialEq)]
#[allow(missing_docs)] // the variants are the types
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Value {
    /// The type it is a value of.
    pub fn base_type(&self) -> BaseType {
        match self {
            Value::Real(_) => BaseType::Real,
            Value::Integer(_) => BaseType::Integer,
            Value::Boolean(_) => BaseType::Boolean,
            Value::String(_) => BaseType::String,
        }
    }

    /// As a number (for CSV columns and comparisons); strings have none.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Real(v) => Some(*v),
            Value::Integer(v) => Some(*v as f64),
            Value::Boolean(v) => Some(if *v { 1.0 } else { 0.0 }),
            Value::String(_) => None,
        }
    }
}

/// For people: numbers as Rust prints them, strings quoted.
impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Real(v) => write!(f, "{v}"),
            Value::Integer(v) => write!(f, "{v}"),
            Value::Boolean(v) => write!(f, "{v}"),
            Value::String(v) => write!(f, "{v:?}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_know_their_type_and_number() {
        assert_eq!(Value::Integer(3).base_type(), BaseType::Integer);
        assert_eq!(Value::Boolean(true).as_f64(), Some(1.0));
        assert_eq!(Value::String("a".into()).as_f64(), None);
        assert_eq!(Value::String("a".into()).to_string(), "\"a\"");
        assert_eq!(BaseType::Real.to_string(), "Real");
        assert!(BaseType::Real < BaseType::String);
    }
}

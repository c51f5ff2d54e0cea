//! TOML values as FMI values: a study's parameters, a case file's values and the harness's
//! [`crate::harness::Param`]s are converted to the variable's declared type here, one rule for
//! all (a Real takes an integer, an Integer must fit 32 bits and its FMI 3.0 type, nothing else is
//! coerced).

use crate::model_description::{ScalarVariable, Value, VarType};

/// A TOML value converted to a variable's declared type; `Err` says why not.
pub fn convert_value(var: &ScalarVariable, v: &toml::Value) -> std::result::Result<Value, String> {
    use toml::Value as T;
    let kind = |v: &T| match v {
        T::Float(_) => "a float",
        T::Integer(_) => "an integer",
        T::Boolean(_) => "a boolean",
        T::String(_) => "a string",
        T::Array(_) => "an array",
        T::Table(_) => "a table",
        T::Datetime(_) => "a date",
    };
    match (var.ty, v) {
        (VarType::Real, T::Float(x)) => Ok(Value::Real(*x)),
        (VarType::Real, T::Integer(x)) => Ok(Value::Real(*x as f64)),
        (VarType::Integer | VarType::Enumeration, T::Integer(x)) => {
            let i = i32::try_from(*x).map_err(|_| format!("{x} does not fit a 32-bit Integer"))?;
            // An FMI 3.0 integer type narrower than 32 bits (UInt8, ...) holds fewer.
            var.native.check_int((*x).into()).map_err(|m| format!("`{}`: {m}", var.name))?;
            Ok(Value::Integer(i))
        }
        (VarType::Boolean, T::Boolean(b)) => Ok(Value::Boolean(*b)),
        (VarType::String, T::String(s)) => Ok(Value::String(s.clone())),
        (ty, other) => Err(format!(
            "`{}` is {} {ty} variable; {} is {}",
            var.name,
            if matches!(ty, VarType::Integer | VarType::Enumeration) { "an" } else { "a" },
            other,
            kind(other)
        )),
    }
}

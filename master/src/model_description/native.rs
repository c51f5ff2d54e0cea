//! The C type of a variable's values at the FMU's boundary ([`Native`]): it picks the Get/Set
//! function (`fmi3GetUInt8`, `fmi2GetReal`, ...) and the range of values, while [`VarType`] is
//! the master's value kind the values travel as (f64 for Real, i32 for Integer).
//!
//! FMI 2.0 has four: Real is Float64, Integer and Enumeration are Int32. FMI 3.0 has one per
//! type element (its Enumeration is an Int64). Floats travel as Real; every integer type as
//! Integer (32-bit), exactly: a UInt32, Int64 or UInt64 value outside the 32-bit range is
//! refused where it is read or set, with the variable's name, never rounded.

use super::VarType;

/// The C type of a variable's values (see the module).
#[allow(missing_docs)] // the variants are the FMI 3.0 types of the same name
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Native {
    Float32,
    Float64,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Boolean,
    String,
}

impl Native {
    /// The FMI 3.0 type element of this name (not Binary, Clock nor Enumeration, which have
    /// no native of their own here).
    pub(crate) fn from_fmi3(ty: &str) -> Option<Native> {
        Some(match ty {
            "Float32" => Native::Float32,
            "Float64" => Native::Float64,
            "Int8" => Native::Int8,
            "UInt8" => Native::UInt8,
            "Int16" => Native::Int16,
            "UInt16" => Native::UInt16,
            "Int32" => Native::Int32,
            "UInt32" => Native::UInt32,
            "Int64" => Native::Int64,
            "UInt64" => Native::UInt64,
            "Boolean" => Native::Boolean,
            "String" => Native::String,
            _ => return None,
        })
    }

    /// FMI 3.0's name of the type (`fmi3Get<name>`).
    pub fn name(self) -> &'static str {
        match self {
            Native::Float32 => "Float32",
            Native::Float64 => "Float64",
            Native::Int8 => "Int8",
            Native::UInt8 => "UInt8",
            Native::Int16 => "Int16",
            Native::UInt16 => "UInt16",
            Native::Int32 => "Int32",
            Native::UInt32 => "UInt32",
            Native::Int64 => "Int64",
            Native::UInt64 => "UInt64",
            Native::Boolean => "Boolean",
            Native::String => "String",
        }
    }

    /// The master's value kind the values travel as.
    pub fn kind(self) -> VarType {
        match self {
            Native::Float32 | Native::Float64 => VarType::Real,
            Native::Boolean => VarType::Boolean,
            Native::String => VarType::String,
            _ => VarType::Integer,
        }
    }

    /// The values an integer type holds, `None` for the others.
    pub(crate) fn int_range(self) -> Option<(i128, i128)> {
        Some(match self {
            Native::Int8 => (i8::MIN.into(), i8::MAX.into()),
            Native::UInt8 => (0, u8::MAX.into()),
            Native::Int16 => (i16::MIN.into(), i16::MAX.into()),
            Native::UInt16 => (0, u16::MAX.into()),
            Native::Int32 => (i32::MIN.into(), i32::MAX.into()),
            Native::UInt32 => (0, u32::MAX.into()),
            Native::Int64 => (i64::MIN.into(), i64::MAX.into()),
            Native::UInt64 => (0, u64::MAX.into()),
            _ => return None,
        })
    }

    /// Whether an output of this type may feed an input of type `to`: when every value of
    /// this type is a value of `to`, within one kind (Float32 to Float64, Int8 to Int16,
    /// UInt16 to Int32, ...). Nothing narrows, and nothing crosses kinds (no Int32 to Float64,
    /// no Boolean to Int8): a connection never changes or reinterprets a value.
    pub(crate) fn connects_to(self, to: Native) -> bool {
        if self == to {
            return true;
        }
        match (self.int_range(), to.int_range()) {
            (Some((lo, hi)), Some((lo2, hi2))) => lo2 <= lo && hi <= hi2,
            _ => (self, to) == (Native::Float32, Native::Float64),
        }
    }

    /// `x` as a value of this integer type, or why not (out of its range, or of 32 bits for the
    /// types wider than the master's integers).
    pub(crate) fn check_int(self, x: i128) -> Result<(), String> {
        let (lo, hi) = self.int_range().unwrap_or((i32::MIN.into(), i32::MAX.into()));
        if x < lo || x > hi {
            return Err(format!("{x} is outside the range of {} [{lo}, {hi}]", self.name()));
        }
        if i32::try_from(x).is_err() {
            return Err(format!(
                "{x} does not fit 32 bits: this master moves integers as 32-bit values, and refuses a {} beyond them",
                self.name()
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::Native::*;

    #[test]
    fn connections_only_widen_exactly() {
        assert!(Float32.connects_to(Float64));
        assert!(!Float64.connects_to(Float32));
        assert!(UInt8.connects_to(Int16) && UInt16.connects_to(Int32) && Int32.connects_to(Int64));
        assert!(!Int8.connects_to(UInt64), "a negative Int8 is no UInt64");
        assert!(!UInt32.connects_to(Int32) && !Int64.connects_to(Int32));
        assert!(!Int32.connects_to(Float64) && !Boolean.connects_to(Int8));
    }

    #[test]
    fn integers_beyond_32_bits_are_refused_by_name_of_type() {
        assert!(UInt8.check_int(255).is_ok());
        assert!(UInt8.check_int(256).unwrap_err().contains("range of UInt8"));
        assert!(UInt64.check_int(-1).is_err());
        assert!(Int64.check_int(1 << 40).unwrap_err().contains("32 bits"));
        assert!(UInt32.check_int(i32::MAX.into()).is_ok());
    }
}

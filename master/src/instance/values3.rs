//! FMI 3.0's Get/Set of every numeric type and of arrays, in the master's value kinds: floats
//! as f64 (a Float32 widens exactly, and a value set rounds to the nearest Float32, as fmpy
//! does), integers as i32, checked: a value that does not fit the FMU's type or 32 bits is an
//! error naming the variable, never a wrapped or rounded number.
//!
//! One call moves scalars and whole arrays alike: `nValues` is the number of values of all the
//! value references together, which the caller sizes from the arrays' elements.

use super::*;
use crate::model_description::Native;

/// A read or set through an optional function: the FMU's status, or that it lacks the function.
/// `$vrs` and `$values` are what the trace shows (the buffer as the FMU has it after the call).
macro_rules! call3 {
    ($self:ident, $f:expr, $name:literal, |$fun:ident| $call:expr, $vrs:expr, $values:expr) => {{
        let $fun = $f.ok_or_else(|| $self.missing3($name))?;
        $self.guard($name)?;
        // SAFETY: the invariant of `Instance`; the buffers hold the nValues passed.
        let st = unsafe { $call };
        traced_values!($self, $name, st.0, $vrs, $values);
        $self.check3($name, st)
    }};
}

/// Reads through `fmi3Get<T>` into a buffer of `T`, then converts each value into `out`.
macro_rules! get_as {
    ($self:ident, $f:expr, $name:literal, $t:ty, $vrs:ident, $out:ident, $conv:expr) => {
        get_as!($self, $f, $name, $t, $vrs, $out, $conv, std::convert::identity)
    };
    // `$view`: how the trace shows the buffer.
    ($self:ident, $f:expr, $name:literal, $t:ty, $vrs:ident, $out:ident, $conv:expr, $view:expr) => {{
        let mut buf: Vec<$t> = vec![Default::default(); $out.len()];
        let (vp, nv, bp, nb) = ($vrs.as_ptr(), $vrs.len(), buf.as_mut_ptr(), buf.len());
        call3!($self, $f, $name, |get| get($self.comp, vp, nv, bp, nb), $vrs, $view(&buf[..]))?;
        for (k, (o, x)) in $out.iter_mut().zip(buf).enumerate() {
            *o = $conv(x).map_err(|m: String| $self.unfit($vrs, k, &m))?;
        }
        Ok(())
    }};
}

/// Converts `values` into a buffer of `T`, then sets it through `fmi3Set<T>`.
macro_rules! set_as {
    ($self:ident, $f:expr, $name:literal, $t:ty, $vrs:ident, $values:ident, $conv:expr) => {
        set_as!($self, $f, $name, $t, $vrs, $values, $conv, std::convert::identity)
    };
    // `$view`: how the trace shows the buffer.
    ($self:ident, $f:expr, $name:literal, $t:ty, $vrs:ident, $values:ident, $conv:expr, $view:expr) => {{
        let mut buf: Vec<$t> = Vec::with_capacity($values.len());
        for (k, &x) in $values.iter().enumerate() {
            buf.push($conv(x).map_err(|m: String| $self.unfit($vrs, k, &m))?);
        }
        let (vp, nv, bp, nb) = ($vrs.as_ptr(), $vrs.len(), buf.as_ptr(), buf.len());
        call3!($self, $f, $name, |set| set($self.comp, vp, nv, bp, nb), $vrs, $view(&buf[..]))
    }};
}

/// An integer of an FMU's type as the master's 32-bit integer.
fn narrow<T: Into<i128>>(native: Native) -> impl Fn(T) -> std::result::Result<i32, String> {
    move |x| {
        let x = x.into();
        native.check_int(x).map(|_| x as i32)
    }
}

/// The master's 32-bit integer as a value of an FMU's integer type.
fn widen<T: TryFrom<i32>>(native: Native) -> impl Fn(i32) -> std::result::Result<T, String> {
    move |x| T::try_from(x).map_err(|_| format!("{x} is outside the range of {}", native.name()))
}

impl Instance {
    /// Reads `vrs` of type `native` (FMI 3.0): floats into `reals`, the rest into `ints`
    /// (Booleans as 0 or 1); the slice used holds all the values of all the references.
    pub(super) fn read3(
        &mut self,
        native: Native,
        vrs: &[u32],
        reals: &mut [f64],
        ints: &mut [i32],
    ) -> Result<()> {
        use Native as N;
        let Api::V3(f) = &self.fmu.f else { return Err(self.not3()) };
        match native {
            N::Float64 => {
                let (vp, nv, op, no) = (vrs.as_ptr(), vrs.len(), reals.as_mut_ptr(), reals.len());
                call3!(
                    self,
                    Some(f.get_float64),
                    "fmi3GetFloat64",
                    |get| get(self.comp, vp, nv, op, no),
                    vrs,
                    &*reals
                )
            }
            N::Int32 => {
                let (vp, nv, op, no) = (vrs.as_ptr(), vrs.len(), ints.as_mut_ptr(), ints.len());
                call3!(
                    self,
                    Some(f.get_int32),
                    "fmi3GetInt32",
                    |get| get(self.comp, vp, nv, op, no),
                    vrs,
                    &*ints
                )
            }
            N::Float32 => {
                get_as!(self, f.get_float32, "fmi3GetFloat32", f32, vrs, reals, |x: f32| Ok::<f64, String>(
                    x.into()
                ))
            }
            N::Boolean => {
                get_as!(
                    self,
                    Some(f.get_boolean),
                    "fmi3GetBoolean",
                    u8,
                    vrs,
                    ints,
                    |x: u8| Ok::<i32, String>((x != 0).into()),
                    Bools
                )
            }
            N::Int8 => get_as!(self, f.get_int8, "fmi3GetInt8", i8, vrs, ints, narrow(native)),
            N::UInt8 => get_as!(self, f.get_uint8, "fmi3GetUInt8", u8, vrs, ints, narrow(native)),
            N::Int16 => get_as!(self, f.get_int16, "fmi3GetInt16", i16, vrs, ints, narrow(native)),
            N::UInt16 => get_as!(self, f.get_uint16, "fmi3GetUInt16", u16, vrs, ints, narrow(native)),
            N::UInt32 => get_as!(self, f.get_uint32, "fmi3GetUInt32", u32, vrs, ints, narrow(native)),
            N::Int64 => get_as!(self, f.get_int64, "fmi3GetInt64", i64, vrs, ints, narrow(native)),
            N::UInt64 => get_as!(self, f.get_uint64, "fmi3GetUInt64", u64, vrs, ints, narrow(native)),
            N::String => Ok(()),
        }
    }

    /// Sets `vrs` of type `native` (FMI 3.0) from `reals` (floats) or `ints` (the rest).
    pub(super) fn write3(&mut self, native: Native, vrs: &[u32], reals: &[f64], ints: &[i32]) -> Result<()> {
        use Native as N;
        let Api::V3(f) = &self.fmu.f else { return Err(self.not3()) };
        match native {
            N::Float64 => {
                let (vp, nv, xp, nx) = (vrs.as_ptr(), vrs.len(), reals.as_ptr(), reals.len());
                call3!(
                    self,
                    Some(f.set_float64),
                    "fmi3SetFloat64",
                    |set| set(self.comp, vp, nv, xp, nx),
                    vrs,
                    reals
                )
            }
            N::Int32 => {
                let (vp, nv, xp, nx) = (vrs.as_ptr(), vrs.len(), ints.as_ptr(), ints.len());
                call3!(
                    self,
                    Some(f.set_int32),
                    "fmi3SetInt32",
                    |set| set(self.comp, vp, nv, xp, nx),
                    vrs,
                    ints
                )
            }
            N::Float32 => {
                set_as!(self, f.set_float32, "fmi3SetFloat32", f32, vrs, reals, |x: f64| Ok::<f32, String>(
                    x as f32
                ))
            }
            N::Boolean => {
                set_as!(
                    self,
                    Some(f.set_boolean),
                    "fmi3SetBoolean",
                    u8,
                    vrs,
                    ints,
                    |x: i32| Ok::<u8, String>((x != 0).into()),
                    Bools
                )
            }
            N::Int8 => set_as!(self, f.set_int8, "fmi3SetInt8", i8, vrs, ints, widen(native)),
            N::UInt8 => set_as!(self, f.set_uint8, "fmi3SetUInt8", u8, vrs, ints, widen(native)),
            N::Int16 => set_as!(self, f.set_int16, "fmi3SetInt16", i16, vrs, ints, widen(native)),
            N::UInt16 => set_as!(self, f.set_uint16, "fmi3SetUInt16", u16, vrs, ints, widen(native)),
            N::UInt32 => set_as!(self, f.set_uint32, "fmi3SetUInt32", u32, vrs, ints, widen(native)),
            N::Int64 => set_as!(self, f.set_int64, "fmi3SetInt64", i64, vrs, ints, widen(native)),
            N::UInt64 => set_as!(self, f.set_uint64, "fmi3SetUInt64", u64, vrs, ints, widen(native)),
            N::String => Err(Error::Usage("Strings are set with set_string".into())),
        }
    }

    #[cold]
    fn not3(&self) -> Error {
        Error::Usage(format!("{}: an FMI 3.0 type on an FMI 2.0 FMU", self.env.name))
    }

    #[cold]
    fn missing3(&self, function: &str) -> Error {
        Error::Usage(format!(
            "{}: the FMU does not export {function}, which its variables need",
            self.env.name
        ))
    }

    /// A value that does not fit, named by its variable: the `k`-th value of a call on `vrs`,
    /// counting an array's values.
    #[cold]
    #[inline(never)]
    fn unfit(&self, vrs: &[u32], k: usize, why: &str) -> Error {
        let md = &self.fmu.md;
        let mut at = 0;
        let mut name = format!("value {k}");
        for &vr in vrs {
            let elements: Vec<&ScalarVariable> =
                md.variables.iter().filter(|v| v.value_reference == vr).collect();
            let n = elements.first().and_then(|v| v.element.as_ref()).map_or(1, |e| e.len);
            if k < at + n {
                name = elements.get(k - at).map_or(name, |v| format!("`{}`", v.name));
                break;
            }
            at += n;
        }
        Error::Usage(format!("{}: {name}: {why}", self.env.name))
    }
}

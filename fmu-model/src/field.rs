//! Variables read and written through one field path of the model: the getter and the setter
//! are written once, so they cannot drift apart. Used inside `impl Model for ...` (they name
//! `Self`).

/// A settable variable whose getter and setter are one field path of `Self`:
/// `field!(real "x0", params.q0[0])` is
/// `Variable::<Self>::real("x0", |s| s.params.q0[0]).set_real(|s, x| s.params.q0[0] = x)`.
///
/// The kinds: `real`, `integer`, `boolean`, `string` for fields of those types; `count` for an
/// unsigned field stored as an fmi2Integer (`as` both ways: give it a range that keeps it
/// representable); `choice` for an enum field with `index()` and `from_index()` (e.g. the
/// `models::params::Choice` trait, in scope at the call), written `params.mode: PinMode`; a
/// value outside its range is refused by the declared range before `from_index` sees it. The
/// path may end in one index (`inputs.protrusion[i]`), captured by value. The name is any
/// expression that derefs to `str`.
#[macro_export]
macro_rules! field {
    (real $name:expr, $($f:ident).+ $([$i:expr])?) => {
        $crate::Variable::<Self>::real(&$name, move |s| s.$($f).+ $([$i])?)
            .set_real(move |s, x| s.$($f).+ $([$i])? = x)
    };
    (integer $name:expr, $($f:ident).+ $([$i:expr])?) => {
        $crate::Variable::<Self>::integer(&$name, move |s| s.$($f).+ $([$i])?)
            .set_integer(move |s, x| s.$($f).+ $([$i])? = x)
    };
    (boolean $name:expr, $($f:ident).+ $([$i:expr])?) => {
        $crate::Variable::<Self>::boolean(&$name, move |s| s.$($f).+ $([$i])?)
            .set_boolean(move |s, x| s.$($f).+ $([$i])? = x)
    };
    (string $name:expr, $($f:ident).+ $([$i:expr])?) => {
        $crate::Variable::<Self>::string(&$name, move |s| s.$($f).+ $([$i])?.clone())
            .set_string(move |s, x| s.$($f).+ $([$i])? = x)
    };
    (count $name:expr, $($f:ident).+ $([$i:expr])?) => {
        $crate::Variable::<Self>::integer(&$name, move |s| s.$($f).+ $([$i])? as i32)
            .set_integer(move |s, x| s.$($f).+ $([$i])? = x as _)
    };
    (choice $name:expr, $($f:ident).+ : $ty:ty) => {
        $crate::Variable::<Self>::integer(&$name, |s| s.$($f).+.index())
            .set_integer(|s, x| {
                if let Ok(c) = <$ty>::from_index(x) {
                    s.$($f).+ = c;
                }
            })
    };
}

/// A variable the model declares as data: `declared!(SPEC, real inputs.x)` is the [`field!`] of
/// that kind and path, named `SPEC.name`, with `SPEC`'s unit and bounds (see
/// [`Variable::declared`](crate::Variable::declared)); give it its role (`.input()`). `SPEC` is
/// any value with fields `name` (derefs to `str`), `unit: &'static str` and `bounds` with
/// `xml_min()` and `xml_max()` returning `Option<f64>`, as `models::params::Param` has: this
/// crate knows nothing of the models, so the shape is the contract.
#[macro_export]
macro_rules! declared {
    ($spec:expr, $kind:ident $($path:tt)+) => {{
        let spec = &$spec;
        $crate::field!($kind spec.name, $($path)+).declared(spec.unit, spec.bounds.xml_min(), spec.bounds.xml_max())
    }};
}

/// A fixed parameter the model declares as data: `param!(RotorParams::M, real params.m)` is
/// [`declared!`] as a parameter.
#[macro_export]
macro_rules! param {
    ($($spec_kind_path:tt)+) => {
        $crate::declared!($($spec_kind_path)+).parameter()
    };
}

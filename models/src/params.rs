//! Parameters as data: each parameter's public name, unit and allowed range is declared once, as
//! a [`Param`], next to the model that owns it. The model's `validate()` checks values against
//! it, and the FMU's variable table writes it as the modelDescription `unit`, `min` and `max`,
//! so a master can refuse a bad value before it instantiates anything.

use std::borrow::Cow;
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

/// The static part of a parameter's allowed values, as modelDescription.xml can state it: a
/// closed interval of finite values. A range that depends on other parameters (R_b > R_d) is
/// checked in `validate()` on top of it.
///
/// An open end at zero (`> 0`) is the closed bound `f64::MIN_POSITIVE`, the smallest normal
/// double: the XML has no open bounds, and with this one the XML, the FMU and `validate()` refuse
/// exactly the same values (only subnormals lie between, which no physical parameter takes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Smallest allowed value (`-inf`: unbounded; `f64::MIN_POSITIVE` stands for `> 0`).
    pub min: f64,
    /// Largest allowed value (`inf`: unbounded).
    pub max: f64,
}

impl Bounds {
    /// Any finite value.
    pub(crate) const FINITE: Bounds = Bounds { min: f64::NEG_INFINITY, max: f64::INFINITY };
    /// `> 0`.
    pub(crate) const POSITIVE: Bounds = Bounds { min: f64::MIN_POSITIVE, max: f64::INFINITY };
    /// `>= 0`.
    pub(crate) const NON_NEGATIVE: Bounds = Bounds { min: 0.0, max: f64::INFINITY };

    /// `[min, max]`.
    pub(crate) const fn closed(min: f64, max: f64) -> Bounds {
        Bounds { min, max }
    }

    /// `(0, max]`.
    pub(crate) const fn positive_up_to(max: f64) -> Bounds {
        Bounds { min: f64::MIN_POSITIVE, max }
    }

    /// Finite and within the bounds.
    #[inline]
    pub(crate) fn contains(self, x: f64) -> bool {
        x.is_finite() && x >= self.min && x <= self.max
    }

    /// The XML `min`: none for an unbounded end.
    pub fn xml_min(self) -> Option<f64> {
        self.min.is_finite().then_some(self.min)
    }

    /// The XML `max`: none for an unbounded end.
    pub fn xml_max(self) -> Option<f64> {
        self.max.is_finite().then_some(self.max)
    }
}

impl fmt::Display for Bounds {
    /// In words: `> 0`, `>= 0`, `(0, 1]`, `[1, 3]`, `<= 5`, `finite`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let open = self.min == f64::MIN_POSITIVE;
        match (self.xml_min(), self.xml_max()) {
            (None, None) => f.write_str("finite"),
            (None, Some(hi)) => write!(f, "<= {hi}"),
            (Some(_), None) if open => f.write_str("> 0"),
            (Some(lo), None) => write!(f, ">= {lo}"),
            (Some(_), Some(hi)) if open => write!(f, "(0, {hi}]"),
            (Some(lo), Some(hi)) => write!(f, "[{lo}, {hi}]"),
        }
    }
}

/// One parameter: its FMU variable name, unit (`""` for none) and static range.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The FMU variable name, without the instance (`pin.count`, `pin[3].angle`).
    pub name: Cow<'static, str>,
    /// The modelDescription unit (`""`: no unit attribute).
    pub unit: &'static str,
    /// The static range, written as the XML `min` and `max`.
    pub bounds: Bounds,
}

impl Param {
    pub(crate) const fn new(name: &'static str, unit: &'static str, bounds: Bounds) -> Param {
        Param { name: Cow::Borrowed(name), unit, bounds }
    }

    /// `value` within the bounds, or a [`ParamError`] naming the parameter and the range.
    #[inline]
    pub fn check(&self, value: f64) -> Result<(), ParamError> {
        check(&self.name, value, self.bounds.contains(value), self.bounds)
    }
}

/// A parameter with one entry per pin or per resonance (`pin[i].angle`, `f_res[k]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Indexed {
    /// The name before the index: `pin` in `pin[3].angle`.
    pub stem: &'static str,
    /// The name after the index: `.angle` in `pin[3].angle`.
    pub field: &'static str,
    /// The unit of every entry, as [`Param::unit`].
    pub unit: &'static str,
    /// The static range of every entry.
    pub bounds: Bounds,
}

impl Indexed {
    /// The parameter of entry `i`, counted from 0 (named from 1, as the FMU's variables are).
    pub fn at(&self, i: usize) -> Param {
        let name = format!("{}[{}]{}", self.stem, i + 1, self.field);
        Param { name: Cow::Owned(name), unit: self.unit, bounds: self.bounds }
    }
}

/// A parameter that picks one of a few behaviours, numbered 0, 1, ... (the FMU's Integer).
pub trait Choice: Copy + PartialEq + Sized + 'static {
    /// The parameter's name.
    const NAME: &'static str;
    /// Every choice in index order, with what it does in a few words.
    const ALL: &'static [(Self, &'static str)];
    /// The parameter, with the range of the indices.
    const PARAM: Param = Param::new(Self::NAME, "", Bounds::closed(0.0, (Self::ALL.len() - 1) as f64));

    /// The index of this choice.
    fn index(self) -> i32 {
        self.position() as i32
    }

    /// The choice of index `i`, or an error listing the choices.
    fn from_index(i: i32) -> Result<Self, ParamError> {
        let found = usize::try_from(i).ok().and_then(|i| Self::ALL.get(i));
        found.map(|(c, _)| *c).ok_or_else(|| {
            let mut allowed = String::new();
            for (k, (_, what)) in Self::ALL.iter().enumerate() {
                let sep = match k {
                    0 => "",
                    _ if k + 1 == Self::ALL.len() => " or ",
                    _ => ", ",
                };
                allowed += &format!("{sep}{k} ({what})");
            }
            ParamError { name: Self::NAME.into(), value: f64::from(i), allowed }
        })
    }

    #[doc(hidden)]
    fn position(self) -> usize {
        Self::ALL.iter().position(|(c, _)| *c == self).expect("ALL lists every choice")
    }
}

/// Check `value` is finite and satisfies `ok`; otherwise a [`ParamError`] with `allowed` text.
/// For a range that depends on other values; a static one is a [`Param`].
///
/// Name and range are only turned into text on failure: inputs are checked on every step, so
/// pass `format_args!(..)` rather than `&format!(..)` there.
#[inline]
pub(crate) fn check(
    name: impl fmt::Display,
    value: f64,
    ok: bool,
    allowed: impl fmt::Display,
) -> Result<(), ParamError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(refusal(&name, value, &allowed))
    }
}

// Out of line, so that a passing check is two comparisons where it is inlined.
#[cold]
#[inline(never)]
fn refusal(name: &dyn fmt::Display, value: f64, allowed: &dyn fmt::Display) -> ParamError {
    ParamError { name: name.to_string(), value, allowed: allowed.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_refuse_what_they_say() {
        let e = Param::new("e", "1", Bounds::positive_up_to(1.0));
        assert!(e.check(1.0).is_ok() && e.check(1e-300).is_ok());
        for bad in [0.0, -1.0, 1.0 + 1e-15, f64::NAN, f64::INFINITY] {
            let err = e.check(bad).unwrap_err();
            assert_eq!((err.name.as_str(), err.allowed.as_str()), ("e", "(0, 1]"), "{bad}");
        }
        assert_eq!(Bounds::POSITIVE.to_string(), "> 0");
        assert_eq!(Bounds::NON_NEGATIVE.to_string(), ">= 0");
        assert_eq!(Bounds::closed(1.0, 3.0).to_string(), "[1, 3]");
        assert_eq!(Bounds::FINITE.to_string(), "finite");
        assert!(!Bounds::FINITE.contains(f64::NAN) && Bounds::FINITE.contains(-1e300));
        assert_eq!((Bounds::POSITIVE.xml_min(), Bounds::POSITIVE.xml_max()), (Some(f64::MIN_POSITIVE), None));
        assert_eq!(Bounds::FINITE.xml_min(), None);
    }

    #[test]
    fn indexed_names_count_from_one() {
        let angle = Indexed { stem: "pin", field: ".angle", unit: "rad", bounds: Bounds::FINITE };
        assert_eq!(angle.at(2).name, "pin[3].angle");
        let f = Indexed { stem: "f_res", field: "", unit: "Hz", bounds: Bounds::NON_NEGATIVE };
        assert_eq!(f.at(0).check(-1.0).unwrap_err().name, "f_res[1]");
    }

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Three {
        A,
        B,
        C,
    }

    impl Choice for Three {
        const NAME: &'static str = "three";
        const ALL: &'static [(Self, &'static str)] = &[(Three::A, "a"), (Three::B, "b"), (Three::C, "c")];
    }

    #[test]
    fn choices_round_trip_and_name_the_others() {
        for (k, (c, _)) in Three::ALL.iter().enumerate() {
            assert_eq!((c.index(), Three::from_index(k as i32)), (k as i32, Ok(*c)));
        }
        let err = Three::from_index(3).unwrap_err();
        assert_eq!(err.to_string(), "three = 3 is out of range: allowed 0 (a), 1 (b) or 2 (c)");
        assert!(Three::from_index(-1).is_err());
        assert_eq!(Three::PARAM.bounds, Bounds::closed(0.0, 2.0));
    }
}

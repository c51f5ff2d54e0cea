//! The rules tying a variable's attributes together, the same in FMI 2.0 (section 2.2.7) and
//! FMI 3.0 (section 2.4.7.4): which causality/variability/initial combinations are legal, what
//! `initial` defaults to, which variables carry a `start` value and which are initial unknowns.

use crate::{BaseType, Causality, Initial, Variability};

use Causality as C;
use Variability as V;

/// The `initial` a variable has when its attribute is absent (the default table of section
/// 2.2.7); `None` where `initial` is not defined (inputs, the independent variable).
pub fn default_initial(causality: Causality, variability: Variability) -> Option<Initial> {
    match (causality, variability) {
        (C::Parameter, _) => Some(Initial::Exact),
        (C::CalculatedParameter, _) => Some(Initial::Calculated),
        (C::Output | C::Local, V::Constant) => Some(Initial::Exact),
        (C::Output | C::Local, _) => Some(Initial::Calculated),
        (C::Input | C::Independent, _) => None,
    }
}

/// The `initial` in effect: the attribute as declared (`None` when absent), else the default.
pub fn effective_initial(
    causality: Causality,
    variability: Variability,
    initial: Option<Initial>,
) -> Option<Initial> {
    initial.or(default_initial(causality, variability))
}

/// Whether a causality, a variability and an `initial` attribute (`None` when absent) make a
/// legal variable (the two tables of section 2.2.7).
pub fn legal(causality: Causality, variability: Variability, initial: Option<Initial>) -> bool {
    use Initial::*;
    let allowed: &[Initial] = match (causality, variability) {
        (C::Parameter, V::Fixed | V::Tunable) => &[Exact],
        (C::CalculatedParameter, V::Fixed | V::Tunable) => &[Calculated, Approx],
        (C::Input, V::Discrete | V::Continuous) | (C::Independent, V::Continuous) => &[],
        (C::Output | C::Local, V::Constant) => &[Exact],
        (C::Local, V::Fixed | V::Tunable) => &[Calculated, Approx],
        (C::Output | C::Local, V::Discrete | V::Continuous) => &[Calculated, Exact, Approx],
        _ => return false,
    };
    initial.is_none_or(|i| allowed.contains(&i))
}

/// Whether a variable of this base type may have `variability` (only a Real is continuous).
pub fn variability_fits(ty: BaseType, variability: Variability) -> bool {
    variability != V::Continuous || ty == BaseType::Real
}

/// Whether the variable must carry a `start` value: inputs, and `initial` exact or approx.
pub fn requires_start(causality: Causality, variability: Variability, initial: Option<Initial>) -> bool {
    causality == C::Input
        || matches!(
            effective_initial(causality, variability, initial),
            Some(Initial::Exact | Initial::Approx)
        )
}

/// Whether the variable may carry a `start` value at all: not when `initial` is calculated, nor
/// on the independent variable.
pub fn may_carry_start(causality: Causality, variability: Variability, initial: Option<Initial>) -> bool {
    causality != C::Independent
        && effective_initial(causality, variability, initial) != Some(Initial::Calculated)
}

/// Whether the variable takes its value from outside the FMU as an input or a parameter: of an
/// alias set (variables sharing a value reference) at most one may (section 2.2.7).
pub fn set_from_outside(causality: Causality) -> bool {
    matches!(causality, C::Input | C::Parameter)
}

/// Whether the variable is an initial unknown of `<ModelStructure>` in co-simulation (section
/// 2.2.8): outputs with `initial` approx or calculated, and calculated parameters.
pub fn initial_unknown(causality: Causality, variability: Variability, initial: Option<Initial>) -> bool {
    (causality == C::Output
        && matches!(
            effective_initial(causality, variability, initial),
            Some(Initial::Approx | Initial::Calculated)
        ))
        || causality == C::CalculatedParameter
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The combinations table of section 2.2.7 with default initials: the legal ones are
    /// numbered (1) to (15) in the standard.
    #[test]
    fn fifteen_combinations_are_legal() {
        let mut n = 0;
        for &c in Causality::ALL {
            for &v in Variability::ALL {
                if legal(c, v, None) {
                    n += 1;
                    // A default initial is always allowed explicitly too.
                    assert!(default_initial(c, v).is_none_or(|i| legal(c, v, Some(i))), "{c} {v}");
                }
            }
        }
        assert_eq!(n, 15);
        assert!(!legal(C::Parameter, V::Continuous, None));
        assert!(!legal(C::Input, V::Continuous, Some(Initial::Exact)));
        assert!(!legal(C::Parameter, V::Fixed, Some(Initial::Calculated)));
        assert!(legal(C::CalculatedParameter, V::Tunable, Some(Initial::Approx)));
        assert!(!legal(C::Local, V::Fixed, Some(Initial::Exact)));
        assert!(legal(C::Output, V::Discrete, Some(Initial::Exact)));
    }

    #[test]
    fn start_values_follow_initial() {
        assert!(requires_start(C::Input, V::Continuous, None));
        assert!(requires_start(C::Parameter, V::Fixed, None));
        assert!(!requires_start(C::Output, V::Continuous, None));
        assert!(!may_carry_start(C::Output, V::Continuous, Some(Initial::Calculated)));
        assert!(may_carry_start(C::Output, V::Continuous, Some(Initial::Approx)));
        assert!(!may_carry_start(C::Independent, V::Continuous, None));
    }
}

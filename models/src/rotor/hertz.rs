//! Hertz contact of a pin's spherical tip on the disc's rim (docs/model.md, 7.3 contact
//! stiffness): the stiffness K of F = K δ^1.5 from the radii and the elastic constants, and the
//! peak contact pressure of a force.
//!
//! The tip (radius R_t) touches the rim (radius R_d, axis along z): the relative curvatures are
//! 1/R_t + 1/R_d in the disc's plane and 1/R_t along its axis, so R' = 1/(1/R_t + 1/R_d),
//! R'' = R_t, and the equivalent radius R_e = √(R' R'') (Johnson, Contact Mechanics, 4.2; the
//! ellipse's axis ratio is (R''/R')^(2/3) ≈ 1.06 for the rig, where the circular formulas with R_e
//! are within 1 %). With 1/E* = (1 − ν_p²)/E_p + (1 − ν_d²)/E_d:
//! K = (4/3) E* √R_e and p_0 = (6 F E*² / (π³ R_e²))^(1/3). First yield, below the surface, at
//! p_0 = 1.60 Y for ν = 0.3 (von Mises; Johnson 6.2).

use crate::params::{Bounds, Param, ParamError};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Young's modulus of the default steel pins, Pa.
pub(crate) const PIN_E: f64 = 200e9;
/// Diameter of the default pins (0.375 in), m.
pub(crate) const PIN_DIAMETER: f64 = 0.375 * 0.0254;

/// p_0 / Y at the first yield of a Hertz point contact (ν = 0.3, von Mises).
pub(crate) const YIELD_PRESSURE_RATIO: f64 = 1.60;

/// Geometry and materials of the pin tip and the disc rim (SI units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hertz {
    /// `pin.tip_radius`: radius of the pin's spherical tip, m (the pin's own radius, 0.1875 in).
    pub tip_radius: f64,
    /// `pin.E`: Young's modulus of the pin, Pa (steel).
    pub e_pin: f64,
    /// `pin.nu`: Poisson's ratio of the pin (steel, 0.3).
    pub nu_pin: f64,
    /// `disc.E`: Young's modulus of the disc, Pa (steel).
    pub e_disc: f64,
    /// `disc.nu`: Poisson's ratio of the disc (steel, 0.3).
    pub nu_disc: f64,
    /// `pin.yield_strength`: tensile yield strength Y of the softer body, Pa (350 MPa: a
    /// cold-drawn low-carbon steel; the seed names none).
    pub yield_strength: f64,
}

impl Default for Hertz {
    fn default() -> Self {
        Hertz {
            tip_radius: PIN_DIAMETER / 2.0,
            e_pin: PIN_E,
            nu_pin: 0.3,
            e_disc: 200e9,
            nu_disc: 0.3,
            yield_strength: 350e6,
        }
    }
}

impl Hertz {
    /// Declaration of [`Self::tip_radius`], R_t, m.
    pub const TIP_RADIUS: Param = Param::new("pin.tip_radius", "m", Bounds::POSITIVE);
    /// Declaration of [`Self::e_pin`], Pa.
    pub const E_PIN: Param = Param::new("pin.E", "Pa", Bounds::POSITIVE);
    /// Declaration of [`Self::nu_pin`]; at most 0.5, the incompressible limit.
    pub const NU_PIN: Param = Param::new("pin.nu", "", Bounds::closed(0.0, 0.5));
    /// Declaration of [`Self::e_disc`], Pa.
    pub const E_DISC: Param = Param::new("disc.E", "Pa", Bounds::POSITIVE);
    /// Declaration of [`Self::nu_disc`]; at most 0.5, the incompressible limit.
    pub const NU_DISC: Param = Param::new("disc.nu", "", Bounds::closed(0.0, 0.5));
    /// Declaration of [`Self::yield_strength`], Y, Pa.
    pub const YIELD: Param = Param::new("pin.yield_strength", "Pa", Bounds::POSITIVE);

    /// Refuse values outside their ranges.
    pub(crate) fn validate(&self) -> Result<(), ParamError> {
        Self::TIP_RADIUS.check(self.tip_radius)?;
        Self::E_PIN.check(self.e_pin)?;
        Self::NU_PIN.check(self.nu_pin)?;
        Self::E_DISC.check(self.e_disc)?;
        Self::NU_DISC.check(self.nu_disc)?;
        Self::YIELD.check(self.yield_strength)
    }

    /// The contact modulus E*, Pa.
    pub(crate) fn modulus(&self) -> f64 {
        1.0 / ((1.0 - self.nu_pin * self.nu_pin) / self.e_pin
            + (1.0 - self.nu_disc * self.nu_disc) / self.e_disc)
    }

    /// The equivalent radius R_e of the tip on a rim of radius `r_disc`, m.
    pub fn radius(&self, r_disc: f64) -> f64 {
        let r1 = 1.0 / (1.0 / self.tip_radius + 1.0 / r_disc);
        (r1 * self.tip_radius).sqrt()
    }

    /// K of F = K δ^1.5, N/m^1.5.
    pub fn stiffness(&self, r_disc: f64) -> f64 {
        4.0 / 3.0 * self.modulus() * self.radius(r_disc).sqrt()
    }

    /// Peak contact pressure p_0 under the normal force `force`, Pa.
    pub(crate) fn peak_pressure(&self, force: f64, r_disc: f64) -> f64 {
        let (e, r) = (self.modulus(), self.radius(r_disc));
        (6.0 * force.max(0.0) * e * e / (PI.powi(3) * r * r)).cbrt()
    }

    /// A peak pressure `p0` (Pa, from [`Hertz::peak_pressure`]) over the pressure of first
    /// yield, 1.60 Y: above 1 the pin (or the rim) yields.
    pub(crate) fn yield_ratio(&self, p0: f64) -> f64 {
        p0 / (YIELD_PRESSURE_RATIO * self.yield_strength)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rig's pin (0.375 in, tip radius 4.7625 mm) on the 50 mm disc, steel on steel, by
    /// hand: E* = 200e9 / (2 · 0.91) = 1.0989e11 Pa; R' = 1 / (1/4.7625 + 1/50) mm = 4.3483 mm,
    /// R_e = √(4.3483 · 4.7625) mm = 4.5506 mm; K = 4/3 · 1.0989e11 · √4.5506e-3 = 9.884e9 N/m^1.5.
    #[test]
    fn rig_pin_on_the_disc_by_hand() {
        let h = Hertz::default();
        assert!((h.modulus() - 1.0989e11).abs() < 1e-4 * 1.0989e11);
        assert!((h.radius(0.05) - 4.5506e-3).abs() < 1e-4 * 4.5506e-3);
        assert!((h.stiffness(0.05) - 9.884e9).abs() < 1e-3 * 9.884e9, "{}", h.stiffness(0.05));
        // p_0 = 3 F / (2 π a²) with a = (3 F R_e / (4 E*))^(1/3): the same, written the other way.
        let f = 1500.0;
        let a = (3.0 * f * h.radius(0.05) / (4.0 * h.modulus())).cbrt();
        let p0 = 3.0 * f / (2.0 * PI * a * a);
        assert!((h.peak_pressure(f, 0.05) - p0).abs() < 1e-9 * p0);
        // 1500 N on that tip: 2.0 GPa, far above 1.6 x 350 MPa.
        assert!(h.yield_ratio(h.peak_pressure(f, 0.05)) > 3.0);
    }
}

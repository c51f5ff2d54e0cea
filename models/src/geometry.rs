//! Pin geometry in the retainer bearing (docs/model.md, pin geometry): minimum protrusion and the free region.
//!
//! All lengths in m, angles in rad. Pins are points at angle `a_i` and radius `R_b - L_i`
//! (the tip radius). These are the rigid-contact formulas; the plant's own gap functions
//! ([`crate::rotor::penetrations`]) agree with them to round-off (oracle O5).

use std::f64::consts::PI;

/// Radial clearance r0 = R_b - R_d.
pub fn gap(r_disc: f64, r_bearing: f64) -> f64 {
    r_bearing - r_disc
}

/// Rounding allowance on a length compared with the gap, in units of the largest length the
/// comparison involves ([`within_gap`]).
pub(crate) const GAP_ULPS: f64 = 16.0;

/// Whether `length <= gap` up to rounding: `length <= gap + GAP_ULPS * EPSILON * scale`, where
/// `scale` is the largest length the two numbers were computed from (R_b for the rotor's
/// r0 = R_b - R_d; the gap itself where it is given as a number).
///
/// Why: the gap and a pin's full stroke reach the same length by different roundings. With
/// R_b = 0.055 and R_d = 0.05, r0 = 0.0049999999999999975, while 800 steps of 6.25 um give
/// 0.005000000000000001; R_b - R_d alone carries up to 1 ulp of R_b (8 ulps of r0). A
/// length within 16 ulps of R_b (2e-16 m here) of the gap is the gap: the rotor clamps it to r0.
pub(crate) fn within_gap(length: f64, gap: f64, scale: f64) -> bool {
    length <= gap + GAP_ULPS * f64::EPSILON * scale.abs().max(gap.abs())
}

/// Tip radius rho = R_b - L of a pin protruding L beyond the wall.
pub fn tip_radius(r_bearing: f64, protrusion: f64) -> f64 {
    r_bearing - protrusion
}

/// L_min = R_b - r0 cos(pi/N) - sqrt(R_d^2 - r0^2 sin^2(pi/N)): the shortest protrusion of N equal,
/// equally spaced pins that keeps the disc centre off the wall (it touches two pins and the wall at
/// the midpoint between neighbours). Only N >= 3 protects the wall without pinching the centred disc
/// (for N = 2 the tip radius comes out below R_d). Returns NaN for N = 0 or when r0 >= R_d.
pub fn min_protrusion(r_disc: f64, r_bearing: f64, n: usize) -> f64 {
    if n == 0 {
        return f64::NAN;
    }
    let r0 = gap(r_disc, r_bearing);
    let (s, c) = (PI / n as f64).sin_cos();
    let disc = r_disc * r_disc - r0 * r0 * s * s;
    if disc < 0.0 {
        return f64::NAN;
    }
    r_bearing - r0 * c - disc.sqrt()
}

/// Equally spaced pin angles 2 pi i / N, i = 0..N (the default layout starts at 0 rad).
pub fn equal_pin_angles(n: usize) -> Vec<f64> {
    (0..n).map(|i| 2.0 * PI * i as f64 / n as f64).collect()
}

/// Distance from the bearing centre, along the ray at angle `phi`, at which a disc centre first
/// touches something (rigid contacts): min(r0, min_i [rho_i cos D_i - sqrt(R_d^2 - rho_i^2 sin^2 D_i)]),
/// D_i = phi - a_i, where pin i only counts when rho_i |sin D_i| < R_d and the bracket is >= 0.
/// `protrusions[i]` belongs to `angles[i]` (the shorter slice sets the pin count).
pub fn free_radius(phi: f64, r_disc: f64, r_bearing: f64, angles: &[f64], protrusions: &[f64]) -> f64 {
    let mut r = gap(r_disc, r_bearing);
    for (&a, &l) in angles.iter().zip(protrusions) {
        let rho = tip_radius(r_bearing, l);
        let (s, c) = (phi - a).sin_cos();
        let h = rho * s;
        if h.abs() >= r_disc {
            continue;
        }
        let b = rho * c - (r_disc * r_disc - h * h).sqrt();
        if b >= 0.0 {
            r = r.min(b);
        }
    }
    r
}

/// [`free_radius`] with every pin at the same protrusion.
pub fn free_radius_uniform(phi: f64, r_disc: f64, r_bearing: f64, angles: &[f64], protrusion: f64) -> f64 {
    let l = vec![protrusion; angles.len()];
    free_radius(phi, r_disc, r_bearing, angles, &l)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn appendix_a_four_pins() {
        let l = min_protrusion(0.05, 0.055, 4);
        assert!((l - 1.58962e-3).abs() < 6e-9, "{l}");
        let a = equal_pin_angles(4);
        // At L_min the 45 deg corner reaches the wall exactly.
        assert!((free_radius_uniform(PI / 4.0, 0.05, 0.055, &a, l) - 0.005).abs() < 1e-15);
    }

    /// Issue 19: the pins' full stroke (800 steps of lead 1.25 mm x 1.8 deg / 2 pi) is the
    /// rotor's r0 = R_b - R_d up to rounding, in whichever order the roundings fall; a length
    /// 1e-15 m above r0 is not.
    #[test]
    fn full_stroke_is_within_the_gap() {
        let r0 = gap(0.05, 0.055);
        let step = 1.25e-3 * 1.8_f64.to_radians() / (2.0 * PI);
        let stroke = 800.0 * step;
        assert!(stroke > r0, "the case of issue 19: {stroke} > {r0}");
        assert!(within_gap(stroke, r0, 0.055));
        assert!(within_gap(r0, stroke, stroke));
        assert!(!within_gap(r0 + 1e-15, r0, 0.055));
    }
}

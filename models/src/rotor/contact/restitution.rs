//! The restitution contact law (`contact.law = 1`): Hunt-Crossley with the damping that gives
//! the coefficient of restitution exactly.
//!
//! Law: N = max(0, K delta^n (1 + D delta_dot)), D = alpha(e) / v_in, v_in the penetration rate
//! when the contact began (located by the integrator, kept in its state).
//!
//! Which alpha. For a point mass m hitting the contact head-on (no other force),
//! m v dv/d delta = -K delta^n (1 + D v). Separating, v dv / (1 + D v) = -(K/m) delta^n d delta;
//! the right side integrates to zero from onset (delta = 0, v = v_in) to release (delta = 0,
//! v = -e v_in), so with phi(u) = u - ln(1 + u):
//!
//! ```text
//!     phi(alpha) = phi(-e alpha),   alpha = D v_in,
//! ```
//!
//! independent of n, K and m: this is the exact restitution of the Hunt-Crossley model
//! (Carvalho & Martins, "Exact restitution and generalizations for the Hunt-Crossley contact
//! model", Mech. Mach. Theory 139 (2019) 174-194). The root with alpha > 0 lies in (0, 1/e), so
//! 1 + D v = 1 - e alpha > 0 at release: the force of an isolated impact never turns tensile and
//! the clip N >= 0 does not act (no sticking). Near e = 1, alpha = 3(1 - e)/2 + O((1 - e)^2),
//! Hunt and Crossley's own value.
//!
//! The closed forms in use are approximations of this root: Lankarani-Nikravesh (1990),
//! alpha = 3(1 - e^2)/4, and Flores et al. (2011), alpha = 8(1 - e)/(5 e). Both are derived for
//! Hertz (n = 1.5) but, as the root shows, n does not enter; their errors come from their
//! energy-balance approximations. Restitution they actually give (from the root equation), for
//! e = 0.3 / 0.5 / 0.7 / 0.9: Flores 0.256 / 0.470 / 0.683 / 0.894 (-15 % at e = 0.3),
//! Lankarani-Nikravesh 0.684 / 0.725 / 0.796 / 0.913 (it assumes e near 1). Neither meets the 2 %
//! the oracles ask over e in [0.3, 1], so the root is solved here, once per plant (a few Newton
//! steps).

use super::law::{spring_cap, NormalLaw, Slopes, CAP_FRACTION};
use std::f64::consts::PI;

/// Constants of the restitution law for one kind of contact, and the damping D of one contact's
/// impact once [`NormalLaw::at_onset`] gave it its onset speed.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Restitution {
    /// K of K delta^n, N/m^n.
    k: f64,
    /// The exponent n.
    n: f64,
    /// alpha(e) = D v_in ([`restitution_alpha`]), solved once per plant.
    alpha: f64,
    /// D = alpha / v_in, s/m: 0 (undamped) until an onset is known.
    d: f64,
    /// The onset cap at n = 1 (then independent of the approach speed).
    cap: f64,
}

impl Restitution {
    /// The law K delta^n with restitution `e` on the disc's mass `m`, no onset known.
    pub(crate) fn new(k: f64, n: f64, e: f64, m: f64) -> Restitution {
        Restitution { k, n, alpha: restitution_alpha(e), d: 0.0, cap: spring_cap(m, k) }
    }

    /// d(K delta^n)/d delta at `delta` >= 0 (exact k at n = 1).
    #[inline(always)]
    fn stiffness_at(&self, delta: f64) -> f64 {
        if self.n == 1.0 {
            self.k
        } else {
            self.k * self.n * delta.powf(self.n - 1.0)
        }
    }

    /// delta* = ((n + 1) m v^2 / (2 K))^(1/(n + 1)) is the undamped impact's depth, and pi delta*/v
    /// its duration scale. Out of line: kept off the per-step path of n = 1 (an inlined powf gets
    /// hoisted).
    #[inline(never)]
    fn power_law_cap(&self, m: f64, v: f64) -> f64 {
        let (k, n) = (self.k, self.n);
        if k <= 0.0 {
            return f64::INFINITY;
        }
        let v = v.max(V_IN_MIN);
        let depth = ((n + 1.0) * m * v * v / (2.0 * k)).powf(1.0 / (n + 1.0));
        CAP_FRACTION * PI * depth / v
    }
}

impl NormalLaw for Restitution {
    /// D = alpha / v_in, with v_in floored at [`V_IN_MIN`].
    #[inline(always)]
    fn at_onset(self, v_in: f64) -> Self {
        Restitution { d: self.alpha / v_in.max(V_IN_MIN), ..self }
    }

    /// Undamped (e = 1, alpha = 0), D stays 0 whatever the onset.
    #[inline(always)]
    fn remembers_onset(&self) -> bool {
        self.alpha != 0.0
    }

    #[inline(always)]
    fn exponent(&self) -> f64 {
        self.n
    }

    #[inline(always)]
    fn normal(&self, delta: f64, ddot: f64) -> (f64, f64) {
        // Linear (n = 1), the elastic force goes on into tension past release, as the linear
        // law's does (see `past_release`); K delta^n is clipped at delta = 0.
        let fe = if self.n == 1.0 { self.k * delta } else { self.k * pow_n(delta.max(0.0), self.n) };
        // fe (1 + D delta_dot) with the factor clipped first: apart and receding fast, both
        // factors are negative and their product must not push.
        (fe, (fe * (1.0 + self.d * ddot).max(0.0)).max(0.0))
    }

    #[inline(always)]
    fn rate(&self, delta: f64, ddot: f64, ddot2: f64, fe: f64) -> f64 {
        self.stiffness_at(delta) * ddot * (1.0 + self.d * ddot) + fe * self.d * ddot2
    }

    #[inline(always)]
    fn slopes(&self, delta: f64, ddot: f64) -> Slopes {
        let dp = delta.max(0.0);
        // The elastic force as `normal` has it (continued past release when linear).
        let fe = self.normal(delta, ddot).0;
        let ke = self.stiffness_at(dp);
        let g = 1.0 + self.d * ddot;
        if delta < 0.0 && g <= 0.0 {
            // Apart and receding faster than 1/D: the continued force is 0 (see `past_release`).
            return Slopes { fe, ke, nraw: 0.0, a: 0.0, b: 0.0 };
        }
        Slopes { fe, ke, nraw: fe * g, a: ke * g, b: fe * self.d }
    }

    #[inline(always)]
    fn energy(&self, delta: f64) -> f64 {
        self.k * pow_n(delta, self.n + 1.0) / (self.n + 1.0)
    }

    /// At n = 1 the linear law's pi sqrt(m/K), any v; else pi delta*/v, which is the same at
    /// n = 1 (see [`Restitution::power_law_cap`]).
    #[inline]
    fn onset_cap(&self, m: f64, v: f64) -> f64 {
        if self.n == 1.0 {
            self.cap
        } else {
            self.power_law_cap(m, v)
        }
    }

    /// Linear (n = 1): K delta (1 + D delta_dot), continued into tension, so that an integrator
    /// trial past a release sees no kink (with it, pins at zero clearance chattered the step
    /// size down to 5e-15 s; issue 32 item 7). Unlike the linear dashpot, this force is zero at
    /// delta = 0 whatever the rate, so the continuation meets the law at the release. Where
    /// 1 + D delta_dot <= 0 the law is already 0 on both sides, and stays so. At n > 1 the force
    /// has no kink at delta = 0: nothing to continue.
    #[inline(always)]
    fn past_release(&self, delta: f64, ddot: f64) -> Option<f64> {
        (self.n == 1.0).then(|| self.k * delta * (1.0 + self.d * ddot).max(0.0))
    }
}

/// x^n, exact for the default n = 1.
#[inline(always)]
fn pow_n(x: f64, n: f64) -> f64 {
    if n == 1.0 {
        x
    } else {
        x.powf(n)
    }
}

/// Lowest onset speed used in D = alpha / v_in, m/s. A contact that starts with a vanishing or
/// negative penetration rate (a graze, a rolling disc, a pin moved into a resting disc) has no
/// impact speed; below this floor it is damped as an impact at this speed would be. The oracles'
/// slowest impact is 0.01 m/s.
pub(crate) const V_IN_MIN: f64 = 1e-4;

/// phi(u) = u - ln(1 + u), u > -1.
fn phi(u: f64) -> f64 {
    u - u.ln_1p()
}

/// h(a) / a^2 with h(a) = phi(a) - phi(-e a), and its derivative. h has a double root at 0 and
/// cancels badly there (e near 1 puts the root near 0), so for small a it is summed as the series
/// h / a^2 = sum_{k >= 2} (-1)^k a^(k-2) (1 - (-e)^k) / k.
fn scaled_gap(a: f64, e: f64) -> (f64, f64) {
    if a < 0.5 {
        let ln_e = e.ln();
        let (mut g, mut dg, mut p) = (0.0, 0.0, 1.0);
        for k in 2..200 {
            // 1 - (-e)^k, the even case without cancellation for e near 1.
            let c = if k % 2 == 1 { 1.0 + e.powi(k) } else { -(k as f64 * ln_e).exp_m1() };
            let term = if k % 2 == 0 { c } else { -c } / k as f64;
            g += term * p;
            if k > 2 {
                dg += term * (k - 2) as f64 * p / a;
            }
            p *= a;
            if p < 1e-17 && k > 3 {
                break;
            }
        }
        (g, dg)
    } else {
        let h = phi(a) - phi(-e * a);
        let dh = a / (1.0 + a) - e * e * a / (1.0 - e * a);
        let g = h / (a * a);
        (g, (dh - 2.0 * a * g) / (a * a))
    }
}

/// alpha = D v_in of the Hunt-Crossley law whose head-on impact rebounds with restitution `e`
/// (in (0, 1]; 0 at e = 1): the root in (0, 1/e) of phi(alpha) = phi(-e alpha).
pub(crate) fn restitution_alpha(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    // h / a^2 is > 0 on (0, root) and < 0 on (root, 1/e): Newton, kept inside the bracket by
    // bisection. 1 to 7 iterations for e in [0.3, 1).
    let (mut lo, mut hi) = (0.0, 1.0 / e);
    // Hunt-Crossley's value near e = 1, with the next order.
    let mut a = (1.5 * (1.0 - e * e) / (1.0 + e * e * e)).min(0.5 * hi);
    for _ in 0..200 {
        let (g, dg) = scaled_gap(a, e);
        if g > 0.0 {
            lo = a;
        } else {
            hi = a;
        }
        let next = a - g / dg;
        if (next - a).abs() <= 1e-14 * a {
            return next;
        }
        a = if lo < next && next < hi { next } else { 0.5 * (lo + hi) };
    }
    a
}

/// Restitution of a head-on impact under the Hunt-Crossley law with damping `alpha` = D v_in
/// (the inverse of `restitution_alpha`): the root in (0, 1/alpha) of phi(-e alpha) = phi(alpha).
pub fn restitution_of_alpha(alpha: f64) -> f64 {
    if alpha <= 0.0 {
        return 1.0;
    }
    // phi(-b) increases from 0 to infinity on b in (0, 1): bisection on b = e alpha.
    let target = phi(alpha);
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..200 {
        let b = 0.5 * (lo + hi);
        if phi(-b) < target {
            lo = b;
        } else {
            hi = b;
        }
    }
    0.5 * (lo + hi) / alpha
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The root inverts the restitution it was solved for, and near e = 1 it is Hunt and
    /// Crossley's 3(1 - e)/2.
    #[test]
    fn alpha_gives_its_restitution() {
        for e in [0.05, 0.3, 0.5, 0.7, 0.9, 0.95, 0.999] {
            let a = restitution_alpha(e);
            assert!(a > 0.0 && e * a < 1.0, "e = {e}: alpha = {a}");
            let back = restitution_of_alpha(a);
            assert!((back - e).abs() < 1e-9 * e.max(1e-3), "e = {e}: alpha {a} gives {back}");
        }
        let e: f64 = 1.0 - 1e-6;
        assert!((restitution_alpha(e) / (1.5 * (1.0 - e)) - 1.0).abs() < 1e-5);
        assert_eq!(restitution_alpha(1.0), 0.0);
        // At low e the root is 1/e less exp(-1 - phi(1/e)): 1/e itself in floating point.
        assert!((restitution_alpha(1e-3) * 1e-3 - 1.0).abs() < 1e-15);
    }

    /// The figures quoted in the module documentation for the closed forms.
    #[test]
    fn closed_forms_miss_at_low_restitution() {
        let flores = |e: f64| restitution_of_alpha(8.0 * (1.0 - e) / (5.0 * e));
        let ln = |e: f64| restitution_of_alpha(0.75 * (1.0 - e * e));
        assert!((flores(0.3) - 0.256).abs() < 1e-3, "{}", flores(0.3));
        assert!((flores(0.5) - 0.470).abs() < 1e-3, "{}", flores(0.5));
        assert!((flores(0.7) - 0.683).abs() < 1e-3, "{}", flores(0.7));
        assert!((flores(0.9) - 0.894).abs() < 1e-3, "{}", flores(0.9));
        for (e, v) in [(0.3, 0.684), (0.5, 0.725), (0.7, 0.796), (0.9, 0.913)] {
            assert!((ln(e) - v).abs() < 1e-3, "e = {e}: {}", ln(e));
        }
    }
}

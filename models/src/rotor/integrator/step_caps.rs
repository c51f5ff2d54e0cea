//! The bounds a contact puts on the step: no step jumps over a contact it approaches
//! ([`Integrator::no_tunnel`]), the step after an onset is one onset cap, and the steps in a
//! power-law contact are graded toward its onset and release ([`Integrator::grade`]).

use super::{Integrator, Method, Plant, NC, Y};

/// Longest step, in onset caps, that may cross into a contact it approaches fast (see
/// `Integrator::no_tunnel`).
const SEEN_CAPS: f64 = 40.0;
/// Shortest step the no-tunnel bound allows, in onset caps: the event search's quarter-step
/// samples then still land inside every impact (which lasts ~20 caps).
const TUNNEL_FLOOR_CAPS: f64 = 4.0;
/// Fraction of a quarter gap that B may travel in a step for the contact to count as far
/// (see `Integrator::no_tunnel`): the margin keeps the exact bounds' roundings on the far side.
const FAR_SPARE: f64 = 0.99;
/// c of the graded steps' c rtol^(1/6) (0.15 at rtol 1e-8), measured on head-on Hertz impacts.
const GRADE_C: f64 = 3.2;
/// Floor of the graded steps in onset caps, times rtol^(1/(n+1)).
const GRADE_FLOOR_CAPS: f64 = 10.0;

impl Integrator {
    /// A step that cannot jump over a contact. A penetration grows at most as fast as the
    /// disc centre moves (d delta / dt = n . v_B), so a step in which B travels less than the
    /// smallest gap cannot reach a contact it does not touch: the event search then sees every
    /// onset on the dense output instead of trusting its samples to fall inside a 55 us pin
    /// impact. The step keeps B's travel |v| h + |a| h^2 / 2 (speed and acceleration at the
    /// start) within half the gap, but is never cut below four onset caps: the search's
    /// quarter-step samples then still land inside every impact (which lasts ~20 caps); only a
    /// graze shorter than one cap, whose impulse is negligible, can fall between them.
    ///
    /// Also returns the clear horizon: how long B stays, by the same estimates, within a
    /// quarter of every open gap (infinite with no contact). A step no longer than it, taken with
    /// no contact located, cannot end or pass a contact with a margin of 2 over the bound, so the
    /// event search can skip it (a free-flight step far from the wall and the pins).
    ///
    /// `h_max` is the step the bound may cut: a contact whose gap B cannot near within a
    /// quarter in `h_max` (with 1 % to spare, from squared distances) bounds neither value below
    /// `h_max` and is passed over without its square roots.
    pub(super) fn no_tunnel(&self, plant: &Plant, y: &Y, f: &Y, h_max: f64) -> (f64, f64) {
        if !plant.contacts {
            return (f64::INFINITY, f64::INFINITY);
        }
        let (v2, a) = (y[3] * y[3] + y[4] * y[4], (f[3] * f[3] + f[4] * f[4]).sqrt());
        let v = v2.sqrt();
        let far = (v * h_max + 0.5 * a * h_max * h_max) * (4.0 / FAR_SPARE);
        let (mut h, mut clear) = (f64::INFINITY, f64::INFINITY);
        for j in 0..NC {
            if self.active[j] || plant.clear_by(j, y[0], y[1], far) {
                continue;
            }
            let Some((gap, rate, w)) = plant.gap_rate(j, y) else { continue };
            let half_gap = 0.5 * gap.max(0.0);
            let travel = time_to_cover(half_gap, v, a);
            // The penetration itself: g(t) <= g(0) + rate t + acc t^2 / 2 with its rate n . v and
            // |g''| = |n . a + w (|v|^2 - rate^2)| <= |a| + |w| |v|^2 (d n / dt = w (I - n n^T) v),
            // so the step keeps g below -half_gap; far sharper than the travel of B when B moves
            // across or away from the contact (after a release).
            let acc = a + w.abs() * v2;
            let along = time_to_cover(half_gap, rate, acc);
            // A fast approach may cross the contact within the step: the trial integrates the
            // field of the current contact set (the contact absent), so its dense output runs on
            // into the obstacle, where it stays for at least 2 g_c / acc after crossing at the
            // rate g_c >= sqrt(rate^2 - 2 acc gap); the event search's quarter-step samples see
            // that when h / 4 is below it, and the step is redone to end on the onset. Half of
            // that bound is taken, and at most SEEN_CAPS onset caps: the onset is located on the
            // trial's dense output, whose error grows with the step (at 1 ms steps the located
            // time was off by ~1e-8 s, at 40 caps it is at the step's own error). Only in DOPRI5
            // (dense output of order 4): RODAS5's cubic Hermite located the S8 wall onsets 1e-9
            // off at rtol 1e-11 even at 40 caps.
            let cross = rate * rate - 4.0 * acc * half_gap;
            let seen = if self.method == Method::Explicit && rate > 0.0 && cross > 0.0 {
                let cap = SEEN_CAPS * plant.onset_cap(j, v);
                if acc > 0.0 {
                    (4.0 * cross.sqrt() / acc).min(cap)
                } else {
                    cap
                }
            } else {
                0.0
            };
            h = h.min(travel.max(along).max(seen).max(TUNNEL_FLOOR_CAPS * plant.onset_cap(j, v)));
            let quarter = 0.5 * half_gap;
            clear = clear.min(time_to_cover(quarter, v, a).max(time_to_cover(quarter, rate, acc)));
        }
        (h, clear)
    }

    /// Restitution law with n != 1: the force K delta^n is not smooth where delta = 0 (at
    /// n = 1.5 the acceleration goes as t^1.5 from an onset), and there the error estimates of
    /// both methods miss most of the error: a step of 1/40 of an impact right after its onset lost
    /// 1e-5 of the energy at rtol 1e-8. So the steps in such a contact are graded toward both ends:
    /// at most c times the time from the onset or to the release, delta / |delta_dot|, with
    /// c = 3.2 rtol^(1/6) (0.15 at rtol 1e-8; the error of the graded steps falls as ~c^6), down to
    /// a floor of 10 rtol^(1/(n+1)) onset caps (the local error next to delta = 0 goes as
    /// h^(n+1)). Measured on head-on elastic Hertz impacts from 0.01 to 1 m/s: energy conserved to
    /// 0.7-3 rtol for rtol 1e-6 to 1e-11, at ~100 steps per impact (rtol 1e-8) instead of ~25.
    #[inline]
    pub(super) fn grade(&self, plant: &Plant, y: &Y, rtol: f64) -> f64 {
        if plant.power_law() {
            self.grade_power_law(plant, y, rtol)
        } else {
            f64::INFINITY
        }
    }

    #[inline(never)]
    fn grade_power_law(&self, plant: &Plant, y: &Y, rtol: f64) -> f64 {
        let mut h = f64::INFINITY;
        for j in 0..NC {
            let n = plant.exponent(j);
            if self.active[j] && n != 1.0 {
                let c = (GRADE_C * rtol.powf(1.0 / 6.0)).min(1.0);
                let floor = GRADE_FLOOR_CAPS
                    * plant.onset_cap(j, self.memory.onset_speed[j])
                    * rtol.powf(1.0 / (n + 1.0));
                let (delta, rate) = plant.penetration_and_rate(j, y);
                h = h.min((c * delta.max(0.0) / rate.abs()).max(floor));
            }
        }
        h
    }

    /// The step after contact `j`'s onset: at most one onset cap (1/20 of the impact's duration
    /// scale, [`Plant::onset_cap`]), so that the impact does not begin with a run of rejections.
    pub(super) fn cap_after_onset(&mut self, plant: &Plant, j: usize) {
        if self.active[j] {
            self.h = self.h.min(plant.onset_cap(j, self.memory.onset_speed[j]));
        }
    }
}

/// Time to cover `dist` >= 0 from speed `v` (either sign) at acceleration `a` >= 0: the positive
/// root of a h^2 / 2 + v h = dist (dist / v when a = 0; infinite when nothing approaches).
#[inline]
fn time_to_cover(dist: f64, v: f64, a: f64) -> f64 {
    if a > 0.0 {
        2.0 * dist / (v + (v * v + 2.0 * a * dist).sqrt())
    } else if v > 0.0 {
        dist / v
    } else {
        f64::INFINITY
    }
}

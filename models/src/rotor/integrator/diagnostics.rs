//! What the integrator reports beyond the state: the solver counters ([`SolverStats`]) and the
//! running accounts over the accepted steps (largest radius, whirl angle travelled, largest
//! normal force and time in
//! contact per contact), taken on the dense output so that they do not depend on where
//! communication points cut the steps.

use super::trial::Trial;
use super::{Integrator, Plant, NC, NY, Y};
use serde::{Deserialize, Serialize};

/// Bound on the Hermite cubic's overshoot of its end values, per unit of dt (|rate_a| +
/// |rate_b|): the exact bound is 4/27, rounded up to 1/4 (see [`step_max`]).
const OVERSHOOT: f64 = 0.25;
/// Golden-section search to 1e-9 of the step: the value at a smooth peak is flat there to
/// ~1e-18 relative.
const GOLDEN_TOL: f64 = 1e-9;
/// Inverse golden ratio (sqrt(5) - 1) / 2.
const R: f64 = 0.618_033_988_749_894_9;

/// Cumulative solver counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverStats {
    /// Right-hand-side evaluations (including those for Jacobians).
    pub rhs_evals: u64,
    /// Jacobian evaluations (Rosenbrock).
    pub jacobians: u64,
    /// Accepted steps.
    pub accepted: u64,
    /// Steps rejected by the error test.
    pub rejected: u64,
    /// Accepted Rosenbrock steps.
    pub stiff_steps: u64,
    /// Located contact events (onsets and releases).
    pub events: u64,
    /// Switches between the methods.
    pub switches: u64,
    /// Located switches of a contact's grip between slip and stick (friction.law 1; also
    /// counted in `events`).
    pub grip_switches: u64,
}

impl Integrator {
    /// Running accounts over one accepted step from `y0` (derivative `f0`), dt long, with the
    /// contact set `self.active` throughout (steps end at every located onset and release).
    /// Contact times add dt. The maxima of r and of each active contact's normal force are those
    /// of the step's dense output, not only of its ends ([`step_max`]), so they do not depend on
    /// where communication points cut the steps.
    pub(super) fn accumulate(&mut self, plant: &Plant, y0: &Y, f0: &Y, tr: &Trial, dt: f64) {
        let (y1, f1) = (&tr.y1, &tr.f1);
        let at = |s: f64| -> Y {
            // x, y, vx, vy are all the radius and the normal forces need.
            std::array::from_fn(|i| if matches!(i, 0 | 1 | 3 | 4) { tr.dense.eval(s, i) } else { 0.0 })
        };
        // r^2 and its rate 2 B . v: no square root on the per-step path.
        let r2 = |q: &Y| (q[0] * q[0] + q[1] * q[1], 2.0 * (q[0] * q[3] + q[1] * q[4]));
        let dense_r2 = |s: f64| {
            let (x, y) = (tr.dense.eval(s, 0), tr.dense.eval(s, 1));
            x * x + y * y
        };
        self.r_max = step_max(self.r_max * self.r_max, dt, r2(y0), r2(y1), dense_r2).sqrt();
        self.whirl_travel += whirl_travel(y0, y1, |s| {
            let q = at(s);
            (q[0], q[1], q[0] * q[4] - q[1] * q[3])
        });
        for j in 0..NC {
            if self.active[j] {
                self.contact_time[j] += dt;
                let (n0, n1) = (
                    plant.normal_force_and_rate(j, y0, f0, &self.memory),
                    plant.normal_force_and_rate(j, y1, f1, &self.memory),
                );
                let force = |s: f64| plant.normal_force_and_rate(j, &at(s), &[0.0; NY], &self.memory).0;
                self.force_max[j] = step_max(self.force_max[j], dt, n0, n1, force);
                if j == 0 {
                    // No output reads the wall's impulse: it is not integrated.
                    continue;
                }
                // A pin's impulse above the force its motor holds, and its time above the load
                // its motor can push.
                let law = plant.slip_law();
                // Most steps in contact stay below both loads (a light, sustained contact): no
                // search then.
                let (hold, stall) = (reaches(dt, n0, n1, law.force), reaches(dt, n0, n1, law.stall));
                if hold || stall {
                    // Both accounts cut the step at the same sample points: one set of samples.
                    let at = Samples::of(&force);
                    if hold {
                        self.impulse_now[j] += excess_integral(dt, law.force, &at, force);
                    }
                    if stall {
                        self.overload[j] += time_above(dt, law.stall, &at, force);
                    }
                }
            }
        }
    }
}

/// The integral over a step of length `dt` of max(g(s) - `threshold`, 0), g the force on the
/// step's dense output, s in [0, 1], sampled `at` the cuts of [`pieces_above`]: each piece above
/// the threshold takes 3-point Gauss-Legendre (exact for degree 5; a step in contact is at most
/// 1/20 of an impact). Interior nodes only: at an onset or release the force's rate jumps,
/// which a rule on the end values would miss.
pub(super) fn excess_integral(dt: f64, threshold: f64, at: &Samples, g: impl Fn(f64) -> f64) -> f64 {
    let p = |s: f64| (g(s) - threshold).max(0.0);
    dt * pieces_above(at, threshold, &g).as_slice().iter().map(|&(a, b)| gauss_legendre(a, b, p)).sum::<f64>()
}

/// 3-point Gauss-Legendre on [a, b].
fn gauss_legendre(a: f64, b: f64, f: impl Fn(f64) -> f64) -> f64 {
    // Nodes and weights on [0, 1].
    const NODES: [f64; 3] = [0.112_701_665_379_258_31, 0.5, 0.887_298_334_620_741_7];
    const WEIGHTS: [f64; 3] = [5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0];
    NODES.iter().zip(WEIGHTS).map(|(x, w)| w * f(a + x * (b - a))).sum::<f64>() * (b - a)
}

/// Whether a force with (value, rate) `a` and `b` at the ends of a step of length `dt` can reach
/// `threshold` inside it, on the assumption [`step_max`] makes (at most one extremum per step):
/// at an end, or at a peak no higher than the Hermite bound.
fn reaches(dt: f64, a: (f64, f64), b: (f64, f64), threshold: f64) -> bool {
    hermite_peak(dt, a, b).is_some_and(|p| p > threshold) || a.0.max(b.0) > threshold
}

/// A bound on the peak inside a step of length `dt` of a quantity with (value, rate) `a` and
/// `b` at its ends, when its rate falls from positive to negative across the step (else None:
/// the largest value is at an end): the larger end plus the Hermite cubic's overshoot.
fn hermite_peak(dt: f64, a: (f64, f64), b: (f64, f64)) -> Option<f64> {
    (a.1 > 0.0 && b.1 < 0.0).then(|| a.0.max(b.0) + OVERSHOOT * dt * (a.1 - b.1))
}

/// The time over a step of length `dt` during which g(s) > `threshold` (a pin's load above what
/// its motor can push), g sampled `at` the cuts of [`pieces_above`].
pub(super) fn time_above(dt: f64, threshold: f64, at: &Samples, g: impl Fn(f64) -> f64) -> f64 {
    dt * pieces_above(at, threshold, &g).as_slice().iter().map(|&(a, b)| b - a).sum::<f64>()
}

/// The whirl angle travelled over a step from `y0` to `y1`, either way: the angle between the
/// end positions where the whirl rate (x v_y - y v_x) / r^2 keeps its sign, else split where it
/// changes, found by bisection on the dense output `q(s)` = (x, y, x v_y - y v_x). A step turns
/// the disc centre by less than half a turn (steps of at most 10 ms against whirls slower than
/// 50 Hz), so the angle between the ends is the angle travelled.
pub(super) fn whirl_travel(y0: &Y, y1: &Y, q: impl Fn(f64) -> (f64, f64, f64)) -> f64 {
    let turn = |a: (f64, f64), b: (f64, f64)| (a.0 * b.1 - a.1 * b.0).atan2(a.0 * b.0 + a.1 * b.1).abs();
    let (p0, p1) = ((y0[0], y0[1]), (y1[0], y1[1]));
    let (w0, w1) = (y0[0] * y0[4] - y0[1] * y0[3], y1[0] * y1[4] - y1[1] * y1[3]);
    if (w0 > 0.0) == (w1 > 0.0) {
        return turn(p0, p1);
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while hi - lo > 1e-12 {
        let mid = 0.5 * (lo + hi);
        if (q(mid).2 > 0.0) == (w0 > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (x, y, _) = q(0.5 * (lo + hi));
    turn(p0, (x, y)) + turn((x, y), p1)
}

/// Sub-intervals of a step on which [`pieces_above`] looks for sign changes.
const PIECES: usize = 8;

/// A force's values at the ends of the [`PIECES`] sub-intervals of a step, s = k / PIECES.
pub(super) struct Samples([f64; PIECES + 1]);

impl Samples {
    /// The values of `g` at s = k / PIECES, k = 0..=PIECES.
    pub(super) fn of(g: &impl Fn(f64) -> f64) -> Samples {
        Samples(std::array::from_fn(|k| g(k as f64 / PIECES as f64)))
    }
}

/// At most this many pieces: a sign change per sub-interval, starting above.
const MAX_PIECES: usize = PIECES / 2 + 1;

/// The pieces of a step above a threshold, in order (no allocation on the per-step path).
pub(super) struct Pieces {
    list: [(f64, f64); MAX_PIECES],
    len: usize,
}

impl Pieces {
    fn push(&mut self, piece: (f64, f64)) {
        self.list[self.len] = piece;
        self.len += 1;
    }

    /// The pieces found.
    pub(super) fn as_slice(&self) -> &[(f64, f64)] {
        &self.list[..self.len]
    }
}

/// The pieces of [0, 1] where p = g - `threshold` > 0: sign changes are found on the
/// [`PIECES`] sub-intervals from the samples `at`, then by bisection on `g` to 1e-12 of the step
/// (a step in contact is short against an impact, so p crosses zero at most once per
/// sub-interval).
fn pieces_above(at: &Samples, threshold: f64, g: &impl Fn(f64) -> f64) -> Pieces {
    let mut pieces = Pieces { list: [(0.0, 0.0); MAX_PIECES], len: 0 };
    let mut before = at.0[0] - threshold;
    let mut start = (before > 0.0).then_some(0.0);
    for k in 0..PIECES {
        let (mut lo, mut hi) = (k as f64 / PIECES as f64, (k + 1) as f64 / PIECES as f64);
        let after = at.0[k + 1] - threshold;
        if (before > 0.0) != (after > 0.0) {
            let up = before <= 0.0;
            while hi - lo > 1e-12 {
                let mid = 0.5 * (lo + hi);
                if (g(mid) - threshold > 0.0) == up {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let cut = 0.5 * (lo + hi);
            match start.take() {
                Some(a) => pieces.push((a, cut)),
                None => start = Some(cut),
            }
        }
        before = after;
    }
    if let Some(a) = start {
        pieces.push((a, 1.0));
    }
    pieces
}

/// The larger of `current` and the largest value over a step of length `dt` of a quantity with
/// (value, rate) `a` at its start and `b` at its end, and value `g(s)` on the dense output, s in
/// [0, 1]. Unless the rate falls from positive to negative across the step, the largest value is
/// at an end. Otherwise the peak is between: if even the Hermite cubic of the end values and
/// rates, which overshoots them by at most 4/27 dt (|rate_a| + |rate_b|) (bounded here by 1/4),
/// cannot reach `current`, nothing changes; else a golden-section search on the dense output
/// finds the peak. Assumes at most one extremum per step, as for the radius (steps <= 10 ms,
/// whirl periods ~0.45 s) and for a contact force (steps in contact <= 1/20 of an impact).
fn step_max(current: f64, dt: f64, a: (f64, f64), b: (f64, f64), g: impl Fn(f64) -> f64) -> f64 {
    let ends = current.max(a.0).max(b.0);
    match hermite_peak(dt, a, b) {
        Some(peak) if peak >= current => ends.max(golden_max(g).1),
        _ => ends,
    }
}

/// Golden-section search for the maximum of `g` on (0, 1), assumed unimodal: (s, g(s)) to
/// [`GOLDEN_TOL`] in s.
pub(super) fn golden_max(g: impl Fn(f64) -> f64) -> (f64, f64) {
    let (mut lo, mut hi) = (0.0, 1.0);
    let (mut c, mut d) = (hi - R * (hi - lo), lo + R * (hi - lo));
    let (mut gc, mut gd) = (g(c), g(d));
    while hi - lo > GOLDEN_TOL {
        if gc >= gd {
            hi = d;
            d = c;
            gd = gc;
            c = hi - R * (hi - lo);
            gc = g(c);
        } else {
            lo = c;
            c = d;
            gc = gd;
            d = lo + R * (hi - lo);
            gd = g(d);
        }
    }
    if gc >= gd {
        (c, gc)
    } else {
        (d, gd)
    }
}

#[cfg(test)]
mod tests {
    use super::{excess_integral, pieces_above, whirl_travel, Samples};

    /// A centre on the unit circle that turns forward by 0.3 rad and back again, phi(s) =
    /// 0.3 sin(pi s): it travels 0.6 rad though it ends where it started.
    #[test]
    fn whirl_travel_counts_a_turn_and_its_return() {
        let phi = |s: f64| 0.3 * (std::f64::consts::PI * s).sin();
        let rate = |s: f64| 0.3 * std::f64::consts::PI * (std::f64::consts::PI * s).cos();
        // x v_y - y v_x = r^2 phi' on the unit circle.
        let y_at = |s: f64| {
            let (p, w) = (phi(s), rate(s));
            [p.cos(), p.sin(), 0.0, -p.sin() * w, p.cos() * w, 0.0, 0.0, 0.0]
        };
        let q = |s: f64| (phi(s).cos(), phi(s).sin(), rate(s));
        assert!((whirl_travel(&y_at(0.0), &y_at(1.0), q) - 0.6).abs() < 1e-9);
        // No change of direction: the angle between the ends.
        assert!((whirl_travel(&y_at(0.0), &y_at(0.5), q) - 0.3).abs() < 1e-12);
    }

    /// A parabola above the threshold between its two roots, 0.5 -/+ sqrt(0.25 - c / 4)
    /// for g = 4 s (1 - s) and threshold c.
    #[test]
    fn the_pieces_above_a_threshold_end_at_its_roots() {
        let g = |s: f64| 4.0 * s * (1.0 - s);
        for c in [0.0, 0.3, 0.75, 0.99] {
            let half = (0.25 - c / 4.0_f64).sqrt();
            let got = pieces_above(&Samples::of(&g), c, &g);
            let got = got.as_slice();
            assert_eq!(got.len(), 1, "threshold {c}");
            assert!(
                (got[0].0 - (0.5 - half)).abs() < 1e-11 && (got[0].1 - (0.5 + half)).abs() < 1e-11,
                "{got:?}"
            );
        }
        assert!(pieces_above(&Samples::of(&g), 1.5, &g).as_slice().is_empty());
        assert_eq!(pieces_above(&Samples::of(&g), -1.0, &g).as_slice(), [(0.0, 1.0)]);
        // A sign change in every sub-interval, starting above: the most pieces there can be.
        let wave = |s: f64| (8.0 * std::f64::consts::PI * s).cos();
        assert_eq!(pieces_above(&Samples::of(&wave), 0.0, &wave).as_slice().len(), 5);
    }

    /// Against a fine midpoint sum of a clipped cubic, with the threshold below, across and
    /// above the values of a force that rises and falls within the step.
    #[test]
    fn excess_integral_is_that_of_the_clipped_force() {
        let dt = 2e-6;
        let g = |s: f64| 100.0 + 80.0 * s - 130.0 * s * s + 7.0 * s * s * s;
        let n = 400_000;
        for thr in [0.0, 60.0, 100.0, 110.0, 1e4] {
            let sum: f64 =
                (0..n).map(|k| (g((k as f64 + 0.5) / n as f64) - thr).max(0.0)).sum::<f64>() * dt / n as f64;
            let got = excess_integral(dt, thr, &Samples::of(&g), g);
            assert!((got - sum).abs() <= 1e-9 * dt * 100.0, "threshold {thr}: {got} vs {sum}");
        }
        // No threshold: exact for the cubic, 100 + 40 - 130/3 + 7/4.
        let whole = dt * (100.0 + 40.0 - 130.0 / 3.0 + 1.75);
        assert!((excess_integral(dt, 0.0, &Samples::of(&g), g) - whole).abs() < 1e-12 * whole);
    }
}

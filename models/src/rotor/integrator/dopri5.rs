//! Dormand-Prince 5(4) for free flight: the tableau, the trial step with FSAL and the 4th-order
//! dense output, and the PI step controller (Hairer-Norsett-Wanner, "Solving ODEs I", II.4-II.5,
//! and their dopri5 code). The solution carried on is the 5th-order one (local extrapolation);
//! the embedded 4th-order one only gives the error estimate.

use super::trial::{comb, Angle, Dense, Tol, Trial};
use super::{Integrator, Plant, ERR_FLOOR, NY, SAFETY, Y};

/// PI controller gain on the previous error (the dopri5 code's beta, its recommended 0.04).
const BETA: f64 = 0.04;
/// Smallest step ratio h / h_new: a step grows at most 10x (the dopri5 code's fac2 = 10, the
/// default bound h_new / h <= 10).
const FAC_MIN: f64 = 0.1;
/// Largest step ratio h / h_new: a step shrinks at most 5x (the dopri5 code's fac1 = 0.2, the
/// default bound h_new / h >= 0.2).
const FAC_MAX: f64 = 5.0;
/// Floor (and initial value after a switch) of the PI controller's previous error (the dopri5
/// code's facold = 1e-4): an exact step does not blow up the next one.
pub(super) const FAC_OLD_MIN: f64 = 1e-4;
/// Below this error an accepted step grows by the full 1 / FAC_MIN: err^0.17 / fac_old^0.04 /
/// SAFETY < FAC_MIN holds for every fac_old >= FAC_OLD_MIN once err < 8.1e-8.
const ERR_MAX_GROWTH: f64 = 1e-8;

// Dormand-Prince 5(4) coefficients.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;
// C6 = C7 = 1 (not needed: the system is autonomous).
const _: () = assert!(C2 < C3 && C3 < C4 && C4 < C5);

impl Integrator {
    /// One DOPRI5 trial step of size `h` from `y0` with f(y0) = `k1` (FSAL: the previous step's
    /// f1).
    pub(super) fn dopri(&mut self, plant: &Plant, tol: &Tol, a0: &Angle, y0: &Y, k1: &Y, h: f64) -> Trial {
        let k2 = self.fs(plant, a0, &comb(y0, h, &[(A21, k1)]));
        let k3 = self.fs(plant, a0, &comb(y0, h, &[(A31, k1), (A32, &k2)]));
        let k4 = self.fs(plant, a0, &comb(y0, h, &[(A41, k1), (A42, &k2), (A43, &k3)]));
        let k5 = self.fs(plant, a0, &comb(y0, h, &[(A51, k1), (A52, &k2), (A53, &k3), (A54, &k4)]));
        let y6 = comb(y0, h, &[(A61, k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)]);
        let k6 = self.fs(plant, a0, &y6);
        let y1 = comb(y0, h, &[(A71, k1), (A73, &k3), (A74, &k4), (A75, &k5), (A76, &k6)]);
        let (k7, sc1) = self.f_end(plant, &y1);
        let mut e = [0.0; NY];
        for i in 0..NY {
            e[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        }
        let err = tol.norm(y0, &y1, &e);
        let mut r = [[0.0; NY]; 5];
        for i in 0..NY {
            let dy = y1[i] - y0[i];
            let bspl = h * k1[i] - dy;
            r[0][i] = y0[i];
            r[1][i] = dy;
            r[2][i] = bspl;
            r[3][i] = dy - h * k7[i] - bspl;
            r[4][i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
        }
        Trial { y1, sc1, f1: k7, err, dense: Dense::Dp(r) }
    }

    /// The error of the last accepted DOPRI5 step, in tolerances (at least FAC_OLD_MIN; that after
    /// a switch of method).
    pub(super) fn err_last(&self) -> f64 {
        self.fac_old
    }

    /// DOPRI5 PI controller: new step after a trial with error `err` (order 5, exponent 1/5).
    pub(super) fn dp_control(&mut self, h: f64, err: f64, accepted: bool) -> f64 {
        if accepted && err < ERR_MAX_GROWTH {
            // The clamp's result whatever fac_old is (a free-flight step held to the
            // communication step has err ~1e-7 or less): no powf.
            self.fac_old = err.max(FAC_OLD_MIN);
            return self.after_accept(h, h / FAC_MIN);
        }
        let expo = 0.2 - 0.75 * BETA;
        let fac11 = err.max(ERR_FLOOR).powf(expo);
        if accepted {
            let fac = (fac11 / self.fac_old.powf(BETA) / SAFETY).clamp(FAC_MIN, FAC_MAX);
            self.fac_old = err.max(FAC_OLD_MIN);
            self.after_accept(h, h / fac)
        } else {
            h / (fac11 / SAFETY).min(FAC_MAX)
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::rotor::params::{RotorInputs, RotorParams};

    /// The free-flight problem of the RODAS5 order test (nonlinear through the unbalance) and
    /// its initial state.
    pub(in crate::rotor::integrator) fn problem() -> (Plant, Y) {
        let p = RotorParams { c1: 0.3, eps: 5e-3, ..Default::default() };
        let u = RotorInputs { torque: 0.7, load: [3.0, -2.0], ..Default::default() };
        let mut plant = Plant::new(&p, &u);
        plant.contacts = false;
        (plant, [1e-3, -2e-3, 0.3, 0.05, -0.02, 60.0, 0.0, 0.0])
    }

    /// Largest error of the six mechanical states, relative to |scale| + 1e-3.
    pub(in crate::rotor::integrator) fn rel_err_to(y: &Y, exact: &Y, scale: &Y) -> f64 {
        (0..6).map(|i| ((y[i] - exact[i]) / (scale[i].abs() + 1e-3)).abs()).fold(0.0, f64::max)
    }

    /// Largest error of the six mechanical states, relative to |y| + 1e-3.
    pub(in crate::rotor::integrator) fn rel_err(y: &Y, exact: &Y) -> f64 {
        rel_err_to(y, exact, exact)
    }

    /// A trial step of one explicit method: (integrator, plant, tol, angle, y0, f0, h).
    pub(in crate::rotor::integrator) type Step =
        fn(&mut Integrator, &Plant, &Tol, &Angle, &Y, &Y, f64) -> Trial;

    /// `n` fixed steps of `step` over [0, t_end] from `y0`, with FSAL as in `advance`.
    pub(in crate::rotor::integrator) fn fixed_steps_of(
        step: Step,
        plant: &Plant,
        y0: &Y,
        t_end: f64,
        n: usize,
    ) -> Y {
        let mut it = Integrator::default();
        let tol = Integrator::tol(1.0, 1.0);
        let h = t_end / n as f64;
        let (mut y, mut f) = (*y0, it.f(plant, y0));
        for _ in 0..n {
            let tr = step(&mut it, plant, &tol, &Angle::new(y[2]), &y, &f, h);
            (y, f) = (tr.y1, tr.f1);
        }
        y
    }

    /// The observed orders of `step` at fixed steps, from `n` to 2n and 2n to 4n steps over
    /// 0.2 s, against 32n steps.
    pub(in crate::rotor::integrator) fn observed_orders(step: Step, n: usize) -> [f64; 2] {
        let (plant, y0) = problem();
        let run = |k: usize| fixed_steps_of(step, &plant, &y0, 0.2, k);
        let exact = run(32 * n);
        let [e1, e2, e3] = [n, 2 * n, 4 * n].map(|k| rel_err(&run(k), &exact));
        [(e1 / e2).log2(), (e2 / e3).log2()]
    }

    fn fixed_steps(plant: &Plant, y0: &Y, t_end: f64, n: usize) -> Y {
        fixed_steps_of(Integrator::dopri, plant, y0, t_end, n)
    }

    /// DOPRI5 at fixed steps: halving the step divides the global error by 2^5, since the
    /// solution carried on is the 5th-order one (not the embedded 4th-order one); a wrong a_ij
    /// or b_i would break it. The asymptotic range starts late, at 1.6 ms steps (the observed
    /// order is 4.3-4.6 at 3-6 ms: the tableau is tuned for a small 5th-order error constant).
    #[test]
    fn dopri5_converges_with_order_five() {
        for order in observed_orders(Integrator::dopri, 128) {
            assert!((4.6..5.4).contains(&order), "observed order {order}");
        }
    }

    /// One DOPRI5 step of h, against 256 steps of h/256: the error estimate (the difference to
    /// the embedded 4th-order solution) and the dense output at mid-step are local errors of
    /// order-4 formulas and fall by 2^5 when h halves; the 5th-order solution's own local
    /// error falls by 2^6. A wrong e_i or d_i (which the global test cannot see) breaks it.
    #[test]
    fn dopri5_estimate_and_dense_output_are_fourth_order() {
        let (plant, y0) = problem();
        let mut it = Integrator::default();
        // rtol 0: the error norm is linear in the estimate.
        let tol = Integrator::tol(0.0, 1.0);
        let f0 = it.f(&plant, &y0);
        let mut local = |h: f64| {
            let tr = it.dopri(&plant, &tol, &Angle::new(y0[2]), &y0, &f0, h);
            let mid: Y = std::array::from_fn(|i| tr.dense.eval(0.5, i));
            let half = fixed_steps(&plant, &y0, 0.5 * h, 128);
            let end = fixed_steps(&plant, &y0, h, 256);
            [tr.err, rel_err(&mid, &half), rel_err(&tr.y1, &end)]
        };
        let errs = [local(2.5e-3), local(1.25e-3), local(6.25e-4)];
        for w in errs.windows(2) {
            let order = |k: usize| (w[0][k] / w[1][k]).log2();
            for (k, what, lo, hi) in
                [(0, "estimate", 4.6, 5.4), (1, "dense output", 4.6, 5.6), (2, "step", 5.5, 6.5)]
            {
                assert!(
                    (lo..hi).contains(&order(k)),
                    "{what}: h^{} ({:e} -> {:e})",
                    order(k),
                    w[0][k],
                    w[1][k]
                );
            }
        }
    }
}

//! RODAS5 for contact: the tableau, the trial step with the analytic Jacobian and a cubic
//! Hermite dense output, and the predictive (Gustafsson) step controller (Hairer-Wanner,
//! "Solving ODEs II", IV.7, and their rodas code).

use super::stage_solver::StageSolver;
use super::trial::{Angle, Dense, Tol, Trial};
use super::{Integrator, Mat, Plant, ERR_FLOOR, NY, SAFETY, Y};

/// Smallest step ratio h / h_new: a step grows at most 6x (the rodas code's default bound
/// h_new / h <= 6).
const FAC_MIN: f64 = 1.0 / 6.0;
/// Largest step ratio h / h_new: a step shrinks at most 5x (the rodas code's default bound
/// h_new / h >= 0.2).
const FAC_MAX: f64 = 5.0;
/// Floor of the previous accepted error kept by the predictive controller, as err^(1/5):
/// (1e-2)^(1/5) (the rodas code's max(err, 1e-2)), so that one very accurate step does not
/// predict a huge next one.
pub(super) const ERR_OLD_MIN: f64 = 0.3981071705534972;

// RODAS5 (Di Marzo 1993, as listed in Hairer & Wanner's rodas.f and in OrdinaryDiffEq.jl's
// Rodas5 tableau), in the formulation with increments k_i: 8 stages, order 5(4), L-stable,
// stiffly accurate (stages 7 and 8 and the solution add the previous increment).
const RG: f64 = 0.19;
const RA: [[f64; 5]; 5] = [
    [2.0, 0.0, 0.0, 0.0, 0.0],
    [3.040894194418781, 1.041747909077569, 0.0, 0.0, 0.0],
    [2.576417536461461, 1.622083060776640, -0.9089668560264532, 0.0, 0.0],
    [2.760842080225597, 1.446624659844071, -0.3036980084553738, 0.2877498600325443, 0.0],
    [-14.09640773051259, 6.925207756232704, -41.47510893210728, 2.343771018586405, 24.13215229196062],
];
const RC: [[f64; 7]; 7] = [
    [-10.31323885133993, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [-21.04823117650003, -7.234992135176716, 0.0, 0.0, 0.0, 0.0, 0.0],
    [32.22751541853323, -4.943732386540191, 19.44922031041879, 0.0, 0.0, 0.0, 0.0],
    [-20.69865579590063, -8.816374604402768, 1.260436877740897, -0.7495647613787146, 0.0, 0.0, 0.0],
    [
        -46.22004352711257,
        -17.49534862857472,
        -289.6389582892057,
        93.60855400400906,
        318.3822534212147,
        0.0,
        0.0,
    ],
    [
        34.20013733472935,
        -14.15535402717690,
        57.82335640988400,
        25.83362985412365,
        1.408950972071624,
        -6.551835421242162,
        0.0,
    ],
    [
        42.57076742291101,
        -13.80770672017997,
        93.98938432427124,
        18.77919633714503,
        -31.58359187223370,
        -6.685968952921985,
        -5.810979938412932,
    ],
];
/// Stages of [`RA`]/[`RC`].
const RS: usize = 8;

impl Integrator {
    /// The analytic Jacobian at a step's start, of the located contact set ([`Plant::jacobian_sc`]).
    pub(super) fn jacobian(&mut self, plant: &Plant, a0: &Angle, y: &Y) -> Mat {
        self.stats.jacobians += 1;
        plant.jacobian_sc(y, a0.s, a0.c, &self.active, &self.memory)
    }

    /// One RODAS5 trial step of size `h` from `y0` with f(y0) = `f0` and the Jacobian `jac`; `None`
    /// if the stage matrix is singular.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn rodas(
        &mut self,
        plant: &Plant,
        tol: &Tol,
        a0: &Angle,
        y0: &Y,
        f0: &Y,
        jac: &Mat,
        h: f64,
    ) -> Option<Trial> {
        let st = StageSolver::new(jac, 1.0 / (RG * h))?;
        // One division per step, not one per stage coefficient.
        let ih = 1.0 / h;
        let mut k = [[0.0; NY]; RS];
        k[0] = st.solve(jac, f0);
        let mut yi = *y0;
        for s in 1..RS {
            // Stage argument: y0 + sum a_sj k_j; stages 7 and 8 add the previous increment.
            if s < 6 {
                yi = *y0;
                for (jj, kk) in k.iter().enumerate().take(s) {
                    for i in 0..NY {
                        yi[i] += RA[s - 1][jj] * kk[i];
                    }
                }
            } else {
                for i in 0..NY {
                    yi[i] += k[s - 1][i];
                }
            }
            let mut b = self.fs(plant, a0, &yi);
            for (jj, kk) in k.iter().enumerate().take(s) {
                let c = RC[s - 1][jj] * ih;
                for i in 0..NY {
                    b[i] += c * kk[i];
                }
            }
            k[s] = st.solve(jac, &b);
        }
        let mut y1 = yi;
        for i in 0..NY {
            y1[i] += k[RS - 1][i];
        }
        // The last increment is the difference to the embedded 4th-order solution.
        let err = tol.norm(y0, &y1, &k[RS - 1]);
        // f(y1) is the next step's f0 and the Hermite dense output's end slope; only an
        // accepted step needs it.
        let (f1, sc1) = if err <= 1.0 && y1.iter().all(|v| v.is_finite()) {
            self.f_end(plant, &y1)
        } else {
            ([0.0; NY], (0.0, 1.0))
        };
        let mut c = [[0.0; NY]; 4];
        for i in 0..NY {
            c[0][i] = y0[i];
            c[1][i] = y1[i];
            c[2][i] = h * f0[i];
            c[3][i] = h * f1[i];
        }
        Some(Trial { y1, sc1, f1, err, dense: Dense::Hermite(c) })
    }

    /// RODAS5 controller (predictive, Gustafsson), exponent 1/5 (error estimate of order 4).
    /// `err_old` holds the previous accepted error to the power 1/5: one `powf` per step.
    pub(super) fn ros_control(&mut self, h: f64, err: f64, accepted: bool) -> f64 {
        let e5 = err.max(ERR_FLOOR).powf(0.2);
        let mut fac = (e5 / SAFETY).clamp(FAC_MIN, FAC_MAX);
        if accepted {
            if !self.first {
                let pred = ((self.h_old / h) * (e5 * e5 / self.err_old) / SAFETY).clamp(FAC_MIN, FAC_MAX);
                fac = fac.max(pred);
            }
            self.first = false;
            self.h_old = h;
            self.err_old = e5.max(ERR_OLD_MIN);
            self.after_accept(h, h / fac)
        } else {
            h / fac
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotor::dynamics::NC;

    /// RODAS5 at fixed steps on the plant in free flight (nonlinear through the unbalance):
    /// halving the step divides the global error by 2^5 (order 5), which a wrong coefficient
    /// would break.
    #[test]
    fn rodas5_converges_with_order_five() {
        use crate::rotor::params::{RotorInputs, RotorParams};
        let p = RotorParams { c1: 0.3, eps: 5e-3, ..Default::default() };
        let u = RotorInputs { torque: 0.7, load: [3.0, -2.0], ..Default::default() };
        let mut plant = Plant::new(&p, &u);
        plant.contacts = false;
        let y0: Y = [1e-3, -2e-3, 0.3, 0.05, -0.02, 60.0, 0.0, 0.0];
        let t_end = 0.2;
        let run = |n: usize| -> Y {
            let mut it = Integrator::default();
            let tol = Integrator::tol(1.0, 1.0);
            let h = t_end / n as f64;
            let mut y = y0;
            for _ in 0..n {
                let f0 = it.f(&plant, &y);
                let jac = plant.jacobian(&y, &[false; NC], &it.memory);
                y = it.rodas(&plant, &tol, &Angle::new(y[2]), &y, &f0, &jac, h).expect("regular").y1;
            }
            y
        };
        let exact = run(4096);
        let err = |n: usize| {
            let y = run(n);
            (0..6).map(|i| ((y[i] - exact[i]) / (exact[i].abs() + 1e-3)).abs()).fold(0.0, f64::max)
        };
        let (e1, e2, e3) = (err(32), err(64), err(128));
        for (a, b) in [(e1, e2), (e2, e3)] {
            let order = (a / b).log2();
            assert!((4.6..5.6).contains(&order), "observed order {order} ({a:e} -> {b:e})");
        }
    }
}

//! Adaptive integrator with contact-event location: Dormand-Prince 5(4) while non-stiff,
//! Rosenbrock RODAS4 while a contact is stiff.
//!
//! Why our own: the crates looked at do not fit the plant. `ode_solvers` (Dopri5/Dop853) has no
//! event location and no access to its step state; `differential-equations` has events (Brent on
//! the dense output) but its solver state (step size, controller memory) is not serialisable, so
//! an FMU snapshot could not resume bit-for-bit; `diffsol` (BDF/SDIRK, events) is a large generic
//! stack built around its DSL and heap vectors, heavy for a 6-state system called every 1 ms of
//! co-simulation; `russell_ode` (DoPri5/8, Radau5) pulls `russell_lab`, which links OpenBLAS/LAPACK
//! through FFI (the crate must stay pure Rust, nalgebra + serde only). An 8-state problem is
//! small enough that a hand-written stepper on `[f64; 8]` arrays is allocation-free and fast
//! (nalgebra's generic LU was not needed: a 6x6 pivoted LU is 40 lines).
//!
//! Method. The state is `[x, y, theta, vx, vy, omega, D, W]` (D, W are quadratures of dissipated and
//! input work, integrated with the same stages).
//! * Non-stiff phases (free flight, impacts): DOPRI5 with FSAL, PI step control (beta 0.04) and
//!   its 4th-order dense output (Hairer-Norsett-Wanner, "Solving ODEs I", II.5 and the dopri5 code).
//! * Sustained friction contact (rolling) is stiff: regularised friction gives an eigenvalue
//!   ~ mu N / (m_eff v_reg) ~ 4e6 1/s (PHYSICS.md 2.7). DOPRI5's own stiffness test
//!   (h |lambda| > 3.25 on 15 accepted steps while a contact is active) switches to RODAS4
//!   (Hairer-Wanner "Solving ODEs II", 6 stages, order 4(3), L-stable, stiffly accurate, 3rd-order
//!   dense output), with the analytic Jacobian of `Plant::jacobian` (checked against central
//!   differences in a unit test; a forward-difference one cost 6 of the 12 RHS calls per step) and
//!   a stack 6x6 LU with partial pivoting (the two quadrature rows are substituted). It switches
//!   back to DOPRI5 after [`FREE_HOLD`] without contact (a chattering contact would otherwise flip methods every bounce).
//! * Contacts: the switching functions are the penetrations (wall r - r0, pin R_d - d_i). After a
//!   step passes the error test the functions are sampled on its dense output at s = 1/4, 1/2, 3/4, 1
//!   and compared with the current contact set; the earliest sign change is bisected on the dense
//!   output to 1e-14 (relative) and the step is redone to end exactly there, so no step straddles a
//!   contact onset or release. An onset counts as an impact and caps the next step at
//!   0.05 pi sqrt(m/k) (1/20 of a contact half-period) to avoid a run of rejections.
//! * Tolerances: error norm RMS(err_i / (atol_i + rtol max(|y0_i|, |y1_i|))) over all eight states,
//!   atol_i = atol * (1, 1, 1e3, 10, 10, 1e3, 1e3, 1e3) for (x, y [m], theta [rad], vx, vy [m/s],
//!   omega [rad/s], D, W [J]) -- the reference implementation's ratios (PHYSICS.md section 3) for
//!   the mechanical states. D is controlled too: in rolling it follows the stiff creep slip, and
//!   without control the energy balance drifts by ~1e-4 of the input work.
//! * Bounds: steps are at most [`H_MAX`]; an `advance` call takes at most `max_steps` steps
//!   (default [`DEFAULT_MAX_STEPS`]) and fails if a step falls below 1e-14 (1 + |t|) s or a state
//!   turns NaN, so a call always returns.

// Index loops over fixed-size state arrays read like the formulas; coefficients are as published.
#![allow(clippy::needless_range_loop, clippy::excessive_precision)]

use super::dynamics::{Plant, NC, NY};
use serde::{Deserialize, Serialize};

/// Largest step, s (keeps the contact sampling dense enough to catch grazing contacts).
pub const H_MAX: f64 = 0.01;
/// Contact-free time after which the Rosenbrock phase ends, s.
pub const FREE_HOLD: f64 = 0.02;
/// Default bound on internal steps per `advance` call: about 1-3 s of CPU, so an impossible
/// step (a stiffness no tolerance can follow, a step of 1e300 s) fails instead of hanging the
/// master, which cannot cancel a synchronous `fmi2DoStep`. The 20 s run-ups need ~1e5 steps
/// per second of rolling contact, so one call may still cover several seconds.
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000;
/// Scale of atol per mechanical state (see module docs).
const ATOL_SCALE: [f64; NY] = [1.0, 1.0, 1e3, 10.0, 10.0, 1e3, 1e3, 1e3];

/// Which stepper is in use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    /// Dormand-Prince 5(4).
    Explicit,
    /// RODAS4 Rosenbrock (stiff contact).
    Rosenbrock,
}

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
    /// Switches between the two methods.
    pub switches: u64,
}

/// The integrator's persistent state (part of an FMU snapshot).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Integrator {
    /// Next step size to try (0 = not yet chosen).
    pub h: f64,
    pub method: Method,
    fac_old: f64,
    err_old: f64,
    h_old: f64,
    first: bool,
    rejected_last: bool,
    stiff: u32,
    nonstiff: u32,
    /// Time since the last contact while in Rosenbrock mode (switch back after [`FREE_HOLD`]).
    free_time: f64,
    /// Contact set as located by the event logic (wall, pins by index).
    pub active: [bool; NC],
    pub impacts_wall: u64,
    pub impacts_pins: u64,
    /// Contact onsets per contact (wall, then the pins by index).
    pub impacts: [u64; NC],
    /// Largest penetration of each contact seen during the current `advance` call (sampled at
    /// the dense-output points the event search uses), m: the peak load of an impact shorter
    /// than a communication step, which the state at the communication point misses.
    pub peak: [f64; NC],
    pub stats: SolverStats,
    pub max_steps: u64,
}

impl Default for Integrator {
    fn default() -> Self {
        Integrator {
            h: 0.0,
            method: Method::Explicit,
            fac_old: 1e-4,
            err_old: 1e-2,
            h_old: 0.0,
            first: true,
            rejected_last: false,
            stiff: 0,
            nonstiff: 0,
            free_time: 0.0,
            active: [false; NC],
            impacts_wall: 0,
            impacts_pins: 0,
            impacts: [0; NC],
            peak: [0.0; NC],
            stats: SolverStats::default(),
            max_steps: DEFAULT_MAX_STEPS,
        }
    }
}

type Y = [f64; NY];
type Mat = [[f64; 6]; NY];

#[derive(Clone, Copy)]
enum Dense {
    Dp([Y; 5]),
    Ros([Y; 4]),
}

impl Dense {
    #[inline]
    fn eval(&self, s: f64, i: usize) -> f64 {
        match self {
            Dense::Dp(r) => {
                r[0][i] + s * (r[1][i] + (1.0 - s) * (r[2][i] + s * (r[3][i] + (1.0 - s) * r[4][i])))
            }
            Dense::Ros(c) => c[0][i] * (1.0 - s) + s * (c[1][i] + (1.0 - s) * (c[2][i] + s * c[3][i])),
        }
    }
}

struct Trial {
    y1: Y,
    /// f(y1) (DOPRI5 FSAL); for RODAS4 filled after acceptance.
    f1: Y,
    err: f64,
    dense: Dense,
    /// h |lambda| estimate (DOPRI5 stiffness test).
    hlamb: f64,
}

struct Tol {
    rtol: f64,
    atol: [f64; NY],
}

impl Tol {
    #[inline]
    fn norm(&self, y0: &Y, y1: &Y, e: &Y) -> f64 {
        let mut s = 0.0;
        for i in 0..NY {
            let sk = self.atol[i] + self.rtol * y0[i].abs().max(y1[i].abs());
            let r = e[i] / sk;
            s += r * r;
        }
        (s / NY as f64).sqrt()
    }
}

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

// RODAS4 (Hairer & Wanner, rodas.f, METH = 1), in the formulation with increments k_i.
const RG: f64 = 0.25;
const RA: [[f64; 4]; 4] = [
    [1.544, 0.0, 0.0, 0.0],
    [0.9466785280815826, 0.2557011698983284, 0.0, 0.0],
    [3.314825187068521, 2.896124015972201, 0.9986419139977817, 0.0],
    [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950],
];
const RC: [[f64; 5]; 5] = [
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [-2.430093356833875, -0.2063599157091915, 0.0, 0.0, 0.0],
    [-0.1073529058151375, -9.594562251023355, -20.47028614809616, 0.0, 0.0],
    [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160, 0.0],
    [8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054],
];
const RD2: [f64; 5] =
    [10.12623508344586, -7.487995877610167, -34.80091861555747, -7.992771707568823, 1.025137723295662];
const RD3: [f64; 5] =
    [-0.6762803392801253, 6.087714651680015, 16.43084320892478, 24.76722511418386, -6.594389125716872];

/// LU factors of a 6x6 matrix with partial pivoting (stack only).
struct Lu6 {
    a: [[f64; 6]; 6],
    /// Row permutation: row i of the factors is row `perm[i]` of the matrix.
    perm: [usize; 6],
    /// Reciprocals of U's diagonal (the back substitution multiplies: no divide latency chain).
    inv_diag: [f64; 6],
}

impl Lu6 {
    fn factor(mut a: [[f64; 6]; 6]) -> Option<Lu6> {
        let mut piv = [0usize; 6];
        for k in 0..6 {
            let mut p = k;
            for r in k + 1..6 {
                if a[r][k].abs() > a[p][k].abs() {
                    p = r;
                }
            }
            if a[p][k] == 0.0 || a[p][k].is_nan() {
                return None;
            }
            a.swap(k, p);
            piv[k] = p;
            let inv = 1.0 / a[k][k];
            for r in k + 1..6 {
                let l = a[r][k] * inv;
                a[r][k] = l;
                if l != 0.0 {
                    for c in k + 1..6 {
                        a[r][c] -= l * a[k][c];
                    }
                }
            }
        }
        let inv_diag = std::array::from_fn(|k| 1.0 / a[k][k]);
        let mut perm = [0, 1, 2, 3, 4, 5];
        for k in 0..6 {
            perm.swap(k, piv[k]);
        }
        Some(Lu6 { a, perm, inv_diag })
    }

    #[inline]
    fn solve(&self, b: &mut [f64; 6]) {
        // All interchanges at once (the stored multipliers are in final row order).
        let src = *b;
        for i in 0..6 {
            b[i] = src[self.perm[i]];
        }
        for k in 0..6 {
            for r in k + 1..6 {
                b[r] -= self.a[r][k] * b[k];
            }
        }
        for k in (0..6).rev() {
            let mut s = b[k];
            for c in k + 1..6 {
                s -= self.a[k][c] * b[c];
            }
            b[k] = s * self.inv_diag[k];
        }
    }
}

#[inline(always)]
fn comb(y: &Y, h: f64, terms: &[(f64, &Y)]) -> Y {
    let mut o = *y;
    for i in 0..NY {
        let mut s = 0.0;
        for (a, k) in terms {
            s += a * k[i];
        }
        o[i] += h * s;
    }
    o
}

impl Integrator {
    fn tol(rtol: f64, atol: f64) -> Tol {
        let mut a = [0.0; NY];
        for i in 0..NY {
            a[i] = atol * ATOL_SCALE[i];
        }
        Tol { rtol, atol: a }
    }

    #[inline]
    fn f(&mut self, plant: &Plant, y: &Y) -> Y {
        self.stats.rhs_evals += 1;
        let mut d = [0.0; NY];
        plant.rhs(y, &mut d);
        d
    }

    fn dopri(&mut self, plant: &Plant, tol: &Tol, y0: &Y, k1: &Y, h: f64) -> Trial {
        let k2 = self.f(plant, &comb(y0, h, &[(A21, k1)]));
        let k3 = self.f(plant, &comb(y0, h, &[(A31, k1), (A32, &k2)]));
        let k4 = self.f(plant, &comb(y0, h, &[(A41, k1), (A42, &k2), (A43, &k3)]));
        let k5 = self.f(plant, &comb(y0, h, &[(A51, k1), (A52, &k2), (A53, &k3), (A54, &k4)]));
        let y6 = comb(y0, h, &[(A61, k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)]);
        let k6 = self.f(plant, &y6);
        let y1 = comb(y0, h, &[(A71, k1), (A73, &k3), (A74, &k4), (A75, &k5), (A76, &k6)]);
        let k7 = self.f(plant, &y1);
        let mut e = [0.0; NY];
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..NY {
            e[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            if i < 6 {
                let w = 1.0 / (tol.atol[i] + tol.rtol * y1[i].abs());
                num += ((k7[i] - k6[i]) * w).powi(2);
                den += ((y1[i] - y6[i]) * w).powi(2);
            }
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
        let hlamb = if den > 0.0 { h * (num / den).sqrt() } else { 0.0 };
        Trial { y1, f1: k7, err, dense: Dense::Dp(r), hlamb }
    }

    fn jacobian(&mut self, plant: &Plant, y: &Y) -> Mat {
        self.stats.jacobians += 1;
        plant.jacobian(y)
    }

    fn rodas(&mut self, plant: &Plant, tol: &Tol, y0: &Y, f0: &Y, jac: &Mat, h: f64) -> Option<Trial> {
        // The quadratures (rows 6, 7) do not feed back: factor the 6x6 block, substitute the rest.
        let gi = 1.0 / (RG * h);
        let rgh = RG * h;
        let mut a = [[0.0; 6]; 6];
        for r in 0..6 {
            for c in 0..6 {
                a[r][c] = -jac[r][c];
            }
            a[r][r] += gi;
        }
        let lu = Lu6::factor(a)?;
        let solve = |b: &Y| -> Option<Y> {
            let mut v = [b[0], b[1], b[2], b[3], b[4], b[5]];
            lu.solve(&mut v);
            let mut o = [v[0], v[1], v[2], v[3], v[4], v[5], 0.0, 0.0];
            for r in 6..NY {
                let mut s = b[r];
                for c in 0..6 {
                    s += jac[r][c] * v[c];
                }
                o[r] = s * rgh;
            }
            Some(o)
        };
        let mut k = [[0.0; NY]; 6];
        k[0] = solve(f0)?;
        let mut yi = *y0;
        for s in 1..6 {
            // Stage argument: y0 + sum a_sj k_j (stage 6 uses y5 + k5).
            if s < 5 {
                yi = *y0;
                for (jj, kk) in k.iter().enumerate().take(s) {
                    for i in 0..NY {
                        yi[i] += RA[s - 1][jj] * kk[i];
                    }
                }
            } else {
                for i in 0..NY {
                    yi[i] += k[4][i];
                }
            }
            let fi = self.f(plant, &yi);
            let mut b = fi;
            for (jj, kk) in k.iter().enumerate().take(s) {
                let c = RC[s - 1][jj] / h;
                for i in 0..NY {
                    b[i] += c * kk[i];
                }
            }
            k[s] = solve(&b)?;
        }
        let mut y1 = yi;
        for i in 0..NY {
            y1[i] += k[5][i];
        }
        let err = tol.norm(y0, &y1, &k[5]);
        let mut c = [[0.0; NY]; 4];
        for i in 0..NY {
            c[0][i] = y0[i];
            c[1][i] = y1[i];
            let (mut s2, mut s3) = (0.0, 0.0);
            for j in 0..5 {
                s2 += RD2[j] * k[j][i];
                s3 += RD3[j] * k[j][i];
            }
            c[2][i] = s2;
            c[3][i] = s3;
        }
        Some(Trial { y1, f1: [0.0; NY], err, dense: Dense::Ros(c), hlamb: 0.0 })
    }

    /// Earliest contact switch within the trial step: (s in (0, 1], contact index).
    fn find_event(
        &mut self,
        plant: &Plant,
        tr: &Trial,
        h: f64,
        t: f64,
        exclude: Option<usize>,
    ) -> Option<(f64, usize)> {
        if !plant.contacts {
            return None;
        }
        let mut g = [0.0; NC];
        let mut prev = 0.0;
        let tol = 1e-14 * (1.0 + t.abs()) / h;
        for &s in &[0.25, 0.5, 0.75, 1.0] {
            let (x, y) =
                if s == 1.0 { (tr.y1[0], tr.y1[1]) } else { (tr.dense.eval(s, 0), tr.dense.eval(s, 1)) };
            plant.penetrations(x, y, &mut g);
            for (p, &gj) in self.peak.iter_mut().zip(&g) {
                *p = p.max(gj);
            }
            let mut best: Option<(f64, usize)> = None;
            for j in 0..NC {
                if Some(j) == exclude || !g[j].is_finite() || (g[j] > 0.0) == self.active[j] {
                    continue;
                }
                // Bisect on "still on the side of the current contact set".
                let (mut lo, mut hi) = (prev, s);
                let mut gg = [0.0; NC];
                for _ in 0..80 {
                    if hi - lo <= tol {
                        break;
                    }
                    let mid = 0.5 * (lo + hi);
                    plant.penetrations(tr.dense.eval(mid, 0), tr.dense.eval(mid, 1), &mut gg);
                    if (gg[j] > 0.0) == self.active[j] {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                if best.is_none_or(|(b, _)| hi < b) {
                    best = Some((hi, j));
                }
            }
            if best.is_some() {
                return best;
            }
            prev = s;
        }
        None
    }

    /// Bring the contact set in line with the state (inputs such as pin protrusion may have changed).
    pub(crate) fn sync_contacts(&mut self, plant: &Plant, y: &Y) {
        let mut g = [0.0; NC];
        plant.penetrations(y[0], y[1], &mut g);
        for j in 0..NC {
            let now = g[j] > 0.0;
            if now != self.active[j] {
                self.flip(j, now);
            }
        }
    }

    fn flip(&mut self, j: usize, on: bool) {
        self.active[j] = on;
        self.stats.events += 1;
        if on {
            self.impacts[j] += 1;
            if j == 0 {
                self.impacts_wall += 1;
            } else {
                self.impacts_pins += 1;
            }
        }
    }

    fn any_active(&self) -> bool {
        self.active.iter().any(|&a| a)
    }

    /// DOPRI5 PI controller: new step after a trial with error `err` (order 5, exponent 1/5).
    fn dp_control(&mut self, h: f64, err: f64, accepted: bool) -> f64 {
        const BETA: f64 = 0.04;
        let expo = 0.2 - 0.75 * BETA;
        let fac11 = err.max(1e-300).powf(expo);
        if accepted {
            let fac = (fac11 / self.fac_old.powf(BETA) / 0.9).clamp(0.1, 5.0);
            self.fac_old = err.max(1e-4);
            let hn = h / fac;
            if self.rejected_last {
                hn.min(h)
            } else {
                hn
            }
        } else {
            h / (fac11 / 0.9).min(5.0)
        }
    }

    /// RODAS4 controller (predictive, Gustafsson), exponent 1/4.
    fn ros_control(&mut self, h: f64, err: f64, accepted: bool) -> f64 {
        let mut fac = (err.max(1e-300).powf(0.25) / 0.9).clamp(1.0 / 6.0, 5.0);
        if accepted {
            if !self.first {
                let pred =
                    ((self.h_old / h) * (err * err / self.err_old).powf(0.25) / 0.9).clamp(1.0 / 6.0, 5.0);
                fac = fac.max(pred);
            }
            self.first = false;
            self.h_old = h;
            self.err_old = err.max(1e-2);
            let hn = h / fac;
            if self.rejected_last {
                hn.min(h)
            } else {
                hn
            }
        } else {
            h / fac
        }
    }

    fn set_method(&mut self, m: Method) {
        if self.method != m {
            self.method = m;
            self.stats.switches += 1;
            self.stiff = 0;
            self.nonstiff = 0;
            self.first = true;
            self.fac_old = 1e-4;
            self.free_time = 0.0;
        }
    }

    /// Integrate from `*t` to exactly `t_end` with the plant's inputs held.
    pub(crate) fn advance(
        &mut self,
        plant: &Plant,
        rtol: f64,
        atol: f64,
        t: &mut f64,
        y: &mut Y,
        t_end: f64,
    ) -> Result<(), String> {
        let tol = Self::tol(rtol, atol);
        self.sync_contacts(plant, y);
        let mut g = [0.0; NC];
        plant.penetrations(y[0], y[1], &mut g);
        self.peak = g.map(|gj| gj.max(0.0));
        let mut f0 = self.f(plant, y);
        if self.h.is_nan() || self.h <= 0.0 {
            self.h = 1e-5;
        }
        let mut jac: Option<Mat> = None;
        // Pending event: (end time of the redo step, contact index, step size to resume with).
        let mut pending: Option<(f64, usize)> = None;
        let mut steps: u64 = 0;
        while *t < t_end {
            steps += 1;
            if steps > self.max_steps {
                return Err(format!(
                    "rotor: more than {} internal steps in one call (t = {})",
                    self.max_steps, *t
                ));
            }
            let remaining = t_end - *t;
            let mut h = self.h.min(H_MAX);
            let mut to_end = false;
            if let Some((te, _)) = pending {
                h = te - *t;
            } else if h >= remaining * (1.0 - 1e-9) || remaining - h < 1e-3 * h {
                h = remaining;
                to_end = true;
            }
            if h.is_nan() || h <= 1e-14 * (1.0 + t.abs()) {
                return Err(format!("rotor: step size underflow (h = {h:e}) at t = {}", *t));
            }
            let trial = match self.method {
                Method::Explicit => Some(self.dopri(plant, &tol, y, &f0, h)),
                Method::Rosenbrock => {
                    if jac.is_none() {
                        jac = Some(self.jacobian(plant, y));
                    }
                    let j = jac.as_ref().expect("set above");
                    self.rodas(plant, &tol, y, &f0, j, h)
                }
            };
            let ok = trial.as_ref().is_some_and(|tr| tr.err <= 1.0 && tr.y1.iter().all(|v| v.is_finite()));
            if !ok {
                self.stats.rejected += 1;
                let err = trial.map_or(f64::INFINITY, |tr| tr.err);
                let err = if err.is_finite() { err } else { 1e10 };
                self.h = match self.method {
                    Method::Explicit => self.dp_control(h, err, false),
                    Method::Rosenbrock => self.ros_control(h, err, false),
                };
                self.rejected_last = true;
                pending = None;
                continue;
            }
            let mut tr = trial.expect("checked");
            let event_j = pending.take().map(|(_, j)| j);
            let mut end_j = None;
            if let Some((s, j)) = self.find_event(plant, &tr, h, *t, event_j) {
                let tol_s = 1e-14 * (1.0 + t.abs()) / h;
                if s <= 2.0 * tol_s {
                    // The switch is at the start of the step.
                    self.flip(j, !self.active[j]);
                    self.cap_after_onset(plant, j);
                    continue;
                }
                if s < 1.0 - tol_s {
                    pending = Some((*t + s * h, j));
                    continue;
                }
                // At the end of the step: accept and switch there.
                end_j = Some(j);
            }
            // Accept.
            self.stats.accepted += 1;
            if self.method == Method::Rosenbrock {
                self.stats.stiff_steps += 1;
                tr.f1 = self.f(plant, &tr.y1);
                jac = None;
            }
            let h_new = match self.method {
                Method::Explicit => self.dp_control(h, tr.err, true),
                Method::Rosenbrock => self.ros_control(h, tr.err, true),
            };
            self.rejected_last = false;
            *t = if to_end { t_end } else { *t + h };
            *y = tr.y1;
            f0 = tr.f1;
            let h_prev = self.h;
            self.h = if to_end { h_new.max(h_prev) } else { h_new };
            for j in [event_j, end_j].into_iter().flatten() {
                self.flip(j, !self.active[j]);
                self.cap_after_onset(plant, j);
            }
            match self.method {
                Method::Explicit => {
                    if self.any_active() {
                        self.free_time = 0.0;
                        if tr.hlamb > 3.25 {
                            self.nonstiff = 0;
                            self.stiff += 1;
                            if self.stiff >= 15 {
                                self.set_method(Method::Rosenbrock);
                            }
                        } else {
                            self.nonstiff += 1;
                            if self.nonstiff >= 6 {
                                self.stiff = 0;
                            }
                        }
                    } else {
                        // Keep the stiffness count across the short flights of a chattering contact.
                        self.free_time += h;
                        if self.free_time > FREE_HOLD {
                            self.stiff = 0;
                        }
                    }
                }
                Method::Rosenbrock => {
                    // Chattering contact re-enters the stiff phase within milliseconds: stay
                    // implicit until the disc has been free for a while.
                    if self.any_active() {
                        self.free_time = 0.0;
                    } else {
                        self.free_time += h;
                        if self.free_time > FREE_HOLD {
                            self.set_method(Method::Explicit);
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn cap_after_onset(&mut self, plant: &Plant, j: usize) {
        if self.active[j] {
            let k = plant.stiffness(j);
            if k > 0.0 {
                self.h = self.h.min(0.05 * std::f64::consts::PI * (plant.mass() / k).sqrt());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lu6_solves() {
        let mut a = [[0.0; 6]; 6];
        for r in 0..6 {
            for c in 0..6 {
                a[r][c] = ((r * 7 + c * 3) % 5) as f64 - 2.0 + if r == (c + 2) % 6 { 9.0 } else { 0.0 };
            }
        }
        let x = [1.0, -2.0, 3.0, 0.5, -1.5, 2.5];
        let mut b = [0.0; 6];
        for r in 0..6 {
            for c in 0..6 {
                b[r] += a[r][c] * x[c];
            }
        }
        let lu = Lu6::factor(a).expect("regular");
        lu.solve(&mut b);
        for i in 0..6 {
            assert!((b[i] - x[i]).abs() < 1e-12, "{b:?}");
        }
    }

    /// Central-difference Jacobian, for checking the analytic one.
    fn fd_jacobian(plant: &Plant, y: &Y) -> Mat {
        const TYP: [f64; 6] = [1e-3, 1e-3, 1.0, 1e-2, 1e-2, 1.0];
        let mut j: Mat = [[0.0; 6]; NY];
        for c in 0..6 {
            let d = 1e-7 * y[c].abs().max(TYP[c]);
            let (mut yp, mut ym) = (*y, *y);
            yp[c] += d;
            ym[c] -= d;
            let (mut fp, mut fm) = ([0.0; NY], [0.0; NY]);
            plant.rhs(&yp, &mut fp);
            plant.rhs(&ym, &mut fm);
            for r in 0..NY {
                j[r][c] = (fp[r] - fm[r]) / (yp[c] - ym[c]);
            }
        }
        j
    }

    /// The analytic Jacobian of the RODAS4 steps against central differences: free flight, wall
    /// contact sliding and rolling (slip of order v_reg), one pin, two pins at the 45 degree
    /// corner; torque, speed and prescribed drive; with and without contact damping.
    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        use super::super::params::{DriveMode, RotorInputs, RotorParams};
        use std::f64::consts::PI;
        const TYP: [f64; 6] = [1e-3, 1e-3, 1.0, 1e-2, 1e-2, 1.0];
        let base = RotorParams { c1: 0.3, ..Default::default() };
        let r0 = base.gap();
        let l = 1.1 * crate::geometry::min_protrusion(base.r_disc, base.r_bearing, 4);
        let rho = base.r_bearing - l;
        let nopin = RotorParams { pin_count: 0, ..base.clone() };
        let mut damped = nopin.clone();
        damped.wall.zeta = 0.05;
        let u = RotorInputs { torque: 0.7, load: [3.0, -2.0], ..Default::default() };
        let mut pins = u;
        pins.protrusion[..4].fill(l);
        let mut cases: Vec<(&str, RotorParams, RotorInputs, Y)> = Vec::new();
        cases.push(("free", nopin.clone(), u, [1e-3, -2e-3, 0.3, 0.05, -0.02, 40.0, 0.0, 0.0]));
        // Wall contact 20 um deep, sliding (|v_t| >> v_reg).
        let (pen, (sa, ca)) = (20e-6, 0.7_f64.sin_cos());
        let rw = r0 + pen;
        let wall = [rw * ca, rw * sa, 1.1, -0.3 * sa + 0.01 * ca, 0.3 * ca + 0.01 * sa, 30.0, 0.0, 0.0];
        cases.push(("wall slip", nopin.clone(), u, wall));
        cases.push(("wall slip damped", damped.clone(), u, wall));
        // Rolling: slip t.v + omega l = 4e-4 m/s, inside the regularisation.
        let om = 60.0;
        let vtb = -om * (base.r_disc - pen) + 4e-4;
        let roll = [rw * ca, rw * sa, 2.0, -vtb * sa + 0.02 * ca, vtb * ca + 0.02 * sa, om, 0.0, 0.0];
        cases.push(("rolling", nopin.clone(), u, roll));
        cases.push(("rolling damped", damped.clone(), u, roll));
        let speed = RotorParams { drive_mode: DriveMode::Speed, ..nopin.clone() };
        let us = RotorInputs { speed_set: 65.0, ..u };
        cases.push(("rolling speed drive", speed, us, roll));
        let presc = RotorParams { drive_mode: DriveMode::Prescribed, ..nopin.clone() };
        cases.push(("rolling prescribed", presc, us, roll));
        // Pin 0 (angle 0), 2 um deep; then the 45 degree corner on pins 0 and 1.
        let xp = rho - base.r_disc + 2e-6;
        let pin = [xp, 1e-4, 0.4, 0.03, 0.2, 25.0, 0.0, 0.0];
        cases.push(("pin", base.clone(), pins, pin));
        let mut dpin = base.clone();
        dpin.pin.zeta = 0.02;
        cases.push(("pin damped", dpin, pins, pin));
        let rc = 4.7595e-3; // r_free at 45 degrees is 4.75849 mm (PHYSICS.md 1.7)
        let corner = [rc * (PI / 4.0).cos(), rc * (PI / 4.0).sin(), 5.0, 0.02, 0.01, -12.0, 0.0, 0.0];
        cases.push(("two pins", base.clone(), pins, corner));
        for (name, p, u, y) in cases {
            let plant = Plant::new(&p, &u);
            let mut g = [0.0; NC];
            plant.penetrations(y[0], y[1], &mut g);
            let touching = g.iter().filter(|&&v| v > 0.0).count();
            let expect = match name {
                "free" => 0,
                "two pins" => 2,
                _ => 1,
            };
            assert_eq!(touching, expect, "{name}: contacts {g:?}");
            let ja = plant.jacobian(&y);
            let jf = fd_jacobian(&plant, &y);
            for r in 0..NY {
                let scale = (0..6).map(|c| (ja[r][c] * TYP[c]).abs()).fold(0.0, f64::max);
                for c in 0..6 {
                    let d = ((ja[r][c] - jf[r][c]) * TYP[c]).abs();
                    assert!(
                        d <= 1e-6 * scale + 1e-12,
                        "{name}: J[{r}][{c}] analytic {:e} vs fd {:e} (row scale {scale:e})",
                        ja[r][c],
                        jf[r][c]
                    );
                }
            }
        }
    }
}

//! Adaptive integrator with contact-event location: Dormand-Prince 5(4) in free flight,
//! Rosenbrock RODAS5 while a contact is active.
//!
//! Why our own: the crates looked at do not fit the plant. `ode_solvers` (Dopri5/Dop853) has no
//! event location and no access to its step state; `differential-equations` has events (Brent on
//! the dense output) but its solver state (step size, controller memory) is not serialisable, so
//! an FMU snapshot could not resume bit-for-bit; `diffsol` (BDF/SDIRK, events) is a large generic
//! stack built around its DSL and heap vectors, heavy for a 6-state system called every 1 ms of
//! co-simulation; `russell_ode` (DoPri5/8, Radau5) pulls `russell_lab`, which links OpenBLAS/LAPACK
//! through FFI (the crate must stay pure Rust, nalgebra + serde only). An 8-state problem is
//! small enough that a hand-written stepper on `[f64; 8]` arrays is allocation-free and fast
//! (the stage matrix reduces to a 3x3 block, see [`StageSolver`]).
//!
//! Method. The state is `[x, y, theta, vx, vy, omega, D, W]` (D, W are quadratures of dissipated and
//! input work, integrated with the same stages).
//! * Free flight: DOPRI5 with FSAL, PI step control (beta 0.04) and its 4th-order dense output
//!   (Hairer-Norsett-Wanner, "Solving ODEs I", II.5 and the dopri5 code).
//! * Contact: regularised friction with a slip below v_reg is stiff, with an eigenvalue
//!   ~ mu N / (m_eff v_reg) ~ 4e6 1/s in rolling (docs/model.md, contact stiffness). Every contact onset hands the
//!   step to RODAS5 (Di Marzo's coefficients, Hairer-Wanner "Solving ODEs II"; 8 stages, order
//!   5(4), L-stable, stiffly accurate), with the analytic Jacobian of `Plant::jacobian` (checked
//!   against central differences in a unit test) taken on the located contact set, and a cubic
//!   Hermite dense output for the event search. It switches back to DOPRI5 after [`FREE_HOLD`]
//!   without contact (a chattering contact would otherwise flip methods every bounce).
//!   Measured on the 20 s no-pin run-up (`cargo bench -p models --bench runup`): the rolling phase is accuracy-bound, not stability-bound (the omega error sets
//!   the step in 95 % of steps, following the 1 kHz radial contact oscillation), so order 5
//!   needs 2.6x fewer steps than RODAS4 did, and eager switching needs 4x fewer steps than
//!   DOPRI5 at its stability limit in the chattering phase.
//! * Contacts: the switching functions are the penetrations (wall r - r0, pin R_d - d_i). After a
//!   step passes the error test the functions are sampled on its dense output at s = 1/4, 1/2, 3/4, 1
//!   and compared with the current contact set; the earliest sign change is bisected on the dense
//!   output to 1e-14 (relative) and the step is redone to end exactly there, so no step straddles a
//!   contact onset or release. An onset counts as an impact and caps the next step at
//!   0.05 pi sqrt(m/k) (1/20 of a contact half-period) to avoid a run of rejections.
//! * Tolerances: error norm RMS(err_i / (atol_i + rtol max(|y0_i|, |y1_i|))) over all eight states,
//!   atol_i = atol * (1, 1, 1e3, 10, 10, 1e3, 1e3, 1e3) for (x, y [m], theta [rad], vx, vy [m/s],
//!   omega [rad/s], D, W [J]) -- the reference implementation's ratios (docs/model.md, oracles) for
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

/// Longest step, in onset caps, that may cross into a contact it approaches fast (see
/// `Integrator::no_tunnel`).
const SEEN_CAPS: f64 = 40.0;
/// Scale of atol per mechanical state (see module docs).
const ATOL_SCALE: [f64; NY] = [1.0, 1.0, 1e3, 10.0, 10.0, 1e3, 1e3, 1e3];

/// Which stepper is in use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    /// Dormand-Prince 5(4).
    Explicit,
    /// RODAS5 Rosenbrock (contact).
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
    /// Previous accepted Rosenbrock error to the power 1/5 (at least 1e-2^(1/5)).
    err_old: f64,
    h_old: f64,
    first: bool,
    rejected_last: bool,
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
    /// Penetration rate of each contact at its last located onset, m/s (the restitution law's
    /// v_in).
    pub onset_speed: [f64; NC],
    /// Time spent in each contact since the start: the sum of its located onset-to-release
    /// intervals, s.
    pub contact_time: [f64; NC],
    /// Largest normal force of each contact since the start, N (see [`Integrator::accumulate`]).
    pub force_max: [f64; NC],
    /// Largest radius |r_B| since the start, m.
    pub r_max: f64,
    /// Time of the first wall onset, s (-1 before it).
    pub first_wall: f64,
    pub stats: SolverStats,
    pub max_steps: u64,
}

impl Default for Integrator {
    fn default() -> Self {
        Integrator {
            h: 0.0,
            method: Method::Explicit,
            fac_old: 1e-4,
            err_old: 0.3981071705534972,
            h_old: 0.0,
            first: true,
            rejected_last: false,
            free_time: 0.0,
            active: [false; NC],
            impacts_wall: 0,
            impacts_pins: 0,
            impacts: [0; NC],
            peak: [0.0; NC],
            onset_speed: [0.0; NC],
            contact_time: [0.0; NC],
            force_max: [0.0; NC],
            r_max: 0.0,
            first_wall: -1.0,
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
    /// Cubic Hermite on (y0, y1, h f0, h f1), for the Rosenbrock steps.
    Hermite([Y; 4]),
}

impl Dense {
    #[inline]
    fn eval(&self, s: f64, i: usize) -> f64 {
        match self {
            Dense::Dp(r) => {
                r[0][i] + s * (r[1][i] + (1.0 - s) * (r[2][i] + s * (r[3][i] + (1.0 - s) * r[4][i])))
            }
            Dense::Hermite([y0, y1, hf0, hf1]) => {
                let d = y1[i] - y0[i];
                y0[i] + s * d + s * (s - 1.0) * ((1.0 - 2.0 * s) * d + (s - 1.0) * hf0[i] + s * hf1[i])
            }
        }
    }
}

struct Trial {
    y1: Y,
    /// (sin, cos) of y1's angle, exact (`sin_cos`): the next step's [`Angle`].
    sc1: (f64, f64),
    /// f(y1): the next step's f0 (DOPRI5 FSAL; RODAS5 evaluates it once the error test passes).
    f1: Y,
    err: f64,
    dense: Dense,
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

/// The stage matrix (I/(gamma h) - J) of a Rosenbrock step, solved through a 3x3 Schur
/// complement: the Jacobian is [[0, I], [P, V]] in (position, velocity) blocks (x' = v exactly),
/// so (g I - J)(a, b) = (r1, r2) gives (g I - V - P/g) b = r2 + P r1 / g and a = (r1 + b) / g.
/// Solving for the velocity increments b (not the positions) keeps a velocity that no force
/// changes exactly unchanged (a free spin stays bit-exact). The 3x3 inverse is formed once per
/// step; each stage solve is then two 3x3 products.
struct StageSolver {
    ig: f64,
    /// P / g.
    pg: [[f64; 3]; 3],
    /// (g I - V - P/g)^-1.
    inv: [[f64; 3]; 3],
}

impl StageSolver {
    fn new(jac: &Mat, g: f64) -> Option<StageSolver> {
        debug_assert!((0..3).all(|r| (0..6).all(|c| jac[r][c] == if c == r + 3 { 1.0 } else { 0.0 })));
        let ig = 1.0 / g;
        let mut pg = [[0.0; 3]; 3];
        let mut m = [[0.0; 3]; 3];
        for r in 0..3 {
            for c in 0..3 {
                pg[r][c] = jac[3 + r][c] * ig;
                m[r][c] = -jac[3 + r][3 + c] - pg[r][c];
            }
            m[r][r] += g;
        }
        let cof = |r: usize, c: usize| {
            let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
            let (c1, c2) = ((c + 1) % 3, (c + 2) % 3);
            m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1]
        };
        let det = m[0][0] * cof(0, 0) + m[0][1] * cof(0, 1) + m[0][2] * cof(0, 2);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let id = 1.0 / det;
        // inverse = adjugate / det; adj[r][c] = cofactor(c, r).
        let inv = std::array::from_fn(|r| std::array::from_fn(|c| cof(c, r) * id));
        Some(StageSolver { ig, pg, inv })
    }

    /// Solves (g I - J) k = b for the six mechanical rows; the quadratures (rows 6, 7, which do
    /// not feed back) follow by substitution: g k_r = b_r + J_r k.
    #[inline]
    fn solve(&self, jac: &Mat, b: &Y) -> Y {
        let mut rhs = [0.0; 3];
        for r in 0..3 {
            rhs[r] = b[3 + r] + self.pg[r][0] * b[0] + self.pg[r][1] * b[1] + self.pg[r][2] * b[2];
        }
        let mut o = [0.0; NY];
        for r in 0..3 {
            let v = self.inv[r][0] * rhs[0] + self.inv[r][1] * rhs[1] + self.inv[r][2] * rhs[2];
            o[3 + r] = v;
            o[r] = (b[r] + v) * self.ig;
        }
        for r in 6..NY {
            let mut s = b[r];
            for c in 0..6 {
                s += jac[r][c] * o[c];
            }
            o[r] = s * self.ig;
        }
        o
    }
}

/// The angle at a step's start with its (sin, cos), computed once (`sin_cos`); a stage's
/// (sin, cos) is rotated from it by the stage's increment of theta (a few ulp from `sin_cos` of
/// the stage angle, without its cost: it was 45 % of a right-hand side).
#[derive(Clone, Copy)]
struct Angle {
    theta: f64,
    s: f64,
    c: f64,
}

impl Angle {
    #[inline]
    fn new(theta: f64) -> Angle {
        let (s, c) = theta.sin_cos();
        Angle { theta, s, c }
    }

    /// (sin, cos) of `theta`: the rotation by d = theta - self.theta (exact in floating point for
    /// nearby angles) with the Taylor series of sin d and cos d - 1 for |d| <= 1/16 (truncation
    /// below 1e-20), else `sin_cos`.
    #[inline(always)]
    fn at(&self, theta: f64) -> (f64, f64) {
        let d = theta - self.theta;
        if d.abs() <= 0.0625 {
            const S3: f64 = 1.0 / 6.0;
            const S5: f64 = 1.0 / 20.0;
            const S7: f64 = 1.0 / 42.0;
            const S9: f64 = 1.0 / 72.0;
            const C4: f64 = 1.0 / 12.0;
            const C6: f64 = 1.0 / 30.0;
            const C8: f64 = 1.0 / 56.0;
            const C10: f64 = 1.0 / 90.0;
            let d2 = d * d;
            let sd = d - d * d2 * S3 * (1.0 - d2 * S5 * (1.0 - d2 * S7 * (1.0 - d2 * S9)));
            let cm1 = -0.5 * d2 * (1.0 - d2 * C4 * (1.0 - d2 * C6 * (1.0 - d2 * C8 * (1.0 - d2 * C10))));
            (self.s + (self.s * cm1 + self.c * sd), self.c + (self.c * cm1 - self.s * sd))
        } else {
            theta.sin_cos()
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

    /// f at a stage: (sin, cos) of its angle rotated from the step's start `a0`.
    #[inline]
    fn fs(&mut self, plant: &Plant, a0: &Angle, y: &Y) -> Y {
        self.stats.rhs_evals += 1;
        let (s, c) = a0.at(y[2]);
        let mut d = [0.0; NY];
        plant.rhs_sc(y, s, c, Some(&self.active), &mut d);
        d
    }

    /// f at a step's end, with the exact (sin, cos) of its angle for the next step.
    #[inline]
    fn f_end(&mut self, plant: &Plant, y: &Y) -> (Y, (f64, f64)) {
        self.stats.rhs_evals += 1;
        let sc = y[2].sin_cos();
        let mut d = [0.0; NY];
        plant.rhs_sc(y, sc.0, sc.1, Some(&self.active), &mut d);
        (d, sc)
    }

    fn dopri(&mut self, plant: &Plant, tol: &Tol, a0: &Angle, y0: &Y, k1: &Y, h: f64) -> Trial {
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

    fn jacobian(&mut self, plant: &Plant, a0: &Angle, y: &Y) -> Mat {
        self.stats.jacobians += 1;
        plant.jacobian_sc(y, a0.s, a0.c, &self.active)
    }

    #[allow(clippy::too_many_arguments)]
    fn rodas(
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
                // The step is redone to end on the switch: this sample is past it (the trial
                // integrates the field of the current contact set, so past an onset its dense
                // output runs into the obstacle) and must not count toward the peaks.
                return best;
            }
            for (p, &gj) in self.peak.iter_mut().zip(&g) {
                *p = p.max(gj);
            }
            prev = s;
        }
        None
    }

    /// Bring the contact set in line with the state (inputs such as pin protrusion may have changed).
    pub(crate) fn sync_contacts(&mut self, plant: &mut Plant, t: f64, y: &Y) {
        let mut g = [0.0; NC];
        plant.penetrations(y[0], y[1], &mut g);
        for j in 0..NC {
            let now = g[j] > 0.0;
            if now != self.active[j] {
                self.flip(plant, j, now, t, y);
            }
        }
    }

    /// Contact `j` begins (`on`) or ends at time `t`, state `y`.
    fn flip(&mut self, plant: &mut Plant, j: usize, on: bool, t: f64, y: &Y) {
        self.active[j] = on;
        self.stats.events += 1;
        if on {
            self.impacts[j] += 1;
            if j == 0 {
                self.impacts_wall += 1;
                if self.first_wall < 0.0 {
                    self.first_wall = t;
                }
            } else {
                self.impacts_pins += 1;
            }
            self.onset_speed[j] = plant.penetration_rate(j, y);
            plant.set_onset_speed(j, self.onset_speed[j]);
        } else if j > 0 {
            // A pin impact is an isolated bounce, not a chattering contact: once it is over
            // DOPRI5 takes the free flight at once (the hold of FREE_HOLD is for the wall).
            self.free_time = FREE_HOLD;
        }
    }

    /// Running accounts over one accepted step from `y0` (derivative `f0`), dt long, with the
    /// contact set `self.active` throughout (steps end at every located onset and release).
    /// Contact times add dt. The maxima of r and of each active contact's normal force are those
    /// of the step's dense output, not only of its ends ([`step_max`]), so they do not depend on
    /// where communication points cut the steps.
    fn accumulate(&mut self, plant: &Plant, y0: &Y, f0: &Y, tr: &Trial, dt: f64) {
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
        for j in 0..NC {
            if self.active[j] {
                self.contact_time[j] += dt;
                let (n0, n1) =
                    (plant.normal_force_and_rate(j, y0, f0), plant.normal_force_and_rate(j, y1, f1));
                let force = |s: f64| plant.normal_force_and_rate(j, &at(s), &[0.0; NY]).0;
                self.force_max[j] = step_max(self.force_max[j], dt, n0, n1, force);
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

    /// RODAS5 controller (predictive, Gustafsson), exponent 1/5 (error estimate of order 4).
    /// `err_old` holds the previous accepted error to the power 1/5: one `powf` per step.
    fn ros_control(&mut self, h: f64, err: f64, accepted: bool) -> f64 {
        let e5 = err.max(1e-300).powf(0.2);
        let mut fac = (e5 / 0.9).clamp(1.0 / 6.0, 5.0);
        if accepted {
            if !self.first {
                let pred = ((self.h_old / h) * (e5 * e5 / self.err_old) / 0.9).clamp(1.0 / 6.0, 5.0);
                fac = fac.max(pred);
            }
            self.first = false;
            self.h_old = h;
            // (max(err, 1e-2))^(1/5)
            self.err_old = e5.max(0.3981071705534972);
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
            self.first = true;
            self.fac_old = 1e-4;
            self.free_time = 0.0;
        }
    }

    /// Integrate from `*t` to exactly `t_end` with the plant's inputs held.
    pub(crate) fn advance(
        &mut self,
        plant: &mut Plant,
        rtol: f64,
        atol: f64,
        t: &mut f64,
        y: &mut Y,
        t_end: f64,
    ) -> Result<(), String> {
        let tol = Self::tol(rtol, atol);
        self.sync_contacts(plant, *t, y);
        let mut g = [0.0; NC];
        plant.penetrations(y[0], y[1], &mut g);
        self.peak = g.map(|gj| gj.max(0.0));
        let mut f0 = self.f(plant, y);
        let mut a0 = Angle::new(y[2]);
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
            let mut h = self.h.min(H_MAX).min(self.no_tunnel(plant, y, &f0)).min(self.grade(plant, y, rtol));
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
                Method::Explicit => Some(self.dopri(plant, &tol, &a0, y, &f0, h)),
                Method::Rosenbrock => {
                    if jac.is_none() {
                        jac = Some(self.jacobian(plant, &a0, y));
                    }
                    let j = jac.as_ref().expect("set above");
                    self.rodas(plant, &tol, &a0, y, &f0, j, h)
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
            let tr = trial.expect("checked");
            let event_j = pending.take().map(|(_, j)| j);
            let mut end_j = None;
            if let Some((s, j)) = self.find_event(plant, &tr, h, *t, event_j) {
                let tol_s = 1e-14 * (1.0 + t.abs()) / h;
                if s <= 2.0 * tol_s {
                    // The switch is at the start of the step: retry from the same state with the
                    // new contact set, and the Jacobian of that set.
                    self.flip(plant, j, !self.active[j], *t, y);
                    self.cap_after_onset(plant, j);
                    jac = None;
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
                jac = None;
            }
            let h_new = match self.method {
                Method::Explicit => self.dp_control(h, tr.err, true),
                Method::Rosenbrock => self.ros_control(h, tr.err, true),
            };
            self.rejected_last = false;
            let t0 = *t;
            *t = if to_end { t_end } else { *t + h };
            self.accumulate(plant, y, &f0, &tr, *t - t0);
            *y = tr.y1;
            f0 = tr.f1;
            a0 = Angle { theta: y[2], s: tr.sc1.0, c: tr.sc1.1 };
            let h_prev = self.h;
            self.h = if to_end { h_new.max(h_prev) } else { h_new };
            for j in [event_j, end_j].into_iter().flatten() {
                self.flip(plant, j, !self.active[j], *t, y);
                self.cap_after_onset(plant, j);
                if self.active[j] && plant.restitution() {
                    // The onset set this contact's damping: f(y) with it, for the next step.
                    f0 = self.f(plant, y);
                }
            }
            match self.method {
                // Any contact is handed to RODAS5 at once: slip below v_reg is stiff, and even an
                // elastic impact takes fewer RODAS5 than DOPRI5 steps at these tolerances.
                Method::Explicit => {
                    if self.any_active() {
                        self.set_method(Method::Rosenbrock);
                    }
                }
                Method::Rosenbrock => {
                    // Chattering contact returns within milliseconds: stay implicit until the
                    // disc has been free for a while.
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

    /// A step that cannot jump over a contact. A penetration grows at most as fast as the
    /// disc centre moves (d delta / dt = n . v_B), so a step in which B travels less than the
    /// smallest gap cannot reach a contact it does not touch: the event search then sees every
    /// onset on the dense output instead of trusting its samples to fall inside a 55 us pin
    /// impact. The step keeps B's travel |v| h + |a| h^2 / 2 (speed and acceleration at the
    /// start) within half the gap, but is never cut below four onset caps: the search's
    /// quarter-step samples then still land inside every impact (which lasts ~20 caps); only a
    /// graze shorter than one cap, whose impulse is negligible, can fall between them.
    fn no_tunnel(&self, plant: &Plant, y: &Y, f: &Y) -> f64 {
        if !plant.contacts {
            return f64::INFINITY;
        }
        let (v2, a) = (y[3] * y[3] + y[4] * y[4], f[3].hypot(f[4]));
        let v = v2.sqrt();
        let mut h = f64::INFINITY;
        for j in 0..NC {
            if self.active[j] {
                continue;
            }
            let Some((gap, rate, w)) = plant.gap_rate(j, y) else { continue };
            let half_gap = 0.5 * gap.max(0.0);
            // Positive root of a h^2 / 2 + v h = half_gap (h = half_gap / v when a = 0).
            let travel = if a > 0.0 {
                2.0 * half_gap / (v + (v * v + 2.0 * a * half_gap).sqrt())
            } else if v > 0.0 {
                half_gap / v
            } else {
                f64::INFINITY
            };
            // The penetration itself: g(t) <= g(0) + rate t + acc t^2 / 2 with its rate n . v and
            // |g''| = |n . a + w (|v|^2 - rate^2)| <= |a| + |w| |v|^2 (d n / dt = w (I - n n^T) v),
            // so the step keeps g below -half_gap; far sharper than the travel of B when B moves
            // across or away from the contact (after a release).
            let acc = a + w.abs() * v2;
            let along = if acc > 0.0 {
                2.0 * half_gap / (rate + (rate * rate + 2.0 * acc * half_gap).sqrt())
            } else if rate > 0.0 {
                half_gap / rate
            } else {
                f64::INFINITY
            };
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
            h = h.min(travel.max(along).max(seen).max(4.0 * plant.onset_cap(j, v)));
        }
        h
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
    fn grade(&self, plant: &Plant, y: &Y, rtol: f64) -> f64 {
        if plant.restitution() {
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
                let c = (3.2 * rtol.powf(1.0 / 6.0)).min(1.0);
                let floor = 10.0 * plant.onset_cap(j, self.onset_speed[j]) * rtol.powf(1.0 / (n + 1.0));
                let (delta, rate) = plant.penetration_and_rate(j, y);
                h = h.min((c * delta.max(0.0) / rate.abs()).max(floor));
            }
        }
        h
    }

    fn cap_after_onset(&mut self, plant: &Plant, j: usize) {
        if self.active[j] {
            self.h = self.h.min(plant.onset_cap(j, self.onset_speed[j]));
        }
    }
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
    if !(a.1 > 0.0 && b.1 < 0.0) || a.0.max(b.0) + 0.25 * dt * (a.1 - b.1) < current {
        return ends;
    }
    // Golden section to 1e-9 of the step: the value there is flat to ~1e-18 relative.
    const R: f64 = 0.618_033_988_749_894_9;
    let (mut lo, mut hi) = (0.0, 1.0);
    let (mut c, mut d) = (hi - R * (hi - lo), lo + R * (hi - lo));
    let (mut gc, mut gd) = (g(c), g(d));
    while hi - lo > 1e-9 {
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
    ends.max(gc).max(gd)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gaussian elimination with partial pivoting on the full 8x8 stage matrix (g I - J).
    fn dense_solve(jac: &Mat, g: f64, b: &Y) -> Y {
        let mut a = [[0.0; NY + 1]; NY];
        for r in 0..NY {
            for c in 0..6 {
                a[r][c] = -jac[r][c];
            }
            a[r][r] += g;
            a[r][NY] = b[r];
        }
        for k in 0..NY {
            let p = (k..NY).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs())).expect("rows");
            a.swap(k, p);
            for r in k + 1..NY {
                let l = a[r][k] / a[k][k];
                for c in k..=NY {
                    a[r][c] -= l * a[k][c];
                }
            }
        }
        let mut x = [0.0; NY];
        for k in (0..NY).rev() {
            let s: f64 = (k + 1..NY).map(|c| a[k][c] * x[c]).sum();
            x[k] = (a[k][NY] - s) / a[k][k];
        }
        x
    }

    /// The Schur-complement stage solve against Gaussian elimination on the whole matrix, for
    /// Jacobians of the plant's block shape: soft and pin-stiff contacts, short and long steps.
    #[test]
    fn stage_solver_matches_gaussian_elimination() {
        for stiff in [2e2, 4e7, 3.3e9] {
            let mut jac: Mat = [[0.0; 6]; NY];
            for r in 0..3 {
                jac[r][3 + r] = 1.0;
            }
            for r in 3..NY {
                for c in 0..6 {
                    jac[r][c] = ((r * 7 + c * 3) % 5) as f64 - 2.0;
                }
            }
            jac[3][0] -= stiff;
            jac[4][1] -= 0.5 * stiff;
            jac[5][4] -= 4e6; // friction: slip couples vy into omega
            for g in [3.0, 4e2, 1e6] {
                let st = StageSolver::new(&jac, g).expect("regular");
                let b = [1.0, -2.0, 3.0, 0.5, -1.5, 2.5, 0.7, -0.3];
                let k = st.solve(&jac, &b);
                let k_ref = dense_solve(&jac, g, &b);
                for group in [0..3, 3..6, 6..8] {
                    let scale = k_ref[group.clone()].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    for r in group {
                        assert!(
                            (k[r] - k_ref[r]).abs() <= 1e-10 * scale,
                            "stiffness {stiff:e}, g {g}, row {r}: {:e} vs {:e}",
                            k[r],
                            k_ref[r]
                        );
                    }
                }
            }
        }
    }

    /// RODAS5 at fixed steps on the plant in free flight (nonlinear through the unbalance):
    /// halving the step divides the global error by 2^5 (order 5), which a wrong coefficient
    /// would break.
    #[test]
    fn rodas5_converges_with_order_five() {
        use super::super::params::{RotorInputs, RotorParams};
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
                let jac = plant.jacobian(&y, &[false; NC]);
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

    /// The rotated (sin, cos) of a stage agrees with `sin_cos` to a few ulp, on both sides of the
    /// series' range and at large angles.
    #[test]
    fn rotated_angle_matches_sin_cos() {
        for theta0 in [0.0, 0.3, -2.0, 1234.5678, 2.0e4] {
            let a = Angle::new(theta0);
            for d in [0.0, 1e-9, -3e-5, 0.01, -0.0625, 0.0625, 0.07, -0.5] {
                let (s, c) = a.at(theta0 + d);
                let (se, ce) = (theta0 + d).sin_cos();
                assert!(
                    (s - se).abs() <= 4e-16 && (c - ce).abs() <= 4e-16,
                    "{theta0} + {d}: {s} {c} vs {se} {ce}"
                );
            }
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

    /// The analytic Jacobian of the RODAS5 steps against central differences: free flight, wall
    /// contact sliding and rolling (slip of order v_reg), one pin, two pins at the 45 degree
    /// corner; torque, speed and prescribed drive; with and without contact damping.
    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        use super::super::params::{ContactLaw, DriveMode, RotorInputs, RotorParams};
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
        let rc = 4.7595e-3; // r_free at 45 degrees is 4.75849 mm (docs/model.md, pin geometry)
        let corner = [rc * (PI / 4.0).cos(), rc * (PI / 4.0).sin(), 5.0, 0.02, 0.01, -12.0, 0.0, 0.0];
        cases.push(("two pins", base.clone(), pins, corner));
        // Restitution law: Hertz wall sliding, rolling and damped, a Hertz pin, a linear-exponent
        // pin at low restitution (D from an onset at 0.05 m/s).
        let mut hertz = RotorParams { contact_law: ContactLaw::Restitution, ..nopin.clone() };
        (hertz.wall.n, hertz.wall.k, hertz.wall.e) = (1.5, 3e10, 0.5);
        cases.push(("hertz wall slip", hertz.clone(), u, wall));
        cases.push(("hertz wall rolling", hertz, u, roll));
        let mut hpin = RotorParams { contact_law: ContactLaw::Restitution, ..base.clone() };
        (hpin.pin.n, hpin.pin.k, hpin.pin.e) = (1.5, 1e10, 0.7);
        cases.push(("hertz pin", hpin.clone(), pins, pin));
        hpin.pin = RotorParams::default().pin;
        hpin.pin.e = 0.3;
        cases.push(("restitution pin", hpin, pins, pin));
        for (name, p, u, y) in cases {
            let mut plant = Plant::new(&p, &u);
            for j in 0..NC {
                plant.set_onset_speed(j, 0.05);
            }
            let mut g = [0.0; NC];
            plant.penetrations(y[0], y[1], &mut g);
            let touching = g.iter().filter(|&&v| v > 0.0).count();
            let expect = match name {
                "free" => 0,
                "two pins" => 2,
                _ => 1,
            };
            assert_eq!(touching, expect, "{name}: contacts {g:?}");
            let ja = plant.jacobian(&y, &g.map(|v| v > 0.0));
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

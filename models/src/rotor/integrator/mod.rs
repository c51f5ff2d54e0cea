//! Adaptive integrator with contact-event location: Dormand-Prince 5(4) in free flight,
//! Dormand-Prince 8(5,3) in a sliding pin impact, Rosenbrock RODAS5 in wall contact and where
//! a slip is near zero.
//!
//! Why our own: the crates looked at do not fit the plant. `ode_solvers` (Dopri5/Dop853) has no
//! event location and no access to its step state; `differential-equations` has events (Brent on
//! the dense output) but its solver state (step size, controller memory) is not serialisable, so
//! an FMU snapshot could not resume bit-for-bit; `diffsol` (BDF/SDIRK, events) is a large generic
//! stack built around its DSL and heap vectors, heavy for a 6-state system called every 1 ms of
//! co-simulation; `russell_ode` (DoPri5/8, Radau5) pulls `russell_lab`, which links OpenBLAS/LAPACK
//! through FFI (the crate must stay pure Rust, nalgebra + serde only). An 8-state problem is
//! small enough that a hand-written stepper on `[f64; 8]` arrays is allocation-free and fast
//! (the stage matrix reduces to a 3x3 block, see [`stage_solver::StageSolver`]).
//!
//! Method. The state is `[x, y, theta, vx, vy, omega, D, W]` (D, W are quadratures of dissipated and
//! input work, integrated with the same stages).
//! * Free flight: DOPRI5 with FSAL, PI step control (beta 0.04) and its 4th-order dense output
//!   (Hairer-Norsett-Wanner, "Solving ODEs I", II.5 and the dopri5 code).
//! * Sliding pin impact: DOP853 (see `dop853.rs`: ~6 steps per 55 us impact where RODAS5 took
//!   ~24), while h times the slip's rate ([`Plant::slip_rate`]) stays within its stability
//!   bound and no trial fails on the friction's kink ([`ERR_KINK`]); then RODAS5 takes the rest
//!   of the impact. Measured on the 20 s run-up with four pins: 1.26x fewer instructions per
//!   pin impact (BENCHMARKS.md section 5); in the slow phase most of an impact's work is the
//!   slip's passage through zero, which stays RODAS5's.
//! * Contact: regularised friction with a slip below v_reg is stiff, with an eigenvalue
//!   ~ mu N / (m_eff v_reg) ~ 4e6 1/s in rolling (docs/model.md, contact stiffness). Every
//!   wall onset hands the step to RODAS5 (Di Marzo's coefficients, Hairer-Wanner "Solving
//!   ODEs II"; 8 stages, order 5(4), L-stable, stiffly accurate), with the analytic Jacobian of
//!   `Plant::jacobian` (checked against central differences by its unit test in dynamics.rs)
//!   taken on the located contact set, and a cubic Hermite dense output for the event search.
//!   It switches back to DOPRI5 after [`FREE_HOLD`] without contact (a chattering contact would
//!   otherwise flip methods every bounce). Measured on the 20 s no-pin run-up (`cargo bench -p
//!   models --bench runup`): the rolling phase is accuracy-bound, not stability-bound (the omega
//!   error sets the step in 95 % of steps, following the 1 kHz radial contact oscillation), so
//!   order 5 needs 2.6x fewer steps than RODAS4 did, and eager switching needs 4x fewer steps
//!   than DOPRI5 at its stability limit in the chattering phase.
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
//!   (default [`DEFAULT_MAX_STEPS`]) and fails if a step falls below [`TIME_RES`] (1 + |t|) s or a state
//!   turns NaN, so a call always returns.
//!
//! Files, one concern each:
//! * `mod.rs`: the [`Integrator`] state (part of an FMU snapshot) and [`Integrator::advance`], the
//!   step loop that ties the rest together;
//! * `ahead.rs`: a free-flight step taken past the communication point, read on by the next
//!   calls;
//! * `trial.rs`: what a trial step is made of: stage evaluation with the rotated angle, stage
//!   combination, the error norm, the result with its dense output;
//! * `dopri5.rs`: the Dormand-Prince tableau, its trial step and PI step control;
//! * `dop853.rs`: the Dormand-Prince 8(5,3) tableau, its trial step and step control;
//! * `rodas5.rs`: the RODAS5 tableau, its trial step and predictive step control;
//! * `stage_solver.rs`: the linear stage solve of a Rosenbrock step;
//! * `stepping.rs`: the parts of one step of `advance`: its size, its trial, a rejection, the
//!   switch it meets, and the method for the next;
//! * `events.rs`: contact onset and release: location on the dense output, the contact set;
//! * `step_caps.rs`: the bounds a contact puts on the step (no tunnelling, onset cap, grading);
//! * `diagnostics.rs`: solver counters and the running accounts (maxima, contact times).

// Index loops over fixed-size state arrays read like the formulas; coefficients are as published.
#![allow(clippy::needless_range_loop, clippy::excessive_precision)]

mod ahead;
mod diagnostics;
mod dop853;
mod dopri5;
mod events;
mod rodas5;
mod stage_solver;
mod step_caps;
mod stepping;
mod trial;

pub use diagnostics::SolverStats;

use super::contact::ContactMemory;
use super::dynamics::{Plant, NC, NY};
use serde::{Deserialize, Serialize};
use stepping::{Call, Switch};
use trial::{Angle, Tol};

/// Largest step, s (keeps the contact sampling dense enough to catch grazing contacts).
pub(crate) const H_MAX: f64 = 0.01;
/// Contact-free time after which the Rosenbrock phase ends, s.
pub const FREE_HOLD: f64 = 0.02;
/// Default bound on internal steps per `advance` call: about 1-3 s of CPU, so an impossible
/// step (a stiffness no tolerance can follow, a step of 1e300 s) fails instead of hanging the
/// master, which cannot cancel a synchronous `fmi2DoStep`. The 20 s run-ups need ~1e5 steps
/// per second of rolling contact, so one call may still cover several seconds.
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000;

/// Scale of atol per mechanical state (see module docs).
const ATOL_SCALE: [f64; NY] = [1.0, 1.0, 1e3, 10.0, 10.0, 1e3, 1e3, 1e3];
/// Time resolution relative to 1 + |t|: events are located to it and no step may be shorter
/// (at least ~45 ulp of t: a shorter step would move t by rounding noise only).
const TIME_RES: f64 = 1e-14;
/// First step when none is known (the first call), s: a cautious guess, short against every
/// free-flight time scale; the controllers grow it by up to 6-10x per step, so it costs a
/// handful of steps once.
const H_INIT: f64 = 1e-5;
/// A step longer than the rest of the call by more than this fraction may go past its end
/// (see `ahead.rs`); a shorter excess is cut to the end.
const END_AHEAD: f64 = 0.01;
/// A step within this fraction of the rest of the call is the rest (t_end - t rounds).
const END_ROUND: f64 = 1e-9;
/// A step that would leave less than this fraction of itself before t_end is stretched to
/// t_end, instead of a sliver step after it.
const END_STRETCH: f64 = 1e-3;
/// Step-size safety factor of both controllers (the codes' 0.9): the new step aims at an error
/// of 0.9^5 ~ 0.6 of the tolerance, so that most steps pass.
const SAFETY: f64 = 0.9;
/// Floor of the error in the controllers: keeps `powf` and the division finite on an exact step.
const ERR_FLOOR: f64 = 1e-300;
/// Error of a rejected DOP853 trial beyond which the step met the friction's turn near zero slip
/// rather than being a little too long: a step aims at an error of ~0.6, and one that grew too
/// much on a smooth field misses by a few times; at the turn the trials gave 30 to 1e5.
const ERR_KINK: f64 = 10.0;
/// Error taken for a trial that turned non-finite: shrinks the step by the controllers' limit.
const ERR_NON_FINITE: f64 = 1e10;

/// `TIME_RES` (1 + |t|): the time resolution at t, s.
#[inline]
fn time_res(t: f64) -> f64 {
    TIME_RES * (1.0 + t.abs())
}

/// Which stepper is in use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    /// Dormand-Prince 5(4).
    Explicit,
    /// Dormand-Prince 8(5,3) (a sliding pin impact).
    Explicit8,
    /// RODAS5 Rosenbrock (wall contact, a slip near zero).
    Rosenbrock,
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
    /// Each contact's onset speed and grip: set at the located events, read by the plant.
    pub memory: ContactMemory,
    /// Time spent in each contact since the start: the sum of its located onset-to-release
    /// intervals, s.
    pub contact_time: [f64; NC],
    /// Largest normal force of each contact since the start, N (see [`Integrator::accumulate`]).
    pub force_max: [f64; NC],
    /// Normal impulse above the holding force of each pin's current impact so far, N s (0 out
    /// of contact; index 0, the wall, stays 0: no output reads it).
    pub impulse_now: [f64; NC],
    /// Normal impulse above the holding force of each pin's finished impacts since the start,
    /// N s (index 0 stays 0).
    pub impulse: [f64; NC],
    /// Motor periods each pin's finished impacts slipped it (docs/model.md, pin back-drive).
    pub slips: [u64; NC],
    /// Time each pin's normal force spent above its stall load since the start, s (the
    /// wall's entry is unused).
    pub overload: [f64; NC],
    /// Largest radius |r_B| since the start, m.
    pub r_max: f64,
    /// Whirl angle the disc centre has travelled about the bearing centre since the start, in
    /// either direction, rad (see [`Integrator::accumulate`]).
    pub whirl_travel: f64,
    /// Time of the first wall onset, s (-1 before it).
    pub first_wall: f64,
    pub stats: SolverStats,
    pub max_steps: u64,
    /// Where the last `advance` call ended: its state, f there and (sin, cos) of its angle, the
    /// next call's f0 if it starts there with the same plant (the owner clears it when the
    /// inputs change).
    pub end: Option<StepEnd>,
    /// A free-flight step taken past the last communication point (see `ahead.rs`; the owner
    /// clears it when the inputs change).
    pub ahead: Option<ahead::Ahead>,
}

impl Integrator {
    /// Checks an integrator that did not come from [`Integrator::default`] (a restored FMU
    /// state): every number finite, step sizes and accounts not negative, the step bound at
    /// least 1, and the kept step end and step ahead finite.
    /// `r_b` (the bearing radius) bounds the radius and every penetration: the disc's centre
    /// cannot leave the bearing, and a larger value would overflow the outputs derived from it.
    pub(crate) fn validate(&self, r_b: f64) -> Result<(), String> {
        let scalars =
            [self.h, self.fac_old, self.err_old, self.h_old, self.free_time, self.r_max, self.whirl_travel];
        let accounts = [
            &self.peak,
            &self.contact_time,
            &self.force_max,
            &self.impulse_now,
            &self.impulse,
            &self.overload,
        ];
        let non_negative = scalars.iter().chain(accounts.into_iter().flatten()).all(|v| v.is_finite() && *v >= 0.0)
            // A pin stepping in on a receding disc starts a contact at a negative rate.
            && self.memory.onset_speed.iter().chain([&self.first_wall]).all(|v| v.is_finite());
        if !non_negative {
            return Err(
                "rotor: the integrator's state holds a negative or non-finite step, factor or account".into(),
            );
        }
        if self.r_max > r_b || self.peak.iter().any(|&p| p > r_b) {
            return Err(format!(
                "rotor: the integrator's largest radius or penetration exceeds the bearing radius {r_b} m"
            ));
        }
        if self.max_steps == 0 {
            return Err("rotor: the integrator's step bound max_steps is 0".into());
        }
        if let Some(e) = &self.end {
            if !(e.y.iter().chain(&e.f).chain([&e.s, &e.c]).all(|v| v.is_finite())) {
                return Err("rotor: the integrator's kept step end is not finite".into());
            }
        }
        if self.ahead.as_ref().is_some_and(|a| !a.is_valid()) {
            return Err("rotor: the integrator's step ahead is not finite or not within its step".into());
        }
        Ok(())
    }
}

/// The end of an `advance` call (see [`Integrator::end`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct StepEnd {
    y: Y,
    f: Y,
    s: f64,
    c: f64,
}

impl Default for Integrator {
    fn default() -> Self {
        Integrator {
            h: 0.0,
            method: Method::Explicit,
            fac_old: dopri5::FAC_OLD_MIN,
            err_old: rodas5::ERR_OLD_MIN,
            h_old: 0.0,
            first: true,
            rejected_last: false,
            free_time: 0.0,
            active: [false; NC],
            impacts_wall: 0,
            impacts_pins: 0,
            impacts: [0; NC],
            peak: [0.0; NC],
            memory: ContactMemory::default(),
            contact_time: [0.0; NC],
            force_max: [0.0; NC],
            impulse_now: [0.0; NC],
            impulse: [0.0; NC],
            slips: [0; NC],
            overload: [0.0; NC],
            r_max: 0.0,
            whirl_travel: 0.0,
            first_wall: -1.0,
            stats: SolverStats::default(),
            max_steps: DEFAULT_MAX_STEPS,
            end: None,
            ahead: None,
        }
    }
}

type Y = [f64; NY];
type Mat = [[f64; 6]; NY];

impl Integrator {
    /// The error norm's tolerances: `atol` scaled per state by [`ATOL_SCALE`].
    fn tol(rtol: f64, atol: f64) -> Tol {
        let mut a = [0.0; NY];
        for i in 0..NY {
            a[i] = atol * ATOL_SCALE[i];
        }
        Tol { rtol, atol: a }
    }

    /// The step after an accepted one of `h`: the controller's `hn`, but no growth right after a
    /// rejection (as in Hairer's codes).
    #[inline]
    fn after_accept(&self, h: f64, hn: f64) -> f64 {
        if self.rejected_last {
            hn.min(h)
        } else {
            hn
        }
    }

    /// Any contact in the located set.
    fn any_active(&self) -> bool {
        self.active.iter().any(|&a| a)
    }

    /// Whether a step of `h` of an explicit method would be unstable on the slip of a located
    /// contact: h times the slip's rate ([`Plant::slip_rate`]) beyond DOP853's real-axis bound.
    fn slip_stiff(&self, plant: &Plant, y: &Y, h: f64) -> bool {
        (0..NC).any(|j| self.active[j] && h * plant.slip_rate(j, y, &self.memory) > dop853::STABLE_H_LAMBDA)
    }

    /// Switch to method `m` (counted), restarting the controllers' memory of past steps.
    fn set_method(&mut self, m: Method) {
        if self.method != m {
            self.method = m;
            self.stats.switches += 1;
            self.first = true;
            self.fac_old = dopri5::FAC_OLD_MIN;
            self.free_time = 0.0;
        }
    }

    /// Integrate from `*t` to exactly `t_end` with the plant's inputs held: steps sized by the
    /// method's control and the contacts' caps, each trial checked for a switch on its dense
    /// output and redone to end on it (see `stepping.rs` for each part of a step).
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
        let Some((f0, a0)) = self.start_call(plant, t, y, t_end) else { return Ok(()) };
        let mut c =
            Call { f0, a0, jac: None, pending: None, ahead_found_event: false, regripped: [false; NC] };
        let mut steps: u64 = 0;
        while *t < t_end {
            steps += 1;
            if steps > self.max_steps {
                return Err(format!(
                    "rotor: more than {} internal steps in one call (t = {} s): raise the \
                     parameter max_steps, or shorten the communication step",
                    self.max_steps, *t
                ));
            }
            let plan = self.plan_step(plant, rtol, &c, *t, y, t_end)?;
            let h = plan.h;
            if self.method == Method::Explicit8 && self.slip_stiff(plant, y, h) {
                self.set_method(Method::Rosenbrock);
            }
            let tr = match self.trial(plant, &tol, &mut c, y, h) {
                Some(tr) if tr.err <= 1.0 && tr.y1.iter().all(|v| v.is_finite()) => tr,
                failed => {
                    self.reject(plant, h, failed.map_or(f64::INFINITY, |tr| tr.err), &mut c);
                    continue;
                }
            };
            let event_j = c.pending.take().map(|(_, j)| j);
            let end_j = match self.switch_in(plant, &tr, &mut c, event_j, &plan, *t, y) {
                Switch::Redo => continue,
                Switch::AtEnd(j) => Some(j),
                Switch::None => None,
            };
            // Accept.
            self.stats.accepted += 1;
            if self.method == Method::Rosenbrock {
                self.stats.stiff_steps += 1;
                c.jac = None;
            }
            let h_new = self.control(h, tr.err, true);
            self.rejected_last = false;
            c.regripped = [false; NC];
            if plan.past {
                self.h = h_new;
                let (t0, y0) = (*t, *y);
                self.keep_ahead(&tr, &y0, t0, h, t, y, t_end);
                return Ok(());
            }
            let t0 = *t;
            *t = if plan.to_end { t_end } else { *t + h };
            self.accumulate(plant, y, &c.f0, &tr, *t - t0);
            *y = tr.y1;
            c.f0 = tr.f1;
            c.a0 = Angle { theta: y[2], s: tr.sc1.0, c: tr.sc1.1 };
            let h_prev = self.h;
            self.h = if plan.to_end { h_new.max(h_prev) } else { h_new };
            self.switch_at_end(plant, [event_j, end_j], &mut c, *t, y);
            self.choose_method(plant, y, h);
        }
        self.end = Some(StepEnd { y: *y, f: c.f0, s: c.a0.s, c: c.a0.c });
        Ok(())
    }

    /// (sin, cos) of theta at state `y` if the last call ended there (exact, `sin_cos`'s).
    pub(crate) fn end_angle(&self, y: &Y) -> Option<(f64, f64)> {
        self.end.as_ref().filter(|e| e.y == *y).map(|e| (e.s, e.c))
    }
}

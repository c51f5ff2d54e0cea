//! Stepper-driven lead-screw pins (docs/model.md, pin actuators): up to 8 independent pins, driven open
//! loop (the seed) or closed loop with an encoder per pin.
//!
//! # Model
//!
//! * A pin's position is an integer step count; its protrusion is `steps * step_length`,
//!   `step_length = lead * step_angle / 2π` (6.25 µm by default), within `[0, stroke]`.
//! * Steps happen only at the instants of a fixed pulse clock `t_k = k / pulse_rate`
//!   (`k` an integer). [`PinBank::advance`] processes every `t_k` in `(t, t_end]`, using the inputs
//!   held over that step. The clock index is computed from the time with a small tolerance
//!   (`CLOCK_TOL`, 1e-6 periods), never accumulated, so the outputs at a communication point are the same
//!   whatever the communication steps that led there. An order given at `t` moves the pin first at
//!   the next clock instant strictly after `t`: inserting from `t = 0` at 100 pulses/s reaches
//!   280 steps at exactly 2.80 s.
//! * Command mode (`command` is a level): `1` = the insert order stands: every pin goes to
//!   `insert_steps = ceil(insert_length / step_length)` (the nearest whole step at or above it);
//!   `-1` = the retract order stands: every pin goes to 0; `0` = no new order: the drive keeps
//!   going to the last target it was given (the rig's Arduino finishes the pulse chain it started).
//!   A new order reverses a pin in mid-travel at the next pulse instant.
//! * Length mode: pin `i` goes to `round(target[i] / step_length)` (nearest step, halves away
//!   from zero), clipped to `[0, stroke]`; `command` is ignored.
//! * Lost steps to impacts (`load.law` 0, the default; docs/model.md, pin back-drive): the
//!   rotor counts, per pin, the motor periods each impact slipped ([`crate::backdrive`]) and
//!   passes the running count as `slips`; at the start of each step the bank takes the new
//!   periods since the last step, 4 steps each, toward the wall (not below 0). The drive does
//!   not know. So an impact loses the same steps whatever the communication step and the pulse
//!   clock.
//! * Lost steps to a held load (`load.law` 1, the earlier coupling, kept for comparison): at
//!   each pulse instant (whether or not the drive is moving) a pin whose axial load
//!   exceeds `holding_force` is back-driven by one step toward the wall (not below 0) and does not
//!   execute the drive's step of that instant. The drive does not know: its own count
//!   (`drive_steps`) moves as commanded. `steps` is the actual position. `lost_steps` counts
//!   the steps lost, cumulatively: at each instant it grows by `max(0, Δdrive − Δactual)`, so
//!   an overloaded inserting pin loses 2 per instant (the step it did not make and the one it was
//!   pushed back), a holding one 1, a retracting one 0 (the load moves it where the drive wants).
//!   Zero protrusion is a hard stop: a pin there cannot be pushed further, and a retracting drive
//!   that believes it is above zero stalls against it, which re-zeroes the pin (the rig's pins
//!   "returned to zero on reversal").
//! * Speed profile (issue 17; docs/model.md, pin actuators: speed profile): with `accel > 0`
//!   and a start rate `v0 = min(start_rate, pulse_rate)` below `pulse_rate`, each pin's pulses
//!   follow a trapezoidal ramp instead of the fixed clock. A move starts (from rest, after a
//!   reversal, or after an encoder correction) with its first pulse `1/v0` after it is ordered;
//!   after `n` steps in the move, with `s` steps still to go, the next pulse comes `1/v` later,
//!   `v = clamp(min(√(v0² + 2 a n), √(v0² + 2 a (s − 1))), v0, pulse_rate)`: the rate as a
//!   function of the distance (v² = v0² + 2 a s), mirrored for the braking, so the last step
//!   is again at `v0`. A reversal stops the pin at its next pulse instant and restarts it the
//!   other way at `v0`. The loads (and the encoders) are checked on the fixed clock
//!   `k / v0` (the start rate: a faster top rate does not back-drive a pin faster).
//!   Without a ramp (the default: `accel = 0`, or `v0 = pulse_rate`) every pulse is on the
//!   fixed clock, as above.
//! * Pull-out: a pulse issued at a rate above `pullout_rate` is lost (the motor cannot follow:
//!   the drive counts it, the pin does not move), in both modes.
//! * Closed loop (`feedback`): an encoder per pin. At every clock instant, and at every pulse
//!   instant of a ramp, the drive reads the actual position; when it differs from its count
//!   the drive takes the actual position as its count, `resteps` grows by the difference, and
//!   (ramp) the move restarts from rest. The drive then steps again toward the target while the
//!   order stands, and `inserted` reports the encoder's truth.
//! * `reached_at`: the instant a pin's actual position first arrived at its current target (−1
//!   until then; a new target starts it again at −1; a pin pushed away later keeps it); the
//!   bank's value is the latest of its pins' (−1 while one has not arrived).
//! * Status, as the rig's digital lines (from the drive's belief, which is all the rig knows):
//!   `moving` = some pin's drive count differs from its target; `inserted` = every pin's drive
//!   count is at least `insert_steps` ("pins in"); `pins_out` = every drive count is 0;
//!   `done` = a pulse chain has run and ended (false before the first chain and while moving).

use serde::{Deserialize, Serialize};

use crate::backdrive::{Backdrive, STEPS_PER_PERIOD};
use crate::params::{check, Bounds, Choice, Indexed, Param, ParamError};

/// Most pulse instants one [`PinBank::advance`] call processes while pins move.
pub(crate) const MAX_PULSES_PER_STEP: i64 = 10_000_000;

/// Largest number of pins, for the actuators and the rotor alike.
pub const MAX_PINS: usize = 8;

/// Tolerance, in clock periods, when a time is mapped onto a clock: a communication point that is
/// a clock instant up to rounding (e.g. 400 accumulated steps of 7 ms) counts as that instant.
/// 1e-6 periods is far above the rounding of any realistic simulated time and far below a period.
pub(crate) const CLOCK_TOL: f64 = 1e-6;

/// Number of the last clock instant at or before `t`: `floor(t * rate)`, with [`CLOCK_TOL`].
pub(crate) fn clock_index(t: f64, rate: f64) -> i64 {
    (t * rate + CLOCK_TOL).floor() as i64
}

/// Operating mode of the pin drive.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum PinMode {
    /// Insert / retract orders through `command` (the seed's rig).
    #[default]
    Command,
    /// Each pin follows its own `target` length (future work in the seed).
    Length,
}

impl Choice for PinMode {
    const NAME: &'static str = "mode";
    const ALL: &'static [(Self, &'static str)] =
        &[(Self::Command, "command"), (Self::Length, "length control")];
}

/// What back-drives a pin (`load.law`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LoadLaw {
    /// 0: the motor periods each impact slipped, counted by the rotor (`slips`), 4 steps each,
    /// once per impact.
    #[default]
    Impacts,
    /// 1: the load held over a communication step (`force`) against `holding_force` at every
    /// instant of the pulse clock: the earlier coupling, whose lost steps grow with the step and
    /// the clock rate (a 55 us impact is felt for a whole step).
    PeakForce,
}

impl Choice for LoadLaw {
    const NAME: &'static str = "load.law";
    const ALL: &'static [(Self, &'static str)] =
        &[(Self::Impacts, "slips per impact"), (Self::PeakForce, "held force on the pulse clock (legacy)")];
}

/// Parameters of the pin bank (SI units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PinParams {
    /// Number of pins, 1..=8.
    pub count: usize,
    /// Motor step angle, rad (1.8°).
    pub step_angle: f64,
    /// Lead-screw lead, m per turn (1.25 mm).
    pub lead: f64,
    /// Pulse rate of the drive, Hz (100).
    pub pulse_rate: f64,
    /// Largest protrusion, m (5 mm).
    pub stroke: f64,
    /// Insertion length, m (1.1 L_min = 1.74859 mm for 4 pins, Appendix A).
    pub insert_length: f64,
    /// `load.law` 1: largest axial load the stepper holds, N; above it the pin is back-driven.
    pub holding_force: f64,
    /// What back-drives a pin.
    pub load_law: LoadLaw,
    /// The screw and motor (`load.law` 0 reads the rotor's counts; these give the rotor its
    /// law through [`PinParams::slip_law`]).
    pub backdrive: Backdrive,
    /// Command or length-control mode.
    pub mode: PinMode,
    /// Radial gap r₀ of the bearing, m (5 mm): the stroke may not exceed it (a pin standing out
    /// more than the gap would pinch the centred disc).
    pub gap: f64,
    /// Rate of the first pulse of a ramped move, Hz (100); the ramp starts at
    /// `min(start_rate, pulse_rate)`.
    pub start_rate: f64,
    /// Ramp acceleration, pulses/s² (0: no ramp, every pulse on the fixed clock).
    pub accel: f64,
    /// Pull-out rate, Hz: a pulse issued faster than this is lost (1e6: no limit).
    pub pullout_rate: f64,
    /// An encoder per pin: the drive corrects its count and steps again (closed loop).
    pub feedback: bool,
}

/// The pin bank's parameters as data: FMU name, unit and static range of each. `validate`
/// checks them; the pins FMU declares them.
impl PinParams {
    /// Declaration of [`Self::count`], 1..=[`MAX_PINS`].
    pub const COUNT: Param = Param::new("count", "", Bounds::closed(1.0, MAX_PINS as f64));
    /// Declaration of [`Self::step_angle`], rad per full step, at most a turn.
    pub const STEP_ANGLE: Param =
        Param::new("step_angle", "rad", Bounds::positive_up_to(std::f64::consts::TAU));
    /// Declaration of [`Self::lead`], m per turn.
    pub const LEAD: Param = Param::new("lead", "m", Bounds::POSITIVE);
    /// The upper bound keeps one communication step's pulse loop bounded.
    pub const PULSE_RATE: Param = Param::new("pulse_rate", "Hz", Bounds::positive_up_to(1e6));
    /// Also at most the gap and at least one step (checked in `validate`).
    pub const STROKE: Param = Param::new("stroke", "m", Bounds::POSITIVE);
    /// Also at most the stroke after rounding up to a whole step (checked in `validate`).
    pub const INSERT_LENGTH: Param = Param::new("insert_length", "m", Bounds::POSITIVE);
    /// Declaration of [`Self::holding_force`], N (`load.law` 1).
    pub const HOLDING_FORCE: Param = Param::new("holding_force", "N", Bounds::POSITIVE);
    /// Declaration of [`Self::gap`], r0, m.
    pub const GAP: Param = Param::new("gap", "m", Bounds::POSITIVE);
    /// Declaration of [`Self::start_rate`], Hz; bounded as [`Self::PULSE_RATE`] is.
    pub const START_RATE: Param = Param::new("start_rate", "Hz", Bounds::positive_up_to(1e6));
    /// Pulses/s2 (no unit attribute: the FMU's unit table has no 1/s2).
    pub const ACCEL: Param = Param::new("accel", "", Bounds::closed(0.0, 1e12));
    /// Declaration of [`Self::pullout_rate`], Hz.
    pub const PULLOUT_RATE: Param = Param::new("pullout_rate", "Hz", Bounds::POSITIVE);
}

impl Default for PinParams {
    fn default() -> Self {
        Self {
            count: 4,
            step_angle: 1.8_f64.to_radians(),
            lead: 1.25e-3,
            pulse_rate: 100.0,
            stroke: 5e-3,
            insert_length: 1.74859e-3,
            // The seed gives no value. 2π·T_hold/lead for a 0.3 N m holding torque (a small
            // 1.8° stepper), screw friction neglected: ~1.5 kN. Pin impacts reach tens of kN, so
            // series of impacts can lose steps, as the seed reports.
            holding_force: 1500.0,
            load_law: LoadLaw::Impacts,
            backdrive: Backdrive::default(),
            mode: PinMode::Command,
            gap: 5e-3,
            start_rate: 100.0,
            accel: 0.0,
            pullout_rate: 1e6,
            feedback: false,
        }
    }
}

impl PinParams {
    /// Refuse values outside their ranges; the error names the variable and the range.
    pub fn validate(&self) -> Result<(), ParamError> {
        Self::COUNT.check(self.count as f64)?;
        Self::STEP_ANGLE.check(self.step_angle)?;
        Self::LEAD.check(self.lead)?;
        Self::PULSE_RATE.check(self.pulse_rate)?;
        Self::GAP.check(self.gap)?;
        Self::STROKE.check(self.stroke)?;
        // A stroke that is the gap up to rounding (a gap given as R_b - R_d) is the gap.
        let fits = crate::geometry::within_gap(self.stroke, self.gap, self.gap);
        check("stroke", self.stroke, fits, format!("(0, gap = {}] m", self.gap))?;
        check(
            "stroke",
            self.stroke,
            self.stroke >= self.step_length(),
            format!(">= one step = {} m", self.step_length()),
        )?;
        Self::INSERT_LENGTH.check(self.insert_length)?;
        let within = self.insert_length <= self.stroke;
        check("insert_length", self.insert_length, within, format!("(0, stroke = {}] m", self.stroke))?;
        // The insertion, rounded up to a whole step, must still fit in the stroke.
        check(
            "insert_length",
            self.insert_length,
            self.insert_steps() <= self.max_steps(),
            format!("at most stroke = {} m after rounding up to a whole step", self.stroke),
        )?;
        Self::HOLDING_FORCE.check(self.holding_force)?;
        self.backdrive.validate()?;
        Self::START_RATE.check(self.start_rate)?;
        Self::ACCEL.check(self.accel)?;
        Self::PULLOUT_RATE.check(self.pullout_rate)?;
        Ok(())
    }

    /// The back-drive law the rotor applies to this bank's screws and motors.
    pub fn slip_law(&self) -> crate::backdrive::SlipLaw {
        self.backdrive.slip_law(self.lead, self.step_angle)
    }

    /// Rate of the first pulse of a ramped move, Hz.
    pub(crate) fn ramp_start(&self) -> f64 {
        self.start_rate.min(self.pulse_rate)
    }

    /// The pulses follow a ramp (else every pulse is on the fixed clock).
    pub fn ramped(&self) -> bool {
        self.accel > 0.0 && self.ramp_start() < self.pulse_rate
    }

    /// Rate of the clock the loads (and, in closed loop, the encoders) are checked on, Hz: the
    /// pulse rate without a ramp (every pulse instant), the start rate with one (so that a
    /// faster top rate does not back-drive an overloaded pin faster).
    pub(crate) fn clock_rate(&self) -> f64 {
        if self.ramped() {
            self.ramp_start()
        } else {
            self.pulse_rate
        }
    }

    /// Pin travel per motor step, m (`lead * step_angle / 2π`).
    pub fn step_length(&self) -> f64 {
        self.lead * self.step_angle / std::f64::consts::TAU
    }

    /// Steps to the insertion length: the nearest whole step at or above it.
    pub fn insert_steps(&self) -> i64 {
        // The tolerance keeps an exact multiple (e.g. 1.75 mm = 280 steps) from rounding up.
        (self.insert_length / self.step_length() - 1e-9).ceil() as i64
    }

    /// Steps in the full stroke (whole steps only).
    pub fn max_steps(&self) -> i64 {
        (self.stroke / self.step_length() + 1e-9).floor() as i64
    }
}

/// Inputs of one communication step, held constant over it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PinInputs {
    /// 1 insert, 0 hold (no new order), −1 retract; a level (Command mode).
    pub command: i32,
    /// Per-pin target protrusion, m (Length mode), clipped to `[0, stroke]`.
    pub target: [f64; MAX_PINS],
    /// Per-pin axial load from the plant, N, >= 0 (`load.law` 1).
    pub force: [f64; MAX_PINS],
    /// Per-pin motor periods slipped by impacts since the start, from the plant (`load.law` 0):
    /// a running count, never decreasing.
    pub slips: [i64; MAX_PINS],
}

/// The inputs' static ranges (the pins FMU declares them).
impl PinInputs {
    /// Declaration of [`Self::command`]: 1 insert, 0 hold, -1 retract.
    pub const COMMAND: Param = Param::new("command", "", Bounds::closed(-1.0, 1.0));
    /// Declarations of [`Self::force`], `pin[i].force`, N (a contact only pushes).
    pub const FORCE: Indexed =
        Indexed { stem: "pin", field: ".force", unit: "N", bounds: Bounds::NON_NEGATIVE };
    /// Declarations of [`Self::slips`], `pin[i].slips`, periods; at most `i32::MAX`, as the
    /// FMU passes them as Integers.
    pub const SLIPS: Indexed =
        Indexed { stem: "pin", field: ".slips", unit: "", bounds: Bounds::closed(0.0, i32::MAX as f64) };
}

/// Outputs at the current time.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PinOutputs {
    /// Actual protrusion of each pin, m (0 for unused pins).
    pub protrusion: [f64; MAX_PINS],
    /// Actual position of each pin, steps.
    pub steps: [i64; MAX_PINS],
    /// Cumulative steps lost to overload (see the module documentation).
    pub lost_steps: [i64; MAX_PINS],
    /// The drive's count of each pin (what the drive believes), steps.
    pub drive_steps: [i64; MAX_PINS],
    /// Closed loop: steps the encoder corrections added to the way to the target (issued
    /// again), cumulative.
    pub resteps: [i64; MAX_PINS],
    /// Instant the pin's actual position first arrived at its current target, s (−1 until then).
    pub reached_at: [f64; MAX_PINS],
    /// Rate of the pin's next pulse, Hz (0 at rest).
    pub rate: [f64; MAX_PINS],
    /// Latest `reached_at` of the pins (−1 while one has not arrived).
    pub all_reached_at: f64,
    /// Some pin is not yet at its target (drive count).
    pub moving: bool,
    /// Every pin at or beyond the insertion length, as the drive believes ("pins in").
    pub inserted: bool,
    /// Every pin at zero, as the drive believes ("pins out").
    pub pins_out: bool,
    /// A pulse chain has run and ended.
    pub done: bool,
}

/// The bank of pins, with its pulse clock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PinBank {
    p: PinParams,
    step_length: f64,
    insert_steps: i64,
    max_steps: i64,
    /// Current time, s.
    t: f64,
    /// Index of the last pulse instant already processed.
    tick: i64,
    actual: [i64; MAX_PINS],
    drive: [i64; MAX_PINS],
    target: [i64; MAX_PINS],
    lost: [i64; MAX_PINS],
    /// Some drive pulse was ever issued (for `done`).
    pulsed: bool,
    resteps: [i64; MAX_PINS],
    reached: [f64; MAX_PINS],
    /// The target `reached` refers to.
    reached_for: [i64; MAX_PINS],
    /// Ramp: the next pulse of each moving pin, (time, rate); `None` at rest.
    next: [Option<(f64, f64)>; MAX_PINS],
    /// Ramp: direction of the current move (0 at rest) and its steps so far.
    dir: [i64; MAX_PINS],
    run: [i64; MAX_PINS],
    /// `load.law` 0: the rotor's slip counts already applied.
    slips: [i64; MAX_PINS],
    /// `load.law` 0: pins whose load over this step exceeds what the motor can push
    /// ([`crate::backdrive::Backdrive::push_force`]): their pulses toward the wall are lost.
    stalled: [bool; MAX_PINS],
}

impl PinBank {
    /// A bank at rest, all pins out, time 0.
    pub fn new(p: PinParams) -> Result<Self, ParamError> {
        p.validate()?;
        Ok(Self {
            step_length: p.step_length(),
            insert_steps: p.insert_steps(),
            max_steps: p.max_steps(),
            p,
            t: 0.0,
            tick: 0,
            actual: [0; MAX_PINS],
            drive: [0; MAX_PINS],
            target: [0; MAX_PINS],
            lost: [0; MAX_PINS],
            pulsed: false,
            resteps: [0; MAX_PINS],
            reached: [0.0; MAX_PINS],
            reached_for: [0; MAX_PINS],
            next: [None; MAX_PINS],
            dir: [0; MAX_PINS],
            run: [0; MAX_PINS],
            slips: [0; MAX_PINS],
            stalled: [false; MAX_PINS],
        })
    }

    /// Parameters in use.
    pub fn params(&self) -> &PinParams {
        &self.p
    }

    /// Current time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Steps to the insertion length.
    pub fn insert_steps(&self) -> i64 {
        self.insert_steps
    }

    /// Set the current time (start of a simulation); pulse instants at or before `t` count as past.
    pub fn set_time(&mut self, t: f64) {
        self.t = t;
        self.tick = clock_index(t, self.p.clock_rate());
        // At rest, all pins out: at their target since the start.
        self.reached = [t; MAX_PINS];
    }

    /// Advance to `t_end`, processing every pulse instant in `(t, t_end]` with `inputs` held.
    /// Bad inputs are refused before anything changes. Returns whether [`PinBank::outputs`] may
    /// differ from before the call: false when no pin moved, was ordered elsewhere or reached
    /// its target (most steps of a run, which an FMU then need not copy out again).
    pub fn advance(&mut self, t_end: f64, inputs: &PinInputs) -> Result<bool, ParamError> {
        check("time", t_end, t_end >= self.t, format_args!(">= current time {}", self.t))?;
        PinInputs::COMMAND.check(f64::from(inputs.command))?;
        let n = self.p.count;
        for i in 0..n {
            let f = inputs.force[i];
            check(format_args!("pin[{}].force", i + 1), f, PinInputs::FORCE.bounds.contains(f), ">= 0 N")?;
            if self.p.mode == PinMode::Length {
                check(format_args!("pin[{}].target", i + 1), inputs.target[i], true, "finite")?;
            }
            if self.p.load_law == LoadLaw::Impacts {
                let (s, seen) = (inputs.slips[i], self.slips[i]);
                let name = format_args!("pin[{}].slips", i + 1);
                check(name, s as f64, s >= seen, format_args!(">= {seen}, the count already applied"))?;
            }
        }

        // The new order is taken into a copy, so that a refused step leaves the bank as it was.
        let mut target = self.target;
        match self.p.mode {
            PinMode::Command => match inputs.command {
                1 => target[..n].fill(self.insert_steps),
                -1 => target[..n].fill(0),
                _ => {} // no new order: keep going to the last target
            },
            PinMode::Length => {
                for (t, &want) in target[..n].iter_mut().zip(&inputs.target[..n]) {
                    let s = (want.clamp(0.0, self.p.stroke) / self.step_length).round() as i64;
                    *t = s.clamp(0, self.max_steps);
                }
            }
        }

        let tick_end = clock_index(t_end, self.p.clock_rate()).max(self.tick);
        let mut overloaded = [false; MAX_PINS];
        if self.p.load_law == LoadLaw::PeakForce {
            for (o, &f) in overloaded.iter_mut().zip(&inputs.force[..n]) {
                *o = f > self.p.holding_force;
            }
        }
        let push = self.p.backdrive.push_force(self.p.lead);
        for (s, &f) in self.stalled.iter_mut().zip(&inputs.force[..n]) {
            *s = self.p.load_law == LoadLaw::Impacts && f > push;
        }
        let slips_due = self.p.load_law == LoadLaw::Impacts && inputs.slips[..n] != self.slips[..n];
        let idle = target[..n] == self.drive[..n]
            && !overloaded.iter().any(|&o| o)
            && !(self.p.feedback && slips_due)
            && (!self.p.feedback || self.actual[..n] == self.drive[..n])
            && self.next[..n].iter().all(Option::is_none);
        // Pulses are processed one by one: bound the work so a huge step fails instead of hanging.
        // A ramp's pulses are never faster than the pulse rate: at most one per pin per period.
        let instants = if self.p.ramped() {
            ((t_end - self.t) * self.p.pulse_rate).ceil() as i64
        } else {
            tick_end.saturating_sub(self.tick)
        };
        check(
            "step",
            t_end - self.t,
            idle || instants <= MAX_PULSES_PER_STEP,
            format_args!(
                "at most {MAX_PULSES_PER_STEP} pulse instants per step while a pin moves or is overloaded"
            ),
        )?;
        let slipped = self.take_slips(&inputs.slips[..n]);
        let (target_before, reached_before) = (self.target, self.reached);
        self.target = target;
        self.update_reached(self.t);
        if !idle {
            if self.p.ramped() {
                self.ramp(t_end, tick_end, &overloaded[..n]);
            } else {
                for k in self.tick..tick_end {
                    self.pulse(&overloaded[..n]);
                    self.update_reached((k + 1) as f64 / self.p.pulse_rate);
                }
            }
        }
        self.tick = tick_end;
        self.t = t_end;
        Ok(slipped || !idle || self.target != target_before || self.reached != reached_before)
    }

    /// `load.law` 0: the periods the rotor counted since the last step, applied now (an impact's
    /// slip is over within a motor period, short against a step). Returns whether a pin moved.
    fn take_slips(&mut self, slips: &[i64]) -> bool {
        if self.p.load_law != LoadLaw::Impacts {
            return false;
        }
        let mut moved = false;
        for (i, &s) in slips.iter().enumerate() {
            let periods = s - self.slips[i];
            self.slips[i] = s;
            if periods > 0 {
                let before = self.actual[i];
                self.actual[i] = (before - STEPS_PER_PERIOD.saturating_mul(periods)).max(0);
                self.lost[i] += before - self.actual[i];
                moved |= self.actual[i] != before;
            }
        }
        moved
    }

    /// One instant of the fixed clock for every pin (no ramp).
    fn pulse(&mut self, overloaded: &[bool]) {
        let slip = self.p.pulse_rate > self.p.pullout_rate;
        for (i, &over) in overloaded.iter().enumerate() {
            if self.p.feedback {
                self.correct(i);
            }
            let d = (self.target[i] - self.drive[i]).signum();
            self.drive[i] += d;
            self.pulsed |= d != 0;
            let before = self.actual[i];
            if over {
                self.actual[i] = (before - 1).max(0);
                self.lost[i] += (d - (self.actual[i] - before)).max(0);
            } else {
                let want = (before + d).clamp(0, self.max_steps);
                // Above the pull-out rate the motor does not follow the pulse, nor against a
                // load it cannot push.
                let blocked = slip || (self.stalled[i] && d > 0);
                self.actual[i] = if blocked { before } else { want };
                self.lost[i] += (want - self.actual[i]).abs();
            }
        }
    }

    /// Closed loop: the drive reads pin `i`'s encoder and takes its position as its count.
    /// Returns whether it differed.
    fn correct(&mut self, i: usize) -> bool {
        let miss = self.drive[i] - self.actual[i];
        if miss == 0 {
            return false;
        }
        // The steps the correction adds to the way to the target must be issued again.
        let tgt = self.target[i];
        self.resteps[i] += ((tgt - self.actual[i]).abs() - (tgt - self.drive[i]).abs()).max(0);
        self.drive[i] = self.actual[i];
        true
    }

    /// Ramped pulses and the load clock over `(t, t_end]`, in time order (a clock instant
    /// before a pulse at the same time).
    fn ramp(&mut self, t_end: f64, tick_end: i64, overloaded: &[bool]) {
        let n = overloaded.len();
        let v0 = self.p.ramp_start();
        let t_now = self.t;
        // A pin at rest with a new target starts its move now.
        for i in 0..n {
            if self.next[i].is_none() && self.target[i] != self.drive[i] {
                self.start(i, t_now, v0);
            }
        }
        let tol = CLOCK_TOL / self.p.pulse_rate;
        let clock = self.p.clock_rate();
        let mut tick = self.tick;
        loop {
            let t_tick = (tick < tick_end).then(|| (tick + 1) as f64 / clock);
            let pin = (0..n)
                .filter_map(|i| self.next[i].map(|(tp, _)| (tp, i)))
                .filter(|&(tp, _)| tp <= t_end + tol)
                .min_by(|a, b| a.0.total_cmp(&b.0));
            match (t_tick, pin) {
                (Some(tk), p) if p.is_none_or(|(tp, _)| tk <= tp) => {
                    tick += 1;
                    for (i, &over) in overloaded.iter().enumerate() {
                        if over {
                            let before = self.actual[i];
                            self.actual[i] = (before - 1).max(0);
                            self.lost[i] += before - self.actual[i];
                        }
                        if self.p.feedback && self.correct(i) {
                            if self.target[i] != self.drive[i] {
                                self.start(i, tk, v0);
                            } else {
                                self.stop(i);
                            }
                        }
                    }
                    self.update_reached(tk);
                }
                (_, Some((tp, i))) => {
                    self.ramp_pulse(i, tp, overloaded[i], v0);
                    self.update_reached(tp);
                }
                (None, None) => break,
                // A clock instant that does not come first is handled on the next pass.
                (Some(_), None) => unreachable!("covered by the first arm"),
            }
        }
    }

    /// Pin `i` starts a move at time `t`: its first pulse comes `1/v0` later.
    fn start(&mut self, i: usize, t: f64, v0: f64) {
        self.next[i] = Some((t + 1.0 / v0, v0));
        self.dir[i] = 0;
        self.run[i] = 0;
    }

    fn stop(&mut self, i: usize) {
        self.next[i] = None;
        self.dir[i] = 0;
        self.run[i] = 0;
    }

    /// The scheduled pulse of pin `i` at time `tp`.
    fn ramp_pulse(&mut self, i: usize, tp: f64, over: bool, v0: f64) {
        let Some((_, rate)) = self.next[i] else { return };
        if self.p.feedback && self.correct(i) {
            // The drive stops and starts the move again from rest.
            if self.target[i] != self.drive[i] {
                self.start(i, tp, v0);
            } else {
                self.stop(i);
            }
            return;
        }
        let to_go = self.target[i] - self.drive[i];
        let d = to_go.signum();
        if d == 0 {
            self.stop(i);
            return;
        }
        if self.dir[i] != 0 && d != self.dir[i] {
            // A reversal: stop here, start the other way at the start rate.
            self.start(i, tp, v0);
            return;
        }
        self.dir[i] = d;
        self.drive[i] += d;
        self.pulsed = true;
        let before = self.actual[i];
        let want = (before + d).clamp(0, self.max_steps);
        // An overloaded pin cannot step against the load; above the pull-out rate the motor
        // does not follow the pulse.
        let blocked = ((over || self.stalled[i]) && d > 0) || rate > self.p.pullout_rate;
        self.actual[i] = if blocked { before } else { want };
        self.lost[i] += (want - self.actual[i]).abs();
        self.run[i] += 1;
        let left = (self.target[i] - self.drive[i]).abs();
        if left == 0 {
            self.stop(i);
        } else {
            let a2 = 2.0 * self.p.accel;
            let up = (v0 * v0 + a2 * self.run[i] as f64).sqrt();
            let down = (v0 * v0 + a2 * (left - 1) as f64).sqrt();
            let v = up.min(down).clamp(v0, self.p.pulse_rate);
            self.next[i] = Some((tp + 1.0 / v, v));
        }
    }

    /// `reached_at` of every pin at time `t`: a new target starts it at −1, the first instant
    /// the actual position is at the target sets it.
    fn update_reached(&mut self, t: f64) {
        for i in 0..self.p.count {
            if self.target[i] != self.reached_for[i] {
                self.reached_for[i] = self.target[i];
                self.reached[i] = -1.0;
            }
            if self.reached[i] < 0.0 && self.actual[i] == self.target[i] {
                self.reached[i] = t;
            }
        }
    }

    /// Outputs at the current time.
    pub fn outputs(&self) -> PinOutputs {
        let mut o = PinOutputs::default();
        self.write_outputs(&mut o);
        o
    }

    /// [`PinBank::outputs`] written in place (an FMU's step: the struct is some 600 bytes).
    pub fn write_outputs(&self, o: &mut PinOutputs) {
        let n = self.p.count;
        *o = PinOutputs {
            steps: self.actual,
            lost_steps: self.lost,
            drive_steps: self.drive,
            resteps: self.resteps,
            reached_at: [-1.0; MAX_PINS],
            ..PinOutputs::default()
        };
        let ramped = self.p.ramped();
        for i in 0..n {
            o.protrusion[i] = self.actual[i] as f64 * self.step_length;
            o.reached_at[i] = self.reached[i];
            o.rate[i] = if ramped {
                self.next[i].map_or(0.0, |(_, v)| v)
            } else if self.target[i] != self.drive[i] || (self.p.feedback && self.actual[i] != self.drive[i])
            {
                self.p.pulse_rate
            } else {
                0.0
            };
        }
        let reached = &self.reached[..n];
        o.all_reached_at = if reached.iter().any(|&r| r < 0.0) {
            -1.0
        } else {
            reached.iter().copied().fold(-1.0, f64::max)
        };
        o.moving = self.target[..n] != self.drive[..n];
        o.inserted = self.drive[..n].iter().all(|&s| s >= self.insert_steps);
        o.pins_out = self.drive[..n].iter().all(|&s| s == 0);
        o.done = self.pulsed && !o.moving;
    }
}

//! The alarm controller and its signal conditioning (docs/model.md, controller and sensors).
//!
//! # Timing
//!
//! The controller samples at the fixed instants `t_k = k · Ts` (`k` from the time with a small
//! tolerance, never accumulated). [`Controller::advance`] from `t` to `t_end` processes every
//! sample instant in **`[t, t_end)`** with the inputs the master set for that step (zero-order
//! hold): a sample at a communication point reads the exact inputs of that instant, and its
//! decision is held until the next sample and is visible at the next communication point (the
//! controller's one-sample computation delay). With this choice a communication step that divides
//! `Ts` gives the same results as `Ts` itself. When a step spans several samples, `x`, `y` and
//! `inserted` are held; the shaft angle is extrapolated, `θ + ω (t_k − t)`, which is exact at
//! constant speed (set `extrapolate = false` to hold it too; connect `omega` for this to work).
//!
//! # Signals
//!
//! * Position: `x`, `y` through the optional probe model ([`ProbeParams`]), plus Gaussian noise of
//!   std dev `noise` (m) on each axis; `r_est = hypot(x_est, y_est)`.
//! * Speed: Hall pulses from the sampled angle, `magnets` per revolution, estimated by sample
//!   count (the rig) or edge timing, averaged over `avg_len` readings, optional relative noise
//!   `speed_noise` per reading; see docs/model.md (sensors: speed) for zero speed.
//! * Noise comes from one [`SplitMix64`] seeded with `seed`: the same seed gives the same run.
//!
//! # Decisions (docs/model.md, controller), at each sample
//!
//! `alarm.resonance` = the averaged speed within `±band` of a listed `f_res[k]`;
//! `alarm.position` = `r_est >= pos_ratio · gap`; `alarm` = either.
//! `command` is a **level** (so a pins FMU sees it whatever the communication steps):
//! `0` no order yet (only before the first sample), `1` the insert order stands, `−1` the retract
//! order stands. Standstill (`omega_est < omega_min`, in practice exactly 0 after the zero-speed
//! timeout) sets −1; an alarm with the pins not in (`inserted == false`) sets 1; an alarm with the
//! pins in, or no alarm, changes nothing (the seed), except that with
//! [`RetractPolicy::AfterHold`] a standing insert order turns to −1 once the alarm has been clear
//! (with hysteresis) for `hold_time`. In [`ControlMode::Length`] the output `target` is a PID law on
//! `r_est − length_ref` (the derivative on `r_est`, filtered; the integral kept from winding up
//! by a clamp or by back-calculation, [`AntiWindup`]), clipped to `[0, length_max]`, reset to 0 at
//! standstill; in alarm mode it stays 0.

pub(crate) mod alarm;
pub(crate) mod sensors;

use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

use crate::params::{check, Bounds, Indexed, Param, ParamError};
pub use alarm::{AntiWindup, ControlMode, RetractPolicy};
pub use sensors::{ProbeParams, SpeedEstimator, SplitMix64};

/// Most sample instants one [`Controller::advance`] call processes (about a second of CPU).
pub(crate) const MAX_SAMPLES_PER_STEP: i64 = 10_000_000;

/// Tolerance, in sample periods, when a time is mapped onto the sample clock.
const CLOCK_TOL: f64 = 1e-6;

/// Parameters of the controller (SI units, frequencies in Hz).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerParams {
    /// Listed resonance frequencies, Hz; 0 = unused.
    pub f_res: [f64; 4],
    /// Half-width of the resonance band, relative (0.2).
    pub band: f64,
    /// Radial gap r₀, m (5 mm).
    pub gap: f64,
    /// Position alarm threshold, fraction of the gap (0.9).
    pub pos_ratio: f64,
    /// Zero-speed threshold, rad/s; also sets the zero-speed timeout 2π/(magnets·omega_min).
    pub omega_min: f64,
    /// Sampling period, s (10 ms).
    pub ts: f64,
    /// Moving-average length, readings (5).
    pub avg_len: usize,
    /// Hall pulses per revolution (1).
    pub magnets: u32,
    /// Std dev of the Gaussian position noise on each of x and y, m (0 = off).
    pub noise: f64,
    /// Seed of the noise generator.
    pub seed: u64,
    /// When an insert order is withdrawn.
    pub retract_policy: RetractPolicy,
    /// Time the alarm must stay clear before retracting (AfterHold), s.
    pub hold_time: f64,
    /// Hysteresis of the "clear" test (AfterHold), relative: added to `band`, taken off `pos_ratio`.
    pub hysteresis: f64,
    /// Alarm orders or length control.
    pub mode: ControlMode,
    /// Speed estimator.
    pub estimator: SpeedEstimator,
    /// Relative std dev of the Gaussian noise on each speed reading (0 = off).
    pub speed_noise: f64,
    /// Tracking estimators: spectral density of the white speed noise of the filter's model,
    /// rad²/s³ (docs/model.md, sensors: tracking filter).
    pub track_q: f64,
    /// Extrapolate the angle inside a communication step (see the module documentation).
    pub extrapolate: bool,
    /// The `theta` input may wrap (to [0, 2π), (−π, π] or any 2π-periodic range): resolve each
    /// step's whole turns with `omega` (docs/model.md, sensors: wrapped angles). Off: `theta` must be unwrapped (the seed).
    pub unwrap_theta: bool,
    /// Inductive-probe model.
    pub probe: ProbeParams,
    /// Length mode: radius set point, m.
    pub length_ref: f64,
    /// Length mode: proportional gain, m of pin per m of radius error.
    pub kp: f64,
    /// Length mode: integral gain, 1/s.
    pub ki: f64,
    /// Length mode: largest target, m.
    pub length_max: f64,
    /// Length mode: derivative gain on the radius estimate, m of pin per m/s of radius (0: PI).
    pub kd: f64,
    /// Length mode: time constant of the derivative's first-order filter, s.
    pub td_filter: f64,
    /// Length mode: how the integral is kept from winding up.
    pub anti_windup: AntiWindup,
    /// Length mode, back-calculation: tracking time constant, s.
    pub tt: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            f_res: [2.2290, 0.0, 0.0, 0.0],
            band: 0.2,
            gap: 5e-3,
            pos_ratio: 0.9,
            // Slow enough not to be reached in a run-up (a timeout of 2π s with one magnet).
            omega_min: 1.0,
            ts: 0.01,
            avg_len: 5,
            magnets: 1,
            noise: 0.0,
            seed: 0,
            retract_policy: RetractPolicy::Standstill,
            hold_time: 5.0,
            hysteresis: 0.05,
            mode: ControlMode::Alarm,
            estimator: SpeedEstimator::SampleCount,
            speed_noise: 0.0,
            // The rig's run-up (94 rad/s², 23 Hz, 10 ms samples): the delay of the moving
            // average with fewer false alarms (docs/model.md, sensors: tracking filter).
            track_q: 200.0,
            extrapolate: true,
            unwrap_theta: false,
            probe: ProbeParams::default(),
            length_ref: 2.5e-3,
            kp: 1.0,
            ki: 1.0,
            // 1.1 L_min for 4 pins, Appendix A (docs/model.md, pin geometry).
            length_max: 1.74859e-3,
            kd: 0.0,
            td_filter: 0.05,
            anti_windup: AntiWindup::Clamp,
            tt: 1.0,
        }
    }
}

/// The controller's parameters as data: FMU name, unit and static range of each. `validate`
/// checks them; the controller FMU declares them.
impl ControllerParams {
    /// Declarations of [`Self::f_res`], `f_res[1]` to `f_res[4]`, Hz (0: unused).
    pub const F_RES: Indexed = Indexed { stem: "f_res", field: "", unit: "Hz", bounds: Bounds::NON_NEGATIVE };
    /// Declaration of [`Self::band`], relative to each f_res.
    pub const BAND: Param = Param::new("band", "", Bounds::closed(0.0, 1.0));
    /// Declaration of [`Self::gap`], r0, m.
    pub const GAP: Param = Param::new("gap", "m", Bounds::POSITIVE);
    /// Declaration of [`Self::pos_ratio`], fraction of the gap.
    pub const POS_RATIO: Param = Param::new("pos_ratio", "", Bounds::positive_up_to(2.0));
    /// Declaration of [`Self::omega_min`], rad/s (> 0: it sets the zero-speed timeout
    /// 2 pi / (magnets omega_min)).
    pub const OMEGA_MIN: Param = Param::new("omega_min", "rad/s", Bounds::POSITIVE);
    /// Declaration of [`Self::ts`], the sampling period, s.
    pub const TS: Param = Param::new("Ts", "s", Bounds::POSITIVE);
    /// Declaration of [`Self::avg_len`], readings.
    pub const AVG_LEN: Param = Param::new("avg_len", "", Bounds::closed(1.0, 1000.0));
    /// Declaration of [`Self::magnets`], Hall pulses per revolution.
    pub const MAGNETS: Param = Param::new("magnets", "", Bounds::closed(1.0, 360.0));
    /// Declaration of [`Self::noise`], std dev per axis, m.
    pub const NOISE: Param = Param::new("noise", "m", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::speed_noise`], relative std dev per reading.
    pub const SPEED_NOISE: Param = Param::new("speed_noise", "", Bounds::NON_NEGATIVE);
    /// The FMU's range (it stores the seed as an fmi2Integer); the model takes any u64, so
    /// `validate` does not check it.
    pub const SEED: Param = Param::new("seed", "", Bounds::closed(0.0, i32::MAX as f64));
    /// Declaration of [`Self::hold_time`], s.
    pub const HOLD_TIME: Param = Param::new("hold_time", "s", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::hysteresis`], relative.
    pub const HYSTERESIS: Param = Param::new("hysteresis", "", Bounds::closed(0.0, 1.0));
    /// rad2/s3 (no unit attribute: the FMU's unit table has none).
    pub const TRACK_Q: Param = Param::new("track.q", "", Bounds::positive_up_to(1e12));
    /// Declaration of [`Self::length_ref`], m.
    pub const LENGTH_REF: Param = Param::new("length_ref", "m", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::kp`], m of pin per m of radius error.
    pub const KP: Param = Param::new("kp", "", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::ki`], 1/s.
    pub const KI: Param = Param::new("ki", "1/s", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::length_max`], m.
    pub const LENGTH_MAX: Param = Param::new("length_max", "m", Bounds::POSITIVE);
    /// Declaration of [`Self::kd`], s (m of pin per m/s of radius).
    pub const KD: Param = Param::new("kd", "s", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::td_filter`], s.
    pub const TD_FILTER: Param = Param::new("td_filter", "s", Bounds::NON_NEGATIVE);
    /// Declaration of [`Self::tt`], s (> 0: the back-calculation divides by it).
    pub const TT: Param = Param::new("tt", "s", Bounds::POSITIVE);

    /// Refuse values outside their ranges; the error names the variable and the range.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (k, &f) in self.f_res.iter().enumerate() {
            Self::F_RES.at(k).check(f)?;
        }
        Self::BAND.check(self.band)?;
        Self::GAP.check(self.gap)?;
        Self::POS_RATIO.check(self.pos_ratio)?;
        Self::OMEGA_MIN.check(self.omega_min)?;
        Self::TS.check(self.ts)?;
        Self::AVG_LEN.check(self.avg_len as f64)?;
        Self::MAGNETS.check(f64::from(self.magnets))?;
        Self::NOISE.check(self.noise)?;
        Self::HOLD_TIME.check(self.hold_time)?;
        Self::HYSTERESIS.check(self.hysteresis)?;
        Self::SPEED_NOISE.check(self.speed_noise)?;
        Self::TRACK_Q.check(self.track_q)?;
        self.probe.validate()?;
        Self::LENGTH_REF.check(self.length_ref)?;
        Self::KP.check(self.kp)?;
        Self::KI.check(self.ki)?;
        Self::LENGTH_MAX.check(self.length_max)?;
        Self::KD.check(self.kd)?;
        Self::TD_FILTER.check(self.td_filter)?;
        Self::TT.check(self.tt)?;
        Ok(())
    }
}

/// Inputs of one communication step, held over it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerInputs {
    /// Disc centre x, m.
    pub x: f64,
    /// Disc centre y, m.
    pub y: f64,
    /// Shaft angle, rad (the Hall pulses come from it).
    pub theta: f64,
    /// Shaft speed, rad/s (used only to extrapolate the angle inside a step).
    pub omega: f64,
    /// The pins report "in".
    pub inserted: bool,
}

/// Outputs, held between samples.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerOutputs {
    /// 1 insert order stands, −1 retract order stands, 0 no order yet.
    pub command: i32,
    /// Either alarm: `alarm_resonance || alarm_position`.
    pub alarm: bool,
    /// The averaged speed `omega_est` is within `±band` of a listed `f_res[k]`.
    pub alarm_resonance: bool,
    /// The radius estimate is at or above the threshold: `r_est >= pos_ratio · gap`.
    pub alarm_position: bool,
    /// Moving average of the speed readings, rad/s (>= 0).
    pub omega_est: f64,
    /// Newest single speed reading, rad/s.
    pub omega_reading: f64,
    /// Radius estimate, m.
    pub r_est: f64,
    /// Position estimate x, m (through the probe model and the noise).
    pub x_est: f64,
    /// Position estimate y, m.
    pub y_est: f64,
    /// Length-mode target for the pins, m (0 in alarm mode).
    pub target: f64,
    /// The speed estimate is below `omega_min`.
    pub standstill: bool,
    /// Hall edges seen since the start.
    pub edges: i64,
}

/// The controller: sampler, sensors and decision logic.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Controller {
    p: ControllerParams,
    t: f64,
    /// Index of the next sample to process.
    next_k: i64,
    rng: SplitMix64,
    unwrap: Unwrap,
    hall: sensors::HallSpeed,
    logic: alarm::Logic,
    out: ControllerOutputs,
}

impl Controller {
    /// A controller at time 0 with no history and no order.
    pub fn new(p: ControllerParams) -> Result<Self, ParamError> {
        p.validate()?;
        Ok(Self {
            rng: SplitMix64::new(p.seed),
            unwrap: Unwrap::default(),
            hall: sensors::HallSpeed::new(p.avg_len),
            logic: alarm::Logic::new(),
            out: ControllerOutputs::default(),
            p,
            t: 0.0,
            next_k: 0,
        })
    }

    /// Parameters in use.
    pub fn params(&self) -> &ControllerParams {
        &self.p
    }

    /// Current time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Set the current time (start of a simulation); the next sample is the first at or after it.
    pub fn set_time(&mut self, t: f64) {
        self.t = t;
        self.next_k = (t / self.p.ts - CLOCK_TOL).ceil() as i64;
    }

    /// Advance to `t_end`, processing every sample instant in `[t, t_end)` (module documentation).
    /// Bad inputs are refused before anything changes.
    pub fn advance(&mut self, t_end: f64, inputs: &ControllerInputs) -> Result<(), ParamError> {
        check("time", t_end, t_end >= self.t, format_args!(">= current time {}", self.t))?;
        check("x", inputs.x, true, "finite")?;
        check("y", inputs.y, true, "finite")?;
        check("theta", inputs.theta, true, "finite")?;
        check("omega", inputs.omega, true, "finite")?;
        let k_end = (t_end / self.p.ts - CLOCK_TOL).ceil() as i64;
        // One call processes every sample one by one: bound the work so a huge step fails
        // instead of hanging its caller.
        let samples = k_end.saturating_sub(self.next_k);
        check(
            "step",
            t_end - self.t,
            samples <= MAX_SAMPLES_PER_STEP,
            format_args!("at most {MAX_SAMPLES_PER_STEP} samples of Ts = {} s per step", self.p.ts),
        )?;
        let theta = if self.p.unwrap_theta {
            self.unwrap.resolve(self.t, inputs.theta, inputs.omega)
        } else {
            inputs.theta
        };
        while self.next_k < k_end {
            let k = self.next_k;
            self.sample(k, inputs, theta);
            self.next_k += 1;
        }
        self.t = t_end;
        Ok(())
    }

    /// One sample at instant `k`, with the step's inputs and its (resolved) angle `theta0`.
    fn sample(&mut self, k: i64, u: &ControllerInputs, theta0: f64) {
        let p = &self.p;
        let t_k = k as f64 * p.ts;
        let (mut x, mut y) = if p.probe.enabled {
            (p.probe.axis(u.x, p.gap, &mut self.rng), p.probe.axis(u.y, p.gap, &mut self.rng))
        } else {
            (u.x, u.y)
        };
        if p.noise > 0.0 {
            x += p.noise * self.rng.normal();
            y += p.noise * self.rng.normal();
        }
        let r_est = x.hypot(y);

        let theta = if p.extrapolate { theta0 + u.omega * (t_k - self.t) } else { theta0 };
        let cfg = sensors::HallConfig {
            magnets: p.magnets,
            ts: p.ts,
            avg_len: p.avg_len,
            omega_min: p.omega_min,
            estimator: p.estimator,
            speed_noise: p.speed_noise,
            track_q: p.track_q,
        };
        self.hall.sample(&cfg, k, t_k, theta, &mut self.rng);
        let omega_est = self.hall.estimate();

        let fl = alarm::flags(p, omega_est, r_est);
        self.logic.sample(p, t_k, &fl, r_est, u.inserted);

        self.out = ControllerOutputs {
            command: self.logic.command,
            alarm: fl.resonance || fl.position,
            alarm_resonance: fl.resonance,
            alarm_position: fl.position,
            omega_est,
            omega_reading: self.hall.last_reading(),
            r_est,
            x_est: x,
            y_est: y,
            target: self.logic.target,
            standstill: fl.standstill,
            edges: self.hall.edges(),
        };
    }

    /// Outputs at the current time (those of the last sample processed).
    pub fn outputs(&self) -> ControllerOutputs {
        self.out.clone()
    }
}

/// Resolves the whole turns of a wrapped angle input (docs/model.md, sensors: wrapped angles).
///
/// A plant or an encoder may report the angle modulo 2π (to [0, 2π), to (−π, π], or any other
/// 2π-periodic range). At each communication point the angle is predicted from the previous
/// resolved one with the mean of the two `omega` inputs, θ_pred = θ_prev + ½(ω_prev + ω) Δt,
/// and the raw input is moved by the whole turns that bring it nearest to the prediction:
/// θ = θ_raw + 2π round((θ_pred − θ_raw)/2π). This is exact as long as the angle advances by
/// less than π per communication step beyond what `omega` predicts; an unwrapped input then
/// comes out unchanged, bit for bit (the correction is 0 turns). The first input is taken as it
/// is (the count of edges only looks at changes, so the offset of a convention does not matter).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Unwrap {
    /// Previous communication point: (time, resolved angle, omega).
    prev: Option<(f64, f64, f64)>,
}

impl Unwrap {
    /// The resolved angle for the raw input `theta` and speed `omega` at time `t`.
    pub(crate) fn resolve(&mut self, t: f64, theta: f64, omega: f64) -> f64 {
        let out = match self.prev {
            None => theta,
            Some((t0, th0, w0)) => {
                let pred = th0 + 0.5 * (w0 + omega) * (t - t0);
                let turns = ((pred - theta) / TAU).round();
                let th = theta + TAU * turns;
                // A wild input (1e300 after 1e-300) cannot be resolved: take it as it is.
                if turns == 0.0 || !th.is_finite() {
                    theta
                } else {
                    th
                }
            }
        };
        self.prev = Some((t, out, omega));
        out
    }
}

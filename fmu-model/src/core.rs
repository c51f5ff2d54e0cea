//! What an FMU state holds: the model and the glue's calling-sequence state.

use crate::Model;
use serde::{Deserialize, Serialize};

/// What a snapshot (get FMU state) captures: the model and the whole calling-sequence state.
/// `P` is the FMI version's phase (its state machine's states).
#[derive(Clone, Serialize, Deserialize)]
pub struct Core<M, P> {
    /// The model, parameters and state alike.
    pub model: M,
    /// Where the instance is in its version's state machine.
    pub phase: P,
    /// The current communication point.
    pub time: f64,
    /// The experiment's start time.
    pub start_time: f64,
    /// The experiment's stop time, when the master defined one.
    pub stop_time: Option<f64>,
    /// Inputs or parameters changed since the outputs were last computed.
    pub dirty: bool,
}

impl<M: Model, P> Core<M, P> {
    /// A fresh instance's state: the model at its defaults, at t = 0, in `phase`.
    pub fn fresh(phase: P) -> Self {
        Core { model: M::new(), phase, time: 0.0, start_time: 0.0, stop_time: None, dirty: true }
    }

    /// The glue's own times are finite and ordered: a NaN time would pass every comparison of
    /// the calling sequence (checked on a deserialized state).
    pub fn times_ok(&self) -> bool {
        self.time.is_finite()
            && self.start_time.is_finite()
            && self.stop_time.is_none_or(|t| t.is_finite() && t >= self.start_time)
    }
}

/// Relative tolerance on `currentCommunicationPoint` (masters accumulate `t += h` and send
/// e.g. 0.10000000000000003 for 0.1).
pub const TIME_TOLERANCE: f64 = 1e-9;

impl<M: Model, P> Core<M, P> {
    /// The experiment (`fmi2SetupExperiment`, `fmi3EnterInitializationMode`): a finite start, a
    /// stop not before it, and the tolerance passed to the model when it is a positive number
    /// (it is advisory: any value is accepted).
    pub fn setup(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Result<(), String> {
        if !start.is_finite() {
            return Err(format!("startTime = {start} is not finite"));
        }
        if let Some(stop) = stop {
            // NaN fails this test too
            if stop.is_nan() || stop < start {
                return Err(format!("stopTime = {stop} is before startTime = {start}"));
            }
        }
        self.start_time = start;
        self.time = start;
        self.stop_time = stop;
        self.model.setup_experiment(tolerance.filter(|t| *t > 0.0 && t.is_finite()));
        Ok(())
    }

    /// A step of the model from `t` by `h`, landing exactly on `t + h`: `t` must be the
    /// instance's time (to [`TIME_TOLERANCE`]), `h` > 0, and the step must not pass the stop
    /// time. A model that fails leaves the instance in `failed`.
    pub fn step(&mut self, t: f64, h: f64, failed: P) -> Result<(), String> {
        if !t.is_finite() || !h.is_finite() || h <= 0.0 {
            return Err(format!("currentCommunicationPoint = {t}, communicationStepSize = {h}: need finite values and a step > 0"));
        }
        let expected = self.time;
        if (t - expected).abs() > TIME_TOLERANCE * expected.abs().max(h) {
            return Err(format!("currentCommunicationPoint = {t} but the instance is at t = {expected}"));
        }
        if let Some(stop) = self.stop_time {
            if t + h > stop + TIME_TOLERANCE * stop.abs().max(h) {
                return Err(format!("step to t = {} passes the stop time {stop}", t + h));
            }
        }
        if let Err(e) = self.model.do_step(t, h) {
            self.phase = failed;
            return Err(format!("at t = {t}: {e}"));
        }
        self.time = t + h;
        self.dirty = false;
        Ok(())
    }
}

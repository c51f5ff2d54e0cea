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

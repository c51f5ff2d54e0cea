//! The alarm state machine of docs/model.md (controller), its retract policies, and the length-control law.

use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

use super::ControllerParams;
use crate::params::Choice;

/// When an insert order is withdrawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RetractPolicy {
    /// The seed: retract only at standstill.
    #[default]
    Standstill,
    /// Also retract once the alarm has been clear for `hold_time`, "clear" with hysteresis:
    /// the speed outside every band widened to `band + hysteresis`, and the radius below
    /// `(pos_ratio − hysteresis) · gap`.
    AfterHold,
}

impl Choice for RetractPolicy {
    const NAME: &'static str = "retract_policy";
    const ALL: &'static [(Self, &'static str)] =
        &[(Self::Standstill, "at standstill"), (Self::AfterHold, "after hold time")];
}

/// What the controller drives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ControlMode {
    /// The seed: insert / retract orders (`command`).
    #[default]
    Alarm,
    /// PI law on the pins' target length from the radius estimate (`target`); the alarm machine
    /// and `command` run as well, for information.
    Length,
}

impl Choice for ControlMode {
    const NAME: &'static str = "mode";
    const ALL: &'static [(Self, &'static str)] = &[(Self::Alarm, "alarm"), (Self::Length, "length control")];
}

/// How the length law's integral is kept from winding up while the target is saturated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum AntiWindup {
    /// The integral itself is clamped to `[0, length_max]` (the seed's PI as it was).
    #[default]
    Clamp,
    /// Back-calculation (Åström & Hägglund): the integral is driven back by
    /// `(u − v) Ts / tt`, the saturated minus the unsaturated output, with tracking time `tt`.
    BackCalculation,
}

impl Choice for AntiWindup {
    const NAME: &'static str = "anti_windup";
    const ALL: &'static [(Self, &'static str)] =
        &[(Self::Clamp, "clamp the integral"), (Self::BackCalculation, "back-calculation")];
}

/// Alarm conditions at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Flags {
    pub resonance: bool,
    pub position: bool,
    /// Clear with hysteresis (AfterHold policy).
    pub clear: bool,
    pub standstill: bool,
}

/// Evaluate the alarm conditions of docs/model.md (controller) for a speed and radius estimate.
pub(crate) fn flags(p: &ControllerParams, omega_est: f64, r_est: f64) -> Flags {
    let f = omega_est / TAU;
    let listed = p.f_res.iter().filter(|&&fk| fk > 0.0);
    let resonance = listed.clone().any(|&fk| (f - fk).abs() <= p.band * fk);
    let position = r_est >= p.pos_ratio * p.gap;
    let res_clear = listed.into_iter().all(|&fk| (f - fk).abs() > (p.band + p.hysteresis) * fk);
    let pos_clear = r_est < (p.pos_ratio - p.hysteresis) * p.gap;
    Flags { resonance, position, clear: res_clear && pos_clear, standstill: omega_est < p.omega_min }
}

/// State of the decision logic.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Logic {
    /// Level: 1 insert order stands, −1 retract order stands, 0 no order yet.
    pub command: i32,
    /// Time since when the alarm has been clear while the insert order stood (AfterHold).
    clear_since: Option<f64>,
    /// Integral part of the length law, m.
    integ: f64,
    /// Filtered derivative part of the length law, m, and the previous radius estimate.
    deriv: f64,
    r_prev: Option<f64>,
    /// Length-mode target, m.
    pub target: f64,
}

impl Logic {
    /// No order yet.
    pub(crate) fn new() -> Self {
        Self { command: 0, clear_since: None, integ: 0.0, deriv: 0.0, r_prev: None, target: 0.0 }
    }

    /// One sample at time `t`.
    pub(crate) fn sample(&mut self, p: &ControllerParams, t: f64, fl: &Flags, r_est: f64, inserted: bool) {
        let alarm = fl.resonance || fl.position;
        if fl.standstill {
            // Pins always retracted at standstill.
            self.command = -1;
            self.clear_since = None;
        } else if alarm && !inserted {
            self.command = 1;
            self.clear_since = None;
        } else if p.retract_policy == RetractPolicy::AfterHold && self.command == 1 && fl.clear {
            let since = *self.clear_since.get_or_insert(t);
            // The tolerance keeps a hold time that is a multiple of Ts from costing one more sample.
            if t - since >= p.hold_time - 1e-6 * p.ts {
                self.command = -1;
                self.clear_since = None;
            }
        } else if !fl.clear {
            // Alarm (or inside the hysteresis) with the pins in: no action, restart the hold.
            self.clear_since = None;
        }

        if p.mode == ControlMode::Length {
            if fl.standstill {
                self.integ = 0.0;
                self.deriv = 0.0;
                self.r_prev = None;
                self.target = 0.0;
            } else {
                self.length_law(p, r_est);
            }
        }
    }

    /// One sample of the length law (docs/model.md, controller: length control).
    fn length_law(&mut self, p: &ControllerParams, r_est: f64) {
        let e = r_est - p.length_ref;
        // Derivative on the measurement (no kick when length_ref changes), through a first-order
        // filter of time constant td_filter, backward difference:
        // D_k = (Tf D_{k−1} + kd (r_k − r_{k−1})) / (Tf + Ts); 0 at the first sample.
        if p.kd > 0.0 {
            if let Some(r0) = self.r_prev {
                self.deriv = (p.td_filter * self.deriv + p.kd * (r_est - r0)) / (p.td_filter + p.ts);
            }
            self.r_prev = Some(r_est);
        }
        match p.anti_windup {
            AntiWindup::Clamp => {
                // The integral clamped to the output range, used in the sample that updates it.
                self.integ = (self.integ + p.ki * e * p.ts).clamp(0.0, p.length_max);
                let v = if p.kd > 0.0 { p.kp * e + self.integ + self.deriv } else { p.kp * e + self.integ };
                self.target = v.clamp(0.0, p.length_max);
            }
            AntiWindup::BackCalculation => {
                let v = p.kp * e + self.integ + self.deriv;
                self.target = v.clamp(0.0, p.length_max);
                self.integ += p.ki * e * p.ts + (self.target - v) * p.ts / p.tt;
            }
        }
    }
}

impl Default for Logic {
    fn default() -> Self {
        Self::new()
    }
}

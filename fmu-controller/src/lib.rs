//! The controller FMU: the variable table of docs/fmus.md mapped onto
//! [`models::controller::Controller`]. No alarm logic here.

use fmu_model::{field, param, Model, ModelInfo, Variable};
use models::controller::ProbeParams;
use models::controller::{
    AntiWindup, ControlMode, Controller, ControllerInputs, ControllerOutputs, ControllerParams,
    RetractPolicy, SpeedEstimator,
};
use models::params::Choice;
use serde::{Deserialize, Serialize};

/// The alarm controller with its signal conditioning as an FMU (`models::controller`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ControllerFmu {
    params: ControllerParams,
    inputs: ControllerInputs,
    /// Built at `fmi2ExitInitializationMode`, from the parameters then set.
    ctl: Option<Controller>,
    out: ControllerOutputs,
}

fn text(e: models::params::ParamError) -> String {
    e.to_string()
}

impl Model for ControllerFmu {
    const INFO: ModelInfo = ModelInfo {
        identifier: "controller",
        name: "controller",
        description: "Alarm controller of the active pins: sampled speed (Hall pulses) and radius, \
                      resonance-band and position alarms, insert/retract orders",
        version: "0.1.0",
        author: "active-pins project",
        start_time: 0.0,
        stop_time: 2.0,
        step_size: 1e-3,
        variable_step: true,
    };
    // 2: the wrapped-angle resolver, the tracking filter and the PID state (issue 17).
    const STATE_VERSION: u32 = 2;

    fn new() -> Self {
        ControllerFmu {
            params: ControllerParams::default(),
            inputs: ControllerInputs::default(),
            ctl: None,
            out: ControllerOutputs::default(),
        }
    }

    fn variables() -> Vec<Variable<Self>> {
        type V = Variable<ControllerFmu>;
        type P = ControllerParams;
        type Probe = ProbeParams;
        let mut v = Vec::new();
        for k in 0..4 {
            v.push(
                param!(P::F_RES.at(k), real params.f_res[k])
                    .doc("a resonance frequency to avoid (0 = unused)"),
            );
        }
        v.extend([
            param!(P::BAND, real params.band)
                .doc("half-width of each resonance band, relative (0.2 = +-20 %)"),
            param!(P::GAP, real params.gap).doc("radial gap r0 of the bearing"),
            param!(P::POS_RATIO, real params.pos_ratio).doc("position alarm at r >= pos_ratio * gap"),
            param!(P::OMEGA_MIN, real params.omega_min)
                .doc("zero-speed threshold; also sets the no-pulse timeout 2 pi / (magnets omega_min)"),
            param!(P::TS, real params.ts).doc("sampling period"),
            param!(P::AVG_LEN, count params.avg_len).doc("moving-average length of the speed readings"),
            param!(P::MAGNETS, count params.magnets).doc("Hall pulses per revolution"),
            param!(P::NOISE, real params.noise).doc("std dev of Gaussian noise on each of x and y"),
            param!(P::SPEED_NOISE, real params.speed_noise)
                .doc("relative std dev of Gaussian noise on each speed reading"),
            param!(P::SEED, count params.seed)
                .doc("seed of the noise generator: the same seed gives the same run"),
            param!(RetractPolicy::PARAM, choice params.retract_policy: RetractPolicy).doc(
                "0 retract at standstill (the seed), 1 retract after the alarm has been clear for hold_time",
            ),
            param!(P::HOLD_TIME, real params.hold_time)
                .doc("retract_policy 1: time the alarm must stay clear"),
            param!(P::HYSTERESIS, real params.hysteresis).doc(
                "retract_policy 1: 'clear' means outside band + hysteresis and below pos_ratio - hysteresis",
            ),
            param!(ControlMode::PARAM, choice params.mode: ControlMode)
                .doc("0 alarm orders (the seed), 1 length control: PID law on the pins' target from r_est"),
            param!(SpeedEstimator::PARAM, choice params.estimator: SpeedEstimator).doc(
                "0 samples counted between pulses (the rig, quantised), 1 edge timing, each averaged over \
                 avg_len readings; 2 and 3 the same pulse times through the tracking (Kalman) filter",
            ),
            param!(P::TRACK_Q, real params.track_q).doc(
                "tracking filter (estimator 2, 3): spectral density of the white speed noise of its model, \
                 rad2/s3 (no unit attribute: the unit table has none); larger follows faster, smaller \
                 smooths more",
            ),
            field!(boolean "extrapolate", params.extrapolate)
                .parameter()
                .doc("extrapolate the shaft angle with omega inside a communication step"),
            field!(boolean "unwrap_theta", params.unwrap_theta).parameter().doc(
                "theta may wrap (to [0, 2 pi), (-pi, pi] or any 2 pi range): resolve the whole turns of \
                 each step with omega (exact while theta advances less than pi per step beyond omega * \
                 step)",
            ),
            field!(boolean "probe.enabled", params.probe.enabled)
                .parameter()
                .doc("read x, y through the inductive-probe model"),
            param!(Probe::LIN_MIN, real params.probe.lin_min).doc("lower end of the probes' linear range"),
            param!(Probe::LIN_MAX, real params.probe.lin_max).doc("upper end of the probes' linear range"),
            param!(Probe::MOUNT, real params.probe.mount).doc("probe distance at the nearest disc position"),
            param!(Probe::OFFSET, real params.probe.offset)
                .doc("zero error of the probe set along each axis"),
            param!(Probe::NOISE, real params.probe.noise).doc("std dev of each probe's Gaussian noise"),
            param!(P::LENGTH_REF, real params.length_ref).doc("length control: radius set point"),
            param!(P::KP, real params.kp)
                .doc("length control: proportional gain, m of pin per m of radius error"),
            param!(P::KI, real params.ki).doc("length control: integral gain"),
            param!(P::LENGTH_MAX, real params.length_max).doc("length control: largest target"),
            param!(P::KD, real params.kd).doc(
                "length control: derivative gain on the radius estimate, m of pin per m/s of radius (0: PI)",
            ),
            param!(P::TD_FILTER, real params.td_filter)
                .doc("length control: time constant of the derivative's first-order filter"),
            param!(AntiWindup::PARAM, choice params.anti_windup: AntiWindup).doc(
                "length control: 0 the integral clamped to [0, length_max], 1 back-calculation with \
                 tracking time tt",
            ),
            param!(P::TT, real params.tt)
                .doc("length control, anti_windup 1: tracking time constant of the back-calculation"),
            field!(real "x", inputs.x).input().unit("m").doc("disc centre, x"),
            field!(real "y", inputs.y).input().unit("m").doc("disc centre, y"),
            field!(real "theta", inputs.theta).input().unit("rad").doc(
                "shaft angle (the Hall pulses are derived from it): unwrapped, or wrapped with \
                 unwrap_theta = true",
            ),
            field!(real "omega", inputs.omega).input().unit("rad/s").doc(
                "shaft speed, used only to extrapolate the angle inside a step and to resolve a wrapped \
                 angle",
            ),
            field!(boolean "inserted", inputs.inserted).input().doc("the pins report 'in'"),
            V::integer("command", |s| s.out.command)
                .output()
                .doc("1 insert order stands, -1 retract order stands, 0 no order yet"),
            V::boolean("alarm", |s| s.out.alarm).output().doc("resonance or position alarm"),
            V::boolean("alarm.resonance", |s| s.out.alarm_resonance)
                .output()
                .doc("averaged speed within a resonance band"),
            V::boolean("alarm.position", |s| s.out.alarm_position)
                .output()
                .doc("radius estimate at or above pos_ratio * gap"),
            V::real("omega_est", |s| s.out.omega_est).output().discrete().unit("rad/s").doc(
                "speed estimate: moving average of the readings, or the tracking \
                     filter's (estimator 2, 3)",
            ),
            V::real("omega_reading", |s| s.out.omega_reading)
                .output()
                .discrete()
                .unit("rad/s")
                .doc("newest single speed reading"),
            V::real("r_est", |s| s.out.r_est).output().discrete().unit("m").doc("radius estimate"),
            V::real("x_est", |s| s.out.x_est).output().discrete().unit("m").doc("position estimate, x"),
            V::real("y_est", |s| s.out.y_est).output().discrete().unit("m").doc("position estimate, y"),
            V::real("target", |s| s.out.target)
                .output()
                .discrete()
                .unit("m")
                .doc("length control: target protrusion for the pins"),
            V::boolean("standstill", |s| s.out.standstill).output().doc("speed estimate below omega_min"),
            // Saturated as the rotor's counters are: `as i32` would wrap a long count negative.
            V::integer("edges", |s| s.out.edges.clamp(0, i64::from(i32::MAX)) as i32)
                .output()
                .doc("Hall edges seen since the start"),
        ]);
        v
    }

    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String> {
        let mut ctl = Controller::new(self.params.clone()).map_err(text)?;
        ctl.set_time(start_time);
        self.out = ctl.outputs();
        self.ctl = Some(ctl);
        Ok(())
    }

    fn validate(&self) -> Result<(), String> {
        // A restored state: the parameters (the controller's, and the copy the variables read)
        // must pass what `Controller::new` checked; before initialization they may be anything.
        match &self.ctl {
            Some(ctl) => ctl.params().validate().and_then(|_| self.params.validate()).map_err(text),
            None => Ok(()),
        }
    }

    fn update_outputs(&mut self) -> Result<(), String> {
        if self.ctl.is_none() {
            self.out = Controller::new(self.params.clone()).map_err(text)?.outputs();
        }
        Ok(())
    }

    fn do_step(&mut self, time: f64, step: f64) -> Result<(), String> {
        let ctl = self.ctl.as_mut().ok_or("not initialized")?;
        ctl.advance(time + step, &self.inputs).map_err(text)?;
        self.out = ctl.outputs();
        Ok(())
    }
}

fmi2_export::export_fmu!(ControllerFmu);
fmi3_export::export_fmu!(ControllerFmu);

//! The controller FMU: the variable table of docs/fmus.md mapped onto
//! [`models::controller::Controller`]. No alarm logic here.

use fmi2_export::{export_fmu, Model, ModelInfo, Variable};
use models::controller::{
    AntiWindup, ControlMode, Controller, ControllerInputs, ControllerOutputs, ControllerParams,
    RetractPolicy, SpeedEstimator,
};
use serde::{Deserialize, Serialize};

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
        description: "Alarm controller of the active pins: sampled speed (Hall pulses) and radius, resonance-band and position alarms, insert/retract orders",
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
        let mut v = Vec::new();
        for k in 0..4 {
            v.push(
                V::real(&format!("f_res[{}]", k + 1), move |s| s.params.f_res[k])
                    .parameter()
                    .unit("Hz")
                    .min(0.0)
                    .set_real(move |s, x| s.params.f_res[k] = x)
                    .doc("a resonance frequency to avoid (0 = unused)"),
            );
        }
        v.extend([
            V::real("band", |s| s.params.band).parameter().range(0.0, 1.0).set_real(|s, x| s.params.band = x).doc("half-width of each resonance band, relative (0.2 = +-20 %)"),
            V::real("gap", |s| s.params.gap).parameter().unit("m").min(0.0).set_real(|s, x| s.params.gap = x).doc("radial gap r0 of the bearing"),
            V::real("pos_ratio", |s| s.params.pos_ratio).parameter().set_real(|s, x| s.params.pos_ratio = x).doc("position alarm at r >= pos_ratio * gap"),
            V::real("omega_min", |s| s.params.omega_min).parameter().unit("rad/s").set_real(|s, x| s.params.omega_min = x).doc("zero-speed threshold; also sets the no-pulse timeout 2 pi / (magnets omega_min)"),
            V::real("Ts", |s| s.params.ts).parameter().unit("s").set_real(|s, x| s.params.ts = x).doc("sampling period"),
            V::integer("avg_len", |s| s.params.avg_len as i32).parameter().range(1.0, 1000.0).set_integer(|s, x| s.params.avg_len = x as usize).doc("moving-average length of the speed readings"),
            V::integer("magnets", |s| s.params.magnets as i32).parameter().range(1.0, 360.0).set_integer(|s, x| s.params.magnets = x as u32).doc("Hall pulses per revolution"),
            V::real("noise", |s| s.params.noise).parameter().unit("m").min(0.0).set_real(|s, x| s.params.noise = x).doc("std dev of Gaussian noise on each of x and y"),
            V::real("speed_noise", |s| s.params.speed_noise).parameter().min(0.0).set_real(|s, x| s.params.speed_noise = x).doc("relative std dev of Gaussian noise on each speed reading"),
            V::integer("seed", |s| s.params.seed as i32).parameter().range(0.0, i32::MAX as f64).set_integer(|s, x| s.params.seed = x as u64).doc("seed of the noise generator: the same seed gives the same run"),
            V::integer("retract_policy", |s| s.params.retract_policy.index() as i32).parameter().range(0.0, 1.0).set_integer(|s, x| s.params.retract_policy = RetractPolicy::from_index(x as i64).unwrap_or_default()).doc("0 retract at standstill (the seed), 1 retract after the alarm has been clear for hold_time"),
            V::real("hold_time", |s| s.params.hold_time).parameter().unit("s").min(0.0).set_real(|s, x| s.params.hold_time = x).doc("retract_policy 1: time the alarm must stay clear"),
            V::real("hysteresis", |s| s.params.hysteresis).parameter().range(0.0, 1.0).set_real(|s, x| s.params.hysteresis = x).doc("retract_policy 1: 'clear' means outside band + hysteresis and below pos_ratio - hysteresis"),
            V::integer("mode", |s| s.params.mode.index() as i32).parameter().range(0.0, 1.0).set_integer(|s, x| s.params.mode = ControlMode::from_index(x as i64).unwrap_or_default()).doc("0 alarm orders (the seed), 1 length control: PID law on the pins' target from r_est"),
            V::integer("estimator", |s| s.params.estimator.index() as i32).parameter().range(0.0, 3.0).set_integer(|s, x| s.params.estimator = SpeedEstimator::from_index(x as i64).unwrap_or_default()).doc("0 samples counted between pulses (the rig, quantised), 1 edge timing, each averaged over avg_len readings; 2 and 3 the same pulse times through the tracking (Kalman) filter"),
            V::real("track.q", |s| s.params.track_q).parameter().range(0.0, 1e12).set_real(|s, x| s.params.track_q = x).doc("tracking filter (estimator 2, 3): spectral density of the white speed noise of its model, rad2/s3 (no unit attribute: the unit table has none); larger follows faster, smaller smooths more"),
            V::boolean("extrapolate", |s| s.params.extrapolate).parameter().set_boolean(|s, x| s.params.extrapolate = x).doc("extrapolate the shaft angle with omega inside a communication step"),
            V::boolean("unwrap_theta", |s| s.params.unwrap_theta).parameter().set_boolean(|s, x| s.params.unwrap_theta = x).doc("theta may wrap (to [0, 2 pi), (-pi, pi] or any 2 pi range): resolve the whole turns of each step with omega (exact while theta advances less than pi per step beyond omega * step)"),
            V::boolean("probe.enabled", |s| s.params.probe.enabled).parameter().set_boolean(|s, x| s.params.probe.enabled = x).doc("read x, y through the inductive-probe model"),
            V::real("probe.lin_min", |s| s.params.probe.lin_min).parameter().unit("m").set_real(|s, x| s.params.probe.lin_min = x).doc("lower end of the probes' linear range"),
            V::real("probe.lin_max", |s| s.params.probe.lin_max).parameter().unit("m").set_real(|s, x| s.params.probe.lin_max = x).doc("upper end of the probes' linear range"),
            V::real("probe.mount", |s| s.params.probe.mount).parameter().unit("m").set_real(|s, x| s.params.probe.mount = x).doc("probe distance at the nearest disc position"),
            V::real("probe.offset", |s| s.params.probe.offset).parameter().unit("m").set_real(|s, x| s.params.probe.offset = x).doc("zero error of the probe set along each axis"),
            V::real("probe.noise", |s| s.params.probe.noise).parameter().unit("m").min(0.0).set_real(|s, x| s.params.probe.noise = x).doc("std dev of each probe's Gaussian noise"),
            V::real("length_ref", |s| s.params.length_ref).parameter().unit("m").set_real(|s, x| s.params.length_ref = x).doc("length control: radius set point"),
            V::real("kp", |s| s.params.kp).parameter().set_real(|s, x| s.params.kp = x).doc("length control: proportional gain, m of pin per m of radius error"),
            V::real("ki", |s| s.params.ki).parameter().unit("1/s").set_real(|s, x| s.params.ki = x).doc("length control: integral gain"),
            V::real("length_max", |s| s.params.length_max).parameter().unit("m").set_real(|s, x| s.params.length_max = x).doc("length control: largest target"),
            V::real("kd", |s| s.params.kd).parameter().unit("s").min(0.0).set_real(|s, x| s.params.kd = x).doc("length control: derivative gain on the radius estimate, m of pin per m/s of radius (0: PI)"),
            V::real("td_filter", |s| s.params.td_filter).parameter().unit("s").min(0.0).set_real(|s, x| s.params.td_filter = x).doc("length control: time constant of the derivative's first-order filter"),
            V::integer("anti_windup", |s| s.params.anti_windup.index() as i32).parameter().range(0.0, 1.0).set_integer(|s, x| s.params.anti_windup = AntiWindup::from_index(x as i64).unwrap_or_default()).doc("length control: 0 the integral clamped to [0, length_max], 1 back-calculation with tracking time tt"),
            V::real("tt", |s| s.params.tt).parameter().unit("s").min(0.0).set_real(|s, x| s.params.tt = x).doc("length control, anti_windup 1: tracking time constant of the back-calculation"),
            V::real("x", |s| s.inputs.x).input().unit("m").set_real(|s, x| s.inputs.x = x).doc("disc centre, x"),
            V::real("y", |s| s.inputs.y).input().unit("m").set_real(|s, x| s.inputs.y = x).doc("disc centre, y"),
            V::real("theta", |s| s.inputs.theta).input().unit("rad").set_real(|s, x| s.inputs.theta = x).doc("shaft angle (the Hall pulses are derived from it): unwrapped, or wrapped with unwrap_theta = true"),
            V::real("omega", |s| s.inputs.omega).input().unit("rad/s").set_real(|s, x| s.inputs.omega = x).doc("shaft speed, used only to extrapolate the angle inside a step and to resolve a wrapped angle"),
            V::boolean("inserted", |s| s.inputs.inserted).input().set_boolean(|s, x| s.inputs.inserted = x).doc("the pins report 'in'"),
            V::integer("command", |s| s.out.command).output().doc("1 insert order stands, -1 retract order stands, 0 no order yet"),
            V::boolean("alarm", |s| s.out.alarm).output().doc("resonance or position alarm"),
            V::boolean("alarm.resonance", |s| s.out.alarm_resonance).output().doc("averaged speed within a resonance band"),
            V::boolean("alarm.position", |s| s.out.alarm_position).output().doc("radius estimate at or above pos_ratio * gap"),
            V::real("omega_est", |s| s.out.omega_est).output().discrete().unit("rad/s").doc("speed estimate: moving average of the readings, or the tracking filter's (estimator 2, 3)"),
            V::real("omega_reading", |s| s.out.omega_reading).output().discrete().unit("rad/s").doc("newest single speed reading"),
            V::real("r_est", |s| s.out.r_est).output().discrete().unit("m").doc("radius estimate"),
            V::real("x_est", |s| s.out.x_est).output().discrete().unit("m").doc("position estimate, x"),
            V::real("y_est", |s| s.out.y_est).output().discrete().unit("m").doc("position estimate, y"),
            V::real("target", |s| s.out.target).output().discrete().unit("m").doc("length control: target protrusion for the pins"),
            V::boolean("standstill", |s| s.out.standstill).output().doc("speed estimate below omega_min"),
            // Saturated as the rotor's counters are: `as i32` would wrap a long count negative.
            V::integer("edges", |s| s.out.edges.clamp(0, i64::from(i32::MAX)) as i32).output().doc("Hall edges seen since the start"),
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

export_fmu!(ControllerFmu);

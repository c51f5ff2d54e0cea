//! The rotor FMU: the variable table of docs/fmus.md mapped onto [`models::rotor::Rotor`].
//! No physics here: forces, integration and diagnostics all live in `models`.

use fmi2_export::{export_fmu, Model, ModelInfo, Variable};
use models::geometry::min_protrusion;
use models::pins::MAX_PINS;
use models::rotor::{
    ContactLaw, DriveMode, Rotor, RotorInputs, RotorOutputs, RotorParams, DEFAULT_MAX_STEPS,
};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RotorFmu {
    params: RotorParams,
    inputs: RotorInputs,
    /// Built at `fmi2ExitInitializationMode`, from the parameters then set.
    rotor: Option<Rotor>,
    out: RotorOutputs,
    /// Bound on the integrator's internal steps per `fmi2DoStep`.
    max_steps: i32,
}

fn drive_index(m: &DriveMode) -> i32 {
    match m {
        DriveMode::Torque => 0,
        DriveMode::Speed => 1,
        DriveMode::Prescribed => 2,
    }
}

fn drive_mode(i: i32) -> DriveMode {
    match i {
        1 => DriveMode::Speed,
        2 => DriveMode::Prescribed,
        _ => DriveMode::Torque,
    }
}

/// `q0` component `k` as a parameter.
fn initial(name: &str, k: usize, unit: &'static str, doc: &str) -> Variable<RotorFmu> {
    Variable::real(name, move |s: &RotorFmu| s.params.q0[k])
        .parameter()
        .unit(unit)
        .set_real(move |s, x| s.params.q0[k] = x)
        .doc(doc)
}

impl Model for RotorFmu {
    const INFO: ModelInfo = ModelInfo {
        identifier: "rotor",
        name: "rotor",
        description: "Unbalanced Jeffcott/Laval disc with spin in a retainer bearing with up to 8 radial pins: penalty contacts with Coulomb friction, adaptive error-controlled integration with contact location",
        version: "0.1.0",
        author: "active-pins project",
        start_time: 0.0,
        stop_time: 1.0,
        step_size: 1e-3,
        variable_step: true,
    };
    // 2: the integrator's state after the RODAS5 change (no DOPRI5 stiffness counters).
    // 3: contact law parameters, onset speeds and the running accounts (issue 14).
    const STATE_VERSION: u32 = 3;

    fn new() -> Self {
        RotorFmu {
            params: RotorParams::default(),
            inputs: RotorInputs::default(),
            rotor: None,
            out: RotorOutputs::default(),
            max_steps: DEFAULT_MAX_STEPS as i32,
        }
    }

    fn variables() -> Vec<Variable<Self>> {
        type V = Variable<RotorFmu>;
        macro_rules! param {
            ($name:literal, $field:ident $(. $sub:ident)*, $unit:literal, $doc:literal) => {
                V::real($name, |s| s.params.$field$(.$sub)*)
                    .parameter()
                    .unit($unit)
                    .set_real(|s, x| s.params.$field$(.$sub)* = x)
                    .doc($doc)
            };
        }
        macro_rules! out {
            ($name:literal, $field:ident, $unit:literal, $doc:literal) => {
                V::real($name, |s| s.out.$field).output().unit($unit).doc($doc)
            };
        }
        let mut v = vec![
            param!("m", m, "kg", "disc mass"),
            param!("R_d", r_disc, "m", "disc radius"),
            param!("R_b", r_bearing, "m", "retainer bearing radius (gap r0 = R_b - R_d)"),
            param!("eps", eps, "m", "unbalance: distance of the mass centre from the disc centre"),
            param!("k1", k1, "N/m", "shaft stiffness at the disc"),
            param!("c1", c1, "N.s/m", "external viscous damping at the disc centre"),
            param!(
                "I",
                inertia,
                "kg.m2",
                "polar moment of inertia about the mass centre (default m R_d^2 / 2)"
            ),
            V::integer("contact.law", |s| s.params.contact_law.index())
                .parameter()
                .range(0.0, 1.0)
                .set_integer(|s, x| s.params.contact_law = ContactLaw::from_index(x).unwrap_or_default())
                .doc("normal force law of every contact: 0 linear spring-dashpot N = k delta + c delta_dot (zeta); 1 Hunt-Crossley N = K delta^n (1 + D delta_dot) with D set by the restitution e and the approach speed at onset (exact restitution for a head-on impact)"),
            param!("wall.k", wall.k, "N/m", "wall penalty stiffness k_w = k2 - k1 (contact.law 1 with wall.n != 1: K in N/m^n)"),
            param!("wall.zeta", wall.zeta, "1", "wall contact damping ratio (c_w = 2 zeta sqrt(k_w m)); contact.law 0 only"),
            param!("wall.mu", wall.mu, "1", "wall Coulomb friction coefficient"),
            param!("wall.e", wall.e, "1", "wall coefficient of restitution, (0, 1] (contact.law 1; the XML minimum 1e-6 stands for > 0)").range(1e-6, 1.0),
            param!("wall.n", wall.n, "1", "wall force exponent n of K delta^n, [1, 3]; 1.5 Hertz point contact (contact.law 1)").range(1.0, 3.0),
            V::integer("pin.count", |s| s.params.pin_count as i32)
                .parameter()
                .range(0.0, MAX_PINS as f64)
                .set_integer(|s, x| s.params.pin_count = x as usize)
                .doc("number of pins in use"),
        ];
        for i in 0..MAX_PINS {
            v.push(
                V::real(&format!("pin[{}].angle", i + 1), move |s| s.params.pin_angles[i])
                    .parameter()
                    .unit("rad")
                    .set_real(move |s, x| s.params.pin_angles[i] = x)
                    .doc("angular position of the pin in the bearing"),
            );
        }
        v.extend([
            param!("pin.k", pin.k, "N/m", "pin axial stiffness K_p = E A / L (default: steel, 0.375 in, L = 1.1 L_min; contact.law 1 with pin.n != 1: K in N/m^n)"),
            param!("pin.zeta", pin.zeta, "1", "pin contact damping ratio; contact.law 0 only"),
            param!("pin.mu", pin.mu, "1", "pin tip Coulomb friction coefficient"),
            param!("pin.e", pin.e, "1", "pin coefficient of restitution, (0, 1] (contact.law 1; the XML minimum 1e-6 stands for > 0)").range(1e-6, 1.0),
            param!("pin.n", pin.n, "1", "pin force exponent n of K delta^n, [1, 3]; 1.5 Hertz point contact (contact.law 1)").range(1.0, 3.0),
            param!("v_reg", v_reg, "m/s", "friction regularisation speed: s(v) = v / sqrt(v^2 + v_reg^2)"),
            initial("x0", 0, "m", "initial x of the disc centre"),
            initial("y0", 1, "m", "initial y of the disc centre"),
            initial("theta0", 2, "rad", "initial shaft angle"),
            initial("vx0", 3, "m/s", "initial x velocity"),
            initial("vy0", 4, "m/s", "initial y velocity"),
            initial("omega0", 5, "rad/s", "initial spin speed"),
            V::integer("drive.mode", |s| drive_index(&s.params.drive_mode))
                .parameter()
                .range(0.0, 2.0)
                .set_integer(|s, x| s.params.drive_mode = drive_mode(x))
                .doc("0 torque input, 1 speed-controlled motor (torque = gain x speed error, clipped), 2 prescribed spin"),
            param!("drive.gain", drive_gain, "N.m.s/rad", "speed mode: torque per unit speed error"),
            param!("drive.torque_max", drive_torque_max, "N.m", "speed mode: torque limit"),
            param!("rtol", rtol, "1", "integrator relative tolerance (fmi2SetupExperiment's tolerance sets it when defined)"),
            param!("atol", atol, "1", "integrator absolute tolerance (SI units of each state)"),
            V::integer("max_steps", |s| s.max_steps)
                .parameter()
                .min(1.0)
                .set_integer(|s, x| s.max_steps = x)
                .doc("bound on internal integrator steps per fmi2DoStep: a step that needs more fails with fmi2Error instead of hanging"),
            V::real("r0", |s| s.params.gap()).calculated_parameter().unit("m").doc("radial gap R_b - R_d"),
            V::real("omega_n", |s| s.params.omega_n()).calculated_parameter().unit("rad/s").doc("shaft natural frequency sqrt(k1/m)"),
            V::real("T_min", |s| s.params.t_min()).calculated_parameter().unit("N.m").doc("Markert's minimum torque to run through the resonance"),
            V::real("L_min", |s| pin_minimum(&s.params)).calculated_parameter().unit("m").doc("minimum protrusion of pin.count equal pins that keeps the disc off the wall (0 if fewer than 3 pins)"),
            V::real("drive.torque", |s| s.inputs.torque).input().unit("N.m").set_real(|s, x| s.inputs.torque = x).doc("drive torque (torque mode)"),
            V::real("drive.speed_set", |s| s.inputs.speed_set).input().unit("rad/s").set_real(|s, x| s.inputs.speed_set = x).doc("speed set point (speed and prescribed modes)"),
        ]);
        for i in 0..MAX_PINS {
            v.push(
                V::real(&format!("pin[{}].protrusion", i + 1), move |s| s.inputs.protrusion[i])
                    .input()
                    .unit("m")
                    .min(0.0)
                    .set_real(move |s, x| s.inputs.protrusion[i] = x)
                    .check_real(move |s, x| s.check_protrusion(i, x))
                    .doc("how far pin i stands out of the wall, [0, r0] for the pins in use (r0 up to rounding counts as r0)"),
            );
        }
        v.extend([
            V::real("load.fx", |s| s.inputs.load[0])
                .input()
                .unit("N")
                .set_real(|s, x| s.inputs.load[0] = x)
                .doc("external force on the disc, x (bump tests)"),
            V::real("load.fy", |s| s.inputs.load[1])
                .input()
                .unit("N")
                .set_real(|s, x| s.inputs.load[1] = x)
                .doc("external force on the disc, y"),
            out!("x", x, "m", "disc centre, x"),
            out!("y", y, "m", "disc centre, y"),
            out!("vx", vx, "m/s", "disc centre velocity, x"),
            out!("vy", vy, "m/s", "disc centre velocity, y"),
            out!("r", r, "m", "radius of the disc centre"),
            out!("theta", theta, "rad", "shaft angle"),
            out!("omega", omega, "rad/s", "spin speed"),
            V::boolean("wall.contact", |s| s.out.wall_contact).output().doc("the disc touches the wall"),
            out!("wall.force", wall_force, "N", "wall normal force"),
            V::real("wall.force_peak", |s| s.out.wall_force_peak)
                .output()
                .discrete()
                .unit("N")
                .doc("peak wall normal force during the last communication step"),
        ]);
        for i in 0..MAX_PINS {
            v.push(
                V::real(&format!("pin[{}].force", i + 1), move |s| s.out.pin_force[i])
                    .output()
                    .unit("N")
                    .doc("axial (normal) force on pin i"),
            );
            v.push(
                V::real(&format!("pin[{}].force_peak", i + 1), move |s| s.out.pin_force_peak[i])
                    .output()
                    .discrete()
                    .unit("N")
                    .doc("peak axial force on pin i during the last communication step (an impact lasts ~55 us)"),
            );
            v.push(
                V::integer(&format!("pin[{}].impacts", i + 1), move |s| {
                    s.out.pin_impacts[i].min(i32::MAX as u64) as i32
                })
                .output()
                .doc("contact onsets on pin i so far"),
            );
        }
        v.extend([
            V::integer("impacts.wall", |s| s.out.impacts_wall.min(i32::MAX as u64) as i32)
                .output()
                .doc("wall contact onsets so far"),
            V::integer("impacts.pins", |s| s.out.impacts_pins.min(i32::MAX as u64) as i32)
                .output()
                .doc("pin contact onsets so far"),
            out!("energy", energy, "J", "kinetic + shaft + contact potential energy"),
            out!("dissipated", dissipated, "J", "work dissipated by damping and friction so far"),
            out!("work_in", work_in, "J", "work done by the drive so far"),
            out!(
                "angular_momentum",
                angular_momentum,
                "kg.m2/s",
                "angular momentum about the bearing centre"
            ),
            out!("drive.torque_out", drive_torque, "N.m", "drive torque acting on the spin"),
            out!("wall.contact_time", wall_contact_time, "s", "time in wall contact since the start: the located onset-to-release intervals, independent of the communication step"),
            out!("pin.contact_time", pin_contact_time, "s", "time in pin contact since the start, summed over the pins (two pins at once count twice)"),
            out!("r_max", r_max, "m", "largest radius of the disc centre since the start, over the integrator's dense output"),
            out!("wall.force_max", wall_force_max, "N", "largest wall normal force since the start"),
            out!("pin.force_max", pin_force_max, "N", "largest normal force on any pin since the start"),
            V::real("wall.first_contact", |s| s.out.wall_first_contact)
                .output()
                .discrete()
                .unit("s")
                .doc("time of the first wall contact onset, -1 before it"),
        ]);
        v
    }

    /// The master's tolerance (toleranceDefined) is the integrator's relative tolerance `rtol`;
    /// an `rtol` the master sets afterwards, as a parameter, takes precedence.
    fn setup_experiment(&mut self, tolerance: Option<f64>) {
        if let Some(t) = tolerance {
            self.params.rtol = t;
        }
    }

    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String> {
        let mut rotor = Rotor::new(self.params.clone()).map_err(|e| e.to_string())?;
        self.inputs.validate(&self.params).map_err(|e| e.to_string())?;
        rotor.set_time(start_time);
        rotor.set_max_steps(self.max_steps as u64);
        self.out = rotor.outputs(&self.inputs);
        self.rotor = Some(rotor);
        Ok(())
    }

    fn validate(&self) -> Result<(), String> {
        if let Some(r) = &self.rotor {
            r.validate()?;
            self.params.validate().map_err(|e| e.to_string())?;
            self.inputs.validate(r.params()).map_err(|e| e.to_string())?;
        }
        if self.max_steps < 1 {
            return Err(format!("max_steps = {} is out of range: allowed >= 1", self.max_steps));
        }
        Ok(())
    }

    fn update_outputs(&mut self) -> Result<(), String> {
        let out = match &self.rotor {
            Some(r) => r.outputs(&self.inputs),
            None => Rotor::new(self.params.clone()).map_err(|e| e.to_string())?.outputs(&self.inputs),
        };
        self.out = out;
        Ok(())
    }

    fn do_step(&mut self, time: f64, step: f64) -> Result<(), String> {
        let rotor = self.rotor.as_mut().ok_or("not initialized")?;
        self.out = rotor.step(time + step, &self.inputs)?;
        Ok(())
    }
}

impl RotorFmu {
    /// `pin[i+1].protrusion` in fmi2SetReal, with the rule of each step: once initialized (the
    /// parameters fixed), at most r0 up to rounding; before, only the declared minimum 0 (the gap
    /// may still change), and `fmi2ExitInitializationMode` applies the rule.
    fn check_protrusion(&self, i: usize, x: f64) -> Result<(), String> {
        match &self.rotor {
            Some(r) => RotorInputs::check_protrusion(r.params(), i, x).map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }
}

/// L_min for the current pin count (docs/model.md, pin geometry); fewer than 3 pins cannot protect the wall.
fn pin_minimum(p: &RotorParams) -> f64 {
    if p.pin_count < 3 {
        0.0
    } else {
        min_protrusion(p.r_disc, p.r_bearing, p.pin_count)
    }
}

export_fmu!(RotorFmu);

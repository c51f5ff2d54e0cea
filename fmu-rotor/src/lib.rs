//! The rotor FMU: the variable table of docs/fmus.md mapped onto [`models::rotor::Rotor`].
//! No physics here: forces, integration and diagnostics all live in `models`.

use fmu_model::{field, param, Model, ModelInfo, Variable};
use models::backdrive::SlipLaw;
use models::params::Choice;
use models::pins::MAX_PINS;
use models::rotor::{
    ContactLaw, DriveMode, FrictionLaw, Hertz, PinStiffness, Rotor, RotorInputs, RotorOutputs, RotorParams,
    DEFAULT_MAX_STEPS, MAX_STEPS,
};
use serde::{Deserialize, Serialize};

/// The rotor as an FMU (`models::rotor`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RotorFmu {
    params: RotorParams,
    inputs: RotorInputs,
    /// Built at exit of initialization mode, from the parameters then set.
    rotor: Option<Rotor>,
    out: RotorOutputs,
    /// Bound on the integrator's internal steps per communication step.
    max_steps: i32,
}

impl Model for RotorFmu {
    const INFO: ModelInfo = ModelInfo {
        identifier: "rotor",
        name: "rotor",
        description: "Unbalanced Jeffcott/Laval disc with spin in a retainer bearing with up to 8 radial \
                      pins: penalty contacts with Coulomb friction, adaptive error-controlled integration \
                      with contact location",
        version: "0.1.0",
        author: "active-pins project",
        start_time: 0.0,
        stop_time: 1.0,
        step_size: 1e-3,
        variable_step: true,
    };
    // 2: the integrator's state after the RODAS5 change (no DOPRI5 stiffness counters).
    // 3: contact law parameters, onset speeds and the running accounts (issue 14).
    // 4: the friction law and each contact's grip (slipping or sticking).
    // 5: each contact's impulse and each pin's motor slips (issue 27).
    // 6: the Hertz pin stiffness and its accounts (issue 27).
    // 7: each pin's time above its stall load (issue 27), and the onset
    //    speeds and grips in one record, the contact memory (issue 31), and the whirl
    //    angle travelled (issue 29).
    const STATE_VERSION: u32 = 7;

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
        type P = RotorParams;
        macro_rules! out {
            ($name:literal, $field:ident, $unit:literal, $doc:literal) => {
                Variable::<Self>::real($name, |s| s.out.$field).output().unit($unit).doc($doc)
            };
        }
        let mut v = vec![
            param!(P::M, real params.m).doc("disc mass"),
            param!(P::R_D, real params.r_disc).doc("disc radius"),
            param!(P::R_B, real params.r_bearing).doc("retainer bearing radius (gap r0 = R_b - R_d)"),
            param!(P::EPS, real params.eps)
                .doc("unbalance: distance of the mass centre from the disc centre"),
            param!(P::K1, real params.k1).doc("shaft stiffness at the disc"),
            param!(P::C1, real params.c1).doc("external viscous damping at the disc centre"),
            param!(P::I, real params.inertia)
                .doc("polar moment of inertia about the mass centre (default m R_d^2 / 2)"),
            param!(ContactLaw::PARAM, choice params.contact_law: ContactLaw).doc(
                "normal force law of every contact: 0 linear spring-dashpot N = k delta + c delta_dot \
                 (zeta); 1 Hunt-Crossley N = K delta^n (1 + D delta_dot) with D set by the restitution \
                 e and the approach speed at onset (exact restitution for a head-on impact)",
            ),
            param!(P::WALL.k, real params.wall.k)
                .doc("wall penalty stiffness k_w = k2 - k1 (contact.law 1 with wall.n != 1: K in N/m^n)"),
            param!(P::WALL.zeta, real params.wall.zeta)
                .doc("wall contact damping ratio (c_w = 2 zeta sqrt(k_w m)); contact.law 0 only"),
            param!(P::WALL.mu, real params.wall.mu).doc("wall Coulomb friction coefficient"),
            param!(P::WALL.e, real params.wall.e)
                .doc("wall coefficient of restitution, (0, 1] (contact.law 1)"),
            param!(P::WALL.n, real params.wall.n)
                .doc("wall force exponent n of K delta^n, [1, 3]; 1.5 Hertz point contact (contact.law 1)"),
            param!(P::PIN_COUNT, count params.pin_count).doc("number of pins in use"),
        ];
        for i in 0..MAX_PINS {
            v.push(
                param!(P::PIN_ANGLE.at(i), real params.pin_angles[i])
                    .doc("angular position of the pin in the bearing"),
            );
        }
        v.extend([
            param!(P::PIN.k, real params.pin.k).doc(
                "pin axial stiffness K_p = E A / L (default: steel, 0.375 in, L = 1.1 L_min; \
                 contact.law 1 with pin.n != 1: K in N/m^n)",
            ),
            param!(P::PIN.zeta, real params.pin.zeta).doc("pin contact damping ratio; contact.law 0 only"),
            param!(P::PIN.mu, real params.pin.mu).doc("pin tip Coulomb friction coefficient"),
            param!(P::PIN.e, real params.pin.e).doc("pin coefficient of restitution, (0, 1] (contact.law 1)"),
            param!(P::PIN.n, real params.pin.n)
                .doc("pin force exponent n of K delta^n, [1, 3]; 1.5 Hertz point contact (contact.law 1)"),
            param!(FrictionLaw::PARAM, choice params.friction_law: FrictionLaw).doc(
                "tangential law of every contact: 0 regularised Coulomb f = -mu N v_t / sqrt(v_t^2 + \
                 v_reg^2) (a rolling disc creeps, and the creep is stiff); 1 Coulomb with stick: \
                 -mu N sgn(v_t) while slipping, and while rolling without slip the force that keeps \
                 v_t = 0 as long as it is within mu N (the switches are located as events; no \
                 stiffness, several times faster in rolling contact)",
            ),
            param!(P::V_REG, real params.v_reg)
                .doc("friction regularisation speed: s(v) = v / sqrt(v^2 + v_reg^2) (friction.law 0)"),
            param!(P::Q0[0], real params.q0[0]).doc("initial x of the disc centre"),
            param!(P::Q0[1], real params.q0[1]).doc("initial y of the disc centre"),
            param!(P::Q0[2], real params.q0[2]).doc("initial shaft angle"),
            param!(P::Q0[3], real params.q0[3]).doc("initial x velocity"),
            param!(P::Q0[4], real params.q0[4]).doc("initial y velocity"),
            param!(P::Q0[5], real params.q0[5]).doc("initial spin speed"),
            param!(DriveMode::PARAM, choice params.drive_mode: DriveMode).doc(
                "0 torque input, 1 speed-controlled motor (torque = gain x speed error, clipped), \
                 2 prescribed spin",
            ),
            param!(P::DRIVE_GAIN, real params.drive_gain).doc("speed mode: torque per unit speed error"),
            param!(P::DRIVE_TORQUE_MAX, real params.drive_torque_max).doc("speed mode: torque limit"),
            param!(P::DRIVE_TORQUE_RATIO, real params.drive_torque_ratio).doc(
                "torque mode: a drive torque of this many T_min added to the input drive.torque, so a \
                 study states the drive relative to the run-up's minimum whatever eps, m and I (0: the \
                 input alone; T_min is the calculated parameter of that name)",
            ),
            param!(P::RTOL, real params.rtol)
                .doc("integrator relative tolerance (the experiment's tolerance sets it when the master defines one)"),
            param!(P::ATOL, real params.atol).doc("integrator absolute tolerance (SI units of each state)"),
            param!(MAX_STEPS, integer max_steps).doc(
                "bound on internal integrator steps per communication step: a step that needs more \
                 fails with an error status instead of hanging",
            ),
            Variable::real("r0", |s: &Self| s.params.gap())
                .calculated_parameter()
                .unit("m")
                .doc("radial gap R_b - R_d"),
            Variable::real("omega_n", |s: &Self| s.params.omega_n())
                .calculated_parameter()
                .unit("rad/s")
                .doc("shaft natural frequency sqrt(k1/m)"),
            Variable::real("T_min", |s: &Self| s.params.t_min())
                .calculated_parameter()
                .unit("N.m")
                .doc("Markert's minimum torque to run through the resonance"),
            Variable::real("L_min", |s: &Self| s.params.pin_minimum()).calculated_parameter().unit("m").doc(
                "minimum protrusion of pin.count equal pins that keeps the disc off the wall (0 if \
                 fewer than 3 pins)",
            ),
            field!(real "drive.torque", inputs.torque).input().unit("N.m").doc("drive torque (torque mode)"),
            field!(real "drive.speed_set", inputs.speed_set)
                .input()
                .unit("rad/s")
                .doc("speed set point (speed and prescribed modes)"),
        ]);
        for i in 0..MAX_PINS {
            v.push(
                field!(real format!("pin[{}].protrusion", i + 1), inputs.protrusion[i])
                    .input()
                    .unit("m")
                    .min(0.0)
                    .check_real(move |s, x| s.check_protrusion(i, x))
                    .doc(
                        "how far pin i stands out of the wall, [0, r0] for the pins in use (r0 up to \
                         rounding counts as r0)",
                    ),
            );
        }
        v.extend([
            field!(real "load.fx", inputs.load[0])
                .input()
                .unit("N")
                .doc("external force on the disc, x (bump tests)"),
            field!(real "load.fy", inputs.load[1]).input().unit("N").doc("external force on the disc, y"),
            out!("x", x, "m", "disc centre, x"),
            out!("y", y, "m", "disc centre, y"),
            out!("vx", vx, "m/s", "disc centre velocity, x"),
            out!("vy", vy, "m/s", "disc centre velocity, y"),
            out!("r", r, "m", "radius of the disc centre"),
            out!("theta", theta, "rad", "shaft angle"),
            out!("omega", omega, "rad/s", "spin speed"),
            Variable::boolean("wall.contact", |s: &Self| s.out.wall_contact)
                .output()
                .doc("the disc touches the wall"),
            out!("wall.force", wall_force, "N", "wall normal force"),
            out!(
                "wall.friction",
                wall_friction,
                "N",
                "wall friction force along t = z x n (n from the disc centre toward the wall)"
            ),
            Variable::real("wall.force_peak", |s: &Self| s.out.wall_force_peak)
                .output()
                .discrete()
                .unit("N")
                .doc("peak wall normal force during the last communication step"),
        ]);
        for i in 0..MAX_PINS {
            v.push(
                Variable::real(&format!("pin[{}].force", i + 1), move |s: &Self| s.out.pin_force[i])
                    .output()
                    .unit("N")
                    .doc("axial (normal) force on pin i"),
            );
            v.push(
                Variable::real(&format!("pin[{}].force_peak", i + 1), move |s: &Self| {
                    s.out.pin_force_peak[i]
                })
                .output()
                .discrete()
                .unit("N")
                .doc(
                    "peak axial force on pin i during the last communication step (an impact lasts \
                         ~55 us); feeds the pins FMU's pin[i].force only under its legacy load.law 1, \
                         whose lost steps grow with the step",
                ),
            );
            v.push(
                Variable::integer(&format!("pin[{}].impacts", i + 1), move |s: &Self| {
                    s.out.pin_impacts[i].min(i32::MAX as u64) as i32
                })
                .output()
                .doc("contact onsets on pin i so far"),
            );
        }
        v.extend([
            Variable::integer("impacts.wall", |s: &Self| s.out.impacts_wall.min(i32::MAX as u64) as i32)
                .output()
                .doc("wall contact onsets so far"),
            Variable::integer("impacts.pins", |s: &Self| s.out.impacts_pins.min(i32::MAX as u64) as i32)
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
            out!(
                "wall.contact_time",
                wall_contact_time,
                "s",
                "time in wall contact since the start: the located onset-to-release intervals, \
                 independent of the communication step"
            ),
            out!(
                "pin.contact_time",
                pin_contact_time,
                "s",
                "time in pin contact since the start, summed over the pins (two pins at once count twice)"
            ),
            out!(
                "r_max",
                r_max,
                "m",
                "largest radius of the disc centre since the start, over the integrator's dense output"
            ),
            out!(
                "whirl.travel",
                whirl_travel,
                "rad",
                "whirl angle the disc centre has travelled about the bearing centre since the start, \
                 forward and backward alike, over the integrator's dense output"
            ),
            out!("wall.force_max", wall_force_max, "N", "largest wall normal force since the start"),
            out!("pin.force_max", pin_force_max, "N", "largest normal force on any pin since the start"),
            Variable::real("wall.first_contact", |s: &Self| s.out.wall_first_contact)
                .output()
                .discrete()
                .unit("s")
                .doc("time of the first wall contact onset, -1 before it"),
            param!(SlipLaw::IMPULSE, real params.slip.impulse).doc(
                "back-drive of the pins: axial impulse (above pin.slip_force) of one impact that carries a pin's motor over \
                 its first barrier (0: never, a self-locking screw); connect the pins FMU's \
                 backdrive.slip_impulse here (docs/model.md, pin back-drive)",
            ),
            param!(SlipLaw::INCREMENT, real params.slip.increment).doc(
                "back-drive of the pins: energy each further barrier takes, relative to the first; an \
                 impact of impulse J > J_1 slips ceil(((J/J_1)^2 - 1) / increment) periods; connect \
                 the pins FMU's backdrive.slip_increment here",
            ),
            param!(SlipLaw::FORCE, real params.slip.force).doc(
                "back-drive of the pins: axial force the motor holds statically; an impact's impulse \
                 counts above it (0: all of it); connect the pins FMU's backdrive.holding_force here",
            ),
            param!(SlipLaw::ENERGY, real params.slip.energy).doc(
                "back-drive of the pins: motor energy that carries it over its first barrier; an impact \
                 gives the motor (J/J_1)^2 times it, at most the disc's normal kinetic energy at the \
                 impact's onset; connect the pins FMU's backdrive.slip_energy here",
            ),
            param!(SlipLaw::STALL, real params.slip.stall).doc(
                "stall of the pins: the largest axial load a pin's motor pushes against; the rotor times \
                 each pin's load above it (pin[i].overload_time); connect the pins FMU's \
                 backdrive.push_force here",
            ),
            param!(PinStiffness::PARAM, choice params.pin_stiffness: PinStiffness).doc(
                "where the pin contact's constants come from: 0 pin.k and pin.n as given; 1 Hertz: \
                 K = 4/3 E* sqrt(R_e) from pin.tip_radius, R_d and the elastic constants, n = 1.5 \
                 (needs contact.law 1; docs/model.md, contact stiffness)",
            ),
            param!(Hertz::TIP_RADIUS, real params.hertz.tip_radius)
                .doc("radius of the pin's spherical tip (Hertz; default the 0.375 in pin's radius)"),
            param!(Hertz::E_PIN, real params.hertz.e_pin).doc("Young's modulus of the pin (Hertz)"),
            param!(Hertz::NU_PIN, real params.hertz.nu_pin).doc("Poisson's ratio of the pin (Hertz)"),
            param!(Hertz::E_DISC, real params.hertz.e_disc).doc("Young's modulus of the disc (Hertz)"),
            param!(Hertz::NU_DISC, real params.hertz.nu_disc).doc("Poisson's ratio of the disc (Hertz)"),
            param!(Hertz::YIELD, real params.hertz.yield_strength)
                .doc("tensile yield strength of the softer body: first yield at a peak pressure of 1.60 Y"),
            Variable::real("pin.k_hertz", |s: &Self| s.params.hertz.stiffness(s.params.r_disc))
                .calculated_parameter()
                .doc("Hertz stiffness K of F = K delta^1.5 of the pin tip on the disc rim, N/m^1.5 (no SI unit with \
                      whole exponents; pin.stiffness 1 uses it)"),
            out!(
                "pin.pressure_max",
                pin_pressure_max,
                "Pa",
                "Hertz peak contact pressure of pin.force_max on the tip and rim (whatever pin.stiffness)"
            ),
            out!(
                "pin.yield_ratio",
                pin_yield_ratio,
                "1",
                "pin.pressure_max over the pressure of first yield 1.60 pin.yield_strength: above 1 the contact yields"
            ),
        ]);
        for i in 0..MAX_PINS {
            v.push(
                Variable::integer(&format!("pin[{}].slips", i + 1), move |s: &Self| {
                    s.out.pin_slips[i].min(i32::MAX as u64) as i32
                })
                .output()
                .doc(
                    "motor periods (4 steps each) that pin i's finished impacts slipped it since the \
                 start, by the law of pin.slip_impulse, pin.slip_increment and pin.slip_force: connect to the pins \
                 FMU's pin[i].slips (load.law 0), which applies each impact once whatever the \
                 communication step",
                ),
            );
            v.push(
                Variable::real(&format!("pin[{}].impulse", i + 1), move |s: &Self| s.out.pin_impulse[i])
                    .output()
                    .discrete()
                    .unit("N.s")
                    .doc(
                        "axial impulse of pin i's finished impacts above pin.slip_force since the start, N.s",
                    ),
            );
            v.push(
                Variable::real(&format!("pin[{}].overload_time", i + 1), move |s: &Self| {
                    s.out.pin_overload[i]
                })
                .output()
                .unit("s")
                .doc(
                    "time pin i's normal force spent above pin.stall_force (what its motor can push) \
                     since the start, found on the integrator's dense output: how long a pulse toward \
                     the wall would have stalled",
                ),
            );
        }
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
        MAX_STEPS.check(f64::from(self.max_steps)).map_err(|e| e.to_string())?;
        // The outputs travel in the state too (peaks and counts over the last step): every one
        // is finite in a state this FMU wrote.
        for v in Self::variables().iter().filter(|v| v.causality == fmu_model::Causality::Output) {
            if let fmu_model::Access::Real(get, _) = &v.access {
                let x = get(self);
                if !x.is_finite() {
                    return Err(format!("output {} = {x} is not finite", v.name));
                }
            }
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
        rotor.step_into(time + step, &self.inputs, &mut self.out)?;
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

fmi2_export::export_fmu!(RotorFmu);
fmi3_export::export_fmu!(RotorFmu);

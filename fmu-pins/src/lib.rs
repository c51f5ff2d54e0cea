//! The pins FMU: the variable table of docs/fmus.md mapped onto [`models::pins::PinBank`].
//! No actuator logic here.

use fmu_model::{declared, field, param, Model, ModelInfo, Variable};
use models::backdrive::Backdrive;
use models::params::Choice;
use models::pins::{LoadLaw, PinBank, PinInputs, PinMode, PinOutputs, PinParams, MAX_PINS};
use serde::{Deserialize, Serialize};

/// The pin bank as an FMU (`models::pins`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PinsFmu {
    params: PinParams,
    inputs: PinInputs,
    /// Built at `fmi2ExitInitializationMode`, from the parameters then set.
    bank: Option<PinBank>,
    out: PinOutputs,
}

fn text(e: models::params::ParamError) -> String {
    e.to_string()
}

/// A count as an fmi2Integer, saturated (as the rotor's counters are).
fn sat(n: i64) -> i32 {
    n.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
}

impl PinsFmu {
    /// The load law, the screw and the motor, and what they give the rotor (docs/model.md, pin
    /// back-drive).
    fn backdrive_variables() -> Vec<Variable<Self>> {
        type V = Variable<PinsFmu>;
        type B = Backdrive;
        vec![
            param!(LoadLaw::PARAM, choice params.load_law: LoadLaw).doc(
                "what back-drives a pin: 0 the motor periods each impact slipped (pin[i].slips from the \
             rotor, 4 steps each, once per impact: independent of the communication step and the \
             pulse clock); 1 legacy: the load held over a step (pin[i].force, e.g. the rotor's \
             force_peak) against holding_force at every pulse instant, whose lost steps grow with the \
             step and the pulse rate",
            ),
            param!(B::HOLDING_TORQUE, real params.backdrive.holding_torque)
                .doc("peak static torque of the energised motor"),
            param!(B::SCREW_DIAMETER, real params.backdrive.screw_diameter).doc("mean thread diameter d_m"),
            param!(B::SCREW_FRICTION, real params.backdrive.screw_friction)
                .doc("thread friction coefficient (0.1-0.2 steel on lubricated bronze; 0 an ideal screw)"),
            param!(B::THREAD_ANGLE, real params.backdrive.thread_angle)
                .doc("thread half-angle (pi/6 for a metric V thread)"),
            param!(B::MOTOR_INERTIA, real params.backdrive.motor_inertia).doc("motor rotor inertia J_m"),
            param!(B::DRAG_TORQUE, real params.backdrive.drag_torque)
                .doc("Coulomb drag on the motor shaft while an impact slips it (detent, bearings)"),
            V::real("backdrive.slip_impulse", |s| s.params.slip_law().impulse)
                .calculated_parameter()
                .unit("N.s")
                .doc(
                    "axial impulse of one impact that carries the motor over its first barrier (0: never, \
                  the screw is self-locking): connect to the rotor's pin.slip_impulse",
                ),
            V::real("backdrive.slip_increment", |s| s.params.slip_law().increment)
                .calculated_parameter()
                .doc(
                    "energy of each further barrier relative to the first: connect to the rotor's \
                  pin.slip_increment",
                ),
            V::real("backdrive.holding_force", |s| s.params.slip_law().force)
                .calculated_parameter()
                .unit("N")
                .doc(
                    "axial force the motor holds statically, 2 pi motor.holding_torque / (lead efficiency) \
                     (0: self-locking, no force turns the screw): connect to the rotor's pin.slip_force",
                ),
            V::real("backdrive.slip_energy", |s| s.params.slip_law().energy)
                .calculated_parameter()
                .unit("J")
                .doc(
                    "motor energy that carries it over its first barrier, (2 holding_torque + pi drag_torque) \
                     / N_r: connect to the rotor's pin.slip_energy",
                ),
            V::real("backdrive.push_force", |s| s.params.backdrive.push_force(s.params.lead))
                .calculated_parameter()
                .unit("N")
                .doc(
                    "largest load the motor pushes a pin against, 2 holding_torque / (d_m tan(lambda + phi)): \
                     load.law 0 loses a pulse toward the wall while pin[i].force is above it (a stall)",
                ),
            V::real("backdrive.efficiency", |s| s.params.backdrive.efficiency(s.params.lead))
                .calculated_parameter()
                .doc("back-drive efficiency tan(lambda - phi) / tan(lambda) of the screw (0: self-locking)"),
            V::real("backdrive.motor_period", |s| s.params.backdrive.motor_period(s.params.step_angle))
                .calculated_parameter()
                .unit("s")
                .doc("period of the motor's oscillation in a detent: impacts much shorter act as impulses"),
        ]
    }
}

impl Model for PinsFmu {
    const INFO: ModelInfo = ModelInfo {
        identifier: "pins",
        name: "pins",
        description: "Active pins of a retainer bearing: lead screws driven by steppers, open loop or with \
                      an encoder, on a fixed pulse clock or a trapezoidal ramp, inserted and retracted on \
                      command; overload and pull-out lose steps",
        version: "0.1.0",
        author: "active-pins project",
        start_time: 0.0,
        stop_time: 4.0,
        step_size: 1e-3,
        variable_step: true,
    };
    // 2: the speed profile, the encoder and the re-steps (issue 17).
    // 3: the load law, the screw and motor, and the slips applied (issue 27).
    const STATE_VERSION: u32 = 3;

    fn new() -> Self {
        PinsFmu {
            params: PinParams::default(),
            inputs: PinInputs::default(),
            bank: None,
            out: PinOutputs::default(),
        }
    }

    fn variables() -> Vec<Variable<Self>> {
        type V = Variable<PinsFmu>;
        type P = PinParams;
        let mut v = vec![
            param!(P::COUNT, count params.count).doc("number of pins"),
            param!(P::STEP_ANGLE, real params.step_angle).doc("motor step angle (1.8 deg)"),
            param!(P::LEAD, real params.lead).doc("lead-screw lead per turn"),
            param!(P::PULSE_RATE, real params.pulse_rate).doc(
                "drive pulses per second: without a ramp every pulse at t = k / pulse_rate; with one \
                 (accel > 0) the top rate of the ramp",
            ),
            param!(P::STROKE, real params.stroke).doc("largest protrusion"),
            param!(P::INSERT_LENGTH, real params.insert_length).doc(
                "protrusion on an insert command, rounded up to a whole step (default 1.1 L_min for 4 pins)",
            ),
            param!(P::HOLDING_FORCE, real params.holding_force).doc(
                "load.law 1 only: axial load above which a pin is back-driven by one step at every \
                 pulse instant",
            ),
            param!(P::GAP, real params.gap).doc("radial bearing gap r0; the stroke may not exceed it"),
            param!(PinMode::PARAM, choice params.mode: PinMode)
                .doc("0 command (insert/retract), 1 length control (pin[i].target)"),
            param!(P::START_RATE, real params.start_rate).doc(
                "speed profile: rate of the first pulse of a move, Hz; the ramp starts at \
                 min(start_rate, pulse_rate)",
            ),
            param!(P::ACCEL, real params.accel).doc(
                "speed profile: ramp acceleration in pulses/s2 (no unit attribute: the unit table has no \
                 1/s2), from start_rate up to pulse_rate and back (0: no ramp, every pulse at pulse_rate)",
            ),
            param!(P::PULLOUT_RATE, real params.pullout_rate)
                .doc("pull-out rate of the motor: a pulse issued at a higher rate is lost (1e6: no limit)"),
            field!(boolean "feedback", params.feedback).parameter().doc(
                "closed loop: an encoder per pin; the drive takes the actual position as its count and \
                 steps again to the target",
            ),
            declared!(PinInputs::COMMAND, integer inputs.command)
                .input()
                .doc("1 insert, 0 no new order, -1 retract (a level)"),
        ];
        for i in 0..MAX_PINS {
            let n = i + 1;
            v.push(
                field!(real format!("pin[{n}].target"), inputs.target[i])
                    .input()
                    .unit("m")
                    .doc("target protrusion in length-control mode"),
            );
            v.push(declared!(PinInputs::FORCE.at(i), real inputs.force[i]).input().doc(
                "axial load on the pin from the plant: load.law 0 stalls pulses toward the wall while it \
                         is above backdrive.push_force (connect rotor.pin[i].force); load.law 1 back-drives \
                         the pin above holding_force (connect rotor.pin[i].force_peak)",
            ));
        }
        for i in 0..MAX_PINS {
            let n = i + 1;
            v.push(
                V::real(&format!("pin[{n}].protrusion"), move |s| s.out.protrusion[i])
                    .output()
                    .discrete()
                    .unit("m")
                    .doc("how far the pin stands out of the wall (actual)"),
            );
            v.push(
                V::integer(&format!("pin[{n}].steps"), move |s| s.out.steps[i] as i32)
                    .output()
                    .doc("actual position, steps"),
            );
            v.push(
                V::integer(&format!("pin[{n}].drive_steps"), move |s| s.out.drive_steps[i] as i32)
                    .output()
                    .doc(
                    "position the drive believes (open loop: counted pulses; closed loop: corrected from \
                         the encoder), steps",
                ),
            );
            v.push(
                V::integer(&format!("pin[{n}].lost_steps"), move |s| sat(s.out.lost_steps[i]))
                    .output()
                    .doc("steps lost to overload or above the pull-out rate, cumulative"),
            );
            v.push(V::integer(&format!("pin[{n}].resteps"), move |s| sat(s.out.resteps[i])).output().doc(
                "closed loop: steps the encoder corrections added to the way to the target (issued \
                 again), cumulative",
            ));
            v.push(
                V::real(&format!("pin[{n}].reached_at"), move |s| s.out.reached_at[i])
                    .output()
                    .discrete()
                    .unit("s")
                    .doc(
                        "instant the actual position first arrived at the current target (-1 until then; a \
                         new target starts again)",
                    ),
            );
            v.push(
                V::real(&format!("pin[{n}].rate"), move |s| s.out.rate[i])
                    .output()
                    .discrete()
                    .unit("Hz")
                    .doc("rate of the pin's next pulse (0 at rest)"),
            );
        }
        v.extend(Self::backdrive_variables());
        for i in 0..MAX_PINS {
            v.push(declared!(PinInputs::SLIPS.at(i), count inputs.slips[i]).input().doc(
                "load.law 0: motor periods the plant's impacts slipped the pin since the start (the \
                 rotor's pin[i].slips); each new period moves the pin 4 steps toward the wall",
            ));
        }
        v.push(V::boolean("moving", |s| s.out.moving).output().doc("some pin has not reached its target"));
        v.push(
            V::boolean("inserted", |s| s.out.inserted)
                .output()
                .doc("every pin at the insertion length, as the drive believes (the rig's 'pins in' line)"),
        );
        v.push(
            V::boolean("pins_out", |s| s.out.pins_out)
                .output()
                .doc("every pin at zero, as the drive believes"),
        );
        v.push(V::boolean("done", |s| s.out.done).output().doc("the last pulse chain has ended"));
        v.push(V::real("reached_at", |s| s.out.all_reached_at).output().discrete().unit("s").doc(
            "latest pin[i].reached_at: when every pin had arrived at its current target (-1 until then)",
        ));
        v
    }

    fn exit_initialization(&mut self, start_time: f64) -> Result<(), String> {
        let mut bank = PinBank::new(self.params.clone()).map_err(text)?;
        bank.set_time(start_time);
        self.out = bank.outputs();
        self.bank = Some(bank);
        Ok(())
    }

    fn validate(&self) -> Result<(), String> {
        // A restored state: the parameters (the bank's, and the copy the variables read) must
        // pass what `PinBank::new` checked; before initialization they may still be anything.
        match &self.bank {
            Some(bank) => bank.params().validate().and_then(|_| self.params.validate()).map_err(text),
            None => Ok(()),
        }
    }

    fn update_outputs(&mut self) -> Result<(), String> {
        if self.bank.is_none() {
            // Before initialization the pins are out; only the parameters must be valid.
            self.out = PinBank::new(self.params.clone()).map_err(text)?.outputs();
        }
        Ok(())
    }

    fn do_step(&mut self, time: f64, step: f64) -> Result<(), String> {
        let bank = self.bank.as_mut().ok_or("not initialized")?;
        if bank.advance(time + step, &self.inputs).map_err(text)? {
            bank.write_outputs(&mut self.out);
        }
        Ok(())
    }
}

fmi2_export::export_fmu!(PinsFmu);
fmi3_export::export_fmu!(PinsFmu);

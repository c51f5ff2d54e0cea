//! The pins FMU: the variable table of docs/fmus.md mapped onto [`models::pins::PinBank`].
//! No actuator logic here.

use fmi2_export::{export_fmu, Model, ModelInfo, Variable};
use models::pins::{PinBank, PinInputs, PinMode, PinOutputs, PinParams, MAX_PINS};
use serde::{Deserialize, Serialize};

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

impl Model for PinsFmu {
    const INFO: ModelInfo = ModelInfo {
        identifier: "pins",
        name: "pins",
        description: "Active pins of a retainer bearing: lead screws driven open-loop by steppers, inserted and retracted on command; overload back-drives a pin and loses steps",
        version: "0.1.0",
        author: "active-pins project",
        start_time: 0.0,
        stop_time: 4.0,
        step_size: 1e-3,
        variable_step: true,
    };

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
        let mut v = vec![
            V::integer("count", |s| s.params.count as i32).parameter().range(1.0, MAX_PINS as f64).set_integer(|s, x| s.params.count = x as usize).doc("number of pins"),
            V::real("step_angle", |s| s.params.step_angle).parameter().unit("rad").set_real(|s, x| s.params.step_angle = x).doc("motor step angle (1.8 deg)"),
            V::real("lead", |s| s.params.lead).parameter().unit("m").set_real(|s, x| s.params.lead = x).doc("lead-screw lead per turn"),
            V::real("pulse_rate", |s| s.params.pulse_rate).parameter().unit("Hz").set_real(|s, x| s.params.pulse_rate = x).doc("drive pulses per second; steps happen at t = k / pulse_rate"),
            V::real("stroke", |s| s.params.stroke).parameter().unit("m").set_real(|s, x| s.params.stroke = x).doc("largest protrusion"),
            V::real("insert_length", |s| s.params.insert_length).parameter().unit("m").set_real(|s, x| s.params.insert_length = x).doc("protrusion on an insert command, rounded up to a whole step (default 1.1 L_min for 4 pins)"),
            V::real("holding_force", |s| s.params.holding_force).parameter().unit("N").set_real(|s, x| s.params.holding_force = x).doc("axial load above which a pin is back-driven and loses steps"),
            V::real("gap", |s| s.params.gap).parameter().unit("m").set_real(|s, x| s.params.gap = x).doc("radial bearing gap r0; the stroke may not exceed it"),
            V::integer("mode", |s| s.params.mode.index() as i32).parameter().range(0.0, 1.0).set_integer(|s, x| s.params.mode = PinMode::from_index(x as i64).unwrap_or_default()).doc("0 command (insert/retract), 1 length control (pin[i].target)"),
            V::integer("command", |s| s.inputs.command).input().range(-1.0, 1.0).set_integer(|s, x| s.inputs.command = x).doc("1 insert, 0 no new order, -1 retract (a level)"),
        ];
        for i in 0..MAX_PINS {
            let n = i + 1;
            v.push(
                V::real(&format!("pin[{n}].target"), move |s| s.inputs.target[i])
                    .input()
                    .unit("m")
                    .set_real(move |s, x| s.inputs.target[i] = x)
                    .doc("target protrusion in length-control mode"),
            );
            v.push(
                V::real(&format!("pin[{n}].force"), move |s| s.inputs.force[i])
                    .input()
                    .unit("N")
                    .min(0.0)
                    .set_real(move |s, x| s.inputs.force[i] = x)
                    .doc("axial load on the pin from the plant"),
            );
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
                    .doc("position the open-loop drive believes, steps"),
            );
            v.push(
                V::integer(&format!("pin[{n}].lost_steps"), move |s| s.out.lost_steps[i] as i32)
                    .output()
                    .doc("steps lost to overload, cumulative"),
            );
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
        bank.advance(time + step, &self.inputs).map_err(text)?;
        self.out = bank.outputs();
        Ok(())
    }
}

export_fmu!(PinsFmu);

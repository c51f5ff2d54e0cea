//! The export layer's test model: Dahlquist's equation with an input,
//! `dx/dt = -k x + u`, whose step with `u` held is exact:
//! `x(t+h) = x e^{-kh} + u (1 - e^{-kh}) / k`. Any deviation in a tool is the tool's or the
//! layer's, never the integrator's.

use fmu_model::{Model, ModelInfo, Variable};
use serde::{Deserialize, Serialize};

/// The Dahlquist test model: its parameters, input and exact state.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Dahlquist {
    k: f64,
    x0: f64,
    u: f64,
    x: f64,
    steps: i32,
    frozen: bool,
    label: String,
}

impl Model for Dahlquist {
    const INFO: ModelInfo = ModelInfo {
        identifier: "dahlquist",
        name: "dahlquist",
        description: "Test model dx/dt = -k x + u, stepped exactly",
        version: "1.0",
        author: "active-pins project",
        start_time: 0.0,
        stop_time: 2.0,
        step_size: 0.01,
        variable_step: true,
    };

    fn new() -> Self {
        Dahlquist { k: 1.0, x0: 1.0, u: 0.0, x: 1.0, steps: 0, frozen: false, label: "dahlquist".into() }
    }

    fn variables() -> Vec<Variable<Self>> {
        vec![
            Variable::real("k", |s: &Self| s.k)
                .parameter()
                .unit("1/s")
                .min(0.0)
                .set_real(|s, v| s.k = v)
                .doc("decay rate"),
            Variable::real("x0", |s: &Self| s.x0).parameter().set_real(|s, v| s.x0 = v).doc("initial state"),
            Variable::real("u", |s: &Self| s.u)
                .input()
                .set_real(|s, v| s.u = v)
                .doc("input, held over a step"),
            Variable::boolean("frozen", |s: &Self| s.frozen)
                .input()
                .set_boolean(|s, v| s.frozen = v)
                .doc("hold x constant"),
            Variable::string("label", |s: &Self| s.label.clone())
                .parameter()
                .set_string(|s, v| s.label = v)
                .doc("a string parameter, to exercise the String get and set"),
            Variable::real("x", |s: &Self| s.x).output().doc("state"),
            Variable::integer("steps", |s: &Self| s.steps).output().doc("number of steps taken"),
        ]
    }

    fn exit_initialization(&mut self, _start: f64) -> Result<(), String> {
        self.x = self.x0;
        Ok(())
    }

    fn update_outputs(&mut self) -> Result<(), String> {
        if self.steps == 0 {
            self.x = self.x0; // before the first step the state follows its parameter
        }
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), String> {
        if !self.frozen {
            let a = (-self.k * h).exp();
            // (1 - e^{-kh})/k, with its limit h as k -> 0
            let gain = if self.k > 0.0 { -(-self.k * h).exp_m1() / self.k } else { h };
            self.x = self.x * a + self.u * gain;
        }
        self.steps += 1;
        Ok(())
    }
}

fmi2_export::export_fmu!(Dahlquist);
fmi3_export::export_fmu!(Dahlquist);

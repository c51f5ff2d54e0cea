//! `Model::validate` on a restored state (issue 19, item 10): a serialized FMU state with a correct
//! checksum whose model holds a value the model refuses must be refused by `snapshot::decode`,
//! with the model's message; the valid state still decodes. And `Variable::check_real`: a
//! model-dependent rule on top of the declared range, applied on both set paths.

use fmi2_export::Core;
use fmi2_export::Phase;
use fmu_model::snapshot::{self, MAGIC};
use fmu_model::{Model, ModelInfo, Value, Variable};
use serde::{Deserialize, Serialize};

/// A mass on a spring: `m` must be positive once initialized; `x` at most `limit`.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Spring {
    m: f64,
    limit: f64,
    x: f64,
    initialized: bool,
}

impl Model for Spring {
    const INFO: ModelInfo = ModelInfo {
        identifier: "spring",
        name: "spring",
        description: "test model",
        version: "0",
        author: "tests",
        start_time: 0.0,
        stop_time: 1.0,
        step_size: 0.1,
        variable_step: true,
    };

    fn new() -> Self {
        Spring { m: 1.0, limit: 2.0, x: 0.0, initialized: false }
    }

    fn variables() -> Vec<Variable<Self>> {
        vec![
            Variable::real("m", |s: &Spring| s.m).parameter().set_real(|s, v| s.m = v),
            Variable::real("limit", |s: &Spring| s.limit).parameter().set_real(|s, v| s.limit = v),
            Variable::real("x", |s: &Spring| s.x).input().min(0.0).set_real(|s, v| s.x = v).check_real(
                |s, v| {
                    if v <= s.limit {
                        Ok(())
                    } else {
                        Err(format!("x = {v} is out of range: allowed [0, limit = {}]", s.limit))
                    }
                },
            ),
        ]
    }

    fn exit_initialization(&mut self, _: f64) -> Result<(), String> {
        self.validate()?;
        self.initialized = true;
        Ok(())
    }

    fn validate(&self) -> Result<(), String> {
        if self.initialized && self.m <= 0.0 {
            return Err(format!("m = {} is out of range: allowed > 0", self.m));
        }
        Ok(())
    }

    fn do_step(&mut self, _: f64, _: f64) -> Result<(), String> {
        Ok(())
    }
}

fn core(m: f64) -> Core<Spring> {
    Core {
        model: Spring { m, limit: 2.0, x: 0.0, initialized: true },
        phase: Phase::StepComplete,
        time: 0.5,
        start_time: 0.0,
        stop_time: None,
        dirty: false,
    }
}

#[test]
fn a_restored_state_is_validated() {
    let guid = fmi2_export::description::guid::<Spring>().unwrap();
    let good = snapshot::encode(&core(2.0), MAGIC, &guid).unwrap();
    assert_eq!(snapshot::decode::<Spring, Phase>(&good, MAGIC, &guid).unwrap().model.m, 2.0);
    // Correctly framed and checksummed (encode does both), but a mass the model refuses.
    let forged = snapshot::encode(&core(-1.0), MAGIC, &guid).unwrap();
    let err = snapshot::decode::<Spring, Phase>(&forged, MAGIC, &guid)
        .err()
        .expect("a forged mass must be refused");
    assert!(err.contains("m = -1") && err.contains("> 0"), "{err}");
}

#[test]
fn a_model_rule_refuses_a_value_on_both_set_paths() {
    let vars = Spring::variables();
    let x = &vars[2];
    let mut s = Spring::new();
    assert!(x.set_real_value(&mut s, 1.5).is_ok());
    assert_eq!(s.x, 1.5);
    let err = x.set_real_value(&mut s, 2.5).unwrap_err();
    assert!(err.contains("limit = 2"), "{err}");
    assert!(x.set(&mut s, Value::Real(3.0)).unwrap_err().contains("limit = 2"));
    // The declared range still comes first; the value is left as it was.
    assert!(x.set_real_value(&mut s, -1.0).unwrap_err().contains(">= 0"));
    assert_eq!(s.x, 1.5);
    // The value held, set again, is checked again: the rule may have moved since.
    assert_eq!(x.set_real_value(&mut s, 1.5), Ok(false));
    s.limit = 1.0;
    assert!(x.set_real_value(&mut s, 1.5).unwrap_err().contains("limit = 1"));
}

//! Every settable variable of every project FMU, through the C ABI (issue 18, item 3): a new
//! value set is the value read back and changes no other variable, and a value outside the
//! declared min/max is refused. The ranges are the models' own declarations (`models::params::Param`),
//! so this also checks that what the XML promises is what the binary enforces.

use master::instance::{Fmu, Instance, InstanceOptions};
use master::model_description::{Causality, ScalarVariable, Value};
use system_tests::root;

/// Values other than `old`, inside the variable's declared range, near it: one of them must
/// also suit the model's other parameters (a larger R_d passes R_b, a smaller one does not
/// reach eps), which it checks when a value is read.
fn fresh(v: &ScalarVariable, old: &Value) -> Vec<Value> {
    let inside = |x: f64| v.min.is_none_or(|lo| x >= lo) && v.max.is_none_or(|hi| x <= hi);
    match *old {
        Value::Real(x) => {
            let near = [x * (1.0 + 1e-3), x * (1.0 - 1e-3), x + 1e-6, x - 1e-6];
            near.into_iter().filter(|&y| y != x && inside(y)).map(Value::Real).collect()
        }
        Value::Integer(i) => {
            let near = [i.saturating_add(1), i.saturating_sub(1)];
            near.into_iter().filter(|&j| j != i && inside(f64::from(j))).map(Value::Integer).collect()
        }
        Value::Boolean(b) => vec![Value::Boolean(!b)],
        Value::String(ref s) => vec![Value::String(format!("{s}+"))],
    }
}

/// Values just outside the declared range (none for an unbounded one).
fn outside(v: &ScalarVariable, old: &Value) -> Vec<Value> {
    let mut bad = Vec::new();
    match old {
        Value::Real(_) => {
            // Below an open `> 0` (min = f64::MIN_POSITIVE) the first value refused is 0.
            let below = |lo: f64| if lo == f64::MIN_POSITIVE { 0.0 } else { lo - lo.abs().max(1.0) * 1e-9 };
            bad.extend(v.min.map(|lo| Value::Real(below(lo))));
            bad.extend(v.max.map(|hi| Value::Real(hi + hi.abs().max(1.0) * 1e-9)));
        }
        Value::Integer(_) => {
            bad.extend(v.min.filter(|&lo| lo > f64::from(i32::MIN)).map(|lo| Value::Integer(lo as i32 - 1)));
            bad.extend(v.max.filter(|&hi| hi < f64::from(i32::MAX)).map(|hi| Value::Integer(hi as i32 + 1)));
        }
        _ => {}
    }
    bad
}

/// Choices that need another variable set first (documented in their descriptions): the
/// variable, the one it needs and that one's value.
const NEEDS: [(&str, &str, Value); 1] = [("pin.stiffness", "contact.law", Value::Integer(1))];

#[test]
fn every_settable_variable_reads_back_and_its_range_is_enforced() {
    for name in ["rotor", "pins", "controller"] {
        let path = root().join("target/fmu").join(format!("{name}.fmu"));
        assert!(path.exists(), "{} is missing: run `cargo xtask pack` first", path.display());
        let fmu = Fmu::load(&path).unwrap();
        // Initialization mode: every parameter and input may be set, and values may be read.
        let initializing = || {
            let mut i = Instance::new(&fmu, "t", InstanceOptions::default()).unwrap();
            i.setup_experiment(None, 0.0, None).unwrap();
            i.enter_initialization_mode().unwrap();
            i
        };
        let vars: Vec<ScalarVariable> = fmu
            .md
            .variables
            .iter()
            .filter(|v| matches!(v.causality, Causality::Parameter | Causality::Input))
            .cloned()
            .collect();
        assert!(vars.len() > 20, "{name}: only {} settable variables", vars.len());
        let (mut set, mut refused) = (0, 0);
        for v in &vars {
            let old = initializing().get(v).unwrap();
            assert_eq!(Some(&old), v.start.as_ref(), "{name}.{}: the start value is not the value", v.name);
            for bad in outside(v, &old) {
                // A fresh instance each: after fmi2Error an FMU may refuse everything but reset.
                assert!(
                    initializing().set(v, &bad).is_err(),
                    "{name}.{} = {bad:?} outside its range was taken",
                    v.name
                );
                refused += 1;
            }
            let candidates = fresh(v, &old);
            let needs = NEEDS.iter().find(|n| n.0 == v.name).map(|n| {
                let w = vars.iter().find(|w| w.name == n.1).expect("the needed variable exists");
                (w, n.2.clone())
            });
            let taken = candidates.iter().find(|new| {
                let mut inst = initializing();
                if let Some((w, value)) = &needs {
                    inst.set(w, value).unwrap();
                }
                inst.set(v, new)
                    .unwrap_or_else(|e| panic!("{name}.{} = {new:?} in range refused: {e}", v.name));
                // Err: the model refuses this value with the others (read on the next one).
                let Ok(back) = inst.get(v) else { return false };
                assert_eq!(&back, *new, "{name}.{}: set, read otherwise", v.name);
                // The value went to this variable's own field: every other one still reads its
                // start value (a getter and setter pointing at another field, or two variables
                // sharing one, would show here).
                let needed = needs.as_ref().map(|n| n.0.name.as_str());
                for w in vars.iter().filter(|w| w.name != v.name && Some(w.name.as_str()) != needed) {
                    let other = inst.get(w).unwrap();
                    assert_eq!(
                        Some(&other),
                        w.start.as_ref(),
                        "{name}: setting {} changed {}",
                        v.name,
                        w.name
                    );
                }
                true
            });
            assert!(taken.is_some(), "{name}.{}: none of {candidates:?} could be read back", v.name);
            set += 1;
        }
        // Every real parameter with a range in the model is bounded in the XML: at least the
        // positive ones of each FMU (m, lead, Ts...).
        assert!(refused >= 10, "{name}: only {refused} out-of-range values to try over {set} variables");
    }
}

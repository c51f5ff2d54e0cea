//! Parameters set once (issue 16, item 3): a `[parameters]` value linked to several instances'
//! variables, a warning when a case sets one of them apart, and calculated parameters as
//! connection sources at initialization (into parameters). Uses the packed FMUs (skips when
//! absent).

mod common;

use common::packed;

use master::model_description::Value;
use master::study::{Assignment, Located, Study};
use master::system::{simulate, Algorithm, SystemSpec};
use std::path::{Path, PathBuf};

fn study(dir: &Path, body: &str) -> Study {
    let fmus = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/fmu");
    let text = body.replace("FMUS", &fmus.display().to_string());
    let file = dir.join("s.toml");
    std::fs::write(&file, &text).unwrap();
    Study::load(&file).unwrap()
}

fn param(spec: &SystemSpec, inst: &str, var: &str) -> Option<Value> {
    let is = spec.instances.iter().find(|i| i.name == inst)?;
    let v = is.md.variables.iter().position(|v| v.name == var)?;
    is.parameters.iter().find(|(k, _)| *k == v).map(|(_, x)| x.clone())
}

const TWO: &str = r#"[experiment]
stop = 0.01
step = 1e-3
[fmu.rotor]
path = "FMUS/rotor.fmu"
[fmu.pins]
path = "FMUS/pins.fmu"
[parameters]
pin_count = { value = 3, to = ["rotor.pin.count", "pins.count"] }
gap = { value = 5e-3, to = ["pins.gap", "pins.stroke"] }
"#;

#[test]
fn a_shared_value_reaches_every_variable_it_links() {
    if packed("rotor").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let s = study(d.path(), TWO);
    let spec = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap();
    assert_eq!(param(&spec, "rotor", "pin.count"), Some(Value::Integer(3)));
    assert_eq!(param(&spec, "pins", "count"), Some(Value::Integer(3)));
    assert_eq!(param(&spec, "pins", "stroke"), Some(Value::Real(5e-3)));
    assert!(!spec.warnings.iter().any(|w| w.contains("differ")), "{:?}", spec.warnings);
    let r = simulate(&spec, &Default::default(), None, &mut |_| {}).unwrap();
    assert!(r.status.is_ok(), "{:?}", r.status);
}

/// A case's values, as a sweep gives them to [`Study::spec`].
fn values(pairs: &[(&str, toml::Value)]) -> Vec<Assignment> {
    pairs
        .iter()
        .map(|(n, v)| Assignment {
            name: Located { value: n.to_string(), line: 20, column: 1 },
            value: Located { value: v.clone(), line: 20, column: 1 },
        })
        .collect()
}

#[test]
fn a_case_that_sets_one_linked_variable_apart_is_warned_and_the_shared_name_sets_all() {
    if packed("rotor").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let s = study(d.path(), TWO);
    let mds = s.model_descriptions().unwrap();
    let apart = s.spec(&mds, &values(&[("pins.count", 4.into())])).unwrap();
    let w: Vec<&String> = apart.warnings.iter().filter(|w| w.contains("differ")).collect();
    assert_eq!(w.len(), 1, "{:?}", apart.warnings);
    assert!(
        w[0].contains(
            "s.toml:9: the variables linked by [parameters] `pin_count` differ in this case: \
             `rotor.pin.count` = 3, `pins.count` = 4 (set `pin_count` to change them together)"
        ),
        "{}",
        w[0]
    );
    let both = s.spec(&mds, &values(&[("rotor.pin.count", 4.into()), ("pins.count", 4.into())])).unwrap();
    assert!(!both.warnings.iter().any(|w| w.contains("differ")), "{:?}", both.warnings);
    let shared = s.spec(&mds, &values(&[("pin_count", 6.into())])).unwrap();
    assert_eq!(param(&shared, "rotor", "pin.count"), Some(Value::Integer(6)));
    assert_eq!(param(&shared, "pins", "count"), Some(Value::Integer(6)));
    assert!(!shared.warnings.iter().any(|w| w.contains("differ")), "{:?}", shared.warnings);
    // A sweep over the shared name checks its values against every linked variable's type.
    let body = format!("{TWO}[sweep]\n[sweep.values]\npin_count = [2, 2.5]\n");
    let mut s = study(d.path(), &body);
    let e = s.check_sweep(&mds).unwrap_err().to_string();
    assert!(e.contains("Integer"), "{e}");
}

#[test]
fn a_variable_linked_and_set_again_is_refused() {
    if packed("rotor").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let s = study(d.path(), &TWO.replace("[fmu.pins]\n", "[fmu.pins.parameters]\ncount = 4\n[fmu.pins]\n"));
    let e = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap_err().to_string();
    assert!(
        e.contains("`pins.count` gets its value from [parameters] `pin_count` and also from line"),
        "{e}"
    );
    let s = study(d.path(), &TWO.replace("[\"pins.gap\", ", "[\"pins.count\", \"pins.gap\", "));
    let e = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap_err().to_string();
    assert!(e.contains("is linked to [parameters] `gap` and `pin_count`"), "{e}");
    // A name in [parameters] is not instance.variable; a link to nothing is refused.
    let d2 = tempfile::tempdir().unwrap();
    let f = d2.path().join("s.toml");
    std::fs::write(&f, TWO.replace("pin_count =", "\"rotor.pin_count\" =")).unwrap();
    assert!(Study::load(&f).unwrap_err().to_string().contains("must be an identifier"));
    std::fs::write(&f, TWO.replace("to = [\"pins.gap\", \"pins.stroke\"]", "to = []")).unwrap();
    assert!(Study::load(&f).unwrap_err().to_string().contains("links to nothing"));
}

/// rotor.r0 (calculated: R_b - R_d) into the Dahlquist FMU's x0 and k (parameters): passed once
/// in initialization mode, never while stepping (a fixed parameter cannot be set then), under
/// both algorithms; x starts at r0 and decays at rate r0.
#[test]
fn a_calculated_parameter_feeds_parameters_at_initialization() {
    if packed("rotor").is_none() || packed("dahlquist").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    for algorithm in ["jacobi", "gauss-seidel"] {
        let s = study(
            d.path(),
            &format!(
                "[experiment]\nstop = 0.01\nstep = 1e-3\nalgorithm = \"{algorithm}\"\n[fmu.rotor]\npath = \"FMUS/rotor.fmu\"\n\
                 [fmu.rotor.parameters]\nR_b = 0.05275\n[fmu.d]\npath = \"FMUS/dahlquist.fmu\"\n\
                 [connections]\n\"rotor.r0\" = [\"d.x0\", \"d.k\"]\n[record]\nvariables = [\"d.x\"]\n"
            ),
        );
        let spec = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap();
        if algorithm == "gauss-seidel" {
            assert_eq!(spec.algorithm, Algorithm::GaussSeidel);
            assert_eq!(spec.order, [0, 1], "the rotor comes first: it feeds d");
        }
        let csv = d.path().join(format!("{algorithm}.csv"));
        let r = simulate(&spec, &Default::default(), Some(&csv), &mut |_| {}).unwrap();
        assert!(r.status.is_ok(), "{algorithm}: {:?}", r.status);
        let r0 = 0.05275f64 - 0.05;
        let rows: Vec<Vec<f64>> = std::fs::read_to_string(&csv)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows[0][1], r0, "{algorithm}: x(0) = x0 = r0");
        let want = r0 * (-r0 * 0.01f64).exp();
        assert!((rows[10][1] - want).abs() < 1e-15, "{algorithm}: {} vs {want}", rows[10][1]);
    }
}

#[test]
fn a_parameter_takes_no_output() {
    if packed("rotor").is_none() || packed("dahlquist").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let s = study(
        d.path(),
        "[experiment]\nstop = 0.01\nstep = 1e-3\n[fmu.rotor]\npath = \"FMUS/rotor.fmu\"\n[fmu.d]\npath = \"FMUS/dahlquist.fmu\"\n\
         [connections]\n\"rotor.x\" = \"d.x0\"\n",
    );
    let e = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap_err().to_string();
    assert!(e.contains("`d.x0` is not an input (causality parameter)"), "{e}");
    assert!(e.contains("a parameter can be fed by a calculated parameter only, at initialization"), "{e}");
}

/// The rig studies take the gap from the rotor, the pin sweep links the pin count: they check.
#[test]
fn the_studies_link_what_must_agree() {
    if packed("rotor").is_none() {
        return;
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../studies");
    for f in ["e2-rig-active-pins.toml", "e3-rig-impulse-at-50hz.toml"] {
        let text = std::fs::read_to_string(root.join(f)).unwrap();
        assert!(text.contains("\"rotor.r0\" = [\"pins.gap\", \"pins.stroke\", \"controller.gap\"]"), "{f}");
        let s = Study::load(&root.join(f)).unwrap();
        s.spec(&s.model_descriptions().unwrap(), &[]).unwrap();
    }
    let mut s = Study::load(&root.join("sweep-pins-fast-enough.toml")).unwrap();
    let mds = s.model_descriptions().unwrap();
    s.check_sweep(&mds).unwrap();
    for k in 0..s.case_count() {
        let spec = s.spec(&mds, &s.case(k).values).unwrap();
        assert!(!spec.warnings.iter().any(|w| w.contains("differ")), "case {k}: {:?}", spec.warnings);
    }
}

//! FMI 3.0 through the master (issue 28): the flagship closed loop built of the FMI 3.0 archives
//! (`target/fmu/fmi3/`), and mixed (an FMI 2.0 rotor with FMI 3.0 pins and controller), equals
//! the all-FMI 2.0 loop bit for bit. The FMUs' one binary exports both versions, so any
//! difference is the glue's or the master's. Needs `cargo xtask pack` first.

use master::sweep::StudyOptions;
use system_tests::root;

/// The flagship's two cases (pins and no pins) over its first 6 s (the pins are in at 2.8 s),
/// with the FMU paths rewritten by `paths`; each case's CSV text.
fn flagship(paths: &[(&str, &str)]) -> Vec<String> {
    let mut text = std::fs::read_to_string(root().join("studies/flagship.toml")).unwrap();
    assert!(text.contains("stop = 20.0\n"), "flagship.toml changed shape");
    text = text.replace("stop = 20.0\n", "stop = 6.0\n");
    let fmus = root().join("target/fmu");
    for (name, folder) in paths {
        let from = format!("\"../target/fmu/{name}.fmu\"");
        assert!(text.contains(&from), "flagship.toml has no {from}");
        text = text.replace(&from, &format!("\"{}/{folder}{name}.fmu\"", fmus.display()));
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("flagship.toml");
    std::fs::write(&file, text).unwrap();
    let study = master::study::Study::load(&file).unwrap_or_else(|e| panic!("{e}"));
    for f in &study.fmus {
        assert!(f.path.exists(), "{} is missing: run `cargo xtask pack` first", f.path.display());
    }
    let opts = StudyOptions { jobs: 2, out: Some(dir.path().join("out")), ..Default::default() };
    let outcome = master::sweep::run_study(&study, &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(outcome.failed(), 0);
    outcome.cases.iter().map(|c| std::fs::read_to_string(c.csv.as_ref().unwrap()).unwrap()).collect()
}

#[test]
fn the_flagship_of_fmi3_fmus_and_of_mixed_versions_equals_the_fmi2_one_bit_for_bit() {
    let all2 = flagship(&[("rotor", ""), ("pins", ""), ("controller", "")]);
    let all3 = flagship(&[("rotor", "fmi3/"), ("pins", "fmi3/"), ("controller", "fmi3/")]);
    let mixed = flagship(&[("rotor", ""), ("pins", "fmi3/"), ("controller", "fmi3/")]);
    assert_eq!(all2.len(), 2);
    // The runs did something: pins moved and the rotor spun up.
    assert!(all2[0].lines().count() > 6000 && all2[0].contains("pins.inserted"));
    for (k, (a, b)) in all2.iter().zip(&all3).enumerate() {
        assert!(a == b, "case {k}: the FMI 3.0 loop differs from the FMI 2.0 one");
    }
    for (k, (a, b)) in all2.iter().zip(&mixed).enumerate() {
        assert!(a == b, "case {k}: the mixed loop differs from the FMI 2.0 one");
    }
}

/// The FMI 3.0 description lists the same variables with the same value references as the
/// FMI 2.0 one, plus the independent variable `time`.
#[test]
fn both_descriptions_of_each_fmu_declare_the_same_table() {
    use master::model_description::{Causality, ModelDescription};
    for name in ["dahlquist", "rotor", "pins", "controller"] {
        let read = |p: std::path::PathBuf| {
            let xml = master::archive::read_model_description(&p, &Default::default()).unwrap();
            ModelDescription::parse(&xml, &p).unwrap()
        };
        let md2 = read(root().join(format!("target/fmu/{name}.fmu")));
        let md3 = read(root().join(format!("target/fmu/fmi3/{name}.fmu")));
        assert!(!md2.is_fmi3() && md3.is_fmi3());
        assert_eq!(md3.variables.len(), md2.variables.len() + 1, "{name}");
        for v in &md2.variables {
            let w = md3.variable(&v.name).unwrap_or_else(|| panic!("{name}: {} not in 3.0", v.name));
            assert_eq!(
                (w.value_reference, w.causality, w.variability, w.ty, &w.start, w.min, w.max, &w.unit),
                (v.value_reference, v.causality, v.variability, v.ty, &v.start, v.min, v.max, &v.unit),
                "{name}: {}",
                v.name
            );
        }
        let time = md3.variable("time").expect("FMI 3.0 declares time");
        assert_eq!(time.causality, Causality::Independent);
        assert_eq!(time.value_reference as usize, md2.variables.len());
        assert!(md3.lint().is_empty(), "{name}: {:?}", md3.lint());
        assert!(
            md3.unmoved.is_empty() && md3.warnings.is_empty(),
            "{name}: {:?} {:?}",
            md3.unmoved,
            md3.warnings
        );
    }
}

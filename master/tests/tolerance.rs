//! `[experiment] tolerance` reaches the rotor's integrator (issue 16, item 4): fmi2SetupExperiment's
//! tolerance, when defined, is rotor.fmu's relative tolerance `rtol`; an `rtol` the study sets
//! as a parameter (after fmi2SetupExperiment) takes precedence. Uses the packed rotor.fmu.

mod common;

use std::path::{Path, PathBuf};

fn rotor() -> Option<PathBuf> {
    common::packed("rotor")
}

/// A bumped disc hitting the wall, driven, for 0.3 s; the CSV's bytes.
fn run(dir: &Path, name: &str, tolerance: Option<f64>, rtol: Option<f64>) -> Vec<u8> {
    let fmu = rotor().unwrap();
    let file = dir.join(format!("{name}.toml"));
    let mut text = "[experiment]\nstop = 0.3\nstep = 1e-3\n".to_string();
    if let Some(t) = tolerance {
        text += &format!("tolerance = {t:e}\n");
    }
    text += &format!(
        "[fmu.rotor]\npath = \"{}\"\n[fmu.rotor.parameters]\n\"drive.torque\" = 0.0338\nvx0 = 0.5\n\"pin.count\" = 0\n",
        fmu.display()
    );
    if let Some(r) = rtol {
        text += &format!("rtol = {r:e}\n");
    }
    text += "[record]\nvariables = [\"rotor.x\", \"rotor.y\", \"rotor.omega\"]\n";
    std::fs::write(&file, text).unwrap();
    let s = master::study::Study::load(&file).unwrap();
    let spec = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap();
    let csv = dir.join(format!("{name}.csv"));
    let r = master::system::simulate(&spec, &Default::default(), Some(&csv), &mut |_| {}).unwrap();
    assert!(r.status.is_ok(), "{name}: {:?}", r.status);
    std::fs::read(csv).unwrap()
}

#[test]
fn the_experiment_tolerance_is_the_rotor_integrator_tolerance() {
    if rotor().is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let default = run(d.path(), "default", None, None);
    // 1e-8 is rtol's default: the same run, bit for bit.
    assert!(run(d.path(), "same", Some(1e-8), None) == default, "tolerance 1e-8 = rtol's default");
    // A looser tolerance changes the trajectory (the impacts on the wall amplify the change).
    let loose = run(d.path(), "loose", Some(1e-4), None);
    assert!(loose != default, "tolerance 1e-4 reached the integrator");
    let last = |b: &[u8]| -> Vec<f64> {
        String::from_utf8_lossy(b).lines().last().unwrap().split(',').map(|v| v.parse().unwrap()).collect()
    };
    let (a, b) = (last(&default), last(&loose));
    assert!((a[3] - b[3]).abs() < 2e-2 * a[3].abs(), "omega {} vs {}", a[3], b[3]);
    // rtol set in the study wins over the experiment's tolerance.
    assert!(
        run(d.path(), "explicit", Some(1e-4), Some(1e-8)) == default,
        "an explicit rtol takes precedence"
    );
}

//! The project's Dahlquist FMU (dx/dt = -k x + u, stepped exactly), when `cargo xtask pack`
//! has written it: the master's results against the closed form. Skips if absent.

mod common;

use master::harness::Harness;
use std::path::PathBuf;

fn dahlquist() -> Option<PathBuf> {
    common::packed("dahlquist")
}

#[test]
fn two_chained_dahlquist_fmus_match_the_closed_form() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    let spec = common::study_spec(
        &d.path().join("chain.toml"),
        &format!(
            "[experiment]\nstop = 2.0\nstep = 0.01\n[fmu.a]\npath = \"{0}\"\n[fmu.a.parameters]\nk = 2.0\nx0 = 1.0\n\
             [fmu.b]\npath = \"{0}\"\n[fmu.b.parameters]\nk = 1.0\nx0 = 0\n[connections]\n\"a.x\" = \"b.u\"\n\
             [record]\nvariables = [\"a.x\", \"b.x\", \"b.steps\"]\nevery = 10\n",
            fmu.display()
        ),
    );
    let csv = d.path().join("out.csv");
    let report = master::system::simulate(&spec, &Default::default(), Some(&csv), &mut |_| {}).unwrap();
    assert!(report.status.is_ok(), "{:?}", report.status);
    assert_eq!(report.steps, 200);
    assert_eq!(report.rows, 21);
    let mut r = csv::Reader::from_path(&csv).unwrap();
    let (h, k_a, k_b) = (0.01f64, 2.0f64, 1.0f64);
    let (ea, eb) = ((-k_a * h).exp(), (-k_b * h).exp());
    // Gauss-Seidel: b sees a's new x_{n+1} as its input over step n, held.
    let (mut xa, mut xb) = (1.0f64, 0.0f64);
    let mut n = 0;
    for (row, rec) in r.records().enumerate() {
        let rec = rec.unwrap();
        let v: Vec<f64> = rec.iter().map(|f| f.parse().unwrap()).collect();
        while n < row * 10 {
            xa *= ea;
            xb = eb * xb + (1.0 - eb) / k_b * xa;
            n += 1;
        }
        assert!((v[0] - n as f64 * h).abs() < 1e-12);
        assert!((v[1] - (-k_a * v[0]).exp()).abs() < 1e-12, "a.x at {}", v[0]);
        assert!((v[2] - xb).abs() < 1e-12, "b.x at {}: {} vs {xb}", v[0], v[2]);
        assert_eq!(v[3], n as f64);
    }
}

#[test]
fn harness_on_dahlquist() {
    let Some(fmu) = dahlquist() else { return };
    let mut h = Harness::new(&fmu).unwrap();
    h.set("k", 0.5).unwrap().set("x0", 4.0).unwrap().set("label", "under test").unwrap();
    h.init(0.0, 0.1).unwrap();
    h.run_until(1.0).unwrap();
    assert!((h.real("x").unwrap() - 4.0 * (-0.5f64).exp()).abs() < 1e-12);
    assert_eq!(h.integer("steps").unwrap(), 10);
    assert_eq!(h.get("label").unwrap(), master::model_description::Value::String("under test".into()));
    let e = h.set("k", 1.0).unwrap_err().to_string();
    assert!(e.contains("cannot be set while stepping"), "{e}");
}

/// A sweep worker keeps the FMU it loaded and instantiates its next case in the same library:
/// one kept FMU for two systems of two instances each, and every run's CSV equal to a run
/// that loads the FMU afresh.
#[test]
fn a_kept_fmu_gives_the_results_of_a_fresh_load() {
    use master::system::{simulate, KeptFmus, RunOptions};
    use std::sync::Arc;
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    let spec = common::study_spec(
        &d.path().join("pair.toml"),
        &format!(
            "[experiment]\nstop = 1.0\nstep = 0.01\n[fmu.a]\npath = \"{0}\"\n[fmu.a.parameters]\nk = 2.0\n\
             [fmu.b]\npath = \"{0}\"\n[connections]\n\"a.x\" = \"b.u\"\n",
            fmu.display()
        ),
    );
    let kept = Arc::new(KeptFmus::new().unwrap());
    let reuse = RunOptions { kept: Some(kept.clone()), ..Default::default() };
    let csv = |name: &str, opts: &RunOptions| {
        let p = d.path().join(name);
        let r = simulate(&spec, opts, Some(&p), &mut |_| {}).unwrap();
        assert!(r.status.is_ok(), "{:?}", r.status);
        std::fs::read(p).unwrap()
    };
    let fresh = csv("fresh.csv", &RunOptions::default());
    assert_eq!(csv("first.csv", &reuse), fresh);
    assert_eq!(kept.len(), 1, "one archive, kept once");
    let first = kept.get(&fmu).expect("kept");
    assert_eq!(csv("second.csv", &reuse), fresh, "the second system on the kept library");
    // A fresh load would have replaced the kept entry with another library.
    assert!(Arc::ptr_eq(&first, &kept.get(&fmu).expect("kept")), "the second system loaded the FMU again");
}

#[test]
fn sweep_results_do_not_depend_on_jobs() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    let study = d.path().join("sweep.toml");
    std::fs::write(
        &study,
        format!(
            "[experiment]\nstop = 1.0\nstep = 0.001\n[fmu.a]\npath = \"{0}\"\n[fmu.b]\npath = \"{0}\"\n\
             [connections]\n\"a.x\" = \"b.u\"\n[sweep]\nmode = \"product\"\n[sweep.values]\n\
             \"a.k\" = [0.5, 1.0, 2.0, 4.0]\n\"b.k\" = [1.0, 3.0, 9.0]\n",
            fmu.display()
        ),
    )
    .unwrap();
    let s = master::study::Study::load(&study).unwrap();
    let out = |jobs: usize, name: &str| {
        let opts = master::sweep::StudyOptions { jobs, out: Some(d.path().join(name)), ..Default::default() };
        let o = master::sweep::run_study(&s, &opts).unwrap();
        assert_eq!(o.failed(), 0);
        assert_eq!(o.cases.len(), 12);
    };
    out(1, "j1");
    out(3, "j3");
    for k in 0..12 {
        let a = std::fs::read(d.path().join(format!("j1/cases/{k:04}.csv"))).unwrap();
        let b = std::fs::read(d.path().join(format!("j3/cases/{k:04}.csv"))).unwrap();
        assert_eq!(a, b, "case {k} differs between --jobs 1 and 3");
    }
    let t1 = std::fs::read_to_string(d.path().join("j1/sweep.csv")).unwrap();
    let t3 = std::fs::read_to_string(d.path().join("j3/sweep.csv")).unwrap();
    assert_eq!(t1, t3);
}

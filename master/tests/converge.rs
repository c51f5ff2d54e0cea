//! `cosim converge` on a coupled linear system with a known exact solution, split into two FMUs
//! (issue 27 item 4): two Dahlquist FMUs, each stepped exactly with its input held,
//! x' = -a x + y and y' = -b y + x. The coupling (a zero-order hold of each input over the
//! communication step) is first order, for Jacobi and Gauss-Seidel: the observed order of the
//! error must be 1 within 0.1, and the error against the exact solution must halve with the step.

mod common;

use master::converge::{converge, Tolerance};
use master::study::Study;
use master::sweep::StudyOptions;

const A: f64 = 2.0;
const B: f64 = 3.0;
const X0: f64 = 1.0;
const Y0: f64 = 0.5;
const STOP: f64 = 1.0;

/// exp(M t) (x0, y0) for M = [[-a, 1], [1, -b]] (symmetric: orthogonal eigenvectors).
fn exact(t: f64) -> (f64, f64) {
    let (m, d) = (-(A + B) / 2.0, ((A - B) / 2.0).hypot(1.0));
    let (l1, l2) = (m + d, m - d);
    // Eigenvector of l1: (1, l1 + a), normalised; of l2 orthogonal to it.
    let n = (1.0 + (l1 + A).powi(2)).sqrt();
    let (v1, v2) = ((1.0 / n, (l1 + A) / n), (-(l1 + A) / n, 1.0 / n));
    let (c1, c2) = (X0 * v1.0 + Y0 * v1.1, X0 * v2.0 + Y0 * v2.1);
    let (e1, e2) = ((l1 * t).exp(), (l2 * t).exp());
    (c1 * e1 * v1.0 + c2 * e2 * v2.0, c1 * e1 * v1.1 + c2 * e2 * v2.1)
}

#[test]
fn the_coupling_error_has_the_algorithms_order() {
    let Some(fmu) = common::packed("dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    for algorithm in ["jacobi", "gauss-seidel"] {
        let file = d.path().join(format!("{algorithm}.toml"));
        std::fs::write(
            &file,
            format!(
                "[experiment]\nstop = {STOP}\nstep = 0.01\nalgorithm = \"{algorithm}\"\norder = [\"a\", \"b\"]\n\
                 [fmu.a]\npath = \"{0}\"\n[fmu.a.parameters]\nk = {A}\nx0 = {X0}\n\
                 [fmu.b]\npath = \"{0}\"\n[fmu.b.parameters]\nk = {B}\nx0 = {Y0}\n\
                 [connections]\n\"a.x\" = \"b.u\"\n\"b.x\" = \"a.u\"\n[record]\nvariables = [\"a.x\", \"b.x\"]\n",
                fmu.display()
            ),
        )
        .unwrap();
        let study = Study::load(&file).unwrap_or_else(|e| panic!("{e}"));
        let out = d.path().join(algorithm);
        let opts = StudyOptions { out: Some(out.clone()), ..Default::default() };
        let steps = [0.02, 0.01, 0.005, 0.0025, 0.00125];
        let c = converge(&study, &steps, &opts, Tolerance { rtol: 0.0, atol: 0.0 })
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(c.table.is_file() && out.join("step-0.0025/results.csv").is_file());
        let (ex, ey) = exact(STOP);
        for (name, truth) in [("final:a.x", ex), ("final:b.x", ey)] {
            let rows: Vec<_> = c.rows.iter().filter(|r| r.output == name).collect();
            assert_eq!(rows.len(), steps.len(), "{name}");
            for r in &rows[..3] {
                let p = r.order.unwrap_or_else(|| panic!("{algorithm} {name}: no order at {}", r.step));
                assert!((p - 1.0).abs() < 0.1, "{algorithm} {name}: order {p} at step {}", r.step);
                assert_eq!(r.verdict, "not converged", "exact values, no tolerance");
            }
            assert_eq!(rows.last().unwrap().verdict, "reference");
            // Against the exact solution: first order, independently of the table's own order.
            let err: Vec<f64> = rows.iter().map(|r| (r.estimate.value - truth).abs()).collect();
            for w in err.windows(2) {
                let ratio = w[0] / w[1];
                assert!((ratio - 2.0).abs() < 0.15, "{algorithm} {name}: error ratio {ratio} ({err:?})");
            }
        }
        let text = std::fs::read_to_string(&c.table).unwrap();
        assert!(
            text.starts_with("point,output,statistic,step,value,lo,hi,diff,diff_lo,diff_hi,verdict,order\n")
        );
    }
}

#[test]
fn fewer_than_two_steps_or_a_bad_one_are_refused() {
    let Some(fmu) = common::packed("dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("s.toml");
    std::fs::write(
        &file,
        format!("[experiment]\nstop = 1.0\nstep = 0.01\n[fmu.a]\npath = \"{}\"\n", fmu.display()),
    )
    .unwrap();
    let study = Study::load(&file).unwrap();
    let opts = StudyOptions { out: Some(d.path().join("o")), ..Default::default() };
    for steps in [&[0.01][..], &[0.01, 0.01], &[0.01, -1.0], &[0.01, 2.0]] {
        let e = converge(&study, steps, &opts, Tolerance::default()).err().expect("refused").to_string();
        assert!(e.contains("--steps"), "{steps:?}: {e}");
    }
}

/// `experiment.step` and `experiment.algorithm` swept like any variable: each case runs at its
/// own step (1/h steps), and a value that is not a step is refused with its file and line.
#[test]
fn the_step_and_the_algorithm_can_be_swept() {
    let Some(fmu) = common::packed("dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    let study = |values: &str| {
        let file = d.path().join("s.toml");
        std::fs::write(
            &file,
            format!(
                "[experiment]\nstop = 1.0\nstep = 0.01\norder = [\"a\", \"b\"]\n[fmu.a]\npath = \"{0}\"\n\
                 [fmu.b]\npath = \"{0}\"\n[fmu.b.parameters]\nx0 = 0.0\n\
                 [connections]\n\"a.x\" = \"b.u\"\n\"b.x\" = \"a.u\"\n[record]\nvariables = [\"a.x\"]\n\
                 [sweep.values]\n{values}\n",
                fmu.display()
            ),
        )
        .unwrap();
        Study::load(&file)
    };
    let s = study(
        "\"experiment.step\" = [0.05, 0.02]\n\"experiment.algorithm\" = [\"jacobi\", \"gauss-seidel\"]",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let opts = StudyOptions { out: Some(d.path().join("o")), ..Default::default() };
    let o = master::sweep::run_study(&s, &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(o.failed(), 0);
    let final_x = |c: &master::sweep::CaseResult| {
        c.outcomes.iter().find(|o| o.0 == "final:a.x").map(|o| format!("{:?}", o.1)).unwrap()
    };
    let mut runs: Vec<(u64, String, String)> = o
        .cases
        .iter()
        .map(|c| {
            (c.report.steps, c.case.values.iter().map(|v| v.value.value.to_string()).collect(), final_x(c))
        })
        .collect();
    runs.sort();
    assert_eq!(runs.iter().map(|r| r.0).collect::<Vec<_>>(), [20, 20, 50, 50], "{runs:?}");
    // At one step, Gauss-Seidel (a before b) and Jacobi give different values.
    assert!(runs[0].2 != runs[1].2 && runs[2].2 != runs[3].2, "{runs:?}");
    for bad in [
        "\"experiment.step\" = [0.01, -0.5]",
        "\"experiment.step\" = [2.0]",
        "\"experiment.algorithm\" = [\"ecco\"]",
    ] {
        let mut s = study(bad).unwrap_or_else(|e| panic!("{e}"));
        let mds = s.model_descriptions().unwrap();
        let e = s.check_sweep(&mds).err().unwrap_or_else(|| panic!("{bad} accepted")).to_string();
        assert!(e.contains("s.toml:17:") && e.contains("experiment."), "{bad}: {e}");
    }
}

//! The commands on one FMU without a study file: `cosim run-single` and `cosim test`.

use super::fail;
use super::flags::{RunSingleArgs, Span};
use master::instance::trace::Trace;
use master::model_description::readable;
use master::study::Study;
use master::system::{RunOptions, RunStatus};
use std::path::PathBuf;

/// `cosim run-single`: one FMU, no study file; the CSV and summary.json of a study's run.
pub fn run_single(args: RunSingleArgs) -> u8 {
    let RunSingleArgs {
        fmu,
        span: Span { start, stop, step, .. },
        tolerance,
        set,
        input,
        record,
        every,
        out,
        fmu_logging,
        trace,
    } = args;
    let single =
        master::study::Single { fmu, start, stop, step, tolerance, set, inputs: input, record, every, out };
    trace.around(|t| simulate_single(&single, fmu_logging, t))
}

/// [`run_single`] once the trace (if any) is open.
fn simulate_single(single: &master::study::Single, fmu_logging: bool, trace: Option<&Trace>) -> u8 {
    if let Err(e) = std::fs::File::open(&single.fmu) {
        eprintln!("error: {}: cannot read the FMU: {e}", single.fmu.display());
        return 2;
    }
    let study = match Study::single(single) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    let spec = match study.model_descriptions().and_then(|mds| study.spec(&mds, &[])) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    let csv = study.output_dir.join("results.csv");
    let opts = RunOptions { logging_on: fmu_logging, trace: trace.cloned(), ..RunOptions::default() };
    let report = match master::system::simulate(&spec, &opts, Some(&csv), &mut |_| {}) {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    let summary = master::summary::Summary::new(&study.name, "base", &[], &spec, &report, Some(&csv));
    if let Err(e) = summary.write(&study.output_dir.join("summary.json")) {
        return fail(&e);
    }
    let what = match &report.status {
        RunStatus::Completed => "completed".to_string(),
        RunStatus::Terminated { instance } => {
            format!("ended early by `{instance}` (fmi2Terminated, fmi3 terminateSimulation)")
        }
        other => other.label().to_uppercase(),
    };
    println!(
        "{}: {what} at t = {} after {} steps in {:.3} s -> {}",
        study.name,
        readable(report.end_time),
        report.steps,
        report.wall_time.as_secs_f64(),
        csv.display()
    );
    match &report.status {
        RunStatus::Failed(e) => {
            eprintln!("error: {e}");
            1
        }
        s if s.is_ok() => 0,
        _ => 1,
    }
}

/// `cosim test`.
pub fn test(fmu: PathBuf, cases: PathBuf, trace: Option<&Trace>) -> u8 {
    let reports = match master::harness::run_cases(&fmu, &cases, trace) {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    let (mut passed, mut failed, mut errors) = (0, 0, 0);
    for r in &reports {
        if let Some(e) = &r.error {
            errors += 1;
            println!("ERROR {}: {e}", r.name);
        } else if r.failures.is_empty() {
            passed += 1;
            println!("ok    {} ({} checks)", r.name, r.checked);
        } else {
            failed += 1;
            println!("FAIL  {} ({} of {} checks failed)", r.name, r.failed.max(r.failures.len()), r.checked);
        }
        // One line per expectation that failed, at its worst point.
        for f in &r.failures {
            println!("      {f}");
        }
    }
    println!("{passed} passed, {} failed", failed + errors);
    if errors > 0 {
        1
    } else if failed > 0 {
        3
    } else {
        0
    }
}

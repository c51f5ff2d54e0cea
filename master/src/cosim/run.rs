//! `cosim run`, `converge`, `merge` and `run-case`: a study's cases, in this process or each
//! in a child.

use super::fail;
use master::cli_args::{RunArgs, RunCaseArgs, RunFlags};
use master::instance::trace::{Trace, TraceArgs};
use master::study::Study;
use master::sweep::{run_study, StudyOutcome};
use master::system::RunStatus;
use std::path::PathBuf;

/// `cosim run`. The flags and the study are checked before the trace opens: a usage error
/// exits 2 and leaves an earlier trace file as it was.
pub fn run(study: PathBuf, args: &RunArgs, trace: &TraceArgs) -> u8 {
    let flags = match args.flags() {
        Ok(f) => f,
        Err(e) => return fail(&e),
    };
    match master::load::user_study(&study) {
        Ok(s) => trace.around(|t| run_loaded(s, flags, t)),
        Err(e) => fail(&e),
    }
}

/// `cosim run-case`: the child of `run --isolate`, which has no observers.
pub fn run_case(args: &RunCaseArgs) -> u8 {
    match args.run(&|_, _| Ok(None)) {
        Ok(()) => 0,
        Err(e) => fail(&e),
    }
}

/// `cosim converge`: the study at each step, and convergence.csv.
pub fn converge(study: PathBuf, steps: Vec<f64>, tol: master::converge::Tolerance, f: RunFlags) -> u8 {
    let study = match master::load::user_study(&study) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    let (opts, _) = match f.study_options() {
        Ok(o) => o,
        Err(e) => return fail(&e),
    };
    match master::converge::converge(&study, &steps, &opts, tol) {
        Ok(c) => {
            for (h, o) in &c.runs {
                println!(
                    "step {}: {} cases -> {}",
                    master::converge::number(*h),
                    o.ran + o.resumed,
                    o.out_dir.display()
                );
            }
            for line in master::converge::summary(&c.rows) {
                println!("{line}");
            }
            println!("convergence table: {}", c.table.display());
            0
        }
        Err(e) => fail(&e),
    }
}

/// [`run`] of a study already loaded (from a file, or from an SSP with `run-ssp`'s options),
/// its FMI calls into `trace` if given.
pub fn run_loaded(study: Study, f: RunFlags, trace: Option<&Trace>) -> u8 {
    let (mut opts, signals) = match f.study_options() {
        Ok(o) => o,
        Err(e) => return fail(&e),
    };
    opts.run.trace = trace.cloned();
    let outcome = match run_study(&study, &opts) {
        Ok(o) => o,
        Err(e) => return fail(&e),
    };
    print_outcome(&study, &outcome);
    if let Some((name, code)) = signals.caught() {
        eprintln!(
            "interrupted by {name}: {} cases finished, {} left `interrupted` in {}; run again with --resume to finish",
            outcome.finished,
            outcome.interrupted,
            outcome.out_dir.display()
        );
        return code;
    }
    if outcome.failed() > 0 {
        eprintln!("{} of {} runs failed", outcome.failed(), outcome.ran);
        1
    } else {
        0
    }
}

/// A line per case (only the failures of a long sweep), and the files written.
fn print_outcome(study: &Study, outcome: &StudyOutcome) {
    // A long sweep prints its failures and a count, not a line per case.
    let many = outcome.ran > 20;
    for c in &outcome.cases {
        let r = &c.report;
        if many && r.status.is_ok() {
            continue;
        }
        let what = match &r.status {
            RunStatus::Completed => "completed".to_string(),
            RunStatus::Terminated { instance } => {
                format!("ended early by `{instance}` (fmi2Terminated, fmi3 terminateSimulation)")
            }
            RunStatus::Failed(_) => "FAILED".to_string(),
            RunStatus::Interrupted => "interrupted".to_string(),
            s @ RunStatus::Crashed { .. } => format!("CRASHED ({})", s.crash_text().unwrap_or_default()),
        };
        println!(
            "{}{}: {what} at t = {} after {} steps in {:.3} s{}",
            if study.sweep.is_some() { format!("case {} ", c.index) } else { String::new() },
            c.name(),
            r.end_time,
            r.steps,
            r.wall_time.as_secs_f64(),
            c.csv.as_ref().map_or(String::new(), |p| format!(" -> {}", p.display()))
        );
        if let RunStatus::Failed(e) = &r.status {
            eprintln!("error: {e}");
        }
    }
    if many {
        println!("{} cases run, {} failed", outcome.ran, outcome.failed());
    }
    if let Some(t) = &outcome.table {
        println!("sweep table: {}", t.display());
    }
    for (what, p) in [("statistics", &outcome.statistics), ("sensitivity", &outcome.sensitivity)] {
        if let Some(p) = p {
            println!("{what}: {}", p.display());
        }
    }
    if outcome.resumed > 0 {
        println!("{} cases kept from the earlier run (--resume)", outcome.resumed);
    }
}

/// `cosim merge`.
pub fn merge(dirs: Vec<PathBuf>) -> u8 {
    match master::merge::merge(&dirs) {
        Ok(m) => {
            println!("{} cases merged: {}", m.cases, m.table.display());
            for p in [&m.statistics, &m.sensitivity].into_iter().flatten() {
                println!("{}", p.display());
            }
            if !m.failed.is_empty() {
                let shown: Vec<String> = m.failed.iter().take(20).map(|k| k.to_string()).collect();
                eprintln!("warning: {} cases failed or crashed: {}", m.failed.len(), shown.join(", "));
            }
            0
        }
        Err(e) => fail(&e),
    }
}

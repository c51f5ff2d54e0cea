//! `--isolate`: each case of a sweep in a child process of the same `cosim` binary
//! (`cosim run-case`), so that an FMU that aborts or segfaults fails only its case (status
//! `crashed`, with the signal, the last time the child reported and what it said on stderr).
//!
//! The child builds case k from the same study file (the cases are a pure function of the
//! file and the index), writes the case's files as an in-process run would, and prints its
//! progress (`progress T`) and at the end its table row (`row [..]`, JSON) on stdout.

use crate::case_result::CaseResult;
use crate::error::{Error, Result};
use crate::study::{Case, Study};
use crate::sweep_table::{parse_outcome, Header, FIXED};
use crate::system::{RunOptions, RunReport, RunStatus};
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// How long a child asked to stop (SIGTERM) may take before it is killed (SIGKILL): it stops
/// at its next communication point, which a healthy FMU reaches in far less.
pub(crate) const GRACE: Duration = Duration::from_secs(5);

/// How much of a child's stderr is kept: its last 64 KiB (the messages before a crash), so a
/// chatty FMU cannot fill the parent's memory.
const STDERR_KEPT: usize = 64 << 10;

/// The last [`STDERR_KEPT`] bytes of `r`, read to its end.
fn tail_of(mut r: impl Read) -> String {
    let (mut kept, mut buf) = (Vec::new(), [0u8; 8192]);
    while let Ok(n) = r.read(&mut buf) {
        if n == 0 {
            break;
        }
        kept.extend_from_slice(&buf[..n]);
        if kept.len() > 2 * STDERR_KEPT {
            kept.drain(..kept.len() - STDERR_KEPT);
        }
    }
    if kept.len() > STDERR_KEPT {
        kept.drain(..kept.len() - STDERR_KEPT);
    }
    String::from_utf8_lossy(&kept).into_owned()
}

/// The parent's side: runs case `k` in a child and reads back its result.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_in_child(
    exe: &Path,
    study: &Study,
    k: usize,
    case: Case,
    out_dir: &Path,
    files: Option<(PathBuf, PathBuf)>,
    header: &Header,
    run: &RunOptions,
) -> Result<CaseResult> {
    let wall = Instant::now();
    let mut cmd = Command::new(exe);
    cmd.arg("run-case").arg(&study.file).args(["--index", &k.to_string()]).arg("--out").arg(out_dir);
    if run.logging_on {
        cmd.arg("--fmu-logging");
    }
    if let Some(t) = &run.trace {
        cmd.env(crate::instance::trace::PARENT_ENV, t.child_env());
    }
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| Error::io(format!("starting {} run-case", exe.display()), e))?;
    let (stdout, mut stderr) = (child.stdout.take().expect("piped"), child.stderr.take().expect("piped"));
    let trace = run.trace.clone();
    let reader = std::thread::spawn(move || {
        let (mut last_t, mut row) = (None, None);
        for line in BufReader::new(stdout).lines().map_while(std::result::Result::ok) {
            if let Some(l) = line.strip_prefix(crate::instance::trace::CHILD_LINE) {
                if let Some(t) = &trace {
                    t.child_line(l);
                }
            } else if let Some(t) = line.strip_prefix("progress ") {
                last_t = t.trim().parse::<f64>().ok();
            } else if let Some(r) = line.strip_prefix("row ") {
                row = serde_json::from_str::<Vec<String>>(r).ok();
            }
        }
        (last_t, row)
    });
    let err_reader = std::thread::spawn(move || tail_of(&mut stderr));
    // When the child was asked to stop (SIGTERM), and whether for its time limit.
    let (mut signalled, mut timed_out): (Option<Instant>, bool) = (None, false);
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break s,
            Ok(None) => {}
            Err(e) => return Err(Error::io("waiting for a case's process", e)),
        }
        // The parent was asked to stop, or the case ran out of time: so is the child (it stops
        // at its next step); one that does not within GRACE is killed, never left behind.
        let cancelled = run.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed));
        let late = run.case_timeout.is_some_and(|t| wall.elapsed() > t);
        match signalled {
            None if cancelled || late => {
                timed_out = late && !cancelled;
                // SAFETY: a signal to our own child, whose pid we hold until it is reaped.
                unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
                signalled = Some(Instant::now());
            }
            Some(at) if at.elapsed() > GRACE => {
                let _ = child.kill();
            }
            _ => {}
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let (last_t, row) = reader.join().unwrap_or((None, None));
    let stderr = err_reader.join().unwrap_or_default();
    if run.logging_on {
        // What the FMUs logged in the child, as a run in process would have shown it.
        for line in stderr.lines() {
            eprintln!("case {k}: {line}");
        }
    }
    let mut report = RunReport {
        status: RunStatus::Completed,
        end_time: last_t.unwrap_or(study.experiment.start),
        steps: 0,
        rows: 0,
        wall_time: wall.elapsed(),
        final_values: Vec::new(),
        columns: Vec::new(),
        coupling: None,
    };
    let mut outcomes = Vec::new();
    if timed_out {
        let limit = run.case_timeout.unwrap_or_default().as_secs_f64();
        report.status = RunStatus::Failed(Error::Usage(format!(
            "case {k} ({}) exceeded --case-timeout {limit} s near t = {}: its process was stopped",
            case.name, report.end_time
        )));
        log::warn!("case {k} ({}) exceeded --case-timeout {limit} s: stopped", case.name);
        let (csv, summary) = match files {
            Some((c, j)) if c.exists() => (Some(c), Some(j)),
            _ => (None, None),
        };
        return Ok(CaseResult { index: k, case, csv, summary, report, outcomes });
    }
    match row {
        Some(row) if row.len() == header.row().len() => {
            let first = FIXED.len() + header.values.len();
            report.status = match row[2].as_str() {
                "completed" => RunStatus::Completed,
                "terminated" => RunStatus::Terminated { instance: String::new() },
                "interrupted" => RunStatus::Interrupted,
                _ => RunStatus::Failed(Error::Usage(row[row.len() - 1].clone())),
            };
            report.end_time = row[3].parse().unwrap_or(report.end_time);
            report.steps = row[4].parse().unwrap_or(0);
            for (name, cell) in header.outcomes.iter().zip(&row[first..]) {
                if let Some(o) = parse_outcome(cell) {
                    outcomes.push((name.clone(), o));
                }
            }
        }
        _ => {
            use std::os::unix::process::ExitStatusExt;
            // The crash handler's line names the FMU call; any other last line is only quoted as
            // what the child wrote last, not as the cause.
            let lines = || stderr.lines().rev().map(str::trim).filter(|l| !l.is_empty());
            let said = match lines().find(|l| l.starts_with(crate::crash::PREFIX)) {
                Some(l) => l.to_string(),
                None => {
                    lines().next().map(|l| format!("its last line on stderr was: {l}")).unwrap_or_default()
                }
            };
            report.status = RunStatus::Crashed { signal: status.signal(), code: status.code(), said };
            log::warn!(
                "case {k} ({}) near t = {}: {}",
                case.name,
                report.end_time,
                report.status.crash_text().unwrap_or_default()
            );
        }
    }
    let (csv, summary) = match files {
        Some((c, j)) if c.exists() => (Some(c), Some(j)),
        _ => (None, None),
    };
    Ok(CaseResult { index: k, case, csv, summary, report, outcomes })
}

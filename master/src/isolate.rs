//! `--isolate`: each case of a sweep in a child process of the same binary (`cosim run-case`,
//! `pinstudy run-case`: `cli_args::RunCaseArgs`), so that an FMU that aborts or segfaults fails
//! only its case (status `crashed`, with the signal, the last time the child reported and what
//! it said on stderr).
//!
//! The child builds case k from the same study file (the cases are a pure function of the
//! file and the index), writes the case's files as an in-process run would, and prints its
//! progress (`progress T`) and at the end its count of recorded rows (`rows N`) and its table
//! row (`row [..]`, JSON) on stdout.

use crate::case_result::CaseResult;
use crate::error::{Error, Result};
use crate::statistics::Outcome;
use crate::study::{Case, Study};
use crate::sweep_table::{parse_outcome, Header, FIXED};
use crate::system::{RunOptions, RunReport, RunStatus};
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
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
    let mut child = spawn(exe, study, k, out_dir, run)?;
    let (stdout, mut stderr) = (child.stdout.take().expect("piped"), child.stderr.take().expect("piped"));
    let trace = run.trace.clone();
    let reader = std::thread::spawn(move || Said::read(stdout, trace));
    let err_reader = std::thread::spawn(move || tail_of(&mut stderr));
    let (status, timed_out) = wait(&mut child, run, wall)?;
    let said = reader.join().unwrap_or_default();
    let stderr = err_reader.join().unwrap_or_default();
    if run.logging_on {
        // What the FMUs logged in the child, as a run in process would have shown it.
        for line in stderr.lines() {
            eprintln!("case {k}: {line}");
        }
    }
    let mut report = RunReport {
        status: RunStatus::Completed,
        end_time: said.last_t.unwrap_or(study.experiment.start),
        steps: 0,
        rows: said.rows,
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
    } else {
        match said.row {
            Some(row) if row.len() == header.row().len() => {
                outcomes = read_row(&row, header, &mut report);
            }
            _ => {
                report.status = crashed(status, &stderr);
                log::warn!(
                    "case {k} ({}) near t = {}: {}",
                    case.name,
                    report.end_time,
                    report.status.crash_text().unwrap_or_default()
                );
            }
        }
    }
    let (csv, summary) = match files {
        Some((c, j)) if c.exists() => (Some(c), Some(j)),
        _ => (None, None),
    };
    Ok(CaseResult { index: k, case, csv, summary, report, outcomes })
}

/// `EXE run-case STUDY --index K --out DIR`, its stdout and stderr piped to the parent.
fn spawn(exe: &Path, study: &Study, k: usize, out_dir: &Path, run: &RunOptions) -> Result<Child> {
    let mut cmd = Command::new(exe);
    cmd.arg("run-case").arg(&study.file).args(["--index", &k.to_string()]).arg("--out").arg(out_dir);
    if run.logging_on {
        // The parent's log level too: an FMU's OK-level messages are `debug` lines, which a
        // child at the default level would drop before they reach the parent.
        cmd.arg("--fmu-logging").args(log_flags());
    }
    if let Some(t) = &run.trace {
        cmd.env(crate::instance::trace::PARENT_ENV, t.child_env());
    }
    cmd.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| Error::io(format!("starting {} run-case", exe.display()), e))
}

/// What a child printed on stdout: its last `progress T`, `rows N` and `row [..]`.
#[derive(Default)]
struct Said {
    last_t: Option<f64>,
    rows: u64,
    row: Option<Vec<String>>,
}

impl Said {
    /// Reads the child's stdout to its end; its FMI trace lines go on into the parent's `trace`.
    fn read(stdout: impl Read, trace: Option<crate::instance::trace::Trace>) -> Said {
        let mut said = Said::default();
        for line in BufReader::new(stdout).lines().map_while(std::result::Result::ok) {
            if let Some(l) = line.strip_prefix(crate::instance::trace::CHILD_LINE) {
                if let Some(t) = &trace {
                    t.child_line(l);
                }
            } else if let Some(t) = line.strip_prefix("progress ") {
                said.last_t = t.trim().parse::<f64>().ok();
            } else if let Some(n) = line.strip_prefix("rows ") {
                said.rows = n.trim().parse::<u64>().unwrap_or(0);
            } else if let Some(r) = line.strip_prefix("row ") {
                said.row = serde_json::from_str::<Vec<String>>(r).ok();
            }
        }
        said
    }
}

/// Waits for the child; stops it (SIGTERM, then SIGKILL after [`GRACE`]) when the parent is
/// cancelled or the case outlives `--case-timeout`. Also says whether it ran out of time.
fn wait(child: &mut Child, run: &RunOptions, wall: Instant) -> Result<(ExitStatus, bool)> {
    // When the child was asked to stop (SIGTERM), and whether for its time limit.
    let (mut signalled, mut timed_out): (Option<Instant>, bool) = (None, false);
    loop {
        match child.try_wait() {
            Ok(Some(s)) => return Ok((s, timed_out)),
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
    }
}

/// The status, end time and steps of the child's table row into `report`; its outcomes.
fn read_row(row: &[String], header: &Header, report: &mut RunReport) -> Vec<(String, Outcome)> {
    let first = FIXED.len() + header.values.len();
    report.status = match row[2].as_str() {
        "completed" => RunStatus::Completed,
        "terminated" => RunStatus::Terminated { instance: String::new() },
        "interrupted" => RunStatus::Interrupted,
        _ => RunStatus::Failed(Error::Usage(row[row.len() - 1].clone())),
    };
    report.end_time = row[3].parse().unwrap_or(report.end_time);
    report.steps = row[4].parse().unwrap_or(0);
    header
        .outcomes
        .iter()
        .zip(&row[first..])
        .filter_map(|(name, cell)| Some((name.clone(), parse_outcome(cell)?)))
        .collect()
}

/// The status of a child that printed no row: it died.
fn crashed(status: ExitStatus, stderr: &str) -> RunStatus {
    use std::os::unix::process::ExitStatusExt;
    // The crash handler's line names the FMU call; any other last line is only quoted as
    // what the child wrote last, not as the cause.
    let lines = || stderr.lines().rev().map(str::trim).filter(|l| !l.is_empty());
    let said = match lines().find(|l| l.starts_with(crate::crash::PREFIX)) {
        Some(l) => l.to_string(),
        None => lines().next().map(|l| format!("its last line on stderr was: {l}")).unwrap_or_default(),
    };
    RunStatus::Crashed { signal: status.signal(), code: status.code(), said }
}

/// The flags that give a child process (`run-case`) the log level of this one.
fn log_flags() -> &'static [&'static str] {
    match log::max_level() {
        log::LevelFilter::Trace => &["-vv"],
        log::LevelFilter::Debug | log::LevelFilter::Info => &["-v"],
        log::LevelFilter::Error => &["-q"],
        log::LevelFilter::Warn | log::LevelFilter::Off => &[],
    }
}

//! Running a study: one run, or every case of a sweep, in parallel (`--jobs`), one set of FMU
//! instances per case, optionally only one shard of the cases (`--shard I/N`).
//!
//! Each case's numbers depend only on the case: instances are never shared between cases and
//! the sweep table is written in case order after all cases ran, so the results are the same
//! whatever `--jobs` is.

use crate::archive::UnpackCache;
use crate::error::{Error, Result};
use crate::recorder::format_f64;
use crate::study::{Case, Study};
use crate::summary::Summary;
use crate::system::{simulate, KeptFmus, RunOptions, RunReport, RunStatus, SystemSpec};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// `--shard I/N`: this machine runs the cases whose 0-based index `k` has `k % N == I - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Shard, String> {
        let (a, b) = s.split_once('/').ok_or_else(|| format!("shard `{s}` must be I/N, e.g. 2/8"))?;
        let index: usize = a.trim().parse().map_err(|_| format!("shard `{s}`: `{a}` is not a number"))?;
        let count: usize = b.trim().parse().map_err(|_| format!("shard `{s}`: `{b}` is not a number"))?;
        if count == 0 || index == 0 || index > count {
            return Err(format!("shard `{s}`: need 1 <= I <= N"));
        }
        Ok(Shard { index, count })
    }
}

#[derive(Debug, Clone)]
pub struct StudyOptions {
    pub jobs: usize,
    pub shard: Option<Shard>,
    /// Overrides the study's output folder.
    pub out: Option<PathBuf>,
    pub run: RunOptions,
    /// Show a progress bar on stderr (when it is a terminal) for runs longer than ~1 s.
    pub progress: bool,
}

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions { jobs: 1, shard: None, out: None, run: RunOptions::default(), progress: false }
    }
}

/// One case's result.
#[derive(Debug)]
pub struct CaseResult {
    pub index: usize,
    pub name: String,
    pub csv: PathBuf,
    pub summary: PathBuf,
    pub report: RunReport,
}

#[derive(Debug)]
pub struct StudyOutcome {
    pub out_dir: PathBuf,
    pub cases: Vec<CaseResult>,
    /// The one-row-per-case table (sweeps only).
    pub table: Option<PathBuf>,
}

impl StudyOutcome {
    pub fn failed(&self) -> usize {
        self.cases.iter().filter(|c| !c.report.status.is_ok()).count()
    }
}

/// A progress bar that stays hidden for the first second (short runs print nothing).
struct LazyBar {
    bar: ProgressBar,
    started: Instant,
    shown: std::sync::atomic::AtomicBool,
    enabled: bool,
}

impl LazyBar {
    fn new(len: u64, enabled: bool, template: &str) -> LazyBar {
        let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style);
        }
        LazyBar { bar, started: Instant::now(), shown: false.into(), enabled }
    }

    fn set(&self, pos: u64) {
        if !self.enabled {
            return;
        }
        if !self.shown.load(Ordering::Relaxed) && self.started.elapsed() > Duration::from_secs(1) {
            self.shown.store(true, Ordering::Relaxed);
            // stderr() draws nothing when stderr is not a terminal.
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        self.bar.set_position(pos);
    }

    fn finish(&self) {
        if self.shown.load(Ordering::Relaxed) {
            self.bar.finish_and_clear();
        }
    }
}

fn case_values(case: &Case) -> Vec<(String, String)> {
    case.values.iter().map(|a| (a.name.value.clone(), a.value.value.to_string())).collect()
}

/// Checks every case, then runs this shard's cases and writes their CSVs and summaries.
pub fn run_study(study: &Study, opts: &StudyOptions) -> Result<StudyOutcome> {
    let mds = study.model_descriptions()?;
    let cases = study.cases();
    // Every case is checked before anything runs: a bad value in case 900 fails in a second.
    let specs: Vec<SystemSpec> = cases.iter().map(|c| study.spec(&mds, &c.values)).collect::<Result<_>>()?;
    let out_dir = opts.out.clone().unwrap_or_else(|| study.output_dir.clone());
    std::fs::create_dir_all(&out_dir).map_err(|e| Error::io(format!("creating {}", out_dir.display()), e))?;
    let is_sweep = study.sweep.is_some();
    let mine: Vec<usize> =
        (0..cases.len()).filter(|k| opts.shard.is_none_or(|s| k % s.count == s.index - 1)).collect();
    if is_sweep {
        std::fs::create_dir_all(out_dir.join("cases"))
            .map_err(|e| Error::io(format!("creating {}", out_dir.join("cases").display()), e))?;
    }
    let paths = |k: usize| -> (PathBuf, PathBuf) {
        if is_sweep {
            let d = out_dir.join("cases");
            (d.join(format!("{k:04}.csv")), d.join(format!("{k:04}.json")))
        } else {
            (out_dir.join("results.csv"), out_dir.join("summary.json"))
        }
    };

    // Each case gets its own copy of the FMUs, inflated once for the whole sweep.
    let run = if is_sweep && opts.run.unpacked.is_none() {
        RunOptions { unpacked: Some(Arc::new(UnpackCache::new()?)), ..opts.run.clone() }
    } else {
        opts.run.clone()
    };
    let run_one = |k: usize, run: &RunOptions, progress: &mut dyn FnMut(f64)| -> Result<CaseResult> {
        let (csv, json) = paths(k);
        let report = simulate(&specs[k], run, Some(&csv), progress)?;
        let summary = Summary::new(
            &study.name,
            &cases[k].name,
            &case_values(&cases[k]),
            &specs[k],
            &report,
            Some(&csv),
        );
        summary.write(&json)?;
        Ok(CaseResult { index: k, name: cases[k].name.clone(), csv, summary: json, report })
    };

    let mut results: Vec<CaseResult> = Vec::with_capacity(mine.len());
    if !is_sweep {
        let spec = &specs[0];
        let span = spec.stop - spec.start;
        let bar = LazyBar::new(1000, opts.progress, "{elapsed_precise} [{bar:40}] {percent}% t = {msg}");
        let mut cb = |t: f64| {
            bar.set((((t - spec.start) / span) * 1000.0).clamp(0.0, 1000.0) as u64);
            bar.bar.set_message(format!("{t:.4}"));
        };
        results.push(run_one(0, &run, &mut cb)?);
        bar.finish();
    } else {
        let bar =
            LazyBar::new(mine.len() as u64, opts.progress, "{elapsed_precise} [{bar:40}] {pos}/{len} cases");
        let next = AtomicUsize::new(0);
        let done = AtomicUsize::new(0);
        let slots: Mutex<Vec<Option<Result<CaseResult>>>> =
            Mutex::new((0..mine.len()).map(|_| None).collect());
        let jobs = opts.jobs.clamp(1, mine.len().max(1));
        let kept: Vec<Arc<KeptFmus>> =
            (0..jobs).map(|_| KeptFmus::new().map(Arc::new)).collect::<Result<_>>()?;
        std::thread::scope(|s| {
            for kept in kept {
                // Each worker keeps the FMUs it loaded for its next case.
                let run = RunOptions { kept: Some(kept), ..run.clone() };
                let (next, done, bar, slots, mine, run_one) = (&next, &done, &bar, &slots, &mine, &run_one);
                s.spawn(move || loop {
                    let j = next.fetch_add(1, Ordering::SeqCst);
                    if j >= mine.len() {
                        break;
                    }
                    let r = run_one(mine[j], &run, &mut |_| bar.set(done.load(Ordering::Relaxed) as u64));
                    let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                    bar.set(d as u64);
                    if let Ok(mut sl) = slots.lock() {
                        sl[j] = Some(r);
                    }
                });
            }
        });
        bar.finish();
        let slots = slots.into_inner().map_err(|_| Error::Usage("a sweep worker panicked".into()))?;
        for r in slots.into_iter().flatten() {
            results.push(r?);
        }
    }

    let table = if is_sweep {
        let name = match opts.shard {
            Some(s) => format!("sweep-shard-{}-of-{}.csv", s.index, s.count),
            None => "sweep.csv".to_string(),
        };
        let path = out_dir.join(name);
        write_table(&path, &cases, &results)?;
        Some(path)
    } else {
        None
    };
    Ok(StudyOutcome { out_dir, cases: results, table })
}

/// One row per case: index, name, status, end time, steps, the case's values, final values.
fn write_table(path: &Path, cases: &[Case], results: &[CaseResult]) -> Result<()> {
    let mut value_cols: Vec<String> = Vec::new();
    for c in cases {
        for a in &c.values {
            if !value_cols.contains(&a.name.value) {
                value_cols.push(a.name.value.clone());
            }
        }
    }
    let mut final_cols: Vec<String> = Vec::new();
    for r in results {
        for c in &r.report.columns {
            if !final_cols.contains(c) {
                final_cols.push(c.clone());
            }
        }
    }
    let io = |e: csv::Error| {
        Error::io(format!("writing {}", path.display()), std::io::Error::other(e.to_string()))
    };
    let mut w = csv::Writer::from_path(path).map_err(io)?;
    let mut header =
        vec!["case".to_string(), "name".into(), "status".into(), "end_time".into(), "steps".into()];
    header.extend(value_cols.iter().cloned());
    header.extend(final_cols.iter().map(|c| format!("final:{c}")));
    header.push("error".into());
    w.write_record(&header).map_err(io)?;
    let mut buf = ryu::Buffer::new();
    for r in results {
        let mut row = vec![
            r.index.to_string(),
            r.name.clone(),
            r.report.status.label().to_string(),
            format_f64(&mut buf, r.report.end_time).to_string(),
            r.report.steps.to_string(),
        ];
        for vc in &value_cols {
            row.push(
                cases[r.index]
                    .values
                    .iter()
                    .find(|a| &a.name.value == vc)
                    .map(|a| a.value.value.to_string())
                    .unwrap_or_default(),
            );
        }
        for fc in &final_cols {
            row.push(
                r.report
                    .final_values
                    .iter()
                    .find(|(n, _)| n == fc)
                    .map(|(_, v)| format_f64(&mut buf, *v).to_string())
                    .unwrap_or_default(),
            );
        }
        row.push(match &r.report.status {
            RunStatus::Failed(e) => e.to_string().replace('\n', " | "),
            _ => String::new(),
        });
        w.write_record(&row).map_err(io)?;
    }
    w.flush().map_err(|e| Error::io(format!("writing {}", path.display()), e))?;
    Ok(())
}

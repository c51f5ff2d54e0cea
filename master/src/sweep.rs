//! Running a study: one run, or every case of a sweep, in parallel (`--jobs`), one set of FMU
//! instances per case, optionally only one shard of the cases (`--shard I/N`).
//!
//! Each case's numbers depend only on the case: instances are never shared between cases and
//! the sweep table is written in case order after all cases ran, so the results are the same
//! whatever `--jobs` is.

use crate::archive::UnpackCache;
use crate::cases::Sweep;
use crate::error::{Error, Result};
use crate::model_description::VarType;
use crate::recorder::format_f64;
use crate::sampling::Design;
use crate::sensitivity;
use crate::statistics::{Ensemble, Outcome};
use crate::study::{Case, Study};
use crate::summary::Summary;
use crate::system::{simulate_observed, KeptFmus, RowObserver, RunOptions, RunReport, RunStatus};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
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

/// Makes the observer of case `k` (see [`RowObserver`]): a post-processor's hook into every
/// case of a sweep. It may return derived outcomes from [`CaseObserver::finish`], which the
/// sweep table and the statistics carry beside the final values.
pub type ObserverFactory = dyn Fn(usize, &Case) -> Box<dyn CaseObserver> + Send + Sync;

/// A [`RowObserver`] for one case that ends with named outcomes (metrics) of the case.
pub trait CaseObserver: RowObserver + Send {
    fn finish(self: Box<Self>, report: &RunReport) -> Vec<(String, Outcome)>;
}

#[derive(Clone)]
pub struct StudyOptions {
    pub jobs: usize,
    pub shard: Option<Shard>,
    /// Overrides the study's output folder.
    pub out: Option<PathBuf>,
    pub run: RunOptions,
    /// Show a progress bar on stderr (when it is a terminal) for runs longer than ~1 s.
    pub progress: bool,
    pub observer: Option<Arc<ObserverFactory>>,
}

impl std::fmt::Debug for StudyOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.debug_struct("StudyOptions")
            .field("jobs", &self.jobs)
            .field("shard", &self.shard)
            .field("out", &self.out)
            .field("progress", &self.progress)
            .field("observer", &self.observer.is_some())
            .finish()
    }
}

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions {
            jobs: 1,
            shard: None,
            out: None,
            run: RunOptions::default(),
            progress: false,
            observer: None,
        }
    }
}

/// One case's result.
#[derive(Debug)]
pub struct CaseResult {
    pub index: usize,
    pub case: Case,
    /// The case's trajectory and summary (`None` when the study keeps no trajectories).
    pub csv: Option<PathBuf>,
    pub summary: Option<PathBuf>,
    pub report: RunReport,
    /// What the observer derived from the case.
    pub outcomes: Vec<(String, Outcome)>,
}

impl CaseResult {
    pub fn name(&self) -> &str {
        &self.case.name
    }
}

#[derive(Debug)]
pub struct StudyOutcome {
    pub out_dir: PathBuf,
    /// The study as run (with its sweep's `perturb` values bound).
    pub study: Study,
    /// This shard's cases, in case order.
    pub cases: Vec<CaseResult>,
    /// The one-row-per-case table (sweeps only).
    pub table: Option<PathBuf>,
    /// `statistics.csv` (sweeps only).
    pub statistics: Option<PathBuf>,
    /// `sensitivity.csv` (Sobol' designs only).
    pub sensitivity: Option<PathBuf>,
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

/// Workers beyond this multiple of the CPUs only add threads and open files.
const JOBS_PER_CPU: usize = 4;

/// Checks the study once, then runs this shard's cases (each built from its index when a
/// worker takes it) and writes their files, the sweep table and, for ensembles, the
/// statistics and Sobol' indices.
pub fn run_study(study: &Study, opts: &StudyOptions) -> Result<StudyOutcome> {
    let mds = study.model_descriptions()?;
    let mut study = study.clone();
    // Every swept name and value is checked before anything runs: a bad value in case 900
    // fails in a second, and so does a bad name in a sweep of a million cases.
    study.check_sweep(&mds)?;
    let study = study;
    let n_cases = study.case_count();
    let out_dir = opts.out.clone().unwrap_or_else(|| study.output_dir.clone());
    std::fs::create_dir_all(&out_dir).map_err(|e| Error::io(format!("creating {}", out_dir.display()), e))?;
    let is_sweep = study.sweep.is_some();
    let keep = study.keep_trajectories || !is_sweep;
    // This shard's cases: k = I-1, I-1+N, ... (never listed, so a shard of a huge sweep is cheap).
    let (first, stride) = opts.shard.map_or((0, 1), |s| (s.index - 1, s.count));
    let mine = n_cases.saturating_sub(first).div_ceil(stride);
    let case_of = |j: usize| first + j * stride;
    if is_sweep && keep {
        std::fs::create_dir_all(out_dir.join("cases"))
            .map_err(|e| Error::io(format!("creating {}", out_dir.join("cases").display()), e))?;
    }
    let paths = |k: usize| -> Option<(PathBuf, PathBuf)> {
        if !keep {
            None
        } else if is_sweep {
            let d = out_dir.join("cases");
            Some((d.join(format!("{k:04}.csv")), d.join(format!("{k:04}.json"))))
        } else {
            Some((out_dir.join("results.csv"), out_dir.join("summary.json")))
        }
    };

    // Each case gets its own copy of the FMUs, inflated once for the whole sweep.
    let run = if is_sweep && opts.run.unpacked.is_none() {
        RunOptions { unpacked: Some(Arc::new(UnpackCache::new()?)), ..opts.run.clone() }
    } else {
        opts.run.clone()
    };
    let run_one = |k: usize, run: &RunOptions, progress: &mut dyn FnMut(f64)| -> Result<CaseResult> {
        let case = study.case(k);
        let spec = study.spec(&mds, &case.values)?;
        let files = paths(k);
        let mut observer = opts.observer.as_ref().map(|f| f(k, &case));
        let report = simulate_observed(
            &spec,
            run,
            files.as_ref().map(|f| f.0.as_path()),
            progress,
            observer.as_mut().map(|o| o.as_mut() as &mut dyn RowObserver),
        )?;
        if let Some((csv, json)) = &files {
            Summary::new(&study.name, &case.name, &case_values(&case), &spec, &report, Some(csv))
                .write(json)?;
        }
        let mut outcomes: Vec<(String, Outcome)> = spec
            .record
            .iter()
            .zip(&report.final_values)
            .filter(|_| report.status.is_ok())
            .map(|(r, (name, v))| {
                let o = if spec.var(*r).ty == VarType::Boolean {
                    Outcome::Event(*v != 0.0)
                } else {
                    Outcome::Value(*v)
                };
                (format!("final:{name}"), o)
            })
            .collect();
        if let Some(o) = observer {
            outcomes.extend(o.finish(&report));
        }
        let (csv, summary) = files.map_or((None, None), |(c, j)| (Some(c), Some(j)));
        Ok(CaseResult { index: k, case, csv, summary, report, outcomes })
    };

    let mut collector = Collector::new(&study, &out_dir, opts.shard)?;
    let mut results: Vec<CaseResult> = Vec::with_capacity(mine.min(1 << 16));
    if !is_sweep {
        let spec = study.spec(&mds, &[])?;
        let span = spec.stop - spec.start;
        let bar = LazyBar::new(1000, opts.progress, "{elapsed_precise} [{bar:40}] {percent}% t = {msg}");
        let mut cb = |t: f64| {
            bar.set((((t - spec.start) / span) * 1000.0).clamp(0.0, 1000.0) as u64);
            bar.bar.set_message(format!("{t:.4}"));
        };
        results.push(run_one(0, &run, &mut cb)?);
        bar.finish();
    } else {
        let bar = LazyBar::new(
            mine as u64,
            opts.progress,
            "{elapsed_precise} [{bar:40}] {pos}/{len} cases ({per_sec}, ETA {eta})",
        );
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let jobs = opts.jobs.clamp(1, mine.max(1)).min(JOBS_PER_CPU * cpus);
        if jobs < opts.jobs && opts.jobs > JOBS_PER_CPU * cpus {
            log::warn!("--jobs {} capped at {jobs} ({JOBS_PER_CPU} per CPU, {cpus} CPUs)", opts.jobs);
        }
        let next = AtomicUsize::new(0);
        let done = AtomicUsize::new(0);
        let kept: Vec<Arc<KeptFmus>> =
            (0..jobs).map(|_| KeptFmus::new().map(Arc::new)).collect::<Result<_>>()?;
        let (tx, rx) = std::sync::mpsc::channel::<(usize, Result<CaseResult>)>();
        let mut first_error = None;
        std::thread::scope(|s| {
            for kept in kept {
                // Each worker keeps the FMUs it loaded for its next case.
                let run = RunOptions { kept: Some(kept), ..run.clone() };
                let (next, done, bar, run_one, tx) = (&next, &done, &bar, &run_one, tx.clone());
                s.spawn(move || loop {
                    let j = next.fetch_add(1, Ordering::SeqCst);
                    if j >= mine {
                        break;
                    }
                    let r = run_one(case_of(j), &run, &mut |_| bar.set(done.load(Ordering::Relaxed) as u64));
                    bar.set(done.fetch_add(1, Ordering::SeqCst) as u64 + 1);
                    let stop = r.is_err();
                    if tx.send((j, r)).is_err() || stop {
                        // A case that could not start (not an FMU failure) stops the sweep.
                        next.store(mine, Ordering::SeqCst);
                        break;
                    }
                });
            }
            drop(tx);
            // Results arrive in any order; the table is written in case order as it fills.
            let mut waiting: BTreeMap<usize, CaseResult> = BTreeMap::new();
            let mut want = 0usize;
            for (j, r) in rx {
                match r {
                    Ok(c) => {
                        waiting.insert(j, c);
                    }
                    Err(e) => {
                        first_error.get_or_insert(e);
                    }
                }
                while let Some(c) = waiting.remove(&want) {
                    if first_error.is_none() {
                        if let Err(e) = collector.add(&c) {
                            first_error = Some(e);
                        }
                    }
                    results.push(c);
                    want += 1;
                }
            }
        });
        bar.finish();
        if let Some(e) = first_error {
            return Err(e);
        }
    }
    let (table, statistics, sensitivity) = collector.finish()?;
    Ok(StudyOutcome { out_dir, study, cases: results, table, statistics, sensitivity })
}

/// One grid point's outputs of a Sobol' design, each with its value per run (NaN: no value).
type Outputs = BTreeMap<String, Vec<f64>>;

/// Gathers the sweep's results in case order: the rows of `sweep.csv` (written as they come),
/// the ensemble's statistics and the Sobol' design's outputs.
struct Collector {
    table: Option<(PathBuf, Option<csv::Writer<std::fs::File>>)>,
    value_columns: Vec<String>,
    outcome_columns: Vec<String>,
    sweep: Option<Sweep>,
    ensemble: Option<(Ensemble, PathBuf)>,
    /// Sobol' designs: per grid point and output, the value of every run in run order.
    sobol: Option<(Vec<Outputs>, PathBuf)>,
    buf: ryu::Buffer,
}

impl Collector {
    fn new(study: &Study, out_dir: &Path, shard: Option<Shard>) -> Result<Collector> {
        let suffix = shard.map_or(String::new(), |s| format!("-shard-{}-of-{}", s.index, s.count));
        let sweep = study.sweep.clone();
        let ensemble = sweep
            .as_ref()
            .filter(|s| s.design().is_some())
            .map(|s| (Ensemble::new(s.grid_columns()), out_dir.join(format!("statistics{suffix}.csv"))));
        // Indices need every run of a grid point: a shard alone cannot give them.
        let sobol = sweep
            .as_ref()
            .filter(|s| s.design() == Some(Design::Sobol) && shard.is_none())
            .map(|_| (Vec::new(), out_dir.join("sensitivity.csv")));
        Ok(Collector {
            table: sweep.as_ref().map(|_| (out_dir.join(format!("sweep{suffix}.csv")), None)),
            value_columns: sweep.as_ref().map(Sweep::value_columns).unwrap_or_default(),
            outcome_columns: Vec::new(),
            sweep,
            ensemble,
            sobol,
            buf: ryu::Buffer::new(),
        })
    }

    fn add(&mut self, c: &CaseResult) -> Result<()> {
        let Some(sweep) = &self.sweep else { return Ok(()) };
        let (point, grid) = sweep.grid_point(c.index);
        if let Some((e, _)) = self.ensemble.as_mut() {
            for (name, o) in &c.outcomes {
                e.add(point, &grid, name, *o);
            }
        }
        if let Some((ys, _)) = self.sobol.as_mut() {
            if ys.len() <= point {
                ys.resize_with(point + 1, BTreeMap::new);
            }
            let run = c.index % sweep.runs_per_point();
            for (name, o) in &c.outcomes {
                let y = ys[point].entry(name.clone()).or_default();
                y.resize(run, f64::NAN);
                y.push(match o {
                    Outcome::Value(v) => *v,
                    Outcome::Event(b) => f64::from(u8::from(*b)),
                });
            }
        }
        let Some((path, writer)) = self.table.as_mut() else { return Ok(()) };
        let io = |e: csv::Error| {
            Error::io(format!("writing {}", path.display()), std::io::Error::other(e.to_string()))
        };
        if writer.is_none() {
            // The first case's outcomes name the columns (a failed first case has none: then
            // the final values of later cases go unreported rather than misaligned).
            self.outcome_columns = c.outcomes.iter().map(|(n, _)| n.clone()).collect();
            let mut w = csv::Writer::from_path(&*path).map_err(io)?;
            let mut header =
                vec!["case".to_string(), "name".into(), "status".into(), "end_time".into(), "steps".into()];
            header.extend(self.value_columns.iter().cloned());
            header.extend(self.outcome_columns.iter().cloned());
            header.push("error".into());
            w.write_record(&header).map_err(io)?;
            *writer = Some(w);
        }
        let w = writer.as_mut().expect("created above");
        let buf = &mut self.buf;
        let mut row = vec![
            c.index.to_string(),
            c.case.name.clone(),
            c.report.status.label().to_string(),
            format_f64(buf, c.report.end_time).to_string(),
            c.report.steps.to_string(),
        ];
        for vc in &self.value_columns {
            row.push(
                c.case
                    .values
                    .iter()
                    .find(|a| &a.name.value == vc)
                    .map(|a| a.value.value.to_string())
                    .unwrap_or_default(),
            );
        }
        for oc in &self.outcome_columns {
            row.push(match c.outcomes.iter().find(|(n, _)| n == oc).map(|(_, o)| *o) {
                Some(Outcome::Value(v)) => format_f64(buf, v).to_string(),
                Some(Outcome::Event(b)) => u8::from(b).to_string(),
                None => String::new(),
            });
        }
        row.push(match &c.report.status {
            RunStatus::Failed(e) => e.to_string().replace('\n', " | "),
            _ => String::new(),
        });
        w.write_record(&row).map_err(io)?;
        // Whole rows on disk as cases end: an interrupted sweep keeps its finished rows.
        w.flush().map_err(|e| Error::io(format!("writing {}", path.display()), e))
    }

    fn finish(self) -> Result<(Option<PathBuf>, Option<PathBuf>, Option<PathBuf>)> {
        let table = match self.table {
            Some((path, Some(mut w))) => {
                w.flush().map_err(|e| Error::io(format!("writing {}", path.display()), e))?;
                Some(path)
            }
            Some((path, None)) => {
                // No case ran on this shard: an empty table with its header.
                let mut header = vec!["case", "name", "status", "end_time", "steps"]
                    .into_iter()
                    .map(String::from)
                    .collect::<Vec<_>>();
                header.extend(self.value_columns.iter().cloned());
                header.push("error".into());
                std::fs::write(&path, header.join(",") + "\n")
                    .map_err(|e| Error::io(format!("writing {}", path.display()), e))?;
                Some(path)
            }
            None => None,
        };
        let statistics = match self.ensemble {
            Some((e, path)) => {
                e.write_csv(&path)?;
                Some(path)
            }
            None => None,
        };
        let sensitivity = match (self.sobol, &self.sweep) {
            (Some((ys, path)), Some(sweep)) => {
                write_sensitivity(&path, sweep, &ys)?;
                Some(path)
            }
            _ => None,
        };
        Ok((table, statistics, sensitivity))
    }
}

/// `sensitivity.csv`: grid values, output, parameter, S1, S1_conf, ST, ST_conf.
fn write_sensitivity(path: &Path, sweep: &Sweep, ys: &[Outputs]) -> Result<()> {
    let io = |e: csv::Error| {
        Error::io(format!("writing {}", path.display()), std::io::Error::other(e.to_string()))
    };
    let mut w = csv::Writer::from_path(path).map_err(io)?;
    let mut header = sweep.grid_columns();
    header.extend(["output", "parameter", "S1", "S1_conf", "ST", "ST_conf"].map(String::from));
    w.write_record(&header).map_err(io)?;
    let k = sweep.random().len();
    let runs = sweep.runs_per_point();
    let mut buf = ryu::Buffer::new();
    for (point, outputs) in ys.iter().enumerate() {
        let (_, grid) = sweep.grid_point(point * runs);
        for (name, y) in outputs {
            let mut y = y.clone();
            y.resize(runs, f64::NAN);
            let Some(idx) = sensitivity::sobol_indices(&y, k, sweep.seed()) else { continue };
            for (v, i) in sweep.random().iter().zip(idx) {
                let mut row = grid.clone();
                row.extend([name.clone(), v.name.value.clone()]);
                for x in [i.s1, i.s1_conf, i.st, i.st_conf] {
                    row.push(format_f64(&mut buf, x).to_string());
                }
                w.write_record(&row).map_err(io)?;
            }
        }
    }
    w.flush().map_err(|e| Error::io(format!("writing {}", path.display()), e))
}

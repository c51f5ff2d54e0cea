//! Running a study: one run, or every case of a sweep, in parallel (`--jobs`), one set of FMU
//! instances per case, optionally only one shard of the cases (`--shard I/N` or `auto`).
//!
//! Each case's numbers depend only on the case: instances are never shared between cases and
//! the sweep table is written in case order, so the results are the same whatever `--jobs`,
//! `--shard`, `--resume` or `--isolate` is. The output folder is guarded ([`crate::output`]):
//! locked while a master writes it, refused if it holds another study's results, and every
//! file in it is whole or absent. SIGINT and SIGTERM ([`RunOptions::cancel`]) stop the cases
//! at their next step; the finished ones keep their rows, the others are marked `interrupted`
//! for `--resume` to run.

use crate::error::{Error, Result};
use crate::model_description::VarType;
use crate::output::{self, part_path, publish, write_atomic, Manifest, OutputDir};
use crate::statistics::Outcome;
use crate::study::{Case, Study};
use crate::summary::Summary;
use crate::sweep_table::{self, Aggregates, Header, TableWriter};
use crate::system::{simulate_observed, KeptFmus, RowObserver, RunOptions, RunReport, RunStatus, SystemSpec};
use crate::unpack_cache::UnpackCache;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// `--shard I/N`: this machine runs the cases whose 0-based index `k` has `k % N == I - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// `I`, 1-based.
    pub index: usize,
    /// `N`.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Shard, String> {
        let (a, b) =
            s.split_once('/').ok_or_else(|| format!("shard `{s}` must be I/N, e.g. 2/8, or auto"))?;
        let index: usize = a.trim().parse().map_err(|_| format!("shard `{s}`: `{a}` is not a number"))?;
        let count: usize = b.trim().parse().map_err(|_| format!("shard `{s}`: `{b}` is not a number"))?;
        if count == 0 || index == 0 || index > count {
            return Err(format!("shard `{s}`: need 1 <= I <= N"));
        }
        Ok(Shard { index, count })
    }
}

/// The most shards a sweep is split into: as many as the cases of the largest sweep.
pub(crate) const MAX_SHARDS: usize = crate::cases::MAX_CASES;

impl Shard {
    /// `--shard auto`: the shard of this task of a Slurm job array (SLURM_ARRAY_TASK_ID,
    /// SLURM_ARRAY_TASK_MIN, SLURM_ARRAY_TASK_COUNT, and SLURM_ARRAY_TASK_STEP when the array
    /// steps), else of a Kubernetes Indexed Job (JOB_COMPLETION_INDEX, 0-based) with `shards`.
    pub fn auto(
        env: impl Fn(&str) -> Option<String>,
        shards: Option<usize>,
    ) -> std::result::Result<Shard, String> {
        let num = |k: &str| -> std::result::Result<Option<usize>, String> {
            env(k).map(|v| v.trim().parse().map_err(|_| format!("{k} = `{v}` is not a number"))).transpose()
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let min = num("SLURM_ARRAY_TASK_MIN")?
                .ok_or("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_MIN is not")?;
            let count = match shards {
                Some(n) => n,
                None => num("SLURM_ARRAY_TASK_COUNT")?
                    .ok_or("SLURM_ARRAY_TASK_COUNT is not set: give --shards N")?,
            };
            let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            if id < min || (id - min) % step != 0 {
                return Err(format!("SLURM_ARRAY_TASK_ID {id} is not in the array {min}..:{step}"));
            }
            let index = ((id - min) / step).saturating_add(1);
            return Shard::try_new(index, count).map_err(|e| format!("from Slurm's variables: {e}"));
        }
        if let Some(i) = num("JOB_COMPLETION_INDEX")? {
            let count =
                shards.ok_or("JOB_COMPLETION_INDEX is set: give the job's completions as --shards N")?;
            // An index near the top of usize does not wrap to shard 0 (issue 32 item 13).
            return Shard::try_new(i.saturating_add(1), count)
                .map_err(|e| format!("from JOB_COMPLETION_INDEX: {e}"));
        }
        Err("--shard auto needs a Slurm job array (SLURM_ARRAY_TASK_ID) or a Kubernetes Indexed Job \
             (JOB_COMPLETION_INDEX with --shards N); neither is set"
            .into())
    }

    fn try_new(index: usize, count: usize) -> std::result::Result<Shard, String> {
        if count == 0 || index == 0 || index > count {
            return Err(format!("shard {index} of {count}: need 1 <= I <= N"));
        }
        if count > MAX_SHARDS {
            return Err(format!(
                "{count} shards: at most {MAX_SHARDS} (one shard per case of the largest sweep)"
            ));
        }
        Ok(Shard { index, count })
    }

    fn suffix(self) -> String {
        format!("-shard-{}-of-{}", self.index, self.count)
    }
}

/// A post-processor's hook into every case of a sweep: it names its outcomes up front (the
/// columns of `sweep.csv` must not depend on which case finishes first) and makes each case's
/// observer.
pub trait Observers: Send + Sync {
    /// The names of the outcomes its observers end with.
    fn outcome_names(&self) -> Vec<String>;
    /// An observer for case `index`.
    fn observer(&self, index: usize, case: &Case) -> Box<dyn CaseObserver>;
}

/// A [`RowObserver`] for one case that ends with named outcomes (metrics) of the case.
pub trait CaseObserver: RowObserver + Send {
    /// The outcomes of the case, once it has run.
    fn finish(self: Box<Self>, report: &RunReport) -> Vec<(String, Outcome)>;
}

/// How to run a study (`cosim run` and its options).
#[derive(Clone, Default)]
pub struct StudyOptions {
    /// Cases run side by side (0: one per core).
    pub jobs: usize,
    /// Only this shard's cases.
    pub shard: Option<Shard>,
    /// Overrides the study's output folder.
    pub out: Option<PathBuf>,
    /// How each case runs.
    pub run: RunOptions,
    /// Show a progress bar on stderr (when it is a terminal) for runs longer than ~1 s.
    pub progress: bool,
    /// Derives outcomes of each case from its rows (`pinstudy`'s metrics).
    pub observer: Option<Arc<dyn Observers>>,
    /// Empty an output folder that holds another study's results instead of refusing it.
    pub force: bool,
    /// Keep the cases whose rows in the folder's table are final; run the others.
    pub resume: bool,
    /// Run each case in a child process of this binary (its `run-case` command), so that a
    /// crash fails only that case.
    pub isolate: Option<PathBuf>,
}

impl std::fmt::Debug for StudyOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.debug_struct("StudyOptions")
            .field("jobs", &self.jobs)
            .field("shard", &self.shard)
            .field("out", &self.out)
            .field("force", &self.force)
            .field("resume", &self.resume)
            .field("isolate", &self.isolate)
            .field("observer", &self.observer.is_some())
            .finish()
    }
}

pub use crate::case_result::CaseResult;

/// What [`run_study`] did.
#[derive(Debug)]
pub struct StudyOutcome {
    /// The output folder.
    pub out_dir: PathBuf,
    /// The study as run (with its sweep's `perturb` values bound).
    pub study: Study,
    /// The cases run now, in case order (not those kept by `--resume`, nor interrupted ones
    /// that never started). A sweep that keeps no trajectories keeps only its failed cases
    /// here, so that memory does not grow with the ensemble: its rows are in the table.
    pub cases: Vec<CaseResult>,
    /// Cases run now, and of those the ones that failed or crashed, and that finished.
    pub ran: usize,
    /// Cases run now that failed or crashed.
    pub failed: usize,
    /// Cases run now that finished (completed or terminated).
    pub finished: usize,
    /// Cases whose earlier results `--resume` kept.
    pub resumed: usize,
    /// Cases of this shard left `interrupted` (started or not).
    pub interrupted: usize,
    /// The one-row-per-case table (sweeps only).
    pub table: Option<PathBuf>,
    /// `statistics.csv` (ensembles).
    pub statistics: Option<PathBuf>,
    /// `sensitivity.csv` (Sobol' designs, unsharded).
    pub sensitivity: Option<PathBuf>,
}

impl StudyOutcome {
    /// Cases that failed or crashed now.
    pub fn failed(&self) -> usize {
        self.failed
    }

    /// What a finished (or merged) sweep left in `dir`: its study (from the folder's copy),
    /// its tables and the counts of its `sweep.csv`, for reports made after the run.
    pub fn of_folder(dir: &Path) -> Result<StudyOutcome> {
        let manifest = Manifest::read(dir)?.ok_or_else(|| {
            Error::Usage(format!("{} has no manifest.json: not the output of `cosim run`", dir.display()))
        })?;
        let copy = dir.join(output::STUDY_COPY);
        let text = std::fs::read_to_string(&copy)
            .map_err(|e| Error::io(format!("reading {}", copy.display()), e))?;
        let study = Study::parse(&text, &manifest.study_file)?;
        let table = dir.join("sweep.csv");
        let (mut ran, mut failed, mut finished, mut interrupted) = (0, 0, 0, 0);
        let rows = sweep_table::read_table(&table)?.map(|t| t.1).unwrap_or_default();
        for r in &rows {
            ran += 1;
            failed += usize::from(matches!(r[2].as_str(), "failed" | "crashed"));
            finished += usize::from(sweep_table::is_final(&r[2]));
            interrupted += usize::from(r[2] == "interrupted");
        }
        let existing = |name: &str| Some(dir.join(name)).filter(|p| p.exists());
        Ok(StudyOutcome {
            out_dir: dir.to_path_buf(),
            study,
            cases: Vec::new(),
            ran,
            failed,
            finished,
            resumed: 0,
            interrupted,
            table: existing("sweep.csv"),
            statistics: existing("statistics.csv"),
            sensitivity: existing("sensitivity.csv"),
        })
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

/// The study-level `summary.json` of a sweep: `running` while it runs, then how it ended.
fn write_sweep_summary(
    dir: &Path,
    shard: Option<Shard>,
    study: &Study,
    status: &str,
    counts: &[(&str, usize)],
) -> Result<()> {
    let mut m = serde_json::Map::new();
    m.insert("study".into(), study.name.clone().into());
    m.insert("status".into(), status.into());
    for (k, v) in counts {
        m.insert((*k).into(), (*v).into());
    }
    let text = serde_json::to_string_pretty(&m).expect("a map serialises") + "\n";
    // Shards sharing a folder each keep their own.
    write_atomic(
        &dir.join(format!("summary{}.json", shard.map_or(String::new(), Shard::suffix))),
        text.as_bytes(),
    )
}

/// The table of this shard's cases: `sweep.csv`, or `sweep-shard-I-of-N.csv`.
pub(crate) fn table_path(dir: &Path, shard: Option<Shard>) -> PathBuf {
    dir.join(format!("sweep{}.csv", shard.map_or(String::new(), Shard::suffix)))
}

/// The CSV and summary of case `k` in `out_dir`: `results.csv` and `summary.json` of a single
/// run, `cases/KKKK.{csv,json}` of a sweep's case, none when the sweep keeps no trajectories.
/// The same for a case run in process and in the child of `--isolate`.
pub(crate) fn case_files(study: &Study, out_dir: &Path, k: usize) -> Option<(PathBuf, PathBuf)> {
    if study.sweep.is_none() {
        Some((out_dir.join("results.csv"), out_dir.join("summary.json")))
    } else if study.keep_trajectories {
        let d = out_dir.join("cases");
        Some((d.join(format!("{k:04}.csv")), d.join(format!("{k:04}.json"))))
    } else {
        None
    }
}

/// The columns of the sweep table: the swept values, the recorded variables' final values and
/// the observer's outcomes.
pub(crate) fn header(study: &Study, spec0: &SystemSpec, opts: &StudyOptions) -> Header {
    let values = study.sweep.as_ref().map(|s| s.value_columns()).unwrap_or_default();
    let mut outcomes: Vec<String> =
        spec0.record.iter().map(|r| format!("final:{}", spec0.full_name(*r))).collect();
    if let Some(o) = &opts.observer {
        outcomes.extend(o.outcome_names());
    }
    Header { values, outcomes }
}

/// Checks the study once, then runs this shard's cases (each built from its index when a
/// worker takes it) and writes their files, the sweep table and, for ensembles, the
/// statistics and Sobol' indices.
pub fn run_study(study: &Study, opts: &StudyOptions) -> Result<StudyOutcome> {
    output::sweep_stale_scratch();
    let mds = study.model_descriptions()?;
    let mut study = study.clone();
    // Every swept name and value is checked before anything runs: a bad value in case 900
    // fails in a second, and so does a bad name in a sweep of a million cases.
    study.check_sweep(&mds)?;
    let study = study;
    let n_cases = study.case_count();
    let spec0 = study.spec(&mds, &study.case(0).values)?;
    let out = open_output(&study, opts, n_cases)?;
    let out_dir = out.path.clone();
    let is_sweep = study.sweep.is_some();
    let keep = study.keep_trajectories || !is_sweep;
    let mine = Mine::of(opts.shard, is_sweep, n_cases);
    if is_sweep && keep {
        output::case_dir(&out_dir)?;
    }
    let paths = |k: usize| case_files(&study, &out_dir, k);
    let header = header(&study, &spec0, opts);
    let table_file = table_path(&out_dir, opts.shard);
    let kept_rows = match opts.resume && is_sweep {
        true => resumable_rows(&out_dir, &table_file, &header, &study, mine)?,
        false => HashMap::new(),
    };
    let resumed = kept_rows.len();
    write_running(&study, &out_dir, opts.shard, mine.count, resumed)?;

    // Each case gets its own copy of the FMUs, inflated once for the whole sweep.
    let run = if is_sweep && opts.run.unpacked.is_none() && opts.isolate.is_none() {
        RunOptions { unpacked: Some(Arc::new(UnpackCache::new()?)), ..opts.run.clone() }
    } else {
        opts.run.clone()
    };
    let run_one = |k: usize, run: &RunOptions, progress: &mut dyn FnMut(f64)| -> Result<CaseResult> {
        let case = study.case(k);
        match &opts.isolate {
            Some(exe) => crate::isolate::run_in_child(exe, &study, k, case, &out_dir, paths(k), &header, run),
            None => run_case(&study, &mds, k, case, paths(k), opts, run, progress),
        }
    };
    let mut sink = Sink {
        table: if is_sweep { Some(TableWriter::create(&table_file, &header.row())?) } else { None },
        aggregates: study.sweep.as_ref().map(|s| Aggregates::new(s, header.clone(), opts.shard.is_none())),
        interrupted: 0,
        mine,
    };
    let mut done = Done { results: Vec::with_capacity(mine.count.min(1 << 16)), counts: Counts::default() };
    if !is_sweep {
        if mine.count == 1 {
            let r = run_single(&study, &spec0, opts.progress, paths(0), &run_one, &run)?;
            if matches!(r.report.status, RunStatus::Interrupted) {
                sink.interrupted += 1;
            }
            done.add(r, true);
        }
    } else {
        let sweep = Sweep { study: &study, opts, run: &run, mine, header: &header, keep, run_one: &run_one };
        if let Err(e) = sweep.run(kept_rows, &mut sink, &mut done) {
            write_sweep_summary(&out_dir, opts.shard, &study, "failed", &[("cases", mine.count)])?;
            return Err(e);
        }
        done.results.sort_by_key(|c| c.index);
    }
    let table = match sink.table {
        Some(t) => Some(t.finish()?),
        None => None,
    };
    let suffix = opts.shard.map_or(String::new(), Shard::suffix);
    let (statistics, sensitivity) = match sink.aggregates {
        Some(a) => a.write(&out_dir, &suffix)?,
        None => (None, None),
    };
    let (counts, interrupted) = (done.counts, sink.interrupted);
    if is_sweep {
        let status = if interrupted > 0 { "interrupted" } else { "completed" };
        let failed = counts.failed;
        let what =
            [("cases", mine.count), ("resumed", resumed), ("interrupted", interrupted), ("failed", failed)];
        write_sweep_summary(&out_dir, opts.shard, &study, status, &what)?;
    }
    drop(out);
    Ok(StudyOutcome {
        out_dir,
        study,
        cases: done.results,
        ran: counts.ran,
        failed: counts.failed,
        finished: counts.finished,
        resumed,
        interrupted,
        table,
        statistics,
        sensitivity,
    })
}

/// The output folder, opened for this study (locked, and refused if it holds another's).
fn open_output(study: &Study, opts: &StudyOptions, n_cases: usize) -> Result<OutputDir> {
    let out_path = opts.out.clone().unwrap_or_else(|| study.output_dir.clone());
    let fmus: Vec<(String, PathBuf)> =
        study.fmus.iter().map(|f| (f.name.value.clone(), f.path.clone())).collect();
    let manifest =
        Manifest::new(&study.name, &study.file, &crate::ssp::stable_text(&study.text), &fmus, n_cases)?;
    let inputs: Vec<PathBuf> =
        std::iter::once(study.file.clone()).chain(fmus.into_iter().map(|f| f.1)).collect();
    OutputDir::open(&out_path, &manifest, &study.text, opts.force, &inputs)
}

/// This shard's cases: k = I-1, I-1+N, ... (never listed, so a shard of a huge sweep is
/// cheap). A single run is shard 1's: the other shards of a cluster job have nothing to do.
#[derive(Debug, Clone, Copy)]
struct Mine {
    first: usize,
    stride: usize,
    /// How many.
    count: usize,
}

impl Mine {
    fn of(shard: Option<Shard>, is_sweep: bool, n_cases: usize) -> Mine {
        let (first, stride) = shard.map_or((0, 1), |s| (s.index - 1, s.count));
        let count =
            if is_sweep { n_cases.saturating_sub(first).div_ceil(stride) } else { usize::from(first == 0) };
        Mine { first, stride, count }
    }

    /// The case index of this shard's `j`-th case.
    fn case_of(&self, j: usize) -> usize {
        self.first + j * self.stride
    }

    fn has(&self, k: usize) -> bool {
        k >= self.first
            && (k - self.first).is_multiple_of(self.stride)
            && (k - self.first) / self.stride < self.count
    }
}

/// `--resume`: the final rows of the table already there, by case index.
fn resumable_rows(
    out_dir: &Path,
    table_file: &Path,
    header: &Header,
    study: &Study,
    mine: Mine,
) -> Result<HashMap<usize, Vec<String>>> {
    let mut kept_rows = HashMap::new();
    let Some((h, rows)) = sweep_table::read_table(table_file)? else { return Ok(kept_rows) };
    if h != header.row() {
        return Err(Error::Usage(format!(
            "cannot resume from {}: its columns are not this study's",
            table_file.display()
        )));
    }
    for row in rows {
        let Ok(k) = row[0].parse::<usize>() else { continue };
        // A failed or crashed case's result is its row; a finished one also needs its files.
        let files_ok = sweep_table::counts(&row[2])
            .then(|| case_files(study, out_dir, k))
            .flatten()
            .is_none_or(|(c, j)| c.exists() && j.exists());
        if !(sweep_table::is_final(&row[2]) && files_ok && mine.has(k)) {
            continue;
        }
        // Only a row of this study's case k is its result.
        match header.mismatch(&row, k, &study.case(k)) {
            None => {
                kept_rows.insert(k, row);
            }
            Some(why) => log::warn!(
                "{}: the row of case {k} is not this study's ({why}): case {k} runs again",
                table_file.display()
            ),
        }
    }
    Ok(kept_rows)
}

/// The summary of a run that has started: the sweep's, or the single run's.
fn write_running(
    study: &Study,
    out_dir: &Path,
    shard: Option<Shard>,
    mine: usize,
    resumed: usize,
) -> Result<()> {
    if study.sweep.is_some() {
        write_sweep_summary(out_dir, shard, study, "running", &[("cases", mine), ("resumed", resumed)])
    } else if let Some((_, json)) = case_files(study, out_dir, 0) {
        let text = format!(
            "{{\n  \"study\": {:?},\n  \"case\": \"base\",\n  \"status\": \"running\"\n}}\n",
            study.name
        );
        write_atomic(&json, text.as_bytes())
    } else {
        Ok(())
    }
}

/// The one case of a study without a sweep, with its progress bar over time. A run that could
/// not go on (a write error, a full disk) leaves its CSV ending on a whole row and a summary
/// that says why instead of `running`.
fn run_single(
    study: &Study,
    spec: &SystemSpec,
    progress: bool,
    files: Option<(PathBuf, PathBuf)>,
    run_one: &RunOne,
    run: &RunOptions,
) -> Result<CaseResult> {
    let span = spec.stop - spec.start;
    let bar = LazyBar::new(1000, progress, "{elapsed_precise} [{bar:40}] {percent}% t = {msg}");
    let mut cb = |t: f64| {
        bar.set((((t - spec.start) / span) * 1000.0).clamp(0.0, 1000.0) as u64);
        bar.bar.set_message(format!("{t:.4}"));
    };
    let r = run_one(0, run, &mut cb);
    if let (Err(e), Some((csv, json))) = (&r, files) {
        let text = serde_json::json!({
            "study": study.name, "case": "base", "status": "failed", "error": e.to_string(),
            "csv": part_path(&csv).file_name().map(|n| n.to_string_lossy().into_owned()),
        });
        let _ = write_atomic(&json, format!("{text:#}\n").as_bytes());
    }
    let r = r?;
    bar.finish();
    Ok(r)
}

/// Where the rows go, in case order: the table, the ensemble's aggregates, and the count of
/// interrupted cases.
struct Sink<'a> {
    table: Option<TableWriter>,
    aggregates: Option<Aggregates<'a>>,
    interrupted: usize,
    mine: Mine,
}

impl Sink<'_> {
    /// The row of this shard's `j`-th case.
    fn emit(&mut self, j: usize, row: Vec<String>) -> Result<()> {
        if let Some(a) = self.aggregates.as_mut() {
            a.add(self.mine.case_of(j), &row);
        }
        if row[2] == "interrupted" {
            self.interrupted += 1;
        }
        match self.table.as_mut() {
            Some(t) => t.row(&row),
            None => Ok(()),
        }
    }
}

/// The cases run now: those kept (all of a run with trajectories, else the failures), and how
/// they ended.
struct Done {
    results: Vec<CaseResult>,
    counts: Counts,
}

impl Done {
    fn add(&mut self, c: CaseResult, keep: bool) {
        self.counts.add(&c.report.status);
        if keep || !c.report.status.is_ok() {
            self.results.push(c);
        }
    }
}

/// Runs one case: its index, the run's options and a progress callback.
type RunOne<'a> = dyn Fn(usize, &RunOptions, &mut dyn FnMut(f64)) -> Result<CaseResult> + Sync + 'a;

/// A sweep's cases on `--jobs` worker threads.
struct Sweep<'a> {
    study: &'a Study,
    opts: &'a StudyOptions,
    run: &'a RunOptions,
    mine: Mine,
    header: &'a Header,
    keep: bool,
    run_one: &'a RunOne<'a>,
}

impl Sweep<'_> {
    /// Runs this shard's cases not in `kept_rows` (--resume's), and writes every row to `sink`
    /// in case order as the results arrive; the first error stops the cases not started.
    fn run(
        &self,
        mut kept_rows: HashMap<usize, Vec<String>>,
        sink: &mut Sink,
        done: &mut Done,
    ) -> Result<()> {
        let (mine, study, header) = (self.mine, self.study, self.header);
        let todo: Vec<usize> =
            (0..mine.count).filter(|j| !kept_rows.contains_key(&mine.case_of(*j))).collect();
        let bar = LazyBar::new(
            todo.len() as u64,
            self.opts.progress,
            "{elapsed_precise} [{bar:40}] {pos}/{len} cases ({per_sec}, ETA {eta})",
        );
        let next = AtomicUsize::new(0);
        let (tx, rx) = std::sync::mpsc::channel::<(usize, Result<CaseResult>)>();
        let mut first_error = None;
        std::thread::scope(|s| -> Result<()> {
            self.spawn_workers(s, &todo, &next, &bar, tx)?;
            // Results arrive in any order; the table is written in case order as it fills.
            let mut order = InOrder { waiting: BTreeMap::new(), want: 0, mine };
            let mut flush = |kept: &mut HashMap<usize, Vec<String>>,
                             order: &mut InOrder,
                             first_error: &mut Option<Error>| {
                order.flush(kept, first_error, &mut |j, row| sink.emit(j, row));
                if first_error.is_some() {
                    // The table cannot take more rows: the cases not started are not run.
                    next.store(todo.len(), Ordering::SeqCst);
                }
            };
            flush(&mut kept_rows, &mut order, &mut first_error);
            for (j, r) in rx {
                match r {
                    Ok(c) => {
                        order.waiting.insert(j, header.format(c.index, &c.case, &c.report, &c.outcomes));
                        done.add(c, self.keep);
                    }
                    Err(e) => {
                        first_error.get_or_insert(e);
                    }
                }
                flush(&mut kept_rows, &mut order, &mut first_error);
            }
            // Cases that never started (an interruption) are marked for --resume.
            for j in order.want..mine.count {
                let k = mine.case_of(j);
                if !kept_rows.contains_key(&k) && !order.waiting.contains_key(&j) {
                    order.waiting.insert(j, header.interrupted(k, &study.case(k)));
                }
            }
            flush(&mut kept_rows, &mut order, &mut first_error);
            Ok(())
        })?;
        bar.finish();
        first_error.map_or(Ok(()), Err)
    }

    /// The `--jobs` workers (at most [`JOBS_PER_CPU`] per CPU), each taking the next case of
    /// `todo` until none is left, the run is cancelled or a case cannot start.
    fn spawn_workers<'s>(
        &'s self,
        s: &'s std::thread::Scope<'s, '_>,
        todo: &'s [usize],
        next: &'s AtomicUsize,
        bar: &'s LazyBar,
        tx: std::sync::mpsc::Sender<(usize, Result<CaseResult>)>,
    ) -> Result<()> {
        let opts = self.opts;
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let jobs = opts.jobs.clamp(1, todo.len().max(1)).min(JOBS_PER_CPU * cpus);
        if jobs < opts.jobs && opts.jobs > JOBS_PER_CPU * cpus {
            log::warn!("--jobs {} capped at {jobs} ({JOBS_PER_CPU} per CPU, {cpus} CPUs)", opts.jobs);
        }
        let kept: Vec<Arc<KeptFmus>> = if opts.isolate.is_some() {
            Vec::new()
        } else {
            (0..jobs).map(|_| KeptFmus::new().map(Arc::new)).collect::<Result<_>>()?
        };
        let cancelled = || opts.run.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed));
        let done = Arc::new(AtomicUsize::new(0));
        for w in 0..jobs {
            // Each worker keeps the FMUs it loaded for its next case.
            let run = RunOptions { kept: kept.get(w).cloned(), ..self.run.clone() };
            let (tx, done, mine, run_one) = (tx.clone(), done.clone(), self.mine, self.run_one);
            s.spawn(move || loop {
                let t = next.fetch_add(1, Ordering::SeqCst);
                if t >= todo.len() || cancelled() {
                    break;
                }
                let j = todo[t];
                let r = run_one(mine.case_of(j), &run, &mut |_| bar.set(done.load(Ordering::Relaxed) as u64));
                bar.set(done.fetch_add(1, Ordering::SeqCst) as u64 + 1);
                let stop = r.is_err();
                if tx.send((j, r)).is_err() || stop {
                    // A case that could not start (not an FMU failure) stops the sweep.
                    next.store(todo.len(), Ordering::SeqCst);
                    break;
                }
            });
        }
        Ok(())
    }
}

/// The rows that arrived, waiting for those before them.
struct InOrder {
    waiting: BTreeMap<usize, Vec<String>>,
    /// This shard's next case to write.
    want: usize,
    mine: Mine,
}

impl InOrder {
    /// Writes the rows that are next in case order, kept (--resume's) or arrived; after the
    /// first error, counts them without writing.
    fn flush(
        &mut self,
        kept: &mut HashMap<usize, Vec<String>>,
        first_error: &mut Option<Error>,
        emit: &mut dyn FnMut(usize, Vec<String>) -> Result<()>,
    ) {
        while self.want < self.mine.count {
            let row = match kept.remove(&self.mine.case_of(self.want)) {
                Some(r) => r,
                None => match self.waiting.remove(&self.want) {
                    Some(r) => r,
                    None => break,
                },
            };
            if first_error.is_none() {
                if let Err(e) = emit(self.want, row) {
                    *first_error = Some(e);
                }
            }
            self.want += 1;
        }
    }
}

/// How the cases run now ended.
#[derive(Default)]
struct Counts {
    ran: usize,
    failed: usize,
    finished: usize,
}

impl Counts {
    fn add(&mut self, s: &RunStatus) {
        self.ran += 1;
        self.failed += usize::from(matches!(s, RunStatus::Failed(_) | RunStatus::Crashed { .. }));
        self.finished += usize::from(s.is_final());
    }
}

/// The final values of the recorded variables as outcomes (Booleans as events).
pub(crate) fn final_outcomes(spec: &SystemSpec, report: &RunReport) -> Vec<(String, Outcome)> {
    if !report.status.is_ok() {
        return Vec::new();
    }
    spec.record
        .iter()
        .zip(&report.final_values)
        .map(|(r, (name, v))| {
            let o = if spec.var(*r).ty == VarType::Boolean {
                Outcome::Event(*v != 0.0)
            } else {
                Outcome::Value(*v)
            };
            (format!("final:{name}"), o)
        })
        .collect()
}

/// Runs case `k` in this process, its files written under `.part` names and renamed at the end.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_case(
    study: &Study,
    mds: &HashMap<String, Arc<crate::model_description::ModelDescription>>,
    k: usize,
    case: Case,
    files: Option<(PathBuf, PathBuf)>,
    opts: &StudyOptions,
    run: &RunOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<CaseResult> {
    let spec = study.spec(mds, &case.values)?;
    // In a sweep, each trace line names its case (the instances' names repeat in every case).
    let traced;
    let run = match &run.trace {
        Some(t) if study.sweep.is_some() => {
            traced = RunOptions { trace: Some(t.for_case(k)), ..run.clone() };
            &traced
        }
        _ => run,
    };
    let mut observer = opts.observer.as_ref().map(|f| f.observer(k, &case));
    let part = files.as_ref().map(|f| part_path(&f.0));
    let report = simulate_observed(
        &spec,
        run,
        part.as_deref(),
        progress,
        observer.as_mut().map(|o| o.as_mut() as &mut dyn RowObserver),
    )?;
    if let (Some((csv, _)), RunStatus::Interrupted) = (&files, &report.status) {
        // Not the case's result: absent, so that --resume runs it again.
        let _ = std::fs::remove_file(part_path(csv));
        let (csv, summary) = (None, None);
        return Ok(CaseResult { index: k, case, csv, summary, report, outcomes: Vec::new() });
    }
    // An FMU that failed before the recorder started (instantiation) leaves no CSV.
    let files = files.filter(|(csv, _)| part_path(csv).exists() || csv.exists());
    if let Some((csv, json)) = &files {
        if part_path(csv).exists() {
            publish(csv)?;
        }
        let summary = Summary::new(&study.name, &case.name, &case_values(&case), &spec, &report, Some(csv));
        summary.write(&part_path(json))?;
        publish(json)?;
    }
    let mut outcomes = final_outcomes(&spec, &report);
    if let Some(o) = observer {
        outcomes.extend(o.finish(&report));
    }
    let (csv, summary) = files.map_or((None, None), |(c, j)| (Some(c), Some(j)));
    Ok(CaseResult { index: k, case, csv, summary, report, outcomes })
}

#[cfg(test)]
mod tests {
    use super::{Shard, MAX_SHARDS};

    /// Issue 32 item 13: an index at the top of usize is refused, not wrapped to shard 0, and a
    /// shard count above the largest sweep is refused.
    #[test]
    fn shard_indices_and_counts_do_not_wrap() {
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |k: &str| vars.iter().find(|v| v.0 == k).map(|v| v.1.to_string())
        };
        let e = Shard::auto(env(&[("JOB_COMPLETION_INDEX", "18446744073709551615")]), Some(4)).unwrap_err();
        assert!(e.contains("18446744073709551615 of 4"), "{e}");
        let e = Shard::auto(
            env(&[
                ("SLURM_ARRAY_TASK_ID", "1"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "99999999999"),
            ]),
            None,
        )
        .unwrap_err();
        assert!(e.contains(&format!("at most {MAX_SHARDS}")), "{e}");
        let ok = Shard::auto(env(&[("JOB_COMPLETION_INDEX", "2")]), Some(4)).unwrap();
        assert_eq!((ok.index, ok.count), (3, 4));
    }
}

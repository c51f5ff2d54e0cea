//! The TOML study file: FMUs, parameters, connections, algorithm, recording, output, sweeps.
//!
//! Parsing keeps the position of every name and value, so that checking the study against the
//! FMUs' model descriptions ([`Study::spec`]) can name the file, line and variable, and suggest
//! the closest existing name. Unknown keys are errors (a typo must not be silently ignored).

use crate::archive::{self, Limits};
pub use crate::cases::{Assignment, Case};
use crate::cases::{RawSweep, Sweep};
use crate::error::{suggest, Error, Result};
pub use crate::located::Located;
use crate::located::{toml_error, Lines};
use crate::model_description::{readable, ModelDescription};
use crate::system::{AdaptiveSettings, Algorithm, SystemSpec};
use check::Checker;
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

/// The most communication steps one run may take (about 3 hours at 10 us per step).
pub(crate) const MAX_STEPS: u64 = 1_000_000_000;

/// A step must span at least this many units in the last place of the run's times.
const STEP_RESOLUTION: f64 = 1e6;

/// One `[fmus]` entry: an instance and its `.fmu`.
#[derive(Debug, Clone, PartialEq)]
pub struct FmuEntry {
    /// The instance's name.
    pub name: Located<String>,
    /// Resolved against the study file's folder.
    pub path: PathBuf,
    /// The path as written, for messages.
    pub path_loc: Located<String>,
    /// Variable names here are without the instance prefix.
    pub parameters: Vec<Assignment>,
    /// `[fmu.NAME.inputs]`: inputs driven by signals of time (names without the prefix).
    pub inputs: Vec<Assignment>,
}

/// `[experiment]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// Start time.
    pub start: f64,
    /// Stop time.
    pub stop: f64,
    /// Communication step (the largest one, for the adaptive algorithm).
    pub step: f64,
    /// Tolerance passed to the FMUs' setup (`None`: none defined).
    pub tolerance: Option<f64>,
    /// The master algorithm.
    pub algorithm: Algorithm,
    /// `[experiment.adaptive]`: the adaptive algorithm's error test.
    pub adaptive: AdaptiveSettings,
    /// The stepping order of Gauss-Seidel, when given.
    pub order: Option<Vec<Located<String>>>,
    /// Where `[experiment]` is, for messages.
    pub loc: Located<()>,
}

/// One `[[connection]]`: an output to an input.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    /// `instance.variable` of the output.
    pub from: Located<String>,
    /// `instance.variable` of the input.
    pub to: Located<String>,
}

/// `[record]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// `None`: all outputs of all instances.
    pub variables: Option<Vec<Located<String>>>,
    /// Record every `every`-th communication point.
    pub every: u64,
}

/// A parsed study file, not yet checked against the FMUs ([`Study::spec`] does that).
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The study file.
    pub file: PathBuf,
    /// The study's name.
    pub name: String,
    /// `[experiment]`.
    pub experiment: Experiment,
    /// In file order.
    pub fmus: Vec<FmuEntry>,
    /// The `[[connection]]`s, in file order.
    pub connections: Vec<Connection>,
    /// `[record]`.
    pub record: Record,
    /// From `[output] dir` (relative to the study file), else `results/<study name>` in the
    /// current folder.
    pub output_dir: PathBuf,
    /// `None` for a single run.
    pub sweep: Option<Sweep>,
    /// `[output] trajectories`: whether a sweep writes each case's CSV and JSON (default true).
    pub keep_trajectories: bool,
    /// The file's text: hashed into the output folder's manifest and copied beside the results.
    pub text: String,
    /// `[parameters]`: values set once for several instances' variables, in file order.
    pub shared: Vec<SharedParameter>,
}

/// One entry of `[parameters]`: `gap = { value = 2.75e-3, to = ["pins.gap", "controller.gap"] }`.
#[derive(Debug, Clone, PartialEq)]
pub struct SharedParameter {
    /// `instance.variable`, or a variable of every FMU that has it.
    pub name: Located<String>,
    /// Its value.
    pub value: Located<toml::Value>,
    /// `instance.variable` names, each set to `value`.
    pub to: Vec<Located<String>>,
}

mod check;

// ---- raw serde shapes -------------------------------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStudy {
    experiment: Spanned<RawExperiment>,
    #[serde(default)]
    fmu: BTreeMap<Spanned<String>, Spanned<RawFmu>>,
    #[serde(default)]
    connections: Option<RawConnections>,
    record: Option<RawRecord>,
    output: Option<RawOutput>,
    sweep: Option<RawSweep>,
    /// Left to post-processors (e.g. `pinstudy`): the master runs any FMU and reads none of it.
    #[serde(default, rename = "analysis")]
    _analysis: Option<toml::Value>,
    #[serde(default)]
    parameters: BTreeMap<Spanned<String>, Spanned<RawShared>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShared {
    value: Spanned<toml::Value>,
    to: Vec<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExperiment {
    start: Option<Spanned<f64>>,
    stop: Spanned<f64>,
    step: Spanned<f64>,
    tolerance: Option<Spanned<f64>>,
    algorithm: Option<Spanned<String>>,
    order: Option<Vec<Spanned<String>>>,
    adaptive: Option<Spanned<RawAdaptive>>,
}

/// `[experiment.adaptive]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAdaptive {
    rtol: Option<Spanned<f64>>,
    atol: Option<Spanned<f64>>,
    h_min: Option<Spanned<f64>>,
    h_max: Option<Spanned<f64>>,
    sync: Option<Spanned<f64>>,
    /// Per connected source variable, `"rotor.x" = { rtol = 1e-4, atol = 1e-7 }`.
    #[serde(default)]
    tolerances: BTreeMap<Spanned<String>, Spanned<RawTolerance>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTolerance {
    rtol: Option<f64>,
    atol: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFmu {
    path: Spanned<String>,
    #[serde(default)]
    parameters: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
    #[serde(default)]
    inputs: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRecord {
    variables: Option<Vec<Spanned<String>>>,
    every: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    dir: Option<String>,
    /// `false`: a sweep writes no per-case CSV and JSON, only its tables (ensembles).
    trajectories: Option<bool>,
}

/// `[connections]` as a table (`"a.y" = "b.u"` or `"a.y" = ["b.u", "c.u"]`) or as a list of
/// pairs (`connections = [["a.y", "b.u"]]`).
struct RawConnections(Vec<(Spanned<String>, Spanned<String>)>);

/// One or several inputs fed by one output.
struct OneOrMany(Vec<Spanned<String>>);

impl<'de> Deserialize<'de> for OneOrMany {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = OneOrMany;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an input name or a list of input names")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<OneOrMany, A::Error> {
                let mut v = Vec::new();
                while let Some(s) = seq.next_element::<Spanned<String>>()? {
                    v.push(s);
                }
                Ok(OneOrMany(v))
            }
        }
        d.deserialize_seq(V)
    }
}

impl<'de> Deserialize<'de> for RawConnections {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawConnections;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table `\"output\" = \"input\"` or a list of [output, input] pairs")
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                mut map: A,
            ) -> std::result::Result<RawConnections, A::Error> {
                let mut out = Vec::new();
                while let Some(k) = map.next_key::<Spanned<String>>()? {
                    let v: Spanned<StringOrList> = map.next_value()?;
                    let span = v.span();
                    match v.into_inner() {
                        StringOrList::One(s) => out.push((k.clone(), Spanned::new(span, s))),
                        StringOrList::Many(list) => {
                            for s in list {
                                out.push((k.clone(), s));
                            }
                        }
                    }
                }
                Ok(RawConnections(out))
            }
            fn visit_seq<A: SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<RawConnections, A::Error> {
                let mut out = Vec::new();
                while let Some(pair) = seq.next_element::<Vec<Spanned<String>>>()? {
                    if pair.len() != 2 {
                        return Err(de::Error::custom(format!(
                            "a connection pair has two names [output, input], this one has {}",
                            pair.len()
                        )));
                    }
                    let mut it = pair.into_iter();
                    let (a, b) = (
                        it.next().unwrap_or_else(|| unreachable!()),
                        it.next().unwrap_or_else(|| unreachable!()),
                    );
                    out.push((a, b));
                }
                Ok(RawConnections(out))
            }
        }
        d.deserialize_any(V)
    }
}

enum StringOrList {
    One(String),
    Many(Vec<Spanned<String>>),
}

impl<'de> Deserialize<'de> for StringOrList {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = StringOrList;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an input name or a list of input names")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> std::result::Result<StringOrList, E> {
                Ok(StringOrList::One(s.to_string()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> std::result::Result<StringOrList, A::Error> {
                let OneOrMany(v) = OneOrMany::deserialize(de::value::SeqAccessDeserializer::new(seq))?;
                Ok(StringOrList::Many(v))
            }
        }
        d.deserialize_any(V)
    }
}

// ---- parsing ----------------------------------------------------------------------------

/// One FMU run alone without a study file (`cosim run-single`, as fmpy's `simulate_fmu`).
#[derive(Debug, Clone, Default)]
pub struct Single {
    /// The `.fmu` file.
    pub fmu: PathBuf,
    /// Default: the FMU's DefaultExperiment, else 0.
    pub start: Option<f64>,
    /// Default: the FMU's DefaultExperiment, else 1 s.
    pub stop: Option<f64>,
    /// Default: the FMU's DefaultExperiment stepSize, else (stop - start) / 500 (fmpy's).
    pub step: Option<f64>,
    /// Default: the FMU's DefaultExperiment.
    pub tolerance: Option<f64>,
    /// `name=value` (a TOML number, boolean or quoted string; any other text is a string).
    pub set: Vec<String>,
    /// `name=signal` (a TOML number or inline table, as in a study's `[inputs]`).
    pub inputs: Vec<String>,
    /// Variables to record (default: every output).
    pub record: Vec<String>,
    /// Record every `every`-th communication point (default 1).
    pub every: Option<u64>,
    /// Default: `results/<FMU file stem>`.
    pub out: Option<PathBuf>,
}

/// Where a `--set` or `--record` of `cosim run-single` came from, in messages.
pub(crate) const SINGLE_SOURCE: &str = "cosim run-single";

impl Study {
    /// The study of one FMU run alone, as `cosim run-single` builds it: the instance is named
    /// after the file (`rotor.fmu` -> `rotor`), so the CSV is the one a study writes.
    pub fn single(s: &Single) -> Result<Study> {
        let md = {
            let xml = archive::read_model_description(&s.fmu, &Limits::default())?;
            ModelDescription::parse(&xml, &s.fmu)?
        };
        let de = md.default_experiment.clone().unwrap_or_default();
        let start = s.start.or(de.start_time).unwrap_or(0.0);
        let stop = s.stop.or(de.stop_time).filter(|t| *t > start).unwrap_or(start + 1.0);
        let step = s.step.or(de.step_size).unwrap_or((stop - start) / 500.0);
        let stem = s.fmu.file_stem().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
        let mut inst: String = stem
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' })
            .collect();
        if !inst.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
            inst.insert(0, '_');
        }
        let fmu = std::fs::canonicalize(&s.fmu).unwrap_or_else(|_| s.fmu.clone());
        let usage = |m: String| Error::Usage(format!("{SINGLE_SOURCE}: {m}"));
        let lit = |what: &str, kv: &str| -> Result<(String, String)> {
            let (k, v) =
                kv.split_once('=').ok_or_else(|| usage(format!("{what} `{kv}`: write NAME=VALUE")))?;
            let (k, v) = (k.trim(), v.trim());
            let value = match toml::from_str::<toml::Table>(&format!("v = {v}")) {
                Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(v.into())),
                Err(_) if what == "--set" => toml::Value::String(v.into()),
                Err(e) => return Err(usage(format!("{what} `{kv}`: {}", e.message().trim()))),
            };
            Ok((toml::Value::String(k.into()).to_string(), value.to_string()))
        };
        let mut text = format!("[experiment]\nstart = {start:?}\nstop = {stop:?}\nstep = {step:?}\n");
        if let Some(t) = s.tolerance {
            text += &format!("tolerance = {t:?}\n");
        }
        text += &format!("[fmu.{inst}]\npath = {}\n", toml::Value::String(fmu.display().to_string()));
        text += &format!("[fmu.{inst}.parameters]\n");
        for kv in &s.set {
            let (k, v) = lit("--set", kv)?;
            text += &format!("{k} = {v}\n");
        }
        if !s.inputs.is_empty() {
            text += &format!("[fmu.{inst}.inputs]\n");
            for kv in &s.inputs {
                let (k, v) = lit("--input", kv)?;
                text += &format!("{k} = {v}\n");
            }
        }
        if !s.record.is_empty() || s.every.is_some() {
            text += "[record]\n";
            if !s.record.is_empty() {
                let names: Vec<String> =
                    s.record.iter().map(|r| toml::Value::String(format!("{inst}.{r}")).to_string()).collect();
                text += &format!("variables = [{}]\n", names.join(", "));
            }
            if let Some(e) = s.every {
                text += &format!("every = {e}\n");
            }
        }
        let out = s.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&stem));
        let out = std::path::absolute(&out).unwrap_or(out);
        text += &format!("[output]\ndir = {}\n", toml::Value::String(out.display().to_string()));
        let mut study = Study::parse(&text, Path::new(SINGLE_SOURCE))?;
        study.name = stem;
        // Positions in the generated text mean nothing to the user: messages name the value.
        for f in &mut study.fmus {
            for a in &mut f.parameters {
                (a.name.line, a.name.column, a.value.line, a.value.column) = (0, 0, 0, 0);
            }
        }
        if let Some(v) = &mut study.record.variables {
            for n in v {
                (n.line, n.column) = (0, 0);
            }
        }
        Ok(study)
    }

    /// Reads and parses a study TOML file (structure only; [`Study::spec`] checks it against
    /// FMUs). [`crate::load::study`] also takes an SSP.
    pub fn load(file: &Path) -> Result<Study> {
        let text = std::fs::read_to_string(file)
            .map_err(|e| Error::io(format!("reading study file {}", file.display()), e))?;
        Study::parse(&text, file)
    }

    /// Parses study text; `file` names it in messages and anchors relative paths.
    pub fn parse(text: &str, file: &Path) -> Result<Study> {
        let lines = Lines::new(text);
        let raw: RawStudy = toml::from_str(text).map_err(|e| toml_error(file, &lines, &e))?;
        let p = Parse { file, lines, base: file.parent().map(Path::to_path_buf).unwrap_or_default() };
        let experiment = p.experiment(raw.experiment)?;
        let fmus = p.fmus(raw.fmu)?;
        let connections = raw.connections.map(|c| p.connections(c)).unwrap_or_default();
        let record = p.record(raw.record)?;
        let name =
            file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "study".into());
        let keep_trajectories = raw.output.as_ref().and_then(|o| o.trajectories).unwrap_or(true);
        let output_dir = match raw.output.and_then(|o| o.dir) {
            Some(d) => p.base.join(d),
            None => PathBuf::from("results").join(&name),
        };
        let sweep = raw.sweep.map(|s| Sweep::parse(s, file, &p.lines)).transpose()?;
        let shared = p.shared(raw.parameters)?;
        Ok(Study {
            file: file.to_path_buf(),
            name,
            experiment,
            fmus,
            connections,
            record,
            output_dir,
            sweep,
            keep_trajectories,
            text: text.to_string(),
            shared,
        })
    }

    /// Reads every FMU's model description straight from its archive.
    pub fn model_descriptions(&self) -> Result<HashMap<String, Arc<ModelDescription>>> {
        let mut out = HashMap::new();
        for f in &self.fmus {
            if !f.path.is_file() {
                return Err(Error::file(
                    &self.file,
                    f.path_loc.line,
                    f.path_loc.column,
                    format!("fmu `{}`: no file {}", f.name.value, f.path.display()),
                    None,
                ));
            }
            let xml = archive::read_model_description(&f.path, &Limits::default())?;
            let md = ModelDescription::parse(&xml, &f.path)?;
            if md.co_simulation.is_none() {
                return Err(Error::file(
                    &self.file,
                    f.path_loc.line,
                    f.path_loc.column,
                    format!("fmu `{}`: {} is not a co-simulation FMU", f.name.value, f.path.display()),
                    None,
                ));
            }
            for w in &md.warnings {
                log::warn!("{}: {w}", f.path.display());
            }
            out.insert(f.name.value.clone(), Arc::new(md));
        }
        Ok(out)
    }

    /// Checks the study against the model descriptions and resolves it into a runnable
    /// system, with `overrides` (a sweep case's values) applied on top of the parameters.
    pub fn spec(
        &self,
        mds: &HashMap<String, Arc<ModelDescription>>,
        overrides: &[Assignment],
    ) -> Result<SystemSpec> {
        Checker { study: self, mds }.spec(overrides)
    }

    /// How many cases [`Study::case`] has: the sweep's, or 1.
    pub fn case_count(&self) -> usize {
        self.sweep.as_ref().map_or(1, Sweep::len)
    }

    /// Case `k`: the sweep's (built from its index), or `base` without overrides.
    pub fn case(&self, k: usize) -> Case {
        match &self.sweep {
            Some(s) => s.case(k),
            None => Case { name: "base".into(), values: Vec::new() },
        }
    }

    /// Checks every name and listed value a sweep sets, once, and one full case, so that a
    /// bad sweep fails before any case runs (not in case 900, nor never for a sweep too big
    /// to run). Binds `perturb` variables to their base values.
    pub fn check_sweep(&mut self, mds: &HashMap<String, Arc<ModelDescription>>) -> Result<()> {
        self.check_sweep_for(mds, None)
    }

    /// [`Study::check_sweep`], the random draws of case `only`'s run alone when given: an
    /// isolated child runs one case, and checking every draw of the design in each child made
    /// isolation cost grow as the square of the cases (the parent checked them all already).
    pub fn check_sweep_for(
        &mut self,
        mds: &HashMap<String, Arc<ModelDescription>>,
        only: Option<usize>,
    ) -> Result<()> {
        let Some(sweep) = &self.sweep else { return Ok(()) };
        let checker = Checker { study: self, mds };
        for a in sweep.fixed_assignments() {
            if SWEPT_EXPERIMENT.contains(&a.name.value.as_str()) {
                checker.experiment(std::slice::from_ref(&a))?;
                continue;
            }
            let r = checker.resolve(&a.name)?;
            checker.assignment(&a, r)?;
        }
        for v in sweep.random() {
            checker.resolve(&v.name)?;
        }
        let bases: HashMap<String, f64> = sweep
            .random()
            .iter()
            .filter_map(|v| {
                let r = checker.resolve(&v.name).ok()?;
                Some((v.name.value.clone(), checker.base_value(r)?))
            })
            .collect();
        let file = self.file.clone();
        if let Some(s) = self.sweep.as_mut() {
            s.bind_bases(|n| bases.get(n).copied(), &file)?;
        }
        // The random draws against the FMUs' ranges: every run of the design (the draws are
        // the same at every grid point), so an ensemble cannot stop half-way on a bad draw.
        if let Some(sweep) = &self.sweep {
            let checker = Checker { study: self, mds };
            let random: Vec<&str> = sweep.random().iter().map(|v| v.name.value.as_str()).collect();
            let runs = sweep.runs_per_point().min(sweep.len());
            let ks = match only {
                Some(k) if runs > 0 => (k % runs)..(k % runs + 1),
                _ => 0..runs,
            };
            for k in ks {
                for a in sweep.case(k).values.iter().filter(|a| random.contains(&a.name.value.as_str())) {
                    let r = checker.resolve(&a.name)?;
                    checker.assignment(a, r).map_err(|e| match e {
                        Error::File(mut f) => {
                            f.message = format!("sweep.random, run {k}: {}", f.message);
                            Error::File(f)
                        }
                        e => e,
                    })?;
                }
            }
        }
        self.spec(mds, &self.case(0).values).map(|_| ())
    }
}

/// `experiment.algorithm` by name (also as a swept value).
pub(crate) fn parse_algorithm(name: &str) -> Option<Algorithm> {
    match name {
        "gauss-seidel" | "gauss_seidel" | "gaussseidel" => Some(Algorithm::GaussSeidel),
        "jacobi" => Some(Algorithm::Jacobi),
        "adaptive" => Some(Algorithm::Adaptive),
        _ => None,
    }
}

/// The names of the experiment's settings a sweep may set, like any variable.
pub(crate) const SWEPT_EXPERIMENT: [&str; 2] = ["experiment.step", "experiment.algorithm"];

/// The steps of [`Study::parse`]: each table of the raw study checked and located.
struct Parse<'a> {
    file: &'a Path,
    lines: Lines,
    /// The study file's folder: relative paths start there.
    base: PathBuf,
}

impl Parse<'_> {
    fn err(&self, span: Range<usize>, msg: String, hint: Option<String>) -> Error {
        let (line, column) = self.lines.at(span.start);
        Error::file(self.file, line, column, msg, hint)
    }

    fn locate<T>(&self, s: Spanned<T>) -> Located<T> {
        let span = s.span();
        self.lines.locate(span, s.into_inner())
    }

    /// `name` must be an [`is_identifier`]; `what` says whose name it is and why.
    fn identifier(&self, s: Spanned<String>, what: impl Fn(&str) -> String) -> Result<Located<String>> {
        let name = self.locate(s);
        if !is_identifier(&name.value) {
            let message = what(&name.value.escape_debug().to_string());
            return Err(Error::file(self.file, name.line, name.column, message, None));
        }
        Ok(name)
    }

    /// `[fmu.NAME.parameters]` or `[fmu.NAME.inputs]`, in file order.
    fn assignments(&self, table: BTreeMap<Spanned<String>, Spanned<toml::Value>>) -> Vec<Assignment> {
        let v = table.into_iter().map(|(k, v)| Assignment { name: self.locate(k), value: self.locate(v) });
        sorted(v.collect())
    }

    fn experiment(&self, raw: Spanned<RawExperiment>) -> Result<Experiment> {
        let ex_span = raw.span();
        let ex = raw.into_inner();
        let start = ex.start.as_ref().map(|s| *s.get_ref()).unwrap_or(0.0);
        let (stop, step) = (*ex.stop.get_ref(), *ex.step.get_ref());
        if !start.is_finite() {
            let s = ex.start.as_ref().map(|s| s.span()).unwrap_or(ex_span.clone());
            return Err(self.err(s, "experiment.start must be a finite number".into(), None));
        }
        if !stop.is_finite() || stop <= start {
            return Err(self.err(
                ex.stop.span(),
                format!("experiment.stop ({stop}) must be a finite time after experiment.start ({start})"),
                None,
            ));
        }
        self.check_step(ex.step.span(), start, stop, step)?;
        let tolerance = match &ex.tolerance {
            Some(t) if !(t.get_ref().is_finite() && *t.get_ref() > 0.0) => {
                return Err(self.err(t.span(), "experiment.tolerance must be positive".into(), None))
            }
            Some(t) => Some(*t.get_ref()),
            None => None,
        };
        let algorithm = match &ex.algorithm {
            None => Algorithm::GaussSeidel,
            Some(a) => {
                match parse_algorithm(a.get_ref()) {
                    Some(alg) => alg,
                    None => {
                        let other = a.get_ref().as_str();
                        return Err(self.err(
                        a.span(),
                        format!("unknown algorithm `{other}`: use \"gauss-seidel\", \"jacobi\" or \"adaptive\""),
                        suggest(other, ["gauss-seidel", "jacobi", "adaptive"]),
                    ));
                    }
                }
            }
        };
        let order = ex.order.map(|o| o.into_iter().map(|s| self.locate(s)).collect());
        let adaptive = match ex.adaptive {
            Some(a) => self.adaptive(a, step)?,
            None => AdaptiveSettings::default(),
        };
        let loc = self.lines.locate(ex_span, ());
        Ok(Experiment { start, stop, step, tolerance, algorithm, adaptive, order, loc })
    }

    /// `[experiment.adaptive]`: positive tolerances and steps, `h_min` below `h_max`.
    fn adaptive(&self, raw: Spanned<RawAdaptive>, step: f64) -> Result<AdaptiveSettings> {
        let a = raw.into_inner();
        let mut s = AdaptiveSettings::default();
        let positive = |v: &Option<Spanned<f64>>, key: &str, into: &mut f64| -> Result<()> {
            if let Some(x) = v {
                if !(x.get_ref().is_finite() && *x.get_ref() > 0.0) {
                    return Err(self.err(
                        x.span(),
                        format!("experiment.adaptive.{key} must be a positive number"),
                        None,
                    ));
                }
                *into = *x.get_ref();
            }
            Ok(())
        };
        positive(&a.rtol, "rtol", &mut s.rtol)?;
        positive(&a.atol, "atol", &mut s.atol)?;
        positive(&a.h_min, "h_min", &mut s.h_min)?;
        let mut h_max = step;
        positive(&a.h_max, "h_max", &mut h_max)?;
        s.h_max = a.h_max.is_some().then_some(h_max);
        let mut sync = 0.0;
        positive(&a.sync, "sync", &mut sync)?;
        s.sync = a.sync.is_some().then_some(sync);
        if s.h_min > h_max.min(step) {
            let at = a.h_min.as_ref().map(|x| x.span()).unwrap_or(0..0);
            return Err(self.err(
                at,
                format!(
                    "experiment.adaptive.h_min ({}) is above the largest step ({})",
                    s.h_min,
                    h_max.min(step)
                ),
                None,
            ));
        }
        for (name, t) in a.tolerances {
            let (span, t) = (t.span(), t.into_inner());
            let (rtol, atol) = (t.rtol.unwrap_or(s.rtol), t.atol.unwrap_or(s.atol));
            if !(rtol > 0.0 && atol > 0.0 && rtol.is_finite() && atol.is_finite()) {
                return Err(self.err(
                    span,
                    format!(
                        "experiment.adaptive.tolerances.\"{}\": rtol and atol must be positive",
                        name.get_ref()
                    ),
                    None,
                ));
            }
            s.tolerances.push((name.into_inner(), rtol, atol));
        }
        Ok(s)
    }

    /// The communication step: positive, within the run, resolved at the run's largest time and
    /// not making more than [`MAX_STEPS`] steps.
    fn check_step(&self, at: Range<usize>, start: f64, stop: f64, step: f64) -> Result<()> {
        if !(step.is_finite() && step > 0.0) {
            return Err(self.err(
                at,
                format!("experiment.step must be a positive communication step, not {step}"),
                None,
            ));
        }
        if step > stop - start {
            return Err(self.err(
                at,
                format!("experiment.step ({step}) is longer than the run ({})", stop - start),
                None,
            ));
        }
        // Communication points are start + k step: the step must be resolved at the run's
        // largest time (else points collide or the step taken differs from the one asked),
        // and the count must stay below a bound that an overflow or a typo cannot pass.
        let t_max = start.abs().max(stop.abs());
        let ulp = f64::from_bits(t_max.to_bits() + 1) - t_max;
        if step < ulp * STEP_RESOLUTION {
            return Err(self.err(
                at,
                // Short numbers: a time of 1e300 printed in full is 300 digits (issue 32 item 13).
                format!(
                    "experiment.step ({}) is below the time resolution at t = {} (a step there \
                     is represented to {ulp:e} s): use a step of at least {:e}",
                    readable(step),
                    readable(t_max),
                    ulp * STEP_RESOLUTION
                ),
                None,
            ));
        }
        let count = ((stop - start) / step).ceil();
        if count > MAX_STEPS as f64 {
            return Err(self.err(
                at,
                format!(
                    "experiment.step ({step}) makes {count:e} communication steps from {start} to {stop}, \
                     more than {MAX_STEPS:e}"
                ),
                None,
            ));
        }
        Ok(())
    }

    /// The `[fmu.NAME]` tables, in declaration order.
    fn fmus(&self, raw: BTreeMap<Spanned<String>, Spanned<RawFmu>>) -> Result<Vec<FmuEntry>> {
        let mut fmus = Vec::new();
        for (k, v) in raw {
            let name = self.identifier(k, |n| {
                format!(
                    "instance name `{n}` must be an ASCII identifier (letters, digits, `_`, `-`; \
                     starting with a letter or `_`)"
                )
            })?;
            let f = v.into_inner();
            fmus.push(FmuEntry {
                path: self.base.join(f.path.get_ref()),
                path_loc: self.lines.locate(f.path.span(), f.path.get_ref().clone()),
                name,
                parameters: self.assignments(f.parameters),
                inputs: self.assignments(f.inputs),
            });
        }
        // Declaration order (BTreeMap sorted them by name): it is the default stepping order
        // among independent instances, and the order of columns.
        fmus.sort_by_key(|f| (f.name.line, f.name.column));
        if fmus.is_empty() {
            return Err(Error::file(
                self.file,
                0,
                0,
                "the study declares no FMU: add a [fmu.NAME] table with a path",
                None,
            ));
        }
        Ok(fmus)
    }

    fn connections(&self, raw: RawConnections) -> Vec<Connection> {
        raw.0.into_iter().map(|(a, b)| Connection { from: self.locate(a), to: self.locate(b) }).collect()
    }

    fn record(&self, raw: Option<RawRecord>) -> Result<Record> {
        let Some(r) = raw else { return Ok(Record { variables: None, every: 1 }) };
        let every = match r.every {
            None => 1,
            Some(e) if *e.get_ref() >= 1 => *e.get_ref() as u64,
            Some(e) => {
                return Err(self.err(
                    e.span(),
                    format!("record.every must be at least 1, not {}", e.get_ref()),
                    None,
                ))
            }
        };
        let variables = r.variables.map(|v| v.into_iter().map(|s| self.locate(s)).collect());
        Ok(Record { variables, every })
    }

    /// `[parameters]`, in file order.
    fn shared(&self, raw: BTreeMap<Spanned<String>, Spanned<RawShared>>) -> Result<Vec<SharedParameter>> {
        let mut shared = Vec::new();
        for (k, v) in raw {
            let name = self.identifier(k, |n| {
                format!(
                    "[parameters] name `{n}` must be an identifier (letters, digits, `_`, `-`): it is \
                     not `instance.variable` but a name of its own, linked to variables by `to`"
                )
            })?;
            let span = v.span();
            let v = v.into_inner();
            if v.to.is_empty() {
                return Err(self.err(
                    span,
                    format!("[parameters] `{}` links to nothing: list the variables in `to`", name.value),
                    None,
                ));
            }
            let value = self.locate(v.value);
            let to = v.to.into_iter().map(|t| self.locate(t)).collect();
            shared.push(SharedParameter { name, value, to });
        }
        shared.sort_by_key(|p| (p.name.line, p.name.column));
        Ok(shared)
    }
}

/// An ASCII identifier: a letter or `_`, then letters, digits, `_` or `-`. Instance and shared
/// parameter names must be one: a `.` would split `instance.variable`, a newline would break
/// the CSV header, and Unicode spellings that normalise alike (NFC, NFD) would give two columns
/// that look the same.
fn is_identifier(s: &str) -> bool {
    s.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Logs a warning once per process: a study's findings are the same for each case of a sweep.
pub(crate) fn warn_once(message: &str) {
    static SEEN: std::sync::Mutex<Option<std::collections::HashSet<String>>> = std::sync::Mutex::new(None);
    let mut seen = SEEN.lock().unwrap_or_else(|e| e.into_inner());
    if seen.get_or_insert_with(Default::default).insert(message.to_string()) {
        log::warn!("{message}");
    }
}

fn sorted(mut v: Vec<Assignment>) -> Vec<Assignment> {
    v.sort_by_key(|a| (a.name.line, a.name.column));
    v
}

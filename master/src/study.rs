//! The TOML study file: FMUs, parameters, connections, algorithm, recording, output, sweeps.
//!
//! Parsing keeps the position of every name and value, so that checking the study against the
//! FMUs' model descriptions ([`Study::spec`]) can name the file, line and variable, and suggest
//! the closest existing name. Unknown keys are errors (a typo must not be silently ignored).

use crate::archive::{self, Limits};
pub use crate::cases::Case;
use crate::cases::{RawSweep, Sweep};
pub use crate::convert::convert_value;
use crate::error::{suggest, Error, Result};
pub use crate::located::Located;
use crate::located::{toml_error, Lines};
use crate::model_description::{readable, Causality, ModelDescription, ScalarVariable, Value};
pub use crate::order::topological_order;
use crate::signal::Signal;
use crate::system::{Algorithm, ConnectionSpec, InstanceSpec, SystemSpec, VarRef};
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

/// The most communication steps one run may take (about 3 hours at 10 us per step).
pub const MAX_STEPS: u64 = 1_000_000_000;

/// A step must span at least this many units in the last place of the run's times.
const STEP_RESOLUTION: f64 = 1e6;

/// One `instance.variable = value` assignment (parameters, sweep values).
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// `instance.variable`.
    pub name: Located<String>,
    pub value: Located<toml::Value>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FmuEntry {
    pub name: Located<String>,
    /// Resolved against the study file's folder.
    pub path: PathBuf,
    pub path_loc: Located<String>,
    /// Variable names here are without the instance prefix.
    pub parameters: Vec<Assignment>,
    /// `[fmu.NAME.inputs]`: inputs driven by signals of time (names without the prefix).
    pub inputs: Vec<Assignment>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    pub start: f64,
    pub stop: f64,
    pub step: f64,
    pub tolerance: Option<f64>,
    pub algorithm: Algorithm,
    pub order: Option<Vec<Located<String>>>,
    pub loc: Located<()>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    pub from: Located<String>,
    pub to: Located<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// `None`: all outputs of all instances.
    pub variables: Option<Vec<Located<String>>>,
    pub every: u64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    pub file: PathBuf,
    pub name: String,
    pub experiment: Experiment,
    /// In file order.
    pub fmus: Vec<FmuEntry>,
    pub connections: Vec<Connection>,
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
    pub name: Located<String>,
    pub value: Located<toml::Value>,
    /// `instance.variable` names, each set to `value`.
    pub to: Vec<Located<String>>,
}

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
    pub fmu: PathBuf,
    pub start: Option<f64>,
    /// Default: the FMU's DefaultExperiment, else 1 s.
    pub stop: Option<f64>,
    /// Default: the FMU's DefaultExperiment stepSize, else (stop - start) / 500 (fmpy's).
    pub step: Option<f64>,
    pub tolerance: Option<f64>,
    /// `name=value` (a TOML number, boolean or quoted string; any other text is a string).
    pub set: Vec<String>,
    /// `name=signal` (a TOML number or inline table, as in a study's [inputs]).
    pub inputs: Vec<String>,
    /// Variables to record (default: every output).
    pub record: Vec<String>,
    pub every: Option<u64>,
    /// Default: results/<FMU file stem>.
    pub out: Option<PathBuf>,
}

/// Where a `--set` or `--record` of `cosim run-single` came from, in messages.
pub const SINGLE_SOURCE: &str = "cosim run-single";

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

    /// Reads and parses a study file (structure only; [`Study::spec`] checks it against FMUs),
    /// or the study of an SSP ([`crate::ssp`]).
    pub fn load(file: &Path) -> Result<Study> {
        // An SSP (`.ssp` archive or `.ssd`) is run as the study it describes.
        if crate::ssp::is_ssp(file) {
            return crate::ssp::load(file, &Default::default());
        }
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
        let Some(sweep) = &self.sweep else { return Ok(()) };
        let checker = Checker { study: self, mds };
        for a in sweep.fixed_assignments() {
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
            for k in 0..sweep.runs_per_point().min(sweep.len()) {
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
            Some(a) => match a.get_ref().as_str() {
                "gauss-seidel" | "gauss_seidel" | "gaussseidel" => Algorithm::GaussSeidel,
                "jacobi" => Algorithm::Jacobi,
                other => {
                    return Err(self.err(
                        a.span(),
                        format!("unknown algorithm `{other}`: use \"gauss-seidel\" or \"jacobi\""),
                        suggest(other, ["gauss-seidel", "jacobi"]),
                    ))
                }
            },
        };
        let order = ex.order.map(|o| o.into_iter().map(|s| self.locate(s)).collect());
        Ok(Experiment { start, stop, step, tolerance, algorithm, order, loc: self.lines.locate(ex_span, ()) })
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
                format!(
                    "experiment.step ({step}) is below the time resolution at t = {t_max} (a step there \
                     is represented to {ulp:e} s): use a step of at least {:e}",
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

/// `name = start` pairs as text, consecutive indices with one start value folded:
/// `pin[5].force`..`pin[8].force` at 0 become `pin[5..8].force = 0`.
fn fold_indices(vars: &[(String, String)]) -> Vec<String> {
    // (prefix, first index, last index, suffix, start)
    let mut runs: Vec<(String, u64, u64, String, String)> = Vec::new();
    let mut out: Vec<Option<usize>> = Vec::new();
    let mut plain = Vec::new();
    for (name, start) in vars {
        let split = name.find('[').and_then(|a| {
            let b = a + name[a..].find(']')?;
            let k: u64 = name[a + 1..b].parse().ok()?;
            Some((name[..a].to_string(), k, name[b + 1..].to_string()))
        });
        match split {
            Some((pre, k, suf)) => {
                if let Some(r) =
                    runs.iter_mut().find(|r| r.0 == pre && r.3 == suf && r.4 == *start && r.2 + 1 == k)
                {
                    r.2 = k;
                } else {
                    runs.push((pre, k, k, suf, start.clone()));
                    out.push(Some(runs.len() - 1));
                }
            }
            None => {
                plain.push(format!("{name} = {start}"));
                out.push(None);
            }
        }
    }
    let mut plain = plain.into_iter();
    out.into_iter()
        .filter_map(|o| match o {
            Some(r) => {
                let (pre, a, b, suf, start) = &runs[r];
                Some(if a == b {
                    format!("{pre}[{a}]{suf} = {start}")
                } else {
                    format!("{pre}[{a}..{b}]{suf} = {start}")
                })
            }
            None => plain.next(),
        })
        .collect()
}

/// Logs a warning once per process: a study's findings are the same for each case of a sweep.
pub fn warn_once(message: &str) {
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

// ---- checking against the FMUs ----------------------------------------------------------

/// The inputs fed by a connection (by alias set), with the connection.
type Fed<'a> = HashMap<VarRef, &'a Connection>;

struct Checker<'a> {
    study: &'a Study,
    mds: &'a HashMap<String, Arc<ModelDescription>>,
}

impl Checker<'_> {
    fn err<T>(&self, loc: &Located<T>, msg: String, hint: Option<String>) -> Error {
        Error::file(&self.study.file, loc.line, loc.column, msg, hint)
    }

    fn instance_index(&self, name: &Located<String>, inst: &str) -> Result<usize> {
        self.study.fmus.iter().position(|f| f.name.value == inst).ok_or_else(|| {
            self.err(
                name,
                format!("unknown FMU instance `{inst}` in `{}`", name.value),
                suggest(inst, self.study.fmus.iter().map(|f| f.name.value.as_str())),
            )
        })
    }

    /// Resolves `instance.variable`.
    fn resolve(&self, name: &Located<String>) -> Result<VarRef> {
        let Some((inst, var)) = name.value.split_once('.') else {
            // A [parameters] name stands for its first variable (a sweep checks its values so).
            if let Some(p) = self.shared(&name.value) {
                return self.resolve(&p.to[0]);
            }
            return Err(self.err(
                name,
                format!("`{}` must be `instance.variable` (or a name in [parameters])", name.value),
                suggest(&name.value, self.study.shared.iter().map(|p| p.name.value.as_str())),
            ));
        };
        let i = self.instance_index(name, inst)?;
        self.var_in(name, i, var, true)
    }

    /// The variable standing for `r`'s alias set (FMI 2.0: names sharing a value reference
    /// are one value, so "fed once" holds per set).
    fn alias_base(&self, r: VarRef) -> VarRef {
        let md = &self.mds[&self.study.fmus[r.instance].name.value];
        VarRef { variable: md.alias_base(r.variable), ..r }
    }

    /// Variable `var` of instance `i`; `qualified`: the name was written `instance.variable`
    /// (the hint is then qualified too), else inside the instance's own table.
    fn var_in(&self, name: &Located<String>, i: usize, var: &str, qualified: bool) -> Result<VarRef> {
        let inst = &self.study.fmus[i].name.value;
        let md = &self.mds[inst];
        match md.variables.iter().position(|v| v.name == var) {
            Some(v) => Ok(VarRef { instance: i, variable: v }),
            None => {
                // `rotor.drive.torque` inside [fmu.rotor.parameters]: the prefix is the problem.
                if let Some(bare) = var.strip_prefix(&format!("{inst}.")).filter(|b| md.variable(b).is_some())
                {
                    return Err(self.err(
                        name,
                        format!(
                            "FMU instance `{inst}` has no variable `{var}`: inside [fmu.{inst}.parameters] \
                             variables are named without the instance"
                        ),
                        Some(format!("write `\"{bare}\"`")),
                    ));
                }
                let hint = suggest(var, md.names());
                let hint =
                    if qualified { hint.map(|h| h.replacen('`', &format!("`{inst}."), 1)) } else { hint };
                Err(self.err(name, format!("FMU instance `{inst}` has no variable `{var}`"), hint))
            }
        }
    }

    /// The `[parameters]` entry named `name`.
    fn shared(&self, name: &str) -> Option<&SharedParameter> {
        self.study.shared.iter().find(|p| p.name.value == name)
    }

    /// A variable's numeric value in the study: its parameter there (or the [parameters] value
    /// linked to it), else its start value.
    fn base_value(&self, r: VarRef) -> Option<f64> {
        let f = &self.study.fmus[r.instance];
        let var = self.var(r);
        let linked = self.study.shared.iter().find(|p| p.to.iter().any(|t| self.resolve(t).ok() == Some(r)));
        if let Some(p) = linked {
            return p.value.value.as_float().or_else(|| p.value.value.as_integer().map(|i| i as f64));
        }
        match f.parameters.iter().find(|a| a.name.value == var.name) {
            Some(a) => a.value.value.as_float().or_else(|| a.value.value.as_integer().map(|i| i as f64)),
            None => var.start.as_ref()?.as_f64(),
        }
    }

    fn var(&self, r: VarRef) -> &ScalarVariable {
        &self.mds[&self.study.fmus[r.instance].name.value].variables[r.variable]
    }

    fn full(&self, r: VarRef) -> String {
        format!("{}.{}", self.study.fmus[r.instance].name.value, self.var(r).name)
    }

    fn assignment(&self, a: &Assignment, r: VarRef) -> Result<Value> {
        let var = self.var(r);
        if !var.settable_before_init() {
            return Err(self.err(
                &a.name,
                format!(
                    "`{}` cannot be set: it is {} (causality {}, variability {}); only parameters and inputs can be given values",
                    self.full(r),
                    match var.causality {
                        Causality::Output => "an output",
                        Causality::CalculatedParameter => "a calculated parameter",
                        Causality::Local => "a local variable",
                        _ => "not settable",
                    },
                    var.causality,
                    var.variability
                ),
                None,
            ));
        }
        let value = convert_value(var, &a.value.value).map_err(|m| self.err(&a.value, m, None))?;
        // The FMU's own min/max, before anything is instantiated: a value out of range fails
        // here with the file and line, not at fmi2ExitInitializationMode.
        let x = match value {
            Value::Real(x) => Some(x),
            Value::Integer(i) => Some(f64::from(i)),
            _ => None,
        };
        if let Some(x) = x {
            if var.min.is_some_and(|lo| x < lo) || var.max.is_some_and(|hi| x > hi) {
                let bound = |b: Option<f64>, none: f64| crate::model_description::readable(b.unwrap_or(none));
                let (lo, hi) = (bound(var.min, f64::NEG_INFINITY), bound(var.max, f64::INFINITY));
                return Err(self.err(
                    &a.value,
                    format!(
                        "`{}` = {x} is outside its range [{lo}, {hi}] (min and max of its model description)",
                        self.full(r)
                    ),
                    None,
                ));
            }
        }
        Ok(value)
    }

    /// The runnable system: connections, values, signals, stepping order and recorded variables,
    /// each checked against the model descriptions, with `overrides` (a case) applied last.
    fn spec(&self, overrides: &[Assignment]) -> Result<SystemSpec> {
        let st = self.study;
        let mut instances: Vec<InstanceSpec> = st
            .fmus
            .iter()
            .map(|f| InstanceSpec {
                name: f.name.value.clone(),
                path: f.path.clone(),
                md: self.mds[&f.name.value].clone(),
                parameters: Vec::new(),
            })
            .collect();
        let mut warnings = Vec::new();
        let (fed, connections) = self.connections(&mut warnings)?;
        let set = self.values(&fed, overrides, &mut instances)?;
        let signals = self.signals(&fed, &set)?;
        for w in self
            .linked_differences(&instances)
            .into_iter()
            .chain(self.idle_inputs(&fed, &instances, &signals))
        {
            warn_once(&w);
            warnings.push(w);
        }
        let order = self.order(&connections)?;
        let record = self.record()?;
        let mut spec = SystemSpec {
            instances,
            connections,
            algorithm: st.experiment.algorithm,
            order,
            start: st.experiment.start,
            stop: st.experiment.stop,
            step: st.experiment.step,
            tolerance: st.experiment.tolerance,
            record,
            record_every: st.record.every,
            signals,
            warnings,
        };
        if let Some(w) = self.fixed_step_warning(&spec) {
            warn_once(&w);
            spec.warnings.push(w);
        }
        Ok(spec)
    }

    /// The connections, each from an output (or a calculated parameter) to an input of the
    /// same base type, no input fed twice; and which input (by alias set) each one feeds.
    fn connections(&self, warnings: &mut Vec<String>) -> Result<(Fed<'_>, Vec<ConnectionSpec>)> {
        let st = self.study;
        let mut fed: Fed = HashMap::new();
        let mut connections = Vec::new();
        for c in &st.connections {
            let from = self.resolve(&c.from)?;
            let to = self.resolve(&c.to)?;
            let (fv, tv) = (self.var(from), self.var(to));
            let calculated = fv.causality == Causality::CalculatedParameter;
            if fv.causality != Causality::Output && !calculated {
                return Err(self.err(
                    &c.from,
                    format!(
                        "`{}` is {} (causality {}), not an output: a connection reads `\"output\" = \"input\"`",
                        c.from.value,
                        if fv.causality == Causality::Input { "an input" } else { "not an output" },
                        fv.causality
                    ),
                    None,
                ));
            }
            // A calculated parameter may also feed a parameter: its value is passed once, in
            // initialization mode (as libcosim does), since a parameter is not set while stepping.
            let into_parameter =
                calculated && tv.causality == Causality::Parameter && tv.settable_before_init();
            if tv.causality != Causality::Input && !into_parameter {
                return Err(self.err(
                    &c.to,
                    format!(
                        "`{}` is not an input (causality {}): a connection reads `\"output\" = \"input\"`{}",
                        c.to.value,
                        tv.causality,
                        if tv.causality == Causality::Parameter {
                            " (a parameter can be fed by a calculated parameter only, at initialization)"
                        } else {
                            ""
                        }
                    ),
                    None,
                ));
            }
            if from.instance == to.instance {
                warnings.push(format!(
                    "line {}: `{}` feeds an input of its own instance (applied with one step of delay)",
                    c.from.line, c.from.value
                ));
            }
            if fv.ty.base() != tv.ty.base() {
                return Err(self.err(
                    &c.to,
                    format!(
                        "type mismatch: `{}` is {} but `{}` is {}",
                        c.from.value, fv.ty, c.to.value, tv.ty
                    ),
                    None,
                ));
            }
            if fv.unit != tv.unit {
                let w = format!(
                    "{}:{}: unit mismatch: `{}` is in {} but `{}` is in {}",
                    st.file.display(),
                    c.to.line,
                    c.from.value,
                    fv.unit.as_deref().unwrap_or("(no unit)"),
                    c.to.value,
                    tv.unit.as_deref().unwrap_or("(no unit)")
                );
                warn_once(&w);
                warnings.push(w);
            }
            if let Some(prev) = fed.insert(self.alias_base(to), c) {
                let alias = if prev.to.value != c.to.value {
                    format!(
                        " (`{}` is an alias of `{}`: the same value reference)",
                        c.to.value, prev.to.value
                    )
                } else {
                    String::new()
                };
                return Err(self.err(
                    &c.to,
                    format!(
                        "input `{}` is fed twice: by `{}` (line {}) and by `{}`{alias}",
                        c.to.value, prev.from.value, prev.from.line, c.from.value
                    ),
                    None,
                ));
            }
            connections.push(ConnectionSpec { from, to, base: fv.ty.base() });
        }

        Ok((fed, connections))
    }

    /// Parameters, the [parameters] values linked to variables, then the case's overrides, into
    /// `instances`; returns where each variable set is in its instance's parameters.
    fn values(
        &self,
        fed: &Fed<'_>,
        overrides: &[Assignment],
        instances: &mut [InstanceSpec],
    ) -> Result<HashMap<VarRef, usize>> {
        let st = self.study;
        let mut set_at: HashMap<VarRef, usize> = HashMap::new();
        let mut apply = |r: VarRef, value: Value| {
            let params = &mut instances[r.instance].parameters;
            match set_at.get(&r) {
                Some(&k) => params[k].1 = value,
                None => {
                    set_at.insert(r, params.len());
                    params.push((r.variable, value));
                }
            }
        };
        let mut set_in: HashMap<VarRef, &Assignment> = HashMap::new();
        for (i, f) in st.fmus.iter().enumerate() {
            for a in &f.parameters {
                let r = self.var_in(&a.name, i, &a.name.value, false)?;
                self.not_connected(fed, r, &a.name)?;
                let v = self.assignment(a, r)?;
                set_in.insert(self.alias_base(r), a);
                apply(r, v);
            }
        }
        let mut linked: HashMap<VarRef, &SharedParameter> = HashMap::new();
        for p in &st.shared {
            for t in &p.to {
                let r = self.resolve(t)?;
                self.not_connected(fed, r, t)?;
                if let Some(a) = set_in.get(&self.alias_base(r)) {
                    return Err(self.err(
                        t,
                        format!(
                            "`{}` gets its value from [parameters] `{}` and also from line {}: give it once",
                            t.value, p.name.value, a.name.line
                        ),
                        None,
                    ));
                }
                if let Some(q) = linked.insert(self.alias_base(r), p) {
                    return Err(self.err(
                        t,
                        format!(
                            "`{}` is linked to [parameters] `{}` and `{}` (line {}): link it once",
                            t.value, p.name.value, q.name.value, q.name.line
                        ),
                        None,
                    ));
                }
                apply(r, self.linked_value(t, &p.value, r)?);
            }
        }
        for a in overrides {
            if let Some(p) = self.shared(&a.name.value) {
                for t in &p.to {
                    let r = self.resolve(t)?;
                    apply(r, self.linked_value(t, &a.value, r)?);
                }
                continue;
            }
            let r = self.resolve(&a.name)?;
            self.not_connected(fed, r, &a.name)?;
            apply(r, self.assignment(a, r)?);
        }
        Ok(set_at)
    }

    /// The value of `[parameters]` (or of a case's override of it) for the linked variable `t`.
    fn linked_value(&self, t: &Located<String>, value: &Located<toml::Value>, r: VarRef) -> Result<Value> {
        self.assignment(&Assignment { name: t.clone(), value: value.clone() }, r)
    }

    /// `[fmu.NAME.inputs]`: inputs driven by signals of time, not also connected or given a value.
    fn signals(&self, fed: &Fed<'_>, set_at: &HashMap<VarRef, usize>) -> Result<Vec<(VarRef, Signal)>> {
        let st = self.study;
        let mut signals: Vec<(VarRef, Signal)> = Vec::new();
        let dir = st.file.parent().unwrap_or(Path::new("."));
        for (i, f) in st.fmus.iter().enumerate() {
            for a in &f.inputs {
                let r = self.var_in(&a.name, i, &a.name.value, false)?;
                let var = self.var(r);
                if !var.settable_while_stepping() {
                    return Err(self.err(
                        &a.name,
                        format!(
                            "`{}` is not an input (causality {}, variability {}): only inputs and tunable \
                             parameters follow a signal",
                            self.full(r),
                            var.causality,
                            var.variability
                        ),
                        None,
                    ));
                }
                self.not_connected(fed, r, &a.name)?;
                if set_at.contains_key(&r) {
                    return Err(self.err(
                        &a.name,
                        format!(
                            "`{}` follows a signal here and is also given a value (in parameters, \
                             [parameters] or the case): give it one or the other",
                            self.full(r)
                        ),
                        None,
                    ));
                }
                if let Some((_, _)) = signals.iter().find(|(q, _)| self.alias_base(*q) == self.alias_base(r))
                {
                    return Err(self.err(&a.name, format!("`{}` follows two signals", self.full(r)), None));
                }
                let sig = Signal::from_toml(&a.value.value, dir)
                    .and_then(|sig| crate::signal::check_for(var, &sig).map(|_| sig))
                    .map_err(|m| self.err(&a.value, format!("input `{}`: {m}", self.full(r)), None))?;
                signals.push((r, sig));
            }
        }
        Ok(signals)
    }

    /// A case may set one variable of a linked group apart from the others: say so.
    fn linked_differences(&self, instances: &[InstanceSpec]) -> Vec<String> {
        let st = self.study;
        let mut warnings = Vec::new();
        for p in &st.shared {
            let values: Vec<(&str, Value)> =
                p.to.iter()
                    .filter_map(|t| {
                        let r = self.resolve(t).ok()?;
                        let v = instances[r.instance].parameters.iter().find(|(v, _)| *v == r.variable)?;
                        Some((t.value.as_str(), v.1.clone()))
                    })
                    .collect();
            let key = |v: &Value| v.as_f64().map_or_else(|| v.to_string(), |x| x.to_bits().to_string());
            if values.windows(2).any(|w| key(&w[0].1) != key(&w[1].1)) {
                let list: Vec<String> = values.iter().map(|(n, v)| format!("`{n}` = {v}")).collect();
                let w = format!(
                    "{}:{}: the variables linked by [parameters] `{}` differ in this case: {} \
                     (set `{}` to change them together)",
                    st.file.display(),
                    p.name.line,
                    p.name.value,
                    list.join(", "),
                    p.name.value
                );
                warnings.push(w);
            }
        }
        warnings
    }

    /// The stepping order: experiment.order, else declaration order (Jacobi) or the
    /// connections' topological order (Gauss-Seidel).
    fn order(&self, connections: &[ConnectionSpec]) -> Result<Vec<usize>> {
        let st = self.study;
        let n = st.fmus.len();
        let order = match (&st.experiment.order, st.experiment.algorithm) {
            (Some(o), _) => self.given_order(o)?,
            (None, Algorithm::Jacobi) => (0..n).collect(),
            (None, Algorithm::GaussSeidel) => topological_order(n, connections).map_err(|cycle| {
                let names: Vec<&str> = cycle.iter().map(|&i| st.fmus[i].name.value.as_str()).collect();
                Error::file(
                    &st.file,
                    st.experiment.loc.line,
                    st.experiment.loc.column,
                    format!(
                        "the connections form a cycle {}: Gauss-Seidel cannot derive an order from them",
                        names.join(" -> ")
                    ),
                    Some(format!(
                        "give one with experiment.order = [{}] (an input fed by a later instance gets the previous step's value), or use algorithm = \"jacobi\"",
                        names[..names.len() - 1].iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ")
                    )),
                )
            })?,
        };
        Ok(order)
    }

    /// experiment.order: every instance once.
    fn given_order(&self, o: &[Located<String>]) -> Result<Vec<usize>> {
        let st = self.study;
        let n = st.fmus.len();
        let mut seen = vec![false; n];
        let mut order = Vec::with_capacity(n);
        for name in o {
            let i = self.instance_index(name, &name.value)?;
            if seen[i] {
                return Err(self.err(
                    name,
                    format!("`{}` appears twice in experiment.order", name.value),
                    None,
                ));
            }
            seen[i] = true;
            order.push(i);
        }
        let missing: Vec<&str> =
            (0..n).filter(|&i| !seen[i]).map(|i| st.fmus[i].name.value.as_str()).collect();
        if !missing.is_empty() {
            let loc = o
                .first()
                .map(|l| (l.line, l.column))
                .unwrap_or((st.experiment.loc.line, st.experiment.loc.column));
            return Err(Error::file(
                &st.file,
                loc.0,
                loc.1,
                format!("experiment.order leaves out {}", missing.join(", ")),
                None,
            ));
        }
        Ok(order)
    }

    /// The recorded variables: the listed ones (`instance.*` for all its outputs), else every
    /// output.
    fn record(&self) -> Result<Vec<VarRef>> {
        let st = self.study;
        let mut record = Vec::new();
        let push = |r: VarRef, record: &mut Vec<VarRef>| {
            if !record.contains(&r) {
                record.push(r);
            }
        };
        match &st.record.variables {
            None => {
                for (i, f) in st.fmus.iter().enumerate() {
                    for (v, var) in self.mds[&f.name.value].variables.iter().enumerate() {
                        if var.causality == Causality::Output {
                            push(VarRef { instance: i, variable: v }, &mut record);
                        }
                    }
                }
            }
            Some(list) => {
                for name in list {
                    if let Some(inst) = name.value.strip_suffix(".*") {
                        let i = self.instance_index(name, inst)?;
                        for (v, var) in self.mds[inst].variables.iter().enumerate() {
                            if var.causality == Causality::Output {
                                push(VarRef { instance: i, variable: v }, &mut record);
                            }
                        }
                        continue;
                    }
                    let r = self.resolve(name)?;
                    push(r, &mut record);
                }
            }
        }

        Ok(record)
    }

    /// The inputs that no connection feeds and the study gives no value: they keep their start
    /// value for the whole run. One line, by instance, index runs folded (`pin[5..8].force`).
    fn idle_inputs(
        &self,
        fed: &Fed<'_>,
        instances: &[InstanceSpec],
        signals: &[(VarRef, Signal)],
    ) -> Option<String> {
        let mut parts = Vec::new();
        let mut total = 0;
        for (i, is) in instances.iter().enumerate() {
            let set: std::collections::HashSet<usize> = is
                .parameters
                .iter()
                .map(|(v, _)| *v)
                .chain(signals.iter().filter(|(r, _)| r.instance == i).map(|(r, _)| r.variable))
                .map(|v| is.md.alias_base(v))
                .collect();
            let idle: Vec<(String, String)> = is
                .md
                .variables
                .iter()
                .enumerate()
                .filter(|(v, var)| {
                    var.causality == Causality::Input
                        && is.md.alias_base(*v) == *v
                        && !set.contains(v)
                        && !fed.contains_key(&VarRef { instance: i, variable: *v })
                })
                .map(|(_, var)| {
                    let start = match &var.start {
                        Some(Value::Real(x)) => readable(*x),
                        Some(v) => v.to_string(),
                        None => "no start".into(),
                    };
                    (var.name.clone(), start)
                })
                .collect();
            if idle.is_empty() {
                continue;
            }
            total += idle.len();
            parts.push(format!("{}: {}", is.name, fold_indices(&idle).join(", ")));
        }
        (total > 0).then(|| {
            format!(
                "{}: {total} input{} neither connected nor given a value keep{} their start value: {}",
                self.study.file.display(),
                if total == 1 { "" } else { "s" },
                if total == 1 { "s" } else { "" },
                parts.join("; ")
            )
        })
    }

    /// An FMU that cannot take a variable communication step gets no shorter last step: when
    /// the step does not divide the run, it ends at the last full step, with this warning.
    fn fixed_step_warning(&self, spec: &SystemSpec) -> Option<String> {
        let fixed = spec.fixed_step_instances();
        if fixed.is_empty() {
            return None;
        }
        let (n, _) = spec.steps();
        let end = spec.start + n as f64 * spec.step;
        if spec.stop - end <= 1e-9 * spec.step {
            return None;
        }
        let ex = &self.study.experiment;
        Some(format!(
            "{}:{}: {} cannot take a variable communication step (canHandleVariableCommunicationStepSize=\"false\"): \
             the run ends at t = {}, the last whole step of {} before stop = {}; a step that divides the \
             interval reaches stop",
            self.study.file.display(),
            ex.loc.line,
            fixed.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", "),
            readable(end),
            readable(spec.step),
            readable(spec.stop)
        ))
    }

    fn not_connected(&self, fed: &Fed<'_>, r: VarRef, name: &Located<String>) -> Result<()> {
        if let Some(c) = fed.get(&self.alias_base(r)) {
            return Err(self.err(
                name,
                format!(
                    "`{}` is fed by the connection from `{}` (line {}), so it cannot also be given a value",
                    self.full(r),
                    c.from.value,
                    c.from.line
                ),
                None,
            ));
        }
        Ok(())
    }
}

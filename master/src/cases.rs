//! The cases of a sweep, built lazily from their index: a grid (`[sweep.values]`, the product
//! of the listed values), explicit cases (`[[sweep.case]]`), or random ensembles
//! (`mode = "monte-carlo" | "latin-hypercube" | "sobol"`, `[sweep.random]`), optionally at every
//! grid point. Nothing is built per case up front, so a million-case sweep costs no memory
//! until a case runs, and case k is the same on every shard and every machine.
//!
//! Case k of a random sweep is run `k % R` of the design at grid point `k / R` (R runs per grid
//! point). Every grid point uses the same random draws (common random numbers), so a difference
//! between two grid points is not blurred by different samples.

use crate::error::{suggest, Error, Result};
use crate::located::{Lines, Located};
use crate::sampling::{Design, Distribution, Draw, Sampler, SOBOL_MAX_SAMPLES, SOBOL_MAX_VARIABLES};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use toml::Spanned;

/// One `instance.variable = value` assignment (parameters, sweep values).
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// `instance.variable`.
    pub name: Located<String>,
    /// The value, as written.
    pub value: Located<toml::Value>,
}

/// The column that names the point of an ensemble at `[[sweep.case]]` points.
pub const POINT: &str = "point";

/// The most cases one sweep may have (any mode).
pub(crate) const MAX_CASES: usize = 1_000_000;

/// One case of a sweep: a name and the values it sets on top of the base study.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Its name: the column `name` of the sweep table and its folder.
    pub name: String,
    /// What it sets, in file order.
    pub values: Vec<Assignment>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSweep {
    mode: Option<Spanned<String>>,
    samples: Option<Spanned<i64>>,
    seed: Option<Spanned<i64>>,
    #[serde(default)]
    values: BTreeMap<Spanned<String>, Spanned<Vec<Spanned<toml::Value>>>>,
    #[serde(default)]
    random: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
    #[serde(default)]
    case: Vec<Spanned<RawCase>>,
}

#[derive(Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCase {
    name: Option<String>,
    #[serde(default)]
    values: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
}

/// A random variable of an ensemble.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomVar {
    /// `instance.variable`.
    pub name: Located<String>,
    /// What it is drawn from.
    pub dist: Distribution,
    /// The value a `perturb` is added to (see `Sweep::bind_bases`).
    pub base: Option<f64>,
}

#[derive(Debug, Clone)]
enum Kind {
    /// The grid alone.
    Product,
    Cases(Vec<Case>),
    /// `points`: explicit grid points (`[[sweep.case]]`), else the grid of `[sweep.values]`.
    Random {
        sampler: Sampler,
        vars: Vec<RandomVar>,
        points: Vec<Case>,
    },
}

/// The cases of a study's `[sweep]`.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Grid axes in file order; the last varies fastest.
    grid: Vec<(Located<String>, Vec<Located<toml::Value>>)>,
    kind: Kind,
    seed: u64,
    len: usize,
    /// Where `[sweep]` starts, for messages about the sweep as a whole.
    pub loc: Located<()>,
}

impl PartialEq for Sweep {
    fn eq(&self, other: &Sweep) -> bool {
        self.len == other.len && (0..self.len.min(64)).all(|k| self.case(k) == other.case(k))
    }
}

impl Sweep {
    pub(crate) fn parse(s: RawSweep, file: &Path, lines: &Lines) -> Result<Sweep> {
        let mode_name = s
            .mode
            .as_ref()
            .map(|m| m.get_ref().clone())
            .unwrap_or_else(|| if s.case.is_empty() { "product" } else { "cases" }.to_string());
        let anchor = s.anchor();
        let loc = lines.locate(anchor..anchor, ());
        let design = design_of(&mode_name, file, &loc)?;
        if design.is_none() {
            s.refuse_random_keys(&mode_name, file, lines)?;
        }
        let RawSweep { samples, seed, values, random, case, .. } = s;
        let grid = parse_grid(values, file, lines)?;
        let grid_size = grid_size(&grid, file, &loc)?;
        let seed = match &seed {
            None => 0,
            Some(x) if *x.get_ref() >= 0 => *x.get_ref() as u64,
            Some(x) => {
                return Err(file_err(
                    file,
                    &lines.locate(x.span(), ()),
                    "sweep.seed must be a non-negative integer".into(),
                ))
            }
        };
        if mode_name == "product" && grid.is_empty() {
            return Err(file_err(file, &loc, "the sweep has no [sweep.values]".into()));
        }
        // Named cases with a grid: every case at every grid point.
        let named = if case.is_empty() && mode_name != "cases" {
            None
        } else {
            let cases = parse_cases(case.clone(), file, lines, &loc)?;
            check_cross(&cases, &grid, file)?;
            Some(cases)
        };
        let (kind, per_point) = match (named, design) {
            (Some(cases), None) => (Kind::Cases(cases), 1),
            (_, None) => {
                if grid.is_empty() {
                    return Err(file_err(file, &loc, "the sweep has no [sweep.values]".into()));
                }
                (Kind::Product, 1)
            }
            (named, Some(design)) => {
                let vars = parse_random(random, &grid, &case, file, lines)?;
                if vars.is_empty() {
                    return Err(file_err(
                        file,
                        &loc,
                        format!("sweep.mode = \"{mode_name}\" needs a [sweep.random] table"),
                    ));
                }
                let ensemble = Ensemble { design, mode_name: &mode_name, vars: vars.len() };
                let (samples, per) = ensemble.runs(samples.as_ref(), file, lines, &loc)?;
                let sampler = Sampler::new(design, samples, vars.len(), seed);
                (Kind::Random { sampler, vars, points: named.unwrap_or_default() }, per)
            }
        };
        let len = case_count(&kind, grid_size, per_point, file, &loc)?;
        Ok(Sweep { grid, kind, seed, len, loc })
    }

    /// Number of cases.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the sweep has no case.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The random design, if this is an ensemble.
    pub fn design(&self) -> Option<Design> {
        match &self.kind {
            Kind::Random { sampler, .. } => Some(sampler.design()),
            _ => None,
        }
    }

    /// The seed of the random design (`[sweep] seed`).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The random variables (ensembles), in file order.
    pub fn random(&self) -> &[RandomVar] {
        match &self.kind {
            Kind::Random { vars, .. } => vars,
            _ => &[],
        }
    }

    /// Runs per grid point (1 without a random design).
    pub fn runs_per_point(&self) -> usize {
        match &self.kind {
            Kind::Random { sampler, .. } => sampler.runs(),
            _ => 1,
        }
    }

    /// The names of the grid's variables (the statistics' grouping columns), in file order.
    /// Explicit cases and pure grids have none: every case is its own point.
    pub fn grid_columns(&self) -> Vec<String> {
        match &self.kind {
            Kind::Random { points, .. } if !points.is_empty() => vec![POINT.into()],
            Kind::Random { .. } => self.grid.iter().map(|(n, _)| n.value.clone()).collect(),
            _ => Vec::new(),
        }
    }

    /// The grid point of case `k` and its values as written in the study.
    pub fn grid_point(&self, k: usize) -> (usize, Vec<String>) {
        let point = k / self.runs_per_point();
        if let Kind::Random { points, .. } = &self.kind {
            if !points.is_empty() {
                return (point, vec![self.point(point).name]);
            }
        }
        let picks = picks(&self.grid, point);
        (point, self.grid.iter().zip(picks).map(|((_, vals), p)| cell(&vals[p].value)).collect())
    }

    /// Every variable a case may set, in the order of `sweep.csv`'s value columns.
    pub(crate) fn value_columns(&self) -> Vec<String> {
        let mut cols: Vec<String> = self.grid.iter().map(|(n, _)| n.value.clone()).collect();
        if matches!(&self.kind, Kind::Random { points, .. } if !points.is_empty()) {
            // An ensemble at named points: the point is a column of its own (the grouping of
            // statistics.csv), before the values the point sets.
            cols.push(POINT.into());
        }
        let explicit = match &self.kind {
            Kind::Cases(cases) | Kind::Random { points: cases, .. } => &cases[..],
            Kind::Product => &[],
        };
        let mut seen: std::collections::HashSet<&str> = std::collections::HashSet::new();
        for a in explicit.iter().flat_map(|c| &c.values) {
            if seen.insert(&a.name.value) {
                cols.push(a.name.value.clone());
            }
        }
        if let Kind::Random { vars, .. } = &self.kind {
            cols.extend(vars.iter().map(|v| v.name.value.clone()));
        }
        cols
    }

    /// Every distinct (name, value) a case can set, except the random draws: checked once
    /// against the FMUs before any case runs.
    pub(crate) fn fixed_assignments(&self) -> Vec<Assignment> {
        let mut out: Vec<Assignment> = self
            .grid
            .iter()
            .flat_map(|(n, vals)| vals.iter().map(|v| Assignment { name: n.clone(), value: v.clone() }))
            .collect();
        if let Kind::Cases(cases) | Kind::Random { points: cases, .. } = &self.kind {
            out.extend(cases.iter().flat_map(|c| c.values.iter().cloned()));
        }
        out
    }

    /// Sets the base values that `perturb` variables are drawn around; `base` gives a
    /// variable's value in the study (its parameter, else the FMU's start value).
    pub(crate) fn bind_bases(&mut self, base: impl Fn(&str) -> Option<f64>, file: &Path) -> Result<()> {
        if let Kind::Random { vars, .. } = &mut self.kind {
            for v in vars.iter_mut().filter(|v| matches!(v.dist, Distribution::Perturb { .. })) {
                v.base = Some(base(&v.name.value).ok_or_else(|| {
                    Error::file(
                        file,
                        v.name.line,
                        v.name.column,
                        format!(
                            "`{}` has no numeric value to perturb (no parameter and no start value)",
                            v.name.value
                        ),
                        None,
                    )
                })?);
            }
        }
        Ok(())
    }

    /// Case `k` (0 <= k < len()).
    pub fn case(&self, k: usize) -> Case {
        assert!(k < self.len, "case {k} of {}", self.len);
        let (point, run) = (k / self.runs_per_point(), k % self.runs_per_point());
        let Case { name: grid_name, mut values } = self.point(point);
        match &self.kind {
            Kind::Product | Kind::Cases(_) => Case { name: grid_name, values },
            Kind::Random { sampler, vars, .. } => {
                for (v, u) in vars.iter().zip(sampler.point(run)) {
                    let value = match v.dist.quantile(u) {
                        Draw::Number(x) => toml::Value::Float(x),
                        Draw::Value(x) => x,
                        Draw::Offset(d) => toml::Value::Float(v.base.unwrap_or(0.0) + d),
                    };
                    let at = Located { value, line: v.name.line, column: v.name.column };
                    values.push(Assignment { name: v.name.clone(), value: at });
                }
                let name = if grid_name.is_empty() {
                    format!("sample={run}")
                } else {
                    format!("{grid_name},sample={run}")
                };
                Case { name, values }
            }
        }
    }
}

impl Sweep {
    /// Grid point or named case `point`, with what it sets: a named case at a grid point
    /// (`case,name=value,...`) when the sweep has both, the case alone, or the grid point alone.
    fn point(&self, point: usize) -> Case {
        let size: usize = self.grid.iter().map(|(_, v)| v.len()).product();
        let (named, at) = match &self.kind {
            Kind::Cases(named) | Kind::Random { points: named, .. } if !named.is_empty() => {
                (Some(&named[point / size]), point % size)
            }
            _ => (None, point),
        };
        let grid: Vec<Assignment> = self
            .grid
            .iter()
            .zip(picks(&self.grid, at))
            .map(|((n, vals), p)| Assignment { name: n.clone(), value: vals[p].clone() })
            .collect();
        let grid_name =
            grid.iter().map(|a| format!("{}={}", a.name.value, a.value.value)).collect::<Vec<_>>();
        match named {
            None => Case { name: grid_name.join(","), values: grid },
            Some(c) => Case {
                name: std::iter::once(c.name.clone()).chain(grid_name).collect::<Vec<_>>().join(","),
                values: c.values.iter().cloned().chain(grid).collect(),
            },
        }
    }
}

/// Grid axes with their values, in file order.
type Grid = Vec<(Located<String>, Vec<Located<toml::Value>>)>;

/// The value index on each axis of grid point `point` (the last axis varies fastest).
fn picks(grid: &Grid, point: usize) -> Vec<usize> {
    let mut idx = point;
    let mut picks = vec![0usize; grid.len()];
    for (a, (_, vals)) in grid.iter().enumerate().rev() {
        picks[a] = idx % vals.len();
        idx /= vals.len();
    }
    picks
}

/// With a grid beside them, named cases are crossed with it: a case may not set a grid
/// variable (the point would set it twice).
fn check_cross(cases: &[Case], grid: &Grid, file: &Path) -> Result<()> {
    for c in cases {
        for a in &c.values {
            if let Some((g, _)) = grid.iter().find(|(g, _)| g.value == a.name.value) {
                let msg = format!(
                    "case `{}` sets `{}`, which the grid (line {}) sweeps: give it one or the other",
                    c.name, a.name.value, g.line
                );
                return Err(Error::file(file, a.name.line, a.name.column, msg, None));
            }
        }
    }
    Ok(())
}

/// An error at `at` in `file`, with no suggestion.
fn file_err(file: &Path, at: &Located<()>, msg: String) -> Error {
    Error::file(file, at.line, at.column, msg, None)
}

impl RawSweep {
    /// Where messages about the sweep as a whole point: its `mode`, else (without a `mode` key)
    /// the first value or case.
    fn anchor(&self) -> usize {
        self.mode
            .as_ref()
            .map(|m| m.span().start)
            .or_else(|| self.values.keys().next().map(|k| k.span().start))
            .or_else(|| self.random.keys().next().map(|k| k.span().start))
            .or_else(|| self.case.first().map(|c| c.span().start))
            .unwrap_or(0)
    }

    /// Refuses `samples`, `seed` and `[sweep.random]` in a mode that draws nothing.
    fn refuse_random_keys(&self, mode_name: &str, file: &Path, lines: &Lines) -> Result<()> {
        for (key, v) in [
            ("samples", self.samples.as_ref().map(|x| x.span())),
            ("seed", self.seed.as_ref().map(|x| x.span())),
        ] {
            if let Some(sp) = v {
                return Err(file_err(
                    file,
                    &lines.locate(sp, ()),
                    format!("sweep.{key} is for the random modes (monte-carlo, latin-hypercube, sobol), not `{mode_name}`"),
                ));
            }
        }
        if let Some(k) = self.random.keys().next() {
            return Err(file_err(
                file,
                &lines.locate(k.span(), ()),
                format!("[sweep.random] needs a random sweep.mode (monte-carlo, latin-hypercube, sobol), not `{mode_name}`"),
            ));
        }
        Ok(())
    }
}

/// The random design of `sweep.mode`, `None` for the modes that draw nothing.
fn design_of(mode_name: &str, file: &Path, loc: &Located<()>) -> Result<Option<Design>> {
    Ok(match mode_name {
        "product" | "cases" => None,
        "monte-carlo" => Some(Design::MonteCarlo),
        "latin-hypercube" => Some(Design::LatinHypercube),
        "sobol" => Some(Design::Sobol),
        other => {
            const MODES: [&str; 5] = ["product", "cases", "monte-carlo", "latin-hypercube", "sobol"];
            return Err(Error::file(
                file,
                loc.line,
                loc.column,
                format!("unknown sweep.mode `{other}`: use one of {}", MODES.join(", ")),
                suggest(other, MODES),
            ));
        }
    })
}

/// `[sweep.values]`: the grid's axes, in file order.
fn parse_grid(
    values: BTreeMap<Spanned<String>, Spanned<Vec<Spanned<toml::Value>>>>,
    file: &Path,
    lines: &Lines,
) -> Result<Grid> {
    let mut grid = Vec::new();
    for (k, v) in values {
        let name = lines.locate(k.span(), k.into_inner());
        let vspan = v.span();
        let vals: Vec<Located<toml::Value>> =
            v.into_inner().into_iter().map(|x| lines.locate(x.span(), x.into_inner())).collect();
        if vals.is_empty() {
            return Err(file_err(
                file,
                &lines.locate(vspan, ()),
                format!("sweep value list for `{}` is empty", name.value),
            ));
        }
        grid.push((name, vals));
    }
    grid.sort_by_key(|(n, _)| (n.line, n.column));
    Ok(grid)
}

/// The number of grid points, at most `MAX_CASES`.
fn grid_size(grid: &Grid, file: &Path, loc: &Located<()>) -> Result<usize> {
    grid.iter()
        .try_fold(1usize, |acc, (_, v)| acc.checked_mul(v.len()).filter(|n| *n <= MAX_CASES))
        .ok_or_else(|| {
            let exact: f64 = grid.iter().map(|(_, v)| v.len() as f64).product();
            file_err(file, loc, format!("the sweep's grid has {exact:e} cases, more than {MAX_CASES}"))
        })
}

/// `[sweep.random]`: the random variables, in file order. None may be on the grid or set by a
/// named point.
fn parse_random(
    random: BTreeMap<Spanned<String>, Spanned<toml::Value>>,
    grid: &Grid,
    points: &[Spanned<RawCase>],
    file: &Path,
    lines: &Lines,
) -> Result<Vec<RandomVar>> {
    let mut vars = Vec::new();
    for (k, v) in random {
        let name = lines.locate(k.span(), k.into_inner());
        let at = lines.locate(v.span(), ());
        let dist = Distribution::from_toml(v.get_ref())
            .map_err(|m| file_err(file, &at, format!("sweep.random `{}`: {m}", name.value)))?;
        if let Some((g, _)) = grid.iter().find(|(g, _)| g.value == name.value) {
            return Err(file_err(
                file,
                &at,
                format!("`{}` is both on the grid (line {}) and random", name.value, g.line),
            ));
        }
        let set_by_point =
            points.iter().find(|c| c.get_ref().values.keys().any(|k| k.get_ref() == &name.value));
        if let Some(c) = set_by_point {
            return Err(file_err(
                file,
                &at,
                format!(
                    "`{}` is random and also set by the point on line {}: give it one or the other",
                    name.value,
                    lines.locate(c.span(), ()).line
                ),
            ));
        }
        vars.push(RandomVar { name, dist, base: None });
    }
    vars.sort_by_key(|v| (v.name.line, v.name.column));
    Ok(vars)
}

/// A random design over `vars` random variables, as `sweep.mode` names it.
struct Ensemble<'a> {
    design: Design,
    mode_name: &'a str,
    vars: usize,
}

impl Ensemble<'_> {
    /// `sweep.samples`, checked against the design, and the runs per grid point it makes.
    fn runs(
        &self,
        samples: Option<&Spanned<i64>>,
        file: &Path,
        lines: &Lines,
        loc: &Located<()>,
    ) -> Result<(usize, usize)> {
        let Ensemble { design, mode_name, vars } = *self;
        let samples = match samples {
            Some(n) if *n.get_ref() >= 1 => *n.get_ref() as usize,
            Some(n) => {
                return Err(file_err(
                    file,
                    &lines.locate(n.span(), ()),
                    "sweep.samples must be at least 1".into(),
                ))
            }
            None => {
                return Err(file_err(
                    file,
                    loc,
                    format!("sweep.mode = \"{mode_name}\" needs sweep.samples = N"),
                ))
            }
        };
        if design == Design::Sobol && vars > SOBOL_MAX_VARIABLES {
            return Err(file_err(
                file,
                loc,
                format!("a Sobol' design takes at most {SOBOL_MAX_VARIABLES} random variables, not {vars}"),
            ));
        }
        if design == Design::Sobol && !(2..=SOBOL_MAX_SAMPLES).contains(&samples) {
            return Err(file_err(
                file,
                loc,
                format!("a Sobol' design takes 2 to {SOBOL_MAX_SAMPLES} samples, not {samples}"),
            ));
        }
        let per = samples.checked_mul(design.runs_per_sample(vars)).filter(|n| *n <= MAX_CASES).ok_or_else(
            || file_err(file, loc, format!("{samples} samples make more than {MAX_CASES} cases")),
        )?;
        Ok((samples, per))
    }
}

/// The sweep's number of cases: named cases (if any) at every grid point, `per_point` runs at
/// each; at most `MAX_CASES`.
fn case_count(
    kind: &Kind,
    grid_size: usize,
    per_point: usize,
    file: &Path,
    loc: &Located<()>,
) -> Result<usize> {
    let grid_size = match kind {
        Kind::Random { points: named, .. } | Kind::Cases(named) if !named.is_empty() => {
            named.len().checked_mul(grid_size).filter(|n| *n <= MAX_CASES).ok_or_else(|| {
                file_err(
                    file,
                    loc,
                    format!("{} cases x {grid_size} grid points is more than {MAX_CASES} cases", named.len()),
                )
            })?
        }
        _ => grid_size,
    };
    grid_size.checked_mul(per_point).filter(|n| *n <= MAX_CASES).ok_or_else(|| {
        file_err(
            file,
            loc,
            format!("{grid_size} grid points x {per_point} runs each is more than {MAX_CASES} cases"),
        )
    })
}

/// `[[sweep.case]]` tables: named cases (the sweep's cases, or an ensemble's grid points).
fn parse_cases(
    raw: Vec<Spanned<RawCase>>,
    file: &Path,
    lines: &Lines,
    loc: &Located<()>,
) -> Result<Vec<Case>> {
    let err = |at: &Located<()>, msg: String| Error::file(file, at.line, at.column, msg, None);
    if raw.is_empty() {
        return Err(err(loc, "the sweep has no [[sweep.case]]".into()));
    }
    if raw.len() > MAX_CASES {
        return Err(err(loc, format!("the sweep has {} cases, more than {MAX_CASES}", raw.len())));
    }
    let mut names = HashMap::new();
    let mut cases = Vec::with_capacity(raw.len());
    for (i, c) in raw.into_iter().enumerate() {
        let at = lines.locate(c.span(), ());
        let c = c.into_inner();
        let name = c.name.unwrap_or_else(|| format!("case-{}", i + 1));
        if let Some(prev) = names.insert(name.clone(), at.line) {
            return Err(err(&at, format!("case name `{name}` is used twice (first on line {prev})")));
        }
        let mut values: Vec<Assignment> = c
            .values
            .into_iter()
            .map(|(k, v)| Assignment {
                name: lines.locate(k.span(), k.into_inner()),
                value: lines.locate(v.span(), v.into_inner()),
            })
            .collect();
        values.sort_by_key(|a| (a.name.line, a.name.column));
        cases.push(Case { name, values });
    }
    Ok(cases)
}

/// A value as `sweep.csv` and `statistics.csv` write it: floats in their shortest round-trip
/// form, anything else as TOML spells it.
pub fn cell(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => crate::recorder::format_f64(&mut ryu::Buffer::new(), *x).to_string(),
        v => v.to_string(),
    }
}

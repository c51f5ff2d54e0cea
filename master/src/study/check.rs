//! Checking a study against its FMUs' model descriptions ([`super::Study::spec`]): every name
//! resolved to a variable, every value converted and within range, every connection from an
//! output to an input of the same type, inputs fed once, the stepping order and the recorded
//! variables; with the warnings a study deserves (units, idle inputs, linked values that differ).

use super::{
    parse_algorithm, warn_once, Assignment, Connection, Located, SharedParameter, Study, MAX_STEPS,
    SWEPT_EXPERIMENT,
};
use crate::convert::convert_value;
use crate::error::{suggest, Error, Result};
use crate::model_description::{readable, Causality, ModelDescription, ScalarVariable, Value, VarType};
use crate::order::topological_order;
use crate::signal::Signal;
use crate::system::{Algorithm, ConnectionSpec, InstanceSpec, SystemSpec, VarRef};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// The inputs fed by a connection (by alias set), with the connection.
type Fed<'a> = HashMap<VarRef, &'a Connection>;

pub(super) struct Checker<'a> {
    pub(super) study: &'a Study,
    pub(super) mds: &'a HashMap<String, Arc<ModelDescription>>,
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
    pub(super) fn resolve(&self, name: &Located<String>) -> Result<VarRef> {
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
                if let Some(why) = not_moved(md, var) {
                    return Err(self.err(name, format!("`{inst}.{var}` is {why}"), None));
                }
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
    pub(super) fn base_value(&self, r: VarRef) -> Option<f64> {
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

    pub(super) fn assignment(&self, a: &Assignment, r: VarRef) -> Result<Value> {
        let var = self.var(r);
        if var.structural {
            return Err(self.err(
                &a.name,
                format!(
                    "`{}` is an FMI 3.0 structural parameter: it changes only in Configuration Mode, which this master does not enter, so it keeps its start value",
                    self.full(r)
                ),
                None,
            ));
        }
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
            // NaN is neither below nor above a bound, and an overflowing draw gives inf: no FMU
            // variable of this project, nor most others, takes either; refused here, not at
            // fmi2SetReal (issue 32 item 8).
            if !x.is_finite() {
                return Err(self.err(
                    &a.value,
                    format!("`{}` = {x} is not a finite number", self.full(r)),
                    None,
                ));
            }
            if var.min.is_some_and(|lo| x < lo) || var.max.is_some_and(|hi| x > hi) {
                let num = |b: Option<f64>, none: f64| readable(b.unwrap_or(none));
                // A min of f64::MIN_POSITIVE is how an exporter says `> 0` (the XML has no open
                // bounds; the project's FMUs write it so).
                let lo = match var.min {
                    Some(lo) if lo == f64::MIN_POSITIVE => "(0".to_string(),
                    lo => format!("[{}", num(lo, f64::NEG_INFINITY)),
                };
                let hi = num(var.max, f64::INFINITY);
                return Err(self.err(
                    &a.value,
                    format!(
                        "`{}` = {x} is outside its range {lo}, {hi}] (min and max of its model description)",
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
    pub(super) fn spec(&self, overrides: &[Assignment]) -> Result<SystemSpec> {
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
        // A case may set the experiment's step and algorithm, like any variable.
        let (experiment, overrides): (Vec<Assignment>, Vec<Assignment>) =
            overrides.iter().cloned().partition(|a| SWEPT_EXPERIMENT.contains(&a.name.value.as_str()));
        let (step, algorithm) = self.experiment(&experiment)?;
        let (fed, connections) = self.connections(&mut warnings)?;
        let set = self.values(&fed, &overrides, &mut instances)?;
        let signals = self.signals(&fed, &set)?;
        for w in self
            .linked_differences(&instances)
            .into_iter()
            .chain(self.idle_inputs(&fed, &instances, &signals))
        {
            warn_once(&w);
            warnings.push(w);
        }
        let order = self.order(&connections, algorithm)?;
        let record = self.record()?;
        for w in self.unrecorded_outputs() {
            warn_once(&w);
            warnings.push(w);
        }
        let mut spec = SystemSpec {
            instances,
            connections,
            algorithm,
            adaptive: st.experiment.adaptive.clone(),
            order,
            start: st.experiment.start,
            stop: st.experiment.stop,
            step,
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

    /// The communication step and the algorithm: the study's, or those a case sets
    /// (`experiment.step` a positive number of at most the run and [`MAX_STEPS`] steps,
    /// `experiment.algorithm` a name).
    pub(super) fn experiment(&self, set: &[Assignment]) -> Result<(f64, Algorithm)> {
        let ex = &self.study.experiment;
        let (mut step, mut algorithm) = (ex.step, ex.algorithm);
        for a in set {
            let v = &a.value.value;
            if a.name.value == "experiment.step" {
                let h = v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
                let run = ex.stop - ex.start;
                match h {
                    Some(h) if h.is_finite() && h > 0.0 && h <= run && (run / h).ceil() <= MAX_STEPS as f64 => {
                        step = h
                    }
                    _ => {
                        return Err(self.err(
                            &a.value,
                            format!(
                                "experiment.step = {v} is not a communication step of this run (a positive number \
                                 of at most {run} s and {MAX_STEPS:e} steps)"
                            ),
                            None,
                        ))
                    }
                }
            } else {
                match v.as_str().and_then(parse_algorithm) {
                    Some(alg) => algorithm = alg,
                    None => {
                        return Err(self.err(
                            &a.value,
                            format!("experiment.algorithm = {v}: use \"gauss-seidel\" or \"jacobi\""),
                            None,
                        ))
                    }
                }
            }
        }
        Ok((step, algorithm))
    }

    /// The connections, each from an output (or a calculated parameter) to an input of the
    /// same base type, no input fed twice; and which input (by alias set) each one feeds.
    fn connections(&self, warnings: &mut Vec<String>) -> Result<(Fed<'_>, Vec<ConnectionSpec>)> {
        let mut fed: Fed = HashMap::new();
        let mut connections = Vec::new();
        for c in &self.study.connections {
            let spec = self.connection(c, warnings)?;
            let to = spec.to;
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
            connections.push(spec);
        }
        Ok((fed, connections))
    }

    /// One connection: from an output (or a calculated parameter, into a parameter) to an input
    /// of the same base type; a unit mismatch or a feedback into its own instance is a warning.
    fn connection(&self, c: &Connection, warnings: &mut Vec<String>) -> Result<ConnectionSpec> {
        let st = self.study;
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
        let into_parameter = calculated && tv.causality == Causality::Parameter && tv.settable_before_init();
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
        for (r, v, at) in [(from, fv, &c.from), (to, tv, &c.to)] {
            if let Some(e) = &v.element {
                return Err(self.err(
                    at,
                    format!(
                        "`{}` is an element of the FMI 3.0 array `{}.{}`: this master records arrays and sets them from values, but does not connect them",
                        at.value, self.study.fmus[r.instance].name.value, e.array
                    ),
                    None,
                ));
            }
        }
        if !fv.native.connects_to(tv.native) {
            let named = |r: VarRef, v: &ScalarVariable| {
                v.type_name(self.mds[&self.study.fmus[r.instance].name.value].is_fmi3())
            };
            return Err(self.err(
                &c.to,
                format!(
                    "type mismatch: `{}` is {} but `{}` is {} (a connection only passes values the input's type holds exactly: the same type, or Float32 to Float64, or an integer type to a wider one)",
                    c.from.value,
                    named(from, fv),
                    c.to.value,
                    named(to, tv)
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
        Ok(ConnectionSpec { from, to, base: fv.ty.base() })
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
    fn order(&self, connections: &[ConnectionSpec], algorithm: Algorithm) -> Result<Vec<usize>> {
        let st = self.study;
        let n = st.fmus.len();
        let order = match (&st.experiment.order, algorithm) {
            (Some(o), _) => self.given_order(o)?,
            (None, Algorithm::Jacobi) => (0..n).collect(),
            (None, Algorithm::GaussSeidel | Algorithm::Adaptive) => {
                topological_order(n, connections.iter().map(|c| (c.from.instance, c.to.instance))).map_err(|cycle| {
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
            })?
            }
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
                        if var.causality == Causality::Output && var.ty != VarType::String {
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
                            if var.causality == Causality::Output && var.ty != VarType::String {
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

    /// The outputs this master does not move (Binary ones): recording every output leaves them
    /// out, and says so.
    fn unrecorded_outputs(&self) -> Vec<String> {
        if self.study.record.variables.as_ref().is_some_and(|l| !l.iter().any(|n| n.value.ends_with(".*"))) {
            return Vec::new();
        }
        let outputs = self.study.fmus.iter().flat_map(|f| {
            let md = &self.mds[&f.name.value];
            md.unmoved.iter().filter(|u| u.causality == Causality::Output).map(move |u| (f, u))
        });
        outputs
            .map(|(f, u)| format!("output `{}.{}` is not recorded: it is {}", f.name.value, u.name, u.reason))
            .collect()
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

/// Why `name` of `md` is listed but cannot be used: a variable this master does not move, or
/// an array named as a whole (its elements are the variables).
fn not_moved(md: &ModelDescription, name: &str) -> Option<String> {
    if let Some(u) = md.unmoved.iter().find(|u| u.name == name) {
        return Some(format!("{}, so it cannot be set, connected or recorded", u.reason));
    }
    let elements = crate::arrays::elements_of(md, name);
    let (first, last) = (elements.first()?, elements.last()?);
    Some(format!(
        "an FMI 3.0 array of {} values: name its elements, `{}` to `{}`",
        elements.len(),
        first.name,
        last.name
    ))
}

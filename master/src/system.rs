//! A coupled system of FMU instances: instantiation, initialization with connected values
//! propagated in dependency order, and stepping by a coupling algorithm (`algorithm`)
//! through the system's `Coupled` view.

pub use crate::algorithm::{AdaptiveSettings, Algorithm, Statistics, SystemStep};
use crate::algorithm::{Coupled, CouplingAlgorithm};
use crate::archive::Limits;
use crate::error::{Error, Result};
use crate::instance::{Fmu, Instance, InstanceOptions, StepOutcome};
pub use crate::kept_fmus::KeptFmus;
use crate::model_description::{BaseType, ModelDescription, Native, ScalarVariable, Value, VarType};
use crate::recorder::Recorder;
use crate::unpack_cache::UnpackCache;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tempfile::TempDir;

/// A variable of one instance: indices into [`SystemSpec::instances`] and its variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct VarRef {
    /// Index into [`SystemSpec::instances`].
    pub instance: usize,
    /// Index into that instance's variables.
    pub variable: usize,
}

/// One instance of the system: a name and its FMU.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceSpec {
    /// The instance's name.
    pub name: String,
    /// Its `.fmu` file.
    pub path: PathBuf,
    /// Its model description.
    pub md: Arc<ModelDescription>,
    /// (variable index, value), set before initialization.
    pub parameters: Vec<(usize, Value)>,
}

/// A connection: `from`'s value is set on `to` at each communication point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConnectionSpec {
    /// The output.
    pub from: VarRef,
    /// The input.
    pub to: VarRef,
    /// The type both have.
    pub base: BaseType,
}

/// Everything a run needs, checked: built by [`crate::study::Study::spec`] or by hand.
/// A system checked and ready to run: instances, connections, experiment, recording.
#[derive(Debug, Clone, PartialEq)]
pub struct SystemSpec {
    /// The instances, in study order.
    pub instances: Vec<InstanceSpec>,
    /// The connections, in study order.
    pub connections: Vec<ConnectionSpec>,
    /// The master algorithm.
    pub algorithm: Algorithm,
    /// The error test of the adaptive algorithm (unused by the others).
    pub adaptive: AdaptiveSettings,
    /// Stepping order for Gauss-Seidel (every instance once).
    pub order: Vec<usize>,
    /// Start time.
    pub start: f64,
    /// Stop time.
    pub stop: f64,
    /// Communication step.
    pub step: f64,
    /// Tolerance passed to the FMUs' setup.
    pub tolerance: Option<f64>,
    /// The recorded variables, in column order.
    pub record: Vec<VarRef>,
    /// Record every `record_every`-th communication point.
    pub record_every: u64,
    /// Inputs that follow a signal of time: set to its value at each communication point (and
    /// at the start, before initialization), held over the step.
    pub signals: Vec<(VarRef, crate::signal::Signal)>,
    /// Non-fatal findings (unit mismatches...).
    pub warnings: Vec<String>,
}

impl SystemSpec {
    /// The variable `r` refers to.
    pub fn var(&self, r: VarRef) -> &ScalarVariable {
        &self.instances[r.instance].md.variables[r.variable]
    }

    /// `instance.variable`.
    pub fn full_name(&self, r: VarRef) -> String {
        format!("{}.{}", self.instances[r.instance].name, self.var(r).name)
    }

    /// The communication points: `n` full steps, plus a shorter last one when the run is not
    /// a whole number of steps and every FMU can take a step of another size (else the run
    /// ends at the last full step: see `SystemSpec::fixed_step_instances`).
    pub fn steps(&self) -> (u64, Option<f64>) {
        let span = self.stop - self.start;
        let r = span / self.step;
        let n = r.round();
        if (r - n).abs() <= 1e-9 * r.max(1.0) {
            return (n as u64, None);
        }
        let full = r.floor();
        let rest = span - full * self.step;
        if !self.fixed_step_instances().is_empty() {
            return (full as u64, None);
        }
        (full as u64, Some(rest))
    }

    /// Instances whose FMU says `canHandleVariableCommunicationStepSize="false"`: they get
    /// the one step `step`, never a shorter last one.
    pub(crate) fn fixed_step_instances(&self) -> Vec<&str> {
        self.instances
            .iter()
            .filter(|i| {
                i.md.co_simulation.as_ref().is_some_and(|cs| !cs.can_handle_variable_communication_step_size)
            })
            .map(|i| i.name.as_str())
            .collect()
    }
}

/// What one [`Transfer`] moved in one pass of initialization.
#[derive(PartialEq)]
enum Moved {
    Bits(Vec<u64>),
    Ints(Vec<i32>),
    Strings(Vec<String>),
}

/// Values moved from one source instance to one destination, for one pair of C types (the
/// source's may be narrower: a Float32 output feeds a Float64 input).
struct Transfer {
    src: usize,
    src_native: Native,
    dst_native: Native,
    src_vrs: Vec<u32>,
    /// Where each source value sits in the [`Values`] of its type (not for Strings).
    src_at: Vec<usize>,
    dst_vrs: Vec<u32>,
    reals: Vec<f64>,
    ints: Vec<i32>,
    strings: Vec<String>,
    /// The destination holds `reals` / `ints` (they were set and not changed since).
    held: bool,
    /// Gathered values to set (Jacobi gathers every transfer before it sets any).
    due: bool,
}

impl Transfer {
    /// Takes the source values from those read after the source's last step (Strings, which
    /// are not kept there, are read now). Whether they must be set: an FMU keeps an input at the
    /// value last set until it is set again, so values equal bit for bit to those last set are
    /// not sent again; most inputs of a closed loop (a pin's protrusion, a command) change
    /// only now and then, and a call per step for each cost more than the check.
    fn gather(&mut self, values: &Values, instances: &mut [Instance]) -> Result<bool> {
        let mut same = self.held;
        match self.src_native.kind() {
            VarType::Real => {
                for (v, &k) in self.reals.iter_mut().zip(&self.src_at) {
                    let x = values.reals[k];
                    same &= v.to_bits() == x.to_bits();
                    *v = x;
                }
            }
            VarType::String => {
                self.fetch(instances)?;
                same = false;
            }
            _ => {
                for (v, &k) in self.ints.iter_mut().zip(&self.src_at) {
                    let x = values.ints[k];
                    same &= *v == x;
                    *v = x;
                }
            }
        }
        Ok(!same)
    }

    /// Reads the source values from the source instance now (initialization mode, Strings).
    fn fetch(&mut self, instances: &mut [Instance]) -> Result<()> {
        let src = &mut instances[self.src];
        match self.src_native {
            Native::String => {
                self.strings = src.get_string(&self.src_vrs)?;
                Ok(())
            }
            native => src.read(native, &self.src_vrs, &mut self.reals, &mut self.ints),
        }
    }

    fn put(&mut self, dst: &mut Instance) -> Result<()> {
        // Not held if the set fails (the run stops then anyway).
        self.held = false;
        if self.dst_native == Native::String {
            let v: Vec<&str> = self.strings.iter().map(String::as_str).collect();
            return dst.set_string(&self.dst_vrs, &v);
        }
        dst.write(self.dst_native, &self.dst_vrs, &self.reals, &self.ints)?;
        self.held = true;
        Ok(())
    }

    /// The values moved, to see when initialization has settled (Reals by their bits, so
    /// NaN equals itself).
    fn snapshot(&self) -> Moved {
        match self.src_native.kind() {
            VarType::Real => Moved::Bits(self.reals.iter().map(|v| v.to_bits()).collect()),
            VarType::String => Moved::Strings(self.strings.clone()),
            _ => Moved::Ints(self.ints.clone()),
        }
    }
}

/// One instance's connected and recorded variables of one C type, read with one Get call
/// right after each of its steps (and after initialization) into [`Values`]. Connections and
/// the recorder take their values from there, so each value is read once per step, as
/// libcosim's slave value cache does. Equivalent to reading at use: an instance's outputs
/// change only in its doStep or when its inputs are set, which happens just before its next
/// doStep.
struct Outputs {
    native: Native,
    vrs: Vec<u32>,
    /// Where each value reference's values start within the group (an FMI 3.0 array has
    /// several, read whole).
    at: Vec<usize>,
    /// The number of values of the group.
    len: usize,
    /// Where the group's values start in [`Values`] (`reals` or `ints`, by kind).
    start: usize,
}

impl Outputs {
    /// Position of `var`'s value within the group of its type of `list`, added if new.
    fn slot(list: &mut Vec<Outputs>, var: &ScalarVariable) -> usize {
        let native = var.native;
        let g = match list.iter().position(|o| o.native == native) {
            Some(g) => g,
            None => {
                list.push(Outputs { native, vrs: Vec::new(), at: Vec::new(), len: 0, start: 0 });
                list.len() - 1
            }
        };
        let o = &mut list[g];
        let first = match o.vrs.iter().position(|&v| v == var.value_reference) {
            Some(k) => o.at[k],
            None => {
                o.vrs.push(var.value_reference);
                o.at.push(o.len);
                o.len += var.element.as_ref().map_or(1, |e| e.len);
                o.at[o.at.len() - 1]
            }
        };
        first + var.offset()
    }

    /// Where the group of type `native` of `list` starts in [`Values`] (0 if there is none).
    fn start_of(list: &[Outputs], native: Native) -> usize {
        list.iter().find(|o| o.native == native).map_or(0, |o| o.start)
    }
}

/// Every instance's [`Outputs`], in two flat arrays: connections and recorded columns index
/// straight into them.
#[derive(Default, Clone)]
struct Values {
    reals: Vec<f64>,
    /// Integers, and Booleans normalised to 0 or 1.
    ints: Vec<i32>,
}

/// A recorded column: where its value is in [`Values`], or, for a String, the instance and
/// value reference it is read from when a row is written (NaN in the numeric row).
#[derive(Clone, Copy)]
enum Column {
    Real(usize),
    Int(usize),
    Text(usize, u32),
}

/// Options for instantiating and running.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// `loggingOn` of every instance (the FMUs' debug logging).
    pub logging_on: bool,
    /// Bounds on unpacking each FMU.
    pub limits: Limits,
    /// Inflate each archive once for many systems (a sweep), copying it per system.
    pub unpacked: Option<Arc<UnpackCache>>,
    /// Keep each loaded FMU for the next system that runs on the same thread (a sweep worker's
    /// next case) instead of loading it again.
    pub kept: Option<Arc<KeptFmus>>,
    /// Checked at every communication point: when set, the run stops there as
    /// [`RunStatus::Interrupted`] (the rows so far stay written).
    pub cancel: Option<Arc<std::sync::atomic::AtomicBool>>,
    /// `--isolate`: the wall-time limit of one case's child process; past it the child gets
    /// SIGTERM, then SIGKILL after `isolate::GRACE`.
    pub case_timeout: Option<std::time::Duration>,
    /// `--trace-fmi`: every FMI call of every instance into this trace.
    pub trace: Option<crate::instance::trace::Trace>,
}

/// Live instances of a [`SystemSpec`], each FMU unpacked into one temporary folder per
/// system (or kept by a sweep worker, see [`KeptFmus`]), so that systems running side by side
/// share no files and no loaded library.
pub struct System {
    spec: SystemSpec,
    instances: Vec<Instance>,
    /// Per destination instance.
    inputs: Vec<Vec<Transfer>>,
    /// Per destination instance: connections into parameters (from calculated parameters),
    /// passed during initialization only (a parameter cannot be set while stepping).
    init_inputs: Vec<Vec<Transfer>>,
    /// Per instance: its read outputs, one group per type (values in `values`).
    outputs: Vec<Vec<Outputs>>,
    values: Values,
    record: Vec<Column>,
    /// `record`'s numeric columns as (column, index into `values`), reals then integers:
    /// [`System::sample`] runs every step, and a match per column was most of its cost.
    record_reals: Vec<(usize, usize)>,
    record_ints: Vec<(usize, usize)>,
    /// An instance whose outputs could not be read after its last step: no row until it is.
    stale: Option<usize>,
    row: Vec<f64>,
    time: f64,
    /// How the system is advanced; taken out while it runs.
    algorithm: Option<Box<dyn CouplingAlgorithm>>,
    /// The rollback point of [`Coupled::save`]: the outputs read and the time (kept buffers:
    /// a save per macro step allocates nothing).
    saved: Values,
    saved_time: Option<f64>,
    /// Where each coupled Real value is in `values.reals`, and its source's name.
    coupled: Vec<(usize, String)>,
    // Dropped after the instances (declaration order): the folder outlives the libraries.
    _tmp: Arc<TempDir>,
}

impl System {
    /// Unpacks, loads and instantiates every FMU of `spec`.
    pub fn new(spec: SystemSpec, opts: &RunOptions) -> Result<System> {
        if spec.algorithm == Algorithm::Adaptive {
            refuse_without_rollback(&spec)?;
        }
        let tmp = Arc::new(crate::output::scratch_dir("system")?);
        let instances = instantiate(&spec, opts, &tmp)?;
        let Wiring { inputs, init_inputs, outputs, values, record } = Wiring::new(&spec);
        let (record_reals, record_ints) = (numeric_columns(&record, true), numeric_columns(&record, false));
        let row = vec![f64::NAN; spec.record.len()];
        let time = spec.start;
        let coupled = coupled_reals(&spec, &outputs)?;
        let algorithm =
            crate::algorithm::build(spec.algorithm, &spec.order, &spec.adaptive, spec.start, spec.step);
        Ok(System {
            spec,
            instances,
            inputs,
            init_inputs,
            outputs,
            values,
            record,
            record_reals,
            record_ints,
            stale: None,
            row,
            time,
            algorithm: Some(algorithm),
            saved: Values::default(),
            saved_time: None,
            coupled,
            _tmp: tmp,
        })
    }

    /// The system's spec.
    pub fn spec(&self) -> &SystemSpec {
        &self.spec
    }

    /// The current communication point.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The live instances, for a caller that drives them itself (a bench's own loop). What it
    /// sets is unknown to the connections, so each sends its values again at the next step.
    pub fn instances_mut(&mut self) -> &mut [Instance] {
        for t in self.inputs.iter_mut().flatten() {
            t.held = false;
        }
        &mut self.instances
    }

    /// Column names of the recorded variables (`instance.variable`).
    pub(crate) fn record_columns(&self) -> Vec<String> {
        self.spec.record.iter().map(|r| self.spec.full_name(*r)).collect()
    }

    /// Sets up the experiment, sets parameters, and runs initialization mode, passing
    /// connected values along in dependency order until they settle.
    pub fn initialize(&mut self) -> Result<()> {
        let (start, stop, tol) = (self.spec.start, self.spec.stop, self.spec.tolerance);
        for (inst, is) in self.instances.iter_mut().zip(&self.spec.instances) {
            inst.setup_experiment(tol, start, Some(stop))?;
            crate::arrays::set_parameters(inst, &is.md, &is.parameters)?;
        }
        self.apply_signals(start)?;
        for inst in &mut self.instances {
            inst.enter_initialization_mode()?;
        }
        // Acyclic: one pass in topological order suffices. With cycles: repeat until the
        // connected values stop changing (bounded by the number of instances + 1).
        let n = self.instances.len();
        let (order, passes) = match crate::order::topological_order(
            n,
            self.spec.connections.iter().map(|c| (c.from.instance, c.to.instance)),
        ) {
            Ok(o) => (o, 1),
            Err(_) => (self.spec.order.clone(), n + 1),
        };
        let mut last: Vec<Vec<Moved>> = Vec::new();
        for pass in 0..passes {
            let mut now = Vec::with_capacity(n);
            for &i in &order {
                let res = self.feed(i, true).and_then(|_| self.feed_parameters(i));
                let moved = self.inputs[i].iter().chain(&self.init_inputs[i]).map(Transfer::snapshot);
                now.push(moved.collect::<Vec<_>>());
                res?;
            }
            if pass > 0 && now == last {
                break;
            }
            if pass + 1 == passes && passes > 1 {
                log::warn!("initialization: connected values in a cycle still changed after {passes} passes");
            }
            last = now;
        }
        for inst in &mut self.instances {
            inst.exit_initialization_mode()?;
        }
        self.time = start;
        self.refresh_outputs()
    }

    /// Reads every instance's cached outputs now (the step loop does this after each doStep).
    pub fn refresh_outputs(&mut self) -> Result<()> {
        for i in 0..self.instances.len() {
            self.read_outputs(i)?;
        }
        Ok(())
    }

    #[inline]
    fn read_outputs(&mut self, i: usize) -> Result<()> {
        self.stale = Some(i);
        for o in &self.outputs[i] {
            let span = o.start..o.start + o.len;
            let (reals, ints): (&mut [f64], &mut [i32]) = match o.native.kind() {
                VarType::Real => (&mut self.values.reals[span], &mut []),
                _ => (&mut [], &mut self.values.ints[span]),
            };
            self.instances[i].read(o.native, &o.vrs, reals, ints)?;
        }
        self.stale = None;
        Ok(())
    }

    /// Sets instance `i`'s inputs from their sources: read `fresh` from the sources now
    /// (initialization mode, where values settle pass by pass), else from the outputs read
    /// after each source's last step.
    #[inline]
    fn feed(&mut self, i: usize, fresh: bool) -> Result<()> {
        let mut list = std::mem::take(&mut self.inputs[i]);
        let res = list.iter_mut().try_for_each(|t| {
            let send = if fresh {
                t.fetch(&mut self.instances)?;
                true
            } else {
                t.gather(&self.values, &mut self.instances)?
            };
            if send {
                t.put(&mut self.instances[i])?;
            }
            Ok(())
        });
        self.inputs[i] = list;
        res
    }

    /// Sets instance `i`'s parameters that connections feed (initialization mode only).
    fn feed_parameters(&mut self, i: usize) -> Result<()> {
        let mut list = std::mem::take(&mut self.init_inputs[i]);
        let res = list.iter_mut().try_for_each(|t| {
            t.fetch(&mut self.instances)?;
            t.put(&mut self.instances[i])
        });
        self.init_inputs[i] = list;
        res
    }

    /// Sets every input that follows a signal to its value at `t`.
    fn apply_signals(&mut self, t: f64) -> Result<()> {
        for i in 0..self.instances.len() {
            self.apply_signals_of(i, t)?;
        }
        Ok(())
    }

    /// Sets instance `i`'s inputs that follow a signal to their value at `t`.
    #[inline]
    fn apply_signals_of(&mut self, i: usize, t: f64) -> Result<()> {
        for (r, sig) in self.spec.signals.iter().filter(|(r, _)| r.instance == i) {
            let var = &self.spec.instances[r.instance].md.variables[r.variable];
            let value = crate::signal::value_for(var, sig.at(t)).map_err(|m| {
                Error::Usage(format!("{}: {m} at t = {t}", self.spec.instances[r.instance].name))
            })?;
            self.instances[r.instance].set(var, &value)?;
        }
        Ok(())
    }

    /// One communication step of length `h` from the current time, by the study's algorithm.
    pub fn step(&mut self, h: f64) -> Result<SystemStep> {
        self.advance(self.time + h)
    }

    /// Advance to the communication point `t_next` by the study's algorithm (the adaptive one
    /// may take several macro steps on the way).
    #[inline]
    pub fn advance(&mut self, t_next: f64) -> Result<SystemStep> {
        let mut algorithm = self.algorithm.take().ok_or_else(|| {
            Error::FmuMisbehaved("the system's algorithm was lost in an earlier failed step".into())
        })?;
        let done = algorithm.advance(self, t_next);
        self.algorithm = Some(algorithm);
        done
    }

    /// What the adaptive algorithm took so far (None for the fixed-step ones).
    pub(crate) fn coupling_statistics(&self) -> Option<Statistics> {
        self.algorithm.as_ref().and_then(|a| a.statistics())
    }

    /// doStep on instance `i`, then the read of its outputs. After a clean early end the
    /// outputs are read only if the FMU got past the step's start (they are then its values at
    /// its last successful time); the read may fail: the run still ends cleanly.
    #[inline]
    fn step_and_read(&mut self, i: usize, t: f64, h: f64) -> Result<Option<SystemStep>> {
        let end = self.do_step(i, t, h)?;
        match &end {
            None => {
                // Inputs that follow a signal take their value at the new point at once (so
                // outputs read now see them, as in `cosim test`) and hold it over the next step.
                if !self.spec.signals.is_empty() {
                    self.apply_signals_of(i, t + h)?;
                }
                self.read_outputs(i)?
            }
            Some(SystemStep::Terminated { time, .. }) if *time > t => {
                let _ = self.read_outputs(i);
            }
            Some(_) => {}
        }
        Ok(end)
    }

    #[inline]
    fn do_step(&mut self, i: usize, t: f64, h: f64) -> Result<Option<SystemStep>> {
        let inst = &mut self.instances[i];
        match inst.do_step(t, h)? {
            StepOutcome::Done => Ok(None),
            StepOutcome::Discarded { terminated: true, last_successful_time } => {
                // Within the step (an FMU may report nonsense); the start when it is unknown.
                let time = last_successful_time.filter(|x| x.is_finite()).map_or(t, |x| x.clamp(t, t + h));
                Ok(Some(SystemStep::Terminated { instance: inst.name().to_string(), time }))
            }
            StepOutcome::Discarded { terminated: false, last_successful_time } => {
                let fmi3 = inst.model_description().is_fmi3();
                Err(Error::Fmu(Box::new(crate::error::FmuCallError {
                    instance: inst.name().to_string(),
                    function: if fmi3 { "fmi3DoStep" } else { "fmi2DoStep" },
                    status: format!(
                        "{}{} (this master does not retry a step)",
                        if fmi3 {
                            "fmi3Discard without terminateSimulation"
                        } else {
                            "fmi2Discard without fmi2Terminated"
                        },
                        last_successful_time
                            .map(|t| format!(", last successful time {t}"))
                            .unwrap_or_default()
                    ),
                    time: Some(t),
                    messages: inst.recent_messages(),
                })))
            }
        }
    }

    /// The recorded variables as of the last step, from the outputs read after it.
    pub fn sample(&mut self) -> Result<&[f64]> {
        if let Some(i) = self.stale {
            return Err(Error::FmuMisbehaved(format!(
                "the outputs of {} could not be read after its last step",
                self.spec.instances[i].name
            )));
        }
        for &(c, k) in &self.record_reals {
            self.row[c] = self.values.reals[k];
        }
        for &(c, k) in &self.record_ints {
            self.row[c] = self.values.ints[k] as f64;
        }
        Ok(&self.row)
    }

    /// Positions of the recorded String columns (NaN in [`System::sample`]'s row).
    pub(crate) fn text_columns(&self) -> Vec<usize> {
        (self.record.iter().enumerate())
            .filter_map(|(k, c)| matches!(c, Column::Text(..)).then_some(k))
            .collect()
    }

    /// Writes the row at `t` to `rec`: [`System::sample`]'s numbers and the String columns' text.
    pub fn record(&mut self, rec: &mut Recorder, t: f64) -> Result<()> {
        let texts = self.sample_texts()?;
        rec.row(t, self.sample()?, &texts)
    }

    /// The recorded String columns' values now, in [`System::text_columns`] order: read from
    /// their instances only when a row is written, since no connection needs them per step.
    pub(crate) fn sample_texts(&mut self) -> Result<Vec<String>> {
        let mut texts = Vec::new();
        for c in &self.record {
            if let Column::Text(i, vr) = *c {
                texts.push(self.instances[i].get_string(&[vr])?.remove(0));
            }
        }
        Ok(texts)
    }

    /// fmi2Terminate on every instance that is still healthy; failures are only logged,
    /// since the results are complete by then.
    pub fn terminate(&mut self) {
        for inst in &mut self.instances {
            if let Err(e) = inst.terminate() {
                log::warn!("{e}");
            }
        }
    }
}

/// Loads every FMU of `spec` and instantiates each instance, in `spec`'s order. Instances of
/// one FMU share its library, unless the FMU may be instantiated only once per process: then
/// each gets a copy of its own.
fn instantiate(spec: &SystemSpec, opts: &RunOptions, tmp: &Arc<TempDir>) -> Result<Vec<Instance>> {
    let mut loaded: HashMap<PathBuf, Arc<Fmu>> = HashMap::new();
    let mut instances = Vec::with_capacity(spec.instances.len());
    for (i, is) in spec.instances.iter().enumerate() {
        let once =
            is.md.co_simulation.as_ref().is_some_and(|cs| cs.can_be_instantiated_only_once_per_process);
        let kept = opts.kept.as_deref().filter(|_| !once);
        let shared = if once { None } else { loaded.get(&is.path).cloned() };
        let fmu = match shared.or_else(|| kept.and_then(|k| k.get(&is.path))) {
            Some(f) => f,
            None => load_fmu(i, is, kept, tmp, opts)?,
        };
        if !once {
            loaded.insert(is.path.clone(), fmu.clone());
        }
        instances.push(Instance::new(
            &fmu,
            &is.name,
            InstanceOptions { logging_on: opts.logging_on, trace: opts.trace.clone() },
        )?);
    }
    Ok(instances)
}

/// Unpacks and loads the FMU of instance `i` into a folder of its own (the kept FMUs', else one
/// in `tmp`), refusing an FMU that is no longer the one the study was checked with.
fn load_fmu(
    i: usize,
    is: &InstanceSpec,
    kept: Option<&KeptFmus>,
    tmp: &Arc<TempDir>,
    opts: &RunOptions,
) -> Result<Arc<Fmu>> {
    let (dir, guard) = match kept {
        Some(k) => k.place(&is.name)?,
        None => (tmp.path().join(format!("{i}-{}", is.name)), tmp.clone()),
    };
    let f = Fmu::load_into(&is.path, &dir, Some(guard), &opts.limits, opts.unpacked.as_deref())?;
    if f.md.guid != is.md.guid {
        return Err(Error::ModelDescription {
            path: is.path.clone(),
            line: None,
            message: format!(
                "the FMU changed while the study was checked (guid {} became {})",
                is.md.guid, f.md.guid
            ),
        });
    }
    if let Some(k) = kept {
        k.keep(&is.path, &f);
    }
    Ok(f)
}

/// Where a system's values go: the transfers into each instance, the output groups read after
/// each step, laid out in [`Values`], and the recorded columns.
struct Wiring {
    inputs: Vec<Vec<Transfer>>,
    init_inputs: Vec<Vec<Transfer>>,
    outputs: Vec<Vec<Outputs>>,
    values: Values,
    record: Vec<Column>,
}

impl Wiring {
    fn new(spec: &SystemSpec) -> Wiring {
        let mut w = Wiring::connections(spec);
        let record_at: Vec<Option<(usize, Native, usize)>> = spec
            .record
            .iter()
            .map(|r| {
                let var = spec.var(*r);
                (var.native != Native::String)
                    .then(|| (r.instance, var.native, Outputs::slot(&mut w.outputs[r.instance], var)))
            })
            .collect();
        w.lay_out();
        let start = |i: usize, native: Native| Outputs::start_of(&w.outputs[i], native);
        w.record = record_at
            .iter()
            .zip(&spec.record)
            .map(|(at, r)| match *at {
                Some((i, native, k)) if native.kind() == VarType::Real => Column::Real(start(i, native) + k),
                Some((i, native, k)) => Column::Int(start(i, native) + k),
                None => {
                    let var = spec.var(*r);
                    Column::Text(r.instance, var.value_reference)
                }
            })
            .collect();
        w
    }

    /// The connections, per destination instance and grouped per (source, type) in file
    /// order: those into inputs, and those into parameters (initialization only); and the
    /// output groups they read, with positions within a group until [`Wiring::lay_out`].
    fn connections(spec: &SystemSpec) -> Wiring {
        let n = spec.instances.len();
        let mut inputs: Vec<Vec<Transfer>> = (0..n).map(|_| Vec::new()).collect();
        let mut init_inputs: Vec<Vec<Transfer>> = (0..n).map(|_| Vec::new()).collect();
        let mut outputs: Vec<Vec<Outputs>> = (0..n).map(|_| Vec::new()).collect();
        for c in &spec.connections {
            let init_only = spec.var(c.to).causality != crate::model_description::Causality::Input;
            let list = if init_only { &mut init_inputs[c.to.instance] } else { &mut inputs[c.to.instance] };
            let (src_native, dst_native) = (spec.var(c.from).native, spec.var(c.to).native);
            let same = |t: &Transfer| {
                (t.src, t.src_native, t.dst_native) == (c.from.instance, src_native, dst_native)
            };
            let k = match list.iter().position(same) {
                Some(k) => k,
                None => {
                    list.push(Transfer {
                        src: c.from.instance,
                        src_native,
                        dst_native,
                        src_vrs: Vec::new(),
                        src_at: Vec::new(),
                        dst_vrs: Vec::new(),
                        reals: Vec::new(),
                        ints: Vec::new(),
                        strings: Vec::new(),
                        held: false,
                        due: false,
                    });
                    list.len() - 1
                }
            };
            let t = &mut list[k];
            let vr = spec.var(c.from).value_reference;
            if c.base != BaseType::String && !init_only {
                // The position within the source's group for now; made flat by `lay_out`.
                t.src_at.push(Outputs::slot(&mut outputs[c.from.instance], spec.var(c.from)));
            }
            t.src_vrs.push(vr);
            t.dst_vrs.push(spec.var(c.to).value_reference);
            t.reals.push(0.0);
            t.ints.push(0);
        }
        Wiring { inputs, init_inputs, outputs, values: Values::default(), record: Vec::new() }
    }

    /// Lays the output groups out in the flat arrays of [`Values`], then turns the
    /// transfers' positions within a group into positions in the arrays.
    fn lay_out(&mut self) {
        let values = &mut self.values;
        for o in self.outputs.iter_mut().flatten() {
            if o.native.kind() == VarType::Real {
                o.start = values.reals.len();
                values.reals.resize(o.start + o.len, f64::NAN);
            } else {
                o.start = values.ints.len();
                values.ints.resize(o.start + o.len, 0);
            }
        }
        for t in self.inputs.iter_mut().flatten() {
            let s0 = Outputs::start_of(&self.outputs[t.src], t.src_native);
            for k in &mut t.src_at {
                *k += s0;
            }
        }
    }
}

/// `record`'s Real (`real`) or integer columns as (column, index into [`Values`]).
fn numeric_columns(record: &[Column], real: bool) -> Vec<(usize, usize)> {
    (record.iter().enumerate())
        .filter_map(|(c, col)| match *col {
            Column::Real(k) if real => Some((c, k)),
            Column::Int(k) if !real => Some((c, k)),
            _ => None,
        })
        .collect()
}

/// The Real values the connections carry while stepping, once each, as (index into
/// `values.reals`, source's name): what the adaptive algorithm's error test compares. Each
/// `experiment.adaptive.tolerances` entry must name one of them.
fn coupled_reals(spec: &SystemSpec, outputs: &[Vec<Outputs>]) -> Result<Vec<(usize, String)>> {
    let mut coupled: Vec<(usize, String)> = Vec::new();
    let stepping = |c: &&ConnectionSpec| {
        c.base == BaseType::Real && spec.var(c.to).causality == crate::model_description::Causality::Input
    };
    for c in spec.connections.iter().filter(stepping) {
        let from = spec.var(c.from);
        let Some(g) = outputs[c.from.instance].iter().find(|o| o.native == from.native) else {
            continue;
        };
        let Some(at) = g.vrs.iter().position(|&v| v == from.value_reference) else { continue };
        let k = g.start + g.at[at] + from.offset();
        if !coupled.iter().any(|(j, _)| *j == k) {
            coupled.push((k, spec.full_name(c.from)));
        }
    }
    for (name, ..) in &spec.adaptive.tolerances {
        if !coupled.iter().any(|(_, n)| n == name) {
            let known: Vec<&str> = coupled.iter().map(|(_, n)| n.as_str()).collect();
            return Err(Error::Usage(format!(
                "experiment.adaptive.tolerances names `{name}`, which is not a connected Real output (those are: {})",
                known.join(", ")
            )));
        }
    }
    Ok(coupled)
}

/// The adaptive algorithm rolls steps back through FMU states and changes the step: every FMU
/// must say it can do both (FMI 2.0 `canGetAndSetFMUstate`, FMI 3.0 `canGetAndSetFMUState`).
fn refuse_without_rollback(spec: &SystemSpec) -> Result<()> {
    for is in &spec.instances {
        let cs = is.md.co_simulation.clone().unwrap_or_default();
        let (state, variable) = if is.md.is_fmi3() {
            ("canGetAndSetFMUState", "canHandleVariableCommunicationStepSize")
        } else {
            ("canGetAndSetFMUstate", "canHandleVariableCommunicationStepSize")
        };
        let missing = match (cs.can_get_and_set_fmu_state, cs.can_handle_variable_communication_step_size) {
            (false, _) => Some((state, "it rolls a rejected step back through the FMUs' states")),
            (_, false) => Some((variable, "it changes the communication step")),
            _ => None,
        };
        if let Some((capability, why)) = missing {
            return Err(Error::Usage(format!(
                "instance `{}` ({}): algorithm = \"adaptive\" needs {capability} = \"true\", because {why}; use \"gauss-seidel\" or \"jacobi\" with a fixed step",
                is.name,
                is.path.display()
            )));
        }
    }
    Ok(())
}

impl Coupled for System {
    #[inline]
    fn time(&self) -> f64 {
        self.time
    }

    #[inline]
    fn set_time(&mut self, t: f64) {
        self.time = t;
    }

    #[inline]
    fn instance_count(&self) -> usize {
        self.instances.len()
    }

    #[inline]
    fn feed(&mut self, i: usize) -> Result<()> {
        System::feed(self, i, false)
    }

    #[inline]
    fn gather(&mut self, i: usize) -> Result<()> {
        let mut list = std::mem::take(&mut self.inputs[i]);
        let res = list.iter_mut().try_for_each(|tr| {
            tr.due = tr.gather(&self.values, &mut self.instances)?;
            Ok(())
        });
        self.inputs[i] = list;
        res
    }

    #[inline]
    fn put_gathered(&mut self, i: usize) -> Result<()> {
        for tr in self.inputs[i].iter_mut().filter(|tr| tr.due) {
            tr.put(&mut self.instances[i])?;
        }
        Ok(())
    }

    #[inline]
    fn step_and_read(&mut self, i: usize, t: f64, h: f64) -> Result<Option<SystemStep>> {
        System::step_and_read(self, i, t, h)
    }

    fn save(&mut self) -> Result<()> {
        for inst in &mut self.instances {
            inst.save_state()?;
        }
        self.saved.reals.clone_from(&self.values.reals);
        self.saved.ints.clone_from(&self.values.ints);
        self.saved_time = Some(self.time);
        Ok(())
    }

    fn restore(&mut self) -> Result<()> {
        let time = self.saved_time.ok_or_else(|| Error::Usage("no saved point to restore".into()))?;
        for inst in &mut self.instances {
            inst.restore_state()?;
        }
        self.values.reals.clone_from(&self.saved.reals);
        self.values.ints.clone_from(&self.saved.ints);
        self.time = time;
        self.stale = None;
        // The FMUs hold the inputs of the saved point again: send every input at the next step.
        for t in self.inputs.iter_mut().flatten() {
            t.held = false;
        }
        Ok(())
    }

    fn coupled_reals(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.coupled.iter().map(|&(k, _)| self.values.reals[k]));
    }

    fn coupled_names(&self) -> Vec<String> {
        self.coupled.iter().map(|(_, n)| n.clone()).collect()
    }
}

/// How a run ended.
#[derive(Debug)]
pub enum RunStatus {
    /// The run reached its stop time.
    Completed,
    /// An FMU ended the run early and cleanly (fmi2Discard + fmi2Terminated).
    Terminated {
        /// The instance that asked.
        instance: String,
    },
    /// An FMU call failed; results up to `end_time` are on disk.
    Failed(Error),
    /// Stopped at a communication point by [`RunOptions::cancel`] (SIGINT, SIGTERM).
    Interrupted,
    /// The case's process died (an isolated case, `--isolate`): by `signal`, or with `code`.
    Crashed {
        /// The signal that killed it.
        signal: Option<i32>,
        /// Its exit code.
        code: Option<i32>,
        /// The last line the process wrote on stderr (the crash handler names the FMU call).
        said: String,
    },
}

impl RunStatus {
    /// A one-word label: `completed`, `terminated`, `failed`, `interrupted` or `crashed`.
    pub fn label(&self) -> &'static str {
        match self {
            RunStatus::Completed => "completed",
            RunStatus::Terminated { .. } => "terminated",
            RunStatus::Failed(_) => "failed",
            RunStatus::Interrupted => "interrupted",
            RunStatus::Crashed { .. } => "crashed",
        }
    }

    /// The run ended as the FMUs meant it to: its results are the case's results.
    pub fn is_ok(&self) -> bool {
        matches!(self, RunStatus::Completed | RunStatus::Terminated { .. })
    }

    /// What killed a crashed case's process.
    pub fn crash_text(&self) -> Option<String> {
        let RunStatus::Crashed { signal, code, said } = self else { return None };
        let how = match (signal, code) {
            (Some(s), _) => format!("its process was killed by signal {s}"),
            (None, Some(c)) => format!("its process exited with code {c} before reporting"),
            (None, None) => "its process ended without a result".to_string(),
        };
        Some(if said.is_empty() { how } else { format!("{how}: {said}") })
    }

    /// The run's results will not change if it is run again (everything but an interruption).
    pub(crate) fn is_final(&self) -> bool {
        !matches!(self, RunStatus::Interrupted)
    }
}

/// The outcome of [`simulate`].
#[derive(Debug)]
pub struct RunReport {
    /// How it ended.
    pub status: RunStatus,
    /// Time of the last completed communication point.
    pub end_time: f64,
    /// Communication steps done.
    pub steps: u64,
    /// Rows written to the CSV.
    pub rows: u64,
    /// Wall time of the run.
    pub wall_time: Duration,
    /// Last recorded value of each recorded variable, by column name.
    pub final_values: Vec<(String, f64)>,
    /// The recorded columns.
    pub columns: Vec<String>,
    /// What the adaptive algorithm took (None for the fixed-step ones).
    pub coupling: Option<Statistics>,
}

/// Loads, initializes and runs `spec` to its stop time, streaming a CSV to `csv` (if given).
/// `progress` is called with the simulation time now and then (every 1024 steps).
///
/// `Err` means the run could not start (archive, binary, output file); an FMU that fails at
/// instantiation or later gives `Ok` with [`RunStatus::Failed`] and whatever was recorded.
pub fn simulate(
    spec: &SystemSpec,
    opts: &RunOptions,
    csv: Option<&Path>,
    progress: &mut dyn FnMut(f64),
) -> Result<RunReport> {
    simulate_observed(spec, opts, csv, progress, None)
}

/// Sees every communication point of a run, whatever `record.every` decimates in the CSV:
/// post-processors compute their metrics from it in memory, at the full rate.
pub trait RowObserver {
    /// The recorded columns, before the first row.
    fn columns(&mut self, columns: &[String]);
    /// How many rows the run will pass if it runs to its stop time, before the first row (to
    /// reserve room for them).
    fn expect_rows(&mut self, _rows: usize) {}
    /// One communication point: its time and the recorded values.
    fn row(&mut self, time: f64, values: &[f64]);
}

/// [`simulate`], with every communication point also passed to `observer`.
pub(crate) fn simulate_observed(
    spec: &SystemSpec,
    opts: &RunOptions,
    csv: Option<&Path>,
    progress: &mut dyn FnMut(f64),
    mut observer: Option<&mut dyn RowObserver>,
) -> Result<RunReport> {
    let wall = Instant::now();
    let mut sys = match System::new(spec.clone(), opts) {
        Ok(s) => s,
        Err(e @ Error::Fmu(_)) => {
            return Ok(RunReport {
                status: RunStatus::Failed(e),
                end_time: spec.start,
                steps: 0,
                rows: 0,
                wall_time: wall.elapsed(),
                final_values: Vec::new(),
                columns: Vec::new(),
                coupling: None,
            })
        }
        Err(e) => return Err(e),
    };
    let columns = sys.record_columns();
    if let Some(o) = observer.as_mut() {
        o.columns(&columns);
    }
    let rec = match csv {
        Some(p) => Some(Recorder::create(p, &columns)?.with_text_columns(sys.text_columns())),
        None => None,
    };
    let mut run = Run::new(spec, opts, progress, observer, rec);
    let status = match run.run_to_stop(&mut sys) {
        Ok(s) => s,
        Err(e @ Error::Fmu(_)) => RunStatus::Failed(e),
        Err(e) => return Err(e),
    };
    if matches!(status, RunStatus::Terminated { .. }) {
        run.record_end(&mut sys)?;
    }
    let end_time = sys.time();
    if status.is_ok() {
        sys.terminate();
    }
    let Run { rec, steps, have_row, progress, .. } = run;
    let rows = match rec {
        Some(r) => r.finish()?,
        None => 0,
    };
    let final_values =
        if have_row { columns.iter().cloned().zip(sys.row.iter().copied()).collect() } else { Vec::new() };
    progress(end_time);
    let coupling = sys.coupling_statistics();
    Ok(RunReport {
        status,
        end_time,
        steps,
        rows,
        wall_time: wall.elapsed(),
        final_values,
        columns,
        coupling,
    })
}

/// A run from its start to its stop time: where its rows go (the CSV, every `record.every`
/// steps, and the observer, every step) and how far it got.
struct Run<'a, 'o> {
    spec: &'a SystemSpec,
    opts: &'a RunOptions,
    progress: &'a mut dyn FnMut(f64),
    observer: Option<&'o mut dyn RowObserver>,
    rec: Option<Recorder>,
    /// Full steps, then whether a shorter last one reaches the stop time.
    n_full: u64,
    last_partial: bool,
    /// Communication steps done.
    steps: u64,
    last_row_time: f64,
    /// Whether the start was sampled: then the last row is the run's final values.
    have_row: bool,
}

impl<'a, 'o> Run<'a, 'o> {
    fn new(
        spec: &'a SystemSpec,
        opts: &'a RunOptions,
        progress: &'a mut dyn FnMut(f64),
        mut observer: Option<&'o mut dyn RowObserver>,
        rec: Option<Recorder>,
    ) -> Run<'a, 'o> {
        let (n_full, last_partial) = spec.steps();
        let last_partial = last_partial.is_some();
        if let Some(o) = observer.as_mut() {
            o.expect_rows(usize::try_from(n_full + 1 + u64::from(last_partial)).unwrap_or(usize::MAX));
        }
        Run {
            spec,
            opts,
            progress,
            observer,
            rec,
            n_full,
            last_partial,
            steps: 0,
            last_row_time: spec.start,
            have_row: false,
        }
    }

    /// Initializes `sys`, records its start, and steps it to the stop time, unless an FMU ends
    /// the run first or it is cancelled.
    fn run_to_stop(&mut self, sys: &mut System) -> Result<RunStatus> {
        let spec = self.spec;
        sys.initialize()?;
        let row = sys.sample()?;
        if let Some(o) = self.observer.as_mut() {
            o.row(spec.start, row);
        }
        if let Some(r) = self.rec.as_mut() {
            sys.record(r, spec.start)?;
        }
        self.have_row = true;
        let total = self.n_full + self.last_partial as u64;
        for k in 1..=total {
            // Communication points are start + k step, not a running sum, so they do not
            // drift; the step is the difference of two points, so an FMU that computes t + h
            // lands on the point exactly (as fmpy does it).
            let t_next = if k <= self.n_full { spec.start + k as f64 * spec.step } else { spec.stop };
            if self.opts.cancel.as_ref().is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed)) {
                return Ok(RunStatus::Interrupted);
            }
            let t0 = sys.time();
            match sys.advance(t_next)? {
                SystemStep::Done => {}
                SystemStep::Terminated { instance, time } => {
                    // The run ends at the FMU's last successful time (as fmpy ends it).
                    if time > t0 {
                        sys.time = time;
                        self.steps = k;
                    }
                    return Ok(RunStatus::Terminated { instance });
                }
            }
            sys.time = t_next;
            self.steps = k;
            self.pass_row(sys, k == total)?;
            if k & 1023 == 0 {
                (self.progress)(sys.time());
            }
        }
        Ok(RunStatus::Completed)
    }

    /// After step `self.steps`: the row to the observer, and to the CSV every `record.every`
    /// steps and at the `last`.
    fn pass_row(&mut self, sys: &mut System, last: bool) -> Result<()> {
        let t = sys.time();
        if let Some(o) = self.observer.as_mut() {
            let row = sys.sample()?;
            o.row(t, row);
        }
        if self.steps.is_multiple_of(self.spec.record_every.max(1)) || last {
            // Sampled with or without a CSV: the last row is the run's final values.
            match self.rec.as_mut() {
                Some(r) => sys.record(r, t)?,
                // The observer's sample above is this step's row.
                None if self.observer.is_some() => {}
                None => drop(sys.sample()?),
            }
            self.last_row_time = t;
        }
        Ok(())
    }

    /// A clean early end records the state it ended in, at the time it ended, if that row is
    /// not written yet.
    fn record_end(&mut self, sys: &mut System) -> Result<()> {
        if sys.time() == self.last_row_time {
            return Ok(());
        }
        let t = sys.time();
        // An FMU that cannot be read after it ended leaves the rows before (not an error).
        if let Ok(row) = sys.sample() {
            if let Some(o) = self.observer.as_mut() {
                o.row(t, row);
            }
            if let Some(r) = self.rec.as_mut() {
                if let Ok(texts) = sys.sample_texts() {
                    r.row(t, sys.sample()?, &texts)?;
                }
            }
        }
        Ok(())
    }
}

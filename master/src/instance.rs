//! Loading an unpacked FMU's binary and driving one instance through safe, typed calls.
//!
//! Every function pointer is resolved when the binary is loaded, so a missing required symbol
//! is a load error rather than a crash mid-run. Calls return `Result`; a failed call carries
//! the FMU's own recent log messages, the instance name and (when known) the time.

use crate::archive::{self, Limits};
use crate::error::{Error, FmuCallError, LogRecord, Result};
use crate::functions3::{resolve3, Functions3};
use crate::model_description::{ModelDescription, Native, ScalarVariable, Value, VarType};
use fmi2_abi as abi;
use fmi3_abi as abi3;
use libloading::Library;
use std::collections::VecDeque;
use std::ffi::{CStr, CString};
use std::os::raw::{c_char, c_int, c_void};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use tempfile::TempDir;

use trace::{Bools, Ptr, Ret, Show, Word, B2, B3};

/// One line of the FMI call trace when tracing is on: `$function` on the instance, its
/// `name = value` arguments (the standard's names) and what it returned. Nothing is evaluated
/// when tracing is off.
macro_rules! traced {
    ($self:ident, $function:expr, $ret:expr $(, $name:ident = $value:expr)* $(,)?) => {
        if let Some(t) = $self.trace.as_deref_mut() {
            t.call($function, &[$((stringify!($name), &$value as &dyn Show)),*], $ret)
        }
    };
}

/// A get or set of `$vrs` with `$values` (as long as the values passed), in the argument names
/// of the FMU's version.
macro_rules! traced_values {
    ($self:ident, $function:expr, $code:expr, $vrs:expr, $values:expr) => {
        if $self.env.fmi3 {
            traced!(
                $self,
                $function,
                Ret::Status($code),
                valueReferences = $vrs,
                nValueReferences = $vrs.len(),
                values = $values,
                nValues = $values.len(),
            );
        } else {
            traced!($self, $function, Ret::Status($code), vr = $vrs, nvr = $vrs.len(), value = $values);
        }
    };
}

/// Before a call an FMU may crash in: the trace so far goes to the file.
macro_rules! trace_flush {
    ($self:ident) => {
        if let Some(t) = $self.trace.as_deref() {
            t.flush()
        }
    };
}

/// A get or set of scalars whose two versions differ only in the function and FMI 3.0's
/// `nValues`: `$f2` (`$fmi2`) or `$f3` (`$fmi3`, nValues = n: every variable this master moves
/// so is a scalar) of `$vrs` and the values at `$xp`, traced as `$values` and checked.
macro_rules! scalars {
    ($self:ident, $f2:ident $fmi2:literal, $f3:ident $fmi3:literal, $vrs:expr, $xp:expr, $values:expr) => {{
        let (n, vp, xp) = ($vrs.len(), $vrs.as_ptr(), $xp);
        match &$self.fmu.f {
            Api::V2(f) => {
                let call = f.$f2;
                $self.guard($fmi2)?;
                // SAFETY: the invariant of `Instance` (a live component, arrays of the lengths passed).
                let st = unsafe { call($self.comp, vp, n, xp) };
                traced_values!($self, $fmi2, st.0, $vrs, $values);
                $self.check($fmi2, st)
            }
            Api::V3(f) => {
                let call = f.$f3;
                $self.guard($fmi3)?;
                // SAFETY: as above; scalars only (nValues = n).
                let st = unsafe { call($self.comp, vp, n, xp, n) };
                traced_values!($self, $fmi3, st.0, $vrs, $values);
                $self.check3($fmi3, st)
            }
        }
    }};
}

// After the macros, which they use.
pub mod trace;
mod values3;

/// `windows`, `macos` or `other`, by the host's OS: the one choice behind each name below.
const fn by_os(windows: &'static str, macos: &'static str, other: &'static str) -> &'static str {
    if cfg!(target_os = "windows") {
        windows
    } else if cfg!(target_os = "macos") {
        macos
    } else {
        other
    }
}

/// The FMI 2.0 platform folder for this host.
pub(crate) const PLATFORM: &str = by_os("win64", "darwin64", "linux64");
/// The FMI 3.0 platform tuple for this host (`<arch>-<sys>`).
pub(crate) const PLATFORM3: &str = if cfg!(target_arch = "aarch64") {
    by_os("x86_64-windows", "aarch64-darwin", "aarch64-linux")
} else {
    by_os("x86_64-windows", "x86_64-darwin", "x86_64-linux")
};
/// Shared-library suffix on this host.
pub(crate) const LIB_SUFFIX: &str = by_os("dll", "dylib", "so");

// The C enums are `int` newtypes in fmi2-abi, so any status an FMU returns is defined
// behaviour; the standard's function types are used as they are.
type St = abi::fmi2Status;

struct Functions {
    get_types_platform: abi::fmi2GetTypesPlatformTYPE,
    get_version: abi::fmi2GetVersionTYPE,
    set_debug_logging: abi::fmi2SetDebugLoggingTYPE,
    instantiate: abi::fmi2InstantiateTYPE,
    free_instance: abi::fmi2FreeInstanceTYPE,
    setup_experiment: abi::fmi2SetupExperimentTYPE,
    enter_initialization_mode: abi::fmi2EnterInitializationModeTYPE,
    exit_initialization_mode: abi::fmi2ExitInitializationModeTYPE,
    terminate: abi::fmi2TerminateTYPE,
    reset: abi::fmi2ResetTYPE,
    get_real: abi::fmi2GetRealTYPE,
    get_integer: abi::fmi2GetIntegerTYPE,
    get_boolean: abi::fmi2GetBooleanTYPE,
    get_string: abi::fmi2GetStringTYPE,
    set_real: abi::fmi2SetRealTYPE,
    set_integer: abi::fmi2SetIntegerTYPE,
    set_boolean: abi::fmi2SetBooleanTYPE,
    set_string: abi::fmi2SetStringTYPE,
    do_step: abi::fmi2DoStepTYPE,
    // Optional for this master: used when present.
    get_boolean_status: Option<abi::fmi2GetBooleanStatusTYPE>,
    get_real_status: Option<abi::fmi2GetRealStatusTYPE>,
    // For a rollback (the adaptive algorithm), when the FMU says canGetAndSetFMUstate.
    get_fmu_state: Option<abi::fmi2GetFMUstateTYPE>,
    set_fmu_state: Option<abi::fmi2SetFMUstateTYPE>,
    free_fmu_state: Option<abi::fmi2FreeFMUstateTYPE>,
}

extern "C" {
    // src/logger.c
    fn cosim_logger(
        env: abi::fmi2ComponentEnvironment,
        instance: abi::fmi2String,
        status: abi::fmi2Status,
        category: abi::fmi2String,
        message: abi::fmi2String,
        ...
    );
    fn cosim_calloc(n: usize, size: usize) -> *mut c_void;
    fn cosim_free(p: *mut c_void);
}

/// The functions of one FMI version's binary.
enum Api {
    V2(Functions),
    V3(Functions3),
}

/// An unpacked FMU with its binary loaded. Shared by all instances made from it.
pub struct Fmu {
    /// Its `modelDescription.xml`.
    pub md: ModelDescription,
    /// The `.fmu` file it came from.
    pub archive: PathBuf,
    /// Where it is unpacked.
    pub dir: PathBuf,
    /// The loaded platform binary.
    pub binary: PathBuf,
    /// Standard functions the binary does not export (empty for a complete FMU).
    pub missing_functions: Vec<&'static str>,
    f: Api,
    /// An instance of this library returned fmi2Fatal (or its instantiation failed): FMI 2.0
    /// then holds every instance of the FMU corrupt, so no new one is made in it.
    poisoned: std::sync::atomic::AtomicBool,
    // Field order is drop order: the library is unloaded before its folder is removed.
    _lib: Library,
    _guard: Option<Arc<TempDir>>,
}

impl std::fmt::Debug for Fmu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fmu").field("archive", &self.archive).field("model", &self.md.model_name).finish()
    }
}

fn bin_err(path: &Path, message: impl Into<String>) -> Error {
    Error::Binary { path: path.to_path_buf(), message: message.into() }
}

/// The functions of `names` that `lib` does not export.
fn absent(lib: &Library, names: &[&'static str]) -> Vec<&'static str> {
    // SAFETY: only the symbol's presence is checked; it is not called.
    names
        .iter()
        .copied()
        .filter(|name| unsafe { lib.get::<*const c_void>(name.as_bytes()) }.is_err())
        .collect()
}

#[cold]
fn unexported(archive: &Path, name: &str) -> Error {
    bin_err(archive, format!("the binary does not export the required function {name}"))
}

impl Fmu {
    /// Unpacks `archive` into a fresh temporary folder and loads it.
    pub fn load(archive: &Path) -> Result<Arc<Fmu>> {
        let tmp = crate::output::scratch_dir("fmu")?;
        let dir = tmp.path().to_path_buf();
        Fmu::load_into(archive, &dir, Some(Arc::new(tmp)), &Limits::default(), None)
    }

    /// Unpacks `archive` into `dir` (an empty folder; through `cache` if given) and loads it;
    /// `guard` is kept alive as long as the FMU (a temporary folder to remove afterwards).
    pub fn load_into(
        archive: &Path,
        dir: &Path,
        guard: Option<Arc<TempDir>>,
        limits: &Limits,
        cache: Option<&crate::unpack_cache::UnpackCache>,
    ) -> Result<Arc<Fmu>> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(format!("creating {}", dir.display()), e))?;
        match cache {
            Some(c) => c.unpack(archive, dir, limits)?,
            None => {
                archive::unpack(archive, dir, limits)?;
            }
        }
        let md = read_model_description(archive, dir, limits)?;
        // Some: read_model_description refuses an FMU without co-simulation.
        let id = md.co_simulation.as_ref().map_or(String::new(), |cs| cs.model_identifier.clone());
        let platform = if md.is_fmi3() { PLATFORM3 } else { PLATFORM };
        let binary = binary_path(archive, dir, platform, &id)?;
        let lib = open_library(archive, &binary, platform, &id)?;
        let (f, missing_functions) =
            if md.is_fmi3() { Fmu::load3(&md, archive, &lib)? } else { Fmu::load2(archive, &lib)? };
        Ok(Arc::new(Fmu {
            md,
            archive: archive.to_path_buf(),
            dir: dir.to_path_buf(),
            binary,
            missing_functions,
            f,
            poisoned: Default::default(),
            _lib: lib,
            _guard: guard,
        }))
    }

    /// The FMI 2.0 half of [`Fmu::load_into`]: resolve the fmi2 functions and check the
    /// platform and version the binary reports; the functions and the optional ones missing.
    fn load2(archive: &Path, lib: &Library) -> Result<(Api, Vec<&'static str>)> {
        let missing_functions = absent(lib, &abi::CS_FUNCTIONS);
        let f = resolve(lib).map_err(|name| unexported(archive, name))?;
        // SAFETY: both return pointers to static C strings per the standard; NULL is handled.
        let platform = unsafe { cstr_opt((f.get_types_platform)()) };
        if platform.as_deref() != Some(abi::TYPES_PLATFORM) {
            return Err(bin_err(
                archive,
                format!("fmi2GetTypesPlatform returned {platform:?}, expected \"default\""),
            ));
        }
        // SAFETY: as for fmi2GetTypesPlatform above.
        let version = unsafe { cstr_opt((f.get_version)()) };
        if !version.as_deref().unwrap_or("").starts_with("2.") {
            return Err(bin_err(archive, format!("fmi2GetVersion returned {version:?}, expected \"2.0\"")));
        }
        Ok((Api::V2(f), missing_functions))
    }

    /// The FMI 3.0 half of [`Fmu::load_into`]: refuse what this master cannot drive (naming the
    /// capability), resolve the fmi3 functions and check the version, as [`Fmu::load2`].
    fn load3(md: &ModelDescription, archive: &Path, lib: &Library) -> Result<(Api, Vec<&'static str>)> {
        if let Some(clock) = md.unmoved.iter().find(|u| u.ty == "Clock") {
            return Err(bin_err(archive, format!("`{}` is {}", clock.name, clock.reason)));
        }
        let missing_functions = absent(lib, &abi3::FUNCTIONS);
        let f = resolve3(lib).map_err(|name| unexported(archive, name))?;
        // SAFETY: returns a pointer to a static C string per the standard; NULL is handled.
        let version = unsafe { cstr_opt((f.get_version)()) };
        if !version.as_deref().unwrap_or("").starts_with("3.") {
            return Err(bin_err(archive, format!("fmi3GetVersion returned {version:?}, expected \"3.0\"")));
        }
        Ok((Api::V3(f), missing_functions))
    }

    /// Whether an instance of this library failed fatally (see the field).
    pub fn is_poisoned(&self) -> bool {
        self.poisoned.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The resources folder as the FMU's version wants it: FMI 2.0 a `file://` URI, FMI 3.0 a
    /// native path ending in the separator.
    pub(crate) fn resource_location(&self) -> String {
        if self.md.is_fmi3() {
            let abs = std::fs::canonicalize(&self.dir).unwrap_or_else(|_| self.dir.clone()).join("resources");
            format!("{}{}", abs.display(), std::path::MAIN_SEPARATOR)
        } else {
            self.resource_uri()
        }
    }

    /// `file://` URI of the resources folder, as fmpy passes it (absolute, percent-encoded).
    pub(crate) fn resource_uri(&self) -> String {
        let p = self.dir.join("resources");
        let abs = std::fs::canonicalize(&self.dir).map(|d| d.join("resources")).unwrap_or(p);
        file_uri(&abs)
    }
}

/// `file:///abs/path` with every byte outside the URI "unreserved" set and `/` percent-encoded.
pub(crate) fn file_uri(path: &Path) -> String {
    let s = path.to_string_lossy();
    let mut out = String::from("file://");
    if !s.starts_with('/') {
        out.push('/');
    }
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

unsafe fn cstr_opt(p: *const c_char) -> Option<String> {
    if p.is_null() {
        None
    } else {
        Some(CStr::from_ptr(p).to_string_lossy().into_owned())
    }
}

fn resolve(lib: &Library) -> std::result::Result<Functions, &'static str> {
    macro_rules! req {
        ($name:literal) => {
            // SAFETY: the type is the standard's signature for this symbol (see the note on St).
            *unsafe { lib.get(concat!($name, "\0").as_bytes()) }.map_err(|_| $name)?
        };
    }
    macro_rules! opt {
        ($name:literal) => {
            // SAFETY: as in req!: the standard's signature for this symbol.
            unsafe { lib.get(concat!($name, "\0").as_bytes()) }.ok().map(|s| *s)
        };
    }
    Ok(Functions {
        get_types_platform: req!("fmi2GetTypesPlatform"),
        get_version: req!("fmi2GetVersion"),
        set_debug_logging: req!("fmi2SetDebugLogging"),
        instantiate: req!("fmi2Instantiate"),
        free_instance: req!("fmi2FreeInstance"),
        setup_experiment: req!("fmi2SetupExperiment"),
        enter_initialization_mode: req!("fmi2EnterInitializationMode"),
        exit_initialization_mode: req!("fmi2ExitInitializationMode"),
        terminate: req!("fmi2Terminate"),
        reset: req!("fmi2Reset"),
        get_real: req!("fmi2GetReal"),
        get_integer: req!("fmi2GetInteger"),
        get_boolean: req!("fmi2GetBoolean"),
        get_string: req!("fmi2GetString"),
        set_real: req!("fmi2SetReal"),
        set_integer: req!("fmi2SetInteger"),
        set_boolean: req!("fmi2SetBoolean"),
        set_string: req!("fmi2SetString"),
        do_step: req!("fmi2DoStep"),
        get_boolean_status: opt!("fmi2GetBooleanStatus"),
        get_real_status: opt!("fmi2GetRealStatus"),
        get_fmu_state: opt!("fmi2GetFMUstate"),
        set_fmu_state: opt!("fmi2SetFMUstate"),
        free_fmu_state: opt!("fmi2FreeFMUstate"),
    })
}

/// How many of an instance's latest log messages are kept to explain an error.
const KEPT_MESSAGES: usize = 64;

/// What `componentEnvironment` points to. `#[repr(C)]` with `forward` first: logger.c calls it.
#[repr(C)]
struct LogEnv {
    forward: unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char),
    name: String,
    records: Mutex<VecDeque<LogRecord>>,
    /// Statuses are named as the FMU's version names them.
    fmi3: bool,
}

/// FMI 3.0's `logMessage`: the message comes formatted, with no instance name.
unsafe extern "C" fn log3(
    env: abi3::fmi3InstanceEnvironment,
    status: abi3::fmi3Status,
    category: abi3::fmi3String,
    message: abi3::fmi3String,
) {
    // SAFETY: the same contract as the FMI 2.0 path through logger.c: env is our LogEnv.
    unsafe { forward_log(env, std::ptr::null(), status.0, category, message) }
}

unsafe extern "C" fn forward_log(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    // Never unwind into the FMU's C code.
    let _ = std::panic::catch_unwind(|| {
        // SAFETY: env is the LogEnv this module passed to fmi2Instantiate; it outlives the
        // instance. The strings come from the FMU (possibly NULL) and from logger.c.
        let env = unsafe { &*(env as *const LogEnv) };
        // SAFETY: NULL or NUL-terminated strings from the FMU and logger.c, alive for the call.
        let category = unsafe { cstr_opt(category) }.unwrap_or_default();
        // SAFETY: NULL or NUL-terminated strings from the FMU and logger.c, alive for the call.
        let message = unsafe { cstr_opt(message) }.unwrap_or_default();
        // SAFETY: NULL or NUL-terminated strings from the FMU and logger.c, alive for the call.
        let claimed = unsafe { cstr_opt(instance) };
        let who = match claimed {
            Some(n) if n != env.name && !n.is_empty() => format!("{} ({n})", env.name),
            _ => env.name.clone(),
        };
        let level = match status {
            0 => log::Level::Debug,
            1 | 2 => log::Level::Warn,
            _ => log::Level::Error,
        };
        log::log!(target: "fmu", level, "[{who}] {category}: {message}");
        let status = if env.fmi3 { abi3::fmi3Status(status).name() } else { abi::fmi2Status(status).name() };
        let record = LogRecord { status, category, message };
        if let Ok(mut r) = env.records.lock() {
            if r.len() == KEPT_MESSAGES {
                r.pop_front();
            }
            r.push_back(record);
        }
    });
}

/// (tolerance, start time, stop time), as `fmi2SetupExperiment` takes them.
type Experiment = (Option<f64>, f64, Option<f64>);

/// Options for [`Instance::new`].
#[derive(Debug, Clone, Default)]
pub struct InstanceOptions {
    /// `loggingOn` for fmi2Instantiate (the FMU's debug logging).
    pub logging_on: bool,
    /// Write every FMI call of the instance into this trace (`--trace-fmi`).
    pub trace: Option<trace::Trace>,
}

/// What a `fmi2DoStep` call came to (errors are `Err`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepOutcome {
    /// The step completed.
    Done,
    /// `fmi2Discard`; `terminated` from `fmi2GetBooleanStatus(fmi2Terminated)`.
    Discarded {
        /// The FMU asks to end the simulation.
        terminated: bool,
        /// `fmi2LastSuccessfulTime`, when the FMU reports it.
        last_successful_time: Option<f64>,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Health {
    Ok,
    /// After fmi2Error: only fmi2FreeInstance (and Reset) are allowed.
    Failed,
    /// After fmi2Fatal: not even fmi2FreeInstance.
    Fatal,
}

/// One FMI 2.0 co-simulation instance.
///
/// Invariant, on which every call into the FMU relies: `comp` is a component the FMU returned
/// and has not freed (only `Drop` frees it), each array passed holds the count passed with it
/// (the setters and getters check that value references and values have one length), and each
/// string passed is NUL-terminated and outlives the call.
pub struct Instance {
    comp: abi::fmi2Component,
    health: Health,
    time: Option<f64>,
    /// FMI 3.0 has no `fmi2SetupExperiment`: its arguments wait for
    /// `fmi3EnterInitializationMode`.
    experiment: Experiment,
    /// The rollback point of [`Instance::save_state`] (the FMU's state handle; NULL: none).
    saved: *mut c_void,
    // Kept alive as long as the instance: FMUs may hold on to the pointers they were given.
    env: Box<LogEnv>,
    _callbacks: Option<Box<abi::fmi2CallbackFunctions>>,
    _name: CString,
    _guid: CString,
    _resources: CString,
    fmu: Arc<Fmu>,
    /// `--trace-fmi`: `None` when off (each call then tests this once, and formats nothing).
    trace: Option<Box<trace::Tracer>>,
}

// SAFETY: FMI 2.0 allows an instance to be called from any thread as long as calls are not
// concurrent, which `&mut self` on every call guarantees.
unsafe impl Send for Instance {}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instance").field("name", &self.env.name).finish()
    }
}

impl Instance {
    /// Instantiates `fmu` as `name` (`fmi2Instantiate` or `fmi3InstantiateCoSimulation`).
    pub fn new(fmu: &Arc<Fmu>, name: &str, opts: InstanceOptions) -> Result<Instance> {
        let cname = CString::new(name)
            .map_err(|_| Error::Usage(format!("instance name `{name}` contains a NUL byte")))?;
        let guid = CString::new(fmu.md.guid.clone())
            .map_err(|_| Error::Usage("the FMU's guid contains a NUL byte".into()))?;
        let resources = CString::new(fmu.resource_location())
            .map_err(|_| Error::Usage("the resources path contains a NUL byte".into()))?;
        let env = Box::new(LogEnv {
            forward: forward_log,
            name: name.to_string(),
            records: Mutex::new(VecDeque::new()),
            fmi3: fmu.md.is_fmi3(),
        });
        let mut tracer = opts.trace.as_ref().map(|t| t.tracer(name, fmu.md.is_fmi3()));
        if let Some(t) = tracer.as_deref_mut() {
            trace_origin(t, fmu);
        }
        let call = Instantiation {
            fmu,
            name,
            cname: &cname,
            guid: &guid,
            resources: &resources,
            env_ptr: &*env as *const LogEnv as *mut c_void,
            logging_on: opts.logging_on,
        };
        // Instantiation is serialized process-wide: exporters often do one-time global set-up
        // there (pythonfmu starts its interpreter) that races when sweep workers start together.
        static INSTANTIATE: Mutex<()> = Mutex::new(());
        let serial = INSTANTIATE.lock().unwrap_or_else(|e| e.into_inner());
        let (comp, callbacks) = match &fmu.f {
            Api::V2(f) => {
                let (comp, callbacks) = call.fmi2(f, tracer.as_deref_mut());
                (comp, Some(callbacks))
            }
            Api::V3(f) => (call.fmi3(f, tracer.as_deref_mut()), None),
        };
        if let Some(t) = tracer.as_deref_mut() {
            t.component(comp);
        }
        drop(serial);
        let mut inst = Instance {
            comp,
            health: Health::Ok,
            time: None,
            experiment: (None, 0.0, None),
            saved: std::ptr::null_mut(),
            env,
            _callbacks: callbacks,
            _name: cname,
            _guid: guid,
            _resources: resources,
            fmu: fmu.clone(),
            trace: tracer,
        };
        if comp.is_null() {
            inst.fatal();
            let function = inst.name_of("fmi2Instantiate", "fmi3InstantiateCoSimulation");
            return Err(inst.error(function, "NULL (instantiation failed)".into()));
        }
        if !opts.logging_on {
            inst.log_problems_only()?;
        }
        Ok(inst)
    }

    /// Some exporters (pythonfmu among them) stay silent about their own failures unless logging
    /// is on: with logging off, turn on just the categories that report problems.
    fn log_problems_only(&mut self) -> Result<()> {
        let fmu = self.fmu.clone();
        let problems: Vec<&str> = fmu
            .md
            .log_categories
            .iter()
            .map(String::as_str)
            .filter(|c| {
                let c = c.to_ascii_lowercase();
                ["error", "fatal", "warning", "discard"].iter().any(|w| c.contains(w))
            })
            .collect();
        if !problems.is_empty() {
            self.set_debug_logging(true, &problems)?;
        }
        Ok(())
    }

    /// The instance's name in the study.
    pub fn name(&self) -> &str {
        &self.env.name
    }

    /// The FMU it was made from.
    pub fn fmu(&self) -> &Arc<Fmu> {
        &self.fmu
    }

    /// The FMU's model description.
    pub fn model_description(&self) -> &ModelDescription {
        &self.fmu.md
    }

    /// The time shown in error messages of later calls.
    pub fn set_time(&mut self, t: f64) {
        self.time = Some(t);
    }

    /// The FMU's latest log messages (up to 64), oldest first.
    pub(crate) fn recent_messages(&self) -> Vec<LogRecord> {
        self.env.records.lock().map(|r| r.iter().cloned().collect()).unwrap_or_default()
    }

    /// The name of a call in the FMU's version.
    #[inline]
    fn name_of(&self, fmi2: &'static str, fmi3: &'static str) -> &'static str {
        match self.fmu.f {
            Api::V2(_) => fmi2,
            Api::V3(_) => fmi3,
        }
    }

    #[cold]
    fn fatal(&mut self) {
        self.health = Health::Fatal;
        self.fmu.poisoned.store(true, std::sync::atomic::Ordering::Relaxed);
    }

    #[cold]
    fn error(&self, function: &'static str, status: String) -> Error {
        let messages = self.env.records.lock().map(|mut r| r.drain(..).collect()).unwrap_or_default();
        Error::Fmu(Box::new(FmuCallError {
            instance: self.env.name.clone(),
            function,
            status,
            time: self.time,
            messages,
        }))
    }

    #[inline]
    fn guard(&self, function: &'static str) -> Result<()> {
        match self.health {
            Health::Ok => Ok(()),
            _ => Err(self.error(function, "not called: the instance failed earlier".into())),
        }
    }

    #[inline]
    fn check(&mut self, function: &'static str, st: St) -> Result<()> {
        match st.0 {
            0 | 1 => Ok(()),
            code => Err(self.refused(function, code)),
        }
    }

    /// FMI 3.0's statuses are FMI 2.0's numbers (OK 0 to Fatal 4, no Pending).
    #[inline]
    fn check3(&mut self, function: &'static str, st: abi3::fmi3Status) -> Result<()> {
        self.check(function, abi::fmi2Status(st.0))
    }

    #[cold]
    #[inline(never)]
    fn refused(&mut self, function: &'static str, code: c_int) -> Error {
        let name = if self.env.fmi3 { abi3::fmi3Status(code).name() } else { abi::fmi2Status(code).name() };
        match code {
            2 => {}
            4 => self.fatal(),
            _ => self.health = Health::Failed,
        }
        self.error(function, name)
    }

    pub(crate) fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<()> {
        let function = self.name_of("fmi2SetDebugLogging", "fmi3SetDebugLogging");
        self.guard(function)?;
        let cats: Vec<CString> = categories
            .iter()
            .map(|c| CString::new(*c).map_err(|_| Error::Usage("category with NUL".into())))
            .collect::<Result<_>>()?;
        let ptrs: Vec<*const c_char> = cats.iter().map(|c| c.as_ptr()).collect();
        let code = match &self.fmu.f {
            Api::V2(f) => {
                // SAFETY: the invariant of `Instance` (a live component, arrays of the lengths passed).
                unsafe { (f.set_debug_logging)(self.comp, on as c_int, ptrs.len(), ptrs.as_ptr()) }.0
            }
            // SAFETY: the invariant of `Instance` (a live component, arrays of the lengths passed).
            Api::V3(f) => unsafe { (f.set_debug_logging)(self.comp, on as u8, ptrs.len(), ptrs.as_ptr()) }.0,
        };
        let logging_on = trace::flag(self.env.fmi3, on);
        traced!(
            self,
            function,
            Ret::Status(code),
            loggingOn = logging_on,
            nCategories = ptrs.len(),
            categories = categories
        );
        self.check(function, abi::fmi2Status(code))
    }

    /// `fmi2SetupExperiment`; for FMI 3.0 the arguments are kept for
    /// `fmi3EnterInitializationMode`, which takes them.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Result<()> {
        self.guard(self.name_of("fmi2SetupExperiment", "fmi3EnterInitializationMode"))?;
        self.time = Some(start);
        if let Some(t) = self.trace.as_deref_mut() {
            t.at(start);
        }
        let Api::V2(f) = &self.fmu.f else {
            self.experiment = (tolerance, start, stop);
            return Ok(());
        };
        let (setup, comp) = (f.setup_experiment, self.comp);
        self.experiment_call("fmi2SetupExperiment", (tolerance, start, stop), |a, b, c, d, e| {
            // SAFETY: the invariant of `Instance` (a live component).
            unsafe { setup(comp, a, b, c, d, e) }.0
        })
    }

    /// Calls `call` with the experiment's arguments (toleranceDefined, tolerance, startTime,
    /// stopTimeDefined, stopTime: fmi2SetupExperiment and fmi3EnterInitializationMode take the
    /// same, but for the C type of the flags), traces and checks it.
    fn experiment_call<B: From<bool>>(
        &mut self,
        function: &'static str,
        (tol, start, stop): Experiment,
        call: impl FnOnce(B, f64, f64, B, f64) -> c_int,
    ) -> Result<()> {
        let code =
            call(tol.is_some().into(), tol.unwrap_or(0.0), start, stop.is_some().into(), stop.unwrap_or(0.0));
        let fmi3 = self.env.fmi3;
        traced!(
            self,
            function,
            Ret::Status(code),
            toleranceDefined = trace::flag(fmi3, tol.is_some()),
            tolerance = tol.unwrap_or(0.0),
            startTime = start,
            stopTimeDefined = trace::flag(fmi3, stop.is_some()),
            stopTime = stop.unwrap_or(0.0),
        );
        self.check(function, abi::fmi2Status(code))
    }

    /// `fmi2EnterInitializationMode`, after `fmi2SetupExperiment`.
    pub fn enter_initialization_mode(&mut self) -> Result<()> {
        let function = self.name_of("fmi2EnterInitializationMode", "fmi3EnterInitializationMode");
        self.guard(function)?;
        trace_flush!(self);
        match &self.fmu.f {
            Api::V2(f) => {
                // SAFETY: the invariant of `Instance` (a live component).
                let st = unsafe { (f.enter_initialization_mode)(self.comp) };
                traced!(self, function, Ret::Status(st.0));
                self.check(function, st)
            }
            Api::V3(f) => {
                let (enter, comp) = (f.enter_initialization_mode, self.comp);
                self.experiment_call(function, self.experiment, |a, b, c, d, e| {
                    // SAFETY: as above.
                    unsafe { enter(comp, a, b, c, d, e) }.0
                })
            }
        }
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> Result<()> {
        let function = self.name_of("fmi2ExitInitializationMode", "fmi3ExitInitializationMode");
        self.guard(function)?;
        let code = self.bare(function, |f| f.exit_initialization_mode, |f| f.exit_initialization_mode);
        self.check(function, abi::fmi2Status(code))
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Result<()> {
        let function = self.name_of("fmi2Terminate", "fmi3Terminate");
        self.guard(function)?;
        let code = self.bare(function, |f| f.terminate, |f| f.terminate);
        self.check(function, abi::fmi2Status(code))
    }

    /// `fmi2Reset`: back to the instantiated state.
    pub fn reset(&mut self) -> Result<()> {
        let function = self.name_of("fmi2Reset", "fmi3Reset");
        if self.health == Health::Fatal {
            return Err(self.error(function, "not called after the FMU's fatal status".into()));
        }
        let code = self.bare(function, |f| f.reset, |f| f.reset);
        if code <= 1 {
            self.health = Health::Ok;
        }
        self.check(function, abi::fmi2Status(code))
    }

    /// Calls the function that `v2` or `v3` picks, in the FMU's version, of those that take only
    /// the instance (the trace flushed first, as the FMU may crash); the caller checks the code.
    fn bare(
        &mut self,
        function: &'static str,
        v2: fn(&Functions) -> unsafe extern "C" fn(abi::fmi2Component) -> St,
        v3: fn(&Functions3) -> unsafe extern "C" fn(abi3::fmi3Instance) -> abi3::fmi3Status,
    ) -> c_int {
        trace_flush!(self);
        let code = match &self.fmu.f {
            // SAFETY: the invariant of `Instance` (a live component).
            Api::V2(f) => unsafe { v2(f)(self.comp) }.0,
            // SAFETY: as above.
            Api::V3(f) => unsafe { v3(f)(self.comp) }.0,
        };
        traced!(self, function, Ret::Status(code));
        code
    }

    #[inline]
    fn lengths(vrs: usize, values: usize) -> Result<()> {
        if vrs != values {
            return Err(Self::length_mismatch(vrs, values));
        }
        Ok(())
    }

    #[cold]
    #[inline(never)]
    fn length_mismatch(vrs: usize, values: usize) -> Error {
        Error::Usage(format!("{vrs} value references but room for {values} values"))
    }

    /// `fmi2GetReal` of `vrs` into `out` (as long as `vrs`).
    #[inline]
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        Self::lengths(vrs.len(), out.len())?;
        scalars!(self, get_real "fmi2GetReal", get_float64 "fmi3GetFloat64", vrs, out.as_mut_ptr(), &*out)
    }

    /// `fmi2GetInteger` of `vrs` into `out` (as long as `vrs`).
    #[inline]
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<()> {
        Self::lengths(vrs.len(), out.len())?;
        scalars!(self, get_integer "fmi2GetInteger", get_int32 "fmi3GetInt32", vrs, out.as_mut_ptr(), &*out)
    }

    /// Booleans as the C `fmi2Boolean` (an `int`, 0 false): avoids a conversion per value for
    /// FMI 2.0; FMI 3.0's C `bool` is converted.
    #[inline]
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<()> {
        Self::lengths(vrs.len(), out.len())?;
        let n = vrs.len();
        match &self.fmu.f {
            Api::V2(f) => {
                let get = f.get_boolean;
                self.guard("fmi2GetBoolean")?;
                // SAFETY: the invariant of `Instance` (a live component, arrays of the lengths passed).
                let st = unsafe { get(self.comp, vrs.as_ptr(), n, out.as_mut_ptr()) };
                traced_values!(self, "fmi2GetBoolean", st.0, vrs, Bools(&*out));
                self.check("fmi2GetBoolean", st)
            }
            Api::V3(f) => {
                let get = f.get_boolean;
                self.guard("fmi3GetBoolean")?;
                let mut b = vec![0u8; n];
                // SAFETY: as above; scalars only (nValues = n).
                let st = unsafe { get(self.comp, vrs.as_ptr(), n, b.as_mut_ptr(), n) };
                traced_values!(self, "fmi3GetBoolean", st.0, vrs, Bools(&b[..]));
                self.check3("fmi3GetBoolean", st)?;
                for (o, x) in out.iter_mut().zip(b) {
                    *o = (x != 0) as i32;
                }
                Ok(())
            }
        }
    }

    pub(crate) fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>> {
        let n = vrs.len();
        let mut ptrs: Vec<abi::fmi2String> = vec![std::ptr::null(); n];
        let (function, code) = match &self.fmu.f {
            Api::V2(f) => {
                let get = f.get_string;
                self.guard("fmi2GetString")?;
                // SAFETY: the invariant of `Instance` (a live component, arrays of the lengths passed).
                ("fmi2GetString", unsafe { get(self.comp, vrs.as_ptr(), n, ptrs.as_mut_ptr()) }.0)
            }
            Api::V3(f) => {
                let get = f.get_string;
                self.guard("fmi3GetString")?;
                // SAFETY: as above; scalars only (nValues = n).
                ("fmi3GetString", unsafe { get(self.comp, vrs.as_ptr(), n, ptrs.as_mut_ptr(), n) }.0)
            }
        };
        // Copied at once: the FMU's strings are only valid until its next call (and are read
        // only when the call succeeded: after an error they may be anything).
        let strings: Vec<Option<String>> = if code <= 1 {
            // SAFETY: each pointer is NULL or a C string the FMU keeps until its next call.
            ptrs.into_iter().map(|p| unsafe { cstr_opt(p) }).collect()
        } else {
            vec![None; n]
        };
        traced_values!(self, function, code, vrs, strings);
        self.check(function, abi::fmi2Status(code))?;
        Ok(strings.into_iter().map(Option::unwrap_or_default).collect())
    }

    /// `fmi2SetReal` of `values` to `vrs`.
    #[inline]
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        Self::lengths(vrs.len(), values.len())?;
        scalars!(self, set_real "fmi2SetReal", set_float64 "fmi3SetFloat64", vrs, values.as_ptr(), values)
    }

    /// `fmi2SetInteger` of `values` to `vrs`.
    #[inline]
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<()> {
        Self::lengths(vrs.len(), values.len())?;
        scalars!(self, set_integer "fmi2SetInteger", set_int32 "fmi3SetInt32", vrs, values.as_ptr(), values)
    }

    /// `fmi2SetBoolean` of `values` (0 or 1) to `vrs`.
    #[inline]
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[i32]) -> Result<()> {
        Self::lengths(vrs.len(), values.len())?;
        let n = vrs.len();
        match &self.fmu.f {
            Api::V2(f) => {
                let set = f.set_boolean;
                self.guard("fmi2SetBoolean")?;
                // SAFETY: the invariant of `Instance` (a live component, arrays of the lengths passed).
                let st = unsafe { set(self.comp, vrs.as_ptr(), n, values.as_ptr()) };
                traced_values!(self, "fmi2SetBoolean", st.0, vrs, Bools(values));
                self.check("fmi2SetBoolean", st)
            }
            Api::V3(f) => {
                let set = f.set_boolean;
                self.guard("fmi3SetBoolean")?;
                let b: Vec<u8> = values.iter().map(|&x| (x != 0) as u8).collect();
                // SAFETY: as above; scalars only (nValues = n).
                let st = unsafe { set(self.comp, vrs.as_ptr(), n, b.as_ptr(), n) };
                traced_values!(self, "fmi3SetBoolean", st.0, vrs, Bools(&b[..]));
                self.check3("fmi3SetBoolean", st)
            }
        }
    }

    pub(crate) fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<()> {
        Self::lengths(vrs.len(), values.len())?;
        let owned: Vec<CString> = values
            .iter()
            .map(|s| CString::new(*s).map_err(|_| Error::Usage("string value with a NUL byte".into())))
            .collect::<Result<_>>()?;
        let ptrs: Vec<abi::fmi2String> = owned.iter().map(|c| c.as_ptr()).collect();
        scalars!(self, set_string "fmi2SetString", set_string "fmi3SetString", vrs, ptrs.as_ptr(), values)
    }

    /// Save the FMU's state as this instance's rollback point (`fmi2GetFMUstate`,
    /// `fmi3GetFMUState`), over the previous one.
    pub(crate) fn save_state(&mut self) -> Result<()> {
        trace_flush!(self);
        let (function, code) = match &self.fmu.f {
            Api::V2(f) => {
                let get = f.get_fmu_state.ok_or_else(|| self.lacks("fmi2GetFMUstate"))?;
                self.guard("fmi2GetFMUstate")?;
                // SAFETY: the invariant of `Instance`; `saved` is NULL or a state of this instance.
                ("fmi2GetFMUstate", unsafe { get(self.comp, &mut self.saved) }.0)
            }
            Api::V3(f) => {
                let get = f.get_fmu_state.ok_or_else(|| self.lacks("fmi3GetFMUState"))?;
                self.guard("fmi3GetFMUState")?;
                // SAFETY: as above.
                ("fmi3GetFMUState", unsafe { get(self.comp, &mut self.saved) }.0)
            }
        };
        self.trace_state(function, code, true);
        self.check(function, abi::fmi2Status(code))
    }

    /// Return the FMU to the state [`Instance::save_state`] saved.
    pub(crate) fn restore_state(&mut self) -> Result<()> {
        if self.saved.is_null() {
            return Err(Error::Usage(format!("{}: no saved FMU state to restore", self.env.name)));
        }
        trace_flush!(self);
        let (function, code) = match &self.fmu.f {
            Api::V2(f) => {
                let set = f.set_fmu_state.ok_or_else(|| self.lacks("fmi2SetFMUstate"))?;
                self.guard("fmi2SetFMUstate")?;
                // SAFETY: the invariant of `Instance`; `saved` is a state of this instance.
                ("fmi2SetFMUstate", unsafe { set(self.comp, self.saved) }.0)
            }
            Api::V3(f) => {
                let set = f.set_fmu_state.ok_or_else(|| self.lacks("fmi3SetFMUState"))?;
                self.guard("fmi3SetFMUState")?;
                // SAFETY: as above.
                ("fmi3SetFMUState", unsafe { set(self.comp, self.saved) }.0)
            }
        };
        self.trace_state(function, code, false);
        self.check(function, abi::fmi2Status(code))
    }

    /// Traces a get (`saved`) or set of the FMU state; the trace's time goes back with a set.
    #[inline]
    fn trace_state(&mut self, function: &'static str, code: c_int, saved: bool) {
        if self.env.fmi3 {
            traced!(self, function, Ret::Status(code), FMUState = Ptr(self.saved));
        } else {
            traced!(self, function, Ret::Status(code), FMUstate = Ptr(self.saved));
        }
        if let Some(t) = self.trace.as_deref_mut().filter(|_| code <= 1) {
            t.state(saved);
        }
    }

    #[cold]
    fn lacks(&self, function: &str) -> Error {
        Error::Usage(format!("{}: the FMU does not export {function}, which a rollback needs", self.env.name))
    }

    /// Reads `vrs` of C type `native`, scalars or whole FMI 3.0 arrays: Reals into `reals`, the
    /// others into `ints` (Booleans as 0 or 1), the slice used holding every value. Strings are
    /// read by `Instance::get_string`.
    #[inline]
    pub fn read(&mut self, native: Native, vrs: &[u32], reals: &mut [f64], ints: &mut [i32]) -> Result<()> {
        if let Api::V3(_) = self.fmu.f {
            return self.read3(native, vrs, reals, ints);
        }
        match native {
            Native::Float64 => self.get_real(vrs, reals),
            Native::Boolean => {
                self.get_boolean(vrs, ints)?;
                // fmi2Boolean on the way in, whatever non-zero the FMU returned.
                ints.iter_mut().for_each(|b| *b = (*b != 0) as i32);
                Ok(())
            }
            Native::String => Ok(()),
            _ => self.get_integer(vrs, ints),
        }
    }

    /// Sets `vrs` of C type `native` (as [`Instance::read`]) from `reals` or `ints`.
    #[inline]
    pub fn write(&mut self, native: Native, vrs: &[u32], reals: &[f64], ints: &[i32]) -> Result<()> {
        if let Api::V3(_) = self.fmu.f {
            return self.write3(native, vrs, reals, ints);
        }
        match native {
            Native::Float64 => self.set_real(vrs, reals),
            Native::Boolean => self.set_boolean(vrs, ints),
            Native::String => Err(Error::Usage("Strings are set with set_string".into())),
            _ => self.set_integer(vrs, ints),
        }
    }

    /// Reads one variable, whatever its type (an array's element: the array, then its value).
    pub fn get(&mut self, var: &ScalarVariable) -> Result<Value> {
        let vr = [var.value_reference];
        if var.native == Native::String {
            return Ok(Value::String(self.get_string(&vr)?.remove(0)));
        }
        let n = var.element.as_ref().map_or(1, |e| e.len);
        let (mut reals, mut ints) = (vec![0.0; n], vec![0; n]);
        self.read(var.native, &vr, &mut reals, &mut ints)?;
        let k = var.offset();
        Ok(match var.native.kind() {
            VarType::Real => Value::Real(reals[k]),
            VarType::Boolean => Value::Boolean(ints[k] != 0),
            _ => Value::Integer(ints[k]),
        })
    }

    /// Writes one scalar variable; the value must already have the variable's kind. An array's
    /// elements are set all at once, by `Instance::set_array`.
    pub fn set(&mut self, var: &ScalarVariable, value: &Value) -> Result<()> {
        if let Some(e) = &var.element {
            return Err(Error::Usage(format!(
                "`{}` is an element of the FMI 3.0 array `{}`, whose values are set all at once",
                var.name, e.array
            )));
        }
        self.set_values(var, std::slice::from_ref(value))
    }

    /// Writes every value of the array `elements` belongs to (or of one scalar), in row-major
    /// order: one value per element.
    pub(crate) fn set_array(&mut self, elements: &[&ScalarVariable], values: &[Value]) -> Result<()> {
        match elements.first() {
            Some(first) => self.set_values(first, values),
            None => Ok(()),
        }
    }

    fn set_values(&mut self, var: &ScalarVariable, values: &[Value]) -> Result<()> {
        let vr = [var.value_reference];
        let (mut reals, mut ints) = (Vec::new(), Vec::new());
        for value in values {
            match (var.native.kind(), value) {
                (VarType::Real, Value::Real(x)) => reals.push(*x),
                (VarType::Integer, Value::Integer(x)) => ints.push(*x),
                (VarType::Boolean, Value::Boolean(x)) => ints.push(*x as i32),
                (VarType::String, Value::String(x)) if values.len() == 1 => {
                    return self.set_string(&vr, &[x.as_str()])
                }
                (_, v) => {
                    return Err(Error::Usage(format!(
                        "variable `{}` is {}, cannot set it to {v}",
                        var.name,
                        var.type_name(self.fmu.md.is_fmi3())
                    )))
                }
            }
        }
        self.write(var.native, &vr, &reals, &ints)
    }

    /// `fmi2DoStep(t, h, noSetFMUStatePriorToCurrentPoint = true)`, or `fmi3DoStep` likewise.
    #[inline]
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<StepOutcome> {
        let f = match &self.fmu.f {
            Api::V2(f) => f.do_step,
            Api::V3(f) => {
                let step = f.do_step;
                return self.do_step3(step, t, h);
            }
        };
        self.enter_step("fmi2DoStep", t)?;
        let st = {
            let _in_step = crate::crash::entering_step(&self.env.name, t);
            // SAFETY: the invariant of `Instance` (a live component, arrays of the lengths passed).
            unsafe { f(self.comp, t, h, abi::fmi2True) }
        };
        traced!(
            self,
            "fmi2DoStep",
            Ret::Status(st.0),
            currentCommunicationPoint = t,
            communicationStepSize = h,
            noSetFMUStatePriorToCurrentPoint = B2(abi::fmi2True),
        );
        if st.0 == 0 || st.0 == 1 {
            if let Some(tr) = self.trace.as_deref_mut() {
                tr.at(t + h);
            }
            return Ok(StepOutcome::Done);
        }
        if st == abi::fmi2Discard {
            let terminated = self.boolean_status(abi::fmi2Terminated)?;
            let last = self.real_status(abi::fmi2LastSuccessfulTime);
            if let (Some(tr), Some(last)) = (self.trace.as_deref_mut(), last) {
                tr.at(last);
            }
            return Ok(StepOutcome::Discarded {
                terminated: terminated.unwrap_or(false),
                last_successful_time: last,
            });
        }
        self.check("fmi2DoStep", st)?;
        Ok(StepOutcome::Done)
    }

    /// Before either version's doStep from `t`: the instance must be able to step, its time is
    /// `t`, and the trace is on the OS's side (an FMU may crash inside the step).
    #[inline]
    fn enter_step(&mut self, function: &'static str, t: f64) -> Result<()> {
        self.guard(function)?;
        self.time = Some(t);
        if let Some(tr) = self.trace.as_deref_mut() {
            tr.at(t);
            tr.flush();
        }
        Ok(())
    }

    /// `fmi3DoStep`: its outputs replace FMI 2.0's status queries. A request to end the
    /// simulation is a discarded step that terminates; an early return, which this master did
    /// not allow (`earlyReturnAllowed` false), is an error.
    #[inline]
    fn do_step3(&mut self, step: abi3::fmi3DoStepTYPE, t: f64, h: f64) -> Result<StepOutcome> {
        self.enter_step("fmi3DoStep", t)?;
        let (mut event, mut terminate, mut early, mut last) = (0u8, 0u8, 0u8, f64::NAN);
        let st = {
            let _in_step = crate::crash::entering_step(&self.env.name, t);
            // SAFETY: the invariant of `Instance`; the four outputs are live locals.
            unsafe { step(self.comp, t, h, 1, &mut event, &mut terminate, &mut early, &mut last) }
        };
        traced!(
            self,
            "fmi3DoStep",
            Ret::Status(st.0),
            currentCommunicationPoint = t,
            communicationStepSize = h,
            noSetFMUStatePriorToCurrentPoint = B3(1),
            eventHandlingNeeded = B3(event),
            terminateSimulation = B3(terminate),
            earlyReturn = B3(early),
            lastSuccessfulTime = last,
        );
        if let Some(tr) = self.trace.as_deref_mut() {
            // The step's end, or where the FMU says it stopped short of it.
            tr.at(if st.0 <= 1 && terminate == 0 {
                t + h
            } else if last.is_finite() {
                last
            } else {
                t
            });
        }
        let finite = |x: f64| x.is_finite().then_some(x);
        match st.0 {
            0 | 1 if early != 0 && last < t + h => Err(self.error(
                "fmi3DoStep",
                format!("returned early at t = {last}, which this master did not allow (earlyReturnAllowed is false)"),
            )),
            0 | 1 if terminate != 0 => {
                Ok(StepOutcome::Discarded { terminated: true, last_successful_time: finite(last) })
            }
            0 | 1 => Ok(StepOutcome::Done),
            2 => Ok(StepOutcome::Discarded { terminated: terminate != 0, last_successful_time: finite(last) }),
            _ => {
                self.check3("fmi3DoStep", st)?;
                Ok(StepOutcome::Done)
            }
        }
    }

    /// `fmi2GetBooleanStatus`; `None` when the FMU does not export it or refuses the kind.
    pub(crate) fn boolean_status(&mut self, kind: abi::fmi2StatusKind) -> Result<Option<bool>> {
        let Api::V2(Functions { get_boolean_status: Some(f), .. }) = &self.fmu.f else {
            return Ok(None);
        };
        let f = *f;
        let mut v: c_int = 0;
        // SAFETY: the invariant of `Instance` (a live component, arrays of the lengths passed).
        let st = unsafe { f(self.comp, kind, &mut v) };
        traced!(self, "fmi2GetBooleanStatus", Ret::Status(st.0), s = Word(status_kind(kind)), value = B2(v));
        Ok(if st.0 <= 1 { Some(v != 0) } else { None })
    }

    /// `fmi2GetRealStatus`; `None` when not available.
    pub(crate) fn real_status(&mut self, kind: abi::fmi2StatusKind) -> Option<f64> {
        let Api::V2(Functions { get_real_status: Some(f), .. }) = &self.fmu.f else {
            return None;
        };
        let f = *f;
        let mut v = 0.0;
        // SAFETY: the invariant of `Instance` (a live component, arrays of the lengths passed).
        let st = unsafe { f(self.comp, kind, &mut v) };
        traced!(self, "fmi2GetRealStatus", Ret::Status(st.0), s = Word(status_kind(kind)), value = v);
        (st.0 <= 1).then_some(v)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // After fmi2Fatal the standard forbids every call, fmi2FreeInstance included: leak it.
        if self.health != Health::Fatal && !self.comp.is_null() {
            trace_flush!(self);
            if !self.saved.is_null() {
                let state = Ptr(self.saved);
                match &self.fmu.f {
                    Api::V2(Functions { free_fmu_state: Some(free), .. }) => {
                        // SAFETY: the invariant of `Instance`; `saved` is a live state of it.
                        let st = unsafe { free(self.comp, &mut self.saved) };
                        traced!(self, "fmi2FreeFMUstate", Ret::Status(st.0), FMUstate = state);
                    }
                    Api::V3(Functions3 { free_fmu_state: Some(free), .. }) => {
                        // SAFETY: as above.
                        let st = unsafe { free(self.comp, &mut self.saved) };
                        traced!(self, "fmi3FreeFMUState", Ret::Status(st.0), FMUState = state);
                    }
                    _ => {}
                }
            }
            match &self.fmu.f {
                // SAFETY: the invariant of `Instance` (a live component, arrays of the lengths passed).
                Api::V2(f) => unsafe { (f.free_instance)(self.comp) },
                // SAFETY: as above.
                Api::V3(f) => unsafe { (f.free_instance)(self.comp) },
            }
            let function = self.name_of("fmi2FreeInstance", "fmi3FreeInstance");
            traced!(self, function, Ret::Void);
        } else if let (Some(t), false) = (self.trace.as_deref_mut(), self.comp.is_null()) {
            t.note("fmi2FreeInstance/fmi3FreeInstance not called: the FMU returned a fatal status, after which the standard allows no call");
        }
    }
}

/// The standard's name of an `fmi2StatusKind`.
fn status_kind(kind: abi::fmi2StatusKind) -> &'static str {
    match kind.0 {
        0 => "fmi2DoStepStatus",
        1 => "fmi2PendingStatus",
        2 => "fmi2LastSuccessfulTime",
        3 => "fmi2Terminated",
        _ => "fmi2StatusKind(?)",
    }
}

/// The trace's first line for an instance: the FMU it comes from. Flushed: an FMU may crash in
/// its instantiation.
fn trace_origin(t: &mut trace::Tracer, fmu: &Fmu) {
    let md = &fmu.md;
    let tool = md.generation_tool.as_deref().map_or(String::new(), |g| format!(", generated by {g:?}"));
    t.note(&format!("{}: FMI {} model {:?}{tool}", fmu.archive.display(), md.fmi_version, md.model_name));
    t.flush();
}

/// The arguments of one instantiation, whichever the FMI version.
struct Instantiation<'a> {
    fmu: &'a Fmu,
    name: &'a str,
    cname: &'a CString,
    guid: &'a CString,
    resources: &'a CString,
    env_ptr: *mut c_void,
    logging_on: bool,
}

impl Instantiation<'_> {
    /// fmi2Instantiate (co-simulation, invisible), traced; the callbacks must outlive the
    /// instance.
    fn fmi2(
        &self,
        f: &Functions,
        tracer: Option<&mut trace::Tracer>,
    ) -> (*mut c_void, Box<abi::fmi2CallbackFunctions>) {
        let Instantiation { fmu, name, cname, guid, resources, env_ptr, logging_on } = *self;
        let callbacks = Box::new(abi::fmi2CallbackFunctions {
            logger: Some(cosim_logger),
            allocateMemory: Some(cosim_calloc),
            freeMemory: Some(cosim_free),
            stepFinished: None,
            componentEnvironment: env_ptr,
        });
        // SAFETY: all pointers are valid, NUL-terminated and outlive the instance.
        let comp = unsafe {
            (f.instantiate)(
                cname.as_ptr(),
                abi::fmi2CoSimulation,
                guid.as_ptr(),
                resources.as_ptr(),
                &*callbacks,
                abi::fmi2False,
                if logging_on { abi::fmi2True } else { abi::fmi2False },
            )
        };
        if let Some(t) = tracer {
            let functions = format!(
                "fmi2CallbackFunctions(logger={:#x}, allocateMemory={:#x}, freeMemory={:#x}, stepFinished=NULL, componentEnvironment={:#x})",
                cosim_logger as *const () as usize,
                cosim_calloc as *const () as usize,
                cosim_free as *const () as usize, env_ptr as usize
            );
            t.instantiate(
                "fmi2Instantiate",
                &[
                    ("instanceName", &name),
                    ("fmuType", &Word("fmi2CoSimulation")),
                    ("fmuGUID", &fmu.md.guid),
                    ("fmuResourceLocation", &resources.to_string_lossy().into_owned()),
                    ("functions", &Word(&functions)),
                    ("visible", &B2(0)),
                    ("loggingOn", &B2(logging_on.into())),
                ],
                Ret::Ptr(comp),
            );
        }
        (comp, callbacks)
    }

    /// fmi3InstantiateCoSimulation, traced. No event mode, no early return, no intermediate
    /// updates: this master steps on its communication grid only.
    fn fmi3(&self, f: &Functions3, tracer: Option<&mut trace::Tracer>) -> *mut c_void {
        let Instantiation { fmu, name, cname, guid, resources, env_ptr, logging_on } = *self;
        // SAFETY: all pointers are valid, NUL-terminated and outlive the instance.
        let comp = unsafe {
            (f.instantiate)(
                cname.as_ptr(),
                guid.as_ptr(),
                resources.as_ptr(),
                abi3::fmi3False,
                logging_on as u8,
                abi3::fmi3False,
                abi3::fmi3False,
                std::ptr::null(),
                0,
                env_ptr,
                Some(log3),
                None,
            )
        };
        if let Some(t) = tracer {
            t.instantiate(
                "fmi3InstantiateCoSimulation",
                &[
                    ("instanceName", &name),
                    ("instantiationToken", &fmu.md.guid),
                    ("resourcePath", &resources.to_string_lossy().into_owned()),
                    ("visible", &B3(0)),
                    ("loggingOn", &B3(logging_on.into())),
                    ("eventModeUsed", &B3(0)),
                    ("earlyReturnAllowed", &B3(0)),
                    ("requiredIntermediateVariables", &Vec::<u32>::new()),
                    ("nRequiredIntermediateVariables", &0usize),
                    ("instanceEnvironment", &Ptr(env_ptr)),
                    ("logMessage", &Ptr(log3 as *const c_void)),
                    ("intermediateUpdate", &Ptr(std::ptr::null::<c_void>())),
                ],
                Ret::Ptr(comp),
            );
        }
        comp
    }
}

/// The model description of the FMU unpacked in `dir`: a file of at most the limit's size, UTF-8,
/// parsed, and of a co-simulation FMU (errors name `archive`).
fn read_model_description(archive: &Path, dir: &Path, limits: &Limits) -> Result<ModelDescription> {
    let md_path = dir.join("modelDescription.xml");
    let meta = std::fs::metadata(&md_path).map_err(|_| Error::Archive {
        path: archive.to_path_buf(),
        message: "no modelDescription.xml at the root of the archive".into(),
    })?;
    if !meta.is_file() {
        return Err(Error::Archive {
            path: archive.to_path_buf(),
            message: "modelDescription.xml is a folder, not a file".into(),
        });
    }
    let len = meta.len();
    if len > limits.max_model_description_bytes {
        return Err(Error::Archive {
            path: archive.to_path_buf(),
            message: format!(
                "modelDescription.xml has {len} bytes, more than the limit of {}",
                limits.max_model_description_bytes
            ),
        });
    }
    let xml = std::fs::read_to_string(&md_path).map_err(|e| Error::Archive {
        path: archive.to_path_buf(),
        message: if e.kind() == std::io::ErrorKind::InvalidData {
            "modelDescription.xml is not UTF-8".into()
        } else {
            format!("cannot read modelDescription.xml: {e}")
        },
    })?;
    let md = ModelDescription::parse(&xml, archive)?;
    md.co_simulation.as_ref().ok_or_else(|| Error::ModelDescription {
        path: archive.to_path_buf(),
        line: None,
        message: "not a co-simulation FMU (no <CoSimulation> element)".into(),
    })?;
    Ok(md)
}

/// The binary `binaries/<platform>/<id>.so` of the FMU unpacked in `dir`, which must resolve
/// inside `dir`.
fn binary_path(archive: &Path, dir: &Path, platform: &str, id: &str) -> Result<PathBuf> {
    // The parser refuses an identifier that is not a plain file name; the binary must
    // still resolve inside the unpacked folder (nothing else on this host gets loaded).
    let binary = dir.join("binaries").join(platform).join(format!("{id}.{LIB_SUFFIX}"));
    if let (Ok(real), Ok(root)) = (binary.canonicalize(), dir.canonicalize()) {
        if !real.starts_with(&root) {
            return Err(bin_err(
                archive,
                format!(
                    "binaries/{platform}/{id}.{LIB_SUFFIX} resolves to {}, outside the unpacked FMU: refused",
                    real.display()
                ),
            ));
        }
    }
    if !binary.is_file() {
        let have: Vec<String> = std::fs::read_dir(dir.join("binaries"))
            .map(|rd| {
                rd.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect()
            })
            .unwrap_or_default();
        return Err(bin_err(
            archive,
            format!(
                "no binary binaries/{platform}/{id}.{LIB_SUFFIX} for this platform (binaries/ holds: {})",
                if have.is_empty() { "nothing".to_string() } else { have.join(", ") }
            ),
        ));
    }
    Ok(binary)
}

/// Loads the FMU's `binary`, saying what a pythonfmu FMU needs when libpython is missing.
fn open_library(archive: &Path, binary: &Path, platform: &str, id: &str) -> Result<Library> {
    const PYTHON_HINT: &str = " (a pythonfmu FMU needs libpython in the host process: run with \
        LD_PRELOAD=<libpython3.x.so.1.0> and PYTHONPATH=<site-packages>)";
    // SAFETY: loading a library runs its initializers; that is what loading an FMU means.
    unsafe { Library::new(binary) }.map_err(|e| {
        let mut m = format!("cannot load binaries/{platform}/{id}.{LIB_SUFFIX}: {e}");
        if m.contains("undefined symbol: Py") {
            m.push_str(PYTHON_HINT);
        }
        bin_err(archive, m)
    })
}

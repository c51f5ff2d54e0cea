//! `--trace-fmi FILE`: every FMI call the master makes, one line each, for an FMU's author, in
//! the shape of fmpy's `fmi_call_logger` (the standard's argument names, outputs as returned):
//!
//! ```text
//! 0.000873 t=0.01 case=3 rotor: fmi2DoStep(c=0x5581c2a0, currentCommunicationPoint=0.01, communicationStepSize=0.001, noSetFMUStatePriorToCurrentPoint=fmi2True) -> fmi2OK
//! ```
//!
//! A line is written when the call returns: wall time in seconds since the trace was opened,
//! `t=` the instance's simulation time (the step's currentCommunicationPoint for a doStep, its
//! end for the calls after it; `-` before the experiment is set up), `case=K` in a sweep, the
//! instance, the call and its status (`-> 0x...` for an instantiation, nothing for the void
//! fmi2FreeInstance). Lines of cases run side by side interleave, whole: every case writes into
//! the one file, through one lock; a child of `--isolate` sends its lines to the parent, which
//! writes them. Nothing is formatted when tracing is off: an instance holds `None`.
//!
//! The file's buffer goes to the OS before every doStep, so a crash inside one leaves the calls
//! before it in the file. A write that fails stops the trace and fails the command at its end
//! (exit 4), naming the file.

use crate::error::{Error, Result};
use std::fmt::Write as _;
use std::io::Write as _;
use std::os::raw::c_void;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};

/// How an `--isolate` child learns that the parent traces: the parent's trace start, in
/// nanoseconds since the Unix epoch (so both write one wall clock). An environment variable, so
/// that the hidden `run-case` command line stays as it is.
pub(crate) const PARENT_ENV: &str = "COSIM_TRACE_FMI_EPOCH";

/// How a child's trace line starts on its stdout, which the parent reads (`isolate`).
pub(crate) const CHILD_LINE: &str = "trace ";

/// The `--trace-fmi` flag of `cosim run`, `run-single` and `test`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct TraceArgs {
    /// Write every FMI call (fmi2 and fmi3) to FILE, one line each, as fmpy's fmi_call_logger
    /// does, for an FMU's author: wall time (s since the trace opened), simulation time, case
    /// (in a sweep) and instance, the call with its arguments, values and value references, and
    /// its status. The cases of a sweep (--jobs, --isolate) all write into FILE, each line
    /// naming its case; nothing else is written. Tracing slows a run.
    #[arg(long = "trace-fmi", value_name = "FILE")]
    pub trace_fmi: Option<PathBuf>,
}

impl TraceArgs {
    /// Opens the trace (when the flag is given), runs `f` with it, then finishes it. The exit
    /// code is `f`'s, or 4 when the trace could not be opened or written whole (said on stderr).
    pub fn around(&self, f: impl FnOnce(Option<&Trace>) -> u8) -> u8 {
        let Some(path) = &self.trace_fmi else { return f(None) };
        let trace = match Trace::create(path) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("error: {e}");
                return e.exit_code() as u8;
            }
        };
        let code = f(Some(&trace));
        match trace.finish() {
            Ok(()) => code,
            Err(e) => {
                eprintln!("error: {e}");
                if code == 0 {
                    e.exit_code() as u8
                } else {
                    code
                }
            }
        }
    }
}

/// Where the lines go.
enum Out {
    File(std::io::BufWriter<std::fs::File>),
    /// An `--isolate` child: its stdout, each line led by [`CHILD_LINE`].
    Parent(std::io::BufWriter<std::io::Stdout>),
}

struct State {
    out: Out,
    /// The first write that failed; nothing is written after it.
    failed: Option<std::io::Error>,
}

struct Sink {
    state: Mutex<State>,
    /// The file, for messages (`-` for a child's stdout).
    path: PathBuf,
    start: Instant,
    /// When `start` was, for an `--isolate` child.
    epoch: SystemTime,
    /// How each line starts: [`CHILD_LINE`] in a child, else nothing.
    lead: &'static str,
}

impl Sink {
    fn write(&self, line: &str, flush: bool) {
        let Ok(mut s) = self.state.lock() else { return };
        if s.failed.is_some() {
            return;
        }
        let r = match &mut s.out {
            Out::File(w) => {
                w.write_all(line.as_bytes()).and_then(|()| if flush { w.flush() } else { Ok(()) })
            }
            Out::Parent(w) => {
                w.write_all(line.as_bytes()).and_then(|()| if flush { w.flush() } else { Ok(()) })
            }
        };
        if let Err(e) = r {
            // Said now (the run goes on) and again when the command ends, which then fails.
            log::warn!("writing the FMI call trace {}: {e}; the trace stops here", self.path.display());
            s.failed = Some(e);
        }
    }

    fn flush(&self) {
        self.write("", true);
    }
}

/// An open trace: the file (shared by every instance and case) and the case it is for.
#[derive(Clone)]
pub struct Trace {
    sink: Arc<Sink>,
    case: Option<usize>,
}

impl std::fmt::Debug for Trace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trace").field("path", &self.sink.path).field("case", &self.case).finish()
    }
}

impl Trace {
    /// Creates (or empties) `path` and writes the header that says how to read the lines.
    pub fn create(path: &Path) -> Result<Trace> {
        let what = || format!("writing the FMI call trace {}", path.display());
        let file = std::fs::File::create(path).map_err(|e| Error::io(what(), e))?;
        Trace::on_file(file, path, true)
    }

    /// A trace into `file` (at `path`), the header first when `header`.
    fn on_file(file: std::fs::File, path: &Path, header: bool) -> Result<Trace> {
        let what = || format!("writing the FMI call trace {}", path.display());
        let mut w = std::io::BufWriter::with_capacity(1 << 16, file);
        let header = if !header {
            String::new()
        } else {
            format!(
                "# cosim {} FMI call trace: one line per call, written when it returns:\n\
             # WALL t=TIME [case=K] INSTANCE: FUNCTION(ARGUMENTS) -> STATUS\n\
             # WALL: seconds of wall time since this file was opened; TIME: the instance's simulation\n\
             # time when the call is made (a doStep's currentCommunicationPoint, then the step's end;\n\
             # `-` before the experiment is set up); case=K: the case of a sweep; outputs (values read,\n\
             # doStep's) as returned.\n",
                env!("CARGO_PKG_VERSION")
            )
        };
        // Written at once: a path that cannot take it fails before the run starts.
        w.write_all(header.as_bytes()).and_then(|()| w.flush()).map_err(|e| Error::io(what(), e))?;
        let state = Mutex::new(State { out: Out::File(w), failed: None });
        let sink = Sink {
            state,
            path: path.to_path_buf(),
            start: Instant::now(),
            epoch: SystemTime::now(),
            lead: "",
        };
        Ok(Trace { sink: Arc::new(sink), case: None })
    }

    /// In an `--isolate` child: a trace into the parent's when the parent traces (see
    /// [`PARENT_ENV`]), on the same wall clock.
    pub(crate) fn from_parent() -> Option<Trace> {
        let nanos: u64 = std::env::var(PARENT_ENV).ok()?.parse().ok()?;
        let epoch = SystemTime::UNIX_EPOCH + Duration::from_nanos(nanos);
        let since = SystemTime::now().duration_since(epoch).unwrap_or_default();
        let start = Instant::now().checked_sub(since).unwrap_or_else(Instant::now);
        let state =
            Mutex::new(State { out: Out::Parent(std::io::BufWriter::new(std::io::stdout())), failed: None });
        let sink = Sink { state, path: "-".into(), start, epoch, lead: CHILD_LINE };
        Some(Trace { sink: Arc::new(sink), case: None })
    }

    /// The value of [`PARENT_ENV`] for an `--isolate` child of this trace.
    pub(crate) fn child_env(&self) -> String {
        self.sink.epoch.duration_since(SystemTime::UNIX_EPOCH).unwrap_or_default().as_nanos().to_string()
    }

    /// The same trace, its lines naming case `k` of a sweep.
    pub fn for_case(&self, k: usize) -> Trace {
        Trace { sink: self.sink.clone(), case: Some(k) }
    }

    /// A line an `--isolate` child sent (already whole), into the file.
    pub(crate) fn child_line(&self, line: &str) {
        let mut l = String::with_capacity(line.len() + 1);
        l.push_str(line);
        l.push('\n');
        self.sink.write(&l, false);
    }

    /// Flushes the file: `Err` when a write failed (then or earlier), naming the file.
    pub fn finish(&self) -> Result<()> {
        self.sink.flush();
        let s = self.sink.state.lock().map_err(|_| Error::Internal("the trace's lock is poisoned".into()))?;
        match &s.failed {
            // Kept: the trace stays stopped.
            Some(e) => Err(Error::io(
                format!("writing the FMI call trace {}", self.sink.path.display()),
                std::io::Error::new(e.kind(), e.to_string()),
            )),
            None => Ok(()),
        }
    }

    /// The tracer of one instance named `name` (of an FMU of version 3 when `fmi3`).
    pub(crate) fn tracer(&self, name: &str, fmi3: bool) -> Box<Tracer> {
        let who = match self.case {
            Some(k) => format!("case={k} {name}: "),
            None => format!("{name}: "),
        };
        Box::new(Tracer {
            sink: self.sink.clone(),
            who,
            fmi3,
            comp: std::ptr::null(),
            now: None,
            saved_now: None,
            line: String::new(),
        })
    }
}

/// What a call returned.
#[derive(Clone, Copy)]
pub(crate) enum Ret {
    /// A status, named in the FMU's version.
    Status(i32),
    /// An instantiation's component (or NULL).
    Ptr(*const c_void),
    /// `void`.
    Void,
}

/// One instance's side of a trace: the line prefix and the simulation time.
pub(crate) struct Tracer {
    sink: Arc<Sink>,
    /// `case=K NAME: `.
    who: String,
    fmi3: bool,
    /// The component, the first argument of every call after the instantiation.
    comp: *const c_void,
    now: Option<f64>,
    /// `now` at the FMU state saved last, which a restore returns to.
    saved_now: Option<f64>,
    /// Reused for every line.
    line: String,
}

impl Tracer {
    /// The simulation time of the lines from now on.
    pub(crate) fn at(&mut self, t: f64) {
        self.now = Some(t);
    }

    /// A state was saved (`true`) or restored (`false`): a restore takes the time back.
    pub(crate) fn state(&mut self, saved: bool) {
        if saved {
            self.saved_now = self.now;
        } else {
            self.now = self.saved_now;
        }
    }

    /// The instance's component, once instantiated.
    pub(crate) fn component(&mut self, comp: *const c_void) {
        self.comp = comp;
    }

    /// Puts the lines so far into the file (before a call a crashing FMU may not return from).
    pub(crate) fn flush(&self) {
        self.sink.flush();
    }

    /// A comment line (`# ...`) with the instance's prefix.
    #[cold]
    pub(crate) fn note(&mut self, text: &str) {
        self.start();
        self.line.push_str("# ");
        self.line.push_str(text);
        self.line.push('\n');
        self.sink.write(&self.line, false);
    }

    /// An instantiation: no component yet.
    #[cold]
    pub(crate) fn instantiate(&mut self, function: &str, args: &[(&str, &dyn Show)], ret: Ret) {
        self.start();
        self.line.push_str(function);
        self.line.push('(');
        self.args(args, true);
        self.end(ret);
    }

    /// A call on the instance: its component, then `args`.
    #[cold]
    #[inline(never)]
    pub(crate) fn call(&mut self, function: &str, args: &[(&str, &dyn Show)], ret: Ret) {
        self.start();
        self.line.push_str(function);
        self.line.push_str(if self.fmi3 { "(instance=" } else { "(c=" });
        Ptr(self.comp).show(&mut self.line);
        self.args(args, false);
        self.end(ret);
    }

    fn start(&mut self) {
        self.line.clear();
        self.line.push_str(self.sink.lead);
        let wall = self.sink.start.elapsed().as_secs_f64();
        let _ = write!(self.line, "{wall:.6} t=");
        match self.now {
            Some(t) => t.show(&mut self.line),
            None => self.line.push('-'),
        }
        self.line.push(' ');
        self.line.push_str(&self.who);
    }

    fn args(&mut self, args: &[(&str, &dyn Show)], first: bool) {
        for (k, (name, value)) in args.iter().enumerate() {
            if k > 0 || !first {
                self.line.push_str(", ");
            }
            self.line.push_str(name);
            self.line.push('=');
            value.show(&mut self.line);
        }
    }

    fn end(&mut self, ret: Ret) {
        self.line.push(')');
        match ret {
            Ret::Status(code) if self.fmi3 => {
                let _ = write!(self.line, " -> {}", fmi3_abi::fmi3Status(code).name());
            }
            Ret::Status(code) => {
                let _ = write!(self.line, " -> {}", fmi2_abi::fmi2Status(code).name());
            }
            Ret::Ptr(p) => {
                self.line.push_str(" -> ");
                Ptr(p).show(&mut self.line);
            }
            Ret::Void => {}
        }
        self.line.push('\n');
        self.sink.write(&self.line, false);
    }
}

/// A value as a trace line shows it.
pub(crate) trait Show {
    /// Appends the value to `out`.
    fn show(&self, out: &mut String);
}

impl Show for f64 {
    /// Shortest round trip, exponent for very large and small (`0.1`, `2.0`, `1e-9`), as fmpy.
    fn show(&self, out: &mut String) {
        let _ = write!(out, "{self:?}");
    }
}

impl Show for f32 {
    fn show(&self, out: &mut String) {
        let _ = write!(out, "{self:?}");
    }
}

macro_rules! show_int {
    ($($t:ty),*) => {$(
        impl Show for $t {
            fn show(&self, out: &mut String) {
                let _ = write!(out, "{self}");
            }
        }
    )*};
}
show_int!(i8, u8, i16, u16, i32, u32, i64, u64, usize);

impl Show for str {
    /// Quoted, with quotes, backslashes and control characters escaped: a line stays one line.
    fn show(&self, out: &mut String) {
        let _ = write!(out, "{self:?}");
    }
}

impl Show for String {
    fn show(&self, out: &mut String) {
        self.as_str().show(out);
    }
}

impl<T: Show> Show for [T] {
    fn show(&self, out: &mut String) {
        out.push('[');
        for (k, v) in self.iter().enumerate() {
            if k > 0 {
                out.push_str(", ");
            }
            v.show(out);
        }
        out.push(']');
    }
}

impl<T: Show> Show for Vec<T> {
    fn show(&self, out: &mut String) {
        self.as_slice().show(out);
    }
}

impl<T: Show + ?Sized> Show for &T {
    fn show(&self, out: &mut String) {
        (**self).show(out);
    }
}

impl<T: Show> Show for Option<T> {
    /// `None` as C's NULL (a string the FMU returned as NULL, or did not return).
    fn show(&self, out: &mut String) {
        match self {
            Some(v) => v.show(out),
            None => out.push_str("NULL"),
        }
    }
}

/// A pointer: `0x...`, or `NULL`.
pub(crate) struct Ptr<T>(pub *const T);

impl<T> Show for Ptr<T> {
    fn show(&self, out: &mut String) {
        if self.0.is_null() {
            out.push_str("NULL");
        } else {
            let _ = write!(out, "{:#x}", self.0 as usize);
        }
    }
}

/// An `fmi2Boolean` (a C int): `fmi2True`, `fmi2False`, or the number the FMU gave.
#[derive(Clone, Copy)]
pub(crate) struct B2(pub i32);

/// An `fmi3Boolean` (a C bool): `true`, `false`, or the byte the FMU gave.
#[derive(Clone, Copy)]
pub(crate) struct B3(pub u8);

/// `false`/`true` in `words`, another value as its number.
fn boolean(out: &mut String, v: i64, words: [&str; 2]) {
    match v {
        0 | 1 => out.push_str(words[v as usize]),
        n => {
            let _ = write!(out, "{n}");
        }
    }
}

impl Show for B2 {
    fn show(&self, out: &mut String) {
        boolean(out, self.0.into(), ["fmi2False", "fmi2True"]);
    }
}

impl Show for B3 {
    fn show(&self, out: &mut String) {
        boolean(out, self.0.into(), ["false", "true"]);
    }
}

/// `fmi2True`/`true` or `fmi2False`/`false`, in the words of the FMU's version.
pub(crate) fn flag(fmi3: bool, on: bool) -> Word<'static> {
    Word(match (fmi3, on) {
        (false, false) => "fmi2False",
        (false, true) => "fmi2True",
        (true, false) => "false",
        (true, true) => "true",
    })
}

/// A C boolean of either version, as [`B2`] or [`B3`] shows it.
pub(crate) trait CBool: Copy {
    /// How the trace shows it.
    type Shown: Show;
    /// The value to show.
    fn shown(self) -> Self::Shown;
}

impl CBool for i32 {
    type Shown = B2;
    fn shown(self) -> B2 {
        B2(self)
    }
}

impl CBool for u8 {
    type Shown = B3;
    fn shown(self) -> B3 {
        B3(self)
    }
}

/// C booleans (`fmi2Boolean` ints, `fmi3Boolean` bytes), each shown as a word.
pub(crate) struct Bools<'a, T>(pub &'a [T]);

impl<T: CBool> Show for Bools<'_, T> {
    fn show(&self, out: &mut String) {
        let v: Vec<T::Shown> = self.0.iter().map(|b| b.shown()).collect();
        v.show(out);
    }
}

impl<T> Bools<'_, T> {
    /// How many (`nValues`).
    pub(crate) fn len(&self) -> usize {
        self.0.len()
    }
}

/// A name written as it is (an enumerator such as `fmi2CoSimulation`).
pub(crate) struct Word<'a>(pub &'a str);

impl Show for Word<'_> {
    fn show(&self, out: &mut String) {
        out.push_str(self.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shown(v: &dyn Show) -> String {
        let mut s = String::new();
        v.show(&mut s);
        s
    }

    #[test]
    fn values_are_shown_as_fmpy_shows_them() {
        assert_eq!(shown(&[0.1, 2.0, 1e-9, f64::NAN][..].to_vec()), "[0.1, 2.0, 1e-9, NaN]");
        assert_eq!(shown(&vec![1u32, 2]), "[1, 2]");
        assert_eq!(shown(&"a \"b\"\nc"), r#""a \"b\"\nc""#);
        assert_eq!(shown(&Ptr(std::ptr::null::<u8>())), "NULL");
        assert_eq!(shown(&Ptr(0x10 as *const u8)), "0x10");
        assert_eq!(shown(&B2(1)), "fmi2True");
        assert_eq!(shown(&B2(7)), "7");
        assert_eq!(shown(&B3(0)), "false");
        assert_eq!(shown(&None::<String>), "NULL");
    }

    #[test]
    fn a_line_has_the_time_case_instance_call_and_status() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("t.log");
        let trace = Trace::create(&path).unwrap();
        let mut t = trace.for_case(3).tracer("rotor", false);
        t.component(0x20 as *const c_void);
        t.at(0.5);
        t.call(
            "fmi2SetReal",
            &[("vr", &vec![1u32, 2]), ("nvr", &2usize), ("value", &vec![1.5, 2.0])],
            Ret::Status(0),
        );
        t.call("fmi2FreeInstance", &[], Ret::Void);
        trace.finish().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        let (wall, rest) = lines[0].split_once(' ').unwrap();
        assert!(wall.parse::<f64>().unwrap() >= 0.0, "{wall}");
        assert_eq!(
            rest,
            "t=0.5 case=3 rotor: fmi2SetReal(c=0x20, vr=[1, 2], nvr=2, value=[1.5, 2.0]) -> fmi2OK"
        );
        assert!(lines[1].ends_with("rotor: fmi2FreeInstance(c=0x20)"), "{}", lines[1]);
    }

    /// A write that fails mid-run (a full disk) stops the trace without a panic, and its
    /// end reports it, naming the file.
    #[test]
    #[cfg(target_os = "linux")]
    fn a_failing_write_is_an_error_at_the_end() {
        let path = Path::new("/dev/full");
        let file = std::fs::OpenOptions::new().write(true).open(path).unwrap();
        let trace = Trace::on_file(file, path, false).unwrap();
        let mut t = trace.tracer("x", true);
        t.call("fmi3Terminate", &[], Ret::Status(0));
        t.flush();
        t.call("fmi3FreeInstance", &[], Ret::Void);
        let e = trace.finish().unwrap_err();
        assert_eq!(e.exit_code(), 4);
        assert!(e.to_string().starts_with("writing the FMI call trace /dev/full: "), "{e}");
        // The trace stays stopped.
        assert!(trace.finish().is_err());
    }
}

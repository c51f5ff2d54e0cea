//! `--trace-fmi FILE` (issue 30 item 7) through the command line, on the Reference FMUs of
//! both FMI versions (built by scripts/reference-fmus.sh; skipped when absent): the calling
//! sequence in order with one doStep per step, a value set with its value reference, every
//! status, the instance named on every line, a sweep's cases (in process and `--isolate`),
//! `cosim test`, a crash inside doStep (the calls before it kept; tests/fmus/fatal.c), nothing
//! written without the flag, and a trace that cannot be written.

mod common;

use master::archive::{read_model_description, Limits};
use master::model_description::ModelDescription;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A Reference FMU of FMI `version` (2 or 3), or `None` (with a message) when not built.
/// Looked for in the target folder this test's `cosim` was built into (a `CARGO_TARGET_DIR`
/// outside the checkout included), then in the checkout's.
fn reference(version: u8, name: &str) -> Option<PathBuf> {
    let rel = format!("reference-fmus/{version}/fmus/{name}.fmu");
    let built = Path::new(env!("CARGO_BIN_EXE_cosim")).parent().and_then(Path::parent).map(|t| t.join(&rel));
    let checkout = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target").join(&rel);
    match built.into_iter().chain([checkout.clone()]).find(|p| p.is_file()) {
        Some(p) => Some(p),
        None => {
            common::skip(&format!("{} not found (run `bash scripts/reference-fmus.sh`)", checkout.display()));
            None
        }
    }
}

fn value_reference(fmu: &Path, name: &str) -> u32 {
    let xml = read_model_description(fmu, &Limits::default()).unwrap();
    ModelDescription::parse(&xml, fmu).unwrap().variable(name).unwrap().value_reference
}

fn cosim_in(dir: &Path, args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cosim"));
    c.current_dir(dir);
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

fn ok(o: &Output) {
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// One call line: `WALL t=TIME [case=K] INSTANCE: FUNCTION(ARGS)[ -> RESULT]`.
#[derive(Debug, Clone)]
struct Call {
    t: String,
    case: Option<usize>,
    instance: String,
    function: String,
    args: String,
    result: Option<String>,
}

impl Call {
    /// The value of argument `name` (a list keeps its brackets).
    fn arg(&self, name: &str) -> &str {
        let at = self.args.find(&format!("{name}=")).unwrap_or_else(|| panic!("no {name} in {self:?}"));
        let rest = &self.args[at + name.len() + 1..];
        let end = if rest.starts_with('[') {
            rest.find(']').unwrap() + 1
        } else {
            rest.find(", ").unwrap_or(rest.len())
        };
        &rest[..end]
    }
}

/// The calls of a trace, in file order; every line must be a call or a comment.
fn calls(trace: &Path) -> Vec<Call> {
    let text = std::fs::read_to_string(trace).unwrap();
    assert!(text.starts_with("# cosim "), "no header: {text}");
    let mut out = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let (wall, rest) = line.split_once(' ').unwrap();
        assert!(wall.parse::<f64>().is_ok_and(|w| w >= 0.0), "wall time: {line}");
        let rest = rest.strip_prefix("t=").unwrap_or_else(|| panic!("{line}"));
        let (t, rest) = rest.split_once(' ').unwrap();
        let (case, rest) = match rest.strip_prefix("case=") {
            Some(r) => {
                let (k, r) = r.split_once(' ').unwrap();
                (Some(k.parse().unwrap()), r)
            }
            None => (None, rest),
        };
        let (instance, call) = rest.split_once(": ").unwrap();
        if call.starts_with("# ") {
            continue;
        }
        let open = call.find('(').unwrap_or_else(|| panic!("{line}"));
        let close = call.rfind(')').unwrap_or_else(|| panic!("{line}"));
        let result = call[close + 1..].strip_prefix(" -> ").map(str::to_string);
        assert!(result.is_some() || call[close + 1..].is_empty(), "{line}");
        out.push(Call {
            t: t.to_string(),
            case,
            instance: instance.to_string(),
            function: call[..open].to_string(),
            args: call[open + 1..close].to_string(),
            result,
        });
    }
    out
}

fn position(calls: &[Call], function: &str) -> usize {
    calls.iter().position(|c| c.function == function).unwrap_or_else(|| panic!("no {function}"))
}

/// Checks one instance's calls (FMI `v`) of a run of `steps` steps of `h` from 0, in which
/// `set` = (value reference, value) was set before initialization.
fn check_sequence(calls: &[Call], v: u8, steps: usize, h: f64, set: Option<(u32, &str)>) {
    let f = |name: &str| format!("fmi{v}{name}");
    let instantiate = if v == 2 { f("Instantiate") } else { f("InstantiateCoSimulation") };
    assert_eq!(calls[0].function, instantiate, "{calls:#?}");
    // The instance is the one the instantiation returned, on every later call.
    let comp = calls[0].result.clone().unwrap();
    assert!(comp.starts_with("0x"), "{comp}");
    let first_arg = if v == 2 { "c" } else { "instance" };
    for c in &calls[1..] {
        assert_eq!(c.arg(first_arg), comp, "{c:?}");
        assert_eq!(c.instance, calls[0].instance, "{c:?}");
    }
    let n = calls.len();
    assert_eq!(calls[n - 2].function, f("Terminate"), "{calls:#?}");
    assert_eq!(
        (calls[n - 1].function.as_str(), calls[n - 1].result.as_deref()),
        (f("FreeInstance").as_str(), None)
    );
    // Statuses, named in the version's words.
    for c in &calls[1..n - 1] {
        assert_eq!(c.result.as_deref(), Some(f("OK").as_str()), "{c:?}");
    }
    let setup = if v == 2 { position(calls, &f("SetupExperiment")) } else { 0 };
    let (enter, exit) =
        (position(calls, &f("EnterInitializationMode")), position(calls, &f("ExitInitializationMode")));
    let steps_at: Vec<usize> = (0..n).filter(|&k| calls[k].function == f("DoStep")).collect();
    assert_eq!(steps_at.len(), steps, "one doStep per communication step");
    assert!(setup < enter && enter < exit && exit < steps_at[0], "{calls:#?}");
    for (k, &at) in steps_at.iter().enumerate() {
        let c = &calls[at];
        let point: f64 = c.arg("currentCommunicationPoint").parse().unwrap();
        let size: f64 = c.arg("communicationStepSize").parse().unwrap();
        assert!((point - k as f64 * h).abs() < 1e-12 && (size - h).abs() < 1e-12, "{c:?}");
        assert_eq!(c.t.parse::<f64>().unwrap(), point, "the line's time is the step's: {c:?}");
        let no_set = if v == 2 { "fmi2True" } else { "true" };
        assert_eq!(c.arg("noSetFMUStatePriorToCurrentPoint"), no_set, "{c:?}");
    }
    // The value set, with its value reference, before initialization.
    let (function, vrs, values) =
        if v == 2 { (f("SetReal"), "vr", "value") } else { (f("SetFloat64"), "valueReferences", "values") };
    let sets: Vec<&Call> = calls.iter().filter(|c| c.function == function).collect();
    match set {
        Some((vr, value)) => {
            let s = calls.iter().position(|c| c.function == function && c.arg(vrs) == format!("[{vr}]"));
            let s = s.unwrap_or_else(|| panic!("no {function} of [{vr}]: {calls:#?}"));
            assert!(s < enter, "set before initialization");
            assert_eq!(calls[s].arg(values), format!("[{value}]"));
            assert_eq!(calls[s].arg(if v == 2 { "nvr" } else { "nValueReferences" }), "1");
        }
        None => assert!(sets.is_empty(), "{sets:?}"),
    }
}

/// `cosim run-single` of the FMI `v` Dahlquist for 1 s in steps of 0.1 with k = 2 and
/// `--trace-fmi`: the FMU, the folder and the calls, checked for the whole sequence.
fn run_single_traced(v: u8) -> Option<(PathBuf, tempfile::TempDir, Vec<Call>)> {
    let fmu = reference(v, "Dahlquist")?;
    let d = tempfile::tempdir().unwrap();
    let args: [&dyn AsRef<std::ffi::OsStr>; 12] = [
        &"run-single",
        &fmu,
        &"--stop",
        &"1",
        &"--step",
        &"0.1",
        &"--set",
        &"k=2",
        &"--out",
        &"out",
        &"--trace-fmi",
        &"t.log",
    ];
    let o = cosim_in(d.path(), &args);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stdout).contains("after 10 steps"));
    let calls = calls(&d.path().join("t.log"));
    check_sequence(&calls, v, 10, 0.1, Some((value_reference(&fmu, "k"), "2.0")));
    assert!(calls.iter().all(|c| c.case.is_none() && c.instance == "Dahlquist"));
    Some((fmu, d, calls))
}

/// FMI 2.0: `cosim run-single --trace-fmi` holds the whole calling sequence, and the values the
/// trace says were read are the ones in the CSV.
#[test]
fn an_fmi2_run_single_traces_every_call_in_order() {
    let Some((fmu, d, calls)) = run_single_traced(2) else { return };
    // The last value read of x is the CSV's last.
    let x = value_reference(&fmu, "x");
    let last =
        calls.iter().rev().find(|c| c.function == "fmi2GetReal" && c.arg("vr") == format!("[{x}]")).unwrap();
    let csv = std::fs::read_to_string(d.path().join("out/results.csv")).unwrap();
    let final_x = csv.lines().last().unwrap().split(',').nth(1).unwrap().to_string();
    assert_eq!(last.arg("value"), format!("[{:?}]", final_x.parse::<f64>().unwrap()), "{last:?}");
}

/// FMI 3.0: the same through fmi3 calls, with fmi3DoStep's outputs.
#[test]
fn an_fmi3_run_single_traces_every_call_in_order() {
    let Some((_, _d, calls)) = run_single_traced(3) else { return };
    let step = calls.iter().find(|c| c.function == "fmi3DoStep").unwrap();
    assert_eq!(step.arg("terminateSimulation"), "false", "{step:?}");
    assert_eq!(step.arg("lastSuccessfulTime"), "0.1", "{step:?}");
    let enter = calls.iter().find(|c| c.function == "fmi3EnterInitializationMode").unwrap();
    assert_eq!(
        (enter.arg("startTime"), enter.arg("stopTimeDefined"), enter.arg("stopTime")),
        ("0.0", "true", "1.0")
    );
}

/// Without the flag nothing is written but the results; with it, the named file besides.
#[test]
fn nothing_is_written_without_the_flag_and_only_the_file_with_it() {
    let Some(fmu) = reference(2, "Dahlquist") else { return };
    let listing = |dir: &Path| -> Vec<String> {
        let mut v: Vec<String> =
            walk(dir).iter().map(|p| p.strip_prefix(dir).unwrap().display().to_string()).collect();
        v.sort();
        v
    };
    let (plain, traced) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let args: [&dyn AsRef<std::ffi::OsStr>; 8] =
        [&"run-single", &fmu, &"--stop", &"0.5", &"--step", &"0.1", &"--out", &"out"];
    ok(&cosim_in(plain.path(), &args));
    let mut with: Vec<&dyn AsRef<std::ffi::OsStr>> = args.to_vec();
    with.extend([&"--trace-fmi" as &dyn AsRef<std::ffi::OsStr>, &"calls.txt"]);
    ok(&cosim_in(traced.path(), &with));
    let plain = listing(plain.path());
    assert_eq!(plain, ["out", "out/results.csv", "out/summary.json"]);
    let mut expected = plain.clone();
    expected.insert(0, "calls.txt".to_string());
    assert_eq!(listing(traced.path()), expected);
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        }
        out.push(p);
    }
    out
}

/// A sweep's cases all write into the one file, each line naming its case: in process with two
/// jobs, and from `--isolate`d children, with the same calls.
#[test]
fn a_sweeps_cases_are_told_apart_in_process_and_isolated() {
    let (Some(fmu2), Some(fmu3)) = (reference(2, "Dahlquist"), reference(3, "Dahlquist")) else { return };
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("s.toml"),
        format!(
            "[experiment]\nstop = 0.5\nstep = 0.1\n[fmu.two]\npath = \"{}\"\n[fmu.three]\npath = \"{}\"\n\
             [sweep.values]\n\"two.k\" = [1.0, 2.0, 3.0]\n[output]\ndir = \"out\"\n",
            fmu2.display(),
            fmu3.display()
        ),
    )
    .unwrap();
    let k2 = value_reference(&fmu2, "k");
    let mut seen = Vec::new();
    for (extra, file) in [(&["--jobs", "2"][..], "jobs.log"), (&["--isolate", "--force"][..], "isolate.log")]
    {
        let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"run", &"s.toml", &"--trace-fmi", &file];
        args.extend(extra.iter().map(|a| a as &dyn AsRef<std::ffi::OsStr>));
        ok(&cosim_in(d.path(), &args));
        let all = calls(&d.path().join(file));
        let mut shape = Vec::new();
        for case in 0..3 {
            for (instance, v) in [("two", 2), ("three", 3)] {
                let mine: Vec<Call> =
                    all.iter().filter(|c| c.case == Some(case) && c.instance == instance).cloned().collect();
                // Only `two.k` is swept.
                let set = (v == 2).then(|| (k2, ["1.0", "2.0", "3.0"][case]));
                check_sequence(&mine, v, 5, 0.1, set);
                shape.push(mine.iter().map(|c| c.function.clone()).collect::<Vec<_>>());
            }
        }
        assert!(all.iter().all(|c| c.case.is_some()), "{file}: a line without its case");
        seen.push(shape);
    }
    assert_eq!(seen[0], seen[1], "the isolated children's calls are the in-process ones");
}

/// `cosim test` traces each case's instance (`case1`, `case2`) from instantiation to its free.
#[test]
fn cosim_test_traces_each_case_instance() {
    let Some(fmu) = reference(3, "Dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    let case = |k: f64| {
        format!(
            "[[case]]\nstep = 0.1\nstop = 0.3\nparameters = {{ k = {k:?} }}\n[[case.expect]]\nvariable = \"x\"\ntime = 0.3\nvalue = {}\ntolerance = 1e-9\n",
            (1.0 - 0.1 * k).powi(3)
        )
    };
    std::fs::write(d.path().join("c.toml"), case(1.0) + &case(2.0)).unwrap();
    let o = cosim_in(d.path(), &[&"test", &fmu, &"c.toml", &"--trace-fmi", &"t.log"]);
    ok(&o);
    let all = calls(&d.path().join("t.log"));
    let k = value_reference(&fmu, "k");
    for (name, value) in [("case1", "1.0"), ("case2", "2.0")] {
        let mine: Vec<Call> = all.iter().filter(|c| c.instance == name).cloned().collect();
        check_sequence(&mine, 3, 3, 0.1, Some((k, value)));
    }
    // One instance after the other: case1 is freed before case2 is made.
    let free1 = all.iter().position(|c| c.instance == "case1" && c.function == "fmi3FreeInstance").unwrap();
    let make2 = all.iter().position(|c| c.instance == "case2").unwrap();
    assert!(free1 < make2);
}

/// A trace that cannot be written is an I/O error (exit 4) naming the file, before the run
/// writes anything; never a panic.
#[test]
fn a_trace_that_cannot_be_written_is_a_clear_error() {
    let Some(fmu) = reference(2, "Dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    let mut files: Vec<PathBuf> = vec![d.path().join("no/such/folder/t.log")];
    if Path::new("/dev/full").exists() {
        files.push("/dev/full".into());
    }
    for file in files {
        let o = cosim_in(d.path(), &[&"run-single", &fmu, &"--out", &"out", &"--trace-fmi", &file]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(4), "{err}");
        assert!(err.contains(&format!("error: writing the FMI call trace {}: ", file.display())), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!d.path().join("out").exists(), "the run started");
    }
}

/// An FMU that aborts the process inside fmi2DoStep (tests/fmus/fatal.c, at t = 0.5): the trace
/// holds every call before the fatal one, in process and from an isolated child, whose
/// neighbours' traces are whole.
#[test]
fn a_crash_leaves_every_call_before_it_in_the_trace() {
    use std::os::unix::process::ExitStatusExt;
    let d = tempfile::tempdir().unwrap();
    let Some(fmu) = common::c_fmu(d.path(), "fatal", include_str!("fmus/fatal.xml"), &["-DABORTS"]) else {
        return;
    };
    let study = |extra: &str| {
        format!(
            "[experiment]\nstop = 1.0\nstep = 0.01\n[fmu.f]\npath = \"{}\"\n{extra}[output]\ndir = \"out\"\n",
            fmu.display()
        )
    };
    // The calls of one instance that died in its doStep at 0.49.
    let died = |calls: &[Call]| {
        let steps: Vec<&Call> = calls.iter().filter(|c| c.function == "fmi2DoStep").collect();
        assert_eq!(steps.len(), 49, "the steps that returned");
        assert_eq!(steps[48].arg("currentCommunicationPoint"), "0.48");
        let last = calls.last().unwrap();
        assert_eq!((last.function.as_str(), last.t.as_str()), ("fmi2GetReal", "0.49"), "{last:?}");
    };
    std::fs::write(d.path().join("one.toml"), study("[fmu.f.parameters]\nfatal_at = 0.5\n")).unwrap();
    let o = cosim_in(d.path(), &[&"run", &"one.toml", &"--trace-fmi", &"one.log"]);
    assert_eq!(o.status.signal(), Some(libc::SIGABRT), "{}", String::from_utf8_lossy(&o.stderr));
    let one = calls(&d.path().join("one.log"));
    died(&one);
    assert!(one
        .iter()
        .any(|c| c.function == "fmi2SetReal" && c.arg("vr") == "[1]" && c.arg("value") == "[0.5]"));

    std::fs::write(d.path().join("sweep.toml"), study("[sweep.values]\n\"f.fatal_at\" = [1e300, 0.5]\n"))
        .unwrap();
    let o =
        cosim_in(d.path(), &[&"run", &"sweep.toml", &"--isolate", &"--force", &"--trace-fmi", &"sweep.log"]);
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let all = calls(&d.path().join("sweep.log"));
    let case = |k: usize| -> Vec<Call> { all.iter().filter(|c| c.case == Some(k)).cloned().collect() };
    check_sequence(&case(0), 2, 100, 0.01, Some((1, "1e300")));
    died(&case(1));
}

//! Bad study files: each gives one clear error naming file, line and variable. The FMUs here
//! are fake (a zip with only modelDescription.xml): checking a study needs no binary.

mod common;

use master::error::Error;
use master::study::Study;
use std::path::{Path, PathBuf};

const SRC: &str = r#"
<ScalarVariable name="k" valueReference="0" causality="parameter" variability="fixed"><Real start="1"/></ScalarVariable>
<ScalarVariable name="count" valueReference="1" causality="parameter" variability="fixed"><Integer start="1"/></ScalarVariable>
<ScalarVariable name="y" valueReference="2" causality="output"><Real unit="m"/></ScalarVariable>
<ScalarVariable name="n" valueReference="3" causality="output" variability="discrete"><Integer/></ScalarVariable>
<ScalarVariable name="omega" valueReference="4" causality="output"><Real/></ScalarVariable>
"#;
const DST: &str = r#"
<ScalarVariable name="u" valueReference="0" causality="input"><Real start="0" unit="mm"/></ScalarVariable>
<ScalarVariable name="m" valueReference="1" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
<ScalarVariable name="z" valueReference="2" causality="output"><Real/></ScalarVariable>
<ScalarVariable name="flag" valueReference="3" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
"#;

struct Fixture {
    dir: tempfile::TempDir,
}

impl Fixture {
    fn new() -> Fixture {
        let dir = tempfile::tempdir().unwrap();
        common::fake_fmu(dir.path(), "src", SRC);
        common::fake_fmu(dir.path(), "dst", DST);
        Fixture { dir }
    }

    fn study(&self, body: &str) -> PathBuf {
        let p = self.dir.path().join("s.toml");
        std::fs::write(&p, body).unwrap();
        p
    }

    /// Parses and checks `body`, returning the error.
    fn error(&self, body: &str) -> Box<master::error::FileError> {
        match check(&self.study(body)) {
            Err(Error::File(f)) => f,
            Err(e) => panic!("expected a file error, got {e}"),
            Ok(()) => panic!("expected an error"),
        }
    }
}

fn check(p: &Path) -> master::Result<()> {
    let mut s = Study::load(p)?;
    let mds = s.model_descriptions()?;
    s.check_sweep(&mds)?;
    for k in 0..s.case_count() {
        s.spec(&mds, &s.case(k).values)?;
    }
    Ok(())
}

const HEAD: &str = r#"[experiment]
stop = 1.0
step = 0.1
[fmu.a]
path = "src.fmu"
[fmu.b]
path = "dst.fmu"
"#;

/// `HEAD` followed by `tail` fails its check with a message that contains `wanted`.
fn refused(tail: &str, wanted: &str) -> Box<master::error::FileError> {
    let e = Fixture::new().error(&format!("{HEAD}{tail}"));
    assert!(e.message.contains(wanted), "{e}");
    e
}

#[test]
fn a_good_study_checks() {
    let f = Fixture::new();
    let p = f.study(&format!("{HEAD}[connections]\n\"a.y\" = [\"b.u\"]\n\"a.n\" = \"b.m\"\n[record]\nvariables = [\"a.*\", \"b.z\"]\nevery = 2\n"));
    let s = Study::load(&p).unwrap();
    let spec = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap();
    assert_eq!(spec.connections.len(), 2);
    assert_eq!(spec.order, vec![0, 1]);
    assert_eq!(spec.record.len(), 4);
    assert_eq!(spec.record_every, 2);
    // m -> mm is a unit mismatch: a warning, not an error.
    assert!(spec.warnings.iter().any(|w| w.contains("unit mismatch")), "{:?}", spec.warnings);
}

#[test]
fn unknown_fmu() {
    let f = Fixture::new();
    let e = f.error(&format!("{HEAD}[connections]\n\"c.y\" = \"b.u\"\n"));
    assert_eq!(e.line, 9);
    assert!(e.message.contains("unknown FMU instance `c`"), "{e}");
}

#[test]
fn unknown_variable_with_suggestion() {
    let f = Fixture::new();
    let e = f.error(&format!("{HEAD}[connections]\n\"a.omgea\" = \"b.u\"\n"));
    assert_eq!((e.line, e.column), (9, 1));
    assert!(e.message.contains("no variable `omgea`"), "{e}");
    assert_eq!(e.hint.as_deref(), Some("did you mean `a.omega`?"));
    let text = e.to_string();
    assert!(text.contains("s.toml:9:1"), "{text}");
}

#[test]
fn unknown_parameter_with_suggestion() {
    let f = Fixture::new();
    let e = f.error(&format!("{HEAD}[fmu.a.parameters]\ncont = 3\n"));
    assert_eq!(e.line, 9);
    // Inside the instance's own table names are unqualified, and so is the suggestion.
    assert_eq!(e.hint.as_deref(), Some("did you mean `count`?"));
}

#[test]
fn input_to_input() {
    let e = refused("[connections]\n\"b.u\" = \"b.m\"\n", "`b.u` is an input");
    assert_eq!(e.line, 9);
}

#[test]
fn output_to_output() {
    refused("[connections]\n\"a.y\" = \"b.z\"\n", "`b.z` is not an input");
}

#[test]
fn type_mismatch() {
    refused("[connections]\n\"a.y\" = \"b.m\"\n", "type mismatch: `a.y` is Real but `b.m` is Integer");
}

#[test]
fn input_fed_twice() {
    refused("[connections]\n\"a.y\" = \"b.u\"\n\"a.omega\" = \"b.u\"\n", "fed twice");
}

#[test]
fn cycle_in_gauss_seidel_order() {
    let f = Fixture::new();
    common::fake_fmu(
        f.dir.path(),
        "loop",
        r#"
<ScalarVariable name="u" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>
<ScalarVariable name="y" valueReference="1" causality="output"><Real/></ScalarVariable>"#,
    );
    let body = "[experiment]\nstop = 1.0\nstep = 0.1\n[fmu.p]\npath = \"loop.fmu\"\n[fmu.q]\npath = \"loop.fmu\"\n[fmu.r]\npath = \"loop.fmu\"\n[connections]\n\"p.y\" = \"q.u\"\n\"q.y\" = \"r.u\"\n\"r.y\" = \"p.u\"\n";
    let e = f.error(body);
    assert_eq!(e.line, 1);
    assert!(e.message.contains("cycle p -> q -> r -> p"), "{e}");
    assert!(e.hint.as_deref().unwrap_or("").contains("experiment.order"), "{e}");
    // An explicit order breaks the cycle; so does Jacobi.
    let ordered = body.replace("step = 0.1\n", "step = 0.1\norder = [\"q\", \"r\", \"p\"]\n");
    check(&f.study(&ordered)).unwrap();
    let jacobi = body.replace("step = 0.1\n", "step = 0.1\nalgorithm = \"jacobi\"\n");
    check(&f.study(&jacobi)).unwrap();
}

#[test]
fn bad_order() {
    let f = Fixture::new();
    let e = f.error(&HEAD.replace("step = 0.1\n", "step = 0.1\norder = [\"a\", \"bb\"]\n"));
    assert!(e.message.contains("unknown FMU instance `bb`"), "{e}");
    assert_eq!(e.hint.as_deref(), Some("did you mean `b`?"));
    let e = f.error(&HEAD.replace("step = 0.1\n", "step = 0.1\norder = [\"a\"]\n"));
    assert!(e.message.contains("leaves out b"), "{e}");
}

#[test]
fn zero_step() {
    let f = Fixture::new();
    let e = f.error(&HEAD.replace("step = 0.1", "step = 0.0"));
    assert_eq!((e.line, e.column), (3, 8));
    assert!(e.message.contains("positive communication step"), "{e}");
    let e = f.error(&HEAD.replace("step = 0.1", "step = -1e-3"));
    assert!(e.message.contains("positive"), "{e}");
    let e = f.error(&HEAD.replace("stop = 1.0", "stop = 0.0"));
    assert!(e.message.contains("after experiment.start"), "{e}");
}

#[test]
fn float_into_integer_names_the_variable() {
    let f = Fixture::new();
    let e = f.error(&format!("{HEAD}[fmu.a.parameters]\ncount = 2.5\n"));
    assert_eq!((e.line, e.column), (9, 9));
    assert!(e.message.contains("`count` is an Integer variable; 2.5 is a float"), "{e}");
    // An integer into a Real is fine.
    check(&f.study(&format!("{HEAD}[fmu.a.parameters]\nk = 2\n"))).unwrap();
    refused("[fmu.b.parameters]\nflag = 1\n", "Boolean");
}

#[test]
fn outputs_cannot_be_set_and_connected_inputs_cannot_be_set() {
    refused("[fmu.a.parameters]\ny = 2.0\n", "cannot be set: it is an output");
    refused("[fmu.b.parameters]\nu = 2.0\n[connections]\n\"a.y\" = \"b.u\"\n", "fed by the connection");
}

#[test]
fn unknown_keys_and_wrong_types() {
    let f = Fixture::new();
    let e = refused("[recrod]\nvariables = []\n", "unknown field `recrod`");
    assert_eq!(e.line, 8);
    let e = f.error(&HEAD.replace("step = 0.1", "step = \"fast\""));
    assert_eq!(e.line, 3);
    let e = f.error(&HEAD.replace("step = 0.1\n", "step = 0.1\nalgorithm = \"jakobi\"\n"));
    assert_eq!(e.hint.as_deref(), Some("did you mean `jacobi`?"));
}

#[test]
fn missing_fmu_file() {
    let f = Fixture::new();
    let e = f.error(&HEAD.replace("dst.fmu", "nowhere.fmu"));
    assert_eq!(e.line, 7);
    assert!(e.message.contains("no file"), "{e}");
}

#[test]
fn sweep_values_are_checked_before_running() {
    let f = Fixture::new();
    let e = f.error(&format!(
        "{HEAD}[sweep]\nmode = \"product\"\n[sweep.values]\n\"a.k\" = [1.0, 2.0]\n\"a.count\" = [1, 2.5]\n"
    ));
    assert_eq!(e.line, 12);
    assert!(e.message.contains("2.5 is a float"), "{e}");
    let e = f.error(&format!("{HEAD}[[sweep.case]]\nname = \"x\"\nvalues = {{ \"a.kk\" = 1.0 }}\n"));
    assert_eq!(e.hint.as_deref(), Some("did you mean `a.k`?"));
}

#[test]
fn product_sweep_enumerates_in_order() {
    let f = Fixture::new();
    let p = f.study(&format!("{HEAD}[sweep.values]\n\"a.k\" = [1.0, 2.0, 3.0]\n\"a.count\" = [1, 2]\n"));
    let s = Study::load(&p).unwrap();
    let cases: Vec<_> = (0..s.case_count()).map(|k| s.case(k)).collect();
    assert_eq!(cases.len(), 6);
    assert_eq!(cases[0].name, "a.k=1.0,a.count=1");
    assert_eq!(cases[1].name, "a.k=1.0,a.count=2");
    assert_eq!(cases[5].name, "a.k=3.0,a.count=2");
}

/// Issue 32 item 8 (nan_and_inf_pass_the_range_checks): NaN and infinities, given or drawn, are
/// refused at the study's line (exit 2 from the CLI), not at fmi2SetReal.
#[test]
fn nan_and_inf_are_refused_with_their_line() {
    for (tail, line) in [
        ("[fmu.a.parameters]\nk = nan\n", 9),
        ("[fmu.a.parameters]\nk = -inf\n", 9),
        ("[sweep.values]\n\"a.k\" = [1.0, inf]\n", 9),
        ("[sweep]\nmode = \"monte-carlo\"\nsamples = 4\n[sweep.random]\n\"a.k\" = { uniform = [-1.7e308, 1.7e308] }\n", 12),
    ] {
        let e = refused(tail, "is not a finite number");
        assert_eq!(e.line, line, "{tail}: {e}");
    }
}

/// Issue 32 item 13: the step-resolution message prints short numbers, not 300 digits.
#[test]
fn the_step_resolution_message_is_short() {
    let f = Fixture::new();
    let e = f.error("[experiment]\nstop = 1e300\nstep = 1.0\n[fmu.a]\npath = \"src.fmu\"\n");
    assert!(e.message.contains("below the time resolution at t = 1e300"), "{e}");
    assert!(e.message.len() < 300, "{} characters: {e}", e.message.len());
}

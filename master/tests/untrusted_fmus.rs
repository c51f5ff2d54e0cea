//! Issue 19: FMUs and inputs that must be refused (or, for FMI 2.0 aliases, accepted) by
//! `cosim check`, `info`, `run` and `test`. Each runs `cosim` as a child process, since a
//! wrongly loaded library runs its code in the process that loads it.

mod common;

use common::{fake_fmu, model_description, zip_with};
use master::model_description::ModelDescription;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn cosim(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cosim"));
    for a in args {
        c.arg(a);
    }
    c
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A shared library whose constructor writes the file named by `COSIM_TEST_MARKER`: proof
/// that a process loaded it. `None` (skipped) without gcc.
fn marker_library(so: &Path) -> Option<()> {
    let src = so.with_extension("c");
    std::fs::create_dir_all(so.parent().unwrap()).unwrap();
    std::fs::write(
        &src,
        r#"#include <stdio.h>
#include <stdlib.h>
__attribute__((constructor)) static void mark(void) {
    const char *p = getenv("COSIM_TEST_MARKER");
    FILE *f = p ? fopen(p, "w") : NULL;
    if (f) { fputs("loaded\n", f); fclose(f); }
}
"#,
    )
    .unwrap();
    let ok = Command::new("gcc").args(["-shared", "-fPIC", "-o"]).arg(so).arg(&src).status();
    if !ok.is_ok_and(|s| s.success()) {
        common::skip("gcc could not build the marker library");
        return None;
    }
    Some(())
}

const Y: &str = r#"<ScalarVariable name="y" valueReference="0" causality="output"><Real/></ScalarVariable>"#;

/// A model description whose `modelIdentifier` is `id` (the model name stays `Evil`).
fn md_with_identifier(id: &str) -> String {
    model_description("Evil", Y).replace(r#"modelIdentifier="Evil""#, &format!(r#"modelIdentifier="{id}""#))
}

fn study_of(dir: &Path, fmu: &Path) -> PathBuf {
    let s = dir.join("s.toml");
    std::fs::write(
        &s,
        format!("[experiment]\nstop = 0.1\nstep = 0.1\n[fmu.e]\npath = \"{}\"\n", fmu.display()),
    )
    .unwrap();
    s
}

/// Item 4: `/abs/path/evil` and `../../../../outside/evil` used to make `check` and `run` load
/// a library outside the FMU (and `info` loaded the binary at all). Now the identifier is
/// refused by name, every command exits 2, and the library's constructor never runs.
#[test]
fn a_model_identifier_leading_out_of_the_fmu_loads_nothing() {
    let d = tempfile::tempdir().unwrap();
    // Unpacked FMUs go to TMPDIR/cosim-XXXX/: four `..` from binaries/linux64 reach
    // TMPDIR's parent, where the relative identifier's library waits.
    let tmpdir = d.path().join("a/b/c");
    std::fs::create_dir_all(&tmpdir).unwrap();
    let abs_lib = d.path().join("outside/evil.so");
    let rel_lib = d.path().join("a/b/outside/evil.so");
    let Some(()) = marker_library(&abs_lib) else { return };
    std::fs::create_dir_all(rel_lib.parent().unwrap()).unwrap();
    std::fs::copy(&abs_lib, &rel_lib).unwrap();
    let marker = d.path().join("marker");

    // The marker works: a process that loads the library leaves it (here a well-formed FMU
    // whose binary is that library; it lacks the FMI functions, so check fails, after loading).
    let honest = d.path().join("honest.fmu");
    let lib = std::fs::read(&abs_lib).unwrap();
    let md = model_description("Honest", Y);
    zip_with(&honest, &[("modelDescription.xml", md.as_bytes()), ("binaries/linux64/Honest.so", &lib)]);
    let out = cosim(&[&"check", &honest]).env("COSIM_TEST_MARKER", &marker).output().unwrap();
    assert!(marker.exists(), "the marker library did not mark: {}", text(&out));
    std::fs::remove_file(&marker).unwrap();
    // ... and `info` does not load the binary at all.
    let out = cosim(&[&"info", &honest]).env("COSIM_TEST_MARKER", &marker).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert!(!marker.exists(), "`cosim info` loaded the binary: {}", text(&out));

    let abs_id = abs_lib.with_extension("");
    for (k, id) in [abs_id.to_str().unwrap(), "../../../../outside/evil"].into_iter().enumerate() {
        let fmu = d.path().join(format!("evil{k}.fmu"));
        let md = md_with_identifier(id);
        zip_with(
            &fmu,
            &[("modelDescription.xml", md.as_bytes()), ("binaries/linux64/readme.txt", b"none here")],
        );
        let study = study_of(d.path(), &fmu);
        for args in [vec!["check"], vec!["info"], vec!["run"]] {
            let target: &Path = if args[0] == "run" { &study } else { &fmu };
            let out = cosim(&[&args[0], &target])
                .env("COSIM_TEST_MARKER", &marker)
                .env("TMPDIR", &tmpdir)
                .output()
                .unwrap();
            let all = text(&out);
            assert!(!marker.exists(), "`cosim {}` with modelIdentifier {id} loaded {all}", args[0]);
            assert_eq!(out.status.code(), Some(2), "`cosim {}` {id}: {all}", args[0]);
            assert!(all.contains("modelIdentifier") && all.contains("not a plain file name"), "{all}");
            assert!(!all.contains("all checks passed") && !all.contains("loaded"), "{all}");
        }
    }
}

/// Item 11 and the exit-code table: a missing input, an unreadable archive layout or a study
/// path with a NUL are bad input (2), not "I/O error writing results" (4); an FMU given to
/// `run` is named for what it is.
#[test]
fn bad_inputs_exit_2() {
    let d = tempfile::tempdir().unwrap();
    let nothere = d.path().join("nothere.fmu");
    let missing_toml = d.path().join("nothere.toml");
    let fmu = fake_fmu(d.path(), "Plain", Y);
    for (args, says) in [
        (vec![&"info" as &dyn AsRef<std::ffi::OsStr>, &nothere], "nothere.fmu"),
        (vec![&"check", &nothere], "nothere.fmu"),
        (vec![&"run", &missing_toml], "cannot read the study file"),
        (vec![&"test", &fmu, &missing_toml], "cannot read the case file"),
        (vec![&"run", &fmu], "not a TOML study file"),
    ] {
        let out = cosim(&args).output().unwrap();
        let all = text(&out);
        assert_eq!(out.status.code(), Some(2), "{all}");
        assert!(all.contains(says), "`{says}` expected in: {all}");
        assert!(!all.contains("stream did not contain valid UTF-8"), "{all}");
    }
    let out = cosim(&[&"run", &fmu]).output().unwrap();
    assert!(text(&out).contains("cosim info"), "{}", text(&out));

    // A NUL in the FMU path of a study (TOML allows it in a string).
    let s = d.path().join("nul.toml");
    std::fs::write(&s, "[experiment]\nstop = 0.1\nstep = 0.1\n[fmu.e]\npath = \"a\\u0000b.fmu\"\n").unwrap();
    let out = cosim(&[&"run", &s]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
}

// ---- FMI 2.0 aliases (item 5) ---------------------------------------------------------------

/// Two names per value: `t`/`time_alias` (outputs) and `fatal_at`/`fatal_alias` (a parameter
/// and a calculated parameter), on the C FMU of the fault tests. Legal FMI 2.0.
const ALIAS_XML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="fatal" guid="{fatal-c-fmu}" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="fatal" canHandleVariableCommunicationStepSize="true"/>
  <LogCategories><Category name="logStatusFatal"/></LogCategories>
  <ModelVariables>
    <ScalarVariable name="t" valueReference="0" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="time_alias" valueReference="0" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="fatal_at" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="1e300"/></ScalarVariable>
    <ScalarVariable name="fatal_alias" valueReference="1" causality="calculatedParameter" variability="fixed" initial="calculated"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/><Unknown index="2"/></Outputs><InitialUnknowns><Unknown index="1"/><Unknown index="2"/><Unknown index="4"/></InitialUnknowns></ModelStructure>
</fmiModelDescription>
"#;

/// `cosim check` said "value reference 0 is used twice" (FAIL, exit 2) for legal aliases.
/// Now it passes, and a run records both names of one value identically.
#[test]
fn legal_aliases_pass_check_and_run() {
    let d = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmus/fatal.c");
    let so = d.path().join("fatal.so");
    let ok = Command::new("gcc").args(["-shared", "-fPIC", "-O1", "-o"]).arg(&so).arg(&src).status();
    if !ok.is_ok_and(|s| s.success()) {
        common::skip("gcc could not build tests/fmus/fatal.c");
        return;
    }
    let fmu = d.path().join("alias.fmu");
    zip_with(
        &fmu,
        &[
            ("modelDescription.xml", ALIAS_XML.as_bytes()),
            ("binaries/linux64/fatal.so", &std::fs::read(&so).unwrap()),
        ],
    );
    let out = cosim(&[&"check", &fmu]).output().unwrap();
    let all = text(&out);
    assert_eq!(out.status.code(), Some(0), "{all}");
    assert!(all.contains("all checks passed") && !all.contains("FAIL"), "{all}");

    let s = d.path().join("a.toml");
    std::fs::write(
        &s,
        format!(
            "[experiment]\nstop = 0.3\nstep = 0.1\n[fmu.f]\npath = \"{}\"\n[record]\nvariables = [\"f.t\", \"f.time_alias\"]\n[output]\ndir = \"out\"\n",
            fmu.display()
        ),
    )
    .unwrap();
    let out = cosim(&[&"run", &s]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    let csv = std::fs::read_to_string(d.path().join("out/results.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("time,f.t,f.time_alias"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 4, "{csv}");
    assert!(rows.iter().all(|r| r[1] == r[2] && (r[1] - r[0]).abs() < 1e-12), "{csv}");
}

/// The standard's rules on an alias set, each broken once; legal sets draw no complaint.
#[test]
fn alias_rules_are_linted() {
    let vars = r#"
<ScalarVariable name="y" valueReference="0" causality="output"><Real unit="m"/></ScalarVariable>
<ScalarVariable name="y2" valueReference="0" causality="local"><Real unit="m"/></ScalarVariable>
<ScalarVariable name="n" valueReference="0" causality="output" variability="discrete"><Integer/></ScalarVariable>
<ScalarVariable name="u1" valueReference="1" causality="input"><Real start="0"/></ScalarVariable>
<ScalarVariable name="u2" valueReference="1" causality="input"><Real start="1"/></ScalarVariable>
<ScalarVariable name="p" valueReference="2" causality="parameter" variability="fixed"><Real start="1" unit="m"/></ScalarVariable>
<ScalarVariable name="q" valueReference="2" causality="local" variability="fixed" initial="exact"><Real start="2" unit="mm"/></ScalarVariable>
<ScalarVariable name="k" valueReference="3" causality="output" variability="constant"><Real start="1"/></ScalarVariable>
<ScalarVariable name="k2" valueReference="3" causality="output"><Real/></ScalarVariable>
<ScalarVariable name="e" valueReference="4" causality="output" variability="discrete"><Integer/></ScalarVariable>
<ScalarVariable name="e2" valueReference="4" causality="output" variability="discrete"><Enumeration declaredType="E"/></ScalarVariable>
"#;
    let md = ModelDescription::parse(&model_description("A", vars), Path::new("a.fmu")).unwrap();
    let lint = md.lint().join("\n");
    // A Real and an Integer sharing 0 are not aliases (per base type); y/y2 are, legally.
    assert!(!lint.contains("value reference 0") && !lint.contains("used twice"), "{lint}");
    assert!(lint.contains("`u1`, `u2` share value reference 1 and are all inputs or parameters"), "{lint}");
    assert!(lint.contains("`u1`, `u2` share value reference 1 and all have a start value"), "{lint}");
    assert!(lint.contains("aliases of value reference 2 differ in unit: `p` in m, `q` in mm"), "{lint}");
    assert!(lint.contains("value reference 3 is shared by constants (`k`)"), "{lint}");
    assert!(
        lint.contains("aliases of value reference 4 differ in type: `e` Integer, `e2` Enumeration"),
        "{lint}"
    );
    // The alias set's first variable stands for all of it.
    let at = |n: &str| md.variables.iter().position(|v| v.name == n).unwrap();
    assert_eq!(md.alias_base(at("y2")), at("y"));
    assert_eq!(md.alias_base(at("n")), at("n"));
    assert_eq!(md.alias_base(at("u2")), at("u1"));
}

/// One input fed twice through its alias was accepted (the later write won); it is now the
/// "fed twice" error, naming the alias. A value given to the alias of a connected input too.
#[test]
fn an_input_is_fed_once_whatever_name_it_is_fed_by() {
    let d = tempfile::tempdir().unwrap();
    fake_fmu(
        d.path(),
        "src",
        r#"<ScalarVariable name="a" valueReference="0" causality="output"><Real/></ScalarVariable>
<ScalarVariable name="b" valueReference="1" causality="output"><Real/></ScalarVariable>"#,
    );
    fake_fmu(
        d.path(),
        "dst",
        r#"<ScalarVariable name="u" valueReference="7" causality="input"><Real start="0"/></ScalarVariable>
<ScalarVariable name="u_alias" valueReference="7" causality="input"><Real/></ScalarVariable>"#,
    );
    let head = "[experiment]\nstop = 0.1\nstep = 0.1\n[fmu.src]\npath = \"src.fmu\"\n[fmu.dst]\npath = \"dst.fmu\"\n";
    for (k, (body, says)) in [
        (
            "[connections]\n\"src.a\" = \"dst.u\"\n\"src.b\" = \"dst.u_alias\"\n",
            "input `dst.u_alias` is fed twice: by `src.a` (line 9) and by `src.b` (`dst.u_alias` is an alias of `dst.u`",
        ),
        (
            "[fmu.dst.parameters]\nu_alias = 1.0\n[connections]\n\"src.a\" = \"dst.u\"\n",
            "`dst.u_alias` is fed by the connection from `src.a`",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let s = d.path().join(format!("s{k}.toml"));
        std::fs::write(&s, format!("{head}{body}")).unwrap();
        let out = cosim(&[&"run", &s]).output().unwrap();
        let all = text(&out);
        assert_eq!(out.status.code(), Some(2), "{all}");
        assert!(all.contains(says), "`{says}` expected in: {all}");
    }
}

// ---- XML read by element path (item 6) ------------------------------------------------------

fn parse(xml: &str) -> master::Result<ModelDescription> {
    ModelDescription::parse(xml, Path::new("x.fmu"))
}

#[test]
fn model_variables_inside_vendor_annotations_add_nothing() {
    let ghost = r#"<VendorAnnotations><Tool name="t"><ModelVariables><ScalarVariable name="ghost" valueReference="9" causality="output"><Real/></ScalarVariable></ModelVariables><ModelStructure><Outputs><Unknown index="2"/></Outputs></ModelStructure></Tool></VendorAnnotations>
  <ModelVariables>"#;
    let xml = model_description("V", Y).replacen("<ModelVariables>", ghost, 1);
    let md = parse(&xml).unwrap();
    assert_eq!(md.names().collect::<Vec<_>>(), ["y"]);
    assert_eq!(md.structure_outputs, [1]);
    assert!(md.lint().is_empty(), "{:?}", md.lint());
    // An annotation inside a variable that nests a ScalarVariable does not end the variable.
    let nested = r#"<ScalarVariable name="y" valueReference="0" causality="output"><Annotations><Tool name="t"><ScalarVariable name="z"/></Tool></Annotations><Real/></ScalarVariable>"#;
    let md = parse(&model_description("V", nested)).unwrap();
    assert_eq!(md.names().collect::<Vec<_>>(), ["y"]);
}

#[test]
fn unique_elements_are_refused_when_repeated() {
    let base = model_description("U", Y);
    let cases = [
        (
            base.replacen(
                "<UnitDefinitions>",
                r#"<CoSimulation modelIdentifier="other"/><UnitDefinitions>"#,
                1,
            ),
            "a second <CoSimulation> in <fmiModelDescription> (the first is on line 3)",
        ),
        (
            base.replacen("<ModelStructure>", "<ModelVariables></ModelVariables><ModelStructure>", 1),
            "a second <ModelVariables>",
        ),
        (
            base.replacen("<Outputs>", "<Outputs></Outputs><Outputs>", 1),
            "a second <Outputs> in <ModelStructure>",
        ),
        (
            format!("{base}<fmiModelDescription fmiVersion=\"2.0\" modelName=\"x\" guid=\"x\"/>"),
            "a second root element <fmiModelDescription>",
        ),
        (format!("{base}<other/>"), "a second root element <other>"),
        (base.replace("<Real/>", "<Real/><Integer/>"), "variable `y` has a second type element <Integer>"),
    ];
    for (xml, says) in cases {
        let e = parse(&xml).expect_err(says).to_string();
        assert!(e.contains(says) && e.contains("x.fmu: modelDescription.xml:"), "`{says}` expected in: {e}");
    }
    // Unknown elements under the root are named (a typo would otherwise hide a section).
    let md = parse(&base.replacen("<ModelVariables>", "<ModelVariable/><ModelVariables>", 1)).unwrap();
    assert!(md.warnings.iter().any(|w| w.contains("unknown element <ModelVariable>")), "{:?}", md.warnings);
}

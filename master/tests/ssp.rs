//! SSP 1.0 (issue 16, item 1), on the master's side: `cosim export-ssp` writes an archive that
//! validates against the standard's XSDs (tests/data/ssp, with xmllint when installed) and that
//! `cosim run` runs to the same bytes as the study; `--case` and `--ssv`; links from calculated
//! parameters into parameters written as the values the FMUs compute; an `.ssd` beside its FMUs;
//! the features that are refused with a message. The interoperability (libcosim, fmpy,
//! a pythonfmu FMU in another tool's conventions) is tests/python/test_ssp.py.

mod common;

use common::packed;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn cosim(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cosim"));
    c.arg("-q");
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

fn ok(o: &Output) -> String {
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{text}");
    text
}

fn unzip(ssp: &Path, dir: &Path) {
    let f = std::fs::File::open(ssp).unwrap();
    zip::ZipArchive::new(f).unwrap().extract(dir).unwrap();
}

/// `xmllint --schema` on `file`, when xmllint is installed.
fn validate(file: &Path, xsd: &str) {
    let xsd = root().join("tests/data/ssp").join(xsd);
    match Command::new("xmllint").arg("--noout").arg("--schema").arg(&xsd).arg(file).output() {
        Ok(o) => assert!(o.status.success(), "{}: {}", file.display(), String::from_utf8_lossy(&o.stderr)),
        Err(_) => common::skip("xmllint not installed (apt-get install libxml2-utils)"),
    }
}

#[test]
fn the_flagship_exports_validates_and_runs_to_the_same_bytes() {
    if packed("rotor").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let study = root().join("studies/flagship.toml");
    let ssp = d.path().join("flagship.ssp");
    let text = ok(&cosim(&[&"export-ssp", &study, &"-o", &ssp, &"--case", &"active-pins"]));
    assert!(
        text.contains("flagship: case active-pins, 3 components, 18 connections, 2 parameter values"),
        "{text}"
    );
    let x = d.path().join("x");
    unzip(&ssp, &x);
    for f in ["SystemStructure.ssd", "resources/rotor.fmu", "resources/pins.fmu", "resources/controller.fmu"]
    {
        assert!(x.join(f).is_file(), "{f}");
    }
    assert_eq!(
        std::fs::read(x.join("resources/rotor.fmu")).unwrap(),
        std::fs::read(packed("rotor").unwrap()).unwrap()
    );
    validate(&x.join("SystemStructure.ssd"), "SystemStructureDescription.xsd");
    let ssd = std::fs::read_to_string(x.join("SystemStructure.ssd")).unwrap();
    for want in [
        r#"<ssd:Component name="rotor" type="application/x-fmu-sharedlibrary" source="resources/rotor.fmu">"#,
        r#"<ssd:Connector name="pin[1].slips" kind="output"><ssc:Integer/></ssd:Connector>"#,
        r#"<ssd:Connector name="inserted" kind="input"><ssc:Boolean/></ssd:Connector>"#,
        r#"<ssd:Connection startElement="controller" startConnector="command" endElement="pins" endConnector="command"/>"#,
        r#"<ssv:Parameter name="drive.torque"><ssv:Real value="0.03378703"/></ssv:Parameter>"#,
        r#"<ssd:DefaultExperiment startTime="0.0" stopTime="20.0">"#,
        r#"<osp:FixedStepAlgorithm baseStepSize="0.001"/>"#,
        r#"algorithm="gauss-seidel" order="rotor controller pins""#,
    ] {
        assert!(ssd.contains(want), "missing {want}");
    }
    // cosim runs the archive as the study's case: the same CSV, byte for byte.
    ok(&cosim(&[&"run", &ssp, &"--out", &d.path().join("ssp")]));
    ok(&cosim(&[&"run", &study, &"--out", &d.path().join("study")]));
    let a = std::fs::read(d.path().join("ssp/results.csv")).unwrap();
    let b = std::fs::read(d.path().join("study/cases/0000.csv")).unwrap();
    assert!(a == b, "the SSP's run differs from the study's");
    // The unpacked SSD runs too, its FMUs beside it.
    ok(&cosim(&[&"run", &x.join("SystemStructure.ssd"), &"--out", &d.path().join("ssd")]));
    assert!(std::fs::read(d.path().join("ssd/results.csv")).unwrap() == b);
}

/// A sweep's case with .ssv files; E3 (a load pulse, the gap from a calculated parameter) runs
/// to the same bytes from its archive.
#[test]
fn a_case_and_ssv_files_and_e3_round_trip() {
    if packed("rotor").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let ssp = d.path().join("nopins.ssp");
    ok(&cosim(&[
        &"export-ssp",
        &root().join("studies/flagship.toml"),
        &"-o",
        &ssp,
        &"--case",
        &"no-pins",
        &"--ssv",
    ]));
    let x = d.path().join("x");
    unzip(&ssp, &x);
    validate(&x.join("SystemStructure.ssd"), "SystemStructureDescription.xsd");
    for inst in ["rotor", "controller"] {
        validate(&x.join(format!("resources/{inst}.ssv")), "SystemStructureParameterValues.xsd");
    }
    let ssv = std::fs::read_to_string(x.join("resources/rotor.ssv")).unwrap();
    assert!(
        ssv.contains(r#"<ssv:Parameter name="pin.count"><ssv:Integer value="0"/></ssv:Parameter>"#),
        "{ssv}"
    );
    ok(&cosim(&[&"run", &ssp, &"--out", &d.path().join("a")]));
    ok(&cosim(&[&"run", &root().join("studies/flagship.toml"), &"--out", &d.path().join("b")]));
    assert!(
        std::fs::read(d.path().join("a/results.csv")).unwrap()
            == std::fs::read(d.path().join("b/cases/0001.csv")).unwrap()
    );

    let e3 = root().join("studies/e3-rig-impulse-at-50hz.toml");
    let ssp = d.path().join("e3.ssp");
    let o = Command::new(env!("CARGO_BIN_EXE_cosim"))
        .args(["export-ssp"])
        .arg(&e3)
        .arg("-o")
        .arg(&ssp)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("1 input(s) follow a signal of time: SSP 1.0 has no element for that"), "{err}");
    ok(&cosim(&[&"run", &ssp, &"--out", &d.path().join("e3a")]));
    ok(&cosim(&[&"run", &e3, &"--out", &d.path().join("e3b")]));
    assert!(
        std::fs::read(d.path().join("e3a/results.csv")).unwrap()
            == std::fs::read(d.path().join("e3b/results.csv")).unwrap()
    );
}

#[test]
fn run_ssp_takes_the_experiment_from_the_command_line() {
    if packed("rotor").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let ssp = d.path().join("f.ssp");
    ok(&cosim(&[&"export-ssp", &root().join("studies/flagship.toml"), &"-o", &ssp]));
    let text = ok(&cosim(&[
        &"run-ssp",
        &ssp,
        &"--stop",
        &"0.5",
        &"--step",
        &"0.002",
        &"--algorithm",
        &"jacobi",
        &"--out",
        &d.path().join("r"),
    ]));
    assert!(text.contains("completed at t = 0.5 after 250 steps"), "{text}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("r/summary.json")).unwrap()).unwrap();
    assert_eq!((s["algorithm"].as_str(), s["step"].as_f64()), (Some("jacobi"), Some(0.002)));
    // An unknown case is named with the cases there are.
    let o = cosim(&[&"export-ssp", &root().join("studies/flagship.toml"), &"-o", &ssp, &"--case", &"nopins"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no case `nopins` (the cases: active-pins, no-pins)"));
}

/// An SSD written by hand: what is not supported says so (exit 2); a missing step is asked for.
#[test]
fn unsupported_ssp_features_are_refused_with_a_reason() {
    let Some(dq) = packed("dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(d.path().join("resources")).unwrap();
    std::fs::copy(&dq, d.path().join("resources/d.fmu")).unwrap();
    let ssd = |system: &str, experiment: &str| {
        format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="t">
  <ssd:System name="root">{system}</ssd:System>
  {experiment}
</ssd:SystemStructureDescription>
"#
        )
    };
    let comp = |name: &str| {
        format!(
            r#"<ssd:Component name="{name}" source="resources/d.fmu"><ssd:Connectors><ssd:Connector name="x" kind="output"><ssc:Real/></ssd:Connector><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector></ssd:Connectors></ssd:Component>"#
        )
    };
    let de = r#"<ssd:DefaultExperiment startTime="0" stopTime="1"/>"#;
    let cases = [
        (
            ssd(&format!("<ssd:Elements>{}<ssd:System name=\"sub\"/></ssd:Elements>", comp("a")), de),
            "nested system `sub`: nested systems are not supported",
        ),
        (
            ssd(
                &format!(
                    "<ssd:Elements>{}{}</ssd:Elements><ssd:Connections><ssd:Connection startElement=\"a\" startConnector=\"x\" endElement=\"b\" endConnector=\"u\"><ssc:LinearTransformation factor=\"2\"/></ssd:Connection></ssd:Connections>",
                    comp("a"),
                    comp("b")
                ),
                de,
            ),
            "LinearTransformation is not supported",
        ),
        (
            ssd(
                &format!(
                    "<ssd:Elements>{}</ssd:Elements><ssd:Connections><ssd:Connection startConnector=\"in\" endElement=\"a\" endConnector=\"u\"/></ssd:Connections>",
                    comp("a")
                ),
                de,
            ),
            "a connection to the system's own connectors: not supported",
        ),
        (ssd(&format!("<ssd:Elements>{}</ssd:Elements>", comp("a")), de), "states no communication step"),
        (ssd(&format!("<ssd:Elements>{}</ssd:Elements>", comp("a")), ""), "gives no stop time"),
    ];
    for (k, (text, want)) in cases.iter().enumerate() {
        let f = d.path().join(format!("t{k}.ssd"));
        std::fs::write(&f, text).unwrap();
        let o = cosim(&[&"run", &f, &"--out", &d.path().join(format!("o{k}"))]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{k}: {err}");
        assert!(err.contains(want), "{k}: {err}");
    }
    // With the step given, the last one runs; parameters that match no variable are ignored
    // with a warning, as SSP says.
    let f = d.path().join("t3.ssd");
    let text = std::fs::read_to_string(&f).unwrap().replace(
        "<ssd:Elements>",
        r#"<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters><ssv:Parameter name="a.k"><ssv:Real value="2"/></ssv:Parameter><ssv:Parameter name="a.kk"><ssv:Real value="3"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings><ssd:Elements>"#,
    );
    std::fs::write(&f, text).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_cosim"))
        .args(["run-ssp"])
        .arg(&f)
        .args(["--step", "0.01", "--out"])
        .arg(d.path().join("run"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("component `a`: parameter `kk` matches no variable of the FMU: ignored"), "{err}");
    let csv = std::fs::read_to_string(d.path().join("run/results.csv")).unwrap();
    let last: Vec<f64> = csv.lines().last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert!(
        (last[1] - (-2.0f64).exp()).abs() < 1e-12,
        "a.x(1) with k = 2 from the system's binding: {last:?}"
    );
}

/// Issue 32 item 3 (ssp_sources_outside_the_folder_are_refused): a component or parameter-set
/// source is percent-decoded before it is checked, and `..`, an absolute path, a link out of
/// the SSD's folder, a FIFO and a device are refused with exit 2 and the SSD's line; nothing
/// outside is loaded or read, and nothing blocks.
#[test]
fn ssp_sources_outside_the_folder_are_refused() {
    let Some(dq) = packed("dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    let outside = d.path().join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::copy(&dq, outside.join("o.fmu")).unwrap();
    std::fs::write(outside.join("p.ssv"), "not read").unwrap();
    let sys = d.path().join("sys");
    std::fs::create_dir_all(sys.join("resources")).unwrap();
    std::fs::copy(&dq, sys.join("resources/d.fmu")).unwrap();
    std::os::unix::fs::symlink(outside.join("o.fmu"), sys.join("resources/link.fmu")).unwrap();
    let fifo = std::ffi::CString::new(sys.join("fifo.ssv").to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
    let ssd = |fmu: &str, ssv: &str| {
        let binding = if ssv.is_empty() {
            String::new()
        } else {
            format!(
                r#"<ssd:ParameterBindings><ssd:ParameterBinding source="{ssv}"/></ssd:ParameterBindings>"#
            )
        };
        format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="t">
  <ssd:System name="root">{binding}<ssd:Elements><ssd:Component name="a" source="{fmu}"/></ssd:Elements></ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1"/>
</ssd:SystemStructureDescription>
"#
        )
    };
    let cases = [
        (ssd("../outside/o.fmu", ""), "would lead out of the SSD's folder"),
        (ssd("%2e%2e/outside/o.fmu", ""), "would lead out of the SSD's folder"),
        (
            ssd(&format!("file:{}", outside.join("o.fmu").display().to_string().replace('/', "%2F")), ""),
            "only paths relative",
        ),
        (ssd("resources/link.fmu", ""), "symbolic link that leads out"),
        (ssd("resources/d.fmu", "../outside/p.ssv"), "would lead out of the SSD's folder"),
        (ssd("resources/d.fmu", "%2Fdev/zero"), "only paths relative"),
        (ssd("resources/d.fmu", "fifo.ssv"), "not a regular file"),
    ];
    for (k, (text, want)) in cases.iter().enumerate() {
        let f = sys.join(format!("t{k}.ssd"));
        std::fs::write(&f, text).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_cosim"))
            .args(["run-ssp"])
            .arg(&f)
            .args(["--step", "0.01", "--out"])
            .arg(d.path().join(format!("o{k}")))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{k}: {err}");
        assert!(err.contains(want) && err.contains("line "), "{k}: {err}");
    }
}

/// Issue 32 item 11 (export_ssp_writes_xml_that_is_not_well_formed): a String parameter with a
/// character XML 1.0 cannot hold is refused with the variable's name (exit 2); a line break is
/// written as a character reference, so that a reader gets it back.
#[test]
fn export_ssp_escapes_text_for_xml() {
    let Some(dq) = packed("dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    let study = |label: &str| {
        let p = d.path().join("s.toml");
        std::fs::write(
            &p,
            format!(
                "[experiment]\nstop = 1.0\nstep = 0.1\n[fmu.a]\npath = \"{}\"\n[fmu.a.parameters]\nlabel = \"{label}\"\n",
                dq.display()
            ),
        )
        .unwrap();
        p
    };
    let o = cosim(&[&"export-ssp", &study("a\\u0001b"), &"-o", &d.path().join("bad.ssp")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`a.label`") && err.contains("U+0001"), "{err}");
    let ssp = d.path().join("ok.ssp");
    ok(&cosim(&[&"export-ssp", &study("two\\nlines \\\"quoted\\\""), &"-o", &ssp]));
    let x = d.path().join("x");
    unzip(&ssp, &x);
    let ssd = std::fs::read_to_string(x.join("SystemStructure.ssd")).unwrap();
    assert!(ssd.contains(r#"<ssv:String value="two&#10;lines &quot;quoted&quot;"/>"#), "{ssd}");
}

/// Issue 30's SSP paths: the same SSP run again into its own folder is the same study (its
/// unpack folder, new at every run, does not count); a bare SSD named by a relative path with
/// a folder finds its FMUs once, not under `sub/sub/`; `run-ssp`'s messages name the SSP, not a
/// generated file that is gone after the run.
#[test]
fn an_ssp_reruns_into_its_folder_and_a_relative_ssd_finds_its_fmus() {
    if packed("rotor").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let ssp = d.path().join("f.ssp");
    ok(&cosim(&[&"export-ssp", &root().join("studies/flagship.toml"), &"-o", &ssp]));
    let out = d.path().join("r");
    for _ in 0..2 {
        ok(&cosim(&[&"run-ssp", &ssp, &"--stop", &"0.2", &"--out", &out]));
    }
    let first = std::fs::read(out.join("results.csv")).unwrap();
    ok(&cosim(&[&"run", &ssp, &"--out", &d.path().join("r2")]));
    ok(&cosim(&[&"run", &ssp, &"--out", &d.path().join("r2")]));
    // run-ssp's warnings name the SSP.
    let o = Command::new(env!("CARGO_BIN_EXE_cosim"))
        .args(["run-ssp"])
        .arg(&ssp)
        .args(["--stop", "0.2", "--out"])
        .arg(d.path().join("r3"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && stderr.contains("f.ssp: ") && !stderr.contains(".toml"), "{stderr}");
    // The bare SSD in sub/, named relative to its parent folder.
    unzip(&ssp, &d.path().join("sub"));
    let o = Command::new(env!("CARGO_BIN_EXE_cosim"))
        .current_dir(d.path())
        .args(["-q", "run-ssp", "sub/SystemStructure.ssd", "--stop", "0.2", "--out", "r4"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(d.path().join("r4/results.csv")).unwrap(), first);
}

/// `export-ssp -o DIR` writes DIR/<study>.ssp (it exited 4 and left DIR.ssp.part; issue 32
/// item 11), and leaves no part file anywhere.
#[test]
fn export_ssp_into_a_folder_names_the_archive_after_the_study() {
    if packed("rotor").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("out");
    std::fs::create_dir(&dir).unwrap();
    let text = ok(&cosim(&[&"export-ssp", &root().join("studies/flagship.toml"), &"-o", &dir]));
    assert!(text.contains("out/flagship.ssp"), "{text}");
    assert!(dir.join("flagship.ssp").is_file());
    let left: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .chain(std::fs::read_dir(&dir).unwrap())
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".part"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// The calculated parameter `name` of the packed FMU `fmu` after its initialization with the
/// Real parameters `set`: the FMU alone, without cosim's system.
fn calculated(fmu: &str, set: &[(&str, f64)], name: &str) -> f64 {
    use master::instance::{Fmu, Instance, InstanceOptions};
    use master::model_description::Value;
    let f = Fmu::load(&packed(fmu).unwrap()).unwrap();
    let mut i = Instance::new(&f, fmu, InstanceOptions::default()).unwrap();
    i.setup_experiment(None, 0.0, None).unwrap();
    for (n, v) in set {
        i.set(f.md.variable(n).unwrap(), &Value::Real(*v)).unwrap();
    }
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    let Value::Real(x) = i.get(f.md.variable(name).unwrap()).unwrap() else { panic!("{name}: not a Real") };
    i.terminate().unwrap();
    x
}

/// A study's links from calculated parameters into parameters (tests/data/parameter-links.toml:
/// the rotor's gap into the pins and the controller, the pins' back-drive law into the rotor)
/// become values in the exported case's parameter set, since other SSP masters would set a
/// connected parameter at every step: no connection for them in the SSD, each value what the
/// source FMU computes with that case's parameters, and the archive runs to the study's bytes.
#[test]
fn links_into_parameters_are_exported_as_the_values_the_fmus_compute() {
    if packed("rotor").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let study = root().join("tests/data/parameter-links.toml");
    ok(&cosim(&[&"run", &study, &"--out", &d.path().join("study")]));
    // Each case: its name, and the Real parameters it sets on the rotor and on the pins.
    type Values = &'static [(&'static str, f64)];
    let cases: [(&str, Values, Values); 3] = [
        ("rig", &[], &[]),
        ("ideal-screw", &[], &[("screw.friction", 0.0)]),
        ("wide-gap", &[("R_b", 0.0565)], &[]),
    ];
    let mut seen = Vec::new();
    for (k, (case, rotor, pins)) in cases.into_iter().enumerate() {
        let ssp = d.path().join(format!("{case}.ssp"));
        let o = Command::new(env!("CARGO_BIN_EXE_cosim"))
            .args(["export-ssp"])
            .arg(&study)
            .arg("-o")
            .arg(&ssp)
            .args(["--case", case])
            .output()
            .unwrap();
        let text = ok(&o);
        assert!(text.contains("18 connections"), "{text}");
        assert!(!text.contains("links a calculated parameter"), "{text}");
        let x = d.path().join(case);
        unzip(&ssp, &x);
        validate(&x.join("SystemStructure.ssd"), "SystemStructureDescription.xsd");
        let ssd = std::fs::read_to_string(x.join("SystemStructure.ssd")).unwrap();
        for gone in [r#"startConnector="r0""#, r#"startConnector="backdrive."#, r#"endConnector="gap""#] {
            assert!(!ssd.contains(gone), "{case}: {gone} is still a connection");
        }
        let r0 = calculated("rotor", rotor, "r0");
        let mut want = vec![("gap", "rotor.r0".to_string(), r0)];
        for (to, from) in [
            ("pin.slip_impulse", "slip_impulse"),
            ("pin.slip_increment", "slip_increment"),
            ("pin.slip_force", "holding_force"),
            ("pin.stall_force", "push_force"),
            ("pin.slip_energy", "slip_energy"),
        ] {
            let name = format!("backdrive.{from}");
            want.push((to, format!("pins.{name}"), calculated("pins", pins, &name)));
        }
        for (to, from, x) in &want {
            let line = format!(
                r#"<ssv:Parameter name="{to}" description="{from} at initialization"><ssv:Real value="{x:?}"/></ssv:Parameter>"#
            );
            assert!(ssd.contains(&line), "{case}: missing {line}");
        }
        // The gap reaches both of its destinations.
        assert_eq!(
            ssd.matches(&format!(
                r#"name="gap" description="rotor.r0 at initialization"><ssv:Real value="{r0:?}"/>"#
            ))
            .count(),
            2
        );
        seen.push(want.iter().map(|w| w.2).collect::<Vec<_>>());
        ok(&cosim(&[&"run", &ssp, &"--out", &d.path().join(format!("{case}-run"))]));
        let a = std::fs::read(d.path().join(format!("{case}-run/results.csv"))).unwrap();
        let b = std::fs::read(d.path().join(format!("study/cases/{k:04}.csv"))).unwrap();
        assert!(a == b, "{case}: the SSP's run differs from the study's");
    }
    // Each case's values are its own: the screw changes the back-drive law, the gap r0.
    assert_ne!(seen[0][1..], seen[1][1..]);
    assert_ne!(seen[0][0], seen[2][0]);
}

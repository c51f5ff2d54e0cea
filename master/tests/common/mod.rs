//! Test helpers: fake FMUs (a zip with only a modelDescription.xml), and pythonfmu FMUs built
//! from `tests/fmus/*.py` with the venv named by `COSIM_VENV` (default `/tmp/venv`).
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, OnceLock};

/// A zip holding `entries` (name, bytes), deflated.
pub fn zip_with(path: &Path, entries: &[(&str, &[u8])]) {
    let f = std::fs::File::create(path).unwrap();
    let mut z = zip::ZipWriter::new(f);
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (name, data) in entries {
        z.start_file(*name, opts).unwrap();
        z.write_all(data).unwrap();
    }
    z.finish().unwrap();
}

/// A model description with the given `<ScalarVariable>` elements (and matching Outputs).
pub fn model_description(name: &str, vars: &str) -> String {
    let mut outputs = String::new();
    for (i, sv) in vars.split("<ScalarVariable").skip(1).enumerate() {
        if sv.contains("causality=\"output\"") {
            outputs.push_str(&format!("<Unknown index=\"{}\"/>", i + 1));
        }
    }
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{{guid-{name}}}">
  <CoSimulation modelIdentifier="{name}"/>
  <UnitDefinitions><Unit name="m"/><Unit name="mm"/></UnitDefinitions>
  <ModelVariables>
{vars}
  </ModelVariables>
  <ModelStructure><Outputs>{outputs}</Outputs></ModelStructure>
</fmiModelDescription>
"#
    )
}

/// Compiles tests/fmus/`name`.c with gcc (and `flags`) into `dir/name.fmu` with the model
/// description `xml` (its modelIdentifier must be `name`), or `None` (with a skip message) when
/// gcc cannot build it.
pub fn c_fmu(dir: &Path, name: &str, xml: &str, flags: &[&str]) -> Option<PathBuf> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/fmus/{name}.c"));
    let so = dir.join(format!("{name}.so"));
    let ok = Command::new("gcc")
        .args(["-shared", "-fPIC", "-O1"])
        .args(flags)
        .arg("-o")
        .arg(&so)
        .arg(&src)
        .status();
    if !ok.is_ok_and(|s| s.success()) {
        skip(&format!("gcc could not build {}", src.display()));
        return None;
    }
    let fmu = dir.join(format!("{name}.fmu"));
    let bin = std::fs::read(&so).unwrap();
    let entry = format!("binaries/linux64/{name}.so");
    zip_with(&fmu, &[("modelDescription.xml", xml.as_bytes()), (&entry, &bin)]);
    Some(fmu)
}

/// Writes a fake `.fmu` (XML only, no binary) into `dir`.
pub fn fake_fmu(dir: &Path, name: &str, vars: &str) -> PathBuf {
    let p = dir.join(format!("{name}.fmu"));
    zip_with(&p, &[("modelDescription.xml", model_description(name, vars).as_bytes())]);
    p
}

pub struct Python {
    pub venv: PathBuf,
    pub libpython: PathBuf,
    pub site_packages: PathBuf,
}

/// Skip a test whose tool is missing, with a message; under CI (`CI` set) a missing tool fails,
/// so a suite cannot pass by skipping everything.
pub fn skip(why: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("{why}: required under CI");
    }
    eprintln!("SKIP: {why}");
}

/// The venv with pythonfmu and fmpy, or `None` (with a message) when it is absent.
pub fn python() -> Option<&'static Python> {
    static PY: OnceLock<Option<Python>> = OnceLock::new();
    PY.get_or_init(|| {
        // scripts/test.sh makes the workspace's .venv and exports COSIM_VENV.
        let default = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv");
        let venv = std::env::var_os("COSIM_VENV").map(PathBuf::from).unwrap_or(default);
        let py = venv.join("bin/python");
        if !venv.join("bin/pythonfmu").exists() || !py.exists() {
            skip(&format!("no pythonfmu venv at {} (set COSIM_VENV)", venv.display()));
            return None;
        }
        let out = Command::new(&py)
            .args([
                "-c",
                "import sysconfig,site;print(sysconfig.get_config_var('LIBDIR')+'/'+sysconfig.get_config_var('INSTSONAME'));print(site.getsitepackages()[0])",
            ])
            .output()
            .ok()?;
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        let mut lines = text.lines();
        let libpython = PathBuf::from(lines.next()?);
        let site_packages = PathBuf::from(lines.next()?);
        if !libpython.exists() {
            skip(&format!("libpython {} not found", libpython.display()));
            return None;
        }
        Some(Python { venv, libpython, site_packages })
    })
    .as_ref()
}

/// Builds `tests/fmus/<name>.py` into a cached FMI 2.0 `.fmu` with pythonfmu (rebuilt when the
/// script is newer).
pub fn pythonfmu(name: &str) -> Option<PathBuf> {
    python_fmu_built_by("pythonfmu", name, &[])
}

/// As [`pythonfmu`], built with `--handle-state` (canGetAndSetFMUstate = true).
pub fn pythonfmu_with_state(name: &str) -> Option<PathBuf> {
    python_fmu_built_by("pythonfmu", name, &["--handle-state"])
}

/// As [`pythonfmu`], an FMI 3.0 `.fmu` with pythonfmu3 (the script derives from `Fmi3Slave`).
pub fn pythonfmu3(name: &str) -> Option<PathBuf> {
    python_fmu_built_by("pythonfmu3", name, &[])
}

fn python_fmu_built_by(tool: &str, name: &str, options: &[&str]) -> Option<PathBuf> {
    static LOCK: Mutex<()> = Mutex::new(());
    let py = python()?;
    let _g = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmus").join(format!("{name}.py"));
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(tool);
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = dir.join(format!("{name}.fmu"));
    let fresh =
        match (fmu.metadata().and_then(|m| m.modified()), script.metadata().and_then(|m| m.modified())) {
            (Ok(a), Ok(b)) => a > b,
            _ => false,
        };
    if !fresh {
        if !py.venv.join("bin").join(tool).exists() {
            skip(&format!("no {tool} in the venv {}", py.venv.display()));
            return None;
        }
        let st = Command::new(py.venv.join("bin").join(tool))
            .args(["build", "-f"])
            .arg(&script)
            .args(options)
            .arg("-d")
            .arg(&dir)
            .output()
            .expect("running pythonfmu");
        assert!(st.status.success(), "{tool} build {name}: {}", String::from_utf8_lossy(&st.stderr));
    }
    Some(fmu)
}

/// Makes libpython's symbols global in this process (what LD_PRELOAD does for a host), so
/// pythonfmu binaries load in-process.
pub fn python_in_process() -> bool {
    static DONE: OnceLock<bool> = OnceLock::new();
    *DONE.get_or_init(|| {
        let Some(py) = python() else { return false };
        std::env::set_var("PYTHONPATH", &py.site_packages);
        // SAFETY: libpython's initialisers are what a Python host runs too; the library is never
        // unloaded (forgotten below), so no symbol outlives it.
        let lib = unsafe {
            libloading::os::unix::Library::open(
                Some(&py.libpython),
                libloading::os::unix::RTLD_NOW | libloading::os::unix::RTLD_GLOBAL,
            )
        }
        .expect("loading libpython");
        std::mem::forget(lib);
        true
    })
}

/// The `cosim` binary, with the environment a pythonfmu FMU needs.
pub fn cosim() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cosim"));
    if let Some(py) = python() {
        c.env("LD_PRELOAD", &py.libpython).env("PYTHONPATH", &py.site_packages);
    }
    c
}

/// Runs a Python snippet in the venv; returns stdout.
pub fn run_python(code: &str) -> String {
    let py = python().expect("venv");
    let out = Command::new(py.venv.join("bin/python")).args(["-c", code]).output().unwrap();
    assert!(out.status.success(), "python failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The project's packed FMU `target/fmu/<name>.fmu`, when `cargo xtask pack` has written it;
/// else a skip (a failure under CI).
pub fn packed(name: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../target/fmu/{name}.fmu"));
    if p.is_file() {
        Some(p)
    } else {
        skip(&format!("{} not found (run `cargo xtask pack`)", p.display()));
        None
    }
}

/// Writes the study `text` to `file` and checks it against its FMUs: the system of its first
/// case (the base values when it has no sweep).
pub fn study_spec(file: &Path, text: &str) -> master::system::SystemSpec {
    std::fs::write(file, text).unwrap();
    let s = master::study::Study::load(file).unwrap();
    let mds = s.model_descriptions().unwrap();
    s.spec(&mds, &s.case(0).values).unwrap()
}

/// Writes `dir/NAME.toml`, a study of one instance `inst` of `fmu` with the `[experiment]` lines
/// `experiment` and the TOML `tables` after `[fmu.INST]` (e.g. its parameters), its results in
/// `dir/NAME`; returns the study's path.
pub fn one_instance_study(
    dir: &Path,
    name: &str,
    inst: &str,
    fmu: &Path,
    experiment: &str,
    tables: &str,
) -> PathBuf {
    let study = dir.join(format!("{name}.toml"));
    let text = format!(
        "[experiment]\n{experiment}\n[fmu.{inst}]\npath = \"{}\"\n{tables}\n[output]\ndir = \"{name}\"\n",
        fmu.display()
    );
    std::fs::write(&study, text).unwrap();
    study
}

//! What the CLI tests share: running `pinstudy`, the packed FMUs, and small studies of the
//! closed loop (sweep-pins-pulse-rate.toml's) to run. The FMUs come from `cargo xtask pack`
//! (target/fmu, or the folder FMU_DIR names).
#![allow(dead_code)] // each test file uses a part

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `pinstudy ARGS`, its output whatever its status.
pub fn pinstudy(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_pinstudy"));
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

/// `pinstudy ARGS`, which must succeed: its stdout.
pub fn ok(args: &[&dyn AsRef<std::ffi::OsStr>]) -> String {
    let o = pinstudy(args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn fmu_dir() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let dir = std::env::var_os("FMU_DIR").map_or_else(|| root.join("target/fmu"), PathBuf::from);
    assert!(
        dir.join("rotor.fmu").exists(),
        "no rotor.fmu in {}: run `cargo xtask pack` first",
        dir.display()
    );
    dir
}

/// sweep-pins-pulse-rate.toml's closed loop without its sweep, run up for `stop` seconds, its
/// FMUs found in [`fmu_dir`].
pub fn closed_loop(stop: f64) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("sweep-pins-pulse-rate.toml")).unwrap();
    let start = text.find("[experiment]").expect("an [experiment]");
    let end = text.find("[sweep]").expect("a [sweep]");
    let body = text[start..end]
        .replace("stop = 8.0", &format!("stop = {stop:?}"))
        .replace("\"../target/fmu/", &format!("\"{}/", fmu_dir().display()));
    assert!(body.contains(&format!("stop = {stop:?}")), "sweep-pins-pulse-rate.toml changed shape");
    body
}

/// A 3 s run-up of the closed loop, `samples` runs per point from uniform rotor.theta0, at the
/// named points `(name, pulse rate)`. The header comment names a point "stick-pins" that the
/// study does not have.
pub fn ensemble_study(dir: &Path, name: &str, samples: usize, seed: u64, points: &[(&str, f64)]) -> PathBuf {
    let mut s = format!("# Points: elastic-pins and stick-pins.\n{}", closed_loop(3.0));
    s += &format!("[sweep]\nmode = \"monte-carlo\"\nsamples = {samples}\nseed = {seed}\n");
    s += "[sweep.random]\n\"rotor.theta0\" = { uniform = [0.0, 6.283185307179586] }\n";
    s += &named_points(points);
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, s).unwrap();
    path
}

/// `[[sweep.case]]` tables of the points `(name, pulse rate)`.
pub fn named_points(points: &[(&str, f64)]) -> String {
    let mut s = String::new();
    for (p, rate) in points {
        s += &format!("[[sweep.case]]\nname = \"{p}\"\nvalues = {{ \"pins.pulse_rate\" = {rate:?}, \"pins.start_rate\" = {rate:?} }}\n");
    }
    s
}

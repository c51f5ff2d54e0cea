//! Project chores: `cargo xtask pack` builds the FMU cdylibs in release mode and writes
//! `target/fmu/<name>.fmu` (FMI 2.0) and `target/fmu/fmi3/<name>.fmu` (FMI 3.0, the same binary); `cargo xtask flagship` also runs the flagship study and its plots.
#![forbid(unsafe_code)]

use std::path::{Path, PathBuf};
use std::process::{exit, Command};

/// (cargo package, its packing binary, model identifier). The packing binary links the FMU
/// crate's own rlib, so the XML comes from the very table the `.so` was built from.
const FMUS: &[(&str, &str, &str)] = &[
    ("fmu-dahlquist", "dahlquist-fmu", "dahlquist"),
    ("fmu-oscillator", "oscillator-fmu", "oscillator"),
    ("fmu-rotor", "rotor-fmu", "rotor"),
    ("fmu-pins", "pins-fmu", "pins"),
    ("fmu-controller", "controller-fmu", "controller"),
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace").to_path_buf()
}

fn run(cmd: &mut Command) -> Result<(), String> {
    let status = cmd.status().map_err(|e| format!("{cmd:?}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{cmd:?} failed with {status}"))
    }
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root().join("target"))
}

fn pack() -> Result<(), String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut build = Command::new(cargo);
    build.current_dir(root()).args(["build", "--release", "--quiet"]);
    for (pkg, _, _) in FMUS {
        build.args(["-p", pkg]);
    }
    run(&mut build)?;
    let release = target_dir().join("release");
    let out = target_dir().join("fmu");
    for (pkg, bin, id) in FMUS {
        let so = release.join(format!("lib{}.so", pkg.replace('-', "_")));
        let fmu = out.join(format!("{id}.fmu"));
        run(Command::new(release.join(bin)).arg("pack").arg(&so).arg(&fmu))?;
        println!("{}", fmu.display());
        let fmu3 = out.join("fmi3").join(format!("{id}.fmu"));
        run(Command::new(release.join(bin)).args(["--fmi", "3.0", "pack"]).arg(&so).arg(&fmu3))?;
        println!("{}", fmu3.display());
    }
    Ok(())
}

/// Pack the FMUs, then run the flagship's two single runs (trajectories and plots) and its
/// ensemble (probabilities over 100 starts per contact model) with the master and pinstudy.
fn flagship() -> Result<(), String> {
    pack()?;
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    run(Command::new(cargo).current_dir(root()).args(["build", "--release", "--quiet", "-p", "studies"]))?;
    for name in ["flagship.toml", "flagship-ensemble.toml"] {
        // --force: the flagship's folders are the command's own; a rerun after an upgrade
        // (other FMUs) replaces them instead of stopping.
        run(Command::new(target_dir().join("release").join("pinstudy"))
            .current_dir(root())
            .args(["run", "--jobs", "2", "--force"])
            .arg(root().join("studies").join(name)))?;
    }
    Ok(())
}

fn main() {
    let result = match std::env::args().nth(1).as_deref() {
        Some("pack") => pack(),
        Some("flagship") => flagship(),
        _ => Err("usage: cargo xtask pack | flagship".into()),
    };
    if let Err(e) = result {
        eprintln!("xtask: {e}");
        exit(1);
    }
}

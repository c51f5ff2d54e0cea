//! Time-varying inputs in study files (issue 16, item 2): `[fmu.NAME.inputs]` with constant,
//! step, ramp, pulse, table (linear, hold) and CSV signals, on any input of any instance, with
//! the signal code `cosim test` and `cosim run-single --input` share. The Dahlquist FMU
//! (dx/dt = -k x + u, stepped exactly) gives the oracle: with u held over each step,
//! x_{n+1} = x_n e^{-k h} + (u_n / k)(1 - e^{-k h}).

mod common;

use common::packed;

use master::study::Study;
use std::path::{Path, PathBuf};
use std::process::Command;

fn rows(csv: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let t = std::fs::read_to_string(csv).unwrap();
    let mut lines = t.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    (header, lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect())
}

/// Runs `inputs` (the body of `[fmu.d.inputs]`) on the Dahlquist FMU (k = 2, x0 = 1) for 1 s at
/// 0.01 s; returns the rows (time, d.u, d.x) or the error.
fn run(dir: &Path, inputs: &str) -> Result<Vec<Vec<f64>>, String> {
    let fmu = packed("dahlquist").unwrap();
    let file = dir.join("s.toml");
    std::fs::write(
        &file,
        format!(
            "[experiment]\nstop = 1.0\nstep = 0.01\n[fmu.d]\npath = \"{}\"\n[fmu.d.parameters]\nk = 2.0\n\
             [fmu.d.inputs]\n{inputs}\n[record]\nvariables = [\"d.u\", \"d.x\"]\n",
            fmu.display()
        ),
    )
    .unwrap();
    let s = Study::load(&file).map_err(|e| e.to_string())?;
    let spec = s.spec(&s.model_descriptions().unwrap(), &[]).map_err(|e| e.to_string())?;
    let csv = dir.join("out.csv");
    let r = master::system::simulate(&spec, &Default::default(), Some(&csv), &mut |_| {}).unwrap();
    assert!(r.status.is_ok(), "{:?}", r.status);
    Ok(rows(&csv).1)
}

/// The rows hold u = signal(t) at every point, and x follows the exact recursion.
fn check(rows: &[Vec<f64>], signal: impl Fn(f64) -> f64) {
    let (k, h) = (2.0f64, 0.01f64);
    let mut x = 1.0f64;
    for (n, r) in rows.iter().enumerate() {
        let t = n as f64 * h;
        assert!((r[0] - t).abs() < 1e-12, "row {n}: {r:?}");
        assert_eq!(r[1], signal(t), "u at t = {t}");
        assert!((r[2] - x).abs() < 1e-12, "x at t = {t}: {} vs {x}", r[2]);
        let u = signal(t);
        x = x * (-k * h).exp() + u / k * (1.0 - (-k * h).exp());
    }
    assert_eq!(rows.len(), 101);
}

#[test]
fn every_kind_of_signal_drives_an_input() {
    if packed("dahlquist").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    check(&run(d.path(), "u = 0.5").unwrap(), |_| 0.5);
    check(&run(d.path(), "u = { step = 0.3, before = 1.0, after = -2.0 }").unwrap(), |t| {
        if t < 0.3 {
            1.0
        } else {
            -2.0
        }
    });
    check(&run(d.path(), "u = { ramp = 0.2, slope = 3.0, offset = 1.0, until = 0.6 }").unwrap(), |t| {
        1.0 + 3.0 * (t.min(0.6) - 0.2).max(0.0)
    });
    // A bump: 100 for 0.05 s from t = 0.3 (a pulse as E3's hammer blow), repeated every 0.5 s.
    check(
        &run(d.path(), "u = { pulse = 0.3, width = 0.05, amplitude = 100.0, period = 0.5 }").unwrap(),
        |t| {
            let s = t - 0.3;
            if s >= 0.0 && s - (s / 0.5).floor() * 0.5 < 0.05 {
                100.0
            } else {
                0.0
            }
        },
    );
    let lin = |t: f64| if t <= 0.5 { 4.0 * t } else { 2.0 - 2.0 * (t - 0.5).min(0.5) * 2.0 };
    check(&run(d.path(), "u = { table = [[0, 0], [0.5, 2], [1, 0]] }").unwrap(), lin);
    check(
        &run(d.path(), "u = { table = [[0, 0], [0.5, 2], [1, 0]], interpolation = \"hold\" }").unwrap(),
        |t| {
            if t < 0.5 {
                0.0
            } else if t < 1.0 {
                2.0
            } else {
                0.0
            }
        },
    );
}

#[test]
fn a_csv_file_drives_an_input() {
    if packed("dahlquist").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("u.csv"), "time,load,other\n0,1,9\n0.25,3,9\n0.75,-1,9\n").unwrap();
    let hold = |t: f64| {
        if t < 0.25 {
            1.0
        } else if t < 0.75 {
            3.0
        } else {
            -1.0
        }
    };
    let got = run(d.path(), "u = { csv = \"u.csv\", column = \"load\", interpolation = \"hold\" }").unwrap();
    check(&got, hold);
    // Linear between the rows; the second column when none is named.
    let got = run(d.path(), "u = { csv = \"u.csv\" }").unwrap();
    assert_eq!(got[10][1], 1.0 + 2.0 * 0.1 / 0.25, "t = 0.1");
    assert_eq!(got[50][1], 1.0, "t = 0.5, halfway from 3 to -1");
    let e = run(d.path(), "u = { csv = \"missing.csv\" }").unwrap_err();
    assert!(e.contains("s.toml:9:5: input `d.u`: cannot read") && e.contains("missing.csv"), "{e}");
}

#[test]
fn integer_and_boolean_inputs_take_levels() {
    if packed("dahlquist").is_none() {
        return;
    }
    let d = tempfile::tempdir().unwrap();
    // frozen from t = 0.5: x holds its value from there on.
    let got = run(d.path(), "u = 0\nfrozen = { step = 0.5, after = true }").unwrap();
    assert_eq!(got[50][2], got[100][2]);
    assert!((got[50][2] - (-1.0f64).exp()).abs() < 1e-12);
    let e = run(d.path(), "frozen = { ramp = 0.5, slope = 1 }").unwrap_err();
    assert!(
        e.contains("input `d.frozen`: `frozen` is a Boolean input: a ramp or an interpolated table"),
        "{e}"
    );
    assert!(e.contains("interpolation = \\\"hold\\\"") || e.contains("interpolation = \"hold\""), "{e}");
}

#[test]
fn a_signal_goes_to_an_input_nothing_else_feeds() {
    let (Some(dq), Some(_)) = (packed("dahlquist"), packed("rotor")) else { return };
    let d = tempfile::tempdir().unwrap();
    let e = run(d.path(), "k = 1.0").unwrap_err();
    assert!(e.contains("`d.k` is not an input (causality parameter"), "{e}");
    let e = run(d.path(), "uu = 1.0").unwrap_err();
    assert!(e.contains("has no variable `uu` (did you mean `u`?)"), "{e}");
    let e = run(d.path(), "u = \"high\"").unwrap_err();
    assert!(e.contains("an input signal is a number"), "{e}");
    // Connected, or also given a value: refused, naming both.
    let file = d.path().join("two.toml");
    let study = |extra: &str| {
        format!(
            "[experiment]\nstop = 0.1\nstep = 0.01\n[fmu.a]\npath = \"{0}\"\n[fmu.b]\npath = \"{0}\"\n{extra}",
            dq.display()
        )
    };
    for (extra, want) in [
        (
            "[fmu.b.inputs]\nu = 1.0\n[connections]\n\"a.x\" = \"b.u\"\n",
            "is fed by the connection from `a.x`",
        ),
        (
            "[fmu.b.parameters]\nu = 2.0\n[fmu.b.inputs]\nu = 1.0\n",
            "follows a signal here and is also given a value",
        ),
    ] {
        std::fs::write(&file, study(extra)).unwrap();
        let s = Study::load(&file).unwrap();
        let e = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap_err().to_string();
        assert!(e.contains(want), "{e}");
    }
    // A signal-driven input is not "kept at its start value".
    std::fs::write(&file, study("[fmu.a.inputs]\nu = 1.0\nfrozen = false\n[fmu.b.inputs]\nu = 2.0\n"))
        .unwrap();
    let s = Study::load(&file).unwrap();
    let spec = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap();
    let w: Vec<&String> = spec.warnings.iter().filter(|w| w.contains("neither connected")).collect();
    assert!(
        w.len() == 1
            && w[0].ends_with(
                "1 input neither connected nor given a value keeps their start value: b: frozen = false"
            ),
        "{w:?}"
    );
}

/// E3's bump is a 1 ms force pulse on load.fx at the start (a hammer blow), no longer an
/// initial velocity.
#[test]
fn e3_bumps_the_disc_with_a_load_pulse() {
    if packed("rotor").is_none() {
        return;
    }
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../studies/e3-rig-impulse-at-50hz.toml");
    let s = Study::load(&file).unwrap();
    let spec = s.spec(&s.model_descriptions().unwrap(), &[]).unwrap();
    let (r, sig) = &spec.signals[0];
    assert_eq!(spec.full_name(*r), "rotor.load.fx");
    assert_eq!(
        sig,
        &master::signal::Signal::Pulse {
            start: 0.0,
            width: 1e-3,
            amplitude: 1476.0,
            offset: 0.0,
            period: None
        }
    );
    assert!(!std::fs::read_to_string(&file).unwrap().contains("\nvx0"), "the initial velocity is gone");
}

#[test]
fn cosim_test_and_run_single_take_the_same_signals() {
    let Some(fmu) = packed("dahlquist") else { return };
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("u.csv"), "0,0\n0.5,1\n").unwrap();
    std::fs::write(
        d.path().join("cases.toml"),
        r#"[[case]]
step = 0.01
parameters = { k = 2.0 }
inputs = { u = { pulse = 0.2, width = 0.1, amplitude = 10.0 } }
[[case.expect]]
variable = "u"
time = 0.2
until = 0.29
value = 10.0
[[case.expect]]
variable = "u"
time = 0.3
value = 0.0
[[case]]
step = 0.01
inputs = { u = { csv = "u.csv", interpolation = "hold" } }
[[case.expect]]
variable = "u"
time = 0.5
until = 1.0
value = 1.0
"#,
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_cosim"))
        .arg("test")
        .arg(&fmu)
        .arg(d.path().join("cases.toml"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", String::from_utf8_lossy(&out.stderr));

    let out = Command::new(env!("CARGO_BIN_EXE_cosim"))
        .args(["run-single"])
        .arg(&fmu)
        .args([
            "--stop",
            "1",
            "--step",
            "0.01",
            "--record",
            "u",
            "--input",
            "u={ pulse = 0.2, width = 0.1, amplitude = 10.0 }",
            "--out",
        ])
        .arg(d.path().join("single"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (_, data) = rows(&d.path().join("single/results.csv"));
    let on: Vec<usize> = (0..data.len()).filter(|&n| data[n][1] == 10.0).collect();
    assert_eq!(on, (20..30).collect::<Vec<_>>());
}

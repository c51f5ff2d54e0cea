//! Diagnostics (issue 14, item 4): where the integrator's work goes, per phase, in the three
//! plant-speed cases. Not an oracle: `#[ignore]`d, run on demand and read.
//!
//! `cargo test --release -p models --test rotor_profile -- --ignored --nocapture`
//! PROFILE_CASE = pins | nopins | nopins_stick (friction.law 1) | flagship (default: all), PROFILE_STOP = horizon in s (20).
//!
//! Each 1 ms communication interval is put in one phase by what the integrator did in it:
//! "free DOPRI5" (explicit throughout, no event), "free RODAS5" (implicit, no contact at either
//! end, no event: the hold after a contact), "pin impact" / "wall onset" (an event on a pin / the
//! wall in the interval), "wall rolling" (wall contact at both ends, no event).

use models::rotor::{FrictionLaw, Method, Rotor, RotorInputs, RotorParams, SolverStats};

mod common {
    pub mod flagship;
}

use common::flagship::{member, runup_case, Loop, TORQUE};

#[derive(Default, Clone, Copy)]
struct Acc {
    intervals: u64,
    rhs: u64,
    jac: u64,
    acc: u64,
    rej: u64,
    stiff: u64,
    events: u64,
}

const PHASES: [&str; 5] =
    ["free DOPRI5", "free RODAS5", "pin impact", "wall onset/release/grip", "wall rolling"];

fn classify(
    before: &SolverStats,
    after: &SolverStats,
    m0: Method,
    m1: Method,
    w0: bool,
    w1: bool,
    pin_ev: bool,
) -> usize {
    let ev = after.events - before.events;
    if ev > 0 && pin_ev {
        2
    } else if ev > 0 {
        3
    } else if w0 && w1 {
        4
    } else if m0 == Method::Explicit && m1 == Method::Explicit {
        0
    } else {
        1
    }
}

fn add(a: &mut Acc, b: &SolverStats, c: &SolverStats) {
    a.intervals += 1;
    a.rhs += c.rhs_evals - b.rhs_evals;
    a.jac += c.jacobians - b.jacobians;
    a.acc += c.accepted - b.accepted;
    a.rej += c.rejected - b.rejected;
    a.stiff += c.stiff_steps - b.stiff_steps;
    a.events += c.events - b.events;
}

fn report(name: &str, acc: &[Acc; 5], total: &SolverStats) {
    eprintln!("{name}: {total:?}");
    eprintln!(
        "  {:<20} {:>9} {:>10} {:>9} {:>9} {:>8} {:>7} {:>8} {:>8}",
        "phase", "1ms ints", "RHS", "jac", "accepted", "rejected", "events", "steps/ms", "RHS %"
    );
    for (p, a) in PHASES.iter().zip(acc) {
        if a.intervals == 0 {
            continue;
        }
        eprintln!(
            "  {:<20} {:>9} {:>10} {:>9} {:>9} {:>8} {:>7} {:>8.1} {:>7.1}%",
            p,
            a.intervals,
            a.rhs,
            a.jac,
            a.acc,
            a.rej,
            a.events,
            a.acc as f64 / a.intervals as f64,
            100.0 * a.rhs as f64 / total.rhs_evals as f64
        );
    }
}

fn stop() -> usize {
    let s: f64 = std::env::var("PROFILE_STOP").ok().and_then(|v| v.parse().ok()).unwrap_or(20.0);
    (s * 1000.0).round() as usize
}

fn want(case: &str) -> bool {
    std::env::var("PROFILE_CASE").map_or(true, |c| c == case)
}

fn runup(pins: bool, friction_law: FrictionLaw) {
    let (mut r, u) = runup_case(pins, RotorParams { friction_law, ..RotorParams::default() });
    let mut acc = [Acc::default(); 5];
    let mut o0 = r.outputs(&u);
    for k in 1..=stop() {
        let (s0, m0) = (r.stats(), r.method());
        let o1 = r.step(k as f64 * 1e-3, &u).expect("run-up");
        let ph = classify(
            &s0,
            &r.stats(),
            m0,
            r.method(),
            o0.wall_contact,
            o1.wall_contact,
            o1.impacts_pins > o0.impacts_pins || o1.pin_force_peak.iter().any(|&f| f > 0.0),
        );
        add(&mut acc[ph], &s0, &r.stats());
        o0 = o1;
    }
    let name = if pins { "run-up, 4 pins at 1.1 L_min" } else { "run-up, no pins" };
    report(&format!("{name}, {friction_law:?} friction"), &acc, &r.stats());
}

/// The flagship closed loop of studies/flagship.toml (case active-pins), Gauss-Seidel in the
/// study's order rotor, controller, pins, in process on the models.
fn flagship_run(n: usize) -> (Rotor, [Acc; 5]) {
    flagship_from(n, RotorParams::default())
}

fn flagship_from(n: usize, p: RotorParams) -> (Rotor, [Acc; 5]) {
    let mut rotor = Rotor::new(p).expect("valid");
    let mut others = Loop::default();
    let mut ru = RotorInputs { torque: TORQUE, ..Default::default() };
    let wall_log = std::env::var_os("PROFILE_WALL").is_some();
    let mut acc = [Acc::default(); 5];
    let mut o0 = rotor.outputs(&ru);
    for k in 1..=n {
        let t = k as f64 * 1e-3;
        let (s0, m0) = (rotor.stats(), rotor.method());
        let o1 = rotor.step(t, &ru).expect("rotor");
        let pin_ev = o1.impacts_pins > o0.impacts_pins || o1.pin_force_peak.iter().any(|&f| f > 0.0);
        let ph = classify(&s0, &rotor.stats(), m0, rotor.method(), o0.wall_contact, o1.wall_contact, pin_ev);
        add(&mut acc[ph], &s0, &rotor.stats());
        if wall_log && o1.impacts_wall > o0.impacts_wall {
            eprintln!(
                "wall onset(s) in ({:.3}, {t:.3}] s: {} -> {}, r_max {:.6} mm, pins {:?} mm",
                t - 1e-3,
                o0.impacts_wall,
                o1.impacts_wall,
                o1.r_max * 1e3,
                ru.protrusion[0] * 1e3
            );
        }
        others.step(t, &o1, &mut ru);
        o0 = o1;
    }
    (rotor, acc)
}

#[test]
#[ignore]
fn profile_phases() {
    if want("pins") {
        runup(true, FrictionLaw::Regularised);
    }
    if want("nopins") {
        runup(false, FrictionLaw::Regularised);
    }
    if want("nopins_stick") {
        runup(false, FrictionLaw::Stick);
    }
    if want("flagship") {
        let (r, acc) = flagship_run(stop());
        let o = r.outputs(&RotorInputs::default());
        report("flagship active-pins (closed loop)", &acc, &r.stats());
        eprintln!("  pin impacts {}, wall impacts {}, omega {:.4}", o.impacts_pins, o.impacts_wall, o.omega);
    }
}

/// Runs `n` variants (`PROFILE_N`, 8) of a chaotic case, `run(k)` returning the rotor at its end
/// and the inputs to read its outputs with, and prints each variant's work and the mean.
fn ensemble(mut run: impl FnMut(usize) -> (Rotor, RotorInputs)) {
    let n: usize = std::env::var("PROFILE_N").ok().and_then(|v| v.parse().ok()).unwrap_or(8);
    let (mut rhs, mut imp, mut secs) = (0u64, 0u64, 0.0);
    for k in 0..n {
        let t0 = std::time::Instant::now();
        let (r, u) = run(k);
        let dt = t0.elapsed().as_secs_f64();
        let (o, st) = (r.outputs(&u), r.stats());
        eprintln!(
            "variant {k}: pin impacts {:4}, wall impacts {:4}, RHS {:7}, accepted {:6}, rejected {:5}, omega {:.3}, {:.1} ms",
            o.impacts_pins, o.impacts_wall, st.rhs_evals, st.accepted, st.rejected, o.omega, dt * 1e3
        );
        rhs += st.rhs_evals;
        imp += o.impacts_pins + o.impacts_wall;
        secs += dt;
    }
    eprintln!(
        "mean: RHS {:.0}, impacts {:.1}, {:.1} ms",
        rhs as f64 / n as f64,
        imp as f64 / n as f64,
        secs * 1e3 / n as f64
    );
}

/// The flagship's impact sequence is chaotic: a change at rounding level changes the number of
/// impacts (and with them the work) by tens of percent. An ensemble of runs started k 3e-8 m
/// apart ([`member`]) shows the spread and gives the mean work.
#[test]
#[ignore]
fn profile_flagship_ensemble() {
    ensemble(|k| (flagship_from(stop(), member(RotorParams::default(), k)).0, RotorInputs::default()));
}

/// The S11 run-up is as chaotic: the same ensemble of starts, for the mean work
/// per run. PROFILE_PINS=0: the run-up without pins.
#[test]
#[ignore]
fn profile_runup_ensemble() {
    let pins = std::env::var("PROFILE_PINS").map_or(true, |v| v != "0");
    ensemble(|k| {
        let (mut r, u) = runup_case(pins, member(RotorParams::default(), k));
        for i in 1..=stop() {
            r.advance(i as f64 * 1e-3, &u).expect("run-up");
        }
        (r, u)
    });
}

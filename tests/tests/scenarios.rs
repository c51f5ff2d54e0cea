//! The seed's simulations S1-S11 (docs/model.md, scenarios), each run from its study file in `studies/`
//! through the master and the packed `rotor.fmu`, each asserting the scenario's assertion.
//! Needs `cargo xtask pack` first (scripts/test.sh does it).

use studies::metrics::{whirl, Layout, Metrics, Options, Setup};
use studies::table::Table;
use system_tests::{col, run_study_file as run};

const R_D: f64 = 0.050;
const R0: f64 = 0.005;

fn metrics(t: &Table, pins: bool) -> Metrics {
    let setup = if pins { Setup::appendix_a() } else { Setup::appendix_a().without_pins() };
    Metrics::compute(t, &Layout::default(), &setup, &Options::default()).unwrap()
}

fn last(t: &Table, name: &str) -> f64 {
    *col(t, name).last().unwrap()
}

fn max(t: &Table, name: &str) -> f64 {
    col(t, name).iter().cloned().fold(f64::NEG_INFINITY, f64::max)
}

fn omega_n() -> f64 {
    Setup::appendix_a().omega_n
}

#[test]
fn s1_shaftless_disc_hits_and_conserves_without_friction() {
    let runs = run("s01-shaftless-no-spin.toml");
    let (_, friction) = &runs[0];
    assert!(last(friction, "rotor.impacts.wall") >= 2.0, "a series of hits");
    let (_, ideal) = &runs[1];
    assert!(last(ideal, "rotor.impacts.wall") >= 2.0);
    // O6: mu = 0, no damping: E and L_O constant (tolerances of docs/model.md, oracles)
    let e = col(ideal, "rotor.energy");
    let l = col(ideal, "rotor.angular_momentum");
    let drift = |v: &[f64]| v.iter().map(|x| (x / v[0] - 1.0).abs()).fold(0.0, f64::max);
    assert!(drift(e) < 1e-8, "energy drift {}", drift(e));
    assert!(drift(l) < 1e-10, "angular momentum drift {}", drift(l));
}

/// Mean of (whirl rate / spin) over the samples in wall contact in [t0, t1]: the rolling
/// kinematics -(R_d - delta)/(r0 + delta), free of the chords a chattering disc flies between impacts.
fn contact_whirl_ratio(t: &Table, t0: f64, t1: f64) -> f64 {
    let (x, y, vx, vy) = (col(t, "rotor.x"), col(t, "rotor.y"), col(t, "rotor.vx"), col(t, "rotor.vy"));
    let (omega, contact) = (col(t, "rotor.omega"), col(t, "rotor.wall.contact"));
    let ratios: Vec<f64> = (0..x.len())
        .filter(|&k| t.time()[k] >= t0 && t.time()[k] <= t1 && contact[k] > 0.0)
        .map(|k| (x[k] * vy[k] - y[k] * vx[k]) / (x[k] * x[k] + y[k] * y[k]) / omega[k])
        .collect();
    assert!(ratios.len() >= 10, "too few contact samples: {}", ratios.len());
    ratios.iter().sum::<f64>() / ratios.len() as f64
}

#[test]
fn s2_spinning_shaftless_disc_falls_into_backward_rolling_whirl() {
    for (name, t) in run("s02-shaftless-spin.toml") {
        let w = whirl(&t, &Layout::default(), 2.0, 3.0).unwrap().expect("a whirl");
        assert!(w.ratio.expect("spinning") < 0.0, "{name}: backward whirl");
        // rolling on the wall: whirl/spin = -(R_d - delta)/(r0 + delta) ~ -R_d/r0 = -10 (O7)
        let rolling = contact_whirl_ratio(&t, 2.0, 3.0);
        assert!((rolling / (-R_D / R0) - 1.0).abs() < 0.02, "{name}: in-contact whirl/spin = {rolling}");
    }
}

#[test]
fn s3_and_s5_free_spin_away_from_resonance_never_hit() {
    for file in ["s03-free-spin-1hz.toml", "s05-free-spin-4hz.toml"] {
        let (_, t) = &run(file)[0];
        let m = metrics(t, false);
        assert_eq!(m.wall_contacts, 0, "{file}");
        assert!(m.max_radius < R0, "{file}: max r = {}", m.max_radius);
    }
}

#[test]
fn s4_free_spin_near_resonance_hits_and_reverses_its_whirl() {
    let (_, t) = &run("s04-free-spin-2hz.toml")[0];
    let m = metrics(t, false);
    assert!(m.wall_contacts >= 1);
    let first_hit = m.first_wall_contact_at.unwrap();
    let before = whirl(t, &Layout::default(), 0.0, first_hit).unwrap().unwrap();
    let after = whirl(t, &Layout::default(), first_hit + 1.0, 10.0).unwrap().unwrap();
    assert!(before.rate > 0.0, "forward whirl before the hit: {}", before.rate);
    assert!(after.rate < 0.0, "backward whirl after the hit: {}", after.rate);
}

#[test]
fn s6_minimum_torque_run_up_without_pins_ends_in_backward_whirl() {
    for (name, t) in run("s06-minimum-torque-run-up.toml") {
        let m = metrics(&t, false);
        // Captured below omega_n until the rub takes over. Once it rolls on the wall the spin is
        // tied to a whirl of -10 Omega, far from the resonance, and the drive spins it past omega_n
        // (at about 18 s here, and in the flagship's no-pin run).
        let onset = m.full_rub_onset.expect("the disc ends in full annular rub");
        let omega = col(&t, "rotor.omega");
        let before = t.time().iter().zip(omega).filter(|(tk, _)| **tk < onset).map(|(_, w)| *w);
        assert!(
            before.fold(f64::NEG_INFINITY, f64::max) < omega_n(),
            "{name}: exceeded omega_n before the rub"
        );
        assert!(m.wall_contacts >= 1, "{name}");
        assert_eq!(m.backward_whirl, Some(true), "{name}: whirl/spin = {:?}", m.whirl_ratio);
    }
}

#[test]
fn s7_energy_only_decreases_and_only_at_impacts() {
    let (_, t) = &run("s07-offset-and-bump.toml")[0];
    let e = col(t, "rotor.energy");
    let contact = col(t, "rotor.wall.contact");
    let hits = col(t, "rotor.impacts.wall");
    assert!(*hits.last().unwrap() >= 1.0);
    let e0 = e[0];
    for k in 1..e.len() {
        assert!(e[k] - e[k - 1] < 1e-8 * e0, "E rose at sample {k}");
        let free = contact[k] == 0.0 && contact[k - 1] == 0.0 && hits[k] == hits[k - 1];
        if free {
            assert!((e[k] - e[k - 1]).abs() < 1e-8 * e0, "E changed without contact at sample {k}");
        }
    }
    assert!(e.last().unwrap() < &(0.99 * e0), "friction dissipates at impacts");
}

#[test]
fn s8_backward_whirl_at_minus_r_d_over_r0() {
    let (_, t) = &run("s08-backward-whirl.toml")[0];
    let rolling = contact_whirl_ratio(t, 1.5, 2.0);
    assert!((rolling / (-R_D / R0) - 1.0).abs() < 0.02, "in-contact whirl/spin = {rolling}");
    let w = whirl(t, &Layout::default(), 1.5, 2.0).unwrap().unwrap();
    let ratio = w.ratio.unwrap();
    assert!((ratio / (-R_D / R0) - 1.0).abs() < 0.06, "time-mean whirl/spin = {ratio}");
}

#[test]
fn s9_pins_released_at_resonance_keep_the_disc_off_the_wall() {
    let (_, t) = &run("s09-pins-released-at-resonance.toml")[0];
    let m = metrics(t, true);
    assert_eq!(m.wall_contacts, 0);
    assert!(m.pin_impacts.unwrap() >= 1, "it hits the pins");
    assert!(last(t, "rotor.omega") < col(t, "rotor.omega")[0]);
}

#[test]
fn s10_pins_with_minimum_torque_no_wall_and_captured() {
    let (_, t) = &run("s10-pins-minimum-torque.toml")[0];
    let m = metrics(t, true);
    assert_eq!(m.wall_contacts, 0);
    assert!(max(t, "rotor.omega") < 1.3 * omega_n());
}

#[test]
fn s11_pins_with_five_times_minimum_torque_stay_inside_the_free_region() {
    let (_, t) = &run("s11-pins-five-times-minimum-torque.toml")[0];
    let m = metrics(t, true);
    assert_eq!(m.wall_contacts, 0);
    // r_free(45 deg) at 1.1 L_min, docs/model.md, pin geometry
    assert!(m.max_radius < 4.75849e-3, "max r = {}", m.max_radius);
}

//! The seed's experiments E1-E3 (docs/model.md, rig-like parameters) on the rig-like parameters their study files
//! document, through the master and the three packed FMUs.

use std::f64::consts::TAU;
use studies::metrics::{Layout, Metrics, Options, Setup};
use studies::table::Table;
use system_tests::col;

const R0_RIG: f64 = 2.75e-3;
/// Minimum protrusion of 4 equal pins on the rig (docs/model.md, pin geometry).
const L_MIN_RIG_4: f64 = 0.84328e-3;
const F_RES: f64 = 23.0;

/// The single case of a study file.
fn run(file: &str) -> Table {
    system_tests::run_study_file(file).remove(0).1
}

/// Times at which a 0/1 column is on.
fn on_times(t: &Table, name: &str) -> Vec<f64> {
    t.time().iter().zip(col(t, name)).filter(|(_, v)| **v > 0.0).map(|(tk, _)| *tk).collect()
}

#[test]
fn e1_without_pins_the_run_up_ends_in_full_annular_rub() {
    let t = run("e1-rig-run-up-no-pins.toml");
    let m =
        Metrics::compute(&t, &Layout::default(), &Setup::rig().without_pins(), &Options::default()).unwrap();
    assert!(m.wall_contacts >= 1);
    assert!(m.full_rub && m.full_rub_at_end, "full annular rub that persists to the end");
    // rolling on the wall: whirl/spin = -(R_d - delta)/(r0 + delta) ~ -R_d/r0 = -18.2 (O7, rig)
    let ratio = m.whirl_ratio.expect("spinning");
    assert!((ratio / (-0.050 / R0_RIG) - 1.0).abs() < 0.02, "whirl/spin = {ratio}");
    // slow to leave the critical region: the rub holds the drive below 1.2 x 23 Hz
    let w_max = col(&t, "rotor.omega").iter().cloned().fold(0.0, f64::max);
    assert!(w_max < 1.2 * TAU * F_RES, "max speed {} Hz", w_max / TAU);
}

#[test]
fn e2_active_pins_go_in_at_80_percent_of_the_resonance_and_keep_the_wall_free() {
    let t = run("e2-rig-active-pins.toml");
    let time = t.time();
    let cmd = col(&t, "controller.command");
    let k = cmd.iter().position(|c| *c == 1.0).expect("an insert order");
    // the alarm rule: the averaged estimate is within +-20 % of 23 Hz
    let est = col(&t, "controller.omega_est")[k];
    assert!((0.8 * TAU * F_RES..=1.2 * TAU * F_RES).contains(&est), "estimate {} Hz", est / TAU);
    let true_speed = col(&t, "rotor.omega")[k];
    assert!(true_speed >= 0.75 * TAU * F_RES, "true speed at the order {} Hz", true_speed / TAU);
    let inserted = on_times(&t, "pins.inserted");
    let t_in = *inserted.first().expect("the pins get in");
    assert!(
        on_times(&t, "rotor.wall.contact").iter().all(|tc| *tc < t_in),
        "wall contact after the pins are in"
    );
    // the position alarm fires only at r >= 0.9 r0
    let r_est = col(&t, "controller.r_est");
    for (i, p) in col(&t, "controller.alarm.position").iter().enumerate() {
        if *p > 0.0 {
            assert!(r_est[i] >= 0.9 * R0_RIG, "position alarm at r_est = {} at t = {}", r_est[i], time[i]);
        }
    }
}

#[test]
fn e3_after_a_bump_at_50_hz_the_wall_is_touched_only_until_the_pins_are_in() {
    let t = run("e3-rig-impulse-at-50hz.toml");
    let contact = on_times(&t, "rotor.wall.contact");
    assert!(!contact.is_empty(), "the bump reaches the wall first");
    let t_in = *on_times(&t, "pins.inserted").first().expect("the pins get in");
    // 149 steps at 100 pulses/s after the order: about 1.5 s
    assert!(t_in <= 1.7, "pins in at {t_in} s");
    // The bouncing disc back-drives the pins (impacts of ~10 kN against a 1500 N holding
    // force), and the bouncing is chaotic: how many steps each pin loses differs between
    // tolerances. What holds in every run: after the pins are in, the wall is reached only
    // where a pin has been pushed back below L_min (docs/model.md, pin geometry, plus 10 um for the pin's
    // own compliance), and only in rare samples.
    let time = t.time();
    let wall = col(&t, "rotor.wall.contact");
    let prot: Vec<&[f64]> = (1..=4).map(|i| col(&t, &format!("pins.pin[{i}].protrusion"))).collect();
    let (mut touched, mut samples) = (0usize, 0usize);
    for k in (0..time.len()).filter(|&k| time[k] > t_in) {
        samples += 1;
        if wall[k] > 0.0 {
            touched += 1;
            let lowest = prot.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
            assert!(
                lowest < L_MIN_RIG_4 + 10e-6,
                "wall contact at t = {} s with every pin at L_min or more (lowest {lowest} m)",
                time[k]
            );
        }
    }
    assert!(touched * 100 <= samples, "wall contact in {touched} of {samples} samples after the pins are in");
}

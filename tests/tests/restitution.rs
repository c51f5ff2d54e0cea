//! `studies/s11-restitution.toml` (issue 14): S11 with the restitution law at pin e = 0.7, through
//! the master and the packed rotor.fmu. Needs `cargo xtask pack` first.

use system_tests::{col, run_study_file as run};

fn last(t: &studies::table::Table, name: &str) -> f64 {
    *col(t, name).last().unwrap()
}

fn max(v: &[f64]) -> f64 {
    v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn s11_with_restitution_keeps_the_disc_off_the_wall_and_its_accounts_bound_the_samples() {
    let (_, t) = &run("s11-restitution.toml")[0];
    // The S11 assertion: no wall contact, and the disc stays inside the free-region corner
    // r_free(45 deg) = 4.75849 mm of pins at 1.1 L_min (docs/model.md, pin geometry), here on the
    // exact running maximum.
    assert_eq!(last(t, "rotor.impacts.wall"), 0.0);
    assert_eq!(last(t, "rotor.wall.contact_time"), 0.0);
    assert_eq!(last(t, "rotor.wall.first_contact"), -1.0);
    let r_max = last(t, "rotor.r_max");
    assert!(r_max < 4.75849e-3, "r_max = {r_max}");
    // The accounts are maxima and sums over the whole run: never below what the 1 ms samples saw,
    // and never decreasing.
    assert!(r_max >= max(col(t, "rotor.r")), "r_max {r_max} below a sampled r");
    let sampled_force = (1..=4).map(|i| max(col(t, &format!("rotor.pin[{i}].force")))).fold(0.0, f64::max);
    assert!(last(t, "rotor.pin.force_max") >= sampled_force);
    for name in ["rotor.r_max", "rotor.pin.force_max", "rotor.pin.contact_time"] {
        assert!(col(t, name).windows(2).all(|w| w[1] >= w[0]), "{name} decreased");
    }
    // Each impact loses 1 - e^2 of its normal energy: the pins dissipate, and the balance
    // E + D - W = E(0) = 0 holds.
    let (e, d, w) = (last(t, "rotor.energy"), last(t, "rotor.dissipated"), last(t, "rotor.work_in"));
    assert!(d > 0.0 && last(t, "rotor.impacts.pins") > 10.0);
    assert!((e + d - w).abs() < 1e-6 * w, "E + D - W = {}", e + d - w);
    // Pin contact lasts about half a period pi sqrt(m/K_p) = 54.6 us per impact (the law is
    // linear in delta at n = 1): between a third and twice that on average.
    let per_impact = last(t, "rotor.pin.contact_time") / last(t, "rotor.impacts.pins");
    assert!((18e-6..110e-6).contains(&per_impact), "{per_impact} s per pin impact");
}

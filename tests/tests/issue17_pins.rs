//! Issue 17, item 5, through the master and the packed FMUs: E3 with closed-loop pins (a single
//! run with its trajectory, and the ensemble `studies/e3-closed-loop-pins.toml`), and "how fast is
//! fast enough" with a ramped pulse train (`studies/sweep-pins-ramped.toml`). Needs
//! `cargo xtask pack` first.

use master::sweep::StudyOptions;
use std::collections::BTreeMap;
use std::path::Path;
use studies::table::Table;
use system_tests::{col, root};

/// Minimum protrusion of 4 equal pins on the rig (docs/model.md, pin geometry).
const L_MIN_RIG_4: f64 = 0.84328e-3;

/// `studies/e3-rig-impulse-at-50hz.toml` with an encoder per pin, as one run with its trajectory.
fn e3_closed_loop_run() -> Table {
    let text = std::fs::read_to_string(root().join("studies/e3-rig-impulse-at-50hz.toml")).unwrap();
    let fmus = root().join("target/fmu");
    let text = text
        .replace("\"../target/fmu/", &format!("\"{}/", fmus.display()))
        .replace("[fmu.pins.parameters]\n", "[fmu.pins.parameters]\nfeedback = true\n")
        .replace(
            "variables = [\"rotor.x\",",
            "variables = [\"pins.reached_at\", \"pins.pin[1].resteps\", \"rotor.x\",",
        );
    assert!(
        text.contains("feedback = true") && text.contains("\"pins.reached_at\""),
        "the E3 file changed shape"
    );
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("e3-closed-loop-single.toml");
    std::fs::write(&file, text).unwrap();
    let study = master::study::Study::load(&file).unwrap_or_else(|e| panic!("{e}"));
    let opts = StudyOptions { out: Some(dir.path().join("out")), ..Default::default() };
    let outcome = master::sweep::run_study(&study, &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(outcome.failed(), 0);
    Table::from_path(outcome.cases[0].csv.as_ref().unwrap()).unwrap()
}

#[test]
fn e3_with_an_encoder_no_pin_is_left_below_l_min_after_the_bump() {
    let t = e3_closed_loop_run();
    let time = t.time();
    let reached = col(&t, "pins.reached_at");
    // The instant every pin really was at 1.1 L_min: after the re-steps, later than the 149
    // pulses of an undisturbed insertion, within a second of them.
    let t_in = *reached.last().unwrap();
    assert!((1.5..2.5).contains(&t_in), "pins really in at {t_in} s");
    // The rig's screw is self-locking (docs/model.md, 4.1): the bump slips no pin; a pulse is
    // lost only where a pin stalls against the pressed disc, and the encoder issues it again.
    let wall = col(&t, "rotor.wall.contact");
    let prot: Vec<&[f64]> = (1..=4).map(|i| col(&t, &format!("pins.pin[{i}].protrusion"))).collect();
    for k in (0..time.len()).filter(|&k| time[k] > t_in) {
        let lowest = prot.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
        assert!(lowest >= L_MIN_RIG_4, "a pin at {lowest} m < L_min at t = {} s", time[k]);
        assert_eq!(wall[k], 0.0, "wall contact at t = {} s with the pins in", time[k]);
    }
    // The wall is touched before, as in E3 (the bump reaches it first).
    assert!(wall.iter().any(|&w| w > 0.0));
}

/// Run an ensemble study with its metrics (pinstudy's runner); per point, the rows of sweep.csv.
fn ensemble(file: &str) -> BTreeMap<String, Vec<BTreeMap<String, String>>> {
    let out = tempfile::tempdir().unwrap();
    let opts = StudyOptions { jobs: 2, out: Some(out.path().to_path_buf()), ..Default::default() };
    let o = studies::runner::run(&root().join("studies").join(file), &opts, false)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(o.failed, 0, "{file}");
    rows(&out.path().join("sweep.csv"))
}

fn rows(path: &Path) -> BTreeMap<String, Vec<BTreeMap<String, String>>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head = split(lines.next().unwrap());
    let mut by: BTreeMap<String, Vec<BTreeMap<String, String>>> = BTreeMap::new();
    for l in lines {
        let row: BTreeMap<String, String> = head.iter().cloned().zip(split(l)).collect();
        by.entry(row["point"].clone()).or_default().push(row);
    }
    by
}

/// CSV fields, with quoted ones ("open-loop,sample=0").
fn split(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

fn num(r: &BTreeMap<String, String>, k: &str) -> f64 {
    r[k].parse().unwrap_or_else(|_| panic!("{k} = {:?}", r[k]))
}

fn is(r: &BTreeMap<String, String>, k: &str) -> bool {
    r[k] == "true"
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn e3_ensemble_the_encoder_keeps_every_pin_at_its_length() {
    let by = ensemble("e3-closed-loop-pins.toml");
    let (open, closed) = (&by["open-loop"], &by["closed-loop"]);
    assert_eq!((open.len(), closed.len()), (50, 50));
    let lowest = |r: &BTreeMap<String, String>| {
        (1..=4).map(|i| num(r, &format!("final:pins.pin[{i}].protrusion"))).fold(f64::INFINITY, f64::min)
    };
    let resteps = |r: &BTreeMap<String, String>| {
        (1..=4).map(|i| num(r, &format!("final:pins.pin[{i}].resteps"))).sum::<f64>()
    };
    // The rig's screw is self-locking (docs/model.md, 4.1): no impact slips a pin, so with or
    // without an encoder every pin ends at L_min or more; the only lost pulses are stalls
    // against the pressed disc, which only the encoder issues again.
    for r in open {
        assert!(lowest(r) >= L_MIN_RIG_4, "{}: {} m", r["name"], lowest(r));
        assert_eq!(resteps(r), 0.0, "{}", r["name"]);
    }
    let lost = |rs: &[BTreeMap<String, String>]| rs.iter().map(|r| num(r, "metric:lost_steps")).sum::<f64>();
    assert!(lost(open) < 4.0 * open.len() as f64, "{} steps lost in {} runs", lost(open), open.len());
    // Closed loop: every run ends with every pin at L_min or more, every pin got there, the
    // steps lost were issued again, and the wall is never touched after the pins are in.
    for r in closed {
        assert!(lowest(r) >= L_MIN_RIG_4, "{}: {} m", r["name"], lowest(r));
        assert!(num(r, "final:pins.reached_at") > 0.0, "{}", r["name"]);
        assert!(!is(r, "metric:wall_contact_after_pins_in"), "{}", r["name"]);
    }
    assert_eq!(closed.iter().map(resteps).sum::<f64>(), lost(closed));
}

#[test]
fn ramped_pins_are_in_sooner_and_the_wall_is_touched_less_before() {
    let by = ensemble("sweep-pins-ramped.toml");
    let inserted = |p: &str| mean(by[p].iter().filter_map(|r| r["metric:pins_inserted_at"].parse().ok()));
    let before = |p: &str| {
        by[p]
            .iter()
            .filter(|r| {
                let after = r["metric:wall_contact_time_after_pins_in"].parse().unwrap_or(0.0);
                num(r, "metric:wall_contact_time") > after
            })
            .count()
    };
    let points = ["100pps-no-ramp", "ramp-200", "ramp-400", "ramp-800", "ramp-1500"];
    let times: Vec<f64> = points.iter().map(|p| inserted(p)).collect();
    // The order comes at the first speed reading (about 1.52 s): 280 steps take 2.80 s at
    // 100 pulses/s, and less with each faster top rate.
    assert!((times[0] - 4.32).abs() < 0.1, "{times:?}");
    assert!(times.windows(2).all(|w| w[1] < w[0]) && times[4] < 1.9, "{times:?}");
    // Today's pins are in after the first wall contact in every run; the fast ones in fewer.
    assert_eq!(before("100pps-no-ramp"), 50);
    assert!(before("ramp-1500") < 40, "{}", before("ramp-1500"));
    // Past the pull-out rate the open-loop drive loses steps on every insertion and never gets
    // the pins to their length; with the encoder it does.
    let lost = |p: &str| mean(by[p].iter().map(|r| num(r, "metric:lost_steps")));
    assert!(lost("ramp-3000-fast-accel") > 5.0 * lost("ramp-1500-fast-accel"));
    assert!(by["ramp-3000-fast-accel"].iter().all(|r| num(r, "final:pins.reached_at") == -1.0));
    let enc = &by["ramp-3000-fast-accel-encoder"];
    assert!(enc.iter().filter(|r| num(r, "final:pins.reached_at") > 0.0).count() > 25);
}

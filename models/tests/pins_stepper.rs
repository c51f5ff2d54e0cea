//! Acceptance tests of issue 4 on `models::pins`. Expected values come from docs/model.md (pin actuators)
//! (6.25 µm per step, 100 pulses/s, 1.1 L_min = 1.74859 mm) and counting pulse instants by hand.

use models::params::Choice;
use models::pins::{LoadLaw, PinBank, PinInputs, PinMode, PinParams};

mod common {
    pub mod pins;
}

use common::pins::{at, cmd, on_grids, run, Reversal};

/// The defaults under the legacy load law (`load.law` 1): these tests load the pins through
/// `pin[i].force` against the holding force; pins_backdrive.rs tests the impact law.
fn legacy() -> PinParams {
    PinParams { load_law: LoadLaw::PeakForce, ..PinParams::default() }
}

/// 1.25 mm lead / 200 steps per turn.
const STEP: f64 = 1.25e-3 / 200.0;

#[test]
fn defaults_give_the_physics_numbers() {
    let p = legacy();
    assert!((p.step_length() - STEP).abs() < 1e-12 * STEP);
    // ceil(1.74859 / 0.00625) = ceil(279.77) = 280
    assert_eq!(p.insert_steps(), 280);
    assert_eq!(p.max_steps(), 800); // 5 mm / 6.25 µm
                                    // An exact multiple is not rounded up; the rig's 1.1 L_min = 0.92761 mm is 148.4 -> 149.
    let exact = PinParams { insert_length: 1.75e-3, ..p.clone() };
    assert_eq!(exact.insert_steps(), 280);
    let rig = PinParams { insert_length: 0.92761e-3, gap: 2.75e-3, stroke: 2.75e-3, ..p };
    assert_eq!(rig.insert_steps(), 149);
}

#[test]
fn insertion_takes_280_steps_and_2_80_s_as_a_staircase() {
    let mut bank = PinBank::new(legacy()).unwrap();
    let rec = run(&mut bank, std::iter::repeat_n(1000, 3500), |_| cmd(1));
    let mut prev = 0.0;
    for (t_us, o) in &rec {
        // One pulse each 10 ms, the first at 10 ms after the order.
        let expect = ((t_us / 10_000) as i64).min(280);
        for i in 0..4 {
            assert_eq!(o.steps[i], expect, "t = {t_us} us pin {i}");
            assert_eq!(o.drive_steps[i], expect);
            assert!((o.protrusion[i] - expect as f64 * STEP).abs() < 1e-15);
        }
        // Staircase: the protrusion changes only by one whole step of 6.25 µm.
        let d = o.protrusion[0] - prev;
        assert!(d.abs() < 1e-15 || (d - STEP).abs() < 1e-15, "jump {d} at {t_us}");
        prev = o.protrusion[0];
        assert_eq!(o.protrusion[4..], [0.0; 4], "unused pins stay at 0");
        assert_eq!(o.inserted, *t_us >= 2_800_000, "inserted at {t_us}");
        assert_eq!(o.done, *t_us >= 2_800_000, "done at {t_us}");
        assert_eq!(o.moving, *t_us < 2_800_000, "moving at {t_us}");
        assert_eq!(o.lost_steps, [0; 8]);
    }
    assert!((at(&rec, 2_800_000).protrusion[0] - 1.75e-3).abs() < 1e-15);
}

#[test]
fn identical_outputs_whatever_the_communication_step() {
    // Reversal at 1.05 s, insert again at 2.1 s, pin 2 overloaded over [2.45, 2.8) s; every
    // change sits on a multiple of 350 ms, common to all grids.
    let force = 2.0 * legacy().holding_force;
    let scenario = Reversal { reverse: 1_050_000, again: 2_100_000, overload: 2_450_000..2_800_000, force };
    let varying = [3u64, 11, 1, 17, 7, 2, 13, 40, 60, 100, 96].map(|ms| ms * 1000); // sums to 350 ms
    assert_eq!(varying.iter().sum::<u64>(), 350_000);
    let grids: Vec<Vec<u64>> = vec![
        vec![1000; 4200],
        vec![7000; 600],
        vec![50_000; 84],
        varying.iter().copied().cycle().take(12 * varying.len()).collect(),
    ];
    let recs = on_grids(&legacy(), grids, |t| scenario.input(t), (350_000, 12), "");
    // Closed form, by counting 10 ms pulse instants: up 105, down 105, up 35 for everyone, then
    // pin 2 pushed back one step per instant for 35 instants (drive +1: 2 lost each), then up.
    let o = at(&recs[0], 1_050_000);
    assert_eq!(o.steps[0], 105);
    assert_eq!(at(&recs[0], 1_400_000).steps[0], 70);
    assert_eq!(at(&recs[0], 2_100_000).steps[0], 0);
    let o = at(&recs[0], 2_800_000);
    assert_eq!((o.steps[0], o.steps[1], o.drive_steps[1], o.lost_steps[1]), (70, 0, 70, 70));
    let o = at(&recs[0], 4_200_000);
    assert_eq!((o.steps[0], o.steps[1], o.drive_steps[1], o.lost_steps[1]), (210, 140, 210, 70));
    assert_eq!(o.lost_steps[0], 0);
}

#[test]
fn retract_from_full_insertion() {
    let mut bank = PinBank::new(legacy()).unwrap();
    let rec = run(&mut bank, std::iter::repeat_n(10_000, 600), |t| cmd(if t < 3_000_000 { 1 } else { -1 }));
    assert!(at(&rec, 3_000_000).inserted);
    for (t_us, o) in rec.iter().filter(|(t, _)| *t > 3_000_000) {
        let expect = (280 - ((t_us - 3_000_000) / 10_000) as i64).max(0);
        assert_eq!(o.steps[..4], [expect; 4], "t = {t_us}");
        assert!(!o.inserted);
        assert_eq!(o.pins_out, expect == 0);
        assert_eq!(o.done, expect == 0);
    }
    // 280 pulses after 3.0 s: out at 5.80 s.
    assert!(at(&rec, 5_800_000).pins_out && !at(&rec, 5_790_000).pins_out);
}

#[test]
fn reversal_mid_way_and_hold_finishes_the_chain() {
    let mut bank = PinBank::new(legacy()).unwrap();
    let rec = run(&mut bank, std::iter::repeat_n(5000, 600), |t| cmd(if t < 1_000_000 { 1 } else { -1 }));
    assert_eq!(at(&rec, 1_000_000).steps[0], 100);
    assert_eq!(at(&rec, 1_500_000).steps[0], 50);
    assert_eq!(at(&rec, 2_000_000).steps[0], 0);
    assert_eq!(at(&rec, 3_000_000).steps[0], 0);
    assert!(at(&rec, 3_000_000).done);

    // "Hold" (0) is no new order: the insertion started goes on to the end.
    let mut bank = PinBank::new(legacy()).unwrap();
    let rec = run(&mut bank, std::iter::repeat_n(5000, 600), |t| cmd(if t < 1_000_000 { 1 } else { 0 }));
    assert_eq!(at(&rec, 2_000_000).steps[0], 200);
    assert!(at(&rec, 2_800_000).inserted && at(&rec, 2_800_000).done);
    assert_eq!(at(&rec, 3_000_000).steps[0], 280);
}

#[test]
fn length_control_to_per_pin_targets() {
    let p = PinParams { count: 8, mode: PinMode::Length, ..legacy() };
    let mut bank = PinBank::new(p).unwrap();
    // Targets and the steps they round to (6.25 µm per step, clipped to [0, 5 mm] = [0, 800]):
    let targets = [1e-3, 2e-3, -1e-3, 1e-2, 3.1e-6, 3.2e-6, 0.5e-3, 4.99e-3];
    let steps = [160, 320, 0, 800, 0, 1, 80, 798]; // 4.99/0.00625 = 798.4
    let later = 0.25e-3; // pin 1 is sent back to 40 steps at 8 s
    let rec = run(&mut bank, std::iter::repeat_n(20_000, 500), |t| {
        let mut u = PinInputs { command: 0, target: targets, ..PinInputs::default() };
        if t >= 8_000_000 {
            u.target[0] = later;
        }
        u
    });
    let o = at(&rec, 1_000_000);
    assert_eq!(o.steps, steps.map(|s| s.min(100)), "at 1 s");
    let o = at(&rec, 8_000_000);
    assert_eq!(o.steps, steps);
    assert!(!o.moving && o.done && !o.inserted);
    let o = at(&rec, 8_600_000);
    assert_eq!(o.steps[0], 160 - 60);
    assert_eq!(at(&rec, 10_000_000).steps[0], 40);
    assert!((at(&rec, 10_000_000).protrusion[3] - 5e-3).abs() < 1e-15);
}

#[test]
fn lost_steps_above_holding_force_none_at_or_below() {
    let p = legacy();
    let hf = p.holding_force;
    let mut bank = PinBank::new(p).unwrap();
    // Insert fully, then load the pins with 1.01, 1.0 and 0.99 holding force and 0 over (3.0, 3.5].
    let rec = run(&mut bank, std::iter::repeat_n(10_000, 400), |t| {
        let mut u = cmd(1);
        if (3_000_000..3_500_000).contains(&t) {
            u.force = [1.01 * hf, hf, 0.99 * hf, 0.0, 0.0, 0.0, 0.0, 0.0];
        }
        u
    });
    let o = at(&rec, 3_500_000);
    // 50 pulse instants of overload while holding: one step back each.
    assert_eq!(o.steps[..4], [230, 280, 280, 280]);
    assert_eq!(o.lost_steps[..4], [50, 0, 0, 0]);
    assert_eq!(o.drive_steps[..4], [280; 4]);
    assert!(o.inserted, "the open-loop drive does not know");
    assert!((o.protrusion[0] - 230.0 * STEP).abs() < 1e-15);
    assert_eq!(at(&rec, 4_000_000), o, "nothing changes once the load is gone");

    // Retracting: the drive needs 2.8 s, the pushed-back pin reaches the stop at 0 after 2.3 s and
    // stalls there; nothing more is lost and the pin is back at zero with its drive.
    let rec = run(&mut bank, std::iter::repeat_n(10_000, 300), |_| cmd(-1));
    let o = at(&rec, 6_800_000);
    assert_eq!(at(&rec, 6_300_000).steps[..2], [0, 50]);
    assert_eq!((o.steps[0], o.drive_steps[0], o.lost_steps[0]), (0, 0, 50));
    assert!(o.pins_out);

    // Overload while inserting from zero: the pin cannot leave its stop, every drive step is lost.
    let mut bank = PinBank::new(legacy()).unwrap();
    let rec = run(&mut bank, std::iter::repeat_n(7000, 143), |_| {
        let mut u = cmd(1);
        u.force[2] = 2.0 * hf;
        u
    });
    let o = &rec.last().unwrap().1; // 1.001 s: 100 pulse instants
    assert_eq!((o.steps[2], o.drive_steps[2], o.lost_steps[2]), (0, 100, 100));
    assert_eq!(o.steps[0], 100);
}

#[test]
fn start_time_offset_and_snapshot() {
    let mut bank = PinBank::new(legacy()).unwrap();
    bank.set_time(10.0);
    let rec = run(&mut bank, std::iter::repeat_n(10_000, 150), |_| cmd(1));
    assert_eq!(at(&rec, 11_000_000).steps[0], 100);
    // A clone is an exact snapshot: both copies go on identically.
    let mut copy = bank.clone();
    bank.advance(12.8, &cmd(1)).unwrap();
    copy.advance(12.8, &cmd(1)).unwrap();
    assert_eq!(bank, copy);
    assert!(bank.outputs().inserted);
}

#[test]
fn bad_values_are_refused_with_their_names() {
    let name = |p: PinParams| PinBank::new(p).unwrap_err().name;
    let d = legacy;
    assert_eq!(name(PinParams { pulse_rate: -100.0, ..d() }), "pulse_rate");
    assert_eq!(name(PinParams { stroke: 6e-3, ..d() }), "stroke"); // beyond the 5 mm gap
    assert_eq!(name(PinParams { insert_length: 5.5e-3, stroke: 5e-3, ..d() }), "insert_length");
    assert_eq!(name(PinParams { count: 0, ..d() }), "count");
    assert_eq!(name(PinParams { count: 9, ..d() }), "count");
    assert_eq!(name(PinParams { lead: f64::NAN, ..d() }), "lead");
    assert_eq!(name(PinParams { step_angle: 0.0, ..d() }), "step_angle");
    assert_eq!(name(PinParams { holding_force: -1.0, ..d() }), "holding_force");
    assert!(PinMode::from_index(2).is_err());
    let e = PinBank::new(PinParams { stroke: 6e-3, ..d() }).unwrap_err().to_string();
    assert!(e.contains("stroke") && e.contains("0.005"), "{e}");

    let mut bank = PinBank::new(legacy()).unwrap();
    let mut u = cmd(1);
    u.force[1] = f64::NAN;
    assert_eq!(bank.advance(0.1, &u).unwrap_err().name, "pin[2].force");
    u.force[1] = -1.0;
    assert_eq!(bank.advance(0.1, &u).unwrap_err().name, "pin[2].force");
    assert_eq!(bank.advance(0.1, &cmd(2)).unwrap_err().name, "command");
    assert_eq!(bank.outputs().steps[0], 0, "a refused step changes nothing");
    let mut lb = PinBank::new(PinParams { mode: PinMode::Length, ..d() }).unwrap();
    let u = PinInputs { target: [f64::INFINITY; 8], ..PinInputs::default() };
    assert_eq!(lb.advance(0.1, &u).unwrap_err().name, "pin[1].target");
}

/// `advance` says false only when the outputs are those before the call (the pins FMU then
/// keeps its copy): random orders, loads and step lengths, on the fixed clock and on a ramp,
/// open and closed loop, above the pull-out rate, and in length control.
#[test]
fn unchanged_outputs_are_reported_as_such() {
    let base = legacy();
    let variants = [
        base.clone(),
        PinParams { accel: 2000.0, start_rate: 20.0, ..base.clone() },
        PinParams { feedback: true, ..base.clone() },
        PinParams { feedback: true, accel: 2000.0, start_rate: 20.0, ..base.clone() },
        PinParams { pullout_rate: 50.0, ..base.clone() },
        PinParams { mode: PinMode::from_index(1).unwrap(), ..base.clone() },
    ];
    // xorshift64: reproducible, no dependency.
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for p in variants {
        let mut bank = PinBank::new(p.clone()).unwrap();
        let mut u = cmd(0);
        let (mut t, mut unchanged) = (0.0, 0);
        for _ in 0..4000 {
            if next() < 0.01 {
                u.command = [-1, 0, 1][(next() * 3.0) as usize];
            }
            if next() < 0.01 {
                for i in 0..p.count {
                    u.target[i] = next() * p.stroke;
                }
            }
            for i in 0..p.count {
                u.force[i] = if next() < 0.05 { 2.0 * p.holding_force * next() } else { 0.0 };
            }
            t += 1e-4 + 2e-2 * next();
            let before = bank.outputs();
            if !bank.advance(t, &u).unwrap() {
                assert_eq!(bank.outputs(), before, "{p:?} at t = {t}");
                unchanged += 1;
            }
        }
        // The claim is exercised, not vacuous.
        assert!(unchanged > 50, "{unchanged} unchanged steps for {p:?}");
    }
}

/// A step refused for holding too many pulse instants leaves the bank exactly as it was, the
/// order it carried included.
#[test]
fn a_refused_step_leaves_the_bank_as_it_was() {
    let mut bank = PinBank::new(legacy()).unwrap();
    bank.advance(0.5, &cmd(0)).unwrap();
    let before = bank.clone();
    // 100 pulses/s: 2e5 s is 2e7 instants, over the bound of 1e7 while the pins would move.
    assert_eq!(bank.advance(2e5, &cmd(1)).unwrap_err().name, "step");
    assert_eq!(bank, before);
}

//! Issue 17, item 3 on `models::pins`: the trapezoidal speed profile of the pulse train, the
//! pull-out limit, and the closed loop (an encoder per pin, re-steps). Expected values come from
//! docs/model.md (pin actuators: speed profile, closed loop), the continuous trapezoid, and
//! counting pulse instants by hand.

mod common {
    pub mod pins;
}

use common::pins::{at, cmd, on_grids, run, Reversal};

/// The defaults under the legacy load law (`load.law` 1): these tests load the pins through
/// `pin[i].force` against the holding force; pins_backdrive.rs tests the impact law.
fn legacy() -> PinParams {
    PinParams { load_law: LoadLaw::PeakForce, ..PinParams::default() }
}
use models::pins::{LoadLaw, PinBank, PinParams};

/// 100 pulses/s at the start, 1000 at most, 10 000 pulses/s².
fn ramped() -> PinParams {
    PinParams { start_rate: 100.0, pulse_rate: 1000.0, accel: 1e4, ..legacy() }
}

/// The documented pulse instants of a move of `n` steps from rest ordered at `t0`.
fn profile(p: &PinParams, t0: f64, n: i64) -> Vec<f64> {
    let v0 = p.start_rate.min(p.pulse_rate);
    let mut t = t0 + 1.0 / v0;
    let mut times = vec![t];
    for done in 1..n {
        let left = n - done;
        let up = (v0 * v0 + 2.0 * p.accel * done as f64).sqrt();
        let down = (v0 * v0 + 2.0 * p.accel * (left - 1) as f64).sqrt();
        t += 1.0 / up.min(down).clamp(v0, p.pulse_rate);
        times.push(t);
    }
    times
}

#[test]
fn a_ramped_insertion_follows_the_trapezoid() {
    let p = ramped();
    let times = profile(&p, 0.0, 280);
    // The continuous trapezoid: 0.09 s up to 1000/s over 49.5 steps, 181 steps at 1 ms,
    // 0.09 s down: 0.361 s. The pulses come at the rate reached at the start of each interval,
    // so the discrete move is a little longer.
    let t_end = *times.last().unwrap();
    eprintln!("ramped insertion: {t_end} s");
    assert!((0.361..0.361 * 1.04).contains(&t_end), "insertion takes {t_end} s");
    eprintln!("ramped insertion: {t_end} s");
    // With 1 ms communication steps: the position after each step is the number of pulse
    // instants up to it, the rate climbs to 1000/s and comes back, the pin is in at the last one.
    let mut bank = PinBank::new(p.clone()).unwrap();
    let rec = run(&mut bank, std::iter::repeat_n(1000, 600), |_| cmd(1));
    let mut top = 0.0f64;
    for (t_us, o) in &rec {
        let t = *t_us as f64 * 1e-6;
        let expect = times.iter().filter(|&&tp| tp <= t + 1e-9).count() as i64;
        assert_eq!(o.steps[..4], [expect; 4], "t = {t}");
        assert_eq!(o.drive_steps[0], expect);
        assert!(o.rate[0] == 0.0 || (100.0..=1000.0).contains(&o.rate[0]), "{}", o.rate[0]);
        top = top.max(o.rate[0]);
        assert_eq!(o.inserted, expect == 280);
        assert_eq!(o.lost_steps, [0; 8]);
    }
    assert_eq!(top, 1000.0);
    let o = &rec.last().unwrap().1;
    assert_eq!((o.rate[0], o.moving, o.done), (0.0, false, true));
    // The instant of the last pulse, for every pin and for the bank.
    assert_eq!(o.reached_at[..4], [t_end; 4]);
    assert_eq!(o.all_reached_at, t_end);
    // The same insertion without a ramp at 100/s takes 2.80 s; at 1000/s, 0.28 s.
    assert!(t_end < 2.8 / 7.0);
}

#[test]
fn without_a_ramp_the_bank_is_todays_bit_for_bit() {
    // Reversal, insert again, overload: the scenario of pins_stepper's grid test.
    let scenario =
        Reversal { reverse: 1_050_000, again: 2_100_000, overload: 2_450_000..2_800_000, force: 3000.0 };
    let input = |t_us: u64| scenario.input(t_us);
    let d = legacy;
    let today = run(&mut PinBank::new(d()).unwrap(), std::iter::repeat_n(1000, 4200), input);
    // accel 0 (the default) whatever the start rate, and start rate = pulse rate whatever the
    // acceleration, and a pull-out limit above the pulse rate: no ramp, no loss.
    for p in [
        PinParams { start_rate: 10.0, ..d() },
        PinParams { accel: 5e3, start_rate: 100.0, ..d() },
        PinParams { accel: 5e3, start_rate: 500.0, ..d() },
        PinParams { pullout_rate: 100.0, ..d() },
    ] {
        assert!(!p.ramped());
        let rec = run(&mut PinBank::new(p.clone()).unwrap(), std::iter::repeat_n(1000, 4200), input);
        assert_eq!(rec, today, "{p:?}");
    }
}

#[test]
fn identical_outputs_whatever_the_communication_step_with_a_ramp_and_an_encoder() {
    // Insert, reverse at 0.21 s (mid-move, near the top rate), insert again at 0.42 s, pin 2
    // overloaded over [0.49, 0.56) s; every change on a multiple of 70 ms, common to all grids.
    for feedback in [false, true] {
        let scenario =
            Reversal { reverse: 210_000, again: 420_000, overload: 490_000..560_000, force: 3000.0 };
        let p = PinParams { feedback, ..ramped() };
        let varying = [3u64, 11, 1, 17, 7, 2, 13, 16].map(|ms| ms * 1000); // 70 ms
        let grids: Vec<Vec<u64>> = vec![
            vec![1000; 1400],
            vec![7000; 200],
            vec![70_000; 20],
            varying.iter().copied().cycle().take(20 * varying.len()).collect(),
        ];
        let recs =
            on_grids(&p, grids, |t| scenario.input(t), (70_000, 20), &format!("feedback {feedback}, "));
        let o = at(&recs[0], 1_400_000);
        assert!(o.inserted && !o.moving);
        if feedback {
            assert_eq!(o.steps[..4], [280; 4], "the encoder brings pin 2 back");
            assert!(o.resteps[1] > 0 && o.resteps[0] == 0);
        } else {
            assert!(o.steps[1] < 280 && o.lost_steps[1] > 0);
            assert_eq!(o.resteps, [0; 8]);
        }
    }
}

#[test]
fn a_reversal_stops_and_restarts_at_the_start_rate() {
    let p = ramped();
    let times = profile(&p, 0.0, 280);
    // Reverse at 0.2 s: the pin is moving at 1000/s; its next pulse instant is the stop, and
    // the retraction starts 1/100 s later at 100/s.
    let n_at = times.iter().filter(|&&tp| tp <= 0.2 + 1e-9).count() as i64;
    let next = times[n_at as usize];
    let mut bank = PinBank::new(p.clone()).unwrap();
    let rec = run(&mut bank, std::iter::repeat_n(1000, 1000), |t| cmd(if t < 200_000 { 1 } else { -1 }));
    assert_eq!(at(&rec, 200_000).steps[0], n_at);
    let back = profile(&p, next, n_at);
    for (t_us, o) in rec.iter().filter(|(t, _)| *t > 200_000) {
        let t = *t_us as f64 * 1e-6;
        let gone = back.iter().filter(|&&tp| tp <= t + 1e-9).count() as i64;
        assert_eq!(o.steps[0], n_at - gone, "t = {t}");
    }
    let o = &rec.last().unwrap().1;
    assert!(o.pins_out && o.reached_at[0] == *back.last().unwrap());
    // The reversal set a new target: until the pin was out again, reached_at was −1.
    assert!(rec.iter().filter(|(t, o)| *t > 200_000 && !o.pins_out).all(|(_, o)| o.reached_at[0] == -1.0));
}

#[test]
fn above_the_pull_out_rate_steps_are_lost() {
    // No ramp, 2000 pulses/s against a 1500/s pull-out: the motor never follows; the open-loop
    // drive believes the pins are in after 0.14 s.
    let p = PinParams { pulse_rate: 2000.0, pullout_rate: 1500.0, ..legacy() };
    let rec = run(&mut PinBank::new(p).unwrap(), std::iter::repeat_n(1000, 200), |_| cmd(1));
    let o = &rec.last().unwrap().1;
    assert_eq!((o.steps[0], o.drive_steps[0], o.lost_steps[0]), (0, 280, 280));
    assert!(o.inserted && o.reached_at[0] < 0.0 && o.all_reached_at < 0.0);

    // A ramp up to 3000/s through a 1500/s pull-out: the pulses issued faster than 1500/s are
    // lost, the others are made.
    let p = PinParams { pulse_rate: 3000.0, accel: 2e5, pullout_rate: 1500.0, ..ramped() };
    let v0: f64 = 100.0;
    let rates: Vec<f64> = (0..280)
        .map(|done: i64| {
            let left = 280 - done;
            let up = (v0 * v0 + 2.0 * p.accel * done as f64).sqrt();
            let down = (v0 * v0 + 2.0 * p.accel * (left - 1) as f64).sqrt();
            if done == 0 {
                v0
            } else {
                up.min(down).clamp(v0, 3000.0)
            }
        })
        .collect();
    let fast = rates.iter().filter(|&&v| v > 1500.0).count() as i64;
    assert!(fast > 100, "{fast} pulses above the pull-out rate");
    let mut bank = PinBank::new(p.clone()).unwrap();
    let rec = run(&mut bank, std::iter::repeat_n(1000, 1000), |_| cmd(1));
    let o = &rec.last().unwrap().1;
    assert_eq!((o.steps[0], o.drive_steps[0], o.lost_steps[0]), (280 - fast, 280, fast));

    // Closed loop: the encoder shows the loss, the drive restarts from rest each time and gets
    // there; every lost step is issued again.
    let mut bank = PinBank::new(PinParams { feedback: true, ..p }).unwrap();
    let rec = run(&mut bank, std::iter::repeat_n(1000, 3000), |_| cmd(1));
    let o = &rec.last().unwrap().1;
    assert_eq!(o.steps[..4], [280; 4]);
    assert!(o.inserted && o.reached_at[0] > 0.0);
    assert_eq!(o.resteps[0], o.lost_steps[0]);
    assert!(o.lost_steps[0] > 0);
}

#[test]
fn the_encoder_restores_a_pin_pushed_back_by_overload() {
    // Insert fully at 100 pulses/s, then pin 1 loaded above the holding force over (3.0, 3.5]
    // (50 clock instants), as pins_stepper's lost-steps test, with 10 ms steps.
    let hf = legacy().holding_force;
    let input = |t: u64| {
        let mut u = cmd(1);
        if (3_000_000..3_500_000).contains(&t) {
            u.force = [1.01 * hf, hf, 0.99 * hf, 0.0, 0.0, 0.0, 0.0, 0.0];
        }
        u
    };
    let open = run(&mut PinBank::new(legacy()).unwrap(), std::iter::repeat_n(10_000, 500), input);
    let closed = run(
        &mut PinBank::new(PinParams { feedback: true, ..legacy() }).unwrap(),
        std::iter::repeat_n(10_000, 500),
        input,
    );
    assert_eq!(at(&open, 3_000_000), at(&closed, 3_000_000), "no difference before the load");
    assert_eq!(at(&closed, 2_800_000).reached_at[..4], [2.8; 4]);
    // Open loop: 230 steps, 50 lost, the drive still believes 280 and never knows. The pins
    // did arrive at 2.80 s (`reached_at` is the first arrival).
    let o = at(&open, 5_000_000);
    assert_eq!((o.steps[0], o.drive_steps[0], o.lost_steps[0], o.resteps[0]), (230, 280, 50, 0));
    assert!(o.inserted && o.reached_at[0] == 2.8 && o.all_reached_at == 2.8);
    // Closed loop, by hand: at 3.01 s the held pin is pushed to 279 (1 lost); from 3.02 s the
    // drive reads the encoder (1, then 2 missing: re-steps), steps in and is pushed back again
    // (2 lost per instant); at 3.50 s the pin is at 230 with 1 + 2·49 = 99 lost and 1 + 2·48 = 97
    // re-steps. At 3.51 s 2 more are re-issued and the pin steps in again: 280 at 4.00 s.
    let o = at(&closed, 3_500_000);
    assert_eq!((o.steps[0], o.drive_steps[0], o.lost_steps[0], o.resteps[0]), (230, 232, 99, 97));
    assert!(!o.inserted, "the drive knows the pin is out");
    let o = at(&closed, 4_000_000);
    assert_eq!((o.steps[0], o.drive_steps[0], o.lost_steps[0], o.resteps[0]), (280, 280, 99, 99));
    assert!(o.inserted && o.reached_at[0] == 2.8 && o.all_reached_at == 2.8);
    assert_eq!(at(&closed, 3_990_000).steps[0], 279);
    assert_eq!(o.steps[1..4], [280; 3]);
    assert_eq!(o.resteps[1..4], [0; 3]);

    // A retract after losses re-issues nothing: the encoder only shortens the way back.
    let rec = run(
        &mut PinBank::new(PinParams { feedback: true, ..legacy() }).unwrap(),
        std::iter::repeat_n(10_000, 700),
        |t| {
            let mut u = cmd(if t < 3_500_000 { 1 } else { -1 });
            if (3_000_000..3_500_000).contains(&t) {
                u.force[0] = 2.0 * hf;
            }
            u
        },
    );
    let before = at(&rec, 3_500_000).resteps[0];
    let o = &rec.last().unwrap().1;
    assert!(o.pins_out && o.steps[0] == 0 && o.resteps[0] == before, "{o:?} {before}");
}

#[test]
fn a_ramped_bank_snapshot_continues_identically() {
    let mut bank = PinBank::new(PinParams { feedback: true, ..ramped() }).unwrap();
    run(&mut bank, std::iter::repeat_n(1000, 100), |_| cmd(1));
    let mut copy = bank.clone();
    let a = run(&mut bank, std::iter::repeat_n(1000, 300), |_| cmd(1));
    let b = run(&mut copy, std::iter::repeat_n(1000, 300), |_| cmd(1));
    assert_eq!(a, b);
}

#[test]
fn bad_profile_values_are_refused_with_their_names() {
    let name = |p: PinParams| PinBank::new(p).unwrap_err().name;
    let d = legacy;
    assert_eq!(name(PinParams { start_rate: 0.0, ..d() }), "start_rate");
    assert_eq!(name(PinParams { start_rate: f64::NAN, ..d() }), "start_rate");
    assert_eq!(name(PinParams { accel: -1.0, ..d() }), "accel");
    assert_eq!(name(PinParams { accel: f64::INFINITY, ..d() }), "accel");
    assert_eq!(name(PinParams { pullout_rate: 0.0, ..d() }), "pullout_rate");
    // A start rate above the pulse rate is not an error: the ramp starts at the pulse rate.
    assert!(PinBank::new(PinParams { start_rate: 5e3, accel: 1e4, ..d() }).is_ok());
}

//! Oracles of the pins' back-drive law (docs/model.md, 4.1; issue 27 item 1).
//!
//! What is independent of the law's closed form: the motor's equation of motion
//! J_m θ'' = (l η / 2π) F(t) − T_h sin(N_r θ) − T_f sgn θ', integrated here by RK4 for short
//! half-sine impacts; momentum (a head-on elastic impact of the bare disc on a pin takes 2 m v);
//! and counting: a slip count applied once per impact, whatever the communication step.

use models::backdrive::{Backdrive, SlipLaw, STEPS_PER_PERIOD};
use models::params::Choice;
use models::pins::{LoadLaw, PinBank, PinInputs, PinParams};
use models::rotor::{ContactLaw, Rotor, RotorInputs, RotorParams};
use std::f64::consts::PI;

/// An ideal screw (mu = 0): back-drivable, eta = 1.
fn ideal() -> PinParams {
    let mut p = PinParams::default();
    p.backdrive.screw_friction = 0.0;
    p
}

/// Final detent (in motor periods, 2 pi / N_r) of the motor kicked at rest by a half-sine axial
/// force of impulse `j` over `tau`: the motor's equation integrated by RK4.
fn detent_after(b: &Backdrive, p: &PinParams, j: f64, tau: f64) -> i64 {
    let nr = Backdrive::teeth(p.step_angle);
    let gain = p.lead * b.efficiency(p.lead) / (2.0 * PI);
    let force = |t: f64| if t < tau { 0.5 * PI * j / tau * (PI * t / tau).sin() } else { 0.0 };
    let acc = |t: f64, th: f64, w: f64| {
        let drag = if w > 0.0 {
            b.drag_torque
        } else if w < 0.0 {
            -b.drag_torque
        } else {
            0.0
        };
        (gain * force(t) - b.holding_torque * (nr * th).sin() - drag) / b.motor_inertia
    };
    let (mut t, mut th, mut w) = (0.0, 0.0, 0.0);
    // Fine steps over the pulse, then 1 us (a period of 3.6 ms, barriers every 126 ms of rad).
    while t < 0.3 {
        let h = if t < tau { tau / 400.0 } else { 1e-6 };
        let k1 = (w, acc(t, th, w));
        let k2 = (w + 0.5 * h * k1.1, acc(t + 0.5 * h, th + 0.5 * h * k1.0, w + 0.5 * h * k1.1));
        let k3 = (w + 0.5 * h * k2.1, acc(t + 0.5 * h, th + 0.5 * h * k2.0, w + 0.5 * h * k2.1));
        let k4 = (w + h * k3.1, acc(t + h, th + h * k3.0, w + h * k3.1));
        th += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        w += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        t += h;
    }
    (th * nr / (2.0 * PI)).round() as i64
}

/// The law's periods against the motor's equation, for impacts of 2 us (short against the
/// 3.6 ms period) of impulses up to 2.6 J_1, where the law's continuous count is not within
/// 0.2 of a whole number (the pulse's own F_h tau and the motor's turn during it shift it less).
#[test]
fn slips_follow_the_motor_equation() {
    let p = ideal();
    let b = &p.backdrive;
    let law = p.slip_law();
    assert!(law.impulse > 1.8 && law.impulse < 1.9, "J_1 = {}", law.impulse);
    let tau = 2e-6;
    let mut checked = 0;
    for k in 0..80 {
        let j = law.impulse * (0.8 + 1.8 * k as f64 / 80.0);
        // The impulse above F_h of the half-sine: where it is above, by a fine midpoint sum.
        let n = 20_000;
        let peak = 0.5 * PI * j / tau;
        let excess: f64 = (0..n)
            .map(|i| (peak * (PI * (i as f64 + 0.5) / n as f64).sin() - law.force).max(0.0))
            .sum::<f64>()
            * tau
            / n as f64;
        let x = ((excess / law.impulse).powi(2) - 1.0) / law.increment;
        if x > -0.2 && (x.fract().abs() < 0.2 || x.fract().abs() > 0.8) {
            continue;
        }
        let expected = law.periods(excess, f64::INFINITY) as i64;
        assert_eq!(detent_after(b, &p, j, tau), expected, "J = {j} N s (J/J_1 = {})", j / law.impulse);
        checked += 1;
    }
    assert!(checked >= 40, "{checked} impulses checked");
}

/// A self-locking screw never slips; the kinetic energy the disc brings caps the motor's.
#[test]
fn self_locking_and_the_energy_cap() {
    let rig = PinParams::default().slip_law();
    assert_eq!((rig.impulse, rig.force), (0.0, 0.0));
    assert_eq!(rig.periods(1e9, 1e9), 0);
    let law = ideal().slip_law();
    let j = 3.0 * law.impulse;
    let free = law.periods(j, f64::INFINITY);
    assert_eq!(free, ((9.0 - 1.0) / law.increment).ceil() as u64);
    // Energy for q^2 = 2 only.
    assert_eq!(law.periods(j, 2.0 * law.energy), (1.0 / law.increment).ceil() as u64);
    assert_eq!(law.periods(j, 0.5 * law.energy), 0);
}

/// The bare disc (k1 = c1 = eps = 0, no friction, the linear undamped law) 1 ms before it
/// touches pin 1, standing 1 mm out at angle 0, moving toward it head on at `v`; the inputs
/// that hold the pin there.
fn bare_disc_toward_one_pin(v: f64) -> (RotorParams, RotorInputs) {
    let l = 1e-3;
    let mut p = RotorParams { k1: 0.0, c1: 0.0, eps: 0.0, pin_count: 1, ..Default::default() };
    p.inertia = p.m * p.r_disc * p.r_disc / 2.0;
    p.wall.mu = 0.0;
    p.pin.mu = 0.0;
    p.pin_angles[0] = 0.0;
    p.contact_law = ContactLaw::Linear;
    p.q0 = [p.gap() - l - v * 1e-3, 0.0, 0.0, v, 0.0, 0.0];
    let u = RotorInputs { protrusion: [l, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], ..Default::default() };
    (p, u)
}

/// The bare disc (k1 = c1 = eps = 0, no friction) hits one pin head on at v, elastically: the
/// pin takes the impulse 2 m v, and the slips of the law at it, whatever the communication
/// step.
#[test]
fn a_head_on_impact_gives_its_momentum_and_the_same_slips_at_every_step() {
    let v = 0.5;
    let (mut p, u) = bare_disc_toward_one_pin(v);
    // The whole impulse counts (slip_force 0), J_1 at 1.9 m v: an impact of 2 m v slips.
    p.slip = SlipLaw { impulse: 1.9 * p.m * v, force: 0.0, ..ideal().slip_law() };
    let expected = p.slip.periods(2.0 * p.m * v, 0.5 * p.m * v * v);
    assert!(expected > 0);
    let mut seen = Vec::new();
    for h in [5e-3_f64, 1e-3, 2e-4, 1e-4] {
        let mut r = Rotor::new(p.clone()).unwrap();
        let steps = (0.01 / h).round() as usize;
        for k in 1..=steps {
            r.advance(k as f64 * h, &u).unwrap();
        }
        let o = r.outputs(&u);
        assert_eq!(o.pin_impacts[0], 1, "h = {h}");
        let rel = (o.pin_impulse[0] - 2.0 * p.m * v).abs() / (2.0 * p.m * v);
        assert!(rel < 1e-6, "h = {h}: impulse {} against 2 m v = {}", o.pin_impulse[0], 2.0 * p.m * v);
        assert_eq!(o.pin_slips[0], expected, "h = {h}");
        seen.push(o.pin_impulse[0]);
    }
    // The steps differ with the communication points: equal to the integrator's tolerance.
    assert!(seen.iter().all(|&j| (j - seen[0]).abs() < 1e-6 * seen[0]), "{seen:?}");
}

/// Inserted pins holding while impacts slip them: the bank applies each impact's periods once,
/// 4 steps each, whatever the communication step and the pulse rate.
#[test]
fn the_bank_applies_each_slip_once_at_every_step_and_pulse_rate() {
    // Impacts on pins 1 and 3 at these times (s), each slipping these periods.
    let impacts = [(3.0004, 0, 2), (3.1117, 2, 1), (3.25, 0, 5), (3.4999, 2, 3)];
    let count_at = |t: f64| {
        let mut s = [0i64; 8];
        for &(ti, pin, k) in &impacts {
            if ti <= t {
                s[pin] += k;
            }
        }
        s
    };
    let mut finals = Vec::new();
    for rate in [100.0, 400.0] {
        for h in [5e-3_f64, 1e-3, 2e-4, 1e-4] {
            let p = PinParams { pulse_rate: rate, load_law: LoadLaw::Impacts, ..ideal() };
            let mut bank = PinBank::new(p).unwrap();
            let n = (4.0 / h).round() as usize;
            for k in 1..=n {
                let t = k as f64 * h;
                // Inserted by 2.8 s at 100/s; the impacts come after.
                let u = PinInputs { command: 1, slips: count_at(t - h), ..Default::default() };
                bank.advance(t, &u).unwrap();
            }
            let o = bank.outputs();
            finals.push((rate, h, o.lost_steps, o.steps));
        }
    }
    let want =
        |pin: usize| impacts.iter().filter(|i| i.1 == pin).map(|i| i.2).sum::<i64>() * STEPS_PER_PERIOD;
    for (rate, h, lost, steps) in &finals {
        assert_eq!(lost[..4], [want(0), 0, want(2), 0], "{rate}/s, h = {h}");
        let ins = PinParams::default().insert_steps();
        assert_eq!(steps[..4], [ins - want(0), ins, ins - want(2), ins], "{rate}/s, h = {h}");
    }
}

/// Slip counts that go down are refused, with the variable's name.
#[test]
fn a_slip_count_that_decreases_is_refused() {
    let mut bank = PinBank::new(ideal()).unwrap();
    let mut u = PinInputs { command: 1, ..Default::default() };
    u.slips[1] = 3;
    bank.advance(0.01, &u).unwrap();
    u.slips[1] = 2;
    let e = bank.advance(0.02, &u).unwrap_err();
    assert_eq!(e.name, "pin[2].slips");
    assert_eq!((LoadLaw::Impacts.index(), LoadLaw::PeakForce.index()), (0, 1));
}

/// The bare disc hits one pin head on at v with the linear undamped law: F = F_p sin(w t) in
/// contact, F_p = v sqrt(k m), w = sqrt(k / m). It is above a stall load F_s for
/// (pi - 2 asin(F_s / F_p)) / w, the time the rotor accounts at every communication step.
#[test]
fn the_rotor_times_a_pins_load_above_its_stall_force() {
    let v = 0.5;
    let (mut p, u) = bare_disc_toward_one_pin(v);
    let (f_peak, w) = (v * (p.pin.k * p.m).sqrt(), (p.pin.k / p.m).sqrt());
    p.slip.stall = 0.3 * f_peak;
    let want = (PI - 2.0 * 0.3_f64.asin()) / w;
    for h in [5e-3_f64, 1e-3, 2e-4, 1e-4] {
        let mut r = Rotor::new(p.clone()).unwrap();
        for k in 1..=(0.01 / h).round() as usize {
            r.advance(k as f64 * h, &u).unwrap();
        }
        let got = r.outputs(&u).pin_overload[0];
        assert!((got - want).abs() < 1e-6 * want, "h = {h}: {got} s above the stall load, want {want} s");
    }
}

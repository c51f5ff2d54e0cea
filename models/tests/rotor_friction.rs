//! Coulomb friction with stick (`friction.law = 1`): closed-form cases of a disc on the wall
//! (rolling under a push below and above the friction limit, a spinning disc set down on the
//! wall), the friction cone and the slip along a run-up, and the FMU snapshot of a stick.
//!
//! The closed forms treat the wall as flat and the loads as fixed to it: each case is short
//! enough that the disc turns by under 1e-4 rad about the bearing centre (the fixed press then
//! has a tangential part below 1e-5 of the push) and the centripetal force stays below 1e-4 of
//! the normal force.

use models::rotor::{DriveMode, FrictionLaw, Grip, Rotor, RotorInputs, RotorOutputs, RotorParams};

/// Outward load pressing the disc onto the wall at +x, N.
const PRESS: f64 = 1000.0;

/// A shaftless, balanced, undamped disc resting on the wall at +x under `PRESS` (k_w delta =
/// PRESS, so it sits still radially) with the push `push` along t = +y, spinning at `omega`.
fn on_the_wall(push: f64, omega: f64) -> (Rotor, RotorInputs, RotorParams) {
    let base = RotorParams::default();
    let delta = PRESS / base.wall.k;
    let p = RotorParams {
        pin_count: 0,
        k1: 0.0,
        c1: 0.0,
        eps: 0.0,
        friction_law: FrictionLaw::Stick,
        q0: [base.gap() + delta, 0.0, 0.0, 0.0, 0.0, omega],
        ..base
    };
    let u = RotorInputs { load: [PRESS, push], ..Default::default() };
    (Rotor::new(p.clone()).expect("valid"), u, p)
}

/// Lever R_d - delta and kappa = I / (m lever^2) of [`on_the_wall`].
fn lever_kappa(p: &RotorParams) -> (f64, f64) {
    let lever = p.r_disc - PRESS / p.wall.k;
    (lever, p.inertia / (p.m * lever * lever))
}

/// Steps of `dt` from the current time to `t_end`; the outputs there.
fn run(r: &mut Rotor, u: &RotorInputs, t_end: f64, dt: f64) -> RotorOutputs {
    let t0 = r.time();
    let n = ((t_end - t0) / dt).round() as usize;
    let mut o = r.outputs(u);
    for k in 1..=n {
        o = r.step(t0 + (t_end - t0) * k as f64 / n as f64, u).expect("runs");
    }
    o
}

/// Slip v_t = t . v + omega lever at the wall contact (t = z x n, n = r / |r|).
fn slip(r: &Rotor, p: &RotorParams) -> f64 {
    let q = r.state();
    let rr = q[0].hypot(q[1]);
    let (nx, ny) = (q[0] / rr, q[1] / rr);
    -ny * q[3] + nx * q[4] + q[5] * (p.r_disc - (rr - p.gap()))
}

/// Below the limit the disc rolls: a = P / (m (1 + kappa)) and f = -P kappa / (1 + kappa);
/// just above it (P > mu N (1 + kappa) / kappa) it slips: a = (P - mu N) / m, omega' = -mu N
/// lever / I, and the friction dissipates mu N v_t.
#[test]
fn a_pushed_disc_rolls_below_the_friction_limit_and_slips_above_it() {
    let (_, _, p) = on_the_wall(0.0, 0.0);
    let (lever, kappa) = lever_kappa(&p);
    let mu_n = p.wall.mu * PRESS;
    let limit = mu_n * (1.0 + kappa) / kappa;
    let t = 5e-5;
    for scale in [0.5, 0.9, 0.999] {
        let push = scale * limit;
        let (mut r, u, _) = on_the_wall(push, 0.0);
        let o = run(&mut r, &u, t, 1.25e-5);
        assert_eq!(r.grip(0), Grip::Stick, "P = {scale} of the limit");
        let a = push / (p.m * (1.0 + kappa));
        assert!((o.vy / (a * t) - 1.0).abs() < 1e-4, "P = {scale}: vy {} vs {}", o.vy, a * t);
        assert!((o.omega * lever / -o.vy - 1.0).abs() < 1e-6, "rolls: omega {} vy {}", o.omega, o.vy);
        assert!(slip(&r, &p).abs() < 1e-9, "slip {}", slip(&r, &p));
        let f = -push * kappa / (1.0 + kappa);
        assert!((o.wall_friction / f - 1.0).abs() < 1e-4, "friction {} vs {f}", o.wall_friction);
        // Rolling dissipates nothing (the slip is zero up to the integrator's error).
        assert!(o.dissipated.abs() < 1e-9 * push * o.vy * t, "D {}", o.dissipated);
    }
    for scale in [1.001, 1.1, 2.0] {
        let push = scale * limit;
        let (mut r, u, _) = on_the_wall(push, 0.0);
        let o = run(&mut r, &u, t, 1.25e-5);
        assert_eq!(r.grip(0), Grip::Forward, "P = {scale} of the limit");
        let a = (push - mu_n) / p.m;
        let alpha = -mu_n * lever / p.inertia;
        assert!((o.vy / (a * t) - 1.0).abs() < 1e-4, "P = {scale}: vy {} vs {}", o.vy, a * t);
        assert!((o.omega / (alpha * t) - 1.0).abs() < 1e-4, "omega {} vs {}", o.omega, alpha * t);
        assert!((o.wall_friction / -mu_n - 1.0).abs() < 1e-4, "friction {}", o.wall_friction);
        // D = mu N int v_t dt with v_t = (a + alpha lever) t (a small difference just above
        // the limit: checked from 1.1 on).
        let d = mu_n * (a + alpha * lever) * t * t / 2.0;
        assert!(scale < 1.1 || (o.dissipated / d - 1.0).abs() < 1e-3, "D {} vs {d}", o.dissipated);
    }
}

/// With the spin prescribed (the drive takes any moment), a disc rolling on the wall at
/// v = -Omega lever cannot speed up along it while it sticks: the friction takes the whole
/// tangential load, f = -(load . t), and the drive the moment lever (load . t): the drive's work
/// against it is booked, so E + D - W keeps E(0), and the friction dissipates nothing. (Over the 1 ms the disc rolls 1e-3 rad around the wall, so the fixed
/// press gets a tangential part of 1e-3 PRESS: load . t is taken at the contact's angle.) Above
/// mu N it slips at a = (P - mu N) / m, over 50 us, with the drive holding lever mu N.
#[test]
fn with_a_prescribed_spin_the_friction_takes_the_push_until_mu_n() {
    let (_, _, base) = on_the_wall(0.0, 0.0);
    let (lever, _) = lever_kappa(&base);
    let spin = 0.1;
    let mu_n = base.wall.mu * PRESS;
    let t = 1e-3;
    for (scale, sticks) in [(0.5, true), (0.95, true), (1.2, false)] {
        let push = scale * mu_n;
        let mut q0 = base.q0;
        q0[4] = -spin * lever;
        q0[5] = spin;
        let p = RotorParams { drive_mode: DriveMode::Prescribed, q0, ..base.clone() };
        let u = RotorInputs { load: [PRESS, push], speed_set: spin, ..Default::default() };
        let mut r = Rotor::new(p).expect("valid");
        let e0 = r.outputs(&u).energy;
        if sticks {
            let o = run(&mut r, &u, t, 2.5e-4);
            assert_eq!(r.grip(0), Grip::Stick, "P = {scale} mu N");
            let phi = o.y.atan2(o.x);
            let load_t = -PRESS * phi.sin() + push * phi.cos();
            assert!(
                (o.wall_friction / -load_t - 1.0).abs() < 1e-6,
                "friction {} vs {}",
                o.wall_friction,
                -load_t
            );
            assert!((o.drive_torque / (lever * load_t) - 1.0).abs() < 1e-6, "drive {}", o.drive_torque);
            assert!((o.vy / (-spin * lever) - 1.0).abs() < 1e-6, "vy {}", o.vy);
            // The drive's work against the friction moment, lever f Omega t.
            let drive_work = lever * load_t * spin * t;
            let balance = o.energy + o.dissipated - o.work_in - e0;
            assert!(balance.abs() < 1e-3 * drive_work, "E + D - W - E0 = {balance:e} ({drive_work:e})");
            assert!(o.dissipated.abs() < 1e-6 * drive_work, "D {}", o.dissipated);
        } else {
            let t = 5e-5;
            let o = run(&mut r, &u, t, 1.25e-5);
            assert_eq!(r.grip(0), Grip::Forward, "P = {scale} mu N");
            // To 1e-3: rolling 4e-5 rad around the wall gives the press a tangential part of
            // 2e-4 of the net force, in the mean.
            let v = -spin * lever + (push - mu_n) / base.m * t;
            assert!((o.vy / v - 1.0).abs() < 1e-3, "vy {} vs {v}", o.vy);
            assert!((o.drive_torque / (lever * mu_n) - 1.0).abs() < 1e-4, "drive {}", o.drive_torque);
        }
    }
}

/// A disc spinning at omega0 set down on the wall slips until its slip reaches zero at
/// t* = omega0 lever m kappa / (mu N (1 + kappa)), then rolls on at v = -omega0 lever kappa /
/// (1 + kappa) and omega0 kappa / (1 + kappa) (the bowling ball); the friction took
/// mu N v_t0 t* / 2 of energy.
#[test]
fn a_spinning_disc_set_down_slips_then_rolls() {
    let omega0 = 1.0;
    let (mut r, u, p) = on_the_wall(0.0, omega0);
    let (lever, kappa) = lever_kappa(&p);
    let mu_n = p.wall.mu * PRESS;
    let t_star = omega0 * lever * p.m * kappa / (mu_n * (1.0 + kappa));
    let o = run(&mut r, &u, 0.5 * t_star, 0.5 * t_star / 8.0);
    assert_eq!(r.grip(0), Grip::Forward, "slips first");
    assert!((o.wall_friction / -mu_n - 1.0).abs() < 1e-3, "friction {}", o.wall_friction);
    let o = run(&mut r, &u, 2.0 * t_star, t_star / 8.0);
    assert_eq!(r.grip(0), Grip::Stick, "then rolls");
    assert_eq!(r.stats().grip_switches, 1, "one switch");
    let v = -omega0 * lever * kappa / (1.0 + kappa);
    assert!((o.vy / v - 1.0).abs() < 1e-3, "vy {} vs {v}", o.vy);
    assert!((o.omega / (omega0 * kappa / (1.0 + kappa)) - 1.0).abs() < 1e-3, "omega {}", o.omega);
    assert!(o.wall_friction.abs() < 1e-3 * mu_n, "rolling freely: friction {}", o.wall_friction);
    let d = mu_n * omega0 * lever * t_star / 2.0;
    assert!((o.dissipated / d - 1.0).abs() < 1e-3, "D {} vs {d}", o.dissipated);
}

/// Along the 20 s run-up without pins (chattering, then rolling): the friction never exceeds
/// mu N, a sticking contact does not slip, and the disc ends rolling on the wall.
#[test]
fn the_run_up_keeps_the_friction_cone_and_rolls_without_slip() {
    let p = RotorParams { pin_count: 0, friction_law: FrictionLaw::Stick, ..Default::default() };
    let u = RotorInputs { torque: 5.0 * p.t_min(), ..Default::default() };
    let mut r = Rotor::new(p.clone()).expect("valid");
    let (mut sticking, mut last) = (0, 0.0);
    for k in 1..=20_000 {
        let o = r.step(k as f64 * 1e-3, &u).expect("runs");
        let cone = p.wall.mu * o.wall_force;
        assert!(
            o.wall_friction.abs() <= cone * (1.0 + 1e-9) + 1e-9,
            "t {k} ms: |f| {} > mu N {cone}",
            o.wall_friction
        );
        if r.grip(0) == Grip::Stick {
            assert!(slip(&r, &p).abs() < 1e-6, "t {k} ms: sticking with slip {}", slip(&r, &p));
            if k > 15_000 {
                sticking += 1;
            }
        }
        last = o.energy + o.dissipated - o.work_in;
    }
    assert_eq!(sticking, 5_000, "rolls without slip over the last 5 s");
    let o = r.outputs(&u);
    assert!(last.abs() < 1e-5 * o.work_in, "energy balance {last:e} of {}", o.work_in);
}

/// The same on a pin tip (pin 1 at angle 0, 1 mm in): the disc pressed on it rolls around the
/// tip below the limit, with lever d = R_d - delta and the pin's mu, and slips above it.
#[test]
fn a_disc_pushed_on_a_pin_rolls_below_the_friction_limit_and_slips_above_it() {
    let base = RotorParams::default();
    let protrusion = 1e-3;
    let delta = PRESS / base.pin.k;
    let lever = base.r_disc - delta;
    let kappa = base.inertia / (base.m * lever * lever);
    let mu_n = base.pin.mu * PRESS;
    let limit = mu_n * (1.0 + kappa) / kappa;
    let t = 5e-5;
    for (scale, sticks) in [(0.5, true), (0.99, true), (1.1, false)] {
        let push = scale * limit;
        let tip = base.r_bearing - protrusion;
        let p = RotorParams {
            pin_count: 1,
            k1: 0.0,
            c1: 0.0,
            eps: 0.0,
            friction_law: FrictionLaw::Stick,
            q0: [tip - lever, 0.0, 0.0, 0.0, 0.0, 0.0],
            ..base.clone()
        };
        let mut u = RotorInputs { load: [PRESS, push], ..Default::default() };
        u.protrusion[0] = protrusion;
        let mut r = Rotor::new(p).expect("valid");
        let o = run(&mut r, &u, t, 1.25e-5);
        assert!((o.pin_force[0] / PRESS - 1.0).abs() < 1e-4, "N {}", o.pin_force[0]);
        if sticks {
            assert_eq!(r.grip(1), Grip::Stick, "P = {scale} of the limit");
            let a = push / (base.m * (1.0 + kappa));
            assert!((o.vy / (a * t) - 1.0).abs() < 1e-4, "vy {} vs {}", o.vy, a * t);
            assert!((o.omega * lever / -o.vy - 1.0).abs() < 1e-6, "rolls: omega {} vy {}", o.omega, o.vy);
        } else {
            assert_eq!(r.grip(1), Grip::Forward, "P = {scale} of the limit");
            assert!((o.vy / ((push - mu_n) / base.m * t) - 1.0).abs() < 1e-4, "vy {}", o.vy);
            assert!((o.omega / (-mu_n * lever / base.inertia * t) - 1.0).abs() < 1e-4, "omega {}", o.omega);
        }
    }
}

/// A snapshot taken while the disc sticks resumes bit for bit (the grips are part of it).
#[test]
fn a_snapshot_while_sticking_resumes_exactly() {
    let p = RotorParams { pin_count: 0, friction_law: FrictionLaw::Stick, ..Default::default() };
    let u = RotorInputs { torque: 5.0 * p.t_min(), ..Default::default() };
    let mut a = Rotor::new(p).expect("valid");
    for k in 1..=12_000 {
        a.advance(k as f64 * 1e-3, &u).expect("runs");
    }
    assert_eq!(a.grip(0), Grip::Stick);
    let mut b: Rotor = postcard::from_bytes(&postcard::to_stdvec(&a).unwrap()).unwrap();
    for k in 12_001..=12_100 {
        a.advance(k as f64 * 1e-3, &u).expect("runs");
        b.advance(k as f64 * 1e-3, &u).expect("runs");
    }
    assert_eq!(a.state(), b.state());
    assert_eq!(a.stats(), b.stats());
}

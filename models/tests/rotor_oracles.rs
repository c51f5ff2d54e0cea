//! Oracles O1-O3, O6-O9 of docs/model.md (oracles), on runs of the model. Expected values are closed
//! forms or the reference numbers listed in docs/model.md; tolerances are the oracles' own.

mod common;

use common::{run, Whirl};
use models::rotor::*;
use nalgebra::Complex;
use std::f64::consts::PI;

type C = Complex<f64>;

fn base() -> RotorParams {
    RotorParams::default()
}

/// Closed-form response from rest of the damped Jeffcott rotor at constant spin eta*omega, theta(0) = 0
/// (eq. 24 with A, B of docs/model.md, departures): z(t) = A e^{l1 t} + B e^{l2 t} + r_eps e^{i Omega t}.
struct Transient {
    a: C,
    b: C,
    l1: C,
    l2: C,
    reps: C,
    om: f64,
}

impl Transient {
    fn new(p: &RotorParams, eta: f64) -> Self {
        let w = p.omega_n();
        let xi = p.c1 / (2.0 * p.m * w);
        let om = eta * w;
        let reps = C::new(p.eps * eta * eta, 0.0) / C::new(1.0 - eta * eta, 2.0 * xi * eta);
        let wd = w * (1.0 - xi * xi).sqrt();
        let (l1, l2) = (C::new(-xi * w, wd), C::new(-xi * w, -wd));
        let i_om = C::new(0.0, om);
        // A + B = -r_eps, l1 A + l2 B = -i Omega r_eps.
        let a = reps * (l2 - i_om) / (l1 - l2);
        let b = -reps - a;
        Transient { a, b, l1, l2, reps, om }
    }
    fn z(&self, t: f64) -> C {
        self.a * (self.l1 * t).exp()
            + self.b * (self.l2 * t).exp()
            + self.reps * C::new(0.0, self.om * t).exp()
    }
}

fn prescribed(eta: f64, xi: f64) -> (RotorParams, RotorInputs) {
    let mut p = base();
    p.c1 = 2.0 * p.m * p.omega_n() * xi;
    p.r_bearing = 1.0; // no wall
    p.pin_count = 0;
    p.drive_mode = DriveMode::Prescribed;
    let u = RotorInputs { speed_set: eta * p.omega_n(), ..Default::default() };
    (p, u)
}

#[test]
fn o1_steady_unbalance_orbit() {
    for (eta, mm) in [
        (0.5, 0.3325951),
        (0.9, 3.8527771),
        (1.0, 10.0),
        (1.1, 5.1040769),
        (2.0, 1.3303802),
        (4.0, 1.0662876),
    ] {
        let (p, u) = prescribed(eta, 0.05);
        let xi = 0.05;
        let formula = p.eps * eta * eta / ((1.0 - eta * eta).powi(2) + (2.0 * xi * eta).powi(2)).sqrt();
        assert!((formula - mm * 1e-3).abs() < 1e-10, "closed form vs PHYSICS table at eta={eta}");
        let mut r = Rotor::new(p.clone()).unwrap();
        let period = 2.0 * PI / u.speed_set;
        r.advance(20.0 - 2.0 * period, &u).unwrap();
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        run(&mut r, &u, 20.0, period / 100.0, |_, o| {
            lo = lo.min(o.r);
            hi = hi.max(o.r);
        });
        for v in [lo, hi] {
            assert!((v / formula - 1.0).abs() < 1e-4, "eta={eta}: r={v} vs {formula}");
        }
    }
}

#[test]
fn o1b_transient_from_rest() {
    let (p, u) = prescribed(0.5, 0.05);
    let tr = Transient::new(&p, 0.5);
    let mut r = Rotor::new(p).unwrap();
    let (mut maxr, mut maxdev) = (0.0f64, 0.0f64);
    run(&mut r, &u, 6.0, 1e-3, |r, o| {
        let z = tr.z(r.time());
        maxr = maxr.max(z.norm());
        maxdev = maxdev.max((C::new(o.x, o.y) - z).norm());
    });
    assert!(maxdev < 1e-4 * maxr, "max deviation {maxdev:e} of max |r| {maxr:e}");
    // Same transient computed the other way: theta follows Omega t exactly in prescribed mode.
    assert!((r.state()[2] - 6.0 * u.speed_set).abs() < 1e-9);
}

fn energy_closed_form(p: &RotorParams, q: &[f64; 6]) -> (f64, f64) {
    let (s, c) = q[2].sin_cos();
    let vc = (q[3] - p.eps * q[5] * s, q[4] + p.eps * q[5] * c);
    let rc = (q[0] + p.eps * c, q[1] + p.eps * s);
    let e = 0.5 * p.m * (vc.0 * vc.0 + vc.1 * vc.1)
        + 0.5 * p.inertia * q[5] * q[5]
        + 0.5 * p.k1 * (q[0] * q[0] + q[1] * q[1]);
    let l = p.m * (rc.0 * vc.1 - rc.1 * vc.0) + p.inertia * q[5];
    (e, l)
}

#[test]
fn o2_energy_and_angular_momentum_conserved() {
    let mut p = base();
    p.c1 = 0.0;
    p.r_bearing = 1.0;
    p.pin_count = 0;
    p.q0 = [1e-3, 0.0, 0.0, 0.0, 0.01, 2.0 * PI * 4.0];
    p.rtol = 1e-11;
    p.atol = 1e-14;
    let (e0, l0) = energy_closed_form(&p, &p.q0);
    assert!((e0 / 0.972928544 - 1.0).abs() < 1e-9 && (l0 / 7.745603237e-2 - 1.0).abs() < 1e-9);
    let u = RotorInputs::default();
    let mut r = Rotor::new(p.clone()).unwrap();
    let o = r.outputs(&u);
    assert!((o.energy / e0 - 1.0).abs() < 1e-14 && (o.angular_momentum / l0 - 1.0).abs() < 1e-14);
    let (mut de, mut dl) = (0.0f64, 0.0f64);
    run(&mut r, &u, 10.0, 0.01, |r, o| {
        let (e, l) = energy_closed_form(&p, &r.state());
        de = de.max((e / e0 - 1.0).abs()).max((o.energy / e0 - 1.0).abs());
        dl = dl.max((l / l0 - 1.0).abs());
    });
    assert!(de < 1e-9 && dl < 1e-9, "drift E {de:e}, L {dl:e}");
}

#[test]
fn o3_centred_rotor_spins_up_exactly() {
    let mut p = base();
    p.eps = 0.0;
    let u = RotorInputs { torque: 0.01, ..Default::default() };
    let mut r = Rotor::new(p.clone()).unwrap();
    r.advance(5.0, &u).unwrap();
    let q = r.state();
    assert!(q[0] == 0.0 && q[1] == 0.0 && q[3] == 0.0 && q[4] == 0.0, "{q:?}");
    let expect = 0.01 * 5.0 / p.inertia;
    assert!((expect - 16.260162601626).abs() < 1e-11);
    assert!((q[5] / expect - 1.0).abs() < 1e-10, "{}", q[5]);
}

#[test]
fn o3b_unbalanced_rotor_at_rest_stays() {
    let p = base();
    let u = RotorInputs::default();
    let mut r = Rotor::new(p).unwrap();
    r.advance(5.0, &u).unwrap();
    assert_eq!(r.state(), [0.0; 6]);
}

fn shaftless(eps: f64, mu: f64) -> RotorParams {
    let mut p = base();
    p.k1 = 0.0;
    p.c1 = 0.0;
    p.eps = eps;
    p.wall.mu = mu;
    p.pin_count = 0;
    p.q0 = [0.0, 0.0, 0.0, 0.05, 0.02, 2.0 * PI];
    p.rtol = 1e-10;
    p.atol = 1e-13;
    p
}

#[test]
fn o6_frictionless_shaftless_impacts_conserve() {
    let u = RotorInputs::default();
    for eps in [1e-3, 0.0] {
        let p = shaftless(eps, 0.0);
        let mut r = Rotor::new(p).unwrap();
        let o0 = r.outputs(&u);
        let (mut de, mut dl) = (0.0f64, 0.0f64);
        run(&mut r, &u, 2.0, 1e-3, |_, o| {
            de = de.max((o.energy / o0.energy - 1.0).abs());
            dl = dl.max((o.angular_momentum / o0.angular_momentum - 1.0).abs());
        });
        let o = r.outputs(&u);
        assert!(o.impacts_wall >= 5, "hits {}", o.impacts_wall);
        assert!(de < 1e-8, "eps={eps}: dE/E = {de:e}");
        assert!(dl < 1e-10, "eps={eps}: dL/L = {dl:e}");
        if eps == 0.0 {
            assert!((o.omega - 2.0 * PI).abs() < 1e-13, "spin {}", o.omega);
        }
    }
}

#[test]
fn o6b_friction_never_adds_energy() {
    let u = RotorInputs::default();
    let p = shaftless(1e-3, 0.56);
    let mut r = Rotor::new(p).unwrap();
    let e0 = r.outputs(&u).energy;
    let mut prev = e0;
    let mut worst = f64::NEG_INFINITY;
    let mut bal: f64 = 0.0;
    run(&mut r, &u, 2.0, 1e-4, |_, o| {
        worst = worst.max(o.energy - prev);
        prev = o.energy;
        bal = bal.max((o.energy + o.dissipated - o.work_in - e0).abs());
    });
    assert!(worst < 1e-8 * e0, "largest increase {:e} E0", worst / e0);
    assert!(prev < 0.9 * e0, "friction must dissipate: E_end/E0 = {}", prev / e0);
    assert!(bal < 1e-8 * e0, "energy balance {bal:e}");
}

#[test]
fn o6c_restitution_with_contact_damping() {
    for zeta in [0.0, 0.05, 0.2] {
        let mut p = base();
        p.k1 = 0.0;
        p.c1 = 0.0;
        p.eps = 0.0;
        p.pin_count = 0;
        p.wall.zeta = zeta;
        p.q0 = [p.gap() - 1e-4, 0.0, 0.0, 0.05, 0.0, 0.0];
        let u = RotorInputs::default();
        let mut r = Rotor::new(p).unwrap();
        r.advance(0.01, &u).unwrap();
        let o = r.outputs(&u);
        assert_eq!(o.impacts_wall, 1);
        assert!(!o.wall_contact);
        let e = -o.vx / 0.05;
        let formula = (-zeta * PI / (1.0 - zeta * zeta).sqrt()).exp();
        assert!(e >= formula - 1e-6 && e <= 1.0 + 1e-6, "zeta={zeta}: e={e}, unclipped formula {formula}");
        if zeta == 0.0 {
            assert!((e - 1.0).abs() < 1e-7, "elastic impact e = {e}");
        }
    }
}

/// Whirl angle increment / spin angle increment over a window, and mean radius and wall force.
fn whirl_ratio(r: &mut Rotor, u: &RotorInputs, t0: f64, t1: f64, dt: f64) -> (f64, f64, f64, f64) {
    // in communication-sized calls, as a master would: one call is bounded in internal steps
    run(r, u, t0, 0.01, |_, _| {});
    let (mut whirl, th0) = (Whirl::start(r), r.state()[2]);
    let (mut rs, mut ns, mut n) = (0.0, 0.0, 0.0);
    run(r, u, t1, dt, |r, o| {
        whirl.update(r);
        rs += o.r;
        ns += o.wall_force;
        n += 1.0;
    });
    let (alpha, dth) = (whirl.total, r.state()[2] - th0);
    (alpha / dth, alpha / (t1 - t0), rs / n, ns / n)
}

/// O7/S8 seed case q0 = (0, 0.9 r0, 0, -0.1, 0, 2 pi 3.2). With the undamped contact the disc
/// chatters along the wall, so the time-mean whirl/spin depends on the bounce amplitude: -10.54
/// at eps = 1 mm, here and in the independent SciPy plant (benches/compare/whirl, 4 digits).
/// The reference -10.07 (docs/model.md, O7) is what both plants give with eps = 0, asserted here; at eps = 1 mm the
/// time mean is the rolling ratio scaled by (r0 / mean r)^2 (phi' ~ 1/r^2 on the chords between
/// impacts), a 1 % check of the chattering explanation.
#[test]
fn o7_s8_backward_whirl_seed_case() {
    let mut p = base();
    p.pin_count = 0;
    p.q0 = [0.0, 0.9 * p.gap(), 0.0, -0.1, 0.0, 2.0 * PI * 3.2];
    let u = RotorInputs::default();
    let mut balanced = p.clone();
    balanced.eps = 0.0;
    let (ratio, _, _, _) = whirl_ratio(&mut Rotor::new(balanced).unwrap(), &u, 1.5, 2.0, 1e-4);
    assert!((ratio / -10.07 - 1.0).abs() < 0.01, "O7, eps = 0: whirl/spin {ratio} vs -10.07");
    let (ratio, _, rm, _) = whirl_ratio(&mut Rotor::new(p.clone()).unwrap(), &u, 1.5, 2.0, 1e-4);
    let rolling = -p.r_disc / p.gap();
    let chatter = rolling * (p.gap() / rm).powi(2);
    assert!((ratio / chatter - 1.0).abs() < 0.01, "eps = 1 mm: whirl/spin {ratio} vs {chatter}");
    // Without friction the whirl stays forward.
    p.wall.mu = 0.0;
    let (ratio, _, _, _) = whirl_ratio(&mut Rotor::new(p).unwrap(), &u, 1.5, 2.0, 1e-4);
    assert!(ratio > 0.0, "mu = 0: whirl/spin {ratio}");
}

#[test]
fn o7_rolling_whirl_after_runup_without_pins() {
    o7_rolling_whirl(base());
}

/// O7 with Coulomb friction and stick (friction.law 1): the same kinematics and force balance,
/// now rolling without any creep.
#[test]
fn o7_rolling_whirl_after_runup_without_pins_with_stick() {
    o7_rolling_whirl(RotorParams { friction_law: FrictionLaw::Stick, ..base() });
}

fn o7_rolling_whirl(mut p: RotorParams) {
    p.pin_count = 0;
    p.rtol = 1e-7;
    let u = RotorInputs { torque: 5.0 * p.t_min(), ..Default::default() };
    let mut r = Rotor::new(p.clone()).unwrap();
    let (ratio, ww, rm, nm) = whirl_ratio(&mut r, &u, 19.9, 20.0, 2e-5);
    let delta = rm - p.gap();
    let kin = -(p.r_disc - delta) / (p.gap() + delta);
    let n_balance = p.m * ww * ww * rm - p.k1 * rm;
    println!(
        "ratio {ratio} (kinematics {kin}), whirl {ww} rad/s, mean r {rm}, mean N {nm} (balance {n_balance})"
    );
    assert!((ratio / kin - 1.0).abs() < 0.01);
    assert!((ratio / -9.877 - 1.0).abs() < 0.01, "ratio {ratio} vs -9.877");
    assert!((nm / n_balance - 1.0).abs() < 0.01, "N {nm} vs m w^2 r - k1 r = {n_balance}");
    assert!((nm / 5665.7 - 1.0).abs() < 0.01, "N {nm} vs 5665.7");
    let o = r.outputs(&u);
    // From rest: E(0) = 0. At rtol 1e-7 the ~1 kHz undamped radial contact oscillation of the
    // rolling phase costs ~6e-5 of the input work over 11 s of rolling (3.5e-7 at rtol 1e-8).
    let bal = o.energy + o.dissipated - o.work_in;
    assert!(bal.abs() < 1e-4 * o.work_in, "energy balance {bal:e} of {}", o.work_in);
}

/// O7b's cases: (k_w, Omega, reference whirl rate).
const O7B_CASES: [(f64, f64, f64); 4] =
    [(1e5, 10.0, -82.2), (1e5, 60.0, -164.1), (1e5, 100.0, -174.3), (4e5, 150.0, -337.7)];

/// O7b's run from `p`: no pins, a soft wall k_w, the spin prescribed at Omega, the disc started
/// off centre toward the wall.
fn o7b_case(mut p: RotorParams, kw: f64, om: f64) -> (RotorParams, RotorInputs) {
    p.pin_count = 0;
    p.wall.k = kw;
    p.drive_mode = DriveMode::Prescribed;
    p.q0 = [0.0, 0.9 * p.gap(), 0.0, -0.1, 0.0, om];
    (p, RotorInputs { speed_set: om, ..Default::default() })
}

#[test]
fn o7b_full_rub_whirl_speed_bound() {
    for (kw, om, expect) in O7B_CASES {
        let (p, u) = o7b_case(base(), kw, om);
        let mut r = Rotor::new(p.clone()).unwrap();
        let (_, ww, rm, _) = whirl_ratio(&mut r, &u, 4.0, 5.0, 1e-4);
        let delta = rm - p.gap();
        let kin = -om * (p.r_disc - delta) / (p.gap() + delta);
        let wc = ((p.k1 + kw) / p.m).sqrt();
        let balance = ((p.k1 + kw * (1.0 - p.gap() / rm)) / p.m).sqrt();
        println!(
            "kw={kw} Omega={om}: whirl {ww} (kinematics {kin}, balance {balance}, ref {expect}), r/r0 {}",
            rm / p.gap()
        );
        assert!((ww / kin - 1.0).abs() < 0.01, "rolling kinematics");
        assert!((ww.abs() / balance - 1.0).abs() < 0.01, "steady orbit balance");
        assert!(ww.abs() < wc);
        assert!((ww / expect - 1.0).abs() < 0.01, "vs reference {expect}");
    }
}

/// O7b with Coulomb friction and stick (friction.law 1). The disc sticks on the soft wall, so
/// it rolls exactly at every instant: the whirl is the time mean of -Omega (R_d - delta) /
/// (r0 + delta) along the orbit, to 1e-5. The oracle's kinematics at the mean radius is a
/// circular orbit's; without the creep, which damps the radial oscillation under law 0, the
/// orbit is less round and that figure is off by up to 1.3 % (at Omega = 100 rad/s), so it is
/// held here to 2 %. The force balance and the reference values keep their 1 %.
#[test]
fn o7b_full_rub_whirl_with_stick_rolls_exactly() {
    for (kw, om, expect) in O7B_CASES {
        let (p, u) = o7b_case(RotorParams { friction_law: FrictionLaw::Stick, ..base() }, kw, om);
        let mut r = Rotor::new(p.clone()).unwrap();
        run(&mut r, &u, 4.0, 0.01, |_, _| {});
        let (mut whirl, t0) = (Whirl::start(&r), r.time());
        let (mut kin, mut rs, mut n) = (0.0, 0.0, 0.0);
        run(&mut r, &u, 5.0, 1e-4, |r, o| {
            whirl.update(r);
            let delta = o.r - p.gap();
            kin += -om * (p.r_disc - delta) / (p.gap() + delta);
            rs += o.r;
            n += 1.0;
            assert_eq!(r.grip(0), Grip::Stick, "kw={kw} Omega={om}: rolls throughout");
        });
        let (ww, kin, rm) = (whirl.total / (r.time() - t0), kin / n, rs / n);
        let delta = rm - p.gap();
        let at_mean = -om * (p.r_disc - delta) / (p.gap() + delta);
        let balance = ((p.k1 + kw * (1.0 - p.gap() / rm)) / p.m).sqrt();
        println!(
            "kw={kw} Omega={om}: whirl {ww}, mean rolling kinematics {kin}, at the mean radius {at_mean}"
        );
        assert!((ww / kin - 1.0).abs() < 1e-5, "rolls exactly: {ww} vs {kin}");
        assert!((ww / at_mean - 1.0).abs() < 0.02, "kinematics at the mean radius");
        assert!((ww.abs() / balance - 1.0).abs() < 0.01, "steady orbit balance");
        assert!((ww / expect - 1.0).abs() < 0.01, "vs reference {expect}");
    }
}

fn sommerfeld(f: f64, c1: f64, t_end: f64) -> (f64, f64, Option<f64>) {
    let mut p = base();
    p.c1 = c1;
    p.r_bearing = 1.0;
    p.pin_count = 0;
    let w = p.omega_n();
    let u = RotorInputs { torque: f * p.t_min(), ..Default::default() };
    let mut r = Rotor::new(p).unwrap();
    let (mut maxw, mut maxr, mut pass) = (0.0f64, 0.0f64, None);
    run(&mut r, &u, t_end, 0.01, |r, o| {
        maxw = maxw.max(o.omega / w);
        maxr = maxr.max(o.r);
        if pass.is_none() && o.omega > 1.5 * w {
            pass = Some(r.time());
        }
    });
    (maxw, maxr, pass)
}

#[test]
fn o8_sommerfeld_capture_and_passage() {
    for c1 in [0.012, 0.0] {
        let (maxw, maxr, pass) = sommerfeld(0.9, c1, 60.0);
        assert!(maxw < 1.23 && pass.is_none(), "f=0.9 c1={c1}: max Omega/omega {maxw}");
        assert!(maxr > 0.05, "captured orbit grows: max r {maxr}");
        let (_, _, pass) = sommerfeld(1.1, c1, 15.0);
        assert!(pass.is_some_and(|t| t <= 15.0), "f=1.1 c1={c1}: no passage within 15 s");
    }
}

/// First wall contact of the prescribed-resonance run, from the closed-form transient.
fn o9_first_contact_formula(p: &RotorParams) -> f64 {
    let tr = Transient::new(p, 1.0);
    let r0 = p.gap();
    let mut t = 0.0;
    while tr.z(t).norm() < r0 {
        t += 1e-4;
    }
    let (mut lo, mut hi) = (t - 1e-4, t);
    while hi - lo > 1e-12 {
        let mid = 0.5 * (lo + hi);
        if tr.z(mid).norm() < r0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// First wall contact of the same run in the model at `rtol`, and the closed form
/// ([`o9_first_contact_formula`]), s.
fn o9_first_contact_model(rtol: f64) -> (f64, f64) {
    let (mut p, u) = prescribed(1.0, 0.05);
    p.r_bearing = 0.055;
    p.wall.k = 1e7;
    p.wall.mu = 0.0;
    p.rtol = rtol;
    let formula = o9_first_contact_formula(&p);
    let mut r = Rotor::new(p).unwrap();
    let mut first = None;
    run(&mut r, &u, 1.5, 1e-5, |r, o| {
        if first.is_none() && o.impacts_wall > 0 {
            first = Some(r.time());
        }
    });
    (first.expect("contact"), formula)
}

#[test]
fn o9_first_contact_at_prescribed_resonance() {
    let (t, formula) = o9_first_contact_model(1e-8);
    assert!((formula - 0.99872).abs() < 1e-3, "closed form {formula}");
    assert!((t - formula).abs() < 1e-3, "model {t} vs closed form {formula}");
}

/// The seed backward-whirl case once the chattering is damped (any contact damping): pure rolling,
/// whirl/spin = -(R_d - delta)/(r0 + delta) (O7 kinematics, 1 %) and within 2 % of -R_d/r0 (S8).
#[test]
fn o7_seed_case_rolling_with_contact_damping() {
    let mut p = base();
    p.pin_count = 0;
    p.wall.zeta = 0.05;
    p.q0 = [0.0, 0.9 * p.gap(), 0.0, -0.1, 0.0, 2.0 * PI * 3.2];
    let u = RotorInputs::default();
    let mut r = Rotor::new(p.clone()).unwrap();
    let (ratio, _, rm, _) = whirl_ratio(&mut r, &u, 1.5, 2.0, 1e-4);
    let delta = rm - p.gap();
    let kin = -(p.r_disc - delta) / (p.gap() + delta);
    assert!((ratio / kin - 1.0).abs() < 0.01, "whirl/spin {ratio} vs kinematics {kin}");
    assert!((ratio / (-p.r_disc / p.gap()) - 1.0).abs() < 0.02, "S8: {ratio}");
    p.wall.mu = 0.0;
    let mut r = Rotor::new(p).unwrap();
    let (ratio, _, _, _) = whirl_ratio(&mut r, &u, 1.5, 2.0, 1e-4);
    assert!(ratio > 0.0, "mu = 0: whirl stays forward ({ratio})");
}

/// A disc in straight free flight (no shaft, no unbalance) that grazes one pin 0.1 um deep:
/// it is inside the pin's zone for ~0.2 ms of a 6 ms flight in which the error control alone
/// lets the step grow to H_MAX (the motion is a straight line). The step bound of the
/// event search must still see the contact: one impact, and the pin pushes the disc back.
#[test]
fn a_grazing_pin_contact_is_not_jumped_over() {
    let mut p = base();
    p.k1 = 0.0;
    p.c1 = 0.0;
    p.eps = 0.0;
    p.pin.mu = 0.0;
    p.wall.mu = 0.0;
    p.pin_count = 1;
    p.pin_angles[0] = 0.0;
    let l = 1.75e-3;
    // The tip is at R_b - L on the x axis; at y = 0 the disc overlaps it by 0.1 um.
    let x0 = p.r_bearing - l - p.r_disc + 1e-7;
    p.q0 = [x0, -3.7e-3, 0.0, 0.0, 1.0, 0.0];
    let mut u = RotorInputs::default();
    u.protrusion[0] = l;
    let mut r = Rotor::new(p).unwrap();
    r.advance(0.006, &u).unwrap();
    let o = r.outputs(&u);
    assert_eq!(o.impacts_pins, 1, "pin impacts");
    assert_eq!(o.impacts_wall, 0, "wall impacts");
    assert!(o.vx < -1e-4, "the pin must push the disc toward -x: vx = {}", o.vx);
    assert!(o.pin_force_peak[0] > 0.0, "peak pin force {}", o.pin_force_peak[0]);
}

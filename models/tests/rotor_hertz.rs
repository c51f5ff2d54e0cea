//! Hertz pin stiffness (issue 27 item 2): a head-on elastic impact of the bare disc on one pin
//! with K from the tip and rim geometry peaks at Hertz's closed form
//! F_max = K δ_max^1.5, δ_max = (5 m v² / (4 K))^(2/5) (Johnson, Contact Mechanics, 11.4), and the
//! peak pressure follows from it.

use models::rotor::{ContactLaw, PinStiffness, Rotor, RotorInputs, RotorParams};

/// The bare disc moving at `v` along +x onto one pin standing out 1 mm at angle 0.
fn head_on(v: f64, stiffness: PinStiffness) -> (RotorParams, RotorInputs) {
    let mut p = RotorParams {
        k1: 0.0,
        c1: 0.0,
        eps: 0.0,
        pin_count: 1,
        contact_law: ContactLaw::Restitution,
        pin_stiffness: stiffness,
        ..Default::default()
    };
    p.inertia = p.m * p.r_disc * p.r_disc / 2.0;
    (p.wall.mu, p.pin.mu, p.pin.e, p.pin_angles[0]) = (0.0, 0.0, 1.0, 0.0);
    let l = 1e-3;
    p.q0 = [p.gap() - l - v * 1e-3, 0.0, 0.0, v, 0.0, 0.0];
    let u = RotorInputs { protrusion: [l, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], ..Default::default() };
    (p, u)
}

fn peak(p: &RotorParams, u: &RotorInputs) -> (f64, f64, f64) {
    let mut r = Rotor::new(p.clone()).unwrap();
    for k in 1..=10 {
        r.advance(k as f64 * 1e-3, u).unwrap();
    }
    let o = r.outputs(u);
    assert_eq!(o.pin_impacts[0], 1);
    (o.pin_force_max, o.pin_pressure_max, o.vx)
}

#[test]
fn a_head_on_impact_peaks_at_hertz_closed_form() {
    for v in [0.05, 0.2, 0.5, 1.0] {
        let (p, u) = head_on(v, PinStiffness::Hertz);
        let k = p.hertz.stiffness(p.r_disc);
        let delta = (5.0 * p.m * v * v / (4.0 * k)).powf(0.4);
        let f_max = k * delta.powf(1.5);
        let (f, pressure, vx) = peak(&p, &u);
        assert!((f - f_max).abs() < 0.02 * f_max, "v = {v}: {f} N against Hertz {f_max} N");
        assert!((vx + v).abs() < 1e-6 * v, "elastic: rebound {vx} m/s");
        // p_0 = 3 F / (2 pi a^2), a = sqrt(R_e delta) at the peak (Hertz: a^2 = R delta).
        let p0 = 3.0 * f_max / (2.0 * std::f64::consts::PI * p.hertz.radius(p.r_disc) * delta);
        assert!((pressure - p0).abs() < 0.02 * p0, "v = {v}: {pressure} Pa against {p0} Pa");
    }
    // The seed's linear pin at 0.5 m/s: v sqrt(k m) = 70.6 kN; Hertz's is 8 times lower.
    let (p, u) = head_on(0.5, PinStiffness::Given);
    let (linear, _, _) = peak(&RotorParams { contact_law: ContactLaw::Linear, ..p.clone() }, &u);
    let (hertz, _, _) = peak(&head_on(0.5, PinStiffness::Hertz).0, &u);
    assert!((linear - 0.5 * (p.pin.k * p.m).sqrt()).abs() < 0.01 * linear, "{linear}");
    assert!(linear / hertz > 6.0 && linear / hertz < 10.0, "{linear} N against {hertz} N");
}

#[test]
fn hertz_needs_the_restitution_law() {
    let (p, _) = head_on(0.5, PinStiffness::Hertz);
    let Err(e) = Rotor::new(RotorParams { contact_law: ContactLaw::Linear, ..p }) else { panic!("accepted") };
    assert_eq!(e.name, "pin.stiffness");
}

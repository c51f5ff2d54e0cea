//! The pin-geometry table of docs/model.md, oracle O4 (static contact forces) and O5 (free region vs the model's gap functions).

use models::geometry::{equal_pin_angles, free_radius_uniform, min_protrusion, tip_radius};
use models::rotor::{contact_forces, penetrations, RotorParams};
use std::f64::consts::PI;

const MM: f64 = 1e-3;

#[test]
fn table_1_7() {
    // (R_b, N, L_min, 1.1 L_min, tip radius at L_min, r_free toward a pin at L_min) in mm, rounded to 1e-5 mm.
    let rows = [
        (55.0, 3, 2.68785, 2.95664, 52.31215, 2.31215),
        (55.0, 4, 1.58962, 1.74859, 53.41038, 3.41038),
        (55.0, 6, 0.73241, 0.80565, 54.26759, 4.26759),
        (55.0, 8, 0.41723, 0.45895, 54.58277, 4.58277),
        (52.75, 3, 1.43175, 1.57493, 51.31825, 1.31825),
        (52.75, 4, 0.84328, 0.92761, 51.90672, 1.90672),
        (52.75, 6, 0.38734, 0.42607, 52.36266, 2.36266),
        (52.75, 8, 0.22041, 0.24245, 52.52959, 2.52959),
    ];
    let tol = 0.51e-5 * MM;
    for (rb, n, lmin, l11, tip, rfree) in rows {
        let (rd, rb) = (0.05, rb * MM);
        let l = min_protrusion(rd, rb, n);
        assert!((l - lmin * MM).abs() < tol, "N={n} L_min {l}");
        assert!((1.1 * l - l11 * MM).abs() < tol, "N={n} 1.1 L_min");
        assert!((tip_radius(rb, l) - tip * MM).abs() < tol, "N={n} tip");
        let a = equal_pin_angles(n);
        assert!((free_radius_uniform(0.0, rd, rb, &a, l) - rfree * MM).abs() < tol, "N={n} r_free");
        // At exactly L_min the corner between two pins reaches the wall.
        assert!((free_radius_uniform(PI / n as f64, rd, rb, &a, l) - (rb - rd)).abs() < 1e-15);
    }
    // N = 2 cannot protect the wall: the tip would sit inside the centred disc (49.749 mm).
    let l2 = min_protrusion(0.05, 0.055, 2);
    assert!(tip_radius(0.055, l2) < 0.05);
    assert!((tip_radius(0.055, l2) - 49.749 * MM).abs() < 0.6e-3 * MM);
}

/// First radius along the ray at `phi` where any of the model's own gap functions turns positive:
/// scan, then bisect to 1e-15 m.
fn first_contact(p: &RotorParams, prot: &[f64; 8], phi: f64) -> f64 {
    let (c, s) = (phi.cos(), phi.sin());
    let touching = |r: f64| penetrations(p, r * c, r * s, prot).iter().any(|&g| g > 0.0);
    let top = p.gap() + 1e-9;
    let n = 4000;
    let mut lo = 0.0;
    let mut hi = top;
    for k in 1..=n {
        let r = top * k as f64 / n as f64;
        if touching(r) {
            hi = r;
            break;
        }
        lo = r;
    }
    while hi - lo > 1e-15 {
        let mid = 0.5 * (lo + hi);
        if touching(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

#[test]
fn o5_free_region_bisection_vs_formula() {
    // (R_b, L = factor * L_min, expected r_free at 0 / 22.5 / 45 deg in mm)
    let cases = [
        (0.055, 1.0, [3.41038, 3.71323, 5.00000]),
        (0.055, 1.1, [3.25141, 3.53916, 4.75849]),
        (0.05275, 1.0, [1.90672, 2.07061, 2.75000]),
        (0.05275, 1.1, [1.82239, 1.97875, 2.62603]),
    ];
    for (rb, f, expect) in cases {
        let p = RotorParams { r_bearing: rb, ..Default::default() };
        let l = f * min_protrusion(p.r_disc, rb, 4);
        let prot = [l, l, l, l, 0.0, 0.0, 0.0, 0.0];
        let a = equal_pin_angles(4);
        let mut worst: f64 = 0.0;
        for k in 0..=360 {
            let phi = (k as f64).to_radians();
            let formula = free_radius_uniform(phi, p.r_disc, rb, &a, l);
            let bis = first_contact(&p, &prot, phi);
            worst = worst.max((bis - formula).abs());
        }
        assert!(worst < 1e-12, "R_b={rb} f={f}: max |bisection - formula| = {worst:e}");
        for (phi, e) in [0.0, 22.5f64, 45.0].iter().zip(expect) {
            let r = free_radius_uniform(phi.to_radians(), p.r_disc, rb, &a, l);
            assert!((r - e * MM).abs() < 0.51e-5 * MM, "R_b={rb} f={f} phi={phi}: {r}");
        }
    }
}

#[test]
fn check_a_quasi_static_push_between_pins() {
    // Along phi = pi/N: below L_min the wall is touched first, above it a pin is.
    let p = RotorParams::default();
    let lmin = min_protrusion(p.r_disc, p.r_bearing, 4);
    for (f, wall_first) in [(0.95, true), (0.999, true), (1.001, false), (1.1, false)] {
        let l = f * lmin;
        let prot = [l, l, l, l, 0.0, 0.0, 0.0, 0.0];
        let r = first_contact(&p, &prot, PI / 4.0);
        let g = penetrations(&p, (r + 1e-13) * (PI / 4.0).cos(), (r + 1e-13) * (PI / 4.0).sin(), &prot);
        let wall = g[0] > 0.0;
        let pin = g[1..].iter().any(|&x| x > 0.0);
        assert_eq!(wall, wall_first, "L = {f} L_min: wall first? r = {r}");
        assert_eq!(pin, !wall_first, "L = {f} L_min");
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn o4_contact_force_signs() {
    let p = RotorParams::default();
    let (r0, rd, eps, mu, kw, vreg) = (p.gap(), p.r_disc, p.eps, p.wall.mu, p.wall.k, p.v_reg);
    let none = [0.0; 8];
    let d = 1e-6;
    let n = kw * d;
    let l = rd - d;
    let s = |v: f64| v / (v * v + vreg * vreg).sqrt();

    // Wall at +x, at rest.
    let c = contact_forces(&p, &[r0 + d, 0.0, 0.0, 0.0, 0.0, 0.0], &none);
    assert!(rel(c.force[0], -n) < 1e-9 && c.force[1].abs() < 1e-9 * n && c.moment.abs() < 1e-12);
    assert!(rel(c.force[0], -100.0) < 1e-9);
    // Spinning +10 rad/s: friction brakes the spin.
    let c = contact_forces(&p, &[r0 + d, 0.0, 0.0, 0.0, 0.0, 10.0], &none);
    let f = mu * n * s(10.0 * l);
    assert!(rel(c.force[1], -f) < 1e-9 && rel(c.moment, -(l - eps) * f) < 1e-9);
    assert!(rel(c.force[1], -55.9999) < 1e-6 && rel(c.moment, -2.74394) < 1e-5);
    // Contact at +y.
    let c = contact_forces(&p, &[0.0, r0 + d, 0.0, 0.0, 0.0, 10.0], &none);
    assert!(rel(c.force[0], f) < 1e-9 && rel(c.force[1], -n) < 1e-9);
    assert!(rel(c.moment, -l * f + eps * n) < 1e-9 && rel(c.moment, -2.69994) < 1e-5);
    // Rolling: no slip, no friction.
    let c = contact_forces(&p, &[r0 + d, 0.0, 0.0, 0.0, 0.1, -0.1 / l], &none);
    assert!(c.force[1].abs() < 1e-9 * mu * n && c.wall_friction.abs() < 1e-9 * mu * n);

    // Pins (protrusion 1.1 L_min); the disc is pressed 1 um onto one pin and clear of the wall.
    let lp = 1.1 * models::geometry::min_protrusion(rd, p.r_bearing, 4);
    let prot = [lp, lp, lp, lp, 0.0, 0.0, 0.0, 0.0];
    let rho = p.r_bearing - lp;
    let np = p.pin.k * d;
    let c = contact_forces(&p, &[rho - rd + d, 0.0, 0.0, 0.0, 0.0, 0.0], &prot);
    assert!(rel(c.force[0], -np) < 1e-9 && c.force[1].abs() < 1e-9 * np && rel(c.pin_normal[0], np) < 1e-9);
    assert!(rel(c.force[0], -8150.10) < 1e-5);
    let c = contact_forces(&p, &[0.0, -(rho - rd + d), 0.0, 0.0, 0.0, 10.0], &prot);
    let fp = p.pin.mu * np * s(10.0 * (rd - d));
    assert!(rel(c.force[0], -fp) < 1e-9 && rel(c.force[1], np) < 1e-9 && rel(c.pin_normal[3], np) < 1e-9);
    assert!(rel(c.moment, -(rd - d) * fp - eps * np) < 1e-9);
    assert!(rel(c.force[0], -652.007) < 1e-5 && rel(c.moment, -40.7498) < 1e-5);
    assert_eq!(c.wall_normal, 0.0);
}

use models::rotor::*;
use std::f64::consts::PI;
#[test]
fn dbg() {
    let mut p = RotorParams { pin_count: 0, rtol: 1e-7, ..Default::default() };
    p.q0 = [0.0, 0.0, 0.0, 0.001, 0.005, 2.0 * PI];
    let w = p.omega_n();
    let u = RotorInputs { torque: p.t_min(), ..Default::default() };
    let mut r = Rotor::new(p.clone()).unwrap();
    for k in 1..=40 {
        r.advance(k as f64 * 0.5, &u).unwrap();
        let o = r.outputs(&u);
        let q = r.state();
        println!(
            "S6 t={} om/w={:.4} r/r0={:.4} whirl/om={:.3} impacts={}",
            r.time(),
            o.omega / w,
            o.r / p.gap(),
            whirl_rate(&q) / q[5],
            o.impacts_wall
        );
    }
    for (f, zeta) in [(1.0, 0.0), (2.0, 0.0), (1.0, 0.05)] {
        let mut p = RotorParams { pin_count: 0, k1: 0.0, ..Default::default() };
        p.wall.zeta = zeta;
        p.q0 = [0.0, 0.0, 0.0, 0.05, 0.02, 2.0 * PI * f];
        let u = RotorInputs::default();
        let mut r = Rotor::new(p.clone()).unwrap();
        let mut a_prev = 0.0f64;
        let (mut alpha, mut th0) = (0.0, 0.0);
        for k in 1..=60000 {
            r.advance(k as f64 * 1e-4, &u).unwrap();
            let q = r.state();
            let a = q[1].atan2(q[0]);
            let mut d = a - a_prev;
            d -= (d / (2.0 * PI)).round() * 2.0 * PI;
            alpha += d;
            a_prev = a;
            if k % 5000 == 0 {
                let o = r.outputs(&u);
                println!(
                    "S2 f={f} zeta={zeta} t={:.1} ratio(window)={:.3} om={:.3} r/r0={:.4} impacts={}",
                    r.time(),
                    alpha / (q[2] - th0),
                    q[5],
                    o.r / p.gap(),
                    o.impacts_wall
                );
                alpha = 0.0;
                th0 = q[2];
            }
        }
    }
}

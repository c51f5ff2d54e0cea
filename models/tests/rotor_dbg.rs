use models::rotor::*;
#[test]
fn dbg() {
    let p = RotorParams { pin_count: 0, ..Default::default() };
    let u = RotorInputs { torque: 5.0 * p.t_min(), ..Default::default() };
    let mut r = Rotor::new(p.clone()).unwrap();
    r.advance(12.0, &u).unwrap();
    let s0 = r.stats();
    for k in 1..=60 {
        r.advance(12.0 + k as f64 * 2e-5, &u).unwrap();
        let q = r.state();
        let rr = q[0].hypot(q[1]);
        let n = [q[0] / rr, q[1] / rr];
        let delta = rr - p.gap();
        let vt = -n[1] * q[3] + n[0] * q[4] + q[5] * (p.r_disc - delta);
        let vn = n[0] * q[3] + n[1] * q[4];
        println!("t={:.5} delta={:.4e} vn={:.3e} vt={:.3e} om={:.6}", r.time(), delta, vn, vt, q[5]);
    }
    let s1 = r.stats();
    println!("steps {} rhs {}", s1.accepted - s0.accepted, s1.rhs_evals - s0.rhs_evals);
}

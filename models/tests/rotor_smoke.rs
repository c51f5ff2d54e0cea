use models::geometry::min_protrusion;
use models::rotor::*;
use std::time::Instant;

fn run(pins: bool, dt: f64) {
    let p = RotorParams { pin_count: if pins { 4 } else { 0 }, ..Default::default() };
    let tq = 5.0 * p.t_min();
    let l = 1.1 * min_protrusion(p.r_disc, p.r_bearing, 4);
    let mut u = RotorInputs { torque: tq, ..Default::default() };
    if pins { for i in 0..4 { u.protrusion[i] = l; } }
    let mut r = Rotor::new(p).unwrap();
    let t0 = Instant::now();
    let mut maxr: f64 = 0.0;
    let n = (20.0 / dt).round() as usize;
    let e0 = r.outputs(&u).energy;
    for k in 1..=n {
        r.advance(k as f64 * dt, &u).unwrap();
        let o = r.outputs(&u);
        maxr = maxr.max(o.r);
        if k % (n / 20) == 0 {
            let q = r.state();
            println!("t={:.2} r={:.4e} om/w={:.4} whirl/om={:.3} wall={} pins={} N={:.1} method={:?} bal={:.3e}", r.time(), o.r, o.omega / p_omega(), whirl_rate(&q) / o.omega, o.impacts_wall, o.impacts_pins, o.wall_force, r.method(), o.energy + o.dissipated - o.work_in - e0);
        }
    }
    println!("pins={pins} wall {:?} maxr {:.6e} stats {:?}", t0.elapsed(), maxr, r.stats());
}
fn p_omega() -> f64 { (482.54f64 / 2.46).sqrt() }

#[test]
fn smoke() {
    run(true, 0.01);
    run(false, 0.01);
}

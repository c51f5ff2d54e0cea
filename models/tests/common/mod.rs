//! Helpers shared by the rotor test files.

use models::rotor::{Rotor, RotorInputs, RotorOutputs};

/// Advance in communication steps of `dt` to `t_end`, as a master would, calling `f` after each.
pub fn run(r: &mut Rotor, u: &RotorInputs, t_end: f64, dt: f64, mut f: impl FnMut(&Rotor, &RotorOutputs)) {
    let n = ((t_end - r.time()) / dt).round() as usize;
    let t0 = r.time();
    for k in 1..=n {
        let t = if k == n { t_end } else { t0 + k as f64 * dt };
        r.advance(t, u).unwrap();
        let o = r.outputs(u);
        f(r, &o);
    }
}

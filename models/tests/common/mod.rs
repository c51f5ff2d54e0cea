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

/// The disc centre's whirl angle, unwrapped: the sum of the changes of atan2(y, x), each taken
/// in (-pi, pi].
pub struct Whirl {
    prev: f64,
    /// Angle whirled since [`Whirl::start`], rad.
    pub total: f64,
}

impl Whirl {
    pub fn start(r: &Rotor) -> Whirl {
        let q = r.state();
        Whirl { prev: q[1].atan2(q[0]), total: 0.0 }
    }

    pub fn update(&mut self, r: &Rotor) {
        let q = r.state();
        let a = q[1].atan2(q[0]);
        let tau = std::f64::consts::TAU;
        let mut d = a - self.prev;
        d -= (d / tau).round() * tau;
        self.total += d;
        self.prev = a;
    }
}

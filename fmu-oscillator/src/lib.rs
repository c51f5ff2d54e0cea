//! The coupling algorithms' test model: one mass of a two-mass oscillator. The mass `m` hangs on
//! a spring `k` and a damper `cg` to the ground and is tied to the other mass (position `x_other`, velocity
//! `v_other`, inputs) by a spring `kc` and a damper `c`:
//!
//! `m x'' = -k x - cg v - kc (x - x_other) - c (v - v_other)`.
//!
//! Two instances connected crosswise are the coupled oscillator, whose exact solution is known
//! (its modes). With the inputs held over a step the equation is linear with constant forcing,
//! `y' = A y + b`, and the step is exact: `y(t+h) = y* + e^{Ah} (y(t) - y*)`, `y* = -A^{-1} b`,
//! `e^{Ah}` by scaling and squaring. So any error of a coupled run is the coupling's, which is
//! what the tests measure.

use fmu_model::{Model, ModelInfo, Variable};
use serde::{Deserialize, Serialize};

/// One mass of the coupled oscillator (see the crate docs), as an FMU.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HalfOscillator {
    m: f64,
    k: f64,
    kc: f64,
    c: f64,
    cg: f64,
    x0: f64,
    v0: f64,
    x_other: f64,
    v_other: f64,
    x: f64,
    v: f64,
    initialized: bool,
}

type M2 = [[f64; 2]; 2];

fn mul(a: &M2, b: &M2) -> M2 {
    let mut r = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
        }
    }
    r
}

/// `e^{A h}` of a 2x2 matrix: scale until the norm is below 1/2, Taylor to order 16, square back.
fn expm(a: &M2, h: f64) -> M2 {
    let norm = (a[0][0].abs() + a[0][1].abs()).max(a[1][0].abs() + a[1][1].abs()) * h;
    let s = if norm > 0.5 { (norm / 0.5).log2().ceil() as i32 } else { 0 };
    let scale = h / 2f64.powi(s);
    let x = [[a[0][0] * scale, a[0][1] * scale], [a[1][0] * scale, a[1][1] * scale]];
    let mut term = [[1.0, 0.0], [0.0, 1.0]];
    let mut sum = term;
    for n in 1..=16 {
        term = mul(&term, &x);
        for row in &mut term {
            for e in row.iter_mut() {
                *e /= n as f64;
            }
        }
        for i in 0..2 {
            for j in 0..2 {
                sum[i][j] += term[i][j];
            }
        }
    }
    for _ in 0..s {
        sum = mul(&sum, &sum);
    }
    sum
}

impl Model for HalfOscillator {
    const INFO: ModelInfo = ModelInfo {
        identifier: "oscillator",
        name: "oscillator",
        description: "One mass of a two-mass oscillator (spring to ground, spring and damper to the other mass), stepped exactly with its inputs held",
        version: "1.0",
        author: "active-pins project",
        start_time: 0.0,
        stop_time: 10.0,
        step_size: 0.01,
        variable_step: true,
    };

    fn new() -> Self {
        HalfOscillator {
            m: 1.0,
            k: 1.0,
            kc: 1.0,
            c: 0.0,
            cg: 0.0,
            x0: 0.0,
            v0: 0.0,
            x_other: 0.0,
            v_other: 0.0,
            x: 0.0,
            v: 0.0,
            initialized: false,
        }
    }

    fn variables() -> Vec<Variable<Self>> {
        let param =
            |name: &str, unit: &'static str, doc: &str, get: fn(&Self) -> f64, set: fn(&mut Self, f64)| {
                Variable::real(name, get).parameter().unit(unit).min(0.0).set_real(set).doc(doc)
            };
        vec![
            param("m", "kg", "mass", |s| s.m, |s, v| s.m = v).min(f64::MIN_POSITIVE),
            param("k", "N/m", "spring to the ground", |s| s.k, |s, v| s.k = v),
            param("kc", "N/m", "spring to the other mass", |s| s.kc, |s, v| s.kc = v),
            param("c", "N.s/m", "damper to the other mass", |s| s.c, |s, v| s.c = v),
            param("cg", "N.s/m", "damper to the ground", |s| s.cg, |s, v| s.cg = v),
            Variable::real("x0", |s: &Self| s.x0)
                .parameter()
                .unit("m")
                .set_real(|s, v| s.x0 = v)
                .doc("initial position"),
            Variable::real("v0", |s: &Self| s.v0)
                .parameter()
                .unit("m/s")
                .set_real(|s, v| s.v0 = v)
                .doc("initial velocity"),
            Variable::real("x_other", |s: &Self| s.x_other)
                .input()
                .unit("m")
                .set_real(|s, v| s.x_other = v)
                .doc("the other mass's position, held over a step"),
            Variable::real("v_other", |s: &Self| s.v_other)
                .input()
                .unit("m/s")
                .set_real(|s, v| s.v_other = v)
                .doc("the other mass's velocity, held over a step"),
            Variable::real("x", |s: &Self| s.x).output().unit("m").doc("position"),
            Variable::real("v", |s: &Self| s.v).output().unit("m/s").doc("velocity"),
        ]
    }

    fn exit_initialization(&mut self, _start: f64) -> Result<(), String> {
        if self.k + self.kc <= 0.0 {
            return Err("k + kc must be positive".into());
        }
        self.x = self.x0;
        self.v = self.v0;
        self.initialized = true;
        Ok(())
    }

    fn update_outputs(&mut self) -> Result<(), String> {
        if !self.initialized {
            // before initialization ends the state follows its parameters
            self.x = self.x0;
            self.v = self.v0;
        }
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), String> {
        let (m, kk) = (self.m, self.k + self.kc);
        let a = [[0.0, 1.0], [-kk / m, -(self.c + self.cg) / m]];
        // The rest point under the held inputs: x* = (kc x_other + c v_other) / (k + kc), v* = 0.
        let xs = (self.kc * self.x_other + self.c * self.v_other) / kk;
        let e = expm(&a, h);
        let (dx, dv) = (self.x - xs, self.v);
        self.x = xs + e[0][0] * dx + e[0][1] * dv;
        self.v = e[1][0] * dx + e[1][1] * dv;
        Ok(())
    }
}

fmi2_export::export_fmu!(HalfOscillator);
fmi3_export::export_fmu!(HalfOscillator);

#[cfg(test)]
mod tests {
    use super::*;

    /// The free mass (kc = c = 0) against cos and sin: the exponential is exact.
    #[test]
    fn a_free_mass_oscillates_exactly() {
        let mut s = HalfOscillator::new();
        s.kc = 0.0;
        s.k = 4.0;
        s.x0 = 1.0;
        s.exit_initialization(0.0).unwrap();
        for _ in 0..1000 {
            s.do_step(0.0, 0.01).unwrap();
        }
        // omega = 2: x = cos 2t, v = -2 sin 2t at t = 10
        assert!((s.x - 20f64.cos()).abs() < 1e-12, "{}", s.x);
        assert!((s.v + 2.0 * 20f64.sin()).abs() < 1e-11, "{}", s.v);
    }
}

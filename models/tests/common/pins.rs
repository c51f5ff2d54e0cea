//! Helpers shared by the pin bank test files (pins_stepper.rs, pins_ramp.rs), which declare
//! `mod common { pub mod pins; }` so that they do not compile the rotor helpers of mod.rs.

use models::pins::{PinBank, PinInputs, PinOutputs, PinParams};
use std::ops::Range;

/// What [`run`] records: (t_us, outputs) after every communication step.
pub type Record = Vec<(u64, PinOutputs)>;

/// Inputs with the bank command `c` (+1 insert, -1 retract, 0 hold) and no load.
pub fn cmd(c: i32) -> PinInputs {
    PinInputs { command: c, ..PinInputs::default() }
}

/// Run with communication steps given in microseconds (times accumulate as a master's do);
/// `input(t_us)` gives the inputs of the step starting at `t_us`. Returns (t_us, outputs) after
/// every step.
pub fn run(
    bank: &mut PinBank,
    steps_us: impl IntoIterator<Item = u64>,
    mut input: impl FnMut(u64) -> PinInputs,
) -> Record {
    let mut t = bank.time();
    let mut t_us = (t * 1e6).round() as u64;
    let mut out = Vec::new();
    for h in steps_us {
        let u = input(t_us);
        t += h as f64 * 1e-6;
        t_us += h;
        bank.advance(t, &u).unwrap();
        out.push((t_us, bank.outputs()));
    }
    out
}

/// The outputs recorded at `t_us`.
pub fn at(rec: &[(u64, PinOutputs)], t_us: u64) -> &PinOutputs {
    &rec.iter().find(|(t, _)| *t == t_us).unwrap_or_else(|| panic!("no point at {t_us} us")).1
}

/// Insert, reverse at `reverse`, insert again at `again`, pin 2 loaded with `force` over
/// `overload` (times in us).
pub struct Reversal {
    pub reverse: u64,
    pub again: u64,
    pub overload: Range<u64>,
    pub force: f64,
}

impl Reversal {
    /// The inputs of the step starting at `t_us`.
    pub fn input(&self, t_us: u64) -> PinInputs {
        let mut u = cmd(if t_us < self.reverse || t_us >= self.again { 1 } else { -1 });
        if self.overload.contains(&t_us) {
            u.force[1] = self.force;
        }
        u
    }
}

/// A bank of `p` run on each of `grids` (communication steps in us) with `input`; asserts that
/// the outputs are the same on every grid at each of the `n` multiples of `period` (us), which
/// all grids share, and returns the records.
pub fn on_grids(
    p: &PinParams,
    grids: Vec<Vec<u64>>,
    input: impl Fn(u64) -> PinInputs,
    (period, n): (u64, u64),
    context: &str,
) -> Vec<Record> {
    let recs: Vec<Record> =
        grids.into_iter().map(|g| run(&mut PinBank::new(p.clone()).unwrap(), g, &input)).collect();
    for k in 1..=n {
        let t = k * period;
        for r in &recs[1..] {
            assert_eq!(at(r, t), at(&recs[0], t), "{context}at {t} us");
        }
    }
    recs
}

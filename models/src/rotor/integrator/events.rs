//! Contact onset and release: the switching functions (penetrations) sampled on each trial
//! step's dense output, the earliest sign change located by bisection, and the contact set with
//! its onset counts kept in step with the located switches.

use super::trial::{Angle, Trial};
use super::{time_res, Integrator, Plant, FREE_HOLD, NC, Y};
use crate::rotor::friction::Grip;

/// Where a trial's dense output is sampled for sign changes, as fractions of the step (the end
/// is the step's own y1). Four samples catch every impact the step caps leave long enough
/// (see `Integrator::no_tunnel`).
const SAMPLES: [f64; 4] = [0.25, 0.5, 0.75, 1.0];
/// Bound on the bisection steps for one switch, a safeguard: the loop stops at the time
/// resolution, at least 1e-12 of a step up to `H_MAX`, after ~40.
const BISECT_MAX: usize = 80;

/// Switches the event search passes over: the one the step being redone ends on, and the grips
/// switched at the step's start (see `Integrator::advance`).
#[derive(Clone, Copy, Default)]
pub(super) struct Passed {
    pub(super) event: Option<usize>,
    pub(super) grips: [bool; NC],
}

impl Integrator {
    /// Earliest switch within the trial step: (s in (0, 1], index), the index j < [`NC`] for a
    /// contact's onset or release, [`NC`] + j for a switch of its grip (friction.law 1).
    pub(super) fn find_event(
        &mut self,
        plant: &Plant,
        tr: &Trial,
        a0: &Angle,
        h: f64,
        t: f64,
        passed: &Passed,
    ) -> Option<(f64, usize)> {
        if !plant.contacts {
            return None;
        }
        let mut g = [0.0; NC];
        let mut prev = 0.0;
        let tol = time_res(t) / h;
        let grips = plant.coulomb() && self.any_active();
        for &s in &SAMPLES {
            let (x, y) =
                if s == 1.0 { (tr.y1[0], tr.y1[1]) } else { (tr.dense.eval(s, 0), tr.dense.eval(s, 1)) };
            plant.penetrations(x, y, &mut g);
            let mut best: Option<(f64, usize)> = None;
            if grips {
                best = self.grip_switch(plant, tr, a0, (prev, s), tol, passed);
            }
            for j in 0..NC {
                if Some(j) == passed.event || !g[j].is_finite() || (g[j] > 0.0) == self.active[j] {
                    continue;
                }
                // Bisect on "still on the side of the current contact set".
                let (mut lo, mut hi) = (prev, s);
                let mut gg = [0.0; NC];
                for _ in 0..BISECT_MAX {
                    if hi - lo <= tol {
                        break;
                    }
                    let mid = 0.5 * (lo + hi);
                    plant.penetrations(tr.dense.eval(mid, 0), tr.dense.eval(mid, 1), &mut gg);
                    if (gg[j] > 0.0) == self.active[j] {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                if best.is_none_or(|(b, _)| hi < b) {
                    best = Some((hi, j));
                }
            }
            if best.is_some() {
                // The step is redone to end on the switch: this sample is past it (the trial
                // integrates the field of the current contact set, so past an onset its dense
                // output runs into the obstacle) and must not count toward the peaks.
                return best;
            }
            for (p, &gj) in self.peak.iter_mut().zip(&g) {
                *p = p.max(gj);
            }
            prev = s;
        }
        None
    }

    /// The earliest switch of a grip in (s0, s1] of the trial step, with its sign change bisected
    /// to `tol`: a slip reaching zero, or a sticking force reaching mu N.
    fn grip_switch(
        &self,
        plant: &Plant,
        tr: &Trial,
        a0: &Angle,
        (s0, s1): (f64, f64),
        tol: f64,
        passed: &Passed,
    ) -> Option<(f64, usize)> {
        let margin = |j: usize, s: f64| {
            let q: Y = if s == 1.0 {
                tr.y1
            } else {
                std::array::from_fn(|i| if i < 6 { tr.dense.eval(s, i) } else { 0.0 })
            };
            let (sn, cs) = a0.at(q[2]);
            plant.grip_margin(j, &q, (sn, cs), &self.active, &self.memory)
        };
        let mut best: Option<(f64, usize)> = None;
        for j in 0..NC {
            if !self.active[j]
                || self.memory.grip[j] == Grip::Sign
                || passed.grips[j]
                || passed.event == Some(NC + j)
                || margin(j, s1) > 0.0
            {
                continue;
            }
            let (mut lo, mut hi) = (s0, s1);
            for _ in 0..BISECT_MAX {
                if hi - lo <= tol {
                    break;
                }
                let mid = 0.5 * (lo + hi);
                if margin(j, mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            if best.is_none_or(|(b, _)| hi < b) {
                best = Some((hi, NC + j));
            }
        }
        best
    }

    /// Contact `j`'s grip at a located switch (state `y`): a slip that reached zero sticks if
    /// the force that takes is within mu N, else it reverses; a stick whose force reached mu N
    /// slips. Either way a slip runs opposite to the force sticking would need.
    /// Counted as an event and a grip switch when the grip changes.
    pub(super) fn regrip(&mut self, plant: &Plant, j: usize, y: &Y) {
        let (s, c) = y[2].sin_cos();
        let mem = &self.memory;
        let need = plant.stick_force_needed(j, y, (s, c), &self.active, mem);
        let holds = mem.grip[j] != Grip::Stick && need.abs() <= plant.friction_limit(j, y, mem);
        let g = if holds { Grip::Stick } else { Grip::slipping(-need) };
        if g != mem.grip[j] {
            self.stats.events += 1;
            self.stats.grip_switches += 1;
        }
        self.memory.grip[j] = g;
    }

    /// Regrips every contact whose grip no longer holds at `y` (friction.law 1): a sticking
    /// force beyond mu N, or a slip against its direction, after the inputs changed.
    pub(super) fn check_grips(&mut self, plant: &Plant, y: &Y) {
        let sc = y[2].sin_cos();
        for j in 0..NC {
            let held = self.memory.grip[j] != Grip::Sign;
            if self.active[j] && held && plant.grip_margin(j, y, sc, &self.active, &self.memory) < 0.0 {
                self.regrip(plant, j, y);
            }
        }
    }

    /// Bring the contact set in line with the state (inputs such as pin protrusion may have changed).
    pub(crate) fn sync_contacts(&mut self, plant: &Plant, t: f64, y: &Y) {
        let mut g = [0.0; NC];
        plant.penetrations(y[0], y[1], &mut g);
        for j in 0..NC {
            let now = g[j] > 0.0;
            if now != self.active[j] {
                self.flip(plant, j, now, t, y);
            }
        }
    }

    /// Contact `j` begins (`on`) or ends at time `t`, state `y`.
    pub(super) fn flip(&mut self, plant: &Plant, j: usize, on: bool, t: f64, y: &Y) {
        self.active[j] = on;
        self.stats.events += 1;
        if on {
            self.impacts[j] += 1;
            if j == 0 {
                self.impacts_wall += 1;
                if self.first_wall < 0.0 {
                    self.first_wall = t;
                }
            } else {
                self.impacts_pins += 1;
            }
            self.memory.onset_speed[j] = plant.penetration_rate(j, y);
            if plant.coulomb() {
                // The contact begins slipping the way the disc moves on it; at a slip of
                // exactly zero (a disc set down on the wall) it sticks if it can.
                let vt = plant.slip(j, y);
                self.memory.grip[j] = if vt == 0.0 { Grip::Sign } else { Grip::slipping(vt) };
                if vt == 0.0 {
                    self.regrip(plant, j, y);
                }
            }
        } else if j > 0 {
            // A pin impact is an isolated bounce, not a chattering contact: once it is over
            // DOPRI5 takes the free flight at once (the hold of FREE_HOLD is for the wall).
            self.free_time = FREE_HOLD;
        }
        if !on {
            // The impact is over: its impulse is complete, and with it the pin's back-drive.
            let j_imp = std::mem::take(&mut self.impulse_now[j]);
            self.impulse[j] += j_imp;
            if j > 0 {
                let v_in = self.memory.onset_speed[j];
                let brought = 0.5 * plant.mass() * v_in * v_in;
                self.slips[j] += plant.slip_law().periods(j_imp, brought);
            }
        }
        if !on && plant.coulomb() {
            self.memory.grip[j] = Grip::Sign;
        }
    }
}

//! Run metrics of a rotor in a retainer bearing with pins, from the recorded signals.
//!
//! Every metric is a function of the sampled columns only, so its time resolution is one
//! recording step: an episode (contact, alarm, pins in) is taken to last from its first "on"
//! sample to its first "off" sample (sample and hold). Contacts shorter than a step (a pin
//! impact lasts ~55 µs) are invisible in the sampled flags; the FMU's onset counters
//! (`impacts.wall`, `impacts.pins`) are exact and are preferred where they exist.

use crate::table::Table;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Instance names of the recorded FMUs; column names are `<instance>.<variable>` as in docs/fmus.md.
/// A column that is absent from the table makes the metrics that need it `None`/empty.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Layout {
    pub(crate) rotor: String,
    pub(crate) pins: String,
    pub(crate) controller: String,
}

impl Default for Layout {
    fn default() -> Self {
        Layout { rotor: "rotor".into(), pins: "pins".into(), controller: "controller".into() }
    }
}

impl Layout {
    pub(crate) fn rotor(&self, var: &str) -> String {
        format!("{}.{var}", self.rotor)
    }
    pub(crate) fn pins(&self, var: &str) -> String {
        format!("{}.{var}", self.pins)
    }
    pub(crate) fn controller(&self, var: &str) -> String {
        format!("{}.{var}", self.controller)
    }
    /// `rotor.pin[i].force`, i from 1.
    pub(crate) fn pin_force(&self, i: usize) -> String {
        self.rotor(&format!("pin[{i}].force"))
    }
    /// `pins.pin[i].protrusion`, i from 1.
    pub(crate) fn pin_protrusion(&self, i: usize) -> String {
        self.pins(&format!("pin[{i}].protrusion"))
    }
}

/// Geometry and resonance of the rotor-bearing system (SI units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Setup {
    /// Disc radius R_d, m.
    pub(crate) r_disc: f64,
    /// Bearing (retainer) inner radius R_b, m.
    pub(crate) r_bearing: f64,
    /// Pin angles, rad; empty = no pins.
    pub(crate) pin_angles: Vec<f64>,
    /// Protrusion of fixed pins (used when no protrusion column is recorded) and the insertion
    /// target of moving ones, m. `None`: the largest recorded protrusion is the target.
    pub(crate) protrusion: Option<f64>,
    /// The resonance ω_n, rad/s: speeds are reported as Ω/ω_n, and passage and capture are
    /// thresholds on it (the options' `passage_ratio` and `capture_ratio`).
    pub omega_n: f64,
    /// Half-width of the controller's resonance band, relative (0.2 = ±20 %).
    pub(crate) band: f64,
    /// The controller's listed resonances f_res, Hz (0 = unused), shaded on speed plots;
    /// empty: ω_n alone.
    pub(crate) resonances_hz: Vec<f64>,
}

impl Default for Setup {
    fn default() -> Self {
        Setup::appendix_a()
    }
}

impl Setup {
    /// The seed's Appendix A system (docs/model.md, parameters and defaults), i.e. the rotor's defaults: R_d = 50 mm,
    /// R_b = 55 mm, 4 pins at 1.1 L_min, ω_n = √(k₁/m).
    pub fn appendix_a() -> Setup {
        let p = models::rotor::RotorParams::default();
        let (rd, rb) = (p.r_disc, p.r_bearing);
        Setup {
            r_disc: rd,
            r_bearing: rb,
            pin_angles: models::geometry::equal_pin_angles(4),
            protrusion: Some(1.1 * models::geometry::min_protrusion(rd, rb, 4)),
            omega_n: p.omega_n(),
            band: 0.2,
            resonances_hz: Vec::new(),
        }
    }

    /// The rig-like system of docs/model.md (rig-like parameters): R_b = 52.75 mm, ω_n = 2π·23 rad/s, 4 pins at 1.1 L_min.
    pub fn rig() -> Setup {
        let (rd, rb) = (0.050, 0.05275);
        Setup {
            r_disc: rd,
            r_bearing: rb,
            pin_angles: models::geometry::equal_pin_angles(4),
            protrusion: Some(1.1 * models::geometry::min_protrusion(rd, rb, 4)),
            omega_n: TAU * 23.0,
            band: 0.2,
            resonances_hz: vec![23.0, 75.0],
        }
    }

    /// The same system without pins.
    pub fn without_pins(mut self) -> Setup {
        self.pin_angles.clear();
        self.protrusion = None;
        self
    }

    /// Radial clearance r0 = R_b - R_d, m.
    pub(crate) fn gap(&self) -> f64 {
        models::geometry::gap(self.r_disc, self.r_bearing)
    }

    pub(crate) fn pin_count(&self) -> usize {
        self.pin_angles.len()
    }

    /// Resonances to shade, rad/s (the listed f_res, or ω_n).
    pub(crate) fn resonances(&self) -> Vec<f64> {
        let listed: Vec<f64> = self.resonances_hz.iter().filter(|f| **f > 0.0).map(|f| TAU * f).collect();
        if listed.is_empty() {
            vec![self.omega_n]
        } else {
            listed
        }
    }

    /// Free-region boundary r_free(φ) with every pin at `protrusion` (m).
    pub(crate) fn free_radius(&self, phi: f64, protrusion: f64) -> f64 {
        models::geometry::free_radius_uniform(phi, self.r_disc, self.r_bearing, &self.pin_angles, protrusion)
    }

    /// Free-region bounds (toward a pin, at the corner midway between the first two pins), m;
    /// `None` without pins.
    pub(crate) fn free_bounds(&self, protrusion: f64) -> Option<(f64, f64)> {
        let a = self.pin_angles.first()?;
        let corner = match self.pin_angles.get(1) {
            Some(b) => 0.5 * (a + b),
            None => a + PI,
        };
        Some((self.free_radius(*a, protrusion), self.free_radius(corner, protrusion)))
    }
}

/// Thresholds of the metrics' definitions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Options {
    /// Passage of the resonance: Ω > passage_ratio · ω_n (oracle O8 uses 1.5); reached at
    /// one sample, passed when it holds over the whole end window.
    pub(crate) passage_ratio: f64,
    /// Capture: the run ends below the resonance, last Ω < capture_ratio · ω_n. 1 = below ω_n
    /// itself, the issue's "ends below the resonance".
    pub(crate) capture_ratio: f64,
    /// Full annular rub: near the wall for at least `rub_fraction` of the time over
    /// `rub_revolutions` whirl revolutions.
    pub(crate) rub_revolutions: f64,
    pub(crate) rub_fraction: f64,
    /// "Near the wall" for rub: in wall contact or r ≥ rub_radius_ratio · r0 (a chattering
    /// rolling contact is often "off" at the sampled instant while r stays at r0).
    pub(crate) rub_radius_ratio: f64,
    /// End window, s, over which whirl is averaged and passage must hold; `None`: the last
    /// `whirl_fraction` of the run.
    pub(crate) whirl_window: Option<f64>,
    pub(crate) whirl_fraction: f64,
    /// A pin counts as at its target when within this of it, m (a stepper step is 6.25 µm).
    pub(crate) protrusion_tol: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            passage_ratio: 1.5,
            capture_ratio: 1.0,
            rub_revolutions: 3.0,
            rub_fraction: 0.9,
            rub_radius_ratio: 0.98,
            whirl_window: None,
            whirl_fraction: 0.1,
            protrusion_tol: 1e-7,
        }
    }
}

/// Metrics of one run. Lengths in m, times in s, speeds in rad/s. `None`: not measurable from
/// the recorded columns, or the event never happened.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// First and last recorded time, and the number of rows.
    pub(crate) t_start: f64,
    pub(crate) t_end: f64,
    pub(crate) samples: usize,
    /// Radial clearance r0 = R_b - R_d.
    pub(crate) r0: f64,
    /// Largest |(x, y)| of the disc centre (the plant's exact `r_max` when recorded), when the
    /// samples saw it, and its ratio to r0.
    pub max_radius: f64,
    pub(crate) max_radius_at: f64,
    pub(crate) max_radius_ratio: f64,
    /// Total time in wall contact: the plant's exact `wall.contact_time` when recorded, else
    /// sample and hold of the contact flag.
    pub(crate) wall_contact_time: f64,
    /// Number of wall contacts: increase of `impacts.wall` if recorded, else rising edges of the flag.
    pub wall_contacts: u64,
    /// Which signal gave the contact flag: "wall.contact", "wall.force", or "radius" (r > r0).
    pub(crate) wall_contact_source: String,
    /// First and last sample in wall contact.
    pub first_wall_contact_at: Option<f64>,
    pub(crate) last_wall_contact_at: Option<f64>,
    /// Full annular rub: some window spanning `rub_revolutions` whirl revolutions (travelled whirl
    /// angle ≥ 2π·N) is near the wall for ≥ `rub_fraction` of its time; the onset is the start of
    /// the first such window.
    pub full_rub: bool,
    /// The start of the first full-rub window, s; `None` without full rub.
    pub full_rub_onset: Option<f64>,
    /// The same test on the last N whirl revolutions of the run (the rub persists to the end).
    pub full_rub_at_end: bool,
    /// Whirl window [from, to] at the end of the run.
    pub(crate) whirl_from: f64,
    pub(crate) whirl_to: f64,
    /// Mean whirl rate over the window: ∫ r² φ' dt / ∫ r² dt with φ = unwrap(atan2(y, x)) (the
    /// plain mean of φ' on a circular orbit; passes near the centre carry little weight).
    pub(crate) whirl_rate: f64,
    /// Mean spin ∫Ω dt/Δt over the window.
    pub(crate) spin_rate: Option<f64>,
    /// whirl_rate / spin_rate; `None` if the spin is (nearly) zero.
    pub whirl_ratio: Option<f64>,
    /// whirl_ratio < 0: the centre circulates against the spin.
    pub backward_whirl: Option<bool>,
    /// The rolling-without-slip reference -R_d/r0 (oracle O7).
    pub(crate) rolling_ratio: f64,
    /// ω_n, the passage and capture thresholds (times ω_n), the largest Ω/ω_n.
    pub(crate) omega_n: f64,
    pub(crate) passage_ratio: f64,
    pub(crate) capture_ratio: f64,
    pub(crate) max_speed_ratio: Option<f64>,
    /// Reached: Ω > passage_ratio·ω_n at some sample; `passage_at` is the first one.
    pub(crate) passage_at: Option<f64>,
    pub(crate) reached_resonance: bool,
    /// Passed (sustained): Ω > passage_ratio·ω_n at every sample of the end window
    /// [whirl_from, t_end]. `passed_from`: start of the last stretch above it that lasts to the
    /// end (`None`: the run ends at or below it); passed ⇔ passed_from ≤ whirl_from.
    pub(crate) passed_from: Option<f64>,
    pub(crate) passed_resonance: bool,
    /// Captured: the last Ω < capture_ratio·ω_n; `None` without Ω.
    pub(crate) captured: Option<bool>,
    /// Last recorded Ω and Ω/ω_n.
    pub(crate) final_speed: Option<f64>,
    pub(crate) final_speed_ratio: Option<f64>,
    /// Pin contact onsets: increase of `impacts.pins` (exact, all pins together).
    pub pin_impacts: Option<u64>,
    /// Per pin: rising edges of the sampled `pin[i].force > 0` (misses impacts shorter than a step).
    pub(crate) pin_impacts_per_pin: Vec<u64>,
    /// Per pin: largest recorded normal force, N.
    pub(crate) pin_force_max: Vec<f64>,
    /// Largest normal force on any pin over the whole run: the plant's exact `pin.force_max`
    /// when recorded, else the largest sampled one.
    pub(crate) pin_force_peak: Option<f64>,
    /// The rotor's Hertz peak contact pressure of that force, Pa, and its ratio to the pressure
    /// of first yield (`pin.pressure_max`, `pin.yield_ratio`; `None` when not recorded).
    pub(crate) pin_pressure_max: Option<f64>,
    pub(crate) pin_yield_ratio: Option<f64>,
    /// Steps the actuators lost to overload, all pins (last value of `pin[i].lost_steps`).
    pub(crate) lost_steps: Option<u64>,
    /// Pins are fixed inputs (no protrusion or `inserted` column): in for the whole run.
    pub(crate) pins_fixed: bool,
    /// Insertion target used for `pins_full_at`, m.
    pub(crate) pins_target: Option<f64>,
    /// First controller command to advance (command = +1).
    pub(crate) pins_command_at: Option<f64>,
    /// First time `inserted` is true (from the pins FMU, else derived from the protrusions).
    pub(crate) pins_inserted_at: Option<f64>,
    /// First time every pin's protrusion is within `protrusion_tol` of the target.
    pub(crate) pins_full_at: Option<f64>,
    /// pins_inserted_at - pins_command_at (as the pins report it; lost steps show in pins_full_at).
    pub(crate) insertion_duration: Option<f64>,
    /// First retract command (command = -1) after the first advance.
    pub(crate) pins_retract_command_at: Option<f64>,
    /// First time after insertion that every protrusion is back to ≤ protrusion_tol (or, without
    /// protrusion columns, `inserted` falls).
    pub(crate) pins_retracted_at: Option<f64>,
    /// Total time with the pins in, and the intervals [on, off].
    pub(crate) pins_in_time: f64,
    pub(crate) pins_in_intervals: Vec<[f64; 2]>,
    /// Wall contact time, count (flag edges) and max radius from the first "pins in" on.
    pub(crate) wall_contact_time_after_pins_in: Option<f64>,
    /// Wall contact time while the pins are in (inside `pins_in_intervals`): what the pins
    /// failed to prevent, as opposed to contact after they were retracted again.
    pub(crate) wall_contact_time_pins_in: Option<f64>,
    pub(crate) wall_contacts_after_pins_in: Option<u64>,
    pub(crate) max_radius_after_pins_in: Option<f64>,
    /// Controller alarm: first time, rising edges, total time; first resonance / position alarm.
    pub(crate) alarm_first_at: Option<f64>,
    pub(crate) alarm_count: Option<u64>,
    pub(crate) alarm_time: Option<f64>,
    pub(crate) alarm_resonance_first_at: Option<f64>,
    pub(crate) alarm_position_first_at: Option<f64>,
}

/// Mean whirl and spin over a time window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Whirl {
    /// Mean whirl rate of the disc centre about the bearing centre, rad/s (r²-weighted),
    /// positive as φ = atan2(y, x) grows.
    pub rate: f64,
    /// Mean spin speed Ω over the window, rad/s (`None` if Ω is not recorded).
    pub(crate) spin: Option<f64>,
    /// Whirl rate over spin speed (negative: backward whirl); `None` without Ω or at standstill
    /// (|Ω| ≤ 1e-9 rad/s).
    pub ratio: Option<f64>,
}

fn on(v: f64) -> bool {
    v > 0.5 // booleans as 0/1; NaN is off
}

/// Angle differences wrapped to (-π, π]: the whirl step between two samples.
fn wrapped(d: f64) -> f64 {
    let w = (d + PI).rem_euclid(TAU) - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}

/// Unwrapped polar angle of (x, y).
pub(crate) fn unwrapped_angle(x: &[f64], y: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(x.len());
    let mut prev = None;
    let mut acc = 0.0;
    for (&xi, &yi) in x.iter().zip(y) {
        let a = yi.atan2(xi);
        if let Some(p) = prev {
            acc += wrapped(a - p);
        } else {
            acc = a;
        }
        prev = Some(a);
        out.push(acc);
    }
    out
}

/// Intervals [first on sample, first off sample) of a flag; the last one closes at the end.
pub(crate) fn on_intervals(t: &[f64], flag: impl Fn(usize) -> bool) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let mut start = None;
    for (k, &tk) in t.iter().enumerate() {
        match (flag(k), start) {
            (true, None) => start = Some(tk),
            (false, Some(s)) => {
                out.push([s, tk]);
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(s), Some(&e)) = (start, t.last()) {
        out.push([s, e]);
    }
    out
}

fn total(iv: &[[f64; 2]]) -> f64 {
    // fold from +0.0: an empty f64 `sum()` is -0.0, which prints as "-0.000".
    iv.iter().fold(0.0, |s, [a, b]| s + (b - a))
}

/// Time in the intervals from `t0` on.
fn total_after(iv: &[[f64; 2]], t0: f64) -> f64 {
    iv.iter().fold(0.0, |s, [a, b]| s + (b - a.max(t0)).max(0.0))
}

fn first_where(t: &[f64], mut f: impl FnMut(usize) -> bool) -> Option<f64> {
    (0..t.len()).find(|&k| f(k)).map(|k| t[k])
}

/// Increase of a cumulative counter over the run (last finite minus first finite value).
fn counter_increase(c: &[f64]) -> Option<u64> {
    let first = c.iter().find(|v| v.is_finite())?;
    let last = c.iter().rev().find(|v| v.is_finite())?;
    Some((last - first).max(0.0).round() as u64)
}

/// Mean whirl rate and spin over [t0, t1] (clipped to the run): the r²-weighted mean of
/// d/dt unwrap(atan2(y, x)), i.e. ∫ r² φ' dt / ∫ r² dt (equal to Δφ/Δt on a circle), and
/// ∫Ω dt/Δt (trapezoid). `None` if the window holds fewer than two samples.
pub fn whirl(table: &Table, layout: &Layout, t0: f64, t1: f64) -> Result<Option<Whirl>> {
    let t = table.time();
    let x = table.require(&layout.rotor("x"))?;
    let y = table.require(&layout.rotor("y"))?;
    let omega = table.column(&layout.rotor("omega"));
    let i0 = t.iter().position(|&tk| tk >= t0);
    let i1 = t.iter().rposition(|&tk| tk <= t1);
    let (Some(i0), Some(i1)) = (i0, i1) else { return Ok(None) };
    if i1 <= i0 || t[i1] <= t[i0] {
        return Ok(None);
    }
    Ok(Some(whirl_between(t, x, y, omega, i0, i1)))
}

fn whirl_between(t: &[f64], x: &[f64], y: &[f64], omega: Option<&[f64]>, i0: usize, i1: usize) -> Whirl {
    // Each step's dφ is weighted by r_k r_(k+1) (≈ r², the areal velocity): on a circle this is the
    // plain mean of dφ/dt, but an orbit through the centre (a line, a bounce) no longer contributes
    // ±π jumps from near-zero radii.
    let (mut num, mut den) = (0.0, 0.0);
    for k in i0..i1 {
        let (cross, dot) = (x[k] * y[k + 1] - y[k] * x[k + 1], x[k] * x[k + 1] + y[k] * y[k + 1]);
        // sqrt of the product, not two hypots (5x the cost each): radii of millimetres neither
        // overflow nor underflow when squared.
        let w = ((x[k] * x[k] + y[k] * y[k]) * (x[k + 1] * x[k + 1] + y[k + 1] * y[k + 1])).sqrt();
        if w.is_finite() && w > 0.0 {
            num += w * cross.atan2(dot);
            den += w * (t[k + 1] - t[k]);
        }
    }
    let dt = t[i1] - t[i0];
    let rate = if den > 0.0 { num / den } else { 0.0 };
    let spin = omega.map(|w| (i0..i1).map(|k| 0.5 * (w[k] + w[k + 1]) * (t[k + 1] - t[k])).sum::<f64>() / dt);
    // Below ~1e-9 rad/s the spin is numerically zero and the ratio meaningless.
    let ratio = spin.filter(|s| s.abs() > 1e-9).map(|s| rate / s);
    Whirl { rate, spin, ratio }
}

/// Reached, passed and captured, from Ω (all `None`/false without it).
struct Passage {
    at: Option<f64>,
    from: Option<f64>,
    passed: bool,
    captured: Option<bool>,
}

/// [`Passage`] with the end window starting at sample `i0`.
fn passage(t: &[f64], omega: Option<&[f64]>, wn: f64, opts: &Options, i0: usize) -> Passage {
    let Some(w) = omega else {
        return Passage { at: None, from: None, passed: false, captured: None };
    };
    // NaN is not above: a run whose speed is lost cannot be said to have passed.
    let above = |k: usize| w[k] > opts.passage_ratio * wn;
    let from = match (0..t.len()).rev().find(|&k| !above(k)) {
        None => Some(t[0]),
        Some(k) => t.get(k + 1).copied(),
    };
    Passage {
        at: first_where(t, above),
        from,
        passed: from.is_some_and(|f| f <= t[i0]),
        captured: w.iter().rev().find(|v| v.is_finite()).map(|&v| v < opts.capture_ratio * wn),
    }
}

/// The wall-contact flag at each sample, and where it came from: the plant's exact account
/// (in contact over a sample step when `wall.contact_time` grew in it, or the flag says so),
/// else its flag, else the force, else the model's own definition r > r0.
fn wall_contact(table: &Table, layout: &Layout, r: &[f64], r0: f64) -> (Vec<bool>, &'static str) {
    let n = r.len();
    let flag = table.column(&layout.rotor("wall.contact"));
    if let Some(acc) = table.column(&layout.rotor("wall.contact_time")) {
        let c = (0..n).map(|k| (k > 0 && acc[k] > acc[k - 1]) || flag.is_some_and(|f| on(f[k]))).collect();
        (c, "wall.contact_time")
    } else if let Some(c) = flag {
        (c.iter().map(|&v| on(v)).collect(), "wall.contact")
    } else if let Some(f) = table.column(&layout.rotor("wall.force")) {
        (f.iter().map(|&v| v > 0.0).collect(), "wall.force")
    } else {
        (r.iter().map(|&v| v > r0).collect(), "radius")
    }
}

/// Full annular rub: the first time from which the disc whirls `rub_revolutions` while near
/// the wall (`near_dt` of each row) for at least `rub_fraction` of the time, and whether the
/// run ends so; two pointers
/// over the travelled whirl angle (monotone). The angle is the plant's exact account
/// `whirl.travel` where recorded; unwrapping the sampled orbit instead misses turns on a coarse
/// output grid (a backward whirl in rub turns faster than half a turn per 10 ms sample).
fn full_rub(
    t: &[f64],
    (x, y, travel): (&[f64], &[f64], Option<&[f64]>),
    near_dt: &[f64],
    opts: &Options,
) -> (Option<f64>, bool) {
    let n = t.len();
    // A plant account with a non-finite row is not trusted: the sampled orbit instead.
    let travelled: Vec<f64> = match travel.filter(|acc| acc.iter().all(|v| v.is_finite())) {
        Some(acc) => acc.iter().map(|&a| a - acc[0]).collect(),
        None => {
            let phi = unwrapped_angle(x, y);
            let mut out = vec![0.0; n];
            for k in 1..n {
                out[k] = out[k - 1] + (phi[k] - phi[k - 1]).abs();
            }
            out
        }
    };
    let mut near_time = vec![0.0; n];
    for k in 1..n {
        near_time[k] = near_time[k - 1] + near_dt[k];
    }
    let span = TAU * opts.rub_revolutions;
    let rubbing = |i: usize, j: usize| {
        let dt = t[j] - t[i];
        dt > 0.0 && (near_time[j] - near_time[i]) >= opts.rub_fraction * dt
    };
    let mut onset = None;
    let mut j = 0;
    for i in 0..n {
        // A NaN travel (a lost orbit) must not end the search as if it had arrived.
        let short = |d: f64| d.is_nan() || d < span;
        while j < n && short(travelled[j] - travelled[i]) {
            j += 1;
        }
        if j == n {
            break;
        }
        if rubbing(i, j) {
            onset = Some(t[i]);
            break;
        }
    }
    let at_end =
        (0..n).rev().find(|&i| travelled[n - 1] - travelled[i] >= span).is_some_and(|i| rubbing(i, n - 1));
    (onset, at_end)
}

/// When the pins went in and out, from the pins' `inserted` line, else their protrusions
/// (all at the target, within `protrusion_tol`), else the setup's fixed protrusion.
struct Insertion {
    /// At each sample.
    inserted: Vec<bool>,
    /// Pins stand at a fixed protrusion throughout (nothing recorded about them).
    pins_fixed: bool,
    pins_target: Option<f64>,
    pins_inserted_at: Option<f64>,
    pins_full_at: Option<f64>,
    pins_command_at: Option<f64>,
    pins_retract_command_at: Option<f64>,
    pins_retracted_at: Option<f64>,
}

fn insertion(table: &Table, layout: &Layout, setup: &Setup, opts: &Options) -> Insertion {
    let t = table.time();
    let n = t.len();
    let np = setup.pin_count();
    let prot: Vec<&[f64]> = (1..=np).filter_map(|i| table.column(&layout.pin_protrusion(i))).collect();
    let prot = if prot.len() == np && np > 0 { Some(prot) } else { None };
    let inserted_col = table.column(&layout.pins("inserted"));
    let min_prot = |k: usize| prot.as_ref().map(|p| p.iter().map(|c| c[k]).fold(f64::INFINITY, f64::min));
    let pins_target = setup.protrusion.or_else(|| {
        let m = (0..n).filter_map(min_prot).filter(|v| v.is_finite()).fold(0.0, f64::max);
        (m > 0.0).then_some(m)
    });
    let pins_fixed = np > 0 && prot.is_none() && inserted_col.is_none();
    let full = |k: usize| match (min_prot(k), pins_target) {
        (Some(m), Some(tg)) => m >= tg - opts.protrusion_tol,
        _ => false,
    };
    let inserted: Vec<bool> = if np == 0 {
        vec![false; n]
    } else if let Some(c) = inserted_col {
        c.iter().map(|&v| on(v)).collect()
    } else if prot.is_some() {
        (0..n).map(full).collect()
    } else {
        vec![setup.protrusion.is_some_and(|l| l > 0.0); n]
    };
    let (pins_inserted_at, pins_full_at) = if pins_fixed {
        (None, None)
    } else {
        (first_where(t, |k| inserted[k]), if prot.is_some() { first_where(t, full) } else { None })
    };
    let command = table.column(&layout.controller("command"));
    let pins_command_at = command.and_then(|c| first_where(t, |k| c[k] > 0.5));
    let pins_retract_command_at = command.and_then(|c| {
        let from = pins_command_at?;
        first_where(t, |k| t[k] > from && c[k] < -0.5)
    });
    let pins_retracted_at = pins_full_at.or(pins_inserted_at).and_then(|from| {
        if prot.is_some() {
            first_where(t, |k| {
                t[k] > from && min_prot(k).is_some() && {
                    let p = prot.as_ref().unwrap();
                    p.iter().all(|c| c[k] <= opts.protrusion_tol)
                }
            })
        } else {
            first_where(t, |k| t[k] > from && !inserted[k])
        }
    });
    Insertion {
        inserted,
        pins_fixed,
        pins_target,
        pins_inserted_at,
        pins_full_at,
        pins_command_at,
        pins_retract_command_at,
        pins_retracted_at,
    }
}

/// The last finite value of the rotor's `name`: the plant's exact accounts, where recorded
/// (maxima over its dense output, contact times from located onsets and releases, whatever the
/// communication step and decimation).
fn last_account(table: &Table, layout: &Layout, name: &str) -> Option<f64> {
    table.column(&layout.rotor(name)).and_then(|c| c.iter().rev().find(|v| v.is_finite()).copied())
}

/// The disc's radius and its contact with the wall.
struct Wall {
    /// |(x, y)| at each sample.
    r: Vec<f64>,
    max_radius: f64,
    max_radius_at: f64,
    /// In contact at each sample, and which signal said so.
    contact: Vec<bool>,
    source: &'static str,
    contact_iv: Vec<[f64; 2]>,
    wall_contacts: u64,
    full_rub_onset: Option<f64>,
    full_rub_at_end: bool,
}

fn wall(table: &Table, layout: &Layout, (x, y): (&[f64], &[f64]), r0: f64, opts: &Options) -> Wall {
    let t = table.time();
    let n = t.len();
    // As the rotor's own r (sqrt, not hypot).
    let r: Vec<f64> = x.iter().zip(y).map(|(a, b)| (a * a + b * b).sqrt()).collect();
    let (k_max, &sampled_max) = r
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .fold((0, &0.0), |a, b| if b.1 > a.1 { b } else { a });
    let max_radius = last_account(table, layout, "r_max").unwrap_or(sampled_max).max(sampled_max);
    let contact_acc = table.column(&layout.rotor("wall.contact_time"));

    let (contact, source) = wall_contact(table, layout, &r, r0);
    let contact_iv = on_intervals(t, |k| contact[k]);
    let wall_impacts = table.column(&layout.rotor("impacts.wall"));
    let wall_contacts = wall_impacts.and_then(counter_increase).unwrap_or(contact_iv.len() as u64);

    // Time near the wall in each row: with the plant's contact account, its exact contact
    // time unless the row starts near by radius (a row's flag would count a 55 µs impact as
    // the whole row); else the sampled flags.
    let near_dt: Vec<f64> = (0..n)
        .map(|k| {
            let by_radius = k > 0 && r[k - 1] >= opts.rub_radius_ratio * r0;
            match contact_acc {
                _ if k == 0 => 0.0,
                _ if by_radius => t[k] - t[k - 1],
                Some(acc) if (acc[k] - acc[k - 1]).is_finite() => acc[k] - acc[k - 1],
                Some(_) => 0.0,
                None if contact[k - 1] => t[k] - t[k - 1],
                None => 0.0,
            }
        })
        .collect();
    let travel = table.column(&layout.rotor("whirl.travel"));
    let (full_rub_onset, full_rub_at_end) = full_rub(t, (x, y, travel), &near_dt, opts);
    Wall {
        max_radius_at: t[k_max],
        r,
        max_radius,
        contact,
        source,
        contact_iv,
        wall_contacts,
        full_rub_onset,
        full_rub_at_end,
    }
}

/// Whirl over the end window and the spin speed against the resonance.
struct Speed {
    /// The end window's first sample.
    i0: usize,
    whirl: Whirl,
    max_speed_ratio: Option<f64>,
    passage: Passage,
    final_speed: Option<f64>,
}

fn speed(table: &Table, layout: &Layout, (x, y): (&[f64], &[f64]), wn: f64, opts: &Options) -> Speed {
    let t = table.time();
    let n = t.len();
    let (t_start, t_end) = (t[0], t[n - 1]);
    let omega = table.column(&layout.rotor("omega"));
    let w = opts.whirl_window.unwrap_or(opts.whirl_fraction * (t_end - t_start));
    let i0 = t.iter().position(|&tk| tk >= t_end - w).unwrap_or(0).min(n - 2);
    Speed {
        i0,
        whirl: whirl_between(t, x, y, omega, i0, n - 1),
        max_speed_ratio: omega
            .map(|w| w.iter().filter(|v| v.is_finite()).fold(f64::MIN, |a, &b| a.max(b)) / wn),
        passage: passage(t, omega, wn, opts, i0),
        final_speed: omega.and_then(|w| w.iter().rev().find(|v| v.is_finite()).copied()),
    }
}

/// The loads on the pins and the steps their actuators lost.
struct PinLoads {
    pin_impacts: Option<u64>,
    pin_impacts_per_pin: Vec<u64>,
    pin_force_max: Vec<f64>,
    pin_force_peak: Option<f64>,
    lost_steps: Option<u64>,
}

fn pin_loads(table: &Table, layout: &Layout, setup: &Setup) -> PinLoads {
    let t = table.time();
    let np = setup.pin_count();
    let forces: Vec<&[f64]> = (1..=np).filter_map(|i| table.column(&layout.pin_force(i))).collect();
    let pin_impacts_per_pin: Vec<u64> =
        forces.iter().map(|f| on_intervals(t, |k| f[k] > 0.0).len() as u64).collect();
    let lost: Vec<f64> = (1..=setup.pin_count())
        .filter_map(|i| table.column(&layout.pins(&format!("pin[{i}].lost_steps")))?.last().copied())
        .collect();
    let lost_steps = (!lost.is_empty()).then(|| lost.iter().map(|v| v.max(0.0) as u64).sum());
    let pin_force_max: Vec<f64> =
        forces.iter().map(|f| f.iter().filter(|v| v.is_finite()).fold(0.0, |a: f64, &b| a.max(b))).collect();
    let pin_force_peak = last_account(table, layout, "pin.force_max")
        .or_else(|| pin_force_max.iter().copied().reduce(f64::max));
    PinLoads {
        pin_impacts: table.column(&layout.rotor("impacts.pins")).and_then(counter_increase),
        pin_impacts_per_pin,
        pin_force_max,
        pin_force_peak,
        lost_steps,
    }
}

/// The wall contact that the pins, once in, failed to prevent.
struct PinsIn {
    intervals: Vec<[f64; 2]>,
    insertion_duration: Option<f64>,
    /// Wall contact time while the pins are in.
    wall_while_in: Option<f64>,
    /// Wall contact time, count and largest radius from the first "pins in" on.
    wall_after: Option<(f64, u64, f64)>,
}

fn pins_in(table: &Table, layout: &Layout, ins: &Insertion, wall: &Wall) -> PinsIn {
    let t = table.time();
    let n = t.len();
    let contact_acc = table.column(&layout.rotor("wall.contact_time"));
    let intervals = on_intervals(t, |k| ins.inserted[k]);
    let insertion_duration = match (ins.pins_inserted_at.or(ins.pins_full_at), ins.pins_command_at) {
        (Some(f), Some(c)) => Some(f - c),
        _ => None,
    };
    let t_in = ins.pins_inserted_at.or(ins.pins_full_at).or(if ins.pins_fixed { Some(t[0]) } else { None });
    // The account's growth over the sample steps ending at the samples where `keep` holds.
    let accrued = |keep: &dyn Fn(usize) -> bool| {
        contact_acc.map(|a| (1..n).filter(|&k| keep(k)).map(|k| (a[k] - a[k - 1]).max(0.0)).sum::<f64>())
    };
    let wall_after = t_in.map(|t0| {
        let count = wall.contact_iv.iter().filter(|[a, _]| *a >= t0).count() as u64;
        let rmax = (0..n).filter(|&k| t[k] >= t0).map(|k| wall.r[k]).fold(0.0, f64::max);
        let time = accrued(&|k| t[k - 1] >= t0).unwrap_or_else(|| total_after(&wall.contact_iv, t0));
        (time, count, rmax)
    });
    let wall_while_in = t_in.map(|_| {
        accrued(&|k| ins.inserted[k] && ins.inserted[k - 1])
            .unwrap_or_else(|| total(&on_intervals(t, |k| wall.contact[k] && ins.inserted[k])))
    });
    PinsIn { intervals, insertion_duration, wall_while_in, wall_after }
}

/// The controller's alarms.
struct Alarm {
    first_at: Option<f64>,
    count: Option<u64>,
    time: Option<f64>,
    resonance_first_at: Option<f64>,
    position_first_at: Option<f64>,
}

fn alarm(table: &Table, layout: &Layout) -> Alarm {
    let t = table.time();
    let iv = table.column(&layout.controller("alarm")).map(|a| on_intervals(t, |k| on(a[k])));
    let first_on =
        |name: &str| table.column(&layout.controller(name)).and_then(|c| first_where(t, |k| on(c[k])));
    Alarm {
        first_at: iv.as_ref().and_then(|iv| iv.first().map(|i| i[0])),
        count: iv.as_ref().map(|iv| iv.len() as u64),
        time: iv.as_ref().map(|iv| total(iv)),
        resonance_first_at: first_on("alarm.resonance"),
        position_first_at: first_on("alarm.position"),
    }
}

impl Metrics {
    /// Computes every metric; needs `time`, and `x`, `y` of the rotor.
    pub fn compute(table: &Table, layout: &Layout, setup: &Setup, opts: &Options) -> Result<Metrics> {
        let t = table.time();
        let n = t.len();
        if n < 2 {
            return Err(Error::Invalid(format!("{n} rows: a run needs at least two")));
        }
        let xy = (table.require(&layout.rotor("x"))?, table.require(&layout.rotor("y"))?);
        let (r0, wn) = (setup.gap(), setup.omega_n);
        let last = |name: &str| last_account(table, layout, name);
        let wall = wall(table, layout, xy, r0, opts);
        let sp = speed(table, layout, xy, wn, opts);
        let loads = pin_loads(table, layout, setup);
        let ins = insertion(table, layout, setup, opts);
        let pins = pins_in(table, layout, &ins, &wall);
        let alarm = alarm(table, layout);
        let first_contact = last("wall.first_contact").filter(|t0| *t0 >= 0.0);
        Ok(Metrics {
            t_start: t[0],
            t_end: t[n - 1],
            samples: n,
            r0,
            max_radius: wall.max_radius,
            max_radius_at: wall.max_radius_at,
            max_radius_ratio: wall.max_radius / r0,
            wall_contact_time: last("wall.contact_time").unwrap_or_else(|| total(&wall.contact_iv)),
            wall_contacts: wall.wall_contacts,
            wall_contact_source: wall.source.to_string(),
            first_wall_contact_at: first_contact.or(wall.contact_iv.first().map(|iv| iv[0])),
            last_wall_contact_at: (0..n).rev().find(|&k| wall.contact[k]).map(|k| t[k]),
            full_rub: wall.full_rub_onset.is_some(),
            full_rub_onset: wall.full_rub_onset,
            full_rub_at_end: wall.full_rub_at_end,
            whirl_from: t[sp.i0],
            whirl_to: t[n - 1],
            whirl_rate: sp.whirl.rate,
            spin_rate: sp.whirl.spin,
            whirl_ratio: sp.whirl.ratio,
            backward_whirl: sp.whirl.ratio.map(|q| q < 0.0),
            rolling_ratio: -setup.r_disc / r0,
            omega_n: wn,
            passage_ratio: opts.passage_ratio,
            capture_ratio: opts.capture_ratio,
            max_speed_ratio: sp.max_speed_ratio,
            passage_at: sp.passage.at,
            reached_resonance: sp.passage.at.is_some(),
            passed_from: sp.passage.from,
            passed_resonance: sp.passage.passed,
            captured: sp.passage.captured,
            final_speed: sp.final_speed,
            final_speed_ratio: sp.final_speed.map(|w| w / wn),
            pin_impacts: loads.pin_impacts,
            pin_impacts_per_pin: loads.pin_impacts_per_pin,
            pin_force_max: loads.pin_force_max,
            lost_steps: loads.lost_steps,
            pin_force_peak: loads.pin_force_peak,
            pin_pressure_max: last("pin.pressure_max"),
            pin_yield_ratio: last("pin.yield_ratio"),
            pins_fixed: ins.pins_fixed,
            pins_target: ins.pins_target,
            pins_command_at: ins.pins_command_at,
            pins_inserted_at: ins.pins_inserted_at,
            pins_full_at: ins.pins_full_at,
            insertion_duration: pins.insertion_duration,
            pins_retract_command_at: ins.pins_retract_command_at,
            pins_retracted_at: ins.pins_retracted_at,
            pins_in_time: total(&pins.intervals),
            wall_contact_time_pins_in: pins.wall_while_in,
            pins_in_intervals: pins.intervals,
            wall_contact_time_after_pins_in: pins.wall_after.map(|w| w.0),
            wall_contacts_after_pins_in: pins.wall_after.map(|w| w.1),
            max_radius_after_pins_in: pins.wall_after.map(|w| w.2),
            alarm_first_at: alarm.first_at,
            alarm_count: alarm.count,
            alarm_time: alarm.time,
            alarm_resonance_first_at: alarm.resonance_first_at,
            alarm_position_first_at: alarm.position_first_at,
        })
    }
}

/// Wall contact time while the pins are in: one text for the field and its ensemble outcome.
const WHILE_PINS_IN: &str =
    "wall contact time while the pins are in (inside the intervals in which the pins \
report `inserted`), s: what the pins failed to prevent";

/// One line per metric the reports print, keyed by its field in [`Metrics`] or its name among
/// [`Metrics::events`] and [`Metrics::values`] (`metric:<key>` in an ensemble). The one place a
/// metric's meaning is written, beside the code that computes it; the reports render it through
/// [`definitions_table`]. `{name}` stands for a threshold of [`Options`] (see [`definition`]).
pub(crate) const DEFINITIONS: [(&str, &str); 29] = [
    ("reached_resonance", "Ω > {passage_ratio} ω_n at some recorded sample; the rotor may fall back below it later"),
    ("passage_at", "first recorded time with Ω > {passage_ratio} ω_n, s (– = never: reached_resonance is false)"),
    (
        "passed_resonance",
        "sustained passage: Ω > {passage_ratio} ω_n at every recorded sample of the end window ({end_window}), \
         i.e. the rotor is above it from the window's start or earlier to the end of the run",
    ),
    ("passed_from", "start of the last stretch with Ω > {passage_ratio} ω_n that lasts to the end of the run, s"),
    (
        "captured",
        "the run ends below the resonance: Ω < {capture_ratio} ω_n at the last recorded sample (a run neither \
         passed nor captured ends between the two thresholds, or above {passage_ratio} ω_n for less than the end window)",
    ),
    ("max_speed_ratio", "largest recorded Ω/ω_n"),
    ("final_speed_ratio", "Ω/ω_n at the last recorded sample"),
    ("final_speed", "Ω at the last recorded sample, rad/s"),
    (
        "max_radius",
        "largest distance of the disc centre from the bearing centre (the rotor's exact `r_max` when recorded, \
         else the largest sample); the runs table gives it in mm",
    ),
    ("max_radius_ratio", "max_radius / r0, with r0 = R_b − R_d the radial clearance: 1 = the disc reaches the wall"),
    (
        "wall_contact_time",
        "total time in wall contact, s: the rotor's exact `wall.contact_time` when recorded, else sample and hold \
         of the sampled contact flag",
    ),
    (
        "wall_contacts",
        "wall contact onsets: increase of the rotor's `impacts.wall` counter when recorded, else rising edges of \
         the sampled contact flag",
    ),
    ("wall_contact", "the disc touches the wall at least once (wall_contacts > 0)"),
    (
        "wall_contact_before_pins_in",
        "runs whose pins move: the first wall contact comes before the pins are in, or they never get in",
    ),
    ("wall_contact_after_pins_in", "wall_contact_time_after_pins_in > 0"),
    ("wall_contact_while_pins_in", "wall_contact_time_while_pins_in > 0: the disc touches the wall while the pins are in"),
    (
        "wall_contact_time_after_pins_in",
        "wall contact time from the first time the pins are in on, s, after a retraction too (fixed pins: the whole run)",
    ),
    ("wall_contact_time_while_pins_in", WHILE_PINS_IN),
    ("wall_contact_time_pins_in", WHILE_PINS_IN),
    (
        "full_rub",
        "full annular rub: some stretch of {rub_revolutions} whirl revolutions is near the wall (in contact, or \
         r ≥ {rub_radius_ratio} r0) for at least {rub_percent} % of its time",
    ),
    ("full_rub_onset", "start of the first full_rub stretch, s (no = never)"),
    (
        "whirl_ratio",
        "mean whirl rate over mean spin Ω over the end window ({end_window}); whirl is d/dt unwrap(atan2(y, x)) \
         weighted by r²; rolling on the wall without slip gives −R_d/r0",
    ),
    ("backward_whirl", "whirl_ratio < 0: over the end window the disc centre circulates against the spin"),
    ("pin_impacts", "pin contact onsets, all pins together: increase of the rotor's `impacts.pins` counter"),
    (
        "pin_force_max",
        "largest normal force on any pin over the run, N: the rotor's exact `pin.force_max` when recorded, else \
         the largest sampled `pin[i].force`",
    ),
    (
        "pin_pressure_max",
        "Hertz peak contact pressure of pin_force_max on the pin tip and the disc rim, Pa (the rotor's \
         `pin.pressure_max`; docs/model.md, contact stiffness)",
    ),
    (
        "pin_yield_ratio",
        "pin_pressure_max over the pressure of first yield, 1.60 × `rotor.pin.yield_strength`: above 1 the \
         contact yields (the rotor's `pin.yield_ratio`)",
    ),
    ("lost_steps", "steps the pin actuators lost, all pins together (last `pins.pin[i].lost_steps`): slipped by impacts, stalled against a load, or above the pull-out rate (docs/model.md, 4 and 4.1)"),
    (
        "pins_inserted_at",
        "first time the pins report `inserted` (else every protrusion at its target), s; fixed pins: in throughout",
    ),
];

/// A number of a definition: 6 significant decimals at most, so 0.9 · 100 prints as 90.
fn short(x: f64) -> String {
    format!("{}", (x * 1e6).round() / 1e6)
}

/// The definition of `key` with the thresholds of `opts` filled in; `None` if it has none.
pub(crate) fn definition(key: &str, opts: &Options) -> Option<String> {
    let text = DEFINITIONS.iter().find(|(k, _)| *k == key)?.1;
    let end_window = match opts.whirl_window {
        Some(w) => format!("the last {} s of the run", short(w)),
        None => format!("the last {} % of the run", short(100.0 * opts.whirl_fraction)),
    };
    let fills = [
        ("{passage_ratio}", short(opts.passage_ratio)),
        ("{capture_ratio}", short(opts.capture_ratio)),
        ("{end_window}", end_window),
        ("{rub_revolutions}", short(opts.rub_revolutions)),
        ("{rub_radius_ratio}", short(opts.rub_radius_ratio)),
        ("{rub_percent}", short(100.0 * opts.rub_fraction)),
    ];
    Some(fills.iter().fold(text.to_string(), |s, (from, to)| s.replace(from, to)))
}

/// The Markdown table "| Metric | Definition |": a row per (label, key), the label as the report
/// shows the metric. A key without a definition (a folder written by another version) says so.
pub(crate) fn definitions_table<'a>(
    rows: impl IntoIterator<Item = (String, &'a str)>,
    opts: &Options,
) -> String {
    let mut md = String::from("| Metric | Definition |\n|---|---|\n");
    for (label, key) in rows {
        let text = definition(key, opts).unwrap_or_else(|| "not defined by this version of pinstudy".into());
        md.push_str(&format!("| {} | {} |\n", label.replace('|', "\\|"), text.replace('|', "\\|")));
    }
    md
}

impl Metrics {
    /// The run's events, the Boolean outcomes of an ensemble, in the order it lists them
    /// (`None`: not measurable in this run). Each is defined in [`DEFINITIONS`].
    pub(crate) fn events(&self) -> Vec<(&'static str, Option<bool>)> {
        // Runs whose pins move: did the disc reach the wall before they were in (too slow)?
        let moving = self.pins_command_at.is_some() || self.pins_inserted_at.is_some();
        let before =
            self.first_wall_contact_at.is_some_and(|t| self.pins_inserted_at.is_none_or(|t_in| t < t_in));
        vec![
            ("passed_resonance", Some(self.passed_resonance)),
            ("reached_resonance", Some(self.reached_resonance)),
            ("captured", self.captured),
            ("wall_contact", Some(self.wall_contacts > 0)),
            ("wall_contact_before_pins_in", moving.then_some(before)),
            ("wall_contact_after_pins_in", self.wall_contact_time_after_pins_in.map(|t| t > 0.0)),
            ("wall_contact_while_pins_in", self.wall_contact_time_pins_in.map(|t| t > 0.0)),
            ("full_rub", Some(self.full_rub)),
            ("backward_whirl", self.backward_whirl),
        ]
    }

    /// The run's numbers, the numeric outcomes of an ensemble, in the order it lists them.
    pub(crate) fn values(&self) -> Vec<(&'static str, Option<f64>)> {
        vec![
            ("wall_contact_time", Some(self.wall_contact_time)),
            ("wall_contact_time_after_pins_in", self.wall_contact_time_after_pins_in),
            ("wall_contact_time_while_pins_in", self.wall_contact_time_pins_in),
            ("max_radius_ratio", Some(self.max_radius_ratio)),
            ("pin_impacts", self.pin_impacts.map(|n| n as f64)),
            ("pin_force_max", self.pin_force_peak),
            ("pin_pressure_max", self.pin_pressure_max),
            ("pin_yield_ratio", self.pin_yield_ratio),
            ("lost_steps", self.lost_steps.map(|n| n as f64)),
            ("pins_inserted_at", self.pins_inserted_at),
            ("final_speed_ratio", self.final_speed_ratio),
            ("final_speed", self.final_speed),
        ]
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Builds a table from (name, column) pairs; time first.
    pub(crate) fn table(cols: Vec<(&str, Vec<f64>)>) -> Table {
        let (names, cols): (Vec<String>, Vec<Vec<f64>>) =
            cols.into_iter().map(|(n, c)| (n.to_string(), c)).unzip();
        Table::from_columns(names, cols).unwrap()
    }

    fn times(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|k| k as f64 * dt).collect()
    }

    /// A synthetic run like S6/E1 without pins: the centre spirals out to r0 in forward whirl at
    /// the spin speed while Ω ramps through ω_n, then rolls backward on the wall at -R_d/r0 · Ω.
    /// Returns the table and the time of the first wall contact.
    pub(crate) fn spiral_then_backward_roll(setup: &Setup) -> (Table, f64) {
        let dt = 1e-3;
        let n = 20_001; // 20 s
        let t = times(n, dt);
        let r0 = setup.gap();
        let wn = setup.omega_n;
        let t_hit = 8.0;
        let (mut x, mut y, mut om, mut r, mut c) = (vec![], vec![], vec![], vec![], vec![]);
        let mut phi: f64 = 0.0;
        let mut imp = vec![];
        for &tk in &t {
            // Spin: linear ramp 0.2 ω_n → 1.1 ω_n to the hit, then held (captured: no passage).
            let w = if tk < t_hit { wn * (0.2 + 0.9 * tk / t_hit) } else { 1.1 * wn };
            let (rad, whirl) =
                if tk < t_hit { (r0 * (0.05 + 0.95 * tk / t_hit), w) } else { (r0, -setup.r_disc / r0 * w) };
            phi += whirl * dt;
            x.push(rad * phi.cos());
            y.push(rad * phi.sin());
            r.push(rad);
            om.push(w);
            let touching = tk >= t_hit;
            c.push(if touching { 1.0 } else { 0.0 });
            imp.push(if touching { 1.0 } else { 0.0 });
        }
        let tab = table(vec![
            ("time", t),
            ("rotor.x", x),
            ("rotor.y", y),
            ("rotor.r", r),
            ("rotor.omega", om),
            ("rotor.wall.contact", c),
            ("rotor.impacts.wall", imp),
        ]);
        (tab, t_hit)
    }

    #[test]
    fn the_plants_exact_accounts_win_over_decimated_samples() {
        // Sampled every 10 ms, the wall flag is never seen on: the impacts fall between samples.
        // The plant's accounts say 31 contacts of 0.5 ms each and a peak radius above r0.
        let setup = Setup::appendix_a().without_pins();
        let r0 = setup.gap();
        let t = times(101, 1e-2);
        let n = t.len();
        let x = vec![0.5 * r0; n];
        let y = vec![0.0; n];
        let acc: Vec<f64> = (0..n).map(|k| (k.min(31)) as f64 * 5e-4).collect();
        let r_max = vec![r0 * 1.001; n];
        let first = vec![0.0; n];
        let flag = vec![0.0; n];
        let tab = table(vec![
            ("time", t),
            ("rotor.x", x),
            ("rotor.y", y),
            ("rotor.wall.contact", flag),
            ("rotor.wall.contact_time", acc),
            ("rotor.r_max", r_max),
            ("rotor.wall.first_contact", first),
        ]);
        let m = Metrics::compute(&tab, &Layout::default(), &setup, &Options::default()).unwrap();
        assert_eq!(m.wall_contact_source, "wall.contact_time");
        assert!((m.wall_contact_time - 31.0 * 5e-4).abs() < 1e-15, "{}", m.wall_contact_time);
        assert_eq!(m.max_radius, r0 * 1.001);
        assert_eq!(m.first_wall_contact_at, Some(0.0));
    }

    #[test]
    fn circle_traversed_backward() {
        // r = 2 mm, whirl -3 rad/s against a spin of +10 rad/s: ratio -0.3.
        let t = times(10_001, 1e-3);
        let x: Vec<f64> = t.iter().map(|&s| 2e-3 * (-3.0 * s).cos()).collect();
        let y: Vec<f64> = t.iter().map(|&s| 2e-3 * (-3.0 * s).sin()).collect();
        let om = vec![10.0; t.len()];
        let tab = table(vec![("time", t), ("rotor.x", x), ("rotor.y", y), ("rotor.omega", om)]);
        let m =
            Metrics::compute(&tab, &Layout::default(), &Setup::appendix_a(), &Options::default()).unwrap();
        assert!((m.whirl_rate + 3.0).abs() < 1e-9, "{}", m.whirl_rate);
        assert!((m.whirl_ratio.unwrap() + 0.3).abs() < 1e-9);
        assert_eq!(m.backward_whirl, Some(true));
        assert!((m.max_radius - 2e-3).abs() < 1e-15);
        assert_eq!(m.wall_contact_source, "radius");
        assert_eq!(m.wall_contacts, 0);
        assert!(!m.full_rub);
        assert!((m.whirl_from - 9.0).abs() < 2e-3);
        // A forward window on a forward circle.
        let xf: Vec<f64> = tab.time().iter().map(|&s| 2e-3 * (5.0 * s).cos()).collect();
        let yf: Vec<f64> = tab.time().iter().map(|&s| 2e-3 * (5.0 * s).sin()).collect();
        let tab2 = table(vec![("time", tab.time().to_vec()), ("rotor.x", xf), ("rotor.y", yf)]);
        let w = whirl(&tab2, &Layout::default(), 2.0, 4.0).unwrap().unwrap();
        assert!((w.rate - 5.0).abs() < 1e-9 && w.spin.is_none() && w.ratio.is_none());
    }

    #[test]
    fn a_line_through_the_centre_does_not_whirl() {
        // x = y = A sin(ωt): a straight-line orbit; each pass through the centre flips atan2 by π.
        let t = times(10_001, 1e-3);
        let x: Vec<f64> = t.iter().map(|&s| 1e-3 * (14.0 * s + 0.1).sin()).collect();
        let y = x.clone();
        let om = vec![6.0; t.len()];
        let tab = table(vec![("time", t), ("rotor.x", x), ("rotor.y", y), ("rotor.omega", om)]);
        let m =
            Metrics::compute(&tab, &Layout::default(), &Setup::appendix_a(), &Options::default()).unwrap();
        assert!(m.whirl_ratio.unwrap().abs() < 1e-3, "{:?}", m.whirl_ratio);
    }

    #[test]
    fn contact_square_wave() {
        // Contact on for 0.2 s of every 1 s, starting at 0.5 s; 10 s; flag as the FMU writes it.
        let t = times(10_001, 1e-3);
        let c: Vec<f64> =
            (0..t.len()).map(|k| if k >= 500 && (k - 500) % 1000 < 200 { 1.0 } else { 0.0 }).collect();
        let x = vec![1e-3; t.len()];
        let y = vec![0.0; t.len()];
        let tab = table(vec![("time", t), ("rotor.x", x), ("rotor.y", y), ("rotor.wall.contact", c)]);
        let m =
            Metrics::compute(&tab, &Layout::default(), &Setup::appendix_a(), &Options::default()).unwrap();
        assert_eq!(m.wall_contact_source, "wall.contact");
        assert_eq!(m.wall_contacts, 10);
        assert!((m.wall_contact_time - 2.0).abs() < 1e-9, "{}", m.wall_contact_time);
        assert!((m.first_wall_contact_at.unwrap() - 0.5).abs() < 1e-12);
        assert!((m.last_wall_contact_at.unwrap() - 9.699).abs() < 1e-9);
        // A disc that does not move cannot whirl, so this is no annular rub.
        assert!(!m.full_rub);
    }

    #[test]
    fn spiral_then_backward_roll_metrics() {
        let setup = Setup::appendix_a().without_pins();
        let (tab, t_hit) = spiral_then_backward_roll(&setup);
        let m = Metrics::compute(&tab, &Layout::default(), &setup, &Options::default()).unwrap();
        assert!((m.max_radius - 5e-3).abs() < 1e-12);
        assert!((m.max_radius_ratio - 1.0).abs() < 1e-9);
        assert_eq!(m.wall_contacts, 1);
        assert!((m.first_wall_contact_at.unwrap() - t_hit).abs() < 1e-9);
        assert!((m.wall_contact_time - 12.0).abs() < 1e-6);
        // Rolling starts at the hit; the spiral before it is below 0.98 r0 until 7.83 s, and 3
        // whirl revolutions at the spiral's end take ~0.5 s, so the first rubbing window starts
        // a little before the hit.
        let onset = m.full_rub_onset.unwrap();
        assert!(m.full_rub && m.full_rub_at_end);
        assert!(onset > 7.5 && onset <= t_hit, "{onset}");
        assert!((m.whirl_ratio.unwrap() - (-10.0)).abs() < 1e-6, "{:?}", m.whirl_ratio);
        assert!((m.rolling_ratio + 10.0).abs() < 1e-12);
        assert_eq!(m.backward_whirl, Some(true));
        assert!(!m.passed_resonance && m.passage_at.is_none());
        assert!((m.max_speed_ratio.unwrap() - 1.1).abs() < 1e-9);
        assert!((m.final_speed_ratio.unwrap() - 1.1).abs() < 1e-9);
        assert!(m.pin_impacts_per_pin.is_empty() && !m.pins_fixed && m.pins_in_time == 0.0);
        assert!(m.wall_contact_time_after_pins_in.is_none());
    }

    #[test]
    fn passage_of_the_resonance() {
        // Ω = ω_n t/4: 1.5 ω_n first exceeded just after t = 6 s.
        let setup = Setup::appendix_a();
        let t = times(10_001, 1e-3);
        let om: Vec<f64> = t.iter().map(|&s| setup.omega_n * s / 4.0).collect();
        let z = vec![0.0; t.len()];
        let tab = table(vec![("time", t), ("rotor.x", z.clone()), ("rotor.y", z), ("rotor.omega", om)]);
        let m = Metrics::compute(&tab, &Layout::default(), &setup, &Options::default()).unwrap();
        assert!((m.passage_at.unwrap() - 6.0005).abs() < 1e-3, "{:?}", m.passage_at);
        assert!((m.max_speed_ratio.unwrap() - 2.5).abs() < 1e-9);
        assert!(m.passed_resonance);
        // Centred: no whirl, not backward.
        assert_eq!(m.whirl_rate, 0.0);
        assert_eq!(m.backward_whirl, Some(false));
    }

    #[test]
    fn pins_insert_retract_alarm_and_impacts() {
        // Command at 1 s, one 6.25 µm step per 10 ms to 280 steps (1.75 mm ≥ 1.1 L_min) by
        // 3.8 s, retract command at 6 s, back at 0 by 8.8 s. Pin 2 is hit three times.
        let setup = Setup::appendix_a();
        let step = 6.25e-6;
        let t = times(10_001, 1e-3);
        // Integer sample indices keep the edges off floating-point ties.
        let steps = |s: f64| -> f64 {
            let k = (s * 1e3).round() as i64;
            let up = ((k - 1000) / 10).clamp(0, 280);
            let down = ((k - 6000) / 10).clamp(0, 280);
            (if k < 6000 { up } else { 280 - down }) as f64
        };
        let p: Vec<f64> = t.iter().map(|&s| steps(s) * step).collect();
        let inserted: Vec<f64> = t.iter().map(|&s| if steps(s) >= 280.0 { 1.0 } else { 0.0 }).collect();
        let cmd: Vec<f64> = t
            .iter()
            .map(|&s| {
                if (1.0..1.01).contains(&s) {
                    1.0
                } else if s >= 6.0 {
                    -1.0
                } else {
                    0.0
                }
            })
            .collect();
        let alarm: Vec<f64> = t
            .iter()
            .map(|&s| if (0.9..5.0).contains(&s) || (7.0..7.5).contains(&s) { 1.0 } else { 0.0 })
            .collect();
        let alarm_res: Vec<f64> =
            t.iter().map(|&s| if (0.9..5.0).contains(&s) { 1.0 } else { 0.0 }).collect();
        let hit = |s: f64| [2.0, 2.5, 4.0].iter().any(|h| (s - h).abs() < 0.0015);
        let f2: Vec<f64> = t.iter().map(|&s| if hit(s) { 1e3 } else { 0.0 }).collect();
        let z = vec![0.0; t.len()];
        let imp: Vec<f64> =
            t.iter().map(|&s| [2.0, 2.5, 4.0].iter().filter(|&&h| s > h - 0.0015).count() as f64).collect();
        // Wall contacts at 0.5 s (before insertion), 5 s (pins in) and 9 s (after they are
        // retracted at 8.8 s).
        let c: Vec<f64> = t
            .iter()
            .map(|&s| {
                let on = (0.5..0.6).contains(&s) || (5.0..5.05).contains(&s) || (9.0..9.1).contains(&s);
                if on {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        let x: Vec<f64> = t.iter().map(|&s| if s > 4.5 { 2e-3 } else { 1e-3 }).collect();
        let mut cols =
            vec![("time", t.clone()), ("rotor.x", x), ("rotor.y", z.clone()), ("rotor.wall.contact", c)];
        let names: Vec<String> = (1..=4).map(|i| format!("pins.pin[{i}].protrusion")).collect();
        let fnames: Vec<String> = (1..=4).map(|i| format!("rotor.pin[{i}].force")).collect();
        for i in 0..4 {
            cols.push((names[i].as_str(), p.clone()));
            cols.push((fnames[i].as_str(), if i == 1 { f2.clone() } else { z.clone() }));
        }
        cols.extend([
            ("rotor.impacts.pins", imp),
            ("pins.inserted", inserted),
            ("controller.command", cmd),
            ("controller.alarm", alarm),
            ("controller.alarm.resonance", alarm_res),
        ]);
        let tab = table(cols);
        let m = Metrics::compute(&tab, &Layout::default(), &setup, &Options::default()).unwrap();
        assert_eq!(m.pins_command_at, Some(1.0));
        assert!((m.pins_inserted_at.unwrap() - 3.8).abs() < 1e-9, "{:?}", m.pins_inserted_at);
        assert!((m.pins_full_at.unwrap() - 3.8).abs() < 1e-9);
        assert!((m.insertion_duration.unwrap() - 2.8).abs() < 1e-9);
        assert!((m.pins_retract_command_at.unwrap() - 6.0).abs() < 1e-9);
        assert!((m.pins_retracted_at.unwrap() - 8.8).abs() < 1e-9, "{:?}", m.pins_retracted_at);
        assert!((m.pins_in_time - 2.21).abs() < 1e-9, "{}", m.pins_in_time);
        assert_eq!(m.pins_in_intervals.len(), 1);
        assert_eq!(m.pin_impacts_per_pin, vec![0, 3, 0, 0]);
        assert_eq!(m.pin_impacts, Some(3));
        assert_eq!(m.pin_force_max[1], 1e3);
        assert_eq!(m.wall_contacts, 3);
        assert_eq!(m.wall_contacts_after_pins_in, Some(2));
        assert!((m.wall_contact_time_after_pins_in.unwrap() - 0.15).abs() < 1e-9);
        // the contact at 5 s falls inside the pins-in interval [3.8, 6.01]
        let w = m.wall_contact_time_pins_in.unwrap();
        assert!((w - 0.05).abs() < 1e-9, "{w}");
        assert!((m.max_radius_after_pins_in.unwrap() - 2e-3).abs() < 1e-15);
        assert!((m.alarm_first_at.unwrap() - 0.9).abs() < 1e-9);
        assert_eq!(m.alarm_count, Some(2));
        assert!((m.alarm_time.unwrap() - 4.6).abs() < 1e-9);
        assert!((m.alarm_resonance_first_at.unwrap() - 0.9).abs() < 1e-9);
        assert_eq!(m.alarm_position_first_at, None);
        assert!(!m.pins_fixed);
    }

    #[test]
    fn fixed_pins_are_in_for_the_whole_run() {
        let t = times(101, 0.01);
        let z = vec![0.0; t.len()];
        let tab = table(vec![("time", t), ("rotor.x", z.clone()), ("rotor.y", z)]);
        let m =
            Metrics::compute(&tab, &Layout::default(), &Setup::appendix_a(), &Options::default()).unwrap();
        assert!(m.pins_fixed);
        assert!((m.pins_in_time - 1.0).abs() < 1e-12);
        assert_eq!(m.pins_inserted_at, None);
        assert_eq!(m.wall_contact_time_after_pins_in, Some(0.0));
    }

    #[test]
    fn setup_geometry_matches_physics_md() {
        let s = Setup::appendix_a();
        let (pin, corner) = s.free_bounds(s.protrusion.unwrap()).unwrap();
        assert!((pin - 3.25141e-3).abs() < 1e-8 && (corner - 4.75849e-3).abs() < 1e-8, "{pin} {corner}");
        assert!((s.omega_n / TAU - 2.229047).abs() < 1e-6);
        assert!(Setup::appendix_a().without_pins().free_bounds(0.0).is_none());
        assert_eq!(Setup::rig().resonances().len(), 2);
    }

    #[test]
    fn wrap_and_unwrap() {
        assert_eq!(wrapped(-PI), PI);
        assert!((wrapped(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        let a: Vec<f64> = (0..100).map(|k| -0.3 * k as f64).collect();
        let (x, y): (Vec<f64>, Vec<f64>) = a.iter().map(|p| (p.cos(), p.sin())).unzip();
        let u = unwrapped_angle(&x, &y);
        assert!((u[99] - a[99]).abs() < 1e-9);
    }

    #[test]
    fn errors_name_the_missing_column() {
        let tab = table(vec![("time", vec![0.0, 1.0]), ("rotor.x", vec![0.0, 0.0])]);
        let e =
            Metrics::compute(&tab, &Layout::default(), &Setup::default(), &Options::default()).unwrap_err();
        assert!(e.to_string().contains("rotor.y"), "{e}");
    }
}

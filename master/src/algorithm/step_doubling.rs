//! Error-controlled co-simulation by step doubling with rollback ("adaptive").
//!
//! Each macro step H from t is taken twice from the same saved FMU states: once as one
//! Gauss-Seidel step of H, once as two of H/2. The difference of the connected Real values at
//! t + H estimates the coupling error of the coarse step (a zero-order hold of the inputs is a
//! first-order method: the local error goes as H², and the two results differ by about half
//! of it). Weighted like an ODE solver's, `|y_H - y_H/2| / (atol + rtol |y|)` per value, its
//! largest entry is the step's error. A step with error at most 1 keeps the finer (two half
//! steps) result; a larger one is rolled back and retried with a smaller H. H follows a PI
//! controller (Gustafsson's, the exponents for local order 2) within [h_min, h_max], and every
//! communication point the run needs is hit exactly: the output grid (each `advance`), and
//! the `sync` period (a sampled controller's) inside it.
//!
//! MASTERSIM's variable-step algorithm is the model (its MathAlgorithms page: step doubling on
//! the coupling variables, FMU states for the rollback); the difference is the PI controller
//! and the per-connection tolerances.

use super::gauss_seidel::GaussSeidel;
use super::interface::{Coupled, CouplingAlgorithm, Statistics, SystemStep};
use crate::error::Result;
use std::time::Instant;

/// The error test's settings (`[experiment.adaptive]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AdaptiveSettings {
    /// Relative and absolute tolerance of every connected Real value.
    pub rtol: f64,
    /// Absolute tolerance of every connected Real value.
    pub atol: f64,
    /// Per source variable (`instance.variable`): its own (rtol, atol).
    pub tolerances: Vec<(String, f64, f64)>,
    /// Bounds of the macro step (a step never passes an output point either).
    pub h_min: f64,
    /// Largest macro step (`None`: the output interval).
    pub h_max: Option<f64>,
    /// A period the macro steps must land on (a sampled controller's), from the start.
    pub sync: Option<f64>,
}

impl Default for AdaptiveSettings {
    fn default() -> Self {
        AdaptiveSettings {
            rtol: 1e-3,
            atol: 1e-6,
            tolerances: Vec::new(),
            h_min: 1e-9,
            h_max: None,
            sync: None,
        }
    }
}

/// The PI controller's exponents for a local error of order 2 (err ~ H^2), as Hairer-Wanner
/// II.4 give them (0.7/k, 0.4/k), and its bounds.
const ALPHA: f64 = 0.7 / 2.0;
const BETA: f64 = 0.4 / 2.0;
const SAFETY: f64 = 0.9;
const GROW_MAX: f64 = 2.0;
const SHRINK_MIN: f64 = 0.2;

pub struct StepDoubling {
    base: GaussSeidel,
    settings: AdaptiveSettings,
    start: f64,
    /// The next macro step to try.
    h: f64,
    /// The previous accepted step's error (the controller's I part), floored.
    err_old: f64,
    /// Per coupled value: (rtol, atol), built at the first step.
    weights: Vec<(f64, f64)>,
    weighted: bool,
    y_coarse: Vec<f64>,
    y_fine: Vec<f64>,
    stats: Statistics,
    n_instances: u64,
}

impl StepDoubling {
    pub fn new(order: Vec<usize>, settings: AdaptiveSettings, start: f64, step: f64) -> StepDoubling {
        let h = settings.h_max.unwrap_or(step).min(step);
        let n_instances = order.len() as u64;
        StepDoubling {
            base: GaussSeidel { order },
            settings,
            start,
            h,
            err_old: 1e-4,
            weights: Vec::new(),
            weighted: false,
            y_coarse: Vec::new(),
            y_fine: Vec::new(),
            stats: Statistics { h_min: f64::INFINITY, ..Default::default() },
            n_instances,
        }
    }

    fn weights_for(&mut self, sys: &dyn Coupled) {
        let s = &self.settings;
        self.weights = (sys.coupled_names().iter())
            .map(|n| s.tolerances.iter().find(|(m, ..)| m == n).map_or((s.rtol, s.atol), |&(_, r, a)| (r, a)))
            .collect();
    }

    /// The weighted error of the coarse result against the fine one; a value that is not finite
    /// in either is an infinite error (a step that produced it is never accepted as small).
    fn error(&self) -> f64 {
        (self.y_coarse.iter().zip(&self.y_fine).zip(&self.weights))
            .map(|((a, b), (rtol, atol))| {
                let e = (a - b).abs() / (atol + rtol * a.abs().max(b.abs()));
                if e.is_finite() {
                    e
                } else {
                    f64::INFINITY
                }
            })
            .fold(0.0, f64::max)
    }

    /// The next point the steps must land on after `t`, at most `t_next`.
    fn target(&self, t: f64, t_next: f64) -> f64 {
        match self.settings.sync {
            Some(p) => {
                // The next multiple of the period strictly after t (to a relative 1e-9).
                let k = ((t - self.start) / p * (1.0 + 1e-12)).floor() + 1.0;
                let s = self.start + k * p;
                if s < t_next - 1e-9 * p {
                    s
                } else {
                    t_next
                }
            }
            None => t_next,
        }
    }

    /// One macro step from the saved point at `t` by `h`, both ways; the system is left at
    /// the fine result. `Some` when an instance ended the run.
    fn attempt(&mut self, sys: &mut dyn Coupled, t: f64, h: f64) -> Result<Option<SystemStep>> {
        self.stats.fmu_steps += self.n_instances;
        let coarse = self.base.advance(sys, t + h)?;
        sys.coupled_reals(&mut self.y_coarse);
        sys.restore()?;
        // An end the coarse step met is met again by the fine steps, which the run keeps.
        for t_half in [t + 0.5 * h, t + h] {
            self.stats.fmu_steps += self.n_instances;
            if let end @ SystemStep::Terminated { .. } = self.base.advance(sys, t_half)? {
                return Ok(Some(end));
            }
        }
        if let SystemStep::Terminated { .. } = coarse {
            // The coarse step ended early but the fine ones did not: not an end of the run,
            // and not a step to compare (its values are at another time).
            self.y_coarse.clone_from(&self.y_fine);
        }
        sys.coupled_reals(&mut self.y_fine);
        Ok(None)
    }
}

impl CouplingAlgorithm for StepDoubling {
    fn advance(&mut self, sys: &mut dyn Coupled, t_next: f64) -> Result<SystemStep> {
        if !self.weighted {
            self.weights_for(sys);
            self.weighted = true;
        }
        loop {
            let t = sys.time();
            if t >= t_next - 1e-12 * t_next.abs().max(1.0) {
                sys.set_time(t_next);
                return Ok(SystemStep::Done);
            }
            let target = self.target(t, t_next);
            let span = target - t;
            let h_max = self.settings.h_max.unwrap_or(f64::INFINITY);
            // Land on the target exactly, and never leave a sliver before it: stretch the step
            // to the target, or halve the span where that would pass h_max.
            let mut h = self.h.min(span);
            if span - h < 0.25 * h {
                h = if span <= h_max { span } else { 0.5 * span };
            }
            let cut = h < self.h;
            sys.save()?;
            loop {
                let began = Instant::now();
                if let Some(end) = self.attempt(sys, t, h)? {
                    return Ok(end);
                }
                let err = self.error();
                let at_floor = h <= self.settings.h_min;
                if err <= 1.0 || at_floor {
                    self.stats.accepted += 1;
                    self.stats.forced += (err > 1.0) as u64;
                    self.stats.h_min = self.stats.h_min.min(h);
                    self.stats.h_max = self.stats.h_max.max(h);
                    self.stats.max_error = self.stats.max_error.max(err);
                    // A step cut short to land on a target speaks for the step it was cut from:
                    // its error scaled as H^2 to that one, the controller's proposal from there.
                    let (base, e) = if cut { (self.h, err * (self.h / h).powi(2)) } else { (h, err) };
                    let e = e.max(1e-10);
                    let fac = SAFETY * e.powf(-ALPHA) * self.err_old.powf(BETA);
                    self.err_old = e;
                    self.h = (base * fac.clamp(SHRINK_MIN, GROW_MAX)).clamp(self.settings.h_min, h_max);
                    sys.set_time(t + h);
                    break;
                }
                self.stats.rejected += 1;
                sys.restore()?;
                h = (h * (SAFETY * err.powf(-0.5)).max(SHRINK_MIN)).max(self.settings.h_min);
                self.h = h;
                self.stats.rollback_s += began.elapsed().as_secs_f64();
            }
        }
    }

    fn statistics(&self) -> Option<Statistics> {
        Some(self.stats.clone())
    }
}

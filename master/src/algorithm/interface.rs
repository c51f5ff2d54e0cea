//! What a coupling algorithm sees of the system it steps ([`Coupled`]), and what it is
//! ([`CouplingAlgorithm`]): the seam between the system (instances, connections, recorded
//! values) and the way it is advanced in time, as libcosim's `algorithm` interface is.

use crate::error::Result;
use serde::Serialize;

/// How a step of the whole system went.
#[derive(Debug, Clone, PartialEq)]
pub enum SystemStep {
    /// Every instance completed the step.
    Done,
    /// An instance returned fmi2Discard and reports fmi2Terminated (FMI 3.0: terminateSimulation):
    /// a clean early end, at `time`, its last successful time (the step's start when it does
    /// not report one).
    Terminated {
        /// The instance that asked to end.
        instance: String,
        /// Where the system ended.
        time: f64,
    },
}

/// The system as an algorithm drives it. Instances are numbered as in the study; every
/// operation keeps the system's caches (the outputs read after each step, the inputs last set)
/// consistent, so an algorithm composes them freely.
pub trait Coupled {
    /// The current communication point.
    fn time(&self) -> f64;
    /// Move the current communication point (after every instance stepped to it).
    fn set_time(&mut self, t: f64);
    /// Number of instances.
    fn instance_count(&self) -> usize;
    /// Set instance `i`'s connected inputs from the outputs read after their sources' last
    /// steps.
    fn feed(&mut self, i: usize) -> Result<()>;
    /// Jacobi's first half: take instance `i`'s input values from the outputs, set nothing.
    fn gather(&mut self, i: usize) -> Result<()>;
    /// Jacobi's second half: set the values [`Coupled::gather`] took for instance `i`.
    fn put_gathered(&mut self, i: usize) -> Result<()>;
    /// One doStep of instance `i` from `t` by `h`, then the read of its outputs; `Some` when
    /// the instance ended the run.
    fn step_and_read(&mut self, i: usize, t: f64, h: f64) -> Result<Option<SystemStep>>;
    /// Save every instance's FMU state and the system's caches (one rollback point).
    fn save(&mut self) -> Result<()>;
    /// Return to the last [`Coupled::save`]d point.
    fn restore(&mut self) -> Result<()>;
    /// The Real values the connections carry (their sources' outputs read after the last
    /// step), in a fixed order, into `out`.
    fn coupled_reals(&self, out: &mut Vec<f64>);
    /// `instance.variable` of each value of [`Coupled::coupled_reals`], in its order.
    fn coupled_names(&self) -> Vec<String>;
}

/// A way to advance a coupled system from one communication point to the next.
pub trait CouplingAlgorithm: Send {
    /// Advance `sys` from its time to `t_next` exactly: a communication point the run needs
    /// (the output grid). The system's time is `t_next` afterwards unless an instance ended
    /// the run.
    fn advance(&mut self, sys: &mut dyn Coupled, t_next: f64) -> Result<SystemStep>;

    /// What the run took, for summary.json (the fixed-step algorithms have nothing to add).
    fn statistics(&self) -> Option<Statistics> {
        None
    }
}

/// What an error-controlled run took (summary.json's `coupling`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Statistics {
    /// Macro steps accepted (each made of two half steps).
    pub accepted: u64,
    /// Macro steps refused by the error test and retried with a smaller step.
    pub rejected: u64,
    /// doStep calls over all instances (three per attempt and instance), the rejected
    /// attempts included.
    pub fmu_steps: u64,
    /// Smallest and largest accepted macro step.
    pub h_min: f64,
    /// Largest accepted macro step.
    pub h_max: f64,
    /// Largest weighted error estimate of an accepted step (at most 1 unless the step was at
    /// `h_min`).
    pub max_error: f64,
    /// Accepted steps taken at `h_min` with an error above 1 (the tolerance was not met there).
    pub forced: u64,
    /// Wall time spent in rejected attempts (their steps and the restore after them; the
    /// restore between the coarse and the fine steps of every attempt is not counted).
    pub rollback_s: f64,
}

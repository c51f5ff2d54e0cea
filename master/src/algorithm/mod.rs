//! The coupling algorithms and how a study chooses one. Each is a [`CouplingAlgorithm`] over the
//! system's [`Coupled`] view, in a file of its own: fixed-step [`GaussSeidel`] and [`Jacobi`],
//! and error-controlled step doubling with rollback ([`StepDoubling`], `"adaptive"`). A new
//! algorithm is a new file and a line in [`build`].

mod gauss_seidel;
mod interface;
mod jacobi;
mod step_doubling;

pub use gauss_seidel::GaussSeidel;
pub use interface::{Coupled, CouplingAlgorithm, Statistics, SystemStep};
pub use jacobi::Jacobi;
pub use step_doubling::{AdaptiveSettings, StepDoubling};

/// The study's `experiment.algorithm`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Algorithm {
    /// Instances step one after another; each sees the outputs its predecessors in the order
    /// just computed for the new time.
    GaussSeidel,
    /// All inputs are set from the outputs at the start of the step, then all instances step.
    Jacobi,
    /// Gauss-Seidel macro steps of a variable size, error-controlled by step doubling, with
    /// rollback through FMU states (`StepDoubling`).
    Adaptive,
}

impl Algorithm {
    /// The study-file name.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::GaussSeidel => "gauss-seidel",
            Algorithm::Jacobi => "jacobi",
            Algorithm::Adaptive => "adaptive",
        }
    }
}

/// The algorithm a run uses: `order` is the Gauss-Seidel order, `start` and `step` the run's
/// start and output grid.
pub fn build(
    choice: Algorithm,
    order: &[usize],
    settings: &AdaptiveSettings,
    start: f64,
    step: f64,
) -> Box<dyn CouplingAlgorithm> {
    match choice {
        Algorithm::GaussSeidel => Box::new(GaussSeidel { order: order.to_vec() }),
        Algorithm::Jacobi => Box::new(Jacobi),
        Algorithm::Adaptive => Box::new(StepDoubling::new(order.to_vec(), settings.clone(), start, step)),
    }
}

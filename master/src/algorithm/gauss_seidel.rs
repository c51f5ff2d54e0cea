//! Fixed-step Gauss-Seidel: the instances step one after another in a given order, each seeing
//! the outputs its predecessors just computed for the new time.

use super::interface::{Coupled, CouplingAlgorithm, SystemStep};
use crate::error::Result;

/// Gauss-Seidel in `order` (every instance once).
pub struct GaussSeidel {
    pub order: Vec<usize>,
}

impl CouplingAlgorithm for GaussSeidel {
    #[inline]
    fn advance(&mut self, sys: &mut dyn Coupled, t_next: f64) -> Result<SystemStep> {
        let t = sys.time();
        let h = t_next - t;
        for &i in &self.order {
            sys.feed(i)?;
            if let Some(end) = sys.step_and_read(i, t, h)? {
                return Ok(end);
            }
        }
        sys.set_time(t_next);
        Ok(SystemStep::Done)
    }
}

//! Fixed-step Jacobi: every input is set from the outputs at the start of the step, then every
//! instance steps.

use super::interface::{Coupled, CouplingAlgorithm, SystemStep};
use crate::error::Result;

pub struct Jacobi;

impl CouplingAlgorithm for Jacobi {
    #[inline]
    fn advance(&mut self, sys: &mut dyn Coupled, t_next: f64) -> Result<SystemStep> {
        let t = sys.time();
        let h = t_next - t;
        let n = sys.instance_count();
        // Gather every input before anything is set: a String source, read live, would
        // otherwise see this step's inputs through direct feedthrough.
        for i in 0..n {
            sys.gather(i)?;
        }
        for i in 0..n {
            sys.put_gathered(i)?;
        }
        for i in 0..n {
            if let Some(end) = sys.step_and_read(i, t, h)? {
                return Ok(end);
            }
        }
        sys.set_time(t_next);
        Ok(SystemStep::Done)
    }
}

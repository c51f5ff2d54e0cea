//! The FMU states an instance made (get FMU state, deserialize FMU state), by handle.

use std::collections::HashMap;

/// States by the address of their box: the handle handed out as `fmi2FMUstate`/`fmi3FMUState`
/// is that address, used as a key only (never dereferenced), so a stale or foreign pointer is
/// refused by the lookup.
pub struct States<C>(HashMap<usize, Box<C>>);

impl<C> Default for States<C> {
    fn default() -> Self {
        States(HashMap::new())
    }
}

impl<C> States<C> {
    /// Keep `state` and return its handle: unique among the live states and never 0.
    pub fn adopt(&mut self, state: C) -> usize {
        let state = Box::new(state);
        let p = &*state as *const C as usize;
        self.0.insert(p, state);
        p
    }

    /// A state made by this instance and not yet freed.
    pub fn get_mut(&mut self, p: usize) -> Result<&mut C, String> {
        self.0.get_mut(&p).map(|b| &mut **b).ok_or_else(|| not_ours(p))
    }

    /// Free a state made by this instance.
    pub fn free(&mut self, p: usize) -> Result<(), String> {
        self.0.remove(&p).map(drop).ok_or_else(|| not_ours(p))
    }
}

impl<C: Clone> States<C> {
    /// Get FMU state: `now` kept as a new state, or written over `into` (one of ours).
    pub fn save(&mut self, now: &C, into: Option<usize>) -> Result<usize, String> {
        match into {
            None => Ok(self.adopt(now.clone())),
            Some(p) => {
                *self.get_mut(p)? = now.clone();
                Ok(p)
            }
        }
    }

    /// Set FMU state: a copy of state `p`.
    pub fn copy(&self, p: usize) -> Result<C, String> {
        self.0.get(&p).map(|b| (**b).clone()).ok_or_else(|| not_ours(p))
    }
}

#[cold]
fn not_ours(p: usize) -> String {
    format!("FMU state {p:#x} was not created by this instance or was already freed")
}

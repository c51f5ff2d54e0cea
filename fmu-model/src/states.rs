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

#[cold]
fn not_ours(p: usize) -> String {
    format!("FMU state {p:#x} was not created by this instance or was already freed")
}

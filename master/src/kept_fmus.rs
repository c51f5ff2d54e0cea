//! FMUs loaded once per sweep worker and reused by its cases ([`KeptFmus`]).

use crate::error::{Error, Result};
use crate::instance::Fmu;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tempfile::TempDir;

/// FMUs loaded by one sweep worker and reused by its cases one after another: each case
/// instantiates and frees its own instances in the same library, as FMI 2.0 allows. Not kept:
/// an FMU that says `canBeInstantiatedOnlyOncePerProcess` (loaded afresh for every instance),
/// and one whose instance failed fatally (FMI 2.0 holds all its instances corrupt). Workers
/// never share one, so a library is only ever used by one thread at a time; the kept FMUs
/// live in the worker's own folder, not in a case's.
#[derive(Debug)]
pub struct KeptFmus {
    dir: Arc<TempDir>,
    /// Archive -> its loaded FMU, and how many folders were made in `dir`.
    map: std::sync::Mutex<(HashMap<PathBuf, Arc<Fmu>>, usize)>,
}

impl KeptFmus {
    /// None kept yet, in a fresh scratch folder.
    pub fn new() -> Result<KeptFmus> {
        let dir = crate::output::scratch_dir("kept")?;
        Ok(KeptFmus { dir: Arc::new(dir), map: Default::default() })
    }

    /// How many FMUs are kept.
    pub fn len(&self) -> usize {
        self.map.lock().map_or(0, |m| m.0.len())
    }

    /// Whether no FMU is kept.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The kept FMU of `archive`, unless it is poisoned (then it is dropped).
    pub fn get(&self, archive: &Path) -> Option<Arc<Fmu>> {
        let mut m = self.map.lock().ok()?;
        match m.0.get(archive) {
            Some(f) if f.is_poisoned() => {
                m.0.remove(archive);
                None
            }
            other => other.cloned(),
        }
    }

    /// A new folder to load an FMU into, and the guard that keeps it.
    pub(crate) fn place(&self, name: &str) -> Result<(PathBuf, Arc<TempDir>)> {
        let mut m = self.map.lock().map_err(|_| Error::Internal("kept FMUs poisoned".into()))?;
        m.1 += 1;
        Ok((self.dir.path().join(format!("{}-{name}", m.1)), self.dir.clone()))
    }

    pub(crate) fn keep(&self, archive: &Path, fmu: &Arc<Fmu>) {
        if let Ok(mut m) = self.map.lock() {
            m.0.insert(archive.to_path_buf(), fmu.clone());
        }
    }
}

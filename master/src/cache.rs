//! What a sweep keeps between its cases so that it does not redo work: archives inflated once
//! ([`UnpackCache`], copied for each case) and FMUs loaded once per worker ([`KeptFmus`]).

use crate::archive::{self, Limits};
use crate::error::{Error, Result};
use crate::instance::Fmu;
use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tempfile::TempDir;

/// Archives inflated once and copied for every use. A sweep gives each case its own copy of
/// every FMU (no shared files, no shared loaded library: `dlopen` of one path twice returns
/// the same library), and a plain file copy costs a fraction of inflating the archive again.
#[derive(Debug)]
pub struct UnpackCache {
    dir: tempfile::TempDir,
    /// Archive path -> its inflated tree inside `dir`, and how many folders were made (the
    /// next one's name: a failed unpack's folder is removed, its name not reused).
    trees: std::sync::Mutex<(HashMap<PathBuf, PathBuf>, usize)>,
}

impl UnpackCache {
    /// An empty cache in a fresh scratch folder.
    pub fn new() -> Result<UnpackCache> {
        let dir = crate::output::scratch_dir("cache")?;
        Ok(UnpackCache { dir, trees: Default::default() })
    }

    /// The same as [`archive::unpack`] into `dest`, inflating `archive` only on its first use.
    pub fn unpack(&self, archive: &Path, dest: &Path, limits: &Limits) -> Result<()> {
        let tree = {
            let mut guard = self.trees.lock().map_err(|_| Error::Internal("unpack cache poisoned".into()))?;
            let (trees, made) = &mut *guard;
            match trees.get(archive) {
                Some(t) => t.clone(),
                None => {
                    let t = self.dir.path().join(made.to_string());
                    *made += 1;
                    fs::create_dir(&t).map_err(|e| Error::io(format!("creating {}", t.display()), e))?;
                    if let Err(e) = archive::unpack(archive, &t, limits) {
                        let _ = fs::remove_dir_all(&t);
                        return Err(e);
                    }
                    trees.insert(archive.to_path_buf(), t.clone());
                    t
                }
            }
        };
        copy_tree(&tree, dest)
    }
}

/// Copies the files and folders under `from` into `to` (which exists).
fn copy_tree(from: &Path, to: &Path) -> Result<()> {
    let entries = fs::read_dir(from).map_err(|e| Error::io(format!("reading {}", from.display()), e))?;
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(format!("reading {}", from.display()), e))?;
        let (src, dst) = (entry.path(), to.join(entry.file_name()));
        let kind = entry.file_type().map_err(|e| Error::io(format!("reading {}", src.display()), e))?;
        if kind.is_dir() {
            fs::create_dir(&dst).map_err(|e| Error::io(format!("creating {}", dst.display()), e))?;
            copy_tree(&src, &dst)?;
        } else {
            fs::copy(&src, &dst).map_err(|e| Error::io(format!("copying to {}", dst.display()), e))?;
        }
    }
    Ok(())
}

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

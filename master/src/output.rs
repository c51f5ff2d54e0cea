//! The output folder of a study: what ran there (a manifest and a copy of the study), a lock
//! so that one master writes it at a time, files that appear only when whole, and the
//! temporary folders of masters that were killed.
//!
//! A folder holds the results of one study with one set of FMUs: a run of another study, or
//! of the same study with changed FMUs, is refused (exit 2) unless `--force` empties the
//! folder first. Shards and resumed runs of the same study share it.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

pub const MANIFEST: &str = "manifest.json";
pub const STUDY_COPY: &str = "study.toml";
const LOCK: &str = ".cosim.lock";

/// What produced a folder's results.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    pub study: String,
    /// SHA-256 of the study file's text.
    pub study_sha256: String,
    /// Instance name -> SHA-256 of its `.fmu`.
    pub fmus: BTreeMap<String, String>,
    pub cases: usize,
    /// The master that ran it (`cosim` version).
    pub tool: String,
    /// The study file as given, for messages and to resolve its relative paths again.
    pub study_file: PathBuf,
}

impl Manifest {
    pub fn new(
        study: &str,
        study_file: &Path,
        study_text: &str,
        fmus: &[(String, PathBuf)],
        cases: usize,
    ) -> Result<Manifest> {
        let mut hashes = BTreeMap::new();
        for (name, path) in fmus {
            let bytes =
                std::fs::read(path).map_err(|e| Error::io(format!("reading {}", path.display()), e))?;
            hashes.insert(name.clone(), hex(&Sha256::digest(&bytes)));
        }
        Ok(Manifest {
            study: study.to_string(),
            study_sha256: hex(&Sha256::digest(study_text.as_bytes())),
            fmus: hashes,
            cases,
            tool: format!("cosim {}", env!("CARGO_PKG_VERSION")),
            study_file: study_file.to_path_buf(),
        })
    }

    pub fn read(dir: &Path) -> Result<Option<Manifest>> {
        let p = dir.join(MANIFEST);
        match std::fs::read_to_string(&p) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .map_err(|e| Error::Usage(format!("{}: not a manifest of cosim: {e}", p.display()))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(Error::io(format!("reading {}", p.display()), e)),
        }
    }

    /// Why `other` did not produce the same results, if it did not. The tool version and the
    /// study file's path may differ (a cluster's shards see other paths).
    pub fn difference(&self, other: &Manifest) -> Option<String> {
        if self.study_sha256 != other.study_sha256 {
            return Some(format!(
                "the study differs (`{}` vs `{}`)",
                self.study_file.display(),
                other.study_file.display()
            ));
        }
        if self.fmus != other.fmus {
            let changed: Vec<&String> = self
                .fmus
                .keys()
                .chain(other.fmus.keys())
                .filter(|k| self.fmus.get(*k) != other.fmus.get(*k))
                .collect();
            return Some(format!(
                "the FMU of {} differs",
                changed.first().map_or("an instance", |s| s.as_str())
            ));
        }
        None
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// An output folder opened for writing: locked until dropped.
#[derive(Debug)]
pub struct OutputDir {
    pub path: PathBuf,
    _lock: File,
}

impl OutputDir {
    /// Creates or reuses `path` for a run described by `manifest`. `force` empties a folder
    /// that holds anything else; otherwise such a folder is refused.
    pub fn open(path: &Path, manifest: &Manifest, study_text: &str, force: bool) -> Result<OutputDir> {
        std::fs::create_dir_all(path).map_err(|e| Error::io(format!("creating {}", path.display()), e))?;
        let lock_path = path.join(LOCK);
        let lock = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(|e| Error::io(format!("creating {}", lock_path.display()), e))?;
        if lock.try_lock().is_err() {
            return Err(Error::Usage(format!(
                "{} is being written by another cosim (its lock {LOCK} is held): wait for it, or use another --out",
                path.display()
            )));
        }
        let existing = Manifest::read(path)?;
        let others: Vec<PathBuf> = entries(path)?.into_iter().filter(|p| !p.ends_with(LOCK)).collect();
        let clash = match &existing {
            Some(m) => m.difference(manifest),
            None if others.is_empty() => None,
            None => Some(format!("it holds {} entries and no {MANIFEST} of cosim", others.len())),
        };
        if let Some(why) = clash {
            if !force {
                return Err(Error::Usage(format!(
                    "refusing to write into {}: {why}. Use another --out, or --force to empty it first",
                    path.display()
                )));
            }
            for p in others {
                let r = if p.is_dir() && !p.is_symlink() {
                    std::fs::remove_dir_all(&p)
                } else {
                    std::fs::remove_file(&p)
                };
                r.map_err(|e| Error::io(format!("emptying {} (--force)", p.display()), e))?;
            }
        }
        let out = OutputDir { path: path.to_path_buf(), _lock: lock };
        let json = serde_json::to_string_pretty(manifest).expect("a manifest serialises");
        write_atomic(&path.join(MANIFEST), (json + "\n").as_bytes())?;
        write_atomic(&path.join(STUDY_COPY), study_text.as_bytes())?;
        Ok(out)
    }
}

fn entries(dir: &Path) -> Result<Vec<PathBuf>> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(format!("reading {}", dir.display()), e))?;
    Ok(rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
}

/// The name a file is written under until it is whole: `.NAME.part` in the same folder.
pub fn part_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.part"))
}

/// Moves a finished `.part` file to its final name (atomic within a folder).
pub fn publish(path: &Path) -> Result<()> {
    let part = part_path(path);
    std::fs::rename(&part, path)
        .map_err(|e| Error::io(format!("renaming {} to {}", part.display(), path.display()), e))
}

/// Writes `bytes` to `path` through a `.part` file, so that `path` is whole or absent.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let part = part_path(path);
    std::fs::write(&part, bytes).map_err(|e| Error::io(format!("writing {}", part.display()), e))?;
    publish(path)
}

/// A temporary folder of this process: `cosim-<pid>-<kind>-XXXXXX` in TMPDIR, so that the ones
/// a killed master leaves can be told from those of a master still running.
pub fn scratch_dir(kind: &str) -> Result<tempfile::TempDir> {
    tempfile::Builder::new()
        .prefix(&format!("cosim-{}-{kind}-", std::process::id()))
        .tempdir()
        .map_err(|e| Error::io(format!("creating a temporary folder for {kind}"), e))
}

/// Removes the temporary folders of cosim processes that no longer exist; returns how many.
pub fn sweep_stale_scratch() -> usize {
    let Ok(rd) = std::fs::read_dir(std::env::temp_dir()) else { return 0 };
    let mut removed = 0;
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) =
            name.strip_prefix("cosim-").and_then(|r| r.split('-').next()).and_then(|p| p.parse::<i32>().ok())
        else {
            continue;
        };
        // kill(pid, 0) fails with ESRCH only when no such process exists.
        // SAFETY: signal 0 sends nothing; the call only checks that the process exists.
        let gone = pid > 0
            && unsafe { libc::kill(pid, 0) } != 0
            && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH);
        if gone && std::fs::remove_dir_all(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(study: &str) -> Manifest {
        Manifest::new("s", Path::new("s.toml"), study, &[], 3).unwrap()
    }

    #[test]
    fn a_folder_of_another_study_is_refused_unless_forced() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let a = OutputDir::open(&out, &manifest("a"), "a", false).unwrap();
        // The same study again (a rerun or another shard) is fine, but not while locked.
        let busy = OutputDir::open(&out, &manifest("a"), "a", false).unwrap_err().to_string();
        assert!(busy.contains("another cosim"), "{busy}");
        drop(a);
        std::fs::write(out.join("old.csv"), "x").unwrap();
        drop(OutputDir::open(&out, &manifest("a"), "a", false).unwrap());
        let e = OutputDir::open(&out, &manifest("b"), "b", false).unwrap_err().to_string();
        assert!(e.contains("the study differs") && e.contains("--force"), "{e}");
        drop(OutputDir::open(&out, &manifest("b"), "b", true).unwrap());
        assert!(!out.join("old.csv").exists());
        assert_eq!(std::fs::read_to_string(out.join(STUDY_COPY)).unwrap(), "b");
    }

    #[test]
    fn a_folder_with_unknown_files_is_refused() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("notes.txt"), "mine").unwrap();
        let e = OutputDir::open(d.path(), &manifest("a"), "a", false).unwrap_err().to_string();
        assert!(e.contains("no manifest.json"), "{e}");
        assert!(d.path().join("notes.txt").exists());
    }

    #[test]
    fn scratch_folders_of_dead_processes_are_removed() {
        let live = scratch_dir("test").unwrap();
        // No process has pid 2^22 + 1 (above Linux's pid_max default of 2^22).
        let dead = std::env::temp_dir().join(format!("cosim-{}-test-x", (1 << 22) + 1));
        std::fs::create_dir_all(&dead).unwrap();
        assert!(sweep_stale_scratch() >= 1);
        assert!(!dead.exists() && live.path().exists());
    }
}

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

/// The manifest's file name in an output folder.
pub const MANIFEST: &str = "manifest.json";
/// The copy of the study file in an output folder (what `--resume` and `merge` read back).
pub const STUDY_COPY: &str = "study.toml";
const LOCK: &str = ".cosim.lock";

/// What produced a folder's results.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    /// The study's name.
    pub study: String,
    /// SHA-256 of the study file's text.
    pub study_sha256: String,
    /// Instance name -> SHA-256 of its `.fmu`.
    pub fmus: BTreeMap<String, String>,
    /// The number of cases.
    pub cases: usize,
    /// The master that ran it (`cosim` version).
    pub tool: String,
    /// The study file as given, for messages and to resolve its relative paths again.
    pub study_file: PathBuf,
}

impl Manifest {
    /// The manifest of a run of `study` from `study_file`, hashing its text and FMUs.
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

    /// The manifest in `dir`, if there is one.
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
pub(crate) struct OutputDir {
    pub path: PathBuf,
    _lock: File,
}

impl OutputDir {
    /// Creates or reuses `path` for a run described by `manifest`. A folder that holds anything
    /// else is refused; `force` instead removes what an earlier run of cosim wrote there (never
    /// other files), and is itself refused on a folder that holds `inputs` (the study file and
    /// its FMUs), the current folder, `$HOME` or `/`.
    pub fn open(
        path: &Path,
        manifest: &Manifest,
        study_text: &str,
        force: bool,
        inputs: &[PathBuf],
    ) -> Result<OutputDir> {
        if force {
            refuse_force_on(path, inputs)?;
        }
        std::fs::create_dir_all(path).map_err(|e| Error::io(format!("creating {}", path.display()), e))?;
        let lock = open_no_follow(&path.join(LOCK), false)?;
        if lock.try_lock().is_err() {
            return Err(Error::Usage(format!(
                "{} is being written by another cosim (its lock {LOCK} is held): wait for it, or use another --out",
                path.display()
            )));
        }
        let existing = Manifest::read(path)?;
        let clash = match &existing {
            Some(m) => m.difference(manifest),
            None => foreign_entries(path)?,
        };
        if let Some(why) = clash {
            let hint = match &existing {
                Some(_) if force => None,
                Some(_) => Some("Use another --out, or --force to remove its results first"),
                // Nothing says that cosim wrote these files: --force does not remove them.
                None => {
                    Some("Use another --out, or empty it yourself (--force removes only what cosim wrote)")
                }
            };
            if let Some(hint) = hint {
                return Err(Error::Usage(format!(
                    "refusing to write into {}: {why}. {hint}",
                    path.display()
                )));
            }
            let kept = remove_written(path, existing.map_or(0, |m| m.cases))?;
            if !kept.is_empty() {
                log::warn!(
                    "--force kept {} in {}: cosim did not write {}",
                    list(&kept),
                    path.display(),
                    them(&kept)
                );
            }
        }
        let out = OutputDir { path: path.to_path_buf(), _lock: lock };
        let json = serde_json::to_string_pretty(manifest).expect("a manifest serialises");
        write_atomic(&path.join(MANIFEST), (json + "\n").as_bytes())?;
        write_atomic(&path.join(STUDY_COPY), study_text.as_bytes())?;
        Ok(out)
    }
}

fn them(names: &[String]) -> &'static str {
    if names.len() == 1 {
        "it"
    } else {
        "them"
    }
}

/// Up to five names, then how many more.
fn list(names: &[String]) -> String {
    let shown: Vec<&str> = names.iter().take(5).map(String::as_str).collect();
    let more = names.len().saturating_sub(5);
    format!("{}{}", shown.join(", "), if more > 0 { format!(" and {more} more") } else { String::new() })
}

/// Why a folder without a manifest is not cosim's: the entries in it that a master did not
/// leave (a master killed before its manifest leaves its lock and `.part` files).
fn foreign_entries(dir: &Path) -> Result<Option<String>> {
    let n = entries(dir)?
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .filter(|n| n != LOCK && !(is_part(n) && is_written_name(n)))
        .count();
    Ok((n > 0).then(|| format!("it holds {n} entries and no {MANIFEST} of cosim")))
}

/// Why `--force` must not empty `dir`: it is or holds `/`, `$HOME`, the current folder or one
/// of `inputs`; emptying it would take what the run needs, or a user's files.
pub(crate) fn refuse_force_on(dir: &Path, inputs: &[PathBuf]) -> Result<()> {
    // A folder not there yet holds nothing.
    let Ok(d) = dir.canonicalize() else { return Ok(()) };
    let refuse = |what: String| {
        Err(Error::Usage(format!(
            "refusing --force on {}: {what}. --force empties an output folder of cosim: give --out a folder of its own",
            dir.display()
        )))
    };
    if d.parent().is_none() {
        return refuse("it is the root folder /".into());
    }
    let is_or_holds =
        |p: &Path, name: &str| if p == d { format!("it is {name}") } else { format!("it holds {name}") };
    let home = std::env::var_os("HOME").and_then(|h| Path::new(&h).canonicalize().ok());
    if let Some(h) = home.filter(|h| h.starts_with(&d)) {
        return refuse(is_or_holds(&h, &format!("the home folder $HOME ({})", h.display())));
    }
    if let Some(c) =
        std::env::current_dir().ok().and_then(|c| c.canonicalize().ok()).filter(|c| c.starts_with(&d))
    {
        return refuse(is_or_holds(&c, "the current folder"));
    }
    for p in inputs {
        // Where the name is (a link planted in DIR) and where it leads.
        let at = p.parent().and_then(|q| q.canonicalize().ok()).zip(p.file_name()).map(|(q, n)| q.join(n));
        if at.into_iter().chain(p.canonicalize().ok()).any(|q| q.starts_with(&d)) {
            return refuse(format!("it holds {}, which the study needs", p.display()));
        }
    }
    Ok(())
}

/// The sub-folder of a sweep's case files.
pub(crate) const CASES: &str = "cases";

/// Names a run of cosim writes at the top of its folder (also as `.NAME.part` while it writes
/// them); and the shard tables and summaries `STEM-shard-I-of-N.EXT`.
const WRITTEN: &[&str] =
    &[MANIFEST, STUDY_COPY, "summary.json", "results.csv", "sweep.csv", "statistics.csv", "sensitivity.csv"];
const SHARDED: &[(&str, &str)] = &[("sweep", "csv"), ("summary", "json"), ("statistics", "csv")];

fn is_part(name: &str) -> bool {
    name.starts_with('.') && name.ends_with(".part")
}

/// `NAME` of `.NAME.part`, else `name`.
fn unpart(name: &str) -> &str {
    name.strip_prefix('.').and_then(|n| n.strip_suffix(".part")).unwrap_or(name)
}

fn digits(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

fn is_written_name(name: &str) -> bool {
    let n = unpart(name);
    let sharded = |(stem, ext): &(&str, &str)| {
        n.strip_prefix(stem)
            .and_then(|r| r.strip_prefix("-shard-"))
            .and_then(|r| r.strip_suffix(ext))
            .and_then(|r| r.strip_suffix('.'))
            .and_then(|r| r.split_once("-of-"))
            .is_some_and(|(i, c)| digits(i) && digits(c))
    };
    WRITTEN.contains(&n) || SHARDED.iter().any(sharded)
}

/// `NNNN.csv` or `NNNN.json` (or their `.part`) of a case below `cases`.
fn is_case_file(name: &str, cases: usize) -> bool {
    let Some((stem, ext)) = unpart(name).rsplit_once('.') else { return false };
    matches!(ext, "csv" | "json")
        && digits(stem)
        && stem.parse::<usize>().is_ok_and(|k| k < cases && format!("{k:04}") == stem)
}

/// `--force`: removes the files a run of cosim with `cases` cases wrote into `dir`, and its
/// `cases` folder when that ends empty; returns the names of the entries it kept. The
/// manifest stays: it is replaced whole right after, so a folder is never left without one.
fn remove_written(dir: &Path, cases: usize) -> Result<Vec<String>> {
    let mut kept = Vec::new();
    for p in entries(dir)? {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let Ok(meta) = p.symlink_metadata() else { continue };
        if name == LOCK || name == MANIFEST {
            continue;
        }
        if name == CASES && meta.is_dir() {
            for q in entries(&p)? {
                let n = q.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                if is_case_file(&n, cases) && !q.symlink_metadata().is_ok_and(|m| m.is_dir()) {
                    remove(&q)?;
                } else {
                    kept.push(format!("{CASES}/{n}"));
                }
            }
            // Not empty: it holds what cosim did not write.
            let _ = std::fs::remove_dir(&p);
        } else if is_written_name(&name) && !meta.is_dir() {
            // A link of that name goes, not its target (unlink does not follow).
            remove(&p)?;
        } else {
            kept.push(name);
        }
    }
    kept.sort();
    Ok(kept)
}

fn remove(p: &Path) -> Result<()> {
    std::fs::remove_file(p).map_err(|e| Error::io(format!("removing {} (--force)", p.display()), e))
}

fn entries(dir: &Path) -> Result<Vec<PathBuf>> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(format!("reading {}", dir.display()), e))?;
    Ok(rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
}

/// Opens `path` for writing, created and truncated, without following a symbolic link there
/// (O_NOFOLLOW): a link planted in an output folder would send the write elsewhere.
pub(crate) fn create_file(path: &Path) -> Result<File> {
    open_no_follow(path, true)
}

fn open_no_follow(path: &Path, truncate: bool) -> Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    File::options()
        .write(true)
        .create(true)
        .truncate(truncate)
        .custom_flags(libc::O_NOFOLLOW)
        .open(path)
        .map_err(|e| match e.raw_os_error() {
            Some(libc::ELOOP) => Error::Usage(format!(
                "refusing to write {}: it is a symbolic link (cosim does not write through links in its output folder); remove it",
                path.display()
            )),
            _ => Error::io(format!("creating {}", path.display()), e),
        })
}

/// The `cases` folder of a sweep in `dir`, created if needed; a symbolic link there is refused,
/// since every case file would go where it leads.
pub(crate) fn case_dir(dir: &Path) -> Result<PathBuf> {
    let d = dir.join(CASES);
    match d.symlink_metadata() {
        Ok(m) if m.file_type().is_symlink() => Err(Error::Usage(format!(
            "refusing to write into {}: it is a symbolic link (cosim does not write through links in its output folder); remove it",
            d.display()
        ))),
        Ok(m) if m.is_dir() => Ok(d),
        Ok(_) => Err(Error::Usage(format!("{} is not a folder: remove it", d.display()))),
        Err(_) => {
            std::fs::create_dir(&d).map_err(|e| Error::io(format!("creating {}", d.display()), e))?;
            Ok(d)
        }
    }
}

/// The name a file is written under until it is whole: `.NAME.part` in the same folder.
pub(crate) fn part_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.part"))
}

/// Moves a finished `.part` file to its final name (atomic within a folder).
pub(crate) fn publish(path: &Path) -> Result<()> {
    let part = part_path(path);
    std::fs::rename(&part, path)
        .map_err(|e| Error::io(format!("renaming {} to {}", part.display(), path.display()), e))
}

/// Writes `bytes` to `path` through a `.part` file, so that `path` is whole or absent.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let part = part_path(path);
    create_file(&part)?.write_all(bytes).map_err(|e| Error::io(format!("writing {}", part.display()), e))?;
    publish(path)
}

/// A temporary folder of this process: `cosim-<pid>-<kind>-XXXXXX` in TMPDIR, so that the ones
/// a killed master leaves can be told from those of a master still running.
pub(crate) fn scratch_dir(kind: &str) -> Result<tempfile::TempDir> {
    tempfile::Builder::new()
        .prefix(&format!("cosim-{}-{kind}-", std::process::id()))
        .tempdir()
        .map_err(|e| Error::io(format!("creating a temporary folder for {kind}"), e))
}

/// Removes the temporary folders of cosim processes that no longer exist; returns how many.
pub(crate) fn sweep_stale_scratch() -> usize {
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
        let a = OutputDir::open(&out, &manifest("a"), "a", false, &[]).unwrap();
        // The same study again (a rerun or another shard) is fine, but not while locked.
        let busy = OutputDir::open(&out, &manifest("a"), "a", false, &[]).unwrap_err().to_string();
        assert!(busy.contains("another cosim"), "{busy}");
        drop(a);
        std::fs::write(out.join("sweep.csv"), "x").unwrap();
        drop(OutputDir::open(&out, &manifest("a"), "a", false, &[]).unwrap());
        let e = OutputDir::open(&out, &manifest("b"), "b", false, &[]).unwrap_err().to_string();
        assert!(e.contains("the study differs") && e.contains("--force"), "{e}");
        drop(OutputDir::open(&out, &manifest("b"), "b", true, &[]).unwrap());
        assert!(!out.join("sweep.csv").exists());
        assert_eq!(std::fs::read_to_string(out.join(STUDY_COPY)).unwrap(), "b");
    }

    #[test]
    fn a_folder_with_unknown_files_is_refused() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("notes.txt"), "mine").unwrap();
        for force in [false, true] {
            let e = OutputDir::open(d.path(), &manifest("a"), "a", force, &[]).unwrap_err().to_string();
            assert!(e.contains("no manifest.json"), "{e}");
            assert!(d.path().join("notes.txt").exists());
        }
    }

    #[test]
    fn written_names_are_told_from_others() {
        for n in ["sweep.csv", ".sweep.csv.part", "sweep-shard-2-of-8.csv", ".summary-shard-1-of-2.json.part"]
        {
            assert!(is_written_name(n), "{n}");
        }
        for n in ["notes.txt", "sweep-shard-x-of-8.csv", "sweep-shard-1-of-2.json", ".sweep.csv"] {
            assert!(!is_written_name(n), "{n}");
        }
        assert!(is_case_file("0007.csv", 8) && is_case_file(".12345.json.part", 20000));
        assert!(!is_case_file("0008.csv", 8) && !is_case_file("7.csv", 8) && !is_case_file("0001.txt", 8));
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

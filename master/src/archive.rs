//! Safe unpacking of `.fmu` archives (zip): nothing escapes the target folder.
//!
//! Refused: absolute paths, drive letters, backslashes, `..` components, symbolic links and
//! other special entries, duplicate entries, a path that is a file for one entry and a folder
//! for another, entries whose data overlap (the trick of the "better zip bomb", where many
//! entries inflate one compressed kernel), more entries or more unpacked bytes than the limits
//! allow (counted on the bytes actually inflated, so a header that lies about its size does not
//! help a zip bomb). Every refusal is an [`Error::Archive`] (bad input), never an I/O error.

use crate::error::{Error, Result};
use std::collections::HashMap;
use std::fs;
use std::io::{Read, Write};
use std::path::{Component, Path, PathBuf};

/// Bounds on what one archive may unpack to.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Bytes of all entries, uncompressed (a zip bomb stops here).
    pub max_total_bytes: u64,
    /// Entries in the archive.
    pub max_entries: usize,
    /// `modelDescription.xml` is read into memory: bound it separately.
    pub max_model_description_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { max_total_bytes: 1 << 30, max_entries: 100_000, max_model_description_bytes: 64 << 20 }
    }
}

/// What an unpack wrote.
#[derive(Debug, Clone, Copy, Default)]
pub struct Unpacked {
    /// Files written.
    pub files: usize,
    /// Bytes written.
    pub bytes: u64,
}

fn archive_err(path: &Path, message: impl Into<String>) -> Error {
    Error::Archive { path: path.to_path_buf(), message: message.into() }
}

fn open(path: &Path) -> Result<zip::ZipArchive<fs::File>> {
    // The archive is the user's input: a missing or unreadable one is bad input (exit 2), not
    // an I/O error writing results.
    let f = fs::File::open(path).map_err(|e| archive_err(path, format!("cannot open the FMU: {e}")))?;
    if f.metadata().is_ok_and(|m| m.is_dir()) {
        return Err(archive_err(path, "is a folder, not an .fmu archive"));
    }
    zip::ZipArchive::new(f).map_err(|e| archive_err(path, format!("not a valid zip archive: {e}")))
}

/// The relative path an entry name stands for, or why it is refused.
pub(crate) fn safe_entry_path(name: &str) -> std::result::Result<PathBuf, String> {
    if name.is_empty() {
        return Err("empty entry name".into());
    }
    if name.contains('\0') {
        return Err(format!("entry name `{}` contains a NUL byte", name.escape_debug()));
    }
    if name.contains('\\') {
        return Err(format!("entry `{name}` uses a backslash (zip entry names use `/`)"));
    }
    if name.starts_with('/') {
        return Err(format!("entry `{name}` has an absolute path"));
    }
    let b = name.as_bytes();
    if b.len() >= 2 && b[1] == b':' && b[0].is_ascii_alphabetic() {
        return Err(format!("entry `{name}` has a drive letter"));
    }
    let mut out = PathBuf::new();
    for c in Path::new(name).components() {
        match c {
            // No file system here takes a longer name (NAME_MAX): refused as the archive's
            // fault, by name, before anything is written.
            Component::Normal(p) if p.len() > 255 => {
                let short: String = name.chars().take(40).collect();
                return Err(format!(
                    "entry `{short}...` has a path component of {} bytes, longer than the 255 a file name may have",
                    p.len()
                ));
            }
            Component::Normal(p) => out.push(p),
            Component::CurDir => {}
            Component::ParentDir => return Err(format!("entry `{name}` contains `..`")),
            Component::RootDir | Component::Prefix(_) => {
                return Err(format!("entry `{name}` has an absolute path"))
            }
        }
    }
    if out.as_os_str().is_empty() {
        return Err(format!("entry `{name}` names no file"));
    }
    Ok(out)
}

/// Refuses two entries for one path, and a path that one entry makes a file and another (or
/// another's parent folder) a folder: unpacking them would fail half-way with an I/O error.
fn check_layout(archive: &Path, plan: &[(PathBuf, bool)]) -> Result<()> {
    // Path -> (is a folder, the entry that made it so).
    let mut kinds: HashMap<&Path, (bool, &Path)> = HashMap::with_capacity(plan.len() * 2);
    for (rel, is_dir) in plan {
        let rel = rel.as_path();
        let parents = rel.ancestors().skip(1).filter(|p| !p.as_os_str().is_empty());
        for (path, dir) in std::iter::once((rel, *is_dir)).chain(parents.map(|p| (p, true))) {
            match kinds.get(path) {
                None => {
                    kinds.insert(path, (dir, rel));
                }
                Some(&(true, _)) if dir => break, // a folder seen before: so are its parents
                Some(&(false, _)) if !dir => {
                    return Err(archive_err(archive, format!("duplicate entry `{}`", rel.display())))
                }
                Some(&(seen_dir, by)) => {
                    let (file, folder) = if seen_dir { (rel, by) } else { (by, rel) };
                    return Err(archive_err(
                        archive,
                        format!(
                            "entry `{}` is a file, but entry `{}` needs a folder `{}` there",
                            file.display(),
                            folder.display(),
                            path.display()
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Refuses entries whose bytes in the archive overlap: a well-formed zip stores each entry's
/// header and data once, while an overlapping-entry bomb points many entries at one compressed
/// kernel so that a small file inflates to gigabytes (each entry alone within the limits).
/// `spans` are (header start, data end, entry index).
fn check_no_overlap(archive: &Path, spans: &mut [(u64, u64, usize)], plan: &[(PathBuf, bool)]) -> Result<()> {
    spans.sort_unstable();
    for w in spans.windows(2) {
        let ((_, end, a), (start, _, b)) = (w[0], w[1]);
        if start < end {
            return Err(archive_err(
                archive,
                format!(
                    "entries `{}` and `{}` overlap in the archive: refused as a possible zip bomb",
                    plan[a].0.display(),
                    plan[b].0.display()
                ),
            ));
        }
    }
    Ok(())
}

/// Unpacks `archive` into `dest` (which must exist and should be empty).
pub fn unpack(archive: &Path, dest: &Path, limits: &Limits) -> Result<Unpacked> {
    let mut zip = open(archive)?;
    if zip.len() > limits.max_entries {
        return Err(archive_err(
            archive,
            format!("{} entries, more than the limit of {}", zip.len(), limits.max_entries),
        ));
    }
    // Check every name before writing anything, so a refused archive leaves nothing behind.
    let mut plan = Vec::with_capacity(zip.len());
    let mut spans = Vec::with_capacity(zip.len());
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i).map_err(|e| archive_err(archive, format!("entry {i}: {e}")))?;
        let name = entry.name().to_string();
        let rel = safe_entry_path(&name).map_err(|m| archive_err(archive, m))?;
        if entry.is_symlink() {
            return Err(archive_err(archive, format!("entry `{name}` is a symbolic link")));
        }
        if let Some(mode) = entry.unix_mode() {
            let kind = mode & 0o170000;
            if kind != 0 && kind != 0o100000 && kind != 0o040000 {
                return Err(archive_err(
                    archive,
                    format!("entry `{name}` is not a regular file or folder (mode {mode:o})"),
                ));
            }
        }
        let end = entry.data_start().saturating_add(entry.compressed_size());
        spans.push((entry.header_start(), end, i));
        plan.push((rel, entry.is_dir()));
    }
    check_layout(archive, &plan)?;
    check_no_overlap(archive, &mut spans, &plan)?;
    let mut total = 0u64;
    let mut files = 0usize;
    let mut buf = vec![0u8; 64 * 1024];
    for (i, (rel, is_dir)) in plan.into_iter().enumerate() {
        let target = dest.join(&rel);
        if is_dir {
            fs::create_dir_all(&target)
                .map_err(|e| Error::io(format!("creating {}", target.display()), e))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            fs::create_dir_all(parent).map_err(|e| Error::io(format!("creating {}", parent.display()), e))?;
        }
        let mut entry =
            zip.by_index(i).map_err(|e| archive_err(archive, format!("entry `{}`: {e}", rel.display())))?;
        // create_new: a duplicate entry (or anything already there) is refused, never followed.
        let mut out = fs::OpenOptions::new().write(true).create_new(true).open(&target).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                archive_err(archive, format!("duplicate entry `{}`", rel.display()))
            } else {
                Error::io(format!("creating {}", target.display()), e)
            }
        })?;
        loop {
            let n = entry
                .read(&mut buf)
                .map_err(|e| archive_err(archive, format!("entry `{}` is corrupt: {e}", rel.display())))?;
            if n == 0 {
                break;
            }
            total += n as u64;
            if total > limits.max_total_bytes {
                return Err(archive_err(
                    archive,
                    format!(
                        "unpacks to more than {} bytes (limit): refused as a possible zip bomb",
                        limits.max_total_bytes
                    ),
                ));
            }
            out.write_all(&buf[..n]).map_err(|e| Error::io(format!("writing {}", target.display()), e))?;
        }
        files += 1;
    }
    Ok(Unpacked { files, bytes: total })
}

/// Reads `modelDescription.xml` straight from the archive (no unpacking), bounded in size.
pub fn read_model_description(archive: &Path, limits: &Limits) -> Result<String> {
    let mut zip = open(archive)?;
    let mut entry = zip
        .by_name("modelDescription.xml")
        .map_err(|_| archive_err(archive, "no modelDescription.xml at the root of the archive"))?;
    let mut bytes = Vec::new();
    (&mut entry)
        .take(limits.max_model_description_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| archive_err(archive, format!("modelDescription.xml is corrupt: {e}")))?;
    if bytes.len() as u64 > limits.max_model_description_bytes {
        return Err(archive_err(
            archive,
            format!("modelDescription.xml is larger than {} bytes", limits.max_model_description_bytes),
        ));
    }
    String::from_utf8(bytes).map_err(|_| archive_err(archive, "modelDescription.xml is not UTF-8"))
}

/// Names of all entries (for `cosim check`).
pub fn entry_names(archive: &Path) -> Result<Vec<String>> {
    let zip = open(archive)?;
    Ok(zip.file_names().map(str::to_string).collect())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A small FMU-like archive at `path`: a model description and a 1000-byte binary.
    pub(crate) fn write_zip(path: &Path) {
        let mut w = zip::ZipWriter::new(fs::File::create(path).unwrap());
        let opts = zip::write::SimpleFileOptions::default();
        w.start_file("modelDescription.xml", opts).unwrap();
        w.write_all(b"<fmiModelDescription/>").unwrap();
        w.start_file("binaries/linux64/m.so", opts).unwrap();
        w.write_all(&[7u8; 1000]).unwrap();
        w.finish().unwrap();
    }

    /// A name component longer than a file name may be is the archive's fault, named, not an
    /// I/O error half-way through unpacking (issue 32 item 13); 255 bytes still unpack.
    #[test]
    fn an_entry_name_too_long_for_a_file_is_refused_by_name() {
        let e = safe_entry_path(&format!("resources/{}.txt", "a".repeat(300))).unwrap_err();
        assert!(e.contains("304 bytes") && e.contains("255"), "{e}");
        assert!(safe_entry_path(&format!("resources/{}", "b".repeat(255))).is_ok());
    }
}

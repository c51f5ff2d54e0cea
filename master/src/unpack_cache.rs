//! Archives inflated once and copied for every use ([`UnpackCache`]), so that a sweep does not
//! inflate an FMU again for each case.

use crate::archive::{self, Limits};
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::archive::tests::write_zip;
    use std::os::unix::fs::MetadataExt;

    /// The cache inflates an archive once (the second use works with the archive gone) and
    /// gives every use its own files (distinct inodes: no library is shared by dlopen).
    #[test]
    fn unpack_cache_inflates_once_and_copies_per_use() {
        let tmp = tempfile::tempdir().unwrap();
        let archive = tmp.path().join("m.fmu");
        write_zip(&archive);
        let cache = UnpackCache::new().unwrap();
        let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
        for d in [&a, &b] {
            fs::create_dir(d).unwrap();
        }
        cache.unpack(&archive, &a, &Limits::default()).unwrap();
        fs::remove_file(&archive).unwrap();
        cache.unpack(&archive, &b, &Limits::default()).unwrap();
        for rel in ["modelDescription.xml", "binaries/linux64/m.so"] {
            let (fa, fb) = (a.join(rel), b.join(rel));
            assert_eq!(fs::read(&fa).unwrap(), fs::read(&fb).unwrap(), "{rel}");
            assert_ne!(fs::metadata(&fa).unwrap().ino(), fs::metadata(&fb).unwrap().ino(), "{rel}");
        }
        assert_eq!(fs::read(b.join("binaries/linux64/m.so")).unwrap(), vec![7u8; 1000]);
    }

    /// A refused archive reports its own error and leaves nothing that blocks the next one.
    #[test]
    fn unpack_cache_failure_does_not_spoil_the_next_archive() {
        let tmp = tempfile::tempdir().unwrap();
        let (bad, good) = (tmp.path().join("bad.fmu"), tmp.path().join("good.fmu"));
        fs::write(&bad, b"not a zip").unwrap();
        write_zip(&good);
        let cache = UnpackCache::new().unwrap();
        let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
        for d in [&a, &b] {
            fs::create_dir(d).unwrap();
        }
        let err = cache.unpack(&bad, &a, &Limits::default()).unwrap_err().to_string();
        assert!(err.contains("bad.fmu") && err.contains("zip"), "{err}");
        cache.unpack(&good, &b, &Limits::default()).unwrap();
        assert!(b.join("modelDescription.xml").is_file());
    }
}

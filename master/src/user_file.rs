//! Files a study names (CSV signals, SSP parameter sets), opened so that a FIFO cannot block
//! the master, a device cannot feed it for ever, and a huge file is refused before it is read.

use std::fs::File;
use std::io::Read;
use std::path::Path;

/// The largest CSV signal file read, bytes.
pub(crate) const MAX_SIGNAL_BYTES: u64 = 256 << 20;
/// The largest SSV parameter set read, bytes.
pub(crate) const MAX_PARAMETER_SET_BYTES: u64 = 64 << 20;

/// Opens `path` for reading if it is a regular file of at most `cap` bytes. The open does not
/// block on a FIFO (O_NONBLOCK) and the check is on the opened file (fstat), so that nothing
/// can be swapped in between. The reader stops at `cap` bytes even if the file grows.
pub(crate) fn open_regular(path: &Path, cap: u64) -> Result<std::io::Take<File>, String> {
    use std::os::unix::fs::OpenOptionsExt;
    let shown = path.display();
    let f = File::options()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| format!("cannot read {shown}: {e}"))?;
    let meta = f.metadata().map_err(|e| format!("cannot read {shown}: {e}"))?;
    if !meta.is_file() {
        return Err(format!(
            "{shown} is not a regular file (a FIFO, a device or a folder cannot be read as one)"
        ));
    }
    if meta.len() > cap {
        return Err(format!("{shown} is {} bytes, more than the {cap} this master reads", meta.len()));
    }
    Ok(f.take(cap))
}

/// The whole text of a regular file of at most `cap` bytes (see [`open_regular`]).
pub(crate) fn read_text(path: &Path, cap: u64) -> Result<String, String> {
    let mut s = String::new();
    open_regular(path, cap)?
        .read_to_string(&mut s)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifos_devices_folders_and_big_files_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let fifo = d.path().join("fifo.csv");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        for (p, why) in [
            (fifo.as_path(), "not a regular file"),
            (Path::new("/dev/zero"), "not a regular file"),
            (d.path(), "not a regular file"),
        ] {
            let e = open_regular(p, 1 << 20).unwrap_err();
            assert!(e.contains(why), "{}: {e}", p.display());
        }
        let big = d.path().join("big.csv");
        std::fs::write(&big, vec![b'1'; 2048]).unwrap();
        assert!(open_regular(&big, 1024).unwrap_err().contains("more than the 1024"));
        assert_eq!(read_text(&big, 4096).unwrap().len(), 2048);
    }
}

//! A study from the file a user names: a study TOML ([`Study::load`]), or an SSP (a `.ssp`
//! archive or a bare `.ssd`) run as the study it describes ([`crate::ssp::load`]).

use crate::error::{Error, Result};
use crate::study::Study;
use std::path::Path;

/// The study of `file`, whichever of the two it is.
pub fn study(file: &Path) -> Result<Study> {
    if crate::ssp::is_ssp(file) {
        crate::ssp::load(file, &Default::default())
    } else {
        Study::load(file)
    }
}

/// [`study`] of a file a user names on the command line: one that is missing, unreadable or not
/// text is bad input ([`Error::Usage`], exit 2), not an I/O error writing results (exit 4).
pub fn user_study(file: &Path) -> Result<Study> {
    match unreadable(file) {
        Some(problem) => Err(Error::Usage(problem)),
        None => study(file),
    }
}

/// Why `path` cannot be a study file, when it cannot: a missing or unreadable input, or one that
/// is not text, is bad input (exit 2), not an I/O error writing results (exit 4). An FMU given
/// to `run` by mistake gets a pointer to the commands that take one.
fn unreadable(path: &Path) -> Option<String> {
    let shown = path.display();
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => return Some(format!("{shown}: cannot read the study file: {e}")),
    };
    let zip = bytes.starts_with(b"PK\x03\x04") || bytes.starts_with(b"PK\x05\x06");
    if crate::ssp::is_ssp(path) {
        // An SSP archive (or SSD) is read as one (Study::load).
        return None;
    }
    if zip {
        return Some(format!(
            "{shown}: not a TOML study file but a zip archive (an FMU?): `cosim info {shown}` or `cosim check {shown}` look at an FMU, `cosim run` takes a study file"
        ));
    }
    std::str::from_utf8(&bytes).err().map(|e| {
        format!("{shown}: not a TOML study file: not UTF-8 text (byte {} is invalid)", e.valid_up_to() + 1)
    })
}

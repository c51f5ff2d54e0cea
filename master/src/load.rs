//! A study from the file a user names: a study TOML ([`Study::load`]), or an SSP (a `.ssp`
//! archive or a bare `.ssd`) run as the study it describes ([`crate::ssp::load`]).

use crate::error::Result;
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

//! SSP 1.0 (System Structure and Parameterization, Modelica Association): a study exported as
//! an `.ssp` archive that libcosim, fmpy and OMSimulator read, and an `.ssp` (or `.ssd`) from
//! them run as a study.
//!
//! **Export** ([`export`]): `SystemStructure.ssd` with one `ssd:Component` per instance (its FMU
//! under `resources/`), a connector for every connected or recorded variable (typed, with the
//! FMU's causality as its kind), the connections, each instance's parameter values (inline
//! `ssd:ParameterValues`, or `.ssv` files; a study's link from a calculated parameter into a
//! parameter is one of these values, the one the source computes for the case, not a
//! connection), and the `ssd:DefaultExperiment` with two annotations: the OSP one that
//! libcosim reads (`osp:FixedStepAlgorithm baseStepSize`), and this master's (`cosim:Study`:
//! step, algorithm, order, tolerance, record list, and the inputs that follow signals, which
//! SSP 1.0 has no element for). The `ssd`, `ssc` and `ssv` prefixes are the standard's:
//! libcosim's parser matches them literally.
//!
//! **Import** ([`study_text`], and [`load`] that [`crate::load::study`] calls for `.ssp` and
//! `.ssd`):
//! the archive is unpacked safely into a temporary folder, the SSD read by namespace (any
//! prefixes), and a study built from it: components and their parameter bindings (inline or
//! `.ssv`, component or system level with `component.variable` names, `prefix` honoured;
//! names that match no variable are ignored with a warning, as SSP says), connections, the
//! default experiment. The step comes from the command line, this master's annotation, the OSP
//! annotation, or a `FixedStepMaster` (OMSimulator's annotation, SSP's SimulationInformation).
//! Not supported (an error that says so): nested systems, connections to the system's own
//! connectors, transformations on connections, parameter mappings, non-FMU components.
//!
//! The two directions share only the namespaces: [`export`] (export.rs) reads a [`Study`];
//! [`study_text`] (import.rs, over the small namespace-resolving reader of xml.rs) knows no
//! `Study`, only the study TOML it writes, which [`load`] then parses.

mod export;
mod import;
mod xml;

pub use export::{export, ExportOptions, Exported};
pub use import::{study_text, ImportOptions};

use crate::error::{Error, Result};
use crate::study::Study;
use std::path::Path;

pub(crate) const NS_SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
pub(crate) const NS_SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
pub(crate) const NS_SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
/// OSP's annotations (libcosim's `osp:FixedStepAlgorithm`).
pub(crate) const NS_OSP: &str = "http://opensimulationplatform.com/SSP/OSPAnnotations";
pub(crate) const OSP_TYPE: &str = "com.opensimulationplatform";
/// This master's annotation: what a study has and SSP 1.0 does not.
pub(crate) const NS_COSIM: &str = "urn:x-cosim:ssp-study:1";
pub(crate) const COSIM_TYPE: &str = "org.cosim.study";

fn xml_err(path: &Path, message: impl Into<String>) -> Error {
    Error::file(path, 0, 0, message.into(), None)
}

/// The study of the SSP at `path` ([`study_text`]), checked as a study file is; positions in
/// messages are the SSP's file, not the generated text's lines.
pub fn load(path: &Path, opts: &ImportOptions) -> Result<Study> {
    let (text, warnings) = study_text(path, opts)?;
    for w in &warnings {
        crate::study::warn_once(&format!("{}: {w}", path.display()));
    }
    let mut study = Study::parse(&text, path)?;
    for f in &mut study.fmus {
        (f.name.line, f.name.column, f.path_loc.line, f.path_loc.column) = (0, 0, 0, 0);
        for a in f.parameters.iter_mut().chain(f.inputs.iter_mut()) {
            (a.name.line, a.name.column, a.value.line, a.value.column) = (0, 0, 0, 0);
        }
    }
    for c in &mut study.connections {
        (c.from.line, c.from.column, c.to.line, c.to.column) = (0, 0, 0, 0);
    }
    if let Some(v) = &mut study.record.variables {
        for n in v {
            (n.line, n.column) = (0, 0);
        }
    }
    Ok(study)
}

/// The line of a study generated from an `.ssp` that names the folder it was unpacked into.
const UNPACKED: &str = "# unpacked in ";

/// The study text as the output folder's manifest hashes it: for a study generated from an
/// `.ssp`, the unpack folder (new at every run) replaced by a token, so that a rerun of the
/// same SSP into its folder is the same study.
pub(crate) fn stable_text(text: &str) -> std::borrow::Cow<'_, str> {
    let Some(line) = text.lines().nth(1).filter(|l| l.starts_with(UNPACKED)) else {
        return text.into();
    };
    let dir = &line[UNPACKED.len()..];
    text.replacen(&format!("{line}\n"), "", 1).replace(dir, "<ssp>").into()
}

/// Whether `path` names an SSP (by its extension: `.ssp` archive or `.ssd` file).
pub fn is_ssp(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("ssp") || e.eq_ignore_ascii_case("ssd"))
}

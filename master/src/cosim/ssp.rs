//! `cosim export-ssp` and `cosim run-ssp`.

use super::fail;
use super::flags::{RunSspArgs, Span};
use super::run::run_loaded;
use master::cli_args::RunFlags;
use std::path::{Path, PathBuf};

/// `cosim export-ssp`.
pub fn export_ssp(study: &Path, output: &Path, case: Option<String>, ssv: bool) -> u8 {
    let study = match master::load::user_study(study) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    match master::ssp::export(&study, &master::ssp::ExportOptions { case, ssv }, output) {
        Ok(x) => {
            for w in &x.warnings {
                log::warn!("{w}");
            }
            println!(
                "{}: case {}, {} components, {} connections, {} parameter values -> {}",
                study.name,
                x.case,
                x.components,
                x.connections,
                x.parameters,
                x.path.display()
            );
            0
        }
        Err(e) => fail(&e),
    }
}

/// `cosim run-ssp`: the SSP's study with the command line's experiment, run as `cosim run` runs
/// a study file (written beside the unpacked SSP).
pub fn run_ssp(args: RunSspArgs) -> u8 {
    let RunSspArgs { ssp, span, algorithm, parameter_set, out, force, fmu_logging } = args;
    let Span { start, stop, step, .. } = span;
    if let Err(e) = std::fs::File::open(&ssp) {
        eprintln!("error: {}: cannot read the SSP: {e}", ssp.display());
        return 2;
    }
    let opts = master::ssp::ImportOptions { start, stop, step, algorithm, parameter_set, out };
    // Loaded as `cosim run` loads an SSP (so messages name the SSP, not a generated file), with
    // the experiment given here.
    let study = match master::ssp::load(&ssp, &opts) {
        Ok(s) => s,
        Err(e) => return fail(&e),
    };
    let stem = ssp.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or("ssp".into());
    let out = Some(opts.out.unwrap_or_else(|| PathBuf::from("results").join(&stem)));
    run_loaded(study, RunFlags { jobs: 1, out, force, fmu_logging, ..RunFlags::default() }, None)
}

//! The child's side of `--isolate` (`cosim run-case STUDY --index K --out DIR`): case k run in
//! process into the sweep's folder, its progress and its table row printed on stdout for the
//! parent (`isolate`).

use crate::error::{Error, Result};
use crate::model_description::ModelDescription;
use crate::output::{Manifest, STUDY_COPY};
use crate::study::Study;
use crate::sweep::{case_files, header, run_case, Observers, StudyOptions};
use crate::system::RunOptions;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The observers of a case (pinstudy's metrics), made from the study as the child loaded it.
pub type ObserversFor<'a> =
    &'a dyn Fn(&Study, &HashMap<String, Arc<ModelDescription>>) -> Result<Option<Arc<dyn Observers>>>;

/// The child's side (`cosim run-case STUDY --index K --out DIR`): runs case `k` into `out_dir`
/// with the `observers` of the parent's run, and prints its row.
pub fn child_main(
    study_file: &Path,
    k: usize,
    out_dir: &Path,
    run: RunOptions,
    observers: ObserversFor,
) -> Result<()> {
    // The parent traces: the lines go to it on stdout.
    let run = RunOptions { trace: crate::instance::trace::Trace::from_parent(), ..run };
    // The study the parent runs is the folder's copy (the file may have been edited since), and
    // its FMUs must still be the ones the manifest names: else rows would mix two studies.
    let manifest = Manifest::read(out_dir)?
        .ok_or_else(|| Error::Usage(format!("{} has no manifest.json", out_dir.display())))?;
    let copy = out_dir.join(STUDY_COPY);
    let text =
        std::fs::read_to_string(&copy).map_err(|e| Error::io(format!("reading {}", copy.display()), e))?;
    let mut study = Study::parse(&text, study_file)?;
    let fmus: Vec<(String, PathBuf)> =
        study.fmus.iter().map(|f| (f.name.value.clone(), f.path.clone())).collect();
    let now =
        Manifest::new(&study.name, study_file, &crate::ssp::stable_text(&text), &fmus, study.case_count())?;
    if let Some(why) = manifest.difference(&now) {
        return Err(Error::Usage(format!("case {k}: {why} since the sweep started")));
    }
    let mds = study.model_descriptions()?;
    study.check_sweep_for(&mds, Some(k))?;
    if k >= study.case_count() {
        return Err(Error::Usage(format!("case {k} of a study with {} cases", study.case_count())));
    }
    let files = case_files(&study, out_dir, k);
    let spec0 = study.spec(&mds, &study.case(0).values)?;
    let opts = StudyOptions { observer: observers(&study, &mds)?, ..StudyOptions::default() };
    // The parent's columns, the observers' outcomes included.
    let header = header(&study, &spec0, &opts);
    let case = study.case(k);
    let r = run_case(&study, &mds, k, case, files, &opts, &run, &mut |t| println!("progress {t}"))?;
    if let Some(t) = &run.trace {
        // Its end is the parent's to report; a child's stdout that fails has no one to tell.
        let _ = t.finish();
    }
    let row = header.format(k, &r.case, &r.report, &r.outcomes);
    // Not a column of the table, but what a post-processor checks before it reads the CSV.
    println!("rows {}", r.report.rows);
    println!("row {}", serde_json::to_string(&row).expect("strings serialise"));
    Ok(())
}

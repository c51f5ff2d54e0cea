//! `cosim check`: an FMU (archive, modelDescription.xml, binary, a smoke run) or a study file.

use super::{fail, quiet_on_closed_stdout};
use master::instance::{Fmu, Instance, InstanceOptions, StepOutcome};
use master::study::Study;
use std::path::PathBuf;
use std::sync::Arc;

/// `cosim check PATH`: a study file by its extension, else an FMU.
pub fn check(path: PathBuf) -> u8 {
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml")) {
        check_study(path)
    } else {
        check_fmu(path)
    }
}

/// `cosim check STUDY.toml`: what `cosim run` checks before it instantiates anything.
fn check_study(path: PathBuf) -> u8 {
    quiet_on_closed_stdout();
    let checked = (|| -> master::Result<(Study, master::system::SystemSpec)> {
        let mut study = master::load::user_study(&path)?;
        let mds = study.model_descriptions()?;
        study.check_sweep(&mds)?;
        let spec = study.spec(&mds, &[])?;
        Ok((study, spec))
    })();
    let (study, spec) = match checked {
        Ok(x) => x,
        Err(e) => return fail(&e),
    };
    // The spec's warnings (unconnected inputs, values that differ) went to the log already.
    let cases = study.sweep.as_ref().map_or(1, |s| s.len());
    println!(
        "[ ok ] {}: {} instances, {} connections, {cases} case{}; every name, connection and value \
         within the FMUs' declared ranges",
        path.display(),
        spec.instances.len(),
        spec.connections.len(),
        if cases == 1 { "" } else { "s" }
    );
    0
}

fn check_fmu(path: PathBuf) -> u8 {
    quiet_on_closed_stdout();
    let mut problems = 0;
    let say = |ok: bool, what: &str| println!("[{}] {what}", if ok { " ok " } else { "FAIL" });
    match master::archive::entry_names(&path) {
        Ok(names) => say(true, &format!("archive: zip with {} entries", names.len())),
        Err(e) => {
            say(false, &format!("archive: {e}"));
            return 2;
        }
    }
    let fmu = match Fmu::load(&path) {
        Ok(f) => f,
        Err(e) => {
            say(false, &e.to_string());
            return fail(&e);
        }
    };
    say(true, "archive: unpacked safely (no absolute paths, `..`, links; within the size limit)");
    let md = &fmu.md;
    say(
        true,
        &format!(
            "modelDescription.xml: FMI {} model `{}`, {} variables",
            md.fmi_version,
            md.model_name,
            md.variables.len()
        ),
    );
    for w in &md.warnings {
        say(false, &format!("modelDescription.xml: {w}"));
        problems += 1;
    }
    for l in md.lint() {
        say(false, &format!("modelDescription.xml: {l}"));
        problems += 1;
    }
    say(
        true,
        &format!("binary: {} loaded", fmu.binary.strip_prefix(&fmu.dir).unwrap_or(&fmu.binary).display()),
    );
    if fmu.missing_functions.is_empty() {
        say(
            true,
            if md.is_fmi3() {
                "binary: all 75 FMI 3.0 functions exported"
            } else {
                "binary: all 34 FMI 2.0 co-simulation functions exported"
            },
        );
    } else {
        say(false, &format!("binary: missing {}", fmu.missing_functions.join(", ")));
        problems += 1;
    }
    match smoke_run(&fmu) {
        Ok(m) => say(true, &format!("smoke run: {m}")),
        Err(e) => {
            say(false, &format!("smoke run: {e}"));
            return 1;
        }
    }
    if problems > 0 {
        println!("{problems} problem(s) found");
        2
    } else {
        println!("all checks passed");
        0
    }
}

/// The smoke run of `cosim check FMU`: instantiate, initialize, 10 steps, terminate.
fn smoke_run(fmu: &Arc<Fmu>) -> master::Result<String> {
    let md = &fmu.md;
    let de = md.default_experiment.clone().unwrap_or_default();
    let start = de.start_time.unwrap_or(0.0);
    let step = de
        .step_size
        .or_else(|| de.stop_time.map(|s| (s - start) / 100.0))
        .filter(|h| *h > 0.0)
        .unwrap_or(1e-3);
    // The DefaultExperiment's stop time is passed on, as `cosim run` does (an FMU may need
    // `stopTimeDefined`); the ten steps then stay within it.
    let stop = de.stop_time.filter(|s| *s > start);
    let step = stop.map_or(step, |s| step.min((s - start) / 10.0));
    let mut inst = Instance::new(fmu, "smoke", InstanceOptions::default())?;
    inst.setup_experiment(de.tolerance, start, stop)?;
    inst.enter_initialization_mode()?;
    inst.exit_initialization_mode()?;
    let outputs: Vec<_> = md.outputs().cloned().collect();
    let mut t = start;
    for k in 0..10 {
        if let StepOutcome::Discarded { .. } = inst.do_step(t, step)? {
            return Ok(format!("ended by the FMU after {k} steps"));
        }
        t = start + (k + 1) as f64 * step;
    }
    for o in &outputs {
        inst.get(o)?;
    }
    inst.terminate()?;
    Ok(format!("10 steps of {step} from t = {start}, {} outputs read", outputs.len()))
}

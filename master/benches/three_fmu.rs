//! The flagship closed loop (rotor + pins + controller, studies/flagship.toml's connections and
//! record list, case "active-pins") stepped by Jacobi for 2 s at 1 ms, in process.
//!
//! `cargo bench -p master --bench three_fmu` runs a criterion bench of the master's step loop
//! (`System::step` + `System::sample` + a copy of the row, per communication point; loading and
//! initialization not timed).
//!
//! With `COSIM_MASTERS_JSON=FILE` it instead runs the fixed protocol that
//! benches/compare/compare_masters.py reads (criterion is not run):
//! - `system_run_s`: the same step loop as above, `REPS` times (min and median);
//! - `fmu_do_step_s`: the time spent inside each FMU's `fmi2DoStep` over the same run, measured
//!   by a hand-written Jacobi loop over the same `Instance`s that reads a clock around every
//!   doStep call (the clock pair's own cost, calibrated, is subtracted). Its final recorded row
//!   must equal the System run's bit for bit (same inputs, so the FMUs did the same work);
//! - master overhead per FMU per step = (system_run_s - sum fmu_do_step_s) / (steps x FMUs).
//!
//! `COSIM_STUDY=FILE` runs that study instead of the Jacobi variant built from flagship.toml;
//! `COSIM_STOP` sets the horizon of the built variant (default 2 s); `COSIM_REPS` (default 15).

use criterion::{BatchSize, Criterion};
use master::model_description::BaseType;
use master::study::Study;
use master::system::{RunOptions, System, SystemSpec};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// studies/flagship.toml with `algorithm = "jacobi"`, no `order`, no sweep, stop = `stop`.
fn jacobi_variant(stop: f64) -> String {
    let text = std::fs::read_to_string(root().join("studies/flagship.toml")).expect("studies/flagship.toml");
    let mut out = String::new();
    for line in text.lines() {
        let l = line.trim_start();
        if l.starts_with("[sweep]") {
            break;
        }
        if l.starts_with("order =") {
            continue;
        }
        if l.starts_with("stop =") {
            out.push_str(&format!("stop = {stop:?}\n"));
        } else if l.starts_with("algorithm =") {
            out.push_str("algorithm = \"jacobi\"\n");
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

fn spec() -> Option<SystemSpec> {
    let study = match std::env::var_os("COSIM_STUDY") {
        Some(p) => Study::load(Path::new(&p)).expect("COSIM_STUDY"),
        None => {
            for f in ["rotor", "pins", "controller"] {
                if !root().join(format!("target/fmu/{f}.fmu")).is_file() {
                    eprintln!("SKIP three_fmu: target/fmu/{f}.fmu not found (run `cargo xtask pack`)");
                    return None;
                }
            }
            let stop = std::env::var("COSIM_STOP").ok().and_then(|s| s.parse().ok()).unwrap_or(2.0);
            // Parsed as if it were studies/flagship.toml, so its relative paths resolve.
            Study::parse(&jacobi_variant(stop), &root().join("studies/flagship.toml"))
                .expect("jacobi variant")
        }
    };
    let mds = study.model_descriptions().unwrap();
    let case = study.case(0);
    Some(study.spec(&mds, &case.values).unwrap())
}

fn ready(spec: &SystemSpec) -> System {
    let mut sys = System::new(spec.clone(), &RunOptions::default()).unwrap();
    sys.initialize().unwrap();
    sys
}

/// Communication points as the master computes them (start + k step).
fn points(spec: &SystemSpec) -> Vec<f64> {
    let (n, last) = spec.steps();
    let mut v: Vec<f64> = (1..=n).map(|k| spec.start + k as f64 * spec.step).collect();
    if last.is_some() {
        v.push(spec.stop);
    }
    v
}

/// The master's step loop; returns the rows (time + recorded values).
fn system_run(sys: &mut System, pts: &[f64], rows: &mut Vec<f64>) {
    rows.clear();
    for &t_next in pts {
        let h = t_next - sys.time();
        sys.step(h).unwrap();
        rows.push(t_next);
        rows.extend_from_slice(sys.sample().unwrap());
    }
}

/// Cost of one `Instant::now()` pair with an `elapsed`, as it contaminates a timed call, s.
fn clock_pair_cost() -> f64 {
    let n = 200_000;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let mut sum = Duration::ZERO;
        for _ in 0..n {
            let t0 = Instant::now();
            sum += std::hint::black_box(t0).elapsed();
        }
        best = best.min(sum.as_secs_f64() / n as f64);
    }
    best
}

/// Times of one instrumented run, s.
struct Instrumented {
    /// Inside each instance's fmi2DoStep.
    do_step: Vec<f64>,
    /// Inside the fmi2Get*/fmi2Set* calls that move the connected values.
    transfer: f64,
    /// Inside `System::sample` (the fmi2Get* calls of the recorded variables, and the row copy).
    sample: f64,
    /// Number of timed calls (for the clock correction).
    calls: u64,
    last_row: Vec<f64>,
}

/// ((source, destination, type), source value references, destination value references).
type Group = ((usize, usize, BaseType), Vec<u32>, Vec<u32>);

/// A hand Jacobi loop over the System's (initialized) instances, batching the connected values
/// as the System does (one get and one set per source, destination and type), that times
/// every FMU call. Clock pairs are not yet subtracted.
fn instrumented_run(spec: &SystemSpec, pts: &[f64]) -> Instrumented {
    let mut sys = ready(spec);
    // (src, dst, base) -> (src vrs, dst vrs), in first-appearance order.
    let mut groups: Vec<Group> = Vec::new();
    for c in &spec.connections {
        let key = (c.from.instance, c.to.instance, c.base);
        let (a, b) = (spec.var(c.from).value_reference, spec.var(c.to).value_reference);
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => {
                g.1.push(a);
                g.2.push(b);
            }
            None => groups.push((key, vec![a], vec![b])),
        }
    }
    let mut reals: Vec<Vec<f64>> = groups.iter().map(|g| vec![0.0; g.1.len()]).collect();
    let mut ints: Vec<Vec<i32>> = groups.iter().map(|g| vec![0; g.1.len()]).collect();
    let n = spec.instances.len();
    let mut do_step = vec![Duration::ZERO; n];
    let (mut transfer, mut sample) = (Duration::ZERO, Duration::ZERO);
    let mut calls = 0u64;
    let mut t = spec.start;
    for &t_next in pts {
        let insts = sys.instances_mut();
        for (k, ((i, _, base), vrs, _)) in groups.iter().enumerate() {
            let t0 = Instant::now();
            match base {
                BaseType::Real => insts[*i].get_real(vrs, &mut reals[k]).unwrap(),
                BaseType::Integer => insts[*i].get_integer(vrs, &mut ints[k]).unwrap(),
                BaseType::Boolean => insts[*i].get_boolean(vrs, &mut ints[k]).unwrap(),
                BaseType::String => unreachable!("no String connections in this study"),
            }
            transfer += t0.elapsed();
        }
        for (k, ((_, j, base), _, vrs)) in groups.iter().enumerate() {
            let t0 = Instant::now();
            match base {
                BaseType::Real => insts[*j].set_real(vrs, &reals[k]).unwrap(),
                BaseType::Integer => insts[*j].set_integer(vrs, &ints[k]).unwrap(),
                BaseType::Boolean => insts[*j].set_boolean(vrs, &ints[k]).unwrap(),
                BaseType::String => unreachable!(),
            }
            transfer += t0.elapsed();
        }
        let h = t_next - t;
        for (i, inst) in insts.iter_mut().enumerate() {
            let t0 = Instant::now();
            inst.do_step(t, h).unwrap();
            do_step[i] += t0.elapsed();
        }
        let t0 = Instant::now();
        sys.refresh_outputs().unwrap();
        std::hint::black_box(sys.sample().unwrap());
        sample += t0.elapsed();
        calls += 2 * groups.len() as u64 + n as u64 + 1;
        t = t_next;
    }
    Instrumented {
        do_step: do_step.iter().map(Duration::as_secs_f64).collect(),
        transfer: transfer.as_secs_f64(),
        sample: sample.as_secs_f64(),
        calls,
        last_row: sys.sample().unwrap().to_vec(),
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn protocol(spec: &SystemSpec, out: &Path) {
    let reps: usize = std::env::var("COSIM_REPS").ok().and_then(|s| s.parse().ok()).unwrap_or(15);
    let pts = points(spec);
    let steps = pts.len();
    let n = spec.instances.len();
    let mut rows = Vec::with_capacity(steps * 64);
    let mut sys_times = Vec::new();
    let clock = clock_pair_cost();
    let mut per_fmu: Vec<Vec<f64>> = vec![Vec::new(); n];
    let (mut transfer, mut sample) = (Vec::new(), Vec::new());
    // Interleaved, so that a burst of load on the machine hits both kinds of run alike.
    for _ in 0..reps {
        let mut sys = ready(spec);
        let t0 = Instant::now();
        system_run(&mut sys, &pts, &mut rows);
        sys_times.push(t0.elapsed().as_secs_f64());
        let final_row = sys.sample().unwrap().to_vec();
        drop(sys);
        let ins = instrumented_run(spec, &pts);
        assert!(
            ins.last_row
                .iter()
                .zip(&final_row)
                .all(|(a, b)| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())),
            "the instrumented loop diverged from the System run: {:?} vs {final_row:?}",
            ins.last_row
        );
        for (i, s) in ins.do_step.iter().enumerate() {
            per_fmu[i].push((s - clock * steps as f64).max(0.0));
        }
        let groups_calls = (ins.calls - (n as u64 + 1) * steps as u64) as f64;
        transfer.push((ins.transfer - clock * groups_calls).max(0.0));
        sample.push((ins.sample - clock * steps as f64).max(0.0));
    }
    let names: Vec<&str> = spec.instances.iter().map(|i| i.name.as_str()).collect();
    let fmu_med: Vec<f64> = per_fmu.iter_mut().map(|v| median(v)).collect();
    let fmu_min: Vec<f64> = per_fmu.iter().map(|v| v.iter().copied().fold(f64::INFINITY, f64::min)).collect();
    let sys_min = sys_times.iter().copied().fold(f64::INFINITY, f64::min);
    let sys_med = median(&mut sys_times.clone());
    let overhead_med = (sys_med - fmu_med.iter().sum::<f64>()) / (steps * n) as f64;
    let transfer_med = median(&mut transfer);
    let sample_med = median(&mut sample);
    let bookkeeping_med =
        (sys_med - fmu_med.iter().sum::<f64>() - transfer_med - sample_med) / (steps * n) as f64;
    let overhead_min = (sys_min - fmu_min.iter().sum::<f64>()) / (steps * n) as f64;
    let list = |v: &[f64]| v.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(", ");
    let json = format!(
        "{{\n  \"steps\": {steps},\n  \"instances\": [{}],\n  \"reps\": {reps},\n  \"system_run_s\": [{}],\n  \"system_run_min_s\": {sys_min:e},\n  \"system_run_median_s\": {sys_med:e},\n  \"clock_pair_s\": {clock:e},\n  \"fmu_do_step_median_s\": [{}],\n  \"fmu_do_step_min_s\": [{}],\n  \"fmu_transfer_get_set_median_s\": {transfer_med:e},\n  \"fmu_sample_get_median_s\": {sample_med:e},\n  \"bookkeeping_per_fmu_step_median_s\": {bookkeeping_med:e},\n  \"overhead_per_fmu_step_median_s\": {overhead_med:e},\n  \"overhead_per_fmu_step_min_s\": {overhead_min:e}\n}}\n",
        names.iter().map(|s| format!("\"{s}\"")).collect::<Vec<_>>().join(", "),
        list(&sys_times),
        list(&fmu_med),
        list(&fmu_min),
    );
    std::fs::write(out, &json).unwrap();
    eprint!("{json}");
}

fn main() {
    let Some(spec) = spec() else { return };
    if let Some(out) = std::env::var_os("COSIM_MASTERS_JSON") {
        protocol(&spec, Path::new(&out));
        return;
    }
    let pts = points(&spec);
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    let mut rows = Vec::with_capacity(pts.len() * 64);
    c.bench_function("flagship_jacobi_3fmu_step_loop", |b| {
        b.iter_batched(
            || ready(&spec),
            |mut sys| {
                system_run(&mut sys, &pts, &mut rows);
                sys
            },
            BatchSize::PerIteration,
        )
    });
    c.final_summary();
}

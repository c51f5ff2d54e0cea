//! A 64-case sweep (benches/sweep64.toml: rotor.fmu with 4 pins, 2 s at 1 ms, drive torque x
//! unbalance, 8 x 8) through `master::sweep::run_study`, with 1 and 2 jobs: everything a sweep
//! does per case (unpack and dlopen the FMU, instantiate, initialize, 2000 steps, a CSV every
//! 10th point, the summary JSON) plus the sweep table. `cargo bench -p master --bench sweep`.
//! Needs target/fmu/rotor.fmu (`cargo xtask pack`); skipped if it is absent.
//! Speed-up = time(jobs 1) / time(jobs 2); the ideal on this 2-core machine is 2.
#![allow(missing_docs)] // criterion_group! defines an undocumented public function

use criterion::{criterion_group, criterion_main, Criterion};
use master::study::Study;
use master::sweep::{run_study, StudyOptions};
use std::path::PathBuf;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    if !root.join("target/fmu/rotor.fmu").is_file() {
        eprintln!("SKIP sweep: target/fmu/rotor.fmu not found (run `cargo xtask pack`)");
        return;
    }
    let study = Study::load(&root.join("benches/sweep64.toml")).expect("benches/sweep64.toml");
    assert_eq!(study.case_count(), 64);
    let out = tempfile::tempdir().unwrap();
    let mut g = c.benchmark_group("sweep64_rotor_2s");
    g.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(6));
    for jobs in [1usize, 2] {
        let opts =
            StudyOptions { jobs, out: Some(out.path().join(format!("jobs{jobs}"))), ..Default::default() };
        g.bench_function(format!("jobs_{jobs}"), |b| {
            b.iter(|| {
                let o = run_study(&study, &opts).unwrap();
                assert_eq!(o.failed(), 0);
                o
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

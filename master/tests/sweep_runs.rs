//! Sweeps that are stopped, killed, resumed, sharded and merged, or crash in a case: every run
//! here is a child `cosim` process, as a user or a batch scheduler runs it.

mod common;

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

fn dahlquist() -> Option<PathBuf> {
    common::packed("dahlquist")
}

fn cosim(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cosim"));
    c.current_dir(dir);
    c
}

fn run(dir: &Path, args: &[&str]) -> Output {
    cosim(dir).args(args).output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A sweep of `n` dahlquist cases with `steps` communication steps each, into `out`.
fn sweep(dir: &Path, fmu: &Path, name: &str, n: usize, steps: usize, extra: &str) -> PathBuf {
    let ks: Vec<String> = (0..n).map(|i| format!("{}.0", i + 1)).collect();
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(
        &p,
        format!(
            "[experiment]\nstop = 1.0\nstep = {}\n[fmu.a]\npath = \"{}\"\n[record]\nvariables = [\"a.x\"]\nevery = 1000\n\
             {extra}\n[sweep.values]\n\"a.k\" = [{}]\n",
            1.0 / steps as f64,
            fmu.display(),
            ks.join(", ")
        ),
    )
    .unwrap();
    p
}

fn read(p: impl AsRef<Path>) -> String {
    std::fs::read_to_string(p.as_ref()).unwrap_or_else(|e| panic!("{}: {e}", p.as_ref().display()))
}

fn statuses(table: &str) -> Vec<String> {
    table.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().to_string()).collect()
}

#[test]
fn a_folder_of_another_study_is_refused_and_force_empties_it() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    sweep(d.path(), &fmu, "a", 3, 10, "");
    sweep(d.path(), &fmu, "b", 4, 10, "");
    assert!(run(d.path(), &["run", "a.toml", "--out", "out"]).status.success());
    // The same study again is fine (a rerun); another one is not.
    assert!(run(d.path(), &["run", "a.toml", "--out", "out"]).status.success());
    let o = run(d.path(), &["run", "b.toml", "--out", "out"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("refusing to write into out: the study differs"), "{}", text(&o));
    assert_eq!(statuses(&read(d.path().join("out/sweep.csv"))).len(), 3, "the old results are intact");
    let o = run(d.path(), &["run", "b.toml", "--out", "out", "--force"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(statuses(&read(d.path().join("out/sweep.csv"))).len(), 4);
    assert!(
        !d.path().join("out/cases/0003.csv").exists()
            || read(d.path().join("out/manifest.json")).contains("\"cases\": 4")
    );
    // A single run into a shard other than 1 runs nothing: the base case runs once.
    let single = d.path().join("one.toml");
    std::fs::write(
        &single,
        format!("[experiment]\nstop = 1.0\nstep = 0.1\n[fmu.a]\npath = \"{}\"\n", fmu.display()),
    )
    .unwrap();
    assert!(run(d.path(), &["run", "one.toml", "--out", "one", "--shard", "2/2"]).status.success());
    assert!(!d.path().join("one/results.csv").exists());
    assert!(run(d.path(), &["run", "one.toml", "--out", "one", "--shard", "1/2"]).status.success());
    assert!(d.path().join("one/results.csv").exists());
}

/// Starts a sweep, waits until `done` of its cases are in the table, then sends `signal`.
fn interrupt(dir: &Path, args: &[&str], table: &Path, done: usize, signal: i32) -> Output {
    let child = cosim(dir)
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let part = table.with_file_name(format!(".{}.part", table.file_name().unwrap().to_string_lossy()));
    let t0 = std::time::Instant::now();
    while t0.elapsed() < Duration::from_secs(60) {
        if std::fs::read_to_string(&part).is_ok_and(|t| t.lines().count() > done) {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // SAFETY: a signal to our own child.
    unsafe { libc::kill(child.id() as i32, signal) };
    child.wait_with_output().unwrap()
}

#[test]
fn sigint_and_sigterm_keep_the_finished_cases_and_resume_gives_the_uninterrupted_result() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    sweep(d.path(), &fmu, "long", 6, 400_000, "");
    let whole = run(d.path(), &["run", "long.toml", "--out", "whole"]);
    assert!(whole.status.success(), "{}", text(&whole));
    for (signal, code, name) in [(libc::SIGINT, 130, "SIGINT"), (libc::SIGTERM, 143, "SIGTERM")] {
        let out = format!("int-{code}");
        let o = interrupt(
            d.path(),
            &["run", "long.toml", "--out", &out],
            &d.path().join(&out).join("sweep.csv"),
            2,
            signal,
        );
        assert_eq!(o.status.code(), Some(code), "{name}: {}", text(&o));
        assert!(
            text(&o).contains(&format!("interrupted by {name}")) && text(&o).contains("--resume"),
            "{}",
            text(&o)
        );
        let table = read(d.path().join(&out).join("sweep.csv"));
        let st = statuses(&table);
        assert_eq!(st.len(), 6, "a row for every case: {table}");
        let finished = st.iter().take_while(|s| *s == "completed").count();
        assert!((2..6).contains(&finished), "{st:?}");
        assert!(st[finished..].iter().all(|s| s == "interrupted"), "{st:?}");
        // Finished cases have their files; interrupted ones have none, not even cut ones.
        for k in 0..6 {
            let csv = d.path().join(&out).join(format!("cases/{k:04}.csv"));
            assert_eq!(csv.exists(), k < finished, "case {k}");
        }
        assert!(read(d.path().join(&out).join("summary.json")).contains("\"status\": \"interrupted\""));
        let o = run(d.path(), &["run", "long.toml", "--out", &out, "--resume"]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains(&format!("{finished} cases kept")), "{}", text(&o));
        assert_eq!(read(d.path().join(&out).join("sweep.csv")), read(d.path().join("whole/sweep.csv")));
        for k in 0..6 {
            let p = format!("cases/{k:04}.csv");
            assert_eq!(read(d.path().join(&out).join(&p)), read(d.path().join("whole").join(&p)), "{p}");
        }
    }
    // No temporary folder of a finished cosim is left behind.
    let mine: Vec<_> = std::fs::read_dir(std::env::temp_dir())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| {
            n.starts_with("cosim-")
                && n.split('-').nth(1).and_then(|p| p.parse::<i32>().ok()).is_some_and(dead)
        })
        .collect();
    assert!(mine.is_empty(), "left behind: {mine:?}");
}

fn dead(pid: i32) -> bool {
    // SAFETY: signal 0 only checks that the process exists.
    unsafe { libc::kill(pid, 0) != 0 }
}

#[test]
fn a_killed_sweep_leaves_only_whole_files_and_resumes() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    sweep(d.path(), &fmu, "long", 5, 400_000, "");
    assert!(run(d.path(), &["run", "long.toml", "--out", "whole"]).status.success());
    let o = interrupt(
        d.path(),
        &["run", "long.toml", "--out", "k"],
        &d.path().join("k/sweep.csv"),
        2,
        libc::SIGKILL,
    );
    assert_eq!(o.status.signal(), Some(libc::SIGKILL));
    let k = d.path().join("k");
    // No final table, no cut case file: the table's rows so far are in its .part.
    assert!(!k.join("sweep.csv").exists());
    let part = read(k.join(".sweep.csv.part"));
    assert!(part.ends_with('\n') && statuses(&part).iter().all(|s| s == "completed"), "{part}");
    for e in std::fs::read_dir(k.join("cases")).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.starts_with('.') {
            let n: usize = name[..4].parse().unwrap();
            assert!(n < statuses(&part).len(), "{name} is final but its row is not");
        }
    }
    // The lock died with the process: a resume can take the folder.
    let o = run(d.path(), &["run", "long.toml", "--out", "k", "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(read(k.join("sweep.csv")), read(d.path().join("whole/sweep.csv")));
}

#[test]
fn two_masters_cannot_write_one_folder() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    sweep(d.path(), &fmu, "long", 4, 400_000, "");
    let first = cosim(d.path())
        .args(["run", "long.toml", "--out", "o"])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !d.path().join("o/manifest.json").exists() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let o = run(d.path(), &["run", "long.toml", "--out", "o"]);
    let mut first = first;
    assert!(first.wait().unwrap().success());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("being written by another cosim"), "{}", text(&o));
}

#[test]
fn shards_merge_to_the_unsharded_result_and_mixed_or_missing_shards_are_refused() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    let body = "[sweep]\nmode = \"latin-hypercube\"\nsamples = 5\nseed = 3\n[sweep.random]\n\"a.x0\" = { uniform = [0.5, 1.5] }\n";
    let p = d.path().join("e.toml");
    std::fs::write(
        &p,
        format!(
            "[experiment]\nstop = 1.0\nstep = 0.01\n[fmu.a]\npath = \"{}\"\n[record]\nvariables = [\"a.x\"]\n\
             [sweep.values]\n\"a.k\" = [1.0, 2.0]\n{body}",
            fmu.display()
        ),
    )
    .unwrap();
    assert!(run(d.path(), &["run", "e.toml", "--out", "whole"]).status.success());
    // Three shards in one folder, and four in four folders (a cluster without shared disk).
    for i in 1..=3 {
        assert!(run(d.path(), &["run", "e.toml", "--out", "sh", "--shard", &format!("{i}/3")])
            .status
            .success());
    }
    let o = run(d.path(), &["merge", "sh"]);
    assert!(o.status.success(), "{}", text(&o));
    let dirs: Vec<String> = (1..=4).map(|i| format!("f{i}")).collect();
    for (i, dir) in dirs.iter().enumerate() {
        let s = format!("{}/4", i + 1);
        assert!(run(d.path(), &["run", "e.toml", "--out", dir, "--shard", &s]).status.success());
    }
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(String::as_str));
    assert!(run(d.path(), &args).status.success());
    for f in ["sweep.csv", "statistics.csv"] {
        assert_eq!(read(d.path().join("sh").join(f)), read(d.path().join("whole").join(f)), "{f}");
        assert_eq!(read(d.path().join("f1").join(f)), read(d.path().join("whole").join(f)), "{f}");
    }
    // A shard of another study (changed seed) is refused.
    std::fs::write(&p, read(&p).replace("seed = 3", "seed = 4")).unwrap();
    assert!(run(d.path(), &["run", "e.toml", "--out", "other", "--shard", "2/4"]).status.success());
    let o = run(d.path(), &["merge", "f1", "other"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("hold different runs: the study differs"), "{}", text(&o));
    // A row that is not its shard's (or not the sweep's) is refused.
    let f2 = d.path().join("f2/sweep-shard-2-of-4.csv");
    let good = read(&f2);
    let mut bad = good.clone();
    bad.push_str(&good.lines().nth(1).unwrap().replacen("1,", "7,", 1));
    bad.push('\n');
    std::fs::write(&f2, bad).unwrap();
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(String::as_str));
    let o = run(d.path(), &args);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("case 7 does not belong to shard 2 of 4"), "{}", text(&o));
    std::fs::write(&f2, good).unwrap();
    // A missing shard is reported with its cases and what to run.
    std::fs::remove_file(d.path().join("sh/sweep-shard-2-of-3.csv")).unwrap();
    let o = run(d.path(), &["merge", "sh"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("3 of 10 cases have no final result (1, 4, 7)") && text(&o).contains("2/3"),
        "{}",
        text(&o)
    );
}

#[test]
fn shard_auto_reads_slurm_and_kubernetes() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    sweep(d.path(), &fmu, "s", 8, 10, "");
    let o = cosim(d.path())
        .args(["run", "s.toml", "--out", "o", "--shard", "auto"])
        .env("SLURM_ARRAY_TASK_ID", "7")
        .env("SLURM_ARRAY_TASK_MIN", "5")
        .env("SLURM_ARRAY_TASK_COUNT", "4")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let t = read(d.path().join("o/sweep-shard-3-of-4.csv"));
    assert_eq!(
        t.lines().skip(1).map(|l| l.split(',').next().unwrap().to_string()).collect::<Vec<_>>(),
        ["2", "6"]
    );
    let o = cosim(d.path())
        .args(["run", "s.toml", "--out", "o", "--shard", "auto", "--shards", "4"])
        .env("JOB_COMPLETION_INDEX", "0")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(d.path().join("o/sweep-shard-1-of-4.csv").exists());
    let o = cosim(d.path())
        .args(["run", "s.toml", "--shard", "auto"])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("neither is set"), "{}", text(&o));
}

/// `dir/s.toml`: a sweep of three cases of tests/fmus/fatal.c built with `flag`, the middle one
/// reaching its fault at t = 0.5; false (with a skip message) when gcc cannot build it.
fn fatal_sweep(dir: &Path, flag: &str) -> bool {
    let Some(fmu) = common::c_fmu(dir, "fatal", include_str!("fmus/fatal.xml"), &[flag]) else {
        return false;
    };
    std::fs::write(
        dir.join("s.toml"),
        format!(
            "[experiment]\nstop = 1.0\nstep = 0.01\n[fmu.f]\npath = \"{}\"\n[sweep.values]\n\"f.fatal_at\" = [1e300, 0.5, 1e300]\n",
            fmu.display()
        ),
    )
    .unwrap();
    true
}

#[test]
fn an_isolated_case_that_aborts_fails_alone() {
    let d = tempfile::tempdir().unwrap();
    if !fatal_sweep(d.path(), "-DABORTS") {
        return;
    }
    let o = run(d.path(), &["run", "s.toml", "--out", "iso", "--isolate", "--jobs", "2"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let table = read(d.path().join("iso/sweep.csv"));
    assert_eq!(statuses(&table), ["completed", "crashed", "completed"], "{table}");
    let crashed = table.lines().nth(2).unwrap();
    assert!(crashed.contains("killed by signal 6"), "{crashed}");
    assert!(text(&o).contains("during fmi2DoStep of instance `f`"), "the child's last words: {}", text(&o));
    // Without isolation the abort takes the whole sweep down.
    let o = run(d.path(), &["run", "s.toml", "--out", "plain"]);
    assert_eq!(o.status.signal(), Some(libc::SIGABRT));
}

/// A child killed where no handler runs (SIGKILL) after unrelated chatter on stderr: the table
/// says the signal and quotes the line as its last one, not as the cause (issue 32 item 13).
#[test]
fn a_crash_without_the_handlers_line_quotes_the_last_line_as_such() {
    let d = tempfile::tempdir().unwrap();
    if !fatal_sweep(d.path(), "-DKILLED") {
        return;
    }
    let o = run(d.path(), &["run", "s.toml", "--out", "iso", "--isolate"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let table = read(d.path().join("iso/sweep.csv"));
    let crashed = table.lines().nth(2).unwrap();
    assert!(crashed.contains("killed by signal 9"), "{crashed}");
    assert!(crashed.contains("its last line on stderr was: fatal.c: some unrelated chatter"), "{crashed}");
}

/// Issue 32 item 5 (isolated_children_have_no_time_limit): a child stuck in fmi2DoStep (the
/// FMU calls pause() for ever; the child's SIGTERM handler only sets a flag) is stopped at --case-timeout (SIGTERM, then SIGKILL), its case `failed`, the others complete,
/// sweep.csv is written and no process is left behind.
#[test]
fn an_isolated_case_that_hangs_is_stopped_at_its_time_limit() {
    let d = tempfile::tempdir().unwrap();
    if !fatal_sweep(d.path(), "-DHANGS") {
        return;
    }
    let started = std::time::Instant::now();
    let o = run(d.path(), &["run", "s.toml", "--out", "iso", "--isolate", "--case-timeout", "2"]);
    let took = started.elapsed().as_secs_f64();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let table = read(d.path().join("iso/sweep.csv"));
    assert_eq!(statuses(&table), ["completed", "failed", "completed"], "{table}");
    assert!(table.lines().nth(2).unwrap().contains("exceeded --case-timeout 2 s"), "{table}");
    // 2 s, at most 5 s more for SIGKILL, and the two quick cases.
    assert!(took < 15.0, "{took} s");
    // No child left: none of this test's cosim run-case processes is alive.
    let ps = Command::new("pgrep")
        .args(["-f", &format!("run-case {}", d.path().join("s.toml").display())])
        .output();
    if let Ok(ps) = ps {
        assert!(
            String::from_utf8_lossy(&ps.stdout).trim().is_empty(),
            "left behind: {}",
            String::from_utf8_lossy(&ps.stdout)
        );
    }
    // Without --isolate the limit cannot be kept: refused.
    let o = run(d.path(), &["run", "s.toml", "--out", "plain", "--case-timeout", "2"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--case-timeout needs --isolate"), "{}", text(&o));
}

/// `--fmu-logging` reaches an isolated case's process at the parent's log level (issue 30 item
/// 6): with -v the FMU's OK-level message comes back as the in-process run prints it, without
/// -v it does not; and a single run isolated writes results.csv, as in process.
#[test]
fn fmu_logging_reaches_an_isolated_case_at_the_parents_level() {
    let Some(fmu) = common::packed("oscillator") else { return };
    let d = tempfile::tempdir().unwrap();
    let study = format!("[experiment]\nstop = 0.05\nstep = 1e-3\n[fmu.osc]\npath = \"{}\"\n", fmu.display());
    std::fs::write(d.path().join("s.toml"), study).unwrap();
    let line = "debug: [osc] logEvents: initialized at t = 0";
    let o = run(d.path(), &["-v", "run", "s.toml", "--fmu-logging", "--out", "plain"]);
    assert!(o.status.success() && text(&o).contains(line), "{}", text(&o));
    let o = run(d.path(), &["-v", "run", "s.toml", "--fmu-logging", "--isolate", "--out", "iso"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains(&format!("case 0: {line}")), "{}", text(&o));
    assert_eq!(read(d.path().join("iso/results.csv")), read(d.path().join("plain/results.csv")));
    let o = run(d.path(), &["run", "s.toml", "--fmu-logging", "--isolate", "--out", "quiet"]);
    assert!(o.status.success() && !text(&o).contains("logEvents"), "{}", text(&o));
}

#[test]
fn a_write_error_leaves_whole_rows_and_a_failed_summary() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("big.toml"),
        format!("[experiment]\nstop = 1.0\nstep = 1e-6\n[fmu.a]\npath = \"{}\"\n[record]\nvariables = [\"a.x\", \"a.k\"]\n", fmu.display()),
    )
    .unwrap();
    // A file size limit of 8 MiB (SIGXFSZ ignored, so writes fail with EFBIG): a full disk
    // for this process only, above the FMU's unpacked binary. The CSV would be about 50 MB.
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 8192; exec {} run big.toml --out o",
            env!("CARGO_BIN_EXE_cosim")
        ))
        .current_dir(d.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(4), "{}", text(&out));
    assert!(text(&out).contains(".results.csv.part"), "the message names the file: {}", text(&out));
    let part = read(d.path().join("o/.results.csv.part"));
    assert!(part.len() <= 8 << 20 && part.len() > 1 << 20, "{} bytes", part.len());
    assert!(part.ends_with('\n'), "the file ends on a whole row");
    for (i, line) in part.lines().enumerate() {
        assert_eq!(line.split(',').count(), 3, "row {i} is cut: {line:?}");
    }
    assert!(!d.path().join("o/results.csv").exists());
    let summary = read(d.path().join("o/summary.json"));
    assert!(summary.contains("\"status\": \"failed\"") && summary.contains("File too large"), "{summary}");
}

/// A sweep that writes no trajectories still reports each case's final values, the state at
/// the stop time (dahlquist: x(1) = e^-k exactly, the FMU steps with the exact exponential), not
/// the start values.
#[test]
fn final_values_without_trajectories_are_those_at_the_stop_time() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    let p = sweep(d.path(), &fmu, "f", 3, 100, "[output]\ndir = \"out\"\ntrajectories = false");
    let o = run(d.path(), &["run", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let table = read(d.path().join("out/sweep.csv"));
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "final:a.x").expect("a final:a.x column");
    for (i, line) in table.lines().skip(1).enumerate() {
        let x: f64 = line.split(',').nth(col).unwrap().parse().unwrap();
        let exact = (-((i + 1) as f64)).exp();
        assert!((x - exact).abs() <= 1e-12 * exact, "case {i}: x(1) = {x}, e^-k = {exact}");
    }
}

/// `--resume` keeps only rows of this study's cases (issue 32 item 9): a row whose value was
/// edited runs again, as does a case whose row was cut short by a kill; the table then equals
/// the uninterrupted one.
#[test]
fn resume_runs_again_what_is_not_this_studys_row_and_a_cut_last_line() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    sweep(d.path(), &fmu, "s", 4, 100, "");
    assert!(run(d.path(), &["run", "s.toml", "--out", "whole"]).status.success());
    let whole = read(d.path().join("whole/sweep.csv"));
    assert!(run(d.path(), &["run", "s.toml", "--out", "o"]).status.success());
    let table = d.path().join("o/sweep.csv");
    let mut lines: Vec<String> = read(&table).lines().map(String::from).collect();
    // Case 1 with another value of a.k (the 6th column), and case 3's line cut mid-way.
    let mut cells: Vec<String> = lines[2].split(',').map(String::from).collect();
    assert_eq!(cells[0], "1");
    cells[5] = "9".into();
    lines[2] = cells.join(",");
    let last = lines.pop().unwrap();
    let mut edited = lines.join("\n") + "\n";
    edited.push_str(&last[..last.len() / 2]);
    std::fs::write(&table, edited).unwrap();
    let o = run(d.path(), &["run", "s.toml", "--out", "o", "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("the row of case 1 is not this study's"), "{}", text(&o));
    assert!(text(&o).contains("cut short"), "{}", text(&o));
    assert_eq!(read(&table), whole);
}

/// An output the Sobol' indices cannot be estimated for is said, not left out silently (issue
/// 32 item 10): `a.steps` is the same in every run, `a.x` depends on `a.k`.
#[test]
fn a_sobol_output_without_indices_is_named_with_the_reason() {
    let Some(fmu) = dahlquist() else { return };
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("s.toml"),
        format!(
            "[experiment]\nstop = 1.0\nstep = 0.1\n[fmu.a]\npath = \"{}\"\n[record]\nvariables = [\"a.x\", \"a.steps\"]\n\
             [output]\ntrajectories = false\n[sweep]\nmode = \"sobol\"\nsamples = 8\nseed = 5\n[sweep.random]\n\
             \"a.k\" = {{ uniform = [0.5, 2.0] }}\n\"a.x0\" = {{ uniform = [0.5, 1.5] }}\n",
            fmu.display()
        ),
    )
    .unwrap();
    let o = run(d.path(), &["run", "s.toml", "--out", "o"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("no Sobol' indices of final:a.steps: it has the same value in every run"),
        "{}",
        text(&o)
    );
    let sens = read(d.path().join("o/sensitivity.csv"));
    assert!(sens.lines().any(|l| l.starts_with("final:a.x,a.k,")), "{sens}");
    assert!(!sens.contains("final:a.steps"), "{sens}");
}

//! `pinstudy run` takes `cosim run`'s flags (issue 30 item 6), as a user runs it: `--isolate`
//! gives the tables and metrics of a run in process, `--shard auto` takes its shard from a Slurm
//! job array, `--fmu-logging` reaches the isolated cases' processes, and bad input exits 2 as
//! in cosim. The FMUs come from `cargo xtask pack` (target/fmu, or the folder FMU_DIR names).

mod common;

use common::{closed_loop, ensemble_study, named_points, ok, pinstudy};
use std::path::{Path, PathBuf};
use std::process::Command;

fn read(p: impl AsRef<Path>) -> String {
    std::fs::read_to_string(p.as_ref()).unwrap_or_else(|e| panic!("{}: {e}", p.as_ref().display()))
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The cells of column `name` in a CSV's text.
fn column(csv: &str, name: &str) -> Vec<String> {
    let mut lines = csv.lines();
    let k = lines.next().unwrap().split(',').position(|c| c == name).unwrap_or_else(|| panic!("no {name}"));
    lines.map(|l| l.split(',').nth(k).unwrap().to_string()).collect()
}

/// Two points of three runs each: six cases.
fn six_runs(dir: &Path) -> PathBuf {
    ensemble_study(dir, "e", 3, 7, &[("slow", 100.0), ("fast", 400.0)])
}

#[test]
fn an_isolated_ensemble_gives_the_tables_of_a_run_in_process() {
    let d = tempfile::tempdir().unwrap();
    let study = six_runs(d.path());
    let (plain, iso) = (d.path().join("plain"), d.path().join("iso"));
    ok(&[&"run", &study, &"--out", &plain]);
    // The FMUs' log shows that each case ran in a child.
    let o =
        pinstudy(&[&"-v", &"run", &study, &"--isolate", &"--fmu-logging", &"--jobs", &"2", &"--out", &iso]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("case 5: debug: [rotor] logEvents"), "{}", stderr(&o));
    let table = read(plain.join("sweep.csv"));
    // The metrics are columns the isolated children computed: each case has its verdict.
    let captured = column(&table, "metric:captured");
    assert_eq!(captured.len(), 6);
    assert!(captured.iter().all(|c| c == "true" || c == "false"), "{captured:?}");
    assert_eq!(read(iso.join("sweep.csv")), table);
    assert_eq!(read(iso.join("statistics.csv")), read(plain.join("statistics.csv")));
}

#[test]
fn isolated_named_cases_give_the_report_of_a_run_in_process() {
    let d = tempfile::tempdir().unwrap();
    let text = closed_loop(2.0).replace("trajectories = false", "trajectories = true");
    let study = d.path().join("cases.toml");
    std::fs::write(&study, format!("{text}{}", named_points(&[("slow", 100.0), ("fast", 400.0)]))).unwrap();
    let (plain, iso) = (d.path().join("plain"), d.path().join("iso"));
    ok(&[&"run", &study, &"--out", &plain]);
    let o = pinstudy(&[&"-v", &"run", &study, &"--isolate", &"--fmu-logging", &"--out", &iso]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("case 1: debug: [rotor] logEvents"), "{}", stderr(&o));
    for f in ["sweep.csv", "cases/0000.metrics.json", "cases/0001.metrics.json"] {
        assert_eq!(read(iso.join(f)), read(plain.join(f)), "{f}");
    }
    // The report's tables (its rows name no folder).
    let rows = |dir: &Path| -> Vec<String> {
        read(dir.join("report.md")).lines().filter(|l| l.starts_with("| ")).map(String::from).collect()
    };
    let table = rows(&plain);
    assert!(table.iter().any(|l| l.starts_with("| slow |")), "{table:?}");
    assert_eq!(rows(&iso), table);
}

/// `pinstudy` in `dir` with a Slurm array task's variables.
fn in_slurm_task(id: &str, count: &str, args: &[&dyn AsRef<std::ffi::OsStr>]) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_pinstudy"));
    c.env("SLURM_ARRAY_TASK_ID", id)
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_COUNT", count)
        .env_remove("SLURM_ARRAY_TASK_STEP")
        .env_remove("JOB_COMPLETION_INDEX");
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

#[test]
fn shard_auto_runs_the_slurm_tasks_shard() {
    let d = tempfile::tempdir().unwrap();
    let study = six_runs(d.path());
    let all = d.path().join("all");
    ok(&[&"run", &study, &"--out", &all]);
    let whole = read(all.join("sweep.csv"));
    let lines: Vec<&str> = whole.lines().collect();
    // Task 2 of 2: the cases k with k mod 2 = 1, their rows those of the whole run.
    let out = d.path().join("shards");
    let o = in_slurm_task("2", "2", &[&"run", &study, &"--shard", &"auto", &"--out", &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let shard = read(out.join("sweep-shard-2-of-2.csv"));
    assert_eq!(column(&shard, "case"), ["1", "3", "5"]);
    let want: Vec<&str> = [0, 2, 4, 6].iter().map(|&i| lines[i]).collect();
    assert_eq!(shard.lines().collect::<Vec<_>>(), want);
    assert!(!out.join("sweep-shard-1-of-2.csv").exists());
    // --shards overrides Slurm's count.
    let o =
        in_slurm_task("2", "2", &[&"run", &study, &"--shard", &"auto", &"--shards", &"3", &"--out", &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(column(&read(out.join("sweep-shard-2-of-3.csv")), "case"), ["1", "4"]);
    // A task outside the array is bad input.
    let o = in_slurm_task("3", "2", &[&"run", &study, &"--shard", &"auto", &"--out", &out]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--shard: from Slurm's variables: shard 3 of 2"), "{}", stderr(&o));
}

#[test]
fn fmu_logging_reaches_the_isolated_cases_at_the_parents_level() {
    let d = tempfile::tempdir().unwrap();
    let study = ensemble_study(d.path(), "one", 1, 1, &[("slow", 100.0)]);
    let line = "case 0: debug: [rotor] logEvents: initialized at t = 0";
    let logged = |args: &[&dyn AsRef<std::ffi::OsStr>]| {
        let o = pinstudy(args);
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    let err = logged(&[&"-v", &"run", &study, &"--isolate", &"--fmu-logging", &"--out", &d.path().join("a")]);
    assert!(err.contains(line), "{err}");
    // Without -v the FMU's OK-level messages are not shown, in the parent or the child.
    let err = logged(&[&"run", &study, &"--isolate", &"--fmu-logging", &"--out", &d.path().join("b")]);
    assert!(!err.contains("logEvents"), "{err}");
    // Nor without --fmu-logging: the FMU logs nothing at OK level.
    let err = logged(&[&"-v", &"run", &study, &"--isolate", &"--out", &d.path().join("c")]);
    assert!(!err.contains("logEvents"), "{err}");
}

#[test]
fn bad_input_exits_2_as_in_cosim() {
    let d = tempfile::tempdir().unwrap();
    let study = six_runs(d.path());
    let not_a_study = d.path().join("nowhere.toml");
    let bad_toml = d.path().join("bad.toml");
    std::fs::write(&bad_toml, "[experiment\n").unwrap();
    let cases: [(&[&dyn AsRef<std::ffi::OsStr>], &str); 7] = [
        (&[&"run", &not_a_study], "nowhere.toml"),
        (&[&"run", &bad_toml], "bad.toml"),
        (&[&"run", &study, &"--case-timeout", &"5"], "--case-timeout needs --isolate"),
        (&[&"run", &study, &"--shard", &"3/2"], "--shard"),
        (&[&"run", &study, &"--jobs", &"many"], "invalid value 'many'"),
        (&[&"analyze", &d.path().join("none.csv")], "none.csv"),
        (&[&"report", &d.path().join("none")], "not a folder"),
    ];
    for (args, says) in cases {
        let o = pinstudy(args);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(says), "{says}: {}", stderr(&o));
    }
    // The flags are cosim's, with pinstudy's default of two jobs, and the exit codes are listed.
    let help = ok(&[&"run", &"--help"]);
    for flag in
        ["--isolate", "--case-timeout <SECONDS>", "--fmu-logging", "--shards <SHARDS>", "[default: 2]"]
    {
        assert!(help.contains(flag), "{flag}: {help}");
    }
    assert!(ok(&[&"--help"]).contains("2    bad input"));
}

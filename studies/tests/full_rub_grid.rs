//! The full-rub metric does not depend on the output grid (issue 29). It reads the rotor's
//! exact accounts where recorded: the whirl angle travelled (`whirl.travel`; unwrapping a
//! sampled orbit misses turns once a row holds more than half of one) and the contact time
//! (`wall.contact_time`; a row's contact flag counts a 55 µs impact as the whole row, which made
//! the adaptive flagship ensemble's P(full rub) 0.575 at a 10 ms grid against 0.015 at 1 ms). So the
//! flagship with pins never rubs and without them rubs to the end, at a 1 ms and a 50 ms grid.
//! Needs `cargo xtask pack` (target/fmu, or the folder FMU_DIR names).

use std::path::Path;
use std::process::Command;

/// `pinstudy run` of the flagship with the rotor's exact accounts recorded, one row in
/// `every`; each case's metrics by name.
fn flagship_metrics(every: usize) -> std::collections::BTreeMap<String, serde_json::Value> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let fmus = std::env::var_os("FMU_DIR").map_or_else(|| root.join("target/fmu"), std::path::PathBuf::from);
    assert!(fmus.join("rotor.fmu").exists(), "run `cargo xtask pack` first");
    let text = std::fs::read_to_string(root.join("studies/flagship.toml")).unwrap();
    let record = "variables = [\"rotor.x\", ";
    assert!(text.contains(record), "flagship.toml changed shape");
    let text = text
        .replace(
            record,
            &format!("every = {every}\n{record}\"rotor.whirl.travel\", \"rotor.wall.contact_time\", "),
        )
        .replace("\"../target/fmu/", &format!("\"{}/", fmus.display()));
    let d = tempfile::tempdir().unwrap();
    let study = d.path().join("flagship.toml");
    std::fs::write(&study, text).unwrap();
    let out = d.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_pinstudy"))
        .args(["run", "--jobs", "2", "--out"])
        .arg(&out)
        .arg(&study)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    ["active-pins", "no-pins"]
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let path = out.join("cases").join(format!("{k:04}.metrics.json"));
            (name.to_string(), serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap())
        })
        .collect()
}

#[test]
fn full_rub_is_the_same_at_a_fine_and_a_coarse_output_grid() {
    let (fine, coarse) = (flagship_metrics(1), flagship_metrics(50));
    // With the pins the disc does not rub; without, it rubs to the end.
    assert_eq!(fine["active-pins"]["full_rub"], false, "{}", fine["active-pins"]);
    assert_eq!(coarse["active-pins"]["full_rub"], false, "{}", coarse["active-pins"]);
    let (f, c) = (&fine["no-pins"], &coarse["no-pins"]);
    assert_eq!(
        (&f["full_rub"], &f["full_rub_at_end"]),
        (&serde_json::json!(true), &serde_json::json!(true)),
        "{f}"
    );
    assert_eq!((&c["full_rub"], &c["full_rub_at_end"]), (&f["full_rub"], &f["full_rub_at_end"]), "{c}");
    // Within four coarse rows: the window's ends, and so the onset, fall on rows.
    let onset = |m: &serde_json::Value| m["full_rub_onset"].as_f64().unwrap();
    assert!((onset(f) - onset(c)).abs() <= 0.2, "{} vs {}", onset(f), onset(c));
}

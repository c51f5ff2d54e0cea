//! `cosim merge DIR [DIR...]`: the shards of one sweep (`sweep-shard-I-of-N.csv`, in one shared
//! folder or in several) joined into the study's `sweep.csv`, `statistics.csv` and
//! `sensitivity.csv`, byte for byte what one unsharded run writes. Every folder must hold the
//! same manifest (study and FMUs), every case must be present exactly once; the missing ones
//! are listed, to be run again with `cosim run --shard I/N --resume`.

use crate::cases::Sweep;
use crate::error::{Error, Result};
use crate::output::{Manifest, OutputDir, STUDY_COPY};
use crate::study::Study;
use crate::sweep_table::{is_final, read_table, Aggregates, Header, TableWriter, FIXED};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What [`merge`] wrote.
#[derive(Debug)]
pub struct Merged {
    /// The merged sweep table.
    pub table: PathBuf,
    /// `statistics.csv`, for an ensemble.
    pub statistics: Option<PathBuf>,
    /// `sensitivity.csv`, for a Sobol' ensemble.
    pub sensitivity: Option<PathBuf>,
    /// The cases in the merged table.
    pub cases: usize,
    /// Cases whose row says `failed` or `crashed` (final, but not results).
    pub failed: Vec<usize>,
}

/// The shard tables in `dir`: (I, N, path).
fn shard_tables(dir: &Path) -> Result<Vec<(usize, usize, PathBuf)>> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(format!("reading {}", dir.display()), e))?;
    let mut out = Vec::new();
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        // The final name, or the .part a killed shard left (its rows are whole).
        let plain = name.strip_prefix('.').and_then(|n| n.strip_suffix(".part")).unwrap_or(&name);
        let Some(rest) = plain.strip_prefix("sweep-shard-").and_then(|r| r.strip_suffix(".csv")) else {
            continue;
        };
        let Some((i, n)) = rest.split_once("-of-") else { continue };
        if let (Ok(i), Ok(n)) = (i.parse(), n.parse()) {
            if plain == name || !dir.join(plain).exists() {
                out.push((i, n, dir.join(plain)));
            }
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}

/// Merges the shards found in `dirs` into `dirs[0]`.
pub fn merge(dirs: &[PathBuf]) -> Result<Merged> {
    let first = dirs.first().ok_or_else(|| Error::Usage("cosim merge needs a folder".into()))?;
    let manifest = common_manifest(first, &dirs[1..])?;
    let (text, sweep) = manifest_sweep(first, &manifest)?;
    let out = OutputDir::open(first, &manifest, &text, false, &[])?;
    let mut shards = Shards::default();
    for d in dirs {
        for (i, n, path) in shard_tables(d)? {
            shards.add(i, n, &path, &sweep)?;
        }
    }
    let Shards { header, count, rows } = shards;
    let header =
        header.ok_or_else(|| Error::Usage(format!("no sweep-shard-I-of-N.csv in {}", dirs_list(dirs))))?;
    refuse_missing(&rows, &sweep, count.unwrap_or(1))?;
    let n_values = sweep.value_columns().len();
    let fixed = FIXED.len();
    let h = Header {
        values: header[fixed..fixed + n_values].to_vec(),
        outcomes: header[fixed + n_values..header.len() - 1].to_vec(),
    };
    let table_path = first.join("sweep.csv");
    let mut table = TableWriter::create(&table_path, &header)?;
    let mut agg = Aggregates::new(&sweep, h, true);
    let mut failed = Vec::new();
    for (k, (row, _)) in &rows {
        if matches!(row[2].as_str(), "failed" | "crashed") {
            failed.push(*k);
        }
        agg.add(*k, row);
        table.row(row)?;
    }
    let table = table.finish()?;
    let (statistics, sensitivity) = agg.write(first, "")?;
    drop(out);
    Ok(Merged { table, statistics, sensitivity, cases: rows.len(), failed })
}

/// The manifest of `first`, which every one of `others` must hold too (same study, same FMUs).
fn common_manifest(first: &Path, others: &[PathBuf]) -> Result<Manifest> {
    let manifest = Manifest::read(first)?.ok_or_else(|| {
        Error::Usage(format!("{} has no manifest.json: not the output of `cosim run`", first.display()))
    })?;
    for d in others {
        let m = Manifest::read(d)?
            .ok_or_else(|| Error::Usage(format!("{} has no manifest.json", d.display())))?;
        if let Some(why) = manifest.difference(&m) {
            return Err(Error::Usage(format!(
                "{} and {} hold different runs: {why}",
                first.display(),
                d.display()
            )));
        }
    }
    Ok(manifest)
}

/// The study copy in `first` (its text) and its sweep, which must have the manifest's number
/// of cases.
fn manifest_sweep(first: &Path, manifest: &Manifest) -> Result<(String, Sweep)> {
    let copy = first.join(STUDY_COPY);
    let text =
        std::fs::read_to_string(&copy).map_err(|e| Error::io(format!("reading {}", copy.display()), e))?;
    let study = Study::parse(&text, &manifest.study_file)?;
    let sweep =
        study.sweep.ok_or_else(|| Error::Usage(format!("{}: the study has no sweep", copy.display())))?;
    if sweep.len() != manifest.cases {
        return Err(Error::Usage(format!(
            "{}: {} cases, the manifest says {}",
            copy.display(),
            sweep.len(),
            manifest.cases
        )));
    }
    Ok((text, sweep))
}

/// The final rows gathered from the shard tables so far.
#[derive(Default)]
struct Shards {
    /// The columns, the same in every table.
    header: Option<Vec<String>>,
    /// N of the shards' `I-of-N`, the same in every name.
    count: Option<usize>,
    /// Case index to its row and the table it came from.
    rows: BTreeMap<usize, (Vec<String>, PathBuf)>,
}

impl Shards {
    /// Adds the final rows of `path`, the table of shard `i` of `n`: each must be a case of
    /// that shard and in no other table.
    fn add(&mut self, i: usize, n: usize, path: &Path, sweep: &Sweep) -> Result<()> {
        if *self.count.get_or_insert(n) != n {
            return Err(Error::Usage(format!(
                "{}: a shard of {n}, the others are of {}",
                path.display(),
                self.count.unwrap_or(0)
            )));
        }
        let Some((h, table)) = read_table(path)? else { return Ok(()) };
        // The columns a table of this sweep has: fixed ones, the values, outcomes, error.
        let min_len = FIXED.len() + sweep.value_columns().len() + 1;
        if h.len() < min_len
            || h[..FIXED.len()] != FIXED
            || h[FIXED.len()..min_len - 1] != sweep.value_columns()[..]
        {
            return Err(Error::Usage(format!("{}: not a sweep table of this study", path.display())));
        }
        if *self.header.get_or_insert_with(|| h.clone()) != h {
            return Err(Error::Usage(format!(
                "{}: its columns differ from the other shards'",
                path.display()
            )));
        }
        for row in table {
            let k: usize = row[0].parse().map_err(|_| {
                Error::Usage(format!("{}: case `{}` is not an index", path.display(), row[0]))
            })?;
            // A row of another shard, or beyond the sweep, is not this shard's result.
            if k >= sweep.len() || k % n != i - 1 {
                return Err(Error::Usage(format!(
                    "{}: case {k} does not belong to shard {i} of {n} of this {}-case sweep",
                    path.display(),
                    sweep.len()
                )));
            }
            if !is_final(&row[2]) {
                continue;
            }
            if let Some((_, other)) = self.rows.get(&k) {
                return Err(Error::Usage(format!(
                    "case {k} is in {} and in {}: shards of one sweep must not overlap",
                    other.display(),
                    path.display()
                )));
            }
            self.rows.insert(k, (row, path.to_path_buf()));
        }
        Ok(())
    }
}

/// Every case of `sweep` must have a final row; the message lists (some of) those without
/// and the shards (of `n`) to run again.
fn refuse_missing(rows: &BTreeMap<usize, (Vec<String>, PathBuf)>, sweep: &Sweep, n: usize) -> Result<()> {
    let missing: Vec<usize> = (0..sweep.len()).filter(|k| !rows.contains_key(k)).collect();
    if missing.is_empty() {
        return Ok(());
    }
    let shards: std::collections::BTreeSet<usize> = missing.iter().map(|k| k % n + 1).collect();
    let shown: Vec<String> = missing.iter().take(20).map(|k| k.to_string()).collect();
    Err(Error::Usage(format!(
        "{} of {} cases have no final result ({}{}): run shards {} again with --resume",
        missing.len(),
        sweep.len(),
        shown.join(", "),
        if missing.len() > 20 { ", ..." } else { "" },
        shards.iter().map(|s| format!("{s}/{n}")).collect::<Vec<_>>().join(", ")
    )))
}

fn dirs_list(dirs: &[PathBuf]) -> String {
    dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ")
}

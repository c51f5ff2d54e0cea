//! The `.fmu` archive: `modelDescription.xml` at the root, the binary under
//! `binaries/<platform>/<modelIdentifier>.so`, and `documentation/index.html`; and the `main` of
//! an FMU crate's packing binary, which writes the archive of each FMI version it is given.

use std::io::Write;
use std::path::Path;
use zip::write::SimpleFileOptions;

/// What one FMI version's glue puts into an archive of a model.
pub struct Archive {
    /// `"2.0"` or `"3.0"`.
    pub version: &'static str,
    /// `modelDescription.xml`.
    pub description: String,
    /// `documentation/index.html`.
    pub documentation: String,
    /// The GUID (instantiation token) the description carries.
    pub token: String,
    /// The platform folder under `binaries/` (`linux64`, `x86_64-linux`).
    pub platform: &'static str,
}

/// A glue's archive of a model, as the packing binary asks for it.
pub type ArchiveFn = fn() -> Result<Archive, String>;

/// Write `out` (a `.fmu`) from `archive` and the compiled shared library `binary` of the model
/// `identifier`.
pub fn write_fmu(archive: &Archive, identifier: &str, binary: &Path, out: &Path) -> Result<(), String> {
    let so = std::fs::read(binary).map_err(|e| format!("{}: {e}", binary.display()))?;
    let ext = binary.extension().and_then(|e| e.to_str()).unwrap_or("so");
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let bin = format!("binaries/{}/{identifier}.{ext}", archive.platform);
    for (name, data) in [
        ("modelDescription.xml", archive.description.as_bytes()),
        (bin.as_str(), &so[..]),
        ("documentation/index.html", archive.documentation.as_bytes()),
    ] {
        zip.start_file(name, opts.unix_permissions(0o644)).map_err(|e| e.to_string())?;
        zip.write_all(data).map_err(|e| e.to_string())?;
    }
    zip.finish().map_err(|e| e.to_string())?;
    Ok(())
}

/// The `main` of an FMU crate's packing binary, over the archives of the versions it exports
/// (the first is the default): `<bin> [--fmi 3.0] xml | html | guid | pack BINARY OUT.fmu`.
///
/// A binary per FMU crate, rather than one tool linking all FMU crates, because every FMU crate
/// defines the same `fmi2*`/`fmi3*` symbols: two of them in one (debug) executable do not link.
pub fn main(identifier: &str, versions: &[ArchiveFn]) {
    let mut args: Vec<String> = std::env::args().collect();
    let usage = format!("usage: {} [--fmi VERSION] xml | html | guid | pack BINARY OUT.fmu", args[0]);
    let result = (|| {
        let mut chosen = None;
        if args.get(1).map(String::as_str) == Some("--fmi") {
            let wanted = args.get(2).cloned().ok_or(usage.clone())?;
            chosen = Some(wanted);
            args.drain(1..3);
        }
        let archives = versions.iter().map(|f| f()).collect::<Result<Vec<_>, _>>()?;
        let archive = match &chosen {
            None => archives.first().ok_or("no FMI version to export")?,
            Some(v) => archives
                .iter()
                .find(|a| a.version == v || a.version.starts_with(&format!("{v}.")))
                .ok_or_else(|| {
                    format!(
                        "--fmi {v}: this binary exports FMI {}",
                        archives.iter().map(|a| a.version).collect::<Vec<_>>().join(", ")
                    )
                })?,
        };
        match args.get(1).map(String::as_str) {
            Some("xml") => print!("{}", archive.description),
            Some("html") => print!("{}", archive.documentation),
            Some("guid") => println!("{}", archive.token),
            Some("pack") if args.len() == 4 => {
                write_fmu(archive, identifier, Path::new(&args[2]), Path::new(&args[3]))?
            }
            _ => return Err(usage.clone()),
        }
        Ok::<(), String>(())
    })();
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

//! The `.fmu` archive: `modelDescription.xml` at the root, the binary under
//! `binaries/linux64/<modelIdentifier>.so`, and `documentation/index.html`.

use crate::{description, Model};
use std::io::Write;
use std::path::Path;
use zip::write::SimpleFileOptions;

/// The FMI 2.0 platform folder of this build (FMI 3 names such as `x86_64-linux` fail in tools).
pub fn platform() -> Result<&'static str, String> {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => Ok("linux64"),
        ("linux", "x86") => Ok("linux32"),
        ("windows", "x86_64") => Ok("win64"),
        ("macos", _) => Ok("darwin64"),
        (os, arch) => Err(format!("no FMI 2.0 platform name for {os}/{arch}")),
    }
}

/// Write `out` (a `.fmu`) from the compiled shared library `binary` of model `M`.
pub fn write_fmu<M: Model>(binary: &Path, out: &Path) -> Result<(), String> {
    let so = std::fs::read(binary).map_err(|e| format!("{}: {e}", binary.display()))?;
    let ext = binary.extension().and_then(|e| e.to_str()).unwrap_or("so");
    let xml = description::model_description::<M>()?;
    let html = description::documentation::<M>()?;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file = std::fs::File::create(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let bin = format!("binaries/{}/{}.{ext}", platform()?, M::INFO.identifier);
    for (name, data) in [
        ("modelDescription.xml", xml.as_bytes()),
        (bin.as_str(), &so[..]),
        ("documentation/index.html", html.as_bytes()),
    ] {
        zip.start_file(name, opts.unix_permissions(0o644)).map_err(|e| e.to_string())?;
        zip.write_all(data).map_err(|e| e.to_string())?;
    }
    zip.finish().map_err(|e| e.to_string())?;
    Ok(())
}

/// The `main` of an FMU crate's packing binary:
/// `<bin> xml` prints `modelDescription.xml`; `<bin> pack BINARY OUT.fmu` writes the archive.
///
/// A binary per FMU crate, rather than one tool linking all FMU crates, because every FMU crate
/// defines the same 34 `fmi2*` symbols: two of them in one (debug) executable do not link.
pub fn main<M: Model>() {
    let args: Vec<String> = std::env::args().collect();
    let result = match args.get(1).map(String::as_str) {
        Some("xml") => description::model_description::<M>().map(|x| print!("{x}")),
        Some("html") => description::documentation::<M>().map(|x| print!("{x}")),
        Some("guid") => description::guid::<M>().map(|x| println!("{x}")),
        Some("pack") if args.len() == 4 => write_fmu::<M>(Path::new(&args[2]), Path::new(&args[3])),
        _ => Err(format!("usage: {} xml | html | guid | pack BINARY OUT.fmu", args[0])),
    };
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

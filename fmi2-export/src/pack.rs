//! What the FMI 2.0 archive holds (`fmu_model::pack` writes it): `modelDescription.xml` 2.0,
//! the binary under `binaries/linux64/`, `documentation/index.html`.

use crate::description;
use fmu_model::pack::Archive;
use fmu_model::Model;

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

/// The FMI 2.0 archive of `M`: an `fmu_model::pack::ArchiveFn`.
pub fn archive<M: Model>() -> Result<Archive, String> {
    Ok(Archive {
        version: "2.0",
        description: description::model_description::<M>()?,
        documentation: description::documentation::<M>()?,
        token: description::guid::<M>()?,
        platform: platform()?,
    })
}

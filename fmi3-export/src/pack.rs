//! What the FMI 3.0 archive holds (`fmu_model::pack` writes it): `modelDescription.xml` 3.0,
//! the binary under `binaries/x86_64-linux/`, `documentation/index.html`.

use crate::description;
use fmu_model::pack::Archive;
use fmu_model::Model;

/// The FMI 3.0 platform tuple of this build (`<arch>-<sys>`, section 2.5.1.1).
pub fn platform() -> Result<&'static str, String> {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => Ok("x86_64-linux"),
        ("linux", "aarch64") => Ok("aarch64-linux"),
        ("windows", "x86_64") => Ok("x86_64-windows"),
        ("macos", "x86_64") => Ok("x86_64-darwin"),
        ("macos", "aarch64") => Ok("aarch64-darwin"),
        (os, arch) => Err(format!("no FMI 3.0 platform tuple for {os}/{arch}")),
    }
}

/// The FMI 3.0 archive of `M`: an `fmu_model::pack::ArchiveFn`.
pub fn archive<M: Model>() -> Result<Archive, String> {
    Ok(Archive {
        version: "3.0",
        description: description::model_description::<M>()?,
        documentation: description::documentation::<M>()?,
        token: description::token::<M>()?,
        platform: platform()?,
    })
}

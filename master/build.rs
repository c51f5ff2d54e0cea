//! Builds the C shim for the FMI logger callback (C-variadic, so not definable in stable Rust).
fn main() {
    println!("cargo:rerun-if-changed=src/logger.c");
    cc::Build::new().file("src/logger.c").warnings(true).compile("cosim_logger");
}

//! The dahlquist FMU's packing tool: writes its model description or packs its `.fmu`
//! (`cargo xtask pack` runs it; see `fmu_model::pack::main`).
fn main() {
    use fmu_dahlquist::Dahlquist as M;
    fmu_model::pack::main(
        <M as fmu_model::Model>::INFO.identifier,
        &[fmi2_export::pack::archive::<M>, fmi3_export::pack::archive::<M>],
    )
}

fn main() {
    use fmu_oscillator::HalfOscillator as M;
    fmu_model::pack::main(
        <M as fmu_model::Model>::INFO.identifier,
        &[fmi2_export::pack::archive::<M>, fmi3_export::pack::archive::<M>],
    )
}

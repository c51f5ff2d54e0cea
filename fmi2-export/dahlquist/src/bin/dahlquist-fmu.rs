fn main() {
    fmi2_export::pack::main::<fmu_dahlquist::Dahlquist>()
}

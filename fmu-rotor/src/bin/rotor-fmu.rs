fn main() {
    fmi2_export::pack::main::<fmu_rotor::RotorFmu>()
}

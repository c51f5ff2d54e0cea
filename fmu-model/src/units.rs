//! The units a variable table may use, with their SI base-unit exponents: the
//! `<UnitDefinitions>` of `modelDescription.xml`, the same in FMI 2.0 and 3.0.

/// SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) of every unit a table may use.
pub const UNITS: &[(&str, [i8; 8])] = &[
    ("1", [0, 0, 0, 0, 0, 0, 0, 0]),
    ("kg", [1, 0, 0, 0, 0, 0, 0, 0]),
    ("m", [0, 1, 0, 0, 0, 0, 0, 0]),
    ("s", [0, 0, 1, 0, 0, 0, 0, 0]),
    ("rad", [0, 0, 0, 0, 0, 0, 0, 1]),
    ("1/s", [0, 0, -1, 0, 0, 0, 0, 0]),
    ("Hz", [0, 0, -1, 0, 0, 0, 0, 0]),
    ("m/s", [0, 1, -1, 0, 0, 0, 0, 0]),
    ("rad/s", [0, 0, -1, 0, 0, 0, 0, 1]),
    ("N", [1, 1, -2, 0, 0, 0, 0, 0]),
    ("N/m", [1, 0, -2, 0, 0, 0, 0, 0]),
    ("Pa", [1, -1, -2, 0, 0, 0, 0, 0]),
    ("N.s", [1, 1, -1, 0, 0, 0, 0, 0]),
    ("N.s/m", [1, 0, -1, 0, 0, 0, 0, 0]),
    ("N.m", [1, 2, -2, 0, 0, 0, 0, 0]),
    ("N.m.s/rad", [1, 2, -1, 0, 0, 0, 0, -1]),
    ("J", [1, 2, -2, 0, 0, 0, 0, 0]),
    ("kg.m2", [1, 2, 0, 0, 0, 0, 0, 0]),
    ("kg.m2/s", [1, 2, -1, 0, 0, 0, 0, 0]),
];
/// The attribute names of `<BaseUnit>`, in the order of [`UNITS`]' exponents.
pub const BASE_NAMES: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

/// The exponents of `unit`, if the table has it.
pub fn exponents(unit: &str) -> Option<[i8; 8]> {
    UNITS.iter().find(|(n, _)| *n == unit).map(|(_, e)| *e)
}

/// `<BaseUnit>`'s attributes for `unit`: the nonzero exponents, by base-unit name.
pub fn base_unit_attributes(unit: &str) -> Vec<(&'static str, String)> {
    let exps = exponents(unit).unwrap_or_default();
    exps.iter().enumerate().filter(|(_, e)| **e != 0).map(|(i, e)| (BASE_NAMES[i], e.to_string())).collect()
}

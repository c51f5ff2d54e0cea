//! The two macros each FMI version's `rules.rs` declares its state machine with: the set of its
//! phases as the Reference FMUs' bit masks ([`phase_set!`](crate::phase_set)), and its
//! functions with the phases each is allowed in ([`calling_sequence!`](crate::calling_sequence)).
//! The versions differ in their phases and their tables; the machinery is written once.

/// `phase_set!(Phase, Phases)`: for a field-less enum `Phase` with `Phase::ALL` (at most 8
/// variants), the set type `Phases`, a bit mask like the Reference FMUs' `MASK_*`, whose
/// `Debug` is the list of phases, `[Instantiated, InitializationMode]`.
#[macro_export]
macro_rules! phase_set {
    ($phase:ident, $set:ident) => {
        impl $phase {
            const fn bit(self) -> u8 {
                1 << self as u8
            }
        }

        /// A set of phases: the bit mask of the Reference FMUs (`MASK_fmi2SetReal`,
        /// `MASK_fmi3SetFloat64`, ...).
        #[derive(Clone, Copy, PartialEq, Eq, Hash)]
        pub struct $set(u8);

        impl $set {
            /// No phase.
            pub const NONE: $set = $set(0);
            /// Every phase.
            pub const ALL: $set = $set::of(&$phase::ALL);

            /// The set of `phases`.
            pub const fn of(phases: &[$phase]) -> $set {
                let mut bits = 0;
                let mut i = 0;
                while i < phases.len() {
                    bits |= phases[i].bit();
                    i += 1;
                }
                $set(bits)
            }

            /// Whether `phase` is in the set.
            #[inline]
            pub const fn contains(self, phase: $phase) -> bool {
                self.0 & phase.bit() != 0
            }

            /// The phases of the set, in the state machine's order.
            pub fn iter(self) -> impl Iterator<Item = $phase> {
                $phase::ALL.into_iter().filter(move |&p| self.contains(p))
            }
        }

        impl std::fmt::Debug for $set {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.debug_list().entries(self.iter()).finish()
            }
        }
    };
}

/// `calling_sequence! { names: NAMES[n], header: "fmi2FunctionTypes.h"; Function => "fmi2Name": phases, ... }`:
/// the enum `Function` of the version's functions, `Function::ALL`, `name()`, `allowed()` (a
/// table built at compile time: the per-step calls index it) and `check(phase)`, whose refusal
/// names the function, the phase and the phases it is allowed in; and `NAMES`, the C names in
/// header order. `Phase` and `Phases` ([`phase_set!`](crate::phase_set)) must be in scope.
#[macro_export]
macro_rules! calling_sequence {
    (names: $names:ident[$n:literal], header: $header:literal; $($function:ident => $name:literal: $phases:expr,)+) => {
        /// A function of the version's C interface.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Function {
            $(#[doc = concat!("`", $name, "`.")] $function),+
        }

        impl Function {
            #[doc = concat!("Every function, in the order of `", $header, "`.")]
            pub const ALL: [Function; $n] = [$(Function::$function),+];

            /// The C name.
            pub const fn name(self) -> &'static str {
                match self {
                    $(Function::$function => $name),+
                }
            }

            /// The phases in which the standard lets it be called: the calling-sequence table.
            #[inline]
            pub const fn allowed(self) -> Phases {
                const ALLOWED: [Phases; $n] = [$($phases),+];
                ALLOWED[self as usize]
            }

            /// Whether the function may be called in `phase`; `Err` is the refusal's text, naming
            /// the function, the phase and the phases it is allowed in.
            #[inline]
            pub fn check(self, phase: Phase) -> Result<(), String> {
                if self.allowed().contains(phase) {
                    Ok(())
                } else {
                    Err(self.not_allowed(phase))
                }
            }

            // Built out of line: the per-step calls stay small.
            #[cold]
            #[inline(never)]
            fn not_allowed(self, phase: Phase) -> String {
                format!("{} is not allowed in state {phase:?} (allowed in {:?})", self.name(), self.allowed())
            }
        }

        #[doc = concat!("The C names of the functions of `", $header, "`, in its order.")]
        pub const $names: [&str; $n] = [$($name),+];
    };
}

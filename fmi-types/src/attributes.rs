//! The enumerated attributes of a `<ScalarVariable>` in `modelDescription.xml` (FMI 2.0 section
//! 2.2.7, FMI 3.0 section 2.4.7): written by the exporters, read by the master, so all use these
//! and their strings are spelled once.

macro_rules! attribute {
    ($(#[$doc:meta])* $name:ident { $($variant:ident => $text:literal),+ $(,)? }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name {
            $(#[doc = concat!("`", $text, "`")] $variant),+
        }

        impl $name {
            /// Every value, in the standard's order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The attribute's text in `modelDescription.xml`.
            pub fn as_str(self) -> &'static str {
                match self {
                    $($name::$variant => $text),+
                }
            }

            /// The value an attribute text stands for, if any.
            pub fn parse(text: &str) -> Option<$name> {
                match text {
                    $($text => Some($name::$variant),)+
                    _ => None,
                }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }
    };
}

attribute!(
    /// `causality`.
    Causality {
        Parameter => "parameter",
        CalculatedParameter => "calculatedParameter",
        Input => "input",
        Output => "output",
        Local => "local",
        Independent => "independent",
    }
);

attribute!(
    /// `variability`.
    Variability {
        Constant => "constant",
        Fixed => "fixed",
        Tunable => "tunable",
        Discrete => "discrete",
        Continuous => "continuous",
    }
);

attribute!(
    /// `initial`.
    Initial {
        Exact => "exact",
        Approx => "approx",
        Calculated => "calculated",
    }
);

#[cfg(test)]
mod tests {
    use super::*;

    /// Every value reads back from its own text; unknown and differently cased texts do not.
    #[test]
    fn texts_round_trip() {
        for &c in Causality::ALL {
            assert_eq!(Causality::parse(c.as_str()), Some(c));
        }
        for &v in Variability::ALL {
            assert_eq!(Variability::parse(v.as_str()), Some(v));
        }
        for &i in Initial::ALL {
            assert_eq!(Initial::parse(&i.to_string()), Some(i));
        }
        assert_eq!(Causality::ALL.len(), 6);
        assert_eq!(Variability::ALL.len(), 5);
        assert_eq!(Causality::parse("Parameter"), None);
        assert_eq!(Initial::parse(""), None);
    }
}

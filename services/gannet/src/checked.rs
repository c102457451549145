//! Numbers with a range, checked where they are parsed: a run file or a `--set` that gives
//! `hidden = 0` is refused with the setting's line and what the value must be.

use serde::{Deserialize, Serialize};

macro_rules! checked {
    ($(#[$doc:meta])* $name:ident($t:ty, $raw:literal), $ok:expr, $want:literal) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize, Deserialize)]
        #[serde(try_from = $raw, into = $raw)]
        pub struct $name($t);

        impl $name {
            /// `v`, or why it is out of range.
            pub fn new(v: $t) -> Result<Self, String> {
                let ok: fn($t) -> bool = $ok;
                if ok(v) {
                    Ok(Self(v))
                } else {
                    Err(format!("{v}: want {}", $want))
                }
            }

            pub fn get(self) -> $t {
                self.0
            }
        }

        impl TryFrom<$t> for $name {
            type Error = String;
            fn try_from(v: $t) -> Result<Self, String> {
                Self::new(v)
            }
        }

        impl From<$name> for $t {
            fn from(v: $name) -> Self {
                v.0
            }
        }
    };
}

checked!(
    /// A finite number above zero.
    Positive(f64, "f64"), |v| v > 0.0 && v.is_finite(), "a finite number above zero"
);
checked!(
    /// A finite number, zero or more.
    NonNegative(f64, "f64"), |v| v >= 0.0 && v.is_finite(), "a finite number, zero or more"
);
checked!(
    /// A number above zero, infinity allowed (a patience that never runs out).
    Patience(f64, "f64"), |v| v > 0.0, "a number of seconds above zero (inf: for ever)"
);
impl Patience {
    /// As a duration; infinity (for ever) is about ten years, a deadline that far off can
    /// still be computed.
    pub fn duration(self) -> std::time::Duration {
        std::time::Duration::from_secs_f64(self.get().min(3.0e8))
    }
}

checked!(
    /// A number in (0, 1].
    Fraction(f64, "f64"), |v| v > 0.0 && v <= 1.0, "a number in (0, 1]"
);
checked!(
    /// A number in [0, 1).
    Ratio(f64, "f64"), |v| (0.0..1.0).contains(&v), "a number in [0, 1)"
);
checked!(
    /// A number that is not NaN.
    Number(f64, "f64"), |v| !v.is_nan(), "a number"
);
checked!(
    /// A whole number of at least one.
    Count(u32, "u32"), |v| v >= 1, "at least 1"
);
checked!(
    /// A whole number of at least one.
    Size(usize, "usize"), |v| v >= 1, "at least 1"
);
checked!(
    /// Hidden units of a network: enough for any arm, few enough to allocate.
    Hidden(usize, "usize"), |v| (1..=10_000).contains(&v), "1 to 10000"
);
checked!(
    /// Threads one evaluation of a network's cost runs on: 1 or 2.
    Threads(usize, "usize"), |v| (1..=2).contains(&v), "1 or 2"
);
checked!(
    /// How many samples or messages a store keeps: at least one, at most ten million.
    Capacity(usize, "usize"), |v| (1..=10_000_000).contains(&v), "1 to 10000000"
);

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    struct T {
        #[allow(dead_code)]
        n: Count,
        #[allow(dead_code)]
        x: Positive,
    }

    #[test]
    fn out_of_range_values_are_refused_at_their_line() {
        assert!(toml::from_str::<T>("n = 3\nx = 0.5").is_ok());
        let e = toml::from_str::<T>("n = 0\nx = 0.5")
            .unwrap_err()
            .to_string();
        assert!(e.contains("n = 0") && e.contains("at least 1"), "{e}");
        let e = toml::from_str::<T>("n = 1\nx = -2.0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x = -2.0") && e.contains("above zero"), "{e}");
        let e = toml::from_str::<T>("n = 1\nx = nan")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x = nan"), "{e}");
        assert!(Fraction::new(1.0).is_ok() && Fraction::new(1.5).is_err());
        assert!(Patience::new(f64::INFINITY).is_ok() && Patience::new(0.0).is_err());
        let forever = Patience::new(f64::INFINITY).unwrap().duration();
        assert!(tokio::time::Instant::now().checked_add(forever).is_some());
        assert!(NonNegative::new(0.0).is_ok() && NonNegative::new(f64::NAN).is_err());
    }
}

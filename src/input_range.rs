//! The documented range of every number a user gives, checked in one place.
//!
//! README's "Limits on input" promises values within 1e6: past that, sums and ranges of
//! values overflow to infinity (a CSV column spanning -9e307..9e307 has an infinite range
//! and the character it drives vanishes) and a picture is drawn far off its canvas. Every
//! source of numbers (CSV cells for sways and paths, command-line numbers, scene keys)
//! checks its values with a [`ValueRange`] here, so each refusal names the same range in
//! the same words and no source is forgotten.

/// The largest magnitude of a plain value: a CSV cell, a motion-capture channel.
pub const MAX_VALUE: f64 = 1e6;

/// An inclusive range a number must be finite and within.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueRange {
    /// The smallest value allowed.
    pub min: f64,
    /// The largest value allowed.
    pub max: f64,
}

/// Any plain value: within [`MAX_VALUE`] of zero.
pub const VALUE: ValueRange = ValueRange::new(-MAX_VALUE, MAX_VALUE);

/// The phase of an in-between (`render --phase`): 0 is pose A, 1 is pose B, and the motion
/// extrapolates at most one whole pose-to-pose step beyond either pose (farther, the figure
/// leaves its picture and nothing is drawn).
pub const PHASE: ValueRange = ValueRange::new(-1.0, 2.0);

impl ValueRange {
    /// The range `min..=max`.
    pub const fn new(min: f64, max: f64) -> ValueRange {
        ValueRange { min, max }
    }

    /// Whether `value` is finite and within the range.
    pub fn contains(&self, value: f64) -> bool {
        value.is_finite() && (self.min..=self.max).contains(&value)
    }

    /// `value` when it is within the range, else what is wrong with it, ready to follow a
    /// file, key or flag name: "`1e300` is outside -1..=2".
    pub fn check(&self, value: f64) -> Result<f64, String> {
        let (lo, hi) = (show(self.min), show(self.max));
        if self.contains(value) {
            Ok(value)
        } else if value.is_finite() {
            Err(format!("`{}` is outside {lo}..={hi}", show(value)))
        } else {
            Err(format!(
                "`{value}` is not a finite number (allowed: {lo}..={hi})"
            ))
        }
    }
}

/// A number as a person reads it: huge and tiny magnitudes in exponent form.
fn show(v: f64) -> String {
    if v != 0.0 && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_inside_pass_and_outside_are_named_with_the_range() {
        assert_eq!(VALUE.check(-1e6), Ok(-1e6));
        assert_eq!(PHASE.check(0.5), Ok(0.5));
        assert_eq!(
            VALUE.check(9e307).unwrap_err(),
            "`9e307` is outside -1000000..=1000000"
        );
        assert_eq!(PHASE.check(2.5).unwrap_err(), "`2.5` is outside -1..=2");
        assert!(PHASE.check(f64::NAN).unwrap_err().contains("not a finite"));
        assert!(!VALUE.contains(f64::INFINITY));
    }
}

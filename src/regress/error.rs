//! Why a regression could not be fitted.

/// A problem with the data or settings given to the regression.
///
/// Callers that know where the data came from (a scene file, a component) wrap this in an
/// [`crate::error::InputError`] naming the file; the variants say what to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegressError {
    /// Too few data points for the flat-prior columns plus a noise estimate.
    #[error("{found} anchors given; the regression needs at least {needed}")]
    TooFewPoints {
        /// Points given.
        found: usize,
        /// Points needed.
        needed: usize,
    },
    /// An input or output value is NaN or infinite.
    #[error("{what} {index} is not finite")]
    NonFinite {
        /// Which array holds the bad value ("anchor", "target", "input", "output", ...).
        what: &'static str,
        /// The data point's index.
        index: usize,
    },
    /// All anchors lie on one line (or one point), so the affine part is not identifiable.
    #[error(
        "the {count} anchors lie on a line (spread across it {spread:.3e} px): \
         an affine map is not determined by them"
    )]
    Collinear {
        /// Number of anchors.
        count: usize,
        /// Standard deviation of the anchors across their principal line, in pixels.
        spread: f64,
    },
    /// The flat-prior (linear) columns are linearly dependent.
    #[error("the linear (flat-prior) columns of the design are linearly dependent")]
    DependentLinearColumns,
    /// Array lengths or dimensions disagree.
    #[error("shape mismatch: {0}")]
    Shape(String),
    /// A setting is out of its range.
    #[error("setting `{name}`: {what}")]
    Setting {
        /// The setting's name.
        name: &'static str,
        /// What is wrong with its value.
        what: String,
    },
}

use std::path::Path;

use crate::error::InputError;

/// Why a picture (or its label image) cannot be turned into shapes.
///
/// The shape stage never sees file names; [`ShapeError::into_input_error`] lets the caller
/// blame the right file, so the user reads which picture to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// No pixel of the picture has alpha >= 128: there is no character to animate.
    #[error("the picture is fully transparent (no pixel has alpha >= 128), so it has no shape")]
    EmptyMatte,
    /// The picture has opaque pixels, but every piece they form is a speck (its outline
    /// encloses less than [`super::contour::MIN_PIECE_AREA`] square pixels): too small to
    /// carry an outline.
    #[error(
        "the picture's opaque pixels (alpha >= 128) only form specks: no piece encloses \
         {min_area} square pixels, too small to trace an outline; draw a larger shape"
    )]
    OnlySpecks {
        /// The smallest area a piece needs, in square pixels.
        min_area: f32,
    },
    /// The label image does not have the picture's size, so pixels cannot be paired.
    #[error(
        "the label image is {label_width} x {label_height} but the picture is \
         {picture_width} x {picture_height}; they must have the same size"
    )]
    LabelSizeMismatch {
        /// Width of the picture.
        picture_width: u32,
        /// Height of the picture.
        picture_height: u32,
        /// Width of the label image.
        label_width: u32,
        /// Height of the label image.
        label_height: u32,
    },
    /// The label image has no opaque pixel at all, so it names no component.
    #[error("the label image has no opaque pixel (alpha >= 128), so it names no component")]
    NoLabels,
    /// A label colour covers no opaque pixel of the picture: its component would be empty.
    #[error(
        "label colour #{:02x}{:02x}{:02x} covers no opaque pixel of the picture",
        colour[0], colour[1], colour[2]
    )]
    EmptyLabel {
        /// The label colour (straight RGB).
        colour: [u8; 3],
    },
    /// A component's outline is too short to carry the anchors a correspondence needs.
    #[error(
        "component {component} gives only {got} anchors (at least {needed} are needed); \
         it is too small, or the anchor spacing too wide"
    )]
    TooFewAnchors {
        /// Index of the component (in [`super::extract_components`] order).
        component: usize,
        /// How many anchors were sampled.
        got: usize,
        /// The minimum.
        needed: usize,
    },
}

impl ShapeError {
    /// True when the label image, not the picture, is the file to fix.
    pub fn is_about_label_image(&self) -> bool {
        matches!(
            self,
            ShapeError::LabelSizeMismatch { .. }
                | ShapeError::NoLabels
                | ShapeError::EmptyLabel { .. }
        )
    }

    /// An [`InputError`] naming the file at fault: `labels` for label-image problems (when
    /// given), `picture` otherwise.
    pub fn into_input_error(self, picture: &Path, labels: Option<&Path>) -> InputError {
        let path = match labels {
            Some(l) if self.is_about_label_image() => l,
            _ => picture,
        };
        InputError::file(path, self.to_string())
    }
}

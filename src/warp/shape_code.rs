//! How a shape field (a signed distance and a colour per pixel, see
//! [`crate::shape::shape_field`]) travels through the warp: as texels whose fourth byte is
//! the coded distance, so the ordinary rasterizer samples it like colour and a morph
//! ([`warp_pair`](super::warp_pair)) mixes two samples into the field of a shape between.

/// Distances are clamped to this many source pixels on either side of the outline.
///
/// A byte codes `-RANGE..RANGE` in steps of `RANGE / 127.5` pixels: 4 pixels gives
/// thirtieth-pixel edges at 1:1 (a few steps per output pixel when a picture is drawn
/// eight times its size) and opaque interiors where two warps of a limb disagree by up to
/// twice the range. Every texel within the range outside an outline is drawn by the warp,
/// so a wider range costs frame time.
pub const SHAPE_FIELD_RANGE: f32 = 4.0;

/// The code of signed distance `d` (source pixels, positive outside): 255 deep inside,
/// 127.5 on the outline, 0 at [`SHAPE_FIELD_RANGE`] outside and beyond, which is also what
/// a texel nobody wrote (zero) reads as.
pub(crate) fn encode_distance(d: f32) -> u8 {
    let unit = 127.5 / SHAPE_FIELD_RANGE;
    (127.5 - d * unit).round().clamp(0.0, 255.0) as u8
}

/// RGBA texels of a shape field: straight colour, then the coded distance.
pub(crate) fn shape_texels(colour: &[[u8; 3]], distance: &[f32]) -> Vec<u8> {
    colour
        .iter()
        .zip(distance)
        .flat_map(|(c, &d)| [c[0], c[1], c[2], encode_distance(d)])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The signed distance (source pixels, positive outside) of a code, inverse of
    /// [`encode_distance`] up to rounding.
    fn decode_distance(code: f32) -> f32 {
        (127.5 - code) * (SHAPE_FIELD_RANGE / 127.5)
    }

    #[test]
    fn codes_round_trip_within_their_step() {
        let step = SHAPE_FIELD_RANGE / 127.5;
        for f in [-0.99f32, -0.4, -0.05, 0.0, 0.1, 0.6, 0.99] {
            let d = f * SHAPE_FIELD_RANGE;
            let back = decode_distance(encode_distance(d) as f32);
            assert!((back - d).abs() <= step / 2.0 + 1e-6, "{d} -> {back}");
        }
        assert_eq!(encode_distance(100.0), 0);
        assert_eq!(encode_distance(-100.0), 255);
    }
}

//! The morph of two shape fields ([`WarpSource::shape_field`](super::WarpSource::shape_field))
//! into one in-between, pixel by pixel: what [`warp_pair`](super::warp_pair) computes from
//! the two poses' samples of each output pixel.

use super::texel::{alpha, scale_by_alpha, unweight};

/// How a morph ([`PairBlend::Morph`](super::PairBlend::Morph)) turns two warped shape
/// fields into one in-between.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Morph {
    /// Phase of the in-between: 0 is pose A's warp, 1 is pose B's.
    pub phase: f32,
    /// How many output pixels one pixel of the fields' pictures spans (the layer's scale
    /// times the view's), so edges stay one output pixel wide at any size.
    pub out_px_per_field_px: f32,
    /// Colours of the two warps closer than this (largest channel difference, 0..=255)
    /// are mixed by the phase; farther apart they are two different features (an eye that
    /// the correspondence put in two places) and the in-between shows one of them,
    /// switching from A's to B's over [`MORPH_SWITCH_SPAN`] of phase from 0.5.
    pub colour_tolerance: f32,
}

/// How far outside its own outline (field pixels) a warp's spread colour still takes part
/// in a morph's colour mix: its own edge colour, a pixel or two past where it was drawn.
pub const MORPH_MIX_BAND: f32 = 2.0;

/// The span of phase over which a morph switches from pose A's colour to pose B's where
/// the two disagree: about two frames of a 0.9 s walk cycle at 30 fps.
pub const MORPH_SWITCH_SPAN: f32 = 0.15;

/// Codes below this (of 255, three field pixels outside a warp's outline) count as far
/// outside that pose, and codes above [`DEEP_INSIDE_FROM`] plus this (three field pixels
/// inside the other's outline) as deep inside: a pixel far outside one pose and deep
/// inside the other is content of one pose, which no outline between the two reaches.
/// Its coverage goes from the morph's to a fade of each pose's own coverage as the pixel
/// lies farther outside one and deeper inside the other, with no edge in space or in
/// phase between the two rules.
pub(crate) const ONE_SIDED_SPAN: f32 = 32.0;

/// Two field pixels inside a warp's outline, where "deep inside" starts (see
/// [`ONE_SIDED_SPAN`]): nearer the outline the morph alone draws, so the in-between's
/// outline stays where the mixed distances put it.
pub(crate) const DEEP_INSIDE_FROM: f32 = 191.0;

/// Where both poses' grids reach a pixel that only one of them draws, the correspondence
/// put one feature in two places (a limb it did not follow): it crosses over from pose
/// A's to pose B's over [`MORPH_SWITCH_SPAN`] of phase ending at half way, continuously,
/// and at half way shows pose B's side alone, as the in-between's quality is measured.
/// What only pose B has, beyond pose A's grid ([`super::UncoveredB`]), fades in linearly
/// instead ([`MorphPixel::of_b_alone`]).
fn cross_over(s: f32) -> f32 {
    ((s - (0.5 - MORPH_SWITCH_SPAN)) / MORPH_SWITCH_SPAN).clamp(0.0, 1.0)
}

/// The per-pixel arithmetic of a morph, its constants worked out once per draw: coverage is
/// linear in the mixed distance code.
///
/// The outline is where the two signed distances, mixed by the phase, cross zero: one
/// opaque shape between the two warps wherever they disagree, never two half-transparent
/// ones. Inside it a pixel takes the colour of the warp it lies inside (both: their mix,
/// or where their colours are far apart the one [`Morph::colour_tolerance`] picks), so
/// no feature is double exposed either.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MorphPixel {
    /// Weight of pose B in the mixed distance.
    pub(crate) s: f32,
    /// Weight of pose B's coverage where one pose is far outside (see [`ONE_SIDED_SPAN`]).
    pub(crate) fade_b: f32,
    /// Weight of pose B in agreeing colours, in 1/256.
    pub(crate) s_256: u64,
    /// Weight of pose B's colour where the two disagree beyond the tolerance, in 1/256.
    pub(crate) switch_256: u64,
    /// Coverage of a mixed code `c` is `offset + slope * c`, clamped to 0..=1: code 0 is
    /// never covered and code 255 always is, at every scale.
    pub(crate) offset: f32,
    pub(crate) slope: f32,
    /// Codes at or above this are within [`MORPH_MIX_BAND`] of their warp's outline.
    pub(crate) near_code: u64,
    /// [`Morph::colour_tolerance`] as a whole channel difference.
    pub(crate) colour_tolerance: u64,
}

/// The three colour lanes of a spread texel (the fourth is its coded distance).
const COLOUR: u64 = 0x0000_FFFF_FFFF_FFFF;

impl MorphPixel {
    pub(crate) fn new(morph: &Morph) -> Self {
        let s = morph.phase.clamp(0.0, 1.0);
        // outside = (127.5 - code) * RANGE / 127.5 * scale; coverage = 0.5 - outside. The
        // codes span RANGE field pixels either side of the outline: below a view scale of
        // 1 / (2 RANGE) that is less than half an output pixel, so the ramp is widened to
        // the codes' whole span, else a far-outside texel (code 0) would be partly covered
        // and every cell drawn a translucent box.
        let half_ramp = (super::shape_code::SHAPE_FIELD_RANGE * morph.out_px_per_field_px).max(0.5);
        let slope = half_ramp / 127.5;
        let in_256 = |w: f32| (w * 256.0).round() as u64;
        MorphPixel {
            s,
            fade_b: cross_over(s),
            s_256: in_256(s),
            switch_256: in_256(((s - 0.5) / MORPH_SWITCH_SPAN).clamp(0.0, 1.0)),
            offset: 0.5 - half_ramp,
            slope,
            near_code: super::shape_code::encode_distance(MORPH_MIX_BAND) as u64,
            colour_tolerance: morph.colour_tolerance.clamp(0.0, 255.0).floor() as u64,
        }
    }

    /// One pixel of what only pose B has, beyond pose A's grid, from B's warped field
    /// texel `tb`: B's own coverage and colour, faded in linearly with the phase.
    #[inline(always)]
    pub(crate) fn of_b_alone(&self, tb: u64) -> Option<u64> {
        let coverage = (self.offset + self.slope * alpha(tb) as f32).clamp(0.0, 1.0) * self.s;
        if coverage <= 0.0 {
            return None;
        }
        let a = (coverage * 255.0 + 0.5) as u64;
        Some(scale_by_alpha(tb & COLOUR, a) | (a << 48))
    }

    /// One pixel from the two warped field texels (spread: straight colour lanes, coded
    /// distance in the alpha lane); `None` when it is outside the in-between.
    ///
    /// Coverage comes from the mixed code in floating point; colours are mixed by weights
    /// in 1/256 and premultiplied by the coverage in integer lanes, all three at once.
    #[inline(always)]
    pub(crate) fn of(&self, ta: u64, tb: u64) -> Option<u64> {
        let (code_a, code_b) = (alpha(ta), alpha(tb));
        if code_a == 0 && code_b == 0 {
            // Far outside both: never covered (see `offset`).
            return None;
        }
        let (ca, cb) = (code_a as f32, code_b as f32);
        let cover = |code: f32| (self.offset + self.slope * code).clamp(0.0, 1.0);
        let morphed = cover(ca + (cb - ca) * self.s);
        // Deep inside one warp and far outside the other, the mixed distance would sit on
        // the outline for a whole region near half way (a half-transparent patch), and a
        // switch would pop: each pose's own coverage fades instead, that rule blended in
        // as the pixel lies farther outside one pose, so no rim of either rule is left
        // over where a region vanishes.
        let (lo, hi) = (ca.min(cb), ca.max(cb));
        let coverage = if lo < ONE_SIDED_SPAN && hi > DEEP_INSIDE_FROM {
            let far = 1.0 - lo / ONE_SIDED_SPAN;
            let deep = ((hi - DEEP_INSIDE_FROM) / ONE_SIDED_SPAN).min(1.0);
            let faded = cover(ca) + (cover(cb) - cover(ca)) * self.fade_b;
            morphed + (faded - morphed) * (far * deep)
        } else {
            morphed
        };
        if coverage <= 0.0 {
            return None;
        }
        let (colour_a, colour_b) = (ta & COLOUR, tb & COLOUR);
        // Inside both (or both near): mix; else the colour of the warp the pixel is in.
        let weight_b = if colour_a == colour_b {
            0
        } else if code_a >= self.near_code && code_b >= self.near_code {
            let lane = |t: u64, k: u32| (t >> (16 * k)) & 0xFF;
            let differ = (0..3)
                .map(|k| lane(ta, k).abs_diff(lane(tb, k)))
                .fold(0, u64::max);
            if differ <= self.colour_tolerance {
                self.s_256
            } else {
                self.switch_256
            }
        } else if code_a > code_b {
            0
        } else {
            256
        };
        let straight = match weight_b {
            0 => colour_a,
            256 => colour_b,
            w => unweight(colour_a * (256 - w) + colour_b * w),
        };
        if coverage >= 1.0 {
            return Some(straight | (255 << 48));
        }
        // Coverage is positive here, so adding a half and truncating rounds it.
        let a = (coverage * 255.0 + 0.5) as u64;
        Some(scale_by_alpha(straight, a) | (a << 48))
    }
}

//! A morph's per-pixel rules ([`MorphPixel::of`], and [`MorphPixel::of_b_alone`] for what
//! only pose B has) eight pixels at a time in AVX2, for the
//! pixels of a one-pass in-between that are not deep inside both poses: outlines, what one
//! pose alone covers, and what lies outside both. At a character's usual scale these are
//! most of its pixels (the shape field's codes span four source pixels either side of the
//! outline, twelve output pixels at scale 3), and pixel by pixel they cost most of a frame.
//!
//! The same float and integer steps in the same order as the scalar rule (no fused
//! multiply-adds), so the same bytes; a pixel the scalar rule leaves undrawn comes out as
//! zero, which "over" leaves the canvas unchanged by.

use std::arch::x86_64::*;

use super::morph::{DEEP_INSIDE_FROM, MorphPixel, ONE_SIDED_SPAN};

/// A morph's constants in vector lanes, set up once per span.
pub(crate) struct MorphLanes {
    s: __m256,
    fade_b: __m256,
    offset: __m256,
    slope: __m256,
    s_256: __m256i,
    switch_256: __m256i,
    /// [`MorphPixel`]'s `near_code` minus one (codes above it are near their outline).
    below_near: __m256i,
    tolerance: __m256i,
}

/// The three colour lanes of every spread pixel.
const COLOUR: i64 = 0x0000_FFFF_FFFF_FFFF;

/// The low 32 bits of every 64-bit lane.
const LOW32: i64 = 0xFFFF_FFFF;

impl MorphLanes {
    /// The lanes of `m`.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn new(m: &MorphPixel) -> MorphLanes {
        MorphLanes {
            s: _mm256_set1_ps(m.s),
            fade_b: _mm256_set1_ps(m.fade_b),
            offset: _mm256_set1_ps(m.offset),
            slope: _mm256_set1_ps(m.slope),
            s_256: _mm256_set1_epi32(m.s_256 as i32),
            switch_256: _mm256_set1_epi32(m.switch_256 as i32),
            below_near: _mm256_set1_epi32(m.near_code as i32 - 1),
            tolerance: _mm256_set1_epi32(m.colour_tolerance as i32),
        }
    }

    /// The pixels to lay "over" the canvas from A's samples `a0`, `a1` and B's `b0`, `b1`
    /// (spread field texels, 16-bit lanes, pixels 0..4 and 4..8 in memory order), in the
    /// same layout: premultiplied, zero where the scalar rule draws nothing.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn pixels(
        &self,
        a0: __m256i,
        a1: __m256i,
        b0: __m256i,
        b1: __m256i,
    ) -> (__m256i, __m256i) {
        let colour = _mm256_set1_epi64x(COLOUR);
        // Per-pixel values as eight 32-bit lanes: pixel k of the first vector in the low
        // half of 64-bit lane k, pixel k of the second in its high half.
        let (code_a, code_b) = (codes(a0, a1), codes(b0, b1));
        let alpha = self.alpha(code_a, code_b);

        let same = |x: __m256i, y: __m256i| {
            _mm256_cmpeq_epi64(_mm256_and_si256(x, colour), _mm256_and_si256(y, colour))
        };
        let same_colour = interleave(same(a0, b0), same(a1, b1));
        let differ = interleave(largest_difference(a0, b0), largest_difference(a1, b1));
        let above = |x: __m256i, limit: __m256i| _mm256_cmpgt_epi32(x, limit);
        let both_near = _mm256_and_si256(
            above(code_a, self.below_near),
            above(code_b, self.below_near),
        );
        let near_weight =
            _mm256_blendv_epi8(self.s_256, self.switch_256, above(differ, self.tolerance));
        // Otherwise the colour of the pose the pixel is deeper in (A on a tie).
        let far_weight = _mm256_andnot_si256(above(code_a, code_b), _mm256_set1_epi32(256));
        let weight_b = _mm256_andnot_si256(
            same_colour,
            _mm256_blendv_epi8(far_weight, near_weight, both_near),
        );
        (
            premultiplied(a0, b0, low_pixels(weight_b), low_pixels(alpha)),
            premultiplied(a1, b1, high_pixels(weight_b), high_pixels(alpha)),
        )
    }

    /// [`Self::pixels`] by [`MorphPixel::of_b_alone`]: pose B's own coverage and colour from
    /// its samples `b0`, `b1`, faded in with the phase.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn b_alone_pixels(&self, b0: __m256i, b1: __m256i) -> (__m256i, __m256i) {
        let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
        let code = _mm256_cvtepi32_ps(codes(b0, b1));
        let own = _mm256_add_ps(self.offset, _mm256_mul_ps(self.slope, code));
        let coverage = _mm256_mul_ps(_mm256_min_ps(_mm256_max_ps(own, zero), one), self.s);
        let alpha = to_alpha(coverage);
        let all_b = _mm256_set1_epi32(256);
        (
            premultiplied(b0, b0, low_pixels(all_b), low_pixels(alpha)),
            premultiplied(b1, b1, high_pixels(all_b), high_pixels(alpha)),
        )
    }

    /// Coverage as alpha 0..=255 per pixel (interleaved lanes, as [`codes`]), 0 where the
    /// pixel is not drawn.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn alpha(&self, code_a: __m256i, code_b: __m256i) -> __m256i {
        let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
        let (ca, cb) = (_mm256_cvtepi32_ps(code_a), _mm256_cvtepi32_ps(code_b));
        let cover = |code: __m256| {
            let c = _mm256_add_ps(self.offset, _mm256_mul_ps(self.slope, code));
            _mm256_min_ps(_mm256_max_ps(c, zero), one)
        };
        let morphed = cover(_mm256_add_ps(
            ca,
            _mm256_mul_ps(_mm256_sub_ps(cb, ca), self.s),
        ));
        let (lo, hi) = (_mm256_min_ps(ca, cb), _mm256_max_ps(ca, cb));
        let (span, deep_from) = (
            _mm256_set1_ps(ONE_SIDED_SPAN),
            _mm256_set1_ps(DEEP_INSIDE_FROM),
        );
        let one_sided = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_LT_OQ>(lo, span),
            _mm256_cmp_ps::<_CMP_GT_OQ>(hi, deep_from),
        );
        let far = _mm256_sub_ps(one, _mm256_div_ps(lo, span));
        let deep = _mm256_min_ps(_mm256_div_ps(_mm256_sub_ps(hi, deep_from), span), one);
        let (cover_a, cover_b) = (cover(ca), cover(cb));
        let faded = _mm256_add_ps(
            cover_a,
            _mm256_mul_ps(_mm256_sub_ps(cover_b, cover_a), self.fade_b),
        );
        let blended = _mm256_add_ps(
            morphed,
            _mm256_mul_ps(_mm256_sub_ps(faded, morphed), _mm256_mul_ps(far, deep)),
        );
        to_alpha(_mm256_blendv_ps(morphed, blended, one_sided))
    }
}

/// Coverage (at most a rounding step above 1) as alpha `coverage * 255 + 0.5` truncated,
/// 0 where the coverage is not positive (the pixel is not drawn).
#[inline]
#[target_feature(enable = "avx2")]
fn to_alpha(coverage: __m256) -> __m256i {
    let drawn = _mm256_cmp_ps::<_CMP_GT_OQ>(coverage, _mm256_setzero_ps());
    let scaled = _mm256_add_ps(
        _mm256_mul_ps(
            _mm256_min_ps(coverage, _mm256_set1_ps(1.0)),
            _mm256_set1_ps(255.0),
        ),
        _mm256_set1_ps(0.5),
    );
    _mm256_and_si256(_mm256_cvttps_epi32(scaled), _mm256_castps_si256(drawn))
}

/// Whether all eight pixels' samples of both poses are far outside (code 0): nothing of
/// them is drawn.
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn outside_both(a0: __m256i, a1: __m256i, b0: __m256i, b1: __m256i) -> bool {
    let all = _mm256_or_si256(_mm256_or_si256(a0, a1), _mm256_or_si256(b0, b1));
    _mm256_testz_si256(all, _mm256_set1_epi64x(!COLOUR)) == 1
}

/// The codes (alpha lanes) of the four pixels of `x0` and of `x1`, interleaved: pixel k of
/// `x0` in the low half of 64-bit lane k, pixel k of `x1` in its high half.
#[inline]
#[target_feature(enable = "avx2")]
fn codes(x0: __m256i, x1: __m256i) -> __m256i {
    _mm256_or_si256(
        _mm256_srli_epi64::<48>(x0),
        _mm256_slli_epi64::<32>(_mm256_srli_epi64::<48>(x1)),
    )
}

/// Two per-pixel values (each in the low 32 bits of its 64-bit lane, or all ones / all
/// zeros there) interleaved as [`codes`] are.
#[inline]
#[target_feature(enable = "avx2")]
fn interleave(first: __m256i, second: __m256i) -> __m256i {
    _mm256_or_si256(
        _mm256_and_si256(first, _mm256_set1_epi64x(LOW32)),
        _mm256_slli_epi64::<32>(second),
    )
}

/// Pixels 0..4's values of an interleaved vector, each in its 64-bit lane.
#[inline]
#[target_feature(enable = "avx2")]
fn low_pixels(x: __m256i) -> __m256i {
    _mm256_and_si256(x, _mm256_set1_epi64x(LOW32))
}

/// Pixels 4..8's values of an interleaved vector, each in its 64-bit lane.
#[inline]
#[target_feature(enable = "avx2")]
fn high_pixels(x: __m256i) -> __m256i {
    _mm256_srli_epi64::<32>(x)
}

/// The largest colour channel difference of each pixel of `a` and `b`, in the low 32 bits
/// of its 64-bit lane.
#[inline]
#[target_feature(enable = "avx2")]
fn largest_difference(a: __m256i, b: __m256i) -> __m256i {
    let colour = _mm256_set1_epi64x(COLOUR);
    let diff = _mm256_and_si256(_mm256_abs_epi16(_mm256_sub_epi16(a, b)), colour);
    let diff = _mm256_max_epi16(diff, _mm256_srli_epi64::<16>(diff));
    let diff = _mm256_max_epi16(diff, _mm256_srli_epi64::<32>(diff));
    _mm256_and_si256(diff, _mm256_set1_epi64x(0xFFFF))
}

/// Four pixels' colours mixed by `weight_b` (1/256 of B's colour; in each 64-bit lane),
/// premultiplied by `alpha` (each lane's 0..=255), with `alpha` as their alpha.
#[inline]
#[target_feature(enable = "avx2")]
fn premultiplied(a: __m256i, b: __m256i, weight_b: __m256i, alpha: __m256i) -> __m256i {
    // The low 16 bits of every 64-bit lane, repeated over its four 16-bit slots.
    let spread16 = _mm256_setr_epi8(
        0, 1, 0, 1, 0, 1, 0, 1, 8, 9, 8, 9, 8, 9, 8, 9, 0, 1, 0, 1, 0, 1, 0, 1, 8, 9, 8, 9, 8, 9,
        8, 9,
    );
    let colour = _mm256_set1_epi64x(COLOUR);
    let half = _mm256_set1_epi16(128);
    let wb = _mm256_shuffle_epi8(weight_b, spread16);
    let wa = _mm256_sub_epi16(_mm256_set1_epi16(256), wb);
    // At most 255 * 256 + 128 per lane: unsigned 16-bit arithmetic is exact.
    let sum = _mm256_add_epi16(
        _mm256_mullo_epi16(_mm256_and_si256(a, colour), wa),
        _mm256_mullo_epi16(_mm256_and_si256(b, colour), wb),
    );
    let straight = _mm256_srli_epi16::<8>(_mm256_add_epi16(sum, half));
    let t = _mm256_add_epi16(
        _mm256_mullo_epi16(straight, _mm256_shuffle_epi8(alpha, spread16)),
        half,
    );
    let scaled = _mm256_srli_epi16::<8>(_mm256_add_epi16(t, _mm256_srli_epi16::<8>(t)));
    _mm256_or_si256(
        _mm256_and_si256(scaled, colour),
        _mm256_slli_epi64::<48>(alpha),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeded_rng::{SeededRng, seeded_rng};
    use crate::warp::Morph;
    use crate::warp::texel::spread;
    use rand::RngExt;

    /// A random code from every band of the rule: 0, far outside, anywhere, deep, 255.
    fn code(rng: &mut SeededRng) -> u8 {
        match rng.random_range(0..6u32) {
            0 => 0,
            1 => 255,
            2 => rng.random_range(0..40u8),
            3 => rng.random_range(180..=255u8),
            _ => rng.random_range(0..=255u8),
        }
    }

    /// Random field texels of the two poses, their colours often equal or close.
    fn texel_pair(rng: &mut SeededRng) -> (u64, u64) {
        let a: [u8; 3] = [0; 3].map(|_| rng.random_range(0..=255u8));
        let b = match rng.random_range(0..3u32) {
            0 => a,
            1 => a.map(|c| c.saturating_add(rng.random_range(0..40u8))),
            _ => [0; 3].map(|_| rng.random_range(0..=255u8)),
        };
        let (ca, cb) = (code(rng), code(rng));
        let texel = |c: [u8; 3], code: u8| spread(u32::from_le_bytes([c[0], c[1], c[2], code]));
        (texel(a, ca), texel(b, cb))
    }

    /// Packs four spread pixels into one vector (memory order).
    fn vector(p: &[u64]) -> __m256i {
        // SAFETY: SSE2 and AVX are checked by the caller's AVX2 test.
        unsafe { _mm256_setr_epi64x(p[0] as i64, p[1] as i64, p[2] as i64, p[3] as i64) }
    }

    fn lanes(v: __m256i) -> [u64; 4] {
        let mut out = [0u64; 4];
        // SAFETY: `out` holds one 256-bit vector.
        unsafe { _mm256_storeu_si256(out.as_mut_ptr() as *mut __m256i, v) };
        out
    }

    #[test]
    fn eight_pixels_at_once_are_the_scalar_rules_exactly() {
        if !is_x86_feature_detected!("avx2") {
            eprintln!("skipping: this CPU has no AVX2");
            return;
        }
        let mut rng = seeded_rng(29);
        let morphs = [
            (0.0, 1.0, 208.0),
            (0.3, 3.0, 100.0),
            (0.4, 1.3, 100.0),
            (0.5, 0.05, 0.0),
            (0.62, 9.2, 255.0),
            (0.9, 0.5, 30.0),
            (1.0, 4.5, 208.0),
        ];
        let mut drawn = 0;
        for (phase, scale, tolerance) in morphs {
            let morph = MorphPixel::new(&Morph {
                phase,
                out_px_per_field_px: scale,
                colour_tolerance: tolerance,
            });
            // SAFETY: AVX2 was checked above.
            let lanes_of = unsafe { MorphLanes::new(&morph) };
            for _ in 0..4000 {
                let (ta, tb): (Vec<u64>, Vec<u64>) = (0..8).map(|_| texel_pair(&mut rng)).unzip();
                // SAFETY: as above.
                let (p0, p1) = unsafe {
                    lanes_of.pixels(
                        vector(&ta[..4]),
                        vector(&ta[4..]),
                        vector(&tb[..4]),
                        vector(&tb[4..]),
                    )
                };
                let got: Vec<u64> = lanes(p0).into_iter().chain(lanes(p1)).collect();
                // SAFETY: as above.
                let (q0, q1) =
                    unsafe { lanes_of.b_alone_pixels(vector(&tb[..4]), vector(&tb[4..])) };
                let alone: Vec<u64> = lanes(q0).into_iter().chain(lanes(q1)).collect();
                for k in 0..8 {
                    let want_alone = morph.of_b_alone(tb[k]).unwrap_or(0);
                    assert_eq!(alone[k], want_alone, "B alone at {phase}: {:#x}", tb[k]);
                    let want = morph.of(ta[k], tb[k]).unwrap_or(0);
                    drawn += usize::from(want != 0);
                    assert_eq!(
                        got[k], want,
                        "phase {phase}, scale {scale}: {:#x} {:#x}",
                        ta[k], tb[k]
                    );
                }
            }
        }
        assert!(drawn > 100_000, "most pixels drawn ({drawn})");
    }

    #[test]
    fn only_code_zero_in_both_poses_is_outside_both() {
        if !is_x86_feature_detected!("avx2") {
            eprintln!("skipping: this CPU has no AVX2");
            return;
        }
        let outside = [spread(0x00FF_FFFF); 4];
        let mut touched = outside;
        touched[2] = spread(0x01FF_FFFF);
        // SAFETY: AVX2 was checked above.
        unsafe {
            let o = vector(&outside);
            assert!(outside_both(o, o, o, o));
            assert!(!outside_both(o, o, vector(&touched), o));
        }
    }
}

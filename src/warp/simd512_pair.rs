//! The one-pass in-between's span kernel in AVX-512: sixteen pixels per step, both poses
//! sampled by plain loads (not gathers), mixed sixteen at a time where the mix allows (a
//! dissolve's weights; a morph's opaque interior), a morph's other pixels by the AVX2 step
//! on each half, else pixel by pixel. A span's last eight pixels or fewer
//! are sampled eight wide and mixed by the AVX2 step, so a short span is not drawn sixteen lanes at a time. The same
//! bytes as the AVX2 and scalar pair kernels.

use std::arch::x86_64::*;

use glam::Vec2;

use super::WarpSource;
use super::fill::SpanSampler;
use super::mix::{Mix, WideMix};
use super::pair_map::PoseB;
use super::pair_raster::{PairSpans, rasterize_pair};
use super::simd::PairMix;
use super::simd512::{Lanes, over8, pack16};
use super::texel::over_pixel;

/// [`rasterize_pair`] compiled for AVX-512, so span setup and the kernel inline into one
/// loop.
///
/// # Safety
/// AVX-512 F and BW must be [`available`](super::simd512::available).
#[target_feature(enable = "avx2,avx512f,avx512bw")]
pub(crate) unsafe fn rasterize_pair_avx512<W: PairSpans>(
    a: &WarpSource,
    b: PoseB,
    dst: &[Vec2],
    out: &mut W,
) {
    rasterize_pair(a, b, dst, out);
}

/// Pixels 0..4 of eight 16-bit pixels.
#[inline]
#[target_feature(enable = "avx2,avx512f,avx512bw")]
fn low(x: __m512i) -> __m256i {
    _mm512_castsi512_si256(x)
}

/// Pixels 4..8 of eight 16-bit pixels.
#[inline]
#[target_feature(enable = "avx2,avx512f,avx512bw")]
fn high(x: __m512i) -> __m256i {
    _mm512_extracti64x4_epi64::<1>(x)
}

/// As `simd::pair_span`, sixteen pixels per step: fills a span of RGBA8 pixels (`dst`)
/// "over" with the mix of two samplers' samples.
///
/// # Safety
/// Only call from within [`rasterize_pair_avx512`].
#[inline(always)]
pub(crate) unsafe fn pair_span<M: Mix>(dst: &mut [u8], a: &SpanSampler, b: &SpanSampler, mix: M) {
    let n = dst.len() / 4;
    let ptr = dst.as_mut_ptr() as *mut i32;
    // SAFETY: AVX-512 is enabled in the caller (this function's contract); loads and
    // stores touch pixels x..x + count of `dst` only, through the mask; the other stores
    // write the two texel arrays.
    unsafe {
        let (mut lanes_a, mut lanes_b) = (Lanes::new(a), Lanes::new(b));
        let pair = PairMix::new(mix);
        let mut x = 0;
        while n - x > 8 {
            let count = (n - x).min(16);
            let mask: __mmask16 = if count == 16 { !0 } else { (1 << count) - 1 };
            let (a0, a1) = lanes_a.next_loaded::<false>();
            let (b0, b1) = lanes_b.next_loaded::<false>();
            let at = ptr.add(x);
            let canvas = || {
                let d = _mm512_maskz_loadu_epi32(mask, at);
                (
                    _mm512_cvtepu8_epi16(_mm512_castsi512_si256(d)),
                    _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64::<1>(d)),
                )
            };
            let mixed = match pair.wide {
                Some(WideMix::Weighted { weight_a, weight_b }) => {
                    let w = (weight_a as i16, weight_b as i16);
                    let (d0, d1) = canvas();
                    let (m0, m1) = (weighted8(a0, b0, w), weighted8(a1, b1, w));
                    Some(pack16(over8(m0, d0), over8(m1, d1)))
                }
                Some(WideMix::Interior {
                    agree,
                    differ,
                    tolerance,
                }) if deep_inside16(a0, a1, b0, b1) => {
                    let w = (agree as i16, differ as i16, tolerance as i16);
                    Some(pack16(interior8(a0, b0, w), interior8(a1, b1, w)))
                }
                // A morph's outlines and one-sided pixels: eight at a time by the AVX2
                // step, which skips eight pixels far outside both poses (most of a
                // magnified character's box) where sixteen would rarely all be.
                _ if pair.morph.is_some() => {
                    pair.eight(dst, x, count.min(8), [low(a0), high(a0), low(b0), high(b0)]);
                    if count > 8 {
                        let halves = [low(a1), high(a1), low(b1), high(b1)];
                        pair.eight(dst, x + 8, count - 8, halves);
                    }
                    x += count;
                    continue;
                }
                _ => None,
            };
            match mixed {
                Some(out) => _mm512_mask_storeu_epi32(at, mask, out),
                None => {
                    let (mut ta, mut tb) = ([0u64; 16], [0u64; 16]);
                    for (samples, out) in [((a0, a1), &mut ta), ((b0, b1), &mut tb)] {
                        let to = out.as_mut_ptr() as *mut __m512i;
                        _mm512_storeu_si512(to, samples.0);
                        _mm512_storeu_si512(to.add(1), samples.1);
                    }
                    let pixels = dst[x * 4..(x + count) * 4].chunks_exact_mut(4);
                    for ((px, &sa), &sb) in pixels.zip(&ta).zip(&tb) {
                        if let Some(src) = pair.mix.of(sa, sb) {
                            over_pixel(src, px);
                        }
                    }
                }
            }
            x += count;
        }
        // The last eight pixels or fewer: sampled eight wide, mixed by the AVX2 step.
        if x < n {
            let (a0, _) = lanes_a.next_loaded::<true>();
            let (b0, _) = lanes_b.next_loaded::<true>();
            let halves = [low(a0), high(a0), low(b0), high(b0)];
            pair.eight(dst, x, n - x, halves);
        }
    }
}

/// `(a * wa + b * wb + 128) >> 8` on eight 16-bit pixels (`wa + wb` at most 256).
#[inline]
#[target_feature(enable = "avx2,avx512f,avx512bw")]
fn weighted8(a: __m512i, b: __m512i, (wa, wb): (i16, i16)) -> __m512i {
    let sum = _mm512_add_epi16(
        _mm512_mullo_epi16(a, _mm512_set1_epi16(wa)),
        _mm512_mullo_epi16(b, _mm512_set1_epi16(wb)),
    );
    _mm512_srli_epi16::<8>(_mm512_add_epi16(sum, _mm512_set1_epi16(128)))
}

/// Whether all sixteen pixels of both poses' samples have code 255 (deep inside).
#[inline]
#[target_feature(enable = "avx2,avx512f,avx512bw")]
fn deep_inside16(a0: __m512i, a1: __m512i, b0: __m512i, b1: __m512i) -> bool {
    let all = _mm512_and_si512(_mm512_and_si512(a0, a1), _mm512_and_si512(b0, b1));
    let code = _mm512_set1_epi64(0x00FF << 48);
    _mm512_cmpeq_epi64_mask(_mm512_and_si512(all, code), code) == 0xFF
}

/// Eight opaque interior morph pixels, as `simd::interior4` computes four: A's and B's
/// colours mixed by `agree` (1/256 of B) where no channel differs by more than
/// `tolerance`, else by `differ`; alpha 255.
#[inline]
#[target_feature(enable = "avx2,avx512f,avx512bw")]
fn interior8(a: __m512i, b: __m512i, (agree, differ, tolerance): (i16, i16, i16)) -> __m512i {
    let colour = _mm512_set1_epi64(0x0000_FFFF_FFFF_FFFF);
    let diff = _mm512_and_si512(_mm512_abs_epi16(_mm512_sub_epi16(a, b)), colour);
    let diff = _mm512_max_epi16(diff, _mm512_srli_epi64::<16>(diff));
    let diff = _mm512_max_epi16(diff, _mm512_srli_epi64::<32>(diff));
    // The largest difference (in each pixel's low lane) over all four lanes.
    let low_lane = _mm512_broadcast_i32x4(_mm_setr_epi8(
        0, 1, 0, 1, 0, 1, 0, 1, 8, 9, 8, 9, 8, 9, 8, 9,
    ));
    let diff = _mm512_shuffle_epi8(diff, low_lane);
    let far = _mm512_cmpgt_epi16_mask(diff, _mm512_set1_epi16(tolerance));
    let wb = _mm512_mask_blend_epi16(far, _mm512_set1_epi16(agree), _mm512_set1_epi16(differ));
    let wa = _mm512_sub_epi16(_mm512_set1_epi16(256), wb);
    let sum = _mm512_add_epi16(_mm512_mullo_epi16(a, wa), _mm512_mullo_epi16(b, wb));
    let mixed = _mm512_srli_epi16::<8>(_mm512_add_epi16(sum, _mm512_set1_epi16(128)));
    _mm512_or_si512(
        _mm512_and_si512(mixed, colour),
        _mm512_set1_epi64(0x00FF << 48),
    )
}

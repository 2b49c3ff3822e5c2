//! AVX2 span kernels: eight destination pixels per step, sampling exactly as the scalar
//! path of [`fill`](super::fill) does (same 16.16 stepping, same rounding).
//!
//! Each step computes eight 26.6 source positions, clamps them to the cell's box (so every
//! load stays inside the texture whatever the stepping did), fetches each pixel's two
//! texel pairs with 64-bit loads, blends each pair horizontally with one byte multiply-add
//! (`maddubs`, 6-bit weights), then the two rows with one rounding multiply (`mulhrs`).
//! The kernels are only entered after [`available`] said yes.

use std::arch::x86_64::*;

use glam::Vec2;

use super::WarpSource;
use super::fill::{SUB_BITS, SUB_ROUND, SpanSampler, SpanWriter, TO_SUB, rasterize};
use super::mix::{Mix, MorphRule, WideMix};
use super::pair_map::PoseB;
use super::pair_raster::{PairSpans, rasterize_pair};
use super::simd_morph::{MorphLanes, outside_both};
use super::texel::over_pixel;

/// Whether this CPU runs the AVX2 kernels (detected once, then cached by `std`).
pub(crate) fn available() -> bool {
    is_x86_feature_detected!("avx2")
}

/// [`rasterize`] compiled for AVX2, so span setup and the kernels below inline into one
/// loop (a call per span would cost more than the span's pixels).
///
/// # Safety
/// AVX2 must be [`available`].
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn rasterize_avx2<W: SpanWriter>(
    source: &WarpSource,
    vertex: impl Fn(usize) -> Vec2,
    out: &mut W,
) {
    rasterize(source, vertex, out);
}

/// [`rasterize_pair`] compiled for AVX2, as [`rasterize_avx2`].
///
/// # Safety
/// AVX2 must be [`available`].
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn rasterize_pair_avx2<W: PairSpans>(
    a: &WarpSource,
    b: PoseB,
    dst: &[Vec2],
    out: &mut W,
) {
    rasterize_pair(a, b, dst, out);
}

/// A span's sampling state for eight consecutive pixels.
struct Lanes {
    u: __m256i,
    v: __m256i,
    du8: __m256i,
    dv8: __m256i,
    lo_u: __m256i,
    lo_v: __m256i,
    hi_u: __m256i,
    hi_v: __m256i,
    /// The texture stride in the low 16 bits of each lane, for `madd_epi16`.
    stride16: __m256i,
    stride: isize,
    texels: *const u32,
}

impl Lanes {
    /// # Safety
    /// As [`over_span`] (always inlined into AVX2 code).
    #[inline(always)]
    unsafe fn new(s: &SpanSampler) -> Lanes {
        // SAFETY: AVX2 is enabled in the caller (this function's contract).
        unsafe {
            let [u0, v0, du, dv] = s.steps();
            let k = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
            let [lo_u, lo_v, hi_u, hi_v] = s.clamp_box();
            let ramp = |start: i32, step: i32| {
                _mm256_add_epi32(
                    _mm256_set1_epi32(start),
                    _mm256_mullo_epi32(k, _mm256_set1_epi32(step)),
                )
            };
            Lanes {
                u: ramp(u0, du),
                v: ramp(v0, dv),
                du8: _mm256_set1_epi32(du.wrapping_mul(8)),
                dv8: _mm256_set1_epi32(dv.wrapping_mul(8)),
                lo_u: _mm256_set1_epi32(lo_u),
                lo_v: _mm256_set1_epi32(lo_v),
                hi_u: _mm256_set1_epi32(hi_u),
                hi_v: _mm256_set1_epi32(hi_v),
                stride16: _mm256_set1_epi32(s.stride() as i32),
                stride: s.stride() as isize,
                texels: s.texels().as_ptr(),
            }
        }
    }

    /// Bilinear samples of the next eight pixels as 16-bit channels, in memory order:
    /// pixels 0..4 in the first vector, 4..8 in the second.
    ///
    /// # Safety
    /// The clamp box must keep both taps of every position inside the texture (which
    /// [`SpanSampler`] guarantees by construction).
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn next_wide(&mut self) -> (__m256i, __m256i) {
        let round = _mm256_set1_epi32(SUB_ROUND);
        let tu = _mm256_srai_epi32::<{ TO_SUB as i32 }>(_mm256_add_epi32(self.u, round));
        let tv = _mm256_srai_epi32::<{ TO_SUB as i32 }>(_mm256_add_epi32(self.v, round));
        let tu = _mm256_min_epi32(_mm256_max_epi32(tu, self.lo_u), self.hi_u);
        let tv = _mm256_min_epi32(_mm256_max_epi32(tv, self.lo_v), self.hi_v);
        self.u = _mm256_add_epi32(self.u, self.du8);
        self.v = _mm256_add_epi32(self.v, self.dv8);
        let frac = _mm256_set1_epi32((1 << SUB_BITS) - 1);
        let (fx, fy) = (_mm256_and_si256(tu, frac), _mm256_and_si256(tv, frac));
        let row = _mm256_madd_epi16(_mm256_srai_epi32::<{ SUB_BITS as i32 }>(tv), self.stride16);
        let idx = _mm256_add_epi32(row, _mm256_srai_epi32::<{ SUB_BITS as i32 }>(tu));
        // Per pixel: the byte pair (64 - fx, fx) and the rounding-multiply factor fy * 512.
        let one = _mm256_set1_epi32(1 << SUB_BITS);
        let wx = _mm256_or_si256(_mm256_sub_epi32(one, fx), _mm256_slli_epi32::<8>(fx));
        let wy = _mm256_slli_epi32::<9>(fy);

        // Hardware gathers are no faster than plain loads here: eight indices through the
        // stack, sixteen 8-byte loads.
        let mut at = [0i32; 8];
        // SAFETY: `at` holds exactly one 256-bit vector.
        unsafe { _mm256_storeu_si256(at.as_mut_ptr() as *mut __m256i, idx) };
        let (texels, below) = (self.texels, self.stride);
        // SAFETY: positions are clamped to the cell's box, whose taps (x, x + 1) and rows
        // (y, y + 1) lie inside the texture.
        let pair = |i: i32, row: isize| unsafe {
            (texels.offset(i as isize + row) as *const i64).read_unaligned()
        };
        let four = |k: usize, row: isize| {
            _mm256_setr_epi64x(
                pair(at[k], row),
                pair(at[k + 1], row),
                pair(at[k + 2], row),
                pair(at[k + 3], row),
            )
        };
        (
            blend4(four(0, 0), four(0, below), first_half(wx), first_half(wy)),
            blend4(four(4, 0), four(4, below), second_half(wx), second_half(wy)),
        )
    }

    /// The next eight samples packed as RGBA8, in pixel order.
    ///
    /// # Safety
    /// As [`Self::next_wide`].
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn next_packed(&mut self) -> __m256i {
        // SAFETY: forwarded contract.
        let (a, b) = unsafe { self.next_wide() };
        pack8(a, b)
    }
}

/// Pixels 0..4's 32-bit lanes, each widened to the 64-bit lane of that pixel.
#[inline]
#[target_feature(enable = "avx2")]
fn first_half(x: __m256i) -> __m256i {
    _mm256_cvtepu32_epi64(_mm256_castsi256_si128(x))
}

/// Pixels 4..8's 32-bit lanes, each widened to the 64-bit lane of that pixel.
#[inline]
#[target_feature(enable = "avx2")]
fn second_half(x: __m256i) -> __m256i {
    _mm256_cvtepu32_epi64(_mm256_extracti128_si256::<1>(x))
}

/// Four pixels' taps to 16-bit samples (memory order). `top` and `bottom` hold each
/// pixel's texel pair (x, x + 1) on rows y and y + 1 in its 64-bit lane; `wx` holds the
/// pixel's byte weights (64 - fx, fx) and `wy` its factor fy * 512, in that lane's low bits.
#[inline]
#[target_feature(enable = "avx2")]
fn blend4(top: __m256i, bottom: __m256i, wx: __m256i, wy: __m256i) -> __m256i {
    // [r0 g0 b0 a0 r1 g1 b1 a1] -> [r0 r1 g0 g1 b0 b1 a0 a1] in every 64-bit lane.
    let pairs = _mm256_setr_epi8(
        0, 4, 1, 5, 2, 6, 3, 7, 8, 12, 9, 13, 10, 14, 11, 15, 0, 4, 1, 5, 2, 6, 3, 7, 8, 12, 9, 13,
        10, 14, 11, 15,
    );
    // The low 16 bits of every 64-bit lane, repeated over its four 16-bit slots.
    let spread16 = _mm256_setr_epi8(
        0, 1, 0, 1, 0, 1, 0, 1, 8, 9, 8, 9, 8, 9, 8, 9, 0, 1, 0, 1, 0, 1, 0, 1, 8, 9, 8, 9, 8, 9,
        8, 9,
    );
    let wx = _mm256_shuffle_epi8(wx, spread16);
    let wy = _mm256_shuffle_epi8(wy, spread16);
    // Channel * 64 after the horizontal blend: at most 255 * 64, exact.
    let t = _mm256_maddubs_epi16(_mm256_shuffle_epi8(top, pairs), wx);
    let b = _mm256_maddubs_epi16(_mm256_shuffle_epi8(bottom, pairs), wx);
    let v = _mm256_add_epi16(t, _mm256_mulhrs_epi16(_mm256_sub_epi16(b, t), wy));
    _mm256_srli_epi16::<6>(_mm256_add_epi16(v, _mm256_set1_epi16(32)))
}

/// Packs two vectors of four 16-bit pixels (memory order) into eight RGBA8 pixels.
#[inline]
#[target_feature(enable = "avx2")]
fn pack8(a: __m256i, b: __m256i) -> __m256i {
    _mm256_permute4x64_epi64::<0b11_01_10_00>(_mm256_packus_epi16(a, b))
}

/// Spreads eight RGBA8 pixels into two vectors of four 16-bit pixels (memory order).
#[inline]
#[target_feature(enable = "avx2")]
fn unpack8(p: __m256i) -> (__m256i, __m256i) {
    (
        _mm256_cvtepu8_epi16(_mm256_castsi256_si128(p)),
        _mm256_cvtepu8_epi16(_mm256_extracti128_si256::<1>(p)),
    )
}

/// `src + dst * (255 - src.a) / 255` on four 16-bit pixels.
#[inline]
#[target_feature(enable = "avx2")]
fn over4(src: __m256i, dst: __m256i) -> __m256i {
    let alpha = _mm256_setr_epi8(
        6, 7, 6, 7, 6, 7, 6, 7, 14, 15, 14, 15, 14, 15, 14, 15, 6, 7, 6, 7, 6, 7, 6, 7, 14, 15, 14,
        15, 14, 15, 14, 15,
    );
    let inv = _mm256_sub_epi16(_mm256_set1_epi16(255), _mm256_shuffle_epi8(src, alpha));
    let t = _mm256_add_epi16(_mm256_mullo_epi16(dst, inv), _mm256_set1_epi16(128));
    let scaled = _mm256_srli_epi16::<8>(_mm256_add_epi16(t, _mm256_srli_epi16::<8>(t)));
    _mm256_add_epi16(src, scaled)
}

/// Lanes `0..n` set (n in 0..=8) as a 32-bit mask.
#[inline]
#[target_feature(enable = "avx2")]
fn first_lanes32(n: usize) -> __m256i {
    _mm256_cmpgt_epi32(
        _mm256_set1_epi32(n as i32),
        _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
    )
}

/// Fills a span of RGBA8 pixels (`dst`, 4 bytes each) "over" with samples from `s`;
/// `opaque` cells store samples without reading the destination.
///
/// Always inlined (so not itself a `target_feature` function): a call per span would pass
/// the sampler through memory and stall on reading it back.
///
/// # Safety
/// Only call from code compiled with AVX2, i.e. from within [`rasterize_avx2`].
#[inline(always)]
pub(crate) unsafe fn over_span(dst: &mut [u8], s: &SpanSampler, opaque: bool) {
    let n = dst.len() / 4;
    let ptr = dst.as_mut_ptr();
    // SAFETY: AVX2 is enabled in the caller (this function's contract). The sampler's box
    // keeps texel loads inside the texture; loads and stores touch pixels x..x + count of
    // `dst` only (masked when fewer than 8 remain).
    unsafe {
        let mut lanes = Lanes::new(s);
        let mut x = 0;
        while x < n {
            let count = (n - x).min(8);
            let src = lanes.next_packed();
            let at = ptr.add(x * 4);
            let mask = first_lanes32(count);
            let out = if opaque {
                src
            } else {
                let (s0, s1) = unpack8(src);
                let dst8 = _mm256_maskload_epi32(at as *const i32, mask);
                let (d0, d1) = unpack8(dst8);
                pack8(over4(s0, d0), over4(s1, d1))
            };
            if count == 8 {
                _mm256_storeu_si256(at as *mut __m256i, out);
            } else {
                _mm256_maskstore_epi32(at as *mut i32, mask, out);
            }
            x += count;
        }
    }
}

/// Fills a span of RGBA8 pixels (`dst`, 4 bytes each) "over" with the mix of two
/// samplers' samples, eight pixels of each sampled at once; mixed at once where the mix
/// allows ([`Mix::wide`], else a morph's whole rule, [`Mix::morph`]), else pixel by pixel.
/// Eight pixels far outside both poses of a morph are skipped. Always inlined, as
/// [`over_span`].
///
/// # Safety
/// As [`over_span`].
#[inline(always)]
pub(crate) unsafe fn pair_span<M: Mix>(dst: &mut [u8], a: &SpanSampler, b: &SpanSampler, mix: M) {
    let n = dst.len() / 4;
    // SAFETY: forwarded contract.
    unsafe {
        let (mut lanes_a, mut lanes_b) = (Lanes::new(a), Lanes::new(b));
        let pair = PairMix::new(mix);
        let mut x = 0;
        while x < n {
            let count = (n - x).min(8);
            let (a0, a1) = lanes_a.next_wide();
            let (b0, b1) = lanes_b.next_wide();
            pair.eight(dst, x, count, [a0, a1, b0, b1]);
            x += count;
        }
    }
}

/// A pair span's mix in the forms vector kernels compute it, set up once per span.
pub(super) struct PairMix<M> {
    /// [`Mix::wide`].
    pub(super) wide: Option<WideMix>,
    /// A morph's rule in lanes, and whether it is the "B alone" one.
    pub(super) morph: Option<(MorphLanes, bool)>,
    /// The mix, for pixels no vector case covers.
    pub(super) mix: M,
}

impl<M: Mix> PairMix<M> {
    /// The vector forms of `mix`.
    ///
    /// # Safety
    /// As [`over_span`].
    #[inline(always)]
    pub(super) unsafe fn new(mix: M) -> Self {
        // SAFETY: forwarded contract.
        unsafe {
            PairMix {
                wide: mix.wide(),
                morph: mix.morph().map(|rule| match rule {
                    MorphRule::Both(m) => (MorphLanes::new(&m), false),
                    MorphRule::BAlone(m) => (MorphLanes::new(&m), true),
                }),
                mix,
            }
        }
    }

    /// Lays the first `count` (1..=8) of eight pixels mixed from both poses' samples over
    /// pixels `x..x + count` of `dst`: `[a0, a1, b0, b1]`, pose A's pixels 0..4 and 4..8
    /// and pose B's, as [`Lanes::next_wide`] gives them.
    ///
    /// # Safety
    /// As [`over_span`]; `x + count` is at most `dst`'s pixel count.
    #[inline(always)]
    pub(super) unsafe fn eight(
        &self,
        dst: &mut [u8],
        x: usize,
        count: usize,
        [a0, a1, b0, b1]: [__m256i; 4],
    ) {
        // SAFETY: as in `over_span`: loads and stores touch pixels x..x + count of `dst`
        // only (masked when fewer than 8 remain); the other stores write the two texel
        // arrays.
        unsafe {
            let at = dst.as_mut_ptr().add(x * 4);
            let mask = first_lanes32(count);
            let mixed = match self.wide {
                Some(WideMix::Weighted { weight_a, weight_b }) => {
                    let w = (weight_a as i16, weight_b as i16);
                    let (m0, m1) = (weighted4(a0, b0, w), weighted4(a1, b1, w));
                    let (d0, d1) = unpack8(_mm256_maskload_epi32(at as *const i32, mask));
                    Some(pack8(over4(m0, d0), over4(m1, d1)))
                }
                Some(WideMix::Interior {
                    agree,
                    differ,
                    tolerance,
                }) if deep_inside8(a0, a1, b0, b1) => {
                    let w = (agree as i16, differ as i16, tolerance as i16);
                    Some(pack8(interior4(a0, b0, w), interior4(a1, b1, w)))
                }
                _ => match &self.morph {
                    Some(_) if outside_both(a0, a1, b0, b1) => return,
                    Some((m, b_alone)) => {
                        let (m0, m1) = if *b_alone {
                            m.b_alone_pixels(b0, b1)
                        } else {
                            m.pixels(a0, a1, b0, b1)
                        };
                        let (d0, d1) = unpack8(_mm256_maskload_epi32(at as *const i32, mask));
                        Some(pack8(over4(m0, d0), over4(m1, d1)))
                    }
                    None => None,
                },
            };
            match mixed {
                Some(out) if count == 8 => _mm256_storeu_si256(at as *mut __m256i, out),
                Some(out) => _mm256_maskstore_epi32(at as *mut i32, mask, out),
                None => {
                    let (mut ta, mut tb) = ([0u64; 8], [0u64; 8]);
                    for (samples, out) in [((a0, a1), &mut ta), ((b0, b1), &mut tb)] {
                        let to = out.as_mut_ptr() as *mut __m256i;
                        _mm256_storeu_si256(to, samples.0);
                        _mm256_storeu_si256(to.add(1), samples.1);
                    }
                    let pixels = dst[x * 4..(x + count) * 4].chunks_exact_mut(4);
                    for ((px, &sa), &sb) in pixels.zip(&ta).zip(&tb) {
                        if let Some(src) = self.mix.of(sa, sb) {
                            over_pixel(src, px);
                        }
                    }
                }
            }
        }
    }
}

/// `(a * wa + b * wb + 128) >> 8` on four 16-bit pixels (`wa + wb` at most 256).
#[inline]
#[target_feature(enable = "avx2")]
fn weighted4(a: __m256i, b: __m256i, (wa, wb): (i16, i16)) -> __m256i {
    let sum = _mm256_add_epi16(
        _mm256_mullo_epi16(a, _mm256_set1_epi16(wa)),
        _mm256_mullo_epi16(b, _mm256_set1_epi16(wb)),
    );
    _mm256_srli_epi16::<8>(_mm256_add_epi16(sum, _mm256_set1_epi16(128)))
}

/// Whether all eight pixels of both poses' samples have code 255 (deep inside).
#[inline]
#[target_feature(enable = "avx2")]
fn deep_inside8(a0: __m256i, a1: __m256i, b0: __m256i, b1: __m256i) -> bool {
    let all = _mm256_and_si256(_mm256_and_si256(a0, a1), _mm256_and_si256(b0, b1));
    let code = _mm256_set1_epi64x(0x00FF << 48);
    _mm256_movemask_epi8(_mm256_cmpeq_epi64(_mm256_and_si256(all, code), code)) == -1
}

/// Four opaque interior morph pixels (16-bit lanes, memory order): A's and B's colours
/// mixed by `agree` (1/256 of B) where no channel differs by more than `tolerance`, else
/// by `differ`; alpha 255. The same integer steps as `MorphPixel::of`.
#[inline]
#[target_feature(enable = "avx2")]
fn interior4(a: __m256i, b: __m256i, (agree, differ, tolerance): (i16, i16, i16)) -> __m256i {
    let colour = _mm256_set1_epi64x(0x0000_FFFF_FFFF_FFFF);
    let diff = _mm256_and_si256(_mm256_abs_epi16(_mm256_sub_epi16(a, b)), colour);
    let diff = _mm256_max_epi16(diff, _mm256_srli_epi64::<16>(diff));
    let diff = _mm256_max_epi16(diff, _mm256_srli_epi64::<32>(diff));
    // The largest difference (in each pixel's low lane) over all four lanes.
    let low_lane = _mm256_setr_epi8(
        0, 1, 0, 1, 0, 1, 0, 1, 8, 9, 8, 9, 8, 9, 8, 9, 0, 1, 0, 1, 0, 1, 0, 1, 8, 9, 8, 9, 8, 9,
        8, 9,
    );
    let diff = _mm256_shuffle_epi8(diff, low_lane);
    let far = _mm256_cmpgt_epi16(diff, _mm256_set1_epi16(tolerance));
    let wb = _mm256_blendv_epi8(_mm256_set1_epi16(agree), _mm256_set1_epi16(differ), far);
    let wa = _mm256_sub_epi16(_mm256_set1_epi16(256), wb);
    let sum = _mm256_add_epi16(_mm256_mullo_epi16(a, wa), _mm256_mullo_epi16(b, wb));
    let mixed = _mm256_srli_epi16::<8>(_mm256_add_epi16(sum, _mm256_set1_epi16(128)));
    _mm256_or_si256(
        _mm256_and_si256(mixed, colour),
        _mm256_set1_epi64x(0x00FF << 48),
    )
}

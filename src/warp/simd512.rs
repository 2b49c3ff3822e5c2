//! AVX-512 span kernels: the AVX2 kernels of [`simd`](super::simd) sixteen pixels wide,
//! with plain loads for the texel pairs and mask registers for span ends. They
//! sample exactly as the scalar path does (same 16.16 stepping, same rounding).

use std::arch::x86_64::*;

use glam::Vec2;

use super::WarpSource;
use super::fill::{SUB_BITS, SUB_ROUND, SpanSampler, SpanWriter, TO_SUB, rasterize};

/// Whether this CPU runs the AVX-512 kernels (F and BW).
pub(crate) fn available() -> bool {
    is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512bw")
}

/// Whether the AVX-512 kernels are also the faster choice here. Intel's Skylake-SP
/// generation (family 6, model 0x55: Skylake-SP, Cascade Lake, Cooper Lake Xeons) lowers
/// a core's clock while it runs 512-bit instructions, and its 16-lane gathers are no
/// faster than two 8-lane ones: on such a Xeon the demo sustained 64 frames per second
/// with these kernels and 78 with the AVX2 ones (four alternating runs, medians).
///
/// Decided once (every warp asks, and CPUID is slow under a hypervisor: it traps).
pub(crate) fn preferred() -> bool {
    static PREFERRED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *PREFERRED.get_or_init(|| available() && !lowers_clock_for_512_bit_work())
}

fn lowers_clock_for_512_bit_work() -> bool {
    // CPUID leaves 0 (vendor) and 1 (family and model) exist on every x86-64 CPU.
    let (vendor, signature) = (__cpuid(0), __cpuid(1));
    is_skylake_sp_generation([vendor.ebx, vendor.edx, vendor.ecx], signature.eax)
}

/// "GenuineIntel" as CPUID leaf 0 returns it, in EBX, EDX, ECX (four bytes each, little
/// endian).
const GENUINE_INTEL: [u32; 3] = [0x756e_6547, 0x4965_6e69, 0x6c65_746e];

/// Decodes CPUID: the vendor string's three registers (leaf 0) and the signature (leaf 1
/// EAX) name an Intel family 6 model 0x55 CPU.
fn is_skylake_sp_generation(vendor: [u32; 3], signature: u32) -> bool {
    let intel = vendor == GENUINE_INTEL;
    let family = (signature >> 8) & 0xf;
    let model = ((signature >> 4) & 0xf) | (((signature >> 16) & 0xf) << 4);
    intel && family == 6 && model == 0x55
}

/// [`rasterize`] compiled for AVX-512, so span setup and the kernels inline into one loop.
///
/// # Safety
/// AVX-512 F and BW must be [`available`].
#[target_feature(enable = "avx2,avx512f,avx512bw")]
pub(crate) unsafe fn rasterize_avx512<W: SpanWriter>(
    source: &WarpSource,
    vertex: impl Fn(usize) -> Vec2,
    out: &mut W,
) {
    rasterize(source, vertex, out);
}

/// A 128-bit byte pattern repeated over the four lanes of a 512-bit vector.
macro_rules! lanes4 {
    ($($b:expr),* $(,)?) => {
        _mm512_broadcast_i32x4(_mm_setr_epi8($($b),*))
    };
}

/// A span's sampling state for sixteen consecutive pixels.
pub(super) struct Lanes {
    u: __m512i,
    v: __m512i,
    du16: __m512i,
    dv16: __m512i,
    lo_u: __m512i,
    lo_v: __m512i,
    hi_u: __m512i,
    hi_v: __m512i,
    stride16: __m512i,
    /// Texels per texture row.
    stride: isize,
    texels: *const u32,
}

impl Lanes {
    /// # Safety
    /// Only inside AVX-512 code (always inlined into [`rasterize_avx512`]).
    #[inline(always)]
    pub(super) unsafe fn new(s: &SpanSampler) -> Lanes {
        let [u0, v0, du, dv] = s.steps();
        let [lo_u, lo_v, hi_u, hi_v] = s.clamp_box();
        // SAFETY: AVX-512 is enabled in the caller (this function's contract).
        unsafe {
            let k = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
            let ramp = |start: i32, step: i32| {
                _mm512_add_epi32(
                    _mm512_set1_epi32(start),
                    _mm512_mullo_epi32(k, _mm512_set1_epi32(step)),
                )
            };
            Lanes {
                u: ramp(u0, du),
                v: ramp(v0, dv),
                du16: _mm512_set1_epi32(du.wrapping_mul(16)),
                dv16: _mm512_set1_epi32(dv.wrapping_mul(16)),
                lo_u: _mm512_set1_epi32(lo_u),
                lo_v: _mm512_set1_epi32(lo_v),
                hi_u: _mm512_set1_epi32(hi_u),
                hi_v: _mm512_set1_epi32(hi_v),
                stride16: _mm512_set1_epi32(s.stride() as i32),
                stride: s.stride() as isize,
                texels: s.texels().as_ptr(),
            }
        }
    }

    /// The next sixteen pixels' texel indices (of the first tap), their byte weight pairs
    /// (64 - fx, fx) and their rounding-multiply factors fy * 512, one pixel per 32-bit lane.
    ///
    /// # Safety
    /// Only inside AVX-512 code.
    #[inline(always)]
    unsafe fn positions(&mut self) -> [__m512i; 3] {
        // SAFETY: AVX-512 is enabled in the caller.
        unsafe {
            let round = _mm512_set1_epi32(SUB_ROUND);
            let tu = _mm512_srai_epi32::<{ TO_SUB }>(_mm512_add_epi32(self.u, round));
            let tv = _mm512_srai_epi32::<{ TO_SUB }>(_mm512_add_epi32(self.v, round));
            let tu = _mm512_min_epi32(_mm512_max_epi32(tu, self.lo_u), self.hi_u);
            let tv = _mm512_min_epi32(_mm512_max_epi32(tv, self.lo_v), self.hi_v);
            self.u = _mm512_add_epi32(self.u, self.du16);
            self.v = _mm512_add_epi32(self.v, self.dv16);
            let frac = _mm512_set1_epi32((1 << SUB_BITS) - 1);
            let (fx, fy) = (_mm512_and_si512(tu, frac), _mm512_and_si512(tv, frac));
            let row = _mm512_madd_epi16(_mm512_srai_epi32::<{ SUB_BITS }>(tv), self.stride16);
            let idx = _mm512_add_epi32(row, _mm512_srai_epi32::<{ SUB_BITS }>(tu));
            let one = _mm512_set1_epi32(1 << SUB_BITS);
            let wx = _mm512_or_si512(_mm512_sub_epi32(one, fx), _mm512_slli_epi32::<8>(fx));
            [idx, wx, _mm512_slli_epi32::<9>(fy)]
        }
    }

    /// Bilinear samples of the next sixteen pixels as 16-bit channels, in memory order:
    /// pixels 0..8 in the first vector, 8..16 in the second. The texel pairs come by plain
    /// 64-bit loads, sixteen indices through the stack: on an AMD Zen 5 those beat the
    /// 16-lane hardware gathers (warp 4.21 against 4.87 ms CPU, one-pass morph 9.0 against
    /// 9.8). With `HALF`, only the first eight pixels are sampled (the second vector is
    /// zero), for a span's last eight pixels or fewer.
    ///
    /// # Safety
    /// Only inside AVX-512 code; the clamp box keeps both taps of every position inside
    /// the texture.
    #[inline(always)]
    pub(super) unsafe fn next_loaded<const HALF: bool>(&mut self) -> (__m512i, __m512i) {
        // SAFETY: AVX-512 is enabled in the caller; positions are clamped to the cell's
        // box, whose taps (x, x + 1) and rows (y, y + 1) lie inside the texture.
        unsafe {
            let [idx, wx, wy] = self.positions();
            let mut at = [0i32; 16];
            _mm512_storeu_si512(at.as_mut_ptr() as *mut __m512i, idx);
            let (texels, below) = (self.texels, self.stride);
            let pair = |i: i32, row: isize| {
                (texels.offset(i as isize + row) as *const i64).read_unaligned()
            };
            let eight = |k: usize, row: isize| {
                _mm512_setr_epi64(
                    pair(at[k], row),
                    pair(at[k + 1], row),
                    pair(at[k + 2], row),
                    pair(at[k + 3], row),
                    pair(at[k + 4], row),
                    pair(at[k + 5], row),
                    pair(at[k + 6], row),
                    pair(at[k + 7], row),
                )
            };
            let first = blend8(eight(0, 0), eight(0, below), low_half(wx), low_half(wy));
            if HALF {
                return (first, _mm512_setzero_si512());
            }
            let second = blend8(eight(8, 0), eight(8, below), high_half(wx), high_half(wy));
            (first, second)
        }
    }
}

/// Pixels 0..8's 32-bit lanes, each widened to the 64-bit lane of that pixel.
///
/// # Safety
/// Only inside AVX-512 code.
#[inline(always)]
unsafe fn low_half(x: __m512i) -> __m512i {
    // SAFETY: AVX-512 is enabled in the caller (this function's contract).
    unsafe { _mm512_cvtepu32_epi64(_mm512_castsi512_si256(x)) }
}

/// Pixels 8..16's 32-bit lanes, each widened to the 64-bit lane of that pixel.
///
/// # Safety
/// Only inside AVX-512 code.
#[inline(always)]
unsafe fn high_half(x: __m512i) -> __m512i {
    // SAFETY: AVX-512 is enabled in the caller (this function's contract).
    unsafe { _mm512_cvtepu32_epi64(_mm512_extracti64x4_epi64::<1>(x)) }
}

/// Eight pixels' taps to 16-bit samples (memory order), as `simd::blend4` does for four.
///
/// # Safety
/// Only inside AVX-512 code.
#[inline(always)]
unsafe fn blend8(top: __m512i, bottom: __m512i, wx: __m512i, wy: __m512i) -> __m512i {
    // SAFETY: AVX-512 is enabled in the caller (this function's contract).
    unsafe {
        let pairs = lanes4!(0, 4, 1, 5, 2, 6, 3, 7, 8, 12, 9, 13, 10, 14, 11, 15);
        let spread16 = lanes4!(0, 1, 0, 1, 0, 1, 0, 1, 8, 9, 8, 9, 8, 9, 8, 9);
        let wx = _mm512_shuffle_epi8(wx, spread16);
        let wy = _mm512_shuffle_epi8(wy, spread16);
        let t = _mm512_maddubs_epi16(_mm512_shuffle_epi8(top, pairs), wx);
        let b = _mm512_maddubs_epi16(_mm512_shuffle_epi8(bottom, pairs), wx);
        let v = _mm512_add_epi16(t, _mm512_mulhrs_epi16(_mm512_sub_epi16(b, t), wy));
        _mm512_srli_epi16::<6>(_mm512_add_epi16(v, _mm512_set1_epi16(32)))
    }
}

/// Packs two vectors of eight 16-bit pixels (memory order) into sixteen RGBA8 pixels.
///
/// # Safety
/// Only inside AVX-512 code.
#[inline(always)]
pub(super) unsafe fn pack16(a: __m512i, b: __m512i) -> __m512i {
    // SAFETY: AVX-512 is enabled in the caller (this function's contract).
    unsafe {
        let order = _mm512_setr_epi64(0, 2, 4, 6, 1, 3, 5, 7);
        _mm512_permutexvar_epi64(order, _mm512_packus_epi16(a, b))
    }
}

/// `src + dst * (255 - src.a) / 255` on eight 16-bit pixels.
///
/// # Safety
/// Only inside AVX-512 code.
#[inline(always)]
pub(super) unsafe fn over8(src: __m512i, dst: __m512i) -> __m512i {
    // SAFETY: AVX-512 is enabled in the caller (this function's contract).
    unsafe {
        let alpha = lanes4!(6, 7, 6, 7, 6, 7, 6, 7, 14, 15, 14, 15, 14, 15, 14, 15);
        let inv = _mm512_sub_epi16(_mm512_set1_epi16(255), _mm512_shuffle_epi8(src, alpha));
        let t = _mm512_add_epi16(_mm512_mullo_epi16(dst, inv), _mm512_set1_epi16(128));
        let scaled = _mm512_srli_epi16::<8>(_mm512_add_epi16(t, _mm512_srli_epi16::<8>(t)));
        _mm512_add_epi16(src, scaled)
    }
}

/// As `simd::over_span`, sixteen pixels per step.
///
/// # Safety
/// Only call from within [`rasterize_avx512`].
#[inline(always)]
pub(crate) unsafe fn over_span(dst: &mut [u8], s: &SpanSampler, opaque: bool) {
    let n = dst.len() / 4;
    let ptr = dst.as_mut_ptr() as *mut i32;
    // SAFETY: AVX-512 is enabled in the caller; loads and stores touch pixels
    // x..x + count of `dst` only, through the mask.
    unsafe {
        let mut lanes = Lanes::new(s);
        let mut x = 0;
        while x < n {
            let count = (n - x).min(16);
            let mask: __mmask16 = if count == 16 { !0 } else { (1 << count) - 1 };
            let (a, b) = lanes.next_loaded::<false>();
            let at = ptr.add(x);
            let out = if opaque {
                pack16(a, b)
            } else {
                let d = _mm512_maskz_loadu_epi32(mask, at);
                let d0 = _mm512_cvtepu8_epi16(_mm512_castsi512_si256(d));
                let d1 = _mm512_cvtepu8_epi16(_mm512_extracti64x4_epi64::<1>(d));
                pack16(over8(a, d0), over8(b, d1))
            };
            _mm512_mask_storeu_epi32(at, mask, out);
            x += count;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skylake_sp_generation_is_told_from_its_cpuid_signature() {
        let name: Vec<u8> = GENUINE_INTEL.iter().flat_map(|r| r.to_le_bytes()).collect();
        assert_eq!(name, b"GenuineIntel");
        // Skylake-SP stepping 4 and Cascade Lake stepping 7: family 6, model 0x55.
        assert!(is_skylake_sp_generation(GENUINE_INTEL, 0x0005_0654));
        assert!(is_skylake_sp_generation(GENUINE_INTEL, 0x0005_0657));
        // Ice Lake-SP (model 0x6a) and Skylake client (model 0x5e) keep the AVX-512 choice.
        assert!(!is_skylake_sp_generation(GENUINE_INTEL, 0x0006_06a6));
        assert!(!is_skylake_sp_generation(GENUINE_INTEL, 0x0005_06e3));
        // The same signature from another vendor is another CPU.
        let amd = [0x6874_7541, 0x6974_6e65, 0x444d_4163];
        assert!(!is_skylake_sp_generation(amd, 0x0005_0654));
    }
}

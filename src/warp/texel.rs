//! Premultiplied RGBA8 pixels as four 16-bit lanes of a `u64` ("spread" texels), so one
//! integer multiply scales all four channels at once (SWAR).
//!
//! A spread pixel holds each channel in the low byte of its lane; products of a channel by
//! a weight up to 256 fit a lane, which is what bilinear sampling and weighted mixes
//! need. Byte order in memory is R, G, B, A, so alpha is the top lane.

/// The low byte of every 16-bit lane.
pub(crate) const LANE_LOW: u64 = 0x00FF_00FF_00FF_00FF;
/// Half of 256 in every lane: added before `>> 8` to round to nearest.
const LANE_HALF: u64 = 0x0080_0080_0080_0080;

/// Spreads an RGBA8 pixel (as a little-endian `u32`) into four 16-bit lanes.
#[inline(always)]
pub(crate) fn spread(px: u32) -> u64 {
    let x = px as u64;
    let x = (x | (x << 16)) & 0x0000_FFFF_0000_FFFF;
    (x | (x << 8)) & LANE_LOW
}

/// Packs four lanes (each at most 255) back into an RGBA8 `u32`.
#[inline(always)]
pub(crate) fn pack(x: u64) -> u32 {
    let x = (x | (x >> 8)) & 0x0000_FFFF_0000_FFFF;
    (x | (x >> 16)) as u32
}

/// The alpha lane of a spread pixel.
#[inline(always)]
pub(crate) fn alpha(x: u64) -> u64 {
    x >> 48
}

/// Bilinear blend of four packed RGBA8 texels with 6-bit fractions `fx`, `fy` in `0..64`.
///
/// Horizontal first (`p00 * (64 - fx) + p01 * fx`, exact), then vertical as
/// `top + round((bottom - top) * fy / 64)`, then rounded back to 8 bits: the same integer
/// steps as the vector kernels, so both give the same bytes. Equal texels come back
/// unchanged and `fx = fy = 0` returns `p00` exactly.
#[inline(always)]
pub(crate) fn bilinear(p00: u32, p01: u32, p10: u32, p11: u32, fx: u32, fy: u32) -> u32 {
    let (a, b) = (p00.to_le_bytes(), p01.to_le_bytes());
    let (c, d) = (p10.to_le_bytes(), p11.to_le_bytes());
    let (wx, wy) = (fx as i32, (fy << 9) as i32);
    let mut out = [0u8; 4];
    for k in 0..4 {
        let top = a[k] as i32 * (64 - wx) + b[k] as i32 * wx;
        let bottom = c[k] as i32 * (64 - wx) + d[k] as i32 * wx;
        let v = top + (((bottom - top) * wy + (1 << 14)) >> 15);
        out[k] = ((v + 32) >> 6) as u8;
    }
    u32::from_le_bytes(out)
}

/// Premultiplied "over": `src + dst * (255 - src.a) / 255`, rounded per channel.
#[inline(always)]
pub(crate) fn over(src: u64, dst: u64) -> u64 {
    src + scale_by_alpha(dst, 255 - alpha(src))
}

/// Every lane of a spread pixel times `a / 255` (`a` at most 255), rounded to nearest:
/// straight colour premultiplied by alpha `a`.
#[inline(always)]
pub(crate) fn scale_by_alpha(x: u64, a: u64) -> u64 {
    let t = x * a + LANE_HALF;
    ((t + ((t >> 8) & LANE_LOW)) >> 8) & LANE_LOW
}

/// Turns a sum of texels times weights summing to at most 256 back into a spread texel,
/// rounded to nearest.
#[inline(always)]
pub(crate) fn unweight(acc: u64) -> u64 {
    ((acc + LANE_HALF) >> 8) & LANE_LOW
}

/// Lays one spread premultiplied pixel `src` over the RGBA8 pixel `px`.
#[inline(always)]
pub(crate) fn over_pixel(src: u64, px: &mut [u8]) {
    match alpha(src) {
        0 => {}
        255 => px.copy_from_slice(&pack(src).to_le_bytes()),
        _ => {
            let dst = spread(u32::from_le_bytes([px[0], px[1], px[2], px[3]]));
            px.copy_from_slice(&pack(over(src, dst)).to_le_bytes());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_and_pack_round_trip() {
        for px in [0u32, 0xFFFF_FFFF, 0x1234_5678, 0x80FF_0001] {
            assert_eq!(pack(spread(px)), px);
        }
        assert_eq!(alpha(spread(u32::from_le_bytes([1, 2, 3, 200]))), 200);
    }

    #[test]
    fn bilinear_is_exact_at_texel_centres_and_on_flat_colour() {
        let (a, b, c, d) = (0x11223344, 0x55667788, 1, 2);
        assert_eq!(bilinear(a, b, c, d, 0, 0), a);
        let e = 0xFF80_40FF;
        for (fx, fy) in [(0, 0), (63, 63), (17, 50), (32, 32)] {
            assert_eq!(bilinear(e, e, e, e, fx, fy), e);
        }
        // Halfway between two texels in x, and a quarter of the way down in y.
        assert_eq!(bilinear(0, 0xC8C8_C8C8, 0, 0xC8C8_C8C8, 32, 0), 0x6464_6464);
        assert_eq!(bilinear(0, 0, 0xC8C8_C8C8, 0xC8C8_C8C8, 0, 16), 0x3232_3232);
    }

    #[test]
    fn over_matches_the_exact_formula() {
        for (s, sa, d) in [
            (100u32, 128u32, 200u32),
            (0, 0, 77),
            (255, 255, 9),
            (30, 40, 255),
        ] {
            let src = spread(u32::from_le_bytes([s as u8, 0, 0, sa as u8]));
            let dst = spread(u32::from_le_bytes([d as u8, 0, 0, 255]));
            let got = pack(over(src, dst)).to_le_bytes();
            let want = s as f64 + d as f64 * (255 - sa) as f64 / 255.0;
            assert!(
                (got[0] as f64 - want).abs() <= 0.5 + 1e-9,
                "{s} {sa} {d}: {got:?}"
            );
            assert_eq!(got[3] as u32, sa + (255 * (255 - sa) + 127) / 255);
        }
    }
}

//! One-pass in-betweens: both poses of a layer drawn through one mesh, pose A's grid moved
//! to the in-between, each vertex also knowing where it lies in pose B's picture, so one
//! scan conversion samples both pictures (each under its own affine map per triangle),
//! mixes the two samples in registers and lays the result over the canvas. No
//! accumulation buffer, no second pass over the frame.
//!
//! Where a vertex lies in pose B's picture changes with the phase: it is the point that
//! pose B's own moved grid puts under A's moved vertex ([`super::locate_in_moved_grid`]),
//! found each frame. What B's texels allow under each of A's cells (the clamp box and the
//! empty / opaque shortcut) is worked out once per layer over the phases ([`PairMap`]).

use std::ops::Range;

use glam::Vec2;

use super::blend::Kernel;
use super::fill::{SpanSampler, prefetch_bytes};
use super::mix::{DissolvePixel, Mix, OnlyB};
use super::morph::{Morph, MorphPixel};
use super::pair_map::{PairMap, PoseB};
use super::pair_raster::{PairSpans, rasterize_pair};
use super::source::WarpSource;
use super::texel::{over_pixel, spread};
use crate::raster::RowsMut;

/// How [`warp_pair`] mixes the two poses' samples of a pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PairBlend {
    /// The two sources are shape fields ([`WarpSource::shape_field`]): one shape between
    /// the two outlines (see [`Morph`]).
    Morph(Morph),
    /// The two sources are pictures: `(1 - phase) * A + phase * B`, premultiplied, with
    /// weights quantised to 1/256 (equal samples come back exactly).
    Dissolve {
        /// Weight of pose B, 0..=1.
        phase: f32,
    },
}

/// Draws the in-between of `a` and `b` "over" a band of a frame in one pass: `a`'s grid
/// with its vertices moved to `dst_vertices` (row-major, output pixels), each pixel
/// sampling `a` through its triangle and `b.source` through the same triangle's corners at
/// `b.at`, the two samples mixed by `blend`. Allocates nothing.
///
/// Panics when `dst_vertices` or `b.at` does not have one position per vertex of `a`'s
/// grid, or `b.map` was built for another grid or another pose-B source (caller bugs).
pub fn warp_pair(a: &WarpSource, b: PoseB, dst_vertices: &[Vec2], blend: PairBlend, into: RowsMut) {
    warp_pair_with(a, b, dst_vertices, blend, into, Kernel::best());
}

/// [`warp_pair`] with a chosen kernel (tests compare them); `kernel` must run on this CPU.
pub(crate) fn warp_pair_with(
    a: &WarpSource,
    b: PoseB,
    dst_vertices: &[Vec2],
    blend: PairBlend,
    into: RowsMut,
    kernel: Kernel,
) {
    let vertices = a.grid().vertex_count();
    assert!(
        dst_vertices.len() == vertices && b.at.len() == vertices,
        "one destination and one pose-B position per grid vertex"
    );
    assert!(
        b.map.a_grid == *a.grid() && b.map.b_id == b.source.id(),
        "pair map built for other sources"
    );
    match blend {
        PairBlend::Morph(morph) => {
            draw_mixed(a, b, dst_vertices, MorphPixel::new(&morph), into, kernel)
        }
        PairBlend::Dissolve { phase } => {
            draw_mixed(a, b, dst_vertices, DissolvePixel::new(phase), into, kernel)
        }
    }
}

/// Draws what only pose B shows, `b_only`, through pose B's own grid moved to
/// `dst_vertices` (row-major, output pixels) "over" a band of a frame, as `blend` draws it
/// where pose A is far outside: faded in linearly with the phase. `map` and `rest` are `b_only`
/// drawn where it is ([`PairMap::new`] of it with itself at its grid's vertices). Allocates
/// nothing.
pub(crate) fn warp_b_only(
    b_only: &WarpSource,
    map: &PairMap,
    rest: &[Vec2],
    dst_vertices: &[Vec2],
    blend: PairBlend,
    into: RowsMut,
) {
    let b = PoseB {
        source: b_only,
        map,
        at: rest,
    };
    let kernel = Kernel::best();
    match blend {
        PairBlend::Morph(morph) => {
            let mix = OnlyB(MorphPixel::new(&morph));
            draw_mixed(b_only, b, dst_vertices, mix, into, kernel)
        }
        PairBlend::Dissolve { phase } => {
            let mix = OnlyB(DissolvePixel::new(phase));
            draw_mixed(b_only, b, dst_vertices, mix, into, kernel)
        }
    }
}

/// [`warp_pair_with`] once the pixel rule is chosen.
fn draw_mixed<M: Mix>(
    a: &WarpSource,
    b: PoseB,
    dst_vertices: &[Vec2],
    mix: M,
    mut into: RowsMut,
    kernel: Kernel,
) {
    let (width, rows) = (into.width() as usize, into.rows());
    let rows = rows.start as usize..rows.end as usize;
    let mut out = PairOverWriter {
        data: into.data_mut(),
        width,
        rows,
        kernel,
        mix,
    };
    run(a, b, dst_vertices, &mut out, kernel);
}

/// Scan-converts with the rasterizer compiled for `kernel`'s instruction set, so the span
/// kernel inlines into it.
fn run<M: Mix>(
    a: &WarpSource,
    b: PoseB,
    dst: &[Vec2],
    out: &mut PairOverWriter<M>,
    kernel: Kernel,
) {
    // SAFETY: a vector kernel is only chosen when this CPU runs it (`Kernel::best`, or
    // the tests' list of this CPU's kernels).
    #[cfg(target_arch = "x86_64")]
    match kernel {
        Kernel::Avx512 => {
            return unsafe { super::simd512_pair::rasterize_pair_avx512(a, b, dst, out) };
        }
        Kernel::Avx2 => return unsafe { super::simd::rasterize_pair_avx2(a, b, dst, out) },
        Kernel::Scalar => {}
    }
    rasterize_pair(a, b, dst, out);
}

/// A band of a canvas receiving mixed pixels "over" it.
pub(crate) struct PairOverWriter<'a, M> {
    /// The rows `rows` of the canvas.
    data: &'a mut [u8],
    width: usize,
    rows: Range<usize>,
    /// Which span kernels run (always one this CPU has).
    kernel: Kernel,
    mix: M,
}

impl<M: Mix> PairSpans for PairOverWriter<'_, M> {
    fn bounds(&self) -> (usize, Range<usize>) {
        (self.width, self.rows.clone())
    }

    fn prefetch(&self, y0: usize, y1: usize, x0: usize, x1: usize) {
        for y in y0..y1 {
            let at = (y - self.rows.start) * self.width;
            prefetch_bytes(&self.data[(at + x0) * 4..(at + x1) * 4]);
        }
    }

    #[inline(always)]
    fn span(&mut self, y: usize, x0: usize, x1: usize, a: &mut SpanSampler, b: &mut SpanSampler) {
        let at = (y - self.rows.start) * self.width;
        let row = &mut self.data[(at + x0) * 4..(at + x1) * 4];
        // SAFETY: a vector kernel is only chosen when this CPU runs it, and then spans
        // are drawn from within the rasterizer compiled for it (see `run`).
        #[cfg(target_arch = "x86_64")]
        match self.kernel {
            Kernel::Avx512 => {
                return unsafe { super::simd512_pair::pair_span(row, a, b, self.mix) };
            }
            Kernel::Avx2 => return unsafe { super::simd::pair_span(row, a, b, self.mix) },
            Kernel::Scalar => {}
        }
        let n = x1 - x0;
        if a.span_inside(n) && b.span_inside(n) {
            pair_scalar::<false, M>(row, a, b, self.mix);
        } else {
            pair_scalar::<true, M>(row, a, b, self.mix);
        }
    }
}

/// The portable pair span: `CLAMP` as in [`SpanSampler::next`].
#[inline(always)]
fn pair_scalar<const CLAMP: bool, M: Mix>(
    row: &mut [u8],
    a: &mut SpanSampler,
    b: &mut SpanSampler,
    mix: M,
) {
    for px in row.chunks_exact_mut(4) {
        let (ta, tb) = (spread(a.next::<CLAMP>()), spread(b.next::<CLAMP>()));
        if let Some(src) = mix.of(ta, tb) {
            over_pixel(src, px);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::Pixmap;
    use crate::warp::blend::tests::{disc, full_grid, kernels, moved, pattern, swirl};
    use crate::warp::{Edges, Grid, MORPH_SWITCH_SPAN};

    /// The in-between of two pictures drawn where they are (identity warps, both on the
    /// same full grid), morphed or dissolved.
    fn pair_of(a: &Pixmap, b: &Pixmap, blend: PairBlend) -> Pixmap {
        let (w, h) = (a.width(), a.height());
        let [sa, sb] = [a, b].map(|p| {
            let grid = full_grid(p, 4);
            match blend {
                PairBlend::Morph(_) => {
                    let field = crate::shape::shape_field(p);
                    WarpSource::shape_field((w, h), &field.colour, &field.distance, grid)
                }
                PairBlend::Dissolve { .. } => WarpSource::new(p, grid, Edges::Transparent),
            }
        });
        let dst: Vec<Vec2> = sa.grid().vertices().collect();
        let map = PairMap::new(&sa, &sb, [&dst[..]]);
        let mut out = Pixmap::new(w, h);
        let b = PoseB {
            source: &sb,
            map: &map,
            at: &dst,
        };
        warp_pair(&sa, b, &dst, blend, out.rows_mut());
        out
    }

    /// The morph at `phase` of two pictures drawn where they are.
    fn morph_of(a: &Pixmap, b: &Pixmap, phase: f32, colour_tolerance: f32) -> Pixmap {
        let morph = Morph {
            phase,
            out_px_per_field_px: 1.0,
            colour_tolerance,
        };
        pair_of(a, b, PairBlend::Morph(morph))
    }

    #[test]
    fn a_morph_of_two_discs_is_one_opaque_shape_between_them() {
        // Two discs of radius 10 whose centres are 6 px apart: halfway, the points whose
        // mean distance to the two centres is below 10 (an ellipse with the centres as
        // foci), opaque inside, an antialiased pixel wide at its outline; a dissolve shows
        // each disc's crescent that the other lacks at half alpha instead.
        let (w, h, r) = (64, 40, 10.0);
        let (ca, cb) = (Vec2::new(27.0, 20.0), Vec2::new(33.0, 20.0));
        let a = disc(w, h, ca, r, [200, 30, 30]);
        let b = disc(w, h, cb, r, [30, 30, 200]);
        let morph = morph_of(&a, &b, 0.5, 255.0);
        let mut half = 0usize;
        for y in 0..h {
            for x in 0..w {
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let mean = 0.5 * ((p - ca).length() + (p - cb).length());
                let alpha = morph.alpha(x, y);
                if mean < r - 1.5 {
                    assert_eq!(alpha, 255, "inside at ({x}, {y})");
                } else if mean > r + 1.5 {
                    assert_eq!(alpha, 0, "outside at ({x}, {y})");
                }
                half += (32..=223).contains(&alpha) as usize;
            }
        }
        // Colours mix by the phase where both discs are.
        let [r0, _, b0, _] = morph.pixel(30, 20);
        assert!(r0.abs_diff(115) <= 3 && b0.abs_diff(115) <= 3, "{r0} {b0}");
        // The dissolve of the same pair: the crescents show at half alpha.
        let out = pair_of(&a, &b, PairBlend::Dissolve { phase: 0.5 });
        assert!(
            (120..=135).contains(&out.alpha(18, 20)),
            "{}",
            out.alpha(18, 20)
        );
        let dissolve_half = out
            .data()
            .chunks_exact(4)
            .filter(|px| (32..=223).contains(&px[3]))
            .count();
        assert!(
            dissolve_half > 2 * half,
            "dissolve {dissolve_half}, morph {half}"
        );
    }

    #[test]
    fn a_part_far_from_its_other_pose_crosses_over_continuously_by_half_way() {
        // Discs of radius 6 whose centres are 24 px apart: each centre is deep inside one
        // pose and far outside the other, beyond the field's range on both sides. Pose A's
        // disc is whole up to 0.35 and gone at 0.5, pose B's the other way round, and no
        // step of 0.01 of phase changes either centre by more than its share of the span.
        let (w, h) = (64, 24);
        let (ca, cb) = (Vec2::new(18.0, 12.0), Vec2::new(42.0, 12.0));
        let a = disc(w, h, ca, 6.0, [200, 30, 30]);
        let b = disc(w, h, cb, 6.0, [30, 30, 200]);
        let mut last = (255u8, 0u8);
        for step in 0..=100 {
            let phase = step as f32 / 100.0;
            let out = morph_of(&a, &b, phase, 255.0);
            let now = (out.alpha(18, 12), out.alpha(42, 12));
            let span = 0.5 - MORPH_SWITCH_SPAN;
            if phase <= span {
                assert_eq!(now, (255, 0), "phase {phase}");
            } else if phase >= 0.5 {
                assert_eq!(now, (0, 255), "phase {phase}");
            }
            let most = (255.0 * 0.01 / MORPH_SWITCH_SPAN).ceil() as u8 + 1;
            assert!(
                now.0.abs_diff(last.0) <= most && now.1.abs_diff(last.1) <= most,
                "phase {phase}: {last:?} -> {now:?}"
            );
            last = now;
        }
    }

    #[test]
    fn a_region_only_pose_a_has_fades_whole_without_a_rim_at_every_phase() {
        // Pose B lacks A's disc (radius 12; B has only a small disc far away): at every
        // phase no pixel of the frame is more opaque than the disc's centre, so no hollow
        // rim is left where the region vanishes.
        let (w, h) = (80, 40);
        let a = disc(w, h, Vec2::new(20.0, 20.0), 12.0, [200, 30, 30]);
        let b = disc(w, h, Vec2::new(70.0, 20.0), 3.0, [30, 30, 200]);
        for step in 0..=40 {
            let phase = step as f32 / 40.0;
            let out = morph_of(&a, &b, phase, 255.0);
            let centre = out.alpha(20, 20);
            for y in 0..h {
                for x in 0..50 {
                    assert!(
                        out.alpha(x, y) <= centre,
                        "phase {phase}: ({x}, {y}) is {} over the centre's {centre}",
                        out.alpha(x, y)
                    );
                }
            }
        }
    }

    #[test]
    fn a_morph_far_smaller_than_its_fields_draws_no_box_around_the_shape() {
        // A disc of radius 40 drawn at a twentieth of its size (below the old limit of an
        // eighth): pixels more than a pixel and a half outside the small disc stay empty,
        // those that far inside are opaque, at every phase.
        let (w, h) = (200u32, 200u32);
        let centre = Vec2::new(100.0, 100.0);
        let a = disc(w, h, centre, 40.0, [200, 30, 30]);
        let b = disc(w, h, centre + Vec2::new(6.0, 0.0), 40.0, [200, 30, 30]);
        let [sa, sb] = [&a, &b].map(|p| {
            let field = crate::shape::shape_field(p);
            WarpSource::shape_field((w, h), &field.colour, &field.distance, full_grid(p, 8))
        });
        let rest: Vec<Vec2> = sa.grid().vertices().collect();
        let map = PairMap::new(&sa, &sb, [&rest[..]]);
        let scale = 0.05;
        let dst: Vec<Vec2> = rest.iter().map(|v| *v * scale).collect();
        for phase in [0.0, 0.25, 0.5, 0.75, 1.0] {
            let morph = Morph {
                phase,
                out_px_per_field_px: scale,
                colour_tolerance: 255.0,
            };
            let mut out = Pixmap::new(10, 10);
            let b = PoseB {
                source: &sb,
                map: &map,
                at: &rest,
            };
            warp_pair(&sa, b, &dst, PairBlend::Morph(morph), out.rows_mut());
            let middle = (centre + Vec2::new(6.0 * phase, 0.0)) * scale;
            for y in 0..10 {
                for x in 0..10 {
                    let d = (Vec2::new(x as f32 + 0.5, y as f32 + 0.5) - middle).length();
                    if d > 40.0 * scale + 1.5 {
                        assert_eq!(out.alpha(x, y), 0, "phase {phase}, ({x}, {y})");
                    }
                }
            }
            assert_eq!(out.alpha(5, 5), 255, "phase {phase}");
        }
    }

    #[test]
    fn a_morph_shows_one_of_two_far_apart_colours_and_switches_after_half_way() {
        let (w, h) = (40, 40);
        let centre = Vec2::new(20.0, 20.0);
        let a = disc(w, h, centre, 12.0, [220, 20, 20]);
        let b = disc(w, h, centre, 12.0, [20, 20, 220]);
        for (phase, want) in [
            (0.3, [220, 20, 20]),
            (0.5, [220, 20, 20]),
            (0.7, [20, 20, 220]),
        ] {
            let px = morph_of(&a, &b, phase, 48.0).pixel(20, 20);
            assert_eq!(px, [want[0], want[1], want[2], 255], "phase {phase}");
        }
        // Within the tolerance they mix.
        let px = morph_of(&a, &b, 0.25, 255.0).pixel(20, 20);
        assert!(
            px[0].abs_diff(170) <= 2 && px[2].abs_diff(70) <= 2,
            "{px:?}"
        );
    }

    #[test]
    fn equal_poses_dissolve_back_to_the_picture_exactly() {
        let src = pattern(97, 61, false);
        let grid = Grid::over_alpha(&src, 50, 50, Grid::DEFAULT_MARGIN).unwrap();
        let source = WarpSource::new(&src, grid, Edges::Transparent);
        let same = source.clone();
        let dst = moved(&grid, |v| v);
        let map = PairMap::new(&source, &same, [&dst[..]]);
        let b = PoseB {
            source: &same,
            map: &map,
            at: &dst,
        };
        for phase in [0.0, 0.3, 0.5, 1.0] {
            let mut canvas = Pixmap::new(97, 61);
            let blend = PairBlend::Dissolve { phase };
            warp_pair(&source, b, &dst, blend, canvas.rows_mut());
            assert_eq!(canvas, src, "phase {phase}");
        }
    }

    #[test]
    fn an_integer_shift_of_both_poses_moves_pixels_exactly_with_every_kernel() {
        let src = pattern(64, 48, false);
        let grid = Grid::over_alpha(&src, 7, 5, Grid::DEFAULT_MARGIN).unwrap();
        let source = WarpSource::new(&src, grid, Edges::Transparent);
        let at_b = moved(&grid, |v| v);
        let map = PairMap::new(&source, &source, [&at_b[..]]);
        let b = PoseB {
            source: &source,
            map: &map,
            at: &at_b,
        };
        let shift = Vec2::new(-3.0, 2.0);
        let dst = moved(&grid, |v| v + shift);
        for kernel in kernels() {
            let mut canvas = Pixmap::new(64, 48);
            let blend = PairBlend::Dissolve { phase: 0.75 };
            warp_pair_with(&source, b, &dst, blend, canvas.rows_mut(), kernel);
            for y in 0..48 {
                for x in 0..64 {
                    let (sx, sy) = (x as i32 + 3, y as i32 - 2);
                    let want = if (0..64).contains(&sx) && (0..48).contains(&sy) {
                        src.pixel(sx as u32, sy as u32)
                    } else {
                        [0; 4]
                    };
                    assert_eq!(canvas.pixel(x, y), want, "{kernel:?}, pixel ({x}, {y})");
                }
            }
        }
    }

    /// Two different patterned poses, A's grid swirled into the output and carried into
    /// B's picture by another swirl, over an opaque background; both as pictures and as
    /// shape fields.
    fn swirled_pair() -> (Pixmap, [WarpSource; 4], [PairMap; 2], Vec<Vec2>, Vec<Vec2>) {
        let (pa, pb) = (pattern(150, 110, false), pattern(140, 120, false));
        let ga = Grid::over_alpha(&pa, 9, 7, Grid::DEFAULT_MARGIN).unwrap();
        let gb = Grid::over_alpha(&pb, 8, 8, Grid::DEFAULT_MARGIN).unwrap();
        let field = |p: &Pixmap, g: Grid| {
            let f = crate::shape::shape_field(p);
            WarpSource::shape_field((p.width(), p.height()), &f.colour, &f.distance, g)
        };
        let sources = [
            WarpSource::new(&pa, ga, Edges::Transparent),
            WarpSource::new(&pb, gb, Edges::Transparent),
            field(&pa, ga),
            field(&pb, gb),
        ];
        let to_b = swirl(Vec2::new(70.0, 60.0), 40.0, -0.5);
        let b_positions = moved(&ga, |v| to_b(v) + Vec2::new(-4.2, 3.7));
        let maps = [
            PairMap::new(&sources[0], &sources[1], [&b_positions[..]]),
            PairMap::new(&sources[2], &sources[3], [&b_positions[..]]),
        ];
        let into_out = swirl(Vec2::new(80.0, 60.0), 50.0, 0.7);
        let dst = moved(&ga, |v| into_out(v) + Vec2::new(6.3, 4.1));
        (pattern(170, 130, true), sources, maps, b_positions, dst)
    }

    fn pair_blends() -> [PairBlend; 2] {
        let morph = Morph {
            phase: 0.4,
            out_px_per_field_px: 1.3,
            colour_tolerance: 100.0,
        };
        [PairBlend::Morph(morph), PairBlend::Dissolve { phase: 0.4 }]
    }

    /// Which sources and map a blend draws, pose B at `at`.
    fn drawn_by<'a>(
        blend: &PairBlend,
        sources: &'a [WarpSource; 4],
        maps: &'a [PairMap; 2],
        at: &'a [Vec2],
    ) -> (&'a WarpSource, PoseB<'a>) {
        let (a, source, map) = match blend {
            PairBlend::Morph(_) => (&sources[2], &sources[3], &maps[1]),
            PairBlend::Dissolve { .. } => (&sources[0], &sources[1], &maps[0]),
        };
        (a, PoseB { source, map, at })
    }

    #[test]
    fn vector_and_scalar_pair_kernels_agree_on_a_swirl() {
        let (background, sources, maps, at_b, dst) = swirled_pair();
        for blend in pair_blends() {
            let (a, b) = drawn_by(&blend, &sources, &maps, &at_b);
            let draws: Vec<(Kernel, Pixmap)> = kernels()
                .into_iter()
                .map(|kernel| {
                    let mut canvas = background.clone();
                    warp_pair_with(a, b, &dst, blend, canvas.rows_mut(), kernel);
                    (kernel, canvas)
                })
                .collect();
            assert_ne!(draws[0].1, background, "{blend:?} drew something");
            for (kernel, canvas) in &draws[1..] {
                assert!(*canvas == draws[0].1, "{kernel:?} differs on {blend:?}");
            }
        }
    }

    #[test]
    fn pair_bands_drawn_apart_make_the_same_frame_as_one_whole_draw() {
        let (background, sources, maps, at_b, dst) = swirled_pair();
        for blend in pair_blends() {
            let (a, b) = drawn_by(&blend, &sources, &maps, &at_b);
            for kernel in kernels() {
                let mut whole = background.clone();
                warp_pair_with(a, b, &dst, blend, whole.rows_mut(), kernel);
                for split in [0, 1, 47, 64, 129, 130] {
                    let mut banded = background.clone();
                    let (top, bottom) = banded.rows_mut().split_at(split);
                    for band in [top, bottom] {
                        warp_pair_with(a, b, &dst, blend, band, kernel);
                    }
                    assert!(banded == whole, "{kernel:?} {blend:?}, split at {split}");
                }
            }
        }
    }

    #[test]
    fn wild_pose_b_positions_draw_without_panicking() {
        let src = pattern(20, 20, false);
        let grid = full_grid(&src, 4);
        let source = WarpSource::new(&src, grid, Edges::Transparent);
        let wild = [f32::NAN, f32::INFINITY, -1e12, 1e12, 3e-7, 16.0, -5.0];
        let odd = |i: usize| Vec2::new(wild[i % 7], wild[(i * 3 + 1) % 7]);
        let b_positions: Vec<Vec2> = (0..grid.vertex_count()).map(odd).collect();
        let map = PairMap::new(&source, &source, [&b_positions[..]]);
        let b = PoseB {
            source: &source,
            map: &map,
            at: &b_positions,
        };
        let dst = moved(&grid, |v| v * 1.5);
        let mut canvas = Pixmap::new(32, 32);
        let blend = PairBlend::Dissolve { phase: 0.5 };
        warp_pair(&source, b, &dst, blend, canvas.rows_mut());
        let wild_dst: Vec<Vec2> = (0..grid.vertex_count()).map(|i| odd(i * 5 + 2)).collect();
        warp_pair(&source, b, &wild_dst, blend, canvas.rows_mut());
    }
}

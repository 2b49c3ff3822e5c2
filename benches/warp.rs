//! The warp's acceptance bench: one fully opaque 1920 x 1080 layer, a 50 x 50 grid and a
//! swirl that moves every vertex, drawn on one core, next to a frame memcpy (the floor),
//! the one-pass in-between of two such poses (morphed as shape fields, the default, and
//! cross-dissolved as pictures), and the BLOESS weight application and build, in the
//! thread's CPU time (`tools/remap_opencv.py` times OpenCV's remap of the same frame).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec2;
use inbetween::raster::Pixmap;
use inbetween::warp::{
    Blend, BloessParams, BloessWeights, Edges, Grid, Morph, PairBlend, PairMap, PoseB, WarpSource,
    locate_in_moved_grid, warp, warp_pair,
};

#[path = "common/cpu_time.rs"]
mod cpu_time;

const W: u32 = 1920;
const H: u32 = 1080;

/// An opaque picture with detail everywhere (so no sampling shortcut applies); `shade`
/// tells the two poses apart.
fn opaque_picture(shade: u32) -> Pixmap {
    let mut data = Vec::with_capacity((W * H * 4) as usize);
    for y in 0..H {
        for x in 0..W {
            let r = (x ^ y) as u8;
            data.extend_from_slice(&[r, (x * 3 + shade) as u8, (y * 5) as u8, 255]);
        }
    }
    Pixmap::from_premultiplied(W, H, data).expect("sized")
}

/// A picture's shape field on `grid`, the source a morph samples.
fn field_source(picture: &Pixmap, grid: Grid) -> WarpSource {
    let f = inbetween::shape::shape_field(picture);
    WarpSource::shape_field((W, H), &f.colour, &f.distance, grid)
}

/// A swirl about the frame's centre plus a drift: no vertex stays put.
fn swirl(p: Vec2) -> Vec2 {
    let centre = Vec2::new(W as f32 / 2.0, H as f32 / 2.0);
    let d = p - centre;
    let angle = 0.6 * (-d.length_squared() / (500.0f32 * 500.0)).exp();
    centre + Vec2::from_angle(angle).rotate(d) + Vec2::new(3.5, -2.25)
}

fn contour_points(n: usize) -> Vec<Vec2> {
    (0..n)
        .map(|i| {
            let t = i as f32 / n as f32 * std::f32::consts::TAU;
            Vec2::new(960.0 + 900.0 * t.cos(), 540.0 + 500.0 * t.sin())
        })
        .collect()
}

fn bench_warp(c: &mut Criterion<cpu_time::ThreadCpu>) {
    let picture = opaque_picture(0);
    let grid = Grid::over_alpha(&picture, 50, 50, Grid::DEFAULT_MARGIN).expect("opaque");
    let source = WarpSource::new(&picture, grid, Edges::Transparent);
    let dst: Vec<Vec2> = grid.vertices().map(swirl).collect();
    let mut canvas = Pixmap::new(W, H);

    c.bench_function("memcpy_1080p_frame", |b| {
        b.iter(|| canvas.data_mut().copy_from_slice(black_box(picture.data())))
    });
    c.bench_function("warp_over_1080p_swirl", |b| {
        b.iter(|| warp(&source, black_box(&dst), Blend::Over(&mut canvas)))
    });

    // Pose B: another opaque picture whose grid is drawn through the same swirl after a
    // drift, so pose A's vertices lie elsewhere in B; each in-between first finds them
    // there (from a guess half a pixel off, as the layer's sampled phases give), as a
    // frame does.
    let picture_b = opaque_picture(40);
    let drift = Vec2::new(-2.5, 1.75);
    let moved_b: Vec<Vec2> = grid.vertices().map(|v| swirl(v - drift)).collect();
    let guess: Vec<Vec2> = grid.vertices().map(|v| v + drift + 0.5).collect();
    let mut at_b = guess.clone();
    let source_b = WarpSource::new(&picture_b, grid, Edges::Transparent);
    let (field_a, field_b) = (field_source(&picture, grid), field_source(&picture_b, grid));
    let maps = [
        PairMap::new(&source, &source_b, [&guess[..]]),
        PairMap::new(&field_a, &field_b, [&guess[..]]),
    ];
    let morph = Morph {
        phase: 0.5,
        out_px_per_field_px: 1.0,
        colour_tolerance: 208.0,
    };
    let blends = [
        (
            "dissolve",
            &source,
            &source_b,
            &maps[0],
            PairBlend::Dissolve { phase: 0.5 },
        ),
        (
            "morph",
            &field_a,
            &field_b,
            &maps[1],
            PairBlend::Morph(morph),
        ),
    ];
    for (name, a, b, map, blend) in blends {
        c.bench_function(&format!("inbetween_1080p_swirl_one_pass_{name}"), |bench| {
            bench.iter(|| {
                at_b.copy_from_slice(&guess);
                locate_in_moved_grid(&grid, &moved_b, black_box(&dst), &mut at_b);
                let pose_b = PoseB {
                    source: b,
                    map,
                    at: &at_b,
                };
                warp_pair(a, pose_b, black_box(&dst), blend, canvas.rows_mut())
            })
        });
    }

    let points = contour_points(1000);
    let params = BloessParams::default();
    c.bench_function("bloess_build_50x50_1000_points", |b| {
        b.iter(|| BloessWeights::build(&grid, black_box(&points), &params))
    });
    let weights = BloessWeights::build(&grid, &points, &params);
    let disp: Vec<Vec2> = points.iter().map(|p| swirl(*p) - *p).collect();
    let mut vertex_disp = vec![Vec2::ZERO; grid.vertex_count()];
    c.bench_function("bloess_apply_50x50_1000_points", |b| {
        b.iter(|| weights.apply(black_box(&disp), &mut vertex_disp))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(cpu_time::ThreadCpu);
    targets = bench_warp
}
criterion_main!(benches);

//! The warp's acceptance bench: one fully opaque 1920 x 1080 layer, a 50 x 50 grid and a
//! swirl that moves every vertex, drawn on one core (target: under 4 ms per frame), next
//! to a frame memcpy (the floor) and the BLOESS weight application and build.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec2;
use inbetween::raster::Pixmap;
use inbetween::warp::{
    AccumBuffer, Blend, BloessParams, BloessWeights, Edges, Grid, WarpSource, warp,
};

const W: u32 = 1920;
const H: u32 = 1080;

/// An opaque picture with detail everywhere (so no sampling shortcut applies).
fn opaque_picture() -> Pixmap {
    let mut data = Vec::with_capacity((W * H * 4) as usize);
    for y in 0..H {
        for x in 0..W {
            data.extend_from_slice(&[(x ^ y) as u8, (x * 3) as u8, (y * 5) as u8, 255]);
        }
    }
    Pixmap::from_premultiplied(W, H, data).expect("sized")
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

fn bench_warp(c: &mut Criterion) {
    let picture = opaque_picture();
    let grid = Grid::over_alpha(&picture, 50, 50, Grid::DEFAULT_MARGIN).expect("opaque");
    let source = WarpSource::new(&picture, grid, Edges::Transparent);
    let dst: Vec<Vec2> = grid.vertices().map(swirl).collect();
    let mut canvas = Pixmap::new(W, H);
    let mut acc = AccumBuffer::new(W, H);

    c.bench_function("memcpy_1080p_frame", |b| {
        b.iter(|| canvas.data_mut().copy_from_slice(black_box(picture.data())))
    });
    c.bench_function("warp_over_1080p_swirl", |b| {
        b.iter(|| warp(&source, black_box(&dst), Blend::Over(&mut canvas)))
    });
    c.bench_function("inbetween_1080p_swirl_two_accumulates_and_composite", |b| {
        b.iter(|| {
            acc.clear();
            warp(
                &source,
                &dst,
                Blend::Accumulate {
                    buffer: &mut acc,
                    weight: 0.5,
                },
            );
            warp(
                &source,
                &dst,
                Blend::Accumulate {
                    buffer: &mut acc,
                    weight: 0.5,
                },
            );
            acc.composite_onto(&mut canvas);
        })
    });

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

criterion_group!(benches, bench_warp);
criterion_main!(benches);

//! Automatic moving parts end to end: a two-part figure is split, matched and drawn in one
//! piece; one-part figures, unrelated poses and a part seen in one pose only render without
//! error; identical poses stay exact; the shared walk cycles find several parts, and on the
//! robot the parts its drawing shows: each accent it is painted with (the yellow eye, the pink
//! chest gem) is a part of its own in both poses, in front of the part it is painted on.

use std::process::Command;

use inbetween::parts::{FoundParts, PartSettings, find_parts};
use inbetween::prepare::PrepareSettings;
use inbetween::raster::{Pixmap, load_picture};
use inbetween::render::{PreparedScene, Renderer, View};
use testkit::{TempDir, shared_data};

#[path = "support/layer_count.rs"]
mod layer_count;
use layer_count::layers;

fn auto() -> PrepareSettings {
    PrepareSettings {
        parts: Some(PartSettings::default()),
        ..PrepareSettings::default()
    }
}

/// A red body with a blue arm beside it, the arm `arm_y` pixels down.
fn body_and_arm(arm_y: u32) -> Pixmap {
    let mut p = Pixmap::new(80, 80);
    p.fill_rect([20, 10, 50, 70], [200, 40, 40, 255]);
    p.fill_rect([50, arm_y, 58, arm_y + 30], [40, 60, 210, 255]);
    p
}

fn prepare(a: &Pixmap, b: &Pixmap) -> PreparedScene {
    PreparedScene::from_two_pictures(
        ("a.png".as_ref(), a.clone()),
        ("b.png".as_ref(), b.clone()),
        &auto(),
    )
    .expect("prepares")
}

fn draw(scene: &PreparedScene, s: f64) -> Pixmap {
    let mut out = Pixmap::new(scene.size.0, scene.size.1);
    Renderer::new().render(scene, &[s], &View::identity(scene.size), [0; 4], &mut out);
    out
}

/// Share of opaque pixels whose colour is `rgb` within 40 per channel.
fn share_of(p: &Pixmap, rgb: [u8; 3]) -> f64 {
    let opaque: Vec<&[u8]> = p.data().chunks_exact(4).filter(|px| px[3] >= 250).collect();
    let near = opaque
        .iter()
        .filter(|px| (0..3).all(|c| (px[c] as i32 - rgb[c] as i32).abs() <= 40))
        .count();
    near as f64 / opaque.len().max(1) as f64
}

#[test]
fn a_moving_arm_is_its_own_part_and_stays_one_solid_arm() {
    let (a, b) = (body_and_arm(12), body_and_arm(36));
    let scene = prepare(&a, &b);
    assert_eq!(layers(&scene), 2, "body and arm");
    let mid = draw(&scene, 0.5);
    // The arm at half way: rows 24..54, solid blue, nowhere half transparent.
    let arm = |y: u32| mid.pixel(54, y);
    for y in 28..50 {
        let [r, _, b, alpha] = arm(y);
        assert!(alpha == 255 && b > 150 && r < 90, "row {y}: {:?}", arm(y));
    }
    let ghost = mid
        .data()
        .chunks_exact(4)
        .filter(|px| (32..=223).contains(&px[3]))
        .count();
    let shown = mid.data().chunks_exact(4).filter(|px| px[3] >= 32).count();
    assert!(
        (ghost as f64) < 0.05 * shown as f64,
        "{ghost} of {shown} half transparent"
    );
    assert!(share_of(&mid, [200, 40, 40]) > 0.6);
}

#[test]
fn identical_poses_stay_exact_with_automatic_parts() {
    let a = body_and_arm(20);
    let scene = prepare(&a, &a);
    for s in [0.0, 0.5, 1.0] {
        let got = draw(&scene, s);
        assert_eq!(got.data(), a.data(), "phase {s}");
    }
}

#[test]
fn one_part_unrelated_poses_and_a_part_in_one_pose_render() {
    let mut one = Pixmap::new(40, 40);
    one.fill_rect([5, 5, 30, 35], [90, 90, 90, 255]);
    let mut shifted = Pixmap::new(40, 40);
    shifted.fill_rect([9, 5, 34, 35], [90, 90, 90, 255]);
    let scene = prepare(&one, &shifted);
    assert_eq!(layers(&scene), 1, "one colour, one part");
    assert!(share_of(&draw(&scene, 0.5), [90, 90, 90]) > 0.9);

    let mut stranger = Pixmap::new(80, 80);
    stranger.fill_rect([0, 60, 80, 80], [20, 220, 20, 255]);
    stranger.fill_rect([30, 0, 34, 60], [250, 250, 250, 255]);
    let scene = prepare(&body_and_arm(12), &stranger);
    let mid = draw(&scene, 0.5);
    assert!(mid.data().chunks_exact(4).any(|px| px[3] > 0));

    // A green hand only in pose B, attached to the arm.
    let mut b = body_and_arm(36);
    b.fill_rect([58, 56, 66, 66], [30, 200, 60, 255]);
    let scene = prepare(&body_and_arm(12), &b);
    assert_eq!(layers(&scene), 2, "the hand is no part of its own");
    let end = draw(&scene, 1.0);
    assert!(
        share_of(&end, [30, 200, 60]) > 0.02,
        "pose B shows its hand"
    );
}

#[test]
fn the_render_command_splits_the_shared_walks_into_parts() {
    let Some(data) = shared_data() else { return };
    let dir = data.join("registry/toon/robot");
    let [a, b] = [0, 2].map(|i| dir.join(format!("robot_walk{i}.png")));
    let scene = PreparedScene::from_two_pictures(
        (&a, load_picture(&a).unwrap()),
        (&b, load_picture(&b).unwrap()),
        &auto(),
    )
    .unwrap();
    assert!(layers(&scene) >= 4, "{} parts", layers(&scene));
    let tmp = TempDir::new("auto-parts").unwrap();
    let out = tmp.path().join("mid.png");
    let status = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(["render", "--parts", "auto", "--debug", "-o"])
        .arg(&out)
        .args([&a, &b])
        .status()
        .unwrap();
    assert!(status.success());
    let mid = load_picture(&out).unwrap();
    assert_eq!((mid.width(), mid.height()), (96, 128));
}

/// Issue 26 finding 4: a picture of colour noise (thousands of one-pixel regions) took
/// 20-130 s and 1.5 GB at 128 x 128 (256 x 256 aborted); regions are now capped per
/// picture and the split is linear in pixels.
#[test]
fn colour_noise_renders_with_automatic_parts_in_bounded_time() {
    let tmp = TempDir::new("auto-parts-noise").unwrap();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let [a, b] = ["a.png", "b.png"].map(|name| {
        let mut p = Pixmap::new(192, 192);
        for px in p.data_mut().chunks_exact_mut(4) {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let bits = (state >> 33).to_le_bytes();
            px.copy_from_slice(&[bits[0], bits[1], bits[2], 255]);
        }
        let path = tmp.path().join(name);
        p.save_png(&path).unwrap();
        path
    });
    let out = tmp.path().join("mid.png");
    let started = std::time::Instant::now();
    let status = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(["render", "--parts", "auto", "-o"])
        .arg(&out)
        .args([&a, &b])
        .status()
        .unwrap();
    let took = started.elapsed();
    assert!(status.success());
    assert!(took.as_secs_f64() < 15.0, "took {took:?}");
    let mid = load_picture(&out).unwrap();
    assert!(mid.data().chunks_exact(4).any(|px| px[3] > 0));
}

/// The robot's accents, read from the drawing itself: it is painted in cool blues and greys,
/// and its accents are warm (red above blue by 40). Each 4-connected run of 20 or more warm
/// pixels is one accent: in both walk poses there are two, the yellow eye in the head and the
/// pink gem on the chest.
fn accents(p: &Pixmap) -> Vec<Vec<(u32, u32)>> {
    let (w, h) = (p.width(), p.height());
    let warm = |x: u32, y: u32| {
        let [r, _, b, a] = p.pixel(x, y);
        a >= 128 && r as i32 > b as i32 + 40
    };
    let mut seen = vec![false; (w * h) as usize];
    let mut found = Vec::new();
    for y0 in 0..h {
        for x0 in 0..w {
            if seen[(y0 * w + x0) as usize] || !warm(x0, y0) {
                continue;
            }
            seen[(y0 * w + x0) as usize] = true;
            let (mut run, mut stack) = (Vec::new(), vec![(x0, y0)]);
            while let Some((x, y)) = stack.pop() {
                run.push((x, y));
                for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let (nx, ny) = (nx as u32, ny as u32);
                    if !seen[(ny * w + nx) as usize] && warm(nx, ny) {
                        seen[(ny * w + nx) as usize] = true;
                        stack.push((nx, ny));
                    }
                }
            }
            if run.len() >= 20 {
                found.push(run);
            }
        }
    }
    found
}

/// The part whose label is at `(x, y)` of pose `pose`, if any.
fn part_at(found: &FoundParts, pose: usize, x: u32, y: u32) -> Option<usize> {
    let [r, g, _, a] = found.labels[pose].pixel(x, y);
    (a > 0).then(|| r as usize + 256 * g as usize - 1)
}

/// The part holding most of `pixels` in pose `pose`, and the share it holds.
fn main_part(found: &FoundParts, pose: usize, pixels: &[(u32, u32)]) -> (usize, f64) {
    let mut count = vec![0usize; found.count];
    for &(x, y) in pixels {
        if let Some(k) = part_at(found, pose, x, y) {
            count[k] += 1;
        }
    }
    let (k, n) = count.iter().enumerate().max_by_key(|(_, n)| **n).unwrap();
    (k, *n as f64 / pixels.len().max(1) as f64)
}

/// The pixels of part `k` in pose `pose`.
fn part_pixels(found: &FoundParts, pose: usize, k: usize) -> usize {
    let labels = &found.labels[pose];
    (0..labels.height())
        .flat_map(|y| (0..labels.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| part_at(found, pose, x, y) == Some(k))
        .count()
}

/// The opaque pixels two or three pixels (Chebyshev) outside `run`: what it is painted on.
fn surround(p: &Pixmap, run: &[(u32, u32)]) -> Vec<(u32, u32)> {
    let (x0, x1) = run
        .iter()
        .fold((u32::MAX, 0), |(a, b), &(x, _)| (a.min(x), b.max(x)));
    let (y0, y1) = run
        .iter()
        .fold((u32::MAX, 0), |(a, b), &(_, y)| (a.min(y), b.max(y)));
    let mut ring = Vec::new();
    for y in y0.saturating_sub(3)..=(y1 + 3).min(p.height() - 1) {
        for x in x0.saturating_sub(3)..=(x1 + 3).min(p.width() - 1) {
            let d = run
                .iter()
                .map(|&(u, v)| u.abs_diff(x).max(v.abs_diff(y)))
                .min()
                .unwrap();
            if (2..=3).contains(&d) && p.pixel(x, y)[3] >= 128 {
                ring.push((x, y));
            }
        }
    }
    ring
}

fn robot_parts(data: &std::path::Path) -> ([Pixmap; 2], FoundParts) {
    let dir = data.join("registry/toon/robot");
    let pictures = [0, 2].map(|i| load_picture(&dir.join(format!("robot_walk{i}.png"))).unwrap());
    // Both walk poses are 96 x 128, so pose B sits on pose A unshifted.
    let found = find_parts(
        [&pictures[0], &pictures[1]],
        glam::Vec2::ZERO,
        &PartSettings::default(),
    )
    .expect("the robot has parts");
    (pictures, found)
}

#[test]
fn each_accent_of_the_robot_is_a_part_of_its_own_in_both_poses() {
    let Some(data) = shared_data() else { return };
    let (pictures, found) = robot_parts(&data);
    let mut parts = Vec::new();
    for (pose, picture) in pictures.iter().enumerate() {
        let accents = accents(picture);
        assert_eq!(accents.len(), 2, "pose {pose}: the eye and the gem");
        for run in &accents {
            let (k, share) = main_part(&found, pose, run);
            let purity = (share * run.len() as f64) / part_pixels(&found, pose, k) as f64;
            eprintln!(
                "pose {pose}: accent of {} px at {:?}: part {k} holds {:.0} % of it and is {:.0} % \
                 accent",
                run.len(),
                run[0],
                100.0 * share,
                100.0 * purity
            );
            assert!(
                share >= 0.8,
                "pose {pose}: the accent is one part ({share})"
            );
            assert!(
                purity >= 0.8,
                "pose {pose}: the part is the accent ({purity})"
            );
            parts.push(k);
        }
    }
    // Runs are found top to bottom, so the eye comes first in both poses: the same part in
    // each (the match), and the eye and the gem two parts.
    assert_eq!(parts[..2], parts[2..], "matched between the poses");
    assert_ne!(parts[0], parts[1], "the eye and the gem are two parts");
}

/// An accent painted inside another part can only be seen if it is in front of it, so the
/// painter's order must put it later. The eye and its socket do not move apart between the
/// poses, so no part covers the other; the evidence is the outline: the eye is enclosed by
/// what it is painted on in both poses (`parts::depth`'s enclosure votes).
#[test]
fn each_accent_of_the_robot_is_in_front_of_what_it_is_painted_on() {
    let Some(data) = shared_data() else { return };
    let (pictures, found) = robot_parts(&data);
    let place = |k: usize| found.order.iter().position(|&o| o == k).unwrap();
    for (pose, picture) in pictures.iter().enumerate() {
        for run in accents(picture) {
            let (accent, _) = main_part(&found, pose, &run);
            let ring: Vec<(u32, u32)> = surround(picture, &run)
                .into_iter()
                .filter(|&(x, y)| part_at(&found, pose, x, y) != Some(accent))
                .collect();
            let (under, _) = main_part(&found, pose, &ring);
            eprintln!(
                "pose {pose}: accent part {accent} at place {}, painted on part {under} at place {}",
                place(accent),
                place(under)
            );
            assert!(place(accent) > place(under), "pose {pose}: accent in front");
        }
    }
}

//! Automatic moving parts end to end: a two-part figure is split, matched and drawn in one
//! piece; one-part figures, unrelated poses and a part seen in one pose only render without
//! error; identical poses stay exact; the shared walk cycles find several parts.

use std::process::Command;

use inbetween::parts::PartSettings;
use inbetween::raster::{Pixmap, load_picture};
use inbetween::render::{PrepareSettings, PreparedActor, PreparedScene, Renderer, View};
use testkit::{TempDir, shared_data};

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

fn layers(scene: &PreparedScene) -> usize {
    scene
        .actors
        .iter()
        .map(|a| match a {
            PreparedActor::Character(c) => c.layers.len(),
            PreparedActor::Prop(_) => 0,
        })
        .sum()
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

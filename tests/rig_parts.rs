//! `--parts rig` on inputs it cannot read a rig from: a one-part figure and a figure with
//! no two legs fall back to the whole figure (with one log line) and render at every
//! phase; poses of two different characters render too.

use std::process::Command;

use inbetween::prepare::PrepareSettings;
use inbetween::raster::{Pixmap, load_picture};
use inbetween::render::{PreparedScene, Renderer, View};
use testkit::{TempDir, shared_data};

#[path = "support/layer_count.rs"]
mod layer_count;
use layer_count::layers;

fn rig() -> PrepareSettings {
    PrepareSettings {
        rig: true,
        ..PrepareSettings::default()
    }
}

fn prepare(a: &Pixmap, b: &Pixmap) -> PreparedScene {
    PreparedScene::from_two_pictures(
        ("a.png".as_ref(), a.clone()),
        ("b.png".as_ref(), b.clone()),
        &rig(),
    )
    .expect("prepares")
}

/// Opaque pixels (alpha >= 128) of the in-between at each of eleven phases.
fn opaque_at_every_phase(scene: &PreparedScene) -> Vec<usize> {
    (0..=10)
        .map(|k| {
            let mut out = Pixmap::new(scene.size.0, scene.size.1);
            let view = View::identity(scene.size);
            Renderer::new().render(scene, &[k as f64 / 10.0], &view, [0; 4], &mut out);
            out.data().chunks_exact(4).filter(|px| px[3] >= 128).count()
        })
        .collect()
}

/// A disc of one colour, `r` pixels across, outlined in ink.
fn disc(r: f32) -> Pixmap {
    let mut p = Pixmap::new(64, 64);
    for y in 0..64u32 {
        for x in 0..64u32 {
            let d = ((x as f32 - 32.0).powi(2) + (y as f32 - 32.0).powi(2)).sqrt();
            if d <= r {
                let c = if d > r - 2.0 {
                    [20, 20, 30, 255]
                } else {
                    [200, 60, 40, 255]
                };
                p.fill_rect([x, y, x + 1, y + 1], c);
            }
        }
    }
    p
}

#[test]
fn a_one_part_figure_falls_back_to_the_whole_figure_and_renders_at_every_phase() {
    let scene = prepare(&disc(20.0), &disc(24.0));
    assert_eq!(layers(&scene), 1);
    let areas = opaque_at_every_phase(&scene);
    // The disc grows from about pi 20^2 to pi 24^2, never vanishing on the way.
    assert!(areas.iter().all(|&a| a > 1_000), "{areas:?}");
    assert!(areas[10] > areas[0], "{areas:?}");
}

#[test]
fn a_figure_without_a_skeleton_to_read_falls_back_with_one_log_line() {
    // A bar lying down has no two feet below a head.
    let mut bar = Pixmap::new(90, 40);
    bar.fill_rect([5, 14, 85, 26], [20, 20, 30, 255]);
    bar.fill_rect([7, 16, 83, 24], [40, 60, 190, 255]);
    let scene = prepare(&bar, &bar);
    assert_eq!(layers(&scene), 1);
    assert!(opaque_at_every_phase(&scene).iter().all(|&a| a > 500));
    let tmp = TempDir::new("rig-parts-bar").unwrap();
    let (a, out) = (tmp.path().join("bar.png"), tmp.path().join("mid.png"));
    bar.save_png(&a).unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(["render", "--parts", "rig", "--motion", "rigid", "-v", "-o"])
        .arg(&out)
        .args([&a, &a])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let said = stderr
        .lines()
        .filter(|l| l.contains("no rig found"))
        .count();
    assert_eq!(said, 1, "{stderr}");
    assert!(load_picture(&out).is_ok());
}

#[test]
fn poses_of_two_different_characters_render_with_rig_parts() {
    let Some(data) = shared_data() else { return };
    let toon = data.join("registry/toon");
    let a = toon.join("robot/robot_walk0.png");
    let b = toon.join("zombie/zombie_walk2.png");
    let scene = PreparedScene::from_two_pictures(
        (&a, load_picture(&a).unwrap()),
        (&b, load_picture(&b).unwrap()),
        &rig(),
    )
    .expect("prepares");
    let areas = opaque_at_every_phase(&scene);
    assert!(areas.iter().all(|&a| a > 1_000), "{areas:?}");
}

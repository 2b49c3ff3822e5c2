//! The crowd that `inbetween bench scenes/crowd/scene.toml` and `cargo bench --bench crowd`
//! measure is issue 29's: twelve walkers sharing one pair of poses at scale 3, six per row
//! at x = 60 + 300 k on rows y = 150 and 600, `variation = 1`, period 0.8, four swaying
//! bushes behind them, on a 1920 x 1080 canvas; and every walker is drawn.

use std::path::Path;

use inbetween::prepare::PrepareSettings;
use inbetween::raster::Pixmap;
use inbetween::render::{PreparedScene, Renderer, View};
use inbetween::scene::{ActorKind, Scene};

fn crowd() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/crowd/scene.toml");
    inbetween::scene::load(&path).expect("scenes/crowd/scene.toml loads")
}

#[test]
fn the_crowd_is_the_issues_scene() {
    let scene = crowd();
    assert_eq!(scene.size, [1920, 1080]);
    let (bushes, walkers) = scene.actors.split_at(4);
    for bush in bushes {
        let ActorKind::Prop(prop) = &bush.kind else {
            panic!("{} is not a prop", bush.name);
        };
        assert!(prop.sway.is_some(), "{} sways", bush.name);
        assert!(prop.picture.ends_with("bush.png"));
    }
    assert_eq!(walkers.len(), 12);
    for (k, walker) in walkers.iter().enumerate() {
        let ActorKind::Character(c) = &walker.kind else {
            panic!("{} is not a character", walker.name);
        };
        let expected_at = [
            60.0 + 300.0 * (k % 6) as f32,
            if k < 6 { 150.0 } else { 600.0 },
        ];
        assert_eq!(walker.at.to_array(), expected_at, "{}", walker.name);
        assert_eq!(walker.scale, 3.0);
        assert_eq!((c.period, c.variation), (0.8, 1.0), "{}", walker.name);
        let names: Vec<_> = c
            .poses
            .iter()
            .map(|p| p.file_name().unwrap().to_owned())
            .collect();
        assert_eq!(
            names,
            ["maleAdventurer_walk0.png", "maleAdventurer_walk2.png"]
        );
    }
}

#[test]
fn every_walker_of_the_crowd_is_drawn_mid_stride() {
    let scene = crowd();
    let prepared = PreparedScene::prepare(&scene, &PrepareSettings::default()).unwrap();
    let poses: Vec<f64> = (0..16).map(|i| if i < 4 { 0.05 } else { 0.5 }).collect();
    let mut out = Pixmap::new(1920, 1080);
    let view = View::identity(prepared.size);
    Renderer::parallel().render(&prepared, &poses, &view, [0, 0, 0, 255], &mut out);
    let background = out.pixel(1919, 1079);
    for k in 0..12u32 {
        let (x0, y0) = (60 + 300 * (k % 6), if k < 6 { 150 } else { 600 });
        // The walker's 288 x 384 box, its upper half (where no bush stands).
        let drawn = (y0..y0 + 192)
            .flat_map(|y| (x0..x0 + 288).map(move |x| (x, y)))
            .filter(|&(x, y)| out.pixel(x, y) != background)
            .count();
        assert!(drawn > 10_000, "walker {k}: {drawn} pixels drawn");
    }
}

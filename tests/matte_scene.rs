//! A painting without alpha brought to life: Bruegel's "The Harvesters" with its big tree
//! cut out by the scene's automatic matte, swaying about its trunk over the clean plate
//! that preparation inpainted behind it.
//!
//! The painting is copied into a temporary scene folder at run time (scene paths stay
//! inside their folder, and files from `public/` never enter the project). With
//! `INBETWEEN_DEMO_OUT=DIR` the rest frame, a swayed frame and the plate are also written
//! to `DIR` to look at.

use std::path::Path;

use inbetween::matte::MattedPictures;
use inbetween::prepare::PrepareSettings;
use inbetween::raster::{Pixmap, load_picture};
use inbetween::render::{PreparedScene, Renderer, View};
use inbetween::scene;
use testkit::{TempDir, shared_data};

/// The tree: the rectangle around it and the pivot at its trunk (picture pixels).
const SCENE: &str = r#"
[scene]
size = [1165, 859]
background = "harvesters.jpeg"

[[actor]]
name = "tree"
picture = "harvesters.jpeg"
at = [0, 0]
matte = { rect = [400, 0, 560, 690] }
sway = { pivot = [752, 410], amplitude_deg = 3, length_m = 8, damping = 0.05 }
"#;

/// Mean absolute channel difference between two same-size pictures over pixels `keep`.
fn mean_diff(a: &Pixmap, b: &Pixmap, keep: impl Fn(u32, u32) -> bool) -> f64 {
    let (mut sum, mut n) = (0u64, 0u64);
    for y in 0..a.height() {
        for x in 0..a.width() {
            if keep(x, y) {
                let (p, q) = (a.pixel(x, y), b.pixel(x, y));
                sum += (0..3).map(|c| p[c].abs_diff(q[c]) as u64).sum::<u64>();
                n += 3;
            }
        }
    }
    sum as f64 / n.max(1) as f64
}

fn save_for_a_look(name: &str, p: &Pixmap) {
    if let Some(dir) = std::env::var_os("INBETWEEN_DEMO_OUT") {
        p.save_png(&Path::new(&dir).join(name))
            .expect("demo frame written");
    }
}

#[test]
fn the_harvesters_tree_sways_over_its_clean_plate() {
    let Some(data) = shared_data() else {
        return;
    };
    let dir = TempDir::new("harvesters").unwrap();
    std::fs::copy(
        data.join("public/paintings/harvesters.jpeg"),
        dir.path().join("harvesters.jpeg"),
    )
    .unwrap();
    let scene_path = dir.path().join("scene.toml");
    std::fs::write(&scene_path, SCENE).unwrap();
    let scene = scene::load(&scene_path).expect("the scene loads");
    let prepared =
        PreparedScene::prepare(&scene, &PrepareSettings::default()).expect("the scene prepares");

    let painting = load_picture(&dir.path().join("harvesters.jpeg")).unwrap();
    let (w, h) = (painting.width(), painting.height());
    let view = View::identity((w, h));
    let mut renderer = Renderer::new();
    let mut rest = Pixmap::new(w, h);
    let mut swayed = Pixmap::new(w, h);
    renderer.render(&prepared, &[0.0], &view, [0, 0, 0, 0], &mut rest);
    let theta = 3.0f64.to_radians();
    renderer.render(&prepared, &[theta], &view, [0, 0, 0, 0], &mut swayed);
    save_for_a_look("harvesters_rest.png", &rest);
    save_for_a_look("harvesters_swayed.png", &swayed);

    // The cut-out over its plate is the painting again.
    let at_rest = mean_diff(&rest, &painting, |_, _| true);
    assert!(
        at_rest < 1.5,
        "rest frame differs from the painting by {at_rest:.2}"
    );
    // No hole: every pixel of the swayed frame is opaque.
    let holes = swayed.data().chunks_exact(4).filter(|p| p[3] < 255).count();
    assert_eq!(
        holes, 0,
        "{holes} pixels of the swayed frame are not opaque"
    );
    // The tree moved: its crown differs from the painting...
    let crown = mean_diff(&swayed, &painting, |x, y| {
        (430..940).contains(&x) && y < 300
    });
    assert!(crown > 6.0, "the crown hardly moved: {crown:.2}");
    // ...and nothing else did (no smear outside the reach of the sway).
    let elsewhere = mean_diff(&swayed, &painting, |x, y| x < 380 || y > 720);
    assert!(
        elsewhere < 0.5,
        "the sway changed pixels far from the tree: {elsewhere:.2}"
    );

    // The plate under the tree holds no tree: where the cut-out was opaque, the plate
    // differs from the painting.
    let matted = MattedPictures::build(&scene).unwrap();
    let cut = matted.picture(0, 0).expect("the tree was matted");
    let plate = matted.clean_plate(
        &scene,
        &dir.path().join("harvesters.jpeg"),
        painting.clone(),
    );
    save_for_a_look("harvesters_plate.png", &plate);
    let under = mean_diff(&plate, &painting, |x, y| cut.alpha(x, y) == 255);
    assert!(under > 10.0, "the plate still shows the tree: {under:.2}");
}

#[test]
fn the_shipped_cat_scene_tilts_her_face_over_its_clean_plate() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/chelsea");
    let scene = scene::load(&dir.join("scene.toml")).expect("the shipped scene loads");
    let prepared =
        PreparedScene::prepare(&scene, &PrepareSettings::default()).expect("it prepares");
    let photo = load_picture(&dir.join("chelsea.png")).unwrap();
    let (w, h) = (photo.width(), photo.height());
    let view = View::identity((w, h));
    let mut renderer = Renderer::new();
    let mut rest = Pixmap::new(w, h);
    let mut tilted = Pixmap::new(w, h);
    renderer.render(&prepared, &[0.0], &view, [0, 0, 0, 0], &mut rest);
    renderer.render(
        &prepared,
        &[4.0f64.to_radians()],
        &view,
        [0, 0, 0, 0],
        &mut tilted,
    );
    save_for_a_look("chelsea_tilted.png", &tilted);
    let at_rest = mean_diff(&rest, &photo, |_, _| true);
    assert!(
        at_rest < 1.5,
        "rest frame differs from the photo by {at_rest:.2}"
    );
    let holes = tilted.data().chunks_exact(4).filter(|p| p[3] < 255).count();
    assert_eq!(
        holes, 0,
        "{holes} pixels of the tilted frame are not opaque"
    );
    // The eyes (high on the face, far from the pivot) moved.
    let eyes = mean_diff(&tilted, &photo, |x, y| {
        (130..350).contains(&x) && (80..160).contains(&y)
    });
    assert!(eyes > 5.0, "the face hardly moved: {eyes:.2}");
}

/// A toon frame composited onto an opaque ground: a picture with no alpha to matte.
fn opaque_toon(path: &Path, out: &Path) {
    let sprite = inbetween::raster::load_straight_rgba(path).expect("sprite loads");
    let (w, h) = (sprite.width() + 40, sprite.height() + 40);
    let mut data = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            let ground = [
                70.0 + (x % 7) as f32 * 3.0,
                110.0,
                160.0 - (y % 5) as f32 * 4.0,
            ];
            let s = if (20..w - 20).contains(&x) && (20..h - 20).contains(&y) {
                sprite.get_pixel(x - 20, y - 20).0
            } else {
                [0; 4]
            };
            let a = s[3] as f32 / 255.0;
            for c in 0..3 {
                data.push((a * s[c] as f32 + (1.0 - a) * ground[c]).round() as u8);
            }
            data.push(255);
        }
    }
    Pixmap::from_premultiplied(w, h, data)
        .unwrap()
        .save_png(out)
        .unwrap();
}

#[test]
fn a_character_without_alpha_gets_mattes_and_an_aligned_skeleton() {
    let Some(data) = shared_data() else {
        return;
    };
    let dir = TempDir::new("matte-character").unwrap();
    let toon = data.join("registry/toon/robot");
    opaque_toon(&toon.join("robot_walk0.png"), &dir.path().join("a.png"));
    opaque_toon(&toon.join("robot_walk2.png"), &dir.path().join("b.png"));
    let scene_path = dir.path().join("scene.toml");
    std::fs::write(
        &scene_path,
        "[scene]\nsize = [136, 168]\n\n[[actor]]\nname = \"robot\"\nposes = [\"a.png\", \"b.png\"]\n\
         at = [0, 0]\nmatte = { rect = [10, 10, 116, 148], skeleton = \"biped\" }\n",
    )
    .unwrap();
    let scene = scene::load(&scene_path).expect("the scene loads");
    let matted = MattedPictures::build(&scene).expect("both poses matte");
    let skeleton = matted.skeleton(0).expect("the biped fits both mattes");
    assert!(skeleton.joints.iter().any(|(n, _)| n == "head"));
    // The cut-outs are the robot: opaque at its middle, transparent in the corners.
    let cut = matted.picture(0, 0).unwrap();
    assert_eq!(cut.alpha(2, 2), 0);
    assert_eq!(cut.alpha(68, 84), 255);
    let prepared =
        PreparedScene::prepare(&scene, &PrepareSettings::default()).expect("it prepares");
    let mut frame = Pixmap::new(136, 168);
    Renderer::new().render(
        &prepared,
        &[0.5],
        &View::identity((136, 168)),
        [0, 0, 0, 0],
        &mut frame,
    );
    let opaque = frame.data().chunks_exact(4).filter(|p| p[3] >= 128).count();
    let truth = (0..cut.height())
        .flat_map(|y| (0..cut.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| cut.alpha(x, y) >= 128)
        .count();
    // The morph of these two mattes shrinks the robot (the walk frames' limbs double up):
    // 0.84 of the matte's area with the mattes of smoothness 10 and a 2-pixel soft edge,
    // 0.79 with today's (closer to the true alpha: IoU 0.959 and 0.963 against 0.947 and
    // 0.953). The bound is on the in-between being the robot, not on the morph's quality.
    assert!(
        opaque as f64 > 0.75 * truth as f64 && (opaque as f64) < 1.25 * truth as f64,
        "the in-between covers {opaque} px, the matte {truth}"
    );
}

//! Fuzz targets for every loader of user files: scene, retarget and show TOML, pictures
//! (PNG through the picture loader), BVH, the model file (key-motion components and stored
//! series) and CSV. Each target mutates a valid seed input, randomly (byte flips,
//! insertions, deletions, duplicated runs) and structure-aware (a number or value replaced
//! by an extreme: huge, tiny, negative, NaN, empty), and feeds it to the loader and the
//! stage after it. A case passes when the loader returns, `Ok` or an error, within 5 s; a
//! panic or a slower case fails the target and proptest prints the minimal input.
//!
//! Four more targets feed the stages behind those loaders hostile content: `new` on mutated
//! pose pictures, `--parts auto` and line art on mutated pixels (colour noise, thin
//! strokes), and a scene whose character's `path` reads a mutated CSV.
//!
//! CI runs `FUZZ_CASES` cases per target (default 300, so 3,600 in all over 12 fuzz runs). A deeper run:
//! `FUZZ_CASES=10000 cargo test --release --test fuzz_loaders -- --nocapture`.

use std::path::Path;
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use glam::Vec2;
use image::ImageEncoder as _;
use inbetween::author::new_scene::{self, CutOut, NewScene};
use inbetween::content::scene::motion::scene_motions;
use inbetween::content::show::ShowLoader;
use inbetween::content::test_pattern::TestPatternLoader;
use inbetween::keymotion::file::{FitSummary, FittedComponent, InputHasher, KeyMotionModel};
use inbetween::keymotion::{ClosedSpline, Interpolation, KeyMotions};
use inbetween::parts::PartSettings;
use inbetween::prepare::PrepareSettings;
use inbetween::raster::{Pixmap, decode_straight_rgba};
use inbetween::render::PreparedScene;
use inbetween::runtime::Loader;
use inbetween::scene::retarget_file::parse_retargets;
use inbetween::style::bvh;
use inbetween::style::prepared::Prepared;
use inbetween::style::values::StyleKind;
use inbetween::trajectory::{ArmaModel, StoredSeries, load_series, read_csv_column, store_series};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use testkit::{TempDir, palette_png};

/// The longest a case may take.
const CASE_LIMIT: Duration = Duration::from_secs(5);

fn cases() -> u32 {
    std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300)
}

/// Values a structure-aware mutation puts in place of a number.
const EXTREMES: [&str; 16] = [
    "0",
    "-1",
    "1e300",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "4294967296",
    "18446744073709551616",
    "-9223372036854775809",
    "3.4e38",
    "65537",
    "\"\"",
    "[]",
    "{}",
    "999999999999",
];

/// One edit of the seed.
#[derive(Debug, Clone)]
enum Mutation {
    Flip { at: usize, byte: u8 },
    Insert { at: usize, byte: u8 },
    Delete { at: usize, len: usize },
    Duplicate { at: usize, len: usize },
    Extreme { nth_number: usize, value: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Mutation::Flip { at, byte }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Mutation::Insert { at, byte }),
        (any::<usize>(), 1usize..64).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (any::<usize>(), 1usize..256).prop_map(|(at, len)| Mutation::Duplicate { at, len }),
        (any::<usize>(), 0..EXTREMES.len())
            .prop_map(|(nth_number, value)| Mutation::Extreme { nth_number, value }),
    ]
}

/// Byte ranges of the numbers in `bytes` (runs of digits, with sign, point and exponent).
fn numbers(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() {
            let start = if i > 0 && bytes[i - 1] == b'-' {
                i - 1
            } else {
                i
            };
            let mut end = i;
            while end < bytes.len()
                && (bytes[end].is_ascii_digit() || matches!(bytes[end], b'.' | b'e' | b'E' | b'-'))
            {
                end += 1;
            }
            out.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    out
}

fn apply(seed: &[u8], edits: &[Mutation]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for m in edits {
        let at = |i: usize, len: usize| if len == 0 { 0 } else { i % len };
        match *m {
            Mutation::Flip { at: i, byte } if !b.is_empty() => {
                let i = at(i, b.len());
                b[i] ^= byte.max(1);
            }
            Mutation::Insert { at: i, byte } => {
                let i = at(i, b.len() + 1);
                b.insert(i, byte);
            }
            Mutation::Delete { at: i, len } if !b.is_empty() => {
                let i = at(i, b.len());
                b.drain(i..(i + len).min(b.len()));
            }
            Mutation::Duplicate { at: i, len } if !b.is_empty() && b.len() < 1 << 22 => {
                let i = at(i, b.len());
                let run = b[i..(i + len).min(b.len())].to_vec();
                b.splice(i..i, run);
            }
            Mutation::Extreme { nth_number, value } => {
                let spans = numbers(&b);
                if !spans.is_empty() {
                    let (s, e) = spans[nth_number % spans.len()];
                    b.splice(s..e, EXTREMES[value].bytes());
                }
            }
            _ => {}
        }
    }
    b
}

/// Runs `target` on `cases()` mutations of `seed`; fails on a panic or a slow case.
fn fuzz(name: &str, seed: &[u8], target: impl Fn(&[u8])) {
    let mut runner = TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    });
    let slowest = std::cell::Cell::new(Duration::ZERO);
    let result = runner.run(&prop::collection::vec(mutation(), 1..6), |edits| {
        let input = apply(seed, &edits);
        let started = Instant::now();
        target(&input);
        let took = started.elapsed();
        slowest.set(slowest.get().max(took));
        prop_assert!(took < CASE_LIMIT, "a case took {took:?}");
        Ok(())
    });
    println!(
        "fuzz {name}: {} cases, slowest {:.1} ms: {}",
        cases(),
        slowest.get().as_secs_f64() * 1e3,
        if result.is_ok() { "ok" } else { "FAILED" }
    );
    if let Err(e) = result {
        panic!("fuzz target {name}: {e}");
    }
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn write_blob(path: &Path, w: u32, h: u32) {
    let mut data = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            let inside = x > w / 4 && x < 3 * w / 4 && y > h / 4 && y < 3 * h / 4;
            data.extend_from_slice(&[200, 80, 40, if inside { 255 } else { 0 }]);
        }
    }
    image::save_buffer(path, &data, w, h, image::ColorType::Rgba8).unwrap();
}

const SCENE: &str = r##"[scene]
size = [96, 64]
fps = 30
seed = 7
background_color = "#102030"

[[actor]]
name = "blob"
poses = ["a.png", "b.png"]
at = [10, 10]
scale = 1.0
period = 1.5

[actor.skeleton]
joints = { top = [[20, 12], [21, 12]], foot = [[20, 28], [22, 28]] }
bones = [["top", "foot"]]

[[actor]]
name = "bush"
picture = "p.png"
at = [50, 10]
sway = { pivot = [20, 30], amplitude_deg = 5, length_m = 1.5, damping = 0.05 }
"##;

/// A scene folder with the seed's pictures, shared by the targets that need one.
fn folder() -> &'static Path {
    static DIR: OnceLock<TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = TempDir::new("fuzz").unwrap();
        for name in ["a.png", "b.png", "p.png"] {
            write_blob(&d.path().join(name), 40, 40);
        }
        std::fs::write(d.path().join("sway.csv"), CSV).unwrap();
        std::fs::write(d.path().join("intro.toml"), "[test_pattern]\n").unwrap();
        d
    })
    .path()
}

#[test]
fn fuzz_scene_files() {
    let path = folder().join("scene.toml");
    fuzz("scene", SCENE.as_bytes(), |bytes| {
        let Ok(scene) = inbetween::scene::parse(&path, &text(bytes)) else {
            return;
        };
        if inbetween::scene::check_memory(&scene, 256 << 20).is_err() {
            return;
        }
        if let Ok(prepared) = PreparedScene::prepare(&scene, &PrepareSettings::default()) {
            let _ = scene_motions(&scene, &prepared, &[]);
        }
    });
}

const RETARGET: &str = r#"[flowers]
component = ["a", "b"]
source = "pendulum"
amplitude_deg = 10
length_m = 0.5
damping = 0.3
seed = 11
bend = 1.5
reach = 30

[bush]
component = "bush"
source = "sway.csv"
column = "theta_deg"
pivot = [64, 127]

[grass]
component = "grass"
source = "barma:grass"
noise = 0.5
"#;

#[test]
fn fuzz_retarget_files() {
    let path = folder().join("retarget.toml");
    fuzz("retarget", RETARGET.as_bytes(), |bytes| {
        let _ = parse_retargets(&path, &text(bytes));
    });
}

const SHOW: &str = r#"loop = true
[[show]]
file = "intro.toml"
seconds = 10
transition = "crossfade"
transition_seconds = 1.0
[[show]]
file = "intro.toml"
seconds = 30
"#;

#[test]
fn fuzz_show_files() {
    let path = folder().join("show.toml");
    fuzz("show", SHOW.as_bytes(), |bytes| {
        let mut loader = ShowLoader::new(TestPatternLoader, 30);
        if let Ok(show) = loader.parse(&path, bytes) {
            // The frame arithmetic of a loaded show holds for any frame number.
            for n in [0, 1, show.total_frames(), u64::MAX] {
                let _ = show.locate(n);
            }
        }
    });
}

#[test]
fn fuzz_pictures() {
    let mut rgba = Vec::new();
    let pixels: Vec<u8> = (0..8 * 6 * 4).map(|i| (i * 37 % 251) as u8).collect();
    image::codecs::png::PngEncoder::new(&mut rgba)
        .write_image(&pixels, 8, 6, image::ExtendedColorType::Rgba8)
        .unwrap();
    let path = Path::new("fuzz.png");
    for (name, seed) in [
        ("png rgba", rgba),
        ("png palette", palette_png(&[255, 0, 0, 0, 255, 0])),
    ] {
        fuzz(name, &seed, |bytes| {
            let _ = decode_straight_rgba(path, bytes);
        });
    }
}

const BVH: &str = "HIERARCHY
ROOT Hips
{
OFFSET 0 0 0
CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
JOINT Chest
{
OFFSET 0 10 0
CHANNELS 3 Zrotation Xrotation Yrotation
JOINT Head
{
OFFSET 0 10 0
CHANNELS 3 Zrotation Xrotation Yrotation
End Site
{
OFFSET 0 5 0
}
}
JOINT LeftHand
{
OFFSET 5 8 0
CHANNELS 3 Zrotation Xrotation Yrotation
End Site
{
OFFSET 2 0 0
}
}
JOINT RightHand
{
OFFSET -5 8 0
CHANNELS 3 Zrotation Xrotation Yrotation
End Site
{
OFFSET -2 0 0
}
}
}
JOINT LeftFoot
{
OFFSET 3 -20 0
CHANNELS 3 Zrotation Xrotation Yrotation
End Site
{
OFFSET 0 -2 3
}
}
JOINT RightFoot
{
OFFSET -3 -20 0
CHANNELS 3 Zrotation Xrotation Yrotation
End Site
{
OFFSET 0 -2 3
}
}
}
MOTION
Frames: 4
Frame Time: 0.0083333
0 90 0 0 0 0 1 2 3 4 5 6 7 8 9 1 2 3 4 5 6 7 8 9
1 91 0 0 5 0 1 2 3 4 5 6 7 8 9 1 2 3 4 5 6 7 8 9
2 92 1 0 9 0 1 2 3 4 5 6 7 8 9 1 2 3 4 5 6 7 8 9
3 91 1 0 4 0 1 2 3 4 5 6 7 8 9 1 2 3 4 5 6 7 8 9
";

#[test]
fn fuzz_bvh_files() {
    let kinds = [
        StyleKind::Height,
        StyleKind::Reach,
        StyleKind::Stride,
        StyleKind::Speed,
    ];
    fuzz("bvh", BVH.as_bytes(), |bytes| {
        if let Ok(motion) = bvh::parse(&text(bytes)) {
            let _ = Prepared::new(motion, &kinds);
        }
    });
}

/// A model file with one fitted component and one stored series, as `fit` and
/// `trajectory pendulum --store` write them.
fn model_seed(dir: &Path) -> Vec<u8> {
    let spline = ClosedSpline::new(&[
        Vec2::new(1.0, 2.0),
        Vec2::new(5.5, 2.25),
        Vec2::new(3.0, 7.0),
    ]);
    let model = KeyMotionModel {
        inputs_hash: InputHasher::default().add("scene", b"x").finish(),
        components: vec![FittedComponent {
            name: "blob/all".into(),
            key_motions: KeyMotions {
                mode: Interpolation::Linear,
                phases: (1..=10).map(|i| i as f64 / 11.0).collect(),
                contours: vec![vec![spline.clone()]; 10],
                end: vec![spline],
            },
            summary: FitSummary {
                anchors: 30,
                mean_k: 3.0,
                birth_rate: 0.2,
                death_rate: 0.2,
                move_rate: 0.1,
                residual_rms: 0.5,
                noise_sigma: 0.4,
            },
        }],
        series: Default::default(),
    };
    let path = dir.join("seed.model");
    std::fs::write(&path, model.to_bytes().unwrap()).unwrap();
    let w: f64 = 0.2;
    let series = StoredSeries {
        model: ArmaModel {
            intercept: 0.0,
            phi: vec![2.0 * w.cos(), -1.0],
            kappa: vec![],
            plane: None,
            kernels: vec![],
            innovation_scale: 0.001,
            range: [-0.1, 0.1],
            amplitude: 0.1,
        },
        history: (0..40).map(|n| 0.1 * (w * n as f64).sin()).collect(),
    };
    store_series(&path, "sway", &series).unwrap();
    std::fs::read(&path).unwrap()
}

/// Re-frames a mutated body with a right header, so mutations reach the JSON and the
/// checks after it, not only the checksum.
fn reframe(bytes: &[u8]) -> Vec<u8> {
    let body = match bytes.iter().position(|&b| b == b'\n') {
        Some(i) => &bytes[i + 1..],
        None => bytes,
    };
    let sum = InputHasher::default().add("body", body).finish();
    let mut out = format!("inbetween-keymotions 2 {} {sum}\n", body.len()).into_bytes();
    out.extend_from_slice(body);
    out
}

#[test]
fn fuzz_model_files() {
    let d = TempDir::new("fuzz-model").unwrap();
    let seed = model_seed(d.path());
    let blob = folder().join("a.png");
    let prepared = PreparedScene::from_two_pictures(
        (&blob, inbetween::raster::load_picture(&blob).unwrap()),
        (&blob, inbetween::raster::load_picture(&blob).unwrap()),
        &PrepareSettings::default(),
    )
    .unwrap();
    let path = d.path().join("scene.model");
    let prepared = Arc::new(prepared);
    fuzz("model file", &seed, |bytes| {
        for candidate in [bytes.to_vec(), reframe(bytes)] {
            if let Ok(model) = KeyMotionModel::from_bytes(&path, &candidate) {
                let _ = (*prepared).clone().attach_model(&model, &path);
                std::fs::write(&path, &candidate).unwrap();
                let _ = load_series(&path, "sway");
            }
        }
    });
}

const CSV: &str = "# a sway\nt,theta_deg\n0,1.5\n0.033,-2\n0.067,3e-1\n0.1,2.5\n";

#[test]
fn fuzz_csv_files() {
    let path = folder().join("fuzz.csv");
    let lock = std::sync::Mutex::new(());
    fuzz("csv", CSV.as_bytes(), |bytes| {
        let _guard = lock.lock().unwrap();
        std::fs::write(&path, bytes).unwrap();
        let _ = read_csv_column(&path, "theta_deg");
    });
}

/// Side of the pictures the pixel targets build from mutated bytes.
const PIXELS_SIDE: u32 = 32;

/// A picture from `bytes` taken as RGBA rows (cut or repeated to fill the square; empty
/// input is transparent), premultiplied as the loader leaves it.
fn picture_of(bytes: &[u8], rgba: bool) -> Pixmap {
    let n = (PIXELS_SIDE * PIXELS_SIDE) as usize;
    let mut p = Pixmap::new(PIXELS_SIDE, PIXELS_SIDE);
    if bytes.is_empty() {
        return p;
    }
    for (i, px) in p.data_mut().chunks_exact_mut(4).enumerate().take(n) {
        let at = |k: usize| bytes[(i * 4 + k) % bytes.len()];
        // Line art: every byte above the middle is an opaque black ink pixel.
        let [r, g, b, a] = if rgba {
            [at(0), at(1), at(2), at(3)]
        } else {
            [0, 0, 0, if at(0) > 127 { 255 } else { 0 }]
        };
        let pm = |c: u8| ((c as u32 * a as u32 + 127) / 255) as u8;
        px.copy_from_slice(&[pm(r), pm(g), pm(b), a]);
    }
    p
}

/// The seed of the pixel targets: a red body and a blue arm (RGBA bytes).
fn figure_bytes() -> Vec<u8> {
    let mut p = Pixmap::new(PIXELS_SIDE, PIXELS_SIDE);
    p.fill_rect([8, 4, 20, 28], [200, 40, 40, 255]);
    p.fill_rect([20, 8, 24, 20], [40, 60, 210, 255]);
    p.data().to_vec()
}

/// Prepares pose A (the seed figure) against `b`, with `settings`: never a panic.
fn prepare_pair(b: Pixmap, settings: &PrepareSettings) {
    let a = picture_of(&figure_bytes(), true);
    let _ =
        PreparedScene::from_two_pictures(("a.png".as_ref(), a), ("b.png".as_ref(), b), settings);
}

#[test]
fn fuzz_automatic_parts() {
    let settings = PrepareSettings {
        parts: Some(PartSettings::default()),
        ..PrepareSettings::default()
    };
    fuzz("parts auto", &figure_bytes(), |bytes| {
        prepare_pair(picture_of(bytes, true), &settings);
    });
}

#[test]
fn fuzz_line_art() {
    let seed: Vec<u8> = (0..PIXELS_SIDE * PIXELS_SIDE)
        .map(|i| if i % 7 == 0 || i % 32 == 5 { 255 } else { 0 })
        .collect();
    fuzz("line art", &seed, |bytes| {
        prepare_pair(picture_of(bytes, false), &PrepareSettings::default());
    });
}

/// `new` without the `check` step: the fuzzed pictures reach its own reading and copying.
fn no_validation(_: &std::path::Path) -> Result<(), inbetween::error::InputError> {
    Ok(())
}

#[test]
fn fuzz_new_scene_poses() {
    let dir = TempDir::new("fuzz-new").unwrap();
    let lock = std::sync::Mutex::new(());
    let pose_a = dir.path().join("a.png");
    picture_of(&figure_bytes(), true).save_png(&pose_a).unwrap();
    let pose_b = dir.path().join("b.png");
    picture_of(&figure_bytes(), true).save_png(&pose_b).unwrap();
    let seed = NewScene {
        poses: vec![pose_a.clone(), pose_b.clone()],
        cycle: inbetween::scene::Cycle::PingPong,
        props: Vec::new(),
        background: None,
        matte: CutOut::Refuse,
    };
    new_scene::create(&dir.path().join("made"), &seed, true, no_validation)
        .expect("the seed makes a scene");
    fuzz("new", &figure_bytes(), |bytes| {
        let _guard = lock.lock().unwrap();
        picture_of(bytes, true).save_png(&pose_b).unwrap();
        let request = NewScene {
            poses: vec![pose_a.clone(), pose_b.clone()],
            cycle: inbetween::scene::Cycle::PingPong,
            props: Vec::new(),
            background: None,
            matte: CutOut::Refuse,
        };
        let _ = new_scene::create(&dir.path().join("made"), &request, true, no_validation);
    });
}

#[test]
fn fuzz_path_csv_sources() {
    let dir = TempDir::new("fuzz-path").unwrap();
    for name in ["a.png", "b.png"] {
        write_blob(&dir.path().join(name), 40, 40);
    }
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        "[scene]\nsize = [96, 64]\n\n[[actor]]\nname = \"blob\"\nposes = [\"a.png\", \"b.png\"]\n\
         at = [10, 10]\npath = { to = [30, 0], source = \"walk.csv\", column = \"x\" }\n",
    )
    .unwrap();
    let csv = dir.path().join("walk.csv");
    std::fs::write(&csv, "t,x\n0,0\n1,2.5\n").unwrap();
    let seed_scene = inbetween::scene::load(&scene).expect("the seed scene loads");
    let prepared = PreparedScene::prepare(&seed_scene, &PrepareSettings::default()).unwrap();
    assert!(scene_motions(&seed_scene, &prepared, &[]).is_ok());
    let lock = std::sync::Mutex::new(());
    fuzz("path csv", b"t,x\n0,0\n1,2.5\n2,-4\n3,1e3\n", |bytes| {
        let _guard = lock.lock().unwrap();
        std::fs::write(&csv, bytes).unwrap();
        let Ok(scene) = inbetween::scene::load(&scene) else {
            return;
        };
        if let Ok(prepared) = PreparedScene::prepare(&scene, &PrepareSettings::default()) {
            let _ = scene_motions(&scene, &prepared, &[]);
        }
    });
}

#[test]
fn mutations_change_the_seed_and_reach_numbers() {
    let seed = b"a = 12\nb = -3.5e2\n";
    assert_eq!(numbers(seed), vec![(4, 6), (11, 17)]);
    let m = apply(
        seed,
        &[Mutation::Extreme {
            nth_number: 1,
            value: 2,
        }],
    );
    assert_eq!(m, b"a = 12\nb = 1e300\n");
    let m = apply(seed, &[Mutation::Delete { at: 0, len: 4 }]);
    assert_eq!(m, b"12\nb = -3.5e2\n");
}

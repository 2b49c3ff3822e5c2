//! What the scene loader's unit tests share: a folder with pictures, a good scene, and the
//! error a changed scene gives.

use std::path::Path;

use super::parse;

/// A fresh folder for one test's scene.
pub(super) fn scene_dir() -> testkit::TempDir {
    testkit::TempDir::new("scene").unwrap()
}

/// A 2 x 2 opaque white PNG at `path`: a picture the loader accepts.
pub(super) fn write_png(path: &Path) {
    image::save_buffer(path, &[255u8; 4 * 4], 2, 2, image::ColorType::Rgba8).unwrap();
}

/// A scene with one two-pose character, every optional key left out.
pub(super) const GOOD: &str = r##"
[scene]
size = [320, 200]
background_color = "#102030"

[[actor]]
name = "robot"
poses = ["a.png", "b.png"]
at = [10, 20]
period = 1.5
"##;

/// The error `text` gives as a scene beside `a.png` and `b.png`.
pub(super) fn error_of(text: &str) -> String {
    let d = scene_dir();
    write_png(&d.path().join("a.png"));
    write_png(&d.path().join("b.png"));
    parse(&d.path().join("scene.toml"), text)
        .unwrap_err()
        .to_string()
}

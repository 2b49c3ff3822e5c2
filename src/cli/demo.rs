//! The embedded demo: the files of `scenes/demo/` compiled into the binary, so that
//! `inbetween play` (and `cargo run --release`) works from anywhere, with no files around.

use std::path::PathBuf;

use anyhow::Context as _;

/// The demo scene's files, by name.
const FILES: &[(&str, &[u8])] = &[
    ("scene.toml", include_bytes!("../../scenes/demo/scene.toml")),
    (
        "background.png",
        include_bytes!("../../scenes/demo/background.png"),
    ),
    ("bush.png", include_bytes!("../../scenes/demo/bush.png")),
    (
        "plantPurple.png",
        include_bytes!("../../scenes/demo/plantPurple.png"),
    ),
    (
        "robot_walk0.png",
        include_bytes!("../../scenes/demo/robot_walk0.png"),
    ),
    (
        "robot_walk2.png",
        include_bytes!("../../scenes/demo/robot_walk2.png"),
    ),
];

/// Writes the demo into a folder of the system's temporary directory (once per version)
/// and returns the path of its scene file.
pub fn extract() -> anyhow::Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!(
        "inbetween-demo-{}-{}",
        env!("CARGO_PKG_VERSION"),
        std::process::id()
    ));
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("cannot create {} for the demo", dir.display()))?;
    for (name, bytes) in FILES {
        let path = dir.join(name);
        std::fs::write(&path, bytes)
            .with_context(|| format!("cannot write the demo file {}", path.display()))?;
    }
    Ok(dir.join("scene.toml"))
}

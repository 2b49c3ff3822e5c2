//! `inbetween fit` and the model file as `render` uses it: written beside the scene, loaded
//! while the inputs hash matches, refitted when an input changes, a clear error (exit 2,
//! "run `inbetween fit`") when it is corrupt.

use std::path::{Path, PathBuf};
use std::process::Command;

use inbetween::testdata::TempDir;

fn inbetween(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(args)
        .output()
        .expect("the binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!stderr.contains("panicked"), "{args:?} panicked:\n{stderr}");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        stderr,
    )
}

/// A scene folder with the demo robot's two poses.
fn robot_scene(dir: &Path) -> PathBuf {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo");
    for name in ["robot_walk0.png", "robot_walk2.png"] {
        std::fs::copy(demo.join(name), dir.join(name)).unwrap();
    }
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "[scene]\nsize = [120, 140]\n\n[[actor]]\nname = \"robot\"\n\
         poses = [\"robot_walk0.png\", \"robot_walk2.png\"]\nat = [10, 6]\n",
    )
    .unwrap();
    scene
}

#[test]
fn fit_writes_the_model_beside_the_scene_and_render_uses_it_while_current() {
    let tmp = TempDir::new("fit-cli").unwrap();
    let scene = robot_scene(tmp.path());
    let s = scene.to_str().unwrap();
    let (code, out, err) = inbetween(&["fit", s]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("robot/all"), "{out}");
    assert!(out.contains("wall time"), "{out}");
    let model = tmp.path().join("scene.model");
    assert!(model.is_file());
    let png = tmp.path().join("mid.png");
    let render = [
        "render",
        s,
        "--motion",
        "linear",
        "-o",
        png.to_str().unwrap(),
    ];
    let (code, _, err) = inbetween(&render);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("using the fitted model"), "{err}");

    // An input changes (file times are not consulted): render refits and rewrites.
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(&scene, format!("# edited\n{text}")).unwrap();
    let (code, _, err) = inbetween(&render);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("fitted 1 component"), "{err}");
    let (_, _, err) = inbetween(&render);
    assert!(err.contains("using the fitted model"), "{err}");

    // A corrupt model: a clear error naming the file and how to rebuild it.
    let bytes = std::fs::read(&model).unwrap();
    std::fs::write(&model, &bytes[..bytes.len() / 2]).unwrap();
    let (code, _, err) = inbetween(&render);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("scene.model") && err.contains("inbetween fit"),
        "{err}"
    );
    let (code, _, err) = inbetween(&["fit", s]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = inbetween(&render);
    assert_eq!(code, 0, "{err}");
}

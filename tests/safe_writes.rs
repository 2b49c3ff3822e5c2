//! No command loses a file (issue 26, findings 1-3): `new --force` regenerating a scene from
//! its own pictures keeps them, never writes through a link in the folder, changes nothing
//! when the new scene does not validate, and under `kill -9` at any moment leaves the old
//! folder or the new one, whole; an editor's save killed at any moment leaves the old text
//! or the new one.
//!
//! `INBETWEEN_UNDER_TEST=/path/to/inbetween` runs the command-line cases against another
//! build (main's, to see them fail there).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use testkit::{TempDir, run_ok, shared_data};

fn inbetween() -> Command {
    let bin = std::env::var_os("INBETWEEN_UNDER_TEST").map_or_else(
        || PathBuf::from(env!("CARGO_BIN_EXE_inbetween")),
        PathBuf::from,
    );
    Command::new(bin)
}

fn robot(data: &Path) -> [PathBuf; 2] {
    let dir = data.join("registry/toon/robot");
    [dir.join("robot_walk0.png"), dir.join("robot_walk2.png")]
}

fn new_scene(dir: &Path, poses: &[PathBuf; 2], extra: &[&std::ffi::OsStr]) -> Command {
    let mut c = inbetween();
    c.arg("new").arg(dir).arg("--poses").args(poses).args(extra);
    c
}

/// Every file under `dir` (relative name, bytes; a symlink as `-> target`).
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let path = e.path();
            let name = path.strip_prefix(root).unwrap().display().to_string();
            let kind = e.file_type().unwrap();
            if kind.is_symlink() {
                let to = std::fs::read_link(&path).unwrap();
                out.insert(name, format!("-> {}", to.display()).into_bytes());
            } else if kind.is_dir() {
                walk(root, &path, out);
            } else {
                out.insert(name, std::fs::read(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn copy_into(files: &[PathBuf], dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    for f in files {
        std::fs::copy(f, dir.join(f.file_name().unwrap())).unwrap();
    }
}

#[test]
fn new_force_from_the_folders_own_pictures_keeps_them() {
    let Some(data) = shared_data() else { return };
    let root = TempDir::new("safe-own").unwrap();
    let dir = root.path().join("robot");
    copy_into(&robot(&data), &dir);
    let before = snapshot(&dir);
    let own = [dir.join("robot_walk0.png"), dir.join("robot_walk2.png")];
    let out = new_scene(&dir, &own, &["--force".as_ref()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let after = snapshot(&dir);
    for (name, bytes) in &before {
        assert_eq!(after.get(name), Some(bytes), "{name} changed");
    }
    assert!(after.contains_key("scene.toml"));
    run_ok(inbetween().arg("check").arg(dir.join("scene.toml")));
}

#[cfg(unix)]
#[test]
fn new_force_never_writes_through_a_link_in_the_folder() {
    let Some(data) = shared_data() else { return };
    let root = TempDir::new("safe-link").unwrap();
    let dir = root.path().join("robot");
    std::fs::create_dir(&dir).unwrap();
    // A picture elsewhere that the folder links to under the name the new scene uses.
    let outside = root.path().join("outside.png");
    std::fs::copy(data.join("registry/tiles/bush.png"), &outside).unwrap();
    let kept = std::fs::read(&outside).unwrap();
    std::os::unix::fs::symlink(&outside, dir.join("robot_walk0.png")).unwrap();
    let poses = robot(&data);
    let out = new_scene(&dir, &poses, &["--force".as_ref()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        std::fs::read(&outside).unwrap(),
        kept,
        "the outside file kept"
    );
    let copied = dir.join("robot_walk0.png");
    assert!(!std::fs::symlink_metadata(&copied).unwrap().is_symlink());
    assert_eq!(
        std::fs::read(&copied).unwrap(),
        std::fs::read(&poses[0]).unwrap()
    );
}

#[test]
fn new_that_does_not_validate_changes_nothing() {
    let Some(data) = shared_data() else { return };
    let root = TempDir::new("safe-invalid").unwrap();
    let dir = root.path().join("robot");
    let poses = robot(&data);
    run_ok(&mut new_scene(&dir, &poses, &[]));
    // A hand-edited scene file and a note of the user's own.
    let scene = dir.join("scene.toml");
    let edited = std::fs::read_to_string(&scene).unwrap() + "# tuned by hand\n";
    std::fs::write(&scene, edited).unwrap();
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    // A 3000 x 3000 background makes a canvas that needs far more than a 16 MiB cap:
    // validation refuses the new scene, exit 2, and nothing changes.
    let big = root.path().join("big.png");
    image::RgbImage::from_pixel(3000, 3000, image::Rgb([90, 140, 200]))
        .save(&big)
        .unwrap();
    let before = snapshot(root.path());
    let tiny = [
        "--force".as_ref(),
        "--max-memory".as_ref(),
        "16M".as_ref(),
        "--background".as_ref(),
        big.as_os_str(),
    ];
    let out = new_scene(&dir, &poses, &tiny).output().unwrap();
    assert!(stderr(&out).contains("--max-memory"), "{}", stderr(&out));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert_eq!(snapshot(root.path()), before, "the folder is as it was");
    // The same into a folder that does not exist: it is not made.
    let fresh = root.path().join("fresh");
    let out = new_scene(&fresh, &poses, &tiny[1..]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(!fresh.exists());
    assert_eq!(
        snapshot(root.path()),
        before,
        "no half-made folder beside it"
    );
}

/// `kill -9` of `run` after each of `rounds` delays spread over `span`; `check` is called
/// after each kill (with the round).
fn kill_rounds(
    rounds: u32,
    span: Duration,
    mut run: impl FnMut() -> Command,
    mut check: impl FnMut(u32),
) {
    for round in 0..rounds {
        let mut child = run()
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(span * round / rounds);
        let _ = child.kill(); // SIGKILL
        child.wait().unwrap();
        check(round);
    }
}

#[test]
fn kill_9_during_new_force_leaves_the_old_folder_or_the_new_one_whole() {
    let Some(data) = shared_data() else { return };
    let root = TempDir::new("safe-kill-new").unwrap();
    let poses = robot(&data);
    let prop = data.join("registry/tiles/bush.png");
    let new_args = ["--force".as_ref(), "--prop".as_ref(), prop.as_os_str()];
    // The old folder: a scene of the robot alone, hand-tuned, with a note.
    let old_dir = root.path().join("old");
    run_ok(&mut new_scene(&old_dir, &poses, &[]));
    std::fs::write(old_dir.join("notes.txt"), "mine").unwrap();
    let old = snapshot(&old_dir);
    // The new folder, made to completion: the robot and the bush, the note kept.
    let new_dir = root.path().join("new");
    copy_into(
        &old.keys().map(|n| old_dir.join(n)).collect::<Vec<_>>(),
        &new_dir,
    );
    let started = Instant::now();
    run_ok(&mut new_scene(&new_dir, &poses, &new_args));
    let span = started.elapsed().mul_f64(1.2);
    let new = snapshot(&new_dir);
    assert_ne!(old, new);

    let dir = root.path().join("scene");
    let (mut olds, mut news) = (0, 0);
    kill_rounds(
        20,
        span,
        || {
            let _ = std::fs::remove_dir_all(&dir);
            copy_into(
                &old.keys().map(|n| old_dir.join(n)).collect::<Vec<_>>(),
                &dir,
            );
            new_scene(&dir, &poses, &new_args)
        },
        |round| {
            let now = snapshot(&dir);
            if now == old {
                olds += 1;
            } else if now == new {
                news += 1;
            } else {
                panic!(
                    "round {round}: the folder is neither the old nor the new one: {:?}",
                    now.keys().collect::<Vec<_>>()
                );
            }
        },
    );
    println!("kill -9 during new --force: {olds} old, {news} new of 20 (span {span:?})");
    assert_eq!(olds + news, 20);
}

/// The scene the saver child edits, and the robot's two positions it alternates between.
const SAVER_ENV: &str = "SAFE_WRITES_SAVER";
const POSITIONS: [[i64; 2]; 2] = [[236, 96], [150, 80]];

/// Not a test of its own: the child process of the next test (it returns at once unless
/// started by it), saving the robot's position over and over as the editor saves it.
#[test]
fn saver_child() {
    let Some(file) = std::env::var_os(SAVER_ENV) else {
        return;
    };
    let mut doc = inbetween::author::document::SceneDocument::open(Path::new(&file)).unwrap();
    for k in 0.. {
        let [x, y] = POSITIONS[k % 2];
        let at = glam::Vec2::new(x as f32, y as f32);
        doc.apply(inbetween::author::document::Edit::At(2, at), |_| Ok(()))
            .unwrap();
    }
}

#[test]
fn kill_9_during_an_editor_save_leaves_the_old_text_or_the_new_one() {
    let dir = testkit::scene_copy("demo", "safe-kill-edit").unwrap();
    let file = dir.path().join("scene.toml");
    let original = std::fs::read_to_string(&file).unwrap();
    assert!(original.contains("at = [196, 96]"));
    let valid: Vec<String> = POSITIONS
        .iter()
        .map(|[x, y]| original.replace("at = [196, 96]", &format!("at = [{x}, {y}]")))
        .chain([original.clone()])
        .collect();
    let exe = std::env::current_exe().unwrap();
    let mut seen = [0u32; 3];
    kill_rounds(
        20,
        Duration::from_millis(400),
        || {
            std::fs::write(&file, &original).unwrap();
            let mut c = Command::new(&exe);
            c.args(["--exact", "saver_child", "--nocapture", "--test-threads=1"])
                .env(SAVER_ENV, &file);
            c
        },
        |round| {
            let now = std::fs::read_to_string(&file).unwrap();
            let Some(k) = valid.iter().position(|v| *v == now) else {
                panic!("round {round}: the scene file is neither text:\n{now}");
            };
            seen[k] += 1;
        },
    );
    println!("kill -9 during saves: {seen:?} (first position, second, original) of 20");
    assert!(seen[0] + seen[1] > 0, "the child saved before some kill");
}

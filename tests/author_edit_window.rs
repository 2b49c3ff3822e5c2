//! `inbetween edit` in a real window under Xvfb, driven by xdotool: a scripted session on
//! a copy of the demo saves exactly the values dragged and typed, keeps every comment, and
//! a `play` of the same file meanwhile applies one reload per save and rejects none; a
//! `kill -9` in the middle of a save loop leaves the old or the new file, never a part;
//! SIGTERM saves what is pending (a wheel turn) before the editor exits 0; J on a figure
//! without a skeleton shows the rig found, and a joint dragged on it is saved as the
//! scene's `[actor.skeleton]`, which the player reloads (the script waits for the editor's
//! and the player's own log lines).
//! Without a display, and on a missing scene, `edit` exits 2 with a message. Window tests
//! skip (with a printed reason) where Xvfb or xdotool is missing; in CI (`CI=true`, where
//! `.ci/run` installs them) they must be there.

use std::path::{Path, PathBuf};
use std::process::Command;

use testkit::{TempDir, scene_copy, tools_or_skip};

fn demo_copy(tag: &str) -> TempDir {
    scene_copy("demo", tag).unwrap()
}

fn xvfb(script: &str) {
    let status = testkit::run_on_x_server("1280x720x24", script);
    assert!(status.success(), "under Xvfb: {script}");
}

/// Shell lines that find the editor's window (as `$w`) and wait until the editor, whose
/// log is `log`, has presented its first frame: input sent before that could be lost on a
/// slow start.
fn wait_for_editor(log: &Path) -> String {
    format!(
        "w=$(xdotool search --sync --name 'inbetween edit' | head -n 1)\n\
         for i in $(seq 1 300); do grep -q 'edit: editing' '{}' && break; sleep 0.1; done; sleep 0.5",
        log.display()
    )
}

/// Shell lines pressing and releasing a key (held 0.1 s, as a person types), then waiting
/// `settle` seconds for the save to reach the player.
fn key(keys: &str, settle: f64) -> String {
    let down: Vec<String> = keys
        .split('+')
        .map(|k| format!("xdotool keydown {k}"))
        .collect();
    let up: Vec<String> = keys
        .split('+')
        .rev()
        .map(|k| format!("xdotool keyup {k}"))
        .collect();
    format!(
        "{}; sleep 0.1; {}; sleep {settle}",
        down.join("; "),
        up.join("; ")
    )
}

/// Shell lines dragging with the left button from `from` through `to` (window pixels).
/// The pointer arrives before the button goes down, as a hand's does: a press chained to
/// the move in one xdotool call was now and then lost.
fn drag(from: (i32, i32), to: (i32, i32)) -> String {
    let mid = ((from.0 + to.0) / 2, (from.1 + to.1) / 2);
    format!(
        "xdotool mousemove --window $w {} {}; sleep 0.2; xdotool mousedown 1; sleep 0.5; \
         xdotool mousemove --window $w {} {}; sleep 0.3; \
         xdotool mousemove --window $w {} {}; sleep 0.3; xdotool mouseup 1; sleep 1.2",
        from.0, from.1, mid.0, mid.1, to.0, to.1
    )
}

fn stats(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Files in `dir` the editor may have left behind: hidden temporary files.
fn temporary_files(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().ends_with(".tmp"))
        .collect()
}

#[test]
fn a_scripted_session_saves_the_expected_values_and_the_player_reloads_each_save() {
    if !tools_or_skip(&["Xvfb", "xdotool"]) {
        return;
    }
    let dir = demo_copy("edit-session");
    let scene = dir.path().join("scene.toml");
    let original = std::fs::read_to_string(&scene).unwrap();
    let play_stats = dir.path().join("play.json");
    let edit_log = dir.path().join("edit.log");
    // A 960x540 window shows the 480x270 canvas at zoom 2: a canvas pixel is 2 window
    // pixels. The robot stands at [196, 96] (110 x 147 px at scale 1.15), the bush at
    // [40, 126] with its pivot at [64, 128] of its picture: canvas (104, 254).
    let script = [
        format!(
            "B='{bin}'; $B play '{scene}' --sink null --seconds 120 --stats '{stats}' & play=$!; sleep 2",
            bin = env!("CARGO_BIN_EXE_inbetween"),
            scene = scene.display(),
            stats = play_stats.display()
        ),
        format!(
            "$B edit '{scene}' --size 960x540 2>'{log}' & ed=$!",
            scene = scene.display(),
            log = edit_log.display()
        ),
        wait_for_editor(&edit_log),
        // The robot, 40 canvas px right.
        drag((502, 312), (582, 312)),
        // Select the bush (press, release), then drag its pivot 10 left and 8 up.
        "xdotool mousemove --window $w 208 420; sleep 0.2; xdotool mousedown 1; sleep 0.5; xdotool mouseup 1; sleep 0.5".into(),
        drag((208, 508), (188, 492)),
        key("a", 1.2),
        key("a", 1.2),
        key("a", 1.2),
        key("ctrl+z", 1.5),
        key("q", 0.0),
        "wait $ed; edit=$?; sleep 1.5; kill -INT $play; wait $play; exit $edit".into(),
    ]
    .join("\n");
    xvfb(&script);
    let log = std::fs::read_to_string(&edit_log).unwrap();
    eprintln!("{log}");
    let saved = std::fs::read_to_string(&scene).unwrap();
    let expected = original
        .replace("at = [196, 96]", "at = [236, 96]")
        .replace(
            "pivot = [64, 128], amplitude_deg = 5,",
            "pivot = [54, 120], amplitude_deg = 7,",
        );
    assert_ne!(expected, original);
    assert_eq!(saved, expected);
    for line in original.lines().filter(|l| l.contains('#')) {
        assert!(
            saved.lines().any(|l| l == line),
            "comment line kept: {line}"
        );
    }
    assert!(log.contains("; 6 saves"), "{log}");
    let s = stats(&play_stats);
    eprintln!(
        "play: {} reloads applied, {} rejected, last: {}",
        s["reloads_applied"], s["reloads_rejected"], s["last_reload"]
    );
    assert_eq!(s["reloads_applied"], 6, "one reload per save");
    assert_eq!(s["reloads_rejected"], 0);
    assert!(
        temporary_files(dir.path()).is_empty(),
        "no temporary file after a clean exit"
    );
}

#[test]
fn a_kill_9_in_a_save_loop_leaves_the_old_or_the_new_file() {
    if !tools_or_skip(&["Xvfb", "xdotool"]) {
        return;
    }
    let dir = demo_copy("edit-kill");
    let scene = dir.path().join("scene.toml");
    let original = std::fs::read_to_string(&scene).unwrap();
    let rounds = 8;
    let snapshots = dir.path().join("snapshots");
    std::fs::create_dir(&snapshots).unwrap();
    // Amplitude keys three up, three down, over and over: one save per frame that sees
    // them, each a new file; each round kills the editor at a different moment.
    let pattern = "a a a shift+a shift+a shift+a ".repeat(60);
    // The window search gives up after 60 s: an editor that dies before its window opens
    // (seen twice under load) left it waiting, and the test hung, for a quarter of an hour.
    let script = format!(
        "B='{bin}'\n\
         for r in $(seq 1 {rounds}); do\n\
           for try in 1 2 3; do\n\
             $B edit '{scene}' --size 480x270 2>>'{snaps}/'$r.log & ed=$!\n\
             w=; for i in $(seq 1 600); do w=$(xdotool search --name 'inbetween edit' | head -n 1); [ -n \"$w\" ] && break; kill -0 $ed 2>/dev/null || break; sleep 0.1; done\n\
             [ -n \"$w\" ] && break; echo $r >> '{snaps}/retried'\n\
           done\n\
           [ -n \"$w\" ] || echo $r >> '{snaps}/no-window'; sleep 1\n\
           xdotool mousemove --window $w 104 200; sleep 0.2; xdotool mousedown 1; sleep 0.2; xdotool mouseup 1; sleep 0.2\n\
           xdotool key --delay 9 {pattern} &\n\
           keys=$!\n\
           sleep 0.$((300 + r * 77))\n\
           kill -9 $ed; wait $ed 2>/dev/null; kill $keys 2>/dev/null; wait $keys 2>/dev/null\n\
           cp '{scene}' '{snaps}/'$r.toml\n\
         done; true",
        bin = env!("CARGO_BIN_EXE_inbetween"),
        scene = scene.display(),
        snaps = snapshots.display(),
    );
    xvfb(&script);
    // An editor that exits at once because it could not open the display (under load on
    // a shared host, now and then "XOpenDisplay failed") is started again, at most three
    // times a round, and counted; a round whose editor never showed a window is a failure
    // saying why, not a wait without end (`xdotool search --sync` once waited for ever).
    if let Ok(rounds) = std::fs::read_to_string(snapshots.join("retried")) {
        eprintln!(
            "editor restarted in rounds {:?} (it could not open the display)",
            rounds.lines().collect::<Vec<_>>()
        );
    }
    if let Ok(rounds) = std::fs::read_to_string(snapshots.join("no-window")) {
        let logs: Vec<String> = rounds
            .lines()
            .map(|r| {
                std::fs::read_to_string(snapshots.join(format!("{r}.log"))).unwrap_or_default()
            })
            .collect();
        panic!("rounds {rounds:?}: no editor window; their logs: {logs:?}");
    }
    let mut changed = 0;
    for r in 1..=rounds {
        let text = std::fs::read_to_string(snapshots.join(format!("{r}.toml"))).unwrap();
        let whole = (0..=90).any(|deg| {
            text == original.replace("amplitude_deg = 5,", &format!("amplitude_deg = {deg},"))
        });
        assert!(whole, "round {r}: the file is a whole save:\n{text}");
        changed += (text != original) as u32;
        inbetween::scene::parse(&scene, &text).unwrap();
    }
    eprintln!("{changed} of {rounds} kills left a changed file; every file whole");
    assert!(changed > 0, "the save loop saved");
}

#[test]
fn sigterm_right_after_a_wheel_turn_saves_the_new_scale_first() {
    if !tools_or_skip(&["Xvfb", "xdotool"]) {
        return;
    }
    let dir = demo_copy("edit-term");
    let scene = dir.path().join("scene.toml");
    let log = dir.path().join("edit.log");
    let original = std::fs::read_to_string(&scene).unwrap();
    // Select the robot in a 960x540 window, turn the wheel up (one X button-4 click, which
    // minifb reports as one or more notches of x 1.05 each), wait for the editor's own log
    // line saying it received the turn, and send SIGTERM at once: before the wheel's 0.4 s
    // of rest would save the new scale, however slowly the turn arrived.
    let script = format!(
        "B='{bin}'; $B edit '{scene}' --size 960x540 2>'{log}' & ed=$!\n\
         {wait}\n\
         xdotool mousemove --window $w 502 312; sleep 0.2; xdotool mousedown 1; sleep 0.3; xdotool mouseup 1; sleep 0.3\n\
         xdotool click 4\n\
         for i in $(seq 1 1500); do grep -q 'received a wheel turn' '{log}' && break; sleep 0.02; done\n\
         kill -TERM $ed; wait $ed",
        bin = env!("CARGO_BIN_EXE_inbetween"),
        scene = scene.display(),
        log = log.display(),
        wait = wait_for_editor(&log),
    );
    xvfb(&script);
    let log = std::fs::read_to_string(&log).unwrap();
    eprintln!("{log}");
    assert!(
        log.contains("received a wheel turn"),
        "the editor saw the turn before SIGTERM:\n{log}"
    );
    assert!(
        log.contains("; 1 saves"),
        "one save, the pending scale's:\n{log}"
    );
    let saved = std::fs::read_to_string(&scene).unwrap();
    let scaled = (1..=4).find(|&notches| {
        let scale = (1.15f32 * 1.05f32.powi(notches) * 100.0).round() / 100.0;
        saved == original.replace("scale = 1.15", &format!("scale = {scale}"))
    });
    assert!(scaled.is_some(), "the turned scale is saved:\n{saved}");
    assert!(temporary_files(dir.path()).is_empty(), "no temporary file");
}

#[test]
fn without_a_display_or_a_scene_edit_exits_2_saying_why() {
    let dir = demo_copy("edit-bad");
    let scene = dir.path().join("scene.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .arg("edit")
        .arg(&scene)
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("the editor needs a window"), "{err}");
    let missing = dir.path().join("nothing.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .arg("edit")
        .arg(&missing)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("nothing.toml: file not found"), "{err}");
}

/// Shell lines waiting (up to `seconds`) until `log` has `count` lines containing
/// `pattern`: what the editor or the player says once it has done a thing, so the script
/// goes on when it is done, not after a guess at how long it takes.
fn wait_for_line(log: &Path, pattern: &str, count: usize, seconds: u32) -> String {
    format!(
        "for i in $(seq 1 {tries}); do [ \"$(grep -c '{pattern}' '{log}')\" -ge {count} ] && break; sleep 0.1; done; \
         [ \"$(grep -c '{pattern}' '{log}')\" -ge {count} ] || {{ echo 'no \"{pattern}\" in {log}'; exit 3; }}",
        tries = seconds * 10,
        log = log.display()
    )
}

// The figure the rig tests draw, of which this test uses the walker alone.
#[allow(dead_code)]
#[path = "support/walker.rs"]
mod walker;

#[test]
fn j_on_a_figure_without_a_skeleton_shows_its_rig_and_a_drag_saves_it_for_the_player() {
    use glam::Vec2;
    if !tools_or_skip(&["xvfb-run", "xdotool"]) {
        return;
    }
    let dir = TempDir::new("edit-rig-window").unwrap();
    let pictures = [walker::walker(true), walker::walker(false)].map(|f| walker::draw(&f));
    for (k, p) in pictures.iter().enumerate() {
        p.save_png(&dir.path().join(format!("pose{k}.png")))
            .unwrap();
    }
    // A 480x270 canvas in a 960x540 window: a canvas pixel is 2 window pixels.
    let at = Vec2::new(176.0, 50.0);
    let scene = dir.path().join("scene.toml");
    let original = format!(
        "[scene]\nsize = [480, 270]\nfps = 30\nbackground_color = \"#9fd3f0\"\n\n\
         [[actor]]\nname = \"walker\"   # two legs, no skeleton\nposes = [\"pose0.png\", \"pose1.png\"]\n\
         at = [{}, {}]\nperiod = 0.9\n",
        at.x, at.y
    );
    std::fs::write(&scene, &original).unwrap();
    // The rig the editor will find, as `render --parts rig` finds it.
    let rig = inbetween::rig::find_rig([&pictures[0], &pictures[1]], Vec2::ZERO)
        .expect("the walker has a rig");
    let joints = &rig.skeleton.joints;
    let foot = joints.iter().position(|(n, _)| n == "near_foot").unwrap();
    let window = |p: Vec2| ((at + p) * 2.0).round();
    let from = window(joints[foot].1[0]);
    let to = from + Vec2::new(12.0, -6.0);
    let (play_log, edit_log) = (dir.path().join("play.log"), dir.path().join("edit.log"));
    let play_stats = dir.path().join("play.json");
    let script = [
        format!(
            "B='{bin}'; $B play '{scene}' --sink null --seconds 120 --stats '{stats}' 2>'{plog}' & play=$!",
            bin = env!("CARGO_BIN_EXE_inbetween"),
            scene = scene.display(),
            stats = play_stats.display(),
            plog = play_log.display()
        ),
        format!(
            "$B edit '{scene}' --size 960x540 2>'{log}' & ed=$!",
            scene = scene.display(),
            log = edit_log.display()
        ),
        wait_for_editor(&edit_log),
        // On a host running other X servers a first search can fail to open the display:
        // look again until the window is found.
        "for i in $(seq 1 100); do [ -n \"$w\" ] && break; sleep 0.1; \
         w=$(xdotool search --name 'inbetween edit' 2>/dev/null | head -n 1); done; \
         [ -n \"$w\" ] || { echo 'no editor window'; exit 3; }"
            .into(),
        // Select the walker (its trunk), then J: pose A with the rig found.
        format!(
            "xdotool mousemove --window $w {} {}; sleep 0.2; xdotool mousedown 1; sleep 0.3; xdotool mouseup 1; sleep 0.3",
            (at.x + 64.0) * 2.0,
            (at.y + 70.0) * 2.0
        ),
        "xdotool keydown j; sleep 0.1; xdotool keyup j".into(),
        wait_for_line(&edit_log, "edit: found the rig of walker", 1, 30),
        // Drag the near foot 6 canvas px right and 3 up, a step at a time as a hand does.
        format!(
            "xdotool mousemove --window $w {} {}; sleep 0.2; xdotool mousedown 1; sleep 0.3; \
             xdotool mousemove --window $w {} {}; sleep 0.3; \
             xdotool mousemove --window $w {} {}; sleep 0.3; xdotool mouseup 1",
            from.x,
            from.y,
            (from.x + to.x) / 2.0,
            (from.y + to.y) / 2.0,
            to.x,
            to.y
        ),
        wait_for_line(&edit_log, "edit: prepared the change in", 1, 120),
        wait_for_line(&play_log, "reload: ", 1, 60),
        "xdotool keydown q; sleep 0.1; xdotool keyup q".into(),
        "wait $ed; edit=$?; kill -INT $play; wait $play; exit $edit".into(),
    ]
    .join("\n");
    xvfb(&script);
    let log = std::fs::read_to_string(&edit_log).unwrap();
    eprintln!("{log}");
    let saved = std::fs::read_to_string(&scene).unwrap();
    let loaded = inbetween::scene::load(&scene).unwrap();
    let inbetween::scene::ActorKind::Character(c) = &loaded.actors[0].kind else {
        panic!("the walker is a character")
    };
    let written = c
        .skeleton
        .as_ref()
        .expect("the rig is saved as the skeleton");
    assert_eq!(written.joints.len(), joints.len(), "{saved}");
    for (j, ((name, both), (found, truth))) in written.joints.iter().zip(joints).enumerate() {
        assert_eq!(name, found, "{saved}");
        let moved = if j == foot {
            Vec2::new(6.0, -3.0)
        } else {
            Vec2::ZERO
        };
        assert_eq!(both[0], (truth[0] + moved).round(), "{name} in pose A");
        assert_eq!(both[1], truth[1].round(), "{name} in pose B");
    }
    assert!(saved.starts_with(&original), "{saved}");
    assert!(log.contains("; 1 saves"), "{log}");
    let s = stats(&play_stats);
    assert_eq!(s["reloads_applied"], 1, "the player reloads the save once");
    assert_eq!(s["reloads_rejected"], 0);
    assert!(temporary_files(dir.path()).is_empty(), "no temporary file");
}

//! Trajectory sources driving characters, on a copy of the demo scene: a scene `path`
//! moves the robot (a pendulum's angle mapped onto the path), a retarget drives its layer's
//! phase or its path (pendulum, CSV, a motion-capture style value) and is blended in at a
//! frame boundary, and broken sources are refused naming the file and the key.

use std::path::{Path, PathBuf};

use glam::Vec2;
use inbetween::content::scene::motion::{MotionState, Rates};
use inbetween::content::scene::{RETARGET_FILE, SceneContent, SceneLoader};
use inbetween::motion::MotionSource;
use inbetween::runtime::{Content, Loader};
use inbetween::trajectory::{PendulumSway, SwaySettings};
use testkit::{TempDir, scene_copy};

/// The robot's index in the demo scene (after the bush and the flower).
const ROBOT: usize = 2;

/// A copy of `scenes/demo/` with `extra` appended to the robot's table.
fn demo_with(extra: &str) -> (TempDir, PathBuf) {
    let dir = scene_copy("demo", "character-drive").unwrap();
    let file = dir.path().join("scene.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(
        text.trim_end().ends_with("period = 0.9"),
        "the robot is last"
    );
    std::fs::write(&file, format!("{text}{extra}\n")).unwrap();
    (dir, file)
}

fn rates(play: u32) -> Rates {
    Rates { scene: 30, play }
}

/// A pendulum's angle mapped from [-amplitude, amplitude] onto 0..1.
fn pendulum_unit(amplitude_deg: f64, length_m: f64, seed: u64, fps: f64) -> impl FnMut(u64) -> f64 {
    let a = amplitude_deg.to_radians();
    let mut sway = PendulumSway::new(SwaySettings {
        amplitude_rad: a,
        length_m,
        damping_per_s: 0.3,
        wind: true,
        fps,
        seed,
    })
    .unwrap();
    move |n| (sway.sample(n) + a) / (2.0 * a)
}

#[test]
fn a_scene_path_moves_the_robot_by_its_pendulum_in_seconds() {
    let path = "path = { to = [60, -20], source = \"pendulum\", amplitude_deg = 20, seed = 3 }";
    let (_dir, file) = demo_with(path);
    let content = SceneLoader::default().load(&file).unwrap();
    let motions = content.motions();
    let mut state = MotionState::new(motions, rates(30), 9);
    let mut unit = pendulum_unit(20.0, 1.0, 3, 30.0);
    let (mut lo, mut hi) = (f32::MAX, f32::MIN);
    for n in 0..600 {
        let frame = state.sample(motions, n);
        let offset = frame.layers.offsets[ROBOT];
        let u = unit(n).clamp(-0.25, 1.25) as f32;
        assert!(
            (offset - Vec2::new(60.0, -20.0) * u).length() < 1e-4,
            "frame {n}: {offset}"
        );
        assert_eq!(frame.layers.offsets[0], Vec2::ZERO, "the bush has no path");
        lo = lo.min(offset.x);
        hi = hi.max(offset.x);
    }
    println!("robot x offset over 20 s: {lo:.1} to {hi:.1} px");
    assert!(hi - lo > 20.0, "the robot travels: {lo}..{hi}");
    // Seconds, not frames: at 60 fps frame 2n is where frame n is at 30 fps.
    let mut fast = MotionState::new(motions, rates(60), 9);
    let mut slow = MotionState::new(motions, rates(30), 9);
    let mut worst = 0f32;
    for n in 0..600 {
        let b = fast.sample(motions, n).layers.offsets[ROBOT];
        if n % 2 == 0 {
            let a = slow.sample(motions, n / 2).layers.offsets[ROBOT];
            worst = worst.max((a - b).length());
        }
    }
    println!("path at 60 fps vs 30 fps, same second: largest gap {worst:.3} px");
    assert!(worst < 0.5, "{worst}");
    // The frames: the robot is drawn moved, and frame n is a function of n.
    let size = content.canvas_size();
    let view = inbetween::runtime::View::identity(size);
    let still = SceneLoader::default().load(&demo_with("").1).unwrap();
    let (mut moved, mut plain) = (
        inbetween::raster::Pixmap::new(size.0, size.1),
        inbetween::raster::Pixmap::new(size.0, size.1),
    );
    let mut s1 = content.new_state(None, size, 30);
    let mut s2 = still.new_state(None, size, 30);
    content.render(&mut s1, 45, &view, &mut moved);
    still.render(&mut s2, 45, &view, &mut plain);
    assert_ne!(moved, plain, "the path moves the robot");
    let mut straight = content.new_state(None, size, 30);
    let mut through = inbetween::raster::Pixmap::new(size.0, size.1);
    for n in 0..=45 {
        content.render(&mut straight, n, &view, &mut through);
    }
    assert_eq!(
        through, moved,
        "frame 45 stepped to equals frame 45 drawn directly"
    );
}

/// `content` with `text` as its retarget file.
fn retargeted(content: &SceneContent, dir: &Path, text: &str) -> Result<SceneContent, String> {
    let file = dir.join(RETARGET_FILE);
    std::fs::write(&file, text).unwrap();
    content.retargeted(&file).map_err(|e| e.to_string())
}

#[test]
fn a_retarget_drives_the_robot_layer_and_path_and_blends_in() {
    let (dir, file) = demo_with("");
    let content = SceneLoader::default().load(&file).unwrap();
    let mut csv = String::from("frame,x\n");
    for k in 0..150 {
        csv += &format!("{k},{}\n", 5.0 + 3.0 * (k as f64 * 0.1).sin());
    }
    std::fs::write(dir.path().join("walk.csv"), csv).unwrap();
    let text = "[wave]\ncomponent = \"robot\"\nlayer = \"all\"\nsource = \"pendulum\"\n\
                amplitude_deg = 10\nlength_m = 0.5\nseed = 4\n\n\
                [stroll]\ncomponent = \"robot\"\nto = [40, 0]\nsource = \"walk.csv\"\ncolumn = \"x\"\n";
    let driven = retargeted(&content, dir.path(), text).unwrap();
    let motions = driven.motions();
    let mut state = MotionState::new(motions, rates(30), 1);
    let mut unit = pendulum_unit(10.0, 0.5, 4, 30.0);
    for n in 0..100u64 {
        let frame = state.sample(motions, n);
        // The demo's robot has one layer and the default overshoot 0.05.
        let want = unit(n).clamp(-0.05, 1.05);
        assert!((frame.layers.phases[0] - want).abs() < 1e-12, "frame {n}");
        let x = 5.0 + 3.0 * (n as f64 * 0.1).sin();
        let u = (x - 2.0) / 6.0;
        let got = frame.layers.offsets[ROBOT].x as f64;
        assert!(
            (got - 40.0 * u).abs() < 0.05,
            "frame {n}: {got} vs {}",
            40.0 * u
        );
    }
    // Swapped in at frame 100: the phase and the offset blend from the scene's motion (the
    // robot's cycle, no path) into the retarget's, without a jump, and then follow it.
    let scene_motions = content.motions();
    let mut live = MotionState::new(scene_motions, rates(30), 1);
    let mut old = MotionState::new(scene_motions, rates(30), 1);
    let mut new = MotionState::new(motions, rates(30), 1);
    for n in 0..100 {
        live.sample(scene_motions, n);
    }
    assert!(live.retarget(scene_motions, motions, 100));
    let mut last = live.sample(scene_motions, 99).layers.phases[0];
    let blend = rates(30).blend_frames();
    for n in 100..100 + blend + 10 {
        let got = live.sample(motions, n);
        let (phase, offset) = (got.layers.phases[0], got.layers.offsets[ROBOT]);
        let a = old.sample(scene_motions, n).layers.phases[0];
        let b = new.sample(motions, n);
        let (b_phase, b_offset) = (b.layers.phases[0], b.layers.offsets[ROBOT]);
        if n < 100 + blend {
            assert!(
                phase >= a.min(b_phase) - 1e-12 && phase <= a.max(b_phase) + 1e-12,
                "frame {n}: {phase} between {a} and {b_phase}"
            );
            assert!(offset.x.abs() <= b_offset.x.abs() + 1e-4, "frame {n}");
        } else {
            assert_eq!(
                phase, b_phase,
                "frame {n}: after the blend, the pendulum alone"
            );
            assert_eq!(offset, b_offset);
        }
        assert!(
            (phase - last).abs() < 0.25,
            "frame {n}: no jump ({last} -> {phase})"
        );
        last = phase;
    }
}

#[test]
fn broken_character_retargets_name_the_file_and_the_key() {
    let (dir, file) = demo_with("");
    let content = SceneLoader::default().load(&file).unwrap();
    std::fs::write(dir.path().join("walk.csv"), "t,x\n0,1\n1,inf\n").unwrap();
    for (text, needle) in [
        (
            "[w]\ncomponent = \"robot\"\nlayer = \"arm\"\nsource = \"pendulum\"\n",
            "key `w.layer`: no layer of `robot` holds a component `arm` (its layers: all)",
        ),
        (
            "[w]\ncomponent = \"robot\"\nsource = \"pendulum\"\n",
            "key `w.component`: `robot` is a character: give `layer = NAME`",
        ),
        (
            "[w]\ncomponent = \"bush\"\nlayer = \"all\"\nsource = \"pendulum\"\n",
            "key `w.layer`: `bush` is a prop",
        ),
        (
            "[w]\ncomponent = \"robot\"\nto = [10, 0]\nsource = \"walk.csv\"\ncolumn = \"x\"\n",
            "key `w.source`",
        ),
        (
            "[w]\ncomponent = \"robot\"\nto = [10, 0]\nsource = \"barma:none\"\n",
            "key `w.source`",
        ),
        (
            "[w]\ncomponent = \"robot\"\nlayer = \"all\"\nsource = \"style:gone.bvh:height\"\n",
            "key `w.source`",
        ),
    ] {
        let err = retargeted(&content, dir.path(), text)
            .err()
            .unwrap_or_else(|| panic!("accepted: {text}"));
        assert!(
            err.contains("retarget.toml") && err.contains(needle),
            "{needle}: {err}"
        );
    }
    // A scene path whose CSV holds NaN fails the load naming the scene, the key and the CSV.
    let (dir, file) = demo_with("path = { to = [30, 0], source = \"walk.csv\", column = \"x\" }");
    std::fs::write(dir.path().join("walk.csv"), "t,x\n0,1\n1,NaN\n").unwrap();
    let err = SceneLoader::default()
        .load(&file)
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("scene.toml")
            && err.contains("key `actor[2].path.source`")
            && err.contains("walk.csv: line 3"),
        "{err}"
    );
}

#[test]
fn a_style_trajectory_drives_the_robot_layer() {
    let Some(data) = testkit::shared_data() else {
        return;
    };
    let (dir, file) = demo_with("");
    std::fs::copy(
        data.join("public/mocap/Boxing_Toes.bvh"),
        dir.path().join("boxer.bvh"),
    )
    .unwrap();
    let content = SceneLoader::default().load(&file).unwrap();
    let text =
        "[crouch]\ncomponent = \"robot\"\nlayer = \"all\"\nsource = \"style:boxer.bvh:height\"\n";
    let driven = retargeted(&content, dir.path(), text).unwrap();
    let motions = driven.motions();
    let mut state = MotionState::new(motions, rates(30), 1);
    let phases: Vec<f64> = (0..30 * 120)
        .map(|n| state.sample(motions, n).layers.phases[0])
        .collect();
    let lo = phases.iter().copied().fold(f64::MAX, f64::min);
    let hi = phases.iter().copied().fold(f64::MIN, f64::max);
    let step = phases
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    println!(
        "boxer height as the robot's phase over 120 s: {lo:.3} to {hi:.3}, largest step {step:.4}"
    );
    assert!(lo >= 0.0 && hi <= 1.0 && hi - lo > 0.9, "{lo}..{hi}");
    assert!(step < 0.1, "the capture plays smoothly: {step}");
    let err = retargeted(
        &content,
        dir.path(),
        "[crouch]\ncomponent = \"robot\"\nlayer = \"all\"\nsource = \"style:boxer.bvh:jump\"\n",
    )
    .err()
    .unwrap();
    assert!(
        err.contains("key `crouch.source`") && err.contains("`jump` is not a style value"),
        "{err}"
    );
}

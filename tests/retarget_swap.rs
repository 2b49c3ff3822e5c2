//! Retarget swap under play: a copy of the garden scene plays headless while another thread
//! rewrites its `retarget.toml` 20 times, at least 0.5 s apart, alternately valid (a new
//! amplitude for the bush's pendulum) and broken (ten different mistakes). Every broken
//! version must be rejected with a message naming the file and the problem while the last
//! good retarget keeps playing; every valid one must be applied without re-preparing
//! pictures, and the frames the sink receives must show the bush at the angle of the new
//! pendulum once the blend is over, judged on frame indices: the bush's sway angle is read
//! back from each presented frame's pixels and compared with the angle the new source has at
//! that frame index.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use inbetween::content::scene::motion::RETARGET_BLEND_SECONDS;
use inbetween::content::scene::{RETARGET_FILE, SceneLoader};
use inbetween::motion::MotionSource;
use inbetween::raster::Pixmap;
use inbetween::render::{Renderer, View};
use inbetween::runtime::pool::Frame;
use inbetween::runtime::{Loader, Options, Rotation, Runtime, Sink, StopReason, watcher};
use inbetween::trajectory::{PendulumSway, SwaySettings};
use testkit::write_whole;

/// Output size: the garden's canvas (so the read-back sees every pixel the warp moved).
const OUT: (u32, u32) = (960, 540);
/// The bush is actor 0 and has the left of the canvas to itself (x < 292), above the grass.
const BUSH_REGION: [u32; 4] = [0, 140, 296, 406];
/// The bush's pivot on the canvas: picture pivot (64, 127) * 2.2 + (10, 150).
const BUSH_PIVOT: [f64; 2] = [150.8, 429.4];
/// Amplitudes (degrees) of the valid versions, in the order written.
const AMPLITUDES: [f64; 10] = [22.0, 3.0, 25.0, 6.0, 18.0, 2.0, 28.0, 8.0, 15.0, 4.0];
/// The bush's pendulum in the garden's retarget file (the amplitude is what changes).
const BUSH_SEED: u64 = 5;

fn bush_settings(amplitude_deg: f64) -> SwaySettings {
    SwaySettings {
        amplitude_rad: amplitude_deg.to_radians(),
        length_m: 1.5,
        damping_per_s: 0.2,
        wind: true,
        fps: 30.0,
        seed: BUSH_SEED,
    }
}

fn valid(amplitude_deg: f64) -> String {
    format!(
        "[flowers]\ncomponent = [\"flower_back\", \"flower_left\", \"flower_right\"]\n\
         source = \"pendulum\"\namplitude_deg = 10\nlength_m = 0.5\ndamping = 0.3\nseed = 11\n\n\
         [bush]\ncomponent = \"bush\"\nsource = \"pendulum\"\namplitude_deg = {amplitude_deg}\n\
         length_m = 1.5\ndamping = 0.2\nseed = {BUSH_SEED}\n"
    )
}

/// Ten broken versions and a piece of the message each must be rejected with.
fn broken() -> [(Vec<u8>, &'static str); 10] {
    let bush = |extra: &str| {
        format!("[bush]\ncomponent = \"bush\"\nsource = \"pendulum\"\nseed = 5\n{extra}")
            .into_bytes()
    };
    [
        (
            b"[bush]\ncomponent = \"bush\"\nsource = \"pend".to_vec(),
            "key `bush.source`: line 3",
        ),
        (
            b"[bush]\ncomponent = \"bushes\"\nsource = \"pendulum\"\n".to_vec(),
            "no actor `bushes` in the scene",
        ),
        (
            bush("amplitude_deg = 200\n"),
            "key `bush.amplitude_deg`: 200: must be 0 to 85",
        ),
        (bush("damping = -1\n"), "damping"),
        (
            bush("amplitud_deg = 12\n"),
            "key `bush.amplitud_deg`: unknown key",
        ),
        (
            b"[bush]\ncomponent = \"bush\"\nsource = \"gone.csv\"\ncolumn = \"deg\"\n".to_vec(),
            "`gone.csv`: file not found",
        ),
        (
            b"[bush]\ncomponent = \"bush\"\nsource = \"sway.csv\"\ncolumn = \"theta\"\n".to_vec(),
            "sway.csv: no column `theta`",
        ),
        (
            b"[bush]\ncomponent = \"adventurer\"\nlayer = \"arm\"\nsource = \"pendulum\"\n"
                .to_vec(),
            "key `bush.layer`: no layer of `adventurer` holds a component `arm`",
        ),
        (bush("pivot = [500, 10]\n"), "key `bush.pivot`"),
        (
            b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xff".to_vec(),
            "retarget.toml",
        ),
    ]
}

/// A fresh copy of `scenes/garden/` in a new temporary folder; returns the scene file.
fn copy_garden() -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/garden");
    let dir = std::env::temp_dir().join(format!("inbetween-retarget-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for entry in std::fs::read_dir(&src).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
    }
    std::fs::write(dir.join("sway.csv"), "t,deg\n0,1\n").unwrap();
    dir.join("scene.toml")
}

/// The mean angle about the bush's pivot of its green pixels in [`BUSH_REGION`] (hills
/// and sky are told apart by their blue), each weighted by how green it is (so an edge
/// pixel moving a fraction of a pixel changes the mean smoothly) and by its distance from
/// the pivot to the power 1.5 (the top moves, the foot stays). `None` when there is none.
fn bush_centroid(p: &Pixmap) -> Option<f64> {
    let [x0, y0, x1, y1] = BUSH_REGION;
    let (mut sum, mut total) = (0.0, 0.0);
    for y in y0..y1 {
        for x in x0..x1 {
            let [r, g, b, _] = p.pixel(x, y);
            let (r, g, b) = (r as f64, g as f64, b as f64);
            let green =
                ((g - b - 70.0) / 40.0).clamp(0.0, 1.0) * ((180.0 - r) / 40.0).clamp(0.0, 1.0);
            if green > 0.0 {
                let (dx, dy) = (
                    x as f64 + 0.5 - BUSH_PIVOT[0],
                    BUSH_PIVOT[1] - y as f64 - 0.5,
                );
                let w = green * (dx * dx + dy * dy).powf(0.75);
                sum += w * dx.atan2(dy);
                total += w;
            }
        }
    }
    (total > 0.0).then(|| sum / total)
}

/// The bush's centroid as a function of its sway angle, rendered by the library for angles
/// -0.6..=0.6 rad: read back by interpolation.
struct Calibration {
    angles: Vec<f64>,
    centroids: Vec<f64>,
}

impl Calibration {
    fn new(scene: &Path) -> Calibration {
        let content = SceneLoader::default().load(scene).unwrap();
        let prepared = content.prepared();
        let view = View::fit(prepared.size, OUT, Rotation::None);
        let mut renderer = Renderer::new();
        let mut out = Pixmap::new(OUT.0, OUT.1);
        let mut poses = vec![0.0; prepared.actors.len()];
        let angles: Vec<f64> = (-120..=120).map(|k| k as f64 * 0.005).collect();
        let centroids = angles
            .iter()
            .map(|a| {
                poses[0] = *a;
                renderer.render(prepared, &poses, &view, [0, 0, 0, 255], &mut out);
                bush_centroid(&out).expect("the bush is in its region")
            })
            .collect::<Vec<_>>();
        assert!(
            centroids.windows(2).all(|w| w[1] > w[0]),
            "the centroid grows with the angle: {centroids:?}"
        );
        Calibration { angles, centroids }
    }

    fn angle(&self, centroid: f64) -> f64 {
        let c = &self.centroids;
        let k = c.partition_point(|v| *v < centroid).clamp(1, c.len() - 1);
        let t = (centroid - c[k - 1]) / (c[k] - c[k - 1]);
        self.angles[k - 1] + t * (self.angles[k] - self.angles[k - 1])
    }
}

/// What the sink saw: (content frame, swaps applied when it was drawn, bush centroid).
type Seen = Arc<Mutex<Vec<(u64, u64, Option<f64>)>>>;

struct Recorder(Seen);

impl Sink for Recorder {
    fn present(&mut self, frame: &Frame, fresh: bool) -> anyhow::Result<()> {
        if fresh {
            let c = bush_centroid(&frame.pixmap);
            self.0
                .lock()
                .unwrap()
                .push((frame.content_n, frame.control_seq, c));
        }
        Ok(())
    }
}

#[test]
fn twenty_retarget_swaps_half_broken_follow_the_new_amplitude_within_the_blend() {
    let scene = copy_garden();
    let retarget = scene.with_file_name(RETARGET_FILE);
    write_whole(&retarget, valid(4.0).as_bytes(), true);
    let calibration = Calibration::new(&scene);
    let initial = SceneLoader::default().load(&scene).unwrap();
    let runtime = Runtime::new(
        initial.clone(),
        Options {
            out_size: Some(OUT),
            ..Options::default()
        },
    );
    let metrics = runtime.metrics();
    let stop = runtime.stop_flag();
    let spec = watcher::WatchSpec {
        main: scene.clone(),
        side: Some(retarget.clone()),
    };
    let w = watcher::spawn(
        SceneLoader::default(),
        &spec,
        initial,
        runtime.swapper(),
        metrics.clone(),
    )
    .unwrap();
    let writer = std::thread::spawn(move || {
        let broken = broken();
        let mut rejections = Vec::new();
        std::thread::sleep(Duration::from_millis(600));
        for i in 0..20usize {
            let (before_applied, before_rejected) = {
                let s = metrics.snapshot();
                (s.reloads_applied, s.reloads_rejected)
            };
            let is_valid = i % 2 == 0;
            let bytes = if is_valid {
                valid(AMPLITUDES[i / 2]).into_bytes()
            } else {
                broken[i / 2].0.clone()
            };
            let written = Instant::now();
            write_whole(&retarget, &bytes, (i / 2) % 2 == 0);
            // Wait for the outcome (the watcher debounces, then the producer swaps).
            loop {
                let s = metrics.snapshot();
                if s.reloads_applied > before_applied || s.reloads_rejected > before_rejected {
                    if !is_valid {
                        rejections.push((s.last_reload.clone(), broken[i / 2].1));
                    }
                    break;
                }
                assert!(
                    written.elapsed() < Duration::from_secs(20),
                    "version {i} had no outcome"
                );
                std::thread::sleep(Duration::from_millis(5));
            }
            // Keep versions at least 0.5 s apart, and give a valid one time to play.
            let hold = if is_valid { 1300 } else { 500 };
            std::thread::sleep(Duration::from_millis(hold).saturating_sub(written.elapsed()));
        }
        std::thread::sleep(Duration::from_millis(300));
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        rejections
    });
    let seen: Seen = Arc::default();
    let (reason, stats) = runtime.run(&mut Recorder(seen.clone())).unwrap();
    let rejections = writer.join().unwrap();
    drop(w);
    println!(
        "{} fresh frames, {} misses, {} applied, {} rejected",
        stats.frames_fresh, stats.misses, stats.reloads_applied, stats.reloads_rejected
    );
    assert_eq!(reason, StopReason::Stopped);
    assert_eq!(stats.reloads_applied, 10);
    assert_eq!(stats.reloads_rejected, 10);
    for (message, needle) in &rejections {
        println!("{message}");
        assert!(
            message.starts_with("rejected: ")
                && message.contains("retarget.toml")
                && message.contains(needle),
            "`{needle}` in {message}"
        );
    }
    assert_eq!(rejections.len(), 10);

    // Judge the frames: swap k (control_seq k) plays AMPLITUDES[k - 1] (k = 0: 4 degrees).
    let seen = seen.lock().unwrap();
    let amplitude = |k: u64| {
        if k == 0 {
            4.0
        } else {
            AMPLITUDES[k as usize - 1]
        }
    };
    let mut sources: Vec<PendulumSway> = (0..=10)
        .map(|k| PendulumSway::new(bush_settings(amplitude(k))).unwrap())
        .collect();
    let first_frame: Vec<Option<u64>> = (0..=10)
        .map(|k| seen.iter().filter(|f| f.1 == k).map(|f| f.0).min())
        .collect();
    let (mut judged, mut telling) = (0, 0);
    let mut worst: f64 = 0.0;
    for &(n, k, centroid) in seen.iter() {
        let measured = calibration.angle(centroid.expect("the bush is drawn in every frame"));
        let want = sources[k as usize].sample(n);
        let start = first_frame[k as usize].unwrap();
        if k == 0 || n >= start + (RETARGET_BLEND_SECONDS * 30.0) as u64 {
            // The blend is over: the new pendulum alone.
            let err = (measured - want).abs();
            worst = worst.max(err);
            assert!(
                err < 0.006,
                "frame {n}, swap {k}: bush at {measured:.4} rad, the new pendulum at {want:.4}"
            );
            judged += 1;
            if k > 0 {
                let old = sources[k as usize - 1].sample(n);
                // A frame where the old amplitude would look clearly different.
                telling += ((old - want).abs() > 0.03) as u32;
            }
        } else {
            // Inside the blend: between the old and the new pendulum.
            let old = sources[k as usize - 1].sample(n);
            let (lo, hi) = (old.min(want) - 0.006, old.max(want) + 0.006);
            assert!(
                (lo..=hi).contains(&measured),
                "frame {n}, {} into swap {k}: {measured:.4} outside [{lo:.4}, {hi:.4}]",
                n - start
            );
        }
    }
    println!(
        "judged {judged} frames after their blend (worst angle error {worst:.4} rad), {telling} where the old amplitude would differ by > 0.03 rad"
    );
    assert!(
        first_frame.iter().all(Option::is_some),
        "every swap was seen"
    );
    assert!(
        telling > 50,
        "the test must be able to tell amplitudes apart"
    );
    std::fs::remove_dir_all(scene.parent().unwrap()).unwrap();
}

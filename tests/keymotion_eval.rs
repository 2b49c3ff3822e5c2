//! Key-motion modes measured on real walk cycles (DESIGN 7), at the silhouette level:
//! for every triplet of frames (i, i+2) -> i+1, fit the displacement field from frame i's
//! outer contour to frame i+2's, move frame i's contour to phase 0.5 (linear and rigid),
//! fill it, and compare with frame i+1's matte (IoU, Chamfer). Next to it: the raw anchor
//! midpoints (direct interpolation, no regression) and copying frame i.
//!
//! Correspondences are the cyclic shift of equal-arc-length samples with the least squared
//! distance (a stand-in until the correspondence stage lands), the same for every method.
//!
//! Slow in a debug build (about 35 fits of 15000 iterations):
//! `cargo test --release --test keymotion_eval -- --ignored --nocapture`.

use std::path::Path;

use glam::Vec2;
use inbetween::keymotion::{ClosedSpline, ContourMotion, Interpolation};
use inbetween::raster::load_picture;
use inbetween::regress::{FieldSettings, fit_displacement_field};
use inbetween::shape::{Contour, Matte, extract_components, fill_polygons, sample_contour};
use nalgebra::Point2;

const ANCHORS: usize = 300;

struct Frame {
    matte: Matte,
    anchors: Vec<Point2<f64>>,
}

fn frame(path: &Path) -> Frame {
    let picture = load_picture(path).expect("frame loads");
    let components = extract_components(&picture, None).expect("frame has a matte");
    let anchors = sample_contour(&components[0].contours[0], ANCHORS, 0)
        .iter()
        .map(|a| Point2::new(a.position.x as f64, a.position.y as f64))
        .collect();
    Frame {
        matte: Matte::from_alpha(&picture),
        anchors,
    }
}

/// `to` re-indexed so that `to[i]` corresponds to `from[i]` (best cyclic shift).
fn pair(from: &[Point2<f64>], to: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let n = from.len();
    let cost = |shift: usize| -> f64 {
        (0..n)
            .map(|i| (to[(i + shift) % n] - from[i]).norm_squared())
            .sum()
    };
    let best = (0..n)
        .min_by(|&a, &b| cost(a).total_cmp(&cost(b)))
        .unwrap_or(0);
    (0..n).map(|i| to[(i + best) % n]).collect()
}

fn fill(points: &[Point2<f64>], like: &Matte) -> Matte {
    let control: Vec<Vec2> = points
        .iter()
        .map(|p| Vec2::new(p.x as f32, p.y as f32))
        .collect();
    let outline = ClosedSpline::new(&control).sample(4);
    fill_polygons(&[Contour::new(outline)], like.width(), like.height())
}

#[derive(Default, Clone, Copy)]
struct Score {
    iou: f64,
    chamfer: f64,
    count: usize,
}

impl Score {
    fn add(&mut self, made: &Matte, truth: &Matte) {
        self.iou += made.iou(truth);
        self.chamfer += made.chamfer_distance(truth);
        self.count += 1;
    }
    fn mean(&self) -> (f64, f64) {
        (
            self.iou / self.count as f64,
            self.chamfer / self.count as f64,
        )
    }
}

#[test]
#[ignore = "about 35 RJMCMC fits; run with --release -- --ignored --nocapture"]
fn rigid_and_linear_key_motions_on_real_walks() {
    let Some(data) = testkit::shared_data() else {
        return;
    };
    let mut sequences: Vec<(String, Vec<std::path::PathBuf>)> = Vec::new();
    for character in ["female_adventurer", "male_adventurer", "robot", "zombie"] {
        let dir = data.join("registry/toon").join(character);
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .expect("toon folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .is_some_and(|n| n.to_string_lossy().contains("walk"))
            })
            .collect();
        files.sort();
        sequences.push((character.to_string(), files));
    }
    let alien = data.join("public/alien");
    if alien.is_dir() {
        let mut files: Vec<_> = std::fs::read_dir(&alien)
            .expect("alien folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "png"))
            .collect();
        files.sort();
        sequences.push(("alien".to_string(), files));
    } else {
        println!("skipping alien: {} not found", alien.display());
    }
    let settings = FieldSettings::default();
    println!(
        "{:<18} {:>8} {:>8} {:>8} {:>8} | Chamfer px: {:>6} {:>6} {:>6} {:>6}",
        "sequence", "copy", "direct", "linear", "rigid", "copy", "direct", "linear", "rigid"
    );
    let mut rigid_wins = 0;
    for (name, files) in &sequences {
        let frames: Vec<Frame> = files.iter().map(|p| frame(p)).collect();
        let mut scores = [Score::default(); 4];
        for i in 0..frames.len().saturating_sub(2) {
            let (a, truth, b) = (&frames[i], &frames[i + 1], &frames[i + 2]);
            let targets = pair(&a.anchors, &b.anchors);
            let direct: Vec<Point2<f64>> = a
                .anchors
                .iter()
                .zip(&targets)
                .map(|(u, v)| u + (v - u) * 0.5)
                .collect();
            let field = fit_displacement_field(&a.anchors, &targets, &settings).expect("fit");
            let displacement = field.mean(&a.anchors).expect("predict");
            scores[0].add(&a.matte, &truth.matte);
            scores[1].add(&fill(&direct, &truth.matte), &truth.matte);
            for (slot, mode) in [(2, Interpolation::Linear), (3, Interpolation::Rigid)] {
                let motion =
                    ContourMotion::new(vec![a.anchors.clone()], vec![displacement.clone()], mode)
                        .expect("shapes agree");
                scores[slot].add(&fill(&motion.at(0.5)[0], &truth.matte), &truth.matte);
            }
        }
        let means: Vec<(f64, f64)> = scores.iter().map(Score::mean).collect();
        println!(
            "{:<18} {:>8.4} {:>8.4} {:>8.4} {:>8.4} | {:>18.3} {:>6.3} {:>6.3} {:>6.3}",
            name,
            means[0].0,
            means[1].0,
            means[2].0,
            means[3].0,
            means[0].1,
            means[1].1,
            means[2].1,
            means[3].1
        );
        if means[3].0 >= means[2].0 {
            rigid_wins += 1;
        }
        // The regression must not lose silhouette accuracy against the raw midpoints by
        // more than the issue allows for the full pipeline (IoU drop <= 0.005).
        assert!(
            means[2].0.max(means[3].0) >= means[1].0 - 0.005,
            "{name}: regression IoU {:?} vs direct {}",
            (means[2].0, means[3].0),
            means[1].0
        );
    }
    println!(
        "rigid at least as good as linear (IoU) on {rigid_wins} of {}",
        sequences.len()
    );
}

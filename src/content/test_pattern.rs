//! A procedural test pattern: content with a known answer for the runtime's tests, the bench,
//! and `inbetween play --test-pattern`. A bar sweeps left to right once per `sweep_frames`
//! and bobs vertically with a noise-driven resonator run by blocks ([`Blocked`], the same
//! machinery as the trajectory sources), over a solid canvas; everything outside the canvas
//! is black letterbox. [`TestPatternLoader`] reads it from a small TOML file.

use std::path::Path;
use std::sync::Arc;

use glam::Vec2;

use crate::error::InputError;
use crate::raster::{MAX_PICTURE_SIDE, Pixmap};
use crate::runtime::content::{Content, Loader, View, read_file, utf8};
use crate::trajectory::{BLOCK_FRAMES, BlockGenerator, Blocked, FADE_FRAMES, block_seed};

/// The test pattern's parameters (all of its picture follows from these, the seed and n).
#[derive(Clone, Debug, PartialEq)]
pub struct TestPattern {
    /// Canvas size in pixels.
    pub canvas: (u32, u32),
    /// Canvas colour (opaque RGB).
    pub background: [u8; 3],
    /// Bar colour (opaque RGB).
    pub bar: [u8; 3],
    /// Bar size in canvas pixels.
    pub bar_size: (f32, f32),
    /// Frames per left-to-right sweep.
    pub sweep_frames: u64,
}

impl Default for TestPattern {
    fn default() -> Self {
        TestPattern {
            canvas: (640, 360),
            background: [32, 48, 96],
            bar: [240, 200, 64],
            bar_size: (40.0, 120.0),
            sweep_frames: 90,
        }
    }
}

/// The bar's bob: a lightly damped resonator, `x' = 2 r cos(w) x - r^2 x_prev + g u`,
/// driven by noise `u` in [-1, 1) keyed by (seed, frame), so any block computes the same
/// steps; each block starts from rest after a warm-up keyed by (seed, block).
#[derive(Debug)]
struct Bob {
    seed: u64,
    state: [f64; 2],
    frame: u64,
}

impl Bob {
    /// Pole radius (damping), below 1.
    const RADIUS: f64 = 0.97;
    /// Angular frequency in radians per frame.
    const OMEGA: f64 = 0.15;
    /// Noise gain.
    const GAIN: f64 = 0.02;
    /// Steps of warm-up before a block (forgets the start from rest: 0.97^200 < 0.3%).
    const WARMUP: u64 = 200;

    fn step(&mut self, key: u64, index: u64) {
        let u = (block_seed(key, index) >> 11) as f64 / (1u64 << 52) as f64 - 1.0;
        let [x, x_prev] = self.state;
        let next = 2.0 * Self::RADIUS * Self::OMEGA.cos() * x
            - Self::RADIUS * Self::RADIUS * x_prev
            + Self::GAIN * u;
        self.state = [next, x];
    }
}

impl BlockGenerator for Bob {
    fn start(&mut self, block: u64, first_frame: u64) {
        self.state = [0.0, 0.0];
        let warmup_key = block_seed(self.seed ^ u64::MAX, block);
        for i in 0..Self::WARMUP {
            self.step(warmup_key, i);
        }
        self.frame = first_frame;
    }

    fn next_value(&mut self) -> f64 {
        let value = self.state[0];
        self.frame += 1;
        self.step(self.seed, self.frame);
        value
    }
}

/// The test pattern's playback state: its bob.
pub struct TestPatternState {
    sway: Blocked<Bob>,
}

impl TestPattern {
    /// The pattern behind an `Arc`, as the runtime takes content.
    pub fn shared(self) -> Arc<Self> {
        Arc::new(self)
    }

    /// The bar's top-left corner in canvas pixels at frame `n` for a sway value.
    pub fn bar_origin(&self, n: u64, sway: f64) -> Vec2 {
        let (cw, ch) = (self.canvas.0 as f32, self.canvas.1 as f32);
        let t = (n % self.sweep_frames.max(1)) as f32 / self.sweep_frames.max(1) as f32;
        let x = t * (cw - self.bar_size.0);
        let y = (ch - self.bar_size.1) * 0.5 * (1.0 + sway.clamp(-1.0, 1.0) as f32);
        Vec2::new(x, y)
    }
}

fn opaque(rgb: [u8; 3]) -> [u8; 4] {
    [rgb[0], rgb[1], rgb[2], 255]
}

/// Output pixel bounds of a canvas rectangle (any quarter-turn keeps it axis-aligned).
fn rect_bounds(view: &View, a: Vec2, b: Vec2) -> (u32, u32, u32, u32) {
    let (ow, oh) = view.out_size();
    let (pa, pb) = (view.apply(a), view.apply(b));
    let lo = pa.min(pb).round().max(Vec2::ZERO);
    let hi = pa.max(pb).round().min(Vec2::new(ow as f32, oh as f32));
    (
        lo.x as u32,
        lo.y as u32,
        hi.x.max(lo.x) as u32,
        hi.y.max(lo.y) as u32,
    )
}

impl Content for TestPattern {
    type State = TestPatternState;

    fn canvas_size(&self) -> (u32, u32) {
        self.canvas
    }

    fn new_state(&self, seed: Option<u64>, _out_size: (u32, u32), _fps: u32) -> TestPatternState {
        let seed = seed.unwrap_or(0);
        let bob = || Bob {
            seed,
            state: [0.0; 2],
            frame: 0,
        };
        TestPatternState {
            sway: Blocked::new(bob, BLOCK_FRAMES, FADE_FRAMES),
        }
    }

    fn render(&self, state: &mut TestPatternState, n: u64, view: &View, out: &mut Pixmap) {
        // One pass: letterbox bars transparent black, the canvas in its colour, then the bar.
        let (w, h) = (out.width(), out.height());
        let (x0, y0, x1, y1) = view.canvas_bounds();
        out.fill_rect([0, 0, w, y0], [0; 4]);
        out.fill_rect([0, y1, w, h], [0; 4]);
        out.fill_rect([0, y0, x0, y1], [0; 4]);
        out.fill_rect([x1, y0, w, y1], [0; 4]);
        out.fill_rect([x0, y0, x1, y1], opaque(self.background));
        let origin = self.bar_origin(n, state.sway.value(n));
        let size = Vec2::new(self.bar_size.0, self.bar_size.1);
        let (x0, y0, x1, y1) = rect_bounds(view, origin, origin + size);
        out.fill_rect([x0, y0, x1, y1], opaque(self.bar));
    }
}

/// The test pattern as a file, so the runtime's hot reload can be exercised end to end:
///
/// ```toml
/// [test_pattern]
/// canvas = [640, 360]
/// background = [32, 48, 96]
/// bar = [240, 200, 64]
/// bar_size = [40, 120]
/// sweep_frames = 90
/// ```
///
/// Every key is optional (defaults as [`TestPattern::default`]). A side file holding only
/// `bar = [r, g, b]` recolours the bar of the content playing (a stand-in for a retarget).
#[derive(Debug, Default)]
pub struct TestPatternLoader;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PatternFile {
    test_pattern: PatternSpec,
}

#[derive(serde::Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct PatternSpec {
    canvas: Option<[u32; 2]>,
    background: Option<[u8; 3]>,
    bar: Option<[u8; 3]>,
    bar_size: Option<[f32; 2]>,
    sweep_frames: Option<u64>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct BarColourFile {
    bar: [u8; 3],
}

fn parse_toml<T: serde::de::DeserializeOwned>(path: &Path, bytes: &[u8]) -> Result<T, InputError> {
    let text = utf8(path, bytes)?;
    toml::from_str(text)
        .map_err(|e| crate::toml_error::input_error(path, text, &e, "test pattern TOML"))
}

/// Whether `path` is a test-pattern file (a TOML file with a `[test_pattern]` table).
pub fn is_test_pattern_file(path: &Path) -> bool {
    crate::input_file::read_text(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| t.get("test_pattern").is_some_and(|v| v.is_table()))
}

impl Loader for TestPatternLoader {
    type Content = TestPattern;

    fn parse(&mut self, path: &Path, bytes: &[u8]) -> Result<Arc<TestPattern>, InputError> {
        let spec = parse_toml::<PatternFile>(path, bytes)?.test_pattern;
        let d = TestPattern::default();
        let canvas = spec.canvas.map_or(d.canvas, |[w, h]| (w, h));
        if canvas.0 == 0
            || canvas.1 == 0
            || canvas.0 > MAX_PICTURE_SIDE
            || canvas.1 > MAX_PICTURE_SIDE
        {
            return Err(InputError::key(
                path,
                "test_pattern.canvas",
                format!(
                    "{} x {} is not a usable size (1 to {MAX_PICTURE_SIDE} a side)",
                    canvas.0, canvas.1
                ),
            ));
        }
        let bar_size = spec.bar_size.map_or(d.bar_size, |[w, h]| (w, h));
        let fits = |v: f32, limit: u32| v.is_finite() && v > 0.0 && v <= limit as f32;
        if !fits(bar_size.0, canvas.0) || !fits(bar_size.1, canvas.1) {
            return Err(InputError::key(
                path,
                "test_pattern.bar_size",
                "must be positive and fit inside the canvas",
            ));
        }
        let sweep_frames = spec.sweep_frames.unwrap_or(d.sweep_frames);
        if sweep_frames == 0 {
            return Err(InputError::key(
                path,
                "test_pattern.sweep_frames",
                "must be at least 1",
            ));
        }
        Ok(Arc::new(TestPattern {
            canvas,
            background: spec.background.unwrap_or(d.background),
            bar: spec.bar.unwrap_or(d.bar),
            bar_size,
            sweep_frames,
        }))
    }

    fn apply_side_file(
        &mut self,
        current: &Arc<TestPattern>,
        path: &Path,
    ) -> Result<Arc<TestPattern>, InputError> {
        let side: BarColourFile = parse_toml(path, &read_file(path)?)?;
        Ok(Arc::new(TestPattern {
            bar: side.bar,
            ..(**current).clone()
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::content::Rotation;

    #[test]
    fn pattern_letterboxes_and_draws_the_bar_where_predicted() {
        let pat = TestPattern::default();
        let mut st = pat.new_state(Some(1), (1280, 1280), 30);
        let view = View::fit(pat.canvas, (1280, 1280), Rotation::None);
        let mut out = Pixmap::new(1280, 1280);
        pat.render(&mut st, 45, &view, &mut out);
        // 640x360 scaled x2 into 1280x1280: bars of 280 px above and below.
        assert_eq!(out.pixel(5, 100), [0, 0, 0, 0]);
        assert_eq!(out.pixel(5, 300), [32, 48, 96, 255]);
        let sway = pat.new_state(Some(1), (1, 1), 30).sway.value(45);
        let o = view.apply(pat.bar_origin(45, sway) + Vec2::new(20.0, 60.0));
        assert_eq!(out.pixel(o.x as u32, o.y as u32), [240, 200, 64, 255]);
    }

    #[test]
    fn loader_reads_a_file_and_names_bad_keys() {
        let dir = std::env::temp_dir().join(format!("inbetween-pattern-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.toml");
        std::fs::write(
            &good,
            "[test_pattern]\ncanvas = [320, 200]\nbar = [1, 2, 3]\n",
        )
        .unwrap();
        let p = TestPatternLoader.load(&good).unwrap();
        assert_eq!((p.canvas, p.bar), ((320, 200), [1, 2, 3]));
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, "[test_pattern]\ncanvas = [0, 200]\n").unwrap();
        let err = TestPatternLoader.load(&bad).unwrap_err().to_string();
        assert!(
            err.contains("bad.toml") && err.contains("test_pattern.canvas"),
            "{err}"
        );
        std::fs::write(&bad, "[test_pattern\n").unwrap();
        let err = TestPatternLoader.load(&bad).unwrap_err().to_string();
        assert!(err.contains("bad.toml") && err.contains("line 1"), "{err}");
        let side = dir.join("side.toml");
        std::fs::write(&side, "bar = [9, 9, 9]\n").unwrap();
        let recoloured = TestPatternLoader.apply_side_file(&p, &side).unwrap();
        assert_eq!((recoloured.canvas, recoloured.bar), ((320, 200), [9, 9, 9]));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_bob_moves_and_follows_its_seed() {
        let pat = TestPattern::default();
        let mut a = pat.new_state(Some(3), (1, 1), 30).sway;
        let values: Vec<f64> = (0..600).map(|n| a.value(n)).collect();
        let peak = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            peak > 0.05 && peak < 1.0,
            "the bar bobs within the canvas: {peak}"
        );
        let mut b = pat.new_state(Some(4), (1, 1), 30).sway;
        assert_ne!(a.value(5000), b.value(5000));
    }
}

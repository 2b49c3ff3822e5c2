//! The style figure as runtime [`Content`]: a fitted style model synthesised and drawn for
//! frame n (an orbiting camera, the style pad with the training styles), steered by a
//! scripted style curve (`style play --path FILE.csv`) or by the mouse through [`Steer`]
//! ([`super::style_window`] writes it). `style/` keeps the model and the math; this is the
//! player's side of it.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::csv_input::{csv_records, field, record_line};
use crate::error::InputError;
use crate::raster::Pixmap;
use crate::runtime::{Content, View};
use crate::style::draw::{self, Camera, PadLayout};
use crate::style::model::{StyleModel, Synthesiser};
use crate::style::pgmm::Synthesis;

/// Seconds for one turn of the orbiting camera.
pub const ORBIT_SECONDS: f64 = 24.0;

/// The style value the mouse last set, shared by the window (writer) and the producer
/// (reader) without locks.
#[derive(Debug)]
pub struct Steer {
    bits: [AtomicU64; 2],
}

impl Steer {
    fn new(theta: [f64; 2]) -> Self {
        Steer {
            bits: theta.map(|t| AtomicU64::new(t.to_bits())),
        }
    }

    /// Sets the style value (first two dimensions).
    pub fn set(&self, theta: [f64; 2]) {
        for (b, t) in self.bits.iter().zip(theta) {
            b.store(t.to_bits(), Ordering::Relaxed);
        }
    }

    /// The current style value (first two dimensions).
    pub fn get(&self) -> [f64; 2] {
        [0, 1].map(|k| f64::from_bits(self.bits[k].load(Ordering::Relaxed)))
    }
}

/// A style model prepared for playback.
pub struct StyleContent {
    model: Arc<StyleModel>,
    mode: Synthesis,
    size: (u32, u32),
    pad: PadLayout,
    pad_background: Pixmap,
    /// Scripted style values, frame-major; `None`: the mouse steers.
    path: Option<Vec<f64>>,
    steer: Arc<Steer>,
    mean: Vec<f64>,
    scale: f64,
}

impl StyleContent {
    /// Content drawing at `size`, steered by `path` (frame-major style values) or the mouse.
    pub fn new(
        model: Arc<StyleModel>,
        mode: Synthesis,
        size: (u32, u32),
        path: Option<Vec<f64>>,
    ) -> Self {
        let s = model.style_dims();
        let ranges = model.style_ranges();
        let pad = PadLayout::new(size, &ranges);
        let axes: Vec<(&str, &str)> = model.kinds.iter().map(|k| (k.name(), k.unit())).collect();
        let pad_background = pad.background(&model.training_styles, s, &axes);
        let frames = model.training_frames().max(1) as f64;
        let mean: Vec<f64> = (0..s)
            .map(|k| model.training_styles.iter().skip(k).step_by(s).sum::<f64>() / frames)
            .collect();
        // Fit a standing figure (about two legs of root height) into 80% of the height.
        let stature = 2.4 * model.codec.height_scale;
        let scale = 0.8 * f64::from(size.1) / stature.max(1e-9);
        let steer = Arc::new(Steer::new([mean[0], mean.get(1).copied().unwrap_or(0.0)]));
        StyleContent {
            model,
            mode,
            size,
            pad,
            pad_background,
            path,
            steer,
            mean,
            scale,
        }
    }

    /// Where the window sink writes the mouse's style value.
    pub fn steer(&self) -> Arc<Steer> {
        self.steer.clone()
    }

    /// The pad's place on the picture.
    pub fn pad(&self) -> PadLayout {
        self.pad
    }

    /// The style value of frame `n`, written to `theta`.
    pub fn style_at(&self, n: u64, theta: &mut [f64]) {
        let s = theta.len();
        match &self.path {
            Some(path) if !path.is_empty() => {
                let rows = (path.len() / s) as u64;
                let i = (n % rows) as usize;
                theta.copy_from_slice(&path[i * s..(i + 1) * s]);
            }
            _ => {
                theta.copy_from_slice(&self.mean);
                let mouse = self.steer.get();
                for (t, m) in theta.iter_mut().zip(mouse) {
                    *t = m;
                }
            }
        }
    }
}

/// The producer's per-playback state: synthesis buffers and the current style value.
pub struct StyleState {
    synth: Synthesiser,
    theta: Vec<f64>,
}

impl Content for StyleContent {
    type State = StyleState;

    fn canvas_size(&self) -> (u32, u32) {
        self.size
    }

    fn new_state(&self, _seed: Option<u64>, _out_size: (u32, u32), _fps: u32) -> StyleState {
        StyleState {
            synth: Synthesiser::new(&self.model),
            theta: vec![0.0; self.model.style_dims()],
        }
    }

    fn render(&self, state: &mut StyleState, n: u64, _view: &View, out: &mut Pixmap) {
        // Playback sets the output size to the canvas size, so canvas pixels are output
        // pixels and the pad is hit-tested in the same coordinates the mouse reports.
        self.style_at(n, &mut state.theta);
        state.synth.synthesise(&self.model, &state.theta, self.mode);
        draw::fill(out, draw::BACKGROUND);
        let camera = Camera {
            angle: std::f64::consts::TAU * n as f64 / (30.0 * ORBIT_SECONDS),
            scale: self.scale,
            origin: (f64::from(out.width()) * 0.58, f64::from(out.height()) * 0.9),
        };
        let fig = &state.synth.figure;
        draw::figure(
            out,
            &camera,
            self.model.skeleton.joints.iter().map(|j| j.parent),
            &fig.joints,
            &fig.tips,
        );
        self.pad.blit(&self.pad_background, out, &state.theta);
    }
}

/// Reads a scripted style curve: one row per frame with `s` numbers separated by commas
/// (read as every CSV input is, [`crate::csv_input`]); a first line that is not numeric is a
/// header and skipped.
pub fn read_style_path(path: &Path, s: usize) -> Result<Vec<f64>, InputError> {
    let text = crate::input_file::read_text(path)?;
    let mut values = Vec::new();
    for record in csv_records(&text, false).records() {
        let record = record.map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
        let line = record_line(&record);
        let row: Result<Vec<f64>, _> = (0..record.len())
            .map(|i| field(&record, i).parse::<f64>())
            .collect();
        match row {
            Ok(row) if row.len() == s && row.iter().all(|v| v.is_finite()) => values.extend(row),
            Err(_) if line == 1 => continue,
            _ => {
                return Err(InputError::file(
                    path,
                    format!("line {line}: expected {s} numbers separated by commas"),
                ));
            }
        }
    }
    if values.is_empty() {
        return Err(InputError::file(path, "no style values"));
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_style_curve_reads_quoted_fields_crlf_and_skips_its_header() {
        let dir = testkit::TempDir::new("style-path").unwrap();
        let path = dir.path().join("curve.csv");
        std::fs::write(
            &path,
            "\"height\",reach\r\n140, \"28.5\"\r\n# a pause\r\n\r\n139.5,29\r\n",
        )
        .unwrap();
        assert_eq!(
            read_style_path(&path, 2).unwrap(),
            vec![140.0, 28.5, 139.5, 29.0]
        );
        std::fs::write(&path, "height,reach\r\n140,28\r\n141\r\n").unwrap();
        let err = read_style_path(&path, 2).unwrap_err().to_string();
        assert!(
            err.contains("curve.csv") && err.contains("line 3: expected 2 numbers"),
            "{err}"
        );
        std::fs::write(&path, "height,reach\n").unwrap();
        let err = read_style_path(&path, 2).unwrap_err().to_string();
        assert!(err.contains("no style values"), "{err}");
    }
}

//! Motion sources built on trajectories: a pendulum's sway and a forecast series.
//!
//! Both are [`MotionSource`]s whose value at frame n is a function of (parameters, seed, n):
//! they run inside [`Blocked`], so any frame costs at most one warm-up and one block of
//! steps, and sampling consecutive frames costs one step and allocates nothing.

use std::sync::Arc;

use crate::motion::MotionSource;

use super::blocks::{BlockGenerator, Blocked};
use super::forecast::Forecaster;
use super::model::ArmaModel;
use super::pendulum::{Pendulum, PendulumState, Wind};

/// Block length of every trajectory source: 60 s at 30 fps.
pub const BLOCK_FRAMES: u64 = 1800;

/// Cross-fade between blocks: one second at 30 fps.
pub const FADE_FRAMES: u64 = 30;

/// The default growth of a sway's bend angle with normalised distance `d` from its pivot
/// (0 at the pivot, 1 at the reach): `angle(d) = theta * d^BEND_EXPONENT`. Above 1 the root
/// stays stiff and the top does most of the bending, as a stem does; 0 turns the picture
/// rigidly. It belongs to the sway (what a pendulum angle means for a picture): scenes and
/// retargets default to it, and the renderer only applies the exponent it is given.
pub const BEND_EXPONENT: f32 = 1.5;

/// Mixes a seed and a block index into a new seed (SplitMix64 finaliser).
pub fn block_seed(seed: u64, block: u64) -> u64 {
    let mut z = seed ^ block.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Why a sway source cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SwayError {
    /// A parameter is out of its range.
    #[error("{name} = {value}: {what}")]
    Parameter {
        /// The parameter's name as scene and retarget files spell it (`amplitude_deg`,
        /// `length_m`, `damping`, `fps`).
        name: &'static str,
        /// The value given (degrees for the amplitude).
        value: f64,
        /// The allowed range.
        what: &'static str,
    },
}

impl SwayError {
    /// The file key at fault and what is wrong with its value, for an error naming that key.
    pub fn key_and_problem(&self) -> (&'static str, String) {
        let SwayError::Parameter { name, value, what } = self;
        (name, format!("{value}: must be {what}"))
    }
}

/// The highest frame rate a sway steps at (a display loop runs at most 240).
const MAX_FPS: f64 = 1000.0;

/// The largest sway amplitude accepted, in degrees (a sway, not a loop-the-loop).
pub const MAX_SWAY_AMPLITUDE_DEG: f64 = 85.0;

/// Parameters of a pendulum sway.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwaySettings {
    /// Peak sway angle in radians, the largest angle a swing reaches: with wind, each
    /// swing's peak lies between 0.84 and 1.16 times it (gusts rise and fall over tens of
    /// seconds), from the first frame on; without wind, the release angle.
    pub amplitude_rad: f64,
    /// Pendulum length in metres (a longer stem sways slower).
    pub length_m: f64,
    /// Damping in 1/s (> 0).
    pub damping_per_s: f64,
    /// Whether wind drives the sway (on by default: without it a sway dies out).
    pub wind: bool,
    /// Frame rate.
    pub fps: f64,
    /// Seed of the wind's gusts.
    pub seed: u64,
}

impl Default for SwaySettings {
    fn default() -> Self {
        SwaySettings {
            amplitude_rad: 8f64.to_radians(),
            length_m: 1.0,
            damping_per_s: 0.3,
            wind: true,
            fps: 30.0,
            seed: 0,
        }
    }
}

impl SwaySettings {
    /// Checks every parameter against its range: the one check that scene sway tables,
    /// retargets and [`PendulumSway::new`] share, so all three accept the same values.
    pub fn validate(&self) -> Result<(), SwayError> {
        let check = |name, value: f64, ok: bool, what| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(SwayError::Parameter { name, value, what })
            }
        };
        let a = self.amplitude_rad.to_degrees();
        check(
            "amplitude_deg",
            a,
            (0.0..=MAX_SWAY_AMPLITUDE_DEG).contains(&a),
            "0 to 85 degrees",
        )?;
        let l = self.length_m;
        check("length_m", l, l > 0.01 && l < 1000.0, "0.01 to 1000 m")?;
        let c = self.damping_per_s;
        check(
            "damping",
            c,
            c > 0.0 && c < 100.0,
            "above 0 and below 100 per second",
        )?;
        check(
            "fps",
            self.fps,
            (1.0..=MAX_FPS).contains(&self.fps),
            "1 to 1000 frames a second",
        )
    }
}

/// The pendulum run by one block of a [`PendulumSway`].
#[derive(Debug)]
struct SwayGenerator {
    pendulum: Pendulum,
    wind: Option<Wind>,
    fps: f64,
    release: f64,
    /// Warm-up frames before each block (wind on): long enough for the damping to forget
    /// the start from rest to one part in a thousand.
    warmup: u64,
    /// Without wind the sway is below 1e-9 rad after this frame and is held there.
    still_after: u64,
    state: PendulumState,
    /// The frame the state is at; a warm-up starts before frame 0 (negative), so the first
    /// frames already sway at full amplitude.
    frame: i64,
}

impl SwayGenerator {
    fn advance(&mut self) {
        let t = self.frame as f64 / self.fps;
        let force = |t: f64| self.wind.as_ref().map_or(0.0, |w| w.force(t));
        self.state = self.pendulum.frame_step(self.state, t, self.fps, &force);
        self.frame += 1;
    }
}

impl BlockGenerator for SwayGenerator {
    fn start(&mut self, _block: u64, first_frame: u64) {
        let first_frame = first_frame as i64;
        let until = if self.wind.is_some() {
            // The wind is a function of absolute time, so every block's warm-up (the first
            // one's before time 0) sees the same gusts and all blocks agree to within the
            // forgotten start.
            self.frame = first_frame - self.warmup as i64;
            self.state = PendulumState::default();
            first_frame
        } else {
            self.frame = 0;
            self.state = PendulumState {
                theta: self.release,
                omega: 0.0,
            };
            first_frame.min(self.still_after as i64)
        };
        while self.frame < until {
            self.advance();
        }
        self.frame = first_frame;
    }

    fn next_value(&mut self) -> f64 {
        let theta = self.state.theta;
        if self.wind.is_some() || self.frame < self.still_after as i64 {
            self.advance();
        } else {
            self.frame += 1;
        }
        theta
    }
}

/// A plant's sway angle (radians) from a damped pendulum, wind-driven by default.
#[derive(Debug)]
pub struct PendulumSway {
    blocks: Blocked<SwayGenerator>,
}

impl PendulumSway {
    /// A sway source with these settings.
    pub fn new(settings: SwaySettings) -> Result<PendulumSway, SwayError> {
        settings.validate()?;
        let pendulum = Pendulum {
            length_m: settings.length_m,
            damping_per_s: settings.damping_per_s,
        };
        let c = settings.damping_per_s;
        let forget_s = (2.0 * 1000f64.ln() / c).clamp(10.0, 120.0);
        let decay_s = 2.0 * (settings.amplitude_rad.max(1e-9) / 1e-9).ln() / c;
        let warmup = (forget_s * settings.fps).ceil() as u64;
        let still_after = if settings.wind {
            0
        } else {
            (decay_s * settings.fps).ceil() as u64
        };
        let make = || SwayGenerator {
            pendulum,
            wind: settings
                .wind
                .then(|| Wind::for_sway(&pendulum, settings.amplitude_rad, settings.seed)),
            fps: settings.fps,
            release: settings.amplitude_rad,
            warmup,
            still_after,
            state: PendulumState::default(),
            frame: 0,
        };
        Ok(PendulumSway {
            blocks: Blocked::new(make, BLOCK_FRAMES, FADE_FRAMES),
        })
    }
}

impl MotionSource for PendulumSway {
    fn sample(&mut self, n: u64) -> f64 {
        self.blocks.value(n)
    }
}

/// The forecast run by one block of a [`ForecastSource`].
#[derive(Debug)]
struct ForecastGenerator {
    model: Arc<ArmaModel>,
    /// Series the model was fitted on: each block starts from p of its values.
    history: Arc<Vec<f64>>,
    noise_scale: f64,
    seed: u64,
    warmup: u64,
    forecaster: Forecaster,
}

impl BlockGenerator for ForecastGenerator {
    fn start(&mut self, block: u64, _first_frame: u64) {
        let seed = block_seed(self.seed, block);
        let p = self.model.p();
        let starts = self.history.len().saturating_sub(p).max(1) as u64;
        let offset = (seed % starts) as usize;
        let end = (offset + p).min(self.history.len());
        self.forecaster = Forecaster::new(
            &self.model,
            &self.history[offset..end],
            self.noise_scale,
            seed,
        );
        for _ in 0..self.warmup {
            self.forecaster.step();
        }
    }

    fn next_value(&mut self) -> f64 {
        self.forecaster.step()
    }
}

/// A series forecast frame by frame from a fitted (B)ARMA model with innovations: a
/// character's phase, or a sway fitted to a pendulum. Never repeats exactly, and is still a
/// function of (model, seed, n).
#[derive(Debug)]
pub struct ForecastSource {
    blocks: Blocked<ForecastGenerator>,
    clamp: Option<[f64; 2]>,
}

impl ForecastSource {
    /// Forecasts `model` (fitted on `history`) with innovations of standard deviation
    /// `noise_scale`, each block warmed up for `warmup` frames. `clamp`, when given, bounds
    /// the output (a phase that must stay on its key-motions); `None` lets the forecast
    /// extrapolate past them.
    pub fn new(
        model: Arc<ArmaModel>,
        history: Arc<Vec<f64>>,
        noise_scale: f64,
        seed: u64,
        warmup: u64,
        clamp: Option<[f64; 2]>,
    ) -> ForecastSource {
        let make = || ForecastGenerator {
            forecaster: Forecaster::new(&model, &history, noise_scale, seed),
            model: model.clone(),
            history: history.clone(),
            noise_scale,
            seed,
            warmup,
        };
        ForecastSource {
            blocks: Blocked::new(make, BLOCK_FRAMES, FADE_FRAMES),
            clamp,
        }
    }
}

impl MotionSource for ForecastSource {
    fn sample(&mut self, n: u64) -> f64 {
        let v = self.blocks.value(n);
        match self.clamp {
            Some([lo, hi]) => v.clamp(lo, hi),
            None => v,
        }
    }
}

/// A recorded series played in a loop (a CSV sway): frame n shows `values[n mod P]`, where
/// the loop period P leaves the last `fade` values out, and the first `fade` frames of every
/// repeat cross-fade from those left-out values (the recording's own continuation) into the
/// start, so the loop point neither jumps nor stalls. Stateless: any frame costs the same.
#[derive(Debug, Clone)]
pub struct LoopedSeries {
    values: Arc<[f64]>,
    fade: usize,
}

impl LoopedSeries {
    /// Loops `values` (at least one) with a seam cross-fade of up to [`FADE_FRAMES`] frames
    /// (at most a quarter of the series).
    pub fn new(values: Arc<[f64]>) -> LoopedSeries {
        let fade = (FADE_FRAMES as usize).min(values.len() / 4);
        LoopedSeries { values, fade }
    }

    /// Frames before the loop repeats.
    pub fn period(&self) -> usize {
        self.values.len() - self.fade
    }
}

impl MotionSource for LoopedSeries {
    fn sample(&mut self, n: u64) -> f64 {
        let Some(&first) = self.values.first() else {
            return 0.0;
        };
        let period = self.period().max(1);
        let m = (n % period as u64) as usize;
        let v = self.values.get(m).copied().unwrap_or(first);
        if m >= self.fade || n < period as u64 {
            return v;
        }
        let w = (m + 1) as f64 / (self.fade + 1) as f64;
        let carried = self.values[period + m];
        carried + (v - carried) * w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sway_at_frame_1e8_equals_stepping_from_its_block_start() {
        let settings = SwaySettings::default();
        let n = 100_000_000u64;
        let mut direct = PendulumSway::new(settings).unwrap();
        let value = direct.sample(n);
        let mut stepped = PendulumSway::new(settings).unwrap();
        let start = (n / BLOCK_FRAMES) * BLOCK_FRAMES - FADE_FRAMES - 5;
        let mut last = 0.0;
        for m in start..=n {
            last = stepped.sample(m);
        }
        assert_eq!(value, last);
        assert!(value.abs() < 2.0 * settings.amplitude_rad);
    }

    #[test]
    fn sway_stays_alive_and_near_its_amplitude() {
        let settings = SwaySettings {
            amplitude_rad: 6f64.to_radians(),
            ..SwaySettings::default()
        };
        let mut s = PendulumSway::new(settings).unwrap();
        let values: Vec<f64> = (0..30 * 600).map(|n| s.sample(n)).collect();
        for window in values.chunks(30 * 60) {
            let peak = window.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(
                peak > 0.3 * settings.amplitude_rad && peak < 1.5 * settings.amplitude_rad,
                "peak {peak}"
            );
        }
        // Consecutive frames never jump (block fades included): at most the peak angular
        // speed times a frame.
        let w = Pendulum {
            length_m: 1.0,
            damping_per_s: 0.3,
        }
        .natural_frequency();
        let max_step = values
            .windows(2)
            .map(|p| (p[1] - p[0]).abs())
            .fold(0.0, f64::max);
        assert!(
            max_step < 1.5 * w * settings.amplitude_rad / 30.0,
            "{max_step}"
        );
    }

    #[test]
    fn sway_without_wind_is_a_decaying_release() {
        let settings = SwaySettings {
            wind: false,
            ..SwaySettings::default()
        };
        let mut s = PendulumSway::new(settings).unwrap();
        assert_eq!(s.sample(0), settings.amplitude_rad);
        assert!(s.sample(30 * 3600).abs() < 1e-8);
    }

    #[test]
    fn a_looped_series_repeats_without_a_jump() {
        // A ramp 0..=199: a plain loop would jump by 199 at the seam.
        let values: Arc<[f64]> = (0..200).map(|i| i as f64).collect();
        let mut s = LoopedSeries::new(values);
        assert_eq!(s.period(), 200 - FADE_FRAMES as usize);
        let period = s.period() as u64;
        assert_eq!(
            s.sample(5),
            5.0,
            "the first pass plays the series as recorded"
        );
        assert_eq!(s.sample(period + 40), 40.0);
        assert_eq!(s.sample(3 * period + 40), 40.0, "it repeats");
        // Across the seam: the recording's continuation, fading into the start.
        let seam: Vec<f64> = (period - 2..period + FADE_FRAMES + 2)
            .map(|n| s.sample(n))
            .collect();
        assert!(seam.iter().all(|v| (0.0..200.0).contains(v)));
        assert!((seam[2] - period as f64).abs() < period as f64 / 20.0);
        let steps: Vec<f64> = seam.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        let biggest = steps.iter().copied().fold(0.0, f64::max);
        assert!(biggest < 10.0, "no jump at the seam: {steps:?}");
    }

    #[test]
    fn bad_sway_settings_are_named() {
        let bad = SwaySettings {
            damping_per_s: 0.0,
            ..SwaySettings::default()
        };
        let err = PendulumSway::new(bad).unwrap_err().to_string();
        assert!(err.contains("damping"), "{err}");
    }
}

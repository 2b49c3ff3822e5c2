//! The simple pendulum: the physical source of sway, and the series BARMA learns from.
//!
//! `theta'' = -(g/L) sin(theta) - c theta' + wind(t)`, integrated with classical RK4 at a
//! fixed number of substeps per frame. The wind is a smooth, seeded gust signal (a few
//! sinusoids near the pendulum's natural frequency, so their beats make gusts) whose strength
//! is set from the sway amplitude wanted: a driven sway never dies out.

use std::f64::consts::TAU;

use rand::RngExt;

use crate::seeded_rng::seeded_rng;

/// Standard gravity in m/s^2.
pub const GRAVITY: f64 = 9.81;

/// RK4 substeps per frame used by [`Pendulum::simulate`]: at 30 fps and a 1 m pendulum this
/// keeps the integration error far below anything a forecast is judged on (1e-9 rad).
pub const SUBSTEPS_PER_FRAME: u32 = 8;

/// The physical constants of one pendulum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pendulum {
    /// Length in metres (sets the small-angle period `2 pi sqrt(L/g)`).
    pub length_m: f64,
    /// Velocity damping `c` in 1/s; the amplitude decays like `exp(-c t / 2)`.
    pub damping_per_s: f64,
}

/// Angle and angular velocity of a pendulum (radians, radians per second).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PendulumState {
    /// Angle from the vertical in radians.
    pub theta: f64,
    /// Angular velocity in radians per second.
    pub omega: f64,
}

impl Pendulum {
    /// The natural angular frequency `sqrt(g/L)` in rad/s.
    pub fn natural_frequency(&self) -> f64 {
        (GRAVITY / self.length_m).sqrt()
    }

    /// The angular frequency (rad/s) of a free swing of amplitude `theta0` radians: the
    /// natural frequency slowed by the exact large-swing period, `T = 4 sqrt(L/g) K(k)`
    /// with `k = sin(theta0 / 2)` (K by the arithmetic-geometric mean).
    pub fn swing_frequency(&self, theta0: f64) -> f64 {
        let k = (theta0 / 2.0).sin();
        let (mut a, mut b) = (1.0f64, (1.0 - k * k).max(0.0).sqrt());
        for _ in 0..8 {
            (a, b) = (0.5 * (a + b), (a * b).sqrt());
        }
        self.natural_frequency() * a
    }

    /// Angular acceleration at a state and a forcing (rad/s^2).
    fn acceleration(&self, theta: f64, omega: f64, forcing: f64) -> f64 {
        -(GRAVITY / self.length_m) * theta.sin() - self.damping_per_s * omega + forcing
    }

    /// One RK4 step of length `dt` starting at time `t`, with forcing `wind(t)`.
    pub fn rk4_step(
        &self,
        state: PendulumState,
        t: f64,
        dt: f64,
        wind: &impl Fn(f64) -> f64,
    ) -> PendulumState {
        let PendulumState { theta, omega } = state;
        let half = 0.5 * dt;
        let f0 = wind(t);
        let fh = wind(t + half);
        let f1 = wind(t + dt);
        let k1t = omega;
        let k1w = self.acceleration(theta, omega, f0);
        let k2t = omega + half * k1w;
        let k2w = self.acceleration(theta + half * k1t, k2t, fh);
        let k3t = omega + half * k2w;
        let k3w = self.acceleration(theta + half * k2t, k3t, fh);
        let k4t = omega + dt * k3w;
        let k4w = self.acceleration(theta + dt * k3t, k4t, f1);
        PendulumState {
            theta: theta + dt / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t),
            omega: omega + dt / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w),
        }
    }

    /// Advances `state` by one frame of `1/fps` seconds starting at time `t`.
    pub fn frame_step(
        &self,
        state: PendulumState,
        t: f64,
        fps: f64,
        wind: &impl Fn(f64) -> f64,
    ) -> PendulumState {
        let dt = 1.0 / (fps * SUBSTEPS_PER_FRAME as f64);
        (0..SUBSTEPS_PER_FRAME).fold(state, |s, i| self.rk4_step(s, t + i as f64 * dt, dt, wind))
    }

    /// The angle (radians) at frames 0..frames of a release from rest at `theta0` radians,
    /// optionally driven by `wind`.
    pub fn simulate(&self, theta0: f64, fps: f64, frames: usize, wind: Option<&Wind>) -> Vec<f64> {
        let force = |t: f64| wind.map_or(0.0, |w| w.force(t));
        let mut state = PendulumState {
            theta: theta0,
            omega: 0.0,
        };
        let mut out = Vec::with_capacity(frames);
        for n in 0..frames {
            out.push(state.theta);
            state = self.frame_step(state, n as f64 / fps, fps, &force);
        }
        out
    }
}

/// Number of sinusoids in a gust signal.
const GUST_COMPONENTS: usize = 3;

/// Each gust sinusoid's frequency relative to the swing's own, and its share of the wanted
/// sway amplitude: one component at the swing frequency carries the amplitude, and two
/// detuned ones of 8 % each beat against it (periods of tens of seconds), so every
/// swing peaks between 0.84 and 1.16 times the amplitude and the peaks rise and fall slowly.
const GUSTS: [(f64, f64); GUST_COMPONENTS] = [(0.93, 0.08), (1.0, 1.0), (1.06, 0.08)];

/// A smooth, seeded wind forcing (rad/s^2): a few sinusoids near the pendulum's swing
/// frequency whose beats make gusts, each scaled so its steady-state response has its share
/// of the wanted sway amplitude (see [`GUSTS`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Wind {
    amplitude: [f64; GUST_COMPONENTS],
    frequency: [f64; GUST_COMPONENTS],
    phase: [f64; GUST_COMPONENTS],
}

impl Wind {
    /// Wind that sways `pendulum` with peaks of `sway_rad` (each between 0.84 and 1.16 times
    /// it, rising and falling over tens of seconds), seeded so two plants with different
    /// seeds never sway in step. The gusts are tuned to the swing frequency at that
    /// amplitude (a wide swing is slower than a small one), and the response gain is the
    /// linear one of the pendulum linearised at that swing.
    pub fn for_sway(pendulum: &Pendulum, sway_rad: f64, seed: u64) -> Wind {
        let mut rng = seeded_rng(seed ^ 0x5749_4e44_5357_4159);
        let w0 = pendulum.swing_frequency(sway_rad);
        let c = pendulum.damping_per_s;
        let mut wind = Wind {
            amplitude: [0.0; GUST_COMPONENTS],
            frequency: [0.0; GUST_COMPONENTS],
            phase: [0.0; GUST_COMPONENTS],
        };
        for (k, (detune, share)) in GUSTS.iter().enumerate() {
            // The carrier stays on the swing frequency; the detuned ones jitter a little
            // so that two plants' beats differ.
            let jitter = if *detune == 1.0 {
                0.0
            } else {
                0.01 * (rng.random::<f64>() - 0.5)
            };
            let w = w0 * detune * (1.0 + jitter);
            // Linear response gain of a damped oscillator of natural frequency w0 driven at w.
            let gain = 1.0 / ((w0 * w0 - w * w).powi(2) + (c * w).powi(2)).sqrt();
            wind.amplitude[k] = sway_rad * share / gain;
            wind.frequency[k] = w;
            wind.phase[k] = TAU * rng.random::<f64>();
        }
        wind
    }

    /// The forcing at time `t` seconds.
    pub fn force(&self, t: f64) -> f64 {
        (0..GUST_COMPONENTS)
            .map(|k| self.amplitude[k] * (self.frequency[k] * t + self.phase[k]).sin())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_swing_has_the_textbook_period() {
        let p = Pendulum {
            length_m: 1.0,
            damping_per_s: 0.0,
        };
        let fps = 300.0;
        let theta = p.simulate(0.01, fps, 3000, None);
        // Zero crossings going down: their spacing is the period.
        let crossings: Vec<f64> = (1..theta.len())
            .filter(|&i| theta[i - 1] > 0.0 && theta[i] <= 0.0)
            .map(|i| {
                let f = theta[i - 1] / (theta[i - 1] - theta[i]);
                (i as f64 - 1.0 + f) / fps
            })
            .collect();
        let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
        let expected = TAU * (1.0f64 / GRAVITY).sqrt();
        assert!(
            (period / expected - 1.0).abs() < 1e-4,
            "{period} vs {expected}"
        );
    }

    #[test]
    fn large_swing_period_matches_the_elliptic_integral() {
        let p = Pendulum {
            length_m: 1.0,
            damping_per_s: 0.0,
        };
        let theta0 = 80f64.to_radians();
        let expected = TAU / p.swing_frequency(theta0);
        let fps = 1000.0;
        let theta = p.simulate(theta0, fps, 3000, None);
        // First return to the release angle: the velocity changes sign at the maximum.
        let i = (2..theta.len())
            .find(|&i| i > 1500 && theta[i - 1] > theta[i - 2] && theta[i - 1] >= theta[i])
            .expect("a maximum");
        let t = (i - 1) as f64 / fps;
        assert!((t - expected).abs() < 2.0 / fps, "{t} vs {expected}");
    }

    #[test]
    fn damping_decays_the_amplitude_like_exp_minus_ct_over_2() {
        let p = Pendulum {
            length_m: 1.0,
            damping_per_s: 0.15,
        };
        let fps = 30.0;
        let theta = p.simulate(0.05, fps, 901, None);
        // The largest sample within one period starting at `from`, and its time.
        let peak = |from: usize| {
            (from..from + 60)
                .map(|i| (theta[i], i as f64 / fps))
                .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
        };
        let (a0, t0) = peak(0);
        let (a1, t1) = peak(800);
        let expected = (-0.15 * (t1 - t0) / 2.0f64).exp();
        assert!(
            (a1 / a0 / expected - 1.0).abs() < 0.01,
            "{} vs {expected}",
            a1 / a0
        );
    }

    #[test]
    fn wind_keeps_a_damped_sway_alive_near_the_wanted_amplitude() {
        let p = Pendulum {
            length_m: 1.0,
            damping_per_s: 0.3,
        };
        let sway = 10f64.to_radians();
        let wind = Wind::for_sway(&p, sway, 7);
        let theta = p.simulate(0.0, 30.0, 30 * 600, Some(&wind));
        let late = &theta[30 * 300..];
        let peak = late.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        let rms = (late.iter().map(|t| t * t).sum::<f64>() / late.len() as f64).sqrt();
        assert!(peak > 0.5 * sway && peak < 1.5 * sway, "peak {peak}");
        assert!(rms > 0.2 * sway, "rms {rms}");
        let other = Wind::for_sway(&p, sway, 8);
        assert_ne!(wind, other);
    }
}

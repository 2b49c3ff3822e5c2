//! The compact fitted form of a (B)ARMA model: everything a forecast step reads, nothing else.
//!
//! `d_t = c + sum_i phi_i d_{t-i} + sum_j w_j eta_j(z_t) - sum_i kappa_i alpha_{t-i} + alpha_t`
//! with `alpha_t = C v_t`, `v_t ~ N(0, 1)` (paper A, eqs. 7-10). The kernels do not see the
//! raw lag vector: `z_t` is its projection onto two whitened principal directions, the
//! (angle, angular velocity)-like state of a second-order motion, so each kernel is an
//! elliptic Gaussian over a plane the data actually fills instead of a ball in 10-D where it
//! would fill almost nothing.

use serde::{Deserialize, Serialize};

/// The largest AR or MA order a forecaster can hold (its buffers are fixed arrays).
pub const MAX_ORDER: usize = 32;

/// The most kernels a forecaster evaluates (its compiled model is fixed arrays); fits keep
/// at most this many.
pub const MAX_KERNELS: usize = 64;

/// An elliptic Gaussian over the kernel plane: `w exp(-0.5 (z - v)^T Q (z - v))`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneKernel {
    /// Centre `v` in kernel-plane coordinates.
    pub centre: [f64; 2],
    /// The symmetric precision matrix `Q` as `[q_xx, q_xy, q_yy]`.
    pub precision: [f64; 3],
    /// The kernel's weight `w` (series units).
    pub weight: f64,
}

impl PlaneKernel {
    /// The weighted kernel value at `z`.
    #[inline]
    pub fn eval(&self, z: [f64; 2]) -> f64 {
        let dx = z[0] - self.centre[0];
        let dy = z[1] - self.centre[1];
        let [a, b, c] = self.precision;
        self.weight * (-0.5 * (a * dx * dx + 2.0 * b * dx * dy + c * dy * dy)).exp()
    }
}

/// The map from a lag vector `(d_{t-1}, ..., d_{t-p})` to the kernel plane: subtract the
/// training mean of the lag vectors, project on two principal directions, each scaled to
/// unit variance over the training data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KernelPlane {
    /// Training mean of the lag vectors (length p).
    pub mean: Vec<f64>,
    /// Two projection rows (each of length p), already divided by their standard deviation.
    pub rows: [Vec<f64>; 2],
}

impl KernelPlane {
    /// The plane coordinates of a lag vector (newest lag first).
    #[inline]
    pub fn project(&self, lags: &[f64]) -> [f64; 2] {
        let mut z = [0.0; 2];
        for (k, row) in self.rows.iter().enumerate() {
            let mut s = 0.0;
            for i in 0..self.mean.len() {
                s += row[i] * (lags[i] - self.mean[i]);
            }
            z[k] = s;
        }
        z
    }
}

/// A fitted (B)ARMA(p, q) model: immutable data, shared by every forecaster that plays it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmaModel {
    /// The intercept `c`.
    pub intercept: f64,
    /// AR coefficients `phi_1..phi_p` (newest lag first).
    pub phi: Vec<f64>,
    /// MA coefficients `kappa_1..kappa_q`, entering as `- kappa_i alpha_{t-i}`.
    pub kappa: Vec<f64>,
    /// The kernel plane, present when the model has kernels.
    pub plane: Option<KernelPlane>,
    /// ERBF kernels over the kernel plane (empty for a linear ARMA).
    pub kernels: Vec<PlaneKernel>,
    /// The innovation scale `C`: the standard deviation of `alpha_t`.
    pub innovation_scale: f64,
    /// The smallest and largest value of the training series.
    pub range: [f64; 2],
    /// Mean absolute deviation of the training series from its mean, times `pi/2`: the
    /// amplitude of the sinusoid with the same mean absolute deviation. A forecast that stays
    /// far below it has died out.
    pub amplitude: f64,
}

impl ArmaModel {
    /// The AR order p.
    pub fn p(&self) -> usize {
        self.phi.len()
    }

    /// The MA order q.
    pub fn q(&self) -> usize {
        self.kappa.len()
    }

    /// The one-step prediction (without the new innovation) from the last p values and
    /// the last q innovations, both newest first: the model's definition, written plainly.
    /// [`super::Forecaster`] steps a compiled copy that computes the same to within a few
    /// units in the last place.
    #[inline]
    pub fn predict(&self, lags: &[f64], innovations: &[f64]) -> f64 {
        let mut d = self.intercept;
        for (phi, x) in self.phi.iter().zip(lags) {
            d += phi * x;
        }
        for (kappa, a) in self.kappa.iter().zip(innovations) {
            d -= kappa * a;
        }
        if let Some(plane) = &self.plane {
            let z = plane.project(lags);
            for k in &self.kernels {
                d += k.eval(z);
            }
        }
        d
    }
}

/// Amplitude of a series as used by [`ArmaModel::amplitude`].
pub fn series_amplitude(series: &[f64]) -> f64 {
    if series.is_empty() {
        return 0.0;
    }
    let n = series.len() as f64;
    let mean = series.iter().sum::<f64>() / n;
    series.iter().map(|x| (x - mean).abs()).sum::<f64>() / n * std::f64::consts::FRAC_PI_2
}

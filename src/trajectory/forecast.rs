//! Step-wise forecasting: the small mutable playback state of one (B)ARMA series.
//!
//! A [`Forecaster`] holds the last p values, the last q innovations and its own seeded RNG in
//! fixed arrays, plus a copy of the model compiled for stepping ([`StepModel`]: fixed-size
//! arrays, the plane projection's mean folded into an offset, kernels in eight-wide lanes);
//! [`Forecaster::step`] allocates nothing. A run-time [`Guard`] keeps every value finite and
//! within a margin of the training range, and counts each time it has to act: a kiosk must
//! never show a NaN, and a model that needs the guard is a model to refit.

use rand_distr::{Distribution, StandardNormal};

use crate::seeded_rng::{SeededRng, seeded_rng};

use super::model::{ArmaModel, MAX_KERNELS, MAX_ORDER};

/// How far beyond the training range (as a fraction of its span) a value may go before the
/// guard clamps it.
pub const GUARD_MARGIN: f64 = 0.5;

/// The run-time last resort: clamps non-finite or far out-of-range values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guard {
    /// Lowest value let through.
    pub lo: f64,
    /// Highest value let through.
    pub hi: f64,
    /// Whether the guard acts at all (tests switch it off to prove it is never needed).
    pub enabled: bool,
    /// How many times it has acted.
    pub interventions: u64,
}

impl Guard {
    /// A guard around `model`'s training range widened by [`GUARD_MARGIN`] on each side.
    pub fn for_model(model: &ArmaModel) -> Guard {
        let [lo, hi] = model.range;
        let margin = GUARD_MARGIN * (hi - lo);
        Guard {
            lo: lo - margin,
            hi: hi + margin,
            enabled: true,
            interventions: 0,
        }
    }

    /// The value to use for `x`; `fallback` replaces a non-finite value.
    #[inline]
    fn apply(&mut self, x: f64, fallback: f64) -> f64 {
        if !self.enabled {
            return x;
        }
        if !x.is_finite() {
            self.interventions += 1;
            return fallback.clamp(self.lo, self.hi);
        }
        if x < self.lo || x > self.hi {
            self.interventions += 1;
            return x.clamp(self.lo, self.hi);
        }
        x
    }
}

/// Kernels are evaluated eight at a time: four SSE2 registers of f64 (two AVX2 ones), enough
/// independent dependency chains to keep the multipliers busy.
const LANES: usize = 8;
const KERNEL_CHUNKS: usize = MAX_KERNELS.div_ceil(LANES);

/// [`LANES`] kernels' constants: centre, the exponent's quadratic form pre-multiplied by -1/2
/// (`e = dx (a dx + b dy) + c dy^2`), and weight. Unused lanes have weight 0.
#[derive(Debug, Clone, Copy, Default)]
struct KernelLanes {
    cx: [f64; LANES],
    cy: [f64; LANES],
    a: [f64; LANES],
    b: [f64; LANES],
    c: [f64; LANES],
    w: [f64; LANES],
}

/// An [`ArmaModel`] laid out for the step: the same arithmetic, with every constant a step
/// needs precomputed and stored in fixed-size arrays (no bounds checks, no pointer chasing).
#[derive(Debug, Clone)]
struct StepModel {
    p: usize,
    q: usize,
    intercept: f64,
    phi: [f64; MAX_ORDER],
    kappa: [f64; MAX_ORDER],
    /// The plane's two projection rows; `z = rows . lags - offset`.
    rows: [[f64; MAX_ORDER]; 2],
    offset: [f64; 2],
    chunks: usize,
    kernels: [KernelLanes; KERNEL_CHUNKS],
}

impl StepModel {
    /// Compiles `model`. Orders above [`MAX_ORDER`] and kernels beyond [`MAX_KERNELS`] (no
    /// fit or model file has them: both are checked where models are made) are cut off.
    fn new(model: &ArmaModel) -> StepModel {
        let p = model.p().min(MAX_ORDER);
        let q = model.q().min(MAX_ORDER);
        let mut phi = [0.0; MAX_ORDER];
        phi[..p].copy_from_slice(&model.phi[..p]);
        let mut kappa = [0.0; MAX_ORDER];
        kappa[..q].copy_from_slice(&model.kappa[..q]);
        let mut rows = [[0.0; MAX_ORDER]; 2];
        let mut offset = [0.0; 2];
        let mut chunks = 0;
        let mut kernels = [KernelLanes::default(); KERNEL_CHUNKS];
        if let Some(plane) = &model.plane {
            let m = plane.mean.len().min(p);
            for (k, row) in plane.rows.iter().enumerate() {
                let m = m.min(row.len());
                rows[k][..m].copy_from_slice(&row[..m]);
                offset[k] = (0..m).map(|i| row[i] * plane.mean[i]).sum();
            }
            let used = model.kernels.len().min(MAX_KERNELS);
            chunks = used.div_ceil(LANES);
            for (j, kernel) in model.kernels[..used].iter().enumerate() {
                let lanes = &mut kernels[j / LANES];
                let l = j % LANES;
                let [qa, qb, qc] = kernel.precision;
                lanes.cx[l] = kernel.centre[0];
                lanes.cy[l] = kernel.centre[1];
                lanes.a[l] = -0.5 * qa;
                lanes.b[l] = -qb;
                lanes.c[l] = -0.5 * qc;
                lanes.w[l] = kernel.weight;
            }
        }
        StepModel {
            p,
            q,
            intercept: model.intercept,
            phi,
            kappa,
            rows,
            offset,
            chunks,
            kernels,
        }
    }

    /// The one-step prediction from the lags and innovations (both newest first, full
    /// [`MAX_ORDER`] windows whose entries beyond p and q are ignored): what
    /// [`ArmaModel::predict`] computes, to within a few units in the last place.
    #[inline]
    fn predict(&self, lags: &[f64; MAX_ORDER], innovations: &[f64; MAX_ORDER]) -> f64 {
        let (p, q) = (self.p, self.q);
        let mut d = self.intercept;
        for (phi, x) in self.phi[..p].iter().zip(&lags[..p]) {
            d += phi * x;
        }
        for (kappa, a) in self.kappa[..q].iter().zip(&innovations[..q]) {
            d -= kappa * a;
        }
        if self.chunks == 0 {
            return d;
        }
        let mut z = [-self.offset[0], -self.offset[1]];
        for (zk, row) in z.iter_mut().zip(&self.rows) {
            for (r, x) in row[..p].iter().zip(&lags[..p]) {
                *zk += r * x;
            }
        }
        let mut acc = [0.0; LANES];
        for k in &self.kernels[..self.chunks] {
            let e: [f64; LANES] = std::array::from_fn(|l| {
                let dx = z[0] - k.cx[l];
                let dy = z[1] - k.cy[l];
                dx * (k.a[l] * dx + k.b[l] * dy) + k.c[l] * dy * dy
            });
            let g = exp_nonpositive(e);
            for l in 0..LANES {
                acc[l] += k.w[l] * g[l];
            }
        }
        d + acc.iter().sum::<f64>()
    }
}

/// `exp(x)` of [`LANES`] exponents of Gaussian kernels (x <= 0), branch-free and lane by lane
/// so that they run side by side (SIMD lanes, or at least interleaved dependency chains):
/// `x = k ln 2 + r` with |r| <= ln 2 / 2, `exp(r)` by its Taylor series to degree 12
/// (truncation below 2e-16 relative), `2^k` assembled in the exponent bits. Within 2 units
/// in the last place of the correctly rounded value on [-708, 0]; below -708 it returns 0,
/// where the true value (< 4e-308) vanishes when added to any kernel sum that is not itself
/// 0. The same bits on every machine (no libm), so screens of a video wall agree.
#[inline(always)]
fn exp_nonpositive(x: [f64; LANES]) -> [f64; LANES] {
    const LOG2_E: f64 = std::f64::consts::LOG2_E;
    // ln 2 split so that k * LN2_HI is exact for |k| < 2^11.
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // Adding 1.5 * 2^52 rounds to an integer held in the low mantissa bits.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    const FLOOR: f64 = -708.0;
    const INVERSE_FACTORIALS: [f64; 12] = [
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ];
    let mut t = [0.0; LANES];
    let mut r = [0.0; LANES];
    for l in 0..LANES {
        let clamped = x[l].max(FLOOR);
        t[l] = clamped * LOG2_E + ROUND;
        let k = t[l] - ROUND;
        r[l] = (clamped - k * LN2_HI) - k * LN2_LO;
    }
    let mut poly = [1.0 / 479_001_600.0; LANES];
    for c in INVERSE_FACTORIALS {
        for l in 0..LANES {
            poly[l] = poly[l] * r[l] + c;
        }
    }
    let mut out = [0.0; LANES];
    for l in 0..LANES {
        // The low bits of t are 2^51 + k; k + 1023 in [1, 1023] becomes the biased exponent.
        let scale = f64::from_bits(t[l].to_bits().wrapping_add(1023) << 52);
        out[l] = if x[l] < FLOOR { 0.0 } else { poly[l] * scale };
    }
    out
}

/// The recursive state of one forecast: lags, innovations, RNG, guard, and the model
/// compiled for stepping.
#[derive(Debug)]
pub struct Forecaster {
    model: StepModel,
    lags: [f64; MAX_ORDER],
    innovations: [f64; MAX_ORDER],
    rng: SeededRng,
    noise_scale: f64,
    /// The run-time guard (public so tests can switch it off and read its count).
    pub guard: Guard,
}

impl Forecaster {
    /// A forecaster for `model` started from `history` (oldest first; its last p values become
    /// the lags, missing ones repeat the oldest available), with zero past innovations, new
    /// innovations of standard deviation `noise_scale` (0 = deterministic, up to the fitted
    /// `C`), and an RNG seeded by `seed`. Allocates nothing.
    pub fn new(model: &ArmaModel, history: &[f64], noise_scale: f64, seed: u64) -> Forecaster {
        let mut lags = [0.0; MAX_ORDER];
        let p = model.p().min(MAX_ORDER);
        let first = history.first().copied().unwrap_or(model.intercept);
        for (i, lag) in lags.iter_mut().take(p).enumerate() {
            *lag = if i < history.len() {
                history[history.len() - 1 - i]
            } else {
                first
            };
        }
        Forecaster {
            model: StepModel::new(model),
            lags,
            innovations: [0.0; MAX_ORDER],
            rng: seeded_rng(seed),
            noise_scale,
            guard: Guard::for_model(model),
        }
    }

    /// The innovation standard deviation in use.
    pub fn noise_scale(&self) -> f64 {
        self.noise_scale
    }

    /// The most recent value (lag 1).
    pub fn last(&self) -> f64 {
        self.lags[0]
    }

    /// Forecasts the next value, draws its innovation and shifts the state.
    #[inline]
    pub fn step(&mut self) -> f64 {
        let innovation = if self.noise_scale > 0.0 {
            let v: f64 = StandardNormal.sample(&mut self.rng);
            self.noise_scale * v
        } else {
            0.0
        };
        let raw = self.model.predict(&self.lags, &self.innovations) + innovation;
        let value = self.guard.apply(raw, self.lags[0]);
        shift_in(&mut self.lags, self.model.p, value);
        shift_in(&mut self.innovations, self.model.q, innovation);
        value
    }
}

/// Moves the first `len - 1` entries of `window` one place on and puts `value` first.
#[inline(always)]
fn shift_in(window: &mut [f64; MAX_ORDER], len: usize, value: f64) {
    if len == 0 {
        return;
    }
    for i in (1..len.min(MAX_ORDER)).rev() {
        window[i] = window[i - 1];
    }
    window[0] = value;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// AR(1) `d_t = a d_{t-1}` with a training range of [-1, 1].
    fn ar1(a: f64) -> ArmaModel {
        ArmaModel {
            intercept: 0.0,
            phi: vec![a],
            kappa: vec![0.5],
            plane: None,
            kernels: Vec::new(),
            innovation_scale: 0.1,
            range: [-1.0, 1.0],
            amplitude: 1.0,
        }
    }

    #[test]
    fn same_seed_same_values_and_noise_zero_is_exact() {
        let m = ar1(0.9);
        let run = |seed, noise| {
            let mut f = Forecaster::new(&m, &[1.0], noise, seed);
            (0..50).map(|_| f.step()).collect::<Vec<_>>()
        };
        assert_eq!(run(3, 0.1), run(3, 0.1));
        assert_ne!(run(3, 0.1), run(4, 0.1));
        let exact = run(3, 0.0);
        for (i, x) in exact.iter().enumerate() {
            assert!((x - 0.9f64.powi(i as i32 + 1)).abs() < 1e-12);
        }
    }

    #[test]
    fn guard_clamps_a_divergent_model_and_counts_it() {
        let m = ar1(1.5);
        let mut f = Forecaster::new(&m, &[1.0], 0.0, 0);
        let values: Vec<f64> = (0..100).map(|_| f.step()).collect();
        assert!(values.iter().all(|v| (-2.0..=2.0).contains(v)));
        assert!(f.guard.interventions > 90);
        let mut off = Forecaster::new(&m, &[1.0], 0.0, 0);
        off.guard.enabled = false;
        let last = (0..100).map(|_| off.step()).last().unwrap();
        assert!(last > 1e10);
        assert_eq!(off.guard.interventions, 0);
    }

    #[test]
    fn exp_nonpositive_is_within_two_ulp_of_libm() {
        let mut worst: f64 = 0.0;
        for i in 0..=200_000 {
            let x = -708.0 * i as f64 / 200_000.0;
            let (fast, libm) = (exp_nonpositive([x; LANES])[0], x.exp());
            worst = worst.max((fast - libm).abs() / libm);
        }
        let special = [
            -0.0, -1e-300, -0.3465, -0.3466, -1.0, -707.99, -708.5, -1e300,
        ];
        for x in special.chunks(LANES) {
            let fast = exp_nonpositive(x.try_into().unwrap());
            for (f, x) in fast.iter().zip(x) {
                if *x < -708.0 {
                    assert_eq!(*f, 0.0, "exp({x})");
                } else {
                    worst = worst.max((f - x.exp()).abs() / x.exp());
                }
            }
        }
        assert!(worst < 4.5e-16, "worst relative error {worst:e}");
        assert_eq!(exp_nonpositive([f64::NEG_INFINITY; LANES]), [0.0; LANES]);
    }

    #[test]
    fn the_compiled_step_computes_the_model() {
        use crate::trajectory::{KernelPlane, PlaneKernel};
        let p = 10;
        let model = ArmaModel {
            intercept: 0.01,
            phi: (0..p).map(|i| 0.3 / (i + 1) as f64).collect(),
            kappa: (0..7).map(|i| 0.05 * i as f64).collect(),
            plane: Some(KernelPlane {
                mean: (0..p).map(|i| 0.02 * i as f64).collect(),
                rows: [
                    (0..p).map(|i| (i as f64 * 0.7).sin()).collect(),
                    (0..p).map(|i| (i as f64 * 0.3).cos()).collect(),
                ],
            }),
            kernels: (0..37)
                .map(|j| PlaneKernel {
                    centre: [(j as f64 * 0.37).sin() * 2.0, (j as f64 * 0.91).cos() * 2.0],
                    precision: [1.0 + j as f64 * 0.1, 0.3 - j as f64 * 0.01, 0.8],
                    weight: 0.02 * (j as f64 - 18.0),
                })
                .collect(),
            innovation_scale: 0.1,
            range: [-1.0, 1.0],
            amplitude: 1.0,
        };
        let compiled = StepModel::new(&model);
        let mut lags = [0.0; MAX_ORDER];
        let mut innovations = [0.0; MAX_ORDER];
        for trial in 0..500 {
            for (i, l) in lags.iter_mut().enumerate() {
                *l = ((trial * 13 + i * 7) as f64 * 0.173).sin();
            }
            for (i, a) in innovations.iter_mut().enumerate() {
                *a = ((trial * 5 + i * 3) as f64 * 0.311).cos() * 0.1;
            }
            let want = model.predict(&lags[..p], &innovations[..model.q()]);
            let got = compiled.predict(&lags, &innovations);
            assert!((got - want).abs() < 1e-13, "trial {trial}: {got} vs {want}");
        }
    }
}

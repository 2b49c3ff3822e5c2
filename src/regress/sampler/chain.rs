//! The chain: its state, the incrementally maintained linear algebra behind each birth,
//! death and move, the Gibbs step on the coefficient precision, and the running averages.

use std::time::Duration;

use rand::RngExt;
use rand_distr::{Distribution, Gamma, StandardNormal};

use crate::seeded_rng::{SeededRng, seeded_rng};

use super::posterior::{MoveStats, Posterior, SamplerDiagnostics, StoredDraw};
use super::settings::{Likelihood, RegressionData, SamplerSettings};
use crate::regress::basis::BasisFamily;
use crate::regress::cholesky::GrowingCholesky;
use crate::regress::error::RegressError;

/// Sentinel for "this kernel has no pool index yet".
const NO_ID: u32 = u32::MAX;

/// The chain's state and its incrementally maintained linear algebra.
pub(super) struct Chain<'a, F: BasisFamily> {
    family: &'a F,
    data: &'a RegressionData,
    settings: &'a SamplerSettings,
    rng: SeededRng,
    n: usize,
    m0: usize,
    c: usize,
    cap: usize,
    /// Output columns, output-major `[o * n + i]`.
    y: Vec<f64>,
    /// `sum_c y_c^T y_c`.
    yty: f64,
    /// Design columns, column-major `[j * n + i]`; linear columns first.
    phi: Vec<f64>,
    /// `Phi^T Phi`, row-major `cap x cap`.
    gram: Vec<f64>,
    /// `Phi^T y_c`, output-major `[o * cap + j]`.
    phity: Vec<f64>,
    kernels: Vec<F::Kernel>,
    kernel_ids: Vec<u32>,
    precision: f64,
    factor: GrowingCholesky,
    spare_factor: GrowingCholesky,
    log_ml: f64,
    /// `b_n` of the current state.
    b_n: f64,
    a_n: f64,
    // Scratch for proposals.
    pub(super) scratch_column: Vec<f64>,
    scratch_gram: Vec<f64>,
    scratch_row: Vec<f64>,
    scratch_b: Vec<f64>,
    scratch_z: Vec<f64>,
    // Posterior accumulators.
    mu: Vec<f64>,
    mu_stale: bool,
    pool: Vec<F::Kernel>,
    pool_sum: Vec<f64>,
    linear_sum: Vec<f64>,
    noise_var_sum: f64,
    precision_sum: f64,
    k_trace: Vec<u32>,
    draws: Vec<StoredDraw>,
    birth: MoveStats,
    death: MoveStats,
    movement: MoveStats,
}

impl<'a, F: BasisFamily> Chain<'a, F> {
    pub(super) fn new(
        family: &'a F,
        data: &'a RegressionData,
        settings: &'a SamplerSettings,
    ) -> Result<Self, RegressError> {
        let n = data.inputs.len();
        let m0 = data.linear.ncols();
        let c = data.outputs.ncols();
        let cap = m0 + settings.k_max + 1;
        let y: Vec<f64> = (0..c)
            .flat_map(|o| data.outputs.column(o).iter().copied().collect::<Vec<_>>())
            .collect();
        let yty = y.iter().map(|v| v * v).sum();
        let mut chain = Chain {
            family,
            data,
            settings,
            rng: seeded_rng(settings.seed),
            n,
            m0,
            c,
            cap,
            y,
            yty,
            phi: vec![0.0; n * cap],
            gram: vec![0.0; cap * cap],
            phity: vec![0.0; c * cap],
            kernels: Vec::with_capacity(settings.k_max),
            kernel_ids: Vec::with_capacity(settings.k_max),
            precision: settings.initial_precision,
            factor: GrowingCholesky::new(cap, c),
            spare_factor: GrowingCholesky::new(cap, c),
            log_ml: 0.0,
            b_n: 0.0,
            a_n: settings.noise_prior.shape + (c * (n - m0)) as f64 / 2.0,
            scratch_column: vec![0.0; n],
            scratch_gram: vec![0.0; cap + 1],
            scratch_row: vec![0.0; cap],
            scratch_b: vec![0.0; c],
            scratch_z: vec![0.0; c],
            mu: vec![0.0; c * cap],
            mu_stale: true,
            pool: Vec::new(),
            pool_sum: Vec::new(),
            linear_sum: vec![0.0; c * m0],
            noise_var_sum: 0.0,
            precision_sum: 0.0,
            k_trace: Vec::with_capacity(settings.samples),
            draws: Vec::new(),
            birth: MoveStats::default(),
            death: MoveStats::default(),
            movement: MoveStats::default(),
        };
        for j in 0..m0 {
            chain
                .scratch_column
                .copy_from_slice(data.linear.column(j).as_slice());
            chain.append_linear_scratch()?;
        }
        Ok(chain)
    }

    fn m(&self) -> usize {
        self.m0 + self.kernels.len()
    }

    /// Inner products of the scratch column with every factored column and itself, into
    /// `scratch_gram[..=m]`, and with each output into `scratch_b`.
    fn scratch_products(&mut self) {
        let m = self.factor.size();
        let n = self.n;
        for j in 0..m {
            self.scratch_gram[j] = dot(&self.phi[j * n..(j + 1) * n], &self.scratch_column);
        }
        self.scratch_gram[m] = dot(&self.scratch_column, &self.scratch_column);
        for o in 0..self.c {
            self.scratch_b[o] = dot(&self.y[o * n..(o + 1) * n], &self.scratch_column);
        }
    }

    /// Append the scratch column as a flat-prior column (no ridge on its diagonal).
    fn append_linear_scratch(&mut self) -> Result<(), RegressError> {
        self.scratch_products();
        let m = self.factor.size();
        let d = self
            .factor
            .border(&self.scratch_gram[..=m], 0.0, &mut self.scratch_row[..m])
            .map_err(|_| RegressError::DependentLinearColumns)?;
        self.push_scratch(d);
        Ok(())
    }

    /// Append the scratch column as a kernel column if it keeps `Lambda` positive definite.
    pub(super) fn append_scratch(&mut self, kernel: F::Kernel) {
        self.scratch_products();
        let m = self.m();
        if let Ok(d) = self.factor.border(
            &self.scratch_gram[..=m],
            self.precision,
            &mut self.scratch_row[..m],
        ) {
            self.push_scratch(d);
            self.kernels.push(kernel);
            self.kernel_ids.push(NO_ID);
        }
    }

    /// Push the bordered row for the scratch column into `factor` and store the column,
    /// its Gram row and `Phi^T y` entries.
    fn push_scratch(&mut self, d: f64) {
        let m = self.factor.size();
        for o in 0..self.c {
            self.scratch_z[o] =
                self.factor
                    .border_z(o, &self.scratch_row[..m], d, self.scratch_b[o]);
        }
        self.factor.push(&self.scratch_row[..m], d, &self.scratch_z);
        self.store_scratch_column(m);
    }

    /// Store the scratch column as column `m` (the new last one) of `phi`, `gram`, `phity`.
    fn store_scratch_column(&mut self, m: usize) {
        let n = self.n;
        let cap = self.cap;
        self.phi[m * n..(m + 1) * n].copy_from_slice(&self.scratch_column);
        for j in 0..=m {
            self.gram[m * cap + j] = self.scratch_gram[j];
            self.gram[j * cap + m] = self.scratch_gram[j];
        }
        for o in 0..self.c {
            self.phity[o * cap + m] = self.scratch_b[o];
        }
    }

    /// Drop kernel `j` from the stored columns (the factor is updated separately).
    fn drop_kernel_column(&mut self, j: usize) {
        let col = self.m0 + j;
        let m = self.m();
        let n = self.n;
        let cap = self.cap;
        self.phi.copy_within((col + 1) * n..m * n, col * n);
        for r in 0..m {
            self.gram
                .copy_within(r * cap + col + 1..r * cap + m, r * cap + col);
        }
        for r in col..m - 1 {
            self.gram
                .copy_within((r + 1) * cap..(r + 1) * cap + m - 1, r * cap);
        }
        for o in 0..self.c {
            self.phity
                .copy_within(o * cap + col + 1..o * cap + m, o * cap + col);
        }
        self.kernels.remove(j);
        self.kernel_ids.remove(j);
    }

    fn log_ml_of(&self, k: usize, log_det: f64, explained: f64) -> (f64, f64) {
        let s = (self.yty - explained).max(0.0);
        let b_n = self.settings.noise_prior.rate + 0.5 * s;
        let value = match self.settings.likelihood {
            Likelihood::Data => {
                0.5 * self.c as f64 * (k as f64 * self.precision.ln() - log_det)
                    - self.a_n * b_n.ln()
            }
            Likelihood::Constant => 0.0,
        };
        (value, b_n)
    }

    /// Recompute the cached marginal likelihood from the factor.
    pub(super) fn refresh(&mut self) {
        let (log_ml, b_n) = self.log_ml_of(
            self.kernels.len(),
            self.factor.log_det(),
            self.factor.explained(),
        );
        self.log_ml = log_ml;
        self.b_n = b_n;
        self.mu_stale = true;
    }

    fn accept(&mut self, proposed_log_ml: f64) -> bool {
        let u: f64 = self.rng.random();
        let delta = proposed_log_ml - self.log_ml;
        delta >= 0.0 || u.ln() < delta
    }

    /// One RJMCMC iteration: birth, death or move with probabilities 0.33, 0.33, 0.34.
    pub(super) fn step(&mut self) {
        let u: f64 = self.rng.random();
        if u < 0.33 {
            self.birth.proposed += 1;
            if self.try_birth() {
                self.birth.accepted += 1;
            }
        } else if u < 0.66 {
            self.death.proposed += 1;
            if self.try_death() {
                self.death.accepted += 1;
            }
        } else {
            self.movement.proposed += 1;
            if self.try_move() {
                self.movement.accepted += 1;
            }
        }
    }

    /// Draw a kernel from the prior around a uniformly chosen data point and evaluate its
    /// column into `scratch_column`.
    fn draw_into_scratch(&mut self) -> F::Kernel {
        let anchor = self.rng.random_range(0..self.n);
        let kernel = self
            .family
            .draw(anchor, self.data.inputs.row(anchor), &mut self.rng);
        self.family
            .eval_column(&kernel, &self.data.inputs, &mut self.scratch_column);
        kernel
    }

    fn try_birth(&mut self) -> bool {
        let k = self.kernels.len();
        if k >= self.settings.k_max {
            return false;
        }
        let kernel = self.draw_into_scratch();
        self.scratch_products();
        let m = self.m();
        let Ok(d) = self.factor.border(
            &self.scratch_gram[..=m],
            self.precision,
            &mut self.scratch_row[..m],
        ) else {
            return false;
        };
        let mut explained = self.factor.explained();
        for o in 0..self.c {
            let z = self
                .factor
                .border_z(o, &self.scratch_row[..m], d, self.scratch_b[o]);
            self.scratch_z[o] = z;
            explained += z * z;
        }
        let (proposed, _) = self.log_ml_of(k + 1, self.factor.log_det() + 2.0 * d.ln(), explained);
        if !self.accept(proposed) {
            return false;
        }
        self.factor.push(&self.scratch_row[..m], d, &self.scratch_z);
        self.store_scratch_column(m);
        self.kernels.push(kernel);
        self.kernel_ids.push(NO_ID);
        self.refresh();
        true
    }

    fn try_death(&mut self) -> bool {
        let k = self.kernels.len();
        if k == 0 {
            return false;
        }
        let j = self.rng.random_range(0..k);
        self.spare_factor.copy_from(&self.factor);
        self.spare_factor.remove(self.m0 + j);
        let (proposed, _) = self.log_ml_of(
            k - 1,
            self.spare_factor.log_det(),
            self.spare_factor.explained(),
        );
        if !self.accept(proposed) {
            return false;
        }
        std::mem::swap(&mut self.factor, &mut self.spare_factor);
        self.drop_kernel_column(j);
        self.refresh();
        true
    }

    fn try_move(&mut self) -> bool {
        let k = self.kernels.len();
        if k == 0 {
            return false;
        }
        let j = self.rng.random_range(0..k);
        let kernel = self.draw_into_scratch();
        self.scratch_products();
        let m = self.m();
        // Products with the surviving columns: drop entry m0 + j (the self product moves
        // down to index m - 1).
        let col = self.m0 + j;
        self.scratch_gram.copy_within(col + 1..=m, col);
        self.spare_factor.copy_from(&self.factor);
        self.spare_factor.remove(col);
        let Ok(d) = self.spare_factor.border(
            &self.scratch_gram[..m],
            self.precision,
            &mut self.scratch_row[..m - 1],
        ) else {
            return false;
        };
        let mut explained = self.spare_factor.explained();
        for o in 0..self.c {
            let z = self
                .spare_factor
                .border_z(o, &self.scratch_row[..m - 1], d, self.scratch_b[o]);
            self.scratch_z[o] = z;
            explained += z * z;
        }
        let (proposed, _) =
            self.log_ml_of(k, self.spare_factor.log_det() + 2.0 * d.ln(), explained);
        if !self.accept(proposed) {
            return false;
        }
        self.spare_factor
            .push(&self.scratch_row[..m - 1], d, &self.scratch_z);
        std::mem::swap(&mut self.factor, &mut self.spare_factor);
        self.drop_kernel_column(j);
        self.store_scratch_column(m - 1);
        self.kernels.push(kernel);
        self.kernel_ids.push(NO_ID);
        self.refresh();
        true
    }

    /// Gibbs update of `p` through `sigma^2` and the coefficients, then refactor `Lambda`.
    pub(super) fn gibbs_precision(&mut self) {
        let k = self.kernels.len();
        let m = self.m();
        let noise_precision = Gamma::new(self.a_n, 1.0 / self.b_n)
            .map(|g| g.sample(&mut self.rng))
            .unwrap_or(self.a_n / self.b_n);
        let sigma = noise_precision.max(f64::MIN_POSITIVE).sqrt().recip();
        let mut sum_sq = 0.0;
        let mut beta = std::mem::take(&mut self.scratch_row);
        for o in 0..self.c {
            for (b, &z) in beta[..m].iter_mut().zip(self.factor.z(o)) {
                let e: f64 = StandardNormal.sample(&mut self.rng);
                *b = z + sigma * e;
            }
            self.factor.solve_upper_in_place(&mut beta[..m]);
            sum_sq += beta[self.m0..m].iter().map(|v| v * v).sum::<f64>();
        }
        self.scratch_row = beta;
        let prior = self.settings.precision_prior;
        let shape = prior.shape + 0.5 * (self.c * k) as f64;
        let rate = prior.rate + 0.5 * sum_sq * noise_precision;
        if let Ok(g) = Gamma::new(shape, 1.0 / rate) {
            let p: f64 = g.sample(&mut self.rng);
            if p.is_finite() && p > 0.0 {
                self.set_precision(p);
            }
        }
    }

    /// Refactor `Lambda` with a new `p`; keeps the old `p` if the new one breaks it.
    fn set_precision(&mut self, p: f64) {
        let m = self.m();
        let ridge: Vec<f64> = (0..m).map(|j| if j < self.m0 { 0.0 } else { p }).collect();
        let phity = &self.phity;
        let refactored = self
            .spare_factor
            .factor(&self.gram, self.cap, &ridge, phity)
            .is_ok();
        if refactored {
            std::mem::swap(&mut self.factor, &mut self.spare_factor);
            self.precision = p;
            self.refresh();
        }
    }

    /// Add the current state to the posterior averages.
    pub(super) fn accumulate(&mut self, keep_draw: bool) {
        let m = self.m();
        let c = self.c;
        let m0 = self.m0;
        if self.mu_stale {
            for o in 0..c {
                let slot = &mut self.mu[o * m..(o + 1) * m];
                slot.copy_from_slice(self.factor.z(o));
                self.factor.solve_upper_in_place(slot);
            }
            self.mu_stale = false;
        }
        for o in 0..c {
            for j in 0..m0 {
                self.linear_sum[o * m0 + j] += self.mu[o * m + j];
            }
        }
        for j in 0..self.kernels.len() {
            if self.kernel_ids[j] == NO_ID {
                self.kernel_ids[j] = self.pool.len() as u32;
                self.pool.push(self.kernels[j].clone());
                self.pool_sum.extend(std::iter::repeat_n(0.0, c));
            }
            let id = self.kernel_ids[j] as usize;
            for o in 0..c {
                self.pool_sum[id * c + o] += self.mu[o * m + m0 + j];
            }
        }
        let noise_var = self.b_n / (self.a_n - 1.0);
        self.noise_var_sum += noise_var;
        self.precision_sum += self.precision;
        self.k_trace.push(self.kernels.len() as u32);
        if keep_draw {
            self.draws.push(StoredDraw {
                kernel_ids: self.kernel_ids.clone(),
                mu: self.mu[..c * m].to_vec(),
                factor: self.factor.packed(),
                noise_var,
            });
        }
    }

    pub(super) fn finish(self, elapsed: Duration) -> Posterior<F::Kernel> {
        let count = self.settings.samples as f64;
        let scale = |v: Vec<f64>| v.into_iter().map(|x| x / count).collect::<Vec<_>>();
        let mean_k = self.k_trace.iter().map(|&k| k as f64).sum::<f64>() / count;
        Posterior {
            linear_dim: self.m0,
            outputs: self.c,
            linear_mean: scale(self.linear_sum),
            kernels: self.pool,
            kernel_mean: scale(self.pool_sum),
            draws: self.draws,
            diagnostics: SamplerDiagnostics {
                mean_k,
                k_trace: self.k_trace,
                birth: self.birth,
                death: self.death,
                movement: self.movement,
                noise_sigma: (self.noise_var_sum / count).sqrt(),
                mean_precision: self.precision_sum / count,
                elapsed,
            },
        }
    }
}

/// Inner product with eight independent partial sums, so the compiler can keep them in
/// vector registers (a single running sum serialises on the add latency). The summation
/// order is fixed, so results stay reproducible.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (chunks_a, tail_a) = a[..len].as_chunks::<8>();
    let (chunks_b, tail_b) = b[..len].as_chunks::<8>();
    let mut acc = [0.0f64; 8];
    for (x, y) in chunks_a.iter().zip(chunks_b) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    let tail: f64 = tail_a.iter().zip(tail_b).map(|(x, y)| x * y).sum();
    (acc[0] + acc[4]) + (acc[1] + acc[5]) + (acc[2] + acc[6]) + (acc[3] + acc[7]) + tail
}

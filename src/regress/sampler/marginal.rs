//! The closed-form log marginal likelihood, computed afresh (the check on the chain's
//! incremental updates).

use nalgebra::DMatrix;

use super::settings::{GammaPrior, RegressionData};
use crate::regress::basis::BasisFamily;
use crate::regress::error::RegressError;

/// The closed-form log marginal likelihood `log p(Y | kernels, p)` of DESIGN 4.2,
/// including its constant, computed by a fresh factorisation (for tests and reports; the
/// sampler uses incremental updates of the same quantity).
pub fn log_marginal_likelihood<F: BasisFamily>(
    family: &F,
    data: &RegressionData,
    kernels: &[F::Kernel],
    precision: f64,
    noise_prior: GammaPrior,
) -> Result<f64, RegressError> {
    let n = data.inputs.len();
    let m0 = data.linear.ncols();
    let c = data.outputs.ncols();
    let m = m0 + kernels.len();
    let mut phi = DMatrix::zeros(n, m);
    phi.columns_mut(0, m0).copy_from(&data.linear);
    let mut column = vec![0.0; n];
    for (j, kernel) in kernels.iter().enumerate() {
        family.eval_column(kernel, &data.inputs, &mut column);
        phi.column_mut(m0 + j).copy_from_slice(&column);
    }
    let mut lambda = phi.transpose() * &phi;
    for j in m0..m {
        lambda[(j, j)] += precision;
    }
    let chol = lambda
        .cholesky()
        .ok_or_else(|| RegressError::Shape("kernel columns are linearly dependent".into()))?;
    let b = phi.transpose() * &data.outputs;
    let mu = chol.solve(&b);
    let s: f64 = (0..c)
        .map(|o| data.outputs.column(o).norm_squared() - b.column(o).dot(&mu.column(o)))
        .sum();
    let log_det = 2.0 * chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
    let a_n = noise_prior.shape + (c * (n - m0)) as f64 / 2.0;
    let b_n = noise_prior.rate + s.max(0.0) / 2.0;
    let cf = c as f64;
    let relative = 0.5 * cf * (kernels.len() as f64 * precision.ln() - log_det) - a_n * b_n.ln();
    let constant = -0.5 * (c * (n - m0)) as f64 * (2.0 * std::f64::consts::PI).ln()
        + noise_prior.shape * noise_prior.rate.ln()
        - ln_gamma(noise_prior.shape)
        + ln_gamma(a_n);
    Ok(relative + constant)
}

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, 9 terms: about 1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const COEFFS: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = COEFFS[0];
    for (i, &coeff) in COEFFS.iter().enumerate().skip(1) {
        sum += coeff / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

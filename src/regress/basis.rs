//! What the sampler needs to know about a family of kernel basis functions.
//!
//! The RJMCMC machinery ([`super::sampler`]) is the same for the 2-D deformation field
//! (elliptic Gaussians over anchor positions, [`super::erbf`]) and for BARMA (Gaussians over
//! a p-dimensional lag vector): a family only says how to draw one kernel from its prior
//! around a data point and how to evaluate it.

use rand::Rng;

/// A set of points in a `dim`-dimensional input space, stored row by row.
///
/// Row `i` is the input of data point `i` (an anchor position, a lag vector).
#[derive(Debug, Clone, PartialEq)]
pub struct InputPoints {
    dim: usize,
    values: Vec<f64>,
}

impl InputPoints {
    /// Points from a row-major buffer; `values.len()` must be a multiple of `dim` (>= 1).
    pub fn from_rows(dim: usize, values: Vec<f64>) -> Option<Self> {
        if dim == 0 || !values.len().is_multiple_of(dim) {
            return None;
        }
        Some(InputPoints { dim, values })
    }

    /// Dimension of the input space.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.values.len() / self.dim
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Point `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.dim..(i + 1) * self.dim]
    }

    /// All points, row-major.
    pub fn as_slice(&self) -> &[f64] {
        &self.values
    }
}

/// A family of kernel basis functions over an input space, with its prior.
///
/// The sampler proposes new kernels only through [`draw`](Self::draw) (births and moves draw
/// from the prior, so the proposal density cancels in the acceptance ratio) and sees them only
/// through [`eval`](Self::eval) (one design column per kernel). A family may precompute
/// per-data-point information (the ERBF family keeps each anchor's contour tangent).
pub trait BasisFamily: Sync {
    /// One kernel's parameters (centre, shape). Cheap to evaluate: precompute in `draw`.
    type Kernel: Clone + std::fmt::Debug + Send + Sync;

    /// Dimension of the input space the kernels live on.
    fn input_dim(&self) -> usize;

    /// Draw a kernel from the prior, given the data point `anchor` chosen uniformly at
    /// random by the sampler (`point` is its input row).
    fn draw(&self, anchor: usize, point: &[f64], rng: &mut dyn Rng) -> Self::Kernel;

    /// The kernel's value at input `x` (length [`input_dim`](Self::input_dim)).
    fn eval(&self, kernel: &Self::Kernel, x: &[f64]) -> f64;

    /// The kernel's design column over `points`, written to `out` (one value per point).
    fn eval_column(&self, kernel: &Self::Kernel, points: &InputPoints, out: &mut [f64]) {
        for (i, value) in out.iter_mut().enumerate() {
            *value = self.eval(kernel, points.row(i));
        }
    }
}

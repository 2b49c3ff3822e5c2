//! A Cholesky factor `Lambda = L L^T` that grows and shrinks by one column at a time.
//!
//! The sampler's birth, death and move steps change one column of the design matrix, so
//! `Lambda = Phi^T Phi + P` gains or loses one row and column. Refactoring would cost
//! O(m^3) per step; here appending is a bordered update (one new row of `L`, O(m^2)) and
//! deleting re-triangularises the rows below with Givens rotations (O(m^2)). No inverse is
//! ever formed.
//!
//! The factor carries `c` right-hand sides `z_c = L^{-1} b_c` (with `b_c = Phi^T y_c`), kept
//! consistent through every update: the residual sum of squares of the ridge fit is
//! `y_c^T y_c - |z_c|^2` and the posterior mean is `mu_c = L^{-T} z_c`.

/// Lower-triangular factor with a fixed capacity and `c` attached forward-solved vectors.
#[derive(Debug, Clone)]
pub struct GrowingCholesky {
    capacity: usize,
    outputs: usize,
    size: usize,
    /// Row-major `capacity x capacity`; only the lower triangle of the leading `size` block
    /// is meaningful.
    lower: Vec<f64>,
    /// `outputs` vectors of length `capacity`, output-major: `z[c * capacity + i]`.
    z: Vec<f64>,
}

/// The matrix stopped being positive definite (a column is numerically dependent on the
/// others).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NotPositiveDefinite;

/// Relative size below which a new pivot counts as zero.
const PIVOT_TOLERANCE: f64 = 1e-12;

impl GrowingCholesky {
    /// An empty factor able to hold up to `capacity` columns, with `outputs` right-hand sides.
    pub fn new(capacity: usize, outputs: usize) -> Self {
        GrowingCholesky {
            capacity,
            outputs,
            size: 0,
            lower: vec![0.0; capacity * capacity],
            z: vec![0.0; capacity * outputs],
        }
    }

    /// Number of columns currently factored.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Entry `(i, j)` of `L` (zero above the diagonal).
    pub fn entry(&self, i: usize, j: usize) -> f64 {
        if j > i {
            0.0
        } else {
            self.lower[i * self.capacity + j]
        }
    }

    /// Row `i` of `L` up to and including the diagonal.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.lower[i * self.capacity..i * self.capacity + i + 1]
    }

    /// The forward-solved vector `z_c = L^{-1} b_c` of output `c`.
    pub fn z(&self, c: usize) -> &[f64] {
        &self.z[c * self.capacity..c * self.capacity + self.size]
    }

    /// `log |Lambda| = 2 sum log L_ii`.
    pub fn log_det(&self) -> f64 {
        (0..self.size)
            .map(|i| self.lower[i * self.capacity + i].ln())
            .sum::<f64>()
            * 2.0
    }

    /// `sum_c |z_c|^2`, the part of `y^T y` explained by the ridge fit.
    pub fn explained(&self) -> f64 {
        (0..self.outputs)
            .map(|c| self.z(c).iter().map(|v| v * v).sum::<f64>())
            .sum()
    }

    /// Factor `Lambda = G + diag(ridge)` from scratch, where `gram` is row-major
    /// `stride x stride` (its leading `m x m` block is used, `m = ridge.len()`), and attach
    /// the right-hand sides `rhs[c * stride + i]`.
    pub fn factor(
        &mut self,
        gram: &[f64],
        stride: usize,
        ridge: &[f64],
        rhs: &[f64],
    ) -> Result<(), NotPositiveDefinite> {
        let m = ridge.len();
        assert!(m <= self.capacity, "factor larger than its capacity");
        self.size = 0;
        let mut row = vec![0.0; m];
        for i in 0..m {
            let column = &gram[i * stride..i * stride + i + 1];
            let b: Vec<f64> = (0..self.outputs).map(|c| rhs[c * stride + i]).collect();
            let d = self.border(column, ridge[i], &mut row[..i])?;
            let z_new: Vec<f64> = (0..self.outputs)
                .map(|c| self.border_z(c, &row[..i], d, b[c]))
                .collect();
            self.push(&row[..i], d, &z_new);
        }
        Ok(())
    }

    /// Compute, without changing the factor, the new row for appending a column whose
    /// inner products with the existing columns are `gram_col[..size]` and with itself
    /// `gram_col[size]`, with `ridge` added to its diagonal. Writes the off-diagonal part
    /// into `row` (length `size`) and returns the new diagonal entry.
    pub fn border(
        &self,
        gram_col: &[f64],
        ridge: f64,
        row: &mut [f64],
    ) -> Result<f64, NotPositiveDefinite> {
        let m = self.size;
        debug_assert_eq!(gram_col.len(), m + 1);
        debug_assert_eq!(row.len(), m);
        for i in 0..m {
            let li = self.row(i);
            let dot: f64 = li[..i].iter().zip(&row[..i]).map(|(a, b)| a * b).sum();
            row[i] = (gram_col[i] - dot) / li[i];
        }
        let diag = gram_col[m] + ridge;
        let d2 = diag - row.iter().map(|v| v * v).sum::<f64>();
        let floor = PIVOT_TOLERANCE * diag.abs().max(f64::MIN_POSITIVE);
        if d2.is_nan() || d2 <= floor {
            return Err(NotPositiveDefinite);
        }
        Ok(d2.sqrt())
    }

    /// The new last entry of `z_c` after appending `(row, d)` for a column with
    /// `b_c = phi_new^T y_c = b_new`.
    pub fn border_z(&self, c: usize, row: &[f64], d: f64, b_new: f64) -> f64 {
        let dot: f64 = self.z(c).iter().zip(row).map(|(a, b)| a * b).sum();
        (b_new - dot) / d
    }

    /// Append a row computed by [`border`](Self::border) with its new `z` entries.
    pub fn push(&mut self, row: &[f64], d: f64, z_new: &[f64]) {
        let m = self.size;
        assert!(m < self.capacity, "factor is full");
        let start = m * self.capacity;
        self.lower[start..start + m].copy_from_slice(row);
        self.lower[start + m] = d;
        for (c, &value) in z_new.iter().enumerate() {
            self.z[c * self.capacity + m] = value;
        }
        self.size = m + 1;
    }

    /// Delete column (and row) `j` of `Lambda`: drop row `j` of `L`, then rotate column
    /// pairs `(i, i+1)` for `i >= j` to restore the triangle. The same rotations applied to
    /// each `z_c` keep `L z_c = b_c` with `b_c` losing entry `j`.
    pub fn remove(&mut self, j: usize) {
        let m = self.size;
        assert!(j < m, "removing a column that is not there");
        let cap = self.capacity;
        // Shift rows j+1.. up by one; row i' now holds old row i'+1 (entries 0..=i'+1).
        for i in j..m - 1 {
            let (dst, src) = self.lower.split_at_mut((i + 1) * cap);
            dst[i * cap..i * cap + i + 2].copy_from_slice(&src[..i + 2]);
        }
        // Row i' has a super-diagonal entry at column i'+1: rotate columns (i', i'+1).
        for i in j..m - 1 {
            let a = self.lower[i * cap + i];
            let b = self.lower[i * cap + i + 1];
            let r = a.hypot(b);
            let (cos, sin) = if r == 0.0 { (1.0, 0.0) } else { (a / r, b / r) };
            self.lower[i * cap + i] = r;
            self.lower[i * cap + i + 1] = 0.0;
            for row in i + 1..m - 1 {
                let x = self.lower[row * cap + i];
                let y = self.lower[row * cap + i + 1];
                self.lower[row * cap + i] = cos * x + sin * y;
                self.lower[row * cap + i + 1] = -sin * x + cos * y;
            }
            for c in 0..self.outputs {
                let x = self.z[c * cap + i];
                let y = self.z[c * cap + i + 1];
                self.z[c * cap + i] = cos * x + sin * y;
                self.z[c * cap + i + 1] = -sin * x + cos * y;
            }
        }
        // z's old last entry (paired with the vanished column) is dropped with it.
        self.size = m - 1;
    }

    /// Make `self` an exact copy of `other` (same capacity), copying only the used part.
    pub fn copy_from(&mut self, other: &GrowingCholesky) {
        debug_assert_eq!(self.capacity, other.capacity);
        debug_assert_eq!(self.outputs, other.outputs);
        let cap = self.capacity;
        for i in 0..other.size {
            self.lower[i * cap..i * cap + i + 1]
                .copy_from_slice(&other.lower[i * cap..i * cap + i + 1]);
        }
        for c in 0..self.outputs {
            self.z[c * cap..c * cap + other.size]
                .copy_from_slice(&other.z[c * cap..c * cap + other.size]);
        }
        self.size = other.size;
    }

    /// Solve `L^T x = v` in place (back substitution): with `v = z_c` this gives the
    /// posterior mean `mu_c = Lambda^{-1} b_c`.
    pub fn solve_upper_in_place(&self, v: &mut [f64]) {
        let cap = self.capacity;
        for i in (0..self.size).rev() {
            let below: f64 = (i + 1..self.size)
                .map(|r| self.lower[r * cap + i] * v[r])
                .sum();
            v[i] = (v[i] - below) / self.lower[i * cap + i];
        }
    }

    /// Solve `L x = v` in place (forward substitution).
    pub fn solve_lower_in_place(&self, v: &mut [f64]) {
        for i in 0..self.size {
            let row = self.row(i);
            let dot: f64 = row[..i].iter().zip(&v[..i]).map(|(a, b)| a * b).sum();
            v[i] = (v[i] - dot) / row[i];
        }
    }

    /// The leading `size x size` lower triangle, packed row by row (`i (i+1)/2 + j`).
    pub fn packed(&self) -> Vec<f64> {
        (0..self.size).flat_map(|i| self.row(i).to_vec()).collect()
    }
}

/// Forward substitution with a packed lower triangle (see [`GrowingCholesky::packed`]).
pub fn solve_packed_lower_in_place(packed: &[f64], v: &mut [f64]) {
    let mut start = 0;
    for i in 0..v.len() {
        let row = &packed[start..start + i + 1];
        let dot: f64 = row[..i].iter().zip(&v[..i]).map(|(a, b)| a * b).sum();
        v[i] = (v[i] - dot) / row[i];
        start += i + 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// A well-conditioned SPD matrix and right-hand sides from a fixed random design.
    fn problem(m: usize, n: usize) -> (DMatrix<f64>, DMatrix<f64>) {
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let phi = DMatrix::from_fn(n, m, |_, _| next());
        let y = DMatrix::from_fn(n, 2, |_, _| next());
        (phi, y)
    }

    fn fresh(phi: &DMatrix<f64>, y: &DMatrix<f64>, ridge: f64) -> GrowingCholesky {
        let m = phi.ncols();
        let gram = phi.transpose() * phi;
        let rhs = phi.transpose() * y;
        let cap = m + 2;
        let mut flat = vec![0.0; cap * cap];
        let mut b = vec![0.0; 2 * cap];
        for i in 0..m {
            for j in 0..m {
                flat[i * cap + j] = gram[(i, j)];
            }
            b[i] = rhs[(i, 0)];
            b[cap + i] = rhs[(i, 1)];
        }
        let mut chol = GrowingCholesky::new(cap, 2);
        chol.factor(&flat, cap, &vec![ridge; m], &b).unwrap();
        chol
    }

    fn assert_same(a: &GrowingCholesky, b: &GrowingCholesky) {
        assert_eq!(a.size(), b.size());
        for i in 0..a.size() {
            for j in 0..=i {
                assert!(
                    (a.entry(i, j) - b.entry(i, j)).abs() < 1e-12,
                    "L[{i},{j}]: {} vs {}",
                    a.entry(i, j),
                    b.entry(i, j)
                );
            }
        }
        for c in 0..2 {
            for (x, y) in a.z(c).iter().zip(b.z(c)) {
                assert!((x - y).abs() < 1e-12, "z: {x} vs {y}");
            }
        }
    }

    #[test]
    fn factor_matches_nalgebra() {
        let (phi, y) = problem(6, 20);
        let chol = fresh(&phi, &y, 0.3);
        let lambda = phi.transpose() * &phi + DMatrix::identity(6, 6) * 0.3;
        let reference = lambda.cholesky().unwrap();
        let l = reference.l();
        for i in 0..6 {
            for j in 0..=i {
                assert!((chol.entry(i, j) - l[(i, j)]).abs() < 1e-12);
            }
        }
        assert!((chol.log_det() - reference.determinant().ln()).abs() < 1e-10);
    }

    #[test]
    fn appending_a_column_equals_a_fresh_factorisation() {
        let (phi, y) = problem(7, 25);
        let head = phi.columns(0, 6).into_owned();
        let mut chol = fresh(&head, &y, 0.5);
        let new = phi.column(6);
        let gram_col: Vec<f64> = (0..7).map(|i| phi.column(i).dot(&new)).collect();
        let mut row = vec![0.0; 6];
        let d = chol.border(&gram_col, 0.5, &mut row).unwrap();
        let z_new: Vec<f64> = (0..2)
            .map(|c| chol.border_z(c, &row, d, new.dot(&y.column(c))))
            .collect();
        chol.push(&row, d, &z_new);
        assert_same(&chol, &fresh(&phi, &y, 0.5));
    }

    #[test]
    fn removing_any_column_equals_a_fresh_factorisation() {
        let (phi, y) = problem(7, 25);
        for j in 0..7 {
            let mut chol = fresh(&phi, &y, 0.5);
            chol.remove(j);
            assert_same(&chol, &fresh(&phi.clone().remove_column(j), &y, 0.5));
        }
    }

    proptest::proptest! {
        /// Any sequence of appends and removals leaves the same factor (and z) as a fresh
        /// factorisation of the surviving columns.
        #[test]
        fn update_sequences_equal_fresh_factorisations(
            ops in proptest::collection::vec((proptest::bool::ANY, 0usize..100), 1..40)
        ) {
            let (pool, y) = problem(12, 30);
            let ridge = 0.3;
            let mut chol = GrowingCholesky::new(14, 2);
            let mut columns: Vec<usize> = Vec::new();
            for (append, pick) in ops {
                if append && columns.len() < 12 {
                    let new = pool.column(pick % 12);
                    let mut gram_col: Vec<f64> =
                        columns.iter().map(|&c| pool.column(c).dot(&new)).collect();
                    gram_col.push(new.dot(&new));
                    let mut row = vec![0.0; columns.len()];
                    // A repeated column is dependent only without the ridge; with it the
                    // factor stays positive definite.
                    let d = chol.border(&gram_col, ridge, &mut row).unwrap();
                    let z_new: Vec<f64> = (0..2)
                        .map(|c| chol.border_z(c, &row, d, new.dot(&y.column(c))))
                        .collect();
                    chol.push(&row, d, &z_new);
                    columns.push(pick % 12);
                } else if !columns.is_empty() {
                    let j = pick % columns.len();
                    chol.remove(j);
                    columns.remove(j);
                }
            }
            if !columns.is_empty() {
                let phi = nalgebra::DMatrix::from_fn(30, columns.len(), |i, j| pool[(i, columns[j])]);
                assert_same(&chol, &fresh(&phi, &y, ridge));
            }
        }
    }

    #[test]
    fn dependent_column_is_refused() {
        let (phi, y) = problem(3, 10);
        let chol = fresh(&phi, &y, 0.0);
        let dup = phi.column(1);
        let gram_col: Vec<f64> = (0..3)
            .map(|i| phi.column(i).dot(&dup))
            .chain([dup.dot(&dup)])
            .collect();
        let mut row = vec![0.0; 3];
        assert_eq!(
            chol.border(&gram_col, 0.0, &mut row),
            Err(NotPositiveDefinite)
        );
    }

    #[test]
    fn back_substitution_gives_the_ridge_solution() {
        let (phi, y) = problem(5, 30);
        let chol = fresh(&phi, &y, 0.2);
        let lambda = phi.transpose() * &phi + DMatrix::identity(5, 5) * 0.2;
        let expected = lambda.cholesky().unwrap().solve(&(phi.transpose() * &y));
        for c in 0..2 {
            let mut mu = chol.z(c).to_vec();
            chol.solve_upper_in_place(&mut mu);
            for i in 0..5 {
                assert!((mu[i] - expected[(i, c)]).abs() < 1e-10);
            }
        }
    }
}

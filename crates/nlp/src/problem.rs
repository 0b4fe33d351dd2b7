//! The sparse NLP interface that every backend solves.
//!
//! The form is IPOPT's:
//!
//! ```text
//! min_x f(x)   s.t.   g_L <= g(x) <= g_U,   x_L <= x <= x_U
//! ```
//!
//! with the Jacobian of g and the Hessian of the Lagrangian
//! `sigma * Hf(x) + sum_i lambda_i * Hg_i(x)` given as sparse triplets. The patterns are asked
//! for once per solve; every later call only fills values in the pattern's order. That split is
//! what lets a composition layer (variable blocks, constraint sets, cost terms in the style of
//! TOWR/ifopt) stack each block's pattern with row/column offsets once and then fill values
//! block by block.

use crate::error::EvalError;

/// Structurally non-zero entries of a sparse matrix, as (row, column) pairs.
///
/// The order of the entries is the order in which values are later written. Duplicate entries
/// are allowed; IPOPT sums them.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SparsityPattern {
    entries: Vec<(usize, usize)>,
}

impl SparsityPattern {
    /// An empty pattern.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one structurally non-zero entry.
    pub fn push(&mut self, row: usize, col: usize) {
        self.entries.push((row, col));
    }

    /// Appends `block`'s entries shifted by the block's position in the full matrix, so that
    /// a composed problem can stack the patterns of its parts.
    pub fn append_block(&mut self, row_offset: usize, col_offset: usize, block: &SparsityPattern) {
        self.entries.extend(
            block
                .entries
                .iter()
                .map(|&(r, c)| (r + row_offset, c + col_offset)),
        );
    }

    /// The entries in value order.
    pub fn entries(&self) -> &[(usize, usize)] {
        &self.entries
    }

    /// Number of entries (IPOPT's `nnz`).
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True if there are no entries.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The pattern of the lower triangle of a dense symmetric `n x n` matrix, row by row.
    pub fn dense_lower_triangle(n: usize) -> Self {
        let entries = (0..n).flat_map(|r| (0..=r).map(move |c| (r, c))).collect();
        Self { entries }
    }

    /// The pattern of a dense `rows x cols` matrix, row by row.
    pub fn dense(rows: usize, cols: usize) -> Self {
        let entries = (0..rows)
            .flat_map(|r| (0..cols).map(move |c| (r, c)))
            .collect();
        Self { entries }
    }
}

impl FromIterator<(usize, usize)> for SparsityPattern {
    fn from_iter<I: IntoIterator<Item = (usize, usize)>>(iter: I) -> Self {
        Self {
            entries: iter.into_iter().collect(),
        }
    }
}

/// A smooth NLP with sparse first and second derivatives, in the form IPOPT solves.
///
/// Use `f64::INFINITY` / `f64::NEG_INFINITY` for missing bounds and equal lower and upper
/// bounds for equalities. Evaluation methods take `&mut self` so an implementation may cache
/// work shared between f, g and their derivatives at the same `x`.
pub trait SparseNlp {
    /// Called once before every solve, before sizes, bounds and patterns are read: a problem
    /// whose sparsity depends on parameters changed since the last solve settles it here. The
    /// default does nothing.
    fn prepare_solve(&mut self) {}

    /// Number of variables n.
    fn num_variables(&self) -> usize;

    /// Number of constraints m.
    fn num_constraints(&self) -> usize;

    /// Fills the variable bounds x_L, x_U (length n each).
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]);

    /// Fills the constraint bounds g_L, g_U (length m each).
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]);

    /// Fills the initial point x0 (length n) used when no warm start is given.
    fn initial_point(&self, x: &mut [f64]);

    /// Pattern of the m x n constraint Jacobian dg/dx.
    fn jacobian_pattern(&self) -> SparsityPattern;

    /// Pattern of the lower triangle (row >= col) of the n x n Hessian of the Lagrangian.
    fn hessian_pattern(&self) -> SparsityPattern;

    /// Objective f(x).
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError>;

    /// Gradient of f at x (dense, length n).
    fn objective_gradient(&mut self, x: &[f64], gradient: &mut [f64]) -> Result<(), EvalError>;

    /// Constraint values g(x) (length m).
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError>;

    /// Jacobian values in the order of [`SparseNlp::jacobian_pattern`].
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> Result<(), EvalError>;

    /// Values of `objective_factor * Hf(x) + sum_i multipliers[i] * Hg_i(x)` in the order of
    /// [`SparseNlp::hessian_pattern`].
    fn hessian_values(
        &mut self,
        x: &[f64],
        objective_factor: f64,
        multipliers: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError>;
}

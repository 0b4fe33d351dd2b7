//! IPOPT settings: the few this project tunes by name plus a pass-through for any other.

use crate::linear_solver::LinearSolver;

/// Which Hessian of the Lagrangian IPOPT uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HessianMode {
    /// The problem's own [`crate::SparseNlp::hessian_values`]; the paper (Table I) finds it far
    /// faster than quasi-Newton for the inner level.
    #[default]
    Exact,
    /// IPOPT's limited-memory (L-BFGS) approximation; the Hessian callbacks are never called.
    LimitedMemory,
}

/// The value of a pass-through option, typed as IPOPT registers it.
#[derive(Debug, Clone, PartialEq)]
pub enum OptionValue {
    /// A string option such as `mu_strategy = adaptive`.
    Str(String),
    /// An integer option such as `max_soc = 4`.
    Int(i32),
    /// A numeric option such as `bound_push = 1e-3`.
    Num(f64),
}

impl std::fmt::Display for OptionValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Str(s) => write!(f, "\"{s}\""),
            Self::Int(i) => write!(f, "{i}"),
            Self::Num(x) => write!(f, "{x:e}"),
        }
    }
}

/// Settings applied to IPOPT before every solve.
///
/// The named fields are applied first, then the pass-through options in insertion order, so a
/// pass-through option overrides a named field or a warm-start default of the same name.
#[derive(Debug, Clone, PartialEq)]
pub struct IpoptOptions {
    /// Convergence tolerance on the scaled NLP error (`tol`).
    pub tolerance: f64,
    /// Iteration limit (`max_iter`).
    pub max_iterations: i32,
    /// Console verbosity 0..=12 (`print_level`); 0 is silent, 5 is IPOPT's usual table.
    pub print_level: i32,
    /// Exact or limited-memory Hessian (`hessian_approximation`).
    pub hessian: HessianMode,
    /// The KKT solver (`linear_solver`).
    pub linear_solver: LinearSolver,
    extra: Vec<(String, OptionValue)>,
}

impl Default for IpoptOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-8,
            max_iterations: 3000,
            print_level: 0,
            hessian: HessianMode::Exact,
            linear_solver: LinearSolver::Automatic,
            extra: Vec::new(),
        }
    }
}

impl IpoptOptions {
    /// Sets `tol`.
    pub fn tolerance(mut self, tolerance: f64) -> Self {
        self.tolerance = tolerance;
        self
    }

    /// Sets `max_iter`.
    pub fn max_iterations(mut self, max_iterations: i32) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// Sets `print_level`.
    pub fn print_level(mut self, print_level: i32) -> Self {
        self.print_level = print_level;
        self
    }

    /// Chooses the Hessian.
    pub fn hessian(mut self, hessian: HessianMode) -> Self {
        self.hessian = hessian;
        self
    }

    /// Chooses the KKT solver.
    pub fn linear_solver(mut self, solver: LinearSolver) -> Self {
        self.linear_solver = solver;
        self
    }

    /// Adds any IPOPT string option. Never pass `linear_solver pardiso` here: IPOPT exits the
    /// process if it cannot load a Pardiso library; [`LinearSolver`] loads `dcm-kkt` safely.
    pub fn string(mut self, name: impl Into<String>, value: impl Into<String>) -> Self {
        self.extra
            .push((name.into(), OptionValue::Str(value.into())));
        self
    }

    /// Adds any IPOPT integer option.
    pub fn integer(mut self, name: impl Into<String>, value: i32) -> Self {
        self.extra.push((name.into(), OptionValue::Int(value)));
        self
    }

    /// Adds any IPOPT numeric option.
    pub fn number(mut self, name: impl Into<String>, value: f64) -> Self {
        self.extra.push((name.into(), OptionValue::Num(value)));
        self
    }

    /// The pass-through options in the order they are applied.
    pub fn extra(&self) -> &[(String, OptionValue)] {
        &self.extra
    }
}

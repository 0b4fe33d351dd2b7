//! Sparse nonlinear programs and their IPOPT backend.
//!
//! [`SparseNlp`] is the problem interface in IPOPT's form (bounds, f, grad f, g, the sparse
//! Jacobian and the sparse lower-triangle Hessian of the Lagrangian, patterns given once).
//! The inner level of the planner (HOLM trajectory optimisation, paper Sec. IV) composes its
//! NLPs from variable blocks, constraint sets and cost terms on top of it ([`compose`]).
//! [`IpoptSolver`] solves any `SparseNlp` through ipopt-sys' C interface with options, warm
//! starts, an iteration observer and panic-safe callbacks.
//!
//! ```no_run
//! use dcm_nlp::{Hs071, IpoptOptions, IpoptSolver, WarmStart};
//!
//! let solver = IpoptSolver::new(IpoptOptions::default().tolerance(1e-9));
//! let mut problem = Hs071::default();
//! let cold = solver.solve(&mut problem)?;
//! assert!(cold.status.is_converged());
//! let warm = solver.solve_warm(&mut problem, &WarmStart::from(&cold))?;
//! println!("{} -> {} iterations", cold.iterations, warm.iterations);
//! # Ok::<(), dcm_nlp::NlpError>(())
//! ```

pub mod compose;
mod error;
mod hs071;
mod ipopt;
mod linear_solver;
mod options;
mod problem;
mod snapshot;
mod solution;
mod status;
mod trampolines;

pub use error::{EvalError, NlpError};
pub use hs071::Hs071;
pub use ipopt::IpoptSolver;
pub use linear_solver::{KKT_LIBRARY_VARIABLE, LinearSolver, kkt_library, kkt_solver_description};
pub use options::{HessianMode, IpoptOptions, OptionValue};
pub use problem::{SparseNlp, SparsityPattern};
pub use snapshot::max_violation;
pub use solution::{IterationInfo, Solution, WarmStart};
pub use status::SolveStatus;

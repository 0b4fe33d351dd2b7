//! The IPOPT backend: a safe driver over ipopt-sys' C interface (`cnlp_*`).
//!
//! Each solve creates a fresh IPOPT application, applies the options, solves and frees it.
//! That keeps repeated solves independent (options, sizes and patterns may change between
//! them, and IPOPT's `ReOptimizeTNLP` would reuse the first solve's structure); the cost is
//! IPOPT's set-up, which the HS071 benchmark in `examples/` measures.
//!
//! Two IPOPT behaviours a caller should know: like every IPOPT front end, the application
//! reads an `ipopt.opt` file from the working directory if one exists; and a rejected option
//! is reported by IPOPT on stdout (before `print_level` takes effect) as well as returned here
//! as [`NlpError::InvalidOption`].

use std::ffi::CString;
use std::sync::{Mutex, PoisonError};
use std::time::Instant;

use ipopt_sys as sys;

use crate::error::NlpError;
use crate::linear_solver;
use crate::options::{HessianMode, IpoptOptions, OptionValue};
use crate::problem::SparseNlp;
use crate::snapshot::ProblemSnapshot;
use crate::solution::{IterationInfo, Solution, WarmStart};
use crate::status::SolveStatus;
use crate::trampolines::{self, SolveContext};

/// Serialises IPOPT calls process-wide: sequential MUMPS (IPOPT's solver for large systems) is
/// not thread-safe, and a planner that solves from several threads must not corrupt it.
static IPOPT_LOCK: Mutex<()> = Mutex::new(());

/// Bound pushes for a warm start: the previous solution already lies on its active bounds,
/// and IPOPT's default pushes (1e-2) would move it back into the interior.
const WARM_START_PUSH: f64 = 1e-9;
/// Initial barrier parameter for a warm start, close to where the previous solve ended; the
/// default 0.1 would re-centre the iterate and throw the warm start away.
const WARM_START_MU: f64 = 1e-9;

/// Solves [`SparseNlp`]s with IPOPT. Holds only options, so it is cheap to clone and safe to
/// reuse (and share between threads) for any number of solves.
#[derive(Debug, Clone, Default)]
pub struct IpoptSolver {
    options: IpoptOptions,
}

impl IpoptSolver {
    /// A solver with the given options.
    pub fn new(options: IpoptOptions) -> Self {
        Self { options }
    }

    /// The options applied to every solve.
    pub fn options(&self) -> &IpoptOptions {
        &self.options
    }

    /// Mutable access to the options, to adjust them between solves.
    pub fn options_mut(&mut self) -> &mut IpoptOptions {
        &mut self.options
    }

    /// Solves from the problem's own initial point.
    pub fn solve(&self, problem: &mut dyn SparseNlp) -> Result<Solution, NlpError> {
        self.run(problem, None, None)
    }

    /// Solves from a previous primal-dual point (IPOPT's `warm_start_init_point`).
    pub fn solve_warm(
        &self,
        problem: &mut dyn SparseNlp,
        start: &WarmStart,
    ) -> Result<Solution, NlpError> {
        self.run(problem, Some(start), None)
    }

    /// Solves with an observer called once per iteration (iteration 0 is the initial point);
    /// returning `false` stops IPOPT with [`SolveStatus::UserRequestedStop`].
    pub fn solve_observed(
        &self,
        problem: &mut dyn SparseNlp,
        start: Option<&WarmStart>,
        mut observer: impl FnMut(&IterationInfo) -> bool,
    ) -> Result<Solution, NlpError> {
        self.run(problem, start, Some(&mut observer))
    }

    fn run(
        &self,
        problem: &mut dyn SparseNlp,
        warm_start: Option<&WarmStart>,
        observer: Option<trampolines::Observer<'_>>,
    ) -> Result<Solution, NlpError> {
        let started = Instant::now();
        problem.prepare_solve();
        let snapshot = ProblemSnapshot::capture(problem)?;
        if let Some(start) = warm_start {
            check_warm_start(start, &snapshot)?;
        }

        let _serial = IPOPT_LOCK.lock().unwrap_or_else(PoisonError::into_inner);
        let app = Application::create()?;
        self.apply_options(&app, warm_start.is_some(), snapshot.n, snapshot.m)?;
        // SAFETY: app.ptr is a live problem; the callback has the signature ipopt-sys expects.
        unsafe { sys::cnlp_set_intermediate_callback(app.ptr, Some(trampolines::intermediate)) };

        let mut ctx = SolveContext {
            problem,
            snapshot: &snapshot,
            warm_start,
            observer: observer.map(|o| -> trampolines::Observer<'_> { o }),
            last_iteration: 0,
            sizes_read: false,
            failed_evaluations: 0,
            panic_message: None,
        };
        // SAFETY: ctx outlives the call and is only reached through user_data by the
        // trampolines, which IPOPT calls synchronously on this thread.
        let result = unsafe { sys::cnlp_solve(app.ptr, trampolines::as_user_data(&mut ctx)) };

        if let Some(message) = ctx.panic_message.take() {
            return Err(NlpError::CallbackPanicked(message));
        }
        let status = SolveStatus::from_code(result.status);
        if !ctx.sizes_read {
            return Err(NlpError::NoSolution { status });
        }
        let (n, m) = (snapshot.n, snapshot.m);
        // SAFETY: once IPOPT read the sizes, ipopt-sys sized these arrays to n and m; they live
        // in `app` until it is dropped below.
        let (x, constraints, lambda, z_l, z_u) = unsafe {
            (
                copy_array(result.data.x, n),
                copy_array(result.g, m),
                copy_array(result.data.mult_g, m),
                copy_array(result.data.mult_x_L, n),
                copy_array(result.data.mult_x_U, n),
            )
        };
        let (
            Some(x),
            Some(constraints),
            Some(constraint_multipliers),
            Some(lower_bound_multipliers),
            Some(upper_bound_multipliers),
        ) = (x, constraints, lambda, z_l, z_u)
        else {
            return Err(NlpError::NoSolution { status });
        };
        drop(app);

        // IPOPT reports f and g at its last iterate, before it projects x back into the
        // original (unrelaxed) bounds (`honor_original_bounds`); re-evaluate at the returned x
        // so that x, f and g agree, keeping IPOPT's values if the problem cannot evaluate there.
        let mut constraints = constraints;
        let objective = consistent_values(ctx.problem, &x, result.obj_val, &mut constraints);
        let bound_violation = snapshot.bound_violation(&x, &constraints);
        Ok(Solution {
            status,
            objective,
            bound_violation,
            x,
            constraints,
            constraint_multipliers,
            lower_bound_multipliers,
            upper_bound_multipliers,
            iterations: ctx.last_iteration,
            failed_evaluations: ctx.failed_evaluations,
            wall_time: started.elapsed(),
        })
    }

    fn apply_options(
        &self,
        app: &Application,
        warm: bool,
        n: usize,
        m: usize,
    ) -> Result<(), NlpError> {
        let o = &self.options;
        let hessian = match o.hessian {
            HessianMode::Exact => "exact",
            HessianMode::LimitedMemory => "limited-memory",
        };
        // `sb` suppresses the licence banner, which IPOPT prints even at print_level 0.
        app.set("sb", &OptionValue::Str("yes".into()))?;
        app.set("print_level", &OptionValue::Int(o.print_level))?;
        app.set("tol", &OptionValue::Num(o.tolerance))?;
        app.set("max_iter", &OptionValue::Int(o.max_iterations))?;
        app.set("hessian_approximation", &OptionValue::Str(hessian.into()))?;
        // No timing of every sub-step: on small problems its clock calls cost up to a third
        // of the solve; the wall time is measured around the solve instead.
        app.set("timing_statistics", &OptionValue::Str("no".into()))?;
        let (solver, library) = linear_solver::ipopt_choice(o.linear_solver, n, m);
        app.set("linear_solver", &OptionValue::Str(solver.into()))?;
        if let Some(path) = library {
            app.set("pardisolib", &OptionValue::Str(path.display().to_string()))?;
        }
        if warm {
            app.set("warm_start_init_point", &OptionValue::Str("yes".into()))?;
            for push in [
                "warm_start_bound_push",
                "warm_start_slack_bound_push",
                "warm_start_mult_bound_push",
            ] {
                app.set(push, &OptionValue::Num(WARM_START_PUSH))?;
            }
            app.set("mu_init", &OptionValue::Num(WARM_START_MU))?;
        }
        for (name, value) in o.extra() {
            app.set(name, value)?;
        }
        Ok(())
    }
}

fn check_warm_start(start: &WarmStart, snapshot: &ProblemSnapshot) -> Result<(), NlpError> {
    let lengths = [
        ("x", start.x.len(), snapshot.n),
        (
            "constraint multipliers",
            start.constraint_multipliers.len(),
            snapshot.m,
        ),
        (
            "lower bound multipliers",
            start.lower_bound_multipliers.len(),
            snapshot.n,
        ),
        (
            "upper bound multipliers",
            start.upper_bound_multipliers.len(),
            snapshot.n,
        ),
    ];
    for (what, got, want) in lengths {
        if got != want {
            return Err(NlpError::WarmStartMismatch(format!(
                "{what} has length {got}, the problem needs {want}"
            )));
        }
    }
    let all = start
        .x
        .iter()
        .chain(&start.constraint_multipliers)
        .chain(&start.lower_bound_multipliers)
        .chain(&start.upper_bound_multipliers);
    if all.into_iter().any(|v| !v.is_finite()) {
        return Err(NlpError::WarmStartMismatch(
            "it contains non-finite values".into(),
        ));
    }
    Ok(())
}

/// f(x) and g(x) from the problem, or IPOPT's `objective` and `constraints` if either fails.
fn consistent_values(
    problem: &mut dyn SparseNlp,
    x: &[f64],
    objective: f64,
    constraints: &mut [f64],
) -> f64 {
    let mut g = vec![0.0; constraints.len()];
    match (problem.objective(x), problem.constraints(x, &mut g)) {
        (Ok(f), Ok(())) => {
            constraints.copy_from_slice(&g);
            f
        }
        _ => objective,
    }
}

/// Copies `len` numbers out of an ipopt-sys solution array; `None` if it is missing.
///
/// # Safety
/// A non-null `ptr` must point to at least `len` numbers.
unsafe fn copy_array(ptr: *const f64, len: usize) -> Option<Vec<f64>> {
    if len == 0 {
        return Some(Vec::new());
    }
    if ptr.is_null() {
        return None;
    }
    // SAFETY: guaranteed by the caller.
    Some(unsafe { std::slice::from_raw_parts(ptr, len) }.to_vec())
}

/// One IPOPT application with its callbacks registered (an ipopt-sys `CNLP_Problem`).
struct Application {
    ptr: sys::CNLP_ProblemPtr,
}

impl Application {
    fn create() -> Result<Self, NlpError> {
        let mut ptr: sys::CNLP_ProblemPtr = std::ptr::null_mut();
        // SAFETY: all callbacks match ipopt-sys' signatures; ptr receives the new problem.
        let status = unsafe {
            sys::cnlp_create_problem(
                &mut ptr,
                0,
                Some(trampolines::sizes),
                Some(trampolines::init),
                Some(trampolines::bounds),
                Some(trampolines::eval_f),
                Some(trampolines::eval_g),
                Some(trampolines::eval_grad_f),
                Some(trampolines::eval_jac_g),
                Some(trampolines::eval_h),
                None,
            )
        };
        if status != sys::CNLP_CreateProblemStatus_CNLP_SUCCESS || ptr.is_null() {
            return Err(NlpError::CreateFailed(status));
        }
        Ok(Self { ptr })
    }

    fn set(&self, name: &str, value: &OptionValue) -> Result<(), NlpError> {
        let rejected = || NlpError::InvalidOption {
            name: name.to_owned(),
            value: value.to_string(),
        };
        let key = CString::new(name).map_err(|_| rejected())?;
        // SAFETY: self.ptr is live; the strings are NUL-terminated and outlive the calls.
        let accepted = unsafe {
            match value {
                OptionValue::Str(s) => {
                    let val = CString::new(s.as_str()).map_err(|_| rejected())?;
                    sys::cnlp_add_str_option(self.ptr, key.as_ptr(), val.as_ptr())
                }
                OptionValue::Int(i) => sys::cnlp_add_int_option(self.ptr, key.as_ptr(), *i),
                OptionValue::Num(x) => sys::cnlp_add_num_option(self.ptr, key.as_ptr(), *x),
            }
        };
        if accepted == 0 {
            return Err(rejected());
        }
        Ok(())
    }
}

impl Drop for Application {
    fn drop(&mut self) {
        // SAFETY: ptr came from cnlp_create_problem and is freed exactly once.
        unsafe { sys::cnlp_free_problem(self.ptr) };
    }
}

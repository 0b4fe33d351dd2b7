//! The IPOPT backend: a safe driver over ipopt-sys' C interface (`cnlp_*`).
//!
//! An IPOPT application outlives its solve: it waits, idle, for the next solve of a problem
//! with the same sizes and the same options, which takes it up through IPOPT's re-solve
//! (`ReOptimizeTNLP`). Building one registers all of IPOPT's options, about 0.2 ms, a twentieth
//! of a HOLM primitive's solve. The re-solve rebuilds the problem's spaces, structures and
//! starting point and re-initializes every algorithm object from the options (IPOPT's
//! `warm_start_same_structure`, which would skip that, stays off), so a solve does not depend
//! on the ones before it; what it saves is the application itself.
//!
//! Two IPOPT behaviours a caller should know: like every IPOPT front end, an application
//! reads an `ipopt.opt` file from the working directory if one exists (once, when it is
//! built); and a rejected option is reported by IPOPT on stdout (before `print_level` takes
//! effect) as well as returned here as [`NlpError::InvalidOption`].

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
/// not thread-safe, and a planner that solves from several threads must not corrupt it. It
/// also guards [`IDLE`]'s hand-overs.
static IPOPT_LOCK: Mutex<()> = Mutex::new(());

/// Applications between solves (see the module documentation), the most recently used last.
static IDLE: Mutex<Vec<Application>> = Mutex::new(Vec::new());

/// Idle applications kept at most, the least recently used dropped first: one for each
/// primitive type and solver of a planner. Each holds its last problem's IPOPT data and
/// linear solver, up to `dcm_kkt`'s 16 MB work array for the largest systems.
const MAX_IDLE: usize = 16;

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

        let serial = IPOPT_LOCK.lock().unwrap_or_else(PoisonError::into_inner);
        let setup = Setup {
            sizes: [
                snapshot.n,
                snapshot.m,
                snapshot.jac_rows.len(),
                snapshot.hess_rows.len(),
            ],
            options: self.settings(warm_start.is_some(), snapshot.n, snapshot.m),
        };
        let app = Application::take(setup)?;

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
        if ran_the_algorithm(status) {
            app.put_back();
        } else {
            drop(app);
        }
        drop(serial);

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

    /// The options a solve gives IPOPT, in the order it sets them: this solver's, with those
    /// of a warm start and the linear solver for `n` variables and `m` constraints.
    fn settings(&self, warm: bool, n: usize, m: usize) -> Vec<(String, OptionValue)> {
        let o = &self.options;
        let hessian = match o.hessian {
            HessianMode::Exact => "exact",
            HessianMode::LimitedMemory => "limited-memory",
        };
        let text = |s: &str| OptionValue::Str(s.into());
        let mut settings = vec![
            // `sb` suppresses the licence banner, which IPOPT prints even at print_level 0.
            ("sb".to_owned(), text("yes")),
            ("print_level".to_owned(), OptionValue::Int(o.print_level)),
            ("tol".to_owned(), OptionValue::Num(o.tolerance)),
            ("max_iter".to_owned(), OptionValue::Int(o.max_iterations)),
            ("hessian_approximation".to_owned(), text(hessian)),
            // No timing of every sub-step: on small problems its clock calls cost up to a
            // third of the solve; the wall time is measured around the solve instead.
            ("timing_statistics".to_owned(), text("no")),
        ];
        let (solver, library) = linear_solver::ipopt_choice(o.linear_solver, n, m);
        settings.push(("linear_solver".to_owned(), text(solver)));
        if let Some(path) = library {
            settings.push(("pardisolib".to_owned(), text(&path.display().to_string())));
        }
        if warm {
            settings.push(("warm_start_init_point".to_owned(), text("yes")));
            for push in [
                "warm_start_bound_push",
                "warm_start_slack_bound_push",
                "warm_start_mult_bound_push",
            ] {
                settings.push((push.to_owned(), OptionValue::Num(WARM_START_PUSH)));
            }
            settings.push(("mu_init".to_owned(), OptionValue::Num(WARM_START_MU)));
        }
        settings.extend(o.extra().iter().cloned());
        settings
    }
}

/// True if the solve ended in one of IPOPT's algorithm outcomes, after the application had
/// built its problem adapter and algorithm: then it can take up a re-solve.
fn ran_the_algorithm(status: SolveStatus) -> bool {
    use SolveStatus::*;
    matches!(
        status,
        Success
            | AcceptableLevel
            | Infeasible
            | SearchDirectionTooSmall
            | DivergingIterates
            | UserRequestedStop
            | FeasiblePointFound
            | MaxIterations
            | RestorationFailed
            | ErrorInStepComputation
            | MaxCpuTime
    )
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

/// What an application is set up for: the sizes of the problems it solves (variables,
/// constraints, Jacobian and Hessian entries) and the options it was given, in order.
#[derive(Debug, PartialEq)]
struct Setup {
    sizes: [usize; 4],
    options: Vec<(String, OptionValue)>,
}

/// One IPOPT application with its callbacks registered (an ipopt-sys `CNLP_Problem`), and
/// what it is set up for.
struct Application {
    ptr: sys::CNLP_ProblemPtr,
    setup: Setup,
}

// SAFETY: IPOPT's objects are tied to no thread, and an application is used by one solve at
// a time: under `IPOPT_LOCK`, or idle in `IDLE`.
unsafe impl Send for Application {}

impl Application {
    /// The idle application set up for `setup`, or a new one given its options. The caller
    /// holds `IPOPT_LOCK`.
    fn take(setup: Setup) -> Result<Self, NlpError> {
        let mut idle = IDLE.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(position) = idle.iter().rposition(|app| app.setup == setup) {
            return Ok(idle.remove(position));
        }
        drop(idle);
        let app = Self::create(setup)?;
        for (name, value) in &app.setup.options {
            app.set(name, value)?;
        }
        // SAFETY: app.ptr is a live problem; the callback has the signature ipopt-sys expects.
        unsafe { sys::cnlp_set_intermediate_callback(app.ptr, Some(trampolines::intermediate)) };
        Ok(app)
    }

    /// Leaves the application idle for the next solve it is set up for, once its solve has
    /// run IPOPT's algorithm (a re-solve needs the first solve's problem adapter). The caller
    /// holds `IPOPT_LOCK`.
    fn put_back(self) {
        let mut idle = IDLE.lock().unwrap_or_else(PoisonError::into_inner);
        if idle.len() == MAX_IDLE {
            idle.remove(0);
        }
        idle.push(self);
    }

    fn create(setup: Setup) -> Result<Self, NlpError> {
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
        Ok(Self { ptr, setup })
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A setup of its own: an option value no other test gives.
    fn setup(tol: f64) -> Setup {
        Setup {
            sizes: [3, 1, 3, 6],
            options: vec![("tol".to_owned(), OptionValue::Num(tol))],
        }
    }

    #[test]
    fn an_idle_application_serves_only_its_own_setup() {
        let _serial = IPOPT_LOCK.lock().unwrap_or_else(PoisonError::into_inner);
        let app = Application::take(setup(1.25e-7)).unwrap();
        let ptr = app.ptr;
        app.put_back();
        let other = Application::take(setup(1.5e-7)).unwrap();
        assert_ne!(
            other.ptr, ptr,
            "another setup gets an application of its own"
        );
        let again = Application::take(setup(1.25e-7)).unwrap();
        assert_eq!(
            again.ptr, ptr,
            "the same setup takes the idle application up"
        );
        let third = Application::take(setup(1.25e-7)).unwrap();
        assert_ne!(third.ptr, ptr, "an application serves one solve at a time");
    }

    #[test]
    fn the_least_recently_used_idle_application_goes_first() {
        let _serial = IPOPT_LOCK.lock().unwrap_or_else(PoisonError::into_inner);
        Application::take(setup(2.5e-7)).unwrap().put_back();
        let newer = |k: usize| setup(3e-7 + k as f64 * 1e-9);
        for k in 0..MAX_IDLE {
            Application::take(newer(k)).unwrap().put_back();
        }
        let idle = IDLE.lock().unwrap();
        assert_eq!(idle.len(), MAX_IDLE);
        assert!(idle.iter().all(|app| app.setup != setup(2.5e-7)));
        assert!((0..MAX_IDLE).all(|k| idle.iter().any(|app| app.setup == newer(k))));
    }
}

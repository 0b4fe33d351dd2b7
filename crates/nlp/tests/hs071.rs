//! HS071 through the IPOPT backend: optimum, Hessian modes, warm start, observer, reuse and
//! IPOPT's own derivative checker.

mod common;

use common::{HS071_F_STAR, HS071_X_STAR, Hs071Variant};
use dcm_nlp::{
    HessianMode, Hs071, IpoptOptions, IpoptSolver, Solution, SolveStatus, SparseNlp, WarmStart,
};

fn assert_at_hs071_optimum(solution: &Solution) {
    assert!(
        (solution.objective - HS071_F_STAR).abs() <= 1e-6,
        "f = {}",
        solution.objective
    );
    for (xi, xs) in solution.x.iter().zip(HS071_X_STAR) {
        assert!((xi - xs).abs() <= 1e-3, "x = {:?}", solution.x);
    }
    // IPOPT relaxes bounds by bound_relax_factor (1e-8) times max(1, |bound|): the product
    // constraint (bound 25) may be violated by up to 2.5e-7, the equality not at all.
    let g = &solution.constraints;
    assert!(g[0] >= 25.0 - 1e-8 * 25.0 - 1e-12, "g0 = {}", g[0]);
    assert!((g[1] - 40.0).abs() <= 1e-7, "g1 = {}", g[1]);
    assert!(solution.bound_violation <= 1e-8 * 25.0 + 1e-12);
    // The reported constraint values are the problem's own g at the reported x.
    let mut g_check = [0.0; 2];
    Hs071::default()
        .constraints(&solution.x, &mut g_check)
        .unwrap();
    assert_eq!(g_check.as_slice(), g.as_slice());
}

#[test]
fn exact_hessian_reaches_the_known_optimum() {
    let solver = IpoptSolver::new(IpoptOptions::default());
    let mut problem = Hs071Variant::default();
    let solution = solver.solve(&mut problem).unwrap();
    assert_eq!(solution.status, SolveStatus::Success);
    assert!(solution.status.is_converged());
    assert_at_hs071_optimum(&solution);
    assert!(problem.hessian_evaluations > 0);
    assert_eq!(solution.failed_evaluations, 0);
    // KKT stationarity: grad f + J^T lambda - z_L + z_U = 0 at the solution.
    let mut grad = [0.0; 4];
    let mut jac = [0.0; 8];
    problem.objective_gradient(&solution.x, &mut grad).unwrap();
    problem.jacobian_values(&solution.x, &mut jac).unwrap();
    for j in 0..4 {
        let residual = grad[j]
            + jac[j] * solution.constraint_multipliers[0]
            + jac[4 + j] * solution.constraint_multipliers[1]
            - solution.lower_bound_multipliers[j]
            + solution.upper_bound_multipliers[j];
        assert!(
            residual.abs() <= 1e-6,
            "stationarity residual {j}: {residual}"
        );
    }
}

#[test]
fn limited_memory_hessian_converges_without_hessian_calls() {
    let exact = IpoptSolver::new(IpoptOptions::default())
        .solve(&mut Hs071::default())
        .unwrap();
    let solver = IpoptSolver::new(IpoptOptions::default().hessian(HessianMode::LimitedMemory));
    let mut problem = Hs071Variant::default();
    let solution = solver.solve(&mut problem).unwrap();
    assert!(solution.status.is_converged(), "{:?}", solution.status);
    assert_at_hs071_optimum(&solution);
    assert_eq!(problem.hessian_evaluations, 0);
    assert!(solution.iterations >= exact.iterations);
}

#[test]
fn warm_start_from_the_solution_needs_few_iterations() {
    let solver = IpoptSolver::new(IpoptOptions::default());
    let mut problem = Hs071::default();
    let cold = solver.solve(&mut problem).unwrap();
    let warm = solver
        .solve_warm(&mut problem, &WarmStart::from(&cold))
        .unwrap();
    assert_eq!(warm.status, SolveStatus::Success);
    assert_at_hs071_optimum(&warm);
    assert!(warm.iterations <= 2, "warm start took {}", warm.iterations);
    assert!(cold.iterations >= 5, "cold start took {}", cold.iterations);
}

#[test]
fn observer_sees_every_iteration_in_order() {
    let solver = IpoptSolver::new(IpoptOptions::default());
    let mut seen = Vec::new();
    let solution = solver
        .solve_observed(&mut Hs071::default(), None, |info| {
            seen.push(*info);
            true
        })
        .unwrap();
    let numbers: Vec<usize> = seen.iter().map(|i| i.iteration).collect();
    assert_eq!(numbers, (0..=solution.iterations).collect::<Vec<_>>());
    let last = seen.last().unwrap();
    // The last report is IPOPT's final iterate, before it projects x into the bounds.
    assert!((last.objective - solution.objective).abs() <= 1e-6);
    assert!(last.primal_infeasibility <= 1e-8);
    assert!(last.dual_infeasibility <= 1e-8);
    assert!(seen.iter().all(|i| !i.restoration_phase));
    // Iteration 0 is the start (1, 5, 5, 1): f = 1 * 1 * 11 + 5 = 16.
    assert!(
        (seen[0].objective - 16.0).abs() <= 0.2,
        "{}",
        seen[0].objective
    );
}

#[test]
fn observer_can_stop_the_solve() {
    let solver = IpoptSolver::new(IpoptOptions::default());
    let solution = solver
        .solve_observed(&mut Hs071::default(), None, |info| info.iteration < 3)
        .unwrap();
    assert_eq!(solution.status, SolveStatus::UserRequestedStop);
    assert!(!solution.status.is_converged());
    assert_eq!(solution.iterations, 3);
}

#[test]
fn repeated_solves_are_identical() {
    let solver = IpoptSolver::new(IpoptOptions::default());
    let mut problem = Hs071::default();
    let first = solver.solve(&mut problem).unwrap();
    let infeasible = solver.solve(&mut common::DiscAndHalfPlane).unwrap();
    assert_eq!(infeasible.status, SolveStatus::Infeasible);
    let second = solver.solve(&mut problem).unwrap();
    assert_eq!(first.x, second.x);
    assert_eq!(first.constraint_multipliers, second.constraint_multipliers);
    assert_eq!(first.iterations, second.iterations);
    assert_eq!(first.objective, second.objective);
}

/// A solve of the same sizes and options takes up the last one's IPOPT application (see
/// `dcm_nlp::ipopt`); fixing x0 (lower = upper bound, which IPOPT turns into a parameter) and
/// freeing it again change the problem IPOPT builds between solves of one application.
#[test]
fn a_reused_application_follows_changed_bounds() {
    let solver = IpoptSolver::new(IpoptOptions::default());
    let fixed = || Hs071Variant {
        x0_lower: Some(5.0),
        ..Hs071Variant::default()
    };
    let first = solver.solve(&mut Hs071Variant::default()).unwrap();
    let reused = solver.solve(&mut fixed()).unwrap();
    let again = solver.solve(&mut Hs071Variant::default()).unwrap();
    // `print_frequency_iter` 1 is IPOPT's default: options of their own, so a new application.
    let fresh = IpoptSolver::new(IpoptOptions::default().integer("print_frequency_iter", 1))
        .solve(&mut fixed())
        .unwrap();
    assert_at_hs071_optimum(&first);
    assert!(reused.status.is_converged(), "{:?}", reused.status);
    assert_eq!(reused.x[0], 5.0);
    assert!(
        reused.objective > HS071_F_STAR + 1.0,
        "{}",
        reused.objective
    );
    assert_eq!(reused.iterations, fresh.iterations);
    for (a, b) in reused.x.iter().zip(&fresh.x) {
        assert!((a - b).abs() < 1e-9, "{:?} vs {:?}", reused.x, fresh.x);
    }
    assert_eq!(again.iterations, first.iterations);
    for (a, b) in again.x.iter().zip(&first.x) {
        assert!((a - b).abs() < 1e-9, "{:?} vs {:?}", again.x, first.x);
    }
}

#[test]
fn concurrent_solves_agree() {
    let solver = IpoptSolver::new(IpoptOptions::default());
    let reference = solver.solve(&mut Hs071::default()).unwrap();
    let results: Vec<Solution> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..3)
            .map(|_| scope.spawn(|| solver.solve(&mut Hs071::default()).unwrap()))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for result in results {
        assert_eq!(result.x, reference.x);
        assert_eq!(result.iterations, reference.iterations);
    }
}

/// Runs IPOPT's second-order derivative checker and returns its log (file output, print
/// level 5) together with the solution.
fn derivative_check(problem: &mut dyn SparseNlp) -> (String, Solution) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("ipopt.log");
    let options = IpoptOptions::default()
        .string("derivative_test", "second-order")
        .string("output_file", log.to_str().unwrap())
        .integer("file_print_level", 5);
    let solution = IpoptSolver::new(options).solve(problem).unwrap();
    (std::fs::read_to_string(&log).unwrap(), solution)
}

#[test]
fn derivative_checker_accepts_hs071_derivatives() {
    let (log, solution) = derivative_check(&mut Hs071::default());
    assert!(log.contains("Starting derivative checker for second derivatives"));
    assert!(
        log.contains("No errors detected by derivative checker."),
        "{log}"
    );
    // The iteration count recovered from the observer equals IPOPT's own.
    let expected = format!("Number of Iterations....: {}\n", solution.iterations);
    assert!(log.contains(&expected), "{log}");
}

#[test]
fn derivative_checker_flags_a_wrong_hessian_entry() {
    let mut problem = Hs071Variant {
        hessian_error: Some((7, 0.5)),
        ..Default::default()
    };
    let (log, _) = derivative_check(&mut problem);
    assert!(
        !log.contains("No errors detected by derivative checker."),
        "{log}"
    );
    assert!(log.contains("Derivative checker detected"), "{log}");
}

//! Solves one task of the Table I benchmark, with the benchmark's exact-Hessian options, and
//! prints IPOPT's iteration table and timing statistics, then times the problem's callbacks
//! at the solution: the tool behind the speed measurements of `dcm_holm::benchmark`.
//!
//! `cargo run --release -p dcm-holm --example benchmark_task -- KIND RUN [OPTION VALUE ...]`
//!
//! KIND indexes `PrimitiveKind::ALL` (0 = Cnt2Cnt ... 5 = Cnt&Cnt2Sw), RUN is the task
//! number (0..15); further pairs are IPOPT options (integers, numbers or strings, e.g.
//! `linear_solver mumps` to compare with MUMPS, `print_level 0` for the summary only).

use std::error::Error;
use std::time::{Duration, Instant};

use dcm_holm::benchmark::{benchmark_primitive, solver, task};
use dcm_holm::{HolmPrimitive, PrimitiveKind, Settings};
use dcm_nlp::{HessianMode, IpoptSolver, SparseNlp};

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: benchmark_task KIND RUN [OPTION VALUE ...]";
    let (Some(kind), Some(run)) = (args.first(), args.get(1)) else {
        return Err(usage.into());
    };
    let kind = *PrimitiveKind::ALL
        .get(kind.parse::<usize>()?)
        .ok_or("KIND is 0..=5")?;
    let run: usize = run.parse()?;
    if !args.len().is_multiple_of(2) {
        return Err(usage.into());
    }
    let mut options = solver(HessianMode::Exact)
        .options()
        .clone()
        .print_level(5)
        .string("print_timing_statistics", "yes");
    for pair in args[2..].chunks_exact(2) {
        let (name, value) = (pair[0].clone(), &pair[1]);
        options = if let Ok(v) = value.parse::<i32>() {
            options.integer(name, v)
        } else if let Ok(v) = value.parse::<f64>() {
            options.number(name, v)
        } else {
            options.string(name, value.clone())
        };
    }
    let primitive = benchmark_primitive(kind);
    let task = task(&primitive, run)?;
    let mut holm = HolmPrimitive::new(primitive, Settings::default(), &task)?;
    let outcome = holm.solve(&IpoptSolver::new(options))?;
    println!(
        "{} run {run}: {:?} after {} iterations in {:?}",
        primitive.name(),
        outcome.status,
        outcome.iterations,
        outcome.wall_time
    );

    let x = outcome.solution.x.clone();
    let lambda = outcome.solution.constraint_multipliers.clone();
    let nlp = holm.nlp_mut();
    let (n, m) = (nlp.num_variables(), nlp.num_constraints());
    let mut hessian = vec![0.0; nlp.hessian_pattern().len()];
    let mut jacobian = vec![0.0; nlp.jacobian_pattern().len()];
    let (mut g, mut gradient) = (vec![0.0; m], vec![0.0; n]);
    let time = |f: &mut dyn FnMut() -> Result<(), dcm_nlp::EvalError>| {
        let repetitions = 500;
        let started = Instant::now();
        for _ in 0..repetitions {
            f()?;
        }
        Ok::<Duration, dcm_nlp::EvalError>(started.elapsed() / repetitions)
    };
    let hessian_time = time(&mut || nlp.hessian_values(&x, 1.0, &lambda, &mut hessian))?;
    let jacobian_time = time(&mut || nlp.jacobian_values(&x, &mut jacobian))?;
    let first_order = time(&mut || {
        nlp.objective(&x)?;
        nlp.objective_gradient(&x, &mut gradient)?;
        nlp.constraints(&x, &mut g)
    })?;
    println!(
        "n {n}, m {m}, Hessian entries {} (as of the solve), Jacobian entries {} | \
         Hessian {hessian_time:?}, Jacobian {jacobian_time:?}, f + grad f + g {first_order:?}",
        hessian.len(),
        jacobian.len()
    );
    Ok(())
}

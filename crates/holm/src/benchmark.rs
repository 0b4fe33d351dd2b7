//! The Table I benchmark: 15 tasks per primitive type over three objects (sphere, rectangular
//! box, parallelogram box), translations of 0-1 m and rotations of 0-180 degrees, solved from
//! the zero initial point with the exact and the limited-memory Hessian; a run succeeds only
//! if IPOPT converged and the plan passes [`crate::verify()`].

use std::f64::consts::PI;
use std::path::Path;
use std::time::Duration;

use dcm_model::{ObjectDescription, PartnerModel, PolarContact, Pose, RigidObject, Shape};
use dcm_nlp::compose::Composite;
use dcm_nlp::{HessianMode, IpoptOptions, IpoptSolver};
use serde::Serialize;

use crate::error::HolmError;
use crate::primitive::{Hand, HandPattern, Primitive, PrimitiveKind};
use crate::solve::HolmPrimitive;
use crate::task::{GoalTolerance, HandStart, Settings, Task};
use crate::verify::{Tolerances, verify};

/// Runs per primitive type (as in the paper).
pub const RUNS: usize = 15;

/// The three benchmark objects (mass 1 kg, mu 0.5): the paper's sphere of radius 0.265 m, a
/// 0.5 m x 0.3 m box and a 0.4 m x 0.3 m parallelogram leaning by 0.3 rad.
pub fn objects() -> [ObjectDescription; 3] {
    let object = |shape| ObjectDescription {
        shape,
        length: 0.6,
        mass: 1.0,
        friction: 0.5,
    };
    [
        object(Shape::Sphere { radius: 0.265 }),
        object(Shape::Box {
            width: 0.5,
            height: 0.3,
        }),
        object(Shape::Parallelogram {
            width: 0.4,
            height: 0.3,
            skew: 0.3,
        }),
    ]
}

/// The partner of the benchmark tasks (the issue leaves it open; the authors' examples use
/// stiffnesses of 0-10 and dampings of 10-50 with the partner pulling toward the goal).
/// Cnt&Cnt: carries half the weight and pulls gently toward the goal, so the agent's two
/// hands do most of the positioning. The kinds where one hand breaks or makes contact: while
/// the robot regrasps the partner carries the weight, since a single unilateral contact can
/// hold half the weight at rest only from below the CoM (the outer level's support rule),
/// which a free contact from the zero seed rarely finds. Single hand: one pushing contact
/// cannot steer three degrees of freedom, so the partner leads (stiffer, whole weight) and
/// the agent's hand assists.
pub fn benchmark_partner(kind: PrimitiveKind, goal: Pose<f64>) -> PartnerModel {
    let (stiffness, damping, load_share) = if kind == PrimitiveKind::CntCnt {
        ([4.0, 4.0, 1.0], [4.0, 4.0, 1.0], 0.5)
    } else if kind.is_bimanual() {
        ([4.0, 4.0, 1.0], [4.0, 4.0, 1.0], 1.0)
    } else {
        ([6.0, 6.0, 1.5], [5.0, 5.0, 1.2], 1.0)
    };
    PartnerModel {
        goal,
        goal_velocity: Pose::default(),
        stiffness,
        damping,
        load_share,
    }
}

/// Deterministic pseudo-random numbers in [0, 1) (a 64-bit LCG), so every run of the
/// benchmark sees the same tasks.
#[derive(Debug, Clone)]
pub struct Lcg(u64);

impl Lcg {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1))
    }

    /// The next number in [0, 1).
    pub fn next_unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// How each hand of `primitive` starts: contact hands at a free location, swinging hands
/// 0.1 m outside the surface on their own side (left at beta = pi, right at beta = 0).
pub fn hand_starts(primitive: &Primitive, object: &RigidObject) -> [HandStart; 2] {
    let patterns = primitive.patterns();
    Hand::BOTH.map(|hand| match patterns[hand.index()] {
        HandPattern::Idle => HandStart::Unused,
        HandPattern::ContactContact | HandPattern::ContactSwing => HandStart::FreeContact,
        HandPattern::SwingContact => {
            let beta = if hand == Hand::Left { PI } else { 0.0 };
            HandStart::Swing {
                contact: PolarContact::new(beta, object.outline().rho(beta) + 0.1),
            }
        }
    })
}

/// Task `run` of the benchmark for `primitive`: object `run % 3`, start at rest at the origin,
/// goal at rest at a translation of 0-1 m in a random direction and a rotation of 0-180 deg.
pub fn task(primitive: &Primitive, run: usize) -> Result<Task, HolmError> {
    let description = objects()[run % 3].clone();
    let object = RigidObject::new(description.clone())?;
    let mut rng = Lcg::new(run as u64 + 1);
    let distance = rng.next_unit();
    let direction = 2.0 * PI * rng.next_unit();
    let rotation = PI * rng.next_unit() * if rng.next_unit() < 0.5 { -1.0 } else { 1.0 };
    let goal = Pose::new(
        distance * direction.cos(),
        distance * direction.sin(),
        rotation,
    );
    Ok(Task {
        object: description,
        start: Pose::default(),
        start_velocity: Pose::default(),
        goal,
        goal_velocity: Pose::default(),
        partner: benchmark_partner(primitive.kind, goal),
        hands: hand_starts(primitive, &object),
        total_time: 10.0,
        goal_tolerance: GoalTolerance::default(),
    })
}

/// One row of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Primitive type name.
    pub primitive: String,
    /// Free decision variables.
    pub variables: usize,
    /// Runs.
    pub runs: usize,
    /// Fraction of runs that converged and passed the verifier (exact Hessian).
    pub success_rate: f64,
    /// Median wall time of one exact-Hessian solve (ms).
    pub exact_ms: f64,
    /// Median exact-Hessian iterations.
    pub exact_iters: f64,
    /// Median wall time of one limited-memory solve (ms).
    pub lbfgs_ms: f64,
    /// Median limited-memory iterations.
    pub lbfgs_iters: f64,
    /// Fraction of limited-memory runs that converged and passed the verifier.
    pub lbfgs_success_rate: f64,
}

/// Median of a non-empty list (mean of the middle pair for even lengths).
pub fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// The IPOPT options [`solver`] and [`strict_solver`] share: silent, 3000 iterations at most,
/// and the initial point pushed 0.1 (instead of 0.01) into the bounds. From the zero seed the
/// cone coefficients and the durations start on their lower bounds; the larger push gives them
/// room for the first Newton steps (fewer iterations on every type, measured). The KKT systems
/// go to `dcm-kkt` (the default [`dcm_nlp::LinearSolver::Automatic`]). Measured over the whole
/// benchmark and kept out: `mu_strategy adaptive` (quality-function, probing or LOQO oracle),
/// `mu_init` 0.01/0.05, `nlp_scaling_method none`, `bound_mult_init_method mu-based`,
/// `alpha_for_y` full/min-dual-infeas, `max_soc 0`, bound pushes of 0.01 and
/// `perturb_dec_fact 0.6`: none lowered the median iterations on most types, several cost
/// success on Cnt&Cnt.
///
/// With the exact Hessian, `min_refinement_steps 0`: IPOPT still measures every search
/// direction's residual and refines while it is above `residual_ratio_max` (1e-10), but no
/// longer refines once unconditionally. That step cost a solve and a residual per direction
/// and saved none: the same medians of iterations and successes, 5-9% less time on every
/// type. The limited-memory solves keep it: without it their successes fell on four types
/// (e.g. Cnt2Sw 11 to 6 of 15, Cnt&Sw2Cnt 4 to 2).
///
/// With the exact Hessian, also `barrier_tol_factor` 200 (instead of 10) and
/// `mu_linear_decrease_factor` 0.1 (instead of 0.2): IPOPT lowers the barrier parameter once
/// a barrier problem is solved to 200 mu instead of 10 mu, and then by ten instead of five.
/// The Newton steps of one barrier problem had mostly polished a point that the next, smaller
/// mu moves anyway. Chosen on a grid (`barrier_tol_factor` 100-100000, factor 0.05-0.4,
/// `mu_init` 0.1/0.2, `mu_superlinear_decrease_power` 1.5/1.7) and checked on 45 tasks the
/// grid did not see (`RUNS=15..60` of the `benchmark_runs` example): median iterations
/// 36 / 37 / 31 / 32 / 26 / 41 -> 26 / 34 / 25 / 26 / 18 / 33 per type, all converged and
/// verified. The limited-memory solves keep IPOPT's values: with these their successes went
/// up on two types and down on one (Cnt&Sw2Cnt 5 to 3 of 15).
///
/// Measured on top of these and kept out: IPOPT's inertia-free curvature test
/// (`neg_curv_test_tol` 1e-11). It takes 20-50% of the factorizations away, as IPOPT no
/// longer refactorizes for every wrong inertia, but adds solves, and on the two types that
/// end in a landing it adds iterations (Sw2Cnt 21 -> 24): instructions per solve (callgrind,
/// the 15 Table I tasks) -21 / -9 / +18 / -8 / +4 / -7% per type, wall times as mixed.
/// Nor the adaptive barrier update: on `RUNS=0..60`, median iterations 26.5 / 28.5 / 21 / 24 /
/// 17 / 30 per type became 27 / 30.5 / 23 / 26.5 / 21 / 37.5 with Mehrotra's probing oracle
/// (two runs failed), 32 / 33 / 27 / 31 / 26 / 42 with LOQO's and 30.5 / 30 / 28 / 24.5 / 19 /
/// 35.5 with the quality function. Nor another step for the constraint multipliers
/// (`alpha_for_y`): `min` (the smaller of the primal step and the bound multipliers') saved
/// iterations on some types and cost them on others from one task set to the next (table tasks
/// 26 / 27 / 21 / 23 / 17 / 27 -> 28 / 27 / 19 / 23 / 16 / 28; `RUNS=60..120` 25 / 28 / 22.5 /
/// 24.5 / 18 / 30 -> 24 / 26 / 21 / 26 / 17 / 30.5), and `full`, `max`, `bound-mult`,
/// `min-dual-infeas`, `safer-min-dual-infeas` and `dual-and-full` took more on most types
/// (`full` over four times as many on Cnt&Cnt). Nor other starting bound multipliers: IPOPT's
/// `mu-based` ones saved iterations on Cnt2Sw (28.5 -> 25) and took Cnt&Cnt from 24 to 32.5; a
/// `bound_mult_init_val` of 0.1 (instead of 1) raised the total iterations on five types, one
/// of 10 the medians on all six.
///
/// With the exact Hessian, also `constr_mult_init_max` 0: the constraint multipliers start
/// at zero instead of at IPOPT's least-squares estimate, which costs a factorization of an
/// augmented system of its own. From the zero seed that estimate did not help the first
/// steps: on the 105 tasks of `RUNS=15..120`, instructions (callgrind) -0.4 / -5.5 / -11.8 /
/// -5.0 / -8.6 / +3.7% per type, median iterations 25 / 29 / 22 / 24 / 18 / 33 -> 25 / 28 /
/// 22 / 25 / 18 / 30, all converged and verified; on the table's 15 tasks -13 / -11 / -12 /
/// +37 / -14 / -5% and 30 / 31 / 21 / 20 / 17 / 29 -> 26 / 27 / 21 / 23 / 17 / 27 (Cnt&Cnt's
/// parallelogram tasks take longer there, not on the others). The planner's segments
/// (`bench bilevel`) explored the same graphs and planned the same segments; the median sums
/// of their IPOPT times, 0.007 / 0.060 / 0.123 / 0.182 / 0.280 s per group -> 0.008 / 0.066 /
/// 0.102 / 0.150 / 0.240 s. The limited-memory solves keep the estimate, as they keep the
/// options above.
///
/// With the exact Hessian, also `fast_step_computation`: IPOPT takes the search direction as
/// the factorization gives it, without computing its residual (the check that would have
/// refined it, or raised the pivot tolerance, and that `min_refinement_steps 0` already left
/// idle on these systems). On the 105 tasks of `RUNS=15..120`: the same median iterations
/// per type, sums within 1% (3056 / 3225 / 3002 / 3436 / 2028 / 3575 -> 3033 / 3219 / 2994 /
/// 3456 / 2022 / 3568), all converged and verified, median times 7-10% lower on every type.
/// The limited-memory solves keep the check, as they keep the refinement.
fn shared_options(hessian: HessianMode) -> IpoptOptions {
    let options = IpoptOptions::default()
        .hessian(hessian)
        .max_iterations(3000)
        .number("bound_push", 0.1)
        .number("bound_frac", 0.1);
    match hessian {
        HessianMode::Exact => options
            .integer("min_refinement_steps", 0)
            .number("barrier_tol_factor", 200.0)
            .number("mu_linear_decrease_factor", 0.1)
            .number("constr_mult_init_max", 0.0)
            .string("fast_step_computation", "yes"),
        HessianMode::LimitedMemory => options,
    }
}

/// The solver of the Table I runs: `shared_options`, and with the exact Hessian
/// `obj_scaling_factor` 10. The weighted cost of a benchmark task (1 kg objects) is of order
/// 1 and its gradient far below IPOPT's scaling threshold (100), so the barrier terms
/// outweighed it in the first iterations. The factor scales only what IPOPT sees: the scaled
/// dual infeasibility it must bring under `tol` is ten times the true one, a tighter test,
/// not a looser one. Against `shared_options` alone on three disjoint task sets (`RUNS=0..15`,
/// `15..60`, `60..120`), median iterations fell on 15 of the 18 type-set pairs (on
/// `60..120`: 28 / 32 / 27 / 26 / 19 / 36 -> 25 / 29 / 22 / 22 / 18 / 32), stayed on two and
/// rose by one on one, every run converged and verified. Factors of 3 and 100 did worse.
pub fn solver(hessian: HessianMode) -> IpoptSolver {
    IpoptSolver::new(match hessian {
        HessianMode::Exact => shared_options(hessian).number("obj_scaling_factor", 10.0),
        HessianMode::LimitedMemory => shared_options(hessian),
    })
}

/// `shared_options` with IPOPT's bound relaxation off and its accepted constraint violation
/// tightened from 1e-4 to 1e-9: for solves whose plans the independent verifier must accept
/// to 1e-6 (the planner's segments and the whole-path baseline), which the default relaxation
/// (1e-8 relative on the cone coefficients' bounds) misses on the 10 kg box's ~100 N forces.
/// Without [`solver`]'s objective scaling: the segments' costs, with forces ten times those
/// of the benchmark, are far from order 1 already, and scaling them by 10 made the planner of
/// Table II replan more (group v: 558 -> 603 graph nodes explored) and one planner test's
/// segment end infeasible.
pub fn strict_solver(hessian: HessianMode) -> IpoptSolver {
    IpoptSolver::new(
        shared_options(hessian)
            .number("constr_viol_tol", 1e-9)
            .number("bound_relax_factor", 0.0),
    )
}

/// What IPOPT's second-order derivative checker reported on a problem.
#[derive(Debug, Clone, PartialEq)]
pub struct DerivativeCheck {
    /// The checker ran on the second derivatives.
    pub ran: bool,
    /// No entry missed its forward difference by [`DERIVATIVE_TOLERANCE`] (see
    /// [`check_derivatives`]).
    pub passed: bool,
    /// The first 20 entries that did, as the checker logged them.
    pub flagged: Vec<String>,
}

/// Largest move of a variable from its initial value at the derivative checker's point.
const CHECK_POINT_RADIUS: f64 = 0.1;

/// The checker's forward-difference step, relative to `max(1, |x|)`.
const CHECK_STEP: f64 = 1e-7;

/// Largest accepted miss of an exact derivative against its forward difference: relative
/// above magnitude 1, absolute below.
pub const DERIVATIVE_TOLERANCE: f64 = 1e-4;

/// Runs IPOPT's second-order derivative checker on `nlp` at a generic point (every variable
/// moved from its initial value by up to `CHECK_POINT_RADIUS`, off its bounds, by
/// `check_point`) with steps of `CHECK_STEP`, without iterating, logging to `log`, and
/// reads its verdict from the log. The initial point is restored afterwards.
///
/// An entry fails when `|exact - difference| / max(|difference|, 1)` reaches
/// [`DERIVATIVE_TOLERANCE`]: IPOPT 3.11's measure, under which these checks were written.
/// IPOPT 3.14 divides by `max(|difference|, 1e-4)` instead, which makes the test relative
/// down to entries of 1e-4, below what a forward difference resolves: on the box, entries of
/// 1e-5..1e-2 missed by 1e-4..6e-4 relative, and by the step's truncation error (ten times
/// more at ten times the step) or rounding error (quantized to one unit in the last place of
/// the objective over the step). So the log's flagged entries are re-read with 3.11's measure.
pub fn check_derivatives(nlp: &mut Composite, log: &Path) -> Result<DerivativeCheck, HolmError> {
    let path = log.to_str().ok_or_else(|| HolmError::InvalidInput {
        what: "derivative checker log",
        reason: format!("{} is not UTF-8", log.display()),
    })?;
    let options = IpoptOptions::default()
        .max_iterations(0)
        .string("derivative_test", "second-order")
        .number("derivative_test_perturbation", CHECK_STEP)
        .number("derivative_test_tol", DERIVATIVE_TOLERANCE)
        .number("point_perturbation_radius", 0.0)
        .string("output_file", path)
        .integer("file_print_level", 5);
    let sets: Vec<(String, Vec<f64>)> = nlp
        .variables()
        .iter()
        .map(|(set, _)| (set.name().to_owned(), set.initial().to_vec()))
        .collect();
    let mut offset = 0;
    for (name, initial) in &sets {
        let set = nlp.variables().set(name).expect("listed above");
        let moved = check_point(initial, set.lower(), set.upper(), offset);
        offset += initial.len();
        nlp.variables_mut().set_initial(name, moved)?;
    }
    let solved = IpoptSolver::new(options).solve(nlp);
    for (name, initial) in sets {
        nlp.variables_mut().set_initial(&name, initial)?;
    }
    solved?;
    let text = std::fs::read_to_string(log).map_err(|e| HolmError::InvalidInput {
        what: "derivative checker log",
        reason: format!("{}: {e}", log.display()),
    })?;
    let failed: Vec<String> = text
        .lines()
        .filter(|line| flagged_miss(line).is_some_and(|miss| miss >= DERIVATIVE_TOLERANCE))
        .map(str::to_owned)
        .collect();
    Ok(DerivativeCheck {
        ran: text.contains("Starting derivative checker for second derivatives"),
        passed: failed.is_empty(),
        flagged: failed.into_iter().take(20).collect(),
    })
}

/// The miss `|exact - difference| / max(|difference|, 1)` of a line the checker flagged,
/// `* NAME = EXACT [v] ~ DIFFERENCE [ERROR]`; `None` for any other line.
fn flagged_miss(line: &str) -> Option<f64> {
    let (_, values) = line.strip_prefix('*')?.split_once('=')?;
    let (exact, difference) = values.split_once('~')?;
    let number = |text: &str| -> Option<f64> { text.split_whitespace().next()?.parse().ok() };
    let (exact, difference) = (number(exact)?, number(difference)?);
    Some((exact - difference).abs() / difference.abs().max(1.0))
}

/// The derivative checker's point for variables `first..` with `initial` values and bounds:
/// each moved by up to `CHECK_POINT_RADIUS` along a fixed pseudo-random sequence (so the
/// check is the same whichever IPOPT runs it), mirrored back inside a bound it would cross,
/// and at the middle of an interval too narrow for that.
///
/// IPOPT's own random point (`point_perturbation_radius`) depends on its version's generator.
fn check_point(initial: &[f64], lower: &[f64], upper: &[f64], first: usize) -> Vec<f64> {
    initial
        .iter()
        .zip(lower.iter().zip(upper))
        .enumerate()
        .map(|(k, (&x, (&lo, &hi)))| {
            let step = CHECK_POINT_RADIUS * unit_sample((first + k) as u64);
            let moved = x + step;
            let moved = if moved <= lo {
                lo + step.abs()
            } else if moved >= hi {
                hi - step.abs()
            } else {
                moved
            };
            if moved > lo && moved < hi {
                moved
            } else {
                0.5 * (lo + hi)
            }
        })
        .collect()
}

/// A fixed pseudo-random number in `[-1, 1)` for index `k` (SplitMix64's mix of `k`).
fn unit_sample(k: u64) -> f64 {
    let mut z = k.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0
}

/// Per-run measurement.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Converged and verified.
    pub success: bool,
    /// Wall time of the solver call.
    pub time: Duration,
    /// IPOPT iterations.
    pub iterations: usize,
    /// Why it failed, if it did.
    pub failure: Option<String>,
}

/// Solves `task` on a built primitive and verifies it.
pub fn run_once(
    holm: &mut HolmPrimitive,
    task: &Task,
    solver: &IpoptSolver,
) -> Result<RunResult, HolmError> {
    holm.set_task(task)?;
    let outcome = holm.solve(solver)?;
    let object = RigidObject::new(task.object.clone())?;
    let active = holm.primitive().patterns().map(|p| p != HandPattern::Idle);
    let report = verify(&outcome.plan, &object, &task.partner, active);
    let failure = if !outcome.converged() {
        Some(format!(
            "IPOPT {:?}{}",
            outcome.status,
            outcome
                .worst_violation
                .map(|(n, v)| format!(" ({n} violated by {v:.2e})"))
                .unwrap_or_default()
        ))
    } else {
        report.check(&Tolerances::default()).err()
    };
    Ok(RunResult {
        success: failure.is_none(),
        time: outcome.wall_time,
        iterations: outcome.iterations,
        failure,
    })
}

/// Measures one primitive type over [`RUNS`] tasks with both Hessian modes.
/// With `with_lbfgs` false the limited-memory columns are NaN (for quick runs).
pub fn measure(
    primitive: Primitive,
    settings: Settings,
    with_lbfgs: bool,
) -> Result<(Row, Vec<String>), HolmError> {
    let first = task(&primitive, 0)?;
    let mut holm = HolmPrimitive::new(primitive, settings, &first)?;
    let variables = holm.free_variables();
    let mut failures = Vec::new();
    let mut columns = Vec::new();
    for mode in [HessianMode::Exact, HessianMode::LimitedMemory] {
        if mode == HessianMode::LimitedMemory && !with_lbfgs {
            columns.push((f64::NAN, f64::NAN, f64::NAN));
            continue;
        }
        let solver = solver(mode);
        let (mut times, mut iters, mut ok) = (Vec::new(), Vec::new(), 0);
        for run in 0..RUNS {
            let t = task(&primitive, run)?;
            let result = run_once(&mut holm, &t, &solver)?;
            times.push(result.time.as_secs_f64() * 1e3);
            iters.push(result.iterations as f64);
            if result.success {
                ok += 1;
            } else if let Some(why) = result.failure {
                failures.push(format!("{} {mode:?} run {run}: {why}", primitive.name()));
            }
        }
        columns.push((
            median(&mut times),
            median(&mut iters),
            ok as f64 / RUNS as f64,
        ));
    }
    Ok((
        Row {
            primitive: primitive.name().to_owned(),
            variables,
            runs: RUNS,
            success_rate: columns[0].2,
            exact_ms: columns[0].0,
            exact_iters: columns[0].1,
            lbfgs_ms: columns[1].0,
            lbfgs_iters: columns[1].1,
            lbfgs_success_rate: columns[1].2,
        },
        failures,
    ))
}

/// The benchmark's primitive for each type (single kinds with the left hand, bimanual kinds
/// with the right hand changing contact).
pub fn benchmark_primitive(kind: PrimitiveKind) -> Primitive {
    let hand = if kind.is_bimanual() {
        Hand::Right
    } else {
        Hand::Left
    };
    Primitive::new(kind, hand)
}

#[cfg(test)]
mod tests {
    use dcm_nlp::compose::{
        BlockValues, CompositeBuilder, ConstraintSet, JacobianBlock, VarSlices, VariableSet,
    };
    use dcm_nlp::{EvalError, SparsityPattern};

    use super::*;

    /// `g = 2 x0 + x1`, written by hand with the Jacobian entry of `x0` scaled by `error`.
    struct Linear {
        error: f64,
    }

    impl ConstraintSet for Linear {
        fn name(&self) -> &str {
            "linear"
        }
        fn rows(&self) -> usize {
            1
        }
        fn variables(&self) -> Vec<String> {
            vec!["x".into()]
        }
        fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
            lower.fill(-10.0);
            upper.fill(10.0);
        }
        fn values(&self, x: &VarSlices<'_>, g: &mut [f64]) -> Result<(), EvalError> {
            let x = x.set(0);
            g[0] = 2.0 * x[0] + x[1];
            Ok(())
        }
        fn jacobian_blocks(&self) -> Vec<JacobianBlock> {
            let pattern: SparsityPattern = [(0, 0), (0, 1)].into_iter().collect();
            vec![JacobianBlock { var: 0, pattern }]
        }
        fn jacobian_values(
            &self,
            _x: &VarSlices<'_>,
            out: &mut BlockValues<'_>,
        ) -> Result<(), EvalError> {
            out.block(0).copy_from_slice(&[2.0 * self.error, 1.0]);
            Ok(())
        }
    }

    fn linear_problem(error: f64) -> Composite {
        let mut builder = CompositeBuilder::new();
        let x = VariableSet::new("x", 2)
            .with_initial(vec![0.5, -0.5])
            .unwrap();
        builder.add_variables(x).unwrap();
        builder.add_constraint(Linear { error });
        builder.build().unwrap()
    }

    #[test]
    fn the_derivative_check_fails_a_wrong_jacobian_entry_and_passes_the_right_one() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("ipopt.log");
        let mut problem = linear_problem(1.0);
        let right = check_derivatives(&mut problem, &log).unwrap();
        assert!(right.ran && right.passed, "{:?}", right.flagged);
        let initial = problem.variables().set("x").unwrap().initial();
        assert_eq!(initial, [0.5, -0.5], "the initial point is restored");
        // 1% off on an entry of magnitude 2: a miss of 1e-2, far above the tolerance.
        let wrong = check_derivatives(&mut linear_problem(1.01), &log).unwrap();
        assert!(wrong.ran && !wrong.passed);
        assert_eq!(wrong.flagged.len(), 1, "{:?}", wrong.flagged);
        assert!(wrong.flagged[0].contains("jac_g"), "{:?}", wrong.flagged);
    }

    #[test]
    fn a_flagged_line_misses_by_its_error_relative_above_one_and_absolute_below() {
        // Lines as IPOPT 3.14's checker writes them.
        let small = "* grad_f[        117] = -5.0827709656350861e-05    ~ -5.0803805606847163e-05  [ 2.390e-04]";
        let miss = flagged_miss(small).unwrap();
        assert!((miss - 2.3904e-8).abs() < 1e-11, "{miss}");
        let large = "*    73-th constr_hess[  119,  119] =  2.5e+00 v  ~  2.0e+00  [ 2.500e-01]";
        assert_eq!(flagged_miss(large), Some(0.25));
        let jacobian = "* jac_g [   77,  119] = 3.0e+00 v  ~ 3.0003e+00  [ 1.000e-04]";
        assert!(flagged_miss(jacobian).unwrap() >= DERIVATIVE_TOLERANCE * 0.99);
        assert_eq!(flagged_miss("  grad_f[  1] = 1.0 ~ 1.0"), None);
        assert_eq!(flagged_miss("Starting derivative checker."), None);
    }

    #[test]
    fn the_check_point_moves_every_variable_and_keeps_it_inside_its_bounds() {
        let initial = [0.0, 0.0, 1.0, 5.0, 2.0];
        let lower = [0.0, f64::NEG_INFINITY, 1.0, 0.0, 2.0];
        let upper = [10.0, f64::INFINITY, 1.05, 5.0, 2.0 + 1e-9];
        let moved = check_point(&initial, &lower, &upper, 3);
        for (k, &x) in moved.iter().enumerate() {
            assert!(x > lower[k] && x < upper[k], "{k}: {x}");
            assert!((x - initial[k]).abs() <= CHECK_POINT_RADIUS, "{k}: {x}");
            assert!(x != initial[k], "{k} did not move");
        }
        assert_eq!(moved, check_point(&initial, &lower, &upper, 3));
    }
}

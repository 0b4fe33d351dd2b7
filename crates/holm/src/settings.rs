//! The inner level's production settings: the IPOPT options every HOLM solve starts from, the
//! strict solver the planner's segments and the whole-path baseline use, and how each hand of a
//! primitive starts. The Table I benchmark ([`crate::benchmark`]) builds on these; the planner
//! uses them as they are. How each option was chosen, with the measurements, is in the
//! project's `docs/tuning.md`.

use std::f64::consts::PI;

use dcm_model::{PolarContact, RigidObject};
use dcm_nlp::{HessianMode, IpoptOptions, IpoptSolver};

use crate::primitive::{Hand, HandPattern, Primitive};
use crate::task::HandStart;

/// The IPOPT options every HOLM solve shares.
///
/// Both Hessian modes: silent, at most 3000 iterations, and the initial point pushed 0.1 into
/// its bounds (`bound_push`, `bound_frac`; IPOPT's default is 0.01): from the zero seed the
/// cone coefficients and the phase durations start on their lower bounds, and the larger push
/// leaves them room for the first Newton steps. The KKT systems go to `dcm-kkt` (the default
/// [`dcm_nlp::LinearSolver::Automatic`]).
///
/// With the exact Hessian also:
/// - `min_refinement_steps` 0: a search direction is refined only while its residual is above
///   `residual_ratio_max`, never unconditionally once;
/// - `fast_step_computation` yes: the direction is taken as the factorization gives it, without
///   computing its residual;
/// - `barrier_tol_factor` 200 and `mu_linear_decrease_factor` 0.1: the barrier parameter mu is
///   lowered once a barrier problem is solved to 200 mu (not 10 mu), and then by a factor of ten
///   (not five);
/// - `constr_mult_init_max` 0: the constraint multipliers start at zero instead of at IPOPT's
///   least-squares estimate (which costs a factorization of its own).
///
/// The limited-memory solves keep IPOPT's defaults for all four: without the refinement and
/// the residual check their success rate falls.
pub fn shared_options(hessian: HessianMode) -> IpoptOptions {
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

/// [`shared_options`] with IPOPT's bound relaxation off (`bound_relax_factor` 0) and its
/// accepted constraint violation tightened from 1e-4 to 1e-9 (`constr_viol_tol`): for solves
/// whose plans the independent verifier ([`crate::verify()`]) must accept to 1e-6, the
/// planner's segments and the whole-path baseline. IPOPT's default relaxation (1e-8 relative on
/// the cone coefficients' bounds) lets a converged plan with the 10 kg box's ~100 N forces miss
/// the friction cones by more than that. No objective scaling: the segments' costs, with forces
/// of that size, are far from order 1 already.
pub fn strict_solver(hessian: HessianMode) -> IpoptSolver {
    IpoptSolver::new(
        shared_options(hessian)
            .number("constr_viol_tol", 1e-9)
            .number("bound_relax_factor", 0.0),
    )
}

/// How each hand of `primitive` starts: a hand that starts in contact at a free location (the
/// solve chooses it), a hand that starts swinging 0.1 m outside the surface on its own side (the
/// left at polar angle beta = pi, the right at beta = 0), an idle hand unused.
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

//! [`plan_path`]: the outer level's entry for the bilevel planner. It puts start and goal on the
//! orientation grid (each at its nearest grid orientation: the inner level leaves from and lands
//! on the exact angles), builds the [`DyadicProblem`] over a window around them, runs A* and
//! returns the discrete path with the contact geometry the inner level seeds from.

use dcm_model::{PartnerModel, RigidObject, rotate};
use serde::{Deserialize, Serialize};

use super::problem::{DyadicGoal, DyadicProblem};
use super::rules::DyadicParams;
use super::state::{DyadicState, Transition};
use crate::astar::astar;
use crate::error::PlanError;

/// What to plan: start orientation and contacts, goal orientation and optionally goal contacts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DyadicTask {
    /// Start orientation (rad), any finite angle: the search starts at the nearest grid
    /// orientation.
    pub start_phi: f64,
    /// Start contact indices `[left, right]`.
    pub start_contacts: [usize; 2],
    /// Goal orientation (rad), any finite angle: the search aims at the nearest grid
    /// orientation.
    pub goal_phi: f64,
    /// Goal contact indices `[left, right]`, or `None` for any.
    pub goal_contacts: Option<[usize; 2]>,
}

/// One hand's contact at a step of the path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepContact {
    /// Index into the contact set.
    pub index: usize,
    /// Polar angle in the object frame (rad).
    pub beta: f64,
    /// Contact point in the plane, world `(y, z)` (m), with the object at the nominal centre.
    pub point: [f64; 2],
}

/// One state of the path and how it was reached.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanStep {
    /// The discrete state.
    pub state: DyadicState,
    /// Object orientation (rad).
    pub phi: f64,
    /// The left hand's contact.
    pub left: StepContact,
    /// The right hand's contact.
    pub right: StepContact,
    /// The transition into this state; `None` for the start.
    pub transition: Option<Transition>,
}

/// The optimal discrete path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DyadicPlan {
    /// States from start to goal.
    pub steps: Vec<PlanStep>,
    /// Total Cartesian movement length (m).
    pub cost: f64,
    /// Nodes A* expanded.
    pub explored: usize,
    /// Distinct states A* generated.
    pub generated: usize,
}

impl DyadicPlan {
    /// Number of transitions of `kind` along the path.
    pub fn count(&self, kind: Transition) -> usize {
        self.steps
            .iter()
            .filter(|s| s.transition == Some(kind))
            .count()
    }
}

/// The index of the grid orientation of `step` nearest `phi` (any finite angle).
pub fn nearest_grid_index(what: &'static str, phi: f64, step: f64) -> Result<i32, PlanError> {
    let index = (phi / step).round();
    if !phi.is_finite() || index.abs() > f64::from(i32::MAX / 2) {
        return Err(PlanError::BadOrientation {
            what,
            value_deg: phi.to_degrees(),
        });
    }
    Ok(index as i32)
}

fn contact_index(index: usize, count: usize) -> Result<u16, PlanError> {
    if index < count {
        Ok(index as u16)
    } else {
        Err(PlanError::ContactIndex { index, count })
    }
}

/// Builds the problem for `task` (window: start to goal plus the margin on either side).
pub fn build_problem(
    object: &RigidObject,
    partner: &PartnerModel,
    params: &DyadicParams,
    task: &DyadicTask,
) -> Result<(DyadicProblem, DyadicState), PlanError> {
    params.validate()?;
    let step = params.phi_step;
    let start_index = nearest_grid_index("start orientation", task.start_phi, step)?;
    let goal_index = nearest_grid_index("goal orientation", task.goal_phi, step)?;
    // The margin's whole steps (1e-9 absorbs the rounding of a margin given in degrees).
    let margin = (params.phi_margin / step + 1e-9).floor() as i32;
    let window = [
        start_index.min(goal_index) - margin,
        start_index.max(goal_index) + margin,
    ];
    let count = params.contacts_per_hand;
    let goal_contacts = match task.goal_contacts {
        Some([l, r]) => Some((contact_index(l, count)?, contact_index(r, count)?)),
        None => None,
    };
    let start = DyadicState::new(
        start_index,
        contact_index(task.start_contacts[0], count)?,
        contact_index(task.start_contacts[1], count)?,
    );
    let goal = DyadicGoal {
        phi_index: goal_index,
        contacts: goal_contacts,
        phi: task.goal_phi,
    };
    let problem = DyadicProblem::new(object, partner, params.clone(), window, goal)?;
    Ok((problem, start))
}

/// The optimal discrete path for `task` (paper eq. 9a-9d with A*), or why there is none.
pub fn plan_path(
    object: &RigidObject,
    partner: &PartnerModel,
    params: &DyadicParams,
    task: &DyadicTask,
) -> Result<DyadicPlan, PlanError> {
    plan_path_avoiding(object, partner, params, task, &[])
}

/// [`plan_path`] on the graph without the transitions `forbidden` (`(from, to)` pairs): the
/// bilevel loop's re-search after the inner level found those transitions infeasible.
pub fn plan_path_avoiding(
    object: &RigidObject,
    partner: &PartnerModel,
    params: &DyadicParams,
    task: &DyadicTask,
    forbidden: &[(DyadicState, DyadicState)],
) -> Result<DyadicPlan, PlanError> {
    let (mut problem, start) = build_problem(object, partner, params, task)?;
    for (from, to) in forbidden {
        problem.forbid(*from, *to);
    }
    problem
        .check_state(&start)
        .map_err(PlanError::StartInfeasible)?;
    let solution = astar(&problem, start)?;
    let steps = solution
        .path
        .iter()
        .enumerate()
        .map(|(k, state)| {
            let transition = (k > 0)
                .then(|| Transition::between(&solution.path[k - 1], state))
                .flatten();
            describe_step(&problem, state, transition)
        })
        .collect();
    Ok(DyadicPlan {
        steps,
        cost: solution.cost,
        explored: solution.explored,
        generated: solution.generated,
    })
}

fn describe_step(
    problem: &DyadicProblem,
    state: &DyadicState,
    transition: Option<Transition>,
) -> PlanStep {
    let phi = problem.phi(state.phi_index);
    let centre = problem.params().centre;
    let contact = |index: u16| {
        let index = usize::from(index);
        let (beta, local) = problem
            .contacts()
            .get(index)
            .map_or((0.0, nalgebra::Vector2::zeros()), |c| (c.beta, c.point));
        let lever = rotate(phi, local);
        StepContact {
            index,
            beta,
            point: [centre[0] + lever.x, centre[1] + lever.y],
        }
    };
    PlanStep {
        state: *state,
        phi,
        left: contact(state.left),
        right: contact(state.right),
        transition,
    }
}

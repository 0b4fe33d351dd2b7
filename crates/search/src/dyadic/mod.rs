//! The dyadic outer level (paper Sec. V-A, VIII): A* over `(phi, c_left, c_right)`.
//!
//! - [`state`]: the node and the transition kinds;
//! - [`contacts`]: the discrete contact locations on the object's outline;
//! - [`balance`]: the quasi-static force-closure check behind rules 3) and 4);
//! - [`rules`]: the feasibility rules and their parameters;
//! - [`problem`]: the [`crate::SearchProblem`] (successor operator, costs, heuristic);
//! - [`plan`]: [`plan_path`], the discrete path with contact geometry per step.

pub mod balance;
pub mod contacts;
pub mod plan;
pub mod problem;
pub mod rules;
pub mod state;

pub use contacts::{Contact, ContactSet};
pub use plan::{
    DyadicPlan, DyadicTask, PlanStep, StepContact, build_problem, nearest_grid_index, plan_path,
    plan_path_avoiding,
};
pub use problem::{DyadicGoal, DyadicProblem};
pub use rules::{DyadicParams, HandLimits, PlaneBox, Violation};
pub use state::{DyadicState, Transition};

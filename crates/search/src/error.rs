//! Errors of the generic search and of the dyadic planner.

use crate::dyadic::Violation;

/// Why a search could not return a path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SearchError {
    /// The goal set is not reachable from the start.
    #[error("no path to a goal state: the reachable graph ({explored} nodes) was exhausted")]
    NoPath { explored: usize },
    /// The search stopped at its expansion budget before reaching a goal.
    #[error("expansion limit of {limit} nodes reached before a goal")]
    ExpansionLimit { limit: usize },
    /// A successor's transition cost was negative or not finite (eq. 7 needs `c^pq >= 0`).
    #[error("transition cost must be finite and non-negative, got {cost}")]
    BadTransitionCost { cost: f64 },
    /// The heuristic returned a negative or non-finite value.
    #[error("heuristic must be finite and non-negative, got {value}")]
    BadHeuristic { value: f64 },
}

/// Why the dyadic planner could not build its problem or find a path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A parameter outside its admissible range.
    #[error("parameter {name} must be {expected}, got {value}")]
    BadParameter {
        name: &'static str,
        expected: &'static str,
        value: f64,
    },
    /// A start or goal orientation that is not a finite angle within the grid's range.
    #[error("{what} = {value_deg} deg is not a finite orientation the grid can index")]
    BadOrientation { what: &'static str, value_deg: f64 },
    /// A contact index beyond the contact set.
    #[error("contact index {index} out of range: the outline has {count} contacts per hand")]
    ContactIndex { index: usize, count: usize },
    /// The start state breaks a feasibility rule.
    #[error("the start state is infeasible: {0}")]
    StartInfeasible(Violation),
    /// The object model could not be evaluated.
    #[error(transparent)]
    Model(#[from] dcm_model::ModelError),
    /// The search itself failed.
    #[error(transparent)]
    Search(#[from] SearchError),
}

//! Errors of the bilevel loop.

use thiserror::Error;

/// Why the planner could not produce (or continue) a plan.
#[derive(Debug, Error)]
pub enum PlannerError {
    /// The outer level found no path or rejected the task.
    #[error("outer level: {0}")]
    Search(#[from] dcm_search::PlanError),
    /// The inner level rejected a segment's task (a solver failure is not an error: it
    /// produces a fallback segment).
    #[error("inner level: {0}")]
    Holm(#[from] dcm_holm::HolmError),
    /// The object model rejected a description or a plan.
    #[error("model: {0}")]
    Model(#[from] dcm_model::ModelError),
    /// A parameter change on a built primitive was rejected.
    #[error("problem structure: {0}")]
    Compose(#[from] dcm_nlp::compose::ComposeError),
    /// The discrete path contains a transition no HOLM primitive realizes.
    #[error("step {step}: {reason}")]
    Unsupported { step: usize, reason: String },
    /// The state the stream reached maps to no discrete node the outer level can start from.
    #[error("no discrete start: {reason}")]
    NoDiscreteStart { reason: String },
    /// Bad input to a planner function.
    #[error("invalid {what}: {reason}")]
    InvalidInput { what: &'static str, reason: String },
}

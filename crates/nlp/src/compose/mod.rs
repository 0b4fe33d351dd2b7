//! Composition of NLPs from named variable sets, constraint sets and cost terms (the style of
//! TOWR/ifopt), with the exact Hessian of the Lagrangian.
//!
//! Each part fills its own blocks; [`Composite`] stacks the blocks' patterns once at
//! [`CompositeBuilder::build`], merges duplicate entries, and afterwards only fills values.
//! Nonlinear families are written once as a generic [`LocalFunction`] of a few variables (one
//! knot, one interval) and differentiated locally with num-dual ([`StageConstraints`],
//! [`StageCost`]), or by hand where the duals cost far more than the derivatives; linear sets
//! are written by hand and report no Hessian. Parameters live inside the parts and are
//! changed through typed handles between solves, never by rebuilding.

mod composite;
mod constraint;
mod cost;
mod error;
mod local;
mod stage;
mod variables;
mod view;

pub use composite::{Composite, CompositeBuilder, ConstraintHandle, CostHandle, VariableValuesMut};
pub use constraint::{ConstraintSet, HessianBlock, JacobianBlock};
pub use cost::CostTerm;
pub use error::ComposeError;
pub use local::{
    LocalFunction, dual_jacobian, hand_derivative_error, hessian_seeds, local_hessian,
    local_jacobian, local_value, local_weighted_hessian, local_weighted_hessian_columns,
};
pub use stage::{StageConstraints, StageCost, StageMap};
pub use variables::{VariableRegistry, VariableSet};
pub use view::{BlockValues, VarSlices};

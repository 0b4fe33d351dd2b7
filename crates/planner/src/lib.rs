//! The bilevel loop of the paper (eq. 9, Fig. 5, Sec. V): the outer level's discrete path
//! ([`dcm_search::plan_path`]) is cut into segments, each mapped to a HOLM primitive
//! ([`segment`]), and the segments are solved in order by the inner level ([`stream`]). Each
//! segment starts from the state the previous one actually reached, and the results come out
//! one by one (receding horizon: execution can start with the first). IPOPT starts from a
//! quintic interpolation of the discrete transition ([`fallback`]). The module
//! [`concat`](mod@concat) joins the segment plans into one plan without jumps.
//!
//! When the inner level finds a transition infeasible or ends a segment at another discrete
//! contact than planned, the outer level searches again from the node reached and the new
//! segments replace the rest (the sliding window of Sec. V); only when no other path exists is
//! a segment replaced by its interpolation, marked as such. [`SegmentStream::replan`] starts a
//! new search with a new goal and partner from the end of the segments handed out. The outer
//! level is given the inner level's partner model ([`outer_params`]), so that the regrasps it
//! plans are ones the inner level can hold.

pub mod baseline;
pub mod concat;
pub mod error;
pub mod fallback;
pub mod library;
pub mod segment;
pub mod stream;

pub use concat::{Continuity, boundary_jumps, concatenate};
pub use error::PlannerError;
pub use fallback::{fallback_plan, quintic};
pub use library::{PrimitiveLibrary, loop_primitives};
pub use segment::{HandState, Segment, nearest_branch, segments, segments_with_runs};
pub use stream::{
    PlannerConfig, SegmentResult, SegmentStatus, SegmentStream, outer_params, plan, plan_with,
    segment_solver,
};

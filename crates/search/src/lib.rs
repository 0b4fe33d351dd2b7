//! The outer level of the bilevel optimization (paper eqs. 7, 9a-9d, Sec. V-A): a discrete search
//! for the *structure of the motion* of dyadic collaborative manipulation.
//!
//! - [`astar`](mod@astar): generic A* over implicit graphs (a [`SearchProblem`] supplies
//!   successors with transition costs, a heuristic and a goal test), deterministic, counting
//!   explored nodes.
//! - [`dijkstra`](mod@dijkstra): an exhaustive single-source sweep, the independent oracle the
//!   tests compare A* against.
//! - [`dyadic`]: the DcM state `(phi, c_left, c_right)`, the paper's feasibility rules 1)-5) and
//!   transition rules a), b), the Cartesian movement cost, the admissible heuristic and
//!   [`plan_path`], the entry the bilevel planner calls.
//!
//! The crate knows nothing of files, LCM, MuJoCo or the robot model: the hands' reachable boxes
//! come in as a plain parameter ([`HandLimits`]).

pub mod astar;
pub mod box_task;
pub mod dijkstra;
pub mod dyadic;
pub mod error;
pub mod frontier;

pub use astar::{SearchProblem, Solution, astar, astar_limited};
pub use dijkstra::{Distances, dijkstra};
pub use dyadic::{
    ContactSet, DyadicGoal, DyadicParams, DyadicPlan, DyadicProblem, DyadicState, DyadicTask,
    HandLimits, PlanStep, PlaneBox, StepContact, Transition, Violation, build_problem,
    nearest_grid_index, plan_path, plan_path_avoiding,
};
pub use error::{PlanError, SearchError};

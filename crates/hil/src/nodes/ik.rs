//! The IK process: answers every `ROBOT_STATE` with the `ROBOT_COMMAND` of the same tick. While
//! no plan has taken over it holds the posture the robot had when it was first heard. Once the
//! newest `DCM_PLAN` whose take-over time has come is active, each hand tracks the plan's palm
//! target at the tick's plan time: the planned contact, fixed in the object's frame, mapped
//! through the *measured* object pose of the latest `OBJECT_STATE` ([`PlanTargets::at_pose`]),
//! solved by the whole-body IK one velocity-limited step from the last command
//! ([`WholeBodyIk::track`]). A plan's segments join as they arrive; past its last knot the last
//! targets hold.
//!
//! Not yet: the planned contact forces fed forward through the hand Jacobians and the correction
//! from the object's pose error (the command's `torque_ff` is zero), so a hand in contact pushes
//! only through the joint impedance's position error.

use std::cell::RefCell;
use std::collections::{BTreeMap, VecDeque};
use std::rc::Rc;
use std::time::Duration;

use dcm_model::{EndEffector, Knot, ObjectDescription, Phase, Plan, PolarContact, Pose};
use dcm_msgs::{
    DCM_PLAN, DcmPlan, DcmPlanKnot, OBJECT_STATE, ROBOT_COMMAND, ROBOT_STATE, RobotCommand,
    RobotState, Transport, TransportError,
};
use dcm_robot::{ContactGeometry, PlanTargets, RobotError, WholeBodyIk};
use serde::Serialize;

use super::{Heartbeat, Turn, latest};

/// What the node did, printed when it stops.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct IkCounts {
    pub ticks: u64,
    /// Ticks that tracked a plan (the rest held the posture).
    pub tracking: u64,
    /// Tracking ticks whose targets were out of reach or drove a joint to its limit.
    pub out_of_reach: u64,
    pub segments: u64,
    pub rejected: u64,
    pub stop_reason: String,
}

/// Why the node stopped without a `HIL_STOP`.
#[derive(Debug, thiserror::Error)]
pub enum IkNodeError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error(transparent)]
    Robot(#[from] RobotError),
    #[error("ROBOT_STATE names no joint {0}, which the IK drives")]
    UnknownJoint(String),
    #[error("no message for {0:?} (is the simulator running?)")]
    Idle(Duration),
}

/// The knots of one plan received so far, in plan time.
struct PlanParts {
    takeover_utime: i64,
    knots: Vec<Knot>,
}

/// Runs the IK for `object` (the plans' object) on `lcm` until `HIL_STOP`; gives up after
/// `idle` without any message.
pub fn run(
    lcm: &mut Transport,
    ik: &WholeBodyIk,
    object: &ObjectDescription,
    idle: Duration,
) -> Result<IkCounts, IkNodeError> {
    let states: Rc<RefCell<VecDeque<RobotState>>> = Rc::default();
    let sink = Rc::clone(&states);
    lcm.subscribe(ROBOT_STATE, move |m: RobotState| {
        sink.borrow_mut().push_back(m)
    })?;
    let segments: Rc<RefCell<Vec<DcmPlan>>> = Rc::default();
    let sink = Rc::clone(&segments);
    lcm.subscribe(DCM_PLAN, move |m: DcmPlan| sink.borrow_mut().push(m))?;
    let objects = latest(lcm, OBJECT_STATE)?;
    let mut heartbeat = Heartbeat::new(lcm, idle)?;
    let mut counts = IkCounts::default();
    let mut plans: BTreeMap<i64, PlanParts> = BTreeMap::new();
    let mut object_pose: Option<Pose<f64>> = None;
    // The IK's configuration last commanded, and where each of its joints is in ROBOT_STATE.
    let mut commanded: Option<Vec<f64>> = None;
    let mut columns: Option<Vec<usize>> = None;
    let mut last_utime: Option<i64> = None;
    loop {
        match heartbeat.turn(lcm, Duration::from_millis(10), &mut counts.rejected)? {
            Turn::Go => {}
            Turn::Stop(reason) => {
                counts.stop_reason = reason;
                return Ok(counts);
            }
            Turn::Idle => return Err(IkNodeError::Idle(idle)),
        }
        if let Some(o) = objects.borrow_mut().take() {
            object_pose = Some(Pose::new(o.x, o.z, o.phi));
        }
        for segment in segments.borrow_mut().drain(..) {
            counts.segments += 1;
            let parts = plans.entry(segment.plan_id).or_insert(PlanParts {
                takeover_utime: segment.takeover_utime,
                knots: Vec::new(),
            });
            // Segments share their boundary knot: keep it once.
            let shared = usize::from(!parts.knots.is_empty());
            parts
                .knots
                .extend(segment.knots.iter().skip(shared).map(knot));
        }
        let pending: Vec<RobotState> = states.borrow_mut().drain(..).collect();
        for state in pending {
            counts.ticks += 1;
            let columns = match &columns {
                Some(c) => c,
                None => columns.insert(joint_columns(ik, &state)?),
            };
            let measured: Vec<f64> = columns.iter().map(|&c| state.position[c]).collect();
            let previous = commanded.get_or_insert_with(|| measured.clone());
            let dt = last_utime.map_or(0.005, |u| ((state.utime - u) as f64 * 1e-6).max(1e-4));
            last_utime = Some(state.utime);
            let active = plans
                .iter()
                .rev()
                .find(|(_, p)| p.takeover_utime <= state.utime && p.knots.len() >= 2);
            let mut plan_id = -1;
            if let (Some((&id, parts)), Some(pose)) = (active, object_pose) {
                let plan = Plan {
                    object: object.clone(),
                    knots: parts.knots.clone(),
                };
                let t = (state.utime - parts.takeover_utime) as f64 * 1e-6;
                let targets = PlanTargets::new(
                    &plan,
                    ContactGeometry::DEFAULT_OBJECT_X,
                    ContactGeometry::DEFAULT_DEPTH,
                )?
                .at_pose(t, &pose);
                let solution = ik.track(previous, &targets, dt)?;
                counts.tracking += 1;
                counts.out_of_reach += u64::from(solution.out_of_reach);
                *previous = solution.q;
                plan_id = id;
            }
            let mut position = state.position.clone();
            for (&c, &value) in columns.iter().zip(previous.iter()) {
                position[c] = value;
            }
            let n = position.len();
            lcm.publish(
                ROBOT_COMMAND,
                &RobotCommand {
                    utime: state.utime,
                    plan_id,
                    num_joints: n as i32,
                    position,
                    velocity: vec![0.0; n],
                    torque_ff: vec![0.0; n],
                },
            )?;
        }
    }
}

/// Where each joint of the IK's configuration is in `state`'s arrays, by name.
fn joint_columns(ik: &WholeBodyIk, state: &RobotState) -> Result<Vec<usize>, IkNodeError> {
    ik.joint_names()
        .iter()
        .map(|name| {
            state
                .joint_names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| IkNodeError::UnknownJoint(name.clone()))
        })
        .collect()
}

fn knot(k: &DcmPlanKnot) -> Knot {
    let hand = |h: usize| EndEffector {
        phase: match k.phase[h] {
            0 => Phase::Contact,
            1 => Phase::Swing,
            _ => Phase::PreContact,
        },
        contact: PolarContact::new(k.polar[h][0], k.polar[h][1]),
        point: k.point[h],
        force: k.force[h],
    };
    Knot {
        t: k.t,
        pose: Pose::from_array(k.pose),
        velocity: Pose::from_array(k.velocity),
        left: hand(0),
        right: hand(1),
    }
}

//! The human process: answers every `OBJECT_STATE` with the `PARTNER_WRENCH` of the same tick
//! (the same `utime`, so a lockstep simulator can wait for it), and publishes `PARTNER_INTENT`
//! with the first state, whenever the intention changes and at 1 Hz of simulated time. Until
//! the robot's first plan takes over (the take-over time of the first `DCM_PLAN` heard) the
//! human holds the object still at its start pose ([`SimulatedHuman::hold`]) while the robot
//! grasps it; from then on it acts by eq. (27). Stops on `HIL_STOP`; a message that does not
//! decode is counted and skipped.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::time::Duration;

use dcm_model::Pose;
use dcm_msgs::{
    DCM_PLAN, OBJECT_STATE, ObjectState, PARTNER_INTENT, PARTNER_WRENCH, PartnerIntent,
    PartnerWrench, Transport, TransportError,
};
use serde::Serialize;

use super::{Heartbeat, Turn, latest};
use crate::human::SimulatedHuman;

/// How often the intent is repeated while it holds (s of simulated time).
const INTENT_PERIOD_S: f64 = 1.0;

/// What the node did, printed when it stops.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct HumanCounts {
    pub object_states: u64,
    pub wrenches: u64,
    pub intents: u64,
    /// Wrenches that held the object still for the robot's grasp.
    pub holds: u64,
    /// Messages on a subscribed channel that did not decode as its type.
    pub rejected: u64,
    /// Why the node stopped: the `HIL_STOP` reason.
    pub stop_reason: String,
}

/// Why the node stopped without a `HIL_STOP`.
#[derive(Debug, thiserror::Error)]
pub enum HumanNodeError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("no message for {0:?} (is the simulator running?)")]
    Idle(Duration),
}

/// Runs the human on `lcm` until `HIL_STOP`, or fails after `idle` without any message.
pub fn run(
    lcm: &mut Transport,
    human: &SimulatedHuman,
    idle: Duration,
) -> Result<HumanCounts, HumanNodeError> {
    // Every state gets its answer: they are queued, not only the newest kept.
    let states: Rc<RefCell<VecDeque<ObjectState>>> = Rc::default();
    let inbox = Rc::clone(&states);
    lcm.subscribe(OBJECT_STATE, move |m: ObjectState| {
        inbox.borrow_mut().push_back(m)
    })?;
    let plans = latest(lcm, DCM_PLAN)?;
    let mut heartbeat = Heartbeat::new(lcm, idle)?;
    let mut counts = HumanCounts::default();
    // When the robot's first plan takes over (µs of simulated time), once a plan is heard.
    let mut takeover: Option<i64> = None;
    // The intention last told and the simulated time it was last published.
    let mut told: Option<(usize, f64)> = None;
    loop {
        match heartbeat.turn(lcm, Duration::from_millis(100), &mut counts.rejected)? {
            Turn::Go => {}
            Turn::Stop(reason) => {
                counts.stop_reason = reason;
                return Ok(counts);
            }
            Turn::Idle => return Err(HumanNodeError::Idle(idle)),
        }
        if let Some(plan) = plans.borrow_mut().take() {
            takeover.get_or_insert(plan.takeover_utime);
        }
        let pending: Vec<ObjectState> = states.borrow_mut().drain(..).collect();
        for state in pending {
            counts.object_states += 1;
            let t_s = state.utime as f64 * 1e-6;
            let index = human.intention_index(t_s);
            let due = told.is_none_or(|(i, at)| i != index || t_s - at >= INTENT_PERIOD_S);
            if due {
                lcm.publish(PARTNER_INTENT, &intent_message(human, t_s))?;
                counts.intents += 1;
                told = Some((index, t_s));
            }
            let pose = Pose::new(state.x, state.z, state.phi);
            let velocity = Pose::new(state.x_dot, state.z_dot, state.phi_dot);
            let holding = takeover.is_none_or(|at| state.utime < at);
            let lambda = if holding {
                counts.holds += 1;
                human.hold(&pose, &velocity)
            } else {
                human.wrench(t_s, &pose, &velocity)
            };
            lcm.publish(
                PARTNER_WRENCH,
                &PartnerWrench {
                    utime: state.utime,
                    force_x: lambda.fx,
                    force_z: lambda.fz,
                    torque: lambda.tau,
                },
            )?;
            counts.wrenches += 1;
        }
    }
}

/// `PARTNER_INTENT` for the intention in effect at `t_s`, stamped with the time it took effect.
fn intent_message(human: &SimulatedHuman, t_s: f64) -> PartnerIntent {
    let (model, since_s) = human.told(t_s);
    PartnerIntent {
        utime: (since_s * 1e6).round() as i64,
        goal_pose: model.goal.to_array(),
        goal_velocity: model.goal_velocity.to_array(),
        stiffness: model.stiffness,
        damping: model.damping,
        load_share: model.load_share,
    }
}

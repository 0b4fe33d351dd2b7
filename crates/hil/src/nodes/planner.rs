//! The planner process: the planner's decisions ([`crate::decider`]) over LCM. It hears
//! `OBJECT_MEASURED`, `ROBOT_STATE` (for the wrist sensors) and `PARTNER_INTENT` and publishes what the decider hands out on `DCM_PLAN`
//! and `HIL_EVENT`, until `HIL_STOP`. It estimates the partner's intent from every object state
//! and publishes the estimate on `PARTNER_ESTIMATE` ([`crate::sensed_intent`]); the decider
//! plans for the oracle's intent or for the estimate's, as [`IntentSource`] says.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::time::Duration;

use dcm_msgs::{
    DCM_PLAN, DEEP_QUEUE, DcmPlan, HIL_EVENT, HilEvent, OBJECT_MEASURED, ObjectState,
    PARTNER_ESTIMATE, PARTNER_INTENT, PLANNER_STATUS, PartnerIntent, PlannerStatus, ROBOT_STATE,
    RobotState, Transport, TransportError,
};
use dcm_scenario::Scenario;

use super::{Heartbeat, Turn};
pub use crate::decider::{
    DEVIATION_DEG, DEVIATION_M, GRASP_S, HORIZON_S, Latency, PlannerCounts, Timing,
};
use crate::decider::{Decider, Outbox};
use crate::sensed_intent::{InputOrder, IntentFeed, PlannerInput};
pub use crate::sensed_intent::{IntentSource, WrenchSource};

/// Why the node stopped without a `HIL_STOP`.
#[derive(Debug, thiserror::Error)]
pub enum PlannerNodeError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("no message for {0:?} (is the simulator running?)")]
    Idle(Duration),
    #[error("the intent estimator: {0}")]
    Estimator(String),
}

/// Runs the planner for `scenario` (object, planner parameters, success tolerances) on `lcm`
/// until `HIL_STOP`, handing out segments `horizon` ahead of the latest object state; gives up
/// after `idle` without any message.
///
/// States and intents are taken in the order they were sent. With a fixed or zero latency the
/// node decides on every object state and then publishes `PLANNER_STATUS` for it, so a
/// simulator that waits for each decision (`hil node sim --await-planner`) makes a lockstep run
/// that does not depend on how fast the planner keeps up; with the measured latency it decides
/// on the newest state it has heard. Every state, decided on or not, goes to the estimator,
/// which takes the robot's wrench on the object from `wrench`; with [`IntentSource::Estimated`]
/// the oracle's intents are not taken. It names the inner level's KKT solver on stderr and in
/// its counts.
pub fn run(
    lcm: &mut Transport,
    scenario: &Scenario,
    timing: Timing,
    (source, wrench): (IntentSource, WrenchSource),
    idle: Duration,
) -> Result<PlannerCounts, PlannerNodeError> {
    let mut feed =
        IntentFeed::new(scenario, source, wrench).map_err(PlannerNodeError::Estimator)?;
    let heard: Rc<RefCell<VecDeque<PlannerInput>>> = Rc::default();
    // liblcm keeps every state heard while a plan is being solved, for the estimator.
    let sink = Rc::clone(&heard);
    let states = lcm.subscribe(OBJECT_MEASURED, move |m: ObjectState| {
        sink.borrow_mut().push_back(PlannerInput::State(m))
    })?;
    lcm.set_queue_capacity(states, DEEP_QUEUE)?;
    let sink = Rc::clone(&heard);
    let intents = lcm.subscribe(PARTNER_INTENT, move |m: PartnerIntent| {
        sink.borrow_mut().push_back(PlannerInput::Intent(m))
    })?;
    lcm.set_queue_capacity(intents, DEEP_QUEUE)?;
    if wrench == WrenchSource::Wrists {
        let sink = Rc::clone(&heard);
        let robots = lcm.subscribe(ROBOT_STATE, move |m: RobotState| {
            sink.borrow_mut().push_back(PlannerInput::Robot(m))
        })?;
        lcm.set_queue_capacity(robots, DEEP_QUEUE)?;
    }
    let mut order = InputOrder::new(wrench);
    let acknowledge = timing.latency != Latency::Measured;
    let mut heartbeat = Heartbeat::new(lcm, idle)?;
    let mut decider = Decider::new(scenario, timing);
    let kkt_solver = dcm_nlp::kkt_solver_description();
    eprintln!("planner: KKT systems: {kkt_solver}");
    decider.counts_mut().kkt_solver = kkt_solver;
    loop {
        let rejected = &mut decider.counts_mut().rejected;
        match heartbeat.turn(lcm, Duration::from_millis(10), rejected)? {
            Turn::Go => {}
            Turn::Stop(reason) => {
                decider.counts_mut().stop_reason = reason;
                return Ok(decider.counts().clone());
            }
            Turn::Idle => return Err(PlannerNodeError::Idle(idle)),
        }
        for input in heard.borrow_mut().drain(..) {
            order.push(input);
        }
        let batch: Vec<PlannerInput> = std::iter::from_fn(|| order.pop()).collect();
        let newest = batch
            .iter()
            .rposition(|h| matches!(h, PlannerInput::State(_)));
        for (i, h) in batch.into_iter().enumerate() {
            if let PlannerInput::State(now) = &h
                && let Some(estimate) = feed.state(&mut decider, now)
            {
                lcm.publish(PARTNER_ESTIMATE, &estimate)?;
                decider.counts_mut().estimates += 1;
            }
            match h {
                PlannerInput::Intent(m) => feed.intent(&mut decider, m),
                PlannerInput::Robot(m) => feed.robot_state(m),
                PlannerInput::State(now) if acknowledge || Some(i) == newest => {
                    decider.decide(lcm, &now)?;
                    if acknowledge {
                        let status = PlannerStatus {
                            utime: now.utime,
                            plan_id: decider.plan_id(),
                        };
                        lcm.publish(PLANNER_STATUS, &status)?;
                    }
                }
                PlannerInput::State(_) => {}
            }
        }
    }
}

/// The node publishes the decisions on LCM.
impl Outbox for Transport {
    type Error = TransportError;

    fn plan(&mut self, segment: &DcmPlan) -> Result<(), TransportError> {
        self.publish(DCM_PLAN, segment)
    }

    fn event(&mut self, event: &HilEvent) -> Result<(), TransportError> {
        self.publish(HIL_EVENT, event)
    }
}

//! The planner process: the bilevel planner over LCM. From the first `OBJECT_STATE` and
//! `PARTNER_INTENT` it plans toward the intent's goal with the intent's partner model (the
//! paper's oracle) and publishes the plan on `DCM_PLAN` one segment at a time, as the receding
//! horizon of Sec. V hands them out: a segment goes out once the plan handed out so far ends
//! less than the horizon after the latest object state's time. On an intent that differs from
//! the one planned for, it replans from the end of the segments handed out (their last knot is
//! the state the robot will be in when the new plan takes over) and publishes the new plan under
//! the next plan id. When the measured object is farther from the plan handed out than the
//! scenario's success tolerances, it plans anew from the measured pose. Each plan and replan,
//! with its cause and timings, goes on `HIL_EVENT`; so does a plan that failed, after which the
//! node waits for the next intent.
//!
//! Times: the first plan takes over at the time of the state it was planned from plus the wall
//! time planning took until its first segment was ready (a plan computed from the state at t
//! takes effect at t plus the planning time); a replan takes over where the handed-out
//! segments end.

use std::time::{Duration, Instant};

use dcm_model::{EndEffector, Knot, PartnerModel, Phase, Plan, Pose};
use dcm_msgs::{
    DCM_PLAN, DcmPlan, DcmPlanKnot, HIL_EVENT, HilEvent, OBJECT_STATE, ObjectState, PARTNER_INTENT,
    PartnerIntent, Transport, TransportError,
};
use dcm_planner::{PrimitiveLibrary, SegmentResult, SegmentStatus, SegmentStream};
use dcm_scenario::{AxisGains, PlanarPose, Scenario};
use serde::Serialize;

use super::{Heartbeat, Turn, latest};
use crate::planning::{PlanningError, inputs, prepare_library};

/// How long a plan runs before the object's distance from it can cause a replan (s of
/// simulated time): one replan per such stretch at most, however far the object stays off.
const DEVIATION_GRACE_S: f64 = 0.5;

/// What the node did, printed when it stops.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct PlannerCounts {
    pub plans: u64,
    pub segments: u64,
    /// Plans that could not be made (no start contacts, no discrete path, ...).
    pub failed_plans: u64,
    pub rejected: u64,
    pub stop_reason: String,
}

/// Why the node stopped without a `HIL_STOP`.
#[derive(Debug, thiserror::Error)]
pub enum PlannerNodeError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("no message for {0:?} (is the simulator running?)")]
    Idle(Duration),
}

/// The plan being handed out.
struct Current {
    stream: SegmentStream,
    id: i64,
    takeover_utime: i64,
    /// The intent it was planned for, and the object state (pose, velocity) at its take-over.
    intent: PartnerIntent,
    from: (Pose<f64>, Pose<f64>),
    /// Segments of this plan handed out, and the plan time where they end (s).
    handed_out: i32,
    end_s: f64,
    /// The knots handed out, in plan time.
    handed: Plan,
}

impl Current {
    /// How far the measured object is from where the plan handed out has it at `now`'s time,
    /// when that is beyond `tolerance` (m per coordinate, rad): the replan's cause.
    fn deviation(&self, now: &ObjectState, tolerance: (f64, f64)) -> Option<String> {
        let t = (now.utime - self.takeover_utime) as f64 * 1e-6;
        if t < DEVIATION_GRACE_S {
            return None;
        }
        let (planned, _) = self.handed.object_state_at(t)?;
        let off = [now.x - planned.x, now.z - planned.z, now.phi - planned.phi];
        let position = off[0].hypot(off[1]);
        (position > tolerance.0 || off[2].abs() > tolerance.1).then(|| {
            format!(
                "the object left the plan by {position:.3} m and {:.1} deg",
                off[2].to_degrees()
            )
        })
    }
}

/// Runs the planner for `scenario` (object, planner parameters, success tolerances) on `lcm`
/// until `HIL_STOP`, handing out segments `horizon` ahead of the latest object state; gives up
/// after `idle` without any message.
pub fn run(
    lcm: &mut Transport,
    scenario: &Scenario,
    horizon: Duration,
    idle: Duration,
) -> Result<PlannerCounts, PlannerNodeError> {
    let states = latest(lcm, OBJECT_STATE)?;
    let intents = latest(lcm, PARTNER_INTENT)?;
    let mut heartbeat = Heartbeat::new(lcm, idle)?;
    let mut counts = PlannerCounts::default();
    let mut library: Option<PrimitiveLibrary> = None;
    let mut current: Option<Current> = None;
    let mut planned_for: Option<PartnerIntent> = None;
    let (mut state, mut intent): (Option<ObjectState>, Option<PartnerIntent>) = (None, None);
    let mut next_id = 0;
    loop {
        match heartbeat.turn(lcm, Duration::from_millis(10), &mut counts.rejected)? {
            Turn::Go => {}
            Turn::Stop(reason) => {
                counts.stop_reason = reason;
                return Ok(counts);
            }
            Turn::Idle => return Err(PlannerNodeError::Idle(idle)),
        }
        state = states.borrow_mut().take().or(state);
        intent = intents.borrow_mut().take().or(intent);
        let (Some(now), Some(wanted)) = (state.clone(), intent.clone()) else {
            continue;
        };
        let tolerance = (
            scenario.success.position_tol_m,
            scenario.success.orientation_tol,
        );
        let new_intent = planned_for
            .as_ref()
            .is_none_or(|p| !same_intent(p, &wanted));
        let cause = if new_intent {
            Some("new partner intent".to_owned())
        } else {
            current.as_ref().and_then(|c| c.deviation(&now, tolerance))
        };
        if let Some(cause) = cause {
            planned_for = Some(wanted.clone());
            let begun = Instant::now();
            // A new intent continues from the segments handed out; a plan the object left is
            // made anew from where the object is.
            let (planned, fresh) = match current.take() {
                Some(previous) if new_intent => (replan(previous, &wanted, next_id), false),
                previous => {
                    if let Some(p) = previous {
                        library = Some(p.stream.into_library());
                    }
                    let plan = first_plan(scenario, &now, &wanted, &mut library, next_id);
                    (plan, true)
                }
            };
            next_id += 1;
            match planned {
                Ok(mut plan) => {
                    let first = plan.stream.next();
                    if fresh {
                        // A plan from the measured state takes effect after the planning time.
                        plan.takeover_utime = now.utime + micros(begun.elapsed());
                    }
                    publish_next(lcm, &mut plan, first, now.utime, &mut counts)?;
                    counts.plans += 1;
                    let latency = begun.elapsed().as_secs_f64();
                    let message = format!(
                        "plan {} toward {:.1} deg ({cause}): first segment in {latency:.3} s, \
                         takes over at {:.3} s",
                        plan.id,
                        wanted.goal_pose[2].to_degrees(),
                        plan.takeover_utime as f64 * 1e-6
                    );
                    let kind = if plan.id == 0 { "plan" } else { "replan" };
                    lcm.publish(HIL_EVENT, &event(now.utime, kind, message, latency))?;
                    current = Some(plan);
                }
                Err((reason, kept)) => {
                    counts.failed_plans += 1;
                    if let Some(kept) = kept {
                        library = Some(*kept);
                    }
                    let message = format!("no plan ({cause}): {reason}");
                    lcm.publish(
                        HIL_EVENT,
                        &event(now.utime, "plan_failed", message, f64::NAN),
                    )?;
                }
            }
        }
        let Some(plan) = current.as_mut() else {
            continue;
        };
        // The receding horizon: the next segment once the plan handed out ends within it.
        let handed_out_until = plan.takeover_utime + micros_f(plan.end_s);
        if plan.stream.remaining() > 0 && handed_out_until < now.utime + micros(horizon) {
            let next = plan.stream.next();
            publish_next(lcm, plan, next, now.utime, &mut counts)?;
        }
    }
}

/// A failed plan: why, and the built primitives if they could be kept.
type Failure = (String, Option<Box<PrimitiveLibrary>>);

/// The first plan: from the measured object state toward the intent's goal.
fn first_plan(
    scenario: &Scenario,
    now: &ObjectState,
    wanted: &PartnerIntent,
    library: &mut Option<PrimitiveLibrary>,
    id: i64,
) -> Result<Current, Failure> {
    let task = scenario_for(scenario, now, wanted);
    let fail = |e: PlanningError| (e.to_string(), None);
    let inputs = inputs(&task).map_err(fail)?;
    let built = match library.take() {
        Some(built) => built,
        None => prepare_library(&inputs).map_err(fail)?,
    };
    let mut stream = dcm_planner::plan_with(
        &inputs.object,
        &inputs.partner,
        inputs.config.clone(),
        &inputs.task,
        built,
    )
    .map_err(|e| (e.to_string(), None))?;
    if let Err(e) = stream.set_goal_position([wanted.goal_pose[0], wanted.goal_pose[1]]) {
        return Err((e.to_string(), Some(Box::new(stream.into_library()))));
    }
    Ok(Current {
        stream,
        id,
        takeover_utime: now.utime,
        intent: wanted.clone(),
        from: (
            Pose::new(now.x, now.z, now.phi),
            Pose::new(now.x_dot, now.z_dot, now.phi_dot),
        ),
        handed_out: 0,
        end_s: 0.0,
        handed: Plan {
            object: inputs.object.description().clone(),
            knots: Vec::new(),
        },
    })
}

/// A replan of `previous` toward `wanted` from the end of its handed-out segments.
fn replan(mut previous: Current, wanted: &PartnerIntent, id: i64) -> Result<Current, Failure> {
    let partner = match partner_model(wanted) {
        Ok(partner) => partner,
        Err(e) => return Err((e, Some(Box::new(previous.stream.into_library())))),
    };
    let goal = wanted.goal_pose;
    let result = previous
        .stream
        .replan(goal[2], partner)
        .and_then(|()| previous.stream.set_goal_position([goal[0], goal[1]]));
    if let Err(e) = result {
        return Err((
            e.to_string(),
            Some(Box::new(previous.stream.into_library())),
        ));
    }
    let from = previous
        .handed
        .knots
        .last()
        .map_or(previous.from, |k| (k.pose, k.velocity));
    Ok(Current {
        stream: previous.stream,
        id,
        takeover_utime: previous.takeover_utime + micros_f(previous.end_s),
        intent: wanted.clone(),
        from,
        handed_out: 0,
        end_s: 0.0,
        handed: Plan {
            object: previous.handed.object,
            knots: Vec::new(),
        },
    })
}

/// `scenario` with the object starting at the measured state's pose and the partner of the
/// intent (goal, gains, load share), as the planning inputs read them.
fn scenario_for(scenario: &Scenario, now: &ObjectState, wanted: &PartnerIntent) -> Scenario {
    let gains = |g: [f64; 3]| AxisGains {
        x: g[0],
        z: g[1],
        phi: g[2],
    };
    let pose = |p: [f64; 3]| PlanarPose {
        x: p[0],
        z: p[1],
        phi: p[2],
    };
    let mut task = scenario.clone();
    task.start = pose([now.x, now.z, now.phi]);
    task.goal = pose(wanted.goal_pose);
    task.partner.stiffness = gains(wanted.stiffness);
    task.partner.damping = gains(wanted.damping);
    task.partner.load_share = wanted.load_share;
    task.partner.changes.clear();
    task
}

/// The partner model (eq. 27) an intent message describes.
fn partner_model(wanted: &PartnerIntent) -> Result<PartnerModel, String> {
    let model = PartnerModel {
        goal: Pose::from_array(wanted.goal_pose),
        goal_velocity: Pose::from_array(wanted.goal_velocity),
        stiffness: wanted.stiffness,
        damping: wanted.damping,
        load_share: wanted.load_share,
    };
    model.validate().map_err(|e| e.to_string())?;
    Ok(model)
}

/// Publishes the stream's `next` segment of `plan` on `DCM_PLAN` (a failed segment: nothing,
/// the stream ends), stamped `utime`.
fn publish_next(
    lcm: &Transport,
    plan: &mut Current,
    next: Option<Result<SegmentResult, dcm_planner::PlannerError>>,
    utime: i64,
    counts: &mut PlannerCounts,
) -> Result<(), TransportError> {
    let segment = match next {
        None => return Ok(()),
        Some(Ok(segment)) => segment,
        Some(Err(e)) => {
            // The stream has ended: the plan stops at the segments handed out.
            let message = format!(
                "plan {} stops after {} segments: {e}",
                plan.id, plan.handed_out
            );
            return lcm.publish(HIL_EVENT, &event(utime, "plan_failed", message, f64::NAN));
        }
    };
    let offset = plan.end_s;
    let knots: Vec<DcmPlanKnot> = segment
        .plan
        .knots
        .iter()
        .map(|k| knot_message(k, offset))
        .collect();
    plan.end_s += segment.plan.duration();
    // Segments share their boundary knot: keep it once, so the times stay increasing.
    let shared = usize::from(!plan.handed.knots.is_empty());
    plan.handed
        .knots
        .extend(segment.plan.knots.iter().skip(shared).map(|k| Knot {
            t: offset + k.t,
            ..*k
        }));
    let primitive = segment.segment.primitive;
    let message = DcmPlan {
        utime,
        plan_id: plan.id,
        takeover_utime: plan.takeover_utime,
        segment: plan.handed_out,
        last: i8::from(plan.stream.remaining() == 0),
        kind: primitive.name().into(),
        hand: if primitive.kind == dcm_holm::PrimitiveKind::CntCnt {
            "-".into()
        } else {
            primitive.hand.name().into()
        },
        converged: i8::from(segment.status == SegmentStatus::Converged),
        from_pose: plan.from.0.to_array(),
        from_velocity: plan.from.1.to_array(),
        intent_goal: plan.intent.goal_pose,
        intent_stiffness: plan.intent.stiffness,
        intent_damping: plan.intent.damping,
        intent_load_share: plan.intent.load_share,
        num_knots: knots.len() as i32,
        knots,
    };
    lcm.publish(DCM_PLAN, &message)?;
    plan.handed_out += 1;
    counts.segments += 1;
    Ok(())
}

fn knot_message(k: &Knot, offset: f64) -> DcmPlanKnot {
    let hands = [k.left, k.right];
    let each = |f: fn(&EndEffector) -> [f64; 2]| [f(&hands[0]), f(&hands[1])];
    DcmPlanKnot {
        t: offset + k.t,
        pose: k.pose.to_array(),
        velocity: k.velocity.to_array(),
        phase: hands.map(|h| match h.phase {
            Phase::Contact => 0,
            Phase::Swing => 1,
            Phase::PreContact => 2,
        }),
        polar: each(|h| [h.contact.beta, h.contact.r]),
        point: each(|h| h.point),
        force: each(|h| h.force),
    }
}

fn event(utime: i64, kind: &str, message: String, value: f64) -> HilEvent {
    HilEvent {
        utime,
        source: "planner".into(),
        kind: kind.into(),
        message,
        value,
    }
}

fn micros(d: Duration) -> i64 {
    i64::try_from(d.as_micros()).unwrap_or(i64::MAX)
}

fn micros_f(seconds: f64) -> i64 {
    (seconds * 1e6).round() as i64
}

fn same_intent(a: &PartnerIntent, b: &PartnerIntent) -> bool {
    a.goal_pose == b.goal_pose
        && a.goal_velocity == b.goal_velocity
        && a.stiffness == b.stiffness
        && a.damping == b.damping
        && a.load_share == b.load_share
}

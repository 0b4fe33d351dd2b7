//! The planner's decisions, object state by object state: the bilevel planner behind the planner
//! process ([`crate::nodes::planner`] feeds it from LCM) and behind the replanning of a recorded
//! run ([`crate::replan_log`] feeds it from a log), the same code either way. It publishes
//! through an [`Outbox`]: LCM in the node, a list in the replanning.
//!
//! From the first object state after an intent it plans toward the intent's goal with the
//! intent's partner model (the paper's oracle) and hands the plan out on `DCM_PLAN` one segment
//! at a time, as the receding horizon of Sec. V hands them out: a segment goes out once the plan
//! handed out so far ends less than the horizon after the latest object state's time. On an
//! intent that differs from the one planned for, it replans from the end of the segments handed
//! out (their last knot is the state the robot will be in when the new plan takes over) under
//! the next plan id. When the measured object is farther from the plan handed out than the
//! deviation bounds ([`Timing::deviation`]), when a hand the plan has in contact has touched the
//! object in that contact phase and then not for [`Timing::lost_contact`] (a slip; off unless
//! asked for), or when a plan has ended with the object outside the scenario's `[success]`
//! tolerances of its goal, it plans anew from the measured pose and
//! velocity, with the hands' start contacts where the plan has them and no others
//! ([`held_inputs`]).
//! Each plan and replan, with its cause and timings, goes on `HIL_EVENT`; so does a plan that
//! failed, after which it tries again from the measured state every second of simulated time (or
//! at once on a new intent), and a plan whose last segment has been handed out
//! (`plan_complete`, with the wall time that making all its segments took).
//!
//! Times: a plan made from the measured state takes over at the time of that state plus the
//! planning latency ([`Latency`]: by default the wall time planning took until its first segment
//! was ready, so a plan computed from the state at t takes effect at t plus the planning time);
//! the very first plan also waits the grasp time, while the robot's hands close on its first
//! contacts and the partner holds the object still. A replan on a new intent takes over where
//! the handed-out segments end. With a fixed latency a decision depends only on the states and
//! intents heard, in their order, and on the scenario and the timing: the wall clock goes into
//! the events' timings only.

use std::time::{Duration, Instant};

use dcm_model::{Hand, Knot, PartnerModel, Phase, Plan, Pose};
use dcm_msgs::{DcmPlan, DcmPlanKnot, HilEvent, ObjectState, PartnerIntent};
use dcm_planner::{PrimitiveLibrary, SegmentResult, SegmentStatus, SegmentStream};
use dcm_scenario::{AxisGains, PartnerSpec, PlanarPose, Scenario};
use serde::Serialize;

use crate::plan_message::knot_message;
use crate::planning::{PlanningError, held_inputs, inputs, prepare_library};

/// Where the decisions go: each segment handed out (`DCM_PLAN`) and each event (`HIL_EVENT`),
/// in the order they are made.
pub trait Outbox {
    type Error;
    /// A segment of a plan.
    fn plan(&mut self, segment: &DcmPlan) -> Result<(), Self::Error>;
    /// A planning event.
    fn event(&mut self, event: &HilEvent) -> Result<(), Self::Error>;
}

/// An [`Outbox`] that keeps what it is given.
#[derive(Debug, Default)]
pub struct Collected {
    /// The segments, in the order they were handed out.
    pub plans: Vec<DcmPlan>,
    pub events: Vec<HilEvent>,
}

impl Outbox for Collected {
    type Error = std::convert::Infallible;

    fn plan(&mut self, segment: &DcmPlan) -> Result<(), Self::Error> {
        self.plans.push(segment.clone());
        Ok(())
    }

    fn event(&mut self, event: &HilEvent) -> Result<(), Self::Error> {
        self.events.push(event.clone());
        Ok(())
    }
}

/// After a plan failed and while there is none to hand out, plan again from the measured state
/// this often (s of simulated time).
const RETRY_S: f64 = 1.0;

/// The default deviation bounds (m, deg): twice the default `[success]` tolerances in position,
/// three times in orientation, so that a plan is not thrown away for the errors of tracking it.
pub const DEVIATION_M: f64 = 0.1;
pub const DEVIATION_DEG: f64 = 15.0;

/// The default receding horizon (s of simulated time): the next segment goes out once the plan
/// handed out ends less than this after the latest object state.
pub const HORIZON_S: f64 = 2.0;

/// The default grasp time (s): the hands' align stage from home, then the tracking law's insert
/// and close stages ([`dcm_robot::tracking::TrackingConfig`]).
pub const GRASP_S: f64 = 3.5;

/// How a plan's planning time counts toward its take-over (s of simulated time after the state
/// it was planned from).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Latency {
    /// The wall time planning took until the first segment was ready.
    Measured,
    /// A fixed time, whatever planning took.
    Fixed(Duration),
}

impl Latency {
    /// The latency of a plan whose first segment took `planning` of wall time.
    pub fn of(self, planning: Duration) -> Duration {
        match self {
            Latency::Measured => planning,
            Latency::Fixed(d) => d,
        }
    }
}

impl std::str::FromStr for Latency {
    type Err = String;

    /// `measured`, `zero` or `fixed:MS` (milliseconds).
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "measured" => Ok(Latency::Measured),
            "zero" => Ok(Latency::Fixed(Duration::ZERO)),
            _ => s
                .strip_prefix("fixed:")
                .and_then(|ms| ms.parse::<u64>().ok())
                .map(|ms| Latency::Fixed(Duration::from_millis(ms)))
                .ok_or_else(|| format!("{s:?} is not measured, zero or fixed:MS")),
        }
    }
}

impl std::fmt::Display for Latency {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Latency::Measured => write!(f, "measured"),
            Latency::Fixed(d) if d.is_zero() => write!(f, "zero"),
            Latency::Fixed(d) => write!(f, "fixed:{}", d.as_millis()),
        }
    }
}

/// When the planner hands out segments and when its plans take over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Hand out the next segment once the plan handed out ends less than this after the latest
    /// object state (simulated time).
    pub horizon: Duration,
    /// How planning time delays a plan made from the measured state.
    pub latency: Latency,
    /// The robot's grasp before the first plan takes over (simulated time).
    pub grasp: Duration,
    /// How far the measured object may leave the plan before it is planned anew: (m, rad).
    pub deviation: (f64, f64),
    /// How long a hand the plan has in contact may be measured off the object, after it touched
    /// it in that contact phase, before the contact counts as lost and the object is planned
    /// for anew (simulated time); `None`: a lost contact is no cause. A plan made anew keeps the
    /// hands' contacts, so on the shipped scenarios this only adds replans
    /// (`docs/tuning.md`, plans made anew), and it is off by default.
    pub lost_contact: Option<Duration>,
}

/// How long a plan runs before the object's distance from it can cause a replan (s of
/// simulated time): one replan per such stretch at most, however far the object stays off.
const DEVIATION_GRACE_S: f64 = 0.5;

/// What the planner did (the node prints it when it stops).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct PlannerCounts {
    pub plans: u64,
    pub segments: u64,
    /// Plans that could not be made (no start contacts, no discrete path, ...).
    pub failed_plans: u64,
    /// `PARTNER_ESTIMATE` messages the planner process published.
    pub estimates: u64,
    pub rejected: u64,
    pub stop_reason: String,
    /// The solver of the inner level's KKT systems ([`dcm_nlp::kkt_solver_description`]).
    pub kkt_solver: String,
}

/// The plan being handed out.
#[derive(Debug)]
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
    /// Wall time spent making the segments handed out: the first with the set-up, the search
    /// and its publication (the plan event's latency), then each later one's step of the stream
    /// (the waits for the horizon between them not counted).
    planning: Duration,
    /// The knots handed out, in plan time.
    handed: Plan,
    /// Per hand `[left, right]`: when it was last measured touching the object in the contact
    /// phase the plan has it in (µs of simulated time); `None` in a swing and before it touched.
    touched_at: [Option<i64>; 2],
}

impl Current {
    /// Where the plan handed out has the hands on the object at `now`'s time: each hand's polar
    /// angle (object frame), the contact it holds or is about to land on.
    fn held_at(&self, now: &ObjectState) -> Option<[f64; 2]> {
        let t = (now.utime - self.takeover_utime) as f64 * 1e-6;
        let knots = &self.handed.knots;
        let i = self.handed.knot_index_at(t);
        let landing = |hand: fn(&Knot) -> &dcm_model::EndEffector| {
            knots[i..]
                .iter()
                .map(hand)
                .find(|e| e.phase == Phase::Contact)
                .map(|e| e.contact.beta)
        };
        Some([landing(|k| &k.left)?, landing(|k| &k.right)?])
    }

    /// How far the measured object is from the goal of a plan that has ended (every segment
    /// handed out and run, and [`DEVIATION_GRACE_S`] more), when that is beyond the scenario's
    /// `[success]` tolerances `goal_tolerance` (m, rad): the cause of a plan that settles it.
    fn ended_off_goal(&self, now: &ObjectState, goal_tolerance: (f64, f64)) -> Option<String> {
        let t = (now.utime - self.takeover_utime) as f64 * 1e-6;
        if self.stream.remaining() > 0 || t < self.end_s + DEVIATION_GRACE_S {
            return None;
        }
        let goal = self.intent.goal_pose;
        let position = (now.x - goal[0]).hypot(now.z - goal[1]);
        let angle = now.phi - goal[2];
        (position > goal_tolerance.0 || angle.abs() > goal_tolerance.1).then(|| {
            format!(
                "the plan ended {position:.3} m and {:.1} deg from the goal",
                angle.to_degrees()
            )
        })
    }

    /// Notes which hands `now` measures touching the object in the contact phase the plan has
    /// them in at `now`'s time (a swing forgets the last touch).
    fn observe_contacts(&mut self, now: &ObjectState) {
        let t = (now.utime - self.takeover_utime) as f64 * 1e-6;
        if t < 0.0 || self.handed.knots.is_empty() {
            return;
        }
        let knot = self.handed.knots[self.handed.knot_index_at(t)];
        for (h, end) in [knot.left, knot.right].into_iter().enumerate() {
            if end.phase != Phase::Contact {
                self.touched_at[h] = None;
            } else if now.contact_count[h] > 0 {
                self.touched_at[h] = Some(now.utime);
            }
        }
    }

    /// The hand that has not touched the object for `after` since it last did in the contact
    /// phase the plan has it in, once the plan has run [`DEVIATION_GRACE_S`]: the replan's cause
    /// (a slip). Called on every state the plan is checked on, as it notes the touches first.
    fn lost_contact(&mut self, now: &ObjectState, after: Duration) -> Option<String> {
        self.observe_contacts(now);
        let t = (now.utime - self.takeover_utime) as f64 * 1e-6;
        if t < DEVIATION_GRACE_S {
            return None;
        }
        Hand::BOTH.into_iter().find_map(|hand| {
            let h = hand.index();
            let off_s = (now.utime - self.touched_at[h]?) as f64 * 1e-6;
            (now.contact_count[h] == 0 && off_s >= after.as_secs_f64()).then(|| {
                format!(
                    "the {} hand lost its contact {off_s:.2} s ago (slip)",
                    hand.name()
                )
            })
        })
    }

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

/// The planner's state between object states: the plan being handed out, the partner's intent
/// heard last and what it decided so far.
#[derive(Debug)]
pub struct Decider<'a> {
    scenario: &'a Scenario,
    timing: Timing,
    library: Option<PrimitiveLibrary>,
    /// The plan being handed out.
    current: Option<Current>,
    /// The intent of the newest plan made or tried.
    planned_for: Option<PartnerIntent>,
    next_id: i64,
    /// When the last plan failed (µs of simulated time), while there is no plan to hand out.
    failed_at: Option<i64>,
    /// The partner's intent heard last.
    intent: Option<PartnerIntent>,
    /// The take-over time of the first plan made (µs): until then the partner holds the object
    /// still for the grasp (`crate::human`).
    first_takeover: Option<i64>,
    counts: PlannerCounts,
}

impl<'a> Decider<'a> {
    /// A planner for `scenario` (object, planner parameters, `[partner]` strength, `[success]`
    /// tolerances) with `timing`, before any state or intent: nothing planned, the primitives
    /// not built yet (the first plan builds them).
    pub fn new(scenario: &'a Scenario, timing: Timing) -> Self {
        Self {
            scenario,
            timing,
            library: None,
            current: None,
            planned_for: None,
            next_id: 0,
            failed_at: None,
            intent: None,
            first_takeover: None,
            counts: PlannerCounts::default(),
        }
    }

    /// Whether the carry has begun at `utime`: the first plan has taken over, and the partner
    /// acts by its intent rather than holding the object for the grasp.
    pub fn carrying(&self, utime: i64) -> bool {
        self.first_takeover.is_some_and(|t| t <= utime)
    }

    /// Takes the partner's intent `m`: the next decisions plan for it.
    pub fn hear_intent(&mut self, m: PartnerIntent) {
        self.intent = Some(m);
    }

    /// The plan in effect: its id, -1 before the first plan.
    pub fn plan_id(&self) -> i64 {
        self.current.as_ref().map_or(-1, |c| c.id)
    }

    /// What it did so far (plans, segments, failed plans).
    pub fn counts(&self) -> &PlannerCounts {
        &self.counts
    }

    /// The counts, for the node to add what it counts itself (rejected messages, why it
    /// stopped).
    pub fn counts_mut(&mut self) -> &mut PlannerCounts {
        &mut self.counts
    }

    /// Decides on the object state `now` with the intent heard last (before any intent: does
    /// nothing): plans anew or replans when there is a cause (a new intent, a retry, the object
    /// off the plan or the plan ended off the goal), then hands out the next segment when the
    /// receding horizon reaches it. What it publishes goes to `out` (segments, events), in
    /// order; the first error of `out` ends the decision.
    pub fn decide<O: Outbox>(&mut self, out: &mut O, now: &ObjectState) -> Result<(), O::Error> {
        let Some(wanted) = self.intent.clone() else {
            return Ok(());
        };
        let wanted = &wanted;
        let new_intent = self
            .planned_for
            .as_ref()
            .is_none_or(|p| !same_intent(p, wanted));
        let retry = self.current.is_none()
            && self
                .failed_at
                .is_some_and(|at| now.utime - at >= micros_f(RETRY_S));
        let cause = if new_intent {
            Some("new partner intent".to_owned())
        } else if retry {
            Some("a retry after a failed plan".to_owned())
        } else {
            let goal_tolerance = (
                self.scenario.success.position_tol_m,
                self.scenario.success.orientation_tol,
            );
            let timing = &self.timing;
            self.current.as_mut().and_then(|c| {
                c.deviation(now, timing.deviation)
                    .or_else(|| {
                        timing
                            .lost_contact
                            .and_then(|after| c.lost_contact(now, after))
                    })
                    .or_else(|| c.ended_off_goal(now, goal_tolerance))
            })
        };
        if let Some(cause) = cause {
            self.planned_for = Some(wanted.clone());
            let begun = Instant::now();
            // Until when the simulator may run before this plan is there: with a fixed latency
            // not at all (planning takes no simulated time, so a run is reproducible), else up
            // to its take-over when that is known before planning (a replan on a new intent).
            let wait_at = match (&self.current, self.timing.latency) {
                (_, Latency::Fixed(_)) => Some(now.utime),
                (Some(c), Latency::Measured) if new_intent => {
                    Some(c.takeover_utime + micros_f(c.end_s))
                }
                _ => None,
            };
            if let Some(at) = wait_at {
                let message = format!(
                    "planning ({cause}): wait for it at {:.3} s",
                    at as f64 * 1e-6
                );
                out.event(&event(now.utime, "planning", message, at as f64 * 1e-6))?;
            }
            // A new intent continues from the segments handed out; a plan the object left is
            // made anew from where the object is.
            let (planned, fresh) = match self.current.take() {
                Some(previous) if new_intent => (
                    replan(previous, wanted, &self.scenario.partner, self.next_id),
                    false,
                ),
                previous => {
                    let held = previous.as_ref().and_then(|p| p.held_at(now));
                    if let Some(p) = previous {
                        self.library = Some(p.stream.into_library());
                    }
                    let plan = first_plan(
                        self.scenario,
                        now,
                        wanted,
                        held,
                        &mut self.library,
                        self.next_id,
                    );
                    (plan, true)
                }
            };
            self.next_id += 1;
            // A plan with no first segment hands nothing out; the simulator, told to wait
            // for it, must hear that it failed.
            let planned = planned.and_then(|mut plan| match plan.stream.next() {
                Some(first) => Ok((plan, first)),
                None => Err((
                    "the plan has no segment (the object is at its goal)".to_owned(),
                    Some(Box::new(plan.stream.into_library())),
                )),
            });
            match planned {
                Ok((mut plan, first)) => {
                    if fresh {
                        // A plan from the measured state takes effect after the planning time,
                        // the first one after the grasp as well.
                        plan.takeover_utime =
                            now.utime + micros(self.timing.latency.of(begun.elapsed()));
                        if self.counts.plans == 0 {
                            plan.takeover_utime += micros(self.timing.grasp);
                        }
                    }
                    let complete =
                        publish_next(out, &mut plan, Some(first), now.utime, &mut self.counts)?;
                    self.counts.plans += 1;
                    // The first segment's time, out on DCM_PLAN, is where the plan's full time
                    // starts.
                    plan.planning = begun.elapsed();
                    let latency = plan.planning.as_secs_f64();
                    let message = format!(
                        "plan {} toward {:.1} deg ({cause}): first segment in {latency:.3} s, \
                         takes over at {:.3} s",
                        plan.id,
                        wanted.goal_pose[2].to_degrees(),
                        plan.takeover_utime as f64 * 1e-6
                    );
                    let kind = if self.counts.plans == 1 {
                        "plan"
                    } else {
                        "replan"
                    };
                    out.event(&event(now.utime, kind, message, latency))?;
                    if complete {
                        publish_complete(out, &plan, now.utime)?;
                    }
                    self.first_takeover.get_or_insert(plan.takeover_utime);
                    self.current = Some(plan);
                    self.failed_at = None;
                }
                Err((reason, kept)) => {
                    self.counts.failed_plans += 1;
                    self.failed_at = Some(now.utime);
                    if let Some(kept) = kept {
                        self.library = Some(*kept);
                    }
                    let message = format!("no plan ({cause}): {reason}");
                    out.event(&event(now.utime, "plan_failed", message, f64::NAN))?;
                }
            }
        }
        let Some(plan) = self.current.as_mut() else {
            return Ok(());
        };
        // The receding horizon: the next segment once the plan handed out ends within it.
        let handed_out_until = plan.takeover_utime + micros_f(plan.end_s);
        if plan.stream.remaining() > 0 && handed_out_until < now.utime + micros(self.timing.horizon)
        {
            let solving = Instant::now();
            let next = plan.stream.next();
            plan.planning += solving.elapsed();
            if publish_next(out, plan, next, now.utime, &mut self.counts)? {
                publish_complete(out, plan, now.utime)?;
            }
        }
        Ok(())
    }
}

/// A failed plan: why, and the built primitives if they could be kept.
type Failure = (String, Option<Box<PrimitiveLibrary>>);

/// The first plan: from the measured object state toward the intent's goal.
fn first_plan(
    scenario: &Scenario,
    now: &ObjectState,
    wanted: &PartnerIntent,
    held: Option<[f64; 2]>,
    library: &mut Option<PrimitiveLibrary>,
    id: i64,
) -> Result<Current, Failure> {
    let task = scenario_for(scenario, now, wanted);
    let fail = |e: PlanningError| (e.to_string(), None);
    let inputs = match held {
        Some(held) => held_inputs(&task, held),
        None => inputs(&task),
    }
    .map_err(fail)?;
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
    // The plan leaves from the measured state, moving as the object moves.
    let moving = Pose::new(now.x_dot, now.z_dot, now.phi_dot);
    let started = stream
        .set_goal_position([wanted.goal_pose[0], wanted.goal_pose[1]])
        .and_then(|()| stream.set_start_position([now.x, now.z]))
        .and_then(|()| stream.set_start_velocity(moving));
    if let Err(e) = started {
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
        planning: Duration::ZERO,
        handed: Plan {
            object: inputs.object.description().clone(),
            knots: Vec::new(),
        },
        touched_at: [None; 2],
    })
}

/// A replan of `previous` toward `wanted` from the end of its handed-out segments, the
/// partner bounded by `bounds` (the scenario's `[partner]`).
fn replan(
    mut previous: Current,
    wanted: &PartnerIntent,
    bounds: &PartnerSpec,
    id: i64,
) -> Result<Current, Failure> {
    let partner = match partner_model(wanted, bounds) {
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
        planning: Duration::ZERO,
        handed: Plan {
            object: previous.handed.object,
            knots: Vec::new(),
        },
        touched_at: [None; 2],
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

/// The partner model (eq. 27) an intent message describes, with the wrench bounds of the
/// scenario's `[partner]` (the message carries none: a person's strength does not change with
/// the intention).
fn partner_model(wanted: &PartnerIntent, bounds: &PartnerSpec) -> Result<PartnerModel, String> {
    let model = PartnerModel {
        goal: Pose::from_array(wanted.goal_pose),
        goal_velocity: Pose::from_array(wanted.goal_velocity),
        stiffness: wanted.stiffness,
        damping: wanted.damping,
        load_share: wanted.load_share,
        max_force_n: bounds.max_force_n,
        max_torque_nm: bounds.max_torque_nm,
    };
    model.validate().map_err(|e| e.to_string())?;
    Ok(model)
}

/// `plan_complete` on `HIL_EVENT` for `plan`, whose last segment has been handed out, stamped
/// `utime`: its value the wall time making its segments took (s, [`Current::planning`]).
fn publish_complete<O: Outbox>(out: &mut O, plan: &Current, utime: i64) -> Result<(), O::Error> {
    let full_s = plan.planning.as_secs_f64();
    let message = format!(
        "plan {} complete: {} segments, {:.2} s long, made in {full_s:.3} s",
        plan.id, plan.handed_out, plan.end_s
    );
    out.event(&event(utime, "plan_complete", message, full_s))
}

/// Publishes the stream's `next` segment of `plan` on `DCM_PLAN` (a failed segment: nothing,
/// the stream ends), stamped `utime`. Returns whether it was the plan's last segment.
fn publish_next<O: Outbox>(
    out: &mut O,
    plan: &mut Current,
    next: Option<Result<SegmentResult, dcm_planner::PlannerError>>,
    utime: i64,
    counts: &mut PlannerCounts,
) -> Result<bool, O::Error> {
    let segment = match next {
        None => return Ok(false),
        Some(Ok(segment)) => segment,
        Some(Err(e)) => {
            // The stream has ended: the plan stops at the segments handed out.
            let message = format!(
                "plan {} stops after {} segments: {e}",
                plan.id, plan.handed_out
            );
            out.event(&event(utime, "plan_failed", message, f64::NAN))?;
            return Ok(false);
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
    out.plan(&message)?;
    plan.handed_out += 1;
    counts.segments += 1;
    Ok(message.last == 1)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// An intent message's goal and gains, with the scenario's strength: the message has none.
    #[test]
    fn an_intents_partner_is_bounded_as_the_scenarios() {
        let text = include_str!("../../../scenarios/box_90deg.toml").replacen(
            "damping = [50.0, 50.0, 60.0]",
            "damping = [50.0, 50.0, 60.0]\nmax_force_n = 180.0\nmax_torque_nm = 20.0",
            1,
        );
        let scenario = Scenario::from_str(&text, "box_90deg.toml").unwrap();
        let wanted = PartnerIntent {
            utime: 0,
            goal_pose: [0.1, 1.13, 0.5],
            goal_velocity: [0.0; 3],
            stiffness: [400.0, 400.0, 10.0],
            damping: [40.0, 40.0, 1.0],
            load_share: 0.5,
        };
        let model = partner_model(&wanted, &scenario.partner).unwrap();
        assert_eq!((model.stiffness, model.load_share), (wanted.stiffness, 0.5));
        assert_eq!(model.bounds(), [180.0, 180.0, 20.0]);
        let weak = PartnerSpec {
            max_force_n: 0.0,
            ..scenario.partner.clone()
        };
        assert!(partner_model(&wanted, &weak).is_err());
    }
}

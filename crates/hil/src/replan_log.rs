//! Replanning a recorded run (`hil replay FILE --replan`): the planner's decisions
//! ([`crate::decider`], the code the planner process runs) driven from a log's
//! `OBJECT_MEASURED` (`OBJECT_STATE` in a log without it), `ROBOT_STATE` and `PARTNER_INTENT`
//! messages, in the order the log recorded them and without LCM, and the plans it hands out
//! compared with the log's `DCM_PLAN` messages.
//!
//! The contract:
//! - The log does not carry the scenario (object, planner parameters, `[partner]` strength,
//!   `[success]` tolerances) nor the planner's timing (latency, grasp time, horizon, deviation
//!   bounds): the caller gives the run's. A measured latency is the wall time planning took,
//!   which no log reproduces: [`replan`] refuses it.
//! - With a fixed or zero latency the recorded planner decided on every state, in order, and
//!   acknowledged each on `PLANNER_STATUS`; the replanning decides on the log's states up to the
//!   last one acknowledged, with the robot state of its tick (the run's stop may have come before the planner decided on the
//!   states after it). A log without `PLANNER_STATUS` (a measured latency) is replanned on
//!   every state, and [`Recorded::acknowledged`] says so.
//! - [`compare`] matches segments by plan id and segment index and reports, per segment, every
//!   field that differs: the segment's publication and take-over times (µs, exactly), whether
//!   it is the last, its HOLM kind, changing hand and convergence (exactly), the intent it was
//!   planned for (exactly: it is copied from a message), the state it was planned from, and per
//!   knot its time, the object's pose and velocity, each hand's phase (exactly), polar contact,
//!   contact point and force. The regrasps are the kinds, hands, phases and polar contacts.
//!   The floating-point fields agree within [`TOLERANCE`]: 1e-6 s in time, 1e-6 in poses,
//!   velocities, polar contacts and points (m, rad, m/s, rad/s) and 1e-4 N in forces. A
//!   segment only one side has is a difference too. Decoding: a message on one of the input
//!   channels that does not decode (the planner process skips such messages too) is counted in
//!   [`Recorded::undecodable`] and skipped; a log cut inside an event is read up to the cut
//!   ([`Recorded::cut`]); a corrupt one is an error naming the file and the byte.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use dcm_msgs::{
    DCM_PLAN, DcmPlan, DcmPlanKnot, OBJECT_MEASURED, OBJECT_STATE, ObjectState, PARTNER_INTENT,
    PLANNER_STATUS, PartnerIntent, PlannerStatus, ROBOT_STATE, RobotState,
};
use dcm_scenario::Scenario;

use crate::decider::{Collected, Decider, Latency, Timing};
use crate::lcm_log::{LogError, LogReader};
use crate::sensed_intent::{InputOrder, IntentFeed, IntentSource, PlannerInput, WrenchSource};

/// How far the replanned floating-point fields may be from the recorded ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Knot times (s).
    pub time_s: f64,
    /// Poses, velocities, polar contacts and contact points (m, rad, m/s, rad/s).
    pub pose: f64,
    /// Contact forces (N).
    pub force_n: f64,
}

/// The tolerance `hil replay --replan` uses: far below anything a plan tells apart, far above
/// the rounding of a solve (a fixed-latency run replans to the bit on the machine it ran on).
pub const TOLERANCE: Tolerance = Tolerance {
    time_s: 1e-6,
    pose: 1e-6,
    force_n: 1e-4,
};

/// What a log holds for the replanning.
#[derive(Debug, Default)]
pub struct Recorded {
    /// The planner's inputs, in the recorded order, up to the last state its planner
    /// acknowledged and the robot state of that state's tick (every input when none was).
    pub inputs: Vec<PlannerInput>,
    /// The recorded segments, in the recorded order.
    pub plans: Vec<DcmPlan>,
    /// Whether the log has `PLANNER_STATUS` messages: the recorded planner decided on every
    /// state (a fixed or zero latency).
    pub acknowledged: bool,
    /// Messages per channel that did not decode as the channel's type, skipped.
    pub undecodable: BTreeMap<String, u64>,
    /// Where the log was cut inside an event, if it was.
    pub cut: Option<LogError>,
    /// The channel of the object states the planner heard: `OBJECT_MEASURED`, or
    /// `OBJECT_STATE` in a log from before the robot's measurement had a channel of its own.
    pub state_channel: &'static str,
}

/// Why a log could not be replanned.
#[derive(Debug, thiserror::Error)]
pub enum ReplanError {
    #[error("opening the log {path}")]
    Open {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("reading the log {path}")]
    Read { path: PathBuf, source: LogError },
    #[error(
        "a measured latency cannot be replanned: it is the wall time planning took; give the \
         run's fixed latency (fixed:MS or zero)"
    )]
    MeasuredLatency,
    #[error("the intent estimator: {0}")]
    Estimator(String),
}

/// Reads the planner's inputs and the recorded plans of the log at `path`.
pub fn read_log(path: &Path) -> Result<Recorded, ReplanError> {
    let log = LogReader::open(path).map_err(|source| ReplanError::Open {
        path: path.to_owned(),
        source,
    })?;
    let mut recorded = Recorded {
        state_channel: if has_channel(path, OBJECT_MEASURED.name()) {
            OBJECT_MEASURED.name()
        } else {
            OBJECT_STATE.name()
        },
        ..Recorded::default()
    };
    let mut inputs = Vec::new();
    // The index in `inputs` just after the last state the planner acknowledged.
    let mut decided_until = 0;
    let mut undecodable: BTreeMap<String, u64> = BTreeMap::new();
    let mut skip = |channel: &str| *undecodable.entry(channel.to_owned()).or_default() += 1;
    for event in log {
        let event = match event {
            Ok(event) => event,
            Err(cut @ LogError::Truncated { .. }) => {
                recorded.cut = Some(cut);
                break;
            }
            Err(source) => {
                return Err(ReplanError::Read {
                    path: path.to_owned(),
                    source,
                });
            }
        };
        let channel = event.channel.as_str();
        if channel == recorded.state_channel {
            match dcm_msgs::decode::<ObjectState>(&event.data) {
                Ok(m) => inputs.push(PlannerInput::State(m)),
                Err(_) => skip(channel),
            }
        } else if channel == ROBOT_STATE.name() {
            match dcm_msgs::decode::<RobotState>(&event.data) {
                Ok(m) => inputs.push(PlannerInput::Robot(m)),
                Err(_) => skip(channel),
            }
        } else if channel == PARTNER_INTENT.name() {
            match dcm_msgs::decode::<PartnerIntent>(&event.data) {
                Ok(m) => inputs.push(PlannerInput::Intent(m)),
                Err(_) => skip(channel),
            }
        } else if channel == DCM_PLAN.name() {
            match dcm_msgs::decode::<DcmPlan>(&event.data) {
                Ok(m) => recorded.plans.push(m),
                Err(_) => skip(channel),
            }
        } else if channel == PLANNER_STATUS.name() {
            match dcm_msgs::decode::<PlannerStatus>(&event.data) {
                Ok(m) => {
                    recorded.acknowledged = true;
                    // Every state up to the one acknowledged was decided on (it is one of the
                    // newest: the simulator waits for the decision), with its tick's robot
                    // state, which the simulator sends after it.
                    let tick = |i: &PlannerInput| match i {
                        PlannerInput::State(s) => Some((s.utime, false)),
                        PlannerInput::Robot(r) => Some((r.utime, true)),
                        PlannerInput::Intent(_) => None,
                    };
                    let decided = inputs
                        .iter()
                        .rposition(|i| tick(i) == Some((m.utime, false)));
                    if let Some(k) = decided {
                        let robot = inputs[k..]
                            .iter()
                            .position(|i| tick(i) == Some((m.utime, true)));
                        decided_until = decided_until.max(k + robot.unwrap_or(0) + 1);
                    }
                }
                Err(_) => skip(channel),
            }
        }
    }
    recorded.undecodable = undecodable;
    if recorded.acknowledged {
        inputs.truncate(decided_until);
    }
    recorded.inputs = inputs;
    Ok(recorded)
}

/// Whether the log at `path` has a message on `channel` (before any corrupt or cut event).
fn has_channel(path: &Path, channel: &str) -> bool {
    LogReader::open(path).is_ok_and(|log| {
        log.map_while(Result::ok)
            .any(|event| event.channel == channel)
    })
}

/// Runs the planner's decisions for `scenario` with `timing`, planning for `source`, the
/// estimator's robot wrench from `wrench`, on `recorded`'s inputs, in order, as the planner
/// process routes them ([`IntentFeed`]): each intent heard, each robot state's wrist sensors
/// taken, each object state estimated from and decided on. Returns the segments and events it
/// handed out.
pub fn replan(
    scenario: &Scenario,
    timing: Timing,
    (source, wrench): (IntentSource, WrenchSource),
    recorded: &Recorded,
) -> Result<Collected, ReplanError> {
    if timing.latency == Latency::Measured {
        return Err(ReplanError::MeasuredLatency);
    }
    let mut decider = Decider::new(scenario, timing);
    let mut feed = IntentFeed::new(scenario, source, wrench).map_err(ReplanError::Estimator)?;
    let mut out = Collected::default();
    let mut order = InputOrder::new(wrench);
    for input in &recorded.inputs {
        order.push(input.clone());
        while let Some(input) = order.pop() {
            match input {
                PlannerInput::Intent(m) => feed.intent(&mut decider, m),
                PlannerInput::Robot(m) => feed.robot_state(m),
                PlannerInput::State(now) => {
                    feed.state(&mut decider, &now);
                    match decider.decide(&mut out, &now) {
                        Ok(()) => {}
                        Err(never) => match never {},
                    }
                }
            }
        }
    }
    Ok(out)
}

/// Where one segment's recorded and replanned versions differ.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentDifference {
    pub plan_id: i64,
    pub segment: i32,
    /// When the segment was published (s of simulated time; the recorded one's when it has one).
    pub published_s: f64,
    /// Each field that differs, with both values, or why the segment is missing on one side.
    pub fields: Vec<String>,
}

/// At most this many fields of a segment are printed.
const PRINTED_FIELDS: usize = 6;

impl fmt::Display for SegmentDifference {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "plan {} segment {} (published at {:.3} s): ",
            self.plan_id, self.segment, self.published_s
        )?;
        let shown: Vec<&str> = self
            .fields
            .iter()
            .take(PRINTED_FIELDS)
            .map(String::as_str)
            .collect();
        write!(f, "{}", shown.join("; "))?;
        if self.fields.len() > PRINTED_FIELDS {
            write!(f, "; and {} more", self.fields.len() - PRINTED_FIELDS)?;
        }
        Ok(())
    }
}

/// The outcome of [`compare`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Comparison {
    /// Segments both sides have.
    pub matched: usize,
    /// The segments that differ, in the order of their plan id and index.
    pub differences: Vec<SegmentDifference>,
    /// The largest differences among the matched segments' floating-point fields: time (s),
    /// pose-like (m, rad, m/s, rad/s) and force (N).
    pub largest: [f64; 3],
}

impl Comparison {
    /// Whether the plans agree.
    pub fn same(&self) -> bool {
        self.differences.is_empty()
    }
}

const AXES: [&str; 3] = ["x", "z", "phi"];
const HANDS: [&str; 2] = ["left", "right"];

/// Collects a segment pair's differences.
struct Fields<'a> {
    tolerance: &'a Tolerance,
    found: Vec<String>,
    largest: [f64; 3],
}

impl Fields<'_> {
    fn exact<T: PartialEq + fmt::Debug>(&mut self, name: &str, recorded: T, replanned: T) {
        if recorded != replanned {
            self.found.push(format!(
                "{name}: recorded {recorded:?}, replanned {replanned:?}"
            ));
        }
    }

    /// `kind` 0 time, 1 pose-like, 2 force.
    fn close(&mut self, kind: usize, name: &str, recorded: f64, replanned: f64) {
        let tolerance = [
            self.tolerance.time_s,
            self.tolerance.pose,
            self.tolerance.force_n,
        ][kind];
        let off = (recorded - replanned).abs();
        if off.is_finite() {
            self.largest[kind] = self.largest[kind].max(off);
        }
        // NaN on one side only is a difference; on both, none.
        let differs = if recorded.is_nan() || replanned.is_nan() {
            recorded.is_nan() != replanned.is_nan()
        } else {
            off > tolerance
        };
        if differs {
            self.found.push(format!(
                "{name}: recorded {recorded}, replanned {replanned}"
            ));
        }
    }

    fn poses(&mut self, name: &str, recorded: &[f64; 3], replanned: &[f64; 3]) {
        for (k, axis) in AXES.iter().enumerate() {
            self.close(1, &format!("{name}[{axis}]"), recorded[k], replanned[k]);
        }
    }

    fn knot(&mut self, k: usize, a: &DcmPlanKnot, b: &DcmPlanKnot) {
        self.close(0, &format!("knot {k} t"), a.t, b.t);
        self.poses(&format!("knot {k} pose"), &a.pose, &b.pose);
        self.poses(&format!("knot {k} velocity"), &a.velocity, &b.velocity);
        for (h, hand) in HANDS.iter().enumerate() {
            let phase = |p: i8| match p {
                0 => "contact".to_owned(),
                1 => "swing".to_owned(),
                2 => "pre-contact".to_owned(),
                other => format!("phase {other}"),
            };
            if a.phase[h] != b.phase[h] {
                self.found.push(format!(
                    "knot {k} {hand} phase: recorded {}, replanned {}",
                    phase(a.phase[h]),
                    phase(b.phase[h])
                ));
            }
            for (j, part) in ["beta", "r"].iter().enumerate() {
                let name = format!("knot {k} {hand} polar {part}");
                self.close(1, &name, a.polar[h][j], b.polar[h][j]);
            }
            for (j, axis) in ["x", "z"].iter().enumerate() {
                let name = format!("knot {k} {hand} point {axis}");
                self.close(1, &name, a.point[h][j], b.point[h][j]);
                let name = format!("knot {k} {hand} force {axis}");
                self.close(2, &name, a.force[h][j], b.force[h][j]);
            }
        }
    }
}

/// Compares the `recorded` segments with the `replanned` ones (see the module's contract).
pub fn compare(recorded: &[DcmPlan], replanned: &[DcmPlan], tolerance: &Tolerance) -> Comparison {
    let key = |m: &DcmPlan| (m.plan_id, m.segment);
    let recorded: BTreeMap<(i64, i32), &DcmPlan> = recorded.iter().map(|m| (key(m), m)).collect();
    let replanned: BTreeMap<(i64, i32), &DcmPlan> = replanned.iter().map(|m| (key(m), m)).collect();
    let mut keys: Vec<(i64, i32)> = recorded.keys().chain(replanned.keys()).copied().collect();
    keys.sort_unstable();
    keys.dedup();
    let mut comparison = Comparison::default();
    for (plan_id, segment) in keys {
        let (a, b) = (
            recorded.get(&(plan_id, segment)),
            replanned.get(&(plan_id, segment)),
        );
        let published_s = a.or(b).map_or(f64::NAN, |m| m.utime as f64 * 1e-6);
        let mut fields = Fields {
            tolerance,
            found: Vec::new(),
            largest: [0.0; 3],
        };
        match (a, b) {
            (Some(_), None) => fields.found.push("recorded, but not replanned".into()),
            (None, Some(_)) => fields.found.push("replanned, but not recorded".into()),
            (Some(a), Some(b)) => {
                comparison.matched += 1;
                fields.exact("published at (utime)", a.utime, b.utime);
                fields.exact("takeover_utime", a.takeover_utime, b.takeover_utime);
                fields.exact("last", a.last, b.last);
                fields.exact("kind", &a.kind, &b.kind);
                fields.exact("hand", &a.hand, &b.hand);
                fields.exact("converged", a.converged, b.converged);
                fields.exact("intent_goal", a.intent_goal, b.intent_goal);
                fields.exact("intent_stiffness", a.intent_stiffness, b.intent_stiffness);
                fields.exact("intent_damping", a.intent_damping, b.intent_damping);
                fields.exact(
                    "intent_load_share",
                    a.intent_load_share,
                    b.intent_load_share,
                );
                fields.poses("from_pose", &a.from_pose, &b.from_pose);
                fields.poses("from_velocity", &a.from_velocity, &b.from_velocity);
                if a.knots.len() == b.knots.len() {
                    for (k, (ka, kb)) in a.knots.iter().zip(&b.knots).enumerate() {
                        fields.knot(k, ka, kb);
                    }
                } else {
                    fields.exact("knots", a.knots.len(), b.knots.len());
                }
            }
            (None, None) => {}
        }
        for (largest, found) in comparison.largest.iter_mut().zip(fields.largest) {
            *largest = largest.max(found);
        }
        if !fields.found.is_empty() {
            comparison.differences.push(SegmentDifference {
                plan_id,
                segment,
                published_s,
                fields: fields.found,
            });
        }
    }
    comparison
}

#[cfg(test)]
mod tests {
    use super::*;

    fn segment(plan_id: i64, segment: i32) -> DcmPlan {
        let knot = |t: f64| DcmPlanKnot {
            t,
            pose: [0.0, 1.13, 0.1 * t],
            force: [[10.0, 50.0], [-10.0, 50.0]],
            ..DcmPlanKnot::default()
        };
        DcmPlan {
            utime: 1_000_000,
            plan_id,
            segment,
            kind: "Cnt&Cnt".into(),
            hand: "-".into(),
            intent_goal: [0.0, 1.13, 1.5],
            num_knots: 3,
            knots: vec![knot(0.0), knot(0.5), knot(1.0)],
            ..DcmPlan::default()
        }
    }

    #[test]
    fn plans_that_agree_within_the_tolerance_are_the_same() {
        let recorded = vec![segment(0, 0), segment(0, 1)];
        let mut replanned = recorded.clone();
        replanned[1].knots[2].pose[2] += 0.5e-6;
        replanned[1].knots[1].force[0][1] += 0.5e-4;
        let c = compare(&recorded, &replanned, &TOLERANCE);
        assert!(c.same(), "{c:?}");
        assert_eq!(c.matched, 2);
        assert!(c.largest[1] > 0.0 && c.largest[2] > 0.0, "{c:?}");
    }

    #[test]
    fn each_difference_names_its_segment_and_field() {
        let recorded = vec![segment(0, 0), segment(0, 1), segment(1, 0)];
        let mut replanned = vec![segment(0, 0), segment(0, 1), segment(2, 0)];
        replanned[0].intent_goal[2] = 1.0;
        replanned[1].knots[2].force[1][0] = -12.0;
        replanned[1].knots[1].phase[0] = 1;
        let c = compare(&recorded, &replanned, &TOLERANCE);
        let text: Vec<String> = c.differences.iter().map(ToString::to_string).collect();
        assert_eq!(text.len(), 4, "{text:#?}");
        assert!(text[0].starts_with("plan 0 segment 0 (published at 1.000 s): intent_goal"));
        assert!(text[1].contains("knot 1 left phase: recorded contact, replanned swing"));
        assert!(text[1].contains("knot 2 right force x: recorded -10, replanned -12"));
        assert!(text[2].contains("plan 1 segment 0") && text[2].contains("not replanned"));
        assert!(text[3].contains("plan 2 segment 0") && text[3].contains("not recorded"));
        let mut fewer = segment(0, 0);
        fewer.knots.pop();
        let c = compare(&[segment(0, 0)], &[fewer], &TOLERANCE);
        assert_eq!(c.differences[0].fields, ["knots: recorded 3, replanned 2"]);
    }

    #[test]
    fn a_measured_latency_is_refused() {
        let scenario = Scenario::from_str(
            include_str!("../../../scenarios/box_90deg.toml"),
            "box_90deg.toml",
        )
        .unwrap();
        let timing = Timing {
            horizon: std::time::Duration::from_secs(2),
            latency: Latency::Measured,
            grasp: std::time::Duration::ZERO,
            deviation: (0.1, 0.2),
            lost_contact: None,
        };
        assert!(matches!(
            replan(
                &scenario,
                timing,
                (IntentSource::Oracle, WrenchSource::Wrists),
                &Recorded::default()
            ),
            Err(ReplanError::MeasuredLatency)
        ));
    }

    #[test]
    fn a_log_is_read_up_to_the_last_state_its_planner_decided_on() {
        use crate::lcm_log::LogWriter;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.lcm");
        let mut log = LogWriter::create(&path).unwrap();
        let state = |utime: i64| ObjectState {
            utime,
            ..ObjectState::default()
        };
        let mut write = |channel: &str, data: Vec<u8>| {
            log.write(0, channel, &data).unwrap();
        };
        write(
            "PARTNER_INTENT",
            dcm_msgs::encode(&PartnerIntent::default()).unwrap(),
        );
        for utime in [0, 1000, 2000] {
            write("OBJECT_STATE", dcm_msgs::encode(&state(utime)).unwrap());
            if utime < 2000 {
                let status = PlannerStatus { utime, plan_id: -1 };
                write("PLANNER_STATUS", dcm_msgs::encode(&status).unwrap());
            }
        }
        write("OBJECT_STATE", b"no message".to_vec());
        write("DCM_PLAN", dcm_msgs::encode(&segment(0, 0)).unwrap());
        log.finish().unwrap();
        let recorded = read_log(&path).unwrap();
        assert!(recorded.acknowledged);
        // The intent and the two states decided on; the third state came after the last one.
        assert_eq!(recorded.inputs.len(), 3, "{recorded:?}");
        assert!(matches!(&recorded.inputs[2], PlannerInput::State(s) if s.utime == 1000));
        assert_eq!(recorded.plans.len(), 1);
        assert_eq!(recorded.undecodable.get("OBJECT_STATE"), Some(&1));
        let missing = read_log(&dir.path().join("none.lcm")).unwrap_err();
        assert!(missing.to_string().contains("none.lcm"), "{missing}");
    }
}

//! What the orchestrator makes of the run as it hears it: the object against its plan, the goal
//! and the drop height, the plans and events, and at the end the report (`report.json`).
//!
//! - **Reached**: the object within the scenario's `[success]` tolerances of the partner's
//!   final goal and at rest for [`REST_TIME_S`] of simulated time: over that window its
//!   position stays within a band of [`REST_BAND_M`] and its angle within [`REST_BAND_RAD`]
//!   (max - min of each coordinate). A band over the window, not the instantaneous speed, so
//!   that the speed spikes of a contact that chatters at a held object do not count as motion,
//!   while a drift of more than 1 cm/s does.
//! - **Dropped**: the object's centre more than `success.drop_height_m` below its planned
//!   height (its start height before any plan has taken over).

use std::collections::{BTreeMap, VecDeque};

use dcm_model::{EndEffector, ModelError, Phase, Plan, Pose, RigidObject};
use dcm_msgs::{DcmPlan, HilEvent, ObjectState, PartnerEstimate, PartnerWrench};
use dcm_scenario::{IntentChange, PlanarPose, Scenario};
use serde::Serialize;

use crate::contact_plot::{PhaseInterval, phase_intervals};

/// Largest spread of an object's position at rest over [`REST_TIME_S`] (m): the distance
/// between the corners of the box that bounds its `(x, z)` samples.
pub const REST_BAND_M: f64 = 0.01;
/// Largest spread of an object's angle at rest over [`REST_TIME_S`] (rad, about 1.1 deg).
pub const REST_BAND_RAD: f64 = 0.02;
/// How long the object must stay at rest at the goal (s of simulated time).
pub const REST_TIME_S: f64 = 1.0;

/// One plan as far as it has been heard.
#[derive(Debug, Clone)]
struct HeardPlan {
    takeover_s: f64,
    plan: Plan,
}

/// A contact change of one hand that the run executed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegraspEvent {
    pub hand: &'static str,
    /// Simulated time of the landing (s).
    pub t: f64,
    /// Polar angle of the contact left and of the contact landed on (deg, object frame).
    pub from_deg: f64,
    pub to_deg: f64,
}

/// One replan, from the planner's `HIL_EVENT`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplanRecord {
    /// Simulated time of the state it was planned from (s).
    pub at_s: f64,
    /// Wall time until its first segment was ready (s).
    pub first_segment_s: f64,
    /// Wall time making the whole plan took (s): the first segment (`first_segment_s`), then
    /// every later one as the receding horizon reached it, the waits between them not counted,
    /// so never less than `first_segment_s` (the planner's
    /// `plan_complete` event); `None` when its last segment was not handed out (the run ended,
    /// another plan replaced it, or a segment failed).
    pub full_s: Option<f64>,
    /// Wall time from the arrival of the state it was planned from to the first command that
    /// follows it (s; [`crate::arrivals::ArrivalLog`]); `None` if none came.
    pub latency_to_first_command_s: Option<f64>,
    /// What caused it.
    pub cause: String,
    /// Simulated time of the state it was planned from (µs).
    #[serde(skip)]
    pub utime: i64,
}

/// A change of the partner's intent and how long the robot took to act on it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IntentChangeRecord {
    /// Simulated time of the change (s).
    pub at_s: f64,
    /// Wall time from the first state after it to the first command that follows the plan made
    /// from such a state (s; [`crate::arrivals::ArrivalLog::latency_after_s`]); `None` if no
    /// such plan took over.
    pub latency_to_first_command_s: Option<f64>,
}

/// A change of the partner's goal and what the intent estimator made of it
/// ([`crate::sensed_intent`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartnerChangeRecord {
    /// Simulated time of the change (s).
    pub at_s: f64,
    /// Simulated time from the change to the estimator's first flagged change after it, before
    /// the next change (s); `None` when it flagged none.
    pub detected_after_s: Option<f64>,
    /// `|estimated - true|` goal orientation [`PARTNER_CHANGE_CHECK_S`] after the change (deg);
    /// `None` when the estimate then had no goal (not leading, saturated or unknown).
    pub goal_error_deg: Option<f64>,
}

/// How long after a change of the partner its estimated goal is compared with the true one (s).
pub const PARTNER_CHANGE_CHECK_S: f64 = 1.0;

/// The estimated goal orientation over the run, every [`SAMPLE_PERIOD_S`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EstimateSample {
    /// Simulated time (s).
    pub t: f64,
    /// The estimated goal orientation (rad) where the estimate's phi axis leads.
    pub goal_phi: Option<f64>,
    /// The partner's wrench the estimator recovered `[fx N, fz N, tau N m]`.
    pub wrench: [f64; 3],
    /// The simulated human's applied wrench of the same state through the same filter, if
    /// heard.
    pub applied: Option<[f64; 3]>,
}

/// The difference between the partner's wrench recovered by the estimator (eq. 26) and the
/// simulated human's applied one, the latter through the estimator's own first-order filter,
/// per component `[fx N, fz N, tau N m]`, over the states where both were heard once a plan had
/// taken over: its median magnitude and its root mean square (which the impacts of a hand
/// making contact dominate).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WrenchAgreement {
    pub median_abs: [f64; 3],
    pub rms: [f64; 3],
    /// States compared.
    pub samples: usize,
}

/// `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub scenario: String,
    pub reached: bool,
    pub dropped: bool,
    /// Why the run ended.
    pub ended: String,
    /// The kind of ending in one word (`crate::orchestrator::Ending::cause`): `reached`,
    /// `dropped`, `fault`, `process_exited`, `interrupted`, `log_failed`, `time_limit` or
    /// `stalled`.
    pub end_cause: &'static str,
    /// `[x m, z m, phi deg]`.
    pub final_pose: [f64; 3],
    pub goal_pose: [f64; 3],
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub realtime_factor: f64,
    /// Median wall time between two ticks' object states as the orchestrator heard them: one
    /// control tick's round trip through the processes (µs).
    pub tick_us_median: Option<f64>,
    /// How planning time delayed the plans: measured, zero or fixed:MS.
    pub latency: String,
    /// The partner intent the planner planned for: oracle or estimated.
    pub intent: String,
    /// Where the intent estimator took the robot's wrench from: wrists or contacts.
    pub wrench_source: String,
    /// The sensors' noise of the run, if any.
    pub sensor_noise: Option<dcm_scenario::SensorNoise>,
    /// Wall time of the first plan's first segment (s); `None` if no plan was made.
    pub first_plan_s: Option<f64>,
    pub regrasps: usize,
    pub regrasp_events: Vec<RegraspEvent>,
    pub replans: Vec<ReplanRecord>,
    /// The scenario's changes of the partner's intent, each with its latency.
    pub intent_changes: Vec<IntentChangeRecord>,
    /// The same changes as the intent estimator saw them (whichever intent the planner used).
    pub partner_changes: Vec<PartnerChangeRecord>,
    /// The estimator's recovered partner wrench against the applied one; `None` before both.
    pub partner_wrench_error: Option<WrenchAgreement>,
    /// Largest distance of the object's centre from its planned position while a plan ran (m).
    pub max_tracking_error_m: f64,
    /// Largest orientation error against the plan while a plan ran (deg).
    pub max_tracking_error_deg: f64,
    /// Smallest friction-cone margin `mu f_n - |f_t|` of a hand's measured contact force on the
    /// object while a plan ran (N); negative: the hand slipped. `None`: no contact measured.
    pub min_contact_margin: Option<f64>,
    pub faults: Vec<String>,
    /// Every `HIL_EVENT`: `[simulated time s, source, kind, message]`.
    pub events: Vec<(f64, String, String, String)>,
    /// Messages the orchestrator heard per channel.
    pub messages: BTreeMap<String, u64>,
    /// What each process said it did (its counts, rejected messages included).
    pub nodes: BTreeMap<String, serde_json::Value>,
    /// Messages recorded per channel into the run's log file; only with a log.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub logged: Option<BTreeMap<String, u64>>,
}

/// Whether the run should go on.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    Running,
    Reached,
    Dropped,
}

/// One sample of the run, every [`SAMPLE_PERIOD_S`] of simulated time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Simulated time (s).
    pub t: f64,
    /// The object's pose `[x m, z m, phi rad]`.
    pub pose: [f64; 3],
    /// Its planned pose, `None` before a plan has taken over.
    pub planned: Option<[f64; 3]>,
    /// Each hand's planned force on the object `[x, z]` (N), of the plan in effect (`None`
    /// before a plan has taken over).
    pub planned_forces: Option<[[f64; 2]; 2]>,
    /// Contact points of each hand on the object (0: the hand does not touch it).
    pub contacts: [i32; 2],
    /// Each hand's measured force on the object `[x, z]` (N).
    pub forces: [[f64; 2]; 2],
}

/// Simulated time between two samples of the trace (s).
pub const SAMPLE_PERIOD_S: f64 = 0.05;

/// The run as heard so far.
#[derive(Debug)]
pub struct RunMonitor {
    samples: Vec<Sample>,
    scenario: String,
    object: RigidObject,
    goal: PlanarPose,
    start_z: f64,
    position_tol: f64,
    orientation_tol: f64,
    drop_height: f64,
    plans: BTreeMap<i64, HeardPlan>,
    last: Option<ObjectState>,
    /// The poses `(t, [x, z, phi])` of the last [`REST_TIME_S`] and more, all at the goal,
    /// oldest first; emptied when the object leaves the goal's tolerances.
    at_goal_since: VecDeque<(f64, [f64; 3])>,
    max_error: [f64; 2],
    min_margin: Option<f64>,
    faults: Vec<String>,
    events: Vec<(f64, String, String, String)>,
    replans: Vec<ReplanRecord>,
    /// Of the newest plan heard, its index in `replans` (`None`: the first plan).
    newest_replan: Option<usize>,
    first_plan_s: Option<f64>,
    verdict: Verdict,
    estimates: Vec<EstimateSample>,
    /// Simulated times of the estimator's flagged changes (s).
    alarms: Vec<f64>,
    /// The applied partner wrench through the estimator's filter, and the time of its last
    /// sample (s).
    applied: Option<(f64, [f64; 3])>,
    /// The filtered applied wrench per state time (µs), until the estimate for it arrives.
    applied_at: BTreeMap<i64, [f64; 3]>,
    filter_time_s: f64,
    /// Per compared state, recovered minus applied wrench.
    wrench_error: Vec<[f64; 3]>,
}

impl RunMonitor {
    /// A monitor for `scenario`: its goal is the partner's final one.
    pub fn new(scenario: &Scenario) -> Result<Self, ModelError> {
        Ok(Self {
            samples: Vec::new(),
            scenario: scenario.name.clone(),
            object: crate::planning::object(scenario)?,
            goal: scenario.intent_at(f64::INFINITY).goal,
            start_z: scenario.start.z,
            position_tol: scenario.success.position_tol_m,
            orientation_tol: scenario.success.orientation_tol,
            drop_height: scenario.success.drop_height_m,
            plans: BTreeMap::new(),
            last: None,
            at_goal_since: VecDeque::new(),
            max_error: [0.0; 2],
            min_margin: None,
            faults: Vec::new(),
            events: Vec::new(),
            replans: Vec::new(),
            newest_replan: None,
            first_plan_s: None,
            verdict: Verdict::Running,
            estimates: Vec::new(),
            alarms: Vec::new(),
            applied: None,
            applied_at: BTreeMap::new(),
            filter_time_s: dcm_intent::EstimatorConfig::carried_at(scenario.goal.z).filter_time_s,
            wrench_error: Vec::new(),
        })
    }

    /// Takes the simulated human's applied wrench: filtered as the estimator filters its
    /// signals, `w += (1 - exp(-dt / tau)) (lambda - w)`, and kept for the estimate of the same
    /// state.
    pub fn partner_wrench(&mut self, m: &PartnerWrench) {
        let t = m.utime as f64 * 1e-6;
        let lambda = [m.force_x, m.force_z, m.torque];
        let filtered = match self.applied {
            Some((t0, _)) if t <= t0 => return,
            Some((t0, w)) => {
                let a = 1.0 - (-(t - t0) / self.filter_time_s).exp();
                std::array::from_fn(|i| w[i] + a * (lambda[i] - w[i]))
            }
            None => lambda,
        };
        self.applied = Some((t, filtered));
        self.applied_at.insert(m.utime, filtered);
    }

    /// Takes the intent estimator's estimate: its goal sampled, its flagged changes, and its
    /// recovered wrench compared with the applied one of the same state.
    pub fn partner_estimate(&mut self, m: &PartnerEstimate) {
        let t = m.utime as f64 * 1e-6;
        if m.changed.iter().any(|&c| c != 0) {
            self.alarms.push(t);
        }
        let applied = self.applied_at.remove(&m.utime);
        self.applied_at = self.applied_at.split_off(&m.utime);
        if self
            .estimates
            .last()
            .is_none_or(|s| t - s.t >= SAMPLE_PERIOD_S - 1e-9)
        {
            self.estimates.push(EstimateSample {
                t,
                goal_phi: crate::sensed_intent::estimated_goal_phi(m),
                wrench: m.wrench,
                applied,
            });
        }
        if let Some(applied) = applied.filter(|_| self.planned_at(t).is_some()) {
            self.wrench_error
                .push(std::array::from_fn(|i| m.wrench[i] - applied[i]));
        }
    }

    /// The estimated goal orientation over the run.
    pub fn estimates(&self) -> &[EstimateSample] {
        &self.estimates
    }

    /// What the estimator made of each of `changes` (the scenario's, in time order).
    pub fn partner_changes(&self, changes: &[IntentChange]) -> Vec<PartnerChangeRecord> {
        changes
            .iter()
            .enumerate()
            .map(|(k, change)| {
                let until = changes.get(k + 1).map_or(f64::INFINITY, |next| next.at_s);
                let detected_after_s = self
                    .alarms
                    .iter()
                    .find(|&&t| t >= change.at_s && t < until)
                    .map(|t| t - change.at_s);
                let check = change.at_s + PARTNER_CHANGE_CHECK_S;
                let goal_error_deg = self
                    .estimates
                    .iter()
                    .take_while(|s| s.t <= check + 1e-9)
                    .last()
                    .filter(|s| s.t >= check - SAMPLE_PERIOD_S)
                    .and_then(|s| s.goal_phi)
                    .map(|g| (g - change.goal.phi).abs().to_degrees());
                PartnerChangeRecord {
                    at_s: change.at_s,
                    detected_after_s,
                    goal_error_deg,
                }
            })
            .collect()
    }

    fn wrench_agreement(&self) -> Option<WrenchAgreement> {
        let n = self.wrench_error.len();
        let component = |i: usize| self.wrench_error.iter().map(move |d| d[i]);
        (n > 0).then(|| WrenchAgreement {
            median_abs: std::array::from_fn(|i| {
                dcm_stats::median(&component(i).map(f64::abs).collect::<Vec<_>>())
            }),
            rms: std::array::from_fn(|i| {
                (component(i).map(|d| d * d).sum::<f64>() / n as f64).sqrt()
            }),
            samples: n,
        })
    }

    /// Takes a segment of a plan.
    pub fn plan_segment(&mut self, segment: &DcmPlan) {
        let heard = self
            .plans
            .entry(segment.plan_id)
            .or_insert_with(|| HeardPlan {
                takeover_s: segment.takeover_utime as f64 * 1e-6,
                plan: Plan {
                    object: self.object.description().clone(),
                    knots: Vec::new(),
                },
            });
        let shared = usize::from(!heard.plan.knots.is_empty());
        heard.plan.knots.extend(
            segment
                .knots
                .iter()
                .skip(shared)
                .map(crate::plan_message::knot),
        );
    }

    /// Takes an event: every one is recorded, faults and replans also as such, and a
    /// `plan_complete` as the full time of the newest plan if that is a replan (the planner
    /// makes one plan at a time and completes it before it makes another).
    pub fn event(&mut self, event: &HilEvent) {
        self.events.push((
            event.utime as f64 * 1e-6,
            event.source.clone(),
            event.kind.clone(),
            event.message.clone(),
        ));
        match event.kind.as_str() {
            "fault" => self
                .faults
                .push(format!("{}: {}", event.source, event.message)),
            "plan" | "replan" => {
                if event.kind == "plan" && self.first_plan_s.is_none() {
                    self.first_plan_s = Some(event.value);
                }
                self.newest_replan = None;
                if event.kind == "replan" {
                    self.newest_replan = Some(self.replans.len());
                    self.replans.push(ReplanRecord {
                        at_s: event.utime as f64 * 1e-6,
                        first_segment_s: event.value,
                        full_s: None,
                        latency_to_first_command_s: None,
                        cause: event.message.clone(),
                        utime: event.utime,
                    });
                }
            }
            "plan_complete" => {
                if let Some(replan) = self.newest_replan.and_then(|k| self.replans.get_mut(k)) {
                    replan.full_s = Some(event.value);
                }
            }
            _ => {}
        }
    }

    /// Whether a fault has been heard.
    pub fn faulted(&self) -> bool {
        !self.faults.is_empty()
    }

    /// Takes an object state; returns the verdict so far.
    pub fn object_state(&mut self, state: &ObjectState) -> Verdict {
        if self.verdict != Verdict::Running {
            return self.verdict.clone();
        }
        let t = state.utime as f64 * 1e-6;
        let (planned, planned_forces) = self.planned_at(t).unzip();
        let reference_z = planned.map_or(self.start_z, |p| p.z);
        if let Some(p) = planned {
            let distance = (state.x - p.x).hypot(state.z - p.z);
            let angle = (state.phi - p.phi).abs().to_degrees();
            self.max_error[0] = self.max_error[0].max(distance);
            self.max_error[1] = self.max_error[1].max(angle);
            for h in 0..2 {
                if state.contact_count[h] > 0 {
                    let margin = self.cone_margin(state, h);
                    self.min_margin = Some(self.min_margin.map_or(margin, |m| m.min(margin)));
                }
            }
        }
        let at_goal = (state.x - self.goal.x).hypot(state.z - self.goal.z) <= self.position_tol
            && (state.phi - self.goal.phi).abs() <= self.orientation_tol;
        if at_goal {
            self.at_goal_since
                .push_back((t, [state.x, state.z, state.phi]));
            // Keep the newest sample at or before the window's start, so the window spans it.
            while self
                .at_goal_since
                .get(1)
                .is_some_and(|&(t1, _)| t1 <= t - REST_TIME_S)
            {
                self.at_goal_since.pop_front();
            }
        } else {
            self.at_goal_since.clear();
        }
        if self
            .samples
            .last()
            .is_none_or(|s| t - s.t >= SAMPLE_PERIOD_S - 1e-9)
        {
            self.samples.push(Sample {
                t,
                pose: [state.x, state.z, state.phi],
                planned: planned.map(|p| p.to_array()),
                planned_forces,
                contacts: state.contact_count,
                forces: state.contact_force,
            });
        }
        self.last = Some(state.clone());
        self.verdict = if state.z < reference_z - self.drop_height {
            Verdict::Dropped
        } else if self.rests_at_goal(t) {
            Verdict::Reached
        } else {
            Verdict::Running
        };
        self.verdict.clone()
    }

    /// Whether the object has been at the goal for [`REST_TIME_S`] up to `t` and kept within
    /// the rest bands ([`REST_BAND_M`], [`REST_BAND_RAD`]) over that time.
    fn rests_at_goal(&self, t: f64) -> bool {
        let Some(&(since, _)) = self.at_goal_since.front() else {
            return false;
        };
        if t - since < REST_TIME_S - 1e-9 {
            return false;
        }
        let mut low = [f64::INFINITY; 3];
        let mut high = [f64::NEG_INFINITY; 3];
        for (_, pose) in &self.at_goal_since {
            for k in 0..3 {
                low[k] = low[k].min(pose[k]);
                high[k] = high[k].max(pose[k]);
            }
        }
        (high[0] - low[0]).hypot(high[1] - low[1]) <= REST_BAND_M
            && high[2] - low[2] <= REST_BAND_RAD
    }

    /// The trace of the run so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Simulated time of the latest object state (s).
    pub fn sim_time(&self) -> f64 {
        self.last.as_ref().map_or(0.0, |s| s.utime as f64 * 1e-6)
    }

    /// The planned pose at `t` of the newest plan that has taken over by then, and its hands'
    /// forces (`[left, right]`, each `[x, z]` N), both linear between its knots.
    fn planned_at(&self, t: f64) -> Option<(Pose<f64>, [[f64; 2]; 2])> {
        let (_, heard) = self
            .plans
            .iter()
            .rev()
            .find(|(_, p)| p.takeover_s <= t && p.plan.knots.len() >= 2)?;
        let plan = &heard.plan;
        let local = t - heard.takeover_s;
        let (pose, _) = plan.object_state_at(local)?;
        let i = plan.knot_index_at(local);
        let a = plan.knots.get(i)?;
        let b = plan.knots.get(i + 1).unwrap_or(a);
        let s = if b.t > a.t {
            ((local - a.t) / (b.t - a.t)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let lerp = |p: [f64; 2], q: [f64; 2]| [p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])];
        let forces = [
            lerp(a.left.force, b.left.force),
            lerp(a.right.force, b.right.force),
        ];
        Some((pose, forces))
    }

    /// `mu f_n - |f_t|` of hand `h`'s measured force, with the normal of the outline at the
    /// measured point.
    fn cone_margin(&self, state: &ObjectState, h: usize) -> f64 {
        let d = [
            state.contact_point[h][0] - state.x,
            state.contact_point[h][1] - state.z,
        ];
        let (s, c) = (-state.phi).sin_cos();
        let local = [c * d[0] - s * d[1], s * d[0] + c * d[1]];
        let beta = local[1].atan2(local[0]).rem_euclid(std::f64::consts::TAU);
        let surface = self.object.outline().surface(beta);
        let (s, c) = state.phi.sin_cos();
        let n = [
            c * surface.normal.x - s * surface.normal.y,
            s * surface.normal.x + c * surface.normal.y,
        ];
        let f = state.contact_force[h];
        let push = -(f[0] * n[0] + f[1] * n[1]);
        let along = -f[0] * n[1] + f[1] * n[0];
        self.object.friction() * push - along.abs()
    }

    /// Each plan heard with the end of the time it ran: the next plan's take-over, or the latest
    /// object state's time (s). A plan runs from its own take-over.
    fn stretches(&self) -> impl Iterator<Item = (&HeardPlan, f64)> {
        let end_s = self.sim_time();
        let untils = self
            .plans
            .values()
            .skip(1)
            .map(|p| p.takeover_s)
            .chain(std::iter::once(end_s));
        self.plans
            .values()
            .zip(untils)
            .map(move |(p, until)| (p, until.min(end_s)))
    }

    /// The spans `[start, end]` (s of simulated time) in which each hand (`[left, right]`) was
    /// planned off the surface, in the stretches of time each plan ran.
    pub fn swing_bands(&self) -> [Vec<[f64; 2]>; 2] {
        let mut bands = [Vec::new(), Vec::new()];
        for (heard, until) in self.stretches() {
            for (hand, out) in bands.iter_mut().enumerate() {
                for [a, b] in crate::plot::swing_phases(&heard.plan, hand) {
                    let (a, b) = (heard.takeover_s + a, (heard.takeover_s + b).min(until));
                    if a < b {
                        out.push([a, b]);
                    }
                }
            }
        }
        bands
    }

    /// Each hand's (`[left, right]`) planned phase intervals ([`crate::contact_plot`]) on the
    /// run's clock (s of simulated time), in the stretches of time each plan ran.
    pub fn contact_phases(&self) -> [Vec<PhaseInterval>; 2] {
        let mut phases = [Vec::new(), Vec::new()];
        for (heard, until) in self.stretches() {
            for (hand, out) in phases.iter_mut().enumerate() {
                for p in phase_intervals(&heard.plan, hand) {
                    let start = heard.takeover_s + p.start;
                    let end = (heard.takeover_s + p.end).min(until);
                    if start < end {
                        out.push(PhaseInterval { start, end, ..p });
                    }
                }
            }
        }
        phases
    }

    /// Every contact change the run executed: in each plan's own stretch of time (from its
    /// take-over to the next plan's), each landing of a hand on a new contact.
    fn regrasps(&self) -> Vec<RegraspEvent> {
        let mut events = Vec::new();
        for (heard, until) in self.stretches() {
            for (hand, name) in [(0usize, "left"), (1, "right")] {
                let ends: Vec<(f64, EndEffector)> = heard
                    .plan
                    .knots
                    .iter()
                    .map(|k| {
                        (
                            heard.takeover_s + k.t,
                            if hand == 0 { k.left } else { k.right },
                        )
                    })
                    .collect();
                let mut held = ends.first().map(|(_, e)| e.contact.beta);
                for pair in ends.windows(2) {
                    let [(_, a), (t, b)] = [pair[0], pair[1]];
                    if a.phase == Phase::Contact && b.phase != Phase::Contact {
                        held = Some(a.contact.beta);
                    }
                    if a.phase != Phase::Contact && b.phase == Phase::Contact && t <= until {
                        events.push(RegraspEvent {
                            hand: name,
                            t,
                            from_deg: held.unwrap_or(b.contact.beta).to_degrees(),
                            to_deg: b.contact.beta.to_degrees(),
                        });
                    }
                }
            }
        }
        events.sort_by(|a, b| a.t.total_cmp(&b.t));
        events
    }

    /// The report of the run so far, ended for `ended` (of the kind `end_cause`).
    pub fn report(
        &self,
        ended: &str,
        end_cause: &'static str,
        wall_time_s: f64,
        (latency, intent, wrench): (&str, &str, &str),
        messages: BTreeMap<String, u64>,
        nodes: BTreeMap<String, serde_json::Value>,
    ) -> Report {
        let last = self.last.as_ref();
        let sim_time_s = self.sim_time();
        let regrasp_events = self.regrasps();
        Report {
            scenario: self.scenario.clone(),
            reached: self.verdict == Verdict::Reached,
            dropped: self.verdict == Verdict::Dropped,
            ended: ended.to_owned(),
            end_cause,
            final_pose: last.map_or([f64::NAN; 3], |s| [s.x, s.z, s.phi.to_degrees()]),
            goal_pose: [self.goal.x, self.goal.z, self.goal.phi.to_degrees()],
            sim_time_s,
            wall_time_s,
            realtime_factor: sim_time_s / wall_time_s.max(1e-9),
            tick_us_median: None,
            latency: latency.to_owned(),
            intent: intent.to_owned(),
            wrench_source: wrench.to_owned(),
            sensor_noise: None,
            first_plan_s: self.first_plan_s,
            regrasps: regrasp_events.len(),
            regrasp_events,
            replans: self.replans.clone(),
            intent_changes: Vec::new(),
            partner_changes: Vec::new(),
            partner_wrench_error: self.wrench_agreement(),
            max_tracking_error_m: self.max_error[0],
            max_tracking_error_deg: self.max_error[1],
            min_contact_margin: self.min_margin,
            faults: self.faults.clone(),
            events: self.events.clone(),
            messages,
            nodes,
            logged: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `m`'s report of a run that ended with `ended` (`cause`), 1 s of wall time, no latency,
    /// no message or node counts.
    fn report_of(m: &RunMonitor, ended: &str, cause: &'static str) -> Report {
        m.report(
            ended,
            cause,
            1.0,
            ("zero", "oracle", "wrists"),
            BTreeMap::new(),
            BTreeMap::new(),
        )
    }
    use dcm_msgs::DcmPlanKnot;

    fn scenario() -> Scenario {
        Scenario::from_str(
            include_str!("../../../scenarios/box_90deg.toml"),
            "box_90deg.toml",
        )
        .unwrap()
    }

    fn state(t: f64, pose: [f64; 3], velocity: [f64; 3]) -> ObjectState {
        ObjectState {
            utime: (t * 1e6).round() as i64,
            ..ObjectState::default()
        }
        .with_planar(pose, velocity)
    }

    /// A plan taking over at 1 s: the box held at the start for 2 s, the left hand swinging from
    /// its first contact to another between 0.5 s and 1.5 s of plan time.
    fn plan() -> DcmPlan {
        let knot = |t: f64, left_phase: u8, left_beta: f64| DcmPlanKnot {
            t,
            pose: [0.0, 1.13, 0.0],
            phase: [left_phase as i8, 0],
            polar: [[left_beta, 0.3], [3.0, 0.3]],
            ..DcmPlanKnot::default()
        };
        DcmPlan {
            plan_id: 0,
            takeover_utime: 1_000_000,
            num_knots: 4,
            knots: vec![
                knot(0.0, 0, 5.0),
                knot(0.5, 1, 5.0),
                knot(1.5, 0, 5.5),
                knot(2.0, 0, 5.5),
            ],
            ..DcmPlan::default()
        }
    }

    /// Feeds `m` states every 10 ms from `t0` for `count` ticks, the pose of tick `k` being
    /// `pose(k)` and the velocity `velocity(k)`; the tick at which the verdict became
    /// `Reached`, if any.
    fn reached_at(
        m: &mut RunMonitor,
        t0: f64,
        count: u32,
        pose: impl Fn(u32) -> [f64; 3],
        velocity: impl Fn(u32) -> [f64; 3],
    ) -> Option<u32> {
        (0..count).find(|&k| {
            let t = t0 + 0.01 * f64::from(k);
            m.object_state(&state(t, pose(k), velocity(k))) == Verdict::Reached
        })
    }

    const GOAL: [f64; 3] = [0.0, 1.13, std::f64::consts::FRAC_PI_2];

    #[test]
    fn the_goal_counts_once_the_object_rests_there_for_a_second() {
        let mut m = RunMonitor::new(&scenario()).unwrap();
        assert_eq!(
            reached_at(&mut m, 2.0, 101, |_| GOAL, |_| [0.0; 3]),
            Some(100)
        );
        let r = report_of(&m, "done", "reached");
        assert!(r.reached && !r.dropped);
    }

    #[test]
    fn a_chattering_contact_at_a_held_object_is_rest() {
        // Speed spikes of 0.1 m/s and 0.1 rad/s every other tick, the pose within 2 mm and
        // 0.3 deg: the object rests.
        let mut m = RunMonitor::new(&scenario()).unwrap();
        let jitter = |k: u32| if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        let reached = reached_at(
            &mut m,
            2.0,
            101,
            |k| {
                let j = jitter(k);
                [GOAL[0] + 0.001 * j, GOAL[1], GOAL[2] + 0.0025 * j]
            },
            |k| [0.1 * jitter(k), 0.0, 0.1 * jitter(k)],
        );
        assert_eq!(reached, Some(100));
    }

    #[test]
    fn an_object_that_drifts_within_the_tolerances_has_not_reached_the_goal() {
        // Turning at 0.05 rad/s through the goal's 5 deg tolerance: 0.05 rad a second, more
        // than the 0.02 rad band, so never at rest while it turns.
        let mut m = RunMonitor::new(&scenario()).unwrap();
        let drift = |k: u32| GOAL[2] - 0.08 + 0.0005 * f64::from(k);
        let turning = reached_at(
            &mut m,
            2.0,
            300,
            |k| [GOAL[0], GOAL[1], drift(k)],
            |_| [0.0, 0.0, 0.05],
        );
        assert_eq!(turning, None);
        // Once it stops, as soon as its turn within the last second is within the band: the
        // first tick past 0.6 s (0.02 rad at 0.05 rad/s) after.
        let stopped = reached_at(
            &mut m,
            5.0,
            101,
            |_| [GOAL[0], GOAL[1], drift(300)],
            |_| [0.0; 3],
        );
        assert_eq!(stopped, Some(61));
    }

    #[test]
    fn leaving_the_goal_restarts_the_second_at_rest() {
        let mut m = RunMonitor::new(&scenario()).unwrap();
        assert_eq!(reached_at(&mut m, 2.0, 90, |_| GOAL, |_| [0.0; 3]), None);
        // One tick 6 cm off: outside the 5 cm tolerance.
        let off = [GOAL[0] + 0.06, GOAL[1], GOAL[2]];
        assert_eq!(reached_at(&mut m, 2.9, 1, |_| off, |_| [0.0; 3]), None);
        assert_eq!(
            reached_at(&mut m, 2.91, 101, |_| GOAL, |_| [0.0; 3]),
            Some(100)
        );
    }

    #[test]
    fn falling_below_the_planned_height_is_a_drop() {
        let mut m = RunMonitor::new(&scenario()).unwrap();
        m.plan_segment(&plan());
        // Before the take-over the reference is the start height, 1.13 m.
        assert_eq!(
            m.object_state(&state(0.5, [0.0, 0.95, 0.0], [0.0; 3])),
            Verdict::Running
        );
        assert_eq!(
            m.object_state(&state(1.5, [0.0, 0.92, 0.0], [0.0; 3])),
            Verdict::Dropped
        );
        let r = report_of(&m, "dropped", "dropped");
        assert!(r.dropped && !r.reached);
        assert!((r.max_tracking_error_m - 0.21).abs() < 1e-9, "{r:?}");
    }

    #[test]
    fn a_replans_full_time_is_that_of_its_plan_complete_event() {
        let mut m = RunMonitor::new(&scenario()).unwrap();
        let event = |kind: &str, value: f64| HilEvent {
            utime: 1_000_000,
            source: "planner".into(),
            kind: kind.into(),
            message: String::new(),
            value,
        };
        m.event(&event("plan", 0.2));
        // The first plan's completion is no replan's.
        m.event(&event("plan_complete", 0.9));
        m.event(&event("replan", 0.05));
        m.event(&event("plan_complete", 0.4));
        // Replaced before its last segment went out.
        m.event(&event("replan", 0.03));
        m.event(&event("replan", 0.02));
        m.event(&event("plan_complete", 0.1));
        let r = report_of(&m, "done", "reached");
        let full: Vec<Option<f64>> = r.replans.iter().map(|p| p.full_s).collect();
        assert_eq!(full, [Some(0.4), None, Some(0.1)]);
        assert_eq!(r.first_plan_s, Some(0.2));
    }

    #[test]
    fn a_landing_the_run_reached_is_a_regrasp() {
        let mut m = RunMonitor::new(&scenario()).unwrap();
        m.plan_segment(&plan());
        m.object_state(&state(2.0, [0.0, 1.13, 0.0], [0.0; 3]));
        // The landing at 2.5 s has not happened by 2 s.
        assert_eq!(m.regrasps(), vec![]);
        m.object_state(&state(3.0, [0.0, 1.13, 0.0], [0.0; 3]));
        let events = m.regrasps();
        assert_eq!(events.len(), 1, "{events:?}");
        assert_eq!((events[0].hand, events[0].t), ("left", 2.5));
        assert!((events[0].from_deg - 5f64.to_degrees()).abs() < 1e-9);
        assert!((events[0].to_deg - 5.5f64.to_degrees()).abs() < 1e-9);
    }
}

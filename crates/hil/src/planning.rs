//! A scenario planned offline with the bilevel planner (paper eq. 9, Fig. 5): the scenario's
//! object, partner and planner section become the planner's inputs ([`PlanInputs`]), and
//! [`run_plan`] streams the segments as the receding horizon delivers them, timing each, and
//! joins them into one plan ([`PlanRun`]) for the `plan` command and the benchmarks.

use std::f64::consts::TAU;
use std::sync::OnceLock;
use std::time::Instant;

use dcm_holm::{HandPattern, PrimitiveKind, Settings, verify};
use dcm_model::{ModelError, ObjectDescription, PartnerModel, Plan, Pose, RigidObject, rotate};
use dcm_planner::{
    PlannerConfig, PlannerError, PrimitiveLibrary, SegmentResult, SegmentStatus, concatenate,
    outer_params,
};
use dcm_robot::{HandWorkspace, RobotError};
use dcm_scenario::{PartnerIntent, PartnerSpec, PlanarPose, Scenario};
use dcm_search::{
    ContactSet, DyadicParams, DyadicPlan, DyadicState, DyadicTask, HandLimits, box_task,
    build_problem, plan_path,
};
use serde::Serialize;

/// The arms' reachable contact boxes (world y, z) at the robot's stance, as the planner's own
/// tests give them: each arm on its side of the mid-plane, 0.7 m to 1.6 m above the floor.
/// `dcm_robot::hand_workspaces` at the home stance measures the same y ranges but a lower z
/// bound of 0.92 m (left) and 0.96 m (right); with those the outer level, under the planner's
/// partner-matched rules, finds no path for `scenarios/box_90deg.toml`'s leading partner, so
/// the planner's boxes are used until it does.
pub const REACH: HandLimits = box_task::reach_boxes(box_task::PLANNER_REACH_FLOOR);

/// Where the hands first hold the object: this far below the horizontal on either side of its
/// centre (rad, world frame). At 0 the palms are on the box's side faces at the centre's height,
/// the paper's initial grasp (Fig. 19) and the IK's rest posture (`dcm_robot::ik`); from there
/// the outer level plans box_90deg with a regrasp, where hands under the bottom face (35.5 deg)
/// put the robot at the floor of its reach and turn with the box out of it.
pub const START_HAND_DEPRESSION: f64 = 0.0;

/// Largest jump allowed between consecutive segments when joining them (m, m/s, rad): each
/// segment starts from the last knot of the one before, so any jump is a planner bug.
pub const JOIN_TOLERANCE: f64 = 1e-6;

/// Why a scenario could not be planned. Each variant shows its cause in its message and does
/// not chain it as a `source` as well, so a report of the whole chain says it once.
#[derive(Debug, thiserror::Error)]
pub enum PlanningError {
    /// The object or the partner model rejected the scenario's values.
    #[error("model: {0}")]
    Model(ModelError),
    /// The outer level's contact set could not be built for the start contacts.
    #[error("start contacts: {0}")]
    Contacts(dcm_search::PlanError),
    /// The planner failed (no discrete path, a rejected segment task, ...).
    #[error("planner: {0}")]
    Planner(PlannerError),
    /// The segment plans did not join.
    #[error("joining the segments: {0}")]
    Join(PlannerError),
    /// No start contact pair is feasible and has a discrete path to the goal.
    #[error("no start contacts at {phi_deg:.1} deg from which the outer level finds a path")]
    NoStart { phi_deg: f64 },
    /// The outer level finds no path from the contacts the hands hold.
    #[error(
        "no path from the held contacts {contacts:?} at {phi_deg:.1} deg (the hands keep them)"
    )]
    NoPathFromHeld { contacts: [usize; 2], phi_deg: f64 },
    /// The planner returned no segment (the start is at the goal: a start off it within the
    /// goal's discrete state gets a segment that carries it there).
    #[error("the plan has no segment: the start is at the goal")]
    Empty,
}

impl From<ModelError> for PlanningError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

impl From<dcm_search::PlanError> for PlanningError {
    fn from(e: dcm_search::PlanError) -> Self {
        Self::Contacts(e)
    }
}

impl From<PlannerError> for PlanningError {
    fn from(e: PlannerError) -> Self {
        Self::Planner(e)
    }
}

/// Everything [`dcm_planner::plan`] needs, derived from a scenario.
#[derive(Debug, Clone)]
pub struct PlanInputs {
    pub object: RigidObject,
    pub partner: PartnerModel,
    pub config: PlannerConfig,
    pub task: DyadicTask,
    /// The goal pose the joined plan must end at.
    pub goal: PlanarPose,
    /// Allowed |phi - goal| at the end (rad).
    pub orientation_tol: f64,
    /// Allowed distance of the end position from the goal (m).
    pub position_tol: f64,
}

/// The planner's object for the scenario's object.
pub fn object(scenario: &Scenario) -> Result<RigidObject, ModelError> {
    let spec = &scenario.object;
    RigidObject::new(ObjectDescription {
        shape: spec.shape.clone(),
        length: spec.length,
        mass: spec.mass,
        friction: spec.friction,
    })
}

/// The partner model (eq. 27) of the scenario's first intention: its goal, gains, load share
/// and wrench bounds.
pub fn partner(scenario: &Scenario) -> Result<PartnerModel, ModelError> {
    let p = &scenario.partner;
    let initial = PartnerIntent {
        goal: scenario.goal,
        stiffness: p.stiffness,
        damping: p.damping,
    };
    partner_model(&initial, p)
}

/// The partner model of the intention in effect at simulated time `t_s` (the scenario's
/// changes up to then applied), as the planner learns it when the change happens; the load
/// share and the bounds are the scenario's throughout.
pub fn partner_at(scenario: &Scenario, t_s: f64) -> Result<PartnerModel, ModelError> {
    partner_model(&scenario.intent_at(t_s), &scenario.partner)
}

fn partner_model(intent: &PartnerIntent, spec: &PartnerSpec) -> Result<PartnerModel, ModelError> {
    let (g, k, d) = (intent.goal, intent.stiffness, intent.damping);
    PartnerModel::new(
        Pose::new(g.x, g.z, g.phi),
        [k.x, k.z, k.phi],
        [d.x, d.z, d.phi],
    )?
    .with_load_share(spec.load_share)?
    .with_bounds(spec.max_force_n, spec.max_torque_nm)
}

/// Makes the scenario's partner a follower in rotation who carries half the weight
/// (K_phi = 0, D_phi = 1 N m s, load share 0.5; translational gains kept): the partner under
/// which the outer level finds regrasp paths for large rotations (see the README's
/// benchmarks), used by `bench bilevel` and `bench replan`.
pub fn make_partner_follower(scenario: &mut Scenario) {
    scenario.partner.stiffness.phi = 0.0;
    scenario.partner.damping.phi = 1.0;
    scenario.partner.load_share = 0.5;
}

/// The outer level's parameters: the scenario's grid and contact count, the arms' reach boxes,
/// the object's nominal centre at the start position (the planner adapts the partner rules to
/// its partner model, [`outer_params`]).
pub fn dyadic_params(scenario: &Scenario) -> DyadicParams {
    DyadicParams {
        phi_step: scenario.planner.orientation_step,
        contacts_per_hand: scenario.planner.contacts_per_hand,
        centre: [scenario.start.x, scenario.start.z],
        hand_limits: Some(REACH),
        ..DyadicParams::default()
    }
}

/// The planner configuration for `object` with the scenario's knots and phase bounds. The
/// scenario's knots per phase are HOLM's intervals per phase (both 6 in the paper).
pub fn planner_config(
    scenario: &Scenario,
    object: &RigidObject,
    search: DyadicParams,
) -> PlannerConfig {
    let mut config = PlannerConfig::for_object(object, search);
    let p = &scenario.planner;
    config.settings = Settings {
        intervals_per_phase: p.knots_per_phase,
        contact_phase_max: p.contact_phase_max_s,
        swing_phase_max: p.swing_phase_max_s,
        ..config.settings
    };

    // The scenario bounds each phase; a segment's total (eq. 15) keeps the planner's shorter
    // calibrated bound unless the phases allow less: 12 intervals over the phases' full 7 s are
    // too coarse for the partner's spring (see `dcm_planner::stream::CONTACT_SEGMENT_TIME`).
    config.contact_segment_time = config.contact_segment_time.min(2.0 * p.contact_phase_max_s);
    config.swing_segment_time = config
        .swing_segment_time
        .min(p.contact_phase_max_s + p.swing_phase_max_s);
    config
}

/// The discrete contacts nearest where the hands would first hold the object at orientation
/// `phi` (see [`START_HAND_DEPRESSION`]): `[left, right]`, left on the plane's +x side.
pub fn preferred_start_contacts(
    object: &RigidObject,
    params: &DyadicParams,
    phi: f64,
) -> Result<[usize; 2], dcm_search::PlanError> {
    let set = ContactSet::for_shape(
        &object.description().shape,
        object.outline(),
        params.contacts_per_hand,
    )?;
    let world_left = -START_HAND_DEPRESSION;
    let world_right = std::f64::consts::PI + START_HAND_DEPRESSION;
    Ok([
        set.nearest((world_left - phi).rem_euclid(TAU)),
        set.nearest((world_right - phi).rem_euclid(TAU)),
    ])
}

/// Every start contact pair `[left, right]` the planner's outer level (its rules for this
/// partner, [`outer_params`]) accepts at the task's start orientation.
pub fn feasible_starts(
    object: &RigidObject,
    partner: &PartnerModel,
    config: &PlannerConfig,
    task: &DyadicTask,
) -> Result<Vec<[usize; 2]>, dcm_search::PlanError> {
    let params = outer_params(config, object, partner);
    let (problem, start) = build_problem(object, partner, &params, task)?;
    let count = params.contacts_per_hand as u16;
    let mut pairs = Vec::new();
    for left in 0..count {
        for right in 0..count {
            let state = DyadicState::new(start.phi_index, left, right);
            if problem.check_state(&state).is_ok() {
                pairs.push([usize::from(left), usize::from(right)]);
            }
        }
    }
    Ok(pairs)
}

/// True if the planner's outer level finds a discrete path for `task`.
pub fn has_path(
    object: &RigidObject,
    partner: &PartnerModel,
    config: &PlannerConfig,
    task: &DyadicTask,
) -> bool {
    plan_path(
        object,
        partner,
        &outer_params(config, object, partner),
        task,
    )
    .is_ok()
}

/// The start contacts: the preferred pair (hands under the object) if the outer level plans
/// from it, else the pair nearest it (summed outline distance) among the feasible pairs it
/// plans from. A partner that pulls toward its goal loads a hand that holds alone during a
/// regrasp with its torque (eq. 27), so from hands under a box there may be no regrasp the
/// path can use, e.g. against a pull toward 150 deg.
pub fn start_contacts(
    object: &RigidObject,
    partner: &PartnerModel,
    config: &PlannerConfig,
    task: &DyadicTask,
) -> Result<[usize; 2], PlanningError> {
    let preferred = preferred_start_contacts(object, &config.search, task.start_phi)?;
    let set = ContactSet::for_shape(
        &object.description().shape,
        object.outline(),
        config.search.contacts_per_hand,
    )?;
    let distance = |pair: &[usize; 2]| -> f64 {
        (0..2)
            .map(|h| {
                set.outline_distance(pair[h], preferred[h])
                    .unwrap_or(f64::INFINITY)
            })
            .sum()
    };
    let mut candidates = feasible_starts(object, partner, config, task)?;
    candidates.sort_by(|a, b| {
        (a != &preferred)
            .cmp(&(b != &preferred))
            .then(distance(a).total_cmp(&distance(b)))
            .then(a.cmp(b))
    });
    candidates
        .into_iter()
        .find(|pair| {
            let task = DyadicTask {
                start_contacts: *pair,
                ..*task
            };
            has_path(object, partner, config, &task)
        })
        .ok_or(PlanningError::NoStart {
            phi_deg: task.start_phi.to_degrees(),
        })
}

/// All planner inputs for a plan made anew while the hands hold the object at the polar angles
/// `held` (`[left, right]`, object frame): the start contacts are the discrete contacts nearest
/// them and no others, since a hand that holds cannot jump to another contact. The outer level's
/// nominal centre is the scenario's start position (the measured one) or, where the reach rules
/// reject the held contacts there, its goal position, to which the plan's segments carry the
/// object back ([`dcm_planner::SegmentStream`]'s nominal line): a hand that holds a drifted object
/// at the edge of its reach box is where it is.
pub fn held_inputs(scenario: &Scenario, held: [f64; 2]) -> Result<PlanInputs, PlanningError> {
    let object = object(scenario)?;
    let partner = partner(scenario)?;
    let set = ContactSet::for_shape(
        &object.description().shape,
        object.outline(),
        scenario.planner.contacts_per_hand,
    )?;
    let task = DyadicTask {
        start_phi: scenario.start.phi,
        start_contacts: held.map(|beta| set.nearest(beta.rem_euclid(TAU))),
        goal_phi: scenario.goal.phi,
        goal_contacts: None,
    };
    let centres = [
        [scenario.start.x, scenario.start.z],
        [scenario.goal.x, scenario.goal.z],
    ];
    let config = centres
        .into_iter()
        .map(|centre| {
            let search = DyadicParams {
                centre,
                ..dyadic_params(scenario)
            };
            planner_config(scenario, &object, search)
        })
        .find(|config| has_path(&object, &partner, config, &task))
        .ok_or(PlanningError::NoPathFromHeld {
            contacts: task.start_contacts,
            phi_deg: task.start_phi.to_degrees(),
        })?;
    Ok(PlanInputs::for_task(
        scenario, task, object, partner, config,
    ))
}

/// All planner inputs for `scenario`: start and goal orientations from its poses, the start
/// contacts chosen by [`start_contacts`].
pub fn inputs(scenario: &Scenario) -> Result<PlanInputs, PlanningError> {
    inputs_with(scenario, start_contacts)
}

/// [`inputs`] with the start contacts chosen by `choose` from the object, the partner, the
/// configuration and the task (whose `start_contacts` are not chosen yet).
pub fn inputs_with(
    scenario: &Scenario,
    choose: impl FnOnce(
        &RigidObject,
        &PartnerModel,
        &PlannerConfig,
        &DyadicTask,
    ) -> Result<[usize; 2], PlanningError>,
) -> Result<PlanInputs, PlanningError> {
    let object = object(scenario)?;
    let partner = partner(scenario)?;
    let config = planner_config(scenario, &object, dyadic_params(scenario));
    let mut task = DyadicTask {
        start_phi: scenario.start.phi,
        start_contacts: [0, 0],
        goal_phi: scenario.goal.phi,
        goal_contacts: None,
    };
    task.start_contacts = choose(&object, &partner, &config, &task)?;
    Ok(PlanInputs::for_task(
        scenario, task, object, partner, config,
    ))
}

impl PlanInputs {
    /// The inputs of `task` on `scenario`'s goal and `[success]` tolerances.
    fn for_task(
        scenario: &Scenario,
        task: DyadicTask,
        object: RigidObject,
        partner: PartnerModel,
        config: PlannerConfig,
    ) -> Self {
        Self {
            task,
            object,
            partner,
            config,
            goal: scenario.goal,
            orientation_tol: scenario.success.orientation_tol,
            position_tol: scenario.success.position_tol_m,
        }
    }
}

/// One segment as the run saw it.
#[derive(Debug, Clone, Serialize)]
pub struct SegmentRecord {
    /// Position in the segment list.
    pub index: usize,
    /// The HOLM primitive's name (Table I), e.g. `Cnt&Cnt2Sw`.
    pub kind: &'static str,
    /// The hand that changes contact (for Cnt&Cnt: the primitive's nominal hand).
    pub hand: &'static str,
    /// True if IPOPT converged and the plan passed the verifier.
    pub converged: bool,
    /// Why the interpolated fallback replaced the optimization, if it did.
    pub fallback_reason: Option<String>,
    /// True if the returned plan passes the independent verifier again here.
    pub verified: bool,
    /// IPOPT iterations.
    pub iterations: usize,
    /// Wall time of the IPOPT call (s).
    pub solve_s: f64,
    /// Wall time of the whole segment step (s).
    pub elapsed_s: f64,
    /// The outer-level search whose path the steps index into (0 = the first search).
    pub search: usize,
    /// Path steps the segment goes from and to.
    pub from_step: usize,
    pub to_step: usize,
    /// The discrete target orientation (rad).
    pub goal_phi: f64,
    /// Start and end time of the segment in the joined plan (s).
    pub start_s: f64,
    pub end_s: f64,
    /// The segment's own plan, times from 0.
    pub plan: Plan,
}

/// A contact change of the plan: one hand breaks contact (Cnt&Cnt2Sw) and makes it again at
/// another discrete contact (Cnt&Sw2Cnt).
#[derive(Debug, Clone, Serialize)]
pub struct Regrasp {
    /// `left` or `right`.
    pub hand: &'static str,
    /// Index of the segment in which the hand makes contact again.
    pub segment: usize,
    /// Time the hand is in contact again (s).
    pub t: f64,
    /// Discrete orientation of the regrasp (rad).
    pub phi: f64,
    /// Discrete contacts `[left, right]` before and after.
    pub from: [usize; 2],
    pub to: [usize; 2],
}

/// A planned scenario: the joined plan, its segments, the outer-level path and the timings.
#[derive(Debug, Clone, Serialize)]
pub struct PlanRun {
    /// The joined hybrid plan.
    pub plan: Plan,
    /// The outer level's discrete paths: the first search's, then every re-search's (when the
    /// inner level changed the structure of the motion).
    pub paths: Vec<DyadicPlan>,
    pub segments: Vec<SegmentRecord>,
    pub regrasps: Vec<Regrasp>,
    /// The goal pose of the task.
    pub goal: PlanarPose,
    /// The discrete start contacts `[left, right]`.
    pub start_contacts: [usize; 2],
    /// Nodes A* expanded, over every search.
    pub explored_nodes: usize,
    /// Outer-level searches run (1 + re-searches).
    pub searches: usize,
    /// Wall time of the outer level alone (s).
    pub search_s: f64,
    /// Building the HOLM primitives (s): at the planner's start-up ([`prepare_library`], not in
    /// the other times) and, for any not built then, during the stream (in the segment times).
    pub build_s: f64,
    /// From the call until the first segment was ready (s): the receding horizon's latency.
    pub first_segment_s: f64,
    /// From the call until the last segment was ready (s).
    pub full_path_s: f64,
    /// Sum of the segments' IPOPT times (s): the inner level's share of the full path.
    pub inner_s: f64,
    /// The joined plan's end is at the goal within the tolerances.
    pub reaches_goal: bool,
    /// Every segment converged, passed the verifier and the plan reaches the goal.
    pub success: bool,
}

impl PlanRun {
    /// Number of segments that fell back to the interpolation or failed the verifier.
    pub fn failed_segments(&self) -> usize {
        self.segments
            .iter()
            .filter(|s| !s.converged || !s.verified)
            .count()
    }

    /// Hand contact changes of the plan.
    pub fn contact_changes(&self) -> usize {
        self.regrasps.len()
    }
}

/// The regrasps among `segments` (each contact-making segment), read against `paths`.
pub fn regrasps(segments: &[SegmentRecord], paths: &[DyadicPlan]) -> Vec<Regrasp> {
    segments
        .iter()
        .filter(|s| s.kind == PrimitiveKind::CntSw2Cnt.name())
        .filter_map(|s| {
            let steps = &paths.get(s.search)?.steps;
            let (before, after) = (steps.get(s.from_step)?, steps.get(s.to_step)?);
            Some(Regrasp {
                hand: s.hand,
                segment: s.index,
                t: s.end_s,
                phi: after.phi,
                from: [before.left.index, before.right.index],
                to: [after.left.index, after.right.index],
            })
        })
        .collect()
}

/// Turns the planner's segment result into the run's record; `start_s` is where it begins in
/// the joined plan. The plan is verified again, independently of the planner's own check.
pub fn record_segment(inputs: &PlanInputs, result: &SegmentResult, start_s: f64) -> SegmentRecord {
    let primitive = result.segment.primitive;
    let active = primitive.patterns().map(|p| p != HandPattern::Idle);
    let verified = verify(&result.plan, &inputs.object, &inputs.partner, active)
        .check(&inputs.config.tolerances)
        .is_ok();
    SegmentRecord {
        index: result.index,
        kind: primitive.kind.name(),
        hand: primitive.hand.name(),
        converged: result.status == SegmentStatus::Converged,
        fallback_reason: match &result.status {
            SegmentStatus::Converged => None,
            SegmentStatus::Fallback { reason } => Some(reason.clone()),
        },
        verified,
        iterations: result.iterations,
        search: result.segment.search,
        solve_s: result.solver_time.as_secs_f64(),
        elapsed_s: result.elapsed.as_secs_f64(),
        from_step: result.segment.from_step,
        to_step: result.segment.to_step,
        goal_phi: result.segment.goal_phi,
        start_s,
        end_s: start_s + result.plan.duration(),
        plan: result.plan.clone(),
    }
}

/// True if the last knot of `plan` is at `goal` within the tolerances.
pub fn ends_at(plan: &Plan, goal: &PlanarPose, orientation_tol: f64, position_tol: f64) -> bool {
    plan.knots.last().is_some_and(|k| {
        (k.pose.phi - goal.phi).abs() <= orientation_tol
            && (k.pose.x - goal.x).hypot(k.pose.z - goal.z) <= position_tol
    })
}

/// Builds the bilevel loop's primitives for `inputs`, as the planner does once at start-up.
pub fn prepare_library(inputs: &PlanInputs) -> Result<PrimitiveLibrary, PlanningError> {
    let mut library = PrimitiveLibrary::new();
    library
        .prepare(inputs.config.settings, &inputs.object, &inputs.partner)
        .map_err(|e| PlanningError::Planner(e.into()))?;
    Ok(library)
}

/// Plans `inputs` on the primitives of `library`, streaming and timing every segment, and
/// joins the segments. `library` gets its primitives back (with any the stream had to build)
/// unless the outer level fails before the first segment.
pub fn run_inputs(
    inputs: &PlanInputs,
    library: &mut PrimitiveLibrary,
) -> Result<PlanRun, PlanningError> {
    let begun = Instant::now();
    let built_before = library.build_time();
    let mut stream = dcm_planner::plan_with(
        &inputs.object,
        &inputs.partner,
        inputs.config.clone(),
        &inputs.task,
        std::mem::take(library),
    )?;
    stream.set_goal_position([inputs.goal.x, inputs.goal.z])?;
    let search_s = begun.elapsed().as_secs_f64();
    let mut records = Vec::new();
    let mut plans = Vec::new();
    let mut first_segment = None;
    let mut end_s = 0.0;
    for result in stream.by_ref() {
        let result = result?;
        first_segment.get_or_insert_with(|| begun.elapsed());
        let record = record_segment(inputs, &result, end_s);
        end_s = record.end_s;
        records.push(record);
        plans.push(result.plan);
    }
    let full_path = begun.elapsed();
    let first_segment = first_segment.ok_or(PlanningError::Empty)?;
    let plan = concatenate(&plans, JOIN_TOLERANCE).map_err(PlanningError::Join)?;
    let reaches_goal = ends_at(
        &plan,
        &inputs.goal,
        inputs.orientation_tol,
        inputs.position_tol,
    );
    let success = reaches_goal && records.iter().all(|r| r.converged && r.verified);
    let paths = stream.paths().to_vec();
    let explored_nodes = stream.explored_nodes();
    let searches = stream.searches();
    *library = stream.into_library();
    let build_s = (library.build_time() - built_before).as_secs_f64();
    Ok(PlanRun {
        regrasps: regrasps(&records, &paths),
        goal: inputs.goal,
        start_contacts: inputs.task.start_contacts,
        explored_nodes,
        searches,
        inner_s: records.iter().map(|r| r.solve_s).sum(),
        plan,
        paths,
        segments: records,
        search_s,
        build_s,
        first_segment_s: first_segment.as_secs_f64(),
        full_path_s: full_path.as_secs_f64(),
        reaches_goal,
        success,
    })
}

/// Grid spacing of the robot's workspace export that scenarios are checked against (m): twice
/// the export's default, a quarter of the grid points, as the check runs before every run's
/// processes start; the hulls are grown by this spacing, so nothing reachable is refused.
pub const WORKSPACE_SPACING: f64 = 0.08;

/// The robot's workspace export that scenarios are checked against:
/// [`dcm_robot::hand_workspaces`] at the home stance (the base held where it stands), palms
/// facing the object's nominal centre ([`dcm_robot::WorkspaceOptions`]'s defaults), on a grid
/// of [`WORKSPACE_SPACING`]. Computed once per process.
pub fn robot_workspaces() -> Result<&'static [HandWorkspace; 2], RobotError> {
    static EXPORT: OnceLock<[HandWorkspace; 2]> = OnceLock::new();
    if let Some(export) = EXPORT.get() {
        return Ok(export);
    }
    let robot = dcm_robot::RobotModel::from_urdf_str(dcm_robot::BUNDLED_URDF)?;
    let ik = dcm_robot::WholeBodyIk::new(&robot, dcm_robot::IkConfig::default())?;
    let options = dcm_robot::WorkspaceOptions {
        spacing: WORKSPACE_SPACING,
        ..dcm_robot::WorkspaceOptions::default()
    };
    let export = dcm_robot::hand_workspaces(&ik, &options)?;
    Ok(EXPORT.get_or_init(|| export))
}

/// Why a scenario's goal cannot be held by the robot.
#[derive(Debug, thiserror::Error)]
pub enum ReachError {
    /// The object or its contact set could not be built.
    #[error("the object's contacts: {0}")]
    Contacts(String),
    /// At the goal `field` (a dotted scenario key), no contact pair is within the hands' reach.
    #[error(
        "{field}: at [{x:.3} m, {z:.3} m, {phi_deg:.1} deg] no pair of the object's {contacts} \
         contacts per hand lies within the hands' workspaces ({limits})"
    )]
    Unreachable {
        field: String,
        x: f64,
        z: f64,
        phi_deg: f64,
        contacts: usize,
        /// The hulls as checked, e.g. `left y [0.00, 0.72] m, z [0.92, 1.76] m; right ...`.
        limits: String,
    },
}

/// Checks that the robot can hold the object at every goal of `scenario` (`goal.pose` and each
/// `partner.change[k].goal`): that some pair of distinct discrete contacts (the outer level's
/// `planner.contacts_per_hand` on the outline) has, at the goal pose, its left contact within
/// the left hand's workspace hull and its right contact within the right's. The world point of
/// contact `c` at the pose `(x, z, phi)` is `(x, z) + R(phi) c` (world y, z). Each hull
/// (`HandWorkspace::hull_y`, `hull_z`: nothing outside it is reachable) is grown by
/// `margin` (m) on every side, the spacing of the grid it was measured on, so a contact the
/// grid passed between two points is not refused.
pub fn goals_in_reach(
    scenario: &Scenario,
    workspaces: &[HandWorkspace; 2],
    margin: f64,
) -> Result<(), ReachError> {
    let object = object(scenario).map_err(|e| ReachError::Contacts(e.to_string()))?;
    let count = scenario.planner.contacts_per_hand;
    let set = ContactSet::for_shape(&object.description().shape, object.outline(), count)
        .map_err(|e| ReachError::Contacts(e.to_string()))?;
    let within = |w: &HandWorkspace, p: [f64; 2]| {
        (w.hull_y[0] - margin..=w.hull_y[1] + margin).contains(&p[0])
            && (w.hull_z[0] - margin..=w.hull_z[1] + margin).contains(&p[1])
    };
    let goals = std::iter::once(("goal.pose".to_owned(), scenario.goal)).chain(
        scenario
            .partner
            .changes
            .iter()
            .enumerate()
            .map(|(k, c)| (format!("partner.change[{k}].goal"), c.goal)),
    );
    for (field, goal) in goals {
        let points: Vec<[f64; 2]> = set
            .iter()
            .map(|c| {
                let p = rotate(goal.phi, c.point);
                [goal.x + p.x, goal.z + p.y]
            })
            .collect();
        let held = |w: &HandWorkspace| -> Vec<usize> {
            (0..points.len())
                .filter(|&k| within(w, points[k]))
                .collect()
        };
        let (left, right) = (held(&workspaces[0]), held(&workspaces[1]));
        let pair = left.iter().any(|l| right.iter().any(|r| l != r));
        if !pair {
            let limits = [("left", &workspaces[0]), ("right", &workspaces[1])]
                .map(|(name, w)| {
                    format!(
                        "{name} y [{:.2}, {:.2}] m, z [{:.2}, {:.2}] m",
                        w.hull_y[0] - margin,
                        w.hull_y[1] + margin,
                        w.hull_z[0] - margin,
                        w.hull_z[1] + margin
                    )
                })
                .join("; ");
            return Err(ReachError::Unreachable {
                field,
                x: goal.x,
                z: goal.z,
                phi_deg: goal.phi.to_degrees(),
                contacts: count,
                limits,
            });
        }
    }
    Ok(())
}

/// Plans `scenario` like the planner node: the primitives built first (see [`run_inputs`]).
pub fn run_plan(scenario: &Scenario) -> Result<PlanRun, PlanningError> {
    let inputs = inputs(scenario)?;
    let mut library = prepare_library(&inputs)?;
    let start_up = library.build_time();
    let mut run = run_inputs(&inputs, &mut library)?;
    run.build_s += start_up.as_secs_f64();
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// box_90deg as its planner saw it at 12.5 s of a run (`--latency fixed:50`): the first
    /// plan ended 7.5 cm and 9 deg short of the goal, the box drifted 5.6 cm toward the left
    /// arm, the hands holding it at the contacts the plan had landed them on.
    fn drifted_box() -> (Scenario, [f64; 2]) {
        let mut scenario = Scenario::from_str(
            include_str!("../../../scenarios/box_90deg.toml"),
            "box_90deg.toml",
        )
        .unwrap();
        scenario.start = PlanarPose {
            x: 0.0559,
            z: 1.0802,
            phi: 1.4096,
        };
        (scenario, [-0.620, std::f64::consts::PI])
    }

    #[test]
    fn a_plan_made_while_the_hands_hold_starts_from_the_held_contacts() {
        let (scenario, held) = drifted_box();
        let inputs = held_inputs(&scenario, held).unwrap();
        let set = ContactSet::for_shape(
            &inputs.object.description().shape,
            inputs.object.outline(),
            scenario.planner.contacts_per_hand,
        )
        .unwrap();
        for (h, beta) in held.into_iter().enumerate() {
            let contact = set.get(inputs.task.start_contacts[h]).unwrap();
            let off = (contact.beta - beta).rem_euclid(TAU);
            assert!(off.min(TAU - off) < 0.2, "hand {h}: {contact:?} for {beta}");
        }
        // At the measured centre the right hand's contact lies outside its reach box; the outer
        // level plans about the goal position, where the plan carries the box back to.
        let at_start = planner_config(&scenario, &inputs.object, dyadic_params(&scenario));
        assert!(!has_path(
            &inputs.object,
            &inputs.partner,
            &at_start,
            &inputs.task
        ));
        assert_eq!(
            inputs.config.search.centre,
            [scenario.goal.x, scenario.goal.z]
        );
        assert!(has_path(
            &inputs.object,
            &inputs.partner,
            &inputs.config,
            &inputs.task
        ));
        // Chosen afresh, the start contacts would be others: both hands would jump.
        let fresh = inputs_with(&scenario, start_contacts).unwrap();
        assert_ne!(fresh.task.start_contacts, inputs.task.start_contacts);
    }

    #[test]
    fn held_contacts_without_a_path_fail_the_plan_rather_than_move_the_hands() {
        let (scenario, _) = drifted_box();
        // Both hands on the right side face: rule 1 holds at no orientation.
        let crossed = [std::f64::consts::PI, std::f64::consts::PI];
        let error = held_inputs(&scenario, crossed).unwrap_err();
        assert!(
            matches!(error, PlanningError::NoPathFromHeld { .. }),
            "{error}"
        );
        assert!(error.to_string().contains("the hands keep them"), "{error}");
    }
}

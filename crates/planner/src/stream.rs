//! Solving the segments in order (the inner level of eq. 9e, one segment at a time) and closing
//! the bilevel loop (Sec. V): a [`SegmentStream`] is an iterator that solves the next segment
//! only when asked, so the first segment is available as soon as it is solved (receding
//! horizon) and the rest follow.
//!
//! Each segment's HOLM task starts from the state the previous segment actually reached (pose,
//! velocity and each hand's contact or swing position) and aims at the discrete target pose at
//! rest, within the goal band. The hand that makes contact in a Cnt&Sw2Cnt segment lands on the
//! discrete target contact (or within [`PlannerConfig::landing_window`] of it).
//!
//! The sliding window: a regrasp (Cnt&Cnt2Sw then Cnt&Sw2Cnt) is solved as a pair before its
//! first half is handed out, so that a regrasp the inner level cannot realize is known while
//! the hands are still both in contact at the node it started from. Then, and when a converged
//! segment ends nearer another discrete contact than planned, the outer level searches again
//! from the node actually reached (see [`SegmentStream::reached_node`] for the rounding rule),
//! without the infeasible transition, and the new segments replace the rest of the old path.
//! Only when no such path exists does the interpolated fallback stand in.

use std::time::{Duration, Instant};

use dcm_holm::{
    Corridor, GoalTolerance, HandPattern, HandStart, Primitive, PrimitiveKind, Report, Settings,
    Task, Tolerances, verify,
};
use dcm_model::{PartnerModel, Phase, Plan, Pose, RigidObject, STANDARD_GRAVITY, Velocity};
use dcm_nlp::{HessianMode, IpoptSolver, SolveStatus};
use dcm_search::{
    ContactSet, DyadicParams, DyadicPlan, DyadicState, DyadicTask, PlanError, SearchError,
    nearest_grid_index, plan_path_avoiding,
};

use crate::error::PlannerError;
use crate::fallback::fallback_plan;
use crate::library::PrimitiveLibrary;
use crate::segment::{HandState, Segment, aim_at_exact_goal, nearest_branch, segments_with_runs};

/// Everything the loop needs besides object, partner and task.
#[derive(Debug, Clone)]
pub struct PlannerConfig {
    /// The outer level's rules and discretization.
    pub search: DyadicParams,
    /// The inner level's structure and limits.
    pub settings: Settings,
    /// The band each segment's end must reach around its discrete target (eq. 13).
    pub goal_tolerance: GoalTolerance,
    /// Time bound of a segment without swing (s).
    pub contact_segment_time: f64,
    /// Time bound of a segment with a swing phase (s).
    pub swing_segment_time: f64,
    /// Clearance of a fallback swing above the surface (m).
    pub swing_clearance: f64,
    /// What a converged segment must meet in the independent verifier.
    pub tolerances: Tolerances,
    /// The IPOPT solver.
    pub solver: IpoptSolver,
    /// Start IPOPT from the quintic interpolation of the discrete segment (Sec. V-A: the outer
    /// level supplies the initial guess) instead of HOLM's zero point.
    pub seed_with_interpolation: bool,
    /// Give the outer level the inner level's partner (see [`outer_params`]): the partner's
    /// torque is a load, and what the partner adds while one hand swings is what its springs
    /// give within the goal band. Off: the outer level's own rules as configured.
    pub match_partner_model: bool,
    /// How far (rad) a making-contact hand may land from its discrete target contact; the
    /// inner level chooses within it, and landing nearer another discrete contact triggers a
    /// re-search. 0 = exactly on the target.
    pub landing_window: f64,
    /// Solve a regrasp's two halves before handing out the first, so that a regrasp the inner
    /// level cannot complete is searched around while both hands are still in contact. The
    /// price: a regrasp's first half comes out after both solves. Off: each half is handed out
    /// as soon as it is solved, and a failing second half can only fall back.
    pub solve_regrasp_pairs: bool,
    /// Most orientation steps one Cnt&Cnt segment turns (see [`segments_with_runs`]).
    pub max_rotation_steps: usize,
    /// Most outer-level searches one stream runs (first search, re-searches and replans), so
    /// that a loop of infeasible transitions ends.
    pub max_searches: usize,
}

impl PlannerConfig {
    /// A configuration consistent with the outer level's `search` parameters for `object`:
    /// the per-coefficient push bound of HOLM is the outer level's largest push per hand
    /// (rules 3-5), the workspace box is centred on the object's nominal position, each hand
    /// keeps to its reach box of the outer level (eq. 14 per arm, at every knot, swing
    /// included), the time bounds are [`CONTACT_SEGMENT_TIME`] and [`SWING_SEGMENT_TIME`], and
    /// the object keeps to a corridor around each segment (see [`Corridor`]): 0.1 m, about a
    /// third of the box's width, and one orientation step, the resolution at which the outer
    /// level checked its rules.
    pub fn for_object(object: &RigidObject, search: DyadicParams) -> Self {
        let weight = object.description().mass * STANDARD_GRAVITY;
        let [cx, cz] = search.centre;
        let hand_workspaces = search
            .hand_limits
            .map(|limits| [limits.left, limits.right].map(|b| [b.y[0], b.y[1], b.z[0], b.z[1]]));
        let settings = Settings {
            workspace: [cx - 1.5, cx + 1.5, cz - 1.5, cz + 1.5],
            max_cone_coefficient: search.max_push_per_weight * weight,
            hand_workspaces,
            corridor: Some(Corridor {
                position: 0.1,
                angle: search.phi_step,
            }),
            ..Settings::default()
        };
        Self {
            contact_segment_time: CONTACT_SEGMENT_TIME,
            swing_segment_time: SWING_SEGMENT_TIME,
            swing_clearance: search.swing_clearance,
            search,
            settings,
            goal_tolerance: GoalTolerance::default(),
            tolerances: Tolerances::default(),
            solver: segment_solver(),
            seed_with_interpolation: true,
            match_partner_model: true,
            landing_window: 0.0,
            solve_regrasp_pairs: true,
            max_rotation_steps: 2,
            max_searches: 16,
        }
    }
}

/// Time bound (s) of a segment without swing. Shorter than the paper's two phases of 3.5 s
/// because of the trapezoidal step: 12 intervals over 7 s are 0.58 s steps, too coarse for the
/// partner's translational spring (K = 500 N/m on the 10 kg box: period 0.89 s), and Cnt&Cnt
/// segments of 60-150 deg re-integrated 11-17 mm off (the verifier accepts 10 mm). With 3 s
/// (0.25 s steps) every segment of the box tasks passed.
pub const CONTACT_SEGMENT_TIME: f64 = 3.0;

/// Time bound (s) of a segment with a swing phase (the paper: 3.5 + 6.5 s); see
/// [`CONTACT_SEGMENT_TIME`] for why it is shorter.
pub const SWING_SEGMENT_TIME: f64 = 5.0;

/// The outer level's parameters for `partner`: `config.search`, with both-hands regrasps off
/// (no HOLM primitive lacks an agent contact, Sec. V-B) and, if
/// [`PlannerConfig::match_partner_model`], the partner rules made to match the inner level's
/// partner (eq. 27):
/// - the partner's torque `K_phi (phi*_p - phi)` is a load the hands must resist (with both
///   hands, and with one: the holding hand's pivot torque must cancel it);
/// - while one hand swings, the partner may add `min(K_x, K_z)` times half the corridor's
///   position margin ([`Settings::corridor`]; twice the goal band without one) of force beyond
///   its value at the nominal pose: its springs give that force only through an excursion of
///   the object, which, starting at rest, swings out to twice the equilibrium offset and back
///   (how the inner level completes a regrasp where it started), and the excursion must stay
///   in the corridor. Measured: every one of 683 segments of 54 follower tasks converged;
/// - a single-hand hold may leave only `K_phi` times the goal band's angle of torque
///   unbalanced, what the spring gives with the object at the band's edge. The same excursion
///   argument for the rotation (`K_phi` times half the corridor's angle) let through regrasps
///   IPOPT found infeasible (2-3 of 5 segments converged on 30 deg tasks with `K_phi = 15`):
///   the rotational and translational oscillations (1.08 s and 0.89 s on the box) do not
///   close together within one swing.
///
/// Each is only lowered, never raised above the configured value. Without this the outer level
/// plans regrasps the inner level cannot hold (with a partner leading by 90 deg at
/// `K_phi = 15`, one hand at the box's bottom must resist 23.6 N m), and with a passive
/// partner (`K_phi = 0`) every single-hand hold must balance the torque exactly.
pub fn outer_params(
    config: &PlannerConfig,
    object: &RigidObject,
    partner: &PartnerModel,
) -> DyadicParams {
    let mut params = config.search.clone();
    params.allow_both_regrasp = false;
    if config.match_partner_model {
        let weight = object.description().mass * STANDARD_GRAVITY;
        let position = config
            .settings
            .corridor
            .map_or(2.0 * config.goal_tolerance.position, |c| c.position);
        let translational = partner.stiffness[0].min(partner.stiffness[1]);
        params.partner_torque_load = true;
        params.max_assist_per_weight = params
            .max_assist_per_weight
            .min(translational * 0.5 * position / weight);
        params.max_pivot_lever = params
            .max_pivot_lever
            .min(partner.stiffness[2] * config.goal_tolerance.angle / weight);
    }
    params
}

/// The solver of every segment: the inner level's strict solver
/// ([`dcm_holm::settings::strict_solver`]) with the exact Hessian, so that a converged segment
/// passes the independent verifier's friction-cone check to 1e-6 N.
pub fn segment_solver() -> IpoptSolver {
    dcm_holm::settings::strict_solver(HessianMode::Exact)
}

/// How a segment was obtained.
#[derive(Debug, Clone, PartialEq)]
pub enum SegmentStatus {
    /// IPOPT converged and the plan passed the verifier.
    Converged,
    /// The interpolated segment replaced the optimization; `reason` says why.
    Fallback { reason: String },
}

/// One solved (or interpolated) segment.
#[derive(Debug, Clone)]
pub struct SegmentResult {
    /// Position in the stream's segment list ([`SegmentStream::segments`]).
    pub index: usize,
    /// The segment and its primitive.
    pub segment: Segment,
    /// The segment's plan, times from 0.
    pub plan: Plan,
    /// Converged or fallback.
    pub status: SegmentStatus,
    /// IPOPT's status of the attempt.
    pub ipopt_status: SolveStatus,
    /// IPOPT iterations of the attempt.
    pub iterations: usize,
    /// Wall time of the IPOPT call.
    pub solver_time: Duration,
    /// Wall time of the whole step (task set-up, solve, verification, fallback; for the first
    /// half of a regrasp also the second half, and any re-search and rejected attempts).
    pub elapsed: Duration,
    /// The verifier's measures of the optimized plan (also for a rejected one).
    pub report: Report,
    /// The discrete contacts nearest the hands in contact at the segment's end
    /// (`None` for a swinging hand).
    pub reached_contacts: [Option<usize>; 2],
    /// True if a hand in contact ended nearer another discrete contact than the target: the
    /// structure of the motion changed, and the stream searched again from there.
    pub structure_changed: bool,
}

impl SegmentResult {
    /// True if the plan is the interpolated fallback.
    pub fn is_fallback(&self) -> bool {
        matches!(self.status, SegmentStatus::Fallback { .. })
    }
}

/// The continuous state at a segment boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Reached {
    pose: Pose<f64>,
    velocity: Velocity<f64>,
    pub(crate) hands: [HandState; 2],
}

impl Reached {
    /// The last knot of `plan`.
    pub(crate) fn end_of(plan: &Plan) -> Result<Self, PlannerError> {
        let last = plan
            .knots
            .last()
            .ok_or_else(|| PlannerError::InvalidInput {
                what: "segment plan",
                reason: "no knots".into(),
            })?;
        let hand = |e: &dcm_model::EndEffector| match e.phase {
            Phase::Contact | Phase::PreContact => HandState::Contact {
                beta: e.contact.beta,
            },
            Phase::Swing => HandState::Swing { contact: e.contact },
        };
        Ok(Self {
            pose: last.pose,
            velocity: last.velocity,
            hands: [hand(&last.left), hand(&last.right)],
        })
    }

    /// Both hands' contact angles, if both are in contact.
    fn contact_angles(&self) -> Option<[f64; 2]> {
        match self.hands {
            [
                HandState::Contact { beta: l },
                HandState::Contact { beta: r },
            ] => Some([l, r]),
            _ => None,
        }
    }
}

/// The segments of the task, solved in order on demand, re-searched when the inner level
/// changes the structure, and replanned on request.
#[derive(Debug)]
pub struct SegmentStream {
    object: RigidObject,
    partner: PartnerModel,
    config: PlannerConfig,
    contacts: ContactSet,
    /// The task's goal orientation (rad), not necessarily on the grid.
    goal_phi: f64,
    /// The task's goal position of the CoM in the plane (m); the search's centre unless set.
    goal_position: [f64; 2],
    /// Orientation and position where the nominal translation line starts: the task's start,
    /// or the nominal point at the orientation reached when the goal last changed.
    nominal_origin: (f64, [f64; 2]),
    goal_contacts: Option<[usize; 2]>,
    /// Every discrete path searched, the current one last.
    paths: Vec<DyadicPlan>,
    /// Every segment handed out, then the ones still to come.
    segments: Vec<Segment>,
    next: usize,
    /// The second half of a regrasp, solved together with the first.
    buffered: Option<SegmentResult>,
    /// After the last solved segment.
    state: Reached,
    /// After the last segment handed out.
    yielded: Reached,
    time: f64,
    forbidden: Vec<(DyadicState, DyadicState)>,
    explored: usize,
    re_searches: usize,
    rejected: usize,
    primitives: PrimitiveLibrary,
    failed: bool,
}

/// Runs the outer level for `task` and returns the stream of its segments (nothing of the
/// inner level is solved yet). The task's start and goal orientations need not lie on the
/// grid: the search runs between the nearest grid orientations, the first segment leaves from
/// the exact start and the last rotation aims at the exact goal.
pub fn plan(
    object: &RigidObject,
    partner: &PartnerModel,
    config: PlannerConfig,
    task: &DyadicTask,
) -> Result<SegmentStream, PlannerError> {
    plan_with(object, partner, config, task, PrimitiveLibrary::new())
}

/// [`plan`] with primitives built before (e.g. at start-up, or by an earlier stream:
/// [`SegmentStream::into_library`]), so that no segment waits for a build.
pub fn plan_with(
    object: &RigidObject,
    partner: &PartnerModel,
    config: PlannerConfig,
    task: &DyadicTask,
    library: PrimitiveLibrary,
) -> Result<SegmentStream, PlannerError> {
    config.settings.validate()?;
    partner.validate()?;
    let contacts = ContactSet::for_shape(
        &object.description().shape,
        object.outline(),
        config.search.contacts_per_hand,
    )?;
    let count = contacts.len();
    if let Some(bad) = task.start_contacts.iter().find(|&&c| c >= count) {
        return Err(PlanError::ContactIndex { index: *bad, count }.into());
    }
    let [cx, cz] = config.search.centre;
    let beta = |i: usize| contacts.get(i).map_or(0.0, |c| c.beta);
    let start = Reached {
        pose: Pose::new(cx, cz, task.start_phi),
        velocity: Pose::default(),
        hands: task
            .start_contacts
            .map(|c| HandState::Contact { beta: beta(c) }),
    };
    let mut stream = SegmentStream {
        object: object.clone(),
        partner: *partner,
        contacts,
        goal_phi: task.goal_phi,
        goal_position: [cx, cz],
        nominal_origin: (task.start_phi, [cx, cz]),
        goal_contacts: task.goal_contacts,
        paths: Vec::new(),
        segments: Vec::new(),
        next: 0,
        buffered: None,
        state: start,
        yielded: start,
        time: 0.0,
        forbidden: Vec::new(),
        explored: 0,
        re_searches: 0,
        rejected: 0,
        config,
        primitives: library,
        failed: false,
    };
    let phi_index = nearest_grid_index(
        "start orientation",
        task.start_phi,
        stream.config.search.phi_step,
    )?;
    let node = DyadicState::new(
        phi_index,
        task.start_contacts[0] as u16,
        task.start_contacts[1] as u16,
    );
    stream.search_from(node, 0)?;
    Ok(stream)
}

impl SegmentStream {
    /// The built primitives, for the next stream ([`plan_with`]).
    pub fn into_library(self) -> PrimitiveLibrary {
        self.primitives
    }

    /// The outer level's current discrete path (the latest search).
    pub fn path(&self) -> &DyadicPlan {
        self.paths
            .last()
            .expect("a stream is built with its first search")
    }

    /// Every discrete path searched, in order; [`Segment::search`] indexes into it.
    pub fn paths(&self) -> &[DyadicPlan] {
        &self.paths
    }

    /// Segments not handed out yet.
    pub fn remaining(&self) -> usize {
        self.segments.len() - self.next + usize::from(self.buffered.is_some())
    }

    /// Every segment handed out, then those still to come of the current path.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Plan time (s) at the end of the segments handed out so far.
    pub fn time_reached(&self) -> f64 {
        self.time
    }

    /// Nodes the outer level expanded, over every search of the stream.
    pub fn explored_nodes(&self) -> usize {
        self.explored
    }

    /// Outer-level searches run: the first, every re-search and every replan.
    pub fn searches(&self) -> usize {
        self.paths.len()
    }

    /// Re-searches the inner level caused (infeasible transitions, changed contacts).
    pub fn re_searches(&self) -> usize {
        self.re_searches
    }

    /// Segment solves whose plan was discarded because the transition proved infeasible and a
    /// re-search found another way.
    pub fn rejected_attempts(&self) -> usize {
        self.rejected
    }

    /// The partner model the stream plans with.
    pub fn partner(&self) -> &PartnerModel {
        &self.partner
    }

    /// Replans from the state the stream reached at the end of the last segment it handed out,
    /// toward `goal_phi` with `partner`, and hands out the new segments next (Sec. VIII-B3).
    ///
    /// That state is a segment boundary, nearly at rest (within the goal band). When the caller
    /// has already taken the segments up to at least `t + latency` (the time of the goal change
    /// plus the time replanning takes), it is the state the robot will be in when the new plan
    /// takes over: executing the segments taken while replanning runs hides the latency, and
    /// the new plan starts exactly where they end, so the joined plan has no jump in pose,
    /// velocity or contacts.
    ///
    /// If both hands are in contact there, the outer level searches from the node reached (see
    /// [`Self::reached_node`]). If a hand is swinging (the last segment handed out broke a
    /// contact), the regrasp's second half is solved anew with the new partner first and the
    /// search starts from its discrete target node.
    pub fn replan(&mut self, goal_phi: f64, partner: PartnerModel) -> Result<(), PlannerError> {
        partner.validate()?;
        if !goal_phi.is_finite() {
            return Err(PlannerError::InvalidInput {
                what: "goal orientation",
                reason: format!("{goal_phi} is not finite"),
            });
        }
        if self.buffered.take().is_some() {
            self.next -= 1;
        }
        self.state = self.yielded;
        let phi = self.state.pose.phi;
        self.nominal_origin = (phi, self.nominal_position(phi));
        self.partner = partner;
        self.goal_phi = goal_phi;
        self.goal_contacts = None;
        // Infeasibility was found under the old partner.
        self.forbidden.clear();
        self.failed = false;
        if self.state.contact_angles().is_some() {
            let node = self.reached_node()?;
            self.search_from(node, 0)
        } else {
            let pending = self
                .segments
                .get(self.next)
                .filter(|s| s.primitive.kind == PrimitiveKind::CntSw2Cnt)
                .copied()
                .ok_or_else(|| PlannerError::NoDiscreteStart {
                    reason: "a hand swings but no contact-making segment follows".into(),
                })?;
            let node = self.paths[pending.search].steps[pending.to_step].state;
            self.search_from(node, 1)
        }
    }

    /// The discrete node of the state reached: the nearest grid orientation, each hand's
    /// contact the nearest discrete contact. Only if both hands are in contact and the node
    /// passes the outer level's state rules; otherwise there is no node to search from (a
    /// re-search is skipped, a replan fails with [`PlannerError::NoDiscreteStart`]). Where the
    /// object is off the grid and the path searched from the node begins with a regrasp, a
    /// rotation to the grid comes first.
    pub fn reached_node(&self) -> Result<DyadicState, PlannerError> {
        let no = |reason: String| PlannerError::NoDiscreteStart { reason };
        let [left, right] = self
            .state
            .contact_angles()
            .ok_or_else(|| no("a hand is not in contact".into()))?;
        let index = nearest_grid_index(
            "orientation reached",
            self.state.pose.phi,
            self.config.search.phi_step,
        )?;
        let node = DyadicState::new(
            index,
            self.contacts.nearest(left) as u16,
            self.contacts.nearest(right) as u16,
        );
        let params = outer_params(&self.config, &self.object, &self.partner);
        let task = DyadicTask {
            start_phi: f64::from(index) * params.phi_step,
            start_contacts: [usize::from(node.left), usize::from(node.right)],
            goal_phi: f64::from(index) * params.phi_step,
            goal_contacts: None,
        };
        let (problem, start) =
            dcm_search::build_problem(&self.object, &self.partner, &params, &task)?;
        problem
            .check_state(&start)
            .map_err(|v| no(format!("node {node:?} breaks a rule: {v}")))?;
        Ok(node)
    }

    /// Searches from `node` to the goal and replaces the segments after the next `keep` ones
    /// still to come by the new path's. The new path's segments leave from the state reached
    /// and its last rotation lands on the exact goal, both of which may be off the grid.
    fn search_from(&mut self, node: DyadicState, keep: usize) -> Result<(), PlannerError> {
        if self.paths.len() >= self.config.max_searches {
            return Err(PlannerError::InvalidInput {
                what: "search budget",
                reason: format!("{} searches already run", self.paths.len()),
            });
        }
        let params = outer_params(&self.config, &self.object, &self.partner);
        let step = params.phi_step;
        let task = DyadicTask {
            start_phi: f64::from(node.phi_index) * step,
            start_contacts: [usize::from(node.left), usize::from(node.right)],
            goal_phi: self.goal_phi,
            goal_contacts: self.goal_contacts,
        };
        let path = match plan_path_avoiding(
            &self.object,
            &self.partner,
            &params,
            &task,
            &self.forbidden,
        ) {
            Ok(path) => path,
            Err(e) => {
                if let PlanError::Search(SearchError::NoPath { explored }) = e {
                    self.explored += explored;
                }
                return Err(e.into());
            }
        };
        self.explored += path.explored;
        let search = self.paths.len();
        let mut new = segments_with_runs(&path, self.config.max_rotation_steps)?;
        for s in &mut new {
            s.search = search;
        }
        if keep == 0 {
            self.leave_from_exact_start(&path, search, &mut new);
        }
        aim_at_exact_goal(&mut new, &path, search, self.goal_phi);
        self.segments.truncate(self.next + keep);
        self.segments.extend(new);
        self.paths.push(path);
        Ok(())
    }

    /// Where the last search's path has no transition (the state already in the goal's discrete
    /// state: a plan made anew 7 cm and 9 deg short of a goal on the grid, or a new goal a few
    /// degrees from the old) and the state is outside the goal band (eq. 13) in position or
    /// orientation, adds one Cnt&Cnt segment with the contacts held that carries the object to
    /// the exact goal. Without it such a plan has no segment. Run when the stream runs out of
    /// segments, so that a start and a goal position set after the search count; once per
    /// search.
    fn carry_to_goal(&mut self) {
        let search = self.paths.len().saturating_sub(1);
        let Some(step) = self.paths.last().and_then(|p| p.steps.last()).copied() else {
            return;
        };
        if self.segments.iter().any(|s| s.search == search) {
            return;
        }
        let [gx, gz] = self.goal_position;
        let pose = self.state.pose;
        let band = self.config.goal_tolerance;
        let off = (pose.x - gx).abs() > band.position
            || (pose.z - gz).abs() > band.position
            || (pose.phi - self.goal_phi).abs() > band.angle;
        if off {
            let at = self.paths[search].steps.len() - 1;
            self.segments.push(Segment {
                primitive: Primitive::new(PrimitiveKind::CntCnt, dcm_holm::Hand::Left),
                from_step: at,
                to_step: at,
                goal_phi: self.goal_phi,
                goal_contacts: [step.left, step.right],
                search,
            });
        }
    }

    /// Where the object is off the grid by more than the goal band's angle (a start or a
    /// replan anywhere) and the path begins with a regrasp, a rotation to the path's first
    /// orientation comes first: the outer level checked the regrasp's one-hand hold there. A
    /// path that begins with a rotation starts it from the exact orientation already.
    fn leave_from_exact_start(&self, path: &DyadicPlan, search: usize, new: &mut Vec<Segment>) {
        let Some(first_step) = path.steps.first() else {
            return;
        };
        let off_grid = (self.state.pose.phi - first_step.phi).abs();
        let rotates_first = new
            .first()
            .is_some_and(|s| s.primitive.kind == PrimitiveKind::CntCnt);
        if off_grid <= self.config.goal_tolerance.angle || rotates_first {
            return;
        }
        new.insert(
            0,
            Segment {
                primitive: Primitive::new(PrimitiveKind::CntCnt, dcm_holm::Hand::Left),
                from_step: 0,
                to_step: 0,
                goal_phi: first_step.phi,
                goal_contacts: [first_step.left, first_step.right],
                search,
            },
        );
    }

    /// Starts the object at `velocity` (`x`, `z` in m/s, `phi` in rad/s) instead of at rest, so
    /// that a plan made while the object moves leaves from its measured state. Only before the
    /// first segment is solved.
    pub fn set_start_velocity(&mut self, velocity: Pose<f64>) -> Result<(), PlannerError> {
        if self.next > 0 || self.buffered.is_some() {
            return Err(PlannerError::InvalidInput {
                what: "start velocity",
                reason: "the stream has solved segments already".into(),
            });
        }
        if let Some(bad) = velocity.to_array().iter().find(|v| !v.is_finite()) {
            return Err(PlannerError::InvalidInput {
                what: "start velocity",
                reason: format!("{bad} is not finite"),
            });
        }
        self.state.velocity = velocity;
        self.yielded.velocity = velocity;
        Ok(())
    }

    /// Starts the object's CoM at `position` (m, in the plane) instead of the search's centre, so
    /// that a plan whose outer level checked its reach rules about another point (the goal's, for
    /// a drifted object) still leaves from the measured position; the nominal translation line
    /// starts there. Only before the first segment is solved.
    pub fn set_start_position(&mut self, position: [f64; 2]) -> Result<(), PlannerError> {
        if self.next > 0 || self.buffered.is_some() {
            return Err(PlannerError::InvalidInput {
                what: "start position",
                reason: "the stream has solved segments already".into(),
            });
        }
        if let Some(bad) = position.iter().find(|v| !v.is_finite()) {
            return Err(PlannerError::InvalidInput {
                what: "start position",
                reason: format!("{bad} is not finite"),
            });
        }
        let [x, z] = position;
        for state in [&mut self.state, &mut self.yielded] {
            state.pose.x = x;
            state.pose.z = z;
        }
        self.nominal_origin.1 = position;
        Ok(())
    }

    /// Moves the object's goal position (the outer level plans orientation and contacts only;
    /// the inner level carries the translation, each segment toward a point on the line to this
    /// goal). It holds for the rest of the stream, across replans.
    pub fn set_goal_position(&mut self, position: [f64; 2]) -> Result<(), PlannerError> {
        if let Some(bad) = position.iter().find(|v| !v.is_finite()) {
            return Err(PlannerError::InvalidInput {
                what: "goal position",
                reason: format!("{bad} is not finite"),
            });
        }
        self.goal_position = position;
        Ok(())
    }

    /// Where `segment` should leave the CoM: on the nominal line from where the stream (or the
    /// last replan) began to the goal position, at the fraction of the rotation the segment's
    /// target orientation has covered. A regrasp holds the position, the last rotation ends at
    /// the goal, a task without rotation translates in its one segment, and drift of the reached
    /// state is pulled back to the line rather than carried on.
    fn segment_goal_position(&self, segment: &Segment) -> [f64; 2] {
        self.nominal_position(segment.goal_phi)
    }

    /// The point of the nominal translation line at orientation `phi`.
    fn nominal_position(&self, phi: f64) -> [f64; 2] {
        let (phi0, p0) = self.nominal_origin;
        let span = self.goal_phi - phi0;
        let share = if span.abs() < 1e-9 {
            1.0
        } else {
            ((phi - phi0) / span).clamp(0.0, 1.0)
        };
        [0, 1].map(|i| p0[i] + share * (self.goal_position[i] - p0[i]))
    }

    /// The segment's HOLM task from the current (reached) state.
    fn task(&self, segment: &Segment) -> Task {
        let [cx, cz] = self.segment_goal_position(segment);
        let hands = self.state.hands.map(|h| match h {
            HandState::Contact { beta } => HandStart::Contact { beta },
            HandState::Swing { contact } => HandStart::Swing { contact },
        });
        let swings = (0..2).any(|p| segment.primitive.phase_has_swing(p));
        Task {
            object: self.object.description().clone(),
            start: self.state.pose,
            start_velocity: self.state.velocity,
            goal: Pose::new(cx, cz, segment.goal_phi),
            goal_velocity: Pose::default(),
            partner: self.partner,
            hands,
            total_time: if swings {
                self.config.swing_segment_time
            } else {
                self.config.contact_segment_time
            },
            goal_tolerance: self.config.goal_tolerance,
        }
    }

    /// The contact angle the changing hand aims at, on the branch nearest where it is.
    fn target(&self, segment: &Segment) -> f64 {
        let h = segment.primitive.hand.index();
        nearest_branch(segment.goal_contacts[h].beta, self.state.hands[h].beta())
    }

    /// Solves segment `index` from the current state and advances the state to its end.
    fn solve_segment(&mut self, index: usize) -> Result<SegmentResult, PlannerError> {
        let begun = Instant::now();
        let segment = self.segments[index];
        let primitive = segment.primitive;
        let task = self.task(&segment);
        let target = self.target(&segment);
        let holm = self
            .primitives
            .primitive(primitive, self.config.settings, &task)?;
        if primitive.kind == PrimitiveKind::CntSw2Cnt {
            let w = self.config.landing_window;
            holm.free_contact(primitive.hand, target - w, target + w)?;
        }
        let interpolated = fallback_plan(
            &self.object,
            primitive,
            &self.config.settings,
            (self.state.pose, self.state.velocity),
            task.goal,
            self.state.hands,
            target,
            self.config.swing_clearance,
        )?;
        if self.config.seed_with_interpolation {
            holm.seed_from_plan(&interpolated)?;
        }
        let outcome = holm.solve(&self.config.solver)?;
        let active = primitive.patterns().map(|p| p != HandPattern::Idle);
        let report = verify(&outcome.plan, &self.object, &self.partner, active);
        let rejection = if outcome.converged() {
            report.check(&self.config.tolerances).err()
        } else {
            Some(format!(
                "IPOPT {:?}{}",
                outcome.status,
                outcome
                    .worst_violation
                    .as_ref()
                    .map(|(n, v)| format!(" ({n} violated by {v:.2e})"))
                    .unwrap_or_default()
            ))
        };
        let (plan, status) = match rejection {
            None => (outcome.plan, SegmentStatus::Converged),
            Some(reason) => (interpolated, SegmentStatus::Fallback { reason }),
        };
        self.state = Reached::end_of(&plan)?;
        let reached_contacts = self.state.hands.map(|h| match h {
            HandState::Contact { beta } => Some(self.contacts.nearest(beta)),
            HandState::Swing { .. } => None,
        });
        let structure_changed = (0..2)
            .any(|h| reached_contacts[h].is_some_and(|c| c != segment.goal_contacts[h].index));
        Ok(SegmentResult {
            index,
            segment,
            plan,
            status,
            ipopt_status: outcome.status,
            iterations: outcome.iterations,
            solver_time: outcome.wall_time,
            elapsed: begun.elapsed(),
            report,
            reached_contacts,
            structure_changed,
        })
    }

    /// The transition a segment realizes first: its start node to the path's next node.
    fn first_transition(&self, segment: &Segment) -> Option<(DyadicState, DyadicState)> {
        let steps = &self.paths[segment.search].steps;
        Some((
            steps.get(segment.from_step)?.state,
            steps.get(segment.from_step + 1)?.state,
        ))
    }

    /// Solves the next segment (a regrasp pair together), re-searching around infeasible
    /// transitions and after changed contacts; `None` at the goal.
    fn step(&mut self) -> Result<Option<SegmentResult>, PlannerError> {
        let begun = Instant::now();
        loop {
            if let Some(result) = self.buffered.take() {
                return Ok(Some(self.hand_out(result)));
            }
            if self.next == self.segments.len() {
                self.carry_to_goal();
            }
            let Some(segment) = self.segments.get(self.next).copied() else {
                return Ok(None);
            };
            let index = self.next;
            let before = self.state;
            let pair = self.config.solve_regrasp_pairs
                && segment.primitive.kind == PrimitiveKind::CntCnt2Sw
                && self
                    .segments
                    .get(index + 1)
                    .is_some_and(|s| s.primitive.kind == PrimitiveKind::CntSw2Cnt);
            let mut first = self.solve_segment(index)?;
            let mut second = None;
            if pair && !first.is_fallback() {
                second = Some(self.solve_segment(index + 1)?);
            }
            let infeasible =
                first.is_fallback() || second.as_ref().is_some_and(|s| s.is_fallback());
            if infeasible
                && before.contact_angles().is_some()
                && let Some(edge) = self.first_transition(&segment)
            {
                let after = self.state;
                self.state = before;
                self.forbidden.push(edge);
                match self
                    .reached_node()
                    .and_then(|node| self.search_from(node, 0))
                {
                    Ok(()) => {
                        self.re_searches += 1;
                        self.rejected += 1;
                        continue;
                    }
                    Err(_) => {
                        self.forbidden.pop();
                        self.state = after;
                    }
                }
            }
            if pair && second.is_none() {
                // The break failed and no other path exists: the pair's second half follows
                // from the fallback's end.
                self.next = index + 1;
            } else {
                self.next = index + 1 + usize::from(pair);
            }
            let last = second.as_ref().unwrap_or(&first);
            if last.structure_changed && !last.is_fallback() {
                // The inner level preferred another contact than the planned transition's:
                // that transition is not offered again, or the re-search could plan it anew
                // and the loop would cycle.
                let planned = self.first_transition(&last.segment);
                self.forbidden.extend(planned);
                match self.reached_node().and_then(|n| self.search_from(n, 0)) {
                    Ok(()) => self.re_searches += 1,
                    Err(_) => {
                        if planned.is_some() {
                            self.forbidden.pop();
                        }
                    }
                }
            }
            first.elapsed = begun.elapsed();
            self.buffered = second;
            return Ok(Some(self.hand_out(first)));
        }
    }

    /// Records `result` as handed out.
    fn hand_out(&mut self, result: SegmentResult) -> SegmentResult {
        self.time += result.plan.duration();
        if let Ok(end) = Reached::end_of(&result.plan) {
            self.yielded = end;
        }
        result
    }
}

impl Iterator for SegmentStream {
    type Item = Result<SegmentResult, PlannerError>;

    /// Solves the next segment; after an error the stream ends (until a replan).
    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        let result = self.step().transpose();
        self.failed = matches!(result, Some(Err(_)));
        result
    }
}

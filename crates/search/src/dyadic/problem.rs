//! The dyadic search problem: successor operator `Gamma` (rules a, b), transition costs and the
//! admissible heuristic of Sec. V-A / VIII.
//!
//! Every rule depends only on the orientation and the contact indices, so the problem tabulates
//! them per orientation in its window (state feasibility per contact pair, single-hand hold per
//! contact, partner-alone hold per orientation). The force rules solve a small balance problem
//! each, so an entry is evaluated when the search first asks for it and kept: a search that
//! explores a few nodes pays for a few orientations, not for the whole window.
//!
//! Costs (the Cartesian movement length, Sec. VIII):
//! - rotation by one step `delta phi` moves both contact points along circular arcs about the
//!   CoM: `delta phi (|p_l| + |p_r|)`; longer rotations are chains of single steps, so every
//!   intermediate orientation is checked (the planner merges consecutive rotations into one
//!   Cnt2Cnt segment);
//! - a regrasp moves the hand along the outline the shorter way, plus backing off and approaching
//!   by the swing clearance: `arc(c, c') + 2 d`; both hands at once cost the sum.
//!
//! Heuristic `h(v) = kappa |phi - phi_goal|` with `kappa` the smallest `|p_l| + |p_r|` over all
//! feasible states of the window. Admissible: only rotations change `phi`, each by `delta phi`
//! at cost `delta phi (|p_l| + |p_r|) >= kappa delta phi` (it starts at a feasible state), and a
//! path must rotate at least `|phi - phi_goal|` in total, so its cost is at least `h`.
//! Consistent: across a rotation `h` changes by `kappa delta phi <=` its cost, across a regrasp
//! not at all, and `h = 0` on goal states. Contacts required at the goal only add cost, so the
//! bound still holds.

use std::collections::HashSet;
use std::sync::OnceLock;

use dcm_model::{FrictionCone, PartnerModel, Pose, RigidObject, Wrench};
use nalgebra::Vector2;

use super::balance::{BalanceScale, PlacedCone};
use super::contacts::ContactSet;
use super::rules::{
    DyadicParams, HoldLimits, Violation, both_hands_balance, force_tolerance, hands_apart,
    held_wrench, held_wrench_with_torque, left_of_right, partner_alone_holds, regrasp_turn_ok,
    single_contact_holds, within_reach,
};
use super::state::DyadicState;
use crate::astar::SearchProblem;
use crate::error::PlanError;

/// The goal set: an orientation index, optionally with both contacts prescribed, and the exact
/// goal orientation, at which a goal state's contacts must pass the state rules too (the inner
/// level's last rotation carries them from the grid orientation there).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DyadicGoal {
    /// Goal orientation index.
    pub phi_index: i32,
    /// `(left, right)` contact indices the goal must have, or `None` for any contacts.
    pub contacts: Option<(u16, u16)>,
    /// The exact goal orientation (rad), near the grid orientation `phi_index`.
    pub phi: f64,
}

/// One contact at one orientation, in the plane.
#[derive(Debug, Clone, Copy)]
struct PlacedContact {
    /// World point (m).
    point: Vector2<f64>,
    /// The cone at the lever arm from the CoM.
    placed: PlacedCone,
}

/// What the rules need of one orientation.
#[derive(Debug, Clone)]
struct Orientation {
    placed: Vec<PlacedContact>,
    /// What both hands supply (rule 4).
    carried: Wrench<f64>,
    /// What a hand holding alone supplies (rules 3, 5).
    required: Wrench<f64>,
}

/// The tabulated dyadic search problem.
#[derive(Debug, Clone)]
pub struct DyadicProblem {
    params: DyadicParams,
    contacts: ContactSet,
    phi_lo: i32,
    phi_hi: i32,
    n: usize,
    /// Per orientation: the contacts placed in the plane and the wrenches the hands supply.
    orientations: Vec<Orientation>,
    /// Per orientation and contact pair: the first violated rule, if any (evaluated on first
    /// use).
    verdict: Vec<OnceLock<Option<Violation>>>,
    /// Per orientation and contact: one hand holds alone (rules 3, 5; evaluated on first use).
    holds_alone: Vec<OnceLock<bool>>,
    hold: HoldLimits,
    scale: BalanceScale,
    /// Per orientation: the partner holds alone.
    partner_alone: Vec<bool>,
    /// Per contact pair: the regrasp turns the normal little enough (rule b).
    turn_ok: Vec<bool>,
    /// Per contact pair: the swing cost of a regrasp between them (m).
    swing_cost: Vec<f64>,
    kappa: f64,
    goal: DyadicGoal,
    /// The contacts placed at the exact goal orientation, and per contact pair its first
    /// violated state rule there (evaluated on first use).
    goal_orientation: Orientation,
    goal_verdict: Vec<OnceLock<Option<Violation>>>,
    /// Transitions the inner level found infeasible: never generated (the sliding window's
    /// re-search, Sec. V).
    forbidden: HashSet<(DyadicState, DyadicState)>,
}

impl DyadicProblem {
    /// Tabulates the rules for orientation indices `phi_window[0]..=phi_window[1]`.
    pub fn new(
        object: &RigidObject,
        partner: &PartnerModel,
        params: DyadicParams,
        phi_window: [i32; 2],
        goal: DyadicGoal,
    ) -> Result<Self, PlanError> {
        params.validate()?;
        partner.validate()?;
        let [phi_lo, phi_hi] = phi_window;
        if phi_lo > phi_hi {
            return Err(PlanError::BadParameter {
                name: "phi_window",
                expected: "ordered [lo, hi]",
                value: f64::from(phi_lo),
            });
        }
        let contacts = ContactSet::for_shape(
            &object.description().shape,
            object.outline(),
            params.contacts_per_hand,
        )?;
        let n = contacts.len();
        let body = object.body();
        let mu = object.friction();
        let max_normal = params.max_push_per_weight * body.weight();
        let tol = force_tolerance(body);
        let hold = HoldLimits {
            max_normal,
            max_assist: params.max_assist_per_weight * body.weight(),
            max_pivot_torque: params.max_pivot_lever * body.weight(),
            tol,
        };
        let longest = contacts.iter().map(|c| c.radius).fold(0.0, f64::max);
        let scale = BalanceScale {
            force: body.weight().max(1.0),
            length: longest,
        };
        let centre = Vector2::new(params.centre[0], params.centre[1]);

        // Both hands: the partner's torque drives the rotation through the node (rule 4). One
        // hand: it holds the object still while the other swings, against that torque too when
        // the planner asks (rules 3, 5).
        let orientation = |phi: f64| {
            let pose = Pose::new(centre.x, centre.y, phi);
            let carried = held_wrench(body, partner, &pose);
            let required = if params.partner_torque_load {
                held_wrench_with_torque(body, partner, &pose)
            } else {
                carried
            };
            let placed = contacts
                .iter()
                .map(|c| {
                    let lever = dcm_model::rotate(phi, c.point);
                    PlacedContact {
                        point: centre + lever,
                        placed: PlacedCone {
                            lever,
                            cone: FrictionCone {
                                normal: dcm_model::rotate(phi, c.normal),
                                tangent: dcm_model::rotate(phi, c.tangent),
                                mu,
                            },
                        },
                    }
                })
                .collect();
            Orientation {
                placed,
                carried,
                required,
            }
        };
        let count = (phi_hi - phi_lo) as usize + 1;
        let orientations: Vec<Orientation> = (phi_lo..=phi_hi)
            .map(|index| orientation(f64::from(index) * params.phi_step))
            .collect();
        let partner_alone = orientations
            .iter()
            .map(|o| partner_alone_holds(&o.required, hold.max_assist, tol))
            .collect();
        let goal_orientation = orientation(goal.phi);

        let mut turn_ok = Vec::with_capacity(n * n);
        let mut swing_cost = Vec::with_capacity(n * n);
        for a in contacts.iter() {
            for b in contacts.iter() {
                turn_ok.push(regrasp_turn_ok(
                    &a.normal,
                    &b.normal,
                    params.max_regrasp_normal_change,
                ));
                let d = (a.arc - b.arc).abs();
                swing_cost.push(d.min(contacts.perimeter() - d) + 2.0 * params.swing_clearance);
            }
        }

        let mut problem = Self {
            params,
            contacts,
            phi_lo,
            phi_hi,
            n,
            verdict: (0..count * n * n).map(|_| OnceLock::new()).collect(),
            holds_alone: (0..count * n).map(|_| OnceLock::new()).collect(),
            orientations,
            hold,
            scale,
            partner_alone,
            turn_ok,
            swing_cost,
            kappa: 0.0,
            goal,
            goal_orientation,
            goal_verdict: (0..n * n).map(|_| OnceLock::new()).collect(),
            forbidden: HashSet::new(),
        };
        problem.kappa = problem.least_feasible_radius_sum();
        Ok(problem)
    }

    /// The heuristic's slope: the least `|p_l| + |p_r|` over the feasible states of the window.
    /// Pairs are tried in order of that sum, so each orientation evaluates the rules only up
    /// to its first feasible pair.
    fn least_feasible_radius_sum(&self) -> f64 {
        let n = self.n;
        let mut pairs: Vec<(f64, usize)> = (0..n * n)
            .map(|k| (self.radius((k / n) as u16) + self.radius((k % n) as u16), k))
            .collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let feasible_min = (0..self.orientations.len())
            .filter_map(|o| {
                pairs
                    .iter()
                    .find(|&&(_, k)| self.pair_verdict(o * n * n + k).is_none())
                    .map(|&(sum, _)| sum)
            })
            .fold(f64::INFINITY, f64::min);
        // No feasible state: any positive bound is admissible (nothing is reachable).
        if feasible_min.is_finite() {
            feasible_min
        } else {
            2.0 * self
                .contacts
                .iter()
                .map(|c| c.radius)
                .fold(f64::INFINITY, f64::min)
        }
    }

    /// The verdict of pair slot `k` (orientation, left, right), evaluated on first use.
    fn pair_verdict(&self, k: usize) -> Option<Violation> {
        let n = self.n;
        *self.verdict[k]
            .get_or_init(|| self.verdict_at(&self.orientations[k / (n * n)], k % (n * n)))
    }

    /// The first state rule contact pair `pair` (left * n + right) breaks at `orientation`.
    fn verdict_at(&self, orientation: &Orientation, pair: usize) -> Option<Violation> {
        state_verdict(
            &orientation.placed[pair / self.n],
            &orientation.placed[pair % self.n],
            &self.params,
            &orientation.carried,
            self.hold.max_normal,
            self.scale,
        )
    }

    /// Whether the contacts of `state` pass the state rules at the exact goal orientation.
    fn feasible_at_exact_goal(&self, state: &DyadicState) -> bool {
        let k = self.pair(state.left, state.right);
        self.goal_verdict[k]
            .get_or_init(|| self.verdict_at(&self.goal_orientation, k))
            .is_none()
    }

    /// Removes the transition `from -> to` from the graph (both directions are kept apart: only
    /// this one is removed). Removing edges keeps the heuristic admissible and consistent.
    pub fn forbid(&mut self, from: DyadicState, to: DyadicState) {
        self.forbidden.insert((from, to));
    }

    /// Pushes `(next, cost)` unless the transition from `state` is forbidden.
    fn offer(
        &self,
        state: &DyadicState,
        next: DyadicState,
        cost: f64,
        out: &mut Vec<(DyadicState, f64)>,
    ) {
        if self.forbidden.is_empty() || !self.forbidden.contains(&(*state, next)) {
            out.push((next, cost));
        }
    }

    /// Whether one hand at `contact` holds the object alone at orientation `phi_index` while
    /// the other swings (rules 3, 5); `None` outside the window or the contact set.
    pub fn single_hand_holds(&self, phi_index: i32, contact: u16) -> Option<bool> {
        let orientation = self.orientation_slot(phi_index)?;
        (usize::from(contact) < self.n).then(|| self.holds_alone(orientation, contact))
    }

    /// The contact locations (shared by both hands).
    pub fn contacts(&self) -> &ContactSet {
        &self.contacts
    }

    /// The parameters the problem was built with.
    pub fn params(&self) -> &DyadicParams {
        &self.params
    }

    /// The goal set.
    pub fn goal(&self) -> DyadicGoal {
        self.goal
    }

    /// The orientation window `[lo, hi]` (indices).
    pub fn phi_window(&self) -> [i32; 2] {
        [self.phi_lo, self.phi_hi]
    }

    /// Orientation of index `phi_index` (rad).
    pub fn phi(&self, phi_index: i32) -> f64 {
        f64::from(phi_index) * self.params.phi_step
    }

    /// The heuristic's slope `kappa`: the least Cartesian movement per radian of rotation (m).
    pub fn min_cost_per_radian(&self) -> f64 {
        self.kappa
    }

    /// Whether `state` satisfies every state rule, or the first rule it breaks.
    pub fn check_state(&self, state: &DyadicState) -> Result<(), Violation> {
        match self.pair_slot(state) {
            None => Err(Violation::OutsideWindow),
            Some(k) => self.pair_verdict(k).map_or(Ok(()), Err),
        }
    }

    fn orientation_slot(&self, phi_index: i32) -> Option<usize> {
        (self.phi_lo..=self.phi_hi)
            .contains(&phi_index)
            .then(|| (phi_index - self.phi_lo) as usize)
    }

    fn pair_slot(&self, state: &DyadicState) -> Option<usize> {
        let (l, r) = (usize::from(state.left), usize::from(state.right));
        if l >= self.n || r >= self.n {
            return None;
        }
        self.orientation_slot(state.phi_index)
            .map(|o| (o * self.n + l) * self.n + r)
    }

    fn feasible(&self, state: &DyadicState) -> bool {
        self.pair_slot(state)
            .is_some_and(|k| self.pair_verdict(k).is_none())
    }

    fn radius(&self, contact: u16) -> f64 {
        self.contacts
            .get(usize::from(contact))
            .map_or(0.0, |c| c.radius)
    }

    fn holds_alone(&self, orientation: usize, contact: u16) -> bool {
        *self.holds_alone[orientation * self.n + usize::from(contact)].get_or_init(|| {
            let o = &self.orientations[orientation];
            single_contact_holds(
                &o.placed[usize::from(contact)].placed,
                &o.required,
                &self.hold,
            )
        })
    }

    fn pair(&self, a: u16, b: u16) -> usize {
        usize::from(a) * self.n + usize::from(b)
    }
}

/// The first state rule the pair `(left, right)` breaks, checked cheapest first.
fn state_verdict(
    left: &PlacedContact,
    right: &PlacedContact,
    params: &DyadicParams,
    required: &dcm_model::Wrench<f64>,
    max_normal: f64,
    scale: BalanceScale,
) -> Option<Violation> {
    if !left_of_right(&left.point, &right.point) {
        return Some(Violation::LeftNotLeftOfRight);
    }
    if !hands_apart(&left.point, &right.point, params.min_hand_distance) {
        return Some(Violation::HandsTooClose);
    }
    let limits = params.hand_limits.as_ref();
    if !within_reach(&left.point, limits.map(|l| &l.left)) {
        return Some(Violation::LeftOutOfReach);
    }
    if !within_reach(&right.point, limits.map(|l| &l.right)) {
        return Some(Violation::RightOutOfReach);
    }
    if !both_hands_balance(&[left.placed, right.placed], required, max_normal, scale) {
        return Some(Violation::NoBalance);
    }
    None
}

impl SearchProblem for DyadicProblem {
    type State = DyadicState;

    /// Successors in a fixed order: rotate -1, +1; regrasp left, right (by target contact);
    /// regrasp both.
    fn successors(&self, state: &DyadicState, out: &mut Vec<(DyadicState, f64)>) {
        if !self.feasible(state) {
            return;
        }
        let Some(orientation) = self.orientation_slot(state.phi_index) else {
            return;
        };
        let (l, r) = (state.left, state.right);

        // Rule a: both hands are in contact at every node, so every node may rotate.
        let rotation = self.params.phi_step * (self.radius(l) + self.radius(r));
        for step in [-1, 1] {
            let next = DyadicState::new(state.phi_index + step, l, r);
            if self.feasible(&next) {
                self.offer(state, next, rotation, out);
            }
        }

        let count = self.n as u16;
        // Rule b, one hand: the other holds alone (rules 3, 5).
        if self.holds_alone(orientation, r) {
            for to in (0..count).filter(|&c| c != l) {
                let next = DyadicState::new(state.phi_index, to, r);
                let k = self.pair(l, to);
                if self.turn_ok[k] && self.feasible(&next) {
                    self.offer(state, next, self.swing_cost[k], out);
                }
            }
        }
        if self.holds_alone(orientation, l) {
            for to in (0..count).filter(|&c| c != r) {
                let next = DyadicState::new(state.phi_index, l, to);
                let k = self.pair(r, to);
                if self.turn_ok[k] && self.feasible(&next) {
                    self.offer(state, next, self.swing_cost[k], out);
                }
            }
        }
        // Rule b, both hands: the partner holds alone.
        if self.params.allow_both_regrasp && self.partner_alone[orientation] {
            for to_l in (0..count).filter(|&c| c != l) {
                let kl = self.pair(l, to_l);
                if !self.turn_ok[kl] {
                    continue;
                }
                for to_r in (0..count).filter(|&c| c != r) {
                    let kr = self.pair(r, to_r);
                    let next = DyadicState::new(state.phi_index, to_l, to_r);
                    if self.turn_ok[kr] && self.feasible(&next) {
                        self.offer(state, next, self.swing_cost[kl] + self.swing_cost[kr], out);
                    }
                }
            }
        }
    }

    fn heuristic(&self, state: &DyadicState) -> f64 {
        let steps = (state.phi_index - self.goal.phi_index).unsigned_abs();
        self.kappa * self.params.phi_step * f64::from(steps)
    }

    fn is_goal(&self, state: &DyadicState) -> bool {
        state.phi_index == self.goal.phi_index
            && self
                .goal
                .contacts
                .is_none_or(|(l, r)| state.left == l && state.right == r)
            && self.feasible_at_exact_goal(state)
    }
}

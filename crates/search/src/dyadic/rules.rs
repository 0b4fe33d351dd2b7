//! The feasibility rules of the outer level (Sec. V-A) and their parameters.
//!
//! Feasible states (both hands in contact at every node): rule 1 [`left_of_right`], rule 2
//! [`hands_apart`], the kinematic limit [`within_reach`] (the hands' reachable boxes; Sec. VIII-C:
//! the arms only permit about 90 deg of rotation before a regrasp), rules 3 + 4
//! [`both_hands_balance`] (forces in the friction cones that cancel gravity and the partner's
//! wrench).
//!
//! Feasible transitions: rule a, only a both-hands state rotates (the successor operator never
//! rotates during a swing); rule b, one or both hands regrasp, with rules 3 + 5
//! [`single_contact_holds`] for the hand that stays, [`partner_alone_holds`] when both swing, and
//! the authors' limit on how far a regrasp may turn the hand's normal ([`regrasp_turn_ok`]).
//!
//! Conventions: plane coordinates `(x, z)` = world `(y, z)`. The robot faces world +x, so its left
//! hand is on the plane's +x side: rule 1 reads `x_left > x_right`.

use dcm_model::{FrictionCone, PartnerModel, Pose, RigidBody, Wrench};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::balance::{
    BALANCE_TOLERANCE, BalanceScale, PlacedCone, single_contact_pivot_range, two_contact_forces,
};
use crate::error::PlanError;

/// An axis-aligned box in the task plane: world `y` (plane x) and `z` bounds `[min, max]` (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneBox {
    /// World y (plane x) bounds.
    pub y: [f64; 2],
    /// World z bounds.
    pub z: [f64; 2],
}

/// Geometric tolerance (m) of rule 1 and the reach boxes: contact points are rotated outline
/// points and carry rounding of order 1e-16 m, so a contact on a boundary (e.g. the bottom
/// centre at `y = 0`) must not flip with the last bit.
pub const GEOMETRY_TOLERANCE: f64 = 1e-9;

impl PlaneBox {
    /// Whether the world point `(y, z)` lies inside (bounds included, up to
    /// [`GEOMETRY_TOLERANCE`]).
    pub fn contains(&self, point: &Vector2<f64>) -> bool {
        let t = GEOMETRY_TOLERANCE;
        (self.y[0] - t..=self.y[1] + t).contains(&point.x)
            && (self.z[0] - t..=self.z[1] + t).contains(&point.y)
    }
}

/// Where each hand can reach, e.g. `dcm-robot`'s `hand_workspaces` at the robot's stance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandLimits {
    /// Reachable contact positions of the left hand.
    pub left: PlaneBox,
    /// Reachable contact positions of the right hand.
    pub right: PlaneBox,
}

/// Parameters of the rules, the discretization and the costs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DyadicParams {
    /// Orientation step `delta phi` (rad). Default 30 deg (Sec. VIII).
    pub phi_step: f64,
    /// Contacts per hand on the outline. Default 16 (Sec. VIII; the authors' 3 per short and 5
    /// per long side of the box).
    pub contacts_per_hand: usize,
    /// Rule 2: minimum distance between the hands (m). Default 0.12 m (the authors' value).
    pub min_hand_distance: f64,
    /// Rules 3-5: largest normal push of one hand as a multiple of the object's weight. Default
    /// 1.5: a pure friction squeeze of two vertical faces needs `m g / (2 mu)` per hand, i.e.
    /// 1.0 weight at the paper's mu = 0.5, so such holds stay feasible at mu = 0.5 while
    /// unbounded squeezing cannot make any contact pair "balance" on a slippery object.
    pub max_push_per_weight: f64,
    /// Rule 5: the pivoting torque of a single holding hand about the CoM may not exceed this
    /// lever times the weight (m). Default 1.0 m (the authors' maximum lever).
    pub max_pivot_lever: f64,
    /// Rules 3, 5 while a hand swings: the partner, who grasps the far end, may add at most this
    /// in-plane force beyond eq. 27, as a multiple of the weight. Default 0.25. 0 gives the
    /// authors' strict rule (the holding hand alone must carry the load: a support point within
    /// the friction angle); a face tilted 30 deg at mu = 0.5 needs 0.06, one tilted 60 deg 0.55.
    pub max_assist_per_weight: f64,
    /// Rule b: a regrasp may turn the hand's contact normal by less than this (rad). Default
    /// 0.7 pi (the authors' value).
    pub max_regrasp_normal_change: f64,
    /// Cost: a swinging hand backs off and approaches by this distance at either end (m), added
    /// twice to the outline distance it travels. Default 0.05 m.
    pub swing_clearance: f64,
    /// Rule b: whether both hands may regrasp in one transition (then the partner alone must
    /// hold the object). Default true (the paper allows it).
    pub allow_both_regrasp: bool,
    /// The search may turn this far beyond the range between start and goal orientation (rad),
    /// e.g. to rotate away from the goal first (Fig. 15). Default 180 deg.
    pub phi_margin: f64,
    /// The object's nominal position in the plane (world y, z) (m), where the hands' limits and
    /// the partner's wrench are evaluated (translation is not part of the state). Default
    /// (0, 1.13), the paper's box height above the floor.
    pub centre: [f64; 2],
    /// The hands' reachable boxes; `None` = unlimited.
    pub hand_limits: Option<HandLimits>,
    /// Rules 3, 5: whether the hand that holds alone while the other swings must also resist
    /// the partner's rotational spring torque of eq. 27 at rest, `K_phi (phi*_p - phi)`.
    /// Default false (the torque drives the rotation toward the joint goal and is no load, see
    /// [`held_wrench`]). The bilevel planner sets it: its inner level holds the object still
    /// against exactly that torque during a regrasp, and a one-hand hold that ignores it is not
    /// one the inner level can realize. Rule 4 (both hands) never counts it: through a
    /// both-hands node the object keeps turning with the partner, and where it stops for a
    /// regrasp the staying hand's rule is the binding one (two hands can do what one can).
    #[serde(default)]
    pub partner_torque_load: bool,
}

impl Default for DyadicParams {
    fn default() -> Self {
        Self {
            phi_step: 30f64.to_radians(),
            contacts_per_hand: 16,
            min_hand_distance: 0.12,
            max_push_per_weight: 1.5,
            max_pivot_lever: 1.0,
            max_assist_per_weight: 0.25,
            max_regrasp_normal_change: 0.7 * std::f64::consts::PI,
            swing_clearance: 0.05,
            allow_both_regrasp: true,
            phi_margin: std::f64::consts::PI,
            centre: [0.0, 1.13],
            hand_limits: None,
            partner_torque_load: false,
        }
    }
}

impl DyadicParams {
    /// Checks every parameter's range.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |name, expected, value| {
            Err(PlanError::BadParameter {
                name,
                expected,
                value,
            })
        };
        let pi = std::f64::consts::PI;
        if !(self.phi_step > 0.0 && self.phi_step <= pi) {
            return bad("phi_step", "in (0, pi] rad", self.phi_step);
        }
        for (name, value) in [
            ("min_hand_distance", self.min_hand_distance),
            ("max_pivot_lever", self.max_pivot_lever),
            ("max_assist_per_weight", self.max_assist_per_weight),
            ("swing_clearance", self.swing_clearance),
            ("phi_margin", self.phi_margin),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return bad(name, "finite and >= 0", value);
            }
        }
        if !(self.max_push_per_weight.is_finite() && self.max_push_per_weight > 0.0) {
            return bad(
                "max_push_per_weight",
                "finite and > 0",
                self.max_push_per_weight,
            );
        }
        if !(self.max_regrasp_normal_change > 0.0 && self.max_regrasp_normal_change <= 2.0 * pi) {
            return bad(
                "max_regrasp_normal_change",
                "in (0, 2 pi] rad",
                self.max_regrasp_normal_change,
            );
        }
        if let Some(bad_centre) = self.centre.iter().find(|v| !v.is_finite()) {
            return bad("centre", "finite", *bad_centre);
        }
        if let Some(limits) = &self.hand_limits {
            for b in [limits.left, limits.right] {
                for range in [b.y, b.z] {
                    if !(range[0].is_finite() && range[1].is_finite() && range[0] <= range[1]) {
                        return bad("hand_limits", "finite [min, max] with min <= max", range[0]);
                    }
                }
            }
        }
        Ok(())
    }
}

/// The first rule a state breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, thiserror::Error)]
pub enum Violation {
    /// The orientation index is outside the searched window.
    #[error("orientation outside the searched window")]
    OutsideWindow,
    /// Rule 1: the left hand is not left of the right one.
    #[error("rule 1: the left hand is not left of the right hand")]
    LeftNotLeftOfRight,
    /// Rule 2: the hands are closer than the minimum distance.
    #[error("rule 2: the hands are closer than the minimum distance")]
    HandsTooClose,
    /// The left hand's contact is outside its reachable box.
    #[error("the left hand's contact is out of its reach")]
    LeftOutOfReach,
    /// The right hand's contact is outside its reachable box.
    #[error("the right hand's contact is out of its reach")]
    RightOutOfReach,
    /// Rules 3, 4: no permissible contact forces balance gravity and the partner.
    #[error("rules 3-4: no permissible contact forces hold the object quasi-statically")]
    NoBalance,
}

/// Rule 1: the left hand is left of the right one (plane x), by more than rounding.
pub fn left_of_right(left: &Vector2<f64>, right: &Vector2<f64>) -> bool {
    left.x > right.x + GEOMETRY_TOLERANCE
}

/// Rule 2: the hands are at least `min_distance` apart.
pub fn hands_apart(left: &Vector2<f64>, right: &Vector2<f64>, min_distance: f64) -> bool {
    (left - right).norm() >= min_distance
}

/// The hand's kinematic limit: its contact point (world y, z) lies in its reachable box.
pub fn within_reach(point: &Vector2<f64>, reach: Option<&PlaneBox>) -> bool {
    reach.is_none_or(|b| b.contains(point))
}

/// The wrench the hands must supply to hold the object at `pose` (eq. 26 at rest): minus gravity
/// minus the partner's force of eq. 27 evaluated at rest.
///
/// The partner's torque is left out: its rotational spring pulls toward the joint goal, which is
/// where the searched path turns the object anyway, so it drives the motion rather than loading
/// the hold. Counting it as a load would make a leading partner (K_phi > 0) block every path,
/// since at rest the hands would have to resist the very rotation the task asks for; the inner
/// level accounts for the partner's full wrench dynamically.
pub fn held_wrench(body: &RigidBody, partner: &PartnerModel, pose: &Pose<f64>) -> Wrench<f64> {
    let lambda = partner.wrench(body, pose, &Pose::default());
    Wrench::new(-lambda.fx, body.weight() - lambda.fz, 0.0)
}

/// [`held_wrench`] with the partner's torque counted as a load: the hands supply
/// `-lambda_tau` as well (eq. 26 at rest with the full eq. 27), as the inner level requires.
pub fn held_wrench_with_torque(
    body: &RigidBody,
    partner: &PartnerModel,
    pose: &Pose<f64>,
) -> Wrench<f64> {
    let lambda = partner.wrench(body, pose, &Pose::default());
    Wrench::new(-lambda.fx, body.weight() - lambda.fz, -lambda.tau)
}

/// Rule 3: `force` is inside the linearized friction cone (eq. 24) and pushes at most
/// `max_normal` (N); `tol` in newtons.
pub fn permissible_force(
    cone: &FrictionCone<f64>,
    force: &Vector2<f64>,
    max_normal: f64,
    tol: f64,
) -> bool {
    cone.contains(force, tol) && cone.residuals(force).push <= max_normal + tol
}

/// Rules 3 + 4: with both hands in contact, permissible forces exist whose wrench equals
/// `required` (see [`super::balance`] for the exact method).
pub fn both_hands_balance(
    contacts: &[PlacedCone; 2],
    required: &Wrench<f64>,
    max_normal: f64,
    scale: BalanceScale,
) -> bool {
    two_contact_forces(contacts, required, max_normal, scale).is_some()
}

/// Limits of a single-hand hold (rules 3 and 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldLimits {
    /// Largest normal push of the hand (N).
    pub max_normal: f64,
    /// Largest in-plane force the partner adds beyond eq. 27 while a hand swings (N).
    pub max_assist: f64,
    /// Largest pivoting torque of the holding hand about the CoM (N m) (rule 5).
    pub max_pivot_torque: f64,
    /// Tolerance on forces (N) and torques (N m).
    pub tol: f64,
}

/// Rules 3 + 5: one hand holds alone while the other swings. Some permissible force `f` of that
/// hand, together with at most `max_assist` of extra partner force, supplies the force part of
/// `required`, and its pivoting torque `p x f` about the CoM differs from the torque part of
/// `required` (zero unless the partner's torque is a load) by at most `max_pivot_torque`, the
/// rest the partner has to counteract.
pub fn single_contact_holds(
    contact: &PlacedCone,
    required: &Wrench<f64>,
    limits: &HoldLimits,
) -> bool {
    let force = Vector2::new(required.fx, required.fz);
    single_contact_pivot_range(
        contact,
        force,
        limits.max_normal,
        limits.max_assist,
        limits.tol,
    )
    .is_some_and(|[lo, hi]| {
        let slack = limits.max_pivot_torque + limits.tol;
        lo <= required.tau + slack && hi >= required.tau - slack
    })
}

/// Rule b with both hands swinging: the partner holds alone, i.e. the extra force it must add
/// beyond eq. 27 is at most `max_assist` (N) and no torque is left to resist (no hand, so no
/// pivoting torque).
pub fn partner_alone_holds(required: &Wrench<f64>, max_assist: f64, tol: f64) -> bool {
    Vector2::new(required.fx, required.fz).norm() <= max_assist + tol && required.tau.abs() <= tol
}

/// Rule b (the authors' refinement): a regrasp turns the hand's contact normal by less than
/// `max_change` (rad).
pub fn regrasp_turn_ok(from: &Vector2<f64>, to: &Vector2<f64>, max_change: f64) -> bool {
    from.dot(to).clamp(-1.0, 1.0).acos() < max_change
}

/// Tolerance in newtons for the single-hand and partner-only checks: the balance tolerance
/// relative to the weight.
pub fn force_tolerance(body: &RigidBody) -> f64 {
    BALANCE_TOLERANCE * body.weight().max(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dcm_model::PartnerModel;

    fn placed(lever: [f64; 2], normal: [f64; 2]) -> PlacedCone {
        let n = Vector2::new(normal[0], normal[1]);
        PlacedCone {
            lever: Vector2::new(lever[0], lever[1]),
            cone: FrictionCone {
                normal: n,
                tangent: Vector2::new(-n.y, n.x),
                mu: 0.5,
            },
        }
    }

    #[test]
    fn held_wrench_is_gravity_minus_partner() {
        let body = RigidBody::new(10.0, 0.4).unwrap();
        let goal = Pose::new(0.0, 1.13, 1.0);
        let partner = PartnerModel::new(goal, [500.0, 500.0, 15.0], [50.0; 3])
            .unwrap()
            .with_load_share(0.5)
            .unwrap();
        let w = held_wrench(&body, &partner, &Pose::new(0.1, 1.13, 0.25));
        // lambda = K (goal - y) + load share m g e_z, at rest; the partner's pull toward the goal
        // angle (15 x 0.75 N m here) drives the rotation and is no load for the hands.
        assert!((w.fx - 500.0 * 0.1).abs() < 1e-12);
        assert!((w.fz - (98.1 - 0.5 * 98.1)).abs() < 1e-12);
        assert_eq!(w.tau, 0.0);
        // Counted as a load, the hands resist the partner's K_phi (goal - phi).
        let loaded = held_wrench_with_torque(&body, &partner, &Pose::new(0.1, 1.13, 0.25));
        assert!((loaded.tau + 15.0 * 0.75).abs() < 1e-12);
        assert_eq!((loaded.fx, loaded.fz), (w.fx, w.fz));
    }

    #[test]
    fn a_single_hand_must_support_from_below_within_friction() {
        let required = Wrench::new(0.0, 98.1, 0.0);
        let limits = HoldLimits {
            max_normal: 150.0,
            max_assist: 0.0,
            max_pivot_torque: 98.1,
            tol: 1e-9,
        };
        // Under the bottom face: fine, pivot 0.252 * 98.1 = 24.7 N m.
        let under = placed([0.252, -0.18], [0.0, -1.0]);
        assert!(single_contact_holds(&under, &required, &limits));
        // The same hand with a tighter pivot bound (rule 5) fails.
        let tight = HoldLimits {
            max_pivot_torque: 20.0,
            ..limits
        };
        assert!(!single_contact_holds(&under, &required, &tight));
        // The push bound (rule 3) fails below the weight.
        let weak = HoldLimits {
            max_normal: 90.0,
            ..limits
        };
        assert!(!single_contact_holds(&under, &required, &weak));
        // A face tilted 30 deg from horizontal is outside atan(0.5) = 26.6 deg ...
        let tilted = placed([0.0, -0.2], [0.5, -(0.75f64).sqrt()]);
        assert!(!single_contact_holds(&tilted, &required, &limits));
        // ... unless the partner adds a little force (5.9 N needed).
        let assisted = HoldLimits {
            max_assist: 10.0,
            ..limits
        };
        assert!(single_contact_holds(&tilted, &required, &assisted));
        // Tilted 20 deg it holds alone.
        let (s, c) = 20f64.to_radians().sin_cos();
        let mild = placed([0.0, -0.2], [s, -c]);
        assert!(single_contact_holds(&mild, &required, &limits));
        // The partner alone: only if it takes the whole load.
        assert!(!partner_alone_holds(&required, 24.5, 1e-9));
        assert!(partner_alone_holds(&Wrench::new(3.0, 4.0, 0.0), 5.0, 1e-9));
        // A torque left over (the partner's own spring counted as a load) tips the object.
        assert!(!partner_alone_holds(&Wrench::new(3.0, 4.0, 0.5), 5.0, 1e-9));
    }

    #[test]
    fn geometric_rules() {
        let l = Vector2::new(0.2, 0.0);
        let r = Vector2::new(-0.1, 0.05);
        assert!(left_of_right(&l, &r) && !left_of_right(&r, &l));
        assert!(hands_apart(&l, &r, 0.3) && !hands_apart(&l, &r, 0.31));
        let reach = PlaneBox {
            y: [0.0, 0.4],
            z: [-0.2, 0.5],
        };
        assert!(within_reach(&l, Some(&reach)) && !within_reach(&r, Some(&reach)));
        assert!(within_reach(&r, None));
        let down = Vector2::new(0.0, -1.0);
        let side = Vector2::new(1.0, 0.0);
        let up = Vector2::new(0.0, 1.0);
        let pi = std::f64::consts::PI;
        assert!(regrasp_turn_ok(&down, &side, 0.7 * pi) && !regrasp_turn_ok(&down, &up, 0.7 * pi));
    }

    #[test]
    fn default_parameters_validate_and_bad_ones_do_not() {
        assert!(DyadicParams::default().validate().is_ok());
        let bad = DyadicParams {
            phi_step: 0.0,
            ..DyadicParams::default()
        };
        assert!(bad.validate().is_err());
        let crossed = DyadicParams {
            hand_limits: Some(HandLimits {
                left: PlaneBox {
                    y: [0.4, 0.0],
                    z: [0.9, 1.6],
                },
                right: PlaneBox {
                    y: [-0.4, 0.0],
                    z: [0.9, 1.6],
                },
            }),
            ..DyadicParams::default()
        };
        assert!(crossed.validate().is_err());
    }
}

//! Shared set-up of the bilevel tests: the paper's box, the arms' reach boxes, partners, and
//! the checks every plan must pass.

#![allow(dead_code)]

use dcm_holm::{HandPattern, verify};
use dcm_model::{PartnerModel, Phase, Plan, RigidObject};
use dcm_planner::{PlannerConfig, SegmentResult, SegmentStatus, concatenate};
use dcm_search::{DyadicParams, DyadicTask, box_task};

/// The paper's box: 0.63 m x 0.36 m, 0.96 m long, 10 kg, mu 0.5.
pub fn paper_box() -> RigidObject {
    box_task::paper_box().unwrap()
}

/// Each arm reaches its own side of the box's vertical mid-plane (rule 1 with a margin of
/// none), from 0.7 m to 1.6 m above the floor; the box's centre is at 1.13 m. A 90 deg turn
/// carries a bottom contact of either hand to the other hand's side, so each must regrasp.
pub fn arm_limits() -> DyadicParams {
    box_task::reach_params(box_task::PLANNER_REACH_FLOOR)
}

/// A partner who carries half the weight at the far end and holds the position
/// (K = 500 N/m, D = 50 N s/m) but follows the rotation (K_phi = 0, D_phi = 1 N m s).
pub fn carrying_follower(goal_phi: f64) -> PartnerModel {
    box_task::carrying_follower(goal_phi).unwrap()
}

/// The box task's turn from 0 to `goal_phi`, starting with the left hand under the bottom's
/// right end (0.252 m from the centre) and the right hand under its centre.
pub fn box_turn(object: &RigidObject, goal_phi: f64) -> DyadicTask {
    DyadicTask {
        start_phi: 0.0,
        start_contacts: box_task::bottom_contacts(object, 16, [0.252, 0.0]).unwrap(),
        goal_phi,
        goal_contacts: None,
    }
}

/// The checks of every handed-out segment: converged, passes the verifier again (from the
/// plan alone), each hand's knots inside its reach box, and the end within the goal band of
/// the segment's target at rest.
pub fn check_segment(
    r: &SegmentResult,
    object: &RigidObject,
    partner: &PartnerModel,
    config: &PlannerConfig,
) {
    assert_eq!(
        r.status,
        SegmentStatus::Converged,
        "segment {} ({} {:?}) fell back",
        r.index,
        r.segment.primitive.name(),
        r.segment.primitive.hand
    );
    r.report.check(&config.tolerances).unwrap();
    let active = r
        .segment
        .primitive
        .patterns()
        .map(|p| p != HandPattern::Idle);
    verify(&r.plan, object, partner, active)
        .check(&config.tolerances)
        .unwrap();
    if let Some(limits) = config.search.hand_limits {
        for k in &r.plan.knots {
            for (hand, reach) in [(&k.left, &limits.left), (&k.right, &limits.right)] {
                let [y, z] = hand.point;
                let outside = (reach.y[0] - y)
                    .max(y - reach.y[1])
                    .max(reach.z[0] - z)
                    .max(z - reach.z[1]);
                assert!(
                    outside <= 1e-6,
                    "segment {}: a hand at ({y:.3}, {z:.3}) is {outside:.3e} m out of reach",
                    r.index
                );
            }
        }
    }
    // The object keeps to the corridor around the segment's start and target.
    if let Some(corridor) = config.settings.corridor {
        let (start, goal) = (r.plan.knots[0].pose, r.segment.goal_phi);
        let [cx, cz] = config.search.centre;
        for k in &r.plan.knots {
            let p = k.pose;
            assert!(p.phi >= start.phi.min(goal) - corridor.angle - 1e-7);
            assert!(p.phi <= start.phi.max(goal) + corridor.angle + 1e-7);
            assert!(p.x >= start.x.min(cx) - corridor.position - 1e-7);
            assert!(p.x <= start.x.max(cx) + corridor.position + 1e-7);
            assert!(p.z >= start.z.min(cz) - corridor.position - 1e-7);
            assert!(p.z <= start.z.max(cz) + corridor.position + 1e-7);
        }
    }
    let end = r.plan.knots.last().unwrap();
    let band = config.goal_tolerance;
    assert!((end.pose.phi - r.segment.goal_phi).abs() <= band.angle + 1e-7);
    assert!(end.velocity.phi.abs() <= band.angular_speed + 1e-7);
}

/// Joins the segments and checks the joins: no jump in pose, velocity, hand position or phase.
pub fn join(results: &[SegmentResult]) -> Plan {
    let plans: Vec<Plan> = results.iter().map(|r| r.plan.clone()).collect();
    let whole = concatenate(&plans, 1e-9).unwrap();
    let total: f64 = plans.iter().map(Plan::duration).sum();
    assert!((whole.duration() - total).abs() < 1e-9);
    whole
}

/// True if a hand is in contact at a knot.
pub fn touching(phase: Phase) -> bool {
    phase != Phase::Swing
}

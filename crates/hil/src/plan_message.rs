//! A plan's knots on `DCM_PLAN` (`dcm_plan_knot_t`) and back: the phase codes are 0 contact,
//! 1 swing, 2 pre-contact, as the message type documents.

use dcm_model::{EndEffector, Knot, Phase, PolarContact, Pose};
use dcm_msgs::DcmPlanKnot;

/// The message of knot `k`, its time shifted by `offset` (s).
pub fn knot_message(k: &Knot, offset: f64) -> DcmPlanKnot {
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

/// The knot a message carries.
pub fn knot(k: &DcmPlanKnot) -> Knot {
    let hand = |h: usize| EndEffector {
        phase: match k.phase[h] {
            0 => Phase::Contact,
            1 => Phase::Swing,
            _ => Phase::PreContact,
        },
        contact: PolarContact::new(k.polar[h][0], k.polar[h][1]),
        point: k.point[h],
        force: k.force[h],
    };
    Knot {
        t: k.t,
        pose: Pose::from_array(k.pose),
        velocity: Pose::from_array(k.velocity),
        left: hand(0),
        right: hand(1),
    }
}

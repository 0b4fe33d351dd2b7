//! The scenarios' box task (`scenarios/box_*.toml`, Sec. VIII-C1, Fig. 19): the paper's box,
//! the arms' reach boxes, the partner's policy and the start contacts under the bottom face.
//! The examples and tests of the outer level and of the bilevel loop all plan for this task;
//! one home keeps their numbers the same.

use std::f64::consts::TAU;

use dcm_model::{ObjectDescription, PartnerModel, Pose, RigidObject, Shape};

use crate::{ContactSet, DyadicParams, HandLimits, PlanError, PlaneBox};

/// The box's width (plane x) and height (plane z), m.
pub const BOX_SIZE: [f64; 2] = [0.63, 0.36];

/// Height of the box's centre above the floor (m), where the partner holds it.
pub const CENTRE_HEIGHT: f64 = 1.13;

/// Lower z of the reach boxes as the IK measures them at the robot's stance (m).
pub const MEASURED_REACH_FLOOR: f64 = 0.92;

/// Lower z of the reach boxes the bilevel loop plans with (m): with the measured floor the
/// outer level, under the partner-matched rules, finds no path for a leading partner.
pub const PLANNER_REACH_FLOOR: f64 = 0.7;

/// The paper's box: 0.63 m x 0.36 m, 0.96 m long, 10 kg, mu 0.5.
pub fn box_description() -> ObjectDescription {
    let [width, height] = BOX_SIZE;
    ObjectDescription {
        shape: Shape::Box { width, height },
        length: 0.96,
        mass: 10.0,
        friction: 0.5,
    }
}

/// The paper's box as a rigid object.
pub fn paper_box() -> Result<RigidObject, PlanError> {
    Ok(RigidObject::new(box_description())?)
}

/// Each arm's reach (world y, z): its own side of the box's vertical mid-plane (rule 1 with no
/// margin), 0.4 m out, from `floor` to 1.6 m above the floor.
pub const fn reach_boxes(floor: f64) -> HandLimits {
    HandLimits {
        left: PlaneBox {
            y: [0.0, 0.40],
            z: [floor, 1.6],
        },
        right: PlaneBox {
            y: [-0.40, 0.0],
            z: [floor, 1.6],
        },
    }
}

/// The outer level's default parameters with the reach boxes of [`reach_boxes`].
pub fn reach_params(floor: f64) -> DyadicParams {
    DyadicParams {
        hand_limits: Some(reach_boxes(floor)),
        ..DyadicParams::default()
    }
}

/// A partner holding the box's centre at [`CENTRE_HEIGHT`] (K = 500 N/m, D = 50 N s/m) and
/// pulling it toward `goal_phi` with `k_phi` (N m/rad) and `d_phi` (N m s/rad); eq. 27.
pub fn partner(goal_phi: f64, k_phi: f64, d_phi: f64) -> Result<PartnerModel, PlanError> {
    Ok(PartnerModel::new(
        Pose::new(0.0, CENTRE_HEIGHT, goal_phi),
        [500.0, 500.0, k_phi],
        [50.0, 50.0, d_phi],
    )?)
}

/// A partner who carries half the weight at the far end and holds the position but follows
/// the rotation (K_phi = 0, D_phi = 1 N m s).
pub fn carrying_follower(goal_phi: f64) -> Result<PartnerModel, PlanError> {
    Ok(partner(goal_phi, 0.0, 1.0)?.with_load_share(0.5)?)
}

/// The contacts (of `count` per hand on `object`, the paper's box) nearest the points of the
/// bottom face at plane x `[left, right]` (m from the centre).
pub fn bottom_contacts(
    object: &RigidObject,
    count: usize,
    [left, right]: [f64; 2],
) -> Result<[usize; 2], PlanError> {
    let set = ContactSet::for_shape(&object.description().shape, object.outline(), count)?;
    let bottom = -BOX_SIZE[1] / 2.0;
    let at = |x: f64| set.nearest(bottom.atan2(x).rem_euclid(TAU));
    Ok([at(left), at(right)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bottom_contacts_are_the_bottom_face_s_sub_segment_centres_below_the_points() {
        let object = paper_box().unwrap();
        let set = ContactSet::for_shape(&object.description().shape, object.outline(), 16).unwrap();
        // 16 contacts give the 0.63 m bottom face 5, at the centres of 0.126 m sub-segments:
        // x = 0, +-0.126, +-0.252.
        for xs in [[0.252, 0.0], [-0.252, 0.126]] {
            let indices = bottom_contacts(&object, 16, xs).unwrap();
            for (index, x) in indices.into_iter().zip(xs) {
                let c = set.get(index).unwrap();
                // To the smooth outline's rounding of the box (3e-8 m at these points).
                assert!((c.point.y + 0.18).abs() < 1e-6, "{c:?}");
                assert!((c.point.x - x).abs() < 1e-6, "{c:?}");
            }
        }
        let follower = carrying_follower(1.0).unwrap();
        assert_eq!(follower.goal, Pose::new(0.0, CENTRE_HEIGHT, 1.0));
        assert_eq!(follower.load_share, 0.5);
    }
}

//! The loop's pieces on their own: the quintic against its closed form, the path-to-segment
//! mapping, the fallback's geometry and the concatenation's continuity checks.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_6, PI, TAU};

use dcm_holm::{Hand, Primitive, PrimitiveKind, Settings};
use dcm_model::{Phase, PolarContact, Pose, RigidObject};
use dcm_planner::{
    HandState, PlannerError, concatenate, fallback_plan, nearest_branch, quintic, segments,
};
use dcm_search::{DyadicPlan, DyadicState, PlanStep, StepContact, Transition};

fn paper_box() -> RigidObject {
    dcm_search::box_task::paper_box().unwrap()
}

#[test]
fn the_quintic_meets_its_boundary_conditions() {
    let (p0, p1, duration) = (1.0, 3.0, 2.0);
    assert_eq!(quintic(p0, 0.0, p1, duration, 0.0), (1.0, 0.0));
    let (end, end_rate) = quintic(p0, 0.0, p1, duration, duration);
    assert!((end - p1).abs() < 1e-12 && end_rate.abs() < 1e-12);
    // Rest to rest: symmetric, peak rate 15/8 of the mean rate at the middle.
    let (mid, peak) = quintic(p0, 0.0, p1, duration, 1.0);
    assert!((mid - 2.0).abs() < 1e-12);
    assert!((peak - 1.875).abs() < 1e-12);
    // With a start velocity: the rate is the derivative, accelerations vanish at both ends.
    let v0 = 0.5;
    assert!((quintic(p0, v0, p1, duration, 0.0).1 - v0).abs() < 1e-12);
    let h = 1e-5;
    for t in [0.3, 0.7, 1.6] {
        let numeric = (quintic(p0, v0, p1, duration, t + h).0
            - quintic(p0, v0, p1, duration, t - h).0)
            / (2.0 * h);
        assert!((numeric - quintic(p0, v0, p1, duration, t).1).abs() < 1e-8);
    }
    let acceleration = |t: f64| {
        (quintic(p0, v0, p1, duration, t + h).1 - quintic(p0, v0, p1, duration, t - h).1)
            / (2.0 * h)
    };
    assert!(acceleration(h).abs() < 1e-3 && acceleration(duration - h).abs() < 1e-3);
    assert!(acceleration(0.5).abs() > 0.1);
}

#[test]
fn the_nearest_branch_takes_the_short_way_round() {
    let shifted = nearest_branch(0.1, 6.2);
    assert!((shifted - (0.1 + TAU)).abs() < 1e-12);
    assert!((shifted - 6.2).abs() <= PI);
    assert_eq!(nearest_branch(1.0, 1.5), 1.0);
    assert!((nearest_branch(3.0, -3.0) - (3.0 - TAU)).abs() < 1e-12);
}

fn step(phi_index: i32, left: u16, right: u16, transition: Option<Transition>) -> PlanStep {
    let contact = |index: u16| StepContact {
        index: usize::from(index),
        beta: f64::from(index) * TAU / 16.0,
        point: [0.0, 0.0],
    };
    PlanStep {
        state: DyadicState::new(phi_index, left, right),
        phi: f64::from(phi_index) * FRAC_PI_6,
        left: contact(left),
        right: contact(right),
        transition,
    }
}

fn path(steps: Vec<PlanStep>) -> DyadicPlan {
    DyadicPlan {
        steps,
        cost: 0.0,
        explored: 0,
        generated: 0,
    }
}

#[test]
fn rotations_merge_and_regrasps_become_break_make_pairs() {
    let plan = path(vec![
        step(0, 14, 10, None),
        step(1, 14, 10, Some(Transition::Rotate)),
        step(2, 14, 10, Some(Transition::Rotate)),
        step(2, 12, 10, Some(Transition::RegraspLeft)),
        step(3, 12, 10, Some(Transition::Rotate)),
        step(3, 12, 8, Some(Transition::RegraspRight)),
    ]);
    let found = segments(&plan).unwrap();
    let summary: Vec<_> = found
        .iter()
        .map(|s| (s.primitive.kind, s.primitive.hand, s.from_step, s.to_step))
        .collect();
    use PrimitiveKind::*;
    assert_eq!(
        summary,
        vec![
            (CntCnt, Hand::Left, 0, 2),
            (CntCnt2Sw, Hand::Left, 2, 3),
            (CntSw2Cnt, Hand::Left, 2, 3),
            (CntCnt, Hand::Left, 3, 4),
            (CntCnt2Sw, Hand::Right, 4, 5),
            (CntSw2Cnt, Hand::Right, 4, 5),
        ]
    );
    assert!((found[0].goal_phi - 2.0 * FRAC_PI_6).abs() < 1e-12);
    assert_eq!(found[2].goal_contacts[0].index, 12);
    assert_eq!(found[5].goal_contacts[1].index, 8);

    let both = path(vec![
        step(0, 14, 10, None),
        step(0, 12, 8, Some(Transition::RegraspBoth)),
    ]);
    assert!(matches!(
        segments(&both),
        Err(PlannerError::Unsupported { step: 1, .. })
    ));
    let jump = path(vec![step(0, 14, 10, None), step(2, 12, 10, None)]);
    assert!(matches!(
        segments(&jump),
        Err(PlannerError::Unsupported { step: 1, .. })
    ));
}

/// Radial distance of a polar position outside the outline (m).
fn clearance(object: &RigidObject, contact: &PolarContact<f64>) -> f64 {
    contact.r - object.outline().rho(contact.beta)
}

#[test]
fn a_fallback_regrasp_holds_one_hand_and_swings_the_other_to_its_target() {
    let object = paper_box();
    let settings = Settings::default();
    let n = settings.intervals_per_phase;
    let start = (Pose::new(0.0, 1.13, 0.0), Pose::new(0.01, 0.0, 0.02));
    let goal = Pose::new(0.0, 1.13, FRAC_PI_6);
    let (held, old, target) = (5.0 * TAU / 16.0, 11.0 * TAU / 16.0, 13.0 * TAU / 16.0);
    let hands = [
        HandState::Contact { beta: held },
        HandState::Contact { beta: old },
    ];
    let breaking = Primitive::new(PrimitiveKind::CntCnt2Sw, Hand::Right);
    let clear = 0.05;
    let first = fallback_plan(
        &object, breaking, &settings, start, goal, hands, target, clear,
    )
    .unwrap();
    assert_eq!(first.knots.len(), 2 * n + 1);
    let (k0, kn) = (&first.knots[0], first.knots.last().unwrap());
    assert_eq!((k0.pose, k0.velocity), start);
    assert!((kn.pose.phi - goal.phi).abs() < 1e-12);
    assert!(kn.velocity.to_array().iter().all(|v| v.abs() < 1e-12));
    for (i, knot) in first.knots.iter().enumerate() {
        assert_eq!(knot.left.phase, Phase::Contact);
        assert_eq!(knot.left.contact.beta, held);
        assert!(clearance(&object, &knot.left.contact).abs() < 1e-12);
        let world = knot.left.contact.world_point(&knot.pose);
        assert!((world.x - knot.left.point[0]).abs() < 1e-12);
        if i <= n {
            assert_eq!(knot.right.phase, Phase::Contact);
            assert_eq!(knot.right.contact.beta, old);
        } else {
            assert_eq!(knot.right.phase, Phase::Swing);
            assert!(clearance(&object, &knot.right.contact) > 0.0);
        }
        assert_eq!([knot.left.force, knot.right.force], [[0.0; 2]; 2]);
    }
    let lifted = kn.right.contact;
    assert!((lifted.beta - 0.5 * (old + target)).abs() < 1e-12);
    assert!((clearance(&object, &lifted) - clear).abs() < 1e-12);

    let making = Primitive::new(PrimitiveKind::CntSw2Cnt, Hand::Right);
    let swinging = [hands[0], HandState::Swing { contact: lifted }];
    let second = fallback_plan(
        &object,
        making,
        &settings,
        (kn.pose, kn.velocity),
        goal,
        swinging,
        target,
        clear,
    )
    .unwrap();
    assert_eq!(second.knots[0].right.contact, lifted);
    for (i, knot) in second.knots.iter().enumerate() {
        let expected = match i.cmp(&n) {
            std::cmp::Ordering::Less => Phase::Swing,
            std::cmp::Ordering::Equal => Phase::PreContact,
            std::cmp::Ordering::Greater => Phase::Contact,
        };
        assert_eq!(knot.right.phase, expected, "knot {i}");
        if i < n {
            assert!(clearance(&object, &knot.right.contact) > 0.0);
        } else {
            assert_eq!(knot.right.contact.beta, target);
            assert!(clearance(&object, &knot.right.contact).abs() < 1e-12);
        }
    }
    // The two halves join into one plan; a clearance below the primitive's is refused.
    let whole = concatenate(&[first.clone(), second.clone()], 1e-12).unwrap();
    assert_eq!(whole.knots.len(), 4 * n + 1);
    assert!((whole.duration() - first.duration() - second.duration()).abs() < 1e-12);
    assert!(matches!(
        fallback_plan(
            &object, breaking, &settings, start, goal, hands, target, 0.0
        ),
        Err(PlannerError::InvalidInput { .. })
    ));
}

#[test]
fn concatenation_refuses_jumps_and_empty_input() {
    let object = paper_box();
    let settings = Settings::default();
    let hands = [
        HandState::Contact {
            beta: 5.0 * TAU / 16.0,
        },
        HandState::Contact {
            beta: 11.0 * TAU / 16.0,
        },
    ];
    let turn = Primitive::new(PrimitiveKind::CntCnt, Hand::Left);
    let rest = Pose::default();
    let segment = |from: f64, to: f64| {
        fallback_plan(
            &object,
            turn,
            &settings,
            (Pose::new(0.0, 1.13, from), rest),
            Pose::new(0.0, 1.13, to),
            hands,
            0.0,
            0.05,
        )
        .unwrap()
    };
    let (a, b) = (segment(0.0, FRAC_PI_6), segment(FRAC_PI_6, FRAC_PI_2));
    let joined = concatenate(&[a.clone(), b.clone()], 1e-12).unwrap();
    assert!(joined.knots.windows(2).all(|w| w[1].t > w[0].t));
    let boundary = joined.knots[a.knots.len() - 1].pose.phi;
    assert!((boundary - b.knots[0].pose.phi).abs() < 1e-12);
    assert!((joined.knots[a.knots.len()].t - a.duration() - b.knots[1].t).abs() < 1e-12);
    let gap = segment(0.1 + FRAC_PI_6, FRAC_PI_2);
    assert!(matches!(
        concatenate(&[a, gap], 1e-6),
        Err(PlannerError::InvalidInput { .. })
    ));
    assert!(matches!(
        concatenate(&[], 1e-6),
        Err(PlannerError::InvalidInput { .. })
    ));
}

//! Starts and goals anywhere: the outer level plans on its 30 deg grid, and the first and last
//! segments leave from and land on the exact angles (the paper's own goals are -55 deg and
//! -45 deg; a person's goal can be any angle, and a replan starts wherever the object is).

mod common;

use common::{arm_limits, box_turn, carrying_follower, check_segment, join, paper_box};
use dcm_holm::PrimitiveKind;
use dcm_planner::{PlannerConfig, SegmentResult, plan};
use dcm_search::box_task;

/// Plans the box from `start_deg` to `goal_deg` with the carrying follower, the hands under the
/// bottom face at `start_offsets` (m) from its centre, checks every segment and that the joined
/// plan leaves from the exact start and ends at the exact goal, at rest, within the goal band,
/// and returns the segments.
fn turn(start_deg: f64, goal_deg: f64, start_offsets: [f64; 2]) -> Vec<SegmentResult> {
    let object = paper_box();
    let goal = goal_deg.to_radians();
    let partner = carrying_follower(goal);
    let config = PlannerConfig::for_object(&object, arm_limits());
    let mut task = box_turn(&object, goal);
    task.start_phi = start_deg.to_radians();
    task.start_contacts = box_task::bottom_contacts(&object, 16, start_offsets).unwrap();
    let stream = plan(&object, &partner, config.clone(), &task).unwrap();
    let results: Vec<_> = stream.map(Result::unwrap).collect();
    for r in &results {
        check_segment(r, &object, &partner, &config);
    }
    let whole = join(&results);
    let first = whole.knots.first().unwrap();
    assert!(
        (first.pose.phi - task.start_phi).abs() < 1e-12,
        "{start_deg} -> {goal_deg}: starts at {:.3} deg",
        first.pose.phi.to_degrees()
    );
    let end = whole.knots.last().unwrap();
    let band = config.goal_tolerance;
    assert!(
        (end.pose.phi - goal).abs() <= band.angle + 1e-7,
        "{start_deg} -> {goal_deg}: ends at {:.3} deg",
        end.pose.phi.to_degrees()
    );
    assert!(end.velocity.phi.abs() <= band.angular_speed + 1e-7);
    results
}

/// The box task's start (`common::box_turn`): the left hand under the bottom's end, the right
/// under its centre.
const BOX_TURN_START: [f64; 2] = [0.252, 0.0];

#[test]
fn a_goal_of_minus_55_degrees_is_reached() {
    turn(0.0, -55.0, BOX_TURN_START);
}

#[test]
fn a_goal_of_45_degrees_is_reached() {
    turn(0.0, 45.0, BOX_TURN_START);
}

#[test]
fn a_start_off_the_grid_turns_to_the_grid_before_its_first_regrasp() {
    let results = turn(-12.0, 90.0, BOX_TURN_START);
    // The path begins with a regrasp at 0 deg, whose one-hand hold the outer level checked
    // there: a rotation from -12 deg to 0 deg comes first.
    let kinds: Vec<_> = results.iter().map(|r| r.segment.primitive.kind).collect();
    assert_eq!(
        kinds[..2],
        [PrimitiveKind::CntCnt, PrimitiveKind::CntCnt2Sw]
    );
    assert_eq!(results[0].segment.goal_phi, 0.0);
}

#[test]
fn a_stalled_box_in_the_goals_discrete_state_is_carried_to_the_goal_in_one_segment() {
    // A plan made anew with the box at the goal's orientation but 7 cm below and 4 cm to the
    // right of its goal position: the path has no transition, and one Cnt&Cnt carries the box
    // to the goal with the contacts held.
    let object = paper_box();
    let partner = carrying_follower(0.0);
    let config = PlannerConfig::for_object(&object, arm_limits());
    let task = box_turn(&object, 0.0);
    let mut stream = plan(&object, &partner, config.clone(), &task).unwrap();
    let [cx, cz] = config.search.centre;
    stream.set_start_position([cx - 0.04, cz - 0.07]).unwrap();
    stream.set_goal_position([cx, cz]).unwrap();
    assert_eq!(stream.remaining(), 0, "the outer level has nothing to plan");
    let results: Vec<_> = stream.map(Result::unwrap).collect();
    assert_eq!(results.len(), 1);
    let r = &results[0];
    assert_eq!(r.segment.primitive.kind, PrimitiveKind::CntCnt);
    check_segment(r, &object, &partner, &config);
    let (first, last) = (r.plan.knots.first().unwrap(), r.plan.knots.last().unwrap());
    assert!((first.pose.x - (cx - 0.04)).abs() < 1e-12);
    assert!((first.pose.z - (cz - 0.07)).abs() < 1e-12);
    let band = config.goal_tolerance;
    for miss in [last.pose.x - cx, last.pose.z - cz] {
        assert!(
            miss.abs() <= band.position + 1e-7,
            "ends {miss} m off the goal"
        );
    }
    assert_eq!(
        [first.left.contact.beta, first.right.contact.beta],
        [last.left.contact.beta, last.right.contact.beta]
    );
    // At the goal itself there is nothing to plan.
    let at_goal: Vec<_> = plan(&object, &partner, config, &task).unwrap().collect();
    assert!(at_goal.is_empty());
}

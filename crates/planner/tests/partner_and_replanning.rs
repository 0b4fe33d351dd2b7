//! The inner level departing from the outer level's path for a partner who does not support
//! the rotation (Fig. 16), and replanning after a goal change mid-plan (Fig. 17/18).

mod common;

use std::f64::consts::FRAC_PI_2;

use common::{arm_limits, box_turn, carrying_follower, check_segment, join, paper_box};
use dcm_planner::{PlannerConfig, SegmentResult, plan};
use dcm_search::box_task;

/// How far (rad) the optimized orientation leaves the range the outer level's path spans over
/// a segment (from its start node's orientation to its target's).
fn departure(r: &SegmentResult, discrete_start: f64) -> f64 {
    let (lo, hi) = (
        discrete_start.min(r.segment.goal_phi),
        discrete_start.max(r.segment.goal_phi),
    );
    r.plan
        .knots
        .iter()
        .map(|k| (lo - k.pose.phi).max(k.pose.phi - hi).max(0.0))
        .fold(0.0, f64::max)
}

#[test]
fn a_partner_who_does_not_support_the_rotation_makes_the_plan_depart_from_the_outer_path() {
    let object = paper_box();
    // Fig. 15/16: K and D on phi zero, no share of the weight.
    let partner = box_task::partner(FRAC_PI_2, 0.0, 0.0).unwrap();
    let config = PlannerConfig::for_object(&object, arm_limits());
    let task = box_turn(&object, FRAC_PI_2);
    let mut stream = plan(&object, &partner, config.clone(), &task).unwrap();
    let results: Vec<SegmentResult> = stream.by_ref().map(Result::unwrap).collect();
    for r in &results {
        check_segment(r, &object, &partner, &config);
    }
    let whole = join(&results);
    let end = whole.knots.last().unwrap();
    assert!((end.pose.phi - FRAC_PI_2).abs() <= config.goal_tolerance.angle + 1e-7);
    // The plan first turns the object away from the goal.
    let lowest = whole
        .knots
        .iter()
        .map(|k| k.pose.phi)
        .fold(f64::MAX, f64::min);
    assert!(lowest < -20f64.to_radians(), "lowest {lowest}");
    // Inside the segments the inner level leaves the outer level's orientations: the object
    // turns while one hand regrasps, where the discrete path keeps it still.
    let mut worst = 0.0_f64;
    for r in &results {
        let steps = &stream.paths()[r.segment.search].steps;
        worst = worst.max(departure(r, steps[r.segment.from_step].phi));
    }
    eprintln!(
        "{} segments; lowest {:.1} deg; largest departure from the outer path {:.1} deg",
        results.len(),
        lowest.to_degrees(),
        worst.to_degrees()
    );
    assert!(worst > 3f64.to_radians(), "departure {worst}");
}

#[test]
fn a_goal_change_at_rest_joins_without_a_jump_and_changes_the_contact_sequence() {
    goal_change_after(3);
}

/// The first segment breaks the left hand's contact: the replan finishes that regrasp under
/// the new partner, then searches from the node it lands on.
#[test]
fn a_goal_change_while_a_hand_swings_finishes_the_regrasp_first() {
    goal_change_after(1);
}

/// Box 150 -> -55 deg (Fig. 17/18): the goal changes once `handed_out` segments are taken.
fn goal_change_after(handed_out: usize) {
    let object = paper_box();
    let (first_goal, new_goal) = (150f64.to_radians(), -55f64.to_radians());
    let config = PlannerConfig::for_object(&object, arm_limits());
    let task = box_turn(&object, first_goal);
    let old_partner = carrying_follower(first_goal);
    let mut stream = plan(&object, &old_partner, config.clone(), &task).unwrap();
    let old_path = stream.path().clone();
    let mut results: Vec<SegmentResult> = Vec::new();
    // Execution has reached past the goal change plus the planning latency once these
    // segments are taken.
    for _ in 0..handed_out {
        results.push(stream.next().unwrap().unwrap());
    }
    let swinging = results[handed_out - 1].reached_contacts.contains(&None);
    assert_eq!(swinging, handed_out == 1);
    let switch_time = stream.time_reached();
    let new_partner = carrying_follower(new_goal);
    let replanning = std::time::Instant::now();
    stream.replan(new_goal, new_partner).unwrap();
    assert_eq!(stream.searches(), 2 + stream.re_searches());
    results.push(stream.next().unwrap().unwrap());
    let latency = replanning.elapsed();
    results.extend(stream.by_ref().map(Result::unwrap));
    let full = replanning.elapsed();
    for (k, r) in results.iter().enumerate() {
        let partner = if k < handed_out {
            &old_partner
        } else {
            &new_partner
        };
        check_segment(r, &object, partner, &config);
    }
    let whole = join(&results);
    assert!((whole.duration() - stream.time_reached()).abs() < 1e-9);
    let end = whole.knots.last().unwrap();
    assert!(
        (end.pose.phi - new_goal).abs() <= config.goal_tolerance.angle + 1e-7,
        "ends at {} deg",
        end.pose.phi.to_degrees()
    );
    // The new path starts at the node where the old plan was left (after the pending regrasp
    // if a hand was swinging) and takes other contacts than the old path's remainder.
    let new_path = &stream.paths()[1];
    let reached = results[if swinging { handed_out } else { handed_out - 1 }].segment;
    assert_eq!(
        new_path.steps[0].state,
        old_path.steps[reached.to_step].state
    );
    let contacts = |steps: &[dcm_search::PlanStep]| -> Vec<(usize, usize)> {
        let mut seq: Vec<(usize, usize)> = steps
            .iter()
            .map(|s| (s.left.index, s.right.index))
            .collect();
        seq.dedup();
        seq
    };
    let old_rest = contacts(&old_path.steps[reached.to_step..]);
    let new_seq = contacts(&new_path.steps);
    assert_ne!(old_rest, new_seq);
    eprintln!(
        "goal change at {switch_time:.1} s; old contacts after it {old_rest:?}, new {new_seq:?}; \
         {} segments, plan {:.1} s; first new segment after {:.1} ms, all after {:.1} ms",
        results.len(),
        whole.duration(),
        latency.as_secs_f64() * 1e3,
        full.as_secs_f64() * 1e3
    );
}

//! The sliding window of Sec. V: when the inner level finds a transition of the discrete path
//! infeasible, the outer level searches again from the node reached without that transition,
//! and the stream continues with the new segments instead of handing out a fallback.

mod common;

use std::f64::consts::FRAC_PI_2;

use common::paper_box;
use dcm_holm::PrimitiveKind;
use dcm_planner::{PlannerConfig, SegmentResult, plan};
use dcm_search::{DyadicTask, box_task};

#[test]
fn an_infeasible_regrasp_is_searched_around_from_the_node_reached() {
    let object = paper_box();
    // A partner leading the rotation (K_phi = 15 N m/rad toward 90 deg) pulls with 23.6 N m at
    // the start; the outer level's own rules (not matched to the inner level's partner) let a
    // hand at the bottom's centre hold alone there, which the inner level cannot realize.
    let partner = box_task::partner(FRAC_PI_2, 15.0, 1.0).unwrap();
    let search = box_task::reach_params(box_task::MEASURED_REACH_FLOOR);
    let mut config = PlannerConfig::for_object(&object, search);
    config.match_partner_model = false;
    // One re-search, so the test stays short.
    config.max_searches = 2;
    let task = DyadicTask {
        start_phi: 0.0,
        start_contacts: box_task::bottom_contacts(&object, 16, [0.252, -0.252]).unwrap(),
        goal_phi: FRAC_PI_2,
        goal_contacts: None,
    };
    let mut stream = plan(&object, &partner, config, &task).unwrap();
    let first_path = stream.path().clone();
    // Take segments until the first one of the second search.
    let mut results: Vec<SegmentResult> = Vec::new();
    while stream.searches() < 2 || results.last().is_none_or(|r| r.segment.search == 0) {
        match stream.next() {
            Some(r) => results.push(r.unwrap()),
            None => break,
        }
    }
    assert_eq!(stream.searches(), 2);
    assert_eq!(stream.re_searches(), 1);
    assert_eq!(stream.rejected_attempts(), 1);
    // Everything handed out from the first path converged: the infeasible regrasp was not.
    let from_first: Vec<&SegmentResult> =
        results.iter().filter(|r| r.segment.search == 0).collect();
    assert!(from_first.iter().all(|r| !r.is_fallback()));
    let rejected = first_path.steps[from_first.last().unwrap().segment.to_step..]
        .windows(2)
        .next()
        .map(|w| (w[0].state, w[1].state))
        .unwrap();
    // The second path starts at the node reached and avoids the rejected transition.
    let second = &stream.paths()[1];
    assert_eq!(second.steps[0].state, rejected.0);
    assert!(
        second
            .steps
            .windows(2)
            .all(|w| (w[0].state, w[1].state) != rejected)
    );
    // The first segment of the second search starts where the last one of the first ended.
    let joint = &results[results.len() - 2..];
    let (end, start) = (
        joint[0].plan.knots.last().unwrap(),
        joint[1].plan.knots.first().unwrap(),
    );
    assert_eq!(end.pose, start.pose);
    assert_eq!(end.velocity, start.velocity);
    assert!(
        from_first
            .iter()
            .any(|r| r.segment.primitive.kind == PrimitiveKind::CntSw2Cnt)
    );
    eprintln!(
        "rejected {:?} -> {:?}; new path {:?}",
        rejected.0,
        rejected.1,
        second.steps.iter().map(|s| s.state).collect::<Vec<_>>()
    );
}

#[test]
fn a_hand_landing_nearer_another_contact_makes_the_outer_level_search_from_there() {
    let object = common::paper_box();
    let partner = common::carrying_follower(FRAC_PI_2);
    let mut config = PlannerConfig::for_object(&object, common::arm_limits());
    // The inner level may land a hand up to 0.4 rad from its discrete target: more than half
    // the spacing of the box's contacts, so it can end nearer a neighbour.
    config.landing_window = 0.4;
    let task = common::box_turn(&object, FRAC_PI_2);
    let mut stream = plan(&object, &partner, config.clone(), &task).unwrap();
    let results: Vec<SegmentResult> = stream.by_ref().map(Result::unwrap).collect();
    for r in &results {
        common::check_segment(r, &object, &partner, &config);
    }
    let changed: Vec<usize> = (0..results.len())
        .filter(|&k| results[k].structure_changed)
        .collect();
    assert!(!changed.is_empty());
    let mut followed = 0;
    for &k in &changed {
        let (r, next) = (&results[k], &results[k + 1]);
        let reached = r.reached_contacts.map(Option::unwrap);
        assert_ne!(
            reached,
            r.segment.goal_contacts.map(|c| c.index),
            "a change means another contact than planned"
        );
        // The next segment comes from a newer search that starts at the node reached, unless
        // no path from there avoids the transitions already found wanting: then the old path
        // goes on from where the hands are (the join below checks the continuity).
        if next.segment.search > r.segment.search {
            followed += 1;
            let start = stream.paths()[next.segment.search].steps[0].state;
            assert_eq!([usize::from(start.left), usize::from(start.right)], reached);
        }
    }
    assert!(followed > 0);
    assert_eq!(
        stream.re_searches(),
        followed + stream.rejected_attempts(),
        "every re-search follows a change or a rejected transition"
    );
    let whole = common::join(&results);
    let end = whole.knots.last().unwrap();
    assert!((end.pose.phi - FRAC_PI_2).abs() <= config.goal_tolerance.angle + 1e-7);
    eprintln!(
        "{} segments, {} structure changes, {} searches",
        results.len(),
        changed.len(),
        stream.searches()
    );
}

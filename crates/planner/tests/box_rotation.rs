//! The bilevel loop on the paper's box turned by 90 deg under the arms' reach limits (Fig. 19):
//! each arm regrasps at least once, every segment converges and passes the verifier, and the
//! segments join into one continuous plan that ends at the goal.

mod common;

use std::f64::consts::FRAC_PI_2;
use std::time::Instant;

use common::{arm_limits, box_turn, carrying_follower, check_segment, join, paper_box};
use dcm_planner::{PlannerConfig, plan, plan_with, segments_with_runs};
use dcm_search::Transition;

#[test]
fn ninety_degrees_under_the_arm_limits_needs_a_regrasp_per_arm() {
    let object = paper_box();
    let partner = carrying_follower(FRAC_PI_2);
    let config = PlannerConfig::for_object(&object, arm_limits());
    let task = box_turn(&object, FRAC_PI_2);
    let begun = Instant::now();
    let mut stream = plan(&object, &partner, config.clone(), &task).unwrap();
    let path = stream.path().clone();
    assert!(path.count(Transition::RegraspLeft) >= 1, "{path:?}");
    assert!(path.count(Transition::RegraspRight) >= 1, "{path:?}");
    let expected = segments_with_runs(&path, config.max_rotation_steps).unwrap();
    assert_eq!(stream.remaining(), expected.len());

    // Receding horizon: the first segment comes out alone.
    let mut results = vec![stream.next().unwrap().unwrap()];
    let first = begun.elapsed();
    assert_eq!(stream.remaining(), expected.len() - 1);
    results.extend(stream.by_ref().map(Result::unwrap));
    for r in &results {
        check_segment(r, &object, &partner, &config);
    }
    // No re-search was needed, so the segments are the first path's.
    assert_eq!(stream.searches(), 1 + stream.re_searches());
    if stream.searches() == 1 {
        let got: Vec<_> = results.iter().map(|r| r.segment).collect();
        assert_eq!(got, expected);
    }
    let whole = join(&results);
    assert!((whole.duration() - stream.time_reached()).abs() < 1e-9);
    let end = whole.knots.last().unwrap();
    assert!((end.pose.phi - FRAC_PI_2).abs() <= config.goal_tolerance.angle + 1e-7);
    let explored: usize = stream.paths().iter().map(|p| p.explored).sum();
    assert_eq!(stream.explored_nodes(), explored);
    let total = begun.elapsed();
    eprintln!(
        "{} segments, {} searches, {} explored; first segment {:.0} ms, all {:.0} ms; plan {:.1} s",
        results.len(),
        stream.searches(),
        stream.explored_nodes(),
        first.as_secs_f64() * 1e3,
        total.as_secs_f64() * 1e3,
        whole.duration()
    );

    // The primitives the stream built serve the next plan unchanged: the same segments, the
    // same iterations and the same plan, and nothing is built again.
    let library = stream.into_library();
    let (built, build_time) = (library.len(), library.build_time());
    assert!(built >= 3, "Cnt&Cnt and a regrasp pair: {library:?}");
    let mut again = plan_with(&object, &partner, config.clone(), &task, library).unwrap();
    let repeated: Vec<_> = again.by_ref().map(Result::unwrap).collect();
    assert_eq!(repeated.len(), results.len());
    for (a, b) in results.iter().zip(&repeated) {
        assert_eq!(a.segment, b.segment);
        assert_eq!(a.iterations, b.iterations, "segment {}", a.index);
        assert_eq!(a.plan.knots.len(), b.plan.knots.len());
        for (x, y) in a.plan.knots.iter().zip(&b.plan.knots) {
            assert!((x.pose.phi - y.pose.phi).abs() < 1e-9 && (x.t - y.t).abs() < 1e-9);
        }
    }
    let library = again.into_library();
    assert_eq!((library.len(), library.build_time()), (built, build_time));
}

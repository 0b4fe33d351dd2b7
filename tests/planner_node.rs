//! The planner process as the run starts it (`hil node planner`), with this test in the place of
//! the simulator and the human: the plan comes out segment by segment as the receding horizon
//! reaches it, joins without a jump, ends at the goal, and a new intent makes a replan that
//! takes over exactly where the handed-out segments end and reaches the new goal.

mod support;

use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};

use dcm_msgs::{
    DCM_PLAN, DcmPlan, HIL_EVENT, HilEvent, OBJECT_MEASURED, PARTNER_INTENT, PartnerIntent,
    Transport,
};
use support::{Node, private_url};

/// The box of box_90deg with a partner who follows the rotation and carries half the weight
/// (the planner's follower): its plans regrasp, so they have several segments.
const PARTNER: &str =
    "stiffness = [500.0, 500.0, 0.0]\ndamping = [50.0, 50.0, 1.0]\nload_share = 0.5";

const HORIZON_S: f64 = 2.0;

fn intent(goal_deg: f64) -> PartnerIntent {
    PartnerIntent {
        utime: 0,
        goal_pose: [0.0, 1.13, goal_deg.to_radians()],
        goal_velocity: [0.0; 3],
        stiffness: [500.0, 500.0, 0.0],
        damping: [50.0, 50.0, 1.0],
        load_share: 0.5,
    }
}

const START: [f64; 3] = [0.0, 1.13, 0.0];

/// Where the plans received so far put the object at `t_s`, as a robot executing them would
/// move it: the newest plan that has taken over, linearly between its knots, held after its last
/// one handed out; the start pose before the first plan takes over.
fn planned_pose(plans: &[DcmPlan], t_s: f64) -> [f64; 3] {
    let Some(id) = plans
        .iter()
        .filter(|s| s.takeover_utime as f64 * 1e-6 <= t_s)
        .map(|s| s.plan_id)
        .max()
    else {
        return START;
    };
    let knots: Vec<(f64, [f64; 3])> = plans
        .iter()
        .filter(|s| s.plan_id == id)
        .flat_map(|s| {
            let takeover = s.takeover_utime as f64 * 1e-6;
            s.knots.iter().map(move |k| (takeover + k.t, k.pose))
        })
        .collect();
    let after = knots.partition_point(|(t, _)| *t <= t_s);
    match (after.checked_sub(1).map(|i| knots[i]), knots.get(after)) {
        (Some((t0, p0)), Some(&(t1, p1))) if t1 > t0 => {
            let s = (t_s - t0) / (t1 - t0);
            [0, 1, 2].map(|i| p0[i] + s * (p1[i] - p0[i]))
        }
        (Some((_, p)), _) => p,
        (None, _) => knots[0].1,
    }
}

/// The simulated time up to which the planner's newest announced plan (`planning`) lets the
/// simulator run, while that plan has neither come nor failed (s).
fn awaited_at(events: &[HilEvent]) -> Option<f64> {
    let i = events.iter().rposition(|e| e.kind == "planning")?;
    let done = events[i + 1..]
        .iter()
        .any(|e| matches!(e.kind.as_str(), "plan" | "replan" | "plan_failed"));
    (!done).then_some(events[i].value)
}

/// Segment `k`'s start in simulated time (s).
fn start_s(segment: &DcmPlan) -> f64 {
    (segment.takeover_utime as f64 * 1e-6) + segment.knots[0].t
}

/// The segments of one plan join without a jump in time, pose or velocity.
fn check_joined(segments: &[DcmPlan]) {
    for (k, pair) in segments.windows(2).enumerate() {
        let (end, start) = (pair[0].knots.last().unwrap(), &pair[1].knots[0]);
        assert!(
            (end.t - start.t).abs() < 1e-9,
            "segment {k}: {} -> {}",
            end.t,
            start.t
        );
        for i in 0..3 {
            assert!(
                (end.pose[i] - start.pose[i]).abs() < 1e-6,
                "segment {k} pose"
            );
            assert!(
                (end.velocity[i] - start.velocity[i]).abs() < 1e-6,
                "segment {k} velocity"
            );
        }
        assert_eq!(pair[1].segment, pair[0].segment + 1);
    }
}

/// A planner node on a private URL, this test's transport on it, and what it has published.
struct Run {
    _dir: tempfile::TempDir,
    node: Node,
    lcm: Transport,
    plans: Rc<RefCell<Vec<DcmPlan>>>,
    events: Rc<RefCell<Vec<HilEvent>>>,
}

/// Starts the planner with `flags` (besides the horizon) on a private URL, with this test's
/// transport listening to its plans and events.
fn start_node(flags: &[&str]) -> Run {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("follower_turn.toml");
    std::fs::write(&path, support::box_scenario("follower_turn", 90.0, PARTNER)).unwrap();
    let path = path.display().to_string();
    let url = private_url();
    let horizon = HORIZON_S.to_string();
    let mut args = vec!["planner", &path, "--lcm-url", &url, "--horizon-s", &horizon];
    args.extend_from_slice(flags);
    let node = Node::start(&args);
    let mut lcm = Transport::open(&url).unwrap();
    let plans: Rc<RefCell<Vec<DcmPlan>>> = Rc::default();
    let events: Rc<RefCell<Vec<HilEvent>>> = Rc::default();
    let sink = Rc::clone(&plans);
    lcm.subscribe(DCM_PLAN, move |m: DcmPlan| sink.borrow_mut().push(m))
        .unwrap();
    let sink = Rc::clone(&events);
    lcm.subscribe(HIL_EVENT, move |m: HilEvent| sink.borrow_mut().push(m))
        .unwrap();
    Run {
        _dir: dir,
        node,
        lcm,
        plans,
        events,
    }
}

/// Tells `run`'s node the intent and the object at `pose`, again and again, until `until` holds
/// for what it published (the node subscribes only once it runs).
fn tell_until(run: &mut Run, pose: [f64; 3], until: impl Fn(&Run) -> bool) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while !until(run) {
        assert!(Instant::now() < deadline, "{:?}", run.events.borrow());
        run.lcm.publish(PARTNER_INTENT, &intent(90.0)).unwrap();
        run.lcm
            .publish(OBJECT_MEASURED, &support::object_state(0.0, pose, [0.0; 3]))
            .unwrap();
        run.lcm.handle_timeout(Duration::from_millis(200)).unwrap();
    }
}

/// Starts the planner with `flags` and tells it the intent and the start state until its
/// first segment comes.
fn start_planning_with(flags: &[&str]) -> Run {
    let mut run = start_node(flags);
    tell_until(&mut run, START, |r| !r.plans.borrow().is_empty());
    run
}

fn start_planning() -> Run {
    start_planning_with(&["--grasp-s", "0"])
}

#[test]
fn the_first_plan_takes_over_after_the_latency_and_the_grasp() {
    let Run {
        _dir,
        mut node,
        lcm,
        plans,
        ..
    } = start_planning_with(&["--grasp-s", "2.5", "--latency", "fixed:40"]);
    let first = plans.borrow()[0].clone();
    assert_eq!(first.takeover_utime, 2_540_000, "{first:?}");
    support::stop(&lcm, 0);
    let counts = node.counts_within(Duration::from_secs(5));
    assert_eq!(counts["plans"], 1, "{counts}");
}

#[test]
fn the_planner_hands_out_segments_on_its_horizon_and_replans_on_a_new_intent() {
    let Run {
        _dir,
        mut node,
        mut lcm,
        plans,
        events,
    } = start_planning();
    let deadline = Instant::now() + Duration::from_secs(30);
    lcm.publish_bytes("PARTNER_INTENT", &[1, 2, 3]).unwrap();
    // At 0 s nothing beyond the horizon is handed out, however long one waits.
    lcm.handle_timeout(Duration::from_millis(500)).unwrap();
    let first = plans.borrow()[0].clone();
    assert_eq!((first.plan_id, first.segment), (0, 0));
    assert_eq!(first.from_pose, [0.0, 1.13, 0.0]);
    for i in 0..3 {
        assert!((first.knots[0].pose[i] - first.from_pose[i]).abs() < 1e-9);
    }
    assert!(first.takeover_utime >= 0 && first.takeover_utime < 5_000_000);
    assert!(first.intent_goal[2] > 1.5 && first.converged == 1);
    assert!(plans.borrow().iter().all(|s| start_s(s) < HORIZON_S));
    assert!(
        plans.borrow().iter().all(|s| s.last == 0),
        "a 90 deg turn is longer than 2 s"
    );

    // Time goes on; at 2 s the partner wants the box back at 0 deg.
    let mut t = 0.0;
    let mut replanned_at = None;
    while !plans.borrow().iter().any(|s| s.plan_id == 1 && s.last == 1) {
        assert!(Instant::now() < deadline, "the replan did not finish");
        t += 0.25;
        if t >= 2.0 && replanned_at.is_none() {
            lcm.publish(PARTNER_INTENT, &intent(0.0)).unwrap();
            replanned_at = Some(plans.borrow().len());
        }
        // As the simulator does: no state past a plan's announced take-over before the plan.
        while awaited_at(&events.borrow()).is_some_and(|at| at <= t) {
            assert!(Instant::now() < deadline, "the announced plan did not come");
            lcm.handle_timeout(Duration::from_millis(50)).unwrap();
        }
        let pose = planned_pose(&plans.borrow(), t);
        lcm.publish(OBJECT_MEASURED, &support::object_state(t, pose, [0.0; 3]))
            .unwrap();
        lcm.handle_timeout(Duration::from_millis(50)).unwrap();
        if let Some(s) = plans.borrow().last() {
            assert!(
                start_s(s) < t + HORIZON_S + 0.25,
                "{} handed out at {t}",
                start_s(s)
            );
        }
    }
    let plans = plans.borrow().clone();
    let old: Vec<DcmPlan> = plans.iter().filter(|s| s.plan_id == 0).cloned().collect();
    let new: Vec<DcmPlan> = plans.iter().filter(|s| s.plan_id == 1).cloned().collect();
    check_joined(&old);
    check_joined(&new);
    assert!(
        old.len() >= 2 && !old.iter().any(|s| s.last == 1),
        "cut short by the replan"
    );
    // The new plan takes over where the handed-out segments of the old one end, from that state.
    let end = old.last().unwrap().knots.last().unwrap();
    let handed_out_end = old[0].takeover_utime as f64 * 1e-6 + end.t;
    assert!((new[0].takeover_utime as f64 * 1e-6 - handed_out_end).abs() < 1e-6);
    assert!(new[0].knots[0].t.abs() < 1e-9);
    for i in 0..3 {
        assert!((new[0].knots[0].pose[i] - end.pose[i]).abs() < 1e-9);
        assert!((new[0].from_pose[i] - end.pose[i]).abs() < 1e-9);
    }
    let last = new.last().unwrap().knots.last().unwrap();
    assert!(
        last.pose[2].abs() < 5f64.to_radians(),
        "ends at {} rad",
        last.pose[2]
    );
    assert!(new.iter().all(|s| s.intent_goal[2] == 0.0));
    // The replan, whose last segment went out, says how long making all of it took; the first
    // plan, cut short, never completed.
    lcm.handle_until(Duration::from_secs(5), || {
        events.borrow().iter().any(|e| e.kind == "plan_complete")
    })
    .unwrap();
    let kinds: Vec<String> = events.borrow().iter().map(|e| e.kind.clone()).collect();
    assert_eq!(
        kinds,
        ["plan", "planning", "replan", "plan_complete"],
        "{:?}",
        events.borrow()
    );
    let complete = events.borrow()[3].clone();
    assert!(
        complete
            .message
            .starts_with(&format!("plan 1 complete: {} segments", new.len())),
        "{complete:?}"
    );
    // The whole plan took at least its first segment's time.
    let first_segment_s = events.borrow()[2].value;
    assert!(
        complete.value.is_finite() && complete.value >= first_segment_s,
        "{complete:?} after {first_segment_s} s"
    );
    // The replan was announced with its take-over, where the simulator is to wait for it.
    let announced = events.borrow()[1].value;
    assert!((announced - new[0].takeover_utime as f64 * 1e-6).abs() < 1e-6);
    assert!(replanned_at.is_some());

    support::stop(&lcm, (t * 1e6) as i64);
    let counts = node.counts_within(Duration::from_secs(5));
    let heard: Vec<String> = events.borrow().iter().map(|e| e.message.clone()).collect();
    assert_eq!(counts["plans"], 2, "{counts} {heard:?}");
    assert_eq!(counts["failed_plans"], 0, "{counts}");
    assert_eq!(counts["rejected"], 1, "{counts}");
    assert_eq!(counts["segments"].as_u64().unwrap(), plans.len() as u64);
}

#[test]
fn an_object_that_leaves_the_plan_is_planned_for_anew_from_where_it_is() {
    let Run {
        _dir,
        mut node,
        mut lcm,
        plans,
        events,
    } = start_planning();
    // The object follows the plan for a second, then is 0.3 rad further on than planned.
    let mut t = 0.0;
    while t < 1.0 {
        t += 0.25;
        let pose = planned_pose(&plans.borrow(), t);
        lcm.publish(OBJECT_MEASURED, &support::object_state(t, pose, [0.0; 3]))
            .unwrap();
        lcm.handle_timeout(Duration::from_millis(50)).unwrap();
    }
    assert!(
        events.borrow().iter().all(|e| e.kind == "plan"),
        "{:?}",
        events.borrow()
    );
    let mut off = planned_pose(&plans.borrow(), t + 0.25);
    off[2] += 0.3;
    t += 0.25;
    let moving = [0.02, -0.01, 0.1];
    lcm.publish(OBJECT_MEASURED, &support::object_state(t, off, moving))
        .unwrap();
    lcm.handle_until(Duration::from_secs(10), || {
        plans.borrow().iter().any(|s| s.plan_id == 1)
            && events.borrow().iter().any(|e| e.kind == "replan")
    })
    .unwrap();
    let replan = events.borrow().iter().find(|e| e.kind == "replan").cloned();
    let replan = replan.expect("a replan when the object left the plan");
    assert!(replan.message.contains("left the plan"), "{replan:?}");
    let first = plans
        .borrow()
        .iter()
        .find(|s| s.plan_id == 1)
        .cloned()
        .unwrap();
    assert_eq!(first.segment, 0);
    assert_eq!(first.from_pose, off, "planned from the measured pose");
    assert!(
        first.takeover_utime >= (t * 1e6) as i64,
        "after the planning time"
    );
    for (planned, measured) in first.knots[0].pose.iter().zip(off) {
        assert!((planned - measured).abs() < 1e-9);
    }
    // It leaves moving as the object moves.
    assert_eq!(first.from_velocity, moving);
    for (planned, measured) in first.knots[0].velocity.iter().zip(moving) {
        assert!((planned - measured).abs() < 1e-9, "{:?}", first.knots[0]);
    }
    support::stop(&lcm, (t * 1e6) as i64);
    let counts = node.counts_within(Duration::from_secs(5));
    assert_eq!(counts["plans"], 2, "{counts}");
}

#[test]
fn a_hand_that_loses_its_contact_is_planned_for_anew() {
    let Run {
        _dir,
        mut node,
        mut lcm,
        plans,
        events,
    } = start_planning_with(&["--grasp-s", "0", "--replan-lost-s", "0.2"]);
    // The object follows the plan with both hands on it for a second, then the left hand's
    // contacts are gone while the pose stays on the plan: a slip, not a deviation.
    let touching = |t: f64, plans: &[DcmPlan], left: i32| {
        let mut state = support::object_state(t, planned_pose(plans, t), [0.0; 3]);
        state.contact_count = [left, 3];
        state
    };
    let step = 0.05;
    let mut t = 0.0;
    while t < 1.0 {
        t += step;
        let state = touching(t, &plans.borrow(), 3);
        lcm.publish(OBJECT_MEASURED, &state).unwrap();
        lcm.handle_timeout(Duration::from_millis(20)).unwrap();
    }
    let left_holds = |plans: &[DcmPlan], t: f64| {
        plans.iter().filter(|s| s.plan_id == 0).any(|s| {
            let at = t - s.takeover_utime as f64 * 1e-6;
            s.knots
                .windows(2)
                .any(|k| k[0].t <= at && at <= k[1].t && k[0].phase[0] == 0 && k[1].phase[0] == 0)
        })
    };
    assert!(
        left_holds(&plans.borrow(), 1.0) && left_holds(&plans.borrow(), 1.4),
        "the test needs the left hand in contact from 1.0 s to 1.4 s"
    );
    assert!(
        events.borrow().iter().all(|e| e.kind == "plan"),
        "no replan while both hands touch: {:?}",
        events.borrow()
    );
    let lost_at = t;
    while t < lost_at + 0.4 && !events.borrow().iter().any(|e| e.kind == "replan") {
        t += step;
        let state = touching(t, &plans.borrow(), 0);
        lcm.publish(OBJECT_MEASURED, &state).unwrap();
        lcm.handle_timeout(Duration::from_millis(50)).unwrap();
    }
    lcm.handle_until(Duration::from_secs(10), || {
        events.borrow().iter().any(|e| e.kind == "replan")
    })
    .unwrap();
    let replan = events.borrow().iter().find(|e| e.kind == "replan").cloned();
    let replan = replan.expect("a replan when the left hand lost its contact");
    assert!(
        replan.message.contains("the left hand lost its contact"),
        "{replan:?}"
    );
    // Not before the contact had been gone for 0.2 s.
    assert!(
        replan.utime as f64 * 1e-6 >= lost_at + 0.2 - 1e-9,
        "{replan:?} (lost after {lost_at} s)"
    );
    support::stop(&lcm, (t * 1e6) as i64);
    let counts = node.counts_within(Duration::from_secs(5));
    assert_eq!(counts["plans"], 2, "{counts}");
}

#[test]
fn a_plan_with_no_segment_is_reported_failed_so_the_simulator_does_not_wait_for_it() {
    let mut run = start_node(&["--latency", "fixed:40"]);
    // The object is already at the goal: the outer level has nothing to plan.
    let at_goal = [START[0], START[1], 90f64.to_radians()];
    tell_until(&mut run, at_goal, |r| {
        r.events.borrow().iter().any(|e| e.kind == "plan_failed")
    });
    let Run {
        _dir,
        mut node,
        lcm,
        plans,
        events,
    } = run;
    let events = events.borrow();
    let announced = events.iter().position(|e| e.kind == "planning");
    let failed = events.iter().position(|e| e.kind == "plan_failed");
    assert!(announced.is_some() && announced < failed, "{events:?}");
    let failed = &events[failed.unwrap()];
    assert!(failed.message.contains("no segment"), "{failed:?}");
    assert!(plans.borrow().is_empty(), "{:?}", plans.borrow());
    support::stop(&lcm, 0);
    let counts = node.counts_within(Duration::from_secs(5));
    assert_eq!(counts["plans"], 0, "{counts}");
}

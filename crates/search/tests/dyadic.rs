//! The dyadic outer level on the paper's box (0.63 m x 0.36 m, 10 kg, mu 0.5): optimality against
//! Dijkstra, admissibility of the heuristic, the Fig. 19 regrasp structure and the path's costs
//! recomputed from its geometry.

use std::f64::consts::FRAC_PI_2;

use dcm_model::{PartnerModel, RigidObject};
use dcm_search::{
    DyadicParams, DyadicState, DyadicTask, PlanError, SearchProblem, Transition, astar, box_task,
    build_problem, dijkstra, plan_path,
};

fn paper_box() -> RigidObject {
    box_task::paper_box().unwrap()
}

/// A follower in rotation, stiff in translation toward the nominal centre.
fn follower() -> PartnerModel {
    box_task::partner(FRAC_PI_2, 0.0, 1.0).unwrap()
}

/// The robot's reachable boxes at its stance (world y, z), from the IK measurements.
fn arm_limits() -> DyadicParams {
    box_task::reach_params(box_task::MEASURED_REACH_FLOOR)
}

/// Both hands under the bottom face, 0.252 m either side of the centre.
fn bottom_start(object: &RigidObject) -> [usize; 2] {
    box_task::bottom_contacts(object, 16, [0.252, -0.252]).unwrap()
}

fn box_task(object: &RigidObject) -> DyadicTask {
    DyadicTask {
        start_phi: 0.0,
        start_contacts: bottom_start(object),
        goal_phi: FRAC_PI_2,
        goal_contacts: None,
    }
}

/// The scenarios' partner: leading in rotation (K_phi = 15 N m/rad toward the goal).
fn leader() -> PartnerModel {
    box_task::partner(FRAC_PI_2, 15.0, 1.0).unwrap()
}

#[test]
fn a_partner_leading_the_rotation_does_not_block_the_search() {
    let object = paper_box();
    let plan = plan_path(&object, &leader(), &arm_limits(), &box_task(&object)).unwrap();
    assert!((plan.steps.last().unwrap().phi - FRAC_PI_2).abs() < 1e-12);
    let left = plan.count(Transition::RegraspLeft) + plan.count(Transition::RegraspBoth);
    let right = plan.count(Transition::RegraspRight) + plan.count(Transition::RegraspBoth);
    assert!(
        left >= 1 && right >= 1,
        "regrasps left {left}, right {right}"
    );
}

#[test]
fn ninety_degree_box_rotation_needs_a_regrasp_per_arm() {
    let object = paper_box();
    let params = arm_limits();
    let plan = plan_path(&object, &follower(), &params, &box_task(&object)).unwrap();
    let left = plan.count(Transition::RegraspLeft) + plan.count(Transition::RegraspBoth);
    let right = plan.count(Transition::RegraspRight) + plan.count(Transition::RegraspBoth);
    assert!(left >= 1, "left regrasps {left}");
    assert!(right >= 1, "right regrasps {right}");
    let last = plan.steps.last().unwrap();
    assert!((last.phi - FRAC_PI_2).abs() < 1e-12);
    // Every contact of the path is inside its hand's box, left of the other hand.
    let limits = params.hand_limits.unwrap();
    for step in &plan.steps {
        let [ly, lz] = step.left.point;
        let [ry, rz] = step.right.point;
        assert!(
            limits.left.contains(&nalgebra::Vector2::new(ly, lz)),
            "{step:?}"
        );
        assert!(
            limits.right.contains(&nalgebra::Vector2::new(ry, rz)),
            "{step:?}"
        );
        assert!(ly > ry);
    }
    // Without the arms' limits the rotation needs less movement.
    let free = plan_path(
        &object,
        &follower(),
        &DyadicParams::default(),
        &box_task(&object),
    )
    .unwrap();
    assert!(free.cost < plan.cost);
}

#[test]
fn path_cost_is_the_cartesian_movement_of_its_steps() {
    let object = paper_box();
    let params = arm_limits();
    let (problem, _) = build_problem(&object, &follower(), &params, &box_task(&object)).unwrap();
    let plan = plan_path(&object, &follower(), &params, &box_task(&object)).unwrap();
    let centre = params.centre;
    let radius = |p: [f64; 2]| ((p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2)).sqrt();
    let swing = |a: usize, b: usize| {
        problem.contacts().outline_distance(a, b).unwrap() + 2.0 * params.swing_clearance
    };
    let mut total = 0.0;
    for pair in plan.steps.windows(2) {
        let (from, to) = (&pair[0], &pair[1]);
        total += match to.transition.unwrap() {
            Transition::Rotate => {
                // Arc length of both contact points about the CoM.
                (to.phi - from.phi).abs() * (radius(from.left.point) + radius(from.right.point))
            }
            Transition::RegraspLeft => swing(from.left.index, to.left.index),
            Transition::RegraspRight => swing(from.right.index, to.right.index),
            Transition::RegraspBoth => {
                swing(from.left.index, to.left.index) + swing(from.right.index, to.right.index)
            }
        };
        // World points are the outline's contact points rotated by phi about the centre.
        let c = problem.contacts().get(to.left.index).unwrap();
        let (s, co) = to.phi.sin_cos();
        let expected = [
            centre[0] + co * c.point.x - s * c.point.y,
            centre[1] + s * c.point.x + co * c.point.y,
        ];
        assert!((to.left.point[0] - expected[0]).abs() < 1e-12);
        assert!((to.left.point[1] - expected[1]).abs() < 1e-12);
    }
    assert!((total - plan.cost).abs() < 1e-9, "{total} vs {}", plan.cost);
}

#[test]
fn astar_matches_dijkstra_and_the_heuristic_never_overestimates() {
    let object = paper_box();
    let params = arm_limits();
    let task = box_task(&object);
    let (problem, start) = build_problem(&object, &follower(), &params, &task).unwrap();
    let solution = astar(&problem, start).unwrap();
    let (_, best) = dijkstra(&problem, start)
        .unwrap()
        .cheapest_goal(&problem)
        .unwrap();
    assert!(
        (solution.cost - best).abs() < 1e-12,
        "{} vs {best}",
        solution.cost
    );

    // Sample feasible states across the window; compare h with the true cost-to-go.
    let [lo, hi] = problem.phi_window();
    let n = problem.contacts().len() as u16;
    let mut sampled = 0;
    let mut with_path = 0;
    let mut tight = 0.0f64;
    let mut successors = Vec::new();
    for phi in lo..=hi {
        for l in 0..n {
            for r in (0..n).step_by(3) {
                let state = DyadicState::new(phi, l, r);
                if problem.check_state(&state).is_err()
                    || (i32::from(l) + i32::from(r) + phi).rem_euclid(2) != 0
                {
                    continue;
                }
                sampled += 1;
                let h = problem.heuristic(&state);
                assert_eq!(h > 0.0, phi != problem.goal().phi_index);
                // Consistency on every outgoing edge.
                successors.clear();
                problem.successors(&state, &mut successors);
                for (next, cost) in &successors {
                    assert!(
                        h <= cost + problem.heuristic(next) + 1e-12,
                        "{state:?} -> {next:?}"
                    );
                }
                if let Some((_, to_go)) = dijkstra(&problem, state).unwrap().cheapest_goal(&problem)
                {
                    with_path += 1;
                    assert!(h <= to_go + 1e-12, "{state:?}: h {h} > cost-to-go {to_go}");
                    if to_go > 0.0 {
                        tight = tight.max(h / to_go);
                    }
                }
            }
        }
    }
    assert!(
        sampled >= 20 && with_path >= 10,
        "{sampled} sampled, {with_path} with a path"
    );
    // Not vacuous: the bound is informative on some state (measured best ratio 0.42: kappa uses
    // the closest feasible contact pair, while paths also pay for regrasps).
    assert!(tight > 0.0, "best ratio h / cost-to-go {tight}");
    println!("best h / cost-to-go over {with_path} sampled states: {tight:.3}");
}

#[test]
fn the_heuristic_slope_is_the_least_radius_sum_over_every_feasible_state() {
    // The tables are filled as the search asks; the slope must still be the minimum over the
    // whole window, as if every state had been checked.
    let object = paper_box();
    for partner in [follower(), leader()] {
        let (problem, _) =
            build_problem(&object, &partner, &arm_limits(), &box_task(&object)).unwrap();
        let [lo, hi] = problem.phi_window();
        let contacts = problem.contacts();
        let n = contacts.len() as u16;
        let radius = |c: u16| contacts.get(usize::from(c)).unwrap().radius;
        let mut least = f64::INFINITY;
        for phi in lo..=hi {
            for l in 0..n {
                for r in 0..n {
                    if problem.check_state(&DyadicState::new(phi, l, r)).is_ok() {
                        least = least.min(radius(l) + radius(r));
                    }
                }
            }
        }
        assert!(least.is_finite());
        assert_eq!(problem.min_cost_per_radian(), least);
    }
}

#[test]
fn bad_tasks_are_clear_errors() {
    let object = paper_box();
    let params = arm_limits();
    let mut task = box_task(&object);
    task.goal_phi = f64::NAN;
    assert!(matches!(
        plan_path(&object, &follower(), &params, &task),
        Err(PlanError::BadOrientation {
            what: "goal orientation",
            ..
        })
    ));
    let mut task = box_task(&object);
    task.start_contacts = [bottom_start(&object)[1], bottom_start(&object)[0]];
    assert!(matches!(
        plan_path(&object, &follower(), &params, &task),
        Err(PlanError::StartInfeasible(_))
    ));
    let mut task = box_task(&object);
    task.start_contacts[0] = 16;
    assert!(matches!(
        plan_path(&object, &follower(), &params, &task),
        Err(PlanError::ContactIndex {
            index: 16,
            count: 16
        })
    ));
}

#[test]
fn with_the_partner_torque_as_a_load_one_hand_must_cancel_it() {
    let object = paper_box();
    let strict = DyadicParams {
        partner_torque_load: true,
        // No unbalanced torque allowed: the holding hand's pivot torque must cancel the
        // partner's 15 x pi/2 = 23.6 N m exactly.
        max_pivot_lever: 0.0,
        ..DyadicParams::default()
    };
    let task = box_task(&object);
    let [centre, left_corner] = box_task::bottom_contacts(&object, 16, [0.0, -0.252])
        .unwrap()
        .map(|c| c as u16);
    let [right_corner, _] = box_task::bottom_contacts(&object, 16, [0.252, 0.0]).unwrap();
    let (loaded, _) = build_problem(&object, &leader(), &strict, &task).unwrap();
    let (free, _) = build_problem(&object, &leader(), &DyadicParams::default(), &task).unwrap();
    // Under the centre: no pivot torque at all, so it holds only when the partner's torque is
    // no load.
    assert_eq!(free.single_hand_holds(0, centre), Some(true));
    assert_eq!(loaded.single_hand_holds(0, centre), Some(false));
    // Under the corner at y = -0.252 m a hand carrying the 98.1 N weight pivots with
    // -24.7 N m, within the friction cone's and the partner's 24.5 N of slack of -23.6 N m.
    assert_eq!(loaded.single_hand_holds(0, left_corner), Some(true));
    // The mirrored corner turns the other way: it would add to the partner's pull.
    assert_eq!(
        loaded.single_hand_holds(0, right_corner as u16),
        Some(false)
    );
    // Both hands: the torque drives the rotation and is no load (rule 4), so the same states
    // are feasible either way.
    let [lo, hi] = loaded.phi_window();
    let n = loaded.contacts().len() as u16;
    for phi in lo..=hi {
        for l in 0..n {
            for r in 0..n {
                let state = DyadicState::new(phi, l, r);
                assert_eq!(loaded.check_state(&state), free.check_state(&state));
            }
        }
    }
    // A follower exerts no torque: the rule is the strict one either way.
    let (follow, _) = build_problem(&object, &follower(), &strict, &task).unwrap();
    assert_eq!(follow.single_hand_holds(0, centre), Some(true));
    assert_eq!(follow.single_hand_holds(0, left_corner), Some(false));
}

#[test]
fn a_forbidden_transition_is_avoided_at_no_lower_cost() {
    let object = paper_box();
    let params = arm_limits();
    let task = box_task(&object);
    let first = plan_path(&object, &follower(), &params, &task).unwrap();
    let edge = (first.steps[0].state, first.steps[1].state);
    let second =
        dcm_search::plan_path_avoiding(&object, &follower(), &params, &task, &[edge]).unwrap();
    assert!(
        second
            .steps
            .windows(2)
            .all(|w| (w[0].state, w[1].state) != edge)
    );
    assert_eq!(second.steps[0].state, edge.0);
    assert!(second.cost >= first.cost - 1e-12);
    assert!((second.steps.last().unwrap().phi - FRAC_PI_2).abs() < 1e-12);
}

#[test]
fn start_and_goal_off_the_grid_are_planned_from_and_to_their_nearest_grid_orientations() {
    let object = paper_box();
    let params = arm_limits();
    for (goal_deg, grid_deg) in [(40.0, 30.0), (-55.0, -60.0), (80.0, 90.0)] {
        let mut task = box_task(&object);
        task.goal_phi = f64::to_radians(goal_deg);
        let path = plan_path(&object, &follower(), &params, &task).unwrap();
        let end = path.steps.last().unwrap().phi.to_degrees();
        assert!(
            (end - grid_deg).abs() < 1e-9,
            "goal {goal_deg}: ends at {end}"
        );
    }
    let mut task = box_task(&object);
    task.start_phi = 10f64.to_radians();
    let path = plan_path(&object, &follower(), &params, &task).unwrap();
    assert_eq!(path.steps[0].phi, 0.0);
    assert_eq!(
        dcm_search::nearest_grid_index("goal", 45f64.to_radians(), 30f64.to_radians()).unwrap(),
        2,
        "a tie goes away from zero"
    );
}

/// A goal off the grid: the goal node's contacts must pass the state rules at the exact goal as
/// well, since the inner level's last rotation carries them there. From -60 deg with these
/// contacts the goal node at -60 deg is the start itself, but at -73 deg the left hand would be
/// out of its reach box, so the path regrasps first.
#[test]
fn a_goal_off_the_grid_ends_with_contacts_that_hold_at_the_exact_goal() {
    let object = paper_box();
    let params = box_task::reach_params(box_task::PLANNER_REACH_FLOOR);
    let goal = -73f64.to_radians();
    let task = DyadicTask {
        start_phi: -60f64.to_radians(),
        start_contacts: [15, 13],
        goal_phi: goal,
        goal_contacts: None,
    };
    let partner = box_task::carrying_follower(goal).unwrap();
    let path = plan_path(&object, &partner, &params, &task).unwrap();
    let end = path.steps.last().unwrap().state;
    // The same rules on a 1 deg grid, on which -73 deg is a node.
    let fine = DyadicParams {
        phi_step: 1f64.to_radians(),
        ..params.clone()
    };
    let at_goal = DyadicTask {
        start_phi: goal,
        start_contacts: [usize::from(end.left), usize::from(end.right)],
        goal_phi: goal,
        goal_contacts: None,
    };
    let (problem, start) = dcm_search::build_problem(&object, &partner, &fine, &at_goal).unwrap();
    assert_eq!(problem.check_state(&start), Ok(()), "{path:?}");
    let unchanged = DyadicTask {
        start_contacts: task.start_contacts,
        ..at_goal
    };
    let (problem, start) = dcm_search::build_problem(&object, &partner, &fine, &unchanged).unwrap();
    assert!(
        problem.check_state(&start).is_err(),
        "the start contacts fail at -73 deg"
    );
}

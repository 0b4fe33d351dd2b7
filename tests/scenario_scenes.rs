//! The simulator's robot scene of every shipped scenario: `world.xml`'s robot with the scenario's
//! object (shape, size, mass, friction) at its start pose, stepped at the scenario's time step;
//! the box scenario's scene holds the same box as `mjcf/scene.xml`. The robot can hold every
//! shipped scenario's object at each of its goals (the check a run makes before it starts).

use std::path::{Path, PathBuf};

use dcm_hil::scene::robot_world;
use dcm_scenario::Scenario;
use dcm_sim::World;
use dcm_sim::posture::home_posture;
use dcm_sim::scene::names;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scenarios() -> Vec<Scenario> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(root().join("scenarios")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            out.push(Scenario::from_file(&path).unwrap());
        }
    }
    assert!(out.len() >= 6, "the shipped scenarios");
    out
}

fn box_90deg() -> Result<Scenario, dcm_scenario::ScenarioError> {
    Scenario::from_file(root().join("scenarios/box_90deg.toml"))
}

#[test]
fn every_scenarios_goals_are_within_the_hands_workspaces_and_one_far_above_is_not() {
    use dcm_hil::planning::{ReachError, WORKSPACE_SPACING, goals_in_reach, robot_workspaces};
    let workspaces = robot_workspaces().unwrap();
    for scenario in scenarios() {
        goals_in_reach(&scenario, workspaces, WORKSPACE_SPACING)
            .unwrap_or_else(|e| panic!("{}: {e}", scenario.name));
    }
    let mut far = box_90deg().unwrap();
    far.goal.z = 2.5;
    let refused = goals_in_reach(&far, workspaces, WORKSPACE_SPACING);
    assert!(
        matches!(&refused, Err(ReachError::Unreachable { field, .. }) if field == "goal.pose"),
        "{refused:?}"
    );
    // A later goal of the partner is checked too.
    let mut changed = Scenario::from_file(root().join("scenarios/box_goal_change.toml")).unwrap();
    changed.partner.changes[0].goal.z = -1.0;
    let refused = goals_in_reach(&changed, workspaces, WORKSPACE_SPACING);
    assert!(
        matches!(&refused, Err(ReachError::Unreachable { field, .. })
            if field == "partner.change[0].goal"),
        "{refused:?}"
    );
}

#[test]
fn every_scenario_builds_the_robot_with_its_object_at_the_start_pose() {
    for scenario in scenarios() {
        let mut world = robot_world(&scenario, &root().join("mjcf")).unwrap();
        let name = &scenario.name;
        assert_eq!(world.actuator_count(), 32, "{name}");
        assert_eq!(world.timestep(), scenario.sim.timestep_s, "{name}");
        let mass = world.body_mass(names::OBJECT_BODY).unwrap();
        assert!((mass - scenario.object.mass).abs() < 1e-9, "{name}: {mass}");
        let pose = [names::SLIDE_Y, names::SLIDE_Z, names::HINGE_X]
            .map(|j| world.joint_position(j).unwrap());
        assert_eq!(
            pose,
            [scenario.start.x, scenario.start.z, scenario.start.phi],
            "{name}"
        );
        world.set_joint_positions(&home_posture()).unwrap();
        world.step(1);
        let robot = world.subtree_bodies("base_x_link").unwrap();
        let on_robot: Vec<_> = world
            .contacts()
            .into_iter()
            .filter(|c| robot.contains(&c.body1) || robot.contains(&c.body2))
            .collect();
        assert!(
            on_robot.is_empty(),
            "{name}: at home the robot touches {on_robot:?}"
        );
    }
}

#[test]
fn the_box_scenario_builds_the_box_of_the_fixed_scene() {
    let scenario = box_90deg().unwrap();
    let built = robot_world(&scenario, &root().join("mjcf")).unwrap();
    let fixed = World::from_file(&root().join("mjcf/scene.xml")).unwrap();
    assert_eq!(built.body_count(), fixed.body_count());
    assert_eq!(
        built.body_mass(names::OBJECT_BODY).unwrap(),
        fixed.body_mass(names::OBJECT_BODY).unwrap()
    );
    assert_eq!(
        built.body_position(names::OBJECT_BODY).unwrap(),
        fixed.body_position(names::OBJECT_BODY).unwrap()
    );
}

#[test]
fn the_scenario_time_step_overrides_the_world_files() {
    let mut scenario = box_90deg().unwrap();
    scenario.sim.timestep_s = 0.001;
    let world = robot_world(&scenario, &root().join("mjcf")).unwrap();
    assert_eq!(world.timestep(), 0.001);
}

#[test]
fn a_folder_without_the_robot_files_is_a_clear_error() {
    let scenario = box_90deg().unwrap();
    let empty = tempfile::tempdir().unwrap();
    let err = robot_world(&scenario, empty.path())
        .unwrap_err()
        .to_string();
    let folder = empty.path().display().to_string();
    assert!(
        err.contains("box_90deg") && err.contains("world.xml") && err.contains(&folder),
        "{err}"
    );
}

//! The robot in `mjcf/scene.xml` under its own controller: it holds home under gravity, touches
//! nothing of itself there, its wrist sensors weigh its hands, and a hand pushed onto the box
//! loads the box through the hand.

use std::path::{Path, PathBuf};

use dcm_sim::bench::PressedScene;
use dcm_sim::posture::{default_gains, home_posture};
use dcm_sim::{JointTarget, RobotController, World};

const STEP_S: f64 = 0.002;
const BOX_MASS: f64 = 10.0;
/// World x of the box's face toward the robot: centre 1.36 m - half length 0.48 m.
const BOX_NEAR_FACE_X: f64 = 0.88;

fn mjcf(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../mjcf")
        .join(file)
}

fn scene_at_home() -> World {
    let mut world = World::from_file(&mjcf("scene.xml")).expect("scene loads");
    world
        .set_joint_positions(&home_posture())
        .expect("home joints exist");
    world
}

fn robot_bodies(world: &World) -> Vec<String> {
    world.subtree_bodies("base_x_link").expect("robot root")
}

fn is_robot(bodies: &[String], body: &str) -> bool {
    bodies.iter().any(|b| b == body)
}

/// Runs `seconds` of closed-loop control toward `targets` and returns the largest displacement of
/// any robot body from where it started (m).
fn run_and_measure_drift(
    world: &mut World,
    controller: &RobotController,
    targets: &[JointTarget],
    seconds: f64,
    self_contacts: &mut usize,
) -> f64 {
    let bodies = robot_bodies(world);
    let start: Vec<[f64; 3]> = bodies
        .iter()
        .map(|b| world.body_position(b).expect("body"))
        .collect();
    let mut drift: f64 = 0.0;
    let steps = (seconds / world.timestep()).round() as usize;
    for _ in 0..steps {
        let u = controller
            .controls(world, targets)
            .expect("one target per actuator");
        world.set_controls(&u).expect("one control per actuator");
        world.step(1);
        *self_contacts += world
            .contacts()
            .iter()
            .filter(|c| is_robot(&bodies, &c.body1) && is_robot(&bodies, &c.body2))
            .count();
        for (b, p0) in bodies.iter().zip(&start) {
            let p = world.body_position(b).expect("body");
            let d =
                ((p[0] - p0[0]).powi(2) + (p[1] - p0[1]).powi(2) + (p[2] - p0[2]).powi(2)).sqrt();
            drift = drift.max(d);
        }
    }
    drift
}

#[test]
fn the_scene_runs_at_the_controllers_step() {
    let world = scene_at_home();
    assert_eq!(world.timestep(), STEP_S);
    assert_eq!(world.body_mass("object").expect("object"), BOX_MASS);
}

#[test]
fn home_is_held_for_5_s_within_1_mm_under_gravity_compensation() {
    let mut world = scene_at_home();
    let controller = RobotController::new(&world, default_gains).expect("actuators bind");
    let targets = controller.hold_targets(&world);
    let mut self_contacts = 0;
    let drift = run_and_measure_drift(&mut world, &controller, &targets, 5.0, &mut self_contacts);
    eprintln!("home drift with bias compensation: {:.3} mm", drift * 1e3);
    assert!(drift < 1e-3, "drift {drift} m");
    assert_eq!(self_contacts, 0, "robot touched itself while holding home");

    // The same gains without the bias term sag visibly: the compensation is what holds the robot.
    let mut world = scene_at_home();
    let pd_only = RobotController::new(&world, default_gains)
        .expect("actuators bind")
        .without_bias();
    let mut ignored = 0;
    let sag = run_and_measure_drift(&mut world, &pd_only, &targets, 5.0, &mut ignored);
    eprintln!("home drift without bias compensation: {:.3} mm", sag * 1e3);
    assert!(sag > 10.0 * drift && sag > 1e-3, "sag {sag} m");
}

#[test]
fn home_has_no_self_contact() {
    let world = scene_at_home();
    let bodies = robot_bodies(&world);
    assert!(bodies.len() > 40, "{} robot bodies", bodies.len());
    let own: Vec<_> = world
        .contacts()
        .into_iter()
        .filter(|c| is_robot(&bodies, &c.body1) || is_robot(&bodies, &c.body2))
        .collect();
    assert!(own.is_empty(), "contacts at home: {own:?}");
}

#[test]
fn wrist_sensors_weigh_the_hands_at_rest() {
    let mut world = scene_at_home();
    let controller = RobotController::new(&world, default_gains).expect("actuators bind");
    let targets = controller.hold_targets(&world);
    let mut ignored = 0;
    run_and_measure_drift(&mut world, &controller, &targets, 0.5, &mut ignored);
    let g = world.gravity()[2].abs();
    for side in ["left", "right"] {
        let hand = world
            .subtree_mass(&format!("{side}_sdh_palm"))
            .expect("hand");
        let f = world
            .sensor(&format!("{side}_wrist_force"))
            .expect("force sensor");
        let t = world
            .sensor(&format!("{side}_wrist_torque"))
            .expect("torque sensor");
        assert_eq!((f.len(), t.len()), (3, 3));
        let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        eprintln!(
            "{side} wrist |F| = {norm:.4} N, hand weight {:.4} N",
            hand * g
        );
        assert!(
            (norm - hand * g).abs() < 1e-3 * hand * g,
            "{side}: |F| {norm}, m g {}",
            hand * g
        );
        // The hand's CoM is off the sensor axis, so its weight has a moment about the site.
        let tn = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
        assert!(tn > 1e-3, "{side}: torque {tn}");
    }
}

#[test]
fn palms_pushed_onto_the_box_load_it_through_the_hands() {
    // The base drives forward until the hands' contact plane is 10 mm past the box's near face,
    // while a spring-damper stand-in for the partner holds the box up and in place.
    let pressed = PressedScene::new(
        World::from_file(&mjcf("scene.xml")).expect("scene loads"),
        BOX_NEAR_FACE_X,
    )
    .expect("the robot drives onto the box");
    let world = &pressed.world;
    let bodies = robot_bodies(world);
    let hands: Vec<String> = ["left", "right"]
        .iter()
        .flat_map(|s| {
            world
                .subtree_bodies(&format!("{s}_sdh_palm"))
                .expect("hand")
        })
        .collect();
    let base_x = pressed
        .controller
        .joints()
        .position(|j| j == "base_x_joint")
        .expect("base x actuator");
    let last_u = &pressed.controls;
    let contacts = world.contacts();
    let on_box: Vec<_> = contacts
        .iter()
        .filter(|c| c.body1 == "object" || c.body2 == "object")
        .collect();
    assert!(!on_box.is_empty(), "no contact on the box");
    let mut push = [0.0; 3];
    let mut touching = std::collections::BTreeSet::new();
    for c in &on_box {
        let (other, sign) = if c.body2 == "object" {
            (&c.body1, 1.0)
        } else {
            (&c.body2, -1.0)
        };
        assert!(
            hands.contains(other),
            "the box touches {other}, which is not part of a hand"
        );
        touching.insert(other.clone());
        for (p, f) in push.iter_mut().zip(c.force_on_body2) {
            *p += sign * f;
        }
    }
    eprintln!("bodies on the box: {touching:?}; force on the box {push:?} N");
    assert!(
        touching.iter().any(|b| b.starts_with("left_")),
        "left hand not on the box"
    );
    assert!(
        touching.iter().any(|b| b.starts_with("right_")),
        "right hand not on the box"
    );
    assert!(push[0] > 20.0, "push {push:?}");
    // Statics: the base motor's force is what the hands pass on to the box along x (nothing else
    // acts on the robot along x: the floor is excluded from the platform, gravity is vertical).
    let base_force = last_u[base_x];
    eprintln!("base motor force {base_force:.2} N");
    assert!(
        (push[0] - base_force).abs() < 0.02 * base_force,
        "box x force {} vs base force {base_force}",
        push[0]
    );
    // And the robot touches nothing but the box.
    let stray: Vec<_> = contacts
        .iter()
        .filter(|c| {
            (is_robot(&bodies, &c.body1) || is_robot(&bodies, &c.body2))
                && c.body1 != "object"
                && c.body2 != "object"
        })
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
}

#[test]
fn fixed_wrist_chains_are_one_weld_body_so_mujoco_filters_them() {
    use mujoco_rs::prelude::*;
    let model = MjModel::from_xml(mjcf("scene.xml")).expect("scene loads");
    let id = |n: &str| model.name_to_id(MjtObjBase::mjOBJ_BODY, n).expect(n);
    for side in ["left", "right"] {
        let link_7 = id(&format!("{side}_link_7")) as i32;
        for fixed in ["ft_sensor", "sdh_palm", "palm"] {
            let b = id(&format!("{side}_{fixed}"));
            assert_eq!(model.body_weldid()[b], link_7, "{side}_{fixed}");
        }
    }
}

#[test]
fn the_cylinder_scene_holds_the_same_robot_and_one_10_kg_object() {
    let mut world = World::from_file(&mjcf("scene_cylinder.xml")).expect("cylinder scene loads");
    world
        .set_joint_positions(&home_posture())
        .expect("home joints exist");
    assert_eq!(world.actuator_count(), 32);
    assert_eq!(world.body_mass("object").expect("object"), BOX_MASS);
    assert_eq!(world.joint_position("object_z").expect("object_z"), 1.13);
    let bodies = robot_bodies(&world);
    let touching: Vec<_> = world
        .contacts()
        .into_iter()
        .filter(|c| is_robot(&bodies, &c.body1) || is_robot(&bodies, &c.body2))
        .collect();
    assert!(touching.is_empty(), "{touching:?}");
}

#[test]
fn the_step_benchmark_times_the_scene_with_only_the_hands_on_the_box() {
    let world = World::from_file(&mjcf("scene.xml")).expect("scene loads");
    let report =
        dcm_sim::bench::contact_step_benchmark(world, BOX_NEAR_FACE_X, 20).expect("benchmark");
    assert_eq!(report.steps, 20);
    assert_eq!(report.timestep_s, STEP_S);
    assert!(report.hand_object_contacts > 0, "{report:?}");
    assert_eq!(report.contacts, report.hand_object_contacts, "{report:?}");
    assert!(report.step_us_median > 0.0 && report.step_us_median <= report.step_us_p90);
}

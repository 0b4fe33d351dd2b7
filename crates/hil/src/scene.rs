//! The simulator's scene of a scenario: its object as a MuJoCo solid on the planar joints (any
//! shape the scenario schema accepts), alone on a floor or in front of the robot.

use std::path::Path;

use dcm_scenario::{ObjectSpec, Scenario, Shape};
use dcm_sim::scene::names;
use dcm_sim::{ObjectBody, ObjectSolid, SimError, World, robot_scene};

/// Where the object's centre sits along world x: between robot and human (the paper's box
/// experiment: centre at 1.36 m).
pub const OBJECT_WORLD_X: f64 = 1.36;

/// Why a scenario's scene could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("the object's outline: {0}")]
    Outline(#[from] dcm_model::ModelError),
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// The simulator's solid for the scenario's object.
pub fn object_body(spec: &ObjectSpec) -> Result<ObjectBody, SceneError> {
    let length = spec.length;
    let solid = match &spec.shape {
        Shape::Box { width, height } => ObjectSolid::Box {
            width: *width,
            height: *height,
            length,
        },
        Shape::Cylinder { radius } => ObjectSolid::Cylinder {
            radius: *radius,
            length,
        },
        Shape::Sphere { radius } => ObjectSolid::Sphere { radius: *radius },
        Shape::Parallelogram { .. } | Shape::Spline { .. } => ObjectSolid::Prism {
            outline: prism_outline(&spec.shape)?,
            length,
        },
    };
    Ok(ObjectBody {
        solid,
        mass: spec.mass,
        friction: spec.friction,
        world_x: OBJECT_WORLD_X,
    })
}

/// The robot's world for `scenario`: the scene of `mjcf_dir`'s `world.xml` (physics options,
/// room, robot) with the scenario's object, stepped at `sim.timestep_s`, the object at the
/// scenario's start pose.
pub fn robot_world(scenario: &Scenario, mjcf_dir: &Path) -> Result<World, SceneError> {
    let object = object_body(&scenario.object)?;
    let xml = robot_scene(&object, scenario.sim.timestep_s);
    let mut world = World::from_xml_str_including(
        &xml,
        &format!(
            "the robot scene of {} (including from {})",
            scenario.name,
            mjcf_dir.display()
        ),
        mjcf_dir,
    )?;
    place_object(&mut world, scenario)?;
    Ok(world)
}

/// Puts the object of `world` at the scenario's start pose (its planar joints are the pose).
pub fn place_object(world: &mut World, scenario: &Scenario) -> Result<(), SimError> {
    world.set_joint_position(names::SLIDE_Y, scenario.start.x)?;
    world.set_joint_position(names::SLIDE_Z, scenario.start.z)?;
    world.set_joint_position(names::HINGE_X, scenario.start.phi)
}

/// Points sampled on the model's outline of a parallelogram or spline section, about its CoM:
/// the simulator collides with exactly the shape the planner reasons about.
fn prism_outline(shape: &Shape) -> Result<Vec<[f64; 2]>, dcm_model::ModelError> {
    /// Samples of the outline for the simulator's mesh (1 degree apart).
    const SAMPLES: usize = 360;
    let outline = shape.outline()?;
    Ok((0..SAMPLES)
        .map(|k| {
            let p = outline.point(std::f64::consts::TAU * k as f64 / SAMPLES as f64);
            [p.x, p.y]
        })
        .collect())
}

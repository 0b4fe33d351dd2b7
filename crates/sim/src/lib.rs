//! The MuJoCo world that plays the robot hardware.
//!
//! This crate owns everything that touches MuJoCo: loading a scene, stepping it and reading back what
//! happened (body poses, contacts and their forces). It knows nothing of planning, LCM or scenario
//! files; the `hil` crate wires it to the rest.

pub mod bench;
pub mod control;
mod error;
pub mod posture;
#[cfg(feature = "renderer")]
pub mod render;
pub mod scene;
mod urdf_compile;
mod world;

pub use control::{Drive, JointGains, JointTarget, RobotController};
pub use error::SimError;
pub use scene::{ObjectBody, ObjectSolid, object_on_floor_scene, robot_scene};
pub use urdf_compile::{FT_SITES, FtSite, UrdfCompileError, compile_urdf_to_mjcf};
pub use world::{Contact, ContactReading, PlanarContact, World};

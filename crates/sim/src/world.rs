use std::path::Path;
use std::sync::Arc;

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::MjVfs;

use crate::SimError;

/// A loaded MuJoCo scene with its simulation state.
///
/// The model is shared through an `Arc` so the state can outlive the borrow of the model and the
/// world can be moved into the thread that steps it.
pub struct World {
    model: Arc<MjModel>,
    data: MjData<Arc<MjModel>>,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("nbody", &self.model.ffi().nbody)
            .field("time", &self.time())
            .finish()
    }
}

/// One contact that touches a body, with its force expressed in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactReading {
    /// Contact point in the world frame (m).
    pub position: [f64; 3],
    /// Unit contact normal in the world frame, pointing away from the queried body.
    pub normal: [f64; 3],
    /// Normal force magnitude (N) (non-negative: contacts only push).
    pub normal_force: f64,
    /// Signed distance (m); negative means penetration.
    pub distance: f64,
}

/// One contact with the bodies it joins and its full force.
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    /// Body of the contact's first geom.
    pub body1: String,
    /// Body of the contact's second geom.
    pub body2: String,
    /// Contact point in the world frame (m).
    pub position: [f64; 3],
    /// The force `body1` exerts on `body2`, in the world frame (N).
    pub force_on_body2: [f64; 3],
    /// Normal force magnitude (N).
    pub normal_force: f64,
}

/// Contacts summed in the task plane (see [`World::contacts_by_prefix`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanarContact {
    /// Number of contact points.
    pub count: usize,
    /// Net force on the body, (world y, world z) (N).
    pub force: [f64; 2],
    /// Normal-force-weighted mean point, (world y, world z) (m).
    pub point: Option<[f64; 2]>,
}

impl World {
    /// Loads a scene from MJCF (or URDF) text; `origin` names it in errors.
    pub fn from_xml_str(xml: &str, origin: &str) -> Result<Self, SimError> {
        let model = MjModel::from_xml_string(xml).map_err(|e| SimError::Load {
            origin: origin.to_owned(),
            reason: e.to_string(),
        })?;
        Ok(Self::from_model(model))
    }

    /// Loads a scene from MJCF text whose `<include>`s name files of the folder `includes`
    /// (every `.xml` file there is offered, by its bare name); `origin` names it in errors.
    pub fn from_xml_str_including(
        xml: &str,
        origin: &str,
        includes: &Path,
    ) -> Result<Self, SimError> {
        let load = |reason: String| SimError::Load {
            origin: origin.to_owned(),
            reason,
        };
        let mut vfs = MjVfs::new();
        let entries = std::fs::read_dir(includes)
            .map_err(|e| load(format!("cannot read {}: {e}", includes.display())))?;
        for entry in entries {
            let name = entry
                .map_err(|e| load(format!("cannot read {}: {e}", includes.display())))?
                .file_name();
            if Path::new(&name).extension().is_some_and(|x| x == "xml") {
                vfs.add_file_from(includes, &name)
                    .map_err(|e| load(format!("{}: {e}", includes.join(&name).display())))?;
            }
        }
        // A name no file of the folder has, so the scene cannot shadow one it includes.
        let main = "scene-from-text.mjcf";
        vfs.add_from_buffer(main, xml.as_bytes())
            .map_err(|e| load(e.to_string()))?;
        let model = MjModel::from_xml_vfs(main, &vfs).map_err(|e| load(e.to_string()))?;
        Ok(Self::from_model(model))
    }

    /// Loads a scene from an MJCF or URDF file; relative includes resolve against its folder.
    pub fn from_file(path: &Path) -> Result<Self, SimError> {
        let model = MjModel::from_xml(path).map_err(|e| SimError::Load {
            origin: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Ok(Self::from_model(model))
    }

    fn from_model(model: MjModel) -> Self {
        let model = Arc::new(model);
        let mut data = MjData::new(model.clone());
        data.forward();
        Self { model, data }
    }

    /// Advances the simulation by `steps` physics steps of the model's timestep.
    pub fn step(&mut self, steps: usize) {
        for _ in 0..steps {
            self.data.step();
        }
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.data.ffi().time
    }

    /// The model's physics timestep (s).
    pub fn timestep(&self) -> f64 {
        self.model.opt().timestep
    }

    /// Gravity vector of the model (m/s^2).
    pub fn gravity(&self) -> [f64; 3] {
        self.model.opt().gravity
    }

    /// Number of bodies, the world body included.
    pub fn body_count(&self) -> usize {
        self.model.ffi().nbody as usize
    }

    /// Number of actuators.
    pub fn actuator_count(&self) -> usize {
        self.model.ffi().nu as usize
    }

    /// Mass of a body alone (kg) (not its subtree).
    pub fn body_mass(&self, body: &str) -> Result<f64, SimError> {
        Ok(self.model.body_mass()[self.body_id(body)?])
    }

    /// World position of a body's frame (m).
    pub fn body_position(&self, body: &str) -> Result<[f64; 3], SimError> {
        let id = self.body_id(body)?;
        let x = self.data.xpos();
        Ok([x[id][0], x[id][1], x[id][2]])
    }

    /// Position of a one-DoF joint (slide (m) or hinge (rad)).
    pub fn joint_position(&self, joint: &str) -> Result<f64, SimError> {
        let info = self.joint_info(joint)?;
        Ok(info.view(&self.data).qpos[0])
    }

    /// Velocity of a one-DoF joint (slide (m/s) or hinge (rad/s)).
    pub fn joint_velocity(&self, joint: &str) -> Result<f64, SimError> {
        let info = self.joint_info(joint)?;
        Ok(info.view(&self.data).qvel[0])
    }

    /// Sets the position of a one-DoF joint and recomputes the kinematics, so poses and contacts
    /// read afterwards already reflect it.
    pub fn set_joint_position(&mut self, joint: &str, value: f64) -> Result<(), SimError> {
        let info = self.joint_info(joint)?;
        info.view_mut(&mut self.data).qpos[0] = value;
        self.data.forward();
        Ok(())
    }

    /// Sets the control of every actuator: exactly one value per actuator, in the model's order.
    pub fn set_controls(&mut self, ctrl: &[f64]) -> Result<(), SimError> {
        let expected = self.actuator_count();
        if ctrl.len() != expected {
            return Err(SimError::ControlCount {
                expected,
                got: ctrl.len(),
            });
        }
        self.data.ctrl_mut().copy_from_slice(ctrl);
        Ok(())
    }

    /// The contacts that touch `body`, with forces from `mj_contactForce`, normals turned to point
    /// away from that body.
    pub fn contacts_on(&self, body: &str) -> Result<Vec<ContactReading>, SimError> {
        let id = self.body_id(body)? as i32;
        let geom_body = self.model.geom_bodyid();
        let mut readings = Vec::new();
        for (k, c) in self.data.contact().iter().enumerate() {
            let b1 = geom_body[c.geom[0] as usize];
            let b2 = geom_body[c.geom[1] as usize];
            if b1 != id && b2 != id {
                continue;
            }
            // MuJoCo's contact frame x axis is the normal, pointing from geom[0] toward geom[1].
            let sign = if b1 == id { 1.0 } else { -1.0 };
            let f = self.data.contact_force(k);
            readings.push(ContactReading {
                position: c.pos,
                normal: [sign * c.frame[0], sign * c.frame[1], sign * c.frame[2]],
                normal_force: f[0],
                distance: c.dist,
            });
        }
        Ok(readings)
    }

    /// Sets several one-DoF joints by name and recomputes the kinematics once.
    pub fn set_joint_positions<S: AsRef<str>>(
        &mut self,
        joints: &[(S, f64)],
    ) -> Result<(), SimError> {
        for (joint, value) in joints {
            let info = self.joint_info(joint.as_ref())?;
            info.view_mut(&mut self.data).qpos[0] = *value;
        }
        self.data.forward();
        Ok(())
    }

    /// Applies a world-frame force (N) at the body's centre of mass and a torque (Nm) to a body,
    /// held until changed (MuJoCo's `xfrc_applied`): how the human's wrench enters the sim.
    pub fn set_body_wrench(
        &mut self,
        body: &str,
        force: [f64; 3],
        torque: [f64; 3],
    ) -> Result<(), SimError> {
        let id = self.body_id(body)?;
        let w = &mut self.data.xfrc_applied_mut()[id];
        w[..3].copy_from_slice(&force);
        w[3..].copy_from_slice(&torque);
        Ok(())
    }

    /// The current reading of a named sensor (as many values as the sensor has dimensions).
    pub fn sensor(&self, name: &str) -> Result<Vec<f64>, SimError> {
        let unknown = || SimError::UnknownName {
            kind: "sensor",
            name: name.to_owned(),
        };
        let id = self
            .model
            .name_to_id(MjtObjBase::mjOBJ_SENSOR, name)
            .ok_or_else(unknown)?;
        let adr = self.model.sensor_adr()[id] as usize;
        let dim = self.model.sensor_dim()[id] as usize;
        Ok(self.data.sensordata()[adr..adr + dim].to_vec())
    }

    /// Mass of a body and all bodies below it (kg).
    pub fn subtree_mass(&self, body: &str) -> Result<f64, SimError> {
        Ok(self.model.body_subtreemass()[self.body_id(body)?])
    }

    /// Names of the bodies below `root` (itself included), in model order.
    pub fn subtree_bodies(&self, root: &str) -> Result<Vec<String>, SimError> {
        let root = self.body_id(root)?;
        let parent = self.model.body_parentid();
        let mut inside = vec![false; self.body_count()];
        let mut names = Vec::new();
        for b in 0..self.body_count() {
            // Parents come before children in MuJoCo's body order.
            inside[b] = b == root || (b != 0 && inside[parent[b] as usize]);
            if inside[b] {
                names.push(self.body_name(b));
            }
        }
        Ok(names)
    }

    /// The contacts between `body` and the bodies whose names start with each of `prefixes`
    /// (e.g. one robot arm's links and hand), summed per prefix in the task plane (world y, z):
    /// how many there are, the net force they exert on `body`, and the normal-force-weighted
    /// mean of their points (`None` while they touch it with less than 1e-6 N).
    pub fn contacts_by_prefix<const N: usize>(
        &self,
        body: &str,
        prefixes: [&str; N],
    ) -> Result<[PlanarContact; N], SimError> {
        let id = self.body_id(body)?;
        let geom_body = self.model.geom_bodyid();
        let mut sums = [PlanarContact::default(); N];
        let mut weights = [[0.0; 3]; N];
        for (k, c) in self.data.contact().iter().enumerate() {
            let (b1, b2) = (
                geom_body[c.geom[0] as usize] as usize,
                geom_body[c.geom[1] as usize] as usize,
            );
            // MuJoCo's force acts from geom[0] on geom[1]; on `body` it is +f when body is second.
            let (other, sign) = match (b1 == id, b2 == id) {
                (false, true) => (b1, 1.0),
                (true, false) => (b2, -1.0),
                _ => continue,
            };
            let name = self.body_name(other);
            let Some(slot) = prefixes.iter().position(|p| name.starts_with(p)) else {
                continue;
            };
            let f = self.data.contact_force(k);
            let fr = c.frame;
            let world = |i: usize| f[0] * fr[i] + f[1] * fr[3 + i] + f[2] * fr[6 + i];
            let sum = &mut sums[slot];
            sum.count += 1;
            sum.force[0] += sign * world(1);
            sum.force[1] += sign * world(2);
            let w = f[0].max(0.0);
            weights[slot][0] += w * c.pos[1];
            weights[slot][1] += w * c.pos[2];
            weights[slot][2] += w;
        }
        for (sum, [y, z, w]) in sums.iter_mut().zip(weights) {
            sum.point = (w > 1e-6).then(|| [y / w, z / w]);
        }
        Ok(sums)
    }

    /// Every active contact with its bodies and its force from `mj_contactForce`.
    pub fn contacts(&self) -> Vec<Contact> {
        let geom_body = self.model.geom_bodyid();
        self.data
            .contact()
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let f = self.data.contact_force(k);
                // Rows of the contact frame: normal (from geom 1 toward geom 2), then two tangents.
                let fr = c.frame;
                let world = |i: usize| f[0] * fr[i] + f[1] * fr[3 + i] + f[2] * fr[6 + i];
                Contact {
                    body1: self.body_name(geom_body[c.geom[0] as usize] as usize),
                    body2: self.body_name(geom_body[c.geom[1] as usize] as usize),
                    position: c.pos,
                    force_on_body2: [world(0), world(1), world(2)],
                    normal_force: f[0],
                }
            })
            .collect()
    }

    pub(crate) fn model(&self) -> &MjModel {
        &self.model
    }

    pub(crate) fn data(&self) -> &MjData<Arc<MjModel>> {
        &self.data
    }

    #[cfg(feature = "renderer")]
    pub(crate) fn data_mut(&mut self) -> &mut MjData<Arc<MjModel>> {
        &mut self.data
    }

    fn body_name(&self, id: usize) -> String {
        self.model
            .id_to_name(MjtObjBase::mjOBJ_BODY, id)
            .unwrap_or("world")
            .to_owned()
    }

    fn joint_info(&self, name: &str) -> Result<MjJointDataInfo, SimError> {
        self.data.joint(name).ok_or_else(|| SimError::UnknownName {
            kind: "joint",
            name: name.to_owned(),
        })
    }

    fn body_id(&self, name: &str) -> Result<usize, SimError> {
        self.model
            .name_to_id(MjtObjBase::mjOBJ_BODY, name)
            .ok_or_else(|| SimError::UnknownName {
                kind: "body",
                name: name.to_owned(),
            })
    }
}

//! Whole-body differential IK over base (x, y, yaw), lift and both arms (18 variables), the hands
//! held in a flat grasp posture (Sec. VIII-C: the palms are the contact surfaces).
//!
//! Task (first priority), per hand a 5-DoF target: palm centre on the contact point (3 rows) and
//! the palm normal (palm z) against the surface normal (2 rows: the rotation that takes palm z to
//! `-n`, expressed on palm x and y; the roll about the normal is left free). Both hands have equal
//! priority; an angle error counts as `normal_weight` metres per radian. Each Newton step is
//!
//! `dx = J# e + (I - J# J) z`,  `J# = W^-1 J^T (J W^-1 J^T + lambda^2 I)^-1`,
//!
//! with `W` the joint metric (moving the base costs `base_translation` / `base_yaw`, the lift
//! `lift`, an arm joint `arm` — the arms do most of the work, the base and lift join when the arms
//! run short) and `lambda^2 = lambda_max^2 (1 - (sigma_min / sigma_0)^2)` below the singular-value
//! threshold `sigma_0` (damped least squares near singularities, zero damping elsewhere).
//!
//! Second priority, in the task's null space `z`: a joint-limit term that pushes a joint out of the
//! outer `limit_margin` of its range, plus a posture term toward the rest configuration (base
//! translation excluded: where the robot stands is the task's business).
//!
//! Hard bounds: position limits always, and in tracking mode also the velocity limits between two
//! samples (`|q_k - q_{k-1}| <= v_max dt`). A step that would cross a bound fixes the worst
//! offending joint at its bound, removes its column and solves again for the remaining joints
//! (saturation in the null space), so bounds never cost more task accuracy than they must.

use nalgebra::{SMatrix, SVector, Vector3};

use crate::kinematics::{Frame, PalmChain, PalmJacobian, TASK_ROWS, VARIABLES, movable_joints_to};
use crate::{JointKind, Pose, RobotError, RobotModel};

type Vars = SVector<f64, VARIABLES>;
type TaskVec = SVector<f64, TASK_ROWS>;
type TaskJacobian = SMatrix<f64, TASK_ROWS, VARIABLES>;

pub use dcm_model::Hand;

/// The URDF frame on `hand`'s palm surface, z the palm normal.
pub fn palm_link(hand: Hand) -> &'static str {
    match hand {
        Hand::Left => "left_palm",
        Hand::Right => "right_palm",
    }
}

/// The prefix of `hand`'s arm and finger joint (and link) names in the URDF.
pub(crate) fn joint_prefix(hand: Hand) -> &'static str {
    match hand {
        Hand::Left => "left_",
        Hand::Right => "right_",
    }
}

/// Where one palm should be: its centre on `position` with its normal against `surface_normal`
/// (the object's outward unit normal there), world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PalmTarget {
    /// Contact point (m).
    pub position: [f64; 3],
    /// Outward surface normal (any length > 0; normalized here).
    pub surface_normal: [f64; 3],
}

/// How far one palm is from its target.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct TaskError {
    /// Distance of the palm centre from the target point (m).
    pub position: f64,
    /// Angle between the palm normal and the negated surface normal (rad).
    pub angle: f64,
}

/// The hands' fixed posture while the IK runs (the flat grasp of Sec. VIII-C): every SDH joint
/// whose name contains `knuckle`, `proximal` or `distal` is held at that value (rad).
///
/// Default: the flat grasp the simulator's scene is tested with (`dcm_sim::posture::FLAT_GRASP`,
/// kept equal by a test in `tests/`): knuckle 0, proximal and distal joints at -90 deg, so the
/// backs of the proximal links form the contact plane, [`FLAT_CONTACT_OFFSET`] beyond the palm
/// frame along its normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandPosture {
    pub knuckle: f64,
    pub proximal: f64,
    pub distal: f64,
}

impl Default for HandPosture {
    fn default() -> Self {
        Self {
            knuckle: 0.0,
            proximal: -std::f64::consts::FRAC_PI_2,
            distal: -std::f64::consts::FRAC_PI_2,
        }
    }
}

/// Distance from a `*_palm` frame to the flat grasp's contact plane along the palm normal (m):
/// SDH proximal axis 0.091 m + half the proximal link's 0.029 m section - palm surface 0.077 m
/// (tools/gen-urdf). A palm target on a surface must stand off by this much.
pub const FLAT_CONTACT_OFFSET: f64 = 0.091 + 0.0145 - 0.077;

/// Relative cost of moving each kind of joint (the metric `W`; larger is stiffer).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointWeights {
    pub base_translation: f64,
    pub base_yaw: f64,
    pub lift: f64,
    pub arm: f64,
}

/// Weights, gains and tolerances of the IK (see the module doc for their roles).
#[derive(Clone, Debug, PartialEq)]
pub struct IkConfig {
    /// Metres of position error one radian of normal error is worth.
    pub normal_weight: f64,
    pub joint_weights: JointWeights,
    /// `sigma_0`: below this smallest singular value of the weighted task Jacobian, damping starts.
    pub singular_threshold: f64,
    /// `lambda_max`: damping at an exact singularity.
    pub max_damping: f64,
    /// Fraction of the way to the rest posture per solver iteration (solve mode).
    pub posture_gain: f64,
    /// The same per second (tracking mode).
    pub posture_rate: f64,
    /// Outer fraction of each joint range the limit term pushes out of.
    pub limit_margin: f64,
    /// Fraction of the incursion into the margin removed per iteration (solve mode).
    pub limit_gain: f64,
    /// The same per second (tracking mode).
    pub limit_rate: f64,
    /// Largest position error one Newton step aims to remove, per hand (m).
    pub max_position_step: f64,
    /// Largest normal error one Newton step aims to remove, per hand (rad).
    pub max_angle_step: f64,
    /// Converged when every hand is within these (m), (rad).
    pub position_tolerance: f64,
    pub angle_tolerance: f64,
    /// Newton iterations of a full solve.
    pub max_iterations: usize,
    /// Newton iterations per trajectory sample (warm started from the previous sample).
    pub track_iterations: usize,
    /// A result further from its target than this is flagged out of reach (m), (rad).
    pub reach_position: f64,
    pub reach_angle: f64,
    /// Fraction of the URDF velocity limits the trajectory may use.
    pub velocity_scale: f64,
    pub hand_posture: HandPosture,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self {
            normal_weight: 0.5,
            joint_weights: JointWeights {
                base_translation: 4.0,
                base_yaw: 4.0,
                lift: 8.0,
                arm: 1.0,
            },
            singular_threshold: 0.04,
            max_damping: 0.04,
            posture_gain: 0.02,
            posture_rate: 0.5,
            limit_margin: 0.1,
            limit_gain: 0.2,
            limit_rate: 5.0,
            max_position_step: 0.05,
            max_angle_step: 0.2,
            position_tolerance: 1e-5,
            angle_tolerance: 1e-4,
            max_iterations: 400,
            track_iterations: 3,
            reach_position: 0.005,
            reach_angle: 5f64.to_radians(),
            velocity_scale: 1.0,
            hand_posture: HandPosture::default(),
        }
    }
}

/// The result of one IK solve.
#[derive(Clone, Debug, PartialEq)]
pub struct IkSolution {
    /// The full configuration (one value per independent joint, hands in the grasp posture).
    pub q: Vec<f64>,
    /// Remaining error per hand (`[left, right]`).
    pub errors: [TaskError; 2],
    /// Newton iterations used.
    pub iterations: usize,
    /// Indices into `q` of IK joints sitting at a position limit.
    pub joints_at_limit: Vec<usize>,
    /// Whether some joint moved at its velocity limit (tracking mode only).
    pub velocity_limited: bool,
    /// A hand is off by more than the reach tolerances, or a joint is at a position limit.
    pub out_of_reach: bool,
}

/// The whole-body IK of one robot model.
#[derive(Debug)]
pub struct WholeBodyIk {
    chains: [PalmChain; 2],
    /// Index into the full configuration of each IK variable.
    var_to_q: [usize; VARIABLES],
    lower: Vars,
    upper: Vars,
    velocity: Vars,
    w_inv: Vars,
    /// Per-variable factor of the posture term (0 for the base translation).
    posture_mask: Vars,
    is_base_yaw: [bool; VARIABLES],
    rest: Vars,
    /// A full configuration: hands in the grasp posture, IK joints at rest.
    template: Vec<f64>,
    joint_names: Vec<String>,
    config: IkConfig,
}

/// Rest configuration of the arms (joints 1-7, `[left, right]`, in rad): the paper's initial box
/// grasp (palms on the box's side faces at x = 1.03 m, z = 1.13 m) solved with the base at
/// x = 0.3 m, rounded. Only the null-space posture term and the start of a solve use it.
const ARM_REST: [[f64; 7]; 2] = [
    [-1.0, -0.4, 0.0, -0.45, -0.5, 1.75, 0.0],
    [-1.4, -0.3, 0.55, -0.5, -0.6, 1.75, 0.0],
];
/// Base x of the rest grasp's stance (m) (where `home` puts the robot; not a posture target).
const BASE_X_REST: f64 = 0.3;
/// Rest lift height of the same grasp (m) (within the DC range 0.5-1.0).
const LIFT_REST: f64 = 0.7;

impl WholeBodyIk {
    /// Builds the IK for `model`: the palms' chains, the 18 IK joints and their limits.
    pub fn new(model: &RobotModel, config: IkConfig) -> Result<Self, RobotError> {
        check_config(&config)?;
        let chain_names: [Vec<String>; 2] = [
            movable_joints_to(model, palm_link(Hand::Left))?,
            movable_joints_to(model, palm_link(Hand::Right))?,
        ];
        let independent: Vec<&crate::JointInfo> = model.independent_joints().collect();
        let ik_q: Vec<usize> = (0..independent.len())
            .filter(|&i| chain_names.iter().any(|c| c.contains(&independent[i].name)))
            .collect();
        if ik_q.len() != VARIABLES {
            return Err(RobotError::JointCount {
                expected: VARIABLES,
                got: ik_q.len(),
            });
        }
        let var_to_q: [usize; VARIABLES] = std::array::from_fn(|v| ik_q[v]);
        let variable_of =
            |name: &str| (0..VARIABLES).find(|&v| independent[var_to_q[v]].name == name);
        let chains = [
            PalmChain::from_model(model, palm_link(Hand::Left), &variable_of)?,
            PalmChain::from_model(model, palm_link(Hand::Right), &variable_of)?,
        ];
        let mut lower = Vars::zeros();
        let mut upper = Vars::zeros();
        let mut velocity = Vars::zeros();
        let mut w_inv = Vars::zeros();
        let mut posture_mask = Vars::zeros();
        let mut rest = Vars::zeros();
        let mut is_base_yaw = [false; VARIABLES];
        let weights = config.joint_weights;
        for v in 0..VARIABLES {
            let j = independent[var_to_q[v]];
            lower[v] = j.lower;
            upper[v] = j.upper;
            velocity[v] = j.velocity * config.velocity_scale;
            let shared = chain_names.iter().all(|c| c.contains(&j.name));
            let (w, mask, r) = match (shared, j.kind) {
                (true, JointKind::Revolute) => (weights.base_yaw, 1.0, 0.0),
                (true, JointKind::Prismatic) if j.axis[2].abs() > 0.5 => {
                    (weights.lift, 1.0, LIFT_REST)
                }
                (true, JointKind::Prismatic) => {
                    let stance = if j.axis[0].abs() > 0.5 {
                        BASE_X_REST
                    } else {
                        0.0
                    };
                    (weights.base_translation, 0.0, stance)
                }
                (false, _) => {
                    let rest = Hand::BOTH
                        .iter()
                        .find_map(|h| arm_joint_index(&j.name, *h).map(|i| ARM_REST[h.index()][i]))
                        .unwrap_or(0.0);
                    (weights.arm, 1.0, rest)
                }
            };
            is_base_yaw[v] = shared && j.kind == JointKind::Revolute;
            w_inv[v] = 1.0 / w;
            posture_mask[v] = mask;
            rest[v] = r.clamp(j.lower, j.upper);
        }
        let mut template = Vec::with_capacity(independent.len());
        for (i, j) in independent.iter().enumerate() {
            let value = match var_to_q.iter().position(|&qi| qi == i) {
                Some(v) => rest[v],
                None => hand_joint_value(&j.name, &config.hand_posture)
                    .ok_or_else(|| RobotError::UnknownHandJoint(j.name.clone()))?,
            };
            if !(j.lower..=j.upper).contains(&value) {
                return Err(RobotError::OutOfLimits {
                    joint: j.name.clone(),
                    value,
                    lower: j.lower,
                    upper: j.upper,
                });
            }
            template.push(value);
        }
        Ok(Self {
            chains,
            var_to_q,
            lower,
            upper,
            velocity,
            w_inv,
            posture_mask,
            is_base_yaw,
            rest,
            template,
            joint_names: independent.iter().map(|j| j.name.clone()).collect(),
            config,
        })
    }

    /// The configuration the IK starts from and relaxes toward: base at x = 0.3 m facing +x, lift
    /// and arms in the rest grasp, hands in the grasp posture.
    pub fn home(&self) -> Vec<f64> {
        self.template.clone()
    }

    /// Names of the configuration entries (the model's independent joints).
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// The parameters in use.
    pub fn config(&self) -> &IkConfig {
        &self.config
    }

    /// Indices into the full configuration of the 18 IK joints (base x, y, yaw, lift, left arm,
    /// right arm, in URDF order).
    pub fn ik_joint_indices(&self) -> [usize; VARIABLES] {
        self.var_to_q
    }

    /// Velocity limits of the IK joints as the trajectory applies them (URDF limit times
    /// `velocity_scale`), in the order of [`Self::ik_joint_indices`].
    pub fn ik_velocity_limits(&self) -> [f64; VARIABLES] {
        self.velocity.into()
    }

    /// World poses of both palms for a full configuration (fast path, no limit check).
    pub fn palm_poses(&self, q: &[f64]) -> Result<[Pose; 2], RobotError> {
        let x = self.variables_of(q)?;
        let x: [f64; VARIABLES] = x.into();
        Ok([
            self.chains[0].pose(&x).to_pose(),
            self.chains[1].pose(&x).to_pose(),
        ])
    }

    /// Joint efforts that make each palm push with a world force: `tau = sum_h J_h(p_h)^T f_h`,
    /// with `J_h(p)` the linear Jacobian of the point `p_h` fixed to hand `h`'s palm (so a force
    /// off the palm frame also gives its moment, `J_lin^T f + J_ang^T ((p - o_palm) x f)`).
    /// `pushes[h]` is `Some((p_h, f_h))` (world point in m, force in N the hand exerts on what it
    /// touches) or `None` for a hand that pushes on nothing. One value per independent joint of
    /// the full configuration `q`, zero outside the IK joints (the hands' posture joints).
    pub fn contact_torques(
        &self,
        q: &[f64],
        pushes: [Option<([f64; 3], [f64; 3])>; 2],
    ) -> Result<Vec<f64>, RobotError> {
        let x: [f64; VARIABLES] = self.variables_of(q)?.into();
        let mut tau = vec![0.0; q.len()];
        let mut jac = PalmJacobian::zeros();
        for (h, push) in pushes.iter().enumerate() {
            let Some((point, force)) = push else { continue };
            let frame = self.chains[h].pose_and_jacobian(&x, &mut jac);
            let f = Vector3::from(*force);
            let moment = (Vector3::from(*point) - frame.translation).cross(&f);
            let joint = jac.fixed_rows::<3>(0).transpose() * f
                + jac.fixed_rows::<3>(3).transpose() * moment;
            for v in 0..VARIABLES {
                tau[self.var_to_q[v]] += joint[v];
            }
        }
        Ok(tau)
    }

    /// The remaining error of each hand at configuration `q`.
    pub fn task_errors(
        &self,
        q: &[f64],
        targets: &[PalmTarget; 2],
    ) -> Result<[TaskError; 2], RobotError> {
        let x: [f64; VARIABLES] = self.variables_of(q)?.into();
        let targets = checked_targets(targets)?;
        Ok(std::array::from_fn(|h| {
            let f = self.chains[h].pose(&x);
            hand_error(&f, &targets[h]).0
        }))
    }

    /// Solves for both palm targets from `q_start` to convergence, within position limits only
    /// (velocity limits do not apply: nothing says how much time there is).
    pub fn solve(
        &self,
        q_start: &[f64],
        targets: &[PalmTarget; 2],
    ) -> Result<IkSolution, RobotError> {
        self.solve_with(q_start, targets, [true, true], false)
    }

    /// [`Self::solve`] for the hands marked `active` only (the others' targets are ignored and
    /// their errors reported as they are), optionally with base x, y and yaw held at their start.
    pub fn solve_with(
        &self,
        q_start: &[f64],
        targets: &[PalmTarget; 2],
        active: [bool; 2],
        hold_base: bool,
    ) -> Result<IkSolution, RobotError> {
        let targets = checked_targets(targets)?;
        let held = Vars::from_fn(|v, _| {
            let base = self.posture_mask[v] == 0.0 || self.is_base_yaw[v];
            if hold_base && base { 0.0 } else { 1.0 }
        });
        let mut x = self.clamped(self.variables_of(q_start)?);
        let gains = (self.config.posture_gain, self.config.limit_gain);
        let mut iterations = 0;
        let mut e = TaskVec::zeros();
        let mut jac = TaskJacobian::zeros();
        loop {
            let errors = self.task(&x, &targets, &mut e, &mut jac);
            for (h, _) in active.iter().enumerate().filter(|(_, on)| !**on) {
                e.fixed_rows_mut::<5>(5 * h).fill(0.0);
                jac.fixed_rows_mut::<5>(5 * h).fill(0.0);
            }
            let done = (0..2).all(|h| !active[h] || self.hand_converged(&errors[h]));
            if done || iterations >= self.config.max_iterations {
                break;
            }
            let lo = (self.lower - x).component_mul(&held);
            let hi = (self.upper - x).component_mul(&held);
            let dx = self.step(&x, &e, &jac, &lo, &hi, gains);
            x = self.clamped(x + dx);
            iterations += 1;
            if dx.amax() < 1e-12 {
                break;
            }
        }
        Ok(self.solution(q_start, &x, &targets, iterations, false))
    }

    /// One trajectory sample: from the previous sample `q_prev`, `dt` seconds earlier, toward the
    /// targets, within position limits and the velocity limits (`track_iterations` Newton steps).
    pub fn track(
        &self,
        q_prev: &[f64],
        targets: &[PalmTarget; 2],
        dt: f64,
    ) -> Result<IkSolution, RobotError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RobotError::InvalidInput {
                what: "sample interval dt",
                value: dt,
            });
        }
        let targets = checked_targets(targets)?;
        let x0 = self.clamped(self.variables_of(q_prev)?);
        let reach = self.velocity * dt;
        let gains = (self.config.posture_rate * dt, self.config.limit_rate * dt);
        let mut x = x0;
        let mut e = TaskVec::zeros();
        let mut jac = TaskJacobian::zeros();
        let mut iterations = 0;
        while iterations < self.config.track_iterations {
            let errors = self.task(&x, &targets, &mut e, &mut jac);
            if iterations > 0 && self.converged(&errors) {
                break;
            }
            let moved = x - x0;
            let lo = (self.lower - x).sup(&(-reach - moved));
            let hi = (self.upper - x).inf(&(reach - moved));
            // Null-space motion is a rate: apply it once per sample, not once per iteration.
            let g = if iterations == 0 { gains } else { (0.0, 0.0) };
            let dx = self.step(&x, &e, &jac, &lo, &hi, g);
            x = self.clamped(x + dx);
            iterations += 1;
        }
        let limited = (0..VARIABLES).any(|v| (x[v] - x0[v]).abs() >= reach[v] * (1.0 - 1e-9));
        Ok(self.solution(q_prev, &x, &targets, iterations, limited))
    }

    fn solution(
        &self,
        q_base: &[f64],
        x: &Vars,
        targets: &[Target; 2],
        iterations: usize,
        velocity_limited: bool,
    ) -> IkSolution {
        let xa: [f64; VARIABLES] = (*x).into();
        let errors: [TaskError; 2] =
            std::array::from_fn(|h| hand_error(&self.chains[h].pose(&xa), &targets[h]).0);
        let mut q = q_base.to_vec();
        for (i, qi) in q.iter_mut().enumerate() {
            if !self.var_to_q.contains(&i) {
                *qi = self.template[i];
            }
        }
        let mut joints_at_limit = Vec::new();
        for v in 0..VARIABLES {
            q[self.var_to_q[v]] = x[v];
            let span = 1e-9 * (self.upper[v] - self.lower[v]);
            if x[v] <= self.lower[v] + span || x[v] >= self.upper[v] - span {
                joints_at_limit.push(self.var_to_q[v]);
            }
        }
        let off = errors
            .iter()
            .any(|e| e.position > self.config.reach_position || e.angle > self.config.reach_angle);
        IkSolution {
            q,
            errors,
            iterations,
            out_of_reach: off || !joints_at_limit.is_empty(),
            joints_at_limit,
            velocity_limited,
        }
    }

    fn converged(&self, errors: &[TaskError; 2]) -> bool {
        errors.iter().all(|e| self.hand_converged(e))
    }

    fn hand_converged(&self, e: &TaskError) -> bool {
        e.position <= self.config.position_tolerance && e.angle <= self.config.angle_tolerance
    }

    fn variables_of(&self, q: &[f64]) -> Result<Vars, RobotError> {
        if q.len() != self.template.len() {
            return Err(RobotError::JointCount {
                expected: self.template.len(),
                got: q.len(),
            });
        }
        if let Some(bad) = q.iter().find(|v| !v.is_finite()) {
            return Err(RobotError::InvalidInput {
                what: "joint value",
                value: *bad,
            });
        }
        Ok(Vars::from_fn(|v, _| q[self.var_to_q[v]]))
    }

    fn clamped(&self, x: Vars) -> Vars {
        x.sup(&self.lower).inf(&self.upper)
    }

    /// Stacked, weighted task error `e` and Jacobian `J` at `x`; returns the unweighted errors.
    fn task(
        &self,
        x: &Vars,
        targets: &[Target; 2],
        e: &mut TaskVec,
        jac: &mut TaskJacobian,
    ) -> [TaskError; 2] {
        let xa: [f64; VARIABLES] = (*x).into();
        let mut palm_jac = PalmJacobian::zeros();
        let w = self.config.normal_weight;
        let mut errors = [TaskError::default(); 2];
        for h in 0..2 {
            let frame = self.chains[h].pose_and_jacobian(&xa, &mut palm_jac);
            let (error, dp, rot) = hand_error(&frame, &targets[h]);
            errors[h] = error;
            let dp = clamp_norm(dp, self.config.max_position_step);
            let rot = clamp_norm(rot, self.config.max_angle_step);
            let r = 5 * h;
            let px = frame.rotation.column(0).into_owned();
            let py = frame.rotation.column(1).into_owned();
            for i in 0..3 {
                e[r + i] = dp[i];
                jac.row_mut(r + i).copy_from(&palm_jac.row(i));
            }
            let angular = palm_jac.fixed_rows::<3>(3);
            e[r + 3] = w * px.dot(&rot);
            e[r + 4] = w * py.dot(&rot);
            jac.row_mut(r + 3)
                .copy_from(&(w * px.transpose() * angular));
            jac.row_mut(r + 4)
                .copy_from(&(w * py.transpose() * angular));
        }
        errors
    }

    /// The null-space velocity `z`: limit avoidance plus posture, scaled by `(posture, limit)`.
    fn secondary(&self, x: &Vars, (posture, limit): (f64, f64)) -> Vars {
        Vars::from_fn(|v, _| {
            let (l, u) = (self.lower[v], self.upper[v]);
            let margin = self.config.limit_margin * (u - l);
            let mut z = posture * self.posture_mask[v] * (self.rest[v] - x[v]);
            if x[v] < l + margin {
                z += limit * (l + margin - x[v]);
            } else if x[v] > u - margin {
                z -= limit * (x[v] - (u - margin));
            }
            z
        })
    }

    /// One bounded Newton step `dx` with `lo <= dx <= hi` (see the module doc).
    fn step(
        &self,
        x: &Vars,
        e: &TaskVec,
        jac: &TaskJacobian,
        lo: &Vars,
        hi: &Vars,
        gains: (f64, f64),
    ) -> Vars {
        let z = self.secondary(x, gains);
        let mut free = [true; VARIABLES];
        let mut fixed = Vars::zeros();
        let eps = self.config.singular_threshold;
        let lmax2 = self.config.max_damping * self.config.max_damping;
        loop {
            let mut jf = *jac;
            let mut zf = Vars::zeros();
            let mut jw = TaskJacobian::zeros();
            for v in 0..VARIABLES {
                if free[v] {
                    zf[v] = z[v];
                    jw.set_column(v, &(jac.column(v) * self.w_inv[v]));
                } else {
                    jf.column_mut(v).fill(0.0);
                }
            }
            let a = jw * jf.transpose();
            let eig = a.symmetric_eigen();
            let sigma = eig.eigenvalues.min().max(0.0).sqrt();
            let lambda2 = if sigma < eps {
                lmax2 * (1.0 - (sigma / eps).powi(2))
            } else {
                0.0
            };
            let inv_diag = eig.eigenvalues.map(|s| {
                let d = s + lambda2;
                if d > 1e-12 { 1.0 / d } else { 0.0 }
            });
            let v = &eig.eigenvectors;
            let inv =
                v * SMatrix::<f64, TASK_ROWS, TASK_ROWS>::from_diagonal(&inv_diag) * v.transpose();
            let pinv = jw.transpose() * inv;
            let remaining = e - jac * fixed;
            let dx = fixed + pinv * remaining + zf - pinv * (jf * zf);
            let mut worst: Option<usize> = None;
            let mut worst_excess = 1e-12;
            for i in (0..VARIABLES).filter(|&i| free[i]) {
                let excess = (dx[i] - hi[i]).max(lo[i] - dx[i]);
                if excess > worst_excess {
                    worst = Some(i);
                    worst_excess = excess;
                }
            }
            match worst {
                None => return dx,
                Some(i) => {
                    free[i] = false;
                    fixed[i] = dx[i].clamp(lo[i].min(0.0), hi[i].max(0.0));
                }
            }
        }
    }
}

/// A target with its normal normalized.
#[derive(Clone, Copy, Debug)]
struct Target {
    position: Vector3<f64>,
    /// Desired palm z: the negated unit surface normal.
    palm_normal: Vector3<f64>,
}

fn checked_targets(targets: &[PalmTarget; 2]) -> Result<[Target; 2], RobotError> {
    let mut out = [Target {
        position: Vector3::zeros(),
        palm_normal: Vector3::z(),
    }; 2];
    for (o, t) in out.iter_mut().zip(targets) {
        if let Some(bad) = t
            .position
            .iter()
            .chain(&t.surface_normal)
            .find(|v| !v.is_finite())
        {
            return Err(RobotError::InvalidInput {
                what: "palm target component",
                value: *bad,
            });
        }
        let n = Vector3::from(t.surface_normal);
        let len = n.norm();
        if len < 1e-9 {
            return Err(RobotError::InvalidInput {
                what: "surface normal length",
                value: len,
            });
        }
        *o = Target {
            position: Vector3::from(t.position),
            palm_normal: -n / len,
        };
    }
    Ok(out)
}

/// Error of one palm: distances, the position gap and the rotation vector taking palm z to the
/// target direction (axis times angle, perpendicular to palm z).
fn hand_error(frame: &Frame, target: &Target) -> (TaskError, Vector3<f64>, Vector3<f64>) {
    let dp = target.position - frame.translation;
    let z = frame.rotation.column(2).into_owned();
    let c = z.cross(&target.palm_normal);
    let s = c.norm();
    let angle = s.atan2(z.dot(&target.palm_normal));
    let rot = if s > 1e-12 {
        c * (angle / s)
    } else if angle > 1.0 {
        // Exactly opposite: any axis across the palm works.
        frame.rotation.column(0) * angle
    } else {
        Vector3::zeros()
    };
    (
        TaskError {
            position: dp.norm(),
            angle,
        },
        dp,
        rot,
    )
}

fn clamp_norm(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max { v * (max / n) } else { v }
}

/// Index 0-6 of `name` among the hand's arm joints `<prefix>joint_1..7` (the iiwa's joints
/// A1-A7 of that side); `None` for every other joint.
pub fn arm_joint_index(name: &str, hand: Hand) -> Option<usize> {
    let n: usize = name
        .strip_prefix(joint_prefix(hand))?
        .strip_prefix("joint_")?
        .parse()
        .ok()?;
    (1..=7).contains(&n).then(|| n - 1)
}

fn hand_joint_value(name: &str, posture: &HandPosture) -> Option<f64> {
    if name.contains("knuckle") {
        Some(posture.knuckle)
    } else if name.contains("proximal") {
        Some(posture.proximal)
    } else if name.contains("distal") {
        Some(posture.distal)
    } else {
        None
    }
}

fn check_config(c: &IkConfig) -> Result<(), RobotError> {
    let positive = [
        ("normal_weight", c.normal_weight),
        ("base_translation weight", c.joint_weights.base_translation),
        ("base_yaw weight", c.joint_weights.base_yaw),
        ("lift weight", c.joint_weights.lift),
        ("arm weight", c.joint_weights.arm),
        ("singular_threshold", c.singular_threshold),
        ("max_position_step", c.max_position_step),
        ("max_angle_step", c.max_angle_step),
        ("position_tolerance", c.position_tolerance),
        ("angle_tolerance", c.angle_tolerance),
        ("reach_position", c.reach_position),
        ("reach_angle", c.reach_angle),
        ("velocity_scale", c.velocity_scale),
    ];
    for (what, value) in positive {
        if !(value.is_finite() && value > 0.0) {
            return Err(RobotError::InvalidInput { what, value });
        }
    }
    let non_negative = [
        ("max_damping", c.max_damping),
        ("posture_gain", c.posture_gain),
        ("posture_rate", c.posture_rate),
        ("limit_gain", c.limit_gain),
        ("limit_rate", c.limit_rate),
    ];
    for (what, value) in non_negative {
        if !(value.is_finite() && value >= 0.0) {
            return Err(RobotError::InvalidInput { what, value });
        }
    }
    if !(0.0..0.5).contains(&c.limit_margin) {
        return Err(RobotError::InvalidInput {
            what: "limit_margin (must be in [0, 0.5))",
            value: c.limit_margin,
        });
    }
    if c.track_iterations == 0 {
        return Err(RobotError::InvalidInput {
            what: "track_iterations",
            value: 0.0,
        });
    }
    Ok(())
}

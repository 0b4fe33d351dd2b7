//! Trajectory mode: a hybrid plan (eq. 2) in, joint trajectories out at the control rate.
//!
//! Between two knots the object pose is interpolated linearly (as `Plan::object_state_at` does) and
//! each hand's polar position `(beta, r)` too. Where both knots are on the surface (contact or
//! pre-contact) the hand stays on it: `r = rho(beta)` and the palm faces the surface normal at
//! `beta`. In a swing the hand follows the planned polar path off the surface, and its palm
//! direction turns, linearly in time, from the normal it left to the normal it will land on, so
//! it never snaps around a corner. Every sample is one warm-started [`WholeBodyIk::track`] step
//! from the previous one, hence continuous across phases and within the velocity limits.

use dcm_model::{Phase, Plan, PolarContact};
use serde::Serialize;

use crate::RobotError;
use crate::contact::ContactGeometry;
use crate::ik::{Hand, PalmTarget, TaskError, WholeBodyIk};

/// How to sample a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryOptions {
    /// Control rate (Hz).
    pub rate_hz: f64,
    /// World x of the object's CoM (m).
    pub object_x: f64,
    /// Contact depth from the object's robot-side end (m).
    pub depth: f64,
    /// Solve the first sample to convergence without velocity limits: the robot is brought to the
    /// plan's start configuration before the plan runs.
    pub settle_start: bool,
}

impl Default for TrajectoryOptions {
    fn default() -> Self {
        Self {
            rate_hz: 200.0,
            object_x: ContactGeometry::DEFAULT_OBJECT_X,
            depth: ContactGeometry::DEFAULT_DEPTH,
            settle_start: true,
        }
    }
}

/// One control-rate sample.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrajectorySample {
    /// Time from the plan's first knot (s).
    pub t: f64,
    /// Full configuration (one value per independent joint).
    pub q: Vec<f64>,
    /// Per-hand task error `[left, right]`.
    pub errors: [TaskError; 2],
    /// Indices into `q` of IK joints at a position limit.
    pub joints_at_limit: Vec<usize>,
    /// Some joint moved at its velocity limit into this sample.
    pub velocity_limited: bool,
    /// Error above the reach tolerance (5 mm by default) or a position limit reached.
    pub out_of_reach: bool,
}

/// Joint trajectories at a fixed rate with their per-sample task errors.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JointTrajectory {
    /// Sample interval (s).
    pub dt: f64,
    /// Names of the configuration entries.
    pub joint_names: Vec<String>,
    pub samples: Vec<TrajectorySample>,
}

impl JointTrajectory {
    /// Largest palm position error over all samples and hands (m).
    pub fn max_position_error(&self) -> f64 {
        self.samples
            .iter()
            .flat_map(|s| s.errors.iter().map(|e| e.position))
            .fold(0.0, f64::max)
    }

    /// Largest palm normal error over all samples and hands (rad).
    pub fn max_angle_error(&self) -> f64 {
        self.samples
            .iter()
            .flat_map(|s| s.errors.iter().map(|e| e.angle))
            .fold(0.0, f64::max)
    }

    /// Number of samples flagged out of reach.
    pub fn flagged(&self) -> usize {
        self.samples.iter().filter(|s| s.out_of_reach).count()
    }
}

/// One hand's path through the knots, angles unwrapped so linear interpolation takes the short way.
#[derive(Clone, Debug)]
struct HandPath {
    beta: Vec<f64>,
    r: Vec<f64>,
    normal_angle: Vec<f64>,
    on_surface: Vec<bool>,
}

fn unwrap_near(angle: f64, reference: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    angle - tau * ((angle - reference) / tau).round()
}

impl HandPath {
    fn new(plan: &Plan, hand: Hand, geometry: &ContactGeometry) -> Self {
        let ends: Vec<_> = plan
            .knots
            .iter()
            .map(|k| match hand {
                Hand::Left => k.left,
                Hand::Right => k.right,
            })
            .collect();
        let mut beta = Vec::with_capacity(ends.len());
        for (i, e) in ends.iter().enumerate() {
            let b = if i == 0 {
                e.contact.beta
            } else {
                unwrap_near(e.contact.beta, beta[i - 1])
            };
            beta.push(b);
        }
        let on_surface: Vec<bool> = ends.iter().map(|e| e.phase != Phase::Swing).collect();
        let surface_angle: Vec<f64> = beta
            .iter()
            .map(|&b| geometry.surface_normal_angle(b))
            .collect();
        let mut normal_angle = Vec::with_capacity(ends.len());
        for i in 0..ends.len() {
            let a = if on_surface[i] {
                surface_angle[i]
            } else {
                let before = (0..i).rev().find(|&j| on_surface[j]);
                let after = (i + 1..ends.len()).find(|&j| on_surface[j]);
                match (before, after) {
                    (Some(j), Some(k)) => {
                        let (tj, tk) = (plan.knots[j].t, plan.knots[k].t);
                        let s = (plan.knots[i].t - tj) / (tk - tj);
                        let from = surface_angle[j];
                        let to = unwrap_near(surface_angle[k], from);
                        from + s * (to - from)
                    }
                    (Some(j), None) => surface_angle[j],
                    (None, Some(k)) => surface_angle[k],
                    (None, None) => surface_angle[i],
                }
            };
            let a = match normal_angle.last() {
                Some(&previous) => unwrap_near(a, previous),
                None => a,
            };
            normal_angle.push(a);
        }
        Self {
            beta,
            r: ends.iter().map(|e| e.contact.r).collect(),
            normal_angle,
            on_surface,
        }
    }

    /// The palm target at time `t` for the object at `pose`.
    fn target(
        &self,
        plan: &Plan,
        geometry: &ContactGeometry,
        t: f64,
        pose: &dcm_model::Pose<f64>,
    ) -> PalmTarget {
        let i = plan.knot_index_at(t);
        let Some(next) = plan.knots.get(i + 1) else {
            return self.knot_target(i, geometry, pose);
        };
        let s = ((t - plan.knots[i].t) / (next.t - plan.knots[i].t)).clamp(0.0, 1.0);
        let lerp = |v: &[f64]| v[i] + s * (v[i + 1] - v[i]);
        let beta = lerp(&self.beta);
        if self.on_surface[i] && self.on_surface[i + 1] {
            geometry.surface_target(pose, beta)
        } else {
            geometry.target(
                pose,
                PolarContact::new(beta, lerp(&self.r)),
                lerp(&self.normal_angle),
            )
        }
    }

    fn knot_target(
        &self,
        i: usize,
        geometry: &ContactGeometry,
        pose: &dcm_model::Pose<f64>,
    ) -> PalmTarget {
        if self.on_surface[i] {
            geometry.surface_target(pose, self.beta[i])
        } else {
            geometry.target(
                pose,
                PolarContact::new(self.beta[i], self.r[i]),
                self.normal_angle[i],
            )
        }
    }
}

/// The palm targets a plan asks for at any time (both hands' interpolated paths).
#[derive(Clone, Debug)]
pub struct PlanTargets<'a> {
    plan: &'a Plan,
    geometry: ContactGeometry,
    paths: [HandPath; 2],
}

impl<'a> PlanTargets<'a> {
    /// Prepares the hands' paths through the knots of `plan` (validated here).
    pub fn new(plan: &'a Plan, object_x: f64, depth: f64) -> Result<Self, RobotError> {
        plan.validate()?;
        let geometry = ContactGeometry::new(&plan.object, object_x, depth)?;
        let paths = Hand::BOTH.map(|h| HandPath::new(plan, h, &geometry));
        Ok(Self {
            plan,
            geometry,
            paths,
        })
    }

    /// The contact geometry in use.
    pub fn geometry(&self) -> &ContactGeometry {
        &self.geometry
    }

    /// Both palm targets at plan time `t` (absolute, as the knots' `t`).
    pub fn at(&self, t: f64) -> [PalmTarget; 2] {
        let (pose, _) = self
            .plan
            .object_state_at(t)
            .expect("a validated plan has knots");
        self.at_pose(t, &pose)
    }

    /// Both palm targets at plan time `t` with the object at `pose` instead of its planned
    /// pose: the planned contacts, fixed in the object's frame, mapped through where the object
    /// really is (a hand that tracks the measured object keeps to its surface).
    pub fn at_pose(&self, t: f64, pose: &dcm_model::Pose<f64>) -> [PalmTarget; 2] {
        [0, 1].map(|h| self.paths[h].target(self.plan, &self.geometry, t, pose))
    }
}

/// Number of samples and interval of a plan sampled at `rate_hz` (first and last knot included).
pub fn sample_times(plan: &Plan, rate_hz: f64) -> Result<(usize, f64), RobotError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(RobotError::InvalidInput {
            what: "control rate",
            value: rate_hz,
        });
    }
    let count = (plan.duration() * rate_hz + 1e-9).floor() as usize + 1;
    Ok((count, 1.0 / rate_hz))
}

/// Maps `plan` to joint trajectories at `options.rate_hz`, starting from the configuration
/// `q_start`. Samples whose targets are out of reach are kept and flagged, never dropped.
pub fn plan_to_trajectory(
    ik: &WholeBodyIk,
    plan: &Plan,
    q_start: &[f64],
    options: &TrajectoryOptions,
) -> Result<JointTrajectory, RobotError> {
    let targets_of = PlanTargets::new(plan, options.object_x, options.depth)?;
    let (count, dt) = sample_times(plan, options.rate_hz)?;
    let t0 = plan.knots[0].t;
    let mut samples: Vec<TrajectorySample> = Vec::with_capacity(count);
    for k in 0..count {
        let t = t0 + k as f64 * dt;
        let targets = targets_of.at(t);
        let solution = match samples.last() {
            None if options.settle_start => ik.solve(q_start, &targets)?,
            None => ik.track(q_start, &targets, dt)?,
            Some(previous) => ik.track(&previous.q, &targets, dt)?,
        };
        samples.push(TrajectorySample {
            t: t - t0,
            q: solution.q,
            errors: solution.errors,
            joints_at_limit: solution.joints_at_limit,
            velocity_limited: solution.velocity_limited,
            out_of_reach: solution.out_of_reach,
        });
    }
    Ok(JointTrajectory {
        dt,
        joint_names: ik.joint_names().to_vec(),
        samples,
    })
}

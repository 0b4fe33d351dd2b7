//! The validated, in-memory scenario. Plain data: SI units throughout, and every angle that the file
//! gives in degrees (keys ending in `_deg`, and the third pose component) is stored in radians under
//! a name without `_deg`, converted once at load time so no consumer converts again.

use serde::Serialize;

/// A planar pose in the task plane (`docs/frames.md`): plane x = world y (m),
/// plane z = world z (m), and `phi` the rotation about world +x (rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlanarPose {
    /// Plane x = world y, in m.
    pub x: f64,
    /// Plane z = world z (up), in m.
    pub z: f64,
    /// Rotation about world +x (rad).
    pub phi: f64,
}

/// Per-axis gains of the partner's spring-damper (eq. 27), in the plane's order (x, z, phi).
/// Stiffness: N/m, N/m, Nm/rad; damping: Ns/m, Ns/m, Nms/rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisGains {
    /// Along plane x.
    pub x: f64,
    /// Along plane z.
    pub z: f64,
    /// About the plane normal (phi).
    pub phi: f64,
}

/// The object's cross-section: the model crate's type, so the scenario, the planner and the
/// simulator describe one and the same shape (validated here, with the file's key names in errors).
pub use dcm_model::Shape;

/// The carried object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectSpec {
    /// The cross-section.
    pub shape: Shape,
    /// Extent along the robot-human axis (world x), in m.
    pub length: f64,
    /// Mass, in kg.
    pub mass: f64,
    /// Coulomb friction coefficient mu of the hand-object contacts.
    pub friction: f64,
}

/// A timed change of the partner's intention, unknown to the planner until it happens.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IntentChange {
    /// Simulated time of the change (s).
    pub at_s: f64,
    /// The partner's new goal pose.
    pub goal: PlanarPose,
    /// New stiffness; `None` keeps the gains in effect.
    pub stiffness: Option<AxisGains>,
    /// New damping; `None` keeps the gains in effect.
    pub damping: Option<AxisGains>,
}

/// The simulated human: a spring-damper toward the partner's goal (eq. 27).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartnerSpec {
    /// Initial stiffness K^p.
    pub stiffness: AxisGains,
    /// Initial damping D^p.
    pub damping: AxisGains,
    /// Fraction of the object's weight the partner lifts as a constant force on top of eq. 27,
    /// in [0, 1]; 0 is the paper's model.
    pub load_share: f64,
    /// Bound of the partner's x and z forces (N, > 0), the lift included: eq. 27 is saturated
    /// smoothly toward it (`dcm_model::saturation`). Default: a person's two-handed push/pull
    /// strength, 250 N (Das and Wang 2004; `dcm_model::PERSON_MAX_FORCE_N`); `inf`: no bound.
    pub max_force_n: f64,
    /// Bound of the partner's torque about the plane normal (N m, > 0). Default: a person's
    /// two forearms turning one way, 29 N m (O'Sullivan and Gallwey 2002;
    /// `dcm_model::PERSON_MAX_TORQUE_NM`); `inf`: no bound.
    pub max_torque_nm: f64,
    /// Intention changes, strictly increasing in time.
    pub changes: Vec<IntentChange>,
}

/// The simulated human's own gains, where they differ from the planner's partner model
/// ([`PartnerSpec`]): the human follows the partner's goals and their timed changes, but pulls
/// with these gains throughout (a change's gains change the planner's model only), so a run can
/// test a planner whose model of its partner is wrong.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HumanSpec {
    /// Stiffness K^p of the human's spring-damper.
    pub stiffness: AxisGains,
    /// Damping D^p.
    pub damping: AxisGains,
    /// Fraction of the object's weight the human lifts, in [0, 1].
    pub load_share: f64,
    /// Bound of the human's x and z forces (N), as [`PartnerSpec::max_force_n`].
    pub max_force_n: f64,
    /// Bound of the human's torque (N m), as [`PartnerSpec::max_torque_nm`].
    pub max_torque_nm: f64,
}

/// The partner's intention in effect at some moment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PartnerIntent {
    /// The pose the partner pulls the object toward.
    pub goal: PlanarPose,
    /// Stiffness in effect.
    pub stiffness: AxisGains,
    /// Damping in effect.
    pub damping: AxisGains,
}

/// Parameters of the bilevel planner; the defaults are the paper's (Sec. VIII).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannerParams {
    /// Discretization of phi in the outer level's state (rad); divides a full turn.
    pub orientation_step: f64,
    /// Discrete contact locations per end-effector in the outer level's state.
    pub contacts_per_hand: usize,
    /// Knots per phase of a HOLM primitive.
    pub knots_per_phase: usize,
    /// Upper time bound T of a contact phase (s).
    pub contact_phase_max_s: f64,
    /// Upper time bound T of a swing phase (s).
    pub swing_phase_max_s: f64,
}

impl PlannerParams {
    /// Number of discrete orientations in a full turn (360 deg / step).
    pub fn orientation_count(&self) -> usize {
        (std::f64::consts::TAU / self.orientation_step).round() as usize
    }
}

/// How the simulator's clock relates to the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pacing {
    /// Deterministic: each tick waits for that tick's command.
    Lockstep,
    /// Follows the wall clock, scaled by `realtime_factor`.
    Realtime,
}

/// Simulator and transport parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimParams {
    /// Physics timestep (s).
    pub timestep_s: f64,
    /// Control (and message) rate (Hz); its period is a whole number of timesteps.
    pub control_rate_hz: f64,
    /// Clock mode.
    pub pacing: Pacing,
    /// Simulated seconds per wall second in real-time pacing.
    pub realtime_factor: f64,
    /// Simulated time after which the run is stopped (s).
    pub time_limit_s: f64,
    /// LCM provider URL (udpm://, memq:// or file://) the file asks for; `None`: each run
    /// picks one of its own.
    pub lcm_url: Option<String>,
    /// The sensors' noise (`[sim.noise]`); `None`: the sensors read the simulation exactly.
    pub noise: Option<SensorNoise>,
}

/// Zero-mean Gaussian noise on what the simulated robot's sensors report, each a standard
/// deviation per axis of the sensor's own frame, drawn from a generator seeded with `seed` so
/// that a lockstep run stays reproducible. `[sim.noise]` reads into it directly, a key left out
/// taking [`SensorNoise::DATASHEET`]'s value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorNoise {
    /// Each wrist force-torque sensor's force (N).
    pub wrist_force_n: [f64; 3],
    /// Each wrist force-torque sensor's torque (N m).
    pub wrist_torque_nm: [f64; 3],
    /// The object's measured position in the task plane, each axis (m).
    pub object_position_m: f64,
    /// The object's measured orientation (rad).
    pub object_angle_rad: f64,
    /// How old the object's measured pose is when it arrives (s; whole control ticks, the
    /// nearest).
    pub object_latency_s: f64,
    /// Each arm joint's measured position, the fourteen joints of the two iiwa arms (rad); the
    /// base, the lift and the fingers read exactly.
    pub arm_joint_rad: f64,
    pub seed: u64,
}

impl SensorNoise {
    /// Values from named sensors:
    /// - the wrists: the Robotiq FT 300's signal noise from its datasheet, as DeepMind's
    ///   dm_robotics models the sensor: 1.2, 1.2 and 0.5 N, 0.02, 0.02 and 0.12 N m;
    /// - the object's position: 0.07 mm, the largest noise Krumpek et al. measured for OptiTrack
    ///   PrimeX 22 cameras ("Reproducible optical tracking precision", Fraunhofer IPK, 2025:
    ///   0.02-0.07 mm on a plane across the line of sight);
    /// - its orientation: that noise at two markers 0.6 m apart across the object,
    ///   sqrt(2) 0.07 mm / 0.6 m = 1.65e-4 rad;
    /// - its latency: 7 ms, the end-to-end real-time latency of a Qualisys Oqus system at 200 Hz
    ///   measured at ETH Zurich (6-7 ms);
    /// - the arm joints: the quantization of the DLR LWR III's link-side joint position sensor,
    ///   which measures the absolute joint angle at 0.01 deg (DLR Institute of Robotics and
    ///   Mechatronics; the iiwa is that arm's industrial successor), as the deviation of a
    ///   uniform error over one step, 0.01 deg / sqrt(12) = 5.04e-5 rad.
    pub const DATASHEET: SensorNoise = SensorNoise {
        wrist_force_n: [1.2, 1.2, 0.5],
        wrist_torque_nm: [0.02, 0.02, 0.12],
        object_position_m: 7e-5,
        object_angle_rad: 1.65e-4,
        object_latency_s: 0.007,
        arm_joint_rad: 5.04e-5,
        seed: 1,
    };
}

impl Default for SensorNoise {
    /// [`SensorNoise::DATASHEET`].
    fn default() -> Self {
        Self::DATASHEET
    }
}

impl SimParams {
    /// The sensors' noise of a run: `[sim.noise]`, or with `asked` (`hil --noise`)
    /// [`SensorNoise::DATASHEET`] when the file has none; `None` without either.
    pub fn sensor_noise(&self, asked: bool) -> Option<SensorNoise> {
        self.noise.or(asked.then_some(SensorNoise::DATASHEET))
    }

    /// Physics steps per control tick (validated to be a whole number >= 1).
    pub fn steps_per_control(&self) -> usize {
        (1.0 / (self.control_rate_hz * self.timestep_s)).round() as usize
    }
}

/// When the task counts as done, and when as failed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuccessCriteria {
    /// Allowed |phi - phi_goal| (rad).
    pub orientation_tol: f64,
    /// Allowed distance of the object's plane position from the goal (m).
    pub position_tol_m: f64,
    /// The object counts as dropped when its CoM falls this far below its start height (m).
    pub drop_height_m: f64,
}

/// One complete, validated task: what the planner, the simulated human, the simulator and the
/// success check all read.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scenario {
    /// The scenario's name (the file stem unless the file says otherwise).
    pub name: String,
    /// Free text.
    pub description: Option<String>,
    /// The carried object.
    pub object: ObjectSpec,
    /// The object's initial pose.
    pub start: PlanarPose,
    /// The joint goal known at the start (the partner's first intention).
    pub goal: PlanarPose,
    /// The partner as the planner models it, and the simulated human unless `human` is given.
    pub partner: PartnerSpec,
    /// The simulated human's own gains (`[human]`, each key defaulting to `[partner]`'s), if
    /// the file gives them.
    pub human: Option<HumanSpec>,
    /// Planner parameters.
    pub planner: PlannerParams,
    /// Simulator parameters.
    pub sim: SimParams,
    /// Success criteria.
    pub success: SuccessCriteria,
}

impl Scenario {
    /// The partner's intention at simulated time `t_s`: the initial goal and gains, updated by
    /// every change with `at_s <= t_s`. Gains a change leaves out stay as they were.
    pub fn intent_at(&self, t_s: f64) -> PartnerIntent {
        let initial = PartnerIntent {
            goal: self.goal,
            stiffness: self.partner.stiffness,
            damping: self.partner.damping,
        };
        self.partner
            .changes
            .iter()
            .take_while(|change| change.at_s <= t_s)
            .fold(initial, |intent, change| PartnerIntent {
                goal: change.goal,
                stiffness: change.stiffness.unwrap_or(intent.stiffness),
                damping: change.damping.unwrap_or(intent.damping),
            })
    }
}

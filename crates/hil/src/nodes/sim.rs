//! The simulator process, the robot's hardware: the scenario's robot scene
//! ([`crate::scene::robot_world`]) stepped in lockstep, or no faster than the wall clock
//! ([`Clock`]). Every control tick it publishes `OBJECT_MEASURED` (the object as the robot
//! measures it), `OBJECT_STATE` (the planar pose and velocity, each arm's measured contacts on
//! the object, as the simulation has them) and `ROBOT_STATE` (joints, wrist force-torque
//! sensors), in that order, stamped with the simulated time, waits for that tick's `ROBOT_COMMAND` and
//! `PARTNER_WRENCH` (the same `utime`), applies the command through the joint-impedance
//! controller ([`dcm_sim::control`]) and the wrench to the object, and steps
//! `sim.steps_per_control()` physics steps.
//!
//! A plan the planner announces (`planning` on `HIL_EVENT`, with the simulated time up to which
//! the simulator may run without it) is waited for: no tick past that time is published before
//! the plan's first `DCM_PLAN` segment (or a `plan_failed`) has come, so that with a fixed
//! planning latency a plan takes effect where it was meant to, however long planning took in
//! wall time. Told to await the planner (`await_planner`, for a fixed or zero planning
//! latency), it also publishes no tick before the planner's `PLANNER_STATUS` for the tick before
//! it, so the planner decides on every state before the run goes past it.
//!
//! The watchdog: in lockstep, when a tick's command (or wrench) has not come within the
//! wall-clock time-out, the sim publishes a `fault` on `HIL_EVENT` and goes on without it,
//! holding the last commanded posture (or with no partner wrench) until that sender is heard
//! again. In real-time pacing a tick waits for its command only until the next tick is due, the
//! latest command (or wrench) of a tick not later than the current one holds, and when it is
//! more than [`REALTIME_LATE_US`] of simulated time old the sim holds (or drops the wrench) and
//! publishes a `fault` once, until a fresh one comes. `HIL_STOP` ends the process; a message
//! that does not decode is counted and skipped.
//!
//! With [`SensorNoise`] (the scenario's `[sim.noise]`, or `--noise`) the sensors read as real
//! ones do, each noise zero-mean Gaussian of the given standard deviation, drawn afresh every
//! tick from generators seeded with the noise's seed: each wrist sensor's
//! reading in `ROBOT_STATE` per axis of its frame, and each arm joint's position there (its
//! velocity, and the joint law the simulator runs as the drives' own loop, stay exact); in
//! `OBJECT_MEASURED`, the object's pose as
//! motion capture gives it, the true pose of `object_latency_s` before (whole ticks) with noise
//! on x, z and phi, its velocity the measured pose's change over the last tick, the contacts
//! those of the tick itself. Without noise `OBJECT_MEASURED` is `OBJECT_STATE`.

use std::time::{Duration, Instant};

use std::cell::RefCell;
use std::collections::{BTreeSet, VecDeque};
use std::rc::Rc;

use dcm_msgs::{
    DCM_PLAN, DcmPlan, HIL_EVENT, HIL_STOP, HilEvent, OBJECT_MEASURED, OBJECT_STATE, ObjectState,
    PARTNER_WRENCH, PLANNER_STATUS, ROBOT_COMMAND, ROBOT_STATE, RobotCommand, RobotState,
    Transport, TransportError,
};
use dcm_robot::Hand;
use dcm_robot::ik::arm_joint_index;
use dcm_scenario::SensorNoise;
use dcm_sim::posture::{default_gains, home_posture};
use dcm_sim::scene::names;
use dcm_sim::{JointTarget, RobotController, SimError, World};
use dcm_stats::{Draws, SplitMix64};
use serde::Serialize;

use super::{dispatch, latest};

/// What the node did, printed when it stops.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct SimCounts {
    pub ticks: u64,
    pub commands: u64,
    pub wrenches: u64,
    /// Ticks the watchdog went on without the command or the wrench.
    pub missed_commands: u64,
    pub missed_wrenches: u64,
    /// Messages on a subscribed channel that did not decode as its type, or a command whose
    /// joint count is not the robot's.
    pub rejected: u64,
    pub stop_reason: String,
}

/// Why the simulator stopped without a `HIL_STOP`.
#[derive(Debug, thiserror::Error)]
pub enum SimNodeError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("no command and no wrench for {0:?} (are the other nodes running?)")]
    Idle(Duration),
}

/// In real-time pacing, a command or a wrench older than this much simulated time is late (µs).
pub const REALTIME_LATE_US: i64 = 50_000;

/// How the simulator's clock runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clock {
    /// Each tick waits for its command and wrench, and no longer.
    Lockstep,
    /// The same, but never ahead of the wall clock times this factor (simulated seconds per
    /// wall second).
    Realtime(f64),
}

/// Runs the robot of `world` (a scene of [`crate::scene::robot_world`]) on `lcm`,
/// `steps_per_tick` physics steps a tick, paced by `clock`, its wrist sensors with `noise`,
/// until `HIL_STOP`; a tick waits at most `watchdog` (wall clock) for its command and its
/// wrench, and the node gives up after `idle` (wall clock) without either, so that it never
/// runs on alone.
pub fn run(
    lcm: &mut Transport,
    mut world: World,
    (steps_per_tick, clock): (usize, Clock),
    noise: Option<SensorNoise>,
    await_planner: bool,
    (watchdog, idle): (Duration, Duration),
) -> Result<SimCounts, SimNodeError> {
    world.set_joint_positions(&home_posture())?;
    let controller = RobotController::new(&world, default_gains)?;
    let joints: Vec<String> = controller.joints().map(str::to_owned).collect();
    let mut sensors = Sensors::new(noise, steps_per_tick as f64 * world.timestep(), &joints);
    let mut targets = controller.hold_targets(&world);
    let commands = latest(lcm, ROBOT_COMMAND)?;
    let wrenches = latest(lcm, PARTNER_WRENCH)?;
    let stops = latest(lcm, HIL_STOP)?;
    let events: Rc<RefCell<VecDeque<HilEvent>>> = Rc::default();
    let sink = Rc::clone(&events);
    lcm.subscribe(HIL_EVENT, move |m: HilEvent| sink.borrow_mut().push_back(m))?;
    let plans: Rc<RefCell<VecDeque<DcmPlan>>> = Rc::default();
    let sink = Rc::clone(&plans);
    lcm.subscribe(DCM_PLAN, move |m: DcmPlan| sink.borrow_mut().push_back(m))?;
    // Until when the simulator may run while the plan being made has not come (µs).
    let mut awaited: BTreeSet<i64> = BTreeSet::new();
    // The newest tick the planner has decided on, and the newest tick published (µs).
    let decisions = latest(lcm, PLANNER_STATUS)?;
    let (mut decided, mut published) = (i64::MIN, i64::MIN);

    let mut counts = SimCounts::default();
    let mut controls = vec![0.0; joints.len()];
    // A sender the watchdog gave up on is not waited for until it is heard again.
    let (mut command_lost, mut wrench_lost) = (false, false);
    let mut wrench = [0.0; 3];
    // The ticks of the command and the wrench in use (µs); lateness counts from the first tick.
    let (mut command_tick, mut wrench_tick) = (i64::MIN, i64::MIN);
    let first_tick = (world.time() * 1e6).round() as i64;
    let period = steps_per_tick as f64 * world.timestep();
    let mut last_heard = Instant::now();
    let started = Instant::now();
    loop {
        if last_heard.elapsed() > idle {
            return Err(SimNodeError::Idle(idle));
        }
        if let Clock::Realtime(factor) = clock {
            let due = Duration::from_secs_f64(world.time() / factor);
            if let Some(ahead) = due.checked_sub(started.elapsed()) {
                std::thread::sleep(ahead);
            }
        }
        let utime = (world.time() * 1e6).round() as i64;
        // A plan being made is waited for from the tick it names on (a failed one is not).
        loop {
            for event in events.borrow_mut().drain(..) {
                match event.kind.as_str() {
                    "planning" => {
                        awaited.insert((event.value * 1e6).round() as i64);
                    }
                    "plan_failed" => awaited.clear(),
                    _ => {}
                }
            }
            // The planner makes one plan at a time: a new plan's first segment is the awaited one.
            if plans.borrow_mut().drain(..).any(|p| p.segment == 0) {
                awaited.clear();
            }
            if let Some(status) = decisions.borrow_mut().take() {
                decided = decided.max(status.utime);
            }
            let planner_done = !await_planner || decided >= published;
            if planner_done && awaited.first().is_none_or(|&at| at >= utime) {
                break;
            }
            if last_heard.elapsed() > idle {
                return Err(SimNodeError::Idle(idle));
            }
            dispatch(lcm, Duration::from_millis(10), &mut counts.rejected)?;
            if let Some(stop) = stops.borrow_mut().take() {
                counts.stop_reason = stop.reason;
                return Ok(counts);
            }
        }
        // The object first: a node that answers the robot's state has the same tick's object.
        // The measured one before the true one: what the human sends in answer to the truth
        // reaches the planner after the tick's measured object, as the tick's order has it.
        let truth = object_state(&world, utime)?;
        lcm.publish(OBJECT_MEASURED, &sensors.object(&truth))?;
        lcm.publish(OBJECT_STATE, &truth)?;
        published = utime;
        let mut robot = robot_state(&world, utime, &joints, &controls)?;
        sensors.robot(&mut robot);
        lcm.publish(ROBOT_STATE, &robot)?;
        counts.ticks += 1;

        let begun = Instant::now();
        // In real-time pacing no tick waits past the wall time the next one is due.
        let due = match clock {
            Clock::Lockstep => None,
            Clock::Realtime(factor) => {
                Some(started + Duration::from_secs_f64((world.time() + period) / factor))
            }
        };
        // Lockstep takes only the tick's own messages; real time the latest not from a later one.
        let usable = |tick: i64| match clock {
            Clock::Lockstep => tick == utime,
            Clock::Realtime(_) => tick <= utime,
        };
        loop {
            // Only a command or a wrench counts against the idle time-out (set below).
            let wait = due.map_or(Duration::from_millis(10), |due| {
                due.saturating_duration_since(Instant::now())
                    .min(Duration::from_millis(10))
            });
            dispatch(lcm, wait, &mut counts.rejected)?;
            if let Some(stop) = stops.borrow_mut().take() {
                counts.stop_reason = stop.reason;
                return Ok(counts);
            }
            if let Some(command) = commands.borrow_mut().take() {
                if due.is_none() {
                    command_lost = false;
                }
                last_heard = Instant::now();
                if usable(command.utime) {
                    if apply_command(&command, &mut targets) {
                        counts.commands += 1;
                        command_tick = command.utime;
                    } else {
                        counts.rejected += 1;
                    }
                }
            }
            if let Some(w) = wrenches.borrow_mut().take() {
                if due.is_none() {
                    wrench_lost = false;
                }
                last_heard = Instant::now();
                if usable(w.utime) {
                    counts.wrenches += 1;
                    wrench_tick = w.utime;
                    wrench = [w.force_x, w.force_z, w.torque];
                }
            }
            let (have_command, have_wrench) = (command_tick == utime, wrench_tick == utime);
            let waiting_command = !have_command && !command_lost;
            let waiting_wrench = !have_wrench && !wrench_lost;
            if !waiting_command && !waiting_wrench {
                break;
            }
            if let Some(due) = due {
                if Instant::now() < due {
                    continue;
                }
                for (tick, lost, who, what) in [
                    (
                        command_tick,
                        &mut command_lost,
                        "ROBOT_COMMAND",
                        "holding the last posture",
                    ),
                    (
                        wrench_tick,
                        &mut wrench_lost,
                        "PARTNER_WRENCH",
                        "no partner wrench",
                    ),
                ] {
                    let late = utime - tick.max(first_tick) > REALTIME_LATE_US;
                    if late && !*lost {
                        lcm.publish(HIL_EVENT, &late_fault(utime, who, what))?;
                    }
                    *lost = late;
                }
                break;
            }
            if begun.elapsed() > watchdog {
                for (waiting, lost, who, what) in [
                    (
                        waiting_command,
                        &mut command_lost,
                        "ROBOT_COMMAND",
                        "holding the last posture",
                    ),
                    (
                        waiting_wrench,
                        &mut wrench_lost,
                        "PARTNER_WRENCH",
                        "no partner wrench",
                    ),
                ] {
                    if waiting {
                        *lost = true;
                        lcm.publish(HIL_EVENT, &fault(utime, who, what, watchdog))?;
                    }
                }
                break;
            }
        }
        let (have_command, have_wrench) = (command_tick == utime, wrench_tick == utime);
        counts.missed_commands += u64::from(!have_command);
        counts.missed_wrenches += u64::from(!have_wrench);
        // Lockstep holds on any tick without its command, real time on a late one.
        let (hold, drop_wrench) = match due {
            None => (!have_command, !have_wrench),
            Some(_) => (command_lost, wrench_lost),
        };
        if hold {
            for t in &mut targets {
                t.velocity = 0.0;
                t.feedforward = 0.0;
            }
        }
        if drop_wrench {
            wrench = [0.0; 3];
        }
        world.set_body_wrench(
            names::OBJECT_BODY,
            [0.0, wrench[0], wrench[1]],
            [wrench[2], 0.0, 0.0],
        )?;
        controls = controller.controls(&world, &targets)?;
        world.set_controls(&controls)?;
        world.step(steps_per_tick);
    }
}

/// Takes `command`'s set-points as the joint targets; false (and the targets unchanged) when
/// its arrays do not have one entry per joint.
fn apply_command(command: &RobotCommand, targets: &mut [JointTarget]) -> bool {
    let n = targets.len();
    if [
        command.position.len(),
        command.velocity.len(),
        command.torque_ff.len(),
    ] != [n; 3]
    {
        return false;
    }
    for (k, t) in targets.iter_mut().enumerate() {
        *t = JointTarget {
            position: command.position[k],
            velocity: command.velocity[k],
            feedforward: command.torque_ff[k],
        };
    }
    true
}

fn robot_state(
    world: &World,
    utime: i64,
    joints: &[String],
    controls: &[f64],
) -> Result<RobotState, SimError> {
    let mut position = Vec::with_capacity(joints.len());
    let mut velocity = Vec::with_capacity(joints.len());
    for joint in joints {
        position.push(world.joint_position(joint)?);
        velocity.push(world.joint_velocity(joint)?);
    }
    let mut wrist_force = [[0.0; 3]; 2];
    let mut wrist_torque = [[0.0; 3]; 2];
    for (k, (force, torque)) in names::WRIST_SENSORS.iter().enumerate() {
        wrist_force[k] = three(world.sensor(force)?);
        wrist_torque[k] = three(world.sensor(torque)?);
    }
    Ok(RobotState {
        utime,
        num_joints: joints.len() as i32,
        num_names: joints.len() as i32,
        joint_names: joints.to_vec(),
        position,
        velocity,
        torque: controls.to_vec(),
        wrist_force,
        wrist_torque,
    })
}

/// Mixed into the noise's seed for the encoders' own generator.
const ENCODER_STREAM: u64 = 0x656e_636f_6465_7273;

/// The robot's sensors as they read the simulation (module doc).
struct Sensors {
    noise: Option<SensorNoise>,
    draws: SplitMix64,
    /// The encoders' draws, apart from the others so that turning them on or off leaves the
    /// wrists' and the motion capture's noise as it was.
    encoder_draws: SplitMix64,
    /// Where the arm joints are in a robot state's arrays.
    arm_joints: Vec<usize>,
    /// The control period (s).
    period_s: f64,
    /// The object's true states of the last ticks, oldest first, for the motion capture's
    /// latency.
    past: VecDeque<ObjectState>,
    /// The last measured pose `[x, z, phi]`, for the measured velocity.
    measured: Option<[f64; 3]>,
}

impl Sensors {
    /// The sensors of a robot whose state arrays follow `joints`.
    fn new(noise: Option<SensorNoise>, period_s: f64, joints: &[String]) -> Self {
        let seed = noise.map_or(0, |n| n.seed);
        let arm_joints = joints
            .iter()
            .enumerate()
            .filter(|(_, name)| {
                Hand::BOTH
                    .into_iter()
                    .any(|hand| arm_joint_index(name, hand).is_some())
            })
            .map(|(k, _)| k)
            .collect();
        Self {
            noise,
            draws: dcm_stats::generator(seed),
            encoder_draws: dcm_stats::generator(seed ^ ENCODER_STREAM),
            arm_joints,
            period_s,
            past: VecDeque::new(),
            measured: None,
        }
    }

    /// Adds a tick's noise to `state`'s wrist readings, left hand first, force then torque, and
    /// to its arm joints' positions.
    fn robot(&mut self, state: &mut RobotState) {
        let Some(noise) = self.noise else {
            return;
        };
        for hand in 0..2 {
            for i in 0..3 {
                state.wrist_force[hand][i] += noise.wrist_force_n[i] * self.draws.normal();
            }
            for i in 0..3 {
                state.wrist_torque[hand][i] += noise.wrist_torque_nm[i] * self.draws.normal();
            }
        }
        for &k in &self.arm_joints {
            state.position[k] += noise.arm_joint_rad * self.encoder_draws.normal();
        }
    }

    /// `OBJECT_MEASURED` for the tick whose true state is `truth`.
    fn object(&mut self, truth: &ObjectState) -> ObjectState {
        let Some(noise) = self.noise else {
            return truth.clone();
        };
        let latency = (noise.object_latency_s / self.period_s).round() as usize;
        self.past.push_back(truth.clone());
        while self.past.len() > latency + 1 {
            self.past.pop_front();
        }
        let seen = &self.past[0];
        let sigma = [
            noise.object_position_m,
            noise.object_position_m,
            noise.object_angle_rad,
        ];
        let exact = [seen.x, seen.z, seen.phi];
        let pose: [f64; 3] = std::array::from_fn(|i| exact[i] + sigma[i] * self.draws.normal());
        let velocity = match self.measured.replace(pose) {
            Some(before) => std::array::from_fn(|i| (pose[i] - before[i]) / self.period_s),
            None => [seen.x_dot, seen.z_dot, seen.phi_dot],
        };
        truth.clone().with_planar(pose, velocity)
    }
}

fn three(values: Vec<f64>) -> [f64; 3] {
    [0, 1, 2].map(|k| values.get(k).copied().unwrap_or(f64::NAN))
}

fn object_state(world: &World, utime: i64) -> Result<ObjectState, SimError> {
    let phi = world.joint_position(names::HINGE_X)?;
    let (s, c) = (0.5 * phi).sin_cos();
    let (x, z) = (
        world.joint_position(names::SLIDE_Y)?,
        world.joint_position(names::SLIDE_Z)?,
    );
    let hands = world.contacts_by_prefix(names::OBJECT_BODY, names::SIDE_PREFIXES)?;
    Ok(ObjectState {
        utime,
        x,
        z,
        phi,
        x_dot: world.joint_velocity(names::SLIDE_Y)?,
        z_dot: world.joint_velocity(names::SLIDE_Z)?,
        phi_dot: world.joint_velocity(names::HINGE_X)?,
        position: world.body_position(names::OBJECT_BODY)?,
        // The planar joints turn the object about world +x only.
        quaternion: [c, s, 0.0, 0.0],
        contact_count: hands.map(|h| h.count as i32),
        contact_force: hands.map(|h| h.force),
        contact_point: hands.map(|h| h.point.unwrap_or([x, z])),
    })
}

fn late_fault(utime: i64, channel: &str, consequence: &str) -> HilEvent {
    HilEvent {
        utime,
        source: "sim".into(),
        kind: "fault".into(),
        message: format!(
            "the last {channel} is more than {} ms of simulated time old: {consequence}",
            REALTIME_LATE_US / 1000
        ),
        value: REALTIME_LATE_US as f64 * 1e-6,
    }
}

fn fault(utime: i64, channel: &str, consequence: &str, watchdog: Duration) -> HilEvent {
    HilEvent {
        utime,
        source: "sim".into(),
        kind: "fault".into(),
        message: format!("no {channel} for this tick within {watchdog:?}: {consequence}"),
        value: watchdog.as_secs_f64(),
    }
}

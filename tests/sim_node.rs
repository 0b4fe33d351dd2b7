//! The simulator and the human as the run starts them (`hil node sim`, `hil node human`), in
//! lockstep over LCM, with this test in the place of the IK holding the home posture: the human
//! carries the whole weight and turns the box toward 90 deg, so the box must follow the damped
//! oscillator of eq. (27) about its long axis, the robot must hold still, the watchdog must report
//! a missing command and hold, and both processes must stop on `HIL_STOP` with their counts.

mod support;

use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};

use dcm_msgs::{
    DCM_PLAN, DcmPlan, HIL_EVENT, HilEvent, HilStop, OBJECT_MEASURED, OBJECT_STATE, ObjectState,
    PARTNER_WRENCH, PartnerWrench, ROBOT_COMMAND, ROBOT_STATE, RobotCommand, RobotState, Transport,
};
use support::{Node, private_url};

/// The box of box_90deg (10 kg, 0.63 m x 0.36 m section) carried wholly by a partner who turns
/// it toward 90 deg: K = 500 N/m and 15 N m/rad, D = 50 N s/m and 1 N m s/rad.
const PARTNER: &str =
    "stiffness = [500.0, 500.0, 15.0]\ndamping = [50.0, 50.0, 1.0]\nload_share = 1.0";

/// phi(t) of the box about its long axis under the partner's spring-damper from rest at 0:
/// I phi'' = K (phi* - phi) - D phi', with I = m (w^2 + h^2) / 12 of the solid box.
fn oscillator(t: f64) -> f64 {
    let inertia = 10.0 * (0.63f64.powi(2) + 0.36f64.powi(2)) / 12.0;
    let (k, d, goal) = (15.0, 1.0, 90f64.to_radians());
    let omega = (k / inertia).sqrt();
    let zeta = d / (2.0 * (k * inertia).sqrt());
    let omega_d = omega * (1.0 - zeta * zeta).sqrt();
    let decay = (-zeta * omega * t).exp();
    goal * (1.0 - decay * ((omega_d * t).cos() + zeta * omega / omega_d * (omega_d * t).sin()))
}

fn hold(state: &RobotState, home: &[f64]) -> RobotCommand {
    RobotCommand {
        utime: state.utime,
        plan_id: -1,
        num_joints: home.len() as i32,
        position: home.to_vec(),
        velocity: vec![0.0; home.len()],
        torque_ff: vec![0.0; home.len()],
    }
}

#[test]
fn the_simulator_steps_in_lockstep_with_the_human_and_the_commands() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("carried_turn.toml");
    std::fs::write(
        &scenario,
        support::box_scenario("carried_turn", 90.0, PARTNER),
    )
    .unwrap();
    let scenario = scenario.display().to_string();
    let mjcf = support::root().join("mjcf").display().to_string();
    let url = private_url();
    let mut lcm = Transport::open(&url).unwrap();
    let states = support::inbox(&mut lcm, ROBOT_STATE);
    let objects = support::inbox(&mut lcm, OBJECT_STATE);
    let events = support::inbox(&mut lcm, HIL_EVENT);
    let mut human = Node::start(&["human", &scenario, "--lcm-url", &url]);
    // A plan that has taken over before any tick (take-over at utime -1), so the human acts by
    // eq. (27) from the first tick on, not holding the box for a grasp. The sim starts only once
    // the human has heard it: probed with a state of no tick (utime -1) at the start pose, the
    // human holds with no torque until then and answers with its spring's pull toward 90 deg,
    // K phi* = 23.6 N m, after. Plan and probe go again until that answer, so neither a slow
    // start nor a lost datagram lets the first ticks run with a holding human.
    let answers: Rc<RefCell<Vec<f64>>> = Rc::default();
    let sink = Rc::clone(&answers);
    lcm.subscribe(PARTNER_WRENCH, move |m: PartnerWrench| {
        if m.utime == -1 {
            sink.borrow_mut().push(m.torque)
        }
    })
    .unwrap();
    let plan = DcmPlan {
        takeover_utime: -1,
        ..DcmPlan::default()
    };
    let probe = ObjectState {
        utime: -1,
        z: 1.13,
        ..ObjectState::default()
    };
    let ready = Instant::now() + Duration::from_secs(30);
    while !answers.borrow().iter().any(|&tau| tau > 10.0) {
        assert!(
            Instant::now() < ready,
            "the human never acted on the plan: {:?}",
            answers.borrow()
        );
        lcm.publish(DCM_PLAN, &plan).unwrap();
        lcm.publish(OBJECT_STATE, &probe).unwrap();
        lcm.handle_timeout(Duration::from_millis(50)).unwrap();
    }
    let mut sim = Node::start(&[
        "sim",
        &scenario,
        "--lcm-url",
        &url,
        "--mjcf",
        &mjcf,
        "--watchdog-s",
        "0.5",
    ]);

    // Two bad commands first (another type's fingerprint, a wrong joint count), then hold home
    // for 3 s of simulated time: 600 ticks at 200 Hz.
    let mut home: Option<Vec<f64>> = None;
    let mut first: Option<RobotState> = None;
    let mut last: Option<RobotState> = None;
    let deadline = Instant::now() + Duration::from_secs(60);
    while last.as_ref().is_none_or(|s| s.utime < 3_000_000) {
        assert!(Instant::now() < deadline, "the lockstep run stalled");
        lcm.handle_timeout(Duration::from_millis(50)).unwrap();
        let pending: Vec<RobotState> = states.borrow_mut().drain(..).collect();
        for state in pending {
            if home.is_none() {
                lcm.publish(
                    "ROBOT_COMMAND",
                    &HilStop {
                        utime: 0,
                        reason: "not a command".into(),
                    },
                )
                .unwrap();
                let short = hold(&state, &state.position[1..]);
                lcm.publish(ROBOT_COMMAND, &short).unwrap();
                home = Some(state.position.clone());
                first = Some(state.clone());
            }
            lcm.publish(ROBOT_COMMAND, &hold(&state, home.as_ref().unwrap()))
                .unwrap();
            last = Some(state);
        }
    }
    let (first, last) = (first.unwrap(), last.unwrap());
    assert_eq!(first.num_joints, 32);
    assert_eq!(first.joint_names.len(), 32);
    assert!(
        events.borrow().iter().all(|e| e.kind != "fault"),
        "{:?}",
        events.borrow()
    );
    // The robot held still, and its wrist sensors weigh the hands (nothing else touches them).
    for (k, (a, b)) in first.position.iter().zip(&last.position).enumerate() {
        assert!(
            (a - b).abs() < 2e-3,
            "joint {} moved {a} -> {b}",
            first.joint_names[k]
        );
    }
    for hand in 0..2 {
        let f = last.wrist_force[hand];
        let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        assert!(norm > 5.0 && norm < 100.0, "hand {hand}: {f:?}");
    }
    // The box: carried in place, turning as the oscillator does.
    let objects: Vec<ObjectState> = objects.borrow().iter().cloned().collect();
    assert!(objects.len() >= 600, "{}", objects.len());
    for o in &objects {
        let t = o.utime as f64 * 1e-6;
        assert!(
            (o.z - 1.13).abs() < 5e-3 && o.x.abs() < 1e-3,
            "t {t}: {o:?}"
        );
        let expected = oscillator(t);
        assert!(
            (o.phi - expected).abs() < 2f64.to_radians(),
            "t {t}: phi {:.2} deg, the oscillator {:.2} deg",
            o.phi.to_degrees(),
            expected.to_degrees()
        );
    }
    let turned = objects.iter().map(|o| o.phi).fold(f64::MIN, f64::max);
    assert!(
        turned > 100f64.to_radians(),
        "overshoot of the underdamped turn: {turned}"
    );

    // No more commands: the watchdog reports it and the simulator goes on holding.
    let silent = Instant::now();
    lcm.handle_until(Duration::from_secs(5), || {
        events.borrow().iter().any(|e| e.kind == "fault")
    })
    .unwrap();
    let fault = events.borrow().iter().find(|e| e.kind == "fault").cloned();
    let fault = fault.expect("a fault when the commands stopped");
    assert_eq!(fault.source, "sim");
    assert!(fault.message.contains("ROBOT_COMMAND"), "{fault:?}");
    assert!(silent.elapsed() >= Duration::from_millis(400));
    states.borrow_mut().clear();
    lcm.handle_until(Duration::from_secs(5), || states.borrow().len() >= 50)
        .unwrap();
    let held = states
        .borrow()
        .back()
        .cloned()
        .expect("the simulator goes on ticking");
    for (a, b) in first.position.iter().zip(&held.position) {
        assert!((a - b).abs() < 2e-3, "the hold drifted {a} -> {b}");
    }

    support::stop(&lcm, held.utime);
    let counts = sim.counts_within(Duration::from_secs(5));
    assert_eq!(counts["stop_reason"], "test over");
    assert_eq!(counts["rejected"], 2, "{counts}");
    assert_eq!(counts["missed_wrenches"], 0, "{counts}");
    assert!(
        counts["missed_commands"].as_u64().unwrap() >= 50,
        "{counts}"
    );
    assert!(counts["commands"].as_u64().unwrap() >= 600, "{counts}");
    let human = human.counts_within(Duration::from_secs(5));
    // The human answered every state it heard (the simulator's ticks and this test's probes),
    // and every tick's wrench reached the simulator (no missed wrench above).
    assert_eq!(human["wrenches"], human["object_states"], "{human}");
    assert!(
        human["wrenches"].as_u64().unwrap() >= counts["wrenches"].as_u64().unwrap(),
        "{human} {counts}"
    );
}

/// The robot's MuJoCo folder and the shipped box_90deg scenario, as paths for the command line.
fn box_90deg_scene() -> (String, String) {
    let path = |p: &str| support::root().join(p).display().to_string();
    (path("mjcf"), path("scenarios/box_90deg.toml"))
}

#[test]
fn a_simulator_left_alone_stops_instead_of_running_on() {
    let (mjcf, scenario) = box_90deg_scene();
    let url = private_url();
    let mut sim = Node::start(&[
        "sim",
        &scenario,
        "--lcm-url",
        &url,
        "--mjcf",
        &mjcf,
        "--watchdog-s",
        "0.2",
        "--idle-timeout-s",
        "1",
    ]);
    let begun = Instant::now();
    let output = sim.output_within(Duration::from_secs(10));
    assert!(!output.status.success(), "{output:?}");
    assert!(begun.elapsed() >= Duration::from_secs(1));
}

/// Real-time pacing: the simulator keeps the wall clock's pace whoever answers, and when the
/// commands stop it reports them late once they are 50 ms of simulated time old (not after the
/// lockstep watchdog's wall-clock time-out) and holds the posture.
#[test]
fn in_real_time_a_command_50_ms_late_is_a_fault_and_the_clock_keeps_pace() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("paced.toml");
    let text = support::box_scenario("paced", 0.0, PARTNER) + "[sim]\npacing = \"realtime\"\n";
    std::fs::write(&scenario, text).unwrap();
    let scenario = scenario.display().to_string();
    let mjcf = support::root().join("mjcf").display().to_string();
    let url = private_url();
    let mut lcm = Transport::open(&url).unwrap();
    let states = support::inbox(&mut lcm, ROBOT_STATE);
    let events = support::inbox(&mut lcm, HIL_EVENT);
    // The lockstep watchdog's 10 s would stall every tick; real time must not wait for it.
    let mut sim = Node::start(&[
        "sim",
        &scenario,
        "--lcm-url",
        &url,
        "--mjcf",
        &mjcf,
        "--watchdog-s",
        "10",
    ]);
    // Hold home for 0.5 s of simulated time, then answer only with the partner's wrench.
    let silence_us = 500_000;
    let mut home: Option<Vec<f64>> = None;
    let mut first: Option<RobotState> = None;
    let mut last: Option<RobotState> = None;
    let mut silent_from: Option<(Instant, i64)> = None;
    let deadline = Instant::now() + Duration::from_secs(60);
    while last.as_ref().is_none_or(|s| s.utime < 1_500_000) {
        assert!(Instant::now() < deadline, "the paced run stalled");
        lcm.handle_timeout(Duration::from_millis(5)).unwrap();
        let pending: Vec<RobotState> = states.borrow_mut().drain(..).collect();
        for state in pending {
            let position = home.get_or_insert_with(|| state.position.clone()).clone();
            first.get_or_insert_with(|| state.clone());
            let wrench = PartnerWrench {
                utime: state.utime,
                force_z: 98.1,
                ..PartnerWrench::default()
            };
            lcm.publish(PARTNER_WRENCH, &wrench).unwrap();
            if state.utime < silence_us {
                lcm.publish(ROBOT_COMMAND, &hold(&state, &position))
                    .unwrap();
            } else if silent_from.is_none() {
                silent_from = Some((Instant::now(), state.utime));
            }
            last = Some(state);
        }
    }
    let (silent_wall, silent_utime) = silent_from.unwrap();
    let last = last.unwrap();
    // Never ahead of the wall clock (factor 1), and not held back by the 10 s watchdog.
    let simulated = Duration::from_micros((last.utime - silent_utime) as u64);
    let wall = silent_wall.elapsed();
    assert!(
        wall + Duration::from_millis(20) >= simulated,
        "{wall:?} {simulated:?}"
    );
    assert!(wall < simulated * 3, "{wall:?} for {simulated:?} simulated");
    // One fault after the commands stop, for the command, once it is 50 ms late (a loaded
    // machine may make an answer late before that, which is a fault too).
    let faults: Vec<HilEvent> = events
        .borrow()
        .iter()
        .filter(|e| e.kind == "fault" && e.utime >= silence_us)
        .cloned()
        .collect();
    assert_eq!(faults.len(), 1, "{faults:?}");
    let fault = &faults[0];
    assert!(fault.message.contains("ROBOT_COMMAND"), "{fault:?}");
    let late_by = fault.utime - (silence_us - 5_000);
    assert!(
        (50_000..=60_000).contains(&late_by),
        "fault {late_by} us after the last command: {fault:?}"
    );
    // The robot holds its posture.
    for (a, b) in first.unwrap().position.iter().zip(&last.position) {
        assert!((a - b).abs() < 2e-3, "the hold drifted {a} -> {b}");
    }
    support::stop(&lcm, last.utime);
    let counts = sim.counts_within(Duration::from_secs(5));
    assert_eq!(counts["stop_reason"], "test over");
    assert!(counts["commands"].as_u64().unwrap() >= 50, "{counts}");
}

/// What a lockstep run of box_90deg's scene over `ticks` ticks sent: its robot states, its
/// object states (the truth) and its measured object states, the robot holding home and this
/// test holding the box up for the partner, the simulator started with `extra` arguments.
type Held = (Vec<RobotState>, Vec<ObjectState>, Vec<ObjectState>);

fn held_still(extra: &[&str], ticks: usize) -> Held {
    let (mjcf, scenario) = box_90deg_scene();
    let url = private_url();
    let mut lcm = Transport::open(&url).unwrap();
    let states = support::inbox(&mut lcm, ROBOT_STATE);
    let truth = support::inbox(&mut lcm, OBJECT_STATE);
    let measured = support::inbox(&mut lcm, OBJECT_MEASURED);
    let mut args = vec!["sim", &scenario, "--lcm-url", &url, "--mjcf", &mjcf];
    args.extend_from_slice(extra);
    let _sim = Node::start(&args);
    let mut heard: Vec<RobotState> = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    while heard.len() < ticks {
        assert!(Instant::now() < deadline, "the held run stalled");
        lcm.handle_timeout(Duration::from_millis(20)).unwrap();
        let pending: Vec<RobotState> = states.borrow_mut().drain(..).collect();
        for state in pending {
            let home = heard.first().unwrap_or(&state).position.clone();
            let wrench = PartnerWrench {
                utime: state.utime,
                force_z: 98.1,
                ..PartnerWrench::default()
            };
            lcm.publish(PARTNER_WRENCH, &wrench).unwrap();
            lcm.publish(ROBOT_COMMAND, &hold(&state, &home)).unwrap();
            heard.push(state);
        }
    }
    support::stop(&lcm, heard.last().unwrap().utime);
    let all = |inbox: &std::rc::Rc<RefCell<std::collections::VecDeque<ObjectState>>>| {
        inbox.borrow().iter().cloned().collect()
    };
    (heard, all(&truth), all(&measured))
}

/// The standard deviation of a reading's change from one tick to the next over `states`,
/// over sqrt(2): a white noise's own deviation.
fn tick_to_tick_deviation(states: &[RobotState], reading: impl Fn(&RobotState) -> f64) -> f64 {
    let steps: Vec<f64> = states
        .windows(2)
        .map(|w| reading(&w[1]) - reading(&w[0]))
        .collect();
    let mean = steps.iter().sum::<f64>() / steps.len() as f64;
    let variance = steps.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (steps.len() - 1) as f64;
    (variance / 2.0).sqrt()
}

/// [`tick_to_tick_deviation`] per axis of the left wrist's force and torque.
fn tick_to_tick_noise(states: &[RobotState]) -> [f64; 6] {
    std::array::from_fn(|i| {
        tick_to_tick_deviation(states, |s| {
            let (f, t) = (s.wrist_force[0], s.wrist_torque[0]);
            [f[0], f[1], f[2], t[0], t[1], t[2]][i]
        })
    })
}

#[test]
fn with_noise_the_sensors_read_the_datasheets_deviation_and_without_it_they_read_the_truth() {
    // The last 300 of 400 ticks (1.5 s), once the hold has settled.
    let (noisy, truth, measured) = held_still(&["--noise"], 400);
    let (clean, clean_truth, clean_measured) = held_still(&[], 400);
    // Without noise the robot measures the object as it is.
    assert_eq!(clean_truth, clean_measured);
    // With it, the object as motion capture gives it: the pose of the tick before (7 ms is one
    // 5 ms tick, the nearest), off by the datasheet's noise.
    let datasheet = dcm_scenario::SensorNoise::DATASHEET;
    let (mut dx, mut dphi) = (Vec::new(), Vec::new());
    for m in &measured[100..] {
        let before = truth
            .iter()
            .find(|t| t.utime == m.utime - 5000)
            .expect("the tick before");
        dx.push(m.x - before.x);
        dphi.push(m.phi - before.phi);
    }
    let deviation = |d: &[f64]| (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt();
    let (sx, sphi) = (deviation(&dx), deviation(&dphi));
    assert!(
        (sx / datasheet.object_position_m - 1.0).abs() < 0.2,
        "{sx} m against {}",
        datasheet.object_position_m
    );
    assert!(
        (sphi / datasheet.object_angle_rad - 1.0).abs() < 0.2,
        "{sphi} rad against {}",
        datasheet.object_angle_rad
    );
    let sigma: Vec<f64> = datasheet
        .wrist_force_n
        .iter()
        .chain(&datasheet.wrist_torque_nm)
        .copied()
        .collect();
    let (noisy, clean) = (
        tick_to_tick_noise(&noisy[100..]),
        tick_to_tick_noise(&clean[100..]),
    );
    for i in 0..6 {
        // 300 draws give the deviation to about 4% (one standard error); 20% is five.
        assert!(
            (noisy[i] / sigma[i] - 1.0).abs() < 0.2,
            "axis {i}: {noisy:?} against the datasheet's {sigma:?}"
        );
        assert!(clean[i] < 0.1 * sigma[i], "axis {i}: {clean:?}");
    }
}

#[test]
fn with_noise_the_arm_joints_read_the_encoders_deviation_and_the_rest_read_exactly() {
    let (noisy, _, _) = held_still(&["--noise"], 400);
    let (clean, _, _) = held_still(&[], 400);
    let sigma = dcm_scenario::SensorNoise::DATASHEET.arm_joint_rad;
    let names = &noisy[0].joint_names;
    let arm = |name: &str| {
        ["left_joint_", "right_joint_"]
            .iter()
            .any(|side| name.starts_with(side))
    };
    assert_eq!(names.iter().filter(|n| arm(n)).count(), 14, "{names:?}");
    // Per joint, over the last 300 ticks.
    let noise =
        |states: &[RobotState], k: usize| tick_to_tick_deviation(&states[100..], |s| s.position[k]);
    for (k, name) in names.iter().enumerate() {
        let (n, c) = (noise(&noisy, k), noise(&clean, k));
        if arm(name) {
            assert!(
                (n / sigma - 1.0).abs() < 0.2,
                "{name}: {n} rad against {sigma}"
            );
        } else {
            // The base, the lift and the fingers, held still, read exactly.
            assert!(n < 0.1 * sigma, "{name}: {n} rad with noise");
        }
        assert!(c < 0.1 * sigma, "{name}: {c} rad without noise");
    }
}

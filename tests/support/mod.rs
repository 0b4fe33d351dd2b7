//! What the process tests share: the repository root, an LCM URL of the test's own, and a node
//! process that is killed if the test fails before the node stops.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use std::cell::RefCell;
use std::collections::{BTreeMap, VecDeque};
use std::rc::Rc;

use dcm_msgs::{Channel, HIL_STOP, HilStop, LcmType, ObjectState, Transport};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A scenario of the paper's box (box_90deg's: 0.63 m x 0.36 m section, 0.96 m long, 10 kg,
/// mu 0.5) turning from 0 to `goal_deg`, with the `[partner]` table's body `partner` (TOML
/// lines).
pub fn box_scenario(name: &str, goal_deg: f64, partner: &str) -> String {
    format!(
        r#"name = "{name}"
[object]
shape = "box"
width = 0.63
height = 0.36
length = 0.96
mass = 10.0
friction = 0.5
[start]
pose = [0.0, 1.13, 0.0]
[goal]
pose = [0.0, 1.13, {goal_deg:?}]
[partner]
{partner}
"#
    )
}

/// The object state at `t_s` (s) with the planar `pose` and `velocity`, as the simulator
/// publishes it: the object's centre at world x 1.36 m, turned about world +x only, no hand
/// touching it.
pub fn object_state(t_s: f64, pose: [f64; 3], velocity: [f64; 3]) -> ObjectState {
    ObjectState {
        utime: (t_s * 1e6).round() as i64,
        position: [1.36, 0.0, 0.0],
        contact_count: [0; 2],
        contact_force: [[0.0; 2]; 2],
        contact_point: [[pose[0], pose[1]]; 2],
        ..ObjectState::default()
    }
    .with_planar(pose, velocity)
}

/// A udpm URL on loopback whose port no other test uses: below the kernel's ephemeral range
/// (so no socket the OS hands out holds it while LCM binds it), one per call in this process,
/// the process's id spreading test binaries apart.
pub fn private_url() -> String {
    static CALLS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed) % 20;
    let port = 20_000 + (std::process::id() % 600) * 20 + call;
    format!("udpm://239.255.76.67:{port}?ttl=0")
}

/// A `hil node ...` process; killed if the test fails before the node stops by itself.
pub struct Node(Option<Child>);

impl Node {
    /// Starts `hil node` with `args`, its standard output captured.
    pub fn start(args: &[&str]) -> Node {
        let child = Command::new(env!("CARGO_BIN_EXE_hil"))
            .arg("node")
            .args(args)
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        Node(Some(child))
    }

    /// Waits up to `timeout` for the process to exit and returns what it printed.
    pub fn output_within(&mut self, timeout: Duration) -> Output {
        output_within(self.0.take().expect("the node runs"), timeout)
    }

    /// The counts the node printed as its last line, once it exited successfully.
    pub fn counts_within(&mut self, timeout: Duration) -> serde_json::Value {
        let output = self.output_within(timeout);
        assert!(output.status.success(), "{output:?}");
        serde_json::from_slice(&output.stdout).expect("one JSON line of counts")
    }
}

/// Waits up to `timeout` for `child` to exit and returns what it printed; kills it and fails
/// the test when it does not.
pub fn output_within(mut child: Child, timeout: Duration) -> Output {
    let deadline = Instant::now() + timeout;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the process did not stop within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

impl Drop for Node {
    fn drop(&mut self) {
        if let Some(child) = self.0.as_mut() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Sends SIGINT to `child`, as Ctrl-C in its terminal would.
pub fn interrupt(child: &Child) {
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

/// Asks every node on `lcm` to stop, as the orchestrator would at the end of a run.
pub fn stop(lcm: &Transport, utime: i64) {
    lcm.publish(
        HIL_STOP,
        &HilStop {
            utime,
            reason: "test over".into(),
        },
    )
    .unwrap();
}

/// Every message heard on `channel`, in order, for the test to drain or read.
pub fn inbox<M: LcmType + 'static>(
    lcm: &mut Transport,
    channel: Channel<M>,
) -> Rc<RefCell<VecDeque<M>>> {
    let inbox: Rc<RefCell<VecDeque<M>>> = Rc::default();
    let sink = Rc::clone(&inbox);
    lcm.subscribe(channel, move |m: M| sink.borrow_mut().push_back(m))
        .unwrap();
    inbox
}

/// The shipped scenario `shipped` with its time limit set to `limit_s` (s), written into `dir`
/// as `name` (its name then, as no other test's: its processes can be told from any other run's).
pub fn shipped_in(shipped: &str, dir: &Path, name: &str, limit_s: f64) -> PathBuf {
    let file = root().join(format!("scenarios/{shipped}.toml"));
    let text = std::fs::read_to_string(file).unwrap();
    let mut text: String = text
        .lines()
        .filter(|l| !l.starts_with("time_limit_s") && *l != format!("name = \"{shipped}\""))
        .map(|l| format!("{l}\n"))
        .collect();
    let limit = format!("time_limit_s = {limit_s:?}");
    if text.contains("[sim]") {
        text = text.replace("[sim]", &format!("[sim]\n{limit}"));
    } else {
        text += &format!("[sim]\n{limit}\n");
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The processes whose command line has `needle` as one of its arguments.
pub fn processes_with(needle: &str) -> Vec<u32> {
    let mut pids = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        if cmdline
            .split(|&b| b == 0)
            .any(|arg| arg == needle.as_bytes())
        {
            pids.push(pid);
        }
    }
    pids
}

/// Writes a made-up log of `seconds` of a run's traffic to `path` with the project's writer:
/// every 10 ms (100 Hz) an object state, a robot state, a command, an IK status, a wrench and a
/// planner status;
/// an intent each second; two plan segments and an event at the start; a stop at the end; and 10
/// messages on `OTHER` whose bytes are no message of the project. Returns the messages per
/// channel.
pub fn made_up_log(path: &Path, seconds: f64) -> BTreeMap<String, u64> {
    use dcm_hil::lcm_log::LogWriter;
    use dcm_msgs::*;
    let mut log = LogWriter::create(path).unwrap();
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let t0 = 1_700_000_000_000_000_i64;
    let mut put = |t_us: i64, channel: &str, data: Vec<u8>| {
        log.write(t0 + t_us, channel, &data).unwrap();
        *counts.entry(channel.to_owned()).or_default() += 1;
    };
    let knot = |t: f64| DcmPlanKnot {
        t,
        pose: [0.0, 1.13, 0.5 * t],
        ..DcmPlanKnot::default()
    };
    for segment in 0..2 {
        let plan = DcmPlan {
            plan_id: 0,
            segment,
            last: i8::from(segment == 1),
            kind: "Cnt&Cnt".into(),
            hand: "-".into(),
            converged: 1,
            num_knots: 3,
            knots: vec![knot(0.0), knot(0.5), knot(1.0)],
            ..DcmPlan::default()
        };
        put(0, DCM_PLAN.name(), encode(&plan).unwrap());
    }
    let event = HilEvent {
        source: "planner".into(),
        kind: "plan".into(),
        message: "made up".into(),
        value: 0.5,
        ..HilEvent::default()
    };
    put(0, HIL_EVENT.name(), encode(&event).unwrap());
    let ticks = (seconds * 100.0).round() as i64;
    let mut others = 0;
    for k in 0..ticks {
        let (t_us, t_s) = (k * 10_000, k as f64 * 0.01);
        let mut state = object_state(t_s, [0.0, 1.13, 0.1 * t_s], [0.0, 0.0, 0.1]);
        state.contact_count = [3, 2];
        put(t_us, OBJECT_STATE.name(), encode(&state).unwrap());
        let robot = RobotState {
            utime: t_us,
            num_joints: 2,
            num_names: 2,
            joint_names: vec!["lift".into(), "base_x".into()],
            position: vec![0.1, 0.2],
            velocity: vec![0.0; 2],
            torque: vec![0.0; 2],
            ..RobotState::default()
        };
        put(t_us, ROBOT_STATE.name(), encode(&robot).unwrap());
        let command = RobotCommand {
            utime: t_us,
            plan_id: 0,
            num_joints: 2,
            position: vec![0.1, 0.2],
            velocity: vec![0.0; 2],
            torque_ff: vec![0.0; 2],
        };
        put(t_us, ROBOT_COMMAND.name(), encode(&command).unwrap());
        let ik = IkStatus {
            utime: t_us,
            plan_id: 0,
            mode: 2,
            plan_time: t_s,
            position_error: [1e-3, 2e-3],
            angle_error: [0.01, 0.02],
            out_of_reach: 1,
            num_joints_at_limit: 1,
            joints_at_limit: vec!["lift".into()],
            ..IkStatus::default()
        };
        put(t_us, IK_STATUS.name(), encode(&ik).unwrap());
        let wrench = PartnerWrench {
            utime: t_us,
            force_x: 1.0,
            force_z: 49.0,
            torque: 0.5,
        };
        put(t_us, PARTNER_WRENCH.name(), encode(&wrench).unwrap());
        let status = PlannerStatus {
            utime: t_us,
            plan_id: 0,
        };
        put(t_us, PLANNER_STATUS.name(), encode(&status).unwrap());
        if k % 100 == 0 {
            let intent = PartnerIntent {
                utime: 0,
                goal_pose: [0.0, 1.13, std::f64::consts::FRAC_PI_2],
                load_share: 0.5,
                ..PartnerIntent::default()
            };
            put(t_us, PARTNER_INTENT.name(), encode(&intent).unwrap());
        }
        if k % (ticks / 10).max(1) == 0 && others < 10 {
            others += 1;
            put(t_us, "OTHER", vec![1, 2, 3, 4, 5]);
        }
    }
    let stop = HilStop {
        utime: ticks * 10_000,
        reason: "made up".into(),
    };
    put(ticks * 10_000, HIL_STOP.name(), encode(&stop).unwrap());
    log.finish().unwrap();
    counts
}

/// Counts the messages per channel that `lcm` dispatches (liblcm's own `LCM_SELF_TEST` left
/// out).
pub fn channel_counter(lcm: &mut Transport) -> Rc<RefCell<BTreeMap<String, u64>>> {
    let counts: Rc<RefCell<BTreeMap<String, u64>>> = Rc::default();
    let sink = Rc::clone(&counts);
    lcm.subscribe_raw(".*", move |m: dcm_msgs::Received<'_>| {
        if m.channel != "LCM_SELF_TEST" {
            *sink.borrow_mut().entry(m.channel.to_owned()).or_default() += 1;
        }
    })
    .unwrap();
    counts
}

//! The orchestrated run (`hil SCENARIO`): the four processes of [`crate::nodes`] started on one
//! LCM URL of the run's own, the run watched ([`crate::monitor`]) until the object reaches the
//! goal, drops, a fault is heard, a process dies, the time limit passes or the user interrupts;
//! then `HIL_STOP` to everyone, signals after a grace time, and `report.json`, `trace.csv`,
//! `run.svg` ([`crate::run_plot`]), `contacts.svg` and `forces.svg` ([`crate::contact_plot`])
//! in the output folder. Every process's standard output (its counts) and error (its log) go to
//! `<node>.out` and `<node>.log` there. With a log file ([`RunOptions::log`]) every channel of
//! the run is recorded ([`crate::recorder`]) from before the first process starts until every
//! process has exited and what they sent has been heard, however the run ends.
//!
//! A run can be split across machines ([`RunOptions::nodes`]): each side starts its share of
//! the processes on one LCM URL both know. The side with the simulator is this run, watching
//! and reporting as on one machine; the other side is [`crate::split_run`].

use std::cell::RefCell;
use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use dcm_msgs::{
    Channel, DCM_PLAN, HIL_EVENT, HIL_STOP, HilStop, IK_STATUS, LcmType, OBJECT_STATE,
    PARTNER_ESTIMATE, PARTNER_INTENT, PARTNER_WRENCH, PLANNER_STATUS, ROBOT_COMMAND, ROBOT_STATE,
    Transport, TransportError,
};
use dcm_scenario::Scenario;

use crate::arrivals::ArrivalLog;
use crate::monitor::{IntentChangeRecord, Report, RunMonitor, Verdict};
use crate::nodes::planner::{IntentSource, Latency, WrenchSource};
use crate::recorder::{RecordError, Recorder};

/// One of the run's processes (`hil node NAME`), in the order they start: the simulator last,
/// as its first tick starts the clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum NodeName {
    Human,
    Planner,
    Ik,
    Sim,
}

impl NodeName {
    /// Every process of a run, in the order they start.
    pub const ALL: [NodeName; 4] = [
        NodeName::Human,
        NodeName::Planner,
        NodeName::Ik,
        NodeName::Sim,
    ];

    /// The name `hil node` takes and the run's files carry (`<name>.out`, `<name>.log`).
    pub fn as_str(self) -> &'static str {
        match self {
            NodeName::Human => "human",
            NodeName::Planner => "planner",
            NodeName::Ik => "ik",
            NodeName::Sim => "sim",
        }
    }
}

/// The idle time-out of the processes of a run split across machines (s): the side started
/// first waits this long for the other side's first message.
pub const SPLIT_IDLE_S: f64 = 120.0;

/// How a run is set up.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The scenario file the processes load.
    pub scenario_path: PathBuf,
    /// Where the report and the processes' output go.
    pub out_dir: PathBuf,
    /// The LCM URL; `None`: the scenario's `sim.lcm_url`, or else one of the run's own.
    pub lcm_url: Option<String>,
    /// How planning time delays the plans.
    pub latency: Latency,
    /// The partner intent the planner plans for.
    pub intent: IntentSource,
    /// Where the planner's intent estimator takes the robot's wrench on the object from.
    pub wrench: WrenchSource,
    /// Noise on the sensors even when the scenario has no `[sim.noise]`
    /// ([`dcm_scenario::SimParams::sensor_noise`]).
    pub noise: bool,
    /// The grasp before the first plan takes over (s of simulated time).
    pub grasp_s: f64,
    /// The robot's MuJoCo files.
    pub mjcf: PathBuf,
    /// The `hil` executable whose `node` commands are the processes.
    pub exe: PathBuf,
    /// Print progress to standard error.
    pub progress: bool,
    /// Record every channel of the run into this LCM log file.
    pub log: Option<PathBuf>,
    /// The processes this side starts; the others run elsewhere, on the same LCM URL
    /// ([`NodeName::ALL`] for a run on one machine).
    pub nodes: Vec<NodeName>,
}

impl RunOptions {
    /// Whether this side starts `node`.
    pub fn starts(&self, node: NodeName) -> bool {
        self.nodes.contains(&node)
    }

    /// Whether some process of the run runs elsewhere.
    pub fn is_split(&self) -> bool {
        NodeName::ALL.iter().any(|&node| !self.starts(node))
    }

    /// The run's LCM URL: the option's, else the scenario's `sim.lcm_url`, else (on one
    /// machine only) one of the run's own on loopback. A split run needs one both sides know.
    pub fn url(&self, scenario: &Scenario) -> Result<String, RunError> {
        match (&self.lcm_url, &scenario.sim.lcm_url) {
            (Some(url), _) | (None, Some(url)) => Ok(url.clone()),
            (None, None) if self.is_split() => Err(RunError::SplitWithoutUrl),
            (None, None) => own_url(),
        }
    }
}

/// Why a run could not be carried out (a run that ends without reaching the goal is a report,
/// not an error).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("{what} {path}")]
    Io {
        what: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the scenario's object")]
    Object(#[from] dcm_model::ModelError),
    #[error("writing the report")]
    Report(#[from] serde_json::Error),
    #[error("drawing {0}")]
    Plot(&'static str),
    #[error("the simulator's scene")]
    Scene(#[from] crate::scene::SceneError),
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error("the robot's workspace export")]
    Workspace(#[from] dcm_robot::RobotError),
    #[error(transparent)]
    Reach(#[from] crate::planning::ReachError),
    #[error(
        "a run split across machines (--nodes) needs the LCM URL both sides use: give --lcm-url \
         (udpm://GROUP:PORT?ttl=1 between machines) or the scenario's sim.lcm_url"
    )]
    SplitWithoutUrl,
    #[error("--nodes names no process to start")]
    NoNodes,
}

/// Why a run ended: [`Ending::cause`] is the report's `end_cause`, its text the report's
/// `ended`.
#[derive(Debug, Clone, PartialEq)]
pub enum Ending {
    /// The object rested within the tolerances of the partner's final goal.
    Reached,
    /// The object fell more than the drop height below its planned height.
    Dropped,
    /// A node published a `fault` event.
    Fault,
    /// A process exited: its name and exit status.
    ProcessExited(&'static str, String),
    /// The user interrupted the run.
    Interrupted,
    /// Writing the run's log file failed.
    LogFailed(PathBuf),
    /// The simulated time reached the scenario's `sim.time_limit_s` (s).
    TimeLimit(f64),
    /// No object state arrived for this long (wall time).
    Stalled(Duration),
}

impl Ending {
    /// One word for the kind of ending: `reached`, `dropped`, `fault`, `process_exited`,
    /// `interrupted`, `log_failed`, `time_limit` or `stalled`.
    pub fn cause(&self) -> &'static str {
        match self {
            Ending::Reached => "reached",
            Ending::Dropped => "dropped",
            Ending::Fault => "fault",
            Ending::ProcessExited(..) => "process_exited",
            Ending::Interrupted => "interrupted",
            Ending::LogFailed(_) => "log_failed",
            Ending::TimeLimit(_) => "time_limit",
            Ending::Stalled(_) => "stalled",
        }
    }
}

impl std::fmt::Display for Ending {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Ending::Reached => write!(f, "reached the goal"),
            Ending::Dropped => write!(f, "dropped the object"),
            Ending::Fault => write!(f, "a fault"),
            Ending::ProcessExited(node, status) => {
                write!(f, "the {node} process exited ({status})")
            }
            Ending::Interrupted => write!(f, "interrupted"),
            Ending::LogFailed(path) => write!(f, "writing the log {} failed", path.display()),
            Ending::TimeLimit(s) => write!(f, "the time limit of {s} s"),
            Ending::Stalled(d) => write!(f, "no object state for {d:?}"),
        }
    }
}

/// Wall time the first three processes get to subscribe before the simulator starts.
const STARTUP: Duration = Duration::from_millis(1500);
/// Wall time the processes get to stop after `HIL_STOP` before they are killed.
pub(crate) const GRACE: Duration = Duration::from_secs(5);
/// Wall time without an object state after which the run counts as stalled.
const STALL: Duration = Duration::from_secs(30);
/// After the processes have exited, the recorder takes what is still queued until nothing has
/// come for this long...
const QUIET: Duration = Duration::from_millis(200);
/// ...or for at most this long.
const DRAIN: Duration = Duration::from_secs(3);

/// Runs `scenario` as `options` say until it ends; `interrupted` is set by the caller's signal
/// handler. Writes `report.json` into `options.out_dir` and returns it. Before any process
/// starts (and before the output folder is made) the scenario is checked: the simulator's scene
/// must load, and at every goal some pair of the object's contacts must lie within the hands'
/// workspaces ([`crate::planning::goals_in_reach`]).
pub fn run(
    scenario: &Scenario,
    options: &RunOptions,
    interrupted: Arc<AtomicBool>,
) -> Result<Report, RunError> {
    // A split run needs its URL, what the simulator will load must load, and the robot must be
    // able to hold the object at the goals, before any process starts.
    let url = options.url(scenario)?;
    crate::scene::robot_world(scenario, &options.mjcf)?;
    let (mut lcm, recorder) = open_run(scenario, options, &url)?;
    eprintln!(
        "{}: LCM on {url} (watch it with: hil spy --lcm-url '{url}', or lcm-spy: tools/spy --lcm-url '{url}')",
        scenario.name
    );
    let mut monitor = RunMonitor::new(scenario)?;
    let states = queue(&mut lcm, OBJECT_STATE)?;
    // When the states and commands arrived (wall clock), for a tick's round trip and the
    // replans' latencies.
    let arrivals: Rc<RefCell<ArrivalLog>> = Rc::default();
    let sink = Rc::clone(&arrivals);
    lcm.subscribe(OBJECT_STATE, move |m: dcm_msgs::ObjectState| {
        sink.borrow_mut().state(m.utime, Instant::now())
    })?;
    let sink = Rc::clone(&arrivals);
    lcm.subscribe(ROBOT_COMMAND, move |m: dcm_msgs::RobotCommand| {
        sink.borrow_mut().command(m.plan_id, Instant::now())
    })?;
    let segments = queue(&mut lcm, DCM_PLAN)?;
    let events = queue(&mut lcm, HIL_EVENT)?;
    let wrenches = queue(&mut lcm, PARTNER_WRENCH)?;
    let estimates = queue(&mut lcm, PARTNER_ESTIMATE)?;
    let counted = [
        (ROBOT_STATE.name(), count(&mut lcm, ROBOT_STATE)?),
        (ROBOT_COMMAND.name(), count(&mut lcm, ROBOT_COMMAND)?),
        (IK_STATUS.name(), count(&mut lcm, IK_STATUS)?),
        (PARTNER_INTENT.name(), count(&mut lcm, PARTNER_INTENT)?),
        (PLANNER_STATUS.name(), count(&mut lcm, PLANNER_STATUS)?),
    ];
    let mut messages: BTreeMap<String, u64> = BTreeMap::new();

    let begun = Instant::now();
    let mut children = Vec::with_capacity(options.nodes.len());
    for node in NodeName::ALL.into_iter().filter(|&n| options.starts(n)) {
        if node == NodeName::Sim {
            std::thread::sleep(STARTUP);
        }
        children.push((node.as_str(), spawn(node, &url, options)?));
    }
    let mut heard = Instant::now();
    let mut last_progress = Instant::now();
    let ended = loop {
        lcm.handle_timeout(Duration::from_millis(20))
            .or_else(|e| match e {
                TransportError::Decode { .. } => {
                    *messages.entry("rejected".into()).or_default() += 1;
                    Ok(true)
                }
                e => Err(e),
            })?;
        for segment in segments.borrow_mut().drain(..) {
            *messages.entry(DCM_PLAN.name().into()).or_default() += 1;
            arrivals
                .borrow_mut()
                .segment(segment.plan_id, segment.segment, segment.utime);
            monitor.plan_segment(&segment);
        }
        for event in events.borrow_mut().drain(..) {
            *messages.entry(HIL_EVENT.name().into()).or_default() += 1;
            monitor.event(&event);
        }
        for wrench in wrenches.borrow_mut().drain(..) {
            *messages.entry(PARTNER_WRENCH.name().into()).or_default() += 1;
            monitor.partner_wrench(&wrench);
        }
        for estimate in estimates.borrow_mut().drain(..) {
            *messages.entry(PARTNER_ESTIMATE.name().into()).or_default() += 1;
            monitor.partner_estimate(&estimate);
        }
        let mut verdict = Verdict::Running;
        for state in states.borrow_mut().drain(..) {
            *messages.entry(OBJECT_STATE.name().into()).or_default() += 1;
            heard = Instant::now();
            verdict = monitor.object_state(&state);
            if verdict != Verdict::Running {
                break;
            }
        }
        if options.progress && last_progress.elapsed() > Duration::from_secs(1) {
            last_progress = Instant::now();
            let t = monitor.sim_time();
            eprint!(
                "\r{}: {t:7.2} s simulated, {:4.1}x real time   ",
                scenario.name,
                t / begun.elapsed().as_secs_f64()
            );
        }
        match verdict {
            Verdict::Reached => break Ending::Reached,
            Verdict::Dropped => break Ending::Dropped,
            Verdict::Running => {}
        }
        if monitor.faulted() {
            break Ending::Fault;
        }
        if let Some(gone) = exited(&mut children) {
            break gone;
        }
        if interrupted.load(Ordering::SeqCst) {
            break Ending::Interrupted;
        }
        if let Some(recorder) = recorder.as_ref().filter(|r| r.failed()) {
            break Ending::LogFailed(recorder.path().to_owned());
        }
        if monitor.sim_time() >= scenario.sim.time_limit_s {
            break Ending::TimeLimit(scenario.sim.time_limit_s);
        }
        if heard.elapsed() > STALL {
            break Ending::Stalled(STALL);
        }
    };
    let end_cause = ended.cause();
    let ended = ended.to_string();
    if options.progress {
        eprintln!();
    }
    let wall_time_s = begun.elapsed().as_secs_f64();
    stop(&lcm, &ended, &mut children)?;
    for (channel, n) in &counted {
        messages.insert((*channel).into(), *n.borrow());
    }
    let logged = recorder
        .map(|recorder| {
            drain(&mut lcm)?;
            recorder.finish(&mut lcm)
        })
        .transpose();
    let nodes = NodeName::ALL
        .iter()
        .map(|&node| {
            let outcome = if options.starts(node) {
                node_outcome(&options.out_dir, node.as_str())
            } else {
                serde_json::json!({ "elsewhere": true })
            };
            (node.as_str().to_owned(), outcome)
        })
        .collect();
    let mut report = monitor.report(
        &ended,
        end_cause,
        wall_time_s,
        (
            &options.latency.to_string(),
            &options.intent.to_string(),
            &options.wrench.to_string(),
        ),
        messages,
        nodes,
    );
    let arrivals = arrivals.borrow();
    report.tick_us_median = arrivals.tick_us_median();
    report.sensor_noise = scenario.sim.sensor_noise(options.noise);
    let logged = match logged {
        Ok(counts) => {
            report.logged = counts;
            None
        }
        Err(e) => Some(e),
    };
    for replan in &mut report.replans {
        replan.latency_to_first_command_s = arrivals.latency_to_first_command_s(replan.utime);
    }
    report.intent_changes = scenario
        .partner
        .changes
        .iter()
        .map(|change| IntentChangeRecord {
            at_s: change.at_s,
            latency_to_first_command_s: arrivals
                .latency_after_s((change.at_s * 1e6).round() as i64),
        })
        .collect();
    report.partner_changes = monitor.partner_changes(&scenario.partner.changes);
    let mut trace = String::from(
        "t_s,x_m,z_m,phi_deg,planned_x_m,planned_z_m,planned_phi_deg,left_contacts,\
         right_contacts,left_fx_n,left_fz_n,right_fx_n,right_fz_n\n",
    );
    for s in monitor.samples() {
        let p = s.planned.unwrap_or([f64::NAN; 3]);
        trace += &format!(
            "{:.3},{:.4},{:.4},{:.2},{:.4},{:.4},{:.2},{},{},{:.1},{:.1},{:.1},{:.1}\n",
            s.t,
            s.pose[0],
            s.pose[1],
            s.pose[2].to_degrees(),
            p[0],
            p[1],
            p[2].to_degrees(),
            s.contacts[0],
            s.contacts[1],
            s.forces[0][0],
            s.forces[0][1],
            s.forces[1][0],
            s.forces[1][1]
        );
    }
    write(&options.out_dir.join("trace.csv"), &trace)?;
    write(
        &options.out_dir.join("estimate.csv"),
        &estimate_csv(monitor.estimates(), scenario),
    )?;
    let goal_changes: Vec<f64> = scenario.partner.changes.iter().map(|c| c.at_s).collect();
    let goals: Vec<crate::run_plot::GoalTrace> = monitor
        .estimates()
        .iter()
        .map(|e| crate::run_plot::GoalTrace {
            t: e.t,
            true_phi: scenario.intent_at(e.t).goal.phi,
            estimated_phi: e.goal_phi,
        })
        .collect();
    let svg = crate::run_plot::run_svg(
        monitor.samples(),
        &monitor.swing_bands(),
        &goal_changes,
        &goals,
    )
    .map_err(|_| RunError::Plot("run.svg"))?;
    write(&options.out_dir.join("run.svg"), &svg)?;
    let svg = crate::contact_plot::contacts_svg(&monitor.contact_phases(), monitor.samples())
        .map_err(|_| RunError::Plot("contacts.svg"))?;
    write(&options.out_dir.join("contacts.svg"), &svg)?;
    let svg = crate::contact_plot::forces_svg(monitor.samples())
        .map_err(|_| RunError::Plot("forces.svg"))?;
    write(&options.out_dir.join("forces.svg"), &svg)?;
    let path = options.out_dir.join("report.json");
    write(&path, &(serde_json::to_string_pretty(&report)? + "\n"))?;
    match logged {
        Some(e) => Err(e.into()),
        None => Ok(report),
    }
}

/// What both sides of a run do before any process starts, once they know the run's LCM `url`
/// ([`RunOptions::url`]): the goals checked to be within the hands' reach
/// ([`crate::planning::goals_in_reach`]), the output folder made, LCM opened on the URL and,
/// with [`RunOptions::log`], the recorder started.
pub(crate) fn open_run(
    scenario: &Scenario,
    options: &RunOptions,
    url: &str,
) -> Result<(Transport, Option<Recorder>), RunError> {
    let workspaces = crate::planning::robot_workspaces()?;
    crate::planning::goals_in_reach(scenario, workspaces, crate::planning::WORKSPACE_SPACING)?;
    std::fs::create_dir_all(&options.out_dir).map_err(|source| RunError::Io {
        what: "creating",
        path: options.out_dir.clone(),
        source,
    })?;
    let mut lcm = Transport::open(url)?;
    let recorder = match &options.log {
        Some(path) => Some(Recorder::start(&mut lcm, path)?),
        None => None,
    };
    Ok((lcm, recorder))
}

/// Dispatches what is still queued once the processes have exited, until [`QUIET`] passes
/// without a message or [`DRAIN`] in all. Messages that do not decode are dispatched as well.
pub(crate) fn drain(lcm: &mut Transport) -> Result<(), TransportError> {
    let deadline = Instant::now() + DRAIN;
    while Instant::now() < deadline {
        match lcm.handle_timeout(QUIET) {
            Ok(true) | Err(TransportError::Decode { .. }) => {}
            Ok(false) => break,
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

fn write(path: &Path, text: &str) -> Result<(), RunError> {
    std::fs::write(path, text).map_err(|source| RunError::Io {
        what: "writing",
        path: path.to_owned(),
        source,
    })
}

/// A udpm URL on loopback (`ttl=0`) on a port the OS says is free: no other run hears it.
fn own_url() -> Result<String, RunError> {
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|socket| socket.local_addr())
        .map_err(|source| RunError::Io {
            what: "finding a free port on",
            path: PathBuf::from("127.0.0.1"),
            source,
        })?
        .port();
    Ok(format!("udpm://239.255.76.67:{port}?ttl=0"))
}

/// Queues every message of `channel`, with liblcm keeping [`dcm_msgs::DEEP_QUEUE`] undispatched
/// ones: the report and the trace lose none while the orchestrator is descheduled.
fn queue<M: LcmType + 'static>(
    lcm: &mut Transport,
    channel: Channel<M>,
) -> Result<Rc<RefCell<VecDeque<M>>>, TransportError> {
    let inbox: Rc<RefCell<VecDeque<M>>> = Rc::default();
    let sink = Rc::clone(&inbox);
    let id = lcm.subscribe(channel, move |m: M| sink.borrow_mut().push_back(m))?;
    lcm.set_queue_capacity(id, dcm_msgs::DEEP_QUEUE)?;
    Ok(inbox)
}

/// Counts the messages of `channel` (liblcm's queue as in [`queue`]).
fn count<M: LcmType + 'static>(
    lcm: &mut Transport,
    channel: Channel<M>,
) -> Result<Rc<RefCell<u64>>, TransportError> {
    let n: Rc<RefCell<u64>> = Rc::default();
    let sink = Rc::clone(&n);
    let id = lcm.subscribe(channel, move |_: M| *sink.borrow_mut() += 1)?;
    lcm.set_queue_capacity(id, dcm_msgs::DEEP_QUEUE)?;
    Ok(n)
}

/// Starts `hil node NODE` for the run; in a split run with [`SPLIT_IDLE_S`] as its idle
/// time-out.
pub(crate) fn spawn(node: NodeName, url: &str, options: &RunOptions) -> Result<Child, RunError> {
    let file = |ext: &str| {
        let path = options.out_dir.join(format!("{}.{ext}", node.as_str()));
        File::create(&path).map_err(|source| RunError::Io {
            what: "creating",
            path,
            source,
        })
    };
    let mut command = Command::new(&options.exe);
    command
        .arg("node")
        .arg(node.as_str())
        .arg(&options.scenario_path)
        .args(["--lcm-url", url])
        .stdin(Stdio::null())
        .stdout(file("out")?)
        .stderr(file("log")?);
    if options.is_split() {
        command.args(["--idle-timeout-s", &SPLIT_IDLE_S.to_string()]);
    }
    match node {
        NodeName::Planner => {
            command
                .args(["--latency", &options.latency.to_string()])
                .args(["--intent", &options.intent.to_string()])
                .args(["--wrench", &options.wrench.to_string()])
                .args(["--grasp-s", &options.grasp_s.to_string()]);
        }
        NodeName::Sim => {
            command.arg("--mjcf").arg(&options.mjcf);
            if options.latency != Latency::Measured {
                command.arg("--await-planner");
            }
            if options.noise {
                command.arg("--noise");
            }
        }
        NodeName::Human | NodeName::Ik => {}
    }
    command.spawn().map_err(|source| RunError::Io {
        what: "starting",
        path: options.exe.clone(),
        source,
    })
}

/// The first process that has exited, as the reason the run ends.
fn exited(children: &mut [(&'static str, Child)]) -> Option<Ending> {
    children.iter_mut().find_map(|(node, child)| {
        child
            .try_wait()
            .ok()
            .flatten()
            .map(|status| Ending::ProcessExited(node, status.to_string()))
    })
}

/// `HIL_STOP` for `reason`, then each process that has not stopped within the grace time
/// killed; every process is waited for, so none is left behind.
fn stop(
    lcm: &Transport,
    reason: &str,
    children: &mut [(&'static str, Child)],
) -> Result<(), RunError> {
    let message = HilStop {
        utime: 0,
        reason: reason.into(),
    };
    let deadline = Instant::now() + GRACE;
    loop {
        lcm.publish(HIL_STOP, &message)?;
        let mut running = 0;
        for (_, child) in children.iter_mut() {
            running += usize::from(matches!(child.try_wait(), Ok(None)));
        }
        if running == 0 || Instant::now() > deadline {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    reap(children)
}

/// Each process that still runs killed, then every process waited for, so none is left behind.
pub(crate) fn reap(children: &mut [(&'static str, Child)]) -> Result<(), RunError> {
    for (node, child) in children.iter_mut() {
        if matches!(child.try_wait(), Ok(None)) {
            eprintln!("the {node} process is still running: killing it");
            // It may exit between the check and the signal; either way it is waited for.
            let _ = child.kill();
        }
        child.wait().map_err(|source| RunError::Io {
            what: "waiting for the process",
            path: PathBuf::from(*node),
            source,
        })?;
    }
    Ok(())
}

/// What `node` printed last: its counts as JSON, or its last log line when it printed none.
pub(crate) fn node_outcome(dir: &Path, node: &str) -> serde_json::Value {
    let read = |ext: &str| std::fs::read_to_string(dir.join(format!("{node}.{ext}")));
    let counts = read("out").ok().and_then(|text| {
        text.lines()
            .rev()
            .find_map(|line| serde_json::from_str::<serde_json::Value>(line).ok())
    });
    counts.unwrap_or_else(|| {
        let last = read("log")
            .ok()
            .and_then(|text| text.lines().last().map(str::to_owned))
            .unwrap_or_default();
        serde_json::json!({ "error": last })
    })
}

/// `estimate.csv`: per sample of the intent estimator's output, the estimated goal orientation
/// and the partner's as the scenario gives it (deg; the estimated one empty where the estimate
/// has none) and the recovered and the applied partner wrench (N, N, N m; the applied one empty
/// where it was not heard).
fn estimate_csv(samples: &[crate::monitor::EstimateSample], scenario: &Scenario) -> String {
    let mut csv = String::from(
        "t_s,estimated_goal_phi_deg,scenario_goal_phi_deg,fx_n,fz_n,tau_nm,applied_fx_n,\
         applied_fz_n,applied_tau_nm\n",
    );
    for s in samples {
        let estimated = s
            .goal_phi
            .map_or(String::new(), |g| format!("{:.2}", g.to_degrees()));
        let applied = s.applied.map_or(",,".to_owned(), |a| {
            format!("{:.2},{:.2},{:.3}", a[0], a[1], a[2])
        });
        csv += &format!(
            "{:.3},{estimated},{:.2},{:.2},{:.2},{:.3},{applied}\n",
            s.t,
            scenario.intent_at(s.t).goal.phi.to_degrees(),
            s.wrench[0],
            s.wrench[1],
            s.wrench[2],
        );
    }
    csv
}

//! `hil SCENARIO.toml [--out DIR] [--lcm-url URL] [--latency measured|zero|fixed:MS] [--intent
//! oracle|estimated] [--wrench wrists|contacts] [--noise] [--log FILE] [--frames N] [--video
//! FILE.mp4] [--nodes human,planner,ik,sim]`: the hardware-in-the-loop run (see `dcm_hil::orchestrator`; with
//! `--nodes` a part of it, the rest on another machine, the side without the simulator in
//! `dcm_hil::split_run`); writes `report.json` into `--out` (default `target/hil/<scenario
//! name>/`), with `--log` every channel of the run into FILE in LCM's log format, with
//! `--frames` N keyframes of the run into its `keyframes/` folder (see `dcm_hil::keyframes`),
//! with `--video` the run as an MP4 (see `dcm_hil::video`), and exits 0 only when the object
//! reached the goal
//! without a drop, 2 when the run ended otherwise (dropped, time limit, fault, interrupted), 1 on
//! an error (a bad scenario: before any process starts).
//!
//! `hil smoke SCENARIO.toml`: the smoke run (see `dcm_hil::smoke`); exits non-zero
//! when its physics check fails.
//!
//! `hil plan SCENARIO.toml [--json FILE] [--plot FILE.svg]`: plan the scenario with the bilevel
//! planner and print regrasps, segments, explored nodes and timings (see `dcm_hil::planning`);
//! exits non-zero when a segment fell back or failed the verifier, or the plan misses the goal.
//!
//! `hil replay FILE [--speed S] [--channels REGEX] [--lcm-url URL]`: play an LCM log back onto
//! LCM at its recorded timing scaled by the speed (see `dcm_hil::replay`), then print the
//! messages played per channel; exits 1 when the log is corrupt (after playing what came before).
//!
//! `hil replay FILE --replan --scenario SCENARIO.toml --latency fixed:MS|zero [--grasp-s S]
//! [--horizon-s S] [--replan-off-m M] [--replan-off-deg D] [--replan-lost-s S]
//! [--intent oracle|estimated]
//! [--wrench wrists|contacts]`: instead of playing the log, re-run the planner on its object
//! and robot states and intents in their recorded order, with the run's scenario, planner
//! timing and intent and wrench sources, and compare its plans with the recorded `DCM_PLAN` (see
//! `dcm_hil::replan_log`); prints where they differ and exits 2 then, 0 when they agree, 1 on
//! an error.
//!
//! `hil render LOG --scenario SCENARIO.toml [--frames 4] [--video FILE.mp4] [--out DIR] [--mjcf
//! mjcf] [--width 640] [--height 480]`: keyframes of a logged run rendered offscreen (see
//! `dcm_hil::keyframes`), or with `--video` the whole run as an MP4 (see `dcm_hil::video`).
//!
//! `hil spy [--lcm-url URL] [--once] [--seconds S]`: watch an LCM network (see `dcm_hil::spy`,
//! `dcm_hil::watch`): per channel its type, count, rate, jitter and the last message's key
//! fields, on a screen of its own on a terminal, as plain lines every second otherwise, or once
//! after S seconds with `--once`.
//!
//! `hil node human|ik|planner|sim SCENARIO.toml --lcm-url URL`: run the simulated human, the IK,
//! the planner or the simulator as a process (see `dcm_hil::nodes`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use dcm_hil::planning::{PlanRun, run_plan};
use dcm_hil::plot::fig16_svg;

/// Run a dyadic collaborative manipulation scenario against the MuJoCo hardware stand-in.
#[derive(Debug, Parser)]
#[command(
    version,
    about,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    /// The scenario file (TOML, schema v1), e.g. scenarios/box_90deg.toml.
    #[arg(required = true)]
    scenario: Option<PathBuf>,
    /// Where report.json and the processes' output go [default: target/hil/SCENARIO_NAME].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// The LCM provider of the run [default: the scenario's sim.lcm_url, else a udpm URL on
    /// loopback of the run's own].
    #[arg(long)]
    lcm_url: Option<String>,
    /// How planning time delays a plan made from the measured state: measured, zero or
    /// fixed:MS.
    #[arg(long, default_value = "measured")]
    latency: dcm_hil::nodes::planner::Latency,
    /// Simulated time the robot gets to grasp the object, the partner holding it still, before
    /// the first plan takes over (s).
    #[arg(long, default_value_t = dcm_hil::nodes::planner::GRASP_S)]
    grasp_s: f64,
    /// The folder of the robot's MuJoCo files (world.xml and what it includes).
    #[arg(long, default_value = "mjcf")]
    mjcf: PathBuf,
    /// Record every channel of the run into this file, in LCM's log format (what lcm-logger
    /// writes and lcm-logplayer and `hil replay` play).
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
    /// The partner intent the planner plans for: the simulated human's PARTNER_INTENT
    /// (oracle) or the estimate from what the robot senses (estimated; PARTNER_ESTIMATE).
    #[arg(long, value_enum, default_value_t = dcm_hil::nodes::planner::IntentSource::Oracle)]
    intent: dcm_hil::nodes::planner::IntentSource,
    /// Where the intent estimator takes the robot's wrench on the object from: the wrist
    /// force-torque sensors of ROBOT_STATE (wrists) or the simulator's contact forces in
    /// OBJECT_STATE (contacts).
    #[arg(long, value_enum, default_value_t = dcm_hil::nodes::planner::WrenchSource::Wrists)]
    wrench: dcm_hil::nodes::planner::WrenchSource,
    /// Noise on the simulated sensors (the wrist force-torque sensors, the object's measured
    /// pose and its latency): the scenario's [sim.noise], or named sensors' values when it has
    /// none.
    #[arg(long)]
    noise: bool,
    /// After the run, render this many keyframes of it (as `hil render` does) into
    /// OUT/keyframes/; the run is logged for them (into OUT/run.lcm without --log).
    #[arg(long, value_name = "N")]
    frames: Option<usize>,
    /// After the run, render a video of it (as `hil render --video` does) into this MP4 file;
    /// the run is logged for it (into OUT/run.lcm without --log).
    #[arg(long, value_name = "FILE.mp4")]
    video: Option<PathBuf>,
    /// The processes this machine starts, of human, planner, ik and sim; the others run
    /// elsewhere on the same --lcm-url (udpm with ttl=1 between machines). The side with the
    /// simulator writes report.json and decides the exit status; the other side writes
    /// nodes.json and exits 0 only when that side stopped the run at the goal. Start the side
    /// without the simulator first.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_values_t = dcm_hil::orchestrator::NodeName::ALL
    )]
    nodes: Vec<dcm_hil::orchestrator::NodeName>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one process of the hardware-in-the-loop system (what the run launches).
    #[command(subcommand)]
    Node(Node),
    /// Play an LCM log (`hil SCENARIO --log`, lcm-logger) back onto LCM at its recorded timing;
    /// prints the messages played per channel.
    Replay {
        /// The log file.
        file: PathBuf,
        /// Playback speed over the recorded timing (inf: as fast as possible).
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Play only the channels this regular expression matches (whole names).
        #[arg(long, value_name = "REGEX")]
        channels: Option<String>,
        /// The LCM provider to play onto [default: LCM_DEFAULT_URL, else liblcm's default].
        #[arg(long)]
        lcm_url: Option<String>,
        /// Play nothing: re-run the planner on the log's object and robot states and intents in
        /// their recorded order and compare its plans with the recorded DCM_PLAN (segment kinds,
        /// regrasps, poses and forces); exits 2 where they differ.
        #[arg(
            long,
            requires = "scenario",
            requires = "latency",
            conflicts_with_all = ["speed", "channels", "lcm_url"]
        )]
        replan: bool,
        /// With --replan: the run's scenario file (the log does not carry it).
        #[arg(long, value_name = "SCENARIO.toml", requires = "replan")]
        scenario: Option<PathBuf>,
        #[command(flatten)]
        planner: ReplanTiming,
    },
    /// Watch an LCM network in the terminal: per channel the type, count, rate, jitter and the
    /// last message's key fields (q, Esc or Ctrl-C quits).
    Spy {
        /// The LCM provider to watch, e.g. the URL a run prints [default: LCM_DEFAULT_URL, else
        /// liblcm's default].
        #[arg(long)]
        lcm_url: Option<String>,
        /// Listen for --seconds, print one table and exit (for scripts).
        #[arg(long)]
        once: bool,
        /// How long to listen [default: 2 with --once, else until quit].
        #[arg(long)]
        seconds: Option<f64>,
    },
    /// Render keyframes of a logged run (`hil SCENARIO --log FILE`) offscreen: the robot and
    /// the object as the log had them, each hand's planned contact and the partner's force.
    Render {
        /// The log file.
        log: PathBuf,
        /// The run's scenario file (the log does not carry it).
        #[arg(long, value_name = "SCENARIO.toml")]
        scenario: PathBuf,
        /// How many keyframes, evenly spaced from the first plan's take-over to the end [default:
        /// 4, none with --video alone].
        #[arg(long)]
        frames: Option<usize>,
        /// Render the whole run into this MP4 file instead, at 30 frames per second of
        /// simulated time, through ffmpeg (width and height even).
        #[arg(long, value_name = "FILE.mp4")]
        video: Option<PathBuf>,
        /// Where the keyframes go [default: beside the log, in LOG_STEM-keyframes/].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// The folder of the robot's MuJoCo files (world.xml and what it includes).
        #[arg(long, default_value = "mjcf")]
        mjcf: PathBuf,
        /// Image width and height in pixels (at most 1280 x 960, the scene's offscreen buffer).
        #[arg(long, default_value_t = KEYFRAME_SIZE.0)]
        width: u32,
        #[arg(long, default_value_t = KEYFRAME_SIZE.1)]
        height: u32,
    },
    /// The smoke run: the scenario's object dropped onto the floor of its scene.
    Smoke {
        /// The scenario file (TOML, schema v1).
        scenario: PathBuf,
    },
    /// Plan the scenario offline with the bilevel planner (outer A*, inner HOLM segments).
    Plan {
        /// The scenario file (TOML, schema v1).
        scenario: PathBuf,
        /// Write the joined plan, its segments and the timings as JSON to this file.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
        /// Write phi(t) with the swing phases and the outer-level path as SVG (Fig. 16).
        #[arg(long, value_name = "FILE.svg")]
        plot: Option<PathBuf>,
    },
}

#[derive(Debug, Subcommand)]
enum Node {
    /// The simulated human: PARTNER_WRENCH for every OBJECT_STATE, PARTNER_INTENT on change and
    /// at 1 Hz.
    Human {
        #[command(flatten)]
        common: NodeArgs,
    },
    /// The IK: ROBOT_COMMAND for every ROBOT_STATE, holding the posture until a plan takes over,
    /// then each palm on its planned contact mapped through the measured object pose.
    Ik {
        #[command(flatten)]
        common: NodeArgs,
    },
    /// The planner: DCM_PLAN segment by segment from the OBJECT_STATE and PARTNER_INTENT it
    /// receives, a replan on every new intent and when the object leaves the plan.
    Planner {
        #[command(flatten)]
        common: NodeArgs,
        /// Hand out the next segment once the plan handed out ends less than this after the
        /// latest object state (s of simulated time).
        #[arg(long, default_value_t = dcm_hil::nodes::planner::HORIZON_S)]
        horizon_s: f64,
        /// How planning time delays a plan made from the measured state: measured (the wall
        /// time it took), zero, or fixed:MS.
        #[arg(long, default_value = "measured")]
        latency: dcm_hil::nodes::planner::Latency,
        /// Simulated time the robot gets to grasp the object before the first plan takes over
        /// (s).
        #[arg(long, default_value_t = dcm_hil::nodes::planner::GRASP_S)]
        grasp_s: f64,
        /// Plan anew from the measured state when the object is this far from the plan (m).
        #[arg(long, default_value_t = dcm_hil::nodes::planner::DEVIATION_M)]
        replan_off_m: f64,
        /// The same in orientation (deg).
        #[arg(long, default_value_t = dcm_hil::nodes::planner::DEVIATION_DEG)]
        replan_off_deg: f64,
        /// Plan anew when a hand the plan has in contact, after it touched the object, has not
        /// for this long (s of simulated time; a slip). Off when not given.
        #[arg(long)]
        replan_lost_s: Option<f64>,
        /// Plan for the oracle's PARTNER_INTENT or for the estimate (PARTNER_ESTIMATE).
        #[arg(long, value_enum, default_value_t = dcm_hil::nodes::planner::IntentSource::Oracle)]
        intent: dcm_hil::nodes::planner::IntentSource,
        /// The estimator's robot wrench: the wrist sensors (wrists) or the contacts (contacts).
        #[arg(long, value_enum, default_value_t = dcm_hil::nodes::planner::WrenchSource::Wrists)]
        wrench: dcm_hil::nodes::planner::WrenchSource,
    },
    /// The simulator: the scenario's robot scene in lockstep, ROBOT_STATE and OBJECT_STATE each
    /// tick, then that tick's ROBOT_COMMAND and PARTNER_WRENCH applied. Its idle time-out counts
    /// only commands and wrenches.
    Sim {
        #[command(flatten)]
        common: NodeArgs,
        /// The folder of the robot's MuJoCo files (world.xml and what it includes).
        #[arg(long, default_value = "mjcf")]
        mjcf: PathBuf,
        /// Wall time a tick waits for its command and wrench before the watchdog's fault (s).
        #[arg(long, default_value_t = 2.0)]
        watchdog_s: f64,
        /// Publish no tick before the planner has decided on the one before (`PLANNER_STATUS`),
        /// as a run with a fixed or zero planning latency needs to be reproducible.
        #[arg(long)]
        await_planner: bool,
        /// Noise on the sensors (wrists, the object's measured pose): the scenario's [sim.noise],
        /// or named sensors' values without one.
        #[arg(long)]
        noise: bool,
    },
}

/// The planner timing of the run a log recorded, for `hil replay --replan` (the log does not
/// carry it); the defaults are the planner process's.
#[derive(Debug, clap::Args)]
struct ReplanTiming {
    /// With --replan: the run's planning latency, fixed:MS or zero (a measured latency cannot
    /// be replanned).
    #[arg(long, requires = "replan")]
    latency: Option<dcm_hil::nodes::planner::Latency>,
    /// With --replan: the run's grasp time before the first plan takes over (s).
    #[arg(long, requires = "replan", default_value_t = dcm_hil::nodes::planner::GRASP_S)]
    grasp_s: f64,
    /// With --replan: the planner's receding horizon (s).
    #[arg(long, requires = "replan", default_value_t = dcm_hil::nodes::planner::HORIZON_S)]
    horizon_s: f64,
    /// With --replan: the planner's deviation bound in position (m).
    #[arg(long, requires = "replan", default_value_t = dcm_hil::nodes::planner::DEVIATION_M)]
    replan_off_m: f64,
    /// With --replan: the planner's deviation bound in orientation (deg).
    #[arg(long, requires = "replan", default_value_t = dcm_hil::nodes::planner::DEVIATION_DEG)]
    replan_off_deg: f64,
    /// With --replan: the planner's time after which a lost contact is a replan's cause (s).
    #[arg(long, requires = "replan")]
    replan_lost_s: Option<f64>,
    /// With --replan: the partner intent the run's planner planned for (oracle or estimated).
    #[arg(
        long,
        requires = "replan",
        value_enum,
        default_value_t = dcm_hil::nodes::planner::IntentSource::Oracle
    )]
    intent: dcm_hil::nodes::planner::IntentSource,
    /// With --replan: where the run's intent estimator took the robot's wrench from.
    #[arg(
        long,
        requires = "replan",
        value_enum,
        default_value_t = dcm_hil::nodes::planner::WrenchSource::Wrists
    )]
    wrench: dcm_hil::nodes::planner::WrenchSource,
}

/// What every node takes. Each prints its counts as one JSON line when `HIL_STOP` arrives.
#[derive(Debug, clap::Args)]
struct NodeArgs {
    /// The scenario file (TOML, schema v1).
    scenario: PathBuf,
    /// The LCM provider of the run, e.g. udpm://239.255.76.67:7667?ttl=0.
    #[arg(long)]
    lcm_url: String,
    /// Stop with an error after this long without any message (s).
    #[arg(long, default_value_t = 30.0)]
    idle_timeout_s: f64,
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    let args = Args::parse();
    // A run that went to its end without reaching the goal exits 2, as does a replanned log
    // whose plans differ; an error exits 1.
    let not_reached = match &args.command {
        None | Some(Command::Replay { replan: true, .. }) => ExitCode::from(2),
        Some(_) => ExitCode::FAILURE,
    };
    let outcome = match (&args.command, &args.scenario) {
        (
            Some(Command::Plan {
                scenario,
                json,
                plot,
            }),
            _,
        ) => plan(scenario, json.as_deref(), plot.as_deref()),
        (Some(Command::Node(node)), _) => run_node(node),
        (
            Some(Command::Replay {
                file,
                replan: true,
                scenario,
                planner,
                ..
            }),
            _,
        ) => replan_log(file, scenario.as_deref(), planner),
        (
            Some(Command::Replay {
                file,
                speed,
                channels,
                lcm_url,
                ..
            }),
            _,
        ) => replay(file, *speed, channels.as_deref(), lcm_url.as_deref()),
        (
            Some(Command::Spy {
                lcm_url,
                once,
                seconds,
            }),
            _,
        ) => spy(lcm_url.as_deref(), *once, *seconds),
        (
            Some(Command::Render {
                log,
                scenario,
                frames,
                video,
                out,
                mjcf,
                width,
                height,
            }),
            _,
        ) => render(
            log,
            scenario,
            (*frames, video.as_deref()),
            out.as_deref(),
            mjcf,
            (*width, *height),
        ),
        (Some(Command::Smoke { scenario }), _) => smoke(scenario),
        (None, Some(scenario)) => run(scenario, &args),
        (None, None) => Err(anyhow::anyhow!("no scenario file given")),
    };
    match outcome {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => not_reached,
        // One line, with its causes, as a user wants to read it (no backtrace).
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// A duration flag's value as a duration, or an error naming the flag.
fn seconds(flag: &str, value: f64) -> anyhow::Result<std::time::Duration> {
    std::time::Duration::try_from_secs_f64(value)
        .with_context(|| format!("{flag} {value} is not a duration in seconds"))
}

/// Runs one node until `HIL_STOP`, then prints what it did.
fn run_node(node: &Node) -> anyhow::Result<bool> {
    use dcm_hil::nodes;
    let (Node::Human { common }
    | Node::Ik { common }
    | Node::Planner { common, .. }
    | Node::Sim { common, .. }) = node;
    let idle = seconds("--idle-timeout-s", common.idle_timeout_s)?;
    let scenario = dcm_scenario::Scenario::from_file(&common.scenario)?;
    let mut lcm = dcm_msgs::Transport::open(&common.lcm_url)?;
    let counts = match node {
        Node::Human { .. } => {
            let human = dcm_hil::human::SimulatedHuman::new(&scenario)
                .with_context(|| format!("the partner of {}", scenario.name))?;
            let counts = nodes::human::run(&mut lcm, &human, idle).context("human node")?;
            serde_json::to_string(&counts)?
        }
        Node::Ik { .. } => {
            let object = dcm_hil::planning::object(&scenario)
                .with_context(|| format!("the object of {}", scenario.name))?;
            let robot = dcm_robot::RobotModel::from_urdf_str(dcm_robot::BUNDLED_URDF)?;
            let ik = dcm_robot::WholeBodyIk::new(&robot, dcm_robot::IkConfig::default())?;
            let counts =
                nodes::ik::run(&mut lcm, &ik, object.description(), idle).context("ik node")?;
            serde_json::to_string(&counts)?
        }
        Node::Planner {
            horizon_s,
            latency,
            grasp_s,
            replan_off_m,
            replan_off_deg,
            replan_lost_s,
            intent,
            wrench,
            ..
        } => {
            let timing = nodes::planner::Timing {
                horizon: seconds("--horizon-s", *horizon_s)?,
                latency: *latency,
                grasp: seconds("--grasp-s", *grasp_s)?,
                deviation: (*replan_off_m, replan_off_deg.to_radians()),
                lost_contact: replan_lost_s
                    .map(|s| seconds("--replan-lost-s", s))
                    .transpose()?,
            };
            let counts = nodes::planner::run(&mut lcm, &scenario, timing, (*intent, *wrench), idle)
                .context("planner node")?;
            serde_json::to_string(&counts)?
        }
        Node::Sim {
            mjcf,
            watchdog_s,
            await_planner,
            noise,
            ..
        } => {
            let watchdog = seconds("--watchdog-s", *watchdog_s)?;
            let world = dcm_hil::scene::robot_world(&scenario, mjcf)?;
            let steps = scenario.sim.steps_per_control();
            let clock = match scenario.sim.pacing {
                dcm_scenario::Pacing::Lockstep => nodes::sim::Clock::Lockstep,
                dcm_scenario::Pacing::Realtime => {
                    nodes::sim::Clock::Realtime(scenario.sim.realtime_factor)
                }
            };
            let counts = nodes::sim::run(
                &mut lcm,
                world,
                (steps, clock),
                scenario.sim.sensor_noise(*noise),
                *await_planner,
                (watchdog, idle),
            )
            .context("sim node")?;
            serde_json::to_string(&counts)?
        }
    };
    println!("{counts}");
    Ok(true)
}

/// `hil render`: the keyframes of the run logged in `log`, listed as they are written, and its
/// video when one is asked for (then keyframes only when `--frames` is given).
fn render(
    log: &Path,
    scenario: &Path,
    (frames, video): (Option<usize>, Option<&Path>),
    out: Option<&Path>,
    mjcf: &Path,
    size: (u32, u32),
) -> anyhow::Result<bool> {
    let scenario = dcm_scenario::Scenario::from_file(scenario)?;
    if let Some(path) = video {
        render_video(log, &scenario, mjcf, size, path)?;
    }
    let Some(frames) = frames.or(video.is_none().then_some(4)) else {
        return Ok(true);
    };
    let out = out.map_or_else(
        || {
            let stem = log.file_stem().unwrap_or_default().to_string_lossy();
            log.with_file_name(format!("{stem}-keyframes"))
        },
        Path::to_owned,
    );
    let written = dcm_hil::keyframes::render_keyframes(log, &scenario, mjcf, frames, size, &out)?;
    for frame in written {
        println!("{:8.2} s  {}", frame.t, frame.png.display());
    }
    Ok(true)
}

/// The video of the run logged in `log` into `path`, its progress on a terminal.
fn render_video(
    log: &Path,
    scenario: &dcm_scenario::Scenario,
    mjcf: &Path,
    size: (u32, u32),
    path: &Path,
) -> anyhow::Result<()> {
    use std::io::IsTerminal;
    let terminal = std::io::stderr().is_terminal();
    let mut shown = std::time::Instant::now();
    let video = dcm_hil::video::render_video(log, scenario, mjcf, size, path, |k, n| {
        if terminal && (shown.elapsed().as_secs_f64() > 0.5 || k == n) {
            shown = std::time::Instant::now();
            eprint!("\rvideo: frame {k} of {n}   ");
        }
    })
    .with_context(|| format!("rendering the video of {}", log.display()))?;
    if terminal {
        eprintln!();
    }
    println!(
        "video {}: {} frames at {} fps, {:.2} s of simulated time ({:.1} s to render)",
        video.path.display(),
        video.frames,
        dcm_hil::video::FPS,
        video.span_s,
        video.wall_s
    );
    Ok(())
}

/// The hardware-in-the-loop run; `Ok(false)` when it ran but did not reach the goal without a
/// drop. A bad scenario is an error before any process starts.
fn run(path: &Path, args: &Args) -> anyhow::Result<bool> {
    use std::io::IsTerminal;
    let scenario = dcm_scenario::Scenario::from_file(path)?;
    let interrupted = interrupt_flag()?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("target/hil").join(&scenario.name));
    // Keyframes and the video are rendered from the run's log: one is kept when none was
    // asked for.
    let pictures = args.frames.is_some() || args.video.is_some();
    let log = match &args.log {
        None if pictures => Some(out_dir.join("run.lcm")),
        log => log.clone(),
    };
    let options = dcm_hil::orchestrator::RunOptions {
        scenario_path: path.to_owned(),
        out_dir,
        lcm_url: args.lcm_url.clone(),
        latency: args.latency,
        intent: args.intent,
        wrench: args.wrench,
        noise: args.noise,
        grasp_s: args.grasp_s,
        mjcf: args.mjcf.clone(),
        exe: std::env::current_exe().context("finding the hil executable")?,
        progress: std::io::stderr().is_terminal(),
        log,
        nodes: args.nodes.clone(),
    };
    if let Some(log) = &options.log {
        refuse_directory(log)?;
    }
    if !options.starts(dcm_hil::orchestrator::NodeName::Sim) {
        if pictures {
            anyhow::bail!(
                "--frames and --video render on the simulator's side: add sim to --nodes"
            );
        }
        return split_run(&scenario, &options, interrupted)
            .with_context(|| format!("running {} without the simulator", path.display()));
    }
    let report = dcm_hil::orchestrator::run(&scenario, &options, interrupted)
        .with_context(|| format!("running {}", path.display()))?;
    println!(
        "{}: {} after {:.2} s simulated ({:.2} s wall, {:.1}x real time); final pose x {:.3} m, \
         z {:.3} m, phi {:.1} deg (goal {:.1} deg); {} regrasp(s), {} replan(s), {} fault(s); \
         report in {}",
        report.scenario,
        report.ended,
        report.sim_time_s,
        report.wall_time_s,
        report.realtime_factor,
        report.final_pose[0],
        report.final_pose[1],
        report.final_pose[2],
        report.goal_pose[2],
        report.regrasps,
        report.replans.len(),
        report.faults.len(),
        options.out_dir.join("report.json").display()
    );
    if let (Some(path), Some(logged)) = (&options.log, &report.logged) {
        println!(
            "log {}: {} messages on {} channels",
            path.display(),
            logged.values().sum::<u64>(),
            logged.len()
        );
    }
    if let (Some(frames), Some(log)) = (args.frames, &options.log) {
        let out = options.out_dir.join("keyframes");
        let written = dcm_hil::keyframes::render_keyframes(
            log,
            &scenario,
            &options.mjcf,
            frames,
            KEYFRAME_SIZE,
            &out,
        )
        .context("rendering the run's keyframes")?;
        println!("{} keyframe(s) in {}", written.len(), out.display());
    }
    if let (Some(path), Some(log)) = (&args.video, &options.log) {
        render_video(log, &scenario, &options.mjcf, KEYFRAME_SIZE, path)?;
    }
    Ok(report.reached && !report.dropped)
}

/// The side of a split run without the simulator: its processes until the other side stops
/// the run; `Ok(true)` only when it stopped at the goal.
fn split_run(
    scenario: &dcm_scenario::Scenario,
    options: &dcm_hil::orchestrator::RunOptions,
    interrupted: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> anyhow::Result<bool> {
    let outcome = dcm_hil::split_run::run(scenario, options, interrupted)?;
    let ran: Vec<&str> = options.nodes.iter().map(|n| n.as_str()).collect();
    let ended = match (&outcome.stop_reason, outcome.interrupted) {
        (_, true) => "interrupted here".to_owned(),
        (Some(reason), false) => format!("stopped by the simulator's side: {reason}"),
        (None, false) => "ended with no stop from the simulator's side".to_owned(),
    };
    println!(
        "{}: {} {ended}; nodes in {}",
        scenario.name,
        ran.join(", "),
        options.out_dir.join("nodes.json").display()
    );
    Ok(outcome.reached())
}

/// The size of the keyframes `hil SCENARIO --frames N` renders (`hil render`'s default).
const KEYFRAME_SIZE: (u32, u32) = (640, 480);

/// Opens `url`, or the provider of `LCM_DEFAULT_URL` (liblcm's default when unset).
fn open_lcm(url: Option<&str>) -> anyhow::Result<dcm_msgs::Transport> {
    Ok(match url {
        Some(url) => dcm_msgs::Transport::open(url)?,
        None => dcm_msgs::Transport::open_default()?,
    })
}

/// A flag set by Ctrl-C (SIGINT) and SIGTERM.
fn interrupt_flag() -> anyhow::Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    let interrupted = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = std::sync::Arc::clone(&interrupted);
    ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::SeqCst))
        .context("installing the Ctrl-C handler")?;
    Ok(interrupted)
}

/// Plays the log `file` onto LCM and prints what it played per channel; an error when the log
/// is corrupt or cannot be read (after playing what came before), not when it is only cut.
fn replay(
    file: &Path,
    speed: f64,
    channels: Option<&str>,
    url: Option<&str>,
) -> anyhow::Result<bool> {
    use dcm_hil::lcm_log::{LogError, LogReader};
    let options = dcm_hil::replay::ReplayOptions::new(speed, channels)?;
    let log = LogReader::open(file).with_context(|| format!("opening {}", file.display()))?;
    let lcm = open_lcm(url)?;
    let interrupted = interrupt_flag()?;
    let summary = dcm_hil::replay::replay(log, &lcm, &options, &interrupted)?;
    println!(
        "{} {}: {} messages on {} channels onto {} in {:.2} s ({:.2} s recorded, speed {speed}); \
         {} left out by the channel filter",
        if summary.interrupted {
            "interrupted replaying"
        } else {
            "replayed"
        },
        file.display(),
        summary.total(),
        summary.played.len(),
        lcm.url(),
        summary.wall_s,
        summary.span_s,
        summary.skipped,
    );
    let width = summary.played.keys().map(String::len).max().unwrap_or(0);
    for (channel, n) in &summary.played {
        println!("  {channel:<width$}  {n}");
    }
    if summary.skipped_bytes > 0 {
        eprintln!(
            "warning: {} bytes of {} were no event and were skipped",
            summary.skipped_bytes,
            file.display()
        );
    }
    match summary.ended_early {
        None => Ok(true),
        Some(cut @ LogError::Truncated { .. }) => {
            eprintln!("warning: {}: {cut}", file.display());
            Ok(true)
        }
        Some(e) => Err(anyhow::Error::new(e).context(format!("reading {}", file.display()))),
    }
}

/// At most this many differing segments are printed.
const PRINTED_SEGMENTS: usize = 20;

/// Replans the log `file` with the run's scenario and planner timing and prints how its plans
/// compare with the recorded ones; `Ok(false)` when they differ.
fn replan_log(file: &Path, scenario: Option<&Path>, timing: &ReplanTiming) -> anyhow::Result<bool> {
    use dcm_hil::replan_log::{TOLERANCE, compare, read_log, replan};
    let sources = (timing.intent, timing.wrench);
    let scenario_path = scenario.context("--replan needs --scenario: the log does not carry it")?;
    let latency = timing
        .latency
        .context("--replan needs the run's --latency (fixed:MS or zero)")?;
    let timing = dcm_hil::nodes::planner::Timing {
        horizon: seconds("--horizon-s", timing.horizon_s)?,
        latency,
        grasp: seconds("--grasp-s", timing.grasp_s)?,
        deviation: (timing.replan_off_m, timing.replan_off_deg.to_radians()),
        lost_contact: timing
            .replan_lost_s
            .map(|s| seconds("--replan-lost-s", s))
            .transpose()?,
    };
    let scenario = dcm_scenario::Scenario::from_file(scenario_path)?;
    let recorded = read_log(file)?;
    if let Some(cut) = &recorded.cut {
        eprintln!(
            "warning: {}: {cut}; replanning what came before",
            file.display()
        );
    }
    for (channel, n) in &recorded.undecodable {
        eprintln!(
            "warning: {}: {n} message(s) on {channel} do not decode and were skipped",
            file.display()
        );
    }
    if !recorded.acknowledged {
        eprintln!(
            "warning: {} has no PLANNER_STATUS: its planner did not decide on every state (a \
             measured latency?), so its plans are not expected to replan the same",
            file.display()
        );
    }
    let begun = std::time::Instant::now();
    let replanned = replan(&scenario, timing, sources, &recorded)
        .with_context(|| format!("replanning {}", file.display()))?;
    let comparison = compare(&recorded.plans, &replanned.plans, &TOLERANCE);
    let states = recorded
        .inputs
        .iter()
        .filter(|i| matches!(i, dcm_hil::sensed_intent::PlannerInput::State(_)))
        .count();
    println!(
        "replanned {} on {states} object states in {:.2} s: {} recorded and {} replanned \
         segments, {} in both; largest differences {:.1e} s, {:.1e} (m, rad), {:.1e} N",
        file.display(),
        begun.elapsed().as_secs_f64(),
        recorded.plans.len(),
        replanned.plans.len(),
        comparison.matched,
        comparison.largest[0],
        comparison.largest[1],
        comparison.largest[2],
    );
    for difference in comparison.differences.iter().take(PRINTED_SEGMENTS) {
        println!("  {difference}");
    }
    if comparison.differences.len() > PRINTED_SEGMENTS {
        println!(
            "  ... and {} more segments",
            comparison.differences.len() - PRINTED_SEGMENTS
        );
    }
    if comparison.same() {
        println!(
            "the same plans (within {:.0e} s, {:.0e} m or rad, {:.0e} N)",
            TOLERANCE.time_s, TOLERANCE.pose, TOLERANCE.force_n
        );
    } else {
        println!(
            "{} segment(s) differ (beyond {:.0e} s, {:.0e} m or rad, {:.0e} N)",
            comparison.differences.len(),
            TOLERANCE.time_s,
            TOLERANCE.pose,
            TOLERANCE.force_n
        );
    }
    Ok(comparison.same())
}

/// Watches the LCM network at `url` (see `dcm_hil::watch`): one table after `seconds` (2 by
/// default) with `once`; else a screen on a terminal, plain lines every second otherwise.
fn spy(url: Option<&str>, once: bool, seconds_flag: Option<f64>) -> anyhow::Result<bool> {
    use dcm_hil::watch::Mode;
    use std::io::IsTerminal;
    let limit = match (seconds_flag, once) {
        (Some(s), _) => Some(seconds("--seconds", s)?),
        (None, true) => Some(std::time::Duration::from_secs(2)),
        (None, false) => None,
    };
    let mode = if once {
        Mode::Once
    } else if std::io::stdout().is_terminal() && std::io::stdin().is_terminal() {
        Mode::Screen
    } else {
        Mode::Lines
    };
    let mut lcm = open_lcm(url)?;
    let interrupted = interrupt_flag()?;
    // Once, the rates cover the whole time listened.
    let window = match (mode, limit) {
        (Mode::Once, Some(limit)) => limit.max(std::time::Duration::from_secs(1)),
        _ => std::time::Duration::from_secs(2),
    };
    let spy = dcm_hil::spy::Spy::subscribe(&mut lcm, window)?;
    if mode != Mode::Screen {
        match limit {
            Some(limit) => eprintln!("listening on {} for {limit:?}", lcm.url()),
            None => eprintln!("listening on {} until Ctrl-C", lcm.url()),
        }
    }
    dcm_hil::watch::watch(&mut lcm, &spy, mode, limit, &interrupted)?;
    Ok(true)
}

/// Runs the smoke scene; `Ok(false)` when it ran but its physics check failed.
fn smoke(path: &Path) -> anyhow::Result<bool> {
    let scenario = dcm_scenario::Scenario::from_file(path)?;
    let report = dcm_hil::smoke::run(&scenario)
        .with_context(|| format!("smoke run of {}", path.display()))?;
    println!("{report}");
    Ok(report.object_at_rest())
}

/// Plans the scenario, prints the summary and writes the requested files; `Ok(false)` when a
/// segment fell back or failed the verifier, or the plan does not reach the goal.
fn plan(path: &Path, json: Option<&Path>, plot: Option<&Path>) -> anyhow::Result<bool> {
    // Refuse unusable output paths before spending time on planning.
    for out in json.iter().chain(plot.iter()) {
        refuse_directory(out)?;
    }
    let scenario = dcm_scenario::Scenario::from_file(path)?;
    let run = run_plan(&scenario).with_context(|| format!("planning {}", path.display()))?;
    print!("{}", summary(&scenario.name, &run));
    if let Some(out) = json {
        let text = serde_json::to_string_pretty(&run).context("encoding the plan as JSON")?;
        write_file(out, &text)?;
    }
    if let Some(out) = plot {
        let svg = fig16_svg(&run).context("drawing the plot")?;
        write_file(out, &svg)?;
    }
    Ok(run.success)
}

fn refuse_directory(path: &Path) -> anyhow::Result<()> {
    if path.is_dir() {
        anyhow::bail!("{} is a directory, not a file to write", path.display());
    }
    Ok(())
}

fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    refuse_directory(path)?;
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// The printed report of a planned scenario.
fn summary(name: &str, run: &PlanRun) -> String {
    let first = run.paths.first();
    let mut lines = vec![
        format!("scenario        {name}"),
        format!(
            "outer level     {} steps, cost {:.3} m; {} search(es), {} nodes explored; first search {:.3} s",
            first.map_or(0, |p| p.steps.len()),
            first.map_or(f64::NAN, |p| p.cost),
            run.searches,
            run.explored_nodes,
            run.search_s
        ),
        format!(
            "start contacts  left {}, right {}",
            run.start_contacts[0], run.start_contacts[1]
        ),
        format!("regrasps        {}", run.regrasps.len()),
    ];
    for r in &run.regrasps {
        lines.push(format!(
            "  {:<5} at {:>6.1} deg, in contact again at {:.2} s (segment {}): contacts {}/{} -> {}/{}",
            r.hand,
            r.phi.to_degrees(),
            r.t,
            r.segment,
            r.from[0],
            r.from[1],
            r.to[0],
            r.to[1]
        ));
    }
    lines.push(format!("segments        {}", run.segments.len()));
    lines.push(format!(
        "  {:>2}  {:<11} {:<5} {:<9} {:>5} {:>9} {:>8}  {}",
        "#", "kind", "hand", "status", "iters", "solve ms", "step ms", "t [s]"
    ));
    for s in &run.segments {
        let status = match (s.converged, s.verified) {
            (true, true) => "converged",
            (true, false) => "unverified",
            (false, _) => "FALLBACK",
        };
        let hand = if s.kind == "Cnt&Cnt" { "-" } else { s.hand };
        let mut line = format!(
            "  {:>2}  {:<11} {:<5} {:<9} {:>5} {:>9.1} {:>8.1}  {:.2}-{:.2}",
            s.index,
            s.kind,
            hand,
            status,
            s.iterations,
            s.solve_s * 1e3,
            s.elapsed_s * 1e3,
            s.start_s,
            s.end_s
        );
        if let Some(reason) = &s.fallback_reason {
            line.push_str(&format!("  ({reason})"));
        }
        lines.push(line);
    }
    let end = run.plan.knots.last().map_or(f64::NAN, |k| k.pose.phi);
    lines.push(format!(
        "timings         first segment {:.3} s, full path {:.3} s (inner level {:.3} s); primitives built in {:.3} s at start-up",
        run.first_segment_s, run.full_path_s, run.inner_s, run.build_s
    ));
    lines.push(format!(
        "plan            {:.2} s long, ends at {:.1} deg for the goal {:.1} deg ({})",
        run.plan.duration(),
        end.to_degrees(),
        run.goal.phi.to_degrees(),
        if run.reaches_goal {
            "reached"
        } else {
            "NOT reached"
        }
    ));
    let failed = run.failed_segments();
    let result = match (failed, run.reaches_goal) {
        (0, true) => "every segment converged and verified".to_owned(),
        (0, false) => "every segment converged and verified, but the plan misses the goal".into(),
        (n, _) => format!("{n} segment(s) fell back or failed verification"),
    };
    lines.push(format!("result          {result}"));
    lines.join("\n") + "\n"
}

//! `hil SCENARIO.toml`: run a scenario. Today this is the foundation's smoke run (see
//! `dcm_hil::smoke`); it exits non-zero when the physics check fails.
//!
//! `hil plan SCENARIO.toml [--json FILE] [--plot FILE.svg]`: plan the scenario with the bilevel
//! planner and print regrasps, segments, explored nodes and timings (see `dcm_hil::planning`);
//! exits non-zero when a segment fell back or failed the verifier, or the plan misses the goal.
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
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one process of the hardware-in-the-loop system (what the run launches).
    #[command(subcommand)]
    Node(Node),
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
        #[arg(long, default_value_t = 2.0)]
        horizon_s: f64,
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
    },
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
        (None, Some(scenario)) => smoke(scenario),
        (None, None) => Err(anyhow::anyhow!("no scenario file given")),
    };
    match outcome {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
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
        Node::Planner { horizon_s, .. } => {
            let horizon = seconds("--horizon-s", *horizon_s)?;
            let counts =
                nodes::planner::run(&mut lcm, &scenario, horizon, idle).context("planner node")?;
            serde_json::to_string(&counts)?
        }
        Node::Sim {
            mjcf, watchdog_s, ..
        } => {
            let watchdog = seconds("--watchdog-s", *watchdog_s)?;
            let world = dcm_hil::scene::robot_world(&scenario, mjcf)?;
            let steps = scenario.sim.steps_per_control();
            let counts =
                nodes::sim::run(&mut lcm, world, steps, watchdog, idle).context("sim node")?;
            serde_json::to_string(&counts)?
        }
    };
    println!("{counts}");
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

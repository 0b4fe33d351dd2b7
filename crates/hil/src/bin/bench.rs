//! Benchmarks of the planner's levels, each a subcommand: `bench holm [--suite default|authors]
//! [--json]` prints the HOLM table (Table I; `authors`: the authors' six published examples,
//! see `dcm_holm::benchmark::authors`), `bench ik [--json]` the whole-body IK figures,
//! `bench bilevel [--json]` the bilevel table (Table II, see `dcm_hil::table2`),
//! `bench replan [--json]` the replanning times after a goal change (see
//! `dcm_hil::replan_bench`), `bench sim [--json]` one MuJoCo step of the robot scene in contact
//! (see `dcm_sim::bench`), `bench hil [--json]` the real-time factor and tick round trip of the
//! run through all processes (see `dcm_hil::orchestrator`), and with `--sweep N [--seed S]` the
//! success rate of N runs per scenario over drawn objects and humans (see `dcm_hil::sweep`).
//! Run with `--release`.

use clap::{Parser, Subcommand, ValueEnum};
use dcm_holm::benchmark::{Row, authors, benchmark_primitive, measure};
use dcm_holm::{PrimitiveKind, Settings};

#[derive(Parser)]
#[command(about = "Benchmarks of the DcM planner")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// HOLM primitives: 15 tasks per type, exact and limited-memory Hessians.
    Holm {
        /// The tasks: `default`, 15 per type over three objects; `authors`, the authors'
        /// six published examples, each solved 15 times from their seed.
        #[arg(long, value_enum, default_value_t = Suite::Default)]
        suite: Suite,
        /// Print a JSON array instead of a table.
        #[arg(long)]
        json: bool,
        /// Print why failed runs failed (to stderr).
        #[arg(long)]
        verbose: bool,
        /// Skip the limited-memory runs.
        #[arg(long)]
        exact_only: bool,
    },
    /// Whole-body IK: one warm-started solve, a 30 s plan at 200 Hz, the worst task error.
    Ik {
        /// Print the JSON object (the table form prints the same keys, one a line).
        #[arg(long)]
        json: bool,
    },
    /// Bilevel planner (Table II): box tasks grouped by |delta phi|, partner model on.
    Bilevel {
        /// Print a JSON array instead of a table.
        #[arg(long)]
        json: bool,
        /// Tasks per group (at least 10 for the table).
        #[arg(long, default_value_t = 10)]
        tasks: usize,
        /// Print every task's outcome (to stderr).
        #[arg(long)]
        verbose: bool,
        /// Use the scenarios' partner, who leads the rotation (K_phi = 15 toward the goal),
        /// instead of the default follower in rotation who carries half the weight.
        #[arg(long)]
        leader: bool,
        /// The outer level's orientation grid (deg); the paper's is 30.
        #[arg(long, default_value_t = dcm_hil::table2::DEFAULT_STEP_DEG)]
        step_deg: i32,
    },
    /// One MuJoCo step of the full robot scene with the palms pressing on the box.
    Sim {
        /// Print the JSON object (the table form prints the same keys, one a line).
        #[arg(long)]
        json: bool,
        /// The scene (the robot and the box).
        #[arg(long, default_value = "mjcf/scene.xml")]
        scene: std::path::PathBuf,
        /// Steps timed.
        #[arg(long, default_value_t = 5000)]
        steps: usize,
    },
    /// The hardware-in-the-loop run of box_90deg through all processes in lockstep (the `hil`
    /// binary beside this one): real-time factor and one tick's round trip; then a run of
    /// box_goal_change for the latency from the partner's change of intent to the first command
    /// that follows the new plan. With `--sweep N` instead: N runs of each sweep scenario, each
    /// with the object's mass and friction and the human's gains drawn within +-20%.
    Hil {
        /// Print the JSON object (the table form prints the same keys, one a line).
        #[arg(long)]
        json: bool,
        /// The scenario run for the real-time factor and the tick.
        #[arg(long, default_value = "scenarios/box_90deg.toml")]
        scenario: std::path::PathBuf,
        /// The scenario run for the replanning latency (its first change of intent).
        #[arg(long, default_value = "scenarios/box_goal_change.toml")]
        latency_scenario: std::path::PathBuf,
        /// Instead of the two runs: this many runs of each sweep scenario (lockstep, latency
        /// fixed:50), each with the object's mass and friction and the simulated human's
        /// stiffness and damping drawn uniformly within +-20% of the scenario's; the success
        /// rate and the causes of the failures per scenario. Output under target/hil/sweep/.
        #[arg(long, value_name = "N")]
        sweep: Option<u32>,
        /// The seed of the sweep's draws.
        #[arg(long, default_value_t = dcm_hil::sweep::SEED)]
        seed: u64,
        /// The scenarios of the sweep (repeat the flag for several).
        #[arg(long, default_values_t = dcm_hil::sweep::SCENARIOS.map(String::from))]
        sweep_scenario: Vec<String>,
    },
    /// Replanning after a goal change: box 150 -> -55 deg, cylinder 90 -> 180 deg.
    Replan {
        /// Print a JSON array instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// The partner's intent estimated online (`dcm_intent::benchmark`): one update's time, the
    /// delay to flag a goal change and the goal's error a second later, over randomized changes.
    Estimator {
        /// Print the JSON object (the table form prints the same keys, one a line).
        #[arg(long)]
        json: bool,
        /// Randomized goal changes.
        #[arg(long, default_value_t = 50)]
        trials: usize,
        /// The seed of their draws.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
}

/// The task sets of `bench holm`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Suite {
    /// 15 tasks per type over three objects (`dcm_holm::benchmark::task`).
    Default,
    /// The authors' six examples (`dcm_holm::benchmark::authors`).
    Authors,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let command = Cli::parse().command;
    if !matches!(
        command,
        Command::Ik { .. } | Command::Sim { .. } | Command::Hil { .. } | Command::Estimator { .. }
    ) {
        report_kkt_solver();
    }
    match command {
        Command::Holm {
            suite,
            json,
            verbose,
            exact_only,
        } => holm(suite, json, verbose, exact_only),
        Command::Ik { json } => ik(json),
        Command::Bilevel {
            json,
            tasks,
            verbose,
            leader,
            step_deg,
        } => bilevel(json, tasks, verbose, leader, step_deg),
        Command::Sim { json, scene, steps } => sim(json, &scene, steps),
        Command::Replan { json } => replan(json),
        Command::Estimator { json, trials, seed } => {
            print_report(json, &dcm_intent::benchmark::run(trials, seed))
        }
        Command::Hil {
            json,
            sweep: Some(runs),
            seed,
            sweep_scenario,
            ..
        } => sweep(json, runs, seed, &sweep_scenario),
        Command::Hil {
            json,
            scenario,
            latency_scenario,
            sweep: None,
            ..
        } => hil(json, &scenario, &latency_scenario),
    }
}

/// What `bench hil` reports of one run.
#[derive(serde::Serialize)]
struct HilBench {
    scenario: String,
    ended: String,
    sim_time_s: f64,
    wall_time_s: f64,
    realtime_factor: f64,
    tick_us_median: Option<f64>,
    ticks: u64,
    /// The latency scenario and how its run ended.
    latency_scenario: String,
    latency_ended: String,
    /// Wall time from the first state after the partner's first change of intent to the first
    /// command that follows the plan made for it (s).
    replan_latency_to_first_command_s: Option<f64>,
}

/// The `hil` binary beside this one, which the orchestrator starts the processes from.
fn hil_exe() -> Result<std::path::PathBuf, Box<dyn std::error::Error>> {
    let exe = std::env::current_exe()?.with_file_name("hil");
    if !exe.exists() {
        return Err(format!(
            "{} is not built (cargo build --release --bins)",
            exe.display()
        )
        .into());
    }
    Ok(exe)
}

/// What `bench hil --sweep` reports.
#[derive(serde::Serialize)]
struct SweepBench {
    /// Runs per scenario, the seed of the draws, their relative spread and the runs' latency.
    sweep: u32,
    seed: u64,
    spread: f64,
    latency: String,
    scenarios: Vec<dcm_hil::sweep::ScenarioSweep>,
    /// Wall time of the whole sweep (s).
    wall_time_s: f64,
}

fn sweep(
    json: bool,
    runs: u32,
    seed: u64,
    paths: &[String],
) -> Result<(), Box<dyn std::error::Error>> {
    use dcm_hil::sweep::{
        Draw, LATENCY_MS, RunOutcome, SPREAD, ScenarioSweep, drawn_text, run_dir,
    };
    let exe = hil_exe()?;
    let latency =
        dcm_hil::nodes::planner::Latency::Fixed(std::time::Duration::from_millis(LATENCY_MS));
    let root = std::path::Path::new("target/hil/sweep");
    let begun = std::time::Instant::now();
    let mut scenarios = Vec::new();
    for (index, path) in paths.iter().enumerate() {
        let path = std::path::Path::new(path);
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("reading {}: {e}", path.display()))?;
        let nominal = dcm_scenario::Scenario::from_str(&text, &path.display().to_string())?;
        let mut outcomes = Vec::new();
        for run in 0..runs {
            let draw = Draw::new(&nominal, seed, u32::try_from(index)?, run);
            let out_dir = run_dir(root, &nominal.name, run);
            std::fs::create_dir_all(&out_dir)
                .map_err(|e| format!("creating {}: {e}", out_dir.display()))?;
            let file = out_dir.join("scenario.toml");
            std::fs::write(
                &file,
                drawn_text(&text, &path.display().to_string(), &nominal.name, &draw)?,
            )
            .map_err(|e| format!("writing {}: {e}", file.display()))?;
            let scenario = dcm_scenario::Scenario::from_file(&file)?;
            let report = through_processes(&scenario, file, out_dir.clone(), latency, &exe)
                .map_err(|e| chain(&e));
            let outcome =
                RunOutcome::new(run, &out_dir, draw, report.as_ref().map_err(Clone::clone));
            eprintln!(
                "{} run {run}: {} ({}) after {:.1} s simulated",
                nominal.name, outcome.end_cause, outcome.ended, outcome.sim_time_s
            );
            outcomes.push(outcome);
        }
        scenarios.push(ScenarioSweep::new(&nominal.name, path, outcomes));
    }
    let report = SweepBench {
        sweep: runs,
        seed,
        spread: SPREAD,
        latency: latency.to_string(),
        scenarios,
        wall_time_s: begun.elapsed().as_secs_f64(),
    };
    if json {
        println!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    for s in &report.scenarios {
        let causes: Vec<String> = s
            .failure_causes
            .iter()
            .map(|(cause, n)| format!("{cause} {n}"))
            .collect();
        println!(
            "{:<24} {}/{} reached without a drop ({:.0}%); failures: {}",
            s.scenario,
            s.successes,
            s.runs,
            100.0 * s.success_rate,
            if causes.is_empty() {
                "none".to_owned()
            } else {
                causes.join(", ")
            }
        );
        for o in &s.outcomes {
            println!(
                "  run {:>3}: mass {:5.2} kg, mu {:.3}, K [{:.0}, {:.0}, {:.2}], D [{:.1}, {:.1}, \
                 {:.2}]: {} at {:.1} s",
                o.run,
                o.draw.mass_kg,
                o.draw.friction,
                o.draw.human_stiffness[0],
                o.draw.human_stiffness[1],
                o.draw.human_stiffness[2],
                o.draw.human_damping[0],
                o.draw.human_damping[1],
                o.draw.human_damping[2],
                o.ended,
                o.sim_time_s
            );
        }
    }
    println!("({:.1} s)", report.wall_time_s);
    Ok(())
}

/// An error and its sources, on one line.
fn chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(e) = source {
        text += &format!(": {e}");
        source = e.source();
    }
    text
}

/// One run of `scenario` (loaded from `scenario_path`) through all processes as the benchmarks
/// make it: into `out_dir`, with the default grasp and MuJoCo files, no progress line, no log.
fn through_processes(
    scenario: &dcm_scenario::Scenario,
    scenario_path: std::path::PathBuf,
    out_dir: std::path::PathBuf,
    latency: dcm_hil::nodes::planner::Latency,
    exe: &std::path::Path,
) -> Result<dcm_hil::monitor::Report, dcm_hil::orchestrator::RunError> {
    let options = dcm_hil::orchestrator::RunOptions {
        scenario_path,
        out_dir,
        lcm_url: None,
        latency,
        intent: dcm_hil::nodes::planner::IntentSource::Oracle,
        wrench: dcm_hil::nodes::planner::WrenchSource::Wrists,
        noise: false,
        grasp_s: dcm_hil::nodes::planner::GRASP_S,
        mjcf: "mjcf".into(),
        exe: exe.to_owned(),
        progress: false,
        log: None,
        nodes: dcm_hil::orchestrator::NodeName::ALL.to_vec(),
    };
    let interrupted = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    dcm_hil::orchestrator::run(scenario, &options, interrupted)
}

fn hil(
    json: bool,
    path: &std::path::Path,
    latency_path: &std::path::Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let exe = hil_exe()?;
    let run = |path: &std::path::Path| -> Result<_, Box<dyn std::error::Error>> {
        let scenario = dcm_scenario::Scenario::from_file(path)?;
        let out_dir = std::path::Path::new("target/hil/bench").join(&scenario.name);
        let latency = dcm_hil::nodes::planner::Latency::Measured;
        Ok(through_processes(
            &scenario,
            path.to_owned(),
            out_dir,
            latency,
            &exe,
        )?)
    };
    let report = run(path)?;
    let changed = run(latency_path)?;
    let ticks = report.messages.get("OBJECT_STATE").copied().unwrap_or(0);
    print_report(
        json,
        &HilBench {
            scenario: report.scenario,
            ended: report.ended,
            sim_time_s: report.sim_time_s,
            wall_time_s: report.wall_time_s,
            realtime_factor: report.realtime_factor,
            tick_us_median: report.tick_us_median,
            ticks,
            latency_scenario: changed.scenario,
            latency_ended: changed.ended,
            replan_latency_to_first_command_s: changed
                .intent_changes
                .first()
                .and_then(|c| c.latency_to_first_command_s),
        },
    )
}

/// World x of the box's face toward the robot in `mjcf/scene.xml` (m): centre 1.36 m, half
/// length 0.48 m.
const BOX_NEAR_FACE_X: f64 = 0.88;

fn sim(
    json: bool,
    scene: &std::path::Path,
    steps: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let world = dcm_sim::World::from_file(scene)?;
    let report = dcm_sim::bench::contact_step_benchmark(world, BOX_NEAR_FACE_X, steps)?;
    if report.hand_object_contacts == 0 {
        return Err(format!("{}: the palms did not reach the box", scene.display()).into());
    }
    print_report(json, &report)
}

/// Prints `report` as one JSON object, or its keys one a line.
fn print_report(
    json: bool,
    report: &impl serde::Serialize,
) -> Result<(), Box<dyn std::error::Error>> {
    if json {
        println!("{}", serde_json::to_string(report)?);
        return Ok(());
    }
    let value = serde_json::to_value(report)?;
    if let Some(fields) = value.as_object() {
        for (key, v) in fields {
            println!("{key:<22} {v}");
        }
    }
    Ok(())
}

/// Which solver factorizes IPOPT's KKT systems, on stderr so that `--json` output stays one
/// document: without dcm-kkt every solve falls back to MUMPS, several times slower here.
fn report_kkt_solver() {
    eprintln!("KKT systems: {}", dcm_nlp::kkt_solver_description());
}

fn replan(json: bool) -> Result<(), Box<dyn std::error::Error>> {
    use dcm_hil::replan_bench::{CASES, CaseReport};
    let reports: Vec<CaseReport> = CASES.iter().map(CaseReport::run).collect();
    if json {
        println!("{}", serde_json::to_string_pretty(&reports)?);
        return Ok(());
    }
    println!(
        "{:<34} {:>9} {:>9} {:>9} {:>7} {:>7} {:>9} {:>10}",
        "case", "takeover", "first s", "full s", "before", "after", "converged", "new goal"
    );
    for report in &reports {
        let Some(o) = &report.outcome else {
            let reason = report.reason.as_deref().unwrap_or_default();
            println!("{:<34} not planned: {reason}", report.case);
            continue;
        };
        println!(
            "{:<34} {:>9.2} {:>9.3} {:>9.3} {:>7} {:>7} {:>9} {:>10}",
            report.case,
            o.takeover_s,
            o.first_segment_s,
            o.full_s,
            o.segments_before,
            o.segments_after,
            o.all_converged,
            if o.reaches_new_goal {
                "reached"
            } else {
                "MISSED"
            }
        );
    }
    Ok(())
}

fn bilevel(
    json: bool,
    per_group: usize,
    verbose: bool,
    leader: bool,
    step_deg: i32,
) -> Result<(), Box<dyn std::error::Error>> {
    use dcm_hil::table2::{BenchPartner, SEED, rows, run_task, tasks};
    let partner = if leader {
        BenchPartner::Scenario
    } else {
        BenchPartner::Follower
    };
    let begun = std::time::Instant::now();
    let tasks = tasks(per_group, SEED, partner, step_deg)?;
    // The planner builds its primitives once, at start-up; every task only sets values.
    let mut library = match tasks.first() {
        Some(task) => dcm_hil::planning::prepare_library(&task.inputs)?,
        None => dcm_planner::PrimitiveLibrary::new(),
    };
    let mut outcomes = Vec::new();
    for task in tasks {
        let outcome = run_task(&task, &mut library);
        if verbose {
            eprintln!("{}", serde_json::to_string(&outcome)?);
        }
        outcomes.push(outcome);
    }
    let rows = rows(&outcomes);
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    println!(
        "Table II (box, {partner:?} partner, {step_deg} deg grid; counts: means, times: medians \
         over the tasks that planned)"
    );
    println!(
        "{:<5} {:>5} {:>8} {:>8} {:>8} {:>8} {:>10} {:>10} {:>10} {:>10}",
        "group",
        "tasks",
        "success",
        "contacts",
        "segments",
        "graph",
        "first [s]",
        "per seg[s]",
        "HOLM [s]",
        "whole [s]"
    );
    for r in &rows {
        println!(
            "{:<5} {:>5} {:>7.0}% {:>8.1} {:>8.1} {:>8.0} {:>10.3} {:>10.3} {:>10.3} {:>10.3}",
            r.group,
            r.tasks,
            100.0 * r.success_rate,
            r.contact_changes,
            r.segments,
            r.graph_size,
            r.first_segment_s,
            r.per_segment_s,
            r.full_path_s,
            r.full_path_baseline_s
        );
    }
    println!("({:.1} s)", begun.elapsed().as_secs_f64());
    Ok(())
}

fn ik(json: bool) -> Result<(), Box<dyn std::error::Error>> {
    print_report(json, &dcm_robot::bench::ik_benchmark()?)
}

fn holm(
    suite: Suite,
    json: bool,
    verbose: bool,
    exact_only: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut rows = Vec::new();
    // The authors' own IPOPT iterations per row, for the table (`authors` only).
    let mut theirs = Vec::new();
    let mut report = |(row, failures): (Row, Vec<String>)| {
        if verbose {
            for f in failures {
                eprintln!("{f}");
            }
        }
        rows.push(row);
    };
    match suite {
        Suite::Default => {
            for kind in PrimitiveKind::ALL {
                let primitive = benchmark_primitive(kind);
                report(measure(primitive, Settings::default(), !exact_only)?);
            }
        }
        Suite::Authors => {
            for example in authors::examples() {
                report(authors::measure(&example, !exact_only)?);
                theirs.push(example.their_iterations);
            }
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    println!(
        "{:<11} {:>5} {:>5} {:>8} {:>9} {:>6} {:>9} {:>6} {:>8} {:>6}  status",
        "HOLM type",
        "vars",
        "runs",
        "success",
        "exact ms",
        "iters",
        "lbfgs ms",
        "iters",
        "lbfgs ok",
        "theirs"
    );
    for (k, r) in rows.iter().enumerate() {
        // The limited-memory columns are NaN when `--exact-only` skipped those runs.
        let lbfgs = if r.lbfgs_ms.is_nan() {
            format!("{:>9} {:>6} {:>8}", "-", "-", "-")
        } else {
            format!(
                "{:>9.2} {:>6.0} {:>7.0}%",
                r.lbfgs_ms,
                r.lbfgs_iters,
                100.0 * r.lbfgs_success_rate
            )
        };
        let their = theirs.get(k).map_or("-".to_owned(), usize::to_string);
        println!(
            "{:<11} {:>5} {:>5} {:>7.0}% {:>9.2} {:>6.0} {lbfgs} {their:>6}  {}",
            r.primitive,
            r.variables,
            r.runs,
            100.0 * r.success_rate,
            r.exact_ms,
            r.exact_iters,
            r.status,
        );
    }
    Ok(())
}

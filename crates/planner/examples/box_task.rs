//! Runs the bilevel loop on the scenarios' box task ([`dcm_search::box_task`]: the paper's box,
//! 0.63 m x 0.36 m, 10 kg, mu 0.5, under the arms' reach boxes).
//!
//! `cargo run --release -p dcm-planner --example box_task` plans one task and prints every
//! segment; `... --example box_task -- spread` plans a spread of tasks (goals 30-360 deg, for
//! each an even pick of the start contact pairs the outer level accepts) and prints per task
//! how many segments converged.
//!
//! Environment, with the defaults of one task / the spread: `GOAL` (deg, 90) / `GOALS`
//! (comma-separated degrees, 30,60,90,120,150,180,240,300,360); `SL`, `SR` (start contacts,
//! 14 and 10) / `STARTS` (most start pairs per goal, 4); `KPHI` (15 / 0), `DPHI` (1), `SHARE`
//! (0 / 0.5) for the partner; `ZMIN` (reach boxes' lower z, 0.92 / 0.7 m; `NOLIMITS` set: no
//! reach boxes); `NOMATCH` set: the outer level's own partner rules; `TCNT`, `TSW` (segment
//! time bounds, s), `NINT` (intervals per phase), `LANDING` (landing window, rad).

use std::time::Instant;

use dcm_model::{PartnerModel, RigidObject};
use dcm_planner::{PlannerConfig, SegmentStatus, concatenate, plan};
use dcm_search::{DyadicParams, DyadicTask, box_task};

type Error = Box<dyn std::error::Error>;

fn env(name: &str, default: f64) -> Result<f64, std::num::ParseFloatError> {
    std::env::var(name).map_or(Ok(default), |v| v.parse())
}

/// The defaults that differ between one task and the spread.
struct Defaults {
    k_phi: f64,
    share: f64,
    z_min: f64,
}

fn main() -> Result<(), Error> {
    let spread = std::env::args().nth(1).as_deref() == Some("spread");
    let defaults = if spread {
        Defaults {
            k_phi: 0.0,
            share: 0.5,
            z_min: box_task::PLANNER_REACH_FLOOR,
        }
    } else {
        Defaults {
            k_phi: 15.0,
            share: 0.0,
            z_min: box_task::MEASURED_REACH_FLOOR,
        }
    };
    let object = box_task::paper_box()?;
    let search = DyadicParams {
        hand_limits: std::env::var_os("NOLIMITS")
            .is_none()
            .then_some(box_task::reach_boxes(env("ZMIN", defaults.z_min)?)),
        ..DyadicParams::default()
    };
    let mut config = PlannerConfig::for_object(&object, search);
    config.match_partner_model = std::env::var_os("NOMATCH").is_none();
    config.contact_segment_time = env("TCNT", config.contact_segment_time)?;
    config.swing_segment_time = env("TSW", config.swing_segment_time)?;
    config.settings.intervals_per_phase = env("NINT", 6.0)? as usize;
    config.landing_window = env("LANDING", config.landing_window)?;
    let partner = |goal: f64| -> Result<PartnerModel, Error> {
        Ok(
            box_task::partner(goal, env("KPHI", defaults.k_phi)?, env("DPHI", 1.0)?)?
                .with_load_share(env("SHARE", defaults.share)?)?,
        )
    };
    if spread {
        run_spread(&object, &partner, &config)
    } else {
        let goal = env("GOAL", 90.0)?.to_radians();
        let start = [env("SL", 14.0)? as usize, env("SR", 10.0)? as usize];
        run_one(&object, &partner(goal)?, config, &task(start, goal))
    }
}

fn task(start_contacts: [usize; 2], goal_phi: f64) -> DyadicTask {
    DyadicTask {
        start_phi: 0.0,
        start_contacts,
        goal_phi,
        goal_contacts: None,
    }
}

/// One task: the discrete path, then every segment as it comes.
fn run_one(
    object: &RigidObject,
    partner: &PartnerModel,
    config: PlannerConfig,
    task: &DyadicTask,
) -> Result<(), Error> {
    let begun = Instant::now();
    let mut stream = plan(object, partner, config, task)?;
    for s in &stream.path().steps {
        println!(
            "step phi {:4.0} contacts {:2} / {:2} {:?}",
            s.phi.to_degrees(),
            s.left.index,
            s.right.index,
            s.transition
        );
    }
    let mut plans = Vec::new();
    let mut converged = 0;
    let mut first = None;
    for result in stream.by_ref() {
        let r = result?;
        first.get_or_insert(begun.elapsed());
        let phi = r.plan.knots.iter().map(|k| k.pose.phi.to_degrees());
        let (lo, hi) = phi.fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p), b.max(p)));
        println!(
            "seg {:2} search {} {:>10} {:?} -> phi {:4.0}: {:?} {} it, {:.0} ms, phi [{lo:.0}, \
             {hi:.0}], contacts {:?}{}",
            r.index,
            r.segment.search,
            r.segment.primitive.name(),
            r.segment.primitive.hand,
            r.segment.goal_phi.to_degrees(),
            r.ipopt_status,
            r.iterations,
            r.elapsed.as_secs_f64() * 1e3,
            r.reached_contacts,
            match &r.status {
                SegmentStatus::Converged => {
                    converged += 1;
                    String::new()
                }
                SegmentStatus::Fallback { reason } => format!(" FALLBACK {reason}"),
            }
        );
        plans.push(r.plan);
    }
    let whole = concatenate(&plans, 1e-9)?;
    println!(
        "{} segments, {converged} converged; {} searches ({} re-searches), {} explored; first \
         {:.0} ms, all {:.0} ms; plan {:.1} s ends at {:.1} deg",
        plans.len(),
        stream.searches(),
        stream.re_searches(),
        stream.explored_nodes(),
        first.unwrap_or_default().as_secs_f64() * 1e3,
        begun.elapsed().as_secs_f64() * 1e3,
        whole.duration(),
        whole
            .knots
            .last()
            .map_or(f64::NAN, |k| k.pose.phi.to_degrees())
    );
    Ok(())
}

/// The spread: per goal an even pick of the start pairs the outer level plans from, one line
/// per task and a total.
fn run_spread(
    object: &RigidObject,
    partner: &dyn Fn(f64) -> Result<PartnerModel, Error>,
    config: &PlannerConfig,
) -> Result<(), Error> {
    let goals: Vec<f64> = std::env::var("GOALS")
        .unwrap_or_else(|_| "30,60,90,120,150,180,240,300,360".into())
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let most_starts = env("STARTS", 4.0)? as usize;
    let (mut all_segments, mut all_converged, mut tasks, mut unplanned) = (0, 0, 0, 0);
    for goal_deg in goals {
        let goal = goal_deg.to_radians();
        let partner = partner(goal)?;
        let candidates: Vec<[usize; 2]> = (0..16)
            .flat_map(|l| (0..16).map(move |r| [l, r]))
            .filter(|&start| plan(object, &partner, config.clone(), &task(start, goal)).is_ok())
            .collect();
        let picks = most_starts.min(candidates.len());
        for k in 0..picks {
            let [left, right] = candidates[k * candidates.len() / picks];
            tasks += 1;
            let begun = Instant::now();
            let mut stream = plan(object, &partner, config.clone(), &task([left, right], goal))?;
            let (mut plans, mut converged, mut first) = (Vec::new(), 0, None);
            let mut error = None;
            for result in stream.by_ref() {
                match result {
                    Ok(r) => {
                        first.get_or_insert(begun.elapsed());
                        converged += usize::from(!r.is_fallback());
                        plans.push(r.plan);
                    }
                    Err(e) => error = Some(e),
                }
            }
            let end = concatenate(&plans, 1e-9)
                .ok()
                .and_then(|p| p.knots.last().map(|k| k.pose.phi.to_degrees()));
            all_segments += plans.len();
            all_converged += converged;
            println!(
                "goal {goal_deg:3} start {left:2}/{right:2}: {converged}/{} converged, {} \
                 searches, {} explored, first {:.0} ms, all {:.0} ms, ends {:.1} deg{}",
                plans.len(),
                stream.searches(),
                stream.explored_nodes(),
                first.unwrap_or_default().as_secs_f64() * 1e3,
                begun.elapsed().as_secs_f64() * 1e3,
                end.unwrap_or(f64::NAN),
                error.map(|e| format!(" ERROR {e}")).unwrap_or_default()
            );
        }
        if picks == 0 {
            unplanned += 1;
            println!("goal {goal_deg:3}: the outer level finds no path from any start");
        }
    }
    println!(
        "{tasks} tasks: {all_converged}/{all_segments} segments converged; {unplanned} goals \
         without any path"
    );
    Ok(())
}

//! Prints which discrete states and single-hand holds the outer level admits on the scenarios'
//! box task ([`dcm_search::box_task`]) under the inner level's partner model
//! ([`dcm_planner::outer_params`]), per orientation, and the path it finds: `cargo run --release
//! -p dcm-planner --example outer_rules -- K_PHI CORRIDOR_DEG LOAD_SHARE` (defaults 15, 30, 0).
//! Environment: `ZMIN` (reach boxes' lower z, default 0.92 m), `GOAL`, `PGOAL` (task and
//! partner goal, deg), `SL`, `SR` (start contacts), `STATES` set: list the feasible contact
//! pairs.

use dcm_planner::{PlannerConfig, outer_params};
use dcm_search::{DyadicState, DyadicTask, box_task, build_problem};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let env = |name: &str, default: f64| -> Result<f64, std::num::ParseFloatError> {
        std::env::var(name).map_or(Ok(default), |v| v.parse())
    };
    let zmin = env("ZMIN", box_task::MEASURED_REACH_FLOOR)?;
    let goal_deg = env("GOAL", 90.0)?;
    let start = [env("SL", 14.0)? as usize, env("SR", 10.0)? as usize];
    let object = box_task::paper_box()?;
    let k_phi: f64 = std::env::args().nth(1).map_or(Ok(15.0), |a| a.parse())?;
    let partner = box_task::partner(env("PGOAL", goal_deg)?.to_radians(), k_phi, 1.0)?
        .with_load_share(std::env::args().nth(3).map_or(Ok(0.0), |a| a.parse())?)?;
    let search = box_task::reach_params(zmin);
    let mut config = PlannerConfig::for_object(&object, search);
    if let (Some(corridor), Some(deg)) =
        (config.settings.corridor.as_mut(), std::env::args().nth(2))
    {
        corridor.angle = deg.parse::<f64>()?.to_radians();
    }
    let params = outer_params(&config, &object, &partner);
    println!(
        "assist {:.3} weight, pivot lever {:.4} m",
        params.max_assist_per_weight, params.max_pivot_lever
    );
    let task = DyadicTask {
        start_phi: 0.0,
        start_contacts: start,
        goal_phi: goal_deg.to_radians(),
        goal_contacts: None,
    };
    let (problem, _) = build_problem(&object, &partner, &params, &task)?;
    match dcm_search::plan_path(&object, &partner, &params, &task) {
        Ok(path) => {
            for s in &path.steps {
                println!(
                    "path: phi {:4.0} contacts {:2} / {:2} {:?}",
                    s.phi.to_degrees(),
                    s.left.index,
                    s.right.index,
                    s.transition
                );
            }
        }
        Err(e) => println!("no path: {e}"),
    }
    for (i, c) in problem.contacts().iter().enumerate() {
        println!(
            "contact {i:2}: beta {:6.1} deg at ({:6.3}, {:6.3})",
            c.beta.to_degrees(),
            c.point.x,
            c.point.y
        );
    }
    let [lo, hi] = problem.phi_window();
    let n = problem.contacts().len() as u16;
    for index in lo..=hi {
        let states: Vec<(u16, u16)> = (0..n)
            .flat_map(|l| (0..n).map(move |r| (l, r)))
            .filter(|&(l, r)| problem.check_state(&DyadicState::new(index, l, r)).is_ok())
            .collect();
        let alone: Vec<u16> = (0..n)
            .filter(|&c| problem.single_hand_holds(index, c) == Some(true))
            .collect();
        println!(
            "phi {:4.0} deg: {:3} states, holds alone at {:?}",
            problem.phi(index).to_degrees(),
            states.len(),
            alone
        );
        if std::env::var_os("STATES").is_some() {
            println!("    {states:?}");
        }
    }
    Ok(())
}

//! Measures the outer level on the paper's 90 deg box task (Sec. VIII-C1, Fig. 19): search time,
//! explored nodes and the path. Run in release:
//! `cargo run --release -p dcm-search --example box_90deg`.
//! Prints a table and one JSON line with the figures.

use std::time::Instant;

use dcm_search::{DyadicTask, SearchProblem, astar, box_task, build_problem, plan_path};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let object = box_task::paper_box()?;
    let goal_phi = 90f64.to_radians();
    // A follower in rotation (K_phi = 0); the leaders at the end differ only in K_phi.
    let partner = box_task::partner(goal_phi, 0.0, 1.0)?;
    let params = box_task::reach_params(box_task::MEASURED_REACH_FLOOR);
    // Both hands under the bottom face, 0.252 m either side of the centre.
    let [left, right] =
        box_task::bottom_contacts(&object, params.contacts_per_hand, [0.252, -0.252])?;
    let task = DyadicTask {
        start_phi: 0.0,
        start_contacts: [left, right],
        goal_phi,
        goal_contacts: None,
    };

    let repeats = 50;
    let t0 = Instant::now();
    let mut built = None;
    for _ in 0..repeats {
        built = Some(build_problem(&object, &partner, &params, &task)?);
    }
    let build_s = t0.elapsed().as_secs_f64() / repeats as f64;
    let (problem, start) = built.ok_or("no repeat ran")?;
    let t1 = Instant::now();
    let mut solution = None;
    for _ in 0..repeats {
        solution = Some(astar(&problem, start)?);
    }
    let search_s = t1.elapsed().as_secs_f64() / repeats as f64;
    let solution = solution.ok_or("no repeat ran")?;
    let t2 = Instant::now();
    let plan = plan_path(&object, &partner, &params, &task)?;
    let total_s = t2.elapsed().as_secs_f64();

    let mut successors = Vec::new();
    let mut branching = 0usize;
    for state in &solution.path {
        successors.clear();
        problem.successors(state, &mut successors);
        branching += successors.len();
    }
    let [lo, hi] = problem.phi_window();
    println!(
        "90 deg box task: window {}..{} deg, {} contacts per hand",
        f64::from(lo) * 30.0,
        f64::from(hi) * 30.0,
        problem.contacts().len()
    );
    println!(
        "{:>4} {:>7} {:>5} {:>5}  transition",
        "step", "phi", "left", "right"
    );
    for (k, step) in plan.steps.iter().enumerate() {
        println!(
            "{k:>4} {:>7.1} {:>5} {:>5}  {:?}  L({:.3}, {:.3}) R({:.3}, {:.3})",
            step.phi.to_degrees(),
            step.left.index,
            step.right.index,
            step.transition,
            step.left.point[0],
            step.left.point[1],
            step.right.point[0],
            step.right.point[1],
        );
    }
    println!(
        "cost {:.4} m, explored {}, generated {}, mean successors on the path {:.1}",
        plan.cost,
        plan.explored,
        plan.generated,
        branching as f64 / solution.path.len() as f64
    );
    println!(
        "problem build {:.3} ms, A* {:.3} ms, plan_path once {:.3} ms",
        build_s * 1e3,
        search_s * 1e3,
        total_s * 1e3
    );
    println!(
        "{{\"task\":\"box_90deg\",\"cost_m\":{},\"explored\":{},\"generated\":{},\"build_ms\":{},\"search_ms\":{},\"plan_path_ms\":{}}}",
        plan.cost,
        plan.explored,
        plan.generated,
        build_s * 1e3,
        search_s * 1e3,
        total_s * 1e3
    );
    for k_phi in [5.0, 15.0] {
        let leader = box_task::partner(goal_phi, k_phi, 1.0)?;
        match plan_path(&object, &leader, &params, &task) {
            Ok(plan) => println!(
                "K_phi {k_phi}: cost {:.4} m, {} steps",
                plan.cost,
                plan.steps.len()
            ),
            Err(e) => println!("K_phi {k_phi}: {e}"),
        }
    }
    Ok(())
}

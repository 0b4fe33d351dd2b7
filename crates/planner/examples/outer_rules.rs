//! Prints which discrete states and single-hand holds the outer level admits on the paper's
//! box under the inner level's partner model ([`dcm_planner::outer_params`]), per orientation,
//! and the path it finds: `cargo run --release -p dcm-planner --example outer_rules -- K_PHI
//! CORRIDOR_DEG LOAD_SHARE` (defaults 15, 30, 0). Environment: `ZMIN` (reach boxes' lower z,
//! default 0.92 m), `GOAL`, `PGOAL` (task and partner goal, deg), `SL`, `SR` (start contacts),
//! `STATES` set: list the feasible contact pairs.

use dcm_model::{ObjectDescription, PartnerModel, Pose, RigidObject, Shape};
use dcm_planner::{PlannerConfig, outer_params};
use dcm_search::{DyadicState, DyadicTask, HandLimits, PlaneBox, build_problem};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let env = |name: &str, default: f64| -> Result<f64, std::num::ParseFloatError> {
        std::env::var(name).map_or(Ok(default), |v| v.parse())
    };
    let zmin = env("ZMIN", 0.92)?;
    let goal_deg = env("GOAL", 90.0)?;
    let start = [env("SL", 14.0)? as usize, env("SR", 10.0)? as usize];
    let object = RigidObject::new(ObjectDescription {
        shape: Shape::Box {
            width: 0.63,
            height: 0.36,
        },
        length: 0.96,
        mass: 10.0,
        friction: 0.5,
    })?;
    let k_phi: f64 = std::env::args().nth(1).map_or(Ok(15.0), |a| a.parse())?;
    let partner = PartnerModel::new(
        Pose::new(0.0, 1.13, env("PGOAL", goal_deg)?.to_radians()),
        [500.0, 500.0, k_phi],
        [50.0, 50.0, 1.0],
    )?
    .with_load_share(std::env::args().nth(3).map_or(Ok(0.0), |a| a.parse())?)?;
    let search = dcm_search::DyadicParams {
        hand_limits: Some(HandLimits {
            left: PlaneBox {
                y: [0.0, 0.40],
                z: [zmin, 1.6],
            },
            right: PlaneBox {
                y: [-0.40, 0.0],
                z: [zmin, 1.6],
            },
        }),
        ..dcm_search::DyadicParams::default()
    };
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

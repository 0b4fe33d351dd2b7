//! Runs the bilevel loop over a spread of box tasks (goals 30-360 deg, every start contact pair
//! the outer level accepts) and prints per goal how many segments converged:
//! `cargo run --release -p dcm-planner --example spread`. Environment: `KPHI`, `DPHI`, `SHARE`
//! (partner), `ZMIN` (reach boxes' lower z, default 0.7 m), `GOALS` (comma-separated degrees),
//! `STARTS` (most start pairs per goal, default 4).

use std::time::Instant;

use dcm_model::{ObjectDescription, PartnerModel, Pose, RigidObject, Shape};
use dcm_planner::{PlannerConfig, concatenate, plan};
use dcm_search::{DyadicParams, DyadicTask, HandLimits, PlaneBox};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let env = |name: &str, default: f64| -> Result<f64, std::num::ParseFloatError> {
        std::env::var(name).map_or(Ok(default), |v| v.parse())
    };
    let object = RigidObject::new(ObjectDescription {
        shape: Shape::Box {
            width: 0.63,
            height: 0.36,
        },
        length: 0.96,
        mass: 10.0,
        friction: 0.5,
    })?;
    let zmin = env("ZMIN", 0.7)?;
    let search = DyadicParams {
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
        ..DyadicParams::default()
    };
    let config = PlannerConfig::for_object(&object, search);
    let goals: Vec<f64> = std::env::var("GOALS")
        .unwrap_or_else(|_| "30,60,90,120,150,180,240,300,360".into())
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let most_starts = env("STARTS", 4.0)? as usize;
    let (mut all_segments, mut all_converged, mut tasks, mut unplanned) = (0, 0, 0, 0);
    for goal_deg in goals {
        let goal = goal_deg.to_radians();
        let partner = PartnerModel::new(
            Pose::new(0.0, 1.13, goal),
            [500.0, 500.0, env("KPHI", 0.0)?],
            [50.0, 50.0, env("DPHI", 1.0)?],
        )?
        .with_load_share(env("SHARE", 0.5)?)?;
        // Every start pair the outer level plans from, then an even spread of them.
        let task_from = |left, right| DyadicTask {
            start_phi: 0.0,
            start_contacts: [left, right],
            goal_phi: goal,
            goal_contacts: None,
        };
        let candidates: Vec<(usize, usize)> = (0..16)
            .flat_map(|l| (0..16).map(move |r| (l, r)))
            .filter(|&(l, r)| plan(&object, &partner, config.clone(), &task_from(l, r)).is_ok())
            .collect();
        let picks = most_starts.min(candidates.len());
        let starts = picks;
        for k in 0..picks {
            let (left, right) = candidates[k * candidates.len() / picks];
            tasks += 1;
            let task = task_from(left, right);
            let begun = Instant::now();
            let mut stream = plan(&object, &partner, config.clone(), &task)?;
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
        if starts == 0 {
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

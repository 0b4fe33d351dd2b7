//! Runs the bilevel loop on the paper's box (0.63 m x 0.36 m, 10 kg, mu 0.5) and prints every
//! segment: `cargo run --release -p dcm-planner --example box_task`. Environment: `GOAL` (deg,
//! default 90), `SL`, `SR` (start contacts, default 14 and 10), `KPHI`, `DPHI` (partner's
//! rotational gains, default 15 and 1), `SHARE` (partner's load share, default 0), `ZMIN`
//! (reach boxes' lower z, default 0.92 m; `NOLIMITS` set: no reach boxes), `NOMATCH` set: the
//! outer level's own partner rules; `TCNT`, `TSW` (segment time bounds, s), `NINT` (intervals
//! per phase), `LANDING` (landing window, rad).

use std::time::Instant;

use dcm_model::{ObjectDescription, PartnerModel, Pose, RigidObject, Shape};
use dcm_planner::{PlannerConfig, SegmentStatus, concatenate, plan};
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
    let goal = env("GOAL", 90.0)?.to_radians();
    let partner = PartnerModel::new(
        Pose::new(0.0, 1.13, goal),
        [500.0, 500.0, env("KPHI", 15.0)?],
        [50.0, 50.0, env("DPHI", 1.0)?],
    )?
    .with_load_share(env("SHARE", 0.0)?)?;
    let zmin = env("ZMIN", 0.92)?;
    let search = DyadicParams {
        hand_limits: std::env::var_os("NOLIMITS")
            .is_none()
            .then_some(HandLimits {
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
    let mut config = PlannerConfig::for_object(&object, search);
    config.match_partner_model = std::env::var_os("NOMATCH").is_none();
    config.contact_segment_time = env("TCNT", config.contact_segment_time)?;
    config.swing_segment_time = env("TSW", config.swing_segment_time)?;
    config.settings.intervals_per_phase = env("NINT", 6.0)? as usize;
    config.landing_window = env("LANDING", 0.0)?;
    let task = DyadicTask {
        start_phi: 0.0,
        start_contacts: [env("SL", 14.0)? as usize, env("SR", 10.0)? as usize],
        goal_phi: goal,
        goal_contacts: None,
    };
    let begun = Instant::now();
    let mut stream = plan(&object, &partner, config, &task)?;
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

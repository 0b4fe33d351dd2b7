//! Every file in the project's `scenarios/` folder parses, and the shipped ones hold the tasks of
//! the paper's experiments (Sec. VIII) with the project's partner.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use dcm_scenario::{AxisGains, PlanarPose, PlannerParams, Scenario, Shape, SimParams};

fn scenarios_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

fn load(stem: &str) -> Scenario {
    let path = scenarios_dir().join(format!("{stem}.toml"));
    Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn deg(value: f64) -> f64 {
    value.to_radians()
}

/// The leading partner of the shipped scenarios: a hand's impedance in x and z, and in phi a
/// spring toward the goal with a damping that sets the person's pace (D / K = 4 s).
const LEADING_PARTNER_K: AxisGains = AxisGains {
    x: 500.0,
    z: 500.0,
    phi: 15.0,
};
const LEADING_PARTNER_D: AxisGains = AxisGains {
    x: 50.0,
    z: 50.0,
    phi: 60.0,
};

#[test]
fn every_scenario_file_parses_and_is_named_after_its_file() {
    let mut stems = Vec::new();
    for entry in std::fs::read_dir(scenarios_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let scenario = Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
        let stem = path.file_stem().unwrap().to_str().unwrap().to_owned();
        assert_eq!(scenario.name, stem, "{}", path.display());
        // from_file and from_str agree on the same text.
        let text = std::fs::read_to_string(&path).unwrap();
        let origin = path.display().to_string();
        assert_eq!(Scenario::from_str(&text, &origin).unwrap(), scenario);
        stems.push(stem);
    }
    stems.sort();
    for required in [
        "box_90deg",
        "box_90deg_partner_model_off",
        "box_goal_change",
        "box_passive_partner",
        "cylinder_goal_change",
        "parallelogram_60deg",
        "spline_oval_90deg",
    ] {
        assert!(
            stems.iter().any(|s| s == required),
            "{required} missing in {stems:?}"
        );
    }
}

#[test]
fn box_90deg_is_the_papers_main_task() {
    let s = load("box_90deg");
    assert_eq!(
        s.object.shape,
        Shape::Box {
            width: 0.63,
            height: 0.36
        }
    );
    assert_eq!(
        (s.object.length, s.object.mass, s.object.friction),
        (0.96, 10.0, 0.5)
    );
    assert_eq!(
        s.start,
        PlanarPose {
            x: 0.0,
            z: 1.13,
            phi: 0.0
        }
    );
    assert_eq!(s.goal.phi, deg(90.0));
    assert_eq!((s.goal.x, s.goal.z), (0.0, 1.13));
    assert_eq!(s.partner.stiffness, LEADING_PARTNER_K);
    assert_eq!(s.partner.damping, LEADING_PARTNER_D);
    assert_eq!(s.partner.load_share, 0.0);
    assert!(s.partner.changes.is_empty());
    assert_eq!(s.planner, PlannerParams::default());
    assert_eq!(s.sim, SimParams::default());
    assert!(s.description.as_deref().unwrap().contains("90 deg"));
}

#[test]
fn box_90deg_partner_model_off_is_box_90deg_with_a_human_30_percent_softer() {
    let off = load("box_90deg_partner_model_off");
    let base = load("box_90deg");
    assert_eq!(
        (&off.object, off.start, off.goal),
        (&base.object, base.start, base.goal)
    );
    assert_eq!(
        off.partner, base.partner,
        "the planner's model is box_90deg's"
    );
    assert_eq!(base.human, None);
    let human = off.human.unwrap();
    let scaled = |g: AxisGains| [g.x, g.z, g.phi].map(|v| 0.7 * v);
    let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9);
    let as_array = |g: AxisGains| [g.x, g.z, g.phi];
    assert!(close(
        as_array(human.stiffness),
        scaled(base.partner.stiffness)
    ));
    assert!(close(as_array(human.damping), scaled(base.partner.damping)));
    assert_eq!(human.load_share, base.partner.load_share);
}

#[test]
fn box_goal_change_turns_150_into_minus_55() {
    let s = load("box_goal_change");
    assert_eq!(s.goal.phi, deg(150.0));
    assert_eq!(s.partner.changes.len(), 1);
    let change = &s.partner.changes[0];
    assert_eq!(change.goal.phi, deg(-55.0));
    assert!(change.at_s > 0.0 && change.at_s < s.sim.time_limit_s);
    assert_eq!(s.intent_at(change.at_s - 1e-3).goal.phi, deg(150.0));
    assert_eq!(s.intent_at(change.at_s).goal.phi, deg(-55.0));
    // The change names no gains, so the initial ones stay in effect.
    assert_eq!(s.intent_at(change.at_s).stiffness, LEADING_PARTNER_K);
}

#[test]
fn cylinder_goal_change_turns_90_into_180() {
    let s = load("cylinder_goal_change");
    assert_eq!(s.object.shape, Shape::Cylinder { radius: 0.3 });
    assert_eq!((s.object.length, s.object.mass), (1.0, 10.0));
    assert_eq!(s.goal.phi, deg(90.0));
    let last = s.intent_at(s.sim.time_limit_s);
    assert!((last.goal.phi - PI).abs() < 1e-15);
}

#[test]
fn passive_partner_has_no_rotational_gains() {
    let s = load("box_passive_partner");
    assert_eq!(s.partner.stiffness.phi, 0.0);
    assert_eq!(s.partner.damping.phi, 0.0);
    assert_eq!(
        (s.partner.stiffness.x, s.partner.damping.z),
        (LEADING_PARTNER_K.x, LEADING_PARTNER_D.z)
    );
    assert_eq!(s.goal.phi, deg(90.0));
}

#[test]
fn parallelogram_and_spline_examples_hold_their_shapes() {
    let p = load("parallelogram_60deg");
    assert_eq!(
        p.object.shape,
        Shape::Parallelogram {
            width: 0.6,
            height: 0.3,
            skew: deg(20.0)
        }
    );
    assert_eq!(p.goal.phi, deg(60.0));

    let s = load("spline_oval_90deg");
    let Shape::Spline { points } = &s.object.shape else {
        panic!("not a spline: {:?}", s.object.shape);
    };
    assert_eq!(points.len(), 8);
    assert_eq!(points[0], [0.35, 0.0]);
    assert_eq!(points[6], [0.0, -0.2]);
    assert_eq!(s.partner.load_share, 0.25);
    assert_eq!(s.planner.orientation_count(), 24);
    assert_eq!(s.planner.contacts_per_hand, 24);
    assert_eq!(s.planner.knots_per_phase, 6);
    assert_eq!(s.success.orientation_tol, deg(3.0));
}

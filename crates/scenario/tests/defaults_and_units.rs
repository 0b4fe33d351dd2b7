//! Missing optional sections take the paper's values; degrees become radians exactly once.

use std::f64::consts::FRAC_PI_2;

use dcm_scenario::{AxisGains, Pacing, Scenario, SensorNoise, Shape};

const MINIMAL: &str = r#"
[object]
shape = "sphere"
radius = 0.25
length = 0.5
mass = 2.0
friction = 0.8
[start]
pose = [0.1, 1.0, 0.0]
[goal]
pose = [-0.1, 1.2, 90.0]
[partner]
stiffness = [300.0, 400.0, 10.0]
damping = [30.0, 40.0, 0.5]
"#;

#[test]
fn missing_sections_take_the_papers_defaults() {
    let s = Scenario::from_str(MINIMAL, "scenarios/minimal.toml").unwrap();
    assert_eq!(s.name, "minimal");
    assert_eq!(s.description, None);
    assert_eq!(s.object.shape, Shape::Sphere { radius: 0.25 });
    // Sec. VIII: 30 deg orientation grid, 16 contacts per hand, 6 knots, T = 3.5 s / 6.5 s.
    assert_eq!(s.planner.orientation_step, 30f64.to_radians());
    assert_eq!(s.planner.orientation_count(), 12);
    assert_eq!(s.planner.contacts_per_hand, 16);
    assert_eq!(s.planner.knots_per_phase, 6);
    assert_eq!(s.planner.contact_phase_max_s, 3.5);
    assert_eq!(s.planner.swing_phase_max_s, 6.5);
    assert_eq!(s.sim.timestep_s, 0.001);
    assert_eq!(s.sim.control_rate_hz, 200.0);
    assert_eq!(s.sim.steps_per_control(), 5);
    assert_eq!(s.sim.pacing, Pacing::Lockstep);
    assert_eq!(s.sim.realtime_factor, 1.0);
    assert_eq!(s.sim.time_limit_s, 120.0);
    assert_eq!(s.sim.lcm_url, None);
    assert_eq!(s.sim.noise, None);
    assert_eq!(s.success.orientation_tol, 5f64.to_radians());
    assert_eq!(s.success.position_tol_m, 0.05);
    assert_eq!(s.success.drop_height_m, 0.2);
    assert_eq!(s.partner.load_share, 0.0);
    assert!(s.partner.changes.is_empty());
}

#[test]
fn a_partial_section_keeps_the_defaults_of_the_keys_it_leaves_out() {
    let text = format!(
        "{MINIMAL}[sim]\npacing = \"realtime\"\nrealtime_factor = 0.5\ncontrol_rate_hz = 500\n"
    );
    let s = Scenario::from_str(&text, "partial").unwrap();
    assert_eq!(s.sim.pacing, Pacing::Realtime);
    assert_eq!(s.sim.realtime_factor, 0.5);
    assert_eq!(s.sim.steps_per_control(), 2);
    assert_eq!(s.sim.timestep_s, 0.001);
    assert_eq!(s.sim.time_limit_s, 120.0);
    assert_eq!(s.name, "partial");
}

#[test]
fn a_noise_table_turns_the_sensors_noise_on_with_the_datasheets_values_it_leaves_out() {
    let text = format!("{MINIMAL}[sim.noise]\nwrist_force_n = [2.0, 2.0, 1.0]\nseed = 7\n");
    let noise = Scenario::from_str(&text, "noisy")
        .unwrap()
        .sim
        .noise
        .unwrap();
    assert_eq!(noise.wrist_force_n, [2.0, 2.0, 1.0]);
    assert_eq!(
        noise.wrist_torque_nm,
        SensorNoise::DATASHEET.wrist_torque_nm
    );
    assert_eq!(noise.arm_joint_rad, SensorNoise::DATASHEET.arm_joint_rad);
    assert_eq!(noise.seed, 7);
    let bad = format!("{MINIMAL}[sim.noise]\nencoder_rad = 0.001\n");
    let err = Scenario::from_str(&bad, "noisy").unwrap_err().to_string();
    assert!(err.contains("encoder_rad"), "{err}");
}

#[test]
fn degrees_in_the_file_are_radians_in_memory() {
    for tenth_degrees in (-3600..=3600).step_by(55) {
        let degrees = f64::from(tenth_degrees) / 10.0;
        let text = MINIMAL.replace("[-0.1, 1.2, 90.0]", &format!("[-0.1, 1.2, {degrees:?}]"));
        let s = Scenario::from_str(&text, "sweep").unwrap();
        assert_eq!(s.goal.phi, degrees.to_radians());
        assert!(
            (s.goal.phi.to_degrees() - degrees).abs() < 1e-12,
            "{degrees}"
        );
    }
    let s = Scenario::from_str(MINIMAL, "m").unwrap();
    assert!((s.goal.phi - FRAC_PI_2).abs() <= f64::EPSILON);
    // Lengths are not touched by the conversion.
    assert_eq!((s.goal.x, s.goal.z), (-0.1, 1.2));
}

#[test]
fn every_deg_key_is_converted() {
    let text = MINIMAL.replace(
        "shape = \"sphere\"\nradius = 0.25",
        "shape = \"parallelogram\"\nwidth = 0.5\nheight = 0.3\nskew_deg = -30.0",
    ) + "[[partner.change]]\nat_s = 3.0\ngoal = [0.0, 1.0, 45.0]\n\
         [planner]\norientation_step_deg = 45.0\n[success]\norientation_tol_deg = 2.0\n";
    let s = Scenario::from_str(&text, "all_deg").unwrap();
    let Shape::Parallelogram { skew, .. } = s.object.shape else {
        panic!("{:?}", s.object.shape);
    };
    assert_eq!(skew, (-30f64).to_radians());
    assert_eq!(s.partner.changes[0].goal.phi, 45f64.to_radians());
    assert_eq!(s.planner.orientation_step, 45f64.to_radians());
    assert_eq!(s.planner.orientation_count(), 8);
    assert_eq!(s.success.orientation_tol, 2f64.to_radians());
}

#[test]
fn the_report_form_is_in_radians_without_deg_keys() {
    let s = Scenario::from_str(MINIMAL, "m").unwrap();
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["goal"]["phi"].as_f64(), Some(90f64.to_radians()));
    assert_eq!(json["object"]["shape"]["kind"], "sphere");
    let text = json.to_string();
    assert!(!text.contains("_deg"), "{text}");
}

#[test]
fn later_changes_keep_gains_they_do_not_name() {
    let text = format!(
        "{MINIMAL}[[partner.change]]\nat_s = 2.0\ngoal = [0.0, 1.0, 10.0]\nstiffness = [1.0, 2.0, 3.0]\n\
         [[partner.change]]\nat_s = 4.0\ngoal = [0.0, 1.0, 20.0]\ndamping = [4.0, 5.0, 6.0]\n"
    );
    let s = Scenario::from_str(&text, "m").unwrap();
    let initial = s.intent_at(1.999);
    assert_eq!(initial.goal, s.goal);
    assert_eq!(
        initial.stiffness,
        AxisGains {
            x: 300.0,
            z: 400.0,
            phi: 10.0
        }
    );
    let second = s.intent_at(2.0);
    assert_eq!(second.goal.phi, 10f64.to_radians());
    assert_eq!(
        second.stiffness,
        AxisGains {
            x: 1.0,
            z: 2.0,
            phi: 3.0
        }
    );
    assert_eq!(second.damping, initial.damping);
    let last = s.intent_at(100.0);
    assert_eq!(last.goal.phi, 20f64.to_radians());
    assert_eq!(last.stiffness, second.stiffness);
    assert_eq!(
        last.damping,
        AxisGains {
            x: 4.0,
            z: 5.0,
            phi: 6.0
        }
    );
}

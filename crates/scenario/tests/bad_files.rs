//! Each bad file is a valid base scenario with one edit; each must fail with the exact one-line
//! message (value errors) or with the right key, line and reason (parser errors).

use dcm_scenario::{Scenario, ScenarioError};

const ORIGIN: &str = "scenarios/bad.toml";

const BASE: &str = r#"name = "base"
[object]
shape = "box"
width = 0.63
height = 0.36
length = 0.96
mass = 10.0
friction = 0.5
[start]
pose = [0.0, 1.13, 0.0]
[goal]
pose = [0.0, 1.13, 90.0]
[partner]
stiffness = [500.0, 500.0, 15.0]
damping = [50.0, 50.0, 1.0]
[sim]
time_limit_s = 60.0
"#;

/// The base with `find` replaced by `replace`; panics if `find` is not in the base, so a typo in a
/// row cannot silently test the valid base.
fn edited(find: &str, replace: &str) -> String {
    assert!(
        BASE.contains(find),
        "row edits text not in the base: {find:?}"
    );
    BASE.replacen(find, replace, 1)
}

fn error_of(text: &str) -> ScenarioError {
    match Scenario::from_str(text, ORIGIN) {
        Ok(scenario) => panic!("accepted a bad file as {scenario:?}:\n{text}"),
        Err(error) => error,
    }
}

const BOX_LINES: &str = "shape = \"box\"\nwidth = 0.63\nheight = 0.36\n";

fn spline(points: &str) -> String {
    edited(
        BOX_LINES,
        &format!("shape = \"spline\"\npoints = {points}\n"),
    )
}

fn change(at_s: &str) -> String {
    format!("[[partner.change]]\nat_s = {at_s}\ngoal = [0.0, 1.13, 180.0]\n")
}

#[test]
fn the_base_is_valid() {
    let scenario = Scenario::from_str(BASE, ORIGIN).unwrap();
    assert_eq!(scenario.name, "base");
}

#[test]
fn impossible_values_give_exact_one_line_messages() {
    let pentagram =
        "[[1.0, 0.0], [-0.809, 0.588], [0.309, -0.951], [0.309, 0.951], [-0.809, -0.588]]";
    let off_centre = "[[0.4, 0.1], [0.2, 0.1], [0.2, -0.1], [0.4, -0.1]]";
    let rows: Vec<(String, &str)> = vec![
        (
            edited("mass = 10.0", "mass = -1"),
            "object.mass: must be positive, got -1",
        ),
        (
            edited("mass = 10.0", "mass = 0.0"),
            "object.mass: must be positive, got 0",
        ),
        (
            edited("mass = 10.0", "mass = inf"),
            "object.mass: must be a finite number, got inf",
        ),
        (
            edited("friction = 0.5", "friction = 0.0"),
            "object.friction: must be positive, got 0",
        ),
        (
            edited("friction = 0.5", "friction = -0.2"),
            "object.friction: must be positive, got -0.2",
        ),
        (
            edited("width = 0.63", "width = 0.0"),
            "object.width: must be positive, got 0",
        ),
        (
            edited("height = 0.36", "height = -0.36"),
            "object.height: must be positive, got -0.36",
        ),
        (
            edited("length = 0.96", "length = 0"),
            "object.length: must be positive, got 0",
        ),
        (
            edited("length = 0.96", "length = 0.96\nradius = 0.3"),
            "object.radius: not a key of shape \"box\" (it takes width, height)",
        ),
        (
            edited("height = 0.36\n", ""),
            "object.height: missing, shape \"box\" needs it",
        ),
        (
            edited(BOX_LINES, "shape = \"cylinder\"\nradius = -0.3\n"),
            "object.radius: must be positive, got -0.3",
        ),
        (
            edited(BOX_LINES, "shape = \"sphere\"\n"),
            "object.radius: missing, shape \"sphere\" needs it",
        ),
        (
            edited(
                "shape = \"box\"",
                "shape = \"parallelogram\"\nskew_deg = 90.0",
            ),
            "object.skew_deg: must lie in (-90, 90) degrees, got 90",
        ),
        (
            edited(
                "shape = \"box\"",
                "shape = \"parallelogram\"\nskew_deg = -95.0",
            ),
            "object.skew_deg: must lie in (-90, 90) degrees, got -95",
        ),
        (
            edited("shape = \"box\"", "shape = \"parallelogram\""),
            "object.skew_deg: missing, shape \"parallelogram\" needs it",
        ),
        (
            spline("[[0.3, 0.0], [0.0, 0.2]]"),
            "object.points: needs at least 3 points, got 2",
        ),
        (
            spline("[[0.3, 0.0], [0.0, -0.2], [-0.3, 0.0], [0.0, 0.2]]"),
            "object.points: outline must run counter-clockwise (signed area must be positive), got -0.120000 m^2",
        ),
        (
            spline(pentagram),
            "object.points: outline crosses itself: edge 0 meets edge 2 (edge k joins points k and k+1)",
        ),
        (
            spline(off_centre),
            "object.points: outline must be star-shaped about the origin (the CoM): seen from it, points 1 -> 2 do not turn counter-clockwise",
        ),
        (
            // Star-shaped about the origin, but a long arm pulls the centroid (the model's polar
            // origin) to x = 0.166, from where the outline folds back.
            spline(
                "[[0.05, -0.05], [0.6, -0.02], [0.6, 0.02], [0.05, 0.05], [0.0, 0.3], \
                 [-0.03, 0.05], [-0.05, 0.0], [-0.03, -0.05], [0.0, -0.3]]",
            ),
            "object.points: the model cannot build this outline: the outline is not star-shaped about its centroid: the polar angle does not increase at point 4",
        ),
        (
            spline("[[0.3, 0.0], [0.0, 0.2], [-0.3, 0.0], [0.3, 0.0]]"),
            "object.points[3]: repeats object.points[0]; give each point once (the outline closes by itself)",
        ),
        (
            spline("[[0.3, 0.0], [0.0, nan], [-0.3, 0.0]]"),
            "object.points[1][1]: must be a finite number, got NaN",
        ),
        (
            edited("pose = [0.0, 1.13, 90.0]", "pose = [0.0, 1.13, -inf]"),
            "goal.pose[2]: must be a finite number, got -inf",
        ),
        (
            edited(
                "stiffness = [500.0, 500.0, 15.0]",
                "stiffness = [500.0, -1.0, 15.0]",
            ),
            "partner.stiffness[1]: must not be negative, got -1",
        ),
        (
            edited(
                "damping = [50.0, 50.0, 1.0]",
                "damping = [50.0, 50.0, -0.5]",
            ),
            "partner.damping[2]: must not be negative, got -0.5",
        ),
        (
            edited("[sim]", "load_share = 1.5\n[sim]"),
            "partner.load_share: must lie in [0, 1], got 1.5",
        ),
        (
            edited("[sim]", "load_share = -0.1\n[sim]"),
            "partner.load_share: must lie in [0, 1], got -0.1",
        ),
        (
            edited(
                "[sim]",
                &format!("{}{}[sim]", change("10.0"), change("10.0")),
            ),
            "partner.change[1].at_s: changes must be strictly increasing in time: partner.change[0].at_s = 10, got 10",
        ),
        (
            edited(
                "[sim]",
                &format!("{}{}[sim]", change("20.0"), change("15.0")),
            ),
            "partner.change[1].at_s: changes must be strictly increasing in time: partner.change[0].at_s = 20, got 15",
        ),
        (
            edited("[sim]", &format!("{}[sim]", change("-1.0"))),
            "partner.change[0].at_s: must not be negative, got -1",
        ),
        (
            edited("[sim]", &format!("{}[sim]", change("61.0"))),
            "partner.change[0].at_s: must not be after sim.time_limit_s = 60, got 61",
        ),
        (
            edited(
                "[sim]",
                &format!("{}stiffness = [1.0, 1.0, -15.0]\n[sim]", change("5.0")),
            ),
            "partner.change[0].stiffness[2]: must not be negative, got -15",
        ),
        (
            edited("[sim]", "[sim]\ntimestep_s = 0.0"),
            "sim.timestep_s: must be positive, got 0",
        ),
        (
            edited("[sim]", "[sim]\ncontrol_rate_hz = -200"),
            "sim.control_rate_hz: must be positive, got -200",
        ),
        (
            edited("[sim]", "[sim]\ncontrol_rate_hz = 300"),
            "sim.control_rate_hz: the control period must be a whole number of timesteps (sim.timestep_s = 0.001), got 300 Hz = 3.3333 timesteps",
        ),
        (
            edited("[sim]", "[sim]\ncontrol_rate_hz = 2000"),
            "sim.control_rate_hz: the control period must be a whole number of timesteps (sim.timestep_s = 0.001), got 2000 Hz = 0.5000 timesteps",
        ),
        (
            edited("[sim]", "[sim]\nrealtime_factor = 0.0"),
            "sim.realtime_factor: must be positive, got 0",
        ),
        (
            edited("time_limit_s = 60.0", "time_limit_s = -5.0"),
            "sim.time_limit_s: must be positive, got -5",
        ),
        (
            edited("[sim]", "[sim]\nlcm_url = \"tcp://localhost:7667\""),
            "sim.lcm_url: must start with udpm://, memq:// or file://, got \"tcp://localhost:7667\"",
        ),
        (
            edited("[sim]", "[sim]\nlcm_url = \"file://\""),
            "sim.lcm_url: file:// needs a log file path",
        ),
        (
            format!("{BASE}\n[sim.noise]\nwrist_torque_nm = [0.02, -0.02, 0.12]\n"),
            "sim.noise.wrist_torque_nm[1]: must not be negative, got -0.02",
        ),
        (
            format!("{BASE}\n[sim.noise]\narm_joint_rad = -5e-5\n"),
            "sim.noise.arm_joint_rad: must not be negative, got -0.00005",
        ),
        (
            edited("[sim]", "[planner]\norientation_step_deg = 7.0\n[sim]"),
            "planner.orientation_step_deg: must divide 360 degrees into a whole number of steps, got 7",
        ),
        (
            edited("[sim]", "[planner]\norientation_step_deg = 720.0\n[sim]"),
            "planner.orientation_step_deg: must divide 360 degrees into a whole number of steps, got 720",
        ),
        (
            edited("[sim]", "[planner]\norientation_step_deg = 0.0\n[sim]"),
            "planner.orientation_step_deg: must be positive, got 0",
        ),
        (
            edited("[sim]", "[planner]\ncontacts_per_hand = 1\n[sim]"),
            "planner.contacts_per_hand: must be at least 2, got 1",
        ),
        (
            edited("[sim]", "[planner]\nknots_per_phase = -3\n[sim]"),
            "planner.knots_per_phase: must be at least 2, got -3",
        ),
        (
            edited("[sim]", "[planner]\ncontact_phase_max_s = 0.0\n[sim]"),
            "planner.contact_phase_max_s: must be positive, got 0",
        ),
        (
            edited("[sim]", "[planner]\nswing_phase_max_s = -6.5\n[sim]"),
            "planner.swing_phase_max_s: must be positive, got -6.5",
        ),
        (
            format!("{BASE}[success]\norientation_tol_deg = 0.0\n"),
            "success.orientation_tol_deg: must be positive, got 0",
        ),
        (
            format!("{BASE}[success]\nposition_tol_m = -0.05\n"),
            "success.position_tol_m: must be positive, got -0.05",
        ),
        (
            format!("{BASE}[success]\ndrop_height_m = nan\n"),
            "success.drop_height_m: must be a finite number, got NaN",
        ),
        (
            edited("name = \"base\"", "name = \" \""),
            "name: must not be empty",
        ),
        (
            format!("{BASE}[human]\nstiffness = [350.0, -1.0, 10.5]\n"),
            "human.stiffness[1]: must not be negative, got -1",
        ),
        (
            format!("{BASE}[human]\nload_share = 1.3\n"),
            "human.load_share: must lie in [0, 1], got 1.3",
        ),
        (
            edited("[sim]", "max_force_n = 0.0\n[sim]"),
            "partner.max_force_n: must be positive (a person's strength; inf: no bound), got 0",
        ),
        (
            edited("[sim]", "max_torque_nm = -29.0\n[sim]"),
            "partner.max_torque_nm: must be positive (a person's strength; inf: no bound), got -29",
        ),
        (
            edited("[sim]", "max_force_n = nan\n[sim]"),
            "partner.max_force_n: must be positive (a person's strength; inf: no bound), got NaN",
        ),
        (
            format!("{BASE}[human]\nmax_torque_nm = 0.0\n"),
            "human.max_torque_nm: must be positive (a person's strength; inf: no bound), got 0",
        ),
    ];
    assert!(rows.len() >= 20);
    let mut failures = Vec::new();
    for (text, expected) in &rows {
        let message = error_of(text).to_string();
        let expected = format!("{ORIGIN}: {expected}");
        if message != expected {
            failures.push(format!("expected {expected}\n     got {message}"));
        }
        assert!(!message.contains('\n'), "multi-line message: {message}");
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn parser_errors_name_file_line_key_and_reason() {
    // (text, line, key, reason substring)
    let rows: Vec<(String, usize, Option<&str>, &str)> = vec![
        (
            format!("colour = 1\n{BASE}"),
            1,
            Some("colour"),
            "unknown field `colour`",
        ),
        (
            edited("[sim]", "[sim]\ntimestep = 0.01"),
            17,
            Some("sim.timestep"),
            "unknown field `timestep`",
        ),
        (
            edited(
                "[sim]",
                "[[partner.change]]\nat_s = 1.0\ngoal_deg = [0.0, 1.0, 2.0]\n[sim]",
            ),
            18,
            Some("partner.change[0].goal_deg"),
            "unknown field `goal_deg`",
        ),
        (
            format!("{BASE}[human]\ngain = 1.0\n"),
            19,
            Some("human.gain"),
            "unknown field `gain`",
        ),
        (
            format!("{BASE}[simulation]\nx = 1\n"),
            18,
            Some("simulation"),
            "unknown field `simulation`",
        ),
        (edited("mass = 10.0", "mass = = 10.0"), 7, None, "extra `=`"),
        (
            edited("shape = \"box\"", "shape = \"cube\""),
            3,
            Some("object.shape"),
            "unknown variant `cube`",
        ),
        (
            edited("[sim]", "[sim]\npacing = \"fast\""),
            17,
            Some("sim.pacing"),
            "unknown variant `fast`",
        ),
        (
            edited("mass = 10.0", "mass = \"heavy\""),
            7,
            Some("object.mass"),
            "invalid type",
        ),
        (
            edited("pose = [0.0, 1.13, 0.0]", "pose = [0.0, 1.13]"),
            10,
            Some("start.pose"),
            "invalid length 2",
        ),
        (
            edited("[sim]", "[planner]\ncontacts_per_hand = 2.5\n[sim]"),
            17,
            Some("planner.contacts_per_hand"),
            "invalid type",
        ),
    ];
    let mut failures = Vec::new();
    for (text, line, key, reason) in &rows {
        let error = error_of(text);
        let message = error.to_string();
        let position = format!("{ORIGIN}:{line}:");
        let ok = message.starts_with(&position)
            && error.key() == *key
            && key.is_none_or(|k| message.contains(&format!(": {k}: ")))
            && message.contains(reason)
            && !message.contains('\n');
        if !ok {
            failures.push(format!(
                "want line {line}, key {key:?}, {reason:?}; got {message}"
            ));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn missing_sections_and_keys_name_their_table() {
    let text = edited("[goal]\npose = [0.0, 1.13, 90.0]\n", "");
    let error = error_of(&text);
    assert_eq!(error.key(), None);
    assert_eq!(
        error.to_string(),
        format!("{ORIGIN}:1:1: missing field `goal`")
    );
    let error = error_of(&edited("mass = 10.0\n", ""));
    assert_eq!(error.key(), Some("object"));
    assert_eq!(
        error.to_string(),
        format!("{ORIGIN}:2:1: object: missing field `mass`")
    );
}

#[test]
fn an_unreadable_file_names_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("absent.toml");
    let error = Scenario::from_file(&path).unwrap_err();
    assert!(matches!(error, ScenarioError::Read { .. }));
    assert!(error.to_string().starts_with(&path.display().to_string()));
}

#[test]
fn a_human_table_gives_the_simulated_human_its_own_gains() {
    let without = Scenario::from_str(BASE, ORIGIN).unwrap();
    assert_eq!(
        without.human, None,
        "a v1 file without [human] keeps loading as before"
    );
    let text = format!("{BASE}[human]\nstiffness = [350.0, 350.0, 10.5]\nload_share = 0.5\n");
    let scenario = Scenario::from_str(&text, ORIGIN).unwrap();
    let human = scenario.human.unwrap();
    assert_eq!(
        [human.stiffness.x, human.stiffness.z, human.stiffness.phi],
        [350.0, 350.0, 10.5]
    );
    assert_eq!(
        human.damping, scenario.partner.damping,
        "a key left out is [partner]'s"
    );
    assert_eq!(human.load_share, 0.5);
    assert_eq!(
        scenario.partner, without.partner,
        "the planner's model is unchanged"
    );
    assert_eq!(
        [human.max_force_n, human.max_torque_nm],
        [scenario.partner.max_force_n, scenario.partner.max_torque_nm],
        "bounds left out are [partner]'s"
    );
    let weaker = format!("{BASE}[human]\nmax_force_n = 150.0\nmax_torque_nm = 12.0\n");
    let human = Scenario::from_str(&weaker, ORIGIN).unwrap().human.unwrap();
    assert_eq!([human.max_force_n, human.max_torque_nm], [150.0, 12.0]);
}

/// The partner's strength: a person's by default (the model crate's numbers), the file's
/// where it gives them, and `inf` for the paper's unbounded eq. 27.
#[test]
fn the_partner_is_as_strong_as_a_person_unless_the_file_says_otherwise() {
    let base = Scenario::from_str(BASE, ORIGIN).unwrap();
    assert_eq!(
        [base.partner.max_force_n, base.partner.max_torque_nm],
        [
            dcm_model::PERSON_MAX_FORCE_N,
            dcm_model::PERSON_MAX_TORQUE_NM
        ]
    );
    assert_eq!(
        [base.partner.max_force_n, base.partner.max_torque_nm],
        [250.0, 29.0]
    );
    let text = edited("[sim]", "max_force_n = 400.0\nmax_torque_nm = inf\n[sim]");
    let strong = Scenario::from_str(&text, ORIGIN).unwrap();
    assert_eq!(strong.partner.max_force_n, 400.0);
    assert_eq!(strong.partner.max_torque_nm, f64::INFINITY);
}

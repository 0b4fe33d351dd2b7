//! End to end: `hil plan`, as a user runs it, on the paper's 90 deg box task: its exit status,
//! its JSON (a continuous plan that ends at the goal) and its SVG (well-formed, one band per
//! swing phase); a bad scenario path; `hil SCENARIO` still doing the smoke run; and a task that lifts the object as it turns.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use quick_xml::events::Event;
use serde_json::Value;

/// The box task's goal (scenarios/box_90deg.toml) and the scenario's default success band.
const GOAL: [f64; 3] = [0.0, 1.13, 90.0];
const ORIENTATION_TOL_DEG: f64 = 5.0;
const POSITION_TOL_M: f64 = 0.05;
/// A segment starts from the previous one's last knot: no jump beyond rounding.
const JOIN_TOL: f64 = 1e-9;

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
}

fn hil(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hil"))
        .args(args)
        .output()
        .expect("hil runs")
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Object pose, velocity and both hands' points and phases of a knot, for comparisons.
fn knot_state(knot: &Value) -> (Vec<f64>, Vec<String>) {
    let mut values = Vec::new();
    for key in ["pose", "velocity"] {
        for c in ["x", "z", "phi"] {
            values.push(num(&knot[key][c]));
        }
    }
    let mut phases = Vec::new();
    for hand in ["left", "right"] {
        values.extend(knot[hand]["point"].as_array().unwrap().iter().map(num));
        phases.push(knot[hand]["phase"].as_str().unwrap().to_owned());
    }
    (values, phases)
}

/// Maximal runs of knots in which `hand` swings.
fn swing_runs(knots: &[Value], hand: &str) -> usize {
    let swinging: Vec<bool> = knots
        .iter()
        .map(|k| k[hand]["phase"].as_str() == Some("swing"))
        .collect();
    swinging
        .iter()
        .enumerate()
        .filter(|&(i, &s)| s && (i == 0 || !swinging[i - 1]))
        .count()
}

/// Parses `svg` to the end (failing on malformed XML) and counts `<rect>`s by class.
fn svg_rects(svg: &str) -> (String, std::collections::BTreeMap<String, usize>) {
    let mut reader = quick_xml::Reader::from_str(svg);
    let mut root = None;
    let mut classes = std::collections::BTreeMap::new();
    loop {
        match reader.read_event() {
            Err(e) => panic!("malformed SVG at {}: {e}", reader.buffer_position()),
            Ok(Event::Eof) => break,
            Ok(Event::Start(e)) | Ok(Event::Empty(e)) => {
                let name = String::from_utf8(e.name().as_ref().to_vec()).unwrap();
                root.get_or_insert_with(|| name.clone());
                if name == "rect" {
                    for attr in e.attributes() {
                        let attr = attr.expect("well-formed attribute");
                        if attr.key.as_ref() == b"class" {
                            let value = attr.unescape_value().unwrap().into_owned();
                            for class in value.split_whitespace() {
                                *classes.entry(class.to_owned()).or_insert(0) += 1;
                            }
                        }
                    }
                }
            }
            Ok(_) => {}
        }
    }
    (root.expect("an element"), classes)
}

/// `hil plan SCENARIO --json --plot` in a temporary directory: exit code, stdout, the JSON and
/// the SVG text.
fn plan_with_outputs(name: &str) -> (Option<i32>, String, Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let (json_path, svg_path) = (dir.path().join("plan.json"), dir.path().join("plan.svg"));
    let out = hil(&[
        "plan".as_ref(),
        scenario(name).as_os_str(),
        "--json".as_ref(),
        json_path.as_os_str(),
        "--plot".as_ref(),
        svg_path.as_os_str(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let json = std::fs::read_to_string(&json_path)
        .unwrap_or_else(|e| panic!("no JSON ({e}): {stdout}\n{stderr}"));
    let svg = std::fs::read_to_string(&svg_path).expect("the SVG is written");
    (
        out.status.code(),
        stdout,
        serde_json::from_str(&json).expect("the JSON parses"),
        svg,
    )
}

/// Consecutive segment plans join without a jump in object pose, velocity or hand position or a
/// change of a hand's phase, and the joined plan is the segments end to end.
fn assert_continuous(run: &Value) {
    let knots = run["plan"]["knots"].as_array().expect("plan knots");
    let segments = run["segments"].as_array().expect("segments");
    assert!(!segments.is_empty());
    for pair in segments.windows(2) {
        let a = pair[0]["plan"]["knots"].as_array().unwrap();
        let b = pair[1]["plan"]["knots"].as_array().unwrap();
        let ((va, pa), (vb, pb)) = (knot_state(a.last().unwrap()), knot_state(&b[0]));
        let jump = va
            .iter()
            .zip(&vb)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(
            jump <= JOIN_TOL,
            "segment {} -> {}: jump {jump:e}",
            pair[0]["index"],
            pair[1]["index"]
        );
        assert_eq!(pa, pb, "a hand changes phase at a segment boundary");
        assert!((num(&pair[0]["end_s"]) - num(&pair[1]["start_s"])).abs() <= JOIN_TOL);
    }
    let joined_t = num(&knots.last().unwrap()["t"]);
    let segments_t = num(&segments.last().unwrap()["end_s"]);
    assert!(
        (joined_t - segments_t).abs() <= 1e-9,
        "{joined_t} vs {segments_t}"
    );
    let knot_sum: usize = segments
        .iter()
        .map(|s| s["plan"]["knots"].as_array().unwrap().len() - 1)
        .sum();
    assert_eq!(knots.len(), knot_sum + 1);
}

/// The SVG is well-formed, has one band per swing phase of each hand, one frame per failed
/// segment, axis labels and a legend. Returns the swing phases `(left, right)`.
fn assert_plot_matches(run: &Value, svg: &str) -> (usize, usize) {
    let knots = run["plan"]["knots"].as_array().unwrap();
    let (root, rects) = svg_rects(svg);
    assert_eq!(root, "svg");
    let bands = |class: &str| rects.get(class).copied().unwrap_or(0);
    let (left, right) = (swing_runs(knots, "left"), swing_runs(knots, "right"));
    assert_eq!(bands("swing-left"), left);
    assert_eq!(bands("swing-right"), right);
    let failed = run["segments"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["converged"] != true || s["verified"] != true)
        .count();
    assert_eq!(bands("fallback"), failed);
    for label in [
        "time t [s]",
        "object orientation",
        "outer-level path",
        "optimized",
    ] {
        assert!(svg.contains(label), "no '{label}' in the plot");
    }
    (left, right)
}

#[test]
fn plan_box_90deg_writes_a_continuous_plan_to_the_goal_and_its_plot() {
    let (code, stdout, run, svg) = plan_with_outputs("box_90deg.toml");
    assert_eq!(code, Some(0), "{stdout}");
    assert!(stdout.contains("regrasps") && stdout.contains("first segment"));
    let last = run["plan"]["knots"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()
        .clone();
    let end = [
        num(&last["pose"]["x"]),
        num(&last["pose"]["z"]),
        num(&last["pose"]["phi"]).to_degrees(),
    ];
    assert!(
        (end[2] - GOAL[2]).abs() <= ORIENTATION_TOL_DEG
            && (end[0] - GOAL[0]).hypot(end[1] - GOAL[1]) <= POSITION_TOL_M,
        "plan ends at {end:?}"
    );
    for s in run["segments"].as_array().unwrap() {
        assert_eq!(s["converged"], true, "{}", s["fallback_reason"]);
        assert_eq!(s["verified"], true);
    }
    assert_continuous(&run);
    assert_plot_matches(&run, &svg);
}

#[test]
fn plan_with_a_passive_partner_regrasps_and_every_segment_converges() {
    let (code, stdout, run, svg) = plan_with_outputs("box_passive_partner.toml");
    let all_good = run["success"] == true;
    let segments_good = run["segments"]
        .as_array()
        .unwrap()
        .iter()
        .all(|s| s["converged"] == true && s["verified"] == true);
    assert_eq!(all_good, segments_good && run["reaches_goal"] == true);
    assert_eq!(code, Some(if all_good { 0 } else { 1 }), "{stdout}");
    // With the scenario's phase bounds taken as the segments' total (7 s for 12 intervals),
    // one rotation re-integrated 1.7 cm off and fell back; the planner's 3 s keeps all.
    assert!(all_good, "{stdout}");
    assert_continuous(&run);
    let (left, right) = assert_plot_matches(&run, &svg);
    // Regrasps happen here, so the band count above is tested on real swing phases.
    assert!(left + right >= 1, "no swing phase: {stdout}");
    assert_eq!(left + right, run["regrasps"].as_array().unwrap().len());
}

#[test]
fn plan_of_a_missing_file_fails_with_one_line_naming_it() {
    let out = hil(&["plan".as_ref(), "no/such/scenario_x.toml".as_ref()]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("no/such/scenario_x.toml"), "{stderr}");
}

#[test]
fn plan_refuses_a_directory_as_output_and_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = hil(&[
        "plan".as_ref(),
        scenario("box_90deg.toml").as_os_str(),
        "--plot".as_ref(),
        dir.path().as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&dir.path().display().to_string()) && stderr.contains("directory"),
        "{stderr}"
    );
}

#[test]
fn plan_carries_the_goal_translation_as_well_as_the_rotation() {
    // scenarios/parallelogram_60deg.toml lifts the object 0.1 m while it turns 60 deg; the
    // outer level plans orientation only, so the lift must come from the inner level.
    let (code, stdout, run, _) = plan_with_outputs("parallelogram_60deg.toml");
    assert_eq!(code, Some(0), "{stdout}");
    let knots = run["plan"]["knots"].as_array().unwrap();
    let (first, last) = (&knots[0]["pose"], &knots[knots.len() - 1]["pose"]);
    let lift = num(&last["z"]) - num(&first["z"]);
    // HOLM's goal band is 1 cm per coordinate (dcm_holm::GoalTolerance::default()).
    assert!((lift - 0.1).abs() <= 0.01 + 1e-9, "lifted {lift} m");
    assert!(num(&last["x"]).abs() <= 0.01 + 1e-9, "{}", last["x"]);
}

#[test]
fn plan_follows_a_partner_who_leads_the_rotation() {
    // scenarios/spline_oval_90deg.toml: the partner pulls toward 90 deg with K_phi = 15 N m/rad.
    // Through both-hands nodes that torque turns the object and is no load for the outer level.
    let (code, stdout, run, _) = plan_with_outputs("spline_oval_90deg.toml");
    assert_eq!(code, Some(0), "{stdout}");
    assert_eq!(run["success"], true, "{stdout}");
    for s in run["segments"].as_array().unwrap() {
        assert_eq!(s["converged"], true, "{}", s["fallback_reason"]);
        assert_eq!(s["verified"], true);
    }
    assert_continuous(&run);
    // Built once before planning, as at the planner's start-up.
    assert!(num(&run["build_s"]) > 0.0, "{}", run["build_s"]);
    assert!(num(&run["first_segment_s"]) <= num(&run["full_path_s"]));
}

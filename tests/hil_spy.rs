//! `hil spy --once`: listening while a log is replayed onto its URL, it lists every channel with
//! its type from the fingerprint, the log's count, a rate near the recorded one, and the last
//! message's key fields.

mod support;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::Duration;

use support::{made_up_log, private_url};

#[test]
fn spy_once_lists_a_replayed_logs_channels_with_types_and_counts() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("made_up.lcm");
    let counts = made_up_log(&log, 1.0);
    let url = private_url();
    let mut spy = Command::new(env!("CARGO_BIN_EXE_hil"))
        .args(["spy", "--once", "--seconds", "5", "--lcm-url", &url])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // It says so once it listens.
    let mut first = String::new();
    BufReader::new(spy.stderr.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with(&format!("listening on {url}")), "{first}");
    let replayed = Command::new(env!("CARGO_BIN_EXE_hil"))
        .arg("replay")
        .arg(&log)
        .args(["--lcm-url", &url])
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(replayed.success());
    let output = support::output_within(spy, Duration::from_secs(30));
    assert!(output.status.success(), "{output:?}");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert!(
        lines[0].starts_with("channel") && lines[0].contains("rate Hz"),
        "{stdout}"
    );
    let types = [
        ("DCM_PLAN", "dcm.dcm_plan_t"),
        ("HIL_EVENT", "dcm.hil_event_t"),
        ("HIL_STOP", "dcm.hil_stop_t"),
        ("IK_STATUS", "dcm.ik_status_t"),
        ("OBJECT_STATE", "dcm.object_state_t"),
        ("PARTNER_INTENT", "dcm.partner_intent_t"),
        ("PARTNER_WRENCH", "dcm.partner_wrench_t"),
        ("PLANNER_STATUS", "dcm.planner_status_t"),
        ("ROBOT_COMMAND", "dcm.robot_command_t"),
        ("ROBOT_STATE", "dcm.robot_state_t"),
        // Five bytes: no fingerprint.
        ("OTHER", "-"),
    ];
    assert_eq!(types.len(), counts.len());
    for (channel, type_name) in types {
        let line = lines
            .iter()
            .find(|l| l.split_whitespace().next() == Some(channel))
            .unwrap_or_else(|| panic!("no {channel} in {stdout}"));
        let words: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(words[1], type_name, "{line}");
        assert_eq!(words[2].parse::<u64>().unwrap(), counts[channel], "{line}");
    }
    let line = |channel: &str| {
        *lines
            .iter()
            .find(|l| l.starts_with(&format!("{channel} ")))
            .unwrap()
    };
    // 100 Hz recorded, played at its timing.
    let state = line("OBJECT_STATE");
    let rate: f64 = state.split_whitespace().nth(3).unwrap().parse().unwrap();
    assert!((50.0..200.0).contains(&rate), "{state}");
    assert!(
        state.contains("t 0.990 s") && state.contains("contacts 3/2"),
        "{state}"
    );
    assert!(
        line("DCM_PLAN").contains("plan 0: 2 segments, the last"),
        "{stdout}"
    );
    assert!(line("HIL_STOP").ends_with("t 1.000 s, made up"), "{stdout}");
    assert!(
        line("IK_STATUS")
            .contains("plan 0, track, palm errors 1.0/2.0 mm, OUT OF REACH, lift at limit"),
        "{stdout}"
    );
}

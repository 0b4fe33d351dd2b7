//! `hil replay FILE`: a log played onto a URL of the test's own arrives there whole, every
//! channel with as many messages as the log holds (within the channel filter), at the recorded
//! timing scaled by the speed.

mod support;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use support::{channel_counter, made_up_log, private_url};

/// Plays `log` with `args` onto a URL of its own; returns what was heard there per channel, what
/// `hil replay` printed and how long it took.
fn replay(log: &Path, args: &[&str]) -> (BTreeMap<String, u64>, Output, Duration) {
    let url = private_url();
    let mut lcm = dcm_msgs::Transport::open(&url).unwrap();
    let heard = channel_counter(&mut lcm);
    let begun = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_hil"))
        .arg("replay")
        .arg(log)
        .args(["--lcm-url", &url])
        .args(args)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = begun + Duration::from_secs(60);
    // Listen while it plays, then until nothing more comes.
    let took = loop {
        lcm.handle_timeout(Duration::from_millis(100)).unwrap();
        if child.try_wait().unwrap().is_some() {
            break begun.elapsed();
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the replay did not end");
        }
    };
    while lcm.handle_timeout(Duration::from_millis(300)).unwrap() {}
    let output = child.wait_with_output().unwrap();
    let heard = heard.borrow().clone();
    (heard, output, took)
}

/// The per-channel lines `hil replay` printed.
fn printed(output: &Output) -> BTreeMap<String, u64> {
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .skip(1)
        .map(|line| {
            let mut words = line.split_whitespace();
            let channel = words.next().unwrap().to_owned();
            (channel, words.next().unwrap().parse().unwrap())
        })
        .collect()
}

#[test]
fn a_replayed_log_arrives_whole_at_its_scaled_timing() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("made_up.lcm");
    let counts = made_up_log(&log, 2.0);
    let (heard, output, took) = replay(&log, &["--speed", "2"]);
    assert!(output.status.success(), "{output:?}");
    assert_eq!(heard, counts, "{output:?}");
    assert_eq!(printed(&output), counts, "{output:?}");
    // 2 s recorded at twice the speed.
    assert!(took >= Duration::from_secs(1), "{took:?}");
    assert!(took < Duration::from_secs(10), "{took:?}");
}

#[test]
fn the_channel_filter_plays_only_the_channels_it_matches() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("made_up.lcm");
    let mut counts = made_up_log(&log, 1.0);
    let total: u64 = counts.values().sum();
    counts.retain(|channel, _| channel == "OBJECT_STATE" || channel.starts_with("HIL_"));
    let (heard, output, _) = replay(&log, &["--speed", "4", "--channels", "OBJECT_STATE|HIL_.*"]);
    assert!(output.status.success(), "{output:?}");
    assert_eq!(heard, counts, "{output:?}");
    assert_eq!(printed(&output), counts, "{output:?}");
    let left_out = total - counts.values().sum::<u64>();
    let first = String::from_utf8_lossy(&output.stdout)
        .lines()
        .next()
        .unwrap()
        .to_owned();
    assert!(
        first.contains(&format!("{left_out} left out by the channel filter")),
        "{first}"
    );
}

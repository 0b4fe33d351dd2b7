//! Playing an LCM log ([`crate::lcm_log`]) back onto LCM (`hil replay`), as `lcm-logplayer`
//! does: every event's message published on its channel, in the log's order, at the recorded
//! timing scaled by a speed.
//!
//! The contract: the first event played goes out at once; each later one when the wall time
//! since then has reached its timestamp's distance from the first's divided by the speed (an
//! event stamped earlier than the one before goes out at once). Only events whose whole channel
//! name the channel filter matches are played (a regular expression, as LCM's subscriptions
//! take them); the others are counted as skipped and do not delay playback. An interrupt stops
//! playback between two events. A log that ends inside an event plays every whole event before
//! it; the cut is reported with the counts, as is any corrupt event that ends the log early.

use std::collections::BTreeMap;
use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use dcm_msgs::{Transport, TransportError};
use regex::Regex;

use crate::lcm_log::{LogError, LogReader};

/// The longest single sleep, so that an interrupt is noticed soon.
const NAP: Duration = Duration::from_millis(50);

/// How to play a log.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// Playback speed over the recorded timing, > 0; infinity plays as fast as possible.
    pub speed: f64,
    /// Play only the channels this matches, whole names; `None`: every channel.
    pub channels: Option<Regex>,
}

impl ReplayOptions {
    /// Options at `speed` for the channels `pattern` matches (whole names).
    pub fn new(speed: f64, pattern: Option<&str>) -> Result<Self, ReplayError> {
        if speed.is_nan() || speed <= 0.0 {
            return Err(ReplayError::Speed(speed));
        }
        let channels = pattern
            .map(|p| Regex::new(&format!("^(?:{p})$")))
            .transpose()?;
        Ok(Self { speed, channels })
    }

    fn plays(&self, channel: &str) -> bool {
        self.channels.as_ref().is_none_or(|re| re.is_match(channel))
    }
}

/// A log could not be played.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("the speed {0} is not a positive number")]
    Speed(f64),
    #[error("the channel filter")]
    Channels(#[from] regex::Error),
    #[error("publishing on {channel}")]
    Publish {
        channel: String,
        #[source]
        source: TransportError,
    },
}

/// What a replay did.
#[derive(Debug, Default)]
pub struct ReplaySummary {
    /// Messages played per channel.
    pub played: BTreeMap<String, u64>,
    /// Events the channel filter left out.
    pub skipped: u64,
    /// Bytes of the log that were no event (see [`LogReader::skipped_bytes`]).
    pub skipped_bytes: u64,
    /// Recorded time from the first event played to the last (s).
    pub span_s: f64,
    /// Wall time the playback took (s).
    pub wall_s: f64,
    /// Playback stopped on an interrupt.
    pub interrupted: bool,
    /// What ended the log before its end: a cut or a corrupt event, after which nothing played.
    pub ended_early: Option<LogError>,
}

impl ReplaySummary {
    /// Messages played on all channels.
    pub fn total(&self) -> u64 {
        self.played.values().sum()
    }
}

/// Plays `log` onto `lcm` as `options` say until its end or until `interrupted` is set.
pub fn replay<R: Read>(
    mut log: LogReader<R>,
    lcm: &Transport,
    options: &ReplayOptions,
    interrupted: &AtomicBool,
) -> Result<ReplaySummary, ReplayError> {
    let mut summary = ReplaySummary::default();
    let begun = Instant::now();
    // The first played event's timestamp (µs) and the last one's.
    let mut first: Option<i64> = None;
    let mut last = 0;
    for event in log.by_ref() {
        if interrupted.load(Ordering::SeqCst) {
            summary.interrupted = true;
            break;
        }
        let event = match event {
            Ok(event) => event,
            Err(e) => {
                summary.ended_early = Some(e);
                break;
            }
        };
        if !options.plays(&event.channel) {
            summary.skipped += 1;
            continue;
        }
        let t0 = *first.get_or_insert(event.timestamp_us);
        let offset_s = (event.timestamp_us - t0) as f64 * 1e-6 / options.speed;
        if offset_s > 0.0 {
            let due = begun + Duration::from_secs_f64(offset_s);
            while let Some(wait) = due.checked_duration_since(Instant::now()) {
                if interrupted.load(Ordering::SeqCst) || wait.is_zero() {
                    break;
                }
                std::thread::sleep(wait.min(NAP));
            }
            if interrupted.load(Ordering::SeqCst) {
                summary.interrupted = true;
                break;
            }
        }
        lcm.publish_bytes(&event.channel, &event.data)
            .map_err(|source| ReplayError::Publish {
                channel: event.channel.clone(),
                source,
            })?;
        last = event.timestamp_us;
        *summary.played.entry(event.channel).or_default() += 1;
    }
    summary.skipped_bytes = log.skipped_bytes();
    summary.span_s = first.map_or(0.0, |t0| (last - t0).max(0) as f64 * 1e-6);
    summary.wall_s = begun.elapsed().as_secs_f64();
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcm_log::LogWriter;
    use std::cell::RefCell;
    use std::rc::Rc;

    fn log(events: &[(i64, &str)]) -> Vec<u8> {
        let mut log = LogWriter::new(Vec::new());
        for (t, channel) in events {
            log.write(*t, channel, channel.as_bytes()).unwrap();
        }
        log.into_inner()
    }

    /// Plays `bytes` onto memq and returns what was heard, in order, with the summary.
    fn play(bytes: &[u8], options: &ReplayOptions) -> (Vec<String>, ReplaySummary) {
        let mut lcm = Transport::open("memq://").unwrap();
        let heard: Rc<RefCell<Vec<String>>> = Rc::default();
        let sink = Rc::clone(&heard);
        lcm.subscribe_raw(".*", move |m| {
            assert_eq!(m.channel.as_bytes(), m.data);
            sink.borrow_mut().push(m.channel.to_owned());
        })
        .unwrap();
        let summary = replay(
            LogReader::new(bytes),
            &lcm,
            options,
            &AtomicBool::new(false),
        )
        .unwrap();
        while lcm.handle_timeout(Duration::from_millis(10)).unwrap() {}
        let heard = heard.borrow().clone();
        (heard, summary)
    }

    #[test]
    fn the_filter_matches_whole_channel_names_and_skipped_events_cost_no_time() {
        let bytes = log(&[
            (0, "A"),
            (1_000_000, "AB"),
            (1_000_100, "B"),
            (5_000_000, "AB"),
        ]);
        let options = ReplayOptions::new(1.0, Some("A|B")).unwrap();
        let (heard, summary) = play(&bytes, &options);
        assert_eq!(heard, ["A", "B"]);
        assert_eq!(summary.skipped, 2);
        assert_eq!(summary.total(), 2);
        assert!((summary.span_s - 1.0001).abs() < 1e-9, "{summary:?}");
        // B is due 1 s after A.
        assert!(summary.wall_s >= 1.0, "{summary:?}");
        assert!(summary.wall_s < 3.0, "{summary:?}");
    }

    #[test]
    fn speed_scales_the_recorded_timing() {
        let bytes = log(&[(0, "A"), (400_000, "A"), (800_000, "B")]);
        let (heard, summary) = play(&bytes, &ReplayOptions::new(4.0, None).unwrap());
        assert_eq!(heard, ["A", "A", "B"]);
        assert_eq!(summary.played.get("A"), Some(&2));
        assert!(summary.wall_s >= 0.2 && summary.wall_s < 0.6, "{summary:?}");
        let (_, fast) = play(&bytes, &ReplayOptions::new(f64::INFINITY, None).unwrap());
        assert!(fast.wall_s < 0.1, "{fast:?}");
    }

    #[test]
    fn a_cut_log_plays_its_whole_events_and_says_so() {
        let bytes = log(&[(0, "A"), (1, "B")]);
        let (heard, summary) = play(
            &bytes[..bytes.len() - 1],
            &ReplayOptions::new(1.0, None).unwrap(),
        );
        assert_eq!(heard, ["A"]);
        assert!(matches!(
            summary.ended_early,
            Some(LogError::Truncated { .. })
        ));
    }

    #[test]
    fn bad_speeds_and_filters_are_refused() {
        for speed in [0.0, -1.0, f64::NAN] {
            assert!(matches!(
                ReplayOptions::new(speed, None),
                Err(ReplayError::Speed(_))
            ));
        }
        assert!(matches!(
            ReplayOptions::new(1.0, Some("(")),
            Err(ReplayError::Channels(_))
        ));
    }
}

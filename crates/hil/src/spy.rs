//! What `hil spy` shows of an LCM network, for machines without Java (`lcm-spy`) or a display:
//! per channel the message type, the count, the rate, the jitter and the last message's key
//! fields.
//!
//! - **Type**: the first 8 bytes of a message are its type's fingerprint (big-endian), matched
//!   against the project's types (`dcm_msgs`); another fingerprint shows as `unknown` with it
//!   (liblcm's own `LCM_SELF_TEST` messages among them), fewer than 8 bytes as `-`.
//! - **Rate** and **jitter**: over the arrivals of the last [`Spy::window`] of wall time, the
//!   rate is the arrivals less one over the time from the first to the last (Hz), the jitter the
//!   standard deviation of the intervals between two arrivals (ms); `-` with fewer than two
//!   (three for the jitter) in the window.
//! - **Last**: the newest message decoded with its type and its key fields put in words (times
//!   are the message's `utime`, simulated time); `malformed` when it does not decode.
//!
//! Nothing here draws: [`Spy::table`] gives the lines that `hil spy` prints once or refreshes
//! ([`crate::watch`]).

use std::cell::RefCell;
use std::collections::{BTreeMap, VecDeque};
use std::fmt::Write;
use std::rc::Rc;
use std::time::{Duration, Instant};

use dcm_msgs::{
    DcmPlan, DecodeError, HilEvent, HilStop, IkStatus, LcmType, ObjectState, PartnerEstimate,
    PartnerIntent, PartnerWrench, PlannerStatus, Received, RobotCommand, RobotState, Transport,
    TransportError,
};

/// One of the project's types: its name, fingerprint and key fields.
struct Known {
    type_name: &'static str,
    fingerprint: u64,
    describe: fn(&[u8]) -> Result<String, DecodeError>,
}

/// A type's key fields in words.
trait KeyFields {
    fn key_fields(&self) -> String;
}

fn describe<M: LcmType + KeyFields>(bytes: &[u8]) -> Result<String, DecodeError> {
    dcm_msgs::decode::<M>(bytes).map(|m| m.key_fields())
}

fn known<M: LcmType + KeyFields>() -> Known {
    Known {
        type_name: M::TYPE_NAME,
        fingerprint: M::FINGERPRINT,
        describe: describe::<M>,
    }
}

/// The project's types that travel on channels.
fn known_types() -> [Known; 11] {
    [
        known::<ObjectState>(),
        known::<RobotState>(),
        known::<RobotCommand>(),
        known::<IkStatus>(),
        known::<PartnerWrench>(),
        known::<PartnerIntent>(),
        known::<PartnerEstimate>(),
        known::<DcmPlan>(),
        known::<PlannerStatus>(),
        known::<HilEvent>(),
        known::<HilStop>(),
    ]
}

/// Simulated seconds of a `utime`.
fn seconds(utime: i64) -> f64 {
    utime as f64 * 1e-6
}

impl KeyFields for ObjectState {
    fn key_fields(&self) -> String {
        format!(
            "t {:.3} s, x {:.3} m, z {:.3} m, phi {:.1} deg, contacts {}/{}",
            seconds(self.utime),
            self.x,
            self.z,
            self.phi.to_degrees(),
            self.contact_count[0],
            self.contact_count[1]
        )
    }
}

impl KeyFields for RobotState {
    fn key_fields(&self) -> String {
        format!("t {:.3} s, {} joints", seconds(self.utime), self.num_joints)
    }
}

impl KeyFields for RobotCommand {
    fn key_fields(&self) -> String {
        format!(
            "t {:.3} s, plan {}, {} joints",
            seconds(self.utime),
            self.plan_id,
            self.num_joints
        )
    }
}

impl KeyFields for IkStatus {
    fn key_fields(&self) -> String {
        let mode = match self.mode {
            0 => "hold",
            1 => "grasp",
            2 => "track",
            _ => "mode?",
        };
        let mm = self.position_error.map(|e| e * 1e3);
        let mut text = format!(
            "t {:.3} s, plan {}, {mode}, palm errors {:.1}/{:.1} mm",
            seconds(self.utime),
            self.plan_id,
            mm[0],
            mm[1]
        );
        if self.out_of_reach != 0 {
            text += ", OUT OF REACH";
        }
        if self.num_joints_at_limit > 0 {
            text += &format!(", {} at limit", self.joints_at_limit.join(" "));
        }
        text
    }
}

impl KeyFields for PartnerWrench {
    fn key_fields(&self) -> String {
        format!(
            "t {:.3} s, fx {:.1} N, fz {:.1} N, torque {:.2} N m",
            seconds(self.utime),
            self.force_x,
            self.force_z,
            self.torque
        )
    }
}

impl KeyFields for PartnerIntent {
    fn key_fields(&self) -> String {
        format!(
            "since {:.3} s, goal x {:.3} m, z {:.3} m, phi {:.1} deg, load share {:.2}",
            seconds(self.utime),
            self.goal_pose[0],
            self.goal_pose[1],
            self.goal_pose[2].to_degrees(),
            self.load_share
        )
    }
}

impl KeyFields for PartnerEstimate {
    fn key_fields(&self) -> String {
        let phi = match crate::sensed_intent::estimated_goal_phi(self) {
            Some(goal) => format!("goal phi {:.1} deg", goal.to_degrees()),
            None => {
                let words = ["unknown", "leading", "follower", "saturated"];
                let mode = usize::try_from(self.mode[2])
                    .ok()
                    .and_then(|m| words.get(m));
                format!("phi {}", mode.unwrap_or(&"mode?"))
            }
        };
        format!(
            "at {:.3} s, {phi}, tau {:.2} N m, K_phi {:.1}",
            seconds(self.utime),
            self.wrench[2],
            self.stiffness[2]
        )
    }
}

impl KeyFields for DcmPlan {
    fn key_fields(&self) -> String {
        let n = self.segment + 1;
        let plural = if n == 1 { "" } else { "s" };
        let segments = if self.last != 0 {
            format!("{n} segment{plural}, the last")
        } else {
            format!("{n} segment{plural} so far")
        };
        format!(
            "plan {}: {segments}; {} {}, {} knots, {}, takes over at {:.3} s",
            self.plan_id,
            self.kind,
            self.hand,
            self.num_knots,
            if self.converged != 0 {
                "converged"
            } else {
                "FALLBACK"
            },
            seconds(self.takeover_utime)
        )
    }
}

impl KeyFields for PlannerStatus {
    fn key_fields(&self) -> String {
        format!("t {:.3} s, plan {}", seconds(self.utime), self.plan_id)
    }
}

impl KeyFields for HilEvent {
    fn key_fields(&self) -> String {
        format!(
            "t {:.3} s, {} {}: {}",
            seconds(self.utime),
            self.source,
            self.kind,
            self.message
        )
    }
}

impl KeyFields for HilStop {
    fn key_fields(&self) -> String {
        format!("t {:.3} s, {}", seconds(self.utime), self.reason)
    }
}

/// What has been heard on one channel.
#[derive(Debug)]
struct ChannelStats {
    count: u64,
    /// Arrivals within the window, oldest first.
    arrivals: VecDeque<Instant>,
    /// The newest message's bytes.
    last: Vec<u8>,
}

/// One channel's line of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub channel: String,
    /// The type's name (`package.name`), `unknown 0x...` or `-`.
    pub type_name: String,
    pub count: u64,
    /// Hz; `None` with fewer than two arrivals in the window.
    pub rate_hz: Option<f64>,
    /// Standard deviation of the intervals (ms); `None` with fewer than three arrivals.
    pub jitter_ms: Option<f64>,
    /// The newest message's key fields.
    pub last: String,
}

/// Statistics of every channel heard.
#[derive(Debug)]
pub struct Spy {
    window: Duration,
    channels: BTreeMap<String, ChannelStats>,
}

impl Spy {
    /// A spy whose rates and jitters are over the last `window` of wall time.
    pub fn new(window: Duration) -> Self {
        Self {
            window,
            channels: BTreeMap::new(),
        }
    }

    /// The window of the rates and jitters.
    pub fn window(&self) -> Duration {
        self.window
    }

    /// A spy on every channel of `lcm` (see [`Spy::new`]), fed as the transport dispatches.
    pub fn subscribe(
        lcm: &mut Transport,
        window: Duration,
    ) -> Result<Rc<RefCell<Spy>>, TransportError> {
        let spy = Rc::new(RefCell::new(Spy::new(window)));
        let sink = Rc::clone(&spy);
        let id = lcm.subscribe_raw(".*", move |m: Received<'_>| {
            sink.borrow_mut().heard(m.channel, m.data, Instant::now())
        })?;
        // Every message counted while the terminal is drawn.
        lcm.set_queue_capacity(id, dcm_msgs::DEEP_QUEUE)?;
        Ok(spy)
    }

    /// Takes one message that arrived at `at`.
    pub fn heard(&mut self, channel: &str, data: &[u8], at: Instant) {
        let stats = match self.channels.get_mut(channel) {
            Some(stats) => stats,
            None => self
                .channels
                .entry(channel.to_owned())
                .or_insert_with(|| ChannelStats {
                    count: 0,
                    arrivals: VecDeque::new(),
                    last: Vec::new(),
                }),
        };
        stats.count += 1;
        stats.arrivals.push_back(at);
        while stats
            .arrivals
            .front()
            .is_some_and(|t| at.duration_since(*t) > self.window)
        {
            stats.arrivals.pop_front();
        }
        stats.last.clear();
        stats.last.extend_from_slice(data);
    }

    /// Every channel's line, by channel name, as of `now`.
    pub fn rows(&self, now: Instant) -> Vec<Row> {
        let types = known_types();
        self.channels
            .iter()
            .map(|(channel, stats)| {
                let fingerprint = stats
                    .last
                    .get(..8)
                    .map(|b| u64::from_be_bytes(b.try_into().expect("8 bytes")));
                let known = fingerprint.and_then(|f| types.iter().find(|k| k.fingerprint == f));
                let (type_name, last) = match (fingerprint, known) {
                    (_, Some(k)) => (
                        k.type_name.to_owned(),
                        (k.describe)(&stats.last).unwrap_or_else(|e| format!("malformed: {e}")),
                    ),
                    (Some(f), None) => (format!("unknown {f:#018x}"), bytes(&stats.last)),
                    (None, None) => ("-".to_owned(), bytes(&stats.last)),
                };
                let recent: Vec<Instant> = stats
                    .arrivals
                    .iter()
                    .copied()
                    .filter(|t| now.duration_since(*t) <= self.window)
                    .collect();
                let (rate_hz, jitter_ms) = rate_and_jitter(&recent);
                Row {
                    channel: channel.clone(),
                    type_name,
                    count: stats.count,
                    rate_hz,
                    jitter_ms,
                    last,
                }
            })
            .collect()
    }

    /// The table of [`Spy::rows`] as lines (a header first), each cut to `width` characters
    /// when one is given.
    pub fn table(&self, now: Instant, width: Option<usize>) -> Vec<String> {
        let rows = self.rows(now);
        let channel_w = rows
            .iter()
            .map(|r| r.channel.len())
            .max()
            .unwrap_or(0)
            .max(7);
        let type_w = rows
            .iter()
            .map(|r| r.type_name.len())
            .max()
            .unwrap_or(0)
            .max(4);
        let mut lines = vec![format!(
            "{:<channel_w$}  {:<type_w$}  {:>8}  {:>8}  {:>9}  last",
            "channel", "type", "count", "rate Hz", "jitter ms"
        )];
        let optional = |v: Option<f64>, decimals: usize| {
            v.map_or_else(|| "-".to_owned(), |v| format!("{v:.decimals$}"))
        };
        for r in rows {
            lines.push(format!(
                "{:<channel_w$}  {:<type_w$}  {:>8}  {:>8}  {:>9}  {}",
                r.channel,
                r.type_name,
                r.count,
                optional(r.rate_hz, 1),
                optional(r.jitter_ms, 2),
                r.last
            ));
        }
        if let Some(width) = width {
            for line in &mut lines {
                if let Some((cut, _)) = line.char_indices().nth(width) {
                    line.truncate(cut);
                }
            }
        }
        lines
    }
}

/// The first bytes of a message that is none of the project's, in hex.
fn bytes(data: &[u8]) -> String {
    let mut out = format!("{} bytes:", data.len());
    for b in data.iter().take(12) {
        let _ = write!(out, " {b:02x}");
    }
    if data.len() > 12 {
        out.push_str(" ...");
    }
    out
}

/// The rate (Hz) and the jitter (ms) of arrivals in order.
fn rate_and_jitter(arrivals: &[Instant]) -> (Option<f64>, Option<f64>) {
    let (Some(first), Some(last)) = (arrivals.first(), arrivals.last()) else {
        return (None, None);
    };
    let span = last.duration_since(*first).as_secs_f64();
    if arrivals.len() < 2 || span <= 0.0 {
        return (None, None);
    }
    let rate = (arrivals.len() - 1) as f64 / span;
    if arrivals.len() < 3 {
        return (Some(rate), None);
    }
    let intervals: Vec<f64> = arrivals
        .windows(2)
        .map(|w| w[1].duration_since(w[0]).as_secs_f64() * 1e3)
        .collect();
    let mean = intervals.iter().sum::<f64>() / intervals.len() as f64;
    let variance =
        intervals.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / intervals.len() as f64;
    (Some(rate), Some(variance.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_channel_shows_its_type_count_rate_jitter_and_last_message() {
        let mut spy = Spy::new(Duration::from_secs(2));
        let t0 = Instant::now();
        for k in 0..11u32 {
            let state = ObjectState {
                utime: i64::from(k) * 10_000,
                z: 1.13,
                contact_count: [3, 2],
                ..ObjectState::default()
            };
            // Every 10 ms, but the fifth 2 ms late (and the sixth 2 ms early).
            let at = t0 + Duration::from_millis(u64::from(k) * 10 + if k == 5 { 2 } else { 0 });
            spy.heard("OBJECT_STATE", &dcm_msgs::encode(&state).unwrap(), at);
        }
        let rows = spy.rows(t0 + Duration::from_millis(100));
        assert_eq!(rows.len(), 1);
        let r = &rows[0];
        assert_eq!((r.type_name.as_str(), r.count), ("dcm.object_state_t", 11));
        assert!((r.rate_hz.unwrap() - 100.0).abs() < 1e-9, "{r:?}");
        // Intervals 10 ms but one 12 and one 8 out of ten: sqrt(8 / 10) ms.
        assert!((r.jitter_ms.unwrap() - 0.8f64.sqrt()).abs() < 1e-9, "{r:?}");
        assert_eq!(
            r.last,
            "t 0.100 s, x 0.000 m, z 1.130 m, phi 0.0 deg, contacts 3/2"
        );
        // Long after, nothing is recent.
        let later = spy.rows(t0 + Duration::from_secs(10));
        assert_eq!((later[0].rate_hz, later[0].count), (None, 11));
    }

    #[test]
    fn other_bytes_are_unknown_or_malformed() {
        let mut spy = Spy::new(Duration::from_secs(2));
        let now = Instant::now();
        spy.heard("SHORT", &[1, 2, 3], now);
        spy.heard("OTHER", &[0xff; 20], now);
        let mut cut = dcm_msgs::encode(&HilStop {
            utime: 0,
            reason: "over".into(),
        })
        .unwrap();
        cut.pop();
        spy.heard("HIL_STOP", &cut, now);
        let rows = spy.rows(now);
        let by_channel = |c: &str| rows.iter().find(|r| r.channel == c).unwrap();
        assert_eq!(by_channel("SHORT").type_name, "-");
        assert_eq!(by_channel("SHORT").last, "3 bytes: 01 02 03");
        assert_eq!(by_channel("OTHER").type_name, "unknown 0xffffffffffffffff");
        assert_eq!(by_channel("HIL_STOP").type_name, "dcm.hil_stop_t");
        assert!(
            by_channel("HIL_STOP").last.starts_with("malformed"),
            "{rows:?}"
        );
        assert_eq!(by_channel("SHORT").rate_hz, None);
    }

    #[test]
    fn the_table_has_a_header_and_cuts_lines_to_the_width() {
        let mut spy = Spy::new(Duration::from_secs(2));
        let now = Instant::now();
        let plan = DcmPlan {
            plan_id: 2,
            segment: 3,
            last: 1,
            kind: "Cnt&Cnt".into(),
            hand: "-".into(),
            converged: 1,
            ..DcmPlan::default()
        };
        spy.heard("DCM_PLAN", &dcm_msgs::encode(&plan).unwrap(), now);
        let lines = spy.table(now, None);
        assert!(lines[0].starts_with("channel") && lines[0].ends_with("last"));
        assert!(
            lines[1].starts_with("DCM_PLAN  dcm.dcm_plan_t")
                && lines[1].contains("plan 2: 4 segments, the last; Cnt&Cnt -, 0 knots"),
            "{lines:?}"
        );
        assert!(
            spy.table(now, Some(20))
                .iter()
                .all(|l| l.chars().count() <= 20)
        );
    }
}

//! A recorder of every channel of an LCM network into a log file in LCM's own format
//! ([`crate::lcm_log`]), as `lcm-logger` records: each message as received, stamped with
//! liblcm's receive time, in the order the transport dispatched them.
//!
//! The contract: every message the transport dispatches while the recorder is subscribed is
//! written, none dropped; liblcm keeps up to [`dcm_msgs::DEEP_QUEUE`] messages heard and not
//! yet dispatched for it (its default, 30 over all channels, is three control ticks of a run,
//! which a loaded machine's scheduler can outlast, and liblcm drops what comes then); the
//! first write error stops the recording and is kept, for
//! [`Recorder::failed`] and [`Recorder::finish`]; [`Recorder::finish`] unsubscribes, writes out
//! the buffer and syncs the file, so that a caller who calls it on every way out of a run (an
//! interrupt or a fault included) loses nothing that was heard.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use dcm_msgs::{Received, SubscriptionId, Transport, TransportError};

use crate::lcm_log::{LogError, LogWriter};

/// The recorder could not start or write.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("creating the log {path}")]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("writing the log {path}")]
    Write { path: PathBuf, source: LogError },
    #[error(transparent)]
    Transport(#[from] TransportError),
}

/// What has been recorded.
#[derive(Debug, Default)]
struct State {
    log: Option<LogWriter<BufWriter<File>>>,
    counts: BTreeMap<String, u64>,
    error: Option<LogError>,
}

/// Records every channel of one transport into one log file.
#[derive(Debug)]
pub struct Recorder {
    path: PathBuf,
    state: Rc<RefCell<State>>,
    subscription: SubscriptionId,
}

impl Recorder {
    /// Creates the log at `path` and subscribes to every channel of `lcm`.
    pub fn start(lcm: &mut Transport, path: &Path) -> Result<Self, RecordError> {
        let log = LogWriter::create(path).map_err(|source| RecordError::Create {
            path: path.to_owned(),
            source,
        })?;
        let state = Rc::new(RefCell::new(State {
            log: Some(log),
            ..State::default()
        }));
        let sink = Rc::clone(&state);
        let subscription = lcm.subscribe_raw(".*", move |m: Received<'_>| {
            let mut state = sink.borrow_mut();
            let State { log, counts, error } = &mut *state;
            let Some(writer) = log.as_mut().filter(|_| error.is_none()) else {
                return;
            };
            match writer.write(m.recv_utime, m.channel, m.data) {
                Ok(_) => match counts.get_mut(m.channel) {
                    Some(n) => *n += 1,
                    None => {
                        counts.insert(m.channel.to_owned(), 1);
                    }
                },
                Err(e) => *error = Some(e),
            }
        })?;
        lcm.set_queue_capacity(subscription, dcm_msgs::DEEP_QUEUE)?;
        Ok(Self {
            path: path.to_owned(),
            state,
            subscription,
        })
    }

    /// The log file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether a write failed (the recording stopped there).
    pub fn failed(&self) -> bool {
        self.state.borrow().error.is_some()
    }

    /// Stops recording: unsubscribes, writes out the buffer and syncs the file. Returns the
    /// messages recorded per channel, or the first error.
    pub fn finish(self, lcm: &mut Transport) -> Result<BTreeMap<String, u64>, RecordError> {
        lcm.unsubscribe(self.subscription)?;
        let mut state = self.state.borrow_mut();
        let wrap = |source| RecordError::Write {
            path: self.path.clone(),
            source,
        };
        let finished = state.log.take().map(|log| log.finish());
        if let Some(error) = state.error.take() {
            return Err(wrap(error));
        }
        if let Some(Err(e)) = finished {
            return Err(wrap(LogError::Io(e)));
        }
        Ok(std::mem::take(&mut state.counts))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dcm_msgs::{OBJECT_STATE, ObjectState};
    use std::time::Duration;

    #[test]
    fn a_burst_heard_before_the_recorder_is_handled_is_recorded_whole() {
        // liblcm's udpm applies queue capacities; a port of this test's own.
        let mut lcm = Transport::open("udpm://239.255.76.67:7674?ttl=0").unwrap();
        let dir = tempfile::tempdir().unwrap();
        let recorder = Recorder::start(&mut lcm, &dir.path().join("burst.lcm")).unwrap();
        // 500 messages, far over liblcm's default of 30, before the first dispatch; in bursts
        // of 25 that the kernel's socket buffer holds until liblcm's thread takes them.
        for utime in 0..500 {
            let state = ObjectState {
                utime,
                ..ObjectState::default()
            };
            lcm.publish(OBJECT_STATE, &state).unwrap();
            if utime % 25 == 24 {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        std::thread::sleep(Duration::from_millis(300));
        while lcm.handle_timeout(Duration::from_millis(50)).unwrap() {}
        let counts = recorder.finish(&mut lcm).unwrap();
        assert_eq!(counts.get("OBJECT_STATE"), Some(&500), "{counts:?}");
    }
}

//! The processes of the hardware-in-the-loop run, each a loop over LCM around one library part:
//! what it subscribes to, what it publishes, and when it stops.

pub mod human;
pub mod ik;
pub mod planner;
pub mod sim;

use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};

use dcm_msgs::{Channel, HIL_STOP, HilStop, LcmType, Transport, TransportError};

/// The newest message of `channel` that arrived while the transport dispatched, taken out by
/// the node's loop (a slot per channel: a node that must answer every message queues them
/// instead).
type Latest<M> = Rc<RefCell<Option<M>>>;

/// Subscribes to `channel`, keeping the newest message in the slot returned.
fn latest<M: LcmType + 'static>(
    lcm: &mut Transport,
    channel: Channel<M>,
) -> Result<Latest<M>, TransportError> {
    let slot: Latest<M> = Rc::default();
    let sink = Rc::clone(&slot);
    lcm.subscribe(channel, move |m: M| *sink.borrow_mut() = Some(m))?;
    Ok(slot)
}

/// Dispatches what arrives within `wait`: a message that does not decode as its channel's type
/// is counted in `rejected` and skipped. Returns whether anything arrived.
fn dispatch(
    lcm: &mut Transport,
    wait: Duration,
    rejected: &mut u64,
) -> Result<bool, TransportError> {
    match lcm.handle_timeout(wait) {
        Ok(heard) => Ok(heard),
        Err(TransportError::Decode { .. }) => {
            *rejected += 1;
            Ok(true)
        }
        Err(e) => Err(e),
    }
}

/// What one turn of a node's loop found.
enum Turn {
    /// Go on: the messages that arrived are in their slots.
    Go,
    /// `HIL_STOP` arrived, with this reason.
    Stop(String),
    /// Nothing arrived for the idle time-out.
    Idle,
}

/// The head of every node's loop but the simulator's: dispatch, the stop request, and the idle
/// clock that ends a node nobody talks to any more.
struct Heartbeat {
    stops: Latest<HilStop>,
    heard: Instant,
    idle: Duration,
}

impl Heartbeat {
    /// Subscribes to `HIL_STOP`; the idle clock starts now.
    fn new(lcm: &mut Transport, idle: Duration) -> Result<Self, TransportError> {
        Ok(Self {
            stops: latest(lcm, HIL_STOP)?,
            heard: Instant::now(),
            idle,
        })
    }

    /// One turn: dispatches what arrives within `wait` (counting undecodable messages in
    /// `rejected`), then says whether to stop.
    fn turn(
        &mut self,
        lcm: &mut Transport,
        wait: Duration,
        rejected: &mut u64,
    ) -> Result<Turn, TransportError> {
        if dispatch(lcm, wait, rejected)? {
            self.heard = Instant::now();
        }
        Ok(if let Some(stop) = self.stops.borrow_mut().take() {
            Turn::Stop(stop.reason)
        } else if self.heard.elapsed() > self.idle {
            Turn::Idle
        } else {
            Turn::Go
        })
    }
}

//! The processes of the hardware-in-the-loop run, each a loop over LCM around one library part:
//! what it subscribes to, what it publishes, and when it stops.

pub mod human;
pub mod ik;
pub mod planner;
pub mod sim;

use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};

use dcm_msgs::{Channel, LcmType, Transport, TransportError};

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
/// is counted in `rejected` and skipped; `heard` is set to now when anything arrived.
fn dispatch(
    lcm: &mut Transport,
    wait: Duration,
    rejected: &mut u64,
    heard: &mut Instant,
) -> Result<(), TransportError> {
    match lcm.handle_timeout(wait) {
        Ok(true) => *heard = Instant::now(),
        Ok(false) => {}
        Err(TransportError::Decode { .. }) => {
            *rejected += 1;
            *heard = Instant::now();
        }
        Err(e) => return Err(e),
    }
    Ok(())
}

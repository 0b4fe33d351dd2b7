//! The processes of the hardware-in-the-loop run, each a loop over LCM around one library part:
//! what it subscribes to, what it publishes, and when it stops.

pub mod human;
pub mod planner;
pub mod sim;

//! The Robovie II servo bus: Dynamixel Protocol 2.0 packets, the X-series control table,
//! simulated servos and the bus they share.
//!
//! The functions a healthy line cycle runs carry `#[link_section = ".text.eica_servo"]`:
//! laid out together, a cycle that starts with cold caches after each sleep fetches fewer
//! instruction lines and pages (decision 0146).

pub mod bus;
pub mod joints;
pub mod link;
pub mod master;
pub mod paced;
pub mod protocol;
pub mod servo;
pub mod table;

//! The Robovie II servo bus: Dynamixel Protocol 2.0 packets, the X-series control table,
//! simulated servos and the bus they share.

pub mod bus;
pub mod joints;
pub mod link;
pub mod master;
pub mod protocol;
pub mod servo;
pub mod table;

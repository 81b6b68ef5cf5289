//! The numeric core of eica-async: the hot kernels of the Robovie II servo bus and of the
//! gaze controller, in Rust, exposed to Python as `eica_async._native`.
//!
//! Each kernel is written twice over: a pure-Rust function (tested by `cargo test`, fuzzed)
//! and a thin PyO3 wrapper in `py`, which turns Rust errors into Python exceptions.
//! Nothing here may panic across the FFI boundary: wrappers return `PyResult`.

pub mod agenda;
pub mod attention;
pub mod codec;
pub mod crc16;
pub mod dynamixel;
pub mod gazemap;
pub mod head;
pub mod humanhead;
pub mod kinematics;
pub mod mcap;
pub mod pyfloat;
pub mod safety;
pub mod scene;
pub mod speech;

#[cfg(feature = "python")]
mod py;
#[cfg(feature = "python")]
mod py_agenda;
#[cfg(feature = "python")]
mod py_bus;
#[cfg(feature = "python")]
mod py_codec;
#[cfg(feature = "python")]
mod py_gaze;
#[cfg(feature = "python")]
mod py_kinematics;
#[cfg(feature = "python")]
mod py_master;
#[cfg(feature = "python")]
mod py_mcap;
#[cfg(feature = "python")]
mod py_safety;

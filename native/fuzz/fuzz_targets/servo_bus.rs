//! Any bytes reaching the simulated servos, any sync-read window reaching the master, and
//! the master's cycle over a bus so fed, must never panic.
#![no_main]

use _native::dynamixel::bus::Bus;
use _native::dynamixel::link::{SimLink, SimPort};
use _native::dynamixel::master::{sort_status_block, Link, Master};
use _native::dynamixel::servo::ServoSpec;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let specs: Vec<ServoSpec> = [(1u8, 1020u16), (2, 1120)]
        .iter()
        .map(|&(servo_id, model_number)| ServoSpec {
            servo_id, model_number, tau_s: 0.02, velocity_limit: 128,
            min_raw: 100, max_raw: 4000, initial_raw: 2048, return_delay: 0,
        })
        .collect();
    let mut bus = Bus::new(&specs, 0.005);
    for (k, chunk) in data.split(|&b| b == 0xAA).enumerate() {
        let _ = bus.receive(chunk, k as f64 * 0.004, None, k % 2 == 0);
    }
    let _ = sort_status_block(data, &[1, 2, 3], 20);
    let mut link = SimLink::new(1_000_000);
    let mut port = SimPort { link: &mut link, bus: &mut bus };
    if let Ok(mut m) = Master::new(&mut port, &[1, 2, 3], 0.005, 0.0005, 0.0) {
        let goals: Vec<i32> = data.iter().take(3).map(|&b| i32::from(b) * 16).collect();
        let goals = if goals.len() == 3 { Some(goals.as_slice()) } else { None };
        let _ = m.cycle(&mut port, 1.0, goals, None);
        let _ = Link::send(&mut port, data, 1.1); // garbage onto the bus mid-cycle
        let _ = m.read_state(&mut port, 1.2, None);
    }
});

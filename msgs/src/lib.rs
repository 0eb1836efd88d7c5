//! The contract between Demeter and other processes: topic names, ROS 2 message mirrors and
//! shared-memory packet headers. This crate depends on nothing of ours (DESIGN.md §1).
//!
//! Wire types are not compute types: every field states its unit and frame (REP 103: SI units,
//! right-handed frames).
#![warn(missing_docs)]
// units are written in brackets (`[m/s]`), not intra-doc links
#![allow(rustdoc::broken_intra_doc_links)]

use serde::{Deserialize, Serialize};

/// Topic and service names: the one source of truth for every transport.
pub mod topics {
    /// contact forces between particles and each coupled body (`demeter_msgs/ContactForceArray`)
    pub const CONTACT_FORCES: &str = "demeter/contact_forces";
    /// simulation status (`demeter_msgs/SimStatus`)
    pub const STATUS: &str = "demeter/status";
    /// simulation time when Demeter owns it (`rosgraph_msgs/Clock`)
    pub const CLOCK: &str = "/clock";
    /// prefix of the per-body wrench topics (`geometry_msgs/WrenchStamped`): `demeter/wrench/<body>`
    pub const WRENCH_PREFIX: &str = "demeter/wrench/";

    /// Wrench topic of a coupled body.
    pub fn wrench(body: &str) -> String {
        format!("{WRENCH_PREFIX}{body}")
    }
}

/// `builtin_interfaces/Time`: seconds and nanoseconds since the simulation epoch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// whole seconds [s]
    pub sec: i32,
    /// nanoseconds within the second [ns], 0 ≤ nanosec < 1e9
    pub nanosec: u32,
}

impl Time {
    /// Converts seconds [s] to a ROS time, rounding to the nearest nanosecond; saturates at
    /// the limits of `i32` seconds (±68 years) and maps NaN to zero.
    pub fn from_seconds(t: f64) -> Time {
        let limit = i32::MAX as f64 * 1e9;
        let total = if t.is_nan() {
            0
        } else {
            (t * 1e9).round().clamp(-limit - 1e9, limit) as i64
        };
        Time {
            sec: total.div_euclid(1_000_000_000) as i32,
            nanosec: total.rem_euclid(1_000_000_000) as u32,
        }
    }
    /// Seconds [s].
    pub fn seconds(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

/// `demeter_msgs/SimStatus`: what a receiver needs to detect loss and staleness.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SimStatus {
    /// sequence number, +1 per published message
    pub seq: u64,
    /// simulation time of the state described [s]
    pub sim_time: Time,
    /// particles in the model
    pub particles: u32,
    /// particle–particle contacts
    pub contacts: u32,
    /// kinetic energy [J]
    pub kinetic_energy: f64,
}

/// Header of every shared-memory coupling packet (`#[repr(C)]`, pointer-free).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PacketHeader {
    /// sequence number, +1 per packet
    pub seq: u64,
    /// simulation time of the packet's data [s]
    pub sim_time: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ros_time_round_trips_to_the_nanosecond() {
        for t in [0.0, 1e-9, 0.1732, 12.5, 1234.000000001] {
            let r = Time::from_seconds(t);
            assert!(r.nanosec < 1_000_000_000);
            assert!((r.seconds() - t).abs() <= 0.5e-9 + t * 1e-15, "{t} → {r:?}");
        }
    }

    #[test]
    fn wrench_topics_share_the_prefix() {
        assert_eq!(topics::wrench("drum"), "demeter/wrench/drum");
    }

    #[test]
    fn packet_header_layout_is_fixed() {
        assert_eq!(std::mem::size_of::<PacketHeader>(), 16);
        assert_eq!(std::mem::align_of::<PacketHeader>(), 8);
    }
}

//! `#[repr(C)]`, pointer-free packets of the coupling exchange over shared memory (iceoryx2),
//! the same data as `demeter_msgs/CouplingStep`: body states in, wrenches and contact counts
//! out. With the `shm` feature they derive iceoryx2's `ZeroCopySend`; a peer in another
//! language declares the same layout (Python: a `ctypes.Structure` whose `type_name()` is
//! [`CouplingPacket::TYPE_NAME`]).
//!
//! Layout (little-endian, natural alignment, no implicit padding):
//! `BodyPacket` 192 bytes, `BeltPacket` 40 bytes, `CouplingPacket` 2024 bytes.

#[cfg(feature = "shm")]
use iceoryx2::prelude::ZeroCopySend;

/// Bytes of a name (UTF-8, NUL-padded).
pub const NAME_LEN: usize = 32;
/// Bodies per packet.
pub const MAX_BODIES: usize = 8;
/// Belts per packet.
pub const MAX_BELTS: usize = 8;
/// Bytes of a status message.
pub const MESSAGE_LEN: usize = 128;
/// Samples a subscriber of the free-mode services (`demeter/results`, `demeter/commands`)
/// buffers: about 50 ms of 0.2 ms windows. Creator and opener must use the same value.
pub const SUBSCRIBER_BUFFER: usize = 256;

/// One body: pose and twist of its frame origin (world frame), mean particle wrench over the
/// window.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "shm", derive(ZeroCopySend))]
pub struct BodyPacket {
    /// body name, NUL-padded UTF-8
    pub name: [u8; NAME_LEN],
    /// `x y z` [m] and unit quaternion `qx qy qz qw` of the body frame
    pub pose: [f64; 7],
    /// origin velocity `vx vy vz` [m/s] and angular velocity `wx wy wz` [rad/s]
    pub twist: [f64; 6],
    /// mean particle force `fx fy fz` [N] and torque about the centre of mass `tx ty tz` [N·m]
    pub wrench: [f64; 6],
    /// particle contacts on the body at the end of the window
    pub contacts: u32,
    /// padding (zero)
    pub reserved: u32,
}

/// One belt speed.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "shm", derive(ZeroCopySend))]
pub struct BeltPacket {
    /// body or wall name, NUL-padded UTF-8
    pub name: [u8; NAME_LEN],
    /// speed along the belt's scene direction [m/s]
    pub speed: f64,
}

/// A lockstep request (master → Demeter) or reply (Demeter → master), and a free-mode result.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "shm", derive(ZeroCopySend))]
#[cfg_attr(feature = "shm", type_name("DemeterCouplingPacket"))]
pub struct CouplingPacket {
    /// +1 per packet from this sender; a gap means lost packets
    pub seq: u64,
    /// index of the coupling window
    pub window: u64,
    /// request: simulation time at the window's start; reply: at its end [s]
    pub sim_time: f64,
    /// reply status: [`CouplingPacket::OK`], [`CouplingPacket::REJECTED`], [`CouplingPacket::FAILED`]
    pub status: u32,
    /// bodies used in `bodies`
    pub n_bodies: u32,
    /// belts used in `belts`
    pub n_belts: u32,
    /// padding (zero)
    pub reserved: u32,
    /// the bodies
    pub bodies: [BodyPacket; MAX_BODIES],
    /// the belts (requests only)
    pub belts: [BeltPacket; MAX_BELTS],
    /// why a request was rejected, NUL-padded UTF-8
    pub message: [u8; MESSAGE_LEN],
}

impl CouplingPacket {
    /// the name both sides register the type under
    pub const TYPE_NAME: &'static str = "DemeterCouplingPacket";
    /// status: the window was stepped
    pub const OK: u32 = 0;
    /// status: the request was malformed or out of range; nothing changed
    pub const REJECTED: u32 = 1;
    /// status: the simulation failed (unstable) and keeps its last good state
    pub const FAILED: u32 = 2;

    /// The message as text (up to its first NUL).
    pub fn message(&self) -> String {
        name_str(&self.message).unwrap_or("").to_string()
    }
    /// Sets the message, cut at a character boundary to fit.
    pub fn set_message(&mut self, text: &str) {
        self.message = [0; MESSAGE_LEN];
        let mut n = text.len().min(MESSAGE_LEN - 1);
        while !text.is_char_boundary(n) {
            n -= 1;
        }
        self.message[..n].copy_from_slice(&text.as_bytes()[..n]);
    }
}

impl Default for CouplingPacket {
    fn default() -> Self {
        CouplingPacket {
            seq: 0,
            window: 0,
            sim_time: 0.0,
            status: Self::OK,
            n_bodies: 0,
            n_belts: 0,
            reserved: 0,
            bodies: [BodyPacket::default(); MAX_BODIES],
            belts: [BeltPacket::default(); MAX_BELTS],
            message: [0; MESSAGE_LEN],
        }
    }
}

/// A name that does not fit a packet.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NameTooLong(pub String);

impl std::fmt::Display for NameTooLong {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "name \"{}\" is longer than {} bytes",
            self.0,
            NAME_LEN - 1
        )
    }
}
impl std::error::Error for NameTooLong {}

/// A name as NUL-padded bytes (at most `NAME_LEN − 1` bytes, so one NUL always ends it).
pub fn name_bytes(name: &str) -> Result<[u8; NAME_LEN], NameTooLong> {
    if name.len() >= NAME_LEN {
        return Err(NameTooLong(name.to_string()));
    }
    let mut b = [0; NAME_LEN];
    b[..name.len()].copy_from_slice(name.as_bytes());
    Ok(b)
}

/// The text of NUL-padded bytes; `None` when not UTF-8.
pub fn name_str(bytes: &[u8]) -> Option<&str> {
    let n = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    std::str::from_utf8(&bytes[..n]).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    #[test]
    fn packet_layout_is_the_documented_one() {
        assert_eq!(size_of::<BodyPacket>(), 192);
        assert_eq!(size_of::<BeltPacket>(), 40);
        assert_eq!(size_of::<CouplingPacket>(), 2024);
        assert_eq!(align_of::<CouplingPacket>(), 8);
        assert_eq!(offset_of!(CouplingPacket, bodies), 40);
        assert_eq!(offset_of!(CouplingPacket, belts), 40 + 8 * 192);
        assert_eq!(offset_of!(BodyPacket, contacts), 32 + 19 * 8);
    }

    #[test]
    fn names_round_trip_and_overlong_names_are_refused() {
        let b = name_bytes("feed_belt").unwrap_or([1; NAME_LEN]);
        assert_eq!(name_str(&b), Some("feed_belt"));
        assert!(name_bytes(&"x".repeat(NAME_LEN)).is_err());
        let mut p = CouplingPacket::default();
        p.set_message(&"é".repeat(100));
        assert!(p.message().len() < MESSAGE_LEN);
        assert!(p.message().chars().all(|c| c == 'é'));
    }
}

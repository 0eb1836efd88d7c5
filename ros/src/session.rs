//! The lockstep protocol and the input accounting both transports share.
//!
//! A master asks for window `n` (the number of windows completed). The session
//! - steps it when `n` is the next window and the commands pass the checks;
//! - answers a repeated request for the window just stepped with the stored reply, without
//!   stepping again (a master that timed out and resent is answered, never double-stepped);
//! - rejects anything else (another window, a bad command) and leaves the world unchanged.

use crate::exchange::{Exchange, Reject};
use crate::monitor::{Arrival, StreamMonitor};
use demeter_msgs::{CouplingStep, SimStatus};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Counters of the inputs a node received, for its status messages.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Inputs {
    /// accepted
    pub received: u64,
    /// sequence numbers the senders skipped
    pub lost: u64,
    /// repeated or older sequence numbers
    pub duplicated: u64,
    /// older than the staleness limit
    pub stale: u64,
    /// refused by the checks
    pub rejected: u64,
    /// level of the last event ([`SimStatus::OK`], `WARN`, `ERROR`)
    pub level: u8,
    /// the last event, empty when none
    pub message: String,
}

impl Inputs {
    /// Records an event at `level` (and logs it to stderr).
    pub fn event(&mut self, level: u8, message: String) {
        eprintln!(
            "demeter-ros: {}: {message}",
            if level >= SimStatus::ERROR {
                "error"
            } else {
                "warning"
            }
        );
        self.level = level;
        self.message = message;
    }

    /// Fills the input fields of a status message.
    pub fn fill(&self, s: &mut SimStatus) {
        s.inputs_received = self.received;
        s.inputs_lost = self.lost;
        s.inputs_duplicated = self.duplicated;
        s.inputs_stale = self.stale;
        s.inputs_rejected = self.rejected;
        s.level = self.level;
        s.message = self.message.clone();
    }

    /// Accounts for an arrival on a monitored stream; returns false when the input must be
    /// dropped (a duplicate or a stale input).
    pub fn arrival(&mut self, stream: &str, a: Arrival) -> bool {
        match a {
            Arrival::InOrder => true,
            Arrival::Gap { lost } => {
                self.lost += lost;
                self.event(
                    SimStatus::WARN,
                    format!("{stream}: {lost} message(s) lost before this one"),
                );
                true
            }
            Arrival::Duplicate => {
                self.duplicated += 1;
                false
            }
            Arrival::Stale { age, lost } => {
                self.lost += lost;
                self.stale += 1;
                self.event(
                    SimStatus::WARN,
                    format!("{stream}: input {age:.6} s older than the simulation, ignored"),
                );
                false
            }
        }
    }
}

/// What the session did with a request.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// the window was stepped; here is its reply
    Stepped(CouplingStep),
    /// a repeated request for the window just stepped: the stored reply again
    Repeated(CouplingStep),
    /// refused; the world did not change
    Rejected(Reject),
    /// the simulation became unstable and keeps its last good state
    Failed(String),
}

/// A lockstep session over an exchange.
#[derive(Debug)]
pub struct Lockstep {
    /// the world
    pub exchange: Exchange,
    /// input accounting
    pub inputs: Inputs,
    monitor: StreamMonitor,
    last_reply: Option<CouplingStep>,
    reply_seq: u64,
}

impl Lockstep {
    /// A session at window 0.
    pub fn new(exchange: Exchange) -> Self {
        Lockstep {
            exchange,
            inputs: Inputs::default(),
            monitor: StreamMonitor::default(),
            last_reply: None,
            reply_seq: 0,
        }
    }

    /// Handles one request.
    pub fn handle(&mut self, req: &CouplingStep) -> Outcome {
        let next = self.exchange.window;
        if next > 0
            && req.window == next - 1
            && let Some(r) = &self.last_reply
        {
            self.inputs.duplicated += 1;
            return Outcome::Repeated(r.clone());
        }
        // sequence accounting (no staleness in lockstep: the window number is the time base)
        let a = self.monitor.observe(req.seq, 0.0, 0.0, f64::INFINITY);
        match a {
            Arrival::Gap { lost } => self.inputs.lost += lost,
            Arrival::Duplicate => {
                // the numbers went back: a new master (the previous one died and another
                // took over); count from its numbers on
                self.monitor = StreamMonitor::default();
                self.monitor.observe(req.seq, 0.0, 0.0, f64::INFINITY);
            }
            _ => {}
        }
        if req.window != next {
            let r = Reject::WrongWindow {
                got: req.window,
                expected: next,
            };
            self.inputs.rejected += 1;
            self.inputs.event(SimStatus::ERROR, r.to_string());
            return Outcome::Rejected(r);
        }
        if let Err(r) = self.exchange.apply(req) {
            self.inputs.rejected += 1;
            self.inputs.event(SimStatus::ERROR, r.to_string());
            return Outcome::Rejected(r);
        }
        self.inputs.received += 1;
        if let Err(e) = self.exchange.step_window() {
            let m = e.to_string();
            self.inputs.event(SimStatus::ERROR, m.clone());
            return Outcome::Failed(m);
        }
        let reply = self.exchange.reply(self.reply_seq);
        self.reply_seq += 1;
        self.last_reply = Some(reply.clone());
        Outcome::Stepped(reply)
    }

    /// A status message with the session's counters.
    pub fn status(&self, seq: u64) -> SimStatus {
        let mut s = self.exchange.status(seq, SimStatus::LOCKSTEP);
        self.inputs.fill(&mut s);
        s
    }
}

/// How the node runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// on its own, as fast as it can or paced to real time
    Free,
    /// one window per master request
    Lockstep,
}

/// Options of a run (both transports).
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// free or lockstep
    pub mode: Mode,
    /// stop after this many windows
    pub windows: Option<u64>,
    /// stop at this simulation time [s] (free mode; default: the scene's duration)
    pub duration: Option<f64>,
    /// free mode: keep simulation time behind wall-clock time
    pub realtime: bool,
    /// free mode: follow an external `/clock` instead of publishing one
    pub external_clock: bool,
    /// publish the particles every this many windows (0: never)
    pub cloud_every: u64,
    /// free mode: publish a status every this many windows
    pub status_every: u64,
    /// pace contact arrays to this many bytes per second (0: unpaced)
    pub contact_rate: f64,
    /// free mode: inputs older than this behind the simulation are ignored [s]
    pub max_age: f64,
    /// lockstep: give up after this long without a request (None: wait forever) [s]
    pub idle_timeout: Option<f64>,
    /// set by a signal handler to stop the run
    pub stop: Arc<AtomicBool>,
    /// how long the node stays up after the run so that messages in flight arrive
    pub linger: Duration,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            mode: Mode::Free,
            windows: None,
            duration: None,
            realtime: false,
            external_clock: false,
            cloud_every: 10,
            status_every: 10,
            contact_rate: 0.0,
            max_age: f64::INFINITY,
            idle_timeout: None,
            stop: Arc::new(AtomicBool::new(false)),
            linger: Duration::from_millis(500),
        }
    }
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Summary {
    /// windows stepped
    pub windows: u64,
    /// simulation time at the end [s]
    pub sim_time: f64,
    /// wall-clock seconds
    pub wall: f64,
    /// digest of the final state ([`Exchange::digest`])
    pub digest: u64,
    /// messages recorded
    pub recorded: u64,
    /// inputs
    pub inputs: Inputs,
}

impl RunOptions {
    /// Free mode: true when a signal, the window count or the duration ends the run.
    pub fn free_done(&self, ex: &Exchange) -> bool {
        self.stop.load(Ordering::Relaxed)
            || self.windows.is_some_and(|n| ex.window >= n)
            || ex.sim.time() + 0.5 * ex.window_seconds() > self.duration.unwrap_or(f64::INFINITY)
    }

    /// Lockstep: true when a signal or the window count ends the run, or when no request
    /// came since `last_request` within the idle timeout (recorded as an ERROR event).
    pub fn lockstep_done(&self, session: &mut Lockstep, last_request: Instant) -> bool {
        if self.stop.load(Ordering::Relaxed)
            || self.windows.is_some_and(|n| session.exchange.window >= n)
        {
            return true;
        }
        let idle = self
            .idle_timeout
            .is_some_and(|t| last_request.elapsed().as_secs_f64() > t);
        if idle {
            session.inputs.event(
                SimStatus::ERROR,
                "no step request within the idle timeout; stopping".into(),
            );
        }
        idle
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shm::{packet_to_step, step_to_packet};
    use demeter::scene::Scene;
    use demeter_msgs::BodyCoupling;

    fn session() -> Lockstep {
        let scene = Scene::from_str(include_str!("../tests/scenes/plate_bed.toml"), "plate_bed")
            .expect("scene");
        Lockstep::new(Exchange::new(&scene).expect("exchange"))
    }

    fn request(window: u64, seq: u64, z: f64) -> CouplingStep {
        let mut b = BodyCoupling {
            body: "plate".into(),
            ..BodyCoupling::default()
        };
        b.pose.position.x = 0.025;
        b.pose.position.y = 0.025;
        b.pose.position.z = z;
        CouplingStep {
            seq,
            window,
            bodies: vec![b],
            ..CouplingStep::default()
        }
    }

    #[test]
    fn a_repeated_request_gets_the_stored_reply_and_never_steps_twice() {
        let mut s = session();
        let Outcome::Stepped(first) = s.handle(&request(0, 0, -0.005)) else {
            panic!("window 0 not stepped");
        };
        let digest = s.exchange.digest();
        assert_eq!(s.handle(&request(0, 0, -0.005)), Outcome::Repeated(first));
        assert_eq!(s.exchange.window, 1);
        assert_eq!(s.exchange.digest(), digest);
        assert_eq!(s.inputs.duplicated, 1);
    }

    #[test]
    fn bad_requests_are_rejected_whole_and_change_nothing() {
        let mut s = session();
        let digest = s.exchange.digest();
        let mut nan = request(0, 0, f64::NAN);
        // a good belt-free body first, a bad second: nothing of the request applies
        nan.bodies
            .insert(0, request(0, 0, -0.004).bodies[0].clone());
        let mut unknown = request(0, 1, -0.005);
        unknown.bodies[0].body = "ghost".into();
        let mut twisted = request(0, 2, -0.005);
        twisted.bodies[0].pose.orientation.w = 2.0;
        let mut belt = request(0, 3, -0.005);
        belt.belts.push(demeter_msgs::BeltSpeed {
            name: "plate".into(),
            speed: 1.0,
        });
        for (req, want) in [
            (nan, "not finite"),
            (unknown, "unknown body \"ghost\""),
            (twisted, "not a unit quaternion"),
            (belt, "unknown belt \"plate\""),
            (request(3, 4, -0.005), "request for window 3, expected 0"),
        ] {
            match s.handle(&req) {
                Outcome::Rejected(r) => assert!(r.to_string().contains(want), "{r}"),
                o => panic!("accepted a bad request: {o:?}"),
            }
            assert!(s.inputs.message.contains(want));
        }
        assert_eq!(s.inputs.rejected, 5);
        assert_eq!(s.exchange.window, 0);
        assert_eq!(s.exchange.digest(), digest);
        // the plate still sits where the scene put it
        let b = &s.exchange.bodies()[0];
        assert_eq!(b.pose.position.z, -0.005);
    }

    #[test]
    fn a_belt_speed_sets_every_belt_surface_of_its_body() {
        let scene = Scene::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../scenes/conveyor_transfer.toml"),
        )
        .expect("scene");
        let mut ex = Exchange::new(&scene).expect("exchange");
        assert!(ex.belt_names().contains(&"feed_belt".to_string()));
        let step = CouplingStep {
            belts: vec![demeter_msgs::BeltSpeed {
                name: "feed_belt".into(),
                speed: 1.3,
            }],
            ..CouplingStep::default()
        };
        ex.apply(&step).expect("a known belt");
        let names = ex.sim.wall_names();
        let speeds = ex.sim.surface_velocities();
        let belt: Vec<f64> = names
            .iter()
            .zip(&speeds)
            .filter(|(n, v)| n.starts_with("feed_belt/") && v.norm() > 0.0)
            .map(|(_, v)| v.norm())
            .collect();
        assert!(!belt.is_empty());
        for v in belt {
            assert!((v - 1.3).abs() < 1e-12, "{v}");
        }
    }

    #[test]
    fn a_new_master_restarting_its_numbers_is_not_counted_as_loss() {
        let mut s = session();
        for (w, seq) in [(0, 10), (1, 11), (2, 0), (3, 1), (4, 5)] {
            assert!(matches!(
                s.handle(&request(w, seq, -0.005)),
                Outcome::Stepped(_)
            ));
        }
        // 11 → 0 is a restart; 1 → 5 lost three
        assert_eq!(s.inputs.lost, 3);
    }

    #[test]
    fn shared_memory_packets_carry_the_exchange_exactly() {
        let mut s = session();
        let Outcome::Stepped(reply) = s.handle(&request(0, 0, -0.0049)) else {
            panic!("not stepped");
        };
        let p = step_to_packet(&reply);
        let back = packet_to_step(&p).expect("valid names");
        assert_eq!(back.window, reply.window);
        assert_eq!(back.seq, reply.seq);
        assert_eq!(back.bodies, reply.bodies);
        assert_eq!(p.message(), "");
        // a name that is not UTF-8, or more bodies than a packet holds, is refused whole
        let mut bad = p;
        bad.bodies[0].name[0] = 0xff;
        assert!(matches!(packet_to_step(&bad), Err(Reject::Malformed(_))));
        let mut many = p;
        many.n_bodies = 9;
        assert!(matches!(packet_to_step(&many), Err(Reject::Malformed(_))));
    }

    #[test]
    fn recorded_cdr_is_the_ros2_little_endian_encoding() {
        let t = demeter_msgs::Time { sec: 1, nanosec: 2 };
        assert_eq!(
            crate::record::cdr_bytes(&t).expect("encodes"),
            vec![0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0]
        );
        let h = demeter_msgs::std_types::std_msgs::Header {
            stamp: t,
            frame_id: "w".into(),
        };
        // string: u32 length with the NUL, bytes, NUL
        assert_eq!(
            crate::record::cdr_bytes(&h).expect("encodes")[12..],
            [2, 0, 0, 0, b'w', 0]
        );
    }
}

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
            Arrival::Stale { age } => {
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
        if req.window != next {
            let r = Reject::WrongWindow {
                got: req.window,
                expected: next,
            };
            self.inputs.rejected += 1;
            self.inputs.event(SimStatus::ERROR, r.to_string());
            return Outcome::Rejected(r);
        }
        // sequence accounting (no staleness in lockstep: the window number is the time base)
        let a = self
            .monitor
            .observe(req.seq, 0.0, 0.0, f64::INFINITY);
        match a {
            Arrival::Gap { lost } => self.inputs.lost += lost,
            Arrival::Duplicate => {
                // sequence numbers went back on a request for the right window: a new
                // master (the previous one died); count from its numbers on
                self.monitor = StreamMonitor::default();
                self.monitor.observe(req.seq, 0.0, 0.0, f64::INFINITY);
            }
            _ => {}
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

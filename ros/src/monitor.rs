//! Sequence-gap and staleness detection for incoming streams.

/// What a receiver noticed about one incoming message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Arrival {
    /// the next message in sequence
    InOrder,
    /// `lost` messages were skipped before this one
    Gap {
        /// number of missing sequence numbers
        lost: u64,
    },
    /// a repeated or older sequence number (dropped)
    Duplicate,
    /// its simulation time [s] is older than `max_age` behind the receiver's (dropped)
    Stale {
        /// how far behind [s]
        age: f64,
        /// sequence numbers skipped before this one (0 when it was next in sequence)
        lost: u64,
    },
}

/// Tracks sequence numbers and simulation time of one incoming stream.
#[derive(Clone, Debug, Default)]
pub struct StreamMonitor {
    last_seq: Option<u64>,
    /// messages lost so far
    pub lost: u64,
    /// stale messages so far
    pub stale: u64,
}

impl StreamMonitor {
    /// Classifies a message with sequence `seq` and time `msg_time` [s] received while the
    /// receiver is at `now` [s]; `max_age` [s] is the staleness limit.
    pub fn observe(&mut self, seq: u64, msg_time: f64, now: f64, max_age: f64) -> Arrival {
        let lost = match self.last_seq {
            Some(last) if seq <= last => return Arrival::Duplicate,
            Some(last) => seq - last - 1,
            None => 0,
        };
        self.lost += lost;
        self.last_seq = Some(seq);
        let age = now - msg_time;
        if age > max_age {
            self.stale += 1;
            return Arrival::Stale { age, lost };
        }
        if lost > 0 {
            Arrival::Gap { lost }
        } else {
            Arrival::InOrder
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monitor_reports_gaps_duplicates_and_stale_inputs() {
        let mut m = StreamMonitor::default();
        assert_eq!(m.observe(1, 0.0, 0.0, 0.1), Arrival::InOrder);
        assert_eq!(m.observe(2, 0.01, 0.01, 0.1), Arrival::InOrder);
        assert_eq!(m.observe(5, 0.04, 0.04, 0.1), Arrival::Gap { lost: 2 });
        assert_eq!(m.observe(5, 0.04, 0.04, 0.1), Arrival::Duplicate);
        assert!(matches!(
            m.observe(6, 0.05, 0.5, 0.1),
            Arrival::Stale { lost: 0, .. }
        ));
        // a stale message after a gap still reports the gap
        assert!(matches!(
            m.observe(9, 0.06, 0.5, 0.1),
            Arrival::Stale { lost: 2, .. }
        ));
        assert_eq!((m.lost, m.stale), (4, 2));
    }
}

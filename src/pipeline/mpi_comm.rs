//! [`Comm`] over MPI (feature `mpi`: rsmpi over the system's Open MPI). The communicator is
//! `MPI_COMM_WORLD`; the [`mpi::environment::Universe`] that initialised MPI must outlive every
//! call (the CLI holds it for the whole run).

use crate::pipeline::Comm;
use mpi::Count;
use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::{Communicator, CommunicatorCollectives, Equivalence};

/// The ranks of `MPI_COMM_WORLD`.
#[derive(Debug, Clone, Copy)]
pub struct MpiComm {
    rank: usize,
    size: usize,
}

impl MpiComm {
    /// The world communicator (MPI must be initialised).
    pub fn world() -> MpiComm {
        let w = SimpleCommunicator::world();
        MpiComm {
            rank: w.rank().max(0) as usize,
            size: w.size().max(1) as usize,
        }
    }
}

/// Counts and displacements of `parts` for a varcount call.
fn layout<T>(parts: &[Vec<T>]) -> (Vec<Count>, Vec<Count>) {
    let counts: Vec<Count> = parts.iter().map(|p| p.len() as Count).collect();
    let displs = displacements(&counts);
    (counts, displs)
}

fn displacements(counts: &[Count]) -> Vec<Count> {
    counts
        .iter()
        .scan(0, |acc, &c| {
            let d = *acc;
            *acc += c;
            Some(d)
        })
        .collect()
}

/// `MPI_Alltoallv` of one vector per destination rank.
fn all_to_all<T: Equivalence + Copy + Default>(send: Vec<Vec<T>>) -> Vec<Vec<T>> {
    let w = SimpleCommunicator::world();
    let (counts, displs) = layout(&send);
    let mut rcounts = vec![0 as Count; counts.len()];
    w.all_to_all_into(&counts[..], &mut rcounts[..]);
    let rdispls = displacements(&rcounts);
    // never an empty buffer: an empty Vec<u8> points at address 1, which Open MPI reads as
    // MPI_IN_PLACE (the counts still say what is sent)
    let mut flat: Vec<T> = send.concat();
    if flat.is_empty() {
        flat.push(T::default());
    }
    let total: usize = rcounts.iter().map(|&c| c as usize).sum();
    let mut recv = vec![T::default(); total.max(1)];
    {
        let sp = Partition::new(&flat[..], &counts[..], &displs[..]);
        let mut rp = PartitionMut::new(&mut recv[..], &rcounts[..], &rdispls[..]);
        w.all_to_all_varcount_into(&sp, &mut rp);
    }
    rcounts
        .iter()
        .zip(&rdispls)
        .map(|(&c, &d)| recv[d as usize..(d + c) as usize].to_vec())
        .collect()
}

impl Comm for MpiComm {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.size
    }
    fn exchange_bytes(&self, send: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        all_to_all(send)
    }
    fn exchange_floats(&self, send: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
        all_to_all(send)
    }
    fn neighbour_floats(
        &self,
        send: Vec<(usize, Vec<f64>)>,
        from: &[(usize, usize)],
    ) -> Vec<Vec<f64>> {
        point_to_point(&send, from)
    }
    fn neighbour_bytes(&self, send: Vec<(usize, Vec<u8>)>, peers: &[usize]) -> Vec<Vec<u8>> {
        // the lengths first (one float to and from every peer), then the bytes
        let lengths: Vec<(usize, Vec<f64>)> = peers
            .iter()
            .map(|&q| {
                let n = send
                    .iter()
                    .find(|(r, _)| *r == q)
                    .map_or(0, |(_, b)| b.len());
                (q, vec![n as f64])
            })
            .collect();
        let ones: Vec<(usize, usize)> = peers.iter().map(|&q| (q, 1)).collect();
        let got = point_to_point(&lengths, &ones);
        let from: Vec<(usize, usize)> = peers
            .iter()
            .zip(&got)
            .map(|(&q, n)| (q, n.first().copied().unwrap_or(0.0) as usize))
            .collect();
        point_to_point(&send, &from)
    }

    fn all_gather(&self, values: &[f64]) -> Vec<f64> {
        if values.is_empty() {
            return Vec::new();
        }
        let w = SimpleCommunicator::world();
        let mut out = vec![0.0; values.len() * self.size];
        w.all_gather_into(values, &mut out[..]);
        out
    }
}

/// Immediate sends of each `(rank, buffer)` of `send` (empty ones are not sent), then blocking
/// receives of exactly `count` values from each `(rank, count)` of `from` (none where 0), in
/// `from`'s order. Messages between two ranks keep their order, so calls never mix.
fn point_to_point<T: Equivalence + Copy + Default>(
    send: &[(usize, Vec<T>)],
    from: &[(usize, usize)],
) -> Vec<Vec<T>> {
    use mpi::point_to_point::{Destination, Source};
    let w = SimpleCommunicator::world();
    let mut out: Vec<Vec<T>> = from.iter().map(|&(_, n)| vec![T::default(); n]).collect();
    mpi::request::scope(|scope| {
        // the sends go out at once; the receives then take what each neighbour sent
        // (messages between two ranks keep their order, so steps never mix)
        let pending: Vec<_> = send
            .iter()
            .filter(|(_, b)| !b.is_empty())
            .map(|(r, b)| {
                mpi::request::WaitGuard::from(
                    w.process_at_rank(*r as i32).immediate_send(scope, &b[..]),
                )
            })
            .collect();
        for (buf, &(src, n)) in out.iter_mut().zip(from) {
            if n > 0 {
                w.process_at_rank(src as i32).receive_into(&mut buf[..]);
            }
        }
        drop(pending);
    });
    out
}

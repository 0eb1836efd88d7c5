//! Domain decomposition: ranks own boxes of space, ghosts cover the interaction range, and
//! particles migrate with their contact history (the scheme of LAMMPS and LIGGGHTS; Plimpton
//! 1995, "Fast parallel algorithms for short-range molecular dynamics", J. Comput. Phys. 117).
//!
//! - **Boxes**: recursive coordinate bisection on particle counts ([`Boxes::bisect`]): the rank
//!   range is halved, the particles are cut across the axis of their largest extent at the
//!   count that matches the halves, and so on down to one rank per box. The outer boxes reach
//!   to infinity, so every point has exactly one owner ([`Boxes::owner`]). At every
//!   [`Ranks::balance_every`]-th rebuild the cuts are re-made when the busiest rank holds more
//!   than `1 + `[`Ranks::imbalance`] times the mean.
//! - **Ghosts**: at a rebuild every rank sends every other rank a copy of each particle it owns
//!   within the ghost width of that rank's box (the list cutoff `2 r_max + skin + reach`, so
//!   every pair the list can hold has both particles on the rank of either), and between
//!   rebuilds refreshes those copies every step (positions, velocities, spins, the free liquid of a wet scene and the predicted
//!   velocities of the half-step schemes). Ghost rows sit behind the owned rows of the columns
//!   ([`crate::data::ParticleSet::ghosts`]); the integrator never moves them.
//! - **Pairs across a boundary are computed on both sides** (LAMMPS' `newton off`): each rank
//!   computes the force on its own particle from the ghost and keeps the pair's history itself,
//!   so no force goes back. The two ranks may store the pair the other way round (their slot
//!   orders differ), so their histories agree to round-off, not bit for bit; the elastic
//!   energy counts such a pair half on each side. Ghosts list no pair among themselves and no
//!   wall.
//! - **Migration**: at a rebuild each particle goes to the owner of its position with every
//!   history entry it has (its pairs by the partners' stable ids, its wall contacts by
//!   primitive), so a contact that crosses a boundary keeps its shear spring, rolling moment
//!   and liquid bridge. Migrants and new ghosts go point to point to the **peers** only
//!   ([`Boxes::peers`]: the ranks whose boxes come within the ghost width, a symmetric
//!   relation), since a particle moves less than the skin between rebuilds; at the rebuild
//!   that re-cuts the boxes, or when a particle went farther (a flag gathered over the ranks),
//!   the migrants go all to all. The particle count over all ranks is checked after every
//!   migration (a message that does not decode trips the step on every rank).
//! - **Reductions** (energies, the guard, the rebuild check) gather one value per rank and add
//!   them in rank order, so every rank gets the same bits and a run repeats bit for bit for a
//!   given rank count.
//!
//! - **Periodic axes**: positions are wrapped into the period before the owners are found, a
//!   rank sends a ghost when any periodic image of the particle lies within the ghost width of
//!   the receiver's box (the receiver may be the sender's neighbour across the periodic face),
//!   and ghosts keep their owners' coordinates: pair distances take the minimum image as on one
//!   rank (the period must exceed twice the list cutoff, as there).
//!
//! - **Flow**: measurement planes, outlets and deletion regions act on owned rows and ghosts
//!   alike (a ghost leaves at the step its owner's particle does: they see the same position),
//!   each rank books its own particles, and the ledgers are summed when reported.
//!
//! - **Pouring**: every rank gathers the particles near a source's region from all ranks,
//!   places the same spheres with the same random stream (and gives them the same stable
//!   ids), keeps those in its box and takes them in with a rebuild at once.
//! - **The rapier machine** is on every rank: the walls' loads are summed over the ranks every
//!   step, so every rank feeds rapier the same window wrench and steps it alike (rapier is
//!   deterministic for identical inputs); after each window rank 0's dynamic bodies (pose and
//!   twist, 13 floats a body) are broadcast and every rank goes on with them, so the poses
//!   agree even where some rank's rapier would not (another CPU, another build).
//!
//! - **Liquid bridges**: the ghost refresh carries the free liquid, and a bridge forming in an
//!   evaluation draws from the liquid as it was before any bridge of that evaluation
//!   (`apply_bond_events`), so both ranks of a pair across a cut give it the same volume; each
//!   rank books its own particle's draw and return. The wet figures count a bridge across a
//!   cut half on each side ([`crate::features::wet_figures`]).
//!
//! - **Clumps**: every rank holds every clump body (as it holds the rapier machine) and owns
//!   the member rows in its box like any particle (members of one clump may be on several
//!   ranks). Each rank sums its owned members' forces and torques per clump, the sums are
//!   added over the ranks in rank order, and every rank kicks and drifts every clump alike and
//!   writes the motion onto its owned members (ghost members follow with the refresh). The
//!   clumps' kinetic energy is rank 0's share. Cost: 6 floats per clump gathered per step
//!   (fine to 10⁵ clumps; a clump-owner scheme is the step beyond).
//! - **Bruising**: each rank samples the contacts of the fruit sides of its owned rows (so a
//!   pair across a cut is sampled once per side, a clump fruit's members on their owners),
//!   the samples of all ranks are combined in rank order every evaluation, and every rank
//!   merges them into the same bruise state.
//!
//! Walls and meshes are on every rank (each rank's index holds every primitive).

use crate::collision::{NEW_ORIGIN, RankRows};
use crate::contact::ContactHistory;
use crate::data::ParticleSet;
use crate::math::{Linear, Space};
use crate::pipeline::World;
use crate::walls::WallSet;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::Arc;

/// The message passing a decomposed run needs: every call is collective (all ranks make it,
/// in the same order).
pub trait Comm: Send + Sync + std::fmt::Debug {
    /// This rank, `0..size()`.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Sends `send[r]` to rank `r` (`send.len() == size()`) and returns what each rank sent to
    /// this one, by source rank.
    fn exchange_bytes(&self, send: Vec<Vec<u8>>) -> Vec<Vec<u8>>;
    /// As [`Comm::exchange_bytes`], for floats.
    fn exchange_floats(&self, send: Vec<Vec<f64>>) -> Vec<Vec<f64>>;
    /// Every rank's `values` (the same length on every rank), concatenated in rank order.
    fn all_gather(&self, values: &[f64]) -> Vec<f64>;
    /// A neighbour exchange: sends each `(rank, floats)` of `send` and receives from each
    /// `(rank, count)` of `from` exactly `count` floats, returned in `from`'s order (pairs of
    /// ranks agree on the counts; an empty message is neither sent nor received). Called by
    /// every rank at the same point; the default goes through [`Comm::exchange_floats`].
    fn neighbour_floats(
        &self,
        send: Vec<(usize, Vec<f64>)>,
        from: &[(usize, usize)],
    ) -> Vec<Vec<f64>> {
        let mut all = vec![Vec::new(); self.size()];
        for (r, b) in send {
            all[r] = b;
        }
        let mut got = self.exchange_floats(all);
        from.iter()
            .map(|&(r, _)| std::mem::take(&mut got[r]))
            .collect()
    }
    /// A neighbour exchange of bytes whose lengths the receivers do not know: sends each
    /// `(rank, bytes)` of `send` (every rank of `send` is in `peers`) and returns what each
    /// rank of `peers` sent to this one, in `peers`' order. The peer relation is symmetric
    /// (`q` is in this rank's `peers` when this rank is in `q`'s); every rank calls it at the
    /// same point. The default goes through [`Comm::exchange_bytes`].
    fn neighbour_bytes(&self, send: Vec<(usize, Vec<u8>)>, peers: &[usize]) -> Vec<Vec<u8>> {
        let mut all = vec![Vec::new(); self.size()];
        for (r, b) in send {
            all[r] = b;
        }
        let mut got = self.exchange_bytes(all);
        peers.iter().map(|&r| std::mem::take(&mut got[r])).collect()
    }
}

/// Sum over the ranks of one value per rank, added in rank order (the same bits everywhere).
pub fn sum_over(comm: &dyn Comm, x: f64) -> f64 {
    comm.all_gather(&[x]).iter().sum()
}

/// Sums over the ranks of several values per rank, each added in rank order.
pub fn sums_over<const K: usize>(comm: &dyn Comm, x: [f64; K]) -> [f64; K] {
    let all = comm.all_gather(&x);
    let mut out = [0.0; K];
    for row in all.chunks_exact(K) {
        for (o, v) in out.iter_mut().zip(row) {
            *o += v;
        }
    }
    out
}

/// Error setting a world up on several ranks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RanksError {
    /// fewer particles than ranks: some box would be empty from the start
    #[error(
        "{ranks} ranks cannot split a domain of {particles} particles (at most one rank per particle)"
    )]
    TooManyRanks {
        /// rank count asked for
        ranks: usize,
        /// particles in the scene
        particles: usize,
    },
}

/// One cut of the bisection tree: ranks `lo..mid` lie below `at` on `axis`, `mid..hi` above.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Cut {
    axis: usize,
    at: f64,
    lo: usize,
    mid: usize,
    hi: usize,
    /// child cuts (indices into [`Boxes::cuts`]) of the lower and upper halves
    below: Option<usize>,
    above: Option<usize>,
}

/// The boxes of space the ranks own, from recursive coordinate bisection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Boxes {
    cuts: Vec<Cut>,
    /// lower corner of each rank's box [m] (−∞ on an outer face)
    pub lo: Vec<[f64; 3]>,
    /// upper corner of each rank's box [m] (+∞ on an outer face)
    pub hi: Vec<[f64; 3]>,
}

impl Boxes {
    /// Bisects `points` [m] (of dimension `dim`) over `ranks` ranks so that each box holds
    /// `⌊n/ranks⌋` or `⌈n/ranks⌉` of them.
    pub fn bisect(points: &[[f64; 3]], dim: usize, ranks: usize) -> Boxes {
        // the cuts of [`Boxes::bisect_over`] on one process: the same code, no messages
        let one = LocalComm::group(1);
        Self::cut(&*one[0], points, dim, ranks)
    }

    /// The boxes [`Boxes::bisect`] gives for the union of every rank's `points` [m], found
    /// without gathering the points: each cut's two order statistics are narrowed down by
    /// histograms of [`BISECT_BINS`] bins summed over the ranks until at most
    /// [`BISECT_GATHER`] points (or one value) are left between them, which are then gathered.
    /// Collective; the same boxes on every rank, equal to those of `bisect` to the bit (a
    /// cut depends only on the coordinates, not on which rank holds them).
    pub fn bisect_over(comm: &dyn Comm, points: &[[f64; 3]], dim: usize) -> Boxes {
        Self::cut(comm, points, dim, comm.size())
    }

    /// The bisection into `ranks` boxes of the points `points` [m] of every rank of `comm`.
    fn cut(comm: &dyn Comm, points: &[[f64; 3]], dim: usize, ranks: usize) -> Boxes {
        let ranks = ranks.max(1);
        let mut b = Boxes {
            cuts: Vec::new(),
            lo: vec![[f64::NEG_INFINITY; 3]; ranks],
            hi: vec![[f64::INFINITY; 3]; ranks],
        };
        let idx: Vec<u32> = (0..points.len() as u32).collect();
        let (lo, hi) = ([f64::NEG_INFINITY; 3], [f64::INFINITY; 3]);
        b.split_over(comm, points, dim, idx, (0, ranks), lo, hi);
        b
    }

    /// One node of the bisection: the ranks `r0..r1` get the box `lo..hi` [m], halved (when
    /// they are more than one) across the axis of the points' largest extent (the first on a
    /// tie) where the count below matches the ranks below; `idx` are this rank's points in the
    /// node. Points on a cut go above it (see [`Boxes::owner`]).
    #[allow(clippy::too_many_arguments)]
    fn split_over(
        &mut self,
        comm: &dyn Comm,
        points: &[[f64; 3]],
        dim: usize,
        idx: Vec<u32>,
        (r0, r1): (usize, usize),
        lo: [f64; 3],
        hi: [f64; 3],
    ) -> Option<usize> {
        if r1 - r0 <= 1 {
            self.lo[r0] = lo;
            self.hi[r0] = hi;
            return None;
        }
        let mid = r0 + (r1 - r0) / 2;
        // the node's count and extent over all ranks
        let mut mine = vec![idx.len() as f64];
        let mut box_of_mine = [(f64::INFINITY, f64::NEG_INFINITY); 3];
        for &i in &idx {
            for (s, &x) in box_of_mine.iter_mut().zip(&points[i as usize]) {
                *s = (s.0.min(x), s.1.max(x));
            }
        }
        mine.extend(box_of_mine.iter().flat_map(|&(a, z)| [a, z]));
        let all = comm.all_gather(&mine);
        let mut n = 0usize;
        let mut span = [(f64::INFINITY, f64::NEG_INFINITY); 3];
        for row in all.chunks_exact(7) {
            n += row[0] as usize;
            for (k, s) in span.iter_mut().enumerate() {
                *s = (s.0.min(row[1 + 2 * k]), s.1.max(row[2 + 2 * k]));
            }
        }
        let (axis, _) = (0..dim).fold((0, f64::NEG_INFINITY), |(best, widest), k| {
            let e = span[k].1 - span[k].0;
            if e > widest { (k, e) } else { (best, widest) }
        });
        let below = n * (mid - r0) / (r1 - r0);
        let xs: Vec<f64> = idx.iter().map(|&i| points[i as usize][axis]).collect();
        let stat = |k: usize| (k < n).then(|| order_statistic(comm, &xs, k, span[axis]));
        let at = match (below.checked_sub(1).and_then(stat), stat(below)) {
            (Some(a), Some(b)) => 0.5 * (a + b),
            (None, Some(b)) => b,
            (Some(a), None) => a,
            (None, None) => 0.0,
        };
        let k = self.cuts.len();
        self.cuts.push(Cut {
            axis,
            at,
            lo: r0,
            mid,
            hi: r1,
            below: None,
            above: None,
        });
        let (a, b): (Vec<u32>, Vec<u32>) = idx
            .into_iter()
            .partition(|&i| points[i as usize][axis] < at);
        let mut hi_b = hi;
        hi_b[axis] = at;
        let mut lo_a = lo;
        lo_a[axis] = at;
        let below_cut = self.split_over(comm, points, dim, a, (r0, mid), lo, hi_b);
        let above_cut = self.split_over(comm, points, dim, b, (mid, r1), lo_a, hi);
        self.cuts[k].below = below_cut;
        self.cuts[k].above = above_cut;
        Some(k)
    }

    /// Number of ranks.
    pub fn ranks(&self) -> usize {
        self.lo.len()
    }

    /// Clips the boxes to the period `[lo, lo + L)` on the periodic axes (`span[k] = Some((lo,
    /// L))`): an outer box reaches to infinity only on an open axis, so that a periodic image
    /// lands in the box it belongs to and not in an outer box's unbounded half.
    pub fn clip_to_period(&mut self, span: &[Option<(f64, f64)>; 3]) {
        for (lo, hi) in self.lo.iter_mut().zip(self.hi.iter_mut()) {
            for (k, s) in span.iter().enumerate() {
                if let Some((a, l)) = *s {
                    lo[k] = lo[k].max(a);
                    hi[k] = hi[k].min(a + l);
                }
            }
        }
    }

    /// The rank whose box holds `x` [m] (a point on a cut belongs to the box above it).
    pub fn owner(&self, x: [f64; 3]) -> usize {
        let mut c = if self.cuts.is_empty() { None } else { Some(0) };
        let mut rank = 0;
        while let Some(k) = c {
            let cut = &self.cuts[k];
            if x[cut.axis] < cut.at {
                rank = cut.lo;
                c = cut.below;
            } else {
                rank = cut.mid;
                c = cut.above;
            }
        }
        rank
    }

    /// Distance [m] from the nearest periodic image of `x` [m] to the box of `rank` (0
    /// inside; `periods` [m], 0 on open axes).
    pub fn periodic_distance(&self, rank: usize, x: [f64; 3], periods: &[f64; 3]) -> f64 {
        let shifts = |k: usize| -> &'static [f64] {
            if periods[k] > 0.0 {
                &[0.0, -1.0, 1.0]
            } else {
                &[0.0]
            }
        };
        let mut best = f64::INFINITY;
        for &a in shifts(0) {
            for &b in shifts(1) {
                for &c in shifts(2) {
                    let y = [
                        x[0] + a * periods[0],
                        x[1] + b * periods[1],
                        x[2] + c * periods[2],
                    ];
                    best = best.min(self.distance(rank, y));
                }
            }
        }
        best
    }

    /// Gap [m] between the boxes of ranks `a` and `b` at the nearest periodic images (0 where
    /// they touch or overlap; `periods` [m], 0 on open axes). Symmetric in `a` and `b` to the
    /// bit (computed from the lower rank's side), so two ranks agree on being peers.
    pub fn periodic_gap(&self, a: usize, b: usize, periods: &[f64; 3]) -> f64 {
        let (a, b) = (a.min(b), a.max(b));
        let mut d2 = 0.0;
        for (k, &l) in periods.iter().enumerate() {
            let shifts: &[f64] = if l > 0.0 { &[0.0, -1.0, 1.0] } else { &[0.0] };
            let e = shifts
                .iter()
                .map(|&m| {
                    let (lo, hi) = (self.lo[b][k] + m * l, self.hi[b][k] + m * l);
                    (lo - self.hi[a][k]).max(self.lo[a][k] - hi).max(0.0)
                })
                .fold(f64::INFINITY, f64::min);
            d2 += e * e;
        }
        d2.sqrt()
    }

    /// The ranks other than `rank` whose boxes come within `width` [m] of its box (at the
    /// nearest periodic images), in rank order: those it can exchange ghosts and migrants with.
    pub fn peers(&self, rank: usize, width: f64, periods: &[f64; 3]) -> Vec<usize> {
        (0..self.ranks())
            .filter(|&q| q != rank && self.periodic_gap(rank, q, periods) <= width)
            .collect()
    }

    /// Distance [m] from `x` [m] to the box of `rank` (0 inside).
    pub fn distance(&self, rank: usize, x: [f64; 3]) -> f64 {
        let (lo, hi) = (self.lo[rank], self.hi[rank]);
        let mut d2 = 0.0;
        for k in 0..3 {
            let e = (lo[k] - x[k]).max(x[k] - hi[k]).max(0.0);
            d2 += e * e;
        }
        d2.sqrt()
    }
}

/// Bins of each histogram round of [`Boxes::bisect_over`].
pub const BISECT_BINS: usize = 64;

/// At most this many points between a cut's order statistics are gathered at once by
/// [`Boxes::bisect_over`] (fewer rounds of histograms, one gather of this size).
pub const BISECT_GATHER: usize = 1024;

/// The `k`-th smallest (0-based) of the values `xs` [m] of every rank (all within `span`, the
/// smallest and largest of them): narrowed by histograms summed over the ranks until few
/// values (or one value) remain in the interval holding it, then gathered. Collective.
fn order_statistic(comm: &dyn Comm, xs: &[f64], k: usize, span: (f64, f64)) -> f64 {
    let (mut a, mut z) = span;
    // values below the interval [a, z], over all ranks
    let mut base = 0usize;
    // each round leaves out the interval's smallest or largest value (they fall in the first
    // and the last bin), so the interval shrinks; `narrowed` is false only if the bins did
    // not hold the k-th value, which would be a defect (then the rest is gathered)
    let mut narrowed = true;
    loop {
        let inside = || xs.iter().copied().filter(|&x| a <= x && x <= z);
        let count = comm.all_gather(&[inside().count() as f64]);
        let count: usize = count.iter().map(|&c| c as usize).sum();
        if count <= BISECT_GATHER || a == z || !narrowed {
            if a == z {
                return a;
            }
            // the values left, gathered (padded to the longest rank's share)
            let mine: Vec<f64> = inside().collect();
            let longest = comm
                .all_gather(&[mine.len() as f64])
                .into_iter()
                .fold(0.0, f64::max) as usize;
            let mut padded = mine;
            padded.resize(longest.max(1), f64::NAN);
            let mut all: Vec<f64> = comm
                .all_gather(&padded)
                .into_iter()
                .filter(|x| !x.is_nan())
                .collect();
            all.sort_unstable_by(f64::total_cmp);
            return k
                .checked_sub(base)
                .and_then(|j| all.get(j))
                .copied()
                .unwrap_or(z);
        }
        // counts, smallest and largest value of each bin over all ranks
        let bins = BISECT_BINS;
        let scale = bins as f64 / (z - a);
        let mut h = vec![0.0; 3 * bins];
        for b in 0..bins {
            h[bins + b] = f64::INFINITY;
            h[2 * bins + b] = f64::NEG_INFINITY;
        }
        for x in inside() {
            let b = (((x - a) * scale) as usize).min(bins - 1);
            h[b] += 1.0;
            h[bins + b] = h[bins + b].min(x);
            h[2 * bins + b] = h[2 * bins + b].max(x);
        }
        let mut sum = vec![0.0; bins];
        let (mut low, mut high) = (vec![f64::INFINITY; bins], vec![f64::NEG_INFINITY; bins]);
        for row in comm.all_gather(&h).chunks_exact(3 * bins) {
            for b in 0..bins {
                sum[b] += row[b];
                low[b] = low[b].min(row[bins + b]);
                high[b] = high[b].max(row[2 * bins + b]);
            }
        }
        // the bin holding the k-th value; the interval shrinks to its values
        let mut acc = base;
        narrowed = false;
        for b in 0..bins {
            let c = sum[b] as usize;
            if k < acc + c {
                (a, z, base) = (low[b], high[b], acc);
                narrowed = true;
                break;
            }
            acc += c;
        }
    }
}

/// A communicator that counts what passes through it (calls and volumes, this rank's side),
/// for the scaling model.
#[derive(Debug)]
struct Counted {
    inner: Arc<dyn Comm>,
    gathers: std::sync::atomic::AtomicU64,
    gathered_floats: std::sync::atomic::AtomicU64,
    exchanges: std::sync::atomic::AtomicU64,
    exchange_messages: std::sync::atomic::AtomicU64,
    exchanged_bytes: std::sync::atomic::AtomicU64,
    neighbour_exchanges: std::sync::atomic::AtomicU64,
    neighbour_messages: std::sync::atomic::AtomicU64,
    neighbour_bytes: std::sync::atomic::AtomicU64,
}

impl Counted {
    fn add(c: &std::sync::atomic::AtomicU64, n: u64) {
        c.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
    }
    fn get(c: &std::sync::atomic::AtomicU64) -> u64 {
        c.load(std::sync::atomic::Ordering::Relaxed)
    }
    fn count_sends<T>(&self, send: &[Vec<T>]) {
        Self::add(&self.exchanges, 1);
        Self::add(
            &self.exchange_messages,
            send.iter().filter(|m| !m.is_empty()).count() as u64,
        );
        Self::add(
            &self.exchanged_bytes,
            send.iter()
                .map(|m| (m.len() * std::mem::size_of::<T>()) as u64)
                .sum(),
        );
    }
}

impl Comm for Counted {
    fn rank(&self) -> usize {
        self.inner.rank()
    }
    fn size(&self) -> usize {
        self.inner.size()
    }
    fn exchange_bytes(&self, send: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        self.count_sends(&send);
        self.inner.exchange_bytes(send)
    }
    fn exchange_floats(&self, send: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
        self.count_sends(&send);
        self.inner.exchange_floats(send)
    }
    fn all_gather(&self, values: &[f64]) -> Vec<f64> {
        Self::add(&self.gathers, 1);
        Self::add(&self.gathered_floats, values.len() as u64);
        self.inner.all_gather(values)
    }
    fn neighbour_floats(
        &self,
        send: Vec<(usize, Vec<f64>)>,
        from: &[(usize, usize)],
    ) -> Vec<Vec<f64>> {
        Self::add(&self.neighbour_exchanges, 1);
        Self::add(
            &self.neighbour_messages,
            send.iter().filter(|(_, b)| !b.is_empty()).count() as u64,
        );
        Self::add(
            &self.neighbour_bytes,
            send.iter().map(|(_, b)| 8 * b.len() as u64).sum(),
        );
        self.inner.neighbour_floats(send, from)
    }
    fn neighbour_bytes(&self, send: Vec<(usize, Vec<u8>)>, peers: &[usize]) -> Vec<Vec<u8>> {
        Self::add(&self.neighbour_exchanges, 1);
        Self::add(
            &self.neighbour_messages,
            send.iter().filter(|(_, b)| !b.is_empty()).count() as u64,
        );
        Self::add(
            &self.neighbour_bytes,
            send.iter().map(|(_, b)| b.len() as u64).sum(),
        );
        self.inner.neighbour_bytes(send, peers)
    }
}

/// What passed through a rank's communicator (counted on this rank), for the scaling model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Traffic {
    /// all-gather reductions made (every collective sum, maximum and flag)
    pub gathers: u64,
    /// floats this rank contributed to them
    pub gathered_floats: u64,
    /// all-to-all exchanges (migrations at the rebuilds that re-cut the boxes, checkpoints,
    /// bruise samples)
    pub exchanges: u64,
    /// non-empty messages this rank sent in them
    pub exchange_messages: u64,
    /// bytes this rank sent in them
    pub exchanged_bytes: u64,
    /// neighbour exchanges (the ghost refreshes)
    pub neighbour_exchanges: u64,
    /// non-empty messages this rank sent in them
    pub neighbour_messages: u64,
    /// bytes this rank sent in them
    pub neighbour_bytes: u64,
}

/// The decomposition state of one rank: its communicator, the boxes, and whom it sends ghost
/// copies to. Not part of the checkpointed state (a resumed run re-decomposes).
#[derive(Clone, Debug)]
pub struct Ranks<S: Space> {
    /// the communicator (counting its traffic, see [`Ranks::traffic`])
    pub comm: Arc<dyn Comm>,
    counted: Arc<Counted>,
    /// the boxes of space of every rank
    pub boxes: Boxes,
    /// re-cut the boxes at every this many rebuilds when imbalanced (0: never)
    pub balance_every: u64,
    /// tolerated excess of the busiest rank over the mean particle count [-]
    pub imbalance: f64,
    /// rows (owned) whose copies go to each rank at each refresh, in that rank's order
    send_rows: Vec<Vec<u32>>,
    /// ghost rows filled from each rank at each refresh, in the sender's order
    recv_rows: Vec<Vec<u32>>,
    rebuilds: u64,
    /// poured particles in this rank's box, waiting for the rebuild that takes them in, and
    /// their predicted velocities [m/s]
    pending: Option<(ParticleSet<S>, Vec<S::V>)>,
    /// lower end and length [m] of each periodic axis (the boxes are clipped to it)
    span: [Option<(f64, f64)>; 3],
    /// particles over all ranks before and after the last migration, when they differ or a
    /// message did not decode (the step trips on every rank, see [`World::step`])
    lost: Option<(u64, u64)>,
    /// what the message was, when one that every rank sends to every rank (the fruit's impact
    /// samples) did not decode here (the guard trips at the step's end, every rank with it)
    pub(crate) undecoded: Option<&'static str>,
}

/// What a rank's checkpoint piece holds beside its state: its decomposition, so that a resume
/// on the same rank count continues bit for bit.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RankPiece {
    boxes: Boxes,
    send_rows: Vec<Vec<u32>>,
    recv_rows: Vec<Vec<u32>>,
    rebuilds: u64,
    span: [Option<(f64, f64)>; 3],
    balance_every: u64,
    imbalance: f64,
}

/// How a checkpoint is written on this rank (see [`World::checkpoint_pieces`]).
pub enum PieceRole {
    /// one rank: the state is the whole checkpoint
    Single,
    /// rank 0 of several: it writes every rank's piece
    Root(Vec<Vec<u8>>),
    /// another rank: its piece went to rank 0
    Other,
}

/// Migrating particles and the ghosts sent at a rebuild, as one message to one rank.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
struct Parcel<S: Space> {
    particles: ParticleSet<S>,
    /// predicted velocities of the particles [m/s] (empty for schemes that predict none)
    vel_eval: Vec<S::V>,
    /// `(row id, partner id)` of each pair history
    pair_keys: Vec<(u64, u64)>,
    pairs: ContactHistory<S>,
    /// `(particle id, primitive)` of each wall history
    wall_keys: Vec<(u64, u32)>,
    walls: ContactHistory<S>,
}

fn pos3<S: Space>(x: S::V) -> [f64; 3] {
    let v = S::to_3(x);
    [v.x, v.y, v.z]
}

impl<S: Space> Ranks<S> {
    /// The communicator this decomposition was made over (without the traffic counter).
    pub fn comm_inner(&self) -> Arc<dyn Comm> {
        self.counted.inner.clone()
    }

    /// Keeps poured particles of this rank's box (velocity `v` [m/s]) for the next rebuild.
    pub(crate) fn add_pending(&mut self, p: ParticleSet<S>, v: S::V) {
        let n = p.len();
        match &mut self.pending {
            Some((q, vs)) => {
                let all: Vec<u32> = (0..n as u32).collect();
                q.extend_rows(&p, &all);
                vs.extend(std::iter::repeat_n(v, n));
            }
            None => self.pending = Some((p, vec![v; n])),
        }
    }

    /// Follows a removal of rows (`keep[i]` false for a removed row): the refresh lists drop
    /// the removed rows and renumber the others. The owner of a removed particle and the
    /// holders of its ghosts remove it at the same step (they see the same position), so the
    /// lists stay matched.
    pub fn drop_rows(&mut self, keep: &[bool]) {
        let mut new = Vec::with_capacity(keep.len());
        let mut k = 0u32;
        for &kept in keep {
            new.push(if kept { k } else { u32::MAX });
            k += u32::from(kept);
        }
        let remap = |rows: &mut Vec<u32>| {
            rows.retain(|&i| new.get(i as usize).is_some_and(|&n| n != u32::MAX));
            for i in rows.iter_mut() {
                *i = new[*i as usize];
            }
        };
        self.send_rows.iter_mut().for_each(remap);
        self.recv_rows.iter_mut().for_each(remap);
    }

    /// What this rank sent and reduced so far.
    pub fn traffic(&self) -> Traffic {
        let mut t = Traffic::default();
        let c = &self.counted;
        t.gathers = Counted::get(&c.gathers);
        t.gathered_floats = Counted::get(&c.gathered_floats);
        t.exchanges = Counted::get(&c.exchanges);
        t.exchange_messages = Counted::get(&c.exchange_messages);
        t.exchanged_bytes = Counted::get(&c.exchanged_bytes);
        t.neighbour_exchanges = Counted::get(&c.neighbour_exchanges);
        t.neighbour_messages = Counted::get(&c.neighbour_messages);
        t.neighbour_bytes = Counted::get(&c.neighbour_bytes);
        t
    }

    /// Takes the particle counts over all ranks before and after the last migration when
    /// that migration lost or duplicated particles or a message did not decode.
    pub(crate) fn take_lost(&mut self) -> Option<(u64, u64)> {
        self.lost.take()
    }

    /// The decomposition of `particles` over `comm`'s ranks (every rank passes the same
    /// particles: each then keeps its own with [`World::decompose`]).
    pub fn new(comm: Arc<dyn Comm>, particles: &ParticleSet<S>) -> Ranks<S> {
        let pts: Vec<[f64; 3]> = particles.position.iter().map(|&x| pos3::<S>(x)).collect();
        Self::over_points(comm, &pts)
    }

    /// The decomposition of the points `pts` [m] (particles, and sample points of the regions
    /// material will be poured into) over `comm`'s ranks.
    pub fn over_points(comm: Arc<dyn Comm>, pts: &[[f64; 3]]) -> Ranks<S> {
        let counted = Arc::new(Counted {
            inner: comm,
            gathers: Default::default(),
            gathered_floats: Default::default(),
            exchanges: Default::default(),
            exchange_messages: Default::default(),
            exchanged_bytes: Default::default(),
            neighbour_exchanges: Default::default(),
            neighbour_messages: Default::default(),
            neighbour_bytes: Default::default(),
        });
        let comm: Arc<dyn Comm> = counted.clone();
        let boxes = Boxes::bisect(pts, S::DIM, comm.size());
        let size = comm.size();
        Ranks {
            comm,
            counted,
            boxes,
            balance_every: 10,
            imbalance: 0.1,
            send_rows: vec![Vec::new(); size],
            recv_rows: vec![Vec::new(); size],
            rebuilds: 0,
            pending: None,
            lost: None,
            undecoded: None,
            span: [None; 3],
        }
    }
}

impl<S: Space> World<S> {
    /// Particle–particle and particle–wall contacts of the last force evaluation, over every
    /// rank (collective on several ranks): a pair across a cut, which both of its ranks
    /// count, is counted once.
    pub fn contact_count(&self) -> (u32, u32) {
        let (pc, wc) = self.state.last_contacts;
        let Some(r) = &self.ranks else {
            return (pc, wc);
        };
        // the pairs with a ghost that touch (the force kernel's test, at the same positions)
        let (p, l) = (&self.state.particles, &self.state.neighbors);
        let periods = self.config.domain.periods();
        let periodic = self.config.domain.any_periodic();
        let mut cross = 0u64;
        if l.valid {
            let owned = p.owned();
            for i in 0..owned.min(l.offsets.len().saturating_sub(1)) {
                for k in l.offsets[i] as usize..l.offsets[i + 1] as usize {
                    let j = l.partner[k] as usize;
                    if j < owned {
                        continue;
                    }
                    let mut d = p.position[j] - p.position[i];
                    if periodic {
                        crate::collision::min_image::<S>(&mut d, &periods);
                    }
                    let rsum = p.radius[i] + p.radius[j];
                    cross += u64::from(d.norm2() < rsum * rsum);
                }
            }
        }
        let [pc, wc, cross] = sums_over(&*r.comm, [pc as f64, wc as f64, cross as f64]);
        ((pc - 0.5 * cross) as u32, wc as u32)
    }

    /// Every rank's checkpoint piece (its state with ghosts and list, and its decomposition),
    /// gathered on rank 0. Collective on several ranks.
    pub fn checkpoint_pieces(&self) -> PieceRole {
        let Some(r) = &self.ranks else {
            return PieceRole::Single;
        };
        let piece = RankPiece {
            boxes: r.boxes.clone(),
            send_rows: r.send_rows.clone(),
            recv_rows: r.recv_rows.clone(),
            rebuilds: r.rebuilds,
            span: r.span,
            balance_every: r.balance_every,
            imbalance: r.imbalance,
        };
        let bytes = postcard::to_stdvec(&(&self.state, &piece)).unwrap_or_default();
        let mut send = vec![Vec::new(); r.comm.size()];
        send[0] = bytes;
        let got = r.comm.exchange_bytes(send);
        if r.comm.rank() == 0 {
            PieceRole::Root(got)
        } else {
            PieceRole::Other
        }
    }

    /// Continues from the checkpoint pieces `pieces` (one per rank of the run that wrote
    /// them): on the same rank count each rank takes its own piece and the run goes on bit for
    /// bit; otherwise (one rank, or another count) the pieces are joined into one state whose
    /// contact histories the next rebuild takes by the particles' stable ids, and a
    /// decomposed world is split anew.
    pub(crate) fn resume_from_pieces(&mut self, pieces: &[Vec<u8>]) -> Result<(), String> {
        let decode = |b: &Vec<u8>| {
            postcard::from_bytes::<(crate::pipeline::WorldState<S>, RankPiece)>(b)
                .map_err(|e| format!("a rank's piece of the checkpoint: {e}"))
        };
        if let Some(r) = &mut self.ranks
            && r.comm.size() == pieces.len()
        {
            let (state, piece) = decode(&pieces[r.comm.rank()])?;
            state.validate(self.materials.len())?;
            r.boxes = piece.boxes;
            r.send_rows = piece.send_rows;
            r.recv_rows = piece.recv_rows;
            r.rebuilds = piece.rebuilds;
            r.span = piece.span;
            r.balance_every = piece.balance_every;
            r.imbalance = piece.imbalance;
            self.set_state(state);
            let width = self.ghost_width();
            if let Some(r) = &self.ranks {
                index_meshes_about_box(r, &mut self.state.walls, width);
            }
            return Ok(());
        }
        let mut parts = Vec::with_capacity(pieces.len());
        for b in pieces {
            let (state, _) = decode(b)?;
            state.validate(self.materials.len())?;
            parts.push(state);
        }
        let (state, carry) = join_pieces(parts).ok_or("a checkpoint without pieces")?;
        self.set_state(state);
        self.carry = Some(carry);
        if let Some(r) = self.ranks.take() {
            self.decompose(r.comm_inner()).map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    /// Splits this world over `comm`'s ranks: every rank builds the same world from the scene
    /// and keeps the particles in its box. On one rank nothing changes (the run is today's, bit for bit).
    pub fn decompose(&mut self, comm: Arc<dyn Comm>) -> Result<(), RanksError> {
        let size = comm.size();
        if size <= 1 {
            return Ok(());
        }
        let st = &self.state;

        // the cuts follow the particles, and in a scene that starts (nearly) empty the
        // regions its sources pour into (8³ sample points each); the re-balancing moves
        // them where the material goes
        let mut pts: Vec<[f64; 3]> = st
            .particles
            .position
            .iter()
            .map(|&x| pos3::<S>(x))
            .collect();
        if pts.len() < 64 * size {
            for spec in &self.flow.inserts {
                let (lo, hi) = (pos3::<S>(spec.min), pos3::<S>(spec.max));
                let at = |k: usize, i: usize| lo[k] + (hi[k] - lo[k]) * (i as f64 + 0.5) / 8.0;
                for a in 0..8 {
                    for b in 0..8 {
                        for c in 0..if S::DIM == 3 { 8 } else { 1 } {
                            pts.push([
                                at(0, a),
                                at(1, b),
                                if S::DIM == 3 { at(2, c) } else { 0.0 },
                            ]);
                        }
                    }
                }
            }
        }
        if pts.len() < size {
            return Err(RanksError::TooManyRanks {
                ranks: size,
                particles: st.particles.len(),
            });
        }
        let mut ranks = Ranks::over_points(comm, &pts);
        let periods = self.config.domain.periods();
        for (k, s) in ranks.span.iter_mut().enumerate().take(S::DIM) {
            if periods[k] > 0.0 {
                *s = Some((S::get(&self.config.domain.lo, k), periods[k]));
            }
        }
        ranks.boxes.clip_to_period(&ranks.span);
        let me = ranks.comm.rank();
        let p = &self.state.particles;
        let keep: Vec<u32> = (0..p.len() as u32)
            .filter(|&i| ranks.boxes.owner(pos3::<S>(p.position[i as usize])) == me)
            .collect();
        self.state.particles = p.gather(&keep);
        self.state.neighbors.valid = false;
        self.pipeline.vel_eval.clear();
        self.ranks = Some(ranks);
        let width = self.ghost_width();
        if let Some(r) = &self.ranks {
            index_meshes_about_box(r, &mut self.state.walls, width);
        }
        self.snapshot.keep(&self.state);
        Ok(())
    }

    /// Ghost width [m]: the largest pair distance the neighbour list can hold.
    fn ghost_width(&self) -> f64 {
        let rmax = self.state.particles.max_radius().unwrap_or(0.0);
        let r = match &self.ranks {
            Some(r) => crate::pipeline::ranks::max_over(&*r.comm, rmax),
            None => rmax,
        };
        let l = &self.state.neighbors;
        2.0 * r + l.skin + l.reach
    }

    /// Refreshes the ghost copies from their owners (positions, velocities, spins, predicted
    /// velocities) between rebuilds.
    pub(super) fn refresh_ghosts(&mut self) {
        let Some(r) = &mut self.ranks else { return };
        let p = &mut self.state.particles;
        let ev = &mut self.pipeline.vel_eval;
        let predicted = ev.len() == p.len();
        // the free liquid too in a wet scene: a bridge forming across a cut draws from both
        // particles' liquid, which each rank must see as its owner has it
        let wet = p.liquid.is_on();
        let width = 9 + if predicted { 3 } else { 0 } + usize::from(wet);
        let mut send = Vec::with_capacity(r.send_rows.len());
        for (q, rows) in r.send_rows.iter().enumerate() {
            let mut buf = Vec::with_capacity(rows.len() * width);
            for &i in rows {
                let i = i as usize;
                let (x, v, w) = (
                    S::to_3(p.position[i]),
                    S::to_3(p.velocity[i]),
                    S::ang_to_3(p.angular_velocity[i]),
                );
                buf.extend_from_slice(&[x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z]);
                if predicted {
                    let e = S::to_3(ev[i]);
                    buf.extend_from_slice(&[e.x, e.y, e.z]);
                }
                if let Some(l) = p.liquid.values() {
                    buf.push(l[i]);
                }
            }
            if !rows.is_empty() {
                send.push((q, buf));
            }
        }
        // only the ranks that share ghosts talk (the counts follow from the refresh lists)
        let from: Vec<(usize, usize)> = r
            .recv_rows
            .iter()
            .enumerate()
            .filter(|(_, rows)| !rows.is_empty())
            .map(|(q, rows)| (q, rows.len() * width))
            .collect();
        let got = r.comm.neighbour_floats(send, &from);
        let filled = from.iter().map(|&(q, _)| &r.recv_rows[q]);
        for (rows, buf) in filled.zip(&got) {
            for (&i, c) in rows.iter().zip(buf.chunks_exact(width)) {
                let i = i as usize;
                let v3 = |a: &[f64]| nalgebra::Vector3::new(a[0], a[1], a[2]);
                p.position[i] = S::from_3(v3(&c[0..3]));
                p.velocity[i] = S::from_3(v3(&c[3..6]));
                p.angular_velocity[i] = S::ang_from_3(v3(&c[6..9]));
                if predicted {
                    ev[i] = S::from_3(v3(&c[9..12]));
                }
                if let Some(l) = p.liquid.values_mut() {
                    l[i] = c[width - 1];
                }
            }
        }
    }

    /// The rebuild of a decomposed run: re-cuts the boxes when due, migrates particles to the
    /// owners of their positions with their histories, exchanges the new ghosts, and rebuilds
    /// the local list over owned rows and ghosts.
    pub(super) fn rebuild_on_ranks(&mut self) {
        let width = self.ghost_width();
        let Some(mut r) = self.ranks.take() else {
            return;
        };
        let (me, size) = (r.comm.rank(), r.comm.size());
        r.rebuilds += 1;
        let periods = self.config.domain.periods();
        if self.config.domain.any_periodic() {
            // owners are found from the wrapped positions
            crate::collision::wrap_periodic(
                &mut self.state.particles,
                &self.config.domain,
                &periods,
            );
        }
        let rebalanced = self.maybe_rebalance(&mut r);
        if rebalanced {
            // the index follows the box
            index_meshes_about_box(&r, &mut self.state.walls, width);
        }
        let p = &self.state.particles;
        let owned = p.owned();
        let predicted = self.pipeline.vel_eval.len() == p.len();
        let dest: Vec<usize> = (0..owned)
            .map(|i| r.boxes.owner(pos3::<S>(p.position[i])))
            .collect();
        // the ranks whose boxes come within the ghost width: ghosts go only to them, and so do
        // migrants (a particle moves less than the skin between rebuilds) unless the boxes
        // were just re-cut or a particle went farther (then every rank talks to every rank)
        let peers = r.boxes.peers(me, width, &periods);
        let far = dest
            .iter()
            .any(|&d| d != me && peers.binary_search(&d).is_err());
        let all_to_all = rebalanced || max_over(&*r.comm, f64::from(u8::from(far))) > 0.0;
        let before = owned + r.pending.as_ref().map_or(0, |(p, _)| p.len());
        // messages that did not decode (a defect of the build: the step trips, see below)
        let mut undecoded = 0usize;
        // 1. migrants with their histories
        let parcels = self.migrant_parcels(&dest, size, me, predicted);
        let mut bytes: Vec<Vec<u8>> = parcels
            .iter()
            .map(|pc| postcard::to_stdvec(pc).unwrap_or_default())
            .collect();
        let got = if all_to_all {
            r.comm.exchange_bytes(bytes)
        } else {
            let send = peers
                .iter()
                .map(|&q| (q, std::mem::take(&mut bytes[q])))
                .collect();
            r.comm.neighbour_bytes(send, &peers)
        };
        let arrived = self.decode_parcels(&got, &mut undecoded);
        // 2. the new owned rows: those kept, then the arrivals by source rank
        let p = &self.state.particles;
        let kept: Vec<u32> = (0..owned as u32)
            .filter(|&i| dest[i as usize] == me)
            .collect();
        let mut next = p.gather(&kept);
        let mut next_ev: Vec<S::V> = if predicted {
            kept.iter()
                .map(|&i| self.pipeline.vel_eval[i as usize])
                .collect()
        } else {
            Vec::new()
        };
        for pc in &arrived {
            let all: Vec<u32> = (0..pc.particles.len() as u32).collect();
            next.extend_rows(&pc.particles, &all);
            next_ev.extend_from_slice(&pc.vel_eval);
        }
        // poured particles of this box
        if let Some((poured, v)) = r.pending.take() {
            let all: Vec<u32> = (0..poured.len() as u32).collect();
            next.extend_rows(&poured, &all);
            if predicted {
                next_ev.extend_from_slice(&v);
            }
        }
        // 3. ghosts of the new owned rows for the peers
        let new_owned = next.len();
        let (ghost_send, ghosts) =
            self.exchange_ghosts(&r, (&next, &next_ev), &peers, width, &mut undecoded);
        // every particle is owned once after the migration as before it (one gather a rebuild)
        let [b, a, u] = crate::pipeline::ranks::sums_over(
            &*r.comm,
            [before as f64, new_owned as f64, undecoded as f64],
        );
        if b != a || u > 0.0 {
            r.lost = Some((b as u64, a as u64));
        }
        let mut ghost_from = Vec::new();
        for (&q, pc) in peers.iter().zip(&ghosts) {
            let all: Vec<u32> = (0..pc.particles.len() as u32).collect();
            next.extend_rows(&pc.particles, &all);
            next_ev.extend_from_slice(&pc.vel_eval);
            ghost_from.extend(std::iter::repeat_n(q as u32, pc.particles.len()));
        }
        next.set_ghosts(next.len() - new_owned);
        // 4. where each new row was in the list being replaced, and the arrived histories
        // (and those of a resume from another rank count)
        let mut rows = self.rank_rows(&next, &arrived);
        if let Some(c) = self.carry.take() {
            rows.absorb(c);
        }
        self.state.particles = next;
        self.pipeline.vel_eval = next_ev;
        let st = &mut self.state;
        crate::collision::rebuild_on_rank(
            &mut st.particles,
            &st.walls,
            &self.config.domain,
            &mut st.neighbors,
            &mut self.pipeline.grid,
            self.config.sort_particles,
            self.config.threads,
            Some(&rows),
        );
        let order = self.pipeline.grid.last_order().to_vec();
        if self.config.sort_particles && self.pipeline.vel_eval.len() == order.len() {
            let old = std::mem::take(&mut self.pipeline.vel_eval);
            self.pipeline
                .vel_eval
                .extend(order.iter().map(|&o| old[o as usize]));
        }
        // 5. refresh lists after the sort, ordered by stable id on both sides
        self.ghost_lists(&mut r, &ghost_send, &ghost_from, &order, new_owned);
        self.pipeline.min_radius = None;
        self.ranks = Some(r);
    }

    /// The parcels of `msgs` (one per source), an empty one in place of each that does not
    /// decode (counted in `undecoded`).
    fn decode_parcels(&self, msgs: &[Vec<u8>], undecoded: &mut usize) -> Vec<Parcel<S>> {
        msgs.iter()
            .map(|b| {
                postcard::from_bytes(b).unwrap_or_else(|_| {
                    *undecoded += 1;
                    self.empty_parcel()
                })
            })
            .collect()
    }

    /// Sends every peer a copy of each new owned row of `next` (with its predicted velocity
    /// in `next_ev` where there are any) within the ghost `width` [m] of the peer's box, and
    /// receives the peers' copies: the rows sent to each rank, and the parcels received, in
    /// `peers`' order. Every ghost goes to a peer: its owner's box is within `width` of it.
    fn exchange_ghosts(
        &self,
        r: &Ranks<S>,
        (next, next_ev): (&ParticleSet<S>, &[S::V]),
        peers: &[usize],
        width: f64,
        undecoded: &mut usize,
    ) -> (Vec<Vec<u32>>, Vec<Parcel<S>>) {
        let periods = self.config.domain.periods();
        let predicted = !next_ev.is_empty();
        let mut ghost_send: Vec<Vec<u32>> = vec![Vec::new(); r.comm.size()];
        for i in 0..next.len() {
            let x = pos3::<S>(next.position[i]);
            for &q in peers {
                if r.boxes.periodic_distance(q, x, &periods) < width {
                    ghost_send[q].push(i as u32);
                }
            }
        }
        let send: Vec<(usize, Vec<u8>)> = peers
            .iter()
            .map(|&q| {
                let rows = &ghost_send[q];
                let pc = Parcel::<S> {
                    particles: next.gather(rows),
                    vel_eval: if predicted {
                        rows.iter().map(|&i| next_ev[i as usize]).collect()
                    } else {
                        Vec::new()
                    },
                    ..self.empty_parcel()
                };
                (q, postcard::to_stdvec(&pc).unwrap_or_default())
            })
            .collect();
        let got = r.comm.neighbour_bytes(send, peers);
        (ghost_send, self.decode_parcels(&got, undecoded))
    }

    fn empty_parcel(&self) -> Parcel<S> {
        let layout = self.state.neighbors.history.layout();
        Parcel {
            particles: self.state.particles.clone_empty(),
            vel_eval: Vec::new(),
            pair_keys: Vec::new(),
            pairs: ContactHistory::new(layout),
            wall_keys: Vec::new(),
            walls: ContactHistory::new(layout),
        }
    }

    /// One parcel per rank with the owned particles leaving for it (`dest`: each owned row's
    /// new owner) and every history entry they have.
    fn migrant_parcels(
        &self,
        dest: &[usize],
        size: usize,
        me: usize,
        predicted: bool,
    ) -> Vec<Parcel<S>> {
        let p = &self.state.particles;
        let l = &self.state.neighbors;
        let mut rows: Vec<Vec<u32>> = vec![Vec::new(); size];
        for (i, &d) in dest.iter().enumerate() {
            if d != me {
                rows[d].push(i as u32);
            }
        }
        let mut out: Vec<Parcel<S>> = rows
            .iter()
            .map(|rs| Parcel {
                particles: p.gather(rs),
                vel_eval: if predicted {
                    rs.iter()
                        .map(|&i| self.pipeline.vel_eval[i as usize])
                        .collect()
                } else {
                    Vec::new()
                },
                ..self.empty_parcel()
            })
            .collect();
        if !l.valid {
            return out;
        }
        let leaving = |i: usize| (i < dest.len() && dest[i] != me).then(|| dest[i]);
        let mut pair_src: Vec<Vec<usize>> = vec![Vec::new(); size];
        for i in 0..l.offsets.len().saturating_sub(1) {
            for k in l.offsets[i] as usize..l.offsets[i + 1] as usize {
                let j = l.partner[k] as usize;
                let (di, dj) = (leaving(i), leaving(j));
                let key = (p.id[i], p.id[j]);
                if let Some(d) = di {
                    out[d].pair_keys.push(key);
                    pair_src[d].push(k);
                }
                if let Some(d) = dj
                    && Some(d) != di
                {
                    out[d].pair_keys.push(key);
                    pair_src[d].push(k);
                }
            }
        }
        let mut wall_src: Vec<Vec<usize>> = vec![Vec::new(); size];
        for (k, &(i, prim)) in l.wall_pairs.iter().enumerate() {
            if let Some(d) = leaving(i as usize) {
                out[d].wall_keys.push((p.id[i as usize], prim));
                wall_src[d].push(k);
            }
        }
        for (d, pc) in out.iter_mut().enumerate() {
            pc.pairs = l.history.select(&pair_src[d]);
            pc.walls = l.wall_history.select(&wall_src[d]);
        }
        out
    }

    /// The origins of the rows of `next` in the list being replaced (by stable id: a row this
    /// rank held, owned or ghost) and the histories that arrived in `arrived`.
    fn rank_rows(&self, next: &ParticleSet<S>, arrived: &[Parcel<S>]) -> RankRows<S> {
        let p = &self.state.particles;
        let valid = self.state.neighbors.valid;
        let slot: HashMap<u64, u32> = if valid {
            p.id.iter()
                .enumerate()
                .map(|(k, &id)| (id, k as u32))
                .collect()
        } else {
            HashMap::new()
        };
        let origin = next
            .id
            .iter()
            .map(|id| slot.get(id).copied().unwrap_or(NEW_ORIGIN))
            .collect();
        let layout = self.state.neighbors.history.layout();
        let mut rows = RankRows {
            origin,
            pairs: HashMap::new(),
            history: ContactHistory::new(layout),
            walls: HashMap::new(),
            wall_history: ContactHistory::new(layout),
        };
        for pc in arrived {
            let base = rows.history.len();
            for (e, &key) in pc.pair_keys.iter().enumerate() {
                rows.pairs.entry(key).or_insert(base + e);
            }
            rows.history.append(&pc.pairs);
            let base = rows.wall_history.len();
            for (e, &key) in pc.wall_keys.iter().enumerate() {
                rows.walls.entry(key).or_insert(base + e);
            }
            rows.wall_history.append(&pc.walls);
        }
        rows
    }

    /// The refresh lists after the local rebuild's sort (`order[new] = row before the sort`):
    /// the owned rows sent to each rank and the ghost rows filled from each, both by stable id.
    fn ghost_lists(
        &self,
        r: &mut Ranks<S>,
        sent: &[Vec<u32>],
        ghost_from: &[u32],
        order: &[u32],
        new_owned: usize,
    ) {
        let p = &self.state.particles;
        let n = p.len();
        // row before the sort → row after
        let mut after = vec![0u32; n];
        if order.len() == n {
            for (k, &o) in order.iter().enumerate() {
                after[o as usize] = k as u32;
            }
        } else {
            for (k, a) in after.iter_mut().enumerate() {
                *a = k as u32;
            }
        }
        let by_id = |mut rows: Vec<u32>| {
            rows.sort_unstable_by_key(|&i| p.id[i as usize]);
            rows
        };
        r.send_rows = sent
            .iter()
            .map(|rows| by_id(rows.iter().map(|&i| after[i as usize]).collect()))
            .collect();
        let mut recv: Vec<Vec<u32>> = vec![Vec::new(); r.send_rows.len()];
        for (g, &q) in ghost_from.iter().enumerate() {
            recv[q as usize].push(after[new_owned + g]);
        }
        r.recv_rows = recv.into_iter().map(by_id).collect();
    }

    /// Re-cuts the boxes at every `balance_every`-th rebuild when the busiest rank holds more
    /// than `1 + imbalance` times the mean ([`Boxes::bisect_over`]: histograms, not the
    /// positions, go between the ranks); true when it did.
    fn maybe_rebalance(&self, r: &mut Ranks<S>) -> bool {
        if r.balance_every == 0 || r.rebuilds % r.balance_every != 0 {
            return false;
        }
        let p = &self.state.particles;
        let counts = r.comm.all_gather(&[p.owned() as f64]);
        let total: f64 = counts.iter().sum();
        let mean = total / counts.len() as f64;
        let busiest = counts.iter().copied().fold(0.0, f64::max);
        if mean <= 0.0 || busiest <= (1.0 + r.imbalance) * mean {
            return false;
        }
        let mine: Vec<[f64; 3]> = p.position[..p.owned()]
            .iter()
            .map(|&x| pos3::<S>(x))
            .collect();
        // the cuts of all ranks' positions without gathering them (histograms per cut)
        r.boxes = Boxes::bisect_over(&*r.comm, &mine, S::DIM);
        r.boxes.clip_to_period(&r.span);
        true
    }
}

/// The pieces of a decomposed run's checkpoint joined into one state (owned rows in rank order;
/// its neighbour list is empty).
pub fn joined_state<S: Space>(
    pieces: &[Vec<u8>],
) -> Result<crate::pipeline::WorldState<S>, String> {
    let mut parts = Vec::with_capacity(pieces.len());
    for b in pieces {
        let (state, _) = postcard::from_bytes::<(crate::pipeline::WorldState<S>, RankPiece)>(b)
            .map_err(|e| format!("a rank's piece of the checkpoint: {e}"))?;
        parts.push(state);
    }
    join_pieces(parts)
        .map(|(s, _)| s)
        .ok_or_else(|| "a checkpoint without pieces".to_string())
}

/// One state from the ranks' checkpoint states: their owned particles in rank order, the
/// per-rank flow tallies and contact counts summed, the rest (time, ledger, sources, machine)
/// from rank 0's; its neighbour list is empty and the returned [`RankRows`] hold every
/// contact history by the particles' stable ids (a pair across a cut from the lower rank).
fn join_pieces<S: Space>(
    parts: Vec<crate::pipeline::WorldState<S>>,
) -> Option<(crate::pipeline::WorldState<S>, RankRows<S>)> {
    let mut it = parts.into_iter();
    let mut first = it.next()?;
    let layout = first.neighbors.history.layout();
    let mut carry = RankRows {
        origin: Vec::new(),
        pairs: HashMap::new(),
        history: ContactHistory::new(layout),
        walls: HashMap::new(),
        wall_history: ContactHistory::new(layout),
    };
    let collect = |st: &crate::pipeline::WorldState<S>, carry: &mut RankRows<S>| {
        let (p, l) = (&st.particles, &st.neighbors);
        if !l.valid {
            return;
        }
        let mut pair_src = Vec::new();
        for i in 0..l.offsets.len().saturating_sub(1) {
            for k in l.offsets[i] as usize..l.offsets[i + 1] as usize {
                let key = (p.id[i], p.id[l.partner[k] as usize]);
                if !carry.pairs.contains_key(&key) && !carry.pairs.contains_key(&(key.1, key.0)) {
                    carry
                        .pairs
                        .insert(key, carry.history.len() + pair_src.len());
                    pair_src.push(k);
                }
            }
        }
        carry.history.append(&l.history.select(&pair_src));
        let mut wall_src = Vec::new();
        for (k, &(i, prim)) in l.wall_pairs.iter().enumerate() {
            let key = (p.id[i as usize], prim);
            if let std::collections::hash_map::Entry::Vacant(e) = carry.walls.entry(key) {
                e.insert(carry.wall_history.len() + wall_src.len());
                wall_src.push(k);
            }
        }
        carry.wall_history.append(&l.wall_history.select(&wall_src));
    };
    collect(&first, &mut carry);
    let owned: Vec<u32> = (0..first.particles.owned() as u32).collect();
    let mut particles = first.particles.gather(&owned);
    let sum = |x: &mut crate::features::Tally, y: &crate::features::Tally| {
        x.count += y.count;
        x.mass += y.mass;
    };
    let add = |a: &mut Vec<crate::features::Tally>, b: &[crate::features::Tally]| {
        for (x, y) in a.iter_mut().zip(b) {
            sum(x, y);
        }
    };
    for st in it {
        collect(&st, &mut carry);
        let rows: Vec<u32> = (0..st.particles.owned() as u32).collect();
        particles.extend_rows(&st.particles, &rows);
        let (f, g) = (&mut first.flow, &st.flow);
        sum(&mut f.initial, &g.initial);
        add(&mut f.deleted, &g.deleted);
        add(&mut f.crossed, &g.crossed);
        add(&mut f.removed, &g.removed);
        first.last_contacts.0 += st.last_contacts.0;
        first.last_contacts.1 += st.last_contacts.1;
    }
    carry.origin = vec![NEW_ORIGIN; particles.len()];
    first.particles = particles;
    let mut list = crate::collision::NeighborList::new(first.neighbors.skin);
    list.reach = first.neighbors.reach;
    list.builds = first.neighbors.builds;
    list.set_history_layout(layout);
    first.neighbors = list;
    // rank 0's index held only the triangles about its box: the joined state indexes all
    for m in &mut first.walls.meshes {
        m.index_all();
    }
    Some((first, carry))
}

/// Narrows the triangle index of every fixed mesh wall to the cells about rank `r`'s box
/// grown by twice the ghost width `width` [m] (the particles a rank handles, owned rows
/// and ghosts, lie within `width` of its box at a rebuild, and a wall query reaches less
/// than `width` farther). Moving meshes keep the whole index; a query beyond the narrowed
/// cells scans every triangle ([`MeshGeom::index_within`]), so contacts never depend on it.
///
/// [`MeshGeom::index_within`]: crate::walls::MeshGeom::index_within
fn index_meshes_about_box<S: Space>(r: &Ranks<S>, walls: &mut WallSet, width: f64) {
    let me = r.comm.rank();
    let margin = 2.0 * width;
    let lo = nalgebra::Vector3::from(r.boxes.lo[me]).add_scalar(-margin);
    let hi = nalgebra::Vector3::from(r.boxes.hi[me]).add_scalar(margin);
    let WallSet { walls, meshes, .. } = walls;
    for m in meshes {
        let Some(w) = walls.get(m.wall as usize) else {
            continue;
        };
        if !matches!(w.motion, crate::walls::Motion::Fixed) {
            m.index_all();
            continue;
        }
        // the mesh's box in the world, cut to the rank's grown box, back in the mesh's frame
        let corners = |a: nalgebra::Vector3<f64>, b: nalgebra::Vector3<f64>| {
            (0..8).map(move |k| {
                nalgebra::Vector3::new(
                    if k & 1 == 0 { a.x } else { b.x },
                    if k & 2 == 0 { a.y } else { b.y },
                    if k & 4 == 0 { a.z } else { b.z },
                )
            })
        };
        let bounds = |pts: &mut dyn Iterator<Item = nalgebra::Vector3<f64>>| {
            pts.fold(
                (
                    nalgebra::Vector3::repeat(f64::INFINITY),
                    nalgebra::Vector3::repeat(f64::NEG_INFINITY),
                ),
                |(l, h), p| (l.inf(&p), h.sup(&p)),
            )
        };
        let (wlo, whi) = bounds(&mut corners(m.lo, m.hi).map(|p| w.pose.to_world(p)));
        let (clo, chi) = (wlo.sup(&lo), whi.inf(&hi));
        if (0..3).any(|a| clo[a] > chi[a]) {
            // the rank's box does not come near the mesh
            m.index_nothing();
            continue;
        }
        let (blo, bhi) = bounds(&mut corners(clo, chi).map(|p| w.pose.to_body(p)));
        m.index_within(blo, bhi);
    }
}

/// Largest value over the ranks.
pub fn max_over(comm: &dyn Comm, x: f64) -> f64 {
    comm.all_gather(&[x])
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Ranks as threads of one process, for tests and for running a decomposition without MPI:
/// [`LocalComm::group`] makes one communicator per rank.
#[derive(Debug)]
pub struct LocalComm {
    rank: usize,
    shared: Arc<LocalShared>,
}

#[derive(Debug)]
struct LocalShared {
    size: usize,
    barrier: std::sync::Barrier,
    /// mailboxes: `slots[to][from]`
    bytes: std::sync::Mutex<Vec<Vec<Vec<u8>>>>,
    floats: std::sync::Mutex<Vec<Vec<Vec<f64>>>>,
}

impl LocalComm {
    /// Communicators of `size` ranks sharing one process.
    pub fn group(size: usize) -> Vec<Arc<dyn Comm>> {
        let shared = Arc::new(LocalShared {
            size,
            barrier: std::sync::Barrier::new(size),
            bytes: std::sync::Mutex::new(vec![vec![Vec::new(); size]; size]),
            floats: std::sync::Mutex::new(vec![vec![Vec::new(); size]; size]),
        });
        (0..size)
            .map(|rank| {
                Arc::new(LocalComm {
                    rank,
                    shared: shared.clone(),
                }) as Arc<dyn Comm>
            })
            .collect()
    }

    fn swap<T: Default + Clone>(
        &self,
        boxes: &std::sync::Mutex<Vec<Vec<T>>>,
        send: Vec<T>,
    ) -> Vec<T> {
        let me = self.rank;
        {
            let mut b = boxes.lock().unwrap_or_else(|e| e.into_inner());
            for (to, msg) in send.into_iter().enumerate() {
                b[to][me] = msg;
            }
        }
        self.shared.barrier.wait();
        let got = {
            let mut b = boxes.lock().unwrap_or_else(|e| e.into_inner());
            std::mem::replace(&mut b[me], vec![T::default(); self.shared.size])
        };
        // nobody writes the next round before every rank took its mail
        self.shared.barrier.wait();
        got
    }
}

impl Comm for LocalComm {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.shared.size
    }
    fn exchange_bytes(&self, send: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        self.swap(&self.shared.bytes, send)
    }
    fn exchange_floats(&self, send: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
        self.swap(&self.shared.floats, send)
    }
    fn all_gather(&self, values: &[f64]) -> Vec<f64> {
        let got = self.exchange_floats(vec![values.to_vec(); self.shared.size]);
        got.concat()
    }
}

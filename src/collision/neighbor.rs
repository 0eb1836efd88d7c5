//! Contact search: a cell grid and a Verlet neighbour list with a skin.
//!
//! The list holds every particle pair closer than `r_i + r_j + skin` (half list, `i < j`, rows
//! sorted by partner) and every particle within `r + skin` of a wall primitive. It is rebuilt when
//! the summed largest displacement of any particle or wall surface point since the last build exceeds half the
//! skin, so no contact can be missed in between. At each rebuild particles are reordered by cell
//! (cache-friendly traversal), periodic positions are wrapped, and each pair's contact history
//! (shear spring, rolling spring, adhesive [`Bond`]) is carried over to the new list by pair
//! identity. Building is O(N).
//!
//! Adhesive scenes whose liquid bridges outlast the contact widen the list by the `reach`
//! [m]: it holds every pair closer than `r_i + r_j + reach + skin` (and every particle within
//! `r + reach + skin` of a wall), so a bridge, which ruptures at a gap below `reach`, stays
//! listed while it lasts; with `reach = 0` the list is the dry one.

use crate::contact::{Bond, Carry, ContactHistory, HistoryLayout};
use crate::data::{ClumpMember, ParticleSet};
use crate::math::{Linear, Space};
use crate::walls::WallSet;
use serde::{Deserialize, Serialize};

/// Periodicity and extent of the simulation box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Domain<S: Space> {
    /// lower corner [m] (used on periodic axes)
    pub lo: S::V,
    /// upper corner [m] (used on periodic axes)
    pub hi: S::V,
    /// periodic flag per axis
    pub periodic: [bool; 3],
}

impl<S: Space> Domain<S> {
    /// True when any axis is periodic.
    pub fn any_periodic(&self) -> bool {
        self.periodic[..S::DIM].iter().any(|&p| p)
    }
    /// Period length per axis [m], 0 on open axes.
    pub fn periods(&self) -> [f64; 3] {
        let mut l = [0.0; 3];
        for (k, lk) in l.iter_mut().enumerate().take(S::DIM) {
            if self.periodic[k] {
                *lk = S::get(&self.hi, k) - S::get(&self.lo, k);
            }
        }
        l
    }
}

/// Applies the minimum-image convention to a separation vector `d` [m] given the periods `l`.
#[inline(always)]
pub fn min_image<S: Space>(d: &mut S::V, l: &[f64; 3]) {
    for (k, &lk) in l.iter().enumerate().take(S::DIM) {
        if lk > 0.0 {
            let c = S::get_mut(d, k);
            if *c > 0.5 * lk {
                *c -= lk;
            } else if *c < -0.5 * lk {
                *c += lk;
            }
        }
    }
}

/// Particle–particle neighbour list with contact history (CSR, half list).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct NeighborList<S: Space> {
    /// row start of particle i in `partner` (length N + 1)
    pub offsets: Vec<u32>,
    /// partner slot j > i of each pair
    pub partner: Vec<u32>,
    /// contact history of each pair (shear spring, rolling spring, bond, normal-law state)
    pub history: ContactHistory<S>,
    /// particle–wall candidates: (particle slot, wall primitive), sorted
    pub wall_pairs: Vec<(u32, u32)>,
    /// contact history of each particle–wall pair, likewise
    pub wall_history: ContactHistory<S>,
    /// extra interaction range beyond touching [m]: the largest rupture distance of a liquid
    /// bridge (0 without bridges)
    #[serde(default)]
    pub reach: f64,
    /// skin [m]
    pub skin: f64,
    /// sum over the steps since the last build of the largest particle displacement of each
    /// step [m]: a bound on every particle's displacement that costs nothing to keep
    /// (infinite: a rebuild is due)
    pub travelled: f64,
    /// every wall's pose (pivot displacement [m], rotation) at the last build, for the bound
    /// on how far wall surfaces moved since ([`WallSet::moved_since`])
    pub wall_reference: Vec<(nalgebra::Vector3<f64>, nalgebra::UnitQuaternion<f64>)>,
    /// the particles' positions at the last build [m], for the exact displacement check
    pub reference: Vec<S::V>,
    /// number of builds so far
    pub builds: u64,
    /// false until the first build
    pub valid: bool,
}

impl<S: Space> NeighborList<S> {
    /// An empty list with the given skin [m]; the first step builds it.
    pub fn new(skin: f64) -> Self {
        Self {
            offsets: vec![0],
            partner: Vec::new(),
            history: ContactHistory::default(),
            wall_pairs: Vec::new(),
            wall_history: ContactHistory::default(),
            reach: 0.0,
            skin,
            travelled: 0.0,
            wall_reference: Vec::new(),
            reference: Vec::new(),
            builds: 0,
            valid: false,
        }
    }

    /// Sets the history columns kept (from the contact law, see
    /// [`crate::contact::ContactModel::history_layout`]).
    pub fn set_history_layout(&mut self, layout: HistoryLayout) {
        self.history.set_layout(layout);
        self.wall_history.set_layout(layout);
    }

    /// True when the list must be rebuilt before the next force evaluation (`position` [m]:
    /// the particles' current positions; `walls` at their current poses).
    ///
    /// A pair left out at the last build was at least the skin `s` farther apart than touching
    /// (plus the bridges' reach), so it can touch only when its two particles moved
    /// `d_i + d_j > s` since; a particle and a wall when `d_i + D > s`, `D` the wall's motion
    /// bound since the build (its pose then against its pose now, so a spinning pulley or a
    /// vibrating plate counts what it really moved, not the sum of its steps). So the list is
    /// rebuilt when the two largest displacements `d₁ + d₂` since the build, or `d₁ + D`,
    /// exceed the skin (the pair form of LAMMPS' "half the skin" check, which allows
    /// `d₁ ≤ s/2` only: one fast particle among slow ones may move almost the whole skin
    /// here). The exact displacements are measured (one pass over the positions) only once
    /// the free bound [`NeighborList::travelled`] no longer rules a rebuild out.
    pub fn needs_rebuild(&self, position: &[S::V], walls: &WallSet, threads: usize) -> bool {
        match self.rebuild_bound(position, walls) {
            RebuildBound::Now => true,
            RebuildBound::Free => false,
            RebuildBound::Measure => {
                let (d1, d2) = self.largest_displacements(position, threads);
                self.exceeds_skin(d1, d2, walls)
            }
        }
    }

    /// The first, free part of [`NeighborList::needs_rebuild`] (`position` [m]: every row of
    /// the list): whether the list is out of date already, or
    /// the bound [`NeighborList::travelled`] rules a rebuild out, or only the exact
    /// displacements can tell.
    pub fn rebuild_bound(&self, position: &[S::V], walls: &WallSet) -> RebuildBound {
        let s = self.skin;
        if !self.valid || !self.travelled.is_finite() || self.reference.len() != position.len() {
            return RebuildBound::Now;
        }
        let wall = walls.moved_since(&self.wall_reference);
        if wall > s {
            return RebuildBound::Now;
        }
        if 2.0 * self.travelled <= s && self.travelled + wall <= s {
            return RebuildBound::Free;
        }
        RebuildBound::Measure
    }

    /// The two largest distances [m] of the rows of `position` [m] from their positions at
    /// the last build.
    pub fn largest_displacements(&self, position: &[S::V], threads: usize) -> (f64, f64) {
        let n = position.len().min(self.reference.len());
        two_largest_displacements::<S>(&position[..n], &self.reference[..n], threads)
    }

    /// Whether particles that moved `d1 ≥ d2` [m] (the two largest displacements since the
    /// build) may have brought a pair, or a particle and a wall, into touch.
    pub fn exceeds_skin(&self, d1: f64, d2: f64, walls: &WallSet) -> bool {
        let s = self.skin;
        let wall = walls.moved_since(&self.wall_reference);
        d1 + d2 > s || d1 + wall > s
    }

    /// Returns the liquid of every bridge of a particle whose `keep` entry is false to the
    /// bridge's particles (half each; all of it to the particle of a wall bridge) and removes
    /// those bridges, so the liquid leaves with the particles that leave; call before
    /// [`NeighborList::compact`] with the same mask. `liquid` is the particles' free-liquid
    /// column [m³] (empty: nothing to do).
    pub fn release_bonds(&mut self, keep: &[bool], liquid: &mut [f64]) {
        let n = self.offsets.len().saturating_sub(1);
        if !self.history.layout().bond || liquid.len() != n || keep.len() != n {
            return;
        }
        if self.history.bond.len() == self.partner.len() {
            for i in 0..n {
                for k in self.offsets[i] as usize..self.offsets[i + 1] as usize {
                    let j = self.partner[k] as usize;
                    let b = &mut self.history.bond[k];
                    if b.liquid > 0.0 && !(keep[i] && keep[j]) {
                        liquid[i] += 0.5 * b.liquid;
                        liquid[j] += 0.5 * b.liquid;
                        *b = Bond::default();
                    }
                }
            }
        }
        if self.wall_history.bond.len() == self.wall_pairs.len() {
            for (b, &(i, _)) in self.wall_history.bond.iter_mut().zip(&self.wall_pairs) {
                if b.liquid > 0.0 && !keep[i as usize] {
                    liquid[i as usize] += b.liquid;
                    *b = Bond::default();
                }
            }
        }
    }

    /// Total liquid held in bridges [m³] (particle pairs and particle–wall pairs).
    pub fn bridge_liquid(&self) -> f64 {
        self.history
            .bond
            .iter()
            .chain(&self.wall_history.bond)
            .map(|b| b.liquid)
            .sum()
    }

    /// Number of liquid bridges (particle pairs, particle–wall pairs).
    pub fn bridge_count(&self) -> (usize, usize) {
        let count = |v: &[Bond]| v.iter().filter(|b| b.liquid > 0.0).count();
        (count(&self.history.bond), count(&self.wall_history.bond))
    }

    /// Drops the rows, partners and wall candidates of the particles whose `keep` entry is false
    /// and renumbers the rest, keeping every remaining pair's history (after
    /// [`crate::data::ParticleSet::retain`] with the same mask).
    pub fn compact(&mut self, keep: &[bool]) {
        let n = self.offsets.len().saturating_sub(1);
        if !self.valid || keep.len() != n {
            self.valid = false;
            return;
        }
        // the new slot of a kept particle: the number of kept particles before it
        let mut new_slot = Vec::with_capacity(n);
        let mut next = 0u32;
        for &k in keep {
            new_slot.push(next);
            next += u32::from(k);
        }
        let mut offsets = Vec::with_capacity(next as usize + 1);
        offsets.push(0u32);
        let (mut partner, mut kept) = (Vec::new(), Vec::new());
        for i in 0..n {
            if !keep[i] {
                continue;
            }
            for k in self.offsets[i] as usize..self.offsets[i + 1] as usize {
                let j = self.partner[k] as usize;
                if keep[j] {
                    partner.push(new_slot[j]);
                    kept.push(k);
                }
            }
            offsets.push(partner.len() as u32);
        }
        self.offsets = offsets;
        self.partner = partner;
        self.history = self.history.select(&kept);
        let mut pairs = Vec::new();
        kept.clear();
        for (k, &(i, pi)) in self.wall_pairs.iter().enumerate() {
            if keep[i as usize] {
                pairs.push((new_slot[i as usize], pi));
                kept.push(k);
            }
        }
        self.wall_pairs = pairs;
        self.wall_history = self.wall_history.select(&kept);
        if self.reference.len() == n {
            let mut k = 0;
            self.reference.retain(|_| {
                k += 1;
                keep[k - 1]
            });
        }
    }

    /// Gives `count` particles appended to the set empty rows, and asks for a rebuild (which
    /// finds their contacts and keeps every existing pair's history).
    pub fn append_rows(&mut self, count: usize) {
        let last = self.offsets.last().copied().unwrap_or(0);
        self.offsets.extend(std::iter::repeat_n(last, count));
        self.travelled = f64::INFINITY;
    }

    /// Adds one step's largest particle displacement [m] to [`NeighborList::travelled`].
    pub fn add_motion(&mut self, particle: f64) {
        self.travelled += particle;
    }

    /// Number of candidate particle pairs.
    pub fn pairs(&self) -> usize {
        self.partner.len()
    }
}

/// What the free bound of the rebuild check says (see [`NeighborList::rebuild_bound`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RebuildBound {
    /// rebuild now (the list is out of date, or a wall moved the whole skin)
    Now,
    /// no rebuild: the bound on the motion since the build rules it out
    Free,
    /// the exact displacements decide
    Measure,
}

/// Scratch of the cell grid, kept between builds to avoid allocation.
#[derive(Clone, Debug, Default)]
pub struct GridScratch {
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    order: Vec<u32>,
    new_offsets: Vec<u32>,
    new_partner: Vec<u32>,
    cell_len: Vec<u32>,
    keys: Vec<(bool, u64, u32)>,
    old_slot: Vec<u32>,
    pos3: Vec<nalgebra::Vector3<f64>>,
    wall_found: Vec<(u32, u32)>,
    /// per-thread scratch of the row search (kept between rebuilds)
    blocks: Vec<RowBlock>,
}

/// One thread's share of the row search of [`build_rows`]: its rows' partners and row ends
/// (relative to the block), and its search scratch.
#[derive(Clone, Debug, Default)]
struct RowBlock {
    cells: Vec<usize>,
    /// the cell whose neighbour cells `cells` holds
    cells_of: Option<usize>,
    row: Vec<u32>,
    partner: Vec<u32>,
    ends: Vec<u32>,
}

/// Rows from which a rebuild hands its scratch back to the allocator when it ends
/// ([`GridScratch::release`]).
pub const RELEASE_ROWS: usize = 1 << 16;

impl GridScratch {
    /// Frees the buffers only a rebuild uses (cells, sort keys, the row search's blocks, the old
    /// list's rows swapped out, the 3-D positions of the wall search), keeping the slot order
    /// of the last rebuild ([`GridScratch::last_order`]). A rebuild of [`RELEASE_ROWS`] rows or
    /// more does this at its end: kept, these buffers would hold ~100 B per particle between
    /// rebuilds, and allocating them afresh costs little beside a rebuild of that size.
    pub fn release(&mut self) {
        let old_slot = std::mem::take(&mut self.old_slot);
        *self = Self {
            old_slot,
            ..Self::default()
        };
    }

    /// Slot order of the last rebuild: new slot `k` held old slot `last_order()[k]`.
    pub fn last_order(&self) -> &[u32] {
        &self.old_slot
    }
}

/// Morton (Z-order) key of integer cell coordinates `q` in `dim` dimensions.
fn morton(q: [u64; 3], dim: usize) -> u64 {
    fn spread3(mut x: u64) -> u64 {
        x &= 0x1f_ffff;
        x = (x | x << 32) & 0x1f00000000ffff;
        x = (x | x << 16) & 0x1f0000ff0000ff;
        x = (x | x << 8) & 0x100f00f00f00f00f;
        x = (x | x << 4) & 0x10c30c30c30c30c3;
        (x | x << 2) & 0x1249249249249249
    }
    fn spread2(mut x: u64) -> u64 {
        x &= 0xffff_ffff;
        x = (x | x << 16) & 0x0000ffff0000ffff;
        x = (x | x << 8) & 0x00ff00ff00ff00ff;
        x = (x | x << 4) & 0x0f0f0f0f0f0f0f0f;
        x = (x | x << 2) & 0x3333333333333333;
        (x | x << 1) & 0x5555555555555555
    }
    if dim == 3 {
        spread3(q[0]) | spread3(q[1]) << 1 | spread3(q[2]) << 2
    } else {
        spread2(q[0]) | spread2(q[1]) << 1
    }
}

/// Rebuilds the neighbour list: wraps periodic positions, sorts particles by cell and carries
/// contact histories over. Returns nothing; `list.travelled` is reset.
pub fn rebuild<S: Space>(
    particles: &mut ParticleSet<S>,
    walls: &WallSet,
    domain: &Domain<S>,
    list: &mut NeighborList<S>,
    scratch: &mut GridScratch,
    sort: bool,
    threads: usize,
) {
    rebuild_on_rank(particles, walls, domain, list, scratch, sort, threads, None);
}

/// Where the rows of a rank's new particle set come from, and the contact histories that
/// migrated with particles from other ranks (see [`crate::pipeline::ranks`]).
#[derive(Clone, Debug)]
pub struct RankRows<S: Space> {
    /// slot in the list being replaced of each row of the new set, [`NEW_ORIGIN`] for a
    /// row this rank did not hold
    pub origin: Vec<u32>,
    /// pair histories that arrived: `(row id, partner id)` → entry of `history`, stored as the
    /// sender's row particle's displacement relative to its partner
    pub pairs: std::collections::HashMap<(u64, u64), usize>,
    /// the arrived pair histories
    pub history: ContactHistory<S>,
    /// wall histories that arrived: `(particle id, wall primitive)` → entry of `wall_history`
    pub walls: std::collections::HashMap<(u64, u32), usize>,
    /// the arrived wall histories
    pub wall_history: ContactHistory<S>,
}

impl<S: Space> RankRows<S> {
    /// Adds the arrived histories of `other` (entries this one has win).
    pub fn absorb(&mut self, other: RankRows<S>) {
        let base = self.history.len();
        for (key, e) in other.pairs {
            self.pairs.entry(key).or_insert(base + e);
        }
        self.history.append(&other.history);
        let base = self.wall_history.len();
        for (key, e) in other.walls {
            self.walls.entry(key).or_insert(base + e);
        }
        self.wall_history.append(&other.wall_history);
    }
}

/// [`RankRows::origin`] of a row the rank did not hold.
pub const NEW_ORIGIN: u32 = u32::MAX;

/// [`rebuild`] on one rank of a decomposed run: the particles' last
/// [`ParticleSet::ghosts`] rows are ghosts, sorted behind the owned rows; ghost rows list no
/// partner (a ghost pair is computed by its owners) and no wall; histories are carried from
/// the old list through `rows.origin`, else from the histories that arrived with migrating
/// particles. `rows = None` is the one-rank rebuild.
#[allow(clippy::too_many_arguments)]
pub fn rebuild_on_rank<S: Space>(
    particles: &mut ParticleSet<S>,
    walls: &WallSet,
    domain: &Domain<S>,
    list: &mut NeighborList<S>,
    scratch: &mut GridScratch,
    sort: bool,
    threads: usize,
    rows: Option<&RankRows<S>>,
) {
    let periods = domain.periods();
    let threads = threads.clamp(1, 64).min(particles.len().max(1));
    // 1. wrap periodic axes
    if domain.any_periodic() {
        wrap_periodic(particles, domain, &periods);
    }
    let rmax = particles.max_radius().unwrap_or(0.0);
    // the search range beyond touching: the skin, plus the bridges' reach in adhesive scenes
    let skin = list.skin + list.reach;
    let cutoff = 2.0 * rmax + skin;
    // 2. grid extent
    let grid = Grid::new(particles, domain, &periods, cutoff);
    // a large rebuild frees each scratch buffer once its step is done, so that they are not
    // all alive beside the new list and its histories (the peak of the whole run at 10⁶)
    let large = particles.len() >= RELEASE_ROWS;
    // 3.–4. sort particles by cell, reorder them and find each cell's run
    sort_by_cell(particles, &grid, scratch, sort);
    if large {
        scratch.keys = Vec::new();
    }
    // 5. new CSR
    build_rows(particles, &grid, &periods, skin, scratch, threads);
    if large {
        scratch.blocks = Vec::new();
        scratch.cell_of = Vec::new();
        scratch.cell_start = Vec::new();
        scratch.cell_len = Vec::new();
        scratch.order = Vec::new();
    }
    // 6. carry histories over by pair identity
    carry_pair_history(list, scratch, threads, &particles.id, rows);
    if large {
        // the replaced list's rows
        scratch.new_offsets = Vec::new();
        scratch.new_partner = Vec::new();
    }
    // 7. wall candidates
    wall_candidates(particles, walls, skin, threads, list, scratch, rows);
    list.travelled = 0.0;
    list.wall_reference.clear();
    list.wall_reference.extend(walls.poses());
    list.reference.clear();
    list.reference.extend_from_slice(&particles.position);
    list.builds += 1;
    list.valid = true;
    if particles.len() >= RELEASE_ROWS {
        scratch.release();
    }
}

/// The two largest distances [m] between `position` and `reference` (rows in step), in
/// fixed blocks: a maximum is exact, so the result does not depend on `threads`.
fn two_largest_displacements<S: Space>(
    position: &[S::V],
    reference: &[S::V],
    threads: usize,
) -> (f64, f64) {
    let bounds = crate::math::row_blocks(position.len(), threads, crate::math::PARALLEL_ROWS);
    let mut out = vec![(0.0f64, 0.0f64); bounds.len() - 1];
    crate::math::for_blocks(&bounds, &mut out, |rows, top| {
        let (mut a, mut b) = (0.0f64, 0.0f64);
        for i in rows {
            let d = (position[i] - reference[i]).norm2();
            if d > a {
                b = a;
                a = d;
            } else if d > b {
                b = d;
            }
        }
        *top = (a, b);
    });
    let (mut a, mut b) = (0.0f64, 0.0f64);
    for &(x, y) in &out {
        for d in [x, y] {
            if d > a {
                b = a;
                a = d;
            } else if d > b {
                b = d;
            }
        }
    }
    (a.sqrt(), b.sqrt())
}

/// Wraps every position [m] into the periodic box `[lo, lo + period)` on the periodic axes
/// (`periods` [m], 0 on open axes).
pub fn wrap_periodic<S: Space>(
    particles: &mut ParticleSet<S>,
    domain: &Domain<S>,
    periods: &[f64; 3],
) {
    for x in particles.position.iter_mut() {
        for (k, &lk) in periods.iter().enumerate().take(S::DIM) {
            if lk > 0.0 {
                let lo = S::get(&domain.lo, k);
                let c = S::get_mut(x, k);
                if *c < lo || *c >= lo + lk {
                    *c = lo + (*c - lo).rem_euclid(lk);
                    if *c >= lo + lk {
                        *c = lo;
                    }
                }
            }
        }
    }
}

/// The cell grid of one rebuild.
struct Grid {
    /// lower corner per axis [m]
    lo: [f64; 3],
    /// cells per axis (1 beyond the space's dimension)
    nc: [usize; 3],
    /// number of cells
    ncell: usize,
    /// cells per length per axis [1/m]
    inv: [f64; 3],
}

/// Most cells of the grid over `n` particles: `2 n + 1024`, or up to 64 cells a particle and
/// 2²⁰ cells in all (8 MiB of cell runs) for a sparse scene. Cells larger than the cutoff make
/// every row search visit more candidates (a grid coarsened by 1.8 on each axis, as a conveyor
/// along a 2.5 m line with 10⁴ grains was, visits 6 times as many), so a sparse scene gets
/// empty cells rather than coarse ones.
fn max_cells(n: usize) -> usize {
    (2 * n + 1024).max((64 * n).min(1 << 20))
}

impl Grid {
    /// The grid over the particles (or the period on periodic axes) with cells no smaller
    /// than `cutoff` [m], coarsened until it has at most [`max_cells`] cells.
    fn new<S: Space>(
        particles: &ParticleSet<S>,
        domain: &Domain<S>,
        periods: &[f64; 3],
        cutoff: f64,
    ) -> Self {
        let n = particles.len();
        let mut lo = [0.0f64; 3];
        let mut len = [1.0f64; 3];
        let mut nc = [1usize; 3];
        for k in 0..S::DIM {
            if periods[k] > 0.0 {
                lo[k] = S::get(&domain.lo, k);
                len[k] = periods[k];
            } else {
                let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
                for x in &particles.position {
                    let c = S::get(x, k);
                    a = a.min(c);
                    b = b.max(c);
                }
                if n == 0 {
                    (a, b) = (0.0, 1.0);
                }
                lo[k] = a;
                len[k] = (b - a).max(cutoff) * (1.0 + 1e-12) + 1e-300;
            }
        }
        let mut cell = cutoff.max(1e-300);
        loop {
            let mut total = 1usize;
            for k in 0..S::DIM {
                nc[k] = ((len[k] / cell).floor() as usize).max(1);
                total = total.saturating_mul(nc[k]);
            }
            if total <= max_cells(n) {
                break;
            }
            cell *= 1.5;
        }
        let ncell: usize = nc[..S::DIM].iter().product();
        let inv = [
            nc[0] as f64 / len[0],
            nc[1] as f64 / len[1],
            nc[2] as f64 / len[2],
        ];
        Self { lo, nc, ncell, inv }
    }

    /// The cell coordinate on axis `k` of position `x` [m], clamped to the grid.
    #[inline]
    fn coord<S: Space>(&self, x: &S::V, k: usize) -> usize {
        let c = ((S::get(x, k) - self.lo[k]) * self.inv[k]).floor();
        if c < 0.0 {
            0
        } else {
            (c as usize).min(self.nc[k] - 1)
        }
    }

    /// The cells around cell `c` (itself included; wrapped on periodic axes, `periods` [m]),
    /// sorted and without repeats, into `out`.
    fn neighbour_cells<S: Space>(&self, c: usize, periods: &[f64; 3], out: &mut Vec<usize>) {
        let nc = &self.nc;
        out.clear();
        let mut cc = [0usize; 3];
        let mut rem = c;
        for k in 0..S::DIM {
            cc[k] = rem % nc[k];
            rem /= nc[k];
        }
        let span = |k: usize| -> i64 { if k < S::DIM { 1 } else { 0 } };
        for dz in -span(2)..=span(2) {
            for dy in -span(1)..=span(1) {
                for dx in -1..=1i64 {
                    let d = [dx, dy, dz];
                    let mut idx = 0usize;
                    let mut ok = true;
                    for k in (0..S::DIM).rev() {
                        let mut q = cc[k] as i64 + d[k];
                        if q < 0 || q >= nc[k] as i64 {
                            if periods[k] > 0.0 {
                                q = q.rem_euclid(nc[k] as i64);
                            } else {
                                ok = false;
                                break;
                            }
                        }
                        idx = idx * nc[k] + q as usize;
                    }
                    if ok {
                        out.push(idx);
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

/// Steps 3 and 4 of [`rebuild`]: sorts the particles along a Morton (Z-order) curve of their
/// cells, so that particles close in space are close in memory on every axis (reordering the
/// set when `sort`; `old_slot[new] = old`), and records each cell's contiguous run.
fn sort_by_cell<S: Space>(
    particles: &mut ParticleSet<S>,
    grid: &Grid,
    scratch: &mut GridScratch,
    sort: bool,
) {
    let n = particles.len();
    let owned = particles.owned();
    let nc = &grid.nc;
    scratch.cell_of.clear();
    scratch.keys.clear();
    for (i, x) in particles.position.iter().enumerate() {
        let mut c = 0usize;
        let mut q = [0u64; 3];
        for k in (0..S::DIM).rev() {
            let ck = grid.coord::<S>(x, k);
            q[k] = ck as u64;
            c = c * nc[k] + ck;
        }
        scratch.cell_of.push(c as u32);
        // ghosts sort behind the owned rows (none on one rank)
        scratch.keys.push((i >= owned, morton(q, S::DIM), i as u32));
    }
    scratch.keys.sort_unstable();
    scratch.order.clear();
    scratch
        .order
        .extend(scratch.keys.iter().map(|&(_, _, i)| i));
    // 4. reorder particles; old_slot[new] = old
    scratch.old_slot.clear();
    if sort {
        particles.permute(&scratch.order);
        scratch.old_slot.extend_from_slice(&scratch.order);
        let old_cells = std::mem::take(&mut scratch.cell_of);
        scratch
            .cell_of
            .extend(scratch.order.iter().map(|&o| old_cells[o as usize]));
        for (k, o) in scratch.order.iter_mut().enumerate() {
            *o = k as u32;
        }
    } else {
        scratch.old_slot.extend(0..n as u32);
    }
    if owned < n {
        // ghost rows sort behind the owned ones, so a cell's rows are two runs: the cell runs
        // take the rows in cell order across both (slot as the tie-break)
        let mut by_cell: Vec<(u64, u32)> = scratch
            .keys
            .iter()
            .enumerate()
            .map(|(k, &(_, m, i))| (m, if sort { k as u32 } else { i }))
            .collect();
        by_cell.sort_unstable();
        scratch.order.clear();
        scratch.order.extend(by_cell.iter().map(|&(_, slot)| slot));
    }
    // cell c holds order[cell_start[c] .. cell_start[c] + cell_len[c]]
    scratch.cell_start.clear();
    scratch.cell_start.resize(grid.ncell, 0);
    scratch.cell_len.clear();
    scratch.cell_len.resize(grid.ncell, 0);
    for (pos_in_order, &slot) in scratch.order.iter().enumerate() {
        let c = scratch.cell_of[slot as usize] as usize;
        if scratch.cell_len[c] == 0 {
            scratch.cell_start[c] = pos_in_order as u32;
        }
        scratch.cell_len[c] += 1;
    }
}

/// Step 5 of [`rebuild`]: the new half list (CSR rows sorted by partner) of every pair closer
/// than `r_i + r_j + skin` (`skin` [m]), clump members excluded, into `scratch.new_offsets` /
/// `scratch.new_partner`. With `threads` > 1 the rows are searched in that many blocks (see
/// [`crate::math::for_blocks`]); each row is found alone, so the list is the same for every
/// thread count.
fn build_rows<S: Space>(
    particles: &ParticleSet<S>,
    grid: &Grid,
    periods: &[f64; 3],
    skin: f64,
    scratch: &mut GridScratch,
    threads: usize,
) {
    let n = particles.len();
    scratch.new_offsets.clear();
    scratch.new_partner.clear();
    scratch.new_offsets.push(0);
    let search = RowSearch::<S> {
        owned: particles.owned(),
        grid,
        periods,
        skin,
        pos: &particles.position,
        rad: &particles.radius,
        body: particles.body.values(),
        cell_of: &scratch.cell_of,
        cell_start: &scratch.cell_start,
        cell_len: &scratch.cell_len,
        order: &scratch.order,
    };
    let bounds = crate::math::block_bounds(n, threads);
    scratch.blocks.resize_with(threads, RowBlock::default);
    crate::math::for_blocks(&bounds, &mut scratch.blocks, |rows, block| {
        block.partner.clear();
        block.ends.clear();
        block.cells_of = None;
        for i in rows {
            // rows sorted by cell share their neighbour cells
            let c = search.cell_of[i] as usize;
            if block.cells_of != Some(c) {
                search
                    .grid
                    .neighbour_cells::<S>(c, search.periods, &mut block.cells);
                block.cells_of = Some(c);
            }
            search.row(i, &block.cells, &mut block.row);
            block.partner.extend_from_slice(&block.row);
            block.ends.push(block.partner.len() as u32);
        }
    });
    for block in &scratch.blocks[..threads] {
        let base = scratch.new_partner.len() as u32;
        scratch.new_partner.extend_from_slice(&block.partner);
        scratch
            .new_offsets
            .extend(block.ends.iter().map(|&e| base + e));
    }
}

/// What the row search of [`build_rows`] reads.
struct RowSearch<'a, S: Space> {
    /// rows from here on are ghosts: they list no partner (every partner is a later row)
    owned: usize,
    grid: &'a Grid,
    periods: &'a [f64; 3],
    skin: f64,
    pos: &'a [S::V],
    rad: &'a [f64],
    body: Option<&'a [u32]>,
    cell_of: &'a [u32],
    cell_start: &'a [u32],
    cell_len: &'a [u32],
    order: &'a [u32],
}

impl<S: Space> RowSearch<'_, S> {
    /// The partners `j > i` of row `i`, sorted, into `row` (`cells`: the neighbour cells of
    /// its cell).
    #[inline]
    fn row(&self, i: usize, cells: &[usize], row: &mut Vec<u32>) {
        row.clear();
        if i >= self.owned {
            return;
        }
        let xi = self.pos[i];
        let ri = self.rad[i];
        for &nb in cells.iter() {
            let a = self.cell_start[nb] as usize;
            let b = a + self.cell_len[nb] as usize;
            for &j in &self.order[a..b] {
                let j = j as usize;
                if j <= i {
                    continue;
                }
                // members of one clump never touch each other
                if self
                    .body
                    .is_some_and(|b| ClumpMember::same_clump(b[i], b[j]))
                {
                    continue;
                }
                let mut d = self.pos[j] - xi;
                min_image::<S>(&mut d, self.periods);
                let cut = ri + self.rad[j] + self.skin;
                if d.norm2() < cut * cut {
                    row.push(j as u32);
                }
            }
        }
        row.sort_unstable();
    }
}

/// Row of the list being replaced that the particle in sorted-input slot `slot` held
/// ([`NEW_ROW`] for none): the slot itself on one rank, else through the rank's origins.
#[inline]
fn slot_before(slot: u32, origin: Option<&[u32]>) -> usize {
    match origin {
        None => slot as usize,
        Some(o) => match o[slot as usize] {
            NEW_ORIGIN => NEW_ROW,
            v => v as usize,
        },
    }
}

/// [`slot_before`] of a row new to this rank.
const NEW_ROW: usize = usize::MAX;

/// Rows whose history sources a rebuild finds at a time (≈ 0.5 MB of sources for the ~4 pairs
/// a row of a dense bed lists).
const CARRY_RUN_ROWS: usize = 1 << 14;

/// Step 6 of [`rebuild`]: carries the pair histories over to the new list by pair identity
/// (the old index of each new pair, and whether the sort put the pair the other way round: a
/// history is body a's displacement or rotation relative to b, so it then belongs to the
/// other body and flips its sign), then installs the new rows.
fn carry_pair_history<S: Space>(
    list: &mut NeighborList<S>,
    scratch: &mut GridScratch,
    threads: usize,
    ids: &[u64],
    rows_in: Option<&RankRows<S>>,
) {
    let n = scratch.new_offsets.len() - 1;
    // histories that arrived with migrating particles follow the old list's entries
    let arrived_at = list.history.len();
    if let Some(r) = rows_in {
        list.history.append(&r.history);
    }
    let origin = rows_in.map(|r| &r.origin[..]);
    if !list.valid && rows_in.is_none() {
        // nothing to carry (the first build): fresh records, without the carry sources
        let mut fresh = ContactHistory::new(list.history.layout());
        fresh.resize(scratch.new_partner.len());
        list.history = fresh;
        std::mem::swap(&mut list.offsets, &mut scratch.new_offsets);
        std::mem::swap(&mut list.partner, &mut scratch.new_partner);
        return;
    }
    let (old, new_offsets, new_partner) = (
        &scratch.old_slot,
        &scratch.new_offsets,
        &scratch.new_partner,
    );
    let mut carried = ContactHistory::new(list.history.layout());
    carried.resize(new_partner.len());
    // the sources of one run of rows at a time (8 B a pair: a whole list's would sit beside
    // both histories at the rebuild's peak)
    let mut source = Vec::new();
    for run in (0..n).step_by(CARRY_RUN_ROWS) {
        let run = run..(run + CARRY_RUN_ROWS).min(n);
        let first = new_offsets[run.start] as usize;
        source.clear();
        source.resize(new_offsets[run.end] as usize - first, Carry::NEW);
        let rows: Vec<usize> = crate::math::block_bounds(run.len(), threads)
            .into_iter()
            .map(|i| run.start + i)
            .collect();
        let at: Vec<usize> = rows
            .iter()
            .map(|&i| new_offsets[i] as usize - first)
            .collect();
        let mut chunks = crate::math::split_blocks(&mut source, &at);
        let list_ref = &*list;
        let arrived = rows_in;
        crate::math::for_blocks(&rows, &mut chunks, |rows, chunk| {
            let base = new_offsets[rows.start] as usize;
            for i in rows {
                let oi = slot_before(old[i], origin);
                for k in new_offsets[i] as usize..new_offsets[i + 1] as usize {
                    let j = new_partner[k] as usize;
                    let oj = slot_before(old[j], origin);
                    let (a, b) = if oi < oj { (oi, oj) } else { (oj, oi) };
                    if list_ref.valid && b != NEW_ROW && a + 1 < list_ref.offsets.len() {
                        let start = list_ref.offsets[a] as usize;
                        let row = &list_ref.partner[start..list_ref.offsets[a + 1] as usize];
                        if let Ok(p) = row.binary_search(&(b as u32)) {
                            chunk[k - base] = Carry::from(start + p, oi > oj);
                            continue;
                        }
                    }
                    if let Some(r) = arrived {
                        let (ii, ij) = (ids[i], ids[j]);
                        if let Some(&e) = r.pairs.get(&(ii, ij)) {
                            chunk[k - base] = Carry::from(arrived_at + e, false);
                        } else if let Some(&e) = r.pairs.get(&(ij, ii)) {
                            chunk[k - base] = Carry::from(arrived_at + e, true);
                        }
                    }
                }
            }
        });
        list.history
            .carry_into(&source, &mut carried, first, threads);
    }
    list.history = carried;
    std::mem::swap(&mut list.offsets, &mut scratch.new_offsets);
    std::mem::swap(&mut list.partner, &mut scratch.new_partner);
}

/// Step 7 of [`rebuild`]: every particle within `r + skin` (`skin` [m]) of a wall primitive,
/// with its wall history carried over by (old slot, primitive).
fn wall_candidates<S: Space>(
    particles: &ParticleSet<S>,
    walls: &WallSet,
    skin: f64,
    threads: usize,
    list: &mut NeighborList<S>,
    scratch: &mut GridScratch,
    rows: Option<&RankRows<S>>,
) {
    let mut wall_pairs = Vec::with_capacity(list.wall_pairs.len());
    let mut wall_source = Vec::with_capacity(list.wall_pairs.len());
    // ghosts touch no wall here: their owners compute their wall contacts
    let owned = particles.owned();
    let pos3 = match S::as_3_slice(&particles.position[..owned]) {
        Some(p) => p,
        None => {
            scratch.pos3.clear();
            scratch
                .pos3
                .extend(particles.position[..owned].iter().map(|&x| S::to_3(x)));
            &scratch.pos3
        }
    };
    walls.candidates(
        pos3,
        &particles.radius[..owned],
        skin,
        threads,
        &mut scratch.wall_found,
    );
    let arrived_at = list.wall_history.len();
    if let Some(r) = rows {
        list.wall_history.append(&r.wall_history);
    }
    let origin = rows.map(|r| &r.origin[..]);
    for &(i, pi) in &scratch.wall_found {
        let old = slot_before(scratch.old_slot[i as usize], origin);
        let found = if list.valid && old != NEW_ROW {
            list.wall_pairs.binary_search(&(old as u32, pi)).ok()
        } else {
            None
        };
        let found = found.or_else(|| {
            rows.and_then(|r| r.walls.get(&(particles.id[i as usize], pi)))
                .map(|&e| arrived_at + e)
        });
        wall_pairs.push((i, pi));
        wall_source.push(found.map_or(Carry::NEW, |k| Carry::from(k, false)));
    }
    list.wall_pairs = wall_pairs;
    list.wall_history = list.wall_history.carried(&wall_source, 1);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::MaterialId;
    use crate::data::ParticleDesc;
    use crate::math::Spatial;
    use nalgebra::Vector3;
    use rand::{RngExt, SeedableRng};

    fn cloud(n: usize, seed: u64, box_len: f64) -> ParticleSet<Spatial> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut p = ParticleSet::default();
        for _ in 0..n {
            let x = Vector3::new(
                rng.random_range(0.0..box_len),
                rng.random_range(0.0..box_len),
                rng.random_range(0.0..box_len),
            );
            p.push(ParticleDesc {
                position: x,
                velocity: Vector3::zeros(),
                angular_velocity: Vector3::zeros(),
                radius: rng.random_range(0.5..1.0),
                mass: 1.0,
                inertia: 1.0,
                material: MaterialId(0),
            });
        }
        p
    }

    fn brute_pairs(p: &ParticleSet<Spatial>, skin: f64, periods: &[f64; 3]) -> Vec<(u64, u64)> {
        let mut out = Vec::new();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let mut d = p.position[j] - p.position[i];
                min_image::<Spatial>(&mut d, periods);
                let c = p.radius[i] + p.radius[j] + skin;
                if d.norm_squared() < c * c {
                    let (a, b) = (p.id[i].min(p.id[j]), p.id[i].max(p.id[j]));
                    out.push((a, b));
                }
            }
        }
        out.sort_unstable();
        out
    }

    fn listed_pairs(p: &ParticleSet<Spatial>, l: &NeighborList<Spatial>) -> Vec<(u64, u64)> {
        let mut out = Vec::new();
        for i in 0..p.len() {
            for k in l.offsets[i] as usize..l.offsets[i + 1] as usize {
                let j = l.partner[k] as usize;
                out.push((p.id[i].min(p.id[j]), p.id[i].max(p.id[j])));
            }
        }
        out.sort_unstable();
        out
    }

    #[test]
    fn cell_grid_finds_exactly_the_pairs_brute_force_finds() {
        for periodic in [false, true] {
            let mut p = cloud(600, 3, 12.0);
            let domain = Domain::<Spatial> {
                lo: Vector3::zeros(),
                hi: Vector3::new(12.0, 12.0, 12.0),
                periodic: [periodic, periodic, false],
            };
            let mut l = NeighborList::new(0.3);
            rebuild(
                &mut p,
                &WallSet::default(),
                &domain,
                &mut l,
                &mut GridScratch::default(),
                true,
                1,
            );
            let want = brute_pairs(&p, 0.3, &domain.periods());
            assert!(!want.is_empty());
            assert_eq!(listed_pairs(&p, &l), want, "periodic = {periodic}");
        }
    }

    #[test]
    fn contact_history_follows_the_pair_across_reordering_rebuilds() {
        // 4·10⁴ rows: the histories are carried in several runs of CARRY_RUN_ROWS rows
        for (n, len, threads) in [(400, 10.0, 1), (40_000, 46.4, 2)] {
            assert!(!(CARRY_RUN_ROWS..=2 * CARRY_RUN_ROWS).contains(&n));
            let mut p = cloud(n, 9, len);
            let domain = Domain::<Spatial> {
                lo: Vector3::zeros(),
                hi: Vector3::new(len, len, len),
                periodic: [true, false, false],
            };
            let mut l = NeighborList::new(0.4);
            let mut scratch = GridScratch::default();
            rebuild(
                &mut p,
                &WallSet::default(),
                &domain,
                &mut l,
                &mut scratch,
                false,
                1,
            );
            // tag each pair's history with its ids
            // antisymmetric tag: the history of (i, j) seen from row i is −(that seen from j)
            let tag = |a: u64, b: u64| {
                Vector3::new(a as f64 - b as f64, (a * a) as f64 - (b * b) as f64, 0.0)
            };
            for i in 0..p.len() {
                for k in l.offsets[i] as usize..l.offsets[i + 1] as usize {
                    let j = l.partner[k] as usize;
                    l.history.shear[k] = tag(p.id[i], p.id[j]);
                }
            }
            let before = l.pairs();
            // sort by cell: slots change, pairs do not
            rebuild(
                &mut p,
                &WallSet::default(),
                &domain,
                &mut l,
                &mut scratch,
                true,
                threads,
            );
            assert_eq!(l.pairs(), before);
            let mut moved = false;
            for i in 0..p.len() {
                moved |= p.id[i] != i as u64;
                for k in l.offsets[i] as usize..l.offsets[i + 1] as usize {
                    let j = l.partner[k] as usize;
                    assert_eq!(l.history.shear[k], tag(p.id[i], p.id[j]));
                }
            }
            assert!(moved, "the cell sort should have reordered the particles");
        }
    }

    #[test]
    fn a_rebuild_after_its_scratch_was_released_gives_the_list_of_one_that_kept_it() {
        let domain = Domain::<Spatial> {
            lo: Vector3::zeros(),
            hi: Vector3::new(14.0, 14.0, 14.0),
            periodic: [true, false, false],
        };
        let walls = WallSet::default();
        let mut runs = Vec::new();
        for release in [false, true] {
            let mut p = cloud(1500, 21, 14.0);
            let mut l = NeighborList::new(0.4);
            let mut scratch = GridScratch::default();
            rebuild(&mut p, &walls, &domain, &mut l, &mut scratch, true, 2);
            for (k, h) in l.history.shear.iter_mut().enumerate() {
                *h = Vector3::new(k as f64, 1.0, -2.0);
            }
            // every particle moves a little; the next rebuild re-sorts and carries histories
            for (i, x) in p.position.iter_mut().enumerate() {
                x.x += 0.05 * ((i % 7) as f64 - 3.0);
            }
            if release {
                scratch.release();
            }
            rebuild(&mut p, &walls, &domain, &mut l, &mut scratch, true, 2);
            runs.push((
                p.id.clone(),
                l.offsets.clone(),
                l.partner.clone(),
                l.history.shear.clone(),
            ));
        }
        assert_eq!(runs[0], runs[1]);
        assert!(
            runs[0].3.iter().any(|h| h.x > 0.0),
            "histories were carried"
        );
    }

    #[test]
    fn released_bridges_give_their_liquid_back_and_survivors_keep_theirs() {
        let mut p = cloud(200, 4, 6.0);
        let mut l = NeighborList::new(0.3);
        l.set_history_layout(crate::contact::HistoryLayout {
            shear: true,
            bond: true,
            ..Default::default()
        });
        let domain = Domain::<Spatial> {
            lo: Vector3::zeros(),
            hi: Vector3::new(6.0, 6.0, 6.0),
            periodic: [false; 3],
        };
        rebuild(
            &mut p,
            &WallSet::default(),
            &domain,
            &mut l,
            &mut GridScratch::default(),
            false,
            1,
        );
        assert!(l.pairs() > 50);
        // a bridge of 1 m³ on every pair, 1 m³ free liquid per particle
        for b in &mut l.history.bond {
            b.liquid = 1.0;
        }
        let mut liquid = vec![1.0; p.len()];
        let total = liquid.iter().sum::<f64>() + l.bridge_liquid();
        let keep: Vec<bool> = (0..p.len()).map(|i| i % 3 != 0).collect();
        l.release_bonds(&keep, &mut liquid);
        // nothing is lost in the release itself
        let after = liquid.iter().sum::<f64>() + l.bridge_liquid();
        assert!((after - total).abs() < 1e-9 * total);
        // the bridges left are exactly those between two kept particles
        for i in 0..p.len() {
            for k in l.offsets[i] as usize..l.offsets[i + 1] as usize {
                let j = l.partner[k] as usize;
                assert_eq!(l.history.bond[k].liquid > 0.0, keep[i] && keep[j]);
            }
        }
        let kept_bridges = l.bridge_count().0;
        l.compact(&keep);
        assert_eq!(l.history.bond.len(), l.partner.len());
        assert_eq!(l.bridge_count().0, kept_bridges);
    }

    #[test]
    fn a_threaded_rebuild_gives_the_serial_list_and_histories() {
        let domain = Domain::<Spatial> {
            lo: Vector3::zeros(),
            hi: Vector3::new(10.0, 10.0, 10.0),
            periodic: [true, true, false],
        };
        let layout = HistoryLayout {
            shear: true,
            rolling: true,
            bond: true,
            normal: true,
        };
        let run = |threads: usize| {
            let mut p = cloud(700, 21, 10.0);
            let mut l = NeighborList::new(0.35);
            l.set_history_layout(layout);
            let mut scratch = GridScratch::default();
            rebuild(
                &mut p,
                &WallSet::default(),
                &domain,
                &mut l,
                &mut scratch,
                false,
                threads,
            );
            for (k, h) in l.history.shear.iter_mut().enumerate() {
                *h = Vector3::new(k as f64, 1.0, -2.0);
            }
            for x in p.position.iter_mut() {
                x.x += 0.21;
            }
            rebuild(
                &mut p,
                &WallSet::default(),
                &domain,
                &mut l,
                &mut scratch,
                true,
                threads,
            );
            (
                p.id.clone(),
                l.offsets.clone(),
                l.partner.clone(),
                l.history.shear.clone(),
            )
        };
        let serial = run(1);
        assert!(serial.2.len() > 1000, "too few pairs for a strong test");
        for threads in [2, 3, 8] {
            assert!(run(threads) == serial, "{threads} threads");
        }
    }

    #[test]
    fn one_fast_particle_may_move_almost_the_whole_skin_and_no_touching_pair_is_missed() {
        let skin = 0.3;
        let domain = Domain::<Spatial> {
            lo: Vector3::zeros(),
            hi: Vector3::new(10.0, 10.0, 10.0),
            periodic: [false; 3],
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        for trial in 0..40 {
            let mut p = cloud(300, trial, 10.0);
            let mut l = NeighborList::new(skin);
            let walls = WallSet::default();
            rebuild(
                &mut p,
                &walls,
                &domain,
                &mut l,
                &mut GridScratch::default(),
                true,
                1,
            );
            assert!(!l.needs_rebuild(&p.position, &walls, 1));
            // every particle a little, one fast particle far: the pair form allows d₁ + d₂ ≤ s
            let fast = trial as usize % p.len();
            for i in 0..p.len() {
                let dir = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
                .normalize();
                let d = if i == fast { 0.85 * skin } else { 0.1 * skin };
                p.position[i] += dir * d;
            }
            // the cheap bound alone (the sum of the steps' largest moves) would rebuild now
            l.add_motion(0.85 * skin);
            assert!(2.0 * l.travelled > skin);
            assert!(!l.needs_rebuild(&p.position, &walls, 1), "trial {trial}");
            // so every touching pair must be listed (brute force with no skin)
            let listed = listed_pairs(&p, &l);
            for pair in brute_pairs(&p, 0.0, &[0.0; 3]) {
                assert!(
                    listed.binary_search(&pair).is_ok(),
                    "trial {trial}: {pair:?}"
                );
            }
            // a second particle past the rest of the skin: rebuild
            let other = (fast + 1) % p.len();
            p.position[other] = l.reference[other] + Vector3::new(0.2 * skin, 0.0, 0.0);
            assert!(l.needs_rebuild(&p.position, &walls, 1), "trial {trial}");
            // the same answer on several threads (a maximum is exact)
            assert!(l.needs_rebuild(&p.position, &walls, 3));
        }
    }
}

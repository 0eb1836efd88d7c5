//! The contact-force kernel: one pass over the neighbour list and the wall candidates.
//!
//! Generic over the normal, tangential, rolling and adhesion parts of the contact law and over
//! periodicity, so the compiler emits one specialised loop per combination a scene uses; with
//! [`crate::contact::NoAdhesion`] every adhesive branch is compiled out.
//!
//! Liquid bridges change the particles' liquid budget when they form or rupture. The pair loop
//! (which may run in parallel blocks) only reads the liquid column and records these events;
//! they are applied afterwards in row order, so the budget is updated serially and the same
//! way for any thread count.

use crate::collision::{NeighborList, min_image};
use crate::contact::{
    AdhesionLaw, Bond, ContactHistory, HistoryBlock, HistoryMut, Law, MaterialPairTable, NormalLaw,
    RollingLaw, Spare, TangentialLaw, Touch,
};
use crate::data::ParticleSet;
use crate::math::{Linear, Space, split_blocks};
use crate::walls::{Claim, Wall, WallContact, WallHit, WallSet};

/// What the kernel saw in one evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactStats {
    /// particle–particle contacts (overlap > 0)
    pub particle_contacts: u32,
    /// particle–wall contacts
    pub wall_contacts: u32,
    /// particle–particle candidate pairs tested
    pub pairs_tested: u32,
    /// largest overlap ratio δ / min(r_i, r_j) seen [-]
    pub max_overlap_ratio: f64,
    /// the contact with the largest overlap ratio: slot of i and of j (`None`: a wall)
    pub max_overlap_pair: (u32, Option<u32>),
    /// power the walls deliver to the particles, Σ F·(v_wall + v_surface) [W]
    pub wall_power: f64,
    /// power of the adhesive forces (cohesion, capillary and viscous bridge forces) on the
    /// bodies they act on, Σ F_a·(v_i − v_j) [W] (0 without adhesion)
    pub adhesion_power: f64,
}

/// Read-only particle columns of the pair loop.
struct Cols<'a, S: Space> {
    pos: &'a [S::V],
    vel: &'a [S::V],
    vpred: &'a [S::V],
    omg: &'a [S::A],
    rad: &'a [f64],
    mass: &'a [f64],
    iinv: &'a [f64],
    mat: &'a [u16],
    liquid: Option<&'a [f64]>,
}

/// A liquid-bridge event of the pair loop, applied after it (see the module docs).
#[derive(Clone, Copy, Debug)]
enum BondEvent {
    /// the pair at neighbour-list index `k` (particles i, j) touches without a bridge
    Form { k: u32, i: u32, j: u32 },
    /// the bridge of particles i, j ruptured, releasing `liquid` [m³]
    Rupture { i: u32, j: u32, liquid: f64 },
}

/// What one block of rows saw.
#[derive(Clone, Copy, Debug, Default)]
struct RowStats {
    /// touching pairs
    contacts: u32,
    /// largest overlap ratio δ / min(r_i, r_j) [-]
    max_ratio: f64,
    /// the pair (slots) with the largest overlap ratio
    max_pair: (u32, Option<u32>),
    /// power of the adhesive forces [W]
    adhesion_power: f64,
}

/// Particle i's values, read once per neighbour-list row.
struct RowBody<S: Space> {
    /// slot
    i: usize,
    /// position [m]
    x: S::V,
    /// velocity [m/s]
    v: S::V,
    /// velocity the normal dashpot uses [m/s]
    vp: S::V,
    /// angular velocity [rad/s]
    w: S::A,
    /// radius [m]
    r: f64,
    /// mass [kg]
    m: f64,
    /// material
    mat: u16,
}

/// Where the pair pass adds its forces [N] and torques [N·m]: row `i`'s own sums once a row,
/// and each partner `j`'s share of a pair as it is found (`j > i`: a half list).
trait PairSums<S: Space> {
    /// Adds row `i`'s sums of all its pairs.
    fn row(&mut self, i: usize, f: S::V, t: S::A);
    /// Subtracts `f` from partner `j`'s force.
    fn sub_force(&mut self, j: usize, f: S::V);
    /// Adds `t` to partner `j`'s torque.
    fn add_torque(&mut self, j: usize, t: S::A);
    /// Subtracts `t` from partner `j`'s torque.
    fn sub_torque(&mut self, j: usize, t: S::A);
}

/// The serial pass: straight into the columns (indexed by slot).
struct AllRows<'a, S: Space> {
    force: &'a mut [S::V],
    torque: &'a mut [S::A],
}

impl<S: Space> PairSums<S> for AllRows<'_, S> {
    #[inline(always)]
    fn row(&mut self, i: usize, f: S::V, t: S::A) {
        self.force[i] += f;
        self.torque[i] += t;
    }
    #[inline(always)]
    fn sub_force(&mut self, j: usize, f: S::V) {
        self.force[j] -= f;
    }
    #[inline(always)]
    fn add_torque(&mut self, j: usize, t: S::A) {
        self.torque[j] += t;
    }
    #[inline(always)]
    fn sub_torque(&mut self, j: usize, t: S::A) {
        self.torque[j] -= t;
    }
}

/// One block of the threaded pass: it owns the rows `start ..` of its slices and adds into
/// them directly; a partner beyond them (a pair across the block's end) goes to the spill
/// lists, added after every block is done, block by block in order. Rows are sorted along a
/// space-filling curve, so only the pairs across a block's boundary spill (a few % at 10⁵),
/// and no block needs a buffer of every particle's force.
struct BlockRows<'a, S: Space> {
    start: usize,
    force: &'a mut [S::V],
    torque: &'a mut [S::A],
    force_spill: &'a mut Vec<(u32, S::V)>,
    torque_spill: &'a mut Vec<(u32, S::A)>,
}

impl<S: Space> PairSums<S> for BlockRows<'_, S> {
    #[inline(always)]
    fn row(&mut self, i: usize, f: S::V, t: S::A) {
        self.force[i - self.start] += f;
        self.torque[i - self.start] += t;
    }
    #[inline(always)]
    fn sub_force(&mut self, j: usize, f: S::V) {
        match self.force.get_mut(j - self.start) {
            Some(x) => *x -= f,
            None => self.force_spill.push((j as u32, -f)),
        }
    }
    #[inline(always)]
    fn add_torque(&mut self, j: usize, t: S::A) {
        match self.torque.get_mut(j - self.start) {
            Some(x) => *x += t,
            None => self.torque_spill.push((j as u32, t)),
        }
    }
    #[inline(always)]
    fn sub_torque(&mut self, j: usize, t: S::A) {
        match self.torque.get_mut(j - self.start) {
            Some(x) => *x -= t,
            None => self.torque_spill.push((j as u32, -t)),
        }
    }
}

/// Pair forces of the neighbour-list rows `rows` into `sums`; `hist` is the history block of
/// those rows.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pair_rows<
    S: Space,
    N: NormalLaw,
    T: TangentialLaw,
    R: RollingLaw,
    A: AdhesionLaw,
    const PERIODIC: bool,
>(
    law: &Law<N, T, R, A>,
    c: &Cols<'_, S>,
    offsets: &[u32],
    partner: &[u32],
    mut hist: HistoryBlock<'_, S>,
    events: &mut Vec<BondEvent>,
    rows: std::ops::Range<usize>,
    sums: &mut impl PairSums<S>,
    table: &MaterialPairTable,
    periods: &[f64; 3],
    dt: f64,
) -> RowStats {
    let (pos, vel, omg, rad, mat) = (c.pos, c.vel, c.omg, c.rad, c.mat);
    let mut spare = Spare::<S>::default();
    let mut stats = RowStats::default();
    for i in rows {
        let (a, b) = (offsets[i] as usize, offsets[i + 1] as usize);
        if a == b {
            continue;
        }
        let me = RowBody::<S> {
            i,
            x: pos[i],
            v: vel[i],
            vp: c.vpred[i],
            w: omg[i],
            r: rad[i],
            m: c.mass[i],
            mat: mat[i],
        };
        let mut fi = S::V::zero();
        let mut ti = S::A::zero();
        for (k, &j) in (a..b).zip(&partner[a..b]) {
            let j = j as usize;
            let mut d = pos[j] - me.x;
            if PERIODIC {
                min_image::<S>(&mut d, periods);
            }
            let rj = rad[j];
            let rsum = me.r + rj;
            let dist2 = d.norm2();
            if dist2 >= rsum * rsum {
                let h = hist.entry(law, k, &mut spare);
                if let Some(fa) = separated(law, h, (i, j), d, dist2, rsum, c, table, events) {
                    let nrm = d * (1.0 / dist2.sqrt());
                    let f = nrm * fa;
                    fi += f;
                    sums.sub_force(j, f);
                    stats.adhesion_power += fa * (me.v - vel[j]).inner(nrm);
                }
                continue;
            }
            let (touch, ai, aj) = pair_touch::<S, R>(c, &me, j, d, dist2, rsum, &mut stats);
            let nrm = touch.normal; // from i to j
            let pp = table.get(me.mat, mat[j]);
            let h = hist.entry(law, k, &mut spare);
            if A::ACTIVE && h.bond.liquid == 0.0 {
                bridge_forms(c, pp, (k, i, j), events);
            }
            let out = law.touching(pp, &touch, h, dt);
            if A::ACTIVE {
                stats.adhesion_power += out.adhesion * out.vn;
            }
            if T::ACTIVE {
                let tq = S::cross_vv(nrm, out.tangential);
                ti += tq * ai;
                sums.add_torque(j, tq * aj);
            }
            if R::ACTIVE {
                ti += out.rolling;
                sums.sub_torque(j, out.rolling);
            }
            fi += out.force;
            sums.sub_force(j, out.force);
        }
        sums.row(i, fi, ti);
    }
    stats
}

/// The touching pair of row `me` and particle `j` at offset `d` [m] (squared length `dist2`
/// [m²], radii summing to `rsum` [m]): counts it in `stats` (contacts, largest overlap ratio)
/// and returns its contact geometry and kinematics with the lever arms `(a_i, a_j)` [m] from
/// the centres to the contact point.
#[inline(always)]
fn pair_touch<S: Space, R: RollingLaw>(
    c: &Cols<'_, S>,
    me: &RowBody<S>,
    j: usize,
    d: S::V,
    dist2: f64,
    rsum: f64,
    stats: &mut RowStats,
) -> (Touch<S>, f64, f64) {
    let (i, ri, mi, rj) = (me.i, me.r, me.m, c.rad[j]);
    stats.contacts += 1;
    let dist = dist2.sqrt();
    let inv_d = 1.0 / dist;
    let nrm = d * inv_d; // from i to j
    let delta = rsum - dist;
    let rmin = ri.min(rj);
    if delta > stats.max_ratio * rmin {
        stats.max_ratio = delta / rmin;
        stats.max_pair = (i as u32, Some(j as u32));
    }
    let mj = c.mass[j];
    // R* = ri rj/(ri + rj) and m* = mi mj/(mi + mj) with one division
    let q = 1.0 / (rsum * (mi + mj));
    let r_eff = ri * rj * (mi + mj) * q;
    let (ai, aj) = (ri - 0.5 * delta, rj - 0.5 * delta);
    let (omg, vel) = (c.omg, c.vel);
    let touch = Touch::<S> {
        normal: nrm,
        delta,
        r_eff,
        r_adhesion: r_eff,
        m_eff: mi * mj * rsum * q,
        i_eff: if R::ACTIVE {
            1.0 / (c.iinv[i] + c.iinv[j])
        } else {
            0.0
        },
        // relative velocity of i's contact point with respect to j's
        v_rel: me.v - vel[j] + S::cross_av(me.w * ai + omg[j] * aj, nrm),
        vn_damp: (me.vp - c.vpred[j]).inner(nrm),
        w_roll: if R::ACTIVE {
            S::roll_part(me.w - omg[j], nrm)
        } else {
            S::A::zero()
        },
    };
    (touch, ai, aj)
}

/// A touching pair `(k, i, j)` (neighbour-list index, slots) without a bridge: records the
/// forming of one in `events` when the pair's materials `pp` bridge and either particle holds
/// liquid.
#[inline(always)]
fn bridge_forms<S: Space>(
    c: &Cols<'_, S>,
    pp: &crate::contact::PairParams,
    (k, i, j): (usize, usize, usize),
    events: &mut Vec<BondEvent>,
) {
    if pp.bridge_force > 0.0 && c.liquid.is_some_and(|l| l[i] > 0.0 || l[j] > 0.0) {
        events.push(BondEvent::Form {
            k: k as u32,
            i: i as u32,
            j: j as u32,
        });
    }
}

/// A candidate pair (i, j) that does not touch, at offset `d` (from i to j, squared length
/// `dist2` [m²], radii summing to `rsum` [m]): forgets the contact's history and, for a liquid
/// bridge, returns its attractive force [N] along `d` (or records its rupture in `events`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn separated<S: Space, N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
    law: &Law<N, T, R, A>,
    mut h: crate::contact::HistoryMut<'_, S>,
    (i, j): (usize, usize),
    d: S::V,
    dist2: f64,
    rsum: f64,
    c: &Cols<'_, S>,
    table: &MaterialPairTable,
    events: &mut Vec<BondEvent>,
) -> Option<f64> {
    // a separated pair forgets its springs
    law.forget_springs(&mut h);
    if !A::ACTIVE {
        return None;
    }
    let b = h.bond;
    if b.liquid <= 0.0 {
        return None;
    }
    let pp = table.get(c.mat[i], c.mat[j]);
    let (ri, rj) = (c.rad[i], c.rad[j]);
    let dist = dist2.sqrt();
    let nrm = d * (1.0 / dist);
    let r_eff = ri * rj / rsum;
    let vn = (c.vpred[i] - c.vpred[j]).inner(nrm);
    match law.adhesion.bridged(pp, dist - rsum, r_eff, vn, b) {
        Some(fa) => Some(fa),
        None => {
            events.push(BondEvent::Rupture {
                i: i as u32,
                j: j as u32,
                liquid: b.liquid,
            });
            *b = Bond::default();
            None
        }
    }
}

/// Per-thread accumulators of the parallel pair loop (pipeline scratch).
#[derive(Clone, Debug)]
pub struct ThreadBuffers<S: Space> {
    /// per pair-pass block: its pairs' force [N] on partners beyond its rows
    force: Vec<Vec<(u32, S::V)>>,
    /// per pair-pass block: its pairs' torque [N·m] on partners beyond its rows
    torque: Vec<Vec<(u32, S::A)>>,
    hits: Vec<WallHit>,
    /// per wall-resolution block: its hits and its mesh claims
    wall_parts: Vec<(Vec<WallHit>, Vec<Claim>)>,
    /// per wall-loop block: its reactions, log and sums
    wall_blocks: Vec<WallBlockOut>,
    events: Vec<Vec<BondEvent>>,
    reach_radius: Vec<f64>,
}

impl<S: Space> ThreadBuffers<S> {
    /// The wall contacts of the last force evaluation.
    pub fn hits(&self) -> &[WallHit] {
        &self.hits
    }
}

impl<S: Space> Default for ThreadBuffers<S> {
    fn default() -> Self {
        Self {
            force: Vec::new(),
            torque: Vec::new(),
            hits: Vec::new(),
            wall_parts: Vec::new(),
            wall_blocks: Vec::new(),
            events: Vec::new(),
            reach_radius: Vec::new(),
        }
    }
}

/// Largest bridge volume [m³] whose rupture distance stays within the neighbour list's reach
/// [m] for a pair of rupture factor `rupture_factor` (so a bridge is never lost from the list).
#[inline]
fn volume_cap(reach: f64, rupture_factor: f64) -> f64 {
    let s = reach / rupture_factor;
    s * s * s
}

/// Applies the bridge events of the pair loop (the blocks of every thread, in order). Every
/// bridge formed in this evaluation draws the pair's fraction φ of each particle's free
/// liquid as it was before any of them (capped so that it ruptures within `reach` [m]), so a
/// bridge's volume does not depend on the order of the pairs: it is the same for any thread
/// count and on both ranks that compute a pair across a cut (each with the other particle's
/// liquid from the ghost refresh). Then the draws are booked and each rupture gives its liquid
/// back, half to each particle. A particle that forms more than 1/φ bridges at once (20 at the
/// default φ) would be overdrawn: its free liquid stops at zero.
fn apply_bond_events(
    blocks: &[Vec<BondEvent>],
    bonds: &mut [Bond],
    liquid: &mut [f64],
    mat: &[u16],
    table: &MaterialPairTable,
    reach: f64,
) {
    let forming = blocks
        .iter()
        .flatten()
        .filter(|e| matches!(e, BondEvent::Form { .. }))
        .count();
    let mut draws: Vec<(usize, f64)> = Vec::with_capacity(2 * forming);
    for e in blocks.iter().flatten() {
        if let BondEvent::Form { k, i, j } = *e {
            let (i, j) = (i as usize, j as usize);
            let pp = table.get(mat[i], mat[j]);
            let (mut ti, mut tj) = (
                pp.bridge_fraction * liquid[i],
                pp.bridge_fraction * liquid[j],
            );
            let cap = volume_cap(reach, pp.rupture_factor);
            if ti + tj > cap {
                let scale = cap / (ti + tj);
                ti *= scale;
                tj *= scale;
            }
            let v = ti + tj;
            if v > 0.0 {
                draws.push((i, ti));
                draws.push((j, tj));
                bonds[k as usize].liquid = v;
            }
        }
    }
    for (i, t) in draws {
        liquid[i] = (liquid[i] - t).max(0.0);
    }
    for e in blocks.iter().flatten() {
        if let BondEvent::Rupture { i, j, liquid: v } = *e {
            liquid[i as usize] += 0.5 * v;
            liquid[j as usize] += 0.5 * v;
        }
    }
}

/// The inputs every pair of one evaluation shares.
struct PairPass<'a, S: Space, N, T, R, A> {
    /// the contact law
    law: &'a Law<N, T, R, A>,
    /// the particle columns
    cols: Cols<'a, S>,
    /// the neighbour list's row offsets
    offsets: &'a [u32],
    /// the neighbour list's partners
    partner: &'a [u32],
    /// the material pairs
    table: &'a MaterialPairTable,
    /// period per axis [m], 0 on open axes
    periods: &'a [f64; 3],
    /// the time step [s]
    dt: f64,
}

impl<S: Space, N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>
    PairPass<'_, S, N, T, R, A>
{
    /// Pair forces of the rows `rows` with their history block `hist` (see [`pair_rows`]).
    #[inline(always)]
    fn rows<const PERIODIC: bool>(
        &self,
        hist: HistoryBlock<'_, S>,
        events: &mut Vec<BondEvent>,
        rows: std::ops::Range<usize>,
        sums: &mut impl PairSums<S>,
    ) -> RowStats {
        pair_rows::<S, N, T, R, A, PERIODIC>(
            self.law,
            &self.cols,
            self.offsets,
            self.partner,
            hist,
            events,
            rows,
            sums,
            self.table,
            self.periods,
            self.dt,
        )
    }

    /// The pair pass over the `n` rows in `threads` (> 1) blocks of equal pair counts, each
    /// adding into its own rows of `force` [N] / `torque` [N·m] and spilling its pairs' shares
    /// beyond them ([`BlockRows`]), which are then added in block order: the same bits for a
    /// given thread count.
    fn blocks<const PERIODIC: bool>(
        &self,
        threads: usize,
        n: usize,
        history: &mut ContactHistory<S>,
        buffers: &mut ThreadBuffers<S>,
        force: &mut [S::V],
        torque: &mut [S::A],
    ) -> RowStats {
        let (offsets, partner) = (self.offsets, self.partner);
        // row blocks of equal pair counts
        let total = partner.len();
        let mut bounds = vec![0usize];
        let mut row = 0usize;
        for t in 1..threads {
            let target = (total * t / threads) as u32;
            while row < n && offsets[row] < target {
                row += 1;
            }
            bounds.push(row.max(*bounds.last().unwrap_or(&0)));
        }
        bounds.push(n);
        buffers.force.resize_with(threads, Vec::new);
        buffers.torque.resize_with(threads, Vec::new);
        // the history in the blocks' contiguous ranges
        let lens: Vec<usize> = (0..threads)
            .map(|t| (offsets[bounds[t + 1]] - offsets[bounds[t]]) as usize)
            .collect();
        let hist_blocks = history.blocks(&lens);
        buffers.events.resize_with(threads, Vec::new);
        let mut results: Vec<RowStats> = vec![RowStats::default(); threads];
        let force_parts = crate::math::split_blocks(&mut force[..n], &bounds);
        let torque_parts = crate::math::split_blocks(&mut torque[..n], &bounds);
        rayon::scope(|s| {
            for (((((((hist, ev), fs), ts), res), t), fpart), tpart) in hist_blocks
                .into_iter()
                .zip(buffers.events.iter_mut())
                .zip(buffers.force.iter_mut())
                .zip(buffers.torque.iter_mut())
                .zip(results.iter_mut())
                .zip(0..threads)
                .zip(force_parts)
                .zip(torque_parts)
            {
                let rows = bounds[t]..bounds[t + 1];
                s.spawn(move |_| {
                    fs.clear();
                    ts.clear();
                    let mut sums = BlockRows::<S> {
                        start: rows.start,
                        force: fpart,
                        torque: tpart,
                        force_spill: fs,
                        torque_spill: ts,
                    };
                    *res = self.rows::<PERIODIC>(hist, ev, rows, &mut sums);
                });
            }
        });
        // the shares of pairs across a block's end, block by block in order
        for t in 0..threads {
            for &(j, f) in &buffers.force[t] {
                force[j as usize] += f;
            }
            for &(j, q) in &buffers.torque[t] {
                torque[j as usize] += q;
            }
        }
        let mut agg = RowStats::default();
        for r in results {
            agg.contacts += r.contacts;
            if r.max_ratio > agg.max_ratio {
                agg.max_ratio = r.max_ratio;
                agg.max_pair = r.max_pair;
            }
            agg.adhesion_power += r.adhesion_power;
        }
        agg
    }
}

/// Evaluates all contact forces and torques into `p.force` / `p.torque` (which the caller has
/// set to the body forces) and the wall reaction sums into `walls` [N].
///
/// `vn_eval` are the velocities [m/s] the normal dashpot uses (predicted to the force time by the
/// half-step integrators); `None` uses the particles' velocity column. Shear increments and the
/// shear dashpot always use the stored velocities, whose `v Δt` is exactly the displacement of
/// the drift, so a sticking contact's spring stays consistent with the motion.
///
/// With `threads` > 1 the rows are cut into that many blocks of equal pair counts; each block
/// accumulates into its own force buffers, which are then added in block order. The blocks and
/// the order do not depend on scheduling, so a run is bit-identical for a given thread count
/// (not across thread counts: the sums are grouped differently).
#[allow(clippy::too_many_arguments)]
pub fn contact_forces<
    S: Space,
    N: NormalLaw,
    T: TangentialLaw,
    R: RollingLaw,
    A: AdhesionLaw,
    const PERIODIC: bool,
>(
    law: Law<N, T, R, A>,
    p: &mut ParticleSet<S>,
    vn_eval: Option<&[S::V]>,
    list: &mut NeighborList<S>,
    walls: &mut WallSet,
    table: &MaterialPairTable,
    periods: &[f64; 3],
    dt: f64,
    threads: usize,
    buffers: &mut ThreadBuffers<S>,
) -> ContactStats {
    let set = Setting {
        law: &law,
        table,
        periods,
        dt,
    };
    let n = p.len();
    let threads = threads.clamp(1, 64).min(n.max(1));
    if A::ACTIVE {
        buffers.events.resize_with(threads, Vec::new);
        for e in &mut buffers.events {
            e.clear();
        }
    }
    // a short list runs serially: below PARALLEL_PAIRS pairs waking the pool costs more than
    // the second thread saves
    let pair_threads = if list.partner.len() < crate::math::PARALLEL_PAIRS {
        1
    } else {
        threads
    };
    let stats = pair_pass::<S, N, T, R, A, PERIODIC>(&set, p, vn_eval, list, pair_threads, buffers);
    let reach = list.reach;
    if A::ACTIVE
        && let Some(liquid) = p.liquid.values_mut()
    {
        apply_bond_events(
            &buffers.events,
            &mut list.history.bond,
            liquid,
            &p.material,
            table,
            reach,
        );
    }
    let mut st = ContactStats {
        particle_contacts: stats.contacts,
        pairs_tested: list.partner.len() as u32,
        ..ContactStats::default()
    };
    // walls (their reactions are set by the wall loop)
    let wall_contacts = resolve_wall_hits::<S, T, A>(p, list, walls, threads, buffers);
    forget_wall_history::<S, N, T, R, A>(p.liquid.values_mut(), list, &buffers.hits);
    let mut sums = WallSums {
        wall_power: 0.0,
        adhesion_power: stats.adhesion_power,
        max_ratio: stats.max_ratio,
        max_pair: stats.max_pair,
    };
    wall_loop(
        &set,
        p,
        vn_eval,
        list,
        walls,
        &buffers.hits,
        threads,
        &mut buffers.wall_blocks,
        &mut sums,
    );
    st.wall_contacts = wall_contacts;
    st.wall_power = sums.wall_power;
    st.adhesion_power = sums.adhesion_power;
    st.max_overlap_ratio = sums.max_ratio;
    st.max_overlap_pair = sums.max_pair;
    st
}

/// The fixed inputs of one evaluation.
struct Setting<'a, N, T, R, A> {
    /// the contact law
    law: &'a Law<N, T, R, A>,
    /// the material pairs
    table: &'a MaterialPairTable,
    /// period per axis [m], 0 on open axes
    periods: &'a [f64; 3],
    /// the time step [s]
    dt: f64,
}

/// The pair pass of [`contact_forces`] into `p.force` / `p.torque`: serial for one thread,
/// else in `threads` row blocks.
fn pair_pass<
    S: Space,
    N: NormalLaw,
    T: TangentialLaw,
    R: RollingLaw,
    A: AdhesionLaw,
    const PERIODIC: bool,
>(
    set: &Setting<'_, N, T, R, A>,
    p: &mut ParticleSet<S>,
    vn_eval: Option<&[S::V]>,
    list: &mut NeighborList<S>,
    threads: usize,
    buffers: &mut ThreadBuffers<S>,
) -> RowStats {
    let n = p.len();
    let pass = PairPass::<S, N, T, R, A> {
        law: set.law,
        cols: Cols::<S> {
            pos: &p.position,
            vel: &p.velocity,
            vpred: vn_eval.unwrap_or(&p.velocity[..]),
            omg: &p.angular_velocity,
            rad: &p.radius,
            mass: &p.mass,
            iinv: &p.inv_inertia,
            mat: &p.material,
            liquid: p.liquid.values(),
        },
        offsets: &list.offsets,
        partner: &list.partner,
        table: set.table,
        periods: set.periods,
        dt: set.dt,
    };
    if threads == 1 {
        let mut spare = Vec::new();
        pass.rows::<PERIODIC>(
            list.history.block(),
            buffers.events.first_mut().unwrap_or(&mut spare),
            0..n,
            &mut AllRows::<S> {
                force: &mut p.force,
                torque: &mut p.torque,
            },
        )
    } else {
        pass.blocks::<PERIODIC>(
            threads,
            n,
            &mut list.history,
            buffers,
            &mut p.force,
            &mut p.torque,
        )
    }
}

/// The wall loop of [`contact_forces`]: the force of every hit of `hits` into `p.force` /
/// `p.torque` and its reaction into `walls` (and their contact log), the running sums in
/// `sums`.
///
/// With `threads` > 1 the hits run in fixed blocks that never cut one particle's hits, so each
/// block owns its particles' rows and its history entries; the walls' reactions, the log and
/// the sums of the blocks are joined in block order (one block: the serial bits).
#[allow(clippy::too_many_arguments)]
fn wall_loop<S: Space, N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
    set: &Setting<'_, N, T, R, A>,
    p: &mut ParticleSet<S>,
    vn_eval: Option<&[S::V]>,
    list: &mut NeighborList<S>,
    walls: &mut WallSet,
    hits: &[WallHit],
    threads: usize,
    outs: &mut Vec<WallBlockOut>,
    sums: &mut WallSums,
) {
    let mut log = walls.contact_log.take();
    let reach = list.reach;
    let ctx = WallPass::<S, N, T, R, A> {
        law: set.law,
        vel: &p.velocity,
        vpred: vn_eval.unwrap_or(&p.velocity[..]),
        omg: &p.angular_velocity,
        rad: &p.radius,
        mass: &p.mass,
        iinv: &p.inv_inertia,
        mat: &p.material,
        table: set.table,
        reach,
        widened: A::ACTIVE && reach > 0.0,
        dt: set.dt,
    };
    // blocks of hits, and the particle rows and history entries each owns
    let mut hb = crate::math::row_blocks(hits.len(), threads, crate::math::PARALLEL_CONTACTS);
    crate::math::align_blocks(&mut hb, hits.len(), |k| {
        hits[k].particle == hits[k - 1].particle
    });
    let nb = hb.len() - 1;
    let (n, entries) = (p.force.len(), list.wall_pairs.len());
    let inner = |t: usize, end: usize, f: &dyn Fn(&WallHit) -> usize| match t {
        0 => 0,
        t if t == nb => end,
        t => hits.get(hb[t]).map_or(end, f),
    };
    let pb: Vec<usize> = (0..=nb)
        .map(|t| inner(t, n, &|h| h.particle as usize))
        .collect();
    let eb: Vec<usize> = (0..=nb)
        .map(|t| inner(t, entries, &|h| h.entry as usize))
        .collect();
    let lens: Vec<usize> = eb.windows(2).map(|w| w[1] - w[0]).collect();
    outs.resize_with(nb, WallBlockOut::default);
    for (t, o) in outs.iter_mut().enumerate() {
        o.reaction.clear();
        o.reaction
            .resize(walls.walls.len(), [nalgebra::Vector3::zeros(); 2]);
        o.log.clear();
        o.sums = WallSums {
            wall_power: 0.0,
            adhesion_power: if t == 0 { sums.adhesion_power } else { 0.0 },
            max_ratio: sums.max_ratio,
            max_pair: sums.max_pair,
        };
    }
    if let (Some(l), Some(o)) = (log.as_mut(), outs.first_mut()) {
        std::mem::swap(l, &mut o.log);
    }
    let liquid: Vec<Option<&mut [f64]>> = match p.liquid.values_mut() {
        Some(l) => split_blocks(l, &pb).into_iter().map(Some).collect(),
        None => (0..nb).map(|_| None).collect(),
    };
    let mut items: Vec<_> = split_blocks(&mut p.force, &pb)
        .into_iter()
        .zip(split_blocks(&mut p.torque, &pb))
        .zip(liquid)
        .zip(list.wall_history.blocks(&lens))
        .zip(outs.iter_mut())
        .zip(&pb)
        .map(|(((((force, torque), liquid), hist), out), &first)| {
            (
                WallAcc::<S> {
                    first,
                    force,
                    torque,
                    liquid,
                    logging: log.is_some(),
                    out,
                },
                hist,
            )
        })
        .collect();
    let all_walls = &walls.walls;
    crate::math::for_blocks(&hb, &mut items, |rows, (acc, block)| {
        let mut spare = Spare::<S>::default();
        for h in &hits[rows] {
            let hist = block.entry(set.law, h.entry as usize, &mut spare);
            ctx.hit(h, hist, &all_walls[h.wall as usize], acc);
        }
    });
    drop(items);
    join_wall_blocks(walls, outs, &mut log, sums);
    walls.contact_log = log;
}

/// Joins the blocks of [`wall_loop`] in block order: the walls' reactions, the contact log
/// (when kept) and the running sums.
fn join_wall_blocks(
    walls: &mut WallSet,
    outs: &mut [WallBlockOut],
    log: &mut Option<Vec<WallContact>>,
    sums: &mut WallSums,
) {
    for (k, w) in walls.walls.iter_mut().enumerate() {
        if let Some((first, rest)) = outs.split_first() {
            let [mut f, mut tq] = first.reaction[k];
            for o in rest {
                f += o.reaction[k][0];
                tq += o.reaction[k][1];
            }
            w.force = f;
            w.torque = tq;
        }
    }
    if let Some(l) = log.as_mut() {
        if let Some((first, rest)) = outs.split_first_mut() {
            std::mem::swap(l, &mut first.log);
            for o in rest {
                l.extend_from_slice(&o.log);
            }
        }
    }
    if let Some((first, rest)) = outs.split_first() {
        *sums = first.sums;
        for o in rest {
            sums.wall_power += o.sums.wall_power;
            sums.adhesion_power += o.sums.adhesion_power;
            if o.sums.max_ratio > sums.max_ratio {
                sums.max_ratio = o.sums.max_ratio;
                sums.max_pair = o.sums.max_pair;
            }
        }
    }
}

/// Resolves the wall candidates into `buffers.hits` and returns the number of touching ones.
///
/// An adhesive scene with bridges also resolves the walls within the bridges' reach: with the
/// radii widened by it, a hit's overlap is the true one plus the reach (and its contact radius
/// is set back to the particle's).
fn resolve_wall_hits<S: Space, T: TangentialLaw, A: AdhesionLaw>(
    p: &ParticleSet<S>,
    list: &NeighborList<S>,
    walls: &WallSet,
    threads: usize,
    buffers: &mut ThreadBuffers<S>,
) -> u32 {
    let (pos, rad, reach) = (&p.position, &p.radius, list.reach);
    let widened = A::ACTIVE && reach > 0.0;
    if widened {
        buffers.reach_radius.clear();
        buffers.reach_radius.extend(rad.iter().map(|r| r + reach));
    }
    {
        let wh = &list.wall_history.shear;
        let touching = |e: usize| T::ACTIVE && wh[e] != S::V::zero();
        walls.resolve::<S>(
            &list.wall_pairs,
            pos,
            if widened { &buffers.reach_radius } else { rad },
            &touching,
            threads,
            &mut buffers.hits,
            &mut buffers.wall_parts,
        );
    }
    if widened {
        // the hits' radii are the widened ones: the contact radius belongs to the particle
        for h in buffers.hits.iter_mut() {
            h.r_eff = h.contact_radius(rad[h.particle as usize]);
        }
    }
    if widened {
        buffers.hits.iter().filter(|h| h.delta > reach).count() as u32
    } else {
        buffers.hits.len() as u32
    }
}

/// Hands the wall history over to the `hits` first (a released mesh entry's spring moves to
/// the new contact), then forgets the history of the entries without a contact (a bridge's
/// liquid [m³] goes back to its particle in `liquid`, the liquid column when on).
fn forget_wall_history<S: Space, N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
    mut liquid: Option<&mut [f64]>,
    list: &mut NeighborList<S>,
    hits: &[WallHit],
) {
    let wh = &mut list.wall_history;
    for h in hits {
        if let Some(from) = h.inherit {
            wh.hand_over(from as usize, h.entry as usize);
        }
    }
    if T::ACTIVE || R::HISTORY || A::ACTIVE || N::HISTORY {
        let mut next = hits.iter().map(|h| h.entry as usize).peekable();
        for e in 0..list.wall_pairs.len() {
            if next.peek() == Some(&e) {
                next.next();
                continue;
            }
            if A::ACTIVE {
                let b = &wh.bond[e];
                if b.liquid > 0.0 {
                    let i = list.wall_pairs[e].0 as usize;
                    if let Some(l) = liquid.as_deref_mut().and_then(|l| l.get_mut(i)) {
                        *l += b.liquid;
                    }
                }
            }
            wh.forget(e);
        }
    }
}

/// What one block of the wall loop gathers besides the particle forces.
#[derive(Clone, Debug, Default)]
pub(crate) struct WallBlockOut {
    /// reaction force [N] and torque about the wall's centre [N·m] per wall
    reaction: Vec<[nalgebra::Vector3<f64>; 2]>,
    /// the block's part of the contact log (when kept)
    log: Vec<WallContact>,
    /// the block's running sums
    sums: WallSums,
}

/// The running sums of the wall loop (continuing those of the pair pass).
#[derive(Clone, Copy, Debug, Default)]
struct WallSums {
    /// power the walls deliver [W]
    wall_power: f64,
    /// power of the adhesive forces [W]
    adhesion_power: f64,
    /// largest overlap ratio [-]
    max_ratio: f64,
    /// the contact with the largest overlap ratio: slot of i and of j (`None`: a wall)
    max_pair: (u32, Option<u32>),
}

/// The read-only inputs of the wall loop.
struct WallPass<'a, S: Space, N, T, R, A> {
    /// the contact law
    law: &'a Law<N, T, R, A>,
    /// velocities [m/s]
    vel: &'a [S::V],
    /// velocities the normal dashpot uses [m/s]
    vpred: &'a [S::V],
    /// angular velocities [rad/s]
    omg: &'a [S::A],
    /// radii [m]
    rad: &'a [f64],
    /// masses [kg]
    mass: &'a [f64],
    /// inverse moments of inertia [1/(kg·m²)]
    iinv: &'a [f64],
    /// materials
    mat: &'a [u16],
    /// the material pairs
    table: &'a MaterialPairTable,
    /// the bridges' reach [m]
    reach: f64,
    /// whether the hits were resolved with the radii widened by `reach`
    widened: bool,
    /// the time step [s]
    dt: f64,
}

/// What one block of the wall loop writes.
struct WallAcc<'a, S: Space> {
    /// slot of the first particle row of `force`, `torque` and `liquid`
    first: usize,
    /// particle forces [N] of the block's rows
    force: &'a mut [S::V],
    /// particle torques [N·m] of the block's rows
    torque: &'a mut [S::A],
    /// particle liquid [m³] of the block's rows (`None` without a liquid column)
    liquid: Option<&'a mut [f64]>,
    /// whether the contact log is kept
    logging: bool,
    /// the block's reactions, log and running sums
    out: &'a mut WallBlockOut,
}
impl<S: Space> WallAcc<'_, S> {
    /// Books the force `f` [N] on particle `i` of hit `h` (overlap `delta` [m]) as the wall's
    /// reaction (`f3`, and the torque `tq3` [N·m] it takes), in the log, and as wall power.
    #[inline(always)]
    fn react(
        &mut self,
        h: &WallHit,
        f: S::V,
        f3: nalgebra::Vector3<f64>,
        tq3: nalgebra::Vector3<f64>,
        delta: f64,
    ) {
        let r = &mut self.out.reaction[h.wall as usize];
        r[0] -= f3;
        r[1] -= tq3;
        if self.logging {
            self.out.log.push(WallContact {
                particle: h.particle,
                wall: h.wall,
                point: h.point,
                force: -f3,
                overlap: delta,
            });
        }
        self.out.sums.wall_power += f.inner(S::from_3(h.surface_velocity));
    }
}

impl<S: Space, N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>
    WallPass<'_, S, N, T, R, A>
{
    /// The contact of hit `h` (history `hist`) with `wall`.
    #[inline(always)]
    fn hit(&self, h: &WallHit, hist: HistoryMut<'_, S>, wall: &Wall, acc: &mut WallAcc<'_, S>) {
        let delta = if self.widened {
            h.delta - self.reach
        } else {
            h.delta
        };
        if A::ACTIVE && delta <= 0.0 {
            self.bridged(h, delta, hist, wall, acc);
        } else {
            self.touching(h, delta, hist, wall, acc);
        }
    }

    /// A hit within a bridge's reach, not touching (overlap `delta` ≤ 0 [m]): forgets the
    /// springs and applies the bridge's force, or ruptures it (its liquid back to the particle).
    #[inline(always)]
    fn bridged(
        &self,
        h: &WallHit,
        delta: f64,
        mut hist: HistoryMut<'_, S>,
        wall: &Wall,
        acc: &mut WallAcc<'_, S>,
    ) {
        let i = h.particle as usize;
        let ri = self.rad[i];
        let nrm = S::from_3(h.normal); // from particle to wall
        self.law.forget_springs(&mut hist);
        let b = hist.bond;
        if b.liquid > 0.0 {
            let pp = self.table.get(self.mat[i], wall.material);
            let vn = (self.vpred[i] - S::from_3(h.body_velocity)).inner(nrm);
            match self.law.adhesion.bridged(pp, -delta, ri, vn, b) {
                Some(fa) => {
                    let f = nrm * fa;
                    acc.force[i - acc.first] += f;
                    acc.out.sums.adhesion_power +=
                        fa * (self.vel[i] - S::from_3(h.surface_velocity)).inner(nrm);
                    let f3 = S::to_3(f);
                    let tq3 = (h.point - wall.pose.center()).cross(&f3);
                    acc.react(h, f, f3, tq3, delta);
                }
                None => {
                    if let Some(l) = acc
                        .liquid
                        .as_deref_mut()
                        .and_then(|l| l.get_mut(i - acc.first))
                    {
                        *l += b.liquid;
                    }
                    *b = Bond::default();
                }
            }
        }
    }

    /// A touching hit (overlap `delta` > 0 [m]): the contact law's force and torques, a bridge
    /// formed from the particle's liquid, the wall's reaction.
    #[inline(always)]
    fn touching(
        &self,
        h: &WallHit,
        delta: f64,
        hist: HistoryMut<'_, S>,
        wall: &Wall,
        acc: &mut WallAcc<'_, S>,
    ) {
        let i = h.particle as usize;
        let ri = self.rad[i];
        let nrm = S::from_3(h.normal); // from particle to wall
        if delta > acc.out.sums.max_ratio * ri {
            acc.out.sums.max_ratio = delta / ri;
            acc.out.sums.max_pair = (i as u32, None);
        }
        let pp = self.table.get(self.mat[i], wall.material);
        let ai = ri - delta;
        // the wall's material at the contact moves with the wall and its surface (a belt)
        let v_wall = S::from_3(h.surface_velocity);
        let omg = self.omg;
        let touch = Touch::<S> {
            normal: nrm,
            delta,
            r_eff: h.r_eff,
            r_adhesion: ri,
            m_eff: self.mass[i],
            i_eff: if R::ACTIVE { 1.0 / self.iinv[i] } else { 0.0 },
            v_rel: self.vel[i] - v_wall + S::cross_av(omg[i] * ai, nrm),
            vn_damp: (self.vpred[i] - S::from_3(h.body_velocity)).inner(nrm),
            w_roll: if R::ACTIVE {
                S::roll_part(omg[i], nrm)
            } else {
                S::A::zero()
            },
        };
        if A::ACTIVE
            && hist.bond.liquid == 0.0
            && pp.bridge_force > 0.0
            && let Some(liquid) = acc.liquid.as_deref_mut()
            && liquid.get(i - acc.first).is_some_and(|&l| l > 0.0)
        {
            let li = i - acc.first;
            // a wall brings no liquid: the bridge draws the fraction φ of the particle's
            let cap = volume_cap(self.reach, pp.rupture_factor);
            let take = (pp.bridge_fraction * liquid[li]).min(cap);
            if take > 0.0 {
                liquid[li] -= take;
                hist.bond.liquid = take;
            }
        }
        let out = self.law.touching(pp, &touch, hist, self.dt);
        if A::ACTIVE {
            acc.out.sums.adhesion_power += out.adhesion * out.vn;
        }
        if T::ACTIVE {
            acc.torque[i - acc.first] += S::cross_vv(nrm, out.tangential) * ai;
        }
        if R::ACTIVE {
            acc.torque[i - acc.first] += out.rolling;
        }
        let f = out.force;
        acc.force[i - acc.first] += f;
        let f3 = S::to_3(f);
        let tq3 = (h.point - wall.pose.center()).cross(&f3) + S::ang_to_3(out.rolling);
        acc.react(h, f, f3, tq3, delta);
    }
}

/// Elastic energy stored in all contacts [J]: the normal law's recoverable energy plus the
/// shear spring's `½ k_t |ξ|²` ([`Law::stored_energy`]).
pub fn elastic_energy<S: Space, N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
    law: &Law<N, T, R, A>,
    p: &ParticleSet<S>,
    list: &NeighborList<S>,
    walls: &WallSet,
    table: &MaterialPairTable,
    periods: &[f64; 3],
    periodic: bool,
) -> f64 {
    let normal_hist = |h: &crate::contact::ContactHistory<S>, k: usize| {
        if N::HISTORY { h.normal[k] } else { 0.0 }
    };
    let mut e = 0.0;
    let owned = p.owned();
    for i in 0..owned {
        for k in list.offsets[i] as usize..list.offsets[i + 1] as usize {
            let j = list.partner[k] as usize;
            let mut d = p.position[j] - p.position[i];
            if periodic {
                min_image::<S>(&mut d, periods);
            }
            let rsum = p.radius[i] + p.radius[j];
            let dist = d.norm2().sqrt();
            if dist < rsum {
                let pp = table.get(p.material[i], p.material[j]);
                let r_eff = p.radius[i] * p.radius[j] / rsum;
                let delta = rsum - dist;
                let hn = normal_hist(&list.history, k);
                let (en, et) = law.stored_energy(pp, delta, r_eff, hn, list.history.shear[k]);
                if j < owned {
                    e += en;
                    e += et;
                } else {
                    // a pair with a ghost: its owner's rank counts the other half
                    e += 0.5 * en;
                    e += 0.5 * et;
                }
            }
        }
    }
    let mut hits = Vec::new();
    walls.resolve::<S>(
        &list.wall_pairs,
        &p.position,
        &p.radius,
        &|_| false,
        1,
        &mut hits,
        &mut Vec::new(),
    );
    for h in &hits {
        let i = h.particle as usize;
        let r = h.r_eff;
        let pp = table.get(p.material[i], walls.walls[h.wall as usize].material);
        let k = h.entry as usize;
        let hn = normal_hist(&list.wall_history, k);
        let (en, et) = law.stored_energy(pp, h.delta, r, hn, list.wall_history.shear[k]);
        e += en;
        e += et;
    }
    e
}

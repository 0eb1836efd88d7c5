//! The contact-force kernel: one pass over the neighbour list and the wall candidates.
//!
//! Generic over the normal and tangential parts of the contact law and over periodicity, so the
//! compiler emits one specialised loop per combination a scene uses.

use crate::contact::{NormalLaw, RollingLaw, TangentialLaw};
use crate::material::MaterialPairTable;
use crate::neighbor::{NeighborList, min_image};
use crate::particles::ParticleSet;
use crate::space::{Linear, Space};
use crate::walls::{Claim, WallHit, WallSet};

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
    /// the pair (slots; j = u32::MAX for a wall) with the largest overlap ratio
    pub max_overlap_pair: (u32, u32),
    /// power the walls deliver to the particles, Σ F·(v_wall + v_surface) [W]
    pub wall_power: f64,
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
}

/// What one block of rows saw: contacts, largest overlap ratio and its pair.
type RowStats = (u32, f64, (u32, u32));

/// Pair forces of the neighbour-list rows `rows` into `force`/`torque` (indexed by slot);
/// `hist` is the history of those rows (starting at `offsets[rows.start]`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pair_rows<S: Space, N: NormalLaw, T: TangentialLaw, R: RollingLaw, const PERIODIC: bool>(
    normal: N,
    tangential: T,
    rolling: R,
    c: &Cols<'_, S>,
    offsets: &[u32],
    partner: &[u32],
    hist: &mut [S::V],
    roll: &mut [S::A],
    rows: std::ops::Range<usize>,
    force: &mut [S::V],
    torque: &mut [S::A],
    table: &MaterialPairTable,
    periods: &[f64; 3],
    dt: f64,
) -> RowStats {
    let (pos, vel, vpred, omg, rad, mass, mat) =
        (c.pos, c.vel, c.vpred, c.omg, c.rad, c.mass, c.mat);
    let k0 = offsets[rows.start] as usize;
    let mut max_ratio = 0.0f64;
    let mut max_pair = (0u32, 0u32);
    let mut contacts = 0u32;
    for i in rows {
        let (a, b) = (offsets[i] as usize, offsets[i + 1] as usize);
        if a == b {
            continue;
        }
        let xi = pos[i];
        let vi = vel[i];
        let vpi = vpred[i];
        let wi = omg[i];
        let ri = rad[i];
        let mi = mass[i];
        let mati = mat[i];
        let mut fi = S::V::zero();
        let mut ti = S::A::zero();
        for k in a..b {
            let j = partner[k] as usize;
            let mut d = pos[j] - xi;
            if PERIODIC {
                min_image::<S>(&mut d, periods);
            }
            let rj = rad[j];
            let rsum = ri + rj;
            let dist2 = d.norm2();
            if dist2 >= rsum * rsum {
                // a separated pair forgets its shear spring (written only when set, so the
                // cache lines of the many non-touching candidates stay clean)
                if T::ACTIVE && hist[k - k0] != S::V::zero() {
                    hist[k - k0] = S::V::zero();
                }
                if R::HISTORY {
                    roll[k - k0] = S::A::zero();
                }
                continue;
            }
            contacts += 1;
            let dist = dist2.sqrt();
            let inv_d = 1.0 / dist;
            let nrm = d * inv_d; // from i to j
            let delta = rsum - dist;
            let rmin = ri.min(rj);
            if delta > max_ratio * rmin {
                max_ratio = delta / rmin;
                max_pair = (i as u32, j as u32);
            }
            let pp = table.get(mati, mat[j]);
            let mj = mass[j];
            // R* = ri rj/(ri + rj) and m* = mi mj/(mi + mj) with one division
            let q = 1.0 / (rsum * (mi + mj));
            let r_eff = ri * rj * (mi + mj) * q;
            let m_eff = mi * mj * rsum * q;
            let (ai, aj) = (ri - 0.5 * delta, rj - 0.5 * delta);
            // relative velocity of i's contact point with respect to j's
            let vrel = vi - vel[j] + S::cross_av(wi * ai + omg[j] * aj, nrm);
            let vn = vrel.inner(nrm); // > 0 approaching
            let vn_damp = (vpi - vpred[j]).inner(nrm);
            let (fel, kn, sqrt_rd) = normal.elastic(pp, delta, r_eff);
            let visc = pp.eta * (m_eff * kn).sqrt();
            let cn = visc + pp.beta * kn;
            let fnm = (fel + cn * vn_damp).max(0.0);
            let mut f = nrm * (-fnm);
            if T::ACTIVE {
                let vt = vrel - nrm * vn;
                let kt = normal.shear_stiffness(pp, sqrt_rd);
                // η √(m* k_t) = η √(m* k_n) √(k_t/k_n), the ratio being a pair constant
                let ct = visc * pp.sqrt_kt_kn + pp.beta * kt;
                let ft = tangential.force(pp, kt, ct, fnm, vt, nrm, &mut hist[k - k0], dt);
                f += ft;
                let tq = S::cross_vv(nrm, ft);
                ti += tq * ai;
                torque[j] += tq * aj;
            }
            if R::ACTIVE {
                let w_roll = S::roll_part(wi - omg[j], nrm);
                let i_eff = 1.0 / (c.iinv[i] + c.iinv[j]);
                let mut spare = S::A::zero();
                let h = if R::HISTORY {
                    let h = &mut roll[k - k0];
                    *h = S::roll_part(*h, nrm);
                    h
                } else {
                    &mut spare
                };
                let mr = rolling.torque(pp.rolling_friction, fnm, kn, r_eff, w_roll, i_eff, h, dt);
                ti += mr;
                torque[j] -= mr;
            }
            fi += f;
            force[j] -= f;
        }
        force[i] += fi;
        torque[i] += ti;
    }
    (contacts, max_ratio, max_pair)
}

/// Per-thread accumulators of the parallel pair loop (pipeline scratch).
#[derive(Clone, Debug)]
pub struct ThreadBuffers<S: Space> {
    force: Vec<Vec<S::V>>,
    torque: Vec<Vec<S::A>>,
    hits: Vec<WallHit>,
    claims: Vec<Claim>,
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
            claims: Vec::new(),
        }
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
    const PERIODIC: bool,
>(
    normal: N,
    tangential: T,
    rolling: R,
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
    let mut st = ContactStats::default();
    let n = p.len();
    let cols = Cols::<S> {
        pos: &p.position,
        vel: &p.velocity,
        vpred: vn_eval.unwrap_or(&p.velocity[..]),
        omg: &p.angular_velocity,
        rad: &p.radius,
        mass: &p.mass,
        iinv: &p.inv_inertia,
        mat: &p.material,
    };
    let (offsets, partner) = (&list.offsets, &list.partner);
    let threads = threads.clamp(1, 64).min(n.max(1));
    let (contacts, mut max_ratio, mut max_pair) = if threads == 1 {
        pair_rows::<S, N, T, R, PERIODIC>(
            normal,
            tangential,
            rolling,
            &cols,
            offsets,
            partner,
            &mut list.history,
            &mut list.roll_history,
            0..n,
            &mut p.force,
            &mut p.torque,
            table,
            periods,
            dt,
        )
    } else {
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
        // split the history into the blocks' contiguous ranges
        let mut hist_blocks: Vec<&mut [S::V]> = Vec::with_capacity(threads);
        let mut rest: &mut [S::V] = &mut list.history;
        for t in 0..threads {
            let len = (offsets[bounds[t + 1]] - offsets[bounds[t]]) as usize;
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(len);
            hist_blocks.push(head);
            rest = tail;
        }
        let mut roll_blocks: Vec<&mut [S::A]> = Vec::with_capacity(threads);
        let mut rest_r: &mut [S::A] = &mut list.roll_history;
        for t in 0..threads {
            let len = if R::HISTORY {
                (offsets[bounds[t + 1]] - offsets[bounds[t]]) as usize
            } else {
                0
            };
            let (head, tail) = std::mem::take(&mut rest_r).split_at_mut(len);
            roll_blocks.push(head);
            rest_r = tail;
        }
        let mut results: Vec<RowStats> = vec![(0, 0.0, (0, 0)); threads];
        let cols_ref = &cols;
        rayon::scope(|s| {
            for (((((hist, roll), fbuf), tbuf), res), t) in hist_blocks
                .into_iter()
                .zip(roll_blocks)
                .zip(buffers.force.iter_mut())
                .zip(buffers.torque.iter_mut())
                .zip(results.iter_mut())
                .zip(0..threads)
            {
                let rows = bounds[t]..bounds[t + 1];
                s.spawn(move |_| {
                    fbuf.clear();
                    fbuf.resize(n, S::V::zero());
                    tbuf.clear();
                    tbuf.resize(n, S::A::zero());
                    *res = pair_rows::<S, N, T, R, PERIODIC>(
                        normal, tangential, rolling, cols_ref, offsets, partner, hist, roll, rows,
                        fbuf, tbuf, table, periods, dt,
                    );
                });
            }
        });
        for t in 0..threads {
            for (f, b) in p.force.iter_mut().zip(&buffers.force[t]) {
                *f += *b;
            }
            for (q, b) in p.torque.iter_mut().zip(&buffers.torque[t]) {
                *q += *b;
            }
        }
        let mut agg = (0u32, 0.0f64, (0u32, 0u32));
        for r in results {
            agg.0 += r.0;
            if r.1 > agg.1 {
                agg.1 = r.1;
                agg.2 = r.2;
            }
        }
        agg
    };
    let pos = &p.position;
    let vel = &p.velocity;
    let omg = &p.angular_velocity;
    let vpred = vn_eval.unwrap_or(&p.velocity[..]);
    let rad = &p.radius;
    let mass = &p.mass;
    let mat = &p.material;
    let p_iinv = &p.inv_inertia;
    let force = &mut p.force;
    let torque = &mut p.torque;
    st.particle_contacts = contacts;
    st.pairs_tested = list.partner.len() as u32;
    // walls
    for w in walls.walls.iter_mut() {
        w.force = nalgebra::Vector3::zeros();
        w.torque = nalgebra::Vector3::zeros();
    }
    {
        let wh = &list.wall_history;
        let touching = |e: usize| T::ACTIVE && wh[e] != S::V::zero();
        walls.resolve::<S>(
            &list.wall_pairs,
            pos,
            rad,
            &touching,
            &mut buffers.hits,
            &mut buffers.claims,
        );
    }
    let wall_contacts = buffers.hits.len() as u32;
    let mut wall_power = 0.0f64;
    // history hand-over first (a released mesh entry's spring moves to the new contact)
    for h in &buffers.hits {
        if h.inherit != u32::MAX {
            let (e, j) = (h.entry as usize, h.inherit as usize);
            if T::ACTIVE {
                list.wall_history[e] = list.wall_history[j];
                list.wall_history[j] = S::V::zero();
            }
            if R::HISTORY {
                list.wall_roll_history[e] = list.wall_roll_history[j];
                list.wall_roll_history[j] = S::A::zero();
            }
        }
    }
    // entries without a contact lose their history
    if T::ACTIVE || R::HISTORY {
        let mut next = buffers.hits.iter().map(|h| h.entry as usize).peekable();
        for e in 0..list.wall_pairs.len() {
            if next.peek() == Some(&e) {
                next.next();
                continue;
            }
            if T::ACTIVE {
                list.wall_history[e] = S::V::zero();
            }
            if R::HISTORY {
                list.wall_roll_history[e] = S::A::zero();
            }
        }
    }
    for h in &buffers.hits {
        let k = h.entry as usize;
        let i = h.particle as usize;
        let ri = rad[i];
        let wall = &mut walls.walls[h.wall as usize];
        let nrm = S::from_3(h.normal); // from particle to wall
        let delta = h.delta;
        if delta > max_ratio * ri {
            max_ratio = delta / ri;
            max_pair = (i as u32, u32::MAX);
        }
        let pp = table.get(mat[i], wall.material);
        let ai = ri - delta;
        // the wall's material at the contact moves with the wall and its surface (a belt)
        let v_wall = S::from_3(h.surface_velocity);
        let vrel = vel[i] - v_wall + S::cross_av(omg[i] * ai, nrm);
        let vn = vrel.inner(nrm);
        let vn_damp = (vpred[i] - S::from_3(h.body_velocity)).inner(nrm);
        let (fel, kn, sqrt_rd) = normal.elastic(pp, delta, h.r_eff);
        let m_eff = mass[i];
        let visc = pp.eta * (m_eff * kn).sqrt();
        let cn = visc + pp.beta * kn;
        let fnm = (fel + cn * vn_damp).max(0.0);
        let mut f = nrm * (-fnm);
        let mut couple = S::A::zero();
        if T::ACTIVE {
            let vt = vrel - nrm * vn;
            let kt = normal.shear_stiffness(pp, sqrt_rd);
            let ct = visc * pp.sqrt_kt_kn + pp.beta * kt;
            let ft = tangential.force(pp, kt, ct, fnm, vt, nrm, &mut list.wall_history[k], dt);
            f += ft;
            torque[i] += S::cross_vv(nrm, ft) * ai;
        }
        if R::ACTIVE {
            let w_roll = S::roll_part(omg[i], nrm);
            let i_eff = 1.0 / p_iinv[i];
            let mut spare = S::A::zero();
            let hr = if R::HISTORY {
                let hr = &mut list.wall_roll_history[k];
                *hr = S::roll_part(*hr, nrm);
                hr
            } else {
                &mut spare
            };
            couple = rolling.torque(pp.rolling_friction, fnm, kn, h.r_eff, w_roll, i_eff, hr, dt);
            torque[i] += couple;
        }
        force[i] += f;
        let f3 = S::to_3(f);
        wall.force -= f3;
        wall.torque -= (h.point - wall.pose.center()).cross(&f3) + S::ang_to_3(couple);
        wall_power += f.inner(v_wall);
    }
    st.wall_contacts = wall_contacts;
    st.wall_power = wall_power;
    st.max_overlap_ratio = max_ratio;
    st.max_overlap_pair = max_pair;
    st
}

/// Elastic energy stored in all contacts [J]: normal spring plus shear spring `½ k_t |ξ|²`.
pub fn elastic_energy<S: Space, N: NormalLaw>(
    normal: N,
    p: &ParticleSet<S>,
    list: &NeighborList<S>,
    walls: &WallSet,
    table: &MaterialPairTable,
    periods: &[f64; 3],
    periodic: bool,
) -> f64 {
    let mut e = 0.0;
    for i in 0..p.len() {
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
                e += normal.energy(pp, delta, r_eff);
                let (_, _, s) = normal.elastic(pp, delta, r_eff);
                e += 0.5 * normal.shear_stiffness(pp, s) * list.history[k].norm2();
            }
        }
    }
    let mut hits = Vec::new();
    let mut claims = Vec::new();
    walls.resolve::<S>(
        &list.wall_pairs,
        &p.position,
        &p.radius,
        &|_| false,
        &mut hits,
        &mut claims,
    );
    for h in &hits {
        let i = h.particle as usize;
        let r = h.r_eff;
        let pp = table.get(p.material[i], walls.walls[h.wall as usize].material);
        e += normal.energy(pp, h.delta, r);
        let (_, _, s) = normal.elastic(pp, h.delta, r);
        e += 0.5 * normal.shear_stiffness(pp, s) * list.wall_history[h.entry as usize].norm2();
    }
    e
}

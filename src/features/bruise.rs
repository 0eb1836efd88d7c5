//! Bruising of fruit: impacts recorded per fruit and partner, and a bruise volume accumulated
//! from the energy each impact absorbs.
//!
//! An **impact** is one contact episode between a fruit (a particle or a clump of a fruit
//! material) and a partner (a wall, another fruit, any other particle): it opens when they
//! touch and closes at the first evaluation they no longer do. Over the episode the observer
//! records
//! * the **peak normal force** [N] (for a clump, the sum over its members touching the same
//!   partner);
//! * the **Hertz peak pressure** `p0 = 3F_el/(2πa²)` with `a = √(R* δ)` and `F_el` the elastic
//!   part of the normal force [Pa] (Hertz 1882; Johnson, *Contact Mechanics*, 1985, §4.2), the
//!   largest over the episode;
//! * the **absorbed energy** `W = ∫ (F_n − F_el) v_n dt` [J]: the work of the non-elastic part
//!   of the normal force (the viscous part of the viscoelastic Hertz contact, after the
//!   non-attractive limit). Over an episode that begins and ends at zero overlap the elastic
//!   part does no net work, so `W` is exactly the normal kinetic energy the impact removes
//!   (up to the time discretisation). Between two fruit it is shared in proportion to their
//!   compliances `(1 − ν²)/E` (the softer fruit deforms, and absorbs, more).
//!
//! **Bruise volume** per impact: `BV = S · W` when the peak pressure exceeds the tissue failure
//! stress `σ_f` (below it the flesh deforms without cell failure and no bruise forms), zero
//! otherwise; `S` is the bruise susceptibility [m³/J]. Figures: pear S ≈ 3 cm³/J where it
//! saturates (Stropek & Gołacki 2020, Postharvest Biol. Technol.); apple flesh failure stress
//! ≈ 0.29 MPa; a bruise counts as commercially significant above 500 mm³. A fruit's bruise
//! volume is the sum over its impacts (open impacts counted as if they closed now).
//!
//! The observer runs only in scenes that declare `[bruising]`, after each force evaluation,
//! and does not change the dynamics.

use crate::collision::NeighborList;
use crate::collision::min_image;
use crate::contact::MaterialPairTable;
use crate::contact::NormalLaw;
use crate::data::ParticleSet;
use crate::math::{Linear, Space};
use crate::pipeline::ThreadBuffers;
use crate::walls::WallSet;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which particles are fruit and how they bruise.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BruiseConfig {
    /// fruit materials (indices); empty: the observer is off
    pub materials: Vec<u16>,
    /// bruise susceptibility S [m³/J]
    pub susceptibility: f64,
    /// tissue failure stress σ_f [Pa]: impacts with a lower Hertz peak pressure do not bruise
    pub failure_stress: f64,
    /// bruise volume above which a fruit counts as bruised [m³] (500 mm³ = 5e-7 m³)
    pub significant_volume: f64,
    /// compliance (1 − ν²)/E of each material [1/Pa], to share energy between two fruit
    pub compliance: Vec<f64>,
}

impl BruiseConfig {
    /// True when the observer is on.
    pub fn is_on(&self) -> bool {
        !self.materials.is_empty()
    }
}

/// A fruit: a single particle (by stable id) or a clump (by index).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Fruit {
    /// a particle, by its stable id
    Particle(u64),
    /// a clump, by its index in the world's clumps
    Clump(u32),
}

/// What a fruit hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Partner {
    /// a wall (handle)
    Wall(u16),
    /// another fruit
    Fruit(Fruit),
    /// a particle that is not fruit (stable id)
    Particle(u64),
}

/// One impact, open or closed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Impact {
    /// time of first contact [s]
    pub start: f64,
    /// time of the last evaluation in contact [s]
    pub end: f64,
    /// peak normal force [N]
    pub peak_force: f64,
    /// Hertz peak pressure [Pa]
    pub peak_pressure: f64,
    /// absorbed energy [J]
    pub absorbed: f64,
}

/// One fruit's record.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FruitTally {
    /// closed impacts
    pub impacts: u32,
    /// energy absorbed in closed impacts [J]
    pub absorbed: f64,
    /// bruise volume of closed impacts [m³]
    pub bruise_volume: f64,
    /// largest peak force of any impact [N]
    pub peak_force: f64,
    /// largest peak pressure of any impact [Pa]
    pub peak_pressure: f64,
}

/// What the observer keeps between evaluations (part of the world state and checkpoints).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct BruiseState {
    /// impacts in progress, keyed by fruit and partner
    pub open: BTreeMap<(Fruit, Partner), Impact>,
    /// per-fruit records of closed impacts
    pub fruit: BTreeMap<Fruit, FruitTally>,
    /// every closed impact, in closing order (fruit, partner, impact)
    pub log: Vec<(Fruit, Partner, Impact)>,
}

/// A fruit's bruise figures including its open impacts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FruitReport {
    /// the fruit
    pub fruit: Fruit,
    /// impacts (closed and open)
    pub impacts: u32,
    /// absorbed energy [J]
    pub absorbed: f64,
    /// bruise volume [m³]
    pub bruise_volume: f64,
    /// largest peak force [N]
    pub peak_force: f64,
    /// largest Hertz peak pressure [Pa]
    pub peak_pressure: f64,
}

impl BruiseState {
    /// Per-fruit figures, open impacts included (the order of [`Fruit`]).
    pub fn report(&self, cfg: &BruiseConfig) -> Vec<FruitReport> {
        let mut out: BTreeMap<Fruit, FruitReport> = BTreeMap::new();
        let entry = |out: &mut BTreeMap<Fruit, FruitReport>, f: Fruit| {
            *out.entry(f).or_insert(FruitReport {
                fruit: f,
                impacts: 0,
                absorbed: 0.0,
                bruise_volume: 0.0,
                peak_force: 0.0,
                peak_pressure: 0.0,
            })
        };
        for (f, t) in &self.fruit {
            let mut r = entry(&mut out, *f);
            r.impacts += t.impacts;
            r.absorbed += t.absorbed;
            r.bruise_volume += t.bruise_volume;
            r.peak_force = r.peak_force.max(t.peak_force);
            r.peak_pressure = r.peak_pressure.max(t.peak_pressure);
            out.insert(*f, r);
        }
        for ((f, _), imp) in &self.open {
            let mut r = entry(&mut out, *f);
            r.impacts += 1;
            r.absorbed += imp.absorbed;
            r.bruise_volume += bruise_volume(cfg, imp);
            r.peak_force = r.peak_force.max(imp.peak_force);
            r.peak_pressure = r.peak_pressure.max(imp.peak_pressure);
            out.insert(*f, r);
        }
        out.into_values().collect()
    }
}

/// Bruise volume of one impact [m³] (see the module docs).
pub fn bruise_volume(cfg: &BruiseConfig, imp: &Impact) -> f64 {
    if imp.peak_pressure > cfg.failure_stress {
        cfg.susceptibility * imp.absorbed
    } else {
        0.0
    }
}

/// One evaluation's contribution of a (fruit, partner) key.
#[derive(Clone, Copy, Default, Debug, Serialize, Deserialize)]
struct Sample {
    force: f64,
    pressure: f64,
    energy: f64,
}

/// One force evaluation's contacts of fruit, by (fruit, partner): the normal force summed over
/// the contacts of the key [N], the largest Hertz pressure [Pa] and the absorbed energy [J].
/// On several ranks each rank samples the fruit sides of its owned rows, and the ranks'
/// samples are combined ([`Samples::combine`], in rank order) before they are merged.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Samples(BTreeMap<(Fruit, Partner), Sample>);

impl Samples {
    /// Adds `other`'s samples to these (forces and energies summed, pressures the larger).
    pub fn combine(&mut self, other: Samples) {
        for (key, s) in other.0 {
            add_sample(&mut self.0, key, s.force, s.pressure, s.energy);
        }
    }
}

/// Samples the contacts of fruit in one force evaluation with step `dt` [s] (the normal law
/// `normal`, the velocities `vn_eval` the dashpot used): the sides of the owned rows only, so
/// a pair across a rank cut is sampled once on each side, for the fruit each rank owns.
#[allow(clippy::too_many_arguments)]
pub fn sample<S: Space, N: NormalLaw>(
    normal: N,
    cfg: &BruiseConfig,
    p: &ParticleSet<S>,
    vn_eval: Option<&[S::V]>,
    list: &NeighborList<S>,
    buffers: &ThreadBuffers<S>,
    walls: &WallSet,
    table: &MaterialPairTable,
    periods: Option<&[f64; 3]>,
    dt: f64,
) -> Samples {
    let obs = Observer {
        normal,
        cfg,
        p,
        vd: vn_eval.unwrap_or(&p.velocity[..]),
        table,
        dt,
    };
    let mut samples = BTreeMap::new();
    obs.pair_samples(list, periods, &mut samples);
    obs.wall_samples(list, buffers, walls, &mut samples);
    Samples(samples)
}

/// Merges one evaluation's `samples` at time `t` [s] into the open impacts of `state`: a new
/// key opens an impact, a seen one extends it, an open impact not seen closes into its
/// fruit's tally and the log.
pub fn merge(cfg: &BruiseConfig, state: &mut BruiseState, samples: Samples, t: f64) {
    merge_impacts(cfg, state, samples.0, t);
}

/// What one evaluation's observation reads.
struct Observer<'a, S: Space, N: NormalLaw> {
    /// the normal law
    normal: N,
    /// the fruit materials and how they bruise
    cfg: &'a BruiseConfig,
    /// the particles
    p: &'a ParticleSet<S>,
    /// the velocities the normal dashpot used [m/s]
    vd: &'a [S::V],
    /// the material pairs
    table: &'a MaterialPairTable,
    /// the time step [s]
    dt: f64,
}

/// Adds one contact's normal force `force` [N], Hertz pressure `pressure` [Pa] and absorbed
/// energy `energy` [J] to the evaluation's sample of `key`.
fn add_sample(
    samples: &mut BTreeMap<(Fruit, Partner), Sample>,
    key: (Fruit, Partner),
    force: f64,
    pressure: f64,
    energy: f64,
) {
    let s = samples.entry(key).or_default();
    s.force += force;
    s.pressure = s.pressure.max(pressure);
    s.energy += energy;
}

impl<S: Space, N: NormalLaw> Observer<'_, S, N> {
    /// The fruit particle slot `i` belongs to, if it is fruit (a handful of fruit materials:
    /// a scan, no allocation per evaluation).
    fn fruit_of(&self, i: usize) -> Option<Fruit> {
        let p = self.p;
        if !self.cfg.materials.contains(&p.material[i]) {
            return None;
        }
        Some(match p.clump_member(i) {
            Some(place) => Fruit::Clump(place.clump.0),
            None => Fruit::Particle(p.id[i]),
        })
    }

    /// One contact of overlap `delta` [m], radius `r_eff` [m], mass `m_eff` [kg], normal
    /// velocities `(vn, vn_damp)` [m/s] (stored, and the dashpot's) and normal history `hist`:
    /// the normal force as the kernel computes it [N], the Hertz peak pressure [Pa] and the
    /// work of the force's non-elastic part over the step [J].
    fn contact(
        &self,
        pp: &crate::contact::PairParams,
        delta: f64,
        r_eff: f64,
        m_eff: f64,
        (vn, vn_damp): (f64, f64),
        hist: f64,
    ) -> (f64, f64, f64) {
        let (normal, dt) = (self.normal, self.dt);
        let nf = crate::contact::normal_force(normal, pp, delta, r_eff, m_eff, vn_damp, hist);
        let (fnm, fel) = (nf.force, nf.elastic);
        let a2 = r_eff * delta;
        // Hertz's pressure belongs to the elastic field: from the elastic part of the force
        // (the dashpot's share is not a contact stress and would diverge as δ → 0)
        let p0 = if a2 > 0.0 {
            3.0 * fel.max(0.0) / (2.0 * std::f64::consts::PI * a2)
        } else {
            0.0
        };
        let mut absorbed = (fnm - fel) * vn * dt;
        // a plastic normal law dissipates part of the elastic force's work on loading
        let plastic = normal.plastic_fraction(pp, delta, hist);
        if plastic > 0.0 {
            absorbed += plastic * fel * vn * dt;
        }
        (fnm, p0, absorbed)
    }

    /// The samples of the touching particle pairs with a fruit in them (periodic offsets by
    /// `periods` [m] where given); two fruit share the absorbed energy by compliance.
    fn pair_samples(
        &self,
        list: &NeighborList<S>,
        periods: Option<&[f64; 3]>,
        samples: &mut BTreeMap<(Fruit, Partner), Sample>,
    ) {
        let (p, cfg, vd) = (self.p, self.cfg, self.vd);
        let owned = p.owned();
        for i in 0..p.len() {
            let (a, b) = (list.offsets[i] as usize, list.offsets[i + 1] as usize);
            let fi = self.fruit_of(i);
            for k in a..b {
                let j = list.partner[k] as usize;
                let fj = self.fruit_of(j);
                if fi.is_none() && fj.is_none() {
                    continue;
                }
                if fi.is_some() && fi == fj {
                    continue; // members of one clump
                }
                let mut d = p.position[j] - p.position[i];
                if let Some(per) = periods {
                    min_image::<S>(&mut d, per);
                }
                let rsum = p.radius[i] + p.radius[j];
                let dist2 = d.norm2();
                if dist2 >= rsum * rsum {
                    continue;
                }
                let dist = dist2.sqrt();
                let nrm = d * (1.0 / dist);
                let delta = rsum - dist;
                let (ri, rj) = (p.radius[i], p.radius[j]);
                let (mi, mj) = (p.mass[i], p.mass[j]);
                let r_eff = ri * rj / rsum;
                let m_eff = mi * mj / (mi + mj);
                let vn = (p.velocity[i] - p.velocity[j]).inner(nrm);
                let vn_damp = (vd[i] - vd[j]).inner(nrm);
                let pp = self.table.get(p.material[i], p.material[j]);
                let hn = list.history.normal.get(k).copied().unwrap_or(0.0);
                let (f, p0, w) = self.contact(pp, delta, r_eff, m_eff, (vn, vn_damp), hn);
                let ci = cfg
                    .compliance
                    .get(p.material[i] as usize)
                    .copied()
                    .unwrap_or(1.0);
                let cj = cfg
                    .compliance
                    .get(p.material[j] as usize)
                    .copied()
                    .unwrap_or(1.0);
                let share_i = if fj.is_some() { ci / (ci + cj) } else { 1.0 };
                if let Some(x) = fi.filter(|_| i < owned) {
                    let other = fj.map_or(Partner::Particle(p.id[j]), Partner::Fruit);
                    add_sample(samples, (x, other), f, p0, w * share_i);
                }
                if let Some(y) = fj.filter(|_| j < owned) {
                    let other = fi.map_or(Partner::Particle(p.id[i]), Partner::Fruit);
                    let share_j = if fi.is_some() { 1.0 - share_i } else { 1.0 };
                    add_sample(samples, (y, other), f, p0, w * share_j);
                }
            }
        }
    }

    /// The samples of the fruit's wall contacts (the kernel's hits in `buffers`).
    fn wall_samples(
        &self,
        list: &NeighborList<S>,
        buffers: &ThreadBuffers<S>,
        walls: &WallSet,
        samples: &mut BTreeMap<(Fruit, Partner), Sample>,
    ) {
        let (p, vd) = (self.p, self.vd);
        for h in buffers.hits() {
            let i = h.particle as usize;
            let Some(x) = self.fruit_of(i) else {
                continue;
            };
            let Some(wall) = walls.walls.get(h.wall as usize) else {
                continue;
            };
            let nrm = S::from_3(h.normal);
            let vn = (p.velocity[i] - S::from_3(h.surface_velocity)).inner(nrm);
            let vn_damp = (vd[i] - S::from_3(h.body_velocity)).inner(nrm);
            let pp = self.table.get(p.material[i], wall.material);
            let hn = (list.wall_history.normal)
                .get(h.entry as usize)
                .copied()
                .unwrap_or(0.0);
            let (f, p0, w) = self.contact(pp, h.delta, h.r_eff, p.mass[i], (vn, vn_damp), hn);
            add_sample(samples, (x, Partner::Wall(h.wall)), f, p0, w);
        }
    }
}

/// Merges one evaluation's `samples` at time `t` [s] into the open impacts: a new key opens
/// an impact, a seen one extends it, an open impact not seen closes into its fruit's tally
/// and the log.
fn merge_impacts(
    cfg: &BruiseConfig,
    state: &mut BruiseState,
    samples: BTreeMap<(Fruit, Partner), Sample>,
    t: f64,
) {
    let open = std::mem::take(&mut state.open);
    let mut s_iter = samples.into_iter().peekable();
    let mut o_iter = open.into_iter().peekable();
    loop {
        let order = match (s_iter.peek(), o_iter.peek()) {
            (None, None) => break,
            (Some(_), None) => std::cmp::Ordering::Less,
            (None, Some(_)) => std::cmp::Ordering::Greater,
            (Some((ks, _)), Some((ko, _))) => ks.cmp(ko),
        };
        match order {
            std::cmp::Ordering::Less => {
                if let Some((key, s)) = s_iter.next() {
                    state.open.insert(
                        key,
                        Impact {
                            start: t,
                            end: t,
                            peak_force: s.force,
                            peak_pressure: s.pressure,
                            absorbed: s.energy,
                        },
                    );
                }
            }
            std::cmp::Ordering::Equal => {
                if let (Some((key, s)), Some((_, mut imp))) = (s_iter.next(), o_iter.next()) {
                    imp.end = t;
                    imp.peak_force = imp.peak_force.max(s.force);
                    imp.peak_pressure = imp.peak_pressure.max(s.pressure);
                    imp.absorbed += s.energy;
                    state.open.insert(key, imp);
                }
            }
            std::cmp::Ordering::Greater => {
                if let Some(((fruit, partner), imp)) = o_iter.next() {
                    close_impact(cfg, state, fruit, partner, imp);
                }
            }
        }
    }
}

/// Closes `imp` of (`fruit`, `partner`) into the fruit's tally and the log.
fn close_impact(
    cfg: &BruiseConfig,
    state: &mut BruiseState,
    fruit: Fruit,
    partner: Partner,
    imp: Impact,
) {
    let tally = state.fruit.entry(fruit).or_default();
    tally.impacts += 1;
    tally.absorbed += imp.absorbed;
    tally.bruise_volume += bruise_volume(cfg, &imp);
    tally.peak_force = tally.peak_force.max(imp.peak_force);
    tally.peak_pressure = tally.peak_pressure.max(imp.peak_pressure);
    state.log.push((fruit, partner, imp));
}

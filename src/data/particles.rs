//! Particles as columns (struct of arrays).
//!
//! Every per-particle quantity is one `Vec`, indexed by the particle's slot. Hot loops take the
//! columns as slices. A particle's stable identity across reordering and checkpoints is its `id`.

use crate::data::{ClumpMember, MaterialId, OptionalColumn};
use crate::math::{Linear, Space};
use serde::{Deserialize, Serialize};

/// A particle handed to [`ParticleSet::push`] (the API edge; the set stores columns).
#[derive(Clone, Debug)]
pub struct ParticleDesc<S: Space> {
    /// centre position [m]
    pub position: S::V,
    /// velocity [m/s]
    pub velocity: S::V,
    /// angular velocity [rad/s]
    pub angular_velocity: S::A,
    /// radius [m]
    pub radius: f64,
    /// mass [kg]
    pub mass: f64,
    /// moment of inertia about the centre [kg·m²]
    pub inertia: f64,
    /// material of the particle
    pub material: MaterialId,
}

/// Mass [kg] and moment of inertia [kg·m²] of a homogeneous sphere (3-D) or a disc of thickness
/// `thickness` [m] (2-D), radius `r` [m], density `rho` [kg/m³].
///
/// Sphere: m = 4/3 π r³ ρ, I = 2/5 m r². Disc: m = π r² t ρ, I = 1/2 m r².
pub fn mass_and_inertia(dim: usize, r: f64, rho: f64, thickness: f64) -> (f64, f64) {
    if dim == 2 {
        let m = std::f64::consts::PI * r * r * thickness * rho;
        (m, 0.5 * m * r * r)
    } else {
        let m = 4.0 / 3.0 * std::f64::consts::PI * r * r * r * rho;
        (m, 0.4 * m * r * r)
    }
}

/// The particle columns.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct ParticleSet<S: Space> {
    /// stable identity of each particle
    pub id: Vec<u64>,
    /// centre position [m]
    pub position: Vec<S::V>,
    /// velocity [m/s] (at the half step for the leapfrog integrator)
    pub velocity: Vec<S::V>,
    /// angular velocity [rad/s]
    pub angular_velocity: Vec<S::A>,
    /// force of the last evaluation [N]
    pub force: Vec<S::V>,
    /// torque of the last evaluation [N·m]
    pub torque: Vec<S::A>,
    /// radius [m]
    pub radius: Vec<f64>,
    /// mass [kg]
    pub mass: Vec<f64>,
    /// inverse mass [1/kg]
    pub inv_mass: Vec<f64>,
    /// inverse moment of inertia [1/(kg·m²)]
    pub inv_inertia: Vec<f64>,
    /// material index into the material set
    pub material: Vec<u16>,
    /// side bits of the measurement planes (bit k: on the normal side of plane k); on only in
    /// a scene with measurement planes (a new particle gets 0 until the flow stage sets it)
    #[serde(default)]
    pub side: OptionalColumn<u32>,
    /// clump membership, one [`ClumpMember::word`] per particle ([`ClumpMember::FREE`] for a
    /// free particle, also what a new particle gets; read it with
    /// [`ParticleSet::clump_member`]); on only in a scene with clumps
    #[serde(default)]
    pub body: OptionalColumn<u32>,
    /// free surface liquid of each particle [m³] (not held in a bridge; a new particle gets 0);
    /// on only in a scene with wet material
    #[serde(default)]
    pub liquid: OptionalColumn<f64>,
    next_id: u64,
    /// copies of other ranks' particles at the end of the columns (domain decomposition, see
    /// [`crate::pipeline::ranks`]): rows `owned()..len()` are ghosts, refreshed from their
    /// owners every step and never integrated here; 0 in a run on one rank
    #[serde(default)]
    ghosts: usize,
}

impl<S: Space> Default for ParticleSet<S> {
    fn default() -> Self {
        Self {
            id: Vec::new(),
            position: Vec::new(),
            velocity: Vec::new(),
            angular_velocity: Vec::new(),
            force: Vec::new(),
            torque: Vec::new(),
            radius: Vec::new(),
            mass: Vec::new(),
            inv_mass: Vec::new(),
            inv_inertia: Vec::new(),
            material: Vec::new(),
            side: OptionalColumn::off(),
            body: OptionalColumn::off(),
            liquid: OptionalColumn::off(),
            next_id: 0,
            ghosts: 0,
        }
    }
}

impl<S: Space> ParticleSet<S> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when the set holds no particle.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Number of rows this rank integrates (every row but the ghosts at the end).
    #[inline]
    pub fn owned(&self) -> usize {
        self.position.len() - self.ghosts
    }

    /// Number of ghost rows (copies of other ranks' particles) at the end of the columns.
    #[inline]
    pub fn ghosts(&self) -> usize {
        self.ghosts
    }

    /// Declares the last `n` rows ghosts (clamped to the length).
    pub fn set_ghosts(&mut self, n: usize) {
        self.ghosts = n.min(self.len());
    }

    /// The particles in `rows` (in that order) as a new set of owned rows; its next id is
    /// this set's.
    pub fn gather(&self, rows: &[u32]) -> Self {
        let mut out = self.clone_empty();
        out.extend_rows(self, rows);
        out
    }

    /// Appends the rows `rows` of `other` (whose optional columns must be on exactly when this
    /// set's are), as owned rows when this set has no ghosts.
    pub fn extend_rows(&mut self, other: &Self, rows: &[u32]) {
        fn ext<T: Copy>(col: &mut Vec<T>, src: &[T], rows: &[u32]) {
            col.extend(rows.iter().map(|&r| src[r as usize]));
        }
        ext(&mut self.id, &other.id, rows);
        ext(&mut self.position, &other.position, rows);
        ext(&mut self.velocity, &other.velocity, rows);
        ext(&mut self.angular_velocity, &other.angular_velocity, rows);
        ext(&mut self.force, &other.force, rows);
        ext(&mut self.torque, &other.torque, rows);
        ext(&mut self.radius, &other.radius, rows);
        ext(&mut self.mass, &other.mass, rows);
        ext(&mut self.inv_mass, &other.inv_mass, rows);
        ext(&mut self.inv_inertia, &other.inv_inertia, rows);
        ext(&mut self.material, &other.material, rows);
        for &r in rows {
            let r = r as usize;
            self.side.push(other.side.get(r).unwrap_or(0));
            self.body
                .push(other.body.get(r).unwrap_or(ClumpMember::FREE));
            self.liquid.push(other.liquid.get(r).unwrap_or(0.0));
        }
        self.next_id = self.next_id.max(other.next_id);
    }

    /// An empty set with the same optional columns switched on and the same next id.
    pub fn clone_empty(&self) -> Self {
        let mut out = Self {
            next_id: self.next_id,
            ..Self::default()
        };
        if self.side.is_on() {
            out.side = OptionalColumn::on(Vec::new());
        }
        if self.body.is_on() {
            out.body = OptionalColumn::on(Vec::new());
        }
        if self.liquid.is_on() {
            out.liquid = OptionalColumn::on(Vec::new());
        }
        out
    }

    /// Takes the next stable id, as [`ParticleSet::push`] would (for a particle another
    /// rank keeps).
    pub fn take_id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id - 1
    }

    /// Appends a particle with the stable id `id` (taken with [`ParticleSet::take_id`] on
    /// every rank alike) and returns its slot.
    pub fn push_with_id(&mut self, p: ParticleDesc<S>, id: u64) -> usize {
        let slot = self.push(p);
        self.id[slot] = id;
        self.next_id = self.next_id.max(id + 1);
        slot
    }

    /// Makes room for exactly `additional` more particles in every column, so that a set
    /// grown by a known count holds no spare capacity (pushes alone grow the columns by
    /// doubling: up to twice the memory, and the old and new buffer side by side while each
    /// column grows).
    pub fn reserve_exact(&mut self, additional: usize) {
        self.id.reserve_exact(additional);
        self.position.reserve_exact(additional);
        self.velocity.reserve_exact(additional);
        self.angular_velocity.reserve_exact(additional);
        self.force.reserve_exact(additional);
        self.torque.reserve_exact(additional);
        self.radius.reserve_exact(additional);
        self.mass.reserve_exact(additional);
        self.inv_mass.reserve_exact(additional);
        self.inv_inertia.reserve_exact(additional);
        self.material.reserve_exact(additional);
        self.side.reserve_exact(additional);
        self.body.reserve_exact(additional);
        self.liquid.reserve_exact(additional);
    }

    /// Appends a particle and returns its slot.
    pub fn push(&mut self, p: ParticleDesc<S>) -> usize {
        let slot = self.len();
        self.id.push(self.next_id);
        self.next_id += 1;
        self.position.push(p.position);
        self.velocity.push(p.velocity);
        self.angular_velocity.push(p.angular_velocity);
        self.force.push(S::V::zero());
        self.torque.push(S::A::zero());
        self.radius.push(p.radius);
        self.mass.push(p.mass);
        self.inv_mass.push(1.0 / p.mass);
        self.inv_inertia.push(1.0 / p.inertia);
        self.material.push(p.material.0);
        self.side.push(0);
        self.body.push(ClumpMember::FREE);
        self.liquid.push(0.0);
        slot
    }

    /// Translational plus rotational kinetic energy of the owned rows [J].
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.owned()).map(|i| self.kinetic_energy_of(i)).sum()
    }

    /// Kinetic energy of the particle in slot `i` [J]: `½ m v² + ½ I ω²`.
    #[inline]
    pub fn kinetic_energy_of(&self, i: usize) -> f64 {
        0.5 * self.mass[i] * self.velocity[i].norm2()
            + 0.5 * self.angular_velocity[i].norm2() / self.inv_inertia[i]
    }

    /// Total linear momentum [kg·m/s].
    pub fn momentum(&self) -> S::V {
        let mut p = S::V::zero();
        for i in 0..self.len() {
            p += self.velocity[i] * self.mass[i];
        }
        p
    }

    /// Smallest radius [m], or `None` for an empty set.
    pub fn min_radius(&self) -> Option<f64> {
        self.radius.iter().copied().reduce(f64::min)
    }

    /// Largest radius [m], or `None` for an empty set.
    pub fn max_radius(&self) -> Option<f64> {
        self.radius.iter().copied().reduce(f64::max)
    }

    /// Reorders every column by `order` (new slot `k` takes old slot `order[k]`).
    pub fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(col: &mut Vec<T>, order: &[u32]) {
            let old = std::mem::take(col);
            col.extend(order.iter().map(|&o| old[o as usize]));
        }
        apply(&mut self.id, order);
        apply(&mut self.position, order);
        apply(&mut self.velocity, order);
        apply(&mut self.angular_velocity, order);
        apply(&mut self.force, order);
        apply(&mut self.torque, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.inv_inertia, order);
        apply(&mut self.material, order);
        self.side.permute(order);
        self.body.permute(order);
        self.liquid.permute(order);
    }

    /// Keeps the particles whose `keep` entry is true, in their order (ghost rows stay
    /// behind the owned ones).
    pub fn retain(&mut self, keep: &[bool]) {
        let owned = self.owned();
        let dropped_ghosts = keep
            .iter()
            .enumerate()
            .filter(|&(i, &k)| i >= owned && !k)
            .count();
        self.ghosts -= dropped_ghosts.min(self.ghosts);
        fn apply<T: Copy>(col: &mut Vec<T>, keep: &[bool]) {
            let mut k = keep.iter();
            col.retain(|_| k.next().copied().unwrap_or(true));
        }
        apply(&mut self.id, keep);
        apply(&mut self.position, keep);
        apply(&mut self.velocity, keep);
        apply(&mut self.angular_velocity, keep);
        apply(&mut self.force, keep);
        apply(&mut self.torque, keep);
        apply(&mut self.radius, keep);
        apply(&mut self.mass, keep);
        apply(&mut self.inv_mass, keep);
        apply(&mut self.inv_inertia, keep);
        apply(&mut self.material, keep);
        self.side.retain(keep);
        self.body.retain(keep);
        self.liquid.retain(keep);
    }

    /// The clump place of the particle in slot `i`, `None` for a free particle (or a scene
    /// without clumps).
    #[inline]
    pub fn clump_member(&self, i: usize) -> Option<ClumpMember> {
        self.body.get(i).and_then(ClumpMember::from_word)
    }

    /// Total free surface liquid of the particles [m³] (0 without a liquid column).
    pub fn free_liquid(&self) -> f64 {
        self.liquid.values().map_or(0.0, |l| l.iter().sum())
    }
}

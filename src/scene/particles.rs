//! `[[particles]]` and `[[clumps]]` placed in the scene, and the check that they start inside
//! the walls.

use super::{CsvParticles, LatticeParticles, ListParticles, ParticleSection, RandomParticles};
use super::{MAX_GROUP_PARTICLES, Scene, SceneError};
use crate::data::{ClumpBody, MaterialSet, ParticleSet};
use crate::math::{Linear, Space};
use crate::walls::WallSet;
use rand::{RngExt, SeedableRng};

/// The particles of a scene, its clumps, and the particle count at the end of each
/// `[[particles]]` group (and after the clumps, when there are any).
type PlacedParticles<S> = (ParticleSet<S>, Vec<ClumpBody>, Vec<usize>);

/// Overlap of the deepest initial pair, as a share of the smaller radius, above which a run is
/// refused unless `simulation.allow_overlaps = true` [-]. At a quarter of the radius the Hertz
/// contact radius √(R*δ) of two equal spheres is a third of their radius, past the small-strain
/// range every contact law here assumes (Johnson 1985, §4.2), and the stored energy
/// (U ∝ E* √R* δ^{5/2}) is 10⁴–10⁶ times a bead's weight over its diameter for typical moduli:
/// the start would be an explosion, not the scene the user meant. Smaller overlaps (a jittered
/// lattice, a settled bed from another code) are reported by `check` and run.
pub const DEEP_OVERLAP_RATIO: f64 = 0.25;

/// Most pair distances the initial-overlap search computes before it stops and reports what it
/// found (a pile of coincident particles would otherwise cost N² checks).
const OVERLAP_CHECK_BUDGET: u64 = 200_000_000;

/// Overlapping pairs among the initial particles (members of one clump excluded: they overlap
/// by design), as `demeter check` reports them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InitialOverlaps {
    /// pairs that overlap (centre distance below the sum of the radii)
    pub pairs: u64,
    /// pairs whose centres coincide (distance below 10⁻⁹ of the smaller radius)
    pub coincident: u64,
    /// deepest overlap as a share of the smaller radius [-]
    pub worst_ratio: f64,
    /// the deepest pair (particle indices in scene order)
    pub worst_pair: Option<(usize, usize)>,
    /// false when the search stopped at its budget (the counts are then lower bounds)
    pub complete: bool,
}

impl std::fmt::Display for InitialOverlaps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let bound = if self.complete { "" } else { "at least " };
        write!(
            f,
            "{bound}{} overlapping pair(s) of particles at the start, the deepest by {:.3} of the smaller radius",
            self.pairs, self.worst_ratio
        )?;
        if self.coincident > 0 {
            write!(f, ", {bound}{} with coincident centres", self.coincident)?;
        }
        Ok(())
    }
}

/// Finds the overlapping pairs among `p` with a cell grid of twice the largest radius (each
/// pair checked once; centres far outside any sensible domain saturate into the outer cells).
pub fn initial_overlaps<S: Space>(p: &ParticleSet<S>) -> InitialOverlaps {
    let mut out = InitialOverlaps {
        complete: true,
        ..Default::default()
    };
    let Some(rmax) = p.max_radius() else {
        return out;
    };
    let cell = 2.0 * rmax;
    let key = |i: usize| {
        let x = S::to_3(p.position[i]);
        [
            (x.x / cell).floor() as i64,
            (x.y / cell).floor() as i64,
            (x.z / cell).floor() as i64,
        ]
    };
    let mut grid: std::collections::HashMap<[i64; 3], Vec<u32>> = std::collections::HashMap::new();
    for i in 0..p.len() {
        grid.entry(key(i)).or_default().push(i as u32);
    }
    let clump = |i: usize| p.clump_member(i).map(|m| m.clump);
    let mut checks = 0u64;
    for i in 0..p.len() {
        let k = key(i);
        let xi = S::to_3(p.position[i]);
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let c = [
                        k[0].saturating_add(dx),
                        k[1].saturating_add(dy),
                        k[2].saturating_add(dz),
                    ];
                    let Some(cands) = grid.get(&c) else { continue };
                    for &j in cands {
                        let j = j as usize;
                        if j <= i {
                            continue;
                        }
                        checks += 1;
                        if checks > OVERLAP_CHECK_BUDGET {
                            out.complete = false;
                            return out;
                        }
                        let d = (S::to_3(p.position[j]) - xi).norm();
                        let (ri, rj) = (p.radius[i], p.radius[j]);
                        let overlap = ri + rj - d;
                        if overlap <= 0.0 || (clump(i).is_some() && clump(i) == clump(j)) {
                            continue;
                        }
                        let rmin = ri.min(rj);
                        out.pairs += 1;
                        if d < 1e-9 * rmin {
                            out.coincident += 1;
                        }
                        let ratio = overlap / rmin;
                        if ratio > out.worst_ratio {
                            out.worst_ratio = ratio;
                            out.worst_pair = Some((i, j));
                        }
                    }
                }
            }
        }
    }
    out
}

impl Scene {
    /// `simulation.thickness` of a 2-D scene [m] (1 m when not given; refused in 3-D).
    pub(super) fn thickness<S: Space>(&self) -> Result<f64, SceneError> {
        let sim = &self.file.simulation;
        let thickness = match sim.thickness {
            Some(t) => {
                if S::DIM == 3 {
                    return Err(self.err("simulation.thickness", "only used by 2-D scenes"));
                }
                self.positive("simulation.thickness", t, "m")?
            }
            None => 1.0,
        };
        Ok(thickness)
    }

    /// `[[particles]]` then `[[clumps]]`: the groups' particles (seeded from `simulation.seed`),
    /// then the clumps' members; returns the particles, the clumps and the particle count at the
    /// end of each group (and after the clumps, when there are any).
    pub(super) fn build_particles<S: Space>(
        &self,
        mats: &MaterialSet,
        thickness: f64,
    ) -> Result<PlacedParticles<S>, SceneError> {
        let f = &self.file;
        let sim = &f.simulation;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(sim.seed);
        let mut particles = ParticleSet::<S>::default();
        let mut group_end = Vec::with_capacity(f.particles.len());
        for (gi, group) in f.particles.iter().enumerate() {
            self.add_group(gi, group, mats, thickness, &mut rng, &mut particles)?;
            group_end.push(particles.len());
        }
        let clumps = self.build_clumps::<S>(mats, &mut particles)?;
        if !clumps.is_empty() {
            group_end.push(particles.len());
        }
        Ok((particles, clumps, group_end))
    }

    /// The initial overlaps of `particles`; an error naming the group of the deepest pair when
    /// it overlaps by more than [`DEEP_OVERLAP_RATIO`] of the smaller radius (or two centres
    /// coincide) and the scene does not set `simulation.allow_overlaps = true`.
    pub(super) fn check_initial_overlaps<S: Space>(
        &self,
        particles: &ParticleSet<S>,
        group_end: &[usize],
    ) -> Result<InitialOverlaps, SceneError> {
        let o = initial_overlaps(particles);
        let deep = o.coincident > 0 || o.worst_ratio > DEEP_OVERLAP_RATIO || !o.complete;
        if deep && !self.file.simulation.allow_overlaps {
            let (i, j) = o.worst_pair.unwrap_or((0, 0));
            let group = |k: usize| {
                let g = group_end.partition_point(|&e| e <= k);
                if g < self.file.particles.len() {
                    format!("particles[{g}]")
                } else {
                    "clumps".to_string()
                }
            };
            let x = S::to_3(particles.position[i]);
            return Err(self.err(
                group(i),
                format!(
                    "{o} (particle {i} of {} and particle {j} of {}, at ({:.4e}, {:.4e}, {:.4e}) m): the first step would blow them apart; separate them, or set simulation.allow_overlaps = true to run anyway",
                    group(i),
                    group(j),
                    x.x,
                    x.y,
                    x.z
                ),
            ));
        }
        Ok(o)
    }

    /// Checks that every particle starts on the particle side of every wall plane; the error
    /// names the particle's group (`group_end` as [`Scene::build_particles`] returns it).
    pub(super) fn check_start_inside_walls<S: Space>(
        &self,
        particles: &ParticleSet<S>,
        walls: &WallSet,
        group_end: &[usize],
    ) -> Result<(), SceneError> {
        let f = &self.file;
        // every particle starts on the particle side of every wall plane (a box's planes are
        // infinite: a particle outside the box would meet a huge overlap at the first step)
        for pe in &walls.prims {
            for i in 0..particles.len() {
                let x = walls.walls[pe.wall as usize]
                    .pose
                    .to_body(S::to_3(particles.position[i]));
                let dist = walls.closest(&pe.prim, x).distance;
                if dist < 0.0 {
                    let g = group_end.iter().position(|&e| i < e).unwrap_or(0);
                    let x = S::to_3(particles.position[i]);
                    // the groups' particles come first, then the clumps' members
                    let key = if g < f.particles.len() {
                        format!("particles[{g}]")
                    } else {
                        "clumps".to_string()
                    };
                    return Err(self.err(
                        key,
                        format!(
                            "a particle at ({:.6}, {:.6}, {:.6}) m starts outside wall \"{}\" (walls[{}])",
                            x.x,
                            x.y,
                            x.z,
                            walls.walls[pe.wall as usize].name,
                            pe.wall
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Adds the particles of group `gi` (`particles[gi]`) to `out`; the random draws (lattice
    /// jitter, random packing) come from `rng`.
    fn add_group<S: Space>(
        &self,
        gi: usize,
        group: &ParticleSection,
        mats: &MaterialSet,
        thickness: f64,
        rng: &mut rand_chacha::ChaCha8Rng,
        out: &mut ParticleSet<S>,
    ) -> Result<(), SceneError> {
        match group {
            ParticleSection::List(g) => self.list_group(gi, g, mats, thickness, out),
            ParticleSection::Csv(g) => self.csv_group(gi, g, mats, thickness, out),
            ParticleSection::Lattice(g) => self.lattice_group(gi, g, mats, thickness, rng, out),
            ParticleSection::Random(g) => self.random_group(gi, g, mats, thickness, rng, out),
            // built by `Scene::state_start` (the only group of its scene)
            ParticleSection::State(_) => Err(self.err(
                format!("particles[{gi}].kind"),
                "a \"state\" group must be the only [[particles]] group",
            )),
        }
    }

    /// `[[particles]]` of `type = "list"`: each entry's position [m], radius [m], velocity [m/s]
    /// and spin [rad/s].
    fn list_group<S: Space>(
        &self,
        gi: usize,
        group: &ListParticles,
        mats: &MaterialSet,
        thickness: f64,
        out: &mut ParticleSet<S>,
    ) -> Result<(), SceneError> {
        let k = |s: &str| format!("particles[{gi}].{s}");
        let ListParticles { material, entries } = group;
        let mat = self.material_id(mats, &k("material"), material)?;
        for (pi, e) in entries.iter().enumerate() {
            let key = k(&format!("entries[{pi}]"));
            let pos = self.vector::<S>(&format!("{key}.position"), &e.position)?;
            let vel = self.opt_vector::<S>(&format!("{key}.velocity"), &e.velocity)?;
            let om = self.angular::<S>(&format!("{key}.angular_velocity"), &e.angular_velocity)?;
            self.push_particle(
                &key, mats, mat, thickness, pos, e.radius, vel, om, e.mass, out,
            )?;
        }
        Ok(())
    }

    /// `[[particles]]` of `type = "csv"`: one particle per row (position [m], radius [m], then
    /// optionally velocity [m/s] and spin [rad/s]).
    fn csv_group<S: Space>(
        &self,
        gi: usize,
        group: &CsvParticles,
        mats: &MaterialSet,
        thickness: f64,
        out: &mut ParticleSet<S>,
    ) -> Result<(), SceneError> {
        let k = |s: &str| format!("particles[{gi}].{s}");
        let CsvParticles { material, file } = group;
        let mat = self.material_id(mats, &k("material"), material)?;
        let (path, rows) = self.numeric_csv(&k("file"), file)?;
        let d = S::DIM;
        let before = out.len();
        for (line, vals) in rows {
            let na = if d == 2 { 1 } else { 3 };
            if ![d + 1, 2 * d + 1, 2 * d + 1 + na].contains(&vals.len()) {
                return Err(self.err(
                    k("file"),
                    format!(
                        "{} line {}: expected {} (position, radius), {} (+ velocity) or {} (+ spin) columns, got {}",
                        path.display(),
                        line,
                        d + 1,
                        2 * d + 1,
                        2 * d + 1 + na,
                        vals.len()
                    ),
                ));
            }
            let key = format!("{}[line {}]", k("file"), line);
            let pos = self.vector::<S>(&key, &vals[..d])?;
            let vel = if vals.len() > d + 1 {
                self.vector::<S>(&key, &vals[d + 1..2 * d + 1])?
            } else {
                S::V::zero()
            };
            let om = if vals.len() > 2 * d + 1 {
                self.angular::<S>(&key, &Some(vals[2 * d + 1..].to_vec()))?
            } else {
                S::A::zero()
            };
            self.push_particle(&key, mats, mat, thickness, pos, vals[d], vel, om, None, out)?;
        }
        if out.len() == before {
            return Err(self.err(
                k("file"),
                format!("{}: no particles in the file", path.display()),
            ));
        }
        Ok(())
    }

    /// `[[particles]]` of `type = "lattice"`: a regular grid from `origin` [m] at `spacing` [m]
    /// (default one diameter), each coordinate jittered by up to `jitter` [m].
    fn lattice_group<S: Space>(
        &self,
        gi: usize,
        group: &LatticeParticles,
        mats: &MaterialSet,
        thickness: f64,
        rng: &mut rand_chacha::ChaCha8Rng,
        out: &mut ParticleSet<S>,
    ) -> Result<(), SceneError> {
        let k = |s: &str| format!("particles[{gi}].{s}");
        let LatticeParticles {
            material,
            radius,
            origin,
            count,
            spacing,
            velocity,
            jitter,
        } = group;
        let mat = self.material_id(mats, &k("material"), material)?;
        let r = self.positive(&k("radius"), *radius, "m")?;
        let o = self.vector::<S>(&k("origin"), origin)?;
        let v = self.opt_vector::<S>(&k("velocity"), velocity)?;
        if count.len() != S::DIM {
            return Err(self.err(
                k("count"),
                format!("expected {} counts (got {})", S::DIM, count.len()),
            ));
        }
        let a = match spacing {
            Some(s) => self.positive(&k("spacing"), *s, "m")?,
            None => 2.0 * r,
        };
        let jit = match jitter {
            Some(j) => self.range(&k("jitter"), *j, 0.0, 0.5 * a, "[0, spacing/2] m")?,
            None => 0.0,
        };
        let nz = if S::DIM == 3 { count[2] } else { 1 };
        // in u128: three counts of up to 2³²−1 cannot overflow it
        let total = count[0] as u128 * count[1] as u128 * nz as u128;
        if total > MAX_GROUP_PARTICLES as u128 {
            return Err(self.err(
                k("count"),
                format!(
                    "{total} particles in one lattice exceed the limit of {MAX_GROUP_PARTICLES}"
                ),
            ));
        }
        for iz in 0..nz {
            for iy in 0..count[1] {
                for ix in 0..count[0] {
                    let idx = [ix, iy, iz];
                    let mut p = o;
                    for (d, &q) in idx.iter().enumerate().take(S::DIM) {
                        let j = if jit > 0.0 {
                            rng.random_range(-jit..=jit)
                        } else {
                            0.0
                        };
                        *S::get_mut(&mut p, d) += q as f64 * a + j;
                    }
                    self.push_particle(
                        &k("lattice"),
                        mats,
                        mat,
                        thickness,
                        p,
                        r,
                        v,
                        S::A::zero(),
                        None,
                        out,
                    )?;
                }
            }
        }
        Ok(())
    }

    /// `[[particles]]` of `type = "random"`: `count` non-overlapping particles drawn in the region
    /// `min`..`max` [m], refused beyond a dense packing.
    fn random_group<S: Space>(
        &self,
        gi: usize,
        group: &RandomParticles,
        mats: &MaterialSet,
        thickness: f64,
        rng: &mut rand_chacha::ChaCha8Rng,
        out: &mut ParticleSet<S>,
    ) -> Result<(), SceneError> {
        let k = |s: &str| format!("particles[{gi}].{s}");
        let RandomParticles {
            material,
            count,
            radius,
            radius_range,
            distribution,
            min,
            max,
            region,
            velocity,
        } = group;
        let mat = self.material_id(mats, &k("material"), material)?;
        let dist = self.sizes::<S>(&k(""), *radius, *radius_range, distribution)?;
        let (r0, _) = dist.bounds();
        let placed_in = self.region_of::<S>(&k(""), min, max, region)?;
        let (lo, hi) = (placed_in.lo, placed_in.hi);
        let v = self.opt_vector::<S>(&k("velocity"), velocity)?;
        if *count as u64 > MAX_GROUP_PARTICLES {
            return Err(self.err(
                k("count"),
                format!("{count} particles in one group exceed the limit of {MAX_GROUP_PARTICLES}"),
            ));
        }
        // more than a dense packing holds cannot be placed: refuse before trying
        let volume = placed_in.region.measure(S::DIM);
        let (unit, fill) = if S::DIM == 3 {
            (4.0 / 3.0 * std::f64::consts::PI * r0.powi(3), 0.74)
        } else {
            (std::f64::consts::PI * r0 * r0, 0.907)
        };
        if *count as f64 > fill * volume / unit {
            return Err(self.err(
                k("count"),
                format!(
                    "{count} particles of radius ≥ {r0} m cannot fit in the region (a dense packing holds at most {:.0})",
                    fill * volume / unit
                ),
            ));
        }
        let placed = if placed_in.is_box {
            crate::features::random_packing::<S>(lo, hi, *count as usize, &dist, rng)
        } else {
            let n = *count as usize;
            crate::features::random_packing_in::<S>(&placed_in.region, (lo, hi), n, &dist, rng)
        };
        let placed = placed
            .map_err(|placed| {
                self.err(
                    k("count"),
                    format!(
                        "only {placed} of {count} non-overlapping particles fit in the region after many attempts; enlarge the region or lower the count"
                    ),
                )
            })?;
        for (p, r) in placed {
            self.push_particle(
                &k("random"),
                mats,
                mat,
                thickness,
                p,
                r,
                v,
                S::A::zero(),
                None,
                out,
            )?;
        }
        Ok(())
    }
}

//! `[[particles]]` and `[[clumps]]` placed in the scene, and the check that they start inside
//! the walls.

use super::{Scene, SceneError};
use crate::data::{ClumpBody, MaterialSet, ParticleSet};
use crate::math::Space;
use crate::walls::WallSet;
use rand::SeedableRng;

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
    ) -> Result<(ParticleSet<S>, Vec<ClumpBody>, Vec<usize>), SceneError> {
        let f = &self.file;
        let sim = &f.simulation;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(sim.seed);
        let mut particles = ParticleSet::<S>::default();
        let mut group_end = Vec::with_capacity(f.particles.len());
        for (gi, group) in f.particles.iter().enumerate() {
            self.add_group(gi, group, &mats, thickness, &mut rng, &mut particles)?;
            group_end.push(particles.len());
        }
        let clumps = self.build_clumps::<S>(&mats, &mut particles)?;
        if !clumps.is_empty() {
            group_end.push(particles.len());
        }
        Ok((particles, clumps, group_end))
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
}

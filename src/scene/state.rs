//! `[[particles]] kind = "state"`: the particles of another run's checkpoint (see
//! [`crate::pipeline::World::adopt_state`]).
//!
//! ```toml
//! [[particles]]
//! kind = "state"
//! file = "out/silo_fill/final.ckpt"   # relative to this scene file
//! clock = "reset"                     # "reset" (default): t = 0; "keep": the state's time
//! ```
//!
//! The particles, clumps, their liquid and the contact history come from the checkpoint; walls,
//! bodies, inserts, deletes, measurement planes, stop conditions and outputs from this scene.
//! Materials are matched by name: every material the state's particles use must be defined
//! here (its index may differ). Masses and radii stay the state's. The group must be the
//! scene's only `[[particles]]` group, and the scene has no `[[clumps]]` of its own (the
//! state's clumps come along). `demeter run SCENE --from CKPT` does the same for any scene.

use super::{ParticleSection, Scene, SceneError};
use crate::data::MaterialSet;
use crate::math::Space;
use crate::pipeline::{CheckpointState, WorldState, read_checkpoint_state_file};
use serde::Deserialize;
use std::path::Path;

/// `kind = "state"`: the particles of a checkpoint of any run.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateParticles {
    /// checkpoint file, relative to the scene file
    pub file: String,
    /// "reset" (default: the run starts at t = 0) or "keep" (it continues the state's clock)
    pub clock: Option<String>,
}

/// A state to start from and whether to keep its clock.
pub(super) type StateStart<S> = Option<(WorldState<S>, bool, usize)>;

/// The state as a world state of space `S`, if it has that dimension.
fn of_space<S: Space>(c: CheckpointState) -> Result<WorldState<S>, usize> {
    let (boxed, dim): (Box<dyn std::any::Any>, usize) = match c {
        CheckpointState::Planar(s) => (s, 2),
        CheckpointState::Spatial(s) => (s, 3),
    };
    boxed
        .downcast::<WorldState<S>>()
        .map(|b| *b)
        .map_err(|_| dim)
}

impl Scene {
    /// This scene with its particles (and clumps) replaced by the state of the checkpoint
    /// `ckpt` (`demeter run SCENE --from CKPT`).
    pub fn with_state(mut self, ckpt: &Path) -> Scene {
        let file = std::path::absolute(ckpt).unwrap_or_else(|_| ckpt.to_path_buf());
        self.file.particles = vec![ParticleSection::State(StateParticles {
            file: file.display().to_string(),
            clock: None,
        })];
        self.file.clumps.clear();
        // the file as written gets the state too (a state cannot be coarse-grained, so
        // `coarsened` then refuses with the key)
        self.raw.particles = self.file.particles.clone();
        self.raw.clumps.clear();
        self
    }

    /// The state of the scene's `kind = "state"` group, read and checked, its material indices
    /// those of `mats`; `None` without such a group. Also returns whether to keep its clock and
    /// the group's index.
    pub(super) fn state_start<S: Space>(
        &self,
        mats: &MaterialSet,
    ) -> Result<StateStart<S>, SceneError> {
        let f = &self.file;
        let Some((gi, g)) = f.particles.iter().enumerate().find_map(|(i, g)| match g {
            ParticleSection::State(s) => Some((i, s)),
            _ => None,
        }) else {
            return Ok(None);
        };
        let k = |x: &str| format!("particles[{gi}].{x}");
        if f.particles.len() > 1 || !f.clumps.is_empty() {
            return Err(self.err(
                k("kind"),
                "a \"state\" group must be the only [[particles]] group, in a scene without [[clumps]] (the state brings its own)",
            ));
        }
        let keep = match g.clock.as_deref().unwrap_or("reset") {
            "reset" => false,
            "keep" => true,
            other => {
                return Err(self.err(
                    k("clock"),
                    format!("expected \"reset\" or \"keep\" (got \"{other}\")"),
                ));
            }
        };
        let path = self.relative(&g.file);
        let file_err = |why: String| self.err(k("file"), format!("{}: {why}", path.display()));
        let c = read_checkpoint_state_file(&path).map_err(|e| file_err(e.to_string()))?;
        let mut st = of_space::<S>(c).map_err(|dim| {
            file_err(format!(
                "the checkpoint holds a {dim}-D state; this scene is {}-D",
                S::DIM
            ))
        })?;
        let names = std::mem::take(&mut st.material_names);
        if names.is_empty() {
            return Err(file_err("the checkpoint names no materials".into()));
        }
        st.validate(names.len()).map_err(file_err)?;
        // the state's material indices → this scene's, by name (only those in use must exist)
        let mut map: Vec<Option<u16>> = vec![None; names.len()];
        for m in st.particles.material.iter_mut() {
            let slot = &mut map[*m as usize];
            let new = match *slot {
                Some(x) => x,
                None => {
                    let name = &names[*m as usize];
                    let x = mats.find(name).ok_or_else(|| {
                        let defined: Vec<_> = mats.iter().map(|m| m.name.as_str()).collect();
                        file_err(format!(
                            "the state's material \"{name}\" is not defined in this scene (defined: {})",
                            defined.join(", ")
                        ))
                    })?;
                    *slot = Some(x.0);
                    x.0
                }
            };
            *m = new;
        }
        Ok(Some((st, keep, gi)))
    }
}

//! Starting a world from the state of another run (`[[particles]] kind = "state"`, `demeter run
//! SCENE --from CKPT`): the particles, clumps, liquid and contact history come from the state;
//! walls, bodies, pouring sources, measurement planes and outputs stay the new scene's.
//!
//! The state's contact history against walls is matched to the new walls by wall name: a wall
//! of the same name with the same number and kinds of primitives takes it over, primitive by
//! primitive; history against any other wall is dropped (and counted: [`Handover`]). When the
//! walls are the same (same names, primitives and poses) and so are the skin and the
//! interaction range, the neighbour list is taken over as it is, and the run continues bit for
//! bit as the run that wrote the state would have; otherwise the list is rebuilt before the
//! first step (the pairs' history is carried over by pair identity, as at every rebuild).

use crate::contact::ContactHistory;
use crate::math::Space;
use crate::pipeline::{EnergyLedger, World, WorldState};

/// What [`World::adopt_state`] took over and what it dropped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Handover {
    /// particles taken over
    pub particles: usize,
    /// particle–particle contacts with history taken over
    pub pair_contacts: usize,
    /// particle–wall contacts with history taken over (their wall exists in the new scene)
    pub wall_contacts: usize,
    /// particle–wall contacts with history dropped: their wall does not exist in the new scene
    pub dropped_wall_contacts: usize,
    /// true when the neighbour list was taken over as it is (same walls, skin and range)
    pub list_kept: bool,
}

/// Why a state cannot start this world.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum HandoverError {
    /// the state keeps other contact history than this world's contact law
    #[error(
        "the state's contact history (shear, rolling, bond, normal columns {found:?}) does not match this scene's contact law ({want:?}); use the same tangential, rolling and adhesion parts"
    )]
    HistoryLayout {
        /// the state's layout
        found: String,
        /// this world's layout
        want: String,
    },
}

/// True when the history entry `k` holds anything (a contact in progress).
fn holds<S: Space>(h: &ContactHistory<S>, k: usize) -> bool {
    use crate::math::Linear;
    h.shear.get(k).is_some_and(|x| *x != S::V::zero())
        || h.rolling.get(k).is_some_and(|x| *x != S::A::zero())
        || h.bond
            .get(k)
            .is_some_and(|b| b.liquid != 0.0 || b.max_overlap != 0.0)
        || h.normal.get(k).is_some_and(|x| *x != 0.0)
}

impl<S: Space> World<S> {
    /// Replaces the particles, clumps and contact history of this freshly built world with
    /// those of `old` (checked with [`WorldState::validate`], its material indices already
    /// those of this world), keeping this world's
    /// walls, machine and flow features. With `keep_clock` the state's time and step are kept,
    /// otherwise the clock starts at 0. The flow ledger starts afresh (the state's particles
    /// count as the initial ones), and so does the guard's energy ledger.
    pub fn adopt_state(
        &mut self,
        mut old: WorldState<S>,
        keep_clock: bool,
    ) -> Result<Handover, HandoverError> {
        let want = self.contact.history_layout();
        let found = old.neighbors.history.layout();
        if old.neighbors.valid && found != want {
            return Err(HandoverError::HistoryLayout {
                found: format!("{found:?}"),
                want: format!("{want:?}"),
            });
        }
        let mut report = Handover {
            particles: old.particles.len(),
            ..Handover::default()
        };
        // wall primitives: old index → new index, by wall name and place within the wall
        let (ow, nw) = (&old.walls, &self.state.walls);
        let first = |set: &crate::walls::WallSet, w: u16| {
            let start = set.prims.iter().position(|p| p.wall == w);
            let count = set.prims.iter().filter(|p| p.wall == w).count();
            (start.unwrap_or(0), count)
        };
        let map: Vec<Option<u32>> = (ow.prims.iter().enumerate())
            .map(|(k, pe)| {
                let name = &ow.walls.get(pe.wall as usize)?.name;
                let w_new = nw.walls.iter().position(|w| &w.name == name)?;
                let (s_old, n_old) = first(ow, pe.wall);
                let (s_new, n_new) = first(nw, w_new as u16);
                if n_old != n_new {
                    return None;
                }
                let j = s_new + (k - s_old);
                let same_kind =
                    std::mem::discriminant(&nw.prims[j].prim) == std::mem::discriminant(&pe.prim);
                same_kind.then_some(j as u32)
            })
            .collect();
        let same_walls = ow.walls.len() == nw.walls.len()
            && ow.prims == nw.prims
            && map.iter().enumerate().all(|(k, m)| *m == Some(k as u32))
            && ow.walls.iter().zip(&nw.walls).all(|(a, b)| {
                a.name == b.name
                    && a.pose.displacement == b.pose.displacement
                    && a.pose.rotation == b.pose.rotation
            });
        let mut list = std::mem::replace(
            &mut old.neighbors,
            crate::collision::NeighborList::new(self.state.neighbors.skin),
        );
        if list.valid {
            report.pair_contacts = (0..list.partner.len())
                .filter(|&k| holds(&list.history, k))
                .count();
            let mut moved: Vec<((u32, u32), usize)> = Vec::with_capacity(list.wall_pairs.len());
            for (k, &(i, pi)) in list.wall_pairs.iter().enumerate() {
                let touching = holds(&list.wall_history, k);
                match map.get(pi as usize).copied().flatten() {
                    Some(pn) => {
                        moved.push(((i, pn), k));
                        report.wall_contacts += usize::from(touching);
                    }
                    None => report.dropped_wall_contacts += usize::from(touching),
                }
            }
            moved.sort_unstable();
            let keep: Vec<usize> = moved.iter().map(|m| m.1).collect();
            list.wall_pairs = moved.into_iter().map(|m| m.0).collect();
            list.wall_history = list.wall_history.select(&keep);
        }
        let (skin, reach) = (self.state.neighbors.skin, self.state.neighbors.reach);
        report.list_kept = list.valid && same_walls && list.skin == skin && list.reach == reach;
        if !report.list_kept {
            // new walls, or another skin or range: find the candidates again before the first
            // force evaluation (the history is carried over by pair identity)
            list.skin = skin;
            list.reach = reach;
            list.travelled = f64::INFINITY;
        }
        list.set_history_layout(want);
        // the particles: the state's columns, with the liquid of a scene that turned it on
        // where the state had none, and measurement-plane sides set afresh
        let mut particles = old.particles;
        if !particles.liquid.is_on() {
            particles.liquid = self.state.particles.liquid.clone();
        }
        particles.side = crate::data::OptionalColumn::off();
        let st = &mut self.state;
        st.particles = particles;
        st.neighbors = list;
        st.clumps = old.clumps;
        st.clump_loads = old.clump_loads;
        st.last_contacts = old.last_contacts;
        st.initialised = old.initialised;
        st.flow = Default::default();
        st.bruise = Default::default();
        if keep_clock {
            st.time = old.time;
            st.step = old.step;
        } else {
            st.time = 0.0;
            st.step = 0;
        }
        self.pipeline.min_radius = None;
        if self.state.initialised {
            // the first force evaluation is the state's: only the new scene's ledgers start
            self.start_flow();
            self.state.ledger = EnergyLedger {
                start_free: self.kinetic_energy() + self.elastic_energy(),
                ..EnergyLedger::default()
            };
        }
        self.snapshot.keep(&self.state);
        Ok(report)
    }
}

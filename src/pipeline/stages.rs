//! The stages of one time step, written once.
//!
//! [`Stage`] lists the stages in the order [`World::step`](crate::pipeline::World::step) runs
//! them; [`Stage::ALL`], [`Stage::COUNT`] and [`Stage::name`] are generated from that one list,
//! and [`StageTimers`] keeps the wall-clock time of each stage keyed by the stage.

/// Declares [`Stage`] from one ordered list of `variant => "display name"` entries, so the
/// order, the count and the names cannot disagree.
macro_rules! stages {
    ($( $(#[doc = $doc:literal])* $variant:ident => $label:literal, )+) => {
        /// The stages of one time step, in execution order.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum Stage {
            $( $(#[doc = $doc])* $variant, )+
        }

        impl Stage {
            /// All stages in execution order.
            pub const ALL: [Stage; Stage::COUNT] = [$(Stage::$variant),+];
            /// Number of stages.
            pub const COUNT: usize = [$(stringify!($variant)),+].len();

            /// Display name.
            pub fn name(self) -> &'static str {
                match self {
                    $(Stage::$variant => $label,)+
                }
            }

            /// Position of the stage in [`Stage::ALL`].
            pub fn index(self) -> usize {
                self as usize
            }
        }
    };
}

stages! {
    /// 1. coupling to the rigid-body machine (only when the scene has bodies): body poses and
    ///    twists into their walls at a coupling window's start; the mean particle wrench into
    ///    rapier and rapier's step at the window's end (the end is timed here too)
    Coupling => "coupling + rapier",
    /// 2. walls move to their prescribed pose at the step's end
    WallKinematics => "wall kinematics",
    /// 3. the integrator's kick/drift before the force evaluation, fused with the velocity
    ///    prediction and the reset of the accumulators to gravity
    KickDrift => "kick + drift",
    /// 4. neighbour check; rebuild (sort, wrap, carry history) when the skin is used up
    NeighborCheck => "neighbour check/rebuild",
    /// 5. contact detection and contact forces, reaction onto walls
    ContactForces => "contact forces",
    /// 6. velocity-dependent body forces: global and local damping
    BodyForces => "body forces",
    /// 7. the integrator's kick after the force evaluation
    FinalKick => "final kick",
    /// 8. material flow: measurement planes, deletion, insertion (only when the scene has them)
    Flow => "flow (insert, delete, measure)",
    /// 9. stability guard: non-finite state, overlaps, displacement per step
    Guard => "guard",
}

/// Accumulated wall-clock time per stage [s].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimers {
    seconds: [f64; Stage::COUNT],
}

impl StageTimers {
    /// Accumulated time of `stage` [s].
    pub fn get(&self, stage: Stage) -> f64 {
        self.seconds[stage.index()]
    }

    /// Adds `seconds` [s] to `stage`.
    pub fn add(&mut self, stage: Stage, seconds: f64) {
        self.seconds[stage.index()] += seconds;
    }

    /// Every stage with its accumulated time [s], in execution order.
    pub fn iter(&self) -> impl Iterator<Item = (Stage, f64)> + '_ {
        Stage::ALL.iter().map(|&s| (s, self.get(s)))
    }
}

/// The running timer of [`World::step`](crate::pipeline::World::step): each
/// [`StageLap::lap`] books the time since the previous lap to a stage.
#[derive(Clone, Copy, Debug)]
pub struct StageLap {
    t0: std::time::Instant,
}

impl StageLap {
    /// Starts the timer now.
    pub fn start() -> Self {
        Self {
            t0: std::time::Instant::now(),
        }
    }

    /// Books the wall-clock time since the previous lap (or the start) to `stage` [s].
    pub fn lap(&mut self, timers: &mut StageTimers, stage: Stage) {
        let t1 = std::time::Instant::now();
        timers.add(stage, (t1 - self.t0).as_secs_f64());
        self.t0 = t1;
    }
}

//! Optional features plugged into the step through one small hooks trait.
//!
//! [`World::step`] runs the core of a DEM step (wall motion, kick/drift, neighbour check,
//! contact forces, body forces, final kick) and, at fixed points of it, calls the hooks of
//! [`StepHooks`]. Every method has a no-op default, and `()` implements the trait doing
//! nothing. The optional features are small unit types, each implementing only the hooks it
//! needs:
//!
//! | feature | hooks |
//! |---|---|
//! | [`CouplingHook`]: the rapier machine | [`begin_step`](StepHooks::begin_step) (a window's start), [`end_step`](StepHooks::end_step) (its end) |
//! | [`ClumpHook`]: rigid multi-sphere bodies | [`initialise`](StepHooks::initialise), [`after_drift`](StepHooks::after_drift), [`after_kick`](StepHooks::after_kick) |
//! | [`BruiseHook`]: fruit impacts | [`after_forces`](StepHooks::after_forces) |
//! | [`FlowHook`]: planes, deletion, pouring | [`initialise`](StepHooks::initialise), [`after_step`](StepHooks::after_step) |
//! | [`GuardHook`]: the stability guard | [`check`](StepHooks::check) |
//!
//! The features keep their state where it was (in [`WorldState`](crate::pipeline::WorldState),
//! so checkpoints store it unchanged, and their configuration in the [`World`]); a hook is a
//! stateless handle, so it can take the whole world mutably without a borrow conflict.
//! [`World::features`] reads from the world which features the scene has and returns them as
//! [`Features`], a struct of `Option`s: a scene without a feature has `None` there and runs
//! none of its code. `Option<H>` implements the trait by forwarding to `H` when present, and
//! [`Features`] forwards each hook to its fields in a fixed order (coupling, clumps, bruising,
//! flow, guard), which is the order the step has always run them in, so results stay
//! bit-identical.

use crate::math::Space;
use crate::pipeline::{Integrator, Stage, StageLap, StepError, World};

/// Hook points of [`World::step`], in the order the step reaches them; all default to no-ops.
///
/// `lap` closes the running stage timer (see [`StageLap`]) for a hook that times itself as a
/// [`Stage`].
pub trait StepHooks<S: Space> {
    /// At the very start of the step, before the first force evaluation is set up.
    fn begin_step(&self, _w: &mut World<S>, _lap: &mut StageLap) {}
    /// In the first force evaluation ([`World::initialise`]), after the integrator's set-up
    /// and before the energy ledger is opened.
    fn initialise(&self, _w: &mut World<S>) {}
    /// After the integrator's kick/drift with time step `dt` [s]; may raise `max_dx2`, the
    /// largest squared displacement of the step [m²].
    fn after_drift(&self, _w: &mut World<S>, _dt: f64, _max_dx2: &mut f64) {}
    /// After the contact forces (`predicted`: they used the predicted velocities).
    fn after_forces(&self, _w: &mut World<S>, _predicted: bool) {}
    /// After the integrator's final kick with time step `dt` [s], before the walls' impulses.
    fn after_kick(&self, _w: &mut World<S>, _dt: f64) {}
    /// After the clock advanced to the step's end.
    fn end_step(&self, _w: &mut World<S>, _lap: &mut StageLap) {}
    /// After the step's dynamics are complete.
    fn after_step(&self, _w: &mut World<S>, _lap: &mut StageLap) {}
    /// Last: the check of the step (`max_dx2`: its largest squared displacement [m²]); an
    /// error stops the run.
    fn check(&self, _w: &mut World<S>, _max_dx2: f64) -> Result<(), StepError> {
        Ok(())
    }
}

/// No feature: every hook does nothing.
impl<S: Space> StepHooks<S> for () {}

/// A feature the scene may lack: its hooks run only when present.
impl<S: Space, H: StepHooks<S>> StepHooks<S> for Option<H> {
    fn begin_step(&self, w: &mut World<S>, lap: &mut StageLap) {
        if let Some(h) = self {
            h.begin_step(w, lap);
        }
    }
    fn initialise(&self, w: &mut World<S>) {
        if let Some(h) = self {
            h.initialise(w);
        }
    }
    fn after_drift(&self, w: &mut World<S>, dt: f64, max_dx2: &mut f64) {
        if let Some(h) = self {
            h.after_drift(w, dt, max_dx2);
        }
    }
    fn after_forces(&self, w: &mut World<S>, predicted: bool) {
        if let Some(h) = self {
            h.after_forces(w, predicted);
        }
    }
    fn after_kick(&self, w: &mut World<S>, dt: f64) {
        if let Some(h) = self {
            h.after_kick(w, dt);
        }
    }
    fn end_step(&self, w: &mut World<S>, lap: &mut StageLap) {
        if let Some(h) = self {
            h.end_step(w, lap);
        }
    }
    fn after_step(&self, w: &mut World<S>, lap: &mut StageLap) {
        if let Some(h) = self {
            h.after_step(w, lap);
        }
    }
    fn check(&self, w: &mut World<S>, max_dx2: f64) -> Result<(), StepError> {
        match self {
            Some(h) => h.check(w, max_dx2),
            None => Ok(()),
        }
    }
}

/// Coupling to the rigid-body machine (scenes with bodies, 3-D): body poses and twists into
/// their walls at a coupling window's start; the mean particle wrench into rapier and rapier's
/// step at its end.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CouplingHook;

impl<S: Space> StepHooks<S> for CouplingHook {
    fn begin_step(&self, w: &mut World<S>, lap: &mut StageLap) {
        let dt = w.config.dt;
        if let Some(m) = &mut w.state.machine
            && w.state.step % m.substeps == 0
        {
            // a coupling window begins: body poses and twists into their walls
            // (the neighbour check sees the jump in the walls' poses)
            m.begin_window(&mut w.state.walls, w.state.time, dt);
            lap.lap(&mut w.pipeline.stage_seconds, Stage::Coupling);
        }
    }
    fn end_step(&self, w: &mut World<S>, lap: &mut StageLap) {
        let dt = w.config.dt;
        if let Some(m) = &mut w.state.machine
            && w.state.step % m.substeps == 0
        {
            // the window ends: mean particle wrench into rapier, rapier steps
            lap.lap(&mut w.pipeline.stage_seconds, Stage::FinalKick);
            m.end_window(&mut w.state.walls, dt);
            if let Some(r) = &w.ranks {
                // every rank stepped rapier with the same wrench; rank 0's dynamic bodies are
                // what all of them go on with (13 floats a body), so the poses agree even if
                // some rank's rapier went another way
                let mine = m.dynamic_states();
                let all = r.comm.all_gather(&mine);
                m.set_dynamic_states(&all[..mine.len().min(all.len())]);
            }
            lap.lap(&mut w.pipeline.stage_seconds, Stage::Coupling);
        }
    }
}

/// Rigid multi-sphere bodies (clumps): their share of the integrator, after which the member
/// particles follow.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ClumpHook;

impl<S: Space> StepHooks<S> for ClumpHook {
    fn initialise(&self, w: &mut World<S>) {
        w.clump_loads();
        if w.config.integrator == Integrator::CentralDifference {
            // leapfrog: from the velocity at t = 0 to the one at the half step, as the
            // integrator does for free particles
            let dt = w.config.dt;
            for (cl, [f, t]) in w.state.clumps.iter_mut().zip(&w.state.clump_loads) {
                cl.kick(*f, *t, 0.5 * dt);
            }
        }
        w.write_members(false);
    }
    fn after_drift(&self, w: &mut World<S>, dt: f64, max_dx2: &mut f64) {
        let d = w.clumps_pre_force(dt);
        *max_dx2 = max_dx2.max(d * d);
    }
    fn after_kick(&self, w: &mut World<S>, dt: f64) {
        w.clumps_post_force(dt);
    }
}

/// Impacts and bruising of fruit (scenes with `[bruising]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BruiseHook;

impl<S: Space> StepHooks<S> for BruiseHook {
    fn after_forces(&self, w: &mut World<S>, predicted: bool) {
        let t = (w.state.step + 1) as f64 * w.config.dt;
        w.observe_impacts(predicted, t);
    }
}

/// Material flow: measurement planes, deletion regions, pouring sources.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FlowHook;

impl<S: Space> StepHooks<S> for FlowHook {
    fn initialise(&self, w: &mut World<S>) {
        w.start_flow();
    }
    fn after_step(&self, w: &mut World<S>, lap: &mut StageLap) {
        w.flow_stage();
        lap.lap(&mut w.pipeline.stage_seconds, Stage::Flow);
    }
}

/// The stability guard: overlaps, displacement per step, energy, snapshots of the last good
/// state (see [`crate::pipeline::GuardConfig`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GuardHook;

impl<S: Space> StepHooks<S> for GuardHook {
    fn check(&self, w: &mut World<S>, max_dx2: f64) -> Result<(), StepError> {
        w.guard_check(max_dx2)
    }
}

/// The features a world has, each `None` when the scene lacks it (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Features {
    /// the rigid-body machine
    pub coupling: Option<CouplingHook>,
    /// clumps
    pub clumps: Option<ClumpHook>,
    /// fruit bruising
    pub bruising: Option<BruiseHook>,
    /// material flow
    pub flow: Option<FlowHook>,
    /// the stability guard
    pub guard: Option<GuardHook>,
}

impl<S: Space> StepHooks<S> for Features {
    fn begin_step(&self, w: &mut World<S>, lap: &mut StageLap) {
        self.coupling.begin_step(w, lap);
        self.clumps.begin_step(w, lap);
        self.bruising.begin_step(w, lap);
        self.flow.begin_step(w, lap);
        self.guard.begin_step(w, lap);
    }
    fn initialise(&self, w: &mut World<S>) {
        self.coupling.initialise(w);
        self.clumps.initialise(w);
        self.bruising.initialise(w);
        self.flow.initialise(w);
        self.guard.initialise(w);
    }
    fn after_drift(&self, w: &mut World<S>, dt: f64, max_dx2: &mut f64) {
        self.coupling.after_drift(w, dt, max_dx2);
        self.clumps.after_drift(w, dt, max_dx2);
        self.bruising.after_drift(w, dt, max_dx2);
        self.flow.after_drift(w, dt, max_dx2);
        self.guard.after_drift(w, dt, max_dx2);
    }
    fn after_forces(&self, w: &mut World<S>, predicted: bool) {
        self.coupling.after_forces(w, predicted);
        self.clumps.after_forces(w, predicted);
        self.bruising.after_forces(w, predicted);
        self.flow.after_forces(w, predicted);
        self.guard.after_forces(w, predicted);
    }
    fn after_kick(&self, w: &mut World<S>, dt: f64) {
        self.coupling.after_kick(w, dt);
        self.clumps.after_kick(w, dt);
        self.bruising.after_kick(w, dt);
        self.flow.after_kick(w, dt);
        self.guard.after_kick(w, dt);
    }
    fn end_step(&self, w: &mut World<S>, lap: &mut StageLap) {
        self.coupling.end_step(w, lap);
        self.clumps.end_step(w, lap);
        self.bruising.end_step(w, lap);
        self.flow.end_step(w, lap);
        self.guard.end_step(w, lap);
    }
    fn after_step(&self, w: &mut World<S>, lap: &mut StageLap) {
        self.coupling.after_step(w, lap);
        self.clumps.after_step(w, lap);
        self.bruising.after_step(w, lap);
        self.flow.after_step(w, lap);
        self.guard.after_step(w, lap);
    }
    fn check(&self, w: &mut World<S>, max_dx2: f64) -> Result<(), StepError> {
        self.coupling.check(w, max_dx2)?;
        self.clumps.check(w, max_dx2)?;
        self.bruising.check(w, max_dx2)?;
        self.flow.check(w, max_dx2)?;
        self.guard.check(w, max_dx2)
    }
}

impl<S: Space> World<S> {
    /// The features this world has, read from its state and configuration: the machine,
    /// clumps, `[bruising]`, a flow section; the guard always.
    pub fn features(&self) -> Features {
        Features {
            coupling: self.state.machine.is_some().then_some(CouplingHook),
            clumps: (!self.state.clumps.is_empty()).then_some(ClumpHook),
            bruising: self.bruising.is_on().then_some(BruiseHook),
            flow: (!self.flow.is_empty()).then_some(FlowHook),
            guard: Some(GuardHook),
        }
    }
}

//! The model behind the C entry points: plain Rust, testable without a C ABI.
//!
//! One [`Instance`] per `Instantiate`: it holds the scene found through the resource
//! location, the parameter values set before initialisation, the FMI state machine and, once
//! initialised, the [`CoupledWorld`]. Value references: 0 is the string parameter `scene` (the
//! scene file, relative to `resources/`); `1 + i` is port `i` of the scene's `[cosim]`
//! interface (see [`demeter::coupling`]).

use demeter::coupling::{Causality, CoSimError, CoupledWorld, Port};
use demeter::scene::Scene;
use std::path::{Component, Path, PathBuf};

/// Value reference of the scene-file parameter.
pub const VR_SCENE: u32 = 0;

/// Default scene file inside `resources/`.
pub const DEFAULT_SCENE_FILE: &str = "scene.toml";

/// The FMI state machine (the states both FMI 2 and FMI 3 co-simulation pass through).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    /// after Instantiate (FMI 2 also after SetupExperiment)
    Instantiated,
    /// between Enter- and ExitInitializationMode
    Initialization,
    /// stepping
    StepMode,
    /// after Terminate
    Terminated,
    /// a step failed: only Terminate, Reset, FreeInstance and getters are allowed
    Error,
}

/// Error of an operation on the model (mapped to Error/Discard by the shells).
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// the call is not allowed in the current state
    #[error("{call} is not allowed in state {state:?}")]
    WrongState {
        /// the call
        call: &'static str,
        /// the state
        state: State,
    },
    /// a value reference that does not exist
    #[error("unknown value reference {0}")]
    UnknownVr(u32),
    /// the scene resource is missing or broken
    #[error("scene resource: {0}")]
    Scene(String),
    /// the value cannot be set
    #[error("{0}")]
    Value(String),
    /// the co-simulation world refused
    #[error(transparent)]
    CoSim(#[from] CoSimError),
    /// the master's time does not match the model's
    #[error("communication point {got} s does not match the model time {want} s")]
    Time {
        /// master's time [s]
        got: f64,
        /// model time [s]
        want: f64,
    },
}

/// Checks a scene-file name given as a parameter: a relative path inside `resources/`
/// without `..` components.
pub fn check_scene_name(name: &str) -> Result<PathBuf, ModelError> {
    let p = Path::new(name);
    if name.is_empty() {
        return Err(ModelError::Value("the scene file name is empty".into()));
    }
    for c in p.components() {
        match c {
            Component::Normal(_) | Component::CurDir => {}
            _ => {
                return Err(ModelError::Value(format!(
                    "scene file \"{name}\" must be a relative path inside resources/ without '..'"
                )));
            }
        }
    }
    Ok(p.to_path_buf())
}

/// One FMU instance.
#[derive(Debug)]
pub struct Instance {
    /// instance name given by the importer
    pub name: String,
    /// the resources folder of the unpacked FMU
    pub resources: PathBuf,
    /// scene file name inside `resources/`
    pub scene_file: String,
    /// the parsed scene (reloaded when `scene_file` changes)
    scene: Scene,
    /// its ports (value reference = index + 1)
    ports: Vec<Port>,
    /// parameter and input values set so far (by port index)
    values: Vec<f64>,
    /// set by the master before initialisation
    set_before_init: Vec<bool>,
    /// the running world (after ExitInitializationMode)
    world: Option<CoupledWorld>,
    /// state machine
    pub state: State,
    /// model time [s]
    pub time: f64,
    /// start time given by the importer [s]
    pub start_time: f64,
}

impl Instance {
    /// Loads the default scene from `resources`.
    pub fn new(name: &str, resources: &Path) -> Result<Self, ModelError> {
        let scene_file = DEFAULT_SCENE_FILE.to_string();
        let (scene, ports) = load(resources, &scene_file)?;
        Ok(Self {
            name: name.to_string(),
            resources: resources.to_path_buf(),
            values: ports.iter().map(|p| p.start).collect(),
            set_before_init: vec![false; ports.len()],
            ports,
            scene,
            scene_file,
            world: None,
            state: State::Instantiated,
            time: 0.0,
            start_time: 0.0,
        })
    }

    /// The ports (value reference `1 + index`).
    pub fn ports(&self) -> &[Port] {
        &self.ports
    }

    fn port(&self, vr: u32) -> Result<usize, ModelError> {
        let i = (vr as usize)
            .checked_sub(1)
            .ok_or(ModelError::UnknownVr(vr))?;
        if i < self.ports.len() {
            Ok(i)
        } else {
            Err(ModelError::UnknownVr(vr))
        }
    }

    fn need(&self, call: &'static str, ok: &[State]) -> Result<(), ModelError> {
        if ok.contains(&self.state) {
            Ok(())
        } else {
            Err(ModelError::WrongState {
                call,
                state: self.state,
            })
        }
    }

    /// SetupExperiment (FMI 2) / the start time of EnterInitializationMode (FMI 3).
    pub fn setup(&mut self, start: f64) -> Result<(), ModelError> {
        self.need("SetupExperiment", &[State::Instantiated])?;
        if !start.is_finite() {
            return Err(ModelError::Value(format!(
                "start time {start} is not finite"
            )));
        }
        self.start_time = start;
        self.time = start;
        Ok(())
    }

    /// EnterInitializationMode.
    pub fn enter_initialization(&mut self) -> Result<(), ModelError> {
        self.need("EnterInitializationMode", &[State::Instantiated])?;
        self.state = State::Initialization;
        Ok(())
    }

    /// ExitInitializationMode: builds the world with the parameters set.
    pub fn exit_initialization(&mut self) -> Result<(), ModelError> {
        self.need("ExitInitializationMode", &[State::Initialization])?;
        let params: Vec<(String, f64)> = self
            .ports
            .iter()
            .zip(&self.values)
            .zip(&self.set_before_init)
            .filter(|((p, _), set)| p.causality == Causality::Parameter && **set)
            .map(|((p, v), _)| (p.name.clone(), *v))
            .collect();
        let mut world = CoupledWorld::new(&self.scene, &params)?;
        // inputs set during initialisation
        for (i, p) in self.ports.iter().enumerate() {
            if p.causality == Causality::Input && self.set_before_init[i] {
                world.set(i, self.values[i])?;
            }
        }
        self.world = Some(world);
        self.state = State::StepMode;
        Ok(())
    }

    /// Sets real-valued variables.
    pub fn set_real(&mut self, vr: u32, v: f64) -> Result<(), ModelError> {
        self.need(
            "SetReal",
            &[State::Instantiated, State::Initialization, State::StepMode],
        )?;
        let i = self.port(vr)?;
        let p = &self.ports[i];
        if !v.is_finite() {
            return Err(ModelError::Value(format!(
                "{}: value {v} is not finite",
                p.name
            )));
        }
        match (p.causality, self.state) {
            (Causality::Output, _) => Err(ModelError::Value(format!(
                "{} is an output and cannot be set",
                p.name
            ))),
            (Causality::Parameter, State::StepMode) => Err(ModelError::Value(format!(
                "{} is a fixed parameter: set it before ExitInitializationMode",
                p.name
            ))),
            (Causality::Input, State::StepMode) => {
                self.values[i] = v;
                match &mut self.world {
                    Some(w) => Ok(w.set(i, v)?),
                    None => Ok(()),
                }
            }
            _ => {
                self.values[i] = v;
                self.set_before_init[i] = true;
                Ok(())
            }
        }
    }

    /// Reads a real-valued variable.
    pub fn get_real(&self, vr: u32) -> Result<f64, ModelError> {
        let i = self.port(vr)?;
        match &self.world {
            Some(w) => Ok(w.get(i)?),
            None => Ok(self.values[i]),
        }
    }

    /// Sets the scene-file parameter (before initialisation): reloads the scene.
    pub fn set_scene(&mut self, name: &str) -> Result<(), ModelError> {
        self.need("SetString", &[State::Instantiated, State::Initialization])?;
        check_scene_name(name)?;
        let (scene, ports) = load(&self.resources, name)?;
        if ports.len() != self.ports.len()
            || ports.iter().zip(&self.ports).any(|(a, b)| a.name != b.name)
        {
            return Err(ModelError::Value(format!(
                "scene \"{name}\" declares other variables than the modelDescription"
            )));
        }
        self.scene = scene;
        self.scene_file = name.to_string();
        Ok(())
    }

    /// DoStep from `t` by `h` [s].
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), ModelError> {
        self.need("DoStep", &[State::StepMode])?;
        let tol = 1e-9 * h.abs().max(1e-300) + 1e-12 * t.abs();
        if (t - self.time).abs() > tol {
            return Err(ModelError::Time {
                got: t,
                want: self.time,
            });
        }
        let Some(w) = &mut self.world else {
            return Err(ModelError::WrongState {
                call: "DoStep",
                state: self.state,
            });
        };
        match w.advance(h) {
            Ok(()) => {
                self.time = self.start_time + w.sim.time();
                Ok(())
            }
            Err(e @ CoSimError::Unstable(_)) => {
                self.state = State::Error;
                Err(e.into())
            }
            Err(e) => Err(e.into()),
        }
    }

    /// Terminate.
    pub fn terminate(&mut self) -> Result<(), ModelError> {
        self.need(
            "Terminate",
            &[State::StepMode, State::Initialization, State::Error],
        )?;
        self.state = State::Terminated;
        Ok(())
    }

    /// Reset: back to the state after Instantiate with the default scene values.
    pub fn reset(&mut self) -> Result<(), ModelError> {
        let (scene, ports) = load(&self.resources, &self.scene_file)?;
        self.values = ports.iter().map(|p| p.start).collect();
        self.set_before_init = vec![false; ports.len()];
        self.ports = ports;
        self.scene = scene;
        self.world = None;
        self.state = State::Instantiated;
        self.time = 0.0;
        self.start_time = 0.0;
        Ok(())
    }
}

/// Loads a scene and its ports from the resources folder.
pub fn load(resources: &Path, file: &str) -> Result<(Scene, Vec<Port>), ModelError> {
    let rel = check_scene_name(file)?;
    let path = resources.join(rel);
    let scene = Scene::load(&path).map_err(|e| ModelError::Scene(e.to_string()))?;
    let ports = demeter::coupling::ports(&scene).map_err(|e| ModelError::Scene(e.to_string()))?;
    Ok((scene, ports))
}

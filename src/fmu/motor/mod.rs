//! The drive (DC motor + PI speed controller, [`crate::drive`]) as an
//! [`FmuModel`]: parameters and inputs in, the [`DriveSimulation`] advanced
//! per communication step, outputs read from the variable table of
//! [`variables`]. This adapter (with its table and packing) is the only place
//! where drive and FMI meet; the generic layer [`fmi2_layer`] does the rest.
//!
//! Co-Simulation input model: the inputs are held over a communication step
//! (zero-order hold), as [`DriveSimulation::advance`] holds them.
//!
//! Model Exchange (the same binary and table): the continuous states are the
//! 8 of [`crate::drive::system`] in its order, x = [i, ω, x_i, θ, ∫u i,
//! ∫R i², ∫τ_f ω, ∫τ_shaft ω], their derivatives the right-hand side of
//! [`DriveSystem`] at the current time, states and inputs. No events.
//! Nominals (fmi2GetNominalsOfContinuousStates, [`state_nominals`]): i:
//! V_max/R (the current the voltage limit drives at rest); ω: V_max/k_e (the
//! speed whose back-emf is the limit); x_i: V_max/k_i (the integral that
//! alone commands the limit; 1 rad for k_i = 0); θ: 1 rad; the energies:
//! ½ J_m (V_max/k_e)² (the rotor's kinetic energy at that speed).
//!
//! Bad input: parameters and inputs outside the ranges of docs/model.md §8
//! are refused by their setters (fmi2Error naming the variable, its value
//! and the allowed range); a communication step whose internal steps would
//! exceed `solver.max_steps` is refused with a non-terminating fmi2Discard
//! (the drive is unchanged, a shorter step succeeds); an integration that
//! fails otherwise ends in a terminating fmi2Discard with its cause.

use crate::drive::system::{outputs, DriveOutputs, DriveSystem, InputSource, DIM};
use crate::drive::{Coupling, DriveParams, DriveSimulation, Inputs, ParameterError, SavedDrive, Setpoint};
use crate::integrators::{IntegrationError, OdeSystem};
use fmi2_layer::model::{FmuModel, ModelError, StepOutcome};
use fmi2_layer::table::VariableTable;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub mod directional;
pub mod pack;
pub mod variables;

use variables::DEFAULT_MAX_STEPS;

/// Name of the drive parameters (JSON of [`DriveParams`]) inside the FMU's
/// resources folder.
pub const PARAMS_FILE: &str = "drive.json";

/// The setpoint profile as FMU parameters: `setpoint.profile` (0 none,
/// 1 constant, 2 ramp, 3 spinup) and the fields of every profile, so that
/// each can be set on its own; [`SetpointVars::build`] checks the fields
/// of the selected profile together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SetpointVars {
    pub profile: i32,
    pub omega: f64,
    pub t0: f64,
    pub t1: f64,
    pub omega1: f64,
    pub omega_s: f64,
    pub t_ramp: f64,
}

impl SetpointVars {
    /// The variables of a profile; the fields of the other profiles take the
    /// values of the paper's spin-up (Ω_s = 2π rad/s, t* = 25 s) and of a
    /// ramp over [0, 1] s.
    pub fn of(s: &Setpoint) -> SetpointVars {
        let mut v = SetpointVars {
            profile: 0,
            omega: 0.0,
            t0: 0.0,
            t1: 1.0,
            omega1: 0.0,
            omega_s: 2.0 * std::f64::consts::PI,
            t_ramp: 25.0,
        };
        match *s {
            Setpoint::None => {}
            Setpoint::Constant { omega } => (v.profile, v.omega) = (1, omega),
            Setpoint::Ramp { t0, t1, omega1 } => (v.profile, v.t0, v.t1, v.omega1) = (2, t0, t1, omega1),
            Setpoint::Spinup { omega_s, t_ramp } => (v.profile, v.omega_s, v.t_ramp) = (3, omega_s, t_ramp),
        }
        v
    }

    /// The selected profile, validated.
    pub fn build(&self) -> Result<Setpoint, String> {
        let s = match self.profile {
            0 => Setpoint::None,
            1 => Setpoint::Constant { omega: self.omega },
            2 => Setpoint::Ramp { t0: self.t0, t1: self.t1, omega1: self.omega1 },
            3 => Setpoint::Spinup { omega_s: self.omega_s, t_ramp: self.t_ramp },
            p => return Err(format!("setpoint.profile = {p}: must be 0 (none), 1 (constant), 2 (ramp) or 3 (spinup)")),
        };
        s.validate().map_err(|e| format!("setpoint profile {}: {e}", self.profile))?;
        Ok(s)
    }

    fn to_array(self) -> [f64; 7] {
        [self.profile as f64, self.omega, self.t0, self.t1, self.omega1, self.omega_s, self.t_ramp]
    }

    fn from_array(a: &[f64]) -> Result<SetpointVars, String> {
        if !a.iter().all(|x| x.is_finite()) || !(0.0..=3.0).contains(&a[0]) || a[0].fract() != 0.0 {
            return Err("FMU state holds invalid setpoint parameters".into());
        }
        Ok(SetpointVars {
            profile: a[0] as i32,
            omega: a[1],
            t0: a[2],
            t1: a[3],
            omega1: a[4],
            omega_s: a[5],
            t_ramp: a[6],
        })
    }
}

/// Nominals of the 8 states (see the module text).
pub fn state_nominals(p: &DriveParams) -> [f64; DIM] {
    let (m, c) = (&p.motor, &p.controller);
    let i = c.v_max / m.r;
    let w = c.v_max / m.k_e;
    let xi = if c.k_i > 0.0 { c.v_max / c.k_i } else { 1.0 };
    let e = 0.5 * m.j_m * w * w;
    let pos = |x: f64| if x.is_finite() && x > 0.0 { x } else { 1.0 };
    [pos(i), pos(w), pos(xi), 1.0, pos(e), pos(e), pos(e), pos(e)]
}

/// The drive FMU.
pub struct DriveFmu {
    /// Parameters packed in the FMU (what reset returns to), the setpoint
    /// held in `base_sp`.
    base: DriveParams,
    base_sp: SetpointVars,
    /// Parameters set so far; `params.setpoint` is unused (always None),
    /// the profile is `sp`, built with the simulation.
    params: DriveParams,
    sp: SetpointVars,
    table: VariableTable<DriveFmu>,
    /// Whether solver.rtol was set through fmi2SetReal (it then takes
    /// precedence over the tolerance of fmi2SetupExperiment).
    rtol_explicit: bool,
    sim: Option<DriveSimulation>,
    t_start: f64,
    inputs: Inputs,
    max_steps: i32,
    /// Model Exchange: the master's time and states, created from the
    /// simulation on the first Model Exchange call after it was built.
    me: Option<(f64, [f64; DIM])>,
}

/// `name = value refused: the allowed range` for a parameter set through
/// the table.
fn refused(name: &str, value: f64, e: &ParameterError) -> String {
    if name.ends_with(e.name) {
        format!("{name} = {value} refused: must be {}", e.allowed)
    } else {
        format!("{name} = {value} refused: {e}")
    }
}

impl DriveFmu {
    /// A model for a set of drive parameters (the FMU reads them from
    /// resources/).
    pub fn from_params(params: DriveParams) -> Result<DriveFmu, ModelError> {
        params.validate().map_err(|e| e.to_string())?;
        let table = variables::table(&params);
        let sp = SetpointVars::of(&params.setpoint);
        let base = DriveParams { setpoint: Setpoint::None, ..params };
        Ok(DriveFmu {
            base,
            base_sp: sp,
            params: base,
            sp,
            table,
            rtol_explicit: false,
            sim: None,
            t_start: 0.0,
            inputs: Inputs::default(),
            max_steps: DEFAULT_MAX_STEPS,
            me: None,
        })
    }

    /// Parse resources/drive.json text: unknown fields and bad values are
    /// named.
    pub fn params_from_json(text: &str) -> Result<DriveParams, String> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let p: DriveParams = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            format!("{}: {}", if path == "." { "document".into() } else { path }, e.inner())
        })?;
        p.validate().map_err(|e| e.to_string())?;
        Ok(p)
    }

    /// The simulation for the current parameters (built on first use).
    fn ensure_sim(&mut self) -> Result<&mut DriveSimulation, ModelError> {
        if self.sim.is_none() {
            let p = DriveParams { setpoint: self.sp.build()?, ..self.params };
            let mut sim = DriveSimulation::new(p).map_err(|e| e.to_string())?;
            sim.reset(self.t_start, p.initial).map_err(|e| e.to_string())?;
            self.sim = Some(sim);
            self.me = None;
        }
        Ok(self.sim.as_mut().unwrap())
    }

    /// The Model Exchange state, created from the simulation if needed.
    fn ensure_me(&mut self) -> Result<&mut (f64, [f64; DIM]), ModelError> {
        self.ensure_sim()?;
        if self.me.is_none() {
            let sim = self.sim.as_ref().unwrap();
            let mut x = [0.0; DIM];
            x.copy_from_slice(sim.state());
            self.me = Some((sim.t(), x));
        }
        Ok(self.me.as_mut().unwrap())
    }

    /// Outputs at the current time, state and inputs.
    fn out(&mut self) -> Result<DriveOutputs, ModelError> {
        self.ensure_sim()?;
        let sim = self.sim.as_ref().unwrap();
        Ok(match &self.me {
            Some((t, x)) => outputs(sim.params(), *t, x, &self.inputs),
            None => outputs(sim.params(), sim.t(), sim.state(), &self.inputs),
        })
    }

    /// dx/dt at the current time, state and inputs.
    fn derivatives_into(&mut self, dx: &mut [f64]) -> Result<(), ModelError> {
        self.ensure_sim()?;
        let sim = self.sim.as_ref().unwrap();
        let mut sys = DriveSystem { params: sim.params(), inputs: InputSource::Held(self.inputs), evaluations: 0 };
        match &self.me {
            Some((t, x)) => sys.rhs(*t, x, dx),
            None => sys.rhs(sim.t(), sim.state(), dx),
        }
        Ok(())
    }

    /// Component k of dx/dt.
    fn derivative(&mut self, k: usize) -> Result<f64, ModelError> {
        let mut dx = [0.0; DIM];
        self.derivatives_into(&mut dx)?;
        Ok(dx[k])
    }

    /// Component k of the state.
    fn state_value(&mut self, k: usize) -> Result<f64, ModelError> {
        self.ensure_sim()?;
        Ok(match &self.me {
            Some((_, x)) => x[k],
            None => self.sim.as_ref().unwrap().state()[k],
        })
    }

    /// Apply a parameter change if the parameters still validate; the
    /// simulation is rebuilt from them on next use.
    fn change(&mut self, name: &str, value: f64, f: impl FnOnce(&mut DriveParams)) -> Result<(), ModelError> {
        let mut p = self.params;
        f(&mut p);
        p.validate().map_err(|e| refused(name, value, &e))?;
        self.params = p;
        self.sim = None;
        self.me = None;
        Ok(())
    }

    /// A tolerance (tunable): reaches a simulation that exists.
    fn set_tolerance(&mut self, rtol: f64, atol: f64, name: &str, value: f64) -> Result<(), ModelError> {
        let p = DriveParams { rtol, atol, ..self.params };
        p.validate().map_err(|e| refused(name, value, &e))?;
        self.params = p;
        if let Some(sim) = self.sim.as_mut() {
            sim.set_tolerances(rtol, atol).map_err(|e| refused(name, value, &e))?;
        }
        Ok(())
    }

    fn set_rtol(&mut self, v: f64) -> Result<(), ModelError> {
        self.set_tolerance(v, self.params.atol, "solver.rtol", v)?;
        self.rtol_explicit = true;
        Ok(())
    }

    /// One input (`f` sets it on a copy), refused if out of range.
    fn set_input(&mut self, name: &str, value: f64, f: impl FnOnce(&mut Inputs)) -> Result<(), ModelError> {
        let mut i = self.inputs;
        f(&mut i);
        i.validate().map_err(|e| refused(name, value, &e))?;
        self.inputs = i;
        Ok(())
    }

    /// A setpoint field (`f` sets it on a copy); the profile's fields
    /// together are checked when the simulation is built.
    fn set_setpoint(&mut self, f: impl FnOnce(&mut SetpointVars)) -> Result<(), ModelError> {
        f(&mut self.sp);
        self.sim = None;
        self.me = None;
        Ok(())
    }

    fn set_profile(&mut self, v: i32) -> Result<(), ModelError> {
        if !(0..=3).contains(&v) {
            return Err(format!(
                "setpoint.profile = {v} refused: must be 0 (none), 1 (constant), 2 (ramp) or 3 (spinup)"
            )
            .into());
        }
        self.set_setpoint(|s| s.profile = v)
    }

    fn set_t_ramp(&mut self, v: f64) -> Result<(), ModelError> {
        if !(v > 0.0) {
            return Err(format!("setpoint.t_ramp = {v} refused: must be finite and > 0 s").into());
        }
        self.set_setpoint(|s| s.t_ramp = v)
    }

    fn set_coupling(&mut self, v: i32) -> Result<(), ModelError> {
        let c = match v {
            0 => Coupling::Naive,
            1 => Coupling::LoopFree,
            _ => return Err(format!("coupling = {v} refused: must be 0 (naive) or 1 (loop_free)").into()),
        };
        self.change("coupling", v as f64, |p| p.coupling = c)
    }

    fn set_max_steps(&mut self, v: i32) -> Result<(), ModelError> {
        if v < 1 {
            return Err(format!("solver.max_steps = {v} refused: must be >= 1").into());
        }
        self.max_steps = v;
        Ok(())
    }
}

/// The motor's FMU state: serde-derived, postcard-encoded by `state_bytes`
/// into the FMI layer's versioned, checksummed envelope.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotorState {
    /// The drive parameters (JSON) without the setpoint, which is in
    /// `setpoint` (the setpoint variables).
    pub params: String,
    pub setpoint: [f64; 7],
    pub t_start: f64,
    /// `[omega_ref, u_ff, tau_load, J_load, tau_load_state]`.
    pub inputs: [f64; 5],
    pub max_steps: i32,
    pub rtol_explicit: bool,
    /// The simulation, once built.
    pub sim: Option<SavedDrive>,
    /// Model Exchange: the master's time and x (only with a simulation).
    pub me: Option<(f64, [f64; DIM])>,
}

impl FmuModel for DriveFmu {
    const MODEL_IDENTIFIER: &'static str = "DriveMotor";

    fn instantiate(resources: &Path) -> Result<Self, ModelError> {
        let (path, text) = crate::fmu::read_resource(resources, PARAMS_FILE, "the drive parameters")?;
        let p = DriveFmu::params_from_json(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        DriveFmu::from_params(p)
    }

    fn table(&self) -> &VariableTable<Self> {
        &self.table
    }

    fn reset(&mut self) -> Result<(), ModelError> {
        self.params = self.base;
        self.sp = self.base_sp;
        self.rtol_explicit = false;
        self.sim = None;
        self.me = None;
        self.t_start = 0.0;
        self.inputs = Inputs::default();
        self.max_steps = DEFAULT_MAX_STEPS;
        Ok(())
    }

    fn setup_experiment(&mut self, start: f64, _stop: Option<f64>, tolerance: Option<f64>) -> Result<(), ModelError> {
        if !start.is_finite() {
            return Err(format!("start time {start} must be finite").into());
        }
        // A solver.rtol the master set explicitly takes precedence.
        if let (Some(tol), false) = (tolerance, self.rtol_explicit) {
            self.set_tolerance(tol, self.params.atol, "tolerance of fmi2SetupExperiment", tol)?;
        }
        self.t_start = start;
        if let Some(sim) = self.sim.as_mut() {
            let init = sim.params().initial;
            sim.reset(start, init).map_err(|e| e.to_string())?;
        }
        self.me = None;
        Ok(())
    }

    fn enter_initialization(&mut self) -> Result<(), ModelError> {
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<(), ModelError> {
        self.ensure_sim()?;
        Ok(())
    }

    fn time(&self) -> f64 {
        match (&self.sim, &self.me) {
            (Some(_), Some((t, _))) => *t,
            (Some(sim), None) => sim.t(),
            (None, _) => self.t_start,
        }
    }

    fn do_step(&mut self, h: f64) -> Result<StepOutcome, ModelError> {
        let inputs = self.inputs;
        let max_steps = self.max_steps as u64;
        let sim = self.ensure_sim()?;
        sim.set_inputs(inputs)?;
        let t0 = sim.t();
        let t1 = t0 + h;
        let from = format!("fmi2DoStep from t = {t0:e} s with h = {h:e} s");
        if !(t1.is_finite() && t1 > t0) {
            return Err(ModelError::Discard(format!(
                "{from} refused: t + h = {t1:e} s is not a finite time after t (h is beyond the range or resolution of the time)"
            )));
        }
        // Refused at once where the step count is predictable.
        if let Some(hp) = sim.proposed_step() {
            if h / hp > 10.0 * max_steps as f64 {
                return Err(ModelError::Discard(format!(
                    "{from} refused: about {:.1e} internal steps of {hp:.3e} s would be needed, more than 10 × solver.max_steps = {} (a shorter communication step or a larger solver.max_steps avoids it)",
                    h / hp,
                    10 * max_steps
                )));
            }
        }
        match sim.advance(t1, max_steps) {
            Ok(()) => {
                if let Some(k) = sim.state().iter().position(|v| !v.is_finite()) {
                    return Err(ModelError::Terminate(format!("{from}: state component {k} is not finite")));
                }
                Ok(StepOutcome::Done)
            }
            Err(e @ IntegrationError::TooManySteps { .. }) => Err(ModelError::Discard(format!(
                "{from} refused: {e} (solver.max_steps = {max_steps}; the drive is unchanged, a shorter communication step or a larger solver.max_steps avoids it)"
            ))),
            Err(e) => Err(ModelError::Terminate(format!("{from} failed: {e}"))),
        }
    }

    /// Parameters (JSON), setpoint variables, start time, inputs,
    /// max_steps, the rtol flag, the simulation's saved state and the Model
    /// Exchange state, as a [`MotorState`].
    fn state_bytes(&self) -> Vec<u8> {
        let i = &self.inputs;
        super::encode_state(&MotorState {
            params: serde_json::to_string(&self.params).expect("drive parameters serialize"),
            setpoint: self.sp.to_array(),
            t_start: self.t_start,
            inputs: [i.omega_ref, i.u_ff, i.tau_load, i.j_load, i.tau_load_state],
            max_steps: self.max_steps,
            rtol_explicit: self.rtol_explicit,
            sim: self.sim.as_ref().map(|sim| sim.save()),
            me: match (&self.sim, &self.me) {
                (Some(_), Some(me)) => Some(*me),
                _ => None,
            },
        })
    }

    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let st: MotorState = super::decode_state(bytes)?;
        let params = DriveFmu::params_from_json(&st.params).map_err(|e| format!("FMU state parameters: {e}"))?;
        if params.setpoint != Setpoint::None {
            return Err("FMU state parameters hold a setpoint outside the setpoint variables".into());
        }
        let sp = SetpointVars::from_array(&st.setpoint)?;
        let [omega_ref, u_ff, tau_load, j_load, tau_load_state] = st.inputs;
        let inputs = Inputs { omega_ref, u_ff, tau_load, j_load, tau_load_state };
        if !st.t_start.is_finite() {
            return Err("FMU state holds a non-finite start time".into());
        }
        inputs.validate().map_err(|e| format!("FMU state input {e}"))?;
        let max_steps = st.max_steps;
        if max_steps < 1 {
            return Err(format!("FMU state holds solver.max_steps = {max_steps}"));
        }
        let rtol_explicit = st.rtol_explicit;
        let me = match st.me {
            Some((t, x)) => {
                if st.sim.is_none() {
                    return Err("FMU state has a Model Exchange state without a simulation".into());
                }
                if !t.is_finite() || !x.iter().all(|x| x.is_finite()) {
                    return Err("FMU state holds non-finite Model Exchange states".into());
                }
                Some((t, x))
            }
            None => None,
        };
        let sim_data = st.sim;
        let t_start = st.t_start;
        let sim = match sim_data {
            None => None,
            Some(data) => {
                let p = DriveParams { setpoint: sp.build()?, ..params };
                let mut sim = DriveSimulation::new(p).map_err(|e| format!("FMU state parameters: {e}"))?;
                sim.restore(&data).map_err(|e| format!("FMU state: {e}"))?;
                if sim.inputs() != inputs {
                    return Err("FMU state: the simulation's inputs differ from the FMU's".into());
                }
                Some(sim)
            }
        };
        // Everything checked: apply (a failed restore leaves the instance as it was).
        self.params = params;
        self.sp = sp;
        self.t_start = t_start;
        self.inputs = inputs;
        self.max_steps = max_steps;
        self.rtol_explicit = rtol_explicit;
        self.sim = sim;
        self.me = me;
        Ok(())
    }

    // ------------------------------------------------------------ Model Exchange

    fn supports_model_exchange(&self) -> bool {
        true
    }

    fn n_states(&self) -> usize {
        DIM
    }

    fn set_time(&mut self, t: f64) -> Result<(), ModelError> {
        self.ensure_me()?.0 = t;
        Ok(())
    }

    fn get_continuous_states(&mut self, x: &mut [f64]) -> Result<(), ModelError> {
        x.copy_from_slice(&self.ensure_me()?.1);
        Ok(())
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), ModelError> {
        self.ensure_me()?.1.copy_from_slice(x);
        Ok(())
    }

    fn get_derivatives(&mut self, dx: &mut [f64]) -> Result<(), ModelError> {
        self.ensure_me()?;
        self.derivatives_into(dx)?;
        match dx.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(k) => Err(ModelError::Discard(format!(
                "derivative {k} is not finite at t = {:e} s (states out of range)",
                self.time()
            ))),
        }
    }

    /// The nominals of [`state_nominals`] for the parameters in force.
    fn get_nominals(&mut self, nominals: &mut [f64]) -> Result<(), ModelError> {
        nominals.copy_from_slice(&state_nominals(&self.params));
        Ok(())
    }

    /// See [`directional`].
    fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Result<(), ModelError> {
        self.directional(unknowns, knowns, dv_known, dv_unknown)
    }
}

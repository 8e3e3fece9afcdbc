//! The plate as an [`FmuModel`]: parameters and inputs in, the simulation
//! advanced per communication step, outputs read from the variable table of
//! [`variables`]. This adapter (with its table and packing) is the only place
//! where plate and FMI meet; the generic layer [`fmi2_layer`] does the rest.
//!
//! Input model: between communication points t_k and t_k + h the hub follows
//! `ω(t) = ω_k + ω̇_k (t − t_k)` with ω̇ held at ω̇_k (the values set before
//! fmi2DoStep). After the step the input `omega` reads ω_k + ω̇_k h, so a
//! master that sets only `omega_dot` gets ω integrated consistently.
//!
//! Model Exchange (the same binary and variable table): the continuous
//! states are x = [q; qd] (2n values, n = `structure.n_states`; none at level
//! rigid), their derivatives [qd; q̈] with q̈ from [`Plate::accel`] at the hub
//! rates `omega`, `omega_dot` as currently set (ME input model: the inputs
//! are simply their current values; keeping omega_dot = d omega/dt is the
//! master's business). Outputs are computed lazily from the current x and
//! inputs, only when an output is read. No events (0 event indicators).
//! Nominals (fmi2GetNominalsOfContinuousStates; CVODE-type masters use
//! nominal × rtol as absolute tolerance): transverse q: the thickness h (the
//! amplitude where the membrane nonlinearity matters); in-plane q (level
//! full): h²/a (the in-plane displacement a transverse deflection of order h
//! induces); each qd: its q nominal × ω₁, ω₁ the lowest natural frequency at
//! rest ([`Plate::frequencies`] at ω = 0; 1 rad/s if it has none).
//!
//! Torque-driven hub (`hub.drive = "torque"`, docs/model.md §5.10): the
//! input is `tau_drive` (held between communication points), `omega` and
//! `omega_dot` are outputs, ω is the last continuous state (x = [q; qd;
//! omega], its derivative `omega_dot` from the hub equation), and ω leaving
//! its bound ends a step like the other state bounds.

use crate::config::{Config, Drive};
use crate::hub::Profile;
use crate::integrators::{IntegrationError, Tolerances};
use crate::model::{Bounds, OutputGroups, Outputs, Plate, Scratch};
use crate::simulation::{SavedSimulation, Simulation};
use fmi2_layer::model::{FmuModel, ModelError, StepOutcome, VarType};
use fmi2_layer::table::VariableTable;
use serde::{Deserialize, Serialize};
pub mod directional;
pub mod pack;
pub mod variables;

use std::path::Path;
use variables::DEFAULT_MAX_STEPS;

/// Name of the configuration file inside the FMU's resources folder.
pub const CONFIG_FILE: &str = "config.json";

pub struct PlateFmu {
    /// Configuration packed in the FMU (what reset returns to).
    base: Config,
    /// Configuration with the parameter values set so far.
    cfg: Config,
    table: VariableTable<PlateFmu>,
    /// Whether solver.rtol was chosen by the user, in the packed
    /// configuration or through fmi2SetReal (it then takes precedence over
    /// the tolerance of fmi2SetupExperiment).
    rtol_explicit: bool,
    sim: Option<Simulation>,
    /// Assembled plate of a structural configuration and its bounds, kept
    /// across reset.
    cache: Option<(String, Plate, Bounds)>,
    t_start: f64,
    omega: f64,
    omega_dot: f64,
    /// The drive torque input with the torque-driven hub (N·m).
    tau_drive: f64,
    max_steps: i32,
    /// Outputs of the current state computed so far, and which groups of
    /// them (each group is computed on its first read after a change).
    outputs: Option<(Outputs, OutputGroups)>,
    /// How many times groups of outputs were computed (not part of the
    /// FMU state).
    output_evaluations: u64,
    /// Model Exchange: time and states as set by the master (see
    /// [`MeState`]); `None` in Co-Simulation and until the first Model
    /// Exchange state call, and dropped whenever the simulation is rebuilt.
    me: Option<MeState>,
    /// Nominals of x, computed once per assembled structure.
    nominals: Option<Vec<f64>>,
    /// The model's bounds (built with the simulation).
    bounds: Option<Bounds>,
    /// Modal labels, for messages.
    labels: Vec<String>,
    /// q and q̇ before the current step (reused buffer).
    prev: Vec<f64>,
    /// Work space of fmi2GetDirectionalDerivative.
    dd: directional::Buffers,
}

/// The state of a Model Exchange instance: the master's time and
/// x = [q; qd], initialised from the simulation (the initial state) on the
/// first Model Exchange call after it was built. While present it, not the
/// simulation, is the state that `q[i]`, `qd[i]`, the outputs and `time()`
/// report (the simulation then only provides the assembled plate).
struct MeState {
    t: f64,
    x: Vec<f64>,
    scratch: Scratch,
}

/// The plate's FMU state: serde-derived, postcard-encoded by `state_bytes`
/// into the FMI layer's versioned, checksummed envelope.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlateState {
    /// The configuration in force (canonical JSON); its structure (level,
    /// boundary, in-plane fields, modes, rotary inertia, hub drive) must be
    /// the instance's.
    pub config: String,
    pub t_start: f64,
    pub omega: f64,
    pub omega_dot: f64,
    pub tau_drive: f64,
    pub max_steps: i32,
    /// The simulation, once built.
    pub sim: Option<SavedSimulation>,
    /// Model Exchange: the master's time and x (only with a simulation).
    pub me: Option<(f64, Vec<f64>)>,
}

/// The part of a configuration that needs a new assembly when it changes.
fn structural_key(c: &Config) -> String {
    let mut s = c.clone();
    s.damping = Default::default();
    s.solver = Default::default();
    s.initial = Default::default();
    s.canonical()
}

impl PlateFmu {
    /// How many times the instance computed groups of its outputs since it
    /// was created (one fmi2GetReal computes every group it reads at once).
    pub fn output_evaluations(&self) -> u64 {
        self.output_evaluations
    }

    /// A model for a configuration (the FMU reads it from resources/).
    pub fn from_config(cfg: Config) -> Result<PlateFmu, ModelError> {
        cfg.validate()?;
        // solver.atol's start value is the default of the configuration's
        // plate.h; setting plate.h later does not move it
        let cfg = cfg.with_atol_named();
        let labels = crate::model::modal_labels(&cfg);
        let table = variables::table(&cfg, &labels);
        let cfg_rtol_named = cfg.solver.rtol.is_some();
        Ok(PlateFmu {
            base: cfg.clone(),
            cfg,
            table,
            rtol_explicit: cfg_rtol_named,
            sim: None,
            cache: None,
            t_start: 0.0,
            omega: 0.0,
            omega_dot: 0.0,
            tau_drive: 0.0,
            max_steps: DEFAULT_MAX_STEPS,
            outputs: None,
            output_evaluations: 0,
            me: None,
            nominals: None,
            bounds: None,
            labels,
            prev: Vec::new(),
            dd: Default::default(),
        })
    }

    fn nd(&self) -> usize {
        self.base.n_states()
    }

    fn torque_driven(&self) -> bool {
        self.base.hub.drive == Drive::Torque
    }

    /// The hub speed (rad/s): the input, or with the torque drive the state.
    fn hub_omega(&mut self) -> Result<f64, ModelError> {
        if !self.torque_driven() {
            return Ok(self.omega);
        }
        self.ensure_sim()?;
        let nd = self.nd();
        Ok(match &self.me {
            Some(me) => me.x[2 * nd],
            None => self.sim.as_ref().unwrap().omega().unwrap_or(0.0),
        })
    }

    /// The hub rates (ω, ω̇) at the current state: the inputs, or with the
    /// torque drive the state ω and the solved ω̇.
    fn hub_rates(&mut self) -> Result<(f64, f64), ModelError> {
        if !self.torque_driven() {
            return Ok((self.omega, self.omega_dot));
        }
        self.ensure_sim()?;
        let nd = self.nd();
        let tau = self.tau_drive;
        let sim = self.sim.as_mut().unwrap();
        let (w, r) = match &self.me {
            Some(me) => {
                let (q, rest) = me.x.split_at(nd);
                (rest[nd], sim.hub_solve_of(q, &rest[..nd], rest[nd], tau))
            }
            None => (sim.omega().unwrap_or(0.0), sim.hub_solve(tau)),
        };
        let wd = r.map_or(f64::NAN, |r| r.omega_dot);
        if !wd.is_finite() {
            return Err(format!(
                "the hub equation has no finite solution at omega = {w:e} rad/s, tau_drive = {tau:e} N.m"
            )
            .into());
        }
        Ok((w, wd))
    }

    fn hub_omega_dot(&mut self) -> Result<f64, ModelError> {
        Ok(self.hub_rates()?.1)
    }

    /// The drive torque input: finite, and at most J_rotor times the
    /// acceleration bound (docs/model.md §5.8), so that the rotor alone is
    /// not accelerated beyond it.
    fn set_tau_drive(&mut self, v: f64) -> Result<(), ModelError> {
        let (_, wd_max) = crate::model::bounds::input_bounds(&self.cfg);
        let bound = self.cfg.hub.j_rotor * wd_max;
        if !(v.abs() <= bound) {
            return Err(format!(
                "tau_drive = {v:e} N.m is beyond the model's bound {bound:e} N.m: the rotor's acceleration tau_drive / J_rotor would exceed the bound {wd_max:e} rad/s2 where the Euler load's strain |omega_dot| (R + a)^2 / (E/rho) exceeds 1"
            ).into());
        }
        self.tau_drive = v;
        self.outputs = None;
        Ok(())
    }

    /// Build (assemble) the simulation for the current parameters. The
    /// reason is a String, not a [`ModelError`]: `restore_state` (whose
    /// saved-state code is being rewritten elsewhere) calls it too; `?`
    /// makes it an fmi2Error everywhere else.
    fn ensure_sim(&mut self) -> Result<&mut Simulation, String> {
        if self.sim.is_none() {
            let key = structural_key(&self.cfg);
            let (plate, bounds) = match &self.cache {
                Some((k, p, b)) if *k == key => {
                    let mut p = p.clone();
                    p.cfg = self.cfg.clone();
                    p.set_damping(self.cfg.damping.alpha, self.cfg.damping.beta);
                    (p, b.clone())
                }
                _ => {
                    let p = Plate::try_new(&self.cfg).map_err(|e| format!("cannot build the model: {e}"))?;
                    let b = Bounds::of(&p);
                    self.cache = Some((key, p.clone(), b.clone()));
                    (p, b)
                }
            };
            let nd = plate.nd;
            let mut q0 = if self.cfg.initial.q.is_empty() { vec![0.0; nd] } else { self.cfg.initial.q.clone() };
            let mut qd0 = if self.cfg.initial.qd.is_empty() { vec![0.0; nd] } else { self.cfg.initial.qd.clone() };
            if !plate.start_state(&mut q0, &mut qd0, self.omega, self.omega_dot) {
                return Err(crate::model::START_STATE_UNDEFINED.into());
            }
            let labels = &self.labels;
            bounds
                .check_state(
                    &q0,
                    &qd0,
                    |i| format!("q_start[{}] ({})", i + 1, labels[i]),
                    |i| format!("qd_start[{}] ({})", i + 1, labels[i]),
                )
                .map_err(|v| format!("initial state: {v}"))?;
            let mut sim = Simulation::new(plate);
            sim.reset(self.t_start, &q0, &qd0);
            self.bounds = Some(bounds);
            self.sim = Some(sim);
            self.outputs = None;
            // a Model Exchange state belongs to the simulation it came from
            self.me = None;
            self.nominals = None;
            self.dd.scratch = None;
        }
        Ok(self.sim.as_mut().unwrap())
    }

    /// The state nominals of docs/model.md §5.9 for the parameters in force
    /// (x = [q; qd], and ω with the torque drive), computed once per
    /// simulation into `self.nominals`.
    fn ensure_nominals(&mut self) -> Result<(), ModelError> {
        if self.nominals.is_none() {
            let (q0, qd0, scales) = (self.cfg.initial.q.clone(), self.cfg.initial.qd.clone(), self.cfg.scales.clone());
            let plate = &self.ensure_sim()?.plate;
            let mut n = plate.state_nominals(&q0, &qd0, &scales);
            if self.torque_driven() {
                // ω: the typical hub speed or the start value (rad/s)
                n.push(self.cfg.initial.omega.abs().max(scales.omega).max(1.0));
            }
            self.nominals = Some(n);
        }
        Ok(())
    }

    /// The Model Exchange state, created from the simulation if needed.
    fn ensure_me(&mut self) -> Result<&mut MeState, ModelError> {
        self.ensure_sim()?;
        if self.me.is_none() {
            let sim = self.sim.as_ref().unwrap();
            let mut x = Vec::with_capacity(2 * sim.plate.nd);
            x.extend_from_slice(sim.q());
            x.extend_from_slice(sim.qd());
            x.extend(sim.omega());
            self.me = Some(MeState { t: sim.t(), x, scratch: sim.plate.scratch() });
        }
        Ok(self.me.as_mut().unwrap())
    }

    /// Current (q, qd): the Model Exchange state if there is one, else the
    /// simulation's.
    fn state(&mut self) -> Result<(&[f64], &[f64]), ModelError> {
        self.ensure_sim()?;
        let nd = self.sim.as_ref().unwrap().plate.nd;
        Ok(match &self.me {
            Some(me) => {
                let (q, rest) = me.x.split_at(nd);
                (q, &rest[..nd])
            }
            None => {
                let sim = self.sim.as_ref().unwrap();
                (sim.q(), sim.qd())
            }
        })
    }

    /// [qd; q̈] (and ω̇ with the torque drive) at the current state and
    /// inputs into `dx` ([`FmuModel::n_states`] values).
    fn derivatives_into(&mut self, dx: &mut [f64]) -> Result<(), ModelError> {
        let (w, wd) = self.hub_rates()?;
        self.ensure_sim()?;
        let sim = self.sim.as_ref().unwrap();
        let nd = sim.plate.nd;
        let (dq, rest) = dx.split_at_mut(nd);
        let (dqd, domega) = rest.split_at_mut(nd);
        if let Some(d) = domega.first_mut() {
            *d = wd;
        }
        match self.me.as_mut() {
            Some(me) => {
                let (q, rest) = me.x.split_at(nd);
                let qd = &rest[..nd];
                dq.copy_from_slice(qd);
                sim.plate.accel(q, qd, w, wd, &mut me.scratch, dqd);
            }
            None => {
                let mut scratch = sim.plate.scratch();
                dq.copy_from_slice(sim.qd());
                sim.plate.accel(sim.q(), sim.qd(), w, wd, &mut scratch, dqd);
            }
        }
        Ok(())
    }

    /// The outputs with (at least) the groups `need` computed. J_eff is
    /// computed with τ (its slope at the same state), so the torque group
    /// comes with it.
    fn current_outputs(&mut self, need: OutputGroups) -> Result<Outputs, ModelError> {
        if let Some((o, have)) = self.outputs {
            if have.contains(need) {
                return Ok(o);
            }
        }
        let need = if need.contains(OutputGroups::J_EFF) { need | OutputGroups::TORQUE } else { need };
        self.output_evaluations += 1;
        let (w, wd) = self.hub_rates()?;
        self.ensure_sim()?;
        let sim = self.sim.as_mut().unwrap();
        let fresh = match &self.me {
            Some(me) => {
                let (q, rest) = me.x.split_at(sim.plate.nd);
                sim.outputs_of(q, &rest[..sim.plate.nd], w, wd, need)
            }
            None => sim.outputs(w, wd, need),
        };
        let (mut o, have) = self.outputs.unwrap_or((Outputs::NAN, OutputGroups::NONE));
        o.merge(&fresh, need);
        self.outputs = Some((o, have | need));
        Ok(o)
    }

    /// Apply a change to the configuration if it validates: a structural
    /// change or a new initial state drops the simulation (it is rebuilt
    /// from the configuration), damping and tolerances reach a simulation
    /// that exists.
    fn change(&mut self, f: impl FnOnce(&mut Config)) -> Result<(), ModelError> {
        let mut c = self.cfg.clone();
        f(&mut c);
        c.validate()?;
        let rebuild = structural_key(&c) != structural_key(&self.cfg) || c.initial != self.cfg.initial;
        self.cfg = c;
        if rebuild {
            self.sim = None;
        } else if let Some(sim) = self.sim.as_mut() {
            sim.plate.set_damping(self.cfg.damping.alpha, self.cfg.damping.beta);
            sim.set_tolerances(Tolerances { rtol: self.cfg.rtol(), atol: self.cfg.atol() });
        }
        self.outputs = None;
        Ok(())
    }

    /// The hub inputs (`None`: unchanged).
    fn set_input(&mut self, omega: Option<f64>, omega_dot: Option<f64>) -> Result<(), ModelError> {
        crate::model::bounds::check_inputs(&self.cfg, omega.unwrap_or(self.omega), omega_dot.unwrap_or(self.omega_dot))
            .map_err(|v| v.to_string())?;
        if let Some(w) = omega {
            self.omega = w;
        }
        if let Some(wd) = omega_dot {
            self.omega_dot = wd;
        }
        self.outputs = None;
        Ok(())
    }

    /// solver.rtol set by the master: from here on it wins over the
    /// tolerance of fmi2SetupExperiment.
    fn set_rtol(&mut self, v: f64) -> Result<(), ModelError> {
        self.change(|c| c.solver.rtol = Some(v))?;
        self.rtol_explicit = true;
        Ok(())
    }

    fn set_max_steps(&mut self, v: i32) -> Result<(), ModelError> {
        if v < 1 {
            return Err(format!("solver.max_steps: value {v} is not allowed: must be >= 1").into());
        }
        self.max_steps = v;
        Ok(())
    }

    /// Modal acceleration i at the current state and inputs.
    fn acceleration(&mut self, i: usize) -> Result<f64, ModelError> {
        let nd = self.nd();
        let mut dx = vec![0.0; self.n_states()];
        self.derivatives_into(&mut dx)?;
        Ok(dx[nd + i])
    }

    /// Scalar output k of [`variables::SCALAR_OUTPUTS`].
    fn scalar_output(&mut self, k: usize) -> Result<f64, ModelError> {
        let o = &variables::SCALAR_OUTPUTS[k];
        Ok((o.read)(&self.current_outputs(o.group)?))
    }
}

impl PlateFmu {
    /// fmi2DoStep with the torque-driven hub: τ_drive held over the step,
    /// the state bounds (ω among them) checked at its end.
    fn do_step_torque(&mut self, h: f64) -> Result<StepOutcome, ModelError> {
        let tau = self.tau_drive;
        let max_steps = self.max_steps as u64;
        self.ensure_sim()?;
        let bounds = self.bounds.as_ref().expect("bounds are built with the simulation");
        let sim = self.sim.as_mut().unwrap();
        let t0 = sim.t();
        let from = StepFrom { t0, h };
        if let Some(e) = phase_refusal(bounds, h, &from) {
            return Err(e);
        }
        if let Some(hp) = sim.proposed_step() {
            if h / hp > 10.0 * max_steps as f64 {
                return Err(ModelError::Terminate(format!(
                    "{from} refused: about {:.1e} internal steps of {hp:.3e} s would be needed, more than solver.max_steps = {max_steps} (a shorter communication step or a larger solver.max_steps avoids it)",
                    h / hp
                )));
            }
        }
        let nd = sim.plate.nd;
        let w0 = sim.omega().unwrap_or(0.0);
        self.prev.clear();
        self.prev.extend_from_slice(sim.q());
        self.prev.extend_from_slice(sim.qd());
        match sim.advance_torque(&move |_| tau, t0 + h, max_steps) {
            Ok(()) => {
                let labels = &self.labels;
                let name = |i: usize| format!("q[{}] ({})", i + 1, labels[i]);
                let rate = |i: usize| format!("qd[{}] ({})", i + 1, labels[i]);
                let w1 = sim.omega().unwrap_or(0.0);
                let v = crate::model::bounds::check_inputs(&self.cfg, w1, 0.0)
                    .err()
                    .map(|v| v.to_string())
                    .or_else(|| bounds.check_state(sim.q(), sim.qd(), name, rate).err().map(|v| v.to_string()));
                if let Some(v) = v {
                    let t1 = sim.t();
                    let (q0, qd0) = self.prev.split_at(nd);
                    sim.reset_hub(t0, q0, qd0, w0);
                    return Err(ModelError::Terminate(format!(
                        "{from}: at t = {t1:e} s {v}: the run has diverged{}",
                        crate::model::bounds::divergence_hint(&self.cfg, w0.abs().max(w1.abs()), bounds.omega_crit)
                    )));
                }
                self.outputs = None;
                Ok(StepOutcome::Done)
            }
            Err(e @ IntegrationError::TooManySteps { .. }) => Err(ModelError::Terminate(format!(
                "{from} refused: {e} (a shorter communication step or a larger solver.max_steps avoids it)"
            ))),
            Err(e) => Err(ModelError::Terminate(format!("{from} failed: {e}"))),
        }
    }
}

/// The terminating refusal of a step longer than the fastest mode's phase
/// allows (`Bounds::max_step`), shared by both hub drives' doStep.
/// "fmi2DoStep from t = … s with h = … s", the head of a doStep's refusal
/// or failure message: formatted only when one is written, so a successful
/// step allocates nothing for it.
struct StepFrom {
    t0: f64,
    h: f64,
}

impl std::fmt::Display for StepFrom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "fmi2DoStep from t = {:e} s with h = {:e} s", self.t0, self.h)
    }
}

fn phase_refusal(bounds: &Bounds, h: f64, from: &StepFrom) -> Option<ModelError> {
    (h > bounds.max_step()).then(|| {
        ModelError::Terminate(format!(
            "{from} refused: the step spans omega_top h = {:.3e} rad of the fastest mode (omega_top = {:.4e} rad/s), more than {:.0e} rad, over which its phase is lost to round-off; the longest step is {:.3e} s",
            bounds.omega_top * h,
            bounds.omega_top,
            crate::model::bounds::MAX_STEP_PHASE,
            bounds.max_step()
        ))
    })
}

impl FmuModel for PlateFmu {
    const MODEL_IDENTIFIER: &'static str = "RotatingPlate";

    fn instantiate(resources: &Path) -> Result<Self, ModelError> {
        let (path, text) = crate::fmu::read_resource(resources, CONFIG_FILE, "the configuration")?;
        let cfg = Config::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        PlateFmu::from_config(cfg)
    }

    fn table(&self) -> &VariableTable<Self> {
        &self.table
    }

    fn before_get(&mut self, ty: VarType, vrs: &[u32]) {
        if ty != VarType::Real {
            return;
        }
        let need = vrs
            .iter()
            .filter_map(|&r| variables::SCALAR_OUTPUTS.iter().find(|o| o.vr == r))
            .fold(OutputGroups::NONE, |g, o| g | o.group);
        if need != OutputGroups::NONE {
            // an error is reported by the read of the variable that needs it
            let _ = self.current_outputs(need);
        }
    }

    fn reset(&mut self) -> Result<(), ModelError> {
        self.cfg = self.base.clone();
        self.rtol_explicit = self.base.solver.rtol.is_some();
        self.sim = None;
        self.me = None;
        self.t_start = 0.0;
        self.omega = 0.0;
        self.omega_dot = 0.0;
        self.tau_drive = 0.0;
        self.max_steps = DEFAULT_MAX_STEPS;
        self.outputs = None;
        Ok(())
    }

    fn setup_experiment(&mut self, start: f64, _stop: Option<f64>, tolerance: Option<f64>) -> Result<(), ModelError> {
        if !start.is_finite() {
            return Err(format!("start time {start} must be finite").into());
        }
        // A solver.rtol the user chose takes precedence.
        if let (Some(tol), false) = (tolerance, self.rtol_explicit) {
            self.change(|c| c.solver.rtol = Some(tol))?;
        }
        self.t_start = start;
        if let Some(sim) = self.sim.as_mut() {
            let (q, qd) = (sim.q().to_vec(), sim.qd().to_vec());
            sim.reset(start, &q, &qd);
        }
        self.me = None;
        Ok(())
    }

    fn enter_initialization(&mut self) -> Result<(), ModelError> {
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<(), ModelError> {
        self.ensure_sim()?;
        self.outputs = None;
        Ok(())
    }

    fn time(&self) -> f64 {
        match (&self.sim, &self.me) {
            (Some(_), Some(me)) => me.t,
            (Some(sim), None) => sim.t(),
            (None, _) => self.t_start,
        }
    }

    fn do_step(&mut self, h: f64) -> Result<StepOutcome, ModelError> {
        if self.torque_driven() {
            return self.do_step_torque(h);
        }
        let (w0, wd) = (self.omega, self.omega_dot);
        let max_steps = self.max_steps as u64;
        self.ensure_sim()?;
        let bounds = self.bounds.as_ref().expect("bounds are built with the simulation");
        let sim = self.sim.as_mut().unwrap();
        let t0 = sim.t();
        let from = StepFrom { t0, h };
        // Refused at once where the step makes the outcome predictable.
        if let Some(e) = phase_refusal(bounds, h, &from) {
            return Err(e);
        }
        let w1 = w0 + wd * h;
        if let Err(v) = crate::model::bounds::check_inputs(&self.cfg, w1, wd) {
            return Err(ModelError::Terminate(format!(
                "{from} refused: with omega_dot held the hub input would reach omega = {w1:e} rad/s at t = {:e} s; {v}",
                t0 + h
            )));
        }
        if let Some(hp) = sim.proposed_step() {
            if h / hp > 10.0 * max_steps as f64 {
                return Err(ModelError::Terminate(format!(
                    "{from} refused: about {:.1e} internal steps of {hp:.3e} s would be needed, more than solver.max_steps = {max_steps} (a shorter communication step or a larger solver.max_steps avoids it)",
                    h / hp
                )));
            }
        }
        // the last successful state, to hold on to if the step leaves the bounds
        let nd = sim.plate.nd;
        self.prev.clear();
        self.prev.extend_from_slice(sim.q());
        self.prev.extend_from_slice(sim.qd());
        let profile = Profile::Ramp { t0, omega0: w0, omega_dot: wd };
        let hub = move |t: f64| profile.eval(t);
        match sim.advance(&hub, t0 + h, max_steps) {
            Ok(()) => {
                let labels = &self.labels;
                let name = |i: usize| format!("q[{}] ({})", i + 1, labels[i]);
                let rate = |i: usize| format!("qd[{}] ({})", i + 1, labels[i]);
                if let Err(v) = bounds.check_state(sim.q(), sim.qd(), name, rate) {
                    let t1 = sim.t();
                    let (q0, qd0) = self.prev.split_at(nd);
                    sim.reset(t0, q0, qd0);
                    return Err(ModelError::Terminate(format!(
                        "{from}: at t = {t1:e} s {v}: the run has diverged{}",
                        crate::model::bounds::divergence_hint(&self.cfg, w0.abs().max(w1.abs()), bounds.omega_crit)
                    )));
                }
                self.omega = w1;
                self.outputs = None;
                Ok(StepOutcome::Done)
            }
            Err(e @ IntegrationError::TooManySteps { .. }) => Err(ModelError::Terminate(format!(
                "{from} refused: {e} (a shorter communication step or a larger solver.max_steps avoids it)"
            ))),
            Err(e) => Err(ModelError::Terminate(format!("{from} failed: {e}"))),
        }
    }

    fn state_bytes(&self) -> Vec<u8> {
        let me = match (&self.sim, &self.me) {
            (Some(_), Some(me)) => Some((me.t, me.x.clone())),
            _ => None,
        };
        super::encode_state(&PlateState {
            config: self.cfg.canonical(),
            t_start: self.t_start,
            omega: self.omega,
            omega_dot: self.omega_dot,
            tau_drive: self.tau_drive,
            max_steps: self.max_steps,
            sim: self.sim.as_ref().map(|sim| sim.save()),
            me,
        })
    }

    fn restore_state(&mut self, b: &[u8]) -> Result<(), String> {
        let st: PlateState = super::decode_state(b)?;
        let cfg = Config::from_json(&st.config).map_err(|e| format!("FMU state configuration: {e}"))?;
        let base = &self.base;
        if (cfg.level, cfg.boundary, cfg.inplane(), &cfg.modes, cfg.rotary_inertia, cfg.hub.drive)
            != (base.level, base.boundary, base.inplane(), &base.modes, base.rotary_inertia, base.hub.drive)
        {
            return Err("FMU state belongs to a different model structure (level, boundary, modes, hub drive)".into());
        }
        if ![st.t_start, st.omega, st.omega_dot].iter().all(|v| v.is_finite()) || st.max_steps < 1 {
            return Err("FMU state holds invalid values".into());
        }
        if !st.tau_drive.is_finite() {
            return Err("FMU state holds a non-finite tau_drive".into());
        }
        let nx = self.n_states();
        if let Some((t, x)) = &st.me {
            if st.sim.is_none() {
                return Err("FMU state has a Model Exchange state without a simulation".into());
            }
            if x.len() != nx {
                return Err(format!("FMU state has {} Model Exchange states, this model has {nx}", x.len()));
            }
            if !t.is_finite() || !x.iter().all(|v| v.is_finite()) {
                return Err("FMU state holds non-finite Model Exchange states".into());
            }
        }
        let PlateState { t_start, omega, omega_dot, tau_drive, max_steps, sim: sim_data, me: me_data, .. } = st;
        // Everything checked: apply (a failed restore leaves the instance as it was).
        let old = (self.cfg.clone(), self.sim.take(), self.t_start, self.me.take());
        self.cfg = cfg;
        self.t_start = t_start;
        if let Some(data) = sim_data {
            let r = self.ensure_sim().and_then(|sim| sim.restore(&data));
            if let Err(e) = r {
                (self.cfg, self.sim, self.t_start, self.me) = old;
                return Err(format!("FMU state integrator data: {e}"));
            }
        }
        if let Some((t, x)) = me_data {
            let scratch = self.sim.as_ref().unwrap().plate.scratch();
            self.me = Some(MeState { t, x, scratch });
        }
        self.omega = omega;
        self.omega_dot = omega_dot;
        self.tau_drive = tau_drive;
        self.max_steps = max_steps;
        self.outputs = None;
        Ok(())
    }

    // ------------------------------------------------------------ Model Exchange

    fn supports_model_exchange(&self) -> bool {
        true
    }

    fn n_states(&self) -> usize {
        2 * self.nd() + usize::from(self.torque_driven())
    }

    fn set_time(&mut self, t: f64) -> Result<(), ModelError> {
        // neither the derivatives nor the outputs depend on t explicitly
        self.ensure_me()?.t = t;
        Ok(())
    }

    fn get_continuous_states(&mut self, x: &mut [f64]) -> Result<(), ModelError> {
        x.copy_from_slice(&self.ensure_me()?.x);
        Ok(())
    }

    /// States beyond the model's bounds are refused (fmi2Error): Model
    /// Exchange has no terminating discard.
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), ModelError> {
        self.ensure_me()?;
        let nd = self.nd();
        let labels = &self.labels;
        let t = self.me.as_ref().map_or(0.0, |m| m.t);
        if let Some(&w) = x.get(2 * nd) {
            crate::model::bounds::check_inputs(&self.cfg, w, 0.0)
                .map_err(|v| format!("at t = {t:e} s x[{}] = {v}", 2 * nd))?;
        }
        self.bounds
            .as_ref()
            .expect("bounds are built with the simulation")
            .check_state(
                &x[..nd],
                &x[nd..2 * nd],
                |i| format!("x[{i}] = q[{}] ({})", i + 1, labels[i]),
                |i| format!("x[{}] = qd[{}] ({})", nd + i, i + 1, labels[i]),
            )
            .map_err(|v| format!("at t = {t:e} s {v}"))?;
        self.me.as_mut().unwrap().x.copy_from_slice(x);
        self.outputs = None;
        Ok(())
    }

    fn get_derivatives(&mut self, dx: &mut [f64]) -> Result<(), ModelError> {
        self.ensure_me()?;
        self.derivatives_into(dx)
    }

    /// The nominals of docs/model.md §5.9 for the parameters in force (the
    /// `nominal` attributes of modelDescription.xml are those of the packed
    /// configuration).
    fn get_nominals(&mut self, nominals: &mut [f64]) -> Result<(), ModelError> {
        self.ensure_nominals()?;
        nominals.copy_from_slice(self.nominals.as_ref().unwrap());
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

//! What the FMI layer needs from a model: a variable table
//! ([`crate::table::VariableTable`]) and a handful of operations. The layer
//! owns the FMI state machine, argument checking, logging and the C ABI; the
//! model owns the physics and knows nothing of FMI.
//!
//! The table is the single source of truth: the layer dispatches
//! `fmi2Get*/fmi2Set*` on its accessors and `model_description` writes
//! modelDescription.xml from its descriptions ([`ModelInfo::variables`]).

use std::path::Path;

/// FMI 2.0 causality of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

/// FMI 2.0 variability of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// FMI 2.0 `initial` attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// Type and start value of a variable.
#[derive(Clone, Debug, PartialEq)]
pub enum VarKind {
    /// `start` is `None` where FMI forbids a start value (calculated outputs).
    Real {
        start: Option<f64>,
        unit: Option<String>,
        display_unit: Option<String>,
        /// A typical magnitude (> 0) for scaling, e.g. of a continuous
        /// state's absolute tolerance; `None`: not given (1).
        nominal: Option<f64>,
    },
    Integer {
        start: Option<i32>,
    },
    Boolean {
        start: Option<bool>,
    },
    String {
        start: Option<String>,
    },
}

/// One row of the variable table.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: String,
    /// Value reference; unique per type.
    pub vr: u32,
    pub kind: VarKind,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub description: String,
    /// Real only: this variable is the time derivative of the (continuous,
    /// Real) variable with this value reference, which is thereby a
    /// continuous state (modelDescription.xml: `derivative` = the 1-based
    /// index of that variable). `None`: not a state derivative.
    pub derivative: Option<u32>,
}

/// A display unit of a [`UnitDef`]: value_display = factor * value + offset.
#[derive(Clone, Debug, PartialEq)]
pub struct DisplayUnit {
    pub name: String,
    pub factor: f64,
    pub offset: f64,
}

/// A unit with its SI base-unit exponents (kg, m, s, A, K, mol, cd, rad).
#[derive(Clone, Debug, PartialEq)]
pub struct UnitDef {
    pub name: String,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    /// Ampere.
    pub a: i32,
    pub rad: i32,
    pub display_units: Vec<DisplayUnit>,
}

/// Dependencies of one unknown (output or initial unknown) on known
/// variables, by value reference. `None` = depends on all knowns (FMI default);
/// `Some(vec![])` = depends on none.
#[derive(Clone, Debug, PartialEq)]
pub struct Dependency {
    pub vr: u32,
    pub depends_on: Option<Vec<u32>>,
}

/// Everything modelDescription.xml says about a model, and what the layer
/// dispatches on.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInfo {
    pub model_name: String,
    pub model_identifier: String,
    pub guid: String,
    pub description: String,
    pub version: String,
    pub generation_tool: String,
    pub variables: Vec<Variable>,
    pub units: Vec<UnitDef>,
    /// Outputs (ModelStructure/Outputs) with their dependencies (knowns:
    /// inputs, the independent variable and the continuous states).
    pub outputs: Vec<Dependency>,
    /// State derivatives (ModelStructure/Derivatives): exactly the variables
    /// with a `derivative` attribute. The order of this list is the order of
    /// the continuous state vector x and of its derivative in
    /// fmi2GetContinuousStates, fmi2GetDerivatives & co. Knowns as for
    /// `outputs`.
    pub derivatives: Vec<Dependency>,
    /// Initial unknowns (ModelStructure/InitialUnknowns).
    pub initial_unknowns: Vec<Dependency>,
    /// DefaultExperiment: start, stop, tolerance, step size.
    pub default_experiment: Option<(f64, f64, f64, f64)>,
    /// Whether the model supports fmi2GetFMUstate & co (capability flags).
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    /// Whether the model accepts variable communication step sizes.
    pub can_handle_variable_communication_step_size: bool,
    /// Whether modelDescription.xml has a `<ModelExchange>` element (the
    /// model implements the Model Exchange methods of [`FmuModel`] and
    /// returns true from [`FmuModel::supports_model_exchange`]).
    pub model_exchange: bool,
    /// Whether the model implements [`FmuModel::directional_derivative`]:
    /// modelDescription.xml then says `providesDirectionalDerivative="true"`
    /// for Co-Simulation and Model Exchange, and fmi2GetDirectionalDerivative
    /// reaches the model. `false`: it returns fmi2Error.
    pub provides_directional_derivative: bool,
}

/// Outcome of a successful `do_step`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepOutcome {
    /// The step reached t + h.
    Done,
}

/// Why a model refused an operation: what the model returns from every
/// [`FmuModel`] method (but the FMU-state ones) and from its table's
/// accessors. The kind decides the fmi2Status and the instance's next
/// state, the text is the reason logged; [`crate::failure::failure`] maps
/// both, in one place.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// fmi2Discard: the step was not done and the model is unchanged from
    /// before the call; a shorter step may succeed (fmi2Terminated stays
    /// false).
    #[error("{0}")]
    Discard(String),
    /// fmi2Discard, and the simulation cannot go on: the model is unchanged
    /// from before the call (its state is that of the last successful
    /// time), fmi2GetBooleanStatus(fmi2Terminated) is true and the instance
    /// goes to state StepFailed (the standard's `slaveStepFailed`), where
    /// only the status functions, fmi2Terminate, fmi2Reset, the FMU-state
    /// functions and fmi2FreeInstance are allowed. Outside fmi2DoStep (Model
    /// Exchange has no StepFailed) it is an fmi2Error.
    #[error("{0}")]
    Terminate(String),
    /// fmi2Error: the call failed (bad value, model cannot be built, ...);
    /// the instance goes to state Error.
    #[error("{0}")]
    Error(String),
    /// fmi2Fatal: the model is corrupted beyond repair (an internal
    /// invariant broke); the instance goes to state Fatal, from which only
    /// fmi2FreeInstance leads on.
    #[error("{0}")]
    Fatal(String),
}

impl ModelError {
    /// The reason, whatever the kind.
    pub fn reason(&self) -> &str {
        match self {
            ModelError::Discard(m) | ModelError::Terminate(m) | ModelError::Error(m) | ModelError::Fatal(m) => m,
        }
    }
}

/// A plain reason is an fmi2Error.
impl From<String> for ModelError {
    fn from(m: String) -> Self {
        ModelError::Error(m)
    }
}

/// A plain reason is an fmi2Error.
impl From<&str> for ModelError {
    fn from(m: &str) -> Self {
        ModelError::Error(m.to_string())
    }
}

/// What `fmi2NewDiscreteStates` reports (FMI 2.0 `fmi2EventInfo`). The
/// default: no new event iteration, no termination, nominals and state
/// values unchanged, no time event.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo {
    pub new_discrete_states_needed: bool,
    pub terminate_simulation: bool,
    pub nominals_of_continuous_states_changed: bool,
    pub values_of_continuous_states_changed: bool,
    pub next_event_time: Option<f64>,
}

/// What `fmi2CompletedIntegratorStep` reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepEvent {
    pub enter_event_mode: bool,
    pub terminate_simulation: bool,
}

/// A model the FMI layer can drive. All calls are made from the layer after it
/// has checked the call sequence and the variable table (value reference
/// exists, causality/variability allow the set in the current state, values
/// are finite); the model checks the physical validity of values.
pub trait FmuModel: Sized + Send + 'static {
    /// The identifier used for the binary (`modelIdentifier`).
    const MODEL_IDENTIFIER: &'static str;

    /// Build the model from the FMU's `resources/` folder (already decoded from
    /// the resource URI). The GUID check is done by the layer against
    /// `info().guid`.
    fn instantiate(resources: &Path) -> Result<Self, ModelError>;

    /// The variable table with its accessors and the structure (stable for
    /// the life of the instance).
    fn table(&self) -> &crate::table::VariableTable<Self>;

    /// What modelDescription.xml says (the table's header and descriptions).
    fn info(&self) -> &ModelInfo {
        self.table().info()
    }

    /// Back to the state right after `instantiate` (fmi2Reset).
    fn reset(&mut self) -> Result<(), ModelError>;

    /// fmi2SetupExperiment: start time, optional stop time, optional tolerance.
    fn setup_experiment(&mut self, start: f64, stop: Option<f64>, tolerance: Option<f64>) -> Result<(), ModelError>;
    fn enter_initialization(&mut self) -> Result<(), ModelError>;
    /// Parameters are final from here on: assemble, compute initial outputs.
    fn exit_initialization(&mut self) -> Result<(), ModelError>;

    /// Current model time.
    fn time(&self) -> f64;
    /// Advance from `time()` to `time() + h`. On `Err(Discard)` the model must
    /// be unchanged (the layer may retry with a smaller h).
    fn do_step(&mut self, h: f64) -> Result<StepOutcome, ModelError>;

    /// The full state (everything needed to continue bit-for-bit) as bytes,
    /// without versioning: the layer adds the header (version, GUID, length,
    /// checksum).
    fn state_bytes(&self) -> Vec<u8>;
    /// Restore from bytes produced by `state_bytes` of a model with the same
    /// GUID. Must validate lengths and never panic on bad input.
    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String>;

    /// The value references one fmi2Get* call is about to read, every one
    /// of them valid, before the first is read: a model that computes its
    /// outputs in groups can compute the groups they need together. An
    /// error is left to the reads, which report it per variable.
    fn before_get(&mut self, _ty: VarType, _vrs: &[u32]) {}

    /// fmi2Terminate: the simulation is over (values can still be read).
    fn terminate(&mut self) -> Result<(), ModelError> {
        Ok(())
    }

    // ------------------------------------------------------------ Model Exchange
    //
    // The defaults describe a Co-Simulation-only model: `fmi2Instantiate`
    // with fmi2ModelExchange is refused and the methods below are never
    // called. A model that returns true from `supports_model_exchange` must
    // implement the state methods (and set `ModelInfo::model_exchange`, list
    // its `derivatives`); the event methods default to "no events".
    //
    // The layer calls them only in the states the FMI 2.0 Model Exchange
    // state machine allows, only on Model Exchange instances, with slices of
    // exactly `n_states()` (resp. `n_event_indicators()`) elements and with
    // finite state values and time.

    /// Whether `fmi2Instantiate` may create a Model Exchange instance.
    fn supports_model_exchange(&self) -> bool {
        false
    }

    /// Number of continuous states nx (= `info().derivatives.len()`).
    fn n_states(&self) -> usize {
        0
    }

    /// Number of event indicators (`numberOfEventIndicators`).
    fn n_event_indicators(&self) -> usize {
        0
    }

    /// fmi2SetTime: the independent variable from here on.
    fn set_time(&mut self, _t: f64) -> Result<(), ModelError> {
        Err("Model Exchange is not supported by this model".into())
    }

    /// fmi2GetContinuousStates: x in the order of `info().derivatives`.
    fn get_continuous_states(&mut self, _x: &mut [f64]) -> Result<(), ModelError> {
        Err("Model Exchange is not supported by this model".into())
    }

    /// fmi2SetContinuousStates.
    fn set_continuous_states(&mut self, _x: &[f64]) -> Result<(), ModelError> {
        Err("Model Exchange is not supported by this model".into())
    }

    /// fmi2GetDerivatives: dx/dt at the current time, states and inputs.
    /// `Err(Discard)` (e.g. non-finite derivatives): the master should retry
    /// with other states (a smaller step); `Err(Error)`: the instance goes
    /// to state Error.
    fn get_derivatives(&mut self, _dx: &mut [f64]) -> Result<(), ModelError> {
        Err("Model Exchange is not supported by this model".into())
    }

    /// fmi2GetNominalsOfContinuousStates: a typical magnitude of each state
    /// (> 0; masters scale absolute tolerances with it). Default: the
    /// `nominal` of each state variable in the table (the variable whose
    /// derivative ModelStructure/Derivatives lists), 1 where none is given.
    fn get_nominals(&mut self, nominals: &mut [f64]) -> Result<(), ModelError> {
        let table = self.table();
        for (n, d) in nominals.iter_mut().zip(&table.info().derivatives) {
            let state = table.variable(VarType::Real, d.vr).and_then(|v| v.derivative);
            *n = state.map_or(1.0, |s| table.nominal(s));
        }
        Ok(())
    }

    /// fmi2GetEventIndicators (none by default).
    fn get_event_indicators(&mut self, _z: &mut [f64]) -> Result<(), ModelError> {
        Ok(())
    }

    /// fmi2EnterEventMode.
    fn enter_event_mode(&mut self) -> Result<(), ModelError> {
        Ok(())
    }

    /// fmi2NewDiscreteStates (default: nothing happens at events).
    fn new_discrete_states(&mut self) -> Result<EventInfo, ModelError> {
        Ok(EventInfo::default())
    }

    /// fmi2EnterContinuousTimeMode.
    fn enter_continuous_time_mode(&mut self) -> Result<(), ModelError> {
        Ok(())
    }

    /// fmi2CompletedIntegratorStep (default: no step events).
    fn completed_integrator_step(&mut self) -> Result<StepEvent, ModelError> {
        Ok(StepEvent::default())
    }

    // ------------------------------------------------------------ directional derivatives

    /// fmi2GetDirectionalDerivative: `dv_unknown[i] = Σ_j ∂unknowns[i]/∂knowns[j]
    /// · dv_known[j]` at the current state and inputs (the partial
    /// derivatives of FMI 2.0 §2.2.7, §3.2.2 and §4.2.1, in the units of
    /// the variables). Called only if `info().provides_directional_derivative`
    /// and only after the layer has checked the call: `unknowns` are Real
    /// outputs, state derivatives (Model Exchange instances) or, in
    /// InitializationMode, initial unknowns of ModelStructure; `knowns` are
    /// Real inputs or (Model Exchange instances) continuous states; both
    /// lists non-empty, `dv_known` finite and as long as `knowns`,
    /// `dv_unknown` as long as `unknowns`. The layer refuses non-finite
    /// results. Default: not provided.
    fn directional_derivative(
        &mut self,
        _unknowns: &[u32],
        _knowns: &[u32],
        _dv_known: &[f64],
        _dv_unknown: &mut [f64],
    ) -> Result<(), ModelError> {
        Err("directional derivatives are not provided by this model".into())
    }
}

/// The four FMI 2.0 variable types (value references are unique per type).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
}

impl VarType {
    pub fn name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        }
    }
}

impl VarKind {
    pub fn var_type(&self) -> VarType {
        match self {
            VarKind::Real { .. } => VarType::Real,
            VarKind::Integer { .. } => VarType::Integer,
            VarKind::Boolean { .. } => VarType::Boolean,
            VarKind::String { .. } => VarType::String,
        }
    }
    /// Whether a start value is given.
    pub fn has_start(&self) -> bool {
        match self {
            VarKind::Real { start, .. } => start.is_some(),
            VarKind::Integer { start } => start.is_some(),
            VarKind::Boolean { start } => start.is_some(),
            VarKind::String { start } => start.is_some(),
        }
    }
}

impl Causality {
    /// The attribute value in modelDescription.xml.
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        }
    }
}

impl Variability {
    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

impl Initial {
    pub fn as_str(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }
}

/// FMI 2.0 default of `initial` for a causality/variability combination
/// (`None`: the attribute is not allowed, i.e. inputs and the independent
/// variable; also returned for combinations the standard forbids).
pub fn default_initial(causality: Causality, variability: Variability) -> Option<Initial> {
    use Causality as C;
    use Variability as V;
    match (variability, causality) {
        (V::Constant, C::Output | C::Local) => Some(Initial::Exact),
        (V::Fixed | V::Tunable, C::Parameter) => Some(Initial::Exact),
        (V::Fixed | V::Tunable, C::CalculatedParameter | C::Local) => Some(Initial::Calculated),
        (V::Discrete | V::Continuous, C::Output | C::Local) => Some(Initial::Calculated),
        _ => None,
    }
}

impl Variable {
    pub fn var_type(&self) -> VarType {
        self.kind.var_type()
    }
    /// `initial` as given, or the FMI 2.0 default for the combination.
    pub fn effective_initial(&self) -> Option<Initial> {
        self.initial.or_else(|| default_initial(self.causality, self.variability))
    }
}

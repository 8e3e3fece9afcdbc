//! One FMU instance: the model plus everything the FMI layer keeps about it
//! (state machine, callbacks, logging). Nothing is global: several instances,
//! also on several threads, never share mutable data.

use super::failure::{failure, Context, Next};
use super::log::*;
use super::model::*;
use super::types::*;
use std::ffi::CString;

/// States of the FMI 2.0 state machines that this FMU can be in: the
/// Co-Simulation machine (section 4.2.4) and the Model Exchange machine
/// (section 3.2.3) share Instantiated, InitializationMode, Terminated, Error
/// and Fatal; `StepComplete` occurs only in Co-Simulation instances,
/// `EventMode` and `ContinuousTimeMode` only in Model Exchange instances.
/// (Asynchronous stepping is not supported, so `stepInProgress` and
/// `stepCanceled` never occur. A discarded step leaves the model unchanged:
/// after a plain discard the instance stays in `StepComplete` and may retry
/// with a smaller step; after a terminating one it is in `StepFailed`.)
///
/// The discriminants are stored in FMU states (see [`super::fmustate`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum MachineState {
    Instantiated = 0,
    InitializationMode = 1,
    /// `slaveInitialized` / `stepComplete` (Co-Simulation).
    StepComplete = 2,
    Terminated = 3,
    Error = 4,
    Fatal = 5,
    /// Model Exchange: event mode (also right after initialization).
    EventMode = 6,
    /// Model Exchange: continuous-time mode (integration).
    ContinuousTimeMode = 7,
    /// Co-Simulation: `slaveStepFailed`: the last fmi2DoStep was discarded
    /// and the FMU cannot go on (fmi2Terminated is true).
    StepFailed = 8,
}

impl MachineState {
    pub fn from_u8(v: u8) -> Option<MachineState> {
        use MachineState::*;
        Some(match v {
            0 => Instantiated,
            1 => InitializationMode,
            2 => StepComplete,
            3 => Terminated,
            4 => Error,
            5 => Fatal,
            6 => EventMode,
            7 => ContinuousTimeMode,
            8 => StepFailed,
            _ => return None,
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            MachineState::Instantiated => "Instantiated",
            MachineState::InitializationMode => "InitializationMode",
            MachineState::StepComplete => "StepComplete",
            MachineState::Terminated => "Terminated",
            MachineState::Error => "Error",
            MachineState::Fatal => "Fatal",
            MachineState::EventMode => "EventMode",
            MachineState::ContinuousTimeMode => "ContinuousTimeMode",
            MachineState::StepFailed => "StepFailed",
        }
    }
    /// Whether an instance of this type can be in this state.
    pub fn occurs_in(self, ty: FmuType) -> bool {
        match self {
            MachineState::StepComplete | MachineState::StepFailed => ty == FmuType::CoSimulation,
            MachineState::EventMode | MachineState::ContinuousTimeMode => ty == FmuType::ModelExchange,
            _ => true,
        }
    }
}

/// The kind of an instance (the `fmuType` argument of fmi2Instantiate).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FmuType {
    ModelExchange,
    CoSimulation,
}

impl FmuType {
    pub fn name(self) -> &'static str {
        match self {
            FmuType::ModelExchange => "Model Exchange",
            FmuType::CoSimulation => "Co-Simulation",
        }
    }
    /// The C constant (`fmi2ModelExchange`, `fmi2CoSimulation`).
    pub fn c_name(self) -> &'static str {
        match self {
            FmuType::ModelExchange => "fmi2ModelExchange",
            FmuType::CoSimulation => "fmi2CoSimulation",
        }
    }
}

/// A set of [`MachineState`]s (bit i = state with discriminant i).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StateSet(pub u16);

impl StateSet {
    pub const fn of(states: &[MachineState]) -> StateSet {
        let mut bits = 0u16;
        let mut i = 0;
        while i < states.len() {
            bits |= 1 << (states[i] as u8);
            i += 1;
        }
        StateSet(bits)
    }
    pub const fn contains(self, s: MachineState) -> bool {
        self.0 & (1 << (s as u8)) != 0
    }
}

use MachineState as S;

/// Where a function may be called: the states, and whether only on
/// instances of one type (Co-Simulation-only or Model-Exchange-only
/// functions).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rule {
    pub states: StateSet,
    /// `None`: on instances of both types.
    pub only: Option<FmuType>,
}

impl Rule {
    /// Common function (both types; the states of the other type's machine
    /// never occur in an instance, so one set serves both).
    pub const fn any(states: &[MachineState]) -> Rule {
        Rule { states: StateSet::of(states), only: None }
    }
    /// Co-Simulation-only function.
    pub const fn cs(states: &[MachineState]) -> Rule {
        Rule { states: StateSet::of(states), only: Some(FmuType::CoSimulation) }
    }
    /// Model-Exchange-only function.
    pub const fn me(states: &[MachineState]) -> Rule {
        Rule { states: StateSet::of(states), only: Some(FmuType::ModelExchange) }
    }
    pub fn permits(self, ty: FmuType, s: MachineState) -> bool {
        self.only.is_none_or(|o| o == ty) && self.states.contains(s)
    }
}

/// In which states each FMI function may be called: one table for both
/// state machines of FMI 2.0 (Co-Simulation, section 4.2.4; Model Exchange,
/// section 3.2.3), restricted to the states that occur here. A state of the
/// other machine never occurs in an instance, so a common function lists
/// the states of both; a function of one interface only is marked so
/// ([`Rule::cs`], [`Rule::me`]) and refused on instances of the other type.
pub mod allowed {
    use super::*;
    const EVERY: &[MachineState] = &[
        S::Instantiated,
        S::InitializationMode,
        S::StepComplete,
        S::StepFailed,
        S::EventMode,
        S::ContinuousTimeMode,
        S::Terminated,
        S::Error,
        S::Fatal,
    ];
    /// [`EVERY`] without its last entry, `Fatal`.
    const NOT_FATAL: &[MachineState] = EVERY.split_at(EVERY.len() - 1).0;
    /// Initialized, terminated or failed: where values can be read.
    const READABLE: &[MachineState] =
        &[S::InitializationMode, S::StepComplete, S::EventMode, S::ContinuousTimeMode, S::Terminated, S::Error];
    pub const ALL: Rule = Rule::any(EVERY);
    pub const ANY_BUT_FATAL: Rule = Rule::any(NOT_FATAL);
    pub const SET_DEBUG_LOGGING: Rule = ANY_BUT_FATAL;
    pub const SETUP_EXPERIMENT: Rule = Rule::any(&[S::Instantiated]);
    pub const ENTER_INITIALIZATION_MODE: Rule = Rule::any(&[S::Instantiated]);
    /// → StepComplete (Co-Simulation) or EventMode (Model Exchange).
    pub const EXIT_INITIALIZATION_MODE: Rule = Rule::any(&[S::InitializationMode]);
    pub const TERMINATE: Rule = Rule::any(&[S::StepComplete, S::StepFailed, S::EventMode, S::ContinuousTimeMode]);
    pub const RESET: Rule = ANY_BUT_FATAL;
    pub const GET_VALUES: Rule = Rule::any(READABLE);
    /// fmi2SetReal; further restricted per variable, see
    /// [`Instance::check_settable`] (in ContinuousTimeMode only continuous
    /// inputs).
    pub const SET_REAL: Rule =
        Rule::any(&[S::Instantiated, S::InitializationMode, S::StepComplete, S::EventMode, S::ContinuousTimeMode]);
    /// fmi2SetInteger, fmi2SetBoolean, fmi2SetString (discrete: not in
    /// ContinuousTimeMode); further restricted per variable.
    pub const SET_VALUES: Rule = Rule::any(&[S::Instantiated, S::InitializationMode, S::StepComplete, S::EventMode]);
    pub const FMU_STATE: Rule = ANY_BUT_FATAL;
    /// Freeing memory is always allowed (also after a fatal error).
    pub const FREE_FMU_STATE: Rule = ALL;
    pub const GET_DIRECTIONAL_DERIVATIVE: Rule = Rule::any(READABLE);

    // Co-Simulation only
    pub const SET_REAL_INPUT_DERIVATIVES: Rule = Rule::cs(&[S::Instantiated, S::InitializationMode, S::StepComplete]);
    pub const GET_REAL_OUTPUT_DERIVATIVES: Rule = Rule::cs(&[S::StepComplete, S::Terminated, S::Error]);
    pub const DO_STEP: Rule = Rule::cs(&[S::StepComplete]);
    /// Only in `stepInProgress`, which never occurs (no asynchronous steps):
    /// the function itself refuses every call.
    pub const CANCEL_STEP: Rule = Rule::cs(EVERY);
    pub const GET_STATUS: Rule = Rule::cs(&[S::StepComplete, S::StepFailed, S::Terminated, S::Error]);

    // Model Exchange only
    pub const ENTER_EVENT_MODE: Rule = Rule::me(&[S::EventMode, S::ContinuousTimeMode]);
    pub const NEW_DISCRETE_STATES: Rule = Rule::me(&[S::EventMode]);
    pub const ENTER_CONTINUOUS_TIME_MODE: Rule = Rule::me(&[S::EventMode]);
    pub const COMPLETED_INTEGRATOR_STEP: Rule = Rule::me(&[S::ContinuousTimeMode]);
    pub const SET_TIME: Rule = Rule::me(&[S::EventMode, S::ContinuousTimeMode]);
    pub const SET_CONTINUOUS_STATES: Rule = Rule::me(&[S::ContinuousTimeMode]);
    pub const GET_EVENT_INDICATORS: Rule =
        Rule::me(&[S::InitializationMode, S::EventMode, S::ContinuousTimeMode, S::Terminated, S::Error]);
    pub const GET_CONTINUOUS_STATES: Rule = GET_EVENT_INDICATORS;
    pub const GET_DERIVATIVES: Rule = Rule::me(&[S::EventMode, S::ContinuousTimeMode, S::Terminated, S::Error]);
    pub const GET_NOMINALS_OF_CONTINUOUS_STATES: Rule =
        Rule::me(&[S::Instantiated, S::EventMode, S::ContinuousTimeMode, S::Terminated, S::Error]);
}

/// Tag at the start of every instance, checked on every call.
pub(crate) const INSTANCE_TAG: u64 = 0x5250_494E_5354_3031; // "RPINST01"

/// Relative tolerance of the `currentCommunicationPoint` check in
/// `fmi2DoStep`: accepted iff `|t_master − t_fmu| ≤ COMM_POINT_TOLERANCE ·
/// max(1, |t_fmu|)`. The same tolerance is used to compare step sizes when the
/// model does not handle variable communication step sizes.
pub const COMM_POINT_TOLERANCE: f64 = 1e-9;

pub struct Instance<M: FmuModel> {
    pub(crate) tag: u64,
    pub(crate) name: CString,
    pub(crate) callbacks: fmi2CallbackFunctions,
    pub(crate) model: M,
    /// Model Exchange or Co-Simulation (fixed at fmi2Instantiate).
    pub(crate) fmu_type: FmuType,
    pub(crate) state: MachineState,
    pub(crate) log: LogFilter,
    /// Status of the last fmi2DoStep (for fmi2GetStatus(fmi2DoStepStatus)).
    pub(crate) last_step_status: fmi2Status,
    /// First communication step size (checked when the model cannot handle
    /// variable step sizes).
    pub(crate) step_size: Option<f64>,
    /// Strings returned by the last fmi2GetString (owned by the instance).
    pub(crate) strings: Vec<CString>,
    /// Why the instance is in state StepFailed (the log line of the
    /// terminating discard).
    pub(crate) failure: Option<String>,
}

impl<M: FmuModel> Instance<M> {
    pub(crate) fn new(
        name: CString,
        callbacks: fmi2CallbackFunctions,
        model: M,
        fmu_type: FmuType,
        logging_on: bool,
    ) -> Self {
        Instance {
            tag: INSTANCE_TAG,
            name,
            callbacks,
            model,
            fmu_type,
            state: MachineState::Instantiated,
            log: LogFilter::new(logging_on),
            last_step_status: fmi2Status::fmi2OK,
            step_size: None,
            strings: Vec::new(),
            failure: None,
        }
    }

    pub fn state(&self) -> MachineState {
        self.state
    }
    pub fn model(&self) -> &M {
        &self.model
    }
    pub fn fmu_type(&self) -> FmuType {
        self.fmu_type
    }

    /// Log a message (filtered by [`LogFilter::passes`]).
    pub fn log(&self, status: fmi2Status, msg: &str) {
        if self.log.passes(status) {
            call_logger(&self.callbacks, &self.name, status, LOG_CATEGORIES[category_for(status)].0, msg);
        }
    }

    /// Info message, formatted only if it will be passed on.
    pub fn info(&self, msg: impl FnOnce() -> String) {
        if self.log.passes(fmi2Status::fmi2OK) {
            self.log(fmi2Status::fmi2OK, &msg());
        }
    }

    /// Log `msg` as an error and return fmi2Error.
    pub fn error(&self, msg: &str) -> fmi2Status {
        self.log(fmi2Status::fmi2Error, msg);
        fmi2Status::fmi2Error
    }

    /// The model refused in `ctx`: log the text of [`failure`] with its
    /// status, move to its next state and return the status. fmi2DoStep's
    /// refusals also set the status fmi2GetStatus(fmi2DoStepStatus) reports.
    pub fn refuse(&mut self, ctx: Context<'_>, e: &ModelError) -> fmi2Status {
        let f = failure(ctx, e);
        if let Context::Step { .. } = ctx {
            self.last_step_status = f.status;
        }
        match f.next {
            Next::Unchanged => {}
            Next::Error => self.state = MachineState::Error,
            Next::StepFailed => self.state = MachineState::StepFailed,
            Next::Fatal => self.state = MachineState::Fatal,
        }
        self.log(f.status, &f.text);
        if f.next == Next::StepFailed {
            self.failure = Some(f.text);
        }
        f.status
    }

    /// fmi2Error plus "fname: not available for a ... instance" if the
    /// function belongs to the other interface, or "fname: illegal call in
    /// state X" unless the current state is allowed.
    pub fn check_state(&self, allowed: Rule, fname: &str) -> Result<(), fmi2Status> {
        if let Some(only) = allowed.only {
            if only != self.fmu_type {
                return Err(self.error(&format!(
                    "{fname}: not available for a {} instance (a {} function; this instance was created with fmuType {})",
                    self.fmu_type.name(),
                    only.name(),
                    self.fmu_type.c_name()
                )));
            }
        }
        if allowed.states.contains(self.state) {
            Ok(())
        } else if let (MachineState::StepFailed, Some(why)) = (self.state, &self.failure) {
            Err(self.error(&format!(
                "{fname}: illegal call in state StepFailed: the simulation cannot go on (fmi2Reset, or fmi2SetFMUstate to a state saved before); {why}"
            )))
        } else {
            Err(self.error(&format!("{fname}: illegal call in state {}", self.state.name())))
        }
    }

    /// The variable of that type and value reference.
    pub fn variable(&self, ty: VarType, vr: u32) -> Option<&Variable> {
        self.model.table().variable(ty, vr)
    }

    /// Look up a variable or explain why not.
    pub(crate) fn lookup(&self, fname: &str, ty: VarType, vr: u32) -> Result<&Variable, String> {
        self.variable(ty, vr)
            .ok_or_else(|| format!("{fname}: unknown value reference {vr} (no {} variable has it)", ty.name()))
    }

    /// Whether `v` may be set in the current state (FMI 2.0, sections 3.2.3
    /// and 4.2.4: before initialisation variables with initial exact/approx,
    /// in initialisation mode those with initial exact, in step mode and
    /// event mode only inputs and tunable parameters, in continuous-time
    /// mode only continuous inputs; inputs always otherwise; constants,
    /// outputs, calculated parameters and the independent variable never;
    /// continuous states only through fmi2SetContinuousStates).
    pub fn check_settable(&self, v: &Variable) -> Result<(), String> {
        use Causality as C;
        // formatted only into a refusal: an accepted set allocates nothing
        let what = Describe(v);
        if v.variability == Variability::Constant {
            return Err(format!("{what} is a constant and cannot be set"));
        }
        match v.causality {
            C::Output | C::CalculatedParameter | C::Independent => {
                Err(format!("{what} cannot be set (only inputs, parameters and locals with a start value can)"))
            }
            C::Input if self.state == S::ContinuousTimeMode && v.variability != Variability::Continuous => {
                Err(format!("{what} is a discrete input and can only be set in Event Mode, not in ContinuousTimeMode"))
            }
            C::Input => Ok(()),
            C::Parameter | C::Local => {
                let init = v.effective_initial();
                let ok = match self.state {
                    S::Instantiated => matches!(init, Some(Initial::Exact | Initial::Approx)),
                    S::InitializationMode => init == Some(Initial::Exact),
                    S::StepComplete | S::EventMode => {
                        v.causality == C::Parameter && v.variability == Variability::Tunable
                    }
                    _ => false,
                };
                if ok {
                    Ok(())
                } else if self.state == S::StepComplete && v.causality == C::Parameter {
                    Err(format!("{what} can only be set before fmi2ExitInitializationMode (only tunable parameters can be set between steps)"))
                } else if self.state == S::EventMode && v.causality == C::Parameter {
                    Err(format!("{what} can only be set before fmi2ExitInitializationMode (only tunable parameters can be set in Event Mode)"))
                } else if self.state == S::ContinuousTimeMode
                    && v.causality == C::Parameter
                    && v.variability == Variability::Tunable
                {
                    Err(format!(
                        "{what} can only be set in Event Mode (fmi2EnterEventMode first), not in ContinuousTimeMode"
                    ))
                } else {
                    Err(format!("{what} cannot be set in state {}", self.state.name()))
                }
            }
        }
    }

    /// Snapshot of the layer's own state.
    pub(crate) fn layer_snapshot(&self) -> super::fmustate::LayerSnapshot {
        super::fmustate::LayerSnapshot {
            machine: self.state,
            last_step_status: self.last_step_status,
            step_size: self.step_size,
        }
    }
}

/// "variable 'name' (vr …, causality …, variability …)": how a refusal of
/// fmi2Set* names the variable.
struct Describe<'a>(&'a Variable);

impl std::fmt::Display for Describe<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        write!(
            f,
            "variable '{}' (vr {}, causality {}, variability {})",
            v.name,
            v.vr,
            v.causality.as_str(),
            v.variability.as_str()
        )
    }
}

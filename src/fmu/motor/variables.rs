//! The drive FMU's variable table (docs/interface.md §5.2): for every
//! variable its name, value reference, unit, causality, variability, start
//! value, description and accessors, in one row ([`table`]). The FMI layer
//! dispatches fmi2Get*/fmi2Set* on it and modelDescription.xml is written
//! from it.
//!
//! The continuous states of Model Exchange are the 8 of
//! [`crate::drive::system`], in its order: `current`, `omega`, the local
//! `x_i`, `theta`, `E_electrical`, `E_copper`, `E_friction`, `E_load`; their
//! derivatives `der(current)`, `omega_dot`, `der(x_i)`, `omega`,
//! `P_electrical`, `P_copper`, `P_friction`, `P_load`.

use super::{state_nominals, DriveFmu, SetpointVars};
use crate::drive::system::{self as sys, DriveOutputs};
use crate::drive::{Coupling, DriveParams};
use fmi2_layer::model::{Causality, Dependency, DisplayUnit, Initial, ModelError, ModelInfo, UnitDef, Variability};
use fmi2_layer::table::{self as t, Access, VariableTable};

/// Value references (unique across types).
pub mod vr {
    pub const OMEGA_REF: u32 = 1;
    pub const U_FF: u32 = 2;
    pub const TAU_LOAD: u32 = 3;
    pub const J_LOAD: u32 = 4;
    pub const TAU_LOAD_STATE: u32 = 5;
    pub const OMEGA: u32 = 10;
    pub const OMEGA_DOT: u32 = 11;
    pub const THETA: u32 = 12;
    pub const CURRENT: u32 = 13;
    pub const VOLTAGE: u32 = 14;
    pub const TAU_MOTOR: u32 = 15;
    pub const TAU_FRICTION: u32 = 16;
    pub const E_ELECTRICAL: u32 = 17;
    pub const E_COPPER: u32 = 18;
    pub const E_FRICTION: u32 = 19;
    pub const E_LOAD: u32 = 20;
    /// Locals.
    pub const DER_CURRENT: u32 = 30;
    pub const X_I: u32 = 31;
    pub const DER_X_I: u32 = 32;
    pub const P_ELECTRICAL: u32 = 33;
    pub const P_COPPER: u32 = 34;
    pub const P_FRICTION: u32 = 35;
    pub const P_LOAD: u32 = 36;
    pub const TAU_SHAFT: u32 = 37;
    pub const OMEGA_REF_TOTAL: u32 = 38;
    /// Parameters.
    pub const MOTOR_R: u32 = 100;
    pub const MOTOR_L: u32 = 101;
    pub const MOTOR_K_T: u32 = 102;
    pub const MOTOR_K_E: u32 = 103;
    pub const MOTOR_J_M: u32 = 104;
    pub const MOTOR_B: u32 = 105;
    pub const MOTOR_TAU_C: u32 = 106;
    pub const MOTOR_OMEGA_S: u32 = 107;
    pub const K_P: u32 = 110;
    pub const K_I: u32 = 111;
    pub const V_MAX: u32 = 112;
    pub const T_T: u32 = 113;
    /// Boolean.
    pub const ANTI_WINDUP: u32 = 114;
    /// Integer.
    pub const SETPOINT_PROFILE: u32 = 120;
    pub const SETPOINT_OMEGA: u32 = 121;
    pub const SETPOINT_T0: u32 = 122;
    pub const SETPOINT_T1: u32 = 123;
    pub const SETPOINT_OMEGA1: u32 = 124;
    pub const SETPOINT_OMEGA_S: u32 = 125;
    pub const SETPOINT_T_RAMP: u32 = 126;
    pub const INITIAL_OMEGA: u32 = 130;
    pub const INITIAL_I: u32 = 131;
    pub const INITIAL_X_I: u32 = 132;
    pub const INITIAL_THETA: u32 = 133;
    pub const SOLVER_RTOL: u32 = 140;
    pub const SOLVER_ATOL: u32 = 141;
    /// Integer.
    pub const MAX_STEPS: u32 = 142;
    /// Integer.
    pub const COUPLING: u32 = 150;
}

/// Default bound on the internal steps of one fmi2DoStep.
pub const DEFAULT_MAX_STEPS: i32 = 100_000;

/// An output or local read from [`DriveOutputs`] (or from the right-hand
/// side: `der`), and the state it is the derivative of.
pub struct Computed {
    pub name: &'static str,
    pub vr: u32,
    pub causality: Causality,
    pub unit: &'static str,
    pub description: &'static str,
    pub read: Read,
    /// This variable is the derivative of the state with this value reference.
    pub derivative_of: Option<u32>,
}

/// Where a computed variable's value comes from.
#[derive(Clone, Copy)]
pub enum Read {
    /// A field of the outputs.
    Out(fn(&DriveOutputs) -> f64),
    /// Component k of the state.
    State(usize),
    /// Component k of the state's derivative.
    Der(usize),
}

const OUT: Causality = Causality::Output;
const LOCAL: Causality = Causality::Local;

/// The outputs and locals, in table order.
pub const COMPUTED: &[Computed] = &[
    Computed {
        name: "omega",
        vr: vr::OMEGA,
        causality: OUT,
        unit: "rad/s",
        description: "hub speed (state; the derivative of theta)",
        read: Read::State(sys::OMEGA),
        derivative_of: Some(vr::THETA),
    },
    Computed {
        name: "omega_dot",
        vr: vr::OMEGA_DOT,
        causality: OUT,
        unit: "rad/s2",
        description: "hub acceleration from the rotor equation at the current state and inputs (naive: J_m omega_dot = tau_motor - tau_friction - tau_load; loop_free: (J_m + J_load) omega_dot = tau_motor - tau_friction - tau_load_state)",
        read: Read::Out(|o| o.omega_dot),
        derivative_of: Some(vr::OMEGA),
    },
    Computed {
        name: "theta",
        vr: vr::THETA,
        causality: OUT,
        unit: "rad",
        description: "hub angle (state)",
        read: Read::State(sys::THETA),
        derivative_of: None,
    },
    Computed {
        name: "current",
        vr: vr::CURRENT,
        causality: OUT,
        unit: "A",
        description: "armature current i (state)",
        read: Read::State(sys::I),
        derivative_of: None,
    },
    Computed {
        name: "voltage",
        vr: vr::VOLTAGE,
        causality: OUT,
        unit: "V",
        description: "applied armature voltage u = clamp(k_p e + k_i x_i + u_ff, -V_max, V_max)",
        read: Read::Out(|o| o.voltage),
        derivative_of: None,
    },
    Computed {
        name: "tau_motor",
        vr: vr::TAU_MOTOR,
        causality: OUT,
        unit: "N.m",
        description: "motor torque k_t i",
        read: Read::Out(|o| o.tau_motor),
        derivative_of: None,
    },
    Computed {
        name: "tau_friction",
        vr: vr::TAU_FRICTION,
        causality: OUT,
        unit: "N.m",
        description: "friction torque b omega + tau_c tanh(omega/omega_s)",
        read: Read::Out(|o| o.tau_friction),
        derivative_of: None,
    },
    Computed {
        name: "E_electrical",
        vr: vr::E_ELECTRICAL,
        causality: OUT,
        unit: "J",
        description: "electrical energy in, integral of u i dt since the start (state)",
        read: Read::State(sys::E_ELECTRICAL),
        derivative_of: None,
    },
    Computed {
        name: "E_copper",
        vr: vr::E_COPPER,
        causality: OUT,
        unit: "J",
        description: "copper loss, integral of R i^2 dt (state)",
        read: Read::State(sys::E_COPPER),
        derivative_of: None,
    },
    Computed {
        name: "E_friction",
        vr: vr::E_FRICTION,
        causality: OUT,
        unit: "J",
        description: "friction loss, integral of tau_friction omega dt (state)",
        read: Read::State(sys::E_FRICTION),
        derivative_of: None,
    },
    Computed {
        name: "E_load",
        vr: vr::E_LOAD,
        causality: OUT,
        unit: "J",
        description: "work done on the load, integral of tau_shaft omega dt (state); E_electrical = E_copper + E_friction + E_load + the change of J_m omega^2/2 + L i^2/2 for k_t = k_e",
        read: Read::State(sys::E_LOAD),
        derivative_of: None,
    },
    Computed {
        name: "der(current)",
        vr: vr::DER_CURRENT,
        causality: LOCAL,
        unit: "A/s",
        description: "di/dt = (u - R i - k_e omega)/L",
        read: Read::Der(sys::I),
        derivative_of: Some(vr::CURRENT),
    },
    Computed {
        name: "x_i",
        vr: vr::X_I,
        causality: LOCAL,
        unit: "rad",
        description: "controller integral state (state)",
        read: Read::State(sys::X_I),
        derivative_of: None,
    },
    Computed {
        name: "der(x_i)",
        vr: vr::DER_X_I,
        causality: LOCAL,
        unit: "rad/s",
        description: "d x_i/dt = e + (u - u_unsat)/(k_i T_t) (back-calculation anti-windup)",
        read: Read::Der(sys::X_I),
        derivative_of: Some(vr::X_I),
    },
    Computed {
        name: "P_electrical",
        vr: vr::P_ELECTRICAL,
        causality: LOCAL,
        unit: "W",
        description: "electrical power u i",
        read: Read::Out(|o| o.p_electrical),
        derivative_of: Some(vr::E_ELECTRICAL),
    },
    Computed {
        name: "P_copper",
        vr: vr::P_COPPER,
        causality: LOCAL,
        unit: "W",
        description: "copper loss R i^2",
        read: Read::Out(|o| o.p_copper),
        derivative_of: Some(vr::E_COPPER),
    },
    Computed {
        name: "P_friction",
        vr: vr::P_FRICTION,
        causality: LOCAL,
        unit: "W",
        description: "friction power tau_friction omega",
        read: Read::Out(|o| o.p_friction),
        derivative_of: Some(vr::E_FRICTION),
    },
    Computed {
        name: "P_load",
        vr: vr::P_LOAD,
        causality: LOCAL,
        unit: "W",
        description: "power passed to the load tau_shaft omega",
        read: Read::Out(|o| o.p_load),
        derivative_of: Some(vr::E_LOAD),
    },
    Computed {
        name: "tau_shaft",
        vr: vr::TAU_SHAFT,
        causality: LOCAL,
        unit: "N.m",
        description: "torque passed to the load: tau_load (naive), J_load omega_dot + tau_load_state (loop_free)",
        read: Read::Out(|o| o.tau_shaft),
        derivative_of: None,
    },
    Computed {
        name: "omega_ref_total",
        vr: vr::OMEGA_REF_TOTAL,
        causality: LOCAL,
        unit: "rad/s",
        description: "effective setpoint: the omega_ref input plus the setpoint profile at the current time",
        read: Read::Out(|o| o.omega_ref),
        derivative_of: None,
    },
];

impl DriveFmu {
    fn computed(&mut self, k: usize) -> Result<f64, ModelError> {
        match COMPUTED[k].read {
            Read::Out(f) => Ok(f(&self.out()?)),
            Read::State(i) => self.state_value(i),
            Read::Der(i) => self.derivative(i),
        }
    }
}

/// The GUID of a parameter set: a hash of its JSON and the crate version.
pub fn guid(p: &DriveParams) -> String {
    let json = serde_json::to_string(p).expect("drive parameters serialize");
    crate::fmu::guid_of(&format!("drive-motor {} {json}", env!("CARGO_PKG_VERSION")))
}

fn unit(name: &str, [kg, m, s, a, rad]: [i32; 5]) -> UnitDef {
    UnitDef { name: name.into(), kg, m, s, a, rad, display_units: vec![] }
}

/// A fixed Real parameter read from and written to a field of the drive
/// parameters (through [`DriveFmu::change`], which validates it).
macro_rules! param {
    ($tb:expr, $p:expr, $name:expr, $vr:expr, $unit:expr, $descr:expr, $($f:ident).+) => {
        $tb.push(
            t::real($name, $vr, Causality::Parameter, Variability::Fixed),
            0,
            Access::Real(|m, _| Ok(m.params.$($f).+), Some(|m, _, v| m.change($name, v, |p| p.$($f).+ = v))),
        )
        .start_real($p.$($f).+)
        .unit($unit)
        .initial(Initial::Exact)
        .describe($descr)
    };
}

/// A fixed Real setpoint parameter (one field of [`SetpointVars`]).
macro_rules! setpoint {
    ($tb:expr, $sp:expr, $name:expr, $vr:expr, $unit:expr, $descr:expr, $f:ident) => {
        $tb.push(
            t::real($name, $vr, Causality::Parameter, Variability::Fixed),
            0,
            Access::Real(|m, _| Ok(m.sp.$f), Some(|m, _, v| m.set_setpoint(|s| s.$f = v))),
        )
        .start_real($sp.$f)
        .unit($unit)
        .initial(Initial::Exact)
        .describe($descr)
    };
}

/// An input (continuous Real, start 0).
macro_rules! input {
    ($tb:expr, $name:expr, $vr:expr, $unit:expr, $descr:expr, $f:ident) => {
        $tb.push(
            t::real($name, $vr, Causality::Input, Variability::Continuous),
            0,
            Access::Real(|m, _| Ok(m.inputs.$f), Some(|m, _, v| m.set_input($name, v, |i| i.$f = v))),
        )
        .start_real(0.0)
        .unit($unit)
        .describe($descr)
    };
}

/// The variable table of the drive FMU for a parameter set (its start
/// values and the states' nominals are those of `p`).
pub fn table(p: &DriveParams) -> VariableTable<DriveFmu> {
    use Causality::*;
    use Variability::*;
    let sp = SetpointVars::of(&p.setpoint);
    let mut tb: VariableTable<DriveFmu> = VariableTable::new(ModelInfo {
        model_name: "DriveMotor".into(),
        model_identifier: "DriveMotor".into(),
        guid: guid(p),
        description: "DC motor referred to the hub shaft with a PI speed controller, voltage limit and back-calculation anti-windup (docs/model.md §8)".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        generation_tool: format!("rotating-plate {}", env!("CARGO_PKG_VERSION")),
        variables: vec![],
        units: vec![],
        outputs: vec![],
        derivatives: vec![],
        initial_unknowns: vec![],
        default_experiment: Some((0.0, 10.0, p.rtol, 1e-3)),
        can_get_and_set_fmu_state: true,
        can_serialize_fmu_state: true,
        can_handle_variable_communication_step_size: true,
        model_exchange: true,
        provides_directional_derivative: true,
    });
    input!(
        tb,
        "omega_ref",
        vr::OMEGA_REF,
        "rad/s",
        "speed setpoint, added to the built-in setpoint profile",
        omega_ref
    );
    input!(tb, "u_ff", vr::U_FF, "V", "feed-forward voltage, added to the PI output before the limit", u_ff);
    input!(tb, "tau_load", vr::TAU_LOAD, "N.m", "load torque (coupling = 0, naive)", tau_load);
    input!(
        tb,
        "J_load",
        vr::J_LOAD,
        "kg.m2",
        "load inertia, >= 0 (coupling = 1, loop_free: the plate's J_eff)",
        j_load
    );
    input!(
        tb,
        "tau_load_state",
        vr::TAU_LOAD_STATE,
        "N.m",
        "load state torque (coupling = 1, loop_free: the plate's tau_state)",
        tau_load_state
    );
    let nominals = state_nominals(p);
    for (k, c) in COMPUTED.iter().enumerate() {
        let v = tb.push(t::real(c.name, c.vr, c.causality, Continuous), k, Access::Real(|m, k| m.computed(k), None));
        v.unit(c.unit).describe(c.description);
        if let Read::State(i) = c.read {
            v.nominal(nominals[i]);
        }
        if let Some(s) = c.derivative_of {
            v.derivative_of(s);
        }
    }
    tb.push(
        t::integer("coupling", vr::COUPLING, Parameter, Fixed),
        0,
        Access::Integer(
            |m, _| Ok(if m.params.coupling == Coupling::Naive { 0 } else { 1 }),
            Some(|m, _, v| m.set_coupling(v)),
        ),
    )
    .start_integer(if p.coupling == Coupling::Naive { 0 } else { 1 })
    .initial(Initial::Exact)
    .describe("load coupling: 0 = naive (tau_load), 1 = loop_free (J_load, tau_load_state)");
    param!(tb, p, "motor.R", vr::MOTOR_R, "Ohm", "armature resistance, > 0", motor.r);
    param!(tb, p, "motor.L", vr::MOTOR_L, "H", "armature inductance, > 0", motor.l);
    param!(tb, p, "motor.k_t", vr::MOTOR_K_T, "N.m/A", "torque constant at the hub, > 0", motor.k_t);
    param!(tb, p, "motor.k_e", vr::MOTOR_K_E, "V.s/rad", "back-emf constant at the hub, > 0", motor.k_e);
    param!(tb, p, "motor.J_m", vr::MOTOR_J_M, "kg.m2", "rotor, gearbox and hub inertia, > 0", motor.j_m);
    param!(tb, p, "motor.b", vr::MOTOR_B, "N.m.s/rad", "viscous friction coefficient, >= 0", motor.b);
    param!(tb, p, "motor.tau_c", vr::MOTOR_TAU_C, "N.m", "Coulomb friction torque, >= 0", motor.tau_c);
    param!(
        tb,
        p,
        "motor.omega_s",
        vr::MOTOR_OMEGA_S,
        "rad/s",
        "speed scale of the tanh-smoothed Coulomb friction, > 0",
        motor.omega_s
    );
    param!(tb, p, "controller.k_p", vr::K_P, "V.s/rad", "proportional gain, >= 0", controller.k_p);
    param!(tb, p, "controller.k_i", vr::K_I, "V/rad", "integral gain, >= 0", controller.k_i);
    param!(tb, p, "controller.V_max", vr::V_MAX, "V", "voltage limit, > 0", controller.v_max);
    param!(tb, p, "controller.T_t", vr::T_T, "s", "anti-windup tracking time constant, > 0", controller.t_t);
    tb.push(
        t::boolean("controller.anti_windup", vr::ANTI_WINDUP, Parameter, Fixed),
        0,
        Access::Boolean(
            |m, _| Ok(m.params.controller.anti_windup),
            Some(|m, _, v| m.change("controller.anti_windup", v as i32 as f64, |p| p.controller.anti_windup = v)),
        ),
    )
    .start_boolean(p.controller.anti_windup)
    .initial(Initial::Exact)
    .describe("back-calculation anti-windup on (true) or off");
    tb.push(
        t::integer("setpoint.profile", vr::SETPOINT_PROFILE, Parameter, Fixed),
        0,
        Access::Integer(|m, _| Ok(m.sp.profile), Some(|m, _, v| m.set_profile(v))),
    )
    .start_integer(sp.profile)
    .initial(Initial::Exact)
    .describe(
        "built-in setpoint profile added to omega_ref: 0 none, 1 constant, 2 ramp, 3 spinup (docs/model.md §8.5)",
    );
    setpoint!(tb, sp, "setpoint.omega", vr::SETPOINT_OMEGA, "rad/s", "constant profile: the setpoint", omega);
    setpoint!(tb, sp, "setpoint.t0", vr::SETPOINT_T0, "s", "ramp profile: start of the ramp", t0);
    setpoint!(tb, sp, "setpoint.t1", vr::SETPOINT_T1, "s", "ramp profile: end of the ramp, > setpoint.t0", t1);
    setpoint!(tb, sp, "setpoint.omega1", vr::SETPOINT_OMEGA1, "rad/s", "ramp profile: the speed after t1", omega1);
    setpoint!(tb, sp, "setpoint.omega_s", vr::SETPOINT_OMEGA_S, "rad/s", "spinup profile: the final speed", omega_s);
    tb.push(
        t::real("setpoint.t_ramp", vr::SETPOINT_T_RAMP, Parameter, Fixed),
        0,
        Access::Real(|m, _| Ok(m.sp.t_ramp), Some(|m, _, v| m.set_t_ramp(v))),
    )
    .start_real(sp.t_ramp)
    .unit("s")
    .initial(Initial::Exact)
    .describe("spinup profile: duration of the spin-up, > 0");
    param!(tb, p, "initial.omega", vr::INITIAL_OMEGA, "rad/s", "initial hub speed", initial.omega);
    param!(tb, p, "initial.i", vr::INITIAL_I, "A", "initial armature current", initial.i);
    param!(tb, p, "initial.x_i", vr::INITIAL_X_I, "rad", "initial controller integral state", initial.x_i);
    param!(tb, p, "initial.theta", vr::INITIAL_THETA, "rad", "initial hub angle", initial.theta);
    tb.push(
        t::real("solver.rtol", vr::SOLVER_RTOL, Parameter, Tunable),
        0,
        Access::Real(|m, _| Ok(m.params.rtol), Some(|m, _, v| m.set_rtol(v))),
    )
    .start_real(p.rtol)
    .unit("1")
    .initial(Initial::Exact)
    .describe("relative tolerance of the internal integrator, in (0, 1); a value set here takes precedence over the tolerance of fmi2SetupExperiment");
    tb.push(
        t::real("solver.atol", vr::SOLVER_ATOL, Parameter, Tunable),
        0,
        Access::Real(|m, _| Ok(m.params.atol), Some(|m, _, v| m.set_tolerance(m.params.rtol, v, "solver.atol", v))),
    )
    .start_real(p.atol)
    .unit("1")
    .initial(Initial::Exact)
    .describe("absolute tolerance of the internal integrator (in the unit of each state), > 0");
    tb.push(
        t::integer("solver.max_steps", vr::MAX_STEPS, Parameter, Tunable),
        0,
        Access::Integer(|m, _| Ok(m.max_steps), Some(|m, _, v| m.set_max_steps(v))),
    )
    .start_integer(DEFAULT_MAX_STEPS)
    .initial(Initial::Exact)
    .describe("most internal integrator steps in one fmi2DoStep; a step needing more is refused with fmi2Discard");

    // Dependencies on the knowns: inputs and states, each a partial
    // derivative that is not identically 0 for some value of the parameters
    // (`coupling` may be set by the importer, so the rotor equation lists
    // the load inputs of both couplings; docs/interface.md §5.4, checked by
    // sampling in tests/fmi2_motor.rs).
    use vr::*;
    let load = [CURRENT, OMEGA, TAU_LOAD, J_LOAD, TAU_LOAD_STATE];
    let command = [CURRENT, OMEGA, X_I, OMEGA_REF, U_FF];
    let deps = |v: u32| -> Vec<u32> {
        match v {
            OMEGA_DOT | P_LOAD | TAU_SHAFT => load.to_vec(),
            VOLTAGE | DER_X_I => vec![OMEGA, X_I, OMEGA_REF, U_FF],
            DER_CURRENT | P_ELECTRICAL => command.to_vec(),
            TAU_MOTOR | P_COPPER => vec![CURRENT],
            TAU_FRICTION | P_FRICTION => vec![OMEGA],
            // the states themselves
            s => vec![s],
        }
    };
    let outputs: Vec<Dependency> =
        COMPUTED.iter().filter(|c| c.causality == Output).map(|c| t::depends(c.vr, Some(deps(c.vr)))).collect();
    // in the order of the state vector of drive::system
    let mut derivatives = vec![Dependency { vr: 0, depends_on: None }; sys::DIM];
    for c in COMPUTED {
        if let Some(s) = c.derivative_of {
            let k = COMPUTED.iter().find(|d| d.vr == s).map(|d| d.read);
            if let Some(Read::State(k)) = k {
                derivatives[k] = t::depends(c.vr, Some(deps(c.vr)));
            }
        }
    }
    let initial_unknowns: Vec<Dependency> = COMPUTED
        .iter()
        .filter(|c| c.causality == Output || c.derivative_of.is_some() || c.vr == X_I)
        .map(|c| t::depends(c.vr, None))
        .collect();

    let mut rads = unit("rad/s", [0, 0, -1, 0, 1]);
    rads.display_units.push(DisplayUnit {
        name: "rpm".into(),
        factor: 60.0 / (2.0 * std::f64::consts::PI),
        offset: 0.0,
    });
    let info = tb.info_mut();
    info.units = vec![
        unit("1", [0; 5]),
        unit("s", [0, 0, 1, 0, 0]),
        unit("rad", [0, 0, 0, 0, 1]),
        rads,
        unit("rad/s2", [0, 0, -2, 0, 1]),
        unit("A", [0, 0, 0, 1, 0]),
        unit("A/s", [0, 0, -1, 1, 0]),
        unit("V", [1, 2, -3, -1, 0]),
        unit("Ohm", [1, 2, -3, -2, 0]),
        unit("H", [1, 2, -2, -2, 0]),
        unit("N.m", [1, 2, -2, 0, 0]),
        unit("N.m/A", [1, 2, -2, -1, 0]),
        unit("V.s/rad", [1, 2, -2, -1, -1]),
        unit("V/rad", [1, 2, -3, -1, -1]),
        unit("N.m.s/rad", [1, 2, -1, 0, -1]),
        unit("kg.m2", [1, 2, 0, 0, 0]),
        unit("J", [1, 2, -2, 0, 0]),
        unit("W", [1, 2, -3, 0, 0]),
    ];
    info.outputs = outputs;
    info.derivatives = derivatives;
    info.initial_unknowns = initial_unknowns;
    tb
}

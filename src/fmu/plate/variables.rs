//! The plate's variable table (docs/interface.md §4.3): for every variable its
//! name, value reference, units, causality, variability, start value,
//! description and accessors, in one row ([`table`]). The FMI layer
//! dispatches fmi2Get*/fmi2Set* on it, modelDescription.xml is written from
//! it, and the CSV of `plate simulate` takes its columns from its inputs and
//! outputs ([`io_quantities`], the part of the table both share).
//!
//! One table serves Co-Simulation and Model Exchange. The continuous states
//! are x = [q[1..n]; qd[1..n]]: `qd[i]` is declared the derivative of `q[i]`
//! and the local `der(qd[i])` (vr [`vr::QDD`] + i − 1, m/s2) the derivative
//! of `qd[i]`; ModelStructure/Derivatives lists qd[1..n], der(qd[1..n]) in
//! this order, which is the order of x in fmi2GetContinuousStates.

use super::PlateFmu;
use crate::config::{Config, Drive, Level};
use crate::model::{OutputGroups, Outputs};
use fmi2_layer::model::{
    Causality, Dependency, DisplayUnit, Initial, ModelInfo, UnitDef, VarKind, Variability, Variable,
};
use fmi2_layer::table::{self as t, Access, VariableTable};

/// Value references (Real unless noted).
pub mod vr {
    pub const OMEGA: u32 = 1;
    pub const OMEGA_DOT: u32 = 2;
    /// Input with `hub.drive = "torque"` (docs/model.md §5.10).
    pub const TAU_DRIVE: u32 = 3;
    pub const HUB_J_ROTOR: u32 = 22;
    pub const OMEGA_START: u32 = 23;
    pub const PLATE_A: u32 = 10;
    pub const PLATE_B: u32 = 11;
    pub const PLATE_H: u32 = 12;
    pub const MATERIAL_E: u32 = 13;
    pub const MATERIAL_NU: u32 = 14;
    pub const MATERIAL_RHO: u32 = 15;
    pub const HUB_R: u32 = 16;
    pub const HUB_THETA: u32 = 17;
    pub const DAMPING_ALPHA: u32 = 18;
    pub const DAMPING_BETA: u32 = 19;
    pub const SOLVER_RTOL: u32 = 20;
    pub const SOLVER_ATOL: u32 = 21;
    pub const W_PROBE: u32 = 30;
    pub const TAU_HUB: u32 = 31;
    pub const J_EFF: u32 = 32;
    pub const TAU_STATE: u32 = 33;
    pub const E_KINETIC: u32 = 34;
    pub const E_STRAIN: u32 = 35;
    pub const E_JACOBI: u32 = 36;
    pub const H_AXIS: u32 = 37;
    pub const J_AXIS: u32 = 38;
    /// `q[i]` = Q + i − 1, and likewise.
    pub const Q: u32 = 100_000;
    pub const QD: u32 = 200_000;
    pub const Q_START: u32 = 300_000;
    pub const QD_START: u32 = 400_000;
    /// `der(qd[i])` = QDD + i − 1 (local: the modal accelerations).
    pub const QDD: u32 = 500_000;
    // Value references are unique across types (ModelStructure names a
    // variable by its value reference alone).
    /// Integer.
    pub const N_STATES: u32 = 50;
    pub const N_TRANSVERSE_X: u32 = 51;
    pub const N_TRANSVERSE_Y: u32 = 52;
    pub const N_INPLANE_X: u32 = 53;
    pub const N_INPLANE_Y: u32 = 54;
    pub const MAX_STEPS: u32 = 55;
    /// String.
    pub const LEVEL: u32 = 60;
    pub const BOUNDARY: u32 = 61;
    pub const INPLANE: u32 = 62;
    pub const METHOD: u32 = 63;
    /// Boolean.
    pub const ROTARY_INERTIA: u32 = 70;
}

/// Default bound on the internal steps of one fmi2DoStep.
pub const DEFAULT_MAX_STEPS: i32 = 100_000;

/// One scalar output (after q and qd): name, value reference, unit,
/// description, the output group that computes it and how to read it.
pub struct ScalarOutput {
    pub name: &'static str,
    pub vr: u32,
    pub unit: &'static str,
    pub description: &'static str,
    pub group: OutputGroups,
    pub read: fn(&Outputs) -> f64,
}

/// The scalar outputs, in table and CSV order.
pub const SCALAR_OUTPUTS: &[ScalarOutput] = &[
    ScalarOutput {
        name: "w_probe",
        vr: vr::W_PROBE,
        unit: "m",
        description: "transverse deflection w3 at the probe point",
        group: OutputGroups::PROBE,
        read: |o| o.w_probe,
    },
    ScalarOutput {
        name: "tau_hub",
        vr: vr::TAU_HUB,
        unit: "N.m",
        description: "torque the hub applies about its axis, tau = dH/dt (at condensed levels terms in the derivative of omega_dot are dropped)",
        group: OutputGroups::TORQUE,
        read: |o| o.tau_hub,
    },
    ScalarOutput {
        name: "J_eff",
        vr: vr::J_EFF,
        unit: "kg.m2",
        description: "d tau_hub / d omega_dot at the current state",
        group: OutputGroups::J_EFF,
        read: |o| o.j_eff,
    },
    ScalarOutput {
        name: "tau_state",
        vr: vr::TAU_STATE,
        unit: "N.m",
        description: "tau_hub - J_eff * omega_dot (at condensed levels it keeps small terms in omega_dot^2, docs/model.md §5.5)",
        group: OutputGroups::J_EFF,
        read: |o| o.tau_state,
    },
    ScalarOutput {
        name: "energy.kinetic",
        vr: vr::E_KINETIC,
        unit: "J",
        description: "relative kinetic energy T2 of the modelled inertia",
        group: OutputGroups::ENERGIES,
        read: |o| o.kinetic,
    },
    ScalarOutput {
        name: "energy.strain",
        vr: vr::E_STRAIN,
        unit: "J",
        description: "strain energy U_b + U_m",
        group: OutputGroups::ENERGIES,
        read: |o| o.strain,
    },
    ScalarOutput {
        name: "energy.jacobi",
        vr: vr::E_JACOBI,
        unit: "J",
        description: "Jacobi integral T2 - T0 + U_b + U_m (constant -omega^2 J0/2 omitted); conserved at constant omega without damping",
        group: OutputGroups::ENERGIES,
        read: |o| o.jacobi,
    },
    ScalarOutput {
        name: "angular_momentum",
        vr: vr::H_AXIS,
        unit: "kg.m2/s",
        description: "angular momentum of the plate about the axis H",
        group: OutputGroups::TORQUE,
        read: |o| o.h_axis,
    },
    ScalarOutput {
        name: "J_axis",
        vr: vr::J_AXIS,
        unit: "kg.m2",
        description: "inertia of the deformed plate about the axis J(q)",
        group: OutputGroups::TORQUE,
        read: |o| o.j_axis,
    },
];

/// What an input or output reads (for the FMU's getters and the CSV alike).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    Omega,
    OmegaDot,
    /// q[i + 1].
    Q(usize),
    /// qd[i + 1].
    Qd(usize),
    /// [`SCALAR_OUTPUTS`]`[k]`.
    Scalar(usize),
}

impl Quantity {
    /// The value at a sample (t, ω, ω̇, q, q̇, outputs).
    pub fn of(self, omega: f64, omega_dot: f64, q: &[f64], qd: &[f64], o: &Outputs) -> f64 {
        match self {
            Quantity::Omega => omega,
            Quantity::OmegaDot => omega_dot,
            Quantity::Q(i) => q[i],
            Quantity::Qd(i) => qd[i],
            Quantity::Scalar(k) => (SCALAR_OUTPUTS[k].read)(o),
        }
    }
    /// The output group needed to read it.
    pub fn group(self) -> OutputGroups {
        match self {
            Quantity::Scalar(k) => SCALAR_OUTPUTS[k].group,
            _ => OutputGroups::NONE,
        }
    }
}

impl Quantity {
    /// Its variable's name.
    pub fn name(self) -> String {
        match self {
            Quantity::Omega => "omega".into(),
            Quantity::OmegaDot => "omega_dot".into(),
            Quantity::Q(i) => format!("q[{}]", i + 1),
            Quantity::Qd(i) => format!("qd[{}]", i + 1),
            Quantity::Scalar(k) => SCALAR_OUTPUTS[k].name.into(),
        }
    }
    /// Its variable's value reference.
    pub fn vr(self) -> u32 {
        match self {
            Quantity::Omega => vr::OMEGA,
            Quantity::OmegaDot => vr::OMEGA_DOT,
            Quantity::Q(i) => vr::Q + i as u32,
            Quantity::Qd(i) => vr::QD + i as u32,
            Quantity::Scalar(k) => SCALAR_OUTPUTS[k].vr,
        }
    }
    /// Its variable's unit.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Omega => "rad/s",
            Quantity::OmegaDot => "rad/s2",
            Quantity::Q(_) => "m",
            Quantity::Qd(_) => "m/s",
            Quantity::Scalar(k) => SCALAR_OUTPUTS[k].unit,
        }
    }
    pub fn is_input(self) -> bool {
        matches!(self, Quantity::Omega | Quantity::OmegaDot)
    }
}

/// The inputs and outputs for `nd` modal coordinates, in table and CSV
/// order: omega, omega_dot, q[1..nd], qd[1..nd], the scalar outputs.
pub fn io_quantities(nd: usize) -> impl Iterator<Item = Quantity> {
    [Quantity::Omega, Quantity::OmegaDot]
        .into_iter()
        .chain((0..nd).map(Quantity::Q))
        .chain((0..nd).map(Quantity::Qd))
        .chain((0..SCALAR_OUTPUTS.len()).map(Quantity::Scalar))
}

/// CSV header of `plate simulate`: t, then every input and output of the
/// table ([`io_quantities`]).
pub fn csv_header(nd: usize) -> Vec<String> {
    std::iter::once("t".to_string()).chain(io_quantities(nd).map(Quantity::name)).collect()
}

/// Columns of `plate simulate --outputs SPEC`: `spec` is `all` or a
/// comma-separated list of names of [`csv_header`] (`q` and `qd` stand for
/// all modal coordinates or rates). Returns the indices into the header in
/// header order, always starting with `t`, and the output groups they need.
pub fn csv_columns(nd: usize, spec: &str) -> Result<(Vec<usize>, OutputGroups), String> {
    let quantities: Vec<Quantity> = io_quantities(nd).collect();
    let header = csv_header(nd);
    if spec.trim() == "all" {
        return Ok(((0..header.len()).collect(), OutputGroups::ALL));
    }
    let mut pick = vec![false; header.len()];
    pick[0] = true;
    let mut groups = OutputGroups::NONE;
    for name in spec.split(',').map(str::trim) {
        let hit: Vec<usize> = match name {
            "q" => (3..3 + nd).collect(),
            "qd" => (3 + nd..3 + 2 * nd).collect(),
            _ => header.iter().position(|h| h == name).into_iter().collect(),
        };
        if hit.is_empty() && !(name == "q" || name == "qd") {
            return Err(format!(
                "--outputs: unknown column `{name}` (allowed: all, q, qd, omega, omega_dot, q[1..{nd}], qd[1..{nd}], {})",
                SCALAR_OUTPUTS.iter().map(|o| o.name).collect::<Vec<_>>().join(", ")
            ));
        }
        for i in hit {
            pick[i] = true;
            if i > 0 {
                groups = groups | quantities[i - 1].group();
            }
        }
    }
    Ok(((0..header.len()).filter(|&i| pick[i]).collect(), groups))
}

/// One CSV row matching [`csv_header`].
pub fn csv_row(t: f64, omega: f64, omega_dot: f64, q: &[f64], qd: &[f64], o: &Outputs, out: &mut Vec<f64>) {
    out.clear();
    out.push(t);
    out.extend(io_quantities(q.len()).map(|x| x.of(omega, omega_dot, q, qd, o)));
}

fn unit(name: &str, kg: i32, m: i32, s: i32, rad: i32) -> UnitDef {
    UnitDef { name: name.into(), kg, m, s, a: 0, rad, display_units: vec![] }
}

fn real(
    name: &str,
    vr: u32,
    causality: Causality,
    variability: Variability,
    start: Option<f64>,
    unit: &str,
    description: &str,
) -> Variable {
    let initial = match (causality, variability) {
        (Causality::Parameter, _) => Some(Initial::Exact),
        (Causality::Local, Variability::Constant) => Some(Initial::Exact),
        (Causality::Output, _) => Some(Initial::Calculated),
        _ => None,
    };
    Variable {
        name: name.into(),
        vr,
        kind: VarKind::Real {
            start,
            unit: if unit.is_empty() { None } else { Some(unit.into()) },
            display_unit: if unit == "rad/s" { Some("rpm".into()) } else { None },
            nominal: None,
        },
        causality,
        variability,
        initial,
        description: description.into(),
        derivative: None,
    }
}

/// Modal coordinate i (0-based) as text for descriptions.
fn modal_description(labels: &[String], level: Level, i: usize) -> String {
    let field = if labels[i].starts_with("w1") {
        "in-plane w1"
    } else if labels[i].starts_with("w2") {
        "in-plane w2"
    } else {
        "transverse w3"
    };
    format!(
        "{field} basis function {} (x index first); order: {}",
        &labels[i][2..],
        if level == Level::Full {
            "transverse modes (x index fastest), then w1, then w2"
        } else {
            "transverse modes, x index fastest"
        }
    )
}

/// The GUID of a configuration: a hash of its canonical text and the crate
/// version (any change of either changes it).
pub fn guid(cfg: &Config) -> String {
    let named = cfg.clone().with_atol_named();
    crate::fmu::guid_of(&format!("rotating-plate {} {}", env!("CARGO_PKG_VERSION"), named.canonical()))
}

/// Everything modelDescription.xml says about the plate FMU for a
/// configuration (the descriptions of [`table`]).
pub fn model_info(cfg: &Config, labels: &[String]) -> ModelInfo {
    table(cfg, labels).info().clone()
}

/// Give the states `q[i]`, `qd[i]` of a table the nominals `x` (of x = [q; q̇],
/// as [`crate::model::Plate::state_nominals`] computes them).
pub fn set_nominals(table: &mut VariableTable<PlateFmu>, x: &[f64]) {
    let nd = x.len() / 2;
    let info = table.info_mut();
    for v in info.variables.iter_mut() {
        let i = match v.vr {
            r if (vr::Q..vr::Q + nd as u32).contains(&r) => (r - vr::Q) as usize,
            r if (vr::QD..vr::QD + nd as u32).contains(&r) => nd + (r - vr::QD) as usize,
            _ => continue,
        };
        v.nominal(x[i]);
    }
}

/// A Real parameter read from and written to a field of the configuration
/// (through [`PlateFmu::change`], which validates and applies it).
macro_rules! config_real {
    ($t:expr, $cfg:expr, $name:expr, $vr:expr, $var:expr, $unit:expr, $descr:expr, $($f:ident).+) => {
        $t.push(
            real($name, $vr, Causality::Parameter, $var, Some($cfg.$($f).+), $unit, $descr),
            0,
            Access::Real(|m, _| Ok(m.cfg.$($f).+), Some(|m, _, v| m.change(|c| c.$($f).+ = v))),
        )
    };
}

/// The variable table of the plate FMU for a configuration: descriptions and
/// accessors. `labels` are the modal labels of [`crate::model::Plate::labels`].
pub fn table(cfg: &Config, labels: &[String]) -> VariableTable<PlateFmu> {
    use Causality::*;
    use Variability::*;
    let nd = labels.len();
    let c = cfg;
    let mut tb: VariableTable<PlateFmu> = VariableTable::new(ModelInfo {
        model_name: "RotatingPlate".into(),
        model_identifier: "RotatingPlate".into(),
        guid: guid(cfg),
        description: format!(
            "Thin plate spun by a hub (docs/model.md): {} plate, in-plane {}, level {}, {}x{} transverse modes",
            c.boundary.name(),
            c.inplane().name(),
            c.level.name(),
            c.modes.transverse[0],
            c.modes.transverse[1]
        ),
        version: env!("CARGO_PKG_VERSION").into(),
        generation_tool: format!("rotating-plate {}", env!("CARGO_PKG_VERSION")),
        variables: vec![],
        units: vec![],
        outputs: vec![],
        derivatives: vec![],
        initial_unknowns: vec![],
        default_experiment: Some((0.0, 30.0, c.rtol(), 1e-3)),
        can_get_and_set_fmu_state: true,
        can_serialize_fmu_state: true,
        can_handle_variable_communication_step_size: true,
        model_exchange: true,
        provides_directional_derivative: true,
    });
    let torque = c.hub.drive == Drive::Torque;
    if torque {
        // docs/model.md §5.10: the drive torque in, the hub speed a state
        tb.push(
            real(
                "tau_drive",
                vr::TAU_DRIVE,
                Input,
                Continuous,
                Some(0.0),
                "N.m",
                "drive torque on the hub about its axis (held between communication points)",
            ),
            0,
            Access::Real(|m, _| Ok(m.tau_drive), Some(|m, _, v| m.set_tau_drive(v))),
        );
        tb.push(
            real(
                "omega",
                vr::OMEGA,
                Output,
                Continuous,
                None,
                "rad/s",
                "hub angular velocity (a state: J_rotor omega_dot + tau_hub = tau_drive)",
            ),
            0,
            Access::Real(|m, _| m.hub_omega(), None),
        );
        tb.push(
            real(
                "omega_dot",
                vr::OMEGA_DOT,
                Output,
                Continuous,
                None,
                "rad/s2",
                "hub angular acceleration from the hub equation J_rotor omega_dot + tau_hub = tau_drive",
            ),
            0,
            Access::Real(|m, _| m.hub_omega_dot(), None),
        )
        .derivative_of(vr::OMEGA);
    } else {
        tb.push(
            real("omega", vr::OMEGA, Input, Continuous, Some(0.0), "rad/s", "hub angular velocity"),
            0,
            Access::Real(|m, _| Ok(m.omega), Some(|m, _, v| m.set_input(Some(v), None))),
        );
        tb.push(
            real(
                "omega_dot",
                vr::OMEGA_DOT,
                Input,
                Continuous,
                Some(0.0),
                "rad/s2",
                "hub angular acceleration; between communication points omega = omega_k + omega_dot_k (t - t_k), omega_dot held",
            ),
            0,
            Access::Real(|m, _| Ok(m.omega_dot), Some(|m, _, v| m.set_input(None, Some(v)))),
        );
    }
    config_real!(tb, c, "plate.a", vr::PLATE_A, Fixed, "m", "radial side a", plate.a);
    config_real!(tb, c, "plate.b", vr::PLATE_B, Fixed, "m", "transverse side b", plate.b);
    config_real!(tb, c, "plate.h", vr::PLATE_H, Fixed, "m", "thickness h", plate.h);
    config_real!(tb, c, "material.E", vr::MATERIAL_E, Fixed, "Pa", "Young's modulus", material.e);
    config_real!(tb, c, "material.nu", vr::MATERIAL_NU, Fixed, "1", "Poisson's ratio, in (-1, 0.5)", material.nu);
    config_real!(tb, c, "material.rho", vr::MATERIAL_RHO, Fixed, "kg/m3", "density", material.rho);
    config_real!(tb, c, "hub.R", vr::HUB_R, Fixed, "m", "hub radius (root offset from the axis)", hub.r);
    config_real!(
        tb,
        c,
        "hub.theta",
        vr::HUB_THETA,
        Fixed,
        "rad",
        "axis angle: axis n = (0, cos theta, sin theta) in the plate frame",
        hub.theta
    );
    if torque {
        config_real!(
            tb,
            c,
            "hub.J_rotor",
            vr::HUB_J_ROTOR,
            Fixed,
            "kg.m2",
            "inertia about the axis of the rotor and hub on the plate's side of the shaft",
            hub.j_rotor
        );
        config_real!(tb, c, "omega_start", vr::OMEGA_START, Fixed, "rad/s", "initial hub speed", initial.omega);
    }
    config_real!(tb, c, "damping.alpha", vr::DAMPING_ALPHA, Tunable, "1/s", "Rayleigh mass coefficient", damping.alpha);
    config_real!(tb, c, "damping.beta", vr::DAMPING_BETA, Tunable, "s", "Rayleigh stiffness coefficient", damping.beta);
    tb.push(
        real(
            "solver.rtol",
            vr::SOLVER_RTOL,
            Parameter,
            Tunable,
            Some(c.rtol()),
            "1",
            "relative tolerance of the internal integrator; a value set here takes precedence over the tolerance of fmi2SetupExperiment",
        ),
        0,
        Access::Real(|m, _| Ok(m.cfg.rtol()), Some(|m, _, v| m.set_rtol(v))),
    );
    tb.push(
        real(
            "solver.atol",
            vr::SOLVER_ATOL,
            Parameter,
            Tunable,
            Some(c.atol()),
            "1",
            "absolute tolerance of the internal integrator (on q in m and qd in m/s); start: the configuration's, 5e-11 times its plate.h where it names none",
        ),
        0,
        Access::Real(|m, _| Ok(m.cfg.atol()), Some(|m, _, v| m.change(|c| c.solver.atol = Some(v)))),
    );
    for i in 0..nd {
        let d = modal_description(labels, c.level, i);
        let q0 = c.initial.q.get(i).copied().unwrap_or(0.0);
        let qd0 = c.initial.qd.get(i).copied().unwrap_or(0.0);
        tb.push(
            real(
                &format!("q_start[{}]", i + 1),
                vr::Q_START + i as u32,
                Parameter,
                Fixed,
                Some(q0),
                "m",
                &format!("initial value of q[{}]: {d}", i + 1),
            ),
            i,
            Access::Real(
                |m, i| Ok(m.cfg.initial.q.get(i).copied().unwrap_or(0.0)),
                Some(|m, i, v| {
                    let nd = m.nd();
                    m.change(|c| {
                        c.initial.q.resize(nd, 0.0);
                        c.initial.q[i] = v
                    })
                }),
            ),
        );
        tb.push(
            real(
                &format!("qd_start[{}]", i + 1),
                vr::QD_START + i as u32,
                Parameter,
                Fixed,
                Some(qd0),
                "m/s",
                &format!("initial value of qd[{}]", i + 1),
            ),
            i,
            Access::Real(
                |m, i| Ok(m.cfg.initial.qd.get(i).copied().unwrap_or(0.0)),
                Some(|m, i, v| {
                    let nd = m.nd();
                    m.change(|c| {
                        c.initial.qd.resize(nd, 0.0);
                        c.initial.qd[i] = v
                    })
                }),
            ),
        );
    }
    for i in 0..nd {
        let d = modal_description(labels, c.level, i);
        tb.push(
            real(
                &format!("q[{}]", i + 1),
                vr::Q + i as u32,
                Output,
                Continuous,
                None,
                "m",
                &format!("modal coordinate: {d}"),
            ),
            i,
            Access::Real(|m, i| Ok(m.state()?.0[i]), None),
        );
    }
    for i in 0..nd {
        tb.push(
            real(
                &format!("qd[{}]", i + 1),
                vr::QD + i as u32,
                Output,
                Continuous,
                None,
                "m/s",
                &format!("rate of q[{}]", i + 1),
            ),
            i,
            Access::Real(|m, i| Ok(m.state()?.1[i]), None),
        )
        .derivative_of(vr::Q + i as u32);
    }
    for i in 0..nd {
        tb.push(
            real(
                &format!("der(qd[{}])", i + 1),
                vr::QDD + i as u32,
                Local,
                Continuous,
                None,
                "m/s2",
                &format!("modal acceleration, d qd[{}] / dt at the current state and inputs (omega, omega_dot)", i + 1),
            ),
            i,
            Access::Real(|m, i| m.acceleration(i), None),
        )
        .initial(Initial::Calculated)
        .derivative_of(vr::QD + i as u32);
    }
    for (k, o) in SCALAR_OUTPUTS.iter().enumerate() {
        tb.push(
            real(o.name, o.vr, Output, Continuous, None, o.unit, o.description),
            k,
            Access::Real(|m, k| m.scalar_output(k), None),
        );
    }
    let int_const = |name: &str, r: u32, val: usize, d: &str| {
        let mut v = t::integer(name, r, Local, Constant);
        v.start_integer(val as i32).initial(Initial::Exact).describe(d);
        v
    };
    let [ix, iy] = c.inplane_modes();
    tb.push(int_const("structure.n_states", vr::N_STATES, nd, "number of modal coordinates q"), 0, Access::Start);
    tb.push(
        int_const("structure.transverse_x", vr::N_TRANSVERSE_X, c.modes.transverse[0], "transverse modes along x"),
        0,
        Access::Start,
    );
    tb.push(
        int_const("structure.transverse_y", vr::N_TRANSVERSE_Y, c.modes.transverse[1], "transverse modes along y"),
        0,
        Access::Start,
    );
    tb.push(int_const("structure.inplane_x", vr::N_INPLANE_X, ix, "in-plane modes along x"), 0, Access::Start);
    tb.push(int_const("structure.inplane_y", vr::N_INPLANE_Y, iy, "in-plane modes along y"), 0, Access::Start);
    tb.push(
        t::integer("solver.max_steps", vr::MAX_STEPS, Parameter, Tunable),
        0,
        Access::Integer(|m, _| Ok(m.max_steps), Some(|m, _, v| m.set_max_steps(v))),
    )
    .start_integer(DEFAULT_MAX_STEPS)
    .initial(Initial::Exact)
    .describe("most internal integrator steps in one fmi2DoStep; a step needing more is refused with fmi2Discard");
    let str_const = |name: &str, r: u32, val: &str, d: &str| {
        let mut v = t::string(name, r, Local, Constant);
        v.start_string(val).initial(Initial::Exact).describe(d);
        v
    };
    tb.push(str_const("structure.level", vr::LEVEL, c.level.name(), "model level"), 0, Access::Start);
    tb.push(
        str_const("structure.boundary", vr::BOUNDARY, c.boundary.name(), "transverse boundary case"),
        0,
        Access::Start,
    );
    tb.push(
        str_const("structure.inplane", vr::INPLANE, c.inplane().name(), "in-plane boundary condition"),
        0,
        Access::Start,
    );
    let method = crate::simulation::method_label_of(c);
    tb.push(str_const("structure.method", vr::METHOD, method, "integration method in use"), 0, Access::Start);
    let mut ri = t::boolean("structure.rotary_inertia", vr::ROTARY_INERTIA, Local, Constant);
    ri.start_boolean(c.rotary_inertia)
        .initial(Initial::Exact)
        .describe("rotary inertia of the thickness fibres included");
    tb.push(ri, 0, Access::Start);

    // Dependencies of the outputs on the knowns: the inputs (direct
    // feedthrough) and the continuous states, exactly the partial
    // derivatives that are not identically 0 (docs/interface.md §4.4; checked
    // by sampling in tests/fmi2_plate_directional.rs). q[i] and qd[i] are
    // states themselves. They are first written for the speed drive, over
    // q, qd, omega and omega_dot; with the torque drive (docs/model.md §5.10)
    // omega is a state (the same value reference) and omega_dot follows from
    // the hub equation, which involves every state and tau_drive (at level
    // rigid, omega_dot = tau_drive / (J_rotor + J0), tau_drive alone), so a
    // dependency on omega_dot becomes one on those.
    let condensed = matches!(c.level, Level::Stiffened | Level::Averaged | Level::Nonlinear);
    let rigid = c.level == Level::Rigid;
    let q_states: Vec<u32> = (0..nd as u32).map(|i| vr::Q + i).collect();
    let qd_states: Vec<u32> = (0..nd as u32).map(|i| vr::QD + i).collect();
    let transverse_states: Vec<u32> =
        (0..nd).filter(|&i| labels[i].starts_with("w3")).map(|i| vr::Q + i as u32).collect();
    let plate_states: Vec<u32> = q_states.iter().chain(&qd_states).copied().collect();
    let all_states: Vec<u32> = plate_states.iter().copied().chain(torque.then_some(vr::OMEGA)).collect();
    // what omega_dot stands for among the knowns
    let omega_dot_knowns: Vec<u32> = match (torque, rigid) {
        (false, _) => vec![vr::OMEGA_DOT],
        (true, true) => vec![vr::TAU_DRIVE],
        (true, false) => all_states.iter().copied().chain([vr::TAU_DRIVE]).collect(),
    };
    // a speed-drive dependency list as knowns of this configuration, sorted
    let knowns_of = |speed: &[u32]| -> Vec<u32> {
        let mut k: Vec<u32> = Vec::new();
        for &r in speed {
            if r == vr::OMEGA_DOT {
                k.extend(&omega_dot_knowns);
            } else {
                k.push(r);
            }
        }
        // q, qd, then omega, omega_dot, tau_drive
        k.sort_by_key(|&r| match r {
            vr::OMEGA => (2, r),
            vr::OMEGA_DOT => (3, r),
            vr::TAU_DRIVE => (4, r),
            _ => (u32::from(r >= vr::QD), r),
        });
        k.dedup();
        k
    };
    let mut outputs: Vec<Dependency> = (0..nd as u32)
        .flat_map(|i| [vr::Q + i, vr::QD + i])
        .map(|r| Dependency { vr: r, depends_on: Some(vec![r]) })
        .collect();
    outputs.sort_by_key(|d| if d.vr >= vr::QD { (1, d.vr) } else { (0, d.vr) });
    if torque {
        outputs.insert(0, Dependency { vr: vr::OMEGA, depends_on: Some(vec![vr::OMEGA]) });
        outputs.insert(1, Dependency { vr: vr::OMEGA_DOT, depends_on: Some(knowns_of(&[vr::OMEGA_DOT])) });
    }
    let (w, wd) = (vr::OMEGA, vr::OMEGA_DOT);
    for o in SCALAR_OUTPUTS {
        // over q, qd, omega, omega_dot (speed drive): at rigid tau = J0
        // omega_dot, H = omega J0, J_eff = J_axis = J0 and the energies 0;
        // T2 = qd' M qd / 2; J(q) and U_b + U_m (non-condensed) have no qd
        // and no rates; at linear and full J_eff = J - c' M^-1 c has no qd
        // and no rates and tau_state = tau - J_eff omega_dot no omega_dot
        let speed: Vec<u32> = match o.name {
            _ if rigid => match o.name {
                "tau_hub" => vec![wd],
                "angular_momentum" => vec![w],
                _ => vec![],
            },
            // averaged: the outputs carry the waveform (docs/model.md
            // §4.12), a function of q and qd, so the probe, T2 and U see
            // both (J(q) does not move with qd: measured by the
            // directional-derivative test)
            "w_probe" | "energy.kinetic" if c.level == Level::Averaged => plate_states.clone(),
            "energy.strain" if c.level == Level::Averaged => plate_states.iter().copied().chain([w]).collect(),
            "w_probe" => transverse_states.clone(),
            "energy.kinetic" => qd_states.clone(),
            "energy.strain" | "J_axis" | "J_eff" if !condensed => q_states.clone(),
            "tau_state" | "energy.jacobi" | "angular_momentum" if !condensed => {
                plate_states.iter().copied().chain([w]).collect()
            }
            // condensed levels: the in-plane field is condensed on q and ω²
            // only, as there is no Euler load in the plane (f_e has only
            // transverse rows, docs/model.md §3: at stiffened a_e = 0), so
            // the energies and J_axis, which see ω̇ only through it, do not
            // depend on omega_dot (nor does
            // H = ω J + cᵀ q̇a, whose ω̇ entry of c is 0 with it)
            "energy.strain" | "J_axis" if condensed => q_states.iter().copied().chain([w]).collect(),
            "energy.jacobi" | "angular_momentum" if condensed => plate_states.iter().copied().chain([w]).collect(),
            // and J_eff (docs/model.md §5.5, Plate::j_eff_stiffened) sees qd
            // and ω̇ only through C and G at the omega_dot index, 0 too
            "J_eff" if c.level == Level::Stiffened => q_states.iter().copied().chain([w]).collect(),
            // averaged: the slope in omega_dot of the averaged terms in q̈
            // goes through ω_k(ω̇) and the amplitudes, so qd and omega_dot
            // (0 where the Euler terms' Rayleigh quotients e_k are)
            "J_eff" if c.level == Level::Averaged => plate_states.iter().copied().chain([w, wd]).collect(),
            // nonlinear: the slope of τ in ω̇ (5-point stencil) has no qd
            // (τ is affine in qd there, its qd part cancels in the slope)
            "J_eff" if condensed => q_states.iter().copied().chain([w, wd]).collect(),
            // tau_hub; and at the condensed levels (the in-plane response
            // condensed on q, omega^2 and omega_dot) every output but the
            // probe and T2
            _ => plate_states.iter().copied().chain([w, wd]).collect(),
        };
        outputs.push(Dependency { vr: o.vr, depends_on: Some(knowns_of(&speed)) });
    }
    // State derivatives, in the order of x = [q; qd] (and omega with the
    // torque drive): der(q[i]) = qd[i] (itself a state), der(qd[i]) = the
    // accelerations of Plate::accel, which depend on every state and on
    // both hub rates; der(omega) = omega_dot.
    let accel: Vec<u32> = plate_states.iter().copied().chain([w, wd]).collect();
    let mut derivatives: Vec<Dependency> =
        (0..nd as u32).map(|i| Dependency { vr: vr::QD + i, depends_on: Some(vec![vr::QD + i]) }).collect();
    derivatives.extend((0..nd as u32).map(|i| Dependency { vr: vr::QDD + i, depends_on: Some(knowns_of(&accel)) }));
    if torque {
        derivatives.push(Dependency { vr: vr::OMEGA_DOT, depends_on: Some(knowns_of(&[vr::OMEGA_DOT])) });
    }
    let mut initial_unknowns: Vec<Dependency> =
        outputs.iter().map(|d| Dependency { vr: d.vr, depends_on: None }).collect();
    initial_unknowns.extend((0..nd as u32).map(|i| Dependency { vr: vr::QDD + i, depends_on: None }));

    let mut rads = unit("rad/s", 0, 0, -1, 1);
    rads.display_units.push(DisplayUnit {
        name: "rpm".into(),
        factor: 60.0 / (2.0 * std::f64::consts::PI),
        offset: 0.0,
    });
    let units = vec![
        unit("1", 0, 0, 0, 0),
        unit("m", 0, 1, 0, 0),
        unit("m/s", 0, 1, -1, 0),
        unit("m/s2", 0, 1, -2, 0),
        unit("rad", 0, 0, 0, 1),
        rads,
        unit("rad/s2", 0, 0, -2, 1),
        unit("Pa", 1, -1, -2, 0),
        unit("kg/m3", 1, -3, 0, 0),
        unit("1/s", 0, 0, -1, 0),
        unit("s", 0, 0, 1, 0),
        unit("N.m", 1, 2, -2, 0),
        unit("kg.m2", 1, 2, 0, 0),
        unit("kg.m2/s", 1, 2, -1, 0),
        unit("J", 1, 2, -2, 0),
    ];
    let info = tb.info_mut();
    info.units = units;
    info.outputs = outputs;
    info.derivatives = derivatives;
    info.initial_unknowns = initial_unknowns;
    tb
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_columns_select_and_need_groups() {
        let h = csv_header(2);
        let names = |c: &[usize]| c.iter().map(|&i| h[i].as_str()).collect::<Vec<_>>().join(",");
        let (c, g) = csv_columns(2, "all").unwrap();
        assert_eq!(c.len(), h.len());
        assert_eq!(g, OutputGroups::ALL);
        let (c, g) = csv_columns(2, "w_probe").unwrap();
        assert_eq!(names(&c), "t,w_probe");
        assert_eq!(g, OutputGroups::PROBE);
        let (c, g) = csv_columns(2, "tau_state, q,omega").unwrap();
        assert_eq!(names(&c), "t,omega,q[1],q[2],tau_state");
        assert!(
            g.contains(OutputGroups::J_EFF) && !g.contains(OutputGroups::ENERGIES) && !g.contains(OutputGroups::PROBE)
        );
        let (c, g) = csv_columns(2, "qd[2],energy.jacobi").unwrap();
        assert_eq!(names(&c), "t,qd[2],energy.jacobi");
        assert_eq!(g, OutputGroups::ENERGIES);
        for bad in ["q[3]", "w", "", "w_probe,,q"] {
            let e = csv_columns(2, bad).unwrap_err();
            assert!(e.contains("unknown column"), "{bad}: {e}");
        }
    }
}

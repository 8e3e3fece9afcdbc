//! A small model to test the FMI layer without the plate: a (damped)
//! harmonic oscillator `x'' = F − 2ζω₀x' − ω₀²x`, RK4 with `substeps` steps
//! per communication step, compiled only into the layer's integration tests,
//! which drive the generic layer with it.
//!
//! Value references are globally unique (Real 0.., Integer 100.., Boolean
//! 200, String 300), as [`Dependency`] refers to variables by vr only.
//!
//! Test hooks: a step with `h > max_step` is discarded; `|F| > 1e9` makes the
//! step fail with an error; `1e6 < |F| <= 1e9` makes it a terminating
//! discard; `F == 666` panics inside `do_step`. If the
//! resources folder holds `label.txt`, its content is the start of `label`.
//!
//! Two types: [`Oscillator`] is Co-Simulation only; [`OscillatorMe`] (GUID
//! [`GUID_ME`]) also supports Model Exchange, with the continuous states
//! x = [x, v] (`v` is declared the derivative of `x`, the local `der(v)` the
//! derivative of `v`). Its ME hooks: `F == 666` panics inside
//! fmi2GetDerivatives, `|F| > 1e9` makes it fail with an error, `|x| > 1e6`
//! makes it discard. [`OscillatorMe`] provides directional derivatives
//! (exact: ∂x/∂x = ∂v/∂v = 1, ∂der(v)/∂x = −ω₀², ∂der(v)/∂v = −2ζω₀,
//! ∂der(v)/∂F = 1, every other partial 0); with `F == 777` it returns NaN
//! instead, and with `F == 778` an error.

use fmi2_layer::model::*;
use fmi2_layer::table::{Access, VariableTable};
use std::path::Path;

pub const GUID: &str = "{6f1c3c1e-8a2b-4f5e-9b7d-0e5c4a3b2a10}";
/// GUID of [`OscillatorMe`] (its modelDescription.xml differs).
pub const GUID_ME: &str = "{6f1c3c1e-8a2b-4f5e-9b7d-0e5c4a3b2a11}";

pub mod vr {
    pub const X: u32 = 0;
    pub const V: u32 = 1;
    pub const F: u32 = 2;
    pub const OMEGA0: u32 = 3;
    pub const ZETA: u32 = 4;
    pub const X0: u32 = 5;
    pub const PERIOD: u32 = 6;
    pub const G: u32 = 7;
    pub const MAX_STEP: u32 = 8;
    /// `der(v)` ([`super::OscillatorMe`] only).
    pub const A: u32 = 9;
    pub const SUBSTEPS: u32 = 100;
    pub const STEPS: u32 = 101;
    pub const DAMPED: u32 = 200;
    pub const LABEL: u32 = 300;
}

#[derive(Clone, Debug, PartialEq)]
struct Values {
    t: f64,
    x: f64,
    v: f64,
    f: f64,
    omega0: f64,
    zeta: f64,
    x0: f64,
    max_step: f64,
    substeps: i32,
    steps: i32,
    damped: bool,
    initialized: bool,
    label: String,
}

/// The oscillator; `ME`: Model Exchange supported too.
pub struct OscillatorImpl<const ME: bool> {
    table: VariableTable<Self>,
    start: Values,
    s: Values,
}

/// Co-Simulation only.
pub type Oscillator = OscillatorImpl<false>;
/// Co-Simulation and Model Exchange.
pub type OscillatorMe = OscillatorImpl<true>;

#[allow(clippy::too_many_arguments)]
fn real(
    name: &str,
    vr: u32,
    start: Option<f64>,
    unit: Option<&str>,
    c: Causality,
    v: Variability,
    initial: Option<Initial>,
    d: &str,
) -> Variable {
    Variable {
        name: name.into(),
        vr,
        kind: VarKind::Real { start, unit: unit.map(Into::into), display_unit: None, nominal: None },
        causality: c,
        variability: v,
        initial,
        description: d.into(),
        derivative: None,
    }
}

/// The variable table of the oscillator ([`Oscillator`]).
pub fn model_info(label_start: &str) -> ModelInfo {
    model_info_for(label_start, false)
}

/// The variable table of [`OscillatorMe`]: that of [`model_info`] plus
/// `der(v)`, the derivative attributes, ModelStructure/Derivatives and the
/// state dependencies of the outputs.
pub fn model_info_me(label_start: &str) -> ModelInfo {
    model_info_for(label_start, true)
}

fn model_info_for(label_start: &str, me: bool) -> ModelInfo {
    use Causality as C;
    use Variability as V;
    let mut vars = vec![
        real("x", vr::X, None, Some("m"), C::Output, V::Continuous, None, "position"),
        real("v", vr::V, None, Some("m/s"), C::Output, V::Continuous, None, "velocity"),
        real("F", vr::F, Some(0.0), Some("N"), C::Input, V::Continuous, None, "force per unit mass"),
        real(
            "omega0",
            vr::OMEGA0,
            Some(1.0),
            Some("rad/s"),
            C::Parameter,
            V::Fixed,
            Some(Initial::Exact),
            "natural frequency",
        ),
        real("zeta", vr::ZETA, Some(0.05), Some("1"), C::Parameter, V::Tunable, None, "damping ratio"),
        real("x0", vr::X0, Some(1.0), Some("m"), C::Parameter, V::Fixed, None, "initial position"),
        real("period", vr::PERIOD, None, Some("s"), C::CalculatedParameter, V::Fixed, None, "2 pi / omega0"),
        real("g", vr::G, Some(9.81), None, C::Local, V::Constant, None, "a constant"),
        real(
            "max_step",
            vr::MAX_STEP,
            Some(1.0),
            Some("s"),
            C::Parameter,
            V::Tunable,
            None,
            "longer steps are discarded",
        ),
    ];
    if let Some(Variable { kind: VarKind::Real { display_unit, .. }, .. }) = vars.get_mut(3) {
        *display_unit = Some("rpm".into());
    }
    vars.extend([
        Variable {
            name: "substeps".into(),
            vr: vr::SUBSTEPS,
            kind: VarKind::Integer { start: Some(4) },
            causality: C::Parameter,
            variability: V::Fixed,
            initial: None,
            description: "RK4 steps per communication step".into(),
            derivative: None,
        },
        Variable {
            name: "steps".into(),
            vr: vr::STEPS,
            kind: VarKind::Integer { start: None },
            causality: C::Output,
            variability: V::Discrete,
            initial: None,
            description: "completed communication steps".into(),
            derivative: None,
        },
        Variable {
            name: "damped".into(),
            vr: vr::DAMPED,
            kind: VarKind::Boolean { start: Some(true) },
            causality: C::Parameter,
            variability: V::Tunable,
            initial: None,
            description: "damping on".into(),
            derivative: None,
        },
        Variable {
            name: "label".into(),
            vr: vr::LABEL,
            kind: VarKind::String { start: Some(label_start.into()) },
            causality: C::Parameter,
            variability: V::Fixed,
            initial: None,
            description: "a label".into(),
            derivative: None,
        },
    ]);
    let mut outputs = vec![
        Dependency { vr: vr::X, depends_on: Some(vec![]) },
        Dependency { vr: vr::V, depends_on: Some(vec![]) },
        Dependency { vr: vr::STEPS, depends_on: Some(vec![]) },
    ];
    let mut initial_unknowns = vec![
        Dependency { vr: vr::X, depends_on: Some(vec![vr::X0]) },
        Dependency { vr: vr::V, depends_on: Some(vec![]) },
        Dependency { vr: vr::PERIOD, depends_on: Some(vec![vr::OMEGA0]) },
        Dependency { vr: vr::STEPS, depends_on: None },
    ];
    let mut derivatives = vec![];
    if me {
        vars[1].derivative = Some(vr::X);
        let mut a = real("der(v)", vr::A, None, Some("m/s2"), C::Local, V::Continuous, None, "acceleration");
        a.derivative = Some(vr::V);
        vars.push(a);
        // the states x and v are knowns of the outputs
        outputs[0].depends_on = Some(vec![vr::X]);
        outputs[1].depends_on = Some(vec![vr::V]);
        derivatives = vec![
            Dependency { vr: vr::V, depends_on: Some(vec![vr::V]) },
            Dependency { vr: vr::A, depends_on: Some(vec![vr::X, vr::V, vr::F]) },
        ];
        initial_unknowns.push(Dependency { vr: vr::A, depends_on: None });
    }
    let mut units = vec![
        UnitDef { name: "m".into(), kg: 0, m: 1, s: 0, a: 0, rad: 0, display_units: vec![] },
        UnitDef { name: "m/s".into(), kg: 0, m: 1, s: -1, a: 0, rad: 0, display_units: vec![] },
        UnitDef { name: "N".into(), kg: 1, m: 1, s: -2, a: 0, rad: 0, display_units: vec![] },
        UnitDef {
            name: "rad/s".into(),
            kg: 0,
            m: 0,
            s: -1,
            a: 0,
            rad: 1,
            display_units: vec![DisplayUnit {
                name: "rpm".into(),
                factor: 60.0 / (2.0 * std::f64::consts::PI),
                offset: 0.0,
            }],
        },
        UnitDef { name: "s".into(), kg: 0, m: 0, s: 1, a: 0, rad: 0, display_units: vec![] },
        UnitDef { name: "1".into(), kg: 0, m: 0, s: 0, a: 0, rad: 0, display_units: vec![] },
    ];
    if me {
        units.push(UnitDef { name: "m/s2".into(), kg: 0, m: 1, s: -2, a: 0, rad: 0, display_units: vec![] });
    }
    ModelInfo {
        model_name: "Oscillator".into(),
        model_identifier: "Oscillator".into(),
        guid: if me { GUID_ME } else { GUID }.into(),
        description: "damped harmonic oscillator (test model of the FMI layer)".into(),
        version: "1.0".into(),
        generation_tool: "rotating_plate fmi2 test model".into(),
        variables: vars,
        units,
        outputs,
        derivatives,
        initial_unknowns,
        default_experiment: Some((0.0, 10.0, 1e-6, 0.01)),
        can_get_and_set_fmu_state: true,
        can_serialize_fmu_state: true,
        can_handle_variable_communication_step_size: true,
        model_exchange: me,
        provides_directional_derivative: me,
    }
}

impl<const ME: bool> OscillatorImpl<ME> {
    /// The table: the descriptions of [`model_info_for`] with their accessors.
    fn table_for(label: &str) -> VariableTable<Self> {
        let info = model_info_for(label, ME);
        let mut t = VariableTable::new(info.clone());
        for v in info.variables {
            let r = v.vr;
            t.push(v, 0, Self::access(r));
        }
        t
    }

    fn access(r: u32) -> Access<Self> {
        fn x_now<const ME: bool>(m: &OscillatorImpl<ME>) -> f64 {
            if m.s.initialized {
                m.s.x
            } else {
                m.s.x0
            }
        }
        fn positive(name: &str, v: f64) -> Result<f64, String> {
            if v > 0.0 {
                Ok(v)
            } else {
                Err(format!("{name} must be > 0, got {v}"))
            }
        }
        match r {
            vr::X => Access::Real(|m, _| Ok(x_now(m)), None),
            vr::V => Access::Real(|m, _| Ok(m.s.v), None),
            vr::F => Access::Real(
                |m, _| Ok(m.s.f),
                Some(|m, _, v| {
                    m.s.f = v;
                    Ok(())
                }),
            ),
            vr::OMEGA0 => Access::Real(
                |m, _| Ok(m.s.omega0),
                Some(|m, _, v| {
                    m.s.omega0 = positive("omega0", v)?;
                    Ok(())
                }),
            ),
            vr::ZETA => Access::Real(
                |m, _| Ok(m.s.zeta),
                Some(|m, _, v| {
                    if v >= 0.0 {
                        {
                            m.s.zeta = v;
                            Ok(())
                        }
                    } else {
                        Err(format!("zeta must be >= 0, got {v}").into())
                    }
                }),
            ),
            vr::X0 => Access::Real(
                |m, _| Ok(m.s.x0),
                Some(|m, _, v| {
                    m.s.x0 = v;
                    Ok(())
                }),
            ),
            vr::PERIOD => Access::Real(|m, _| Ok(2.0 * std::f64::consts::PI / m.s.omega0), None),
            vr::G => Access::Start,
            vr::MAX_STEP => Access::Real(
                |m, _| Ok(m.s.max_step),
                Some(|m, _, v| {
                    m.s.max_step = positive("max_step", v)?;
                    Ok(())
                }),
            ),
            vr::A => Access::Real(|m, _| Ok(m.rhs(x_now(m), m.s.v).1), None),
            vr::SUBSTEPS => Access::Integer(
                |m, _| Ok(m.s.substeps),
                Some(|m, _, v| {
                    if (1..=1000).contains(&v) {
                        {
                            m.s.substeps = v;
                            Ok(())
                        }
                    } else {
                        Err(format!("substeps must lie in [1, 1000], got {v}").into())
                    }
                }),
            ),
            vr::STEPS => Access::Integer(|m, _| Ok(m.s.steps), None),
            vr::DAMPED => Access::Boolean(
                |m, _| Ok(m.s.damped),
                Some(|m, _, v| {
                    m.s.damped = v;
                    Ok(())
                }),
            ),
            vr::LABEL => Access::String(
                |m, _| Ok(m.s.label.clone()),
                Some(|m, _, v| {
                    m.s.label = v.to_string();
                    Ok(())
                }),
            ),
            _ => panic!("the test model has no variable with vr {r}"),
        }
    }

    fn rhs(&self, x: f64, v: f64) -> (f64, f64) {
        let s = &self.s;
        let c = if s.damped { 2.0 * s.zeta * s.omega0 } else { 0.0 };
        (v, s.f - c * v - s.omega0 * s.omega0 * x)
    }
}

impl<const ME: bool> FmuModel for OscillatorImpl<ME> {
    const MODEL_IDENTIFIER: &'static str = "Oscillator";

    fn instantiate(resources: &Path) -> Result<Self, ModelError> {
        if !resources.is_dir() {
            return Err(format!("resources folder '{}' does not exist", resources.display()).into());
        }
        let label = std::fs::read_to_string(resources.join("label.txt")).unwrap_or_else(|_| "osc".into());
        let start = Values {
            t: 0.0,
            x: 1.0,
            v: 0.0,
            f: 0.0,
            omega0: 1.0,
            zeta: 0.05,
            x0: 1.0,
            max_step: 1.0,
            substeps: 4,
            steps: 0,
            damped: true,
            initialized: false,
            label: label.clone(),
        };
        Ok(OscillatorImpl { table: Self::table_for(&label), s: start.clone(), start })
    }

    fn table(&self) -> &VariableTable<Self> {
        &self.table
    }

    fn reset(&mut self) -> Result<(), ModelError> {
        self.s = self.start.clone();
        Ok(())
    }

    fn setup_experiment(&mut self, start: f64, _stop: Option<f64>, _tolerance: Option<f64>) -> Result<(), ModelError> {
        self.s.t = start;
        Ok(())
    }

    fn enter_initialization(&mut self) -> Result<(), ModelError> {
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<(), ModelError> {
        self.s.x = self.s.x0;
        self.s.v = 0.0;
        self.s.initialized = true;
        Ok(())
    }

    fn time(&self) -> f64 {
        self.s.t
    }

    fn do_step(&mut self, h: f64) -> Result<StepOutcome, ModelError> {
        if h > self.s.max_step {
            return Err(ModelError::Discard(format!("h = {h} exceeds max_step = {}", self.s.max_step)));
        }
        if self.s.f == 666.0 {
            panic!("test panic requested with F = 666");
        }
        if self.s.f.abs() > 1e9 {
            return Err(ModelError::Error(format!("force {} too large", self.s.f)));
        }
        if self.s.f.abs() > 1e6 {
            return Err(ModelError::Terminate(format!("force {} beyond the bound 1e6", self.s.f)));
        }
        let n = self.s.substeps.max(1);
        let dt = h / n as f64;
        let (mut x, mut v) = (self.s.x, self.s.v);
        for _ in 0..n {
            let (k1x, k1v) = self.rhs(x, v);
            let (k2x, k2v) = self.rhs(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v);
            let (k3x, k3v) = self.rhs(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v);
            let (k4x, k4v) = self.rhs(x + dt * k3x, v + dt * k3v);
            x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
        if !(x.is_finite() && v.is_finite()) {
            return Err(ModelError::Error("state became non-finite".into()));
        }
        self.s.x = x;
        self.s.v = v;
        self.s.t += h;
        self.s.steps = self.s.steps.wrapping_add(1);
        Ok(StepOutcome::Done)
    }

    fn state_bytes(&self) -> Vec<u8> {
        let s = &self.s;
        let mut b = Vec::new();
        for f in [s.t, s.x, s.v, s.f, s.omega0, s.zeta, s.x0, s.max_step] {
            b.extend_from_slice(&f.to_le_bytes());
        }
        b.extend_from_slice(&s.substeps.to_le_bytes());
        b.extend_from_slice(&s.steps.to_le_bytes());
        b.push(s.damped as u8);
        b.push(s.initialized as u8);
        b.extend_from_slice(s.label.as_bytes());
        b
    }

    fn restore_state(&mut self, b: &[u8]) -> Result<(), String> {
        const FIXED: usize = 8 * 8 + 4 + 4 + 2;
        if b.len() < FIXED {
            return Err(format!("state has {} bytes, at least {FIXED} expected", b.len()));
        }
        let f = |i: usize| f64::from_le_bytes(b[8 * i..8 * i + 8].try_into().unwrap());
        let i32_at = |o: usize| i32::from_le_bytes(b[o..o + 4].try_into().unwrap());
        let label = std::str::from_utf8(&b[FIXED..]).map_err(|_| "label is not UTF-8".to_string())?;
        let (damped, initialized) = (b[72], b[73]);
        if damped > 1 || initialized > 1 {
            return Err("invalid boolean in state".into());
        }
        self.s = Values {
            t: f(0),
            x: f(1),
            v: f(2),
            f: f(3),
            omega0: f(4),
            zeta: f(5),
            x0: f(6),
            max_step: f(7),
            substeps: i32_at(64),
            steps: i32_at(68),
            damped: damped == 1,
            initialized: initialized == 1,
            label: label.to_string(),
        };
        Ok(())
    }

    fn supports_model_exchange(&self) -> bool {
        ME
    }

    fn n_states(&self) -> usize {
        if ME {
            2
        } else {
            0
        }
    }

    fn set_time(&mut self, t: f64) -> Result<(), ModelError> {
        self.s.t = t;
        Ok(())
    }

    fn get_continuous_states(&mut self, x: &mut [f64]) -> Result<(), ModelError> {
        let s = &self.s;
        x.copy_from_slice(&[if s.initialized { s.x } else { s.x0 }, s.v]);
        Ok(())
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), ModelError> {
        self.s.x = x[0];
        self.s.v = x[1];
        Ok(())
    }

    fn get_derivatives(&mut self, dx: &mut [f64]) -> Result<(), ModelError> {
        let s = &self.s;
        if s.f == 666.0 {
            panic!("test panic requested with F = 666");
        }
        if s.f.abs() > 1e9 {
            return Err(ModelError::Error(format!("force {} too large", s.f)));
        }
        if s.x.abs() > 1e6 {
            return Err(ModelError::Discard(format!("x = {} out of range", s.x)));
        }
        let (a, b) = self.rhs(s.x, s.v);
        dx.copy_from_slice(&[a, b]);
        Ok(())
    }

    fn get_nominals(&mut self, nominals: &mut [f64]) -> Result<(), ModelError> {
        nominals.copy_from_slice(&[1.0, self.s.omega0]);
        Ok(())
    }

    fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Result<(), ModelError> {
        let s = &self.s;
        if s.f == 778.0 {
            return Err("test error requested with F = 778".into());
        }
        let c = if s.damped { 2.0 * s.zeta * s.omega0 } else { 0.0 };
        for (out, &u) in dv_unknown.iter_mut().zip(unknowns) {
            *out = knowns
                .iter()
                .zip(dv_known)
                .map(|(&k, &d)| {
                    let partial = match (u, k) {
                        (vr::X, vr::X) | (vr::V, vr::V) | (vr::A, vr::F) => 1.0,
                        (vr::A, vr::X) => -s.omega0 * s.omega0,
                        (vr::A, vr::V) => -c,
                        _ => 0.0,
                    };
                    partial * d
                })
                .sum();
            if s.f == 777.0 {
                *out = f64::NAN;
            }
        }
        Ok(())
    }
}

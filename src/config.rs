//! The configuration document (docs/interface.md §1): what FMI cannot change at run
//! time (structure: boundary case, level, mode counts) and the defaults of
//! everything else. Every field defaults to the paper's scene (docs/model.md §7).
//!
//! Units: lengths m, E Pa, rho kg/m³, theta rad, alpha 1/s, beta s.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Transverse boundary case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Boundary {
    /// All four edges simply supported (the paper).
    Ssss,
    /// Clamped at the hub (x = 0), free elsewhere (cantilever).
    Cfff,
}

/// In-plane boundary condition (docs/model.md §3.2, §4.6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Inplane {
    /// Both in-plane components zero on every edge.
    Fixed,
    /// Only the normal component zero on every edge (tangential sliding free).
    Immovable,
    /// Both components zero at x = 0 only.
    Root,
}

/// Model level (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    Rigid,
    Linear,
    Stiffened,
    /// The stiffened level plus the averaged von Kármán terms
    /// (docs/model.md §4.12): an amplitude-dependent frequency of each mode.
    Averaged,
    Nonlinear,
    Full,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::Dopri5 => "dopri5",
            Method::Dop853 => "dop853",
            Method::Magnus => "magnus",
            Method::Cexp => "cexp",
            Method::Radau5 => "radau5",
            Method::Exprk => "exprk",
        }
    }
}

impl Level {
    pub fn name(self) -> &'static str {
        match self {
            Level::Rigid => "rigid",
            Level::Linear => "linear",
            Level::Stiffened => "stiffened",
            Level::Averaged => "averaged",
            Level::Nonlinear => "nonlinear",
            Level::Full => "full",
        }
    }
}

impl Level {
    /// The level whose matrices, outputs and linear part a level is built
    /// on: `averaged` is the stiffened level plus a correction of its
    /// modal frequencies; every other level is its own.
    pub fn base(self) -> Level {
        match self {
            Level::Averaged => Level::Stiffened,
            l => l,
        }
    }
}

impl Boundary {
    pub fn name(self) -> &'static str {
        match self {
            Boundary::Ssss => "ssss",
            Boundary::Cfff => "cfff",
        }
    }
}

impl Inplane {
    pub fn name(self) -> &'static str {
        match self {
            Inplane::Fixed => "fixed",
            Inplane::Immovable => "immovable",
            Inplane::Root => "root",
        }
    }
}

/// Integration method (`solver.method`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Chosen per configuration.
    Auto,
    /// Dormand–Prince 5(4), adaptive, dense output.
    Dopri5,
    /// Dormand–Prince 8(5,3), adaptive, dense output.
    Dop853,
    /// Fourth-order Magnus exponential integrator (levels linear, stiffened).
    Magnus,
    /// Radau IIA order 5, implicit (stiff: full level, many modes, thin plates).
    Radau5,
    /// Cached exponential with a second-order Dyson correction (levels
    /// linear, stiffened): exact oscillation, steps land on the
    /// communication/output points.
    Cexp,
    /// Exponential Runge–Kutta of stiff order 4 (Hochbruck–Ostermann) in
    /// the modes of (K, M): the stiff oscillators exact, the remainder
    /// (hub terms, von Kármán forces) explicit; for the level full.
    Exprk,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Modes {
    /// Transverse mode counts [along x, along y].
    pub transverse: [usize; 2],
    /// In-plane mode counts [along x, along y]; omitted: 2 × transverse + 4.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inplane: Option<[usize; 2]>,
}

impl Default for Modes {
    fn default() -> Self {
        Modes { transverse: [3, 3], inplane: None }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlateGeom {
    /// Radial side (m).
    pub a: f64,
    /// Transverse side (m).
    pub b: f64,
    /// Thickness (m).
    pub h: f64,
}

impl Default for PlateGeom {
    fn default() -> Self {
        PlateGeom { a: 1.0, b: 0.5, h: 0.02 }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// Young's modulus (Pa).
    #[serde(rename = "E")]
    pub e: f64,
    /// Poisson's ratio (1).
    pub nu: f64,
    /// Density (kg/m³).
    pub rho: f64,
}

impl Default for Material {
    fn default() -> Self {
        // Steel; the paper does not give the material (docs/model.md §7).
        Material { e: 2.1e11, nu: 0.3, rho: 7850.0 }
    }
}

/// How the hub is driven (`hub.drive`, docs/model.md §5.10).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Drive {
    /// The hub speed ω(t), ω̇(t) is prescribed (an input); the model outputs
    /// the torque the hub needs.
    #[default]
    Speed,
    /// The drive torque on the hub is prescribed (an input); ω is a state
    /// of the model, integrated with the plate through the hub's equation
    /// J_rotor ω̇ + τ_hub = τ_drive.
    Torque,
}

impl Drive {
    pub fn name(self) -> &'static str {
        match self {
            Drive::Speed => "speed",
            Drive::Torque => "torque",
        }
    }
}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Hub {
    /// Hub radius: root offset from the axis (m).
    #[serde(rename = "R")]
    pub r: f64,
    /// Axis angle θ (rad): axis n = (0, cos θ, sin θ) in the plate frame.
    pub theta: f64,
    /// Prescribed speed (default) or prescribed drive torque.
    #[serde(skip_serializing_if = "is_default")]
    pub drive: Drive,
    /// Inertia about the axis of the rotor and hub on the plate's side of
    /// the shaft (kg·m²); used (and required finite and > 0) with
    /// `drive = "torque"`.
    #[serde(rename = "J_rotor", skip_serializing_if = "is_default")]
    pub j_rotor: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Damping {
    /// Mass-proportional Rayleigh coefficient (1/s).
    pub alpha: f64,
    /// Stiffness-proportional Rayleigh coefficient (s).
    pub beta: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// Radial plate coordinate (m), 0 ≤ x ≤ a.
    pub x: f64,
    /// Transverse plate coordinate (m), −b/2 ≤ y ≤ b/2.
    pub y: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Solver {
    pub method: Method,
    /// Relative tolerance; omitted: [`default_rtol`] of the level (read it
    /// through [`Config::rtol`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    /// Absolute tolerance (on q in m and on q̇ in m/s); omitted:
    /// [`DEFAULT_ATOL_PER_THICKNESS`] × plate.h (read it through
    /// [`Config::atol`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
}

impl Default for Solver {
    fn default() -> Self {
        Solver { method: Method::Auto, rtol: None, atol: None }
    }
}

/// The absolute tolerance where the configuration names none, per metre of
/// plate thickness: atol = 5e-11 h (m on q, m/s on q̇), 1e-12 on the paper's
/// plate (h = 0.02 m). The von Kármán coupling and the amplitudes of a scene
/// scale with h, so the default asks every plate for the same accuracy
/// relative to its thickness (`docs/bench/nonlinear.md` (g): on the paper
/// scene at the level nonlinear 1.25e-10 of w_probe's peak).
pub const DEFAULT_ATOL_PER_THICKNESS: f64 = 5e-11;

/// The relative tolerance of a level when the configuration names none:
/// 1e-8, except 1e-10 at the nonlinear level. There the Jacobi integral is
/// quartic in q and DOP853's error in it accumulates secularly: at A/h = 5
/// over 1e4 periods it drifts 6.1e-5 of itself at 1e-8 and 8.7e-7 at
/// 1e-10, for 1.7× the right-hand sides (docs/hard_cases.md). Level full,
/// already the dearest, keeps 1e-8: it drifts alike (6.9e-6 over 2000
/// periods at 1e-8, 6.1e-8 at 1e-10 for 1.7× the work), so long large-amplitude runs there
/// want 1e-10 named in the configuration.
pub fn default_rtol(level: Level) -> f64 {
    match level {
        Level::Nonlinear => 1e-10,
        _ => 1e-8,
    }
}

/// The typical hub motion of the scenes the unit runs in (docs/model.md
/// §5.9): it sets the nominal magnitudes of the states, which Model
/// Exchange masters use to scale their absolute tolerances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scales {
    /// Hub speed (rad/s).
    pub omega: f64,
    /// Hub acceleration (rad/s²).
    pub omega_dot: f64,
}

impl Default for Scales {
    fn default() -> Self {
        // The paper's spin-up: 2π rad/s, peak acceleration 2Ω_s/t* ≈ 0.5 rad/s².
        Scales { omega: 2.0 * std::f64::consts::PI, omega_dot: 0.5 }
    }
}

fn scales_are_default(s: &Scales) -> bool {
    *s == Scales::default()
}

/// Initial modal state (m, m/s); empty = zero. Lengths must equal the number
/// of modal coordinates of the level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Initial {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// Hub speed at the start (rad/s), with `hub.drive = "torque"` (where ω
    /// is a state); must be 0 with the speed drive, whose ω is an input.
    #[serde(skip_serializing_if = "is_default")]
    pub omega: f64,
    /// The in-plane start at the level full: `given` (q, q̇ as written) or
    /// `equilibrium` (q_m at the membrane's static balance for the start's
    /// q3 and hub rates, q̇_m its rate; the written in-plane q, q̇ are added
    /// as deviations from it).
    #[serde(skip_serializing_if = "is_default")]
    pub membrane: Membrane,
}

/// The in-plane start of the level full (`initial.membrane`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Membrane {
    /// The in-plane coordinates as written (zero by default): the membrane
    /// rings at its own frequencies from any transverse start.
    #[default]
    Given,
    /// At the membrane's static balance ([`crate::model::Plate::membrane_at_equilibrium`]).
    Equilibrium,
}

/// The whole configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub boundary: Boundary,
    /// Omitted: `fixed` for ssss, `root` for cfff.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inplane: Option<Inplane>,
    pub level: Level,
    pub modes: Modes,
    pub plate: PlateGeom,
    pub material: Material,
    pub hub: Hub,
    pub damping: Damping,
    pub rotary_inertia: bool,
    /// Omitted: plate centre (ssss) or tip mid-point (cfff).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub probe: Option<Probe>,
    pub solver: Solver,
    #[serde(skip_serializing_if = "initial_is_empty")]
    pub initial: Initial,
    #[serde(skip_serializing_if = "scales_are_default")]
    pub scales: Scales,
}

fn initial_is_empty(i: &Initial) -> bool {
    i.q.is_empty() && i.qd.is_empty() && i.omega == 0.0
}

impl Default for Config {
    fn default() -> Self {
        Config {
            boundary: Boundary::Ssss,
            inplane: None,
            level: Level::Stiffened,
            modes: Modes::default(),
            plate: PlateGeom::default(),
            material: Material::default(),
            hub: Hub::default(),
            damping: Damping::default(),
            rotary_inertia: false,
            probe: None,
            solver: Solver::default(),
            initial: Initial::default(),
            scales: Scales::default(),
        }
    }
}

/// A configuration error: the field (JSON path), the offending value and
/// what is allowed.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    pub field: String,
    pub message: String,
}

/// [`ConfigError::field`] of an error about the whole document (syntax,
/// not an object).
pub const DOCUMENT: &str = "(document)";

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field == DOCUMENT {
            write!(f, "configuration: {}", self.message)
        } else {
            write!(f, "configuration field `{}`: {}", self.field, self.message)
        }
    }
}

impl std::error::Error for ConfigError {}

fn err(field: &str, message: String) -> ConfigError {
    ConfigError { field: field.to_string(), message }
}

/// A JSON syntax error with its line and column (1-based).
fn syntax_error(e: &serde_json::Error) -> ConfigError {
    let text = e.to_string();
    // serde_json appends " at line L column C"; the position is given first
    let what = text.rsplit_once(" at line ").map_or(text.as_str(), |(w, _)| w);
    let kind = if e.is_eof() { "JSON syntax error (the document ends too early)" } else { "JSON syntax error" };
    err(DOCUMENT, format!("{kind} at line {}, column {}: {what}", e.line(), e.column()))
}

/// The sections that are objects in the document (each refused as an array).
const SECTIONS: [&str; 8] = ["modes", "plate", "material", "hub", "damping", "probe", "solver", "initial"];

/// The document must be an object, and so must each section that is given
/// (`probe` may also be null).
fn check_objects(doc: &serde_json::Value) -> Result<(), ConfigError> {
    let kind = |v: &serde_json::Value| match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    };
    let Some(map) = doc.as_object() else {
        return Err(err(
            DOCUMENT,
            format!(
                "must be a JSON object ({{\"level\": ..., \"modes\": {{...}}, ...}}, `{{}}` for the defaults), not {}",
                kind(doc)
            ),
        ));
    };
    for key in SECTIONS {
        if let Some(v) = map.get(key) {
            if !(v.is_object() || (key == "probe" && v.is_null())) {
                return Err(err(key, format!("must be a JSON object ({{...}} with named fields), not {}", kind(v))));
            }
        }
    }
    Ok(())
}

/// Largest mode count per direction accepted (keeps assembly bounded).
pub const MAX_TRANSVERSE_MODES: usize = 40;
pub const MAX_INPLANE_MODES: usize = 80;

impl Config {
    /// The relative tolerance in force: `solver.rtol`, or the level's
    /// [`default_rtol`] where it is omitted.
    pub fn rtol(&self) -> f64 {
        self.solver.rtol.unwrap_or_else(|| default_rtol(self.level))
    }

    /// The absolute tolerance in force (m on q, m/s on q̇): `solver.atol`,
    /// or [`DEFAULT_ATOL_PER_THICKNESS`] × plate.h where it is omitted.
    pub fn atol(&self) -> f64 {
        self.solver.atol.unwrap_or(DEFAULT_ATOL_PER_THICKNESS * self.plate.h)
    }

    /// The configuration with its absolute tolerance named: the value
    /// [`Config::atol`] gives now, kept when plate.h changes afterwards (an
    /// FMU's parameter has one start value, whatever else a master sets).
    pub fn with_atol_named(mut self) -> Config {
        self.solver.atol = Some(self.atol());
        self
    }

    /// Parse JSON and validate. Unknown fields, wrong types and invalid
    /// values are refused with the field's path in the message.
    pub fn from_json(text: &str) -> Result<Config, ConfigError> {
        // Syntax first (serde's derive would report a syntax error at the
        // field it was reading, e.g. `plate.?`), then the shape: the
        // document and each section must be JSON objects (derived structs
        // also accept arrays, so `[]` and `["cfff"]` would pass).
        let doc: serde_json::Value = serde_json::from_str(text).map_err(|e| syntax_error(&e))?;
        check_objects(&doc)?;
        let de = &mut serde_json::Deserializer::from_str(text);
        let cfg: Config = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let field = if path == "." || path.is_empty() { DOCUMENT.to_string() } else { path };
            err(&field, e.into_inner().to_string())
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("config serialises")
    }

    /// The in-plane condition in force (default per boundary case).
    pub fn inplane(&self) -> Inplane {
        self.inplane.unwrap_or(match self.boundary {
            Boundary::Ssss => Inplane::Fixed,
            Boundary::Cfff => Inplane::Root,
        })
    }

    /// In-plane mode counts in force (default 2 × transverse + 4, docs/model.md §4.7).
    pub fn inplane_modes(&self) -> [usize; 2] {
        self.modes.inplane.unwrap_or([2 * self.modes.transverse[0] + 4, 2 * self.modes.transverse[1] + 4])
    }

    /// Probe point in force (m).
    pub fn probe(&self) -> (f64, f64) {
        match &self.probe {
            Some(p) => (p.x, p.y),
            None => match self.boundary {
                Boundary::Ssss => (0.5 * self.plate.a, 0.0),
                Boundary::Cfff => (self.plate.a, 0.0),
            },
        }
    }

    /// Number of transverse modal coordinates.
    pub fn n_transverse(&self) -> usize {
        self.modes.transverse[0] * self.modes.transverse[1]
    }

    /// Number of modal coordinates of the level's state vector q.
    pub fn n_states(&self) -> usize {
        let [ix, iy] = self.inplane_modes();
        match self.level {
            Level::Rigid => 0,
            Level::Linear | Level::Stiffened | Level::Averaged | Level::Nonlinear => self.n_transverse(),
            Level::Full => self.n_transverse() + 2 * ix * iy,
        }
    }

    /// Check every value; the first violation is reported.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(err(field, format!("value {v} is not allowed: must be a finite number > 0")))
            }
        }
        fn nonneg(field: &str, v: f64, unit: &str) -> Result<(), ConfigError> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(err(field, format!("value {v} is not allowed: must be a finite number >= 0 {unit}")))
            }
        }
        // Bounds keep every assembled quantity representable (far beyond
        // any physical plate).
        fn within(field: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), ConfigError> {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(err(field, format!("value {v} is not allowed: must lie in [{lo:e}, {hi:e}] {unit}")))
            }
        }
        positive("plate.a", self.plate.a)?;
        positive("plate.b", self.plate.b)?;
        positive("plate.h", self.plate.h)?;
        within("plate.a", self.plate.a, 1e-4, 1e4, "m")?;
        within("plate.b", self.plate.b, 1e-4, 1e4, "m")?;
        within("plate.h", self.plate.h, 1e-7, 1e3, "m")?;
        let side = self.plate.a.min(self.plate.b);
        if self.plate.h >= side {
            return Err(err(
                "plate.h",
                format!("value {} is not allowed: a thin plate needs h < min(a, b) = {side}", self.plate.h),
            ));
        }
        positive("material.E", self.material.e)?;
        positive("material.rho", self.material.rho)?;
        within("material.E", self.material.e, 1e3, 1e13, "Pa")?;
        within("material.rho", self.material.rho, 1e-2, 1e6, "kg/m3")?;
        let nu = self.material.nu;
        if !(nu.is_finite() && nu > -1.0 && nu < 0.5) {
            return Err(err("material.nu", format!("value {nu} is not allowed: must lie in (-1, 0.5)")));
        }
        nonneg("hub.R", self.hub.r, "m")?;
        within("hub.R", self.hub.r, 0.0, 1e4, "m")?;
        within("damping.alpha", self.damping.alpha.abs(), 0.0, 1e12, "1/s")?;
        within("damping.beta", self.damping.beta.abs(), 0.0, 1e3, "s")?;
        let th = self.hub.theta;
        if !(th.is_finite() && th.abs() <= std::f64::consts::PI) {
            return Err(err("hub.theta", format!("value {th} is not allowed: must lie in [-pi, pi] rad")));
        }
        nonneg("damping.alpha", self.damping.alpha, "1/s")?;
        nonneg("damping.beta", self.damping.beta, "s")?;
        for (k, &m) in self.modes.transverse.iter().enumerate() {
            if m == 0 || m > MAX_TRANSVERSE_MODES {
                return Err(err(
                    &format!("modes.transverse[{k}]"),
                    format!("value {m} is not allowed: must lie in 1..={MAX_TRANSVERSE_MODES}"),
                ));
            }
        }
        let uses_inplane = matches!(self.level, Level::Stiffened | Level::Averaged | Level::Nonlinear | Level::Full);
        if self.modes.inplane.is_none() && uses_inplane {
            let d = self.inplane_modes();
            if d.iter().any(|&m| m > MAX_INPLANE_MODES) {
                let t = self.modes.transverse;
                return Err(err(
                    "modes.transverse",
                    format!(
                        "value [{}, {}] is not allowed at level \"{}\" without modes.inplane: the default in-plane counts 2 × transverse + 4 = [{}, {}] exceed {MAX_INPLANE_MODES} per direction; give modes.inplane (each in 1..={MAX_INPLANE_MODES}) or at most {} transverse modes per direction",
                        t[0],
                        t[1],
                        self.level.name(),
                        d[0],
                        d[1],
                        (MAX_INPLANE_MODES - 4) / 2
                    ),
                ));
            }
        }
        if let Some(ip) = self.modes.inplane {
            for (k, &m) in ip.iter().enumerate() {
                if m == 0 || m > MAX_INPLANE_MODES {
                    return Err(err(
                        &format!("modes.inplane[{k}]"),
                        format!("value {m} is not allowed: must lie in 1..={MAX_INPLANE_MODES}"),
                    ));
                }
            }
        }
        if self.boundary == Boundary::Cfff && self.inplane() != Inplane::Root {
            return Err(err(
                "inplane",
                format!(
                    "value \"{}\" is not allowed with boundary \"cfff\": a free edge cannot hold in-plane displacements; only \"root\"",
                    self.inplane().name()
                ),
            ));
        }
        if let Some(p) = &self.probe {
            let (a, b) = (self.plate.a, self.plate.b);
            if !(p.x.is_finite() && p.x >= 0.0 && p.x <= a) {
                return Err(err("probe.x", format!("value {} is not allowed: must lie in [0, a] = [0, {a}] m", p.x)));
            }
            if !(p.y.is_finite() && p.y.abs() <= 0.5 * b) {
                return Err(err(
                    "probe.y",
                    format!("value {} is not allowed: must lie in [-b/2, b/2] = [{}, {}] m", p.y, -0.5 * b, 0.5 * b),
                ));
            }
        }
        let rtol = self.rtol();
        if !(rtol.is_finite() && (1e-14..1.0).contains(&rtol)) {
            return Err(err("solver.rtol", format!("value {rtol} is not allowed: must lie in [1e-14, 1)")));
        }
        positive("solver.atol", self.atol())?;
        if matches!(self.solver.method, Method::Magnus | Method::Cexp)
            && !matches!(self.level, Level::Linear | Level::Stiffened | Level::Rigid)
        {
            return Err(err(
                "solver.method",
                format!(
                    "value \"{}\" is not allowed with level \"{}\": this exponential integrator needs a linear level (linear, stiffened)",
                    self.solver.method.name(),
                    self.level.name()
                ),
            ));
        }
        if self.hub.drive == Drive::Torque {
            let j = self.hub.j_rotor;
            if !(j.is_finite() && j > 0.0 && j <= 1e15) {
                return Err(err(
                    "hub.J_rotor",
                    format!(
                        "value {j} is not allowed with hub.drive \"torque\": the rotor inertia must be a finite number in (0, 1e15] kg.m2"
                    ),
                ));
            }
            if self.level == Level::Averaged {
                return Err(err(
                    "hub.drive",
                    "value \"torque\" is not allowed with level \"averaged\": the averaged frequencies follow a prescribed hub motion; use hub.drive \"speed\", or the level stiffened or nonlinear".to_string(),
                ));
            }
            if matches!(self.solver.method, Method::Magnus | Method::Cexp | Method::Exprk) {
                return Err(err(
                    "solver.method",
                    format!(
                        "value \"{}\" is not allowed with hub.drive \"torque\": the exponential integrators need a prescribed hub speed; use auto, dop853, dopri5 or radau5",
                        self.solver.method.name()
                    ),
                ));
            }
        } else if self.hub.j_rotor != 0.0 && !(self.hub.j_rotor.is_finite() && self.hub.j_rotor > 0.0) {
            return Err(err(
                "hub.J_rotor",
                format!("value {} is not allowed: must be a finite number > 0 kg.m2 (or omitted)", self.hub.j_rotor),
            ));
        }
        let w0 = self.initial.omega;
        if !w0.is_finite() {
            return Err(err("initial.omega", format!("value {w0} is not allowed: must be finite (rad/s)")));
        }
        if w0 != 0.0 && self.hub.drive == Drive::Speed {
            return Err(err(
                "initial.omega",
                format!(
                    "value {w0} is not allowed with hub.drive \"speed\": the hub speed is an input there; give it with hub.drive \"torque\" only"
                ),
            ));
        }
        let (w_max, _) = crate::model::bounds::input_bounds(self);
        if !(w0.abs() <= w_max) {
            return Err(err(
                "initial.omega",
                format!("value {w0} is not allowed: |omega| (R + a) must not exceed the bar speed sqrt(E/rho): |omega| <= {w_max:e} rad/s"),
            ));
        }
        for (field, v) in [("scales.omega", self.scales.omega), ("scales.omega_dot", self.scales.omega_dot)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(err(field, format!("value {v} is not allowed: must be a finite number >= 0")));
            }
        }
        if self.initial.membrane == Membrane::Equilibrium && self.level != Level::Full {
            return Err(err(
                "initial.membrane",
                format!(
                    "value \"equilibrium\" is not allowed with level \"{}\": only the level full has in-plane states (the others condense the membrane)",
                    self.level.name()
                ),
            ));
        }
        let n = self.n_states();
        for (name, v) in [("initial.q", &self.initial.q), ("initial.qd", &self.initial.qd)] {
            if !v.is_empty() && v.len() != n {
                return Err(err(
                    name,
                    format!("has {} entries: must be empty or have {n} (the level's modal coordinates)", v.len()),
                ));
            }
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(err(name, format!("value {x} is not allowed: must be finite")));
            }
        }
        Ok(())
    }

    /// A short stable text that identifies the configuration (for the GUID).
    pub fn canonical(&self) -> String {
        serde_json::to_string(self).expect("config serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_paper_scene() {
        let c = Config::from_json("{}").unwrap();
        assert_eq!(c, Config::default());
        assert_eq!(c.plate.a, 1.0);
        assert_eq!(c.plate.b, 0.5);
        assert_eq!(c.plate.h, 0.02);
        assert_eq!(c.inplane(), Inplane::Fixed);
        assert_eq!(c.inplane_modes(), [10, 10]);
        assert_eq!(c.probe(), (0.5, 0.0));
        assert_eq!(c.n_states(), 9);
    }

    #[test]
    fn rtol_defaults_by_level_and_an_explicit_value_wins() {
        for (level, want) in [("linear", 1e-8), ("stiffened", 1e-8), ("nonlinear", 1e-10), ("full", 1e-8)] {
            let c = Config::from_json(&format!(r#"{{"level":"{level}"}}"#)).unwrap();
            assert_eq!(c.rtol(), want, "{level}");
            assert!(!c.to_json().contains("rtol"), "an omitted rtol stays omitted: {}", c.to_json());
            let e = Config::from_json(&format!(r#"{{"level":"{level}","solver":{{"rtol":1e-6}}}}"#)).unwrap();
            assert_eq!(e.rtol(), 1e-6, "{level}");
            assert_eq!(Config::from_json(&e.to_json()).unwrap().rtol(), 1e-6);
        }
    }

    #[test]
    fn atol_defaults_to_the_thickness_and_an_explicit_value_wins() {
        // the paper's plate keeps 1e-12 to the bit
        assert_eq!(Config::from_json("{}").unwrap().atol(), 1e-12);
        for h in [0.002, 0.005, 0.08] {
            let c = Config::from_json(&format!(r#"{{"plate":{{"h":{h}}}}}"#)).unwrap();
            assert_eq!(c.atol(), 5e-11 * h, "h = {h}");
            assert!(!c.to_json().contains("atol"), "an omitted atol stays omitted: {}", c.to_json());
            let e = Config::from_json(&format!(r#"{{"plate":{{"h":{h}}},"solver":{{"atol":3e-9}}}}"#)).unwrap();
            assert_eq!(e.atol(), 3e-9, "h = {h}");
            assert_eq!(Config::from_json(&e.to_json()).unwrap().atol(), 3e-9);
        }
        // named, the value no longer follows the thickness
        let mut n = Config::from_json(r#"{"plate":{"h":0.005}}"#).unwrap().with_atol_named();
        n.plate.h = 0.04;
        assert_eq!(n.atol(), 2.5e-13);
        assert!(n.to_json().contains("atol"));
    }

    #[test]
    fn cfff_defaults_root_and_tip_probe() {
        let c = Config::from_json(r#"{"boundary":"cfff"}"#).unwrap();
        assert_eq!(c.inplane(), Inplane::Root);
        assert_eq!(c.probe(), (1.0, 0.0));
    }

    #[test]
    fn roundtrip_json() {
        let c = Config::from_json(r#"{"level":"full","modes":{"transverse":[2,1],"inplane":[4,2]}}"#).unwrap();
        let back = Config::from_json(&c.to_json()).unwrap();
        assert_eq!(c, back);
        assert_eq!(c.n_states(), 2 + 16);
    }

    /// docs/interface.md §1.1: invalid values refused with a message naming
    /// the field (table-driven; issue 2, must-show 10).
    #[test]
    fn bad_configurations_name_the_field() {
        let cases: &[(&str, &str)] = &[
            (r#"{"material":{"nu":0.5}}"#, "material.nu"),
            (r#"{"material":{"nu":0.7}}"#, "material.nu"),
            (r#"{"material":{"nu":-1.0}}"#, "material.nu"),
            (r#"{"material":{"E":0}}"#, "material.E"),
            (r#"{"material":{"rho":-7850}}"#, "material.rho"),
            (r#"{"plate":{"a":0}}"#, "plate.a"),
            (r#"{"plate":{"b":-1}}"#, "plate.b"),
            (r#"{"plate":{"h":-0.02}}"#, "plate.h"),
            (r#"{"plate":{"h":0.6}}"#, "plate.h"),
            (r#"{"plate":{"a":1e300}}"#, "plate.a"),
            (r#"{"material":{"E":5e-324}}"#, "material.E"),
            (r#"{"material":{"rho":1e300}}"#, "material.rho"),
            (r#"{"hub":{"R":-1}}"#, "hub.R"),
            (r#"{"hub":{"theta":4}}"#, "hub.theta"),
            (r#"{"damping":{"alpha":-1}}"#, "damping.alpha"),
            (r#"{"modes":{"transverse":[0,3]}}"#, "modes.transverse[0]"),
            (r#"{"modes":{"transverse":[3,0]}}"#, "modes.transverse[1]"),
            (r#"{"modes":{"inplane":[0,3]}}"#, "modes.inplane[0]"),
            (r#"{"boundary":"cfff","inplane":"fixed"}"#, "inplane"),
            (r#"{"boundary":"cfff","inplane":"immovable"}"#, "inplane"),
            (r#"{"colour":"red"}"#, "colour"),
            (r#"{"plate":{"a":1,"thickness":0.1}}"#, "thickness"),
            (r#"{"level":"quantum"}"#, "level"),
            (r#"{"boundary":"cccc"}"#, "boundary"),
            (r#"{"probe":{"x":2.0,"y":0}}"#, "probe.x"),
            (r#"{"probe":{"x":0.5,"y":0.3}}"#, "probe.y"),
            (r#"{"solver":{"rtol":0}}"#, "solver.rtol"),
            (r#"{"solver":{"atol":-1}}"#, "solver.atol"),
            (r#"{"solver":{"method":"euler"}}"#, "solver.method"),
            (r#"{"level":"nonlinear","solver":{"method":"cexp"}}"#, "solver.method"),
            (r#"{"level":"full","solver":{"method":"magnus"}}"#, "solver.method"),
            (r#"{"initial":{"q":[1,2]}}"#, "initial.q"),
            (r#"{"initial":{"membrane":"equilibrium"}}"#, "initial.membrane"),
            (r#"{"level":"nonlinear","initial":{"membrane":"equilibrium"}}"#, "initial.membrane"),
            (r#"{"plate":{"a":"wide"}}"#, "plate.a"),
            (r#"{"hub":{"drive":"torque"}}"#, "hub.J_rotor"),
            (r#"{"hub":{"drive":"torque","J_rotor":-1}}"#, "hub.J_rotor"),
            (r#"{"hub":{"drive":"torque","J_rotor":1e300}}"#, "hub.J_rotor"),
            (r#"{"hub":{"drive":"torque","J_rotor":1},"solver":{"method":"cexp"}}"#, "solver.method"),
            (r#"{"hub":{"drive":"torque","J_rotor":1},"solver":{"method":"magnus"}}"#, "solver.method"),
            (r#"{"level":"averaged","hub":{"drive":"torque","J_rotor":1}}"#, "hub.drive"),
            (r#"{"level":"averaged","solver":{"method":"cexp"}}"#, "solver.method"),
            (r#"{"hub":{"drive":"current"}}"#, "hub.drive"),
            (r#"{"initial":{"omega":3}}"#, "initial.omega"),
            (r#"{"hub":{"drive":"torque","J_rotor":1},"initial":{"omega":1e9}}"#, "initial.omega"),
        ];
        for (json, field) in cases {
            let e = Config::from_json(json).expect_err(json);
            let msg = e.to_string();
            assert!(msg.contains(field), "{json}: message {msg:?} does not name {field}");
        }
    }

    /// Issue 8 item 6: the document and its sections must be objects; a
    /// syntax error says so with its position; the in-plane limit applies
    /// to the default counts too.
    #[test]
    fn shape_syntax_and_default_inplane_limit() {
        for json in ["[]", r#"["cfff"]"#, "3", "null", r#""ssss""#] {
            let m = Config::from_json(json).unwrap_err().to_string();
            assert!(m.starts_with("configuration: must be a JSON object"), "{json}: {m}");
        }
        for (json, field) in [
            (r#"{"plate":[1,0.5,0.02]}"#, "plate"),
            (r#"{"modes":[[3,3]]}"#, "modes"),
            (r#"{"solver":["dop853"]}"#, "solver"),
            (r#"{"probe":[0.5,0]}"#, "probe"),
        ] {
            let e = Config::from_json(json).unwrap_err();
            assert_eq!(e.field, field, "{json}");
            assert!(e.message.contains("must be a JSON object") && e.message.contains("an array"), "{e}");
        }
        assert!(Config::from_json(r#"{"probe":null}"#).is_ok());
        let m = Config::from_json("{\n  \"plate\": {\"a\": 1.0,,}\n}").unwrap_err().to_string();
        assert!(m.contains("JSON syntax error at line 2, column 22"), "{m}");
        assert!(!m.contains("plate.?"), "{m}");
        let m = Config::from_json("{\"plate\": {").unwrap_err().to_string();
        assert!(m.contains("JSON syntax error") && m.contains("ends too early") && m.contains("line 1"), "{m}");
        // default in-plane counts: 2 × 40 + 4 = 84 > 80
        let e = Config::from_json(r#"{"modes":{"transverse":[40,1]}}"#).unwrap_err();
        assert_eq!(e.field, "modes.transverse");
        assert!(e.message.contains("[84, 6]") && e.message.contains("80"), "{e}");
        assert!(Config::from_json(r#"{"modes":{"transverse":[38,1]}}"#).is_ok(), "2 × 38 + 4 = 80");
        assert!(Config::from_json(r#"{"modes":{"transverse":[40,1],"inplane":[80,6]}}"#).is_ok());
        // the linear levels have no in-plane field: nothing to limit
        assert!(Config::from_json(r#"{"level":"linear","modes":{"transverse":[40,1]}}"#).is_ok());
    }

    /// The torque drive's fields: omitted at their defaults (the speed
    /// drive's document and GUID text are unchanged), read back in torque mode.
    #[test]
    fn torque_drive_fields() {
        assert!(!Config::default().canonical().contains("drive"));
        assert!(!Config::default().to_json().contains("J_rotor"));
        let c = Config::from_json(r#"{"hub":{"drive":"torque","J_rotor":100},"initial":{"omega":2}}"#).unwrap();
        assert_eq!((c.hub.drive, c.hub.j_rotor, c.initial.omega), (Drive::Torque, 100.0, 2.0));
        assert_eq!(Config::from_json(&c.to_json()).unwrap(), c);
        let m = Config::from_json(r#"{"hub":{"drive":"torque","J_rotor":0}}"#).unwrap_err().to_string();
        assert!(m.contains("hub.J_rotor") && m.contains("(0, 1e15]") && m.contains("kg.m2"), "{m}");
    }

    /// Issue 9 item 3: the typed error (field + reason) displays the exact
    /// texts the FMU log, the CLI and the Python tests have always shown.
    #[test]
    fn config_error_display_is_the_exact_text() {
        let cases: &[(&str, &str, &str)] = &[
            (
                r#"{"hub":{"theta":4}}"#,
                "hub.theta",
                "configuration field `hub.theta`: value 4 is not allowed: must lie in [-pi, pi] rad",
            ),
            (
                r#"{"modes":{"transverse":[0,3]}}"#,
                "modes.transverse[0]",
                "configuration field `modes.transverse[0]`: value 0 is not allowed: must lie in 1..=40",
            ),
            (
                r#"{"boundary":"cfff","inplane":"fixed"}"#,
                "inplane",
                "configuration field `inplane`: value \"fixed\" is not allowed with boundary \"cfff\": a free edge cannot hold in-plane displacements; only \"root\"",
            ),
            (
                "[]",
                DOCUMENT,
                "configuration: must be a JSON object ({\"level\": ..., \"modes\": {...}, ...}, `{}` for the defaults), not an array",
            ),
            (
                r#"{"probe":[0.5,0]}"#,
                "probe",
                "configuration field `probe`: must be a JSON object ({...} with named fields), not an array",
            ),
        ];
        for (json, field, text) in cases {
            let e = Config::from_json(json).unwrap_err();
            assert_eq!(e.field, *field, "{json}");
            assert_eq!(e.to_string(), *text, "{json}");
        }
    }

    #[test]
    fn invalid_value_message_names_value_and_range() {
        let msg = Config::from_json(r#"{"material":{"nu":0.5}}"#).unwrap_err().to_string();
        assert!(msg.contains("0.5") && msg.contains("(-1, 0.5)"), "{msg}");
    }
}

//! fmi2GetDirectionalDerivative of the plate FMU through the FMI layer, as
//! an importer calls it, at the levels rigid, linear, stiffened, nonlinear
//! and full with the speed drive and at rigid, linear, stiffened, nonlinear
//! and full with the torque-driven hub, in Co-Simulation and Model Exchange:
//! - every (unknown, known) pair that ModelStructure declares equals a
//!   5-point central difference of fmi2GetReal / fmi2GetDerivatives after
//!   fmi2SetReal / fmi2SetContinuousStates (steps [`H`] of each known's
//!   scale s_k, exact for polynomials of degree ≤ 4) within [`RTOL`] of the
//!   unknown's scale plus [`NOISE`] of its value (the round-off of both
//!   differences: an output like J_axis is J₀ plus a small part);
//! - the declared dependencies are exactly the nonzero ones: an undeclared
//!   pair's difference (and the FMU's value) is 0 up to [`NOISE`] of the
//!   unknown's value at every sample; every declared dependency on a block
//!   of knowns (omega, omega_dot, tau_drive, q, qd) moves the unknown, at one
//!   sample and entry at least, when the known moves by its scale s_k (its
//!   nominal or value): |y(x + s_k e_k) − y(x)| > [`RESOLVED`] ε |y|, i.e.
//!   |∂y/∂x_k| s_k against the unknown's own size times the machine epsilon,
//!   the smallest change a double of that size can show (single entries of
//!   a block may vanish by the plate's symmetry: modes of different y index
//!   are orthogonal);
//! - bad arguments are fmi2Error naming them.

#![allow(non_upper_case_globals)]

mod common;

use common::Plate;
use fmi2_layer::api;
use fmi2_layer::model::Dependency;
use fmi2_layer::types::fmi2Status::*;
use fmi2_layer::types::*;
use rotating_plate::config::{Config, Drive};
use rotating_plate::fmu::plate::variables::{self, vr};
use rotating_plate::fmu::plate::PlateFmu;
use std::collections::HashMap;
use std::ptr::{null, null_mut};

/// Tolerance of a derivative, relative to the unknown's scale (the largest
/// change of the unknown when one known moves by its scale).
const RTOL: f64 = 1e-6;
/// Round-off allowance: a change of an unknown u per scale of a known below
/// NOISE |u| counts as 0 (both differences' round-off is ~1e-13 |u|).
const NOISE: f64 = 1e-11;
/// Step of the reference difference, relative to the known's scale.
const H: f64 = 3e-3;
/// A declared dependency is resolved when the unknown changes by more than
/// this many ulps of its size (ε |y|) as the known moves by its scale.
const RESOLVED: f64 = 16.0;

const LEVELS: &[&str] = &[
    r#"{"level":"rigid"}"#,
    r#"{"level":"linear","modes":{"transverse":[2,2]}}"#,
    r#"{"level":"stiffened","modes":{"transverse":[2,2]}}"#,
    r#"{"level":"averaged","modes":{"transverse":[2,2]}}"#,
    r#"{"level":"nonlinear","modes":{"transverse":[2,2]}}"#,
    r#"{"level":"full","modes":{"transverse":[2,1],"inplane":[2,2]}}"#,
];

/// The torque-driven hub (docs/model.md §5.10), J_rotor = 100 kg·m².
const TORQUE_LEVELS: &[&str] = &[
    r#"{"level":"rigid","hub":{"drive":"torque","J_rotor":100}}"#,
    r#"{"level":"linear","modes":{"transverse":[2,2]},"hub":{"drive":"torque","J_rotor":100}}"#,
    r#"{"level":"stiffened","modes":{"transverse":[2,2]},"hub":{"drive":"torque","J_rotor":100}}"#,
    r#"{"level":"nonlinear","modes":{"transverse":[2,2]},"hub":{"drive":"torque","J_rotor":100}}"#,
    r#"{"level":"full","modes":{"transverse":[2,1],"inplane":[2,2]},"hub":{"drive":"torque","J_rotor":100}}"#,
];

/// Three samples of (omega, omega_dot or with the torque drive tau_drive
/// (N·m), damping alpha, beta, state factors): moving hub, damped; other
/// signs, undamped; states of 100 nominals (large deflections, where small
/// dependencies on the states show).
const SAMPLES: [(f64, f64, f64, f64, f64); 3] =
    [(30.0, 12.0, 0.7, 2e-5, 1.0), (-25.0, -40.0, 0.0, 0.0, -0.6), (20.0, 5.0, 0.0, 0.0, 100.0)];
const TORQUE_SAMPLES: [(f64, f64, f64, f64, f64); 3] =
    [(30.0, 1500.0, 0.7, 2e-5, 1.0), (-25.0, -4000.0, 0.0, 0.0, -0.6), (20.0, 800.0, 0.0, 0.0, 100.0)];

/// Declared dependencies that the samples do not resolve (the unknown moves
/// by less than [`RESOLVED`] ε |y| over a scale of the known), by level,
/// drive, unknown and block of knowns: kept in ModelStructure (FMI allows a
/// declared dependency to be small or 0; an undeclared one must be 0) and
/// named here so that every other declared pair must move. Open: whether
/// they vanish identically.
/// - full: tau_hub, tau_state (and with the torque drive omega_dot) on
///   omega (|∂/∂ω| s_ω ≈ 1e-13 of the size at the samples, also at 100
///   nominals), J_eff on q (J(q) − cᵀM⁻¹c; it does not move over a scale
///   even at 100 nominals, where second-order terms in q are ~1e-14);
/// - nonlinear with the torque drive: J_eff on qd, through ω̇(x) alone (J_eff
///   has no qd at fixed ω̇; ∂ω̇/∂qd is small at these states);
/// - averaged: J_eff on qd, through the slope of the averaged terms in ω̇,
///   which goes through ω_k(ω̇) (the Rayleigh quotients e_k of the Euler
///   stiffness, docs/model.md §4.12): 0 where they are, as on the SSSS
///   plate of [`LEVELS`], whose J_eff is the stiffened level's.
const UNRESOLVED: &[(&str, Option<bool>, u32, &str)] = &[
    ("averaged", None, vr::J_EFF, "qd"),
    ("full", None, vr::TAU_HUB, "omega"),
    ("full", None, vr::TAU_STATE, "omega"),
    ("full", Some(true), vr::OMEGA_DOT, "omega"),
    ("full", None, vr::J_EFF, "q"),
    ("nonlinear", Some(true), vr::J_EFF, "qd"),
];

fn unresolved(json: &str, unknown: u32, block: &str) -> bool {
    let cfg = Config::from_json(json).unwrap();
    let tq = cfg.hub.drive == Drive::Torque;
    UNRESOLVED
        .iter()
        .any(|&(l, t, u, b)| cfg.level.name() == l && t.is_none_or(|t| t == tq) && u == unknown && b == block)
}

fn torque(json: &str) -> bool {
    Config::from_json(json).unwrap().hub.drive == Drive::Torque
}

/// A deterministic state pattern x_i = factor · nominal_i · r_i, r_i in [−1, 1].
fn pattern(nominals: &[f64], factor: f64) -> Vec<f64> {
    nominals.iter().enumerate().map(|(i, n)| factor * n * (0.9 - 0.37 * ((i * 7 + 3) % 11) as f64 / 5.0)).collect()
}

fn dd(p: &Plate, unknowns: &[u32], knowns: &[u32], dv: &[f64]) -> (fmi2Status, Vec<f64>) {
    let mut out = vec![f64::NAN; unknowns.len()];
    let s = unsafe {
        api::get_directional_derivative::<PlateFmu>(
            p.c,
            unknowns.as_ptr(),
            unknowns.len(),
            knowns.as_ptr(),
            knowns.len(),
            dv.as_ptr(),
            out.as_mut_ptr(),
        )
    };
    (s, out)
}

/// A known of one instance: its value reference, where it lives (an input,
/// or index into the continuous states) and its scale s_k.
#[derive(Clone, Copy, Debug)]
struct Known {
    vr: u32,
    state: Option<usize>,
    scale: f64,
    base: f64,
}

impl Known {
    /// The block of knowns it belongs to (for the structure check).
    fn block(&self, nd: usize) -> &'static str {
        match (self.vr, self.state) {
            (vr::OMEGA, _) => "omega",
            (vr::OMEGA_DOT, _) => "omega_dot",
            (vr::TAU_DRIVE, _) => "tau_drive",
            (_, Some(i)) if i < nd => "q",
            _ => "qd",
        }
    }
}

/// An instance at a sample: ME in ContinuousTimeMode with x set, or CS with
/// the same state through q_start/qd_start (and omega_start with the torque
/// drive); inputs and damping set. Returns the instance, nd, the number of
/// continuous states and the knowns.
fn at_sample(json: &str, me: bool, sample: (f64, f64, f64, f64, f64)) -> (Plate, usize, usize, Vec<Known>) {
    let (w, second, alpha, beta, factor) = sample;
    let tq = torque(json);
    let cfg = Config::from_json(json).unwrap();
    let nd = cfg.n_states();
    let nx = 2 * nd + usize::from(tq);
    let p = Plate::new(json, if me { fmi2ModelExchange } else { fmi2CoSimulation });
    let model = rotating_plate::model::Plate::new(&cfg);
    let mut nominals = model.state_nominals(&[], &[], &cfg.scales);
    let mut x = pattern(&nominals, factor);
    if tq {
        nominals.push(w.abs().max(1.0));
        x.push(w);
    }
    unsafe {
        assert_eq!(api::setup_experiment::<PlateFmu>(p.c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
        assert_eq!(api::enter_initialization_mode::<PlateFmu>(p.c), fmi2OK);
        assert_eq!(p.set(vr::DAMPING_ALPHA, alpha), fmi2OK);
        assert_eq!(p.set(vr::DAMPING_BETA, beta), fmi2OK);
        if !me {
            for i in 0..nd {
                assert_eq!(p.set(vr::Q_START + i as u32, x[i]), fmi2OK);
                assert_eq!(p.set(vr::QD_START + i as u32, x[nd + i]), fmi2OK);
            }
            if tq {
                assert_eq!(p.set(vr::OMEGA_START, w), fmi2OK);
            }
        }
        assert_eq!(api::exit_initialization_mode::<PlateFmu>(p.c), fmi2OK, "{:?}", p.log.take());
        if me {
            let mut ei = std::mem::zeroed::<fmi2EventInfo>();
            assert_eq!(api::new_discrete_states::<PlateFmu>(p.c, &mut ei), fmi2OK);
            assert_eq!(api::enter_continuous_time_mode::<PlateFmu>(p.c), fmi2OK);
            assert_eq!(api::set_continuous_states::<PlateFmu>(p.c, x.as_ptr(), nx), fmi2OK, "{:?}", p.log.take());
        }
    }
    let mut knowns = Vec::new();
    if tq {
        assert_eq!(p.set(vr::TAU_DRIVE, second), fmi2OK, "{:?}", p.log.take());
        knowns.push(Known { vr: vr::TAU_DRIVE, state: None, scale: second.abs().max(1.0), base: second });
    } else {
        assert_eq!(p.set(vr::OMEGA, w), fmi2OK);
        assert_eq!(p.set(vr::OMEGA_DOT, second), fmi2OK);
        knowns.push(Known { vr: vr::OMEGA, state: None, scale: w.abs().max(1.0), base: w });
        knowns.push(Known { vr: vr::OMEGA_DOT, state: None, scale: second.abs().max(1.0), base: second });
    }
    if me {
        for i in 0..nx {
            let r = match i {
                i if i < nd => vr::Q + i as u32,
                i if i < 2 * nd => vr::QD + (i - nd) as u32,
                _ => vr::OMEGA,
            };
            knowns.push(Known { vr: r, state: Some(i), scale: x[i].abs().max(nominals[i]), base: x[i] });
        }
    }
    (p, nd, nx, knowns)
}

/// The values of the unknowns: fmi2GetReal for outputs, fmi2GetDerivatives
/// for the state derivatives (index into dx).
fn values(p: &Plate, me: bool, nx: usize, unknowns: &[(u32, Option<usize>)]) -> Vec<f64> {
    let mut dx = vec![0.0; nx];
    if me {
        assert_eq!(unsafe { api::get_derivatives::<PlateFmu>(p.c, dx.as_mut_ptr(), nx) }, fmi2OK);
    }
    unknowns
        .iter()
        .map(|&(r, d)| match d {
            Some(i) => dx[i],
            None => {
                let (s, v) = p.get(r);
                assert_eq!(s, fmi2OK, "{:?}", p.log.take());
                v
            }
        })
        .collect()
}

/// Set known k to v (x: the current continuous states).
fn set_known(p: &Plate, k: &Known, v: f64, x: &mut [f64]) {
    match k.state {
        None => assert_eq!(p.set(k.vr, v), fmi2OK, "{:?}", p.log.take()),
        Some(i) => {
            x[i] = v;
            let s = unsafe { api::set_continuous_states::<PlateFmu>(p.c, x.as_ptr(), x.len()) };
            assert_eq!(s, fmi2OK, "{:?}", p.log.take());
        }
    }
}

/// The accuracy and structure checks for one level and interface; returns
/// the largest error of a declared pair relative to its unknown's scale.
fn check(json: &str, me: bool) -> f64 {
    let cfg = Config::from_json(json).unwrap();
    let labels = rotating_plate::model::modal_labels(&cfg);
    let info = variables::model_info(&cfg, &labels);
    // unknowns: outputs, and (ME) the state derivatives
    let mut unknowns: Vec<(u32, Option<usize>, &Dependency)> = info.outputs.iter().map(|d| (d.vr, None, d)).collect();
    if me {
        unknowns.extend(info.derivatives.iter().enumerate().map(|(i, d)| (d.vr, Some(i), d)));
    }
    let uv: Vec<(u32, Option<usize>)> = unknowns.iter().map(|u| (u.0, u.1)).collect();
    let uvr: Vec<u32> = unknowns.iter().map(|u| u.0).collect();
    let samples = if torque(json) { TORQUE_SAMPLES } else { SAMPLES };
    let mut worst: f64 = 0.0;
    // every failed check, reported together
    let mut failed: Vec<String> = Vec::new();
    macro_rules! expect {
        ($c:expr, $($f:tt)*) => {
            if !$c {
                failed.push(format!($($f)*));
            }
        };
    }
    // (block of unknowns, block of knowns) -> moved at some sample and entry
    let mut seen: HashMap<(String, &str), bool> = HashMap::new();
    let unknown_block = |r: u32| match r {
        r if r >= vr::QDD => "der(qd[i])".to_string(),
        r if r >= vr::QD => "qd[i]".to_string(),
        r if r >= vr::Q => "q[i]".to_string(),
        r => format!("vr {r}"),
    };
    for sample in samples {
        let (p, nd, nx, knowns) = at_sample(json, me, sample);
        let mut x = vec![0.0; nx];
        if me {
            assert_eq!(unsafe { api::get_continuous_states::<PlateFmu>(p.c, x.as_mut_ptr(), nx) }, fmi2OK);
        }
        let value = values(&p, me, nx, &uv);
        // the size of what each unknown is computed from: its value, and for
        // tau_state = tau_hub - J_eff omega_dot also tau_hub (its round-off)
        let i_tau = uvr.iter().position(|&r| r == vr::TAU_HUB).unwrap();
        let size: Vec<f64> = (0..uvr.len())
            .map(|u| value[u].abs() + if uvr[u] == vr::TAU_STATE { value[i_tau].abs() } else { 0.0 })
            .collect();
        // columns: the FMU's J e_k, the 5-point difference, and the change
        // over one scale
        let mut jac = vec![vec![0.0; knowns.len()]; uvr.len()];
        let mut fd = vec![vec![0.0; knowns.len()]; uvr.len()];
        let mut moved = vec![vec![false; knowns.len()]; uvr.len()];
        for (k, kn) in knowns.iter().enumerate() {
            let (s, col) = dd(&p, &uvr, &[kn.vr], &[1.0]);
            assert_eq!(s, fmi2OK, "{json} me={me} known {}: {:?}", kn.vr, p.log.take());
            let h = H * kn.scale;
            let mut acc = vec![0.0; uvr.len()];
            for (m, c) in [(2.0, -1.0), (1.0, 8.0), (-1.0, -8.0), (-2.0, 1.0)] {
                set_known(&p, kn, kn.base + m * h, &mut x);
                for (a, v) in acc.iter_mut().zip(values(&p, me, nx, &uv)) {
                    *a += c * v / (12.0 * h);
                }
            }
            set_known(&p, kn, kn.base + kn.scale, &mut x);
            let far = values(&p, me, nx, &uv);
            set_known(&p, kn, kn.base, &mut x);
            for u in 0..uvr.len() {
                jac[u][k] = col[u];
                fd[u][k] = acc[u];
                let size = size[u] + far[u].abs();
                moved[u][k] = (far[u] - value[u]).abs() > RESOLVED * f64::EPSILON * size;
            }
        }
        for u in 0..uvr.len() {
            let scale = (0..knowns.len()).map(|k| fd[u][k].abs() * knowns[k].scale).fold(0.0, f64::max);
            let floor = NOISE * size[u];
            let deps = unknowns[u].2.depends_on.as_ref().unwrap();
            for (k, kn) in knowns.iter().enumerate() {
                let declared = deps.contains(&kn.vr);
                let per_scale = |v: f64| v.abs() * kn.scale;
                let name = format!("{json} me={me} sample {sample:?}: d vr {} / d vr {}", uvr[u], kn.vr);
                if declared {
                    let e = per_scale(jac[u][k] - fd[u][k]);
                    expect!(
                        e <= RTOL * scale + floor,
                        "{name}: FMU {:e}, difference {:e} (error {e:e} per scale, unknown's scale {scale:e})",
                        jac[u][k],
                        fd[u][k]
                    );
                    if RTOL * scale > floor {
                        worst = worst.max(e / scale);
                    }
                    // per block of unknowns and of knowns: single entries may
                    // vanish by the plate's symmetry (modes orthogonal across y)
                    *seen.entry((unknown_block(uvr[u]), kn.block(nd))).or_default() |= moved[u][k];
                } else {
                    expect!(per_scale(fd[u][k]) <= floor, "{name}: undeclared but the difference is {:e}", fd[u][k]);
                    expect!(per_scale(jac[u][k]) <= floor, "{name}: undeclared but the FMU says {:e}", jac[u][k]);
                }
            }
        }
    }
    for ((u, b), v) in seen {
        let r = u.strip_prefix("vr ").and_then(|r| r.parse().ok()).unwrap_or(0);
        expect!(
            v || unresolved(json, r, b),
            "{json} me={me}: d {u} / d {b} is declared but the unknown never moves with it"
        );
    }
    assert!(failed.is_empty(), "{} failed checks:\n{}", failed.len(), failed.join("\n"));
    worst
}

#[test]
fn declared_pairs_equal_finite_differences_and_the_structure_is_exact() {
    for json in LEVELS {
        for me in [false, true] {
            let worst = check(json, me);
            println!("{json} {}: largest relative error {worst:.2e}", if me { "ME" } else { "CS" });
        }
    }
}

/// The torque-driven hub: knowns tau_drive and (ME) q, qd, omega; omega_dot
/// an output and der(omega), from the hub equation.
#[test]
fn torque_hub_pairs_equal_finite_differences_and_the_structure_is_exact() {
    for json in TORQUE_LEVELS {
        for me in [false, true] {
            let worst = check(json, me);
            println!("{json} {}: largest relative error {worst:.2e}", if me { "ME" } else { "CS" });
        }
    }
}

/// With the torque drive, d omega_dot / d tau_drive = 1 / (J_rotor + J_eff)
/// (the hub equation J_rotor omega_dot + tau_hub = tau_drive), in
/// Co-Simulation, and d tau_hub / d tau_drive = J_eff / (J_rotor + J_eff).
#[test]
fn torque_hub_acceleration_by_drive_torque_is_the_inverse_inertia() {
    for json in TORQUE_LEVELS {
        let (p, _, _, _) = at_sample(json, false, TORQUE_SAMPLES[0]);
        let (s, d) = dd(&p, &[vr::OMEGA_DOT, vr::TAU_HUB, vr::OMEGA], &[vr::TAU_DRIVE], &[1.0]);
        assert_eq!(s, fmi2OK, "{:?}", p.log.take());
        let (_, j) = p.get(vr::J_EFF);
        let expect = 1.0 / (100.0 + j);
        assert!((d[0] - expect).abs() <= 1e-12 * expect, "{json}: {} vs {expect}", d[0]);
        assert!((d[1] - j * expect).abs() <= 1e-12 * j * expect, "{json}: {} vs {}", d[1], j * expect);
        // omega is a state: no direct feedthrough from tau_drive
        assert_eq!(d[2], 0.0);
    }
}

/// ∂tau_hub/∂omega_dot is J_eff (read through fmi2GetReal) exactly, at
/// every level; in Co-Simulation too (the interface Jacobian of a master).
#[test]
fn tau_hub_by_omega_dot_is_j_eff() {
    for json in LEVELS {
        let (p, _, _, _) = at_sample(json, false, SAMPLES[0]);
        let (s, d) = dd(&p, &[vr::TAU_HUB, vr::TAU_STATE], &[vr::OMEGA_DOT], &[1.0]);
        assert_eq!(s, fmi2OK);
        let (_, j) = p.get(vr::J_EFF);
        assert_eq!(d[0], j, "{json}");
        // a linear combination of columns is the directional derivative
        let (_, a) = dd(&p, &[vr::TAU_HUB], &[vr::OMEGA], &[1.0]);
        let (_, c) = dd(&p, &[vr::TAU_HUB], &[vr::OMEGA, vr::OMEGA_DOT], &[2.0, -3.0]);
        assert!((c[0] - (2.0 * a[0] - 3.0 * j)).abs() <= 1e-9 * (a[0].abs() + j.abs()), "{json}");
    }
}

#[test]
fn bad_arguments_are_errors_naming_them() {
    let json = LEVELS[1];
    let cases: [(&str, &[u32], &[u32]); 5] = [
        ("vUnknown_ref[0]: 'omega' (vr 1, causality input) is not an output", &[vr::OMEGA], &[vr::OMEGA]),
        ("vKnown_ref[0]: 'plate.a' (vr 10, causality parameter) is not an input", &[vr::TAU_HUB], &[vr::PLATE_A]),
        ("vKnown_ref[1]: unknown value reference 77", &[vr::TAU_HUB], &[vr::OMEGA, 77]),
        ("vKnown_ref[0]: 'q[1]' (vr 100000, causality output) is not an input (states are knowns only in Model Exchange)", &[vr::TAU_HUB], &[vr::Q]),
        ("vUnknown_ref[0]: 'der(qd[1])' (vr 500000, causality local) is not an output", &[vr::QDD], &[vr::OMEGA]),
    ];
    for (needle, u, k) in cases {
        let (p, _, _, _) = at_sample(json, false, SAMPLES[0]);
        let dv = vec![1.0; k.len()];
        assert_eq!(dd(&p, u, k, &dv).0, fmi2Error, "{needle}");
        let e = p.messages(fmi2Error).join("\n");
        assert!(e.contains(needle), "{e}");
    }
    // NULL arrays with counts, a non-finite direction
    let (p, _, _, _) = at_sample(json, true, SAMPLES[0]);
    let s = unsafe { api::get_directional_derivative::<PlateFmu>(p.c, &vr::TAU_HUB, 1, null(), 1, &1.0, &mut 0.0) };
    assert_eq!(s, fmi2Error);
    assert!(p.messages(fmi2Error).join("\n").contains("vKnown_ref is NULL but nKnown = 1"));
    let (p, _, _, _) = at_sample(json, true, SAMPLES[0]);
    let s = unsafe { api::get_directional_derivative::<PlateFmu>(p.c, &vr::TAU_HUB, 1, &vr::Q, 1, &1.0, null_mut()) };
    assert_eq!(s, fmi2Error);
    assert!(p.messages(fmi2Error).join("\n").contains("dvUnknown is NULL but nUnknown = 1"));
    let (p, _, _, _) = at_sample(json, true, SAMPLES[0]);
    assert_eq!(dd(&p, &[vr::QDD], &[vr::Q], &[f64::INFINITY]).0, fmi2Error);
    assert!(p.messages(fmi2Error).join("\n").contains("dvKnown[0] = inf is not finite"));
    // the other interface's unknowns: der(qd) is fine in ME
    let (p, _, _, _) = at_sample(json, true, SAMPLES[0]);
    assert_eq!(dd(&p, &[vr::QDD], &[vr::Q], &[1.0]).0, fmi2OK);
    // not before initialization
    let q = Plate::new(json, fmi2CoSimulation);
    assert_eq!(dd(&q, &[vr::TAU_HUB], &[vr::OMEGA], &[1.0]).0, fmi2Error);
    assert!(q.messages(fmi2Error).join("\n").contains("illegal call in state Instantiated"));
}

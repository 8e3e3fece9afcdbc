//! Randomized native-driver test of the REAL plate model through the generic
//! FMI 2.0 layer (`fmi2_layer::api::<PlateFmu>`), the way a C
//! importer calls it: thousands of random call sequences with random
//! arguments (NaN, ±inf, negative and huge values, NULL pointers, zero-length
//! arrays, random value references, random/foreign/corrupted FMU states,
//! garbage component and state pointers) against a reference state machine
//! written in this test (FMI 2.0 section 4.2.4).
//!
//! Asserted for every call: no panic reaches the caller (never fmi2Fatal,
//! never state Fatal), never fmi2OK for a call that is illegal in the current
//! state (and then fmi2Error, state unchanged, "illegal call in state" logged),
//! never fmi2OK for invalid arguments, the successor state of every
//! transition, and, where the outcome is determined, the exact status and the
//! values read back (set/get round trip, time after a step, status queries,
//! restored FMU states).
//!
//! Resources: a temp folder with config.json per configuration (small mode
//! counts so that assembly is fast): stiffened 2x2, nonlinear 2x2, and a
//! damped cfff linear 2x1. GUIDs from `variables::guid`.
//!
//! Directed tests at the end pin two properties the random pools probe
//! (`fmu_state_after_loose_rtol_restores`,
//! `extreme_valid_parameters_do_not_panic`); the pools include the values
//! that exercise them, and `FMI2_PLATE_RANDOM_ALL_VALUES=0` leaves them out;
//! `FMI2_PLATE_RANDOM_SEEDS=<n>` runs n other seeds (soak).

#![allow(non_upper_case_globals)]

use fmi2_layer::api;
use fmi2_layer::fmustate::FmuStateBox;
use fmi2_layer::instance::{Instance, MachineState};
use fmi2_layer::model::{Causality, FmuModel, VarKind, Variability};
use fmi2_layer::types::fmi2Status::*;
use fmi2_layer::types::*;
use rotating_plate::config::Config;
use rotating_plate::fmu::plate::variables::{self, vr};
use rotating_plate::fmu::plate::{PlateFmu, PlateState};
use std::collections::{HashMap, HashSet};
use std::ffi::CString;
use std::os::raw::c_void;
use std::ptr::{null, null_mut};
use std::time::Instant;

type M = PlateFmu;
use MachineState as S;

/// Bound on the internal integrator steps of one fmi2DoStep during the test
/// (wild parameters make the plate stiff; a capped step is discarded fast).
const MAX_STEPS_CAP: i32 = 300;

// ------------------------------------------------------------ harness

mod common;
use common::{callbacks, cstr, temp_dir, uri, Log};

/// One configuration: its resources folder, GUID and variable table.
struct Setup {
    label: &'static str,
    uri: String,
    guid: String,
    nd: usize,
    /// (causality, variability) per value reference and type.
    reals: HashMap<u32, (Causality, Variability)>,
    ints: HashMap<u32, (Causality, Variability)>,
    bools: HashSet<u32>,
    strings: HashSet<u32>,
}

impl Setup {
    fn new(label: &'static str, json: &str) -> Setup {
        let cfg = Config::from_json(json).unwrap();
        let dir = temp_dir(label);
        std::fs::write(dir.join("config.json"), json).unwrap();
        let model = PlateFmu::from_config(cfg.clone()).unwrap();
        let info = model.info();
        assert_eq!(info.guid, variables::guid(&cfg));
        let mut s = Setup {
            label,
            uri: uri(&dir),
            guid: variables::guid(&cfg),
            nd: cfg.n_states(),
            reals: HashMap::new(),
            ints: HashMap::new(),
            bools: HashSet::new(),
            strings: HashSet::new(),
        };
        for v in &info.variables {
            match v.kind {
                VarKind::Real { .. } => {
                    s.reals.insert(v.vr, (v.causality, v.variability));
                }
                VarKind::Integer { .. } => {
                    s.ints.insert(v.vr, (v.causality, v.variability));
                }
                VarKind::Boolean { .. } => {
                    s.bools.insert(v.vr);
                }
                VarKind::String { .. } => {
                    s.strings.insert(v.vr);
                }
            }
        }
        assert!(s.reals.contains_key(&vr::OMEGA) && s.reals.contains_key(&(vr::Q + s.nd as u32 - 1)));
        s
    }

    /// Value references to draw from: every variable of every type, plus
    /// neighbours and random ones.
    fn vr_pool(&self) -> Vec<u32> {
        let mut v: Vec<u32> = self.reals.keys().chain(self.ints.keys()).copied().collect();
        v.extend(self.bools.iter().copied());
        v.extend(self.strings.iter().copied());
        let nd = self.nd as u32;
        v.extend([
            0,
            3,
            9,
            39,
            99,
            u32::MAX,
            vr::Q + nd,
            vr::QD + nd,
            vr::Q_START + nd,
            vr::QD_START + nd,
            vr::Q_START + 99_999,
            vr::QD_START + 100_000,
            vr::Q - 1,
            500_000,
            0x8000_0000,
        ]);
        v.sort();
        v.dedup();
        v
    }
}

fn configs() -> Vec<(&'static str, &'static str)> {
    vec![
        ("stiffened", r#"{"modes":{"transverse":[2,2]}}"#),
        ("nonlinear", r#"{"level":"nonlinear","modes":{"transverse":[2,2],"inplane":[3,3]}}"#),
        (
            "cfff",
            r#"{"boundary":"cfff","level":"linear","modes":{"transverse":[2,1]},"damping":{"alpha":0.5,"beta":1e-5}}"#,
        ),
        ("averaged", r#"{"level":"averaged","modes":{"transverse":[2,2]},"initial":{"q":[1e-3,0,0,0]}}"#),
    ]
}

struct Fmu {
    c: fmi2Component,
    log: Box<Log>,
}

impl Fmu {
    fn new(s: &Setup, logging: bool) -> Fmu {
        let log = Box::new(Log::default());
        let cb = callbacks(&log);
        let name = CString::new(format!("random {}", s.label)).unwrap();
        let guid = CString::new(s.guid.clone()).unwrap();
        let loc = CString::new(s.uri.clone()).unwrap();
        let c = unsafe {
            api::instantiate::<M>(
                name.as_ptr(),
                fmi2CoSimulation,
                guid.as_ptr(),
                loc.as_ptr(),
                &cb,
                fmi2False,
                logging as fmi2Boolean,
            )
        };
        assert!(!c.is_null(), "instantiate {}: {:?}", s.label, log.take());
        Fmu { c, log }
    }
    fn state(&self) -> MachineState {
        unsafe { (*(self.c as *const Instance<M>)).state() }
    }
    /// The model's time, read directly (works in every state).
    fn time(&self) -> f64 {
        unsafe { (*(self.c as *const Instance<M>)).model().time() }
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { api::free_instance::<M>(self.c) };
    }
}

struct XorShift(u64);
impl XorShift {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn chance(&mut self, k: u64) -> bool {
        self.below(k) == 0
    }
    fn pick<T: Copy>(&mut self, v: &[T]) -> T {
        v[self.below(v.len() as u64) as usize]
    }
}

// ------------------------------------------------------------ reference

/// Where each function may be called (FMI 2.0 section 4.2.4, Co-Simulation;
/// written independently of the implementation's table).
fn legal(func: &str, s: MachineState) -> bool {
    let not_fatal = s != S::Fatal;
    match func {
        "setDebugLogging" | "reset" | "getFMUstate" | "setFMUstate" | "serializedSize" | "serialize"
        | "deserialize" => not_fatal,
        "freeFMUstate" | "freeInstance" => true,
        "setupExperiment" | "enter" => s == S::Instantiated,
        "exit" => s == S::InitializationMode,
        "terminate" => matches!(s, S::StepComplete | S::StepFailed),
        "doStep" => s == S::StepComplete,
        "getReal" | "getInteger" | "getBoolean" | "getString" | "directional" => {
            matches!(s, S::InitializationMode | S::StepComplete | S::Terminated | S::Error)
        }
        "setReal" | "setInteger" | "setBoolean" | "setString" | "setInputDerivatives" => {
            matches!(s, S::Instantiated | S::InitializationMode | S::StepComplete)
        }
        "getOutputDerivatives" => matches!(s, S::StepComplete | S::Terminated | S::Error),
        "status" => matches!(s, S::StepComplete | S::StepFailed | S::Terminated | S::Error),
        "cancel" => false, // only in stepInProgress, which never occurs (synchronous)
        _ => unreachable!("{func}"),
    }
}

/// May a variable of this causality/variability be set in this state? (All
/// parameters of the plate have initial="exact".)
fn settable(cv: (Causality, Variability), s: MachineState) -> bool {
    use Causality as C;
    use Variability as V;
    match cv {
        (_, V::Constant) => false,
        (C::Input, _) => matches!(s, S::Instantiated | S::InitializationMode | S::StepComplete),
        (C::Parameter, V::Fixed) => matches!(s, S::Instantiated | S::InitializationMode),
        (C::Parameter, V::Tunable) => matches!(s, S::Instantiated | S::InitializationMode | S::StepComplete),
        _ => false,
    }
}

/// What the test knows about a saved FMU state.
#[derive(Clone, Copy, Debug)]
struct Meta {
    machine: MachineState,
    time: f64,
    last_step: Option<fmi2Status>,
}

/// Values for fmi2SetReal (inputs, tunable parameters, q_start, ...).
const REALS: &[f64] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    0.3,
    0.45,
    -0.9,
    1e-3,
    0.002,
    1e-7,
    3.0,
    -3.5,
    10.0,
    100.0,
    7800.0,
    2.1e11,
    1e10,
    -1e10,
    1e300,
    -1e300,
    1e-300,
    5e-324,
    f64::MAX,
    f64::MIN_POSITIVE,
    f64::NAN,
    -f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
];

/// Values for the structural parameters (plate.*, material.*, hub.*):
/// REALS without the extremes that make the assembly panic although the
/// configuration validates (1e300 and f64::MAX for plate.a/b/E, 5e-324 for
/// E/rho): see `extreme_valid_parameters_do_not_panic`.
const PARAM_REALS: &[f64] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    0.3,
    0.45,
    -0.9,
    1e-3,
    0.002,
    1e-7,
    3.0,
    -3.5,
    10.0,
    100.0,
    7800.0,
    2.1e11,
    1e10,
    -1e10,
    -1e300,
    1e-300,
    f64::MIN_POSITIVE,
    f64::NAN,
    -f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
];

/// Values for solver.rtol in the reduced pool (`FMI2_PLATE_RANDOM_ALL_VALUES=0`):
/// below 1e-5, so that the loose tolerances pinned by
/// `fmu_state_after_loose_rtol_restores` are left out.
const RTOLS: &[f64] = &[1e-6, 1e-8, 1e-10, 1e-14, 9.9e-6, 1e-15, 0.0, -1e-6, 1.0, 2.0, f64::NAN, f64::INFINITY];

/// The value pools keep the values that triggered the two bugs this suite
/// found (both fixed); `FMI2_PLATE_RANDOM_ALL_VALUES=0` leaves them out.
fn all_values() -> bool {
    std::env::var("FMI2_PLATE_RANDOM_ALL_VALUES").map_or(true, |v| v != "0")
}

const LOOSE_RTOLS: &[f64] = &[1e-6, 1e-8, 1e-3, 0.5, 1e-5, 1e-14, 1e-15, 0.0, -1e-6, 1.0, f64::NAN, f64::INFINITY];

const INTS: &[i32] = &[-5, -1, 0, 1, 2, 7, 50, 300, 1000, 1_000_000, i32::MIN, i32::MAX];

struct Stats {
    calls: usize,
    by_fn: HashMap<&'static str, [usize; 2]>,
    step_ok: usize,
    step_discard: usize,
}

/// One random sequence of `n_calls` calls on a fresh instance of `s`;
/// `other` is an instance of a different configuration (foreign states).
fn random_sequence(s: &Setup, other: &Setup, seed: u64, n_calls: usize, stats: &mut Stats) {
    let mut rng = XorShift(seed);
    let mut f = Fmu::new(s, rng.chance(2));
    let g = Fmu::new(other, false);
    // foreign states and their serialized bytes
    let mut foreign_states: Vec<fmi2FMUstate> = Vec::new();
    let mut foreign_bytes: Vec<Vec<u8>> = Vec::new();
    unsafe {
        let mut st: fmi2FMUstate = null_mut();
        assert_eq!(api::get_fmu_state::<M>(g.c, &mut st), fmi2OK);
        let mut n = 0;
        assert_eq!(api::serialized_fmu_state_size::<M>(g.c, st, &mut n), fmi2OK);
        let mut b = vec![0u8; n];
        assert_eq!(api::serialize_fmu_state::<M>(g.c, st, b.as_mut_ptr() as *mut fmi2Byte, n), fmi2OK);
        foreign_states.push(st);
        foreign_bytes.push(b);
    }
    // readable memory that is neither an instance nor a state of this FMU
    let garbage: Vec<u64> =
        vec![0; std::mem::size_of::<Instance<M>>() / 8 + std::mem::size_of::<FmuStateBox>() / 8 + 64];
    let garbage_ptr = garbage.as_ptr() as *mut c_void;

    let pool = s.vr_pool();
    let (param_reals, rtols, tols): (&[f64], &[f64], &[f64]) = if all_values() {
        (REALS, LOOSE_RTOLS, &[1e-6, 1e-8, 1e-3, 0.5, 0.0, -1.0, f64::NAN, f64::INFINITY, 1e-20, 1.0])
    } else {
        // tolerances >= 1e-5 left out: see fmu_state_after_loose_rtol_restores
        (PARAM_REALS, RTOLS, &[1e-6, 1e-8, 1e-12, 2e-6, 0.0, -1.0, f64::NAN, f64::INFINITY, 1e-20, 1.0, 5.0])
    };
    let mut states: Vec<(fmi2FMUstate, Meta)> = Vec::new();
    let mut serialized: Vec<(Vec<u8>, Meta)> = Vec::new();
    let mut last_step: Option<fmi2Status> = Some(fmi2OK);
    let ctx = |i: usize| format!("[{} seed {seed:#x} call {i}]", s.label);

    for i in 0..n_calls {
        let before = f.state();
        // keep stepping bounded: the cap is (re)applied whenever the
        // instance may step (reset and restored states bring back 1e6)
        if before == S::StepComplete {
            unsafe {
                let mut ms = 0;
                assert_eq!(api::get_integer::<M>(f.c, &vr::MAX_STEPS, 1, &mut ms), fmi2OK, "{}", ctx(i));
                if ms > MAX_STEPS_CAP {
                    assert_eq!(api::set_integer::<M>(f.c, &vr::MAX_STEPS, 1, &MAX_STEPS_CAP), fmi2OK, "{}", ctx(i));
                }
            }
        }
        let t_before = f.time();
        f.log.take();
        let c = f.c;
        // now and then straight to step mode (else most calls would find
        // the instance before or after stepping)
        let pick = if before != S::StepComplete && rng.chance(6) { 31 } else { rng.below(32) };
        let (name, status): (&'static str, fmi2Status) = unsafe {
            match pick {
                0 => {
                    let tol_def = rng.below(2) as i32;
                    let tol = rng.pick(tols);
                    let start = rng.pick(&[0.0, 0.0, 1.5, -2.0, 1e6, f64::NAN, f64::INFINITY, -f64::INFINITY]);
                    let stop_def = rng.below(2) as i32;
                    let stop = rng.pick(&[10.0, 1e9, -1.0, 0.0, 1.5, f64::NAN, f64::INFINITY]);
                    let st = api::setup_experiment::<M>(c, tol_def, tol, start, stop_def, stop);
                    let ok = legal("setupExperiment", before)
                        && start.is_finite()
                        && (tol_def == 0 || (tol.is_finite() && (1e-14..1.0).contains(&tol)))
                        && (stop_def == 0 || (stop.is_finite() && stop >= start));
                    assert_eq!(st == fmi2OK, ok, "{} setupExperiment tol {tol_def}/{tol} start {start} stop {stop_def}/{stop} in {before:?}: {st:?}", ctx(i));
                    if ok {
                        assert_eq!(f.time(), start, "{} time after setupExperiment", ctx(i));
                    }
                    ("setupExperiment", st)
                }
                1 => {
                    let st = api::enter_initialization_mode::<M>(c);
                    if legal("enter", before) {
                        assert_eq!(st, fmi2OK, "{}", ctx(i));
                    }
                    ("enter", st)
                }
                2 => {
                    let st = api::exit_initialization_mode::<M>(c);
                    if legal("exit", before) {
                        assert_eq!(st, fmi2OK, "{} exit: {:?}", ctx(i), f.log.take());
                        last_step = Some(fmi2OK);
                    }
                    ("exit", st)
                }
                3 if rng.chance(4) => {
                    let st = api::terminate::<M>(c);
                    if legal("terminate", before) {
                        assert_eq!(st, fmi2OK, "{}", ctx(i));
                    }
                    ("terminate", st)
                }
                4 if rng.chance(3) => {
                    let st = api::reset::<M>(c);
                    if legal("reset", before) {
                        assert_eq!(st, fmi2OK, "{}", ctx(i));
                        assert_eq!(f.time(), 0.0, "{} time after reset", ctx(i));
                        last_step = Some(fmi2OK);
                    }
                    ("reset", st)
                }
                5 | 6 => {
                    // fmi2GetReal
                    let n = rng.below(5) as usize;
                    let r: Vec<u32> =
                        (0..n).map(|_| if rng.chance(3) { rng.next() as u32 } else { rng.pick(&pool) }).collect();
                    let mut out = vec![f64::NAN; n];
                    let null_arrays = rng.chance(8);
                    let st = if null_arrays {
                        api::get_real::<M>(c, null(), n, null_mut())
                    } else {
                        api::get_real::<M>(c, r.as_ptr(), n, out.as_mut_ptr())
                    };
                    let valid = (n == 0 || !null_arrays) && (null_arrays || r.iter().all(|x| s.reals.contains_key(x)));
                    if legal("getReal", before) {
                        assert_eq!(
                            st == fmi2OK,
                            valid,
                            "{} getReal {r:?} null={null_arrays} in {before:?}: {st:?} {:?}",
                            ctx(i),
                            f.log.take()
                        );
                    }
                    if st == fmi2OK && !null_arrays {
                        for (k, &x) in r.iter().enumerate() {
                            if x == vr::OMEGA_DOT || (vr::Q_START..vr::QD_START + s.nd as u32).contains(&x) {
                                assert!(out[k].is_finite(), "{} vr {x} = {}", ctx(i), out[k]);
                            }
                        }
                    }
                    ("getReal", st)
                }
                7..=9 => {
                    // fmi2SetReal
                    let n = rng.below(4) as usize;
                    let r: Vec<u32> = (0..n)
                        .map(|_| match rng.below(6) {
                            0 | 1 => rng.pick(&[vr::OMEGA, vr::OMEGA_DOT]),
                            2 => rng.next() as u32,
                            _ => rng.pick(&pool),
                        })
                        .collect();
                    let x: Vec<f64> = r
                        .iter()
                        .map(|&v| match v {
                            vr::SOLVER_RTOL => rng.pick(rtols),
                            vr::PLATE_A..=vr::HUB_THETA => rng.pick(param_reals),
                            _ => rng.pick(REALS),
                        })
                        .collect();
                    let null_arrays = rng.chance(10);
                    let st = if null_arrays {
                        if rng.chance(2) {
                            api::set_real::<M>(c, null(), n, x.as_ptr())
                        } else {
                            api::set_real::<M>(c, r.as_ptr(), n, null())
                        }
                    } else {
                        api::set_real::<M>(c, r.as_ptr(), n, x.as_ptr())
                    };
                    let layer_reject = (null_arrays && n > 0)
                        || r.iter()
                            .zip(&x)
                            .any(|(v, x)| !x.is_finite() || !s.reals.get(v).is_some_and(|&cv| settable(cv, before)));
                    let all_inputs = r.iter().all(|&v| v == vr::OMEGA || v == vr::OMEGA_DOT);
                    if !legal("setReal", before) || layer_reject {
                        assert_ne!(
                            st,
                            fmi2OK,
                            "{} setReal {r:?} = {x:?} null={null_arrays} in {before:?} must fail",
                            ctx(i)
                        );
                    } else if all_inputs {
                        // finite inputs are taken unless they leave the model's
                        // documented bound (docs/model.md §5.8), named in the log
                        let log = f.log.take();
                        let bounded = log.iter().any(|e| e.message.contains("beyond the model's bound"));
                        let large = x.iter().any(|x| x.abs() > 100.0);
                        assert!(
                            st == fmi2OK || (st == fmi2Error && bounded && large),
                            "{} setReal inputs {r:?} = {x:?}: {st:?} {log:?}",
                            ctx(i)
                        );
                        f.log.put_back(log);
                    }
                    // read back what was set (last write per vr wins)
                    if st == fmi2OK && n > 0 && legal("getReal", before) {
                        let mut last: HashMap<u32, f64> = HashMap::new();
                        for (&v, &y) in r.iter().zip(&x) {
                            last.insert(v, y);
                        }
                        for (v, y) in last {
                            let mut back = f64::NAN;
                            assert_eq!(api::get_real::<M>(c, &v, 1, &mut back), fmi2OK, "{}", ctx(i));
                            assert!(back == y, "{} vr {v} set to {y:e}, reads {back:e}", ctx(i));
                        }
                    }
                    ("setReal", st)
                }
                10 => {
                    // fmi2SetInteger
                    let n = rng.below(3) as usize;
                    let r: Vec<u32> =
                        (0..n).map(|_| if rng.chance(2) { vr::MAX_STEPS } else { rng.pick(&pool) }).collect();
                    let x: Vec<i32> = (0..n).map(|_| rng.pick(INTS)).collect();
                    let null_arrays = n > 0 && rng.chance(10);
                    let st = if null_arrays {
                        api::set_integer::<M>(c, r.as_ptr(), n, null())
                    } else {
                        api::set_integer::<M>(c, r.as_ptr(), n, x.as_ptr())
                    };
                    let layer_ok =
                        !null_arrays && r.iter().all(|v| s.ints.get(v).is_some_and(|&cv| settable(cv, before)));
                    let model_ok = x.iter().all(|&v| v >= 1);
                    let expect = legal("setInteger", before) && layer_ok && model_ok;
                    assert_eq!(st == fmi2OK, expect, "{} setInteger {r:?} = {x:?} in {before:?}: {st:?}", ctx(i));
                    ("setInteger", st)
                }
                11 => {
                    // fmi2SetBoolean: the only Boolean is a constant
                    let n = rng.below(3) as usize;
                    let r: Vec<u32> =
                        (0..n).map(|_| if rng.chance(2) { vr::ROTARY_INERTIA } else { rng.pick(&pool) }).collect();
                    let x: Vec<fmi2Boolean> = (0..n).map(|_| rng.pick(&[0, 1, -1, 2, i32::MIN])).collect();
                    let st = if n > 0 && rng.chance(8) {
                        api::set_boolean::<M>(c, null(), n, null())
                    } else {
                        api::set_boolean::<M>(c, r.as_ptr(), n, x.as_ptr())
                    };
                    assert_eq!(
                        st == fmi2OK,
                        legal("setBoolean", before) && n == 0,
                        "{} setBoolean {r:?} in {before:?}: {st:?}",
                        ctx(i)
                    );
                    ("setBoolean", st)
                }
                12 => {
                    // fmi2SetString: Strings are constants
                    let n = rng.below(3) as usize;
                    let owned: Vec<CString> = vec![
                        CString::new("linear").unwrap(),
                        CString::new("").unwrap(),
                        CString::new(vec![0xff, 0xfe]).unwrap(),
                    ];
                    let r: Vec<u32> = (0..n).map(|_| if rng.chance(2) { vr::LEVEL } else { rng.pick(&pool) }).collect();
                    let x: Vec<fmi2String> = (0..n)
                        .map(|_| if rng.chance(4) { null() } else { owned[rng.below(3) as usize].as_ptr() })
                        .collect();
                    let st = api::set_string::<M>(c, r.as_ptr(), n, x.as_ptr());
                    assert_eq!(
                        st == fmi2OK,
                        legal("setString", before) && n == 0,
                        "{} setString {r:?} in {before:?}: {st:?}",
                        ctx(i)
                    );
                    ("setString", st)
                }
                13 => {
                    // fmi2GetInteger / Boolean / String
                    let n = rng.below(4) as usize;
                    let r: Vec<u32> = (0..n).map(|_| rng.pick(&pool)).collect();
                    let null_arrays = n > 0 && rng.chance(8);
                    match rng.below(3) {
                        0 => {
                            let mut out = vec![0; n];
                            let st = if null_arrays {
                                api::get_integer::<M>(c, r.as_ptr(), n, null_mut())
                            } else {
                                api::get_integer::<M>(c, r.as_ptr(), n, out.as_mut_ptr())
                            };
                            let valid = !null_arrays && r.iter().all(|v| s.ints.contains_key(v));
                            if legal("getInteger", before) {
                                assert_eq!(st == fmi2OK, valid, "{} getInteger {r:?}: {st:?}", ctx(i));
                            }
                            if st == fmi2OK {
                                for (k, &v) in r.iter().enumerate() {
                                    if v == vr::N_STATES {
                                        assert_eq!(out[k], s.nd as i32);
                                    }
                                    if v == vr::MAX_STEPS {
                                        assert!(out[k] >= 1);
                                    }
                                }
                            }
                            ("getInteger", st)
                        }
                        1 => {
                            let mut out = vec![7; n];
                            let st = if null_arrays {
                                api::get_boolean::<M>(c, null(), n, out.as_mut_ptr())
                            } else {
                                api::get_boolean::<M>(c, r.as_ptr(), n, out.as_mut_ptr())
                            };
                            let valid = !null_arrays && r.iter().all(|v| s.bools.contains(v));
                            if legal("getBoolean", before) {
                                assert_eq!(st == fmi2OK, valid, "{} getBoolean {r:?}: {st:?}", ctx(i));
                            }
                            if st == fmi2OK {
                                assert!(out.iter().all(|&b| b == fmi2True || b == fmi2False));
                            }
                            ("getBoolean", st)
                        }
                        _ => {
                            let mut out: Vec<fmi2String> = vec![null(); n];
                            let st = if null_arrays {
                                api::get_string::<M>(c, r.as_ptr(), n, null_mut())
                            } else {
                                api::get_string::<M>(c, r.as_ptr(), n, out.as_mut_ptr())
                            };
                            let valid = !null_arrays && r.iter().all(|v| s.strings.contains(v));
                            if legal("getString", before) {
                                assert_eq!(st == fmi2OK, valid, "{} getString {r:?}: {st:?}", ctx(i));
                            }
                            if st == fmi2OK {
                                for &p in &out {
                                    assert!(!p.is_null());
                                    assert!(!cstr(p).is_empty());
                                }
                            }
                            ("getString", st)
                        }
                    }
                }
                14..=18 => {
                    // fmi2DoStep
                    let tm = f.time();
                    let t = match rng.below(12) {
                        0 => tm + 0.25,
                        1 => tm - 1e-3,
                        2 => f64::NAN,
                        3 => -f64::INFINITY,
                        4 | 5 => tm * (1.0 + 1e-13) + 1e-13, // within the tolerance
                        _ => tm,
                    };
                    let h = rng.pick(&[
                        1e-3,
                        1e-3,
                        1e-3,
                        2e-3,
                        5e-4,
                        1e-2,
                        3e-3,
                        0.05,
                        1e-300,
                        5e-324,
                        0.0,
                        -0.0,
                        -1e-3,
                        f64::NAN,
                        f64::INFINITY,
                        -f64::INFINITY,
                    ]);
                    let st = api::do_step::<M>(c, t, h, rng.below(3) as fmi2Boolean);
                    let args_ok =
                        h.is_finite() && h > 0.0 && t.is_finite() && (t - tm).abs() <= 1e-9 * tm.abs().max(1.0);
                    if legal("doStep", before) {
                        if args_ok {
                            assert!(
                                matches!(st, fmi2OK | fmi2Discard),
                                "{} doStep t={t} h={h}: {st:?} {:?}",
                                ctx(i),
                                f.log.take()
                            );
                            if st == fmi2OK {
                                assert_eq!(f.time(), tm + h, "{} time after a step", ctx(i));
                                stats.step_ok += 1;
                            } else {
                                assert_eq!(f.time(), tm, "{} a discarded step moved the time", ctx(i));
                                stats.step_discard += 1;
                            }
                            last_step = Some(st);
                        } else {
                            assert_eq!(st, fmi2Error, "{} doStep t={t} (FMU {tm}) h={h} must fail", ctx(i));
                            assert_eq!(f.state(), S::Error, "{} a refused step: fmi2Error is sticky", ctx(i));
                            assert_eq!(f.time(), tm);
                        }
                    }
                    ("doStep", st)
                }
                19 => {
                    // fmi2GetFMUstate: new, reuse, NULL
                    let meta = Meta { machine: before, time: t_before, last_step };
                    match rng.below(6) {
                        0 => ("getFMUstate", api::get_fmu_state::<M>(c, null_mut())),
                        1 if !states.is_empty() => {
                            let k = rng.below(states.len() as u64) as usize;
                            let p0 = states[k].0;
                            let st = api::get_fmu_state::<M>(c, &mut states[k].0);
                            if legal("getFMUstate", before) {
                                assert_eq!(st, fmi2OK, "{}", ctx(i));
                            }
                            assert_eq!(states[k].0, p0, "{} a reused state moved", ctx(i));
                            if st == fmi2OK {
                                states[k].1 = meta;
                            }
                            ("getFMUstate", st)
                        }
                        2 => {
                            // *FMUstate is garbage: refused
                            let mut p = garbage_ptr;
                            let st = api::get_fmu_state::<M>(c, &mut p);
                            assert_ne!(st, fmi2OK, "{} getFMUstate into a foreign *FMUstate", ctx(i));
                            assert_eq!(p, garbage_ptr);
                            ("getFMUstate", st)
                        }
                        _ => {
                            let mut p: fmi2FMUstate = null_mut();
                            let st = api::get_fmu_state::<M>(c, &mut p);
                            if legal("getFMUstate", before) {
                                assert_eq!(st, fmi2OK, "{}", ctx(i));
                            }
                            if st == fmi2OK {
                                assert!(!p.is_null());
                                states.push((p, meta));
                            }
                            ("getFMUstate", st)
                        }
                    }
                }
                20 | 21 => {
                    // fmi2SetFMUstate: own, foreign, NULL, garbage
                    match rng.below(8) {
                        0 => {
                            let st = api::set_fmu_state::<M>(c, foreign_states[0]);
                            assert_ne!(st, fmi2OK, "{} foreign state accepted", ctx(i));
                            // refused with fmi2Error, which is sticky
                            assert_eq!(f.state(), S::Error, "{} foreign state", ctx(i));
                            ("setFMUstate", st)
                        }
                        1 => ("setFMUstate", api::set_fmu_state::<M>(c, null_mut())),
                        2 => ("setFMUstate", api::set_fmu_state::<M>(c, garbage_ptr)),
                        _ if !states.is_empty() => {
                            let k = rng.below(states.len() as u64) as usize;
                            let (p, meta) = states[k];
                            let st = api::set_fmu_state::<M>(c, p);
                            if legal("setFMUstate", before) {
                                assert_eq!(
                                    st,
                                    fmi2OK,
                                    "{} setFMUstate of own state {meta:?} in {before:?}: {:?}",
                                    ctx(i),
                                    f.log.take()
                                );
                                assert_eq!(f.state(), meta.machine, "{} machine state after restore", ctx(i));
                                assert_eq!(f.time(), meta.time, "{} time after restore", ctx(i));
                                last_step = meta.last_step;
                            }
                            ("setFMUstate", st)
                        }
                        _ => ("setFMUstate", api::set_fmu_state::<M>(c, null_mut())),
                    }
                }
                22 => {
                    // fmi2FreeFMUstate
                    match rng.below(5) {
                        0 => ("freeFMUstate", api::free_fmu_state::<M>(c, null_mut())),
                        1 => {
                            let mut p: fmi2FMUstate = null_mut();
                            ("freeFMUstate", api::free_fmu_state::<M>(c, &mut p))
                        }
                        2 => {
                            let mut p = garbage_ptr;
                            let st = api::free_fmu_state::<M>(c, &mut p);
                            assert_ne!(st, fmi2OK, "{} freeing a garbage state", ctx(i));
                            ("freeFMUstate", st)
                        }
                        _ if !states.is_empty() => {
                            let k = rng.below(states.len() as u64) as usize;
                            let (mut p, _) = states.swap_remove(k);
                            let st = api::free_fmu_state::<M>(c, &mut p);
                            assert_eq!(st, fmi2OK, "{}", ctx(i));
                            assert!(p.is_null());
                            ("freeFMUstate", st)
                        }
                        _ => ("freeFMUstate", api::free_fmu_state::<M>(c, null_mut())),
                    }
                }
                23 => {
                    // size + serialize, with bad sizes / pointers
                    if states.is_empty() || rng.chance(5) {
                        let mut n = 0usize;
                        let st = match rng.below(3) {
                            0 => api::serialized_fmu_state_size::<M>(c, null_mut(), &mut n),
                            1 => api::serialized_fmu_state_size::<M>(c, garbage_ptr, &mut n),
                            _ => api::serialized_fmu_state_size::<M>(
                                c,
                                states.first().map_or(null_mut(), |s| s.0),
                                null_mut(),
                            ),
                        };
                        assert_ne!(st, fmi2OK, "{}", ctx(i));
                        ("serializedSize", st)
                    } else {
                        let k = rng.below(states.len() as u64) as usize;
                        let (p, meta) = states[k];
                        let mut n = 0usize;
                        let mut st = api::serialized_fmu_state_size::<M>(c, p, &mut n);
                        if legal("serializedSize", before) {
                            assert_eq!(st, fmi2OK, "{}", ctx(i));
                            let mut b = vec![0u8; n + 8];
                            match rng.below(4) {
                                0 => {
                                    let st2 = api::serialize_fmu_state::<M>(
                                        c,
                                        p,
                                        b.as_mut_ptr() as *mut fmi2Byte,
                                        n.saturating_sub(1 + rng.below(4) as usize),
                                    );
                                    assert_eq!(st2, fmi2Error, "{} buffer too small", ctx(i));
                                    st = st2;
                                }
                                1 => {
                                    let st2 = api::serialize_fmu_state::<M>(c, p, null_mut(), n);
                                    assert_eq!(st2, fmi2Error, "{} NULL buffer", ctx(i));
                                    st = st2;
                                }
                                _ => {
                                    let big = n + rng.below(9) as usize;
                                    let st2 = api::serialize_fmu_state::<M>(c, p, b.as_mut_ptr() as *mut fmi2Byte, big);
                                    assert_eq!(st2, fmi2OK, "{}", ctx(i));
                                    assert!(b[n..].iter().all(|&x| x == 0), "{} wrote past the size", ctx(i));
                                    b.truncate(n);
                                    serialized.push((b, meta));
                                }
                            }
                        }
                        ("serialize", st)
                    }
                }
                24 | 25 => {
                    // fmi2DeSerializeFMUstate: own, corrupted, foreign, crafted, NULL
                    let mut p: fmi2FMUstate = null_mut();
                    match rng.below(6) {
                        0 if !serialized.is_empty() => {
                            let (mut b, _) = serialized[rng.below(serialized.len() as u64) as usize].clone();
                            let k = rng.below(b.len() as u64) as usize;
                            match rng.below(3) {
                                0 => b.truncate(k),
                                1 => b[k] ^= 1 << rng.below(8),
                                _ => b.push(rng.next() as u8),
                            }
                            let st =
                                api::de_serialize_fmu_state::<M>(c, b.as_ptr() as *const fmi2Byte, b.len(), &mut p);
                            assert_ne!(st, fmi2OK, "{} corrupted state accepted", ctx(i));
                            assert!(p.is_null());
                            ("deserialize", st)
                        }
                        1 => {
                            let b = &foreign_bytes[0];
                            let st =
                                api::de_serialize_fmu_state::<M>(c, b.as_ptr() as *const fmi2Byte, b.len(), &mut p);
                            assert_ne!(st, fmi2OK, "{} foreign serialized state accepted", ctx(i));
                            ("deserialize", st)
                        }
                        2 => {
                            let st = match rng.below(3) {
                                0 => api::de_serialize_fmu_state::<M>(c, null(), 1 + rng.below(100) as usize, &mut p),
                                1 => api::de_serialize_fmu_state::<M>(c, null(), 0, &mut p),
                                _ => api::de_serialize_fmu_state::<M>(
                                    c,
                                    garbage.as_ptr() as *const fmi2Byte,
                                    64,
                                    null_mut(),
                                ),
                            };
                            assert_ne!(st, fmi2OK, "{}", ctx(i));
                            ("deserialize", st)
                        }
                        3 if !serialized.is_empty() => {
                            // crafted: valid envelope and checksum, mutated model bytes
                            let (b, _) = &serialized[rng.below(serialized.len() as u64) as usize];
                            let crafted = craft(&mut rng, b, &s.guid, other);
                            let st = api::de_serialize_fmu_state::<M>(
                                c,
                                crafted.as_ptr() as *const fmi2Byte,
                                crafted.len(),
                                &mut p,
                            );
                            if st == fmi2OK {
                                let st2 = api::set_fmu_state::<M>(c, p);
                                let after = f.state();
                                assert!(matches!(st2, fmi2OK | fmi2Error), "{} crafted state: {st2:?}", ctx(i));
                                if st2 == fmi2Error && legal("setFMUstate", before) {
                                    assert!(
                                        after == before || after == S::Error,
                                        "{} crafted state refused: {before:?} -> {after:?}",
                                        ctx(i)
                                    );
                                }
                                last_step = None; // unknown from here
                                assert_eq!(api::free_fmu_state::<M>(c, &mut p), fmi2OK);
                                ("setFMUstate", st2)
                            } else {
                                ("deserialize", st)
                            }
                        }
                        _ if !serialized.is_empty() => {
                            let (b, meta) = serialized[rng.below(serialized.len() as u64) as usize].clone();
                            let st =
                                api::de_serialize_fmu_state::<M>(c, b.as_ptr() as *const fmi2Byte, b.len(), &mut p);
                            if legal("deserialize", before) {
                                assert_eq!(st, fmi2OK, "{} own serialized state refused: {:?}", ctx(i), f.log.take());
                                states.push((p, meta));
                            }
                            ("deserialize", st)
                        }
                        _ => ("deserialize", api::de_serialize_fmu_state::<M>(c, null(), 0, &mut p)),
                    }
                }
                26 => {
                    // status queries
                    let kind = rng.below(6) as i32 - 1;
                    let null_value = rng.chance(6);
                    let which = rng.below(4);
                    let (st, good) = match which {
                        0 => {
                            let mut v = fmi2Fatal;
                            let st = if null_value {
                                api::get_status::<M>(c, kind, null_mut())
                            } else {
                                api::get_status::<M>(c, kind, &mut v)
                            };
                            if st == fmi2OK {
                                if let Some(ls) = last_step {
                                    assert_eq!(v, ls, "{} fmi2DoStepStatus", ctx(i));
                                }
                            }
                            (st, kind == fmi2DoStepStatus)
                        }
                        1 => {
                            let mut v = f64::NAN;
                            let st = if null_value {
                                api::get_real_status::<M>(c, kind, null_mut())
                            } else {
                                api::get_real_status::<M>(c, kind, &mut v)
                            };
                            if st == fmi2OK {
                                assert_eq!(v, f.time(), "{} fmi2LastSuccessfulTime", ctx(i));
                            }
                            (st, kind == fmi2LastSuccessfulTime)
                        }
                        2 => {
                            let mut v = 7;
                            let st = if null_value {
                                api::get_integer_status::<M>(c, kind, null_mut())
                            } else {
                                api::get_integer_status::<M>(c, kind, &mut v)
                            };
                            (st, false)
                        }
                        _ => {
                            let mut v = 7;
                            let st = if null_value {
                                api::get_boolean_status::<M>(c, kind, null_mut())
                            } else {
                                api::get_boolean_status::<M>(c, kind, &mut v)
                            };
                            if st == fmi2OK {
                                assert_eq!(v, fmi2False);
                            }
                            (st, kind == fmi2Terminated)
                        }
                    };
                    if legal("status", before) {
                        let valid_kind = (0..=3).contains(&kind);
                        let expect = if !valid_kind || null_value {
                            fmi2Error
                        } else if good {
                            fmi2OK
                        } else {
                            fmi2Discard
                        };
                        assert_eq!(st, expect, "{} status fn {which} kind {kind} null {null_value}", ctx(i));
                    }
                    ("status", st)
                }
                27 => {
                    // fmi2SetDebugLogging
                    let on = rng.pick(&[0, 1, -3]);
                    let n = rng.below(4) as usize;
                    let names: Vec<CString> = [
                        "logAll",
                        "logStatusError",
                        "logStatusDiscard",
                        "logStatusWarning",
                        "logStatusFatal",
                        "bogus",
                        "",
                    ]
                    .iter()
                    .map(|s| CString::new(*s).unwrap())
                    .collect();
                    let mut valid = true;
                    let cats: Vec<fmi2String> = (0..n)
                        .map(|_| {
                            let k = rng.below(names.len() as u64 + 1) as usize;
                            if k >= names.len() {
                                valid = false;
                                null()
                            } else {
                                valid &= k < 5;
                                names[k].as_ptr()
                            }
                        })
                        .collect();
                    let null_array = n > 0 && rng.chance(8);
                    let st = api::set_debug_logging::<M>(c, on, n, if null_array { null() } else { cats.as_ptr() });
                    if legal("setDebugLogging", before) {
                        assert_eq!(
                            st == fmi2OK,
                            n == 0 || (!null_array && valid),
                            "{} setDebugLogging n={n} null={null_array}",
                            ctx(i)
                        );
                    }
                    ("setDebugLogging", st)
                }
                28 => {
                    // unsupported functions (always fmi2Error) and directional derivatives
                    let vrs = [vr::TAU_HUB, vr::OMEGA];
                    let order = [1, 1];
                    let mut out = [0.0; 2];
                    let (name, st) = match rng.below(4) {
                        0 => ("cancel", api::cancel_step::<M>(c)),
                        1 => (
                            "directional",
                            api::get_directional_derivative::<M>(
                                c,
                                vrs.as_ptr(),
                                1,
                                vrs[1..].as_ptr(),
                                1,
                                [1.0].as_ptr(),
                                out.as_mut_ptr(),
                            ),
                        ),
                        2 => (
                            "setInputDerivatives",
                            api::set_real_input_derivatives::<M>(
                                c,
                                vrs[1..].as_ptr(),
                                1,
                                order.as_ptr(),
                                [0.5].as_ptr(),
                            ),
                        ),
                        _ => (
                            "getOutputDerivatives",
                            api::get_real_output_derivatives::<M>(c, vrs.as_ptr(), 2, order.as_ptr(), out.as_mut_ptr()),
                        ),
                    };
                    if name == "directional" {
                        // supported: fmi2OK (finite) where legal, fmi2Error elsewhere
                        assert!(st == fmi2Error || (st == fmi2OK && out[0].is_finite()), "{} {name}: {st:?}", ctx(i));
                    } else {
                        assert_eq!(st, fmi2Error, "{} {name} is not supported", ctx(i));
                    }
                    (name, st)
                }
                29 => {
                    // calls on NULL and on a garbage component: fmi2Error, no crash
                    let comp = if rng.chance(2) { null_mut() } else { garbage_ptr };
                    let mut x = 0.0;
                    let st = match rng.below(8) {
                        0 => api::do_step::<M>(comp, 0.0, 1e-3, 0),
                        1 => api::get_real::<M>(comp, &vr::OMEGA, 1, &mut x),
                        2 => api::set_real::<M>(comp, &vr::OMEGA, 1, &1.0),
                        3 => api::reset::<M>(comp),
                        4 => api::enter_initialization_mode::<M>(comp),
                        5 => api::get_fmu_state::<M>(comp, &mut null_mut()),
                        6 => api::set_debug_logging::<M>(comp, 1, 0, null()),
                        _ => {
                            api::free_instance::<M>(comp);
                            fmi2Error
                        }
                    };
                    assert_eq!(st, fmi2Error, "{} call on a NULL/garbage component", ctx(i));
                    assert_eq!(cstr(api::get_version()), "2.0");
                    assert_eq!(cstr(api::get_types_platform()), "default");
                    // not a call on f: check the bookkeeping below against f anyway
                    ("nullComponent", fmi2Error)
                }
                30 => {
                    random_instantiate(&mut rng, s, other, &ctx(i));
                    ("instantiate", fmi2OK)
                }
                _ => {
                    if rng.chance(4) {
                        // a new main instance (states belong to the old one)
                        for (mut p, _) in states.drain(..) {
                            assert_eq!(api::free_fmu_state::<M>(c, &mut p), fmi2OK);
                        }
                        f = Fmu::new(s, rng.chance(2));
                        last_step = Some(fmi2OK);
                        ("freeInstance", fmi2OK)
                    } else {
                        // bring the instance back to a stepping state quickly
                        drive_to_step_complete(&f, &ctx(i));
                        if f.state() == S::StepComplete && before != S::StepComplete {
                            last_step = Some(fmi2OK);
                        }
                        ("drive", fmi2OK)
                    }
                }
            }
        };
        stats.calls += 1;
        stats.by_fn.entry(name).or_default()[(status == fmi2OK) as usize] += 1;
        let after = f.state();
        let log = f.log.take();
        assert_ne!(status, fmi2Fatal, "{} {name}: fmi2Fatal, log {log:?}", ctx(i));
        assert_ne!(after, S::Fatal, "{} {name}: state Fatal, log {log:?}", ctx(i));
        assert!(!log.iter().any(|e| e.status == fmi2Fatal), "{} {name}: fatal message {log:?}", ctx(i));
        if matches!(name, "nullComponent" | "instantiate" | "freeInstance" | "drive") {
            continue;
        }
        if !legal(name, before) {
            assert_eq!(status, fmi2Error, "{} {name} in {before:?} must fail", ctx(i));
            assert!(log.iter().any(|e| e.message.contains("illegal call in state")), "{} {name}: {log:?}", ctx(i));
        }
        // fmi2Error is sticky
        if status == fmi2Error {
            assert_eq!(after, S::Error, "{} {name} -> fmi2Error", ctx(i));
        }
        // Error and Discard always reach the logger
        if status == fmi2Error {
            assert!(
                log.iter().any(|e| e.status == fmi2Error && !e.message.is_empty()),
                "{} {name}: fmi2Error without message",
                ctx(i)
            );
        }
        if status == fmi2Discard {
            assert!(log.iter().any(|e| e.status == fmi2Discard), "{} {name}: fmi2Discard without message", ctx(i));
        }
        match (name, status) {
            ("enter", fmi2OK) => assert_eq!(after, S::InitializationMode),
            ("exit", fmi2OK) => assert_eq!(after, S::StepComplete),
            ("terminate", fmi2OK) => assert_eq!(after, S::Terminated),
            ("reset", fmi2OK) => assert_eq!(after, S::Instantiated),
            ("setFMUstate", _) | (_, fmi2Error) => {}
            ("doStep", fmi2Discard) => assert!(after == before || after == S::StepFailed),
            _ => assert_eq!(after, before, "{} {name} -> {status:?} changed the state", ctx(i)),
        }
        // fmi2Error is sticky: recover often, and often straight into step mode
        if matches!(after, S::Error | S::StepFailed) && rng.chance(2) {
            assert_eq!(unsafe { api::reset::<M>(f.c) }, fmi2OK);
            last_step = Some(fmi2OK);
            if rng.chance(2) {
                drive_to_step_complete(&f, &ctx(i));
            }
        }
    }
    unsafe {
        for (mut p, _) in states.drain(..) {
            assert_eq!(api::free_fmu_state::<M>(f.c, &mut p), fmi2OK);
        }
        for mut p in foreign_states.drain(..) {
            assert_eq!(api::free_fmu_state::<M>(g.c, &mut p), fmi2OK);
        }
    }
}

/// Setup → InitializationMode → StepComplete from wherever the instance is
/// (reset first from Terminated/Error), with start time 0.
fn drive_to_step_complete(f: &Fmu, ctx: &str) {
    unsafe {
        if matches!(f.state(), S::Terminated | S::Error) {
            assert_eq!(api::reset::<M>(f.c), fmi2OK, "{ctx}");
        }
        if f.state() == S::Instantiated {
            assert_eq!(api::setup_experiment::<M>(f.c, 0, 0.0, 0.0, 0, 0.0), fmi2OK, "{ctx}");
            assert_eq!(api::enter_initialization_mode::<M>(f.c), fmi2OK, "{ctx}");
        }
        if f.state() == S::InitializationMode {
            let st = api::exit_initialization_mode::<M>(f.c);
            if st != fmi2OK {
                // a start value set beyond its bound (docs/model.md §5.8) is
                // refused by name; from the defaults the start is legal
                let log = f.log.take();
                assert!(log.iter().any(|e| e.message.contains("initial state")), "{ctx} {st:?} {log:?}");
                assert_eq!(api::reset::<M>(f.c), fmi2OK, "{ctx}");
                assert_eq!(api::setup_experiment::<M>(f.c, 0, 0.0, 0.0, 0, 0.0), fmi2OK, "{ctx}");
                assert_eq!(api::enter_initialization_mode::<M>(f.c), fmi2OK, "{ctx}");
                assert_eq!(api::exit_initialization_mode::<M>(f.c), fmi2OK, "{ctx} {:?}", f.log.take());
            }
        }
        assert_eq!(f.state(), S::StepComplete, "{ctx}");
    }
}

/// A state with a valid envelope and checksum whose model bytes are mutated:
/// bytes flipped, cut or appended, or the decoded [`PlateState`] spoiled
/// (another structure, non-finite or absurd numbers, counters over the
/// limit, Model Exchange states of another length) and encoded again.
fn craft(rng: &mut XorShift, bytes: &[u8], guid: &str, other: &Setup) -> Vec<u8> {
    let mut b = FmuStateBox::deserialize(bytes, guid).expect("own serialized state");
    let m = &mut b.model;
    let mut st: PlateState = postcard::from_bytes(m).expect("own model state");
    let absurd = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1e300, 1e300, -1.0, 0.0, 1e18];
    match rng.below(10) {
        0 => {
            let k = rng.below(m.len() as u64) as usize;
            m[k] ^= 1 << rng.below(8);
        }
        1 => {
            let k = rng.below(m.len() as u64) as usize;
            m.truncate(k);
        }
        2 => m.extend((0..1 + rng.below(16)).map(|_| rng.next() as u8)),
        3 => {
            // the configuration text of another structure
            st.config = Config::from_json(other_json(other)).unwrap().canonical();
            *m = postcard::to_stdvec(&st).unwrap();
        }
        4 => {
            // an absurd length (varint) in place of the configuration's
            let v = rng.pick(&[u64::MAX, u64::MAX / 2, 1 << 40, m.len() as u64, 0]);
            let mut n = postcard::to_stdvec(&v).unwrap();
            n.extend_from_slice(&m[1..]);
            *m = n;
        }
        5 => {
            // non-finite or absurd numbers among the state's floats
            let v = rng.pick(&absurd);
            match rng.below(4) {
                0 => st.omega = v,
                1 => st.t_start = v,
                2 => st.tau_drive = v,
                _ => {
                    if let Some(sim) = &mut st.sim {
                        let mut f = sim.integrator.floats_mut();
                        let k = rng.below(f.len() as u64) as usize;
                        *f[k] = v;
                    }
                }
            }
            *m = postcard::to_stdvec(&st).unwrap();
        }
        6 => {
            st.max_steps = rng.pick(&[0i32, -1, i32::MIN, 1, i32::MAX]);
            *m = postcard::to_stdvec(&st).unwrap();
        }
        7 => {
            // counters over the limit, or another dimension
            if let Some(sim) = &mut st.sim {
                if rng.chance(2) {
                    let mut c = sim.integrator.counters_mut();
                    let k = rng.below(c.len() as u64) as usize;
                    *c[k] = rng.pick(&[u64::MAX, rotating_plate::integrators::MAX_SAVED_COUNT + 1]);
                } else {
                    sim.integrator.step_mut().y.push(0.0);
                }
            }
            *m = postcard::to_stdvec(&st).unwrap();
        }
        8 => {
            // Model Exchange states of another length
            let (t, mut x) = st.me.take().unwrap_or((0.0, vec![0.0; 3]));
            x.push(0.0);
            st.me = Some((t, x));
            *m = postcard::to_stdvec(&st).unwrap();
        }
        _ => {
            // a random layer state
            b.layer.machine = MachineState::from_u8(rng.below(5) as u8).unwrap();
        }
    }
    b.serialize()
}

fn other_json(s: &Setup) -> &'static str {
    configs().into_iter().find(|(l, _)| *l == s.label).unwrap().1
}

/// fmi2Instantiate with random arguments: non-NULL exactly when all are right.
fn random_instantiate(rng: &mut XorShift, s: &Setup, other: &Setup, ctx: &str) {
    static BAD_DIRS: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    let bad = BAD_DIRS.get_or_init(|| {
        let empty = temp_dir("empty");
        let badjson = temp_dir("bad json");
        std::fs::write(badjson.join("config.json"), "{\"modes\": [").unwrap();
        let invalid = temp_dir("invalid");
        std::fs::write(invalid.join("config.json"), r#"{"plate":{"h":5.0}}"#).unwrap();
        let unknown = temp_dir("unknown field");
        std::fs::write(unknown.join("config.json"), r#"{"modes":{"transverse":[2,2]},"colour":"red"}"#).unwrap();
        vec![uri(&empty), uri(&badjson), uri(&invalid), uri(&unknown)]
    });
    let log = Box::new(Log::default());
    let cb = callbacks(&log);
    let no_logger = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: null_mut(),
    };
    let names = [None, Some(""), Some("x"), Some("a name with spaces")];
    let name = rng.pick(&names);
    let ty = rng.pick(&[fmi2CoSimulation, fmi2CoSimulation, fmi2ModelExchange, 2, -1]);
    // (guid, uri, consistent)
    let (guid, loc): (Option<String>, Option<String>) = match rng.below(9) {
        0 => (None, Some(s.uri.clone())),
        1 => (Some(s.guid.clone()), None),
        2 => (Some(other.guid.clone()), Some(s.uri.clone())),
        3 => (Some("{garbage}".into()), Some(s.uri.clone())),
        4 => (Some(s.guid.clone()), Some(bad[rng.below(bad.len() as u64) as usize].clone())),
        5 => (
            Some(s.guid.clone()),
            Some(
                rng.pick(&["http://example.org/r", "file:///tmp/%zz", "file:///nonexistent/resources", "", "file://"])
                    .to_string(),
            ),
        ),
        6 => (Some(s.guid.clone()), Some(s.uri[7..].to_string())),
        7 => (Some(other.guid.clone()), Some(other.uri.clone())),
        _ => (Some(s.guid.clone()), Some(s.uri.clone())),
    };
    let fns: *const fmi2CallbackFunctions = match rng.below(6) {
        0 => null(),
        1 => &no_logger,
        _ => &cb,
    };
    let right = name.is_some_and(|n| !n.is_empty())
        && (ty == fmi2CoSimulation || ty == fmi2ModelExchange)
        && !fns.is_null()
        && ((guid.as_deref() == Some(&s.guid) && loc.as_deref() == Some(&s.uri))
            || (guid.as_deref() == Some(&other.guid) && loc.as_deref() == Some(&other.uri)));
    let cn = name.map(|n| CString::new(n).unwrap());
    let cg = guid.map(|g| CString::new(g).unwrap());
    let cl = loc.map(|l| CString::new(l).unwrap());
    let p = |o: &Option<CString>| o.as_ref().map_or(null(), |s| s.as_ptr());
    let c = unsafe { api::instantiate::<M>(p(&cn), ty, p(&cg), p(&cl), fns, rng.below(2) as i32, rng.below(2) as i32) };
    assert_eq!(
        !c.is_null(),
        right,
        "{ctx} instantiate name {cn:?} type {ty} guid {cg:?} loc {cl:?} callbacks {fns:?}: {:?}",
        log.take()
    );
    let entries = log.take();
    assert!(!entries.iter().any(|e| e.status == fmi2Fatal), "{ctx} {entries:?}");
    if !right && std::ptr::eq(fns, &cb) {
        assert!(entries.iter().any(|e| e.status == fmi2Error), "{ctx} refused instantiate logged nothing");
    }
    if !c.is_null() {
        unsafe {
            if rng.chance(2) {
                assert_eq!(api::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
                assert_eq!(api::enter_initialization_mode::<M>(c), fmi2OK);
                assert_eq!(api::exit_initialization_mode::<M>(c), fmi2OK);
                // fmi2DoStep is a Co-Simulation function: an error on a
                // Model Exchange instance
                let want = if ty == fmi2CoSimulation { fmi2OK } else { fmi2Error };
                assert_eq!(api::do_step::<M>(c, 0.0, 1e-3, 1), want, "{ctx} doStep on fmuType {ty}");
            }
            api::free_instance::<M>(c);
        }
    }
}

fn run_config(k: usize, seeds: &[u64], n_calls: usize) {
    let cfgs = configs();
    let t0 = Instant::now();
    let s = Setup::new(cfgs[k].0, cfgs[k].1);
    let o = Setup::new(cfgs[(k + 1) % cfgs.len()].0, cfgs[(k + 1) % cfgs.len()].1);
    let mut stats = Stats { calls: 0, by_fn: HashMap::new(), step_ok: 0, step_discard: 0 };
    for &seed in seeds {
        random_sequence(&s, &o, seed, n_calls, &mut stats);
    }
    let mut fns: Vec<_> = stats.by_fn.iter().collect();
    fns.sort();
    eprintln!(
        "{}: {} calls in {:.1} s, doStep {} OK / {} discarded; per function [not OK, OK]: {fns:?}",
        s.label,
        stats.calls,
        t0.elapsed().as_secs_f64(),
        stats.step_ok,
        stats.step_discard
    );
    // both outcomes of the main functions were exercised
    for f in ["setReal", "getReal", "doStep", "setFMUstate", "getFMUstate", "deserialize", "exit", "setInteger"] {
        let [bad, good] = stats.by_fn.get(f).copied().unwrap_or_default();
        assert!(bad > 0 && good > 0, "{}: {f} {bad} failed / {good} ok", s.label);
    }
    assert!(stats.step_ok > 50, "{}: only {} successful steps", s.label, stats.step_ok);
}

const SEEDS: &[u64] = &[1, 0x9e37_79b9_7f4a_7c15, 12345, 0xdead_beef, 0x5eed_0005, 77];
const CALLS: usize = 2000;

/// The seeds: [`SEEDS`], or `FMI2_PLATE_RANDOM_SEEDS=<n>` for n other seeds
/// (a longer soak run).
fn seeds() -> Vec<u64> {
    match std::env::var("FMI2_PLATE_RANDOM_SEEDS").ok().and_then(|v| v.parse::<u64>().ok()) {
        Some(n) => (0..n).map(|k| 0x2545_f491_4f6c_dd1d_u64.wrapping_mul(k + 1000) | 1).collect(),
        None => SEEDS.to_vec(),
    }
}

#[test]
fn random_calls_stiffened() {
    run_config(0, &seeds(), CALLS);
}

#[test]
fn random_calls_nonlinear() {
    run_config(1, &seeds(), CALLS);
}

#[test]
fn random_calls_cfff_linear() {
    run_config(2, &seeds(), CALLS);
}

#[test]
fn random_calls_averaged() {
    run_config(3, &seeds(), CALLS);
}

// ------------------------------------------------------------ directed

fn step_complete(s: &Setup) -> Fmu {
    let f = Fmu::new(s, false);
    drive_to_step_complete(&f, s.label);
    f
}

/// The integrator `auto` picks depends on the structure only, never on the
/// tunable solver.rtol: a state saved after rtol moved across 1e-5 (in step
/// mode, or in initialization mode after the simulation was built by a read)
/// restores into the same integrator.
#[test]
fn fmu_state_after_loose_rtol_restores() {
    let s = Setup::new("stiffened", configs()[0].1);
    let f = step_complete(&s);
    unsafe {
        assert_eq!(api::set_real::<M>(f.c, &vr::SOLVER_RTOL, 1, &1e-3), fmi2OK);
        assert_eq!(api::set_real::<M>(f.c, &vr::OMEGA, 1, &2.0), fmi2OK);
        assert_eq!(api::do_step::<M>(f.c, 0.0, 1e-3, 1), fmi2OK);
        let mut st: fmi2FMUstate = null_mut();
        assert_eq!(api::get_fmu_state::<M>(f.c, &mut st), fmi2OK);
        let status = api::set_fmu_state::<M>(f.c, st);
        let log = f.log.take();
        let state = f.state();
        api::free_fmu_state::<M>(f.c, &mut st);
        assert_eq!(status, fmi2OK, "own state refused: {log:?}");
        assert_eq!(state, S::StepComplete);
    }
}

/// The same run with rtol tightened below 1e-5 instead (no integrator switch)
/// restores fine: the refusal above is specific to the method switch.
#[test]
fn fmu_state_after_tight_rtol_restores() {
    let s = Setup::new("stiffened", configs()[0].1);
    let f = step_complete(&s);
    unsafe {
        assert_eq!(api::set_real::<M>(f.c, &vr::SOLVER_RTOL, 1, &1e-10), fmi2OK);
        assert_eq!(api::set_real::<M>(f.c, &vr::OMEGA, 1, &2.0), fmi2OK);
        assert_eq!(api::do_step::<M>(f.c, 0.0, 1e-3, 1), fmi2OK);
        let mut q = [0.0; 2];
        let r = [vr::Q, vr::TAU_HUB];
        assert_eq!(api::get_real::<M>(f.c, r.as_ptr(), 2, q.as_mut_ptr()), fmi2OK);
        let mut st: fmi2FMUstate = null_mut();
        assert_eq!(api::get_fmu_state::<M>(f.c, &mut st), fmi2OK);
        assert_eq!(api::do_step::<M>(f.c, 1e-3, 1e-3, 1), fmi2OK);
        assert_eq!(api::set_fmu_state::<M>(f.c, st), fmi2OK, "{:?}", f.log.take());
        let mut q2 = [0.0; 2];
        assert_eq!(api::get_real::<M>(f.c, r.as_ptr(), 2, q2.as_mut_ptr()), fmi2OK);
        assert_eq!(q, q2);
        api::free_fmu_state::<M>(f.c, &mut st);
    }
}

/// Parameter values that `Config::validate` accepts (finite, > 0,
/// h < min(a, b)) but that make the assembled matrices singular or
/// non-finite (extreme lengths and moduli, set by one fmi2SetReal before
/// initialization on the stiffened 2x2 plate) are refused with fmi2Error, by
/// fmi2SetReal or by fmi2ExitInitializationMode; the assembly never panics.
#[test]
fn extreme_valid_parameters_do_not_panic() {
    let s = Setup::new("stiffened", configs()[0].1);
    let cases = [
        (vr::PLATE_A, 1e300),
        (vr::PLATE_A, f64::MAX),
        (vr::PLATE_B, 1e300),
        (vr::PLATE_B, f64::MAX),
        (vr::MATERIAL_E, 5e-324),
        (vr::MATERIAL_E, f64::MAX),
        (vr::MATERIAL_RHO, 5e-324),
    ];
    let mut fatal = Vec::new();
    for (r, x) in cases {
        let f = Fmu::new(&s, false);
        unsafe {
            // refused up front (fmi2Error, which is sticky until fmi2Reset) or
            // accepted and then assembled without a crash
            let set = api::set_real::<M>(f.c, &r, 1, &x);
            assert!(set == fmi2OK || set == fmi2Error, "vr {r} = {x:e}: {set:?}");
            if set == fmi2Error {
                assert_eq!(f.state(), S::Error, "fmi2Error is sticky");
                assert_eq!(api::reset::<M>(f.c), fmi2OK);
                assert_eq!(f.state(), S::Instantiated);
                continue;
            }
            assert_eq!(api::setup_experiment::<M>(f.c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            assert_eq!(api::enter_initialization_mode::<M>(f.c), fmi2OK);
            let st = api::exit_initialization_mode::<M>(f.c);
            if st == fmi2Fatal || f.state() == S::Fatal {
                let msg: Vec<String> = f.log.take().into_iter().map(|e| e.message).collect();
                fatal.push(format!("vr {r} = {x:e}: {st:?} {msg:?}"));
            }
        }
    }
    assert!(fatal.is_empty(), "validated parameters crash the assembly:\n{}", fatal.join("\n"));
}

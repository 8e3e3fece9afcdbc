//! Tests of the generic FMI 2.0 layer (`fmi2_layer::api`) with the
//! oscillator test model, through the C-level functions and raw pointers, as
//! an importer would call them.

#![allow(non_upper_case_globals)]

use fmi2_layer::api;
use fmi2_layer::fmustate::{fnv1a64, StatePayload};
use fmi2_layer::instance::{Instance, MachineState};
mod common;
use common::testmodel::{self, vr, Oscillator};
use fmi2_layer::types::fmi2Status::*;
use fmi2_layer::types::*;
use std::ffi::{CStr, CString};
use std::os::raw::{c_char, c_void};
use std::path::{Path, PathBuf};
use std::ptr::{null, null_mut};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

type M = Oscillator;

// ------------------------------------------------------------ harness

#[derive(Clone, Debug)]
struct Entry {
    status: fmi2Status,
    category: String,
    format: String,
    message: String,
}

#[derive(Default)]
struct Log {
    entries: Mutex<Vec<Entry>>,
}

impl Log {
    fn take(&self) -> Vec<Entry> {
        std::mem::take(&mut *self.entries.lock().unwrap())
    }
    fn all(&self) -> Vec<Entry> {
        self.entries.lock().unwrap().clone()
    }
}

fn cstr(p: *const c_char) -> String {
    if p.is_null() {
        "<NULL>".into()
    } else {
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// Receives the logger call `(env, name, status, category, "%s", message)`.
/// Declared with the one variadic argument spelled out: on x86-64 and AArch64
/// Linux a variadic pointer argument is passed exactly like a fixed one.
unsafe extern "C" fn logger6(
    env: fmi2ComponentEnvironment,
    _name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    arg: *const c_char,
) {
    let log = &*(env as *const Log);
    let format = cstr(format);
    let message = if format == "%s" { cstr(arg) } else { format.clone() };
    log.entries.lock().unwrap().push(Entry { status, category: cstr(category), format, message });
}

type Logger6 =
    unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, *const c_char);

fn callbacks(log: &Log) -> fmi2CallbackFunctions {
    // SAFETY: see logger6.
    let logger = unsafe {
        std::mem::transmute::<
            Logger6,
            unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...),
        >(logger6)
    };
    fmi2CallbackFunctions {
        logger: Some(logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: log as *const Log as *mut c_void,
    }
}

static DIR_COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A fresh resources folder, its name containing a space.
fn resource_dir(label: Option<&str>) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "fmi2 layer test {} {}",
        std::process::id(),
        DIR_COUNTER.fetch_add(1, Ordering::SeqCst)
    ));
    std::fs::create_dir_all(&d).unwrap();
    if let Some(l) = label {
        std::fs::write(d.join("label.txt"), l).unwrap();
    }
    d
}

/// file:// URI with percent-encoding of everything but unreserved characters and '/'.
fn uri(p: &Path) -> String {
    let mut s = String::from("file://");
    for &b in p.to_str().unwrap().as_bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            s.push(b as char);
        } else {
            s.push_str(&format!("%{b:02X}"));
        }
    }
    s
}

struct Fmu {
    c: fmi2Component,
    log: Box<Log>,
    _cb: Box<fmi2CallbackFunctions>,
}

fn try_instantiate(
    name: Option<&str>,
    ty: fmi2Type,
    guid: Option<&str>,
    loc: Option<&str>,
    logging: bool,
) -> (fmi2Component, Box<Log>) {
    let log = Box::new(Log::default());
    let cb = callbacks(&log);
    let name = name.map(|s| CString::new(s).unwrap());
    let guid = guid.map(|s| CString::new(s).unwrap());
    let loc = loc.map(|s| CString::new(s).unwrap());
    let p = |o: &Option<CString>| o.as_ref().map_or(null(), |s| s.as_ptr());
    let c = unsafe { api::instantiate::<M>(p(&name), ty, p(&guid), p(&loc), &cb, fmi2False, logging as fmi2Boolean) };
    (c, log)
}

impl Fmu {
    fn new() -> Fmu {
        Self::with_logging(false)
    }
    fn with_logging(on: bool) -> Fmu {
        let dir = resource_dir(None);
        let (c, log) = try_instantiate(Some("inst"), fmi2CoSimulation, Some(testmodel::GUID), Some(&uri(&dir)), on);
        assert!(!c.is_null(), "instantiate failed: {:?}", log.all());
        // keep the callbacks alive next to the log (the instance copies them anyway)
        let cb = Box::new(callbacks(&log));
        Fmu { c, log, _cb: cb }
    }
    /// Instantiated → StepComplete at t = 0.
    fn initialized() -> Fmu {
        let f = Fmu::new();
        f.init();
        f
    }
    fn init(&self) {
        unsafe {
            assert_eq!(api::setup_experiment::<M>(self.c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
            assert_eq!(api::enter_initialization_mode::<M>(self.c), fmi2OK);
            assert_eq!(api::exit_initialization_mode::<M>(self.c), fmi2OK);
        }
    }
    fn state(&self) -> MachineState {
        unsafe { (*(self.c as *const Instance<M>)).state() }
    }
    fn fmu_type_is_cs(&self) -> bool {
        unsafe { (*(self.c as *const Instance<M>)).fmu_type() == fmi2_layer::instance::FmuType::CoSimulation }
    }
    fn time(&self) -> f64 {
        let mut t = f64::NAN;
        assert_eq!(unsafe { api::get_real_status::<M>(self.c, fmi2LastSuccessfulTime, &mut t) }, fmi2OK);
        t
    }
    fn get(&self, r: u32) -> f64 {
        let mut x = f64::NAN;
        let s = unsafe { api::get_real::<M>(self.c, &r, 1, &mut x) };
        assert_eq!(s, fmi2OK, "{:?}", self.log.all());
        x
    }
    fn get_s(&self, r: u32) -> (fmi2Status, f64) {
        let mut x = f64::NAN;
        (unsafe { api::get_real::<M>(self.c, &r, 1, &mut x) }, x)
    }
    fn set(&self, r: u32, x: f64) -> fmi2Status {
        unsafe { api::set_real::<M>(self.c, &r, 1, &x) }
    }
    fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { api::do_step::<M>(self.c, t, h, fmi2True) }
    }
    /// Step n times by h from the current time; outputs (x, v) after each.
    fn run(&self, n: usize, h: f64) -> Vec<(u64, u64)> {
        let mut out = Vec::new();
        for _ in 0..n {
            let t = self.time();
            assert_eq!(self.step(t, h), fmi2OK, "{:?}", self.log.all());
            out.push((self.get(vr::X).to_bits(), self.get(vr::V).to_bits()));
        }
        out
    }
    fn last_error(&self) -> String {
        self.log.all().iter().rev().find(|e| e.status == fmi2Error).map(|e| e.message.clone()).unwrap_or_default()
    }
    fn get_state(&self) -> fmi2FMUstate {
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(unsafe { api::get_fmu_state::<M>(self.c, &mut s) }, fmi2OK);
        assert!(!s.is_null());
        s
    }
    fn free_state(&self, mut s: fmi2FMUstate) {
        assert_eq!(unsafe { api::free_fmu_state::<M>(self.c, &mut s) }, fmi2OK);
        assert!(s.is_null());
    }
    fn serialize(&self, s: fmi2FMUstate) -> Vec<u8> {
        let mut n = 0usize;
        assert_eq!(unsafe { api::serialized_fmu_state_size::<M>(self.c, s, &mut n) }, fmi2OK);
        let mut b = vec![0u8; n];
        assert_eq!(unsafe { api::serialize_fmu_state::<M>(self.c, s, b.as_mut_ptr() as *mut fmi2Byte, n) }, fmi2OK);
        b
    }
    fn deserialize(&self, b: &[u8]) -> (fmi2Status, fmi2FMUstate) {
        let mut s: fmi2FMUstate = null_mut();
        let st = unsafe { api::de_serialize_fmu_state::<M>(self.c, b.as_ptr() as *const fmi2Byte, b.len(), &mut s) };
        (st, s)
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { api::free_instance::<M>(self.c) };
    }
}

fn assert_logged(f: &Fmu, status: fmi2Status, needle: &str) {
    let all = f.log.all();
    assert!(
        all.iter().any(|e| e.status == status && e.message.contains(needle) && e.format == "%s"),
        "no {status:?} message containing {needle:?} in {all:#?}"
    );
}

// ------------------------------------------------------------ basic

#[test]
fn version_and_platform() {
    assert_eq!(cstr(api::get_version()), "2.0");
    assert_eq!(cstr(api::get_types_platform()), "default");
}

#[test]
fn simple_run_matches_analytic_solution() {
    let f = Fmu::initialized();
    assert_eq!(f.set(vr::ZETA, 0.0), fmi2OK);
    f.run(600, 0.01);
    // undamped, omega0 = 1, x0 = 1: x(t) = cos t; RK4 with 4 substeps of 2.5 ms
    let t = f.time();
    assert!((t - 6.0).abs() < 1e-9, "{t}");
    assert!((f.get(vr::X) - t.cos()).abs() < 1e-9);
    let mut steps = 0;
    assert_eq!(unsafe { api::get_integer::<M>(f.c, &vr::STEPS, 1, &mut steps) }, fmi2OK);
    assert_eq!(steps, 600);
    let mut s: fmi2Status = fmi2Error;
    assert_eq!(unsafe { api::get_status::<M>(f.c, fmi2DoStepStatus, &mut s) }, fmi2OK);
    assert_eq!(s, fmi2OK);
    assert_eq!(unsafe { api::terminate::<M>(f.c) }, fmi2OK);
    assert_eq!(f.state(), MachineState::Terminated);
    f.get(vr::X); // values can still be read
}

// ------------------------------------------------------------ instantiate

#[test]
fn instantiate_refusals_return_null_and_log() {
    let dir = resource_dir(None);
    let u = uri(&dir);
    let g = Some(testmodel::GUID);
    type Case<'a> = (Option<&'a str>, fmi2Type, Option<&'a str>, Option<String>, &'a str);
    let cases: Vec<Case> = vec![
        (None, fmi2CoSimulation, g, Some(u.clone()), "instanceName is NULL"),
        (Some(""), fmi2CoSimulation, g, Some(u.clone()), "instanceName is empty"),
        (Some("i"), fmi2ModelExchange, g, Some(u.clone()), "fmi2ModelExchange is not supported"),
        (Some("i"), 7, g, Some(u.clone()), "invalid fmuType 7"),
        (Some("i"), fmi2CoSimulation, None, Some(u.clone()), "fmuGUID is NULL"),
        (Some("i"), fmi2CoSimulation, Some("{wrong}"), Some(u.clone()), "GUID mismatch"),
        (Some("i"), fmi2CoSimulation, g, None, "fmuResourceLocation is NULL"),
        (Some("i"), fmi2CoSimulation, g, Some("http://example.org/res".into()), "only file: URIs"),
        (Some("i"), fmi2CoSimulation, g, Some("file:///tmp/bad%zzescape".into()), "invalid percent escape"),
        (Some("i"), fmi2CoSimulation, g, Some("file:///nonexistent/dir/of/resources".into()), "does not exist"),
        (Some("i"), fmi2CoSimulation, g, Some(dir.to_str().unwrap().to_string()), "not a URI"),
    ];
    for (name, ty, guid, loc, needle) in cases {
        let (c, log) = try_instantiate(name, ty, guid, loc.as_deref(), false);
        assert!(c.is_null(), "{needle}");
        let all = log.all();
        assert!(
            all.iter().any(|e| e.status == fmi2Error && e.message.contains(needle) && e.category == "logStatusError"),
            "{needle}: {all:?}"
        );
    }
    // the GUID message names both GUIDs
    let (_, log) = try_instantiate(Some("i"), fmi2CoSimulation, Some("{wrong}"), Some(&u), false);
    let m = &log.all()[0].message;
    assert!(m.contains("{wrong}") && m.contains(testmodel::GUID), "{m}");
    // NULL callbacks: NULL, no crash
    let name = CString::new("i").unwrap();
    let guid = CString::new(testmodel::GUID).unwrap();
    let loc = CString::new(u.clone()).unwrap();
    let c =
        unsafe { api::instantiate::<M>(name.as_ptr(), fmi2CoSimulation, guid.as_ptr(), loc.as_ptr(), null(), 0, 0) };
    assert!(c.is_null());
    // no logger: still works (nothing is logged)
    let cb = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: null_mut(),
    };
    let c = unsafe { api::instantiate::<M>(name.as_ptr(), fmi2CoSimulation, guid.as_ptr(), loc.as_ptr(), &cb, 0, 1) };
    assert!(!c.is_null());
    assert_eq!(unsafe { api::do_step::<M>(c, 0.0, 0.1, 0) }, fmi2Error);
    unsafe { api::free_instance::<M>(c) };
}

#[test]
fn resource_uri_forms_with_space_work() {
    let dir = resource_dir(Some("from resources"));
    assert!(dir.to_str().unwrap().contains(' '));
    for loc in [
        uri(&dir),
        format!("{}/", uri(&dir)),
        format!("file:{}", &uri(&dir)[7..]),
        format!("file://localhost{}", &uri(&dir)[7..]),
    ] {
        assert!(loc.contains("%20"), "{loc}");
        let (c, log) = try_instantiate(Some("i"), fmi2CoSimulation, Some(testmodel::GUID), Some(&loc), false);
        assert!(!c.is_null(), "{loc}: {:?}", log.all());
        let mut p: fmi2String = null();
        unsafe {
            assert_eq!(api::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            assert_eq!(api::enter_initialization_mode::<M>(c), fmi2OK);
            assert_eq!(api::get_string::<M>(c, &vr::LABEL, 1, &mut p), fmi2OK);
            assert_eq!(cstr(p), "from resources");
            api::free_instance::<M>(c);
        }
    }
}

#[test]
fn thousand_instantiate_free_cycles() {
    let dir = resource_dir(None);
    let u = uri(&dir);
    for i in 0..1000 {
        let (c, log) = try_instantiate(Some("cycle"), fmi2CoSimulation, Some(testmodel::GUID), Some(&u), i % 2 == 0);
        assert!(!c.is_null(), "{:?}", log.all());
        unsafe {
            if i % 3 == 0 {
                assert_eq!(api::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
                assert_eq!(api::enter_initialization_mode::<M>(c), fmi2OK);
                assert_eq!(api::exit_initialization_mode::<M>(c), fmi2OK);
                assert_eq!(api::do_step::<M>(c, 0.0, 0.1, 0), fmi2OK);
                let mut s: fmi2FMUstate = null_mut();
                assert_eq!(api::get_fmu_state::<M>(c, &mut s), fmi2OK);
                assert_eq!(api::free_fmu_state::<M>(c, &mut s), fmi2OK);
            }
            api::free_instance::<M>(c);
        }
    }
    unsafe { api::free_instance::<M>(null_mut()) }; // ignored
}

// ------------------------------------------------------------ illegal calls

/// Expected result of one illegal (or borderline) call.
struct Case {
    name: &'static str,
    /// Bring a fresh instance to the state of the case.
    setup: fn(&Fmu),
    call: fn(&Fmu) -> fmi2Status,
    status: fmi2Status,
    message: &'static str,
    /// Checks afterwards that the instance is usable as the standard says.
    after: fn(&Fmu),
}

fn nothing(_: &Fmu) {}
fn init(f: &Fmu) {
    f.init()
}
/// fmi2Error is sticky: from state Error only fmi2Reset (or a saved FMU
/// state) leads on.
fn recover(f: &Fmu) {
    if f.state() == MachineState::Error {
        assert_eq!(unsafe { api::reset::<M>(f.c) }, fmi2OK);
    }
}
fn step_ok(f: &Fmu) {
    if f.state() == MachineState::Error {
        recover(f);
        f.init();
    }
    assert_eq!(f.state(), MachineState::StepComplete);
    let t = f.time();
    assert_eq!(f.step(t, 0.1), fmi2OK, "{:?}", f.log.all());
}
fn init_then_step(f: &Fmu) {
    recover(f);
    assert_eq!(f.state(), MachineState::Instantiated);
    f.init();
    step_ok(f);
}

#[test]
fn illegal_call_table() {
    let cases = [
        Case {
            name: "doStep before initialization",
            setup: nothing,
            call: |f| f.step(0.0, 0.1),
            status: fmi2Error,
            message: "fmi2DoStep: illegal call in state Instantiated",
            after: init_then_step,
        },
        Case {
            name: "doStep in initialization mode",
            setup: |f| unsafe {
                api::enter_initialization_mode::<M>(f.c);
            },
            call: |f| f.step(0.0, 0.1),
            status: fmi2Error,
            message: "fmi2DoStep: illegal call in state InitializationMode",
            after: init_then_step,
        },
        Case {
            name: "set fixed parameter in step mode",
            setup: init,
            call: |f| f.set(vr::OMEGA0, 2.0),
            status: fmi2Error,
            message: "only tunable parameters can be set between steps",
            after: |f| {
                assert_eq!(f.get(vr::OMEGA0), 1.0);
                step_ok(f);
                assert_eq!(f.set(vr::ZETA, 0.2), fmi2OK);
                step_ok(f)
            },
        },
        Case {
            name: "set fixed parameter in step mode, batch with an input first: nothing applied",
            setup: init,
            call: |f| unsafe { api::set_real::<M>(f.c, [vr::F, vr::X0].as_ptr(), 2, [5.0, 2.0].as_ptr()) },
            status: fmi2Error,
            message: "'x0'",
            after: |f| {
                assert_eq!(f.get(vr::F), 0.0);
                step_ok(f)
            },
        },
        Case {
            name: "exitInitializationMode twice",
            setup: init,
            call: |f| unsafe { api::exit_initialization_mode::<M>(f.c) },
            status: fmi2Error,
            message: "fmi2ExitInitializationMode: illegal call in state StepComplete",
            after: step_ok,
        },
        Case {
            name: "enterInitializationMode twice",
            setup: |f| unsafe {
                api::enter_initialization_mode::<M>(f.c);
            },
            call: |f| unsafe { api::enter_initialization_mode::<M>(f.c) },
            status: fmi2Error,
            message: "fmi2EnterInitializationMode: illegal call in state InitializationMode",
            after: init_then_step,
        },
        Case {
            name: "setupExperiment after initialization",
            setup: init,
            call: |f| unsafe { api::setup_experiment::<M>(f.c, 0, 0.0, 0.0, 0, 0.0) },
            status: fmi2Error,
            message: "fmi2SetupExperiment: illegal call in state StepComplete",
            after: step_ok,
        },
        Case {
            name: "setupExperiment with stop < start",
            setup: nothing,
            call: |f| unsafe { api::setup_experiment::<M>(f.c, 0, 0.0, 1.0, 1, 0.5) },
            status: fmi2Error,
            message: "stopTime",
            after: init_then_step,
        },
        Case {
            name: "getReal before initialization",
            setup: nothing,
            call: |f| f.get_s(vr::X).0,
            status: fmi2Error,
            message: "fmi2GetReal: illegal call in state Instantiated",
            after: init_then_step,
        },
        Case {
            name: "getFMUstate with NULL pointer",
            setup: init,
            call: |f| unsafe { api::get_fmu_state::<M>(f.c, null_mut()) },
            status: fmi2Error,
            message: "fmi2GetFMUstate: FMUstate (the pointer to the state) is NULL",
            after: |f| {
                let s = f.get_state();
                f.free_state(s);
                step_ok(f)
            },
        },
        Case {
            name: "setFMUstate with NULL",
            setup: init,
            call: |f| unsafe { api::set_fmu_state::<M>(f.c, null_mut()) },
            status: fmi2Error,
            message: "FMUstate is NULL",
            after: step_ok,
        },
        Case {
            name: "setReal NaN",
            setup: init,
            call: |f| f.set(vr::F, f64::NAN),
            status: fmi2Error,
            message: "variable 'F' (vr 2): value NaN is not finite",
            after: |f| {
                assert_eq!(f.get(vr::F), 0.0);
                step_ok(f)
            },
        },
        Case {
            name: "setReal +inf",
            setup: nothing,
            call: |f| f.set(vr::OMEGA0, f64::INFINITY),
            status: fmi2Error,
            message: "variable 'omega0' (vr 3): value inf is not finite",
            after: init_then_step,
        },
        Case {
            name: "setReal -inf",
            setup: init,
            call: |f| f.set(vr::ZETA, f64::NEG_INFINITY),
            status: fmi2Error,
            message: "'zeta'",
            after: step_ok,
        },
        Case {
            name: "setReal output",
            setup: init,
            call: |f| f.set(vr::X, 1.0),
            status: fmi2Error,
            message: "variable 'x' (vr 0, causality output, variability continuous) cannot be set",
            after: step_ok,
        },
        Case {
            name: "setReal constant",
            setup: nothing,
            call: |f| f.set(vr::G, 1.0),
            status: fmi2Error,
            message: "is a constant",
            after: init_then_step,
        },
        Case {
            name: "setReal calculated parameter",
            setup: nothing,
            call: |f| f.set(vr::PERIOD, 1.0),
            status: fmi2Error,
            message: "'period'",
            after: init_then_step,
        },
        Case {
            name: "setReal unknown vr",
            setup: init,
            call: |f| f.set(999, 1.0),
            status: fmi2Error,
            message: "unknown value reference 999",
            after: step_ok,
        },
        Case {
            name: "setInteger with a Real's vr",
            setup: nothing,
            call: |f| unsafe { api::set_integer::<M>(f.c, &vr::OMEGA0, 1, &3) },
            status: fmi2Error,
            message: "no Integer variable has it",
            after: init_then_step,
        },
        Case {
            name: "model refuses a value",
            setup: nothing,
            call: |f| f.set(vr::OMEGA0, -1.0),
            status: fmi2Error,
            message: "omega0 must be > 0",
            after: init_then_step,
        },
        Case {
            name: "getReal nvr > 0 with NULL arrays",
            setup: init,
            call: |f| unsafe { api::get_real::<M>(f.c, null(), 2, null_mut()) },
            status: fmi2Error,
            message: "vr or value is NULL but nvr = 2",
            after: step_ok,
        },
        Case {
            name: "setString NULL value",
            setup: nothing,
            call: |f| unsafe { api::set_string::<M>(f.c, &vr::LABEL, 1, [null()].as_ptr()) },
            status: fmi2Error,
            message: "value is NULL",
            after: init_then_step,
        },
        Case {
            name: "setReal nvr = 0 with NULL arrays is fine",
            setup: init,
            call: |f| unsafe { api::set_real::<M>(f.c, null(), 0, null()) },
            status: fmi2OK,
            message: "",
            after: step_ok,
        },
        Case {
            name: "h = 0",
            setup: init,
            call: |f| f.step(0.0, 0.0),
            status: fmi2Error,
            message: "communicationStepSize must be finite and > 0, got 0",
            after: step_ok,
        },
        Case {
            name: "h < 0",
            setup: init,
            call: |f| f.step(0.0, -0.1),
            status: fmi2Error,
            message: "communicationStepSize must be finite and > 0",
            after: step_ok,
        },
        Case {
            name: "h NaN",
            setup: init,
            call: |f| f.step(0.0, f64::NAN),
            status: fmi2Error,
            message: "communicationStepSize must be finite and > 0, got NaN",
            after: step_ok,
        },
        Case {
            name: "mismatched communication point",
            setup: init,
            call: |f| f.step(0.5, 0.1),
            status: fmi2Error,
            message: "currentCommunicationPoint 0.5 does not match the FMU's time 0",
            after: step_ok,
        },
        Case {
            name: "communication point within tolerance",
            setup: init,
            call: |f| f.step(0.5e-9, 0.1),
            status: fmi2OK,
            message: "",
            after: step_ok,
        },
        Case {
            name: "step longer than the model allows: discard",
            setup: init,
            call: |f| f.step(0.0, 2.0),
            status: fmi2Discard,
            message: "h = 2 exceeds max_step = 1",
            after: |f| {
                let mut s = fmi2OK;
                assert_eq!(unsafe { api::get_status::<M>(f.c, fmi2DoStepStatus, &mut s) }, fmi2OK);
                assert_eq!(s, fmi2Discard);
                assert_eq!(f.time(), 0.0);
                let mut b = fmi2True;
                assert_eq!(unsafe { api::get_boolean_status::<M>(f.c, fmi2Terminated, &mut b) }, fmi2OK);
                assert_eq!(b, fmi2False);
                step_ok(f);
                assert_eq!(unsafe { api::get_status::<M>(f.c, fmi2DoStepStatus, &mut s) }, fmi2OK);
                assert_eq!(s, fmi2OK);
            },
        },
        Case {
            name: "model error in doStep: state Error, recover by reset",
            setup: |f| {
                f.init();
                assert_eq!(f.set(vr::F, 1e10), fmi2OK);
            },
            call: |f| f.step(0.0, 0.1),
            status: fmi2Error,
            message: "force 10000000000 too large",
            after: |f| {
                assert_eq!(f.state(), MachineState::Error);
                assert_eq!(f.step(0.0, 0.1), fmi2Error);
                assert!(f.last_error().contains("illegal call in state Error"));
                f.get(vr::X); // allowed for debugging
                assert_eq!(unsafe { api::reset::<M>(f.c) }, fmi2OK);
                assert_eq!(f.get_s(vr::X).0, fmi2Error); // Instantiated again
                init_then_step(f)
            },
        },
        Case {
            name: "terminate twice / doStep after terminate",
            setup: |f| {
                f.init();
                unsafe { api::terminate::<M>(f.c) };
            },
            call: |f| f.step(0.0, 0.1),
            status: fmi2Error,
            message: "fmi2DoStep: illegal call in state Terminated",
            after: |f| {
                assert_eq!(unsafe { api::terminate::<M>(f.c) }, fmi2Error);
                f.get(vr::X);
                assert_eq!(unsafe { api::reset::<M>(f.c) }, fmi2OK);
                init_then_step(f)
            },
        },
        Case {
            name: "cancelStep",
            setup: init,
            call: |f| unsafe { api::cancel_step::<M>(f.c) },
            status: fmi2Error,
            message: "asynchronous stepping is not supported",
            after: step_ok,
        },
        Case {
            name: "getDirectionalDerivative",
            setup: init,
            call: |f| unsafe { api::get_directional_derivative::<M>(f.c, null(), 0, null(), 0, null(), null_mut()) },
            status: fmi2Error,
            message: "providesDirectionalDerivative",
            after: step_ok,
        },
        Case {
            name: "setRealInputDerivatives",
            setup: init,
            call: |f| unsafe { api::set_real_input_derivatives::<M>(f.c, &vr::F, 1, &1, &1.0) },
            status: fmi2Error,
            message: "canInterpolateInputs",
            after: step_ok,
        },
        Case {
            name: "getRealOutputDerivatives",
            setup: init,
            call: |f| unsafe {
                let mut x = 0.0;
                api::get_real_output_derivatives::<M>(f.c, &vr::X, 1, &1, &mut x)
            },
            status: fmi2Error,
            message: "maxOutputDerivativeOrder",
            after: step_ok,
        },
        Case {
            name: "getStringStatus(fmi2PendingStatus): nothing pending",
            setup: init,
            call: |f| unsafe {
                let mut p: fmi2String = null();
                api::get_string_status::<M>(f.c, fmi2PendingStatus, &mut p)
            },
            status: fmi2Discard,
            message: "no asynchronous step is pending",
            after: step_ok,
        },
        Case {
            name: "getIntegerStatus: none defined",
            setup: init,
            call: |f| unsafe {
                let mut i = 0;
                api::get_integer_status::<M>(f.c, fmi2DoStepStatus, &mut i)
            },
            status: fmi2Discard,
            message: "not available",
            after: step_ok,
        },
        Case {
            name: "getRealStatus invalid kind",
            setup: init,
            call: |f| unsafe {
                let mut x = 0.0;
                api::get_real_status::<M>(f.c, 99, &mut x)
            },
            status: fmi2Error,
            message: "invalid fmi2StatusKind 99",
            after: step_ok,
        },
        Case {
            name: "getStatus before initialization",
            setup: nothing,
            call: |f| unsafe {
                let mut s = fmi2OK;
                api::get_status::<M>(f.c, fmi2DoStepStatus, &mut s)
            },
            status: fmi2Error,
            message: "fmi2GetStatus: illegal call in state Instantiated",
            after: init_then_step,
        },
        Case {
            name: "unknown log category",
            setup: nothing,
            call: |f| unsafe {
                let c = CString::new("logNoSuchThing").unwrap();
                api::set_debug_logging::<M>(f.c, fmi2True, 1, &c.as_ptr())
            },
            status: fmi2Error,
            message: "unknown log category 'logNoSuchThing'",
            after: init_then_step,
        },
        Case {
            name: "deserialize garbage",
            setup: init,
            call: |f| f.deserialize(b"not a state at all").0,
            status: fmi2Error,
            message: "wrong magic",
            after: step_ok,
        },
    ];
    for case in &cases {
        let f = Fmu::new();
        (case.setup)(&f);
        f.log.take();
        let s = (case.call)(&f);
        assert_eq!(s, case.status, "{}: {:?}", case.name, f.log.all());
        if case.status != fmi2OK {
            assert_logged(&f, case.status, case.message);
        }
        if case.status == fmi2Error {
            // sticky: the instance is in state Error and refuses to go on
            assert_eq!(f.state(), MachineState::Error, "{}", case.name);
            if f.fmu_type_is_cs() {
                assert_eq!(f.step(0.0, 0.1), fmi2Error, "{}", case.name);
                assert!(f.last_error().contains("illegal call in state Error"), "{}: {}", case.name, f.last_error());
            }
        }
        (case.after)(&f);
    }
}

#[test]
fn null_component_is_an_error_not_a_crash() {
    let c = null_mut();
    let mut x = 0.0;
    let mut s: fmi2FMUstate = null_mut();
    unsafe {
        assert_eq!(api::do_step::<M>(c, 0.0, 1.0, 0), fmi2Error);
        assert_eq!(api::get_real::<M>(c, &0, 1, &mut x), fmi2Error);
        assert_eq!(api::set_debug_logging::<M>(c, 1, 0, null()), fmi2Error);
        assert_eq!(api::get_fmu_state::<M>(c, &mut s), fmi2Error);
        assert_eq!(api::reset::<M>(c), fmi2Error);
        assert_eq!(api::cancel_step::<M>(c), fmi2Error);
        api::free_instance::<M>(c);
    }
}

#[test]
fn percent_in_messages_arrives_literally() {
    let f = Fmu::new();
    let cat = CString::new("100%s%n%d%%").unwrap();
    assert_eq!(unsafe { api::set_debug_logging::<M>(f.c, 1, 1, &cat.as_ptr()) }, fmi2Error);
    let e = f.log.all().pop().unwrap();
    assert_eq!(e.format, "%s");
    assert!(e.message.contains("'100%s%n%d%%'"), "{}", e.message);
    // a string value with '%' round-trips and the trace log stays literal
    let f = Fmu::with_logging(true);
    let v = CString::new("50% %s").unwrap();
    unsafe {
        assert_eq!(api::set_string::<M>(f.c, &vr::LABEL, 1, &v.as_ptr()), fmi2OK);
        api::enter_initialization_mode::<M>(f.c);
        let mut p: fmi2String = null();
        assert_eq!(api::get_string::<M>(f.c, &vr::LABEL, 1, &mut p), fmi2OK);
        assert_eq!(cstr(p), "50% %s");
    }
    assert!(f.log.all().iter().all(|e| e.format == "%s"));
}

#[test]
fn debug_logging_filters_info_but_never_errors() {
    let f = Fmu::new(); // loggingOn = false
    f.init();
    f.run(3, 0.1);
    assert!(f.log.all().is_empty(), "{:?}", f.log.all());
    assert_eq!(f.step(5.0, 0.1), fmi2Error);
    assert_eq!(f.log.take().len(), 1, "errors always logged");
    let all = CString::new("logAll").unwrap();
    assert_eq!(unsafe { api::set_debug_logging::<M>(f.c, 1, 1, &all.as_ptr()) }, fmi2OK);
    // the error is sticky: back to a fresh start (logging settings survive reset)
    recover(&f);
    f.init();
    f.log.take();
    f.run(1, 0.1);
    let l = f.log.take();
    assert!(
        l.iter().any(|e| e.status == fmi2OK && e.category == "logAll" && e.message.starts_with("fmi2DoStep")),
        "{l:?}"
    );
    assert_eq!(unsafe { api::set_debug_logging::<M>(f.c, 0, 0, null()) }, fmi2OK);
    f.log.take();
    f.run(1, 0.1);
    assert!(f.log.take().is_empty());
    // discard is logged with its own category even with logging off
    assert_eq!(f.step(f.time(), 5.0), fmi2Discard);
    let l = f.log.take();
    assert_eq!(l.len(), 1);
    assert_eq!((l[0].status, l[0].category.as_str()), (fmi2Discard, "logStatusDiscard"));
    // nCategories > 0 with NULL array
    assert_eq!(unsafe { api::set_debug_logging::<M>(f.c, 1, 2, null()) }, fmi2Error);
}

/// A terminating discard: fmi2Discard, fmi2Terminated true, the last
/// successful time kept, values refused with the reason, no further step;
/// fmi2SetFMUstate (a state saved before) or fmi2Reset lead on.
#[test]
fn terminating_discard_is_step_failed() {
    let f = Fmu::initialized();
    f.run(3, 0.1);
    let saved = f.get_state();
    let t = f.time();
    assert_eq!(f.set(vr::F, 2e6), fmi2OK);
    assert_eq!(f.step(t, 0.1), fmi2Discard);
    assert_logged(&f, fmi2Discard, "force 2000000 beyond the bound 1e6");
    assert_eq!(f.state(), MachineState::StepFailed);
    let mut b = fmi2False;
    assert_eq!(unsafe { api::get_boolean_status::<M>(f.c, fmi2Terminated, &mut b) }, fmi2OK);
    assert_eq!(b, fmi2True);
    assert_eq!(f.time(), t, "fmi2LastSuccessfulTime is the end of the last completed step");
    let mut s = fmi2OK;
    assert_eq!(unsafe { api::get_status::<M>(f.c, fmi2DoStepStatus, &mut s) }, fmi2OK);
    assert_eq!(s, fmi2Discard);
    // values are refused, naming why
    assert_eq!(f.get_s(vr::X).0, fmi2Error);
    assert!(f.last_error().contains("StepFailed") && f.last_error().contains("beyond the bound"), "{}", f.last_error());
    assert_eq!(f.state(), MachineState::Error);
    // back to the saved state: stepping again
    assert_eq!(unsafe { api::set_fmu_state::<M>(f.c, saved) }, fmi2OK);
    assert_eq!(f.state(), MachineState::StepComplete);
    assert_eq!(unsafe { api::get_boolean_status::<M>(f.c, fmi2Terminated, &mut b) }, fmi2OK);
    assert_eq!(b, fmi2False);
    assert_eq!(f.set(vr::F, 0.0), fmi2OK);
    assert_eq!(f.step(t, 0.1), fmi2OK);
    // StepFailed again: a further step is refused
    assert_eq!(f.set(vr::F, 2e6), fmi2OK);
    assert_eq!(f.step(f.time(), 0.1), fmi2Discard);
    assert_eq!(f.step(f.time(), 0.1), fmi2Error);
    assert!(f.last_error().contains("illegal call in state StepFailed"), "{}", f.last_error());
    f.free_state(saved);
}

#[test]
fn panic_in_model_becomes_fatal() {
    let f = Fmu::initialized();
    assert_eq!(f.set(vr::F, 666.0), fmi2OK);
    assert_eq!(f.step(0.0, 0.1), fmi2Fatal);
    assert_eq!(f.state(), MachineState::Fatal);
    assert_logged(&f, fmi2Fatal, "test panic requested");
    assert_eq!(f.log.all().last().unwrap().category, "logStatusFatal");
    // nothing but freeing is allowed any more
    assert_eq!(f.step(0.0, 0.1), fmi2Error);
    assert_eq!(f.get_s(vr::X).0, fmi2Error);
    assert_eq!(unsafe { api::reset::<M>(f.c) }, fmi2Error);
    assert_eq!(unsafe { api::get_fmu_state::<M>(f.c, &mut null_mut()) }, fmi2Error);
    // drop frees it
}

#[test]
fn all_value_types() {
    let f = Fmu::new();
    unsafe {
        assert_eq!(api::set_integer::<M>(f.c, &vr::SUBSTEPS, 1, &10), fmi2OK);
        assert_eq!(api::set_integer::<M>(f.c, &vr::SUBSTEPS, 1, &0), fmi2Error);
        assert!(f.last_error().contains("substeps must lie in [1, 1000]"));
        // fmi2Error is sticky; the value before the refused one stays
        assert_eq!(f.state(), MachineState::Error);
        let mut i = 0;
        assert_eq!(api::get_integer::<M>(f.c, &vr::SUBSTEPS, 1, &mut i), fmi2OK);
        assert_eq!(i, 10);
        recover(&f);
        assert_eq!(api::set_integer::<M>(f.c, &vr::SUBSTEPS, 1, &10), fmi2OK);
        assert_eq!(api::set_boolean::<M>(f.c, &vr::DAMPED, 1, &0), fmi2OK);
        f.init();
        let (mut i, mut b) = (0, 1);
        assert_eq!(api::get_integer::<M>(f.c, &vr::SUBSTEPS, 1, &mut i), fmi2OK);
        assert_eq!(api::get_boolean::<M>(f.c, &vr::DAMPED, 1, &mut b), fmi2OK);
        assert_eq!((i, b), (10, fmi2False));
        assert_eq!(api::set_boolean::<M>(f.c, &vr::DAMPED, 1, &7), fmi2OK); // tunable; non-zero = true
        assert_eq!(api::get_boolean::<M>(f.c, &vr::DAMPED, 1, &mut b), fmi2OK);
        assert_eq!(b, fmi2True);
        assert_eq!(api::set_integer::<M>(f.c, &vr::SUBSTEPS, 1, &5), fmi2Error); // fixed
        let v = CString::new("x").unwrap();
        assert_eq!(api::set_string::<M>(f.c, &vr::LABEL, 1, &v.as_ptr()), fmi2Error); // fixed
                                                                                      // values stay readable in state Error
        let mut xs = [0.0; 4];
        let r = [vr::PERIOD, vr::G, vr::OMEGA0, vr::X];
        assert_eq!(api::get_real::<M>(f.c, r.as_ptr(), 4, xs.as_mut_ptr()), fmi2OK);
        assert_eq!(xs, [2.0 * std::f64::consts::PI, 9.81, 1.0, 1.0]);
        // two strings in one call stay valid together
        let mut ps = [null(); 2];
        assert_eq!(api::get_string::<M>(f.c, [vr::LABEL, vr::LABEL].as_ptr(), 2, ps.as_mut_ptr()), fmi2OK);
        assert_eq!((cstr(ps[0]), cstr(ps[1])), ("osc".to_string(), "osc".to_string()));
    }
}

// ------------------------------------------------------------ FMU state

#[test]
fn get_set_state_gives_identical_continuation() {
    let f = Fmu::initialized();
    f.set(vr::F, 0.3);
    f.run(10, 0.05);
    let s = f.get_state();
    let a = f.run(20, 0.05);
    assert_eq!(unsafe { api::set_fmu_state::<M>(f.c, s) }, fmi2OK);
    assert!((f.time() - 0.5).abs() < 1e-12);
    let b = f.run(20, 0.05);
    assert_eq!(a, b);
    // reuse of an existing state object (*state != NULL): overwritten in place
    let mut s2 = s;
    assert_eq!(unsafe { api::get_fmu_state::<M>(f.c, &mut s2) }, fmi2OK);
    assert_eq!(s2, s);
    f.free_state(s);
    // freeing NULL is ignored
    assert_eq!(unsafe { api::free_fmu_state::<M>(f.c, null_mut()) }, fmi2OK);
    assert_eq!(unsafe { api::free_fmu_state::<M>(f.c, &mut null_mut()) }, fmi2OK);
}

#[test]
fn serialize_roundtrip_into_fresh_instance() {
    let f = Fmu::initialized();
    f.set(vr::F, -0.2);
    f.set(vr::ZETA, 0.3);
    f.run(7, 0.1);
    let s = f.get_state();
    let bytes = f.serialize(s);
    f.free_state(s);
    assert_eq!(&bytes[..8], b"RPFMUST1");
    let a = f.run(30, 0.1);

    let g = Fmu::new(); // fresh, state Instantiated
    let (st, s) = g.deserialize(&bytes);
    assert_eq!(st, fmi2OK, "{:?}", g.log.all());
    assert_eq!(unsafe { api::set_fmu_state::<M>(g.c, s) }, fmi2OK);
    assert_eq!(g.state(), MachineState::StepComplete);
    assert_eq!(g.get(vr::ZETA), 0.3);
    let b = g.run(30, 0.1);
    assert_eq!(a, b);
    // serializing again gives the same bytes
    assert_eq!(g.serialize(s), bytes);
    g.free_state(s);
}

#[test]
fn bad_serialized_states_refused() {
    let f = Fmu::initialized();
    f.run(3, 0.1);
    let s = f.get_state();
    let bytes = f.serialize(s);
    // buffer too small
    let mut small = vec![0u8; bytes.len() - 1];
    assert_eq!(
        unsafe { api::serialize_fmu_state::<M>(f.c, s, small.as_mut_ptr() as *mut fmi2Byte, small.len()) },
        fmi2Error
    );
    assert!(f.last_error().contains("too small"));
    f.free_state(s);
    let expect = |b: &[u8], needle: &str| {
        f.log.take();
        let (st, p) = f.deserialize(b);
        assert_eq!(st, fmi2Error, "{needle}");
        assert!(p.is_null());
        assert!(f.last_error().contains(needle), "{needle}: {:?}", f.log.all());
    };
    // every prefix
    for n in 0..bytes.len() {
        expect(&bytes[..n], "truncated");
    }
    let mut long = bytes.clone();
    long.extend_from_slice(&[0, 0, 0]);
    expect(&long, "too long");
    // any single flipped byte: the checksum (or, in the header, the
    // magic, version or lengths) refuses it
    for i in 0..bytes.len() {
        let mut c = bytes.clone();
        c[i] ^= 0x5a;
        f.log.take();
        let (st, p) = f.deserialize(&c);
        assert_eq!(st, fmi2Error, "byte {i} flipped");
        assert!(p.is_null());
    }
    for i in [20, 40, bytes.len() - 20, bytes.len() - 3] {
        let mut c = bytes.clone();
        c[i] ^= 0x5a;
        expect(&c, "checksum");
    }
    let mut c = bytes.clone();
    c[0] = b'X';
    expect(&c, "wrong magic");
    // a state of format version 1 (before the serde payload) and of a
    // later version
    for v in [1u8, 3] {
        let mut c = bytes.clone();
        c[8] = v;
        expect(&c, &format!("format version {v}, this FMU reads version 2"));
    }
    // another GUID, consistent checksum
    let glen = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let mut c = bytes.clone();
    c[16] = b'#';
    let n = c.len();
    let sum = fnv1a64(&c[..n - 8]);
    c[n - 8..].copy_from_slice(&sum.to_le_bytes());
    assert!(glen > 1);
    expect(&c, "belongs to GUID");
    // huge announced payload length
    let mut c = bytes.clone();
    let off = 16 + glen;
    c[off..off + 8].copy_from_slice(&u64::MAX.to_le_bytes());
    expect(&c, "truncated");
    // payloads with a consistent envelope and checksum but bad contents
    let payload_at = 16 + glen + 8;
    let payload: StatePayload = postcard::from_bytes(&bytes[payload_at..bytes.len() - 8]).unwrap();
    let with_payload = |p: &[u8]| {
        let mut c = bytes[..16 + glen].to_vec();
        c.extend_from_slice(&(p.len() as u64).to_le_bytes());
        c.extend_from_slice(p);
        let sum = fnv1a64(&c);
        c.extend_from_slice(&sum.to_le_bytes());
        c
    };
    let enc = |p: &StatePayload| postcard::to_stdvec(p).unwrap();
    // the payload re-encoded is accepted (the envelope is built right)
    let (st, p) = f.deserialize(&with_payload(&enc(&payload)));
    assert_eq!(st, fmi2OK);
    f.free_state(p);
    let mut long = enc(&payload);
    long.push(0);
    expect(&with_payload(&long), "bytes after the payload's data");
    let full = enc(&payload);
    for n in 0..full.len() {
        f.log.take();
        let (st, p) = f.deserialize(&with_payload(&full[..n]));
        assert_eq!(st, fmi2Error, "payload cut to {n} bytes");
        assert!(p.is_null());
    }
    for h in [f64::NAN, f64::INFINITY, -0.1, 0.0] {
        let bad = StatePayload { step_size: Some(h), ..payload.clone() };
        expect(&with_payload(&enc(&bad)), "invalid communication step size");
    }
    let bad = StatePayload { machine: 99, ..payload.clone() };
    expect(&with_payload(&enc(&bad)), "invalid instance state 99");
    let bad = StatePayload { last_step_status: 4, ..payload.clone() };
    expect(&with_payload(&enc(&bad)), "invalid last doStep status 4");
    // NULL bytes with size > 0
    let mut p: fmi2FMUstate = null_mut();
    assert_eq!(unsafe { api::de_serialize_fmu_state::<M>(f.c, null(), 10, &mut p) }, fmi2Error);
    // instance still fine
    step_ok(&f);
}

#[test]
fn set_state_recovers_from_error() {
    let f = Fmu::initialized();
    f.run(2, 0.1);
    let s = f.get_state();
    let x = f.get(vr::X);
    f.set(vr::F, 2e9);
    assert_eq!(f.step(f.time(), 0.1), fmi2Error);
    assert_eq!(f.state(), MachineState::Error);
    assert_eq!(unsafe { api::set_fmu_state::<M>(f.c, s) }, fmi2OK);
    assert_eq!(f.state(), MachineState::StepComplete);
    assert_eq!(f.get(vr::X), x);
    assert_eq!(f.get(vr::F), 0.0);
    step_ok(&f);
    // a state saved before initialisation brings the instance back there
    let g = Fmu::new();
    let s0 = g.get_state();
    g.init();
    g.run(2, 0.1);
    assert_eq!(unsafe { api::set_fmu_state::<M>(g.c, s0) }, fmi2OK);
    assert_eq!(g.state(), MachineState::Instantiated);
    init_then_step(&g);
    g.free_state(s0);
    f.free_state(s);
}

// ------------------------------------------------------------ threads

#[test]
fn eight_instances_on_eight_threads_agree() {
    let run = |seed: usize| {
        let f = Fmu::initialized();
        f.set(vr::F, 0.7);
        let mut out = f.run(500, 0.02);
        let s = f.get_state();
        let bytes = f.serialize(s);
        f.free_state(s);
        out.push((bytes.len() as u64, fnv1a64(&bytes)));
        let _ = seed;
        out
    };
    let reference = run(0);
    let results: Vec<_> = std::thread::scope(|sc| {
        let hs: Vec<_> = (1..=8).map(|i| sc.spawn(move || run(i))).collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for r in results {
        assert_eq!(r, reference);
    }
}

// ------------------------------------------------------------ random calls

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
}

/// Reference state machine: where each function may be called (written
/// independently of the implementation's table, from FMI 2.0 section 4.2.4).
fn legal(func: &str, s: MachineState) -> bool {
    use MachineState::*;
    let any_but_fatal = s != Fatal;
    match func {
        "setDebugLogging" | "reset" | "getFMUstate" | "setFMUstate" | "serialize" | "deserialize" => any_but_fatal,
        "freeFMUstate" => true,
        "setupExperiment" | "enter" => s == Instantiated,
        "exit" => s == InitializationMode,
        "terminate" | "doStep" => s == StepComplete,
        "getReal" | "getString" | "directional" => matches!(s, InitializationMode | StepComplete | Terminated | Error),
        "setReal" | "setInteger" => matches!(s, Instantiated | InitializationMode | StepComplete),
        "status" => matches!(s, StepComplete | Terminated | Error),
        "cancel" => false,
        _ => unreachable!("{func}"),
    }
}

/// May this Real be set in this state (oscillator table)?
fn real_settable(r: u32, s: MachineState) -> bool {
    use MachineState::*;
    match r {
        vr::F | vr::ZETA | vr::MAX_STEP => matches!(s, Instantiated | InitializationMode | StepComplete),
        vr::OMEGA0 | vr::X0 => matches!(s, Instantiated | InitializationMode),
        _ => false,
    }
}

#[test]
fn randomized_call_sequences() {
    for seed in [1u64, 2, 3, 0x9e3779b97f4a7c15, 12345] {
        let mut rng = XorShift(seed);
        let f = Fmu::new();
        let mut states: Vec<(fmi2FMUstate, MachineState)> = Vec::new();
        let mut serialized: Vec<Vec<u8>> = Vec::new();
        let vrs = [vr::X, vr::V, vr::F, vr::OMEGA0, vr::ZETA, vr::X0, vr::PERIOD, vr::G, vr::MAX_STEP, 9, 100, 12345];
        let reals = [0.0, 0.5, -0.5, 1.0, 3.0, 1e10, -1.0, f64::NAN, f64::INFINITY, 1e-300, 2.0];
        let mut counts = std::collections::HashMap::<&str, [usize; 2]>::new();
        for i in 0..1000 {
            let before = f.state();
            let pick = rng.below(19);
            let (name, status): (&str, fmi2Status) = unsafe {
                match pick {
                    0 => (
                        "setupExperiment",
                        api::setup_experiment::<M>(f.c, rng.below(2) as i32, 1e-6, 0.0, rng.below(2) as i32, 10.0),
                    ),
                    1 => ("enter", api::enter_initialization_mode::<M>(f.c)),
                    2 => ("exit", api::exit_initialization_mode::<M>(f.c)),
                    3 if rng.chance(4) => ("terminate", api::terminate::<M>(f.c)),
                    4 if rng.chance(3) => ("reset", api::reset::<M>(f.c)),
                    5 | 6 => {
                        let n = rng.below(3) as usize;
                        let r: Vec<u32> = (0..n).map(|_| vrs[rng.below(vrs.len() as u64) as usize]).collect();
                        let mut out = vec![0.0; n];
                        let null_arrays = n > 0 && rng.chance(8);
                        let st = if null_arrays {
                            api::get_real::<M>(f.c, null(), n, null_mut())
                        } else {
                            api::get_real::<M>(f.c, r.as_ptr(), n, out.as_mut_ptr())
                        };
                        let valid = !null_arrays && r.iter().all(|&x| x <= vr::MAX_STEP);
                        if legal("getReal", before) && valid {
                            assert_eq!(st, fmi2OK, "seed {seed} call {i}: getReal {r:?} {:?}", f.log.all().last());
                        }
                        ("getReal", st)
                    }
                    7 | 8 => {
                        let r = vrs[rng.below(vrs.len() as u64) as usize];
                        let x = reals[rng.below(reals.len() as u64) as usize];
                        let st = f.set(r, x);
                        let model_ok = match r {
                            vr::OMEGA0 | vr::MAX_STEP => x > 0.0,
                            vr::ZETA => x >= 0.0,
                            _ => true,
                        };
                        let expect_ok =
                            legal("setReal", before) && real_settable(r, before) && x.is_finite() && model_ok;
                        assert_eq!(
                            st == fmi2OK,
                            expect_ok,
                            "seed {seed} call {i}: setReal vr {r} = {x} in {before:?}: {st:?}"
                        );
                        ("setReal", st)
                    }
                    9 => {
                        let v = rng.below(2000) as i32 - 500;
                        let st = api::set_integer::<M>(f.c, &vr::SUBSTEPS, 1, &v);
                        let ok = matches!(before, MachineState::Instantiated | MachineState::InitializationMode)
                            && (1..=1000).contains(&v);
                        assert_eq!(st == fmi2OK, ok, "seed {seed} call {i}: setInteger {v} in {before:?}");
                        ("setInteger", st)
                    }
                    10..=12 => {
                        let t = if rng.chance(5) { f.time_raw() + 0.25 } else { f.time_raw() };
                        let h = [0.1, 0.05, 0.0, -0.1, 2.0, f64::NAN, 0.3][rng.below(7) as usize];
                        let st = api::do_step::<M>(f.c, t, h, 0);
                        ("doStep", st)
                    }
                    13 => {
                        let mut s: fmi2FMUstate = null_mut();
                        let st = if rng.chance(6) {
                            api::get_fmu_state::<M>(f.c, null_mut())
                        } else {
                            api::get_fmu_state::<M>(f.c, &mut s)
                        };
                        if st == fmi2OK {
                            states.push((s, before));
                        }
                        ("getFMUstate", st)
                    }
                    14 if !states.is_empty() => {
                        let k = rng.below(states.len() as u64) as usize;
                        let st = api::set_fmu_state::<M>(f.c, states[k].0);
                        if st == fmi2OK {
                            assert_eq!(
                                f.state(),
                                states[k].1,
                                "seed {seed} call {i}: setFMUstate restores the machine state"
                            );
                        }
                        ("setFMUstate", st)
                    }
                    15 if !states.is_empty() => {
                        let k = rng.below(states.len() as u64) as usize;
                        let (mut s, _) = states.swap_remove(k);
                        let st = api::free_fmu_state::<M>(f.c, &mut s);
                        assert_eq!(st, fmi2OK);
                        assert!(s.is_null());
                        ("freeFMUstate", st)
                    }
                    16 => {
                        if !states.is_empty() && rng.chance(2) {
                            let k = rng.below(states.len() as u64) as usize;
                            let mut n = 0;
                            let st = api::serialized_fmu_state_size::<M>(f.c, states[k].0, &mut n);
                            if st == fmi2OK {
                                let mut b = vec![0u8; n];
                                let st2 =
                                    api::serialize_fmu_state::<M>(f.c, states[k].0, b.as_mut_ptr() as *mut fmi2Byte, n);
                                assert_eq!(st2, fmi2OK);
                                serialized.push(b);
                            }
                            ("serialize", st)
                        } else if !serialized.is_empty() {
                            let mut b = serialized[rng.below(serialized.len() as u64) as usize].clone();
                            let corrupt = rng.chance(3);
                            if corrupt {
                                let k = rng.below(b.len() as u64) as usize;
                                if rng.chance(2) {
                                    b.truncate(k)
                                } else {
                                    b[k] ^= 1 << rng.below(8)
                                }
                            }
                            let mut s: fmi2FMUstate = null_mut();
                            let st =
                                api::de_serialize_fmu_state::<M>(f.c, b.as_ptr() as *const fmi2Byte, b.len(), &mut s);
                            if corrupt {
                                assert_eq!(st, fmi2Error, "seed {seed} call {i}: corrupted state accepted");
                            }
                            if st == fmi2OK {
                                // machine state stored in the bytes: the payload's first
                                // byte (a u8 in postcard), after the payload length
                                let glen = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
                                let ms = MachineState::from_u8(b[16 + glen + 8]).unwrap();
                                states.push((s, ms));
                            }
                            ("deserialize", st)
                        } else {
                            ("deserialize", api::de_serialize_fmu_state::<M>(f.c, null(), 3, &mut null_mut()))
                        }
                    }
                    17 => {
                        let kind = rng.below(5) as i32;
                        let st = match rng.below(5) {
                            0 => api::get_status::<M>(f.c, kind, &mut fmi2OK),
                            1 => api::get_real_status::<M>(f.c, kind, &mut 0.0),
                            2 => api::get_integer_status::<M>(f.c, kind, &mut 0),
                            3 => api::get_boolean_status::<M>(f.c, kind, &mut 0),
                            _ => api::get_string_status::<M>(f.c, kind, &mut null()),
                        };
                        ("status", st)
                    }
                    _ => match rng.below(4) {
                        0 => ("cancel", api::cancel_step::<M>(f.c)),
                        1 => (
                            "directional",
                            api::get_directional_derivative::<M>(f.c, null(), 0, null(), 0, null(), null_mut()),
                        ),
                        2 => {
                            let mut p: fmi2String = null();
                            ("getString", api::get_string::<M>(f.c, &vr::LABEL, 1, &mut p))
                        }
                        _ => {
                            let on = rng.below(2) as i32;
                            ("setDebugLogging", api::set_debug_logging::<M>(f.c, on, 0, null()))
                        }
                    },
                }
            };
            let after = f.state();
            counts.entry(name).or_default()[(status == fmi2OK) as usize] += 1;
            assert_ne!(status, fmi2Fatal, "seed {seed} call {i}: {name}");
            assert_ne!(after, MachineState::Fatal);
            if !legal(name, before) {
                assert_eq!(status, fmi2Error, "seed {seed} call {i}: {name} in {before:?} must fail");
                assert!(f.last_error().contains("illegal call in state"), "{}", f.last_error());
            }
            // fmi2Error is sticky
            if status == fmi2Error {
                assert_eq!(after, MachineState::Error, "seed {seed} call {i}: {name} -> fmi2Error");
            }
            if name == "directional" || name == "cancel" {
                assert_eq!(status, fmi2Error, "unsupported");
            }
            // successor states
            match (name, status) {
                ("enter", fmi2OK) => assert_eq!(after, MachineState::InitializationMode),
                ("exit", fmi2OK) => assert_eq!(after, MachineState::StepComplete),
                ("terminate", fmi2OK) => assert_eq!(after, MachineState::Terminated),
                ("reset", fmi2OK) => assert_eq!(after, MachineState::Instantiated),
                (_, fmi2Error) => {}
                ("setFMUstate", _) | ("doStep", _) => {}
                _ => assert_eq!(after, before, "seed {seed} call {i}: {name} -> {status:?} changed state"),
            }
            // fmi2Error is sticky: recover often, and often straight into step mode
            if f.state() == MachineState::Error && rng.chance(2) {
                assert_eq!(unsafe { api::reset::<M>(f.c) }, fmi2OK);
                if rng.chance(2) {
                    f.init();
                }
            }
        }
        for (mut s, _) in states.drain(..) {
            assert_eq!(unsafe { api::free_fmu_state::<M>(f.c, &mut s) }, fmi2OK);
        }
        // the sequence exercised both outcomes of the main functions
        for k in ["setReal", "doStep", "getReal"] {
            let [bad, good] = counts[k];
            assert!(bad > 0 && good > 0, "seed {seed}: {k} {bad} failed / {good} ok");
        }
    }
}

impl Fmu {
    /// The model's time, read directly (works in every state).
    fn time_raw(&self) -> f64 {
        use fmi2_layer::FmuModel;
        unsafe { (*(self.c as *const Instance<M>)).model().time() }
    }
}

#[test]
fn interior_nul_in_messages_is_replaced() {
    let c = fmi2_layer::log::to_cstring("a\0b%s");
    assert_eq!(c.to_str().unwrap(), "a\u{FFFD}b%s");
}

// ------------------------------------------------------------ Model Exchange

type Me = testmodel::OscillatorMe;

/// A Model Exchange instance of the oscillator, initialised (EventMode).
fn me_instance() -> (fmi2Component, Box<Log>) {
    let log = Box::new(Log::default());
    let cb = callbacks(&log);
    let name = CString::new("me").unwrap();
    let guid = CString::new(testmodel::GUID_ME).unwrap();
    let loc = CString::new(uri(&resource_dir(None))).unwrap();
    let c = unsafe {
        api::instantiate::<Me>(name.as_ptr(), fmi2ModelExchange, guid.as_ptr(), loc.as_ptr(), &cb, fmi2False, fmi2False)
    };
    assert!(!c.is_null(), "{:?}", log.all());
    (c, log)
}

fn me_state(c: fmi2Component) -> MachineState {
    unsafe { (*(c as *const Instance<Me>)).state() }
}

/// An ME instance in ContinuousTimeMode (x = [1, 0], zeta = 0).
unsafe fn me_in_continuous_time() -> (fmi2Component, Box<Log>) {
    let (c, log) = me_instance();
    assert_eq!(api::setup_experiment::<Me>(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
    assert_eq!(api::enter_initialization_mode::<Me>(c), fmi2OK);
    assert_eq!(api::set_real::<Me>(c, &vr::ZETA, 1, &0.0), fmi2OK);
    assert_eq!(api::exit_initialization_mode::<Me>(c), fmi2OK);
    let mut ei = std::mem::zeroed::<fmi2EventInfo>();
    assert_eq!(api::new_discrete_states::<Me>(c, &mut ei), fmi2OK);
    assert_eq!(api::enter_continuous_time_mode::<Me>(c), fmi2OK);
    (c, log)
}

/// Every bad argument of a Model Exchange function is an fmi2Error with a
/// message; the error is sticky (state Error), changes no state value and
/// fmi2Reset leads on.
#[test]
fn model_exchange_bad_arguments_are_sticky_errors() {
    type Call = (&'static str, fn(fmi2Component) -> fmi2Status);
    let calls: [Call; 9] = [
        ("nx", |c| unsafe { api::get_derivatives::<Me>(c, [0.0; 3].as_mut_ptr(), 3) }),
        ("NULL", |c| unsafe { api::get_derivatives::<Me>(c, null_mut(), 2) }),
        ("not finite", |c| unsafe { api::set_continuous_states::<Me>(c, [f64::NAN, 0.0].as_ptr(), 2) }),
        ("NULL", |c| unsafe { api::set_continuous_states::<Me>(c, null(), 2) }),
        ("nx", |c| unsafe { api::set_continuous_states::<Me>(c, [0.0].as_ptr(), 1) }),
        ("finite", |c| unsafe { api::set_time::<Me>(c, f64::INFINITY) }),
        ("NULL", |c| unsafe {
            let mut b = fmi2False;
            api::completed_integrator_step::<Me>(c, fmi2True, null_mut(), &mut b)
        }),
        ("ni", |c| unsafe { api::get_event_indicators::<Me>(c, null_mut(), 1) }),
        ("not available for a Model Exchange instance", |c| unsafe { api::do_step::<Me>(c, 0.0, 0.1, fmi2True) }),
    ];
    for (needle, call) in calls {
        unsafe {
            let (c, log) = me_in_continuous_time();
            assert_eq!(call(c), fmi2Error, "{needle}");
            let all = log.all();
            assert!(
                all.iter().any(|e| e.status == fmi2Error && e.message.contains(needle)),
                "no error containing {needle:?}: {all:#?}"
            );
            assert_eq!(me_state(c), MachineState::Error, "{needle}");
            let mut x = [0.0; 2];
            assert_eq!(api::get_continuous_states::<Me>(c, x.as_mut_ptr(), 2), fmi2OK);
            assert_eq!(x, [1.0, 0.0], "{needle}: a refused call changed the state");
            assert_eq!(api::enter_continuous_time_mode::<Me>(c), fmi2Error);
            assert_eq!(api::reset::<Me>(c), fmi2OK);
            assert_eq!(me_state(c), MachineState::Instantiated);
            api::free_instance::<Me>(c);
        }
    }
}

/// The master's side of Model Exchange (fixed-step RK4 on getDerivatives)
/// reproduces cos t.
#[test]
fn model_exchange_run() {
    let (c, _log) = me_instance();
    unsafe {
        let mut x = [0.0; 2];
        let mut dx = [0.0; 2];
        // derivatives are not available before initialization (then: reset)
        assert_eq!(api::get_derivatives::<Me>(c, dx.as_mut_ptr(), 2), fmi2Error);
        assert_eq!(me_state(c), MachineState::Error);
        assert_eq!(api::reset::<Me>(c), fmi2OK);
        assert_eq!(api::setup_experiment::<Me>(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
        assert_eq!(api::enter_initialization_mode::<Me>(c), fmi2OK);
        assert_eq!(api::set_real::<Me>(c, &vr::ZETA, 1, &0.0), fmi2OK);
        assert_eq!(api::exit_initialization_mode::<Me>(c), fmi2OK);
        assert_eq!(me_state(c), MachineState::EventMode);
        let mut ei = std::mem::zeroed::<fmi2EventInfo>();
        assert_eq!(api::new_discrete_states::<Me>(c, &mut ei), fmi2OK);
        assert_eq!(ei.newDiscreteStatesNeeded, fmi2False);
        assert_eq!(api::enter_continuous_time_mode::<Me>(c), fmi2OK);
        assert_eq!(me_state(c), MachineState::ContinuousTimeMode);
        assert_eq!(api::get_continuous_states::<Me>(c, x.as_mut_ptr(), 2), fmi2OK);
        assert_eq!(x, [1.0, 0.0]);
        let mut nom = [0.0; 2];
        assert_eq!(api::get_nominals_of_continuous_states::<Me>(c, nom.as_mut_ptr(), 2), fmi2OK);
        assert!(nom.iter().all(|&v| v > 0.0));
        assert_eq!(api::get_event_indicators::<Me>(c, null_mut(), 0), fmi2OK);

        // the master integrates x'' = −x with RK4, h = 0.01, to t = 6
        let f = |y: [f64; 2]| -> [f64; 2] {
            let mut d = [0.0; 2];
            assert_eq!(api::set_continuous_states::<Me>(c, y.as_ptr(), 2), fmi2OK);
            assert_eq!(api::get_derivatives::<Me>(c, d.as_mut_ptr(), 2), fmi2OK);
            d
        };
        let h = 0.01;
        let mut y = x;
        for k in 0..600 {
            let t = k as f64 * h;
            assert_eq!(api::set_time::<Me>(c, t + 0.5 * h), fmi2OK);
            let k1 = f(y);
            let k2 = f([y[0] + 0.5 * h * k1[0], y[1] + 0.5 * h * k1[1]]);
            let k3 = f([y[0] + 0.5 * h * k2[0], y[1] + 0.5 * h * k2[1]]);
            let k4 = f([y[0] + h * k3[0], y[1] + h * k3[1]]);
            for i in 0..2 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            assert_eq!(api::set_time::<Me>(c, t + h), fmi2OK);
            assert_eq!(api::set_continuous_states::<Me>(c, y.as_ptr(), 2), fmi2OK);
            let (mut enter, mut term) = (fmi2True, fmi2True);
            assert_eq!(api::completed_integrator_step::<Me>(c, fmi2True, &mut enter, &mut term), fmi2OK);
            assert_eq!((enter, term), (fmi2False, fmi2False));
        }
        assert!((y[0] - 6.0f64.cos()).abs() < 1e-8, "{}", y[0]);
        // der(v) as a variable equals the second derivative
        let mut a = 0.0;
        assert_eq!(api::get_real::<Me>(c, &vr::A, 1, &mut a), fmi2OK);
        assert!((a + y[0]).abs() < 1e-12);
        assert_eq!(api::terminate::<Me>(c), fmi2OK);
        assert_eq!(
            api::get_derivatives::<Me>(c, dx.as_mut_ptr(), 2),
            fmi2OK,
            "derivatives stay readable after terminate"
        );
        api::free_instance::<Me>(c);
    }
    // ME functions on a Co-Simulation instance are errors
    let f = Fmu::initialized();
    let mut dx = [0.0; 2];
    assert_eq!(unsafe { api::get_derivatives::<M>(f.c, dx.as_mut_ptr(), 0) }, fmi2Error);
    assert!(f.last_error().contains("not available for a Co-Simulation instance"));
    assert_eq!(f.state(), MachineState::Error);
    assert_eq!(unsafe { api::set_time::<M>(f.c, 1.0) }, fmi2Error);
}

// ------------------------------------------------------------ directional derivatives

/// An instance of [`Me`] of type `ty`, logging into the returned log.
fn me_typed(ty: fmi2Type) -> (fmi2Component, Box<Log>) {
    let log = Box::new(Log::default());
    let cb = callbacks(&log);
    let name = CString::new("dd").unwrap();
    let guid = CString::new(testmodel::GUID_ME).unwrap();
    let loc = CString::new(uri(&resource_dir(None))).unwrap();
    let c =
        unsafe { api::instantiate::<Me>(name.as_ptr(), ty, guid.as_ptr(), loc.as_ptr(), &cb, fmi2False, fmi2False) };
    assert!(!c.is_null(), "{:?}", log.all());
    (c, log)
}

/// `J dv` through fmi2GetDirectionalDerivative of [`Me`].
unsafe fn dd(c: fmi2Component, unknowns: &[u32], knowns: &[u32], dv: &[f64]) -> (fmi2Status, Vec<f64>) {
    let mut out = vec![f64::NAN; unknowns.len()];
    let s = api::get_directional_derivative::<Me>(
        c,
        unknowns.as_ptr(),
        unknowns.len(),
        knowns.as_ptr(),
        knowns.len(),
        dv.as_ptr(),
        out.as_mut_ptr(),
    );
    (s, out)
}

/// Model Exchange: the directional derivative of (der(x) = v, der(v), x)
/// along (x, v, F) equals a central difference of fmi2GetDerivatives after
/// fmi2SetContinuousStates / fmi2SetReal, and the XML says
/// providesDirectionalDerivative="true".
#[test]
fn directional_derivative_model_exchange_matches_finite_differences() {
    unsafe {
        let (c, log) = me_in_continuous_time();
        let x0 = [0.3, -0.2];
        let f0 = 0.5;
        assert_eq!(api::set_continuous_states::<Me>(c, x0.as_ptr(), 2), fmi2OK);
        assert_eq!(api::set_real::<Me>(c, &vr::F, 1, &f0), fmi2OK);
        let dir = [1.0, 2.0, 3.0];
        let (s, got) = dd(c, &[vr::V, vr::A, vr::X], &[vr::X, vr::V, vr::F], &dir);
        assert_eq!(s, fmi2OK, "{:?}", log.all());
        // central difference of [der(x), der(v)] and x along the direction
        let eps = 1e-6;
        let mut fd = [0.0; 3];
        for sign in [1.0, -1.0] {
            let x = [x0[0] + sign * eps * dir[0], x0[1] + sign * eps * dir[1]];
            let f = f0 + sign * eps * dir[2];
            assert_eq!(api::set_continuous_states::<Me>(c, x.as_ptr(), 2), fmi2OK);
            assert_eq!(api::set_real::<Me>(c, &vr::F, 1, &f), fmi2OK);
            let mut d = [0.0; 2];
            assert_eq!(api::get_derivatives::<Me>(c, d.as_mut_ptr(), 2), fmi2OK);
            let mut xv = 0.0;
            assert_eq!(api::get_real::<Me>(c, &vr::X, 1, &mut xv), fmi2OK);
            for (k, v) in [d[0], d[1], xv].into_iter().enumerate() {
                fd[k] += sign * v / (2.0 * eps);
            }
        }
        for k in 0..3 {
            assert!((got[k] - fd[k]).abs() < 1e-8, "unknown {k}: {} vs finite difference {}", got[k], fd[k]);
        }
        // zeta = 0, omega0 = 1: der(v) = F − x, so J dv = 3 − 1 = 2
        assert!((got[1] - 2.0).abs() < 1e-15);
        // nUnknown = 0 needs no arrays; nKnown = 0 gives zeros
        assert_eq!(api::get_directional_derivative::<Me>(c, null(), 0, null(), 0, null(), null_mut()), fmi2OK);
        let (s, z) = dd(c, &[vr::A, vr::X], &[], &[]);
        assert_eq!((s, z), (fmi2OK, vec![0.0, 0.0]));
        // legal in EventMode too, and after terminate
        assert_eq!(api::enter_event_mode::<Me>(c), fmi2OK);
        assert_eq!(dd(c, &[vr::A], &[vr::X], &[1.0]).0, fmi2OK);
        assert_eq!(api::terminate::<Me>(c), fmi2OK);
        assert_eq!(dd(c, &[vr::A], &[vr::X], &[1.0]), (fmi2OK, vec![-1.0]));
        api::free_instance::<Me>(c);
    }
    let xml = fmi2_layer::model_description::model_description_xml(
        &testmodel::model_info_me("osc"),
        fmi2_layer::LOG_CATEGORIES,
    )
    .unwrap();
    assert_eq!(xml.matches("providesDirectionalDerivative=\"true\"").count(), 2, "CS and ME");
    let xml =
        fmi2_layer::model_description::model_description_xml(&testmodel::model_info("osc"), fmi2_layer::LOG_CATEGORIES)
            .unwrap();
    assert_eq!(xml.matches("providesDirectionalDerivative=\"false\"").count(), 1);
}

/// Co-Simulation: knowns are inputs only, unknowns outputs (and initial
/// unknowns in InitializationMode only); Instantiated is not a legal state.
#[test]
fn directional_derivative_co_simulation_knowns_and_unknowns() {
    unsafe {
        let (c, log) = me_typed(fmi2CoSimulation);
        let last_error = || log.all().iter().rev().find(|e| e.status == fmi2Error).map(|e| e.message.clone());
        assert_eq!(dd(c, &[vr::X], &[vr::F], &[1.0]).0, fmi2Error);
        assert!(last_error().unwrap().contains("illegal call in state Instantiated"));
        assert_eq!(api::reset::<Me>(c), fmi2OK);
        assert_eq!(api::setup_experiment::<Me>(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
        assert_eq!(api::enter_initialization_mode::<Me>(c), fmi2OK);
        // the calculated parameter `period` is an initial unknown: allowed here
        assert_eq!(dd(c, &[vr::PERIOD, vr::X], &[vr::F], &[1.0]), (fmi2OK, vec![0.0, 0.0]));
        assert_eq!(api::exit_initialization_mode::<Me>(c), fmi2OK);
        assert_eq!(dd(c, &[vr::X, vr::V], &[vr::F], &[2.0]), (fmi2OK, vec![0.0, 0.0]));
        type Bad = (&'static [u32], &'static [u32], &'static str);
        let bad: [Bad; 3] = [
            (&[vr::PERIOD], &[vr::F], "'period' (vr 6, causality calculatedParameter) is not an output (initial unknowns only in InitializationMode)"),
            (&[vr::A], &[vr::F], "vUnknown_ref[0]: 'der(v)' (vr 9, causality local) is not an output"),
            (&[vr::X], &[vr::X], "vKnown_ref[0]: 'x' (vr 0, causality output) is not an input (states are knowns only in Model Exchange)"),
        ];
        for (u, k, needle) in bad {
            let (s, _) = dd(c, u, k, &[1.0]);
            assert_eq!(s, fmi2Error, "{needle}");
            assert!(last_error().unwrap().contains(needle), "{:?} lacks {needle}", last_error());
            assert_eq!(api::reset::<Me>(c), fmi2OK);
            assert_eq!(api::setup_experiment::<Me>(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
            assert_eq!(api::enter_initialization_mode::<Me>(c), fmi2OK);
            assert_eq!(api::exit_initialization_mode::<Me>(c), fmi2OK);
        }
        api::free_instance::<Me>(c);
    }
}

/// Every bad argument is an fmi2Error naming it; the error is sticky; no
/// NaN is returned with fmi2OK.
#[test]
fn directional_derivative_bad_arguments() {
    type Call = (&'static str, fn(fmi2Component) -> fmi2Status);
    fn out(c: fmi2Component, u: &[u32], k: &[u32], dv: &[f64]) -> fmi2Status {
        unsafe { dd(c, u, k, dv).0 }
    }
    let calls: [Call; 11] = [
        ("vUnknown_ref is NULL but nUnknown = 1", |c| unsafe {
            api::get_directional_derivative::<Me>(c, null(), 1, &vr::X, 1, &1.0, &mut 0.0)
        }),
        ("dvUnknown is NULL but nUnknown = 1", |c| unsafe {
            api::get_directional_derivative::<Me>(c, &vr::A, 1, &vr::X, 1, &1.0, null_mut())
        }),
        ("vKnown_ref is NULL but nKnown = 2", |c| unsafe {
            api::get_directional_derivative::<Me>(c, &vr::A, 1, null(), 2, [1.0, 1.0].as_ptr(), &mut 0.0)
        }),
        ("dvKnown is NULL but nKnown = 1", |c| unsafe {
            api::get_directional_derivative::<Me>(c, &vr::A, 1, &vr::X, 1, null(), &mut 0.0)
        }),
        ("vUnknown_ref[1]: unknown value reference 4242", |c| out(c, &[vr::A, 4242], &[vr::X], &[1.0])),
        ("vKnown_ref[0]: unknown value reference 100", |c| out(c, &[vr::A], &[vr::SUBSTEPS], &[1.0])),
        ("vKnown_ref[1]: 'omega0' (vr 3, causality parameter) is not an input or a continuous state", |c| {
            out(c, &[vr::A], &[vr::X, vr::OMEGA0], &[1.0, 1.0])
        }),
        ("vUnknown_ref[0]: 'F' (vr 2, causality input) is not an output or a state derivative", |c| {
            out(c, &[vr::F], &[vr::X], &[1.0])
        }),
        ("dvKnown[0] = NaN is not finite", |c| out(c, &[vr::A], &[vr::X], &[f64::NAN])),
        ("the derivative of 'der(v)' (vr 9) at t = 0e0 s is NaN, not finite", |c| unsafe {
            assert_eq!(api::set_real::<Me>(c, &vr::F, 1, &777.0), fmi2OK);
            dd(c, &[vr::A], &[vr::X], &[1.0]).0
        }),
        ("test error requested with F = 778", |c| unsafe {
            assert_eq!(api::set_real::<Me>(c, &vr::F, 1, &778.0), fmi2OK);
            dd(c, &[vr::A], &[vr::X], &[1.0]).0
        }),
    ];
    for (needle, call) in calls {
        unsafe {
            let (c, log) = me_in_continuous_time();
            assert_eq!(call(c), fmi2Error, "{needle}");
            let all = log.all();
            assert!(
                all.iter().any(|e| e.status == fmi2Error && e.message.contains(needle)),
                "no error containing {needle:?}: {all:#?}"
            );
            assert_eq!(me_state(c), MachineState::Error, "{needle}");
            assert_eq!(api::reset::<Me>(c), fmi2OK);
            api::free_instance::<Me>(c);
        }
    }
}

/// fmi2GetDirectionalDerivative in a state where no value can be read
/// (Instantiated, before fmi2EnterInitializationMode) is an fmi2Error
/// naming the call, not a value.
#[test]
fn directional_derivative_in_the_wrong_state_is_an_error() {
    unsafe {
        let (c, log) = me_instance();
        let mut out = [f64::NAN];
        let st = api::get_directional_derivative::<Me>(c, &vr::A, 1, &vr::X, 1, &1.0, out.as_mut_ptr());
        assert_eq!(st, fmi2Error);
        let all = log.all();
        assert!(
            all.iter().any(|e| e.status == fmi2Error && e.message.contains("fmi2GetDirectionalDerivative")),
            "{all:#?}"
        );
        api::free_instance::<Me>(c);
    }
}

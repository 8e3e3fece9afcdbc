//! The rule that no output, derivative or state reaches a master as NaN or
//! inf with fmi2OK, through the FMI layer as an importer calls it: a run
//! that diverges ends with a terminating discard naming what left which
//! bound at which time; absurd inputs and start values are refused with the
//! bound in the message; a step whose outcome is predictable is refused
//! before any work; an explicit solver.rtol wins over the master's tolerance.

#![allow(non_upper_case_globals)]

mod common;

use common::Plate;
use fmi2_layer::api;
use fmi2_layer::instance::MachineState as S;
use fmi2_layer::types::fmi2Status::*;
use fmi2_layer::types::*;
use rotating_plate::config::Config;
use rotating_plate::fmu::plate::variables::{vr, SCALAR_OUTPUTS};
use rotating_plate::fmu::plate::PlateFmu;
use rotating_plate::model::Plate as Model;

/// The paper plate at the linear level, one mode displaced.
const LINEAR: &str = r#"{"level":"linear","modes":{"transverse":[2,1]},"initial":{"q":[1e-3,0]}}"#;

fn omega_1(json: &str) -> f64 {
    Model::new(&Config::from_json(json).unwrap()).frequencies(0.0).frequencies[0]
}

/// Every Real output finite and read with fmi2OK.
fn outputs_finite(p: &Plate) -> bool {
    let nd = 2u32;
    let vrs: Vec<u32> =
        (0..nd).flat_map(|i| [vr::Q + i, vr::QD + i]).chain(SCALAR_OUTPUTS.iter().map(|o| o.vr)).collect();
    vrs.iter().all(|&r| {
        let (s, v) = p.get(r);
        s == fmi2OK && v.is_finite()
    })
}

#[test]
fn supercritical_linear_spin_ends_with_a_terminating_discard() {
    let w1 = omega_1(LINEAR);
    let p = Plate::new(LINEAR, fmi2CoSimulation);
    p.init();
    // spun at 1.5 omega_1(0): the first mode grows like exp(sqrt(1.5^2 - 1) omega_1 t)
    assert_eq!(p.set(vr::OMEGA, 1.5 * w1), fmi2OK);
    let h = 1e-3;
    let mut t = 0.0;
    let mut steps = 0;
    let status = loop {
        let s = p.step(t, h);
        if s != fmi2OK {
            break s;
        }
        assert!(outputs_finite(&p), "an output was not finite with fmi2OK at t = {t}");
        t += h;
        steps += 1;
        assert!(steps < 100_000, "the divergence was never caught");
    };
    assert_eq!(status, fmi2Discard);
    let msg = p.messages(fmi2Discard).join("\n");
    assert!(msg.contains("beyond the model's bound") && msg.contains("q[1]"), "{msg}");
    assert!(msg.contains("diverges above its first critical speed"), "{msg}");
    assert!(msg.contains(&format!("{w1:.6e}")), "{msg}");
    assert!(p.terminated(), "fmi2Terminated must be true");
    assert_eq!(p.state(), S::StepFailed);
    assert_eq!(p.last_successful_time(), t, "the FMU holds the last successful time");
    // growth rate sqrt(1.25) omega_1 from 1 mm to the 1 m bound: ln(1000) / rate
    let expected = (1e3f64).ln() / (1.25f64.sqrt() * w1);
    assert!((t - expected).abs() < 0.1 * expected, "diverged at t = {t}, expected ~{expected}");
    // values are refused from here on, naming why
    let (s, _) = p.get(vr::TAU_HUB);
    assert_eq!(s, fmi2Error);
    let e = p.messages(fmi2Error).join("\n");
    assert!(e.contains("StepFailed") && e.contains("beyond the model's bound"), "{e}");
    // a further step is refused too; fmi2Reset leads on
    assert_eq!(p.step(t, h), fmi2Error);
    assert_eq!(unsafe { api::reset::<PlateFmu>(p.c) }, fmi2OK);
    p.init();
    assert_eq!(p.step(0.0, h), fmi2OK);
}

#[test]
fn absurd_inputs_and_start_values_are_refused_with_the_bound() {
    let p = Plate::new("{}", fmi2CoSimulation);
    p.init();
    for (r, v, name) in [(vr::OMEGA, 1e5, "omega"), (vr::OMEGA, 1e308, "omega"), (vr::OMEGA_DOT, 1e9, "omega_dot")] {
        assert_eq!(p.set(r, v), fmi2Error, "{name} = {v}");
        let e = p.messages(fmi2Error).join("\n");
        assert!(e.contains(&format!("{name} = {v:e} is beyond the model's bound")), "{e}");
        assert!(e.contains("bar speed") || e.contains("Euler"), "{e}");
        assert_eq!(p.state(), S::Error, "sticky");
        assert_eq!(unsafe { api::reset::<PlateFmu>(p.c) }, fmi2OK);
        p.init();
    }
    // an absurd but finite start value: refused when the model is built
    let q = Plate::new("{}", fmi2CoSimulation);
    unsafe {
        assert_eq!(api::setup_experiment::<PlateFmu>(q.c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
        assert_eq!(api::enter_initialization_mode::<PlateFmu>(q.c), fmi2OK);
        assert_eq!(q.set(vr::Q_START + 2, -1e154), fmi2OK);
        assert_eq!(api::exit_initialization_mode::<PlateFmu>(q.c), fmi2Error);
    }
    let e = q.messages(fmi2Error).join("\n");
    assert!(e.contains("initial state: q_start[3]") && e.contains("-1e154 is beyond the model's bound"), "{e}");
}

#[test]
fn predictable_steps_are_refused_before_any_work() {
    // at rest (default FMU, cached exponential): h = 1e308 spans far more
    // than 1e10 rad of the fastest mode
    let p = Plate::new("{}", fmi2CoSimulation);
    p.init();
    assert_eq!(p.step(0.0, 1e308), fmi2Discard);
    let m = p.messages(fmi2Discard).join("\n");
    assert!(m.contains("fastest mode") && m.contains("the longest step is"), "{m}");
    assert!(p.terminated());
    assert_eq!(p.last_successful_time(), 0.0);
    // moving hub: the held omega_dot would take omega beyond its bound
    let p = Plate::new("{}", fmi2CoSimulation);
    p.init();
    assert_eq!(p.set(vr::OMEGA_DOT, 1.0), fmi2OK);
    assert_eq!(p.step(0.0, 1e5), fmi2Discard);
    let m = p.messages(fmi2Discard).join("\n");
    assert!(m.contains("would reach omega = 1e5 rad/s") && m.contains("bar speed"), "{m}");
    // the explicit method's work bound: dop853 at the nonlinear level
    let p = Plate::new(
        r#"{"level":"nonlinear","modes":{"transverse":[2,2]},"initial":{"q":[1e-3,0,0,0]}}"#,
        fmi2CoSimulation,
    );
    p.init();
    assert_eq!(p.step(0.0, 1e-3), fmi2OK);
    unsafe { assert_eq!(api::set_integer::<PlateFmu>(p.c, &vr::MAX_STEPS, 1, &10), fmi2OK) };
    assert_eq!(p.step(1e-3, 10.0), fmi2Discard);
    let m = p.messages(fmi2Discard).join("\n");
    assert!(m.contains("internal steps") && m.contains("solver.max_steps = 10"), "{m}");
    assert_eq!(p.last_successful_time(), 1e-3);
}

#[test]
fn explicit_rtol_wins_over_the_master_tolerance() {
    let setup = |p: &Plate| unsafe {
        assert_eq!(api::setup_experiment::<PlateFmu>(p.c, fmi2True, 1e-4, 0.0, fmi2False, 0.0), fmi2OK);
        assert_eq!(api::enter_initialization_mode::<PlateFmu>(p.c), fmi2OK);
    };
    // not set: the master's tolerance is used
    let p = Plate::new("{}", fmi2CoSimulation);
    setup(&p);
    assert_eq!(p.get(vr::SOLVER_RTOL), (fmi2OK, 1e-4));
    // set before fmi2SetupExperiment: kept
    let p = Plate::new("{}", fmi2CoSimulation);
    assert_eq!(p.set(vr::SOLVER_RTOL, 1e-10), fmi2OK);
    setup(&p);
    assert_eq!(p.get(vr::SOLVER_RTOL), (fmi2OK, 1e-10));
    // set after it: kept too
    let p = Plate::new("{}", fmi2CoSimulation);
    setup(&p);
    assert_eq!(p.set(vr::SOLVER_RTOL, 1e-9), fmi2OK);
    assert_eq!(p.get(vr::SOLVER_RTOL), (fmi2OK, 1e-9));
    // fmi2Reset forgets the explicit setting
    assert_eq!(unsafe { api::reset::<PlateFmu>(p.c) }, fmi2OK);
    setup(&p);
    assert_eq!(p.get(vr::SOLVER_RTOL), (fmi2OK, 1e-4));
}

/// The level's default tolerance is what GetReal reads (1e-10 at the
/// nonlinear level), a master's tolerance replaces it, and an rtol named in
/// the packed configuration is the user's choice: it wins, also after reset.
#[test]
fn a_configured_rtol_wins_and_the_level_default_is_read_back() {
    let enter = |p: &Plate, tol: Option<f64>| unsafe {
        let (defined, t) = tol.map_or((fmi2False, 0.0), |t| (fmi2True, t));
        assert_eq!(api::setup_experiment::<PlateFmu>(p.c, defined, t, 0.0, fmi2False, 0.0), fmi2OK);
        assert_eq!(api::enter_initialization_mode::<PlateFmu>(p.c), fmi2OK);
    };
    let nonlinear = r#"{"level":"nonlinear","modes":{"transverse":[1,1]}}"#;
    let p = Plate::new(nonlinear, fmi2CoSimulation);
    enter(&p, None);
    assert_eq!(p.get(vr::SOLVER_RTOL), (fmi2OK, 1e-10));
    let p = Plate::new(nonlinear, fmi2CoSimulation);
    enter(&p, Some(1e-4));
    assert_eq!(p.get(vr::SOLVER_RTOL), (fmi2OK, 1e-4));
    let p = Plate::new(r#"{"solver":{"rtol":1e-9}}"#, fmi2CoSimulation);
    enter(&p, Some(1e-4));
    assert_eq!(p.get(vr::SOLVER_RTOL), (fmi2OK, 1e-9));
    assert_eq!(unsafe { api::reset::<PlateFmu>(p.c) }, fmi2OK);
    enter(&p, Some(1e-4));
    assert_eq!(p.get(vr::SOLVER_RTOL), (fmi2OK, 1e-9));
}

#[test]
fn model_exchange_refuses_states_beyond_the_bounds() {
    let p = Plate::new(LINEAR, fmi2ModelExchange);
    unsafe {
        assert_eq!(api::setup_experiment::<PlateFmu>(p.c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK);
        assert_eq!(api::enter_initialization_mode::<PlateFmu>(p.c), fmi2OK);
        assert_eq!(api::exit_initialization_mode::<PlateFmu>(p.c), fmi2OK);
        assert_eq!(api::enter_continuous_time_mode::<PlateFmu>(p.c), fmi2OK);
        let mut x = [0.0; 4];
        assert_eq!(api::get_continuous_states::<PlateFmu>(p.c, x.as_mut_ptr(), 4), fmi2OK);
        x[1] = 5.0; // q[2]: 5 m on a 1 m plate
        assert_eq!(api::set_continuous_states::<PlateFmu>(p.c, x.as_ptr(), 4), fmi2Error);
        let e = p.messages(fmi2Error).join("\n");
        assert!(e.contains("x[1] = q[2]") && e.contains("beyond the model's bound"), "{e}");
        assert_eq!(p.state(), S::Error);
        // the refused states were not taken
        let mut y = [1.0; 4];
        assert_eq!(api::get_continuous_states::<PlateFmu>(p.c, y.as_mut_ptr(), 4), fmi2OK);
        assert_eq!(y, [1e-3, 0.0, 0.0, 0.0]);
    }
}

/// solver.atol defaults to 5e-11 × the packed plate.h (1e-12 on the
/// paper's plate): modelDescription.xml's start and GetReal say the same,
/// setting plate.h before initialisation does not move it (a parameter has
/// one start value), and a value set wins.
#[test]
fn the_default_atol_follows_the_packed_thickness_only() {
    use fmi2_layer::model::VarKind;
    for (json, want) in [("{}", 1e-12), (r#"{"plate":{"h":0.005}}"#, 2.5e-13), (r#"{"plate":{"h":0.08}}"#, 4e-12)] {
        let cfg = Config::from_json(json).unwrap();
        let info = rotating_plate::fmu::plate::variables::model_info(&cfg, &rotating_plate::model::modal_labels(&cfg));
        let v = info.variables.iter().find(|v| v.name == "solver.atol").unwrap();
        assert!(matches!(v.kind, VarKind::Real { start: Some(s), .. } if s == want), "{json}: {:?}", v.kind);
        let p = Plate::new(json, fmi2CoSimulation);
        p.init();
        assert_eq!(p.get(vr::SOLVER_ATOL), (fmi2OK, want), "{json}");
        let p = Plate::new(json, fmi2CoSimulation);
        assert_eq!(p.set(vr::PLATE_H, 0.04), fmi2OK);
        p.init();
        assert_eq!(p.get(vr::PLATE_H), (fmi2OK, 0.04));
        assert_eq!(p.get(vr::SOLVER_ATOL), (fmi2OK, want), "{json}: moved with plate.h");
        assert_eq!(p.set(vr::SOLVER_ATOL, 3e-9), fmi2OK);
        assert_eq!(p.get(vr::SOLVER_ATOL), (fmi2OK, 3e-9));
        assert_eq!(p.step(0.0, 1e-3), fmi2OK);
    }
}

/// A bad solver.atol through fmi2SetReal (zero, negative, NaN, inf), before
/// or after initialisation, is an fmi2Error naming the parameter; after
/// fmi2Reset the instance runs with the default of the thickness again.
#[test]
fn a_bad_atol_is_refused() {
    let json = r#"{"plate":{"h":0.005},"modes":{"transverse":[1,1]}}"#;
    for (bad, initialised) in [(0.0, false), (-1e-9, false), (f64::NAN, true), (f64::INFINITY, true)] {
        let p = Plate::new(json, fmi2CoSimulation);
        if initialised {
            p.init();
        }
        assert_eq!(p.set(vr::SOLVER_ATOL, bad), fmi2Error, "{bad}");
        let m = p.messages(fmi2Error).join("\n");
        assert!(m.contains("solver.atol"), "{bad}: {m}");
        assert_eq!(unsafe { api::reset::<PlateFmu>(p.c) }, fmi2OK);
        p.init();
        assert_eq!(p.get(vr::SOLVER_ATOL), (fmi2OK, 2.5e-13));
        assert_eq!(p.step(0.0, 1e-3), fmi2OK);
    }
}

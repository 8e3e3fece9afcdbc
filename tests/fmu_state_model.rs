//! The plate's and the motor's own FMU states (`FmuModel::state_bytes` /
//! `restore_state`, the bytes inside the FMI layer's envelope): a restored
//! state continues bit for bit, and truncated, extended, foreign (another
//! model structure or dimension), non-finite and over-the-limit states are
//! refused, leaving the instance as it was.

use fmi2_layer::model::FmuModel;
use rotating_plate::config::Config;
use rotating_plate::drive::DriveParams;
use rotating_plate::fmu::motor::{DriveFmu, MotorState};
use rotating_plate::fmu::plate::{PlateFmu, PlateState};
use rotating_plate::integrators::{SavedIntegrator, MAX_SAVED_COUNT};

const MODES_2X2: &str = r#"{"modes":{"transverse":[2,2]},"initial":{"q":[1e-3,0,0,2e-4]}}"#;
const MODES_3X3: &str = r#"{"modes":{"transverse":[3,3]}}"#;

fn started<M: FmuModel>(mut m: M, steps: usize) -> M {
    m.setup_experiment(0.0, None, None).unwrap();
    m.enter_initialization().unwrap();
    m.exit_initialization().unwrap();
    for _ in 0..steps {
        m.do_step(1e-3).unwrap_or_else(|e| panic!("{e:?}"));
    }
    m
}

fn plate(json: &str, steps: usize) -> PlateFmu {
    started(PlateFmu::from_config(Config::from_json(json).unwrap()).unwrap(), steps)
}

fn motor(steps: usize) -> DriveFmu {
    started(DriveFmu::from_params(DriveParams::default()).unwrap(), steps)
}

/// `state` is refused by `m` with a message containing `needle`, and `m`
/// is unchanged.
fn refused<M: FmuModel>(m: &mut M, state: &[u8], needle: &str, what: &str) {
    let before = m.state_bytes();
    let e = m.restore_state(state).err().unwrap_or_else(|| panic!("{what} accepted"));
    assert!(e.contains(needle), "{what}: {e}");
    assert_eq!(m.state_bytes(), before, "{what} changed the instance");
}

/// A restored state continues bit for bit (the same state bytes after the
/// same further steps as the uninterrupted run).
fn continues_bit_for_bit<M: FmuModel>(mut a: M, mut b: M) {
    let saved = a.state_bytes();
    b.restore_state(&saved).unwrap();
    assert_eq!(b.state_bytes(), saved);
    for k in 0..20 {
        a.do_step(1e-3).unwrap_or_else(|e| panic!("{e:?}"));
        b.do_step(1e-3).unwrap_or_else(|e| panic!("{e:?}"));
        assert_eq!(a.state_bytes(), b.state_bytes(), "step {k}");
    }
}

/// Every prefix and one byte more are refused.
fn cut_and_extended<M: FmuModel>(m: &mut M, saved: &[u8]) {
    for n in 0..saved.len() {
        refused(m, &saved[..n], "FMU state", &format!("state cut to {n} bytes"));
    }
    let mut long = saved.to_vec();
    long.push(0);
    refused(m, &long, "1 trailing bytes", "one byte more");
}

#[test]
fn plate_state_round_trip_continues_bit_for_bit() {
    continues_bit_for_bit(plate(MODES_2X2, 30), plate(MODES_2X2, 0));
}

#[test]
fn motor_state_round_trip_continues_bit_for_bit() {
    continues_bit_for_bit(motor(30), motor(0));
}

#[test]
fn plate_refuses_truncated_extended_and_foreign_states() {
    let a = plate(MODES_2X2, 10);
    let saved = a.state_bytes();
    let mut b = plate(MODES_2X2, 3);
    cut_and_extended(&mut b, &saved);
    // a 2x2-mode plate's state into a 3x3 instance, and the other way round
    let mut c = plate(MODES_3X3, 3);
    refused(&mut c, &saved, "different model structure", "2x2 state into 3x3");
    refused(&mut b, &c.state_bytes(), "different model structure", "3x3 state into 2x2");
    // a motor's state
    refused(&mut b, &motor(3).state_bytes(), "FMU state", "motor state into plate");
    // and its own state is taken
    b.restore_state(&saved).unwrap();
    assert_eq!(b.state_bytes(), saved);
}

#[test]
fn plate_refuses_spoiled_values() {
    let a = plate(MODES_2X2, 10);
    let saved = a.state_bytes();
    let st: PlateState = postcard::from_bytes(&saved).unwrap();
    assert_eq!(postcard::to_stdvec(&st).unwrap(), saved);
    let mut b = plate(MODES_2X2, 3);
    let enc = |s: &PlateState| postcard::to_stdvec(s).unwrap();
    let mut cases: Vec<(String, PlateState, &str)> = Vec::new();
    for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        cases.push((format!("omega = {x}"), PlateState { omega: x, ..st.clone() }, "invalid values"));
        cases.push((format!("t_start = {x}"), PlateState { t_start: x, ..st.clone() }, "invalid values"));
        cases.push((format!("omega_dot = {x}"), PlateState { omega_dot: x, ..st.clone() }, "invalid values"));
        cases.push((format!("tau_drive = {x}"), PlateState { tau_drive: x, ..st.clone() }, "tau_drive"));
        let n = st.sim.clone().unwrap().integrator.floats_mut().len();
        for k in 0..n {
            let mut s = st.clone();
            *s.sim.as_mut().unwrap().integrator.floats_mut()[k] = x;
            cases.push((format!("integrator float {k} = {x}"), s, "integrator data"));
        }
        let mut s = st.clone();
        s.sim.as_mut().unwrap().t_rigid = x;
        cases.push((format!("t_rigid = {x}"), s, "non-finite time"));
        let mut s = st.clone();
        s.me = Some((0.0, vec![x; 8]));
        cases.push((format!("Model Exchange x = {x}"), s, "non-finite Model Exchange"));
    }
    let n = st.sim.clone().unwrap().integrator.counters_mut().len();
    for k in 0..n {
        let mut s = st.clone();
        *s.sim.as_mut().unwrap().integrator.counters_mut()[k] = MAX_SAVED_COUNT + 1;
        cases.push((format!("counter {k} over the limit"), s, "exceeds the counter limit"));
    }
    let mut s = st.clone();
    s.sim.as_mut().unwrap().integrator.step_mut().y.push(0.0);
    cases.push(("integrator of another dimension".into(), s, "dimension"));
    let mut s = st.clone();
    let step = s.sim.as_ref().unwrap().integrator.step().clone();
    s.sim.as_mut().unwrap().integrator = SavedIntegrator::Magnus4(step);
    cases.push(("integrator of another method".into(), s, "of method Magnus4"));
    cases.push((
        "Model Exchange x of another length".into(),
        PlateState { me: Some((0.0, vec![0.0; 7])), ..st.clone() },
        "7 Model Exchange states, this model has 8",
    ));
    cases.push((
        "Model Exchange without simulation".into(),
        PlateState { sim: None, me: Some((0.0, vec![0.0; 8])), ..st.clone() },
        "without a simulation",
    ));
    cases.push(("max_steps = 0".into(), PlateState { max_steps: 0, ..st.clone() }, "invalid values"));
    for (what, s, needle) in &cases {
        refused(&mut b, &enc(s), needle, what);
    }
}

#[test]
fn motor_refuses_truncated_extended_and_spoiled_states() {
    let a = motor(10);
    let saved = a.state_bytes();
    let mut b = motor(3);
    cut_and_extended(&mut b, &saved);
    refused(&mut b, &plate(MODES_2X2, 3).state_bytes(), "FMU state", "plate state into motor");
    let st: MotorState = postcard::from_bytes(&saved).unwrap();
    let enc = |s: &MotorState| postcard::to_stdvec(s).unwrap();
    let mut cases: Vec<(String, MotorState, &str)> = Vec::new();
    for x in [f64::NAN, f64::INFINITY] {
        cases.push((format!("t_start = {x}"), MotorState { t_start: x, ..st.clone() }, "start time"));
        for k in 0..5 {
            let mut s = st.clone();
            s.inputs[k] = x;
            cases.push((format!("input {k} = {x}"), s, "FMU state input"));
        }
        let n = st.sim.clone().unwrap().integrator.floats_mut().len();
        for k in 0..n {
            let mut s = st.clone();
            *s.sim.as_mut().unwrap().integrator.floats_mut()[k] = x;
            cases.push((format!("integrator float {k} = {x}"), s, "saved drive state"));
        }
        cases.push((
            format!("Model Exchange x = {x}"),
            MotorState { me: Some((0.0, [x; 8])), ..st.clone() },
            "non-finite Model Exchange",
        ));
    }
    let n = st.sim.clone().unwrap().integrator.counters_mut().len();
    for k in 0..n {
        let mut s = st.clone();
        *s.sim.as_mut().unwrap().integrator.counters_mut()[k] = MAX_SAVED_COUNT + 1;
        cases.push((format!("counter {k} over the limit"), s, "exceeds the counter limit"));
    }
    let mut s = st.clone();
    s.sim.as_mut().unwrap().evaluations = MAX_SAVED_COUNT + 1;
    cases.push(("evaluation counter over the limit".into(), s, "exceeds the counter limit"));
    let mut s = st.clone();
    s.sim.as_mut().unwrap().integrator.step_mut().y.pop();
    cases.push(("integrator of another dimension".into(), s, "dimension"));
    cases.push(("max_steps = 0".into(), MotorState { max_steps: 0, ..st.clone() }, "max_steps = 0"));
    for (what, s, needle) in &cases {
        refused(&mut b, &enc(s), needle, what);
    }
}

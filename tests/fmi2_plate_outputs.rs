//! The plate FMU computes the outputs one fmi2GetReal reads in one pass:
//! the groups of all the value references of the call together (the layer's
//! `before_get`), J_eff with τ, and the same values as the reads one by one.

#![allow(non_upper_case_globals)]

mod common;

use common::Plate;
use fmi2_layer::api;
use fmi2_layer::instance::Instance;
use fmi2_layer::types::fmi2Status::*;
use fmi2_layer::types::*;
use rotating_plate::fmu::plate::variables::vr;
use rotating_plate::fmu::plate::PlateFmu;

const STIFFENED: &str = r#"{"level":"stiffened","modes":{"transverse":[2,2]},"initial":{"q":[0.002,0,0,0]}}"#;

fn evaluations(p: &Plate) -> u64 {
    unsafe { (*(p.c as *const Instance<PlateFmu>)).model().output_evaluations() }
}

fn get_all(p: &Plate, vrs: &[u32]) -> Vec<f64> {
    let mut v = vec![f64::NAN; vrs.len()];
    let s = unsafe { api::get_real::<PlateFmu>(p.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
    assert_eq!(s, fmi2OK, "{:?}", p.messages(fmi2Error));
    v
}

/// A plate after one 1 ms step of a spin-up.
fn stepped() -> Plate {
    let p = Plate::new(STIFFENED, fmi2CoSimulation);
    p.init();
    assert_eq!(p.set(vr::OMEGA, 3.0), fmi2OK);
    assert_eq!(p.set(vr::OMEGA_DOT, 40.0), fmi2OK);
    assert_eq!(p.step(0.0, 1e-3), fmi2OK);
    p
}

#[test]
fn one_get_real_computes_the_groups_it_reads_once() {
    let outs = [vr::W_PROBE, vr::TAU_HUB, vr::J_EFF, vr::TAU_STATE, vr::H_AXIS, vr::E_JACOBI];
    let together = stepped();
    let n0 = evaluations(&together);
    let v = get_all(&together, &outs);
    assert_eq!(evaluations(&together) - n0, 1, "one call, one evaluation of its groups");
    // read again: nothing recomputed until the state changes
    assert_eq!(get_all(&together, &outs), v);
    assert_eq!(evaluations(&together) - n0, 1);

    // one value per call: each call computes what the outputs so far lack
    let apart = stepped();
    let n0 = evaluations(&apart);
    let w: Vec<f64> = outs.iter().map(|&r| get_all(&apart, &[r])[0]).collect();
    assert_eq!(evaluations(&apart) - n0, 4, "w_probe; tau_hub; J_eff (with tau); the energies");
    assert_eq!(w, v, "the same values read together or one by one");
    assert!(v.iter().all(|x| x.is_finite() && *x != 0.0), "{v:?}");
}

#[test]
fn j_eff_comes_with_the_torque() {
    let p = stepped();
    let n0 = evaluations(&p);
    let j = get_all(&p, &[vr::J_EFF])[0];
    let tau = get_all(&p, &[vr::TAU_HUB])[0];
    assert_eq!(evaluations(&p) - n0, 1, "tau_hub after J_eff is not computed again");
    let ts = get_all(&p, &[vr::TAU_STATE])[0];
    assert!(
        (tau - j * 40.0 - ts).abs() <= 1e-12 * tau.abs().max(1.0),
        "tau_state = tau - J_eff omega_dot: {tau} {j} {ts}"
    );
}

#[test]
fn a_bad_get_real_computes_nothing() {
    let p = stepped();
    let n0 = evaluations(&p);
    let mut v = [f64::NAN; 2];
    // a value reference the FMU does not have, beside a valid output
    let vrs = [vr::TAU_HUB, 999_999];
    let s = unsafe { api::get_real::<PlateFmu>(p.c, vrs.as_ptr(), 2, v.as_mut_ptr()) };
    assert_eq!(s, fmi2Error);
    assert!(p.messages(fmi2Error).iter().any(|m| m.contains("999999")), "the log names the bad value reference");
    // a null value array
    let s = unsafe { api::get_real::<PlateFmu>(p.c, vrs.as_ptr(), 1, std::ptr::null_mut()) };
    assert_eq!(s, fmi2Error);
    assert_eq!(evaluations(&p) - n0, 0, "a refused call computes no outputs");
    assert!(v.iter().all(|x| x.is_nan()), "nothing written: {v:?}");
}

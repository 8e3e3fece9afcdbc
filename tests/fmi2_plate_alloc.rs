//! A co-simulation step of the plate FMU allocates nothing once running:
//! fmi2SetReal of the hub inputs, fmi2DoStep and fmi2GetReal of the outputs
//! through the FMI layer, counted by a per-thread counting allocator, at
//! the levels whose default integrators keep their work space (stiffened:
//! the cached exponential; nonlinear: DOP853 on the condensed pair form;
//! full: DOP853 on the pair form).

#![allow(non_upper_case_globals)]

mod common;

use common::Plate;
use fmi2_layer::types::fmi2Status::*;
use fmi2_layer::types::*;
use rotating_plate::fmu::plate::variables::vr;

mod counting_alloc;
use counting_alloc::allocations;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

/// The paper's spin-up inputs at t (Ω_s = 2π rad/s over 25 s).
fn spinup(t: f64) -> (f64, f64) {
    let (ws, tr) = (2.0 * std::f64::consts::PI, 25.0);
    let ph = 2.0 * std::f64::consts::PI * t / tr;
    (ws / tr * (t - tr / (2.0 * std::f64::consts::PI) * ph.sin()), ws / tr * (1.0 - ph.cos()))
}

#[test]
fn a_running_co_simulation_step_allocates_nothing() {
    for json in [
        r#"{"initial":{"q":[0.002,0,0,0,0,0,0,0,0]}}"#,
        r#"{"level":"nonlinear","initial":{"q":[0.002,0,0,0,0,0,0,0,0]}}"#,
        r#"{"level":"averaged","initial":{"q":[0.002,0,0,0,0,0,0,0,0]}}"#,
        r#"{"level":"full","modes":{"transverse":[2,1],"inplane":[3,3]}}"#,
    ] {
        let p = Plate::new(json, fmi2CoSimulation);
        p.init();
        let h = 1e-3;
        let outs = [vr::W_PROBE, vr::TAU_HUB, vr::J_EFF, vr::Q, vr::QD];
        let mut t = 0.0;
        let step = |t: &mut f64| {
            let (w, wd) = spinup(*t);
            assert_eq!(p.set(vr::OMEGA, w), fmi2OK);
            assert_eq!(p.set(vr::OMEGA_DOT, wd), fmi2OK);
            assert_eq!(p.step(*t, h), fmi2OK, "{json}: {:?}", p.messages(fmi2Discard));
            for r in outs {
                let (s, v) = p.get(r);
                assert!(s == fmi2OK && v.is_finite(), "{json}: output {r}");
            }
            *t += h;
        };
        // the first steps build the integrator, its caches and the outputs' work space
        for _ in 0..5 {
            step(&mut t);
        }
        let before = allocations();
        for _ in 0..50 {
            step(&mut t);
        }
        let n = allocations() - before;
        assert_eq!(n, 0, "{json}: {n} allocations in 50 running steps");
    }
}

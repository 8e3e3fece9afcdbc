//! Criterion benchmarks: one right-hand-side evaluation per level, and one
//! fmi2DoStep (1 ms) of the paper's scene with its outputs read.
//! `cargo bench --bench plate`.

use criterion::{criterion_group, criterion_main, Criterion};
use fmi2_layer::model::FmuModel;
use fmi2_layer::table::{read_real, write_real};
use rotating_plate::config::Config;
use rotating_plate::fmu::plate::variables::vr;
use rotating_plate::fmu::plate::PlateFmu;
use rotating_plate::integrators::OdeSystem;
use rotating_plate::model::{Plate, PlateSystem};
use std::hint::black_box;

fn rhs(c: &mut Criterion) {
    for (name, json) in [
        ("rhs/stiffened_3x3", r#"{"level":"stiffened"}"#),
        ("rhs/nonlinear_3x3", r#"{"level":"nonlinear"}"#),
        ("rhs/full_3x3_6x6", r#"{"level":"full","modes":{"transverse":[3,3],"inplane":[6,6]}}"#),
        ("rhs/full_6x6_8x8", r#"{"level":"full","modes":{"transverse":[6,6],"inplane":[8,8]}}"#),
    ] {
        let cfg = Config::from_json(json).unwrap();
        let plate = Plate::new(&cfg);
        let mut s = plate.scratch();
        let hub = |t: f64| (3.0 + t, 1.0);
        let mut sys = PlateSystem { plate: &plate, hub: &hub, scratch: &mut s, evaluations: 0, linear_part: false };
        let n = sys.dim();
        let y: Vec<f64> = (0..n).map(|i| 1e-3 / (1.0 + i as f64)).collect();
        let mut dy = vec![0.0; n];
        c.bench_function(name, |b| b.iter(|| sys.rhs(black_box(0.1), black_box(&y), &mut dy)));
    }
}

fn do_step(c: &mut Criterion) {
    let cfg = Config::from_json(r#"{"initial":{"q":[0.002,0,0,0,0,0,0,0,0]}}"#).unwrap();
    let mut fmu = PlateFmu::from_config(cfg).unwrap();
    fmu.setup_experiment(0.0, None, None).unwrap();
    fmu.enter_initialization().unwrap();
    fmu.exit_initialization().unwrap();
    write_real(&mut fmu, vr::OMEGA_DOT, 0.25).unwrap();
    let outputs = [vr::Q, vr::QD, vr::W_PROBE, vr::TAU_HUB, vr::J_EFF, vr::TAU_STATE, vr::E_JACOBI];
    c.bench_function("fmu/doStep_1ms_paper_stiffened", |b| {
        b.iter(|| {
            fmu.do_step(1e-3).unwrap();
            let mut s = 0.0;
            for r in outputs {
                s += read_real(&mut fmu, r).unwrap();
            }
            black_box(s)
        })
    });
}

criterion_group!(benches, rhs, do_step);
criterion_main!(benches);

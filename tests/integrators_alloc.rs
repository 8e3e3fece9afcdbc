//! The integrators must not allocate inside `advance`: a counting global
//! allocator (per thread, so parallel tests do not disturb each other)
//! checks it.

use rotating_plate::model::OutputGroups;

use rotating_plate::integrators::{Dop853, Dopri5, IntegrationError, Integrator, OdeSystem, Tolerances};

mod counting_alloc;
use counting_alloc::allocations;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

/// Two coupled nonlinear oscillators.
struct Duffing;
impl OdeSystem for Duffing {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[1];
        d[1] = -y[0] - 0.3 * y[0] * y[0] * y[0] + 0.1 * (y[2] - y[0]) + 0.2 * t.sin();
        d[2] = y[3];
        d[3] = -4.0 * y[2] + 0.1 * (y[0] - y[2]);
    }
}

fn check_no_alloc(it: &mut dyn Integrator) {
    let mut sys = Duffing;
    it.reset(0.0, &[1.0, 0.0, 0.5, 0.0]);

    // the very first call (includes the initial-step algorithm)
    let before = allocations();
    it.advance(&mut sys, 0.01, 100_000).unwrap();
    assert_eq!(allocations() - before, 0, "first advance allocated");

    // many short calls and one long one
    let before = allocations();
    for k in 2..=100 {
        it.advance(&mut sys, k as f64 * 0.01, 100_000).unwrap();
    }
    it.advance(&mut sys, 20.0, 1_000_000).unwrap();
    assert_eq!(allocations() - before, 0, "advance allocated");

    // observed advance with a non-allocating observer
    let mut sum = 0.0;
    let mut obs = |_t: f64, y: &[f64]| sum += y[0];
    let before = allocations();
    it.advance_observed(&mut sys, 30.0, 1_000_000, 0.0, 0.01, &mut obs).unwrap();
    assert_eq!(allocations() - before, 0, "advance_observed allocated");
    assert!(sum.is_finite());

    // a failing call (rollback path) does not allocate either
    let before = allocations();
    let r = it.advance(&mut sys, 1000.0, 5);
    assert!(matches!(r, Err(IntegrationError::TooManySteps { .. })));
    assert_eq!(allocations() - before, 0, "failing advance allocated");
    assert_eq!(it.t(), 30.0);
    assert!(it.stats().steps_accepted > 100);
}

#[test]
fn counter_works() {
    let before = allocations();
    let v = std::hint::black_box(vec![1.0f64; 10]);
    assert!(allocations() > before);
    drop(v);
}

#[test]
fn dopri5_advance_does_not_allocate() {
    let tol = Tolerances { rtol: 1e-8, atol: 1e-10 };
    let mut it = Dopri5::new(4, tol);
    check_no_alloc(&mut it);
}

#[test]
fn dop853_advance_does_not_allocate() {
    let tol = Tolerances { rtol: 1e-10, atol: 1e-12 };
    let mut it = Dop853::new(4, tol);
    check_no_alloc(&mut it);
    let mut it = Dop853::new(4, tol);
    it.set_dense_output(true);
    check_no_alloc(&mut it);
}

#[test]
fn radau5_advance_does_not_allocate() {
    // LU factors are refactorised in place; the Jacobian comes from the
    // default (non-allocating) finite differences
    let tol = Tolerances { rtol: 1e-8, atol: 1e-10 };
    let mut it = rotating_plate::integrators::Radau5::new(4, tol);
    check_no_alloc(&mut it);
    assert!(it.stats().lu_decompositions > 1 && it.stats().jacobian_evaluations > 1);
}

/// The plate's step loop (every level, every method) and its outputs do not
/// allocate once the simulation is built (issue 4: nothing allocated in the
/// step loop).
#[test]
fn plate_step_loop_does_not_allocate() {
    use rotating_plate::config::Config;
    use rotating_plate::hub::Profile;
    use rotating_plate::model::Plate;
    use rotating_plate::simulation::Simulation;
    let cases = [
        r#"{"level":"linear","solver":{"method":"dopri5"}}"#,
        r#"{"level":"stiffened","solver":{"method":"dop853"}}"#,
        r#"{"level":"stiffened","solver":{"method":"magnus"}}"#,
        r#"{"level":"stiffened","solver":{"method":"cexp"}}"#,
        r#"{"level":"linear","solver":{"method":"cexp"}}"#,
        r#"{"level":"nonlinear","modes":{"transverse":[2,2]},"solver":{"method":"dop853"}}"#,
        r#"{"level":"full","modes":{"transverse":[1,1],"inplane":[2,2]},"solver":{"method":"dop853"}}"#,
        r#"{"level":"full","modes":{"transverse":[1,1],"inplane":[2,2]},"solver":{"method":"radau5"}}"#,
        r#"{"level":"full","modes":{"transverse":[1,1],"inplane":[2,2]},"solver":{"method":"exprk"}}"#,
        r#"{"boundary":"cfff","level":"nonlinear","modes":{"transverse":[2,1]},"solver":{"method":"radau5"}}"#,
    ];
    for json in cases {
        let cfg = Config::from_json(json).unwrap();
        let plate = Plate::new(&cfg);
        let nd = plate.nd;
        let mut sim = Simulation::new(plate);
        let mut q0 = vec![0.0; nd];
        q0[0] = 0.1 * cfg.plate.h;
        sim.reset(0.0, &q0, &vec![0.0; nd]);
        let hub = Profile::Spinup { omega_s: 50.0, t_ramp: 0.05 };
        let f = move |t: f64| hub.eval(t);
        sim.advance(&f, 1e-3, 1_000_000).unwrap();
        let _ = sim.outputs(1.0, 2.0, OutputGroups::ALL);
        let before = allocations();
        for k in 2..=6 {
            sim.advance(&f, k as f64 * 1e-3, 1_000_000).unwrap();
            let o = sim.outputs(f(k as f64 * 1e-3).0, f(k as f64 * 1e-3).1, OutputGroups::ALL);
            assert!(o.tau_hub.is_finite());
        }
        let n = allocations() - before;
        assert_eq!(n, 0, "{json}: {n} allocations in 5 communication steps");
    }
}

/// The drive's step loop (both methods, held and driven inputs) and its
/// outputs do not allocate once the drive is built.
#[test]
fn drive_step_loop_does_not_allocate() {
    use rotating_plate::drive::{DriveMethod, DriveParams, DriveSimulation, Inputs, Setpoint};
    for method in [DriveMethod::Dop853, DriveMethod::Radau5] {
        let p = DriveParams {
            method,
            setpoint: Setpoint::Spinup { omega_s: 2.0 * std::f64::consts::PI, t_ramp: 25.0 },
            ..DriveParams::default()
        };
        let mut s = DriveSimulation::new(p).unwrap();
        s.set_inputs(Inputs { j_load: 26.2, ..Inputs::default() }).unwrap();
        let driven = |t: f64| Inputs { j_load: 26.2, tau_load_state: 5.0 * t.sin(), ..Inputs::default() };
        let before = allocations();
        s.advance(1e-3, 1_000_000).unwrap();
        let mut sum = 0.0;
        for k in 2..=2000 {
            let t = k as f64 * 1e-3;
            if k % 2 == 0 {
                s.advance(t, 1_000_000).unwrap();
            } else {
                s.advance_driven(&driven, t, 1_000_000).unwrap();
            }
            s.set_inputs(Inputs { j_load: 26.2, tau_load_state: 1.0, ..Inputs::default() }).unwrap();
            let o = s.outputs();
            sum += o.omega + o.voltage + o.e_electrical;
        }
        let r = s.advance(1000.0, 3);
        assert!(matches!(r, Err(IntegrationError::TooManySteps { .. })));
        let n = allocations() - before;
        assert!(sum.is_finite() && s.t() == 2.0);
        assert_eq!(n, 0, "{method:?}: {n} allocations in 2000 communication steps");
    }
}

/// The torque-driven hub's step loop (docs/model.md §5.10: the ω̇ solve at
/// every right-hand side, every level, explicit and implicit methods) and its
/// outputs do not allocate once the simulation is built.
#[test]
fn torque_driven_step_loop_does_not_allocate() {
    use rotating_plate::config::Config;
    use rotating_plate::model::Plate;
    use rotating_plate::simulation::Simulation;
    let hub = r#""hub":{"drive":"torque","J_rotor":100},"initial":{"omega":1}"#;
    let cases = [
        format!(r#"{{"level":"rigid",{hub}}}"#),
        format!(r#"{{"level":"linear",{hub}}}"#),
        format!(r#"{{"level":"stiffened",{hub}}}"#),
        format!(r#"{{"level":"nonlinear","modes":{{"transverse":[2,2]}},{hub}}}"#),
        format!(r#"{{"level":"full","modes":{{"transverse":[1,1],"inplane":[2,2]}},{hub}}}"#),
        format!(r#"{{"level":"stiffened","solver":{{"method":"radau5"}},{hub}}}"#),
    ];
    for json in &cases {
        let cfg = Config::from_json(json).unwrap();
        let mut sim = Simulation::new(Plate::new(&cfg));
        let tau = |t: f64| 500.0 * (10.0 * t).sin();
        sim.advance_torque(&tau, 1e-3, 1_000_000).unwrap();
        let _ = sim.outputs_torque(1.0, OutputGroups::ALL);
        let before = allocations();
        for k in 2..=6 {
            let t = k as f64 * 1e-3;
            sim.advance_torque(&tau, t, 1_000_000).unwrap();
            let (o, r) = sim.outputs_torque(tau(t), OutputGroups::ALL).unwrap();
            assert!(o.tau_hub.is_finite() && r.omega_dot.is_finite());
        }
        let n = allocations() - before;
        assert_eq!(n, 0, "{json}: {n} allocations in 5 communication steps");
    }
}

/// Two oscillators in the second-order form M q̈ + K q = F, the stiff one
/// driven by the slow one (for `ExpRk`).
struct StiffPair {
    m: nalgebra::DMatrix<f64>,
    k: nalgebra::DMatrix<f64>,
}
impl OdeSystem for StiffPair {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
        let mut f = [0.0; 2];
        self.second_order_force(t, y, &mut f);
        d[0] = y[2];
        d[1] = y[3];
        d[2] = f[0] - y[0];
        d[3] = (f[1] - 2e6 * y[1]) / 2.0;
    }
    fn second_order(&self) -> Option<(&nalgebra::DMatrix<f64>, &nalgebra::DMatrix<f64>)> {
        Some((&self.m, &self.k))
    }
    fn second_order_force(&mut self, t: f64, y: &[f64], f: &mut [f64]) {
        f[0] = t.cos() - 0.5 * y[0].powi(3) - 0.1 * y[1];
        f[1] = -5e5 * y[0] * y[0];
    }
}

/// The exponential RK allocates its modes in the first call only.
#[test]
fn exprk_advance_does_not_allocate_after_the_first_call() {
    use rotating_plate::integrators::ExpRk;
    let mut sys = StiffPair {
        m: nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2.0]),
        k: nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2e6]),
    };
    let mut it = ExpRk::new(4, Tolerances { rtol: 1e-7, atol: 1e-12 });
    it.reset(0.0, &[1.0, -0.25, 0.0, 0.0]);
    it.advance(&mut sys, 0.01, 100_000).unwrap();
    let before = allocations();
    for k in 2..=100 {
        it.advance(&mut sys, k as f64 * 0.01, 100_000).unwrap();
    }
    it.advance(&mut sys, 5.0, 1_000_000).unwrap();
    let mut sum = 0.0;
    let mut obs = |_t: f64, y: &[f64]| sum += y[0];
    it.advance_observed(&mut sys, 8.0, 1_000_000, 0.0, 0.01, &mut obs).unwrap();
    let r = it.advance(&mut sys, 1000.0, 5);
    assert!(matches!(r, Err(IntegrationError::TooManySteps { .. })));
    assert_eq!(allocations() - before, 0, "exprk allocated after its first call");
    assert!(sum.is_finite() && it.stats().steps_accepted > 10);
}

//! The hub drive (docs/model.md §8): closed forms of the open-loop motor,
//! the energy balance, the controller (anti-windup, tracking band,
//! bandwidth), the two couplings, save/restore and parameter checks.
//! `cargo test --release --test drive -- --nocapture` prints the measured
//! figures that docs/model.md §8.8 quotes.

use rotating_plate::drive::system::{DriveSystem, InputSource, DIM, I, OMEGA, X_I};
use rotating_plate::drive::SavedDrive;
use rotating_plate::drive::{
    Coupling, DriveMethod, DriveOutputs, DriveParams, DriveSimulation, Initial, Inputs, MotorParams, PiParams, Setpoint,
};
use rotating_plate::integrators::{fd_jacobian, IntegrationError, OdeSystem, SavedIntegrator, MAX_SAVED_COUNT};
use std::f64::consts::PI;

/// The plate's J₀ (kg·m², docs/model.md §7): m a²/3 of the 78.5 kg plate.
const J_PLATE: f64 = 26.2;

fn paper_spinup() -> Setpoint {
    Setpoint::Spinup { omega_s: 2.0 * PI, t_ramp: 25.0 }
}

/// Open loop (k_p = k_i = 0: u = u_ff), no Coulomb friction, naive coupling.
fn open_loop(rtol: f64, atol: f64) -> DriveParams {
    DriveParams {
        motor: MotorParams { tau_c: 0.0, ..MotorParams::default() },
        controller: PiParams { k_p: 0.0, k_i: 0.0, ..PiParams::default() },
        coupling: Coupling::Naive,
        rtol,
        atol,
        ..DriveParams::default()
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn steady_state_at_constant_voltage() {
    let p = open_loop(1e-12, 1e-12);
    let m = p.motor;
    // τ_m = R J/(k_t k_e + R b) = 1.1 s: 60 s are 54 time constants
    for (u, tau_load) in [(24.0, 0.0), (40.0, 0.0), (30.0, 12.0), (-20.0, -5.0)] {
        let mut s = DriveSimulation::new(p).unwrap();
        s.set_inputs(Inputs { u_ff: u, tau_load, ..Inputs::default() }).unwrap();
        s.advance(60.0, 1_000_000).unwrap();
        let o = s.outputs();
        let w_inf = (m.k_t * u - m.r * tau_load) / (m.k_t * m.k_e + m.r * m.b);
        let i_inf = (m.b * w_inf + tau_load) / m.k_t;
        let (ew, ei) = (rel(o.omega, w_inf), rel(o.current, i_inf));
        println!("steady state u = {u} V, τ_load = {tau_load} N·m: ω = {:.12} rad/s (rel. {ew:.1e}), i = {:.12} A (rel. {ei:.1e})", o.omega, o.current);
        assert!(ew < 1e-9 && ei < 1e-9, "u = {u}: ω rel {ew:e}, i rel {ei:e}");
        assert_eq!(o.voltage, u);
        assert!(o.omega_dot.abs() < 1e-9);
    }
}

/// The step response of the linear 2×2 system [i, ω] against its closed form
/// from the eigenvalues; the eigenvalues are −R/L and −(k_t k_e + R b)/(R J)
/// to within 1 %.
#[test]
fn step_response_matches_the_two_time_constants() {
    let p = open_loop(1e-13, 1e-13);
    let m = p.motor;
    let u = 24.0;
    let (r, l, kt, ke, j, b) = (m.r, m.l, m.k_t, m.k_e, m.j_m, m.b);
    // A = [[−R/L, −k_e/L], [k_t/J, −b/J]], B = [1/L, 0]
    let tr = -r / l - b / j;
    let det = (r * b + kt * ke) / (l * j);
    let disc = tr * tr - 4.0 * det;
    assert!(disc > 0.0, "overdamped for the defaults");
    let l_fast = 0.5 * (tr - disc.sqrt());
    let l_slow = 2.0 * det / (tr - disc.sqrt()); // λ₁λ₂ = det, without cancellation
    let tau_e = l / r;
    let tau_m = r * j / (kt * ke + r * b);
    println!("eigenvalues {l_fast:.6} and {l_slow:.6} 1/s; −1/τ_e = {:.6}, −1/τ_m = {:.6}", -1.0 / tau_e, -1.0 / tau_m);
    assert!((l_fast * tau_e + 1.0).abs() < 0.01 && (l_slow * tau_m + 1.0).abs() < 0.01);
    // x(t) = x_inf + c₁ v₁ e^{λ₁t} + c₂ v₂ e^{λ₂t}, v = [−k_e/L, R/L + λ]
    let w_inf = kt * u / (kt * ke + r * b);
    let i_inf = b * w_inf / kt;
    let v = |lam: f64| [-ke / l, r / l + lam];
    let (v1, v2) = (v(l_fast), v(l_slow));
    let (d0, d1) = (-i_inf, -w_inf); // x0 − x_inf from rest
    let dt = v1[0] * v2[1] - v2[0] * v1[1];
    let c1 = (d0 * v2[1] - v2[0] * d1) / dt;
    let c2 = (v1[0] * d1 - d0 * v1[1]) / dt;
    let exact = |t: f64| {
        let (e1, e2) = ((l_fast * t).exp(), (l_slow * t).exp());
        (i_inf + c1 * v1[0] * e1 + c2 * v2[0] * e2, w_inf + c1 * v1[1] * e1 + c2 * v2[1] * e2)
    };
    let mut s = DriveSimulation::new(p).unwrap();
    s.set_inputs(Inputs { u_ff: u, ..Inputs::default() }).unwrap();
    let (mut ei, mut ew, mut i_peak) = (0.0f64, 0.0f64, 0.0f64);
    let mut t = 0.0;
    while t < 8.0 {
        t += if t < 0.02 { 2e-4 } else { 0.01 };
        s.advance(t, 1_000_000).unwrap();
        let (ie, we) = exact(t);
        ei = ei.max((s.state()[I] - ie).abs());
        ew = ew.max((s.state()[OMEGA] - we).abs());
        i_peak = i_peak.max(ie.abs());
    }
    let (ei, ew) = (ei / i_peak, ew / w_inf);
    println!("step response: max error i {ei:.2e} (of the peak {i_peak:.3} A), ω {ew:.2e} (of ω_inf)");
    assert!(ei < 1e-8 && ew < 1e-8, "i {ei:e}, ω {ew:e}");
}

/// Runs `p` over [0, t_end] with inputs `f(t)` and returns the first and the
/// last outputs.
fn run_driven(p: DriveParams, f: &dyn Fn(f64) -> Inputs, t_end: f64, dt: f64) -> (DriveOutputs, DriveOutputs) {
    let mut s = DriveSimulation::new(p).unwrap();
    s.set_inputs(f(0.0)).unwrap();
    let first = s.outputs();
    let n = (t_end / dt).round() as usize;
    for k in 1..=n {
        s.advance_driven(f, k as f64 * dt, 1_000_000).unwrap();
    }
    (first, s.outputs())
}

/// ∫ u i dt = Δ(½ J_m ω²) + Δ(½ L i²) + ∫ R i² dt + ∫ τ_f ω dt + ∫ τ_shaft ω dt.
fn balance(a: &DriveOutputs, b: &DriveOutputs) -> (f64, f64) {
    let e_in = b.e_electrical - a.e_electrical;
    let out = (b.e_kinetic - a.e_kinetic)
        + (b.e_magnetic - a.e_magnetic)
        + (b.e_copper - a.e_copper)
        + (b.e_friction - a.e_friction)
        + (b.e_load - a.e_load);
    (e_in, (e_in - out).abs() / e_in.abs())
}

#[test]
fn power_balance_over_a_spin_up() {
    let base = DriveParams { setpoint: paper_spinup(), rtol: 1e-12, atol: 1e-12, ..DriveParams::default() };
    // naive coupling, prescribed load torque (N·m)
    let naive = DriveParams { coupling: Coupling::Naive, ..base };
    let f = |t: f64| Inputs { tau_load: 13.0 + 5.0 * (0.8 * t).sin(), ..Inputs::default() };
    let (a, b) = run_driven(naive, &f, 30.0, 0.01);
    let (e_in, r) = balance(&a, &b);
    println!(
        "energy balance, naive: ∫ui = {e_in:.6} J, ΔT = {:.3}, ΔW_mag = {:.3e}, copper {:.3}, friction {:.3}, load {:.3}; residual {r:.2e}",
        b.e_kinetic, b.e_magnetic, b.e_copper, b.e_friction, b.e_load
    );
    assert!(r < 1e-8, "naive residual {r:e}");
    // every term matters at far more than the bound
    for (name, x) in [("kinetic", b.e_kinetic), ("copper", b.e_copper), ("friction", b.e_friction), ("load", b.e_load)]
    {
        assert!(x > 1e-3 * e_in, "{name} term {x} J too small to be checked");
    }
    assert!(b.e_magnetic > 1e-7 * e_in, "magnetic term {} J", b.e_magnetic);
    // the residual is the integration error (quadratic energies are not
    // conserved by a Runge–Kutta step), not an identity of the bookkeeping
    let (_, r_loose) = {
        let (a, b) =
            run_driven(DriveParams { rtol: 1e-4, atol: 1e-4, method: DriveMethod::Radau5, ..naive }, &f, 30.0, 0.5);
        balance(&a, &b)
    };
    println!("naive residual with radau5 at rtol = atol = 1e-4, 0.5 s calls: {r_loose:.2e}");
    assert!(r_loose > 100.0 * r.max(1e-16));
    // loop-free coupling, a load with inertia and a state torque
    let lf = DriveParams { coupling: Coupling::LoopFree, ..base };
    let g = |t: f64| Inputs { j_load: J_PLATE, tau_load_state: J_PLATE * 0.2 * (1.3 * t).sin(), ..Inputs::default() };
    let (a, b) = run_driven(lf, &g, 30.0, 0.01);
    let (e_in, r) = balance(&a, &b);
    println!("energy balance, loop-free: ∫ui = {e_in:.6} J, load {:.3} J; residual {r:.2e}", b.e_load);
    assert!(r < 1e-8, "loop-free residual {r:e}");
    // the work on the load holds the load's kinetic energy ½ J_load ω² plus ∫ τ_state ω
    assert!(b.e_load > 0.5 * J_PLATE * b.omega * b.omega * 0.5);
}

/// Overshoot (ω_max − ω_sp)/ω_sp of a setpoint step from rest with the
/// plate as a rigid load, and the last time the voltage was at its limit.
fn step_overshoot(pi: PiParams, w: f64) -> (f64, f64) {
    let p = DriveParams { controller: pi, setpoint: Setpoint::Constant { omega: w }, ..DriveParams::default() };
    let mut s = DriveSimulation::new(p).unwrap();
    s.set_inputs(Inputs { j_load: J_PLATE, ..Inputs::default() }).unwrap();
    let (mut w_max, mut t_sat) = (0.0f64, 0.0);
    for k in 1..=8000 {
        s.advance(k as f64 * 1e-3, 1_000_000).unwrap();
        let o = s.outputs();
        w_max = w_max.max(o.omega);
        if o.voltage.abs() == pi.v_max {
            t_sat = o.t;
        }
    }
    ((w_max - w) / w, t_sat)
}

#[test]
fn anti_windup_limits_the_overshoot_of_a_saturating_step() {
    let on = PiParams::default();
    let off = PiParams { anti_windup: false, ..on };
    let huge = PiParams { t_t: 1e12, ..on };
    for w in [1.0, 2.0, 4.0] {
        let (o_on, sat_on) = step_overshoot(on, w);
        let (o_off, sat_off) = step_overshoot(off, w);
        let (o_huge, _) = step_overshoot(huge, w);
        println!(
            "step to {w} rad/s: overshoot {:.3} % with anti-windup (saturated until {sat_on:.3} s), {:.1} % without (until {sat_off:.3} s), {:.1} % at T_t = 1e12 s",
            100.0 * o_on,
            100.0 * o_off,
            100.0 * o_huge
        );
        assert!(sat_on > 0.02, "the step must saturate the voltage");
        assert!(o_on < 0.005, "overshoot {o_on} with anti-windup");
        assert!(o_off > 0.3, "overshoot {o_off} without anti-windup");
        assert!((o_huge - o_off).abs() < 1e-3, "T_t → ∞ is the switch off");
    }
}

/// At any state, loop-free ω̇ solves (J_m + J_load) ω̇ = τ_m − τ_f − τ_state,
/// which is the naive rotor with τ_load = J_load ω̇ + τ_state.
#[test]
fn loop_free_equals_naive_with_the_split_torque() {
    let lf = DriveParams { coupling: Coupling::LoopFree, ..DriveParams::default() };
    let nv = DriveParams { coupling: Coupling::Naive, ..lf };
    let mut a = DriveSimulation::new(lf).unwrap();
    let mut b = DriveSimulation::new(nv).unwrap();
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        let init = Initial { i: 20.0 * rnd(), omega: 8.0 * rnd(), x_i: 0.05 * rnd(), theta: 0.0 };
        let t = 30.0 * rnd().abs();
        a.reset(t, init).unwrap();
        b.reset(t, init).unwrap();
        let j_load = J_PLATE * (1.0 + rnd()) * 0.5;
        let tau_state = J_PLATE * 2.0 * rnd();
        a.set_inputs(Inputs { j_load, tau_load_state: tau_state, omega_ref: rnd(), ..Inputs::default() }).unwrap();
        let oa = a.outputs();
        assert_eq!(oa.tau_shaft, j_load * oa.omega_dot + tau_state);
        b.set_inputs(Inputs { tau_load: oa.tau_shaft, omega_ref: a.inputs().omega_ref, ..Inputs::default() }).unwrap();
        let ob = b.outputs();
        let scale = oa.omega_dot.abs().max(oa.tau_motor.abs() / (lf.motor.j_m + j_load));
        worst = worst.max((oa.omega_dot - ob.omega_dot).abs() / scale);
        assert_eq!(oa.voltage, ob.voltage);
    }
    println!("loop-free against naive with τ_load = J_load ω̇ + τ_state: max rel. difference {worst:.1e}");
    assert!(worst < 1e-10, "{worst:e}");
}

#[test]
fn spin_up_tracking_band_with_the_rigid_plate() {
    let p = DriveParams { setpoint: paper_spinup(), ..DriveParams::default() };
    let (m, c) = (p.motor, p.controller);
    for j_load in [J_PLATE, 0.0] {
        let mut s = DriveSimulation::new(p).unwrap();
        s.set_inputs(Inputs { j_load, ..Inputs::default() }).unwrap();
        let (mut e_all, mut e_after, mut u_max, mut i_max) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut e_mid = f64::NAN;
        for k in 1..=30_000 {
            let t = k as f64 * 1e-3;
            s.advance(t, 1_000_000).unwrap();
            let o = s.outputs();
            e_all = e_all.max(o.speed_error.abs());
            if t >= 25.0 {
                e_after = e_after.max(o.speed_error.abs());
            }
            if k == 12_500 {
                e_mid = o.speed_error;
            }
            u_max = u_max.max(o.voltage.abs());
            i_max = i_max.max(o.current.abs());
        }
        // ramp-following error of the type-1 loop at the peak acceleration
        // ω̇_ref(t*/2) = 2Ω_s/t*, where ω̈_ref = 0
        let e_ramp = (m.k_e + m.r * m.b / m.k_t) * (2.0 * 2.0 * PI / 25.0) / c.k_i;
        println!(
            "spin-up, J_load = {j_load}: max |ω − ω_ref| {e_all:.3e} rad/s, after t* {e_after:.2e}; e(t*/2) = {e_mid:.4e} (ramp formula {e_ramp:.4e}); max |u| {u_max:.2} V, max |i| {i_max:.2} A"
        );
        assert!(e_all <= 5e-3, "band {e_all}");
        assert!(e_after <= 1e-4, "after t*: {e_after}");
        assert!(rel(e_mid, e_ramp) < 0.01, "{e_mid} vs {e_ramp}");
        assert!(u_max <= 0.85 * c.v_max, "the spin-up must not reach the voltage limit: {u_max}");
    }
}

/// Linearised closed loop [i, ω, x_i] at ω = π rad/s with the plate as a
/// rigid load: a dominant pair of about 10 rad/s, damping near 1, and the
/// electrical pole near −R/L.
#[test]
fn speed_loop_bandwidth() {
    let p = DriveParams { setpoint: Setpoint::Constant { omega: PI }, ..DriveParams::default() };
    let inputs = Inputs { j_load: J_PLATE, ..Inputs::default() };
    let mut y = [0.0; DIM];
    y[OMEGA] = PI;
    let m = p.motor;
    y[I] = m.friction(PI) / m.k_t;
    y[X_I] = (m.r * y[I] + m.k_e * PI) / p.controller.k_i; // u = R i + k_e ω
    let mut sys = DriveSystem { params: &p, inputs: InputSource::Held(inputs), evaluations: 0 };
    let mut f0 = [0.0; DIM];
    sys.rhs(0.0, &y, &mut f0);
    assert!(f0[I].abs() < 1e-9 && f0[OMEGA].abs() < 1e-12 && f0[X_I].abs() < 1e-12, "not an equilibrium: {f0:?}");
    let mut jac = nalgebra::DMatrix::zeros(DIM, DIM);
    let mut work = [0.0; 2 * DIM];
    fd_jacobian(&mut sys, 0.0, &y, &f0, &mut jac, &mut work);
    let a = jac.view((0, 0), (3, 3)).into_owned();
    let ev = a.complex_eigenvalues();
    let mut ev: Vec<_> = ev.iter().copied().collect();
    ev.sort_by(|x, y| x.norm().partial_cmp(&y.norm()).unwrap());
    let (w_n, zeta) = (ev[0].norm(), -ev[0].re / ev[0].norm());
    println!("closed-loop poles {ev:?}: dominant |λ| = {w_n:.3} rad/s, damping {zeta:.3}; R/L = {}", m.r / m.l);
    assert!((ev[0].norm() - ev[1].norm()).abs() < 1e-6 * w_n, "dominant pair");
    assert!((8.0..12.0).contains(&w_n) && zeta > 0.9, "ω_n {w_n}, ζ {zeta}");
    assert!(ev.iter().all(|l| l.re < 0.0));
    assert!(rel(-ev[2].re, m.r / m.l) < 0.1 && ev[2].im.abs() < 1e-6);
}

#[test]
fn radau5_agrees_with_dop853() {
    let base = DriveParams { setpoint: paper_spinup(), rtol: 1e-10, atol: 1e-10, ..DriveParams::default() };
    let mut out = Vec::new();
    for method in [DriveMethod::Dop853, DriveMethod::Radau5] {
        let mut s = DriveSimulation::new(DriveParams { method, ..base }).unwrap();
        s.set_inputs(Inputs { j_load: J_PLATE, ..Inputs::default() }).unwrap();
        for k in 1..=300 {
            s.advance(k as f64 * 0.1, 1_000_000).unwrap();
        }
        out.push(s.state().to_vec());
    }
    for k in 0..DIM {
        let d = (out[0][k] - out[1][k]).abs() / out[0][k].abs().max(1.0);
        assert!(d < 1e-7, "component {k}: {} vs {}", out[0][k], out[1][k]);
    }
}

#[test]
fn setpoint_profile_adds_to_the_input() {
    let p = DriveParams { setpoint: Setpoint::Constant { omega: 1.0 }, ..DriveParams::default() };
    let mut s = DriveSimulation::new(p).unwrap();
    s.set_inputs(Inputs { omega_ref: 0.5, j_load: J_PLATE, ..Inputs::default() }).unwrap();
    s.advance(10.0, 1_000_000).unwrap();
    let o = s.outputs();
    assert_eq!(o.omega_ref, 1.5);
    assert!((o.omega - 1.5).abs() < 1e-6, "ω = {}", o.omega);
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn save_restore_is_bit_identical_and_refuses_bad_data() {
    for method in [DriveMethod::Dop853, DriveMethod::Radau5] {
        let p = DriveParams { setpoint: paper_spinup(), method, ..DriveParams::default() };
        let inputs = Inputs { j_load: J_PLATE, tau_load_state: 1.5, omega_ref: 0.01, ..Inputs::default() };
        let mut a = DriveSimulation::new(p).unwrap();
        a.set_inputs(inputs).unwrap();
        for k in 1..=3100 {
            a.advance(k as f64 * 1e-3, 1_000_000).unwrap();
        }
        let saved = a.save();
        let run_on = |s: &mut DriveSimulation| {
            for k in 3101..=6000 {
                s.advance(k as f64 * 1e-3, 1_000_000).unwrap();
            }
        };
        run_on(&mut a);
        let end_a = (bits(a.state()), a.stats(), a.evaluations, a.outputs());
        // into a fresh drive with other inputs
        let mut b = DriveSimulation::new(p).unwrap();
        b.set_inputs(Inputs { omega_ref: 3.0, ..Inputs::default() }).unwrap();
        b.restore(&saved).unwrap();
        assert_eq!(b.inputs(), inputs);
        run_on(&mut b);
        assert_eq!((bits(b.state()), b.stats(), b.evaluations, b.outputs()), end_a, "{method:?}");
        // into the same drive
        a.restore(&saved).unwrap();
        run_on(&mut a);
        assert_eq!(bits(a.state()), end_a.0);

        // bad data: refused, the drive untouched
        let before = a.save();
        let mut bad: Vec<(String, SavedDrive)> = Vec::new();
        let mut v = saved.clone();
        v.integrator.step_mut().y.pop();
        bad.push(("one state fewer".into(), v));
        let mut v = saved.clone();
        v.integrator.step_mut().y.push(0.0);
        bad.push(("one state more".into(), v));
        let mut v = saved.clone();
        v.integrator = SavedIntegrator::Magnus4(saved.integrator.step().clone());
        bad.push(("another method".into(), v));
        for k in 0..5 {
            for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut v = saved.clone();
                v.inputs[k] = x;
                bad.push((format!("input {k} = {x}"), v));
            }
        }
        for k in 0..saved.clone().integrator.floats_mut().len() {
            for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut v = saved.clone();
                *v.integrator.floats_mut()[k] = x;
                bad.push((format!("integrator float {k} = {x}"), v));
            }
        }
        for k in 0..saved.clone().integrator.counters_mut().len() {
            let mut v = saved.clone();
            *v.integrator.counters_mut()[k] = MAX_SAVED_COUNT + 1;
            bad.push((format!("integrator counter {k} over the limit"), v));
        }
        let mut v = saved.clone();
        v.inputs[3] = -1.0; // J_load
        bad.push(("negative J_load".into(), v));
        let mut v = saved.clone();
        v.evaluations = MAX_SAVED_COUNT + 1;
        bad.push(("evaluation counter over the limit".into(), v));
        for (what, v) in &bad {
            let r = a.restore(v);
            assert!(r.is_err(), "{method:?}: {what} accepted");
            assert_eq!(a.save(), before, "{method:?}: {what} changed the drive");
        }
        println!("{method:?}: {} corrupted states refused, drive unchanged", bad.len());
    }
}

#[test]
fn failed_advance_changes_nothing() {
    let p = DriveParams { setpoint: paper_spinup(), ..DriveParams::default() };
    let mut s = DriveSimulation::new(p).unwrap();
    s.advance(1.0, 1_000_000).unwrap();
    // the saved state without its work counter, which counts the
    // evaluations of failed calls too
    let saved = |s: &DriveSimulation| SavedDrive { evaluations: 0, ..s.save() };
    let before = saved(&s);
    let evals = s.evaluations;
    assert!(matches!(s.advance(f64::NAN, 100), Err(IntegrationError::BadArgument(_))));
    assert!(matches!(s.advance(0.5, 100), Err(IntegrationError::BadArgument(_))));
    assert!(matches!(s.advance(100.0, 3), Err(IntegrationError::TooManySteps { .. })));
    let bad_at_end = |_t: f64| Inputs { j_load: -1.0, ..Inputs::default() };
    assert!(
        matches!(s.advance_driven(&bad_at_end, 2.0, 1000), Err(IntegrationError::BadArgument(m)) if m.contains("J_load"))
    );
    let bad_midway = |t: f64| Inputs { tau_load_state: if t < 1.5 { f64::NAN } else { 0.0 }, ..Inputs::default() };
    assert!(matches!(s.advance_driven(&bad_midway, 2.0, 1000), Err(IntegrationError::NonFinite { .. })));
    assert_eq!(saved(&s), before);
    assert!(s.evaluations > evals);
}

#[test]
fn bad_parameters_and_inputs_are_named() {
    type Edit = fn(&mut DriveParams);
    let cases: Vec<(&str, Edit, f64)> = vec![
        ("R", |p| p.motor.r = 0.0, 0.0),
        ("L", |p| p.motor.l = -1e-3, -1e-3),
        ("k_t", |p| p.motor.k_t = f64::NAN, f64::NAN),
        ("k_e", |p| p.motor.k_e = 0.0, 0.0),
        ("J_m", |p| p.motor.j_m = f64::INFINITY, f64::INFINITY),
        ("b", |p| p.motor.b = -0.1, -0.1),
        ("tau_c", |p| p.motor.tau_c = -3.0, -3.0),
        ("omega_s", |p| p.motor.omega_s = 0.0, 0.0),
        ("k_p", |p| p.controller.k_p = -1.0, -1.0),
        ("k_i", |p| p.controller.k_i = f64::NAN, f64::NAN),
        ("V_max", |p| p.controller.v_max = 0.0, 0.0),
        ("T_t", |p| p.controller.t_t = 0.0, 0.0),
        ("setpoint.t_ramp", |p| p.setpoint = Setpoint::Spinup { omega_s: 1.0, t_ramp: -2.0 }, -2.0),
        ("setpoint.omega", |p| p.setpoint = Setpoint::Constant { omega: f64::NEG_INFINITY }, f64::NEG_INFINITY),
        ("initial.omega", |p| p.initial.omega = f64::NAN, f64::NAN),
        ("rtol", |p| p.rtol = 1.0, 1.0),
        ("atol", |p| p.atol = 0.0, 0.0),
    ];
    for (name, edit, value) in cases {
        let mut p = DriveParams::default();
        edit(&mut p);
        let e = match DriveSimulation::new(p) {
            Ok(_) => panic!("{name} = {value} accepted"),
            Err(e) => e,
        };
        assert_eq!(e.name, name);
        assert!(e.value.to_bits() == value.to_bits(), "{name}: value {}", e.value);
        let msg = e.to_string();
        assert!(msg.contains(&format!("`{name}`")) && msg.contains(&format!("{value}")), "{msg}");
        assert!(msg.contains("must be"), "{msg}");
    }
    // inputs: refused, the held ones kept
    let mut s = DriveSimulation::new(DriveParams::default()).unwrap();
    let good = Inputs { omega_ref: 1.0, j_load: 3.0, ..Inputs::default() };
    s.set_inputs(good).unwrap();
    for (name, bad) in [
        ("J_load", Inputs { j_load: -0.5, ..good }),
        ("omega_ref", Inputs { omega_ref: f64::NAN, ..good }),
        ("tau_load", Inputs { tau_load: f64::INFINITY, ..good }),
        ("tau_load_state", Inputs { tau_load_state: f64::NAN, ..good }),
        ("u_ff", Inputs { u_ff: f64::NAN, ..good }),
    ] {
        let e = s.set_inputs(bad).unwrap_err();
        assert_eq!(e.name, name, "{e}");
        assert_eq!(s.inputs(), good);
    }
    // set_tolerances and reset check too
    assert_eq!(s.set_tolerances(0.0, 1e-9).unwrap_err().name, "rtol");
    assert_eq!(s.reset(f64::NAN, Initial::default()).unwrap_err().name, "t0");
    assert_eq!(s.reset(0.0, Initial { i: f64::NAN, ..Initial::default() }).unwrap_err().name, "initial.i");
    // the parameter document: defaults for missing fields, unknown fields refused
    let p: DriveParams = serde_json::from_str(r#"{"motor": {"R": 0.5}, "coupling": "naive"}"#).unwrap();
    assert_eq!((p.motor.r, p.motor.l, p.coupling), (0.5, MotorParams::default().l, Coupling::Naive));
    assert!(serde_json::from_str::<DriveParams>(r#"{"motor": {"r": 0.5}}"#).is_err());
}

/// A load torque τ̂ cos(ω_k t) far above the speed-loop bandwidth moves the
/// hub speed by Δω = τ̂/(ω_k (J_m + J_load)) (the rotor acts as an inertia)
/// and the controller's command by k_p Δω (docs/model.md §8.2).
#[test]
fn fast_load_torque_ripple_passes_through_the_inertia() {
    let p = DriveParams { setpoint: Setpoint::Constant { omega: PI }, ..DriveParams::default() };
    let (j_load, tau_hat, w_k) = (6.67, 1.0e3, 1545.0);
    let mut s =
        DriveSimulation::new(DriveParams { initial: Initial { omega: PI, ..Initial::default() }, ..p }).unwrap();
    // settle at π rad/s, then apply the ripple
    s.set_inputs(Inputs { j_load, ..Inputs::default() }).unwrap();
    s.advance(5.0, 1_000_000).unwrap();
    let f = |t: f64| Inputs { j_load, tau_load_state: tau_hat * (w_k * (t - 5.0)).cos(), ..Inputs::default() };
    let (mut w_lo, mut w_hi, mut u_lo, mut u_hi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for k in 1..=20_000 {
        let t = 5.0 + k as f64 * 1e-5;
        s.advance_driven(&f, t, 1_000_000).unwrap();
        if t > 5.1 {
            let o = s.outputs();
            (w_lo, w_hi) = (w_lo.min(o.omega), w_hi.max(o.omega));
            (u_lo, u_hi) = (u_lo.min(o.voltage), u_hi.max(o.voltage));
        }
    }
    let dw = tau_hat / (w_k * (p.motor.j_m + j_load));
    let (dw_meas, du_meas) = (0.5 * (w_hi - w_lo), 0.5 * (u_hi - u_lo));
    println!(
        "ripple τ̂ = {tau_hat} N·m at {w_k} rad/s: Δω {dw_meas:.4e} rad/s (formula {dw:.4e}), Δu {du_meas:.4} V (k_p Δω = {:.4})",
        p.controller.k_p * dw
    );
    assert!(rel(dw_meas, dw) < 0.02, "Δω {dw_meas} vs {dw}");
    assert!(rel(du_meas, p.controller.k_p * dw) < 0.02, "Δu {du_meas}");
}

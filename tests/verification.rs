//! Time-domain verification of docs/model.md §6 (issue 2, must-shows 6, 7, 8, 11):
//! large-amplitude free vibration, conservation of the Jacobi integral, the
//! hub torque against dH/dt and the power balance, and the paper's scene
//! through `plate simulate`.

use rotating_plate::config::Config;
use rotating_plate::hub::Profile;
use rotating_plate::integrators::{Dop853, Integrator, OdeSystem, Tolerances};
use rotating_plate::model::{Plate, Scratch};
use rotating_plate::simulation::Simulation;

/// (t, q, q̇) at one output point.
type Sample = (f64, Vec<f64>, Vec<f64>);

fn cfg(json: &str) -> Config {
    Config::from_json(json).unwrap()
}

/// Simulate at constant ω from (q0, 0), sampling every dt.
fn run_constant(plate: Plate, omega: f64, q0: &[f64], qd0: &[f64], t_end: f64, dt: f64) -> (Simulation, Vec<Sample>) {
    let mut sim = Simulation::new(plate);
    sim.reset(0.0, q0, qd0);
    let mut rec = vec![(0.0, q0.to_vec(), qd0.to_vec())];
    sim.advance_observed(&|_| (omega, 0.0), t_end, u64::MAX / 4, dt, dt, &mut |t, q, qd| {
        rec.push((t, q.to_vec(), qd.to_vec()))
    })
    .unwrap();
    (sim, rec)
}

/// Upward zero crossings of a sampled signal (linear interpolation; exact
/// enough where the curvature vanishes at the crossing).
fn crossings(t: &[f64], x: &[f64]) -> Vec<f64> {
    let mut c = vec![];
    for i in 1..x.len() {
        if x[i - 1] < 0.0 && x[i] >= 0.0 {
            c.push(t[i - 1] + (t[i] - t[i - 1]) * (-x[i - 1]) / (x[i] - x[i - 1]));
        }
    }
    c
}

/// docs/model.md §6.5: ω_NL/ω_L from simulated free vibration of the SSSS plate
/// with immovable edges (square, ν = 0.3, one transverse mode, converged
/// in-plane field) equals the exact Duffing values within 0.5 %.
#[test]
fn large_amplitude_frequency_ratio() {
    let c = cfg(r#"{"inplane":"immovable","level":"nonlinear","plate":{"a":1,"b":1,"h":0.01},
                    "material":{"nu":0.3},"modes":{"transverse":[1,1],"inplane":[6,6]},
                    "solver":{"rtol":1e-10,"atol":1e-14}}"#);
    let h = c.plate.h;
    let plate = Plate::new(&c);
    let w_l = plate.frequencies(0.0).frequencies[0];
    let t_l = 2.0 * std::f64::consts::PI / w_l;
    for (amp, expect) in [(0.5, 1.1157), (1.0, 1.4024), (2.0, 2.1943)] {
        let (_, rec) = run_constant(plate.clone(), 0.0, &[amp * h], &[0.0], 12.0 * t_l, t_l / 400.0);
        let t: Vec<f64> = rec.iter().map(|r| r.0).collect();
        let x: Vec<f64> = rec.iter().map(|r| r.1[0]).collect();
        let cr = crossings(&t, &x);
        assert!(cr.len() >= 10, "too few periods: {}", cr.len());
        let period = (cr[cr.len() - 1] - cr[0]) / (cr.len() - 1) as f64;
        let ratio = t_l / period;
        let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs())) / h;
        eprintln!("A/h = {amp}: ω_NL/ω_L = {ratio:.5} (exact Duffing {expect}), peak |q|/h = {peak:.6}");
        assert!((ratio - expect).abs() < 5e-3 * expect, "A/h = {amp}: ratio {ratio} vs {expect}");
        assert!((peak - amp).abs() < 1e-6, "free vibration must keep its amplitude: {peak}");
    }
}

/// Relative drift of the Jacobi integral over `periods` periods of the first
/// mode at constant ω, started from the static equilibrium plus a transverse
/// perturbation. Relative to the vibration energy 𝓗(0) − 𝓗(q_eq).
fn jacobi_drift(json: &str, omega: f64, amp: f64, periods: f64) -> f64 {
    let c = cfg(json);
    let plate = Plate::new(&c);
    let nd = plate.nd;
    let w1 = plate.frequencies(omega).frequencies[0];
    let q_eq = plate.equilibrium(omega);
    let mut q0 = q_eq.clone();
    q0[0] += amp * c.plate.h;
    let zero = vec![0.0; nd];
    let mut s = plate.scratch();
    let h_eq = plate.energies(&q_eq, &zero, omega, 0.0, &mut s).2;
    let h0 = plate.energies(&q0, &zero, omega, 0.0, &mut s).2;
    let t_end = periods * 2.0 * std::f64::consts::PI / w1;
    let (mut sim, rec) = run_constant(plate, omega, &q0, &zero, t_end, t_end / 500.0);
    let mut drift: f64 = 0.0;
    for (_, q, qd) in &rec {
        let hj = sim.outputs_of(q, qd, omega, 0.0, rotating_plate::model::OutputGroups::ENERGIES).jacobi;
        drift = drift.max((hj - h0).abs());
    }
    let e_vib = h0 - h_eq;
    assert!(e_vib > 0.0, "{json}: no vibration energy ({e_vib})");
    let st = sim.stats();
    eprintln!(
        "{json}: ω = {omega}, ω₁ = {w1:.2}, 𝓗 drift / E_vib = {:.3e} over {periods} periods ({} steps)",
        drift / e_vib,
        st.steps_accepted
    );
    drift / e_vib
}

/// docs/model.md §6.3: 𝓗 conserved at constant ω without damping, levels
/// stiffened, nonlinear, full, to 1e-8 over 100 periods at tight tolerance.
#[test]
fn jacobi_integral_conserved() {
    let tight = r#""solver":{"method":"dop853","rtol":1e-13,"atol":1e-16}"#;
    let cases = [
        (format!(r#"{{"level":"stiffened","hub":{{"theta":0.3,"R":0.2}},{tight}}}"#), 300.0, 0.1),
        (
            format!(r#"{{"level":"nonlinear","modes":{{"transverse":[2,2]}},"hub":{{"theta":0.3}},{tight}}}"#),
            300.0,
            0.8,
        ),
        (
            format!(
                r#"{{"level":"nonlinear","boundary":"cfff","modes":{{"transverse":[2,1],"inplane":[6,2]}},"plate":{{"a":1,"b":0.2,"h":0.01}},{tight}}}"#
            ),
            50.0,
            5.0,
        ),
        (
            format!(
                r#"{{"level":"full","modes":{{"transverse":[1,1],"inplane":[2,2]}},"hub":{{"theta":0.3}},{tight}}}"#
            ),
            300.0,
            0.8,
        ),
    ];
    for (json, omega, amp) in cases {
        let d = jacobi_drift(&json, omega, amp, 100.0);
        assert!(d < 1e-8, "{json}: Jacobi drift {d:e}");
    }
}

/// The nonlinear level's default tolerance (1e-10, docs/interface.md §1)
/// keeps the Jacobi integral at large amplitude: the single-mode SSSS plate
/// at A/h = 5 over 1e4 periods of its nonlinear oscillation (ω_NL = 5.53 ω₁,
/// so 1810 periods of ω₁) drifts below 1e-6 of its vibration energy.
/// DOP853's error in 𝓗 grows linearly in time; the former default 1e-8
/// drifts 4.8e-5 there (docs/hard_cases.md).
#[test]
fn large_amplitude_jacobi_drift_at_the_default_tolerance() {
    let json = r#"{"level":"nonlinear","modes":{"transverse":[1,1]}}"#;
    assert_eq!(cfg(json).rtol(), 1e-10);
    let d = jacobi_drift(json, 2.0 * std::f64::consts::PI, 5.0, 1810.0);
    assert!(d < 1e-6, "A/h = 5, 1e4 nonlinear periods: Jacobi drift {d:e}");
}

/// The plate plus the power the hub delivers, ∫ τ ω dt, as one system.
struct PowerSystem<'a> {
    plate: &'a Plate,
    hub: Profile,
    s1: Scratch,
    s2: Scratch,
}

impl OdeSystem for PowerSystem<'_> {
    fn dim(&self) -> usize {
        2 * self.plate.nd + 1
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let nd = self.plate.nd;
        let (w, wd) = self.hub.eval(t);
        dy[..nd].copy_from_slice(&y[nd..2 * nd]);
        self.plate.accel(&y[..nd], &y[nd..2 * nd], w, wd, &mut self.s1, &mut dy[nd..2 * nd]);
        let tau = self.plate.torque(&y[..nd], &y[nd..2 * nd], w, wd, &mut self.s2).0;
        dy[2 * nd] = tau * w;
    }
}

struct TorqueCheck {
    /// max |τ − dH/dt| / max |τ|
    dhdt: f64,
    /// |∫τω dt − ΔE| / max |E|
    energy: f64,
    /// max |J_eff − Δτ/Δω̇| / J₀
    j_eff: f64,
}

/// Along a spin-up without damping: τ against dH/dt (4th-order central
/// differences of H sampled from dense output), ∫τω dt against the change
/// of T + U (inertial frame), and J_eff against a perturbation of ω̇.
fn torque_check(json: &str, omega_s: f64, t_ramp: f64, t_end: f64, dt: f64) -> TorqueCheck {
    let c = cfg(json);
    let plate = Plate::new(&c);
    let nd = plate.nd;
    let hub = Profile::Spinup { omega_s, t_ramp };
    let mut sys = PowerSystem { plate: &plate, hub: hub.clone(), s1: plate.scratch(), s2: plate.scratch() };
    let mut integ = Dop853::new(2 * nd + 1, Tolerances { rtol: 1e-12, atol: 1e-15 });
    integ.reset(0.0, &vec![0.0; 2 * nd + 1]);
    let mut rec: Vec<(f64, Vec<f64>)> = vec![(0.0, vec![0.0; 2 * nd + 1])];
    integ.advance_observed(&mut sys, t_end, u64::MAX / 4, dt, dt, &mut |t, y| rec.push((t, y.to_vec()))).unwrap();
    let mut s = plate.scratch();
    let mut tau = vec![];
    let mut hh = vec![];
    let mut etot = vec![];
    let mut jerr: f64 = 0.0;
    for (t, y) in &rec {
        let (w, wd) = hub.eval(*t);
        let (q, qd) = (&y[..nd], &y[nd..2 * nd]);
        let o = plate.outputs(q, qd, w, wd, &mut s);
        tau.push(o.tau_hub);
        hh.push(o.h_axis);
        // E = T + U, T = T2 + ω c(q)·q̇ + ½ω²J = T2 + ω H − ½ ω² J
        etot.push(o.kinetic + o.strain + w * o.h_axis - 0.5 * w * w * o.j_axis);
        let dw = 0.37;
        let tp = plate.torque(q, qd, w, wd + dw, &mut s).0;
        jerr = jerr.max((o.j_eff - (tp - o.tau_hub) / dw).abs());
    }
    let n = rec.len();
    let tmax = tau.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut dh: f64 = 0.0;
    for i in 2..n - 2 {
        let d = (-hh[i + 2] + 8.0 * hh[i + 1] - 8.0 * hh[i - 1] + hh[i - 2]) / (12.0 * dt);
        dh = dh.max((d - tau[i]).abs());
    }
    let emax = etot.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let e_in = rec[n - 1].1[2 * nd];
    let de = etot[n - 1] - etot[0];
    TorqueCheck { dhdt: dh / tmax, energy: (e_in - de).abs() / emax, j_eff: jerr / plate.asm.j0 }
}

/// docs/model.md §5.3 / issue 2 must-show 8, levels linear and full (exact
/// Lagrangian systems): 1e-6.
#[test]
fn hub_torque_is_dh_dt_and_balances_power() {
    let cases = [
        (r#"{"boundary":"cfff","level":"linear","modes":{"transverse":[4,2]},"hub":{"R":0.2}}"#, 30.0, 0.3, 0.4, 2e-4),
        (
            r#"{"boundary":"cfff","level":"full","modes":{"transverse":[2,1],"inplane":[3,2]},"hub":{"R":0.2,"theta":0.2}}"#,
            30.0,
            0.3,
            0.4,
            1e-4,
        ),
        (
            r#"{"level":"full","modes":{"transverse":[1,1],"inplane":[2,2]},"hub":{"theta":0.3}}"#,
            200.0,
            0.05,
            0.06,
            2e-5,
        ),
    ];
    for (json, ws, tr, te, dt) in cases {
        let r = torque_check(json, ws, tr, te, dt);
        eprintln!(
            "{json}: |τ − dH/dt| / max|τ| = {:.2e}, power balance {:.2e}, J_eff {:.2e}",
            r.dhdt, r.energy, r.j_eff
        );
        assert!(r.dhdt < 1e-6, "{json}: τ vs dH/dt {:e}", r.dhdt);
        assert!(r.energy < 1e-6, "{json}: ∫τω dt vs ΔE {:e}", r.energy);
        assert!(r.j_eff < 1e-9, "{json}: J_eff vs Δτ/Δω̇ {:e}", r.j_eff);
    }
}

/// The condensed levels drop ω̈ terms (docs/model.md §5.4): state the agreement.
#[test]
fn hub_torque_at_condensed_levels() {
    for (json, bound) in [
        (r#"{"boundary":"cfff","level":"stiffened","modes":{"transverse":[4,2]},"hub":{"R":0.2}}"#, 1e-2),
        (r#"{"boundary":"cfff","level":"nonlinear","modes":{"transverse":[4,2]},"hub":{"R":0.2}}"#, 1e-2),
    ] {
        let r = torque_check(json, 30.0, 0.3, 0.4, 2e-4);
        eprintln!(
            "{json}: |τ − dH/dt| / max|τ| = {:.2e}, power balance {:.2e}, J_eff {:.2e}",
            r.dhdt, r.energy, r.j_eff
        );
        assert!(r.dhdt < bound && r.energy < bound, "{json}: {:e} {:e}", r.dhdt, r.energy);
    }
}

/// Issue 2 must-show 11: the paper's scene through `plate simulate`, x3 =
/// q3/h started at 0.1: the (x3, ẋ3/ω₁) orbit is a closed curve round the
/// centre and its amplitude stays 0.1 within 1e-3 (relative).
#[test]
fn paper_scene_through_plate_simulate() {
    let dir = std::env::temp_dir().join(format!("rp-verif-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let c = cfg(r#"{"initial":{"q":[0.002,0,0,0,0,0,0,0,0]}}"#);
    let cpath = dir.join("config.json");
    std::fs::write(&cpath, c.to_json()).unwrap();
    let spath = dir.join("scene.json");
    std::fs::write(
        &spath,
        r#"{"profile":"spinup","omega_s":6.283185307179586,"t_ramp":25.0,"t_end":30.0,"dt_out":0.001}"#,
    )
    .unwrap();
    let out = dir.join("out.csv");
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_plate"))
        .args([
            "simulate",
            "--config",
            cpath.to_str().unwrap(),
            "--scene",
            spath.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let iq = head.iter().position(|h| *h == "q[1]").unwrap();
    let iqd = head.iter().position(|h| *h == "qd[1]").unwrap();
    let w1 = Plate::new(&c).frequencies(0.0).frequencies[0];
    let h = c.plate.h;
    let (mut rmin, mut rmax) = (f64::MAX, 0.0f64);
    let mut winding = 0.0;
    let mut prev_angle: Option<f64> = None;
    let mut rows = 0;
    let mut t_last = 0.0;
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        let (x, y) = (v[iq] / h, v[iqd] / (h * w1));
        let r = (x * x + y * y).sqrt();
        rmin = rmin.min(r);
        rmax = rmax.max(r);
        let a = y.atan2(x);
        if let Some(p) = prev_angle {
            let mut d = a - p;
            if d > std::f64::consts::PI {
                d -= 2.0 * std::f64::consts::PI;
            }
            if d < -std::f64::consts::PI {
                d += 2.0 * std::f64::consts::PI;
            }
            winding += d;
        }
        prev_angle = Some(a);
        rows += 1;
        t_last = v[0];
    }
    assert_eq!(rows, 30001);
    assert!((t_last - 30.0).abs() < 1e-9);
    let turns = winding.abs() / (2.0 * std::f64::consts::PI);
    let expect_turns = w1 * 30.0 / (2.0 * std::f64::consts::PI);
    eprintln!("paper scene: amplitude in [{rmin:.7}, {rmax:.7}], {turns:.1} turns round the centre (ω₁ t/2π = {expect_turns:.1})");
    assert!((rmin - 0.1).abs() < 1e-4 && (rmax - 0.1).abs() < 1e-4, "amplitude left 0.1 ± 1e-4: [{rmin}, {rmax}]");
    assert!(
        (turns - expect_turns).abs() < 1.0,
        "orbit does not circle the centre once per period: {turns} vs {expect_turns}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The exponential Runge–Kutta method in the modes of (K, M) (`exprk`) at
/// the level full: the Jacobi integral as above, to 1e-6 at rtol 1e-10.
#[test]
fn exprk_keeps_the_jacobi_integral_at_the_full_level() {
    let json = r#"{"level":"full","modes":{"transverse":[1,1],"inplane":[2,2]},"hub":{"theta":0.3},"solver":{"method":"exprk","rtol":1e-10,"atol":1e-14}}"#;
    let d = jacobi_drift(json, 300.0, 0.8, 100.0);
    assert!(d < 1e-6, "exprk at the full level: Jacobi drift {d:e}");
}

/// A configuration at the level full (`nd` coordinates) through the paper's
/// spin-up from q[1] = 0.1 h to `t_end`: q[1] every 1 ms and the steps taken.
fn full_spinup(json: &str, nd: usize, t_end: f64) -> (Vec<f64>, u64) {
    let (ws, tr) = (2.0 * std::f64::consts::PI, 25.0);
    let (k, c) = (ws / tr, 2.0 * std::f64::consts::PI / tr);
    let hub = move |t: f64| (k * (t - (c * t).sin() / c), k * (1.0 - (c * t).cos()));
    let plate = Plate::new(&cfg(json));
    assert_eq!(plate.nd, nd);
    let mut q0 = vec![0.0; nd];
    q0[0] = 0.1 * 0.02;
    let mut sim = Simulation::new(plate);
    sim.reset(0.0, &q0, &vec![0.0; nd]);
    let mut w = Vec::new();
    sim.advance_observed(&hub, t_end, u64::MAX / 4, 0.001, 0.001, &mut |_, q, _| w.push(q[0])).unwrap();
    (w, sim.stats().steps_accepted)
}

/// The paper plate at the level full (3×3 transverse, 10×10 in-plane per
/// field, 209 dofs), q[1](0) = 0.1 h, the first 5 ms of the spin-up: exprk
/// at rtol 1e-4 follows DOP853 at rtol 1e-12 to 1e-5 of the deflection,
/// with a quarter or less of DOP853's steps at its default rtol 1e-8 (DOP853
/// is held by the in-plane modes' stability bound, up to 3.6e5 rad/s;
/// exprk propagates them exactly).
#[test]
fn exprk_steps_over_the_in_plane_modes() {
    let run = |method: &str, rtol: f64| {
        full_spinup(&format!(r#"{{"level":"full","solver":{{"method":"{method}","rtol":{rtol}}}}}"#), 209, 0.005)
    };
    let (w_ref, _) = run("dop853", 1e-12);
    let (w_dp, s_dp) = run("dop853", 1e-8);
    let (w_ex, s_ex) = run("exprk", 1e-4);
    let scale = w_ref.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let dev = |w: &[f64]| w.iter().zip(&w_ref).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
    assert_eq!(w_ex.len(), 5);
    assert!(dev(&w_ex) < 1e-5, "exprk deviates {:e}", dev(&w_ex));
    assert!(dev(&w_dp) < 1e-8, "DOP853 deviates {:e}", dev(&w_dp));
    assert!(4 * s_ex < s_dp, "exprk {s_ex} steps, DOP853 {s_dp}");
}

/// Rayleigh damping at the level full (β = 1e-6 s: ζ = βω/2 from 0.013 to
/// 0.036 on the in-plane modes, 2.6e4 … 7.1e4 rad/s, 7.7e-4 on the
/// transverse one), 1 × 1 + 2 × 2 per field from the given membrane: exprk applies it
/// with the oscillators, so the damped stiff modes do not hold its step (at
/// rtol 1e-4 fewer than 1.3× its undamped steps over 0.1 s of the spin-up)
/// and it follows DOP853 at rtol 1e-12 to 1e-5 of the deflection.
#[test]
fn exprk_applies_rayleigh_damping_with_the_oscillators() {
    let run = |method: &str, rtol: f64, beta: f64| {
        let json = format!(
            r#"{{"level":"full","modes":{{"transverse":[1,1],"inplane":[2,2]}},"damping":{{"beta":{beta}}},"solver":{{"method":"{method}","rtol":{rtol}}}}}"#
        );
        full_spinup(&json, 9, 0.1)
    };
    let (w_ref, _) = run("dop853", 1e-12, 1e-6);
    let (w_ex, s_ex) = run("exprk", 1e-4, 1e-6);
    let (_, s_undamped) = run("exprk", 1e-4, 0.0);
    let scale = w_ref.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let dev = w_ex.iter().zip(&w_ref).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
    eprintln!("damped exprk: deviation {dev:e}, {s_ex} steps; undamped {s_undamped} steps");
    assert_eq!(w_ex.len(), 100);
    assert!(dev < 1e-5, "exprk deviates {dev:e}");
    assert!((s_ex as f64) < 1.3 * s_undamped as f64, "exprk {s_ex} steps damped, {s_undamped} undamped");
}

/// One transverse mode with the 10×10 in-plane basis per field, released
/// with the membrane out of its balance (the default `initial.membrane`),
/// the first 20 ms of the spin-up: the membrane rings, and exprk resolves
/// its slowest in-plane mode (2.6e4 rad/s, ωh ≤ 1) where no transverse mode
/// holds the step down. At rtol 1e-4 it follows DOP853 at rtol 1e-12 to
/// 4.3e-7 of the deflection (1.5e-3 with the ringing stepped over), in a
/// quarter or less of DOP853's steps at its default rtol.
#[test]
fn exprk_resolves_the_ringing_membrane() {
    let run = |method: &str, rtol: f64| {
        let json = format!(
            r#"{{"level":"full","modes":{{"transverse":[1,1],"inplane":[10,10]}},"solver":{{"method":"{method}","rtol":{rtol}}}}}"#
        );
        full_spinup(&json, 201, 0.02)
    };
    let (w_ref, _) = run("dop853", 1e-12);
    let (_, s_dp) = run("dop853", 1e-8);
    let (w_ex, s_ex) = run("exprk", 1e-4);
    let scale = w_ref.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let dev = w_ex.iter().zip(&w_ref).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
    assert_eq!(w_ex.len(), 20);
    assert!(dev < 1e-5, "exprk deviates {dev:e}");
    assert!(4 * s_ex < s_dp, "exprk {s_ex} steps, DOP853 {s_dp}");
}

/// `initial.membrane = "equilibrium"` at the level full: the in-plane rows
/// of the equations of motion balance at the start (the in-plane
/// acceleration vanishes, against the given start's, where the membrane is
/// released out of balance and rings), also at a hub speed and
/// acceleration; the start's in-plane rate is the derivative of the
/// balance along q̇3 (against central differences of the balance itself).
#[test]
fn membrane_equilibrium_start_balances_the_in_plane_rows() {
    let json = r#"{"level":"full","modes":{"transverse":[2,2],"inplane":[4,4]},"initial":{"membrane":"equilibrium"}}"#;
    let plate = Plate::new(&cfg(json));
    let (nd, n3) = (plate.nd, plate.asm.n3);
    let h = 0.02;
    let mut q = vec![0.0; nd];
    q[..n3].copy_from_slice(&[0.3 * h, 0.1 * h, -0.05 * h, 0.02 * h]);
    let mut s = plate.scratch();
    let inplane_accel = |q: &[f64], qd: &[f64], w: f64, wd: f64, s: &mut Scratch| {
        let mut a = vec![0.0; nd];
        plate.accel(q, qd, w, wd, s, &mut a);
        a[n3..].iter().fold(0.0f64, |m, v| m.max(v.abs()))
    };
    for (w, wd) in [(0.0, 0.0), (30.0, 5.0)] {
        let qd = vec![0.0; nd];
        let given = inplane_accel(&q, &qd, w, wd, &mut s);
        let (mut qe, mut qde) = (q.clone(), qd.clone());
        assert!(plate.membrane_at_equilibrium(&mut qe, &mut qde, w, wd));
        assert_eq!(&qe[..n3], &q[..n3], "the transverse start is kept");
        assert!(qe[n3..].iter().any(|v| v.abs() > 0.0));
        let balanced = inplane_accel(&qe, &qde, w, wd, &mut s);
        assert!(
            balanced < 1e-9 * given,
            "ω = {w}: in-plane acceleration {balanced:e} against {given:e} from the given start"
        );
    }
    // the rate along q̇3 (at rest)
    let mut qd = vec![0.0; nd];
    qd[..n3].copy_from_slice(&[1.0, -0.5, 0.2, 0.3]);
    let (mut qe, mut qde) = (q.clone(), qd.clone());
    assert!(plate.membrane_at_equilibrium(&mut qe, &mut qde, 0.0, 0.0));
    let eps = 1e-4;
    let shifted = |sign: f64| {
        let mut qs: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + sign * eps * b).collect();
        qs[n3..].fill(0.0);
        let mut z = vec![0.0; nd];
        assert!(plate.membrane_at_equilibrium(&mut qs, &mut z, 0.0, 0.0));
        qs
    };
    let (p, m) = (shifted(1.0), shifted(-1.0));
    let scale = qde[n3..].iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(scale > 0.0);
    for i in n3..nd {
        let fd = (p[i] - m[i]) / (2.0 * eps);
        assert!((fd - qde[i]).abs() < 1e-8 * scale, "q̇_m[{i}]: {} against central differences {fd}", qde[i]);
    }
}

/// exprk from the membrane's balance on a coarse in-plane basis (1×1
/// transverse, 2×2 in-plane per field: in-plane modes from 2.6e4 rad/s,
/// so that steps of ~10 µs have ωh below 1), the paper's spin-up with
/// q[1](0) = 0.1 h, first 0.2 s: within 1e-7 of DOP853 at rtol 1e-12 at
/// the default rtol.
#[test]
fn exprk_from_the_membrane_balance_on_a_coarse_in_plane_basis() {
    let (ws, tr) = (2.0 * std::f64::consts::PI, 25.0);
    let (k, c) = (ws / tr, 2.0 * std::f64::consts::PI / tr);
    let hub = move |t: f64| (k * (t - (c * t).sin() / c), k * (1.0 - (c * t).cos()));
    let run = |solver: &str| {
        let json = format!(
            r#"{{"level":"full","modes":{{"transverse":[1,1],"inplane":[2,2]}},"initial":{{"q":[0.002,0,0,0,0,0,0,0,0],"membrane":"equilibrium"}},"solver":{solver}}}"#
        );
        let mut sim = Simulation::new(Plate::new(&cfg(&json)));
        let (w0, wd0) = hub(0.0);
        assert!(sim.settle_start(w0, wd0));
        let mut w = Vec::new();
        sim.advance_observed(&hub, 0.2, u64::MAX / 4, 0.01, 0.01, &mut |_, q, _| w.push(q[0])).unwrap();
        w
    };
    let w_ref = run(r#"{"method":"dop853","rtol":1e-12}"#);
    let w_ex = run(r#"{"method":"exprk"}"#);
    let scale = w_ref.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let dev = w_ex.iter().zip(&w_ref).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
    assert_eq!(w_ex.len(), 20);
    assert!(dev < 1e-7, "exprk deviates {dev:e}");
}

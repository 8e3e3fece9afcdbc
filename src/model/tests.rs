//! Verification of docs/model.md §6 that needs no time integration: frequencies,
//! geometric coefficients, matrix properties, convergence, scaling, and the
//! consistency of forces with the potential.

use super::*;
use crate::config::{Boundary, Config, Inplane, Level};
use std::f64::consts::PI;

fn cfg(json: &str) -> Config {
    Config::from_json(json).unwrap()
}

/// Pseudo-random numbers in [−1, 1) from a 64-bit LCG seeded with `seed`
/// (the same sequence on every machine).
fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// docs/model.md §6.1: ω_mn = π² (m²/a² + n²/b²) √(D/ρh), first 6, to 1e-9.
#[test]
fn ssss_frequencies_equal_closed_form() {
    for (a, b, modes) in [(1.0, 0.5, [6, 3]), (0.7, 0.7, [3, 3])] {
        let c = cfg(&format!(
            r#"{{"level":"linear","plate":{{"a":{a},"b":{b},"h":0.01}},"modes":{{"transverse":[{},{}]}}}}"#,
            modes[0], modes[1]
        ));
        let p = Plate::new(&c);
        let f = p.frequencies(0.0);
        let k = &p.asm.k;
        let mut exact = vec![];
        for m in 1..=modes[0] {
            for n in 1..=modes[1] {
                let (mf, nf) = (m as f64, n as f64);
                exact.push(PI * PI * (mf * mf / (a * a) + nf * nf / (b * b)) * (k.d / k.rho_h).sqrt());
            }
        }
        exact.sort_by(|x, y| x.partial_cmp(y).unwrap());
        for i in 0..6 {
            let r = rel(f.frequencies[i], exact[i]);
            assert!(r < 1e-9, "a={a} b={b} mode {i}: {} vs {} (rel {r:e})", f.frequencies[i], exact[i]);
        }
    }
}

fn cfff_lambdas(n: usize) -> Vec<f64> {
    let c = cfg(&format!(
        r#"{{"boundary":"cfff","level":"linear","plate":{{"a":1,"b":1,"h":0.01}},"modes":{{"transverse":[{n},{n}]}}}}"#
    ));
    let p = Plate::new(&c);
    let k = p.asm.k;
    p.frequencies(0.0).frequencies.iter().take(5).map(|w| w * (k.rho_h / k.d).sqrt()).collect()
}

/// docs/model.md §6.2: CFFF square plate, ν = 0.3, converged λ within 1 % of
/// Leissa's 3.492, 8.525, 21.43, 27.33, 31.11.
#[test]
fn cfff_frequencies_converge_to_leissa() {
    let l10 = cfff_lambdas(10);
    let l12 = cfff_lambdas(12);
    let leissa = [3.492, 8.525, 21.43, 27.33, 31.11];
    for i in 0..5 {
        let conv = rel(l10[i], l12[i]);
        assert!(conv < 1e-4, "mode {i} not converged: {} vs {} ({conv:e})", l10[i], l12[i]);
        let r = rel(l12[i], leissa[i]);
        assert!(r < 0.01, "mode {i}: λ = {} vs Leissa {} (rel {r:e})", l12[i], leissa[i]);
    }
    eprintln!("CFFF λ (12x12): {l12:?}; (10x10): {l10:?}");
}

/// Narrow cantilever strip of docs/model.md §6.4 (ν = 0, R = 0).
fn strip(theta: f64, level: &str) -> Plate {
    Plate::new(&cfg(&format!(
        r#"{{"boundary":"cfff","level":"{level}","plate":{{"a":1.0,"b":0.02,"h":0.002}},
            "material":{{"E":7e10,"nu":0.0,"rho":2700}},"hub":{{"theta":{theta}}},
            "modes":{{"transverse":[10,1],"inplane":[24,2]}}}}"#
    )))
}

/// √(EI/(m L⁴)) of the strip (rad/s).
fn beam_unit(p: &Plate) -> f64 {
    let c = &p.cfg;
    (c.material.e * c.plate.h * c.plate.h / (12.0 * c.material.rho)).sqrt() / (c.plate.a * c.plate.a)
}

/// docs/model.md §6.4: Wright et al. (1982) first frequency at θ = 90°, 0.2 %;
/// θ = 0: ω² lower by Ω².
#[test]
fn beam_limit_matches_wright() {
    let speeds = [1.0, 2.0, 4.0, 6.0, 8.0, 12.0];
    let wright = [3.6816, 4.1373, 5.5850, 7.3604, 9.2568, 13.1702];
    let p90 = strip(PI / 2.0, "stiffened");
    let p0 = strip(0.0, "stiffened");
    let u = beam_unit(&p90);
    for (s, w) in speeds.iter().zip(wright) {
        let om = s * u;
        let f90 = p90.frequencies(om).frequencies[0] / u;
        let r = rel(f90, w);
        assert!(r < 2e-3, "θ=90°, Ω={s}: {f90} vs Wright {w} (rel {r:e})");
        let sq0 = p0.frequencies(om).squared[0] / (u * u);
        let expect = f90 * f90 - s * s;
        let r0 = rel(sq0, expect);
        assert!(r0 < 2e-3, "θ=0, Ω={s}: ω² = {sq0} vs {expect} (rel {r0:e})");
        eprintln!("Ω̄={s}: ω̄(90°)={f90:.5} (Wright {w}), ω̄²(0)={sq0:.4} vs {expect:.4}");
    }
}

/// docs/model.md §4.1 / issue: `linear` diverges at Ω = ω₁(0); `stiffened` does not
/// up to 4 ω₁(0).
#[test]
fn linear_diverges_stiffened_does_not() {
    let lin = strip(0.0, "linear");
    let w1 = lin.frequencies(0.0).frequencies[0];
    // bisection on the first squared frequency
    let (mut lo, mut hi) = (0.5 * w1, 2.0 * w1);
    assert!(lin.frequencies(lo).squared[0] > 0.0 && lin.frequencies(hi).squared[0] < 0.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if lin.frequencies(mid).squared[0] > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    assert!(rel(lo, w1) < 5e-3, "divergence at {lo} vs ω₁(0) = {w1}");
    let st = strip(0.0, "stiffened");
    for k in 1..=16 {
        let om = 0.25 * k as f64 * w1;
        let sq = st.frequencies(om).squared[0];
        assert!(sq > 0.0, "stiffened unstable at Ω = {om} ({} ω₁)", om / w1);
    }
}

/// Gyroscopic modes from a first-order spectrum: a flutter quadruple gives
/// two growing modes at its ω, a real pair one divergence, ±iω one stable
/// mode; rounding-size real parts count as stable.
#[test]
fn spectrum_modes_classify_stability() {
    use nalgebra::Complex;
    let c = |re: f64, im: f64| Complex::new(re, im);
    let ev = [
        c(0.5, 3.0),
        c(-0.5, 3.0),
        c(0.5, -3.0),
        c(-0.5, -3.0),
        c(2.0, 0.0),
        c(-2.0, 0.0),
        c(1e-12, 7.0),
        c(-1e-12, -7.0),
    ];
    let mut m = super::modes::spectrum_modes(&ev);
    m.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
    assert_eq!(m, vec![(-4.0, 2.0), (9.0, 0.5), (9.0, 0.5), (49.0, 0.0)]);
}

fn one_mode_c(inplane: &str, a: f64, b: f64) -> f64 {
    let p = Plate::new(&cfg(&format!(
        r#"{{"inplane":"{inplane}","level":"stiffened","plate":{{"a":{a},"b":{b},"h":0.01}},
            "material":{{"nu":0.0}},"modes":{{"transverse":[1,1],"inplane":[16,16]}}}}"#
    )));
    let w0 = p.frequencies(0.0).squared[0];
    let om = 0.05 * w0.sqrt();
    (p.frequencies(om).squared[0] - w0) / (om * om)
}

/// docs/model.md §4.6: ω₁(Ω)² = ω₁(0)² + c Ω² with c = −5/4 (held outer edge) and
/// π²/3 − 5/4 (root only), 0.5 %.
#[test]
fn one_mode_geometric_coefficient() {
    let c_imm = one_mode_c("immovable", 1.0, 0.5);
    let c_root = one_mode_c("root", 1.0, 0.5);
    let c_fixed = one_mode_c("fixed", 1.0, 0.5);
    eprintln!("c: immovable {c_imm}, root {c_root}, fixed {c_fixed}");
    assert!(rel(c_imm, -1.25) < 5e-3, "immovable: c = {c_imm}");
    assert!(rel(c_root, PI * PI / 3.0 - 1.25) < 5e-3, "root: c = {c_root}");
    assert!(rel(c_fixed, -1.25) < 5e-3, "fixed: c = {c_fixed}");
}

/// M symmetric positive definite, G skew, K_b symmetric (all fields, with
/// rotary inertia and a tilted axis so that every block is populated).
#[test]
fn matrix_properties() {
    for b in ["ssss", "cfff"] {
        let p = Plate::new(&cfg(&format!(
            r#"{{"boundary":"{b}","level":"full","rotary_inertia":true,"hub":{{"theta":0.6,"R":0.2}},
                "modes":{{"transverse":[3,2],"inplane":[4,3]}}}}"#
        )));
        let a = &p.asm;
        let sym = |m: &DMatrix<f64>| (m - m.transpose()).amax() / m.amax();
        let skew = |m: &DMatrix<f64>| (m + m.transpose()).amax() / m.amax();
        assert!(sym(&a.m) < 1e-13, "{b}: M not symmetric");
        assert!(a.m.clone().cholesky().is_some(), "{b}: M not positive definite");
        assert!(skew(&a.g) < 1e-13 && a.g.amax() > 0.0, "{b}: G not skew");
        assert!(sym(&a.kb) < 1e-12, "{b}: K_b not symmetric");
        assert!(sym(&a.c) < 1e-13, "{b}: C not symmetric");
        // C negative semi-definite
        let ev = ((&a.c + a.c.transpose()) * 0.5).symmetric_eigenvalues();
        assert!(ev.max() <= 1e-12 * a.c.amax(), "{b}: C not negative semi-definite");
        assert!(sym(a.kmm.as_ref().unwrap()) < 1e-12);
    }
}

/// Doubling the quadrature points moves nothing by more than 1e-9.
#[test]
fn quadrature_converged() {
    for json in [
        r#"{"level":"nonlinear","inplane":"immovable","hub":{"theta":0.3}}"#,
        r#"{"boundary":"cfff","level":"full","modes":{"transverse":[3,2],"inplane":[6,4]}}"#,
        r#"{"level":"stiffened","rotary_inertia":true}"#,
    ] {
        let c = cfg(json);
        let p1 = Plate::with_quadrature(&c, 1);
        let p2 = Plate::with_quadrature(&c, 2);
        let om = 30.0;
        for (f1, f2) in p1.frequencies(om).frequencies.iter().zip(p2.frequencies(om).frequencies.iter()) {
            assert!(rel(*f1, *f2) < 1e-9, "{json}: frequency {f1} vs {f2}");
        }
        // a state of large amplitude and the accelerations there
        let nd = p1.nd;
        let q: Vec<f64> =
            (0..nd).map(|i| c.plate.h * (0.8 / (1.0 + i as f64)) * if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let qd: Vec<f64> = (0..nd).map(|i| 0.3 * (i as f64 - 1.0)).collect();
        let (mut s1, mut s2) = (p1.scratch(), p2.scratch());
        let (mut a1, mut a2) = (vec![0.0; nd], vec![0.0; nd]);
        p1.accel(&q, &qd, om, 2.0, &mut s1, &mut a1);
        p2.accel(&q, &qd, om, 2.0, &mut s2, &mut a2);
        let scale = a1.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for i in 0..nd {
            assert!((a1[i] - a2[i]).abs() < 1e-9 * scale, "{json}: q̈[{i}] {} vs {}", a1[i], a2[i]);
        }
        let o1 = p1.outputs(&q, &qd, om, 2.0, &mut s1);
        let o2 = p2.outputs(&q, &qd, om, 2.0, &mut s2);
        for (x, y) in [(o1.tau_hub, o2.tau_hub), (o1.jacobi, o2.jacobi), (o1.strain, o2.strain)] {
            assert!(rel(x, y) < 1e-9, "{json}: output {x} vs {y} ({o1:?})");
        }
        // J_eff = J − cᵀM⁻¹c cancels most of J₀: compare on the scale of J₀
        assert!((o1.j_eff - o2.j_eff).abs() < 1e-9 * p1.asm.j0, "{json}: J_eff {} vs {}", o1.j_eff, o2.j_eff);
    }
}

/// Scaling every length by s scales every frequency by 1/s.
#[test]
fn length_scaling() {
    let c1 = cfg(r#"{"boundary":"cfff","level":"stiffened","modes":{"transverse":[4,3]},"hub":{"R":0.3}}"#);
    let s = 2.5;
    let mut c2 = c1.clone();
    c2.plate.a *= s;
    c2.plate.b *= s;
    c2.plate.h *= s;
    c2.hub.r *= s;
    c2.probe = Some(crate::config::Probe { x: s * c1.probe().0, y: s * c1.probe().1 });
    c2.validate().unwrap();
    let (p1, p2) = (Plate::new(&c1), Plate::new(&c2));
    let om = 20.0;
    let f1 = p1.frequencies(om).frequencies;
    let f2 = p2.frequencies(om / s).frequencies;
    for (a, b) in f1.iter().zip(&f2) {
        assert!(rel(a / s, *b) < 1e-9, "{a}/s vs {b}");
    }
}

/// At constant ω, ω̇ = 0, no damping, q̇ = 0: M q̈ = −∂V/∂q with V the
/// potential part of the Jacobi integral (checks forces against energies
/// at every level, docs/model.md §6.3).
#[test]
fn forces_derive_from_the_jacobi_potential() {
    for json in [
        r#"{"level":"linear","hub":{"theta":0.4}}"#,
        r#"{"level":"stiffened","hub":{"theta":0.4,"R":0.5}}"#,
        r#"{"level":"nonlinear","inplane":"immovable","hub":{"theta":0.4}}"#,
        r#"{"level":"nonlinear","boundary":"cfff","modes":{"transverse":[3,2]}}"#,
        r#"{"level":"full","hub":{"theta":0.4},"modes":{"transverse":[2,2],"inplane":[4,4]}}"#,
        r#"{"level":"full","boundary":"cfff","rotary_inertia":true,"modes":{"transverse":[2,2],"inplane":[4,4]}}"#,
    ] {
        let c = cfg(json);
        let p = Plate::new(&c);
        let nd = p.nd;
        let om = 40.0;
        let h = c.plate.h;
        let q: Vec<f64> = (0..nd).map(|i| h * 0.7 * ((i as f64 + 1.0) * 0.9).sin()).collect();
        let zero = vec![0.0; nd];
        let mut s = p.scratch();
        let mut acc = vec![0.0; nd];
        p.accel(&q, &zero, om, 0.0, &mut s, &mut acc);
        let force = p.mass() * DVector::from_vec(acc);
        let v = |q: &[f64], s: &mut Scratch| p.energies(q, &zero, om, 0.0, s).2;
        let scale = force.amax();
        for i in 0..nd {
            let d = 1e-5 * h;
            let mut qp = q.clone();
            qp[i] += d;
            let vp = v(&qp, &mut s);
            qp[i] -= 2.0 * d;
            let vm = v(&qp, &mut s);
            let grad = (vp - vm) / (2.0 * d);
            assert!((force[i] + grad).abs() < 2e-6 * scale, "{json}: dof {i}: force {} vs −∂V/∂q {}", force[i], -grad);
        }
    }
}

/// docs/model.md §6.5: with one transverse mode and a converged in-plane field,
/// immovable edges, the static restoring force is K(ξ + κ ξ³), ξ = q/h,
/// κ = ¾[(3 − ν²)(1 + r⁴) + 4νr²]/(1 + r²)².
#[test]
fn immovable_cubic_coefficient() {
    for (a, b, nu) in [(1.0f64, 1.0f64, 0.3f64), (1.0, 0.5, 0.3), (1.0, 1.0, 0.0)] {
        let p = Plate::new(&cfg(&format!(
            r#"{{"inplane":"immovable","level":"nonlinear","plate":{{"a":{a},"b":{b},"h":0.01}},
                "material":{{"nu":{nu}}},"modes":{{"transverse":[1,1],"inplane":[6,6]}}}}"#
        )));
        let h = p.cfg.plate.h;
        let mut s = p.scratch();
        let force = |xi: f64, s: &mut Scratch| {
            let mut acc = [0.0];
            p.accel(&[xi * h], &[0.0], 0.0, 0.0, s, &mut acc);
            -acc[0] * p.mass()[(0, 0)]
        };
        let k_lin = p.asm.kb[(0, 0)];
        let xi = 1.0;
        let kappa = (force(xi, &mut s) / (k_lin * h * xi) - 1.0) / (xi * xi);
        let r = a / b;
        let exact = 0.75 * ((3.0 - nu * nu) * (1.0 + r.powi(4)) + 4.0 * nu * r * r) / (1.0 + r * r).powi(2);
        eprintln!("a/b={r} ν={nu}: κ = {kappa} (closed form {exact})");
        assert!(rel(kappa, exact) < 5e-3, "κ = {kappa} vs {exact}");
        // cubic: the same κ at another amplitude
        let k2 = (force(0.3, &mut s) / (k_lin * h * 0.3) - 1.0) / 0.09;
        assert!(rel(k2, kappa) < 1e-9, "not a pure cubic: {k2} vs {kappa}");
    }
}

#[test]
fn rigid_level_torque_is_j0_omega_dot() {
    let p = Plate::new(&cfg(r#"{"level":"rigid","hub":{"R":0.25}}"#));
    let mut s = p.scratch();
    let o = p.outputs(&[], &[], 3.0, 1.7, &mut s);
    // J₀ of a rectangle about the in-plane axis through the root: ρ h b ((R+a)³ − R³)/3
    let c = &p.cfg;
    let j0 = c.material.rho * c.plate.h * c.plate.b * ((0.25 + c.plate.a).powi(3) - 0.25f64.powi(3)) / 3.0;
    assert!(rel(p.asm.j0, j0) < 1e-12, "J₀ {} vs {j0}", p.asm.j0);
    assert_eq!(o.tau_hub, p.asm.j0 * 1.7);
    assert_eq!(o.j_eff, p.asm.j0);
    assert_eq!(o.tau_state, 0.0);
    let _ = (Boundary::Ssss, Inplane::Fixed, Level::Rigid);
}

/// The `nonlinear` level's precomputed pair operators ([`Quadratic`]) give
/// the same accelerations as the point evaluation (condense + resultants at
/// the quadrature points), and they are used where they are cheaper.
#[test]
fn quadratic_membrane_equals_point_evaluation() {
    for json in [
        r#"{"level":"nonlinear"}"#,
        r#"{"level":"nonlinear","inplane":"immovable","modes":{"transverse":[2,3]}}"#,
        r#"{"level":"nonlinear","boundary":"cfff","modes":{"transverse":[3,2]},"hub":{"R":0.1,"theta":0.5},"plate":{"h":0.002}}"#,
    ] {
        let cfg = Config::from_json(json).unwrap();
        let fast = Plate::new(&cfg);
        assert!(fast.quad.is_some(), "{json}: pair operators not used");
        assert!(fast.quad.as_ref().unwrap().condensed.is_some(), "{json}: reduced pair operator not used");
        let mut mid = fast.clone();
        mid.quad.as_mut().unwrap().condensed = None;
        let mut slow = fast.clone();
        slow.quad = None;
        let n = fast.nd;
        let (mut sf, mut sm, mut ss) = (fast.scratch(), mid.scratch(), slow.scratch());
        let mut rnd = uniform(7);
        for trial in 0..5 {
            // up to several thicknesses: the von Kármán terms dominate
            let amp = cfg.plate.h * [0.01, 0.3, 1.0, 3.0, 10.0][trial];
            let q: Vec<f64> = (0..n).map(|i| amp * rnd() / (1.0 + i as f64)).collect();
            let qd: Vec<f64> = (0..n).map(|_| rnd()).collect();
            let (w, wd) = (20.0 * rnd(), 50.0 * rnd());
            let (mut af, mut am, mut asl) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            fast.accel(&q, &qd, w, wd, &mut sf, &mut af);
            mid.accel(&q, &qd, w, wd, &mut sm, &mut am);
            slow.accel(&q, &qd, w, wd, &mut ss, &mut asl);
            let scale = asl.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (what, a) in [("reduced", &af), ("pairs", &am)] {
                let d = a.iter().zip(&asl).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(d <= 1e-10 * scale, "{json} trial {trial} {what}: max diff {d:e} of {scale:e}");
            }
            // the membrane force alone (without the linear terms that
            // dominate q̈ at small amplitudes): reduced against pairs + points
            let n3 = fast.asm.n3;
            fast.quadratic_membrane_force(fast.quad.as_ref().unwrap(), &q[..n3], w, wd, &mut sf);
            mid.quadratic_membrane_force(mid.quad.as_ref().unwrap(), &q[..n3], w, wd, &mut sm);
            let scale = sm.f3.amax();
            let d = (&sf.f3 - &sm.f3).amax();
            assert!(scale > 0.0 && d <= 1e-9 * scale, "{json} trial {trial} membrane: max diff {d:e} of {scale:e}");
        }
    }
    // many transverse modes: the point evaluation is cheaper and stays
    let big = Plate::new(&Config::from_json(r#"{"level":"nonlinear","modes":{"transverse":[12,12]}}"#).unwrap());
    assert!(big.quad.is_none());
}

/// The nonlinear level's outputs through the condensed pair form (torque,
/// H, J in the reduced coordinates z = [q3; q_i q_j; ω²; ω̇], U_m = ½cᵀHc +
/// ½q_m0ᵀK q_m0) equal the point evaluation (condensation at the quadrature
/// points) up to round-off, from small amplitudes to ten thicknesses.
#[test]
fn condensed_outputs_equal_point_evaluation() {
    for json in [
        r#"{"level":"nonlinear"}"#,
        r#"{"level":"nonlinear","inplane":"immovable","modes":{"transverse":[2,3]},"hub":{"theta":0.4},"rotary_inertia":true}"#,
        r#"{"level":"nonlinear","boundary":"cfff","modes":{"transverse":[3,2]},"hub":{"R":0.1,"theta":0.5},"plate":{"h":0.002}}"#,
    ] {
        let cfg = Config::from_json(json).unwrap();
        let fast = Plate::new(&cfg);
        assert!(fast.red.is_some(), "{json}: reduced coordinates not built");
        let mut slow = fast.clone();
        slow.quad = None;
        slow.red = None;
        let n = fast.nd;
        let (mut sf, mut ss) = (fast.scratch(), slow.scratch());
        let mut rnd = uniform(11);
        for trial in 0..5 {
            let amp = cfg.plate.h * [0.01, 0.3, 1.0, 3.0, 10.0][trial];
            let q: Vec<f64> = (0..n).map(|i| amp * rnd() / (1.0 + i as f64)).collect();
            let qd: Vec<f64> = (0..n).map(|i| 300.0 * amp * rnd() / (1.0 + i as f64)).collect();
            let (w, wd) = (40.0 * rnd(), 50.0 * rnd());
            let a = fast.outputs(&q, &qd, w, wd, &mut sf);
            let b = slow.outputs(&q, &qd, w, wd, &mut ss);
            let pairs = [
                ("tau_hub", a.tau_hub, b.tau_hub, b.tau_hub.abs().max(b.j_eff * wd.abs())),
                // the 5-point stencil in ω̇ (step max(|ω̇|, 1)) loses ε·τ/step
                ("j_eff", a.j_eff, b.j_eff, b.j_eff.abs().max(b.tau_hub.abs() / wd.abs().max(1.0))),
                ("tau_state", a.tau_state, b.tau_state, b.tau_hub.abs().max(b.j_eff * wd.abs())),
                ("h_axis", a.h_axis, b.h_axis, b.h_axis.abs()),
                ("j_axis", a.j_axis, b.j_axis, b.j_axis.abs()),
                ("kinetic", a.kinetic, b.kinetic, b.kinetic.abs()),
                ("strain", a.strain, b.strain, b.strain.abs()),
                ("jacobi", a.jacobi, b.jacobi, b.kinetic.abs() + b.strain.abs() + b.jacobi.abs()),
            ];
            for (what, x, y, scale) in pairs {
                assert!(scale > 0.0 && (x - y).abs() <= 1e-9 * scale, "{json} trial {trial} {what}: {x:e} vs {y:e}");
            }
        }
    }
}

/// A state for the pair-form comparisons: transverse coordinates of
/// amplitude `amp` (m), in-plane ones of the order of the von Kármán
/// strains' response, rates of 300/s of each, hub rates up to 40 rad/s and
/// 50 rad/s².
fn random_state(
    cfg: &Config,
    n: usize,
    n3: usize,
    amp: f64,
    rnd: &mut impl FnMut() -> f64,
) -> (Vec<f64>, Vec<f64>, f64, f64) {
    let q: Vec<f64> =
        (0..n).map(|i| if i < n3 { amp * rnd() / (1.0 + i as f64) } else { amp * amp * rnd() / cfg.plate.a }).collect();
    let qd: Vec<f64> = (0..n).map(|i| 300.0 * q[i].abs() * rnd()).collect();
    let (w, wd) = (40.0 * rnd(), 50.0 * rnd());
    (q, qd, w, wd)
}

/// The largest difference of q̈ between `a` and `b` per block (transverse,
/// in-plane) is at most `tol` of the block's largest |q̈| of `b`.
fn assert_accel_close(what: &str, a: &[f64], b: &[f64], n3: usize, tol: f64) {
    let n = a.len();
    for (block, rows) in [("transverse", 0..n3), ("in-plane", n3..n)] {
        let scale = b[rows.clone()].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let d = rows.clone().fold(0.0f64, |m, i| m.max((a[i] - b[i]).abs()));
        assert!(d <= tol * scale && (scale > 0.0 || rows.is_empty()), "{what} {block} q̈: max diff {d:e} of {scale:e}");
    }
}

/// The full level's membrane on the pair products and q_m ([`FullPairs`])
/// gives the accelerations, the strain energy and every other output of the
/// point evaluation, up to round-off, from small amplitudes to ten
/// thicknesses; where it does not pay (many transverse modes) the point
/// evaluation stays.
#[test]
fn full_pairs_equal_point_evaluation() {
    for json in [
        r#"{"level":"full","modes":{"transverse":[2,2],"inplane":[4,4]}}"#,
        r#"{"level":"full","inplane":"immovable","modes":{"transverse":[2,3],"inplane":[5,4]},"hub":{"theta":0.4},"rotary_inertia":true}"#,
        r#"{"level":"full","boundary":"cfff","modes":{"transverse":[3,2],"inplane":[4,3]},"hub":{"R":0.1},"plate":{"h":0.002}}"#,
    ] {
        let cfg = Config::from_json(json).unwrap();
        let fast = Plate::new(&cfg);
        assert!(fast.fpairs.is_some(), "{json}: pair form not used");
        let mut slow = fast.clone();
        slow.fpairs = None;
        let (n, n3) = (fast.nd, fast.asm.n3);
        let (mut sf, mut ss) = (fast.scratch(), slow.scratch());
        let mut rnd = uniform(5);
        for trial in 0..5 {
            let amp = cfg.plate.h * [0.01, 0.3, 1.0, 3.0, 10.0][trial];
            let (q, qd, w, wd) = random_state(&cfg, n, n3, amp, &mut rnd);
            let (mut af, mut asl) = (vec![0.0; n], vec![0.0; n]);
            fast.accel(&q, &qd, w, wd, &mut sf, &mut af);
            slow.accel(&q, &qd, w, wd, &mut ss, &mut asl);
            assert_accel_close(&format!("{json} trial {trial}"), &af, &asl, n3, 1e-9);
            let a = fast.outputs(&q, &qd, w, wd, &mut sf);
            let b = slow.outputs(&q, &qd, w, wd, &mut ss);
            for (what, x, y) in
                [("strain", a.strain, b.strain), ("jacobi", a.jacobi, b.jacobi), ("tau_hub", a.tau_hub, b.tau_hub)]
            {
                let scale = b.strain.abs() + b.kinetic.abs() + y.abs();
                assert!((x - y).abs() <= 1e-9 * scale, "{json} trial {trial} {what}: {x:e} vs {y:e}");
            }
        }
    }
    let big =
        Plate::new(&Config::from_json(r#"{"level":"full","modes":{"transverse":[12,12],"inplane":[2,2]}}"#).unwrap());
    assert!(big.fpairs.is_none());
}

/// Each output group computed alone equals the same fields of the full
/// computation (bit for bit), and leaves the other fields NaN; at every level.
#[test]
fn output_groups_compute_only_what_is_asked() {
    use super::outputs::OutputGroups as G;
    for level in ["rigid", "linear", "stiffened", "nonlinear", "full"] {
        let c = cfg(&format!(
            r#"{{"level": "{level}", "boundary": "cfff", "inplane": "root", "modes": {{"transverse": [2, 2], "inplane": [2, 2]}}}}"#
        ));
        let p = Plate::new(&c);
        let nd = p.nd;
        let q: Vec<f64> = (0..nd).map(|i| c.plate.h * 0.5 / (1.0 + i as f64)).collect();
        let qd: Vec<f64> = (0..nd).map(|i| 0.2 * (i as f64 - 0.5)).collect();
        let mut s = p.scratch();
        let all = p.outputs(&q, &qd, 3.0, 1.5, &mut s);
        let fields = |o: &Outputs| {
            [o.w_probe, o.tau_hub, o.h_axis, o.j_axis, o.j_eff, o.tau_state, o.kinetic, o.strain, o.jacobi]
        };
        let full = fields(&all);
        assert!(full.iter().all(|v| v.is_finite()), "{level}: {all:?}");
        let groups = [(G::PROBE, 0..1), (G::TORQUE, 1..4), (G::J_EFF, 4..6), (G::ENERGIES, 6..9)];
        for (g, range) in groups.iter().cloned() {
            let o = fields(&p.outputs_in(&q, &qd, 3.0, 1.5, g, &mut s));
            for k in 0..9 {
                if range.contains(&k) {
                    assert_eq!(o[k].to_bits(), full[k].to_bits(), "{level} {g:?} field {k}");
                } else {
                    assert!(o[k].is_nan(), "{level} {g:?} field {k} computed: {}", o[k]);
                }
            }
        }
        let mut m = Outputs::NAN;
        for (g, _) in groups.iter().cloned() {
            m.merge(&p.outputs_in(&q, &qd, 3.0, 1.5, g, &mut s), g);
        }
        assert_eq!(fields(&m).map(f64::to_bits), full.map(f64::to_bits), "{level}: merged groups");
    }
}

/// The analytic J_eff of the stiffened level equals the 5-point stencil of
/// τ in ω̇ (exact for its cubic dependence) to round-off, with and without
/// Coriolis coupling (tilted axis, hub radius), at rest and spinning.
#[test]
fn stiffened_j_eff_is_the_stencil() {
    for json in [
        r#"{"level": "stiffened"}"#,
        r#"{"level": "stiffened", "boundary": "cfff", "inplane": "root", "hub": {"R": 0.2, "theta": 0.7}, "rotary_inertia": true, "modes": {"transverse": [3, 2]}}"#,
    ] {
        let c = cfg(json);
        let p = Plate::new(&c);
        let nd = p.nd;
        let mut s = p.scratch();
        for (k, (om, omd)) in [(0.0, 0.0), (3.0, 1.5), (-40.0, 250.0), (7.0, -3e3)].into_iter().enumerate() {
            let q: Vec<f64> = (0..nd)
                .map(|i| c.plate.h * (0.3 + 0.1 * k as f64) / (1.0 + i as f64) * if i % 2 == 0 { 1.0 } else { -1.0 })
                .collect();
            let qd: Vec<f64> = (0..nd).map(|i| 0.2 * (i as f64 - 1.0) * (1.0 + k as f64)).collect();
            let analytic = p.outputs_in(&q, &qd, om, omd, super::outputs::OutputGroups::J_EFF, &mut s).j_eff;
            let dw = f64::max(f64::abs(omd), 1.0);
            let t: Vec<f64> =
                [2.0, 1.0, -1.0, -2.0].iter().map(|m| p.torque(&q, &qd, om, omd + m * dw, &mut s).0).collect();
            let stencil = (-t[0] + 8.0 * t[1] - 8.0 * t[2] + t[3]) / (12.0 * dw);
            println!("{json} ω {om} ω̇ {omd}: J_eff {analytic:.12e} vs stencil {stencil:.12e}");
            assert!(
                (analytic - stencil).abs() < 1e-10 * p.asm.j0.max(analytic.abs()),
                "{json} ω {om} ω̇ {omd}: {analytic} vs {stencil}"
            );
            // and τ_state = τ − J_eff ω̇ with that J_eff
            let o = p.outputs(&q, &qd, om, omd, &mut s);
            assert_eq!(o.j_eff.to_bits(), analytic.to_bits());
            assert!((o.tau_state - (o.tau_hub - analytic * omd)).abs() <= 1e-12 * o.tau_hub.abs().max(1.0));
        }
    }
}

/// docs/model.md §5.11: the analytic tangent of the linear levels equals a
/// central difference of `accel` along a direction over (q, q̇, ω, ω̇) (q̈ is
/// quadratic in ω and linear in the rest: the difference is exact up to
/// round-off), with damping and a tilted axis with rotary inertia (Ĝ ≠ 0);
/// the other levels have none.
#[test]
fn accel_tangent_is_the_difference_of_accel() {
    for json in [
        r#"{"level":"linear","modes":{"transverse":[2,2]},"damping":{"alpha":0.5,"beta":1e-5}}"#,
        r#"{"level":"stiffened","modes":{"transverse":[2,2]},"rotary_inertia":true,"hub":{"theta":0.4}}"#,
    ] {
        let p = Plate::new(&cfg(json));
        let n = p.nd;
        let mut s = p.scratch();
        let q: Vec<f64> = (0..n).map(|i| 1e-4 * (1.0 + i as f64)).collect();
        let qd: Vec<f64> = (0..n).map(|i| 3e-3 * (0.5 - i as f64)).collect();
        let dq: Vec<f64> = (0..n).map(|i| 1e-3 * (i as f64 - 1.5)).collect();
        let dqd: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64 + 0.3)).collect();
        let (w, wd, dw, dwd) = (20.0, 7.0, 1.3, -2.0);
        let mut t = vec![0.0; n];
        assert!(p.accel_tangent(&q, &qd, w, wd, (&dq, &dqd, dw, dwd), &mut t));
        let e = 1e-3;
        let at = |sg: f64, s: &mut Scratch| {
            let qp: Vec<f64> = q.iter().zip(&dq).map(|(a, b)| a + sg * e * b).collect();
            let qdp: Vec<f64> = qd.iter().zip(&dqd).map(|(a, b)| a + sg * e * b).collect();
            let mut a = vec![0.0; n];
            p.accel(&qp, &qdp, w + sg * e * dw, wd + sg * e * dwd, s, &mut a);
            a
        };
        let (ap, am) = (at(1.0, &mut s), at(-1.0, &mut s));
        let scale = t.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(scale > 0.0);
        for i in 0..n {
            let fd = (ap[i] - am[i]) / (2.0 * e);
            assert!((t[i] - fd).abs() <= 1e-7 * scale, "{json} row {i}: tangent {} vs difference {fd}", t[i]);
        }
    }
    let p = Plate::new(&cfg(r#"{"level":"nonlinear","modes":{"transverse":[2,1]}}"#));
    let z = vec![0.0; p.nd];
    let mut out = vec![7.0; p.nd];
    assert!(!p.accel_tangent(&z, &z, 1.0, 0.0, (&z, &z, 1.0, 0.0), &mut out));
    assert_eq!(out, vec![7.0; p.nd]);
}

/// The model's operators skip the zeros of the plate's symmetries (the
/// paper plate: M⁻¹, K, C diagonal, H block diagonal over the pairs'
/// symmetry classes; at the level full also K_mm, r and G) and the step
/// loop's q̈ equals the dense products' to round-off, at both levels and on
/// a plate with a different symmetry (CFFF, one axis of symmetry).
#[test]
fn sparse_operators_equal_dense_products() {
    for json in [
        r#"{"level":"nonlinear"}"#,
        r#"{"level":"nonlinear","boundary":"cfff","modes":{"transverse":[3,3]},"hub":{"R":0.1,"theta":0.5},"plate":{"h":0.002},"damping":{"alpha":2.0,"beta":1e-5}}"#,
        r#"{"level":"full"}"#,
        r#"{"level":"full","boundary":"cfff","modes":{"transverse":[3,2],"inplane":[4,3]},"hub":{"R":0.1},"plate":{"h":0.002},"damping":{"beta":1e-6}}"#,
    ] {
        let cfg = Config::from_json(json).unwrap();
        let fast = Plate::new(&cfg);
        let mut slow = fast.clone();
        for m in [&mut slow.minv, &mut slow.gd, &mut slow.cd, &mut slow.kd, &mut slow.damp] {
            *m = m.dense_form();
        }
        let paper = cfg.boundary == Boundary::Ssss;
        assert!(!paper || (fast.minv.is_sparse() && fast.kd.is_sparse()), "{json}: M⁻¹ and K dense");
        if paper && fast.level == Level::Nonlinear {
            let n = fast.nd;
            assert_eq!(
                (fast.minv.stored(), fast.kd.stored(), fast.cd.stored()),
                (n, n, n),
                "{json}: M⁻¹, K, C not diagonal"
            );
        }
        if let Some(q) = slow.quad.as_mut() {
            let h = &mut q.condensed.as_mut().unwrap().h;
            let blocks = h.blocks().map_or(0, |b| b.len());
            assert!(
                h.is_sparse() && (!paper || blocks >= 4),
                "{json}: H dense or not block diagonal ({blocks} blocks)"
            );
            assert!(!paper || h.stored() * 10 < h.len() * 3, "{json}: H stores {} of {}", h.stored(), h.len());
            *h = h.dense_form();
        }
        if let Some(f) = slow.fpairs.as_mut() {
            // the products of one evaluation at the level full (K_b dense, K_mm through the pairs)
            let ops = [&fast.cd, &fast.gd, &fast.gd, &fast.minv, &f.kmm, &f.r, &f.r, &f.g];
            let kb = fast.asm.kb.len();
            let (stored, dense) = ops.iter().fold((kb, kb), |(s, d), m| (s + m.stored(), d + m.len()));
            assert!(!paper || stored * 20 < dense, "{json}: the products touch {stored} of {dense} entries");
            for m in [&mut f.r, &mut f.g, &mut f.kmm] {
                *m = m.dense_form();
            }
        }
        let (n, n3) = (fast.nd, fast.asm.n3);
        let (mut sf, mut ss) = (fast.scratch(), slow.scratch());
        let mut rnd = uniform(11);
        for trial in 0..4 {
            let amp = cfg.plate.h * [0.01, 0.3, 1.0, 5.0][trial];
            let (q, qd, w, wd) = random_state(&cfg, n, n3, amp, &mut rnd);
            let (mut af, mut asl) = (vec![0.0; n], vec![0.0; n]);
            fast.accel(&q, &qd, w, wd, &mut sf, &mut af);
            slow.accel(&q, &qd, w, wd, &mut ss, &mut asl);
            assert_accel_close(&format!("{json} trial {trial}"), &af, &asl, n3, 1e-12);
            // longer slices (the FMU's directional derivatives pass them):
            // their first nd entries, bit for bit, the rest of q̈ untouched
            let (ql, qdl) = ([&q[..], &[1.0; 3]].concat(), [&qd[..], &[2.0; 5]].concat());
            let mut al = vec![7.0; n + 4];
            fast.accel(&ql, &qdl, w, wd, &mut sf, &mut al);
            assert_eq!((&al[..n], &al[n..]), (&af[..], &[7.0; 4][..]), "{json}: longer slices");
            slow.accel(&ql, &qdl, w, wd, &mut ss, &mut al);
            assert_eq!(&al[..n], &asl[..], "{json}: longer slices, dense products");
        }
    }
}

//! Exponential Runge–Kutta integrator for second-order systems
//! `M q̈ + K q = F(t, q, q̇)`, y = [q; q̇], with M and K constant and
//! symmetric, M positive definite, K positive semi-definite
//! ([`OdeSystem::second_order`]): the plate at the level full, whose
//! in-plane modes (up to 3.6e5 rad/s on the paper plate) bound every
//! explicit method's step while everything they do is driven by the slow
//! transverse motion.
//!
//! **Split.** In the modes of (K, M) (computed once: ΦᵀMΦ = I,
//! ΦᵀKΦ = diag(ω²), q = Φη) the system is a set of oscillators driven by
//! the remainder, `η̈_i + c_i η̇_i + ω_i² η_i = g_i`, `g = Φᵀ F`,
//! F = M q̈ + D q̇ + K q ([`OdeSystem::second_order_force`], computed
//! without the stiffness and the damping): the hub's centrifugal, Euler and
//! Coriolis terms, the von Kármán forces. D = α M + β K is the system's
//! Rayleigh damping ([`OdeSystem::second_order_damping`], read at every
//! call: it is tunable), diagonal in the modes, c_i = α + β ω_i² (1/s,
//! = 2ζ_i ω_i). The oscillators are propagated exactly with their damping,
//! so the step is bounded neither by the stiff periods nor by the stiff
//! modes' damping (β ω² = 1.3e5 1/s on the paper plate's fastest in-plane
//! mode at β = 1e-6 s); only g is approximated.
//!
//! **φ-functions of an oscillator.** For z = (η_i, η̇_i) the linear part is
//! `Z = h [[0, 1], [−ω², −c]]`, so every function of it is
//! `f(Z) = α I + β Z`. Undamped, Z² = −θ² I, θ = ωh, and `α = Re f(iθ)`,
//! `β = Im f(iθ)/θ` (`β = f′(0)` at θ = 0). Damped, with Z's roots λ
//! (a pair μ ± iν, two real roots, or a double root within 1e-5 of each
//! other), β is the divided difference of f over the roots (Im f(λ)/ν for
//! a pair, f′ at a double root) and α = f(λ) − βλ (these α, β are not the
//! Rayleigh coefficients). The φ_k(z) come from φ_5's series and
//! φ_k = 1/k! + z φ_{k+1} for |z| < 1, else from φ_0 = e^z and
//! φ_{k+1} = (φ_k − 1/k!)/z. A step length's coefficients cost O(n); step
//! lengths are quantized (16 per octave, lengthened only by 25 % or more)
//! and the coefficients of the last 16 kept, so a run of steps shares them.
//!
//! **Method.** The five-stage exponential Runge–Kutta method of stiff
//! order four of Hochbruck & Ostermann (SIAM J. Numer. Anal. 43, 2005,
//! eq. 5.8), nodes c = (0, ½, ½, 1, ½), φ_{k,j} = φ_k(c_j Z), G_i the
//! remainder at stage i (in the velocity rows only):
//!
//! ```text
//! U2 = e^{Z/2} z + h ½φ_{1,2} G1
//! U3 = e^{Z/2} z + h [(½φ_{1,3} − φ_{2,3}) G1 + φ_{2,3} G2]
//! U4 = e^Z z + h [(φ_1 − 2φ_2) G1 + φ_2 (G2 + G3)]
//! U5 = e^{Z/2} z + h [a51 G1 + a52 (G2 + G3) + a54 G4]
//!     a52 = ½φ_{2,5} − φ_3 + ¼φ_2 − ½φ_{3,5},  a54 = ¼φ_{2,5} − a52,  a51 = ½φ_{1,5} − 2a52 − a54
//! z1 = e^Z z + h [(φ_1 − 3φ_2 + 4φ_3) G1 + (−φ_2 + 4φ_3) G4 + (4φ_2 − 8φ_3) G5]
//! ```
//!
//! **Error estimate.** Up to three parts, as weighted RMS norms of their
//! physical components (Φ applied), added: (i) the stage errors,
//! `h (2φ_2 − 4φ_3)(2G5 − G2 − G3)`, the difference to the embedded
//! stiff-order-3 solution with weights (φ_1 − 3φ_2 + 4φ_3, 2φ_2 − 4φ_3,
//! 2φ_2 − 4φ_3, −φ_2 + 4φ_3, 0); (ii) the quadrature error of the
//! remainder's time variation, to which (i) is blind: the method
//! integrates quadratics in time exactly and misses the cubic part d σ³ of
//! G(t + σh) by `h (6φ_4 + ½φ_2 − 3φ_3) d`, d = 6G1 + 2hG′ − 8G5 + 2G6,
//! with G6 the remainder at the new solution (the next step's G1). hG′ is
//! that of the cubic through the previous step's G1, G1, G5 and G6; on the
//! first step of a call (no history: the inputs may have changed) a
//! forward difference of the remainder along the flow (one evaluation).
//! (iii) The same for the quartic part e σ⁴, `h (24φ_5 + ¾φ_2 − 3½φ_3) e`,
//! e the fourth divided difference through the G1 of the two previous
//! steps, G1, G5 and G6 (from the third step of a call on). For a slow
//! mode (θ → 0) the weight of (ii) vanishes (the nodes integrate cubics
//! exactly) and (iii) is Simpson's −1/120: it is what sees a remainder
//! that oscillates within the step, as a ringing membrane makes the
//! transverse one do. (ii) and (iii) decay like 1/θ² for stiff modes and
//! are largest for modes with θ ≈ 1, which is what bounds the step on the
//! plate (the lowest in-plane modes). PI step control with the estimate
//! taken as O(h⁴).
//!
//! **Resolved modes.** The modes of the coordinates the system does not
//! mark [`OdeSystem::stepped_over`] (on the plate: all but the in-plane ones
//! of the level full) keep θ ≤ 1: a remainder oscillating with a mode the
//! step skips would be aliased in G1, G5, G6 and the estimate blind to it.
//! At the level full this bound (1/13900 s on the paper plate) lies above
//! the steps the estimate allows; at the other levels every mode is
//! resolved, and `cexp`, not exprk, is the method that steps over them.
//!
//! **Ringing.** Where the stepped-over modes may ring
//! ([`OdeSystem::stepped_over_may_ring`]: the plate's membrane released or
//! kicked out of its balance), the remainder of the resolved modes
//! oscillates with the ringing; stepped over at θ of order one and more,
//! every sample of it lies at σ = 0, ½ or 1 of some step, and the estimate
//! misses the error of that oscillation. The slowest stepped-over mode,
//! which carries most of the ringing, is then resolved too (θ ≤ 1); the
//! faster ones stay stepped over. On the paper plate this matters only
//! where few transverse modes hold the step: with one transverse mode and
//! 10 × 10 in-plane functions per field, the paper's spin-up from
//! q[1] = 0.1 h (`docs/bench/nonlinear.md` (e)), the error at rtol 1e-4
//! over 0.05 s is 1.6e-6 in 1311 steps (2.6e-3 in 638 with the slowest
//! mode stepped over). With the paper's 3 × 3 transverse modes the
//! slowest in-plane mode's bound (1/26000 s) is shorter than theirs
//! (1/13900 s), and the estimate keeps the steps shorter than both from
//! rtol 1e-3 down (20 µs on average over the first 20 ms).
//! Resolved or not, a ringing membrane keeps the remainder oscillating
//! within the steps, and the local errors, each within the tolerance,
//! add up over the steps. With 1 × 1 transverse and 2 × 2 in-plane
//! functions per field at 0.1 h (ωh ≈ 0.7 for the fastest in-plane mode
//! at the average step), the error over 0.1 s at rtol 1e-8 is 6.8e-7
//! from the given start and 5.9e-12 from the membrane's balance
//! (`docs/bench/nonlinear.md` (e), against DOP853's 2.9e-11 and
//! 1.0e-12).
//!
//! **Dense output.** The exact flow of the oscillators under the cubic
//! in time through G1, hG′, G5 (σ = ½) and G6 (σ = 1):
//! `z(θh) = e^{θZ} z + θh Σ_k a_k k! θ^k φ_{k+1}(θZ)`.
//!
//! **Cost.** A step: five evaluations of F (stages 2–5, G6; six on a
//! call's first step), per evaluation one pass over Φ for q and q̇
//! together and one product with Φᵀ, and one pass over Φ per part of the
//! estimate. Φ is block diagonal ([`Modal`]), so a product costs Σ n_b²,
//! not n² (the paper plate at the level full: 9 + 4 · 50²). The
//! coefficients of a step length (two φ-sets per mode) are computed when
//! no slot of [`CoefCache`] holds them.
//! The first call after construction or `reset` computes the modes (a Cholesky factor and a
//! symmetric eigen-decomposition, O(n³)); nothing is allocated after it.
//!
//! Co-simulation behaviour as [`super::ExplicitRk`]: the last step of a
//! call lands on t_end and the unshortened proposal is kept; on error the
//! state is rolled back to the start of the call.

// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::dense;
use super::rk_common::{accept_step, on_grid, reject_step, report_step, wrms_norm, Controller, Observer, ERR_OLD_MIN};
use super::state::{guarded_call, Rollback, SavedErk, SavedIntegrator, StepState};
use super::{IntegrationError, Integrator, Observations, OdeSystem, Tolerances};
use crate::sparsity::components;
use nalgebra::{Complex, DMatrix};

/// The largest ωh of a resolved mode ([`OdeSystem::stepped_over`]).
const THETA_RESOLVED: f64 = 1.0;

/// h / (difference-quotient step) of the derivative hG′(t) (a power of two).
const DQ_RATIO: f64 = 1024.0;

/// The functions of Z a step needs, as linear combinations of φ_k(cZ):
/// `(coefficient, k, c)` terms. Index constants below name them.
const FUNCTIONS: [&[(f64, usize, f64)]; 16] = [
    &[(1.0, 0, 1.0)],                                                                 // E1 = e^Z
    &[(1.0, 0, 0.5)],                                                                 // E2 = e^{Z/2}
    &[(0.5, 1, 0.5)],                                                                 // S2
    &[(0.5, 1, 0.5), (-1.0, 2, 0.5)],                                                 // S3A
    &[(1.0, 2, 0.5)],                                                                 // S3B
    &[(1.0, 1, 1.0), (-2.0, 2, 1.0)],                                                 // S4A
    &[(1.0, 2, 1.0)],                                                                 // S4B
    &[(0.5, 1, 0.5), (-0.75, 2, 0.5), (1.0, 3, 1.0), (-0.25, 2, 1.0), (0.5, 3, 0.5)], // A51
    &[(0.5, 2, 0.5), (-1.0, 3, 1.0), (0.25, 2, 1.0), (-0.5, 3, 0.5)],                 // A52
    &[(-0.25, 2, 0.5), (1.0, 3, 1.0), (-0.25, 2, 1.0), (0.5, 3, 0.5)],                // A54
    &[(1.0, 1, 1.0), (-3.0, 2, 1.0), (4.0, 3, 1.0)],                                  // B1
    &[(-1.0, 2, 1.0), (4.0, 3, 1.0)],                                                 // B4
    &[(4.0, 2, 1.0), (-8.0, 3, 1.0)],                                                 // B5
    &[(2.0, 2, 1.0), (-4.0, 3, 1.0)],                                                 // WJ
    &[(6.0, 4, 1.0), (0.5, 2, 1.0), (-3.0, 3, 1.0)],                                  // WQ
    &[(24.0, 5, 1.0), (0.75, 2, 1.0), (-3.5, 3, 1.0)],                                // W4
];
const E1: usize = 0;
const E2: usize = 1;
const S2: usize = 2;
const S3A: usize = 3;
const S3B: usize = 4;
const S4A: usize = 5;
const S4B: usize = 6;
const A51: usize = 7;
const A52: usize = 8;
const A54: usize = 9;
const B1: usize = 10;
const B4: usize = 11;
const B5: usize = 12;
const WJ: usize = 13;
const WQ: usize = 14;
const W4: usize = 15;
const NF: usize = FUNCTIONS.len();

fn factorial(k: usize) -> f64 {
    (1..=k).map(|i| i as f64).product()
}

/// h with its mantissa cut to 4 bits: 16 lengths per octave, ≤ 6.25 %
/// below h (exact in the bits, the same on every machine).
fn quantized(h: f64) -> f64 {
    f64::from_bits(h.to_bits() & !((1u64 << 48) - 1))
}

/// The next step length after `current` for the controller's `proposal`:
/// shorter at once, longer only by 25 % or more, quantized, so that runs
/// of steps share one set of coefficients.
fn next_length(current: f64, proposal: f64) -> f64 {
    if proposal < current || proposal >= 1.25 * current {
        quantized(proposal)
    } else {
        current
    }
}

/// φ_0..φ_5 at z = iθ (θ ≥ 0), by [`phis_at`].
fn phis(theta: f64) -> [Complex<f64>; 6] {
    phis_at(Complex::new(0.0, theta))
}

/// φ_0..φ_5 at a complex z: for |z| < 1 φ_5 from its series and the
/// others by φ_k = 1/k! + z φ_{k+1} (no cancellation), else from
/// φ_0 = e^z and φ_{k+1} = (φ_k − 1/k!)/z.
fn phis_at(z: Complex<f64>) -> [Complex<f64>; 6] {
    let mut p = [Complex::new(0.0, 0.0); 6];
    if z.norm() < 1.0 {
        // Σ_j z^j / (j + 5)!, 20 terms: the tail is below 1e-24
        let mut term = Complex::new(1.0 / factorial(5), 0.0);
        let mut s = term;
        for j in 1..20 {
            term = term * z / (j + 5) as f64;
            s += term;
        }
        p[5] = s;
        for k in (0..5).rev() {
            p[k] = z * p[k + 1] + 1.0 / factorial(k);
        }
    } else {
        p[0] = z.exp();
        for k in 0..5 {
            p[k + 1] = (p[k] - 1.0 / factorial(k)) / z;
        }
    }
    p
}

/// φ_0′..φ_5′ at a real z: for |z| < 1 from the series
/// φ_k′(z) = Σ_j (j + 1) z^j / (j + 1 + k)!, else from φ_0′ = e^z and
/// z φ_k′ = φ_{k−1} − k φ_k.
fn phi_slopes_at(z: f64) -> [f64; 6] {
    let mut d = [0.0; 6];
    if z.abs() < 1.0 {
        for (k, dk) in d.iter_mut().enumerate() {
            let (mut zj, mut s) = (1.0, 0.0);
            for j in 0..20 {
                s += (j + 1) as f64 * zj / factorial(j + 1 + k);
                zj *= z;
            }
            *dk = s;
        }
    } else {
        let p = phis_at(Complex::new(z, 0.0));
        d[0] = p[0].re;
        for k in 1..6 {
            d[k] = (p[k - 1].re - k as f64 * p[k].re) / z;
        }
    }
    d
}

/// The eigenvalues of Z = h [[0, 1], [−ω², −c]] for θ = ωh and γ = ch
/// (a damped oscillator): a pair μ ± iν, two real roots, or one double
/// root where they lie within 1e-5 of each other (relative).
#[derive(Clone, Copy)]
enum Roots {
    Pair(f64, f64),
    Real(f64, f64),
    Double(f64),
}

fn roots(theta: f64, gamma: f64) -> Roots {
    let mu = -0.5 * gamma;
    let disc = mu * mu - theta * theta;
    let sep = disc.abs().sqrt();
    if sep <= 1e-5 * (mu.abs() + sep) {
        Roots::Double(mu)
    } else if disc < 0.0 {
        Roots::Pair(mu, sep)
    } else {
        Roots::Real(mu + sep, mu - sep)
    }
}

impl Roots {
    /// The roots of c Z.
    fn scaled(self, c: f64) -> Roots {
        match self {
            Roots::Pair(mu, nu) => Roots::Pair(c * mu, c * nu),
            Roots::Real(l1, l2) => Roots::Real(c * l1, c * l2),
            Roots::Double(mu) => Roots::Double(c * mu),
        }
    }
}

/// (α, β) with φ_k(Z) = α I + β Z, k = 0..5, for Z of [`roots`]: from φ_k
/// at the roots (β their divided difference: Im φ_k(λ)/ν for a pair), or
/// φ_k and φ_k′ at a double root; α = φ_k(λ) − βλ.
fn damped_phis(r: Roots) -> [[f64; 2]; 6] {
    match r {
        Roots::Pair(mu, nu) => phis_at(Complex::new(mu, nu)).map(|v| {
            let b = v.im / nu;
            [v.re - b * mu, b]
        }),
        Roots::Real(l1, l2) => {
            let (p1, p2) = (phis_at(Complex::new(l1, 0.0)), phis_at(Complex::new(l2, 0.0)));
            std::array::from_fn(|k| {
                let b = (p1[k].re - p2[k].re) / (l1 - l2);
                [p1[k].re - b * l1, b]
            })
        }
        Roots::Double(mu) => {
            let (p, d) = (phis_at(Complex::new(mu, 0.0)), phi_slopes_at(mu));
            std::array::from_fn(|k| [p[k].re - d[k] * mu, d[k]])
        }
    }
}

/// (α, β) of every function in [`FUNCTIONS`] for one oscillator of θ = ωh
/// and damping γ = ch (2ζω = c): f(Z) = α I + β Z, from [`damped_phis`] of
/// Z and Z/2 (φ_k(cZ) = α′ I + β′ c Z); the undamped ones by
/// [`coefficients`].
fn damped_coefficients(theta: f64, gamma: f64, out: &mut [[f64; 2]; NF]) {
    if gamma == 0.0 {
        return coefficients(theta, out);
    }
    let r = roots(theta, gamma);
    let (p1, ph) = (damped_phis(r), damped_phis(r.scaled(0.5)));
    for (f, o) in FUNCTIONS.iter().zip(out.iter_mut()) {
        *o = f.iter().fold([0.0, 0.0], |[a, b], &(w, k, c)| {
            let [ak, bk] = if c == 1.0 { p1[k] } else { ph[k] };
            [a + w * ak, b + w * c * bk]
        });
    }
}

/// (α, β) of every function in [`FUNCTIONS`] for one oscillator of
/// θ = ωh: f(Z) = α I + β Z.
fn coefficients(theta: f64, out: &mut [[f64; 2]; NF]) {
    let (p1, ph) = (phis(theta), phis(0.5 * theta));
    for (f, o) in FUNCTIONS.iter().zip(out.iter_mut()) {
        let mut v = Complex::new(0.0, 0.0);
        let mut d0 = 0.0;
        for &(a, k, c) in f.iter() {
            v += if c == 1.0 { p1[k] } else { ph[k] } * a;
            // d/dZ φ_k(cZ) at 0 = c / (k + 1)!
            d0 += a * c / factorial(k + 1);
        }
        *o = [v.re, if theta > 0.0 { v.im / theta } else { d0 }];
    }
}

/// The modes of (K, M) block by block: M and K are block diagonal in the
/// [`components`] of their patterns (on the plate: each transverse mode
/// alone, the in-plane functions in their parity classes), and each block
/// has its own modes, so Φ is block diagonal too and its products cost
/// Σ n_b² instead of n².
struct Modal {
    /// ω (rad/s), modal order: the blocks one after the other, each
    /// ascending.
    omega: Vec<f64>,
    blocks: Vec<Block>,
    /// Multiply-adds of one product with Φ or Φᵀ: Σ n_b².
    work: u64,
}

struct Block {
    /// The block's coordinates (physical indices) and its first modal index.
    idx: Vec<usize>,
    off: usize,
    /// Φ_b with Φ_bᵀ M_b Φ_b = I, Φ_bᵀ K_b Φ_b = diag(ω²), and Φ_bᵀ.
    phi: DMatrix<f64>,
    phit: DMatrix<f64>,
}

impl Modal {
    /// None if M is not positive definite, K not positive semi-definite,
    /// or a value is not finite.
    /// With the largest block's length (the products' scratch), the
    /// highest frequency of the blocks that hold a coordinate not
    /// `stepped_over` (rad/s; 0 if none) and the lowest positive one of the
    /// other blocks (rad/s; infinite if none).
    fn new(
        m: &DMatrix<f64>,
        k: &DMatrix<f64>,
        stepped_over: &dyn Fn(usize) -> bool,
    ) -> Option<(Modal, usize, f64, f64)> {
        let ms = (m + m.transpose()) * 0.5;
        let ks = (k + k.transpose()) * 0.5;
        let (mut omega, mut blocks) = (Vec::new(), Vec::new());
        let mut omega_resolved: f64 = 0.0;
        let mut omega_stepped = f64::INFINITY;
        for idx in components(&[&ms, &ks]) {
            let mb = ms.select_rows(&idx).select_columns(&idx);
            let kb = ks.select_rows(&idx).select_columns(&idx);
            let l = mb.cholesky()?.l();
            // A = L⁻¹ K L⁻ᵀ
            let lk = l.solve_lower_triangular(&kb)?;
            let a = l.solve_lower_triangular(&lk.transpose())?;
            let a = (&a + a.transpose()) * 0.5;
            let eig = a.symmetric_eigen();
            let mut order: Vec<usize> = (0..idx.len()).collect();
            order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
            let off = omega.len();
            let lam_scale = eig.eigenvalues.amax();
            for &i in &order {
                let lam = eig.eigenvalues[i];
                // K ≥ 0 up to round-off of the block's largest eigenvalue
                if !(lam >= -1e-12 * lam_scale) {
                    return None;
                }
                omega.push(lam.max(0.0).sqrt());
            }
            if idx.iter().any(|&i| !stepped_over(i)) {
                omega_resolved = omega[off..].iter().fold(omega_resolved, |a, &w| a.max(w));
            } else {
                omega_stepped = omega[off..].iter().filter(|&&w| w > 0.0).fold(omega_stepped, |a, &w| a.min(w));
            }
            let v = eig.eigenvectors.select_columns(&order);
            let phi = l.transpose().solve_upper_triangular(&v)?;
            let phit = phi.transpose();
            blocks.push(Block { idx, off, phi, phit });
        }
        let finite = omega.iter().all(|w| w.is_finite()) && blocks.iter().all(|b| b.phi.iter().all(|v| v.is_finite()));
        let len = blocks.iter().map(|b| b.idx.len()).max().unwrap_or(0);
        let work = blocks.iter().map(|b| (b.idx.len() * b.idx.len()) as u64).sum();
        finite.then_some((Modal { omega, blocks, work }, len, omega_resolved, omega_stepped))
    }

    /// q = Φ η and qd = Φ η̇ in one pass over each block (`tmp` of twice the
    /// largest block's length).
    fn to_physical2(&self, q: &mut [f64], qd: &mut [f64], eta: &[f64], etad: &[f64], tmp: &mut [f64]) {
        let half = tmp.len() / 2;
        let (t1, t2) = tmp.split_at_mut(half);
        for b in &self.blocks {
            let nb = b.idx.len();
            let (u, v) = (&mut t1[..nb], &mut t2[..nb]);
            dense::gemv2_slice(u, v, &b.phi, &eta[b.off..b.off + nb], &etad[b.off..b.off + nb]);
            for ((&i, &a), &c) in b.idx.iter().zip(u.iter()).zip(v.iter()) {
                q[i] = a;
                qd[i] = c;
            }
        }
    }

    /// η = Φᵀ f (`tmp` of the largest block's length at least).
    fn to_modal(&self, eta: &mut [f64], f: &[f64], tmp: &mut [f64]) {
        for b in &self.blocks {
            let nb = b.idx.len();
            let t = &mut tmp[..nb];
            for (v, &i) in t.iter_mut().zip(&b.idx) {
                *v = f[i];
            }
            dense::gemv_slice(&mut eta[b.off..b.off + nb], &b.phit, t);
        }
    }
}

/// Step lengths whose coefficients are kept. The controller's lengths
/// cycle: it shortens at once and lengthens only by 25 % or more, so a run
/// of steps walks down the quanta one at a time and jumps back up; on the
/// paper plate at the level full at rtol 1e-8 the cycle spans about a dozen
/// quanta, and a call's landing step has a length of its own.
const COEF_SLOTS: usize = 16;

/// The coefficients of the last [`COEF_SLOTS`] step lengths, one slot of n
/// modes each (allocated at construction), the least recently used one
/// recomputed on a miss.
struct CoefCache {
    n: usize,
    /// Each slot's step length (0: empty) and when it was last selected.
    h: [f64; COEF_SLOTS],
    used: [u64; COEF_SLOTS],
    clock: u64,
    /// Slots filled since construction.
    fills: u64,
    cur: usize,
    data: Vec<[[f64; 2]; NF]>,
}

impl CoefCache {
    fn new(n: usize) -> Self {
        CoefCache {
            n,
            h: [0.0; COEF_SLOTS],
            used: [0; COEF_SLOTS],
            clock: 0,
            fills: 0,
            cur: 0,
            data: vec![[[0.0; 2]; NF]; n * COEF_SLOTS],
        }
    }

    fn clear(&mut self) {
        self.h = [0.0; COEF_SLOTS];
    }

    /// Makes the slot of length h current: None if it is held, else the
    /// slot to fill (marked as h's; [`CoefCache::clear`] if filling fails).
    fn select(&mut self, h: f64) -> Option<&mut [[[f64; 2]; NF]]> {
        self.clock += 1;
        if let Some(k) = self.h.iter().position(|&x| x == h && h > 0.0) {
            self.cur = k;
            self.used[k] = self.clock;
            return None;
        }
        let k = (0..COEF_SLOTS).min_by_key(|&k| if self.h[k] == 0.0 { 0 } else { self.used[k] }).unwrap_or(0);
        self.h[k] = h;
        self.used[k] = self.clock;
        self.cur = k;
        self.fills += 1;
        Some(&mut self.data[k * self.n..(k + 1) * self.n])
    }

    fn current(&self) -> &[[[f64; 2]; NF]] {
        &self.data[self.cur * self.n..(self.cur + 1) * self.n]
    }
}

/// Start and length of the step whose flow the observations inside it
/// are taken from (its modal start state is kept in `ex`, `ev`, its
/// remainder's cubic in `cubic`).
struct DenseStep {
    t0: f64,
    h: f64,
}

pub struct ExpRk {
    state: StepState,
    ctrl: Controller,
    err_old: f64,
    /// Modal dimension n (= dim / 2) and the modes; loaded at the first call.
    n: usize,
    loaded: bool,
    modal: Modal,
    omega2: Vec<f64>,
    /// The system's Rayleigh damping (α, β) and each mode's c = α + β ω²
    /// (1/s, = 2ζω): applied exactly with the oscillators.
    rayleigh: (f64, f64),
    damp: Vec<f64>,
    /// Scratch of the products with Φ.
    tmp: Vec<f64>,
    /// The longest step: ωh ≤ [`THETA_RESOLVED`] for every resolved mode
    /// (and the slowest stepped-over one where they may ring).
    h_cap: f64,
    /// The coefficients of the step lengths last used.
    coef: CoefCache,
    /// Modal state (η, η̇) at t, the stage input, the new solution.
    x: Vec<f64>,
    v: Vec<f64>,
    ux: Vec<f64>,
    uv: Vec<f64>,
    x1: Vec<f64>,
    v1: Vec<f64>,
    /// e^Z z and e^{Z/2} z.
    ex: Vec<f64>,
    ev: Vec<f64>,
    hx: Vec<f64>,
    hv: Vec<f64>,
    /// Remainders G1..G6, hG′, G2 + G3 (modal, n each).
    g: [Vec<f64>; 8],
    /// Physical work: y (2n), F (n), the new y, the error vector.
    y: Vec<f64>,
    f: Vec<f64>,
    ynew: Vec<f64>,
    err: Vec<f64>,
    dense: DenseStep,
    /// The previous accepted step of this call: its length (0: none) and
    /// its G1 (the remainder at its start).
    prev_h: f64,
    prev_g: Vec<f64>,
    /// The step before it (length 0: none) and its G1.
    prev2_h: f64,
    prev2_g: Vec<f64>,
    /// The quartic part of the remainder in σ (modal), when two steps of
    /// history are at hand.
    e4: Vec<f64>,
    /// Dense output: the remainder's cubic in time a_0..a_3 (modal).
    cubic: [Vec<f64>; 4],
}

const G2: usize = 1;
const G3: usize = 2;
const G4: usize = 3;
const G5: usize = 4;
const G6: usize = 5;
const GD: usize = 6;
const G23: usize = 7;

impl ExpRk {
    /// Integrator for a system of dimension `dim` (even: y = [q; q̇]); state
    /// starts at t = 0, y = 0 (call [`Integrator::reset`]).
    pub fn new(dim: usize, tol: Tolerances) -> Self {
        let n = dim / 2;
        let z = || vec![0.0; n];
        ExpRk {
            state: StepState::new(dim, tol),
            ctrl: Controller { fac_max: 2.0, ..Controller::new(4.0, 0.04) },
            err_old: ERR_OLD_MIN,
            n,
            loaded: false,
            modal: Modal { omega: Vec::new(), blocks: Vec::new(), work: 0 },
            tmp: Vec::new(),
            h_cap: f64::INFINITY,
            omega2: Vec::new(),
            rayleigh: (0.0, 0.0),
            damp: vec![0.0; n],
            coef: CoefCache::new(n),
            x: z(),
            v: z(),
            ux: z(),
            uv: z(),
            x1: z(),
            v1: z(),
            ex: z(),
            ev: z(),
            hx: z(),
            hv: z(),
            g: [z(), z(), z(), z(), z(), z(), z(), z()],
            y: vec![0.0; dim],
            f: z(),
            ynew: vec![0.0; dim],
            err: vec![0.0; dim],
            dense: DenseStep { t0: 0.0, h: 0.0 },
            prev_h: 0.0,
            prev_g: z(),
            prev2_h: 0.0,
            prev2_g: z(),
            e4: z(),
            cubic: [z(), z(), z(), z()],
        }
    }

    /// The modal frequencies in use (rad/s; empty before the first call).
    pub fn frequencies(&self) -> &[f64] {
        &self.modal.omega
    }

    fn load(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError> {
        if self.loaded {
            return Ok(());
        }
        let n = self.n;
        let bad = |m: &str| Err(IntegrationError::BadArgument(format!("exprk: {m}")));
        if 2 * n != self.state.dim() {
            return bad("the system's dimension is odd (it needs y = [q; q̇])");
        }
        let Some((m, k)) = sys.second_order() else {
            return bad("the system is not of the form M q̈ + K q = F(t, q, q̇)");
        };
        if m.shape() != (n, n) || k.shape() != (n, n) {
            return bad("M and K must be n × n with dim = 2n");
        }
        let stepped: Vec<bool> = (0..n).map(|i| sys.stepped_over(i)).collect();
        let Some((modal, len, w_res, w_stepped)) = Modal::new(m, k, &|i| stepped[i]) else {
            return bad("M must be symmetric positive definite and K positive semi-definite, with finite values");
        };
        // the slowest stepped-over mode joins the resolved ones where the
        // stepped-over modes may ring
        let w_res = if sys.stepped_over_may_ring() && w_stepped.is_finite() { w_res.max(w_stepped) } else { w_res };
        self.h_cap = if w_res > 0.0 { quantized(THETA_RESOLVED / w_res) } else { f64::INFINITY };
        self.omega2 = modal.omega.iter().map(|w| w * w).collect();
        self.modal = modal;
        self.set_damping(sys.second_order_damping());
        self.tmp = vec![0.0; 2 * len];
        self.loaded = true;
        self.coef.clear();
        Ok(())
    }

    /// Take the system's Rayleigh damping if it changed (a tunable
    /// parameter).
    fn sync_damping(&mut self, sys: &dyn OdeSystem) {
        let r = sys.second_order_damping();
        if r != self.rayleigh {
            self.set_damping(r);
        }
    }

    /// Rayleigh damping (α, β): each mode's c = α + β ω², the coefficients
    /// dropped.
    fn set_damping(&mut self, r: (f64, f64)) {
        self.rayleigh = r;
        for (c, w2) in self.damp.iter_mut().zip(&self.omega2) {
            *c = r.0 + r.1 * w2;
        }
        self.coef.clear();
    }

    /// The coefficients of step length h current in `coef`: kept, else
    /// computed into the least recently used slot.
    fn set_coefficients(&mut self, h: f64) -> Result<(), IntegrationError> {
        let Some(slot) = self.coef.select(h) else {
            return Ok(());
        };
        for ((w, d), c) in self.modal.omega.iter().zip(&self.damp).zip(slot.iter_mut()) {
            damped_coefficients(w * h, d * h, c);
        }
        if !slot.iter().flatten().flatten().all(|v| v.is_finite()) {
            self.coef.clear();
            return Err(IntegrationError::NonFiniteStep { t: self.state.t, h });
        }
        Ok(())
    }

    /// The modal remainder g = Φᵀ F at (t, η, η̇) into `out`; the physical
    /// y = [Φη; Φη̇] is left in `y`.
    #[allow(clippy::too_many_arguments)]
    fn remainder(
        sys: &mut dyn OdeSystem,
        stats: &mut super::Stats,
        modal: &Modal,
        tmp: &mut [f64],
        y: &mut [f64],
        f: &mut [f64],
        t: f64,
        x: &[f64],
        v: &[f64],
        out: &mut [f64],
    ) -> Result<(), IntegrationError> {
        let n = x.len();
        let (q, qd) = y.split_at_mut(n);
        modal.to_physical2(q, qd, x, v, tmp);
        sys.second_order_force(t, y, f);
        stats.rhs_evaluations += 1;
        stats.modal_products += 3 * modal.work;
        if !f.iter().all(|v| v.is_finite()) {
            return Err(IntegrationError::NonFinite { t });
        }
        modal.to_modal(out, f, tmp);
        Ok(())
    }

    /// One trial step of length h from (t, z) with G1 in place: z1, G6 and
    /// the physical ynew; returns the error norm.
    fn trial_step(&mut self, sys: &mut dyn OdeSystem, h: f64, t1: f64) -> Result<f64, IntegrationError> {
        self.set_coefficients(h)?;
        let n = self.n;
        let t = self.state.t;
        let tm = t + 0.5 * h;
        let h2 = h * h;
        let (c, w2, cd) = (self.coef.current(), &self.omega2, &self.damp);
        // f(Z) z = α z + β h (v, −ω² x − c v)
        let apply = |j: usize, x: &[f64], v: &[f64], ox: &mut [f64], ov: &mut [f64]| {
            for i in 0..n {
                let [a, b] = c[i][j];
                ox[i] = a * x[i] + b * h * v[i];
                ov[i] = a * v[i] - b * h * w2[i] * x[i] - b * h * cd[i] * v[i];
            }
        };
        apply(E1, &self.x, &self.v, &mut self.ex, &mut self.ev);
        apply(E2, &self.x, &self.v, &mut self.hx, &mut self.hv);
        // base + h Σ f_j(Z) [0; G]: x += h² β G, v += h (α − β h c) G
        let force = |base: (&[f64], &[f64]), terms: &[(usize, &[f64])], ox: &mut [f64], ov: &mut [f64]| {
            for i in 0..n {
                let (mut xi, mut vi) = (base.0[i], base.1[i]);
                for &(j, gj) in terms {
                    let [a, b] = c[i][j];
                    xi += h2 * b * gj[i];
                    vi += h * (a - b * h * cd[i]) * gj[i];
                }
                ox[i] = xi;
                ov[i] = vi;
            }
        };
        macro_rules! rem {
            ($t:expr, $x:expr, $v:expr, $k:expr) => {
                Self::remainder(
                    sys,
                    &mut self.state.stats,
                    &self.modal,
                    &mut self.tmp,
                    &mut self.y,
                    &mut self.f,
                    $t,
                    $x,
                    $v,
                    &mut self.g[$k],
                )?
            };
        }
        // hG′(t) by a forward difference of the remainder along the flow,
        // on the first step of a call (no history in it)
        if self.prev_h == 0.0 {
            let delta = h / DQ_RATIO;
            for i in 0..n {
                self.ux[i] = self.x[i] + delta * self.v[i];
                self.uv[i] = self.v[i] + delta * (self.g[0][i] - self.omega2[i] * self.x[i] - self.damp[i] * self.v[i]);
            }
            rem!(t + delta, &self.ux, &self.uv, GD);
            let (g1, rest) = self.g.split_at_mut(1);
            for (d, &a) in rest[GD - 1].iter_mut().zip(&g1[0]) {
                *d = (*d - a) * DQ_RATIO;
            }
        }
        // U2
        force((&self.hx, &self.hv), &[(S2, &self.g[0])], &mut self.ux, &mut self.uv);
        rem!(tm, &self.ux, &self.uv, G2);
        // U3
        force((&self.hx, &self.hv), &[(S3A, &self.g[0]), (S3B, &self.g[G2])], &mut self.ux, &mut self.uv);
        rem!(tm, &self.ux, &self.uv, G3);
        {
            let [_, a, b, .., s] = &mut self.g;
            for ((s, &a), &b) in s.iter_mut().zip(a.iter()).zip(b.iter()) {
                *s = a + b;
            }
        }
        // U4
        force((&self.ex, &self.ev), &[(S4A, &self.g[0]), (S4B, &self.g[G23])], &mut self.ux, &mut self.uv);
        rem!(t1, &self.ux, &self.uv, G4);
        // U5
        force(
            (&self.hx, &self.hv),
            &[(A51, &self.g[0]), (A52, &self.g[G23]), (A54, &self.g[G4])],
            &mut self.ux,
            &mut self.uv,
        );
        rem!(tm, &self.ux, &self.uv, G5);
        // z1 and G6 (the physical y1 stays in self.y)
        force(
            (&self.ex, &self.ev),
            &[(B1, &self.g[0]), (B4, &self.g[G4]), (B5, &self.g[G5])],
            &mut self.x1,
            &mut self.v1,
        );
        rem!(t1, &self.x1, &self.v1, G6);
        self.ynew.copy_from_slice(&self.y);
        if self.prev_h > 0.0 {
            // hG′(t) of the cubic in σ through the previous step's G1 (at
            // σ = −r), G1, G5 and G6: no evaluation, and no derivative of
            // the remainder's fast parts (the in-plane ringing), which a
            // difference quotient amplifies by ω h
            let r = self.prev_h / h;
            let g = &mut self.g;
            for i in 0..n {
                let (g0, g1, g5, g6) = (self.prev_g[i], g[0][i], g[G5][i], g[G6][i]);
                let f012 = 2.0 * (g6 - 2.0 * g5 + g1);
                let f01 = 2.0 * (g5 - g1);
                let fm0 = (g1 - g0) / r;
                let fm01 = (f01 - fm0) / (0.5 + r);
                let a3 = (f012 - fm01) / (1.0 + r);
                let p = g6 - g1 - a3;
                let q = g5 - g1 - 0.125 * a3;
                g[GD][i] = 4.0 * q - p;
            }
        }
        let quartic = self.prev_h > 0.0 && self.prev2_h > 0.0;
        if quartic {
            // the σ⁴ coefficient of the quartic through σ = −r1 − r2, −r1,
            // 0, ½, 1 (the fourth divided difference)
            let (r1, r2) = (self.prev_h / h, self.prev2_h / h);
            let s = [-(r1 + r2), -r1, 0.0, 0.5, 1.0];
            let g = &self.g;
            for i in 0..n {
                let mut d = [self.prev2_g[i], self.prev_g[i], g[0][i], g[G5][i], g[G6][i]];
                for k in 1..5 {
                    for j in (k..5).rev() {
                        d[j] = (d[j] - d[j - 1]) / (s[j] - s[j - k]);
                    }
                }
                self.e4[i] = d[4];
            }
        }
        // (i) h(2φ_2 − 4φ_3)(2G5 − G2 − G3), (ii) h(6φ_4 + ½φ_2 − 3φ_3) d
        let mut norm = 0.0;
        for part in [WJ, WQ, W4] {
            if part == W4 && !quartic {
                continue;
            }
            let g = &self.g;
            for i in 0..n {
                let s = match part {
                    WJ => 2.0 * g[G5][i] - g[G23][i],
                    WQ => 6.0 * g[0][i] + 2.0 * g[GD][i] - 8.0 * g[G5][i] + 2.0 * g[G6][i],
                    _ => self.e4[i],
                };
                let [a, b] = c[i][part];
                self.ux[i] = h2 * b * s;
                self.uv[i] = h * (a - b * h * self.damp[i]) * s;
            }
            let (eq, eqd) = self.err.split_at_mut(n);
            self.modal.to_physical2(eq, eqd, &self.ux, &self.uv, &mut self.tmp);
            self.state.stats.modal_products += 2 * self.modal.work;
            norm += wrms_norm(&self.state.tol, &self.err, &self.state.y, &self.ynew);
        }
        Ok(norm)
    }

    /// The modal state from y and the remainder there into G1.
    fn start(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError> {
        let n = self.n;
        // η = Φ⁻¹ q = ΦᵀM q (ΦᵀMΦ = I), η̇ likewise
        let Some((m, _)) = sys.second_order() else {
            return Err(IntegrationError::BadArgument("exprk: the system lost its second-order form".into()));
        };
        let (q, qd) = self.state.y.split_at(n);
        dense::gemv_slice(&mut self.f, m, q);
        self.modal.to_modal(&mut self.x, &self.f, &mut self.tmp);
        dense::gemv_slice(&mut self.f, m, qd);
        self.modal.to_modal(&mut self.v, &self.f, &mut self.tmp);
        self.state.stats.modal_products += 2 * self.modal.work;
        let t = self.state.t;
        Self::remainder(
            sys,
            &mut self.state.stats,
            &self.modal,
            &mut self.tmp,
            &mut self.y,
            &mut self.f,
            t,
            &self.x,
            &self.v,
            &mut self.g[0],
        )?;
        Ok(())
    }

    /// Dense-output coefficients of the accepted step (before the move).
    fn build_dense(&mut self, t0: f64, h: f64) {
        let g = &self.g;
        let [a0, a1, a2, a3] = &mut self.cubic;
        for i in 0..self.n {
            let (g1, gd, g5, g6) = (g[0][i], g[GD][i], g[G5][i], g[G6][i]);
            let big_a = g6 - g1 - gd;
            let big_b = g5 - g1 - 0.5 * gd;
            a0[i] = g1;
            a1[i] = gd;
            a2[i] = 8.0 * big_b - big_a;
            a3[i] = 2.0 * big_a - 8.0 * big_b;
        }
        self.dense = DenseStep { t0, h };
    }

    /// y(t) into `out` from the last accepted step's flow, started at its
    /// modal state (x0, v0); wx, wv are scratch.
    #[allow(clippy::too_many_arguments)]
    fn dense_eval(
        &self,
        x0: &[f64],
        v0: &[f64],
        t: f64,
        out: &mut [f64],
        wx: &mut [f64],
        wv: &mut [f64],
        tmp: &mut [f64],
    ) {
        let th = (t - self.dense.t0) / self.dense.h;
        let tau = th * self.dense.h;
        for i in 0..self.n {
            let (w, cd) = (self.modal.omega[i], self.damp[i]);
            // φ_k(τL) = α + β τL: undamped α = Re, β = Im/(ωτ)
            let (p, pd) = if cd == 0.0 {
                (phis(w * tau), None)
            } else {
                ([Complex::new(0.0, 0.0); 6], Some(damped_phis(roots(w * tau, cd * tau))))
            };
            let ab = |k: usize| {
                if let Some(pd) = &pd {
                    return (pd[k][0], pd[k][1]);
                }
                let v = p[k];
                let b = if w * tau > 0.0 { v.im / (w * tau) } else { 1.0 / factorial(k + 1) };
                (v.re, b)
            };
            let (a, b) = ab(0);
            let mut xi = a * x0[i] + b * tau * v0[i];
            let mut vi = a * v0[i] - b * tau * self.omega2[i] * x0[i] - b * tau * cd * v0[i];
            for k in 0..4 {
                let s = tau * factorial(k) * th.powi(k as i32) * self.cubic[k][i];
                let (a, b) = ab(k + 1);
                xi += s * b * tau;
                vi += s * (a - b * tau * cd);
            }
            wx[i] = xi;
            wv[i] = vi;
        }
        let (q, qd) = out.split_at_mut(self.n);
        self.modal.to_physical2(q, qd, wx, wv, tmp);
    }

    /// The step loop; on error the caller rolls back.
    fn run(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        mut obs: Observer<'_>,
    ) -> Result<(), IntegrationError> {
        self.load(sys)?;
        self.sync_damping(sys);
        // the inputs may have changed since the last call: G1 afresh, no
        // history of the remainder
        self.start(sys)?;
        self.prev_h = 0.0;
        self.prev2_h = 0.0;
        if self.state.h == 0.0 {
            // one radian of the slowest oscillator, or the whole interval
            let w0 = self.modal.omega.iter().copied().find(|&w| w > 0.0).unwrap_or(1.0);
            self.state.h = quantized(1.0 / w0).min(self.h_cap).min(t_end - self.state.t);
        }
        self.state.h = self.state.h.min(self.h_cap);
        let mut rejected = false;
        let mut n_steps = 0u64;
        loop {
            let (h, t_new, last) = self.state.next_step(t_end, n_steps, max_steps)?;
            let err = self.trial_step(sys, h, t_new)?;
            n_steps += 1;
            if err <= 1.0 {
                accept_step(&mut self.state, &self.ctrl, &mut self.err_old, (h, err, rejected, last), next_length);
                self.state.h = self.state.h.min(self.h_cap);
                let t0 = self.state.t;
                let observe_inside = obs.as_ref().is_some_and(|(g, _)| g.peek().is_some_and(|tk| tk < t_new));
                if observe_inside {
                    self.build_dense(t0, h);
                    // the step's start state for the flow, kept in ex/ev
                    self.ex.copy_from_slice(&self.x);
                    self.ev.copy_from_slice(&self.v);
                }
                std::mem::swap(&mut self.x, &mut self.x1);
                std::mem::swap(&mut self.v, &mut self.v1);
                std::mem::swap(&mut self.prev2_g, &mut self.prev_g);
                std::mem::swap(&mut self.prev_g, &mut self.g[0]);
                self.prev2_h = self.prev_h;
                self.prev_h = h;
                self.g.swap(0, G6);
                self.state.y.copy_from_slice(&self.ynew);
                self.state.t = t_new;
                if let Some((grid, observe)) = obs.as_mut() {
                    // the work vectors leave self so that the flow can borrow it
                    let (mut wx, mut wv) = (std::mem::take(&mut self.hx), std::mem::take(&mut self.hv));
                    let mut buf = std::mem::take(&mut self.err);
                    let mut tmp = std::mem::take(&mut self.tmp);
                    let me = &*self;
                    report_step(grid, t_new, last, &me.state.y, &mut buf, &mut **observe, |t, out| {
                        me.dense_eval(&me.ex, &me.ev, t, out, &mut wx, &mut wv, &mut tmp)
                    });
                    self.hx = wx;
                    self.hv = wv;
                    self.err = buf;
                    self.tmp = tmp;
                }
                if last {
                    return Ok(());
                }
                rejected = false;
            } else {
                rejected = true;
                reject_step(&mut self.state, &self.ctrl, h, err, quantized)?;
            }
        }
    }

    fn advance_impl(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        obs: Observer<'_>,
    ) -> Result<(), IntegrationError> {
        guarded_call(self, sys, t_end, |it, sys| it.run(sys, t_end, max_steps, obs))
    }
}

/// A failed call puts back the PI controller's memory (the modal state and
/// the remainder's history are rebuilt from y at the next call's start).
impl Rollback for ExpRk {
    type Own = f64;
    fn step_state(&mut self) -> &mut StepState {
        &mut self.state
    }
    fn save_own(&mut self) -> f64 {
        self.err_old
    }
    fn restore_own(&mut self, err_old: f64) {
        self.err_old = err_old;
    }
}

impl Integrator for ExpRk {
    fn state(&self) -> &StepState {
        &self.state
    }
    fn state_mut(&mut self) -> &mut StepState {
        &mut self.state
    }
    fn reset(&mut self, t0: f64, y0: &[f64]) {
        if y0.len() != self.state.dim() {
            *self = ExpRk::new(y0.len(), self.state.tol);
        }
        self.state.reset(t0, y0);
        self.err_old = ERR_OLD_MIN;
        self.loaded = false;
    }

    fn advance_to(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        obs: Option<Observations<'_>>,
    ) -> Result<(), IntegrationError> {
        on_grid(self.state.t, t_end, obs, |o| self.advance_impl(sys, t_end, max_steps, o))
    }

    fn save(&self) -> SavedIntegrator {
        SavedIntegrator::ExpRk(SavedErk { step: self.state.save_step(), err_old: self.err_old })
    }

    fn restore(&mut self, saved: &SavedIntegrator) -> Result<(), String> {
        let SavedIntegrator::ExpRk(s) = saved else {
            return Err(saved.wrong_method("ExpRk"));
        };
        s.step.check(self.state.dim())?;
        if !(s.err_old > 0.0) || !s.err_old.is_finite() {
            return Err(format!("saved integrator state has invalid error norm {}", s.err_old));
        }
        self.state.restore_step(&s.step);
        self.err_old = s.err_old;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrators::Dop853;

    /// Two oscillators, ω = 1 and 1000 rad/s (M = diag(1, 2)), the stiff one
    /// driven by the square of the slow one (quasi-statically q2 ≈ −¼ q1²),
    /// the slow one by a cubic, a damping, the stiff coordinate and a
    /// harmonic force: the shape of the plate's level full (in-plane modes
    /// driven by the transverse motion).
    struct StiffPair {
        m: DMatrix<f64>,
        k: DMatrix<f64>,
        /// The stiff coordinate's mode may be stepped over, and may ring
        /// ([`OdeSystem::stepped_over_may_ring`]).
        step_over: bool,
        rings: bool,
        /// f_2 = c2 q1² (N): with c2 = −K_22/4 the stiff coordinate's
        /// quasi-static value is −¼ q1².
        c2: f64,
        /// Rayleigh damping (α, β): in the rhs, left out of the remainder
        /// ([`OdeSystem::second_order_damping`]).
        rayleigh: (f64, f64),
    }

    impl StiffPair {
        fn new() -> Self {
            StiffPair {
                m: DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2.0]),
                k: DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2e6]),
                step_over: true,
                rings: false,
                c2: -5e5,
                rayleigh: (0.0, 0.0),
            }
        }

        /// The same with the stiff mode at ω rad/s.
        fn with_stiff_frequency(w: f64) -> Self {
            let k22 = 2.0 * w * w;
            StiffPair { k: DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, k22]), c2: -0.25 * k22, ..Self::new() }
        }
        fn force(&self, t: f64, y: &[f64], f: &mut [f64]) {
            f[0] = t.cos() - 0.5 * y[0].powi(3) - 0.1 * y[1] - 0.01 * y[2];
            f[1] = self.c2 * y[0] * y[0];
        }
    }

    impl OdeSystem for StiffPair {
        fn dim(&self) -> usize {
            4
        }
        fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
            let mut f = [0.0; 2];
            self.force(t, y, &mut f);
            d[0] = y[2];
            d[1] = y[3];
            let (a, b) = self.rayleigh;
            d[2] = f[0] - y[0] - (a + b) * y[2];
            d[3] = (f[1] - self.k[(1, 1)] * y[1] - (2.0 * a + b * self.k[(1, 1)]) * y[3]) / 2.0;
        }
        fn second_order(&self) -> Option<(&DMatrix<f64>, &DMatrix<f64>)> {
            Some((&self.m, &self.k))
        }
        fn second_order_force(&mut self, t: f64, y: &[f64], f: &mut [f64]) {
            self.force(t, y, f);
        }
        fn stepped_over(&self, i: usize) -> bool {
            self.step_over && i == 1
        }
        fn stepped_over_may_ring(&self) -> bool {
            self.rings
        }
        fn second_order_damping(&self) -> (f64, f64) {
            self.rayleigh
        }
    }

    /// The stiff coordinate at its quasi-static value −¼ q1².
    const Y0: [f64; 4] = [1.0, -0.25, 0.0, 0.0];

    fn run(it: &mut dyn Integrator, t_end: f64) -> Vec<f64> {
        it.reset(0.0, &Y0);
        it.advance(&mut StiffPair::new(), t_end, 10_000_000).unwrap();
        it.y().to_vec()
    }

    fn reference(t_end: f64) -> Vec<f64> {
        run(&mut Dop853::new(4, Tolerances { rtol: 1e-13, atol: 1e-16 }), t_end)
    }

    fn rel_err(a: &[f64], b: &[f64]) -> f64 {
        // each coordinate's displacement and rate relative to its own size
        (0..2).map(|i| (a[i] - b[i]).abs() / b[i].abs().max(0.1)).fold(0.0, f64::max)
    }

    #[test]
    fn agrees_with_dop853_in_the_modes_of_k_and_m() {
        let t_end = 10.0;
        let yref = reference(t_end);
        let tol = Tolerances { rtol: 1e-8, atol: 1e-12 };
        let mut ex = ExpRk::new(4, tol);
        let y = run(&mut ex, t_end);
        assert!(rel_err(&y, &yref) < 1e-6, "{y:?} vs {yref:?}");
        assert_eq!(ex.frequencies().len(), 2);
        assert!((ex.frequencies()[0] - 1.0).abs() < 1e-12 && (ex.frequencies()[1] - 1000.0).abs() < 1e-9);
    }

    /// Rayleigh damping applied with the oscillators: light (ζ = 0.005 on
    /// the 1000 rad/s mode, α on the slow one too), critical (a double
    /// root), overdamped (ζ = 1.5); each agrees with DOP853 on the damped
    /// right-hand side.
    #[test]
    fn rayleigh_damping_is_exact_in_every_regime() {
        let t_end = 10.0;
        for rayleigh in [(0.1, 1e-5), (0.0, 2e-3), (0.0, 3e-3)] {
            let e = against_dop853(&|it| {
                it.reset(0.0, &Y0);
                it.advance(&mut StiffPair { rayleigh, ..StiffPair::new() }, t_end, 10_000_000).unwrap();
            });
            assert!(e < 1e-6, "{rayleigh:?}: {e:e}");
        }
    }

    /// rel_err of exprk at rtol 1e-8 against DOP853 at 1e-13, each run by `go`.
    fn against_dop853(go: &dyn Fn(&mut dyn Integrator)) -> f64 {
        let mut dp = Dop853::new(4, Tolerances { rtol: 1e-13, atol: 1e-16 });
        let mut ex = ExpRk::new(4, Tolerances { rtol: 1e-8, atol: 1e-12 });
        go(&mut dp);
        go(&mut ex);
        rel_err(ex.y(), dp.y())
    }

    /// A stiff mode's damping does not bound the step: with the 1e5 rad/s
    /// mode damped at c = β ω² = 1e6 1/s (ζ = 5; explicit, it would hold
    /// any step below ~3e-6 s), exprk takes the steps of the undamped pair
    /// or fewer and follows DOP853.
    #[test]
    fn stiff_damping_does_not_bound_the_step() {
        let tol = Tolerances { rtol: 1e-8, atol: 1e-12 };
        let t_end = 1.0;
        let go = |it: &mut dyn Integrator, rayleigh: (f64, f64)| {
            it.reset(0.0, &Y0);
            it.advance(&mut StiffPair { rayleigh, ..StiffPair::with_stiff_frequency(1e5) }, t_end, 100_000_000)
                .unwrap();
            (it.y().to_vec(), it.stats().steps_accepted)
        };
        let (_, undamped) = go(&mut ExpRk::new(4, tol), (0.0, 0.0));
        let (y, damped) = go(&mut ExpRk::new(4, tol), (0.0, 1e-4));
        let (yref, _) = go(&mut Dop853::new(4, Tolerances { rtol: 1e-12, atol: 1e-16 }), (0.0, 1e-4));
        assert!(damped <= undamped, "{damped} steps damped, {undamped} undamped");
        assert!(rel_err(&y, &yref) < 1e-6, "{y:?} vs {yref:?}");
    }

    /// Damping that changes between calls (a tunable parameter) reaches the
    /// coefficients: a run that switches it on halfway ends where DOP853
    /// does.
    #[test]
    fn damping_set_between_calls_is_taken() {
        let e = against_dop853(&|it| {
            it.reset(0.0, &Y0);
            let mut sys = StiffPair::new();
            it.advance(&mut sys, 5.0, 10_000_000).unwrap();
            sys.rayleigh = (0.2, 1e-5);
            it.advance(&mut sys, 10.0, 10_000_000).unwrap();
        });
        assert!(e < 1e-6, "{e:e}");
    }

    /// A mode not stepped over is resolved: ωh ≤ 1 for a 1e5 rad/s mode
    /// (1e5 steps over 1 s or more); stepped over, the step follows the slow
    /// mode and the remainder only, and the result is the same.
    #[test]
    fn resolved_modes_bound_the_step() {
        let tol = Tolerances { rtol: 1e-8, atol: 1e-12 };
        let run = |step_over: bool| {
            let mut ex = ExpRk::new(4, tol);
            ex.reset(0.0, &Y0);
            ex.advance(&mut StiffPair { step_over, ..StiffPair::with_stiff_frequency(1e5) }, 1.0, 10_000_000).unwrap();
            (ex.stats().steps_accepted, ex.y().to_vec())
        };
        let ((resolved, y_r), (over, y_o)) = (run(false), run(true));
        assert!(resolved >= 100_000, "{resolved} steps");
        assert!(over * 10 < resolved, "stepped over: {over} steps, resolved: {resolved}");
        assert!(rel_err(&y_o, &y_r) < 1e-6, "{y_o:?} vs {y_r:?}");
    }

    /// The stiff coordinate released out of its balance (q2 = 0 instead of
    /// −¼ q1²) rings at 1000 rad/s and feeds the slow one (f_1 ∋ −0.1 q2).
    /// Stepped over at ωh ≫ 1 the ringing is aliased in the remainder and
    /// the estimate is blind to it; a system that says its stepped-over
    /// modes may ring has the slowest of them resolved (ωh ≤ 1), and the
    /// error follows the tolerance again: at rtol 1e-6 over 10 s, 1.4e-4 in
    /// 3182 steps blind, 8.1e-9 in 10242 resolved.
    #[test]
    fn a_ringing_stepped_over_mode_is_resolved() {
        let y0 = [1.0, 0.0, 0.0, 0.0];
        let t_end = 10.0;
        let run = |it: &mut dyn Integrator, rings: bool| {
            it.reset(0.0, &y0);
            it.advance(&mut StiffPair { rings, ..StiffPair::new() }, t_end, 10_000_000).unwrap();
            (it.y().to_vec(), it.stats().steps_accepted)
        };
        let (reference, _) = run(&mut Dop853::new(4, Tolerances { rtol: 1e-13, atol: 1e-16 }), false);
        let tol = Tolerances { rtol: 1e-6, atol: 1e-9 };
        let (blind, _) = run(&mut ExpRk::new(4, tol), false);
        let (seen, seen_steps) = run(&mut ExpRk::new(4, tol), true);
        let (e_blind, e_seen) = (rel_err(&blind, &reference), rel_err(&seen, &reference));
        assert!(seen_steps as f64 >= 0.99 * t_end * 1000.0, "{seen_steps} steps: the ringing mode is not resolved");
        assert!(e_seen < 1e-5, "resolved: {e_seen:e}");
        assert!(e_blind > 10.0 * e_seen, "stepped over: {e_blind:e}, resolved: {e_seen:e}");
    }

    /// The products with Φ are counted (Σ n_b² = 2 for the pair's two
    /// one-mode blocks): three per right-hand side at least, and no more
    /// than that plus six per step (the estimate) and two per call.
    #[test]
    fn the_modal_products_are_counted() {
        let mut ex = ExpRk::new(4, Tolerances { rtol: 1e-8, atol: 1e-12 });
        ex.reset(0.0, &Y0);
        let calls = 10;
        for k in 1..=calls {
            ex.advance(&mut StiffPair::new(), k as f64 * 0.1, 10_000_000).unwrap();
        }
        let s = ex.stats();
        let (lo, hi) = (
            2 * 3 * s.rhs_evaluations,
            2 * (3 * s.rhs_evaluations + 6 * (s.steps_accepted + s.steps_rejected) + 2 * calls),
        );
        assert!((lo..=hi).contains(&s.modal_products), "{} not in [{lo}, {hi}]", s.modal_products);
    }

    #[test]
    fn error_follows_the_tolerance() {
        let t_end = 10.0;
        let yref = reference(t_end);
        let err = |rtol: f64| {
            let y = run(&mut ExpRk::new(4, Tolerances { rtol, atol: 1e-14 }), t_end);
            rel_err(&y, &yref)
        };
        let (e4, e7, e10) = (err(1e-4), err(1e-7), err(1e-10));
        assert!(e4 < 1e-2 && e7 < 1e-5 && e10 < 1e-8, "errors {e4:e} {e7:e} {e10:e}");
        assert!(e10 < e7 && e7 < e4, "errors {e4:e} {e7:e} {e10:e}");
    }

    #[test]
    fn observations_follow_the_solution() {
        let tol = Tolerances { rtol: 1e-9, atol: 1e-14 };
        let mut ex = ExpRk::new(4, tol);
        ex.reset(0.0, &Y0);
        let mut seen = Vec::new();
        ex.advance_observed(&mut StiffPair::new(), 5.0, 1_000_000, 0.0, 0.37, &mut |t, y| seen.push((t, y.to_vec())))
            .unwrap();
        assert_eq!(seen.len(), 13);
        for (t, y) in seen {
            let yref = reference(t);
            assert!(rel_err(&y, &yref) < 1e-6, "t = {t}: {y:?} vs {yref:?}");
        }
    }

    #[test]
    fn restore_continues_bit_for_bit() {
        let tol = Tolerances { rtol: 1e-7, atol: 1e-12 };
        let mut a = ExpRk::new(4, tol);
        a.reset(0.0, &Y0);
        let mut sys = StiffPair::new();
        a.advance(&mut sys, 1.0, 100_000).unwrap();
        let saved = a.save();
        a.advance(&mut sys, 2.0, 100_000).unwrap();
        let mut b = ExpRk::new(4, tol);
        b.restore(&saved).unwrap();
        b.advance(&mut sys, 2.0, 100_000).unwrap();
        assert_eq!(a.y(), b.y());
        assert_eq!(a.stats(), b.stats());
        // a state of another method is refused, the integrator unchanged
        let other = Dop853::new(4, tol).save();
        assert!(b.restore(&other).unwrap_err().contains("ExpRk"));
        assert_eq!(a.y(), b.y());
    }

    /// A first-order system without M and K.
    struct NotSecondOrder;
    impl OdeSystem for NotSecondOrder {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = y[1];
            d[1] = -y[0];
        }
    }

    #[test]
    fn refuses_systems_without_the_second_order_form() {
        let mut ex = ExpRk::new(2, Tolerances { rtol: 1e-6, atol: 1e-9 });
        ex.reset(0.0, &[1.0, 0.0]);
        let e = ex.advance(&mut NotSecondOrder, 1.0, 1000).unwrap_err();
        assert!(matches!(&e, IntegrationError::BadArgument(m) if m.contains("M q̈ + K q")), "{e:?}");
        assert_eq!((ex.t(), ex.y()), (0.0, &[1.0, 0.0][..]));
        // M not positive definite
        struct BadMass(DMatrix<f64>);
        impl OdeSystem for BadMass {
            fn dim(&self) -> usize {
                2
            }
            fn rhs(&mut self, _t: f64, _y: &[f64], d: &mut [f64]) {
                d.fill(0.0);
            }
            fn second_order(&self) -> Option<(&DMatrix<f64>, &DMatrix<f64>)> {
                Some((&self.0, &self.0))
            }
        }
        let e = ex.advance(&mut BadMass(DMatrix::from_element(1, 1, -1.0)), 1.0, 1000).unwrap_err();
        assert!(matches!(&e, IntegrationError::BadArgument(m) if m.contains("positive definite")), "{e:?}");
    }

    /// The cache against coefficients computed afresh: a cycle of 12
    /// lengths (the controller's, `COEF_SLOTS` above it) is computed once
    /// and then served from its slots, a cycle of 20 evicts the least
    /// recently used slot every time, and every served slot holds its own
    /// length's coefficients.
    #[test]
    fn the_coefficient_cache_serves_each_length_its_own() {
        let omega = [3.0, 1.7e4, 3.6e5];
        let mut cache = CoefCache::new(omega.len());
        let mut fresh = [[[0.0; 2]; NF]; 3];
        let mut check = |cache: &mut CoefCache, h: f64| {
            if let Some(slot) = cache.select(h) {
                for (w, c) in omega.iter().zip(slot.iter_mut()) {
                    coefficients(w * h, c);
                }
            }
            for (w, c) in omega.iter().zip(fresh.iter_mut()) {
                coefficients(w * h, c);
            }
            assert_eq!(cache.current(), &fresh[..], "h = {h:e}");
        };
        // successive quanta from 2^-19 s ≈ 1.9 µs on
        let lengths = |count: usize| {
            (0..count as u64).map(|i| f64::from_bits((2f64.powi(-19)).to_bits() + (i << 48))).collect::<Vec<_>>()
        };
        let cycle = lengths(12);
        for _ in 0..5 {
            for &h in cycle.iter().rev() {
                check(&mut cache, h);
            }
        }
        assert_eq!(cache.fills, 12);
        let long = lengths(20);
        let before = cache.fills;
        for _ in 0..3 {
            for &h in &long {
                check(&mut cache, h);
            }
        }
        // the first pass finds the 12 it holds; from then on each length
        // has been evicted before it comes back
        assert_eq!(cache.fills - before, 8 + 2 * 20);
        cache.clear();
        check(&mut cache, long[0]);
        assert_eq!(cache.fills - before, 8 + 2 * 20 + 1);
    }

    #[test]
    fn phi_functions_of_an_oscillator() {
        // φ_1(iθ) = (e^{iθ} − 1)/(iθ), φ_2 = (φ_1 − 1)/(iθ): both branches
        for theta in [0.3, 0.999, 1.0, 1.001, 7.0, 300.0] {
            let p = phis(theta);
            let z = Complex::new(0.0, theta);
            let e = Complex::new(theta.cos(), theta.sin());
            let p1 = (e - 1.0) / z;
            let p2 = (p1 - 1.0) / z;
            let tol = 1e-14;
            assert!(
                (p[0] - e).norm() < 1e-15 && (p[1] - p1).norm() < tol && (p[2] - p2).norm() < tol,
                "θ = {theta}: {p:?}"
            );
        }
        // a slow mode: the series, φ_1(iθ) = 1 + iθ/2 − θ²/6 + …
        let p = phis(1e-3);
        assert!((p[1] - Complex::new(1.0 - 1e-6 / 6.0 + 1e-12 / 120.0, 5e-4 - 1e-9 / 24.0)).norm() < 1e-16);
        // the series and the recursion meet at θ = 1
        let (a, b) = (phis(1.0 - 1e-12), phis(1.0));
        for k in 0..5 {
            assert!((a[k] - b[k]).norm() < 1e-11, "φ_{k}: {} vs {}", a[k], b[k]);
        }
        // θ = 0: f(Z) = f(0) + f′(0) Z, e.g. e^Z = I + Z, the weights of z1 sum to φ_1(0) = 1
        let mut c = [[0.0; 2]; NF];
        coefficients(0.0, &mut c);
        assert_eq!(c[E1], [1.0, 1.0]);
        assert_eq!(c[E2], [1.0, 0.5]);
        assert!((c[B1][0] + c[B4][0] + c[B5][0] - 1.0).abs() < 1e-15);
        // U5's weights sum to c5 φ_1(c5 Z) at 0: ½
        assert!((c[A51][0] + 2.0 * c[A52][0] + c[A54][0] - 0.5).abs() < 1e-15);
        // the quadrature-error weight vanishes for a slow mode (θ → 0)
        assert!(c[WQ][0].abs() < 1e-15);
    }
}

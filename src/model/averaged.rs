//! The level `averaged` (docs/model.md §4.12): the stiffened level plus the
//! von Kármán terms of the level nonlinear averaged over the fast phases
//! of the modes (method of averaging), which leaves each mode an
//! amplitude-dependent frequency.
//!
//! **Coefficients.** In the mass-normalised modes φ_k of (K_b, M) at rest
//! (η = Φᵀ M q, q = Φ η; η in m·√kg), the membrane energy of the level
//! nonlinear at rest is a quartic form V4(η) = Σ T_abcd η_a η_b η_c η_d
//! (J), read from that level's force f = −∂V4/∂q as V4(q) = −¼ qᵀ f(q)
//! (Euler: V4 is homogeneous of degree 4). With η_k = A_k cos θ_k and the
//! phases independent, ⟨V4⟩ = Σ_k ⅜ T_kkkk A_k⁴ + Σ_{k<j} (3/2) T_kkjj A_k² A_j²,
//! and with the actions I_k = ½ ω_k A_k² each frequency rises by
//! `δ_k = ∂⟨V4⟩/∂I_k = (B A²)_k / (2 ω_k)` (rad/s), B_kk = 3 T_kkkk,
//! B_kj = 6 T_kkjj (1/s² per (m·√kg)²). T_kkkk and 6 T_kkjj are the x⁴ and
//! x²y² coefficients of V4(x φ_k + y φ_j), read exactly from five values
//! of that quartic. (Duffing η̈ + ω²η + βη³ = 0: δ = 3βA²/(8ω).) Each
//! mode's own shift gets its second order from Lindstedt's series for a
//! Duffing oscillator released from rest at A, −(7/12) δ_kk²/ω_k
//! ([`SECOND_ORDER`]) and its third order +(3/4) δ_kk³/ω_k² ([`THIRD_ORDER`],
//! in a Padé form of the two), and a second from the modes j its own motion drives
//! off resonance through the terms Γ_j η_j η_k³ of V4 (the response of
//! mode j to η_k³ acting back on mode k): Ω_k² − ω_k² −= D_k A_k⁴
//! ([`driven_second_order`], D_k from one membrane force per mode; on the
//! paper's plate mode (3,1), driven by mode 1, takes mode 1's frequency
//! error at 0.1 h from 2.2e-6 to 1.7e-7 of the level nonlinear's,
//! docs/bench/nonlinear.md (h)). It is the second order of an oscillation:
//! the split flow applies it to the oscillation ρ_k about the stiffened
//! centre, not to a held deflection (whose static counterpart has other
//! coefficients and is not modelled); the equation, which has no centre,
//! to A_k. The cross terms are first order.
//!
//! **Equation.** With ω_k² = ω_k,0² + Ω² φ_kᵀ(C + K_gc)φ_k + Ω̇ φ_kᵀ(E + K_ge)φ_k
//! the stiffened level's frequency at the hub's state (Rayleigh quotient in
//! the modes at rest), Ω_k = ω_k + δ_k and the amplitude
//! A_k² = η_k² + (η̇_k / Ω_k)² (the invariant of the oscillation at Ω_k;
//! [`SWEEPS`] fixed-point sweeps from Ω = ω),
//! `q̈ = q̈_stiffened − Φ [(Ω_k² − ω_k²) η_k]_k`.
//! The stiffened level's linear flow stays exact (centrifugal and Euler
//! stiffening, Coriolis, damping, the coupling of the modes); only the
//! nonlinear correction uses the modes at rest and the diagonal of the
//! hub's terms in them. A deflection the hub's loads hold, η_s,k = g_k/ω_k²
//! with g_k = −Ω² φ_kᵀ f_c − Ω̇ φ_kᵀ f_e, counts as amplitude: the
//! correction then gives ¾ of its von Kármán hardening (a Duffing term
//! averaged at a turning point) and moves the mode's centre to
//! η_c,k = ω_k² η_s,k / Ω_k². The correction sees Ω̇ only through ω_k, so
//! J_eff stays the stiffened level's (the slope of τ in Ω̇,
//! [`Averaged::add_accel_by_omega_dot`]).
//!
//! **Split flow.** Over an interval [t_a, t_b] the correction is
//! composed with the stiffened flow as exact maps of its phase average
//! about the stiffened level's centre ([`Averaged::split_state`]): along
//! an oscillation x_k = η_k − η_s,k of invariant ρ_k the equation's
//! amplitude is A_k² = η_s,k² + ρ_k² + 2 η_s,k x_k, so the correction
//! −S_k(A²) η_k (S_k = Ω_k² − ω_k²) averages to a turning frequency
//! Ω'_k² = ω_k² + S̄_k + 2 S'_k η_s,k² (S̄ at η_s² + ρ², S' = ∂S/∂A_k²) and a
//! constant force that moves the centre by Δ_k = −g_k η_s,k. Frozen at
//! t_a: move each mode by −Δ_k and scale its velocity by ω_k/Ω'_k
//! ([`Averaged::begin`]); advance the stiffened level (which turns the mode
//! about η_s,k at ω_k); turn (η_k − η_s,k, η̇_k/ω_k) by
//! (Ω'_k − ω_k)(t_b − t_a), move it back by Δ_k at the end's η_s and scale
//! the velocity back ([`Averaged::end`]). For one mode at constant hub
//! speed that is the exact flow of the phase-averaged equation, whatever
//! the interval; the interplay with the hub's changing loads and the mode
//! coupling is O(δ (t_b − t_a)).
//! Where η_s = 0 (the paper's scene) the phase average is the equation
//! itself; under a large forced deflection the two differ by the harmonics
//! the average drops (on the fast spin-up of docs/bench/model_levels.md
//! the split flow is the closer of the two to the level nonlinear).
//!
//! **Outputs.** The phase average drops the waveform: each mode's third
//! harmonic and the modes' off-resonance response to another mode's cube
//! (~1e-3 of the peak each on the paper's scene, docs/bench/nonlinear.md
//! (h)). [`Averaged::waveform`] restores both on the outputs as a map of
//! the state (q, q̇) alone, and [`Averaged::start`] gives the state whose
//! outputs are a given physical start.
//!
//! **Limits.** Not modelled: the second order of the cross terms, the
//! harmonics of the cross terms (ω_a ± 2ω_b) and the response to products
//! of different modes, and internal resonances among the modes
//! (a driven mode within [`RESONANCE_GAP`] of 1:1 or 3:1 is left out of
//! D_k and of the waveform);
//! `plate recommend` and docs/bench/model_levels.md measure the error
//! against the level nonlinear. A mode whose stiffened ω_k² falls below a
//! quarter of its value at rest (near buckling under the hub's loads) is
//! left uncorrected, and a softening shift is held at δ_k ≥ −ω_k/2.

use super::{MatVec, Plate};
use nalgebra::{DMatrix, DVector};

/// Fixed-point sweeps of A_k² = η_k² + (η̇_k / (ω_k + δ_k))²: each
/// shrinks the error of δ by about 2δ/ω (1e-2 at the paper's 0.1 h); a
/// fixed count keeps the map smooth and the runs repeatable.
const SWEEPS: usize = 4;

/// The second order of each mode's own shift. For one Duffing oscillator
/// released from rest at X, Lindstedt's series is
/// Ω = ω (1 + ε − (7/12) ε² + …) with ε = 3βX²/(8ω²) (21/256 in
/// μ = βX²/ω²); in the fundamental's amplitude a₁ = X (1 − μ/32) it reads
/// −(5/12) ε². The amplitude here, the invariant of x and η̇/Ω, is X for a
/// physical state at a turning point (the paper's start) and the
/// fundamental's for the model's own harmonic states: with 7/12, a start
/// from rest gets the nonlinear level's frequency to second order.
const SECOND_ORDER: f64 = 7.0 / 12.0;

/// The third order of the same series,
/// Ω = ω (1 + ε − (7/12) ε² + (3/4) ε³ + …) (81/2048 in μ; checked against
/// a numerical period: the remainder is O(μ⁴)). On the paper's plate at
/// 0.1 h (ε ≈ 6e-3) it is most of the 1.7e-7 of mode 1's frequency that the
/// second order leaves, a phase that over 5 s of the paper's scene is most
/// of the error without it. Like the driven modes' second order it belongs
/// to an oscillation, not to a held deflection (on the fast spin-up of
/// docs/bench/model_levels.md, applied to the whole amplitude it puts
/// w_probe 0.25 off the level nonlinear instead of 0.15): see
/// [`own_series`].
const THIRD_ORDER: f64 = 0.75;

/// Where the third order of [`own_series`] fades: r_o ≈ [`THIRD_TAPER`]
/// and above (r_o = δ_kk/ω_k of the oscillation). The third order is the
/// leading remainder of a weakly nonlinear oscillation only (ε ≈ 6e-3 on the
/// paper's scene, where the taper takes 1.4 % of it). Untapered, far
/// outside that range it steepens δ(A²) until the [`SWEEPS`] no longer
/// converge (at r ≈ 0.6 each shrinks the error only by ≈ 0.8): the frozen
/// Ω'_k then depends on the phase at which an interval begins, and the
/// split flow pumps the amplitude (the hard case averaged_far_out,
/// released at 1 h under an ω̇ square wave, run with the taper removed:
/// the peak of |w_probe| 2.31 × the level nonlinear's with 4 sweeps, 1.037
/// with 8, 1.004 with 16; 1.011 tapered with 4).
const THIRD_TAPER: f64 = 0.05;

/// The second and third orders of mode k's own shift in units of ω_k:
/// −(7/12) r² + (3/4) r_o³ / ((1 + (9/7) r_o)(1 + (r_o/R)²)), R =
/// [`THIRD_TAPER`], with r = δ_kk/ω_k of the amplitude A_k and r_o that of
/// the oscillation's amplitude (A_k itself in the equation, ρ_k in the
/// split form). Where r_o = r and r ≪ R that is the Padé form
/// −(7/12) r² / (1 + (9/7) r) of the series, the same expansion to third
/// order; it is never positive, and below the second order at large r
/// (r ≥ 0: the membrane energy V4 is not negative).
fn own_series(r: f64, r_o: f64) -> f64 {
    SECOND_ORDER * (-r * r + third(r_o).0)
}

/// (3/4)/(7/12) r³ / ((1 + (9/7) r)(1 + (r/R)²)) and its derivative in r.
fn third(r: f64) -> (f64, f64) {
    let a = THIRD_ORDER / SECOND_ORDER;
    let (p, q) = (1.0 + a * r, 1.0 + (r / THIRD_TAPER).powi(2));
    let (dp, dq) = (a, 2.0 * r / (THIRD_TAPER * THIRD_TAPER));
    let num = a * r * r * r;
    (num / (p * q), (3.0 * a * r * r * p * q - num * (dp * q + p * dq)) / (p * q * p * q))
}

/// d/dr of [`own_series`]`(r, r)`.
fn own_series_slope(r: f64) -> f64 {
    SECOND_ORDER * (-2.0 * r + third(r).1)
}

/// (x, u) turned by the angle a (rad): the phase of an oscillation
/// x = A cos θ, u = −A sin θ advanced by a.
fn turn(x: f64, u: f64, a: f64) -> (f64, f64) {
    let (sn, cs) = a.sin_cos();
    (x * cs + u * sn, u * cs - x * sn)
}

/// The averaged von Kármán terms of one configuration (built once).
#[derive(Clone, Debug)]
pub(crate) struct Averaged {
    /// Φ (n × n): the mass-normalised modes of (K_b, M) at rest, by rising
    /// frequency (1/√kg); diagonal where M and K_b are (the paper's plate),
    /// which [`MatVec`] uses.
    phi: MatVec,
    /// Φᵀ M (√kg).
    phit_m: MatVec,
    /// ω_k,0² (rad²/s²), φ_kᵀ(C + K_gc)φ_k (1), φ_kᵀ(E + K_ge)φ_k (s).
    w2: DVector<f64>,
    c: DVector<f64>,
    e: DVector<f64>,
    /// φ_kᵀ f_c (m·√kg), φ_kᵀ f_e (m·√kg·s): the modal body loads per Ω², per Ω̇.
    bc: DVector<f64>,
    be: DVector<f64>,
    /// B (1/s² per (m·√kg)²).
    b: DMatrix<f64>,
    /// D_k (1/s² per (m·√kg)⁴): the second-order shift of mode k through
    /// the modes its own motion drives, Ω_k² − ω_k² −= D_k A_k⁴
    /// ([`driven_second_order`]).
    d2: DVector<f64>,
    /// Γ (n × n): `gamma[(j, k)]` is Γ_j of V4 ∋ Γ_j η_j η_k³, the cubic
    /// force −Γ_j η_k³ of mode k's own motion on mode j (1/s² per (m·√kg)²;
    /// the diagonal, mode k's own cube, unused).
    gamma: DMatrix<f64>,
}

/// Distance (in ω_k²) from the 1:1 and 3:1 resonances inside which a driven
/// mode is left out of [`driven_second_order`] (an internal resonance the
/// level does not model).
const RESONANCE_GAP: f64 = 0.1;

/// D_k of the second-order shift −D_k A_k⁴ of Ω_k² through the modes j that
/// mode k's own motion drives off resonance. With V4 ∋ Γ_j η_j η_k³
/// (Γ_j = T_jkkk times its multiplicity), η_k = A cos θ forces
/// η̈_j + ω_j² η_j = −Γ_j A³ (¾ cos θ + ¼ cos 3θ), whose response
/// a₁ cos θ + a₃ cos 3θ, a₁ = −¾Γ_j A³/(ω_j² − ω_k²),
/// a₃ = −¼Γ_j A³/(ω_j² − 9ω_k²), acts back on mode k through −3Γ_j η_j η_k²;
/// its fundamental −3Γ_j A²(¾a₁ + ¼a₃) cos θ lowers Ω_k² by
/// 3Γ_j² A⁴ [(9/16)/(ω_j² − ω_k²) + (1/16)/(ω_j² − 9ω_k²)]. `gamma[j]` is
/// Γ_j (1/s² per (m·√kg)²), `w2` the ω² at rest (rad²/s²).
fn driven_second_order(k: usize, gamma: &[f64], w2: &[f64]) -> f64 {
    let wk2 = w2[k];
    let mut d = 0.0;
    for (j, (&g, &wj2)) in gamma.iter().zip(w2).enumerate() {
        let (d1, d3) = (wj2 - wk2, wj2 - 9.0 * wk2);
        if j == k || d1.abs() < RESONANCE_GAP * wk2 || d3.abs() < RESONANCE_GAP * wk2 {
            continue;
        }
        d += 3.0 * g * g * (0.5625 / d1 + 0.0625 / d3);
    }
    d
}

/// Work space of the averaged terms (n entries each), part of
/// [`super::Scratch`].
#[derive(Clone, Debug)]
pub struct AvgScratch {
    /// η (m·√kg).
    x: DVector<f64>,
    /// The quasi-static response η_s of the stiffened level (m·√kg).
    xs: DVector<f64>,
    /// The split flow's ρ_k² (the invariant about η_s), its shift of the
    /// turning frequency and its centre factor g_k (Δ_k = −g_k η_s,k), and
    /// g frozen by [`Averaged::begin`] ([`Averaged::split_state`]).
    rho2: DVector<f64>,
    ds: DVector<f64>,
    g: DVector<f64>,
    g_frozen: DVector<f64>,
    /// η̇ (m·√kg/s).
    v: DVector<f64>,
    /// ω_k at the hub's state (rad/s); 0 where the mode is left uncorrected.
    w: DVector<f64>,
    a2: DVector<f64>,
    /// δ_k (rad/s).
    d: DVector<f64>,
    /// Ω'_k − ω_k of the split form frozen by [`Averaged::begin`] for
    /// [`Averaged::end`] (rad/s).
    d_frozen: DVector<f64>,
    t1: DVector<f64>,
    t2: DVector<f64>,
    /// ∂/∂Ω̇ of ω_k, A², δ ([`Averaged::add_accel_by_omega_dot`]).
    dw: DVector<f64>,
    da2: DVector<f64>,
    dd: DVector<f64>,
    /// The waveform ([`Averaged::waveform`]): Δη, Δη̇, Δη̈ (modal), then
    /// Δq, Δq̇, Δq̈ (m, m/s, m/s²).
    weta: DVector<f64>,
    wetad: DVector<f64>,
    wetadd: DVector<f64>,
    pub(crate) wq: DVector<f64>,
    pub(crate) wqd: DVector<f64>,
    pub(crate) wqdd: DVector<f64>,
    /// q + Δq, q̇ + Δq̇ (the energies' state).
    pub(crate) qr: DVector<f64>,
    pub(crate) qdr: DVector<f64>,
}

impl AvgScratch {
    pub(crate) fn new(n: usize) -> AvgScratch {
        let z = || DVector::zeros(n);
        AvgScratch {
            x: z(),
            xs: z(),
            rho2: z(),
            ds: z(),
            g: z(),
            g_frozen: z(),
            v: z(),
            w: z(),
            a2: z(),
            d: z(),
            d_frozen: z(),
            t1: z(),
            t2: z(),
            dw: z(),
            da2: z(),
            dd: z(),
            weta: z(),
            wetad: z(),
            wetadd: z(),
            wq: z(),
            wqd: z(),
            wqdd: z(),
            qr: z(),
            qdr: z(),
        }
    }
}

impl Averaged {
    /// From the plate at its base level (stiffened: `p`, whose linear
    /// blocks give the hub's terms) and the same configuration at the level
    /// nonlinear (`nl`, whose membrane gives V4). `None` if M is not
    /// positive definite or the modes are not finite. `done(k)` is told of
    /// every k membrane evaluations made (progress).
    pub(crate) fn build(p: &Plate, nl: &Plate, done: &mut dyn FnMut(usize)) -> Option<Averaged> {
        let n = p.asm.n3;
        let l = p.lin.as_ref()?;
        let m = &p.md;
        let chol = m.clone().cholesky()?;
        let lo = chol.l();
        // S = L⁻¹ K_b L⁻ᵀ, symmetric; Φ = L⁻ᵀ U
        let y = lo.solve_lower_triangular(&p.asm.kb)?;
        let s = lo.solve_lower_triangular(&y.transpose())?;
        let s = (&s + s.transpose()) * 0.5;
        let eig = s.symmetric_eigen();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let u = DMatrix::from_fn(n, n, |i, j| eig.eigenvectors[(i, order[j])]);
        let phi = lo.tr_solve_lower_triangular(&u)?;
        let w2 = DVector::from_fn(n, |k, _| eig.eigenvalues[order[k]]);
        let phit_m = phi.transpose() * m;
        let rq = |a: &DMatrix<f64>| {
            let pa = &phit_m * a * &phi;
            DVector::from_fn(n, |k, _| pa[(k, k)])
        };
        let (c, e) = (rq(&l.c), rq(&l.e));
        let (bc, be) = (&phit_m * &l.bc, &phit_m * &l.be);
        // V4 from the level nonlinear's membrane force at rest
        let mut sn = nl.scratch();
        let mut f = vec![0.0; n];
        let zero = vec![0.0; n];
        let mut force = |q: &[f64]| -> DVector<f64> {
            nl.remainder_force(q, &zero, 0.0, 0.0, &mut sn, &mut f);
            DVector::from_column_slice(&f)
        };
        let energy = |q: &[f64], f: &DVector<f64>| -0.25 * q.iter().zip(f.iter()).map(|(a, b)| a * b).sum::<f64>();
        // each mode scaled to a deflection of the order of the thickness
        let h = p.cfg.plate.h;
        let scale: Vec<f64> = (0..n).map(|k| h / phi.column(k).amax()).collect();
        let col = |k: usize, x: f64| -> Vec<f64> { phi.column(k).iter().map(|v| v * x).collect() };
        let add = |a: &[f64], b: &[f64], sb: f64| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x + sb * y).collect() };
        // V4 along each mode, and Γ_j of V4 ∋ Γ_j η_j η_k³ from the modal
        // force there, −Γ_j s³ at η = s e_k
        let w2v: Vec<f64> = w2.iter().copied().collect();
        let (mut own, mut d2, mut gm) = (vec![0.0; n], DVector::zeros(n), DMatrix::zeros(n, n));
        for k in 0..n {
            let q = col(k, scale[k]);
            let fk = force(&q);
            own[k] = energy(&q, &fk);
            let gamma: Vec<f64> = (phi.transpose() * &fk).iter().map(|g| -g / scale[k].powi(3)).collect();
            d2[k] = driven_second_order(k, &gamma, &w2v);
            gm.column_mut(k).copy_from_slice(&gamma);
        }
        done(n);
        let mut b = DMatrix::zeros(n, n);
        for k in 0..n {
            done(2 * k);
            b[(k, k)] = 3.0 * own[k] / scale[k].powi(4);
            for j in 0..k {
                let (ck, cj) = (col(k, scale[k]), col(j, scale[j]));
                let (qp, qm) = (add(&ck, &cj, 1.0), add(&ck, &cj, -1.0));
                let (fp, fm) = (force(&qp), force(&qm));
                let sum = energy(&qp, &fp) + energy(&qm, &fm);
                let p_kj = (0.5 * sum - own[k] - own[j]) / (scale[k] * scale[j]).powi(2);
                b[(k, j)] = p_kj;
                b[(j, k)] = p_kj;
            }
        }
        let all = [&phi, &phit_m, &b].iter().all(|a| a.iter().all(|v| v.is_finite()))
            && [&w2, &c, &e, &bc, &be].iter().all(|a| a.iter().all(|v| v.is_finite()));
        let all = all && d2.iter().chain(gm.iter()).all(|v| v.is_finite());
        all.then(|| Averaged { phi: MatVec::new(phi), phit_m: MatVec::new(phit_m), w2, c, e, bc, be, b, d2, gamma: gm })
    }

    /// Number of modes.
    pub(crate) fn len(&self) -> usize {
        self.w2.len()
    }

    /// The frequency shifts δ (rad/s) of [`Averaged::b`] for the current
    /// `s.a2` and `s.w`, into `s.d`. The driven modes' second order sees the
    /// oscillation's amplitude: A_k² (`s.a2`) in the equation, ρ_k²
    /// (`s.rho2`) in the split form (`split`).
    fn shifts(&self, s: &mut AvgScratch, split: bool) {
        s.d.gemv(1.0, &self.b, &s.a2, 0.0);
        for k in 0..self.len() {
            let w = s.w[k];
            s.d[k] = if w > 0.0 {
                // the own shift's second and third orders (Lindstedt, `own_series`)
                let own = 0.5 * self.b[(k, k)] * s.a2[k] / w;
                let o2 = if split { s.rho2[k] } else { s.a2[k] };
                let driven = 0.5 * self.d2[k] * o2 * o2 / w;
                let own_o = 0.5 * self.b[(k, k)] * o2 / w;
                (0.5 * s.d[k] / w + w * own_series(own / w, own_o / w) - driven).max(-0.5 * w)
            } else {
                0.0
            };
        }
    }

    /// η = Φᵀ M q, η̇ = Φᵀ M q̇ into s.x, s.v.
    fn modal(&self, q: &[f64], qd: &[f64], s: &mut AvgScratch) {
        let n = self.len();
        self.phit_m.gemv(s.x.as_mut_slice(), 1.0, &q[..n], 0.0);
        self.phit_m.gemv(s.v.as_mut_slice(), 1.0, &qd[..n], 0.0);
    }

    /// η, η̇, the stiffened level's quasi-static response η_s and ω_k at
    /// (q, q̇, Ω, Ω̇) into `s` (no δ).
    fn oscillation(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut AvgScratch) {
        let n = self.len();
        self.modal(q, qd, s);
        let w2 = omega * omega;
        for k in 0..n {
            let wk2 = self.w2[k] + w2 * self.c[k] + omega_dot * self.e[k];
            if self.w2[k] > 0.0 && wk2 > 0.25 * self.w2[k] {
                s.w[k] = wk2.sqrt();
                s.xs[k] = -(w2 * self.bc[k] + omega_dot * self.be[k]) / wk2;
            } else {
                (s.w[k], s.xs[k]) = (0.0, 0.0);
            }
        }
    }

    /// [`Averaged::oscillation`], then A² and δ by [`SWEEPS`] sweeps of
    /// A_k² = η_k² + (η̇_k / (ω_k + δ_k))².
    fn state(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut AvgScratch) {
        self.oscillation(q, qd, omega, omega_dot, s);
        s.d.fill(0.0);
        for _ in 0..SWEEPS {
            for k in 0..self.len() {
                let big = s.w[k] + s.d[k];
                s.a2[k] = if s.w[k] > 0.0 { s.x[k] * s.x[k] + (s.v[k] / big).powi(2) } else { 0.0 };
            }
            self.shifts(s, false);
        }
    }

    /// Adds the averaged correction −Φ [(Ω_k² − ω_k²) η_k] to `qdd` (m/s²).
    /// No allocation.
    pub(crate) fn add_accel(
        &self,
        q: &[f64],
        qd: &[f64],
        omega: f64,
        omega_dot: f64,
        s: &mut AvgScratch,
        qdd: &mut [f64],
    ) {
        self.state(q, qd, omega, omega_dot, s);
        for k in 0..self.len() {
            let (w, d) = (s.w[k], s.d[k]);
            s.t1[k] = -(2.0 * w + d) * d * s.x[k];
        }
        let n = self.len();
        self.phi.gemv(&mut qdd[..n], 1.0, s.t1.as_slice(), 1.0);
    }

    /// Adds ∂/∂Ω̇ of the averaged correction −Φ [(Ω_k² − ω_k²) η_k] at
    /// (q, q̇, Ω, Ω̇) to `out` (m/s² per rad/s²): the tangent of
    /// [`Averaged::add_accel`] carried through ω_k (η and η̇ do not depend on Ω̇) and
    /// the same sweeps (exact, not a difference; a clamped δ_k has the
    /// clamp's slope). No allocation.
    pub(crate) fn add_accel_by_omega_dot(
        &self,
        q: &[f64],
        qd: &[f64],
        omega: f64,
        omega_dot: f64,
        s: &mut AvgScratch,
        out: &mut [f64],
    ) {
        let n = self.len();
        self.oscillation(q, qd, omega, omega_dot, s);
        for k in 0..n {
            // ω_k² = ω_k,0² + Ω² c_k + Ω̇ e_k; η, η̇ do not depend on Ω̇
            s.dw[k] = if s.w[k] > 0.0 { 0.5 * self.e[k] / s.w[k] } else { 0.0 };
        }
        s.d.fill(0.0);
        s.dd.fill(0.0);
        for _ in 0..SWEEPS {
            for k in 0..n {
                let (w, v) = (s.w[k], s.v[k]);
                if w > 0.0 {
                    let big = w + s.d[k];
                    s.a2[k] = s.x[k] * s.x[k] + (v / big).powi(2);
                    s.da2[k] = -2.0 * v * v / (big * big * big) * (s.dw[k] + s.dd[k]);
                } else {
                    (s.a2[k], s.da2[k]) = (0.0, 0.0);
                }
            }
            // the tangent of `shifts`: δ_k = ½(B A²)_k/ω_k − c₂ o_k²/ω_k + c₃ o_k³/ω_k² − ½ D_k A_k⁴/ω_k, o_k = ½ B_kk A_k²/ω_k
            s.d.gemv(1.0, &self.b, &s.a2, 0.0);
            s.dd.gemv(1.0, &self.b, &s.da2, 0.0);
            for k in 0..n {
                let (w, dw) = (s.w[k], s.dw[k]);
                if w > 0.0 {
                    let (sk, dsk) = (s.d[k], s.dd[k]);
                    let bkk = self.b[(k, k)];
                    let own = 0.5 * bkk * s.a2[k] / w;
                    let down = 0.5 * bkk * (s.da2[k] / w - s.a2[k] * dw / (w * w));
                    let (a2, da2) = (s.a2[k], s.da2[k]);
                    let driven = 0.5 * self.d2[k] * a2 * a2 / w;
                    let ddriven = self.d2[k] * a2 * da2 / w - driven * dw / w;
                    let (g, dg) = (own_series(own / w, own / w), own_series_slope(own / w));
                    let raw = 0.5 * sk / w + w * g - driven;
                    let draw = 0.5 * dsk / w - 0.5 * sk * dw / (w * w) + dw * g + dg * (down - own * dw / w) - ddriven;
                    (s.d[k], s.dd[k]) = if raw >= -0.5 * w { (raw, draw) } else { (-0.5 * w, -0.5 * dw) };
                } else {
                    (s.d[k], s.dd[k]) = (0.0, 0.0);
                }
            }
        }
        // t1_k = −(2ω_k + δ_k) δ_k η_k
        for k in 0..n {
            let (d, x, dw, dd) = (s.d[k], s.x[k], s.dw[k], s.dd[k]);
            s.t1[k] = -((2.0 * dw + dd) * d + (2.0 * s.w[k] + d) * dd) * x;
        }
        self.phi.gemv(&mut out[..n], 1.0, s.t1.as_slice(), 1.0);
    }

    /// ∂(Ω_k² − ω_k²)/∂A_k² of mode k at its ω_k = `w` and δ_k = `d`
    /// (from [`Averaged::shifts`]; 0 where δ_k is held at −ω_k/2). 1/s² per
    /// (m·√kg)².
    fn shift_slope(&self, k: usize, w: f64, d: f64, a2: f64) -> f64 {
        if d == -0.5 * w {
            return 0.0;
        }
        let bkk = self.b[(k, k)];
        let own = 0.5 * bkk * a2 / w;
        // the oscillation's terms (the third order, D) have no slope here
        let dd = (0.5 * bkk / w) * (1.0 - 2.0 * SECOND_ORDER * own / w);
        2.0 * (w + d) * dd
    }

    /// The split flow's form of the equation at (q, q̇, Ω, Ω̇): each mode as
    /// an oscillation x_k = η_k − η_s,k about the stiffened level's centre,
    /// ρ_k² = x_k² + (η̇_k/Ω'_k)². With S_k(A²) = Ω_k² − ω_k² and
    /// A_k² = η_s,k² + ρ_k² + 2 η_s,k x_k along it (the equation's
    /// amplitude), the correction −S_k η_k averaged over the phase of x_k
    /// is a turning frequency Ω'_k² = ω_k² + S̄_k + 2 S'_k η_s,k² and a
    /// constant force −(S̄_k + S'_k ρ_k²) η_s,k, with S̄_k = S_k at
    /// Ā_k² = η_s,k² + ρ_k² and S'_k = ∂S_k/∂A_k²: the oscillation turns
    /// at Ω'_k about η_s,k + Δ_k, Δ_k = −g_k η_s,k,
    /// g_k = (S̄_k + S'_k ρ_k²)/Ω'_k². Into s.ds (Ω'_k − ω_k), s.g, s.rho2,
    /// by [`SWEEPS`] sweeps.
    fn split_state(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut AvgScratch) {
        self.oscillation(q, qd, omega, omega_dot, s);
        let n = self.len();
        s.ds.fill(0.0);
        s.g.fill(0.0);
        for _ in 0..SWEEPS {
            for k in 0..n {
                if s.w[k] > 0.0 {
                    let x = s.x[k] - s.xs[k];
                    s.rho2[k] = x * x + (s.v[k] / (s.w[k] + s.ds[k])).powi(2);
                    s.a2[k] = s.xs[k] * s.xs[k] + s.rho2[k];
                } else {
                    (s.rho2[k], s.a2[k]) = (0.0, 0.0);
                }
            }
            self.shifts(s, true);
            for k in 0..n {
                let (w, d) = (s.w[k], s.d[k]);
                if w > 0.0 {
                    let sbar = (2.0 * w + d) * d;
                    let slope = self.shift_slope(k, w, d, s.a2[k]);
                    let big2 = (w * w + sbar + 2.0 * slope * s.xs[k] * s.xs[k]).max(0.25 * w * w);
                    s.ds[k] = big2.sqrt() - w;
                    s.g[k] = (sbar + slope * s.rho2[k]) / big2;
                } else {
                    (s.ds[k], s.g[k]) = (0.0, 0.0);
                }
            }
        }
    }

    /// Start of a split interval at (q, q̇) for the hub's (Ω, Ω̇): freezes
    /// the split form ([`Averaged::split_state`]), moves each mode by −Δ_k
    /// and scales its velocity by ω_k / Ω'_k (in place). Returns the
    /// largest Ω'_k − ω_k (rad/s).
    pub(crate) fn begin(&self, q: &mut [f64], qd: &mut [f64], omega: f64, omega_dot: f64, s: &mut AvgScratch) -> f64 {
        self.split_state(q, qd, omega, omega_dot, s);
        let d_max = s.ds.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        for k in 0..self.len() {
            let (w, d) = (s.w[k], s.ds[k]);
            if w > 0.0 {
                s.t1[k] = s.g[k] * s.xs[k];
                s.t2[k] = s.v[k] * (w / (w + d) - 1.0);
            } else {
                (s.t1[k], s.t2[k]) = (0.0, 0.0);
            }
        }
        s.d_frozen.copy_from(&s.ds);
        s.g_frozen.copy_from(&s.g);
        let n = self.len();
        self.phi.gemv(&mut q[..n], 1.0, s.t1.as_slice(), 1.0);
        self.phi.gemv(&mut qd[..n], 1.0, s.t2.as_slice(), 1.0);
        d_max
    }

    /// End of a split interval of length `h` (s) at (q, q̇), the hub's
    /// (Ω, Ω̇) at its end: each mode's (η_k − η_s,k, η̇_k/ω_k) turned by
    /// (Ω'_k − ω_k) h, moved back by Δ_k = −g_k η_s,k at the end's η_s (Ω'
    /// and g frozen by [`Averaged::begin`]), the velocity scaled by
    /// Ω'_k / ω_k (in place).
    pub(crate) fn end(&self, q: &mut [f64], qd: &mut [f64], h: f64, omega: f64, omega_dot: f64, s: &mut AvgScratch) {
        self.oscillation(q, qd, omega, omega_dot, s);
        for k in 0..self.len() {
            let (w, d) = (s.w[k], s.d_frozen[k]);
            if w > 0.0 {
                let big = w + d;
                let shift = -s.g_frozen[k] * s.xs[k];
                let (x, u) = (s.x[k] - s.xs[k], s.v[k] / w);
                let (x1, u1) = turn(x, u, d * h);
                s.t1[k] = x1 - x + shift;
                s.t2[k] = u1 * big - s.v[k];
            } else {
                (s.t1[k], s.t2[k]) = (0.0, 0.0);
            }
        }
        let n = self.len();
        self.phi.gemv(&mut q[..n], 1.0, s.t1.as_slice(), 1.0);
        self.phi.gemv(&mut qd[..n], 1.0, s.t2.as_slice(), 1.0);
    }

    /// The waveform the phase average drops, a near-identity map of the
    /// state added to the outputs (docs/model.md §4.12), to first order in
    /// the von Kármán terms, so in the modes and frequencies at rest: it
    /// depends on (q, q̇) alone, not on the hub's rates (J_eff, the slope of
    /// τ in Ω̇, needs no term for it). With x_k = η_k and u_k = η̇_k/ω_k
    /// (x = A cos θ, u = −A sin θ, θ̇ = ω_k, A_k² = x_k² + u_k²):
    /// - mode k's third harmonic, Δη_k = −B_kk x u²/(6ω_k²)
    ///   = a₃ (cos 3θ − cos θ) with a₃ = B_kk A³/(24ω_k²) (Duffing's
    ///   βA³/(32ω²)); zero at a turning point, where the state's amplitude
    ///   is the physical one;
    /// - each mode j's response off resonance to mode k's cube,
    ///   −Γ_j η_k³ = −Γ_j A³ (¾ cos θ + ¼ cos 3θ):
    ///   Δη_j = −Γ_j [¾ A² x/(ω_j² − Ω_k²) + ¼ (4x³ − 3A²x)/(ω_j² − 9Ω_k²)];
    ///
    /// and their first and second derivatives in time along the oscillation
    /// (ẋ = ω u, u̇ = −ω x). A mode j within [`RESONANCE_GAP`] of 1:1 or 3:1
    /// with mode k is left out, as in [`driven_second_order`]. Units: B and
    /// Γ in 1/s² per (m·√kg)², so Δη is in m·√kg. Into s.wq, s.wqd, s.wqdd
    /// (Φ Δη, Φ Δη̇, Φ Δη̈: m, m/s, m/s²). No allocation.
    pub(crate) fn waveform(&self, q: &[f64], qd: &[f64], s: &mut AvgScratch) {
        let n = self.len();
        self.modal(q, qd, s);
        s.weta.fill(0.0);
        s.wetad.fill(0.0);
        s.wetadd.fill(0.0);
        for k in 0..n {
            let wk2 = self.w2[k];
            if wk2 <= 0.0 {
                continue;
            }
            let (big, big2) = (wk2.sqrt(), wk2);
            let (x, u) = (s.x[k], s.v[k] / big);
            let a2 = x * x + u * u;
            let c = -self.b[(k, k)] / (6.0 * wk2);
            s.weta[k] += c * x * u * u;
            s.wetad[k] += c * big * (u * u * u - 2.0 * x * x * u);
            s.wetadd[k] += c * big2 * (2.0 * x * x * x - 7.0 * x * u * u);
            // A² x = A³ cos θ and 4x³ − 3A²x = A³ cos 3θ, their rates
            let (c1, c3) = (a2 * x, 4.0 * x * x * x - 3.0 * a2 * x);
            let (r1, r3) = (big * a2 * u, big * u * (12.0 * x * x - 3.0 * a2));
            for j in 0..n {
                let wj2 = self.w2[j];
                let (d1, d3) = (wj2 - big2, wj2 - 9.0 * big2);
                if j == k || wj2 <= 0.0 || d1.abs() < RESONANCE_GAP * wk2 || d3.abs() < RESONANCE_GAP * wk2 {
                    continue;
                }
                let (g, p, r) = (self.gamma[(j, k)], 0.75 / d1, 0.25 / d3);
                s.weta[j] -= g * (p * c1 + r * c3);
                s.wetad[j] -= g * (p * r1 + r * r3);
                s.wetadd[j] += g * big2 * (p * c1 + 9.0 * r * c3);
            }
        }
        self.phi.gemv(s.wq.as_mut_slice(), 1.0, s.weta.as_slice(), 0.0);
        self.phi.gemv(s.wqd.as_mut_slice(), 1.0, s.wetad.as_slice(), 0.0);
        self.phi.gemv(s.wqdd.as_mut_slice(), 1.0, s.wetadd.as_slice(), 0.0);
    }

    /// The state whose outputs ([`Averaged::waveform`] added) are the
    /// physical start (q, q̇): q − Δq, q̇ − Δq̇ at it, to first order in the
    /// waveform (in place).
    pub(crate) fn start(&self, q: &mut [f64], qd: &mut [f64], s: &mut AvgScratch) {
        self.waveform(q, qd, s);
        let n = self.len();
        for i in 0..n {
            q[i] -= s.wq[i];
            qd[i] -= s.wqd[i];
        }
    }

    /// The frequency shifts δ_k (rad/s) at (q, q̇, Ω, Ω̇), by rising ω_k,0.
    #[cfg(test)]
    pub(crate) fn shifts_at(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut AvgScratch) -> Vec<f64> {
        self.state(q, qd, omega, omega_dot, s);
        s.d.iter().copied().collect()
    }

    /// The mode shapes at rest (columns, mass-normalised) and ω_k,0 (rad/s).
    #[cfg(test)]
    pub(crate) fn modes(&self) -> (&DMatrix<f64>, Vec<f64>) {
        (&*self.phi, self.w2.iter().map(|v| v.max(0.0).sqrt()).collect())
    }
}

#[cfg(test)]
mod tests {
    use crate::config::{Config, Level, Method};
    use crate::model::Plate;
    use crate::simulation::Simulation;

    fn config(level: Level, method: Method, rtol: f64) -> Config {
        let mut c = Config { level, ..Config::default() };
        c.solver.method = method;
        c.solver.rtol = Some(rtol);
        c
    }

    /// The modal coordinates η = Φᵀ M q (the modes of `avg`) along a free
    /// run of `plate` at rest from q, sampled every `dt` up to `t_end`.
    fn free_run(plate: Plate, avg: &super::Averaged, q: &[f64], t_end: f64, dt: f64) -> Vec<Vec<f64>> {
        let mut sim = Simulation::new(plate);
        sim.reset(0.0, q, &vec![0.0; q.len()]);
        let mut eta = Vec::new();
        sim.advance_observed(&|_| (0.0, 0.0), t_end, u64::MAX, dt, dt, &mut |_, q, _| {
            eta.push((&*avg.phit_m * nalgebra::DVector::from_column_slice(q)).iter().copied().collect());
        })
        .unwrap();
        eta
    }

    /// Mean angular frequency (rad/s) of the signal from its zero crossings.
    fn frequency(x: &[f64], dt: f64) -> f64 {
        let mut crossings = Vec::new();
        for i in 1..x.len() {
            if x[i - 1] * x[i] < 0.0 {
                crossings.push((i as f64 - 1.0 + x[i - 1] / (x[i - 1] - x[i])) * dt);
            }
        }
        let (first, last) = (crossings[0], crossings[crossings.len() - 1]);
        std::f64::consts::PI * (crossings.len() - 1) as f64 / (last - first)
    }

    /// The shift of the first mode's frequency that the level nonlinear
    /// shows in a free vibration from rest (zero crossings over 40 periods)
    /// is the averaged δ₁ of the start: alone at 0.05 h and 0.1 h to 0.01 %
    /// (measured 0.0037 % and 0.00088 %: the own shift to third order and
    /// the modes it drives; 0.0035 % and 0.0019 % without the third order,
    /// 0.013 % and 0.038 % also without the driven modes), and
    /// with the second mode carrying 0.1 h (the cross term B₁₂, first order
    /// only) to 1.5 % (measured 0.78 %). The coefficients from the membrane
    /// energy against an integration of the membrane force.
    #[test]
    fn frequency_shifts_match_free_vibrations_of_the_level_nonlinear() {
        let nl = Plate::new(&config(Level::Nonlinear, Method::Dop853, 1e-12));
        let avg_plate = Plate::new(&Config { level: Level::Averaged, ..Config::default() });
        let avg = avg_plate.averaged().unwrap();
        let (phi, w) = avg.modes();
        let h = nl.cfg.plate.h;
        let unit = |k: usize| h / phi.column(k).amax();
        let dt = 2.0 * std::f64::consts::PI / w[0] / 64.0;
        let t_end = 40.0 * 2.0 * std::f64::consts::PI / w[0];
        for (modes, bound, label) in [
            (vec![(0, 0.05 * unit(0))], 1e-4, "mode 1 alone at 0.05 h"),
            (vec![(0, 0.1 * unit(0))], 1e-4, "mode 1 alone at 0.1 h"),
            (vec![(0, 0.01 * unit(0)), (1, 0.1 * unit(1))], 0.015, "mode 1 at 0.01 h, mode 2 at 0.1 h"),
        ] {
            let mut q = vec![0.0; avg.len()];
            for &(k, a) in &modes {
                for i in 0..q.len() {
                    q[i] += a * phi[(i, k)];
                }
            }
            let eta = free_run(nl.clone(), avg, &q, t_end, dt);
            let x: Vec<f64> = eta.iter().map(|e| e[0]).collect();
            let shift = frequency(&x, dt) - w[0];
            let mut s = avg_plate.scratch();
            let d = avg.shifts_at(&q, &vec![0.0; q.len()], 0.0, 0.0, &mut s.avg)[0];
            assert!(
                shift > 0.0 && ((shift - d) / d).abs() < bound,
                "{label}: measured shift {shift} rad/s, averaged {d}"
            );
        }
    }

    /// w_probe every `dt` of a run of `cfg` from its start under `hub`.
    fn probe(cfg: &Config, hub: &dyn Fn(f64) -> (f64, f64), t_end: f64, dt: f64) -> Vec<f64> {
        let mut sim = Simulation::new(Plate::new(cfg));
        let mut out = Vec::new();
        let probe = sim.plate.asm.probe.clone();
        sim.advance_observed(hub, t_end, u64::MAX, dt, dt, &mut |_, q, _| {
            out.push(probe.dot(&nalgebra::DVector::from_column_slice(q)))
        })
        .unwrap();
        out
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        let m = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        a.iter().zip(b).fold(0.0f64, |e, (x, y)| e.max((x - y).abs())) / m
    }

    fn paper_start(level: Level, method: Method, rtol: f64) -> Config {
        let mut c = config(level, method, rtol);
        c.initial.q = vec![0.0; 9];
        c.initial.q[0] = 0.1 * c.plate.h;
        c
    }

    /// The paper's spin-up with q₁(0) = 0.1 h over 0.2 s (300 periods of
    /// the first mode): the level averaged stays within 0.5 % of the level
    /// nonlinear where the stiffened level, without the 0.5 % frequency
    /// shift, is off by more than its own amplitude; its split flow (`auto`)
    /// and its equation integrated by DOP853 agree to 1e-6.
    #[test]
    fn the_paper_scene_tracks_the_level_nonlinear() {
        let hub = |t: f64| crate::hub::Scene::paper().profile.eval(t);
        let (t_end, dt) = (0.2, 1e-3);
        let nl = probe(&paper_start(Level::Nonlinear, Method::Dop853, 1e-11), &hub, t_end, dt);
        let st = probe(&paper_start(Level::Stiffened, Method::Auto, 1e-10), &hub, t_end, dt);
        let split = probe(&paper_start(Level::Averaged, Method::Auto, 1e-10), &hub, t_end, dt);
        let ode = probe(&paper_start(Level::Averaged, Method::Dop853, 1e-12), &hub, t_end, dt);
        let (e_st, e_av, e_split) = (max_diff(&st, &nl), max_diff(&split, &nl), max_diff(&split, &ode));
        assert!(e_st > 1.0, "stiffened against nonlinear: {e_st}");
        assert!(e_av < 0.005, "averaged against nonlinear: {e_av}");
        assert!(e_split < 1e-6, "split flow against the averaged equation: {e_split}");
    }

    /// The waveform on the outputs (`Averaged::waveform`): the paper's
    /// spin-up from q₁(0) = 0.1 h over its first 20 ms (five periods of the
    /// first mode), w_probe of the level averaged started at
    /// `Plate::start_state`, against the level nonlinear. The outputs carry
    /// mode 1's third harmonic and mode (3,1)'s response to mode 1's cube:
    /// 7.6e-5 of the peak off (measured; bound 2e-4), where probe·q of the
    /// same run, without them, is 1.7e-3 off; at t = 0 the outputs are the
    /// given start (4e-16 of it, measured: mode 1 starts at rest, where its
    /// own harmonic vanishes).
    #[test]
    fn the_waveform_restores_the_harmonics() {
        use crate::model::outputs::OutputGroups;
        let hub = |t: f64| crate::hub::Scene::paper().profile.eval(t);
        let (t_end, dt) = (0.02, 2e-5);
        let nl = probe(&paper_start(Level::Nonlinear, Method::Dop853, 1e-12), &hub, t_end, dt);
        let cfg = paper_start(Level::Averaged, Method::Auto, 1e-10);
        let plate = Plate::new(&cfg);
        let mut sim = Simulation::new(plate.clone());
        let (w0, wd0) = hub(0.0);
        assert!(sim.settle_start(w0, wd0));
        let mut s = plate.scratch();
        let pr = plate.asm.probe.clone();
        let start = plate.outputs_in(sim.q(), sim.qd(), w0, wd0, OutputGroups::PROBE, &mut s).w_probe;
        let given = pr.dot(&nalgebra::DVector::from_column_slice(&cfg.initial.q));
        assert!(((start - given) / given).abs() < 1e-7, "the outputs at the start: {start} m, given {given} m");
        let (mut with, mut without) = (Vec::new(), Vec::new());
        sim.advance_observed(&hub, t_end, u64::MAX, dt, dt, &mut |t, q, qd| {
            let (om, omd) = hub(t);
            with.push(plate.outputs_in(q, qd, om, omd, OutputGroups::PROBE, &mut s).w_probe);
            without.push(pr.dot(&nalgebra::DVector::from_column_slice(q)));
        })
        .unwrap();
        let (e_with, e_without) = (max_diff(&with, &nl), max_diff(&without, &nl));
        assert!(e_with < 2e-4, "w_probe with the waveform against nonlinear: {e_with}");
        assert!(e_without > 1e-3, "probe·q without it: {e_without}");
    }

    /// The paper's spin-up from q₁(0) = 0.1 h over its first second (1550
    /// periods of mode 1): the outputs of the level averaged stay within
    /// 1.2e-4 of the level nonlinear's peak (7.4e-5 measured, the waveform's
    /// own error, as over the first 20 ms), where with mode 1's own shift to
    /// second order only (1.7e-7 of its frequency off) the phase drifts to
    /// 2.9e-4 (measured with [`THIRD_ORDER`] = 0).
    #[test]
    fn the_paper_scene_keeps_its_phase_over_a_second() {
        use crate::model::outputs::OutputGroups;
        let hub = |t: f64| crate::hub::Scene::paper().profile.eval(t);
        let (t_end, dt) = (1.0, 1e-3);
        let nl = probe(&paper_start(Level::Nonlinear, Method::Dop853, 1e-12), &hub, t_end, dt);
        let plate = Plate::new(&paper_start(Level::Averaged, Method::Auto, 1e-10));
        let mut sim = Simulation::new(plate.clone());
        let (w0, wd0) = hub(0.0);
        assert!(sim.settle_start(w0, wd0));
        let mut s = plate.scratch();
        let mut av = Vec::new();
        sim.advance_observed(&hub, t_end, u64::MAX, dt, dt, &mut |t, q, qd| {
            let (om, omd) = hub(t);
            av.push(plate.outputs_in(q, qd, om, omd, OutputGroups::PROBE, &mut s).w_probe);
        })
        .unwrap();
        let e = max_diff(&av, &nl);
        assert!(e < 1.2e-4, "averaged against nonlinear over 1 s: {e}");
    }

    /// A hard spin-up from rest whose acceleration rises smoothly to
    /// 4000 rad/s² over 40 ms (ten periods of the first mode) and stays:
    /// a quasi-static deflection under the Euler load of 0.065 h and almost
    /// no vibration, which the von Kármán terms harden (the level nonlinear
    /// is 9.7e-3 of the peak off the level stiffened). The averaged terms
    /// take the deflection for an amplitude and give ¾ of that hardening
    /// (a Duffing term averaged at a turning point), so the level averaged
    /// is 2.5e-3 off the level nonlinear (measured; bound 0.35 of the
    /// stiffened level's miss), and the split flow follows the equation
    /// (5.8e-5 measured) because it turns each mode about the centre the
    /// equation has.
    #[test]
    fn a_quasi_static_deflection_is_hardened() {
        let (a, tr) = (4000.0, 0.04);
        let pi = std::f64::consts::PI;
        let hub = move |t: f64| {
            if t < tr {
                (0.5 * a * (t - tr / pi * (pi * t / tr).sin()), 0.5 * a * (1.0 - (pi * t / tr).cos()))
            } else {
                (0.5 * a * tr + a * (t - tr), a)
            }
        };
        let (t_end, dt) = (0.06, 1e-4);
        let st = probe(&config(Level::Stiffened, Method::Dop853, 1e-12), &hub, t_end, dt);
        let nl = probe(&config(Level::Nonlinear, Method::Dop853, 1e-12), &hub, t_end, dt);
        let split = probe(&config(Level::Averaged, Method::Auto, 1e-10), &hub, t_end, dt);
        let ode = probe(&config(Level::Averaged, Method::Dop853, 1e-12), &hub, t_end, dt);
        let peak = st.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(peak > 0.05 * 0.02, "static deflection {peak} m");
        let miss = max_diff(&st, &nl);
        assert!(miss > 5e-3, "the hardening of the level nonlinear: {miss}");
        assert!(max_diff(&ode, &nl) < 0.35 * miss, "equation: {} (stiffened {miss})", max_diff(&ode, &nl));
        assert!(max_diff(&split, &nl) < 0.35 * miss, "split flow: {} (stiffened {miss})", max_diff(&split, &nl));
        assert!(max_diff(&split, &ode) < 2e-4, "split flow against the equation: {}", max_diff(&split, &ode));
    }

    /// The fast spin-up of docs/bench/model_levels.md (to ω₁/2 in 40 ms from
    /// q₁ = 0.1 h, a forced deflection of ~0.5 h) through 1 ms intervals,
    /// far outside the weakly nonlinear range: the split flow, which turns
    /// each mode about the stiffened level's centre with the phase average
    /// of the correction, stays closer to the level nonlinear than the
    /// level stiffened does (w_probe 0.16 against 0.77 of the peak,
    /// measured; bound 0.3 of the stiffened level's miss).
    #[test]
    fn the_split_flow_holds_a_fast_forced_spin_up() {
        let scene = crate::hub::Scene::from_json(
            r#"{"profile": "spinup", "omega_s": 772.3839658188832, "t_ramp": 0.04, "t_end": 0.05, "dt_out": 0.001}"#,
        )
        .unwrap();
        let hub = |t: f64| scene.profile.eval(t);
        let run = |level, method, rtol| probe(&paper_start(level, method, rtol), &hub, scene.t_end, scene.dt_out);
        let nl = run(Level::Nonlinear, Method::Dop853, 1e-10);
        let st = run(Level::Stiffened, Method::Auto, 1e-8);
        let split = run(Level::Averaged, Method::Auto, 1e-8);
        let miss = max_diff(&st, &nl);
        assert!(miss > 0.5, "stiffened against nonlinear: {miss}");
        assert!(max_diff(&split, &nl) < 0.3 * miss, "split flow: {} (stiffened {miss})", max_diff(&split, &nl));
    }

    /// A saved split-flow run continues bit for bit after a restore.
    #[test]
    fn the_split_flow_restores_bit_for_bit() {
        let hub = |t: f64| crate::hub::Scene::paper().profile.eval(t);
        let mut sim = Simulation::new(Plate::new(&paper_start(Level::Averaged, Method::Auto, 1e-8)));
        for k in 1..=20 {
            sim.advance(&hub, k as f64 * 1e-3, u64::MAX).unwrap();
        }
        let saved = sim.save();
        for k in 21..=40 {
            sim.advance(&hub, k as f64 * 1e-3, u64::MAX).unwrap();
        }
        let first: Vec<f64> = sim.q().iter().chain(sim.qd()).copied().collect();
        sim.restore(&saved).unwrap();
        for k in 21..=40 {
            sim.advance(&hub, k as f64 * 1e-3, u64::MAX).unwrap();
        }
        let again: Vec<f64> = sim.q().iter().chain(sim.qd()).copied().collect();
        assert_eq!(
            first.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            again.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
    /// Absurd amplitudes end a split-flow call with an error and the state
    /// of its start, never a hang: a shift whose 0.1 rad turn takes less
    /// than the resolution of t is StepSizeTooSmall, more intervals than
    /// `max_steps` TooManySteps.
    #[test]
    fn absurd_amplitudes_are_errors_not_hangs() {
        use crate::integrators::IntegrationError;
        let hub = |_: f64| (0.0, 0.0);
        for (q1, t0, max_steps, tiny_step) in [(1e6, 1.0, 1000, true), (0.2, 0.0, 100, false)] {
            let mut sim = Simulation::new(Plate::new(&config(Level::Averaged, Method::Auto, 1e-8)));
            let mut q = vec![0.0; 9];
            q[0] = q1;
            sim.reset(t0, &q, &[0.0; 9]);
            let r = sim.advance(&hub, t0 + 1e-3, max_steps);
            match (r, tiny_step) {
                (Err(IntegrationError::StepSizeTooSmall { .. }), true)
                | (Err(IntegrationError::TooManySteps { .. }), false) => {}
                (r, _) => panic!("q1 = {q1}: {r:?}"),
            }
            assert_eq!((sim.t(), sim.q()[0], sim.qd()[0]), (t0, q1, 0.0), "the state of the call's start");
        }
    }

    /// J_eff at the level averaged is the slope of τ in Ω̇: the analytic
    /// value (the stiffened level's plus the tangent of the averaged terms)
    /// against a 5-point difference of τ with a small step, where the
    /// averaged terms change J_eff by far more than the bound (so a missing
    /// or wrong tangent fails), on the paper's plate and on a cantilever
    /// with a tilted axis (Coriolis, non-diagonal modes).
    #[test]
    fn averaged_j_eff_is_the_slope() {
        use crate::model::outputs::OutputGroups;
        for json in [
            r#"{"level": "averaged"}"#,
            r#"{"level": "averaged", "boundary": "cfff", "inplane": "root", "hub": {"R": 0.2, "theta": 0.7}, "modes": {"transverse": [3, 2]}}"#,
        ] {
            let c: Config = serde_json::from_str(json).unwrap();
            let mut cs = c.clone();
            cs.level = Level::Stiffened;
            let (p, ps) = (Plate::new(&c), Plate::new(&cs));
            let n = p.nd;
            let (mut s, mut ss) = (p.scratch(), ps.scratch());
            for (k, (om, omd)) in [(0.0, 0.0), (30.0, 400.0), (-60.0, -2e3), (100.0, 4e3)].into_iter().enumerate() {
                let q: Vec<f64> = (0..n)
                    .map(|i| {
                        c.plate.h * (0.2 + 0.1 * k as f64) / (1.0 + i as f64) * if i % 2 == 0 { 1.0 } else { -1.0 }
                    })
                    .collect();
                let qd: Vec<f64> = (0..n).map(|i| 50.0 * c.plate.h * (i as f64 - 0.5) * (1.0 + k as f64)).collect();
                let analytic = p.outputs_in(&q, &qd, om, omd, OutputGroups::J_EFF, &mut s).j_eff;
                let stiffened = ps.outputs_in(&q, &qd, om, omd, OutputGroups::J_EFF, &mut ss).j_eff;
                let dw = 1e-3 * f64::max(f64::abs(omd), 1.0);
                let t: Vec<f64> =
                    [2.0, 1.0, -1.0, -2.0].iter().map(|m| p.torque(&q, &qd, om, omd + m * dw, &mut s).0).collect();
                let slope = (-t[0] + 8.0 * t[1] - 8.0 * t[2] + t[3]) / (12.0 * dw);
                let bound = 1e-7 * p.asm.j0;
                println!(
                    "{json} {om} {omd}: err {:e} diff {:e} j0 {}",
                    (analytic - slope) / p.asm.j0,
                    (analytic - stiffened) / p.asm.j0,
                    p.asm.j0
                );
                assert!((analytic - slope).abs() < bound, "{json} ω {om} ω̇ {omd}: {analytic} vs {slope}");
                let mut cn = c.clone();
                cn.level = Level::Nonlinear;
                let pn = Plate::new(&cn);
                let mut sn = pn.scratch();
                let nonlinear = pn.outputs_in(&q, &qd, om, omd, OutputGroups::J_EFF, &mut sn).j_eff;
                // the level nonlinear's J_eff (measured ≤ 5.6e-3 off here, at
                // 0.2–0.5 h)
                assert!(
                    (analytic - nonlinear).abs() < 1e-2 * nonlinear,
                    "{json} ω {om} ω̇ {omd}: {analytic} vs nonlinear {nonlinear} (stiffened {stiffened})"
                );
            }
        }
    }
}

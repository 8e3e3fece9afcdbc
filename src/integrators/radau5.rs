//! RADAU5: the 3-stage Radau IIA implicit Runge–Kutta method of order 5
//! (L-stable, stiffly accurate), after Hairer & Wanner, *Solving ODEs II*,
//! §IV.8 and their code RADAU5:
//!
//! - the stage system `Z = h (A⊗I) F(Z)` is transformed with the
//!   eigen-decomposition `T⁻¹ A⁻¹ T = diag(γ, [[α, −β], [β, α]])`, so each
//!   simplified-Newton iteration solves one real system `(γ/h I − J)` and
//!   one complex system `((α + iβ)/h I − J)` of size `n`;
//! - the Jacobian `J` ([`OdeSystem::jacobian`], by default forward
//!   differences) is evaluated at a step start and reused over later steps
//!   (and calls) while the Newton iteration converges fast (θ ≤ 0.001);
//!   the matrices are refactorised when `h` changes (a change of the
//!   proposal by a factor in [1, 1.2] is ignored when the Jacobian is kept,
//!   so that the factors can be reused);
//! - Newton is stopped by the convergence-rate estimate
//!   (`θ/(1−θ)·‖ΔW‖ ≤ κ`, κ = max(10ε/rtol', min(0.03, √rtol')), at most 7
//!   iterations); a slow or diverging iteration shrinks the step;
//! - starting values are extrapolated from the collocation polynomial of
//!   the previous step;
//! - the error estimate is `(γ/h I − J)⁻¹ (f(y0) + Σ d_i z_i / h)` (order 3
//!   embedded formula, filtered), with one more correction at the first step
//!   and after a rejection;
//! - step control: Hairer's formula with the Gustafsson predictive
//!   (PI) controller, factors limited to [0.2, 8];
//! - dense output from the collocation polynomial (continuous order 3,
//!   exact at the step ends and at `t0 + c_i h`).
//!
//! **Tolerances.** As in RADAU5 the user tolerances are transformed before
//! use, `rtol' = 0.1·rtol^(2/3)`, `atol' = rtol'·atol/rtol`, because the
//! embedded estimate (local order 4) overestimates the error of the
//! order-5 solution; the transformed tolerances are the ones for which the
//! weighted RMS norm of the estimate is kept below 1.
//!
//! **Co-simulation behaviour**, as for the explicit methods
//! ([`super::Dopri5`]): `f(t, y)` is re-evaluated at the start of every
//! `advance` (inputs may have changed); the last step of a call lands on
//! `t_end` and the unshortened proposal is kept; on any error the whole
//! state (including the Jacobian and the collocation polynomial) is
//! restored; `save` returns everything needed to continue bit for bit — it
//! therefore contains the Jacobian (`dim²` numbers). The LU factors are not
//! saved: they are recomputed from the saved Jacobian and step size on the
//! next use (deterministically, so the continuation is bit-identical); such
//! a rebuild after `restore` or a failed call is not counted in
//! [`Stats::lu_decompositions`].
//!
//! The Jacobian is kept across calls too: inputs that change between calls
//! show up as slower Newton convergence, which triggers a re-evaluation.
//!
//! **Jacobian accuracy.** The default forward-difference Jacobian has
//! errors of about `√ε·‖J‖`; for a structure with `ω_fast/ω_slow = r` that
//! is `≈ 1.5e-8·r²` relative to the slow dynamics. On a two-mode test
//! structure (rtol 1e-8) it costs nothing up to r = 1e3, only extra
//! Jacobian evaluations at r = 1e4–3e4, and many rejected steps with a 30×
//! larger error at r = 1e5 (the plate's in-plane/transverse ratio is ~1e2):
//! for such systems override [`OdeSystem::jacobian`]. Rounding in `f`
//! itself (`≈ ε·r²` relative to the slow forces) is a floor for any
//! tolerance; below it steps are rejected in large numbers.
//!
//! **Allocation.** All buffers (including the LU factors) are allocated by
//! [`Radau5::new`]; `advance` does not allocate (the factorisation is done
//! in place, see [`super::dense_lu`]), unless the system's own `jacobian`
//! does.
//!
//! **Counting.** `steps_rejected` counts error-test failures and Newton
//! failures (each also counts against `max_steps`); `rhs_evaluations`
//! includes the finite-difference Jacobian evaluations.

// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use nalgebra::{Complex, DMatrix, Matrix3, Vector3};

use super::dense_lu::DenseLu;
use super::rk_common::{all_finite, eval, initial_step, on_grid, report_step, step_too_small, Observer};
use super::state::{guarded_call, Rollback, SavedIntegrator, SavedRadau5, StepState};
use super::{IntegrationError, Integrator, Observations, OdeSystem, Tolerances};

/// Maximum number of Newton iterations per step (RADAU5's NIT).
const NIT: usize = 7;
/// Jacobian is kept when the Newton convergence rate θ is at most this.
const THET: f64 = 0.001;
const SAFE: f64 = 0.9;
/// Step-size ratio limits h_new/h ∈ [FAC_MIN, FAC_MAX].
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 8.0;
/// The step size is left unchanged if h_new/h ∈ [QUOT1, QUOT2] (and the
/// Jacobian is kept), to reuse the factorisation.
const QUOT1: f64 = 1.0;
const QUOT2: f64 = 1.2;
/// Extrapolating the collocation polynomial further than this many previous
/// step lengths is not trusted: zero starting values instead.
const MAX_EXTRAPOLATION: f64 = 8.0;
const UROUND: f64 = f64::EPSILON;
/// The factorisation for step size `h_lu` is used for steps `h` with
/// `|h − h_lu| ≤ LU_REUSE_RTOL·h_lu` (the Newton iteration then converges
/// at a rate of that order; the error filter changes by as little).
const LU_REUSE_RTOL: f64 = 1e-9;

/// Constants of the 3-stage Radau IIA method, computed from their
/// definitions (see [`Coeffs::compute`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Coeffs {
    /// Nodes c1 = (4 − √6)/10, c2 = (4 + √6)/10 (c3 = 1).
    pub c1: f64,
    pub c2: f64,
    /// Runge–Kutta matrix (row-major) and its inverse (kept for the
    /// verification tests).
    #[cfg_attr(not(test), allow(dead_code))]
    pub a: [[f64; 3]; 3],
    #[cfg_attr(not(test), allow(dead_code))]
    pub ainv: [[f64; 3]; 3],
    /// Eigenvalues of A⁻¹: real γ and complex pair α ± iβ (β > 0).
    pub gamma: f64,
    pub alpha: f64,
    pub beta: f64,
    /// `T⁻¹ A⁻¹ T = [[γ, 0, 0], [0, α, −β], [0, β, α]]` (row-major),
    /// normalised as in Hairer: first column of unit 2-norm with positive
    /// last entry, `t2 − i t3` the eigenvector of α + iβ with last entry 1.
    pub t: [[f64; 3]; 3],
    pub ti: [[f64; 3]; 3],
    /// Error estimator: `err = (γ/h I − J)⁻¹ (f0 + Σ dd_i z_i / h)`.
    pub dd: [f64; 3],
}

fn to_rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = m[(i, j)];
        }
    }
    r
}

impl Coeffs {
    /// - A from the collocation conditions `Σ_j a_ij c_j^(k−1) = c_i^k / k`,
    ///   k = 1..3 (Radau IIA);
    /// - the eigenvalues of A⁻¹ from nalgebra's Schur decomposition, the
    ///   eigenvectors as null vectors of `A⁻¹ − λI`;
    /// - the embedded formula `ŷ1 = y0 + h (γ0 f(x0, y0) + Σ b̂_i f(g_i))`,
    ///   γ0 = 1/γ, with b̂ of order 3 (`γ0·[k=1] + Σ b̂_i c_i^(k−1) = 1/k`,
    ///   k = 1..3); `ŷ1 − y1 = γ0 h f0 + Σ_j e_j z_j` with
    ///   `e = (b̂ − b)ᵀ A⁻¹` (b = last row of A), and dd = γ e.
    pub(crate) fn compute() -> Coeffs {
        let s6 = 6f64.sqrt();
        let c = [(4.0 - s6) / 10.0, (4.0 + s6) / 10.0, 1.0];
        let vand = Matrix3::from_fn(|k, j| c[j].powi(k as i32));
        let vlu = vand.lu();
        let mut a = Matrix3::zeros();
        for i in 0..3 {
            let rhs = Vector3::from_fn(|k, _| c[i].powi(k as i32 + 1) / (k as f64 + 1.0));
            let row = vlu.solve(&rhs).expect("Vandermonde matrix of distinct nodes");
            for j in 0..3 {
                a[(i, j)] = row[j];
            }
        }
        let ainv = a.try_inverse().expect("Radau IIA matrix is invertible");
        let ev = ainv.complex_eigenvalues();
        let (mut ir, mut ic) = (0, 0);
        for k in 0..3 {
            if ev[k].im.abs() < ev[ir].im.abs() {
                ir = k;
            }
            if ev[k].im > ev[ic].im {
                ic = k;
            }
        }
        let gamma = ev[ir].re;
        let lam = ev[ic];
        // null vector of (A⁻¹ − λI) with last component 1
        let null_vec = |l: Complex<f64>| -> [Complex<f64>; 3] {
            let m =
                |i: usize, j: usize| Complex::new(ainv[(i, j)], 0.0) - if i == j { l } else { Complex::new(0.0, 0.0) };
            let det = m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0);
            let (r0, r1) = (-m(0, 2), -m(1, 2));
            let v0 = (r0 * m(1, 1) - m(0, 1) * r1) / det;
            let v1 = (m(0, 0) * r1 - m(1, 0) * r0) / det;
            [v0, v1, Complex::new(1.0, 0.0)]
        };
        let vr = null_vec(Complex::new(gamma, 0.0));
        let nr = (vr.iter().map(|z| z.re * z.re).sum::<f64>()).sqrt();
        let vc = null_vec(lam);
        let t = Matrix3::from_fn(|i, j| match j {
            0 => vr[i].re / nr,
            1 => vc[i].re,
            _ => -vc[i].im,
        });
        let ti = t.try_inverse().expect("eigenvector matrix is invertible");
        // embedded formula
        let gamma0 = 1.0 / gamma;
        let m = Matrix3::from_fn(|k, j| c[j].powi(k as i32));
        let bhat =
            m.lu().solve(&Vector3::new(1.0 - gamma0, 0.5, 1.0 / 3.0)).expect("Vandermonde matrix of distinct nodes");
        let mut dd = [0.0; 3];
        for (j, d) in dd.iter_mut().enumerate() {
            let e: f64 = (0..3).map(|i| (bhat[i] - a[(2, i)]) * ainv[(i, j)]).sum();
            *d = gamma * e;
        }
        Coeffs {
            c1: c[0],
            c2: c[1],
            a: to_rows(&a),
            ainv: to_rows(&ainv),
            gamma,
            alpha: lam.re,
            beta: lam.im,
            t: to_rows(&t),
            ti: to_rows(&ti),
            dd,
        }
    }
}

/// The RADAU5 tolerance transformation (see the module documentation).
fn internal_tol(tol: &Tolerances) -> Tolerances {
    if tol.rtol > 0.0 {
        let rtol = tol.rtol.max(10.0 * UROUND);
        let r = 0.1 * rtol.powf(2.0 / 3.0);
        Tolerances { rtol: r, atol: r * (tol.atol / rtol) }
    } else {
        Tolerances { rtol: 0.0, atol: 0.1 * tol.atol.powf(2.0 / 3.0) }
    }
}

/// Newton stopping tolerance κ for the (transformed) tolerances.
fn newton_tol(tol: &Tolerances) -> f64 {
    let r = if tol.rtol > 0.0 { tol.rtol } else { tol.atol };
    (10.0 * UROUND / r).max(0.03f64.min(r.sqrt()))
}

/// History carried from step to step (and call to call); saved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct History {
    /// Newton convergence-rate memory `θ/(1−θ)` (RADAU5's FACCON).
    faccon: f64,
    /// Step size and error of the last accepted step (Gustafsson).
    h_acc: f64,
    err_acc: f64,
    /// Size of the last accepted step (of the collocation polynomial in
    /// `cont`); 0 = none (zero starting values).
    h_old: f64,
    /// Step size of the current factorisation; 0 = none.
    h_lu: f64,
    /// The Jacobian must be recomputed before the next step.
    need_jac: bool,
}

impl History {
    fn initial() -> Self {
        History { faccon: 1.0, h_acc: 0.0, err_acc: 1e-2, h_old: 0.0, h_lu: 0.0, need_jac: true }
    }
}

/// Result of one attempted step.
enum Attempt {
    /// Newton failed (slow convergence, divergence, singular matrix or a
    /// non-finite stage value): retry with `h·fac`.
    NewtonFailed { fac: f64, non_finite: bool },
    /// Newton converged after `newt` iterations with rate `theta`; `err` is
    /// the error norm.
    Converged { err: f64, newt: usize, theta: f64 },
}

/// Radau IIA (order 5) integrator for stiff systems, with dense output.
pub struct Radau5 {
    /// t, y, step proposal (0: the starting-step algorithm on the next
    /// call), user tolerances, counters and their rollback copy.
    state: StepState,
    k: Coeffs,
    hist: History,
    /// Maximum number of Newton iterations per step (RADAU5's NIT = 7).
    nit: usize,
    /// Collocation polynomial of the last accepted step (divided
    /// differences, see `dense_eval`).
    cont: [Vec<f64>; 3],
    jac: DMatrix<f64>,
    /// `γ/h I − J` and `(α + iβ)/h I − J`, factorised for `hist.h_lu`.
    e1: DenseLu<f64>,
    e2: DenseLu<Complex<f64>>,
    /// The factors must be rebuilt (same J and h_lu) before use.
    lu_stale: bool,
    dense_valid: bool,
    // scratch
    f0: Vec<f64>,
    scal: Vec<f64>,
    z: [Vec<f64>; 3],
    w: [Vec<f64>; 3],
    f: [Vec<f64>; 3],
    cbuf: Vec<Complex<f64>>,
    ytmp: Vec<f64>,
    errv: Vec<f64>,
    ez: Vec<f64>,
    jac_work: Vec<f64>,
    // rollback copies (beyond those of `state`)
    cont_backup: [Vec<f64>; 3],
    jac_backup: DMatrix<f64>,
    jac_backed_up: bool,
}

impl Radau5 {
    /// Integrator for a system of dimension `dim`; state starts at t = 0,
    /// y = 0 (call [`Integrator::reset`]). Allocates all work space,
    /// including three `dim × dim` matrices (real, Jacobian backup) and one
    /// complex one.
    pub fn new(dim: usize, tol: Tolerances) -> Self {
        let z = || vec![0.0; dim];
        Radau5 {
            state: StepState::new(dim, tol),
            k: Coeffs::compute(),
            hist: History::initial(),
            nit: NIT,
            cont: [z(), z(), z()],
            jac: DMatrix::zeros(dim, dim),
            e1: DenseLu::new(dim),
            e2: DenseLu::new(dim),
            lu_stale: false,
            dense_valid: false,
            f0: z(),
            scal: z(),
            z: [z(), z(), z()],
            w: [z(), z(), z()],
            f: [z(), z(), z()],
            cbuf: vec![Complex::new(0.0, 0.0); dim],
            ytmp: z(),
            errv: z(),
            ez: z(),
            jac_work: vec![0.0; 2 * dim],
            cont_backup: [z(), z(), z()],
            jac_backup: DMatrix::zeros(dim, dim),
            jac_backed_up: false,
        }
    }

    /// Current step-size proposal (0 if not yet known).
    pub fn step_size(&self) -> f64 {
        self.state.h
    }

    /// Interval `[t0, t0 + h]` of the last accepted step, if its dense
    /// output is available.
    pub fn dense_interval(&self) -> Option<(f64, f64)> {
        self.dense_valid.then_some((self.state.t - self.hist.h_old, self.state.t))
    }

    /// Evaluate the collocation polynomial of the last accepted step at `t`
    /// into `out` (exact step-end value at its right end). Returns false
    /// (and leaves `out` alone) if no dense output is available.
    /// Extrapolates outside the step interval.
    pub fn dense_output(&self, t: f64, out: &mut [f64]) -> bool {
        if !self.dense_valid {
            return false;
        }
        if t == self.state.t {
            out.copy_from_slice(&self.state.y);
        } else {
            dense_eval(&self.k, &self.cont, &self.state.y, self.state.t, self.hist.h_old, t, out);
        }
        true
    }

    /// Evaluate the Jacobian at the current point (`f0` = f(t, y) in place).
    fn compute_jacobian(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError> {
        if !self.jac_backed_up {
            self.jac_backup.copy_from(&self.jac);
            self.jac_backed_up = true;
        }
        let nev = sys.jacobian(self.state.t, &self.state.y, &self.f0, &mut self.jac, &mut self.jac_work);
        self.state.stats.rhs_evaluations += nev;
        self.state.stats.jacobian_evaluations += 1;
        self.hist.need_jac = false;
        self.hist.h_lu = 0.0;
        if all_finite(self.jac.as_slice()) {
            Ok(())
        } else {
            Err(IntegrationError::NonFinite { t: self.state.t })
        }
    }

    /// Build and factorise `γ/h I − J` and `(α + iβ)/h I − J`.
    fn factorize(&mut self, h: f64) -> bool {
        let n = self.state.dim();
        let (fac1, alphn, betan) = (self.k.gamma / h, self.k.alpha / h, self.k.beta / h);
        let jac = self.jac.as_slice();
        {
            let m1 = self.e1.matrix_mut().as_mut_slice();
            for (x, &j) in m1.iter_mut().zip(jac) {
                *x = -j;
            }
            for i in 0..n {
                m1[i * n + i] += fac1;
            }
        }
        {
            let m2 = self.e2.matrix_mut().as_mut_slice();
            for (x, &j) in m2.iter_mut().zip(jac) {
                *x = Complex::new(-j, 0.0);
            }
            for i in 0..n {
                m2[i * n + i] += Complex::new(alphn, betan);
            }
        }
        self.e1.factor() && self.e2.factor()
    }

    /// Attempt one step of size `h` from `(t, y)` (`f0` = f(t, y), Jacobian
    /// in place): factorisation if needed, starting values, simplified
    /// Newton iteration, error estimate. Leaves the stage increments in `z`.
    fn attempt(&mut self, sys: &mut dyn OdeSystem, h: f64, tol: &Tolerances, fnewt: f64, rejected: bool) -> Attempt {
        let n = self.state.dim();
        // ---- iteration matrices (kept if h differs from their step size
        // only by round-off, e.g. equal communication intervals)
        let h_lu = self.hist.h_lu;
        let matches = h_lu > 0.0 && (h - h_lu).abs() <= LU_REUSE_RTOL * h_lu;
        if self.lu_stale || !matches {
            let h_f = if matches { h_lu } else { h };
            let ok = self.factorize(h_f);
            if !matches {
                self.state.stats.lu_decompositions += 1;
            }
            self.lu_stale = false;
            if !ok {
                self.hist.h_lu = 0.0;
                return Attempt::NewtonFailed { fac: 0.5, non_finite: false };
            }
            self.hist.h_lu = h_f;
        }
        let k = self.k;
        let (t0, y) = (self.state.t, &self.state.y);
        for (s, &yi) in self.scal.iter_mut().zip(y) {
            *s = tol.atol + tol.rtol * yi.abs();
        }
        // ---- starting values from the collocation polynomial
        let [z1, z2, z3] = &mut self.z;
        let [w1, w2, w3] = &mut self.w;
        let ratio = if self.hist.h_old > 0.0 { h / self.hist.h_old } else { f64::INFINITY };
        if ratio <= MAX_EXTRAPOLATION {
            let (c1m1, c2m1) = (k.c1 - 1.0, k.c2 - 1.0);
            let cq = [k.c1 * ratio, k.c2 * ratio, ratio];
            let [a1, a2, a3] = &self.cont;
            let ti = &k.ti;
            for i in 0..n {
                let (ak1, ak2, ak3) = (a1[i], a2[i], a3[i]);
                let zq = |q: f64| q * (ak1 + (q - c2m1) * (ak2 + (q - c1m1) * ak3));
                let (zz1, zz2, zz3) = (zq(cq[0]), zq(cq[1]), zq(cq[2]));
                z1[i] = zz1;
                z2[i] = zz2;
                z3[i] = zz3;
                w1[i] = ti[0][0] * zz1 + ti[0][1] * zz2 + ti[0][2] * zz3;
                w2[i] = ti[1][0] * zz1 + ti[1][1] * zz2 + ti[1][2] * zz3;
                w3[i] = ti[2][0] * zz1 + ti[2][1] * zz2 + ti[2][2] * zz3;
            }
        } else {
            for v in [z1, z2, z3, w1, w2, w3] {
                v.fill(0.0);
            }
        }
        // ---- simplified Newton iteration
        let (fac1, alphn, betan) = (k.gamma / h, k.alpha / h, k.beta / h);
        let ct = [t0 + k.c1 * h, t0 + k.c2 * h, t0 + h];
        self.hist.faccon = self.hist.faccon.max(UROUND).powf(0.8);
        let mut theta = THET;
        let (mut dynold, mut thqold) = (0.0f64, 0.0f64);
        let mut newt = 0usize;
        loop {
            if newt >= self.nit {
                return Attempt::NewtonFailed { fac: 0.5, non_finite: false };
            }
            for (s, &ts) in ct.iter().enumerate() {
                for ((yt, &yi), &zi) in self.ytmp.iter_mut().zip(&self.state.y).zip(&self.z[s]) {
                    *yt = yi + zi;
                }
                sys.rhs(ts, &self.ytmp, &mut self.f[s]);
                self.state.stats.rhs_evaluations += 1;
                if !all_finite(&self.f[s]) {
                    return Attempt::NewtonFailed { fac: 0.5, non_finite: true };
                }
            }
            newt += 1;
            let [f1, f2, f3] = &mut self.f;
            let [w1, w2, w3] = &self.w;
            let ti = &k.ti;
            for i in 0..n {
                let (a1, a2, a3) = (f1[i], f2[i], f3[i]);
                f1[i] = ti[0][0] * a1 + ti[0][1] * a2 + ti[0][2] * a3 - fac1 * w1[i];
                let r2 = ti[1][0] * a1 + ti[1][1] * a2 + ti[1][2] * a3 - alphn * w2[i] + betan * w3[i];
                let r3 = ti[2][0] * a1 + ti[2][1] * a2 + ti[2][2] * a3 - alphn * w3[i] - betan * w2[i];
                self.cbuf[i] = Complex::new(r2, r3);
            }
            self.e1.solve(f1);
            self.e2.solve(&mut self.cbuf);
            let mut sum = 0.0;
            for i in 0..n {
                let c = self.cbuf[i];
                f2[i] = c.re;
                f3[i] = c.im;
                let s = self.scal[i];
                let (q1, q2, q3) = (f1[i] / s, c.re / s, c.im / s);
                sum += q1 * q1 + q2 * q2 + q3 * q3;
            }
            let dyno = if n == 0 { 0.0 } else { (sum / (3 * n) as f64).sqrt() };
            if newt > 1 && newt < self.nit {
                let thq = dyno / dynold;
                theta = if newt == 2 { thq } else { (thq * thqold).sqrt() };
                thqold = thq;
                if theta < 0.99 {
                    self.hist.faccon = theta / (1.0 - theta);
                    let dyth = self.hist.faccon * dyno * theta.powi((self.nit - 1 - newt) as i32) / fnewt;
                    if dyth >= 1.0 {
                        let qnewt = dyth.clamp(1e-4, 20.0);
                        let fac = 0.8 * qnewt.powf(-1.0 / (4.0 + (self.nit - 1 - newt) as f64));
                        return Attempt::NewtonFailed { fac, non_finite: false };
                    }
                } else {
                    return Attempt::NewtonFailed { fac: 0.5, non_finite: false };
                }
            }
            dynold = dyno.max(UROUND);
            let [w1, w2, w3] = &mut self.w;
            let [z1, z2, z3] = &mut self.z;
            let t = &k.t;
            for i in 0..n {
                let (a1, a2, a3) = (w1[i] + f1[i], w2[i] + f2[i], w3[i] + f3[i]);
                w1[i] = a1;
                w2[i] = a2;
                w3[i] = a3;
                z1[i] = t[0][0] * a1 + t[0][1] * a2 + t[0][2] * a3;
                z2[i] = t[1][0] * a1 + t[1][1] * a2 + t[1][2] * a3;
                z3[i] = t[2][0] * a1 + t[2][1] * a2 + t[2][2] * a3;
            }
            if !(self.hist.faccon * dyno > fnewt) {
                break;
            }
        }
        // ---- error estimate
        let hee = [k.dd[0] / h, k.dd[1] / h, k.dd[2] / h];
        let [z1, z2, z3] = &self.z;
        for i in 0..n {
            let v = hee[0] * z1[i] + hee[1] * z2[i] + hee[2] * z3[i];
            self.ez[i] = v;
            self.errv[i] = v + self.f0[i];
        }
        self.e1.solve(&mut self.errv);
        let mut err = self.error_norm(tol);
        if err >= 1.0 && (self.state.stats.steps_accepted == 0 || rejected) {
            for ((yt, &yi), &e) in self.ytmp.iter_mut().zip(&self.state.y).zip(&self.errv) {
                *yt = yi + e;
            }
            sys.rhs(t0, &self.ytmp, &mut self.f[0]);
            self.state.stats.rhs_evaluations += 1;
            if all_finite(&self.f[0]) {
                for ((e, &fv), &v) in self.errv.iter_mut().zip(&self.f[0]).zip(&self.ez) {
                    *e = fv + v;
                }
                self.e1.solve(&mut self.errv);
                err = self.error_norm(tol);
            }
        }
        Attempt::Converged { err: err.max(1e-10), newt, theta }
    }

    /// Weighted RMS norm of `errv`, weights `atol + rtol·max(|y0|, |y1|)`
    /// with `y1 = y0 + z3`; NaN counts as infinitely large.
    fn error_norm(&self, tol: &Tolerances) -> f64 {
        let n = self.state.dim();
        if n == 0 {
            return 0.0;
        }
        let mut s = 0.0;
        for i in 0..n {
            let y0 = self.state.y[i];
            let y1 = y0 + self.z[2][i];
            let q = self.errv[i] / (tol.atol + tol.rtol * y0.abs().max(y1.abs()));
            s += q * q;
        }
        let e = (s / n as f64).sqrt();
        if e.is_nan() {
            f64::INFINITY
        } else {
            e
        }
    }

    /// Accept the step: collocation polynomial for dense output and
    /// starting values, `y += z3`, `t = t_new`.
    fn commit_step(&mut self, h: f64, t_new: f64) {
        let k = &self.k;
        let (c1, c2) = (k.c1, k.c2);
        let (c1m1, c2m1, c1mc2) = (c1 - 1.0, c2 - 1.0, c1 - c2);
        let [z1, z2, z3] = &self.z;
        let [a1, a2, a3] = &mut self.cont;
        for i in 0..self.state.dim() {
            let (zz1, zz2, zz3) = (z1[i], z2[i], z3[i]);
            // Newton divided differences of u(s) − y1 on s = 0, c2−1, c1−1, −1
            // (s = (t − t_new)/h; u = y0 + z_i at s = c_i − 1, y0 at s = −1)
            let d1 = (zz2 - zz3) / c2m1;
            let ak = (zz1 - zz2) / c1mc2;
            let acont3 = (ak - zz1 / c1) / c2;
            let d2 = (ak - d1) / c1m1;
            a1[i] = d1;
            a2[i] = d2;
            a3[i] = d2 - acont3;
            self.state.y[i] += zz3;
        }
        self.hist.h_old = h;
        self.state.t = t_new;
        self.dense_valid = true;
    }

    /// One step of size `h` without error control, with a fresh Jacobian;
    /// for convergence tests.
    #[cfg(test)]
    fn fixed_step(&mut self, sys: &mut dyn OdeSystem, h: f64) -> f64 {
        let tol = internal_tol(&self.state.tol);
        let fnewt = newton_tol(&tol);
        eval(sys, &mut self.state.stats, self.state.t, &self.state.y, &mut self.f0).unwrap();
        self.compute_jacobian(sys).unwrap();
        match self.attempt(sys, h, &tol, fnewt, false) {
            Attempt::Converged { err, .. } => {
                self.state.stats.steps_accepted += 1;
                self.commit_step(h, self.state.t + h);
                err
            }
            Attempt::NewtonFailed { .. } => panic!("Newton failed at t = {}, h = {h}", self.state.t),
        }
    }

    /// The step loop; on error the caller rolls back.
    fn run(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        mut obs: Observer<'_>,
    ) -> Result<(), IntegrationError> {
        let tol = internal_tol(&self.state.tol);
        let fnewt = newton_tol(&tol);
        eval(sys, &mut self.state.stats, self.state.t, &self.state.y, &mut self.f0)?;
        if self.state.h == 0.0 {
            self.state.h = initial_step(
                sys,
                &mut self.state.stats,
                &tol,
                3.0,
                self.state.t,
                &self.state.y,
                &self.f0,
                &mut self.ytmp,
                &mut self.errv,
                t_end - self.state.t,
            )?;
        }
        let nit = self.nit;
        let cfac = SAFE * (1 + 2 * nit) as f64;
        let mut rejected = false;
        // the Jacobian was evaluated at the current step start
        let mut caljac = false;
        let mut n_steps = 0u64;
        loop {
            let (h, t_new, last) = self.state.next_step(t_end, n_steps, max_steps)?;
            if self.hist.need_jac {
                self.compute_jacobian(sys)?;
                caljac = true;
            }
            n_steps += 1;
            match self.attempt(sys, h, &tol, fnewt, rejected) {
                Attempt::NewtonFailed { fac, non_finite } => {
                    self.state.stats.steps_rejected += 1;
                    rejected = true;
                    self.state.h = h * fac;
                    if !caljac {
                        self.hist.need_jac = true;
                    }
                    if step_too_small(self.state.t, self.state.h) {
                        return Err(if non_finite {
                            IntegrationError::NonFinite { t: self.state.t }
                        } else {
                            IntegrationError::StepSizeTooSmall { t: self.state.t, h: self.state.h }
                        });
                    }
                }
                Attempt::Converged { err, newt, theta } => {
                    let fac = SAFE.min(cfac / (newt + 2 * nit) as f64);
                    let mut quot = (err.powf(0.25) / fac).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
                    let mut h_new = h / quot;
                    if err < 1.0 {
                        let shortened = last && h < self.state.h;
                        if self.state.stats.steps_accepted > 0 {
                            let facgus = (self.hist.h_acc / h) * (err * err / self.hist.err_acc).powf(0.25) / SAFE;
                            quot = quot.max(facgus.clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN));
                            h_new = h / quot;
                        }
                        if !shortened {
                            self.hist.h_acc = h;
                            self.hist.err_acc = err.max(1e-2);
                        }
                        self.state.stats.steps_accepted += 1;
                        self.commit_step(h, t_new);
                        if let Some((grid, observe)) = obs.as_mut() {
                            let (k, cont, y, tn, ho) =
                                (&self.k, &self.cont, &self.state.y, self.state.t, self.hist.h_old);
                            report_step(grid, t_new, last, y, &mut self.ytmp, &mut **observe, |t, out| {
                                dense_eval(k, cont, y, tn, ho, t, out)
                            });
                        }
                        if rejected {
                            h_new = h_new.min(h);
                        }
                        rejected = false;
                        self.hist.need_jac = !(theta <= THET);
                        caljac = false;
                        if shortened {
                            // keep the unshortened proposal (unless this
                            // step suggests a larger one)
                            self.state.h = self.state.h.max(h_new);
                        } else {
                            let qt = h_new / h;
                            self.state.h = if !self.hist.need_jac && (QUOT1..=QUOT2).contains(&qt) { h } else { h_new };
                        }
                        if last {
                            return Ok(());
                        }
                        eval(sys, &mut self.state.stats, self.state.t, &self.state.y, &mut self.f0)?;
                    } else {
                        self.state.stats.steps_rejected += 1;
                        rejected = true;
                        self.state.h = if self.state.stats.steps_accepted == 0 { 0.1 * h } else { h_new };
                        if !caljac {
                            self.hist.need_jac = true;
                        }
                        if step_too_small(self.state.t, self.state.h) {
                            return Err(IntegrationError::StepSizeTooSmall { t: self.state.t, h: self.state.h });
                        }
                    }
                }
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

/// A failed call puts back the step history, the collocation polynomial
/// and the Jacobian (backed up when the call first recomputes it), and
/// drops the LU factors and the dense output.
impl Rollback for Radau5 {
    type Own = History;
    fn step_state(&mut self) -> &mut StepState {
        &mut self.state
    }
    fn save_own(&mut self) -> History {
        for (b, c) in self.cont_backup.iter_mut().zip(&self.cont) {
            b.copy_from_slice(c);
        }
        self.jac_backed_up = false;
        self.hist
    }
    fn restore_own(&mut self, hist: History) {
        self.hist = hist;
        for (c, b) in self.cont.iter_mut().zip(&self.cont_backup) {
            c.copy_from_slice(b);
        }
        if self.jac_backed_up {
            self.jac.copy_from(&self.jac_backup);
        }
        self.lu_stale = true;
        self.dense_valid = false;
    }
}

/// Collocation polynomial of the step `[t_new − h, t_new]`:
/// `u(s) = y1 + s (a1 + (s − c2 + 1)(a2 + (s − c1 + 1) a3))`,
/// `s = (t − t_new)/h`.
#[inline]
fn dense_eval(k: &Coeffs, cont: &[Vec<f64>; 3], y1: &[f64], t_new: f64, h: f64, t: f64, out: &mut [f64]) {
    let s = (t - t_new) / h;
    let (s1, s2) = (s - (k.c2 - 1.0), s - (k.c1 - 1.0));
    let [a1, a2, a3] = cont;
    for i in 0..out.len() {
        out[i] = y1[i] + s * (a1[i] + s1 * (a2[i] + s2 * a3[i]));
    }
}

impl Integrator for Radau5 {
    fn state(&self) -> &StepState {
        &self.state
    }
    fn state_mut(&mut self) -> &mut StepState {
        &mut self.state
    }
    fn reset(&mut self, t0: f64, y0: &[f64]) {
        if y0.len() != self.state.dim() {
            *self = Radau5::new(y0.len(), self.state.tol);
        }
        self.state.reset(t0, y0);
        self.hist = History::initial();
        for c in &mut self.cont {
            c.fill(0.0);
        }
        self.jac.fill(0.0);
        self.lu_stale = false;
        self.dense_valid = false;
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

    fn interpolate(&self, t: f64, out: &mut [f64]) -> bool {
        self.dense_output(t, out)
    }

    fn save(&self) -> SavedIntegrator {
        let hs = &self.hist;
        SavedIntegrator::Radau5(SavedRadau5 {
            step: self.state.save_step(),
            faccon: hs.faccon,
            h_acc: hs.h_acc,
            err_acc: hs.err_acc,
            h_old: hs.h_old,
            h_lu: hs.h_lu,
            need_jac: hs.need_jac,
            cont: self.cont.clone(),
            jac: self.jac.as_slice().to_vec(),
        })
    }

    fn restore(&mut self, saved: &SavedIntegrator) -> Result<(), String> {
        let SavedIntegrator::Radau5(s) = saved else {
            return Err(saved.wrong_method("Radau5"));
        };
        let n = self.state.dim();
        s.step.check(n)?;
        if s.cont.iter().any(|c| c.len() != n) || s.jac.len() != n * n {
            return Err(format!(
                "saved integrator state has a collocation polynomial or Jacobian not of dimension {n}"
            ));
        }
        if !s.cont.iter().flatten().chain(&s.jac).all(|v| v.is_finite()) {
            return Err("saved integrator state has non-finite entries".to_string());
        }
        let pos = |x: f64| x > 0.0 && x.is_finite();
        let nonneg = |x: f64| x >= 0.0 && x.is_finite();
        if !pos(s.faccon) || !nonneg(s.h_acc) || !pos(s.err_acc) || !nonneg(s.h_old) || !nonneg(s.h_lu) {
            return Err("saved integrator state has invalid step or history data".to_string());
        }
        self.state.restore_step(&s.step);
        self.hist = History {
            faccon: s.faccon,
            h_acc: s.h_acc,
            err_acc: s.err_acc,
            h_old: s.h_old,
            h_lu: s.h_lu,
            need_jac: s.need_jac,
        };
        for (c, saved) in self.cont.iter_mut().zip(&s.cont) {
            c.copy_from_slice(saved);
        }
        self.jac.as_mut_slice().copy_from_slice(&s.jac);
        self.lu_stale = true;
        self.dense_valid = false;
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop, clippy::excessive_precision)]
mod tests {
    use super::*;
    use crate::integrators::butcher::{max_residual, row_sum_residual, stage_weights, trees_up_to};
    use crate::integrators::test_systems::*;
    use crate::integrators::{Dop853, SavedErk, Stats};

    fn tol(rtol: f64) -> Tolerances {
        Tolerances { rtol, atol: rtol }
    }

    /// Robertson's chemical kinetics (Hairer & Wanner II, §IV.1).
    struct Robertson {
        analytic: bool,
    }
    impl OdeSystem for Robertson {
        fn dim(&self) -> usize {
            3
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
            let (a, b, c) = (0.04 * y[0], 1e4 * y[1] * y[2], 3e7 * y[1] * y[1]);
            d[0] = -a + b;
            d[1] = a - b - c;
            d[2] = c;
        }
        fn jacobian(&mut self, t: f64, y: &[f64], f0: &[f64], jac: &mut DMatrix<f64>, work: &mut [f64]) -> u64 {
            if !self.analytic {
                // the provided default (forward differences)
                struct Plain;
                impl OdeSystem for Plain {
                    fn dim(&self) -> usize {
                        3
                    }
                    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
                        Robertson { analytic: false }.rhs(t, y, d)
                    }
                }
                return Plain.jacobian(t, y, f0, jac, work);
            }
            let j = [
                [-0.04, 1e4 * y[2], 1e4 * y[1]],
                [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]],
                [0.0, 6e7 * y[1], 0.0],
            ];
            for r in 0..3 {
                for c in 0..3 {
                    jac[(r, c)] = j[r][c];
                }
            }
            0
        }
    }

    /// Van der Pol in Hairer's scaled form, ε = 1/μ².
    struct VanDerPol {
        eps: f64,
    }
    impl OdeSystem for VanDerPol {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = y[1];
            d[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / self.eps;
        }
    }

    /// `M q'' + K q = 0`, two degrees of freedom whose modes (columns of
    /// `V`, not orthogonal) have ω = 1 and ω = `w_fast`:
    /// `q'' = −V diag(ω²) V⁻¹ q`, state `(q, q')`.
    struct TwoModes {
        a: [[f64; 2]; 2],
        /// Use the exact Jacobian instead of forward differences.
        analytic: bool,
    }
    const V: [[f64; 2]; 2] = [[1.0, 1.0], [0.5, -1.0]];
    fn v_inv() -> [[f64; 2]; 2] {
        let det = V[0][0] * V[1][1] - V[0][1] * V[1][0];
        [[V[1][1] / det, -V[0][1] / det], [-V[1][0] / det, V[0][0] / det]]
    }
    impl TwoModes {
        fn new(w_fast: f64) -> Self {
            let w2 = [1.0, w_fast * w_fast];
            let vi = v_inv();
            let mut a = [[0.0; 2]; 2];
            for (i, row) in a.iter_mut().enumerate() {
                for (j, x) in row.iter_mut().enumerate() {
                    *x = (0..2).map(|m| V[i][m] * w2[m] * vi[m][j]).sum();
                }
            }
            TwoModes { a, analytic: true }
        }
        /// Modal coordinates (η, η') of a state.
        fn modal(y: &[f64]) -> [f64; 4] {
            let vi = v_inv();
            [
                vi[0][0] * y[0] + vi[0][1] * y[1],
                vi[1][0] * y[0] + vi[1][1] * y[1],
                vi[0][0] * y[2] + vi[0][1] * y[3],
                vi[1][0] * y[2] + vi[1][1] * y[3],
            ]
        }
    }
    impl OdeSystem for TwoModes {
        fn dim(&self) -> usize {
            4
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = y[2];
            d[1] = y[3];
            d[2] = -(self.a[0][0] * y[0] + self.a[0][1] * y[1]);
            d[3] = -(self.a[1][0] * y[0] + self.a[1][1] * y[1]);
        }
        fn jacobian(&mut self, t: f64, y: &[f64], f0: &[f64], jac: &mut DMatrix<f64>, work: &mut [f64]) -> u64 {
            if !self.analytic {
                let mut plain = TwoModes { a: self.a, analytic: true };
                // forward differences of the same right-hand side
                let n = 4;
                let (yp, rest) = work.split_at_mut(n);
                yp.copy_from_slice(y);
                for j in 0..n {
                    let yj = y[j];
                    yp[j] = yj + (f64::EPSILON * yj.abs().max(1e-5)).sqrt();
                    let delta = yp[j] - yj;
                    plain.rhs(t, yp, &mut rest[..n]);
                    for i in 0..n {
                        jac[(i, j)] = (rest[i] - f0[i]) / delta;
                    }
                    yp[j] = yj;
                }
                return n as u64;
            }
            jac.fill(0.0);
            jac[(0, 2)] = 1.0;
            jac[(1, 3)] = 1.0;
            for i in 0..2 {
                for j in 0..2 {
                    jac[(2 + i, j)] = -self.a[i][j];
                }
            }
            0
        }
    }

    fn steps(s: &Stats) -> u64 {
        s.steps_accepted + s.steps_rejected
    }

    // ---- constants ------------------------------------------------------

    #[test]
    fn coefficients_radau_iia() {
        let k = Coeffs::compute();
        let s6 = 6f64.sqrt();
        assert!((k.c1 - (4.0 - s6) / 10.0).abs() < 1e-16);
        assert!((k.c2 - (4.0 + s6) / 10.0).abs() < 1e-16);
        // A against the closed form of Hairer & Wanner II, Table IV.5.6
        let a_ref = [
            [(88.0 - 7.0 * s6) / 360.0, (296.0 - 169.0 * s6) / 1800.0, (-2.0 + 3.0 * s6) / 225.0],
            [(296.0 + 169.0 * s6) / 1800.0, (88.0 + 7.0 * s6) / 360.0, (-2.0 - 3.0 * s6) / 225.0],
            [(16.0 - s6) / 36.0, (16.0 + s6) / 36.0, 1.0 / 9.0],
        ];
        for i in 0..3 {
            for j in 0..3 {
                assert!((k.a[i][j] - a_ref[i][j]).abs() < 1e-15, "a{i}{j}");
            }
        }
        // order conditions: b = last row of A (stiffly accurate), order 5 not 6
        let a: Vec<Vec<f64>> = k.a.iter().map(|r| r.to_vec()).collect();
        assert!(row_sum_residual(&a, &[k.c1, k.c2, 1.0]) < 1e-15);
        let trees = trees_up_to(6);
        let phi = stage_weights(&trees, &a);
        let (r, n) = max_residual(&trees, &phi, &k.a[2], 1.0, 1..=5);
        assert_eq!(n, 17);
        assert!(r < 1e-14, "order-5 residual {r}");
        let (r6, _) = max_residual(&trees, &phi, &k.a[2], 1.0, 6..=6);
        assert!(r6 > 1e-5);
        // A·A⁻¹ = I
        for i in 0..3 {
            for j in 0..3 {
                let p: f64 = (0..3).map(|m| k.a[i][m] * k.ainv[m][j]).sum();
                assert!((p - if i == j { 1.0 } else { 0.0 }).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn coefficients_eigen_decomposition() {
        let k = Coeffs::compute();
        // closed forms used in RADAU5
        let (c81, c9) = (81f64.cbrt(), 9f64.cbrt());
        let gamma = 30.0 / (6.0 + c81 - c9);
        let (al, be) = ((12.0 - c81 + c9) / 60.0, (c81 + c9) * 3f64.sqrt() / 60.0);
        let cno = al * al + be * be;
        assert!((k.gamma - gamma).abs() < 1e-14, "{} {gamma}", k.gamma);
        assert!((k.alpha - al / cno).abs() < 1e-14);
        assert!((k.beta - be / cno).abs() < 1e-14);
        // T⁻¹ A⁻¹ T = Λ and T T⁻¹ = I
        let lam = [[k.gamma, 0.0, 0.0], [0.0, k.alpha, -k.beta], [0.0, k.beta, k.alpha]];
        for i in 0..3 {
            for j in 0..3 {
                let mut p = 0.0;
                for m in 0..3 {
                    for q in 0..3 {
                        p += k.ti[i][m] * k.ainv[m][q] * k.t[q][j];
                    }
                }
                assert!((p - lam[i][j]).abs() < 1e-13, "Λ{i}{j} = {p}");
                let e: f64 = (0..3).map(|m| k.t[i][m] * k.ti[m][j]).sum();
                assert!((e - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        // Hairer's normalisation: his published T and T⁻¹
        let t_ref = [
            [9.1232394870892942792e-02, -0.14125529502095420843, -3.0029194105147424492e-02],
            [0.24171793270710701896, 0.20412935229379993199, 0.38294211275726193779],
            [0.96604818261509293619, 1.0, 0.0],
        ];
        let ti_ref = [
            [4.3255798900631553510, 0.33919925181580986954, 0.54177053993587487119],
            [-4.1787185915519047273, -0.32768282076106238708, 0.47662355450055045196],
            [-0.50287263494578687595, 2.5719269498556054292, -0.59603920482822492497],
        ];
        for i in 0..3 {
            for j in 0..3 {
                assert!((k.t[i][j] - t_ref[i][j]).abs() < 1e-14, "T{i}{j}");
                assert!((k.ti[i][j] - ti_ref[i][j]).abs() < 1e-13, "TI{i}{j}");
            }
        }
    }

    #[test]
    fn coefficients_error_estimator() {
        let k = Coeffs::compute();
        let s6 = 6f64.sqrt();
        let dd_ref = [-(13.0 + 7.0 * s6) / 3.0, (-13.0 + 7.0 * s6) / 3.0, -1.0 / 3.0];
        for i in 0..3 {
            assert!((k.dd[i] - dd_ref[i]).abs() < 1e-13, "dd{i}: {} vs {}", k.dd[i], dd_ref[i]);
        }
        // the embedded formula ŷ − y = γ0 h f0 + Σ e_j z_j, e = dd/γ, is
        // exact for polynomials of degree ≤ 2 and not 3: on y' = p t^(m−1)
        // (y(0) = 0, h = 1) the stages are exact for m ≤ 3 (C(3)):
        // z_i = c_i^m, and y1 = 1, so ŷ − y must vanish except for m = 4
        // (where z is not exact, collocation being of stage order 3).
        let g0 = 1.0 / k.gamma;
        let c = [k.c1, k.c2, 1.0];
        for m in 1..=3 {
            let f0 = if m == 1 { 1.0 } else { 0.0 };
            let d: f64 = g0 * f0 + (0..3).map(|j| k.dd[j] / k.gamma * c[j].powi(m)).sum::<f64>();
            assert!(d.abs() < 1e-14, "m = {m}: {d}");
        }
    }

    // ---- convergence ----------------------------------------------------

    fn fixed_run(sys: &mut dyn OdeSystem, y0: &[f64], t_end: f64, n: usize) -> Vec<f64> {
        let mut it = Radau5::new(y0.len(), tol(1e-14));
        it.nit = 40;
        it.reset(0.0, y0);
        let h = t_end / n as f64;
        for _ in 0..n {
            it.fixed_step(sys, h);
        }
        assert!((it.t() - t_end).abs() < 1e-12);
        it.y().to_vec()
    }

    #[test]
    fn convergence_order_linear() {
        assert_order_linear("RADAU5", &[5, 10, 20, 40], 5.0, 0.3, &mut fixed_run);
    }

    #[test]
    fn convergence_order_kepler() {
        assert_order_kepler("RADAU5", 0.5, &[50, 100, 200, 400], 5.0, 0.35, &mut fixed_run);
    }

    /// Collocation polynomial: exact at the step ends, local error O(h⁴)
    /// inside (continuous order 3).
    #[test]
    fn dense_output_convergence() {
        let e = 0.5;
        let mut sys = Kepler;
        let t0 = 0.7;
        let mut errs = Vec::new();
        for &h in &[0.2, 0.1, 0.05, 0.025] {
            let mut it = Radau5::new(4, tol(1e-14));
            it.nit = 40;
            it.reset(t0, &kepler_exact(e, t0));
            it.fixed_step(&mut sys, h);
            let mut out = [0.0; 4];
            let mut worst = 0.0f64;
            for k in 1..10 {
                let t = t0 + h * k as f64 / 10.0;
                assert!(it.dense_output(t, &mut out));
                worst = worst.max(max_abs_diff(&out, &kepler_exact(e, t)));
            }
            it.dense_output(t0 + h, &mut out);
            assert_eq!(&out[..], it.y());
            let mut o2 = [0.0; 4];
            dense_eval(&it.k, &it.cont, &it.state.y, it.state.t, it.hist.h_old, t0, &mut o2);
            assert!(max_abs_diff(&o2, &kepler_exact(e, t0)) < 1e-14);
            errs.push(worst);
        }
        let orders = measured_orders(&errs);
        eprintln!("RADAU5 dense output local errors {errs:?}, orders {orders:?}");
        for p in orders {
            assert!(p > 3.6 && p < 4.6, "local dense-output order {p} (expected ≈4)");
        }
    }

    // ---- stiff problems -------------------------------------------------

    const ROBER_40: [f64; 3] = [0.715827068722, 9.18553476470e-6, 0.284163745742];
    const ROBER_1E5: [f64; 3] = [0.0178659211429, 7.27475146880e-8, 0.982134006110];

    fn robertson(analytic: bool, rtol: f64, atol: f64) -> (Vec<f64>, Vec<f64>, Stats) {
        let mut sys = Robertson { analytic };
        let mut it = Radau5::new(3, Tolerances { rtol, atol });
        it.reset(0.0, &[1.0, 0.0, 0.0]);
        it.advance(&mut sys, 40.0, 100_000).unwrap();
        let y40 = it.y().to_vec();
        it.advance(&mut sys, 1e5, 100_000).unwrap();
        (y40, it.y().to_vec(), it.stats())
    }

    fn rel_errs(y: &[f64], r: &[f64]) -> Vec<f64> {
        y.iter().zip(r).map(|(a, b)| ((a - b) / b).abs()).collect()
    }

    #[test]
    fn robertson_stiff() {
        let (r40, r1e5, rs) = robertson(true, 1e-11, 1e-17);
        eprintln!(
            "Robertson reference run {rs:?}: rel. errors vs published/scipy values {:?} {:?}",
            rel_errs(&r40, &ROBER_40),
            rel_errs(&r1e5, &ROBER_1E5)
        );
        for (e, lim) in rel_errs(&r40, &ROBER_40).iter().zip([1e-9, 1e-8, 1e-9]) {
            assert!(*e < lim, "{e}");
        }
        for (e, lim) in rel_errs(&r1e5, &ROBER_1E5).iter().zip([1e-8, 1e-8, 1e-9]) {
            assert!(*e < lim, "{e}");
        }
        for analytic in [true, false] {
            let (y40, y, st) = robertson(analytic, 1e-6, 1e-10);
            let e40 = rel_errs(&y40, &r40);
            let e = rel_errs(&y, &r1e5);
            eprintln!("Robertson rtol 1e-6, analytic J {analytic}: {st:?}, rel errors t=40 {e40:?}, t=1e5 {e:?}");
            assert!(steps(&st) < 2000, "{st:?}");
            assert!(e40.iter().chain(&e).all(|&x| x < 2e-5), "{e40:?} {e:?}");
            assert!((y.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn van_der_pol_stiff() {
        let mut sys = VanDerPol { eps: 1e-6 };
        let y0 = [2.0, -0.66];
        let mut reference = Radau5::new(2, tol(1e-11));
        reference.reset(0.0, &y0);
        reference.advance(&mut sys, 2.0, 1_000_000).unwrap();
        let yr = reference.y().to_vec();
        eprintln!("VdP ε=1e-6 reference {yr:?}, {:?}", reference.stats());
        // scipy Radau (rtol = atol = 1e-12) gives (1.706167437543, −0.89281001655)
        assert!((yr[0] - 1.706167437543211).abs() < 1e-8, "{}", yr[0]);
        assert!((yr[1] + 0.8928100165510839).abs() < 1e-6, "{}", yr[1]);
        for &rt in &[1e-4, 1e-6, 1e-8] {
            let mut it = Radau5::new(2, tol(rt));
            it.reset(0.0, &y0);
            it.advance(&mut sys, 2.0, 100_000).unwrap();
            let st = it.stats();
            let err = ((it.y()[0] - yr[0]) / yr[0]).abs();
            eprintln!("VdP ε=1e-6 rtol {rt:e}: {st:?}, rel. error y1 {err:e}");
            if rt == 1e-6 {
                assert!(steps(&st) < 600, "{st:?}");
                assert!(err < 1e-4, "{err}");
            }
        }
    }

    /// Only the slow mode (ω = 1) of a stiff two-mode structure
    /// (ω_fast = 1e5) is excited: Radau5 follows it with steps set by the
    /// slow mode; an explicit method is limited by stability.
    #[test]
    fn stiff_structure_slow_mode() {
        let w_fast = 1e5;
        let mut sys = TwoModes::new(w_fast);
        let y0 = [V[0][0], V[1][0], 0.0, 0.0];
        let t_end = 200.0 * std::f64::consts::PI; // 100 slow periods
        let rt = 1e-8;
        let mut it = Radau5::new(4, tol(rt));
        it.reset(0.0, &y0);
        it.advance(&mut sys, t_end, 1_000_000).unwrap();
        let st = it.stats();
        let m = TwoModes::modal(it.y());
        let slow_err = (m[0] - t_end.cos()).abs().max((m[2] + t_end.sin()).abs());
        let fast = m[1].abs().max(m[3].abs() / w_fast);
        eprintln!(
            "two modes, 100 slow periods, rtol {rt:e}: Radau5 {st:?}, slow-mode error {slow_err:e}, fast-mode amplitude {fast:e}"
        );
        // about the error of Dopri5 on a plain oscillator at this rtol
        // (1.9e-6 after 100 periods); mostly the phase error of the steps
        assert!(slow_err < 2e-6, "{slow_err}");
        assert!(fast < 1e-9, "{fast}");
        assert!(st.steps_rejected * 20 < st.steps_accepted, "{st:?}");
        // Dop853 over one slow period, and its budget for 100 periods
        let mut d = Dop853::new(4, tol(rt));
        d.reset(0.0, &y0);
        d.advance(&mut sys, 2.0 * std::f64::consts::PI, 100_000_000).unwrap();
        let sd = d.stats();
        eprintln!(
            "Dop853 one slow period: {sd:?}; ≈ {} steps for 100 periods vs {} for Radau5",
            100 * steps(&sd),
            steps(&st)
        );
        assert!(100 * steps(&sd) > 1000 * steps(&st));
        let mut d = Dop853::new(4, tol(rt));
        d.reset(0.0, &y0);
        assert!(matches!(d.advance(&mut sys, t_end, 10 * steps(&st)), Err(IntegrationError::TooManySteps { .. })));
    }

    /// The default finite-difference Jacobian on a moderately stiff
    /// structure (ω ratio 1e3): its error ≈ √ε·‖K‖ stays far below the
    /// slow dynamics, so the run matches the exact-Jacobian one.
    #[test]
    fn stiff_structure_finite_difference_jacobian() {
        let y0 = [V[0][0], V[1][0], 0.0, 0.0];
        let t_end = 20.0 * std::f64::consts::PI;
        let mut out = Vec::new();
        for analytic in [true, false] {
            let mut sys = TwoModes::new(1e3);
            sys.analytic = analytic;
            let mut it = Radau5::new(4, tol(1e-8));
            it.reset(0.0, &y0);
            it.advance(&mut sys, t_end, 100_000).unwrap();
            let m = TwoModes::modal(it.y());
            let err = (m[0] - t_end.cos()).abs().max((m[2] + t_end.sin()).abs());
            eprintln!("two modes ω ratio 1e3, analytic J {analytic}: {:?}, slow error {err:e}", it.stats());
            assert!(err < 5e-7, "{err}");
            out.push(it.stats());
        }
        let (a, f) = (out[0], out[1]);
        assert!(steps(&f) as f64 <= 1.1 * steps(&a) as f64, "{a:?} {f:?}");
        assert!(f.rhs_evaluations >= 4 * f.jacobian_evaluations);
    }

    // ---- co-simulation behaviour ---------------------------------------

    #[test]
    fn too_many_steps_restores_state() {
        let mut sys = VanDerPol { eps: 1e-3 };
        let mut it = Radau5::new(2, tol(1e-7));
        it.reset(0.0, &[2.0, 0.0]);
        it.advance(&mut sys, 0.5, 10_000).unwrap();
        let before = it.save();
        let err = it.advance(&mut sys, 3.0, 20).unwrap_err();
        match err {
            IntegrationError::TooManySteps { t_reached, max_steps } => {
                assert_eq!(max_steps, 20);
                assert!(t_reached > 0.5 && t_reached < 3.0);
            }
            e => panic!("unexpected {e:?}"),
        }
        assert_eq!(it.save(), before);
        assert!(it.dense_interval().is_none());
        let mut other = Radau5::new(2, tol(1e-7));
        other.restore(&before).unwrap();
        it.advance(&mut sys, 3.0, 10_000).unwrap();
        other.advance(&mut sys, 3.0, 10_000).unwrap();
        assert_eq!(it.save(), other.save());
    }

    #[test]
    fn non_finite_rhs_restores_state() {
        let mut sys = Blowup { t_bad: 0.75 };
        let mut it = Radau5::new(2, tol(1e-8));
        it.reset(0.0, &[1.0, 0.0]);
        it.advance(&mut sys, 0.5, 10_000).unwrap();
        let before = it.save();
        let err = it.advance(&mut sys, 1.0, 10_000).unwrap_err();
        match err {
            IntegrationError::NonFinite { t } => {
                assert!((0.75 - 1e-9..=1.0).contains(&t), "t = {t}")
            }
            e => panic!("unexpected {e:?}"),
        }
        assert_eq!(it.save(), before);
        let mut it2 = Radau5::new(2, tol(1e-8));
        it2.reset(0.8, &[1.0, 0.0]);
        let s = it2.save();
        assert!(matches!(it2.advance(&mut sys, 1.0, 100), Err(IntegrationError::NonFinite { .. })));
        assert_eq!(it2.save(), s);
    }

    #[test]
    fn step_size_too_small() {
        let mut sys = Riccati;
        let mut it = Radau5::new(1, tol(1e-8));
        it.reset(0.0, &[1.0]);
        let s = it.save();
        let r = it.advance(&mut sys, 2.0, 1_000_000);
        assert!(
            matches!(r, Err(IntegrationError::StepSizeTooSmall { .. }) | Err(IntegrationError::NonFinite { .. })),
            "{r:?}"
        );
        assert_eq!(it.save(), s);
    }

    #[test]
    fn bad_arguments() {
        let mut sys = Harmonic { omega: 1.0 };
        let mut it = Radau5::new(2, tol(1e-8));
        it.reset(1.0, &[1.0, 0.0]);
        assert!(matches!(it.advance(&mut sys, 0.5, 10), Err(IntegrationError::BadArgument(_))));
        assert!(matches!(it.advance(&mut sys, f64::NAN, 10), Err(IntegrationError::BadArgument(_))));
        let mut s3 = Linear { lambda: 1.0 };
        assert!(matches!(it.advance(&mut s3, 2.0, 10), Err(IntegrationError::BadArgument(_))));
        let mut obs = |_: f64, _: &[f64]| {};
        assert!(matches!(
            it.advance_observed(&mut sys, 2.0, 10, 0.0, 0.0, &mut obs),
            Err(IntegrationError::BadArgument(_))
        ));
        let s = it.save();
        it.advance(&mut sys, 1.0, 10).unwrap();
        assert_eq!(it.save(), s);
        let mut bad = s.clone();
        bad.step_mut().y.pop();
        assert!(it.restore(&bad).unwrap_err().contains("dimension 1, expected 2"));
        let bad = SavedIntegrator::Dop853(SavedErk { step: s.step().clone(), err_old: 1.0 });
        assert!(it.restore(&bad).unwrap_err().contains("of method DOP853, this integrator is Radau5"));
        let SavedIntegrator::Radau5(mut bad) = s.clone() else { panic!() };
        bad.jac.pop();
        assert!(it.restore(&SavedIntegrator::Radau5(bad)).is_err());
        assert_eq!(it.save(), s);
    }

    #[test]
    fn refuses_spoiled_saved_states() {
        let mut it = Radau5::new(2, tol(1e-7));
        it.reset(0.0, &[2.0, 0.0]);
        it.advance(&mut VanDerPol { eps: 1e-3 }, 0.3, 100_000).unwrap();
        assert!(assert_restore_refusals(&mut it) > 3 * (5 + 3 * 2 + 2 * 2 + 5));
    }

    #[test]
    fn save_restore_bit_for_bit() {
        // stiff and nonlinear, so Jacobian updates, refactorisations and
        // Newton failures all occur
        let (mut a, mut b) = (Radau5::new(2, tol(1e-7)), Radau5::new(2, tol(1e-7)));
        assert_restore_bit_for_bit(&mut a, &mut b, &mut VanDerPol { eps: 1e-4 }, &[2.0, 0.0], 0.3, 12);
        let st = a.stats();
        eprintln!("VdP ε=1e-4 to t = 4.74: {st:?}");
        assert!(st.jacobian_evaluations > 1 && st.lu_decompositions > st.jacobian_evaluations);
    }

    /// One long call vs many short calls (with communication intervals
    /// both shorter and longer than the natural step).
    fn short_vs_long(sys: &mut dyn OdeSystem, y0: &[f64], t_end: f64, n: usize, rt: f64) -> (f64, f64, Stats, Stats) {
        let mut long = Radau5::new(y0.len(), tol(rt));
        long.reset(0.0, y0);
        long.advance(sys, t_end, 10_000_000).unwrap();
        let mut short = Radau5::new(y0.len(), tol(rt));
        short.reset(0.0, y0);
        for i in 1..=n {
            let te = if i == n { t_end } else { i as f64 * t_end / n as f64 };
            short.advance(sys, te, 100_000).unwrap();
            assert_eq!(short.t(), te);
        }
        let d = max_abs_diff(short.y(), long.y());
        let (sl, ss) = (long.stats(), short.stats());
        (d, steps(&ss) as f64 / steps(&sl) as f64, sl, ss)
    }

    #[test]
    fn short_calls_match_long_call() {
        let mut vdp = VanDerPol { eps: 1e-3 };
        let (d, ratio, sl, ss) = short_vs_long(&mut vdp, &[2.0, 0.0], 2.0, 2000, 1e-6);
        eprintln!("VdP ε=1e-3, 2000 calls: long {sl:?}, short {ss:?}, diff {d:e}, step ratio {ratio:.2}");
        assert!(d < 1e-3, "{d}");
        let (d, ratio, sl, ss) = short_vs_long(&mut vdp, &[2.0, 0.0], 2.0, 20, 1e-6);
        eprintln!("VdP ε=1e-3, 20 calls: long {sl:?}, short {ss:?}, diff {d:e}, step ratio {ratio:.2}");
        assert!(d < 1e-3 && ratio < 1.5, "{d} {ratio}");
        let mut h = Harmonic { omega: 50.0 };
        let (d, ratio, sl, ss) = short_vs_long(&mut h, &[1.0, 0.0], 2.0, 200, 1e-8);
        eprintln!("harmonic ω=50, 200 calls: long {sl:?}, short {ss:?}, diff {d:e}, step ratio {ratio:.2}");
        assert!(d < 1e-5 && ratio < 1.6, "{d} {ratio}");
        // constant intervals far below the natural step: one step per call,
        // one Jacobian, no refactorisation after the first calls
        let mut two = TwoModes::new(1e3);
        let y0 = [V[0][0], V[1][0], 0.0, 0.0];
        let mut it = Radau5::new(4, tol(1e-8));
        it.reset(0.0, &y0);
        for i in 1..=1000 {
            it.advance(&mut two, i as f64 * 1e-3, 100).unwrap();
        }
        let st = it.stats();
        eprintln!("two modes, 1000 calls of 1 ms: {st:?}");
        assert!(st.steps_accepted <= 1010 && st.lu_decompositions <= 5 && st.jacobian_evaluations == 1, "{st:?}");
        let m = TwoModes::modal(it.y());
        assert!((m[0] - 1f64.cos()).abs() < 1e-8);
    }

    #[test]
    fn observed_grid_uses_dense_output_and_step_ends() {
        let w = 3.0;
        let mut sys = Harmonic { omega: w };
        let mut it = Radau5::new(2, tol(1e-10));
        it.reset(0.0, &[1.0, 0.0]);
        let mut seen: Vec<(f64, f64)> = Vec::new();
        let dt = 0.01;
        for &te in &[0.1, 0.255, 0.3, 1.0] {
            {
                let mut obs = |t: f64, y: &[f64]| seen.push((t, y[0]));
                it.advance_observed(&mut sys, te, 100_000, 0.0, dt, &mut obs).unwrap();
            }
            assert_eq!(it.t(), te);
            if let Some(&(t, y0)) = seen.last() {
                if (t - te).abs() < 1e-12 {
                    assert_eq!(y0, it.y()[0]);
                }
            }
        }
        assert_eq!(seen.len(), 100);
        for (k, &(t, y0)) in seen.iter().enumerate() {
            let tk = (k + 1) as f64 * dt;
            assert!((t - tk).abs() < 1e-14, "{t} vs {tk}");
            assert!((y0 - (w * t).cos()).abs() < 1e-6, "t = {t}: {y0}");
        }
    }

    #[test]
    fn observed_equals_plain_advance() {
        let mut sys = VanDerPol { eps: 1e-3 };
        let mut a = Radau5::new(2, tol(1e-6));
        let mut b = Radau5::new(2, tol(1e-6));
        a.reset(0.0, &[2.0, 0.0]);
        b.reset(0.0, &[2.0, 0.0]);
        let mut n = 0;
        let mut obs = |_: f64, _: &[f64]| n += 1;
        a.advance_observed(&mut sys, 5.0, 100_000, 0.05, 0.1, &mut obs).unwrap();
        b.advance(&mut sys, 5.0, 100_000).unwrap();
        assert_eq!(a.save(), b.save());
        assert_eq!(n, 50);
    }

    #[test]
    fn finite_difference_jacobian_default() {
        let mut sys = Robertson { analytic: false };
        let y = [0.9, 2e-5, 0.1];
        let mut f0 = [0.0; 3];
        sys.rhs(0.0, &y, &mut f0);
        let mut jfd = DMatrix::zeros(3, 3);
        let mut work = [0.0; 6];
        assert_eq!(sys.jacobian(0.0, &y, &f0, &mut jfd, &mut work), 3);
        let mut ja = DMatrix::zeros(3, 3);
        assert_eq!(Robertson { analytic: true }.jacobian(0.0, &y, &f0, &mut ja, &mut work), 0);
        for i in 0..3 {
            for j in 0..3 {
                let scale = ja[(i, j)].abs().max(1.0);
                assert!((jfd[(i, j)] - ja[(i, j)]).abs() < 1e-5 * scale, "J{i}{j}: {} vs {}", jfd[(i, j)], ja[(i, j)]);
            }
        }
    }
}

//! Cached-exponential integrator for linear systems whose augmented matrix
//! is a fixed combination of constant matrices,
//! `Ã(t) = Σ_k c_k(t) B_k` with `c_0 = 1` ([`OdeSystem::linear_terms`]):
//! the plate's `linear` and `stiffened` levels, where `c = (1, ω, ω², ω̇)`.
//!
//! **Step.** With a reference `Ã_r = Σ_k c_k^r B_k` and the deviations
//! `δc_k(t₀ + σh) ≈ α_k + β_k σ` — the L2 projection onto linear functions
//! of the quadratic through c(t₀), c(t₀ + h/2), c(t₀ + h) (β_k the secant,
//! α_k = c_k(t₀) − c_k^r + ⅔ (midpoint deviation from the secant); same
//! mean and first moment) — one step of length h from `z₀ = [y₀; 1]` is the
//! variation-of-constants (Dyson) expansion about the reference flow
//! `E = exp(hÃ_r)` to second order:
//!
//! ```text
//! z₁ = E z₀ + Σ_k (α_k F_k + β_k G_k) z₀ + Σ_kl m_k m_l W_kl z₀,
//! F_k, G_k = ∫₀ʰ σ^{0,1} e^{(h−s)Ã_r} B_k e^{sÃ_r} ds   (σ = s/h),
//! W_kl = ∫∫_{0<r<s<h} e^{(h−s)Ã_r} B_k e^{(s−r)Ã_r} B_l e^{rÃ_r} dr ds,
//! ```
//!
//! with `m_k = α_k + β_k/2` the mean deviation over the step. All the
//! matrices are computed once per (h, c^r) by Van Loan's block exponentials
//! (C. F. Van Loan, IEEE TAC 23, 1978): the blocks (1,2), (1,3) of
//! `exp([[hÃ_r, hB_k, 0], [0, hÃ_r, I], [0, 0, hÃ_r]])` are `F_k`, `G_k`,
//! and the block (1,3) of `exp([[hÃ_r, hB, 0], [0, hÃ_r, hB], [0, 0, hÃ_r]])`
//! is `W(B, B)`: with B = B_k it gives `W_kk`, with B = B_k + B_l the sum
//! `W_kk + W_kl + W_lk + W_ll`, all the second-order term needs. A step
//! then costs a few matrix–vector products of size dim + 1, whatever the
//! frequencies: the oscillation is propagated exactly by `E` and the method
//! is stable for any h (no stability limit; the step is set by how far the
//! coefficients move from the reference, not by the periods).
//!
//! **Accuracy and control.** Neglected: third order in `δc`, the variation
//! of `δc` inside the step in the second-order term, and its curvature in
//! the first-order term. The local error estimate is the size of the
//! second-order term (weighted RMS norm, weights
//! `atol + rtol · max(|y₀|, |y₁|)`; pessimistic, the term itself is kept),
//! plus the miss of the linear coefficient model at t₀ + h/4 and
//! t₀ + 3h/4 times ‖F_k z₀‖ (the curvature: ω̇²h² for ω² under the FMU's
//! input model; a kink), which catches kinks of the hub motion inside a
//! step (a table profile): the step is halved until the kink is resolved
//! (costly: a rebuild per length; `auto` hands such stretches to DOP853).
//! (An earlier version used `½ P E⁻¹ P z₀`, the commuting part of the
//! second-order term only; for a stiffness perturbation, nilpotent in
//! [q; q̇], that part vanishes while the true term does not, and errors were
//! 1000× the tolerance.) A rejected step first rebuilds the
//! cache about the step's midpoint (the reference has drifted), then halves
//! h. The step lands on the requested times (and observation points), so no
//! dense output is needed; steps of (nearly) equal length reuse the cache,
//! whose length is matched within a few ulp of t.
//!
//! **Cost.** A rebuild is `1 + K + K(K+1)/2` exponentials: one of size
//! dim+1, the others of the 3(dim+1) block-triangular matrices above,
//! computed on their (dim+1)-blocks with the powers of hÃ_r shared
//! ([`super::van_loan`]); a term that only forces through a constant state
//! (the hub acceleration through the augmented 1) needs one exponential of
//! size dim+3 for its φ-functions instead, and no W_kk. A step is `2K + K(K+1)/2 + 1` matrix–vector
//! products' worth of work with `K` the number of non-zero `B_k`, k ≥ 1,
//! done as three products (the blocks side by side) over their nonzero
//! columns. Worth it when the coefficients change slowly against the step
//! (spin-ups over many periods, constant speed) — for the paper's scene
//! one 1 ms doStep is one step. No allocation after the first call.

use super::dense::{balance, Packed};
use super::expm::Expm;
use super::state::{check_count, grid_parts, SavedCachedExp, SavedIntegrator, StepState};
use super::van_loan::{Second, VanLoan};
use super::{IntegrationError, Integrator, Observations, OdeSystem, Tolerances};
use nalgebra::{DMatrix, DVector};

/// Caches of the exponentials for one (h, c^r).
struct Cache {
    h: f64,
    c_ref: Vec<f64>,
    e: DMatrix<f64>,
    f: Vec<DMatrix<f64>>,
    /// [F_k G_k …] over the active k and [W_kk, W_kl + W_lk …] over the active pairs,
    /// side by side: the first- and second-order terms as one
    /// matrix–vector product each.
    s1: DMatrix<f64>,
    s2: DMatrix<f64>,
    /// The nonzero columns of E, s1, s2, packed: the step's products (the
    /// hub-acceleration term B_k has one nonzero column, the forcing, and
    /// so have its F_k, G_k: on the plate about half the columns of s1 and
    /// s2 are zero).
    e_p: Packed,
    s1_p: Packed,
    s2_p: Packed,
    /// F_k packed (the curvature check's product).
    f_p: Vec<Packed>,
    valid: bool,
}

pub struct CachedExp {
    /// t, y, tolerances, counters and their rollback copy; the step
    /// proposal `state.h` is the largest step length the error control
    /// allows so far (0: none yet).
    state: StepState,
    /// B_k, k = 0..K (empty until the first call).
    terms: Vec<DMatrix<f64>>,
    /// Indices k ≥ 1 of the non-zero B_k.
    pub(crate) active: Vec<usize>,
    /// For each k, Some(j) when B_k's nonzeros are all in column j and row
    /// j of every B_l is zero (a forcing through a constant state, as the
    /// hub acceleration's through the augmented 1): then B_k e^{sÃ} = B_k,
    /// so F_k = φ₁(hÃ_r) hB_k, G_k = φ₂(hÃ_r) hB_k (column j only) and
    /// W_kk = 0, computed by one small augmented exponential.
    forcing: Vec<Option<usize>>,
    /// [[hÃ_r, p, 0], [0, 0, 1], [0, 0, 0]] and its exponential.
    phi: Expm,
    mphi: DMatrix<f64>,
    ephi: DMatrix<f64>,
    d_phi: Vec<f64>,
    cache: Cache,
    /// A cache to rebuild bit-identically after `restore` (h, c^r).
    pending: Option<(f64, Vec<f64>)>,
    small: Expm,
    /// The F_k, G_k, W_kl blocks: Van Loan's exponentials about hÃ_r.
    blocks: VanLoan,
    /// h B_k (or h (B_k + B_l)); scratch for the blocks (1,2) (not kept)
    /// and (1,3) (G_k or W, copied into s1, s2).
    pk: DMatrix<f64>,
    x12: DMatrix<f64>,
    x13: DMatrix<f64>,
    mtmp: DMatrix<f64>,
    msc: DMatrix<f64>,
    d_small: Vec<f64>,
    c0: Vec<f64>,
    c1: Vec<f64>,
    cm: Vec<f64>,
    /// c at t + h/4 and t + 3h/4: checks of the linear coefficient model.
    cq1: Vec<f64>,
    cq3: Vec<f64>,
    /// c at time `c_t_time` (the end of the last step; NaN: none), to
    /// avoid re-evaluating.
    c_t: Vec<f64>,
    c_t_time: f64,
    z: DVector<f64>,
    z1: DVector<f64>,
    p: DVector<f64>,
    v: DVector<f64>,
    second: DVector<f64>,
    zz1: DVector<f64>,
    zz2: DVector<f64>,
    /// Accepted steps in a row with a small error (to let the step limit `state.h` grow).
    quiet: u32,
    /// Accepted steps since the last rebuild.
    since_rebuild: u64,
    /// Cost rate of a rival integrator per unit of the system's fastest
    /// rate ρ (flops per simulated second per 1/s: the rival's rate is
    /// `rival_per_rho · ρ`, ρ from the last rebuild); when > 0, a rebuild
    /// that would make this one dearer ends the call early
    /// ([`CachedExp::stopped_early`]) for the caller to switch
    /// ([`super::LinearAuto`]).
    pub rival_per_rho: f64,
    /// The last call returned before its end time (see `rival_rate`).
    pub stopped_early: bool,
    /// Cache rebuilds (exponential sets computed) since `reset`, not
    /// counting the rebuild of a restored cache.
    pub rebuilds: u64,
    /// 1-norm of the balanced Ã_r of the last rebuild (1/s): an upper
    /// estimate of the spectral radius, the fastest rate of the system.
    pub rho: f64,
}

impl CachedExp {
    pub fn new(dim: usize, tol: Tolerances) -> Self {
        let n = dim + 1;
        CachedExp {
            state: StepState::new(dim, tol),
            terms: Vec::new(),
            active: Vec::new(),
            cache: Cache {
                h: 0.0,
                c_ref: Vec::new(),
                e: DMatrix::zeros(n, n),
                f: Vec::new(),
                s1: DMatrix::zeros(0, 0),
                s2: DMatrix::zeros(0, 0),
                e_p: Packed::with_capacity(n, n),
                s1_p: Packed::default(),
                s2_p: Packed::default(),
                f_p: Vec::new(),
                valid: false,
            },
            pending: None,
            small: Expm::new(n),
            forcing: Vec::new(),
            phi: Expm::new(n + 2),
            mphi: DMatrix::zeros(n + 2, n + 2),
            ephi: DMatrix::zeros(n + 2, n + 2),
            d_phi: vec![1.0; n + 2],
            blocks: VanLoan::new(n),
            pk: DMatrix::zeros(n, n),
            x12: DMatrix::zeros(n, n),
            x13: DMatrix::zeros(n, n),
            mtmp: DMatrix::zeros(n, n),
            msc: DMatrix::zeros(n, n),
            d_small: vec![1.0; n],
            c0: Vec::new(),
            c1: Vec::new(),
            cm: Vec::new(),
            cq1: Vec::new(),
            cq3: Vec::new(),
            c_t: Vec::new(),
            c_t_time: f64::NAN,
            z: DVector::zeros(n),
            z1: DVector::zeros(n),
            p: DVector::zeros(n),
            v: DVector::zeros(n),
            second: DVector::zeros(n),
            zz1: DVector::zeros(0),
            zz2: DVector::zeros(0),
            quiet: 0,
            since_rebuild: 0,
            rival_per_rho: 0.0,
            stopped_early: false,
            rebuilds: 0,
            rho: 0.0,
        }
    }

    /// Read the B_k of the system once.
    fn load_terms(&mut self, sys: &mut dyn OdeSystem) -> Result<(), IntegrationError> {
        if !self.terms.is_empty() {
            return Ok(());
        }
        let kk = sys.linear_terms();
        if kk == 0 || sys.dim() != self.state.dim() {
            return Err(IntegrationError::BadArgument(
                "the cached-exponential integrator needs a linear system Ã(t) = Σ c_k(t) B_k (levels linear, stiffened)".into(),
            ));
        }
        let n = self.state.dim() + 1;
        self.terms = (0..kk)
            .map(|k| {
                let mut m = DMatrix::zeros(n, n);
                sys.linear_term(k, &mut m);
                m
            })
            .collect();
        self.active = (1..kk).filter(|&k| self.terms[k].iter().any(|&x| x != 0.0)).collect();
        let terms = &self.terms;
        self.forcing = (0..kk)
            .map(|k| {
                let cols: Vec<usize> = (0..n).filter(|&j| terms[k].column(j).iter().any(|&x| x != 0.0)).collect();
                match cols[..] {
                    [j] if k > 0 && terms.iter().all(|b| b.row(j).iter().all(|&x| x == 0.0)) => Some(j),
                    _ => None,
                }
            })
            .collect();
        self.cache.f = (0..kk).map(|_| DMatrix::zeros(n, n)).collect();
        let na = self.active.len();
        self.cache.s1 = DMatrix::zeros(n, 2 * na * n);
        self.cache.s2 = DMatrix::zeros(n, na * (na + 1) / 2 * n);
        self.cache.s1_p = Packed::with_capacity(n, self.cache.s1.ncols());
        self.cache.s2_p = Packed::with_capacity(n, self.cache.s2.ncols());
        self.cache.f_p = (0..kk).map(|_| Packed::with_capacity(n, n)).collect();
        self.zz1 = DVector::zeros(2 * na * n);
        self.zz2 = DVector::zeros(na * (na + 1) / 2 * n);
        self.cache.c_ref = vec![0.0; kk];
        self.c0 = vec![0.0; kk];
        self.c1 = vec![0.0; kk];
        self.cm = vec![0.0; kk];
        self.cq1 = vec![0.0; kk];
        self.cq3 = vec![0.0; kk];
        self.c_t = vec![0.0; kk];
        Ok(())
    }

    fn coefficients(sys: &mut dyn OdeSystem, t: f64, c: &mut [f64]) -> Result<(), IntegrationError> {
        sys.linear_coefficients(t, c);
        if c.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(IntegrationError::NonFinite { t })
        }
    }

    /// Compute E, F_k, G_k, W for step h about the coefficients in
    /// `cache.c_ref`. No allocation.
    fn rebuild(&mut self, h: f64) -> Result<(), IntegrationError> {
        let n = self.state.dim() + 1;
        self.cache.valid = false;
        self.cache.h = h;
        // hÃ_r
        self.mtmp.fill(0.0);
        for (k, b) in self.terms.iter().enumerate() {
            let ck = h * self.cache.c_ref[k];
            if ck != 0.0 {
                self.mtmp.zip_apply(b, |x, y| *x += ck * y);
            }
        }
        let bad = IntegrationError::NonFiniteStep { t: self.state.t, h };
        self.msc.copy_from(&self.mtmp);
        if !exp_balanced(&mut self.small, &mut self.msc, &mut self.cache.e, &mut self.d_small) {
            return Err(bad);
        }
        self.rho = super::expm::one_norm(&self.msc) / h;
        if !self.blocks.set_diagonal(&self.mtmp) {
            return Err(bad);
        }
        let na = self.active.len();
        for j in 0..na {
            let k = self.active[j];
            if let Some(col) = self.forcing[k] {
                // exp([[hÃ, p, 0], [0, 0, 1], [0, 0, 0]]): columns n, n+1 = φ₁ p, φ₂ p
                self.mphi.fill(0.0);
                self.mphi.view_mut((0, 0), (n, n)).copy_from(&self.mtmp);
                for i in 0..n {
                    self.mphi[(i, n)] = h * self.terms[k][(i, col)];
                }
                self.mphi[(n, n + 1)] = 1.0;
                if !exp_balanced(&mut self.phi, &mut self.mphi, &mut self.ephi, &mut self.d_phi) {
                    return Err(bad);
                }
                self.cache.f[k].fill(0.0);
                self.x13.fill(0.0);
                for i in 0..n {
                    self.cache.f[k][(i, col)] = self.ephi[(i, n)];
                    self.x13[(i, col)] = self.ephi[(i, n + 1)];
                }
            } else {
                // [[hÃ, hB_k, 0], [0, hÃ, I], [0, 0, hÃ]]: blocks (1,2), (1,3) = F_k, G_k
                self.pk.zip_apply(&self.terms[k], |x, y| *x = h * y);
                if !self.blocks.exp(&self.pk, Second::Identity, &mut self.cache.f[k], &mut self.x13) {
                    return Err(bad);
                }
            }
            self.cache.s1.view_mut((0, 2 * j * n), (n, n)).copy_from(&self.cache.f[k]);
            self.cache.s1.view_mut((0, (2 * j + 1) * n), (n, n)).copy_from(&self.x13);
        }
        // W_kl = ∫∫_{r<s} e^{(h−s)Ã} B_k e^{(s−r)Ã} B_l e^{rÃ}: block (1,3) of
        // exp([[hÃ, hB_k, 0], [0, hÃ, hB_l], [0, 0, hÃ]]). The second-order term
        // needs W_kk and W_kl + W_lk only, the latter from the exponential
        // with B = B_k + B_l (minus W_kk and W_ll).
        for j1 in 0..na {
            let k = self.active[j1];
            let b = pair_index(na, j1, j1);
            if self.forcing[k].is_some() {
                // B_k B_k = 0 (its column j meets its zero row j)
                self.cache.s2.view_mut((0, b * n), (n, n)).fill(0.0);
                continue;
            }
            self.pk.zip_apply(&self.terms[k], |x, y| *x = h * y);
            if !self.blocks.exp(&self.pk, Second::Same, &mut self.x12, &mut self.x13) {
                return Err(bad);
            }
            self.cache.s2.view_mut((0, b * n), (n, n)).copy_from(&self.x13);
        }
        for j1 in 0..na {
            for j2 in j1 + 1..na {
                let (k, l) = (self.active[j1], self.active[j2]);
                let (tk, tl) = (&self.terms[k], &self.terms[l]);
                for ((x, &y), &z) in self.pk.iter_mut().zip(tk.iter()).zip(tl.iter()) {
                    *x = h * (y + z);
                }
                if !self.blocks.exp(&self.pk, Second::Same, &mut self.x12, &mut self.x13) {
                    return Err(bad);
                }
                let (b, bk, bl) = (pair_index(na, j1, j2), pair_index(na, j1, j1), pair_index(na, j2, j2));
                for c in 0..n {
                    for r in 0..n {
                        self.cache.s2[(r, b * n + c)] =
                            self.x13[(r, c)] - self.cache.s2[(r, bk * n + c)] - self.cache.s2[(r, bl * n + c)];
                    }
                }
            }
        }
        self.cache.e_p.pack(&self.cache.e);
        self.cache.s1_p.pack(&self.cache.s1);
        self.cache.s2_p.pack(&self.cache.s2);
        for &k in &self.active {
            self.cache.f_p[k].pack(&self.cache.f[k]);
        }
        self.cache.valid = true;
        Ok(())
    }

    /// A new cache for step h about this step's midpoint coefficients (cm),
    /// counted as a rebuild.
    fn rebuild_about_midpoint(&mut self, h: f64) -> Result<(), IntegrationError> {
        self.cache.c_ref.copy_from_slice(&self.cm);
        self.rebuild(h)?;
        self.rebuilds += 1;
        self.since_rebuild = 0;
        Ok(())
    }

    /// Whether a rebuild now keeps this integrator at most twice as dear as
    /// the rival (cost model of [`super::LinearAuto`]: a step
    /// `(2K + K(K+1)/2 + 1) N²`, a rebuild `(7 + 30K + 15K(K+1)) N³` — the exponentials' dense
    /// products run ~3× faster per flop than matrix–vector products —
    /// against the rival's `rival_per_rho · ρ · h` per step).
    fn rebuild_affordable(&self, h: f64) -> bool {
        let rival_rate = self.rival_per_rho * self.rho;
        if rival_rate <= 0.0 {
            return true;
        }
        let n = (self.state.dim() + 1) as f64;
        let k = self.active.len().max(1) as f64;
        let step = (2.0 * k + 0.5 * k * (k + 1.0) + 1.0) * n * n;
        let rebuild = (7.0 + 30.0 * k + 15.0 * k * (k + 1.0)) * n * n * n;
        let margin = 2.0 * rival_rate * h - step;
        margin > 0.0 && (self.since_rebuild.max(1) as f64) * margin >= rebuild
    }

    /// ρ from the balanced h Ã(c = cm) without an exponential.
    fn estimate_rho(&mut self, h: f64) {
        self.mtmp.fill(0.0);
        for (k, b) in self.terms.iter().enumerate() {
            let ck = h * self.cm[k];
            if ck != 0.0 {
                self.mtmp.zip_apply(b, |x, y| *x += ck * y);
            }
        }
        self.msc.copy_from(&self.mtmp);
        balance(&mut self.msc, &mut self.d_small);
        self.rho = super::expm::one_norm(&self.msc) / h;
    }

    /// Whether one step of length h, however long the cache lasts, is
    /// cheaper than twice the rival's cost over h (false: the rival wins
    /// even without rebuilds).
    fn step_affordable(&self, h: f64) -> bool {
        let rival_rate = self.rival_per_rho * self.rho;
        if rival_rate <= 0.0 {
            return true;
        }
        let n = (self.state.dim() + 1) as f64;
        let k = self.active.len().max(1) as f64;
        2.0 * rival_rate * h > (2.0 * k + 0.5 * k * (k + 1.0) + 1.0) * n * n
    }

    /// Mean of δc_k over the step (c0, c1, cm set).
    fn mean_dev(&self, k: usize) -> f64 {
        let dmid = self.cm[k] - 0.5 * (self.c0[k] + self.c1[k]);
        self.c0[k] - self.cache.c_ref[k] + (2.0 / 3.0) * dmid + 0.5 * (self.c1[k] - self.c0[k])
    }

    /// Weighted RMS norm of v (first dim components) with weights from y0, y1.
    fn wnorm(&self, v: &DVector<f64>, y1: &DVector<f64>) -> f64 {
        let (atol, rtol) = (self.state.tol.atol, self.state.tol.rtol);
        let dim = self.state.dim();
        let mut s = 0.0;
        for ((&vi, &y0), &y1) in v.as_slice()[..dim].iter().zip(&self.state.y).zip(&y1.as_slice()[..dim]) {
            let r = vi / (atol + rtol * y0.abs().max(y1.abs()));
            s += r * r;
        }
        (s / dim.max(1) as f64).sqrt()
    }

    /// One step of length h from (t, y) with the current cache into z1;
    /// returns the error estimate. c0, c1, cm must hold c at t, t+h, t+h/2:
    /// δc_k(t + σh) = a + bσ + dσ² through the three values.
    fn step(&mut self) -> f64 {
        let n = self.state.dim() + 1;
        self.z.as_mut_slice()[..n - 1].copy_from_slice(&self.state.y);
        self.z[n - 1] = 1.0;
        self.cache.e_p.gemv(&mut self.z1, &self.z);
        // δc_k(t₀ + σh) ≈ α + βσ, the L2 projection on linear functions of
        // the quadratic through c(t₀), c(t₀ + h/2), c(t₀ + h): β = the secant,
        // α = c(t₀) − c^r + ⅔ (c_mid − secant mid); same mean and first moment
        // P z = [F G …] [α z; β z; …]
        for (j, &k) in self.active.iter().enumerate() {
            let dmid = self.cm[k] - 0.5 * (self.c0[k] + self.c1[k]);
            let a = self.c0[k] - self.cache.c_ref[k] + (2.0 / 3.0) * dmid;
            let b = self.c1[k] - self.c0[k];
            for (m, coef) in [a, b].into_iter().enumerate() {
                let off = (2 * j + m) * n;
                scaled(&mut self.zz1.as_mut_slice()[off..off + n], coef, self.z.as_slice());
            }
        }
        self.cache.s1_p.gemv(&mut self.p, &self.zz1);
        // the linear model's miss at σ = ¼, ¾ (curvature, a kink or faster
        // change of the coefficients inside the step) times the size of its
        // effect
        let mut model_err = 0.0;
        for &k in &self.active {
            let dmid = self.cm[k] - 0.5 * (self.c0[k] + self.c1[k]);
            let base = self.c0[k] + (2.0 / 3.0) * dmid;
            let b = self.c1[k] - self.c0[k];
            let miss = (self.cq1[k] - (base + 0.25 * b)).abs().max((self.cq3[k] - (base + 0.75 * b)).abs());
            let scale = self.c0[k].abs() + self.c1[k].abs() + self.cm[k].abs();
            if miss > 1e-12 * scale {
                self.cache.f_p[k].gemv(&mut self.v, &self.z);
                model_err += miss * self.wnorm(&self.v, &self.z1);
            }
        }
        // second order Σ_kl m_k m_l W_kl z with δc at its mean m = α + β/2
        add_to(self.z1.as_mut_slice(), self.p.as_slice());
        let na = self.active.len();
        for j1 in 0..na {
            let mk = self.mean_dev(self.active[j1]);
            for j2 in j1..na {
                let coef = mk * self.mean_dev(self.active[j2]);
                let off = pair_index(na, j1, j2) * n;
                scaled(&mut self.zz2.as_mut_slice()[off..off + n], coef, self.z.as_slice());
            }
        }
        self.cache.s2_p.gemv(&mut self.second, &self.zz2);
        add_to(self.z1.as_mut_slice(), self.second.as_slice());
        self.wnorm(&self.second, &self.z1) + model_err
    }

    fn run(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        obs: Option<Observations<'_>>,
    ) -> Result<(), IntegrationError> {
        let (t_first, dt, mut observe) = grid_parts(obs)?;
        if !t_end.is_finite() || t_end < self.state.t {
            return Err(IntegrationError::BadArgument(format!(
                "t_end = {t_end} is before t = {} or not finite",
                self.state.t
            )));
        }
        self.load_terms(sys)?;
        self.stopped_early = false;
        // the system (its inputs) may have changed since the last call
        self.c_t_time = f64::NAN;
        if let Some((h, c)) = self.pending.take() {
            if c.len() != self.terms.len() {
                return Err(IntegrationError::BadArgument(format!(
                    "restored cached-exponential state has {} coefficients, the system {}",
                    c.len(),
                    self.terms.len()
                )));
            }
            self.cache.c_ref.copy_from_slice(&c);
            self.rebuild(h)?;
        }
        self.state.checkpoint();
        let saved = (self.quiet, self.since_rebuild);
        let restore = |me: &mut Self, e: IntegrationError| {
            me.state.rollback();
            me.quiet = saved.0;
            me.since_rebuild = saved.1;
            me.c_t_time = f64::NAN;
            Err(e)
        };
        let mut k_obs = if observe.is_some() { (((self.state.t - t_first) / dt).floor() as i64 + 1).max(0) } else { 0 };
        let mut steps = 0u64;
        while self.state.t < t_end {
            // an end within a few ulp of t (a caller's grid rounded
            // differently) is reached: no step of 1e-16 s
            if t_end - self.state.t <= 4.0 * f64::EPSILON * self.state.t.abs().max(t_end.abs()) {
                self.state.t = t_end;
                break;
            }
            // the next time to land on
            let mut target = t_end;
            if let Some(obs) = observe.as_deref_mut() {
                let tiny = 4.0 * f64::EPSILON * self.state.t.abs().max(1e-300);
                let mut to = t_first + k_obs as f64 * dt;
                // grid points up to a few ulp past t count as observed (a
                // caller's grid rounded differently), not as a 1e-16 s step
                let _ = &obs;
                while to <= self.state.t + tiny {
                    k_obs += 1;
                    to = t_first + k_obs as f64 * dt;
                }
                if to < target && (target - to) > 1e-12 * target.abs().max(1.0) {
                    target = to;
                }
            }
            let span = target - self.state.t;
            let hm = if self.state.h > 0.0 { self.state.h } else { span };
            let m = (span / hm * (1.0 - 1e-12)).ceil().max(1.0);
            let mut h = span / m;
            // reuse a cache of (nearly) the same length: the difference is a
            // few ulp of t, the time rounding every integrator has
            let ulp = 8.0 * f64::EPSILON * self.state.t.abs().max(target.abs());
            let reuse = self.cache.valid && (h - self.cache.h).abs() <= ulp + 1e-15 * h;
            if reuse {
                h = self.cache.h;
            }
            if steps >= max_steps {
                return restore(self, IntegrationError::TooManySteps { t_reached: self.state.t, max_steps });
            }
            steps += 1;
            let k = self.terms.len();
            if self.c_t_time == self.state.t {
                self.c0.copy_from_slice(&self.c_t);
            } else {
                if let Err(e) = Self::coefficients(sys, self.state.t, &mut self.c0) {
                    return restore(self, e);
                }
                self.state.stats.rhs_evaluations += 1;
            }
            let t1 = if h == span || (m == 1.0) { target } else { self.state.t + h };
            let r = Self::coefficients(sys, t1, &mut self.c1)
                .and(Self::coefficients(sys, self.state.t + 0.5 * h, &mut self.cm))
                .and(Self::coefficients(sys, self.state.t + 0.25 * h, &mut self.cq1))
                .and(Self::coefficients(sys, self.state.t + 0.75 * h, &mut self.cq3));
            if let Err(e) = r {
                return restore(self, e);
            }
            self.state.stats.rhs_evaluations += 4;
            let fresh_here =
                |me: &Self| me.cache.valid && me.cache.h == h && (0..k).all(|j| me.cache.c_ref[j] == me.cm[j]);
            if !(self.cache.valid && self.cache.h == h) {
                // with a rival: not even a first cache when one step of this
                // length costs more than the rival's stretch (ρ from the
                // balanced matrix, no exponential needed)
                if self.rival_per_rho > 0.0 && self.rho == 0.0 {
                    self.estimate_rho(h);
                }
                let first = !self.cache.valid;
                if (first && !self.step_affordable(h)) || (!first && !self.rebuild_affordable(h)) {
                    self.stopped_early = true;
                    return Ok(());
                }
                if let Err(e) = self.rebuild_about_midpoint(h) {
                    return restore(self, e);
                }
            }
            let err = self.step();
            let finite = err.is_finite() && self.z1.iter().all(|x| x.is_finite());
            if !finite || err > 1.0 {
                self.state.stats.steps_rejected += 1;
                self.quiet = 0;
                if fresh_here(self) {
                    // the coefficients change too much within one step
                    self.state.h = 0.5 * h;
                    if self.state.h < 1e-14 * self.state.t.abs().max(1.0) {
                        return restore(self, IntegrationError::StepSizeTooSmall { t: self.state.t, h: self.state.h });
                    }
                } else {
                    // the reference has drifted: rebuild about this step
                    if !self.rebuild_affordable(h) {
                        self.stopped_early = true;
                        return Ok(());
                    }
                    if let Err(e) = self.rebuild_about_midpoint(h) {
                        return restore(self, e);
                    }
                }
                continue;
            }
            let dim = self.state.dim();
            self.state.y.copy_from_slice(&self.z1.as_slice()[..dim]);
            self.state.t = t1;
            self.state.stats.steps_accepted += 1;
            self.since_rebuild += 1;
            self.c_t.copy_from_slice(&self.c1);
            self.c_t_time = t1;
            if self.state.h <= 0.0 {
                self.state.h = h;
            }
            // let the step grow again after a run of easy steps (a longer
            // step needs a new cache, so not at every step)
            self.quiet = if err < 0.01 { self.quiet + 1 } else { 0 };
            if self.quiet >= 32 {
                self.state.h *= 2.0;
                self.quiet = 0;
            }
            if let Some(obs) = observe.as_deref_mut() {
                let to = t_first + k_obs as f64 * dt;
                if (to - self.state.t).abs() <= 1e-12 * self.state.t.abs().max(1.0) && to <= t_end * (1.0 + 1e-12) {
                    obs(to, &self.state.y);
                    k_obs += 1;
                }
            }
        }
        Ok(())
    }
}

/// y += x.
fn add_to(y: &mut [f64], x: &[f64]) {
    for (a, &b) in y.iter_mut().zip(x) {
        *a += b;
    }
}

/// dst = c x.
fn scaled(dst: &mut [f64], c: f64, x: &[f64]) {
    for (d, &v) in dst.iter_mut().zip(x) {
        *d = c * v;
    }
}

/// Index of the pair (j1 ≤ j2) among na active terms, row by row.
fn pair_index(na: usize, j1: usize, j2: usize) -> usize {
    j1 * na - j1 * (j1 + 1) / 2 + j2
}

/// out = exp(m) through diagonal balancing by powers of two (exact); `m` is
/// overwritten (balanced), `d` is scratch of length m.nrows().
fn exp_balanced(ex: &mut Expm, m: &mut DMatrix<f64>, out: &mut DMatrix<f64>, d: &mut [f64]) -> bool {
    let n = m.nrows();
    balance(m, d);
    if !ex.exp(m, out) {
        return false;
    }
    for j in 0..n {
        for i in 0..n {
            out[(i, j)] *= d[i] / d[j];
        }
    }
    out.iter().all(|x| x.is_finite())
}

impl Integrator for CachedExp {
    fn state(&self) -> &StepState {
        &self.state
    }
    fn state_mut(&mut self) -> &mut StepState {
        &mut self.state
    }
    fn reset(&mut self, t0: f64, y0: &[f64]) {
        if y0.len() != self.state.dim() {
            *self = CachedExp::new(y0.len(), self.state.tol);
        }
        self.state.reset(t0, y0);
        self.cache.valid = false;
        self.pending = None;
        self.c_t_time = f64::NAN;
        self.quiet = 0;
        self.since_rebuild = 0;
        self.stopped_early = false;
        self.rebuilds = 0;
    }
    /// The caches depend on (h, c^r) only: kept, with the step proposal.
    fn set_y(&mut self, y: &[f64]) {
        self.state.y.copy_from_slice(y);
    }
    fn advance_to(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        obs: Option<Observations<'_>>,
    ) -> Result<(), IntegrationError> {
        self.run(sys, t_end, max_steps, obs)
    }
    /// t, step limit, y, counters, the quiet and rebuild step counts, ρ and
    /// the cache's (h, c^r) (h = 0: none): the cache is rebuilt from them
    /// after `restore`, bit-identically.
    fn save(&self) -> SavedIntegrator {
        let (h, c): (f64, &[f64]) = match &self.pending {
            Some((h, c)) => (*h, c),
            None if self.cache.valid => (self.cache.h, &self.cache.c_ref),
            None => (0.0, &[]),
        };
        SavedIntegrator::CachedExp(SavedCachedExp {
            step: self.state.save_step(),
            quiet: self.quiet,
            since_rebuild: self.since_rebuild,
            rho: self.rho,
            cache_h: h,
            coefficients: c.to_vec(),
        })
    }
    fn restore(&mut self, saved: &SavedIntegrator) -> Result<(), String> {
        let SavedIntegrator::CachedExp(s) = saved else {
            return Err(saved.wrong_method("CachedExp"));
        };
        s.step.check(self.state.dim())?;
        let nc = s.coefficients.len();
        if nc > 64 || !s.coefficients.iter().all(|v| v.is_finite()) {
            return Err(format!("cached-exponential state: {nc} coefficients (at most 64, all finite)"));
        }
        if s.quiet > 64 {
            return Err(format!("cached-exponential state: bad step counter {}", s.quiet));
        }
        let since = check_count("cached-exponential step count", s.since_rebuild)?;
        if !(s.rho >= 0.0 && s.rho.is_finite()) {
            return Err(format!("cached-exponential state: bad rate estimate {}", s.rho));
        }
        let h = s.cache_h;
        if !(h >= 0.0 && h.is_finite()) || (h > 0.0) != (nc > 0) {
            return Err(format!("cached-exponential state: cache length {h} with {nc} coefficients"));
        }
        // everything checked: apply
        self.state.restore_step(&s.step);
        self.cache.valid = false;
        self.c_t_time = f64::NAN;
        self.quiet = s.quiet;
        self.since_rebuild = since;
        self.rho = s.rho;
        self.stopped_early = false;
        self.pending = (h > 0.0).then(|| (h, s.coefficients.clone()));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrators::Dop853;

    /// Two coupled oscillators spun like the plate: y = [x1, x2, v1, v2],
    /// Ã(t) = B0 + ω B1 + ω² B2 + ω̇ B3 with ω(t) = ω_s (t − sin(κt)/κ),
    /// stiff (ω2 = 40 ω1), forced through the ω̇ and ω² columns.
    struct Spun {
        b: Vec<DMatrix<f64>>,
        omega_s: f64,
        kappa: f64,
        /// the hub of the FMU's input model (ω₀ + ω̇ (t − t₀), ω̇) when set
        ramp: Option<(f64, f64, f64)>,
    }

    impl Spun {
        fn new(omega_s: f64, kappa: f64) -> Spun {
            let (w1, w2) = (30.0f64, 1200.0f64);
            let mut b: Vec<DMatrix<f64>> = (0..4).map(|_| DMatrix::zeros(5, 5)).collect();
            b[0][(0, 2)] = 1.0;
            b[0][(1, 3)] = 1.0;
            b[0][(2, 0)] = -w1 * w1;
            b[0][(3, 1)] = -w2 * w2;
            b[0][(2, 1)] = 50.0;
            b[0][(3, 0)] = 50.0;
            b[1][(2, 3)] = -2.0;
            b[1][(3, 2)] = 2.0;
            b[2][(2, 0)] = 1.0;
            b[2][(3, 1)] = 0.5;
            b[2][(2, 4)] = -0.01;
            b[3][(2, 4)] = -0.02;
            b[3][(3, 4)] = -0.05;
            b[3][(2, 1)] = 0.3;
            Spun { b, omega_s, kappa, ramp: None }
        }
        fn hub(&self, t: f64) -> (f64, f64) {
            if let Some((t0, w0, wd)) = self.ramp {
                return (w0 + wd * (t - t0), wd);
            }
            let k = self.kappa;
            (self.omega_s * (t - (k * t).sin() / k), self.omega_s * (1.0 - (k * t).cos()))
        }
    }

    impl OdeSystem for Spun {
        fn dim(&self) -> usize {
            4
        }
        fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
            let mut c = [0.0; 4];
            self.linear_coefficients(t, &mut c);
            for i in 0..4 {
                let mut acc = 0.0;
                for (k, b) in self.b.iter().enumerate() {
                    let mut r = b[(i, 4)];
                    for j in 0..4 {
                        r += b[(i, j)] * y[j];
                    }
                    acc += c[k] * r;
                }
                dydt[i] = acc;
            }
        }
        fn linear_terms(&self) -> usize {
            4
        }
        fn linear_term(&self, k: usize, m: &mut DMatrix<f64>) {
            m.copy_from(&self.b[k]);
        }
        fn linear_coefficients(&mut self, t: f64, c: &mut [f64]) {
            let (w, wd) = self.hub(t);
            c.copy_from_slice(&[1.0, w, w * w, wd]);
        }
    }

    fn tol(rtol: f64) -> Tolerances {
        Tolerances { rtol, atol: rtol * 1e-3 }
    }

    fn max_rel(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
        let scale = b.iter().flat_map(|r| r[..2].iter()).fold(0.0f64, |m, x| m.max(x.abs()));
        a.iter().zip(b).flat_map(|(x, y)| (0..2).map(move |i| (x[i] - y[i]).abs())).fold(0.0, f64::max) / scale
    }

    /// Observed trajectory at 1 ms over [0, t_end].
    fn observed(integ: &mut dyn Integrator, sys: &mut Spun, t_end: f64) -> Vec<Vec<f64>> {
        integ.reset(0.0, &[1e-3, 0.0, 0.0, 2e-3]);
        let mut rows = Vec::new();
        integ.advance_observed(sys, t_end, 10_000_000, 0.0, 1e-3, &mut |_t, y| rows.push(y.to_vec())).unwrap();
        rows
    }

    /// Against DOP853 at rtol 1e-12 along a spin-up that changes the stiffness
    /// by ~30 % of ω1²: the error falls with the tolerance and stays within
    /// 100 × rtol; the steps land on the 1 ms observation grid.
    #[test]
    fn converges_on_a_spun_oscillator() {
        let mut sys = Spun::new(4.0, 3.0);
        let reference = observed(&mut Dop853::new(4, tol(1e-12)), &mut sys, 1.0);
        assert_eq!(reference.len(), 1000);
        let mut last = f64::INFINITY;
        for rtol in [1e-4, 1e-6, 1e-8] {
            let mut ce = CachedExp::new(4, tol(rtol));
            let rows = observed(&mut ce, &mut sys, 1.0);
            assert_eq!(rows.len(), 1000);
            let err = max_rel(&rows, &reference);
            println!(
                "rtol {rtol:e}: error {err:.2e}, {} steps ({} rejected), {} rebuilds",
                ce.state.stats.steps_accepted, ce.state.stats.steps_rejected, ce.rebuilds
            );
            assert!(err < 100.0 * rtol, "rtol {rtol:e}: error {err:e}");
            assert!(err < last, "error did not fall: {err:e} after {last:e}");
            assert!(ce.state.stats.steps_accepted >= 1000);
            last = err;
        }
    }

    /// Constant coefficients: one cache, and the flow is exact over many
    /// periods (x'' = −ω1² x − 50 y ... against the eigen-solution by DOP853 at 1e-13).
    #[test]
    fn constant_coefficients_need_one_exponential() {
        let mut sys = Spun::new(0.0, 1.0);
        let mut ce = CachedExp::new(4, tol(1e-6));
        ce.reset(0.0, &[1e-3, 0.0, 0.0, 2e-3]);
        for k in 1..=2000 {
            ce.advance(&mut sys, k as f64 * 1e-3, 1000).unwrap();
        }
        let mut d = Dop853::new(4, tol(1e-13));
        d.reset(0.0, &[1e-3, 0.0, 0.0, 2e-3]);
        d.advance(&mut sys, 2.0, 10_000_000).unwrap();
        let err = (0..2).map(|i| (ce.y()[i] - d.y()[i]).abs()).fold(0.0, f64::max) / 2e-3;
        println!("constant: error {err:.2e} after 2000 doSteps, {} rebuilds", ce.rebuilds);
        assert_eq!(ce.rebuilds, 1);
        assert_eq!(ce.state.stats.steps_accepted, 2000);
        assert!(err < 1e-9, "{err:e}");
    }

    /// The FMU's input model: ω linear and ω̇ constant in each 1 ms call,
    /// ω̇ changing between calls. The cache is reused across calls (rebuilt
    /// only when the reference drifts), and the result matches DOP853 run
    /// through the same calls.
    #[test]
    fn communication_steps_reuse_the_cache() {
        let mut a = Spun::new(4.0, 3.0);
        let mut b = Spun::new(4.0, 3.0);
        let mut ce = CachedExp::new(4, tol(1e-8));
        let mut d = Dop853::new(4, tol(1e-12));
        ce.reset(0.0, &[1e-3, 0.0, 0.0, 2e-3]);
        d.reset(0.0, &[1e-3, 0.0, 0.0, 2e-3]);
        let mut worst = 0.0f64;
        for k in 0..1000 {
            let t0 = k as f64 * 1e-3;
            let (w, wd) = Spun::new(4.0, 3.0).hub(t0);
            a.ramp = Some((t0, w, wd));
            b.ramp = Some((t0, w, wd));
            ce.advance(&mut a, t0 + 1e-3, 1000).unwrap();
            d.advance(&mut b, t0 + 1e-3, 1_000_000).unwrap();
            worst = worst.max((0..2).map(|i| (ce.y()[i] - d.y()[i]).abs()).fold(0.0, f64::max));
        }
        println!(
            "doSteps: error {:.2e}, {} steps, {} rebuilds",
            worst / 2e-3,
            ce.state.stats.steps_accepted,
            ce.rebuilds
        );
        assert!(worst / 2e-3 < 1e-6, "{}", worst / 2e-3);
        assert!(ce.state.stats.steps_accepted >= 1000);
        // ω² moves the stiffness by 7 % here; still most calls reuse a cache
        assert!(ce.rebuilds < 250, "{} rebuilds in 1000 calls", ce.rebuilds);
    }

    /// A hub acceleration that only forces (B_3 one column, through the
    /// augmented 1) takes the φ-function path: its F, G, W blocks equal the
    /// general Van Loan blocks to round-off, and W_33 is zero.
    #[test]
    fn forcing_terms_equal_the_general_blocks() {
        let mut sys = Spun::new(4.0, 3.0);
        sys.b[3][(2, 1)] = 0.0;
        let mut ce = CachedExp::new(4, tol(1e-8));
        ce.reset(0.0, &[1e-3, 0.0, 0.0, 2e-3]);
        ce.load_terms(&mut sys).unwrap();
        assert_eq!(ce.forcing, vec![None, None, None, Some(4)]);
        for h in [1e-4, 1e-3, 2e-2] {
            ce.cache.c_ref.copy_from_slice(&[1.0, 3.0, 9.0, 40.0]);
            ce.rebuild(h).unwrap();
            let (s1, s2) = (ce.cache.s1.clone(), ce.cache.s2.clone());
            let forcing = std::mem::replace(&mut ce.forcing, vec![None; 4]);
            ce.rebuild(h).unwrap();
            ce.forcing = forcing;
            let rel = |a: &DMatrix<f64>, b: &DMatrix<f64>| (a - b).amax() / b.amax();
            assert!(rel(&s1, &ce.cache.s1) < 1e-12, "h {h}: F, G differ by {:.2e}", rel(&s1, &ce.cache.s1));
            assert!(rel(&s2, &ce.cache.s2) < 1e-12, "h {h}: W differ by {:.2e}", rel(&s2, &ce.cache.s2));
            let (n, na) = (5, ce.active.len());
            let j3 = ce.active.iter().position(|&k| k == 3).unwrap();
            let w33 = ce.cache.s2.view((0, pair_index(na, j3, j3) * n), (n, n)).amax();
            assert!(
                w33 <= 1e-11 * ce.cache.s2.amax(),
                "W_33 from the general blocks: {w33:.2e} of {:.2e}",
                ce.cache.s2.amax()
            );
        }
    }

    /// save → restore continues bit for bit (the cache is rebuilt from the
    /// saved (h, c^r)); corrupted states are refused.
    #[test]
    fn save_restore_continues_bit_identically() {
        let mut sys = Spun::new(4.0, 3.0);
        let mut x = CachedExp::new(4, tol(1e-7));
        x.reset(0.0, &[1e-3, 0.0, 0.0, 2e-3]);
        for k in 1..=300 {
            x.advance(&mut sys, k as f64 * 1e-3, 1000).unwrap();
        }
        let saved = x.save();
        let mut y = CachedExp::new(4, tol(1e-7));
        y.restore(&saved).unwrap();
        for k in 301..=600 {
            x.advance(&mut sys, k as f64 * 1e-3, 1000).unwrap();
            y.advance(&mut sys, k as f64 * 1e-3, 1000).unwrap();
            assert_eq!(
                x.y().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                y.y().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "call {k}"
            );
        }
        let mut z = CachedExp::new(4, tol(1e-7));
        let mut bad = saved.clone();
        bad.step_mut().y.pop();
        assert!(z.restore(&bad).is_err());
        let SavedIntegrator::CachedExp(mut c) = saved.clone() else { panic!() };
        c.coefficients = vec![1.0; 65];
        assert!(z.restore(&SavedIntegrator::CachedExp(c)).is_err());
        let SavedIntegrator::CachedExp(mut c) = saved.clone() else { panic!() };
        c.quiet = 65;
        assert!(z.restore(&SavedIntegrator::CachedExp(c)).is_err());
        // a counter beyond any real run (a corrupted state) is refused, not
        // saturated into u64::MAX (which overflowed the stats later)
        bad = saved.clone();
        bad.step_mut().stats.rhs_evaluations = u64::MAX;
        let before = (z.t(), z.y().to_vec());
        assert!(z.restore(&bad).unwrap_err().contains("exceeds the counter limit"));
        assert_eq!((z.t(), z.y().to_vec()), before, "a refused state changed the integrator");
        // every float spoiled, every counter over the limit
        assert!(crate::integrators::test_systems::assert_restore_refusals(&mut x) > 3 * (4 + 2 + 2));
    }

    /// A system without the linear-terms form is refused, state unchanged.
    #[test]
    fn refuses_a_general_system() {
        struct Plain;
        impl OdeSystem for Plain {
            fn dim(&self) -> usize {
                1
            }
            fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
                d[0] = -y[0] * y[0];
            }
        }
        let mut ce = CachedExp::new(1, tol(1e-6));
        ce.reset(0.0, &[1.0]);
        assert!(matches!(ce.advance(&mut Plain, 1.0, 100), Err(IntegrationError::BadArgument(_))));
        assert_eq!((ce.t(), ce.y()[0]), (0.0, 1.0));
    }
}

//! Natural frequencies of the model linearised about its static
//! equilibrium at constant hub speed W (rad/s): `M δq̈ + 2W G δq̇ + K δq = 0`.
//!
//! Levels linear and stiffened use the assembled matrices,
//! K = K_b + W² C₃₃ (+ W² K_gc); the nonlinear levels find the equilibrium by
//! Newton's method and differentiate the forces numerically. Without
//! gyroscopic coupling the problem is the symmetric K v = λ M v and λ < 0
//! (divergence) is reported as a negative squared frequency; with coupling
//! (full level, rotary inertia) the eigenvalues of the first-order form are
//! used: s = ±iω gives ω, a real pair ±σ gives ω² = −σ² (growth rate σ),
//! and a complex quadruple ±σ ± iω (flutter) gives two modes with squared
//! frequency ω² > 0 and growth rate σ.

use super::Plate;
use crate::config::Level;
use nalgebra::{Complex, DMatrix, DVector};

/// Linearised frequencies, ascending.
#[derive(Clone, Debug, PartialEq)]
pub struct Frequencies {
    /// Hub speed (rad/s).
    pub omega: f64,
    /// sign(ω²)·√|ω²| (rad/s): negative means unstable.
    pub frequencies: Vec<f64>,
    /// Squared frequencies (rad²/s²).
    pub squared: Vec<f64>,
    /// Growth rate σ ≥ 0 (1/s) of each mode: the largest real part of its
    /// eigenvalues s = σ ± iω. Zero for a stable mode; √(−ω²) for a
    /// divergence (ω² < 0); σ with ω² > 0 for flutter (gyroscopic case only).
    pub growth: Vec<f64>,
    /// Dominant basis function of each mode (symmetric case) or "mode k".
    pub labels: Vec<String>,
}

/// The modes of an undamped gyroscopic system from the 2n eigenvalues of its
/// first-order form, as (ω², growth rate σ ≥ 0), unsorted: one mode per
/// eigenvalue in the upper half plane, s = ±σ' + iω gives (ω², |σ'|) (the
/// spectrum is symmetric under s → −s, so a flutter quadruple ±σ ± iω gives
/// two modes, both growing at σ), and one per real pair ±σ, (−σ², σ)
/// (divergence). Parts below 1e-9 of the largest |s| count as zero.
pub(super) fn spectrum_modes(ev: &[Complex<f64>]) -> Vec<(f64, f64)> {
    let scale = ev.iter().map(|c| c.norm()).fold(0.0, f64::max).max(1e-300);
    let tol = 1e-9 * scale;
    let mut modes: Vec<(f64, f64)> = vec![];
    let mut real: Vec<f64> = vec![];
    for c in ev {
        if c.im.abs() > tol {
            if c.im > 0.0 {
                modes.push((c.im * c.im, if c.re.abs() > tol { c.re.abs() } else { 0.0 }));
            }
        } else {
            real.push(c.re);
        }
    }
    real.sort_by(|a, b| b.partial_cmp(a).unwrap());
    real.truncate(real.len() / 2);
    modes.extend(real.iter().map(|r| (-r * r, r.max(0.0))));
    modes
}

impl Plate {
    /// Generalised force (M q̈) at (q, q̇) and hub speed W, ω̇ = 0.
    fn force(&self, q: &[f64], qd: &[f64], w: f64, s: &mut super::Scratch) -> DVector<f64> {
        let mut qdd = vec![0.0; self.nd];
        self.accel(q, qd, w, 0.0, s, &mut qdd);
        &self.md * DVector::from_vec(qdd)
    }

    /// Static equilibrium q* at hub speed W (ω̇ = 0).
    pub fn equilibrium(&self, w: f64) -> Vec<f64> {
        let nd = self.nd;
        let mut q = vec![0.0; nd];
        if nd == 0 {
            return q;
        }
        let mut s = self.scratch();
        let zero = vec![0.0; nd];
        let scale = self.cfg.plate.h;
        for _ in 0..30 {
            let f = self.force(&q, &zero, w, &mut s);
            let k = self.stiffness_fd(&q, w, &mut s);
            let Some(lu) = k.lu().solve(&f) else { break };
            let mut step = 0.0f64;
            for i in 0..nd {
                q[i] += lu[i];
                step = step.max(lu[i].abs());
            }
            if step < 1e-13 * scale {
                break;
            }
        }
        q
    }

    /// K = −∂F/∂q at q by central differences.
    fn stiffness_fd(&self, q: &[f64], w: f64, s: &mut super::Scratch) -> DMatrix<f64> {
        let nd = self.nd;
        let zero = vec![0.0; nd];
        let mut k = DMatrix::zeros(nd, nd);
        let mut qp = q.to_vec();
        let d = 1e-6 * self.cfg.plate.h;
        for j in 0..nd {
            qp[j] = q[j] + d;
            let fp = self.force(&qp, &zero, w, s);
            qp[j] = q[j] - d;
            let fm = self.force(&qp, &zero, w, s);
            qp[j] = q[j];
            k.set_column(j, &(-(fp - fm) / (2.0 * d)));
        }
        k
    }

    /// Linearised stiffness at hub speed W.
    pub fn tangent_stiffness(&self, w: f64) -> DMatrix<f64> {
        let a = &self.asm;
        let n3 = a.n3;
        match self.level {
            Level::Rigid => DMatrix::zeros(0, 0),
            Level::Linear => &a.kb + a.c.view((0, 0), (n3, n3)) * (w * w),
            Level::Stiffened | Level::Averaged => &a.kb + (a.c.view((0, 0), (n3, n3)) + &a.kgc) * (w * w),
            Level::Nonlinear | Level::Full => {
                let q = self.equilibrium(w);
                let mut s = self.scratch();
                self.stiffness_fd(&q, w, &mut s)
            }
        }
    }

    /// Frequencies of the model linearised at hub speed W (rad/s).
    pub fn frequencies(&self, w: f64) -> Frequencies {
        let nd = self.nd;
        let k = self.tangent_stiffness(w);
        let k = (&k + k.transpose()) * 0.5;
        let gy = &*self.gd * (2.0 * w);
        let gnorm = gy.amax();
        let mnorm = self.md.amax();
        let mut out = Frequencies { omega: w, frequencies: vec![], squared: vec![], growth: vec![], labels: vec![] };
        if nd == 0 {
            return out;
        }
        let labels = self.labels();
        if gnorm <= 1e-14 * mnorm * (k.amax() / mnorm).sqrt() {
            let chol = self.md.clone().cholesky().expect("M positive definite");
            let l = chol.l();
            let linv = l.clone().try_inverse().expect("invertible L");
            let a = &linv * &k * linv.transpose();
            let a = (&a + a.transpose()) * 0.5;
            let eig = a.symmetric_eigen();
            let mut idx: Vec<usize> = (0..nd).collect();
            idx.sort_by(|&i, &j| eig.eigenvalues[i].partial_cmp(&eig.eigenvalues[j]).unwrap());
            for i in idx {
                let lam = eig.eigenvalues[i];
                out.squared.push(lam);
                out.frequencies.push(lam.signum() * lam.abs().sqrt());
                out.growth.push((-lam).max(0.0).sqrt());
                // modal vector v = L⁻ᵀ u; label by the largest M-weighted component
                let u = eig.eigenvectors.column(i);
                let v = linv.transpose() * u;
                let mut best = 0;
                let mut bv = -1.0;
                for r in 0..nd {
                    let e = v[r] * v[r] * self.md[(r, r)];
                    if e > bv {
                        bv = e;
                        best = r;
                    }
                }
                out.labels.push(labels[best].clone());
            }
        } else {
            // Mass-normalised coordinates x = Lᵀ q (M = L Lᵀ): K̃ = L⁻¹ K L⁻ᵀ,
            // G̃ = L⁻¹ G_y L⁻ᵀ (skew). If K̃ > 0, the first-order form in
            // (K̃^½ x, ẋ) has the skew-symmetric matrix [[0, K̃^½], [−K̃^½, −G̃]]:
            // a normal matrix, so its eigenvalues ±iω are perfectly
            // conditioned; iA is Hermitian and solved as such.
            let l = self.md.clone().cholesky().expect("M positive definite").l();
            let linv = l.try_inverse().expect("invertible L");
            let kt = &linv * &k * linv.transpose();
            let kt = (&kt + kt.transpose()) * 0.5;
            let gt = &linv * &gy * linv.transpose();
            let eig = kt.clone().symmetric_eigen();
            let mut sq: Vec<(f64, f64)>;
            if eig.eigenvalues.min() > 0.0 {
                let sqrt_l = DMatrix::from_diagonal(&eig.eigenvalues.map(|v| v.sqrt()));
                let kh = &eig.eigenvectors * sqrt_l * eig.eigenvectors.transpose();
                let mut a = DMatrix::<Complex<f64>>::zeros(2 * nd, 2 * nd);
                for i in 0..nd {
                    for j in 0..nd {
                        // iA: A = [[0, Kh], [−Kh, −G̃]]
                        a[(i, nd + j)] = Complex::new(0.0, kh[(i, j)]);
                        a[(nd + i, j)] = Complex::new(0.0, -kh[(i, j)]);
                        a[(nd + i, nd + j)] = Complex::new(0.0, -gt[(i, j)]);
                    }
                }
                let ev = a.symmetric_eigenvalues();
                // K̃ > 0 with skew G̃: conservative and stable, no growth
                sq = ev.iter().filter(|v| **v > 0.0).map(|w| (w * w, 0.0)).collect();
                // zero modes appear as ±0: keep count nd
                while sq.len() < nd {
                    sq.push((0.0, 0.0));
                }
                sq.truncate(nd);
            } else {
                // First-order form in (x, ẋ/c), c = √max|eig K̃|: a similarity
                // transform of [[0, I], [−M⁻¹K, −M⁻¹G_y]] whose norm is of the
                // order of the largest frequency instead of its square, so the
                // eigenvalues' rounding error (real parts of stable modes
                // included) stays ~ machine epsilon × the largest frequency.
                let c = eig.eigenvalues.amax().sqrt().max(1e-300);
                let mut s = DMatrix::zeros(2 * nd, 2 * nd);
                s.view_mut((0, nd), (nd, nd)).fill_diagonal(c);
                s.view_mut((nd, 0), (nd, nd)).copy_from(&(-&kt / c));
                s.view_mut((nd, nd), (nd, nd)).copy_from(&(-&gt));
                let ev = s.complex_eigenvalues();
                sq = spectrum_modes(ev.as_slice());
            }
            sq.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
            for (i, (lam, growth)) in sq.into_iter().enumerate() {
                out.squared.push(lam);
                out.frequencies.push(lam.signum() * lam.abs().sqrt());
                out.growth.push(growth);
                out.labels.push(format!("mode {}", i + 1));
            }
        }
        out
    }
}

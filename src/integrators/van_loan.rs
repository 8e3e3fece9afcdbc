//! Van Loan's block-triangular exponentials with a shared diagonal block
//! (C. F. Van Loan, "Computing integrals involving the matrix exponential",
//! IEEE TAC 23, 1978): for one n × n matrix A and several pairs (P, Q),
//!
//! ```text
//! exp([[A, P, 0], [0, A, Q], [0, 0, A]]) = [[E, X₁₂, X₁₃], [0, E, X₂₃], [0, 0, E]],
//! X₁₂ = ∫₀¹ e^{(1−s)A} P e^{sA} ds,
//! X₁₃ = ∫∫_{0<r<s<1} e^{(1−s)A} P e^{(s−r)A} Q e^{rA} dr ds,
//! ```
//!
//! (with Q = I, X₁₃ = ∫₀¹ e^{(1−s)A} P e^{sA} s ds). The cached
//! exponential ([`super::CachedExp`]) needs X₁₂ and X₁₃ of several such
//! matrices per rebuild (its F_k, G_k and second-order W), all with the
//! same A.
//!
//! **Method.** Scaling and squaring with the degree-13 Padé approximant, as
//! [`super::expm::Expm`] (Higham 2005), done on the blocks: a product of
//! two block upper-triangular matrices with equal diagonal blocks is one
//! again, and its off-diagonal blocks cost 7 products of n × n blocks
//! (the dense 3n × 3n product: 27); the Padé denominator is solved through
//! its diagonal block; the diagonal blocks (the powers of A, the
//! denominator's factors) are computed once per A for every pair. A is
//! balanced by exact powers of two (D⁻¹AD, the same D applied to P and Q),
//! and P, Q are scaled by a power of two ε to 1-norm ≤ ‖A‖₁, so the whole
//! matrix has 1-norm ≤ 2‖A‖₁ and every pair takes the squarings chosen for
//! A (X₁₂ scales by ε, X₁₃ by ε²: undone exactly). No allocation after
//! [`VanLoan::new`].

use super::dense::{balance, gemm};
use super::dense_lu::DenseLu;
use super::expm::{axpy_m, one_norm, pade13_parts, Pade13, B13, THETA13};
use nalgebra::DMatrix;

/// The second off-diagonal block Q.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Second<'a> {
    /// Q = I.
    Identity,
    /// Q = P (then X₂₃ = X₁₂, not computed twice).
    Same,
    /// Any Q (the tests' general case).
    #[cfg_attr(not(test), allow(dead_code))]
    Matrix(&'a DMatrix<f64>),
}

/// The off-diagonal blocks (1,2), (2,3), (1,3) of a block upper-triangular
/// matrix whose diagonal blocks are equal (and kept elsewhere).
#[derive(Clone, Debug)]
struct Off {
    x12: DMatrix<f64>,
    x23: DMatrix<f64>,
    x13: DMatrix<f64>,
}

impl Off {
    fn new(n: usize) -> Off {
        Off { x12: DMatrix::zeros(n, n), x23: DMatrix::zeros(n, n), x13: DMatrix::zeros(n, n) }
    }

    /// self = Σ c X over the terms, block by block (the (2,3) block too
    /// unless `same`).
    fn combine(&mut self, terms: &[(f64, &Off)], same: bool) {
        self.x12.fill(0.0);
        self.x13.fill(0.0);
        if !same {
            self.x23.fill(0.0);
        }
        for &(c, x) in terms {
            axpy_m(&mut self.x12, c, &x.x12);
            axpy_m(&mut self.x13, c, &x.x13);
            if !same {
                axpy_m(&mut self.x23, c, &x.x23);
            }
        }
    }
}

/// The (2,3) block, which is the (1,2) block when Q = P.
fn x23(o: &Off, same: bool) -> &DMatrix<f64> {
    if same {
        &o.x12
    } else {
        &o.x23
    }
}

/// out = (ad, a) (bd, b), off-diagonal blocks only: ad, bd the diagonal
/// blocks. `out` must differ from a and b.
fn mul(out: &mut Off, ad: &DMatrix<f64>, a: &Off, bd: &DMatrix<f64>, b: &Off, same: bool) {
    gemm(&mut out.x12, 1.0, ad, &b.x12, 0.0);
    gemm(&mut out.x12, 1.0, &a.x12, bd, 1.0);
    if !same {
        gemm(&mut out.x23, 1.0, ad, &b.x23, 0.0);
        gemm(&mut out.x23, 1.0, &a.x23, bd, 1.0);
    }
    gemm(&mut out.x13, 1.0, ad, &b.x13, 0.0);
    gemm(&mut out.x13, 1.0, &a.x12, x23(b, same), 1.0);
    gemm(&mut out.x13, 1.0, &a.x13, bd, 1.0);
}

/// Work space for the exponentials of one A with several (P, Q).
#[derive(Clone, Debug)]
pub(crate) struct VanLoan {
    n: usize,
    /// Balancing of A: the blocks are D⁻¹ X D with D = diag(d).
    d: Vec<f64>,
    /// ‖D⁻¹AD‖₁ and the squarings s chosen from 2 ‖D⁻¹AD‖₁.
    norm: f64,
    squarings: u32,
    /// Diagonal blocks of the scaled matrix M/2^s: A/2^s and its powers, the
    /// inner Padé sums, the numerator's blocks, the denominator's factors
    /// and R = exp(A/2^s) (the Padé quotient).
    a: DMatrix<f64>,
    a2: DMatrix<f64>,
    a4: DMatrix<f64>,
    a6: DMatrix<f64>,
    t1: DMatrix<f64>,
    w: DMatrix<f64>,
    t2: DMatrix<f64>,
    r: DMatrix<f64>,
    lu: DenseLu<f64>,
    ready: bool,
    /// Off-diagonal work: M, its powers, the Padé sums, the quotient and
    /// the squarings.
    m: Off,
    p2: Off,
    p4: Off,
    p6: Off,
    ot: Off,
    ow: Off,
    ou: Off,
    ov: Off,
    e: DMatrix<f64>,
    tmp: DMatrix<f64>,
}

impl VanLoan {
    pub(crate) fn new(n: usize) -> VanLoan {
        let z = || DMatrix::zeros(n, n);
        VanLoan {
            n,
            d: vec![1.0; n],
            norm: 0.0,
            squarings: 0,
            a: z(),
            a2: z(),
            a4: z(),
            a6: z(),
            t1: z(),
            w: z(),
            t2: z(),
            r: z(),
            lu: DenseLu::new(n),
            ready: false,
            m: Off::new(n),
            p2: Off::new(n),
            p4: Off::new(n),
            p6: Off::new(n),
            ot: Off::new(n),
            ow: Off::new(n),
            ou: Off::new(n),
            ov: Off::new(n),
            e: z(),
            tmp: z(),
        }
    }

    /// Take A: balance it, choose the squarings, compute the diagonal
    /// blocks of the Padé approximant. False if A is not finite or the
    /// denominator is singular.
    pub(crate) fn set_diagonal(&mut self, a: &DMatrix<f64>) -> bool {
        let n = self.n;
        assert_eq!(a.shape(), (n, n), "VanLoan: shape of A");
        self.ready = false;
        self.a.copy_from(a);
        balance(&mut self.a, &mut self.d);
        self.norm = one_norm(&self.a);
        if !self.norm.is_finite() {
            return false;
        }
        let nu = 2.0 * self.norm;
        self.squarings = if nu > THETA13 { (nu / THETA13).log2().ceil().max(0.0) as u32 } else { 0 };
        self.a *= 0.5f64.powi(self.squarings as i32);
        // the diagonal blocks: T1, W, T2 kept for the off-diagonal products,
        // V into r, U = A W into tmp
        let p = Pade13 {
            a2: &mut self.a2,
            a4: &mut self.a4,
            a6: &mut self.a6,
            t1: &mut self.t1,
            w: &mut self.w,
            t2: &mut self.t2,
            v: &mut self.r,
        };
        pade13_parts(&self.a, p);
        gemm(&mut self.tmp, 1.0, &self.a, &self.w, 0.0);
        {
            let den = self.lu.matrix_mut();
            den.copy_from(&self.r);
            *den -= &self.tmp;
        }
        if !self.lu.factor() {
            return false;
        }
        self.r += &self.tmp;
        for col in self.r.as_mut_slice().chunks_exact_mut(n) {
            self.lu.solve(col);
        }
        self.ready = self.r.iter().all(|x| x.is_finite());
        self.ready
    }

    /// X₁₂ and X₁₃ of exp([[A, P, 0], [0, A, Q], [0, 0, A]]) for the A of
    /// the last [`VanLoan::set_diagonal`]. False if that failed or a result
    /// is not finite.
    pub(crate) fn exp(
        &mut self,
        p: &DMatrix<f64>,
        q: Second<'_>,
        x12: &mut DMatrix<f64>,
        x13: &mut DMatrix<f64>,
    ) -> bool {
        let n = self.n;
        assert!(p.shape() == (n, n) && x12.shape() == (n, n) && x13.shape() == (n, n), "VanLoan: shapes");
        if !self.ready {
            return false;
        }
        let same = matches!(q, Second::Same);
        // balanced P (and Q), then scaled by ε / 2^s
        let d = &self.d;
        for j in 0..n {
            for i in 0..n {
                self.m.x12[(i, j)] = p[(i, j)] * d[j] / d[i];
            }
        }
        let np = one_norm(&self.m.x12);
        let nq = match q {
            Second::Identity => {
                self.m.x23.fill_with_identity();
                1.0
            }
            Second::Same => np,
            Second::Matrix(qm) => {
                for j in 0..n {
                    for i in 0..n {
                        self.m.x23[(i, j)] = qm[(i, j)] * d[j] / d[i];
                    }
                }
                one_norm(&self.m.x23)
            }
        };
        let big = np.max(nq);
        if !big.is_finite() {
            return false;
        }
        if big == 0.0 {
            x12.fill(0.0);
            x13.fill(0.0);
            return true;
        }
        let target = if self.norm > 0.0 { self.norm } else { 1.0 };
        let eps = 2f64.powi((target / big).log2().floor() as i32);
        let c = eps * 0.5f64.powi(self.squarings as i32);
        self.m.x12 *= c;
        if !same {
            self.m.x23 *= c;
        }
        self.m.x13.fill(0.0);
        let b = &B13;
        // powers of M
        mul(&mut self.p2, &self.a, &self.m, &self.a, &self.m, same);
        mul(&mut self.p4, &self.a2, &self.p2, &self.a2, &self.p2, same);
        mul(&mut self.p6, &self.a4, &self.p4, &self.a2, &self.p2, same);
        // W = P6 T1 + b7 P6 + b5 P4 + b3 P2 (T1 = b13 P6 + b11 P4 + b9 P2), U = M W
        self.ot.combine(&[(b[13], &self.p6), (b[11], &self.p4), (b[9], &self.p2)], same);
        mul(&mut self.ow, &self.a6, &self.p6, &self.t1, &self.ot, same);
        accumulate(&mut self.ow, &[(b[7], &self.p6), (b[5], &self.p4), (b[3], &self.p2)], same);
        mul(&mut self.ou, &self.a, &self.m, &self.w, &self.ow, same);
        // V = P6 T2 + b6 P6 + b4 P4 + b2 P2 (T2 = b12 P6 + b10 P4 + b8 P2)
        self.ot.combine(&[(b[12], &self.p6), (b[10], &self.p4), (b[8], &self.p2)], same);
        mul(&mut self.ov, &self.a6, &self.p6, &self.t2, &self.ot, same);
        accumulate(&mut self.ov, &[(b[6], &self.p6), (b[4], &self.p4), (b[2], &self.p2)], same);
        // N = V − U (into p2), S = V + U (into ov); R = N⁻¹ S block by block:
        // R₁₂ = N_d⁻¹ (S₁₂ − N₁₂ R_d), R₂₃ likewise, R₁₃ = N_d⁻¹ (S₁₃ − N₁₂ R₂₃ − N₁₃ R_d)
        self.p2.combine(&[(1.0, &self.ov), (-1.0, &self.ou)], same);
        accumulate(&mut self.ov, &[(1.0, &self.ou)], same);
        let r = &mut self.ov;
        gemm(&mut r.x12, -1.0, &self.p2.x12, &self.r, 1.0);
        solve_columns(&self.lu, &mut r.x12, n);
        if !same {
            gemm(&mut r.x23, -1.0, &self.p2.x23, &self.r, 1.0);
            solve_columns(&self.lu, &mut r.x23, n);
        }
        let r23 = if same { &r.x12 } else { &r.x23 };
        gemm(&mut r.x13, -1.0, &self.p2.x12, r23, 1.0);
        gemm(&mut r.x13, -1.0, &self.p2.x13, &self.r, 1.0);
        solve_columns(&self.lu, &mut r.x13, n);
        // squarings: (E, R) ← (E², E R + R E, …)
        self.e.copy_from(&self.r);
        for _ in 0..self.squarings {
            mul(&mut self.p4, &self.e, &self.ov, &self.e, &self.ov, same);
            std::mem::swap(&mut self.p4, &mut self.ov);
            gemm(&mut self.tmp, 1.0, &self.e, &self.e, 0.0);
            std::mem::swap(&mut self.tmp, &mut self.e);
        }
        // undo ε and the balancing
        let (s12, s13) = (1.0 / eps, 1.0 / (eps * eps));
        for j in 0..n {
            for i in 0..n {
                let f = d[i] / d[j];
                x12[(i, j)] = self.ov.x12[(i, j)] * s12 * f;
                x13[(i, j)] = self.ov.x13[(i, j)] * s13 * f;
            }
        }
        x12.iter().chain(x13.iter()).all(|x| x.is_finite())
    }
}

/// y += Σ c X, block by block.
fn accumulate(y: &mut Off, terms: &[(f64, &Off)], same: bool) {
    for &(c, x) in terms {
        axpy_m(&mut y.x12, c, &x.x12);
        axpy_m(&mut y.x13, c, &x.x13);
        if !same {
            axpy_m(&mut y.x23, c, &x.x23);
        }
    }
}

fn solve_columns(lu: &DenseLu<f64>, m: &mut DMatrix<f64>, n: usize) {
    for col in m.as_mut_slice().chunks_exact_mut(n) {
        lu.solve(col);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrators::expm::Expm;

    /// The blocks (1,2), (1,3) of the dense exponential of the 3n × 3n matrix.
    fn dense(a: &DMatrix<f64>, p: &DMatrix<f64>, q: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = a.nrows();
        let mut m = DMatrix::zeros(3 * n, 3 * n);
        for b in 0..3 {
            m.view_mut((b * n, b * n), (n, n)).copy_from(a);
        }
        m.view_mut((0, n), (n, n)).copy_from(p);
        m.view_mut((n, 2 * n), (n, n)).copy_from(q);
        // balanced as the cached exponential did before the block method
        let mut d = vec![1.0; 3 * n];
        balance(&mut m, &mut d);
        let mut out = DMatrix::zeros(3 * n, 3 * n);
        assert!(Expm::new(3 * n).exp(&m, &mut out));
        let f = |r: usize, c: usize| out[(r, c)] * d[r] / d[c];
        (DMatrix::from_fn(n, n, |i, j| f(i, n + j)), DMatrix::from_fn(n, n, |i, j| f(i, 2 * n + j)))
    }

    /// A spun-plate-like A = h [[0, I], [−K, −C]] with K spanning four
    /// decades of ω², and the plate's kind of P: a perturbation of the
    /// stiffness and damping rows.
    fn plate_like(n2: usize, h: f64, rnd: &mut impl FnMut() -> f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = 2 * n2;
        let mut a = DMatrix::zeros(n, n);
        let mut p = DMatrix::zeros(n, n);
        for i in 0..n2 {
            a[(i, n2 + i)] = h;
            let w = 30.0 * 10f64.powf(2.0 * i as f64 / (n2 as f64 - 1.0).max(1.0));
            a[(n2 + i, i)] = -h * w * w;
            a[(n2 + i, n2 + i)] = -h * 1e-3 * w;
            for j in 0..n2 {
                a[(n2 + i, j)] += 0.05 * h * w * w * rnd();
                p[(n2 + i, j)] = h * 0.1 * w * w * rnd();
                p[(n2 + i, n2 + j)] = h * 2.0 * rnd();
            }
        }
        (a, p)
    }

    fn rel(x: &DMatrix<f64>, want: &DMatrix<f64>) -> f64 {
        (x - want).amax() / want.amax().max(f64::MIN_POSITIVE)
    }

    /// Every kind of Q against the dense 3n × 3n exponential: random
    /// matrices from 1e-3 to 40 in norm (no squaring to several), and
    /// plate-like ones with ω h from 0.03 to 30 (balancing, ε scaling).
    #[test]
    fn blocks_equal_the_dense_exponential() {
        let mut rnd = crate::integrators::test_systems::uniform(4242, -1.0);
        let mut cases = Vec::new();
        for scale in [1e-3, 0.3, 2.0, 9.0, 40.0] {
            let n = 6;
            let a = DMatrix::from_fn(n, n, |_, _| rnd() * scale);
            let p = DMatrix::from_fn(n, n, |_, _| rnd() * scale * 3.0);
            let q = DMatrix::from_fn(n, n, |_, _| rnd() * scale * 0.2);
            cases.push((a, p, q));
        }
        for h in [1e-6, 1e-4, 1e-3] {
            let (a, p) = plate_like(4, h, &mut rnd);
            let q = DMatrix::from_fn(8, 8, |_, _| rnd() * h * 1e3);
            cases.push((a, p, q));
        }
        for (a, p, q) in &cases {
            let n = a.nrows();
            let mut vl = VanLoan::new(n);
            assert!(vl.set_diagonal(a));
            let (mut x12, mut x13) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
            let id = DMatrix::identity(n, n);
            for (second, qq) in [(Second::Identity, &id), (Second::Same, p), (Second::Matrix(q), q)] {
                assert!(vl.exp(p, second, &mut x12, &mut x13));
                let (w12, w13) = dense(a, p, qq);
                let (e12, e13) = (rel(&x12, &w12), rel(&x13, &w13));
                assert!(
                    e12 < 1e-11 && e13 < 1e-11,
                    "norm {:.3e}, {second:?}: errors {e12:.2e}, {e13:.2e}",
                    one_norm(a)
                );
            }
        }
    }

    /// X₁₂ = ∫ e^{(1−s)A} P e^{sA} ds for commuting A, P: P e^A; and
    /// X₁₃ with Q = I: ∫ (1 − s) ds P e^A = P e^A / 2. A zero P gives zeros,
    /// a non-finite A or P is refused.
    #[test]
    fn closed_forms_and_refusals() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 3.0, -3.0, 0.0]);
        let p = &a * 0.7;
        let mut vl = VanLoan::new(2);
        assert!(vl.set_diagonal(&a));
        let (mut x12, mut x13) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
        assert!(vl.exp(&p, Second::Identity, &mut x12, &mut x13));
        let ea = a.clone().exp();
        let want = &p * &ea;
        assert!(rel(&x12, &want) < 1e-13, "{x12} vs {want}");
        assert!(rel(&x13, &(&want * 0.5)) < 1e-13);
        assert!(vl.exp(&DMatrix::zeros(2, 2), Second::Same, &mut x12, &mut x13));
        assert!(x12.iter().chain(x13.iter()).all(|&x| x == 0.0));
        let mut bad = p.clone();
        bad[(0, 1)] = f64::NAN;
        assert!(!vl.exp(&bad, Second::Identity, &mut x12, &mut x13));
        let mut bad_a = a.clone();
        bad_a[(1, 0)] = f64::INFINITY;
        assert!(!vl.set_diagonal(&bad_a));
        assert!(!vl.exp(&p, Second::Identity, &mut x12, &mut x13), "a refused A leaves nothing to exponentiate with");
    }
}

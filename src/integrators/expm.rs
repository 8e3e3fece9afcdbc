//! Matrix exponential by scaling and squaring with diagonal Padé
//! approximants of degree 3, 5, 7, 9 or 13 chosen from the 1-norm (Higham,
//! "The scaling and squaring method for the matrix exponential revisited",
//! 2005). All work space is allocated once; `exp` does not allocate.

use super::dense::gemm;
use super::dense_lu::DenseLu;
use nalgebra::DMatrix;

const THETA: [(usize, f64); 4] =
    [(3, 1.495585217958292e-2), (5, 2.53939833006323e-1), (7, 9.504178996162932e-1), (9, 2.097847961257068)];
pub(crate) const THETA13: f64 = 5.371920351148152;

const B3: [f64; 4] = [120.0, 60.0, 12.0, 1.0];
const B5: [f64; 6] = [30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0];
const B7: [f64; 8] = [17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0];
const B9: [f64; 10] =
    [17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0, 110880.0, 3960.0, 90.0, 1.0];
pub(crate) const B13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];

/// Work space for exponentials of n × n matrices.
#[derive(Clone, Debug)]
pub struct Expm {
    n: usize,
    a: DMatrix<f64>,
    a2: DMatrix<f64>,
    a4: DMatrix<f64>,
    a6: DMatrix<f64>,
    u: DMatrix<f64>,
    v: DMatrix<f64>,
    t: DMatrix<f64>,
    w: DMatrix<f64>,
    t2: DMatrix<f64>,
    lu: DenseLu<f64>,
}

/// y += a x (matrices of equal shape).
pub(crate) fn axpy_m(y: &mut DMatrix<f64>, a: f64, x: &DMatrix<f64>) {
    for (yi, xi) in y.as_mut_slice().iter_mut().zip(x.as_slice()) {
        *yi += a * xi;
    }
}

pub(crate) fn one_norm(m: &DMatrix<f64>) -> f64 {
    (0..m.ncols()).map(|j| m.column(j).iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

impl Expm {
    pub fn new(n: usize) -> Self {
        let z = || DMatrix::zeros(n, n);
        Expm { n, a: z(), a2: z(), a4: z(), a6: z(), u: z(), v: z(), t: z(), w: z(), t2: z(), lu: DenseLu::new(n) }
    }

    /// out = exp(m). Returns false if the Padé denominator is singular
    /// (cannot happen for the chosen degrees in exact arithmetic).
    pub fn exp(&mut self, m: &DMatrix<f64>, out: &mut DMatrix<f64>) -> bool {
        let n = self.n;
        assert_eq!(m.nrows(), n);
        let norm = one_norm(m);
        if !norm.is_finite() {
            return false;
        }
        self.a.copy_from(m);
        let mut s = 0u32;
        let deg = THETA.iter().find(|(_, th)| norm <= *th).map(|(d, _)| *d);
        match deg {
            Some(d) => self.pade_low(d),
            None => {
                if norm > THETA13 {
                    s = (norm / THETA13).log2().ceil().max(0.0) as u32;
                    self.a *= 0.5f64.powi(s as i32);
                }
                self.pade13();
            }
        }
        // R = (V − U)⁻¹ (V + U): factor V − U, solve for each column of V + U
        {
            let t = self.lu.matrix_mut();
            t.copy_from(&self.v);
            *t -= &self.u;
        }
        if !self.lu.factor() {
            return false;
        }
        out.copy_from(&self.v);
        *out += &self.u;
        for col in out.as_mut_slice().chunks_exact_mut(n) {
            self.lu.solve(col);
        }
        for _ in 0..s {
            gemm(&mut self.t, 1.0, out, out, 0.0);
            out.copy_from(&self.t);
        }
        true
    }

    fn pade_low(&mut self, d: usize) {
        let b: &[f64] = match d {
            3 => &B3,
            5 => &B5,
            7 => &B7,
            _ => &B9,
        };
        let n = self.n;
        gemm(&mut self.a2, 1.0, &self.a, &self.a, 0.0);
        // even powers up to A^(d-1): accumulate U' = Σ b_{2k+1} A^{2k}, V = Σ b_{2k} A^{2k}
        self.u.fill(0.0);
        self.v.fill(0.0);
        for i in 0..n {
            self.u[(i, i)] = b[1];
            self.v[(i, i)] = b[0];
        }
        self.a4.copy_from(&self.a2); // current even power P = A^(2k)
        let mut k = 1;
        while 2 * k < d + 1 {
            axpy_m(&mut self.u, b[2 * k + 1], &self.a4);
            axpy_m(&mut self.v, b[2 * k], &self.a4);
            if 2 * (k + 1) < d + 1 {
                gemm(&mut self.a6, 1.0, &self.a4, &self.a2, 0.0);
                std::mem::swap(&mut self.a4, &mut self.a6);
            }
            k += 1;
        }
        // U = A U'
        gemm(&mut self.t, 1.0, &self.a, &self.u, 0.0);
        std::mem::swap(&mut self.u, &mut self.t);
    }

    fn pade13(&mut self) {
        let p = Pade13 {
            a2: &mut self.a2,
            a4: &mut self.a4,
            a6: &mut self.a6,
            t1: &mut self.t,
            w: &mut self.w,
            t2: &mut self.t2,
            v: &mut self.v,
        };
        pade13_parts(&self.a, p);
        // U = A W
        gemm(&mut self.u, 1.0, &self.a, &self.w, 0.0);
    }
}

/// Work space of [`pade13_parts`].
pub(crate) struct Pade13<'a> {
    pub a2: &'a mut DMatrix<f64>,
    pub a4: &'a mut DMatrix<f64>,
    pub a6: &'a mut DMatrix<f64>,
    pub t1: &'a mut DMatrix<f64>,
    pub w: &'a mut DMatrix<f64>,
    pub t2: &'a mut DMatrix<f64>,
    pub v: &'a mut DMatrix<f64>,
}

/// The pieces of the degree-13 Padé approximant r = (V − U)⁻¹ (V + U) of
/// exp(A) (Higham 2005), U = A W:
/// A², A⁴, A⁶; T1 = b13 A6 + b11 A4 + b9 A2, W = A6 T1 + b7 A6 + b5 A4 +
/// b3 A2 + b1 I; T2 = b12 A6 + b10 A4 + b8 A2, V = A6 T2 + b6 A6 + b4 A4 +
/// b2 A2 + b0 I. Shared by [`Expm`] and the Van Loan blocks, which keep T1,
/// W and T2 for the off-diagonal products.
pub(crate) fn pade13_parts(a: &DMatrix<f64>, p: Pade13<'_>) {
    let b = &B13;
    gemm(p.a2, 1.0, a, a, 0.0);
    gemm(p.a4, 1.0, p.a2, p.a2, 0.0);
    gemm(p.a6, 1.0, p.a4, p.a2, 0.0);
    let powers = [&*p.a6, &*p.a4, &*p.a2];
    pade13_sum(p.t1, p.w, powers, [b[13], b[11], b[9], b[7], b[5], b[3], b[1]]);
    pade13_sum(p.t2, p.v, powers, [b[12], b[10], b[8], b[6], b[4], b[2], b[0]]);
}

/// t = c₀ A6 + c₁ A4 + c₂ A2, out = A6 t + c₃ A6 + c₄ A4 + c₅ A2 + c₆ I
/// (`powers` = [A6, A4, A2]).
fn pade13_sum(t: &mut DMatrix<f64>, out: &mut DMatrix<f64>, powers: [&DMatrix<f64>; 3], c: [f64; 7]) {
    let [a6, a4, a2] = powers;
    t.copy_from(a6);
    *t *= c[0];
    axpy_m(t, c[1], a4);
    axpy_m(t, c[2], a2);
    gemm(out, 1.0, a6, t, 0.0);
    axpy_m(out, c[3], a6);
    axpy_m(out, c[4], a4);
    axpy_m(out, c[5], a2);
    for i in 0..out.nrows() {
        out[(i, i)] += c[6];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_and_against_nalgebra() {
        // exp([[0, w], [-w, 0]] t) is a rotation by w t
        for wt in [1e-4, 0.3, 2.0, 40.0, 1e3] {
            let m = DMatrix::from_row_slice(2, 2, &[0.0, wt, -wt, 0.0]);
            let mut e = Expm::new(2);
            let mut out = DMatrix::zeros(2, 2);
            assert!(e.exp(&m, &mut out));
            let (s, c) = wt.sin_cos();
            let err =
                (out[(0, 0)] - c).abs() + (out[(0, 1)] - s).abs() + (out[(1, 0)] + s).abs() + (out[(1, 1)] - c).abs();
            assert!(err < 1e-13 * wt.max(1.0), "wt={wt}: err {err}");
        }
        // random non-normal matrices of several norms against nalgebra's exp
        let mut seed = 12345u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed % 2000) as f64 / 1000.0 - 1.0
        };
        for scale in [1e-3, 0.1, 0.8, 1.9, 5.0, 30.0] {
            let n = 7;
            let m = DMatrix::from_fn(n, n, |_, _| rnd() * scale);
            let mut e = Expm::new(n);
            let mut out = DMatrix::zeros(n, n);
            assert!(e.exp(&m, &mut out));
            let r = m.clone().exp();
            let err = (&out - &r).amax() / r.amax();
            assert!(err < 1e-12, "scale {scale}: rel err {err}");
        }
    }
}

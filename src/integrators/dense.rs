//! Dense-matrix kernels of the exponential integrators (expm, van_loan,
//! magnus, cexp) and of the outputs' torque: products that do not allocate (gemm, gemv, and the
//! product over a matrix's packed nonzero columns, each compiled also for
//! AVX2 and chosen at run time) and the diagonal balancing that precedes an
//! exponential.

use nalgebra::{DMatrix, DVector};

/// c = α a b + β c for column-major dense matrices, without allocation
/// (nalgebra's `gemm` on dynamic matrices goes through `matrixmultiply`,
/// which allocates packing buffers on every call). Column-oriented
/// (c[:, j] += a[:, p] b[p, j], terms with b[p, j] = 0 skipped) so the inner
/// loop is contiguous and vectorises; four columns of c at a time, so each
/// column of a is loaded once per four. Every entry is summed over p in
/// order, so the result is the same bits whatever the vector width.
/// `c` must not alias `a` or `b`.
pub(crate) fn gemm(c: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64) {
    let (m, k) = a.shape();
    let n = b.ncols();
    assert!(b.nrows() == k && c.nrows() == m && c.ncols() == n, "gemm: shapes");
    gemm_slices(c.as_mut_slice(), m, alpha, a.as_slice(), k, b.as_slice(), n, beta);
}

/// The loops of [`gemm`], compiled also for AVX2 and chosen at run time
/// (`multiversion`): AVX2 doubles the vector width on the machines that
/// have it. Only AVX2 is enabled, not FMA, so the multiplications and
/// additions round as in the baseline build: the same bits on every machine.
#[allow(clippy::too_many_arguments)]
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn gemm_slices(c: &mut [f64], m: usize, alpha: f64, a: &[f64], k: usize, b: &[f64], n: usize, beta: f64) {
    let scale = |cj: &mut [f64]| {
        if beta == 0.0 {
            cj.fill(0.0);
        } else if beta != 1.0 {
            cj.iter_mut().for_each(|x| *x *= beta);
        }
    };
    let mut j = 0;
    while j + 4 <= n {
        let (c0, rest) = c[j * m..(j + 4) * m].split_at_mut(m);
        let (c1, rest) = rest.split_at_mut(m);
        let (c2, c3) = rest.split_at_mut(m);
        for cj in [&mut *c0, &mut *c1, &mut *c2, &mut *c3] {
            scale(cj);
        }
        for p in 0..k {
            let s = [0, 1, 2, 3].map(|q| alpha * b[p + (j + q) * k]);
            let ap = &a[p * m..(p + 1) * m];
            if s.iter().all(|&x| x != 0.0) {
                for ((((x0, x1), x2), x3), &y) in
                    c0.iter_mut().zip(c1.iter_mut()).zip(c2.iter_mut()).zip(c3.iter_mut()).zip(ap)
                {
                    *x0 += s[0] * y;
                    *x1 += s[1] * y;
                    *x2 += s[2] * y;
                    *x3 += s[3] * y;
                }
            } else {
                for (cj, &sq) in [&mut *c0, &mut *c1, &mut *c2, &mut *c3].into_iter().zip(&s) {
                    if sq != 0.0 {
                        for (x, &y) in cj.iter_mut().zip(ap) {
                            *x += sq * y;
                        }
                    }
                }
            }
        }
        j += 4;
    }
    for j in j..n {
        let cj = &mut c[j * m..(j + 1) * m];
        scale(cj);
        for p in 0..k {
            let s = alpha * b[p + j * k];
            if s != 0.0 {
                for (x, &y) in cj.iter_mut().zip(&a[p * m..(p + 1) * m]) {
                    *x += s * y;
                }
            }
        }
    }
}

/// y = a x for a column-major dense matrix, without allocation: the sum
/// over the columns in order, y = a[:, 0] x₀ + a[:, 1] x₁ + …, the same bits
/// as nalgebra's `y.gemv(1.0, a, x, 0.0)`, with AVX2 where the machine
/// has it (as [`gemm_slices`]).
pub(crate) fn gemv(y: &mut DVector<f64>, a: &DMatrix<f64>, x: &DVector<f64>) {
    let (m, k) = a.shape();
    assert!(x.len() == k && y.len() == m, "gemv: shapes");
    gemv_slices(y.as_mut_slice(), a.as_slice(), x.as_slice());
}

/// [`gemv`] on slices: y = a x (y of a's rows, x of its columns).
pub(crate) fn gemv_slice(y: &mut [f64], a: &DMatrix<f64>, x: &[f64]) {
    let (m, k) = a.shape();
    assert!(x.len() == k && y.len() == m, "gemv: shapes");
    gemv_slices(y, a.as_slice(), x);
}

/// Two products with one matrix, y1 = a x1 and y2 = a x2, in one pass over
/// it: each entry the same bits as [`gemv_slice`]'s.
pub(crate) fn gemv2_slice(y1: &mut [f64], y2: &mut [f64], a: &DMatrix<f64>, x1: &[f64], x2: &[f64]) {
    let (m, k) = a.shape();
    assert!(x1.len() == k && x2.len() == k && y1.len() == m && y2.len() == m, "gemv2: shapes");
    gemv2_slices(y1, y2, a.as_slice(), x1, x2);
}

/// The loops of [`gemv2_slice`]: rows in blocks of 8 and 4 held in
/// registers for both products, then the last rows.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn gemv2_slices(y1: &mut [f64], y2: &mut [f64], a: &[f64], x1: &[f64], x2: &[f64]) {
    let m = y1.len();
    let mut i0 = 0;
    while i0 + 8 <= m {
        gemv2_rows::<8>(&mut y1[i0..i0 + 8], &mut y2[i0..i0 + 8], a, m, i0, x1, x2);
        i0 += 8;
    }
    for b in [4, 2, 1] {
        if i0 + b <= m {
            let (u, v) = (&mut y1[i0..i0 + b], &mut y2[i0..i0 + b]);
            match b {
                4 => gemv2_rows::<4>(u, v, a, m, i0, x1, x2),
                2 => gemv2_rows::<2>(u, v, a, m, i0, x1, x2),
                _ => gemv2_rows::<1>(u, v, a, m, i0, x1, x2),
            }
            i0 += b;
        }
    }
}

/// Rows i0 .. i0 + B of a x1 and a x2 (a column-major with leading
/// dimension ld), the sums over the columns in order, as [`gemv_rows`].
#[inline(always)]
fn gemv2_rows<const B: usize>(y1: &mut [f64], y2: &mut [f64], a: &[f64], ld: usize, i0: usize, x1: &[f64], x2: &[f64]) {
    let (mut s1, mut s2) = ([0.0f64; B], [0.0f64; B]);
    for (j, (&u, &v)) in x1.iter().zip(x2).enumerate() {
        let col: &[f64; B] = a[j * ld + i0..j * ld + i0 + B].try_into().expect("B rows");
        if j == 0 {
            for r in 0..B {
                s1[r] = col[r] * u;
                s2[r] = col[r] * v;
            }
        } else {
            for r in 0..B {
                s1[r] += col[r] * u;
                s2[r] += col[r] * v;
            }
        }
    }
    y1.copy_from_slice(&s1);
    y2.copy_from_slice(&s2);
}

/// Rows in blocks of 16, 8 and 4 held in registers over all the columns
/// (independent sums, so the additions do not wait on each other), then
/// the last rows; every entry summed over the columns in order.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn gemv_slices(y: &mut [f64], a: &[f64], x: &[f64]) {
    let m = y.len();
    let mut i0 = 0;
    while i0 + 16 <= m {
        gemv_rows::<16>(&mut y[i0..i0 + 16], a, m, i0, x.iter().copied().enumerate());
        i0 += 16;
    }
    for b in [8, 4, 2, 1] {
        if i0 + b <= m {
            let yb = &mut y[i0..i0 + b];
            let cols = x.iter().copied().enumerate();
            match b {
                8 => gemv_rows::<8>(yb, a, m, i0, cols),
                4 => gemv_rows::<4>(yb, a, m, i0, cols),
                2 => gemv_rows::<2>(yb, a, m, i0, cols),
                _ => gemv_rows::<1>(yb, a, m, i0, cols),
            }
            i0 += b;
        }
    }
}

/// y = rows i0 .. i0 + B of Σ_(j, x_j) a[:, j] x_j over `cols` (a
/// column-major with leading dimension ld; zero when there is no column),
/// the sums in the order of `cols`.
#[inline(always)]
fn gemv_rows<const B: usize>(
    y: &mut [f64],
    a: &[f64],
    ld: usize,
    i0: usize,
    mut cols: impl Iterator<Item = (usize, f64)>,
) {
    let mut acc = [0.0f64; B];
    if let Some((j, xj)) = cols.next() {
        let col = &a[j * ld + i0..j * ld + i0 + B];
        for r in 0..B {
            acc[r] = col[r] * xj;
        }
        for (j, xj) in cols {
            let col = &a[j * ld + i0..j * ld + i0 + B];
            for r in 0..B {
                acc[r] += col[r] * xj;
            }
        }
    }
    y.copy_from_slice(&acc);
}

/// The nonzero columns of a matrix packed side by side, rows padded to a
/// multiple of 4, for products that skip the zero columns: y = Σ_c a[:, c]
/// x_c over the nonzero columns, in their order (equal to [`gemv`] up to
/// the sign of zero entries). [`Packed::pack`] allocates nothing once the
/// capacity holds the matrix.
#[derive(Clone, Debug, Default)]
pub(crate) struct Packed {
    rows: usize,
    ld: usize,
    cols: Vec<u32>,
    data: Vec<f64>,
}

impl Packed {
    /// Room for `rows` × `cols` matrices.
    pub(crate) fn with_capacity(rows: usize, cols: usize) -> Packed {
        let ld = rows.div_ceil(4) * 4;
        Packed { rows, ld, cols: Vec::with_capacity(cols), data: Vec::with_capacity(ld * cols) }
    }

    pub(crate) fn pack(&mut self, a: &DMatrix<f64>) {
        let (m, k) = a.shape();
        self.rows = m;
        self.ld = m.div_ceil(4) * 4;
        self.cols.clear();
        self.data.clear();
        for j in 0..k {
            let c = a.column(j);
            if c.iter().any(|&v| v != 0.0) {
                self.cols.push(j as u32);
                self.data.extend(c.iter());
                self.data.extend(std::iter::repeat_n(0.0, self.ld - m));
            }
        }
    }

    /// Number of nonzero columns.
    #[cfg(test)]
    pub(crate) fn columns(&self) -> usize {
        self.cols.len()
    }

    /// y = a x over the packed columns (x of the unpacked width).
    pub(crate) fn gemv(&self, y: &mut DVector<f64>, x: &DVector<f64>) {
        assert!(
            y.len() == self.rows && self.cols.last().is_none_or(|&j| (j as usize) < x.len()),
            "Packed::gemv: shapes"
        );
        packed_gemv(y.as_mut_slice(), self, x.as_slice());
    }
}

/// [`Packed::gemv`]: all the (padded) rows in registers at once up to 32
/// rows, in blocks of 16 and 4 beyond.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn packed_gemv(y: &mut [f64], p: &Packed, x: &[f64]) {
    let (ld, m) = (p.ld, p.rows);
    let cols = || p.cols.iter().enumerate().map(|(c, &j)| (c, x[j as usize]));
    let mut full = [0.0f64; 32];
    if ld <= 32 {
        let yb = &mut full[..ld];
        match ld {
            4 => gemv_rows::<4>(yb, &p.data, ld, 0, cols()),
            8 => gemv_rows::<8>(yb, &p.data, ld, 0, cols()),
            12 => gemv_rows::<12>(yb, &p.data, ld, 0, cols()),
            16 => gemv_rows::<16>(yb, &p.data, ld, 0, cols()),
            20 => gemv_rows::<20>(yb, &p.data, ld, 0, cols()),
            24 => gemv_rows::<24>(yb, &p.data, ld, 0, cols()),
            28 => gemv_rows::<28>(yb, &p.data, ld, 0, cols()),
            32 => gemv_rows::<32>(yb, &p.data, ld, 0, cols()),
            _ => {}
        }
        y.copy_from_slice(&full[..m]);
        return;
    }
    let mut i0 = 0;
    while i0 < ld {
        let b = if i0 + 16 <= ld { 16 } else { 4 };
        if b == 16 {
            gemv_rows::<16>(&mut full[..16], &p.data, ld, i0, cols());
        } else {
            gemv_rows::<4>(&mut full[..4], &p.data, ld, i0, cols());
        }
        let take = b.min(m.saturating_sub(i0));
        y[i0..i0 + take].copy_from_slice(&full[..take]);
        i0 += b;
    }
}

/// Diagonal balancing by exact powers of two (Parlett & Reinsch 1969, the
/// scaling part of LAPACK's `gebal`): on return `m` holds D⁻¹ m D with
/// D = diag(d), chosen so that the off-diagonal 1-norms of each row and
/// column are comparable. exp(m) = D exp(D⁻¹ m D) D⁻¹. For the plate the
/// unbalanced Ω has a block I·h next to K·h (K ~ ω_max²), so its norm is
/// ~h ω_max² instead of ~h ω_max: balancing makes the exponential cheaper
/// (fewer squarings) and keeps its round-off, which otherwise grows with
/// the norm and would limit the step, relative to the solution.
/// O(n²) per sweep, a few sweeps; powers of two scale without round-off.
pub(crate) fn balance(m: &mut DMatrix<f64>, d: &mut [f64]) {
    let n = m.nrows();
    d.iter_mut().for_each(|x| *x = 1.0);
    for _sweep in 0..20 {
        let mut converged = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += m[(j, i)].abs();
                    r += m[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let (mut cc, mut rr) = (c, r);
            while cc < rr / 2.0 && f < 1e150 {
                cc *= 2.0;
                rr /= 2.0;
                f *= 2.0;
            }
            while cc >= rr * 2.0 && f > 1e-150 {
                cc /= 2.0;
                rr *= 2.0;
                f /= 2.0;
            }
            if cc + rr < 0.95 * s {
                converged = false;
                d[i] *= f;
                for j in 0..n {
                    m[(i, j)] /= f;
                    m[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrators::expm::Expm;

    /// c[:, j] = β c[:, j] + Σ_p (α b[p, j]) a[:, p], p in order, zero terms
    /// skipped: the order of operations `gemm` keeps.
    fn gemm_by_columns(c: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64) {
        for j in 0..b.ncols() {
            for i in 0..a.nrows() {
                c[(i, j)] = if beta == 0.0 {
                    0.0
                } else if beta != 1.0 {
                    c[(i, j)] * beta
                } else {
                    c[(i, j)]
                };
            }
            for p in 0..a.ncols() {
                let s = alpha * b[(p, j)];
                if s != 0.0 {
                    for i in 0..a.nrows() {
                        c[(i, j)] += s * a[(i, p)];
                    }
                }
            }
        }
    }

    fn bits(m: &[f64]) -> Vec<u64> {
        m.iter().map(|x| x.to_bits()).collect()
    }

    /// Against nalgebra's products, and bit for bit against the plain column
    /// loops (gemm) and nalgebra's gemv, whichever code path (AVX2 or not)
    /// the machine takes: shapes around the four-column and two-column
    /// blocking, zeros in b (skipped terms), α, β ∉ {0, 1}.

    #[test]
    fn products_match_nalgebra_bit_for_bit() {
        let mut rnd = crate::integrators::test_systems::uniform(99, -1.3);
        for (m, k, n) in
            [(1, 1, 1), (5, 3, 4), (7, 9, 5), (19, 19, 19), (19, 114, 3), (57, 57, 57), (3, 8, 11), (4, 0, 2)]
        {
            let a = DMatrix::from_fn(m, k, |_, _| rnd());
            let mut b = DMatrix::from_fn(k, n, |_, _| rnd());
            for (i, x) in b.iter_mut().enumerate() {
                if i % 5 == 2 {
                    *x = 0.0;
                }
            }
            let c0 = DMatrix::from_fn(m, n, |_, _| rnd());
            for (alpha, beta) in [(1.0, 0.0), (2.0, 0.5), (-0.7, 1.0)] {
                let mut c = c0.clone();
                gemm(&mut c, alpha, &a, &b, beta);
                let mut want = c0.clone();
                gemm_by_columns(&mut want, alpha, &a, &b, beta);
                assert_eq!(bits(c.as_slice()), bits(want.as_slice()), "gemm {m}x{k}x{n}, alpha {alpha}, beta {beta}");
                let na = &a * &b * alpha + &c0 * beta;
                assert!((&c - &na).amax() <= 1e-13 * (1.0 + na.amax()), "gemm against nalgebra {m}x{k}x{n}");
            }
            let x = DVector::from_fn(k, |_, _| rnd());
            let mut y = DVector::from_fn(m, |_, _| f64::NAN);
            gemv(&mut y, &a, &x);
            let mut want = DVector::zeros(m);
            want.gemv(1.0, &a, &x, 0.0);
            assert_eq!(bits(y.as_slice()), bits(want.as_slice()), "gemv {m}x{k}");
            // zero columns skipped: equal values (the sign of a zero may differ)
            let mut az = a.clone();
            for j in (0..k).filter(|j| j % 3 == 1) {
                az.column_mut(j).fill(0.0);
            }
            let mut packed = Packed::with_capacity(m, k);
            packed.pack(&az);
            assert_eq!(packed.columns(), (0..k).filter(|j| j % 3 != 1).count());
            packed.gemv(&mut y, &x);
            want.gemv(1.0, &az, &x, 0.0);
            assert!(y.iter().zip(want.iter()).all(|(u, v)| u == v), "packed {m}x{k}: {y} vs {want}");
        }
    }

    #[test]
    fn balancing_is_a_similarity_and_shrinks_the_norm() {
        // the plate's structure: [[0, I], [-K, 0]] with K ~ 1e8
        let n = 5;
        let mut m = DMatrix::zeros(n, n);
        m[(0, 2)] = 1e-4;
        m[(1, 3)] = 1e-4;
        m[(2, 0)] = -1e4;
        m[(3, 1)] = -4e4;
        m[(2, 1)] = 3e3;
        m[(3, 4)] = 7.0;
        let norm =
            |a: &DMatrix<f64>| (0..n).map(|j| a.column(j).iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max);
        let mut b = m.clone();
        let mut d = vec![0.0; n];
        balance(&mut b, &mut d);
        assert!(norm(&b) < 0.05 * norm(&m), "{} vs {}", norm(&b), norm(&m));
        assert!(d.iter().all(|x| x.log2().fract() == 0.0), "powers of two: {d:?}");
        // D b D⁻¹ = m exactly (powers of two)
        let mut back = b.clone();
        for i in 0..n {
            for j in 0..n {
                back[(i, j)] *= d[i] / d[j];
            }
        }
        assert_eq!(back, m);
        // exponentials agree
        let mut e = Expm::new(n);
        let (mut x1, mut x2) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        assert!(e.exp(&m, &mut x1) && e.exp(&b, &mut x2));
        for i in 0..n {
            for j in 0..n {
                x2[(i, j)] *= d[i] / d[j];
            }
        }
        let r = m.clone().exp();
        let (e1, e2) = ((&x1 - &r).amax() / r.amax(), (&x2 - &r).amax() / r.amax());
        assert!(e2 < 1e-11 && e2 <= e1, "balanced {e2:e}, unbalanced {e1:e} (vs nalgebra)");
    }

    /// The paired product against two single ones, bit for bit, over the
    /// shapes of its row blocks (8, 4, 2, 1 and their sums) and no column.
    #[test]
    fn gemv2_is_two_gemvs_bit_for_bit() {
        let mut rnd = crate::integrators::test_systems::uniform(7, -0.5);
        for m in [1, 2, 3, 4, 7, 8, 13, 15, 50] {
            for k in [0, 1, 6, 50] {
                let a = DMatrix::from_fn(m, k, |_, _| rnd());
                let (x1, x2): (Vec<f64>, Vec<f64>) = (0..k).map(|_| (rnd(), 1e3 * rnd())).unzip();
                let (mut y1, mut y2, mut z1, mut z2) = (vec![1.0; m], vec![1.0; m], vec![2.0; m], vec![2.0; m]);
                gemv2_slice(&mut y1, &mut y2, &a, &x1, &x2);
                gemv_slice(&mut z1, &a, &x1);
                gemv_slice(&mut z2, &a, &x2);
                assert_eq!((bits(&y1), bits(&y2)), (bits(&z1), bits(&z2)), "m = {m}, k = {k}");
            }
        }
    }
}

//! A fixed matrix of the model applied in the step loop: dense, or its
//! nonzeros in compressed rows where that costs fewer operations.
//!
//! The plate's operators are sparse by symmetry: orthogonal mode shapes
//! make the mass, stiffness and centrifugal blocks (near) diagonal, and
//! the parity of the modes about the plate's axes zeroes most couplings of
//! the membrane. Such zeros come out of the assembly as round-off, not as
//! exact zeros; [`MatVec::new`] keeps the entries of
//! [`crate::sparsity::pattern`].

use crate::sparsity::{components, pattern};
use nalgebra::{DMatrix, DMatrixView, DVectorView, DVectorViewMut};
use std::ops::Deref;

/// Compressed rows are used when at most this fraction of the entries is
/// nonzero: an indexed multiply-add costs about twice a dense one.
pub(crate) const SPARSE_FILL: f64 = 0.4;

/// A matrix and the form its products take. Dereferences to the dense
/// matrix for every use outside the step loop.
#[derive(Clone, Debug)]
pub(crate) struct MatVec {
    dense: DMatrix<f64>,
    form: Form,
}

#[derive(Clone, Debug)]
enum Form {
    Dense,
    /// Square with nonzeros on the diagonal only.
    Diagonal(Vec<f64>),
    /// Square and block diagonal with these contiguous blocks (start,
    /// length): dense products of the blocks.
    Blocks(Vec<(usize, usize)>),
    /// Compressed rows.
    Csr(Csr),
}

/// Compressed sparse rows, the empty rows left out: the entries of row
/// `row[k]` are `col[start[k]..start[k+1]]` with values `val[..]` at the
/// same positions.
#[derive(Clone, Debug)]
struct Csr {
    row: Vec<u32>,
    start: Vec<usize>,
    col: Vec<u32>,
    val: Vec<f64>,
}

/// The finest partition of 0..n into contiguous blocks such that no entry
/// kept by `keep` couples two blocks.
fn contiguous_blocks(n: usize, keep: impl Fn(usize, usize) -> bool) -> Vec<(usize, usize)> {
    let mut reach: Vec<usize> = (0..n).collect();
    for i in 0..n {
        for j in (0..n).filter(|&j| keep(i, j)) {
            let (lo, hi) = (i.min(j), i.max(j));
            reach[lo] = reach[lo].max(hi);
        }
    }
    let (mut out, mut start, mut end) = (Vec::new(), 0, 0);
    for (k, &r) in reach.iter().enumerate() {
        end = end.max(r);
        if end == k {
            out.push((start, k + 1 - start));
            start = k + 1;
        }
    }
    out
}

/// A permutation `p` of 0..n (new index k holds old index p[k]) that makes
/// the square matrix `a` block diagonal with the fewest couplings between
/// blocks ([`components`] of its pattern, one after the other).
/// [`MatVec::new`] then finds the blocks of `a` permuted so.
pub(crate) fn block_order(a: &DMatrix<f64>) -> Vec<usize> {
    components(&[a]).concat()
}

impl MatVec {
    pub(crate) fn new(dense: DMatrix<f64>) -> MatVec {
        let (nr, nc) = dense.shape();
        let pat = pattern(&dense);
        let keep = |i: usize, j: usize| pat[(i, j)];
        let nnz = (0..nr).map(|i| (0..nc).filter(|&j| keep(i, j)).count()).sum::<usize>();
        if nr * nc == 0 || (nnz as f64) > SPARSE_FILL * (nr * nc) as f64 || nc > u32::MAX as usize {
            return MatVec { dense, form: Form::Dense };
        }
        let form = if nr == nc && (0..nr).all(|i| (0..nc).all(|j| i == j || !keep(i, j))) {
            Form::Diagonal((0..nr).map(|i| if keep(i, i) { dense[(i, i)] } else { 0.0 }).collect())
        } else {
            let blocks = if nr == nc { contiguous_blocks(nr, keep) } else { Vec::new() };
            // dense blocks of 4 or more beat compressed rows up to twice the nonzeros
            if blocks.len() > 1
                && blocks.iter().map(|&(_, l)| l * l).sum::<usize>() <= 2 * nnz
                && nr >= 4 * blocks.len()
            {
                Form::Blocks(blocks)
            } else {
                let (mut row, mut start) = (Vec::new(), vec![0]);
                let (mut col, mut val) = (Vec::with_capacity(nnz), Vec::with_capacity(nnz));
                for i in 0..nr {
                    for j in (0..nc).filter(|&j| keep(i, j)) {
                        col.push(j as u32);
                        val.push(dense[(i, j)]);
                    }
                    if col.len() > *start.last().unwrap() {
                        row.push(i as u32);
                        start.push(col.len());
                    }
                }
                Form::Csr(Csr { row, start, col, val })
            }
        };
        MatVec { dense, form }
    }

    /// Whether products skip the zeros.
    #[cfg(test)]
    pub(crate) fn is_sparse(&self) -> bool {
        !matches!(self.form, Form::Dense)
    }

    /// The diagonal blocks (start, length) products use, if block diagonal.
    #[cfg(test)]
    pub(crate) fn blocks(&self) -> Option<&[(usize, usize)]> {
        match &self.form {
            Form::Blocks(b) => Some(b),
            _ => None,
        }
    }

    /// Entries a product touches.
    #[cfg(test)]
    pub(crate) fn stored(&self) -> usize {
        match &self.form {
            Form::Dense => self.dense.len(),
            Form::Diagonal(d) => d.len(),
            Form::Blocks(b) => b.iter().map(|&(_, l)| l * l).sum(),
            Form::Csr(c) => c.val.len(),
        }
    }

    /// y ← α A x + β y (y is not read when β = 0). No heap allocation.
    pub(crate) fn gemv(&self, y: &mut [f64], alpha: f64, x: &[f64], beta: f64) {
        debug_assert_eq!((y.len(), x.len()), self.dense.shape());
        self.product(false, y, alpha, x, beta);
    }

    /// y ← α Aᵀ x + β y (y is not read when β = 0). No heap allocation.
    pub(crate) fn gemv_tr(&self, y: &mut [f64], alpha: f64, x: &[f64], beta: f64) {
        debug_assert_eq!((x.len(), y.len()), self.dense.shape());
        self.product(true, y, alpha, x, beta);
    }

    /// y ← α op(A) x + β y with op(A) = Aᵀ if `tr`, else A.
    fn product(&self, tr: bool, y: &mut [f64], alpha: f64, x: &[f64], beta: f64) {
        let dense = |a: DMatrixView<f64>, y: &mut [f64], x: &[f64]| {
            let (xv, mut yv) = (DVectorView::from_slice(x, x.len()), DVectorViewMut::from_slice(y, y.len()));
            if tr {
                yv.gemv_tr(alpha, &a, &xv, beta)
            } else {
                yv.gemv(alpha, &a, &xv, beta)
            }
        };
        match &self.form {
            Form::Dense => dense(self.dense.as_view(), y, x),
            Form::Diagonal(d) => diagonal(d, y, alpha, x, beta),
            Form::Blocks(b) => {
                for &(s, l) in b {
                    dense(self.dense.view((s, s), (l, l)), &mut y[s..s + l], &x[s..s + l]);
                }
            }
            Form::Csr(c) => {
                scale(y, beta);
                for (k, &i) in c.row.iter().enumerate() {
                    let (col, val) = (&c.col[c.start[k]..c.start[k + 1]], &c.val[c.start[k]..c.start[k + 1]]);
                    if tr {
                        let s = alpha * x[i as usize];
                        for (&j, &v) in col.iter().zip(val) {
                            y[j as usize] += v * s;
                        }
                    } else {
                        y[i as usize] += alpha * row_dot(col, val, x);
                    }
                }
            }
        }
    }

    /// The same matrix with dense products (tests compare the forms).
    #[cfg(test)]
    pub(crate) fn dense_form(&self) -> MatVec {
        MatVec { dense: self.dense.clone(), form: Form::Dense }
    }

    /// Heap bytes of the dense matrix and of the product form.
    pub(crate) fn heap_bytes(&self) -> usize {
        let form = match &self.form {
            Form::Dense => 0,
            Form::Diagonal(d) => d.len() * 8,
            Form::Blocks(b) => b.len() * 2 * std::mem::size_of::<usize>(),
            Form::Csr(c) => {
                c.row.len() * 4 + c.start.len() * std::mem::size_of::<usize>() + c.col.len() * 4 + c.val.len() * 8
            }
        };
        self.dense.len() * 8 + form
    }
}

/// y ← β y (y not read when β = 0).
#[inline]
fn scale(y: &mut [f64], beta: f64) {
    if beta == 0.0 {
        y.fill(0.0);
    } else if beta != 1.0 {
        y.iter_mut().for_each(|v| *v *= beta);
    }
}

/// Σ_k val_k x[col_k] in four interleaved partial sums (one sum's chain of
/// dependent additions, not the memory, would bound a long row).
#[inline]
fn row_dot(col: &[u32], val: &[f64], x: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (cc, vc) = (col.chunks_exact(4), val.chunks_exact(4));
    let (cr, vr) = (cc.remainder(), vc.remainder());
    for (c4, v4) in cc.zip(vc) {
        for k in 0..4 {
            acc[k] += v4[k] * x[c4[k] as usize];
        }
    }
    for (&j, &v) in cr.iter().zip(vr) {
        acc[0] += v * x[j as usize];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// y ← α diag(d) x + β y (y not read when β = 0).
fn diagonal(d: &[f64], y: &mut [f64], alpha: f64, x: &[f64], beta: f64) {
    if beta == 0.0 {
        for ((yi, &di), &xi) in y.iter_mut().zip(d).zip(x) {
            *yi = alpha * di * xi;
        }
    } else {
        for ((yi, &di), &xi) in y.iter_mut().zip(d).zip(x) {
            *yi = alpha * di * xi + beta * *yi;
        }
    }
}

impl Deref for MatVec {
    type Target = DMatrix<f64>;
    fn deref(&self) -> &DMatrix<f64> {
        &self.dense
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A matrix with a known pattern, rows and columns scaled over six
    /// decades each, and round-off-sized entries where the pattern has zeros.
    fn patterned(nr: usize, nc: usize) -> (DMatrix<f64>, DMatrix<bool>) {
        let rs = |i: usize| 10f64.powi(i as i32 % 7 - 3);
        let cs = |j: usize| 10f64.powi((3 * j) as i32 % 7 - 3);
        let nonzero = DMatrix::from_fn(nr, nc, |i, j| (i + 2 * j) % 5 == 0 || i == j);
        let a = DMatrix::from_fn(nr, nc, |i, j| {
            let v = if nonzero[(i, j)] {
                1.0 + 0.1 * ((i * 7 + j * 3) % 10) as f64
            } else {
                3e-16 * (-1f64).powi((i + j) as i32)
            };
            v * rs(i) * cs(j)
        });
        (a, nonzero)
    }

    #[test]
    fn compressed_rows_keep_the_pattern_and_equal_the_dense_products() {
        for (nr, nc) in [(9, 9), (45, 45), (30, 12), (12, 30)] {
            let (a, nonzero) = patterned(nr, nc);
            let m = MatVec::new(a.clone());
            assert!(m.is_sparse(), "{nr}×{nc}: fill {} should use compressed rows", m.stored());
            assert_eq!(
                m.stored(),
                nonzero.iter().filter(|&&b| b).count(),
                "{nr}×{nc}: round-off entries kept or nonzeros dropped"
            );
            assert_products_match(&m, &a.zip_map(&nonzero, |v, k| if k { v } else { 0.0 }), &format!("{nr}×{nc}"));
        }
    }

    /// Products of `m` against nalgebra's dense ones of `a` (the matrix with
    /// its round-off entries set to zero), within 1e-14 of each row's
    /// (column's) sum of |terms|.
    fn assert_products_match(m: &MatVec, a: &DMatrix<f64>, what: &str) {
        let (nr, nc) = a.shape();
        // no zero component: a dropped entry is compared with its row's terms
        let x: Vec<f64> = (0..nc).map(|j| 1.0 + 0.5 * (j as f64 * 0.37).sin()).collect();
        let xt: Vec<f64> = (0..nr).map(|i| 1.0 + 0.5 * (i as f64 * 0.91).cos()).collect();
        for beta in [0.0, 1.0, -0.5] {
            let y0: Vec<f64> = (0..nr).map(|i| i as f64).collect();
            let (mut ys, mut yd) = (y0.clone(), DVectorView::from_slice(&y0, nr).into_owned());
            m.gemv(&mut ys, 2.0, &x, beta);
            yd.gemv(2.0, a, &DVectorView::from_slice(&x, nc), beta);
            let scale = a.abs() * DVectorView::from_slice(&x, nc).abs() * 2.0
                + DVectorView::from_slice(&y0, nr).abs() * beta.abs();
            for i in 0..nr {
                assert!((ys[i] - yd[i]).abs() <= 1e-14 * scale[i], "{what} β {beta} row {i}: {} vs {}", ys[i], yd[i]);
            }
            let y0t: Vec<f64> = (0..nc).map(|j| j as f64).collect();
            let (mut ts, mut td) = (y0t.clone(), DVectorView::from_slice(&y0t, nc).into_owned());
            m.gemv_tr(&mut ts, -1.5, &xt, beta);
            td.gemv_tr(-1.5, a, &DVectorView::from_slice(&xt, nr), beta);
            let scale = a.abs().transpose() * DVectorView::from_slice(&xt, nr).abs() * 1.5
                + DVectorView::from_slice(&y0t, nc).abs() * beta.abs();
            for j in 0..nc {
                assert!(
                    (ts[j] - td[j]).abs() <= 1e-14 * scale[j],
                    "{what} β {beta} column {j}: {} vs {}",
                    ts[j],
                    td[j]
                );
            }
        }
    }

    #[test]
    fn diagonal_and_block_diagonal_matrices_take_their_forms() {
        // diagonal over 10 decades with round-off off the diagonal
        let d = DMatrix::from_fn(12, 12, |i, j| {
            if i == j {
                10f64.powi(i as i32 - 5)
            } else {
                1e-17 * 10f64.powi((i + j) as i32 / 2 - 5)
            }
        });
        let m = MatVec::new(d.clone());
        assert_eq!((m.stored(), m.blocks()), (12, None), "a diagonal matrix is its diagonal");
        assert_products_match(&m, &DMatrix::from_diagonal(&d.diagonal()), "diagonal");
        // three dense blocks of 5, 7 and 6 in a permuted order, round-off elsewhere
        let class = |i: usize| [0, 1, 2, 0, 1, 2, 2, 0, 1, 1, 0, 2, 1, 0, 2, 1, 1, 2][i];
        let n = 18;
        let a = DMatrix::from_fn(n, n, |i, j| {
            if class(i) == class(j) {
                1.0 / (1.0 + (i as f64 - j as f64).abs()) + if i == j { 2.0 } else { 0.0 }
            } else {
                2e-17 * ((i * j) as f64).cos()
            }
        });
        let exact = DMatrix::from_fn(n, n, |i, j| if class(i) == class(j) { a[(i, j)] } else { 0.0 });
        let plain = MatVec::new(a.clone());
        assert!(plain.blocks().is_none() && plain.is_sparse(), "interleaved classes: compressed rows");
        assert_products_match(&plain, &exact, "interleaved");
        let order = block_order(&a);
        let classes: Vec<usize> = order.iter().map(|&k| class(k)).collect();
        assert_eq!(
            classes,
            [0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 2, 2],
            "components gathered in order of their first index"
        );
        assert!(
            order.windows(2).all(|w| class(w[0]) != class(w[1]) || w[0] < w[1]),
            "each component in increasing order"
        );
        let p = a.select_rows(&order).select_columns(&order);
        let m = MatVec::new(p.clone());
        assert_eq!(m.blocks(), Some(&[(0, 5), (5, 7), (12, 6)][..]));
        assert_eq!(m.stored(), 25 + 49 + 36);
        assert_products_match(&m, &exact.select_rows(&order).select_columns(&order), "blocks");
    }

    #[test]
    fn dense_matrices_stay_dense_and_products_are_the_dense_ones() {
        let a = DMatrix::from_fn(20, 20, |i, j| 1.0 / (1.0 + i as f64 + 2.0 * j as f64));
        let m = MatVec::new(a.clone());
        assert!(!m.is_sparse());
        assert_eq!(m.stored(), 400);
        let x: Vec<f64> = (0..20).map(|j| j as f64 - 7.0).collect();
        let mut y = vec![f64::NAN; 20];
        m.gemv(&mut y, 1.0, &x, 0.0);
        let yd = &a * DVectorView::from_slice(&x, 20);
        assert_eq!(y, yd.as_slice(), "the dense path is nalgebra's product bit for bit, and β = 0 ignores y");
        // a sparse matrix ignores y at β = 0 as well
        let s = MatVec::new(DMatrix::<f64>::identity(20, 20));
        let mut y = vec![f64::NAN; 20];
        s.gemv(&mut y, 1.0, &x, 0.0);
        assert_eq!(y, x);
        s.gemv_tr(&mut y, 1.0, &x, 0.0);
        assert_eq!(y, x);
        // an empty matrix is neither stored nor multiplied
        let e = MatVec::new(DMatrix::zeros(0, 0));
        assert!(!e.is_sparse());
        e.gemv(&mut [], 1.0, &[], 0.0);
    }
}

//! Which entries of an assembled matrix are round-off of a zero, and the
//! block-diagonal structure that leaves.
//!
//! Zeros that symmetry puts into the plate's operators (orthogonal mode
//! shapes, the parity of the modes about the plate's axes) come out of the
//! assembly as round-off, not as exact zeros. [`pattern`] treats an entry
//! as zero when |a_ij| ≤ [`ZERO`]·√(max_k |a_ik| · max_k |a_kj|), a test
//! that does not depend on the units or the normalisation of the
//! coordinates (it is invariant under A → D₁ A D₂ with positive diagonal
//! D₁, D₂), or when |a_ij| ≤ [`ROUND_OFF`]·max |A| (rows and columns that
//! are zero by symmetry, whose own largest entry is round-off).

use nalgebra::DMatrix;

/// Relative size below which an assembled entry is round-off of a zero.
pub(crate) const ZERO: f64 = 1e-13;

/// Relative size, to the largest entry of the matrix, below which an entry
/// is round-off whatever its row and column: a row or column that is zero
/// by symmetry holds round-off only, which the test relative to its own
/// largest entry cannot tell from values.
pub(crate) const ROUND_OFF: f64 = 1e-15;

/// The entries of `a` that are not round-off of a zero (module
/// documentation).
pub(crate) fn pattern(a: &DMatrix<f64>) -> DMatrix<bool> {
    let (nr, nc) = a.shape();
    let rmax: Vec<f64> = (0..nr).map(|i| a.row(i).amax()).collect();
    let cmax: Vec<f64> = (0..nc).map(|j| a.column(j).amax()).collect();
    let floor = ROUND_OFF * a.amax();
    DMatrix::from_fn(nr, nc, |i, j| {
        let v = a[(i, j)].abs();
        v > floor && v > ZERO * (rmax[i] * cmax[j]).sqrt()
    })
}

/// The connected components of the union of the patterns of the square
/// matrices `mats` (all n × n; i and j are linked when an entry (i, j) or
/// (j, i) of any of them is kept): each component's indices in increasing
/// order, the components ordered by their smallest index. In this order
/// every matrix is block diagonal with the components as blocks.
pub(crate) fn components(mats: &[&DMatrix<f64>]) -> Vec<Vec<usize>> {
    let n = mats.first().map_or(0, |a| a.nrows());
    let pats: Vec<DMatrix<bool>> = mats.iter().map(|a| pattern(a)).collect();
    let mut root: Vec<usize> = (0..n).collect();
    fn find(root: &mut [usize], mut i: usize) -> usize {
        while root[i] != i {
            root[i] = root[root[i]];
            i = root[i];
        }
        i
    }
    for i in 0..n {
        for j in (0..n).filter(|&j| pats.iter().any(|p| p[(i, j)] || p[(j, i)])) {
            let (ri, rj) = (find(&mut root, i), find(&mut root, j));
            // the smaller index is the root: a component is labelled by its first index
            root[ri.max(rj)] = ri.min(rj);
        }
    }
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut label: Vec<Option<usize>> = vec![None; n];
    for i in 0..n {
        let r = find(&mut root, i);
        match label[r] {
            Some(k) => out[k].push(i),
            None => {
                label[r] = Some(out.len());
                out.push(vec![i]);
            }
        }
    }
    out
}

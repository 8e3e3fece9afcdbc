//! The condensed membrane of the `nonlinear` level as precomputed
//! operators on the pair products of the transverse coordinates
//! (docs/model.md §4): built once where cheaper than the point evaluation.

use super::matvec::{block_order, MatVec};
use super::{Plate, Scratch};
use crate::cost::{self, stage, Progress};
use nalgebra::{DMatrix, DVector};

/// Whether the nonlinear level uses [`Quadratic`] for n3 transverse and nm
/// in-plane functions on nq quadrature points: when its cost per
/// evaluation, 2 n_m n_p (n_p = n3(n3+1)/2), is below that of the point
/// evaluation, ≈ 4 N_q n_m + 2 n_m², and its two matrices stay below 4e6
/// values.
pub(crate) fn quadratic_pays(n3: usize, nm: usize, nq: usize) -> bool {
    let np = n3 * (n3 + 1) / 2;
    !(nm == 0 || 2 * nm * np >= 4 * nq * nm + 2 * nm * nm || 2 * nm * np > 4_000_000)
}

/// The condensed membrane of the `nonlinear` level on the pair products
/// c_(ij) = q_i q_j (i ≤ j): ε_nl = Σ c_(ij) e_(ij) with
/// e_(ii) = (½φ_i,x², ½φ_i,y², φ_i,x φ_i,y) and
/// e_(ij) = (φ_i,x φ_j,x, φ_i,y φ_j,y, φ_i,x φ_j,y + φ_j,x φ_i,y) (i < j).
/// `r` (columns ∫Bᵀ C e_(ij), N/m·m² per m²) and `s` = K_mm⁻¹ r give
/// q_m = −s c + ω² a_c + ω̇ a_e and the membrane's transverse force
/// f3_i = (point part from N(ε_nl)) + Σ_j q_j T_ij, T = (rᵀ q_m) per pair
/// (×2 on the diagonal, since ∂ε/∂q_i has g_(ii) = 2 e_(ii)). Exactly the
/// point evaluation reorganised: O(n_m · n3²) instead of O(N_q · n_m) per
/// evaluation; used when cheaper (small n3, many in-plane modes).
#[derive(Clone, Debug)]
pub(crate) struct Quadratic {
    /// The pairs (i, j), i ≤ j: in [`pair_tables`]' order, or where
    /// [`Condensed`] is built in the order that makes H block diagonal
    /// ([`block_order`]); every operator's pair index follows this list.
    pub(super) pairs: Vec<(usize, usize)>,
    pub(super) r: MatVec,
    pub(super) s: MatVec,
    /// The whole membrane on the pairs, where [`condensed_pays`].
    pub(super) condensed: Option<Condensed>,
}

/// The condensed membrane's pair forces as one linear map of the pair
/// products: T = H c + ω² b_c + ω̇ b_e with H = G − rᵀ K_mm⁻¹ r (N/m³, for c in m²
/// and T in N/m: the Schur complement of the membrane energy on the pairs), G_kl = ∫ e_kᵀ C e_l (the part of N from ε_nl alone, which
/// [`Plate::quadratic_membrane_force`] evaluates at the points otherwise),
/// b_c = rᵀ a_c, b_e = rᵀ a_e (the prestress). T is the gradient in c of
/// the condensed membrane potential Π = ½ cᵀ H c + (ω² b_c + ω̇ b_e)ᵀ c +
/// const (strain energy plus the in-plane loads' potential at the condensed
/// q_m), so f3_i = Σ_k (∂c_k/∂q_i) T_k: O(n_p²) per evaluation and no
/// quadrature point. The strain energy alone is U_m = ½ cᵀ H c +
/// ½ q_m0ᵀ K_mm q_m0 with q_m0 = ω² a_c + ω̇ a_e (the cross terms cancel).
#[derive(Clone, Debug)]
pub(crate) struct Condensed {
    pub(super) h: MatVec,
    pub(super) bc: DVector<f64>,
    pub(super) be: DVector<f64>,
}

/// Whether [`Quadratic`] also builds [`Condensed`] for n3 transverse and nm
/// in-plane functions on nq points: when its evaluation, 2 n_p² + 6 n_p,
/// is cheaper than the pair operators' own (2·2 n_m n_p for −S c and rᵀ q_m
/// plus the point part ≈ 8 N_q n3 + 21 N_q), and H stays below 4e6 values.
pub(crate) fn condensed_pays(n3: usize, nm: usize, nq: usize) -> bool {
    let np = n3 * (n3 + 1) / 2;
    quadratic_pays(n3, nm, nq) && 2 * np * np + 6 * np < 4 * nm * np + 8 * nq * n3 + 21 * nq && np * np <= 4_000_000
}

/// The pairs, r and (optionally) G of [`pair_tables`].
type PairTables = (Vec<(usize, usize)>, DMatrix<f64>, Option<DMatrix<f64>>);

/// The pairs (i ≤ j, ordered by j then i), `r` (n_m × n_p: column k is
/// ∫ Bᵀ N(e_k) dA) and, if `keep`, G_kl = ∫ e_kᵀ C e_l dA (n_p × n_p,
/// symmetric up to round-off) from the pair strains and their weighted resultants at the
/// points.
fn pair_tables(p: &Plate, keep: bool, sizes: &cost::Sizes, progress: &mut Progress) -> PairTables {
    let a = &p.asm;
    let (n3, nm, nq) = (a.n3, a.n1 + a.n2, a.pts.len());
    let np = n3 * (n3 + 1) / 2;
    let t3 = &a.t3;
    let mut s = p.scratch();
    let mut pairs = Vec::with_capacity(np);
    let mut r = DMatrix::zeros(nm, np);
    // the pair strains e_k and their weighted resultants at the points (columns)
    let cols = if keep { np } else { 0 };
    let (mut e, mut t) = ([(); 3].map(|_| DMatrix::zeros(nq, cols)), [(); 3].map(|_| DMatrix::zeros(nq, cols)));
    for j in 0..n3 {
        for i in 0..=j {
            let k = pairs.len();
            pairs.push((i, j));
            for pt in 0..nq {
                let (xi, yi, xj, yj) = (t3.dx[(pt, i)], t3.dy[(pt, i)], t3.dx[(pt, j)], t3.dy[(pt, j)]);
                if i == j {
                    s.ex[pt] = 0.5 * xi * xi;
                    s.ey[pt] = 0.5 * yi * yi;
                    s.gm[pt] = xi * yi;
                } else {
                    s.ex[pt] = xi * xj;
                    s.ey[pt] = yi * yj;
                    s.gm[pt] = xi * yj + xj * yi;
                }
            }
            p.weighted_resultants(&mut s);
            p.membrane_force(&s.tx, &s.ty, &s.txy, &mut s.fm);
            r.column_mut(k).copy_from(&s.fm);
            if keep {
                for (m, v) in e.iter_mut().zip([&s.ex, &s.ey, &s.gm]) {
                    m.column_mut(k).copy_from_slice(v);
                }
                for (m, v) in t.iter_mut().zip([&s.tx, &s.ty, &s.txy]) {
                    m.column_mut(k).copy_from_slice(v);
                }
            }
            progress.add(stage::quad_pair(sizes));
        }
    }
    let g = keep.then(|| {
        let mut g = DMatrix::zeros(np, np);
        for (em, tm) in e.iter().zip(&t) {
            g.gemm_tr(1.0, em, tm, 1.0);
        }
        g
    });
    (pairs, r, g)
}

/// The pair products c_k = q_i q_j into s.pc.
fn pair_products(pairs: &[(usize, usize)], q3: &[f64], s: &mut Scratch) {
    for (k, &(i, j)) in pairs.iter().enumerate() {
        s.pc[k] = q3[i] * q3[j];
    }
}

/// The pair forces into the transverse force: s.f3_i += Σ_k (∂c_k/∂q_i) T_k
/// with T in s.pt (∂c_(ii)/∂q_i = 2 q_i, ∂c_(ij)/∂q_i = q_j).
fn scatter_pair_forces(pairs: &[(usize, usize)], q3: &[f64], s: &mut Scratch) {
    for (k, &(i, j)) in pairs.iter().enumerate() {
        let t = s.pt[k];
        if i == j {
            s.f3[i] += 2.0 * t * q3[i];
        } else {
            s.f3[i] += t * q3[j];
            s.f3[j] += t * q3[i];
        }
    }
}

/// A square matrix made exactly symmetric, (m + mᵀ)/2.
fn symmetrised(mut m: DMatrix<f64>) -> DMatrix<f64> {
    let t = m.transpose();
    m += t;
    m *= 0.5;
    m
}

impl Quadratic {
    /// Built where [`quadratic_pays`].
    pub(super) fn build(p: &Plate, sizes: &cost::Sizes, progress: &mut Progress) -> Option<Quadratic> {
        let a = &p.asm;
        let (n3, nm, nq) = (a.n3, a.n1 + a.n2, a.pts.len());
        if !quadratic_pays(n3, nm, nq) {
            return None;
        }
        let chol = a.kmm_chol.as_ref()?;
        let reduce = condensed_pays(n3, nm, nq);
        let (mut pairs, mut r, g) = pair_tables(p, reduce, sizes, progress);
        let mut sm = r.clone();
        chol.solve_mut(&mut sm);
        progress.add(stage::quad_solve(sizes));
        let condensed = g.map(|mut h| {
            // H = G − rᵀ S, symmetric in exact arithmetic (G and rᵀK⁻¹r are): kept so
            h.gemm_tr(-1.0, &r, &sm, 1.0);
            let mut h = symmetrised(h);
            // the pairs reordered so that H is block diagonal (the symmetry
            // classes of the mode pairs, where the plate has symmetries)
            let order = block_order(&h);
            h = h.select_rows(&order).select_columns(&order);
            r = r.select_columns(&order);
            sm = sm.select_columns(&order);
            pairs = order.iter().map(|&k| pairs[k]).collect();
            progress.add(stage::quad_reduce(sizes));
            Condensed { h: MatVec::new(h), bc: r.tr_mul(&a.a_c), be: r.tr_mul(&a.a_e) }
        });
        Some(Quadratic { pairs, r: MatVec::new(r), s: MatVec::new(sm), condensed })
    }
}

/// The `full` level's membrane on the pair products c_(ij) = q_i q_j of the
/// transverse coordinates and the in-plane coordinates q_m themselves
/// (docs/model.md §4.5): with `r` and G of [`Quadratic`] and [`Condensed`],
/// the in-plane force is −∫ Bᵀ N = −(K_mm q_m + r c) and the transverse one
/// f3_i = Σ_k (∂c_k/∂q_i) T_k with T = rᵀ q_m + G c (N/m), the strain energy
/// U_m = ½ q_mᵀ K_mm q_m + q_mᵀ r c + ½ cᵀ G c. Exactly the point evaluation
/// reorganised (N is linear in the strain): O(n_m² + n_m n_p + n_p²) per
/// evaluation instead of O(N_q (n_m + n3)); built where [`full_pairs_pay`].
#[derive(Clone, Debug)]
pub(crate) struct FullPairs {
    pub(super) pairs: Vec<(usize, usize)>,
    pub(super) r: MatVec,
    pub(super) g: MatVec,
    /// K_mm, for its products in the step loop.
    pub(super) kmm: MatVec,
}

/// Whether the full level uses [`FullPairs`] for n3 transverse and nm
/// in-plane functions on nq points: when its evaluation,
/// 2 n_m² + 4 n_m n_p + 2 n_p² + 7 n_p, is below the point evaluation's
/// ≈ 8 N_q (n_m + n3) + 25 N_q, and r and G stay below 4e6 values each.
pub(crate) fn full_pairs_pay(n3: usize, nm: usize, nq: usize) -> bool {
    let np = n3 * (n3 + 1) / 2;
    n3 > 0
        && nm > 0
        && 2 * nm * nm + 4 * nm * np + 2 * np * np + 7 * np < 8 * nq * (nm + n3) + 25 * nq
        && nm * np <= 4_000_000
        && np * np <= 4_000_000
}

impl FullPairs {
    /// Built where [`full_pairs_pay`].
    pub(super) fn build(p: &Plate, sizes: &cost::Sizes, progress: &mut Progress) -> Option<FullPairs> {
        let a = &p.asm;
        if !full_pairs_pay(a.n3, a.n1 + a.n2, a.pts.len()) || a.kmm.is_none() {
            return None;
        }
        let (pairs, r, g) = pair_tables(p, true, sizes, progress);
        let g = symmetrised(g?);
        progress.add(stage::quad_reduce(sizes));
        let kmm = MatVec::new(a.kmm.clone()?);
        Some(FullPairs { pairs, r: MatVec::new(r), g: MatVec::new(g), kmm })
    }
}

impl Plate {
    /// The membrane's transverse force of the `nonlinear` level into s.f3
    /// through [`Quadratic`] (same value as condense + point evaluation).
    pub(super) fn quadratic_membrane_force(
        &self,
        qd: &Quadratic,
        q3: &[f64],
        omega: f64,
        omega_dot: f64,
        s: &mut Scratch,
    ) {
        pair_products(&qd.pairs, q3, s);
        if let Some(rd) = &qd.condensed {
            // T = H c + ω² b_c + ω̇ b_e: the whole membrane on the pairs
            rd.h.gemv(s.pt.as_mut_slice(), 1.0, s.pc.as_slice(), 0.0);
            s.pt.axpy(omega * omega, &rd.bc, 1.0);
            s.pt.axpy(omega_dot, &rd.be, 1.0);
            s.f3.fill(0.0);
        } else {
            // q_m = −S c + ω² a_c + ω̇ a_e
            qd.s.gemv(s.qm.as_mut_slice(), -1.0, s.pc.as_slice(), 0.0);
            s.qm.axpy(omega * omega, &self.asm.a_c, 1.0);
            s.qm.axpy(omega_dot, &self.asm.a_e, 1.0);
            qd.r.gemv_tr(s.pt.as_mut_slice(), 1.0, s.qm.as_slice(), 0.0);
            // the part of N from ε_nl alone, at the points (transverse tables only)
            self.slopes(q3, s);
            Self::nonlinear_strain(s);
            self.weighted_resultants(s);
            self.transverse_membrane_force(s);
        }
        // the pair forces: f3_i += Σ_k (∂c_k/∂q_i) T_k
        scatter_pair_forces(&qd.pairs, q3, s);
    }

    /// The membrane's forces of the `full` level through [`FullPairs`]:
    /// the in-plane rows −(K_mm q_m + r c) into s.fm (negated: s.fm holds
    /// K_mm q_m + r c, or r c alone without `with_kmm`) and the transverse ones into s.f3 (same values as the
    /// point evaluation).
    pub(super) fn full_pairs_membrane_force(
        &self,
        fp: &FullPairs,
        q3: &[f64],
        qm: &[f64],
        s: &mut Scratch,
        with_kmm: bool,
    ) {
        pair_products(&fp.pairs, q3, s);
        s.qm.copy_from_slice(qm);
        if with_kmm {
            fp.kmm.gemv(s.fm.as_mut_slice(), 1.0, s.qm.as_slice(), 0.0);
            fp.r.gemv(s.fm.as_mut_slice(), 1.0, s.pc.as_slice(), 1.0);
        } else {
            fp.r.gemv(s.fm.as_mut_slice(), 1.0, s.pc.as_slice(), 0.0);
        }
        fp.r.gemv_tr(s.pt.as_mut_slice(), 1.0, s.qm.as_slice(), 0.0);
        fp.g.gemv(s.pt.as_mut_slice(), 1.0, s.pc.as_slice(), 1.0);
        s.f3.fill(0.0);
        scatter_pair_forces(&fp.pairs, q3, s);
    }
}

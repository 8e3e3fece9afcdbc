//! Everything that does not depend on the state, assembled once per
//! configuration (docs/model.md §3): quadrature points, basis tables at the
//! points, mass-type matrices M, G (= E), C, load vectors f_c, f_e, the
//! bending and membrane stiffness, the factorised membrane stiffness and the
//! centrifugal/Euler prestress with its geometric stiffness.
//!
//! Degree-of-freedom order of the "all fields" vector: [q3 | q1 | q2]
//! (transverse first, so q[0..n3] means the same at every level).

use crate::basis::{Bases, BasisShapes, FieldBasis, Fn1d};
use crate::config::{Config, Level};
use crate::cost::{self, stage, Progress};
use crate::quadrature::GaussLegendre;
use nalgebra::{Cholesky, DMatrix, DVector, Dyn};

/// Values of a field's basis functions and derivatives at the quadrature
/// points: P × n matrices (row = point, column = function).
#[derive(Clone, Debug)]
pub struct FieldTable {
    pub v: DMatrix<f64>,
    pub dx: DMatrix<f64>,
    pub dy: DMatrix<f64>,
    /// Second derivatives (only for w3).
    pub dxx: DMatrix<f64>,
    pub dyy: DMatrix<f64>,
    pub dxy: DMatrix<f64>,
}

/// Tensor Gauss–Legendre points over the plate.
#[derive(Clone, Debug)]
pub struct Points {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Area weights (m²).
    pub w: Vec<f64>,
    pub nx: usize,
    pub ny: usize,
}

impl Points {
    pub fn len(&self) -> usize {
        self.w.len()
    }
    pub fn is_empty(&self) -> bool {
        self.w.is_empty()
    }
}

/// Plate constants (SI).
#[derive(Clone, Copy, Debug)]
pub struct Constants {
    /// Mass per area ρh (kg/m²).
    pub rho_h: f64,
    /// Rotary inertia per area ρh³/12 (kg).
    pub rho_i: f64,
    /// Bending stiffness D = E h³ / (12 (1 − ν²)) (N·m).
    pub d: f64,
    /// Membrane stiffness A = E h / (1 − ν²) (N/m).
    pub a_m: f64,
    pub nu: f64,
    /// Axis n = (0, cos θ, sin θ).
    pub n: [f64; 3],
}

impl Constants {
    /// N = skew(n): N v = n × v.
    pub fn skew(&self) -> [[f64; 3]; 3] {
        let [n0, n1, n2] = self.n;
        [[0.0, -n2, n1], [n2, 0.0, -n0], [-n1, n0, 0.0]]
    }
    /// N² = n nᵀ − I.
    pub fn skew2(&self) -> [[f64; 3]; 3] {
        let n = self.n;
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = n[i] * n[j] - if i == j { 1.0 } else { 0.0 };
            }
        }
        r
    }
    /// Membrane resultants (N/m) from strains: N = A [ε_x + ν ε_y, ε_y + ν ε_x, ½(1 − ν) γ].
    #[inline]
    pub fn resultants(&self, ex: f64, ey: f64, g: f64) -> (f64, f64, f64) {
        let a = self.a_m;
        let nu = self.nu;
        (a * (ex + nu * ey), a * (ey + nu * ex), 0.5 * a * (1.0 - nu) * g)
    }
}

/// The assembled, state-independent part of the model.
#[derive(Clone, Debug)]
pub struct Assembly {
    pub k: Constants,
    pub pts: Points,
    pub n3: usize,
    pub n1: usize,
    pub n2: usize,
    /// Whether in-plane fields are part of the model (all but rigid/linear).
    pub has_inplane: bool,
    pub t3: FieldTable,
    pub t1: Option<FieldTable>,
    pub t2: Option<FieldTable>,
    /// Mass-type matrices over all fields [q3|q1|q2] (kg).
    pub m: DMatrix<f64>,
    pub g: DMatrix<f64>,
    pub c: DMatrix<f64>,
    /// Load vectors (kg·m).
    pub fc: DVector<f64>,
    pub fe: DVector<f64>,
    /// Rigid inertia about the axis J₀ (kg·m²).
    pub j0: f64,
    /// Bending stiffness (n3 × n3, N/m).
    pub kb: DMatrix<f64>,
    /// Linear membrane stiffness over [q1|q2] (N/m).
    pub kmm: Option<DMatrix<f64>>,
    pub kmm_chol: Option<Cholesky<f64, Dyn>>,
    /// Condensed prestress: q_m0 = ω² a_c + ω̇ a_e (m·s², m·s²).
    pub a_c: DVector<f64>,
    pub a_e: DVector<f64>,
    /// Geometric stiffness of the prestress per ω² and per ω̇ (kg, kg):
    /// K_g = ω² K_gc + ω̇ K_ge.
    pub kgc: DMatrix<f64>,
    pub kge: DMatrix<f64>,
    /// Transverse basis at the probe point.
    pub probe: DVector<f64>,
    pub labels3: Vec<String>,
    pub labels1: Vec<String>,
    pub labels2: Vec<String>,
}

/// Weighted Gram matrix Aᵀ diag(w) B.
pub fn gram(a: &DMatrix<f64>, w: &[f64], b: &DMatrix<f64>) -> DMatrix<f64> {
    gram_progress(a, w, b, &mut Progress::none())
}

/// [`gram`] in column blocks of B ([`cost::column_blocks`]), reporting each
/// block: every block is one dense product of more than 5 columns, which
/// nalgebra hands to the same `matrixmultiply` kernel as the whole
/// product, so the result is the whole product's bit for bit.
pub(crate) fn gram_progress(a: &DMatrix<f64>, w: &[f64], b: &DMatrix<f64>, p: &mut Progress) -> DMatrix<f64> {
    let (rows, ca, cb) = (a.nrows(), a.ncols(), b.ncols());
    let at = a.transpose();
    p.add(stage::transpose(rows, ca));
    let mut out = DMatrix::zeros(ca, cb);
    for (j0, width) in cost::column_blocks(cb) {
        let mut wb = b.columns(j0, width).into_owned();
        for (r, &wr) in w.iter().enumerate() {
            let mut row = wb.row_mut(r);
            row *= wr;
        }
        out.columns_mut(j0, width).copy_from(&(&at * &wb));
        p.add(stage::gram_block(rows, ca, width));
    }
    out
}

/// Heap bytes of a matrix's entries.
pub(crate) fn mat_bytes(m: &DMatrix<f64>) -> usize {
    8 * m.len()
}

/// Heap bytes of a vector's entries.
pub(crate) fn vec_bytes(v: &DVector<f64>) -> usize {
    8 * v.len()
}

fn eval_1d(fs: &[Fn1d], xs: &[f64]) -> Vec<Vec<[f64; 3]>> {
    fs.iter().map(|f| xs.iter().map(|&x| f.eval(x)).collect()).collect()
}

fn field_table(b: &FieldBasis, pts: &Points, xs: &[f64], ys: &[f64], second: bool) -> FieldTable {
    let p = pts.len();
    let n = b.len();
    let ex = eval_1d(&b.x, xs);
    let ey = eval_1d(&b.y, ys);
    let mut t = FieldTable {
        v: DMatrix::zeros(p, n),
        dx: DMatrix::zeros(p, n),
        dy: DMatrix::zeros(p, n),
        dxx: DMatrix::zeros(if second { p } else { 0 }, if second { n } else { 0 }),
        dyy: DMatrix::zeros(if second { p } else { 0 }, if second { n } else { 0 }),
        dxy: DMatrix::zeros(if second { p } else { 0 }, if second { n } else { 0 }),
    };
    let mx = b.x.len();
    for k in 0..n {
        let (i, j) = (k % mx, k / mx);
        for iy in 0..pts.ny {
            let [y0, y1, y2] = ey[j][iy];
            for ix in 0..pts.nx {
                let [x0, x1, x2] = ex[i][ix];
                let r = ix + pts.nx * iy;
                t.v[(r, k)] = x0 * y0;
                t.dx[(r, k)] = x1 * y0;
                t.dy[(r, k)] = x0 * y1;
                if second {
                    t.dxx[(r, k)] = x2 * y0;
                    t.dyy[(r, k)] = x0 * y2;
                    t.dxy[(r, k)] = x1 * y1;
                }
            }
        }
    }
    t
}

/// Quadrature points per direction from the highest degrees of the
/// integrands (cubic terms of the von Kármán forces, docs/model.md §3.4).
fn point_count(d3: usize, dm: Option<usize>) -> usize {
    let deg = match dm {
        Some(dm) => (2 * dm).max(4 * d3).max(3 * d3 + dm) + 1,
        None => 2 * d3 + 2,
    };
    deg / 2 + 4
}

/// Quadrature points [along x, along y] for the bases `sh` (in-plane
/// degrees count where the level has in-plane fields), times `factor`.
pub(crate) fn point_counts(sh: &BasisShapes, has_inplane: bool, factor: usize) -> (usize, usize) {
    let dmx = has_inplane.then(|| sh.w1.max_degree_x().max(sh.w2.max_degree_x()));
    let dmy = has_inplane.then(|| sh.w1.max_degree_y().max(sh.w2.max_degree_y()));
    (point_count(sh.w3.max_degree_x(), dmx) * factor.max(1), point_count(sh.w3.max_degree_y(), dmy) * factor.max(1))
}

/// Why a configuration that passed validation cannot be assembled (its
/// parameters leave the range where the matrices are representable).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum AssemblyError {
    #[error("the mass matrix is not positive definite (parameters out of a representable range)")]
    MassNotPositiveDefinite,
    #[error("the membrane stiffness is not positive definite (parameters out of a representable range)")]
    MembraneNotPositiveDefinite,
    #[error("assembly produced non-finite matrices (parameters out of a representable range)")]
    NonFiniteMatrices,
    #[error("the inverse mass matrix is not finite (parameters out of a representable range)")]
    InverseMassNotFinite,
}

impl Assembly {
    /// Assemble for a configuration; `quad_factor` multiplies the point
    /// counts (1 = default; tests use 2 to check convergence).
    pub fn new(cfg: &Config, quad_factor: usize) -> Result<Assembly, AssemblyError> {
        Self::with_progress(cfg, quad_factor, &mut Progress::none())
    }

    /// As [`Assembly::new`], reporting progress after every stage.
    pub fn with_progress(cfg: &Config, quad_factor: usize, progress: &mut Progress) -> Result<Assembly, AssemblyError> {
        let sizes = cost::Sizes::with_quadrature(cfg, quad_factor);
        let bases = Bases::new(cfg);
        progress.add(stage::bases(&sizes));
        let (a, b, h) = (cfg.plate.a, cfg.plate.b, cfg.plate.h);
        let mat = &cfg.material;
        let nu = mat.nu;
        let (s, c) = cfg.hub.theta.sin_cos();
        let k = Constants {
            rho_h: mat.rho * h,
            rho_i: mat.rho * h * h * h / 12.0,
            d: mat.e * h * h * h / (12.0 * (1.0 - nu * nu)),
            a_m: mat.e * h / (1.0 - nu * nu),
            nu,
            n: [0.0, c, s],
        };
        let has_inplane = matches!(cfg.level.base(), Level::Stiffened | Level::Nonlinear | Level::Full);
        let (nx, ny) = point_counts(&BasisShapes::new(cfg), has_inplane, quad_factor);
        let (xs, wx) = GaussLegendre::new(nx).on_interval(0.0, a);
        let (ys, wy) = GaussLegendre::new(ny).on_interval(-0.5 * b, 0.5 * b);
        let mut pts = Points { x: vec![], y: vec![], w: vec![], nx, ny };
        for iy in 0..ny {
            for ix in 0..nx {
                pts.x.push(xs[ix]);
                pts.y.push(ys[iy]);
                pts.w.push(wx[ix] * wy[iy]);
            }
        }
        let np = pts.len();
        let t3 = field_table(&bases.w3, &pts, &xs, &ys, true);
        let (t1, t2) = if has_inplane {
            (Some(field_table(&bases.w1, &pts, &xs, &ys, false)), Some(field_table(&bases.w2, &pts, &xs, &ys, false)))
        } else {
            (None, None)
        };
        let n3 = bases.w3.len();
        let (n1, n2) = if has_inplane { (bases.w1.len(), bases.w2.len()) } else { (0, 0) };
        let nall = n3 + n1 + n2;
        progress.add(stage::tables(&sizes));

        // Inertia "layers": rows of (weight, p0, Φ components). Layer 1: the
        // mid-surface, ρh. Layer 2 (rotary inertia): the thickness fibres,
        // ρh³/12, p0 = e_z, Φ = (−∂w3/∂x, −∂w3/∂y, 0) (Kirchhoff).
        let rows = if cfg.rotary_inertia { 2 * np } else { np };
        let mut phi = [DMatrix::zeros(rows, nall), DMatrix::zeros(rows, nall), DMatrix::zeros(rows, nall)];
        let mut p0 = vec![[0.0; 3]; rows];
        let mut wl = vec![0.0; rows];
        for r in 0..np {
            wl[r] = k.rho_h * pts.w[r];
            p0[r] = [cfg.hub.r + pts.x[r], pts.y[r], 0.0];
        }
        phi[2].view_mut((0, 0), (np, n3)).copy_from(&t3.v);
        if let (Some(t1), Some(t2)) = (&t1, &t2) {
            phi[0].view_mut((0, n3), (np, n1)).copy_from(&t1.v);
            phi[1].view_mut((0, n3 + n1), (np, n2)).copy_from(&t2.v);
        }
        if cfg.rotary_inertia {
            for r in 0..np {
                wl[np + r] = k.rho_i * pts.w[r];
                p0[np + r] = [0.0, 0.0, 1.0];
            }
            phi[0].view_mut((np, 0), (np, n3)).copy_from(&(-&t3.dx));
            phi[1].view_mut((np, 0), (np, n3)).copy_from(&(-&t3.dy));
        }
        progress.add(stage::phi(&sizes));
        let nn = k.skew();
        let nn2 = k.skew2();
        let mut sgram: Vec<Vec<Option<DMatrix<f64>>>> =
            vec![vec![None, None, None], vec![None, None, None], vec![None, None, None]];
        for ci in 0..3 {
            for di in ci..3 {
                let sm = gram_progress(&phi[ci], &wl, &phi[di], progress);
                if di != ci {
                    sgram[di][ci] = Some(sm.transpose());
                }
                sgram[ci][di] = Some(sm);
            }
        }
        let mut m = DMatrix::zeros(nall, nall);
        let mut g = DMatrix::zeros(nall, nall);
        let mut cm = DMatrix::zeros(nall, nall);
        for ci in 0..3 {
            for di in 0..3 {
                let sm = sgram[ci][di].as_ref().unwrap();
                if ci == di {
                    m += sm;
                }
                if nn[ci][di] != 0.0 {
                    g += sm * nn[ci][di];
                }
                if nn2[ci][di] != 0.0 {
                    cm += sm * nn2[ci][di];
                }
            }
        }
        drop(sgram);
        progress.add(stage::mass_sums(&sizes));
        let mut fc = DVector::zeros(nall);
        let mut fe = DVector::zeros(nall);
        let mut j0 = 0.0;
        for r in 0..rows {
            let pv = p0[r];
            let mut n2p = [0.0; 3];
            let mut np_ = [0.0; 3];
            for i in 0..3 {
                for j in 0..3 {
                    n2p[i] += nn2[i][j] * pv[j];
                    np_[i] += nn[i][j] * pv[j];
                }
            }
            j0 -= wl[r] * (pv[0] * n2p[0] + pv[1] * n2p[1] + pv[2] * n2p[2]);
            for ci in 0..3 {
                if n2p[ci] == 0.0 && np_[ci] == 0.0 {
                    continue;
                }
                let row = phi[ci].row(r);
                for col in 0..nall {
                    let v = row[col] * wl[r];
                    fc[col] += v * n2p[ci];
                    fe[col] += v * np_[ci];
                }
            }
        }
        drop(phi);
        progress.add(stage::loads(&sizes));

        // Bending: D ∫ [wxx² + wyy² + 2ν wxx wyy + 2(1−ν) wxy²].
        let wd: Vec<f64> = pts.w.iter().map(|w| w * k.d).collect();
        let gxx = gram_progress(&t3.dxx, &wd, &t3.dxx, progress);
        let gyy = gram_progress(&t3.dyy, &wd, &t3.dyy, progress);
        let gxy = gram_progress(&t3.dxx, &wd, &t3.dyy, progress);
        let gtw = gram_progress(&t3.dxy, &wd, &t3.dxy, progress);
        let kb = &gxx + &gyy + (&gxy + gxy.transpose()) * nu + gtw * (2.0 * (1.0 - nu));
        drop((gxx, gyy, gxy));
        progress.add(stage::bending_sum(&sizes));

        let probe_pt = cfg.probe();
        let probe = DVector::from_iterator(
            n3,
            (0..n3).map(|kk| {
                let mx = bases.w3.x.len();
                bases.w3.x[kk % mx].eval(probe_pt.0)[0] * bases.w3.y[kk / mx].eval(probe_pt.1)[0]
            }),
        );

        let nm = n1 + n2;
        let mut asm = Assembly {
            k,
            pts,
            n3,
            n1,
            n2,
            has_inplane,
            t3,
            t1,
            t2,
            m,
            g,
            c: cm,
            fc,
            fe,
            j0,
            kb,
            kmm: None,
            kmm_chol: None,
            a_c: DVector::zeros(nm),
            a_e: DVector::zeros(nm),
            kgc: DMatrix::zeros(n3, n3),
            kge: DMatrix::zeros(n3, n3),
            probe,
            labels3: (0..n3).map(|i| bases.w3.label(i)).collect(),
            labels1: (0..n1).map(|i| bases.w1.label(i)).collect(),
            labels2: (0..n2).map(|i| bases.w2.label(i)).collect(),
        };
        if has_inplane {
            asm.assemble_membrane(&sizes, progress)?;
        }
        if !(asm.m.iter().all(|v| v.is_finite()) && asm.kb.iter().all(|v| v.is_finite()) && asm.j0.is_finite()) {
            return Err(AssemblyError::NonFiniteMatrices);
        }
        Ok(asm)
    }

    /// Membrane stiffness, its factorisation, the prestress fields a_c, a_e
    /// and their geometric stiffness.
    fn assemble_membrane(&mut self, sizes: &cost::Sizes, progress: &mut Progress) -> Result<(), AssemblyError> {
        let (t1, t2) = (self.t1.as_ref().unwrap(), self.t2.as_ref().unwrap());
        let (n1, n2, n3) = (self.n1, self.n2, self.n3);
        let nm = n1 + n2;
        let np = self.pts.len();
        let nu = self.k.nu;
        let wa: Vec<f64> = self.pts.w.iter().map(|w| w * self.k.a_m).collect();
        // B matrices over [q1|q2]: ε_x = Bx q, ε_y = By q, γ = Bg q.
        let mut bx = DMatrix::zeros(np, nm);
        let mut by = DMatrix::zeros(np, nm);
        let mut bg = DMatrix::zeros(np, nm);
        bx.view_mut((0, 0), (np, n1)).copy_from(&t1.dx);
        by.view_mut((0, n1), (np, n2)).copy_from(&t2.dy);
        bg.view_mut((0, 0), (np, n1)).copy_from(&t1.dy);
        bg.view_mut((0, n1), (np, n2)).copy_from(&t2.dx);
        progress.add(stage::strain_tables(sizes));
        let kxx = gram_progress(&bx, &wa, &bx, progress);
        let kyy = gram_progress(&by, &wa, &by, progress);
        let kxy = gram_progress(&bx, &wa, &by, progress);
        let kgg = gram_progress(&bg, &wa, &bg, progress);
        let kmm = &kxx + &kyy + (&kxy + kxy.transpose()) * nu + kgg * (0.5 * (1.0 - nu));
        drop((kxx, kyy, kxy));
        let kmm = (&kmm + kmm.transpose()) * 0.5;
        let chol = Cholesky::new(kmm.clone()).ok_or(AssemblyError::MembraneNotPositiveDefinite)?;
        progress.add(stage::membrane_factor(sizes));
        let fcm = self.fc.rows(n3, nm).into_owned();
        let fem = self.fe.rows(n3, nm).into_owned();
        self.a_c = -chol.solve(&fcm);
        self.a_e = -chol.solve(&fem);
        // Prestress resultants at the points and the geometric stiffness
        // K_g = ∫ [N_x Φ,xᵀΦ,x + N_y Φ,yᵀΦ,y + N_xy (Φ,xᵀΦ,y + Φ,yᵀΦ,x)].
        let geo = |aq: &DVector<f64>, progress: &mut Progress| -> DMatrix<f64> {
            let ex = &bx * aq;
            let ey = &by * aq;
            let gg = &bg * aq;
            let mut wnx = vec![0.0; np];
            let mut wny = vec![0.0; np];
            let mut wnxy = vec![0.0; np];
            for p in 0..np {
                let (nx, ny, nxy) = self.k.resultants(ex[p], ey[p], gg[p]);
                wnx[p] = nx * self.pts.w[p];
                wny[p] = ny * self.pts.w[p];
                wnxy[p] = nxy * self.pts.w[p];
            }
            let t3 = &self.t3;
            let kxy = gram_progress(&t3.dx, &wnxy, &t3.dy, progress);
            gram_progress(&t3.dx, &wnx, &t3.dx, progress)
                + gram_progress(&t3.dy, &wny, &t3.dy, progress)
                + &kxy
                + kxy.transpose()
        };
        self.kgc = geo(&self.a_c, progress);
        self.kge = geo(&self.a_e, progress);
        progress.add(stage::prestress(sizes));
        let _ = n3;
        self.kmm = Some(kmm);
        self.kmm_chol = Some(chol);
        Ok(())
    }

    pub fn nall(&self) -> usize {
        self.n3 + self.n1 + self.n2
    }

    /// Heap bytes of every matrix and vector held (labels excluded).
    pub fn heap_bytes(&self) -> usize {
        let table = |t: &FieldTable| {
            mat_bytes(&t.v)
                + mat_bytes(&t.dx)
                + mat_bytes(&t.dy)
                + mat_bytes(&t.dxx)
                + mat_bytes(&t.dyy)
                + mat_bytes(&t.dxy)
        };
        let pts = 8 * (self.pts.x.len() + self.pts.y.len() + self.pts.w.len());
        let tables = table(&self.t3) + self.t1.as_ref().map_or(0, table) + self.t2.as_ref().map_or(0, table);
        let mats =
            [&self.m, &self.g, &self.c, &self.kb, &self.kgc, &self.kge].iter().map(|m| mat_bytes(m)).sum::<usize>();
        let vecs = [&self.fc, &self.fe, &self.a_c, &self.a_e, &self.probe].iter().map(|v| vec_bytes(v)).sum::<usize>();
        let kmm = self.kmm.as_ref().map_or(0, mat_bytes) + self.kmm_chol.as_ref().map_or(0, |c| mat_bytes(c.l_dirty()));
        pts + tables + mats + vecs + kmm
    }
}

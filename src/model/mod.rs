//! The rotating-plate model of docs/model.md: equations of motion of every level
//! on one set of assembled matrices.
//!
//! Equations (docs/model.md §3.6), all-field form:
//! `M q̈ + 2ω G q̇ + ω̇ E q + ω² C q + K_b q + ∂U_m/∂q = −ω² f_c − ω̇ f_e`
//! with E = G. Units: q in m, ω in rad/s, forces in N (generalised).
//!
//! Levels (docs/model.md §4) differ only in which terms are kept:
//! - `rigid`: no state.
//! - `linear`: q3 only, linear strains: no membrane at all.
//! - `stiffened`: q3 only, plus the geometric stiffness of the condensed
//!   centrifugal/Euler prestress, K_g = ω² K_gc + ω̇ K_ge.
//! - `nonlinear`: q3 only, von Kármán membrane condensed quasi-statically at
//!   every evaluation: K_mm q_m = −ω² f_c,m − ω̇ f_e,m − f_nl(q3).
//! - `full`: q = [q3|q1|q2] with in-plane inertia and Coriolis coupling.
//!
//! Condensation choices (docs/model.md §4.2): the small
//! centrifugal terms ω² C_mm, ω² C_m3, ω² C_3m and the Euler couplings
//! ω̇ E_mm, ω̇ E_m3, ω̇ E_3m are dropped at the condensed levels, in the equations and
//! in the Jacobi potential alike; the in-plane body loads are kept.

pub mod assembly;
mod averaged;
pub mod bounds;
mod matvec;
mod modes;
pub mod nominals;
mod ode;
mod outputs;
mod quadratic;
pub mod torque_hub;

pub use assembly::{Assembly, AssemblyError};
pub(crate) use averaged::Averaged;
pub use averaged::AvgScratch;
pub use bounds::{Bounds, Violation};
pub use modes::Frequencies;
pub use ode::PlateSystem;
pub use outputs::{OutputGroups, Outputs};
pub(crate) use quadratic::{condensed_pays, full_pairs_pay, quadratic_pays, FullPairs, Quadratic};
pub use torque_hub::{HubSolve, TorqueSystem};

/// Why [`Plate::start_state`] refused a start (its message).
pub const START_STATE_UNDEFINED: &str = "the start state is not defined at the start's hub rates: with initial.membrane \"equilibrium\" the membrane's balance is singular, or at the level averaged the waveform is not finite";

use crate::config::{Config, Level};
use crate::cost::{self, stage, Progress};
use matvec::MatVec;
use nalgebra::{DMatrix, DVector, DVectorView, DVectorViewMut};

/// Labels of the modal coordinates of a configuration, without assembling
/// (same order and text as [`Plate::labels`]).
pub fn modal_labels(cfg: &Config) -> Vec<String> {
    let b = crate::basis::Bases::new(cfg);
    let mut l: Vec<String> = (0..b.w3.len()).map(|i| format!("w3{}", b.w3.label(i))).collect();
    if cfg.level == Level::Full {
        l.extend((0..b.w1.len()).map(|i| format!("w1{}", b.w1.label(i))));
        l.extend((0..b.w2.len()).map(|i| format!("w2{}", b.w2.label(i))));
    }
    l.truncate(cfg.n_states());
    l
}

/// An assembled plate model: immutable once built (damping is tunable
/// through [`Plate::set_damping`]).
#[derive(Clone, Debug)]
pub struct Plate {
    pub cfg: Config,
    pub asm: Assembly,
    /// The level the matrices and outputs are built for, `cfg.level.base()`:
    /// stiffened at the level averaged, whose own terms are `avg`.
    pub level: Level,
    /// Dynamic degrees of freedom (length of q).
    pub nd: usize,
    /// Blocks over the dynamic dofs.
    md: DMatrix<f64>,
    minv: MatVec,
    gd: MatVec,
    cd: MatVec,
    fcd: DVector<f64>,
    fed: DVector<f64>,
    /// Linear stiffness over the dynamic dofs (K_b, or blockdiag(K_b, K_mm)).
    kd: MatVec,
    /// Rayleigh damping α M + β K (dynamic dofs).
    damp: MatVec,
    has_damping: bool,
    /// M⁻¹-scaled blocks of the linear levels (for exponential integrators).
    lin: Option<LinearBlocks>,
    /// Stiffened level, and nonlinear level where [`Condensed`](quadratic::Condensed) is built:
    /// the inertia matrices in the reduced coordinates (see [`Reduced`]).
    red: Option<Reduced>,
    /// Nonlinear level: the condensed membrane as precomputed operators on
    /// the products q_i q_j (see [`Quadratic`]), where that is cheaper than
    /// the point evaluation.
    quad: Option<Quadratic>,
    /// Full level: the membrane on the pair products and q_m (see
    /// [`FullPairs`]), where that is cheaper than the point evaluation.
    fpairs: Option<FullPairs>,
    /// Level averaged: the averaged von Kármán terms (see [`Averaged`]);
    /// the rest of the plate is the stiffened level.
    avg: Option<Averaged>,
}

/// Mass-type matrices projected on the reduced coordinates z of a level
/// whose in-plane field is condensed: at the stiffened level z = [q3; ω²; ω̇]
/// with q_m = ω² a_c + ω̇ a_e, P = [[I, 0], [0, [a_c a_e]]]; at the nonlinear
/// level (where [`Condensed`](quadratic::Condensed) is built) z = [q3; c; ω²; ω̇] with the pair
/// products c_(ij) = q_i q_j and q_m = −S c + ω² a_c + ω̇ a_e,
/// P = [[I, 0, 0], [0, −S, [a_c a_e]]]. Exact, and O(dim z²) to use instead
/// of O(n_all²) plus a condensation at the points.
#[derive(Clone, Debug)]
pub(crate) struct Reduced {
    pub c: DMatrix<f64>,
    pub g: DMatrix<f64>,
    pub fc: DVector<f64>,
    pub fe: DVector<f64>,
    /// [a_c a_e]ᵀ K_mm [a_c a_e] (2 × 2).
    pub k2: DMatrix<f64>,
}

impl Reduced {
    /// Pᵀ C P, Pᵀ G P, Pᵀ f_c, Pᵀ f_e and k2 for the pair operator `s`
    /// (S = K_mm⁻¹ r, n_m × n_p; `None` at the stiffened level).
    fn project(a: &Assembly, s: Option<&DMatrix<f64>>) -> Reduced {
        let (n3, nall) = (a.n3, a.nall());
        let np = s.map_or(0, |s| s.ncols());
        let mut pm = DMatrix::zeros(nall, n3 + np + 2);
        pm.view_mut((0, 0), (n3, n3)).fill_with_identity();
        if let Some(s) = s {
            pm.view_mut((n3, n3), (nall - n3, np)).copy_from(&(-s));
        }
        pm.view_mut((n3, n3 + np), (nall - n3, 1)).copy_from(&a.a_c);
        pm.view_mut((n3, n3 + np + 1), (nall - n3, 1)).copy_from(&a.a_e);
        let pt = pm.transpose();
        let am = pm.view((n3, n3 + np), (nall - n3, 2)).into_owned();
        Reduced {
            c: &pt * &a.c * &pm,
            g: &pt * &a.g * &pm,
            fc: &pt * &a.fc,
            fe: &pt * &a.fe,
            k2: am.transpose() * a.kmm.as_ref().unwrap() * &am,
        }
    }
}

/// The linear levels as `q̈ = −(K̂ + ω² Ĉ + ω̇ Ê) q − (2ω Ĝ + D̂) q̇ − ω² b̂_c − ω̇ b̂_e`,
/// every matrix premultiplied by M⁻¹ (units 1/s², 1/s, m/s²·s²).
#[derive(Clone, Debug)]
struct LinearBlocks {
    k: DMatrix<f64>,
    c: DMatrix<f64>,
    e: DMatrix<f64>,
    g: DMatrix<f64>,
    d: DMatrix<f64>,
    bc: DVector<f64>,
    be: DVector<f64>,
    /// Whether Ĝ has any non-zero entry (rotary inertia with a tilted axis).
    has_g: bool,
}

/// Scratch buffers for one evaluation; owned by the caller so that the
/// right-hand side never allocates.
#[derive(Clone, Debug)]
pub struct Scratch {
    wx: Vec<f64>,
    wy: Vec<f64>,
    ex: Vec<f64>,
    ey: Vec<f64>,
    gm: Vec<f64>,
    tx: Vec<f64>,
    ty: Vec<f64>,
    txy: Vec<f64>,
    /// Condensed or actual in-plane coordinates [q1|q2].
    pub qm: DVector<f64>,
    fm: DVector<f64>,
    f3: DVector<f64>,
    force: DVector<f64>,
    // output work space (all-field vectors and rate slopes)
    ux: Vec<f64>,
    uy: Vec<f64>,
    qa: DVector<f64>,
    qda: DVector<f64>,
    qdda: DVector<f64>,
    ta: DVector<f64>,
    qdd: Vec<f64>,
    // pair products and pair forces of [`Quadratic`]
    pc: DVector<f64>,
    pt: DVector<f64>,
    /// q̈ at a second hub acceleration (the ω̇ solve of [`torque_hub`]).
    qdd_hub: Vec<f64>,
    /// The averaged terms' work space (level averaged).
    pub avg: AvgScratch,
}

impl Plate {
    /// Assemble a validated configuration.
    pub fn new(cfg: &Config) -> Plate {
        Self::with_quadrature(cfg, 1)
    }

    /// As [`Plate::new`] with the quadrature point counts multiplied by
    /// `factor` (convergence checks).
    pub fn with_quadrature(cfg: &Config, factor: usize) -> Plate {
        Self::build(cfg, factor, &mut Progress::none()).unwrap_or_else(|e| panic!("cannot assemble the plate: {e}"))
    }

    /// As [`Plate::new`], reporting a failed assembly (singular mass or
    /// membrane stiffness, non-finite values) instead of panicking.
    pub fn try_new(cfg: &Config) -> Result<Plate, AssemblyError> {
        Self::build(cfg, 1, &mut Progress::none())
    }

    /// As [`Plate::try_new`], calling `hook(fraction done)` after every
    /// stage of the assembly (fractions of the estimated time,
    /// [`cost::assembly_work`], ending at 1). The result is the same as
    /// without the hook.
    pub fn try_new_with_progress(cfg: &Config, hook: &dyn Fn(f64)) -> Result<Plate, AssemblyError> {
        Self::build(cfg, 1, &mut Progress::new(cfg, 1, Some(hook)))
    }

    fn build(cfg: &Config, factor: usize, progress: &mut Progress) -> Result<Plate, AssemblyError> {
        let asm = Assembly::with_progress(cfg, factor, progress)?;
        let mut p = Self::from_assembly(cfg, asm, factor, progress)?;
        if cfg.level == Level::Averaged && p.nd > 0 {
            // V4 from the level nonlinear on the same assembly (the point
            // counts of both levels are those of the in-plane fields)
            let mut c = cfg.clone();
            c.level = Level::Nonlinear;
            let nl = Self::from_assembly(&c, p.asm.clone(), factor, progress)?;
            let per = cost::averaged_evaluation(cfg);
            p.avg = Some(
                Averaged::build(&p, &nl, &mut |k| progress.add(per * k as f64))
                    .ok_or(AssemblyError::NonFiniteMatrices)?,
            );
        }
        Ok(p)
    }

    fn from_assembly(
        cfg: &Config,
        asm: Assembly,
        factor: usize,
        progress: &mut Progress,
    ) -> Result<Plate, AssemblyError> {
        let sizes = cost::Sizes::with_quadrature(cfg, factor);
        let level = cfg.level.base();
        let n3 = asm.n3;
        let nall = asm.nall();
        let nd = match level {
            Level::Rigid => 0,
            Level::Linear | Level::Stiffened | Level::Averaged | Level::Nonlinear => n3,
            Level::Full => nall,
        };
        let block = |m: &DMatrix<f64>| m.view((0, 0), (nd, nd)).into_owned();
        let md = block(&asm.m);
        let md = (&md + md.transpose()) * 0.5;
        let minv = if nd > 0 {
            let chol = md.clone().cholesky().ok_or(AssemblyError::MassNotPositiveDefinite)?;
            progress.add(stage::dynamic_blocks(&sizes));
            // M⁻¹ by solves on column blocks of I: each column's solve is
            // independent, so this is `chol.inverse()` bit for bit
            let mut minv = DMatrix::zeros(nd, nd);
            for (j0, w) in cost::column_blocks(nd) {
                let mut e = DMatrix::zeros(nd, w);
                for j in 0..w {
                    e[(j0 + j, j)] = 1.0;
                }
                chol.solve_mut(&mut e);
                minv.columns_mut(j0, w).copy_from(&e);
                progress.add(stage::inverse_block(&sizes, w));
            }
            minv
        } else {
            DMatrix::zeros(0, 0)
        };
        let mut kd = DMatrix::zeros(nd, nd);
        if nd > 0 {
            kd.view_mut((0, 0), (n3, n3)).copy_from(&asm.kb);
            if level == Level::Full {
                let kmm = asm.kmm.as_ref().unwrap();
                kd.view_mut((n3, n3), (nall - n3, nall - n3)).copy_from(kmm);
            }
        }
        let mut p = Plate {
            cfg: cfg.clone(),
            level,
            nd,
            gd: MatVec::new(block(&asm.g)),
            cd: MatVec::new(block(&asm.c)),
            fcd: asm.fc.rows(0, nd).into_owned(),
            fed: asm.fe.rows(0, nd).into_owned(),
            damp: MatVec::new(DMatrix::zeros(nd, nd)),
            has_damping: false,
            lin: None,
            red: None,
            fpairs: None,
            quad: None,
            avg: None,
            md,
            minv: MatVec::new(minv),
            kd: MatVec::new(kd),
            asm,
        };
        if matches!(level, Level::Linear | Level::Stiffened | Level::Full) && nd > 0 {
            let mi: &DMatrix<f64> = &p.minv;
            let (mut c, mut e) = ((*p.cd).clone(), (*p.gd).clone());
            if level == Level::Stiffened {
                c += &p.asm.kgc;
                e += &p.asm.kge;
            }
            let k = mul_progress(mi, &p.kd, &sizes, progress);
            let c = mul_progress(mi, &c, &sizes, progress);
            let e = mul_progress(mi, &e, &sizes, progress);
            let g = mul_progress(mi, &p.gd, &sizes, progress);
            p.lin = Some(LinearBlocks {
                k,
                c,
                e,
                g,
                d: DMatrix::zeros(nd, nd),
                bc: mi * &p.fcd,
                be: mi * &p.fed,
                has_g: p.gd.amax() > 0.0,
            });
        }
        if level == Level::Stiffened {
            p.red = Some(Reduced::project(&p.asm, None));
            progress.add(stage::reduced(&sizes));
        }
        if level == Level::Nonlinear && n3 > 0 {
            p.quad = Quadratic::build(&p, &sizes, progress);
            if let Some(q) = p.quad.as_ref().filter(|q| q.condensed.is_some()) {
                p.red = Some(Reduced::project(&p.asm, Some(&q.s)));
                progress.add(stage::reduced(&sizes));
            }
        }
        if level == Level::Full && n3 > 0 {
            p.fpairs = FullPairs::build(&p, &sizes, progress);
        }
        p.set_damping_progress(cfg.damping.alpha, cfg.damping.beta, &sizes, progress);
        if p.minv.iter().any(|v| !v.is_finite()) {
            return Err(AssemblyError::InverseMassNotFinite);
        }
        Ok(p)
    }

    /// Whether the level is linear in the state (exponential integrators apply).
    pub fn is_linear(&self) -> bool {
        self.has_linear_part() && self.avg.is_none()
    }

    /// Whether the level is linear apart from the averaged terms (the
    /// levels linear and stiffened, and the stiffened part of the level
    /// averaged): the M⁻¹-scaled blocks exist.
    pub fn has_linear_part(&self) -> bool {
        matches!(self.level, Level::Linear | Level::Stiffened) && self.lin.is_some()
    }

    /// The level averaged's terms (`None` at the other levels).
    pub(crate) fn averaged(&self) -> Option<&Averaged> {
        self.avg.as_ref()
    }

    /// Jacobian of y' = f(t, y), y = [q; q̇], from the linear parts:
    /// [[0, I], [−M⁻¹(K + ω² C + ω̇ E), −M⁻¹(2ω G + C_d)]]. Exact at the levels
    /// linear and stiffened; at the full level it omits the tangent of the
    /// von Kármán terms (the stiffness that matters, the membrane's K_mm,
    /// is linear), which a simplified Newton iteration tolerates. False where
    /// no linear blocks exist (rigid, nonlinear).
    pub fn linear_jacobian(&self, omega: f64, omega_dot: f64, jac: &mut DMatrix<f64>) -> bool {
        let Some(l) = &self.lin else { return false };
        jac.fill(0.0);
        Self::write_state_matrix(l, self.nd, omega, omega_dot, jac);
        true
    }

    /// The 2n × 2n block [[0, I], [−(K̂ + ω²Ĉ + ω̇Ê), −(2ωĜ + D̂)]] into the
    /// top-left corner of `m` (the rest untouched).
    fn write_state_matrix(l: &LinearBlocks, n: usize, omega: f64, omega_dot: f64, m: &mut DMatrix<f64>) {
        let w2 = omega * omega;
        for i in 0..n {
            m[(i, n + i)] = 1.0;
            for j in 0..n {
                m[(n + i, j)] = -(l.k[(i, j)] + w2 * l.c[(i, j)] + omega_dot * l.e[(i, j)]);
                m[(n + i, n + j)] = -(2.0 * omega * l.g[(i, j)] + l.d[(i, j)]);
            }
        }
    }

    /// The augmented matrix [[0, I, 0], [−(K̂ + ω²Ĉ + ω̇Ê), −(2ωĜ + D̂), −(ω² b̂_c + ω̇ b̂_e)], [0, 0, 0]]
    /// of the linear levels ((2n+1) × (2n+1)); false at the other levels.
    pub fn augmented_linear(&self, omega: f64, omega_dot: f64, m: &mut DMatrix<f64>) -> bool {
        if !self.has_linear_part() {
            return false;
        }
        let Some(l) = &self.lin else { return false };
        let n = self.nd;
        let w2 = omega * omega;
        m.fill(0.0);
        Self::write_state_matrix(l, n, omega, omega_dot, m);
        for i in 0..n {
            m[(n + i, 2 * n)] = -(w2 * l.bc[i] + omega_dot * l.be[i]);
        }
        true
    }

    /// The augmented matrix of the linear levels as Σ_k c_k B_k with
    /// c = (1, ω, ω², ω̇) (rad/s, rad²/s², rad/s²): B_0 holds I, −K̂, −D̂;
    /// B_1 = −2Ĝ (velocity block); B_2 = −Ĉ and −b̂_c; B_3 = −Ê and −b̂_e.
    /// Writes B_k for k < 4 and returns true at the linear levels.
    pub fn linear_term(&self, k: usize, m: &mut DMatrix<f64>) -> bool {
        let (true, Some(l)) = (self.has_linear_part(), &self.lin) else { return false };
        let n = self.nd;
        m.fill(0.0);
        for i in 0..n {
            for j in 0..n {
                match k {
                    0 => {
                        m[(n + i, j)] = -l.k[(i, j)];
                        m[(n + i, n + j)] = -l.d[(i, j)];
                    }
                    1 => m[(n + i, n + j)] = -2.0 * l.g[(i, j)],
                    2 => m[(n + i, j)] = -l.c[(i, j)],
                    3 => m[(n + i, j)] = -l.e[(i, j)],
                    _ => return false,
                }
            }
            match k {
                0 => m[(i, n + i)] = 1.0,
                2 => m[(n + i, 2 * n)] = -l.bc[i],
                3 => m[(n + i, 2 * n)] = -l.be[i],
                _ => {}
            }
        }
        true
    }

    /// Rayleigh damping C_d = α M + β K (α in 1/s, β in s).
    pub fn set_damping(&mut self, alpha: f64, beta: f64) {
        let sizes = cost::Sizes::new(&self.cfg);
        self.set_damping_progress(alpha, beta, &sizes, &mut Progress::none());
    }

    fn set_damping_progress(&mut self, alpha: f64, beta: f64, sizes: &cost::Sizes, progress: &mut Progress) {
        self.cfg.damping.alpha = alpha;
        self.cfg.damping.beta = beta;
        self.has_damping = alpha != 0.0 || beta != 0.0;
        self.damp =
            MatVec::new(DMatrix::from_fn(self.nd, self.nd, |i, j| alpha * self.md[(i, j)] + beta * self.kd[(i, j)]));
        progress.add(stage::damping(sizes));
        if let Some(l) = self.lin.as_mut() {
            l.d = mul_progress(&self.minv, &self.damp, sizes, progress);
        }
    }

    /// The Rayleigh coefficients in force (α in 1/s, β in s).
    pub fn damping(&self) -> (f64, f64) {
        (self.cfg.damping.alpha, self.cfg.damping.beta)
    }

    /// Heap bytes of every matrix and vector the model holds (the assembly's
    /// included; labels and the configuration excluded): what
    /// [`cost::Estimate::retained_bytes`] estimates.
    pub fn heap_bytes(&self) -> usize {
        use assembly::{mat_bytes, vec_bytes};
        let ops = [&self.minv, &self.gd, &self.cd, &self.kd, &self.damp];
        let mut b = self.asm.heap_bytes() + mat_bytes(&self.md) + ops.iter().map(|m| m.heap_bytes()).sum::<usize>();
        b += vec_bytes(&self.fcd) + vec_bytes(&self.fed);
        if let Some(l) = &self.lin {
            b += [&l.k, &l.c, &l.e, &l.g, &l.d].iter().map(|m| mat_bytes(m)).sum::<usize>();
            b += vec_bytes(&l.bc) + vec_bytes(&l.be);
        }
        if let Some(r) = &self.red {
            b += mat_bytes(&r.c) + mat_bytes(&r.g) + mat_bytes(&r.k2) + vec_bytes(&r.fc) + vec_bytes(&r.fe);
        }
        if let Some(q) = &self.quad {
            b += q.r.heap_bytes() + q.s.heap_bytes() + q.pairs.len() * std::mem::size_of::<(usize, usize)>();
            if let Some(rd) = &q.condensed {
                b += rd.h.heap_bytes() + vec_bytes(&rd.bc) + vec_bytes(&rd.be);
            }
        }
        if let Some(f) = &self.fpairs {
            b += f.r.heap_bytes()
                + f.g.heap_bytes()
                + f.kmm.heap_bytes()
                + f.pairs.len() * std::mem::size_of::<(usize, usize)>();
        }
        b
    }

    pub fn scratch(&self) -> Scratch {
        let np = self.asm.pts.len();
        let nm = self.asm.n1 + self.asm.n2;
        // all fields, or the reduced coordinates where longer
        let nz = self.asm.nall().max(self.red.as_ref().map_or(0, |r| r.fc.len()));
        let npairs =
            self.quad.as_ref().map(|q| q.pairs.len()).or(self.fpairs.as_ref().map(|f| f.pairs.len())).unwrap_or(0);
        Scratch {
            wx: vec![0.0; np],
            wy: vec![0.0; np],
            ex: vec![0.0; np],
            ey: vec![0.0; np],
            gm: vec![0.0; np],
            tx: vec![0.0; np],
            ty: vec![0.0; np],
            txy: vec![0.0; np],
            qm: DVector::zeros(nm),
            fm: DVector::zeros(nm),
            f3: DVector::zeros(self.asm.n3),
            force: DVector::zeros(self.nd),
            ux: vec![0.0; np],
            uy: vec![0.0; np],
            qa: DVector::zeros(nz),
            qda: DVector::zeros(nz),
            qdda: DVector::zeros(nz),
            ta: DVector::zeros(nz),
            qdd: vec![0.0; self.nd],
            pc: DVector::zeros(npairs),
            pt: DVector::zeros(npairs),
            qdd_hub: vec![0.0; self.nd],
            avg: AvgScratch::new(self.avg.as_ref().map_or(0, |a| a.len())),
        }
    }

    /// Labels of the modal coordinates q in order (see module docs).
    pub fn labels(&self) -> Vec<String> {
        let a = &self.asm;
        let mut l: Vec<String> = a.labels3.iter().map(|s| format!("w3{s}")).collect();
        if self.level == Level::Full {
            l.extend(a.labels1.iter().map(|s| format!("w1{s}")));
            l.extend(a.labels2.iter().map(|s| format!("w2{s}")));
        }
        l.truncate(self.nd);
        l
    }

    /// Largest magnitude of each dynamic dof's basis function over the
    /// quadrature points (dimensionless), in the order of q.
    pub fn basis_peaks(&self) -> Vec<f64> {
        let a = &self.asm;
        let col_max = |m: &DMatrix<f64>| (0..m.ncols()).map(|j| m.column(j).amax()).collect::<Vec<f64>>();
        let mut p = col_max(&a.t3.v);
        if self.level == Level::Full {
            for t in [&a.t1, &a.t2].into_iter().flatten() {
                p.extend(col_max(&t.v));
            }
        }
        p.truncate(self.nd);
        p
    }

    /// Mass matrix over the dynamic dofs (kg).
    pub fn mass(&self) -> &DMatrix<f64> {
        &self.md
    }

    /// w3,x and w3,y at the points from q3 (into s.wx, s.wy).
    fn slopes(&self, q3: &[f64], s: &mut Scratch) {
        let t3 = &self.asm.t3;
        let n3 = self.asm.n3;
        let q = DVectorView::from_slice(q3, n3);
        DVectorViewMut::from_slice(&mut s.wx, t3.dx.nrows()).gemv(1.0, &t3.dx, &q, 0.0);
        DVectorViewMut::from_slice(&mut s.wy, t3.dy.nrows()).gemv(1.0, &t3.dy, &q, 0.0);
    }

    /// Membrane generalized force −… : out = ∫ Bᵀ N over [q1|q2] from the
    /// resultants in s.tx, s.ty, s.txy (already weighted by the point weights).
    fn membrane_force(&self, s_tx: &[f64], s_ty: &[f64], s_txy: &[f64], out: &mut DVector<f64>) {
        let (t1, t2) = (self.asm.t1.as_ref().unwrap(), self.asm.t2.as_ref().unwrap());
        let (n1, n2) = (self.asm.n1, self.asm.n2);
        let np = s_tx.len();
        let tx = DVectorView::from_slice(s_tx, np);
        let ty = DVectorView::from_slice(s_ty, np);
        let txy = DVectorView::from_slice(s_txy, np);
        {
            let mut o1 = out.rows_mut(0, n1);
            o1.gemv_tr(1.0, &t1.dx, &tx, 0.0);
            o1.gemv_tr(1.0, &t1.dy, &txy, 1.0);
        }
        let mut o2 = out.rows_mut(n1, n2);
        o2.gemv_tr(1.0, &t2.dy, &ty, 0.0);
        o2.gemv_tr(1.0, &t2.dx, &txy, 1.0);
    }

    /// Linear membrane strains of qm at the points, added to s.ex, s.ey, s.gm.
    fn add_membrane_strain(&self, qm: &DVector<f64>, s_ex: &mut [f64], s_ey: &mut [f64], s_gm: &mut [f64]) {
        let (t1, t2) = (self.asm.t1.as_ref().unwrap(), self.asm.t2.as_ref().unwrap());
        let (n1, n2) = (self.asm.n1, self.asm.n2);
        let np = s_ex.len();
        let q1 = qm.rows(0, n1);
        let q2 = qm.rows(n1, n2);
        DVectorViewMut::from_slice(s_ex, np).gemv(1.0, &t1.dx, &q1, 1.0);
        DVectorViewMut::from_slice(s_ey, np).gemv(1.0, &t2.dy, &q2, 1.0);
        let mut g = DVectorViewMut::from_slice(s_gm, np);
        g.gemv(1.0, &t1.dy, &q1, 1.0);
        g.gemv(1.0, &t2.dx, &q2, 1.0);
    }

    /// Nonlinear strains ½w,x², ½w,y², w,x w,y at the points (from s.wx, s.wy)
    /// into s.ex, s.ey, s.gm.
    fn nonlinear_strain(s: &mut Scratch) {
        for p in 0..s.wx.len() {
            let (a, b) = (s.wx[p], s.wy[p]);
            s.ex[p] = 0.5 * a * a;
            s.ey[p] = 0.5 * b * b;
            s.gm[p] = a * b;
        }
    }

    /// Weighted resultants w_p·N from the strains in s.ex, s.ey, s.gm into
    /// s.tx, s.ty, s.txy.
    fn weighted_resultants(&self, s: &mut Scratch) {
        let w = &self.asm.pts.w;
        for p in 0..w.len() {
            let (nx, ny, nxy) = self.asm.k.resultants(s.ex[p], s.ey[p], s.gm[p]);
            s.tx[p] = w[p] * nx;
            s.ty[p] = w[p] * ny;
            s.txy[p] = w[p] * nxy;
        }
    }

    /// Transverse force of the membrane resultants on the bending field:
    /// f3 = ∫ [N_x w,x Φ,x + N_y w,y Φ,y + N_xy (w,x Φ,y + w,y Φ,x)], from
    /// s.tx.. (weighted) and s.wx, s.wy. Overwrites s.ex, s.ey as work space.
    fn transverse_membrane_force(&self, s: &mut Scratch) {
        let t3 = &self.asm.t3;
        for p in 0..s.wx.len() {
            let (a, b) = (s.wx[p], s.wy[p]);
            s.ex[p] = s.tx[p] * a + s.txy[p] * b;
            s.ey[p] = s.ty[p] * b + s.txy[p] * a;
        }
        let np = s.wx.len();
        s.f3.gemv_tr(1.0, &t3.dx, &DVectorView::from_slice(&s.ex, np), 0.0);
        s.f3.gemv_tr(1.0, &t3.dy, &DVectorView::from_slice(&s.ey, np), 1.0);
    }

    /// Condensed in-plane solution of the `nonlinear` level into s.qm:
    /// K_mm q_m = −ω² f_c,m − ω̇ f_e,m − ∫ Bᵀ C ε_nl(q3). Leaves the total
    /// strains (linear + nonlinear) in s.ex, s.ey, s.gm and the slopes in
    /// s.wx, s.wy.
    pub fn condense(&self, q3: &[f64], omega: f64, omega_dot: f64, s: &mut Scratch) {
        self.slopes(q3, s);
        Self::nonlinear_strain(s);
        self.weighted_resultants(s);
        self.membrane_force(&s.tx, &s.ty, &s.txy, &mut s.qm);
        self.asm.kmm_chol.as_ref().unwrap().solve_mut(&mut s.qm);
        s.qm.neg_mut();
        s.qm.axpy(omega * omega, &self.asm.a_c, 1.0);
        s.qm.axpy(omega_dot, &self.asm.a_e, 1.0);
        self.add_membrane_strain(&s.qm, &mut s.ex, &mut s.ey, &mut s.gm);
    }

    /// Tangent of [`Plate::accel`] at the linear levels (linear, stiffened:
    /// `q̈ = −(K̂ + ω²Ĉ + ω̇Ê) q − (2ωĜ + D̂) q̇ − ω² b̂_c − ω̇ b̂_e`),
    /// analytically: `out = ∂q̈/∂q dq + ∂q̈/∂q̇ dqd + ∂q̈/∂ω dω + ∂q̈/∂ω̇ dω̇` with
    /// ∂q̈/∂q = −(K̂ + ω²Ĉ + ω̇Ê) (1/s²), ∂q̈/∂q̇ = −(2ωĜ + D̂) (1/s),
    /// ∂q̈/∂ω = −2ω (Ĉ q + b̂_c) − 2Ĝ q̇ (m/s² per rad/s) and
    /// ∂q̈/∂ω̇ = −(Ê q + b̂_e) (m/s² per rad/s²). Returns false (and leaves
    /// `out` untouched) at the other levels. No heap allocation.
    pub fn accel_tangent(
        &self,
        q: &[f64],
        qd: &[f64],
        omega: f64,
        omega_dot: f64,
        (dq, dqd, domega, domega_dot): (&[f64], &[f64], f64, f64),
        out: &mut [f64],
    ) -> bool {
        let (true, Some(l)) = (self.is_linear(), &self.lin) else { return false };
        let nd = self.nd;
        let qv = DVectorView::from_slice(q, nd);
        let qdv = DVectorView::from_slice(qd, nd);
        let dqv = DVectorView::from_slice(dq, nd);
        let dqdv = DVectorView::from_slice(dqd, nd);
        let mut a = DVectorViewMut::from_slice(out, nd);
        a.gemv(-1.0, &l.k, &dqv, 0.0);
        a.gemv(-omega * omega, &l.c, &dqv, 1.0);
        a.gemv(-omega_dot, &l.e, &dqv, 1.0);
        a.gemv(-2.0 * omega * domega, &l.c, &qv, 1.0);
        a.axpy(-2.0 * omega * domega, &l.bc, 1.0);
        a.gemv(-domega_dot, &l.e, &qv, 1.0);
        a.axpy(-domega_dot, &l.be, 1.0);
        if l.has_g {
            a.gemv(-2.0 * omega, &l.g, &dqdv, 1.0);
            a.gemv(-2.0 * domega, &l.g, &qdv, 1.0);
        }
        if self.has_damping {
            a.gemv(-1.0, &l.d, &dqdv, 1.0);
        }
        true
    }

    /// Generalized accelerations q̈ at (q, q̇) for hub rates (ω, ω̇): the
    /// first nd entries of each slice (longer slices are allowed; the rest
    /// of `qdd` is left alone). No heap allocation.
    pub fn accel(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut Scratch, qdd: &mut [f64]) {
        let nd = self.nd;
        if nd == 0 {
            return;
        }
        // q and q̇ are their slices' first nd entries (callers may pass more)
        let (q, qd) = (&q[..nd], &qd[..nd]);
        if self.has_linear_part() {
            self.accel_linear_part(q, qd, omega, omega_dot, qdd);
            if let Some(a) = &self.avg {
                a.add_accel(q, qd, omega, omega_dot, &mut s.avg, qdd);
            }
            return;
        }
        self.generalized_force(q, qd, omega, omega_dot, s, true);
        self.minv.gemv(&mut qdd[..nd], 1.0, s.force.as_slice(), 0.0);
    }

    /// q̈ of the linear part alone ([`Plate::has_linear_part`]: at the
    /// level averaged the stiffened level, without the averaged terms);
    /// nothing written elsewhere. No heap allocation.
    pub fn accel_linear_part(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, qdd: &mut [f64]) {
        let nd = self.nd;
        let w2 = omega * omega;
        let (q, qd) = (&q[..nd], &qd[..nd]);
        let qv = DVectorView::from_slice(q, nd);
        let qdv = DVectorView::from_slice(qd, nd);
        if let (true, Some(l)) = (self.has_linear_part(), &self.lin) {
            // linear levels: everything premultiplied by M⁻¹
            let mut a = DVectorViewMut::from_slice(&mut qdd[..nd], nd);
            a.gemv(-1.0, &l.k, &qv, 0.0);
            a.gemv(-w2, &l.c, &qv, 1.0);
            a.axpy(-w2, &l.bc, 1.0);
            if omega_dot != 0.0 {
                a.gemv(-omega_dot, &l.e, &qv, 1.0);
                a.axpy(-omega_dot, &l.be, 1.0);
            }
            if omega != 0.0 && l.has_g {
                a.gemv(-2.0 * omega, &l.g, &qdv, 1.0);
            }
            if self.has_damping {
                a.gemv(-1.0, &l.d, &qdv, 1.0);
            }
        }
    }

    /// The remainder F = M q̈ + K q + D q̇ of the second-order form
    /// M q̈ + D q̇ + K q = F ([`Plate::second_order`], D the Rayleigh damping
    /// α M + β K of [`Plate::damping`]) at (q, q̇) for hub rates (ω, ω̇), into
    /// the first nd entries of `out` (N, generalized): every force but the
    /// stiffness K q, which is not computed (at the level full through the
    /// pair operators: neither K_b q3 nor K_mm q_m), and the damping. No heap
    /// allocation.
    pub fn remainder_force(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut Scratch, out: &mut [f64]) {
        let nd = self.nd;
        if nd == 0 {
            return;
        }
        if self.has_linear_part() {
            // the linear blocks carry M⁻¹: M q̈ + K q from q̈ (the averaged
            // terms included)
            let mut qdd = std::mem::take(&mut s.qdd);
            self.accel(q, qd, omega, omega_dot, s, &mut qdd);
            let mut o = DVectorViewMut::from_slice(&mut out[..nd], nd);
            o.gemv(1.0, &self.md, &DVectorView::from_slice(&qdd[..nd], nd), 0.0);
            self.kd.gemv(&mut out[..nd], 1.0, &q[..nd], 1.0);
            if self.has_damping {
                self.damp.gemv(&mut out[..nd], 1.0, &qd[..nd], 1.0);
            }
            s.qdd = qdd;
            return;
        }
        self.generalized_force(&q[..nd], &qd[..nd], omega, omega_dot, s, false);
        out[..nd].copy_from_slice(s.force.as_slice());
    }

    /// The generalized force M q̈ of the levels that are not linear into
    /// s.force (q, q̇ of length nd); without the stiffness −K q
    /// ([`Plate::second_order`]'s K) and the damping −D q̇ unless `with_k`.
    fn generalized_force(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut Scratch, with_k: bool) {
        let nd = self.nd;
        let n3 = self.asm.n3;
        let w2 = omega * omega;
        let qv = DVectorView::from_slice(q, nd);
        // force = −K q − ω² (C q + f_c) − ω̇ (f_e + E q) − 2ω G q̇ − C_d q̇
        let f = &mut s.force;
        if !with_k {
            f.fill(0.0);
        } else if self.level == Level::Full {
            // membrane stiffness comes from the membrane force below
            f.fill(0.0);
            f.rows_mut(0, n3).gemv(-1.0, &self.asm.kb, &qv.rows(0, n3), 0.0);
        } else {
            self.kd.gemv(f.as_mut_slice(), -1.0, q, 0.0);
        }
        self.cd.gemv(f.as_mut_slice(), -w2, q, 1.0);
        f.axpy(-w2, &self.fcd, 1.0);
        if omega_dot != 0.0 {
            f.axpy(-omega_dot, &self.fed, 1.0);
            self.gd.gemv(f.as_mut_slice(), -omega_dot, q, 1.0);
        }
        if omega != 0.0 {
            self.gd.gemv(f.as_mut_slice(), -2.0 * omega, qd, 1.0);
        }
        if self.has_damping && with_k {
            self.damp.gemv(f.as_mut_slice(), -1.0, qd, 1.0);
        }
        match self.level {
            Level::Rigid | Level::Linear => {}
            Level::Stiffened | Level::Averaged => {
                let mut f3 = s.force.rows_mut(0, n3);
                f3.gemv(-w2, &self.asm.kgc, &qv, 1.0);
                if omega_dot != 0.0 {
                    f3.gemv(-omega_dot, &self.asm.kge, &qv, 1.0);
                }
            }
            Level::Nonlinear => {
                if let Some(qd) = &self.quad {
                    self.quadratic_membrane_force(qd, &q[..n3], omega, omega_dot, s);
                } else {
                    self.condense(&q[..n3], omega, omega_dot, s);
                    self.weighted_resultants(s);
                    self.transverse_membrane_force(s);
                }
                s.force.rows_mut(0, n3).axpy(-1.0, &s.f3, 1.0);
            }
            Level::Full if self.fpairs.is_some() => {
                let nm = nd - n3;
                self.full_pairs_membrane_force(self.fpairs.as_ref().unwrap(), &q[..n3], &q[n3..], s, with_k);
                s.force.rows_mut(n3, nm).axpy(-1.0, &s.fm, 1.0);
                s.force.rows_mut(0, n3).axpy(-1.0, &s.f3, 1.0);
            }
            Level::Full => {
                let nm = nd - n3;
                self.slopes(&q[..n3], s);
                Self::nonlinear_strain(s);
                s.qm.copy_from_slice(&q[n3..]);
                self.add_membrane_strain(&s.qm, &mut s.ex, &mut s.ey, &mut s.gm);
                self.weighted_resultants(s);
                // in-plane rows: −∫BᵀN (all of ∂U_m/∂q_m, linear part included)
                self.membrane_force(&s.tx, &s.ty, &s.txy, &mut s.fm);
                if !with_k {
                    // K_mm q_m is part of the point evaluation: taken back out
                    s.fm.gemv(-1.0, self.asm.kmm.as_ref().unwrap(), &s.qm, 1.0);
                }
                s.force.rows_mut(n3, nm).axpy(-1.0, &s.fm, 1.0);
                self.transverse_membrane_force(s);
                s.force.rows_mut(0, n3).axpy(-1.0, &s.f3, 1.0);
            }
        }
    }

    /// With `initial.membrane = "equilibrium"` at the level full: the
    /// in-plane parts of (q, q̇) replaced by the membrane's static balance
    /// for the transverse q3, q̇3 and the hub rates (ω, ω̇), plus the parts
    /// given (deviations). The in-plane rows of the generalized force are
    /// linear in q_m, f_m = f_m0(q3, q̇3, ω, ω̇) − J q_m with
    /// J = K_mm + ω² C_mm + ω̇ E_mm (N/m), so q_m* = J⁻¹ f_m0 (m); its rate
    /// q̇_m* = J⁻¹ (ḟ_m0 − J̇ q_m*) follows q̇3 and d(ω²)/dt = 2ωω̇ (central
    /// differences, exact for f_m0 quadratic in q3 and linear in ω²; the
    /// terms in ω̈ and q̈3, through ω̇ and the Coriolis force of q̇3, are
    /// dropped). Otherwise nothing changes. False if J is singular or the
    /// balance not finite (the state is then left alone).
    pub fn membrane_at_equilibrium(&self, q: &mut [f64], qd: &mut [f64], omega: f64, omega_dot: f64) -> bool {
        if self.level != Level::Full || self.cfg.initial.membrane != crate::config::Membrane::Equilibrium {
            return true;
        }
        let (nd, n3) = (self.nd, self.asm.n3);
        let nm = nd - n3;
        let mut s = self.scratch();
        let w2 = omega * omega;
        // f_m0 at (q3, q̇3; q_m = q̇_m = 0) for (q3, ω²)
        let mut f_m0 = |q3: &[f64], qd3: &[f64], w2: f64| -> DVector<f64> {
            let (mut qq, mut qqd) = (vec![0.0; nd], vec![0.0; nd]);
            qq[..n3].copy_from_slice(q3);
            qqd[..n3].copy_from_slice(qd3);
            self.generalized_force(&qq, &qqd, w2.max(0.0).sqrt() * omega.signum(), omega_dot, &mut s, true);
            s.force.rows(n3, nm).into_owned()
        };
        let block = |m: &DMatrix<f64>| m.view((n3, n3), (nm, nm)).into_owned();
        let (kmm, cmm, emm) = (block(&self.kd), block(&self.cd), block(&self.gd));
        let j = &kmm + &cmm * w2 + &emm * omega_dot;
        let Some(lu) = Some(j.clone().lu()).filter(|lu| lu.is_invertible()) else { return false };
        let (q3, qd3) = (q[..n3].to_vec(), qd[..n3].to_vec());
        let f0 = f_m0(&q3, &qd3, w2);
        let Some(qm) = lu.solve(&f0) else { return false };
        // ḟ_m0 along (q̇3, 2ωω̇) by central differences of step 1e-3 times
        // that direction (exact: f_m0 is quadratic in q3, linear in ω²)
        let eps = 1e-3;
        let (qp, qm_): (Vec<f64>, Vec<f64>) = q3.iter().zip(&qd3).map(|(a, b)| (a + eps * b, a - eps * b)).unzip();
        let dw2 = 2.0 * omega * omega_dot;
        let fdot = (f_m0(&qp, &qd3, w2 + eps * dw2) - f_m0(&qm_, &qd3, w2 - eps * dw2)) / (2.0 * eps);
        let jdot_q = &cmm * (&qm * dw2);
        let Some(qdm) = lu.solve(&(fdot - jdot_q)) else { return false };
        if !qm.iter().chain(qdm.iter()).all(|v| v.is_finite()) {
            return false;
        }
        for i in 0..nm {
            q[n3 + i] += qm[i];
            qd[n3 + i] += qdm[i];
        }
        true
    }

    /// The model's state for a physical start (q, q̇) at the hub rates
    /// (ω, ω̇), in place: `initial.membrane` ([`Plate::membrane_at_equilibrium`]),
    /// and at the level averaged the state whose outputs, which carry the
    /// waveform the phase average drops, start at (q, q̇) (to first order
    /// in the waveform; `Averaged::start`). False (state unchanged) if the
    /// membrane's balance is singular or the state not finite.
    pub fn start_state(&self, q: &mut [f64], qd: &mut [f64], omega: f64, omega_dot: f64) -> bool {
        if !self.membrane_at_equilibrium(q, qd, omega, omega_dot) {
            return false;
        }
        if let Some(av) = &self.avg {
            let (mut q2, mut qd2) = (q.to_vec(), qd.to_vec());
            av.start(&mut q2, &mut qd2, &mut AvgScratch::new(av.len()));
            if !q2.iter().chain(&qd2).all(|v| v.is_finite()) {
                return false;
            }
            q.copy_from_slice(&q2);
            qd.copy_from_slice(&qd2);
        }
        true
    }

    /// (M, K) of the dynamic coordinates, for the second-order form
    /// M q̈ + K q = F (K: bending, and at the level full the membrane's
    /// K_mm; every other term, the condensed membrane included, is in F).
    pub fn second_order(&self) -> (&DMatrix<f64>, &DMatrix<f64>) {
        (&self.md, &self.kd)
    }
}

#[cfg(test)]
mod tests;

/// `a · b` (nd × nd each) in column blocks of b ([`cost::column_blocks`]),
/// reporting each: every block is a dense product of more than 5 columns
/// (the `matrixmultiply` kernel of the whole product), so the result is
/// `a * b` bit for bit.
fn mul_progress(a: &DMatrix<f64>, b: &DMatrix<f64>, sizes: &cost::Sizes, progress: &mut Progress) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(a.nrows(), b.ncols());
    for (j0, w) in cost::column_blocks(b.ncols()) {
        out.columns_mut(j0, w).copy_from(&(a * b.columns(j0, w)));
        progress.add(stage::product_block(sizes, w));
    }
    out
}

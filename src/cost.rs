//! What a configuration costs before anything is assembled: the sizes that
//! assembly and the equations of motion loop over, the operations and the
//! memory they take, the cost of one right-hand side and, for the explicit
//! integrators, the step-size bound set by the fastest frequency.
//!
//! Operations are counted from the loops of `model/assembly.rs` and
//! `model/mod.rs` in two classes, because they run at very different speeds:
//!
//! - `dense`: floating-point operations inside dense matrix–matrix products
//!   and factorisations (nalgebra's `gemm` through `matrixmultiply`,
//!   Cholesky): 2·m·k·n for an m × k by k × n product, n³/3 for a Cholesky
//!   factorisation, 2n² per column of a triangular solve pair;
//! - `other`: matrix–vector products (2 per matrix entry), element-wise
//!   loops, copies and zeroing (1 per element), basis evaluations.
//!
//! Seconds are `dense · SECONDS_PER_DENSE_FLOP + other · SECONDS_PER_OTHER_OP`;
//! both constants were fitted once on this project's 2-core machine by
//! `cargo run --release --example cost_calibration` (its table, with the
//! measured and estimated assembly times of the configurations it fits, is
//! `docs/bench/cost.md`). They are estimates for budgets and progress, not
//! measurements: a loaded or faster machine differs by its own factor.
//!
//! Memory counts the f64 entries of every matrix and vector the assembled
//! [`Plate`](crate::model::Plate) holds ([`Estimate::retained_bytes`], what
//! [`Plate::heap_bytes`](crate::model::Plate::heap_bytes) counts on a real
//! one) and the largest set alive at once during assembly
//! ([`Estimate::peak_bytes`]), phase by phase as the code allocates them.
//!
//! [`check`] is the one entry point for the layers above (the CLI, the FMU
//! adapter): it validates, refuses configurations over the hard budget and
//! returns a warning over the soft one.

use crate::basis::BasisShapes;
use crate::config::{Config, ConfigError, Level, Method};

/// Seconds per floating-point operation in dense matrix–matrix products
/// (fitted by `examples/cost_calibration.rs`, `docs/bench/cost.md`).
pub const SECONDS_PER_DENSE_FLOP: f64 = 9.5e-11;
/// Seconds per operation of the other class (matrix–vector products,
/// element-wise loops; same fit).
pub const SECONDS_PER_OTHER_OP: f64 = 4.0e-10;

/// Refused: estimated assembly time above this (s). Five minutes of one
/// core keep an FMU's instantiation and a `plate` command bounded; it
/// refuses the three configurations measured in issue 8 (stiffened 20 × 20,
/// full 20 × 20, full with 80 × 80 in-plane modes).
pub const HARD_ASSEMBLY_S: f64 = 300.0;
/// Refused: estimated peak memory above this (bytes, 8 GiB).
pub const HARD_MEMORY_BYTES: f64 = 8.0 * 1024.0 * 1024.0 * 1024.0;
/// Warned: estimated assembly time above this (s).
pub const SOFT_ASSEMBLY_S: f64 = 10.0;
/// Warned: estimated peak memory above this (bytes, 1 GiB).
pub const SOFT_MEMORY_BYTES: f64 = 1024.0 * 1024.0 * 1024.0;

/// The step DOP853 keeps where its stability limits it, h·ω_max (ω_max the
/// fastest mode, rad/s): the mean over accepted and rejected steps on the
/// paper's plate at the linear level, 3 × 3 modes, constant hub speed,
/// rtol 1e-3 and 1e-6 (`tests/cost_model.rs` measures it: 3.3–4.3).
pub const DOP853_STABILITY: f64 = 4.0;
/// The same for DOPRI5 (measured 1.1–1.2).
pub const DOPRI5_STABILITY: f64 = 1.2;

/// Operations per step and mode of the exponential Runge–Kutta method
/// besides its right-hand sides and products with Φ (`integrators::exprk`):
/// the two exponentials and eleven φ-terms of the stages (≈ 60), the
/// remainder's cubic and quartic through the previous steps (≈ 60, ten
/// divisions among them), the three parts of the estimate and their
/// weighted norms (≈ 80).
pub const EXPRK_STEP_OPS: f64 = 200.0;

/// Operations in the two classes of the module documentation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Work {
    pub dense: f64,
    pub other: f64,
}

impl Work {
    pub fn dense(flops: f64) -> Work {
        Work { dense: flops, other: 0.0 }
    }
    pub fn other(ops: f64) -> Work {
        Work { dense: 0.0, other: ops }
    }
    /// Estimated seconds on the calibration machine.
    pub fn seconds(self) -> f64 {
        self.dense * SECONDS_PER_DENSE_FLOP + self.other * SECONDS_PER_OTHER_OP
    }
    /// All operations, both classes.
    pub fn total(self) -> f64 {
        self.dense + self.other
    }
}

impl std::ops::Add for Work {
    type Output = Work;
    fn add(self, o: Work) -> Work {
        Work { dense: self.dense + o.dense, other: self.other + o.other }
    }
}

impl std::ops::AddAssign for Work {
    fn add_assign(&mut self, o: Work) {
        *self = *self + o;
    }
}

impl std::ops::Mul<f64> for Work {
    type Output = Work;
    fn mul(self, k: f64) -> Work {
        Work { dense: self.dense * k, other: self.other * k }
    }
}

/// The sizes assembly and the equations of motion loop over.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sizes {
    pub level: Level,
    /// Transverse and in-plane basis functions (n1 = n2 = 0 where the level
    /// has no in-plane field).
    pub n3: usize,
    pub n1: usize,
    pub n2: usize,
    /// All fields, n3 + n1 + n2.
    pub nall: usize,
    /// Dynamic degrees of freedom (length of q).
    pub nd: usize,
    /// Quadrature points per direction and in all.
    pub nx: usize,
    pub ny: usize,
    pub points: usize,
    /// Rows of the inertia tables (points, twice with rotary inertia).
    pub rows: usize,
    /// Whether the level has in-plane fields (stiffened, nonlinear, full).
    pub has_inplane: bool,
    /// Pairs q_i q_j of the precomputed membrane operators of the nonlinear
    /// and full levels (0 where they are not used).
    pub pairs: usize,
    /// Whether those operators include the whole condensed membrane on the
    /// pairs, and the outputs its projection (`model::condensed_pays`).
    pub condensed: bool,
    /// LegInt-type 1-D functions (normalised by a 4001-point search) and the
    /// sum of their degrees.
    legint: usize,
    legint_degrees: usize,
}

impl Sizes {
    pub fn new(cfg: &Config) -> Sizes {
        Self::with_quadrature(cfg, 1)
    }

    /// With the quadrature point counts multiplied by `factor` (as
    /// [`Plate::with_quadrature`](crate::model::Plate::with_quadrature)).
    pub fn with_quadrature(cfg: &Config, factor: usize) -> Sizes {
        let sh = BasisShapes::new(cfg);
        let level = cfg.level.base();
        let has_inplane = matches!(level, Level::Stiffened | Level::Nonlinear | Level::Full);
        let (nx, ny) = crate::model::assembly::point_counts(&sh, has_inplane, factor);
        let n3 = sh.w3.len();
        let (n1, n2) = if has_inplane { (sh.w1.len(), sh.w2.len()) } else { (0, 0) };
        let nall = n3 + n1 + n2;
        let nd = match level {
            Level::Rigid => 0,
            Level::Linear | Level::Stiffened | Level::Averaged | Level::Nonlinear => n3,
            Level::Full => nall,
        };
        let points = nx * ny;
        let rows = if cfg.rotary_inertia { 2 * points } else { points };
        let pairs = match level {
            Level::Nonlinear if n3 > 0 && crate::model::quadratic_pays(n3, n1 + n2, points) => n3 * (n3 + 1) / 2,
            Level::Full if crate::model::full_pairs_pay(n3, n1 + n2, points) => n3 * (n3 + 1) / 2,
            _ => 0,
        };
        let condensed = level == Level::Nonlinear && pairs > 0 && crate::model::condensed_pays(n3, n1 + n2, points);
        let mut legint = 0;
        let mut legint_degrees = 0;
        let fields: &[&crate::basis::FieldShapes] = if has_inplane { &[&sh.w3, &sh.w1, &sh.w2] } else { &[&sh.w3] };
        for f in fields {
            for s in f.x.iter().chain(&f.y) {
                if matches!(s, crate::basis::Shape::LegInt1(_) | crate::basis::Shape::LegInt2(_)) {
                    legint += 1;
                    legint_degrees += s.degree();
                }
            }
        }
        // the in-plane bases are built (and their LegInt functions
        // normalised) at every level, used or not
        if !has_inplane {
            for f in [&sh.w1, &sh.w2] {
                for s in f.x.iter().chain(&f.y) {
                    if matches!(s, crate::basis::Shape::LegInt1(_) | crate::basis::Shape::LegInt2(_)) {
                        legint += 1;
                        legint_degrees += s.degree();
                    }
                }
            }
        }
        Sizes {
            level,
            n3,
            n1,
            n2,
            nall,
            nd,
            nx,
            ny,
            points,
            rows,
            has_inplane,
            pairs,
            condensed,
            legint,
            legint_degrees,
        }
    }

    fn nm(&self) -> usize {
        self.n1 + self.n2
    }
}

/// Per-stage operation counts, shared by the estimate and the progress
/// reports of assembly (so that a finished assembly reports 1).
pub(crate) mod stage {
    use super::{Sizes, Work};

    fn f(x: usize) -> f64 {
        x as f64
    }

    /// The bases: normalising every LegInt function on 4001 points, each
    /// evaluation a Legendre recurrence of its degree + 3 terms.
    pub fn bases(s: &Sizes) -> Work {
        Work::other(4001.0 * 12.0 * (f(s.legint_degrees) + 4.0 * f(s.legint)))
    }

    /// Gauss rules, point lists and the basis tables at the points (6
    /// tables of the transverse field, 3 of each in-plane field, one basis
    /// product per entry), with the 1-D evaluations.
    pub fn tables(s: &Sizes) -> Work {
        let p = f(s.points);
        let gauss = 10.0 * (f(s.nx * s.nx) + f(s.ny * s.ny));
        Work::other(gauss + 4.0 * p + 2.0 * 6.0 * p * f(s.n3) + 2.0 * 3.0 * p * f(s.n1 + s.n2))
    }

    /// The inertia tables Φ (3 × rows × nall, zeroed and filled).
    pub fn phi(s: &Sizes) -> Work {
        Work::other(3.0 * f(s.rows) * f(s.nall) + 5.0 * f(s.rows))
    }

    /// One column block of a weighted Gram product Aᵀ diag(w) B (A: rows ×
    /// ca, block of B: rows × cb): the block copied and scaled, the product.
    pub fn gram_block(rows: usize, ca: usize, cb: usize) -> Work {
        Work { dense: 2.0 * f(rows) * f(ca) * f(cb), other: 2.0 * f(rows) * f(cb) }
    }

    /// The transpose of A (rows × ca) a Gram product starts with.
    pub fn transpose(rows: usize, ca: usize) -> Work {
        Work::other(f(rows) * f(ca))
    }

    /// A whole Gram product (transpose and every block).
    pub fn gram(rows: usize, ca: usize, cb: usize) -> Work {
        transpose(rows, ca) + gram_block(rows, ca, cb)
    }

    /// M, G, C from the nine Gram blocks (sums and scaled copies).
    pub fn mass_sums(s: &Sizes) -> Work {
        Work::other(11.0 * f(s.nall * s.nall))
    }

    /// The load vectors f_c, f_e and J₀ (a pass over Φ).
    pub fn loads(s: &Sizes) -> Work {
        Work::other(6.0 * f(s.rows) * f(s.nall) + 30.0 * f(s.rows))
    }

    /// The bending stiffness from its four Gram products (their products are
    /// counted by [`gram`]): weights and the sum.
    pub fn bending_sum(s: &Sizes) -> Work {
        Work::other(f(s.points) + 8.0 * f(s.n3 * s.n3))
    }

    /// The strain tables B_x, B_y, B_γ (3 × points × nm, zeroed and filled).
    pub fn strain_tables(s: &Sizes) -> Work {
        Work::other(2.0 * 3.0 * f(s.points) * f(s.nm()) + f(s.points))
    }

    /// K_mm from its Gram products, symmetrised, and its Cholesky factor.
    pub fn membrane_factor(s: &Sizes) -> Work {
        let nm = f(s.nm());
        Work { dense: nm * nm * nm / 3.0, other: 12.0 * nm * nm }
    }

    /// The prestress fields a_c, a_e (two solves) and, per field, its strains
    /// and resultants at the points (the three Gram products of its
    /// geometric stiffness are counted by [`gram`]).
    pub fn prestress(s: &Sizes) -> Work {
        let (nm, p) = (f(s.nm()), f(s.points));
        Work::other(2.0 * 2.0 * nm * nm + 2.0 * (6.0 * p * nm + 10.0 * p + 6.0 * f(s.n3 * s.n3)))
    }

    /// The dynamic blocks M_d (symmetrised), K_d, G_d, C_d and the Cholesky
    /// factor of M_d.
    pub fn dynamic_blocks(s: &Sizes) -> Work {
        let nd = f(s.nd);
        Work { dense: nd * nd * nd / 3.0, other: 10.0 * nd * nd }
    }

    /// One column block (cb columns) of M_d⁻¹ by triangular solves.
    pub fn inverse_block(s: &Sizes, cb: usize) -> Work {
        Work::dense(2.0 * f(s.nd) * f(s.nd) * f(cb))
    }

    /// One column block of an nd × nd by nd × nd product.
    pub fn product_block(s: &Sizes, cb: usize) -> Work {
        Work::dense(2.0 * f(s.nd) * f(s.nd) * f(cb))
    }

    /// The reduced inertia of the stiffened level (and the nonlinear one
    /// where condensed on the pairs): projections of C and G onto
    /// [q3; ω²; ω̇] and the rest.
    pub fn reduced(s: &Sizes) -> Work {
        let (n, r, nm) = (f(s.nall), f(s.n3 + 2 + if s.condensed { s.pairs } else { 0 }), f(s.nm()));
        Work { dense: 2.0 * (2.0 * r * n * n + 2.0 * r * r * n), other: 4.0 * r * n + 4.0 * nm * nm + 4.0 * r * n }
    }

    /// One pair of the nonlinear level's membrane operators: its strains and
    /// resultants at the points and its membrane force.
    pub fn quad_pair(s: &Sizes) -> Work {
        let p = f(s.points);
        Work::other(6.0 * p + 10.0 * p + 4.0 * p * f(s.nm()) + 2.0 * f(s.nm()))
    }

    /// K_mm⁻¹ applied to every pair's force.
    pub fn quad_solve(s: &Sizes) -> Work {
        let nm = f(s.nm());
        Work { dense: 2.0 * nm * nm * f(s.pairs), other: nm * f(s.pairs) }
    }

    /// The reduced pair operator H = Σ Eᵀ T − rᵀ S (three Gram products
    /// over the points and one over the in-plane functions), symmetrised,
    /// and b_c, b_e.
    pub fn quad_reduce(s: &Sizes) -> Work {
        let (np, nm) = (f(s.pairs), f(s.nm()));
        Work { dense: 2.0 * np * np * (3.0 * f(s.points) + nm), other: 3.0 * np * np + 4.0 * nm * np }
    }

    /// Rayleigh damping αM + βK (the product by M⁻¹ is counted by
    /// [`product_block`]).
    pub fn damping(s: &Sizes) -> Work {
        Work::other(3.0 * f(s.nd * s.nd))
    }
}

/// Column blocks of a product with `cols` columns, each wide enough for
/// the dense kernel (> 5 columns: narrower products take another code path
/// in nalgebra) and at most ~1/32 of the whole: the widths in order.
pub(crate) fn column_blocks(cols: usize) -> impl Iterator<Item = (usize, usize)> {
    let width = cols.div_ceil(32).max(64);
    let nb = cols.div_ceil(width).max(1);
    // nb blocks of nearly equal width (the last is never a sliver)
    (0..nb).map(move |b| {
        let j0 = b * cols / nb;
        let j1 = (b + 1) * cols / nb;
        (j0, j1 - j0)
    })
}

/// Everything known about a configuration's cost before assembly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub sizes: Sizes,
    /// Operations of the assembly ([`crate::model::Plate::try_new`]).
    pub assembly: Work,
    /// Estimated assembly time (s).
    pub assembly_s: f64,
    /// Bytes of the matrices and vectors the assembled plate holds.
    pub retained_bytes: f64,
    /// Bytes alive at the peak of assembly (the retained ones included).
    pub peak_bytes: f64,
    /// Operations of one right-hand side (model accelerations), worst case
    /// (ω, ω̇ ≠ 0; damping and gyroscopic terms where configured).
    pub rhs: Work,
    /// Estimated seconds of one right-hand side.
    pub rhs_s: f64,
    /// Estimated fastest natural frequency of the linearised model at rest
    /// (rad/s); `None` at the rigid level (no state).
    pub omega_max: Option<f64>,
    /// The step the explicit integrator in use keeps where stability limits
    /// it (s): `DOP853_STABILITY / omega_max` (DOPRI5: its own constant). `None`
    /// where no explicit method integrates (rigid; `magnus`, `cexp`,
    /// `radau5`; `auto` at linear and stiffened, whose cached exponential
    /// has no stability bound).
    pub explicit_step_max: Option<f64>,
}

/// Operations of one right-hand side of `s`'s level (`model/mod.rs`,
/// `Plate::accel`).
pub fn rhs_work(s: &Sizes, cfg: &Config) -> Work {
    let (nd, n3, nm, p) = (s.nd as f64, s.n3 as f64, s.nm() as f64, s.points as f64);
    let damp = if cfg.damping.alpha != 0.0 || cfg.damping.beta != 0.0 { 1.0 } else { 0.0 };
    let gyro = if cfg.rotary_inertia && cfg.hub.theta.sin() != 0.0 { 1.0 } else { 0.0 };
    let mv = |n: f64| 2.0 * n * n;
    let other = match s.level {
        Level::Rigid => 0.0,
        // K̂, Ĉ, Ê (+ Ĝ, D̂) premultiplied by M⁻¹
        Level::Linear | Level::Stiffened | Level::Averaged => mv(nd) * (3.0 + gyro + damp) + 6.0 * nd,
        Level::Nonlinear => {
            let base = mv(nd) * (4.0 + damp) + mv(nd) + 8.0 * nd;
            let membrane = if s.condensed {
                let np = s.pairs as f64;
                2.0 * np * np + 7.0 * np + n3
            } else if s.pairs > 0 {
                let np = s.pairs as f64;
                4.0 * nm * np + 8.0 * p * n3 + 21.0 * p + 5.0 * np + 4.0 * nm
            } else {
                8.0 * p * n3 + 8.0 * p * nm + 2.0 * nm * nm + 30.0 * p + 4.0 * nm
            };
            base + membrane
        }
        Level::Full => {
            let membrane = if s.pairs > 0 {
                let np = s.pairs as f64;
                mv(nm) + 4.0 * nm * np + 2.0 * np * np + 7.0 * np + n3
            } else {
                8.0 * p * n3 + 8.0 * p * nm + 25.0 * p
            };
            mv(nd) * (3.0 + damp) + mv(n3) + mv(nd) + membrane + 8.0 * nd
        }
    };
    Work::other(other)
}

/// Estimated fastest natural frequency at rest (rad/s) of the level's
/// modal model, from the highest basis functions:
/// - bending (D = E h³/(12(1 − ν²)), ρh): ω = √(D/ρh)·(k_x² + k_y²) with
///   k = mπ/L for a sine basis of m functions along a side L (exact for
///   ssss: the sines are the modes) and k = c_p·p²/L for a polynomial
///   basis of degree p (the stiffest discrete mode of a polynomial basis
///   grows as p², not p, per derivative);
/// - membrane (full level): ω = c·√(k_x² + k_y²), c = √(E/(ρ(1 − ν²))) the
///   plate's dilatational wave speed, with k as above for the in-plane
///   bases.
///
/// Rotary inertia lowers the bending frequencies, so the estimate stays an
/// upper bound there. `tests/cost_model.rs` compares it with the computed
/// highest frequency.
pub fn omega_max(cfg: &Config) -> Option<f64> {
    if cfg.level == Level::Rigid {
        return None;
    }
    let sh = BasisShapes::new(cfg);
    let (a, b, h) = (cfg.plate.a, cfg.plate.b, cfg.plate.h);
    let m = &cfg.material;
    let d = m.e * h * h * h / (12.0 * (1.0 - m.nu * m.nu));
    let rho_h = m.rho * h;
    let wave = |shapes: &[crate::basis::Shape], len: f64| -> f64 {
        shapes
            .iter()
            .map(|s| match *s {
                crate::basis::Shape::Sin(k) | crate::basis::Shape::Cos(k) => k as f64 * std::f64::consts::PI / len,
                crate::basis::Shape::LegInt2(_) => CLAMPED_POLY_WAVENUMBER * (s.degree() as f64).powi(2) / len,
                other => POLY_WAVENUMBER * (other.degree() as f64).powi(2) / len,
            })
            .fold(0.0, f64::max)
    };
    let (kx, ky) = (wave(&sh.w3.x, a), wave(&sh.w3.y, b));
    let bending = (d / rho_h).sqrt() * (kx * kx + ky * ky);
    if cfg.level != Level::Full {
        return Some(bending);
    }
    let c = (m.e / (m.rho * (1.0 - m.nu * m.nu))).sqrt();
    let ix = wave(&sh.w1.x, a).max(wave(&sh.w2.x, a));
    let iy = wave(&sh.w1.y, b).max(wave(&sh.w2.y, b));
    Some(bending.max(c * (ix * ix + iy * iy).sqrt()))
}

/// Wavenumber factor c_p of a polynomial basis of degree p: k = c_p p²/L
/// (see [`omega_max`]), for the Legendre polynomials (free edges) and
/// their integrals (root-fixed in-plane fields). Chosen from the computed
/// spectra of cantilevers (`plate modes`, cfff, 1..12 × 1..6 modes; full
/// level in-plane) so that the estimate stays above the computed ω_max and
/// within a factor 3 of it (`tests/cost_model.rs`).
pub const POLY_WAVENUMBER: f64 = 1.0;
/// The same for the twice-integrated Legendre polynomials of the clamped
/// bending field (the cantilever's radial direction).
pub const CLAMPED_POLY_WAVENUMBER: f64 = 0.8;

/// The cost estimate of a configuration (no assembly; microseconds).
pub fn estimate(cfg: &Config) -> Estimate {
    let s = Sizes::new(cfg);
    let mut assembly = assembly_work(&s);
    let (mut retained, mut peak) = memory(&s);
    if let Some((work, nl_peak)) = averaged_build(cfg, &s) {
        assembly += work;
        peak = peak.max(retained + nl_peak);
        retained += 2.0 * (s.n3 * s.n3) as f64 + 8.0 * s.n3 as f64;
    }
    let rhs = rhs_work(&s, cfg);
    let omega = omega_max(cfg);
    let method = crate::simulation::resolve_method(
        cfg.solver.method,
        cfg.level,
        crate::integrators::Tolerances { rtol: cfg.rtol(), atol: cfg.atol() },
    );
    let bound = match method {
        Method::Dop853 => Some(DOP853_STABILITY),
        Method::Dopri5 => Some(DOPRI5_STABILITY),
        _ => None,
    };
    let explicit_step_max = match (omega, bound) {
        (Some(w), Some(c)) if w > 0.0 && s.nd > 0 => Some(c / w),
        _ => None,
    };
    Estimate {
        sizes: s,
        assembly,
        assembly_s: assembly.seconds(),
        retained_bytes: 8.0 * retained,
        peak_bytes: 8.0 * peak,
        rhs,
        rhs_s: rhs.seconds(),
        omega_max: omega,
        explicit_step_max,
    }
}

/// At the level averaged (`model::averaged`): the build of its
/// coefficients, with `s` the sizes of its base level: the same
/// configuration assembled at the level nonlinear (counted whole: the
/// assembly is a copy there, counted again so the budget errs high) and
/// n3² + n3 of that level's membrane evaluations for V4, and the entries
/// alive while the nonlinear plate exists (its peak). `None` elsewhere.
/// [`Progress`] reports the nonlinear plate's stages and one
/// [`averaged_evaluation`] per membrane evaluation.
pub(crate) fn averaged_build(cfg: &Config, s: &Sizes) -> Option<(Work, f64)> {
    if cfg.level != Level::Averaged || s.nd == 0 {
        return None;
    }
    let mut c = cfg.clone();
    c.level = Level::Nonlinear;
    let nl = Sizes::new(&c);
    let n3 = s.n3 as f64;
    Some((assembly_work(&nl) + rhs_work(&nl, &c) * (n3 * n3 + n3), memory(&nl).1))
}

/// One membrane evaluation of the level averaged's build (`cfg` at the
/// level averaged): a right-hand side of the level nonlinear.
pub(crate) fn averaged_evaluation(cfg: &Config) -> Work {
    let mut c = cfg.clone();
    c.level = Level::Nonlinear;
    rhs_work(&Sizes::new(&c), &c)
}

/// All operations of the assembly, stage by stage as `Assembly::new` and
/// `Plate::build` run them.
pub fn assembly_work(s: &Sizes) -> Work {
    let mut w = stage::bases(s) + stage::tables(s) + stage::phi(s);
    // the six inertia Gram products
    w += stage::gram(s.rows, s.nall, s.nall) * 6.0;
    w += stage::mass_sums(s) + stage::loads(s);
    // bending: four Gram products of the second-derivative tables
    w += stage::gram(s.points, s.n3, s.n3) * 4.0 + stage::bending_sum(s);
    if s.has_inplane {
        let nm = s.nm();
        w += stage::strain_tables(s);
        w += stage::gram(s.points, nm, nm) * 4.0;
        w += stage::membrane_factor(s);
        w += stage::prestress(s);
        // geometric stiffness of a_c and a_e: three Gram products each
        w += stage::gram(s.points, s.n3, s.n3) * 6.0;
    }
    if s.nd > 0 {
        w += stage::dynamic_blocks(s) + stage::inverse_block(s, s.nd);
    }
    if matches!(s.level, Level::Linear | Level::Stiffened | Level::Full) && s.nd > 0 {
        // M⁻¹K, M⁻¹C, M⁻¹E, M⁻¹G
        w += stage::product_block(s, s.nd) * 4.0;
    }
    if s.level == Level::Stiffened || s.condensed {
        w += stage::reduced(s);
    }
    if s.pairs > 0 {
        w += stage::quad_pair(s) * s.pairs as f64;
        if s.level == Level::Nonlinear {
            w += stage::quad_solve(s);
        }
        if s.condensed || s.level == Level::Full {
            w += stage::quad_reduce(s);
        }
    }
    w += stage::damping(s);
    if matches!(s.level, Level::Linear | Level::Stiffened | Level::Full) && s.nd > 0 {
        // M⁻¹(αM + βK)
        w += stage::product_block(s, s.nd);
    }
    w
}

/// (retained, peak) f64 entries: what the assembled plate holds, and the
/// most alive at once during assembly.
fn memory(s: &Sizes) -> (f64, f64) {
    let f = |x: usize| x as f64;
    let (p, r, n, n3, nm, nd) = (f(s.points), f(s.rows), f(s.nall), f(s.n3), f(s.nm()), f(s.nd));
    // Assembly, retained: points, tables, M G C, loads, K_b, K_mm and its
    // factor, prestress fields, K_gc, K_ge, probe.
    let tables = 6.0 * p * n3 + 3.0 * p * nm;
    let asm = 3.0 * p + tables + 3.0 * n * n + 2.0 * n + n3 * n3 + 2.0 * nm * nm + 2.0 * nm + 2.0 * n3 * n3 + n3;
    // Plate, retained: M_d, M_d⁻¹, G_d, C_d, K_d, damping; loads; the
    // linear blocks; the reduced inertia; the pair operators.
    let linear = matches!(s.level, Level::Linear | Level::Stiffened | Level::Full) && s.nd > 0;
    let lin = if linear { 5.0 * nd * nd + 2.0 * nd } else { 0.0 };
    let nz = n3 + 2.0 + if s.condensed { f(s.pairs) } else { 0.0 };
    let red = if s.level == Level::Stiffened || s.condensed { 2.0 * nz * nz + 2.0 * nz + 4.0 } else { 0.0 };
    let np = f(s.pairs);
    let quad = if s.level == Level::Full {
        nm * np + np * np + 2.0 * np
    } else {
        2.0 * nm * np + 2.0 * np + if s.condensed { np * np + 2.0 * np } else { 0.0 }
    };
    let plate = 6.0 * nd * nd + 2.0 * nd + lin + red + quad;
    let retained = asm + plate;

    // Peaks, phase by phase (the tables and points stay alive throughout).
    let base = 3.0 * p + tables;
    let widest = |cols: usize| column_blocks(cols).map(|(_, w)| w).max().unwrap_or(0) as f64;
    // inertia: Φ (3 rows × nall) and its weights; during the last Gram
    // product eight finished blocks, Aᵀ, a scaled column block, the result
    let phi = 3.0 * r * n + 4.0 * r;
    let inertia = base + phi + 9.0 * n * n + r * n + r * widest(s.nall);
    // M, G, C from the nine blocks (one scaled temporary)
    let sums = base + phi + 9.0 * n * n + 4.0 * n * n;
    // membrane: M G C, K_b, the strain tables, Aᵀ of a Gram product, its
    // block, four Gram results and the temporaries of their sum, the factor
    let membrane = if s.has_inplane {
        base + 3.0 * n * n + 3.0 * n3 * n3 + 3.0 * p * nm + p * nm + p * widest(s.nm()) + 9.0 * nm * nm
    } else {
        0.0
    };
    // the plate's blocks: the assembly retained, M_d twice (before and after
    // symmetrising) and its transpose, the factor, the inverse, the other
    // blocks, the copies of C and E, the products
    let blocks = asm + 11.0 * nd * nd + if linear { 5.0 * nd * nd + nd * nd } else { 0.0 };
    // the reduced inertia: P, Pᵀ and a dim z × nall product
    let reduced = if s.level == Level::Stiffened || s.condensed { asm + 13.0 * nd * nd + 3.0 * nz * n } else { 0.0 };
    // the pair operators: r and its solved copy, scratch
    // (and, for H or the full level's G, the pair strains and resultants at
    // the points, the matrix, its transpose)
    let pairs = if s.pairs > 0 {
        let condensed = if s.condensed || s.level == Level::Full { 6.0 * p * np + 2.0 * np * np } else { 0.0 };
        asm + 7.0 * nd * nd + 2.0 * nm * np + 20.0 * p + condensed
    } else {
        0.0
    };
    let peak = [inertia, sums, membrane, blocks, reduced, pairs, retained].into_iter().fold(0.0, f64::max);
    (retained, peak)
}

/// The counted work of a finished run (deterministic: from counters, never
/// a clock): `model_evaluations` right-hand sides of the model
/// ([`rhs_work`]); for the cached exponential, whose steps evaluate only
/// the hub coefficients (the integrator's `rhs_evaluations` beyond the
/// model's, 4 per step), `2K + K(K+1)/2 + 1 = 13` matrix–vector products of
/// size 2n + 1 per step (K = 3 time-varying terms; cache rebuilds are not
/// visible in the counters and not counted); for `magnus`, one Padé-13
/// exponential of size 2n + 1 per step (≈ 20 N³); for `radau5`, each LU
/// decomposition of the real and the complex 2n × 2n iteration matrices
/// (≈ (10/3)(2n)³); for `exprk`, its products with the modal basis
/// ([`crate::integrators::Stats::modal_products`], two flops each) and
/// [`EXPRK_STEP_OPS`] per step and mode.
///
/// `split_intervals`: the intervals of the level averaged's split flow
/// (`Simulation::split_intervals`), each two maps of about 22 n² operations
/// (six products of Φ or Φᵀ M and four sweeps of the shifts, `model::averaged`).
pub fn run_work(cfg: &Config, stats: &crate::integrators::Stats, model_evaluations: u64, split_intervals: u64) -> Work {
    let s = Sizes::new(cfg);
    let dim = 2.0 * s.nd as f64;
    let n_aug = dim + 1.0;
    let mut w = rhs_work(&s, cfg) * model_evaluations as f64;
    let coefficient_evaluations = stats.rhs_evaluations.saturating_sub(model_evaluations) as f64;
    w += Work::other(coefficient_evaluations / 4.0 * 13.0 * 2.0 * n_aug * n_aug);
    if cfg.solver.method == Method::Magnus {
        w += Work::dense((stats.steps_accepted + stats.steps_rejected) as f64 * 20.0 * n_aug.powi(3));
    }
    w += Work::dense(stats.lu_decompositions as f64 * 10.0 / 3.0 * dim.powi(3));
    // exprk: its products with the modal basis (two flops a multiply-add)
    // and, per step and mode, the stage combinations, the remainder's
    // history and the estimate's weights (EXPRK_STEP_OPS)
    w += Work::dense(2.0 * stats.modal_products as f64);
    if cfg.solver.method == Method::Exprk {
        w += Work::other((stats.steps_accepted + stats.steps_rejected) as f64 * EXPRK_STEP_OPS * s.nd as f64);
    }
    w += Work::other(split_intervals as f64 * 22.0 * (s.nd * s.nd) as f64);
    w
}

/// Progress of an assembly: the estimated seconds of the stages done over
/// those of all ([`assembly_work`]), reported to a hook after each stage
/// and column block. Reporting does not change what is computed.
pub struct Progress<'a> {
    hook: Option<&'a dyn Fn(f64)>,
    total_s: f64,
    done_s: f64,
}

impl<'a> Progress<'a> {
    /// For the assembly of `cfg` with quadrature factor `factor`.
    pub fn new(cfg: &Config, factor: usize, hook: Option<&'a dyn Fn(f64)>) -> Progress<'a> {
        let total_s = if hook.is_some() {
            let s = Sizes::with_quadrature(cfg, factor);
            (assembly_work(&s) + averaged_build(cfg, &s).map_or(Work::other(0.0), |(w, _)| w)).seconds()
        } else {
            0.0
        };
        Progress { hook, total_s, done_s: 0.0 }
    }

    /// No reporting.
    pub fn none() -> Progress<'static> {
        Progress { hook: None, total_s: 0.0, done_s: 0.0 }
    }

    pub(crate) fn add(&mut self, w: Work) {
        if let Some(h) = self.hook {
            self.done_s += w.seconds();
            h(self.fraction());
        }
    }

    /// Fraction done (estimated seconds; 0 without a hook).
    pub fn fraction(&self) -> f64 {
        if self.total_s > 0.0 {
            self.done_s / self.total_s
        } else {
            0.0
        }
    }
}

/// The budget check for the layers above: validates `cfg`, refuses it
/// (field `modes`, the estimate in the message) when the estimated assembly
/// exceeds [`HARD_ASSEMBLY_S`] or its peak memory [`HARD_MEMORY_BYTES`],
/// and returns a warning with the estimate above [`SOFT_ASSEMBLY_S`] or
/// [`SOFT_MEMORY_BYTES`].
pub fn check(cfg: &Config) -> Result<Option<String>, ConfigError> {
    cfg.validate()?;
    let e = estimate(cfg);
    let what = describe(cfg, &e);
    if e.assembly_s > HARD_ASSEMBLY_S || e.peak_bytes > HARD_MEMORY_BYTES {
        return Err(ConfigError {
            field: "modes".to_string(),
            message: format!(
                "{what}: above the budget (assembly at most {HARD_ASSEMBLY_S} s, memory at most {}); use fewer modes (modes.transverse, modes.inplane) or a lower level",
                bytes(HARD_MEMORY_BYTES)
            ),
        });
    }
    if e.assembly_s > SOFT_ASSEMBLY_S || e.peak_bytes > SOFT_MEMORY_BYTES {
        return Ok(Some(format!(
            "{what} (above {SOFT_ASSEMBLY_S} s or {}: this will take a while)",
            bytes(SOFT_MEMORY_BYTES)
        )));
    }
    Ok(None)
}

/// "level L, modes.transverse [..], in-plane [..] (n modal coordinates,
/// P quadrature points): estimated assembly X s (N operations), peak memory Y".
pub fn describe(cfg: &Config, e: &Estimate) -> String {
    let s = &e.sizes;
    let inplane = if s.has_inplane { format!(", in-plane {:?}", cfg.inplane_modes()) } else { String::new() };
    format!(
        "level {}, modes.transverse {:?}{inplane} ({} modal coordinates, {} quadrature points): estimated assembly {} ({:.2e} operations), peak memory {}",
        cfg.level.name(),
        cfg.modes.transverse,
        s.nd,
        s.points,
        seconds(e.assembly_s),
        e.assembly.total(),
        bytes(e.peak_bytes)
    )
}

/// Seconds as "0.12 s", "42 s", "3.5 min", "2.1 h".
pub fn seconds(s: f64) -> String {
    if s < 1.0 {
        format!("{s:.2} s")
    } else if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// Bytes as "12 MiB", "3.4 GiB".
pub fn bytes(b: f64) -> String {
    const MIB: f64 = 1024.0 * 1024.0;
    if b < 1024.0 * MIB {
        format!("{:.0} MiB", (b / MIB).max(1.0))
    } else {
        format!("{:.1} GiB", b / (1024.0 * MIB))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(level: Level, t: [usize; 2]) -> Config {
        let mut c = Config { level, ..Config::default() };
        c.modes.transverse = t;
        c
    }

    /// More modes never cost less: every estimate is monotone in each mode
    /// count, at every level, for both boundary cases — except where the
    /// nonlinear or full level stops building its pair operators (their size
    /// caps, `quadratic_pays`, `full_pairs_pay`), where the rhs gets dearer, or their
    /// condensed form (`condensed_pays`), whose memory is gone.
    #[test]
    fn estimates_are_monotone_in_the_mode_counts() {
        for boundary in [crate::config::Boundary::Ssss, crate::config::Boundary::Cfff] {
            for level in [Level::Linear, Level::Stiffened, Level::Nonlinear, Level::Full] {
                let mut prev: Option<Estimate> = None;
                for k in 1..=12 {
                    let mut c = cfg(level, [k, k]);
                    c.boundary = boundary;
                    let e = estimate(&c);
                    if let Some(p) = prev {
                        let tag = format!("{boundary:?} {level:?} {k}");
                        if p.sizes.pairs > 0 && e.sizes.pairs == 0 {
                            // the switch: the pair operators' assembly is gone
                            // (at the full level a small share of it)
                            if level == Level::Nonlinear {
                                assert!(e.assembly_s < p.assembly_s, "{tag}");
                            }
                            assert!(e.rhs_s > p.rhs_s, "{tag}: the point evaluation is dearer per rhs");
                            prev = Some(e);
                            continue;
                        }
                        if p.sizes.condensed && !e.sizes.condensed {
                            // the condensed pair form stops (its n_p² cap): each
                            // rhs evaluates at the points again (the memory it
                            // held, H and the pair strains, is gone)
                            assert!(e.rhs_s > p.rhs_s, "{tag}: the points are dearer per rhs");
                            prev = Some(e);
                            continue;
                        }
                        assert!(e.assembly_s > p.assembly_s, "{tag}: assembly {} <= {}", e.assembly_s, p.assembly_s);
                        assert!(e.retained_bytes > p.retained_bytes, "{tag}: retained");
                        assert!(e.peak_bytes > p.peak_bytes, "{tag}: peak");
                        assert!(e.rhs_s >= p.rhs_s, "{tag}: rhs {} < {}", e.rhs_s, p.rhs_s);
                        assert!(e.omega_max.unwrap() > p.omega_max.unwrap(), "{tag}: omega_max");
                    }
                    prev = Some(e);
                }
                // one direction alone, and the in-plane counts alone
                let mut prev = estimate(&cfg(level, [3, 1]));
                for kx in 4..=10 {
                    let e = estimate(&cfg(level, [kx, 1]));
                    assert!(e.assembly_s > prev.assembly_s && e.peak_bytes > prev.peak_bytes, "{level:?} [{kx}, 1]");
                    prev = e;
                }
                if level != Level::Linear {
                    let mut prev = None::<Estimate>;
                    for i in 2..=20 {
                        let mut c = cfg(level, [3, 3]);
                        c.modes.inplane = Some([i, i]);
                        let e = estimate(&c);
                        if let Some(p) = prev {
                            assert!(e.assembly_s > p.assembly_s, "{level:?} in-plane {i}");
                            assert!(e.peak_bytes > p.peak_bytes, "{level:?} in-plane {i}");
                        }
                        prev = Some(e);
                    }
                }
            }
        }
    }

    #[test]
    fn blocks_cover_the_columns_and_are_never_slivers() {
        for cols in [1, 5, 6, 63, 64, 65, 127, 129, 1000, 4272, 20000] {
            let b: Vec<_> = column_blocks(cols).collect();
            assert_eq!(b[0].0, 0);
            assert_eq!(b.iter().map(|x| x.1).sum::<usize>(), cols, "{cols}");
            for w in b.windows(2) {
                assert_eq!(w[0].0 + w[0].1, w[1].0);
            }
            assert!(b.len() <= 33, "{cols}: {} blocks", b.len());
            if cols > 5 {
                assert!(b.iter().all(|x| x.1 > 5), "{cols}: {b:?}");
            }
        }
    }

    /// The defects of issue 8 item 6: these run for many minutes or need
    /// many GiB, and are refused by the estimate alone.
    #[test]
    fn the_known_huge_configurations_are_refused_and_the_default_is_quiet() {
        assert_eq!(check(&Config::default()).unwrap(), None);
        let huge = [
            cfg(Level::Full, [20, 20]),
            {
                let mut c = cfg(Level::Full, [3, 3]);
                c.modes.inplane = Some([80, 80]);
                c
            },
            cfg(Level::Stiffened, [20, 20]),
        ];
        for c in &huge {
            let e = check(c).expect_err(&format!("{:?}", c.modes));
            assert_eq!(e.field, "modes");
            let m = e.to_string();
            assert!(m.contains("estimated assembly") && m.contains("budget"), "{m}");
        }
        // 40 × 40 at the default level: its default in-plane counts are over
        // the limit; at the linear level it is within the budget, warned
        assert_eq!(check(&cfg(Level::Stiffened, [40, 40])).unwrap_err().field, "modes.transverse");
        let w = check(&cfg(Level::Linear, [40, 40])).unwrap().expect("a warning");
        assert!(w.contains("estimated assembly") && w.contains("1600 modal coordinates"), "{w}");
    }
}

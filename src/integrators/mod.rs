//! Time integrators behind one interface.
//!
//! The model is an [`OdeSystem`] `y' = f(t, y)`; an [`Integrator`] advances it
//! to a requested time, keeping its step size and history between calls, so
//! that a co-simulation master calling `advance` once per communication
//! interval costs no more than one long call.

#[cfg(test)]
mod butcher;
mod cexp;
pub(crate) mod dense;
mod dense_lu;
mod dop853;
mod dopri5;
mod erk;
pub mod expm;
mod exprk;
mod linear_auto;
mod magnus;
mod radau5;
mod rk_common;
mod state;
#[cfg(test)]
mod test_systems;
mod van_loan;

pub use cexp::CachedExp;
pub use dop853::{Dop853, Dp853};
pub use dopri5::{Dopri5, Dp5};
pub use erk::ExplicitRk;
pub use exprk::ExpRk;
pub use linear_auto::LinearAuto;
pub use magnus::Magnus4;
pub use radau5::Radau5;
pub use state::{
    check_count, SavedActive, SavedCachedExp, SavedErk, SavedIntegrator, SavedLinearAuto, SavedRadau5, SavedStepState,
    StepState, MAX_SAVED_COUNT,
};

/// A callback receiving `(t, y)` at observation points.
pub type Observer<'a> = dyn FnMut(f64, &[f64]) + 'a;

/// An observation request: `observe(t, y)` at every `t_k = t_first + k·dt`
/// within the call's interval (see [`Integrator::advance_observed`]).
pub struct Observations<'a> {
    pub t_first: f64,
    pub dt: f64,
    pub observe: &'a mut Observer<'a>,
}

/// A first-order system `y' = f(t, y)` of fixed dimension.
///
/// `rhs` takes `&mut self` so that implementations can keep scratch buffers
/// and never allocate per evaluation.
pub trait OdeSystem {
    fn dim(&self) -> usize;
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]);

    /// For systems linear in y, `y' = A(t) y + b(t)`: write the augmented
    /// matrix `[[A, b], [0, 0]]` ((dim+1) × (dim+1)) and return true.
    /// Default: not linear (exponential integrators refuse the system).
    fn augmented_linear(&mut self, _t: f64, _m: &mut nalgebra::DMatrix<f64>) -> bool {
        false
    }

    /// For linear systems whose augmented matrix is a fixed combination
    /// `Σ_k c_k(t) B_k` of constant (dim+1)² matrices with `c_0 = 1`: the
    /// number of terms K+1 (0, the default: not of this form).
    fn linear_terms(&self) -> usize {
        0
    }
    /// `B_k` into `m` ((dim+1) × (dim+1), zeroed by the caller or not:
    /// every entry is written).
    fn linear_term(&self, _k: usize, _m: &mut nalgebra::DMatrix<f64>) {}
    /// `c_k(t)`, k = 0..linear_terms(), into `c` (`c[0] = 1`).
    fn linear_coefficients(&mut self, _t: f64, _c: &mut [f64]) {}

    /// For second-order systems y = [q; q̇] (n = dim/2 coordinates) of the
    /// form `M q̈ + K q = F(t, q, q̇)` with M, K constant, symmetric, M
    /// positive definite and K positive semi-definite: (M, K), n × n each,
    /// for [`ExpRk`]. Default: not of this form.
    fn second_order(&self) -> Option<(&nalgebra::DMatrix<f64>, &nalgebra::DMatrix<f64>)> {
        None
    }
    /// For [`OdeSystem::second_order`] systems: the remainder
    /// `F(t, q, q̇) = M q̈ + K q + D q̇` at (t, y) into `f` (n entries), D the
    /// [`OdeSystem::second_order_damping`]. Default: nothing written.
    fn second_order_force(&mut self, _t: f64, _y: &[f64], _f: &mut [f64]) {}
    /// For [`OdeSystem::second_order`] systems: Rayleigh damping (α in 1/s,
    /// β in s) that [`OdeSystem::second_order_force`] leaves out, D = α M +
    /// β K with the M and K of `second_order`, for the integrator to apply
    /// exactly (it is diagonal in the modes of (K, M): 2ζ_i ω_i = α + β ω_i²).
    /// It may change between calls (a tunable parameter). Default: none.
    fn second_order_damping(&self) -> (f64, f64) {
        (0.0, 0.0)
    }
    /// For [`OdeSystem::second_order`] systems: whether the modes of
    /// coordinate i may be stepped over (stiff, and driven only by slower
    /// motion: the plate's in-plane coordinates at the level full). The
    /// others' modes are resolved by the step (ωh ≤ 1), where a remainder
    /// oscillating with them is what the error estimate can see. Default:
    /// every mode resolved.
    fn stepped_over(&self, _i: usize) -> bool {
        false
    }
    /// For [`OdeSystem::second_order`] systems: whether the stepped-over
    /// modes may ring (start, or be kicked, out of the balance with their
    /// slow forcing). The remainder of the resolved modes then oscillates
    /// with the ringing, and [`ExpRk`] resolves the slowest stepped-over
    /// mode too (ωh ≤ 1), whose ringing the estimate otherwise aliases.
    /// Default: they do not ring.
    fn stepped_over_may_ring(&self) -> bool {
        false
    }

    /// Jacobian `∂f/∂y` at `(t, y)` into `jac` (dim × dim, column-major),
    /// for implicit integrators ([`Radau5`]). `f0 = f(t, y)` is already
    /// evaluated; `work` is scratch of length at least `2·dim`. Returns the
    /// number of `rhs` evaluations spent (0 for an analytic Jacobian), which
    /// the integrator adds to [`Stats::rhs_evaluations`].
    ///
    /// Default: forward differences of `rhs` (one evaluation per column,
    /// increment `sqrt(ε·max(1e-5, |y_j|))` as in Hairer's RADAU5); does
    /// not allocate.
    fn jacobian(&mut self, t: f64, y: &[f64], f0: &[f64], jac: &mut nalgebra::DMatrix<f64>, work: &mut [f64]) -> u64 {
        fd_jacobian(self, t, y, f0, jac, work)
    }
}

/// Forward-difference Jacobian of `sys.rhs` (one evaluation per column,
/// increment `sqrt(ε·max(1e-5, |y_j|))` as in Hairer's RADAU5); returns the
/// number of evaluations. No allocation.
pub fn fd_jacobian<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    f0: &[f64],
    jac: &mut nalgebra::DMatrix<f64>,
    work: &mut [f64],
) -> u64 {
    let n = y.len();
    let (yp, rest) = work.split_at_mut(n);
    let fp = &mut rest[..n];
    yp.copy_from_slice(y);
    for j in 0..n {
        let yj = y[j];
        yp[j] = yj + (f64::EPSILON * yj.abs().max(1e-5)).sqrt();
        // the increment actually applied (exactly representable)
        let delta = yp[j] - yj;
        sys.rhs(t, yp, fp);
        for (jij, (&a, &b)) in jac.column_mut(j).iter_mut().zip(fp.iter().zip(f0)) {
            *jij = (a - b) / delta;
        }
        yp[j] = yj;
    }
    n as u64
}

/// Error-control settings: the weighted RMS norm of the local error estimate,
/// with weights `atol + rtol * max(|y_old|, |y_new|)` per component, is kept
/// below 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
}

/// Counters since the last `reset`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    pub steps_accepted: u64,
    pub steps_rejected: u64,
    pub rhs_evaluations: u64,
    /// Jacobian evaluations (implicit integrators; their finite-difference
    /// `rhs` calls are included in `rhs_evaluations`).
    pub jacobian_evaluations: u64,
    /// LU factorisations of the Newton iteration matrices (implicit
    /// integrators; for [`Radau5`] one real plus one complex matrix count
    /// as one).
    pub lu_decompositions: u64,
    /// Multiply-adds of the products with the modal basis, Φ and Φᵀ, of the
    /// steps ([`ExpRk`]: three per right-hand side, two per part of the
    /// error estimate and two at a call's start, Σ n_b² each over Φ's
    /// blocks; its dense output's are not counted). Zero for the other
    /// integrators.
    pub modal_products: u64,
}

#[derive(Clone, Debug, PartialEq)]
pub enum IntegrationError {
    /// More than `max_steps` steps would be needed in this call; the
    /// integrator state is rolled back to where the call started.
    TooManySteps { t_reached: f64, max_steps: u64 },
    /// The step size fell below the round-off limit at time t.
    StepSizeTooSmall { t: f64, h: f64 },
    /// The right-hand side produced a non-finite value at time t.
    NonFinite { t: f64 },
    /// The propagator of a step (an exponential integrator's matrix
    /// functions over [t, t + h]) is not finite.
    NonFiniteStep { t: f64, h: f64 },
    /// Bad argument (t_end before current time, NaN, ...).
    BadArgument(String),
}

impl std::fmt::Display for IntegrationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IntegrationError::TooManySteps { t_reached, max_steps } => {
                write!(f, "more than {max_steps} internal steps needed (stopped at t = {t_reached:e} s)")
            }
            IntegrationError::StepSizeTooSmall { t, h } => {
                write!(f, "step size {h:e} s too small at t = {t:e} s")
            }
            IntegrationError::NonFinite { t } => {
                write!(f, "non-finite right-hand side at t = {t:e} s")
            }
            IntegrationError::NonFiniteStep { t, h } => {
                write!(f, "the propagator of the step from t = {t:e} s over h = {h:e} s is not finite")
            }
            IntegrationError::BadArgument(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for IntegrationError {}

/// An integrator that owns the state `y(t)` and advances it.
///
/// Every integrator embeds a [`StepState`] (t, y, step proposal,
/// tolerances, counters); the accessors below default to reading it.
pub trait Integrator {
    /// The state every integrator carries.
    fn state(&self) -> &StepState;
    /// The same, mutable (the default `set_tolerances` writes through it).
    fn state_mut(&mut self) -> &mut StepState;
    /// Start afresh at `(t0, y0)`; forgets step size and history.
    fn reset(&mut self, t0: f64, y0: &[f64]);
    /// Replace y at the current time by `y` (same length), as a map applied
    /// between calls does (the split flow of the level averaged). Default:
    /// [`Integrator::reset`] there, forgetting the step size and history;
    /// the methods whose history does not depend on y keep it.
    fn set_y(&mut self, y: &[f64]) {
        let t = self.t();
        self.reset(t, y);
    }
    /// Current time and state.
    fn t(&self) -> f64 {
        self.state().t
    }
    fn y(&self) -> &[f64] {
        &self.state().y
    }
    fn set_tolerances(&mut self, tol: Tolerances) {
        self.state_mut().tol = tol;
    }
    /// Counters since the last `reset` (or as restored).
    fn stats(&self) -> Stats {
        self.state().stats
    }
    /// The step size the next call would start with, if known (s).
    fn proposed_step(&self) -> Option<f64> {
        let h = self.state().h;
        (h > 0.0).then_some(h)
    }
    /// What [`Integrator::advance`] (`obs` None) and
    /// [`Integrator::advance_observed`] do: the one advancing method each
    /// integrator implements.
    fn advance_to(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        obs: Option<Observations<'_>>,
    ) -> Result<(), IntegrationError>;
    /// Advance exactly to `t_end` (the last step is shortened to land on it),
    /// with at most `max_steps` accepted+rejected steps in this call. On error
    /// the state is what it was before the call.
    fn advance(&mut self, sys: &mut dyn OdeSystem, t_end: f64, max_steps: u64) -> Result<(), IntegrationError> {
        self.advance_to(sys, t_end, max_steps, None)
    }
    /// Advance to `t_end` calling `observe(t, y)` at every `t_k = t_first + k*dt`
    /// in (t, t_end], values from dense output (no step is shortened for
    /// observation points, only at t_end).
    fn advance_observed(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        t_first: f64,
        dt: f64,
        observe: &mut dyn FnMut(f64, &[f64]),
    ) -> Result<(), IntegrationError> {
        self.advance_to(sys, t_end, max_steps, Some(Observations { t_first, dt, observe }))
    }
    /// Dense output: write the state at `t` into `out` from the continuous
    /// extension of the last accepted step (meant for `t` within that step,
    /// e.g. for event location). Returns false if not available (the
    /// default, and after `reset`/`restore`/a failed call).
    fn interpolate(&self, _t: f64, _out: &mut [f64]) -> bool {
        false
    }
    /// Serialisable internal state (time, y, step size proposal, counters,
    /// the method's history): enough to continue bit-for-bit after
    /// `restore`.
    fn save(&self) -> SavedIntegrator;
    /// Restore a state of [`Integrator::save`] of the same method and
    /// dimension. Every value is checked first (finite where required,
    /// counters within [`MAX_SAVED_COUNT`], lengths matching the
    /// dimension); a refused state leaves the integrator as it was.
    fn restore(&mut self, saved: &SavedIntegrator) -> Result<(), String>;
}

//! The state every integrator carries, whatever its method: time, solution,
//! step proposal, tolerances, counters, and the copy of them a failed call
//! rolls back to ([`StepState`]); and the saved states of every method
//! ([`SavedIntegrator`], serde-derived), with the one counter limit
//! [`MAX_SAVED_COUNT`].
//!
//! The [`super::Integrator`] trait reaches it through `state()` /
//! `state_mut()`, which gives every integrator the same `t`, `y`,
//! `set_tolerances`, `stats` and `proposed_step`.

// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::{IntegrationError, Observations, Observer, OdeSystem, Stats, Tolerances};
use serde::{Deserialize, Serialize};

/// Time, solution, step proposal, tolerances and counters of an integrator,
/// with a rollback copy of them (taken at the start of a call, put back
/// when it fails).
///
/// The dimension of the system is the length of `y`; it changes only by
/// building a new state (an integrator's `reset` to another dimension).
#[derive(Clone, Debug)]
pub struct StepState {
    pub(crate) t: f64,
    pub(crate) y: Vec<f64>,
    /// Step-size proposal for the next step (0: unknown, the next call
    /// chooses a first step). For [`super::CachedExp`], the longest step
    /// its error control allows so far.
    pub(crate) h: f64,
    pub(crate) tol: Tolerances,
    pub(crate) stats: Stats,
    /// Rollback copy: t, h, counters and y at the last checkpoint.
    saved_t: f64,
    saved_h: f64,
    saved_stats: Stats,
    saved_y: Vec<f64>,
}

/// The final step of a call may be stretched by this factor to land on t_end.
const STRETCH: f64 = 1.01;

impl StepState {
    /// The next step of an adaptive call towards `t_end`, after `n_steps`
    /// of at most `max_steps`: `(h, t_new, last)`, where the last step takes
    /// the remaining interval when the proposal comes within [`STRETCH`] of
    /// it. Errors: too many steps, or a proposal below the round-off limit.
    pub(crate) fn next_step(
        &self,
        t_end: f64,
        n_steps: u64,
        max_steps: u64,
    ) -> Result<(f64, f64, bool), IntegrationError> {
        if n_steps >= max_steps {
            return Err(IntegrationError::TooManySteps { t_reached: self.t, max_steps });
        }
        let remaining = t_end - self.t;
        let last = STRETCH * self.h >= remaining;
        let (h, t_new) = if last { (remaining, t_end) } else { (self.h, self.t + self.h) };
        if !last && super::rk_common::step_too_small(self.t, h) {
            return Err(IntegrationError::StepSizeTooSmall { t: self.t, h });
        }
        Ok((h, t_new, last))
    }

    /// State of dimension `dim` at t = 0, y = 0, no step proposal, zero
    /// counters. Allocates y and its rollback copy; nothing else does.
    pub fn new(dim: usize, tol: Tolerances) -> Self {
        StepState {
            t: 0.0,
            y: vec![0.0; dim],
            h: 0.0,
            tol,
            stats: Stats::default(),
            saved_t: 0.0,
            saved_h: 0.0,
            saved_stats: Stats::default(),
            saved_y: vec![0.0; dim],
        }
    }

    /// Dimension of the system (the length of y).
    pub fn dim(&self) -> usize {
        self.y.len()
    }

    /// Start afresh at `(t0, y0)` (`y0` of this dimension): no step
    /// proposal, zero counters; the tolerances stay.
    pub(crate) fn reset(&mut self, t0: f64, y0: &[f64]) {
        self.t = t0;
        self.y.copy_from_slice(y0);
        self.h = 0.0;
        self.stats = Stats::default();
    }

    /// Remember t, h, the counters and y for [`StepState::rollback`].
    pub(crate) fn checkpoint(&mut self) {
        self.saved_t = self.t;
        self.saved_h = self.h;
        self.saved_stats = self.stats;
        self.saved_y.copy_from_slice(&self.y);
    }

    /// Back to the last [`StepState::checkpoint`].
    pub(crate) fn rollback(&mut self) {
        self.t = self.saved_t;
        self.h = self.saved_h;
        self.stats = self.saved_stats;
        self.y.copy_from_slice(&self.saved_y);
    }

    /// The argument checks at the start of a call of the Runge–Kutta
    /// integrators (explicit and Radau5): `t_end` finite and not before t,
    /// the system of this dimension. Ok(false): `t_end` is t, nothing to do.
    pub(crate) fn check_call(&self, sys: &dyn OdeSystem, t_end: f64) -> Result<bool, IntegrationError> {
        if !t_end.is_finite() || t_end < self.t {
            return Err(IntegrationError::BadArgument(format!(
                "t_end = {t_end} must be finite and not before t = {}",
                self.t
            )));
        }
        if sys.dim() != self.dim() {
            return Err(IntegrationError::BadArgument(format!(
                "system dimension {} differs from integrator dimension {}",
                sys.dim(),
                self.dim()
            )));
        }
        Ok(t_end != self.t)
    }

    /// The common part of a saved state: t, h, y and the counters.
    pub(crate) fn save_step(&self) -> SavedStepState {
        SavedStepState { t: self.t, h: self.h, y: self.y.clone(), stats: self.stats }
    }

    /// Take t, h, y and the counters of a saved state that
    /// [`SavedStepState::check`] accepted for this dimension.
    pub(crate) fn restore_step(&mut self, s: &SavedStepState) {
        self.t = s.t;
        self.h = s.h;
        self.y.copy_from_slice(&s.y);
        self.stats = s.stats;
    }
}

/// An adaptive integrator's part of a call's rollback: what it keeps beyond
/// [`StepState`] that a failed call must put back ([`guarded_call`]).
pub(crate) trait Rollback {
    /// The method's own state as a call starts.
    type Own;
    fn step_state(&mut self) -> &mut StepState;
    /// Remember the method's own state (a call starts).
    fn save_own(&mut self) -> Self::Own;
    /// Put it back (the call failed; [`StepState`] is rolled back already).
    fn restore_own(&mut self, own: Self::Own);
}

/// The frame of every call of the adaptive integrators: the argument
/// checks of [`StepState::check_call`] (nothing to do when t_end is t),
/// a checkpoint, `run`, and on its error the rollback of the common state
/// and of the method's own ([`Rollback`]), so that a failed call leaves
/// the integrator as it was.
pub(crate) fn guarded_call<I: Rollback>(
    it: &mut I,
    sys: &mut dyn OdeSystem,
    t_end: f64,
    run: impl FnOnce(&mut I, &mut dyn OdeSystem) -> Result<(), IntegrationError>,
) -> Result<(), IntegrationError> {
    if !it.step_state().check_call(sys, t_end)? {
        return Ok(());
    }
    let own = it.save_own();
    it.step_state().checkpoint();
    let r = run(it, sys);
    if r.is_err() {
        it.step_state().rollback();
        it.restore_own(own);
    }
    r
}

/// The one limit of every counter in a saved state (integrator counters,
/// step and rebuild counts, the drive's evaluation count): 2^53. Every
/// integer up to it is exact as an f64, and sums of a few such counters
/// cannot overflow a u64.
pub const MAX_SAVED_COUNT: u64 = 1 << 53;

/// A counter of a saved state, checked against [`MAX_SAVED_COUNT`]; `what`
/// names it in the message.
pub fn check_count(what: &str, n: u64) -> Result<u64, String> {
    if n <= MAX_SAVED_COUNT {
        Ok(n)
    } else {
        Err(format!("saved {what} {n} exceeds the counter limit {MAX_SAVED_COUNT}"))
    }
}

/// What every saved integrator state holds: time, step proposal, solution
/// and counters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedStepState {
    pub t: f64,
    /// The step proposal (0: none).
    pub h: f64,
    pub y: Vec<f64>,
    pub stats: Stats,
}

impl SavedStepState {
    /// Checks for an integrator of dimension `dim`: y of that length and
    /// finite, t finite, h finite and not negative, every counter within
    /// [`MAX_SAVED_COUNT`].
    pub fn check(&self, dim: usize) -> Result<(), String> {
        if self.y.len() != dim {
            return Err(format!("saved integrator state has dimension {}, expected {dim}", self.y.len()));
        }
        if !self.t.is_finite() {
            return Err(format!("saved integrator state has non-finite t = {}", self.t));
        }
        if !(self.h >= 0.0 && self.h.is_finite()) {
            return Err(format!("saved integrator state has invalid step proposal h = {}", self.h));
        }
        if !self.y.iter().all(|v| v.is_finite()) {
            return Err("saved integrator state has non-finite y".to_string());
        }
        let s = &self.stats;
        for (what, n) in [
            ("accepted-step counter", s.steps_accepted),
            ("rejected-step counter", s.steps_rejected),
            ("rhs-evaluation counter", s.rhs_evaluations),
            ("Jacobian-evaluation counter", s.jacobian_evaluations),
            ("LU-decomposition counter", s.lu_decompositions),
        ] {
            check_count(what, n)?;
        }
        Ok(())
    }
}

/// The saved state of an explicit Runge–Kutta integrator ([`super::Dopri5`],
/// [`super::Dop853`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedErk {
    pub step: SavedStepState,
    /// Error norm of the last accepted step (PI controller memory), > 0.
    pub err_old: f64,
}

/// The saved state of [`super::Radau5`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedRadau5 {
    pub step: SavedStepState,
    /// Newton convergence-rate memory, > 0.
    pub faccon: f64,
    /// Step size (≥ 0) and error (> 0) of the last accepted step.
    pub h_acc: f64,
    pub err_acc: f64,
    /// Size of the last accepted step (≥ 0; 0: none).
    pub h_old: f64,
    /// Step size of the factorisation (≥ 0; 0: none).
    pub h_lu: f64,
    pub need_jac: bool,
    /// Collocation polynomial of the last accepted step (3 × dim).
    pub cont: [Vec<f64>; 3],
    /// The Jacobian (dim², column-major).
    pub jac: Vec<f64>,
}

/// The saved state of [`super::CachedExp`]: the cache is rebuilt from
/// (`cache_h`, `coefficients`) after restore, bit-identically.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedCachedExp {
    pub step: SavedStepState,
    /// Quiet steps in a row (≤ 64).
    pub quiet: u32,
    /// Steps since the last rebuild of the cache.
    pub since_rebuild: u64,
    /// Rate estimate, ≥ 0.
    pub rho: f64,
    /// Length of the cached step (0: no cache, then no coefficients).
    pub cache_h: f64,
    /// The linear coefficients the cache was built for (at most 64).
    pub coefficients: Vec<f64>,
}

/// The saved state of [`super::LinearAuto`]; which integrator is active is
/// the variant of `inner` (DOP853 or the cached exponential).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedLinearAuto {
    pub since_t: f64,
    pub since_steps: u64,
    pub since_rebuilds: u64,
    /// `None`: never retry the cached exponential.
    pub retry_after: Option<f64>,
    pub retry_span: f64,
    pub switches: u64,
    /// Counters of the stretches before the active one.
    pub base: Stats,
    pub cexp_rebuilds: u64,
    /// Rates of the coefficients at the last failure (at most 64).
    pub rate_fail: Vec<f64>,
    pub inner: SavedActive,
}

/// The active integrator of a [`SavedLinearAuto`]. Its own type rather than
/// a nested [`SavedIntegrator`], so a state cannot nest without bound (the
/// decoding of crafted bytes would recurse as deep as they nest).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SavedActive {
    Dop853(SavedErk),
    CachedExp(SavedCachedExp),
}

impl SavedActive {
    /// The state as the active integrator restores it.
    pub(crate) fn to_saved(&self) -> SavedIntegrator {
        match self {
            SavedActive::Dop853(s) => SavedIntegrator::Dop853(s.clone()),
            SavedActive::CachedExp(s) => SavedIntegrator::CachedExp(s.clone()),
        }
    }

    /// The active part of a [`super::LinearAuto`] from the active
    /// integrator's own saved state (DOP853 or the cached exponential).
    pub(crate) fn from_saved(s: SavedIntegrator) -> Option<SavedActive> {
        match s {
            SavedIntegrator::Dop853(s) => Some(SavedActive::Dop853(s)),
            SavedIntegrator::CachedExp(s) => Some(SavedActive::CachedExp(s)),
            _ => None,
        }
    }

    fn step(&self) -> &SavedStepState {
        match self {
            SavedActive::Dop853(s) => &s.step,
            SavedActive::CachedExp(s) => &s.step,
        }
    }

    fn step_mut(&mut self) -> &mut SavedStepState {
        match self {
            SavedActive::Dop853(s) => &mut s.step,
            SavedActive::CachedExp(s) => &mut s.step,
        }
    }

    fn floats_mut(&mut self) -> Vec<&mut f64> {
        match self {
            SavedActive::Dop853(s) => erk_floats(s),
            SavedActive::CachedExp(s) => cexp_floats(s),
        }
    }

    fn counters_mut(&mut self) -> Vec<&mut u64> {
        match self {
            SavedActive::Dop853(s) => stats_counters(&mut s.step.stats).into_iter().collect(),
            SavedActive::CachedExp(s) => cexp_counters(s),
        }
    }
}

fn step_floats(s: &mut SavedStepState) -> impl Iterator<Item = &mut f64> {
    [&mut s.t, &mut s.h].into_iter().chain(s.y.iter_mut())
}

fn erk_floats(s: &mut SavedErk) -> Vec<&mut f64> {
    step_floats(&mut s.step).chain([&mut s.err_old]).collect()
}

fn cexp_floats(s: &mut SavedCachedExp) -> Vec<&mut f64> {
    step_floats(&mut s.step).chain([&mut s.rho, &mut s.cache_h]).chain(s.coefficients.iter_mut()).collect()
}

fn stats_counters(s: &mut Stats) -> [&mut u64; 5] {
    [
        &mut s.steps_accepted,
        &mut s.steps_rejected,
        &mut s.rhs_evaluations,
        &mut s.jacobian_evaluations,
        &mut s.lu_decompositions,
    ]
}

fn cexp_counters(s: &mut SavedCachedExp) -> Vec<&mut u64> {
    stats_counters(&mut s.step.stats).into_iter().chain([&mut s.since_rebuild]).collect()
}

/// The saved state of any integrator ([`super::Integrator::save`]): what
/// it needs to continue bit for bit after [`super::Integrator::restore`],
/// one variant per method, so a state of one method is refused by another.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SavedIntegrator {
    Dopri5(SavedErk),
    Dop853(SavedErk),
    Radau5(SavedRadau5),
    Magnus4(SavedStepState),
    CachedExp(SavedCachedExp),
    LinearAuto(SavedLinearAuto),
    /// [`super::ExpRk`]: the common part and the PI controller memory.
    ExpRk(SavedErk),
}

impl SavedIntegrator {
    /// The method's name, for messages.
    pub fn method(&self) -> &'static str {
        match self {
            SavedIntegrator::Dopri5(_) => "DOPRI5",
            SavedIntegrator::Dop853(_) => "DOP853",
            SavedIntegrator::Radau5(_) => "Radau5",
            SavedIntegrator::Magnus4(_) => "Magnus4",
            SavedIntegrator::CachedExp(_) => "CachedExp",
            SavedIntegrator::LinearAuto(_) => "LinearAuto",
            SavedIntegrator::ExpRk(_) => "ExpRk",
        }
    }

    /// The refusal of this state by an integrator of method `expected`.
    pub(crate) fn wrong_method(&self, expected: &str) -> String {
        format!("saved integrator state is of method {}, this integrator is {expected}", self.method())
    }

    /// The common part (of the active integrator for [`SavedLinearAuto`]).
    pub fn step(&self) -> &SavedStepState {
        match self {
            SavedIntegrator::Dopri5(s) | SavedIntegrator::Dop853(s) | SavedIntegrator::ExpRk(s) => &s.step,
            SavedIntegrator::Radau5(s) => &s.step,
            SavedIntegrator::Magnus4(s) => s,
            SavedIntegrator::CachedExp(s) => &s.step,
            SavedIntegrator::LinearAuto(s) => s.inner.step(),
        }
    }

    /// Every float of the state, mutable (each must be finite: tests spoil
    /// them one at a time).
    pub fn floats_mut(&mut self) -> Vec<&mut f64> {
        match self {
            SavedIntegrator::Dopri5(s) | SavedIntegrator::Dop853(s) | SavedIntegrator::ExpRk(s) => erk_floats(s),
            SavedIntegrator::Radau5(s) => step_floats(&mut s.step)
                .chain([&mut s.faccon, &mut s.h_acc, &mut s.err_acc, &mut s.h_old, &mut s.h_lu])
                .chain(s.cont.iter_mut().flatten())
                .chain(s.jac.iter_mut())
                .collect(),
            SavedIntegrator::Magnus4(s) => step_floats(s).collect(),
            SavedIntegrator::CachedExp(s) => cexp_floats(s),
            SavedIntegrator::LinearAuto(s) => [&mut s.since_t, &mut s.retry_span]
                .into_iter()
                .chain(s.retry_after.as_mut())
                .chain(s.rate_fail.iter_mut())
                .chain(s.inner.floats_mut())
                .collect(),
        }
    }

    /// Every counter of the state, mutable (each must be within
    /// [`MAX_SAVED_COUNT`]: tests push them over it one at a time).
    pub fn counters_mut(&mut self) -> Vec<&mut u64> {
        match self {
            SavedIntegrator::CachedExp(s) => cexp_counters(s),
            SavedIntegrator::LinearAuto(s) => {
                [&mut s.since_steps, &mut s.since_rebuilds, &mut s.switches, &mut s.cexp_rebuilds]
                    .into_iter()
                    .chain(stats_counters(&mut s.base))
                    .chain(s.inner.counters_mut())
                    .collect()
            }
            other => stats_counters(&mut other.step_mut().stats).into_iter().collect(),
        }
    }

    /// The common part, mutable (tests build refused states from it).
    pub fn step_mut(&mut self) -> &mut SavedStepState {
        match self {
            SavedIntegrator::Dopri5(s) | SavedIntegrator::Dop853(s) | SavedIntegrator::ExpRk(s) => &mut s.step,
            SavedIntegrator::Radau5(s) => &mut s.step,
            SavedIntegrator::Magnus4(s) => s,
            SavedIntegrator::CachedExp(s) => &mut s.step,
            SavedIntegrator::LinearAuto(s) => s.inner.step_mut(),
        }
    }
}

/// The observation grid of a call of the exponential integrators and
/// [`super::LinearAuto`], checked
/// (`dt` finite and positive) before anything else: `(t_first, dt,
/// observe)`, `(0, 1, None)` without one.
pub(crate) fn grid_parts(
    obs: Option<Observations<'_>>,
) -> Result<(f64, f64, Option<&mut Observer<'_>>), IntegrationError> {
    match obs {
        None => Ok((0.0, 1.0, None)),
        Some(Observations { t_first, dt, observe }) => {
            if !(dt > 0.0 && dt.is_finite()) {
                return Err(IntegrationError::BadArgument(format!("observation interval {dt} must be > 0")));
            }
            Ok((t_first, dt, Some(observe)))
        }
    }
}

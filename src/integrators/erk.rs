//! One embedded explicit Runge–Kutta integrator over a tableau
//! ([`RkTableau`]): the state every such method carries beyond the common
//! [`StepState`] (controller memory, stages, dense output), the step loop
//! with PI step control, and the co-simulation behaviour shared by
//! [`super::Dopri5`] and [`super::Dop853`]:
//! - the first stage `f(t, y)` is re-evaluated at the start of every
//!   `advance` call (inputs of the system may have changed in between); the
//!   FSAL stage is reused only within a call;
//! - the last step of a call is shortened to land exactly on `t_end`, and the
//!   unshortened step proposal is kept for the next call, so many short calls
//!   cost about as many steps as one long call;
//! - on any error the state (t, y, step proposal, controller memory,
//!   counters) is rolled back to the start of the call;
//! - `advance` does not allocate.
//!
//! A tableau supplies its coefficients as sparse rows, its embedded error
//! norm and its continuous extension; everything else is here.

// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::rk_common::{
    accept_step, eval, initial_step, on_grid, reject_step, report_step, Controller, Observer, ERR_OLD_MIN,
};
use super::state::{guarded_call, Rollback, SavedErk, SavedIntegrator, StepState};
use super::{IntegrationError, Integrator, Observations, OdeSystem, Tolerances};
use std::marker::PhantomData;
use std::ops::Range;

/// A sparse row of a Butcher tableau: `(stage index, coefficient)`, nonzero
/// coefficients only, in the order the sum is formed.
pub(crate) type Row = &'static [(usize, f64)];

/// An embedded explicit Runge–Kutta pair with a continuous extension. Stage
/// 0 is `f(t, y)`; stages `1..FSAL` are those of the step, stage `FSAL` is
/// `f(t + h, y_1)` (first stage of the next step), stages in `DENSE` are the
/// extra ones of the continuous extension.
pub(crate) trait RkTableau: 'static {
    /// The saved state of this method (its variant of [`SavedIntegrator`]).
    fn wrap_saved(s: SavedErk) -> SavedIntegrator;
    /// This method's part of a saved state, if it is of this method.
    fn unwrap_saved(s: &SavedIntegrator) -> Option<&SavedErk>;
    /// The method's name in messages.
    const NAME: &'static str;
    /// Order used by the starting-step algorithm.
    const ORDER: f64;
    /// Number of stored stage vectors.
    const STAGES: usize;
    /// Index of the FSAL stage.
    const FSAL: usize;
    /// The error estimate uses the FSAL stage, so every trial step
    /// evaluates it; otherwise it is evaluated on acceptance when needed.
    const FSAL_IN_ERROR: bool;
    /// Extra stages of the continuous extension (empty: the extension costs
    /// no evaluation and is built for every accepted step).
    const DENSE: Range<usize>;
    /// Number of coefficient vectors of the continuous extension.
    const DENSE_VECTORS: usize;

    fn controller() -> Controller;
    /// Node c_i of stage i.
    fn c(i: usize) -> f64;
    /// Row a_i of stage i (i ≥ 1).
    fn a(i: usize) -> Row;
    /// Weights of the propagated solution.
    fn b() -> Row;
    /// Stage i's input y + h Σ a_ij k_j into `out` where the tableau forms
    /// it in its own product order (returns true); false: the sparse row
    /// [`RkTableau::a`] left to right.
    fn stage_input(_i: usize, _h: f64, _y: &[f64], _k: &[f64], _out: &mut [f64]) -> bool {
        false
    }
    /// Error norm of a trial step of size h from `y` to `ynew` with stages
    /// `k` (stage j in `k[j·n..(j+1)·n]`); `scratch` has length n.
    fn error_norm(tol: &Tolerances, h: f64, k: &[f64], y: &[f64], ynew: &[f64], scratch: &mut [f64]) -> f64;
    /// The continuous extension's coefficient vectors (vector m in
    /// `rc[m·n..(m+1)·n]`) of an accepted step with every stage in place.
    fn dense_coefficients(h: f64, k: &[f64], y: &[f64], ynew: &[f64], rc: &mut [f64]);
    /// y(t0 + s·h) into `out` from the coefficient vectors.
    fn dense_eval(rc: &[f64], s: f64, out: &mut [f64]);
}

/// out = y + h Σ a_j k_j over the sparse row (the sum formed left to right).
#[inline]
fn combine(out: &mut [f64], y: &[f64], h: f64, row: Row, k: &[f64]) {
    let n = y.len();
    let (&(j0, a0), rest) = row.split_first().expect("a tableau row has a nonzero entry");
    for r in 0..n {
        let mut acc = a0 * k[j0 * n + r];
        for &(j, a) in rest {
            acc += a * k[j * n + r];
        }
        out[r] = y[r] + h * acc;
    }
}

/// An embedded explicit Runge–Kutta integrator for the tableau `M`.
pub struct ExplicitRk<M> {
    /// t, y, step proposal (0: the starting-step algorithm on the next
    /// call), tolerances, counters and their rollback copy.
    state: StepState,
    ctrl: Controller,
    /// Error norm of the last accepted step (PI controller memory).
    err_old: f64,
    /// Stages, stage i in `k[i·dim..(i+1)·dim]`.
    k: Vec<f64>,
    ynew: Vec<f64>,
    ytmp: Vec<f64>,
    /// Continuous extension of the last accepted step.
    rc: Vec<f64>,
    dense_t0: f64,
    dense_h: f64,
    dense_valid: bool,
    /// Build the continuous extension for every accepted step (for
    /// `interpolate`), also where it costs extra stages.
    always_dense: bool,
    method: PhantomData<M>,
}

// the tableaux are this crate's own ([`super::Dp5`], [`super::Dp853`]):
// the trait stays crate-private while the integrators are public
#[allow(private_bounds)]
impl<M: RkTableau> ExplicitRk<M> {
    /// Integrator for a system of dimension `dim`; state starts at t = 0,
    /// y = 0 (call [`Integrator::reset`]).
    pub fn new(dim: usize, tol: Tolerances) -> Self {
        ExplicitRk {
            state: StepState::new(dim, tol),
            ctrl: M::controller(),
            err_old: ERR_OLD_MIN,
            k: vec![0.0; M::STAGES * dim],
            ynew: vec![0.0; dim],
            ytmp: vec![0.0; dim],
            rc: vec![0.0; M::DENSE_VECTORS * dim],
            dense_t0: 0.0,
            dense_h: 0.0,
            dense_valid: false,
            always_dense: false,
            method: PhantomData,
        }
    }

    /// Build the continuous extension for every accepted step, so that
    /// [`Integrator::interpolate`] works after `advance`. Off by default:
    /// where the extension costs extra stages, `advance_observed` builds it
    /// only for steps containing observation points.
    pub fn set_dense_output(&mut self, on: bool) {
        self.always_dense = on;
    }

    /// Current step-size proposal (0 if not yet known).
    pub fn step_size(&self) -> f64 {
        self.state.h
    }

    /// Interval `[t0, t0 + h]` of the last accepted step, if its dense
    /// output is available.
    pub fn dense_interval(&self) -> Option<(f64, f64)> {
        self.dense_valid.then_some((self.dense_t0, self.dense_t0 + self.dense_h))
    }

    /// Evaluate the continuous extension of the last accepted step at `t`
    /// into `out` (exact step-end value at its right end). Returns false
    /// (and leaves `out` alone) if no dense output is available.
    /// Extrapolates outside the step interval.
    pub fn dense_output(&self, t: f64, out: &mut [f64]) -> bool {
        if !self.dense_valid {
            return false;
        }
        if t == self.state.t {
            out.copy_from_slice(&self.state.y);
        } else {
            M::dense_eval(&self.rc, (t - self.dense_t0) / self.dense_h, out);
        }
        true
    }

    /// One trial step of size `h` from `(t, y)` with stage 0 = f(t, y) in
    /// place; the step ends at `t_new` (≈ t + h, exactly t_end for the last
    /// step of a call; stages with c_i = 1 are evaluated there). Fills the
    /// stages and `ynew`, returns the error norm.
    fn trial_step(&mut self, sys: &mut dyn OdeSystem, h: f64, t_new: f64) -> Result<f64, IntegrationError> {
        let n = self.state.dim();
        let t = self.state.t;
        for i in 1..M::FSAL {
            if !M::stage_input(i, h, &self.state.y, &self.k, &mut self.ytmp) {
                combine(&mut self.ytmp, &self.state.y, h, M::a(i), &self.k);
            }
            let ci = M::c(i);
            let ti = if ci == 1.0 { t_new } else { t + ci * h };
            let (_, rest) = self.k.split_at_mut(i * n);
            eval(sys, &mut self.state.stats, ti, &self.ytmp, &mut rest[..n])?;
        }
        combine(&mut self.ynew, &self.state.y, h, M::b(), &self.k);
        if M::FSAL_IN_ERROR {
            let (_, rest) = self.k.split_at_mut(M::FSAL * n);
            eval(sys, &mut self.state.stats, t_new, &self.ynew, &mut rest[..n])?;
        }
        Ok(M::error_norm(&self.state.tol, h, &self.k, &self.state.y, &self.ynew, &mut self.ytmp))
    }

    /// Accept the trial step: the FSAL stage (if not yet evaluated, and only
    /// when the next step or the dense output needs it), the continuous
    /// extension if `dense`, then move to `ynew`.
    fn commit_step(
        &mut self,
        sys: &mut dyn OdeSystem,
        h: f64,
        t_new: f64,
        need_fsal: bool,
        dense: bool,
    ) -> Result<(), IntegrationError> {
        let n = self.state.dim();
        let fsal = M::FSAL_IN_ERROR || need_fsal || dense;
        if !M::FSAL_IN_ERROR && fsal {
            let (_, rest) = self.k.split_at_mut(M::FSAL * n);
            eval(sys, &mut self.state.stats, t_new, &self.ynew, &mut rest[..n])?;
        }
        if dense {
            let t = self.state.t;
            for i in M::DENSE {
                combine(&mut self.ytmp, &self.state.y, h, M::a(i), &self.k);
                let (_, rest) = self.k.split_at_mut(i * n);
                eval(sys, &mut self.state.stats, t + M::c(i) * h, &self.ytmp, &mut rest[..n])?;
            }
            M::dense_coefficients(h, &self.k, &self.state.y, &self.ynew, &mut self.rc);
            self.dense_t0 = self.state.t;
            self.dense_h = h;
            self.dense_valid = true;
        } else {
            self.dense_valid = false;
        }
        std::mem::swap(&mut self.state.y, &mut self.ynew);
        if fsal {
            self.k.copy_within(M::FSAL * n..(M::FSAL + 1) * n, 0);
        }
        self.state.t = t_new;
        Ok(())
    }

    /// Fixed step of size h (no error control); for convergence tests.
    #[cfg(test)]
    pub(crate) fn fixed_step(&mut self, sys: &mut dyn OdeSystem, h: f64, dense: bool) -> f64 {
        let n = self.state.dim();
        eval(sys, &mut self.state.stats, self.state.t, &self.state.y, &mut self.k[..n]).unwrap();
        let t_new = self.state.t + h;
        let err = self.trial_step(sys, h, t_new).unwrap();
        self.commit_step(sys, h, t_new, false, dense).unwrap();
        err
    }

    /// The continuous extension's coefficients and interval (tests).
    #[cfg(test)]
    pub(crate) fn dense_parts(&self) -> (&[f64], f64, f64) {
        (&self.rc, self.dense_t0, self.dense_h)
    }

    /// The step loop; on error the caller rolls back.
    fn run(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        mut obs: Observer<'_>,
    ) -> Result<(), IntegrationError> {
        let n = self.state.dim();
        self.dense_valid = false;
        {
            let (k1, rest) = self.k.split_at_mut(n);
            eval(sys, &mut self.state.stats, self.state.t, &self.state.y, k1)?;
            if self.state.h == 0.0 {
                let (k2, _) = rest.split_at_mut(n);
                self.state.h = initial_step(
                    sys,
                    &mut self.state.stats,
                    &self.state.tol,
                    M::ORDER,
                    self.state.t,
                    &self.state.y,
                    k1,
                    &mut self.ytmp,
                    k2,
                    t_end - self.state.t,
                )?;
            }
        }
        let mut rejected = false;
        let mut n_steps = 0u64;
        loop {
            let (h, t_new, last) = self.state.next_step(t_end, n_steps, max_steps)?;
            let err = self.trial_step(sys, h, t_new)?;
            n_steps += 1;
            if err <= 1.0 {
                accept_step(&mut self.state, &self.ctrl, &mut self.err_old, (h, err, rejected, last), |_, p| p);
                let dense = M::DENSE.is_empty()
                    || self.always_dense
                    || obs.as_ref().is_some_and(|(g, _)| g.peek().is_some_and(|tk| last || tk < t_new));
                self.commit_step(sys, h, t_new, !last, dense)?;
                if let Some((grid, observe)) = obs.as_mut() {
                    let (rc, t0, hd) = (&self.rc, self.dense_t0, self.dense_h);
                    report_step(grid, t_new, last, &self.state.y, &mut self.ytmp, &mut **observe, |t, out| {
                        M::dense_eval(rc, (t - t0) / hd, out)
                    });
                }
                if last {
                    return Ok(());
                }
                rejected = false;
            } else {
                rejected = true;
                reject_step(&mut self.state, &self.ctrl, h, err, |p| p)?;
            }
        }
    }

    fn advance_impl(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        obs: Observer<'_>,
    ) -> Result<(), IntegrationError> {
        guarded_call(self, sys, t_end, |it, sys| it.run(sys, t_end, max_steps, obs))
    }
}

#[allow(private_bounds)]
impl<M: RkTableau> Rollback for ExplicitRk<M> {
    /// The PI controller's memory.
    type Own = f64;
    fn step_state(&mut self) -> &mut StepState {
        &mut self.state
    }
    fn save_own(&mut self) -> f64 {
        self.err_old
    }
    fn restore_own(&mut self, err_old: f64) {
        self.err_old = err_old;
        self.dense_valid = false;
    }
}

#[allow(private_bounds)]
impl<M: RkTableau> Integrator for ExplicitRk<M> {
    fn state(&self) -> &StepState {
        &self.state
    }
    fn state_mut(&mut self) -> &mut StepState {
        &mut self.state
    }
    fn reset(&mut self, t0: f64, y0: &[f64]) {
        if y0.len() != self.state.dim() {
            let always = self.always_dense;
            *self = ExplicitRk::new(y0.len(), self.state.tol);
            self.always_dense = always;
        }
        self.state.reset(t0, y0);
        self.err_old = ERR_OLD_MIN;
        self.dense_valid = false;
    }
    /// The stages are reused within a call only: the step proposal and the
    /// controller's memory are kept; the dense output (of the old y) is not.
    fn set_y(&mut self, y: &[f64]) {
        self.state.y.copy_from_slice(y);
        self.dense_valid = false;
    }

    fn advance_to(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        obs: Option<Observations<'_>>,
    ) -> Result<(), IntegrationError> {
        on_grid(self.state.t, t_end, obs, |o| self.advance_impl(sys, t_end, max_steps, o))
    }

    fn interpolate(&self, t: f64, out: &mut [f64]) -> bool {
        self.dense_output(t, out)
    }

    fn save(&self) -> SavedIntegrator {
        M::wrap_saved(SavedErk { step: self.state.save_step(), err_old: self.err_old })
    }

    fn restore(&mut self, saved: &SavedIntegrator) -> Result<(), String> {
        let s = M::unwrap_saved(saved).ok_or_else(|| saved.wrong_method(M::NAME))?;
        s.step.check(self.state.dim())?;
        if !(s.err_old > 0.0) || !s.err_old.is_finite() {
            return Err(format!("saved integrator state has invalid error norm {}", s.err_old));
        }
        self.state.restore_step(&s.step);
        self.err_old = s.err_old;
        self.dense_valid = false;
        Ok(())
    }
}

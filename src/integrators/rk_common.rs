//! Pieces shared by the Runge–Kutta integrators: error norm and PI
//! step-size controller of the explicit pairs ([`super::Dopri5`],
//! [`super::Dop853`]); the counted right-hand side evaluation, the starting
//! step and the observation grid, which [`super::Radau5`] uses too.
//!
//! Nothing here allocates.

// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::{IntegrationError, Observations, OdeSystem, Stats, StepState, Tolerances};

/// Weighted RMS norm `sqrt(1/n Σ (e_i / (atol + rtol·max(|a_i|, |b_i|)))²)`.
#[inline]
pub(crate) fn wrms_norm(tol: &Tolerances, err: &[f64], a: &[f64], b: &[f64]) -> f64 {
    let n = err.len();
    if n == 0 {
        return 0.0;
    }
    let mut s = 0.0;
    for ((e, x), y) in err.iter().zip(a).zip(b) {
        let sk = tol.atol + tol.rtol * x.abs().max(y.abs());
        let q = e / sk;
        s += q * q;
    }
    (s / n as f64).sqrt()
}

/// Weighted RMS norm of `v` with weights `atol + rtol·|y_i|`.
#[inline]
fn wrms_norm1(tol: &Tolerances, v: &[f64], y: &[f64]) -> f64 {
    wrms_norm(tol, v, y, y)
}

#[inline]
pub(crate) fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Evaluate the right-hand side, count it and check the result is finite.
#[inline]
pub(crate) fn eval(
    sys: &mut dyn OdeSystem,
    stats: &mut Stats,
    t: f64,
    y: &[f64],
    out: &mut [f64],
) -> Result<(), IntegrationError> {
    sys.rhs(t, y, out);
    stats.rhs_evaluations += 1;
    if all_finite(out) {
        Ok(())
    } else {
        Err(IntegrationError::NonFinite { t })
    }
}

/// PI (Gustafsson) step-size controller in the form of Hairer's DOPRI5/DOP853
/// codes: `h_new = h · safety · err^(-α) · err_old^β`, factor limited to
/// `[fac_min, fac_max]`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Controller {
    pub alpha: f64,
    pub beta: f64,
    pub fac_min: f64,
    pub fac_max: f64,
}

pub(crate) const SAFETY: f64 = 0.9;
/// Lower bound of the remembered error norm (as in Hairer's codes).
pub(crate) const ERR_OLD_MIN: f64 = 1e-4;

impl Controller {
    /// `α = 1/q − 0.75 β` (q = order of the error estimator + 1), factor
    /// limits [0.2, 10] (Hairer's DOPRI5 defaults).
    pub(crate) fn new(q: f64, beta: f64) -> Self {
        Controller { alpha: 1.0 / q - 0.75 * beta, beta, fac_min: 0.2, fac_max: 10.0 }
    }

    /// Factor for an accepted step (`err <= 1`), PI form.
    #[inline]
    pub(crate) fn accept_factor(&self, err: f64, err_old: f64) -> f64 {
        let fac = SAFETY * err.powf(-self.alpha) * err_old.powf(self.beta);
        fac.clamp(self.fac_min, self.fac_max)
    }

    /// Factor for a rejected step (`err > 1`): I-controller, at most 1.
    #[inline]
    pub(crate) fn reject_factor(&self, err: f64) -> f64 {
        (SAFETY * err.powf(-self.alpha)).clamp(self.fac_min, 1.0)
    }
}

/// After an accepted step of length `h` with error norm `err`: counted, and
/// the next proposal `state.h` from the PI factor (capped at h right after
/// a rejection) through `shape(base, proposal)`, the lengths a method takes
/// (the proposal itself, or exprk's quantized lengths from `base`). A
/// shortened final step (`last`, h below the proposal) keeps the
/// unshortened proposal unless this step suggests a larger one, and keeps
/// the controller's memory `err_old` for the next call.
pub(crate) fn accept_step(
    state: &mut StepState,
    ctrl: &Controller,
    err_old: &mut f64,
    (h, err, rejected, last): (f64, f64, bool, bool),
    shape: impl Fn(f64, f64) -> f64,
) {
    state.stats.steps_accepted += 1;
    let mut h_new = h * ctrl.accept_factor(err, *err_old);
    if rejected {
        h_new = h_new.min(h);
    }
    if last && h < state.h {
        state.h = shape(state.h, state.h.max(h_new));
    } else {
        state.h = shape(h, h_new);
        *err_old = err.max(ERR_OLD_MIN);
    }
}

/// After a rejected step of length `h` with error norm `err` (> 1):
/// counted, and the retry's length `shape(h · reject factor)`; an error if
/// it falls below the round-off limit.
pub(crate) fn reject_step(
    state: &mut StepState,
    ctrl: &Controller,
    h: f64,
    err: f64,
    shape: impl Fn(f64) -> f64,
) -> Result<(), IntegrationError> {
    state.stats.steps_rejected += 1;
    state.h = shape(h * ctrl.reject_factor(err));
    if step_too_small(state.t, state.h) {
        return Err(IntegrationError::StepSizeTooSmall { t: state.t, h: state.h });
    }
    Ok(())
}

/// True if `h` is below the round-off limit at time `t`.
#[inline]
pub(crate) fn step_too_small(t: f64, h: f64) -> bool {
    !(h > 0.0) || 0.1 * h <= t.abs() * f64::EPSILON || t + h == t
}

/// Hairer's starting-step algorithm (Solving ODEs I, II.4). `f0 = f(t, y)`
/// must already be evaluated; `y1`, `f1` are scratch. `order` is the order
/// of the method, `h_max` an upper bound (the distance to `t_end`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn initial_step(
    sys: &mut dyn OdeSystem,
    stats: &mut Stats,
    tol: &Tolerances,
    order: f64,
    t: f64,
    y: &[f64],
    f0: &[f64],
    y1: &mut [f64],
    f1: &mut [f64],
    h_max: f64,
) -> Result<f64, IntegrationError> {
    let d0 = wrms_norm1(tol, y, y);
    let d1 = wrms_norm1(tol, f0, y);
    let mut h0 = if d0 <= 1e-10 || d1 <= 1e-10 { 1e-6 } else { 0.01 * d0 / d1 };
    h0 = h0.min(h_max);
    for ((a, &b), &c) in y1.iter_mut().zip(y).zip(f0) {
        *a = b + h0 * c;
    }
    eval(sys, stats, t + h0, y1, f1)?;
    // reuse y1 as difference f1 - f0
    for ((a, &b), &c) in y1.iter_mut().zip(f1.iter()).zip(f0) {
        *a = b - c;
    }
    let d2 = wrms_norm1(tol, y1, y) / h0;
    let dmax = d1.max(d2);
    let h1 = if dmax <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / dmax).powf(1.0 / order) };
    Ok((100.0 * h0).min(h1).min(h_max))
}

/// The observation grid `t_k = t_first + k·dt` restricted to a call's
/// interval `(t_start, t_end]`, with points within `1e-12` (relative) of an
/// interval end treated as lying on it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ObsGrid {
    t_first: f64,
    dt: f64,
    /// Next grid index to report.
    k: f64,
    /// Last index to report (inclusive), `k_last < k` means none.
    k_last: f64,
}

#[inline]
fn grid_tol(t: f64, dt: f64) -> f64 {
    1e-12 * t.abs().max(dt)
}

impl ObsGrid {
    pub(crate) fn new(t_start: f64, t_end: f64, t_first: f64, dt: f64) -> Result<Self, IntegrationError> {
        if !(dt > 0.0) || !dt.is_finite() || !t_first.is_finite() {
            return Err(IntegrationError::BadArgument(format!(
                "observation grid needs finite t_first and dt > 0 (got t_first = {t_first}, dt = {dt})"
            )));
        }
        let at = |k: f64| t_first + k * dt;
        // first k with t_k > t_start + tol
        let lo = t_start + grid_tol(t_start, dt);
        let mut k = ((lo - t_first) / dt).floor().max(0.0);
        while k > 0.0 && at(k - 1.0) > lo {
            k -= 1.0;
        }
        while at(k) <= lo {
            k += 1.0;
        }
        // last k with t_k <= t_end + tol
        let hi = t_end + grid_tol(t_end, dt);
        let mut k_last = ((hi - t_first) / dt).floor();
        while at(k_last + 1.0) <= hi {
            k_last += 1.0;
        }
        while k_last >= 0.0 && at(k_last) > hi {
            k_last -= 1.0;
        }
        Ok(ObsGrid { t_first, dt, k, k_last })
    }

    /// Next pending grid time, if any.
    #[inline]
    pub(crate) fn peek(&self) -> Option<f64> {
        if self.k <= self.k_last {
            Some(self.t_first + self.k * self.dt)
        } else {
            None
        }
    }

    #[inline]
    pub(crate) fn advance(&mut self) {
        self.k += 1.0;
    }
}

/// Run a call from `t` to `t_end` (`run`, the step loop with its checks)
/// with the observation grid of `obs`, if any. A bad grid is reported
/// first, unless `t_end` itself is bad (not finite, or before t: `run`
/// reports that, without a grid).
pub(crate) fn on_grid(
    t: f64,
    t_end: f64,
    obs: Option<Observations<'_>>,
    run: impl FnOnce(Observer<'_>) -> Result<(), IntegrationError>,
) -> Result<(), IntegrationError> {
    let Some(o) = obs else {
        return run(None);
    };
    if !t_end.is_finite() || t_end < t {
        return run(None);
    }
    let mut grid = ObsGrid::new(t, t_end, o.t_first, o.dt)?;
    run(Some((&mut grid, o.observe)))
}

/// Observation request passed down the step loop.
pub(crate) type Observer<'a> = Option<(&'a mut ObsGrid, &'a mut dyn FnMut(f64, &[f64]))>;

/// Report the grid points falling in the step `(t_old, t_new]`. `is_last`
/// marks the step that ends on the call's `t_end` (it then takes all
/// remaining points, which lie within round-off of `t_new`). Points at
/// `t_new` itself (exactly, or within the grid tolerance for the last step)
/// get the step-end value `y_new`; the others `interp(t, out)`.
#[inline]
pub(crate) fn report_step(
    grid: &mut ObsGrid,
    t_new: f64,
    is_last: bool,
    y_new: &[f64],
    buf: &mut [f64],
    observe: &mut dyn FnMut(f64, &[f64]),
    mut interp: impl FnMut(f64, &mut [f64]),
) {
    let tol_end = if is_last { grid_tol(t_new, grid.dt) } else { 0.0 };
    while let Some(tk) = grid.peek() {
        if !is_last && tk > t_new {
            break;
        }
        if tk == t_new || (is_last && (tk - t_new).abs() <= tol_end) || (is_last && tk > t_new) {
            observe(tk, y_new);
        } else {
            interp(tk, buf);
            observe(tk, buf);
        }
        grid.advance();
    }
}

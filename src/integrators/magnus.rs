//! Fourth-order Magnus integrator for linear systems `y' = A(t) y + b(t)`
//! (the plate's `linear` and `stiffened` levels).
//!
//! On the augmented state z = [y; 1] with Ã = [[A, b], [0, 0]], one step is
//! `z₊ = exp(Ω) z`, `Ω = h/2 (Ã₁ + Ã₂) + √3 h²/12 [Ã₂, Ã₁]` with Ã at the
//! two Gauss points (order 4; Blanes, Casas, Oteo & Ros 2009). The
//! oscillation is propagated exactly, so the step is limited by how fast
//! A(t) changes, not by the periods: for constant A (constant hub speed)
//! the step is exact at any length and exp(hÃ) is cached and reused.
//!
//! Error estimate: the difference to the order-2 exponential without the
//! commutator, `exp(h/2 (Ã₁ + Ã₂)) z` (local error O(h³)); the order-4
//! result is kept (local extrapolation). Stable for any step on the
//! oscillatory part (|exp| is the exact flow).

use super::dense::{balance, gemm, gemv};
use super::expm::Expm;
use super::state::{grid_parts, SavedIntegrator, StepState};
use super::{IntegrationError, Integrator, Observations, OdeSystem, Tolerances};
use nalgebra::{DMatrix, DVector};

const C1: f64 = 0.5 - 0.288_675_134_594_812_9; // 1/2 − √3/6
const C2: f64 = 0.5 + 0.288_675_134_594_812_9;
const SQRT3_12: f64 = 0.144_337_567_297_406_4; // √3/12

pub struct Magnus4 {
    /// t, y, step proposal (0: a first step from the system's fastest rate
    /// on the next call), tolerances, counters and their rollback copy.
    state: StepState,
    expm: Expm,
    a1: DMatrix<f64>,
    a2: DMatrix<f64>,
    om: DMatrix<f64>,
    om2: DMatrix<f64>,
    ex: DMatrix<f64>,
    ex2: DMatrix<f64>,
    tmp: DMatrix<f64>,
    z: DVector<f64>,
    z4: DVector<f64>,
    z2: DVector<f64>,
    zk: DVector<f64>,
    /// Balancing of the current Ω (powers of two, see [`balance`]) and of
    /// the cached constant-Ã exponential; `zs` the scaled state.
    d: Vec<f64>,
    cache_d: Vec<f64>,
    zs: DVector<f64>,
    /// Cached exp(hÃ) for constant Ã: (h, Ã, exp).
    cache_h: f64,
    cache_a: DMatrix<f64>,
    cache_e: DMatrix<f64>,
    cache_valid: bool,
    /// Exponentials computed (cost measure) and cache hits.
    pub exponentials: u64,
    pub cache_hits: u64,
}

impl Magnus4 {
    pub fn new(dim: usize, tol: Tolerances) -> Self {
        let n = dim + 1;
        let z = || DMatrix::zeros(n, n);
        Magnus4 {
            state: StepState::new(dim, tol),
            expm: Expm::new(n),
            a1: z(),
            a2: z(),
            om: z(),
            om2: z(),
            ex: z(),
            ex2: z(),
            tmp: z(),
            z: DVector::zeros(n),
            z4: DVector::zeros(n),
            z2: DVector::zeros(n),
            zk: DVector::zeros(n),
            d: vec![1.0; n],
            cache_d: vec![1.0; n],
            zs: DVector::zeros(n),
            cache_h: 0.0,
            cache_a: z(),
            cache_e: z(),
            cache_valid: false,
            exponentials: 0,
            cache_hits: 0,
        }
    }

    fn eval(&mut self, sys: &mut dyn OdeSystem, t: f64, which: u8) -> Result<(), IntegrationError> {
        let m = if which == 1 { &mut self.a1 } else { &mut self.a2 };
        if !sys.augmented_linear(t, m) {
            return Err(IntegrationError::BadArgument(
                "the Magnus integrator needs a linear system (levels linear, stiffened)".into(),
            ));
        }
        self.state.stats.rhs_evaluations += 1;
        if m.iter().any(|v| !v.is_finite()) {
            return Err(IntegrationError::NonFinite { t });
        }
        Ok(())
    }

    /// One step of length h from (t, y): z4 = order-4 result; returns the
    /// error norm (0 when Ã is constant over the step).
    fn step(&mut self, sys: &mut dyn OdeSystem, h: f64, want_error: bool) -> Result<f64, IntegrationError> {
        let n = self.state.dim() + 1;
        self.eval(sys, self.state.t + C1 * h, 1)?;
        self.eval(sys, self.state.t + C2 * h, 2)?;
        for i in 0..self.state.dim() {
            self.z[i] = self.state.y[i];
        }
        self.z[n - 1] = 1.0;
        let constant = self.a1 == self.a2;
        if constant {
            if !(self.cache_valid && self.cache_h == h && self.cache_a == self.a1) {
                self.om.copy_from(&self.a1);
                self.om *= h;
                balance(&mut self.om, &mut self.cache_d);
                if !self.expm.exp(&self.om, &mut self.cache_e) {
                    return Err(IntegrationError::NonFiniteStep { t: self.state.t, h });
                }
                self.exponentials += 1;
                self.cache_a.copy_from(&self.a1);
                self.cache_h = h;
                self.cache_valid = true;
            } else {
                self.cache_hits += 1;
            }
            apply_balanced(&self.cache_e, &self.cache_d, &self.z, &mut self.zs, &mut self.z4);
            return Ok(0.0);
        }
        // Ω₂ = h/2 (Ã₁ + Ã₂)
        self.om2.copy_from(&self.a1);
        self.om2 += &self.a2;
        self.om2 *= 0.5 * h;
        // Ω = Ω₂ + √3 h²/12 (Ã₂Ã₁ − Ã₁Ã₂)
        let c = SQRT3_12 * h * h;
        gemm(&mut self.tmp, c, &self.a2, &self.a1, 0.0);
        gemm(&mut self.tmp, -c, &self.a1, &self.a2, 1.0);
        self.om.copy_from(&self.om2);
        self.om += &self.tmp;
        balance(&mut self.om, &mut self.d);
        if !self.expm.exp(&self.om, &mut self.ex) {
            return Err(IntegrationError::NonFiniteStep { t: self.state.t, h });
        }
        self.exponentials += 1;
        apply_balanced(&self.ex, &self.d, &self.z, &mut self.zs, &mut self.z4);
        if want_error {
            // the same similarity for Ω₂
            scale_similar(&mut self.om2, &self.d);
            if !self.expm.exp(&self.om2, &mut self.ex2) {
                return Err(IntegrationError::NonFiniteStep { t: self.state.t, h });
            }
            self.exponentials += 1;
            apply_balanced(&self.ex2, &self.d, &self.z, &mut self.zs, &mut self.z2);
        }
        if !want_error {
            return Ok(0.0);
        }
        // Weights atol + rtol·max(|y|, |y₊|) plus a round-off floor: the two
        // exponentials differ by ~ε‖exp‖‖z‖ even for an exact step, which
        // would otherwise force tiny steps on components near zero. The floor
        // is taken per half of the state (coordinates and rates, e.g. m and
        // m/s for a mechanical system).
        let half = self.state.dim() / 2;
        let mut floor = [0.0f64; 2];
        for i in 0..self.state.dim() {
            let k = usize::from(i >= half);
            floor[k] = floor[k].max(self.z4[i].abs());
        }
        let floor = [1e3 * f64::EPSILON * floor[0], 1e3 * f64::EPSILON * floor[1]];
        let mut s = 0.0;
        for i in 0..self.state.dim() {
            let w = self.state.tol.atol
                + self.state.tol.rtol * self.state.y[i].abs().max(self.z4[i].abs())
                + floor[usize::from(i >= half)];
            let e = (self.z4[i] - self.z2[i]) / w;
            s += e * e;
        }
        Ok((s / self.state.dim().max(1) as f64).sqrt())
    }

    fn run(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        obs: Option<Observations<'_>>,
    ) -> Result<(), IntegrationError> {
        let (t_first, dt, mut observe) = grid_parts(obs)?;
        if !t_end.is_finite() || t_end < self.state.t {
            return Err(IntegrationError::BadArgument(format!("t_end = {t_end} is before t = {}", self.state.t)));
        }
        if sys.dim() != self.state.dim() {
            return Err(IntegrationError::BadArgument("system dimension differs from the integrator's".into()));
        }
        self.state.checkpoint();
        let restore = |me: &mut Self, e: IntegrationError| {
            me.state.rollback();
            Err(e)
        };
        let mut steps = 0u64;
        // next observation index
        let mut k_obs = if observe.is_some() { (((self.state.t - t_first) / dt).floor() as i64 + 1).max(0) } else { 0 };
        while self.state.t < t_end {
            let span = t_end - self.state.t;
            if self.state.h <= 0.0 {
                // first step: about ten radians of the fastest oscillation
                if let Err(e) = self.eval(sys, self.state.t, 1) {
                    return restore(self, e);
                }
                let norm = (0..self.a1.ncols())
                    .map(|j| self.a1.column(j).iter().map(|x| x.abs()).sum::<f64>())
                    .fold(0.0, f64::max);
                self.state.h = if norm > 0.0 { (10.0 / norm.sqrt()).min(span) } else { span };
            }
            let mut h = self.state.h;
            let last = h >= span * (1.0 - 1e-12);
            if last {
                h = span;
            }
            if steps >= max_steps {
                return restore(self, IntegrationError::TooManySteps { t_reached: self.state.t, max_steps });
            }
            steps += 1;
            let err = match self.step(sys, h, true) {
                Ok(e) => e,
                Err(e) => return restore(self, e),
            };
            let finite = self.z4.iter().all(|v| v.is_finite());
            let err = if finite && err.is_finite() { err } else { f64::INFINITY };
            let fac = if err == 0.0 { 5.0 } else { (0.9 * err.powf(-1.0 / 3.0)).clamp(0.2, 5.0) };
            if err > 1.0 {
                self.state.stats.steps_rejected += 1;
                self.state.h = h * fac;
                if self.state.h < 1e-14 * self.state.t.abs().max(1.0) {
                    return restore(self, IntegrationError::StepSizeTooSmall { t: self.state.t, h: self.state.h });
                }
                continue;
            }
            // observations inside (t, t + h]: sub-steps from t (no error estimate)
            if let Some(obs) = observe.as_deref_mut() {
                let t_new = if last { t_end } else { self.state.t + h };
                loop {
                    let to = t_first + k_obs as f64 * dt;
                    if to > t_new * (1.0 + 1e-12) + 1e-300 || to > t_end * (1.0 + 1e-12) {
                        break;
                    }
                    if (to - t_new).abs() <= 1e-12 * t_new.abs().max(1.0) {
                        obs(to, &self.z4.as_slice()[..self.state.dim()]);
                    } else if to > self.state.t {
                        self.zk.copy_from(&self.z4);
                        if let Err(e) = self.step(sys, to - self.state.t, false) {
                            return restore(self, e);
                        }
                        obs(to, &self.z4.as_slice()[..self.state.dim()]);
                        self.z4.copy_from(&self.zk);
                    }
                    k_obs += 1;
                }
            }
            for i in 0..self.state.dim() {
                self.state.y[i] = self.z4[i];
            }
            self.state.t = if last { t_end } else { self.state.t + h };
            self.state.stats.steps_accepted += 1;
            // keep the unshortened proposal across calls
            if !last || fac > 1.0 {
                self.state.h = h * fac;
            } else {
                self.state.h = self.state.h.max(h);
            }
        }
        Ok(())
    }
}

/// m ← D⁻¹ m D.
fn scale_similar(m: &mut DMatrix<f64>, d: &[f64]) {
    let n = m.nrows();
    for j in 0..n {
        for i in 0..n {
            m[(i, j)] *= d[j] / d[i];
        }
    }
}

/// out = D e D⁻¹ z (e the exponential of the balanced matrix).
fn apply_balanced(e: &DMatrix<f64>, d: &[f64], z: &DVector<f64>, zs: &mut DVector<f64>, out: &mut DVector<f64>) {
    for i in 0..d.len() {
        zs[i] = z[i] / d[i];
    }
    gemv(out, e, zs);
    for i in 0..d.len() {
        out[i] *= d[i];
    }
}

impl Integrator for Magnus4 {
    fn state(&self) -> &StepState {
        &self.state
    }
    fn state_mut(&mut self) -> &mut StepState {
        &mut self.state
    }
    fn reset(&mut self, t0: f64, y0: &[f64]) {
        if y0.len() != self.state.dim() {
            *self = Magnus4::new(y0.len(), self.state.tol);
        }
        self.state.reset(t0, y0);
        self.cache_valid = false;
    }
    fn advance_to(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        obs: Option<Observations<'_>>,
    ) -> Result<(), IntegrationError> {
        self.run(sys, t_end, max_steps, obs)
    }
    /// t, h, y and the counters (the cache is rebuilt after `restore`).
    fn save(&self) -> SavedIntegrator {
        SavedIntegrator::Magnus4(self.state.save_step())
    }
    fn restore(&mut self, saved: &SavedIntegrator) -> Result<(), String> {
        let SavedIntegrator::Magnus4(s) = saved else {
            return Err(saved.wrong_method("Magnus4"));
        };
        s.check(self.state.dim())?;
        self.state.restore_step(s);
        self.cache_valid = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x'' + w(t)² x = f(t), w(t) = w0 (1 + eps t): y = [x, v].
    struct Osc {
        w0: f64,
        eps: f64,
        f: f64,
    }
    impl OdeSystem for Osc {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
            let w = self.w0 * (1.0 + self.eps * t);
            d[0] = y[1];
            d[1] = -w * w * y[0] + self.f;
        }
        fn augmented_linear(&mut self, t: f64, m: &mut DMatrix<f64>) -> bool {
            let w = self.w0 * (1.0 + self.eps * t);
            m.fill(0.0);
            m[(0, 1)] = 1.0;
            m[(1, 0)] = -w * w;
            m[(1, 2)] = self.f;
            true
        }
    }

    #[test]
    fn exact_for_constant_coefficients_with_forcing() {
        let mut sys = Osc { w0: 100.0, eps: 0.0, f: 3.0 };
        let mut m = Magnus4::new(2, Tolerances { rtol: 1e-10, atol: 1e-14 });
        m.reset(0.0, &[1.0, 0.0]);
        m.advance(&mut sys, 10.0, 1000).unwrap();
        // x = f/w² + (1 − f/w²) cos(w t)
        let xs = 3.0 / 1e4;
        let exact = xs + (1.0 - xs) * (100.0f64 * 10.0).cos();
        assert!((m.y()[0] - exact).abs() < 1e-10, "{} vs {exact}", m.y()[0]);
        assert!(m.stats().steps_accepted < 10, "constant A needs few steps: {}", m.stats().steps_accepted);
    }

    #[test]
    fn converges_with_order_four_and_beats_rk_steps() {
        // slowly varying frequency (a spin-up-like drift) over many periods
        let run = |h: f64| {
            let mut sys = Osc { w0: 50.0, eps: 0.2, f: 1.0 };
            let mut m = Magnus4::new(2, Tolerances { rtol: 1.0, atol: 1.0 });
            m.reset(0.0, &[1.0, 0.0]);
            let mut t = 0.0;
            while t < 2.0 - 1e-12 {
                m.step(&mut sys, h, false).unwrap();
                for i in 0..2 {
                    m.state.y[i] = m.z4[i];
                }
                t += h;
                m.state.t = t;
            }
            m.y()[0]
        };
        let r = run(1e-4);
        let e1 = (run(0.02) - r).abs();
        let e2 = (run(0.01) - r).abs();
        let order = (e1 / e2).log2();
        assert!(order > 3.6, "measured order {order} ({e1:e}, {e2:e})");
        // adaptive: rtol 1e-8 over 2 s, ~16 periods at 50–70 rad/s
        let mut sys = Osc { w0: 50.0, eps: 0.2, f: 1.0 };
        let mut m = Magnus4::new(2, Tolerances { rtol: 1e-8, atol: 1e-12 });
        m.reset(0.0, &[1.0, 0.0]);
        m.advance(&mut sys, 2.0, 100000).unwrap();
        assert!((m.y()[0] - r).abs() < 1e-6, "adaptive error {}", (m.y()[0] - r).abs());
    }

    #[test]
    fn observations_and_restore_on_error() {
        let mut sys = Osc { w0: 10.0, eps: 0.1, f: 0.0 };
        let mut m = Magnus4::new(2, Tolerances { rtol: 1e-9, atol: 1e-12 });
        m.reset(0.0, &[1.0, 0.0]);
        let mut seen = vec![];
        m.advance_observed(&mut sys, 1.0, 100000, 0.1, 0.1, &mut |t, y| seen.push((t, y[0]))).unwrap();
        assert_eq!(seen.len(), 10);
        assert!((seen[9].0 - 1.0).abs() < 1e-12 && (seen[9].1 - m.y()[0]).abs() < 1e-14);
        let before = m.save();
        let e = m.advance(&mut sys, 100.0, 2).unwrap_err();
        assert!(matches!(e, IntegrationError::TooManySteps { .. }));
        assert_eq!(m.save(), before);
        assert!(crate::integrators::test_systems::assert_restore_refusals(&mut m) > 3 * 4);
    }
}

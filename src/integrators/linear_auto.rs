//! `auto` at the linear levels: the cached exponential ([`CachedExp`]) while
//! it is cheaper than an explicit method, DOP853 ([`Dop853`]) otherwise,
//! switching at run time by a deterministic operation-count model (so a
//! run, and an FMU state restored into it, repeats bit for bit).
//!
//! Why: [`CachedExp`] costs `(2K + K(K+1)/2 + 1) N²` flops a step (N =
//! dim + 1, K the number of time-varying terms) and
//! `(7 + 30 K + 15 K(K+1)) N³` per cache rebuild (its exponentials' block
//! products run ~3× faster per flop);
//! it wins by far when the hub changes slowly against the step (the paper's
//! spin-up: one step per 1 ms doStep, one rebuild per many steps), and loses
//! when the coefficients move fast (a spin-up to twice the first natural
//! frequency in a few periods rebuilds every few steps). DOP853 on these
//! oscillatory systems is held by its stability limit, about
//! `ρ h ≤ 4.4` (ρ the fastest rate, measured on the paper scene), i.e.
//! `ρ/4.4 · 12 N²` flops per second.
//!
//! Policy: start with the cached exponential, telling it DOP853's cost
//! rate; when a cache rebuild would make it more than twice as dear as
//! DOP853 (amortised over the steps since its last rebuild) it stops early
//! and DOP853 takes the state over for the rest of the call. The
//! exponential is tried again as soon as every coefficient changes at most a
//! quarter as fast as when it gave up (e.g. the end of a spin-up), or at the
//! latest after a stretch of simulated time that starts at four times the
//! stretch it lasted and grows fourfold at every failed retry.
//! Long observed calls are cut every 32 observation points so a retry can
//! happen inside them.
//!
//! On an error the state (t, y) is what it was before the call; if the call
//! had switched integrators, the step-size history is not (the exponential
//! restarts from (t, y)).

use super::cexp::CachedExp;
use super::dop853::Dop853;
use super::state::{check_count, grid_parts, SavedActive, SavedIntegrator, SavedLinearAuto};
use super::{IntegrationError, Integrator, Observations, Observer, OdeSystem, Stats, StepState, Tolerances};

pub struct LinearAuto {
    dim: usize,
    cexp: CachedExp,
    dop: Dop853,
    /// True while DOP853 integrates.
    on_dop: bool,
    /// Since the current integrator took over: start time, its step and
    /// rebuild counters then.
    since_t: f64,
    since_steps: u64,
    since_rebuilds: u64,
    /// Simulated time after which DOP853 hands back to the exponential.
    retry_after: f64,
    /// Length of the next DOP853 stretch (s).
    retry_span: f64,
    /// Counters of the integrators no longer active, kept for `stats`.
    base: Stats,
    /// Switches so far (either way).
    pub switches: u64,
    ybuf: Vec<f64>,
    y0: Vec<f64>,
    /// |dc_k/dt| when the exponential gave up, and scratch.
    rate_fail: Vec<f64>,
    ca: Vec<f64>,
    cb: Vec<f64>,
}

impl LinearAuto {
    pub fn new(dim: usize, tol: Tolerances) -> Self {
        LinearAuto {
            dim,
            cexp: CachedExp::new(dim, tol),
            dop: Dop853::new(dim, tol),
            on_dop: false,
            since_t: 0.0,
            since_steps: 0,
            since_rebuilds: 0,
            retry_after: f64::INFINITY,
            retry_span: 0.0,
            base: Stats::default(),
            switches: 0,
            ybuf: vec![0.0; dim],
            y0: vec![0.0; dim],
            rate_fail: Vec::new(),
            ca: Vec::new(),
            cb: Vec::new(),
        }
    }

    /// |c_k(t1) − c_k(t0)| / (t1 − t0) into `cb` (and into `rate_fail`
    /// when `into_fail`). No allocation after the first call.
    fn rates(&mut self, sys: &mut dyn OdeSystem, t0: f64, t1: f64, into_fail: bool) {
        let k = sys.linear_terms();
        if self.ca.len() != k {
            self.ca = vec![0.0; k];
            self.cb = vec![0.0; k];
        }
        if self.rate_fail.len() != k {
            self.rate_fail = vec![0.0; k];
        }
        sys.linear_coefficients(t0, &mut self.ca);
        sys.linear_coefficients(t1, &mut self.cb);
        let dt = t1 - t0;
        for j in 0..k {
            self.cb[j] = (self.cb[j] - self.ca[j]).abs() / dt;
        }
        if into_fail {
            self.rate_fail.copy_from_slice(&self.cb);
        }
    }

    /// Which integrator is active ("cexp" or "dop853").
    pub fn active(&self) -> &'static str {
        if self.on_dop {
            "dop853"
        } else {
            "cexp"
        }
    }

    fn current(&mut self) -> &mut dyn Integrator {
        if self.on_dop {
            &mut self.dop
        } else {
            &mut self.cexp
        }
    }

    fn add_stats(base: &mut Stats, s: Stats) {
        // counters of restored states are bounded (≤ MAX_SAVED_COUNT = 2^53) by the restores
        base.steps_accepted = base.steps_accepted.saturating_add(s.steps_accepted);
        base.steps_rejected = base.steps_rejected.saturating_add(s.steps_rejected);
        base.rhs_evaluations = base.rhs_evaluations.saturating_add(s.rhs_evaluations);
        base.jacobian_evaluations = base.jacobian_evaluations.saturating_add(s.jacobian_evaluations);
        base.lu_decompositions = base.lu_decompositions.saturating_add(s.lu_decompositions);
        base.modal_products = base.modal_products.saturating_add(s.modal_products);
    }

    /// Hand (t, y) to the other integrator; `leg` is the length of the call
    /// in progress (the shortest DOP853 stretch is four of them).
    fn switch(&mut self, leg: f64) {
        let t = self.current().t();
        let mut y = std::mem::take(&mut self.ybuf);
        y.clear();
        y.extend_from_slice(self.current().y());
        let st = self.current().stats();
        Self::add_stats(&mut self.base, st);
        self.on_dop = !self.on_dop;
        self.switches += 1;
        if self.on_dop {
            // the exponential lasted t − since_t: retry after 4× that, doubling
            let lasted = (t - self.since_t).max(0.0).max(leg);
            self.retry_span = if self.retry_span > 0.0 { 4.0 * self.retry_span } else { 4.0 * lasted };
            self.retry_after = t + self.retry_span.max(1e-6 * t.abs().max(1.0));
            self.dop.reset(t, &y);
        } else {
            self.retry_after = f64::INFINITY;
            self.cexp.reset(t, &y);
        }
        self.ybuf = y;
        self.since_t = t;
        self.since_steps = 0;
        self.since_rebuilds = 0;
    }

    /// DOP853's cost rate per unit of ρ (flops per simulated second per
    /// 1/s) on these systems: stability-limited at ρh ≈ 4.4, 12 evaluations
    /// of ~N² flops a step.
    fn dop_per_rho(&self) -> f64 {
        let n = (self.dim + 1) as f64;
        12.0 * n * n / 4.4
    }

    /// Advance the active integrator to `to` (observing when asked), handing
    /// over to DOP853 if the exponential stops early. `first`: the first
    /// observation time not yet observed.
    fn leg(
        &mut self,
        sys: &mut dyn OdeSystem,
        to: f64,
        max_steps: u64,
        obs: Option<(f64, f64, &mut Observer)>,
    ) -> Result<(), IntegrationError> {
        let t_start = self.t();
        let mut y0 = std::mem::take(&mut self.y0);
        y0.clear();
        y0.extend_from_slice(self.y());
        self.y0 = y0;
        let mut obs = obs;
        let before = self.stats();
        let run = |me: &mut Self, sys: &mut dyn OdeSystem, max: u64, obs: &mut Option<(f64, f64, &mut Observer)>| {
            let integ: &mut dyn Integrator = if me.on_dop { &mut me.dop } else { &mut me.cexp };
            match obs {
                Some((first, dt, f)) => integ.advance_observed(sys, to, max, *first, *dt, &mut **f),
                None => integ.advance(sys, to, max),
            }
        };
        if !self.on_dop {
            self.cexp.rival_per_rho = self.dop_per_rho();
        }
        run(self, sys, max_steps, &mut obs)?;
        let mut t_dop = t_start;
        if !self.on_dop && self.cexp.stopped_early && self.cexp.t() < to {
            let ts = self.cexp.t();
            let back = if ts > t_start { t_start } else { ts - self.cexp.proposed_step().unwrap_or(to - ts) };
            self.rates(sys, back, ts, true);
            t_dop = ts;
            self.switch(to - t_start);
            let used = {
                let s = self.stats();
                s.steps_accepted + s.steps_rejected - before.steps_accepted - before.steps_rejected
            };
            if let Some((first, dt, _)) = obs.as_mut() {
                // next observation after t (the exponential observes where it lands)
                let t = self.t();
                let k = ((t - *first) / *dt).round();
                let kk = if k >= 0.0 && (*first + k * *dt - t).abs() <= 1e-9 * *dt {
                    k + 1.0
                } else {
                    (((t - *first) / *dt).floor() + 1.0).max(0.0)
                };
                *first += kk * *dt;
            }
            if let Err(e) = run(self, sys, max_steps.saturating_sub(used).max(1), &mut obs) {
                // back to the state before the call, with the exponential
                self.on_dop = false;
                self.cexp.reset(t_start, &self.y0);
                self.mark_since();
                return Err(e);
            }
        }
        if self.on_dop {
            let t = self.t();
            let mut calm = false;
            if t > t_dop && !self.rate_fail.is_empty() {
                self.rates(sys, t_dop, t, false);
                calm = self.cb.iter().zip(&self.rate_fail).all(|(now, fail)| *now <= 0.25 * fail);
            }
            if calm || t >= self.retry_after {
                self.switch(to - t_start);
            }
        }
        Ok(())
    }

    fn mark_since(&mut self) {
        let st = self.cexp.stats();
        self.since_steps = st.steps_accepted + st.steps_rejected;
        self.since_rebuilds = self.cexp.rebuilds;
    }
}

impl Integrator for LinearAuto {
    /// The active integrator's state: its t, y and step proposal are this
    /// one's (the counters are not: see `stats`).
    fn state(&self) -> &StepState {
        if self.on_dop {
            self.dop.state()
        } else {
            self.cexp.state()
        }
    }
    fn state_mut(&mut self) -> &mut StepState {
        if self.on_dop {
            self.dop.state_mut()
        } else {
            self.cexp.state_mut()
        }
    }
    fn reset(&mut self, t0: f64, y0: &[f64]) {
        if y0.len() != self.dim {
            self.dim = y0.len();
            self.ybuf = vec![0.0; self.dim];
            self.y0 = vec![0.0; self.dim];
        }
        self.cexp.reset(t0, y0);
        self.dop.reset(t0, y0);
        self.on_dop = false;
        self.since_t = t0;
        self.retry_after = f64::INFINITY;
        self.retry_span = 0.0;
        self.base = Stats::default();
        self.switches = 0;
        self.mark_since();
    }
    /// The active integrator's y (the other takes the state over at a switch).
    fn set_y(&mut self, y: &[f64]) {
        if self.on_dop {
            self.dop.set_y(y);
        } else {
            self.cexp.set_y(y);
        }
    }
    /// Both integrators' tolerances.
    fn set_tolerances(&mut self, tol: Tolerances) {
        self.cexp.set_tolerances(tol);
        self.dop.set_tolerances(tol);
    }
    /// The counters of every integrator used since `reset`.
    fn stats(&self) -> Stats {
        let mut s = self.base;
        Self::add_stats(&mut s, if self.on_dop { self.dop.stats() } else { self.cexp.stats() });
        s
    }
    fn advance_to(
        &mut self,
        sys: &mut dyn OdeSystem,
        t_end: f64,
        max_steps: u64,
        obs: Option<Observations<'_>>,
    ) -> Result<(), IntegrationError> {
        let (t_first, dt, observe) = grid_parts(obs)?;
        let Some(observe) = observe else {
            return self.leg(sys, t_end, max_steps, None);
        };
        // cut every SLICE observation points (the grid continues from the
        // first point not yet observed) so that a retry can happen inside
        const SLICE: f64 = 32.0;
        // first grid index past t (points within a few ulp of t count as
        // observed, as in the integrators)
        let tiny = 4.0 * f64::EPSILON * self.t().abs().max(1e-300);
        let mut k0 = (((self.t() - t_first) / dt).floor() + 1.0).max(0.0);
        while k0 > 0.0 && t_first + (k0 - 1.0) * dt > self.t() + tiny {
            k0 -= 1.0;
        }
        while t_first + k0 * dt <= self.t() + tiny {
            k0 += 1.0;
        }
        let mut used = 0u64;
        while self.t() < t_end {
            let first = t_first + k0 * dt;
            let t_slice = t_first + (k0 + SLICE - 1.0) * dt;
            let to = if t_slice < t_end * (1.0 - 1e-12) { t_slice } else { t_end };
            let before = self.stats();
            self.leg(sys, to, max_steps.saturating_sub(used).max(1), Some((first, dt, &mut *observe)))?;
            let after = self.stats();
            used += after.steps_accepted + after.steps_rejected - before.steps_accepted - before.steps_rejected;
            if used >= max_steps && self.t() < t_end {
                return Err(IntegrationError::TooManySteps { t_reached: self.t(), max_steps });
            }
            k0 += SLICE;
        }
        Ok(())
    }
    fn interpolate(&self, t: f64, out: &mut [f64]) -> bool {
        self.on_dop && self.dop.interpolate(t, out)
    }
    /// The switching state, the counters of the stretches before the
    /// active one and the active integrator's state (DOP853 or the cached
    /// exponential: the variant of `inner`).
    fn save(&self) -> SavedIntegrator {
        SavedIntegrator::LinearAuto(SavedLinearAuto {
            since_t: self.since_t,
            since_steps: self.since_steps,
            since_rebuilds: self.since_rebuilds,
            retry_after: self.retry_after.is_finite().then_some(self.retry_after),
            retry_span: self.retry_span,
            switches: self.switches,
            base: self.base,
            cexp_rebuilds: self.cexp.rebuilds,
            rate_fail: self.rate_fail.clone(),
            inner: SavedActive::from_saved(if self.on_dop { self.dop.save() } else { self.cexp.save() })
                .expect("DOP853 and the cached exponential save their own variants"),
        })
    }
    fn restore(&mut self, saved: &SavedIntegrator) -> Result<(), String> {
        let SavedIntegrator::LinearAuto(s) = saved else {
            return Err(saved.wrong_method("LinearAuto"));
        };
        let on_dop = matches!(s.inner, SavedActive::Dop853(_));
        let finite = |x: f64| x.is_finite();
        if !finite(s.since_t)
            || !s.retry_after.is_none_or(finite)
            || !finite(s.retry_span)
            || s.rate_fail.len() > 64
            || !s.rate_fail.iter().all(|x| x.is_finite())
        {
            return Err(format!(
                "auto-integrator state: non-finite times or rates, or {} rates (at most 64)",
                s.rate_fail.len()
            ));
        }
        // all own fields checked before anything changes
        for (what, n) in [
            ("auto-integrator step count", s.since_steps),
            ("auto-integrator rebuild count", s.since_rebuilds),
            ("auto-integrator switch count", s.switches),
            ("auto-integrator accepted-step counter", s.base.steps_accepted),
            ("auto-integrator rejected-step counter", s.base.steps_rejected),
            ("auto-integrator rhs-evaluation counter", s.base.rhs_evaluations),
            ("auto-integrator Jacobian-evaluation counter", s.base.jacobian_evaluations),
            ("auto-integrator LU-decomposition counter", s.base.lu_decompositions),
            ("auto-integrator modal-product counter", s.base.modal_products),
            ("cached-exponential rebuild count", s.cexp_rebuilds),
        ] {
            check_count(what, n)?;
        }
        let inner = s.inner.to_saved();
        if on_dop {
            self.dop.restore(&inner)?;
        } else {
            self.cexp.restore(&inner)?;
        }
        self.on_dop = on_dop;
        self.since_t = s.since_t;
        self.since_steps = s.since_steps;
        self.since_rebuilds = s.since_rebuilds;
        self.retry_after = s.retry_after.unwrap_or(f64::INFINITY);
        self.retry_span = s.retry_span.max(0.0);
        self.switches = s.switches;
        self.base = s.base;
        self.cexp.rebuilds = s.cexp_rebuilds;
        self.rate_fail.clone_from(&s.rate_fail);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// x'' + (w² + ω² s) x = −ω̇ f (two modes, coupled), ω(t) = Ω t²/(2T)
    /// for t < T then Ω: a spin-up whose speed decides who should integrate.
    struct Spin {
        b: Vec<DMatrix<f64>>,
        omega: f64,
        t_ramp: f64,
    }
    impl Spin {
        fn new(omega: f64, t_ramp: f64) -> Spin {
            let mut b: Vec<DMatrix<f64>> = (0..4).map(|_| DMatrix::zeros(5, 5)).collect();
            b[0][(0, 2)] = 1.0;
            b[0][(1, 3)] = 1.0;
            b[0][(2, 0)] = -400.0;
            b[0][(3, 1)] = -4.0e8; // ω₂ = 2e4 rad/s: ρh ≈ 20 at 1 ms, as the paper plate's (3,3) mode
            b[0][(2, 1)] = 30.0;
            b[0][(3, 0)] = 30.0;
            b[2][(2, 0)] = -1.0;
            b[2][(3, 1)] = -0.2;
            b[3][(2, 4)] = -0.01;
            b[3][(3, 4)] = -0.002;
            Spin { b, omega, t_ramp }
        }
        fn hub(&self, t: f64) -> (f64, f64) {
            if t < self.t_ramp {
                (self.omega * t * t / (2.0 * self.t_ramp), self.omega * t / self.t_ramp)
            } else {
                (self.omega * (t - 0.5 * self.t_ramp), self.omega)
            }
        }
    }
    impl OdeSystem for Spin {
        fn dim(&self) -> usize {
            4
        }
        fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
            let mut c = [0.0; 4];
            self.linear_coefficients(t, &mut c);
            for i in 0..4 {
                dydt[i] = (0..4)
                    .map(|k| c[k] * (self.b[k][(i, 4)] + (0..4).map(|j| self.b[k][(i, j)] * y[j]).sum::<f64>()))
                    .sum();
            }
        }
        fn linear_terms(&self) -> usize {
            4
        }
        fn linear_term(&self, k: usize, m: &mut DMatrix<f64>) {
            m.copy_from(&self.b[k]);
        }
        fn linear_coefficients(&mut self, t: f64, c: &mut [f64]) {
            let (w, wd) = self.hub(t);
            c.copy_from_slice(&[1.0, w, w * w, wd]);
        }
    }

    const TOL: Tolerances = Tolerances { rtol: 1e-8, atol: 1e-12 };
    const Y0: [f64; 4] = [1e-3, 0.0, 0.0, 0.0];

    fn run(integ: &mut dyn Integrator, sys: &mut Spin, t_end: f64) -> Vec<f64> {
        integ.reset(0.0, &Y0);
        let mut w = Vec::new();
        integ.advance_observed(sys, t_end, 100_000_000, 1e-3, 1e-3, &mut |_t, y| w.push(y[0])).unwrap();
        w
    }

    fn rel_err(a: &[f64], b: &[f64]) -> f64 {
        assert_eq!(a.len(), b.len());
        let s = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / s
    }

    /// A slow spin-up (the paper's kind): the exponential keeps it, and
    /// agrees with DOP853 at rtol 1e-12 to 1e-6; a fast one (speed² reaches
    /// the first stiffness within 0.2 s): it hands over to DOP853, and is as
    /// accurate as DOP853 alone at the same tolerance (whose global error on
    /// this stiff oscillator is itself ~1e-6 at rtol 1e-8).
    #[test]
    fn keeps_the_exponential_when_slow_hands_over_when_fast() {
        for (omega, t_ramp, expect_switch) in [(0.5, 10.0, false), (400.0, 0.2, true)] {
            let mut sys = Spin::new(omega, t_ramp);
            let reference = run(&mut Dop853::new(4, Tolerances { rtol: 1e-12, atol: 1e-16 }), &mut sys, 0.5);
            let plain = rel_err(&run(&mut Dop853::new(4, TOL), &mut sys, 0.5), &reference);
            let mut auto = LinearAuto::new(4, TOL);
            let w = run(&mut auto, &mut sys, 0.5);
            let err = rel_err(&w, &reference);
            println!(
                "Ω {omega}: error {err:.2e} (DOP853 alone {plain:.2e}), {} switches, active {}, {} cexp rebuilds, {:?}",
                auto.switches,
                auto.active(),
                auto.cexp.rebuilds,
                auto.stats()
            );
            assert!(err < 1e-6 || err < 10.0 * plain, "Ω {omega}: error {err:e}, DOP853 alone {plain:e}");
            assert_eq!(auto.switches > 0, expect_switch, "Ω {omega}: {} switches", auto.switches);
        }
    }

    /// save → restore in the middle of a run continues bit for bit, whether
    /// the state was taken on the exponential or on DOP853.
    #[test]
    fn save_restore_bit_identical_in_both_modes() {
        let mut modes = Vec::new();
        for (omega, t_ramp) in [(0.5, 10.0), (400.0, 0.2)] {
            let mut sys = Spin::new(omega, t_ramp);
            let mut a = LinearAuto::new(4, TOL);
            a.reset(0.0, &Y0);
            for k in 1..=300 {
                a.advance(&mut sys, k as f64 * 1e-3, 1_000_000).unwrap();
            }
            let saved = a.save();
            modes.push(a.active());
            let mut b = LinearAuto::new(4, TOL);
            b.restore(&saved).unwrap();
            assert_eq!(a.active(), b.active());
            for k in 301..=500 {
                a.advance(&mut sys, k as f64 * 1e-3, 1_000_000).unwrap();
                b.advance(&mut sys, k as f64 * 1e-3, 1_000_000).unwrap();
                let bits = |x: &LinearAuto| x.y().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "Ω {omega}, call {k}");
            }
            assert_eq!(a.stats(), b.stats());
            let mut bad = saved.clone();
            bad.step_mut().y.pop();
            assert!(LinearAuto::new(4, TOL).restore(&bad).is_err());
            assert!(crate::integrators::test_systems::assert_restore_refusals(&mut b) > 3 * 4);
        }
        assert_eq!(modes, ["cexp", "dop853"], "the states were not taken in both modes");
    }
}

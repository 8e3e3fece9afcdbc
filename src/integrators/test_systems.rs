//! Test problems shared by the integrator unit tests.

use super::{Integrator, OdeSystem, SavedErk, SavedIntegrator, MAX_SAVED_COUNT};

/// Reproducible pseudo-random numbers in [lo, lo + 2) (xorshift64), for the
/// dense-kernel tests' matrices.
pub(crate) fn uniform(mut seed: u64, lo: f64) -> impl FnMut() -> f64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed % 20000) as f64 / 10000.0 + lo
    }
}

/// y' = λ y
pub(crate) struct Linear {
    pub lambda: f64,
}
impl OdeSystem for Linear {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = self.lambda * y[0];
    }
}

/// x'' = −ω² x as (x, v)
pub(crate) struct Harmonic {
    pub omega: f64,
}
impl OdeSystem for Harmonic {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[1];
        d[1] = -self.omega * self.omega * y[0];
    }
}

/// Harmonic oscillator (ω = 1) whose right-hand side is NaN from `t_bad` on.
pub(crate) struct Blowup {
    pub t_bad: f64,
}
impl OdeSystem for Blowup {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[1];
        d[1] = if t >= self.t_bad { f64::NAN } else { -y[0] };
    }
}

/// y' = y² (blows up at t = 1/y0)
pub(crate) struct Riccati;
impl OdeSystem for Riccati {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[0] * y[0];
    }
}

/// Kepler problem q'' = −q/|q|³ as (q1, q2, p1, p2).
pub(crate) struct Kepler;
impl OdeSystem for Kepler {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
        let r2 = y[0] * y[0] + y[1] * y[1];
        let r3 = r2 * r2.sqrt();
        d[0] = y[2];
        d[1] = y[3];
        d[2] = -y[0] / r3;
        d[3] = -y[1] / r3;
    }
}

/// Exact Kepler orbit with semi-major axis 1 and eccentricity `e`, starting
/// at perihelion (1−e, 0) at t = 0 (period 2π).
pub(crate) fn kepler_exact(e: f64, t: f64) -> [f64; 4] {
    // solve E − e sin E = t
    let mut ea = t;
    for _ in 0..100 {
        let d = (ea - e * ea.sin() - t) / (1.0 - e * ea.cos());
        ea -= d;
        if d.abs() < 1e-16 {
            break;
        }
    }
    let s = (1.0 - e * e).sqrt();
    let edot = 1.0 / (1.0 - e * ea.cos());
    [ea.cos() - e, s * ea.sin(), -ea.sin() * edot, s * ea.cos() * edot]
}

pub(crate) fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// log2 of successive error ratios (step halved each time).
pub(crate) fn measured_orders(errs: &[f64]) -> Vec<f64> {
    errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// A fixed-step run of an integrator: `(system, y0, t_end, steps)` → y(t_end).
pub(crate) type FixedRun<'a> = dyn FnMut(&mut dyn OdeSystem, &[f64], f64, usize) -> Vec<f64> + 'a;

/// Orders `ln(e_i/e_{i+1}) / ln(n_{i+1}/n_i)` of the errors after `ns[i]` steps.
fn orders(ns: &[usize], errs: &[f64]) -> Vec<f64> {
    errs.windows(2).zip(ns.windows(2)).map(|(e, n)| (e[0] / e[1]).ln() / (n[1] as f64 / n[0] as f64).ln()).collect()
}

/// The order of `run` on y' = −1.3 y over [0, 2] with `ns` steps is `p`
/// within `slack`.
pub(crate) fn assert_order_linear(name: &str, ns: &[usize], p: f64, slack: f64, run: &mut FixedRun<'_>) {
    let mut sys = Linear { lambda: -1.3 };
    let exact = (-1.3f64 * 2.0).exp();
    let errs: Vec<f64> = ns.iter().map(|&n| (run(&mut sys, &[1.0], 2.0, n)[0] - exact).abs()).collect();
    let orders = orders(ns, &errs);
    eprintln!("{name} y'=λy: errors {errs:?}, orders {orders:?}");
    for q in orders {
        assert!((q - p).abs() < slack, "order {q}");
    }
}

/// The order of `run` over one period of the Kepler orbit of eccentricity
/// `e` with `ns` steps is `p` within `slack`.
pub(crate) fn assert_order_kepler(name: &str, e: f64, ns: &[usize], p: f64, slack: f64, run: &mut FixedRun<'_>) {
    let mut sys = Kepler;
    let y0 = kepler_exact(e, 0.0);
    let t_end = 2.0 * std::f64::consts::PI;
    let errs: Vec<f64> = ns.iter().map(|&n| max_abs_diff(&run(&mut sys, &y0, t_end, n), &y0)).collect();
    let orders = orders(ns, &errs);
    eprintln!("{name} Kepler e={e}: errors {errs:?}, orders {orders:?}");
    for q in orders {
        assert!((q - p).abs() < slack, "order {q}");
    }
}

/// `b`, restored from the state `a` saves at `t_split` (started at
/// (0, `y0`)), continues bit for bit: the same saved state after each of
/// `calls` further calls of 0.37, and the same y and counters at the end.
pub(crate) fn assert_restore_bit_for_bit(
    a: &mut dyn Integrator,
    b: &mut dyn Integrator,
    sys: &mut dyn OdeSystem,
    y0: &[f64],
    t_split: f64,
    calls: usize,
) {
    a.reset(0.0, y0);
    a.advance(sys, t_split, 100_000).unwrap();
    let snap = a.save();
    b.restore(&snap).unwrap();
    assert_eq!(b.save(), snap);
    for k in 1..=calls {
        let te = t_split + 0.37 * k as f64;
        a.advance(sys, te, 100_000).unwrap();
        b.advance(sys, te, 100_000).unwrap();
        assert_eq!(a.save(), b.save(), "call {k}");
    }
    assert_eq!(a.y(), b.y());
    assert_eq!(a.stats(), b.stats());
}

/// `it` (advanced somewhere, with a state worth saving) refuses spoiled
/// copies of its own saved state and is unchanged after each: another
/// method's state, another dimension, each float non-finite, each counter
/// over [`MAX_SAVED_COUNT`], a negative step proposal. Returns how many
/// were refused.
pub(crate) fn assert_restore_refusals(it: &mut dyn Integrator) -> usize {
    let saved = it.save();
    let mut bad: Vec<(String, SavedIntegrator)> = Vec::new();
    let other = match &saved {
        SavedIntegrator::Magnus4(s) => SavedIntegrator::Dopri5(SavedErk { step: s.clone(), err_old: 1.0 }),
        s => SavedIntegrator::Magnus4(s.step().clone()),
    };
    bad.push(("another method".into(), other));
    let mut b = saved.clone();
    b.step_mut().y.push(0.0);
    bad.push(("one more dimension".into(), b));
    let mut b = saved.clone();
    b.step_mut().y.pop();
    bad.push(("one less dimension".into(), b));
    let mut b = saved.clone();
    b.step_mut().h = -1.0;
    bad.push(("negative step proposal".into(), b));
    let nf = saved.clone().floats_mut().len();
    for k in 0..nf {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut b = saved.clone();
            *b.floats_mut()[k] = x;
            bad.push((format!("float {k} = {x}"), b));
        }
    }
    let nc = saved.clone().counters_mut().len();
    for k in 0..nc {
        let mut b = saved.clone();
        *b.counters_mut()[k] = MAX_SAVED_COUNT + 1;
        bad.push((format!("counter {k} over the limit"), b));
        let mut b = saved.clone();
        *b.counters_mut()[k] = MAX_SAVED_COUNT;
        it.restore(&b).unwrap_or_else(|e| panic!("counter {k} at the limit refused: {e}"));
        it.restore(&saved).unwrap();
    }
    for (what, b) in &bad {
        assert!(it.restore(b).is_err(), "{what} accepted");
        assert_eq!(it.save(), saved, "{what} changed the integrator");
    }
    // and its own state is taken back
    it.restore(&saved).unwrap();
    assert_eq!(it.save(), saved);
    bad.len()
}

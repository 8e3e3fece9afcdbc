//! Dormand–Prince 5(4) explicit Runge–Kutta pair (Dormand & Prince 1980)
//! with FSAL, error estimate from the embedded 4th-order solution, PI step
//! control, Hairer's automatic initial step and the 4th-order continuous
//! extension of Hairer–Nørsett–Wanner, *Solving ODEs I*, §II.6.
//!
//! The tableau; the step loop and the co-simulation behaviour are those of
//! [`ExplicitRk`].

use super::erk::{ExplicitRk, RkTableau, Row};
use super::rk_common::{wrms_norm, Controller};
use super::{SavedErk, SavedIntegrator, Tolerances};
use std::ops::Range;

// ---- Butcher tableau (Dormand & Prince 1980, "RK5(4)7M") -------------------
pub(crate) const C2: f64 = 1.0 / 5.0;
pub(crate) const C3: f64 = 3.0 / 10.0;
pub(crate) const C4: f64 = 4.0 / 5.0;
pub(crate) const C5: f64 = 8.0 / 9.0;

pub(crate) const A21: f64 = 1.0 / 5.0;
pub(crate) const A31: f64 = 3.0 / 40.0;
pub(crate) const A32: f64 = 9.0 / 40.0;
pub(crate) const A41: f64 = 44.0 / 45.0;
pub(crate) const A42: f64 = -56.0 / 15.0;
pub(crate) const A43: f64 = 32.0 / 9.0;
pub(crate) const A51: f64 = 19372.0 / 6561.0;
pub(crate) const A52: f64 = -25360.0 / 2187.0;
pub(crate) const A53: f64 = 64448.0 / 6561.0;
pub(crate) const A54: f64 = -212.0 / 729.0;
pub(crate) const A61: f64 = 9017.0 / 3168.0;
pub(crate) const A62: f64 = -355.0 / 33.0;
pub(crate) const A63: f64 = 46732.0 / 5247.0;
pub(crate) const A64: f64 = 49.0 / 176.0;
pub(crate) const A65: f64 = -5103.0 / 18656.0;
// 5th-order weights = 7th row (FSAL); b2 = b7 = 0
pub(crate) const B1: f64 = 35.0 / 384.0;
pub(crate) const B3: f64 = 500.0 / 1113.0;
pub(crate) const B4: f64 = 125.0 / 192.0;
pub(crate) const B5: f64 = -2187.0 / 6784.0;
pub(crate) const B6: f64 = 11.0 / 84.0;
// embedded 4th-order weights (only the error weights E below are used in
// the step; these are checked against the order conditions in the tests)
#[cfg(test)]
pub(crate) const BS1: f64 = 5179.0 / 57600.0;
#[cfg(test)]
pub(crate) const BS3: f64 = 7571.0 / 16695.0;
#[cfg(test)]
pub(crate) const BS4: f64 = 393.0 / 640.0;
#[cfg(test)]
pub(crate) const BS5: f64 = -92097.0 / 339200.0;
#[cfg(test)]
pub(crate) const BS6: f64 = 187.0 / 2100.0;
#[cfg(test)]
pub(crate) const BS7: f64 = 1.0 / 40.0;
// error weights E = B - BS
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// dense output (Hairer's 4th-order continuous extension)
pub(crate) const D1: f64 = -12715105075.0 / 11282082432.0;
pub(crate) const D3: f64 = 87487479700.0 / 32700410799.0;
pub(crate) const D4: f64 = -10690763975.0 / 1880347072.0;
pub(crate) const D5: f64 = 701980252875.0 / 199316789632.0;
pub(crate) const D6: f64 = -1453857185.0 / 822651844.0;
pub(crate) const D7: f64 = 69997945.0 / 29380423.0;

/// Step-size PI controller exponent β (Hairer's default for DOPRI5 is 0.04).
const BETA: f64 = 0.04;

/// Dormand–Prince 5(4) integrator with dense output.
pub type Dopri5 = ExplicitRk<Dp5>;

/// The Dormand–Prince 5(4) tableau: 7 stages, the 7th the FSAL stage
/// f(t + h, y_1), which the error estimate uses; the continuous extension
/// needs no extra stage.
pub struct Dp5;

const ROWS: [Row; 6] = [
    &[],
    &[(0, A21)],
    &[(0, A31), (1, A32)],
    &[(0, A41), (1, A42), (2, A43)],
    &[(0, A51), (1, A52), (2, A53), (3, A54)],
    &[(0, A61), (1, A62), (2, A63), (3, A64), (4, A65)],
];
const NODES: [f64; 7] = [0.0, C2, C3, C4, C5, 1.0, 1.0];

impl RkTableau for Dp5 {
    fn wrap_saved(s: SavedErk) -> SavedIntegrator {
        SavedIntegrator::Dopri5(s)
    }
    fn unwrap_saved(s: &SavedIntegrator) -> Option<&SavedErk> {
        match s {
            SavedIntegrator::Dopri5(s) => Some(s),
            _ => None,
        }
    }
    const NAME: &'static str = "DOPRI5";
    const ORDER: f64 = 5.0;
    const STAGES: usize = 7;
    const FSAL: usize = 6;
    const FSAL_IN_ERROR: bool = true;
    const DENSE: Range<usize> = 0..0;
    const DENSE_VECTORS: usize = 5;

    fn controller() -> Controller {
        Controller::new(5.0, BETA)
    }

    fn c(i: usize) -> f64 {
        NODES[i]
    }

    fn a(i: usize) -> Row {
        ROWS[i]
    }

    fn b() -> Row {
        &[(0, B1), (2, B3), (3, B4), (4, B5), (5, B6)]
    }

    fn stage_input(i: usize, h: f64, y: &[f64], k: &[f64], out: &mut [f64]) -> bool {
        if i != 1 {
            return false;
        }
        // (h·a21)·k1, the product order of the published code
        for ((o, &yi), &ki) in out.iter_mut().zip(y).zip(k) {
            *o = yi + h * A21 * ki;
        }
        true
    }

    fn error_norm(tol: &Tolerances, h: f64, k: &[f64], y: &[f64], ynew: &[f64], scratch: &mut [f64]) -> f64 {
        let n = y.len();
        let s = |j: usize, i: usize| k[j * n + i];
        for i in 0..n {
            scratch[i] = h * (E1 * s(0, i) + E3 * s(2, i) + E4 * s(3, i) + E5 * s(4, i) + E6 * s(5, i) + E7 * s(6, i));
        }
        wrms_norm(tol, scratch, y, ynew)
    }

    // y(t0 + θh) = r1 + θ(r2 + (1-θ)(r3 + θ(r4 + (1-θ) r5)))
    fn dense_coefficients(h: f64, k: &[f64], y: &[f64], ynew: &[f64], rc: &mut [f64]) {
        let n = y.len();
        let s = |j: usize, i: usize| k[j * n + i];
        for i in 0..n {
            let ydiff = ynew[i] - y[i];
            let bspl = h * s(0, i) - ydiff;
            rc[i] = y[i];
            rc[n + i] = ydiff;
            rc[2 * n + i] = bspl;
            rc[3 * n + i] = ydiff - h * s(6, i) - bspl;
            rc[4 * n + i] =
                h * (D1 * s(0, i) + D3 * s(2, i) + D4 * s(3, i) + D5 * s(4, i) + D6 * s(5, i) + D7 * s(6, i));
        }
    }

    #[inline]
    fn dense_eval(rc: &[f64], th: f64, out: &mut [f64]) {
        let n = out.len();
        let th1 = 1.0 - th;
        for i in 0..n {
            let r = |m: usize| rc[m * n + i];
            out[i] = r(0) + th * (r(1) + th1 * (r(2) + th * (r(3) + th1 * r(4))));
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::integrators::butcher::{max_residual, row_sum_residual, stage_weights, trees_up_to};
    use crate::integrators::test_systems::*;
    use crate::integrators::{IntegrationError, Integrator, OdeSystem, Stats};

    fn tableau() -> (Vec<Vec<f64>>, Vec<f64>) {
        let a = vec![
            vec![0.0; 7],
            vec![A21, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            vec![A31, A32, 0.0, 0.0, 0.0, 0.0, 0.0],
            vec![A41, A42, A43, 0.0, 0.0, 0.0, 0.0],
            vec![A51, A52, A53, A54, 0.0, 0.0, 0.0],
            vec![A61, A62, A63, A64, A65, 0.0, 0.0],
            vec![B1, 0.0, B3, B4, B5, B6, 0.0],
        ];
        let c = vec![0.0, C2, C3, C4, C5, 1.0, 1.0];
        (a, c)
    }

    const B: [f64; 7] = [B1, 0.0, B3, B4, B5, B6, 0.0];
    const BS: [f64; 7] = [BS1, 0.0, BS3, BS4, BS5, BS6, BS7];

    #[test]
    fn order_conditions() {
        let (a, c) = tableau();
        assert!(row_sum_residual(&a, &c) < 1e-15);
        let trees = trees_up_to(6);
        let phi = stage_weights(&trees, &a);
        // 5th-order weights: all 17 conditions of order <= 5
        let (r, n) = max_residual(&trees, &phi, &B, 1.0, 1..=5);
        assert_eq!(n, 17);
        assert!(r < 1e-15, "5th-order residual {r}");
        // ... and not order 6
        let (r6, _) = max_residual(&trees, &phi, &B, 1.0, 6..=6);
        assert!(r6 > 1e-5);
        // embedded weights: all 8 conditions of order <= 4, not order 5
        let (r, n) = max_residual(&trees, &phi, &BS, 1.0, 1..=4);
        assert_eq!(n, 8);
        assert!(r < 1e-15, "4th-order residual {r}");
        let (r5, _) = max_residual(&trees, &phi, &BS, 1.0, 5..=5);
        assert!(r5 > 1e-5);
        // error weights are B - BS
        let e = [E1, 0.0, E3, E4, E5, E6, E7];
        for i in 0..7 {
            assert!((e[i] - (B[i] - BS[i])).abs() < 4e-17, "E{}", i + 1);
        }
    }

    /// Weights b_i(θ) of the continuous extension, from the dense-output
    /// formula in `commit_step`.
    fn b_theta(th: f64) -> [f64; 7] {
        let th1 = 1.0 - th;
        let d = [D1, 0.0, D3, D4, D5, D6, D7];
        let mut out = [0.0; 7];
        for i in 0..7 {
            let d1 = if i == 0 { 1.0 } else { 0.0 };
            let d7 = if i == 6 { 1.0 } else { 0.0 };
            let r2 = B[i];
            let r3 = d1 - B[i];
            let r4 = B[i] - d7 - r3;
            out[i] = th * (r2 + th1 * (r3 + th * (r4 + th1 * d[i])));
        }
        out
    }

    #[test]
    fn dense_output_order_conditions() {
        let (a, _) = tableau();
        let trees = trees_up_to(5);
        let phi = stage_weights(&trees, &a);
        for k in 1..20 {
            let th = k as f64 / 20.0;
            let bt = b_theta(th);
            let (r, n) = max_residual(&trees, &phi, &bt, th, 1..=4);
            assert_eq!(n, 8);
            assert!(r < 1e-14, "θ = {th}: residual {r}");
        }
        // θ = 1 gives the step-end weights
        let b1 = b_theta(1.0);
        for i in 0..7 {
            assert!((b1[i] - B[i]).abs() < 1e-16);
        }
        // not order 5 in the interior
        let (r5, _) = max_residual(&trees, &phi, &b_theta(0.5), 0.5, 5..=5);
        assert!(r5 > 1e-6);
    }

    fn fixed_run(sys: &mut dyn OdeSystem, y0: &[f64], t_end: f64, n: usize) -> Vec<f64> {
        let mut it = Dopri5::new(y0.len(), Tolerances { rtol: 1e-6, atol: 1e-6 });
        it.reset(0.0, y0);
        let h = t_end / n as f64;
        for _ in 0..n {
            it.fixed_step(sys, h, true);
        }
        it.y().to_vec()
    }

    #[test]
    fn convergence_order_linear() {
        assert_order_linear("DOPRI5", &[20, 40, 80, 160], 5.0, 0.3, &mut fixed_run);
    }

    #[test]
    fn convergence_order_kepler() {
        assert_order_kepler("DOPRI5", 0.5, &[100, 200, 400, 800], 5.0, 0.3, &mut fixed_run);
    }

    /// Local error of the continuous extension: one step from the exact
    /// state, compare y(t0 + θh) with the exact solution. Order-4 dense
    /// output means local error O(h^5) (ratio 32 per halving); without the
    /// d-term (plain Hermite) it would be O(h^4).
    #[test]
    fn dense_output_convergence() {
        let e = 0.5;
        let mut sys = Kepler;
        let t0 = 0.7;
        let mut errs = Vec::new();
        for &h in &[0.2, 0.1, 0.05, 0.025] {
            let mut it = Dopri5::new(4, Tolerances { rtol: 1e-6, atol: 1e-6 });
            it.reset(t0, &kepler_exact(e, t0));
            it.fixed_step(&mut sys, h, true);
            let mut out = [0.0; 4];
            let mut worst = 0.0f64;
            for k in 1..10 {
                let t = t0 + h * k as f64 / 10.0;
                assert!(it.dense_output(t, &mut out));
                worst = worst.max(max_abs_diff(&out, &kepler_exact(e, t)));
            }
            // ends: exactly the step values
            it.dense_output(t0 + h, &mut out);
            assert_eq!(&out[..], it.y());
            let mut o2 = [0.0; 4];
            let (rc, d0, dh) = it.dense_parts();
            Dp5::dense_eval(rc, (it.t() - d0) / dh, &mut o2);
            assert!(max_abs_diff(&o2, it.y()) <= 1e-15);
            Dp5::dense_eval(rc, (t0 - d0) / dh, &mut o2);
            assert_eq!(&o2[..], &kepler_exact(e, t0)[..]);
            errs.push(worst);
        }
        let orders = measured_orders(&errs);
        eprintln!("DOPRI5 dense output local errors {errs:?}, orders {orders:?}");
        for p in orders {
            assert!(p > 4.6, "local dense-output order {p} (expected ≈5)");
        }
    }

    fn tol(rtol: f64) -> Tolerances {
        Tolerances { rtol, atol: rtol }
    }

    fn harmonic_energy_drift(rt: f64) -> (f64, f64, Stats) {
        let w = 2.0 * std::f64::consts::PI; // period 1 s
        let mut sys = Harmonic { omega: w };
        let mut it = Dopri5::new(2, tol(rt));
        it.reset(0.0, &[1.0, 0.0]);
        it.advance(&mut sys, 100.0, 10_000_000).unwrap();
        assert_eq!(it.t(), 100.0);
        let y = it.y();
        let energy = 0.5 * (y[1] * y[1] + w * w * y[0] * y[0]);
        let e0 = 0.5 * w * w;
        (((energy - e0) / e0).abs(), max_abs_diff(&y[..1], &[1.0]), it.stats())
    }

    /// 100 periods of a harmonic oscillator: energy drift is proportional
    /// to the tolerance (≈ 2.5e-8 at rtol 1e-10, 2.5e-9 at 1e-11).
    #[test]
    fn harmonic_energy_100_periods() {
        let mut prev: Option<f64> = None;
        for &rt in &[1e-8, 1e-9, 1e-10, 1e-11] {
            let (drift, perr, st) = harmonic_energy_drift(rt);
            eprintln!("harmonic 100 periods, rtol {rt:e}: energy drift {drift:e}, x error {perr:e}, {st:?}");
            assert!(drift < 500.0 * rt, "rtol {rt}: drift {drift}");
            assert!(perr < 500.0 * rt);
            if let Some(p) = prev {
                let ratio = p / drift;
                assert!(ratio > 5.0 && ratio < 20.0, "tolerance proportionality: ratio {ratio}");
            }
            prev = Some(drift);
        }
        let (drift, _, _) = harmonic_energy_drift(1e-10);
        assert!(drift < 5e-8, "{drift}");
    }

    /// One long call vs 1e-3 s communication intervals. `omega` sets the
    /// natural step relative to the interval.
    fn short_vs_long(omega: f64, rt: f64) -> (f64, f64) {
        let mut sys = Harmonic { omega };
        let y0 = [1.0, 0.0];
        let t_end = 2.0;
        let mut long = Dopri5::new(2, tol(rt));
        long.reset(0.0, &y0);
        long.advance(&mut sys, t_end, 10_000_000).unwrap();
        let mut short = Dopri5::new(2, tol(rt));
        short.reset(0.0, &y0);
        let n = 2000;
        for i in 1..=n {
            let te = if i == n { t_end } else { i as f64 * 1e-3 };
            short.advance(&mut sys, te, 1000).unwrap();
            assert_eq!(short.t(), te);
        }
        let exact = [(omega * t_end).cos(), -omega * (omega * t_end).sin()];
        let scale = [1.0, omega];
        let rel = |y: &[f64]| (0..2).map(|i| ((y[i] - exact[i]) / scale[i]).abs()).fold(0.0, f64::max);
        let d = (0..2).map(|i| ((short.y()[i] - long.y()[i]) / scale[i]).abs()).fold(0.0, f64::max);
        let (sl, ss) = (long.stats(), short.stats());
        let ratio = (ss.steps_accepted + ss.steps_rejected) as f64 / (sl.steps_accepted + sl.steps_rejected) as f64;
        eprintln!(
            "ω = {omega}, rtol {rt:e}: long {sl:?} err {:e}; 2000 short calls {ss:?} err {:e}; diff {d:e}; step ratio {ratio:.3}",
            rel(long.y()),
            rel(short.y())
        );
        (d, ratio)
    }

    #[test]
    fn short_calls_match_long_call() {
        // natural step ≈ interval (hardest case), and ≈ interval / 6
        let (d, ratio) = short_vs_long(50.0, 1e-9);
        assert!(d < 1e-6 && ratio < 1.5, "{d} {ratio}");
        let (d, ratio) = short_vs_long(300.0, 1e-9);
        assert!(d < 1e-5 && ratio < 1.25, "{d} {ratio}");
    }

    #[test]
    fn too_many_steps_restores_state() {
        let mut sys = Harmonic { omega: 10.0 };
        let mut it = Dopri5::new(2, tol(1e-8));
        it.reset(0.0, &[1.0, 0.0]);
        it.advance(&mut sys, 0.5, 10_000).unwrap();
        let before = it.save();
        let err = it.advance(&mut sys, 100.0, 20).unwrap_err();
        match err {
            IntegrationError::TooManySteps { t_reached, max_steps } => {
                assert_eq!(max_steps, 20);
                assert!(t_reached > 0.5 && t_reached < 100.0);
            }
            e => panic!("unexpected {e:?}"),
        }
        assert_eq!(it.save(), before);
        assert!(it.dense_interval().is_none());
        // and it continues exactly like a fresh copy
        let mut other = Dopri5::new(2, tol(1e-8));
        other.restore(&before).unwrap();
        it.advance(&mut sys, 1.0, 10_000).unwrap();
        other.advance(&mut sys, 1.0, 10_000).unwrap();
        assert_eq!(it.save(), other.save());
    }

    #[test]
    fn non_finite_rhs_restores_state() {
        let mut sys = Blowup { t_bad: 0.75 };
        let mut it = Dopri5::new(2, tol(1e-8));
        it.reset(0.0, &[1.0, 0.0]);
        it.advance(&mut sys, 0.5, 10_000).unwrap();
        let before = it.save();
        let err = it.advance(&mut sys, 1.0, 10_000).unwrap_err();
        match err {
            IntegrationError::NonFinite { t } => assert!((0.75 - 1e-9..=1.0).contains(&t), "t = {t}"),
            e => panic!("unexpected {e:?}"),
        }
        assert_eq!(it.save(), before);
        // non-finite at the very first evaluation
        let mut it2 = Dopri5::new(2, tol(1e-8));
        it2.reset(0.8, &[1.0, 0.0]);
        let s = it2.save();
        assert!(matches!(it2.advance(&mut sys, 1.0, 100), Err(IntegrationError::NonFinite { .. })));
        assert_eq!(it2.save(), s);
    }

    #[test]
    fn bad_arguments() {
        let mut sys = Harmonic { omega: 1.0 };
        let mut it = Dopri5::new(2, tol(1e-8));
        it.reset(1.0, &[1.0, 0.0]);
        assert!(matches!(it.advance(&mut sys, 0.5, 10), Err(IntegrationError::BadArgument(_))));
        assert!(matches!(it.advance(&mut sys, f64::NAN, 10), Err(IntegrationError::BadArgument(_))));
        let mut s3 = Linear { lambda: 1.0 };
        assert!(matches!(it.advance(&mut s3, 2.0, 10), Err(IntegrationError::BadArgument(_))));
        let mut obs = |_: f64, _: &[f64]| {};
        assert!(matches!(
            it.advance_observed(&mut sys, 2.0, 10, 0.0, 0.0, &mut obs),
            Err(IntegrationError::BadArgument(_))
        ));
        // t_end == t is a no-op
        let s = it.save();
        it.advance(&mut sys, 1.0, 10).unwrap();
        assert_eq!(it.save(), s);
        let mut bad = s.clone();
        bad.step_mut().y.pop();
        assert!(it.restore(&bad).is_err());
    }

    #[test]
    fn refuses_spoiled_saved_states() {
        let mut it = Dopri5::new(2, tol(1e-8));
        it.reset(0.0, &[1.0, 0.0]);
        it.advance(&mut Harmonic { omega: 1.0 }, 0.7, 10_000).unwrap();
        assert!(assert_restore_refusals(&mut it) > 3 * 5);
    }

    #[test]
    fn step_size_too_small() {
        // y' = y², y(0) = 1 blows up at t = 1
        let mut sys = Riccati;
        let mut it = Dopri5::new(1, tol(1e-8));
        it.reset(0.0, &[1.0]);
        let s = it.save();
        let r = it.advance(&mut sys, 2.0, 1_000_000);
        assert!(
            matches!(r, Err(IntegrationError::StepSizeTooSmall { .. }) | Err(IntegrationError::NonFinite { .. })),
            "{r:?}"
        );
        assert_eq!(it.save(), s);
    }

    #[test]
    fn save_restore_bit_for_bit() {
        let (mut a, mut b) = (Dopri5::new(4, tol(1e-9)), Dopri5::new(4, tol(1e-9)));
        assert_restore_bit_for_bit(&mut a, &mut b, &mut Kepler, &kepler_exact(0.6, 0.0), 1.3, 7);
    }

    #[test]
    fn observed_grid_uses_dense_output_and_step_ends() {
        let w = 3.0;
        let mut sys = Harmonic { omega: w };
        let mut it = Dopri5::new(2, tol(1e-10));
        it.reset(0.0, &[1.0, 0.0]);
        let mut seen: Vec<(f64, f64)> = Vec::new();
        let dt = 0.01;
        // several calls whose ends lie on the grid and off it
        for &te in &[0.1, 0.255, 0.3, 1.0] {
            let t_before = it.t();
            let mut last_end = None;
            {
                let mut obs = |t: f64, y: &[f64]| seen.push((t, y[0]));
                it.advance_observed(&mut sys, te, 100_000, 0.0, dt, &mut obs).unwrap();
            }
            assert_eq!(it.t(), te);
            if let Some(&(t, y0)) = seen.last() {
                if (t - te).abs() < 1e-12 {
                    last_end = Some(y0);
                }
                assert!(t > t_before);
            }
            if let Some(y0) = last_end {
                assert_eq!(y0, it.y()[0], "grid point at t_end must get the step-end value");
            }
        }
        // exactly the grid points in (0, 1], each once, in order
        assert_eq!(seen.len(), 100);
        for (k, &(t, y0)) in seen.iter().enumerate() {
            let tk = (k + 1) as f64 * dt;
            assert!((t - tk).abs() < 1e-14, "{t} vs {tk}");
            assert!((y0 - (w * t).cos()).abs() < 1e-8, "t = {t}: {y0}");
        }
    }

    #[test]
    fn observed_equals_plain_advance() {
        let mut sys = Kepler;
        let y0 = kepler_exact(0.3, 0.0);
        let mut a = Dopri5::new(4, tol(1e-8));
        let mut b = Dopri5::new(4, tol(1e-8));
        a.reset(0.0, &y0);
        b.reset(0.0, &y0);
        let mut n = 0;
        let mut obs = |_: f64, _: &[f64]| n += 1;
        a.advance_observed(&mut sys, 5.0, 100_000, 0.05, 0.1, &mut obs).unwrap();
        b.advance(&mut sys, 5.0, 100_000).unwrap();
        assert_eq!(a.save(), b.save());
        assert_eq!(n, 50);
    }
}

//! DOP853: the explicit Runge–Kutta method of order 8 of Dormand & Prince
//! (1980) in the form of Hairer–Nørsett–Wanner, *Solving ODEs I*, §II.10:
//! 12 stages + FSAL, error estimate combining an embedded 5th-order and a
//! 3rd-order formula, and a 7th-order continuous extension that costs three
//! extra stages per step (computed only for steps whose dense output is
//! needed).
//!
//! The tableau; the step loop and the co-simulation behaviour (re-evaluation
//! of `f(t, y)` at the start of each call, shortened last step with the
//! unshortened proposal kept, rollback on error, no allocation in `advance`,
//! save/restore) are those of [`ExplicitRk`].

// the coefficients are kept with the digits of the published tables
#![allow(clippy::excessive_precision)]

use super::erk::{ExplicitRk, RkTableau, Row};
use super::rk_common::Controller;
use super::{SavedErk, SavedIntegrator, Tolerances};
use std::ops::Range;

/// Number of stored stages: 12 of the step, the FSAL stage 13 = f(t+h, y1),
/// three more for the dense output.
const NSTAGE: usize = 16;

// ---- coefficients (Hairer's DOP853 tableau) --------------------------------
pub(crate) const C: [f64; NSTAGE] = [
    0.0,
    0.526001519587677318785587544488e-01,
    0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510e+00,
    0.281649658092772603273242802490e+00,
    0.333333333333333333333333333333e+00,
    0.25e+00,
    0.307692307692307692307692307692e+00,
    0.651282051282051282051282051282e+00,
    0.6e+00,
    0.857142857142857142857142857142e+00,
    1.0,
    1.0,
    0.1e+00,
    0.2e+00,
    0.777777777777777777777777777778e+00,
];

/// Rows of A (0-based stage indices), row i gives stage i (i = 1..15);
/// row 12 (the FSAL stage) is the weight vector B.
pub(crate) const A: [Row; NSTAGE] = [
    &[],
    &[(0, 5.26001519587677318785587544488e-2)],
    &[(0, 1.97250569845378994544595329183e-2), (1, 5.91751709536136983633785987549e-2)],
    &[(0, 2.95875854768068491816892993775e-2), (2, 8.87627564304205475450678981324e-2)],
    &[
        (0, 2.41365134159266685502369798665e-1),
        (2, -8.84549479328286085344864962717e-1),
        (3, 9.24834003261792003115737966543e-1),
    ],
    &[
        (0, 3.7037037037037037037037037037e-2),
        (3, 1.70828608729473871279604482173e-1),
        (4, 1.25467687566822425016691814123e-1),
    ],
    &[
        (0, 3.7109375e-2),
        (3, 1.70252211019544039314978060272e-1),
        (4, 6.02165389804559606850219397283e-2),
        (5, -1.7578125e-2),
    ],
    &[
        (0, 3.70920001185047927108779319836e-2),
        (3, 1.70383925712239993810214054705e-1),
        (4, 1.07262030446373284651809199168e-1),
        (5, -1.53194377486244017527936158236e-2),
        (6, 8.27378916381402288758473766002e-3),
    ],
    &[
        (0, 6.24110958716075717114429577812e-1),
        (3, -3.36089262944694129406857109825e0),
        (4, -8.68219346841726006818189891453e-1),
        (5, 2.75920996994467083049415600797e1),
        (6, 2.01540675504778934086186788979e1),
        (7, -4.34898841810699588477366255144e1),
    ],
    &[
        (0, 4.77662536438264365890433908527e-1),
        (3, -2.48811461997166764192642586468e0),
        (4, -5.90290826836842996371446475743e-1),
        (5, 2.12300514481811942347288949897e1),
        (6, 1.52792336328824235832596922938e1),
        (7, -3.32882109689848629194453265587e1),
        (8, -2.03312017085086261358222928593e-2),
    ],
    &[
        (0, -9.3714243008598732571704021658e-1),
        (3, 5.18637242884406370830023853209e0),
        (4, 1.09143734899672957818500254654e0),
        (5, -8.14978701074692612513997267357e0),
        (6, -1.85200656599969598641566180701e1),
        (7, 2.27394870993505042818970056734e1),
        (8, 2.49360555267965238987089396762e0),
        (9, -3.0467644718982195003823669022e0),
    ],
    &[
        (0, 2.27331014751653820792359768449e0),
        (3, -1.05344954667372501984066689879e1),
        (4, -2.00087205822486249909675718444e0),
        (5, -1.79589318631187989172765950534e1),
        (6, 2.79488845294199600508499808837e1),
        (7, -2.85899827713502369474065508674e0),
        (8, -8.87285693353062954433549289258e0),
        (9, 1.23605671757943030647266201528e1),
        (10, 6.43392746015763530355970484046e-1),
    ],
    B,
    &[
        (0, 5.61675022830479523392909219681e-2),
        (6, 2.53500210216624811088794765333e-1),
        (7, -2.46239037470802489917441475441e-1),
        (8, -1.24191423263816360469010140626e-1),
        (9, 1.5329179827876569731206322685e-1),
        (10, 8.20105229563468988491666602057e-3),
        (11, 7.56789766054569976138603589584e-3),
        (12, -8.298e-3),
    ],
    &[
        (0, 3.18346481635021405060768473261e-2),
        (5, 2.83009096723667755288322961402e-2),
        (6, 5.35419883074385676223797384372e-2),
        (7, -5.49237485713909884646569340306e-2),
        (10, -1.08347328697249322858509316994e-4),
        (11, 3.82571090835658412954920192323e-4),
        (12, -3.40465008687404560802977114492e-4),
        (13, 1.41312443674632500278074618366e-1),
    ],
    &[
        (0, -4.28896301583791923408573538692e-1),
        (5, -4.69762141536116384314449447206e0),
        (6, 7.68342119606259904184240953878e0),
        (7, 4.06898981839711007970213554331e0),
        (8, 3.56727187455281109270669543021e-1),
        (12, -1.39902416515901462129418009734e-3),
        (13, 2.9475147891527723389556272149e0),
        (14, -9.15095847217987001081870187138e0),
    ],
];

/// 8th-order weights.
pub(crate) const B: Row = &[
    (0, 5.42937341165687622380535766363e-2),
    (5, 4.45031289275240888144113950566e0),
    (6, 1.89151789931450038304281599044e0),
    (7, -5.8012039600105847814672114227e0),
    (8, 3.1116436695781989440891606237e-1),
    (9, -1.52160949662516078556178806805e-1),
    (10, 2.01365400804030348374776537501e-1),
    (11, 4.47106157277725905176885569043e-2),
];

/// B minus the embedded 5th-order weights.
pub(crate) const ER: Row = &[
    (0, 0.1312004499419488073250102996e-01),
    (5, -0.1225156446376204440720569753e+01),
    (6, -0.4957589496572501915214079952e+00),
    (7, 0.1664377182454986536961530415e+01),
    (8, -0.3503288487499736816886487290e+00),
    (9, 0.3341791187130174790297318841e+00),
    (10, 0.8192320648511571246570742613e-01),
    (11, -0.2235530786388629525884427845e-01),
];

/// Embedded 3rd-order weights.
pub(crate) const BHH: Row = &[
    (0, 0.244094488188976377952755905512e+00),
    (8, 0.733846688281611857341361741547e+00),
    (11, 0.220588235294117647058823529412e-01),
];

/// Dense-output coefficients d_{4..7} on stages 1, 6..16.
const DSTAGES: [usize; 12] = [0, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15];
pub(crate) const D: [[f64; 12]; 4] = [
    [
        -0.84289382761090128651353491142e+01,
        0.56671495351937776962531783590e+00,
        -0.30689499459498916912797304727e+01,
        0.23846676565120698287728149680e+01,
        0.21170345824450282767155149946e+01,
        -0.87139158377797299206789907490e+00,
        0.22404374302607882758541771650e+01,
        0.63157877876946881815570249290e+00,
        -0.88990336451333310820698117400e-01,
        0.18148505520854727256656404962e+02,
        -0.91946323924783554000451984436e+01,
        -0.44360363875948939664310572000e+01,
    ],
    [
        0.10427508642579134603413151009e+02,
        0.24228349177525818288430175319e+03,
        0.16520045171727028198505394887e+03,
        -0.37454675472269020279518312152e+03,
        -0.22113666853125306036270938578e+02,
        0.77334326684722638389603898808e+01,
        -0.30674084731089398182061213626e+02,
        -0.93321305264302278729567221706e+01,
        0.15697238121770843886131091075e+02,
        -0.31139403219565177677282850411e+02,
        -0.93529243588444783865713862664e+01,
        0.35816841486394083752465898540e+02,
    ],
    [
        0.19985053242002433820987653617e+02,
        -0.38703730874935176555105901742e+03,
        -0.18917813819516756882830838328e+03,
        0.52780815920542364900561016686e+03,
        -0.11573902539959630126141871134e+02,
        0.68812326946963000169666922661e+01,
        -0.10006050966910838403183860980e+01,
        0.77771377980534432092869265740e+00,
        -0.27782057523535084065932004339e+01,
        -0.60196695231264120758267380846e+02,
        0.84320405506677161018159903784e+02,
        0.11992291136182789328035130030e+02,
    ],
    [
        -0.25693933462703749003312586129e+02,
        -0.15418974869023643374053993627e+03,
        -0.23152937917604549567536039109e+03,
        0.35763911791061412378285349910e+03,
        0.93405324183624310003907691704e+02,
        -0.37458323136451633156875139351e+02,
        0.10409964950896230045147246184e+03,
        0.29840293426660503123344363579e+02,
        -0.43533456590011143754432175058e+02,
        0.96324553959188282948394950600e+02,
        -0.39177261675615439165231486172e+02,
        -0.14972683625798562581422125276e+03,
    ],
];

/// Dormand–Prince 8(5,3) integrator with 7th-order dense output.
pub type Dop853 = ExplicitRk<Dp853>;

/// The DOP853 tableau: 12 stages, the FSAL stage 13 (evaluated on
/// acceptance when the next step or the dense output needs it), three
/// extra stages for the continuous extension.
pub struct Dp853;

impl RkTableau for Dp853 {
    fn wrap_saved(s: SavedErk) -> SavedIntegrator {
        SavedIntegrator::Dop853(s)
    }
    fn unwrap_saved(s: &SavedIntegrator) -> Option<&SavedErk> {
        match s {
            SavedIntegrator::Dop853(s) => Some(s),
            _ => None,
        }
    }
    const NAME: &'static str = "DOP853";
    const ORDER: f64 = 8.0;
    const STAGES: usize = NSTAGE;
    const FSAL: usize = 12;
    const FSAL_IN_ERROR: bool = false;
    const DENSE: Range<usize> = 13..16;
    const DENSE_VECTORS: usize = 8;

    fn controller() -> Controller {
        // Hairer's factors in [0.333, 6] with his stabilised (PI) control,
        // β = 0.04 (an option of his code, whose default is 0): the plate's
        // fast modes hold the step near the stability limit, where β = 0
        // rejects a large share of the steps (scripts/bench_nonlinear.py)
        Controller { fac_min: 0.333, fac_max: 6.0, ..Controller::new(8.0, 0.04) }
    }

    fn c(i: usize) -> f64 {
        C[i]
    }

    fn a(i: usize) -> Row {
        A[i]
    }

    fn b() -> Row {
        B
    }

    /// Hairer's combination of the 5th- and 3rd-order estimates.
    fn error_norm(tol: &Tolerances, h: f64, k: &[f64], y: &[f64], ynew: &[f64], _scratch: &mut [f64]) -> f64 {
        let n = y.len();
        let (mut e5, mut e3) = (0.0, 0.0);
        for r in 0..n {
            let sk = tol.atol + tol.rtol * y[r].abs().max(ynew[r].abs());
            let mut a5 = 0.0;
            for &(j, c) in ER {
                a5 += c * k[j * n + r];
            }
            let mut a3 = 0.0;
            for &(j, c) in B {
                a3 += c * k[j * n + r];
            }
            for &(j, c) in BHH {
                a3 -= c * k[j * n + r];
            }
            e5 += (a5 / sk) * (a5 / sk);
            e3 += (a3 / sk) * (a3 / sk);
        }
        if n == 0 {
            return 0.0;
        }
        let mut deno = e5 + 0.01 * e3;
        if deno <= 0.0 {
            deno = 1.0;
        }
        h.abs() * e5 / (deno * n as f64).sqrt()
    }

    fn dense_coefficients(h: f64, k: &[f64], y: &[f64], ynew: &[f64], rc: &mut [f64]) {
        let n = y.len();
        for r in 0..n {
            let ydiff = ynew[r] - y[r];
            let bspl = h * k[r] - ydiff;
            rc[r] = y[r];
            rc[n + r] = ydiff;
            rc[2 * n + r] = bspl;
            rc[3 * n + r] = ydiff - h * k[12 * n + r] - bspl;
            for (m, dm) in D.iter().enumerate() {
                let mut acc = 0.0;
                for (&s, &d) in DSTAGES.iter().zip(dm) {
                    acc += d * k[s * n + r];
                }
                rc[(4 + m) * n + r] = h * acc;
            }
        }
    }

    #[inline]
    fn dense_eval(rc: &[f64], s: f64, out: &mut [f64]) {
        let n = out.len();
        let s1 = 1.0 - s;
        for r in 0..n {
            let c = |m: usize| rc[m * n + r];
            out[r] = c(0) + s * (c(1) + s1 * (c(2) + s * (c(3) + s1 * (c(4) + s * (c(5) + s1 * (c(6) + s * c(7)))))));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrators::butcher::{max_residual, row_sum_residual, stage_weights, trees_up_to};
    use crate::integrators::test_systems::*;
    use crate::integrators::{IntegrationError, Integrator, OdeSystem};

    fn dense_row(row: Row) -> Vec<f64> {
        let mut v = vec![0.0; NSTAGE];
        for &(j, a) in row {
            v[j] += a;
        }
        v
    }

    fn tableau() -> Vec<Vec<f64>> {
        A.iter().map(|r| dense_row(r)).collect()
    }

    #[test]
    fn order_conditions() {
        let a = tableau();
        let rs = row_sum_residual(&a, &C);
        // rows 9..12 have coefficients up to ~40: allow rounding
        assert!(rs < 1e-13, "row sums {rs}");
        let trees = trees_up_to(9);
        let phi = stage_weights(&trees, &a);
        let b = dense_row(B);
        let (r, n) = max_residual(&trees, &phi, &b, 1.0, 1..=8);
        eprintln!("DOP853 8th-order weights: {n} conditions, max residual {r:e}");
        assert_eq!(n, 200);
        assert!(r < 1e-14, "8th-order residual {r}");
        let (r9, _) = max_residual(&trees, &phi, &b, 1.0, 9..=9);
        assert!(r9 > 1e-8, "order 9 should fail: {r9}");
        // quadrature conditions separately: Σ b c^k = 1/(k+1), k < 8
        for k in 0..8 {
            let q: f64 = b.iter().zip(&C).map(|(bi, ci)| bi * ci.powi(k)).sum();
            assert!((q - 1.0 / (k as f64 + 1.0)).abs() < 1e-15, "k = {k}: {q}");
        }
        // embedded 5th-order weights B - ER (only stages 1..12 used)
        let er = dense_row(ER);
        let b5: Vec<f64> = b.iter().zip(&er).map(|(x, y)| x - y).collect();
        let (r, n) = max_residual(&trees, &phi, &b5, 1.0, 1..=5);
        eprintln!("DOP853 embedded 5th order: {n} conditions, max residual {r:e}");
        assert_eq!(n, 17);
        assert!(r < 1e-14, "5th-order residual {r}");
        let (r6, _) = max_residual(&trees, &phi, &b5, 1.0, 6..=6);
        assert!(r6 > 1e-8);
        // embedded 3rd-order weights
        let b3 = dense_row(BHH);
        let (r, n) = max_residual(&trees, &phi, &b3, 1.0, 1..=3);
        assert_eq!(n, 4);
        let (r4, _) = max_residual(&trees, &phi, &b3, 1.0, 4..=4);
        let (r6, _) = max_residual(&trees, &phi, &b5, 1.0, 6..=6);
        eprintln!("DOP853 embedded 3rd order: {n} conditions, max residual {r:e}; order-4 defect {r4:e}; 5th-order formula order-6 defect {r6:e}");
        assert!(r < 1e-14, "3rd-order residual {r}");
        assert!(r4 > 1e-6);
        // the error/dense stages use only earlier stages (explicit)
        for (i, row) in A.iter().enumerate() {
            assert!(row.iter().all(|&(j, _)| j < i));
        }
    }

    fn b_theta(th: f64) -> Vec<f64> {
        let s1 = 1.0 - th;
        let b = dense_row(B);
        let mut d = [[0.0; NSTAGE]; 4];
        for m in 0..4 {
            for (&st, &v) in DSTAGES.iter().zip(&D[m]) {
                d[m][st] = v;
            }
        }
        (0..NSTAGE)
            .map(|i| {
                let d0 = if i == 0 { 1.0 } else { 0.0 };
                let d12 = if i == 12 { 1.0 } else { 0.0 };
                let r2 = b[i];
                let r3 = d0 - b[i];
                let r4 = b[i] - d12 - r3;
                th * (r2 + s1 * (r3 + th * (r4 + s1 * (d[0][i] + th * (d[1][i] + s1 * (d[2][i] + th * d[3][i]))))))
            })
            .collect()
    }

    #[test]
    fn dense_output_order_conditions() {
        let a = tableau();
        let trees = trees_up_to(8);
        let phi = stage_weights(&trees, &a);
        let mut worst = 0.0f64;
        for k in 1..20 {
            let th = k as f64 / 20.0;
            let (r, n) = max_residual(&trees, &phi, &b_theta(th), th, 1..=7);
            assert_eq!(n, 85);
            worst = worst.max(r);
        }
        eprintln!("DOP853 dense output: 85 conditions of order <= 7 at 19 θ, max residual {worst:e}");
        assert!(worst < 1e-13, "{worst}");
        let (r8, _) = max_residual(&trees, &phi, &b_theta(0.5), 0.5, 8..=8);
        assert!(r8 > 1e-9);
    }

    fn fixed_run(sys: &mut dyn OdeSystem, y0: &[f64], t_end: f64, n: usize) -> Vec<f64> {
        let mut it = Dop853::new(y0.len(), Tolerances { rtol: 1e-6, atol: 1e-6 });
        it.reset(0.0, y0);
        let h = t_end / n as f64;
        for _ in 0..n {
            it.fixed_step(sys, h, false);
        }
        it.y().to_vec()
    }

    #[test]
    fn convergence_order_kepler() {
        assert_order_kepler("DOP853", 0.3, &[60, 85, 120, 170], 8.0, 0.6, &mut fixed_run);
    }

    #[test]
    fn convergence_order_linear() {
        assert_order_linear("DOP853", &[4, 8, 16], 8.0, 0.6, &mut fixed_run);
    }

    #[test]
    fn dense_output_convergence() {
        let e = 0.5;
        let mut sys = Kepler;
        let t0 = 0.7;
        let mut errs = Vec::new();
        for &h in &[0.2, 0.1, 0.05] {
            let mut it = Dop853::new(4, Tolerances { rtol: 1e-6, atol: 1e-6 });
            it.reset(t0, &kepler_exact(e, t0));
            it.fixed_step(&mut sys, h, true);
            let mut out = [0.0; 4];
            let mut worst = 0.0f64;
            for k in 1..10 {
                let t = t0 + h * k as f64 / 10.0;
                assert!(it.dense_output(t, &mut out));
                worst = worst.max(max_abs_diff(&out, &kepler_exact(e, t)));
            }
            let mut o2 = [0.0; 4];
            let (rc, d0, dh) = it.dense_parts();
            Dp853::dense_eval(rc, (t0 + h - d0) / dh, &mut o2);
            assert!(max_abs_diff(&o2, it.y()) <= 1e-15);
            Dp853::dense_eval(rc, (t0 - d0) / dh, &mut o2);
            assert_eq!(&o2[..], &kepler_exact(e, t0)[..]);
            errs.push(worst);
        }
        let orders = measured_orders(&errs);
        eprintln!("DOP853 dense output local errors {errs:?}, orders {orders:?}");
        for p in orders {
            assert!(p > 7.3, "local dense-output order {p} (expected ≈8)");
        }
    }

    fn tol(rtol: f64) -> Tolerances {
        Tolerances { rtol, atol: rtol }
    }

    #[test]
    fn adaptive_accuracy_and_tolerance_proportionality() {
        let e = 0.6;
        let t_end = 10.0;
        let exact = kepler_exact(e, t_end);
        let mut prev = None;
        for &rt in &[1e-6, 1e-8, 1e-10, 1e-12] {
            let mut it = Dop853::new(4, tol(rt));
            it.reset(0.0, &kepler_exact(e, 0.0));
            it.advance(&mut Kepler, t_end, 1_000_000).unwrap();
            let err = max_abs_diff(it.y(), &exact);
            eprintln!("DOP853 Kepler e=0.6 rtol {rt:e}: error {err:e}, {:?}", it.stats());
            assert!(err < 1e3 * rt, "rtol {rt}: {err}");
            if let Some(p) = prev {
                assert!(err < p);
            }
            prev = Some(err);
        }
    }

    #[test]
    fn short_calls_match_long_call() {
        let omega = 300.0;
        let mut sys = Harmonic { omega };
        let y0 = [1.0, 0.0];
        let t_end = 2.0;
        let mut long = Dop853::new(2, tol(1e-10));
        long.reset(0.0, &y0);
        long.advance(&mut sys, t_end, 10_000_000).unwrap();
        let mut short = Dop853::new(2, tol(1e-10));
        short.reset(0.0, &y0);
        for i in 1..=2000 {
            let te = if i == 2000 { t_end } else { i as f64 * 1e-3 };
            short.advance(&mut sys, te, 1000).unwrap();
        }
        let d = max_abs_diff(&[short.y()[0], short.y()[1] / omega], &[long.y()[0], long.y()[1] / omega]);
        let (sl, ss) = (long.stats(), short.stats());
        let ratio = (ss.steps_accepted + ss.steps_rejected) as f64 / (sl.steps_accepted + sl.steps_rejected) as f64;
        eprintln!("DOP853 ω = 300: long {sl:?}, short {ss:?}, diff {d:e}, ratio {ratio:.3}");
        assert!(d < 1e-7);
        assert!(ratio < 1.5);
    }

    #[test]
    fn errors_restore_state() {
        let mut sys = Harmonic { omega: 10.0 };
        let mut it = Dop853::new(2, tol(1e-8));
        it.reset(0.0, &[1.0, 0.0]);
        it.advance(&mut sys, 0.5, 10_000).unwrap();
        let before = it.save();
        assert!(matches!(it.advance(&mut sys, 100.0, 10), Err(IntegrationError::TooManySteps { .. })));
        assert_eq!(it.save(), before);
        assert!(assert_restore_refusals(&mut it) > 3 * 5);
        let mut bad = Blowup { t_bad: 0.75 };
        let mut it2 = Dop853::new(2, tol(1e-8));
        it2.reset(0.0, &[1.0, 0.0]);
        it2.advance(&mut bad, 0.5, 10_000).unwrap();
        let s = it2.save();
        assert!(matches!(it2.advance(&mut bad, 1.0, 10_000), Err(IntegrationError::NonFinite { .. })));
        assert_eq!(it2.save(), s);
    }

    #[test]
    fn save_restore_bit_for_bit() {
        let (mut a, mut b) = (Dop853::new(4, tol(1e-9)), Dop853::new(4, tol(1e-9)));
        assert_restore_bit_for_bit(&mut a, &mut b, &mut Kepler, &kepler_exact(0.6, 0.0), 1.3, 7);
    }

    #[test]
    fn observed_grid() {
        let w = 3.0;
        let mut sys = Harmonic { omega: w };
        let mut it = Dop853::new(2, tol(1e-11));
        it.reset(0.0, &[1.0, 0.0]);
        let mut seen: Vec<(f64, f64)> = Vec::new();
        let dt = 0.01;
        for &te in &[0.1, 0.255, 0.3, 1.0] {
            let mut obs = |t: f64, y: &[f64]| seen.push((t, y[0]));
            it.advance_observed(&mut sys, te, 100_000, 0.0, dt, &mut obs).unwrap();
            assert_eq!(it.t(), te);
        }
        assert_eq!(seen.len(), 100);
        for (k, &(t, y0)) in seen.iter().enumerate() {
            let tk = (k + 1) as f64 * dt;
            assert!((t - tk).abs() < 1e-14, "{t} vs {tk}");
            assert!((y0 - (w * t).cos()).abs() < 1e-9, "t = {t}: {y0}");
        }
        // observed and plain advance agree bit for bit (dense output does not
        // change the step sequence)
        let mut a = Dop853::new(2, tol(1e-9));
        let mut b = Dop853::new(2, tol(1e-9));
        a.reset(0.0, &[1.0, 0.0]);
        b.reset(0.0, &[1.0, 0.0]);
        let mut obs = |_: f64, _: &[f64]| {};
        a.advance_observed(&mut sys, 3.0, 100_000, 0.0, 0.05, &mut obs).unwrap();
        b.advance(&mut sys, 3.0, 100_000).unwrap();
        assert_eq!(a.y(), b.y());
        assert_eq!(a.stats().steps_accepted, b.stats().steps_accepted);
    }
}

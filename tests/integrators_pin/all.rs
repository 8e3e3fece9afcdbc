//! Bit-for-bit pins of every integrator (Radau5, Magnus4, CachedExp,
//! LinearAuto with and without switches, DOPRI5, DOP853): a hash of their
//! results, observed output, statistics, saved states, rollbacks and the
//! messages of bad arguments and bad restores. The hashes were recorded
//! before the integrators shared one state struct and one advancing method
//! (src/integrators/state.rs); a change of any bit or message fails here.
//! Each case has two hashes: the trajectory part (unchanged since the
//! split, when it was recorded from the f64-vector saved states and checked
//! against the combined pins) and the saved-state part (saved states as
//! postcard bytes, restore messages), recorded anew when the saved states
//! became serde-derived structs.
//! `PIN_PRINT=1 cargo test --release --test integrators_pin -- --nocapture`
//! prints the hashes.
use super::{Duffing, Hash, Split};
use nalgebra::DMatrix;
use rotating_plate::integrators::{
    CachedExp, Dop853, Dopri5, Integrator, LinearAuto, Magnus4, OdeSystem, Radau5, SavedErk, SavedIntegrator,
    Tolerances, MAX_SAVED_COUNT,
};

struct VanDerPol(f64);
impl OdeSystem for VanDerPol {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[1];
        d[1] = self.0 * (1.0 - y[0] * y[0]) * y[1] - y[0];
    }
}
struct Spun {
    b: Vec<DMatrix<f64>>,
    omega_s: f64,
    kappa: f64,
}
impl Spun {
    fn new(omega_s: f64, kappa: f64) -> Spun {
        let (w1, w2) = (30.0f64, 1200.0f64);
        let mut b: Vec<DMatrix<f64>> = (0..4).map(|_| DMatrix::zeros(5, 5)).collect();
        b[0][(0, 2)] = 1.0;
        b[0][(1, 3)] = 1.0;
        b[0][(2, 0)] = -w1 * w1;
        b[0][(3, 1)] = -w2 * w2;
        b[0][(2, 1)] = 50.0;
        b[0][(3, 0)] = 50.0;
        b[1][(2, 3)] = -2.0;
        b[1][(3, 2)] = 2.0;
        b[2][(2, 0)] = 1.0;
        b[2][(3, 1)] = 0.5;
        b[2][(2, 4)] = -0.01;
        b[3][(2, 4)] = -0.02;
        b[3][(3, 4)] = -0.05;
        b[3][(2, 1)] = 0.3;
        Spun { b, omega_s, kappa }
    }
    fn hub(&self, t: f64) -> (f64, f64) {
        let k = self.kappa;
        (self.omega_s * (t - (k * t).sin() / k), self.omega_s * (1.0 - (k * t).cos()))
    }
}
impl OdeSystem for Spun {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        let mut c = [0.0; 4];
        self.linear_coefficients(t, &mut c);
        for i in 0..4 {
            let mut acc = 0.0;
            for (k, b) in self.b.iter().enumerate() {
                let mut r = b[(i, 4)];
                for j in 0..4 {
                    r += b[(i, j)] * y[j];
                }
                acc += c[k] * r;
            }
            dydt[i] = acc;
        }
    }
    fn augmented_linear(&mut self, t: f64, m: &mut DMatrix<f64>) -> bool {
        let mut c = [0.0; 4];
        self.linear_coefficients(t, &mut c);
        m.fill(0.0);
        for (k, b) in self.b.iter().enumerate() {
            m.zip_apply(b, |x, y| *x += c[k] * y);
        }
        true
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

fn exercise(integ: &mut dyn Integrator, sys: &mut dyn OdeSystem, y0: &[f64], t_end: f64) -> [u64; 2] {
    let mut h = Split::new();
    let res = |h: &mut Split, r: Result<(), rotating_plate::integrators::IntegrationError>| match r {
        Ok(()) => h.u(1),
        Err(e) => h.s(&format!("{e:?}")),
    };
    integ.reset(0.0, y0);
    let n = 40;
    for i in 1..=n {
        let r = integ.advance(sys, t_end * i as f64 / n as f64, 100_000);
        res(&mut h, r);
        h.all(integ.y());
        h.f(integ.t());
        h.f(integ.proposed_step().unwrap_or(-1.0));
    }
    let s = integ.stats();
    h.s(&format!("{s:?}"));
    let saved = integ.save();
    h.saved(&saved);
    let mut obs = Vec::new();
    let r = integ.advance_observed(sys, 2.0 * t_end, 100_000, t_end + 0.013 * t_end, 0.0371 * t_end, &mut |t, y| {
        obs.push(t);
        obs.extend_from_slice(y);
    });
    res(&mut h, r);
    h.all(&obs);
    h.all(integ.y());
    let mut out = vec![0.0; y0.len()];
    if integ.interpolate(2.0 * t_end - 1e-3 * t_end, &mut out) {
        h.all(&out);
    } else {
        h.f(-7.0);
    }
    h.s(&format!("{:?}", integ.stats()));
    integ.restore(&saved).unwrap();
    let r = integ.advance(sys, 2.0 * t_end, 100_000);
    res(&mut h, r);
    h.all(integ.y());
    h.s(&format!("{:?}", integ.stats()));
    let before = integ.save();
    let r = integ.advance(sys, 3.0 * t_end, 3);
    res(&mut h, r);
    h.saved(&integ.save());
    h.saved(&before);
    h.all(integ.y());
    h.t_only(&[integ.t(), integ.proposed_step().unwrap_or(-1.0)]);
    // bad arguments
    let r = integ.advance(sys, f64::NAN, 10);
    res(&mut h, r);
    let r = integ.advance(sys, -1.0, 10);
    res(&mut h, r);
    let r = integ.advance_observed(sys, 4.0 * t_end, 10, 0.0, -1.0, &mut |_, _| {});
    res(&mut h, r);
    let r = integ.advance_observed(sys, f64::NAN, 10, 0.0, 1.0, &mut |_, _| {});
    res(&mut h, r);
    h.all(integ.y());
    // restore errors: another dimension, non-finite t, negative h, a
    // counter over the limit, another method
    let mut bad = before.clone();
    bad.step_mut().y.push(1.0);
    h.saved_msg(&format!("{:?}", integ.restore(&bad)));
    let mut bad = before.clone();
    bad.step_mut().t = f64::NAN;
    h.saved_msg(&format!("{:?}", integ.restore(&bad)));
    let mut bad = before.clone();
    bad.step_mut().h = -3.0;
    h.saved_msg(&format!("{:?}", integ.restore(&bad)));
    let mut bad = before.clone();
    bad.step_mut().stats.rhs_evaluations = MAX_SAVED_COUNT + 1;
    h.saved_msg(&format!("{:?}", integ.restore(&bad)));
    let other = match &before {
        SavedIntegrator::Magnus4(s) => SavedIntegrator::Dopri5(SavedErk { step: s.clone(), err_old: 1.0 }),
        s => SavedIntegrator::Magnus4(s.step().clone()),
    };
    h.saved_msg(&format!("{:?}", integ.restore(&other)));
    h.saved(&integ.save());
    // The trajectory part goes on from the rolled-back state `before`,
    // restored, so that it does not depend on which spoiled states a format
    // accepts (the f64-vector states before the serde-derived ones took
    // some of them).
    integ.restore(&before).unwrap();
    continuation(integ, sys, t_end, &mut h.t);
    [h.t.0, h.s.0]
}

/// A tolerance change, and on.
fn continuation(integ: &mut dyn Integrator, sys: &mut dyn OdeSystem, t_end: f64, h: &mut Hash) {
    integ.set_tolerances(Tolerances { rtol: 1e-4, atol: 1e-7 });
    match integ.advance(sys, 4.0 * t_end, 100_000) {
        Ok(()) => h.u(1),
        Err(e) => h.s(&format!("{e:?}")),
    }
    h.all(integ.y());
    h.s(&format!("{:?}", integ.stats()));
}

#[test]
fn every_integrator_is_bit_for_bit_as_recorded() {
    let tol = |rtol: f64, atol: f64| Tolerances { rtol, atol };
    let mut v: Vec<(String, [u64; 2])> = Vec::new();
    for (rtol, atol) in [(1e-10, 1e-12), (1e-5, 1e-8)] {
        let mut r = Radau5::new(2, tol(rtol, atol));
        v.push((format!("radau5 duffing {rtol}"), exercise(&mut r, &mut Duffing, &[1.0, 0.0], 10.0)));
        let mut r = Radau5::new(2, tol(rtol, atol));
        v.push((format!("radau5 vdp5 {rtol}"), exercise(&mut r, &mut VanDerPol(5.0), &[2.0, 0.0], 5.0)));
        let mut r = Radau5::new(2, tol(rtol, atol));
        v.push((format!("radau5 vdp1000 {rtol}"), exercise(&mut r, &mut VanDerPol(1000.0), &[2.0, 0.0], 50.0)));
        let mut d = Dopri5::new(2, tol(rtol, atol));
        v.push((format!("dopri5 vdp {rtol}"), exercise(&mut d, &mut VanDerPol(5.0), &[2.0, 0.0], 5.0)));
        let mut d = Dop853::new(2, tol(rtol, atol));
        v.push((format!("dop853 duffing {rtol}"), exercise(&mut d, &mut Duffing, &[1.0, 0.0], 10.0)));
        for (ws, k) in [(0.5, 0.3), (20.0, 3.0)] {
            let y0 = [1e-3, -2e-4, 0.0, 0.1];
            let mut m = Magnus4::new(4, tol(rtol, atol));
            v.push((format!("magnus spun {ws} {rtol}"), exercise(&mut m, &mut Spun::new(ws, k), &y0, 1.0)));
            let mut c = CachedExp::new(4, tol(rtol, atol));
            v.push((format!("cexp spun {ws} {rtol}"), exercise(&mut c, &mut Spun::new(ws, k), &y0, 1.0)));
            let mut a = LinearAuto::new(4, tol(rtol, atol));
            let hsh = exercise(&mut a, &mut Spun::new(ws, k), &y0, 1.0);
            v.push((format!("auto spun {ws} {rtol} switches {}", a.switches), hsh));
        }
    }
    let lines = |k: usize| -> String { v.iter().map(|(n, h)| format!("{n}: {:#018x}\n", h[k])).collect() };
    let (trajectory, saved) = (lines(0), lines(1));
    if std::env::var_os("PIN_PRINT").is_some() {
        print!("trajectory:\n{trajectory}saved:\n{saved}");
    }
    for (got, expected, what) in [
        (&trajectory, EXPECTED_TRAJECTORY, "integrator results changed"),
        (&saved, EXPECTED_SAVED, "saved states or restore messages changed"),
    ] {
        for (g, e) in got.lines().zip(expected.lines()) {
            assert_eq!(g, e, "{what}");
        }
        assert_eq!(got.lines().count(), expected.lines().count(), "{what}");
    }
}

/// The trajectory part of [`EXPECTED`]: results, observed output,
/// interpolation, statistics, rollbacks and the messages of bad arguments
/// (split from it with the integrators unchanged).
const EXPECTED_TRAJECTORY: &str = "\
radau5 duffing 0.0000000001: 0x979305caadaec5c6
radau5 vdp5 0.0000000001: 0x6875ef66d698c180
radau5 vdp1000 0.0000000001: 0x4f4cd9714048e210
dopri5 vdp 0.0000000001: 0x9f10be7c39c38a80
dop853 duffing 0.0000000001: 0x9189d1a84684afc3
magnus spun 0.5 0.0000000001: 0x011ef29fccd67f45
cexp spun 0.5 0.0000000001: 0x50f9a77bd8cf2605
auto spun 0.5 0.0000000001 switches 6: 0x15750fe531659832
magnus spun 20 0.0000000001: 0x8003e690b7e01a7f
cexp spun 20 0.0000000001: 0xd93e113172db2c8b
auto spun 20 0.0000000001 switches 6: 0x3539c1063ae9c2e6
radau5 duffing 0.00001: 0xee081ff14e9aa008
radau5 vdp5 0.00001: 0xc96e58988f0b2850
radau5 vdp1000 0.00001: 0x377c3a3303296116
dopri5 vdp 0.00001: 0xc1048a7ba9ae1905
dop853 duffing 0.00001: 0x042af66e2fa57766
magnus spun 0.5 0.00001: 0x856d1ea6eb5ef6c9
cexp spun 0.5 0.00001: 0x84e8bd12c74058da
auto spun 0.5 0.00001 switches 0: 0x0aaef27bd2c6a080
magnus spun 20 0.00001: 0x3f536b7940d23219
cexp spun 20 0.00001: 0xee56b50109920bc9
auto spun 20 0.00001 switches 6: 0xda18b9801ad27934
";

/// The saved-state part: saved states and the messages of refused restores.
const EXPECTED_SAVED: &str = "\
radau5 duffing 0.0000000001: 0x1e2fdfdc55b7003d
radau5 vdp5 0.0000000001: 0xead716e7e9451c69
radau5 vdp1000 0.0000000001: 0x45b1cd45a23b172f
dopri5 vdp 0.0000000001: 0x699815c90a3db196
dop853 duffing 0.0000000001: 0xf361304cb77ba07a
magnus spun 0.5 0.0000000001: 0x7d71193209f6ef27
cexp spun 0.5 0.0000000001: 0x1d6b83427217c5d5
auto spun 0.5 0.0000000001 switches 6: 0x2e53ba04bcdaeab7
magnus spun 20 0.0000000001: 0xebc48ea9c41ab4f8
cexp spun 20 0.0000000001: 0xebe23387540ce99b
auto spun 20 0.0000000001 switches 6: 0x3b9b1e2223e67e98
radau5 duffing 0.00001: 0x536358432bcd19ec
radau5 vdp5 0.00001: 0x5deacf3cea5dfba8
radau5 vdp1000 0.00001: 0x3857bd7766df9254
dopri5 vdp 0.00001: 0xe39381da359e4056
dop853 duffing 0.00001: 0x8336fa8b6238d76f
magnus spun 0.5 0.00001: 0x551e9e31dd3213dc
cexp spun 0.5 0.00001: 0x62aedad4644b80fb
auto spun 0.5 0.00001 switches 0: 0xcf01fcfdc3a3462f
magnus spun 20 0.00001: 0x60b8303270e95f28
cexp spun 20 0.00001: 0x3f4b7249d1575b65
auto spun 20 0.00001 switches 6: 0x217eebe7d0b5cc4d
";

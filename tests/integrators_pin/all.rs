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
radau5 duffing 0.0000000001: 0x01792193be613b7a
radau5 vdp5 0.0000000001: 0x464c3d4d585cca4c
radau5 vdp1000 0.0000000001: 0x92b2e728fdd8f344
dopri5 vdp 0.0000000001: 0x3f073cececc8c7c4
dop853 duffing 0.0000000001: 0xa63e0d86d45ee6c3
magnus spun 0.5 0.0000000001: 0x4e9967f2b1f64909
cexp spun 0.5 0.0000000001: 0xa9a3efff4d38bb71
auto spun 0.5 0.0000000001 switches 6: 0x4fded419523ab7e6
magnus spun 20 0.0000000001: 0xf606b58882aeb3d7
cexp spun 20 0.0000000001: 0x0a6e2293970e19ef
auto spun 20 0.0000000001 switches 6: 0xf05b213552c2983e
radau5 duffing 0.00001: 0x5a8c11e1f78cb958
radau5 vdp5 0.00001: 0xc1b3070d55c2e3d0
radau5 vdp1000 0.00001: 0xa97ea30009e887ce
dopri5 vdp 0.00001: 0xa7b9b52987db179d
dop853 duffing 0.00001: 0x8b5b8d7c0fca1a9e
magnus spun 0.5 0.00001: 0xfab0bff34db944ed
cexp spun 0.5 0.00001: 0x8f0f703511831bce
auto spun 0.5 0.00001 switches 0: 0xb8ced01de4573eb0
magnus spun 20 0.00001: 0x3a7d0e818646c121
cexp spun 20 0.00001: 0x880e045a498b064d
auto spun 20 0.00001 switches 6: 0x5545c393d07c38e8
";

/// The saved-state part: saved states and the messages of refused restores.
const EXPECTED_SAVED: &str = "\
radau5 duffing 0.0000000001: 0x6ed781daa3a57d5d
radau5 vdp5 0.0000000001: 0xc0651ef742decc69
radau5 vdp1000 0.0000000001: 0xfc447637a8600d2f
dopri5 vdp 0.0000000001: 0x6286569a0a3ebb56
dop853 duffing 0.0000000001: 0x47c8cb004cc5157a
magnus spun 0.5 0.0000000001: 0xafeff06a83b48027
cexp spun 0.5 0.0000000001: 0x82135759c447b295
auto spun 0.5 0.0000000001 switches 6: 0x3ec8644af1c2dfb7
magnus spun 20 0.0000000001: 0x48d82cb731412538
cexp spun 20 0.0000000001: 0xdcd45ab76f5c82db
auto spun 20 0.0000000001 switches 6: 0x1540743d20a0fe38
radau5 duffing 0.00001: 0x02ca4b17660c8f2c
radau5 vdp5 0.00001: 0x76d63cd4c623ff88
radau5 vdp1000 0.00001: 0xce001a314efe8294
dopri5 vdp 0.00001: 0xc34d667614a6abd6
dop853 duffing 0.00001: 0x776255390dffaeef
magnus spun 0.5 0.00001: 0xfe6c8dcd46f62c9c
cexp spun 0.5 0.00001: 0xedd7ae5f9c6f677b
auto spun 0.5 0.00001 switches 0: 0x005f19861fad2acf
magnus spun 20 0.00001: 0xc7133b50fe955fa8
cexp spun 20 0.00001: 0x1e2b0088c1c51fe5
auto spun 20 0.00001 switches 6: 0x005ea93e84dd0b4d
";

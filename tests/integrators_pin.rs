//! Bit-for-bit pins of the explicit Runge–Kutta integrators: a hash of every
//! bit they produce (states after short and long calls, observed dense
//! output, interpolation, statistics, saved states, a rolled-back failure)
//! on three systems. The hashes were recorded from the integrators as they
//! were before their step loop became one generic implementation over a
//! tableau (src/integrators/erk.rs); a change of any result bit fails here.
//! Trajectory and saved states are hashed apart: the trajectory hashes were
//! split from the combined ones with the integrators unchanged; the
//! saved-state hashes (postcard bytes of the serde-derived saved states)
//! were recorded anew with them.
//! `PIN_PRINT=1 cargo test --release --test integrators_pin -- --nocapture`
//! prints the hashes.

use rotating_plate::integrators::{Dop853, Dopri5, Integrator, OdeSystem, SavedIntegrator, Tolerances};

/// Every integrator, pinned the same way.
#[path = "integrators_pin/all.rs"]
mod all;

/// FNV-1a over the bits of f64 and u64 values.
struct Hash(u64);

impl Hash {
    fn new() -> Hash {
        Hash(0xcbf2_9ce4_8422_2325)
    }
    fn u(&mut self, v: u64) {
        for b in v.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn f(&mut self, v: f64) {
        self.u(v.to_bits());
    }
    fn all(&mut self, v: &[f64]) {
        for &x in v {
            self.f(x);
        }
    }
    fn s(&mut self, s: &str) {
        for b in s.bytes() {
            self.u(b as u64);
        }
    }
}

/// A trajectory hash and a saved-state hash, fed separately.
struct Split {
    /// Everything but saved states and restore messages: results, observed
    /// output, interpolation, statistics, rollbacks.
    t: Hash,
    /// Saved states (their postcard encoding) and the messages of refused
    /// restores.
    s: Hash,
}

impl Split {
    fn new() -> Split {
        Split { t: Hash::new(), s: Hash::new() }
    }
    fn u(&mut self, v: u64) {
        self.t.u(v);
    }
    fn f(&mut self, v: f64) {
        self.t.f(v);
    }
    fn all(&mut self, v: &[f64]) {
        self.t.all(v);
    }
    fn s(&mut self, v: &str) {
        self.t.s(v);
    }
    /// Into the trajectory hash only (what the combined hash of the pins
    /// before the split did not have).
    fn t_only(&mut self, v: &[f64]) {
        self.t.all(v);
    }
    fn saved(&mut self, v: &SavedIntegrator) {
        for b in postcard::to_stdvec(v).unwrap() {
            self.s.u(b as u64);
        }
    }
    fn saved_msg(&mut self, v: &str) {
        self.s.s(v);
    }
}

/// Forced oscillator with a cubic spring: x'' + 0.1 x' + x + x³ = sin(1.3 t).
struct Duffing;
impl OdeSystem for Duffing {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[1];
        d[1] = -0.1 * y[1] - y[0] - y[0].powi(3) + (1.3 * t).sin();
    }
}

/// Kepler orbit, eccentricity 0.6.
struct Kepler;
impl OdeSystem for Kepler {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
        let r3 = (y[0] * y[0] + y[1] * y[1]).powf(1.5);
        d[0] = y[2];
        d[1] = y[3];
        d[2] = -y[0] / r3;
        d[3] = -y[1] / r3;
    }
}

/// Van der Pol, mu = 5 (mildly stiff).
struct VanDerPol;
impl OdeSystem for VanDerPol {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = y[1];
        d[1] = 5.0 * (1.0 - y[0] * y[0]) * y[1] - y[0];
    }
}

fn exercise(integ: &mut dyn Integrator, sys: &mut dyn OdeSystem, y0: &[f64], t_end: f64) -> [u64; 2] {
    let mut h = Split::new();
    integ.reset(0.0, y0);
    // many short calls
    let n = 40;
    for i in 1..=n {
        integ.advance(sys, t_end * i as f64 / n as f64, 100_000).unwrap();
        h.all(integ.y());
        h.f(integ.proposed_step().unwrap_or(-1.0));
    }
    let s = integ.stats();
    h.u(s.steps_accepted);
    h.u(s.steps_rejected);
    h.u(s.rhs_evaluations);
    let saved = integ.save();
    h.saved(&saved);
    // one long observed call
    let mut obs = Vec::new();
    integ
        .advance_observed(sys, 2.0 * t_end, 100_000, t_end + 0.013, 0.0371, &mut |t, y| {
            obs.push(t);
            obs.extend_from_slice(y);
        })
        .unwrap();
    h.all(&obs);
    h.all(integ.y());
    let mut out = vec![0.0; y0.len()];
    if integ.interpolate(2.0 * t_end - 1e-3, &mut out) {
        h.all(&out);
    } else {
        h.f(-7.0);
    }
    // restore and redo: the same bits again
    integ.restore(&saved).unwrap();
    integ.advance(sys, 2.0 * t_end, 100_000).unwrap();
    h.all(integ.y());
    // a failure rolls back
    let before = integ.save();
    assert!(integ.advance(sys, 3.0 * t_end, 3).is_err());
    assert_eq!(integ.save(), before);
    h.saved(&before);
    // the rolled-back state, in the trajectory part too
    h.t_only(integ.y());
    h.t_only(&[integ.t(), integ.proposed_step().unwrap_or(-1.0)]);
    [h.t.0, h.s.0]
}

fn hashes() -> Vec<(&'static str, [u64; 2])> {
    let tol = |rtol: f64, atol: f64| Tolerances { rtol, atol };
    let mut v = Vec::new();
    for (rtol, atol) in [(1e-10, 1e-12), (1e-5, 1e-8)] {
        let mut d5 = Dopri5::new(2, tol(rtol, atol));
        let mut d8 = Dop853::new(2, tol(rtol, atol));
        v.push(("dopri5 duffing", exercise(&mut d5, &mut Duffing, &[1.0, 0.0], 10.0)));
        v.push(("dop853 duffing", exercise(&mut d8, &mut Duffing, &[1.0, 0.0], 10.0)));
        let mut d5 = Dopri5::new(4, tol(rtol, atol));
        let mut d8 = Dop853::new(4, tol(rtol, atol));
        let k0 = [0.4, 0.0, 0.0, (1.6f64 / 0.4).sqrt()];
        v.push(("dopri5 kepler", exercise(&mut d5, &mut Kepler, &k0, 6.0)));
        v.push(("dop853 kepler", exercise(&mut d8, &mut Kepler, &k0, 6.0)));
        let mut d5 = Dopri5::new(2, tol(rtol, atol));
        let mut d8 = Dop853::new(2, tol(rtol, atol));
        d8.set_dense_output(true);
        v.push(("dopri5 vdp", exercise(&mut d5, &mut VanDerPol, &[2.0, 0.0], 5.0)));
        v.push(("dop853 vdp dense", exercise(&mut d8, &mut VanDerPol, &[2.0, 0.0], 5.0)));
    }
    v
}

#[test]
fn explicit_rk_results_are_pinned_bit_for_bit() {
    let got = hashes();
    if std::env::var("PIN_PRINT").is_ok() {
        for (n, [t, s]) in &got {
            println!("{n}: trajectory {t:#018x}, saved {s:#018x}");
        }
    }
    assert_eq!(got.len(), PINNED_TRAJECTORY.len());
    for (i, (name, [t, s])) in got.iter().enumerate() {
        let (wt, ws) = (PINNED_TRAJECTORY[i], PINNED_SAVED[i]);
        assert_eq!(*t, wt, "{name}: trajectory {t:#018x} != pinned {wt:#018x}");
        assert_eq!(*s, ws, "{name}: saved states {s:#018x} != pinned {ws:#018x}");
    }
}

/// The trajectory part (order of [`hashes`]): split from the combined pins
/// with the integrators unchanged.
const PINNED_TRAJECTORY: [u64; 12] = [
    0x55b1e004dd520873,
    0xf70996ed27140309,
    0xb951a8742cd31c3a,
    0x832bc7247074eb52,
    0x709c6b0ca2b1045a,
    0x51a2c778efb875e3,
    0x8514307e70c1da12,
    0x3095075b90269b7d,
    0x848224f5f941d99d,
    0xdfd09b829252f5dc,
    0x9b321e1dc62e2311,
    0xfc68d196cca9ae55,
];

/// The saved states and restore messages (order of [`hashes`]).
const PINNED_SAVED: [u64; 12] = [
    0x54cfa7201a40a0a8,
    0xfdaf705d77e12c26,
    0x4f231cfa08d1bfae,
    0xd65b9f1c6ea94235,
    0x1e1423ed0e61c79a,
    0x1af1b5a4103a5061,
    0xd419014bb9d56f48,
    0x631165d9261e2c73,
    0x8daa631b9c8fd2b3,
    0x5b9ae5d35a8074d9,
    0x8c5c3e70fde40dfa,
    0x6e39742fa7123f13,
];

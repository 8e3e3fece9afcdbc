//! The range in which the model's numbers mean something (docs/model.md
//! §5.8): bounds on the hub inputs and on the modal state, each with its
//! physical reason. Outside them the small-strain plate model does not apply
//! (a diverging run, an absurd input); a caller refuses such values instead
//! of computing with them, so that no output overflows to inf or NaN.
//!
//! With c = √(E/ρ) the bar speed of the material (m/s), L = max(a, b) the
//! plate's largest side and r = R + a the rim radius:
//! - hub speed: |ω| r ≤ c (rad/s): beyond it the rim moves faster than
//!   sound in the material and the centrifugal strain ρω²r²/E exceeds 1;
//! - hub acceleration: |ω̇| r² ≤ c² (rad/s²): the Euler load's strain
//!   ρ|ω̇|r²/E at most 1;
//! - deflection: |q_i| max|φ_i| ≤ L (m) for every mode: no mode deflects the
//!   plate by more than its own size;
//! - deflection rate: |q̇_i| max|φ_i| ≤ c (m/s): no material speed beyond
//!   the bar speed (the strain of a wave carrying speed v is v/c);
//! - communication step: h ω_top ≤ 1e10 rad (ω_top the fastest natural
//!   frequency at rest): over a longer step the phase of the fastest mode is
//!   lost to round-off (1e10 rad × 2.2e-16 ≈ 2e-6 rad).
//!
//! max|φ_i| is the largest magnitude of basis function i over the quadrature
//! points (1 for the sines).

use super::Plate;
use crate::config::Config;

/// Largest ω_top·h of one communication step (rad).
pub const MAX_STEP_PHASE: f64 = 1e10;

/// The bounds of one assembled plate.
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    /// Bar speed c = √(E/ρ) (m/s).
    pub bar_speed: f64,
    /// Rim radius r = R + a (m).
    pub rim: f64,
    /// Largest side L = max(a, b) (m).
    pub size: f64,
    /// Largest |ω| (rad/s).
    pub omega: f64,
    /// Largest |ω̇| (rad/s²).
    pub omega_dot: f64,
    /// Largest |q_i| (m), per modal coordinate.
    pub q: Vec<f64>,
    /// Largest |q̇_i| (m/s), per modal coordinate.
    pub qd: Vec<f64>,
    /// Fastest natural frequency at rest ω_top (rad/s; 0 without modes).
    pub omega_top: f64,
    /// Lowest natural frequency at rest ω₁(0) (rad/s; 0 without modes): the
    /// linear level's first critical speed.
    pub omega_crit: f64,
}

/// A value outside its bound: what, its value, the bound, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    pub what: String,
    pub value: f64,
    pub bound: f64,
    pub reason: &'static str,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} = {:e} is beyond the model's bound {:e}: {}", self.what, self.value, self.bound, self.reason)
    }
}

const OMEGA_WHY: &str =
    "the rim speed |omega| (R + a) would exceed the bar speed sqrt(E/rho) of the material (centrifugal strain > 1)";
const OMEGA_DOT_WHY: &str = "the Euler load's strain |omega_dot| (R + a)^2 / (E/rho) would exceed 1";
const Q_WHY: &str = "this mode alone would deflect the plate by more than its size max(a, b)";
const QD_WHY: &str = "this mode alone would move the plate faster than the bar speed sqrt(E/rho) of the material";

/// The input bounds of a configuration, without assembling: the largest
/// |ω| (rad/s) and |ω̇| (rad/s²).
pub fn input_bounds(cfg: &Config) -> (f64, f64) {
    let c = (cfg.material.e / cfg.material.rho).sqrt();
    let rim = cfg.hub.r + cfg.plate.a;
    (c / rim, c * c / (rim * rim))
}

/// The hub inputs of a configuration against their bounds.
pub fn check_inputs(cfg: &Config, omega: f64, omega_dot: f64) -> Result<(), Violation> {
    let (w, wd) = input_bounds(cfg);
    if !(omega.abs() <= w) {
        return Err(Violation { what: "omega".into(), value: omega, bound: w, reason: OMEGA_WHY });
    }
    if !(omega_dot.abs() <= wd) {
        return Err(Violation { what: "omega_dot".into(), value: omega_dot, bound: wd, reason: OMEGA_DOT_WHY });
    }
    Ok(())
}

impl Bounds {
    /// The bounds of an assembled plate.
    pub fn of(plate: &Plate) -> Bounds {
        let cfg = &plate.cfg;
        let c = (cfg.material.e / cfg.material.rho).sqrt();
        let rim = cfg.hub.r + cfg.plate.a;
        let size = cfg.plate.a.max(cfg.plate.b);
        let (omega, omega_dot) = input_bounds(cfg);
        let peaks = plate.basis_peaks();
        let f = plate.frequencies(0.0).frequencies;
        let finite = || f.iter().map(|w| w.abs()).filter(|w| w.is_finite());
        let omega_top = finite().fold(0.0, f64::max);
        let omega_crit = finite().fold(f64::INFINITY, f64::min);
        let omega_crit = if omega_crit.is_finite() { omega_crit } else { 0.0 };
        Bounds {
            bar_speed: c,
            rim,
            size,
            omega,
            omega_dot,
            q: peaks.iter().map(|&p| size / p).collect(),
            qd: peaks.iter().map(|&p| c / p).collect(),
            omega_top,
            omega_crit,
        }
    }

    /// The modal state against its bounds, `name(i)` naming coordinate i of
    /// q and `rate(i)` of q̇ in the message (NaN fails too).
    pub fn check_state(
        &self,
        q: &[f64],
        qd: &[f64],
        name: impl Fn(usize) -> String,
        rate: impl Fn(usize) -> String,
    ) -> Result<(), Violation> {
        for (i, (&x, &b)) in q.iter().zip(&self.q).enumerate() {
            if !(x.abs() <= b) {
                return Err(Violation { what: name(i), value: x, bound: b, reason: Q_WHY });
            }
        }
        for (i, (&x, &b)) in qd.iter().zip(&self.qd).enumerate() {
            if !(x.abs() <= b) {
                return Err(Violation { what: rate(i), value: x, bound: b, reason: QD_WHY });
            }
        }
        Ok(())
    }

    /// The longest communication step (s): ω_top h ≤ [`MAX_STEP_PHASE`].
    pub fn max_step(&self) -> f64 {
        if self.omega_top > 0.0 {
            MAX_STEP_PHASE / self.omega_top
        } else {
            f64::INFINITY
        }
    }
}

/// Why a run at hub speed |ω| ≤ `omega` may have diverged, for the message
/// of a state bound violation (empty where no level-specific reason
/// applies).
pub fn divergence_hint(cfg: &Config, omega: f64, omega_crit: f64) -> String {
    use crate::config::{Inplane, Level};
    match cfg.level {
        Level::Linear if omega_crit > 0.0 && omega >= omega_crit => format!(
            "; the linear level has no centrifugal stiffening and diverges above its first critical speed omega_1(0) = {omega_crit:.6e} rad/s (|omega| reached {omega:.6e} rad/s): a level from stiffened up keeps the stiffening"
        ),
        Level::Stiffened | Level::Averaged if matches!(cfg.inplane(), Inplane::Fixed | Inplane::Immovable) => format!(
            "; at level {} with the in-plane edges held ({}) the prestress softens the plate, which diverges above a critical speed below omega_1(0) = {omega_crit:.6e} rad/s (|omega| reached {omega:.6e} rad/s; `plate campbell` shows where), and only the nonlinear levels bound the motion{}",
            cfg.level.name(),
            cfg.inplane().name(),
            if cfg.level == Level::Averaged { " (the averaged terms leave a mode near buckling uncorrected)" } else { "" }
        ),
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    /// The divergence hint names the level, and at averaged why its terms
    /// do not bound a buckling mode.
    #[test]
    fn divergence_hint_names_the_condensed_level() {
        for (level, extra) in [(crate::config::Level::Stiffened, false), (crate::config::Level::Averaged, true)] {
            let cfg = Config { level, ..Config::default() };
            let h = divergence_hint(&cfg, 1400.0, 1544.8);
            assert!(h.contains(&format!("at level {} with the in-plane edges held", level.name())), "{h}");
            assert_eq!(h.contains("uncorrected"), extra, "{h}");
        }
    }

    #[test]
    fn paper_plate_bounds_follow_from_the_material_and_size() {
        let p = Plate::new(&Config::default());
        let b = Bounds::of(&p);
        // steel: c = sqrt(2.1e11 / 7850) = 5172.2 m/s; r = a = 1 m; L = 1 m
        assert!((b.bar_speed - 5172.2).abs() < 0.1, "{}", b.bar_speed);
        assert!((b.omega - b.bar_speed / 1.0).abs() < 1e-9);
        assert!((b.omega_dot - b.bar_speed.powi(2)).abs() < 1e-3);
        // sines: max |phi| = 1 (up to the quadrature points missing the peak
        // by a little), so |q_i| <= L and |qd_i| <= c
        for (&q, &qd) in b.q.iter().zip(&b.qd) {
            assert!((1.0..1.05).contains(&q), "{q}");
            assert!((b.bar_speed..1.05 * b.bar_speed).contains(&qd), "{qd}");
        }
        // the (3,3) mode at ~1.4e4 rad/s is the fastest
        assert!((1.3e4..1.5e4).contains(&b.omega_top), "{}", b.omega_top);
        assert!((b.max_step() - 1e10 / b.omega_top).abs() < 1e-6);
    }

    #[test]
    fn values_beyond_a_bound_and_nan_are_violations() {
        let p = Plate::new(&Config::default());
        let b = Bounds::of(&p);
        let cfg = &p.cfg;
        assert!(check_inputs(cfg, 2.0 * std::f64::consts::PI, 0.25).is_ok());
        let v = check_inputs(cfg, 1e5, 0.0).unwrap_err();
        assert_eq!(v.what, "omega");
        assert!(v.to_string().contains("1e5 is beyond the model's bound 5.17"), "{v}");
        assert!(check_inputs(cfg, f64::NAN, 0.0).is_err());
        assert_eq!(check_inputs(cfg, 0.0, 1e9).unwrap_err().what, "omega_dot");
        assert!(check_inputs(cfg, -5000.0, -2.6e7).is_ok());
        let n = p.nd;
        let q = vec![0.0; n];
        let mut qd = vec![0.0; n];
        let name = |i: usize| format!("q[{}]", i + 1);
        let rate = |i: usize| format!("qd[{}]", i + 1);
        assert!(b.check_state(&q, &qd, name, rate).is_ok());
        qd[2] = 1e4;
        let v = b.check_state(&q, &qd, name, rate).unwrap_err();
        assert_eq!(v.what, "qd[3]");
        let mut q2 = q.clone();
        q2[0] = -1e154;
        assert_eq!(b.check_state(&q2, &qd, name, rate).unwrap_err().what, "q[1]");
        q2[0] = f64::INFINITY;
        assert!(b.check_state(&q2, &vec![0.0; n], name, rate).is_err());
    }
}

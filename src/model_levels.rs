//! "Model only what a scene needs": run one scene at several model levels
//! and transverse mode counts, measure each candidate's modelling error
//! against a reference model (level `full`, the most modes) and its cost,
//! and recommend the cheapest candidate within a target error.
//!
//! Errors are max-norm relative errors over the output grid of the scene,
//! for the probe deflection w_probe (m) and the hub torque τ (N·m):
//! `max_t |x(t) − x_ref(t)| / max_t |x_ref(t)|`. Cost is measured two
//! ways: the counted work of the integration per simulated second
//! (operations of the cost model from the right-hand-side and step
//! counters, [`crate::cost::run_work`]: deterministic, what candidates are
//! ranked by) and, for information, the wall time of the integration
//! (assembly excluded) per simulated second. All candidates share the configuration's
//! plate, material, hub, damping, probe and solver tolerances; the initial
//! state is carried over mode by mode (transverse mode (i, j) keeps its
//! value, modes a candidate lacks are dropped, in-plane start at rest).
//!
//! The `rigid` level has no deflection (its w_probe error is 1 by
//! definition) and is listed for the torque only.

use crate::config::{Boundary, Config, Level};
use crate::hub::Scene;
use crate::model::{OutputGroups, Plate};
use crate::simulation::Simulation;
use std::time::Instant;

/// One candidate model: a level and transverse mode counts [along x, along y].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    pub level: Level,
    pub transverse: [usize; 2],
}

/// Time histories of one run at the scene's output points.
#[derive(Clone, Debug)]
pub struct Run {
    pub t: Vec<f64>,
    pub w_probe: Vec<f64>,
    pub tau_hub: Vec<f64>,
    /// Integration wall time (s), assembly excluded.
    pub run_s: f64,
    pub assembly_s: f64,
    pub rhs: u64,
    /// Counted operations of the integration ([`crate::cost::run_work`]).
    pub work: f64,
    pub nd: usize,
}

/// A candidate's measured error and cost.
#[derive(Clone, Debug)]
pub struct Row {
    pub candidate: Candidate,
    pub nd: usize,
    pub err_w: f64,
    pub err_tau: f64,
    /// Integration wall time per simulated second (s/s).
    pub cost: f64,
    /// Counted operations per simulated second (deterministic; the ranking).
    pub work: f64,
    pub rhs: u64,
}

/// The result of a study.
#[derive(Clone, Debug)]
pub struct Study {
    pub reference: Candidate,
    pub reference_nd: usize,
    pub reference_cost: f64,
    /// Counted operations per simulated second of the reference.
    pub reference_work: f64,
    pub rows: Vec<Row>,
}

/// The configuration of a candidate, derived from `base`.
pub fn candidate_config(base: &Config, c: Candidate) -> Config {
    let mut cfg = base.clone();
    cfg.level = c.level;
    cfg.modes.transverse = c.transverse;
    cfg.modes.inplane = None;
    let [mx0, my0] = base.modes.transverse;
    let [mx, my] = c.transverse;
    let map = |v: &Vec<f64>| -> Vec<f64> {
        if v.is_empty() || c.level == Level::Rigid {
            return Vec::new();
        }
        let mut out = vec![0.0; mx * my];
        for j in 0..my.min(my0) {
            for i in 0..mx.min(mx0) {
                out[i + mx * j] = v.get(i + mx0 * j).copied().unwrap_or(0.0);
            }
        }
        out
    };
    let (q, qd) = (map(&base.initial.q), map(&base.initial.qd));
    let with = |mut v: Vec<f64>| {
        if !v.is_empty() && c.level == Level::Full {
            v.resize(cfg.n_states(), 0.0);
        }
        v
    };
    let q = with(q);
    let qd = with(qd);
    cfg.initial.q = q;
    cfg.initial.qd = qd;
    // the membrane's balanced start belongs to the level full; the other
    // levels condense the membrane (or have none)
    if c.level != Level::Full {
        cfg.initial.membrane = crate::config::Membrane::Given;
    }
    cfg
}

/// Why a run of [`run`] or [`study`] failed: its configuration (exit
/// status 3 of `plate recommend`) or the numerics (4).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    #[error(transparent)]
    Assembly(#[from] crate::model::AssemblyError),
    /// The integration of the candidate `label` (level and mode counts).
    #[error("{label}: {source}")]
    Integration { label: String, source: crate::integrators::IntegrationError },
}

/// Runs `cfg` through `scene` (up to `t_end`), sampling w_probe and τ at
/// the scene's output interval.
pub fn run(cfg: &Config, scene: &Scene, t_end: f64) -> Result<Run, RunError> {
    cfg.validate()?;
    let t0 = Instant::now();
    let plate = Plate::try_new(cfg)?;
    let assembly_s = t0.elapsed().as_secs_f64();
    let nd = plate.nd;
    let mut sim = Simulation::new(plate);
    let profile = scene.profile.clone();
    let hub = move |t: f64| profile.eval(t);
    let (w0, wd0) = hub(0.0);
    if !sim.settle_start(w0, wd0) {
        let why = crate::model::START_STATE_UNDEFINED.to_string();
        return Err(RunError::Integration {
            label: cfg.level.name().into(),
            source: crate::integrators::IntegrationError::BadArgument(why),
        });
    }
    let n = (t_end / scene.dt_out).round().max(1.0) as usize;
    let mut r = Run {
        t: Vec::with_capacity(n + 1),
        w_probe: Vec::with_capacity(n + 1),
        tau_hub: Vec::with_capacity(n + 1),
        run_s: 0.0,
        assembly_s,
        rhs: 0,
        work: 0.0,
        nd,
    };
    let mut run_s = 0.0;
    for k in 0..=n {
        let t = if k == n { t_end } else { k as f64 * scene.dt_out };
        if k > 0 {
            let s = Instant::now();
            sim.advance(&hub, t, u64::MAX / 4).map_err(|source| RunError::Integration {
                label: format!("{} {:?}", cfg.level.name(), cfg.modes.transverse),
                source,
            })?;
            run_s += s.elapsed().as_secs_f64();
        }
        let (w, wd) = hub(t);
        let o = sim.outputs(w, wd, OutputGroups::PROBE | OutputGroups::TORQUE);
        r.t.push(t);
        r.w_probe.push(o.w_probe);
        r.tau_hub.push(o.tau_hub);
    }
    r.run_s = run_s;
    r.rhs = sim.stats().rhs_evaluations;
    r.work = crate::cost::run_work(cfg, &sim.stats(), sim.evaluations, sim.split_intervals).total();
    Ok(r)
}

/// max |x − r| / max |r| (1 when r vanishes and x does not).
pub fn rel_err(x: &[f64], r: &[f64]) -> f64 {
    let scale = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let d = x.iter().zip(r).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    if scale > 0.0 {
        d / scale
    } else if d > 0.0 {
        1.0
    } else {
        0.0
    }
}

/// The default candidate set: every level at transverse modes [k, k]
/// (k = 1..=max_k; ssss) or [k, k'] with k' = max(1, k − 1) (cfff, whose
/// chordwise modes are stiffer), plus `rigid`.
pub fn default_candidates(base: &Config, max_k: usize) -> Vec<Candidate> {
    candidates(
        base,
        max_k,
        &[Level::Rigid, Level::Linear, Level::Stiffened, Level::Averaged, Level::Nonlinear, Level::Full],
    )
}

/// Transverse modes [k, k] (ssss) or [k, max(1, k − 1)] (cfff).
pub fn grid(base: &Config, k: usize) -> [usize; 2] {
    if base.boundary == Boundary::Cfff {
        [k, (k - 1).max(1)]
    } else {
        [k, k]
    }
}

/// The candidates of the given levels at k = 1..=max_k (rigid once;
/// averaged only under a prescribed hub speed, the only drive it has).
pub fn candidates(base: &Config, max_k: usize, levels: &[Level]) -> Vec<Candidate> {
    let mut v = Vec::new();
    for &level in levels {
        if level == Level::Averaged && base.hub.drive == crate::config::Drive::Torque {
            continue;
        }
        if level == Level::Rigid {
            v.push(Candidate { level, transverse: base.modes.transverse });
            continue;
        }
        for k in 1..=max_k {
            v.push(Candidate { level, transverse: grid(base, k) });
        }
    }
    v
}

/// Runs the reference and every candidate.
pub fn study(
    base: &Config,
    scene: &Scene,
    t_end: f64,
    reference: Candidate,
    candidates: &[Candidate],
    mut progress: impl FnMut(&str),
) -> Result<Study, RunError> {
    let rc = candidate_config(base, reference);
    let r = run(&rc, scene, t_end)?;
    progress(&format!(
        "reference {} {:?}: {} dofs, {:.2} s",
        reference.level.name(),
        reference.transverse,
        r.nd,
        r.run_s
    ));
    let mut rows = Vec::new();
    for &c in candidates {
        // the reference itself is not run twice
        let x = if c == reference { r.clone() } else { run(&candidate_config(base, c), scene, t_end)? };
        let row = Row {
            candidate: c,
            nd: x.nd,
            err_w: rel_err(&x.w_probe, &r.w_probe),
            err_tau: rel_err(&x.tau_hub, &r.tau_hub),
            cost: x.run_s / t_end,
            work: x.work / t_end,
            rhs: x.rhs,
        };
        progress(&format!(
            "{} {:?}: err w {:.2e}, tau {:.2e}, {:.3e} s/s, {:.3e} operations/s",
            c.level.name(),
            c.transverse,
            row.err_w,
            row.err_tau,
            row.cost,
            row.work
        ));
        rows.push(row);
    }
    Ok(Study { reference, reference_nd: r.nd, reference_cost: r.run_s / t_end, reference_work: r.work / t_end, rows })
}

/// The order of a ranking: less counted work first, then fewer dofs, then
/// the candidate order (deterministic: no clock is involved).
fn cheaper(a: &Row, b: &Row) -> std::cmp::Ordering {
    a.work.total_cmp(&b.work).then(a.nd.cmp(&b.nd))
}

/// The rows from the cheapest to the dearest by counted work.
pub fn ranking(study: &Study) -> Vec<&Row> {
    let mut v: Vec<&Row> = study.rows.iter().collect();
    v.sort_by(|a, b| cheaper(a, b));
    v
}

/// The cheapest row by counted work whose errors (w_probe and, if
/// `with_torque`, τ) are within `target`; `None` if no candidate meets it.
pub fn recommend(study: &Study, target: f64, with_torque: bool) -> Option<&Row> {
    study
        .rows
        .iter()
        .filter(|r| r.err_w <= target && (!with_torque || r.err_tau <= target))
        .min_by(|a, b| cheaper(a, b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hub::Profile;

    #[test]
    fn initial_state_is_carried_over_mode_by_mode() {
        let mut base = Config::default(); // 3×3 stiffened
        base.initial.q = (1..=9).map(|k| k as f64 * 1e-4).collect();
        let c = candidate_config(&base, Candidate { level: Level::Nonlinear, transverse: [2, 2] });
        // (i, j) = (0,0), (1,0), (0,1), (1,1) of the 3×3 grid: 1, 2, 4, 5
        assert_eq!(c.initial.q, vec![1e-4, 2e-4, 4e-4, 5e-4]);
        let f = candidate_config(&base, Candidate { level: Level::Full, transverse: [3, 3] });
        let nd = Plate::new(&f).nd;
        assert_eq!(f.initial.q.len(), nd);
        assert_eq!(&f.initial.q[..9], &base.initial.q[..]);
        assert!(f.initial.q[9..].iter().all(|&v| v == 0.0));
        assert!(candidate_config(&base, Candidate { level: Level::Rigid, transverse: [3, 3] }).initial.q.is_empty());
    }

    /// A full-level base started at the membrane's balance keeps it for the
    /// full candidates and drops it for the others, so every candidate
    /// configuration is valid.
    #[test]
    fn membrane_start_is_kept_only_at_the_full_level() {
        let mut base = Config { level: Level::Full, ..Config::default() };
        base.initial.membrane = crate::config::Membrane::Equilibrium;
        base.validate().unwrap();
        for level in [Level::Rigid, Level::Linear, Level::Stiffened, Level::Averaged, Level::Nonlinear, Level::Full] {
            let c = candidate_config(&base, Candidate { level, transverse: [2, 2] });
            c.validate().unwrap_or_else(|e| panic!("{level:?}: {e}"));
            let want = if level == Level::Full {
                crate::config::Membrane::Equilibrium
            } else {
                crate::config::Membrane::Given
            };
            assert_eq!(c.initial.membrane, want, "{level:?}");
        }
    }

    #[test]
    fn errors_shrink_towards_the_reference_and_the_cheapest_adequate_model_is_picked() {
        // the paper plate at a third of its first frequency, 5 periods, at
        // an amplitude where the von Kármán terms are negligible (at 0.1 h
        // they already shift the phase by ~0.15 rad over 5 periods)
        let mut base = Config::default();
        base.initial.q = vec![0.0; 9];
        base.initial.q[0] = 1e-3 * base.plate.h;
        let w1 = Plate::new(&base).frequencies(0.0).frequencies[0];
        let t_end = 5.0 * 2.0 * std::f64::consts::PI / w1;
        let scene = Scene { profile: Profile::Constant { omega: w1 / 3.0 }, t_end, dt_out: t_end / 500.0 };
        let reference = Candidate { level: Level::Nonlinear, transverse: [3, 3] };
        let cands = [
            Candidate { level: Level::Rigid, transverse: [3, 3] },
            Candidate { level: Level::Linear, transverse: [1, 1] },
            Candidate { level: Level::Stiffened, transverse: [1, 1] },
            Candidate { level: Level::Stiffened, transverse: [3, 3] },
            Candidate { level: Level::Nonlinear, transverse: [3, 3] },
        ];
        let s = study(&base, &scene, scene.t_end, reference, &cands, |_| {}).unwrap();
        let e: Vec<f64> = s.rows.iter().map(|r| r.err_w).collect();
        assert_eq!(e[0], 1.0, "rigid has no deflection");
        // at Ω = ω₁/3 the centrifugal stiffening shifts ω₁² by ~Ω²: linear
        // misses it, stiffened has it; with one mode the prestress cannot
        // couple modes (measured: linear 0.36, stiffened 1×1 0.26, 3×3 1.9e-5)
        assert!(e[1] > 0.05, "linear {e:?}");
        assert!(e[2] < e[1], "stiffened beats linear: {e:?}");
        assert_eq!(e[4], 0.0, "the reference against itself");
        assert!(e[3] < 1e-3 && e[3] < 0.01 * e[2], "more modes move towards the reference: {e:?}");
        let best = recommend(&s, 1e-12, false).unwrap();
        assert_eq!(best.candidate, reference);
        assert!(recommend(&s, 1e-30, false).is_some_and(|r| r.err_w == 0.0));
        // a loose target admits a cheaper model than the reference
        let loose = recommend(&s, 2.0 * e[2].max(e[3]), false).unwrap();
        assert_ne!(loose.candidate.level, Level::Nonlinear);
        // the ranking is by counted work: a second study ranks the same
        let again = study(&base, &scene, scene.t_end, reference, &cands, |_| {}).unwrap();
        let order = |s: &Study| {
            ranking(s).iter().map(|r| (r.candidate.level, r.candidate.transverse, r.work)).collect::<Vec<_>>()
        };
        assert_eq!(order(&s), order(&again));
        let w: Vec<f64> = s.rows.iter().map(|r| r.work).collect();
        assert_eq!(w[0], 0.0, "rigid integrates nothing");
        assert!(w[3] > w[2], "stiffened 3x3 costs more than 1x1: {w:?}");
        // (measured 3.3×: the condensed pair form costs O(n_p²) per rhs,
        // DOP853 takes more steps than the cached exponential)
        assert!(
            w[4] > 2.0 * w[3],
            "nonlinear (DOP853, condensed pair form) is dearer than stiffened (cached exponential): {w:?}"
        );
    }
}

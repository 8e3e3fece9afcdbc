//! A plate model, its state and an integrator: what `plate simulate` and the
//! FMU both drive. Knows nothing of FMI or files.

use crate::config::{Config, Drive, Level, Method};
use crate::integrators::{
    CachedExp, Dop853, Dopri5, ExpRk, IntegrationError, Integrator, LinearAuto, Magnus4, Radau5, SavedIntegrator,
    Stats, Tolerances,
};
use crate::model::{HubSolve, OutputGroups, Outputs, Plate, PlateSystem, Scratch, TorqueSystem};

/// The saved state of a [`Simulation`] (serde-derived, inside the plate
/// FMU's state).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SavedSimulation {
    pub integrator: SavedIntegrator,
    /// Time of the rigid level (no integrator state there).
    pub t_rigid: f64,
}

/// A callback receiving `(t, q, q̇)` at output points.
pub type StateObserver<'a> = dyn FnMut(f64, &[f64], &[f64]) + 'a;

/// Integrator chosen for a configuration (`solver.method`).
pub fn make_integrator(method: Method, level: Level, dim: usize, tol: Tolerances) -> Box<dyn Integrator + Send> {
    if method == Method::Auto && matches!(level, Level::Linear | Level::Stiffened | Level::Averaged) {
        return Box::new(LinearAuto::new(dim, tol));
    }
    match resolve_method(method, level, tol) {
        Method::Dopri5 => Box::new(Dopri5::new(dim, tol)),
        Method::Magnus => Box::new(Magnus4::new(dim, tol)),
        Method::Radau5 => Box::new(Radau5::new(dim, tol)),
        Method::Cexp => Box::new(CachedExp::new(dim, tol)),
        Method::Exprk => Box::new(ExpRk::new(dim, tol)),
        _ => Box::new(Dop853::new(dim, tol)),
    }
}

/// What `auto` means. It depends on the structure only (never on the
/// tunable tolerances), so that an FMU state saved after a tolerance change
/// restores into the same integrator: at the linear levels the switching
/// [`LinearAuto`] (cached exponential, DOP853 while the hub changes fast;
/// reported as [`Method::Auto`]), at the level averaged the same on its
/// stiffened part composed with the averaged terms' map (the split flow of
/// [`Simulation`]), DOP853 elsewhere.
pub fn resolve_method(method: Method, level: Level, _tol: Tolerances) -> Method {
    match method {
        Method::Auto if matches!(level, Level::Linear | Level::Stiffened | Level::Averaged) => Method::Auto,
        Method::Auto => Method::Dop853,
        m => m,
    }
}

/// The method a configuration integrates with: [`resolve_method`], except
/// that with the torque-driven hub (docs/model.md §5.10) `auto` is DOP853
/// (the exponential integrators need a prescribed hub speed; the
/// configuration refuses them there).
pub fn method_of(cfg: &Config) -> Method {
    match (cfg.hub.drive, cfg.solver.method) {
        (Drive::Torque, Method::Auto) => Method::Dop853,
        (_, m) => m,
    }
}

/// [`method_label`] of a configuration (the hub drive included).
pub fn method_label_of(cfg: &Config) -> &'static str {
    method_label(method_of(cfg), cfg.level)
}

/// Name of the integrator in use (`cexp+dop853` for `auto` at the linear
/// levels, `split(cexp+dop853)` at the level averaged).
pub fn method_label(method: Method, level: Level) -> &'static str {
    match resolve_method(method, level, Tolerances { rtol: 1e-8, atol: 1e-12 }) {
        Method::Auto if level == Level::Averaged => "split(cexp+dop853)",
        Method::Auto => "cexp+dop853",
        m => m.name(),
    }
}

/// The largest phase turn δ_k h (rad) of one interval of the split flow
/// at the level averaged: the map is exact for a mode alone, and its
/// interplay with the hub's loads and the coupling of the modes grows
/// with the turn.
pub const SPLIT_MAX_TURN: f64 = 0.1;

/// Observer of a torque-driven run: `(t, q, q̇, ω)` (s, m, m/s, rad/s).
pub type TorqueObserver<'a> = dyn FnMut(f64, &[f64], &[f64], f64) + 'a;

/// State and integrator of one run.
///
/// At the level averaged with `auto`, the integrator advances the
/// stiffened part ([`PlateSystem::linear_part`]) and every interval between
/// the requested times (call ends, observation points, and at most a turn
/// of [`SPLIT_MAX_TURN`] of the fastest-shifted mode) is the split flow of
/// `model::averaged`: the map at its start, the linear flow, the map at
/// its end.
pub struct Simulation {
    pub plate: Plate,
    scratch: Scratch,
    integ: Box<dyn Integrator + Send>,
    tol: Tolerances,
    /// Time of the rigid level under a prescribed speed (which has no
    /// integrator state).
    t_rigid: f64,
    /// J_rotor (kg·m²) with the torque-driven hub, whose state is
    /// y = [q; q̇; ω]; `None` with the prescribed speed (y = [q; q̇]).
    j_rotor: Option<f64>,
    /// Length of y.
    dim: usize,
    /// q̈ of the hub solve outside the integrator (nd values).
    qdd: Vec<f64>,
    /// Right-hand-side evaluations since construction.
    pub evaluations: u64,
    /// The split flow of the level averaged is in use.
    split: bool,
    /// Intervals of the split flow since construction (two maps each).
    pub split_intervals: u64,
    /// y at a call's start and the split maps' work copy (dim each).
    y_start: Vec<f64>,
    y_work: Vec<f64>,
}

impl Simulation {
    pub fn new(plate: Plate) -> Simulation {
        let tol = Tolerances { rtol: plate.cfg.rtol(), atol: plate.cfg.atol() };
        let nd = plate.nd;
        let j_rotor = (plate.cfg.hub.drive == Drive::Torque).then_some(plate.cfg.hub.j_rotor);
        let dim = 2 * nd + usize::from(j_rotor.is_some());
        let level = plate.cfg.level;
        let method = method_of(&plate.cfg);
        let split = level == Level::Averaged && nd > 0 && resolve_method(method, level, tol) == Method::Auto;
        let mut integ = make_integrator(method, level, dim, tol);
        let mut y0 = vec![0.0; dim];
        let init = &plate.cfg.initial;
        if !init.q.is_empty() {
            y0[..nd].copy_from_slice(&init.q);
        }
        if !init.qd.is_empty() {
            y0[nd..2 * nd].copy_from_slice(&init.qd);
        }
        if j_rotor.is_some() {
            y0[2 * nd] = init.omega;
        }
        integ.reset(0.0, &y0);
        let qdd = vec![0.0; nd];
        Simulation {
            scratch: plate.scratch(),
            plate,
            integ,
            tol,
            t_rigid: 0.0,
            j_rotor,
            dim,
            qdd,
            evaluations: 0,
            split,
            split_intervals: 0,
            y_start: vec![0.0; dim],
            y_work: vec![0.0; dim],
        }
    }

    /// Take the current state as the physical start for the hub rates
    /// (ω, ω̇) at its time ([`Plate::start_state`]: `initial.membrane`, the
    /// level averaged's waveform) and restart there. False (state
    /// unchanged) if the membrane's balance is singular.
    pub fn settle_start(&mut self, omega: f64, omega_dot: f64) -> bool {
        let (mut q, mut qd) = (self.q().to_vec(), self.qd().to_vec());
        if !self.plate.start_state(&mut q, &mut qd, omega, omega_dot) {
            return false;
        }
        let t = self.t();
        self.reset(t, &q, &qd);
        true
    }

    /// Restart at t0 from (q, q̇) (with the torque-driven hub at the current ω).
    pub fn reset(&mut self, t0: f64, q: &[f64], qd: &[f64]) {
        let omega = self.omega().unwrap_or(0.0);
        self.reset_hub(t0, q, qd, omega);
    }

    /// Restart at t0 from (q, q̇) and, with the torque-driven hub, ω (rad/s;
    /// ignored under a prescribed speed).
    pub fn reset_hub(&mut self, t0: f64, q: &[f64], qd: &[f64], omega: f64) {
        let nd = self.plate.nd;
        let mut y0 = vec![0.0; self.dim];
        y0[..nd].copy_from_slice(q);
        y0[nd..2 * nd].copy_from_slice(qd);
        if self.j_rotor.is_some() {
            y0[2 * nd] = omega;
        }
        self.integ.reset(t0, &y0);
        self.t_rigid = t0;
    }

    /// J_rotor (kg·m²) with the torque-driven hub, `None` under a prescribed speed.
    pub fn j_rotor(&self) -> Option<f64> {
        self.j_rotor
    }

    /// The hub speed ω (rad/s), a state with the torque-driven hub.
    pub fn omega(&self) -> Option<f64> {
        self.j_rotor.map(|_| self.integ.y()[2 * self.plate.nd])
    }

    /// With the torque-driven hub under `tau_drive` (N·m): the hub solve
    /// at the current state (`None` under a prescribed speed). No allocation.
    pub fn hub_solve(&mut self, tau_drive: f64) -> Option<HubSolve> {
        let j = self.j_rotor?;
        let y = self.integ.y();
        let nd = self.plate.nd;
        let (q, qd, w) = (&y[..nd], &y[nd..2 * nd], y[2 * nd]);
        Some(self.plate.hub_acceleration(q, qd, w, tau_drive, j, &mut self.scratch, &mut self.qdd))
    }

    /// As [`Simulation::hub_solve`] at an arbitrary state (q, q̇, ω).
    pub fn hub_solve_of(&mut self, q: &[f64], qd: &[f64], omega: f64, tau_drive: f64) -> Option<HubSolve> {
        let j = self.j_rotor?;
        Some(self.plate.hub_acceleration(q, qd, omega, tau_drive, j, &mut self.scratch, &mut self.qdd))
    }

    /// With the torque-driven hub under `tau_drive` (N·m): the outputs (the
    /// groups `g`) of the current state at its ω and the solved ω̇, with the
    /// solve (`None` under a prescribed speed). No allocation.
    pub fn outputs_torque(&mut self, tau_drive: f64, g: OutputGroups) -> Option<(Outputs, HubSolve)> {
        let r = self.hub_solve(tau_drive)?;
        let w = self.omega()?;
        Some((self.outputs(w, r.omega_dot, g), r))
    }

    pub fn set_tolerances(&mut self, tol: Tolerances) {
        self.tol = tol;
        self.integ.set_tolerances(tol);
    }

    pub fn tolerances(&self) -> Tolerances {
        self.tol
    }

    pub fn t(&self) -> f64 {
        if self.dim == 0 {
            self.t_rigid
        } else {
            self.integ.t()
        }
    }

    pub fn q(&self) -> &[f64] {
        &self.integ.y()[..self.plate.nd]
    }

    pub fn qd(&self) -> &[f64] {
        &self.integ.y()[self.plate.nd..2 * self.plate.nd]
    }

    pub fn stats(&self) -> Stats {
        self.integ.stats()
    }

    /// The step the integrator would try next (s), if it has one.
    pub fn proposed_step(&self) -> Option<f64> {
        if self.dim == 0 {
            None
        } else {
            self.integ.proposed_step()
        }
    }

    /// Advance to t_end under the hub motion `hub(t) = (ω, ω̇)`.
    pub fn advance(
        &mut self,
        hub: &dyn Fn(f64) -> (f64, f64),
        t_end: f64,
        max_steps: u64,
    ) -> Result<(), IntegrationError> {
        self.speed_driven()?;
        if self.plate.nd == 0 {
            self.t_rigid = t_end;
            return Ok(());
        }
        if self.split {
            return self.advance_split(hub, t_end, max_steps, None);
        }
        let mut sys =
            PlateSystem { plate: &self.plate, hub, scratch: &mut self.scratch, evaluations: 0, linear_part: false };
        let r = self.integ.advance(&mut sys, t_end, max_steps);
        self.evaluations += sys.evaluations;
        r
    }

    /// The split flow of the level averaged to t_end (see [`Simulation`]),
    /// observing on the grid `t_first + k dt` when asked. At most
    /// `max_steps` intervals (each at least one step of the integrator),
    /// and an interval must move t. On error the state is the call's start
    /// (the step-size history is not).
    fn advance_split(
        &mut self,
        hub: &dyn Fn(f64) -> (f64, f64),
        t_end: f64,
        max_steps: u64,
        mut obs: Option<(f64, f64, &mut StateObserver)>,
    ) -> Result<(), IntegrationError> {
        let nd = self.plate.nd;
        let t0 = self.integ.t();
        if !(t_end >= t0) {
            return Err(IntegrationError::BadArgument(format!("t_end = {t_end} lies before the current time {t0}")));
        }
        if let Some((t_first, dt, _)) = &obs {
            if !(dt.is_finite() && *dt > 0.0 && t_first.is_finite()) {
                return Err(IntegrationError::BadArgument(format!("observation grid {t_first} + k·{dt} is not valid")));
            }
        }
        self.y_start.copy_from_slice(self.integ.y());
        // first grid index past t0 (points within a few ulp of t0 count as observed)
        let tiny = 4.0 * f64::EPSILON * t0.abs().max(1e-300);
        let mut k = obs.as_ref().map_or(0.0, |(t_first, dt, _)| {
            let mut k = (((t0 - t_first) / dt).floor()).max(-1.0) + 1.0;
            while k > 0.0 && t_first + (k - 1.0) * dt > t0 + tiny {
                k -= 1.0;
            }
            while t_first + k * dt <= t0 + tiny {
                k += 1.0;
            }
            k
        });
        let avg = self.plate.averaged().expect("the split flow is used at the level averaged only");
        let start = self.integ.stats();
        let mut t = t0;
        let mut fail = None;
        let mut intervals = 0u64;
        while t < t_end {
            if intervals >= max_steps {
                fail = Some(IntegrationError::TooManySteps { t_reached: t, max_steps });
                break;
            }
            intervals += 1;
            self.y_work.copy_from_slice(self.integ.y());
            let (w, wd) = hub(t);
            let (q, qd) = self.y_work.split_at_mut(nd);
            let d_max = avg.begin(q, qd, w, wd, &mut self.scratch.avg);
            let mut tb = t_end;
            let mut observe_at = None;
            if let Some((t_first, dt, _)) = &obs {
                let to = t_first + k * dt;
                if to <= t_end + 1e-12 * t_end.abs() {
                    tb = to.min(t_end);
                    observe_at = Some(to);
                }
            }
            if d_max > 0.0 && t + SPLIT_MAX_TURN / d_max < tb - 1e-12 * tb.abs() {
                tb = t + SPLIT_MAX_TURN / d_max;
                observe_at = None;
            }
            if !(tb > t) {
                // a shift so large that the turn's interval is below the
                // resolution of t
                fail = Some(IntegrationError::StepSizeTooSmall { t, h: SPLIT_MAX_TURN / d_max });
                break;
            }
            self.integ.set_y(&self.y_work);
            let used = {
                let s = self.integ.stats();
                (s.steps_accepted + s.steps_rejected).saturating_sub(start.steps_accepted + start.steps_rejected)
            };
            let mut sys =
                PlateSystem { plate: &self.plate, hub, scratch: &mut self.scratch, evaluations: 0, linear_part: true };
            let r = self.integ.advance(&mut sys, tb, max_steps.saturating_sub(used).max(1));
            self.evaluations += sys.evaluations;
            if let Err(e) = r {
                fail = Some(e);
                break;
            }
            self.y_work.copy_from_slice(self.integ.y());
            let (w, wd) = hub(tb);
            let (q, qd) = self.y_work.split_at_mut(nd);
            avg.end(q, qd, tb - t, w, wd, &mut self.scratch.avg);
            if !self.y_work.iter().all(|v| v.is_finite()) {
                fail = Some(IntegrationError::NonFinite { t: tb });
                break;
            }
            self.integ.set_y(&self.y_work);
            self.split_intervals += 1;
            t = tb;
            if let (Some(to), Some((_, _, observe))) = (observe_at, obs.as_mut()) {
                observe(to, &self.y_work[..nd], &self.y_work[nd..2 * nd]);
                k += 1.0;
            }
        }
        match fail {
            None => Ok(()),
            Some(e) => {
                self.integ.reset(t0, &self.y_start);
                Err(e)
            }
        }
    }

    /// Advance to t_end, calling `observe(t, q, q̇)` on the grid t_first + k dt.
    pub fn advance_observed(
        &mut self,
        hub: &dyn Fn(f64) -> (f64, f64),
        t_end: f64,
        max_steps: u64,
        t_first: f64,
        dt: f64,
        observe: &mut StateObserver,
    ) -> Result<(), IntegrationError> {
        self.speed_driven()?;
        let nd = self.plate.nd;
        if nd == 0 {
            let mut k = ((self.t_rigid - t_first) / dt).floor().max(-1.0) as i64 + 1;
            loop {
                let t = t_first + k as f64 * dt;
                if t > t_end * (1.0 + 1e-12) {
                    break;
                }
                if t > self.t_rigid {
                    observe(t, &[], &[]);
                }
                k += 1;
            }
            self.t_rigid = t_end;
            return Ok(());
        }
        if self.split {
            return self.advance_split(hub, t_end, max_steps, Some((t_first, dt, observe)));
        }
        let mut sys =
            PlateSystem { plate: &self.plate, hub, scratch: &mut self.scratch, evaluations: 0, linear_part: false };
        let r = self
            .integ
            .advance_observed(&mut sys, t_end, max_steps, t_first, dt, &mut |t, y| observe(t, &y[..nd], &y[nd..]));
        self.evaluations += sys.evaluations;
        r
    }

    fn speed_driven(&self) -> Result<(), IntegrationError> {
        match self.j_rotor {
            None => Ok(()),
            Some(_) => Err(IntegrationError::BadArgument(
                "the hub is torque-driven (hub.drive = \"torque\"): advance it with a drive torque".into(),
            )),
        }
    }

    /// With the torque-driven hub: advance to t_end under the drive torque
    /// `tau_drive(t)` (N·m).
    pub fn advance_torque(
        &mut self,
        tau_drive: &dyn Fn(f64) -> f64,
        t_end: f64,
        max_steps: u64,
    ) -> Result<(), IntegrationError> {
        let Some(j_rotor) = self.j_rotor else {
            return Err(IntegrationError::BadArgument(
                "the hub speed is prescribed (hub.drive = \"speed\"): advance it with a hub motion".into(),
            ));
        };
        let mut sys =
            TorqueSystem { plate: &self.plate, j_rotor, tau_drive, scratch: &mut self.scratch, evaluations: 0 };
        let r = self.integ.advance(&mut sys, t_end, max_steps);
        self.evaluations += sys.evaluations;
        r
    }

    /// As [`Simulation::advance_torque`], calling `observe(t, q, q̇, ω)` on
    /// the grid t_first + k dt.
    #[allow(clippy::too_many_arguments)]
    pub fn advance_torque_observed(
        &mut self,
        tau_drive: &dyn Fn(f64) -> f64,
        t_end: f64,
        max_steps: u64,
        t_first: f64,
        dt: f64,
        observe: &mut TorqueObserver<'_>,
    ) -> Result<(), IntegrationError> {
        let Some(j_rotor) = self.j_rotor else {
            return Err(IntegrationError::BadArgument(
                "the hub speed is prescribed (hub.drive = \"speed\"): advance it with a hub motion".into(),
            ));
        };
        let nd = self.plate.nd;
        let mut sys =
            TorqueSystem { plate: &self.plate, j_rotor, tau_drive, scratch: &mut self.scratch, evaluations: 0 };
        let r = self.integ.advance_observed(&mut sys, t_end, max_steps, t_first, dt, &mut |t, y| {
            observe(t, &y[..nd], &y[nd..2 * nd], y[2 * nd])
        });
        self.evaluations += sys.evaluations;
        r
    }

    /// Outputs (the groups `g`, the others NaN) of the current state at hub
    /// rates (ω, ω̇).
    pub fn outputs(&mut self, omega: f64, omega_dot: f64, g: OutputGroups) -> Outputs {
        let nd = self.plate.nd;
        let y = self.integ.y();
        self.plate.outputs_in(&y[..nd], &y[nd..2 * nd], omega, omega_dot, g, &mut self.scratch)
    }

    /// Outputs (the groups `g`) of an arbitrary state (for observers).
    pub fn outputs_of(&mut self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, g: OutputGroups) -> Outputs {
        self.plate.outputs_in(q, qd, omega, omega_dot, g, &mut self.scratch)
    }

    /// The integrator's internal state and the time of the rigid level (for
    /// FMU state save/restore).
    pub fn save(&self) -> SavedSimulation {
        SavedSimulation { integrator: self.integ.save(), t_rigid: self.t_rigid }
    }

    /// Restore a state of [`Simulation::save`] of a simulation of the same
    /// structure (the integrator checks method and dimension); a refused
    /// state leaves the simulation as it was.
    pub fn restore(&mut self, saved: &SavedSimulation) -> Result<(), String> {
        if !saved.t_rigid.is_finite() {
            return Err(format!("saved simulation has non-finite time {}", saved.t_rigid));
        }
        self.integ.restore(&saved.integrator)?;
        self.t_rigid = saved.t_rigid;
        Ok(())
    }
}

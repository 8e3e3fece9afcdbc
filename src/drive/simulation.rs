//! The drive, its state and an integrator, advanced to a time like the
//! plate's [`Simulation`](crate::simulation::Simulation): the step size is
//! kept between calls, inputs are held over a call (or given as a function
//! of time), and the full state saves to and restores from a
//! [`SavedDrive`] (serde-derived).

use super::system::{outputs, DriveMethod, DriveOutputs, DriveParams, DriveSystem, Initial, InputSource, Inputs, DIM};
use super::ParameterError;
use crate::integrators::{
    check_count, Dop853, IntegrationError, Integrator, Radau5, SavedIntegrator, Stats, Tolerances,
};
use serde::{Deserialize, Serialize};

/// The saved state of a [`DriveSimulation`]: held inputs
/// `[omega_ref, u_ff, tau_load, J_load, tau_load_state]`, the evaluation
/// counter and the integrator's own saved state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedDrive {
    pub inputs: [f64; 5],
    pub evaluations: u64,
    pub integrator: SavedIntegrator,
}

/// A drive, its held inputs and its integrator.
pub struct DriveSimulation {
    params: DriveParams,
    integ: Box<dyn Integrator + Send>,
    inputs: Inputs,
    /// Right-hand-side evaluations since construction (or as restored).
    pub evaluations: u64,
}

impl DriveSimulation {
    /// A drive at `params.initial` at t = 0 with zero inputs; refuses
    /// invalid parameters.
    pub fn new(params: DriveParams) -> Result<DriveSimulation, ParameterError> {
        params.validate()?;
        let tol = Tolerances { rtol: params.rtol, atol: params.atol };
        let mut integ: Box<dyn Integrator + Send> = match params.method {
            DriveMethod::Dop853 => Box::new(Dop853::new(DIM, tol)),
            DriveMethod::Radau5 => Box::new(Radau5::new(DIM, tol)),
        };
        integ.reset(0.0, &params.initial_state());
        Ok(DriveSimulation { params, integ, inputs: Inputs::default(), evaluations: 0 })
    }

    pub fn params(&self) -> &DriveParams {
        &self.params
    }

    /// Restart at `t0` from `initial`, energies at 0.
    pub fn reset(&mut self, t0: f64, initial: Initial) -> Result<(), ParameterError> {
        super::finite("t0", t0, "finite (s)")?;
        let p = DriveParams { initial, ..self.params };
        p.validate()?;
        self.params.initial = initial;
        self.integ.reset(t0, &p.initial_state());
        Ok(())
    }

    /// Hold `inputs` from now on; refused (and nothing changed) if invalid.
    pub fn set_inputs(&mut self, inputs: Inputs) -> Result<(), ParameterError> {
        inputs.validate()?;
        self.inputs = inputs;
        Ok(())
    }

    pub fn inputs(&self) -> Inputs {
        self.inputs
    }

    /// New integrator tolerances; refused if out of range.
    pub fn set_tolerances(&mut self, rtol: f64, atol: f64) -> Result<(), ParameterError> {
        let p = DriveParams { rtol, atol, ..self.params };
        p.validate()?;
        self.params = p;
        self.integ.set_tolerances(Tolerances { rtol, atol });
        Ok(())
    }

    pub fn t(&self) -> f64 {
        self.integ.t()
    }

    /// The state `[i, ω, x_i, θ, ∫ui, ∫Ri², ∫τ_f ω, ∫τ_shaft ω]`
    /// (layout in [`super::system`]).
    pub fn state(&self) -> &[f64] {
        self.integ.y()
    }

    /// The step the integrator would try next (s), if it has taken one.
    pub fn proposed_step(&self) -> Option<f64> {
        self.integ.proposed_step()
    }

    pub fn stats(&self) -> Stats {
        self.integ.stats()
    }

    /// Advance to `t_end` with the held inputs and at most `max_steps`
    /// integrator steps. On error the state is what it was before the call.
    pub fn advance(&mut self, t_end: f64, max_steps: u64) -> Result<(), IntegrationError> {
        let mut sys = DriveSystem { params: &self.params, inputs: InputSource::Held(self.inputs), evaluations: 0 };
        let r = self.integ.advance(&mut sys, t_end, max_steps);
        self.evaluations += sys.evaluations;
        r
    }

    /// Advance to `t_end` with the inputs `inputs(t)`; afterwards the held
    /// inputs are `inputs(t_end)`. Invalid inputs at t_end are refused before
    /// any work, invalid inputs on the way end the call with
    /// [`IntegrationError::NonFinite`].
    pub fn advance_driven(
        &mut self,
        inputs: &dyn Fn(f64) -> Inputs,
        t_end: f64,
        max_steps: u64,
    ) -> Result<(), IntegrationError> {
        let at_end = inputs(t_end);
        if let Err(e) = at_end.validate() {
            return Err(IntegrationError::BadArgument(format!("input at t_end = {t_end} s: {e}")));
        }
        let mut sys = DriveSystem { params: &self.params, inputs: InputSource::Driven(inputs), evaluations: 0 };
        let r = self.integ.advance(&mut sys, t_end, max_steps);
        self.evaluations += sys.evaluations;
        if r.is_ok() {
            self.inputs = at_end;
        }
        r
    }

    /// Outputs at the current state and the held inputs.
    pub fn outputs(&self) -> DriveOutputs {
        outputs(&self.params, self.integ.t(), self.integ.y(), &self.inputs)
    }

    /// The full state: held inputs, counters and the integrator's state
    /// (time, y, step size, history), enough to continue bit for bit after
    /// [`DriveSimulation::restore`] into a drive of the same parameters.
    pub fn save(&self) -> SavedDrive {
        let i = &self.inputs;
        SavedDrive {
            inputs: [i.omega_ref, i.u_ff, i.tau_load, i.j_load, i.tau_load_state],
            evaluations: self.evaluations,
            integrator: self.integ.save(),
        }
    }

    /// Restore a state from [`DriveSimulation::save`]. Refuses invalid
    /// inputs, a counter over the limit and anything the integrator refuses
    /// (another method or dimension, non-finite time or state, bad step
    /// data), and then leaves the drive as it was.
    pub fn restore(&mut self, saved: &SavedDrive) -> Result<(), String> {
        let [omega_ref, u_ff, tau_load, j_load, tau_load_state] = saved.inputs;
        let inputs = Inputs { omega_ref, u_ff, tau_load, j_load, tau_load_state };
        inputs.validate().map_err(|e| format!("saved drive state: input {e}"))?;
        let n = check_count("drive evaluation counter", saved.evaluations)
            .map_err(|e| format!("saved drive state: {e}"))?;
        self.integ.restore(&saved.integrator).map_err(|e| format!("saved drive state: {e}"))?;
        self.inputs = inputs;
        self.evaluations = n;
        Ok(())
    }
}

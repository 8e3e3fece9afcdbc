//! The hub drive: a DC motor referred to the hub shaft with a PI speed
//! controller (docs/model.md §8). Plain physics: no FMI, no files.
//!
//! Units SI throughout; rad is dimensionless. Every quantity is referred to
//! the hub shaft (a gearbox of ratio N multiplies a motor-side k_t, k_e by N
//! and J, b by N²; R and L are unchanged).
//!
//! ```text
//! armature   L di/dt = u − R i − k_e ω                                  (V)
//! rotor      naive:      J_m ω̇ = τ_m − τ_f(ω) − τ_load                  (N·m)
//!            loop-free: (J_m + J_load) ω̇ = τ_m − τ_f(ω) − τ_load_state (N·m)
//!            τ_m = k_t i,   τ_f = b ω + τ_c tanh(ω/ω_s),   θ̇ = ω
//! controller e = ω_ref − ω,  u_unsat = k_p e + k_i x_i + u_ff,  u = clamp(u_unsat, ±V_max)
//!            ẋ_i = e + (u − u_unsat)/(k_i T_t)    (back-calculation anti-windup)
//! ```
//!
//! One concept per file:
//! - [`motor`]: motor parameters, friction, the two load couplings, the
//!   power terms of the energy balance.
//! - [`controller`]: the PI speed controller with voltage limit and
//!   back-calculation anti-windup.
//! - [`setpoint`]: built-in setpoint profiles (none, constant, ramp, the
//!   paper's spin-up of [`crate::hub`]) added to the `omega_ref` input.
//! - [`system`]: the closed loop as an [`OdeSystem`](crate::integrators::OdeSystem):
//!   state layout, all parameters together, inputs, outputs.
//! - [`simulation`]: the drive, its state and an integrator, advanced to a
//!   time like the plate's [`Simulation`](crate::simulation::Simulation);
//!   save and restore of the full state.

pub mod controller;
pub mod motor;
pub mod setpoint;
pub mod simulation;
pub mod system;

pub use controller::PiParams;
pub use motor::{Coupling, MotorParams};
pub use setpoint::Setpoint;
pub use simulation::{DriveSimulation, SavedDrive};
pub use system::{DriveMethod, DriveOutputs, DriveParams, Initial, Inputs};

use std::fmt;

/// A drive parameter or input outside its allowed range: its name (as in
/// docs/model.md §8), the value and the range.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterError {
    pub name: &'static str,
    pub value: f64,
    /// The allowed range with its unit, e.g. `"finite and > 0 Ω"`.
    pub allowed: &'static str,
}

impl fmt::Display for ParameterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "drive parameter `{}` = {}: must be {}", self.name, self.value, self.allowed)
    }
}

impl std::error::Error for ParameterError {}

/// `Ok` if `value` is finite and `> 0`, else the error naming it.
pub(crate) fn positive(name: &'static str, value: f64, allowed: &'static str) -> Result<(), ParameterError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParameterError { name, value, allowed })
    }
}

/// `Ok` if `value` is finite and `>= 0`, else the error naming it.
pub(crate) fn non_negative(name: &'static str, value: f64, allowed: &'static str) -> Result<(), ParameterError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ParameterError { name, value, allowed })
    }
}

/// `Ok` if `value` is finite, else the error naming it.
pub(crate) fn finite(name: &'static str, value: f64, allowed: &'static str) -> Result<(), ParameterError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ParameterError { name, value, allowed })
    }
}

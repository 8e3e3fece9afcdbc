//! Rotating thin plate: rigid–flexible coupled dynamics of an elastic plate
//! spun by a hub (the physics of `docs/model.md`), and its FMI 2.0
//! Co-Simulation unit.
//!
//! Architecture, one concept per module:
//! - [`config`]: the configuration document (serde), defaults and validation.
//! - [`quadrature`], [`basis`]: Gauss–Legendre rules and assumed-mode bases.
//! - [`cost`]: what a configuration costs before assembly (operations,
//!   memory, right-hand side, step-size bound), its budget and progress.
//! - [`model`]: the plate model: assembly once per configuration, the
//!   right-hand side of every model level, the outputs. No FFI.
//! - [`hub`]: prescribed hub motion ω(t), ω̇(t).
//! - `sparsity`: the round-off zeros of assembled matrices and the
//!   block-diagonal structure they leave (the model's products, the
//!   exponential integrator's modes).
//! - [`drive`]: the hub drive, a DC motor with a PI speed controller
//!   (armature, rotor with a naive or loop-free load coupling, friction,
//!   energy accounting, setpoint profiles), its state and integrator. No FMI.
//! - [`integrators`]: time integrators behind one interface.
//! - [`simulation`]: a model, its state and an integrator.
//! - [`model_levels`]: which level and mode count a scene needs (error
//!   against a reference model, cost), behind `plate recommend`.
//! - [`fmu`]: the plate as an FMU model of the generic FMI 2.0 layer
//!   (crate `fmi2-layer`): its variable table (one source of truth for the
//!   FMU, its XML and the CSV of `plate`), the adapter and the packing. The
//!   only module that knows FMI; the shared library is the crate `fmu/plate`.

pub mod basis;
pub mod config;
pub mod cost;
pub mod drive;
pub mod fmu;
pub mod hub;
pub mod integrators;
pub mod model;
pub mod model_levels;
pub mod quadrature;
pub mod simulation;
pub(crate) mod sparsity;

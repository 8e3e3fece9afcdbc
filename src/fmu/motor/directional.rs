//! fmi2GetDirectionalDerivative of the drive (docs/interface.md §5.4): the
//! partial derivatives of the outputs, locals and state derivatives with
//! respect to the inputs (`omega_ref`, `u_ff`, `tau_load`, `J_load`,
//! `tau_load_state`) and, on Model Exchange instances, the 8 states, at the
//! current time, state and inputs, along the direction the master gives.
//!
//! All analytic (the chain rule through the equations of docs/model.md §8,
//! [`crate::drive::system`]), exact up to round-off:
//!
//! ```text
//! e       = ω_ref_in + ω_ref_profile(t) − ω        de = dω_ref − dω
//! u_unsat = k_p e + k_i x_i + u_ff                 du_unsat = k_p de + k_i dx_i + du_ff
//! u       = clamp(u_unsat, ±V_max)                 du = s du_unsat, s = 1 if |u_unsat| < V_max, else 0
//! di/dt   = (u − R i − k_e ω)/L                    (du − R di − k_e dω)/L
//! ẋ_i     = e + (u − u_unsat)/(k_i T_t)            de + (du − du_unsat)/(k_i T_t)  (anti-windup, k_i > 0; else de)
//! τ_f     = b ω + τ_c tanh(ω/ω_s)                  τ_f'(ω) dω
//! naive:     ω̇ = (k_t i − τ_f − τ_load)/J_m,       τ_shaft = τ_load
//! loop-free: ω̇ = (k_t i − τ_f − τ_ls)/(J_m + J_l), τ_shaft = J_l ω̇ + τ_ls
//!            dω̇ = (k_t di − τ_f' dω − dτ_ls − ω̇ dJ_l)/(J_m + J_l)
//! P_el = u i, P_cu = R i², P_f = τ_f ω, P_load = τ_shaft ω  (product rule)
//! ```
//!
//! At the voltage limit itself (|u_unsat| = V_max exactly) u is not
//! differentiable; the saturated side's derivative (0) is returned, as
//! `clamp` returns the limit there. The states themselves (outputs such as
//! `omega`, `current`, the energies, and the local `x_i`) have the identity
//! as their derivative (`omega` is also the derivative of `theta`).

use super::variables::{vr, Read, COMPUTED};
use super::DriveFmu;
use crate::drive::system::{self as sys, DIM};
use crate::drive::{Coupling, DriveParams, Inputs};
use fmi2_layer::model::ModelError;

/// The knowns, in the order of a tangent vector: the 8 states of
/// [`crate::drive::system`], then the 5 inputs.
const N_KNOWN: usize = DIM + 5;

/// Index of a known (state or input) in a tangent vector, by value reference.
fn known_index(r: u32) -> Option<usize> {
    let input = match r {
        vr::OMEGA_REF => Some(0),
        vr::U_FF => Some(1),
        vr::TAU_LOAD => Some(2),
        vr::J_LOAD => Some(3),
        vr::TAU_LOAD_STATE => Some(4),
        _ => None,
    };
    if let Some(k) = input {
        return Some(DIM + k);
    }
    // a state: a computed variable read as state component k
    COMPUTED.iter().find(|c| c.vr == r).and_then(|c| match c.read {
        Read::State(k) => Some(k),
        _ => None,
    })
}

/// The tangents (along one direction) of what the drive's equations
/// compute at one (t, state, inputs), in the units of each quantity per
/// unit of the direction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Tangent {
    /// di/dt (A/s).
    di: f64,
    /// ω̇ (rad/s²).
    omega_dot: f64,
    /// ẋ_i (rad/s).
    xi_rate: f64,
    /// u (V).
    u: f64,
    /// τ_m = k_t i, τ_f, τ_shaft (N·m).
    tau_m: f64,
    tau_f: f64,
    tau_shaft: f64,
    /// P_el, P_cu, P_f, P_load (W).
    p_el: f64,
    p_cu: f64,
    p_f: f64,
    p_load: f64,
    /// ω_ref_total (rad/s).
    omega_ref: f64,
}

/// The tangent of the drive's equations at time `t`, state `y` and inputs
/// `inp` along the direction `d` (states then inputs, [`N_KNOWN`] values).
fn tangent(p: &DriveParams, t: f64, y: &[f64], inp: &Inputs, d: &[f64; N_KNOWN]) -> Tangent {
    let (m, c) = (&p.motor, &p.controller);
    let o = sys::outputs(p, t, y, inp);
    let (i, omega) = (y[sys::I], y[sys::OMEGA]);
    let (di, dw, dxi) = (d[sys::I], d[sys::OMEGA], d[sys::X_I]);
    let [dref, duff, dtl, djl, dtls] = [d[DIM], d[DIM + 1], d[DIM + 2], d[DIM + 3], d[DIM + 4]];
    let de = dref - dw;
    let du_unsat = c.k_p * de + c.k_i * dxi + duff;
    let du = if o.voltage_unsat.abs() < c.v_max { du_unsat } else { 0.0 };
    let dxi_rate = if c.anti_windup && c.k_i > 0.0 { de + (du - du_unsat) / (c.k_i * c.t_t) } else { de };
    let dtau_f = m.friction_slope(omega) * dw;
    let dtau_m = m.k_t * di;
    let (domega_dot, dtau_shaft) = match p.coupling {
        Coupling::Naive => ((dtau_m - dtau_f - dtl) / m.j_m, dtl),
        Coupling::LoopFree => {
            let dwd = (dtau_m - dtau_f - dtls - o.omega_dot * djl) / (m.j_m + inp.j_load);
            (dwd, djl * o.omega_dot + inp.j_load * dwd + dtls)
        }
    };
    Tangent {
        di: (du - m.r * di - m.k_e * dw) / m.l,
        omega_dot: domega_dot,
        xi_rate: dxi_rate,
        u: du,
        tau_m: dtau_m,
        tau_f: dtau_f,
        tau_shaft: dtau_shaft,
        p_el: du * i + o.voltage * di,
        p_cu: 2.0 * m.r * i * di,
        p_f: dtau_f * omega + o.tau_friction * dw,
        p_load: dtau_shaft * omega + o.tau_shaft * dw,
        omega_ref: dref,
    }
}

impl DriveFmu {
    /// `out = J dv` for the unknowns and knowns the layer has checked (see
    /// the module docs). No heap allocation.
    pub(super) fn directional(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv: &[f64],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        self.ensure_sim()?;
        let mut d = [0.0; N_KNOWN];
        for (&k, &v) in knowns.iter().zip(dv) {
            let j =
                known_index(k).ok_or_else(|| format!("vr {k} is not a known of the drive (an input or a state)"))?;
            d[j] += v;
        }
        let sim = self.sim.as_ref().unwrap();
        let (t, y) = match &self.me {
            Some((t, x)) => (*t, &x[..]),
            None => (sim.t(), sim.state()),
        };
        let tg = tangent(sim.params(), t, y, &self.inputs, &d);
        for (o, &u) in out.iter_mut().zip(unknowns) {
            let c =
                COMPUTED.iter().find(|c| c.vr == u).ok_or_else(|| format!("vr {u} is not an unknown of the drive"))?;
            *o = match (c.read, u) {
                (Read::State(k), _) => d[k],
                (Read::Der(sys::I), _) => tg.di,
                (Read::Der(sys::X_I), _) => tg.xi_rate,
                (_, vr::OMEGA_DOT) => tg.omega_dot,
                (_, vr::VOLTAGE) => tg.u,
                (_, vr::TAU_MOTOR) => tg.tau_m,
                (_, vr::TAU_FRICTION) => tg.tau_f,
                (_, vr::TAU_SHAFT) => tg.tau_shaft,
                (_, vr::P_ELECTRICAL) => tg.p_el,
                (_, vr::P_COPPER) => tg.p_cu,
                (_, vr::P_FRICTION) => tg.p_f,
                (_, vr::P_LOAD) => tg.p_load,
                (_, vr::OMEGA_REF_TOTAL) => tg.omega_ref,
                _ => return Err(format!("'{}' (vr {u}) has no directional derivative in the drive", c.name).into()),
            };
        }
        Ok(())
    }
}

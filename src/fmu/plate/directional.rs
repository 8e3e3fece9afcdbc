//! fmi2GetDirectionalDerivative of the plate (docs/interface.md §4.10): the
//! partial derivatives of the outputs and state derivatives with respect to
//! the inputs `omega`, `omega_dot` and (Model Exchange) the states x = [q; qd]
//! at the current state and inputs, along the direction the master gives.
//!
//! With the torque-driven hub (docs/model.md §5.10) the knowns are the input
//! `tau_drive` and (Model Exchange) the states q, qd and ω; ω̇ is not a known
//! but the solution of the hub equation J_rotor ω̇ + τ(x, ω, ω̇) = τ_drive,
//! whose derivative along the direction follows from the implicit function
//! theorem: dω̇ = (dτ_drive − ∂τ/∂(x, ω)·d) / (J_rotor + J_eff), with
//! J_eff = ∂τ/∂ω̇ at the solution (docs/model.md §5.5) and ∂τ/∂(x, ω)·d the
//! derivative of `tau_hub` at fixed ω̇ (below). Every unknown is then the
//! derivative at fixed rates along (dx, dω, dω̇), the output `omega` is dω
//! and `omega_dot` (output and der(omega)) is dω̇.
//!
//! How each unknown is computed (docs/model.md §5.11):
//! - `q[i]`, `qd[i]` (outputs that are states, and `qd[i]` = `der(q[i])`): the
//!   identity, exactly (their derivative along the direction is the
//!   direction's own component).
//! - `der(qd[i])` (the modal accelerations): analytic at the linear levels
//!   (linear, stiffened) from the state matrix, [`crate::model::Plate::accel_tangent`];
//!   elsewhere a central difference of [`crate::model::Plate::accel`] along the direction.
//! - `tau_hub`: its `omega_dot` part analytic, J_eff · dω̇ (J_eff = ∂τ/∂ω̇ by
//!   definition, docs/model.md §5.5), the rest a central difference.
//! - The other scalar outputs: a central difference of the pure output
//!   evaluation ([`crate::model::Plate::outputs_in`]) along the direction.
//!
//! The differences are 5-point central differences along the direction,
//! `(−f(x+2εd) + 8f(x+εd) − 8f(x−εd) + f(x−2εd)) / (12ε)`, evaluating the
//! model at x + m ε d (no integration, the instance's state untouched); the
//! stencil is exact for polynomials of degree ≤ 4, which the accelerations
//! of every level and the outputs of the levels rigid, linear and
//! stiffened are in each known (the nonlinear levels' outputs have terms of
//! higher degree in q, small at the amplitudes where the plate is thin).
//! So the step can be large against round-off: ε = δ / max_k(|d_k| / s_k)
//! with δ = [`FD_STEP`] = 1e-2 and s_k = max(|value_k|, nominal_k), the
//! nominals of fmi2GetNominalsOfContinuousStates for q and qd and 1 rad/s,
//! 1 rad/s² for omega, omega_dot: no known moves by more than 2δ s_k. The
//! round-off is then about 1.5 ε_mach |u| / δ ≈ 3e-14 |u| per s_k for an
//! unknown u (outputs such as J_axis are J₀ plus a small state-dependent
//! part, so this is what matters). The buffers are the instance's own,
//! sized once: nothing is allocated per call after the first.

use super::variables::{vr, SCALAR_OUTPUTS};
use super::PlateFmu;
use crate::model::{OutputGroups, Outputs, Scratch};
use fmi2_layer::model::ModelError;

/// The relative step δ of the central differences (see the module docs).
pub const FD_STEP: f64 = 1e-2;

/// The 5-point stencil: offsets m (in ε) and weights (over 12 ε).
const STENCIL: [(f64, f64); 4] = [(2.0, -1.0), (1.0, 8.0), (-1.0, -8.0), (-2.0, 1.0)];

/// Work space of [`PlateFmu::directional`], kept by the instance.
#[derive(Default)]
pub(super) struct Buffers {
    /// The state x = [q; qd] at which the derivatives are taken.
    x0: Vec<f64>,
    /// The direction over x.
    dx: Vec<f64>,
    /// A perturbed state.
    xp: Vec<f64>,
    /// Accelerations: the result, and one stencil point.
    ap: Vec<f64>,
    am: Vec<f64>,
    /// Scratch of the acceleration evaluations (built with the simulation).
    pub(super) scratch: Option<Scratch>,
}

/// Outputs at the points of [`STENCIL`], and ε.
struct Stencil {
    at: [Outputs; 4],
    eps: f64,
}

impl Stencil {
    fn slope(&self, read: fn(&Outputs) -> f64) -> f64 {
        self.at.iter().zip(STENCIL).map(|(o, (_, c))| c * read(o)).sum::<f64>() / (12.0 * self.eps)
    }
}

/// Index of a scalar output by value reference.
fn scalar_index(r: u32) -> Option<usize> {
    SCALAR_OUTPUTS.iter().position(|o| o.vr == r)
}

impl PlateFmu {
    /// `out = J dv` for the unknowns and knowns the layer has checked (see
    /// the module docs for how).
    pub(super) fn directional(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv: &[f64],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        self.ensure_sim()?;
        self.ensure_nominals()?;
        let torque = self.torque_driven();
        let (w, wd) = self.hub_rates()?;
        let nd = self.nd();
        let n = nd as u32;
        let PlateFmu { sim, me, dd: b, .. } = self;
        let sim = sim.as_ref().unwrap();
        for v in [&mut b.x0, &mut b.dx, &mut b.xp, &mut b.ap, &mut b.am] {
            v.clear();
            v.resize(2 * nd, 0.0);
        }
        match me {
            Some(me) => b.x0.copy_from_slice(&me.x[..2 * nd]),
            None => {
                b.x0[..nd].copy_from_slice(sim.q());
                b.x0[nd..].copy_from_slice(sim.qd());
            }
        }
        // the direction: over q, qd in b.dx, and the hub's knowns
        let (mut dw, mut dwd, mut dtau) = (0.0, 0.0, 0.0);
        for (&k, &d) in knowns.iter().zip(dv) {
            match k {
                // the input (speed drive) or the state (torque drive)
                vr::OMEGA => dw += d,
                vr::OMEGA_DOT if !torque => dwd += d,
                vr::TAU_DRIVE if torque => dtau += d,
                r if (vr::Q..vr::Q + n).contains(&r) => b.dx[(r - vr::Q) as usize] += d,
                r if (vr::QD..vr::QD + n).contains(&r) => b.dx[nd + (r - vr::QD) as usize] += d,
                _ => {
                    return Err(format!(
                        "vr {k} is not a known of the plate (omega, omega_dot or tau_drive, q[i], qd[i])"
                    )
                    .into())
                }
            }
        }
        // J_eff where tau_hub moves along omega_dot (and for the hub equation)
        let need_j_eff = torque || (dwd != 0.0 && unknowns.contains(&vr::TAU_HUB));
        let j_eff = if need_j_eff { self.current_outputs(OutputGroups::J_EFF)?.j_eff } else { 0.0 };
        if torque {
            // the hub equation differentiated (see the module docs)
            let mut g = [0.0];
            self.at_fixed_rates(&[vr::TAU_HUB], (w, wd), (dw, 0.0), j_eff, &mut g)?;
            let j_rotor = self.sim.as_ref().unwrap().j_rotor().unwrap_or(self.cfg.hub.j_rotor);
            dwd = (dtau - g[0]) / (j_rotor + j_eff);
        }
        self.at_fixed_rates(unknowns, (w, wd), (dw, dwd), j_eff, out)
    }

    /// `out` = the derivatives of `unknowns` along (b.dx over x = [q; qd],
    /// dω, dω̇) at the state b.x0 and the hub rates (ω, ω̇), the rates
    /// treated as independent (the speed drive's knowns); `j_eff` = ∂τ/∂ω̇
    /// at that point where `tau_hub` is asked for along a dω̇.
    fn at_fixed_rates(
        &mut self,
        unknowns: &[u32],
        (w, wd): (f64, f64),
        (dw, dwd): (f64, f64),
        j_eff: f64,
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        let nd = self.nd();
        let n = nd as u32;
        let PlateFmu { sim, dd: b, nominals, .. } = self;
        let sim = sim.as_mut().unwrap();
        let nominals = nominals.as_ref().unwrap();
        let want_tau = unknowns.contains(&vr::TAU_HUB);
        // ε from the direction (see the module docs); without omega_dot for tau_hub
        let delta = FD_STEP;
        let state_ratio = b.x0.iter().zip(&b.dx).zip(nominals).map(|((x, d), nom)| d.abs() / x.abs().max(*nom));
        let state_ratio = state_ratio.fold(0.0f64, f64::max);
        let ratio_no_wd = state_ratio.max(dw.abs() / w.abs().max(1.0));
        let ratio = ratio_no_wd.max(dwd.abs() / wd.abs().max(1.0));
        let eps_of = |r: f64| if r > 0.0 { delta / r } else { 1.0 };

        // the modal accelerations
        if unknowns.iter().any(|&u| (vr::QDD..vr::QDD + n).contains(&u)) {
            let (q0, qd0) = b.x0.split_at(nd);
            let (dq, dqd) = b.dx.split_at(nd);
            if ratio == 0.0 {
                b.ap.fill(0.0);
            } else if !sim.plate.accel_tangent(q0, qd0, w, wd, (dq, dqd, dw, dwd), &mut b.ap) {
                let eps = eps_of(ratio);
                let scratch = b.scratch.get_or_insert_with(|| sim.plate.scratch());
                b.ap.fill(0.0);
                for (m, c) in STENCIL {
                    for ((p, x), d) in b.xp.iter_mut().zip(&b.x0).zip(&b.dx) {
                        *p = x + m * eps * d;
                    }
                    let (qp, qdp) = b.xp.split_at(nd);
                    sim.plate.accel(qp, qdp, w + m * eps * dw, wd + m * eps * dwd, scratch, &mut b.am);
                    for (a, v) in b.ap.iter_mut().zip(&b.am) {
                        *a += c * v / (12.0 * eps);
                    }
                }
            }
        }

        // the scalar outputs: central differences of the pure evaluation
        let mut groups = OutputGroups::NONE;
        for &u in unknowns {
            if let Some(k) = scalar_index(u).filter(|_| u != vr::TAU_HUB) {
                groups = groups | SCALAR_OUTPUTS[k].group;
            }
        }
        let mut stencil = |g: OutputGroups, with_wd: bool| -> Stencil {
            let eps = eps_of(if with_wd { ratio } else { ratio_no_wd });
            let dwd = if with_wd { dwd } else { 0.0 };
            let mut at = |m: f64| {
                for ((p, x), d) in b.xp.iter_mut().zip(&b.x0).zip(&b.dx) {
                    *p = x + m * eps * d;
                }
                let (qp, qdp) = b.xp.split_at(nd);
                sim.outputs_of(qp, qdp, w + m * eps * dw, wd + m * eps * dwd, g)
            };
            let at = STENCIL.map(|(m, _)| at(m));
            Stencil { at, eps }
        };
        // (a zero direction has zero derivatives, exactly)
        let full = (groups != OutputGroups::NONE && ratio > 0.0).then(|| stencil(groups, true));
        let tau = if want_tau && ratio_no_wd == 0.0 {
            j_eff * dwd
        } else if want_tau {
            let s = match &full {
                Some(s) if dwd == 0.0 && groups.contains(OutputGroups::TORQUE) => s.slope(|o| o.tau_hub),
                _ => stencil(OutputGroups::TORQUE, false).slope(|o| o.tau_hub),
            };
            s + j_eff * dwd
        } else {
            0.0
        };

        for (o, &u) in out.iter_mut().zip(unknowns) {
            *o = match u {
                vr::TAU_HUB => tau,
                // with the torque drive: the state omega and its derivative
                vr::OMEGA => dw,
                vr::OMEGA_DOT => dwd,
                r if (vr::Q..vr::Q + n).contains(&r) => b.dx[(r - vr::Q) as usize],
                r if (vr::QD..vr::QD + n).contains(&r) => b.dx[nd + (r - vr::QD) as usize],
                r if (vr::QDD..vr::QDD + n).contains(&r) => b.ap[(r - vr::QDD) as usize],
                r => match (scalar_index(r), &full) {
                    (Some(k), Some(s)) => s.slope(SCALAR_OUTPUTS[k].read),
                    (Some(_), None) => 0.0,
                    (None, _) => return Err(format!("vr {r} is not an unknown of the plate").into()),
                },
            };
        }
        Ok(())
    }
}

//! The plate under a prescribed hub motion as an [`OdeSystem`] for the
//! integrators.

use super::{Plate, Scratch};
use crate::integrators::OdeSystem;
use nalgebra::DMatrix;

/// The plate under a prescribed hub motion as a first-order system
/// y = [q; q̇].
pub struct PlateSystem<'a> {
    pub plate: &'a Plate,
    pub hub: &'a dyn Fn(f64) -> (f64, f64),
    pub scratch: &'a mut Scratch,
    pub evaluations: u64,
    /// The linear part alone ([`Plate::has_linear_part`]): at the level
    /// averaged the stiffened level without the averaged terms, the part
    /// the split flow integrates; at the other levels no difference.
    pub linear_part: bool,
}

impl PlateSystem<'_> {
    /// Whether the system integrated is linear in y.
    fn linear(&self) -> bool {
        self.plate.is_linear() || (self.linear_part && self.plate.has_linear_part())
    }
}

impl OdeSystem for PlateSystem<'_> {
    fn dim(&self) -> usize {
        2 * self.plate.nd
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        let nd = self.plate.nd;
        let (omega, omega_dot) = (self.hub)(t);
        let (q, qd) = y.split_at(nd);
        let (dq, dqd) = dydt.split_at_mut(nd);
        dq.copy_from_slice(qd);
        if self.linear_part && self.plate.has_linear_part() {
            self.plate.accel_linear_part(q, qd, omega, omega_dot, dqd);
        } else {
            self.plate.accel(q, qd, omega, omega_dot, self.scratch, dqd);
        }
        self.evaluations += 1;
    }
    fn augmented_linear(&mut self, t: f64, m: &mut DMatrix<f64>) -> bool {
        let (omega, omega_dot) = (self.hub)(t);
        self.evaluations += 1;
        self.linear() && self.plate.augmented_linear(omega, omega_dot, m)
    }
    fn linear_terms(&self) -> usize {
        if self.linear() && self.plate.nd > 0 {
            4
        } else {
            0
        }
    }
    fn linear_term(&self, k: usize, m: &mut DMatrix<f64>) {
        self.plate.linear_term(k, m);
    }
    fn linear_coefficients(&mut self, t: f64, c: &mut [f64]) {
        let (omega, omega_dot) = (self.hub)(t);
        c.copy_from_slice(&[1.0, omega, omega * omega, omega_dot]);
    }
    fn second_order(&self) -> Option<(&DMatrix<f64>, &DMatrix<f64>)> {
        (self.plate.nd > 0).then(|| self.plate.second_order())
    }
    fn stepped_over(&self, i: usize) -> bool {
        self.plate.level == crate::config::Level::Full && i >= self.plate.asm.n3
    }
    /// The membrane rings wherever the in-plane state leaves its balance
    /// with the transverse motion: a start out of it (`initial.membrane =
    /// "given"`, the default), a jump of ω̇ at a communication point.
    fn stepped_over_may_ring(&self) -> bool {
        true
    }
    fn second_order_damping(&self) -> (f64, f64) {
        self.plate.damping()
    }
    fn second_order_force(&mut self, t: f64, y: &[f64], f: &mut [f64]) {
        let nd = self.plate.nd;
        let (omega, omega_dot) = (self.hub)(t);
        let (q, qd) = y.split_at(nd);
        self.plate.remainder_force(q, qd, omega, omega_dot, self.scratch, f);
        self.evaluations += 1;
    }
    fn jacobian(&mut self, t: f64, y: &[f64], f0: &[f64], jac: &mut DMatrix<f64>, work: &mut [f64]) -> u64 {
        let (omega, omega_dot) = (self.hub)(t);
        if self.plate.linear_jacobian(omega, omega_dot, jac) {
            return 0;
        }
        crate::integrators::fd_jacobian(self, t, y, f0, jac, work)
    }
}

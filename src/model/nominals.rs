//! Nominal magnitudes of the modal state (docs/model.md §5.9): what a
//! Model Exchange master scales its absolute tolerance with (CVODE-type
//! masters use atol_i = rtol · nominal_i), so they must be of the size the
//! states actually reach, not far above it.
//!
//! For coordinate i (m):
//!
//!   nominal(q_i) = max(|q_i(0)|, |q_s,i|, floor_i),
//!   q_s = K⁻¹ (ω_s² f_c + ω̇_s f_e)
//!
//! the static response to the hub's centrifugal and Euler loads at the
//! configured scales (ω_s, ω̇_s) = `scales` (rad/s, rad/s²; K the linear
//! stiffness over the dynamic dofs, N/m; f_c, f_e in kg·m), with the floor
//! h·[`FLOOR_FRACTION`] for transverse coordinates and W²/a for in-plane ones,
//! W the largest transverse nominal (the in-plane displacement a fibre bent
//! by W drags, w²/a).
//! For the rates (m/s): nominal(q̇_i) = max(|q̇_i(0)|, ω_i · nominal(q_i)),
//! ω_i = √(K_ii/M_ii) the frequency of basis function i alone (rad/s): an
//! in-plane coordinate started off its stretched equilibrium rings at its
//! own frequency.

use super::Plate;
use crate::config::Scales;

/// Floor of the transverse nominals, as a fraction of the thickness.
pub const FLOOR_FRACTION: f64 = 1e-6;

impl Plate {
    /// Nominals of x = [q; q̇] (m, m/s) for the initial state (q0, qd0) and
    /// the hub scales.
    pub fn state_nominals(&self, q0: &[f64], qd0: &[f64], scales: &Scales) -> Vec<f64> {
        let nd = self.nd;
        if nd == 0 {
            return vec![];
        }
        let (h, a) = (self.cfg.plate.h, self.cfg.plate.a);
        let n3 = self.asm.n3.min(nd);
        let mut load = self.fcd.clone() * scales.omega.powi(2);
        load.axpy(scales.omega_dot, &self.fed, 1.0);
        let qs = match (*self.kd).clone().cholesky() {
            Some(ch) => ch.solve(&load),
            None => nalgebra::DVector::zeros(nd),
        };
        let floor3 = FLOOR_FRACTION * h;
        let freq: Vec<f64> = (0..nd).map(|i| (self.kd[(i, i)] / self.md[(i, i)]).sqrt()).collect();
        let mut x = vec![0.0; 2 * nd];
        let mut wmax = floor3;
        for i in 0..nd {
            // in-plane: the stretch W²/a of the largest transverse nominal W
            let floor = if i < n3 { floor3 } else { wmax * wmax / a };
            let q = q0.get(i).map_or(0.0, |v| v.abs()).max(qs[i].abs()).max(floor);
            if i < n3 {
                wmax = wmax.max(q);
            }
            x[i] = q;
            x[nd + i] = qd0.get(i).map_or(0.0, |v| v.abs()).max(freq[i] * q);
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn nominals_are_the_static_response_or_the_initial_state_or_the_floor() {
        let p = Plate::new(&Config::default());
        let nd = p.nd;
        let s = Scales::default();
        let zero = vec![0.0; nd];
        let n = p.state_nominals(&zero, &zero, &s);
        assert_eq!(n.len(), 2 * nd);
        assert!(n.iter().all(|v| v.is_finite() && *v > 0.0));
        // the Euler load excites the symmetric modes (1,1) at 0.5 rad/s²:
        // ρ h ω̇ ∫X φ / K_11 in closed form for the sine (1,1):
        // ∫∫ x sin(πx/a) sin(πy'/b) = (a²/π)(2b/π); K_11 = D π⁴ (1/a² + 1/b²)² (ab/4)
        let c = &p.cfg;
        let d = c.material.e * c.plate.h.powi(3) / (12.0 * (1.0 - c.material.nu.powi(2)));
        let (a, b) = (c.plate.a, c.plate.b);
        let pi = std::f64::consts::PI;
        let f = c.material.rho * c.plate.h * (a * a / pi) * (2.0 * b / pi);
        let k = d * pi.powi(4) * (1.0 / (a * a) + 1.0 / (b * b)).powi(2) * (a * b / 4.0);
        let q11 = f * s.omega_dot / k;
        // other modes couple through K (diagonal for sines: exact)
        assert!((n[0] - q11).abs() < 1e-9 * q11, "{} vs {q11}", n[0]);
        // an antisymmetric mode in y has no static response: the floor
        assert_eq!(n[3], FLOOR_FRACTION * c.plate.h, "(1,2)");
        // an initial displacement dominates where larger
        let mut q0 = zero.clone();
        q0[0] = 2e-3;
        let m = p.state_nominals(&q0, &zero, &s);
        assert_eq!(m[0], 2e-3);
        // rate = frequency of the basis function × amplitude: ω_11 = π²(1/a² + 1/b²)√(D/ρh)
        let w11 = pi * pi * (1.0 / (a * a) + 1.0 / (b * b)) * (d / (c.material.rho * c.plate.h)).sqrt();
        assert!((m[nd] / 2e-3 - w11).abs() < 1e-9 * w11, "{}", m[nd] / 2e-3);
    }
}

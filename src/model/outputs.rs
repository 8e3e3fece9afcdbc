//! Outputs of docs/model.md §5: probe deflection, hub torque with its split,
//! energies and the Jacobi integral.
//!
//! Hub torque. Angular momentum about the axis
//! `H = ∫ρh n·(p × ẇ) + ω J(q) = c(q)ᵀ q̇ + ω J(q)` with
//! `c(q) = f_e + G q` and `J(q) = J₀ − 2 f_cᵀ q − qᵀ C q` (kg·m²); the torque
//! the hub applies is `τ = dH/dt = ω̇ J + ω J̇ + c(q)ᵀ q̈` (N·m), with q̈ from
//! the equations of motion. At the condensed levels q contains the condensed
//! in-plane coordinates; their rates follow by the chain rule from q̇3 and ω̇,
//! and terms in ω̈ (not an input) are dropped. `J_eff = ∂τ/∂ω̇` at the
//! current state: J₀ at rigid, one difference in ω̇ at linear and full (τ
//! affine in ω̇), analytic at stiffened, a 5-point difference at nonlinear
//! (exact for its cubic dependence); `τ_state = τ − J_eff ω̇`. Where the
//! nonlinear level's membrane is condensed on the pair products
//! (`Condensed`), the same formulas run in the reduced coordinates
//! z = [q3; q_i q_j; ω²; ω̇] (`Reduced`), without the point evaluation.

use super::{Plate, Scratch};
use crate::config::Level;
use crate::integrators::dense::gemv_slice;
use nalgebra::{DVectorView, DVectorViewMut};

/// Physical outputs at one instant (SI units).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outputs {
    /// Transverse deflection at the probe point (m).
    pub w_probe: f64,
    /// Torque the hub applies about its axis (N·m).
    pub tau_hub: f64,
    /// ∂τ/∂ω̇ (kg·m²).
    pub j_eff: f64,
    /// τ − J_eff ω̇ (N·m).
    pub tau_state: f64,
    /// Relative kinetic energy T2 = ½ q̇ᵀ M q̇ of the modelled inertia (J).
    pub kinetic: f64,
    /// Strain energy U_b + U_m (J).
    pub strain: f64,
    /// Jacobi integral 𝓗 = T2 − T0 + U_b + U_m, the constant −½ω²J₀ omitted (J).
    pub jacobi: f64,
    /// Angular momentum about the axis H (kg·m²/s).
    pub h_axis: f64,
    /// Inertia about the axis of the deformed plate J(q) (kg·m²).
    pub j_axis: f64,
}

/// Which groups of [`Outputs`] to compute: a bit set, so a caller that
/// reads only the probe does not pay for the torque stencil or the energies.
/// Fields of groups not asked for are NaN.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OutputGroups(u8);

impl OutputGroups {
    /// Nothing.
    pub const NONE: OutputGroups = OutputGroups(0);
    /// `w_probe` (one dot product).
    pub const PROBE: OutputGroups = OutputGroups(1);
    /// `tau_hub`, `h_axis`, `j_axis` (one torque evaluation: q̈ and the
    /// in-plane rates).
    pub const TORQUE: OutputGroups = OutputGroups(2);
    /// `j_eff`, `tau_state` (1 more torque evaluation at levels linear,
    /// full, 4 more at nonlinear, none at rigid and stiffened, the tangent
    /// of its terms at averaged).
    pub const J_EFF: OutputGroups = OutputGroups(4);
    /// `kinetic`, `strain`, `jacobi`.
    pub const ENERGIES: OutputGroups = OutputGroups(8);
    /// Everything.
    pub const ALL: OutputGroups = OutputGroups(15);

    /// True if every group of `other` is in `self`.
    pub fn contains(self, other: OutputGroups) -> bool {
        self.0 & other.0 == other.0
    }
}

impl std::ops::BitOr for OutputGroups {
    type Output = OutputGroups;
    fn bitor(self, o: OutputGroups) -> OutputGroups {
        OutputGroups(self.0 | o.0)
    }
}

impl Outputs {
    /// All fields NaN (nothing computed).
    pub const NAN: Outputs = Outputs {
        w_probe: f64::NAN,
        tau_hub: f64::NAN,
        j_eff: f64::NAN,
        tau_state: f64::NAN,
        kinetic: f64::NAN,
        strain: f64::NAN,
        jacobi: f64::NAN,
        h_axis: f64::NAN,
        j_axis: f64::NAN,
    };

    /// Copy the fields of the groups `g` from `o`.
    pub fn merge(&mut self, o: &Outputs, g: OutputGroups) {
        if g.contains(OutputGroups::PROBE) {
            self.w_probe = o.w_probe;
        }
        if g.contains(OutputGroups::TORQUE) {
            (self.tau_hub, self.h_axis, self.j_axis) = (o.tau_hub, o.h_axis, o.j_axis);
        }
        if g.contains(OutputGroups::J_EFF) {
            (self.j_eff, self.tau_state) = (o.j_eff, o.tau_state);
        }
        if g.contains(OutputGroups::ENERGIES) {
            (self.kinetic, self.strain, self.jacobi) = (o.kinetic, o.strain, o.jacobi);
        }
    }
}

/// Σ a_i b_i over the common length, in order.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Plate {
    /// All outputs at state (q, q̇) and hub rates (ω, ω̇). No allocation.
    pub fn outputs(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut Scratch) -> Outputs {
        self.outputs_in(q, qd, omega, omega_dot, OutputGroups::ALL, s)
    }

    /// The outputs of the groups `g` (the others NaN). No allocation.
    pub fn outputs_in(
        &self,
        q: &[f64],
        qd: &[f64],
        omega: f64,
        omega_dot: f64,
        g: OutputGroups,
        s: &mut Scratch,
    ) -> Outputs {
        let mut o = Outputs::NAN;
        let n3 = self.asm.n3;
        let wave = g != OutputGroups::NONE && self.waveform(q, qd, s);
        if g.contains(OutputGroups::PROBE) {
            o.w_probe = if self.nd > 0 { self.asm.probe.dot(&DVectorView::from_slice(&q[..n3], n3)) } else { 0.0 };
            if wave {
                o.w_probe += self.asm.probe.dot(&s.avg.wq.rows(0, n3));
            }
        }
        let want_jeff = g.contains(OutputGroups::J_EFF);
        if want_jeff || g.contains(OutputGroups::TORQUE) {
            let (tau, h, j_axis) = self.torque_with(q, qd, omega, omega_dot, s, wave);
            if g.contains(OutputGroups::TORQUE) {
                (o.tau_hub, o.h_axis, o.j_axis) = (tau, h, j_axis);
            }
            if want_jeff {
                // τ is a polynomial of degree ≤ 3 in ω̇ (affine at levels rigid,
                // linear, full): the 5-point stencil differentiates it exactly,
                // so the step can be large against round-off.
                let dw = omega_dot.abs().max(1.0);
                o.j_eff = if self.nd == 0 {
                    self.asm.j0 // rigid: τ = J₀ ω̇ exactly
                } else if self.level == Level::Stiffened && self.red.is_some() && self.lin.is_some() {
                    // analytic, from the field state `torque` just left in s
                    // (at the level averaged with the tangent of its terms)
                    self.j_eff_stiffened(q, qd, omega, omega_dot, s)
                } else if matches!(self.level, Level::Linear | Level::Full) {
                    // affine in ω̇: one difference is exact (up to round-off)
                    (self.torque(q, qd, omega, omega_dot + dw, s).0 - tau) / dw
                } else {
                    let mut t = [0.0; 4];
                    for (k, m) in [2.0, 1.0, -1.0, -2.0].iter().enumerate() {
                        t[k] = self.torque(q, qd, omega, omega_dot + m * dw, s).0;
                    }
                    (-t[0] + 8.0 * t[1] - 8.0 * t[2] + t[3]) / (12.0 * dw)
                };
                o.tau_state = tau - o.j_eff * omega_dot;
            }
        }
        if g.contains(OutputGroups::ENERGIES) {
            (o.kinetic, o.strain, o.jacobi) = self.energies_with(q, qd, omega, omega_dot, s, wave);
        }
        o
    }

    /// At the level averaged, the waveform its phase average drops
    /// (`Averaged::waveform`) at (q, q̇) into s.avg.wq, s.avg.wqd, s.avg.wqdd,
    /// and true: the outputs are those of q + Δq, q̇ + Δq̇, q̈ + Δq̈. False
    /// at the other levels.
    fn waveform(&self, q: &[f64], qd: &[f64], s: &mut Scratch) -> bool {
        match &self.avg {
            Some(av) if self.nd > 0 => {
                av.waveform(q, qd, &mut s.avg);
                true
            }
            _ => false,
        }
    }

    /// ∂τ/∂ω̇ at the stiffened level, analytically. With the reduced
    /// coordinates qa = [q; ω²; ω̇], q̇a = [q̇; 2ωω̇; 0], q̈a = [q̈; 2ω̇²; 0]
    /// and ∂q̈/∂ω̇ = a₁ = −(Ê q + b̂_e) (1/s²·m per rad/s²; at the level
    /// averaged plus the tangent of its terms,
    /// `Averaged::add_accel_by_omega_dot`, which makes τ not polynomial in ω̇):
    /// τ = ω̇ J + ω J̇ + cᵀ q̈a with J = J₀ − 2 f_cᵀqa − qaᵀC qa,
    /// J̇ = −2 (f_c + C qa)ᵀ q̇a, c = f_e + G qa, so (L = index of ω̇,
    /// W = index of ω²)
    /// ∂τ/∂ω̇ = J + ω̇ ∂J + ω ∂J̇ + G[:, L]ᵀ q̈a + cᵀ [a₁; 4ω̇; 0],
    /// ∂J = −2 f_c,L − (C qa)_L − (Cᵀ qa)_L, ∂J̇ = −2 (2ω (f_c + C qa)_W + (Cᵀ q̇a)_L).
    /// Equal to the 5-point stencil of τ (cubic in ω̇ at the stiffened level)
    /// to round-off (tests `stiffened_j_eff_is_the_stencil`,
    /// `averaged_j_eff_is_the_slope`); s.qa, s.qda, s.qdda must hold the
    /// field state at (q, q̇, ω, ω̇) (as `torque` leaves them). kg·m².
    fn j_eff_stiffened(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut Scratch) -> f64 {
        let a = &self.asm;
        let r = self.red.as_ref().unwrap();
        let l = self.lin.as_ref().unwrap();
        let n3 = a.n3;
        let nt = n3 + 2;
        let (iw, il) = (n3, n3 + 1);
        let qa = s.qa.rows(0, nt);
        let qda = s.qda.rows(0, nt);
        let qdda = s.qdda.rows(0, nt);
        let mut t = s.ta.rows_mut(0, nt);
        t.gemv(1.0, &r.c, &qa, 0.0);
        let j = a.j0 - 2.0 * r.fc.dot(&qa) - qa.dot(&t);
        // derivatives of the formulas `torque` evaluates (J̇ as −2 (f_c + C qa)ᵀ q̇a)
        let dj = -2.0 * r.fc[il] - t[il] - r.c.column(il).dot(&qa);
        let djdot = -2.0 * (2.0 * omega * (r.fc[iw] + t[iw]) + r.c.column(il).dot(&qda));
        let dc_qdda = r.g.column(il).dot(&qdda);
        // c = f_e + G qa
        t.copy_from(&r.fe);
        t.gemv(1.0, &r.g, &qa, 1.0);
        // a₁ = −(Ê q + b̂_e)
        let mut a1 = s.force.rows_mut(0, n3);
        a1.gemv(-1.0, &l.e, &DVectorView::from_slice(&q[..n3], n3), 0.0);
        a1.axpy(-1.0, &l.be, 1.0);
        if let Some(av) = &self.avg {
            av.add_accel_by_omega_dot(q, qd, omega, omega_dot, &mut s.avg, &mut s.force.as_mut_slice()[..n3]);
        }
        let a1 = s.force.rows(0, n3);
        let c_dqdda = t.rows(0, n3).dot(&a1) + t[iw] * 4.0 * omega_dot;
        j + omega_dot * dj + omega * djdot + dc_qdda + c_dqdda
    }

    /// In-plane response −K_mm⁻¹ ∫ Bᵀ C ε to the strains in s.ex, s.ey, s.gm,
    /// into s.fm.
    fn inplane_response(&self, s: &mut Scratch) {
        self.weighted_resultants(s);
        self.membrane_force(&s.tx, &s.ty, &s.txy, &mut s.fm);
        self.asm.kmm_chol.as_ref().unwrap().solve_mut(&mut s.fm);
        s.fm.neg_mut();
    }

    /// g(u, v) = (u,x v,x, u,y v,y, u,x v,y + u,y v,x) into s.ex, s.ey, s.gm,
    /// from slopes (ax, ay) and (bx, by).
    fn bilinear_strain(
        ax: &[f64],
        ay: &[f64],
        bx: &[f64],
        by: &[f64],
        s_ex: &mut [f64],
        s_ey: &mut [f64],
        s_gm: &mut [f64],
    ) {
        for p in 0..ax.len() {
            s_ex[p] = ax[p] * bx[p];
            s_ey[p] = ay[p] * by[p];
            s_gm[p] = ax[p] * by[p] + ay[p] * bx[p];
        }
    }

    /// Fill s.qa, s.qda, s.qdda (all fields) for the level; q̈ of the
    /// dynamic dofs from the equations of motion at ω̇.
    /// With `wave` (the level averaged, [`Plate::waveform`] computed) the
    /// waveform is added to q, q̇ and q̈.
    fn all_field_state(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut Scratch, wave: bool) {
        let nd = self.nd;
        let n3 = self.asm.n3;
        let nall = self.asm.nall();
        // as slices: nalgebra's fill walks an element iterator, a slice's is a memset
        for v in [&mut s.qa, &mut s.qda, &mut s.qdda] {
            v.as_mut_slice().fill(0.0);
        }
        if nd == 0 {
            return;
        }
        let mut qdd = std::mem::take(&mut s.qdd);
        self.accel(q, qd, omega, omega_dot, s, &mut qdd);
        s.qa.rows_mut(0, nd).copy_from_slice(q);
        s.qda.rows_mut(0, nd).copy_from_slice(qd);
        s.qdda.rows_mut(0, nd).copy_from_slice(&qdd);
        if wave {
            s.qa.rows_mut(0, nd).axpy(1.0, &s.avg.wq, 1.0);
            s.qda.rows_mut(0, nd).axpy(1.0, &s.avg.wqd, 1.0);
            s.qdda.rows_mut(0, nd).axpy(1.0, &s.avg.wqdd, 1.0);
        }
        let nm = nall - n3;
        match self.level {
            Level::Nonlinear if self.red.is_some() => {
                // reduced coordinates z = [q3; c; ω²; ω̇] (see `Reduced`) with
                // ż = [q̇3; ċ; 2ωω̇; 0], z̈ = [q̈3; c̈; 2ω̇²; 0] (ω̈ dropped)
                let pairs = &self.quad.as_ref().unwrap().pairs;
                let np = pairs.len();
                for (k, &(i, j)) in pairs.iter().enumerate() {
                    let (a, b, ad, bd, add, bdd) = (q[i], q[j], qd[i], qd[j], qdd[i], qdd[j]);
                    s.qa[n3 + k] = a * b;
                    s.qda[n3 + k] = ad * b + a * bd;
                    s.qdda[n3 + k] = add * b + 2.0 * ad * bd + a * bdd;
                }
                s.qa[n3 + np] = omega * omega;
                s.qa[n3 + np + 1] = omega_dot;
                s.qda[n3 + np] = 2.0 * omega * omega_dot;
                s.qdda[n3 + np] = 2.0 * omega_dot * omega_dot;
            }
            Level::Stiffened | Level::Nonlinear => {
                let (w2, wd) = (omega * omega, omega_dot);
                if self.level == Level::Nonlinear {
                    // q_m, q̇_m = Q'(q3) q̇3 + 2ωω̇ a_c, q̈_m = Q' q̈3 + Q''(q̇3,q̇3) + 2ω̇² a_c
                    self.condense(&q[..n3], omega, omega_dot, s);
                    s.qa.rows_mut(n3, nm).copy_from(&s.qm);
                    let t3 = &self.asm.t3;
                    let np = s.ux.len();
                    DVectorViewMut::from_slice(&mut s.ux, np).gemv(1.0, &t3.dx, &DVectorView::from_slice(qd, n3), 0.0);
                    DVectorViewMut::from_slice(&mut s.uy, np).gemv(1.0, &t3.dy, &DVectorView::from_slice(qd, n3), 0.0);
                    Self::bilinear_strain(&s.wx, &s.wy, &s.ux, &s.uy, &mut s.ex, &mut s.ey, &mut s.gm);
                    self.inplane_response(s);
                    s.qda.rows_mut(n3, nm).copy_from(&s.fm);
                    // g(ẇ, ẇ) + g(w, ẅ): first g(ẇ,ẇ) into strains, then add g(w, ẅ)
                    Self::bilinear_strain(&s.ux, &s.uy, &s.ux, &s.uy, &mut s.ex, &mut s.ey, &mut s.gm);
                    DVectorViewMut::from_slice(&mut s.ux, np).gemv(
                        1.0,
                        &t3.dx,
                        &DVectorView::from_slice(&qdd, n3),
                        0.0,
                    );
                    DVectorViewMut::from_slice(&mut s.uy, np).gemv(
                        1.0,
                        &t3.dy,
                        &DVectorView::from_slice(&qdd, n3),
                        0.0,
                    );
                    for p in 0..np {
                        s.ex[p] += s.wx[p] * s.ux[p];
                        s.ey[p] += s.wy[p] * s.uy[p];
                        s.gm[p] += s.wx[p] * s.uy[p] + s.wy[p] * s.ux[p];
                    }
                    self.inplane_response(s);
                    s.qdda.rows_mut(n3, nm).copy_from(&s.fm);
                    s.qda.rows_mut(n3, nm).axpy(2.0 * omega * omega_dot, &self.asm.a_c, 1.0);
                    s.qdda.rows_mut(n3, nm).axpy(2.0 * omega_dot * omega_dot, &self.asm.a_c, 1.0);
                } else {
                    // reduced coordinates [q3; ω²; ω̇] (see `Reduced`); ω̈ dropped
                    s.qa[n3] = w2;
                    s.qa[n3 + 1] = wd;
                    s.qda[n3] = 2.0 * omega * omega_dot;
                    s.qdda[n3] = 2.0 * omega_dot * omega_dot;
                }
            }
            _ => {}
        }
        s.qdd = qdd;
    }

    /// (τ, H, J) at state (q, q̇) and hub rates (ω, ω̇) (at the level
    /// averaged with its waveform).
    pub fn torque(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut Scratch) -> (f64, f64, f64) {
        let wave = self.waveform(q, qd, s);
        self.torque_with(q, qd, omega, omega_dot, s, wave)
    }

    /// [`Plate::torque`] with the waveform computed or not (`wave`).
    fn torque_with(
        &self,
        q: &[f64],
        qd: &[f64],
        omega: f64,
        omega_dot: f64,
        s: &mut Scratch,
        wave: bool,
    ) -> (f64, f64, f64) {
        self.all_field_state(q, qd, omega, omega_dot, s, wave);
        let a = &self.asm;
        let (c, g, fc, fe) = match &self.red {
            Some(r) => (&r.c, &r.g, &r.fc, &r.fe),
            None => (&a.c, &a.g, &a.fc, &a.fe),
        };
        let nt = fc.len();
        let (fc, fe) = (fc.as_slice(), fe.as_slice());
        let qa = &s.qa.as_slice()[..nt];
        let qda = &s.qda.as_slice()[..nt];
        let qdda = &s.qdda.as_slice()[..nt];
        let ta = &mut s.ta.as_mut_slice()[..nt];
        // C qa
        gemv_slice(ta, c, qa);
        let j = a.j0 - 2.0 * dot(fc, qa) - dot(qa, ta);
        let jdot = -2.0 * (dot(fc, qda) + dot(ta, qda));
        // c(q) = f_e + G qa
        gemv_slice(ta, g, qa);
        ta.iter_mut().zip(fe).for_each(|(t, f)| *t += f);
        let h = dot(ta, qda) + omega * j;
        let tau = omega_dot * j + omega * jdot + dot(ta, qdda);
        (tau, h, j)
    }

    /// (T2, U_b + U_m, 𝓗) (J) (at the level averaged of the state with its
    /// waveform).
    pub fn energies(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut Scratch) -> (f64, f64, f64) {
        let wave = self.waveform(q, qd, s);
        self.energies_with(q, qd, omega, omega_dot, s, wave)
    }

    /// [`Plate::energies`] with the waveform computed or not (`wave`).
    fn energies_with(
        &self,
        q: &[f64],
        qd: &[f64],
        omega: f64,
        omega_dot: f64,
        s: &mut Scratch,
        wave: bool,
    ) -> (f64, f64, f64) {
        if wave {
            let (mut qr, mut qdr) = (std::mem::take(&mut s.avg.qr), std::mem::take(&mut s.avg.qdr));
            qr.copy_from_slice(q);
            qr += &s.avg.wq;
            qdr.copy_from_slice(qd);
            qdr += &s.avg.wqd;
            let e = self.energies_of(qr.as_slice(), qdr.as_slice(), omega, omega_dot, s);
            (s.avg.qr, s.avg.qdr) = (qr, qdr);
            return e;
        }
        self.energies_of(q, qd, omega, omega_dot, s)
    }

    /// The energies of exactly (q, q̇).
    fn energies_of(&self, q: &[f64], qd: &[f64], omega: f64, omega_dot: f64, s: &mut Scratch) -> (f64, f64, f64) {
        let nd = self.nd;
        if nd == 0 {
            return (0.0, 0.0, 0.0);
        }
        let n3 = self.asm.n3;
        let a = &self.asm;
        let qv = DVectorView::from_slice(q, nd);
        let qdv = DVectorView::from_slice(qd, nd);
        s.force.gemv(1.0, &self.md, &qdv, 0.0);
        let kinetic = 0.5 * s.force.dot(&qdv);
        let q3 = qv.rows(0, n3);
        s.f3.gemv(1.0, &a.kb, &q3, 0.0);
        let ub = 0.5 * s.f3.dot(&q3);
        let w2 = omega * omega;
        let nall = a.nall();
        // q over all fields (condensed in-plane where applicable)
        s.qa.fill(0.0);
        s.qa.rows_mut(0, nd).copy_from(&qv);
        let um = match self.level {
            Level::Rigid | Level::Linear => 0.0,
            Level::Stiffened | Level::Averaged => {
                // reduced coordinates [q3; ω²; ω̇]
                let k2 = &self.red.as_ref().unwrap().k2;
                s.qa[n3] = w2;
                s.qa[n3 + 1] = omega_dot;
                let (x, y) = (w2, omega_dot);
                let u0 = 0.5 * (k2[(0, 0)] * x * x + 2.0 * k2[(0, 1)] * x * y + k2[(1, 1)] * y * y);
                s.f3.gemv(w2, &a.kgc, &q3, 0.0);
                s.f3.gemv(omega_dot, &a.kge, &q3, 1.0);
                u0 + 0.5 * s.f3.dot(&q3)
            }
            Level::Nonlinear if self.red.is_some() => {
                // U_m = ½ cᵀ H c + ½ q_m0ᵀ K_mm q_m0 with q_m0 = ω² a_c + ω̇ a_e
                // (`Condensed`), and s.qa = z = [q3; c; ω²; ω̇] for the Jacobi
                // integral's f_cᵀ P z
                let qd = self.quad.as_ref().unwrap();
                let np = qd.pairs.len();
                for (k, &(i, j)) in qd.pairs.iter().enumerate() {
                    s.pc[k] = q[i] * q[j];
                    s.qa[n3 + k] = s.pc[k];
                }
                s.qa[n3 + np] = w2;
                s.qa[n3 + np + 1] = omega_dot;
                qd.condensed.as_ref().unwrap().h.gemv(s.pt.as_mut_slice(), 1.0, s.pc.as_slice(), 0.0);
                let k2 = &self.red.as_ref().unwrap().k2;
                let (x, y) = (w2, omega_dot);
                0.5 * (k2[(0, 0)] * x * x + 2.0 * k2[(0, 1)] * x * y + k2[(1, 1)] * y * y) + 0.5 * s.pc.dot(&s.pt)
            }
            Level::Full if self.fpairs.is_some() => {
                // U_m = ½ q_mᵀ K_mm q_m + q_mᵀ r c + ½ cᵀ G c (`FullPairs`)
                let fp = self.fpairs.as_ref().unwrap();
                self.full_pairs_membrane_force(fp, &q[..n3], &q[n3..], s, true);
                // s.fm = K_mm q_m + r c, s.pt = rᵀ q_m + G c, s.pc = c: each
                // half carries half of the cross term q_mᵀ r c
                0.5 * s.qm.dot(&s.fm) + 0.5 * s.pc.dot(&s.pt)
            }
            Level::Nonlinear | Level::Full => {
                if self.level == Level::Nonlinear {
                    self.condense(&q[..n3], omega, omega_dot, s);
                    s.qa.rows_mut(n3, nall - n3).copy_from(&s.qm);
                } else {
                    self.slopes(&q[..n3], s);
                    Self::nonlinear_strain(s);
                    s.qm.copy_from_slice(&q[n3..]);
                    self.add_membrane_strain(&s.qm, &mut s.ex, &mut s.ey, &mut s.gm);
                }
                self.weighted_resultants(s);
                let mut u = 0.0;
                for p in 0..s.ex.len() {
                    u += s.tx[p] * s.ex[p] + s.ty[p] * s.ey[p] + s.txy[p] * s.gm[p];
                }
                0.5 * u
            }
        };
        let strain = ub + um;
        // centrifugal potential −(T0 − ½ω²J₀) = ω² (f_cᵀ q + ½ qᵀ C' q)
        let quad = if self.level == Level::Full {
            s.ta.gemv(1.0, &a.c, &s.qa, 0.0);
            0.5 * s.ta.dot(&s.qa)
        } else {
            s.f3.gemv(1.0, &a.c.view((0, 0), (n3, n3)), &q3, 0.0);
            0.5 * s.f3.dot(&q3)
        };
        let fc = self.red.as_ref().map(|r| &r.fc).unwrap_or(&a.fc);
        let jacobi = kinetic + strain + w2 * (fc.dot(&s.qa.rows(0, fc.len())) + quad);
        (kinetic, strain, jacobi)
    }
}

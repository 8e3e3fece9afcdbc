#!/usr/bin/env python3
"""pyplate: an independent NumPy/SciPy implementation of the rotating-plate
model (``docs/model.md`` §2–§5, with the project's choices).

It reads the same configuration and scene JSON as ``plate`` and uses the same
bases with the same normalisation and ordering, so that modal coordinates are
directly comparable with the Rust tool:

* transverse w3: functions X_i(x) Y_j(y), x index fastest (k = i + mx·j);
  SSSS: sin(kπx/a), sin(kπ(y + b/2)/b), k = 1..;
  CFFF: integrated Legendre I2_k(ξ) (k = 0..) in x, Legendre P_j(η) in y;
* in-plane ``fixed``: sin·sin for w1 and w2; ``immovable``: w1 = sin·cos,
  w2 = cos·sin; ``root``: I1_k(ξ)·P_j(η) for each;
* I1_k, I2_k are scaled to unit maximum magnitude on [0, a]; the maximum is
  taken, as in ``src/basis.rs``, over a uniform grid of 4001 points (the grid
  maximum differs from the true maximum of an interior peak by ~1e-7
  relative; using the same grid keeps q comparable to round-off);
* full-level state order [q3 | q1 | q2].

Everything else is this file's own: Legendre series via
``numpy.polynomial.legendre`` (no recurrences copied), its own quadrature point
counts (``numpy.polynomial.legendre.leggauss``, chosen from the integrand
degrees / wave numbers with a margin, converged under doubling), matrices
assembled with matrix products over the tensor point set, analytic tangent
stiffness (`plate modes` differentiates numerically) and a scipy integrator.

Equations (all-field form, docs/model.md §3.6), q in m, ω in rad/s:

    M q̈ + 2ω G q̇ + ω̇ G q + ω² C q + K_b q + ∂U_m/∂q = −ω² f_c − ω̇ f_e

Levels (docs/model.md §4):
  rigid      no state, τ = J₀ ω̇;
  linear     q3, no membrane;
  stiffened  q3, + geometric stiffness of the condensed prestress
             q_m0 = ω² a_c + ω̇ a_e (K_mm a_c = −f_c,m, K_mm a_e = −f_e,m);
  nonlinear  q3, von Kármán, membrane condensed at every evaluation:
             K_mm q_m = −ω² f_c,m − ω̇ f_e,m − ∫Bᵀ C ε_nl(q3);
  full       [q3|q1|q2] with in-plane inertia and Coriolis coupling.
At the condensed levels ω² C_mm, ω² C_m3 and ω̇ G_m3 (and transposes) are
dropped, in the equations and in the Jacobi potential alike (as src/model).

Outputs (docs/model.md §5): w_probe; the hub torque τ = ω̇ J + ω J̇ + c(q)ᵀ q̈ with
J(q) = J₀ − 2 f_cᵀ q − qᵀ C q, c(q) = f_e + G q over all fields (condensed
in-plane fields with chain-rule rates, ω̈ terms dropped); J_eff = ∂τ/∂ω̇
(5-point stencil, exact for the cubic ω̇-dependence); τ_state = τ − J_eff ω̇;
energies T2, U_b + U_m and the Jacobi integral (constant −½ω²J₀ omitted).

Command line::

    python scripts/pyplate.py simulate --config C.json --scene S.json \
        --method DOP853 --rtol 1e-8 --atol 1e-12 --out out.csv
    python scripts/pyplate.py modes --config C.json --omega W

``simulate`` prints to stderr one line ``… integration X s, total Y s, N rhs
evaluations, J jacobians`` (X: the solve_ivp call alone; parsed by
scripts/bench_common.py). Radau, BDF and LSODA get the analytic Jacobian of
``make_jac``. As a script it pins BLAS to one thread (the matrices are small;
set OPENBLAS_NUM_THREADS to override). Right-hand side: the linear parts are
precomputed matrices (one product with c ⊗ y for small systems, block
products for large ones); the von Kármán forces use whichever of two kernels
needs fewer multiply-adds: vectorised over the quadrature points, or exact
modal tensors (O(n3⁴)) — see ``make_rhs``. Cross-checked against ``plate`` by
tests/python/test_pyplate_crosscheck.py.

Python API: ``load_config``, ``load_scene``, ``Model``, ``make_rhs``,
``make_jac``, ``simulate``, ``frequencies``.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time
from dataclasses import dataclass

if __name__ == "__main__":
    # the matrices are small: threaded BLAS only adds overhead (and the Rust
    # tool it is raced against runs on one core); the caller may override
    for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_v, "1")

import numpy as np
import scipy.linalg as sla
from numpy.polynomial import legendre as npleg
from scipy.integrate import solve_ivp

PI = math.pi

# --------------------------------------------------------------------------
# Configuration (defaults of src/config.rs = the paper's scene)
# --------------------------------------------------------------------------

DEFAULT_CONFIG = {
    "boundary": "ssss",
    "inplane": None,  # None: "fixed" for ssss, "root" for cfff
    "level": "stiffened",
    "modes": {"transverse": [3, 3], "inplane": None},  # None: 2 × transverse + 4
    "plate": {"a": 1.0, "b": 0.5, "h": 0.02},
    "material": {"E": 2.1e11, "nu": 0.3, "rho": 7850.0},
    "hub": {"R": 0.0, "theta": 0.0},
    "damping": {"alpha": 0.0, "beta": 0.0},
    "rotary_inertia": False,
    "probe": None,  # None: plate centre (ssss) or tip mid-point (cfff)
    "solver": {"method": "auto", "rtol": 1e-8, "atol": None},  # atol None: 5e-11 × plate.h (m, m/s), as `plate`
    "initial": {"q": [], "qd": []},
}

LEVELS = ("rigid", "linear", "stiffened", "nonlinear", "full")
_SUBDOCS = ("modes", "plate", "material", "hub", "damping", "solver", "initial")


class ConfigError(ValueError):
    pass


def default_atol(cfg: "Config") -> float:
    """solver.atol, or 5e-11 × plate.h where the configuration names none (the default of `plate`)."""
    a = cfg.doc["solver"]["atol"]
    return float(a) if a is not None else 5e-11 * float(cfg.doc["plate"]["h"])


@dataclass
class Config:
    """A merged, validated configuration (attribute access)."""

    doc: dict

    @property
    def boundary(self) -> str:
        return self.doc["boundary"]

    @property
    def level(self) -> str:
        return self.doc["level"]

    @property
    def inplane(self) -> str:
        ip = self.doc["inplane"]
        return ip if ip is not None else ("fixed" if self.boundary == "ssss" else "root")

    @property
    def transverse_modes(self) -> tuple[int, int]:
        t = self.doc["modes"]["transverse"]
        return int(t[0]), int(t[1])

    @property
    def inplane_modes(self) -> tuple[int, int]:
        ip = self.doc["modes"]["inplane"]
        if ip is None:
            mx, my = self.transverse_modes
            return 2 * mx + 4, 2 * my + 4
        return int(ip[0]), int(ip[1])

    @property
    def a(self) -> float:
        return float(self.doc["plate"]["a"])

    @property
    def b(self) -> float:
        return float(self.doc["plate"]["b"])

    @property
    def h(self) -> float:
        return float(self.doc["plate"]["h"])

    @property
    def probe(self) -> tuple[float, float]:
        p = self.doc["probe"]
        if p is not None:
            return float(p["x"]), float(p["y"])
        return (0.5 * self.a, 0.0) if self.boundary == "ssss" else (self.a, 0.0)

    @property
    def n_states(self) -> int:
        mx, my = self.transverse_modes
        ix, iy = self.inplane_modes
        return {"rigid": 0, "full": mx * my + 2 * ix * iy}.get(self.level, mx * my)

    def canonical(self) -> str:
        return json.dumps(self.doc, sort_keys=True)


def load_config(src=None) -> Config:
    """Config from None (defaults), a dict, a JSON text or a file path."""
    if isinstance(src, Config):
        return src
    if src is None:
        user = {}
    elif isinstance(src, dict):
        user = src
    elif isinstance(src, str) and src.lstrip().startswith("{"):
        user = json.loads(src)
    else:
        with open(src) as f:
            user = json.load(f)
    doc = copy.deepcopy(DEFAULT_CONFIG)
    for key, val in user.items():
        if key not in doc:
            raise ConfigError(f"configuration field `{key}`: unknown field")
        if key in _SUBDOCS:
            if not isinstance(val, dict):
                raise ConfigError(f"configuration field `{key}`: must be an object")
            for k2, v2 in val.items():
                if k2 not in doc[key]:
                    raise ConfigError(f"configuration field `{key}.{k2}`: unknown field")
                doc[key][k2] = v2
        else:
            doc[key] = val
    cfg = Config(doc)
    _validate(cfg)
    return cfg


def _validate(cfg: Config) -> None:
    d = cfg.doc
    if d["boundary"] not in ("ssss", "cfff"):
        raise ConfigError(f"configuration field `boundary`: {d['boundary']!r} not in ssss, cfff")
    if d["level"] not in LEVELS:
        raise ConfigError(f"configuration field `level`: {d['level']!r} not in {LEVELS}")
    if cfg.inplane not in ("fixed", "immovable", "root"):
        raise ConfigError(f"configuration field `inplane`: {cfg.inplane!r}")
    if cfg.boundary == "cfff" and cfg.inplane != "root":
        raise ConfigError("configuration field `inplane`: cfff allows only \"root\"")
    for name in ("a", "b", "h"):
        if not float(d["plate"][name]) > 0:
            raise ConfigError(f"configuration field `plate.{name}`: must be > 0")
    if cfg.h >= min(cfg.a, cfg.b):
        raise ConfigError("configuration field `plate.h`: a thin plate needs h < min(a, b)")
    nu = float(d["material"]["nu"])
    if not -1.0 < nu < 0.5:
        raise ConfigError(f"configuration field `material.nu`: {nu} not in (-1, 0.5)")
    for k, m in enumerate(cfg.transverse_modes):
        if not 1 <= m <= 40:
            raise ConfigError(f"configuration field `modes.transverse[{k}]`: {m} not in 1..=40")
    for k, m in enumerate(cfg.inplane_modes):
        if not 1 <= m <= 80:
            raise ConfigError(f"configuration field `modes.inplane[{k}]`: {m} not in 1..=80")
    n = cfg.n_states
    for name in ("q", "qd"):
        v = d["initial"][name]
        if len(v) not in (0, n):
            raise ConfigError(f"configuration field `initial.{name}`: has {len(v)} entries, need 0 or {n}")


# --------------------------------------------------------------------------
# Hub motion and scenes (src/hub.rs)
# --------------------------------------------------------------------------

PAPER_SCENE = {"profile": "spinup", "omega_s": 2.0 * PI * 60.0 / 60.0, "t_ramp": 25.0, "t_end": 30.0, "dt_out": 0.001}


def load_scene(src=None) -> dict:
    if src is None:
        return dict(PAPER_SCENE)
    if isinstance(src, dict):
        return dict(src)
    if isinstance(src, str) and src.lstrip().startswith("{"):
        return json.loads(src)
    with open(src) as f:
        return json.load(f)


def make_hub(scene: dict):
    """Return hub(t) -> (ω, ω̇) (rad/s, rad/s²) for a scene's profile."""
    p = scene["profile"]
    if p == "constant":
        om = float(scene["omega"])
        return lambda t: (om, 0.0)
    if p == "spinup":
        ws, tr = float(scene["omega_s"]), float(scene["t_ramp"])
        k = ws / tr
        c = 2.0 * PI / tr

        def spinup(t):
            if t >= tr:
                return ws, 0.0
            if t <= 0.0:
                return 0.0, 0.0
            ph = c * t
            return k * (t - math.sin(ph) / c), k * (1.0 - math.cos(ph))

        return spinup
    if p == "table":
        ts = np.asarray(scene["t"], float)
        om = np.asarray(scene["omega"], float)
        od = np.asarray(scene["omega_dot"], float)
        n = len(ts)

        def table(t):
            if t <= ts[0]:
                return float(om[0]), float(od[0])
            if t >= ts[-1]:
                return float(om[-1]), float(od[-1])
            k = min(max(int(np.searchsorted(ts, t, side="right")), 1), n - 1)
            s = (t - ts[k - 1]) / (ts[k] - ts[k - 1])
            return float(om[k - 1] + s * (om[k] - om[k - 1])), float(od[k - 1] + s * (od[k] - od[k - 1]))

        return table
    if p == "ramp":
        t0, w0, wd = float(scene["t0"]), float(scene["omega0"]), float(scene["omega_dot"])
        return lambda t: (w0 + wd * (t - t0), wd)
    raise ValueError(f"scene field `profile`: unknown profile {p!r}")


# --------------------------------------------------------------------------
# 1-D functions and tensor bases (same shapes/normalisation as src/basis.rs)
# --------------------------------------------------------------------------


class Fn1d:
    """A 1-D basis function on [lo, lo + length]: kind in sin, cos (k ≥ 0
    half-waves), leg (P_k), legint1 (∫₋₁^ξ P_k), legint2 (twice integrated)."""

    def __init__(self, kind: str, k: int, lo: float, length: float):
        self.kind, self.k, self.lo, self.len = kind, k, lo, length
        self.scale = 1.0
        if kind in ("leg", "legint1", "legint2"):
            e = np.zeros(k + 1)
            e[k] = 1.0
            if kind == "leg":
                self.c = (e, npleg.legder(e, 1), npleg.legder(e, 2))
            elif kind == "legint1":
                self.c = (npleg.legint(e, 1, lbnd=-1), e, npleg.legder(e, 1))
            else:
                self.c = (npleg.legint(e, 2, lbnd=-1), npleg.legint(e, 1, lbnd=-1), e)
            if kind != "leg":
                grid = lo + length * np.arange(4001) / 4000.0
                self.scale = 1.0 / np.max(np.abs(self._raw(grid)[0]))

    # spectral content for the quadrature rule: (polynomial degree, half-waves)
    @property
    def poly_degree(self) -> int:
        return {"sin": 0, "cos": 0, "leg": self.k, "legint1": self.k + 1, "legint2": self.k + 2}[self.kind]

    @property
    def half_waves(self) -> int:
        return self.k if self.kind in ("sin", "cos") else 0

    @property
    def label_index(self) -> int:
        return self.k if self.kind in ("sin", "cos") else self.k + 1

    def _raw(self, x):
        x = np.asarray(x, float)
        s = x - self.lo
        if self.kind in ("sin", "cos"):
            w = self.k * PI / self.len
            sn, cs = np.sin(w * s), np.cos(w * s)
            if self.kind == "sin":
                return np.array([sn, w * cs, -w * w * sn])
            return np.array([cs, -w * sn, -w * w * cs])
        xi = 2.0 * s / self.len - 1.0
        d = 2.0 / self.len
        c0, c1, c2 = self.c
        return np.array([npleg.legval(xi, c0), d * npleg.legval(xi, c1), d * d * npleg.legval(xi, c2)])

    def eval(self, x):
        """(3, len(x)): value, d/dx, d²/dx² (physical coordinate)."""
        return self.scale * self._raw(x)


class FieldBasis:
    """Tensor basis X_i(x) Y_j(y), x index fastest (k = i + mx·j)."""

    def __init__(self, xs: list[Fn1d], ys: list[Fn1d]):
        self.x, self.y = xs, ys

    def __len__(self):
        return len(self.x) * len(self.y)

    def label(self, k: int) -> str:
        mx = len(self.x)
        return f"({self.x[k % mx].label_index},{self.y[k // mx].label_index})"

    def table(self, xp, yp):
        """Values and derivatives at the tensor points (row r = ix + nx·iy):
        dict of (P, n) arrays v, dx, dy, dxx, dyy, dxy."""
        ex = np.stack([f.eval(xp) for f in self.x], axis=-1)  # (3, nx, mx)
        ey = np.stack([f.eval(yp) for f in self.y], axis=-1)  # (3, ny, my)
        P, n = len(xp) * len(yp), len(self)

        def prod(dx_order, dy_order):
            return np.einsum("yj,xi->yxji", ey[dy_order], ex[dx_order]).reshape(P, n)

        return {
            "v": prod(0, 0),
            "dx": prod(1, 0),
            "dy": prod(0, 1),
            "dxx": prod(2, 0),
            "dyy": prod(0, 2),
            "dxy": prod(1, 1),
        }

    def at(self, x: float, y: float) -> np.ndarray:
        vx = np.array([f.eval([x])[0, 0] for f in self.x])
        vy = np.array([f.eval([y])[0, 0] for f in self.y])
        return np.outer(vy, vx).ravel()


def make_bases(cfg: Config):
    a, b = cfg.a, cfg.b
    yl = -0.5 * b
    mx, my = cfg.transverse_modes
    ix, iy = cfg.inplane_modes

    def fam(kind, ks, lo, length):
        return [Fn1d(kind, k, lo, length) for k in ks]

    if cfg.boundary == "ssss":
        w3 = FieldBasis(fam("sin", range(1, mx + 1), 0.0, a), fam("sin", range(1, my + 1), yl, b))
    else:
        w3 = FieldBasis(fam("legint2", range(mx), 0.0, a), fam("leg", range(my), yl, b))
    ip = cfg.inplane
    if ip == "fixed":
        w1 = FieldBasis(fam("sin", range(1, ix + 1), 0.0, a), fam("sin", range(1, iy + 1), yl, b))
        w2 = FieldBasis(fam("sin", range(1, ix + 1), 0.0, a), fam("sin", range(1, iy + 1), yl, b))
    elif ip == "immovable":
        w1 = FieldBasis(fam("sin", range(1, ix + 1), 0.0, a), fam("cos", range(iy), yl, b))
        w2 = FieldBasis(fam("cos", range(ix), 0.0, a), fam("sin", range(1, iy + 1), yl, b))
    else:
        w1 = FieldBasis(fam("legint1", range(ix), 0.0, a), fam("leg", range(iy), yl, b))
        w2 = FieldBasis(fam("legint1", range(ix), 0.0, a), fam("leg", range(iy), yl, b))
    return w3, w1, w2


def point_count(fams3: list[Fn1d], famsm: list[Fn1d] | None, factor: int = 1) -> int:
    """Gauss points along one direction. The richest integrands are products
    of four transverse derivatives (cubic membrane force, membrane energy),
    two in-plane functions (K_mm), or one in-plane and two transverse ones
    (coupling), times at most x² (J, f_c). Polynomials: exact rule;
    trigonometric content of κ rad over [−1, 1]: n ≥ κ/2 + 3√κ + 6, which
    integrates cos(κξ + φ) to round-off (measured)."""
    d3 = max(f.poly_degree for f in fams3)
    k3 = max(f.half_waves for f in fams3)
    combos = [(4 * d3, 4 * k3), (2 * d3 + 2, 2 * k3)]
    if famsm:
        dm = max(f.poly_degree for f in famsm)
        km = max(f.half_waves for f in famsm)
        combos += [(2 * dm + 2, 2 * km), (dm + 2 * d3, km + 2 * k3)]
    n = 1
    for deg, hw in combos:
        kappa = hw * PI / 2.0
        trig = kappa / 2.0 + 3.0 * math.sqrt(kappa) + 6.0 if hw > 0 else 0.0
        n = max(n, math.ceil(trig + (deg + 1) / 2.0) + 1)
    return n * max(1, factor)


# --------------------------------------------------------------------------
# The model
# --------------------------------------------------------------------------


class Model:
    """Assembled model of one configuration (docs/model.md §3). Arrays:
    all-field dof order [q3 | q1 | q2]; dynamic dofs nd = 0, n3 or nall."""

    def __init__(self, cfg, quad_factor: int = 1):
        cfg = load_config(cfg)
        self.cfg = cfg
        self.level = cfg.level
        a, b, h = cfg.a, cfg.b, cfg.h
        mat = cfg.doc["material"]
        E, nu, rho = float(mat["E"]), float(mat["nu"]), float(mat["rho"])
        th = float(cfg.doc["hub"]["theta"])
        R = float(cfg.doc["hub"]["R"])
        self.rho_h = rho * h
        self.rho_i = rho * h**3 / 12.0
        self.D = E * h**3 / (12.0 * (1.0 - nu * nu))
        self.A = E * h / (1.0 - nu * nu)
        self.nu = nu
        n = np.array([0.0, math.cos(th), math.sin(th)])
        self.n_axis = n
        Nsk = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])  # N v = n × v
        N2 = np.outer(n, n) - np.eye(3)

        w3b, w1b, w2b = make_bases(cfg)
        self.has_inplane = self.level in ("stiffened", "nonlinear", "full")
        nx = point_count(w3b.x, (w1b.x + w2b.x) if self.has_inplane else None, quad_factor)
        ny = point_count(w3b.y, (w1b.y + w2b.y) if self.has_inplane else None, quad_factor)
        gx, gwx = npleg.leggauss(nx)
        gy, gwy = npleg.leggauss(ny)
        xp = 0.5 * a * (gx + 1.0)
        yp = 0.5 * b * gy
        wxq = 0.5 * a * gwx
        wyq = 0.5 * b * gwy
        self.nx, self.ny = nx, ny
        X = np.tile(xp, ny)  # row r = ix + nx·iy
        Y = np.repeat(yp, nx)
        W = np.outer(wyq, wxq).ravel()
        self.P = P = W.size
        self.w = W

        t3 = w3b.table(xp, yp)
        n3 = len(w3b)
        self.n3 = n3
        if self.has_inplane:
            t1 = w1b.table(xp, yp)
            t2 = w2b.table(xp, yp)
            n1, n2 = len(w1b), len(w2b)
        else:
            n1 = n2 = 0
        self.n1, self.n2 = n1, n2
        self.nm = nm = n1 + n2
        self.nall = nall = n3 + nm
        self.labels3 = [w3b.label(k) for k in range(n3)]
        self.labels1 = [w1b.label(k) for k in range(n1)]
        self.labels2 = [w2b.label(k) for k in range(n2)]

        # --- inertia: layers of (weight, p0, Φ components) ---------------
        # mid-surface: ρh, p0 = (R + x, y, 0), Φ = (w1, w2, w3) fields;
        # rotary inertia of the fibres (switch): ρh³/12, p0 = e_z,
        # Φ = (−w3,x, −w3,y, 0).
        layers = []
        phi = np.zeros((3, P, nall))
        phi[2, :, :n3] = t3["v"]
        if self.has_inplane:
            phi[0, :, n3 : n3 + n1] = t1["v"]
            phi[1, :, n3 + n1 :] = t2["v"]
        layers.append((self.rho_h * W, np.stack([R + X, Y, np.zeros(P)], axis=1), phi))
        if cfg.doc["rotary_inertia"]:
            phr = np.zeros((3, P, nall))
            phr[0, :, :n3] = -t3["dx"]
            phr[1, :, :n3] = -t3["dy"]
            layers.append((self.rho_i * W, np.tile([0.0, 0.0, 1.0], (P, 1)), phr))
        M = np.zeros((nall, nall))
        G = np.zeros((nall, nall))
        C = np.zeros((nall, nall))
        fc = np.zeros(nall)
        fe = np.zeros(nall)
        J0 = 0.0
        for wl, p0, ph in layers:
            wph = ph * wl[None, :, None]
            S = np.einsum("cpi,dpj->cdij", wph, ph, optimize=True)  # ∫ Φ_cᵀ Φ_d
            M += S[0, 0] + S[1, 1] + S[2, 2]
            G += np.einsum("cd,cdij->ij", Nsk, S)
            C += np.einsum("cd,cdij->ij", N2, S)
            Np = p0 @ Nsk.T  # rows: N p0
            N2p = p0 @ N2.T
            fc += np.einsum("cpi,pc->i", wph, N2p)
            fe += np.einsum("cpi,pc->i", wph, Np)
            J0 -= float(np.sum(wl * np.einsum("pc,pc->p", p0, N2p)))
        self.M = 0.5 * (M + M.T)
        self.G = 0.5 * (G - G.T)
        self.C = 0.5 * (C + C.T)
        self.fc, self.fe, self.J0 = fc, fe, J0

        # --- bending ------------------------------------------------------
        Dw = (self.D * W)[:, None]
        xx, yy, xy = t3["dxx"], t3["dyy"], t3["dxy"]
        Kxy = xx.T @ (Dw * yy)
        self.Kb = xx.T @ (Dw * xx) + yy.T @ (Dw * yy) + nu * (Kxy + Kxy.T) + 2.0 * (1.0 - nu) * (xy.T @ (Dw * xy))
        self.Kb = 0.5 * (self.Kb + self.Kb.T)

        # slope tables of w3: D3 = [Dx; Dy] (2P × n3)
        self.Dx, self.Dy = t3["dx"], t3["dy"]
        self.D3 = np.vstack([self.Dx, self.Dy])
        self.D3T = np.ascontiguousarray(self.D3.T)
        self.probe = w3b.at(*cfg.probe)

        # --- membrane -----------------------------------------------------
        self.wA = self.A * W
        if self.has_inplane:
            Bx = np.zeros((P, nm))
            By = np.zeros((P, nm))
            Bg = np.zeros((P, nm))
            Bx[:, :n1] = t1["dx"]
            By[:, n1:] = t2["dy"]
            Bg[:, :n1] = t1["dy"]
            Bg[:, n1:] = t2["dx"]
            self.Bs = np.vstack([Bx, By, Bg])  # ε = Bs q_m (3P × nm)
            self.Bws = self.cw(self.Bs)  # weighted resultants per q_m
            self.BsT = np.ascontiguousarray(self.Bs.T)
            self.Kmm = self.Bs.T @ self.Bws
            self.Kmm = 0.5 * (self.Kmm + self.Kmm.T)
            self.Kmm_cf = sla.cho_factor(self.Kmm)
            self.BwsT = np.ascontiguousarray(self.Bws.T)
            self.Rm = sla.cho_solve(self.Kmm_cf, self.BwsT)  # K_mm⁻¹ ∫ Bᵀ C (nm × 3P)
            self.a_c = -sla.cho_solve(self.Kmm_cf, fc[n3:])
            self.a_e = -sla.cho_solve(self.Kmm_cf, fe[n3:])
            self.Nc = self.Bws @ self.a_c  # weighted prestress resultants per ω², ω̇
            self.Ne = self.Bws @ self.a_e
            self.Kgc = self.kgeo(self.Nc)
            self.Kge = self.kgeo(self.Ne)
        else:
            self.Kgc = self.Kge = np.zeros((n3, n3))

        # --- dynamic blocks -----------------------------------------------
        nd = {"rigid": 0, "full": nall}.get(self.level, n3)
        self.nd = nd
        self.Md = self.M[:nd, :nd]
        self.Gd = self.G[:nd, :nd]
        self.Cd = self.C[:nd, :nd]
        self.fcd = self.fc[:nd]
        self.fed = self.fe[:nd]
        self.Minv = np.linalg.inv(self.Md) if nd else np.zeros((0, 0))
        self.Minv = 0.5 * (self.Minv + self.Minv.T)
        Kd = np.zeros((nd, nd))
        if nd:
            Kd[:n3, :n3] = self.Kb
            if self.level == "full":
                Kd[n3:, n3:] = self.Kmm
        self.Kd = Kd
        # hub-rate-independent linear stiffness applied by matrix product: the
        # bending stiffness (the prestress enters per ω², ω̇ in _premultiply;
        # the membrane of the full level goes with the von Kármán forces)
        Klin = np.zeros((nd, nd))
        if nd:
            Klin[:n3, :n3] = self.Kb
        self.Klin = Klin
        self.set_damping(float(cfg.doc["damping"]["alpha"]), float(cfg.doc["damping"]["beta"]))
        # premultiplied operators for the right-hand side
        self._premultiply()

    # ---- material law on stacked strains (3P, ...) -> weighted resultants --
    def cw(self, e):
        P = self.P
        shape = (P,) + (1,) * (e.ndim - 1)
        wA = self.wA.reshape(shape)
        ex, ey, g = e[:P], e[P : 2 * P], e[2 * P :]
        nu = self.nu
        return np.concatenate([wA * (ex + nu * ey), wA * (ey + nu * ex), (0.5 * (1.0 - nu)) * wA * g])

    def kgeo(self, Nw):
        """Geometric stiffness ∫ Φ,αᵀ N_αβ Φ,β of weighted resultants Nw (3P)."""
        P = self.P
        nx_, ny_, nxy = Nw[:P, None], Nw[P : 2 * P, None], Nw[2 * P :, None]
        Dx, Dy = self.Dx, self.Dy
        kxy = Dx.T @ (nxy * Dy)
        return Dx.T @ (nx_ * Dx) + Dy.T @ (ny_ * Dy) + kxy + kxy.T

    def set_damping(self, alpha: float, beta: float):
        self.alpha, self.beta = alpha, beta
        self.Cdamp = alpha * self.Md + beta * self.Kd
        self.has_damping = alpha != 0.0 or beta != 0.0
        if hasattr(self, "MiK0"):
            self._premultiply()

    def _premultiply(self):
        Mi = self.Minv
        n3 = self.n3
        nd = self.nd
        self.MiK0 = Mi @ self.Klin
        self.MiC = Mi @ self.Cd
        self.MiG = Mi @ self.Gd
        self.MiD = Mi @ self.Cdamp
        self.Mifc = Mi @ self.fcd
        self.Mife = Mi @ self.fed
        self.MiKgc = np.zeros((nd, nd))
        self.MiKge = np.zeros((nd, nd))
        if self.level == "stiffened":
            self.MiKgc = Mi @ self.Kgc
            self.MiKge = Mi @ self.Kge
        # stiffness per ω² and per ω̇ at the linear levels
        self.MiA2 = self.MiC + self.MiKgc  # ω²
        self.MiA1 = self.MiG + self.MiKge  # ω̇
        self.Mi3 = Mi[:, :n3] if nd else Mi

    # ---- modal tensors of the von Kármán terms (exact, same quadrature) ----
    def tensors(self):
        """Modal form of the membrane terms, for small transverse bases:
        ε_nl = ½ E (q3⊗q3) with E (3P × n3²), E_jk = [w_j,x w_k,x, w_j,y w_k,y,
        w_j,x w_k,y + w_j,y w_k,x]; then, with qq = q3⊗q3,
          in-plane force  ∫BᵀN      = K_mm q_m + Th qq,        Th = ½ Bwsᵀ E,
          transverse      ∫Φ,ᵀN w,  = [(Q4h qq + Hr q_m) as n3×n3] q3,
        Q4h = ½ Eᵀ CW E (n3² × n3²), Hr = Eᵀ Bws (n3² × nm); condensed
        (nonlinear level) q_m = −K_mm⁻¹ Th qq + ω² a_c + ω̇ a_e, so that
          f3 = [(Qn qq) as n3×n3] q3 + (ω² K_gc + ω̇ K_ge) q3,  Qn = Q4h − Hr K_mm⁻¹ Th.
        Memory O(n3⁴ + n3² nm); cost per evaluation O(n3⁴)."""
        if hasattr(self, "_tens"):
            return self._tens
        n3, P = self.n3, self.P
        Dx, Dy = self.Dx, self.Dy
        E = np.concatenate(
            [
                np.einsum("pj,pk->pjk", Dx, Dx),
                np.einsum("pj,pk->pjk", Dy, Dy),
                np.einsum("pj,pk->pjk", Dx, Dy) + np.einsum("pj,pk->pjk", Dy, Dx),
            ]
        ).reshape(3 * P, n3 * n3)
        CE = self.cw(E)
        Q4h = 0.5 * (E.T @ CE)
        Hr = E.T @ self.Bws
        Th = 0.5 * (self.BwsT @ E)
        t = {"Q4h": Q4h, "Hr": Hr, "Th": Th}
        t["Qn"] = Q4h - Hr @ sla.cho_solve(self.Kmm_cf, Th)
        self._tens = t
        return t

    def use_tensors(self, kernel: str = "auto") -> bool:
        if kernel == "points" or self.level not in ("nonlinear", "full"):
            return False
        if kernel == "tensor":
            return True
        # multiply-adds per evaluation of the membrane force, both kernels
        n3, nm, P = self.n3, self.nm, self.P
        n2 = n3 * n3
        pts = 6 * P * nm + 4 * P * n3 + 12 * P  # Rm·e and Bws·(…) (or Bws·q_m, Bsᵀ·N), slopes
        ten = n2 * n2 + n2 * n3 + (2 * n2 * nm if self.level == "full" else 0)
        return ten <= pts and n2 * n2 <= 4_000_000  # tensors ≤ 32 MB

    # ---- membrane pieces (columns = states) --------------------------------
    def slopes(self, q3):
        s = self.D3 @ q3
        return s[: self.P], s[self.P :]

    @staticmethod
    def enl(wx, wy):
        return np.concatenate([0.5 * wx * wx, 0.5 * wy * wy, wx * wy])

    @staticmethod
    def bilinear(ax, ay, bx, by):
        return np.concatenate([ax * bx, ay * by, ax * by + ay * bx])

    def f3_of(self, wx, wy, Nw):
        P = self.P
        nx_, ny_, nxy = Nw[:P], Nw[P : 2 * P], Nw[2 * P :]
        return self.D3T @ np.concatenate([nx_ * wx + nxy * wy, ny_ * wy + nxy * wx])

    def condense(self, q3, w, wd):
        """Condensed in-plane solution; returns (wx, wy, e_nl, q_m, Nw)."""
        wx, wy = self.slopes(q3)
        e = self.enl(wx, wy)
        w2 = np.asarray(w) ** 2
        wd = np.asarray(wd)
        if e.ndim == 1:
            qm = -(self.Rm @ e) + w2 * self.a_c + wd * self.a_e
            Nw = self.cw(e) - self.Bws @ (self.Rm @ e) + w2 * self.Nc + wd * self.Ne
        else:
            Re = self.Rm @ e
            qm = -Re + np.outer(self.a_c, w2) + np.outer(self.a_e, wd)
            Nw = self.cw(e) - self.Bws @ Re + np.outer(self.Nc, w2) + np.outer(self.Ne, wd)
        return wx, wy, e, qm, Nw

    # ---- equations of motion ---------------------------------------------
    def accel(self, q, qd, w, wd):
        """q̈ for states q, q̇ of shape (nd,) or (nd, k) and hub rates ω, ω̇
        (scalars or (k,))."""
        w = np.asarray(w, float)
        wd = np.asarray(wd, float)
        w2 = w * w
        if q.ndim == 1:
            outer = lambda v, s: v * s  # noqa: E731
        else:
            outer = np.outer
        a = -(self.MiK0 @ q) - w2 * (self.MiA2 @ q) - wd * (self.MiA1 @ q) - 2.0 * w * (self.MiG @ qd)
        a -= outer(self.Mifc, w2) + outer(self.Mife, wd)
        if self.has_damping:
            a -= self.MiD @ qd
        n3 = self.n3
        if self.level == "nonlinear":
            wx, wy, _, _, Nw = self.condense(q, w, wd)
            a -= self.Minv @ self.f3_of(wx, wy, Nw)
        elif self.level == "full":
            q3, qm = q[:n3], q[n3:]
            wx, wy = self.slopes(q3)
            Nw = self.cw(self.enl(wx, wy)) + self.Bws @ qm
            f = np.concatenate([self.f3_of(wx, wy, Nw), self.BsT @ Nw])
            a -= self.Minv @ f
        return a

    def tangent(self, q, w=0.0, wd=0.0, kernel: str = "points"):
        """Tangent stiffness K_t = −∂(M q̈)/∂q at q (one state), including
        ω² C and ω̇ G (and the prestress at the stiffened level); analytic.
        kernel "points" (quadrature points) or "tensor" (modal tensors)."""
        n3 = self.n3
        K = w * w * self.Cd + wd * self.Gd
        if self.level in ("linear", "stiffened"):
            K = K + self.Kb + (w * w * self.Kgc + wd * self.Kge if self.level == "stiffened" else 0.0)
            return K
        if self.use_tensors(kernel):
            T = self.tensors()
            q3 = q[:n3]
            qq = np.outer(q3, q3).ravel()
            K = K.copy()
            if self.level == "nonlinear":
                Qn = T["Qn"]
                A = (Qn @ qq).reshape(n3, n3)
                K += self.Kb + w * w * self.Kgc + wd * self.Kge + A
                K += 2.0 * np.einsum("ikml,k,l->im", Qn.reshape(n3, n3, n3, n3), q3, q3)
                return K
            Q4h, Hr = T["Q4h"], T["Hr"]
            qm = q[n3:]
            K[:n3, :n3] += self.Kb + (Q4h @ qq + Hr @ qm).reshape(n3, n3)
            K[:n3, :n3] += 2.0 * np.einsum("ikml,k,l->im", Q4h.reshape(n3, n3, n3, n3), q3, q3)
            K3m = np.einsum("ikm,k->im", Hr.reshape(n3, n3, -1), q3)
            K[:n3, n3:] += K3m
            K[n3:, :n3] += K3m.T
            K[n3:, n3:] += self.Kmm
            return K
        q3 = q[:n3]
        Dx, Dy = self.Dx, self.Dy
        if self.level == "nonlinear":
            wx, wy, _, _, Nw = self.condense(q3, w, wd)
        else:
            wx, wy = self.slopes(q3)
            Nw = self.cw(self.enl(wx, wy)) + self.Bws @ q[n3:]
        Gnl = np.vstack([wx[:, None] * Dx, wy[:, None] * Dy, wx[:, None] * Dy + wy[:, None] * Dx])  # dε_nl/dq3
        Y = self.BwsT @ Gnl  # nm × n3
        K33 = self.Kb + self.kgeo(Nw) + Gnl.T @ self.cw(Gnl)
        K = K.copy()
        if self.level == "nonlinear":
            K += K33 - Y.T @ sla.cho_solve(self.Kmm_cf, Y)
        else:
            K[:n3, :n3] += K33
            K[:n3, n3:] += Y.T
            K[n3:, :n3] += Y
            K[n3:, n3:] += self.Kmm
        return K

    def equilibrium(self, W: float):
        """Static equilibrium at hub speed W (ω̇ = 0), Newton with the
        analytic tangent."""
        nd = self.nd
        q = np.zeros(nd)
        if nd == 0:
            return q
        zero = np.zeros(nd)
        for _ in range(50):
            F = self.Md @ self.accel(q, zero, W, 0.0)
            dq = np.linalg.solve(self.tangent(q, W, 0.0), F)
            q = q + dq
            if np.max(np.abs(dq)) < 1e-14 * self.cfg.h:
                break
        return q

    def frequencies(self, W: float) -> dict:
        """Frequencies (rad/s) of the model linearised about the static
        equilibrium at hub speed W; negative = unstable (sign(λ)·√|λ|)."""
        nd = self.nd
        out = {"omega": W, "frequencies": [], "squared": [], "labels": []}
        if nd == 0:
            return out
        if self.level in ("linear", "stiffened"):
            K = self.tangent(np.zeros(nd), W, 0.0)
        else:
            K = self.tangent(self.equilibrium(W), W, 0.0)
        K = 0.5 * (K + K.T)
        Gy = 2.0 * W * self.Gd
        M = self.Md
        labels = self.labels()
        mnorm = np.max(np.abs(M))
        if np.max(np.abs(Gy)) <= 1e-14 * mnorm * math.sqrt(np.max(np.abs(K)) / mnorm):
            lam, V = sla.eigh(K, M)
            for i in np.argsort(lam):
                out["squared"].append(float(lam[i]))
                out["labels"].append(labels[int(np.argmax(V[:, i] ** 2 * np.diag(M)))])
        else:
            L = np.linalg.cholesky(M)
            Li = sla.solve_triangular(L, np.eye(nd), lower=True)
            Kt = Li @ K @ Li.T
            Kt = 0.5 * (Kt + Kt.T)
            Gt = Li @ Gy @ Li.T
            Gt = 0.5 * (Gt - Gt.T)
            lk, Vk = np.linalg.eigh(Kt)
            if lk.min() > 0.0:
                Kh = (Vk * np.sqrt(lk)) @ Vk.T
                A = np.block([[np.zeros((nd, nd)), Kh], [-Kh, -Gt]])  # real skew: iA Hermitian
                ev = np.linalg.eigvalsh(1j * A)
                sq = sorted(v * v for v in ev if v > 0.0)
                sq = (sq + [0.0] * nd)[:nd]
            else:
                Mi = self.Minv
                S = np.block([[np.zeros((nd, nd)), np.eye(nd)], [-Mi @ K, -Mi @ Gy]])
                ev = np.linalg.eigvals(S)
                scale = max(np.max(np.abs(ev)), 1e-300)
                osc = [c.imag for c in ev if abs(c.imag) > 1e-9 * scale and c.imag > 0]
                real = sorted((c.real for c in ev if abs(c.imag) <= 1e-9 * scale), reverse=True)
                real = real[: len(real) // 2]
                sq = [w_ * w_ for w_ in osc] + [-r * r for r in real]
            for i, lam in enumerate(sorted(sq)):
                out["squared"].append(float(lam))
                out["labels"].append(f"mode {i + 1}")
        out["frequencies"] = [math.copysign(math.sqrt(abs(s)), s) for s in out["squared"]]
        return out

    def labels(self):
        lab = [f"w3{s}" for s in self.labels3]
        if self.level == "full":
            lab += [f"w1{s}" for s in self.labels1] + [f"w2{s}" for s in self.labels2]
        return lab[: self.nd]

    # ---- outputs (rows = time samples) ----------------------------------------
    def _all_fields(self, Q, QD, w, wd):
        """All-field q, q̇, q̈ (nall, k) for states (nd, k)."""
        n3, nall, k = self.n3, self.nall, Q.shape[1]
        QA = np.zeros((nall, k))
        QDA = np.zeros((nall, k))
        QDDA = np.zeros((nall, k))
        if self.nd == 0:
            return QA, QDA, QDDA
        QDD = self.accel(Q, QD, w, wd)
        QA[: self.nd], QDA[: self.nd], QDDA[: self.nd] = Q, QD, QDD
        if self.level in ("stiffened", "nonlinear"):
            if self.level == "stiffened":
                QA[n3:] = np.outer(self.a_c, w * w) + np.outer(self.a_e, wd)
            else:
                wx, wy, _, qm, _ = self.condense(Q, w, wd)
                QA[n3:] = qm
                ux, uy = self.slopes(QD)
                QDA[n3:] = -(self.Rm @ self.bilinear(wx, wy, ux, uy))
                ax, ay = self.slopes(QDD)
                QDDA[n3:] = -(self.Rm @ (self.bilinear(ux, uy, ux, uy) + self.bilinear(wx, wy, ax, ay)))
            QDA[n3:] += np.outer(self.a_c, 2.0 * w * wd)  # d/dt (ω² a_c + ω̇ a_e), ω̈ dropped
            QDDA[n3:] += np.outer(self.a_c, 2.0 * wd * wd)
        return QA, QDA, QDDA

    def torque(self, Q, QD, w, wd):
        """(τ, H, J) per column."""
        QA, QDA, QDDA = self._all_fields(Q, QD, w, wd)
        CQ = self.C @ QA
        J = self.J0 - 2.0 * (self.fc @ QA) - np.sum(QA * CQ, axis=0)
        Jd = -2.0 * (self.fc @ QDA + np.sum(CQ * QDA, axis=0))
        c = self.fe[:, None] + self.G @ QA
        H = np.sum(c * QDA, axis=0) + w * J
        tau = wd * J + w * Jd + np.sum(c * QDDA, axis=0)
        return tau, H, J

    def energies(self, Q, QD, w, wd):
        """(T2, U_b + U_m, Jacobi integral) per column."""
        k = Q.shape[1]
        if self.nd == 0:
            z = np.zeros(k)
            return z, z, z
        n3 = self.n3
        Q3 = Q[:n3]
        T2 = 0.5 * np.sum(QD * (self.Md @ QD), axis=0)
        Ub = 0.5 * np.sum(Q3 * (self.Kb @ Q3), axis=0)
        QA = np.zeros((self.nall, k))
        QA[: self.nd] = Q
        w2 = w * w
        if self.level == "linear":
            Um = np.zeros(k)
        elif self.level == "stiffened":
            QM = np.outer(self.a_c, w2) + np.outer(self.a_e, wd)
            QA[n3:] = QM
            Um = 0.5 * np.sum(QM * (self.Kmm @ QM), axis=0)
            Um += 0.5 * np.sum(Q3 * (self.Kgc @ Q3), axis=0) * w2 + 0.5 * np.sum(Q3 * (self.Kge @ Q3), axis=0) * wd
        else:
            wx, wy = self.slopes(Q3)
            e = self.enl(wx, wy)
            if self.level == "nonlinear":
                QA[n3:] = self.condense(Q3, w, wd)[3]
            e = e + self.Bs @ QA[n3:]
            Um = 0.5 * np.sum(self.cw(e) * e, axis=0)
        if self.level == "full":
            quad = 0.5 * np.sum(QA * (self.C @ QA), axis=0)
        else:
            quad = 0.5 * np.sum(Q3 * (self.C[:n3, :n3] @ Q3), axis=0)
        strain = Ub + Um
        jac = T2 + strain + w2 * (self.fc @ QA + quad)
        return T2, strain, jac

    def outputs(self, q, qd, w, wd) -> dict:
        """Outputs for rows: q, qd of shape (k, nd), w, wd of shape (k,)."""
        w = np.atleast_1d(np.asarray(w, float))
        wd = np.atleast_1d(np.asarray(wd, float))
        Q = np.asarray(q, float).reshape(len(w), self.nd).T
        QD = np.asarray(qd, float).reshape(len(w), self.nd).T
        tau, H, J = self.torque(Q, QD, w, wd)
        if self.nd == 0:
            jeff = np.full_like(w, self.J0)
        else:
            dw = np.maximum(np.abs(wd), 1.0)
            t = [self.torque(Q, QD, w, wd + m * dw)[0] for m in (2.0, 1.0, -1.0, -2.0)]
            jeff = (-t[0] + 8.0 * t[1] - 8.0 * t[2] + t[3]) / (12.0 * dw)
        T2, strain, jacobi = self.energies(Q, QD, w, wd)
        wp = self.probe @ Q[: self.n3] if self.nd else np.zeros_like(w)
        return {
            "w_probe": wp,
            "tau_hub": tau,
            "J_eff": jeff,
            "tau_state": tau - jeff * wd,
            "energy.kinetic": T2,
            "energy.strain": strain,
            "energy.jacobi": jacobi,
            "angular_momentum": H,
            "J_axis": J,
        }


# --------------------------------------------------------------------------
# Right-hand side, Jacobian, simulation
# --------------------------------------------------------------------------

_MODEL_CACHE: dict = {}


def get_model(cfg, quad_factor: int = 1) -> Model:
    cfg = load_config(cfg)
    key = (cfg.canonical(), quad_factor)
    if key not in _MODEL_CACHE:
        _MODEL_CACHE.clear()  # keep one model (memory)
        _MODEL_CACHE[key] = Model(cfg, quad_factor)
    return _MODEL_CACHE[key]


SMALL_ND = 40  # below: one product with the outer product c ⊗ y (fewest Python
# operations); above: block products (fewer multiply-adds)


def _linear_part(m: Model, with_kmm: bool = False):
    """lin(y, ω, ω̇) -> the part of f = [q̇; q̈] linear in y = [q; q̇] plus the
    body loads:
        q̈_lin = −M⁻¹[(K0 + ω² A2 + ω̇ A1) q + (2ω G + C_d) q̇ + ω² f_c + ω̇ f_e]
    (A2 = C (+ K_gc), A1 = G (+ K_ge) at the condensed levels).
    with_kmm: include the linear membrane stiffness (full level, tensor kernel).
    Small systems: f_lin = Zy @ (c ⊗ y) + Zb @ c with c = (1, ω², ω̇, ω), one
    product; large ones: q̈_lin = Zq @ [q; ω² q; ω̇ q] + Zv @ [ω q̇ (; q̇)] + …"""
    nd, n3 = m.nd, m.n3
    K0 = m.MiK0.copy()
    if with_kmm:
        K0[:, n3:nd] += m.Minv[:, n3:] @ m.Kmm
    A2, A1 = m.MiA2.copy(), m.MiA1.copy()
    if m.level == "nonlinear":  # the prestress is linear in q3: matrices
        A2 += m.Minv @ m.Kgc
        A1 += m.Minv @ m.Kge
    gc, ge = -m.Mifc, -m.Mife
    cat = np.concatenate
    if nd <= SMALL_ND:
        Z = np.zeros((2 * nd, 4, 2 * nd))  # rows × coefficient × [q; q̇]
        Z[:nd, 0, nd:] = np.eye(nd)
        Z[nd:, 0, :nd] = -K0
        if m.has_damping:
            Z[nd:, 0, nd:] = -m.MiD
        Z[nd:, 1, :nd] = -A2
        Z[nd:, 2, :nd] = -A1
        Z[nd:, 3, nd:] = -2.0 * m.MiG
        Zy = np.ascontiguousarray(Z.reshape(2 * nd, 8 * nd))
        Zb = np.zeros((2 * nd, 4))
        Zb[nd:, 1] = gc
        Zb[nd:, 2] = ge
        mult = np.multiply.outer

        def lin(y, w, wd):
            c = np.array((1.0, w * w, wd, w))
            return Zy @ mult(c, y).ravel() + Zb @ c

        return lin, (Zy, Zb)
    Zq = -np.ascontiguousarray(np.hstack([K0, A2, A1]))
    damped = m.has_damping
    Zv = -np.ascontiguousarray(np.hstack([2.0 * m.MiG, m.MiD]) if damped else 2.0 * m.MiG)

    def lin(y, w, wd):
        q, v = y[:nd], y[nd:]
        w2 = w * w
        a = Zq @ cat((q, w2 * q, wd * q)) + Zv @ (cat((w * v, v)) if damped else w * v)
        a += w2 * gc
        a += wd * ge
        return cat((v, a))

    return lin, None


def make_rhs(cfg, scene=None, model: Model | None = None, kernel: str = "auto"):
    """f(t, y), y = [q; q̇], for scipy.integrate.solve_ivp under the scene's
    hub motion (default: the paper's scene). Linear parts: precomputed
    matrices (_linear_part). Membrane forces: kernel "points" evaluates them
    at the quadrature points (matrix products over precomputed basis tables);
    "tensor" uses the exact modal tensors of Model.tensors() (same numbers to
    round-off, much faster for small transverse bases); "auto" picks the
    kernel with fewer multiply-adds per evaluation (Model.use_tensors)."""
    m = model or get_model(cfg)
    hub = make_hub(load_scene(scene))
    nd, n3, level = m.nd, m.n3, m.level
    if nd == 0:
        return lambda t, y: np.zeros(0)
    tens = m.use_tensors(kernel)
    lin, small = _linear_part(m, with_kmm=(tens and level == "full"))
    cat = np.concatenate
    mult = np.multiply.outer

    if level in ("linear", "stiffened"):
        if small is not None:  # inlined: the default configuration's hot path
            Zy, Zb = small

            def rhs(t, y):
                w, wd = hub(t)
                c = np.array((1.0, w * w, wd, w))
                return Zy @ mult(c, y).ravel() + Zb @ c

            return rhs

        def rhs(t, y):
            return lin(y, *hub(t))

        return rhs

    # membrane forces enter q̈ through −M⁻¹
    Mi3 = -np.ascontiguousarray(m.Minv[:, :n3])
    Mim = -np.ascontiguousarray(m.Minv[:, n3:])

    if tens:
        T = m.tensors()
        if level == "nonlinear":
            Qn = T["Qn"]

            def rhs(t, y):
                f = lin(y, *hub(t))
                q = y[:n3]
                f[nd:] += Mi3 @ ((Qn @ mult(q, q).ravel()).reshape(n3, n3) @ q)
                return f

            return rhs
        Q4h, Hr, Th = T["Q4h"], T["Hr"], T["Th"]

        def rhs(t, y):
            f = lin(y, *hub(t))
            q = y[:n3]
            qq = mult(q, q).ravel()
            f[nd:] += Mi3 @ ((Q4h @ qq + Hr @ y[n3:nd]).reshape(n3, n3) @ q) + Mim @ (Th @ qq)
            return f

        return rhs

    D3, D3T, Bws, P = m.D3, m.D3T, m.Bws, m.P
    cw, enl = m.cw, m.enl
    if level == "nonlinear":
        Rm = m.Rm

        def rhs(t, y):
            f = lin(y, *hub(t))
            s = D3 @ y[:n3]
            wx, wy = s[:P], s[P:]
            e = enl(wx, wy)
            Nw = cw(e) - Bws @ (Rm @ e)  # the prestress ω² Nc + ω̇ Ne is in lin() (K_gc, K_ge)
            nx_, ny_, nxy = Nw[:P], Nw[P : 2 * P], Nw[2 * P :]
            f[nd:] += Mi3 @ (D3T @ cat((nx_ * wx + nxy * wy, ny_ * wy + nxy * wx)))
            return f

        return rhs

    BsT = m.BsT

    def rhs(t, y):
        f = lin(y, *hub(t))
        s = D3 @ y[:n3]
        wx, wy = s[:P], s[P:]
        Nw = cw(enl(wx, wy)) + Bws @ y[n3:nd]
        nx_, ny_, nxy = Nw[:P], Nw[P : 2 * P], Nw[2 * P :]
        f[nd:] += Mi3 @ (D3T @ cat((nx_ * wx + nxy * wy, ny_ * wy + nxy * wx))) + Mim @ (BsT @ Nw)
        return f

    return rhs


def make_jac(cfg, scene=None, model: Model | None = None, kernel: str = "auto"):
    """∂f/∂y (2nd × 2nd, dense, analytic) for Radau/BDF/LSODA."""
    m = model or get_model(cfg)
    hub = make_hub(load_scene(scene))
    nd = m.nd
    Mi = m.Minv
    I = np.eye(nd)

    def jac(t, y):
        w, wd = hub(t)
        K = m.tangent(y[:nd], w, wd, kernel)
        Jm = np.zeros((2 * nd, 2 * nd))
        Jm[:nd, nd:] = I
        Jm[nd:, :nd] = -(Mi @ K)
        Jm[nd:, nd:] = -(2.0 * w) * m.MiG - (m.MiD if m.has_damping else 0.0)
        return Jm

    return jac


CSV_SCALARS = ["w_probe", "tau_hub", "J_eff", "tau_state", "energy.kinetic", "energy.strain", "energy.jacobi", "angular_momentum", "J_axis"]


def simulate(cfg, scene=None, method: str = "DOP853", rtol: float = 1e-8, atol: float = 1e-12, t_eval=None, model: Model | None = None, kernel: str = "auto", **ivp_kw):
    """Run a scene; returns (header, rows (k × columns), info). Rows as the
    CSV of `plate simulate`: t, omega, omega_dot, q[1..n], qd[1..n], outputs.
    t_eval default: 0, dt_out, ..., t_end of the scene."""
    cfg = load_config(cfg)
    scene = load_scene(scene)
    m = model or get_model(cfg)
    nd = m.nd
    t_end, dt = float(scene["t_end"]), float(scene["dt_out"])
    if t_eval is None:
        n_out = int(round(t_end / dt))
        t_eval = np.arange(n_out + 1) * dt
        t_eval[-1] = min(t_eval[-1], t_end)
    t_eval = np.asarray(t_eval, float)
    y0 = np.zeros(2 * nd)
    ini = cfg.doc["initial"]
    if ini["q"]:
        y0[:nd] = ini["q"]
    if ini["qd"]:
        y0[nd:] = ini["qd"]
    hub = make_hub(scene)
    canon = {k.upper(): k for k in ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA")}
    if isinstance(method, str):
        if method.upper() not in canon:
            raise ValueError(f"method {method!r}: not one of {', '.join(canon.values())}")
        method = canon[method.upper()]
    t0 = time.perf_counter()
    info = {"nfev": 0, "njev": 0, "status": 0}
    if nd == 0:
        Y = np.zeros((0, len(t_eval)))
    else:
        kw = dict(ivp_kw)
        if method in ("Radau", "BDF", "LSODA") and "jac" not in kw:
            kw["jac"] = make_jac(cfg, scene, m, kernel)
        sol = solve_ivp(make_rhs(cfg, scene, m, kernel), (0.0, float(t_eval[-1])), y0, method=method, t_eval=t_eval, rtol=rtol, atol=atol, **kw)
        if sol.status != 0:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        Y = sol.y
        info.update(nfev=int(sol.nfev), njev=int(sol.njev), nlu=int(sol.nlu), status=sol.status)
    info["wall_integrate"] = time.perf_counter() - t0
    W = np.array([hub(t) for t in t_eval]).reshape(len(t_eval), 2)
    o = m.outputs(Y[:nd].T, Y[nd:].T, W[:, 0], W[:, 1])
    header = ["t", "omega", "omega_dot"] + [f"q[{i}]" for i in range(1, nd + 1)] + [f"qd[{i}]" for i in range(1, nd + 1)] + CSV_SCALARS
    rows = np.column_stack([t_eval, W, Y.T] + [o[k] for k in CSV_SCALARS])
    info["wall_total"] = time.perf_counter() - t0
    return header, rows, info


def frequencies(cfg, omega: float = 0.0) -> dict:
    return get_model(cfg).frequencies(float(omega))


def write_csv(path, header, rows):
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(f"{v:.12e}" for v in r) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="pyplate", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("simulate", help="run a scene, write the CSV of `plate simulate`")
    s.add_argument("--config")
    s.add_argument("--scene")
    s.add_argument("--out", required=True)
    s.add_argument("--method", default="DOP853", help="solve_ivp method: DOP853, RK45, Radau, BDF, LSODA")
    s.add_argument("--rtol", type=float, default=None, help="default: config solver.rtol")
    s.add_argument("--atol", type=float, default=None, help="default: config solver.atol, else 5e-11 × plate.h")
    s.add_argument("--kernel", default="auto", choices=["auto", "points", "tensor"], help="membrane-force evaluation (see make_rhs)")
    mo = sub.add_parser("modes", help="linearised frequencies (rad/s) as JSON")
    mo.add_argument("--config")
    mo.add_argument("--omega", type=float, default=0.0)
    args = ap.parse_args(argv)
    try:
        cfg = load_config(args.config)
    except (ConfigError, OSError, ValueError) as e:
        print(f"pyplate: {e}", file=sys.stderr)
        return 2
    if args.cmd == "modes":
        print(json.dumps(frequencies(cfg, args.omega), indent=2))
        return 0
    rtol = args.rtol if args.rtol is not None else float(cfg.doc["solver"]["rtol"])
    atol = args.atol if args.atol is not None else default_atol(cfg)
    t0 = time.perf_counter()
    m = get_model(cfg)
    t_asm = time.perf_counter() - t0
    try:
        header, rows, info = simulate(cfg, args.scene, args.method, rtol, atol, model=m, kernel=args.kernel)
    except (ValueError, KeyError, OSError, RuntimeError) as e:
        print(f"pyplate: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    write_csv(args.out, header, rows)
    print(
        f"pyplate simulate: {m.nd} dofs, level {m.level}, {args.method}, assembly {t_asm:.3f} s, "
        f"integration {info['wall_integrate']:.3f} s, total {time.perf_counter() - t0:.3f} s, "
        f"{info['nfev']} rhs evaluations, {info['njev']} jacobians",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

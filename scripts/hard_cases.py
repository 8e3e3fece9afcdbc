#!/usr/bin/env python3
"""Hard cases of the rotating-plate FMU, driven as a user would drive it
(issue 8): fmpy's low-level FMU2Slave / FMU2Model API, ``fmpy.simulate_fmu``
and ``plate modes | campbell | simulate``.

Every case is a function ``case_<name>(ctx) -> dict`` that runs something,
computes a figure and compares it with a criterion that fails when the
behaviour is wrong. The returned dict has ``name, title, what, criterion,
figure, passed, wall_s`` and ``data`` (every number behind the figure and the
plot). ``tests/python/test_hard_cases.py`` runs a subset and asserts
``passed`` together with the figures it rests on.

    .venv/bin/python scripts/hard_cases.py            # every case + the Model Exchange table
    .venv/bin/python scripts/hard_cases.py --quick    # the CI subset, shorter runs
    .venv/bin/python scripts/hard_cases.py --cases resonance,geometry --out-dir /tmp/hc

Writes ``<out-dir>/hard_cases.md`` (default docs/), PNG plots and
``hard_cases.json`` (every figure) in ``<out-dir>/hard_cases/``.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests" / "python"))

import fmpy  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Model, fmi2Terminated  # noqa: E402

from fmu_util import MODEL_IDENTIFIER, OK, DISCARD, ERROR, STATUS_NAMES, Instance, pack_fmu, status_of  # noqa: E402


def plate_bin() -> Path:
    """The `plate` binary: $PLATE_BIN or target/release/plate."""
    return Path(os.environ.get("PLATE_BIN", ROOT / "target" / "release" / "plate"))


# --------------------------------------------------------------------------- context


class Ctx:
    """Packed FMUs by configuration, `plate` calls, quick flag."""

    def __init__(self, work: Path, quick: bool, plate: Path | None = None):
        self.work = Path(work)
        self.quick = quick
        self.plate = Path(plate) if plate else plate_bin()
        self._fmus: dict[str, object] = {}

    def fmu(self, config: dict | None):
        key = json.dumps(config, sort_keys=True)
        if key not in self._fmus:
            self._fmus[key] = pack_fmu(self.plate, config, self.work, f"fmu{len(self._fmus)}")
        return self._fmus[key]

    def cfg_file(self, config) -> Path:
        p = self.work / f"cfg{abs(hash(json.dumps(config, sort_keys=True)))}.json"
        p.write_text(json.dumps(config))
        return p

    def run_plate(self, *args, config=None, timeout=600) -> subprocess.CompletedProcess:
        cmd = [str(self.plate), *map(str, args)]
        if config is not None:
            cmd[2:2] = ["--config", str(self.cfg_file(config))]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)

    def modes(self, config, omega: float = 0.0) -> dict:
        r = self.run_plate("modes", "--omega", repr(float(omega)), config=config)
        if r.returncode != 0:
            raise RuntimeError(f"plate modes failed ({r.returncode}): {r.stderr}")
        return json.loads(r.stdout)


def omega_1(ctx, config) -> float:
    return ctx.modes(config)["frequencies"][0]


def _xml_start(fmu, name) -> float:
    for v in fmu.md.modelVariables:
        if v.name == name:
            return float(v.start)
    raise KeyError(name)


def _init(inst: Instance, start_values: dict | None = None, tol: float | None = None):
    s = inst.slave
    if tol is None:
        s.setupExperiment(startTime=0.0)
    else:
        s.setupExperiment(tolerance=tol, startTime=0.0)
    s.enterInitializationMode()
    if start_values:
        s.setReal([inst.vr[k] for k in start_values], [float(v) for v in start_values.values()])
    s.exitInitializationMode()
    inst.t = 0.0


def _first_line(text: str) -> str:
    for line in text.splitlines():
        if line.strip():
            return line.strip()
    return ""


def _msgs(inst: Instance, mark: int = 0, min_status: int = DISCARD) -> list[str]:
    return [f"[{STATUS_NAMES[s]}] {m}" for _, s, _, m in inst.rec.since(mark) if s >= min_status]


def _rel(a, b) -> float:
    return abs(a - b) / abs(b)


# --------------------------------------------------------------------------- subprocess worker

def _worker_simulate(args: dict) -> dict:
    """fmpy.simulate_fmu on one FMU (run in a child process with a timeout)."""
    t0 = time.perf_counter()
    try:
        res = fmpy.simulate_fmu(args["fmu"], **args["kwargs"])
        out = {"returned": True, "rows": int(len(res)), "t_last": float(res["time"][-1])}
    except Exception as e:  # noqa: BLE001 - what the user sees is the point
        out = {"returned": False, "exception": f"{type(e).__name__}: {e}"}
    out["wall_s"] = time.perf_counter() - t0
    return out


def in_child(kind: str, args: dict, timeout: float) -> dict:
    """Run worker `kind` in a fresh Python; a hang is reported as a timeout."""
    t0 = time.perf_counter()
    try:
        r = subprocess.run([sys.executable, __file__, "--worker", kind, json.dumps(args)], capture_output=True,
                           text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"returned": False, "timeout": True, "exception": f"no answer within {timeout} s", "wall_s": timeout}
    lines = r.stdout.strip().splitlines()
    try:
        out = json.loads(lines[-1])
    except (IndexError, ValueError):
        return {"returned": False, "exception": f"worker failed ({r.returncode}): {r.stderr[-2000:]}",
                "wall_s": time.perf_counter() - t0}
    out["log"] = [ln for ln in lines[:-1] if ln.strip()]
    out["process_wall_s"] = time.perf_counter() - t0
    return out


# --------------------------------------------------------------------------- supercritical spin

def growth_rate_3pt(t, q, i: int, k: int) -> float:
    """σ from q(t) = A e^{σt} + B e^{−σt}: q(t+Δ) + q(t−Δ) = 2 cosh(σΔ) q(t) (Δ = k samples)."""
    dt = t[i + k] - t[i]
    return math.acosh((q[i + k] + q[i - k]) / (2.0 * q[i])) / dt


def supercritical(ctx, config: dict, omega: float, q0: float = 1e-3, h: float = 1e-3, t_max: float = 5.0):
    """Spin at `omega` from q[1] = q0 through FMU2Slave until the step is refused."""
    fmu = ctx.fmu(config)
    ts, q1 = [0.0], [q0]
    with Instance(fmu, "super") as inst:
        _init(inst, {"q_start[1]": q0})
        inst.set_inputs(omega, 0.0)
        vr_q1 = inst.vr["q[1]"]
        k = 0
        status = OK
        while k * h < t_max:
            mark = inst.rec.mark()
            status = status_of(lambda: inst.slave.doStep(k * h, h))
            if status != OK:
                break
            k += 1
            ts.append(k * h)
            q1.append(inst.slave.getReal([vr_q1])[0])
        discard_log = _msgs(inst, mark)
        terminated = inst.slave.getBooleanStatus(fmi2Terminated) if status == DISCARD else False
        last_time = inst.time()
        mark = inst.rec.mark()
        get_status = status_of(lambda: inst.slave.getReal([inst.vr["tau_hub"]]))
        get_log = _msgs(inst, mark)
    return dict(status=status, t=np.array(ts), q1=np.array(q1), discard_log=discard_log, terminated=terminated,
                last_time=last_time, get_status=get_status, get_log=get_log)


def _supercritical_case(ctx, name, title, config, omega, sigma_modes, extra_what=""):
    t0 = time.perf_counter()
    # from 1 nm: q[1] is not the unstable eigenvector, and the stable modes it
    # also excites must be negligible by the time the rate is measured
    q0 = 1e-9
    h = min(1e-3, 0.02 / sigma_modes)  # ~1000 steps from 1 nm to the 1 m bound
    r = supercritical(ctx, config, omega, q0, h)
    t, q = r["t"], r["q1"]
    # three-point rate where q1 passes 0.2 m (20 e-foldings from the start)
    i = int(np.argmax(np.abs(q) > 0.2))
    kk = max(1, min(i - 1, len(q) - 1 - i, 20))
    sigma = growth_rate_3pt(t, q, i, kk)
    err = _rel(sigma, sigma_modes)
    # the discard names the value beyond the bound; the last accepted state is within it
    msg = " ".join(r["discard_log"])
    mm = re.search(r"q\[1\][^=]*= (\S+) is beyond the model's bound ([0-9.eE+-]+)", msg)
    beyond, bound = (float(mm.group(1)), float(mm.group(2))) if mm else (float("nan"), float("nan"))
    sim = in_child("simulate", {"fmu": str(ctx.fmu(config).path), "kwargs": dict(
        fmi_type="CoSimulation", stop_time=10.0, output_interval=h,
        start_values={"omega": omega, "q_start[1]": q0}, output=["q[1]", "tau_hub"])}, timeout=120)
    ok_rate = err < 1e-6
    ok_discard = (r["status"] == DISCARD and r["terminated"] and r["get_status"] == ERROR
                  and abs(q[-1]) <= bound < abs(beyond) and abs(r["last_time"] - t[-1]) < 1e-12)
    ok_fmpy = (not sim.get("timeout")) and sim["wall_s"] < 10.0 and not sim.get("returned", False)
    fig = (f"σ = {sigma:.9e} 1/s vs plate modes {sigma_modes:.9e} 1/s (rel {err:.1e}); discard after t = "
           f"{r['last_time']:.5f} s (q[1] = {q[-1]:.3f} m, next {beyond:.3f} m > bound {bound:.4f} m), fmi2Terminated = {r['terminated']}, "
           f"GetReal → {STATUS_NAMES[r['get_status']]}; simulate_fmu {'raised' if not sim.get('returned') else 'returned'}"
           f" after {sim['wall_s']:.2f} s")
    return dict(
        name=name, title=title,
        what=(f"{json.dumps(config)}, q[1](0) = {q0} m, omega = {omega:.6g} rad/s held, doStep h = {h} s through "
              f"FMU2Slave until refused; then fmpy.simulate_fmu (CoSimulation, stop 10 s) in a child process. "
              + extra_what),
        criterion=("growth rate of q[1] (three-point cosh formula) within 1e-6 of √(−ω²) of `plate modes --omega`; "
                   "the step that takes q[1] beyond its bound (a/max|φ₁| ≈ 1 m) is a terminating fmi2Discard naming "
                   "the bound (last accepted |q[1]| within it), "
                   "fmi2Terminated = true, GetReal fmi2Error; simulate_fmu raises within 10 s"),
        figure=fig, passed=bool(ok_rate and ok_discard and ok_fmpy), wall_s=time.perf_counter() - t0,
        log=r["discard_log"][:2] + r["get_log"][:1] + [f"simulate_fmu: {sim.get('exception', 'returned')}"]
        + [ln for ln in sim.get("log", []) if "Discard" in ln or "bound" in ln][:1],
        data=dict(sigma=sigma, sigma_modes=sigma_modes, rel_err=err, t_discard=r["last_time"], bound=bound,
                  beyond=beyond, q1_last=float(q[-1]),
                  terminated=bool(r["terminated"]), get_status=STATUS_NAMES[r["get_status"]],
                  simulate=dict((k, v) for k, v in sim.items() if k != "log"),
                  plot=dict(t=t[::5].tolist(), q1=q[::5].tolist())),
        plot=("semilogy", "t (s)", "|q[1]| (m)"),
    )


def case_supercritical_linear(ctx):
    cfg = {"level": "linear"}
    w1 = omega_1(ctx, cfg)
    omega = 1.5 * w1
    m = ctx.modes(cfg, omega)
    sigma = math.sqrt(-m["squared"][0])
    return _supercritical_case(ctx, "supercritical_linear", "Supercritical spin, level linear (1.5 ω₁(0))", cfg,
                               omega, sigma)


def divergence_speed(ctx, config, omega_max: float, points: int = 401) -> float:
    """Lowest hub speed where the lowest ω² crosses 0, from `plate campbell` (linear in Ω²)."""
    r = ctx.run_plate("campbell", "--omega-max", omega_max, "--points", points, "--modes", 1, config=config)
    if r.returncode != 0:
        raise RuntimeError(r.stderr)
    lines = r.stdout.strip().splitlines()
    head = lines[0].split(",")
    iw, isq = head.index("hub_speed_rad_s"), head.index("squared_frequency_rad2_s2")
    rows = []
    for ln in lines[1:]:
        # the label column is quoted and holds a comma: split from both ends
        parts = ln.split(",")
        rows.append((float(parts[iw]), float(parts[isq - len(head)])))
    for (w0, s0), (w1, s1) in zip(rows, rows[1:]):
        if s0 > 0 >= s1:
            x = w0 * w0 + (w1 * w1 - w0 * w0) * s0 / (s0 - s1)
            return math.sqrt(x)
    return float("nan")


def case_supercritical_stiffened(ctx):
    cfg = {}
    w1 = omega_1(ctx, cfg)
    wc = divergence_speed(ctx, cfg, 1.2 * w1)
    omega = 0.9 * w1
    sigma = math.sqrt(-ctx.modes(cfg, omega)["squared"][0])
    out = _supercritical_case(
        ctx, "supercritical_stiffened", "Supercritical spin, level stiffened (0.9 ω₁(0), below ω₁(0))", cfg, omega,
        sigma, extra_what=f"`plate campbell` puts the divergence at Ω = {wc:.2f} rad/s = {wc / w1:.4f} ω₁(0): the "
                          "held in-plane edges make the centrifugal prestress compressive near them, a softening.")
    out["data"]["divergence_speed"] = wc
    out["data"]["omega_1"] = w1
    out["figure"] = f"divergence at {wc / w1:.4f} ω₁(0) (`plate campbell`); " + out["figure"]
    out["passed"] = bool(out["passed"] and wc < omega < w1)
    return out


def case_supercritical_nonlinear(ctx):
    t0 = time.perf_counter()
    cfg = {"level": "nonlinear"}
    fmu = ctx.fmu(cfg)
    w1 = omega_1(ctx, cfg)
    omega, q0, h = 1.5 * w1, 1e-3, 1e-3
    t_end = 0.1 if ctx.quick else 0.5
    names = ["q[1]", "energy.jacobi", "energy.kinetic"]
    rows, status = [], OK
    with Instance(fmu, "nl") as inst:
        _init(inst, {"q_start[1]": q0})
        inst.set_inputs(omega, 0.0)
        vrs = [inst.vr[n] for n in names]
        rows.append(inst.slave.getReal(vrs))
        for k in range(int(round(t_end / h))):
            status = status_of(lambda: inst.slave.doStep(k * h, h))
            if status != OK:
                break
            rows.append(inst.slave.getReal(vrs))
        log = _msgs(inst)
    a = np.array(rows)
    q1, H, T = a[:, 0], a[:, 1], a[:, 2]
    hp = _xml_start(fmu, "plate.h")
    drift = float(np.max(np.abs(H - H[0])) / np.max(T))
    mean = float(np.mean(q1[len(q1) // 2:]))
    peak = float(np.max(np.abs(q1)))
    ok = status == OK and np.all(np.isfinite(a)) and peak < 5 * hp and mean > 0.1 * peak and drift < 1e-6
    return dict(
        name="supercritical_nonlinear", title="Supercritical spin, level nonlinear (1.5 ω₁(0))",
        what=f"{json.dumps(cfg)}, q[1](0) = {q0} m, omega = {omega:.6g} rad/s, {t_end} s in doSteps of {h} s",
        criterion="every step fmi2OK; bounded: max|q[1]| < 5 h (the linear level reaches its 1 m = 50 h bound); "
                  "buckled branch: the mean of q[1] over the second half > 0.1 max|q[1]| (it oscillates about a "
                  "deflected equilibrium, not about the flat state); max|𝓗 − 𝓗(0)| / max T2 < 1e-6",
        figure=f"max|q[1]| = {peak / hp:.3f} h, mean of the second half {mean / hp:.3f} h, min {np.min(q1) / hp:.3f} "
               f"h, Jacobi drift {drift:.1e} of max T2 ({np.max(T):.3e} J)",
        passed=bool(ok), wall_s=time.perf_counter() - t0, log=log[:2],
        data=dict(max_q1_over_h=peak / hp, mean_q1_over_h=mean / hp, jacobi_drift=drift, status=STATUS_NAMES[status],
                  plot=dict(t=(np.arange(len(q1)) * h).tolist(), q1=q1.tolist())),
        plot=("plot", "t (s)", "q[1] (m)"),
    )


# --------------------------------------------------------------------------- frequency fits

def fit_frequency(t, y, guess: float | None = None) -> float:
    """Angular frequency of the dominant sinusoid of y(t): FFT peak, then a least-squares fit."""
    from scipy.optimize import curve_fit

    y = np.asarray(y) - np.mean(y)
    t = np.asarray(t)
    if guess is None:
        n = len(y)
        spec = np.abs(np.fft.rfft(y * np.hanning(n), 16 * n))
        f = np.fft.rfftfreq(16 * n, t[1] - t[0])
        guess = 2 * math.pi * f[np.argmax(spec[1:]) + 1]
    c = np.cos(guess * t)
    s = np.sin(guess * t)
    A = np.linalg.lstsq(np.c_[c, s, np.ones_like(t)], y, rcond=None)[0]

    def model(tt, w, a, b, c0):
        return a * np.cos(w * tt) + b * np.sin(w * tt) + c0

    p, _ = curve_fit(model, t, y, p0=[guess, A[0], A[1], A[2]], maxfev=20000)
    return float(p[0])


def case_cfff_thin_spun(ctx):
    t0 = time.perf_counter()
    cfg = {"boundary": "cfff", "plate": {"h": 0.001}}
    fmu = ctx.fmu(cfg)
    w1 = omega_1(ctx, cfg)
    W = 3.0 * w1
    wm = ctx.modes(cfg, W)["frequencies"][0]
    T1 = 2 * math.pi / w1
    h = T1 / 100
    n_ramp = 1000  # 10 periods of ω1(0)
    n_hold = 1000 if ctx.quick else 4000
    wd = W / (n_ramp * h)
    ys = []
    with Instance(fmu, "cfff") as inst:
        _init(inst)
        vr_w = inst.vr["w_probe"]
        for k in range(n_ramp + n_hold):
            inst.slave.setReal([inst.vr["omega_dot"]], [wd if k < n_ramp else 0.0])
            inst.slave.doStep(k * h, h)
            if k >= n_ramp:
                ys.append(inst.slave.getReal([vr_w])[0])
        omega_end = inst.get(["omega"])[0]
    t = np.arange(len(ys)) * h
    wf = fit_frequency(t, ys, guess=wm)
    err = _rel(wf, wm)
    return dict(
        name="cfff_thin_spun", title="Thin CFFF (h/a = 1e-3) spun to 3 ω₁(0)",
        what=f"{json.dumps(cfg)} (level stiffened), ω̇ = {wd:.4g} rad/s² for 10 periods of ω₁(0) = {w1:.5g} rad/s "
             f"(to Ω = {omega_end:.5g} rad/s), then {n_hold * h:.3g} s at constant Ω; doStep T₁/100",
        criterion="frequency of w_probe after the ramp (least-squares sinusoid) within 1e-4 of the first frequency "
                  "of `plate modes --omega 3ω₁`",
        figure=f"fitted {wf:.6f} rad/s vs plate modes {wm:.6f} rad/s (rel {err:.1e}); ω₁ rose ×{wm / w1:.3f}",
        passed=bool(err < 1e-4 and abs(omega_end - W) < 1e-9 * W), wall_s=time.perf_counter() - t0, log=[],
        data=dict(omega_1=w1, omega_fit=wf, omega_modes=wm, rel_err=err,
                  plot=dict(t=t[:800].tolist(), w_probe=ys[:800])),
        plot=("plot", "t after the ramp (s)", "w_probe (m)"),
    )


# --------------------------------------------------------------------------- Jacobi drift at A/h = 5

def simulate_csv(ctx, config, scene, outputs) -> tuple[dict, float, subprocess.CompletedProcess]:
    sc = ctx.work / f"scene{abs(hash(json.dumps(scene, sort_keys=True)))}.json"
    sc.write_text(json.dumps(scene))
    out = ctx.work / f"sim{abs(hash(json.dumps([config, scene], sort_keys=True)))}.csv"
    t0 = time.perf_counter()
    r = ctx.run_plate("simulate", "--scene", sc, "--out", out, "--outputs", outputs, config=config, timeout=3600)
    wall = time.perf_counter() - t0
    cols = {}
    if out.exists() and out.stat().st_size > 0:
        with open(out) as f:
            head = f.readline().strip().split(",")
        a = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
        cols = {n: a[:, j] for j, n in enumerate(head)}
    return cols, wall, r


def jacobi_run(ctx, modes, method: str, rtol: float | None, periods: int, omega_nl: float,
               inplane: list | None = None):
    """rtol None: the level's default (1e-10 at the nonlinear level, 1e-8 at full). With `inplane` the level
    is full with those in-plane modes per field."""
    n = modes[0] * modes[1] + (2 * inplane[0] * inplane[1] if inplane else 0)
    level = "full" if inplane else "nonlinear"
    m = {"transverse": modes} | ({"inplane": inplane} if inplane else {})
    cfg = {"level": level, "modes": m, "initial": {"q": [0.1] + [0.0] * (n - 1)}}
    if method != "auto" or rtol is not None:
        cfg["solver"] = {"method": method} | ({} if rtol is None else {"rtol": rtol})
    T = 2 * math.pi / omega_nl
    scene = {"profile": "constant", "omega": 2 * math.pi, "t_end": periods * T, "dt_out": periods * T / 400}
    cols, wall, r = simulate_csv(ctx, cfg, scene, "energy.jacobi")
    if r.returncode != 0:
        return dict(modes=modes, inplane=inplane, level=level, method=method, rtol=rtol, ok=False,
                    error=_first_line(r.stderr), wall_s=wall)
    H = cols["energy.jacobi"]
    drift = float(np.max(np.abs(H - H[0])) / abs(H[0]))
    m = re.search(r"(\d+) rhs evaluations", r.stderr)
    nfev = int(m.group(1)) if m else None
    return dict(modes=modes, inplane=inplane, level=level, method=method, rtol=rtol, periods=periods, ok=True,
                drift=drift, wall_s=wall, nfev=nfev,
                t_end=scene["t_end"], H=H.tolist(), t=cols["t"].tolist())


def _modes_label(r) -> str:
    m = f"{r['modes'][0]}×{r['modes'][1]}"
    return m + (f" full, in-plane {r['inplane'][0]}×{r['inplane'][1]} per field" if r.get("inplane") else "")


def _rtol_label(r) -> str:
    if r["rtol"] is not None:
        return f"rtol {r['rtol']:.0e}"
    return "default rtol 1e-8" if r.get("inplane") else "default rtol 1e-10"


def nonlinear_frequency(ctx, modes) -> float:
    """ω of q[1] at A/h = 5 from a short run (a few periods)."""
    n = modes[0] * modes[1]
    cfg = {"level": "nonlinear", "modes": {"transverse": modes}, "initial": {"q": [0.1] + [0.0] * (n - 1)},
           "solver": {"rtol": 1e-11}}
    cols, _, _ = simulate_csv(ctx, cfg, {"profile": "constant", "omega": 2 * math.pi, "t_end": 0.01,
                                         "dt_out": 1e-6}, "q")
    return fit_frequency(cols["t"], cols["q[1]"])


def case_jacobi_large_amplitude(ctx):
    """A/h = 5: the single-mode plate (1×1) over 1e4 periods at the default (rtol 1e-10 at this level), the
    former default 1e-8 and 1e-12, and with HARD_CASES_3X3 set the paper's 3×3 over 1e3 periods (its stiffened
    fast modes make each period ~40× dearer)."""
    t0 = time.perf_counter()
    settings = [("auto", None), ("auto", 1e-8), ("dop853", 1e-12)]
    one, paper = [1, 1], [3, 3]
    w_one = nonlinear_frequency(ctx, one)
    w_paper = nonlinear_frequency(ctx, paper)
    wl = omega_1(ctx, {})
    periods = 2000 if ctx.quick else 10000
    runs = [jacobi_run(ctx, one, m, tol, periods, w_one) for m, tol in (settings[:2] if ctx.quick else settings)]
    base = runs[0]
    old = runs[1]
    if not ctx.quick and os.environ.get("HARD_CASES_3X3"):
        runs.append(jacobi_run(ctx, paper, "auto", None, 1000, w_paper))
        runs.append(jacobi_run(ctx, paper, "auto", 1e-8, 1000, w_paper))
    if not ctx.quick:
        # level full (1×1 + 2×2 in-plane per field) keeps rtol 1e-8: its drift is reported, with auto (DOP853) and
        # exprk, whose remainder the von Kármán forces dominate at this amplitude
        for method in ("auto", "exprk"):
            for tol in (None, 1e-10):
                runs.append(jacobi_run(ctx, one, method, tol, 2000, w_one, inplane=[2, 2]))

    def desc(r):
        tol = _rtol_label(r)
        m = f"{_modes_label(r)} {r['method']} {tol}"
        return m + (f": drift {r['drift']:.1e} ({r['wall_s']:.1f} s)" if r["ok"] else f": {r['error']}")

    fig = (f"ω_NL/ω_L = {w_one / wl:.3f} (1×1), {w_paper / wl:.3f} (3×3); " + "; ".join(desc(r) for r in runs))
    if base["ok"] and old["ok"]:
        work = (f"{base['nfev'] / old['nfev']:.2f}× the right-hand-side evaluations and "
                if base.get("nfev") and old.get("nfev") else "")
        fig += (f". The default costs {work}{base['wall_s'] / old['wall_s']:.2f}× the wall time of rtol 1e-8 "
                f"(1×1, {periods} periods)")
    full = [r for r in runs if r.get("inplane") and r["method"] == "auto" and r["ok"] and r.get("nfev")]
    if len(full) == 2:
        fig += (f"; at level full rtol 1e-10 costs {full[1]['nfev'] / full[0]['nfev']:.2f}× the right-hand-side "
                f"evaluations of its default 1e-8")
    limit = 2e-7 if ctx.quick else 1e-6
    passed = base["ok"] and base["drift"] < limit
    return dict(
        name="jacobi_large_amplitude", title="A/h = 5, SSSS nonlinear: Jacobi drift over 1e4 periods",
        what="level nonlinear, q[1](0) = 5 h = 0.1 m, ω = 2π rad/s constant, `plate simulate` with each solver "
             "setting: the single-mode plate (1×1) over 1e4 periods, the paper's 3×3 over 1e3 periods (its "
             "membrane-stiffened fast modes make a period ~40× dearer); level full with 1×1 transverse + 2×2 in-plane "
             "modes per field over 2000 periods; periods from a fit of a short run (of the nonlinear 1×1 plate for "
             "both levels)",
        criterion="the default run (rtol 1e-10 at the nonlinear level) drifts max|𝓗 − 𝓗(0)|/|𝓗(0)| < 1e-6 over "
                  "the 1e4 periods (2e-7 over the 2000 of --quick); the other settings, and level full (1×1 "
                  "transverse, 2×2 in-plane per field, 2000 periods, default rtol 1e-8 and 1e-10, auto and exprk), are "
                  "reported",
        figure=fig, passed=bool(passed), wall_s=time.perf_counter() - t0, log=[],
        data=dict(omega_nl_1x1=w_one, omega_nl_3x3=w_paper, omega_l=wl,
                  runs=[{k: v for k, v in r.items() if k not in ("H", "t")} for r in runs],
                  plot={desc(r).split(":")[0]: dict(t=r["t"], dH=(np.abs(np.array(r["H"]) - r["H"][0])
                                                                   / abs(r["H"][0])).tolist())
                        for r in runs if r["ok"]}),
        plot=("multi_semilogy", "t (s)", "|H - H(0)| / |H(0)|  (Jacobi)"),
    )


# --------------------------------------------------------------------------- full level, long communication steps

def case_full_long_steps(ctx):
    t0 = time.perf_counter()
    cfg = {"level": "full", "modes": {"transverse": [6, 6], "inplane": [6, 6]}}
    fmu = ctx.fmu(cfg)
    freqs = ctx.modes(cfg)["frequencies"]
    wmax = max(freqs)
    T_fast = 2 * math.pi / wmax
    H = 100 * T_fast
    N = 2 if ctx.quick else 4
    sub = 4
    q0 = 2e-3
    res = {}
    statuses = []
    for label, nsub in (("long", 1), ("short", sub)):
        ws = []
        with Instance(fmu, label) as inst:
            _init(inst, {"q_start[1]": q0})
            vr = inst.vr
            t = 0.0
            for k in range(N):
                inst.slave.setReal([vr["omega_dot"]], [50.0])
                for j in range(nsub):
                    tn = k * H + (j + 1) * H / nsub
                    statuses.append(status_of(lambda: inst.slave.doStep(t, tn - t)))
                    t = tn
                ws.append(inst.slave.getReal([vr["w_probe"], vr["tau_hub"]]))
        res[label] = np.array(ws)
    peak = np.max(np.abs(res["short"][:, 0]))
    diff = float(np.max(np.abs(res["long"][:, 0] - res["short"][:, 0])) / peak)
    ok = all(s == OK for s in statuses) and np.all(np.isfinite(res["long"])) and diff < 1e-5 and H >= 100 * T_fast
    return dict(
        name="full_long_steps", title="Level full, 6×6 + 2×6×6 modes, communication step 100× the fastest period",
        what=f"{json.dumps(cfg)} ({len(freqs)} coordinates, fastest mode {wmax:.4g} rad/s, period {T_fast:.3g} s); "
             f"q[1](0) = {q0} m, ω̇ = 50 rad/s² from rest, {N} doSteps of {H:.4g} s vs the same in steps of H/{sub}",
        criterion="every doStep fmi2OK, outputs finite, w_probe at the long steps within 1e-5 of its peak of the "
                  "short-step run",
        figure=f"h = {H / T_fast:.0f} T_fastest = {H:.3g} s; max |Δw_probe| / peak = {diff:.1e}",
        passed=bool(ok), wall_s=time.perf_counter() - t0, log=[],
        data=dict(omega_max=wmax, H=H, rel_diff=diff, n=len(freqs)), plot=None,
    )


def case_full_exprk(ctx):
    """The paper plate at level full (209 coordinates) through 1 ms doSteps of the spin-up with the exponential
    Runge-Kutta method at rtol 1e-4, released with the membrane out of balance (it rings up to 3.6e5 rad/s),
    against the DOP853 FMU at the default tolerances."""
    t0 = time.perf_counter()
    n = 20 if ctx.quick else 200
    h = 1e-3
    q0 = 0.1 * 0.02
    cfgs = {"exprk": {"level": "full", "solver": {"method": "exprk", "rtol": 1e-4}}, "dop853": {"level": "full", "solver": {"method": "dop853"}}}
    res, statuses, walls = {}, [], {}
    for label, cfg in cfgs.items():
        fmu = ctx.fmu(cfg)
        ws = []
        w0 = time.perf_counter()
        with Instance(fmu, label) as inst:
            _init(inst, {"q_start[1]": q0})
            vr = inst.vr
            for k in range(n):
                t = k * h
                inst.slave.setReal([vr["omega"], vr["omega_dot"]], list(_spinup(t)))
                statuses.append(status_of(lambda: inst.slave.doStep(t, h)))
                ws.append(inst.slave.getReal([vr["w_probe"], vr["tau_hub"]]))
        walls[label] = time.perf_counter() - w0
        res[label] = np.array(ws)
    a, b = res["exprk"], res["dop853"]
    dw = float(np.max(np.abs(a[:, 0] - b[:, 0])) / np.max(np.abs(b[:, 0])))
    dt = float(np.max(np.abs(a[:, 1] - b[:, 1])) / np.max(np.abs(b[:, 1])))
    ok = all(s == OK for s in statuses) and bool(np.all(np.isfinite(a))) and dw < 1e-5 and dt < 1e-4
    return dict(
        name="full_exprk", title="Level full, exponential Runge–Kutta through 1 ms doSteps, membrane ringing",
        what=f'{json.dumps(cfgs["exprk"])} (209 coordinates) against {json.dumps(cfgs["dop853"])}; q[1](0) = {q0} m, '
             f"the paper's spin-up inputs, {n} doSteps of {h} s",
        criterion="every doStep fmi2OK, outputs finite, w_probe within 1e-5 and tau_hub within 1e-4 of their peaks "
                  "of the DOP853 run",
        figure=f"max |Δw_probe| / peak = {dw:.1e}, max |Δtau_hub| / peak = {dt:.1e}; wall {walls['exprk']:.2f} s "
               f"against {walls['dop853']:.2f} s",
        passed=bool(ok), wall_s=time.perf_counter() - t0, log=[],
        data=dict(n=n, rel_diff_w=dw, rel_diff_tau=dt, wall=walls), plot=None,
    )


# --------------------------------------------------------------------------- rough inputs

def _rough_profiles(nk: int):
    """(omega or None, omega_dot) per big step."""
    half = nk // 2
    return {
        "omega step 0 → 100 rad/s": [(0.0 if k < 10 else 100.0, 0.0) for k in range(nk)],
        "omega_dot step 0 → 200 rad/s²": [(None, 0.0 if k < 10 else 200.0) for k in range(nk)],
        "square-wave omega_dot ±200 rad/s²": [(None, 200.0 if (k // 5) % 2 == 0 else -200.0) for k in range(nk)],
        "reversal +100 → −100 rad/s": [(100.0 if k < half else -100.0, 0.0) for k in range(nk)],
        "inconsistent omega_dot (omega = 50 set, omega_dot = 1000)": [(50.0, 1000.0) for _ in range(nk)],
    }


def case_rough_inputs(ctx):
    t0 = time.perf_counter()
    fmu = ctx.fmu(None)
    H, sub = 1e-2, 10
    nk = 30 if ctx.quick else 100
    out, all_ok = {}, True
    for name, prof in _rough_profiles(nk).items():
        res = {}
        for label, nsub in (("H", 1), ("H/10", sub)):
            rows, sts = [], []
            with Instance(fmu, "rough") as inst:
                _init(inst, {"q_start[1]": 1e-3})
                vr = inst.vr
                outs = [vr["w_probe"], vr["tau_hub"], vr["energy.jacobi"], vr["J_eff"]]
                t = 0.0
                for k, (w, wd) in enumerate(prof):
                    inst.set_inputs(w, wd)
                    for j in range(nsub):
                        tn = k * H + (j + 1) * H / nsub
                        sts.append(status_of(lambda: inst.slave.doStep(t, tn - t)))
                        t = tn
                    rows.append(inst.slave.getReal(outs))
            res[label] = (np.array(rows), sts)
        a, b = res["H"][0], res["H/10"][0]
        statuses_ok = all(s == OK for s in res["H"][1] + res["H/10"][1])
        dw = float(np.max(np.abs(a[:, 0] - b[:, 0])) / np.max(np.abs(b[:, 0])))
        dt = float(np.max(np.abs(a[:, 1] - b[:, 1])) / np.max(np.abs(b[:, 1])))
        ok = statuses_ok and bool(np.all(np.isfinite(a)) and np.all(np.isfinite(b))) and dw < 1e-6 and dt < 1e-6
        all_ok &= ok
        out[name] = dict(ok=ok, dw=dw, dtau=dt, peak_w=float(np.max(np.abs(b[:, 0]))),
                         peak_tau=float(np.max(np.abs(b[:, 1]))))
    fig = "; ".join(f"{k}: Δw {v['dw']:.0e}, Δτ {v['dtau']:.0e}" for k, v in out.items())
    return dict(
        name="rough_inputs", title="Rough inputs (steps, square wave, reversal, inconsistent ω̇)",
        what=f"paper plate, q[1](0) = 1 mm, {nk} communication steps of {H} s with the inputs below set at each, "
             f"against the same inputs with each step split in {sub} (omega not set inside: the FMU's input model)",
        criterion="every doStep fmi2OK, outputs finite, w_probe and tau_hub at the common points within 1e-6 of "
                  "their peaks",
        figure=fig, passed=bool(all_ok), wall_s=time.perf_counter() - t0, log=[], data=dict(profiles=out), plot=None,
    )


# --------------------------------------------------------------------------- the level averaged, far out

def case_averaged_far_out(ctx):
    """The level averaged (docs/model.md §4.12) far outside its range, through 1 ms doSteps: the paper plate
    released at q[1] = h (its first frequency then ~60 % above the linear one) under rough inputs, beside the
    level nonlinear at the same inputs: the averaged terms must stay finite and keep the vibration's size (they
    conserve each mode's amplitude), not its phase."""
    t0 = time.perf_counter()
    n = 40 if ctx.quick else 200
    h = 1e-3
    q0 = 0.02
    profiles = {
        "omega_dot square wave ±200 rad/s²": [(None, 200.0 if (k // 10) % 2 == 0 else -200.0) for k in range(n)],
        "omega step 0 → 100 rad/s": [(0.0 if k < 10 else 100.0, 0.0) for k in range(n)],
    }
    out, all_ok = {}, True
    for name, prof in profiles.items():
        res, sts = {}, []
        for level in ("averaged", "nonlinear"):
            rows = []
            with Instance(ctx.fmu({"level": level}), level) as inst:
                _init(inst, {"q_start[1]": q0})
                vr = inst.vr
                for k, (w, wd) in enumerate(prof):
                    inst.set_inputs(w, wd)
                    sts.append(status_of(lambda: inst.slave.doStep(k * h, h)))
                    rows.append(inst.slave.getReal([vr["w_probe"], vr["tau_hub"], vr["J_eff"]]))
            res[level] = np.array(rows)
        a, b = res["averaged"], res["nonlinear"]
        peak_ratio = float(np.max(np.abs(a[:, 0])) / np.max(np.abs(b[:, 0])))
        ok = all(st == OK for st in sts) and bool(np.all(np.isfinite(a))) and 0.9 < peak_ratio < 1.1
        all_ok &= ok
        out[name] = dict(ok=ok, peak_ratio=peak_ratio, peak_w=float(np.max(np.abs(b[:, 0]))))
    fig = "; ".join(f"{k}: peak |w_probe| averaged / nonlinear {v['peak_ratio']:.3f}" for k, v in out.items())
    return dict(
        name="averaged_far_out", title="Level averaged far outside its range (A = h), rough inputs",
        what=f'{{"level": "averaged"}} against {{"level": "nonlinear"}}, q[1](0) = {q0} m (= h), {n} doSteps of {h} s '
             "under each input profile below",
        criterion="every doStep fmi2OK, outputs finite, the peak of |w_probe| within 10 % of the nonlinear level's",
        figure=fig, passed=bool(all_ok), wall_s=time.perf_counter() - t0, log=[], data=dict(profiles=out), plot=None,
    )


# --------------------------------------------------------------------------- communication step independence

def _step_independence_runs(fmu, t_end: float) -> tuple[np.ndarray, dict]:
    """The step-independence scene (q[1](0) = 2 mm, ω̇ = 0.5 rad/s² to t_end/2, then 0) through `fmu` with communication
    steps 0.1 s and 1e-4 s: the largest difference at the 0.1 s points of w_probe, tau_hub (against their peaks) and each
    q[i] (against the largest q), and the wall time of each run."""
    t_ramp = t_end / 2  # on the 0.1 s grid
    res = {}
    walls = {}
    for h in (0.1, 1e-4):
        n = int(round(t_end / h))
        every = int(round(0.1 / h))
        rows = []
        t1 = time.perf_counter()
        with Instance(fmu, "steps") as inst:
            _init(inst, {"q_start[1]": 2e-3})
            vr = inst.vr
            outs = [vr["w_probe"], vr["tau_hub"]] + inst.fmu.q_vrs()
            for k in range(n):
                inst.slave.setReal([vr["omega_dot"]], [0.5 if k * h < t_ramp - 1e-9 else 0.0])
                inst.slave.doStep(k * h, (k + 1) * h - k * h)
                if (k + 1) % every == 0:
                    rows.append(inst.slave.getReal(outs))
        walls[h] = time.perf_counter() - t1
        res[h] = np.array(rows)
    a, b = res[0.1], res[1e-4]
    # w_probe, tau_hub against their peaks, every q[i] against the largest q
    scale = np.max(np.abs(b), axis=0)
    scale[2:] = np.max(scale[2:])
    return np.max(np.abs(a - b), axis=0) / scale, walls


# the level full on a small basis, with the default method (DOP853) and with exprk: reported beside the paper plate
STEP_FULL = {"level": "full", "modes": {"transverse": [2, 2], "inplane": [3, 3]}}


def case_step_independence(ctx):
    t0 = time.perf_counter()
    t_end = 0.6 if ctx.quick else 2.0
    d, walls = _step_independence_runs(ctx.fmu(None), t_end)
    worst = float(np.max(d))
    full = {}
    for method in ("auto", "exprk"):
        cfg = {**STEP_FULL, "solver": {"method": method}}
        df, wf = _step_independence_runs(ctx.fmu(cfg), t_end)
        full[method] = dict(worst=float(np.max(df)), w_probe=float(df[0]), tau_hub=float(df[1]),
                            walls={str(k): v for k, v in wf.items()})
    fig = (f"worst {worst:.1e} (w_probe {d[0]:.1e}, tau_hub {d[1]:.1e}); wall {walls[0.1]:.2f} s vs {walls[1e-4]:.2f} s. "
           "Level full 2×2 + 2×3×3, default rtol: " + "; ".join(
               f"{'auto (DOP853)' if m == 'auto' else m} worst {v['worst']:.1e}" for m, v in full.items()))
    return dict(
        name="step_independence", title="Communication steps 0.1 s vs 1e-4 s",
        what=f"paper plate, q[1](0) = 2 mm, ω̇ = 0.5 rad/s² for {t_end / 2} s then 0, to {t_end} s; omega_dot set at "
             "every communication point, omega left to the FMU's input model; the same at the level full with 2×2 "
             "transverse and 3×3 in-plane modes per field, with auto (DOP853) and with exprk (reported: where the "
             "membrane rings, from the given start and after the jump of ω̇, exprk's local errors, each within its "
             "tolerance, add up over the steps, docs/bench/nonlinear.md (e))",
        criterion="paper plate: w_probe, tau_hub at the 0.1 s points within 1e-6 of their peaks, every q[i] within 1e-6 "
                  "of the largest q",
        figure=fig, passed=bool(worst < 1e-6), wall_s=time.perf_counter() - t0, log=[],
        data=dict(rel_diff=d.tolist(), worst=worst, walls={str(k): v for k, v in walls.items()}, full=full), plot=None,
    )


# --------------------------------------------------------------------------- resonance

def case_resonance(ctx):
    t0 = time.perf_counter()
    zeta = 1e-3
    base = {"level": "linear", "modes": {"transverse": [1, 1]}}
    w1 = omega_1(ctx, base)
    cfg = {**base, "damping": {"alpha": 2 * zeta * w1}}
    fmu = ctx.fmu(cfg)
    A = 1000.0  # rad/s², small enough that ω = ∫ω̇ ≤ 2A/ω1 leaves ω1 unchanged
    # the Euler load per unit ω̇: q̈ at rest with ω̇ = 1 (Model Exchange)
    m = FMU2Model(guid=fmu.guid, unzipDirectory=str(fmu.dir), modelIdentifier=MODEL_IDENTIFIER, instanceName="me")
    m.instantiate()
    try:
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.exitInitializationMode()
        m.enterContinuousTimeMode()
        m.setReal([fmu.vr["omega"], fmu.vr["omega_dot"]], [0.0, 1.0])
        dx = (ctypes.c_double * 2)()
        m.getDerivatives(dx, 2)
        a_e = dx[1]
    finally:
        m.terminate()
        m.freeInstance()
    T = 2 * math.pi / w1
    per = 40 if ctx.quick else 100
    h = T / per
    t_end = 12.0 / (zeta * w1)  # e^{-12}: the transient is gone
    n = int(round(t_end / h))
    # zero-order hold of A sin(ω1 t_k): the fundamental has amplitude A sinc(ω1 h / 2)
    x = w1 * h / 2
    theory = abs(a_e) * A * math.sin(x) / x / (2 * zeta * w1 * w1)
    last = []
    env_t, env = [], []
    with Instance(fmu, "res") as inst:
        _init(inst)
        vr = inst.vr
        vq = vr["q[1]"]
        blk = []
        for k in range(n):
            inst.slave.setReal([vr["omega_dot"]], [A * math.sin(w1 * k * h)])
            inst.slave.doStep(k * h, h)
            q = inst.slave.getReal([vq])[0]
            blk.append(abs(q))
            if len(blk) == per:
                env_t.append((k + 1) * h)
                env.append(max(blk))
                blk = []
            if k >= n - 20 * per:
                last.append(abs(q))
    meas = max(last)
    err = meas / theory - 1.0
    return dict(
        name="resonance", title="Resonance with ζ = 1e-3",
        what=f"{json.dumps(cfg)} (ζ₁ = α/2ω₁ = {zeta}), ω̇ = {A:g} sin(ω₁t) rad/s² held over doSteps of T₁/{per}, "
             f"{t_end:.2f} s = 12/(ζω₁)",
        criterion="steady amplitude of q[1] (last 20 periods) within 2 % of linear theory "
                  "|q̈_e| A sinc(ω₁h/2) / (2ζω₁²), q̈_e the Model Exchange q̈ at rest per unit ω̇",
        figure=f"measured {meas:.6e} m vs theory {theory:.6e} m ({err * 100:+.3f} %)",
        passed=bool(abs(err) < 0.02), wall_s=time.perf_counter() - t0, log=[],
        data=dict(measured=meas, theory=theory, rel_err=err, a_e=a_e, omega_1=w1,
                  plot=dict(t=env_t, envelope=env, theory=theory)),
        plot=("envelope", "t (s)", "max |q[1]| per period (m)"),
    )


# --------------------------------------------------------------------------- long run at constant speed

def case_long_constant_speed(ctx):
    t0 = time.perf_counter()
    fmu = ctx.fmu(None)
    t_end = 100.0 if ctx.quick else 1000.0
    h = 1e-2
    w = 2 * math.pi
    w1 = ctx.modes(None, w)["frequencies"][0]
    H, R, ts = [], [], []
    with Instance(fmu, "long") as inst:
        _init(inst, {"q_start[1]": 2e-3})
        inst.set_inputs(w, 0.0)
        vr = inst.vr
        outs = [vr["energy.jacobi"], vr["q[1]"], vr["qd[1]"]]
        n = int(round(t_end / h))
        for k in range(n):
            inst.slave.doStep(k * h, h)
            if k % 100 == 99 or k == 0:
                e, q, qd = inst.slave.getReal(outs)
                H.append(e)
                R.append(math.hypot(q, qd / w1))
                ts.append((k + 1) * h)
    H, R = np.array(H), np.array(R)
    dH = float(np.max(np.abs(H - H[0])) / abs(H[0]))
    # the orbit radius of mode 1 alone: the other modes carry a little energy exchanged with it
    dR = float((np.max(R) - np.min(R)) / np.mean(R))
    return dict(
        name="long_constant_speed", title=f"{t_end:g} s at constant speed",
        what=f"paper plate (stiffened, auto = cexp), q[1](0) = 2 mm, ω = 2π rad/s, {int(t_end / h)} doSteps of {h} s",
        criterion="Jacobi integral drift max|𝓗 − 𝓗(0)|/|𝓗(0)| < 1e-8; the (q₁, q̇₁/ω₁) orbit radius varies "
                  "by < 1e-3",
        figure=f"Jacobi drift {dH:.1e}, orbit radius spread {dR:.1e}",
        passed=bool(dH < 1e-8 and dR < 1e-3), wall_s=time.perf_counter() - t0, log=[],
        data=dict(jacobi_drift=dH, radius_spread=dR, plot=dict(t=ts, dH=(np.abs(H - H[0]) / abs(H[0])).tolist())),
        plot=("semilogy", "t (s)", "|H - H(0)| / |H(0)|  (Jacobi)"),
    )


# --------------------------------------------------------------------------- extreme geometry

def case_extreme_geometry(ctx):
    t0 = time.perf_counter()
    E, nu, rho = 2.1e11, 0.3, 7850.0
    geos = {"b/a = 0.02": (1.0, 0.02, 1e-3), "b/a = 50": (1.0, 50.0, 1e-3), "h/a = 1e-4": (1.0, 0.5, 1e-4),
            "h/a = 0.1": (1.0, 0.5, 0.1)}
    out, ok = {}, True
    for name, (a, b, h) in geos.items():
        cfg = {"level": "linear", "plate": {"a": a, "b": b, "h": h}}
        f = np.array(ctx.modes(cfg)["frequencies"])
        D = E * h ** 3 / (12 * (1 - nu * nu))
        cf = np.sort([math.pi ** 2 * (m * m / a ** 2 + n * n / b ** 2) * math.sqrt(D / (rho * h))
                      for m in (1, 2, 3) for n in (1, 2, 3)])
        err = float(np.max(np.abs(np.sort(f) - cf) / cf))
        out[name] = dict(err=err, omega_1=float(cf[0]))
        ok &= err < 1e-9
    return dict(
        name="extreme_geometry", title="Extreme geometry (b/a 0.02 and 50, h/a 1e-4 and 0.1)",
        what="SSSS, level linear, 3×3 modes, `plate modes` at rest",
        criterion="all 9 frequencies within 1e-9 of the closed form π²(m²/a² + n²/b²)√(D/ρh)",
        figure="; ".join(f"{k}: ω₁ = {v['omega_1']:.4g} rad/s, max rel err {v['err']:.1e}" for k, v in out.items()),
        passed=bool(ok), wall_s=time.perf_counter() - t0, log=[], data=out, plot=None,
    )


# --------------------------------------------------------------------------- bad inputs

def _bad_setreal(ctx, fmu, name, value, setup=None):
    with Instance(fmu, "bad") as inst:
        _init(inst, {"q_start[1]": 1e-3})
        if setup:
            setup(inst)
        mark = inst.rec.mark()
        st = status_of(lambda: inst.slave.setReal([inst.vr[name]], [value]))
        log = _msgs(inst, mark)
        mark = inst.rec.mark()
        st2 = status_of(lambda: inst.slave.doStep(0.0, 1e-3))
        return st, st2, log


def case_bad_inputs(ctx):
    t0 = time.perf_counter()
    fmu = ctx.fmu(None)
    rows = []

    def add(what, ok, log, criterion):
        rows.append(dict(what=what, ok=bool(ok), log=log[:1], criterion=criterion))

    for name, value in (("omega", 1e5), ("omega_dot", 1e9), ("omega", 1e308)):
        st, st2, log = _bad_setreal(ctx, fmu, name, value)
        add(f"SetReal {name} = {value:g} (q ≠ 0)", st == ERROR and st2 == ERROR and any("bound" in m for m in log), log,
            "fmi2Error naming the bound; the next doStep fmi2Error (sticky)")
    st, st2, log = _bad_setreal(ctx, fmu, "omega", float("nan"))
    add("SetReal omega = NaN", st == ERROR and st2 == ERROR, log, "fmi2Error, then doStep fmi2Error (sticky)")
    with Instance(fmu, "qstart") as inst:
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()
        inst.slave.setReal([inst.vr["q_start[3]"]], [-1e154])
        mark = inst.rec.mark()
        st = status_of(lambda: inst.slave.exitInitializationMode())
        log = _msgs(inst, mark)
    add("q_start[3] = -1e154", st == ERROR and any("q_start[3]" in m and "bound" in m for m in log), log,
        "fmi2ExitInitializationMode fmi2Error naming q_start[3] and the bound")
    with Instance(fmu, "tol") as inst:
        inst.slave.setupExperiment(startTime=0.0)
        inst.slave.enterInitializationMode()
        inst.slave.setReal([inst.vr["solver.rtol"]], [1e-8])
        inst.slave.exitInitializationMode()
        r1 = inst.slave.getReal([inst.vr["solver.rtol"]])[0]
    with Instance(fmu, "tol2") as inst:
        inst.slave.setupExperiment(tolerance=1e-4, startTime=0.0)
        inst.slave.enterInitializationMode()
        inst.slave.setReal([inst.vr["solver.rtol"]], [1e-8])
        inst.slave.exitInitializationMode()
        r2 = inst.slave.getReal([inst.vr["solver.rtol"]])[0]
    with Instance(fmu, "tol3") as inst:
        inst.slave.enterInitializationMode() if False else None
        inst.slave.setupExperiment(tolerance=1e-4, startTime=0.0)
        inst.slave.enterInitializationMode()
        inst.slave.exitInitializationMode()
        r3 = inst.slave.getReal([inst.vr["solver.rtol"]])[0]
    add("solver.rtol = 1e-8 with SetupExperiment(tolerance = 1e-4)", r1 == 1e-8 and r2 == 1e-8 and r3 == 1e-4,
        [f"GetReal solver.rtol: {r2:g} (explicit), {r3:g} (master's only)"],
        "the explicit value in force and read back; the master's tolerance when nothing was set")
    for wd in (0.0, 0.5):
        with Instance(fmu, "huge") as inst:
            _init(inst, {"q_start[1]": 1e-3})
            inst.set_inputs(None, wd)
            mark = inst.rec.mark()
            t1 = time.perf_counter()
            st = status_of(lambda: inst.slave.doStep(0.0, 1e308))
            dt = time.perf_counter() - t1
            log = _msgs(inst, mark)
            term = inst.slave.getBooleanStatus(fmi2Terminated)
        add(f"doStep h = 1e308, ω̇ = {wd} (moving plate)", st == DISCARD and term and dt < 0.1
            and any("fastest mode" in m for m in log), log + [f"answered in {dt * 1e3:.2f} ms"],
            "terminating fmi2Discard within 0.1 s naming the fastest mode's phase")
    with Instance(fmu, "reach") as inst:
        _init(inst)
        inst.set_inputs(None, 1e7)
        mark = inst.rec.mark()
        t1 = time.perf_counter()
        st = status_of(lambda: inst.slave.doStep(0.0, 1e-2))
        dt = time.perf_counter() - t1
        log = _msgs(inst, mark)
    add("ω̇ = 1e7 rad/s² over a 10 ms step (ω would reach 1e5)", st == DISCARD and dt < 0.1
        and any("would reach omega" in m for m in log), log, "terminating fmi2Discard at once naming the input bound")
    # configurations refused by `plate modes`
    for cfg_text in ('[]', '["cfff"]', '{"modes":{"transverse":[40,1]}}', '{"modes":{"transverse":[40,40]}}',
                     '{"level":"full","modes":{"transverse":[20,20]}}',
                     '{"level":"full","modes":{"inplane":[80,80]}}'):
        p = ctx.work / "badcfg.json"
        p.write_text(cfg_text)
        t1 = time.perf_counter()
        r = subprocess.run([str(ctx.plate), "modes", "--config", str(p)], capture_output=True, text=True, timeout=600)
        dt = time.perf_counter() - t1
        line = _first_line(r.stderr)
        add(f"configuration {cfg_text}", r.returncode == 3 and dt < 5.0 and "configuration" in line,
            [line[:300], f"exit {r.returncode} after {dt:.2f} s"], "`plate modes` exit 3 within 5 s with the reason")
    # a failing `plate simulate` keeps its rows
    cfg = {"level": "linear", "initial": {"q": [1e-3] + [0.0] * 8}}
    w1 = omega_1(ctx, {"level": "linear"})
    cols, _, r = simulate_csv(ctx, cfg, {"profile": "constant", "omega": 1.5 * w1, "t_end": 1.0, "dt_out": 1e-4},
                              "w_probe")
    t_star = math.acosh(1e3) / (math.sqrt(1.25) * w1)
    t_last = float(cols["t"][-1]) if cols else float("nan")
    add("plate simulate of a diverging linear run (1.5 ω₁, dt_out 1e-4 s)",
        r.returncode == 4 and t_star - 2e-3 < t_last <= t_star,
        [_first_line(r.stderr)[:300], f"exit {r.returncode}, last row t = {t_last:.4f} s (bound crossed at "
                                       f"{t_star:.4f} s)"],
        "exit 4; rows kept up to the crossing of the bound")
    passed = all(r["ok"] for r in rows)
    return dict(
        name="bad_inputs", title="Every bad input of issue 8",
        what="each bad input of issue 8's list through FMU2Slave or `plate`",
        criterion="each refused with a named bound or cause (row by row below)",
        figure=f"{sum(r['ok'] for r in rows)} of {len(rows)} refused as stated",
        passed=bool(passed), wall_s=time.perf_counter() - t0, log=[], data=dict(rows=rows), plot=None,
    )


# --------------------------------------------------------------------------- Model Exchange table

class FMU2ModelOldNominals(FMU2Model):
    """The FMU's Model Exchange interface with the nominals it had before docs/model.md §5.9: every q 0.02 (h),
    every qd 30.9 (ω₁ h)."""

    def getNominalsOfContinuousStates(self, x, nx):
        for i in range(nx):
            x[i] = 0.02 if i < nx // 2 else 30.9
        return 0


def _input_table(t_end, profile):
    t = np.linspace(0.0, t_end, int(round(t_end / 1e-3)) + 1)
    w, wd = zip(*(profile(tt) for tt in t))
    return np.array(list(zip(t, w, wd)), dtype=[("time", float), ("omega", float), ("omega_dot", float)])


def _spinup(t, ws=2 * math.pi, tr=25.0):
    if t <= 0:
        return 0.0, 0.0
    k = ws / tr
    ph = 2 * math.pi * t / tr
    return k * (t - tr / (2 * math.pi) * math.sin(ph)), k * (1 - math.cos(ph))


ME_SCENES = {
    "paper": dict(t_end=1.0, profile=_spinup, start={"q_start[1]": 0.002},
                  label="paper scene, first 1 s of the spin-up, q[1](0) = 2 mm"),
    "ramp": dict(t_end=1.0, profile=lambda t: (0.5 * t, 0.5), start={},
                 label="ramp ω̇ = 0.5 rad/s² from rest, 1 s"),
}


def me_run(fmu, scene: dict, rtol: float, old: bool, timeout_s: float = 300.0) -> dict:
    inp = _input_table(scene["t_end"], scene["profile"])
    outs = ["w_probe"] + [f"q[{i + 1}]" for i in range(fmu.n)]
    kw = dict(stop_time=scene["t_end"], output_interval=1e-3, input=inp, output=outs, start_values=scene["start"])
    t0 = time.perf_counter()
    inst = None
    try:
        if old:
            inst = FMU2ModelOldNominals(guid=fmu.guid, unzipDirectory=str(fmu.dir), modelIdentifier=MODEL_IDENTIFIER,
                               instanceName="old")
            inst.instantiate()
            res = fmpy.simulate_fmu(str(fmu.path), fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol,
                                    fmu_instance=inst, timeout=timeout_s, **kw)
        else:
            res = fmpy.simulate_fmu(str(fmu.path), fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol,
                                    timeout=timeout_s, **kw)
        out = dict(ok=True, res=res)
    except Exception as e:  # noqa: BLE001 - CVODE's failure is a result here
        out = dict(ok=False, error=f"{type(e).__name__}: {str(e)[:200]}")
    finally:
        if inst is not None:
            try:
                inst.freeInstance()
            except (KeyError, OSError):  # simulate_fmu has already released the library
                pass
    out["wall_s"] = time.perf_counter() - t0
    return out


def cs_reference(fmu, scene: dict):
    inp = _input_table(scene["t_end"], scene["profile"])
    outs = ["w_probe"] + [f"q[{i + 1}]" for i in range(fmu.n)]
    return fmpy.simulate_fmu(str(fmu.path), stop_time=scene["t_end"], output_interval=1e-3, input=inp, output=outs,
                             start_values={**scene["start"], "solver.rtol": 1e-12, "solver.atol": 1e-18})


def me_errors(fmu, ref, res) -> tuple[float, float, str]:
    outs = ["w_probe"] + [f"q[{i + 1}]" for i in range(fmu.n)]
    if len(res) != len(ref):
        return float("nan"), float("nan"), ""
    # coordinates the plate's symmetry keeps at zero hold only round-off (peaks of 1e-27 m beside 1e-7 m), which
    # differs between integrators at any tolerance: left out below 1e-12 of the largest coordinate's peak
    q_peak = max(float(np.max(np.abs(ref[c]))) for c in outs[1:])
    errs = {c: float(np.max(np.abs(res[c] - ref[c])) / np.max(np.abs(ref[c]))) for c in outs
            if np.max(np.abs(ref[c])) > (1e-12 * q_peak if c.startswith("q[") else 0.0)}
    qs = {c: e for c, e in errs.items() if c.startswith("q[")}
    worst = max(qs, key=qs.get)
    return errs["w_probe"], qs[worst], worst


def me_table(ctx, rtols=None, scenes=("paper", "ramp")) -> dict:
    rtols = rtols or ([1e-8] if ctx.quick else [1e-6, 1e-8, 1e-10, 1e-11])
    t0 = time.perf_counter()
    fmu = ctx.fmu(None)
    rows = []
    for sname in scenes:
        sc = ME_SCENES[sname]
        ref = cs_reference(fmu, sc)
        for rtol in rtols:
            for old in (False, True):
                r = me_run(fmu, sc, rtol, old)
                ew, eq, wq = me_errors(fmu, ref, r["res"]) if r["ok"] else (float("nan"),) * 2 + ("",)
                rows.append(dict(config="paper plate", scene=sname, rtol=rtol,
                                 nominals="old" if old else "new", ok=r["ok"], err_w=ew, err_q=eq, worst_q=wq,
                                 error=r.get("error", ""), wall_s=r["wall_s"]))
    limits = []
    # where CVODE stops: the cfff plate at tight tolerances, the full level
    extra = [("cfff", {"boundary": "cfff"}, [1e-10, 1e-11]),
             ("full 1×1 + 2×2", {"level": "full", "modes": {"transverse": [1, 1], "inplane": [2, 2]}},
              [1e-5, 1e-6])]
    if not ctx.quick:
        sc = ME_SCENES["ramp"]
        for label, cfg, tols in extra:
            f = ctx.fmu(cfg)
            ref = cs_reference(f, sc)
            for rtol in tols:
                r = me_run(f, sc, rtol, False, timeout_s=120.0)
                ew, eq, wq = me_errors(f, ref, r["res"]) if r["ok"] else (float("nan"),) * 2 + ("",)
                limits.append(dict(config=label, scene="ramp", rtol=rtol, nominals="new", ok=r["ok"], err_w=ew,
                                   err_q=eq, worst_q=wq, error=r.get("error", ""), wall_s=r["wall_s"]))
    return dict(rows=rows, limits=limits, wall_s=time.perf_counter() - t0)


# --------------------------------------------------------------------------- report

CASES = {
    "supercritical_linear": (case_supercritical_linear, True),
    "supercritical_stiffened": (case_supercritical_stiffened, True),
    "supercritical_nonlinear": (case_supercritical_nonlinear, True),
    "cfff_thin_spun": (case_cfff_thin_spun, True),
    "jacobi_large_amplitude": (case_jacobi_large_amplitude, True),
    "full_long_steps": (case_full_long_steps, True),
    "full_exprk": (case_full_exprk, True),
    "averaged_far_out": (case_averaged_far_out, True),
    "rough_inputs": (case_rough_inputs, True),
    "step_independence": (case_step_independence, True),
    "resonance": (case_resonance, True),
    "long_constant_speed": (case_long_constant_speed, True),
    "extreme_geometry": (case_extreme_geometry, True),
    "bad_inputs": (case_bad_inputs, True),
}


def run_case(ctx, name) -> dict:
    fn = CASES[name][0]
    t0 = time.perf_counter()
    try:
        r = fn(ctx)
    except Exception as e:  # noqa: BLE001 - a crashing case is a failed case in the report
        import traceback

        r = dict(name=name, title=name, what="", criterion="the case runs", figure=f"{type(e).__name__}: {e}",
                 passed=False, log=traceback.format_exc().splitlines()[-6:], data={}, plot=None)
    r["wall_s"] = time.perf_counter() - t0
    return r


def _plot(case, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kind, xl, yl = case["plot"]
    d = case["data"]["plot"]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    if kind == "semilogy":
        keys = [k for k in d if k != "t"]
        ax.semilogy(d["t"], np.abs(np.array(d[keys[0]])) + 1e-300, lw=1)
    elif kind == "plot":
        keys = [k for k in d if k != "t"]
        ax.plot(d["t"], d[keys[0]], lw=0.8)
    elif kind == "multi_semilogy":
        for label, s in d.items():
            ax.semilogy(s["t"], np.array(s["dH"]) + 1e-18, lw=1, label=label)
        ax.legend(fontsize=8)
    elif kind == "envelope":
        ax.plot(d["t"], d["envelope"], lw=1, label="FMU")
        ax.axhline(d["theory"], color="k", ls="--", lw=0.8, label="linear theory")
        ax.legend(fontsize=8)
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    ax.set_title(case["title"], fontsize=9)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _revision() -> str:
    r = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True,
                           text=True).stdout.strip()
    return r.stdout.strip() + ("+dirty" if dirty else "")


def _fmt(x) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.1e}"


def write_report(out_dir: Path, cases: list[dict], me: dict | None, quick: bool, argv: list[str]):
    fig_dir = out_dir / "hard_cases"
    fig_dir.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    L = ["# Hard cases (generated)", "",
         f"Generated by `scripts/hard_cases.py {' '.join(argv)}` at git {_revision()} on {platform.node() or 'host'} "
         f"({os.cpu_count()} cores, load {load:.1f}){' — quick subset, shorter runs' if quick else ''}. "
         "Do not edit: regenerate with `.venv/bin/python scripts/hard_cases.py`. Every figure is also in "
         "`hard_cases/hard_cases.json`. Wall times are of this loaded machine.", "",
         "| case | criterion | figure | pass | wall (s) |", "|---|---|---|---|---|"]
    for c in cases:
        L.append(f"| {c['title']} | {c['criterion']} | {c['figure']} | {'PASS' if c['passed'] else '**FAIL**'} | "
                 f"{c['wall_s']:.1f} |")
    L.append("")
    for c in cases:
        L += [f"## {c['title']}", "", f"- run: {c['what']}", f"- criterion: {c['criterion']}",
              f"- figure: {c['figure']}", f"- result: {'PASS' if c['passed'] else '**FAIL**'} in {c['wall_s']:.1f} s"]
        if c.get("log"):
            L.append("- log:")
            L += [f"  - `{ln}`" for ln in c["log"] if ln]
        if c["name"] == "bad_inputs":
            L += ["", "| bad input | expected | log line | ok |", "|---|---|---|---|"]
            for r in c["data"]["rows"]:
                log = " / ".join(r["log"]).replace("|", "\\|").replace("`", "'")
                L.append(f"| {r['what'].replace('|', '/')} | {r['criterion']} | {log} | {'yes' if r['ok'] else '**no**'} |")
        if c["name"] == "jacobi_large_amplitude" and c["data"].get("runs"):
            L += ["", "| modes | periods | method | rtol | drift | wall (s) |", "|---|---|---|---|---|---|"]
            for r in c["data"]["runs"]:
                md = _modes_label(r)
                L.append(f"| {md} | {r.get('periods', '')} | {r['method']} | {_rtol_label(r)} | "
                         + (f"{_fmt(r['drift'])} | {r['wall_s']:.1f} |" if r["ok"] else f"{r['error']} | "
                            f"{r['wall_s']:.1f} |"))
        if c.get("plot") and c.get("data", {}).get("plot"):
            png = fig_dir / f"{c['name']}.png"
            _plot(c, png)
            L += ["", f"![{c['name']}](hard_cases/{png.name})"]
        L.append("")
    if me is not None:
        L += ["## Model Exchange: fmpy's CVODE against Co-Simulation", "",
              "`fmpy.simulate_fmu(fmi_type='ModelExchange', solver='CVode', relative_tolerance=rtol)` (BDF, "
              "atol = rtol × the FMU's nominals, inputs from a table at 1 ms), error against the Co-Simulation run "
              "at solver.rtol 1e-12, atol 1e-18 with the same input table, as max |Δ| / max |reference| over the "
              "1 ms grid, for w_probe and the worst q[i] (of the coordinates whose reference peak exceeds 1e-12 of the "
              "largest: those the plate's symmetry keeps at zero hold only round-off). New nominals: the FMU's (docs/model.md §5.9). Old: every "
              "q 0.02, every qd 30.9 (an FMU2Model whose getNominalsOfContinuousStates returns them, passed as "
              "`fmu_instance`).", "",
              "| scene | rtol | w_probe new | w_probe old | worst q new | worst q old | wall new / old (s) |",
              "|---|---|---|---|---|---|---|"]
        by = {}
        for r in me["rows"]:
            by.setdefault((r["scene"], r["rtol"]), {})[r["nominals"]] = r
        for (sc, tol), d in by.items():
            n, o = d["new"], d["old"]

            def cell(r, k):
                return _fmt(r[k]) + (f" ({r[k.replace('err_q', 'worst_q')]})" if k == "err_q" and r["ok"] else "") \
                    if r["ok"] else "fails: " + r["error"][:60]
            L.append(f"| {sc} | {tol:.0e} | {cell(n, 'err_w')} | {cell(o, 'err_w')} | {cell(n, 'err_q')} | "
                     f"{cell(o, 'err_q')} | {n['wall_s']:.1f} / {o['wall_s']:.1f} |")
        L += ["", "Where CVODE stops (ramp, new nominals):", "", "| configuration | rtol | w_probe | worst q | "
              "outcome | wall (s) |", "|---|---|---|---|---|---|"]
        for r in me["limits"]:
            L.append(f"| {r['config']} | {r['rtol']:.0e} | {_fmt(r['err_w'])} | {_fmt(r['err_q'])} | "
                     f"{'completes' if r['ok'] else r['error'][:120]} | {r['wall_s']:.1f} |")
        L += ["", me_conclusion(me), ""]
    (out_dir / "hard_cases.md").write_text("\n".join(L))
    (fig_dir / "hard_cases.json").write_text(json.dumps(
        dict(revision=_revision(), quick=quick, cases=cases, model_exchange=me), indent=1, default=_json_default))


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.bool_):
        return bool(o)
    return str(o)


def me_conclusion(me: dict) -> str:
    """What CVODE reaches, from the table's own figures."""
    by = {(r["scene"], r["rtol"], r["nominals"]): r for r in me["rows"]}
    tols = sorted({r["rtol"] for r in me["rows"]}, reverse=True)

    def series(scene, nom, key="err_w"):
        return ", ".join(f"{_fmt(by[(scene, t, nom)][key])}" for t in tols if (scene, t, nom) in by)

    tl = ", ".join(f"{t:.0e}" for t in tols)
    text = [f"On the ramp, CVODE's error of w_probe at rtol {tl} is {series('ramp', 'new')} of its peak with the "
            f"FMU's nominals and {series('ramp', 'old')} with the old ones; on the paper scene "
            f"{series('paper', 'new')} against {series('paper', 'old')}. The worst q[i] (each against its own "
            f"peak) is {series('ramp', 'new', 'err_q')} (new) and {series('ramp', 'old', 'err_q')} (old) on the "
            "ramp: on this undamped oscillator BDF's global error stays orders of magnitude above rtol, and below "
            "rtol 1e-10 it barely improves."]
    for r in me.get("limits", []):
        text.append(f"{r['config']} on the ramp at rtol {r['rtol']:.0e}: "
                    + (f"completes, w_probe {_fmt(r['err_w'])}." if r["ok"] else f"fails ({r['error'][:100]})."))
    text.append("A Model Exchange user who needs w_probe better than ~1e-5 of its peak or every modal coordinate "
                "accurately, or who runs level full (whose in-plane modes at 1e4–1e5 rad/s CVODE must resolve "
                "whenever they ring, e.g. from a displaced start at speed: tests/python/test_model_exchange.py "
                "runs it at rtol 1e-5), should prefer Co-Simulation: its integrators reach the reference's "
                "accuracy at every tolerance at a fraction of the cost (docs/bench/work_precision.md).")
    return " ".join(text)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--worker"]:
        kind, args = argv[1], json.loads(argv[2])
        out = {"simulate": _worker_simulate}[kind](args)
        sys.stdout.flush()
        print(json.dumps(out, default=_json_default))
        return 0
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="the CI subset: shorter runs, fewer tolerances")
    ap.add_argument("--cases", help="comma-separated case names, or none (default all): " + ", ".join(CASES))
    ap.add_argument("--no-me", action="store_true", help="skip the Model Exchange table")
    ap.add_argument("--out-dir", default=str(ROOT / "docs"), help="where hard_cases.md and hard_cases/ go")
    ap.add_argument("--update", action="store_true",
                    help="keep the cases (and, with --no-me, the Model Exchange table) of the existing "
                         "hard_cases.json that this run does not redo")
    a = ap.parse_args(argv)
    names = [] if a.cases == "none" else a.cases.split(",") if a.cases else list(CASES)
    for n in names:
        if n not in CASES:
            ap.error(f"--cases: unknown case {n!r}; one of {', '.join(CASES)}")
    if not plate_bin().is_file():
        ap.error(f"{plate_bin()} not found: run cargo build --release first")
    with tempfile.TemporaryDirectory() as work:
        ctx = Ctx(Path(work), a.quick)
        cases = []
        for n in names:
            r = run_case(ctx, n)
            print(f"{'PASS' if r['passed'] else 'FAIL'} {n} ({r['wall_s']:.1f} s): {r['figure']}", flush=True)
            cases.append(r)
        me = None if a.no_me else me_table(ctx)
        prev_file = Path(a.out_dir) / "hard_cases" / "hard_cases.json"
        if a.update and prev_file.exists():
            prev = json.loads(prev_file.read_text())
            done = {c["name"]: c for c in cases}
            order = [c["name"] for c in prev["cases"]] + [n for n in done if n not in
                                                          {c["name"] for c in prev["cases"]}]
            old = {c["name"]: c for c in prev["cases"]}
            cases = [done.get(n, old.get(n)) for n in order]
            if me is None:
                me = prev.get("model_exchange")
        if me:
            for r in me["rows"] + me["limits"]:
                print(f"ME {r['config']} {r['scene']} rtol {r['rtol']:.0e} {r['nominals']}: w {_fmt(r['err_w'])} "
                      f"q {_fmt(r['err_q'])} {r['error'][:80]} ({r['wall_s']:.1f} s)", flush=True)
        write_report(Path(a.out_dir), cases, me, a.quick, argv)
    return 0 if all(c["passed"] for c in cases) else 1  # noqa: B023


if __name__ == "__main__":
    sys.exit(main())

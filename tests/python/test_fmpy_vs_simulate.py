"""Must-show 2: the paper's scene driven through fmpy (FMU2Slave, a custom
master loop) equals `plate simulate` of the same configuration.

Scene: default paper plate (ssss, stiffened, 3x3 modes), spin-up to
Ω = 2π rad/s with t* = 1 s, t_end = 2 s, communication step h = 1e-3 s,
q_start[1] = 0.1·plate.h = 0.002 m so that the plate moves. At each t_k the
master sets omega and omega_dot from the spin-up formula, then doStep(h).

The FMU's documented input model holds ω̇_k over [t_k, t_k + h] and
extrapolates ω linearly; the smooth scene of `plate simulate` does not. So
there are two comparisons:

* against a `plate simulate` **table** scene that reproduces the FMU's input
  model (ω linear, ω̇ held on each [t_k, t_{k+1} − δ], δ = 1e-7 s): the only
  difference left is the integrators' (rtol = 1e-8) —
  required max|Δq| ≤ 1e-6·max|q| (measured ≈ 2e-9·max|q|);
* against the **smooth spin-up** scene itself: the difference is the global
  error of `plate simulate` at rtol = 1e-8 plus the O(h) error of holding ω̇
  over a step (see the test's docstring for the numbers).
"""

from __future__ import annotations

import csv
import json
import math
import subprocess

import numpy as np
import pytest

from fmu_util import Instance, spinup

OMEGA_S = 2.0 * math.pi
T_RAMP = 1.0
T_END = 2.0
Q1_START = 0.002  # 0.1 · plate.h of the paper plate


def fmu_run(fmu, h: float):
    """Master loop through fmpy; returns times and rows of (q..., w_probe, qd...)."""
    n_steps = int(round(T_END / h))
    names = [f"q[{i}]" for i in range(1, fmu.n + 1)] + ["w_probe"] + [f"qd[{i}]" for i in range(1, fmu.n + 1)]
    with Instance(fmu, "scene") as inst:
        inst.init(q_start={1: Q1_START})
        s, vr = inst.slave, inst.vr
        vrs = [vr[n] for n in names]
        rows = [s.getReal(vrs)]
        ts = [0.0]
        for k in range(n_steps):
            t = k * h
            w, wd = spinup(t, OMEGA_S, T_RAMP)
            s.setReal([vr["omega"], vr["omega_dot"]], [w, wd])
            s.doStep(t, (k + 1) * h - t)
            rows.append(s.getReal(vrs))
            ts.append((k + 1) * h)
    return np.array(ts), np.array(rows), names


def simulate(plate, tmp_path, n: int, scene: dict, tag: str, solver: dict | None = None, outputs: str | None = None):
    cfg = {"initial": {"q": [Q1_START] + [0.0] * (n - 1)}}
    if solver:
        cfg["solver"] = solver
    cfg_path, scene_path, out = tmp_path / f"cfg_{tag}.json", tmp_path / f"scene_{tag}.json", tmp_path / f"out_{tag}.csv"
    cfg_path.write_text(json.dumps(cfg))
    scene_path.write_text(json.dumps(scene))
    r = subprocess.run(
        [str(plate), "simulate", "--config", str(cfg_path), "--scene", str(scene_path), "--out", str(out)]
        + (["--outputs", outputs] if outputs else []),
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, f"plate simulate failed: {r.stderr}"
    with open(out) as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    return header, data


def columns(header, data, names):
    return data[:, [header.index(n) for n in names]]


@pytest.fixture(scope="module")
def fmu_h1e3(default_fmu):
    return fmu_run(default_fmu, 1e-3)


def test_fmu_equals_simulate_with_same_input_model(default_fmu, plate, tmp_path, fmu_h1e3):
    """max|Δq| ≤ 1e-6·max|q|, max|Δqd| ≤ 1e-6·max|qd| and max|Δw_probe| ≤ 1e-6·max|w_probe| against a
    table scene that is the FMU's own input model (tolerance ≈ 100 × rtol;
    measured ≈ 2e-9 relative)."""
    ts, rows, names = fmu_h1e3
    h, delta = 1e-3, 1e-7
    n_steps = len(ts) - 1
    t_tab, w_tab, wd_tab = [], [], []
    for k in range(n_steps):
        t = k * h
        w, wd = spinup(t, OMEGA_S, T_RAMP)
        t_next = (k + 1) * h
        t_tab += [t, t_next - delta]
        w_tab += [w, w + wd * (t_next - delta - t)]
        wd_tab += [wd, wd]
    w_end, wd_end = spinup(T_END, OMEGA_S, T_RAMP)
    t_tab.append(T_END)
    w_tab.append(w_end)
    wd_tab.append(wd_end)
    scene = {"profile": "table", "t": t_tab, "omega": w_tab, "omega_dot": wd_tab, "t_end": T_END, "dt_out": h}
    header, data = simulate(plate, tmp_path, default_fmu.n, scene, "table")
    assert data.shape[0] == len(ts), "plate simulate and the FMU loop have different output grids"
    np.testing.assert_allclose(data[:, header.index("t")], ts, rtol=0, atol=1e-9)
    ref = columns(header, data, names)

    n = default_fmu.n
    q_fmu, q_sim = rows[:, :n], ref[:, :n]
    scale = np.abs(q_sim).max()
    assert scale > 0.5 * Q1_START, "no motion in the reference run"
    dq = np.abs(q_fmu - q_sim).max()
    print(f"same input model: max|q| = {scale:.6e}, max|dq| = {dq:.3e} ({dq / scale:.3e} relative)")
    assert dq <= 1e-6 * scale, f"FMU and plate simulate differ: max|dq| = {dq:.3e} > 1e-6·max|q| = {1e-6 * scale:.3e}"
    dw = np.abs(rows[:, n] - ref[:, n]).max()
    assert dw <= 1e-6 * np.abs(ref[:, n]).max(), f"w_probe differs by {dw:.3e}"
    dqd = np.abs(rows[:, n + 1:] - ref[:, n + 1:]).max()
    qd_scale = np.abs(ref[:, n + 1:]).max()
    print(f"same input model: max|dqd| = {dqd / qd_scale:.3e}·max|qd|, max|dw_probe| = {dw:.3e}")
    assert dqd <= 1e-6 * qd_scale, f"qd differs: {dqd:.3e} > 1e-6·max|qd| = {1e-6 * qd_scale:.3e}"
    # The comparison is not vacuous: q[1] oscillates through zero.
    assert np.ptp(q_sim[:, 0]) > Q1_START


def test_fmu_converges_to_smooth_spinup_scene(default_fmu, plate, tmp_path, fmu_h1e3):
    """Against the smooth spin-up scene of `plate simulate`.

    * same configuration (rtol = 1e-8): max|Δq| ≤ 5e-5·max|q| (measured
      ≈ 6.5e-6; dominated by the global error of `plate simulate` itself at
      rtol = 1e-8, ≈ 6.5e-6, plus the FMU's held-ω̇ error ≈ 3.4e-6);
    * against an accurate reference (`plate simulate` with rtol = 1e-12,
      atol = 1e-16) the FMU's error is the O(h) input-model error:
      ≤ 3e-5·max|q| at h = 1e-3 (measured ≈ 3.4e-6) and halving h shrinks it
      by a factor ≥ 1.5 (measured 2.0, first order).
    """
    scene = {"profile": "spinup", "omega_s": OMEGA_S, "t_ramp": T_RAMP, "t_end": T_END, "dt_out": 1e-3}
    ts, rows, names = fmu_h1e3
    header, data = simulate(plate, tmp_path, default_fmu.n, scene, "spinup")
    assert data.shape[0] == len(ts)
    n = default_fmu.n
    same = columns(header, data, names)[:, :n]
    header, data = simulate(plate, tmp_path, default_fmu.n, scene, "spinup_tight", solver={"rtol": 1e-12, "atol": 1e-16})
    exact = columns(header, data, names)[:, :n]
    scale = np.abs(exact).max()
    d_same = np.abs(rows[:, :n] - same).max()
    d1 = np.abs(rows[:, :n] - exact).max()
    ts2, rows2, _ = fmu_run(default_fmu, 5e-4)
    d2 = np.abs(rows2[::2, :n] - exact).max()
    print(f"smooth scene: max|q| = {scale:.6e}; vs same config {d_same / scale:.3e}; vs accurate: "
          f"h=1e-3 {d1 / scale:.3e}, h=5e-4 {d2 / scale:.3e} relative, ratio {d1 / d2:.2f}")
    assert d_same <= 5e-5 * scale, f"FMU vs plate simulate (same config): max|dq| = {d_same:.3e} > 5e-5·max|q|"
    assert d1 <= 3e-5 * scale, f"h=1e-3: max|dq| = {d1:.3e} > 3e-5·max|q|"
    assert d2 * 1.5 <= d1, f"error does not shrink with h: {d1:.3e} (h=1e-3) vs {d2:.3e} (h=5e-4)"


def test_simulate_outputs_selects_columns(plate, tmp_path):
    """`plate simulate --outputs` writes t and the listed columns (q = every
    q[i]), with the values of the default all-columns run bit for bit (the
    same integration; unselected outputs are simply not computed), and
    refuses an unknown column naming the allowed ones."""
    scene = {"profile": "spinup", "omega_s": 6.283, "t_ramp": 0.05, "t_end": 0.02, "dt_out": 1e-3}
    h_all, d_all = simulate(plate, tmp_path, 9, scene, "all")
    h_sel, d_sel = simulate(plate, tmp_path, 9, scene, "sel", outputs="J_eff,q,w_probe")
    assert h_sel == ["t"] + [f"q[{i}]" for i in range(1, 10)] + ["w_probe", "J_eff"]
    assert d_sel.shape == (21, len(h_sel))
    np.testing.assert_array_equal(d_sel, columns(h_all, d_all, h_sel))
    h_p, d_p = simulate(plate, tmp_path, 9, scene, "probe", outputs="w_probe")
    assert h_p == ["t", "w_probe"]
    np.testing.assert_array_equal(d_p, columns(h_all, d_all, h_p))
    cfg, sc = tmp_path / "cfg_all.json", tmp_path / "scene_all.json"
    r = subprocess.run([str(plate), "simulate", "--config", str(cfg), "--scene", str(sc), "--out", str(tmp_path / "x.csv"), "--outputs", "w_probe,tau"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "unknown column `tau`" in r.stderr and "tau_hub" in r.stderr, r.stderr

"""The level averaged (docs/model.md §4.12) through the FMU, driven from
fmpy: the paper's spin-up with q_start[1] = 0.1 h in Co-Simulation
against the level nonlinear (and the stiffened level, which misses the
frequency shift), Model Exchange (fmpy's CVode on the averaged equation)
against Co-Simulation (the split flow), and the FMU state round trip."""

from __future__ import annotations

import numpy as np
import fmpy
from fmu_util import pack_fmu, state_round_trip

H = 0.02
START = {"initial": {"q": [0.1 * H] + [0.0] * 8}}


def _spinup(t_end: float, dt: float = 1e-3):
    """The paper's spin-up (2π rad/s over 25 s) sampled every dt."""
    ws, tr = 2.0 * np.pi, 25.0
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    w = ws / tr * (t - tr / (2 * np.pi) * np.sin(2 * np.pi * t / tr))
    wd = ws / tr * (1.0 - np.cos(2 * np.pi * t / tr))
    return np.array(list(zip(t, w, wd)), dtype=[("time", float), ("omega", float), ("omega_dot", float)])


def _cs(plate, tmp_path, name: str, cfg: dict, t_end: float):
    fmu = pack_fmu(plate, cfg, tmp_path, name)
    return fmpy.simulate_fmu(str(fmu.path), fmi_type="CoSimulation", stop_time=t_end, output_interval=1e-3,
                             input=_spinup(t_end), output=["w_probe", "tau_hub", "q[1]"])


def test_averaged_follows_the_nonlinear_level_where_stiffened_does_not(plate, tmp_path):
    t_end = 0.2
    res = {lvl: _cs(plate, tmp_path, lvl, {"level": lvl, **START}, t_end) for lvl in ["averaged", "nonlinear", "stiffened"]}
    ref = res["nonlinear"]["w_probe"]
    peak = np.max(np.abs(ref))

    def err(lvl):
        a = res[lvl]["w_probe"]
        assert np.all(np.isfinite(a)), lvl
        return np.max(np.abs(a - ref)) / peak

    e_av, e_st = err("averaged"), err("stiffened")
    assert e_av < 0.01, f"averaged off the nonlinear level by {e_av:.2e} of the peak"
    assert e_st > 50 * e_av, f"stiffened {e_st:.2e} against averaged {e_av:.2e}"


def test_model_exchange_integrates_the_same_model(plate, tmp_path):
    t_end = 0.05
    fmu = pack_fmu(plate, {"level": "averaged", **START}, tmp_path, "me")
    cs = fmpy.simulate_fmu(str(fmu.path), fmi_type="CoSimulation", stop_time=t_end, output_interval=1e-3,
                           input=_spinup(t_end), output=["w_probe"])
    # rtol 1e-8: the start carries the free oscillation of the modes mode 1 drives (q[3] ~ 1.8e-7 m, from the waveform,
    # docs/model.md §4.12), which CVode at 1e-10 resolves with more than its 500 steps per 1 ms output interval
    me = fmpy.simulate_fmu(str(fmu.path), fmi_type="ModelExchange", stop_time=t_end, output_interval=1e-3,
                           input=_spinup(t_end), output=["w_probe"], relative_tolerance=1e-8)
    a, b = me["w_probe"], np.interp(me["time"], cs["time"], cs["w_probe"])
    peak = np.max(np.abs(b))
    err = np.max(np.abs(a - b)) / peak
    assert err < 1e-4, f"Model Exchange (CVode) off Co-Simulation (split flow) by {err:.2e} of the peak"


def test_averaged_fmu_state_round_trip_is_bit_for_bit(plate, tmp_path):
    fmu = pack_fmu(plate, {"level": "averaged", **START}, tmp_path, "state")
    u = _spinup(0.05)
    first, again = state_round_trip(fmu, lambda k: (u["omega"][k], u["omega_dot"][k]), ["w_probe", "q[1]", "qd[1]", "tau_hub"],
                                    10, 30)
    assert np.all(np.isfinite(first))
    assert first == again, f"{first} != {again}"

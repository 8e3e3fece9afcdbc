"""The exponential Runge-Kutta method (solver.method exprk) and the
membrane's balanced start (initial.membrane equilibrium) through the FMU,
driven from fmpy: Co-Simulation results against DOP853, the FMU state
round trip, and the in-plane start the FMU reports."""

from __future__ import annotations

import numpy as np
import fmpy
from fmpy.fmi2 import FMU2Slave

from fmu_util import pack_fmu, state_round_trip

H = 0.02
SMALL = {"level": "full", "modes": {"transverse": [1, 1], "inplane": [2, 2]}}
N = 9  # 1 transverse + 2 x 4 in-plane coordinates


def _cfg(method: str, membrane: str, rtol: float | None = None) -> dict:
    solver = {"method": method}
    if rtol is not None:
        solver["rtol"] = rtol
    return {**SMALL, "initial": {"q": [0.1 * H] + [0.0] * (N - 1), "membrane": membrane}, "solver": solver}


def _ramp(t_end: float):
    t = np.linspace(0.0, t_end, 11)
    wd = 40.0
    return np.array(list(zip(t, wd * t, np.full_like(t, wd))), dtype=[("time", float), ("omega", float), ("omega_dot", float)])


def test_exprk_follows_dop853_through_the_fmu(plate, tmp_path):
    t_end = 0.05
    out = ["w_probe", "tau_hub", "q[1]", "q[2]"]
    res = {}
    for name, cfg in {"exprk": _cfg("exprk", "equilibrium"), "ref": _cfg("dop853", "equilibrium", 1e-12)}.items():
        fmu = pack_fmu(plate, cfg, tmp_path, name)
        res[name] = fmpy.simulate_fmu(str(fmu.path), stop_time=t_end, output_interval=1e-3, input=_ramp(t_end), output=out)
    for v in out:
        a, b = res["exprk"][v], res["ref"][v]
        assert np.all(np.isfinite(a))
        peak = np.max(np.abs(b))
        assert peak > 0.0, v
        err = np.max(np.abs(a - b)) / peak
        assert err < 1e-6, f"{v}: exprk off DOP853 by {err:.2e} of its peak"


def _slave(fmu):
    md = fmu.md
    s = FMU2Slave(guid=md.guid, unzipDirectory=str(fmu.dir), modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return s, vr


def test_exprk_fmu_state_round_trip_is_bit_for_bit(plate, tmp_path):
    fmu = pack_fmu(plate, _cfg("exprk", "given"), tmp_path, "state")
    first, again = state_round_trip(fmu, lambda k: (40.0 * k * 1e-3, 40.0), ["w_probe", "q[2]", "qd[2]"], 10, 20)
    assert np.all(np.isfinite(first))
    assert first == again, f"{first} != {again}"


def test_membrane_start_in_the_fmu(plate, tmp_path):
    """With "given" the in-plane coordinates start at zero; with
    "equilibrium" at the membrane's balance under the bent plate (non-zero,
    negative foreshortening pulls the edges in), their rates at zero at rest."""
    starts = {}
    for membrane in ("given", "equilibrium"):
        fmu = pack_fmu(plate, _cfg("dop853", membrane), tmp_path, f"m_{membrane}")
        s, vr = _slave(fmu)
        starts[membrane] = (np.array(s.getReal([vr[f"q[{i}]"] for i in range(1, N + 1)])),
                            np.array(s.getReal([vr[f"qd[{i}]"] for i in range(1, N + 1)])))
        s.terminate()
        s.freeInstance()
    (qg, qdg), (qe, qde) = starts["given"], starts["equilibrium"]
    assert qg[0] == qe[0] == 0.1 * H
    assert np.all(qg[1:] == 0.0)
    assert np.max(np.abs(qe[1:])) > 1e-9, qe
    assert np.all(qde == 0.0) and np.all(qdg == 0.0)

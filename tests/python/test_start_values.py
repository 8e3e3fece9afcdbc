"""Start values q_start[i] / qd_start[i] set in initialization mode define
the initial state (a bug found while writing the must-show tests, now fixed)."""

import json
import zipfile

import pytest

from fmu_util import Instance, pack_fmu


def init_with(fmu, read_first: bool, name: str, value: float):
    with Instance(fmu, "start-values") as inst:
        s, vr = inst.slave, inst.vr
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        if read_first:
            s.getReal([vr["w_probe"]])  # legal: outputs may be read in initialization mode
        s.setReal([vr[f"{name}_start[1]"]], [value])
        s.exitInitializationMode()
        return s.getReal([vr[f"{name}[1]"], vr[f"{name}_start[1]"]])


@pytest.mark.parametrize("name,value", [("q", 0.002), ("qd", 0.5)])
def test_start_value_set_in_initialization_mode(default_fmu, name, value):
    state, param = init_with(default_fmu, False, name, value)
    assert param == value
    assert state == value, f"{name}[1] = {state} after exitInitializationMode, {name}_start[1] = {value}"


@pytest.mark.parametrize("name,value", [("q", 0.002), ("qd", 0.5)])
def test_start_value_set_after_reading_outputs_in_initialization_mode(default_fmu, name, value):
    state, param = init_with(default_fmu, True, name, value)
    assert param == value
    assert state == value, f"{name}[1] = {state} after exitInitializationMode, {name}_start[1] = {value}"


def test_default_atol_follows_the_packed_thickness(plate, tmp_path):
    """solver.atol defaults to 5e-11 x plate.h: a thin plate's FMU declares
    2.5e-13 as its start, names it in its resources, reads it back through
    fmpy, and keeps it when plate.h is set before initialisation."""
    fmu = pack_fmu(plate, {"plate": {"h": 0.005}, "modes": {"transverse": [1, 1]}}, tmp_path, "thin")
    var = next(v for v in fmu.md.modelVariables if v.name == "solver.atol")
    assert float(var.start) == 2.5e-13
    with zipfile.ZipFile(fmu.path) as z:
        packed = json.loads(z.read("resources/config.json"))
    assert packed["solver"]["atol"] == 2.5e-13
    with Instance(fmu, "atol") as inst:
        inst.init(params={"plate.h": 0.01})
        assert inst.get(["plate.h", "solver.atol"]) == [0.01, 2.5e-13]
        inst.set_inputs(1.0, 0.0)
        inst.step(1e-3)
        assert all(abs(x) < 1.0 for x in inst.get(["q[1]", "w_probe"]))

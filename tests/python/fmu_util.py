"""Helpers shared by the pytest suite and its subprocess scripts: packed FMUs,
fmpy instances with a recording logger, the paper's spin-up profile.

Nothing here knows expected results; it only drives the FMU.
"""

from __future__ import annotations

import ctypes
import itertools
import json
import math
import subprocess
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import fmpy
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2LastSuccessfulTime,
)
from fmpy.logging import addLoggerProxy

MODEL_IDENTIFIER = "RotatingPlate"

# fmi2Status
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
STATUS_NAMES = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


# --------------------------------------------------------------------------- packed FMUs


@dataclass
class PackedFmu:
    """An FMU file, its extracted directory and its model description."""

    path: Path
    dir: Path
    config: dict | None
    md: object = field(repr=False)

    @property
    def guid(self) -> str:
        return self.md.guid

    @property
    def vr(self) -> dict[str, int]:
        return {v.name: v.valueReference for v in self.md.modelVariables}

    @property
    def n(self) -> int:
        """Number of modal coordinates q[i]."""
        return sum(1 for v in self.md.modelVariables if v.name.startswith("q["))

    def q_vrs(self) -> list[int]:
        vr = self.vr
        return [vr[f"q[{i}]"] for i in range(1, self.n + 1)]

    def output_vrs(self) -> list[int]:
        return [v.valueReference for v in self.md.modelVariables if v.causality == "output"]

    @property
    def library(self) -> Path:
        return self.dir / "binaries" / fmpy.platform / (MODEL_IDENTIFIER + fmpy.sharedLibraryExtension)

    @property
    def resource_uri(self) -> str:
        return (self.dir / "resources").resolve().as_uri()


def pack_fmu(plate: Path, config: dict | None, out_dir: Path, name: str, subcommand: str = "fmu") -> PackedFmu:
    """`plate fmu [--config C.json] --out name.fmu` (or `plate drive-fmu ...`), extracted next to it."""
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu_path = out_dir / f"{name}.fmu"
    cmd = [str(plate), subcommand, "--out", str(fmu_path)]
    if config is not None:
        cfg_path = out_dir / f"{name}.json"
        cfg_path.write_text(json.dumps(config))
        cmd[2:2] = ["--config", str(cfg_path)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")
    unzip = out_dir / name
    with zipfile.ZipFile(fmu_path) as z:
        z.extractall(unzip)
    return PackedFmu(path=fmu_path, dir=unzip, config=config, md=read_model_description(str(fmu_path)))


def load_packed(fmu_dir: Path) -> PackedFmu:
    """A PackedFmu from an extracted directory (for subprocess scripts)."""
    fmu_dir = Path(fmu_dir)
    return PackedFmu(path=fmu_dir, dir=fmu_dir, config=None, md=read_model_description(str(fmu_dir)))


# --------------------------------------------------------------------------- logging

# fmpy's native logger proxy (it formats the variadic message with vsnprintf)
# forwards to ONE global Python logger; records are dispatched by the
# componentEnvironment pointer, which holds the Recorder's id.
_RECORDERS: dict[int, "Recorder"] = {}
_UNROUTED: list[tuple] = []
_ids = itertools.count(1)


def _dispatch(env, instance_name, status, category, message):
    rec = _RECORDERS.get(env or 0)
    entry = (
        (instance_name or b"").decode("utf-8", "replace"),
        int(status),
        (category or b"").decode("utf-8", "replace"),
        (message or b"").decode("utf-8", "replace"),
    )
    if rec is None:
        _UNROUTED.append(entry)
    else:
        rec.messages.append(entry)


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
_CALLOC = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(fmpy.free)


class Recorder:
    """fmi2CallbackFunctions whose logger records (instance, status, category, message)."""

    def __init__(self):
        self.id = next(_ids)
        self.messages: list[tuple[str, int, str, str]] = []
        cb = fmi2CallbackFunctions()
        cb.logger = _LOGGER
        cb.allocateMemory = _CALLOC
        cb.freeMemory = _FREE
        cb.componentEnvironment = self.id
        addLoggerProxy(ctypes.byref(cb))
        self.callbacks = cb
        _RECORDERS[self.id] = self

    def mark(self) -> int:
        return len(self.messages)

    def since(self, mark: int):
        return self.messages[mark:]

    def text(self, mark: int = 0) -> str:
        return "\n".join(f"[{STATUS_NAMES[s]}|{c}] {m}" for _, s, c, m in self.messages[mark:])


# --------------------------------------------------------------------------- instances


class Instance:
    """An FMU2Slave with a recording logger; use as a context manager."""

    def __init__(self, fmu: PackedFmu, name: str = "inst", guid: str | None = None, logging_on: bool = False):
        self.fmu = fmu
        self.vr = fmu.vr
        self.rec = Recorder()
        self.slave = FMU2Slave(
            guid=fmu.guid if guid is None else guid,
            unzipDirectory=str(fmu.dir),
            modelIdentifier=MODEL_IDENTIFIER,
            instanceName=name,
        )
        self._alive = False
        try:
            self.slave.instantiate(callbacks=self.rec.callbacks, loggingOn=logging_on)
        except Exception:
            self.slave.freeLibrary()
            raise
        self._alive = True
        self.t = 0.0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()

    def free(self):
        if self._alive:
            self._alive = False
            self.slave.freeInstance()

    # -- convenience
    def init(self, q_start: dict[int, float] | None = None, start: float = 0.0, params: dict[str, float] | None = None):
        s = self.slave
        s.setupExperiment(startTime=start)
        s.enterInitializationMode()
        if q_start:
            s.setReal([self.vr[f"q_start[{i}]"] for i in q_start], list(q_start.values()))
        if params:
            s.setReal([self.vr[k] for k in params], list(params.values()))
        s.exitInitializationMode()
        self.t = start

    def set_inputs(self, omega: float | None, omega_dot: float | None):
        vrs, vals = [], []
        if omega is not None:
            vrs.append(self.vr["omega"])
            vals.append(omega)
        if omega_dot is not None:
            vrs.append(self.vr["omega_dot"])
            vals.append(omega_dot)
        self.slave.setReal(vrs, vals)

    def step(self, h: float):
        self.slave.doStep(self.t, h)
        self.t += h

    def get(self, names) -> list[float]:
        return self.slave.getReal([self.vr[n] for n in names])

    def time(self) -> float:
        return self.slave.getRealStatus(fmi2LastSuccessfulTime)


def status_of(call) -> int:
    """Run `call()`; return the fmi2Status (fmpy raises on status > Warning)."""
    try:
        r = call()
    except FMICallException as e:
        return e.status
    return OK if r is None else int(r)


# --------------------------------------------------------------------------- scene


def spinup(t: float, omega_s: float, t_ramp: float) -> tuple[float, float]:
    """The paper's spin-up: ω = (Ω/t*)(t − (t*/2π) sin(2πt/t*)), ω̇ = (Ω/t*)(1 − cos(2πt/t*)) for 0 < t < t*."""
    if t >= t_ramp:
        return omega_s, 0.0
    if t <= 0.0:
        return 0.0, 0.0
    k = omega_s / t_ramp
    ph = 2.0 * math.pi * t / t_ramp
    return k * (t - t_ramp / (2.0 * math.pi) * math.sin(ph)), k * (1.0 - math.cos(ph))


def grid(t_end: float, h: float) -> list[float]:
    """Communication points k·h (computed by multiplication, no drift)."""
    n = int(round(t_end / h))
    return [k * h for k in range(n + 1)]


def run_segment(inst: Instance, k0: int, k1: int, h: float, omega_s: float = 2.0 * math.pi, t_ramp: float = 1.0):
    """Steps k0..k1-1 of the spin-up on the grid k·h (inputs from the
    formula at t_k); after each step the values of all outputs and of
    `omega`. Used by the FMU-state tests in both processes, so the two runs
    make exactly the same calls."""
    s, vr = inst.slave, inst.vr
    vrs = inst.fmu.output_vrs() + [vr["omega"], vr["omega_dot"]]
    rows = []
    for k in range(k0, k1):
        t = k * h
        w, wd = spinup(t, omega_s, t_ramp)
        s.setReal([vr["omega"], vr["omega_dot"]], [w, wd])
        s.doStep(t, (k + 1) * h - t)
        rows.append(s.getReal(vrs))
    return rows


def state_round_trip(fmu: PackedFmu, inputs, outs: list[str], k_save: int, k_end: int, h: float = 1e-3):
    """doSteps 0..k_save-1 with `inputs(k) -> (omega, omega_dot)`, fmi2GetFMUstate, the steps up to k_end, the
    outputs `outs`; then fmi2SetFMUstate and the same steps again. Returns both output lists (bit for bit
    equal when the state round trip is exact)."""
    with Instance(fmu, "round_trip") as inst:
        inst.init()
        s = inst.slave

        def run(k0: int, k1: int):
            for k in range(k0, k1):
                inst.set_inputs(*inputs(k))
                s.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            return inst.get(outs)

        run(0, k_save)
        state = s.getFMUstate()
        first = run(k_save, k_end)
        s.setFMUstate(state)
        again = run(k_save, k_end)
        s.freeFMUstate(state)
        s.terminate()
    return first, again

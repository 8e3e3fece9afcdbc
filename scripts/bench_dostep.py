#!/usr/bin/env python3
"""The FMU's work per fmi2DoStep against fmpy's own per-step overhead
(issue 4 target: work ≤ 1/10 of the overhead, so the unit is never the
bottleneck of an fmpy co-simulation).

Measured side by side in one run, on the paper's configuration (stiffened,
3×3 modes, q_start[1] = 0.1 h) and 1 ms communication steps along the
paper's spin-up (inputs omega, omega_dot set before every step):

* work: a ctypes loop that only calls fmi2SetReal (inputs) + fmi2DoStep +
  fmi2GetReal (outputs), minus the same loop on the `rigid`-level FMU
  (same calls, no integration): the time spent inside our code for the
  plate's dynamics;
* overhead: fmpy.simulate_fmu per communication step on the paper FMU
  minus the time of the same FMI calls made through ctypes (fmpy's input
  interpolation, recording, Python loop); simulate_fmu on the rigid FMU
  is shown as a lower bound.

Medians of --repeats runs of --steps steps each. Writes
docs/bench/dostep.md and dostep.json.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_common import machine_header, plate_bin  # noqa: E402


def spinup(t, omega_s=2 * math.pi, t_ramp=25.0):
    k = omega_s / t_ramp
    ph = 2 * math.pi * t / t_ramp
    return k * (t - t_ramp / (2 * math.pi) * math.sin(ph)), k * (1 - math.cos(ph))


def pack(cfg: dict, work: Path, name: str) -> Path:
    c, f = work / f"{name}.json", work / f"{name}.fmu"
    c.write_text(json.dumps(cfg))
    subprocess.run([str(plate_bin()), "fmu", "--config", str(c), "--out", str(f)], check=True, capture_output=True)
    return f


def ctypes_loop(fmu: Path, steps: int, h: float, outputs: list[str]) -> float:
    """Seconds per step of SetReal + DoStep (+ GetReal of `outputs`, if any) through ctypes."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = extract(str(fmu))
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    if "q_start[1]" in vr:
        s.setReal([vr["q_start[1]"]], [0.002])
    s.exitInitializationMode()
    lib = s.dll
    c = s.component
    in_vr = (ctypes.c_uint * 2)(vr["omega"], vr["omega_dot"])
    in_val = (ctypes.c_double * 2)()
    out_vr = (ctypes.c_uint * len(outputs))(*[vr[o] for o in outputs])
    out_val = (ctypes.c_double * len(outputs))()
    set_real, do_step, get_real = lib.fmi2SetReal, lib.fmi2DoStep, lib.fmi2GetReal
    for f in (set_real, get_real):
        f.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
        f.restype = ctypes.c_int
    do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    do_step.restype = ctypes.c_int
    t = 0.0
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * h
        in_val[0], in_val[1] = spinup(t)
        set_real(c, in_vr, 2, in_val)
        if do_step(c, t, h, 1) != 0:
            raise RuntimeError(f"doStep failed at t = {t}")
        if outputs:
            get_real(c, out_vr, len(outputs), out_val)
    el = time.perf_counter() - t0
    s.terminate()
    s.freeInstance()
    return el / steps


def fmpy_loop(fmu: Path, steps: int, h: float, outputs: list[str]) -> float:
    import fmpy
    t_end = steps * h
    ts = np.linspace(0, t_end, 201)
    sig = np.array([(t, *spinup(t)) for t in ts], dtype=[("time", float), ("omega", float), ("omega_dot", float)])
    start = {"q_start[1]": 0.002} if "rigid" not in fmu.name else {}
    t0 = time.perf_counter()
    fmpy.simulate_fmu(str(fmu), stop_time=t_end, step_size=h, output_interval=h, input=sig, output=outputs, start_values=start)
    return (time.perf_counter() - t0) / steps


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out-dir", default=str(ROOT / "docs" / "bench"))
    ap.add_argument("--methods", default="auto,dop853,cexp",
                    help="solver.method values of the paper FMU to measure side by side (the first is the one fmpy's overhead is measured with)")
    args = ap.parse_args(argv)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    h = 1e-3
    outs_plate = ["q[1]", "qd[1]", "w_probe", "tau_hub", "J_eff", "tau_state"]
    outs_rigid = ["tau_hub", "J_eff", "tau_state"]
    with tempfile.TemporaryDirectory() as td:
        work = Path(td)
        papers = {m: pack({} if m == "auto" else {"solver": {"method": m}}, work, f"paper_{m}") for m in methods}
        paper = papers[methods[0]]
        rigid = pack({"level": "rigid"}, work, "rigid")
        res = {k: [] for k in ("step_paper", "step_rigid", "ctypes_paper", "ctypes_rigid", "fmpy_rigid", "fmpy_paper")}
        for m in methods:
            res[f"step_{m}"] = []
            res[f"ctypes_{m}"] = []
        # the series alternate inside each repeat, so load changes hit all alike
        for _ in range(args.repeats):
            res["step_paper"].append(ctypes_loop(paper, args.steps, h, []))
            res["step_rigid"].append(ctypes_loop(rigid, args.steps, h, []))
            res["ctypes_paper"].append(ctypes_loop(paper, args.steps, h, outs_plate))
            res["ctypes_rigid"].append(ctypes_loop(rigid, args.steps, h, outs_rigid))
            res["fmpy_rigid"].append(fmpy_loop(rigid, args.steps, h, outs_rigid))
            res["fmpy_paper"].append(fmpy_loop(paper, args.steps, h, outs_plate))
            for m in methods:
                res[f"step_{m}"].append(ctypes_loop(papers[m], args.steps, h, []))
                res[f"ctypes_{m}"].append(ctypes_loop(papers[m], args.steps, h, outs_plate))
    med = {k: statistics.median(v) for k, v in res.items()}
    work_s = med["step_paper"] - med["step_rigid"]
    work_out_s = med["ctypes_paper"] - med["ctypes_rigid"]
    # fmpy's own time per step when it drives the paper FMU: its total
    # minus the time spent inside the FMU's functions (the same calls
    # through ctypes, measured above)
    overhead = med["fmpy_paper"] - med["ctypes_paper"]
    ratio = work_s / overhead
    ratio_out = work_out_s / overhead
    per_method = {m: {"work_s": med[f"step_{m}"] - med["step_rigid"], "work_with_outputs_s": med[f"ctypes_{m}"] - med["ctypes_rigid"]} for m in methods}
    for m, v in per_method.items():
        v["ratio"] = v["work_s"] / overhead
        v["ratio_with_outputs"] = v["work_with_outputs_s"] / overhead
    doc = {"header": machine_header("bench_dostep.py", sys.argv[1:]), "h": h, "steps": args.steps, "runs": res, "median": med,
           "methods": methods, "per_method": per_method,
           "work_per_step_s": work_s, "fmpy_overhead_per_step_s": overhead, "ratio": ratio,
           "work_with_outputs_per_step_s": work_out_s, "ratio_with_outputs": ratio_out}
    (out / "dostep.json").write_text(json.dumps(doc, indent=1))
    L = ["# One fmi2DoStep against fmpy's per-step overhead", "", doc["header"].replace("\n", " "), "",
         f"Paper configuration (stiffened, 3×3), 1 ms steps along the paper's spin-up, {args.steps} steps, median of {args.repeats} runs; "
         f"the paper FMU below uses solver.method = {methods[0]}.", "",
         "| measurement | µs per step |", "|---|---|",
         f"| ctypes SetReal(omega, omega_dot) + DoStep, paper FMU | {med['step_paper'] * 1e6:.2f} |",
         f"| same calls, rigid-level FMU (no integration) | {med['step_rigid'] * 1e6:.2f} |",
         f"| **the plate's work per doStep** (difference) | **{work_s * 1e6:.2f}** |",
         f"| ctypes SetReal + DoStep + GetReal({', '.join(outs_plate)}), paper FMU | {med['ctypes_paper'] * 1e6:.2f} |",
         f"| same calls, rigid-level FMU (GetReal of tau_hub, J_eff, tau_state) | {med['ctypes_rigid'] * 1e6:.2f} |",
         f"| the plate's work per doStep with its outputs (difference) | {work_out_s * 1e6:.2f} |",
         f"| fmpy.simulate_fmu per step, paper FMU (6 outputs recorded) | {med['fmpy_paper'] * 1e6:.1f} |",
         f"| **fmpy's own overhead per step** (fmpy total − time inside the FMU's calls) | **{overhead * 1e6:.1f}** |",
         f"| fmpy.simulate_fmu per step, rigid FMU (3 outputs; a lower bound of fmpy's overhead) | {med['fmpy_rigid'] * 1e6:.1f} |", "",
         f"doStep work / fmpy overhead = **{ratio:.3f}** (target ≤ 0.1); with the six outputs read (one torque evaluation for tau_hub; J_eff analytic at the stiffened level, "
         f"a few products more) {ratio_out:.3f}.", "",
         "Per solver.method (same loops, measured in the same repeats; work = paper FMU − rigid FMU):", "",
         "| solver.method | work per doStep (µs) | / fmpy overhead | work with the 6 outputs (µs) | / fmpy overhead |", "|---|---|---|---|---|"]
    for m, v in per_method.items():
        L.append(f"| {m} | {v['work_s'] * 1e6:.2f} | {v['ratio']:.3f} | {v['work_with_outputs_s'] * 1e6:.2f} | {v['ratio_with_outputs']:.3f} |")
    L.append("")
    (out / "dostep.md").write_text("\n".join(L))
    print("\n".join(L))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

#!/usr/bin/env python3
"""The von Karman levels' speed (issue 12), this tree against a baseline
revision of the repository, measured side by side in one run (issue 12
targets in brackets):

(a) paper scene at level nonlinear, 3x3 modes, first --t-end s of the
    spin-up (x3(0) = 0.1 h): error of w_probe against DOP853 at rtol 1e-13
    (this tree) and cost (the "run" that `plate simulate --outputs
    w_probe` reports) per simulated second over an rtol sweep of DOP853,
    for both binaries, interleaved; the cost of each at error 1e-6 on its
    Pareto front and their ratio [baseline / this >= 20]; the error and
    cost at the default tolerances; the same with every output written
    (`--outputs all`, one row per ms) at the default tolerances;
(b) one 1 ms fmi2DoStep of the paper scene (q_start[1] = 0.1 h, spin-up
    inputs) at the levels stiffened and nonlinear (solver.method auto), for
    both trees, and at the level averaged (this tree): work per step (ctypes SetReal + DoStep, and with GetReal of
    w_probe, tau_hub, J_eff, tau_state, minus the same loop on the
    rigid-level FMU) against fmpy's per-step overhead, a plain FMU2Slave
    loop of setReal/doStep/getReal on the rigid FMU minus the same calls
    from C (scripts/dostep_loop.c, gcc) [stiffened <= 0.1, nonlinear <= 1];
(c) level full, 3x3 transverse + the default 10x10 per in-plane field (209
    dofs), the paper's spin-up with x3(0) = 0.1 h, first --full-t-end s,
    DOP853 at the default tolerances: cost per simulated second of both
    trees and the largest difference of their w_probe (the same method:
    only the rhs evaluation differs), and of the independent SciPy
    implementation (scripts/pyplate.py, DOP853 at the same tolerances)
    [ahead of the SciPy peer];
(e) level full as in (c), first --exprk-t-end s: the exponential
    Runge-Kutta method (solver.method exprk) over an rtol sweep against
    DOP853 of both trees at the default tolerances, every error against
    DOP853 at rtol 1e-12 (this tree); exprk's cost at error 1e-6 on its
    Pareto front and its ratio to the baseline [>= 100] and to the SciPy
    peer of (c) [ahead]; one 1 ms fmi2DoStep at the level full from C
    (--full-steps steps) for DOP853 (auto) and exprk [<= 10 ms]; and
    the ringing membrane: one transverse mode with the same in-plane
    basis, first --exprk-one-t-end s, from the given (ringing) start and
    from the membrane's balance; and exprk's error against the amplitude
    (1×1 + 2×2 in-plane, constant speed, q[1] = 0.1, 1 and 5 h, the
    membrane as given and at its balance, first --exprk-amp-t-end s)
    beside DOP853's;
(d) level nonlinear against the transverse mode count n = k² (k = 1 …
    --kmax), the scene of docs/bench/scaling.md (constant speed ω₁/3,
    every mode at 1e-3 h), DOP853 at rtol 1e-8: cost per simulated second
    of both trees and its log-log slope over n >= 4 [<= 2];
(f) the level averaged (this tree only; docs/model.md §4.12): on the
    scene of (a), the modelling error of w_probe against the level
    nonlinear (DOP853 at rtol 1e-13) over the first 0.1, 0.5 and --t-end
    s and the cost per simulated second, beside the levels stiffened and
    nonlinear; on the scene of (d), its error against the nonlinear level
    over (d)'s window and its cost per simulated second over 1 s with
    1 ms outputs (the FMU's communication interval) against n, with the
    log-log slope [<= 2]. Its 1 ms doStep is a row of (b);
(g) the default atol (issue 12, item 2): on the scene of (a), level
    nonlinear at its default rtol and method, atol from the default
    5e-11 h (1e-12 m) up to 1e-7 h: error of w_probe against the reference
    of (a), cost per simulated second, steps and rejected steps; and on
    plates of h = 0.005 and 0.08 m (x3(0) = 0.1 h), the default against
    1e-12 m kept;
(h) what the level averaged's modelling error on the scene of (a) is
    made of, over its first --h-t-end s: each modal coordinate's share of
    the w_probe error and mode 1's frequency at both levels.

The baseline (--baseline, default the last commit before the condensed
pair form) is checked out into a git worktree under --cache and built
there once (`cargo build --release`, a few minutes). Writes
--out-dir/nonlinear.md and nonlinear.json (default docs/bench). Usage:

    .venv/bin/python scripts/bench_nonlinear.py           # ~20 min on 2 shared cores (+ the baseline build)
    .venv/bin/python scripts/bench_nonlinear.py --quick   # a few minutes
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_common as bc  # noqa: E402
import bench_dostep as bd  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
H = 0.02  # the paper plate's thickness (m), plate.h's default
THICKNESSES = (0.005, 0.08)  # (g): plates beside the paper's, each with the default atol and with 1e-12 m
PAPER = {"profile": "spinup", "omega_s": 2 * math.pi, "t_ramp": 25.0}
OUTS = ["w_probe", "tau_hub", "J_eff", "tau_state"]
RIGID_OUTS = ["tau_hub", "J_eff", "tau_state"]


def build_baseline(rev: str, cache: Path, log) -> Path:
    """The `plate` binary of revision `rev`, built in a worktree under `cache` (reused when present)."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", rev], check=True, capture_output=True, text=True).stdout.strip()
    wt = cache / f"baseline-{sha}"
    exe = wt / "target" / "release" / "plate"
    if not exe.exists():
        if not wt.exists():
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt), sha], check=True, capture_output=True)
        log(f"building the baseline {sha} in {wt} (cargo build --release)")
        env = {k: v for k, v in os.environ.items() if k != "CARGO_TARGET_DIR"}
        subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=wt, check=True, env=env)
    return exe


class Binary:
    """Runs bench_common / bench_dostep helpers with PLATE_BIN set to `exe` (they read it at each call)."""

    def __init__(self, exe: Path):
        self.exe = exe

    def __enter__(self):
        self.old = os.environ.get("PLATE_BIN")
        os.environ["PLATE_BIN"] = str(self.exe)

    def __exit__(self, *a):
        if self.old is None:
            os.environ.pop("PLATE_BIN", None)
        else:
            os.environ["PLATE_BIN"] = self.old


def with_rtol(cfg: dict, rtol: float | None, atol: float | None = None) -> dict:
    c = json.loads(json.dumps(cfg))
    s = {"method": "dop853"}
    if rtol is not None:
        s["rtol"] = rtol
    if atol is not None:
        s["atol"] = atol
    c["solver"] = s
    return c


def accuracy_run(args, exe: Path, cfg: dict, scene: dict, ref: dict, where: Path, columns: str | None = None, **labels) -> dict:
    """`plate simulate --outputs COLUMNS` (default w_probe) of `cfg` with binary `exe` (medians of the repeats): a row with `labels`, the error of w_probe
    against `ref` (max |w − w_ref| / max |w_ref| at the output points), the cost per simulated second, steps and rhs."""
    with Binary(exe):
        r = bc.measure(lambda: bc.run_plate(cfg, scene, where, args.timeout, *([columns] if columns else [])), args.repeats, 20.0)
    ok = bool(r.get("ok"))
    e = bc.rel_err(ref["data"]["t"], ref["data"]["w_probe"], r["data"]["t"], r["data"]["w_probe"]) if ok else None
    return {**labels, "ok": ok, "error": e, "cost_per_s": r["run_s"] / scene["t_end"] if ok else None,
            "steps": r.get("steps"), "rejected": r.get("rejected"), "rhs": r.get("nfev"), "atol_in_force": r.get("atol")}


def paper_reference(args, exe: Path, work: Path, tag: str) -> tuple[dict, dict, dict]:
    """The scene of (a): its configuration (level nonlinear 3×3, x3(0) = 0.1 h), scene (--t-end s, 1 ms outputs) and the
    reference run of `exe` (DOP853 at rtol 1e-13)."""
    cfg = {"level": "nonlinear", "initial": {"q": [0.1 * H] + [0.0] * 8}}
    scene = {**PAPER, "t_end": args.t_end, "dt_out": 1e-3}
    with Binary(exe):
        ref = bc.run_plate(with_rtol(cfg, 1e-13, 1e-17), scene, work / f"{tag}_ref", args.timeout)
    return cfg, scene, ref


def part_a(args, bins: dict, work: Path, log) -> dict:
    cfg, scene, ref = paper_reference(args, bins["this"], work, "a")
    if not ref.get("ok"):
        return {"error": "reference failed: " + ref.get("error", "")}
    rtols = [1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 1e-6, 1e-7, 1e-8, 1e-10] if not args.quick else [1e-4, 1e-6, 1e-8]
    runs = []
    for rtol in rtols + [None]:
        for name, exe in bins.items():  # interleaved: load changes hit both alike
            for outputs in (["w_probe"] if rtol is not None else ["w_probe", "all"]):
                row = accuracy_run(args, exe, with_rtol(cfg, rtol), scene, ref, work / f"a_{name}_{rtol}_{outputs}", outputs,
                                   tree=name, rtol=rtol, outputs=outputs)
                e = row["error"]
                runs.append(row)
                log(f"  (a) {name} rtol {rtol if rtol is not None else 'default'} --outputs {outputs}: error {bc.fmt(e, '.2e')}, "
                    f"{bc.fmt(row['cost_per_s'], '.3g')} s/s, {row['steps']} steps, {row['rhs']} rhs")
    at = {}
    for name in bins:
        rows = [x for x in runs if x["tree"] == name and x["ok"] and x["rtol"] is not None]
        c, kind = bc.cost_at([x["error"] for x in rows], [x["cost_per_s"] for x in rows], 1e-6)
        at[name] = {"cost": c, "kind": kind}
    ratio = at["baseline"]["cost"] / at["this"]["cost"] if at["this"]["cost"] and at["baseline"]["cost"] else None
    return {"scene": scene, "cfg": cfg, "ref_run_s": ref["run_s"], "runs": runs, "cost_at_1e-6": at, "ratio_at_1e-6": ratio}


def part_c(args, bins: dict, work: Path, log) -> dict:
    q = [0.0] * 209
    q[0] = 0.1 * H
    cfg = with_rtol({"level": "full", "initial": {"q": q}}, None)
    scene = {**PAPER, "t_end": args.full_t_end, "dt_out": args.full_t_end / 5}
    res = {}
    for name, exe in bins.items():
        with Binary(exe):
            r = bc.measure(lambda: bc.run_plate(cfg, scene, work / f"c_{name}", args.timeout), args.repeats, 20.0)
        res[name] = r
        log(f"  (c) {name}: {bc.fmt(r['run_s'] / scene['t_end'] if r.get('ok') else None, '.4g')} s/s, {r.get('steps')} steps, {r.get('nfev')} rhs")
    if not all(r.get("ok") for r in res.values()):
        return {"error": "; ".join(r.get("error", "") for r in res.values())}
    # the independent SciPy implementation (scripts/pyplate.py), DOP853 at the same tolerances
    peer = bc.measure(lambda: bc.run_pyplate(cfg, scene, "DOP853", 1e-8, 1e-12, work / "c_peer", args.timeout), args.repeats, 20.0)
    log(f"  (c) scipy peer: {bc.fmt(peer['run_s'] / scene['t_end'] if peer.get('ok') else None, '.4g')} s/s, {peer.get('nfev')} rhs"
        + ("" if peer.get("ok") else " failed: " + peer.get("error", "")))
    dw = max(abs(a - b) for a, b in zip(res["this"]["data"]["w_probe"], res["baseline"]["data"]["w_probe"]))
    scale = max(abs(b) for b in res["baseline"]["data"]["w_probe"])
    out = {"scene": scene, "cost_per_s": {k: r["run_s"] / scene["t_end"] for k, r in res.items()},
           "steps": {k: r["steps"] for k, r in res.items()}, "rhs": {k: r["nfev"] for k, r in res.items()},
           "w_probe_rel_diff": dw / scale}
    if peer.get("ok"):
        dp = max(abs(a - b) for a, b in zip(res["this"]["data"]["w_probe"], peer["data"]["w_probe"]))
        out["peer"] = {"cost_per_s": peer["run_s"] / scene["t_end"], "rhs": peer["nfev"], "w_probe_rel_diff": dp / scale}
    return out


def part_e(args, bins: dict, work: Path, log) -> dict:
    q = [0.0] * 209
    q[0] = 0.1 * H
    base = {"level": "full", "initial": {"q": q}}
    scene = {**PAPER, "t_end": args.exprk_t_end, "dt_out": args.exprk_t_end / 10}
    T = scene["t_end"]
    with Binary(bins["this"]):
        ref = bc.run_plate(with_rtol(base, 1e-12), scene, work / "e_ref", args.timeout)
    if not ref.get("ok"):
        return {"error": "reference failed: " + ref.get("error", "")}
    runs = []
    cases = [("this", "dop853", None), ("baseline", "dop853", None)] + [("this", "exprk", r) for r in
                                                                        ([1e-3, 1e-4, 1e-5, 1e-6, 1e-8] if not args.quick else [1e-4, 1e-6])]
    for tree, method, rtol in cases:
        cfg = with_rtol(base, rtol)
        cfg["solver"]["method"] = method
        row = accuracy_run(args, bins[tree], cfg, scene, ref, work / f"e_{tree}_{method}_{rtol}", tree=tree, method=method, rtol=rtol)
        e = row["error"]
        runs.append(row)
        log(f"  (e) {tree} {method} rtol {rtol if rtol is not None else 'default'}: error {bc.fmt(e, '.2e')}, "
            f"{bc.fmt(row['cost_per_s'], '.3g')} s/s, {row['steps']} steps, {row['rhs']} rhs")
    ex = [x for x in runs if x["method"] == "exprk" and x["ok"]]
    c, kind = bc.cost_at([x["error"] for x in ex], [x["cost_per_s"] for x in ex], 1e-6)
    # the same from the membrane's balance (initial.membrane = "equilibrium"), against its own reference
    eq = {**base, "initial": {**base["initial"], "membrane": "equilibrium"}}
    with Binary(bins["this"]):
        ref_eq = bc.run_plate(with_rtol(eq, 1e-12), scene, work / "e_ref_eq", args.timeout)
    runs_eq = []
    if ref_eq.get("ok"):
        for method, rtol in [("dop853", None), ("exprk", 1e-4), ("exprk", 1e-6), ("exprk", None)]:
            cfg = with_rtol(eq, rtol)
            cfg["solver"]["method"] = method
            row = accuracy_run(args, bins["this"], cfg, scene, ref_eq, work / f"e_eq_{method}_{rtol}", method=method, rtol=rtol)
            e = row["error"]
            runs_eq.append(row)
            log(f"  (e) membrane equilibrium, {method} rtol {rtol if rtol is not None else 'default'}: error {bc.fmt(e, '.2e')}, "
                f"{bc.fmt(row['cost_per_s'], '.3g')} s/s, {row['steps']} steps")
    # one transverse mode and the in-plane basis of the scene above (10 × 10 per field): no resolved mode bounds exprk's step (its cap ω₁h ≤ 1 is 0.64 ms),
    # so the lowest in-plane modes (from 2.6e4 rad/s) are stepped over at ωh of order one; from the given start they ring
    runs_one = []
    scene_one = {**PAPER, "t_end": args.exprk_one_t_end, "dt_out": 1e-3}
    for membrane in ("given", "equilibrium"):
        one = {"level": "full", "modes": {"transverse": [1, 1], "inplane": [10, 10]}, "initial": {"q": [0.1 * H] + [0.0] * 200, "membrane": membrane}}
        with Binary(bins["this"]):
            ref_one = bc.run_plate(with_rtol(one, 1e-12), scene_one, work / f"e_ref_one_{membrane}", args.timeout)
        if not ref_one.get("ok"):
            log(f"  (e) 1x1, membrane {membrane}: reference failed: {ref_one.get('error', '')}")
            continue
        for method, rtol in [("dop853", None), ("exprk", 1e-3), ("exprk", 1e-4), ("exprk", None)]:
            cfg = with_rtol(one, rtol)
            cfg["solver"]["method"] = method
            row = accuracy_run(args, bins["this"], cfg, scene_one, ref_one, work / f"e_one_{membrane}_{method}_{rtol}",
                               membrane=membrane, method=method, rtol=rtol)
            runs_one.append(row)
            log(f"  (e) 1x1, membrane {membrane}, {method} rtol {rtol if rtol is not None else 'default'}: error {bc.fmt(row['error'], '.2e')}, "
                f"{bc.fmt(row['cost_per_s'], '.3g')} s/s, {row['steps']} steps")
    # exprk's error against the amplitude: a small in-plane basis (1×1 + 2×2 per field), constant speed 2π rad/s,
    # q[1] = A h, the membrane as given (it rings) and at its balance. DOP853's step is held there by the in-plane modes'
    # stability limit, so its local errors lie far below its tolerance; exprk's stay within its tolerance and, where the
    # membrane rings, add up over the steps, and the von Kármán remainder grows as A².
    runs_amp = []
    scene_amp = {"profile": "constant", "omega": 2 * math.pi, "t_end": args.exprk_amp_t_end, "dt_out": args.exprk_amp_t_end / 200}
    for membrane in ("given", "equilibrium"):
        for amp in (0.1, 1.0, 5.0):
            small = {"level": "full", "modes": {"transverse": [1, 1], "inplane": [2, 2]},
                     "initial": {"q": [amp * H] + [0.0] * 8, "membrane": membrane}}
            with Binary(bins["this"]):
                ref_amp = bc.run_plate(with_rtol(small, 1e-12, 1e-16), scene_amp, work / f"e_ref_amp_{membrane}_{amp}", args.timeout)
            if not ref_amp.get("ok"):
                log(f"  (e) A/h = {amp}, membrane {membrane}: reference failed: {ref_amp.get('error', '')}")
                continue
            for method, rtol in [("dop853", None), ("exprk", None), ("exprk", 1e-6)]:
                cfg = with_rtol(small, rtol)
                cfg["solver"]["method"] = method
                row = accuracy_run(args, bins["this"], cfg, scene_amp, ref_amp, work / f"e_amp_{membrane}_{amp}_{method}_{rtol}",
                                   membrane=membrane, amp=amp, method=method, rtol=rtol)
                runs_amp.append(row)
                log(f"  (e) A/h = {amp}, membrane {membrane}, {method} rtol {rtol if rtol is not None else 'default'}: error "
                    f"{bc.fmt(row['error'], '.2e')}, {bc.fmt(row['cost_per_s'], '.3g')} s/s, {row['steps']} steps")
    # one 1 ms doStep from C: DOP853 (auto) and exprk at the default rtol, exprk at 1e-4
    fmus = {}
    with Binary(bins["this"]):
        fmus["dop853 (auto), default rtol"] = bd.pack({"level": "full"}, work, "e_fmu_dop853")
        fmus["exprk, default rtol"] = bd.pack({"level": "full", "solver": {"method": "exprk"}}, work, "e_fmu_exprk")
        fmus["exprk, rtol 1e-4"] = bd.pack({"level": "full", "solver": {"method": "exprk", "rtol": 1e-4}}, work, "e_fmu_exprk4")
    exe = bd_c_loop(work)
    # the first doStep pays exprk's modes: timed alone, and the later steps as
    # the difference of an N-step and a 1-step run
    n = args.full_steps
    first = {k: statistics.median([c_loop(exe, f, 1, 1e-3, []) for _ in range(args.repeats)]) for k, f in fmus.items()}
    whole = {k: statistics.median([c_loop(exe, f, n, 1e-3, []) for _ in range(args.repeats)]) for k, f in fmus.items()}
    dostep = {k: (n * whole[k] - first[k]) / (n - 1) for k in fmus}
    for k in fmus:
        log(f"  (e) doStep {k}: first {first[k] * 1e3:.2f} ms, then {dostep[k] * 1e3:.2f} ms")
    return {"scene": scene, "ref_run_s": ref["run_s"], "runs": runs, "exprk_cost_at_1e-6": {"cost": c, "kind": kind}, "runs_eq": runs_eq,
            "scene_one": scene_one, "runs_one": runs_one, "scene_amp": scene_amp, "runs_amp": runs_amp, "dostep_steps": n, "dostep_first_s": first, "dostep_s": dostep}


def part_d(args, bins: dict, work: Path, log) -> dict:
    """Level nonlinear, transverse grids k × k (n = k²), constant speed ω₁/3,
    every mode displaced by 1e-3 h (docs/bench/scaling.md's scene), DOP853
    at rtol 1e-8: cost per simulated second of both trees against n."""
    rows = []
    for k in range(1, args.kmax + 1):
        n = k * k
        cfg = {"level": "nonlinear", "modes": {"transverse": [k, k]}, "initial": {"q": [1e-3 * H] * n},
               "solver": {"method": "dop853", "rtol": 1e-8}}
        with Binary(bins["this"]):
            w = bc.plate_modes(cfg, 0.0, work)["frequencies"][0] / 3.0
        scene = {"profile": "constant", "omega": w, "t_end": args.scaling_t_end, "dt_out": args.scaling_t_end / 10}
        for name, exe in bins.items():
            with Binary(exe):
                r = bc.measure(lambda: bc.run_plate(cfg, scene, work / f"d_{name}_{k}", args.timeout), args.repeats, 20.0)
            row = {"tree": name, "n": n, "ok": bool(r.get("ok")), "cost_per_s": r["run_s"] / scene["t_end"] if r.get("ok") else None,
                   "steps": r.get("steps"), "rhs": r.get("nfev")}
            row["per_rhs_s"] = row["cost_per_s"] * scene["t_end"] / row["rhs"] if r.get("ok") and row["rhs"] else None
            rows.append(row)
            log(f"  (d) {name} n = {n}: {bc.fmt(row['cost_per_s'], '.3g')} s/s, {row['steps']} steps, {row['rhs']} rhs")
    slopes = {}
    for name in bins:
        pts = [(r["n"], r["cost_per_s"], r["per_rhs_s"]) for r in rows if r["tree"] == name and r["ok"] and r["n"] >= 4]
        if len(pts) >= 2:
            ln = [math.log(p[0]) for p in pts]
            slopes[name] = {"per_sim_s": fit(ln, [math.log(p[1]) for p in pts]), "per_rhs": fit(ln, [math.log(p[2]) for p in pts])}
    return {"t_end": args.scaling_t_end, "rows": rows, "slopes": slopes}


def part_f(args, bins: dict, work: Path, log) -> dict:
    exe = bins["this"]
    cfg, scene, ref = paper_reference(args, exe, work, "f")
    if not ref.get("ok"):
        return {"error": "reference failed: " + ref.get("error", "")}
    windows = [w for w in (0.1, 0.5) if w < scene["t_end"]] + [scene["t_end"]]
    cases = [("averaged", "auto", None), ("averaged", "dop853", 1e-10), ("stiffened", "auto", None), ("nonlinear", "auto", None),
             ("nonlinear", "dop853", 1e-3)]
    runs = []
    t_ref, w_ref = np.asarray(ref["data"]["t"]), np.asarray(ref["data"]["w_probe"])
    for level, method, rtol in cases:
        c = {**cfg, "level": level, "solver": {"method": method, **({"rtol": rtol} if rtol is not None else {})}}
        with Binary(exe):
            r = bc.measure(lambda: bc.run_plate(c, scene, work / f"f_{level}_{method}", args.timeout), args.repeats, 20.0)
        row = {"level": level, "method": method, "rtol": rtol, "ok": bool(r.get("ok")),
               "cost_per_s": r["run_s"] / scene["t_end"] if r.get("ok") else None, "steps": r.get("steps"), "rhs": r.get("nfev")}
        if row["ok"]:
            w = np.asarray(r["data"]["w_probe"])
            row["errors"] = {f"{win:g}": float(np.max(np.abs(w - w_ref)[t_ref <= win + 1e-12]) / np.max(np.abs(w_ref))) for win in windows}
        runs.append(row)
        log(f"  (f) {level} {method} rtol {rtol}: errors {row.get('errors')}, {bc.fmt(row['cost_per_s'], '.3g')} s/s")
    rows = []
    for k in range(1, args.kmax + 1):
        n = k * k
        base = {"modes": {"transverse": [k, k]}, "initial": {"q": [1e-3 * H] * n}}
        with Binary(exe):
            w1 = bc.plate_modes({**base, "level": "nonlinear"}, 0.0, work)["frequencies"][0] / 3.0
        short = {"profile": "constant", "omega": w1, "t_end": args.scaling_t_end, "dt_out": args.scaling_t_end / 10}
        long = {"profile": "constant", "omega": w1, "t_end": 1.0, "dt_out": 1e-3}
        with Binary(exe):
            nl = bc.run_plate({**base, "level": "nonlinear", "solver": {"method": "dop853", "rtol": 1e-10}}, short, work / f"f_nl_{k}", args.timeout)
            av = bc.run_plate({**base, "level": "averaged"}, short, work / f"f_av_{k}", args.timeout)
            r = bc.measure(lambda: bc.run_plate({**base, "level": "averaged"}, long, work / f"f_avl_{k}", args.timeout), args.repeats, 20.0)
        ok = bool(nl.get("ok") and av.get("ok") and r.get("ok"))
        e = bc.rel_err(nl["data"]["t"], nl["data"]["w_probe"], av["data"]["t"], av["data"]["w_probe"]) if ok else None
        row = {"n": n, "ok": ok, "error": e, "cost_per_s": r["run_s"] if r.get("ok") else None, "steps": r.get("steps"), "rhs": r.get("nfev")}
        rows.append(row)
        log(f"  (f) averaged n = {n}: error {bc.fmt(e, '.2e')} against nonlinear over {short['t_end']} s, {bc.fmt(row['cost_per_s'], '.3g')} s/s")
    pts = [(r["n"], r["cost_per_s"]) for r in rows if r["ok"] and r["n"] >= 4]
    slope = fit([math.log(p[0]) for p in pts], [math.log(p[1]) for p in pts]) if len(pts) >= 2 else None
    return {"scene": scene, "runs": runs, "windows": windows, "scaling": rows, "scaling_t_end": args.scaling_t_end, "slope": slope}


def zero_crossings(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The times where x changes sign, by linear interpolation."""
    i = np.where(np.sign(x[:-1]) * np.sign(x[1:]) < 0)[0]
    return t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])


def part_h(args, bins: dict, work: Path, log) -> dict:
    """What the level averaged's modelling error on the scene of (a) is made of, over its first --h-t-end s sampled every
    2e-5 s: each modal coordinate's share of the w_probe error (w_probe = Σ p_k q_k, the weights p fitted by least squares
    on the reference's q and w_probe) and mode 1's frequency (from the zero crossings of q[1]) at both levels."""
    exe = bins["this"]
    cfg = {"level": "nonlinear", "initial": {"q": [0.1 * H] + [0.0] * 8}}
    scene = {**PAPER, "t_end": args.h_t_end, "dt_out": 2e-5}
    cols = "w_probe,q"
    with Binary(exe):
        ref = bc.run_plate(with_rtol(cfg, 1e-13, 1e-17), scene, work / "h_ref", args.timeout, cols)
        av = bc.run_plate({**cfg, "level": "averaged"}, scene, work / "h_av", args.timeout, cols)
    if not (ref.get("ok") and av.get("ok")):
        return {"error": "run failed: " + (ref.get("error") or av.get("error") or "")}
    t = np.asarray(ref["data"]["t"])
    w = np.asarray(ref["data"]["w_probe"])
    n = len([c for c in ref["data"] if c.startswith("q[")])
    q_ref = np.stack([np.asarray(ref["data"][f"q[{k}]"]) for k in range(1, n + 1)], 1)
    q_av = np.stack([np.asarray(av["data"][f"q[{k}]"]) for k in range(1, n + 1)], 1)
    p, *_ = np.linalg.lstsq(q_ref, w, rcond=None)
    scale = float(np.max(np.abs(w)))
    fit_residual = float(np.max(np.abs(q_ref @ p - w)) / scale)
    share = np.max(np.abs((q_av - q_ref) * p), axis=0) / scale
    early = t <= 0.01 + 1e-12
    share_early = np.max(np.abs((q_av - q_ref)[early] * p), axis=0) / scale
    # w_probe is the level's output (with the waveform, docs/model.md §4.12), q its state (without)
    w_av = np.asarray(av["data"]["w_probe"])
    total = float(np.max(np.abs(w_av - w)) / scale)
    total_10ms = float(np.max(np.abs(w_av - w)[early]) / scale)
    state = float(np.max(np.abs(q_av @ p - w)) / scale)
    state_10ms = float(np.max(np.abs(q_av @ p - w)[early]) / scale)
    freq = {}
    for name, q in (("nonlinear", q_ref), ("averaged", q_av)):
        c = zero_crossings(t, q[:, 0])
        freq[name] = float(math.pi / np.mean(np.diff(c)))
    amp = {f"q[{k + 1}]": float(np.max(np.abs(q_ref[:, k])) / H) for k in range(n)}
    log(f"  (h) outputs {total:.2e} ({total_10ms:.2e} over 10 ms); state {state:.2e} ({state_10ms:.2e}); "
        f"shares {', '.join(f'{x:.1e}' for x in share)}; mode 1 {freq}")
    return {"t_end": args.h_t_end, "total": total, "total_10ms": total_10ms, "state": state, "state_10ms": state_10ms,
            "fit_residual": fit_residual, "share": [float(x) for x in share],
            "share_10ms": [float(x) for x in share_early],
            "amplitude_ref_h": amp, "amplitude_av_h": {f"q[{k + 1}]": float(np.max(np.abs(q_av[:, k])) / H) for k in range(n)},
            "frequency": freq}


def part_g(args, bins: dict, work: Path, log) -> dict:
    exe = bins["this"]
    cfg, scene, ref = paper_reference(args, exe, work, "g")
    if not ref.get("ok"):
        return {"error": "reference failed: " + ref.get("error", "")}
    runs = []
    for atol in [1e-12, 1e-11, 1e-9 * H, 1e-8 * H, 1e-7 * H]:
        row = accuracy_run(args, exe, {**cfg, "solver": {"atol": atol}}, scene, ref, work / f"g_{atol:g}", atol=atol)
        runs.append(row)
        log(f"  (g) atol {atol:g}: error {bc.fmt(row['error'], '.2e')}, {bc.fmt(row['cost_per_s'], '.3g')} s/s, "
            f"{row['steps']} steps ({row['rejected']} rejected)")
    # other thicknesses, x3(0) = 0.1 h each: the default (5e-11 h) against the paper plate's 1e-12 m kept fixed
    thickness = []
    for h in THICKNESSES:
        c = {**cfg, "plate": {"h": h}, "initial": {"q": [0.1 * h] + [0.0] * 8}}
        with Binary(exe):
            ref_h = bc.run_plate(with_rtol(c, 1e-13, 1e-17), scene, work / f"g_ref_{h:g}", args.timeout)
        if not ref_h.get("ok"):
            thickness.append({"h": h, "error": "reference failed: " + ref_h.get("error", "")})
            continue
        for atol in (None, 1e-12):
            row = accuracy_run(args, exe, c if atol is None else {**c, "solver": {"atol": atol}}, scene, ref_h,
                               work / f"g_{h:g}_{atol}", h=h, default=atol is None)
            thickness.append(row)
            log(f"  (g) h {h:g}, atol {bc.fmt(row['atol_in_force'], 'g')}{' (default)' if atol is None else ''}: "
                f"error {bc.fmt(row['error'], '.2e')}, {bc.fmt(row['cost_per_s'], '.3g')} s/s, {row['steps']} steps")
    return {"scene": scene, "h": H, "runs": runs, "thickness": thickness}


def fit(x: list[float], y: list[float]) -> float:
    """Least-squares slope of y against x."""
    mx, my = sum(x) / len(x), sum(y) / len(y)
    return sum((a - mx) * (b - my) for a, b in zip(x, y)) / sum((a - mx) ** 2 for a in x)


def part_b(args, bins: dict, work: Path, log) -> dict:
    h, steps = 1e-3, args.steps
    fmus = {}
    for name, exe in bins.items():
        with Binary(exe):
            for level in ["stiffened", "nonlinear"] + (["averaged"] if name == "this" else []):
                fmus[f"{level} {name}"] = bd.pack({"level": level}, work, f"b_{level}_{name}")
            if name == "this":
                rigid = bd.pack({"level": "rigid"}, work, "b_rigid")
    exe = bd_c_loop(work)
    series = {k: [] for k in ["rigid", "rigid_outs", "plain_rigid", "c_rigid", "c_rigid_bare", *fmus, *[k + " outs" for k in fmus],
                              *[k + " c" for k in fmus], *[k + " outs c" for k in fmus]]}
    for _ in range(args.repeats):
        series["rigid"].append(bd.ctypes_loop(rigid, steps, h, []))
        series["rigid_outs"].append(bd.ctypes_loop(rigid, steps, h, RIGID_OUTS))
        for k, f in fmus.items():
            series[k].append(bd.ctypes_loop(f, steps, h, []))
            series[k + " outs"].append(bd.ctypes_loop(f, steps, h, OUTS))
            # the same work from C over the same steps of the spin-up (the
            # cached exponential's rebuilds depend on where in it they are)
            series[k + " c"].append(c_loop(exe, f, steps, h, []))
            series[k + " outs c"].append(c_loop(exe, f, steps, h, OUTS))
        series["plain_rigid"].append(plain_loop(rigid, steps, h, RIGID_OUTS))
        series["c_rigid"].append(c_loop(exe, rigid, steps, h, RIGID_OUTS))
        series["c_rigid_bare"].append(c_loop(exe, rigid, steps, h, []))
    med = {k: statistics.median(v) for k, v in series.items()}
    overhead = med["plain_rigid"] - med["c_rigid"]
    work_s = {k: med[k] - med["rigid"] for k in fmus}
    work_outs = {k: med[k + " outs"] - med["rigid_outs"] for k in fmus}
    work_c = {k: med[k + " c"] - med["c_rigid_bare"] for k in fmus}
    work_outs_c = {k: med[k + " outs c"] - med["c_rigid"] for k in fmus}
    log(f"  (b) fmpy plain-loop overhead {overhead * 1e6:.1f} us/step (Python {med['plain_rigid'] * 1e6:.1f} - C {med['c_rigid'] * 1e6:.2f})")
    for k in fmus:
        log(f"  (b) {k}: work {work_s[k] * 1e6:.2f} us ({work_s[k] / overhead:.3f}), with outputs {work_outs[k] * 1e6:.2f} us "
            f"({work_outs[k] / overhead:.3f}), from C {work_c[k] * 1e6:.2f} us ({work_c[k] / overhead:.3f}), "
            f"with outputs from C {work_outs_c[k] * 1e6:.2f} us ({work_outs_c[k] / overhead:.3f})")
    return {"steps": steps, "repeats": args.repeats, "median_s": med, "overhead_s": overhead, "work_s": work_s, "work_outputs_s": work_outs,
            "work_c_s": work_c, "work_outputs_c_s": work_outs_c}


def plain_loop(fmu: Path, steps: int, h: float, outputs: list[str]) -> float:
    """Seconds per step of fmpy's plain FMU2Slave loop: setReal(omega, omega_dot), doStep, getReal(outputs)."""
    import time

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier=md.coSimulation.modelIdentifier, instanceName="p")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    in_vr, out_vr = [vr["omega"], vr["omega_dot"]], [vr[o] for o in outputs]
    t0 = time.perf_counter()
    for k in range(steps):
        t = k * h
        s.setReal(in_vr, list(bd.spinup(t)))
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        s.getReal(out_vr)
    el = time.perf_counter() - t0
    s.terminate()
    s.freeInstance()
    return el / steps


def bd_c_loop(work: Path) -> Path:
    """scripts/dostep_loop.c compiled against fmpy's FMI 2.0 headers."""
    import fmpy
    exe = work / "dostep_loop"
    hdr = Path(fmpy.__file__).resolve().parent / "c-code"
    src = Path(__file__).resolve().parent / "dostep_loop.c"
    subprocess.run(["gcc", "-std=c11", "-O2", "-Wall", "-I", str(hdr), str(src), "-o", str(exe), "-ldl", "-lm"], check=True)
    return exe


def c_loop(exe: Path, fmu: Path, steps: int, h: float, outputs: list[str]) -> float:
    """Seconds per step of the calls of `plain_loop`, made from C (q_start[1]
    set to 0.1 h where the FMU has it, as in bench_dostep.ctypes_loop)."""
    from fmpy import extract, read_model_description
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = Path(extract(str(fmu)))
    lib = next((d / "binaries").glob(f"*/{md.coSimulation.modelIdentifier}.so"))
    q1 = [str(vr["q_start[1]"]), repr(0.1 * H)] if "q_start[1]" in vr else ["-1", "0"]
    argv = [str(exe), str(lib), md.guid, (d / "resources").as_uri(), str(steps), repr(h), str(vr["omega"]), str(vr["omega_dot"]),
            *q1, *[str(vr[o]) for o in outputs]]
    return float(subprocess.run(argv, check=True, capture_output=True, text=True, timeout=600).stdout.strip())


def runs_of_header(header: str) -> dict:
    """The run that produced each part, from the header of a report written before the reports kept one per part: a full
    run's header followed by " Parts x, y re-run: " and the re-run's header, for each re-run."""
    pieces = re.split(r" Parts ((?:[a-h], )*[a-h]) re-run: ", header)
    runs = {k: pieces[0] for k in "abcdefgh"}
    for names, h in zip(pieces[1::2], pieces[2::2]):
        runs.update({k: h for k in names.split(", ")})
    return runs


def provenance(runs: dict) -> list[str]:
    """One paragraph per run: the parts it produced and its machine header."""
    noisy = "Timings are noisy: the machine has 2 cores shared with other jobs running at the same time."
    by_run: dict[str, list[str]] = {}
    for k in sorted(runs):
        by_run.setdefault(runs[k], []).append(k)
    L = [noisy, ""]
    for h, ks in by_run.items():
        L += [f"**Part{'s' if len(ks) > 1 else ''} {', '.join(ks)}.** " + " ".join(h.replace(noisy, "").split()), ""]
    return L


def write_md(doc: dict, path: Path) -> None:
    L = ["# The von Kármán levels' speed: this tree against a baseline", "", *provenance(doc.get("runs", {})),
         f"Baseline: `{doc['baseline']}` (its own `plate` binary and FMUs, built from that revision); this tree: the git HEAD of the part's run above.", ""]
    a = doc.get("a", {})
    if "runs" in a:
        L += [f"## (a) paper scene, level nonlinear 3×3, DOP853, first {a['scene']['t_end']} s (x3(0) = 0.1 h)", "",
              "Error: max |w_probe − w_ref| / max |w_ref| against DOP853 at rtol 1e-13 (this tree); cost: `plate simulate`'s run time "
              "per simulated second (medians of up to 3 runs).", "",
              "| tree | rtol | --outputs | error | cost (s/s) | steps | rhs |", "|---|---|---|---|---|---|---|"]
        for r in a["runs"]:
            rt = f"{r['rtol']:g}" if r["rtol"] is not None else "default (1e-10)"
            L.append(f"| {r['tree']} | {rt} | {r['outputs']} | {bc.fmt(r['error'], '.2e')} | {bc.fmt(r['cost_per_s'], '.3g')} | {r['steps']} | {r['rhs']} |")
        at = a["cost_at_1e-6"]
        L += ["", f"Cost at error 1e-6 (Pareto front): baseline {bc.fmt(at['baseline']['cost'], '.3g')} s/s ({at['baseline']['kind']}), "
                  f"this tree {bc.fmt(at['this']['cost'], '.3g')} s/s ({at['this']['kind']}); ratio **{bc.fmt(a['ratio_at_1e-6'], '.3g')}** (target ≥ 20).", ""]
    b = doc.get("b", {})
    if "work_s" in b:
        ov = b["overhead_s"]
        L += ["## (b) one 1 ms fmi2DoStep of the paper scene", "",
              f"Medians of {b['repeats']} interleaved runs of {b['steps']} steps. Work = a ctypes loop of SetReal + DoStep (+ GetReal of "
              f"{', '.join(OUTS)}) on the FMU minus the same loop on the rigid-level FMU. Overhead = fmpy's plain FMU2Slave loop of "
              f"setReal/doStep/getReal on the rigid FMU, {b['median_s']['plain_rigid'] * 1e6:.1f} µs per step, minus the same calls from C "
              f"(scripts/dostep_loop.c), {b['median_s']['c_rigid'] * 1e6:.2f} µs: **{ov * 1e6:.1f} µs**.", "",
              "The same work measured from C (last columns): the C loop of SetReal + DoStep (+ GetReal of the same outputs) over the same "
              "steps on the FMU minus the same on the rigid FMU (GetReal of tau_hub, J_eff, tau_state there), where the loop itself costs "
              f"{b['median_s']['c_rigid_bare'] * 1e6:.2f} µs per step instead of the ctypes loop's tens of µs, so the difference is less noisy.", "",
              "| FMU (level, tree) | work per doStep (µs) | / overhead | with the 4 outputs (µs) | / overhead | work from C (µs) | / overhead "
              "| with the 4 outputs from C (µs) | / overhead |",
              "|---|---|---|---|---|---|---|---|---|"]
        for k, w in b["work_s"].items():
            wo = b["work_outputs_s"][k]
            cols = []
            for key in ["work_c_s", "work_outputs_c_s"]:
                wc = b.get(key, {}).get(k)
                cols.append(f"{wc * 1e6:.2f} | {wc / ov:.3f}" if wc is not None else "– | –")
            L.append(f"| {k} | {w * 1e6:.2f} | {w / ov:.3f} | {wo * 1e6:.2f} | {wo / ov:.3f} | {' | '.join(cols)} |")
        L += ["", "Targets: stiffened ≤ 0.1 of the overhead; nonlinear ≤ 1 (stretch 0.1, with the reduced level: the level averaged, "
                  "whose modelling error is part (f)).", ""]
    c = doc.get("c", {})
    if "cost_per_s" in c:
        cp = c["cost_per_s"]
        L += [f"## (c) level full, 3×3 + 2×10×10 in-plane (209 dofs), paper spin-up, first {c['scene']['t_end']} s, DOP853 at the default tolerances", "",
              "| tree | cost (s/s) | steps | rhs |", "|---|---|---|---|"]
        for k in cp:
            L.append(f"| {k} | {cp[k]:.4g} | {c['steps'][k]} | {c['rhs'][k]} |")
        if "peer" in c:
            L.append(f"| SciPy peer (scripts/pyplate.py, DOP853, same tolerances) | {c['peer']['cost_per_s']:.4g} | – | {c['peer']['rhs']} |")
        L += ["", f"Ratio baseline / this tree: **{cp['baseline'] / cp['this']:.3g}**; largest difference of w_probe between the trees: "
                  f"{c['w_probe_rel_diff']:.1e} of its maximum.", ""]
        if "peer" in c:
            L += [f"Ratio SciPy peer / this tree: **{c['peer']['cost_per_s'] / cp['this']:.3g}**; w_probe of the peer against this tree: "
                  f"{c['peer']['w_probe_rel_diff']:.1e} of its maximum.", ""]
    elif "error" in c:
        L += ["## (c) level full", "", "failed: " + c["error"], ""]
    e = doc.get("e", {})
    if "runs" in e:
        L += [f"## (e) level full (as in (c)), exponential Runge–Kutta (exprk) against DOP853, first {e['scene']['t_end']} s", "",
              "Error: max |w_probe − w_ref| / max |w_ref| at the output points against DOP853 at rtol 1e-12 (this tree); cost: `plate "
              "simulate`'s run time per simulated second (medians of up to the repeats), exprk's modes (a symmetric eigen-decomposition "
              "per block of M and K) included.", "",
              "| tree | method | rtol | error | cost (s/s) | steps | rhs |", "|---|---|---|---|---|---|---|"]
        def err(x):
            # the CSV holds 13 significant digits: a zero difference is below them
            return "< 1e-13" if x == 0.0 else bc.fmt(x, ".2e")

        def run_row(r: dict, *lead: str) -> str:
            """A table row of part (e): the leading cells, method, rtol, error, cost, steps, rhs."""
            rt = f"{r['rtol']:g}" if r["rtol"] is not None else "default (1e-8)"
            cells = [*lead, r["method"], rt, err(r["error"]), bc.fmt(r["cost_per_s"], ".3g"), str(r["steps"]), str(r["rhs"])]
            return "| " + " | ".join(cells) + " |"

        for r in e["runs"]:
            L.append(run_row(r, r["tree"]))
        ce = e["exprk_cost_at_1e-6"]["cost"]
        base = next((r for r in e["runs"] if r["tree"] == "baseline" and r["ok"]), None)
        this = next((r for r in e["runs"] if r["tree"] == "this" and r["method"] == "dop853" and r["ok"]), None)
        L += ["", f"exprk's cost at error 1e-6 (Pareto front): {bc.fmt(ce, '.3g')} s/s ({e['exprk_cost_at_1e-6']['kind']})."]
        if ce and base:
            L.append(f"Baseline DOP853 at its defaults / exprk at 1e-6: **{base['cost_per_s'] / ce:.3g}** (target ≥ 100).")
        if ce and this:
            L.append(f"This tree's DOP853 at its defaults / exprk at 1e-6: **{this['cost_per_s'] / ce:.3g}**.")
        peer = doc.get("c", {}).get("peer")
        if ce and peer:
            L.append(f"SciPy peer of (c) (DOP853, rtol 1e-8) / exprk at 1e-6: **{peer['cost_per_s'] / ce:.3g}** (target > 1).")
        if e.get("runs_eq"):
            L += ["", "The same scene from the membrane's balance (`initial.membrane = \"equilibrium\"`: no in-plane ringing), errors "
                      "against DOP853 at rtol 1e-12 from that start:", "",
                  "| method | rtol | error | cost (s/s) | steps | rhs |", "|---|---|---|---|---|---|"]
            L += [run_row(r) for r in e["runs_eq"]]
        if e.get("runs_one"):
            L += ["", f"The ringing membrane (`src/integrators/exprk.rs`, **Ringing**): one transverse mode (1×1) with the 10×10 in-plane basis "
                      f"per field of the scene above, the paper's spin-up from q[1] = 0.1 h, first {e['scene_one']['t_end']} s. No transverse mode "
                      "bounds exprk's step there. From the given start the membrane rings and the transverse remainder oscillates with it; "
                      "exprk resolves the slowest in-plane mode (ωh ≤ 1 at 2.6e4 rad/s), whose ringing its estimate would otherwise alias "
                      "(`tests/verification.rs`, exprk_resolves_the_ringing_membrane, checks the first 20 ms against the estimate "
                      "without it), and steps over the faster ones. Errors against DOP853 at rtol 1e-12 from the same start:", "",
                  "| initial.membrane | method | rtol | error | cost (s/s) | steps | rhs |", "|---|---|---|---|---|---|---|"]
            L += [run_row(r, r["membrane"]) for r in e["runs_one"]]
        if e.get("runs_amp"):
            L += ["", f"exprk's error against the amplitude: 1×1 transverse + 2×2 in-plane per field, constant speed 2π rad/s, q[1] = A h, "
                      f"the membrane as given (it rings) and at its balance, first {e['scene_amp']['t_end']} s, errors against DOP853 at "
                      "rtol 1e-12 from the same start. DOP853's step is held by the in-plane modes' stability limit, so its local errors lie "
                      "far below its tolerance. exprk's stay within its tolerance and, where the membrane rings (the transverse "
                      "remainder oscillates with the in-plane modes), add up over the steps; its remainder, the von Kármán forces, "
                      "grows with A²:", "",
                  "| initial.membrane | A/h | method | rtol | error | cost (s/s) | steps | rhs |", "|---|---|---|---|---|---|---|---|"]
            L += [run_row(r, r["membrane"], f"{r['amp']:g}") for r in e["runs_amp"]]
        L += ["", f"One 1 ms fmi2DoStep at the level full from C (scripts/dostep_loop.c, the paper's spin-up inputs, q_start[1] = 0.1 h; "
                  f"the first doStep alone, the next {e['dostep_steps'] - 1} as the difference of a {e['dostep_steps']}-step and a 1-step run, "
                  "medians of the repeats; target ≤ 10 ms):", "", "| FMU | first doStep (ms) | later doSteps (ms each) |", "|---|---|---|"]
        for k, v in e["dostep_s"].items():
            L.append(f"| {k} | {e['dostep_first_s'][k] * 1e3:.2f} | {v * 1e3:.2f} |")
        L.append("")
    elif "error" in e:
        L += ["## (e) level full, exprk", "", "failed: " + e["error"], ""]
    d = doc.get("d", {})
    if "rows" in d:
        L += [f"## (d) level nonlinear against the transverse mode count n = k² (SSSS, constant speed ω₁/3, every mode at 1e-3 h, "
              f"DOP853 rtol 1e-8, {d['t_end']} s)", "",
              "| tree | n | cost (s/s) | µs per rhs | steps | rhs |", "|---|---|---|---|---|---|"]
        for r in d["rows"]:
            L.append(f"| {r['tree']} | {r['n']} | {bc.fmt(r['cost_per_s'], '.3g')} | {bc.fmt(r['per_rhs_s'] * 1e6 if r['per_rhs_s'] else None, '.3g')} "
                     f"| {r['steps']} | {r['rhs']} |")
        L += ["", "Log–log slopes over n ≥ 4 (cost ∝ n^slope; target per simulated second ≤ 2):", ""]
        for name, sl in d["slopes"].items():
            L.append(f"- {name}: per simulated second **{sl['per_sim_s']:.2f}**, per rhs {sl['per_rhs']:.2f}")
        L.append("")
    f = doc.get("f", {})
    if "runs" in f:
        wins = [f"{w:g}" for w in f["windows"]]
        L += [f"## (f) the level averaged (docs/model.md §4.12) on the scene of (a)", "",
              "Modelling error: max |w_probe − w_ref| / max |w_ref| over the first 0.1 s, 0.5 s and the whole window, against the level "
              "nonlinear (DOP853 at rtol 1e-13); cost: `plate simulate`'s run time per simulated second (medians of the repeats).", "",
              "| level | method | rtol | " + " | ".join(f"error to {w} s" for w in wins) + " | cost (s/s) | steps | rhs |",
              "|---|---|---|" + "---|" * len(wins) + "---|---|---|"]
        for r in f["runs"]:
            rt = f"{r['rtol']:g}" if r["rtol"] is not None else "default"
            errs = " | ".join(bc.fmt(r.get("errors", {}).get(w), ".2e") for w in wins)
            L.append(f"| {r['level']} | {r['method']} | {rt} | {errs} | {bc.fmt(r['cost_per_s'], '.3g')} | {r['steps']} | {r['rhs']} |")
        L += ["", f"The level averaged against the transverse mode count on the scene of (d): error against the level nonlinear (DOP853 at "
                  f"rtol 1e-10) over {f['scaling_t_end']} s; cost per simulated second over 1 s with outputs every 1 ms.", "",
              "| n | error | cost (s/s) | steps | rhs |", "|---|---|---|---|---|"]
        for r in f["scaling"]:
            L.append(f"| {r['n']} | {bc.fmt(r['error'], '.2e')} | {bc.fmt(r['cost_per_s'], '.3g')} | {r['steps']} | {r['rhs']} |")
        if f.get("slope") is not None:
            L += ["", f"Log–log slope of the cost per simulated second over n ≥ 4: **{f['slope']:.2f}** (target ≤ 2)."]
        L.append("")
    elif "error" in f:
        L += ["## (f) the level averaged", "", "failed: " + f["error"], ""]
    g = doc.get("g", {})
    if "runs" in g:
        L += [f"## (g) the default atol on the scene of (a) (level nonlinear 3×3, its default rtol 1e-10 and method, first {g['scene']['t_end']} s)", "",
              "Error as in (a); cost: `plate simulate`'s run time per simulated second (medians of the repeats).", "",
              "| atol (m) | atol / h | error | cost (s/s) | steps | rejected | rhs |", "|---|---|---|---|---|---|---|"]
        for r in g["runs"]:
            L.append(f"| {r['atol']:.3g} | {r['atol'] / g['h']:.3g} | {bc.fmt(r['error'], '.2e')} | {bc.fmt(r['cost_per_s'], '.3g')} | "
                     f"{r['steps']} | {r['rejected']} | {r['rhs']} |")
        d = g["runs"][0]
        if d["ok"] and d["steps"]:
            L += ["", f"At the default atol {d['rejected'] / d['steps'] * 100:.1f} % of the steps are rejected."]
            for r in g["runs"][1:]:
                if r["ok"] and r["cost_per_s"] and d["error"]:
                    L.append(f"atol = {r['atol'] / g['h']:.3g} h: {d['cost_per_s'] / r['cost_per_s']:.2f}× cheaper than the default "
                             f"for {r['error'] / d['error']:.3g}× its error.")
        L.append("")
        if g.get("thickness"):
            L += ["The same scene on thinner and thicker plates (x3(0) = 0.1 h, references at rtol 1e-13 each): the default atol, "
                  "5e-11 h as `plate` reports it in force, beside the paper plate's 1e-12 m kept.", "",
                  "| h (m) | atol (m) | atol / h | default | error | cost (s/s) | steps | rejected |", "|---|---|---|---|---|---|---|---|"]
            for r in g["thickness"]:
                if "ok" not in r:
                    L.append(f"| {r['h']:g} | – | – | – | {r['error']} | – | – | – |")
                    continue
                a = r.get("atol_in_force")
                L.append(f"| {r['h']:g} | {bc.fmt(a, '.3g')} | {bc.fmt(a / r['h'] if a else None, '.3g')} | {'yes' if r['default'] else 'no'} | "
                         f"{bc.fmt(r['error'], '.2e')} | {bc.fmt(r['cost_per_s'], '.3g')} | {r['steps']} | {r['rejected']} |")
            L.append("")
    elif "error" in g:
        L += ["## (g) the default atol", "", "failed: " + g["error"], ""]
    hh = doc.get("h", {})
    if "share" in hh:
        fr = hh["frequency"]
        L += [f"## (h) what the level averaged's error on the scene of (a) is made of (first {hh['t_end']:g} s, outputs every 2e-5 s)", "",
              f"Error of w_probe against the level nonlinear (DOP853 at rtol 1e-13): {hh['total']:.2e} of its peak "
              f"({hh.get('total_10ms', float('nan')):.2e} over the first 10 ms). At the level averaged w_probe is an output that carries "
              "the waveform the phase average drops (docs/model.md §4.12); the modal states q are the averaged coordinates, without it: "
              f"probe·q is {hh.get('state', float('nan')):.2e} off ({hh.get('state_10ms', float('nan')):.2e} over the first 10 ms). "
              "Share of each modal coordinate of the state's error: max |p_k (q_k − q_k,ref)| / max |w_ref|, with w_probe = Σ p_k q_k "
              f"(p fitted by least squares on the reference, residual {hh['fit_residual']:.0e}); amplitudes max |q_k| / h.", "",
              "| coordinate | share of the error, first 10 ms | share, whole window | amplitude, nonlinear | amplitude, averaged |",
              "|---|---|---|---|---|"]
        for k, sh in enumerate(hh["share"]):
            name = f"q[{k + 1}]"
            L.append(f"| {name} | {hh['share_10ms'][k]:.2e} | {sh:.2e} | {hh['amplitude_ref_h'][name]:.2e} | {hh['amplitude_av_h'][name]:.2e} |")
        L += ["", f"Mode 1's frequency from the zero crossings of q[1]: {fr['nonlinear']:.6f} rad/s (nonlinear), {fr['averaged']:.6f} rad/s "
                  f"(averaged), relative difference {abs(fr['averaged'] - fr['nonlinear']) / fr['nonlinear']:.1e}.", ""]
    elif "error" in hh:
        L += ["## (h) the level averaged's error", "", "failed: " + hh["error"], ""]
    path.write_text("\n".join(L))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", default="1a37004", help="git revision to compare with (default: main before the condensed pair form)")
    ap.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "rp_bench_baseline"))
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--full-t-end", type=float, default=0.005)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=1800.0)
    ap.add_argument("--kmax", type=int, default=6, help="largest transverse grid k × k of part (d)")
    ap.add_argument("--scaling-t-end", type=float, default=0.05)
    ap.add_argument("--exprk-t-end", type=float, default=0.02, help="window of part (e)")
    ap.add_argument("--h-t-end", type=float, default=0.2, help="window of part (h)")
    ap.add_argument("--exprk-one-t-end", type=float, default=0.05, help="window of part (e)'s one-transverse-mode scene")
    ap.add_argument("--exprk-amp-t-end", type=float, default=0.1, help="window of part (e)'s amplitude sweep (1×1 + 2×2)")
    ap.add_argument("--full-steps", type=int, default=30, help="1 ms doSteps per FMU in part (e)")
    ap.add_argument("--quick", action="store_true", help="t_end 0.2 s, three tolerances, 500 doSteps, one repeat, k ≤ 4")
    ap.add_argument("--out-dir", default=str(ROOT / "docs" / "bench"))
    ap.add_argument("--only", default="abcdefgh", help="parts to run (e.g. 'b'); the others are kept from --out-dir/nonlinear.json")
    args = ap.parse_args(argv)
    if args.quick:
        args.t_end, args.steps, args.repeats, args.full_t_end, args.kmax = 0.2, 500, 1, 0.002, 4
        args.exprk_t_end, args.exprk_one_t_end, args.full_steps = 0.005, 0.01, 5
        args.exprk_amp_t_end = 0.02
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def log(m):
        print(m, flush=True)

    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    header = bc.machine_header("bench_nonlinear.py", sys.argv[1:] if argv is None else argv)
    bins = {"this": bc.plate_bin(), "baseline": build_baseline(args.baseline, cache, log)}
    parts = {"a": part_a, "b": part_b, "c": part_c, "d": part_d, "e": part_e, "f": part_f, "g": part_g, "h": part_h}
    doc = {"baseline": args.baseline, "runs": {k: header for k in args.only}}
    if set(args.only) != set(parts) and (out / "nonlinear.json").exists():
        old = json.loads((out / "nonlinear.json").read_text())
        if old.get("baseline") == args.baseline:
            kept = [k for k in parts if k in old and k not in args.only]
            doc.update({k: old[k] for k in kept})
            old_runs = old.get("runs") or runs_of_header(old.get("header", ""))
            doc["runs"].update({k: old_runs[k] for k in kept if k in old_runs})
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for k in sorted(args.only):
            doc[k] = parts[k](args, bins, work, log)
    bc.write_json(out / "nonlinear.json", doc)
    write_md(doc, out / "nonlinear.md")
    log(f"wrote {out / 'nonlinear.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

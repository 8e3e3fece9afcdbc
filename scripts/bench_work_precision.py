#!/usr/bin/env python3
"""Work-precision benchmark: error against cost, side by side in one run, for
our integrators (`plate simulate`), SUNDIALS CVODE through fmpy on the FMU's
Model Exchange interface, and scipy's DOP853, Radau and LSODA through
scripts/pyplate.py (an independent NumPy/SciPy implementation of the model).

Scenes (see SCENES below for every number; --quick shortens them):

1. ``paper``: the paper's plate and spin-up (ssss, stiffened, 3x3 modes,
   omega_s = 6.283 rad/s, t_ramp = 25 s, q[1](0) = 0.1 h), the first
   ``--paper-t-end`` seconds (default 1 s) of the 30 s scene;
2. ``cfff``: a thin cantilever (cfff, in-plane root, level nonlinear,
   h = 2 mm, 3x3 modes) spun up to twice its first natural frequency at rest;
3. ``full``: level full, ssss, 6x6 transverse + 6x6 per in-plane field,
   a short spin-up with an initial first-mode velocity (amplitude 0.5 h).

Per scene: a reference (our DOP853 at a very tight tolerance, checked
against a 10x looser run and, per scene, our DOPRI5 and scipy DOP853 at
tight tolerances; the largest difference is the reference's uncertainty), a richer modal basis at tight tolerance (the modal-truncation
error of the benchmarked model, reported separately from the solver error),
then every series over a tolerance sweep, loosest first; atol = rtol x the
scene's displacement scale (CVODE: rtol x the FMU's state nominals, as fmpy
sets it). Error: max_t |w_probe - w_ref| / max_t |w_ref| on the output grid.
Cost: median over repeated runs (3 when a run takes < --slow-s s of process
time, else 1) of the integration wall time the tool reports (plate: "run" of
`plate simulate --outputs w_probe`, i.e. only w_probe computed and written at
the output points, as the peers do; pyplate: "integration", fmpy: the
simulate_fmu call with output=["w_probe"]), per simulated second; process
wall time and right-hand-side evaluations are recorded too. Every run has a
timeout; a timeout ends that series (tighter tolerances would be slower) and
is a missing point; a scene has a wall-time budget after which the remaining
(tightest) runs are skipped.

What every output costs us, reported separately: per scene, our DOP853 at
rtol 1e-8 with `--outputs all` (every output -- torque, J_eff, energies, ...
-- computed and written at every output point) against the same run with
`--outputs w_probe`; and each of our sweep runs whose w_probe-only run takes
at most --all-outputs-max-s s is re-run with `--outputs all` (same median
rule), giving the tables' "ratio (all outputs)" columns (peer cost / cost of
our best method with every output) and the plots' dotted series. These
re-runs do not count against the scene budget.

Our series: DOPRI5, DOP853 and Radau5 everywhere; exprk (the exponential
Runge–Kutta method) at the von Kármán levels (scenes cfff and full); Magnus,
cexp and auto at the linear levels (the paper scene).

--scenes runs a subset and keeps the other scenes of the report already in
--out-dir (their raw runs, re-analysed, each section naming the run that
made it), so one scene can be regenerated alone.

Writes into --out-dir (default docs/bench): work_precision_<scene>.png,
work_precision.md (machine header, scenes, references, the --outputs all
measurement, the cost and ratio table at errors 1e-3, 1e-6, 1e-9, the
dominance check, the targets),
work_precision.json (every run).

    .venv/bin/python scripts/bench_work_precision.py            # full run (~30-40 min on 2 cores with the --outputs all re-runs)
    .venv/bin/python scripts/bench_work_precision.py --quick    # < 60 s, used by the smoke test
    .venv/bin/python scripts/bench_work_precision.py --scenes full   # one scene (~10 min), the others kept
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_common as bc  # noqa: E402

TARGETS = (1e-3, 1e-6, 1e-9)
OURS = ("dopri5", "dop853", "radau5", "exprk", "magnus", "cexp", "auto")
SCIPY = ("DOP853", "Radau", "LSODA")
LINEAR_LEVELS = ("linear", "stiffened")
SCENES_ORDER = ("paper", "cfff", "full")


# --------------------------------------------------------------------------
# scenes
# --------------------------------------------------------------------------


def zeros_but_first(n: int, v: float) -> list[float]:
    return [v] + [0.0] * (n - 1)


def n_modal(cfg: dict) -> int:
    """Number of modal coordinates of a configuration (transverse, + in-plane at level full)."""
    mx, my = cfg.get("modes", {}).get("transverse", [3, 3])
    n3 = mx * my
    if cfg.get("level") != "full":
        return n3
    ix, iy = cfg.get("modes", {}).get("inplane", [2 * mx + 4, 2 * my + 4])
    return n3 + 2 * ix * iy


def build_scenes(args, work: Path) -> list[dict]:
    q = args.quick
    scenes = []
    h = 0.02
    # 1. the paper's scene
    paper_cfg = {"initial": {"q": zeros_but_first(9, 0.1 * h)}}
    paper_trunc = {"modes": {"transverse": [5, 5]}, "initial": {"q": zeros_but_first(25, 0.1 * h)}}
    t_end = 0.1 if q else args.paper_t_end
    scenes.append({
        "name": "paper",
        "title": f"paper scene (ssss, stiffened, 3x3), first {t_end:g} s of the spin-up",
        "cfg": paper_cfg,
        "scene": {"profile": "spinup", "omega_s": 6.283, "t_ramp": 25.0, "t_end": t_end, "dt_out": 1e-3},
        "q_scale": 0.1 * h,
        "trunc_cfg": paper_trunc,
        "trunc_label": "5x5 transverse modes",
        "rtol_ref": 1e-14,
        "checks": [("dopri5", 1e-14), ("scipy:DOP853", 1e-14)],
        "rtol_trunc": 1e-13,
        "note": (f"The paper's 30 s scene shortened to its first {t_end:g} s (t_ramp = 25 s kept): over 30 s "
                 "(~46 000 rad of the first mode) two of our integrators at their tightest tolerances already "
                 "differ by ~2e-8 in w_probe (relative frequency round-off ~4e-13 becomes a phase error), so "
                 "errors of 1e-9 cannot be resolved over the whole scene; cost is per simulated second."),
    })
    # 2. thin CFFF plate, nonlinear, spun up to twice its first frequency
    hc = 0.002
    cfff_cfg = {"boundary": "cfff", "inplane": "root", "level": "nonlinear", "plate": {"a": 1.0, "b": 0.5, "h": hc}}
    w1 = bc.plate_modes(cfff_cfg, 0.0, work)["frequencies"][0]
    cfff_trunc = dict(copy.deepcopy(cfff_cfg), modes={"transverse": [4, 4]})
    scenes.append({
        "name": "cfff",
        "title": f"thin CFFF plate (h = {hc * 1e3:g} mm, nonlinear, 3x3), spin-up to 2 omega_1 = {2 * w1:.3f} rad/s",
        "cfg": cfff_cfg,
        "scene": {"profile": "spinup", "omega_s": round(2 * w1, 6), "t_ramp": 3.0, "t_end": 0.5 if q else 3.0, "dt_out": 0.01 if q else 0.02},
        "q_scale": 5 * hc,
        "trunc_cfg": cfff_trunc,
        "trunc_label": "4x4 transverse modes (in-plane default 12x12)",
        "rtol_ref": 1e-11,
        "checks": [("scipy:DOP853", 1e-13)],
        "rtol_trunc": 1e-11,
        "omega_1": w1,
        "note": (f"omega_1 = {w1:.4f} rad/s at rest (`plate modes`); the hub reaches 2 omega_1 at the end, t_ramp = t_end = 3 s; "
                 "reference at rtol 1e-11 only: below that our DOP853 step count blows up on this scene (see the report); "
                 "starts at rest, excited by the spin-up (the plate lags the hub); probe at the tip (x = a, y = 0)."),
    })
    # 3. level full, 6x6 transverse modes
    full_cfg0 = {"level": "full", "modes": {"transverse": [6, 6], "inplane": [6, 6]}}
    w1f = bc.plate_modes(full_cfg0, 0.0, work)["frequencies"][0]
    v0 = round(0.5 * h * w1f, 6)
    full_cfg = dict(full_cfg0, initial={"qd": zeros_but_first(n_modal(full_cfg0), v0)})
    full_trunc0 = {"level": "full", "modes": {"transverse": [7, 7], "inplane": [8, 8]}}
    full_trunc = dict(full_trunc0, initial={"qd": zeros_but_first(n_modal(full_trunc0), v0)})
    te = 0.001 if q else args.full_t_end
    scenes.append({
        "name": "full",
        "title": f"level full (ssss, 6x6 transverse + 2 x 6x6 in-plane), {te:g} s spin-up",
        "cfg": full_cfg,
        "scene": {"profile": "spinup", "omega_s": 6.283, "t_ramp": te, "t_end": te, "dt_out": 1e-4},
        "q_scale": 1e-4,
        "trunc_cfg": full_trunc,
        "trunc_label": "7x7 transverse + 2 x 8x8 in-plane modes",
        "rtol_ref": 1e-12,
        "checks": [("dopri5", 1e-12)],
        "sweep_every": 1 if q else 2,
        "rtol_trunc": 1e-10,
        "omega_1": w1f,
        "note": (f"Starts undeflected with first-mode velocity qd[1] = 0.5 h omega_1 = {v0:g} m/s (omega_1 = {w1f:.2f} rad/s), "
                 "so the in-plane fields start at their equilibrium and the fast membrane modes are excited only through "
                 "the von Karman coupling; highest in-plane frequency ~2e5 rad/s (stiff for explicit methods). "
                 "atol scale 1e-4 m: the size of the in-plane coordinates."),
    })
    if args.scenes:
        keep = set(args.scenes.split(","))
        scenes = [s for s in scenes if s["name"] in keep]
    return scenes


def with_solver(cfg: dict, method: str, rtol: float, atol: float) -> dict:
    c = copy.deepcopy(cfg)
    c["solver"] = {"method": method, "rtol": rtol, "atol": atol}
    return c


# --------------------------------------------------------------------------
# one scene
# --------------------------------------------------------------------------


def series_list(sc: dict, args) -> list[dict]:
    level = sc["cfg"].get("level", "stiffened")
    out = []
    for m in OURS:
        # cexp needs a linear level; auto elsewhere is dop853 (measured already)
        if m in ("magnus", "cexp", "auto") and level not in LINEAR_LEVELS:
            continue
        # exprk: the von Kármán levels' exponential method; cexp is exact at the linear ones
        if m == "exprk" and level in LINEAR_LEVELS:
            continue
        out.append({"key": f"ours:{m}", "label": f"ours {m}", "kind": "ours", "method": m})
    out.append({"key": "cvode", "label": "CVODE (fmpy ME)", "kind": "cvode", "input_mode": "rhs"})
    if sc["name"] == "paper" and not args.quick:
        out.append({"key": "cvode-zoh", "label": "CVODE (fmpy ME, stock input hold)", "kind": "cvode", "input_mode": "table", "every": 2})
    for m in SCIPY:
        out.append({"key": f"scipy:{m}", "label": f"scipy {m}", "kind": "scipy", "method": m})
    return out


def tolerance_sweep(args) -> list[float]:
    if args.quick:
        return [1e-4, 1e-6, 1e-8]
    return [10.0 ** -k for k in range(3, 13)]


def run_one(sc: dict, s: dict, rtol: float, fmu: Path | None, work: Path, timeout: float, args, outputs: str = "w_probe") -> dict:
    """One point of a series (median of repeats). Our runs compute only w_probe unless
    outputs="all" (the separate every-output measurement)."""
    atol = rtol * sc["q_scale"]
    wd = work / f"{s['key'].replace(':', '_')}_{rtol:.0e}" / outputs
    if s["kind"] == "ours":
        cfg = with_solver(sc["cfg"], s["method"], rtol, atol)
        return bc.measure(lambda: bc.run_plate(cfg, sc["scene"], wd, timeout, outputs=outputs), args.repeats, args.slow_s)
    if s["kind"] == "scipy":
        return bc.measure(lambda: bc.run_pyplate(sc["cfg"], sc["scene"], s["method"], rtol, atol, wd, timeout), args.repeats, args.slow_s)
    if fmu is None:
        return {"ok": False, "error": "no FMU with Model Exchange"}
    return bc.measure(lambda: bc.run_fmpy_me(fmu, sc["cfg"], sc["scene"], rtol, wd, timeout, s["input_mode"]), args.repeats, args.slow_s)


def strip(r: dict) -> dict:
    return {k: v for k, v in r.items() if k != "data"}


def run_scene(sc: dict, args, work: Path, log) -> dict:
    t_scene = time.perf_counter()
    T = float(sc["scene"]["t_end"])
    res = {"name": sc["name"], "title": sc["title"], "cfg": sc["cfg"], "scene": sc["scene"], "q_scale": sc["q_scale"], "note": sc["note"]}
    # reference and its checks
    rr = sc["rtol_ref"]
    qs = sc["q_scale"]
    ref_timeout = args.ref_timeout
    log(f"[{sc['name']}] reference: dop853 rtol {rr:g}")
    ref = bc.run_plate(with_solver(sc["cfg"], "dop853", rr, rr * qs), sc["scene"], work / "ref", ref_timeout, outputs="w_probe")
    if not ref["ok"]:
        res["error"] = "reference failed: " + ref["error"]
        log("  " + res["error"])
        return res
    t_ref, w_ref = ref["data"]["t"], ref["data"]["w_probe"]
    res["reference"] = {"method": "dop853", "rtol": rr, "atol": rr * qs, **strip(ref), "max_abs_w": float(np.max(np.abs(w_ref)))}
    checks = {}
    chk = [(f"our dop853 at rtol {10 * rr:g}", "dop853", 10 * rr)]
    if not args.quick:
        chk += [((f"scipy {m[6:]} (pyplate)" if m.startswith("scipy:") else f"our {m}") + f" at rtol {rt:g}", m, rt) for m, rt in sc.get("checks", [])]
    for label, method, rt in chk:
        if method.startswith("scipy:"):
            r = bc.run_pyplate(sc["cfg"], sc["scene"], method.split(":")[1], rt, rt * qs, work / f"refchk_{method.replace(':', '_')}", ref_timeout)
        else:
            r = bc.run_plate(with_solver(sc["cfg"], method, rt, rt * qs), sc["scene"], work / f"refchk_{method}", ref_timeout, outputs="w_probe")
        checks[label] = {"method": method, "rtol": rt, **strip(r)}
        if r["ok"]:
            checks[label]["err_vs_ref"] = bc.rel_err(t_ref, w_ref, r["data"]["t"], r["data"]["w_probe"])
        log(f"  check {label}: {checks[label].get('err_vs_ref', r.get('error'))}")
    res["reference_checks"] = checks
    spreads = [c["err_vs_ref"] for c in checks.values() if "err_vs_ref" in c]
    res["reference_uncertainty"] = max(spreads) if spreads else None
    # modal truncation
    if not args.skip_trunc:
        rt = sc["rtol_trunc"]
        log(f"[{sc['name']}] modal-truncation reference: {sc['trunc_label']}, dop853 rtol {rt:g}")
        r = bc.run_plate(with_solver(sc["trunc_cfg"], "dop853", rt, rt * qs), sc["scene"], work / "trunc", args.trunc_timeout, outputs="w_probe")
        res["truncation"] = {"label": sc["trunc_label"], "cfg": sc["trunc_cfg"], "rtol": rt, **strip(r)}
        if r["ok"]:
            res["truncation"]["err_of_benchmark_model"] = bc.rel_err(r["data"]["t"], r["data"]["w_probe"], t_ref, w_ref)
        log(f"  discretisation error: {res['truncation'].get('err_of_benchmark_model', r.get('error'))}")
    # what every output costs us: the same run with --outputs all and with --outputs w_probe
    # (time spent on --outputs all runs is kept out of the scene budget)
    t_extra = time.perf_counter()
    cfg8 = with_solver(sc["cfg"], "dop853", 1e-8, 1e-8 * qs)
    a = bc.measure(lambda: bc.run_plate(cfg8, sc["scene"], work / "all_outputs" / "all", args.timeout, outputs="all"), args.repeats, args.slow_s)
    b = bc.measure(lambda: bc.run_plate(cfg8, sc["scene"], work / "all_outputs" / "w_probe", args.timeout, outputs="w_probe"), args.repeats, args.slow_s)
    if a.get("ok") and b.get("ok"):
        res["all_outputs"] = {
            "method": "dop853", "rtol": 1e-8, "n_out": int(round(T / sc["scene"]["dt_out"])) + 1,
            "run_s_all": a["run_s"], "run_s_w_probe": b["run_s"], "nfev_all": a["nfev"], "nfev_w_probe": b["nfev"],
            "steps_all": a["steps"], "steps_w_probe": b["steps"], "columns_all": a["columns"], "columns_w_probe": b["columns"],
        }
        log(f"  every output: dop853 rtol 1e-8 {a['run_s']:.4g} s with --outputs all ({len(a['columns'])} columns), "
            f"{b['run_s']:.4g} s with w_probe only")
    else:
        res["all_outputs_error"] = (a.get("error") if not a.get("ok") else b.get("error")) or "failed"
        log(f"  every-output measurement failed: {res['all_outputs_error']}")
    extra_s = time.perf_counter() - t_extra
    # FMU for CVODE
    fmu, why = bc.pack_fmu(sc["cfg"], work / "fmu")
    res["fmu"] = str(fmu) if fmu else why
    # the sweep: loosest tolerance first over all series
    series = series_list(sc, args)
    sweep = tolerance_sweep(args)
    runs = {s["key"]: [] for s in series}
    dead = {}
    budget = args.budget_s * sc.get("budget_share", 1.0)
    sweep = sweep[:: sc.get("sweep_every", 1)]
    res["sweep"] = sweep
    for i, rtol in enumerate(sweep):
        for s in series:
            if i % s.get("every", 1):
                continue
            entry = {"rtol": rtol, "atol": rtol * qs if s["kind"] != "cvode" else None}
            if s["kind"] == "ours" and s["method"] == "dop853" and rtol == rr:
                entry.update(ok=False, skipped=True, error="skipped: this run is the reference")
            elif s["key"] in dead:
                entry.update(ok=False, skipped=True, error=dead[s["key"]])
            elif time.perf_counter() - t_scene - extra_s > budget:
                entry.update(ok=False, skipped=True, error=f"skipped: scene budget {budget:.0f} s used up")
            else:
                timeout = args.timeout
                r = run_one(sc, s, rtol, fmu, work, timeout, args)
                entry.update(strip(r))
                if r.get("ok"):
                    entry["err"] = bc.rel_err(t_ref, w_ref, r["data"]["t"], r["data"]["w_probe"])
                    entry["cost"] = r["run_s"] / T
                    entry["cost_proc"] = r["proc_s"] / T
                    entry["nfev_per_s"] = r["nfev"] / T if r.get("nfev") is not None else None
                    if s["kind"] == "ours" and args.all_outputs_max_s > 0 and r["run_s"] <= args.all_outputs_max_s:
                        # the same run with every output computed and written (--outputs all)
                        t_extra = time.perf_counter()
                        ra = run_one(sc, s, rtol, fmu, work, timeout, args, outputs="all")
                        if ra.get("ok"):
                            entry["cost_all"] = ra["run_s"] / T
                            entry["run_s_all"] = ra["run_s"]
                            entry["nfev_all"] = ra["nfev"]
                        extra_s += time.perf_counter() - t_extra
                    log(f"  {s['label']:<34} rtol {rtol:.0e}: err {entry['err']:.3e}, {r['run_s']:.4g} s (proc {r['proc_s']:.3g} s), nfev {r.get('nfev')}")
                else:
                    log(f"  {s['label']:<34} rtol {rtol:.0e}: FAILED {r.get('error')}")
                    if r.get("timeout"):
                        dead[s["key"]] = f"skipped: rtol {rtol:.0e} timed out"
            runs[s["key"]].append(entry)
    res["series"] = [{**s, "runs": runs[s["key"]]} for s in series]
    res["wall_s"] = time.perf_counter() - t_scene
    res["all_outputs_wall_s"] = extra_s
    return res


# --------------------------------------------------------------------------
# analysis
# --------------------------------------------------------------------------


def points(s: dict, cost_key: str = "cost"):
    ok = [r for r in s.get("runs", []) if r.get("ok") and r.get("err") is not None and math.isfinite(r["err"]) and r.get(cost_key)]
    return [r["err"] for r in ok], [r[cost_key] for r in ok]


def analyse(res: dict) -> dict:
    """Costs at the target errors, ratios to our best, dominance on [1e-9, 1e-3]."""
    ours = [s for s in res["series"] if s.get("kind") == "ours"]
    peers = [s for s in res["series"] if s.get("kind") != "ours"]
    at = {}
    for tgt in TARGETS:
        row = {}
        for s in res["series"]:
            e, c = points(s)
            row[s["key"]] = bc.cost_at(e, c, tgt)
        best = None
        for s in ours:
            c, kind = row[s["key"]]
            if c is not None and (best is None or c < best[1]):
                best = (s["key"], c, kind)
        row["best"] = best
        # our best method with every output computed (--outputs all re-runs, same errors)
        best_all = None
        for s in ours:
            e, c = points(s, "cost_all")
            c, kind = bc.cost_at(e, c, tgt)
            if c is not None and (best_all is None or c < best_all[1]):
                best_all = (s["key"], c, kind)
        row["best_all"] = best_all
        at[tgt] = row
    # dominance: our envelope (min over our methods) vs each peer on a log grid
    grid = np.logspace(-9, -3, 25)

    def interp_only(s, e, bounds=False):
        er, co = points(s)
        c, kind = bc.cost_at(er, co, e)
        return c if kind == "=" or (bounds and kind == "<=") else None

    dom = {}
    for p in peers:
        ratios = []
        for e in grid:
            cp = interp_only(p, e)
            # ours: an upper bound (every point more accurate than e) is valid for "ours on/below"
            co = [interp_only(s, e, bounds=True) for s in ours]
            co = [c for c in co if c is not None]
            if cp is not None and co:
                ratios.append((float(e), cp / min(co)))
        # point dominance: each peer run with error <= 1e-3 against our runs (errors below
        # 3x the reference uncertainty count as equal: they are not resolved)
        floor = 3 * (res.get("reference_uncertainty") or 0.0)
        our_pts = [(max(e, floor), c) for s in ours for e, c in zip(*points(s))]
        pe, pc = points(p)
        peer_pts = [(max(e, floor), c) for e, c in zip(pe, pc) if e <= 1e-3]
        undominated = [(e, c) for e, c in peer_pts if not any(eo <= e and co <= c for eo, co in our_pts)]
        dom[p["key"]] = {
            "covered": len(ratios), "of": len(grid),
            "min_ratio": min(r for _, r in ratios) if ratios else None,
            "err_at_min": min(ratios, key=lambda x: x[1])[0] if ratios else None,
            "max_ratio": max(r for _, r in ratios) if ratios else None,
            "peer_points": len(peer_pts), "dominated": len(peer_pts) - len(undominated),
            "undominated": undominated,
        }
        d = dom[p["key"]]
        if not peer_pts and not ratios:
            d["verdict"] = None
        else:
            d["verdict"] = (d["min_ratio"] is None or d["min_ratio"] >= 1) and not undominated
    return {"at": at, "dominance": dom}


def ratio_text(peer: tuple, best: tuple | None) -> str:
    if best is None or peer[0] is None:
        return "–"
    r = peer[0] / best[1]
    pk, bk = peer[1], best[2]
    if pk == "=" and bk == "=":
        return f"{r:.3g}"
    if pk == "=" and bk == "<=":
        return f"≥ {r:.3g}"
    if pk == "<=" and bk == "=":
        return f"≤ {r:.3g}"
    return "?"


def cost_text(c: tuple) -> str:
    if c[0] is None:
        return "not reached"
    return ("≤ " if c[1] == "<=" else "") + f"{c[0]:.3g}"


# --------------------------------------------------------------------------
# output
# --------------------------------------------------------------------------


STYLE = {
    "ours:dopri5": ("tab:blue", "o", "-"), "ours:dop853": ("tab:orange", "s", "-"), "ours:radau5": ("tab:green", "^", "-"),
    "ours:magnus": ("tab:red", "D", "-"), "ours:cexp": ("tab:gray", "*", "-"), "ours:auto": ("black", "x", "-"), "cvode": ("tab:purple", "v", "--"), "cvode-zoh": ("tab:pink", "v", ":"),
    "scipy:DOP853": ("tab:brown", "s", "--"), "scipy:Radau": ("tab:olive", "^", "--"), "scipy:LSODA": ("tab:cyan", "P", "--"),
}


def plot(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2), sharey=True)
    for ax, key, xl in ((axes[0], "cost", "integration wall time per simulated second (s/s), median"),
                        (axes[1], "nfev_per_s", "right-hand-side evaluations per simulated second")):
        for s in res["series"]:
            pts = [(r[key], r["err"]) for r in s["runs"] if r.get("ok") and r.get(key) and r.get("err") and math.isfinite(r["err"]) and r["err"] > 0]
            n_to = sum(1 for r in s["runs"] if r.get("timeout"))
            lab = s["label"] + (f" ({n_to} timeout)" if n_to else "")
            col, mk, ls = STYLE.get(s["key"], ("k", "x", "-"))
            if pts:
                x, y = zip(*pts)
                ax.loglog(x, y, ls=ls, marker=mk, color=col, label=lab, lw=1.6 if s["kind"] == "ours" else 1.2, ms=5)
            else:
                ax.plot([], [], ls=ls, marker=mk, color=col, label=lab + " (no points)")
            every = [(r["cost_all"], r["err"]) for r in s["runs"] if key == "cost" and r.get("cost_all") and r.get("err") and math.isfinite(r["err"]) and r["err"] > 0]
            if every:
                x, y = zip(*every)
                ax.loglog(x, y, ls=":", marker=mk, mfc="none", color=col, lw=0.9, ms=4, alpha=0.7,
                          label=s["label"] + ", --outputs all")
        for t in TARGETS:
            ax.axhline(t, color="0.85", lw=0.8, zorder=0)
        u = res.get("reference_uncertainty")
        if u:
            ax.axhline(u, color="0.4", ls="--", lw=0.9, label=f"reference uncertainty {u:.1e}")
        tr = res.get("truncation", {}).get("err_of_benchmark_model")
        if tr:
            ax.axhline(tr, color="saddlebrown", ls=":", lw=1.2, label=f"modal truncation error {tr:.1e}")
        ax.set_xlabel(xl)
        ax.grid(True, which="major", alpha=0.3)
    axes[0].set_ylabel("max |w_probe - w_ref| / max |w_ref|")
    axes[1].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"Work-precision: {res['title']}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def scene_md(res: dict, doc_header: str = "") -> list[str]:
    """The report section of one scene (raises KeyError & co. on an incomplete record); with the header of the run
    that made it where that is not the report's own (`doc_header`)."""
    L: list[str] = []
    L += [f"## Scene `{res.get('name', '?')}`: {res.get('title', '')}", ""]
    L += [res.get("note", ""), ""]
    if res.get("header_run") and res["header_run"] != doc_header:
        L += ["Run: " + " ".join(res["header_run"].split("\n")).strip(), ""]
    L += [f"- configuration: `{json.dumps(res.get('cfg'))}`", f"- scene: `{json.dumps(res.get('scene'))}`, atol scale {bc.fmt(res.get('q_scale'), 'g')} m"]
    if res.get("sweep"):
        L += ["- rtol sweep: " + ", ".join(f"{t:.0e}" for t in res["sweep"])]
    if "error" in res:
        L += ["", f"**{res['error']}**", ""]
        return L
    if "reference" not in res or "analysis" not in res:
        L += ["", "**no reference or no runs recorded for this scene (skipped)**", ""]
        return L
    ref = res["reference"]
    L += [f"- reference: our {ref['method']} at rtol {ref['rtol']:g}, atol {ref['atol']:.1e} ({ref['steps']} steps, {ref['run_s']:.3g} s); "
          f"max |w_ref| = {ref['max_abs_w']:.4g} m"]
    for lab, c in res.get("reference_checks", {}).items():
        L += [f"  - check, {lab}: " + (f"differs by {c['err_vs_ref']:.2e}" if "err_vs_ref" in c else f"failed: {c.get('error')}")]
    u = res.get("reference_uncertainty")
    L += [f"  - reference uncertainty (largest check difference): {bc.fmt(u, '.2e')}; errors below it are not resolved"]
    tr = res.get("truncation")
    if tr:
        if tr.get("ok"):
            L += [f"- discretisation (modal truncation) error of the benchmarked model, against {tr['label']} at rtol {tr['rtol']:g}: "
                  f"{tr['err_of_benchmark_model']:.2e} — reported separately; all errors in the tables are solver errors against the same-basis reference"]
        else:
            L += [f"- modal-truncation reference ({tr['label']}) failed: {tr.get('error')}"]
    if any(r.get("ok") and "outputs" not in r for sr in res["series"] if sr.get("kind") == "ours" for r in sr.get("runs", [])):
        L += ["- **these runs predate `plate simulate --outputs`: our costs below include computing and writing every output "
              "at every output point, not w_probe only**"]
    ao = res.get("all_outputs")
    if ao:
        try:
            L += [f"- our cost with every output computed: {ao['method']} at rtol {ao['rtol']:g} takes {ao['run_s_all']:.3g} s with `--outputs all` "
                  f"({len(ao['columns_all'])} CSV columns at each of the {ao['n_out']} output points; {ao['steps_all']} steps, {ao['nfev_all']} rhs) "
                  f"vs {ao['run_s_w_probe']:.3g} s with w_probe only ({ao['steps_w_probe']} steps, {ao['nfev_w_probe']} rhs), "
                  f"i.e. {ao['run_s_all'] / ao['run_s_w_probe']:.3g}× — the tables and the left panels use w_probe only"]
        except (KeyError, TypeError, ZeroDivisionError):
            L += ["- the `--outputs all` measurement of this scene is incomplete in the json (skipped)"]
    elif res.get("all_outputs_error"):
        L += [f"- the `--outputs all` measurement failed: {res['all_outputs_error']}"]
    L += [f"- scene wall time {bc.fmt(res.get('wall_s'), '.0f')} s"
          + (f" (of which {res['all_outputs_wall_s']:.0f} s `--outputs all` runs)" if isinstance(res.get("all_outputs_wall_s"), (int, float)) else "")
          + f"; plot `work_precision_{res['name']}.png`", ""]
    an = res["analysis"]
    has_all = any(an["at"][t].get("best_all") for t in TARGETS)
    if has_all:
        L += ["Columns \"ratio (all outputs)\": the same peer cost against our best method re-run with `--outputs all` "
              "(every output computed and written at every output point; same steps, so the same errors). "
              "Row \"ours, best, --outputs all\": that cost.", ""]
    per = 3 if has_all else 2
    hdr = "| series | " + " | ".join(f"cost @ {t:.0e} (s/s) | ratio @ {t:.0e}" + (f" | ratio (all outputs) @ {t:.0e}" if has_all else "") for t in TARGETS) + " |"
    L += [hdr, "|" + "---|" * (1 + per * len(TARGETS))]

    def best_cell(b):
        return "–" if b is None else cost_text((b[1], b[2])) + f" ({b[0].split(':')[1]})"

    cells = []
    for t in TARGETS:
        cells += [best_cell(an["at"][t]["best"]), "1"] + (["–"] if has_all else [])
    L += ["| **ours, best** | " + " | ".join(cells) + " |"]
    if has_all:
        cells = []
        for t in TARGETS:
            cells += [best_cell(an["at"][t]["best_all"]), "–", "1"]
        L += ["| **ours, best, --outputs all** | " + " | ".join(cells) + " |"]
    for s in res["series"]:
        cells = []
        for t in TARGETS:
            c = an["at"][t][s["key"]]
            cells += [cost_text(c), ratio_text(c, an["at"][t]["best"])]
            if has_all:
                cells += [ratio_text(c, an["at"][t]["best_all"]) if s["kind"] != "ours" else "–"]
        L += [f"| {s['label']} | " + " | ".join(cells) + " |"]
    L += ["", "Is our best method on/below each peer's curve for errors 1e-9 … 1e-3? Two checks: the cost ratio peer / our envelope "
          "(cheapest of our methods) at 25 log-spaced errors where the peer's curve is interpolated (ours may be an upper bound); and "
          "every peer run with error ≤ 1e-3 must be beaten by some run of ours (error and cost both ≤; errors below 3 × the "
          "reference uncertainty count as equal).", ""]
    L += ["| peer | errors covered | min ratio (peer / ours) | at error | max ratio | peer runs beaten by ours | ours on/below |", "|---|---|---|---|---|---|---|"]
    for k, d in an["dominance"].items():
        lab = next(s["label"] for s in res["series"] if s["key"] == k)
        verdict = {None: "–", True: "yes", False: "no"}[d.get("verdict")]
        L += [f"| {lab} | {d['covered']}/{d['of']} | {bc.fmt(d['min_ratio'])} | {bc.fmt(d['err_at_min'], '.1e')} | {bc.fmt(d['max_ratio'])} | {d['dominated']}/{d['peer_points']} | {verdict} |"]
    fails = [(s["label"], r) for s in res["series"] for r in s["runs"] if not r.get("ok")]
    if fails:
        L += ["", "Missing points: " + "; ".join(f"{lab} rtol {r['rtol']:.0e}: {r.get('error')}" for lab, r in fails)]
    L += [""]
    return L


def write_md(doc: dict, path: Path) -> None:
    args = doc.get("args") or {}
    L = [f"# Work-precision benchmark{' (quick mode: tiny sweep, short scenes)' if doc.get('quick') else ''}", "", doc.get("header", "")]
    L += [
        "How to read: error = max_t |w_probe − w_ref| / max_t |w_ref| against the scene's reference (below). "
        "Cost = the median integration wall time each tool reports (plate simulate `--outputs w_probe`: \"run\", everything "
        "after assembly, i.e. the integration plus w_probe alone at every output point and the two-column CSV — only w_probe "
        "is computed, as by the peers; pyplate: the solve_ivp call, w_probe computed afterwards and not counted; CVODE: the fmpy simulate_fmu call on an extracted "
        "FMU, recording only w_probe) divided by the simulated time; this is what the plots' left panels "
        "and the tables show. What every output (torque, J_eff, energies, angular momentum, q, qd, ...) costs us is shown "
        "separately: per scene, our DOP853 at rtol 1e-8 with `--outputs all` against `--outputs w_probe`, and, where our "
        "w_probe-only run took at most "
        + (f"{args['all_outputs_max_s']:g} s" if isinstance(args.get("all_outputs_max_s"), (int, float)) else "a few seconds")
        + ", the same sweep run again with `--outputs all` (columns \"ratio (all outputs)\": peer cost / cost of our best "
        "method with every output computed and written at every output point, at the same errors; dotted series in the plots). Process wall times (with start-up, imports, assembly) and right-hand-side evaluation "
        "counts are in work_precision.json and the plots' right panels. Costs at a target error are interpolated in "
        "log-log on each series' Pareto front; \"≤ c\" means every point of the series was more accurate than the "
        "target (its cheapest cost is an upper bound; where runs on both sides of the target exist but the less accurate ones were dearer, the cost of the cheapest run reaching the target is given as is), \"not reached\" that no point got that accurate (or the "
        "runs that would have timed out). Ratio = series cost / cost of our best method at the same error (> 1: ours faster); \"≥\"/\"≤\" where one of the two costs is a bound, \"?\" where both are.",
        "",
        f"Tolerances: rtol swept over {', '.join(f'{t:.0e}' for t in doc.get('sweep', []))} (loosest first; a scene may use every other value, listed per scene), atol = rtol × the scene's "
        "displacement scale for our methods and scipy; CVODE gets rtol and fmpy's abstol = rtol × the FMU's state nominals "
        "(h for transverse q, h²/a for in-plane q, × omega_1 for rates). Timeouts: "
        f"{bc.fmt(args.get('timeout'), '.0f')} s per run (a timeout ends the series), scene budget {bc.fmt(args.get('budget_s'), '.0f')} s "
        "(the `--outputs all` runs do not count against it).",
        "",
        "CVODE input: stock fmpy 0.3.32 `simulate_fmu` sets the inputs only at output points, not in CVODE's "
        "right-hand side, i.e. omega and omega_dot are held over each output interval whatever the tolerance. The "
        "series \"CVODE (fmpy ME)\" wraps fmpy's right-hand-side callback to set omega(t), omega_dot(t) of the "
        "analytic profile first (everything else is fmpy's: BDF, dense direct solver, abstol from the nominals, "
        "max step t_end/50); the paper scene also shows stock fmpy (\"stock input hold\").",
        "",
    ]
    for res in doc.get("scenes", []):
        try:
            L += scene_md(res, doc.get("header_run", ""))
        except (KeyError, TypeError, ValueError, IndexError, StopIteration) as e:
            L += [f"## Scene `{res.get('name', '?')}`", "", f"**this scene's record is incomplete ({type(e).__name__}: {e}); skipped**", ""]
    L += ["## Targets", ""]
    for line in doc["targets"]:
        L += [f"- {line}"]
    L += [""]
    path.write_text("\n".join(L))


def targets(doc: dict) -> list[str]:
    out = []
    paper = next((r for r in doc.get("scenes", []) if r.get("name") == "paper" and "analysis" in r), None)
    if paper:
        row = paper["analysis"]["at"][1e-6]
        for key, need in (("cvode", 20.0), ("scipy:DOP853", 100.0)):
            if key not in row:
                continue
            c = row.get(key)
            txt = ratio_text(c, row["best"]) if c else "–"
            if c is None or c[0] is None or row["best"] is None:
                verdict = "not measurable (series did not reach 1e-6)"
            else:
                r = c[0] / row["best"][1]
                lower = c[1] == "="  # ours exact or an upper bound: r is exact or a lower bound
                upper = row["best"][2] == "="  # peer exact or an upper bound: r is exact or an upper bound
                if r >= need and lower:
                    verdict = "met"
                elif r < need and upper:
                    verdict = "MISSED"
                else:
                    verdict = "not determined (the costs at 1e-6 are bounds)"
            lab = next((s.get("label", key) for s in paper["series"] if s.get("key") == key), key)
            extra = ""
            if row.get("best_all") and c and c[0] is not None:
                extra = f" (against our best with --outputs all, every output computed: ratio {ratio_text(c, row['best_all'])})"
            b = row["best"]
            out.append(f"paper scene at 1e-6: ours ≥ {need:g}x faster than {lab}: ratio {txt}" + (f" (ours: {b[0].split(':')[1]})" if b else "") + f" → {verdict}{extra}")
    for r in doc.get("scenes", []):
        if "analysis" not in r:
            continue
        bad = [(k, d) for k, d in r["analysis"]["dominance"].items() if d.get("verdict") is False]
        unc = [k for k, d in r["analysis"]["dominance"].items() if d.get("verdict") is None]
        labels = {s.get("key"): s.get("label", s.get("key")) for s in r.get("series", [])}
        if bad:
            v = "MISSED: " + ", ".join(labels[k] + (f" cheaper by up to {1 / d['min_ratio']:.3g}x (at error {d['err_at_min']:.1e})" if d["min_ratio"] is not None and d["min_ratio"] < 1 else "")
                                       + (f", {len(d['undominated'])} of its {d['peer_points']} runs not beaten by any run of ours" if d["undominated"] else "") for k, d in bad)
        else:
            v = "met where compared"
        if unc:
            v += "; no overlap with " + ", ".join(labels[k] for k in unc)
        out.append(f"scene {r['name']}: our best on/below every peer curve on 1e-9 … 1e-3: {v}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="tiny sweep, short scenes (smoke test, < 60 s)")
    ap.add_argument("--out-dir", default=str(bc.BENCH_DIR))
    ap.add_argument("--scenes", default="", help="comma-separated subset of paper,cfff,full")
    ap.add_argument("--paper-t-end", type=float, default=1.0)
    ap.add_argument("--full-t-end", type=float, default=0.005)
    ap.add_argument("--timeout", type=float, default=None, help="per run (default 45 s, quick 15 s)")
    ap.add_argument("--ref-timeout", type=float, default=None, help="reference runs (default 600 s, quick 30 s)")
    ap.add_argument("--trunc-timeout", type=float, default=None, help="modal-truncation reference (default 300 s)")
    ap.add_argument("--budget-s", type=float, default=None, help="wall-time budget per scene (default 450 s, quick 20 s)")
    ap.add_argument("--repeats", type=int, default=None, help="runs per point when fast (default 3, quick 1)")
    ap.add_argument("--all-outputs-max-s", type=float, default=5.0,
                    help="re-run each of our sweep points with --outputs all when its w_probe-only run took at most this many seconds "
                         "(the \"ratio (all outputs)\" columns; 0: off). The separate dop853 rtol 1e-8 measurement always runs")
    ap.add_argument("--slow-s", type=float, default=10.0, help="a run slower than this (process s) is not repeated")
    ap.add_argument("--skip-trunc", action="store_true", help="no modal-truncation reference (default in --quick)")
    ap.add_argument("--work", default=None, help="keep the runs' files here (default: a temporary directory)")
    ap.add_argument("--from-json", default=None, help="no runs: re-derive tables, plots and targets from the raw runs of an earlier work_precision.json")
    args = ap.parse_args(argv)
    argv_txt = sys.argv[1:] if argv is None else list(argv)
    if args.from_json:
        return rederive(Path(args.from_json), Path(args.out_dir), argv_txt)
    q = args.quick
    args.timeout = args.timeout or (15.0 if q else 45.0)
    args.ref_timeout = args.ref_timeout or (30.0 if q else 600.0)
    args.trunc_timeout = args.trunc_timeout or 300.0
    args.budget_s = args.budget_s or (20.0 if q else 450.0)
    args.repeats = args.repeats or (1 if q else 3)
    args.skip_trunc = args.skip_trunc or q
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if not bc.plate_bin().exists():
        print(f"missing {bc.plate_bin()}: run cargo build --release", file=sys.stderr)
        return 2
    work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="bench_wp_"))
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    def log(msg):
        print(f"[{time.perf_counter() - t0:7.1f} s] {msg}", file=sys.stderr, flush=True)

    header = bc.machine_header("scripts/bench_work_precision.py", argv_txt)
    doc = {"header": header, "quick": q, "args": vars(args), "sweep": tolerance_sweep(args), "targets_errors": TARGETS, "scenes": []}
    try:
        for sc in build_scenes(args, work):
            log(f"scene {sc['name']}: {sc['title']}")
            res = run_scene(sc, args, work / sc["name"], log)
            if "series" in res:
                res["analysis"] = analyse(res)
                plot(res, out / f"work_precision_{sc['name']}.png")
            doc["scenes"].append(res)
    finally:
        if not args.work:
            shutil.rmtree(work, ignore_errors=True)
    doc["total_wall_s"] = time.perf_counter() - t0
    doc["header"] = doc["header_run"] = header + f"Total benchmark wall time {doc['total_wall_s']:.0f} s.\n"
    for res in doc["scenes"]:
        res["header_run"] = doc["header_run"]
    if args.scenes:
        merge_kept_scenes(doc, out / "work_precision.json")
    doc["targets"] = targets(doc)
    write_md(doc, out / "work_precision.md")
    bc.write_json(out / "work_precision.json", jsonable(doc))
    for line in doc["targets"]:
        log(line)
    log(f"wrote {out}/work_precision.md, work_precision.json, work_precision_*.png")
    return 0


def reanalyse(res: dict, plot_path: Path | None = None) -> str | None:
    """The analysis of a scene record read back from a work_precision.json, derived again from its raw runs (the stored
    one is stale, and keyed by strings in the json), and its plot into `plot_path` if given. A record without runs or
    reference is left without analysis; one whose runs cannot be analysed too, and the reason is returned."""
    res.pop("analysis", None)
    if "series" not in res or "reference" not in res:
        return None
    try:
        res["analysis"] = analyse(res)
        if plot_path is not None:
            plot(res, plot_path)
    except (KeyError, TypeError, ValueError) as e:
        res.pop("analysis", None)
        return f"{type(e).__name__}: {e}"
    return None


def merge_kept_scenes(doc: dict, old_json: Path) -> None:
    """With --scenes: the scenes not run this time are kept from the earlier report in --out-dir (its raw runs,
    re-analysed, each with the header of the run that made it), in the order of SCENES_ORDER, so that one scene
    can be regenerated without losing the others. Nothing is kept from a report of the other mode (--quick or not)."""
    try:
        old = json.loads(old_json.read_text())
    except (OSError, ValueError):
        return
    if not isinstance(old, dict) or bool(old.get("quick")) != bool(doc.get("quick")):
        return
    ran = {r.get("name") for r in doc["scenes"]}
    kept = []
    for res in old.get("scenes", []):
        if res.get("name") in ran:
            continue
        res.setdefault("header_run", old.get("header_run", old.get("header", "")))
        reanalyse(res)
        kept.append(res)
    order = {name: i for i, name in enumerate(SCENES_ORDER)}
    doc["scenes"] = sorted(doc["scenes"] + kept, key=lambda r: order.get(r.get("name"), len(order)))
    if kept:
        doc["header"] += ("Scenes " + ", ".join(f"`{r['name']}`" for r in kept) + " kept from the earlier report "
                          "(the header of their own run is given in their section).\n")


def jsonable(o):
    if isinstance(o, dict):
        return {(f"{k:.0e}" if isinstance(k, float) else k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def rederive(src: Path, out: Path, argv_txt: list[str]) -> int:
    """Tables, plots and targets again from the raw runs of a work_precision.json (no new runs).
    Parts missing from an older json (e.g. the --outputs all measurement) are skipped; a scene
    whose raw runs cannot be analysed is reported as skipped, not a traceback."""
    try:
        doc = json.loads(src.read_text())
    except (OSError, ValueError) as e:
        print(f"cannot read {src}: {e}", file=sys.stderr)
        return 2
    if not isinstance(doc, dict) or not isinstance(doc.get("scenes"), list):
        print(f"{src}: no \"scenes\" list, not a work_precision.json", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    for res in doc["scenes"]:
        why = reanalyse(res, out / f"work_precision_{res.get('name', 'scene')}.png")
        if why:
            print(f"scene {res.get('name')}: cannot re-derive ({why}), skipped", file=sys.stderr)
    doc["targets"] = targets(doc)
    run_header = doc.get("header_run", doc.get("header", ""))
    doc["header_run"] = run_header
    doc["header"] = run_header + (f"Tables, plots and targets re-derived from these runs' raw data (no new runs) by "
                                  f"`scripts/bench_work_precision.py {' '.join(argv_txt)}` on {time.strftime('%Y-%m-%d %H:%M:%S %Z')}.\n")
    write_md(doc, out / "work_precision.md")
    bc.write_json(out / "work_precision.json", jsonable(doc))
    for line in doc["targets"]:
        print(line, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

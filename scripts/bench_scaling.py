#!/usr/bin/env python3
"""Cost against mode count n = 1 … ~100 (issue 4 target: cost grows no faster
than O(n²) for the linear levels and O(n × quadrature points) for the
nonlinear ones).

For each level and transverse mode grid [k, k] / [k, k+1] (ssss, in-plane
fixed), one `plate simulate` at constant hub speed (a third of the first
natural frequency, 10 output points; every mode starts displaced by 1e-3 h)
measures, side by side in one run (with `--outputs w_probe`: only w_probe is
computed at the output points, so the "run" time is the integration's, not
polluted by J_eff, the energies or the CSV of every coordinate):

* cost per right-hand-side evaluation (integration time / evaluations), the
  quantity the targets are about: O(n²) for a linear level (a dense n × n
  product), O(n·N_q) for the nonlinear level (N_q quadrature points);
* cost per simulated second with DOP853 (rtol 1e-8): grows faster, as the
  explicit step follows the highest natural frequency (∝ n for a plate);
* Magnus (linear levels): the step at constant speed is the exact flow,
  so cost per simulated second is one cached exponential plus O(n²) per step.
* auto at the stiffened level (the cached exponential, `cexp`; at constant
  speed it keeps it): one O(n³) exponential set-up per run, then O(n²) per
  1 ms output step; measured as the difference of runs over 1 s and 6 s
  (cost of running on, per simulated second; "per rhs" is then per
  coefficient evaluation) with the set-up reported apart.

Writes docs/bench/scaling.png, docs/bench/scaling.md and scaling.json.
Timings are medians of --repeats runs (default 3). Usage:

    .venv/bin/python scripts/bench_scaling.py [--quick] [--out-dir docs/bench]
"""

from __future__ import annotations

import argparse
import json
import re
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

OUTPUTS = "w_probe"  # `plate simulate --outputs`: only w_probe at the output points (integration cost only)
RE = re.compile(r"run ([0-9.eE+-]+) s, (\d+) steps \((\d+) rejected\), (\d+) rhs evaluations, (\d+) quadrature points")


def first_frequency(cfg: dict, work: Path) -> float:
    c = work / "modes.json"
    c.write_text(json.dumps(cfg))
    out = subprocess.check_output([str(plate_bin()), "modes", "--config", str(c)], text=True)
    return json.loads(out)["frequencies"][0]


def one(cfg: dict, t_end: float, work: Path, repeats: int, dt_out: float | None = None) -> dict | None:
    c, s, o = work / "c.json", work / "s.json", work / "o.csv"
    c.write_text(json.dumps(cfg))
    w = 0.0
    if cfg["level"] != "rigid":
        w = first_frequency(cfg, work) / 3.0
    s.write_text(json.dumps({"profile": "constant", "omega": w, "t_end": t_end, "dt_out": dt_out or t_end / 10}))
    runs = []
    for _ in range(repeats):
        p = subprocess.run([str(plate_bin()), "simulate", "--config", str(c), "--scene", str(s), "--out", str(o), "--outputs", OUTPUTS],
                           capture_output=True, text=True, timeout=600)
        m = RE.search(p.stderr)
        if p.returncode != 0 or not m:
            print(f"  failed: {p.stderr.strip()[-300:]}", file=sys.stderr)
            return None
        runs.append((float(m.group(1)), int(m.group(2)), int(m.group(4)), int(m.group(5))))
    run_s = statistics.median(r[0] for r in runs)
    steps, rhs, npts = runs[0][1], runs[0][2], runs[0][3]
    return {"run_s": run_s, "steps": steps, "rhs": rhs, "points": npts,
            "per_rhs_s": run_s / max(rhs, 1), "per_sim_s": run_s / t_end}


def one_marginal(cfg: dict, t_end: float, work: Path, repeats: int) -> dict | None:
    """The cached exponential (auto at a linear level, constant speed): one
    exponential set up front (O(n³), once per run), then O(n²) per 1 ms
    output step. Runs over t_end and 6 t_end with 1 ms outputs; the
    difference per simulated second (over 5 t_end, so that the running cost
    is not lost in the noise of the set-up) is the cost of running on, the
    rest the one-off set-up (both reported)."""
    a = one(cfg, t_end, work, repeats, dt_out=1e-3)
    b = one(cfg, 6 * t_end, work, repeats, dt_out=1e-3)
    if a is None or b is None:
        return None
    per_sim = max(b["run_s"] - a["run_s"], 1e-12) / (5 * t_end)
    d_rhs = max(b["rhs"] - a["rhs"], 1)
    return {"run_s": b["run_s"], "steps": b["steps"], "rhs": b["rhs"], "points": b["points"],
            "per_rhs_s": max(b["run_s"] - a["run_s"], 1e-12) / d_rhs, "per_sim_s": per_sim, "steps_diff": b["steps"] - a["steps"],
            "setup_s": max(a["run_s"] - per_sim * t_end, 0.0), "marginal": True}


def fit_slope(n, y) -> float:
    n, y = np.log(np.asarray(n, float)), np.log(np.asarray(y, float))
    return float(np.polyfit(n, y, 1)[0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="k up to 4, one repeat (smoke test)")
    ap.add_argument("--out-dir", default=str(ROOT / "docs" / "bench"))
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    repeats = 1 if args.quick else args.repeats
    kmax_lin = 4 if args.quick else 10
    kmax_nl = 3 if args.quick else 7
    grids = lambda kmax: [(k, k2) for k in range(1, kmax + 1) for k2 in (k, k + 1) if k * k2 <= kmax * kmax]
    series = [
        ("linear", "dop853", kmax_lin), ("stiffened", "dop853", kmax_lin),
        ("stiffened", "magnus", kmax_lin), ("stiffened", "auto", kmax_lin), ("nonlinear", "dop853", kmax_nl),
    ]
    results = {}
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as td:
        work = Path(td)
        for level, method, kmax in series:
            key = f"{level}/{method}"
            results[key] = []
            for kx, ky in grids(kmax):
                n = kx * ky
                # every mode starts at 1e-3 h (0.02 mm): all frequencies ring
                cfg = {"level": level, "modes": {"transverse": [kx, ky]},
                       "solver": {"method": method, "rtol": 1e-8, "atol": 1e-12},
                       "initial": {"q": [2e-5] * n}}
                # simulated time: long enough for ~1e3 steps of the explicit method
                t_end = 0.02 if n <= 30 else 0.005
                if method == "auto":
                    t_end = 1.0
                    r = one_marginal(cfg, t_end, work, repeats)
                else:
                    r = one(cfg, t_end, work, repeats)
                if r is None:
                    continue
                r.update({"n": n, "grid": [kx, ky], "t_end": t_end})
                results[key].append(r)
                print(f"{key:20s} n={n:4d} Nq={r['points']:5d}: {r['per_rhs_s'] * 1e6:9.3f} us/rhs, "
                      f"{r['per_sim_s']:9.3e} s per simulated s, {r['steps']} steps", flush=True)
    elapsed = time.perf_counter() - t_start

    # fits over the upper half of n (asymptotic regime)
    fits = {}
    for key, rows in results.items():
        big = [r for r in rows if r["n"] >= 9]
        if len(big) < 3:
            continue
        ns = [r["n"] for r in big]
        fits[key] = {
            "per_rhs_vs_n": fit_slope(ns, [r["per_rhs_s"] for r in big]),
            "per_rhs_vs_n_Nq": fit_slope([r["n"] * r["points"] for r in big], [r["per_rhs_s"] for r in big]),
            "per_sim_s_vs_n": fit_slope(ns, [r["per_sim_s"] for r in big]),
        }

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.8))
    for key, rows in results.items():
        if not rows:
            continue
        n = [r["n"] for r in rows]
        ax[0].loglog(n, [r["per_rhs_s"] for r in rows], "o-", label=key)
        ax[1].loglog(n, [r["per_sim_s"] for r in rows], "o-", label=key)
    for a, what in zip(ax, ("integration time per rhs evaluation (s)", "integration time per simulated second (s/s)")):
        nn = np.array([1, 110.0])
        ref = a.get_lines()[0].get_ydata()[0] if a.get_lines() else 1e-6
        a.loglog(nn, ref * nn ** 2, "k--", lw=0.8, label="∝ n²")
        a.loglog(nn, ref * nn, "k:", lw=0.8, label="∝ n")
        a.set_xlabel("transverse modes n")
        a.set_ylabel(what)
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("rotating plate: cost against mode count (constant speed ω₁/3, rtol 1e-8)")
    fig.tight_layout()
    fig.savefig(out / "scaling.png", dpi=120)

    doc = {"header": machine_header("bench_scaling.py", sys.argv[1:]), "elapsed_s": elapsed, "outputs": OUTPUTS, "results": results, "fits": fits}
    (out / "scaling.json").write_text(json.dumps(doc, indent=1))
    lines = [
        "# Cost against mode count",
        "",
        "Generated by `scripts/bench_scaling.py` (do not edit). " + doc["header"].replace("\n", " "),
        "",
        f"Every run is `plate simulate --outputs {OUTPUTS}` at constant hub speed ω₁/3 with 10 output points: only w_probe is "
        "computed and written at the output points, so the times (the tool's \"run\": everything after assembly) are the "
        "integration's — per right-hand-side evaluation and per simulated second — without the cost of J_eff, the energies "
        "or writing every coordinate.",
        "",
        "Log–log slopes fitted over n ≥ 9 (cost ∝ n^slope):",
        "",
        "| series | per rhs vs n | per rhs vs n·N_q | per simulated s vs n |",
        "|---|---|---|---|",
    ]
    for key, f in fits.items():
        lines.append(f"| {key} | {f['per_rhs_vs_n']:.2f} | {f['per_rhs_vs_n_Nq']:.2f} | {f['per_sim_s_vs_n']:.2f} |")
    lines += ["", "stiffened/auto (the cached exponential at constant speed): s per simulated s is the cost of running on "
              "(difference of a 6 s and a 1 s run with 1 ms outputs, per simulated second of the difference), µs per rhs is per coefficient evaluation, and the "
              "one-off exponential set-up of a run is the last column.", "",
              "| series | n | N_q | µs per rhs | s per simulated s | steps | one-off set-up (s) |", "|---|---|---|---|---|---|---|"]
    for key, rows in results.items():
        for r in rows:
            setup = f"{r['setup_s']:.3e}" if r.get("marginal") else "–"
            lines.append(f"| {key} | {r['n']} | {r['points']} | {r['per_rhs_s'] * 1e6:.3f} | {r['per_sim_s']:.3e} | {r['steps']} | {setup} |")
    lines += ["", "![scaling](scaling.png)", ""]
    (out / "scaling.md").write_text("\n".join(lines))
    print(f"wrote {out}/scaling.png, scaling.md, scaling.json in {elapsed:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

#!/usr/bin/env python3
"""Model-level table (issue 4, "model only what a scene needs").

For three scenes, runs `plate recommend --json` (src/model_levels.rs: every
level and transverse mode count against a reference model, modelling error
of w_probe and tau_hub, integration cost per simulated second) and writes
docs/bench/model_levels.md and model_levels.json. Nothing here computes an
error itself; it formats what `plate recommend` measured.

Scenes:
  paper     the paper's scene (docs/model.md §7): ssss 1 m × 0.5 m × 20 mm steel,
            spin-up to 2π rad/s over 25 s, x3(0) = 0.1, its first 5 s (the
            nonlinear reference costs ~20 s per simulated second);
            reference: level nonlinear, 3×3 modes (level full is not run
            here: at its cost of tens of seconds per simulated second
            with DOP853, what auto runs there (docs/bench/nonlinear.md (e),
            the first 20 ms of this scene), each of its candidates would
            take minutes);
  fast      the same plate spun up to half its first natural frequency in
            40 ms, 50 ms (Euler and Coriolis loads excite in-plane modes);
            reference: level full, 3×3 modes;
  cfff      a thin cantilever (CFFF, h = 2 mm) spun up to twice its first
            natural frequency over 10 s, 12 s (the linear level diverges
            above ω₁); reference: level nonlinear, 4×3 modes.

Usage: .venv/bin/python scripts/model_levels.py [--quick] [--out-dir docs/bench]
(--quick shortens every scene to a tenth and uses fewer modes: a smoke test).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_common import machine_header, plate_bin  # noqa: E402


def first_frequency(cfg: dict, work: Path) -> float:
    p = work / "m.json"
    p.write_text(json.dumps(cfg))
    return json.loads(subprocess.check_output([str(plate_bin()), "modes", "--config", str(p)], text=True))["frequencies"][0]


def scenes(quick: bool, work: Path) -> list[dict]:
    paper_cfg = {"initial": {"q": [0.1 * 0.02] + [0.0] * 8}}
    cfff_cfg = {"boundary": "cfff", "plate": {"a": 1.0, "b": 0.5, "h": 0.002}, "modes": {"transverse": [3, 2]},
                "initial": {"q": [0.1 * 0.002] + [0.0] * 5}}
    w1_paper = first_frequency({}, work)
    w1_cfff = first_frequency({k: v for k, v in cfff_cfg.items() if k != "initial"}, work)
    f = 0.1 if quick else 1.0
    out = [
        {"name": "paper", "config": paper_cfg,
         "scene": {"profile": "spinup", "omega_s": 2 * math.pi, "t_ramp": 25.0, "t_end": 5.0 * f, "dt_out": 0.01},
         "levels": "rigid,linear,stiffened,averaged,nonlinear", "reference": "nonlinear", "max_modes": 2 if quick else 3},
        {"name": "fast", "config": paper_cfg,
         "scene": {"profile": "spinup", "omega_s": 0.5 * w1_paper, "t_ramp": 0.04, "t_end": 0.05 * (0.2 if quick else 1.0), "dt_out": 1e-4},
         "levels": "rigid,linear,stiffened,averaged,nonlinear,full", "reference": "full", "max_modes": 2 if quick else 3},
        {"name": "cfff", "config": cfff_cfg,
         "scene": {"profile": "spinup", "omega_s": 2.0 * w1_cfff, "t_ramp": 10.0, "t_end": 12.0 * f, "dt_out": 0.01},
         "levels": "rigid,linear,stiffened,averaged,nonlinear", "reference": "nonlinear", "max_modes": 3 if quick else 4},
    ]
    out[0]["omega_1"], out[1]["omega_1"], out[2]["omega_1"] = w1_paper, w1_paper, w1_cfff
    return out


def fmt_modes(t) -> str:
    return f"{t[0]}×{t[1]}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out-dir", default=str(ROOT / "docs" / "bench"))
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--render-only", action="store_true", help="rewrite model_levels.md from the model_levels.json of --out-dir")
    args = ap.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = []
    if args.render_only:
        saved = json.loads((out / "model_levels.json").read_text())
        return render(out, saved["header"], saved["scenes"], saved.get("elapsed_s", 0.0))
    with tempfile.TemporaryDirectory() as td:
        work = Path(td)
        for sc in scenes(args.quick, work):
            if args.only and sc["name"] not in args.only.split(","):
                continue
            c, s, j = work / f"{sc['name']}_c.json", work / f"{sc['name']}_s.json", work / f"{sc['name']}.json"
            c.write_text(json.dumps(sc["config"]))
            s.write_text(json.dumps(sc["scene"]))
            cmd = [str(plate_bin()), "recommend", "--config", str(c), "--scene", str(s), "--levels", sc["levels"],
                   "--reference", sc["reference"], "--max-modes", str(sc["max_modes"]), "--json", str(j)]
            print(f"{sc['name']}: {' '.join(cmd[1:])}", flush=True)
            ts = time.perf_counter()
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
            if p.returncode != 0:
                print(p.stderr[-2000:], file=sys.stderr)
                return 1
            print(p.stdout, flush=True)
            doc = json.loads(j.read_text())
            doc.update({"name": sc["name"], "config": sc["config"], "scene": sc["scene"], "omega_1": sc["omega_1"],
                        "wall_s": time.perf_counter() - ts})
            results.append(doc)
    elapsed = time.perf_counter() - t0
    header = machine_header("scripts/model_levels.py", sys.argv[1:])
    (out / "model_levels.json").write_text(json.dumps({"header": header, "scenes": results, "elapsed_s": elapsed}, indent=1))
    return render(out, header, results, elapsed)


def render(out: Path, header: str, results: list, elapsed: float) -> int:
    L = ["# Model levels: modelling error against cost", "",
         header.replace("\n", " "), "",
         "Errors: max over the output grid of |x − x_ref| / max |x_ref| for the probe deflection w_probe and the hub "
         "torque tau_hub, against the reference model named per scene (the configuration's solver tolerances: each level's default rtol, "
         "1e-8 and 1e-10 at level nonlinear, and the default atol, 5e-11 × plate.h: 1e-12 m on the paper's plate). "
         "Cost: integration wall time per simulated second (assembly excluded). The rigid level has no deflection "
         "(its w error is 1 by definition).", ""]
    for d in results:
        sc = d["scene"]
        L += [f"## Scene `{d['name']}`", "",
              f"Configuration `{json.dumps(d['config'])}`, scene `{json.dumps(sc)}`; ω₁ = {d['omega_1']:.4g} rad/s. "
              f"Reference: level {d['reference']['level']}, {fmt_modes(d['reference']['transverse'])} transverse modes, "
              f"{d['reference']['dofs']} dofs, {d['reference']['cost_s_per_s']:.3g} s per simulated s.", "",
              "| level | modes | dofs | error w_probe | error tau_hub | cost (s/s) | rhs evaluations |",
              "|---|---|---|---|---|---|---|"]
        for r in d["rows"]:
            L.append(f"| {r['level']} | {fmt_modes(r['transverse'])} | {r['dofs']} | {r['err_w']:.2e} | {r['err_tau']:.2e} | "
                     f"{r['cost_s_per_s']:.3g} | {r['rhs']} |")
        L += ["", "Cheapest model within a target error:", "", "| target | for w_probe | for w_probe and tau_hub |", "|---|---|---|"]
        for b in d["by_target"]:
            ref = d["reference"]

            def cell(x):
                if x is None:
                    return "none within target"
                c = f"{x['level']} {fmt_modes(x['transverse'])} ({x['cost_s_per_s']:.3g} s/s)"
                if x["level"] == ref["level"] and x["transverse"] == ref["transverse"]:
                    c += " = the reference: nothing cheaper is within the target (more modes needed to know the error)"
                return c
            L.append(f"| {b['target']:.0e} | {cell(b['w_probe'])} | {cell(b['w_probe_and_tau'])} |")
        L.append("")
    L.append(f"Run time of the study: {elapsed:.0f} s.")
    (out / "model_levels.md").write_text("\n".join(L) + "\n")
    print(f"wrote {out}/model_levels.md in {elapsed:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

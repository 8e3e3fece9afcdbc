"""Smoke test of scripts/bench_work_precision.py: the --quick run into a
temporary directory produces every output, the ratio tables parse, our
benchmarked runs compute only w_probe (`plate simulate --outputs w_probe`,
like the peers) while the separate `--outputs all` measurement computes
every output over the same integration, and the measured errors of at least
one of our methods fall with the tolerance (so a broken error measure,
reference or runner fails here, not only in the full benchmark), exprk
runs at the von Kármán levels, and a run of one scene (--scenes) keeps the
others of the report it rewrites."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent
SCRIPT = ROOT / "scripts" / "bench_work_precision.py"
SCENES = ("paper", "cfff", "full")


def _cell_number(cell: str) -> float | None:
    m = re.match(r"^(?:[≤≥] )?([0-9.]+(?:e[+-]?\d+)?)", cell.strip())
    return float(m.group(1)) if m else None


def _tables(md: str) -> dict[str, list[list[str]]]:
    """The cost/ratio table of each scene section: rows of cells."""
    out: dict[str, list[list[str]]] = {}
    for sec in re.split(r"^## ", md, flags=re.M)[1:]:
        m = re.match(r"Scene `(\w+)`", sec)
        if not m:
            continue
        rows, inside = [], False
        for line in sec.splitlines():
            if line.startswith("| series |"):
                inside = True
            if inside:
                if not line.startswith("|"):
                    break
                rows.append([c.strip() for c in line.strip().strip("|").split("|")])
        out[m.group(1)] = rows
    return out


def test_quick_benchmark_outputs(plate, tmp_path):
    out = tmp_path / "bench"
    env = dict(**__import__("os").environ, PLATE_BIN=str(plate))
    p = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--out-dir", str(out)], capture_output=True, text=True, timeout=600, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    md_path, js_path = out / "work_precision.md", out / "work_precision.json"
    assert md_path.is_file() and js_path.is_file()
    for s in SCENES:
        png = out / f"work_precision_{s}.png"
        assert png.is_file() and png.stat().st_size > 10_000, png
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = md_path.read_text()
    assert "Machine:" in md and "nproc" in md
    assert "## Targets" in md

    assert "10 output points" not in md and "ratio (10 out)" not in md  # the old workaround is gone
    assert "`--outputs w_probe`" in md

    # the tables: header, separator, "ours, best", "ours, best, --outputs all", one row per series;
    # 1 + 3 x 3 columns (cost, ratio, ratio against our best with every output, per target error)
    tables = _tables(md)
    assert set(tables) == set(SCENES), tables.keys()
    doc = json.loads(js_path.read_text())
    for sc in doc["scenes"]:
        rows = tables[sc["name"]]
        hdr = rows[0]
        assert hdr[0] == "series" and len(hdr) == 10, hdr
        assert [c for c in hdr if c.startswith("cost @")] == ["cost @ 1e-03 (s/s)", "cost @ 1e-06 (s/s)", "cost @ 1e-09 (s/s)"]
        assert [c for c in hdr if c.startswith("ratio (all outputs)")] == [f"ratio (all outputs) @ {t}" for t in ("1e-03", "1e-06", "1e-09")]
        cost_i = [i for i, c in enumerate(hdr) if c.startswith("cost @")]
        ratio_i = [i for i, c in enumerate(hdr) if c.startswith("ratio")]
        body = rows[2:]
        assert body[0][0] == "**ours, best**"
        assert body[1][0] == "**ours, best, --outputs all**"
        labels = [r[0] for r in body]
        for s in sc["series"]:
            assert s["label"] in labels, (s["label"], labels)
        for r in body:
            assert len(r) == len(hdr), r
        # our best method reaches 1e-3 in every quick scene, with w_probe only and with every output:
        # a positive number, ratio 1 against itself
        for row, one in ((body[0], hdr.index("ratio @ 1e-03")), (body[1], hdr.index("ratio (all outputs) @ 1e-03"))):
            assert _cell_number(row[1]) is not None and _cell_number(row[1]) > 0, row
            assert row[one] == "1", row
        # every ratio cell is a number, a bound, '?' or '–'; every cost cell a number, a bound or 'not reached'
        for r in body:
            for i in ratio_i:
                assert r[i] in ("–", "?") or _cell_number(r[i]) is not None, (r, hdr[i], r[i])
            for i in cost_i:
                assert r[i] == "not reached" or _cell_number(r[i]) is not None, (r, hdr[i], r[i])

        # our sweep runs computed and wrote w_probe only; their --outputs all re-runs took the same steps
        n_all = 0
        for s in sc["series"]:
            if s["kind"] != "ours":
                continue
            for r in s["runs"]:
                if not r.get("ok"):
                    continue
                assert r["outputs"] == "w_probe" and r["columns"] == ["t", "w_probe"], (s["key"], r.get("columns"))
                if "cost_all" in r:
                    n_all += 1
                    assert r["nfev_all"] == r["nfev"], (s["key"], r["rtol"], r["nfev"], r["nfev_all"])
        assert n_all >= 3, (sc["name"], n_all)
        # the separate measurement: dop853 rtol 1e-8, every output vs w_probe only, same integration
        ao = sc["all_outputs"]
        assert ao["columns_w_probe"] == ["t", "w_probe"]
        assert {"w_probe", "tau_hub", "J_eff", "energy.kinetic", "q[1]", "qd[1]"} <= set(ao["columns_all"]), ao["columns_all"]
        assert ao["nfev_all"] == ao["nfev_w_probe"] > 0 and ao["steps_all"] == ao["steps_w_probe"] > 0, ao
        assert ao["run_s_all"] > 0 and ao["run_s_w_probe"] > 0
        sec = md.split(f"## Scene `{sc['name']}`", 1)[1].split("\n## ", 1)[0]
        assert "our cost with every output computed: dop853 at rtol 1e-08 takes" in sec and "with `--outputs all`" in sec, sec[:2000]

    # errors fall with the tolerance for at least one of our methods (paper scene)
    paper = next(s for s in doc["scenes"] if s["name"] == "paper")
    assert paper["reference"]["max_abs_w"] > 1e-3  # the initial 0.1 h deflection reached w_probe
    falling = []
    for s in paper["series"]:
        if s["kind"] != "ours":
            continue
        pts = sorted((r["rtol"], r["err"]) for r in s["runs"] if r.get("ok") and r.get("err") is not None)
        if len(pts) >= 2 and pts[0][1] < pts[-1][1] / 10:  # tightest rtol first
            falling.append(s["method"])
    assert falling, "no method of ours got 10x more accurate from the loosest to the tightest tolerance"
    # and the error measure is not trivially zero or NaN for a peer
    cv = next(s for s in paper["series"] if s["key"] == "cvode")
    errs = [r["err"] for r in cv["runs"] if r.get("ok")]
    assert errs and all(e is not None and e > 0 for e in errs), cv["runs"]

    # the tables can be re-derived from the raw runs alone (no new runs), with the same shape
    out2 = tmp_path / "rederived"
    p = subprocess.run([sys.executable, str(SCRIPT), "--from-json", str(js_path), "--out-dir", str(out2)], capture_output=True, text=True, timeout=120, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    md2 = (out2 / "work_precision.md").read_text()
    assert "re-derived" in md2
    t2 = _tables(md2)
    assert {k: [r[0] for r in v] for k, v in t2.items()} == {k: [r[0] for r in v] for k, v in tables.items()}
    assert t2 == tables  # the same numbers: the analysis depends on the recorded runs only
    assert md2.count("our cost with every output computed") == len(SCENES)

    # exprk is a series at the von Kármán levels (cfff: nonlinear, full: full), not at the stiffened paper scene,
    # and its error falls with the tolerance at the level full (at least its two loosest points: the quick scene
    # budget, a wall-time limit, may skip the tightest on a loaded machine)
    by_name = {sc["name"]: sc for sc in doc["scenes"]}
    assert "ours:exprk" not in {s["key"] for s in by_name["paper"]["series"]}
    for name in ("cfff", "full"):
        assert "ours:exprk" in {s["key"] for s in by_name[name]["series"]}, name
    ex = next(s for s in by_name["full"]["series"] if s["key"] == "ours:exprk")
    pts = sorted((r["rtol"], r["err"]) for r in ex["runs"] if r.get("ok"))
    assert len(pts) >= 2 and pts[0][1] < pts[-1][1], pts

    # one scene again into the same directory: the others are kept as they were, with their own run's header
    p = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--scenes", "full", "--out-dir", str(out)], capture_output=True, text=True, timeout=600, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    doc3 = json.loads(js_path.read_text())
    assert [sc["name"] for sc in doc3["scenes"]] == list(SCENES)
    for old, new in zip(doc["scenes"], doc3["scenes"]):
        if old["name"] == "full":
            assert new["header_run"] != old["header_run"]  # rerun
        else:
            strip = lambda r: {k: v for k, v in r.items() if k != "analysis"}
            assert strip(new) == strip(old), old["name"]
    md3 = md_path.read_text()
    assert "kept from the earlier report" in md3
    t3 = _tables(md3)
    assert set(t3) == set(SCENES) and t3["paper"] == tables["paper"] and t3["cfff"] == tables["cfff"]
    for name in ("paper", "cfff"):
        sec = md3.split(f"## Scene `{name}`", 1)[1].split("\n## ", 1)[0]
        assert "Run: " in sec, name  # the header of the run that made the kept scene

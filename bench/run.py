"""Run every cdray benchmark: `python bench/run.py --quick` (a few minutes) or `--full` (the
published numbers). Each benchmark writes JSON + PNG + Markdown into bench/results/; this script
adds results/summary[_quick].md with the issue-10 targets and how long each part took.

It runs each benchmark in its own process with the interpreter given by --python (default: this
one), the dev module (cpp/python, built by tools/dev_build.sh) on PYTHONPATH unless cdray is
installed. The peers (scikit-image, embreex, open3d) are optional: missing ones are skipped and
named in the results. Set up the benchmark environment with `bash bench/setup_venv.sh`.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = Path(os.environ.get("CDRAY_BENCH_RESULTS") or HERE / "results")  # CI writes elsewhere
SCRIPTS = ["paper_phantoms.py", "error_vs_time.py", "scaling.py", "frame_vs_mesh.py", "large_volume.py", "stability.py"]
# The parts that run with --test-python: large_volume's add-on half needs bpy and the readers,
# stability.py the test suite's generators (mpmath, hypothesis): tools/test.sh's venv has both.
TEST_PYTHON_SCRIPTS = ("large_volume.py", "stability.py")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--quick", action="store_true")
    g.add_argument("--full", action="store_true")
    ap.add_argument("--python", default=sys.executable, help="interpreter for the benchmarks")
    ap.add_argument(
        "--test-python",
        default=None,
        help="interpreter for large_volume.py and stability.py (bpy, the readers and the test extra: "
        "build/venv-cp311, made by tools/test.sh); default: --python",
    )
    ap.add_argument("--only", nargs="*", choices=SCRIPTS, help="run only these")
    ap.add_argument("--readme", action="store_true", help="only print the README block from the results")
    args = ap.parse_args(argv)
    if args.readme:
        print(readme_block(args.quick))
        return 0
    # The parts run with bench/ as their working directory: interpreters named relative to the
    # caller's (os.path.abspath keeps a venv's symlink, which resolving would leave).
    for opt in ("python", "test_python"):
        path = getattr(args, opt)
        if path is None:
            continue
        found = path if os.sep in path else shutil.which(path)  # a bare name: from PATH
        if not found or not os.access(found, os.X_OK):
            ap.error(f"--{opt.replace('_', '-')} {path}: no such interpreter")
        setattr(args, opt, os.path.abspath(found))
    flag = "--quick" if args.quick else "--full"
    env = dict(os.environ)
    # The dev module (tools/dev_build.sh puts _core*.so into cpp/python/cdray) when there is one,
    # else the cdray installed for --python (as in tools/test.sh's venvs).
    if list((ROOT / "cpp" / "python" / "cdray").glob("_core*.so")):
        env["PYTHONPATH"] = os.pathsep.join(
            [str(ROOT / "cpp" / "python")] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
        )
    for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(v, "1")
    times = {}
    failed = []
    for s in args.only or SCRIPTS:
        t0 = time.perf_counter()
        print(f"[bench] {s} {flag}", flush=True)
        py = args.test_python if args.test_python and s in TEST_PYTHON_SCRIPTS else args.python
        r = subprocess.run([py, str(HERE / s), flag], cwd=HERE, env=env)
        times[s] = time.perf_counter() - t0
        print(f"[bench] {s}: {times[s]:.0f} s, exit {r.returncode}", flush=True)
        if r.returncode != 0:
            failed.append(s)
    summary(args.quick, times, failed)
    return 1 if failed else 0


def _load(name):
    p = RESULTS / f"{name}.json"
    return json.loads(p.read_text()) if p.exists() else None


STALE = "results from before issue 10's targets: re-run {}"


def paper_rows(s: dict) -> list[str]:
    """Issue 10's targets 1 and 2 from paper_phantoms' summary."""
    t1, t2 = s["target1"], s.get("target2")
    if t2 is None:
        return [f"| 1-2. fvt vs numba, cd vs fvt | {STALE.format('paper_phantoms.py')} | - |"]
    L = []
    name1 = "| 1. fvt at least as fast as the numba Amanatides-Woo walk (N=1, no clip) "
    if t1["pass"] is None:
        L.append(f"{name1}| skipped: {t1['skipped']} | - |")
    else:
        L.append(
            f"{name1}| aw {t1['aw_ms']:.1f} ms, fvt {t1['fvt_ms']:.1f} ms: x{t1['fvt_vs_aw']:.2f}; "
            f"{t1['mismatches']} first-voxel mismatches | {'PASS' if t1['pass'] else 'FAIL'} |"
        )
    co = t2["crossover"]
    crossover = f"SVR {co['svr']:.3f} (N={co['N']})" if co else "none"
    clip = "" if t2["cd_speedup_N1_clip"] is None else f" (clipped x{t2['cd_speedup_N1_clip']:.2f})"
    L.append(
        f"| 2. cd >= 5x fvt at N=1 (no clip); faster up to N>=8 | x{t2['cd_speedup_N1']:.2f} at N=1{clip}; faster "
        f"up to N={t2['faster_up_to_N']}; crossover {crossover} | {'PASS' if t2['pass'] else 'FAIL'} |"
    )
    return L


def scaling_rows(sc: dict) -> list[str]:
    """Issue 10's targets 4 and 6 from scaling's results."""
    t = sc.get("target4")
    if t is None:
        return [f"| 4, 6. prepare vs scipy, scene memory | {STALE.format('scaling.py')} | - |"]
    sp = "; ".join(
        f"{n}^3 C x{v['scene_C']:.2f}, F x{v['scene_F']:.2f}, distance x{v['distance']:.2f}"
        for n, v in t["speedup"].items()
    )
    mem = all(v["pass"] for v in t["memory"].values())
    note = f" ({t['note']})" if "note" in t else ""
    return [
        "| 4. prepare >= 5x scipy cdt at 256^3, 512^3 (C and F order, 1 thread); chessboard_distance >= 3x "
        f"| {sp} | {'PASS' if t['pass'] else 'FAIL'}{note} |",
        "| 6. a uint8 scene is 1 byte per (padded) sample; preparation peak beyond it < 1 B/voxel "
        f"| {'ok' if mem else 'over'} at "
        + ", ".join(f"{n}^3" for n in t["memory"])
        + f" | {'PASS' if mem else 'FAIL'} |",
    ]


def summary(quick: bool, times: dict, failed: list) -> None:
    sfx = "_quick" if quick else ""
    pp = _load("paper_phantoms" + sfx)
    ev = _load("error_vs_time" + sfx)
    sc = _load("scaling" + sfx)
    fm = _load("frame_vs_mesh" + sfx)
    lv = _load("large_volume" + sfx)
    st = _load("stability" + sfx)
    # run times from the results themselves (a part may have been re-run alone with --only)
    loaded = (
        ("paper_phantoms", pp),
        ("error_vs_time", ev),
        ("scaling", sc),
        ("frame_vs_mesh", fm),
        ("large_volume", lv),
        ("stability", st),
    )
    parts = {n: d["seconds"] for n, d in loaded if d}
    L = [
        f"# cdray benchmarks: summary{' [quick]' if quick else ''}",
        "",
        f"`python bench/run.py {'--quick' if quick else '--full'}`; run time per part: "
        + ", ".join(f"{k} {v:.0f} s" for k, v in parts.items())
        + f"; total {sum(parts.values()):.0f} s."
        + (f" FAILED: {failed}." if failed else ""),
        "",
    ]
    L += ["| target (issue 10) | measured | result |", "|---|---|---|"]
    if pp:
        L += paper_rows(pp["summary"])
    if sc:
        L += scaling_rows(sc)
    if ev:
        t = ev["target3"]
        if t.get("pass") is None:
            L.append(f"| (issue 5) vs marching cubes + Embree, sphere | skipped: {t.get('skipped')} | - |")
        else:
            c = t["checks"]
            L.append(
                "| (issue 5) 3a. trilinear_vertex frame faster than Embree, sphere (1 thread) | cdray "
                f"{1e3 * c['frame_faster_than_embree_1t']['cdray_s']:.1f} ms vs "
                f"Embree {1e3 * c['frame_faster_than_embree_1t']['embree_s']:.1f} ms | "
                f"{'PASS' if c['frame_faster_than_embree_1t']['pass'] else 'FAIL'} |"
            )
            L.append(
                "| (issue 5) 3b. prepare + frame >= 3x MC + BVH + frame, sphere | "
                f"{1e3 * c['pipeline_3x']['cdray_s']:.1f} ms vs "
                f"{1e3 * c['pipeline_3x']['mc_bvh_frame_s']:.1f} ms (x{c['pipeline_3x']['ratio']:.2f}) | "
                f"{'PASS' if c['pipeline_3x']['pass'] else 'FAIL'} |"
            )
            e = c["error_no_worse"]
            L.append(
                "| (issue 5) 3c. hit error no worse than MC + Embree, sphere | "
                f"mean {e['cdray_mean']:.4f} vs {e['mc_mean']:.4f} voxel, max "
                f"{e['cdray_max']:.3f} vs {e['mc_max']:.3f} | {'PASS' if e['pass'] else 'FAIL'} |"
            )
    if fm:
        L += frame_vs_mesh_rows(fm)
    if lv:
        L.append(large_volume_row(lv, quick))
    if st:
        L.append(stability_row(st))
    L.append("")
    for name in ("paper_phantoms", "error_vs_time", "scaling", "frame_vs_mesh", "large_volume", "stability"):
        if (RESULTS / f"{name}{sfx}.md").exists():
            files = [f"{name}{sfx}.{x}" for x in ("md", "png", "json") if (RESULTS / f"{name}{sfx}.{x}").exists()]
            L.append("- " + ", ".join(f"[{f}]({f})" for f in files))
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"summary{sfx}.md").write_text("\n".join(L) + "\n")
    print("\n".join(L))


def frame_vs_mesh_rows(fm: dict) -> list[str]:
    """Issue 10's targets 3 and 5: one row per judged mode x path (frames) and per judged mode
    (prepare + first frame), each listing the ratio of every volume."""
    skipped = [f"{r['name']} ({r['skipped']})" for r in fm["rows"] if "skipped" in r]
    note = f"; skipped: {', '.join(skipped)}" if skipped else ""
    L = []
    t3, t5 = fm["target3"], fm["target5"]
    if not t3["checks"]:
        return [f"| 3, 5. frames and prepare vs marching cubes + Embree | nothing measured{note} | - |"]
    judged = dict.fromkeys((c["mode"], c["path"]) for c in t3["checks"] if c["judged"])
    for mode, path in judged:
        cs = [c for c in t3["checks"] if (c["mode"], c["path"]) == (mode, path)]
        L.append(
            f"| 3. {mode} frame, Scene.{path}, >= Embree on the MC mesh (1 thread; Embree/cdray) | "
            + ", ".join(f"{c['volume']} x{c['ratio']:.2f}" for c in cs)
            + f"{note} | {'PASS' if all(c['pass'] for c in cs) else 'FAIL'} |"
        )
    for mode in dict.fromkeys(c["mode"] for c in t5["checks"] if c["judged"]):
        cs = [c for c in t5["checks"] if c["mode"] == mode]
        L.append(
            f"| 5. {mode}: prepare + first frame >= 3x MC + BVH build + first frame (CPU) | "
            + ", ".join(f"{c['volume']} x{c['ratio']:.2f}" for c in cs)
            + f"{note} | {'PASS' if all(c['pass'] for c in cs) else 'FAIL'} |"
        )
    return L


def large_volume_row(lv: dict, quick: bool) -> str:
    """The summary's row for issue 12's target: the add-on's peak memory (import + cast) per format."""
    target = "| (issue 12) add-on import + cast of 2048 x 1216 x 409 uint8 peaks <= source + 1.2 B/voxel "
    errors = [n for part in ("core", "addon") for n, c in lv[part].items() if "error" in c]
    cases = {n: c for n, c in lv["addon"].items() if "error" not in c}
    if not cases:
        return target + f"| no add-on case ran (bpy {lv.get('bpy')}; errors: {errors}) | FAIL |"
    peak = {n: max(v["peak"] for v in c["steps"].values()) for n, c in cases.items()}
    ok = all(peak[n] <= c["source_bytes"] + 1.2 * c["voxels"] for n, c in cases.items())
    worst = max(peak[n] / c["voxels"] for n, c in cases.items())
    measured = f"worst {worst:.2f} B/voxel over {len(cases)} formats at {' x '.join(map(str, lv['shape']))}"
    if errors:
        measured += f"; errors: {errors}"
    if quick:  # at 1.6e7 voxels the 1920 x 1080 frame's buffers outweigh the volume
        return target + f"| {measured} | - (the target is for --full) |"
    return target + f"| {measured} | {'PASS' if ok and not errors else 'FAIL'} |"


def stability_row(st: dict) -> str:
    """Target 6's numerical part: every algorithm x mode against the references, no disagreement."""
    rows = st["table"]
    worst = {}
    for r in rows:
        if r["worst_t_error_voxels"] is not None:
            worst[r["mode"]] = max(worst.get(r["mode"], 0.0), r["worst_t_error_voxels"])
    bad = sum(r["disagreements"] for r in rows) + sum(r["step_bound_violations"] for r in rows)
    measured = (
        f"{min(r['rays'] for r in rows)}-{max(r['rays'] for r in rows)} rays per algorithm x mode "
        f"({st['meta']['mode']} mode), {sum(r['disagreements'] for r in rows)} disagreements, "
        f"{len(st['failures'])} failing cases; worst t error "
        + ", ".join(f"{m} {e:.2g}" for m, e in worst.items())
        + " voxel"
    )
    ok = bad == 0 and not st["failures"]
    return f"| 6. numerics: bench/stability.py, every algorithm x mode vs the references | {measured} | {_pf(ok)} |"


def _pf(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def _f(x, nd=3):
    if x is None or x != x:
        return "-"
    a = abs(x)
    return f"{x:.0f}" if a >= 1000 else f"{x:.1f}" if a >= 100 else f"{x:.2f}" if a >= 10 else f"{x:.{nd}g}"


def readme_block(quick: bool = False) -> str:
    """The tables README.md shows (from the results of the last run)."""
    sfx = "_quick" if quick else ""
    pp, ev, sc = (_load(n + sfx) for n in ("paper_phantoms", "error_vs_time", "scaling"))
    L = []
    summ = (RESULTS / f"summary{sfx}.md").read_text().split("\n")
    L += [line for line in summ if line.startswith("|")] + [""]
    if pp:
        L += [
            "Paper phantom study (section 5.1; 128^3, 5 views x 512^2 parallel rays, zero_order, no clip as in the "
            "paper, 1 thread, pure traversal CPU time of all 5 views, median of 7 interleaved repeats):",
            "",
            "| N | SVR | numba AW ms | fvt ms | cd ms | cd x | cd_tabulated x | cd_scaled x | octree x | d0 fvt "
            "| d0 cd | c cd | c octree | cd x, clipped |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in pp["rows"]:
            if r["N"] not in (1, 2, 3, 4, 6, 8, 10, 12):
                continue
            P = r["per"]
            g = lambda a, f, c="noclip", P=P: P[f"{a}|{c}"][f]  # noqa: E731 (a table-cell shorthand)
            aw = _f(1e3 * g("aw_numba", "T_cpu_s")) if "aw_numba|noclip" in P else "-"
            L.append(
                f"| {r['N']} | {_f(r['svr'])} | {aw} | {_f(1e3 * g('fvt', 'T_cpu_s'))} | "
                f"{_f(1e3 * g('cd', 'T_cpu_s'))} | "
                f"{_f(g('cd', 'speedup_cpu'))} | {_f(g('cd_tabulated', 'speedup_cpu'))} | "
                f"{_f(g('cd_scaled', 'speedup_cpu'))} | "
                f"{_f(g('octree', 'speedup_cpu'))} | {_f(g('fvt', 'd0'))} | {_f(g('cd', 'd0'))} | "
                f"{_f(g('cd', 'c_cpu'))} | "
                f"{_f(g('octree', 'c_cpu'))} | {_f(g('cd', 'speedup_cpu', 'clip'))} |"
            )
        cd = pp["summary"]["cd|noclip"]
        co = cd["crossover"]
        L += [
            "",
            "Paper: up to 6x, steps up to 15x longer, c = 3.8 / 4.2 / 5.2 (CD1-3), 6.9-7.9 (SMART), FVT ahead for the "
            f"most complex scenes. Here CD's step costs c = {_f(cd['c_min'])}-{_f(cd['c_max'])} FVT steps and its "
            f"steps are up to x{_f(cd['d0_ratio_max'])} longer; cd is faster than fvt up to N = {cd['faster_up_to_N']}"
            + ("" if co is None else f" (crossover at SVR {co['svr']:.3f})")
            + "; see `bench/results/paper_phantoms.md` for why each figure differs.",
            "",
        ]
    if ev and ev.get("records"):
        recs = [r for r in ev["records"] if r["kind"] == "labels" and r["algorithm"] in ("cd", "embree")]
        cols = [
            m
            for m in ("zero_order", "trilinear_center", "trilinear_vertex", "smooth", "marching_cubes")
            if any(r["mode"] == m for r in recs)
        ]
        by = {(r["phantom"], r["size"], r["mode"]): r for r in recs}
        keys = list(dict.fromkeys((r["phantom"], r["size"]) for r in recs))
        L += [
            "Mean hit error (voxels) / mean normal error (degrees) against the analytic surfaces, label volumes "
            "(bench/error_vs_time.py; marching_cubes = marching cubes + Embree on the same rays):",
            "",
            "| phantom | " + " | ".join(cols) + " |",
            "|---" * (1 + len(cols)) + "|",
        ]
        for ph, n in keys:
            cells = [
                f"{_f(by[(ph, n, m)]['mean'])} / {_f(by[(ph, n, m)]['normal_mean_deg'])}" if (ph, n, m) in by else "-"
                for m in cols
            ]
            L.append(f"| {ph} {n}^3 | " + " | ".join(cells) + " |")
        L.append("")
    fm = _load("frame_vs_mesh" + sfx)
    if fm and fm.get("target3", {}).get("checks"):
        t3 = {(c["volume"], c["mode"], c["path"]): c for c in fm["target3"]["checks"]}
        t5 = {(c["volume"], c["mode"]): c for c in fm["target5"]["checks"]}
        vols = list(dict.fromkeys(c["volume"] for c in fm["target3"]["checks"]))
        modes = ("zero_order", "trilinear_vertex", "trilinear_center")
        L += [
            f"A frame against marching cubes + Embree 4 on the same {fm['size']}^2 float32 pixel rays (5 views; "
            "Embree time / cdray time, 1 thread CPU; >= 1 is target 3), and prepare + first frame against marching "
            "cubes + BVH build + first frame (target 5, >= 3; trilinear_center reported, not judged):",
            "",
            "| volume | "
            + " | ".join(f"{m} cast | {m} render" for m in modes)
            + " | "
            + " | ".join(f"{m} first frame" for m in modes)
            + " |",
            "|---" * (1 + 3 * len(modes)) + "|",
        ]
        for v in vols:
            cells = [_f(t3[(v, m, p)]["ratio"]) if (v, m, p) in t3 else "-" for m in modes for p in ("cast", "render")]
            cells += [_f(t5[(v, m)]["ratio"]) if (v, m) in t5 else "-" for m in modes]
            L.append(f"| {v} | " + " | ".join(cells) + " |")
        L.append("")
    if ev and ev["target3"].get("pass") is not None:
        t = ev["target3"]
        e = t["errors"]
        L += [
            "Target 3 (128^3 sphere labels, 512^2 orthographic, 5 views; ms; errors in voxels vs the analytic sphere):",
            "",
            "| pipeline | prepare | mesh | BVH | frame 1 thread | frame 2 threads | mean error | max error | normal "
            "error deg |",
            "|---|---|---|---|---|---|---|---|---|",
            f"| cdray trilinear_vertex, cd | {_f(1e3 * t['cdray_prepare_s'])} | - | - | "
            f"{_f(1e3 * t['frame_cdray_cd_1t_s'])} | "
            f"{_f(1e3 * t['frame_cdray_cd_2t_s'])} | {_f(e['cdray']['mean'])} | {_f(e['cdray']['max'])} | "
            f"{_f(e['cdray']['normal_mean_deg'])} |",
            f"| marching cubes + Embree | - | {_f(1e3 * t['mc_s'])} | {_f(1e3 * t['embree_build_s'])} | "
            f"{_f(1e3 * t['frame_embree_1t_s'])} | - | "
            f"{_f(e['embree']['mean'])} | {_f(e['embree']['max'])} | {_f(e['embree']['normal_mean_deg'])} |",
        ]
        if "open3d_build_s" in t:
            L.append(
                f"| marching cubes + Open3D | - | {_f(1e3 * t['mc_s'])} | {_f(1e3 * t['open3d_build_s'])} | "
                f"{_f(1e3 * t['frame_open3d_1t_s'])} | {_f(1e3 * t['frame_open3d_2t_s'])} | {_f(e['open3d']['mean'])} "
                "| "
                f"{_f(e['open3d']['max'])} | {_f(e['open3d']['normal_mean_deg'])} |"
            )
        L.append(
            f"| cdray zero_order (voxel faces) | | | | | | {_f(e['cdray_zero_order']['mean'])} | "
            f"{_f(e['cdray_zero_order']['max'])} | "
            f"{_f(e['cdray_zero_order']['normal_mean_deg'])} |"
        )
        L.append("")
    if sc:
        L += [
            'Prepare (one thread, CPU ms) against `scipy.ndimage.distance_transform_cdt(metric="chessboard")`, and '
            "peak RSS:",
            "",
            "| volume | Scene() | Scene() of an x-fastest copy | scipy cdt | speedup | speedup, x-fastest | peak "
            "extra, B/voxel | scipy peak, B/voxel |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in sc["synthetic"] + [x for x in sc["real"] if "prepare" in x]:
            c = r["prepare"]["cpu"]
            nm = f"{r['n']}^3 phantom" if "n" in r else r["name"]
            m = r["memory"]
            L.append(
                f"| {nm} | {_f(1e3 * c['cdray_scene'])} | {_f(1e3 * c['cdray_scene_fortran_order'])} | "
                f"{_f(1e3 * c['scipy_cdt_from_labels'])} | {_f(r['prepare']['speedup_scene_vs_scipy'])} | "
                f"{_f(r['prepare']['speedup_scene_fortran_vs_scipy'])} | "
                f"{_f(m['cdray_scene'].get('peak_extra', float('nan')) / r['voxels'])} | "
                f"{_f(m['scipy_cdt'].get('peak_extra', float('nan')) / r['voxels'])} |"
            )
        L += [
            "",
            "Render, 512^2 orthographic, default skips and outputs (1-thread CPU time; 2-thread wall time, which on "
            "this shared machine mostly measures its load):",
            "",
            "| volume | fvt ms | cd ms | fvt Mrays/s/thread | cd Mrays/s/thread | cd, 2 threads ms |",
            "|---|---|---|---|---|---|",
        ]
        for r in sc["synthetic"] + [x for x in sc["real"] if "render" in x]:
            nm = f"{r['n']}^3 phantom" if "n" in r else r["name"]
            R = r["render"]
            L.append(
                f"| {nm} | {_f(1e3 * R['fvt|1']['seconds'])} | {_f(1e3 * R['cd|1']['seconds'])} | "
                f"{_f(R['fvt|1']['pixel_rays_per_s_per_thread'] / 1e6)} | "
                f"{_f(R['cd|1']['pixel_rays_per_s_per_thread'] / 1e6)} | "
                f"{_f(1e3 * R['cd|2']['seconds'])} |"
            )
        L += [
            "",
            "Skip features (128^3, 512^2 orthographic, 1 thread; identical depth buffers on and off):",
            "",
            "| phantom | algo | all on ms | no coherence | no clip | both off | rays culled by the box (coherence off) "
            "| rays skipped by coherence |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for s in sc["skips"]:
            for a in ("fvt", "cd"):
                g = lambda k, s=s, a=a: s[f"{a}|{k}"]  # noqa: E731 (a table-cell shorthand)
                L.append(
                    f"| {s['phantom']} | {a} | {_f(1e3 * g('all on')['seconds'])} | "
                    f"{_f(1e3 * g('no coherence')['seconds'])} | "
                    f"{_f(1e3 * g('no clip')['seconds'])} | {_f(1e3 * g('both off')['seconds'])} | "
                    f"{_f(100 * g('no coherence')['rays_culled'] / g('no coherence')['pixels'])} % | "
                    f"{_f(100 * g('all on')['rays_skipped'] / g('all on')['pixels'])} % |"
                )
    return "\n".join(L)


if __name__ == "__main__":
    sys.exit(main())

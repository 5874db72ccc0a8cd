"""Numerical stability table: the stress suite's generators, every algorithm x mode vs the references.

    build/venv-cp311/bin/python bench/stability.py          # fast (--quick, ~1-2 min)
    build/venv-cp311/bin/python bench/stability.py --long   # long (--full, ~4-5 min)

(``build/venv-cp311`` is the venv ``tools/test.sh`` makes, with cdray and the test extra installed.)

Runs the generators of ``tests/stress`` (``stress_lib``): random scenes (shapes 1..64 per axis,
slabs, lines, label and gray contents, random affines) with the reference mix plus special rays,
the degenerate-ray scenes, cameras 1e6 voxels away, long adversarial paths with 1-voxels placed on
the exact ray path, and the cubic's exact-rational reference. Prints and saves
``bench/results/stability.{json,md}`` (long mode; the fast mode's ``stability_quick``, both under
``$CDRAY_BENCH_RESULTS`` when set, as the other benchmarks): for each algorithm x mode the
rays tried, hits, disagreements with the reference (must be 0: every nonzero count is a defect,
its rule and a reproducer are listed under "failures"), the worst t error and hit-point distance
(index-space voxels, against an extended-precision reconstruction of the exact answer), the worst
normal angle, the largest step count, and violations of the proven step bound. ``--long`` equals
``CDRAY_STRESS=long`` (more seeds, rays, longer paths). Exits 1 when any case disagrees, so that
``bench/run.py`` (which runs it as one of its parts, ``--quick`` in CI) fails on a defect.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = Path(os.environ.get("CDRAY_BENCH_RESULTS") or HERE / "results")  # CI writes elsewhere


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--long", "--full", dest="long", action="store_true", help="the long mode (CDRAY_STRESS=long)")
    g.add_argument("--quick", action="store_true", help="the fast mode (the default; bench/run.py passes it)")
    ap.add_argument("--seeds", type=int, default=None, help="random scenes per mode (default 100, long 1000)")
    ap.add_argument("--out", default=None, help="output path without extension (default: results/stability[_quick])")
    args = ap.parse_args(argv)
    if args.out is None:
        args.out = str(RESULTS / ("stability" if args.long else "stability_quick"))
    if args.long:
        os.environ["CDRAY_STRESS"] = "long"
    for p in (ROOT / "cpp" / "python", ROOT / "tests", ROOT / "tests" / "stress"):
        if str(p) not in sys.path:
            sys.path.insert(0 if p.name != "python" else len(sys.path), str(p))
    import numpy as np
    import stress_lib as S

    import cdray

    tally = S.Tally()
    failures: list[dict] = []
    sections: dict[str, dict] = {}
    start = time.perf_counter()

    def record(section, name, F):
        if F:
            failures.append({"section": section, "case": name, "rules": F.counts(), "report": F.report()[:4000]})

    def timed(section, fn):
        t0 = time.perf_counter()

        def rays():  # distinct rays (every algorithm casts each one)
            return sum(r.rays for (alg, _), r in tally.rows.items() if alg == "fvt")

        n0 = rays()
        fn()
        sections[section] = {"seconds": round(time.perf_counter() - t0, 1), "rays": rays() - n0}
        print(
            f"[stability] {section}: {sections[section]['rays']} rays in {sections[section]['seconds']} s", flush=True
        )

    # 1. property search: random scenes x modes
    seeds = args.seeds or S.pick(100, 1000)

    def random_scenes():
        for seed in range(seeds):
            for mode in S.MODES:
                case = S.random_case(10_000 + seed, mode, n_rays=S.pick(64, 128))
                F, _ = S.run_case(case, tally)
                record("random scenes", case.name, F)

    timed("random scenes", random_scenes)

    # 2. degenerate rays on the scenes of test_stress_degenerate
    import test_stress_degenerate as TD

    def degenerate():
        for scene_name in TD.SCENES:
            for mode in S.MODES:
                F, _ = TD.special_rays_case(scene_name, mode, tally)
                record("degenerate rays", f"{scene_name} {mode}", F)

    timed("degenerate rays", degenerate)

    # 3. far cameras
    import test_stress_far_large as TF

    def far():
        for vol_name, aff in TF.FAR_CASES:
            for mode in S.MODES:
                F, _, _ = TF.far_camera_case(vol_name, aff, mode, tally)
                record("far cameras", f"{vol_name} {aff} {mode}", F)

    timed("far cameras (1e6 voxels)", far)

    # 4. long adversarial paths (zero_order, exact rational t)
    import test_stress_precision as TP

    def long_paths():
        for name in TP.DIRECTIONS:
            for decoys in (True, False):
                fails, info = TP.run_long_path(name, decoys, tally)
                if fails:
                    failures.append(
                        {
                            "section": "long paths",
                            "case": f"{name} decoys={decoys}",
                            "rules": {},
                            "report": "\n".join(fails[:6]),
                        }
                    )

    timed("long paths", long_paths)

    # 5. the cubic against exact rationals + mpmath
    import cubic_ref as C
    import test_stress_cubic as TC

    def cubic():
        rng_n = S.pick(400, 4000)
        for kind, seed in (("random", 101), ("binary", 102)):
            for i, prob in enumerate(TC._problems(kind, rng_n, seed)):
                err = TC.judge(*prob, f"{kind} #{i}", algorithm=S.ALGORITHMS[i % len(S.ALGORITHMS)])
                if err:
                    failures.append({"section": "cubic", "case": f"{kind} #{i}", "rules": {}, "report": err})
        for delta in TC.DELTAS:
            for i, (v, u0, d, base, S_end) in enumerate(TC._tangent_problems(S.pick(30, 300), 103)):
                thr = base - delta * float(np.max(np.abs(v)) + abs(base))
                err = TC.judge(v, u0, d, thr, S_end, f"tangent #{i} delta={delta:g}")
                if err:
                    failures.append(
                        {"section": "cubic", "case": f"tangent #{i} delta={delta:g}", "rules": {}, "report": err}
                    )
        rng = np.random.default_rng(104)
        for i in range(S.pick(40, 400)):
            err = TC.judge(*C.three_root_problem(rng), f"three roots #{i}")
            if err:
                failures.append({"section": "cubic", "case": f"three roots #{i}", "rules": {}, "report": err})
        sections["cubic"] = dict(TC.STATS)

    t0 = time.perf_counter()
    cubic()
    sections["cubic"]["seconds"] = round(time.perf_counter() - t0, 1)
    print(f"[stability] cubic: {sections['cubic'].get('cases', 0)} cells in {sections['cubic']['seconds']} s")

    total = time.perf_counter() - start
    meta = {
        "mode": "long" if S.LONG else "fast",
        "seconds": round(total, 1),
        "commit": _git("rev-parse", "--short", "HEAD"),
        # what the table depends on: the core, the tests' generators and references, this script
        # (not the results that the other parts of a bench/run.py run have rewritten by now)
        "dirty": bool(
            _git("status", "--porcelain", "--untracked-files=no", "--", "cpp", "tests", "bench/stability.py")
        ),
        "cdray": getattr(cdray, "__version__", "?"),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
    }
    extras = {k: v for k, v in S.TALLY_EXTRA.items()}
    out = {
        "meta": meta,
        "seconds": meta["seconds"],
        "table": tally.as_json(),
        "sections": sections,
        "extras": extras,
        "failures": failures,
    }
    md = _markdown(tally, meta, sections, extras, failures)
    print(md)
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.with_suffix(".json").write_text(json.dumps(out, indent=1, default=float))
    path.with_suffix(".md").write_text(md + "\n")
    print(f"[stability] wrote {path.with_suffix('.json')} and {path.with_suffix('.md')}")
    if failures:
        print(f"[stability] {len(failures)} failing case(s): see {path.with_suffix('.md')}", file=sys.stderr)
        return 1
    return 0


def _markdown(tally, meta, sections, extras, failures):
    lines = [
        f"# cdray numerical stability ({meta['mode']} mode)",
        "",
        f"commit {meta['commit']}{' (cpp/, tests/ or this script modified)' if meta['dirty'] else ''}, "
        f"Python {meta['python']}, "
        f"{meta['cpus']} CPUs, {meta['seconds']} s. Generated by `bench/stability.py"
        f"{' --long' if meta['mode'] == 'long' else ''}` (the generators of `tests/stress`).",
        "",
        "Errors are index-space voxels against an extended-precision reconstruction of the exact answer "
        "(t error: along the ray; zero_order: distance from the reported voxel's exact entry interval; "
        "trilinear: from the root of the reported cell's polynomial, transversal crossings only). "
        "Disagreements must be 0; each nonzero count is a defect listed below.",
        "",
        tally.markdown(),
        "",
        "| section | rays / cells | seconds |",
        "|---|---:|---:|",
    ]
    for name, s in sections.items():
        lines.append(f"| {name} | {s.get('rays', s.get('cases', ''))} | {s.get('seconds', '')} |")
    lines.append("")
    c = sections.get("cubic", {})
    if c:
        lines.append(
            f"Cubic (exact rationals + mpmath, {c.get('cases', 0)} cells, {c.get('hits', 0)} hits): worst t "
            f"error {c.get('t_err_transversal', 0):.3g} for transversal roots, "
            f"{c.get('t_err_near_tangent', 0):.3g} near tangency (sqrt-conditioned)."
        )
    for name, e in extras.items():
        if name == "cubic":
            continue
        lines.append(
            f"{name}: " + ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in e.items())
        )
    lines.append("")
    if failures:
        lines.append(f"## Failures ({len(failures)} cases)")
        by_rule: dict[str, int] = {}
        for f in failures:
            for rule, n in f["rules"].items():
                by_rule[rule] = by_rule.get(rule, 0) + n
            if not f["rules"]:
                by_rule[f"{f['section']}: " + f["report"].split(":")[0]] = (
                    by_rule.get(f"{f['section']}: " + f["report"].split(":")[0], 0) + 1
                )
        for rule, n in sorted(by_rule.items(), key=lambda kv: -kv[1]):
            lines.append(f"- {n} x {rule}")
        lines.append("")
        lines.append("First failure of each section:")
        seen = set()
        for f in failures:
            if f["section"] in seen:
                continue
            seen.add(f["section"])
            lines += ["", f"### {f['section']}: {f['case']}", "", "```", f["report"][:2500], "```"]
    else:
        lines.append("No failures.")
    return "\n".join(lines)


def _git(*args):
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10).stdout.strip()
    except Exception:  # noqa: BLE001
        return ""


if __name__ == "__main__":
    sys.exit(main())

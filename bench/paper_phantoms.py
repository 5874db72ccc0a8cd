"""The paper's phantom study (Sramek, section 5.1, Fig. 6), side by side in one run.

128^3 voxels split into N x N x N subregions (N = 1..12); one voxelized sphere of radius
r_N = 0.4 * 128 / N per subregion at a random position inside it (fixed seed), so the object
volume is about the same for every N; SVR = 3 / r_N. Five fixed non-axis-aligned view directions,
512 x 512 parallel rays each covering the volume, zero_order, first 1-voxel only.

Pure traversal time = time(cast) - time(cast traverse=False), each the median over interleaved
repeats of the five views, one thread, the calling thread's CPU time (the paper used user time;
wall time is recorded too). The timed casts ask for the outputs the numba walk below produces
(hit, t, voxel, steps): the paper's traversal finds the first 1-voxel, nothing more. Run with
clip_to_objects=False (rays start at the array's boundary,
as in the paper) and with clipping on (cdray's default).

Beside cdray's algorithms, the same rays walk bench/baselines/aw_numba.py, the textbook
incremental Amanatides-Woo FVT JIT-compiled with numba (no clipping, the same set-up-only run
subtracted), on the same interleaved schedule: issue 10's target 1 is cdray's fvt at least as fast
as it at N = 1, target 2 cd >= 5x that fvt at N = 1 and faster up to N = 8.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import (
    VIEWS,
    camera_rays,
    cdray,
    env_md,
    environment,
    fmt,
    interleaved,
    md_table,
    med,
    ortho_camera,
    plt,
    spread,
    write_json,
    write_md,
)
from same_hits import check_same_hits

try:  # the reference FVT of issue 10's target 1 (bench/baselines/aw_numba.py) needs numba
    from baselines import aw_numba
except ImportError as e:  # reported in the results, never silently
    aw_numba = None
    AW_MISSING = f"numba not importable ({e})"

ALGOS = list(cdray.ALGORITHMS)  # fvt first: the baseline of every speedup
TIMED_OUTPUTS = ("hit", "t", "voxel", "steps")  # what the numba walk returns (aw_numba.walk)
LABEL = {
    "fvt": "FVT",
    "cd": "CD1 (cd)",
    "cd_tabulated": "CD2 (cd_tabulated)",
    "cd_scaled": "CD3 (cd_scaled)",
    "octree": "octree (SMART-like)",
}
PAPER_C = {"cd": "3.8", "cd_tabulated": "4.2", "cd_scaled": "5.2", "octree": "6.9-7.9 (SMART)"}


def phantom(N: int, n: int = 128, seed: int = 20240501) -> tuple[np.ndarray, float]:
    """The N x N x N sphere phantom and its radius r_N; sample (i,j,k) is in a sphere when
    |(i,j,k) - c| < r_N."""
    rng = np.random.default_rng([seed, N])
    s = n / N
    r = 0.4 * n / N
    vol = np.zeros((n, n, n), np.uint8)
    g = np.arange(n, dtype=np.float64)
    for i in range(N):
        for j in range(N):
            for k in range(N):
                lo = np.array([i, j, k], float) * s
                c = lo + r + rng.random(3) * (s - 2 * r)  # sphere inside its subregion
                a = np.maximum(np.floor(c - r).astype(int), 0)
                b = np.minimum(np.ceil(c + r).astype(int) + 1, n)
                x, y, z = np.meshgrid(g[a[0] : b[0]], g[a[1] : b[1]], g[a[2] : b[2]], indexing="ij")
                m = (x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2 < r * r
                vol[a[0] : b[0], a[1] : b[1], a[2] : b[2]][m] = 1
    return vol, r


def voxel_svr(vol: np.ndarray) -> float:
    """Exposed voxel faces / object voxels (the voxelized surface-to-volume ratio)."""
    b = vol != 0
    faces = 0
    for ax in range(3):
        p = np.pad(b, [(1, 1) if a == ax else (0, 0) for a in range(3)])
        faces += int(np.count_nonzero(np.diff(p.astype(np.int8), axis=ax)))
    return faces / max(int(b.sum()), 1)


def run(quick: bool) -> dict:
    Ns = [1, 2, 4, 8, 12] if quick else list(range(1, 13))
    repeats = 3 if quick else 7
    size = 256 if quick else 512
    clip_algos = ["fvt", "cd"] if quick else ALGOS
    env = environment()
    rays = []
    for v in VIEWS:
        o, d, tm = camera_rays(ortho_camera((128, 128, 128), v, size=size))
        rays.append((o, d, tm))
    results = []
    t_start = time.perf_counter()
    for N in Ns:
        vol, r = phantom(N)
        scene = cdray.Scene(vol, mode="zero_order")
        row = {
            "N": N,
            "r": r,
            "svr": 3.0 / r,
            "svr_voxel": voxel_svr(vol),
            "object_voxels": int(vol.sum()),
            "prepare_s": scene.prepare_seconds,
        }

        def cast_all(algo, clip, traverse, scene=scene):  # one part per view, interleaved view by view
            return [
                (
                    lambda o=o, d=d, tm=tm: scene.cast(
                        o, d, algo, t_max=tm, threads=1, clip_to_objects=clip, traverse=traverse, outputs=TIMED_OUTPUTS
                    )
                )
                for o, d, tm in rays
            ]

        fns = {}
        variants = [(a, False) for a in ALGOS] + [(a, True) for a in clip_algos]
        for a, clip in variants:
            key = f"{a}|{'clip' if clip else 'noclip'}"
            fns[key] = cast_all(a, clip, True)
            fns[key + "|off"] = cast_all(a, clip, False)
        if aw_numba is not None:
            fns["aw_numba|noclip"] = [
                (lambda o=o, d=d, tm=tm, vol=vol: aw_numba.walk(vol, o, d, tm, traverse=True)) for o, d, tm in rays
            ]
            fns["aw_numba|noclip|off"] = [
                (lambda o=o, d=d, tm=tm, vol=vol: aw_numba.walk(vol, o, d, tm, traverse=False)) for o, d, tm in rays
            ]
        times = interleaved(fns, repeats, warmup=1, cpu=True)
        # Every algorithm finds the same first voxels on every view (raises if not); then steps,
        # traversed length and the first-voxel mismatches against fvt with and without clipping.
        same = check_same_hits(scene, rays, what=f"paper phantom N={N}")
        ref = [scene.cast(o, d, "fvt", t_max=tm, threads=1, clip_to_objects=False) for o, d, tm in rays]
        per = {}
        for a, clip in variants:
            key = f"{a}|{'clip' if clip else 'noclip'}"
            steps = trav = 0.0
            mism = 0
            hits = 0
            for (o, d, tm), h0 in zip(rays, ref, strict=True):
                h = scene.cast(o, d, a, t_max=tm, threads=1, clip_to_objects=clip)
                steps += float(h.steps.sum(dtype=np.float64))
                trav += float(h.traversed.sum())
                hits += int(h.hit.sum())
                mism += int(np.count_nonzero((h.hit != h0.hit) | (h.hit & np.any(h.voxel != h0.voxel, axis=1))))
            T_cpu = med(times[key + "@cpu"]) - med(times[key + "|off@cpu"])
            T_wall = med(times[key]) - med(times[key + "|off"])
            per[key] = {
                "algo": a,
                "clip": clip,
                "steps": steps,
                "traversed": trav,
                "d0": trav / steps if steps else 0.0,
                "hits": hits,
                "mismatch_vs_fvt": mism,
                "total_cpu_s": med(times[key + "@cpu"]),
                "off_cpu_s": med(times[key + "|off@cpu"]),
                "total_wall_s": med(times[key]),
                "off_wall_s": med(times[key + "|off"]),
                "T_cpu_s": T_cpu,
                "T_wall_s": T_wall,
                "spread_total_cpu": spread(times[key + "@cpu"]),
                "repeats_cpu": times[key + "@cpu"],
                "repeats_off_cpu": times[key + "|off@cpu"],
            }
        if aw_numba is not None:
            per["aw_numba|noclip"] = aw_record(vol, rays, ref, times)
            per["fvt|noclip"]["vs_aw_cpu"] = per["aw_numba|noclip"]["T_cpu_s"] / per["fvt|noclip"]["T_cpu_s"]
        for clip in (False, True):
            base = per.get(f"fvt|{'clip' if clip else 'noclip'}")
            for a in ALGOS:
                e = per.get(f"{a}|{'clip' if clip else 'noclip'}")
                if not e or not base:
                    continue
                for kind in ("cpu", "wall"):
                    T, T0 = e[f"T_{kind}_s"], base[f"T_{kind}_s"]
                    e[f"speedup_{kind}"] = T0 / T if T > 0 else float("inf")
                    e[f"c_{kind}"] = (T / e["steps"]) / (T0 / base["steps"]) if T0 > 0 and e["steps"] else float("nan")
                e["step_ratio"] = base["steps"] / e["steps"] if e["steps"] else float("nan")
                e["d0_ratio"] = e["d0"] / base["d0"] if base["d0"] else float("nan")
        row["per"] = per
        row["same_hits"] = same
        results.append(row)
        cd = per["cd|noclip"]
        print(
            f"[paper] N={N:2d} SVR={3 / r:.3f} cd x{cd['speedup_cpu']:.2f} (wall x{cd['speedup_wall']:.2f}) "
            f"d0 {cd['d0']:.2f} vs fvt {per['fvt|noclip']['d0']:.2f}  ({time.perf_counter() - t_start:.0f} s)",
            flush=True,
        )
    out = {
        "benchmark": "paper_phantoms",
        "quick": quick,
        "repeats": repeats,
        "threads": 1,
        "views": VIEWS,
        "image": [size, size],
        "mode": "zero_order",
        "Ns": Ns,
        "rows": results,
        "env": env,
        "seconds": time.perf_counter() - t_start,
    }
    out["summary"] = summarize(out)
    return out


def aw_record(vol, rays, ref, times) -> dict:
    """The numba walk's entry of a phantom: its times, steps and its first voxels against cdray's
    fvt (any difference other than at an exact shared-boundary tie is a failure of the baseline)."""
    steps = 0.0
    mism = hits = 0
    for (o, d, tm), h0 in zip(rays, ref, strict=True):
        hit, _t, voxel, st = aw_numba.walk(vol, o, d, tm)
        steps += float(st.sum(dtype=np.float64))
        hits += int(hit.sum())
        mism += int(np.count_nonzero((hit != h0.hit) | (hit & np.any(voxel != h0.voxel, axis=1))))
    key = "aw_numba|noclip"
    return {
        "algo": "aw_numba",
        "clip": False,
        "steps": steps,
        "hits": hits,
        "mismatch_vs_fvt": mism,
        "total_cpu_s": med(times[key + "@cpu"]),
        "off_cpu_s": med(times[key + "|off@cpu"]),
        "T_cpu_s": med(times[key + "@cpu"]) - med(times[key + "|off@cpu"]),
        "T_wall_s": med(times[key]) - med(times[key + "|off"]),
        "repeats_cpu": times[key + "@cpu"],
        "repeats_off_cpu": times[key + "|off@cpu"],
    }


def crossover(rows, key: str, kind: str = "cpu"):
    """First SVR where algorithm key's speedup falls below 1 (linear interpolation in SVR between
    the last N above and the first N below), or None when it stays faster."""
    prev = None
    for r in rows:
        s = r["per"][key].get(f"speedup_{kind}")
        if s is None:
            continue
        if s < 1.0:
            if prev is None:
                return {"N": r["N"], "svr": r["svr"], "N_last_faster": None}
            s0, svr0, n0 = prev
            f = (s0 - 1.0) / (s0 - s)
            return {"N": r["N"], "svr": svr0 + f * (r["svr"] - svr0), "N_last_faster": n0}
        prev = (s, r["svr"], r["N"])
    return None


def summarize(out: dict) -> dict:
    rows = out["rows"]
    r1 = rows[0]
    s = {}
    for clip in ("noclip", "clip"):
        for a in ALGOS:
            key = f"{a}|{clip}"
            if key not in r1["per"]:
                continue
            cs = [r["per"][key]["c_cpu"] for r in rows]
            s[key] = {
                "speedup_N1": r1["per"][key]["speedup_cpu"],
                "speedup_N1_wall": r1["per"][key]["speedup_wall"],
                "max_speedup": max(r["per"][key]["speedup_cpu"] for r in rows),
                "d0_ratio_max": max(r["per"][key]["d0_ratio"] for r in rows),
                "step_ratio_max": max(r["per"][key]["step_ratio"] for r in rows),
                "c_min": float(np.min(cs)),
                "c_median": float(np.median(cs)),
                "c_max": float(np.max(cs)),
                "crossover": crossover(rows, key),
                "faster_up_to_N": max(
                    [r["N"] for r in rows if all(q["per"][key]["speedup_cpu"] > 1.0 for q in rows if q["N"] <= r["N"])],
                    default=0,
                ),
                "mismatches": sum(r["per"][key]["mismatch_vs_fvt"] for r in rows),
            }
    cd = s["cd|noclip"]
    aw = r1["per"].get("aw_numba|noclip")
    if aw is None:
        s["target1"] = {"pass": None, "skipped": AW_MISSING}
    else:
        ratio = aw["T_cpu_s"] / r1["per"]["fvt|noclip"]["T_cpu_s"]
        s["target1"] = {
            "aw_ms": 1e3 * aw["T_cpu_s"],
            "fvt_ms": 1e3 * r1["per"]["fvt|noclip"]["T_cpu_s"],
            "fvt_vs_aw": ratio,
            "need": 1.0,
            "mismatches": sum(r["per"]["aw_numba|noclip"]["mismatch_vs_fvt"] for r in rows),
            "pass": bool(ratio >= 1.0),
        }
    s["target2"] = {
        "cd_speedup_N1": cd["speedup_N1"],
        "cd_speedup_N1_clip": s["cd|clip"]["speedup_N1"] if "cd|clip" in s else None,
        "need": 5.0,
        "faster_up_to_N": cd["faster_up_to_N"],
        "need_N": 8,
        "pass": bool(cd["speedup_N1"] >= 5.0 and cd["faster_up_to_N"] >= 8),
        "crossover": cd["crossover"],
    }
    return s


def report(out: dict, name: str) -> None:
    rows = out["rows"]
    s = out["summary"]
    p = plt()
    fig, ax = p.subplots(2, 2, figsize=(12, 9))
    svr = [r["svr"] for r in rows]
    colors = {"fvt": "k", "cd": "tab:blue", "cd_tabulated": "tab:orange", "cd_scaled": "tab:green", "octree": "tab:red"}
    for a in ALGOS:
        for clip, ls in (("noclip", "-"), ("clip", "--")):
            key = f"{a}|{clip}"
            if key not in rows[0]["per"]:
                continue
            lab = LABEL[a] + ("" if clip == "noclip" else " (clipped)")
            ax[0, 0].plot(
                svr, [1e3 * r["per"][key]["T_cpu_s"] for r in rows], ls, marker="o", ms=3, color=colors[a], label=lab
            )
            if clip == "noclip":
                ax[0, 1].plot(
                    svr, [r["per"][key]["d0"] for r in rows], ls, marker="o", ms=3, color=colors[a], label=lab
                )
            ax[1, 0].plot(
                svr, [r["per"][key]["steps"] / 1e6 for r in rows], ls, marker="o", ms=3, color=colors[a], label=lab
            )
            if a != "fvt":
                ax[1, 1].plot(
                    svr, [r["per"][key]["speedup_cpu"] for r in rows], ls, marker="o", ms=3, color=colors[a], label=lab
                )
    ax[0, 0].set(
        title=f"(a) pure traversal CPU time, 5 views x {out['image'][0]}^2 rays, 1 thread",
        xlabel="SVR = 3 / r_N",
        ylabel="ms",
    )
    ax[0, 1].set(title="(b) mean step length d0 (voxels)", xlabel="SVR", ylabel="traversed / steps", yscale="log")
    ax[1, 0].set(title="(c) number of steps (5 views)", xlabel="SVR", ylabel="million steps", yscale="log")
    ax[1, 1].axhline(1.0, color="k", lw=0.8)
    ax[1, 1].axhline(5.0, color="gray", lw=0.8, ls=":")
    ax[1, 1].set(title="speedup over FVT (same clipping)", xlabel="SVR", ylabel="T_fvt / T")
    for a_ in ax.flat:
        a_.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=7)
    ax[1, 1].legend(fontsize=7)
    for r in rows:
        ax[0, 0].annotate(f"N={r['N']}", (r["svr"], 1e3 * r["per"]["fvt|noclip"]["T_cpu_s"]), fontsize=6, alpha=0.6)
    fig.suptitle("cdray: Sramek's phantom study (Fig. 6), 128^3, zero_order" + (" [quick]" if out["quick"] else ""))
    fig.tight_layout()
    fig.savefig(out_path(name + ".png"), dpi=110)
    p.close(fig)

    lines = [
        f"# Paper phantom study (section 5.1, Fig. 6){' [quick]' if out['quick'] else ''}",
        "",
        f"`{out['env']['command']}`; {out['repeats']} interleaved repeats, 1 thread, 5 views x "
        f"{out['image'][0]} x {out['image'][1]} "
        f"orthographic rays, zero_order, 128^3. Times: median CPU time of the calling thread (the "
        f"paper's user time), pure traversal = cast - cast(traverse=False), for all 5 views. "
        f"Run took {out['seconds']:.0f} s.",
        "",
        env_md(out["env"]),
        "",
        "## Per phantom (rays start at the array boundary, clip_to_objects=False, as in the paper)",
        "",
    ]
    hdr = (
        ["N", "SVR", "voxel SVR"]
        + [f"{a} ms" for a in ALGOS]
        + [
            "cd x",
            "cd2 x",
            "cd3 x",
            "oct x",
            "d0 fvt",
            "d0 cd",
            "d0 oct",
            "Msteps fvt",
            "Msteps cd",
            "c cd",
            "c cd2",
            "c cd3",
            "c oct",
        ]
    )
    body = []
    for r in rows:
        P = r["per"]
        g = lambda a, f, P=P: P[f"{a}|noclip"][f]  # noqa: E731 (a table-cell shorthand)
        body.append(
            [r["N"], fmt(r["svr"]), fmt(r["svr_voxel"])]
            + [fmt(1e3 * g(a, "T_cpu_s")) for a in ALGOS]
            + [fmt(g(a, "speedup_cpu")) for a in ALGOS[1:]]
            + [
                fmt(g("fvt", "d0")),
                fmt(g("cd", "d0")),
                fmt(g("octree", "d0")),
                fmt(g("fvt", "steps") / 1e6),
                fmt(g("cd", "steps") / 1e6),
            ]
            + [fmt(g(a, "c_cpu")) for a in ALGOS[1:]]
        )
    lines += [md_table(hdr, body), ""]
    clip_algos = [a for a in ALGOS if f"{a}|clip" in rows[0]["per"]]
    lines += ["## With clip_to_objects=True (cdray's default: rays start at the 1-voxels' bounding box)", ""]
    hdr = (
        ["N", "SVR"]
        + [f"{a} ms" for a in clip_algos]
        + [f"{a} x" for a in clip_algos[1:]]
        + [f"Msteps {a}" for a in clip_algos]
    )
    body = []
    for r in rows:
        P = r["per"]
        body.append(
            [r["N"], fmt(r["svr"])]
            + [fmt(1e3 * P[f"{a}|clip"]["T_cpu_s"]) for a in clip_algos]
            + [fmt(P[f"{a}|clip"]["speedup_cpu"]) for a in clip_algos[1:]]
            + [fmt(P[f"{a}|clip"]["steps"] / 1e6) for a in clip_algos]
        )
    lines += [md_table(hdr, body), ""]
    lines += ["## Beside the paper", ""]
    hdr = [
        "algorithm",
        "speedup N=1 (paper: up to 6x)",
        "max speedup",
        "steps vs fvt, max (paper: up to 15x longer)",
        "c min / median / max",
        "paper c",
        "faster than fvt up to N",
        "crossover SVR",
        "first-voxel mismatches vs fvt",
    ]
    body = []
    for a in ALGOS[1:]:
        e = s[f"{a}|noclip"]
        co = e["crossover"]
        body.append(
            [
                LABEL[a],
                fmt(e["speedup_N1"]) + f" (wall {fmt(e['speedup_N1_wall'])})",
                fmt(e["max_speedup"]),
                f"d0 x{fmt(e['d0_ratio_max'])}, steps /{fmt(e['step_ratio_max'])}",
                f"{fmt(e['c_min'])} / {fmt(e['c_median'])} / {fmt(e['c_max'])}",
                PAPER_C[a],
                e["faster_up_to_N"],
                "none (faster at every N)" if co is None else f"{co['svr']:.3f} (N={co['N']})",
                e["mismatches"],
            ]
        )
    lines += [md_table(hdr, body), ""]
    for a in clip_algos[1:]:
        e = s[f"{a}|clip"]
        co = e["crossover"]
        cross = "none" if co is None else f"SVR {co['svr']:.3f} (N={co['N']})"
        lines.append(
            f"- clipped, {LABEL[a]}: speedup at N=1 {fmt(e['speedup_N1'])}, "
            f"faster up to N={e['faster_up_to_N']}, crossover {cross}"
        )
    lines += ["", "### Where we differ from the paper, and why", ""] + differences(out) + [""]
    r1 = rows[0]["per"]
    f_on, f_off = np.array(r1["fvt|noclip"]["repeats_cpu"]), np.array(r1["fvt|noclip"]["repeats_off_cpu"])
    c_on, c_off = np.array(r1["cd|noclip"]["repeats_cpu"]), np.array(r1["cd|noclip"]["repeats_off_cpu"])
    per_rep = (f_on - f_off) / (c_on - c_off)
    lines += [
        "",
        f"Noise: at N=1 the per-repeat cd speedups (each repeat's own (cast - stopped) pair) range "
        f"{per_rep.min():.2f} .. {per_rep.max():.2f} (median {np.median(per_rep):.2f}); "
        f"the wall-clock speedup is {s['cd|noclip']['speedup_N1_wall']:.2f}.",
    ]
    t1, t2 = s["target1"], s["target2"]
    if t1["pass"] is None:
        lines += [
            "",
            f"**Target 1** (fvt at least as fast as the numba Amanatides-Woo walk): skipped, {t1['skipped']}.",
        ]
    else:
        aw_rows = [
            [
                r["N"],
                fmt(1e3 * r["per"]["aw_numba|noclip"]["T_cpu_s"]),
                fmt(1e3 * r["per"]["fvt|noclip"]["T_cpu_s"]),
                fmt(r["per"]["fvt|noclip"]["vs_aw_cpu"]),
                fmt(r["per"]["aw_numba|noclip"]["steps"] / 1e6),
                r["per"]["aw_numba|noclip"]["mismatch_vs_fvt"],
            ]
            for r in rows
        ]
        lines += [
            "",
            "## cdray's fvt against the numba Amanatides-Woo walk (bench/baselines/aw_numba.py, no clipping)",
            "",
            md_table(
                ["N", "aw_numba ms", "fvt ms", "fvt x (aw / fvt)", "Msteps aw", "first-voxel mismatches"], aw_rows
            ),
            "",
            f"**Target 1** (fvt at least as fast as the numba walk at N=1): aw {t1['aw_ms']:.1f} ms, fvt "
            f"{t1['fvt_ms']:.1f} ms, x{t1['fvt_vs_aw']:.2f}: **{'PASS' if t1['pass'] else 'FAIL'}**.",
        ]
    clip2 = "" if t2["cd_speedup_N1_clip"] is None else f" (clipping on: x{t2['cd_speedup_N1_clip']:.2f})"
    lines += [
        "",
        f"**Target 2** (cd >= 5x fvt at N=1 without clipping, faster up to N=8): cd x{t2['cd_speedup_N1']:.2f} at "
        f"N=1{clip2}, faster up to N={t2['faster_up_to_N']}: **{'PASS' if t2['pass'] else 'FAIL'}**.",
        "",
    ]
    write_md(name, "\n".join(lines))


def differences(out: dict) -> list[str]:
    rows, s = out["rows"], out["summary"]
    P1, PL = rows[0]["per"], rows[-1]["per"]
    g = lambda P, a, f: P[f"{a}|noclip"][f]  # noqa: E731
    cd, cd2, cd3, oc = (s[f"{a}|noclip"] for a in ("cd", "cd_tabulated", "cd_scaled", "octree"))
    co = cd["crossover"]
    L = [
        f"- **Speedup and crossover.** CD1 is x{fmt(cd['speedup_N1'])} faster than FVT at N = 1 (paper: up to 6x) and "
        + (
            "still faster at the most fragmented phantom"
            if co is None
            else f"slower from SVR {co['svr']:.3f} (N = {co['N']})"
        )
        + f" (x{fmt(g(PL, 'cd', 'speedup_cpu'))} at N = {rows[-1]['N']}), where the paper has FVT overtaking CD "
        "for the most complex scenes. The reason is the step cost c, not the step length.",
        f"- **Mean step d0.** FVT's d0 is {fmt(g(P1, 'fvt', 'd0'))} voxel (a 6-connected step along a generic "
        "direction "
        f"covers 1 / (|dx| + |dy| + |dz|) of a unit ray), CD's {fmt(g(P1, 'cd', 'd0'))} at N = 1 falling to "
        f"{fmt(g(PL, 'cd', 'd0'))} at N = {rows[-1]['N']}: CD's steps are up to x{fmt(cd['d0_ratio_max'])} longer "
        "(paper: up to "
        f"15x), as close to the paper as the phantom's randomness allows. FVT's step count falls with SVR "
        f"({fmt(g(P1, 'fvt', 'steps') / 1e6)} M to {fmt(g(PL, 'fvt', 'steps') / 1e6)} M: rays hit earlier) while CD's "
        "rises "
        f"({fmt(g(P1, 'cd', 'steps') / 1e6)} M to {fmt(g(PL, 'cd', 'steps') / 1e6)} M), the trend of Fig. 6(c).",
        f"- **Step cost c.** Ours is {fmt(cd['c_min'])}-{fmt(cd['c_max'])} for CD1, "
        f"{fmt(cd2['c_min'])}-{fmt(cd2['c_max'])} "
        f"for CD2, {fmt(cd3['c_min'])}-{fmt(cd3['c_max'])} for CD3 against the paper's 3.8, 4.2, 5.2. On the "
        "DECstation every "
        "floating-point operation of a CD step (threshold compares, offsets, floor/fract) cost several times an FVT "
        "step's integer increment; on a current out-of-order CPU both loops wait on the same dependent load of the "
        "visited voxel's code and on branches, and CD's extra arithmetic overlaps with that wait. Our FVT is the "
        "incremental walk of Amanatides & Woo (one compare chain and one add per step, a running offset; target 1 "
        "times it against the numba baseline), so c is CD's real per-step premium. In the paper tabulation (CD2) "
        "and the scaled control variable (CD3) cost more per step than CD1; here the three differ by how much set-up "
        "each ray needs, since every direction-dependent ratio is kept per direction. c is highest at N = 1 because "
        "the per-ray "
        "costs are spread over the fewest steps.",
        f"- **Octree (our SMART-like baseline).** c = {fmt(oc['c_min'])}-{fmt(oc['c_max'])} (SMART: 6.9-7.9); its d0 "
        "is "
        f"below CD's at every N ({fmt(g(P1, 'octree', 'd0'))} vs {fmt(g(P1, 'cd', 'd0'))} at N = 1, "
        f"{fmt(g(PL, 'octree', 'd0'))} vs {fmt(g(PL, 'cd', 'd0'))} at N = {rows[-1]['N']}), where the paper found "
        "SMART's "
        "mean step longer than CD's for complex scenes: our pyramid's empty blocks are aligned to powers of two, so a "
        "ray "
        "near an object leaves a small block where CD's cube, centred on the cell, is as large as the distance allows. "
        f"It is x{fmt(oc['speedup_N1'])} faster than FVT at N = 1 and "
        + ("faster throughout." if oc["crossover"] is None else f"slower from SVR {oc['crossover']['svr']:.3f}."),
        "- **Clipping.** With cdray's default clip to the 1-voxels' bounding box FVT no longer walks the empty margin "
        f"of the array, so CD1's advantage at N = 1 drops to x{fmt(s['cd|clip']['speedup_N1'])}."
        if "cd|clip" in s
        else "",
        "- **Time unit.** CPU time of the calling thread (the paper used UNIX user time); wall-clock ratios are in the "
        "JSON and agree within the noise when the machine is quiet.",
    ]
    return [x for x in L if x]


def out_path(fname):
    from common import RESULTS

    RESULTS.mkdir(parents=True, exist_ok=True)
    return RESULTS / fname


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true")
    g.add_argument("--full", action="store_true")
    ap.add_argument("--report-only", action="store_true", help="redo the table and plot from the JSON")
    args = ap.parse_args(argv)
    name = "paper_phantoms" + ("_quick" if args.quick else "")
    if args.report_only:
        import json

        out = json.loads(out_path(name + ".json").read_text())
    else:
        out = run(quick=args.quick)
        write_json(name, out)
    report(out, name)
    print(open(out_path(name + ".md")).read())


if __name__ == "__main__":
    main()

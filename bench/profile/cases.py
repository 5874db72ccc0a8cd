"""Workloads for profiling the core under perf (see bench/profile/profile.sh).

cases.py traverse ALGO REPS [0|1]   paper phantom N=1, 5 views x 512^2, zero_order, clip off,
                                    traverse=1 (default) or 0 (stopped before traversal)
cases.py render ALGO REPS MODE      128^3 sphere labels (r = 51.2), 5 views, 512^2, 1 thread
cases.py prepare N REPS             Scene() of the N^3 N=4 sphere phantom (C order)
cases.py cast ALGO REPS MODE [VOL]  128^3 sphere labels (or VOL, a volume of bench/frame_vs_mesh.py:
                                    sphere, N=4, frog, totalseg, snow), 5 views x 512^2 float32
                                    pixel rays through Scene.cast (outputs hit, t, normal, label),
                                    1 thread: the raw-ray path of bench/frame_vs_mesh.py
"""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from common import VIEWS, camera_rays, cdray, ortho_camera  # noqa: E402
from paper_phantoms import phantom  # noqa: E402

what = sys.argv[1]
if what == "traverse":
    algo, reps = sys.argv[2], int(sys.argv[3])
    trav = (sys.argv[4] != "0") if len(sys.argv) > 4 else True
    v, _ = phantom(1)
    sc = cdray.Scene(v)
    rays = [camera_rays(ortho_camera(v.shape, d)) for d in VIEWS]
    t = time.thread_time()
    for _ in range(reps):
        for o, d, tm in rays:
            sc.cast(o, d, algo, t_max=tm, threads=1, clip_to_objects=False, traverse=trav)
    print(what, algo, "cpu s per 5 views:", (time.thread_time() - t) / reps)
elif what == "render":
    algo, reps, mode = sys.argv[2], int(sys.argv[3]), sys.argv[4]
    v = cdray.phantoms.spheres((128,) * 3, ((63.5, 63.5, 63.5),), (51.2,))
    sc = cdray.Scene(v, mode=mode)
    cams = [ortho_camera(v.shape, d) for d in VIEWS]
    t = time.thread_time()
    for _ in range(reps):
        for c in cams:
            st = sc.render(c, algo, outputs=("position", "normal"), threads=1).stats
    print(what, algo, mode, "cpu s per frame:", (time.thread_time() - t) / reps / len(cams), st)
elif what == "cast":
    import numpy as np

    algo, reps, mode = sys.argv[2], int(sys.argv[3]), sys.argv[4]
    if len(sys.argv) > 5:
        import frame_vs_mesh

        spec = next(s for s in frame_vs_mesh.volume_specs() if s["name"] == sys.argv[5])
        v, thr = spec["load"]()
        sc = cdray.Scene(v, mode=mode) if thr is None else cdray.Scene(v, threshold=thr, mode=mode)
    else:
        v = cdray.phantoms.spheres((128,) * 3, ((63.5, 63.5, 63.5),), (51.2,))
        sc = cdray.Scene(v, mode=mode)
    rays = []
    for d in VIEWS:
        o, dd, tm = camera_rays(ortho_camera(v.shape, d))
        rays.append((o.astype(np.float32), dd.astype(np.float32), tm))
    outs = ("hit", "t", "normal", "label")
    t = time.thread_time()
    for _ in range(reps):
        for o, d, tm in rays:
            sc.cast(o, d, algo, t_max=tm, threads=1, outputs=outs)
    print(what, algo, mode, "cpu ms per frame:", 1e3 * (time.thread_time() - t) / reps / len(rays))
elif what == "prepare":
    n, reps = int(sys.argv[2]), int(sys.argv[3])
    vol, _ = phantom(4, n=n)
    t = time.thread_time()
    for _ in range(reps):
        cdray.Scene(vol)
    print(what, n, "cpu s per Scene():", (time.thread_time() - t) / reps)

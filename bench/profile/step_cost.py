"""What a traversal step costs: cd and fvt on a paper phantom, pure traversal per step.

    python bench/profile/step_cost.py [N] [REPS]

Pure traversal as bench/paper_phantoms.py takes it (cast - cast(traverse=False), no clipping,
outputs hit / t / voxel / steps, 5 views x 512^2, 1 thread, thread CPU time, medians of REPS
interleaved repeats), divided by the steps the walks report. Times the cdray module first on
sys.path: `PYTHONPATH=/tmp/X python bench/profile/step_cost.py` times a build made with
`bash bench/profile/ab_build.sh X SRC` (an A/B of a changed core against an unchanged one).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from common import VIEWS, camera_rays, cdray, interleaved, med, ortho_camera  # noqa: E402
from paper_phantoms import TIMED_OUTPUTS, phantom  # noqa: E402

n = int(sys.argv[1]) if len(sys.argv) > 1 else 1
reps = int(sys.argv[2]) if len(sys.argv) > 2 else 5
vol, _ = phantom(n)
scene = cdray.Scene(vol)
rays = [camera_rays(ortho_camera(vol.shape, d)) for d in VIEWS]


def views(algo, traverse):  # one part per view (interleaved view by view, as paper_phantoms.py does)
    return [
        (
            lambda o=o, d=d, tm=tm: scene.cast(
                o, d, algo, t_max=tm, threads=1, clip_to_objects=False, traverse=traverse, outputs=TIMED_OUTPUTS
            )
        )
        for o, d, tm in rays
    ]


algos = ("cd", "fvt")
times = interleaved({f"{a}|{t}": views(a, t) for a in algos for t in (True, False)}, reps, cpu=True)
pure = {}
for algo in algos:
    ms = 1e3 * (med(times[f"{algo}|True@cpu"]) - med(times[f"{algo}|False@cpu"]))
    steps = sum(int(cast().steps.sum()) for cast in views(algo, True))
    pure[algo] = ms
    print(f"{algo:4s} N={n}: {ms:7.1f} ms, {steps / 1e6:6.2f} M steps, {ms * 1e6 / steps:6.2f} ns per step")
print(f"cd / fvt: x{pure['fvt'] / pure['cd']:.2f}  ({cdray._core.__file__})")

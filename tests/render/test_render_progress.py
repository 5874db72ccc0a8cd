"""Progress reporting and cancellation of Scene.render.

Promptness of a cancel is measured in work, not seconds: the callback cancels at its first
call, which must see only a small part of the tiles done (the workers are still busy), the
render must raise instead of returning buffers, and the CPU time the cancelled render burnt (all
threads) must be a small fraction of a full render's.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from render_phantom import ALL_BUFFERS, Phantom, assert_same_buffers, look_at, make_affine, rotation

import cdray

AFFINE = make_affine((0.9, 1.2, 1.0), rotation((0.3, -1.0, 0.6), 41.0), (2.0, 3.0, -7.0))
_IDX = np.array([[12.0, 10.0, 14.0], [24.0, 22.0, 16.0]])
CENTERS = _IDX @ AFFINE[:3, :3].T + AFFINE[:3, 3]
PHANTOM = Phantom((36, 32, 30), AFFINE, CENTERS, [6.0, 7.0], [1, 2])
MID = CENTERS.mean(axis=0)
SCENE = cdray.Scene(PHANTOM.label_volume(), mode="trilinear_vertex", affine=AFFINE)


def camera(width, height, type_="PERSP"):
    return cdray.Camera(
        look_at(MID + [25.0, -30.0, 20.0], MID),
        type=type_,
        lens=30.0,
        ortho_scale=35.0,
        width=width,
        height=height,
        clip_start=0.5,
        clip_end=200.0,
    )


def tiles(cam):
    return math.ceil(cam.width / 32) * math.ceil(cam.height / 32)


@pytest.mark.parametrize("size", [(100, 70), (32, 32), (33, 1), (1, 1), (160, 64)])
@pytest.mark.parametrize("threads", [1, 2])
def test_progress_calls(size, threads):
    cam = camera(*size)
    calls = []
    idents = set()

    def progress(done, total):
        calls.append((done, total))
        idents.add(threading.get_ident())
        return True

    res = SCENE.render(cam, threads=threads, progress=progress, progress_interval=0.001)
    ref = SCENE.render(cam, threads=threads)
    assert_same_buffers(res, ref, context="render with progress vs without")
    assert calls, "progress never called"
    total = tiles(cam)
    assert all(t == total for _, t in calls), (calls[:3], total)
    assert calls[-1] == (total, total)
    dones = [d for d, _ in calls]
    assert dones == sorted(dones), dones  # tiles done never go back
    assert all(0 <= d <= total for d in dones), (dones, total)
    assert idents == {threading.get_ident()}, "progress must be called on the calling thread"


def test_progress_returning_none_goes_on():
    cam = camera(64, 64)
    seen = []
    res = SCENE.render(cam, progress=lambda d, t: seen.append(d), progress_interval=0.001)
    assert res.label is not None and seen[-1] == tiles(cam)


def test_false_at_the_end_still_cancels():
    """Returning False is a cancel even at the final call: no buffers, Cancelled."""
    cam = camera(8, 8)
    with pytest.raises(cdray.Cancelled):
        SCENE.render(cam, progress=lambda d, t: d < t, progress_interval=10.0)


def test_cancel_is_prompt_and_leaves_the_scene_usable():
    before = SCENE.render(camera(90, 60), outputs=ALL_BUFFERS)
    # A big, slow render: 48 x 48 = 2304 tiles of one-voxel-per-step perspective rays.
    big = camera(1536, 1536)
    total = tiles(big)
    seen = []

    def cancel(done, t):
        seen.append((done, t))
        return False

    kw = dict(algorithm="fvt", outputs=["depth"], threads=2)
    cpu0 = time.process_time()
    with pytest.raises(cdray.Cancelled):
        SCENE.render(big, progress=cancel, progress_interval=0.001, **kw)
    cpu_cancelled = time.process_time() - cpu0
    assert len(seen) == 1, "no progress call may follow a cancel"
    done, t = seen[0]
    assert t == total
    assert done < total // 2, f"{done} of {total} tiles were already done at the first progress call"
    # The workers really stopped (not only the reporting): the CPU time of all threads of this
    # process - a count of work done, insensitive to other load on the machine - is a small
    # fraction of a full render's (measured: ~1%).
    cpu0 = time.process_time()
    SCENE.render(big, **kw)
    cpu_full = time.process_time() - cpu0
    assert cpu_cancelled < 0.25 * cpu_full, (cpu_cancelled, cpu_full)
    # Nothing half-written is left behind: the scene renders exactly as before.
    after = SCENE.render(camera(90, 60), outputs=ALL_BUFFERS)
    assert_same_buffers(before, after, ALL_BUFFERS, "after cancel")


class Boom(RuntimeError):
    pass


@pytest.mark.parametrize("threads", [1, 2])
def test_exception_in_progress_propagates(threads):
    cam = camera(400, 300)
    calls = []

    def bad(done, total):
        calls.append(done)
        raise Boom(f"stop at {done}")

    with pytest.raises(Boom, match="stop at"):
        SCENE.render(cam, threads=threads, progress=bad, progress_interval=0.001)
    assert len(calls) == 1
    # and the scene still works afterwards, with progress too
    res = SCENE.render(camera(50, 40), progress=lambda d, t: True)
    assert np.any(res.label != 0)


def test_cancel_later_in_the_render():
    """Cancel at the third progress call (not the first): Cancelled, no buffers, no call after it.

    One worker on 64 x 64 = 4096 tiles of one-voxel-per-step rays: about 0.6 s of work (measured).
    The third call comes about 3 progress intervals (3 ms) after the start, so the render is still
    running then unless the calling thread was kept off the CPU that whole time: a hundred times
    the scheduling period of a loaded 2-core machine."""
    big = camera(2048, 2048)
    seen = []

    def prog(done, total):
        seen.append(done)
        return len(seen) < 3

    with pytest.raises(cdray.Cancelled):
        SCENE.render(big, algorithm="fvt", outputs=["depth"], threads=1, progress=prog, progress_interval=0.001)
    assert len(seen) == 3, f"progress calls: {seen} (none may follow the cancel)"
    assert seen == sorted(seen) and seen[-1] < tiles(big), (seen, tiles(big))


def test_progress_with_samples_and_ortho():
    cam = camera(70, 90, "ORTHO")
    calls = []
    res = SCENE.render(cam, samples=2, progress=lambda d, t: calls.append((d, t)) or True, progress_interval=0.001)
    assert calls[-1] == (tiles(cam), tiles(cam)) == (3 * 3, 9)
    assert res.shaded is not None


def test_keyboard_interrupt_in_progress_propagates():
    """Ctrl-C inside the callback (a BaseException, not an Exception) reaches the caller too."""

    def interrupt(done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        SCENE.render(camera(300, 200), progress=interrupt, progress_interval=0.001)
    assert np.any(SCENE.render(camera(40, 30)).label != 0)


@pytest.mark.parametrize("ret, cancels", [(np.False_, True), (np.True_, False), (0, True), (1, False)])
def test_progress_return_values(ret, cancels):
    """numpy bools and ints count by their truth value (only a false value cancels)."""
    cam = camera(40, 40)
    if cancels:
        with pytest.raises(cdray.Cancelled):
            SCENE.render(cam, progress=lambda d, t: ret, progress_interval=0.001)
    else:
        assert SCENE.render(cam, progress=lambda d, t: ret, progress_interval=0.001).label is not None


def test_progress_whose_truth_raises_propagates():
    """A return value whose truth value raises (a numpy array of two elements) raises that error,
    not a cancellation."""
    with pytest.raises(ValueError, match="truth value of an array"):
        SCENE.render(camera(40, 40), progress=lambda d, t: np.array([1, 2]), progress_interval=0.001)
    assert np.any(SCENE.render(camera(40, 30)).label != 0)

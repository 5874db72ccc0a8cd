"""cdray.batch: jobs on a LocalCluster of 2 worker processes give exactly the files of a serial
run; a bad file is reported with its error while the others are rendered; each volume is prepared
once for all of its jobs."""

from __future__ import annotations

import json

import numpy as np
import pytest

cdray = pytest.importorskip("cdray")
if not hasattr(cdray, "Scene"):
    pytest.skip("the cdray core is not built here", allow_module_level=True)
from cdray import batch  # noqa: E402


def _volumes(folder):
    import nibabel as nib

    folder.mkdir()
    paths = []
    for k in range(3):
        v = np.zeros((24, 20, 16), np.uint8)
        v[3 + k : 14, 4:15, 2:12] = 1
        v[15:21, 2 : 9 + k, 6:14] = 2 + k
        path = folder / f"vol{k}.nii.gz"
        nib.save(nib.Nifti1Image(v, np.diag([0.8, 1.0, 1.5, 1.0])), path)
        paths.append(path)
    (folder / "broken.nii.gz").write_bytes(b"not a NIfTI file at all")
    gray = np.random.default_rng(1).normal(100, 5, (16, 16, 16)).astype(np.float32)
    gray[4:12, 4:12, 4:12] += 200
    np.save(folder / "gray.npy", gray)
    return paths + [folder / "broken.nii.gz", folder / "gray.npy"]


def _jobs(paths):
    turntable = batch.Turntable(frames=3, width=48, height=40)
    jobs = [batch.Job(str(p), turntable, batch.Settings(mode="trilinear_center", points=True)) for p in paths]
    # a second job on the first volume: same settings, so the same task and the same prepared scene
    cam = batch.camera_spec(turntable.cameras((24, 20, 16), np.diag([0.8, 1.0, 1.5, 1.0]))[1])
    jobs.append(batch.Job(str(paths[0]), cam, batch.Settings(mode="trilinear_center", samples=2), name="thumb"))
    return jobs


def _files(out):
    return {
        p.relative_to(out).as_posix(): p.read_bytes()
        for p in sorted(out.rglob("*"))
        if p.is_file() and p.name != batch.MANIFEST
    }


@pytest.mark.slow
def test_local_cluster_matches_a_serial_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    paths = _volumes(tmp_path / "in")
    jobs = _jobs(paths)
    serial = batch.run(jobs, tmp_path / "serial", client="serial")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            assert len(client.scheduler_info()["workers"]) == 2
            dask = batch.run(jobs, tmp_path / "dask", client=client, show_progress=False)
    for manifest in (serial, dask):
        assert manifest["ok"] == 5 and manifest["failed"] == 1
        by_name = {j["name"]: j for j in manifest["jobs"]}
        assert [j["name"] for j in manifest["jobs"]] == ["vol0", "vol1", "vol2", "broken", "gray", "thumb"]
        bad = by_name["broken"]
        assert bad["status"] == "failed" and "broken.nii.gz" in bad["error"] and "NIfTI" in bad["error"]
        for name in ("vol0", "vol1", "vol2", "gray"):
            job = by_name[name]
            assert job["status"] == "ok" and job["frames"] == 3 and len(job["images"]) == 3 and len(job["points"]) == 3
        assert by_name["vol0"]["prepared"] and not by_name["thumb"]["prepared"]  # one preparation for both jobs
        assert by_name["gray"]["kind"] == "gray" and by_name["vol2"]["labels"] == [1, 4]
        written = json.loads(((tmp_path / ("serial" if manifest is serial else "dask")) / batch.MANIFEST).read_text())
        assert written["jobs"] == json.loads(json.dumps(manifest["jobs"], default=str))
    assert {j["worker"] for j in dask["jobs"]} != {j["worker"] for j in serial["jobs"]}
    a, b = _files(tmp_path / "serial"), _files(tmp_path / "dask")
    assert sorted(a) == sorted(b) and len(a) == 4 * 3 * 2 + 1
    for name in a:
        assert a[name] == b[name], name  # byte for byte: PNGs and point arrays


def test_images_are_the_render_of_the_camera(tmp_path):
    from cdray._png import write_png

    paths = _volumes(tmp_path / "in")
    cam = cdray.Camera(
        cdray.look_at((60.0, -40.0, 50.0), (9.6, 10.0, 12.0)), type="ORTHO", ortho_scale=45.0, width=32, height=24
    )
    manifest = batch.run(
        [batch.Job(str(paths[1]), cam, batch.Settings(mode="zero_order"))], tmp_path / "out", client="serial"
    )
    job = manifest["jobs"][0]
    assert job["status"] == "ok" and job["images"] == ["vol1/frame_0000.png"]
    from cdray import io as cio

    vol = cio.load(paths[1])
    ref = cdray.Scene(vol.data, mode="zero_order", affine=vol.affine).render(cam, outputs=("shaded",))
    write_png(tmp_path / "ref.png", ref.shaded)
    assert (tmp_path / "out" / "vol1" / "frame_0000.png").read_bytes() == (tmp_path / "ref.png").read_bytes()
    assert np.count_nonzero(ref.shaded[..., 3]) > 50  # the camera sees the volume


def test_bad_jobs_are_refused_up_front(tmp_path):
    with pytest.raises(TypeError, match="cdray.batch.Job"):
        batch.run(["a.nii"], tmp_path, client="serial")
    with pytest.raises(ValueError, match="matrix_world"):
        batch.run([batch.Job("a.nii", {"width": 3})], tmp_path, client="serial")


@pytest.mark.parametrize("name", [".", "..", "...", "manifest.json", "MANIFEST.json", "manifest.json.tmp"])
def test_job_names_that_are_no_folder_of_their_own_are_refused(name):
    with pytest.raises(ValueError, match="cannot be an output folder"):
        batch.Job("a.nii", {"matrix_world": np.eye(4)}, name=name)
    with pytest.raises(TypeError, match="name"):
        batch.Job("a.nii", {"matrix_world": np.eye(4)}, name=3)


def test_every_job_writes_into_a_folder_of_its_own(tmp_path):
    """Names that sanitise to the same folder, differ only in case, point up (../) or come from
    stems that are no folder name (".." or the manifest's) each get a folder of their own under
    out/, and the manifest is written."""
    inp = tmp_path / "in"
    inp.mkdir()
    v = np.zeros((6, 6, 6), np.uint8)
    v[2:4, 2:4, 2:4] = 1
    for stem in ("manifest.json", "..", "vol"):
        np.save(inp / f"{stem}.npy", v)
    cam = cdray.Camera(
        cdray.look_at((20.0, -15.0, 12.0), (2.5, 2.5, 2.5)), type="ORTHO", ortho_scale=12.0, width=8, height=8
    )
    named = ["vol", "vol", "vol-2", "Vol", "a/../b", "../x"]
    jobs = [batch.Job(str(inp / "vol.npy"), cam, name=n) for n in named]
    jobs += [batch.Job(str(inp / "manifest.json.npy"), cam), batch.Job(str(inp / "...npy"), cam)]
    out = tmp_path / "out"
    manifest = batch.run(jobs, out, client="serial")
    folders = [j["name"] for j in manifest["jobs"]]
    assert folders == ["vol", "vol-2", "vol-2-2", "Vol-3", "a_.._b", ".._x", "volume", "volume-2"]
    assert manifest["failed"] == 0, [j["error"] for j in manifest["jobs"]]
    assert (out / batch.MANIFEST).is_file()
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted(folders)
    assert not (tmp_path / "x").exists() and not list(tmp_path.glob("*.png"))
    for f in folders:
        assert (out / f / "frame_0000.png").is_file()

"""Workspace stores (chunked Zarr, resume, atomic finish), NetCDF, Dask = in-process."""

from __future__ import annotations

import numpy as np
import pytest

import cablekit.workspace.backends as backends
from cablekit.errors import InputError, OutputPathError
from cablekit.workspace import FIELDS, WorkspaceResult, evaluate_workspace
from cablekit.workspace.store import partial_path

OPTS = {"step": 0.2, "chunk_points": 600}


def _same(a: WorkspaceResult, b: WorkspaceResult):
    np.testing.assert_array_equal(a.mask, b.mask)
    np.testing.assert_array_equal(a.reason, b.reason)
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert (x is None) == (y is None), f
        if x is not None:
            np.testing.assert_array_equal(x, y)


def test_store_roundtrip_and_xarray(cdsmg_b, tmp_path):
    xr = pytest.importorskip("xarray")
    mem = evaluate_workspace(cdsmg_b, **OPTS)
    assert mem.grid.n_chunks > 3
    out = tmp_path / "ws.zarr"
    res = evaluate_workspace(cdsmg_b, store=out, **OPTS)
    _same(mem, res)
    assert out.is_dir() and not partial_path(out).exists()
    ds = xr.open_zarr(out, consolidated=False)
    assert set(ds.coords) >= {"x", "y", "z"} and int(ds.attrs["complete"]) == 1
    np.testing.assert_allclose(ds.x.values, mem.x)
    np.testing.assert_array_equal(ds.mask.values, mem.mask)
    _same(mem, WorkspaceResult.load(out))
    assert WorkspaceResult.load(out).summary()["volume_m3"] == mem.summary()["volume_m3"]


def test_interrupted_store_resumes(cdsmg_a, tmp_path, monkeypatch):
    out = tmp_path / "a.zarr"
    ref = evaluate_workspace(cdsmg_a, **OPTS)
    n = ref.grid.n_chunks
    from cablekit.workspace import store as store_mod

    real_write = store_mod.ChunkStore.write
    calls = {"n": 0}

    def failing_write(self, k, arrays):
        if calls["n"] == 3:
            raise KeyboardInterrupt
        calls["n"] += 1
        real_write(self, k, arrays)

    monkeypatch.setattr(store_mod.ChunkStore, "write", failing_write)
    with pytest.raises(KeyboardInterrupt):
        evaluate_workspace(cdsmg_a, store=out, **OPTS)
    monkeypatch.setattr(store_mod.ChunkStore, "write", real_write)
    assert not out.exists() and partial_path(out).exists()  # never a half store by name
    with pytest.raises(InputError, match="not complete"):
        WorkspaceResult.load(out)
    # Resume computes only the missing chunks.
    real_task = backends._chunk_task
    computed = []

    def counting(job, grid, k):
        computed.append(k)
        return real_task(job, grid, k)

    monkeypatch.setattr(backends, "_chunk_task", counting)
    res = evaluate_workspace(cdsmg_a, store=out, resume=True, **OPTS)
    assert len(computed) == n - 3
    _same(ref, res)
    _same(ref, WorkspaceResult.load(out))
    assert not partial_path(out).exists()


def test_resume_with_other_settings_is_refused(cdsmg_a, tmp_path, monkeypatch):
    out = tmp_path / "a.zarr"
    from cablekit.workspace import store as store_mod

    def failing_write(self, k, arrays):
        raise KeyboardInterrupt

    monkeypatch.setattr(store_mod.ChunkStore, "write", failing_write)
    with pytest.raises(KeyboardInterrupt):
        evaluate_workspace(cdsmg_a, store=out, **OPTS)
    monkeypatch.undo()
    with pytest.raises(InputError, match="other settings"):
        evaluate_workspace(cdsmg_a, store=out, resume=True, gamma=[-1, 1], **OPTS)
    # Without --resume the partial store is replaced.
    res = evaluate_workspace(cdsmg_a, store=out, gamma=[-1, 1], **OPTS)
    assert out.exists() and res.feasible_count > 0


def test_resume_needs_a_store(cdsmg_b):
    with pytest.raises(InputError, match="resume"):
        evaluate_workspace(cdsmg_b, resume=True, step=0.5)


def test_netcdf_save_and_load(cdsmg_b, tmp_path):
    res = evaluate_workspace(cdsmg_b, step=0.3, check_interference=True)
    path = res.save(tmp_path / "ws.nc")
    back = WorkspaceResult.load(path)
    _same(res, back)
    np.testing.assert_array_equal(back.cable_pairs, res.cable_pairs)
    assert back.settings["gamma"] == [-0.5, 0.5]
    z = res.save(tmp_path / "ws.zarr")
    _same(res, WorkspaceResult.load(z))


def test_load_errors(tmp_path):
    with pytest.raises(InputError, match="no such store"):
        WorkspaceResult.load(tmp_path / "missing.zarr")


def test_dask_local_cluster_equals_in_process(cdsmg_a, cdsmg_b, tmp_path):
    pytest.importorskip("dask.distributed")
    from cablekit.workspace.backends import open_client

    mem = evaluate_workspace(cdsmg_b, **OPTS)
    with open_client("local:2") as client:
        assert len(client.scheduler_info()["workers"]) == 2
        res = evaluate_workspace(cdsmg_b, client=client, **OPTS)
        _same(mem, res)
        out = tmp_path / "d.zarr"
        stored = evaluate_workspace(cdsmg_b, client=client, store=out, **OPTS)
        _same(mem, stored)
        # A running scheduler by address (tcp://HOST:PORT).
        address = client.scheduler.address
        assert address.startswith("tcp://")
        _same(mem, evaluate_workspace(cdsmg_b, scheduler=address, **OPTS))
        # Hyperplane shifting with motor-torque limits (the LP path) on the workers.
        limited = cdsmg_a.replace(motor_torque_limit=np.full(4, 1.0))
        coarse = {"step": 0.4, "chunk_points": 100}
        here = evaluate_workspace(limited, **coarse)
        assert (here.reason == 3).any() and here.mask.any() and here.grid.n_chunks > 4
        _same(here, evaluate_workspace(limited, client=client, **coarse))
    _same(mem, WorkspaceResult.load(out))


def test_bad_scheduler(cdsmg_b):
    for s in ("local:0", "local:x", "udp://x"):
        with pytest.raises(InputError, match="scheduler"):
            evaluate_workspace(cdsmg_b, step=0.5, scheduler=s)


def _interrupt_after(monkeypatch, n_chunks):
    from cablekit.workspace import store as store_mod

    real_write = store_mod.ChunkStore.write
    calls = {"n": 0}

    def failing_write(self, k, arrays):
        if calls["n"] == n_chunks:
            raise KeyboardInterrupt
        calls["n"] += 1
        real_write(self, k, arrays)

    monkeypatch.setattr(store_mod.ChunkStore, "write", failing_write)


def test_resume_with_other_fields_is_refused(cdsmg_b, tmp_path, monkeypatch):
    """The stored fields belong to the fingerprint: a resumed run with other fields would
    leave the first run's chunks without them (or the new chunks with NaN)."""
    out = tmp_path / "b.zarr"
    _interrupt_after(monkeypatch, 2)
    with pytest.raises(KeyboardInterrupt):
        evaluate_workspace(cdsmg_b, store=out, condition_number=True, **OPTS)
    monkeypatch.undo()
    for kw in ({"margins": False, "condition_number": True}, {}):
        with pytest.raises(InputError, match="other settings"):
            evaluate_workspace(cdsmg_b, store=out, resume=True, **kw, **OPTS)
    res = evaluate_workspace(cdsmg_b, store=out, resume=True, condition_number=True, **OPTS)
    assert np.isfinite(res.condition_number).all() and np.isfinite(res.margin[res.mask]).all()
    _same(res, WorkspaceResult.load(out))
    _same(res, evaluate_workspace(cdsmg_b, condition_number=True, **OPTS))


def test_resume_of_a_complete_store_computes_nothing(cdsmg_b, tmp_path, monkeypatch):
    out = tmp_path / "b.zarr"
    first = evaluate_workspace(cdsmg_b, store=out, **OPTS)
    computed = []
    real_task = backends._chunk_task

    def counting(job, grid, k):
        computed.append(k)
        return real_task(job, grid, k)

    monkeypatch.setattr(backends, "_chunk_task", counting)
    again = evaluate_workspace(cdsmg_b, store=out, resume=True, **OPTS)
    assert computed == [] and out.is_dir() and not partial_path(out).exists()
    _same(first, again)
    _same(first, WorkspaceResult.load(out))
    # Other settings: resuming does not replace the store, --force does (computed afresh,
    # and the store replaced when whole).
    with pytest.raises(OutputPathError, match="for other settings.*--force"):
        evaluate_workspace(cdsmg_b, store=out, resume=True, gamma=[-2, 2], **OPTS)
    assert computed == []
    other = evaluate_workspace(cdsmg_b, store=out, resume=True, force=True, gamma=[-2, 2], **OPTS)
    assert len(computed) == first.grid.n_chunks
    assert other.feasible_count < first.feasible_count
    _same(other, WorkspaceResult.load(out))

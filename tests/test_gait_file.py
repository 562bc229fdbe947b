"""Gait files: saved and loaded without pickle, validated, refused when broken."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from ernie_rws.errors import GaitFileError
from ernie_rws.result import load_gait, save_gait


def test_gait_file_round_trip(wheel_gait, tmp_path):
    """Every array, name, figure and the URDF survive save and load."""
    path = save_gait(wheel_gait, tmp_path / "g.npz")
    r = load_gait(path)
    for k in ("t", "q", "v", "u", "lam"):
        assert np.array_equal(getattr(r, k), getattr(wheel_gait, k))
    assert r.coordinate_names == wheel_gait.coordinate_names
    assert r.actuator_names == wheel_gait.actuator_names
    assert r.contact_names == wheel_gait.contact_names
    assert r.config == wheel_gait.config
    assert r.urdf == wheel_gait.urdf
    assert r.summary() == wheel_gait.summary()
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["metadata"]))
    assert meta["coordinate_names"][:3] == ["x_h", "z_h", "pitch"]
    assert meta["solver"]["status"] == wheel_gait.status


def _rewrite(path, out, **changes):
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays.update(changes)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    np.savez(out, **arrays)
    return out


def test_broken_gait_files_are_refused(wheel_gait_file, tmp_path):
    """Wrong shapes, missing arrays, NaN, bad metadata and non-zip files raise GaitFileError."""
    q = np.load(wheel_gait_file)["q"]
    cases = {
        "shape": dict(q=q[:, :-1]),
        "missing": dict(lam=None),
        "nan": dict(v=np.full_like(q, np.nan)),
        "meta": dict(metadata=np.array("{not json")),
    }
    for name, change in cases.items():
        with pytest.raises(GaitFileError):
            load_gait(_rewrite(wheel_gait_file, tmp_path / f"{name}.npz", **change))
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file")
    with pytest.raises(GaitFileError, match="not a readable gait file"):
        load_gait(junk)
    with pytest.raises(GaitFileError, match="no such file"):
        load_gait(tmp_path / "absent.npz")


def test_pickled_arrays_are_not_loaded(wheel_gait_file, tmp_path):
    """An object array (which would need pickle) is refused, never unpickled."""
    out = _rewrite(wheel_gait_file, tmp_path / "pickled.npz", t=np.array([object()] * 3, dtype=object))
    with zipfile.ZipFile(out) as zf:
        assert "t.npy" in zf.namelist()
    with pytest.raises(GaitFileError):
        load_gait(out)

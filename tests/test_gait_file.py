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
    with pytest.raises(GaitFileError, match=r"not a gait file \(\.npz.*not a zip archive") as err:
        load_gait(junk)
    assert "allow_pickle" not in str(err.value)  # numpy's hint reads like advice to unpickle it
    with pytest.raises(GaitFileError, match="no such file"):
        load_gait(tmp_path / "absent.npz")


def test_pickled_arrays_are_not_loaded(wheel_gait_file, tmp_path):
    """An object array (which would need pickle) is refused, never unpickled."""
    out = _rewrite(wheel_gait_file, tmp_path / "pickled.npz", t=np.array([object()] * 3, dtype=object))
    with zipfile.ZipFile(out) as zf:
        assert "t.npy" in zf.namelist()
    with pytest.raises(GaitFileError, match="not a gait file") as err:
        load_gait(out)
    assert "allow_pickle" not in str(err.value)


def test_summary_holds_plain_python_numbers(wheel_gait):
    """The summary (also the CLI's JSON) holds plain floats, ints, bools and strings, never numpy scalars."""
    def plain(value):
        if isinstance(value, dict):
            return all(plain(v) for v in value.values())
        return type(value) in (float, int, bool, str) or value is None

    summary = wheel_gait.summary()
    assert all(plain(v) for v in summary.values()), {k: type(v) for k, v in summary.items()}
    assert "np.float64" not in repr(summary)
    text = str(wheel_gait)
    assert text.startswith("OPTIMAL") and f"{wheel_gait.cost_of_transport:.5f}" in text


def test_both_rate_rules_are_saved_and_loaded(wheel_gait_file):
    """E under the trapezoid and the backward-Euler rates survives the gait file, and the configured rule's is E."""
    r = load_gait(wheel_gait_file)
    assert set(r.energy_by_rule) == {"trapezoid", "backward-euler"}
    assert r.energy_by_rule[r.config.rate_rule] == pytest.approx(r.energy, rel=1e-12)
    s = r.summary()
    assert s["cost_of_transport_backward_euler"] == pytest.approx(r.cost_of_transport_by_rule()["backward-euler"], rel=1e-12)
    assert r.duals is not None and len(r.duals[1]) > 0  # IPOPT's multipliers, for warm starts from the file

"""scripts/same-bits' comparison, on two small stores made here: what it must call the same, and what not."""
import pathlib
from importlib.machinery import SourceFileLoader
from importlib.util import module_from_spec, spec_from_loader

import h5py
import numpy as np

_loader = SourceFileLoader("same_bits", str(pathlib.Path(__file__).parents[1] / "scripts" / "same-bits"))
same_bits = module_from_spec(spec_from_loader("same_bits", _loader))
_loader.exec_module(same_bits)


def store(root, positions, wall_seconds, energy):
    (root / "jobs").mkdir(parents=True)
    with h5py.File(root / "jobs" / "0123456789abcdef.h5", "w") as f:
        f.attrs["kind"] = "packing"
        f["packing/positions"] = positions
        f.create_group("cost").attrs["wall_seconds"] = wall_seconds
        f.create_group("results").attrs["energy"] = energy
    return root


def test_a_job_that_differs_only_in_how_it_ran_is_the_same(tmp_path):
    x = np.linspace(0.0, 1.0, 12).reshape(4, 3)
    a = store(tmp_path / "a", x, 1.0, 0.5)
    b = store(tmp_path / "b", x.copy(), 7.0, 0.5)
    assert same_bits.compare(a, b) == 0


def test_one_ulp_in_a_dataset_or_a_result_differs(tmp_path, capsys):
    x = np.linspace(0.0, 1.0, 12).reshape(4, 3)
    y = x.copy()
    y[2, 1] = np.nextafter(y[2, 1], 2.0)
    assert same_bits.compare(store(tmp_path / "a", x, 1.0, 0.5), store(tmp_path / "b", y, 1.0, 0.5)) == 1
    assert "differs first at packing/positions" in capsys.readouterr().out
    energy = np.nextafter(0.5, 1.0)
    assert same_bits.compare(store(tmp_path / "c", x, 1.0, 0.5), store(tmp_path / "d", x, 1.0, energy)) == 1
    assert "results@energy" in capsys.readouterr().out


def test_a_job_missing_from_either_store_differs(tmp_path):
    x = np.zeros((2, 3))
    a = store(tmp_path / "a", x, 1.0, 0.5)
    (tmp_path / "b" / "jobs").mkdir(parents=True)
    assert same_bits.compare(a, tmp_path / "b") == 1
    assert same_bits.compare(tmp_path / "b", a) == 1


def headed(state: bytes, written_by: bytes, run_format: int = 1) -> bytes:
    """A kept state as rodpack_campaign::kept writes it."""
    what = b"state"
    return (same_bits.MAGIC + len(what).to_bytes(8, "little") + what + (1).to_bytes(4, "little")
            + run_format.to_bytes(4, "little") + len(written_by).to_bytes(8, "little") + written_by + state)


def with_state(root, state: bytes):
    (root / "jobs").mkdir(parents=True)
    with h5py.File(root / "jobs" / "0123456789abcdef.h5", "w") as f:
        f.attrs["kind"] = "packing"
        f["checkpoint/state"] = np.frombuffer(state, dtype=np.uint8)
    return root


def test_kept_states_compare_without_the_build_that_wrote_them(tmp_path, capsys):
    raw = bytes(range(40))
    old, new = with_state(tmp_path / "a", raw), with_state(tmp_path / "b", headed(raw, b"rodpack 0.1.0 (commit abc1234)"))
    assert same_bits.compare(old, new) == 0, "a headerless state and the same state headed"
    other = with_state(tmp_path / "c", headed(raw, b"rodpack 0.1.0 (commit 9999999)"))
    assert same_bits.compare(new, other) == 0, "two builds, the same state"
    changed = bytearray(raw)
    changed[7] ^= 1
    assert same_bits.compare(new, with_state(tmp_path / "d", headed(bytes(changed), b"x"))) == 1
    assert same_bits.compare(new, with_state(tmp_path / "e", headed(raw, b"x", run_format=2))) == 1
    assert "checkpoint/state#formats" in capsys.readouterr().out

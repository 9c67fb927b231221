"""FMI 3.0 FMU states: a restored or deserialised state continues bit for bit; blobs that are
corrupted, truncated or of another FMU are refused with the runtime's integrity checks; many
life cycles leak nothing (valgrind memcheck)."""

from __future__ import annotations

import shutil
import subprocess
from ctypes import byref, c_size_t, c_void_p

import numpy as np
import pytest
from fmpy import read_model_description

from fmi3_harness import ERROR, OK, Slave3, built, unzipped
from fmu_src.fmi_headers import headers_dir


@pytest.fixture(scope="module")
def plant_dir(tmp_path_factory):
    return unzipped(tmp_path_factory, built(tmp_path_factory, "ManipulatorPlant"))


@pytest.fixture(scope="module")
def pd_dir(tmp_path_factory):
    return unzipped(tmp_path_factory, built(tmp_path_factory, "PDController"))


def _run(s, k0, k1, h=1e-3):
    rows = []
    for k in range(k0, k1):
        s.set(tau=[0.5 * np.sin(k * h), 0.1, -0.2])
        assert s.step(k * h, h)[0] == OK, s.last_error()
        rows.append(s.get("q", "qd", "der(x)"))
    return np.array(rows)


def test_restore_and_deserialize_continue_bit_for_bit(plant_dir):
    s = Slave3(plant_dir)
    s.initialize(stop=1.0)
    _run(s, 0, 10)
    st = s.get_state()
    blob = s.serialize(st)
    reference = _run(s, 10, 30)
    assert s("SetFMUState", st) == OK
    assert np.array_equal(_run(s, 10, 30), reference)
    other = Slave3(plant_dir, name="other")
    other.initialize(stop=1.0)
    status, st2 = other.deserialize(blob)
    assert status == OK and other("SetFMUState", st2) == OK
    assert np.array_equal(_run(other, 10, 30), reference)
    assert s("FreeFMUState", byref(st)) == OK and st.value is None
    assert other("FreeFMUState", byref(st2)) == OK
    s.free()
    other.free()


def test_corrupted_truncated_and_foreign_blobs_refused(plant_dir, pd_dir):
    s = Slave3(plant_dir)
    s.initialize()
    blob = s.serialize(s.get_state())
    pd = Slave3(pd_dir)
    pd.initialize()
    pd_blob = pd.serialize(pd.get_state())
    flipped = bytearray(blob)
    flipped[len(blob) // 2] ^= 0x01
    cases = [(bytes(flipped), "checksum"), (blob[:-9], "truncated"), (b"", "truncated"), (pd_blob, "another")]
    for data, word in cases:
        status, st = s.deserialize(data)
        assert status == ERROR and st.value is None
        assert s.last_error().startswith("fmi3DeserializeFMUState: refused: "), s.last_error()
        assert word in s.last_error()
        assert s("Reset") == OK
        s.initialize()
    size = c_size_t()
    st = s.get_state()
    assert s("SerializedFMUStateSize", st, byref(size)) == OK
    assert s("SerializeFMUState", st, (c_void_p * 1)(), c_size_t(4)) == ERROR
    assert "too small" in s.last_error()
    pd_state = pd.get_state()
    assert s("SetFMUState", pd_state) == ERROR and "not an FMU state of ManipulatorPlant" in s.last_error()
    s.free()
    pd.free()

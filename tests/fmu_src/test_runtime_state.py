"""FMU state: get/set/free, serialisation round trips bit for bit, bad blobs refused."""

from __future__ import annotations

import numpy as np
import pytest

from runtime_harness import ERROR, OK, Slave, status

H = 1e-2
NAMES = ("x[1]", "x[2]", "pos", "force", "energy", "u", "c")


def steps(slave, k0: int, k1: int) -> np.ndarray:
    rows = []
    for k in range(k0, k1):
        slave.set(u=np.sin(0.3 * k))
        slave.fmu.doStep(k * H, H)
        rows.append(slave.get(*NAMES))
    return np.array(rows)


@pytest.fixture
def slave(toy_dir):
    s = Slave(toy_dir, name="stateful")
    s.initialize()
    yield s
    s.free()


def test_get_set_state_reproduces_continuation_bit_for_bit(slave):
    steps(slave, 0, 10)
    state = slave.fmu.getFMUstate()
    first = steps(slave, 10, 30)
    slave.set(c=3.0)  # disturb: a tunable parameter and the state move on
    steps(slave, 30, 35)
    slave.fmu.setFMUstate(state)
    assert slave.time() == 10 * H
    second = steps(slave, 10, 30)
    np.testing.assert_array_equal(first, second)
    slave.fmu.freeFMUstate(state)


def test_get_state_overwrites_a_given_state(slave):
    state = slave.fmu.getFMUstate()
    steps(slave, 0, 5)
    slave.fmu.fmi2GetFMUstate(slave.fmu.component, __import__("ctypes").byref(state))
    expected = slave.get(*NAMES)
    steps(slave, 5, 8)
    slave.fmu.setFMUstate(state)
    np.testing.assert_array_equal(slave.get(*NAMES), expected)
    slave.fmu.freeFMUstate(state)


def test_serialized_state_restores_in_another_instance(slave, toy_dir):
    steps(slave, 0, 7)
    state = slave.fmu.getFMUstate()
    blob = slave.serialize(state)
    slave.fmu.freeFMUstate(state)
    first = steps(slave, 7, 20)

    other = Slave(toy_dir, name="restored")
    restored = other.deserialize(blob)
    other.fmu.setFMUstate(restored)  # from Instantiated straight into StepComplete at t = 7 H
    other.fmu.freeFMUstate(restored)
    assert other.time() == 7 * H
    second = steps(other, 7, 20)
    other.free()
    np.testing.assert_array_equal(first, second)


def test_blob_is_deterministic_and_tagged(slave):
    state = slave.fmu.getFMUstate()
    a, b = slave.serialize(state), slave.serialize(state)
    slave.fmu.freeFMUstate(state)
    assert a == b and a.startswith(b"ARNNFMUS")
    assert int.from_bytes(a[12:16], "little") == len(a)


def refused(slave, blob: bytes) -> str:
    assert status(slave.deserialize, blob) == ERROR
    return slave.last_error()


def test_every_corrupted_byte_is_refused(slave, toy_dir):
    steps(slave, 0, 3)
    state = slave.fmu.getFMUstate()
    blob = slave.serialize(state)
    slave.fmu.freeFMUstate(state)
    probe = Slave(toy_dir, name="probe")
    for i in range(len(blob)):
        corrupted = bytearray(blob)
        corrupted[i] ^= 0x10
        assert "refused" in refused(probe, bytes(corrupted)), i
        probe.fmu.reset()  # the refusal put the probe into the Error state
    probe.free()


@pytest.mark.parametrize("cut", [0, 1, 8, 16, 100, -9, -1])
def test_truncated_blob_is_refused(slave, toy_dir, cut):
    state = slave.fmu.getFMUstate()
    blob = slave.serialize(state)
    slave.fmu.freeFMUstate(state)
    probe = Slave(toy_dir, name="probe")
    msg = refused(probe, blob[:cut] if cut >= 0 else blob[:len(blob) + cut])
    probe.free()
    assert "truncated" in msg or "shorter" in msg or "size" in msg


def test_padded_blob_is_refused(slave, toy_dir):
    state = slave.fmu.getFMUstate()
    blob = slave.serialize(state)
    slave.fmu.freeFMUstate(state)
    probe = Slave(toy_dir)
    assert "size" in refused(probe, blob + b"\0")
    probe.free()


def test_foreign_blob_is_refused(other_toy_dir, toy_dir):
    twin = Slave(other_toy_dir, name="twin")
    twin.initialize()
    state = twin.fmu.getFMUstate()
    blob = twin.serialize(state)
    twin.fmu.freeFMUstate(state)
    twin.free()
    probe = Slave(toy_dir, name="probe")
    msg = refused(probe, blob)
    probe.free()
    assert "another GUID" in msg


def test_random_bytes_are_refused(toy_dir, rng):
    probe = Slave(toy_dir)
    for n in (10, 200, 2000):
        msg = refused(probe, rng.integers(0, 256, n, dtype=np.uint8).tobytes())
        assert "format tag" in msg or "shorter" in msg
        probe.fmu.reset()
    probe.free()


def test_state_of_another_binary_is_refused(slave, other_toy_dir):
    twin = Slave(other_toy_dir, name="twin")
    twin.initialize()
    foreign = twin.fmu.getFMUstate()
    assert status(slave.fmu.setFMUstate, foreign) == ERROR
    assert "not an FMU state of ToyDuffing" in slave.last_error()
    twin.fmu.freeFMUstate(foreign)
    twin.free()


def test_serialize_into_too_small_buffer(slave):
    from ctypes import c_char

    state = slave.fmu.getFMUstate()
    buf = (c_char * 8)()
    assert status(slave.fmu.fmi2SerializeFMUstate, slave.fmu.component, state, buf, 8) == ERROR
    assert "too small" in slave.last_error()


def test_restore_after_a_discarded_step(slave):
    steps(slave, 0, 3)
    state = slave.fmu.getFMUstate()
    expected = steps(slave, 3, 6)
    slave.fmu.setFMUstate(state)
    slave.set(u=1e300)
    assert status(slave.fmu.doStep, 3 * H, 100.0) != OK  # StepFailed
    slave.fmu.setFMUstate(state)  # back to StepComplete at t = 3 H
    np.testing.assert_array_equal(steps(slave, 3, 6), expected)
    slave.fmu.freeFMUstate(state)


def test_free_null_state_is_fine(slave):
    from fmpy.fmi2 import fmi2FMUstate

    assert status(slave.fmu.freeFMUstate, fmi2FMUstate()) == OK

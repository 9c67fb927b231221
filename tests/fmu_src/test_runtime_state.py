"""FMU state for every API: get/set/free, serialisation round trips bit for bit, bad blobs
refused, and FMU states tracked per instance (a pointer that is not a live state of this
instance is never read: a new state with a warning for get, a refusal for set, free and
serialize)."""

from __future__ import annotations

from ctypes import byref, c_char, c_size_t, c_void_p

import numpy as np
import pytest

from harness import ERROR, OK, WARNING, Instance, status

H = 1e-2
NAMES = ("x[1]", "x[2]", "pos", "force", "energy", "u", "c")


def steps(slave, k0: int, k1: int) -> np.ndarray:
    rows = []
    for k in range(k0, k1):
        slave.set(u=np.sin(0.3 * k))
        assert slave.step(k * H, H) == OK
        rows.append(slave.get(*NAMES))
    return np.array(rows)


@pytest.fixture
def slave(make):
    s = make(name="stateful")
    s.initialize()
    return s


def _disturb(slave) -> None:
    """Move the instance on: a tunable parameter (in Event Mode for Model Exchange) and the state."""
    if slave.interface == "me":
        slave("EnterEventMode")
    slave.set(c=3.0)
    if slave.interface == "me":
        slave("EnterContinuousTimeMode")
    steps(slave, 30, 35)


def test_get_set_state_reproduces_continuation_bit_for_bit(slave):
    steps(slave, 0, 10)
    state = slave.get_state()
    first = steps(slave, 10, 30)
    _disturb(slave)
    slave.set_state(state)
    if slave.interface == "cs":
        assert slave.time() == 10 * H
    second = steps(slave, 10, 30)
    np.testing.assert_array_equal(first, second)
    slave.free_state(state)


def test_get_state_overwrites_a_given_state(slave):
    state = slave.get_state()
    steps(slave, 0, 5)
    slave.get_state(state)
    expected = slave.get(*NAMES)
    steps(slave, 5, 8)
    slave.set_state(state)
    np.testing.assert_array_equal(slave.get(*NAMES), expected)
    slave.free_state(state)


def test_serialized_state_restores_in_another_instance(slave, make):
    steps(slave, 0, 7)
    state = slave.get_state()
    blob = slave.serialize(state)
    slave.free_state(state)
    first = steps(slave, 7, 20)

    other = make(name="restored")
    restored = other.deserialize(blob)
    other.set_state(restored)  # from Instantiated straight into the running state at t = 7 H
    other.free_state(restored)
    if other.interface == "cs":
        assert other.time() == 7 * H
    second = steps(other, 7, 20)
    np.testing.assert_array_equal(first, second)


def test_blob_is_deterministic_and_tagged(slave):
    state = slave.get_state()
    a, b = slave.serialize(state), slave.serialize(state)
    slave.free_state(state)
    assert a == b and a.startswith(b"ARNNFMUS")
    assert int.from_bytes(a[12:16], "little") == len(a)


def refused(slave, blob: bytes) -> str:
    assert status(slave.deserialize, blob) == ERROR
    return slave.last_error()


def test_every_corrupted_byte_is_refused(slave, make):
    steps(slave, 0, 3)
    state = slave.get_state()
    blob = slave.serialize(state)
    slave.free_state(state)
    probe = make(name="probe")
    for i in range(len(blob)):
        corrupted = bytearray(blob)
        corrupted[i] ^= 0x10
        assert "refused" in refused(probe, bytes(corrupted)), i
        probe.reset()  # the refusal put the probe into the Error state


@pytest.mark.parametrize("cut", [0, 1, 8, 16, 100, -9, -1])
def test_truncated_blob_is_refused(slave, make, cut):
    state = slave.get_state()
    blob = slave.serialize(state)
    slave.free_state(state)
    msg = refused(make(name="probe"), blob[:cut] if cut >= 0 else blob[:len(blob) + cut])
    assert "truncated" in msg or "shorter" in msg or "size" in msg


def test_padded_blob_is_refused(slave, make):
    state = slave.get_state()
    blob = slave.serialize(state)
    slave.free_state(state)
    assert "size" in refused(make(), blob + b"\0")


def test_blob_of_the_other_interface_is_refused(toy_dirs, api):
    """A Co-Simulation blob in a Model Exchange instance (and the other way round): the machine
    states differ, so it is refused."""
    version, interface = api
    other = "me" if interface == "cs" else "cs"
    a = Instance(toy_dirs[version], version, other)
    a.initialize()
    state = a.get_state()
    blob = a.serialize(state)
    a.free_state(state)
    a.free()
    b = Instance(toy_dirs[version], version, interface)
    assert "other interface" in refused(b, blob)
    b.free()


def test_foreign_blob_is_refused(other_toy_dirs, toy_dirs, api):
    twin = Instance(other_toy_dirs[api[0]], *api, name="twin")
    twin.initialize()
    state = twin.get_state()
    blob = twin.serialize(state)
    twin.free_state(state)
    twin.free()
    probe = Instance(toy_dirs[api[0]], *api, name="probe")
    msg = refused(probe, blob)
    probe.free()
    assert "another GUID" in msg


def test_random_bytes_are_refused(make, rng):
    probe = make()
    for n in (10, 200, 2000):
        msg = refused(probe, rng.integers(0, 256, n, dtype=np.uint8).tobytes())
        assert "format tag" in msg or "shorter" in msg
        probe.reset()


def test_state_of_another_binary_is_refused(slave, other_toy_dirs):
    twin = Instance(other_toy_dirs[slave.version], slave.version, slave.interface, name="twin")
    twin.initialize()
    foreign = twin.get_state()
    assert slave("SetFMUstate", foreign) == ERROR
    assert "not an FMU state of ToyDuffing" in slave.last_error()
    twin.free_state(foreign)
    twin.free()


def test_state_of_another_instance_is_refused(slave, make):
    """FMU states are tracked per instance: another instance's (of the same binary) is not one."""
    other = make(name="other")
    other.initialize()
    theirs = other.get_state()
    assert slave("SetFMUstate", theirs) == ERROR
    assert 'instance "stateful"' in slave.last_error()
    assert slave.reset() == OK
    assert slave("FreeFMUstate", byref(theirs)) == ERROR
    other.free_state(theirs)


def test_an_uninitialised_pointer_gets_a_new_state_with_a_warning(make):
    """An importer (FMI4j) passes an uninitialised, non-NULL *FMUstate to get: the runtime does not
    read it, allocates a new state in its place and returns a warning (logged with loggingOn, the
    category logStatusWarning); the round trip works."""
    slave = make(logging_on=True)
    slave.initialize()
    steps(slave, 0, 4)
    garbage = c_void_p(0xDEADBEEF)
    assert slave("GetFMUstate", byref(garbage)) == WARNING
    assert garbage.value != 0xDEADBEEF
    warnings = [m for m in slave.messages if m[1] == WARNING]
    assert warnings and "is not an FMU state of this instance" in warnings[-1][3]
    expected = steps(slave, 4, 9)
    slave.set_state(garbage)
    np.testing.assert_array_equal(steps(slave, 4, 9), expected)
    assert slave.serialize(garbage).startswith(b"ARNNFMUS")
    slave.free_state(garbage)
    assert garbage.value is None


def test_a_freed_state_is_no_longer_one(slave):
    state = slave.get_state()
    kept = c_void_p(state.value)
    slave.free_state(state)
    assert slave("SetFMUstate", kept) == ERROR
    assert "already freed" in slave.last_error()


def test_freeing_the_instance_frees_its_states(make):
    """States left to the instance are released with it (the valgrind leak test counts)."""
    s = make()
    s.initialize()
    for _ in range(3):
        s.get_state()
    s.free()  # no leak: memcheck's lifecycle test covers it


def test_serialize_into_too_small_buffer(slave):
    state = slave.get_state()
    buf = (c_char * 8)()
    assert slave("SerializeFMUstate", state, buf, c_size_t(8)) == ERROR
    assert "too small" in slave.last_error()


def test_restore_after_a_discarded_step(make_cs):
    s = make_cs(name="stateful")
    s.initialize()
    steps(s, 0, 3)
    state = s.get_state()
    expected = steps(s, 3, 6)
    s.set_state(state)
    s.set(u=1e300)
    assert s.step(3 * H, 100.0) != OK  # StepFailed
    s.set_state(state)  # back to the running state at t = 3 H
    np.testing.assert_array_equal(steps(s, 3, 6), expected)
    s.free_state(state)


def test_free_null_state_is_fine(slave):
    state = c_void_p()
    assert slave("FreeFMUstate", byref(state)) == OK


def test_null_state_argument_refused(slave):
    assert slave("GetFMUstate", None) == ERROR
    assert "argument FMUstate is NULL" in slave.last_error() or "argument FMUState is NULL" in slave.last_error()

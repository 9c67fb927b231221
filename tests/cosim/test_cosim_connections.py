"""Connection checking on fake model descriptions: every bad configuration refused with its message."""

from __future__ import annotations

import pytest

from cosim.master.connections import Connection, check_connections, connect_vectors, step_order
from cosim.errors import ConnectionConfigError
from tests.cosim.cosim_fakes import description, plant_and_controller

N = 2


def good():
    return connect_vectors("plant", "controller", ("q", "qd"), N) + connect_vectors("controller", "plant", ("tau",), N)


def replace(conns, old: str, new: str | None):
    out = [c for c in conns if str(c) != old]
    assert len(out) == len(conns) - 1, f"{old} not in the list"
    return out + ([Connection.parse(new)] if new else [])


def test_good_configuration_resolves_value_references():
    mds = plant_and_controller(N)
    resolved = check_connections(mds, good())
    assert len(resolved) == 3 * N
    vr = {v.name: v.valueReference for v in mds["controller"].modelVariables}
    first = resolved[0]
    assert str(first.connection) == "plant.q[1] -> controller.q[1]"
    assert first.dst_vr == vr["q[1]"]


def test_parse_round_trip_and_bad_text():
    c = Connection.parse("  plant.q[1]->controller.q[1] ")
    assert (c.src, c.src_var, c.dst, c.dst_var) == ("plant", "q[1]", "controller", "q[1]")
    with pytest.raises(ConnectionConfigError, match="must read"):
        Connection.parse("plant.q[1] controller.q[1]")
    with pytest.raises(ConnectionConfigError, match="'instance.variable'"):
        Connection.parse("q1 -> controller.q[1]")


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("plant.q[1] -> controller.q[1]", "plnt.q[1] -> controller.q[1]",
         r"unknown FMU instance 'plnt'; did you mean 'plant'"),
        ("plant.q[1] -> controller.q[1]", "plant.q1 -> controller.q[1]",
         r"unknown variable of plant 'q1'; did you mean 'q\[1\]'"),
        ("controller.tau[2] -> plant.tau[2]", "controller.tau[2] -> plant.torque[2]",
         r"unknown variable of plant 'torque\[2\]'"),
        ("plant.q[1] -> controller.q[1]", "plant.tau[1] -> controller.q[1]",
         r"source plant.tau\[1\] has causality 'input'; only an output"),
        ("plant.q[1] -> controller.q[1]", "plant.energy -> controller.q[1]",
         r"source plant.energy has causality 'local'"),
        ("controller.tau[1] -> plant.tau[1]", "controller.tau[1] -> plant.m",
         r"destination plant.m has causality 'parameter'; only an input"),
        ("plant.q[1] -> controller.q[1]", "plant.mode -> controller.q[1]",
         r"type mismatch, plant.mode is Integer but controller.q\[1\] is Real"),
        ("plant.q[1] -> controller.q[1]", "plant.qd[1] -> controller.q[1]",
         r"unit mismatch, plant.qd\[1\] is in 'rad/s' but controller.q\[1\] expects 'rad'"),
        ("plant.q[1] -> controller.q[1]", None,
         r"input controller.q\[1\] is not connected"),
        ("controller.tau[1] -> plant.tau[1]", None,
         r"input plant.tau\[1\] is not connected"),
    ],
)
def test_bad_configuration_refused_with_its_message(old, new, message):
    with pytest.raises(ConnectionConfigError, match=message):
        check_connections(plant_and_controller(N), replace(good(), old, new))


def test_input_connected_twice_names_both_connections():
    conns = good() + [Connection.parse("plant.q[2] -> controller.q[1]")]
    with pytest.raises(ConnectionConfigError,
                       match=r"input controller.q\[1\] is connected twice: by 'plant.q\[1\] -> controller.q\[1\]' "
                             r"and by 'plant.q\[2\] -> controller.q\[1\]'"):
        check_connections(plant_and_controller(N), conns)


def test_non_real_connections_are_refused():
    mds = plant_and_controller(N)
    mds["controller"] = description(
        [(v.name, v.causality, v.type, v.unit) for v in mds["controller"].modelVariables]
        + [("mode", "input", "Integer", "")]
    )
    with pytest.raises(ConnectionConfigError, match="Integer connections are not supported"):
        check_connections(mds, good() + [Connection.parse("plant.mode -> controller.mode")])


def test_step_order_puts_the_feedthrough_controller_after_the_plant():
    mds = plant_and_controller(N)
    # declared controller first: the order must still be plant, then controller
    mds = {"controller": mds["controller"], "plant": mds["plant"]}
    assert step_order(mds, good()) == (["plant", "controller"], True)


def test_step_order_keeps_declared_order_on_an_algebraic_loop():
    mds = plant_and_controller(N)
    plant = mds["plant"]
    for u in plant.outputs:  # make the plant's outputs depend on tau: feedthrough both ways
        u.dependencies = None
    mds = {"controller": mds["controller"], "plant": plant}
    assert step_order(mds, good()) == (["controller", "plant"], False)

"""Small URDF texts for the reader's tests: a two-link arm and pieces to break it with."""

from __future__ import annotations

from pathlib import Path


def inertial(mass: float = 1.0, xyz: str = "0 0 -0.2", ixx: float = 0.02, iyy: float = 0.02,
             izz: float = 0.001, ixy: float = 0.0, rpy: str = "0 0 0") -> str:
    return (f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>')


def link(name: str, body: str = "") -> str:
    return f'<link name="{name}">{body}</link>'


def joint(name: str, parent: str, child: str, kind: str = "revolute", xyz: str = "0 0 0",
          rpy: str = "0 0 0", axis: str = "0 1 0", extra: str = "",
          limit: str = '<limit lower="-3" upper="3" velocity="2" effort="50"/>') -> str:
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{limit if kind != "fixed" else ""}{extra}</joint>')


def robot(*parts: str, name: str = "sample") -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(parts) + "\n</robot>\n"


def two_link(*extra: str, link2: str | None = None, joint2: str | None = None) -> str:
    """A two-link arm: base, a revolute shoulder about y, a 0.4 m upper link, an elbow, a tip."""
    return robot(
        link("base", inertial(5.0, "0 0 0", 0.1, 0.1, 0.1)),
        link("upper", inertial(2.0, "0 0 -0.2", 0.03, 0.03, 0.002)),
        link2 if link2 is not None else link("lower", inertial(1.0, "0 0 -0.15", 0.01, 0.01, 0.001)),
        link("tip"),
        joint("shoulder", "base", "upper", xyz="0 0 1"),
        joint2 if joint2 is not None else joint("elbow", "upper", "lower", xyz="0 0 -0.4",
                                                extra='<dynamics damping="0.1" friction="0.5"/>'),
        joint("tip_fixed", "lower", "tip", "fixed", xyz="0 0 -0.3"),
        *extra,
    )


def write(tmp_path: Path, text: str, name: str = "arm.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path

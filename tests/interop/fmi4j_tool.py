"""Run FMI4j (Maven Central ``info.laht.fmi4j:fmi-import``, a JVM FMI importer written in
Kotlin on JNI) on one FMI 2.0 FMU, or say why it cannot run here.

FMI4j is independent of FMPy and of this project's master: its own JNI bindings of the FMI 2.0
functions (``libfmi4j-import.so``, shipped in the jar), its own model-description reader (JAXB)
and its own instance life cycle.  ``java/Fmi4jDriver.java`` drives it: one FMU alone, inputs held
at their start values, Real outputs read after each step, and an FMU-state round trip (get,
serialize, set back, deserialize); its docstring says exactly what it calls.

Installed by ``.ci/run``, which resolves ``java/pom.xml`` once with Maven and writes the class
path of the jars (FMI4j 0.38.0 and its dependencies, in ``~/.m2``) to :data:`CLASSPATH`::

    mvn -q -B -f tests/interop/java/pom.xml dependency:build-classpath -Dmdep.outputFile=<CLASSPATH>

The test compiles the driver with ``javac`` (JDK 17) at run time, offline.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from interop_tools import ToolUnavailable

HERE = Path(__file__).resolve().parent
#: The driver and the Maven description of its class path.
DRIVER, POM = HERE / "java" / "Fmi4jDriver.java", HERE / "java" / "pom.xml"
#: Where ``.ci/run`` writes the class path; override the root with ``ARNN_COSIM_TOOLS``.
TOOLS_ROOT = Path(os.environ.get("ARNN_COSIM_TOOLS", Path.home() / ".cache" / "arnn-cosim" / "tools"))
CLASSPATH = TOOLS_ROOT / "fmi4j" / "classpath"
INSTALL = (f"mvn -q -B -f {POM} dependency:build-classpath -Dmdep.outputFile={CLASSPATH} "
           "(Maven and a JDK >= 11: apt-get install maven openjdk-17-jdk-headless); .ci/run does this")


def driver_classes(out: Path) -> tuple[str, Path]:
    """Compile the driver into ``out``; ``(class path, java executable)``.

    Raises
    ------
    ToolUnavailable
        No JDK, or the class path was never resolved (:data:`INSTALL` says how), or a jar in it
        is gone.
    """
    java, javac = shutil.which("java"), shutil.which("javac")
    if java is None or javac is None:
        raise ToolUnavailable(f"no JDK (java and javac on PATH): {INSTALL}")
    if not CLASSPATH.is_file():
        raise ToolUnavailable(f"FMI4j's class path {CLASSPATH} is missing: {INSTALL}")
    jars = CLASSPATH.read_text().strip().split(os.pathsep)
    missing = [j for j in jars if not Path(j).is_file()]
    if not jars or missing:
        raise ToolUnavailable(f"jars of FMI4j's class path are missing ({missing[:2]}): {INSTALL}")
    cp = os.pathsep.join(jars)
    out.mkdir(parents=True, exist_ok=True)
    done = subprocess.run([javac, "-d", str(out), "-cp", cp, str(DRIVER)], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"javac {DRIVER.name} failed:\n{done.stderr}")
    return os.pathsep.join([cp, str(out)]), Path(java)


def run_fmi4j(classes: tuple[str, Path], fmu: Path, h: float, n_steps: int,
              vrs: list[int]) -> dict[str, np.ndarray]:
    """The driver's samples: ``{"RUN": (n_steps + 1, len(vrs)), "STATE": ..., "BLOB": ...}``
    (the replays: the samples after steps ``n_steps // 2 + 1 .. n_steps``)."""
    cp, java = classes
    done = subprocess.run([str(java), "-cp", cp, "Fmi4jDriver", str(fmu), repr(h), str(n_steps),
                           ",".join(map(str, vrs))], capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        raise AssertionError(f"FMI4j on {fmu.name} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    rows: dict[str, list[tuple[int, list[float]]]] = {}
    for line in done.stdout.splitlines():
        tag, k, *values = line.split()
        rows.setdefault(tag, []).append((int(k), [float.fromhex(v) for v in values]))
    out = {}
    for tag, samples in rows.items():
        ks = [k for k, _ in samples]
        assert ks == list(range(ks[0], ks[0] + len(ks))), f"{tag}: samples out of order"
        out[tag] = np.array([v for _, v in samples])
    return out

"""Run an FMU's binaries through ``c/fmu_driver.c``: its ``binaries/linux64`` .so natively and its
``binaries/win64`` .dll under Wine, with the same script, and read back what they computed.

The driver is one C source built twice, with gcc and with Debian's mingw-w64; the FMI 2.0 headers
are those of the installed fmpy package (``fmpy/c-code``).  Wine runs in its own prefix (see
:func:`wine_env`); on Debian 12 ``/usr/bin/wine`` comes from the packages ``wine`` and ``wine64``.
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from win64_build import MINGW_CC

DRIVER_C = Path(__file__).parent / "c" / "fmu_driver.c"
LIBM_PROBE_C = Path(__file__).parent / "c" / "libm_probe.c"
WINE = "wine"
#: What to install when Wine is missing (Debian 12 package names).
WINE_INSTALL = "apt-get install wine wine64"
#: Seconds: creating a prefix takes a few seconds (4-7 s measured), a driver run well under one.
BOOT_TIMEOUT = 300
RUN_TIMEOUT = 120

#: Flags of both builds of the driver; mingw-w64's own C99 printf for %.17g (as the FMUs use).
DRIVER_CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror")
WIN64_DRIVER_FLAGS = ("-static-libgcc", "-D__USE_MINGW_ANSI_STDIO=1")


def fmi2_headers() -> Path:
    """The folder of the FMI 2.0 headers that the installed fmpy ships (``fmpy/c-code``)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def have_wine() -> bool:
    return all(shutil.which(tool) is not None for tool in (WINE, "wineserver", "wineboot"))


def build_twice(source: Path, out_dir: Path, libs: tuple[str, ...] = ()) -> tuple[Path, Path]:
    """Compile ``source`` natively (``<stem>``) and for win64 (``<stem>.exe``)."""
    native, exe = out_dir / source.stem, out_dir / f"{source.stem}.exe"
    include = ["-I", str(fmi2_headers())]
    for cmd in (["gcc", *DRIVER_CFLAGS, *include, str(source), "-o", str(native), *libs],
                [MINGW_CC, *DRIVER_CFLAGS, *WIN64_DRIVER_FLAGS, *include, str(source), "-o", str(exe)]):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=RUN_TIMEOUT)
        assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}"
    return native, exe


def build_driver(out_dir: Path) -> tuple[Path, Path]:
    """:data:`DRIVER_C` built natively (``fmu_driver``) and for win64 (``fmu_driver.exe``)."""
    return build_twice(DRIVER_C, out_dir, ("-ldl",))


def wine_env(prefix: Path) -> dict[str, str]:
    """The environment of every Wine call: an own prefix, no debug output, and Mono and Gecko
    disabled (``mscoree``, ``mshtml``), so Wine never offers to download them; no display."""
    env = dict(os.environ, WINEPREFIX=str(prefix), WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
    env.pop("DISPLAY", None)
    return env


def boot_wine(prefix: Path) -> dict[str, str]:
    """Create the prefix and keep its wineserver running (``-p``) until :func:`stop_wine`, so each
    driver run does not pay the server's start."""
    prefix.mkdir(parents=True, exist_ok=True)
    env = wine_env(prefix)
    returncode, out, err = run(["wineserver", "-p"], env=env, timeout=BOOT_TIMEOUT)
    assert returncode == 0, f"wineserver -p failed (exit {returncode}):\n{out}{err}"
    try:
        returncode, out, err = run(["wineboot", "-i"], env=env, timeout=BOOT_TIMEOUT)
        assert returncode == 0, f"wineboot -i failed (exit {returncode}):\n{out}{err}"
    except BaseException:
        stop_wine(env)
        raise
    return env


def stop_wine(env: dict[str, str]) -> None:
    """Stop the wineserver of this prefix (and only it)."""
    run(["wineserver", "-k"], env=env, timeout=60)


def run(command: list[str], stdin: str = "", env: dict[str, str] | None = None,
        timeout: float = RUN_TIMEOUT) -> tuple[int, str, str]:
    """Run ``command`` with ``stdin``; its exit status, stdout and stderr.  The output goes through
    files, not pipes: Wine's background processes (services.exe, ...) inherit the first caller's
    output and would hold a pipe open, so reading it to the end would wait for them."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        proc = subprocess.run(command, input=stdin.encode(), stdout=out, stderr=err, env=env,
                              timeout=timeout)
        out.seek(0)
        err.seek(0)
        return proc.returncode, out.read().decode(), err.read().decode()


def windows_path(path: Path) -> str:
    """``path`` as Wine sees it: every new prefix maps drive ``Z:`` to ``/``."""
    return "Z:" + str(path.resolve()).replace("/", "\\")


def bits(x: float) -> str:
    """The 16 hex digits of a double's IEEE 754 bits, the driver's notation for a real."""
    return f"{struct.unpack('<Q', struct.pack('<d', x))[0]:016x}"


def script(parameters: dict[int, float], get: list[int], h: float,
           input_vrs: list[int], inputs: np.ndarray) -> str:
    """The driver's script: the parameters, initialisation, then for each row of ``inputs`` (one
    per step) set the inputs and take one step of ``h``, printing ``get`` after each."""
    lines = [f"set {vr} {bits(x)}" for vr, x in parameters.items()]
    lines += ["get " + " ".join(map(str, get)), "init"]
    for row in inputs:
        lines += [f"set {vr} {bits(float(x))}" for vr, x in zip(input_vrs, row)]
        lines.append(f"step {bits(h)} 1")
    return "\n".join(lines) + "\n"


class DriverFailed(AssertionError):
    """The driver exited non-zero; ``returncode`` and ``stderr`` say why, ``stdout`` holds the rows
    printed before."""

    def __init__(self, returncode: int, stdout: str, stderr: str):
        super().__init__(f"fmu_driver exited with {returncode}:\n{stderr}")
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def run_driver(command: list[str], binary: str, guid: str, resource_uri: str, text: str,
               env: dict[str, str] | None = None) -> np.ndarray:
    """Run the driver (``command`` is ``[fmu_driver]`` or ``["wine", fmu_driver.exe]``) and return
    its rows (time, then the ``get`` values) as an array; :class:`DriverFailed` if it fails."""
    returncode, out, err = run([*command, binary, guid, resource_uri], text, env)
    if returncode != 0:
        raise DriverFailed(returncode, out, err)
    return np.array([[float(x) for x in line.split()] for line in out.splitlines()])

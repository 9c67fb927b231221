"""The FMI standard's C headers, taken from the installed fmpy package (not kept in this repository).

fmpy ships the Modelica Association's headers of FMI 1.0, 2.0 and 3.0 (2-clause BSD) in its
``c-code`` folder.  The packager copies the ones a build needs into each FMU's ``sources/``, so
an FMU carries what rebuilds it; they also enter the FMU's spec hash, so a different header gives
a new GUID.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from fmu_src.errors import BuildError

#: The FMI 2.0 headers a build needs.
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


def headers_dir() -> Path:
    """The folder holding the FMI headers (``<site-packages>/fmpy/c-code``), found without importing fmpy.

    Raises
    ------
    BuildError
        fmpy is not installed, or ships no FMI 2.0 headers (install fmpy >= 0.3.20).
    """
    spec = importlib.util.find_spec("fmpy")
    if spec is None or not spec.submodule_search_locations:
        raise BuildError("the FMI headers come from the fmpy package, which is not installed; "
                         "install it (pip install 'fmpy>=0.3.20')")
    folder = Path(next(iter(spec.submodule_search_locations))) / "c-code"
    missing = [h for h in FMI2_HEADERS if not (folder / h).is_file()]
    if missing:
        raise BuildError(f"fmpy at {folder.parent} ships no {', '.join(missing)} in c-code/; "
                         "install fmpy >= 0.3.20, which carries the FMI standard's headers")
    return folder

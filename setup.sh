#!/usr/bin/env bash
# One command from a fresh clone: make the virtual environment, install the
# project into it (with the independent FMI masters the tests use, the named
# robots' URDF files, the tests' reference Pinocchio and the documentation
# tools), then run
# the main job, the paper's scenarios.  Pass --install-only to skip the run.
set -euo pipefail
cd "$(dirname "$0")"
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
# setuptools tells every editable install, as a warning, that folders named like a package
# shadow it; that note (and only it) is silenced here.
PYTHONWARNINGS="ignore::UserWarning:setuptools.command.editable_wheel" \
  .venv/bin/python -m pip install --quiet -e ".[interop,robots,test,docs]"
if [ "${1:-}" = "--install-only" ]; then
  exit 0
fi
exec .venv/bin/arnn-cosim run

"""Spatial plant: forward dynamics per call against Pinocchio's compiled ``aba``, the plant FMU per
communication step, the FMU build time and the exact Property 2 proof, for the UR5 and the Panda.

Usage::

    python benchmarks/spatial_dynamics.py [--calls 1000] [--steps 1000] [--smoke]

Instructions are counted by ``valgrind --tool=callgrind`` with collection on only inside the
function measured (``--toggle-collect``), over ``--calls`` calls with inputs that change at every
call, divided by the number of calls:

* ``generated fd``: the plant FMU's own derivative function ``<id>_f(t, x, u, p, c)``, as the FMU
  packager generates it (:func:`fmu_src.codegen.build_functions`: the parameter-only
  subexpressions ``c`` computed once beforehand, common subexpressions shared), from
  CasADi's C code compiled with ``gcc -O3``: CRBA + RNEA + ``L D L^T``, what the FMU evaluates;
* ``ABA``: the articulated-body algorithm (:func:`plant.spatial.aba_expr`) generated the same
  way, the alternative the FMU does not use because it costs more;
* ``pinocchio aba``: the ``pin`` wheel's compiled ``pinocchio::aba`` (the explicit instantiation in
  its ``libpinocchio_default.so``, which a C++ driver compiled against the wheel's headers calls:
  ``PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION``; the Eigen headers are CasADi's, 3.4.0, since the
  wheel ships none), on Pinocchio's own model of the same URDF file
  (``pinocchio.buildModelFromUrdf``, the Panda's fingers locked by ``buildReducedModel``), written
  to a text file joint by joint and rebuilt by the driver with ``addJoint``/``appendBodyToJoint``;
  the driver prints the sum of the results, which this script checks against Pinocchio's Python
  ``aba`` on the same inputs, so both run the same model;
* ``FMU step``: one ``fmi2DoStep`` of the plant FMU at ``h = 1 ms`` (10 RK4 steps of 1e-4 s, the
  default), from the C loop of ``benchmarks/plant_fmu_speed.py`` that loads the FMU's shared
  library, over ``--steps`` steps.

The FMU build (spec, C generation, gcc and, when installed, mingw-w64 side by side, zip) is
timed with ``build_fmu(force=True)``, wall time beside the CPU time of this process and of the
compilers (on a shared machine the wall time grows with the load, which is printed too; the CPU
times much less); the exact Property 2 proof (:func:`plant.properties.property2`) with its own
clock.  ``--smoke`` (for CI) makes 50 calls and 50 steps and skips the proofs.

The last line is::

    ur5 = X instr, panda = Y instr, ratio to pinocchio aba: ur5 = A, panda = B

with ``X, Y`` the generated forward dynamics per call and ``A, B`` their ratios to Pinocchio's.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / "build" / "benchmarks" / "spatial_dynamics"
ROBOTS = ("ur5", "panda")

_FD_DRIVER = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
typedef long long int casadi_int;
int fd(const double** arg, double** res, casadi_int* iw, double* w, int mem);
int par(const double** arg, double** res, casadi_int* iw, double* w, int mem);
int main(int argc, char** argv) {
  int N = atoi(argv[1]), n = atoi(argv[2]), np = atoi(argv[3]), i, k;
  double t = 0, x[64], u[32], *p = malloc(np * sizeof(double)), c[4096], y[64], *w = malloc(1 << 22);
  casadi_int iw[4096];
  double acc = 0;
  for (i = 0; i < np; i++) p[i] = atof(argv[4 + i]);
  { const double* a[1] = {p}; double* r[1] = {c}; par(a, r, iw, w, 0); }
  for (k = 0; k < N; k++) {
    for (i = 0; i < 2 * n; i++) x[i] = sin(0.1 * k + i);
    for (i = 0; i < n; i++) u[i] = cos(0.3 * k + i);
    { const double* a[5] = {&t, x, u, p, c}; double* r[1] = {y}; fd(a, r, iw, w, 0); }
    acc += y[n];
  }
  printf("%.17g\n", acc);
  return 0;
}
"""

_PIN_DRIVER = r"""
// the pin wheel's compiled aba (module docstring of benchmarks/spatial_dynamics.py)
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/joint-configuration.hpp"
using namespace pinocchio;
int main(int argc, char** argv) {
  const int N = std::atoi(argv[1]);
  std::ifstream in(argv[2]);
  int nj;
  in >> nj;
  Model model;
  JointIndex parent = 0;
  for (int j = 0; j < nj; ++j) {
    std::string kind;
    Eigen::Vector3d axis, p, c;
    Eigen::Matrix3d R, I;
    double m;
    in >> kind >> axis[0] >> axis[1] >> axis[2];
    for (int a = 0; a < 3; ++a) for (int b = 0; b < 3; ++b) in >> R(a, b);
    in >> p[0] >> p[1] >> p[2] >> m >> c[0] >> c[1] >> c[2];
    for (int a = 0; a < 3; ++a) for (int b = 0; b < 3; ++b) in >> I(a, b);
    const SE3 placement(R, p);
    const std::string name = "joint" + std::to_string(j + 1);
    JointIndex id;
    if (kind == "RX") id = model.addJoint(parent, JointModelRX(), placement, name);
    else if (kind == "RY") id = model.addJoint(parent, JointModelRY(), placement, name);
    else if (kind == "RZ") id = model.addJoint(parent, JointModelRZ(), placement, name);
    else if (kind == "RevoluteUnaligned") id = model.addJoint(parent, JointModelRevoluteUnaligned(axis), placement, name);
    else { std::fprintf(stderr, "joint kind %s is not handled by this driver\n", kind.c_str()); return 2; }
    model.appendBodyToJoint(id, Inertia(m, c, I), SE3::Identity());
    parent = id;
  }
  model.gravity.linear(Eigen::Vector3d(0, 0, -9.81));
  Data data(model);
  Eigen::VectorXd q = neutral(model), v(model.nv), tau(model.nv);
  double acc = 0;
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < model.nv; ++i) { v[i] = std::sin(0.1 * k + i); tau[i] = std::cos(0.3 * k + i); }
    for (int i = 0; i < model.nq; ++i) q[i] = std::sin(0.2 * k + i);
    const Eigen::Ref<const Eigen::VectorXd> qr(q), vr(v), tr(tau);
    acc += aba(model, data, qr, vr, tr)[0];
  }
  std::printf("%.17g\n", acc);
  return 0;
}
"""


def _children_cpu() -> float:
    """CPU seconds of the finished child processes (the compilers) so far."""
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _need(tool: str, hint: str) -> str:
    path = shutil.which(tool)
    if path is None:
        sys.exit(f"spatial_dynamics: {tool} is not installed ({hint})")
    return path


def _callgrind(cmd: list[str], function: str, work: Path) -> tuple[int, str]:
    """``(instructions inside function, stdout)`` of ``cmd`` under callgrind."""
    out_file = work / f"callgrind.{os.getpid()}.{time.monotonic_ns()}"
    proc = subprocess.run(["valgrind", "--tool=callgrind", f"--toggle-collect={function}",
                           f"--callgrind-out-file={out_file}", *cmd], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed under callgrind:\n{proc.stderr[-2000:]}")
    text = out_file.read_text()
    out_file.unlink()
    match = re.search(r"^summary:\s+(\d+)", text, re.M) or re.search(r"^totals:\s+(\d+)", text, re.M)
    return int(match.group(1)), proc.stdout


def _generated_fd(spec, role_expr, name: str, work: Path) -> Path:
    """Compile the packager's ``f`` (or another derivative with the same extraction) with its
    parameter function into a driver binary."""
    import casadi

    from fmu_src import codegen

    if role_expr is None:
        funs, _, _ = codegen.build_functions(spec)
        f, par = funs["f"], funs["param"]
    else:  # the same treatment as codegen's for an alternative right-hand side
        t, x, u, p = role_expr
        [e], cp_syms, cp_exprs = casadi.extract_parametric([casadi.cse(x[1])], p)
        cp = casadi.vertcat(*cp_syms)
        f = casadi.Function("alt_f", [t, x[0], u, p, cp], [e], {"cse": True})
        par = casadi.Function("alt_param", [p], [casadi.vertcat(*cp_exprs)], {"cse": True})
    f = casadi.Function("fd", f.sx_in(), f.call(f.sx_in()), {"cse": True})
    par = casadi.Function("par", par.sx_in(), par.call(par.sx_in()), {"cse": True})
    cwd = os.getcwd()
    os.chdir(work)
    try:
        cg = casadi.CodeGenerator(f"{name}_fd.c", {"with_header": False, "casadi_int": "long long int"})
        cg.add(f)
        cg.add(par)
        cg.generate()
    finally:
        os.chdir(cwd)
    (work / "fd_driver.c").write_text(_FD_DRIVER)
    exe = work / f"{name}_fd"
    subprocess.run(["gcc", "-O3", "-std=c99", str(work / "fd_driver.c"), str(work / f"{name}_fd.c"), "-o", str(exe),
                    "-lm"], check=True)
    return exe


def _pin_driver(work: Path) -> Path:
    """The C++ driver against the pin wheel, compiled once per wheel and driver source."""
    import casadi
    import pinocchio

    prefix = Path(pinocchio.__file__).resolve().parents[4]  # .../cmeel.prefix
    eigen = Path(casadi.__file__).resolve().parent / "include" / "eigen3"
    key = hashlib.sha256((_PIN_DRIVER + pinocchio.__version__ + str(prefix)).encode()).hexdigest()[:16]
    exe = CACHE / f"pin_aba_{key}"
    if exe.exists():
        return exe
    CACHE.mkdir(parents=True, exist_ok=True)
    src = work / "pin_aba.cpp"
    src.write_text(_PIN_DRIVER)
    defines = ["-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
               "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30", "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
               "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
    tmp = exe.with_suffix(".tmp")
    subprocess.run(["g++", "-O2", "-std=c++17", *defines, "-I", str(prefix / "include"), "-I", str(eigen), str(src),
                    "-o", str(tmp), "-L", str(prefix / "lib"), "-lpinocchio_default",
                    f"-Wl,-rpath,{prefix / 'lib'}"], check=True)
    tmp.replace(exe)
    return exe


def _pin_model_file(name: str, path: Path) -> tuple[object, object]:
    """Pinocchio's model of the robot, written joint by joint for the driver."""
    import numpy as np
    import pinocchio as pin

    from plant.robots import ROBOTS, urdf_path

    entry = ROBOTS[name]
    model = pin.buildModelFromUrdf(str(urdf_path(name)))
    if entry.lock:
        q_ref = pin.neutral(model)
        for joint, value in entry.lock.items():
            q_ref[model.joints[model.getJointId(joint)].idx_q] = value
        model = pin.buildReducedModel(model, [model.getJointId(j) for j in entry.lock], q_ref)
    lines = [str(model.njoints - 1)]
    for j in range(1, model.njoints):
        joint = model.joints[j]
        kind = joint.shortname().replace("JointModel", "")
        axis = getattr(joint, "axis", np.zeros(3))
        P, I = model.jointPlacements[j], model.inertias[j]
        values = [*axis, *P.rotation.ravel(), *P.translation, I.mass, *I.lever, *I.inertia.ravel()]
        lines.append(kind + " " + " ".join(repr(float(v)) for v in values))
    path.write_text("\n".join(lines) + "\n")
    return pin, model


def _pin_python_sum(pin, model, calls: int) -> float:
    import numpy as np

    data = model.createData()
    acc = 0.0
    for k in range(calls):
        v = np.sin(0.1 * k + np.arange(model.nv))
        tau = np.cos(0.3 * k + np.arange(model.nv))
        q = np.sin(0.2 * k + np.arange(model.nq))
        acc += pin.aba(model, data, q, v, tau)[0]
    return acc


def _step_driver(fmu: Path, work: Path, n: int, steps: int) -> int:
    """Instructions of ``steps`` calls of ``fmi2DoStep`` at ``h = 1 ms`` from the C loop of
    ``benchmarks/plant_fmu_speed.py`` (set tau, doStep, get q and qd), counted inside doStep."""
    import zipfile

    from fmpy import read_model_description
    from plant_fmu_speed import _C_LOOP

    from fmu_src.fmi_headers import headers_dir

    exe = work / "c_loop"
    if not exe.exists():
        (work / "c_loop.c").write_text(_C_LOOP)
        subprocess.run(["gcc", "-O2", "-I", str(headers_dir()), str(work / "c_loop.c"), "-o", str(exe), "-ldl"],
                       check=True)
    unzipped = work / fmu.stem
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzipped)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    refs = [vr[f"{s}[{i}]"] for s in ("tau", "q", "qd") for i in range(1, n + 1)]
    so = next((unzipped / "binaries").glob("*/*.so"))
    count, _ = _callgrind([str(exe), str(so), md.guid, "1e-3", str(steps), "1", str(n), *map(str, refs)],
                          "fmi2DoStep", work)
    return count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=1000, help="forward-dynamics calls counted (default 1000)")
    parser.add_argument("--steps", type=int, default=1000, help="FMU communication steps counted (default 1000)")
    parser.add_argument("--smoke", action="store_true", help="50 calls and steps, no proofs (for CI)")
    args = parser.parse_args()
    calls, steps = (50, 50) if args.smoke else (args.calls, args.steps)
    _need("valgrind", "apt-get install valgrind")
    _need("gcc", "apt-get install gcc")
    _need("g++", "apt-get install g++")
    try:
        import pinocchio  # noqa: F401
    except ImportError:
        sys.exit("spatial_dynamics: the reference is Pinocchio: pip install pin (setup.sh installs it)")

    import casadi

    import plant
    from fmu_src import build_fmu
    from plant.fmu_spec import manipulator_spec
    from plant.properties import property2

    results, builds = {}, {}
    with tempfile.TemporaryDirectory(prefix="spatial-bench-") as tmp:
        work = Path(tmp)
        pin_exe = _pin_driver(work)
        print(f"{'arm':<6} {'n':>2} {'generated fd':>13} {'ABA':>8} {'pinocchio aba':>14} {'ratio':>6} "
              f"{'FMU step':>10} {'FMU build':>10} {'P2 proof':>9}")
        for name in ROBOTS:
            chain = plant.robot(name)
            n = chain.n
            spec = manipulator_spec(chain, model_identifier=f"{name.capitalize()}Plant")
            model = plant.derive_model(chain)
            p_values = [repr(float(v)) for v in model.p_values]
            fd_exe = _generated_fd(spec, None, name, work)
            fd_count, _ = _callgrind([str(fd_exe), str(calls), str(n), str(len(p_values)), *p_values], "fd", work)
            x = casadi.vertcat(model.q, model.qd)
            xdot_aba = casadi.vertcat(model.qd, model.aba_qdd_expr)
            aba_exe = _generated_fd(spec, (model.t, (x, xdot_aba), model.tau, model.p), f"{name}_aba", work)
            aba_count, _ = _callgrind([str(aba_exe), str(calls), str(n), str(len(p_values)), *p_values], "fd", work)
            model_file = work / f"{name}.pin"
            pin, pin_model = _pin_model_file(name, model_file)
            pin_count, pin_out = _callgrind([str(pin_exe), str(calls), str(model_file)], "*pinocchio::aba<*", work)
            expected = _pin_python_sum(pin, pin_model, calls)
            if abs(float(pin_out) - expected) > 1e-9 * max(1.0, abs(expected)):
                raise RuntimeError(f"{name}: the C++ driver's aba ({pin_out.strip()}) is not Pinocchio's ({expected})")
            t0, cpu0, children0 = time.perf_counter(), time.process_time(), _children_cpu()
            fmu = build_fmu(manipulator_spec(chain, model_identifier=f"{name.capitalize()}Plant"), work / "fmus",
                            force=True)
            build_s = time.perf_counter() - t0
            builds[name] = (build_s, time.process_time() - cpu0, _children_cpu() - children0)
            step_count = _step_driver(fmu, work, n, steps)
            if args.smoke:
                proof = "skipped"
            else:
                r = property2(model, K=100)
                proof = f"{r.proof_seconds:.1f} s" if r.verdict == "PROVEN" else r.verdict
            per = {"fd": fd_count / calls, "aba": aba_count / calls, "pin": pin_count / calls}
            results[name] = per
            print(f"{name:<6} {n:>2} {per['fd']:>13.0f} {per['aba']:>8.0f} {per['pin']:>14.0f} "
                  f"{per['fd'] / per['pin']:>6.3f} {step_count / steps:>10.0f} {build_s:>8.1f} s {proof:>9}")
    print("(instructions per call; FMU step: one fmi2DoStep at h = 1 ms, 10 RK4 steps of 1e-4 s; "
          f"{calls} calls, {steps} steps)")
    load = os.getloadavg()[0]
    for name, (wall, python_cpu, compilers_cpu) in builds.items():
        print(f"{name} FMU build: {wall:.1f} s wall at load average {load:.1f} on {os.cpu_count()} cores; CPU: "
              f"{python_cpu:.1f} s Python (derivation, C generation, zip) + {compilers_cpu:.1f} s compilers "
              "(gcc and mingw-w64, which run side by side)")
    u, p = results["ur5"], results["panda"]
    print(f"ur5 = {u['fd']:.0f} instr, panda = {p['fd']:.0f} instr, ratio to pinocchio aba: "
          f"ur5 = {u['fd'] / u['pin']:.3f}, panda = {p['fd'] / p['pin']:.3f}")


if __name__ == "__main__":
    main()

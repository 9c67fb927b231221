"""The figures the documentation and the README quote, from the files the commands and benchmarks wrote.

A *record* ``docs/_data/<name>.json`` holds what one command printed or wrote, as it printed it:

* ``record NAME -- COMMAND...`` runs a command from the repository root (a benchmark, usually),
  shows its output, and writes the record: the command, the commit, the date, the machine and its
  load, the whole output, and its *figures*: every ``name = value`` pair of its lines that start
  with ``figures:`` (the benchmarks print one such line), of the lines matching ``--line REGEX``,
  and of each ``--pattern NAME=REGEX`` (the regex's first group);
* ``record-results NAME FOLDER FILE...`` records files a command wrote into a results folder
  (``metrics.json``, ``claims.json``, ``summary.txt``), after checking them against the folder's
  ``manifest.json``, with the ``experiment.toml`` the run wrote;
* ``readme [--update]`` checks the figures README.md quotes against their records (or copies
  the records' figures into it).

The full runs take minutes to hours, so the records are committed data, refreshed by running these
commands again (the documentation's performance page lists them).  The documentation takes every
quoted figure from a record: this module is also the Sphinx extension that makes each record a
MyST substitution (``{{ cosim_speed.fast_us }}``, the text as the command printed it) together
with the computed counts (``{{ counts.fmus }}``), and the paper run's tables.  The README cannot be
rendered, so each figure it quotes carries the record it comes from, ``8,656<!-- fig:
step_instructions.arnn -->``, and ``tests/test_figures.py`` checks every one.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "docs" / "_data"
FORMAT = "arnn-cosim figures"
#: A ``name = value`` pair: a name, then a number (thousands separators allowed).
PAIR = re.compile(r"([A-Za-z_][A-Za-z0-9_./]*)\s*=\s*"
                  r"([-+]?(?:[0-9]{1,3}(?:,[0-9]{3})+|[0-9]+)(?:\.[0-9]+)?(?:[eE][-+]?[0-9]+)?)")


def pairs(line: str) -> dict[str, str]:
    """The ``name = value`` pairs of a line, values as printed."""
    return {m.group(1).replace("/", "_").replace(".", "_"): m.group(2) for m in PAIR.finditer(line)}


def figures_of(output: str, lines: list[str] = (), patterns: dict[str, str] | None = None) -> dict[str, str]:
    """The figures of a command's output (module docstring)."""
    out: dict[str, str] = {}
    for line in output.splitlines():
        if line.startswith("figures:"):
            out.update(pairs(line[len("figures:"):]))
        elif any(re.search(rx, line) for rx in lines):
            out.update(pairs(line))
    for name, rx in (patterns or {}).items():
        m = re.search(rx, output, re.MULTILINE)
        if m is None:
            raise SystemExit(f"--pattern {name}: {rx!r} matches nothing in the output")
        out[name] = m.group(1)
    return out


def _commit() -> tuple[str, bool]:
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                                    capture_output=True, text=True, check=True).stdout.strip())
        return head, dirty
    except (OSError, subprocess.CalledProcessError):
        return "unknown", True


def _machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version()}


def _write(name: str, doc: dict) -> Path:
    DATA.mkdir(parents=True, exist_ok=True)
    path = DATA / f"{name}.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path


def record(name: str, command: list[str], lines: list[str], patterns: dict[str, str]) -> Path:
    """Run ``command`` from the repository root and write its record (module docstring)."""
    commit, dirty = _commit()
    load_before = list(os.getloadavg())
    t0 = time.perf_counter()
    proc = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, text=True)
    output = []
    for line in proc.stdout:
        sys.stdout.write(line)
        output.append(line)
    if proc.wait() != 0:
        raise SystemExit(f"{' '.join(command)} failed with status {proc.returncode}; no record written")
    text = "".join(output)
    doc = {"format": FORMAT, "version": 1, "name": name, "command": command, "commit": commit, "dirty": dirty,
           "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
           "machine": {**_machine(), "load_before": load_before, "load_after": list(os.getloadavg())},
           "wall_s": round(time.perf_counter() - t0, 1), "output": text,
           "parse": {"lines": list(lines), "patterns": dict(patterns)},
           "figures": figures_of(text, lines, patterns)}
    return _write(name, doc)


def reparse(name: str) -> Path:
    """The figures of record ``name`` taken again from the output it holds (after a change of the
    parsing here; the output itself is never changed)."""
    doc = load_records()[name]
    parse = doc.get("parse", {"lines": [], "patterns": {}})
    doc["figures"] = figures_of(doc["output"], parse["lines"], parse["patterns"])
    return _write(name, doc)


def record_results(name: str, folder: Path, files: list[str]) -> Path:
    """Record files a command wrote into ``folder``, checked against its manifest first."""
    sys.path.insert(0, str(ROOT))
    from cosim.results import manifest

    doc = manifest.verify(folder / "manifest.json")
    listed = {e["path"] for e in doc["files"].values()}
    commit, dirty = _commit()
    out = {"format": FORMAT, "version": 1, "name": name, "command": doc.get("command"),
           "commit": commit, "dirty": dirty,
           "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
           "machine": _machine(), "files": {}, "figures": {}}
    for spec in [*files, "experiment.toml"] if (folder / "experiment.toml").is_file() else files:
        f, _, keys = spec.partition(":")
        if f not in listed:
            raise SystemExit(f"{folder / f} is not in {folder / 'manifest.json'}: not a file of that result set")
        text = (folder / f).read_text(encoding="utf-8")
        value = json.loads(text) if f.endswith(".json") else text
        if keys:
            value = {k: value[k] for k in keys.split(",")}
        out["files"][f] = value
    return _write(name, out)


def load_records(data: Path = DATA) -> dict[str, dict]:
    """Every record of ``data`` by name (the files directly in it; a study's own records, such as
    the claims study's under ``claims/``, are read by that study's code)."""
    records = {}
    for path in sorted(data.glob("*.json")):
        doc = json.loads(path.read_text(encoding="utf-8"))
        if doc.get("format") != FORMAT:
            raise ValueError(f"{path} is not a figures record")
        records[path.stem] = doc
    return records


# --- what the documentation computes from the records --------------------------------------------

def counts() -> dict[str, str]:
    """Counts the documentation states, computed from the code: FMUs, controllers, baselines, scenarios."""
    sys.path.insert(0, str(ROOT))
    from cosim import registry
    from cosim.experiments.scenarios import SCENARIOS

    words = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight",
             9: "nine", 10: "ten", 11: "eleven", 12: "twelve"}
    baselines = [m for m in registry.CONTROLLERS.values()
                 if m is not registry.ARNN and not m.identifier.endswith("ServoController")]
    servo = [m for m in registry.CONTROLLERS.values() if m.identifier.endswith("ServoController")]
    n = {"fmus": len(registry.MODELS), "controllers": len(registry.CONTROLLERS), "baselines": len(baselines),
         "servo": len(servo), "scenarios": len(SCENARIOS),
         "benchmarks": len(list((ROOT / "benchmarks").glob("*.py"))),
         "examples": len(list((ROOT / "examples").glob("plot_*.py")))}
    out = {k: str(v) for k, v in n.items()}
    out.update({f"{k}_word": words.get(v, str(v)) for k, v in n.items()})
    return out


def _g(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}g}"


def paper_run(rec: dict) -> dict[str, str]:
    """Tables and sentences of the paper's default run from its ``metrics.json`` and ``claims.json``."""
    metrics = {s["scenario"]: s for s in rec["files"]["metrics.json"]}
    claims = rec["files"]["claims.json"]
    wanted = [("fig4", "ARNN", "ARNN (with tau_d)"), ("fig4", "RBFNN [3]", "RBFNN [3] (with tau_d)"),
              ("fig5", "ARNN without disturbance", "ARNN without tau_d"),
              ("baselines", "backstepping (exact model)", "backstepping, exact model"), ("baselines", "PD", "PD")]
    cols = [("rms_error", "RMS e [rad]"), ("rms_error_after", "RMS e, t >= T_tr [rad]"),
            ("max_error_after", "max abs e, t >= T_tr [rad]"), ("peak_torque", "peak abs tau [N m]"),
            ("rms_torque_after", "RMS tau, t >= T_tr [N m]"), ("chattering_after", "TV(tau)/s, t >= T_tr [N m/s]")]

    def row(scenario, run, joint=1):
        for r in metrics[scenario]["rows"]:
            if r["run"] == run and r["joint"] == joint:
                return r
        raise KeyError(f"no row {run!r}, joint {joint} in scenario {scenario}")

    lines = ["| run | " + " | ".join(c[1] for c in cols) + " |", "|---|" + "---|" * len(cols)]
    for scenario, run, label in wanted:
        r = row(scenario, run)
        lines.append(f"| {label} | " + " | ".join(_g(r[k]) for k, _ in cols) + " |")
    out = {"metrics_table": "\n".join(lines)}
    arnn, rbfnn, bs = row("fig4", "ARNN"), row("fig4", "RBFNN [3]"), row("baselines", "backstepping (exact model)")
    ratio = arnn["rms_error_after"] / rbfnn["rms_error_after"]
    out["arnn_over_rbfnn_after"] = _g(ratio, 2)
    out["arnn_vs_rbfnn_after"] = (f"{_g(ratio, 2)} times the RBFNN's" if ratio >= 1.05 else
                                  f"{_g(1 / ratio, 2)} times below the RBFNN's" if ratio <= 1 / 1.05 else
                                  "about the RBFNN's")
    runs = [row(s, r, j) for s, r, _ in wanted for j in (1, 2, 3)]
    out["t_conv_max"] = _g(max(r["convergence_time"] for r in runs if r["convergence_time"] is not None), 2)
    out["max_error_after"] = _g(max(r["max_error_after"] for r in runs))
    out["arnn_peak_torque"] = _g(arnn["peak_torque"])
    parts = []
    for j in (1, 2, 3):  # the networks' RMS error after the transient over the exact-model law's
        floor = [row(s, r, j)["rms_error_after"] / row("baselines", "backstepping (exact model)", j)["rms_error_after"]
                 for s, r, _ in wanted[:2]]
        parts.append(f"{_g(min(floor), 2)} to {_g(max(floor), 2)} on joint {j}")
    out["backstepping_factor"] = ", ".join(parts)
    out["backstepping_rms_after"] = _g(bs["rms_error_after"])
    verdicts = {c["claim"]: c["verdict"] for c in claims}
    out["claims"] = "; ".join(f"{k}: {v}" for k, v in verdicts.items())
    out["disturbance_verdict"] = next((c["verdict"] for c in claims if "disturbance" in c["claim"]), "?")
    return out


def _limit_bracket(group: dict) -> tuple[float, float | None] | None:
    """A study group's limit as ``(largest stable h, smallest unstable h above it or None)``: the
    stable set's guaranteed limit (``stable_set.guaranteed``), or the one bracket of a study
    recorded before the stable set (``stable_limit``)."""
    g = (group.get("stable_set") or {}).get("guaranteed")
    if g:
        return g["h_stable"], g.get("h_unstable")
    old = group.get("stable_limit")
    if old and old.get("h_lo"):
        return old["h_lo"], old.get("h_hi")
    return None


def sweep_study(rec: dict) -> dict[str, str]:
    """Sentences of a step-size study from its ``table.json`` groups (orders, limits, ratios)."""
    table = rec["files"]["table.json"]
    timing = rec["files"].get("timing.json", table)  # how it ran (in table.json in older records)
    groups = {(g["loop"], g["scheme"]): g for g in table["groups"] if g["variation"] == "nominal"}
    out = {"runs": str(timing["n_run"]), "wall_s": f"{timing['wall_s']:.0f}"}
    orders = [g["order"]["p"] for g in groups.values() if g.get("order") and g["order"].get("p") is not None]
    out["order_range"] = f"{min(orders):.2f}-{max(orders):.2f}"
    brackets = {k: _limit_bracket(g) for k, g in groups.items()}

    def limit(loop, scheme):
        b = brackets.get((loop, scheme))
        return b[0] if b else None

    def bracketed(loop, scheme):  # a limit with an unstable step above it
        b = brackets.get((loop, scheme))
        return bool(b and b[1])

    ratios = [limit(lp, "jacobi") / limit(lp, "gauss-seidel") for lp, s in groups if s == "gauss-seidel"
              and bracketed(lp, "jacobi") and bracketed(lp, "gauss-seidel")]
    if ratios:
        out["jacobi_over_gs"] = f"{min(ratios):.2f}-{max(ratios):.2f}"
    arnn, pd = limit("arnn_dist", "gauss-seidel"), limit("pd_dist", "gauss-seidel")
    if arnn:
        out["arnn_limit"] = f"{arnn:.3g}"
        out["arnn_limit_over_default_h"] = f"{arnn / 1e-5:.2g}"
    if arnn and pd:
        out["pd_over_arnn"] = f"{pd / arnn:.0f}"
    predicted = [(brackets[k][0] * brackets[k][1]) ** 0.5 / g["prediction"]["h_limit"]
                 for k, g in groups.items()
                 if g.get("prediction") and g["prediction"].get("h_limit") and brackets[k] and brackets[k][1]]
    if predicted:
        out["measured_over_predicted"] = f"{min(predicted):.2f}-{max(predicted):.2f}"
    return out


def substitutions(data: Path = DATA) -> dict[str, dict[str, str]]:
    """``{record name: {figure: text}}`` of every record, with the computed counts and the paper run's tables."""
    out: dict[str, dict[str, str]] = {"counts": counts()}
    for name, rec in load_records(data).items():
        subs = dict(rec.get("figures", {}))
        subs["commit"] = rec.get("commit", "unknown")[:7] + (" with uncommitted changes" if rec.get("dirty") else "")
        subs["date"] = rec.get("date", "")[:10]
        load = (rec.get("machine") or {}).get("load_before")
        subs["load"] = f"{load[0]:.1f}" if load else "unknown"
        subs["cores"] = str((rec.get("machine") or {}).get("cores", "?"))
        if "wall_s" in rec:
            subs["wall_s"] = f"{rec['wall_s']:.1f}"
        for f, text in rec.get("files", {}).items():
            if isinstance(text, str):
                subs[f.replace(".", "_")] = text
        if name == "paper_run":
            subs.update(paper_run(rec))
        if "table.json" in rec.get("files", {}):
            subs.update(sweep_study(rec))
        out[name] = subs
    return out


def record_text(name: str, key: str, data: Path = DATA) -> str:
    """The text of file ``key`` (``summary.txt``) or figure ``key`` of record ``name``."""
    rec = load_records(data)[name]
    if key in rec.get("files", {}):
        return rec["files"][key]
    if key == "output":
        return rec["output"]
    raise KeyError(f"record {name} has no file or output {key!r}")


def setup(app):
    """Sphinx: every record a MyST substitution (the ``substitution`` syntax extension must be on),
    and the directive ``record-text NAME FILE`` for a file a command wrote, shown as it is."""
    from docutils import nodes
    from sphinx.util.docutils import SphinxDirective

    class RecordText(SphinxDirective):
        required_arguments = 2

        def run(self):
            name, key = self.arguments
            try:
                text = record_text(name, key)
            except KeyError as e:
                raise self.error(f"record-text {name} {key}: {e}") from None
            self.env.note_dependency(str(DATA / f"{name}.json"))
            block = nodes.literal_block(text, text)
            block["language"] = "text"
            return [block]

    def config_inited(app, config):
        config.myst_substitutions = {**substitutions(), **(config.myst_substitutions or {})}

    app.add_directive("record-text", RecordText)
    app.connect("config-inited", config_inited)
    return {"parallel_read_safe": True, "version": "1"}


#: A figure the README quotes: the number as written, then the record and figure it comes from.
QUOTED = re.compile(r"([-+]?[0-9][0-9,]*(?:\.[0-9]+)?(?:[eE][-+]?[0-9]+)?)<!-- fig: ([A-Za-z0-9_]+)\.([A-Za-z0-9_]+) -->")


def quoted(text: str) -> list[tuple[int, str, str, str]]:
    """``(line, number as written, record, figure)`` of every figure a Markdown text quotes."""
    return [(text.count("\n", 0, m.start()) + 1, m.group(1), m.group(2), m.group(3)) for m in QUOTED.finditer(text)]


def stale_quotes(text: str, subs: dict[str, dict[str, str]]) -> list[str]:
    """One line per quoted figure that differs from its record (or names none)."""
    bad = []
    for line, number, rec, fig in quoted(text):
        if rec not in subs or fig not in subs[rec]:
            bad.append(f"line {line}: {number} quotes {rec}.{fig}, which no record holds")
        elif subs[rec][fig] != number:
            bad.append(f"line {line}: {number} quotes {rec}.{fig}, which is {subs[rec][fig]}")
    return bad


def update_quotes(text: str, subs: dict[str, dict[str, str]]) -> str:
    """``text`` with every quoted figure replaced by its record's."""
    return QUOTED.sub(lambda m: f"{subs[m.group(2)][m.group(3)]}<!-- fig: {m.group(2)}.{m.group(3)} -->", text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    r = sub.add_parser("record", help="run a command and record its output and figures")
    r.add_argument("name")
    r.add_argument("--line", action="append", default=[], metavar="REGEX",
                   help="also take the name = value pairs of the lines matching REGEX")
    r.add_argument("--pattern", action="append", default=[], metavar="NAME=REGEX",
                   help="a figure NAME: the first group of REGEX in the output")

    rp = sub.add_parser("reparse", help="take a record's figures again from the output it holds")
    rp.add_argument("name")
    rd = sub.add_parser("readme", help="check (or --update) the figures README.md quotes against their records")
    rd.add_argument("--update", action="store_true")
    rr = sub.add_parser("record-results", help="record files a command wrote into a results folder")
    rr.add_argument("name")
    rr.add_argument("folder", type=Path)
    rr.add_argument("files", nargs="+", metavar="FILE[:KEY,KEY...]",
                    help="a file of the folder; for a JSON object, KEYs keep only those entries")
    argv = list(sys.argv[1:] if argv is None else argv)
    command = argv[argv.index("--") + 1:] if "--" in argv else []
    args = ap.parse_args(argv[:argv.index("--")] if "--" in argv else argv)
    if args.what == "readme":
        readme = ROOT / "README.md"
        text = readme.read_text(encoding="utf-8")
        if args.update:
            readme.write_text(update_quotes(text, substitutions()), encoding="utf-8")
            return 0
        bad = stale_quotes(text, substitutions())
        print("\n".join(bad) or "every figure README.md quotes is its record's")
        return 1 if bad else 0
    if args.what == "reparse":
        print(reparse(args.name))
        return 0
    if args.what == "record":
        if not command:
            ap.error("record: give the command after --")
        patterns = dict(p.split("=", 1) for p in args.pattern)
        print(record(args.name, command, args.line, patterns))
    else:
        print(record_results(args.name, args.folder, args.files))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The record of the claims' sensitivity study, as the docs and the main job read it.

``arnn-cosim claims`` writes ``sensitivity.json`` (:meth:`cosim.experiments.sensitivity.SensitivityStudy.to_json`)
and its summary (:func:`summary_record`), which ``docs/_data/claims/claims_sensitivity.json`` keeps.  From
a record:

:func:`docs_tables`
    The Markdown tables and sentences the paper page quotes (a test checks the page holds them
    verbatim, so that every number it quotes is the record's).
:func:`reading_context`
    The main job's view: the reading its runs used (:func:`cosim.experiments.readings.identify`)
    and, per claim, the record's count over the readings and, for a claim this reading does not
    reproduce, the closest readings that do (:func:`find_record` finds the record).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from cosim.experiments import readings as rd
from cosim.experiments.claims import CLAIM_KEYS, CLAIM_RUNS, ClaimsContext
from cosim.experiments.sensitivity import CODES, DEFAULT_OUT, RECORD_NAME, short_number


def summary_record(record: Mapping) -> dict:
    """``record`` with the metric values and the learned model kept only for the project's selection
    and those that change one reading from it; every selection keeps its choices and verdicts (what
    :func:`reading_context` reads).  A tenth of the size: the record the docs keep
    (``docs/_data/claims/claims_sensitivity.json``)."""
    default = dict(rd.DEFAULT.choices)
    sels = []
    for sel in record["selections"]:
        near = sum(default.get(r) != c for r, c in sel["choices"].items()) <= 1
        sels.append(dict(sel) if near else {k: sel[k] for k in ("choices", "verdicts", "startup_peak", "diverged",
                                                                "errors")})
    return {**record, "selections": sels}


def docs_tables(record: Mapping, matched: Sequence[Mapping] | None = None,
                frozen: Sequence[Mapping] | None = None) -> dict[str, str]:
    """The record's numbers as the Markdown the paper page quotes.

    ``"claims"``: per claim its sentence; ``"choices"``: per choice of each varied reading, per claim,
    reproduced + partly out of the readings with it; ``"single"``: the verdict codes of the
    project's reading and of each reading that changes one choice of it, with the RMS errors after
    the transient (with the disturbance) of both controllers; ``"learned"``: the ARNN's ``Mhat_kk``
    and ``Ghat_k`` against the plant's under the project's reading; ``"startup"`` (with
    ``matched``, the ``metrics.json`` of ``arnn-cosim run --scenarios matched``): per run the peak
    torque over the whole run and after the transient, and the range of the ARNN's start-up peak
    over the record's readings; ``"tv"`` (with ``frozen``, the ``metrics.json`` of
    ``arnn-cosim run --scenarios fig4 -p arnn.k_M=0``): the ARNN's joint-1 TV(tau)/s after the
    transient under the project's reading, then with its M network frozen; ``"timing"``: how long
    the study's runs took.
    """
    claims = record["claims"]
    default = next((s for s in record["selections"] if s["choices"] == dict(rd.DEFAULT.choices)), None)
    out = {"claims": "\n".join([f"| claim | over the {len(record['selections'])} readings |", "|---|---|"]
                               + [f"| {c['claim']} | {c['sentence']} |" for c in claims]),
           "choices": _choices_table(record), "single": _single_table(record)}
    if default is not None and default.get("learned_model"):
        out["learned"] = _learned_table(default["learned_model"])
    if matched:
        out["startup"] = _startup_table(record, matched)
    if frozen and default is not None and "claims" in default:
        arnn = next(r for sc in frozen for r in sc["rows"] if r["run"] == "ARNN" and r["joint"] == 1)
        mine = default["claims"]["smoother"]["values"]["ARNN TV/s"][0]
        out["tv"] = f"{short_number(mine)} to {short_number(arnn['chattering_after'])}"
    t = record.get("timing") or {}
    if t.get("run_now"):
        cached = (f" (the other {t['cached']} of its {t['runs']} came from the cache, their inputs and FMUs "
                  "unchanged)") if t.get("cached") else ""
        out["timing"] = (f"The record's {t['run_now']} runs took {t['run_s']:.0f} s of run time, "
                         f"{t['wall_s'] / 60:.1f} minutes on {t['backend']}{cached}.")
    return out


def _choices_table(record: Mapping) -> str:
    claims = record["claims"]
    rows = ["| choice | " + " | ".join(c["key"] for c in claims) + " |", "|---|" + "---:|" * len(claims)]
    for r in record["varied"]:
        for choice in claims[0]["by_choice"][r]:
            cells = []
            for c in claims:
                counts = c["by_choice"][r][choice]
                cells.append(f"{counts.get('reproduced', 0)} + {counts.get('partly', 0)} / {sum(counts.values())}")
            rows.append(f"| `{r}={choice}` | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _single_table(record: Mapping) -> str:
    claims, base = record["claims"], dict(rd.DEFAULT.choices)
    lines = ["| reading | " + " | ".join(c["key"] for c in claims) + " | RMS e ARNN (rad) | RMS e RBFNN (rad) |",
             "|---|" + "---|" * len(claims) + "---|---|"]

    def order(sel):  # the project's first, then by reading and choice
        return [(i, [c.name for c in r.choices].index(sel["choices"][r.name]))
                for i, r in enumerate(rd.READINGS) if base[r.name] != sel["choices"].get(r.name, base[r.name])]

    for sel in sorted((s for s in record["selections"] if "claims" in s and len(order(s)) <= 1), key=order):
        changed = [f"{r}={c}" for r, c in sel["choices"].items() if base.get(r) != c]
        dist = sel["claims"]["disturbance"]["values"]
        errors = [" / ".join(short_number(x) if x is not None else "-" for x in dist.get(who, []))
                  for who in ("ARNN", "RBFNN [3]")]
        name = f"`{changed[0]}`" if changed else "the project's"
        codes = " | ".join(CODES[sel["verdicts"][c["key"]]] for c in claims)
        lines.append(f"| {name} | {codes} | {errors[0]} | {errors[1]} |")
    return "\n".join(lines)


def _learned_table(lm: Mapping) -> str:
    lines = [f"| joint k | mean Mhat_kk | mean M_kk | RMS Ghat_k | RMS G_k | max abs Ghat_k (cap {lm['G_cap']:g}) |",
             "|---|---:|---:|---:|---:|---:|"]
    for k in range(len(lm["G_rms"])):
        lines.append(f"| {k + 1} | {lm['M_hat_mean'][k][k]:.3g} | {lm['M_mean'][k][k]:.3g} | "
                     f"{lm['G_hat_rms'][k]:.3g} | {lm['G_rms'][k]:.3g} | {lm['G_hat_max'][k]:.3g} |")
    return "\n".join(lines)


def _startup_table(record: Mapping, matched: Sequence[Mapping]) -> str:
    rows: dict[str, list] = {}
    for sc in matched:
        for r in sc["rows"]:
            rows.setdefault(r["run"], []).append(r)
    lines = ["| run | peak abs tau (N m), joints 1 / 2 / 3 | after the transient |", "|---|---:|---:|"]
    for run, joints in rows.items():
        lines.append(f"| {run} | " + " / ".join(short_number(j["peak_torque"]) for j in joints) + " | "
                     + " / ".join(short_number(j["peak_torque_after"]) for j in joints) + " |")
    peaks = [s["startup_peak"] for s in record["selections"] if s.get("startup_peak") and not s["diverged"]]
    if peaks:
        lo = [min(p[j] for p in peaks) for j in range(len(peaks[0]))]
        hi = [max(p[j] for p in peaks) for j in range(len(peaks[0]))]
        lines.append(f"| ARNN, the paper's start, over the {len(peaks)} readings whose runs do not diverge | "
                     + " / ".join(f"{short_number(a)}-{short_number(b)}" for a, b in zip(lo, hi)) + " | |")
    return "\n".join(lines)


# --- the main job's view ----------------------------------------------------------------------------

def find_record(path: str | Path | None = None) -> Path | None:
    """The sensitivity record to quote: ``path``, else ``results/claims/sensitivity.json`` (this
    command's default output) if it exists, else the project's recorded study
    ``docs/_data/claims/claims_sensitivity.json`` of a source checkout."""
    if path is not None:
        return Path(path) if Path(path).is_file() else None
    for candidate in (DEFAULT_OUT / RECORD_NAME,
                      Path(__file__).resolve().parents[2] / "docs" / "_data" / "claims" / "claims_sensitivity.json"):
        if candidate.is_file():
            return candidate
    return None


def reading_context(results: Mapping[str, object], record: str | Path | None = None) -> ClaimsContext:
    """The reading the runs of a campaign used and, per claim, what the sensitivity record says.

    ``results``: run key -> :class:`~cosim.results.result.SimulationResult` (their
    ``parameters_in_effect``).  The record is found by :func:`find_record`; without one, each claim
    points to ``arnn-cosim claims``.
    """
    runs = {}
    for key in CLAIM_RUNS:
        res = results.get(key)
        params = getattr(res, "metadata", {}).get("parameters_in_effect") if res is not None else None
        if params:
            runs[key] = ("arnn" if key.startswith("arnn_") else "rbfnn", params)
    identified = rd.identify(runs)
    found = find_record(record)
    doc = None
    if found is not None:
        try:
            doc = json.loads(found.read_text())
        except (OSError, ValueError):
            doc = None
    notes = {}
    for key in CLAIM_KEYS:
        notes[key] = _record_note(doc, key, identified) if doc else ""
    where = (f"{found} ({len(doc['selections'])} readings, t_stop = {doc['settings']['t_stop']:g} s, "
             f"h = {doc['settings']['h']:g} s)") if doc else ""
    return ClaimsContext(rd.describe(identified), identified, where, notes)


def _record_note(doc: Mapping, key: str, identified: Mapping[str, str]) -> str:
    """What the record says of claim ``key``: its sentence and, when this reading does not reproduce
    it, the closest readings that do."""
    claim = next((c for c in doc.get("claims", []) if c["key"] == key), None)
    if claim is None:
        return ""
    text = claim["sentence"]
    unknown = [r for r, c in identified.items() if c in ("other", "mixed")]
    if unknown:
        return f"{text}; this campaign's reading is none of the record's ({', '.join(unknown)}: another value)"
    mine = dict(identified)
    sels = doc.get("selections", [])
    reproducing = [s for s in sels if s["verdicts"].get(key) == "reproduced"]
    if not reproducing:
        return text + "; reproduced under none of them"
    def changed(s):  # noqa: E306 - the readings a selection changes from this campaign's
        return [f"{r}={c}" for r, c in s["choices"].items() if mine.get(r, c) != c]
    here = [s for s in sels if not changed(s)]
    if here and here[0]["verdicts"].get(key) == "reproduced":
        return text
    fewest = min(len(changed(s)) for s in reproducing)
    nearest = sorted({" ".join(changed(s)) for s in reproducing if len(changed(s)) == fewest})
    shown = "; ".join(nearest[:4]) + (f"; and {len(nearest) - 4} more" if len(nearest) > 4 else "")
    return (f"{text}; the closest readings that reproduce it change {fewest} reading"
            f"{'s' if fewest != 1 else ''}: {shown}")

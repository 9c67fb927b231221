"""The choices the paper leaves open, as data: each a named reading with its alternatives and their evidence.

The paper's claims (:mod:`cosim.experiments.claims`) are tested on runs whose every number the
paper either prints, prints garbled, or leaves out.  Where a defensible alternative exists, the
choice is a *reading*: a :class:`Reading` with its :class:`Choice` objects, the first being the
project's default, each a set of parameter assignments in the vocabulary of
:mod:`cosim.experiments.parameters` (so ``arnn-cosim run -p ...`` reaches every one of them)
and the evidence for it.

=============  ==========================================  ==========================================
reading        the project's choice (default)              the alternative(s)
=============  ==========================================  ==========================================
``width``      RBF width ``d = 1``                         ``d = 7.07``: the classic examples'
                                                           ``exp(-||x - c||^2 / b^2)``, ``b = 10``
``xi``         ``xi = 0.5`` N m                            ``xi = 0``; ``xi = 2 sqrt(3)`` N m
``lambda2``    ``lambda_q2 = 60`` (first printed), for     40 for both; 40 for the ARNN only; 40 for
               the ARNN and the baseline                   the baseline only (second printed)
``rates``      ``diag(15, 25, 25, 20)`` = ``k_M, k_C,      one rate per joint, ``diag(15, 25, 25)``
               k_G, k_F``                                  for every network, fourth entry dropped
                                                           (``k_joint``: on the servo build, every
                                                           technique off)
``rows``       printed rows = the RBF centres, W(0) = 0    printed rows = the initial weights
``plant``      point masses at the link tips               uniform rods
``baseline``   RBFNN [3] tuned to learn:                   held to the ARNN's printed adaptation
               ``k_W = 100``, ``eta_W = 1e-3``             settings: ``k_W = 25``, ``eta_W = 0.5``
=============  ==========================================  ==========================================

:func:`grid` crosses the readings into :class:`Selection` objects (one choice per reading);
:func:`identify` says which choice of each reading a finished run used, from the parameters in
effect that the run recorded, so that a claims table can state the reading it tested.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from cosim import registry
from cosim.errors import ScenarioError
from cosim.experiments.parameters import catalogue, parse

#: The width of the classic examples, ``b = 10`` in ``exp(-||x - c||^2 / b^2)``, as the ``d`` of (22).
WIDTH_CLASSIC = 10.0 / math.sqrt(2.0)
#: ``||tau_d||`` of the paper's disturbance ``2 sin t`` on each of three joints, at its peak (N m).
XI_DISTURBANCE = 2.0 * math.sqrt(3.0)


@dataclass(frozen=True)
class Choice:
    """One alternative of a reading.

    Parameters
    ----------
    name
        Short name (``"7.07"``), unique within its reading.
    label
        What it is, for tables (``"d = 7.07"``).
    assignments
        Parameter assignments in the vocabulary of :mod:`cosim.experiments.parameters`
        (``"arnn.rbf_width=7.0710678118654755"``); empty for a choice that is the FMUs' default
        values (the reading's ``default``).  A choice of the plant's link model sets no
        assignment here: ``link_model`` gives the plant's values, per run.
    evidence
        Why this reading is defensible: what in the paper or its lineage supports it.
    link_model
        ``"tip"`` or ``"rod"`` for the plant reading (:func:`plant.paper_manipulator`), else
        ``None``.
    arnn_model
        The CLI name of the FMU the ARNN's runs use under this choice, when it is not the paper's
        ``ARNNController`` (``"arnn-servo"``: the servo build, every technique off, which alone has
        the per-joint rates); its assignments to ``arnn`` then go to that FMU.
    """

    name: str
    label: str
    assignments: tuple[str, ...]
    evidence: str
    link_model: str | None = None
    arnn_model: str | None = None


@dataclass(frozen=True)
class Reading:
    """A choice the paper leaves open: its question, where the paper leaves it, and its choices.

    ``choices[0]`` is the project's default (the values the FMUs carry).  ``controllers`` names
    the controllers (CLI names) whose runs the reading changes; ``"plant"`` means every run.
    """

    name: str
    question: str
    paper: str
    choices: tuple[Choice, ...]
    controllers: tuple[str, ...]

    @property
    def default(self) -> Choice:
        return self.choices[0]

    def choice(self, name: str) -> Choice:
        """The choice called ``name``; a :class:`~cosim.errors.ScenarioError` listing them otherwise."""
        for c in self.choices:
            if c.name == name:
                return c
        raise ScenarioError(f"reading {self.name!r} has no choice {name!r}; its choices: "
                            f"{', '.join(c.name for c in self.choices)}")


def _rates(k_M: float, k_C: float, k_G: float, k_F: float, k_joint: str | None = None) -> tuple[str, ...]:
    rates = (f"arnn.k_M={k_M:g}", f"arnn.k_C={k_C:g}", f"arnn.k_G={k_G:g}", f"arnn.k_F={k_F:g}")
    return rates + ((f"arnn.k_joint={k_joint}",) if k_joint is not None else ())


#: The readings, in the order of the module docstring's table (and of every selection).
READINGS: tuple[Reading, ...] = (
    Reading(
        "width", "the width d of the Gaussian basis (22)",
        "never given",
        (Choice("1", "d = 1", ("arnn.rbf_width=1",),
                "on the box |q_i| <= 1 the best node of Xi_M, Xi_G gives at least 0.27 and along the "
                "trajectory the best node of the six-input Xi_C at least 0.077, while the five nodes stay "
                "distinct (d >= 3 makes them nearly collinear)"),
         Choice("7.07", "d = 7.07", (f"arnn.rbf_width={WIDTH_CLASSIC!r}",),
                "the classic partitioned-RBF manipulator examples whose centre rows (-1, -0.5, 0, 0.5, 1) "
                "the paper prints use exp(-||x - c||^2 / b^2) with b = 10, which is d = b / sqrt(2) in (22)")),
        ("arnn",)),
    Reading(
        "xi", "the gain xi of the unit-vector term of the robust term (37)",
        "defined over the unknown ideal weights, xi = sum eta_i ||W_i||^2 / 4",
        (Choice("0.5", "xi = 0.5", ("controller.xi=0.5",),
                "the size of the largest sign-term gain eta_P[1] = 0.5, which the paper did size"),
         Choice("0", "xi = 0", ("controller.xi=0",),
                "the sign term eta_P sgn(z2) alone, with eta_P >= ||Gamma + tau_d|| as the paper requires, "
                "is the robust term; 0 is the least value of an unknown gain"),
         Choice("3.46", "xi = 3.46", (f"controller.xi={XI_DISTURBANCE!r}",),
                "sized to the disturbance the robust term must dominate: ||tau_d|| = 2 sqrt(3) at its peak "
                "(the formula over ideal weights gives over 600 N m for d = 1: the least W_G that "
                "represents gravity along the trajectory alone needs that)")),
        ("arnn", "rbfnn")),
    Reading(
        "lambda2", "the gain lambda_q2 (L2) of the control law (33), the ARNN's and the baseline's",
        "printed twice: lambda_q2 = diag(60, 60, 60), then lambda_q2 = diag(40, 40, 40) on the next line",
        (Choice("60", "L2 = 60", ("arnn.L2=60", "rbfnn.L2=60"),
                "printed first, on the line with lambda_q1; the second line repeats the symbol (a typo); the "
                "baseline shares the ARNN's gain, like for like"),
         Choice("40", "L2 = 40", ("arnn.L2=40", "rbfnn.L2=40"),
                "printed last: a value written over the first; the baseline shares it"),
         Choice("40/60", "ARNN L2 = 40, RBFNN 60", ("arnn.L2=40", "rbfnn.L2=60"),
                "the second line corrects the ARNN's own gain; the baseline, whose gains the paper does not "
                "print, keeps the 60 it was tuned with"),
         Choice("60/40", "ARNN L2 = 60, RBFNN 40", ("arnn.L2=60", "rbfnn.L2=40"),
                "the second line is the gain of the comparison controller [3], which the paper otherwise "
                "leaves out")),
        ("arnn", "rbfnn")),
    Reading(
        "rates", "the adaptation rates of (38)",
        "K_M = K_C = K_G = K_F = diag(15, 25, 25, 20): four entries for three joints",
        (Choice("network", "rates by network", _rates(15, 25, 25, 20),
                "four entries for the four networks: k_M = 15, k_C = 25, k_G = 25, k_F = 20"),
         Choice("joint", "rates by joint", _rates(1, 1, 1, 1, "15,25,25"),
                "the paper calls k_M ... k_F 'positive and diagonal constant matrices' and sets them equal: "
                "one matrix diag(15, 25, 25) over the joints, the fourth entry a stray (run on the servo "
                "build of the ARNN, every technique off: the paper's law with a rate per joint)",
                arnn_model="arnn-servo")),
        ("arnn",)),
    Reading(
        "rows", "what the printed 'initial weight values' rows (-1, -0.5, 0, 0.5, 1) are",
        "W_M (3 x 5), W_C (6 x 5), W_G (3 x 5), W_F (3 x 5), called initial weights",
        (Choice("centres", "rows = centres", ("arnn.W0=0",),
                "their shapes are input dimension x nodes (W_C has six rows for the six inputs of "
                "Xi_C(q, qd)), the centre matrices of the design lineage's code; the weights start at 0"),
         Choice("weights", "rows = initial weights", ("arnn.W0=-1,-0.5,0,0.5,1",),
                "the paper calls them the initial weight values: every weight vector starts at the row "
                "(the -0.5 in the fourth column of three rows read as 0.5); the centres, then not "
                "printed, stay the equally spaced (-1, -0.5, 0, 0.5, 1)")),
        ("arnn",)),
    Reading(
        "plant", "where the link masses sit",
        "not said; the printed G needs point masses at the tips, the printed M's 1/3, 1/12, 1/4 need rods",
        (Choice("tip", "tip masses", (),
                "the only link model whose derived G equals the printed G term for term", link_model="tip"),
         Choice("rod", "uniform rods", (),
                "the printed M's coefficients 1/3, 1/12 and 1/4 are those of uniform slender rods",
                link_model="rod")),
        ("plant",)),
    Reading(
        "baseline", "the adaptation settings of the RBFNN [3] baseline",
        "[3] publishes no code or numbers; the paper gives the ARNN's only",
        (Choice("tuned", "RBFNN tuned", ("rbfnn.k_W=100", "rbfnn.eta_W=0.001"),
                "measured to learn (benchmarks/rbfnn_learning.py): the network carries 93 % of the joint-1 "
                "torque after 2 s; the ARNN's leakage would cap its output near ||Xi||^2 / eta"),
         Choice("held", "RBFNN held", ("rbfnn.k_W=25", "rbfnn.eta_W=0.5"),
                "gains that correspond to the ARNN's where they can: its printed rate 25 (k_C, k_G) and "
                "leakage 0.5")),
        ("rbfnn",)),
)

#: The readings by name.
BY_NAME: Mapping[str, Reading] = {r.name: r for r in READINGS}


def reading(name: str) -> Reading:
    """The reading called ``name``; a :class:`~cosim.errors.ScenarioError` listing them otherwise."""
    try:
        return BY_NAME[name]
    except KeyError:
        raise ScenarioError(f"unknown reading {name!r}; the readings: {', '.join(BY_NAME)}") from None


@dataclass(frozen=True)
class Selection:
    """One choice per reading: ``choices`` are ``(reading name, choice name)`` pairs in
    :data:`READINGS` order."""

    choices: tuple[tuple[str, str], ...]

    def __getitem__(self, name: str) -> Choice:
        return reading(name).choice(dict(self.choices)[name])

    @property
    def label(self) -> str:
        """``"width=1 xi=0.5 ..."``."""
        return " ".join(f"{r}={c}" for r, c in self.choices)

    def assignments(self) -> list[str]:
        """Every assignment of the selected choices, in reading order."""
        return [a for r, c in self.choices for a in reading(r).choice(c).assignments]

    @property
    def link_model(self) -> str:
        return self["plant"].link_model or "tip"

    @property
    def arnn_model(self) -> str:
        """The CLI name of the ARNN FMU the selection's runs use (``"arnn"`` unless a choice says)."""
        return next((self[r].arnn_model for r, _ in self.choices if self[r].arnn_model), "arnn")

    def assignments_for_runs(self) -> list[str]:
        """:meth:`assignments`, those to ``arnn`` aimed at :attr:`arnn_model` (by its model identifier)."""
        if self.arnn_model == "arnn":
            return self.assignments()
        target = registry.controller(self.arnn_model).identifier
        return [f"{target}.{a.split('.', 1)[1]}" if a.startswith("arnn.") else a for a in self.assignments()]

    def differs_from_default(self) -> list[str]:
        """Names of the readings whose choice is not the project's."""
        return [r for r, c in self.choices if reading(r).default.name != c]


DEFAULT = Selection(tuple((r.name, r.default.name) for r in READINGS))


def grid(varied: Iterable[str] | None = None) -> list[Selection]:
    """Every combination of the choices of the ``varied`` readings (default: all of them), the
    others at the project's choice, in a fixed order (the project's own selection first)."""
    names = list(BY_NAME) if varied is None else list(dict.fromkeys(varied))
    for n in names:
        reading(n)
    axes = [[c.name for c in BY_NAME[r].choices] if r in names else [BY_NAME[r].default.name] for r in BY_NAME]
    return [Selection(tuple(zip(BY_NAME, combo))) for combo in itertools.product(*axes)]


def link_model_parameters(link_model: str, mass_factor: float = 1.0) -> dict[str, float]:
    """The plant FMU's ``r_c[k]``, ``I_c[k]`` for ``link_model`` (``I_c`` of links whose masses are
    ``mass_factor`` times the paper's, as the ``mismatch`` scenario makes them)."""
    from plant.paper import paper_manipulator  # the arm's data, only when a plant reading is applied

    arm = paper_manipulator(link_model)
    out = {f"r_c[{k}]": link.r_c for k, link in enumerate(arm.links, start=1)}
    out.update({f"I_c[{k}]": mass_factor * link.I_c for k, link in enumerate(arm.links, start=1)})
    return out


def _matches(choice: Choice, controller: str, values: Mapping[str, Mapping[str, float]], expand) -> bool:
    """Whether a run of ``controller`` (CLI name) whose parameters in effect are ``values``
    (``{"plant": ..., "controller": ...}``) is consistent with ``choice``: every assignment aimed at
    its controller (or at every controller) holds, and for a link model its plant's ``r_c``."""
    if choice.link_model is not None:
        want = link_model_parameters(choice.link_model)
        plant = values.get("plant", {})
        return all(name in plant and _close(plant[name], v) for name, v in want.items() if name.startswith("r_c"))
    for text in choice.assignments:
        if parse(text).target not in (controller, "controller"):
            continue
        for name, v in expand(text).items():
            have = values.get("controller", {}).get(name)
            if have is None or not _close(have, v):
                return False
    return True


def _close(a: float, b: float) -> bool:
    return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=1e-15)


def identify(runs: Mapping[str, tuple[str, Mapping[str, Mapping[str, float]]]],
             readings: Sequence[Reading] = READINGS) -> dict[str, str]:
    """Which choice of each reading the runs used: ``{reading name: choice name}``.

    Parameters
    ----------
    runs
        Run key -> ``(controller CLI name, parameters in effect)`` with the parameters as the
        master records them (``metadata["parameters_in_effect"]``): ``{"plant": {...},
        "controller": {...}}``.

    Returns
    -------
    dict
        A reading gets the first choice every run it applies to is consistent with; ``"mixed"``
        when each run is consistent with some choice but no one choice fits them all (the plant
        changed in one run only); ``"other"`` when some run fits no choice (a value no reading
        has); a reading that applies to none of the runs is left out.
    """
    def expander(controller: str):
        cat = catalogue(registry.controller(controller).identifier)

        def expand(text: str) -> dict[str, float]:
            a = parse(text)
            return cat.expand(a) if cat.has(a.name) else {}
        return expand

    out: dict[str, str] = {}
    for r in readings:
        mine = [(c, v) for c, v in runs.values() if r.controllers == ("plant",) or c in r.controllers]
        if not mine:
            continue
        fits = [[ch.name for ch in r.choices if _matches(ch, c, v, expander(c))] for c, v in mine]
        common = [ch.name for ch in r.choices if all(ch.name in f for f in fits)]
        out[r.name] = common[0] if common else ("mixed" if all(fits) else "other")
    return out


def describe(identified: Mapping[str, str]) -> str:
    """``"d = 1, xi = 0.5, L2 = 60, ..."``: the labels of identified choices (``other``/``mixed`` named)."""
    parts = []
    for r in READINGS:
        name = identified.get(r.name)
        if name is None:
            continue
        if name in ("other", "mixed"):
            parts.append(f"{r.name}: {'another value' if name == 'other' else 'differs between the runs'}")
        else:
            parts.append(r.choice(name).label)
    return ", ".join(parts)

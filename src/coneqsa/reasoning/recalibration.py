"""Recalibration: the reasoner's confidence mapped to the chance it is right, fitted on validation episodes.

The symbolic reasoner states each confidence as a posterior under its datasheet (``perception_model``)
and its commonsense; what neither states (how the map's merge rule miscounts, phantoms that carry the
asked label, rooms of one type the perception cannot tell apart) leaves the posteriors too firm in some
kinds and too timid in others. One logistic curve per question kind in the posterior's logit corrects
that (Platt scaling: Platt 1999; Guo et al. 2017 for modern classifiers): p' = sigmoid(slope * logit(p) +
intercept), applied to the chosen answer's confidence, so the choice and the order of confidences stay.
The Stopping and Finishing thresholds read the recalibrated value, so ``tau_stop`` and ``tau_direct`` mean
a chance of being right.

The curves are data: ``scripts/fit_recalibration.py`` fits them by maximum likelihood on coneqsa's
answers on generated validation splits only (never test), one set per perception profile and
commonsense source, and writes ``data/recalibration.json``. A setting without a fitted set (another
profile, a model's reasoner, a bare ``SymbolicReasoner()``) keeps its posteriors as they are
(``Recalibration.identity()``); docs/design.md §8c says why this is not reading the test houses. A
method may instead carry curves of its own in its spec (``[agent.recalibration]``, the same table by
kind, which ``scripts/fit_recalibration.py --method`` fits).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from types import MappingProxyType
from typing import Any

import numpy as np
from scipy import optimize, special

from coneqsa.errors import Problem, ValidationError

__all__ = ["DATA_FILE", "KINDS", "PlattMap", "Recalibration", "fit_platt", "setting_key"]

#: The shipped curves, in the package's data folder.
DATA_FILE = "recalibration.json"
#: The question kinds a curve may be fitted for (``QuestionView.kind``).
KINDS = ("existence", "counting", "state", "color", "location", "relation")
_EPS = 1e-4
#: The least slope a fitted curve may have.
SLOPE_MIN = 0.05


def setting_key(profile: str, commonsense: bool | str) -> str:
    """The key of a set of curves: the perception profile and the commonsense source (``own``: the
    shipped belief, ``world``: the world's priors, ``none``)."""
    source = "world" if commonsense == "world" else "own" if commonsense else "none"
    return f"{profile}/{source}"


@dataclass(frozen=True, slots=True)
class PlattMap:
    """p' = sigmoid(``slope`` * logit(p) + ``intercept``); ``n`` answers were fitted (0: not fitted).
    A positive slope keeps the order of confidences, so a better-supported answer stays ahead."""

    slope: float = 1.0
    intercept: float = 0.0
    n: int = 0

    def __call__(self, p: float) -> float:
        if self.slope == 1.0 and self.intercept == 0.0:
            return p
        return float(special.expit(self.slope * special.logit(min(max(p, _EPS), 1.0 - _EPS)) + self.intercept))


def fit_platt(confidences: Sequence[float], outcomes: Sequence[bool], ridge: float = 0.5) -> PlattMap:
    """The curve of maximum likelihood for ``outcomes`` (whether each answer was right) given
    ``confidences``, with a Gaussian pull of weight ``ridge`` towards the identity (slope 1, intercept 0)
    so a kind with few answers stays near its posteriors, and a slope of at least ``SLOPE_MIN`` (a curve
    never reverses the order of confidences): a bounded convex problem, solved by L-BFGS-B."""
    if len(confidences) != len(outcomes):
        raise ValueError("confidences and outcomes differ in length")
    x = special.logit(np.clip(np.asarray(confidences, dtype=np.float64), _EPS, 1.0 - _EPS))
    y = np.asarray(outcomes, dtype=np.float64)
    prior = np.array([1.0, 0.0])

    def loss(w: np.ndarray) -> tuple[float, np.ndarray]:
        z = w[0] * x + w[1]
        r = special.expit(z) - y
        value = np.sum(np.logaddexp(0.0, z) - y * z) + 0.5 * ridge * np.sum((w - prior) ** 2)
        return float(value), np.array([r @ x, r.sum()]) + ridge * (w - prior)

    fit = optimize.minimize(loss, prior, jac=True, method="L-BFGS-B", bounds=[(SLOPE_MIN, None), (None, None)],
                            options={"gtol": 1e-10, "ftol": 1e-15, "maxiter": 500})
    return PlattMap(float(fit.x[0]), float(fit.x[1]), len(y))


def _number(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


@dataclass(frozen=True, slots=True)
class Recalibration:
    """The curves of one setting, by question kind (a kind without one keeps its posterior), and where
    they were fitted (``source``)."""

    maps: Mapping[str, PlattMap] = field(default_factory=lambda: MappingProxyType({}))
    source: str = "identity"

    @classmethod
    def identity(cls) -> Recalibration:
        return cls()

    def __call__(self, kind: str, p: float) -> float:
        """The recalibrated chance of ``p`` (a question of ``kind``)."""
        curve = self.maps.get(kind)
        return p if curve is None else curve(p)

    @classmethod
    def from_table(cls, table: Mapping[str, Any], where: str, source: str = "") -> Recalibration:
        """Curves from ``{kind: {"slope": s, "intercept": b, "n": n}}``; every bad entry is reported."""
        problems, maps = [], {}
        for kind, row in table.items():
            if kind not in KINDS:
                problems.append(Problem(where, kind, f"unknown question kind; one of {', '.join(KINDS)}"))
                continue
            if not isinstance(row, Mapping):
                problems.append(Problem(where, kind, "must be a table with slope and intercept"))
                continue
            slope, intercept, n = row.get("slope"), row.get("intercept"), row.get("n", 0)
            before = len(problems)
            if not (_number(slope) and math.isfinite(slope) and slope > 0):
                problems.append(Problem(where, f"{kind}.slope", f"must be a finite number > 0, got {slope!r:.40}"))
            if not (_number(intercept) and math.isfinite(intercept)):
                problems.append(Problem(where, f"{kind}.intercept", f"must be a finite number, got {intercept!r:.40}"))
            if not (isinstance(n, int) and not isinstance(n, bool) and n >= 0):
                problems.append(Problem(where, f"{kind}.n", f"must be a count >= 0, got {n!r:.40}"))
            if len(problems) == before:
                maps[kind] = PlattMap(float(slope), float(intercept), int(n))
        if problems:
            raise ValidationError("invalid recalibration", problems)
        return cls(MappingProxyType(maps), source or where)

    @classmethod
    def shipped(cls, profile: str, commonsense: bool | str) -> Recalibration:
        """The shipped curves of this setting (``setting_key``), or the identity where none were fitted."""
        settings, _ = _shipped_tables()
        return settings.get(setting_key(profile, commonsense), cls.identity())


def read_table_file(text: str, where: str) -> tuple[dict[str, Recalibration], str]:
    """The settings of a recalibration file (``{"fitted_on": ..., "settings": {key: {kind: curve}}}``)."""
    body = json.loads(text)
    settings = body.get("settings") if isinstance(body, dict) else None
    if not isinstance(settings, dict):
        raise ValidationError("invalid recalibration", [Problem(where, "settings", "missing (a table of settings)")])
    source = json.dumps(body.get("fitted_on", {}), sort_keys=True)
    out = {}
    for key, table in settings.items():
        if not isinstance(table, dict):
            raise ValidationError("invalid recalibration", [Problem(where, f"settings.{key}", "must be a table")])
        out[key] = Recalibration.from_table(table, f"{where}: settings.{key}", f"{DATA_FILE} {key}")
    return out, source


@functools.cache
def _shipped_tables() -> tuple[dict[str, Recalibration], str]:
    text = (resources.files("coneqsa") / "data" / DATA_FILE).read_text(encoding="utf-8")
    return read_table_file(text, f"coneqsa/data/{DATA_FILE}")

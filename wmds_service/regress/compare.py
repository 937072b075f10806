"""Judging a case: expectations, direction-aware comparison with the baseline, findings.

Metric keys are the dotted paths of the numeric and true/false leaves of ``metrics.json``
(``errors.ay.rms``, ``workspace.bbox_m.0``, ``finite``) plus two derived keys computed from the
run's signals (sampled every 20 steps, 50 Hz, the frames of the WebSocket stream):

- ``derived.score``: RMS(Δax) + RMS(Δay) + (1 m)·RMS(Δψ̈) [m/s²], the error score of
  ``wmds reproduce`` (paper §4 comparison);
- ``derived.ay_ref_rms``: RMS of the reference's lateral acceleration [m/s²], the scale of the
  paper-findings rule "a setup works when RMS(Δay) < 0.25 x RMS(ay_ref)".

Baseline comparison, per key family (first matching pattern of :data:`RULES` wins). A value is a
regression only when it is *worse* than the baseline by more than the tolerance
``max(rtol * |baseline|, floor)``; ``rtol`` is ``--rtol`` (default 0.05) or the expectation's
``rtol``, ``floor`` an absolute tolerance of the family so that metrics near zero (a standstill's
errors, a latency of 0 ms) do not flag numerical noise:

=========================================  =========  =========================================
key (first match wins)                     better     absolute floor
=========================================  =========  =========================================
``finite``                                 true       (true -> false regresses)
``workspace.exceeds_limit``                false      (false -> true regresses)
``workspace.limit_m``                      ↕          1e-9 m (an input)
``errors.*.latency_ms``                    ↓ ``|x|``  5 ms (a few 1 ms steps, paper §3.3.6)
``errors.*.mean``, ``errors.*.drift_per_min``  ↓ ``|x|``  0.005 m/s² (rad/s²; per min)
``errors.*`` (rms, percentiles, max)       ↓          0.005 m/s² (rad/s²), about 0.5 mg
``derived.score``                          ↓          0.005 m/s²
``reference.*``                            ↕          1e-6 (the scenario's reference: an input)
``*jerk*``, ``*score*``, ``*false_cue*``   ↓          0.005
``tracking.*``                             ↓          0.01 m
``workspace.max_tilt_rad``                 ↓          0.001 rad
``workspace.*`` (extent, area, path)       ↓          0.01 (m, m²)
``actuators.energy_net_j``                 ↓ ``|x|``  1 J
``actuators.friction_utilization*``        ↓          0.001
``actuators.steer_rate*``                  ↓          0.01 rad/s
``actuators.*`` (torque, power, energy)    ↓          1 (N·m, W, J)
anything else (``duration_s``, ...)        ↕          1e-6
=========================================  =========  =========================================

"↓" means smaller is better: a smaller error, less floor, less energy is never a regression.
"↓ |x|": the magnitude of a signed value (mean error, drift, latency, net energy) is compared.
"↕": the value is an input of the run (the scenario's reference, the step), so a change either
way beyond the tolerance means the case no longer runs what the baseline ran and is flagged.
The floors are a choice: below the smallest differences the shipped suites show between two
setups of one scenario (RMS Δay 0.009 vs 0.026 m/s² on sumo-reverse-park; floor use in metres;
torques of 100 N·m, energies of kJ), and above last-digit changes of a platform or library.
"""

from __future__ import annotations

import fnmatch
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from wmds_service.regress.keys import flatten
from wmds_service.regress.suite import Bound, Case, Check, Finding

DEFAULT_RTOL = 0.05


@dataclass(frozen=True, slots=True)
class Rule:
    pattern: str
    direction: str  # "lower", "abs_lower", "both", "true_good", "false_good"
    floor: float


RULES: tuple[Rule, ...] = (
    Rule("finite", "true_good", 0.0),
    Rule("workspace.exceeds_limit", "false_good", 0.0),
    Rule("workspace.limit_m", "both", 1e-9),
    Rule("errors.*.latency_ms", "abs_lower", 5.0),
    Rule("errors.*.mean", "abs_lower", 0.005),
    Rule("errors.*.drift_per_min", "abs_lower", 0.005),
    Rule("errors.*", "lower", 0.005),
    Rule("derived.score", "lower", 0.005),
    Rule("reference.*", "both", 1e-6),
    Rule("*jerk*", "lower", 0.005),
    Rule("*score*", "lower", 0.005),
    Rule("*false_cue*", "lower", 0.005),
    Rule("tracking.*", "lower", 0.01),
    Rule("workspace.max_tilt_rad", "lower", 0.001),
    Rule("workspace.*", "lower", 0.01),
    Rule("actuators.energy_net_j", "abs_lower", 1.0),
    Rule("actuators.friction_utilization*", "lower", 0.001),
    Rule("actuators.steer_rate*", "lower", 0.01),
    Rule("actuators.*", "lower", 1.0),
    Rule("*", "both", 1e-6),
)


def rule_for(key: str) -> Rule:
    for rule in RULES:
        if fnmatch.fnmatchcase(key, rule.pattern):
            return rule
    raise AssertionError("the last rule matches every key")


def derived(metrics: Mapping[str, Any], signals: Mapping[str, Sequence[float]] | None,
            ) -> dict[str, float]:
    """The derived keys of a run (``derived.ay_ref_rms`` needs its signals)."""
    e = metrics["errors"]
    out = {"derived.score": float(e["ax"]["rms"] + e["ay"]["rms"] + 1.0 * e["yaw_acc"]["rms"])}
    if signals is not None and len(signals.get("ay_ref", ())) > 0:
        a = signals["ay_ref"]
        out["derived.ay_ref_rms"] = math.sqrt(sum(x * x for x in a) / len(a))
    return out


def case_values(metrics: Mapping[str, Any],
                signals: Mapping[str, Sequence[float]] | None) -> dict[str, float | bool]:
    """Every metric key of a run with its value."""
    return {**flatten(metrics), **derived(metrics, signals)}


@functools.cache
@dataclass(frozen=True, slots=True)
class Failure:
    """One failed judgement of a case."""

    kind: str  # "expectation", "baseline", "missing", "finding"
    key: str
    message: str


def _fmt(v: float | bool) -> str:
    return str(v).lower() if isinstance(v, bool) else f"{v:.6g}"


def check_expectations(case: Case, values: Mapping[str, float | bool]) -> list[Failure]:
    """Each bound of ``case.expect`` against the run's values."""
    out = []
    for key, b in case.expect.items():
        if key not in values:
            out.append(Failure("missing", key, f"{key}: not in the run's metrics"))
            continue
        v = values[key]
        if b.equals is not None and v != b.equals:
            out.append(Failure("expectation", key,
                               f"{key} = {_fmt(v)}, expected == {_fmt(b.equals)}"))
        if isinstance(v, bool):
            continue
        if b.min is not None and not v >= b.min:  # NaN fails
            out.append(Failure("expectation", key, f"{key} = {_fmt(v)} < min {_fmt(b.min)}"))
        if b.max is not None and not v <= b.max:
            out.append(Failure("expectation", key, f"{key} = {_fmt(v)} > max {_fmt(b.max)}"))
    return out


def tolerance(base: float, rtol: float, floor: float) -> float:
    return max(rtol * abs(base), floor)


def regressed(key: str, value: float | bool, base: float | bool, rtol: float) -> str | None:
    """Why ``value`` is a regression from ``base`` under the key's rule, or None."""
    rule = rule_for(key)
    if rule.direction in ("true_good", "false_good") or isinstance(value, bool) or isinstance(
            base, bool):
        if value == base:
            return None
        good = rule.direction != "false_good"
        if rule.direction in ("true_good", "false_good") and bool(value) == good:
            return None  # changed for the better
        return f"{key} = {_fmt(value)}, baseline {_fmt(base)}"
    v, b = float(value), float(base)
    if not math.isfinite(v):
        return f"{key} = {_fmt(v)}, baseline {_fmt(b)}"
    tol = tolerance(b, rtol, rule.floor)
    if rule.direction == "lower":
        bad = v > b + tol
        bound = f"<= {_fmt(b + tol)}"
    elif rule.direction == "abs_lower":
        bad = abs(v) > abs(b) + tol
        bound = f"|x| <= {_fmt(abs(b) + tol)}"
    else:
        bad = abs(v - b) > tol
        bound = f"within {_fmt(b)} ± {_fmt(tol)}"
    if not bad:
        return None
    return f"{key} = {_fmt(v)} > baseline {_fmt(b)} + tol, bound {bound}" if rule.direction != \
        "both" else f"{key} = {_fmt(v)} changed from baseline {_fmt(b)}, bound {bound}"


def compare_baseline(case: Case, values: Mapping[str, float | bool],
                     base: Mapping[str, float | bool], rtol: float) -> list[Failure]:
    """Every key of the baseline (less those an expectation excludes) against the run."""
    out = []
    for key, b in base.items():
        exp: Bound | None = case.expect.get(key)
        if exp is not None and not exp.baseline:
            continue
        if key not in values:
            out.append(Failure("missing", key, f"{key}: in the baseline, not in the run"))
            continue
        why = regressed(key, values[key], b, exp.rtol if exp is not None and
                        exp.rtol is not None else rtol)
        if why is not None:
            out.append(Failure("baseline", key, why))
    return out


_OPS = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b,
        ">": lambda a, b: a > b, ">=": lambda a, b: a >= b}


def evaluate_check(c: Check, values: Mapping[str, Mapping[str, float | bool]]
                   ) -> tuple[bool, str]:
    """Whether a check holds, and its numbers."""
    a = values.get(c.case, {}).get(c.metric)
    if c.other is not None:
        om = c.other_metric or c.metric
        o = values.get(c.other, {}).get(om)
        rhs_text = f"{_fmt(c.factor)} x {c.other}:{om}" if c.factor != 1.0 else \
            f"{c.other}:{om}"
        rhs = None if o is None else c.factor * float(o)
    else:
        rhs = c.value
        rhs_text = _fmt(c.value) if c.value is not None else "?"
    lhs_text = f"{c.case}:{c.metric}"
    if a is None or rhs is None:
        return False, f"{lhs_text} {c.op} {rhs_text}: value missing"
    ok = bool(_OPS[c.op](float(a), rhs))
    return ok, f"{lhs_text} = {_fmt(float(a))} {c.op} {rhs_text} = {_fmt(rhs)}: " + (
        "holds" if ok else "fails")


def evaluate_finding(f: Finding, values: Mapping[str, Mapping[str, float | bool]]
                     ) -> tuple[bool, list[str]]:
    """Whether a finding is reproduced (all / any of its checks hold), and each check's text."""
    results = [evaluate_check(c, values) for c in f.checks]
    oks = [ok for ok, _ in results]
    return (all(oks) if f.mode == "all" else any(oks)), [text for _, text in results]


@dataclass(slots=True)
class CaseVerdict:
    """A case judged: ``status`` is "pass", "fail" (a regression) or "error" (did not run)."""

    name: str
    status: str
    failures: list[Failure]
    notes: list[str]
    values: dict[str, float | bool]
    error: str | None = None


@dataclass(slots=True)
class FindingVerdict:
    """A finding judged. One with a ``known_failure`` that is not reproduced is reported as
    known, not as a regression; one that is reproduced although marked known gets a note."""

    id: str
    rule: str
    reproduced: bool
    checks: list[str]
    known_failure: str | None = None

    @property
    def bad(self) -> bool:
        return not self.reproduced and self.known_failure is None

    @property
    def label(self) -> str:
        if self.reproduced:
            return "reproduced" + (" (marked known_failure: remove the mark)"
                                   if self.known_failure else "")
        return "NOT reproduced" + (f" (known: {self.known_failure})" if self.known_failure
                                   else "")


def judge_case(case: Case, metrics: Mapping[str, Any] | None,
               signals: Mapping[str, Sequence[float]] | None, error: str | None,
               baseline: Mapping[str, Any] | None, rtol: float) -> CaseVerdict:
    """Expectations, then the baseline (``baseline``: this case's entry, or None)."""
    if error is not None or metrics is None:
        return CaseVerdict(case.name, "error", [], [], {}, error or "no metrics")
    values = case_values(metrics, signals)
    failures = check_expectations(case, values)
    notes = []
    if baseline is None:
        notes.append("no baseline for this case")
    elif baseline.get("spec") != case.spec():
        notes.append("baseline ran another spec (scenario, setup, duration or params): "
                     "not compared; refresh with --update-baseline")
    else:
        failures += compare_baseline(case, values, baseline["values"], rtol)
    return CaseVerdict(case.name, "fail" if failures else "pass", failures, notes, values)

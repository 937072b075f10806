"""Regression suites as data: the TOML model, where shipped suites live, and validation.

A suite file::

    [suite]
    name = "urban"                        # the baseline records it; must be unique
    description = "..."
    duration_s = 20.0                     # optional default for every case [s]

    [suite.expect]                        # optional: expectations of every case
    "finite" = { equals = true }

    [[case]]
    name = "sumo-right-turn/dynCLC"       # optional, default "<scenario>/<setup>"
    scenario = "sumo-right-turn"          # or trajectory = "drive.csv" (relative to the file)
    setup = "dynCLC"
    duration_s = 45.0                     # optional [s]
    params = { "tire.cornering_stiffness_scale" = 0.6 }   # numbers; tire.file a string:
                                          # a shipped tire or a path relative to the file
    expect = { "errors.ay.rms" = { max = 0.3 }, "workspace.max_distance_m" = { rtol = 0.1 } }

    [[finding]]                           # optional: relations between cases (paper findings)
    id = "closed_loop_beats_open_loop"
    rule = "score(xCLC) < score(xOLC)"
    mode = "all"                          # "all" checks must hold, or "any" of them
    # known_failure = "why"               # optional: known not to hold (reported, not failed)
    checks = [
      { case = "tjunction/kinCLC", metric = "derived.score", op = "<", other = "tjunction/kinOLC" },
      { case = "horizontal8/dynCLC", metric = "errors.ay.rms", op = "<", value = 0.5 },
    ]

An expectation names a dotted metric key (see :func:`wmds_service.regress.keys.metric_keys`)
and any of ``min``, ``max`` (absolute bounds), ``equals`` (booleans such as ``finite``), ``rtol``
(this key's tolerance against the baseline instead of ``--rtol``) and ``baseline = false``
(leave this key out of the baseline comparison). A check compares ``case``'s ``metric`` with
``factor`` x ``other``'s metric (``other_metric``, default the same key) or with ``value``.

Every problem is raised as :class:`SuiteError` naming the file, the line, the key and the valid
choices, before anything runs.
"""

from __future__ import annotations

import hashlib
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from plant.resources import package_path

EXIT_OK = 0
EXIT_REGRESSION = 1
EXIT_BAD_INPUT = 2
EXIT_INFRA = 3

SUITE_KEYS = ("name", "description", "duration_s", "expect")
STRING_PARAMS = ("tire.file",)  # the case parameters that take a string
CASE_KEYS = ("name", "scenario", "trajectory", "setup", "duration_s", "params", "expect")
BOUND_KEYS = ("min", "max", "equals", "rtol", "baseline")
FINDING_KEYS = ("id", "rule", "mode", "checks", "known_failure")
CHECK_KEYS = ("case", "metric", "op", "other", "other_metric", "value", "factor")
TOP_KEYS = ("suite", "case", "finding")
OPS = ("<", "<=", ">", ">=")
MODES = ("all", "any")
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.@+/=-]{0,127}$")


class SuiteError(ValueError):
    """A bad suite or baseline file: ``file:line: key: message (valid: ...)``."""

    def __init__(self, file: str | Path, line: int, key: str, message: str,
                 choices: Sequence[str] = ()) -> None:
        self.file = str(file)
        self.line = line
        self.key = key
        self.message = message
        self.choices = tuple(choices)
        where = f"{self.file}:{line}" if line > 0 else self.file
        text = f"{where}: {key}: {message}" if key else f"{where}: {message}"
        if self.choices:
            text += f" (valid: {', '.join(self.choices)})"
        super().__init__(text)


@dataclass(frozen=True, slots=True, kw_only=True)
class Bound:
    """An expectation on one metric key."""

    key: str
    min: float | None = None
    max: float | None = None
    equals: float | bool | None = None
    rtol: float | None = None  # baseline tolerance of this key (None: the run's --rtol)
    baseline: bool = True  # compare this key with the baseline
    line: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class Case:
    """One run of a suite and what it must meet."""

    name: str
    setup: str
    scenario: str | None = None
    trajectory: Path | None = None
    duration_s: float | None = None
    params: Mapping[str, float | str] = field(default_factory=dict)
    expect: Mapping[str, Bound] = field(default_factory=dict)
    line: int = 0

    def spec(self) -> dict[str, Any]:
        """What the case runs (recorded in the baseline, compared on load)."""
        return {"scenario": self.scenario,
                "trajectory": None if self.trajectory is None else self.trajectory.name,
                "setup": self.setup, "duration_s": self.duration_s,
                "params": {k: Path(v).name if isinstance(v, str) else v
                           for k, v in sorted(self.params.items())}}


@dataclass(frozen=True, slots=True, kw_only=True)
class Check:
    """``case.metric op factor * other.other_metric`` or ``case.metric op value``."""

    case: str
    metric: str
    op: str
    other: str | None = None
    other_metric: str | None = None
    value: float | None = None
    factor: float = 1.0
    line: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class Finding:
    id: str
    rule: str
    mode: str
    checks: tuple[Check, ...]
    known_failure: str | None = None  # why this finding is known not to be reproduced
    line: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class Suite:
    name: str
    path: Path
    description: str
    cases: tuple[Case, ...]
    findings: tuple[Finding, ...]
    sha256: str

    def case(self, name: str) -> Case:
        for c in self.cases:
            if c.name == name:
                return c
        raise KeyError(name)


def suite_dir() -> Path:
    """Where the shipped suites live: ``scenarios/suites/``, package data of the data-only
    ``scenarios`` package."""
    return package_path("scenarios", "suites")


def shipped_suites() -> list[str]:
    """Names of the shipped suites (their file stems)."""
    d = suite_dir()
    return sorted(p.stem for p in d.glob("*.toml")) if d.is_dir() else []


def resolve_suite(arg: str) -> Path:
    """``--suite``: a shipped suite's name, or a path to a suite file."""
    shipped = suite_dir() / f"{arg}.toml"
    if "/" not in arg and not arg.endswith(".toml") and shipped.is_file():
        return shipped
    p = Path(arg)
    if p.is_file():
        return p
    raise SuiteError(arg, 0, "--suite", "no such shipped suite or suite file",
                     shipped_suites())


def default_baseline(suite_path: Path) -> Path:
    """A suite's baseline: the JSON file named after it, next to it."""
    return suite_path.with_suffix(".json")


# ---------------------------------------------------------------------------------------------
# line numbers: tomllib keeps none, so the text is scanned for tables and keys


_HEADER_ARRAY = re.compile(r"^\s*\[\[\s*([^\]]+?)\s*\]\]")
_HEADER = re.compile(r"^\s*\[\s*([^\[\]]+?)\s*\]")
_KEY = r"(\"(?:[^\"\\]|\\.)*\"|'[^']*'|[A-Za-z0-9_-]+)"
_KEY_LINE = re.compile(r"^\s*" + _KEY + r"\s*=\s*(.*)$")
_INNER_KEY = re.compile(r"[{,]\s*" + _KEY + r"\s*=")


def _unquote(k: str) -> str:
    return k[1:-1] if len(k) >= 2 and k[0] in "\"'" and k[-1] == k[0] else k


class _Lines:
    """Where each table, key and array element of a suite file starts (1-based lines)."""

    def __init__(self, text: str) -> None:
        self.at: dict[tuple[Any, ...], int] = {}
        counters: dict[tuple[Any, ...], int] = {}
        current: tuple[Any, ...] = ()
        array_key: tuple[Any, ...] | None = None  # inside a multi-line array of this key
        array_index = 0
        for n, raw in enumerate(text.splitlines(), start=1):
            line = raw.split("#", 1)[0] if '"' not in raw and "'" not in raw else raw
            if array_key is not None:
                if line.lstrip().startswith("{"):
                    self._record(array_key + (array_index,), n)
                    self._inner(array_key + (array_index,), line, n)
                    array_index += 1
                if line.strip().startswith("]"):
                    array_key = None
                continue
            m = _HEADER_ARRAY.match(line)
            if m:
                base = self._path(m.group(1), counters, array=True)
                idx = counters.get(base, -1) + 1
                counters[base] = idx
                current = base + (idx,)
                self._record(current, n)
                continue
            m = _HEADER.match(line)
            if m:
                current = self._path(m.group(1), counters)
                self._record(current, n)
                continue
            m = _KEY_LINE.match(line)
            if m:
                key = current + (_unquote(m.group(1)),)
                self._record(key, n)
                value = m.group(2).strip()
                if value.startswith("{"):
                    self._inner(key, value, n)
                elif value.startswith("[") and value.count("[") > value.count("]"):
                    array_key, array_index = key, 0

    def _path(self, dotted: str, counters: dict[tuple[Any, ...], int],
              array: bool = False) -> tuple[Any, ...]:
        """A header's path; parents that are arrays of tables get their latest index (and
        the last part too, unless this is an ``[[array]]`` header itself)."""
        parts = [_unquote(p.strip()) for p in re.findall(r"\"[^\"]*\"|'[^']*'|[^.]+", dotted)]
        path: tuple[Any, ...] = ()
        for i, p in enumerate(parts):
            path += (p,)
            if path in counters and not (array and i == len(parts) - 1):
                path += (counters[path],)
        return path

    def _inner(self, key: tuple[Any, ...], text: str, n: int) -> None:
        for m in _INNER_KEY.finditer(text):
            self._record(key + (_unquote(m.group(1)),), n)

    def _record(self, key: tuple[Any, ...], n: int) -> None:
        self.at.setdefault(key, n)

    def line(self, *path: Any) -> int:
        """The line of ``path`` or of its nearest recorded parent (0: unknown)."""
        p = tuple(path)
        while p:
            if p in self.at:
                return self.at[p]
            p = p[:-1]
        return 0


# ---------------------------------------------------------------------------------------------


class _Reader:
    """Validation with the file and its line map at hand."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.lines = _Lines(text)

    def fail(self, path: tuple[Any, ...], key: str, message: str,
             choices: Sequence[str] = ()) -> SuiteError:
        return SuiteError(self.path, self.lines.line(*path), key, message, choices)

    def table(self, value: Any, path: tuple[Any, ...], key: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(path, key, f"expected a table, got {value!r}")
        return value

    def only(self, table: Mapping[str, Any], allowed: Sequence[str], path: tuple[Any, ...],
             prefix: str) -> None:
        for k in table:
            if k not in allowed:
                raise self.fail(path + (k,), f"{prefix}{k}", "unknown key", allowed)

    def string(self, value: Any, path: tuple[Any, ...], key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(path, key, f"expected a non-empty string, got {value!r}")
        return value

    def number(self, value: Any, path: tuple[Any, ...], key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(path, key, f"expected a number, got {value!r}")
        if not math.isfinite(value):
            raise self.fail(path, key, f"must be finite, got {value!r}")
        return float(value)


def _bounds(r: _Reader, raw: Any, path: tuple[Any, ...], prefix: str,
            keys: Mapping[str, str]) -> dict[str, Bound]:
    """An ``expect`` table: metric key -> Bound. ``keys`` maps valid keys to their kind."""
    table = r.table(raw, path, prefix)
    out: dict[str, Bound] = {}
    for key, spec in table.items():
        kp = path + (key,)
        label = f"{prefix}.{key}"
        if key not in keys:
            raise r.fail(kp, label, "unknown metric key", sorted(keys))
        spec = r.table(spec, kp, label)
        if not spec:
            raise r.fail(kp, label, "an expectation needs at least one bound", BOUND_KEYS)
        r.only(spec, BOUND_KEYS, kp, f"{label}.")
        vals: dict[str, Any] = {}
        for b in ("min", "max", "rtol"):
            if b in spec:
                vals[b] = r.number(spec[b], kp + (b,), f"{label}.{b}")
        if keys[key] == "bool" and ("min" in vals or "max" in vals or "rtol" in vals):
            raise r.fail(kp, label, "a true/false metric takes only 'equals'", ("equals",))
        if "equals" in spec:
            eq = spec["equals"]
            if keys[key] == "bool":
                if not isinstance(eq, bool):
                    raise r.fail(kp, f"{label}.equals", f"expected true or false, got {eq!r}")
                vals["equals"] = eq
            else:
                vals["equals"] = r.number(eq, kp + ("equals",), f"{label}.equals")
        if "baseline" in spec:
            if not isinstance(spec["baseline"], bool):
                raise r.fail(kp, f"{label}.baseline",
                             f"expected true or false, got {spec['baseline']!r}")
            vals["baseline"] = spec["baseline"]
        if vals.get("rtol", 0.0) < 0.0:
            raise r.fail(kp, f"{label}.rtol", f"must be >= 0, got {vals['rtol']!r}")
        if "min" in vals and "max" in vals and vals["min"] > vals["max"]:
            raise r.fail(kp, label, f"min {vals['min']:g} > max {vals['max']:g}")
        out[key] = Bound(key=key, line=r.lines.line(*kp), **vals)
    return out


def _tire_file(r: _Reader, value: str) -> str:
    """``tire.file`` of a case: a shipped tire name as it is, else a path relative to the
    suite file."""
    from plant.plant_tire import shipped_tires

    if value in shipped_tires():
        return value
    return str((r.path.parent / value).resolve())


def _case(r: _Reader, raw: Any, i: int, defaults: Mapping[str, Any],
          keys: Mapping[str, str]) -> Case:
    from wmds_service.errors import InputError
    from wmds_service.runner import list_scenarios, list_setups, prepare_job

    path: tuple[Any, ...] = ("case", i)
    c = r.table(raw, path, f"case[{i}]")
    r.only(c, CASE_KEYS, path, f"case[{i}].")
    has_sc, has_tr = "scenario" in c, "trajectory" in c
    if has_sc == has_tr:
        raise r.fail(path, f"case[{i}]", "give exactly one of 'scenario' and 'trajectory'",
                     ("scenario", "trajectory"))
    if "setup" not in c:
        raise r.fail(path, f"case[{i}].setup", "missing", list_setups())
    setup = r.string(c["setup"], path + ("setup",), f"case[{i}].setup")
    scenario = trajectory = None
    if has_sc:
        scenario = r.string(c["scenario"], path + ("scenario",), f"case[{i}].scenario")
        names = [s.name for s in list_scenarios()]
        if scenario not in names:
            raise r.fail(path + ("scenario",), f"case[{i}].scenario",
                         f"unknown scenario '{scenario}'", names)
    else:
        rel = r.string(c["trajectory"], path + ("trajectory",), f"case[{i}].trajectory")
        trajectory = (r.path.parent / rel).resolve()
        if not trajectory.is_file():
            raise r.fail(path + ("trajectory",), f"case[{i}].trajectory",
                         f"no such file: {trajectory}")
    if setup not in list_setups():
        raise r.fail(path + ("setup",), f"case[{i}].setup", f"unknown setup '{setup}'",
                     list_setups())
    name = c.get("name", f"{scenario or Path(str(c['trajectory'])).stem}/{setup}")
    name = r.string(name, path + ("name",), f"case[{i}].name")
    if not NAME_RE.match(name):
        raise r.fail(path + ("name",), f"case[{i}].name",
                     f"'{name}': letters, digits and _ . @ + / = - only, at most 128")
    duration = c.get("duration_s", defaults.get("duration_s"))
    if duration is not None:
        duration = r.number(duration, path + ("duration_s",), f"case[{i}].duration_s")
    params_raw = r.table(c.get("params", {}), path + ("params",), f"case[{i}].params")
    params: dict[str, float | str] = {}
    for k, v in params_raw.items():
        if k in STRING_PARAMS and isinstance(v, str):
            params[k] = _tire_file(r, v)
        else:
            params[k] = r.number(v, path + ("params", k), f"case[{i}].params.{k}")
    try:
        if scenario is not None:
            prepare_job(scenario, setup, duration, params, allow_tire_paths=True)
        else:
            from wmds_service.runner import prepare_trajectory_job

            assert trajectory is not None
            prepare_trajectory_job(trajectory, setup, duration, params, allow_tire_paths=True)
    except InputError as exc:
        fld = exc.field
        kp = path + (("params", fld[len("params."):]) if fld.startswith("params.") else (fld,))
        raise r.fail(kp, f"case[{i}].{fld}", exc.message, exc.choices) from exc
    expect = dict(defaults.get("expect", {}))
    if "expect" in c:
        expect.update(_bounds(r, c["expect"], path + ("expect",), f"case[{i}].expect", keys))
    return Case(name=name, setup=setup, scenario=scenario, trajectory=trajectory,
                duration_s=duration, params=params, expect=expect, line=r.lines.line(*path))


def _finding(r: _Reader, raw: Any, j: int, cases: Mapping[str, Case],
             keys: Mapping[str, str]) -> Finding:
    path: tuple[Any, ...] = ("finding", j)
    f = r.table(raw, path, f"finding[{j}]")
    r.only(f, FINDING_KEYS, path, f"finding[{j}].")
    for k in ("id", "checks"):
        if k not in f:
            raise r.fail(path, f"finding[{j}].{k}", "missing")
    fid = r.string(f["id"], path + ("id",), f"finding[{j}].id")
    rule = r.string(f.get("rule", fid), path + ("rule",), f"finding[{j}].rule")
    mode = f.get("mode", "all")
    if mode not in MODES:
        raise r.fail(path + ("mode",), f"finding[{j}].mode", f"unknown mode {mode!r}", MODES)
    if not isinstance(f["checks"], list) or not f["checks"]:
        raise r.fail(path + ("checks",), f"finding[{j}].checks", "expected a non-empty list")
    checks = []
    numeric = sorted(k for k, kind in keys.items() if kind == "number")
    for i, raw_c in enumerate(f["checks"]):
        cp = path + ("checks", i)
        label = f"finding[{j}].checks[{i}]"
        c = r.table(raw_c, cp, label)
        r.only(c, CHECK_KEYS, cp, f"{label}.")
        for k in ("case", "metric", "op"):
            if k not in c:
                raise r.fail(cp, f"{label}.{k}", "missing")
        for k in ("case", "other"):
            if k in c and c[k] not in cases:
                raise r.fail(cp + (k,), f"{label}.{k}", f"unknown case {c[k]!r}", list(cases))
        for k in ("metric", "other_metric"):
            if k in c and c[k] not in numeric:
                raise r.fail(cp + (k,), f"{label}.{k}", f"unknown metric key {c[k]!r}",
                             numeric)
        if c["op"] not in OPS:
            raise r.fail(cp + ("op",), f"{label}.op", f"unknown operator {c['op']!r}", OPS)
        if ("other" in c) == ("value" in c):
            raise r.fail(cp, label, "give exactly one of 'other' and 'value'",
                         ("other", "value"))
        value = r.number(c["value"], cp + ("value",), f"{label}.value") if "value" in c \
            else None
        factor = r.number(c.get("factor", 1.0), cp + ("factor",), f"{label}.factor")
        checks.append(Check(case=c["case"], metric=c["metric"], op=c["op"],
                            other=c.get("other"), other_metric=c.get("other_metric"),
                            value=value, factor=factor, line=r.lines.line(*cp)))
    known = None
    if "known_failure" in f:
        known = r.string(f["known_failure"], path + ("known_failure",),
                         f"finding[{j}].known_failure")
    return Finding(id=fid, rule=rule, mode=mode, checks=tuple(checks), known_failure=known,
                   line=r.lines.line(*path))


def load_suite(path: Path | str) -> Suite:
    """Read and validate a suite file; every problem raises :class:`SuiteError`."""
    from wmds_service.regress.keys import metric_keys

    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SuiteError(path, 0, "", f"cannot read: {exc.strerror or exc}") from exc
    try:
        text = data.decode("utf-8")
        doc = tomllib.loads(text)
    except UnicodeDecodeError as exc:
        raise SuiteError(path, 0, "", f"not UTF-8 text: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"\(at line (\d+), column \d+\)", str(exc))
        raise SuiteError(path, int(m.group(1)) if m else 0, "",
                         f"TOML syntax: {exc}") from exc
    r = _Reader(path, text)
    r.only(doc, TOP_KEYS, (), "")
    keys = metric_keys()
    head = r.table(doc.get("suite"), ("suite",), "suite") if "suite" in doc else None
    if head is None:
        raise SuiteError(path, 1, "suite", "missing [suite] table with 'name'")
    r.only(head, SUITE_KEYS, ("suite",), "suite.")
    if "name" not in head:
        raise r.fail(("suite",), "suite.name", "missing")
    name = r.string(head["name"], ("suite", "name"), "suite.name")
    if not NAME_RE.match(name) or "/" in name:
        raise r.fail(("suite", "name"), "suite.name",
                     f"'{name}': letters, digits and _ . @ + = - only")
    description = str(head.get("description", ""))
    defaults: dict[str, Any] = {}
    if "duration_s" in head:
        defaults["duration_s"] = r.number(head["duration_s"], ("suite", "duration_s"),
                                          "suite.duration_s")
    if "expect" in head:
        defaults["expect"] = _bounds(r, head["expect"], ("suite", "expect"), "suite.expect",
                                     keys)
    raw_cases = doc.get("case", [])
    if not isinstance(raw_cases, list) or not raw_cases:
        raise SuiteError(path, r.lines.line("case"), "case",
                         "a suite needs at least one [[case]]")
    cases: dict[str, Case] = {}
    for i, raw in enumerate(raw_cases):
        case = _case(r, raw, i, defaults, keys)
        if case.name in cases:
            first = cases[case.name].line
            raise r.fail(("case", i, "name") if "name" in raw else ("case", i),
                         f"case[{i}].name",
                         f"duplicate case name '{case.name}' (first at line {first})")
        cases[case.name] = case
    raw_findings = doc.get("finding", [])
    if not isinstance(raw_findings, list):
        raise SuiteError(path, r.lines.line("finding"), "finding", "expected [[finding]]")
    findings = [_finding(r, raw, j, cases, keys) for j, raw in enumerate(raw_findings)]
    ids = [f.id for f in findings]
    for j, fid in enumerate(ids):
        if fid in ids[:j]:
            raise r.fail(("finding", j, "id"), f"finding[{j}].id", f"duplicate id '{fid}'")
    return Suite(name=name, path=path, description=description, cases=tuple(cases.values()),
                 findings=tuple(findings), sha256=hashlib.sha256(data).hexdigest())

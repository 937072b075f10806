"""The target launcher: results and every way a child can fail, seen from the parent."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from wmds_service.processes import ChildFailed, parse_target, run_python, run_target

TARGETS = '''
import os
import sys
import time

import numpy as np


def ok(n):
    return {"ramp": np.arange(n, dtype=np.float64) / 3.0, "label": np.array("ego"),
            "count": n}


def boom(what):
    raise ValueError(f"bad {what}")


def own_message():
    raise RuntimeError("the simulator says no")


def die():
    print("about to die", file=sys.stderr)
    os._exit(7)


def slow():
    time.sleep(60)


def not_a_mapping():
    return 5
'''


@pytest.fixture(scope="module")
def targets(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("targets")
    (folder / "wmds_test_targets.py").write_text(textwrap.dedent(TARGETS))
    return folder


def _run(folder: Path, fn: str, timeout_s: float = 120.0, **kwargs: object):  # noqa: ANN202
    return run_target(f"wmds_test_targets:{fn}", kwargs, timeout_s=timeout_s,
                      extra_path=[folder])


@pytest.mark.parametrize("good", ["m:f", "a.b.c:f_2", "_x.y:_z"])
def test_a_target_is_module_colon_function(good: str) -> None:
    assert parse_target(good) == tuple(good.split(":"))


@pytest.mark.parametrize("bad", ["nocolon", "a:b:c", "a.:f", ":f", "m:", "1m:f", "m:f()",
                                 "a b:f", ""])
def test_a_malformed_target_is_refused_before_any_child_starts(bad: str) -> None:
    with pytest.raises(ValueError) as err:
        run_target(bad)
    assert str(err.value) == f"target {bad!r} is not of the form 'package.module:function'"


def test_kwargs_must_be_json() -> None:
    with pytest.raises(ValueError, match="kwargs must be plain JSON"):
        run_target("json:dumps", {"obj": object()})
    with pytest.raises(ValueError, match="kwargs must be plain JSON"):
        run_target("json:dumps", {"obj": float("nan")})


def test_the_result_comes_back_exactly(targets: Path) -> None:
    out = _run(targets, "ok", n=7)
    assert set(out) == {"ramp", "label", "count"}
    assert out["ramp"].dtype == np.float64
    assert out["ramp"].tobytes() == (np.arange(7, dtype=np.float64) / 3.0).tobytes()
    assert str(out["label"]) == "ego" and int(out["count"]) == 7


def test_a_target_that_raises_is_a_clear_error_in_the_parent(targets: Path) -> None:
    with pytest.raises(ChildFailed) as err:
        _run(targets, "boom", what="input")
    exc = err.value
    assert (exc.reason, exc.returncode) == ("raised", 3)
    # not a RuntimeError: type, message and where it was raised
    line = TARGETS.splitlines().index('    raise ValueError(f"bad {what}")') + 1
    assert exc.detail == f"ValueError: bad input (in wmds_test_targets.py:{line})"
    assert str(exc) == f"wmds_test_targets:boom raised: {exc.detail}"
    with pytest.raises(ChildFailed) as err:
        _run(targets, "own_message")
    assert err.value.detail == "the simulator says no"  # a RuntimeError carries its context
    # the parent goes on: the next child runs
    assert int(_run(targets, "ok", n=2)["count"]) == 2


def test_a_child_that_dies_reports_its_status_and_stderr(targets: Path) -> None:
    with pytest.raises(ChildFailed) as err:
        _run(targets, "die")
    assert (err.value.reason, err.value.returncode) == ("exited", 7)
    assert err.value.detail.splitlines()[-1] == "about to die"


def test_a_child_past_its_time_limit_is_stopped(targets: Path) -> None:
    with pytest.raises(ChildFailed) as err:
        _run(targets, "slow", timeout_s=1.0)
    assert err.value.reason == "timeout"
    assert str(err.value) == "wmds_test_targets:slow: did not finish within 1 s"


@pytest.mark.parametrize(("fn", "detail"), [
    ("missing", "ValueError: module 'wmds_test_targets' has no function 'missing'"),
    ("not_a_mapping", "TypeError: wmds_test_targets:not_a_mapping returned int, not a "
                      "mapping of arrays"),
])
def test_a_target_that_is_not_a_function_of_arrays_is_reported(targets: Path, fn: str,
                                                               detail: str) -> None:
    with pytest.raises(ChildFailed) as err:
        _run(targets, fn)
    assert err.value.reason == "raised" and err.value.detail.startswith(detail)


def test_a_target_module_that_cannot_be_imported_is_reported() -> None:
    with pytest.raises(ChildFailed) as err:
        run_target("wmds_no_such_module:f")
    assert err.value.reason == "raised"
    assert err.value.detail.startswith("ValueError: cannot import module 'wmds_no_such_module' "
                                       "of target wmds_no_such_module:f: No module named")


def test_the_child_entry_imports_nothing_of_what_it_runs() -> None:
    code = ("import sys, wmds_service.processes.child; "
            "print(sorted(m for m in sys.modules if m.startswith(('wmds_service.', 'plant', "
            "'api'))))")
    proc = run_python(["-c", code], timeout_s=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(["wmds_service.processes", "wmds_service.processes.child",
                                       "wmds_service.processes.env",
                                       "wmds_service.processes.launcher"])

"""Judging: expectations, the direction-aware baseline rules (rtol, absolute floor), findings,
metric keys against a real metrics document."""

from __future__ import annotations

import math

import pytest

from wmds_service.regress.compare import (
    DEFAULT_RTOL,
    case_values,
    check_expectations,
    compare_baseline,
    evaluate_finding,
    judge_case,
    regressed,
    rule_for,
)
from wmds_service.regress.keys import flatten, metric_keys
from wmds_service.regress.suite import Bound, Case, Check, Finding
from wmds_service.runner import prepare_job, run_job


def _case(**expect: Bound) -> Case:
    return Case(name="c", setup="dynCLC", scenario="horizontal8", expect=expect)


def test_flatten_takes_numbers_bools_and_list_items_and_skips_strings_and_overrides():
    doc = {"scenario": "x", "finite": True, "overrides": {"a": 1.0},
           "errors": {"ay": {"unit": "m/s^2", "rms": 0.25}}, "workspace": {"bbox_m": [3, 4.5]}}
    assert flatten(doc) == {"finite": True, "errors.ay.rms": 0.25, "workspace.bbox_m.0": 3.0,
                            "workspace.bbox_m.1": 4.5}


def test_metric_keys_are_the_leaves_of_a_real_run_and_values_cover_them():
    keys = metric_keys()
    for k in ("errors.ax.rms", "errors.yaw_acc.latency_ms", "workspace.max_distance_m",
              "workspace.bbox_m.1", "workspace.exceeds_limit", "tracking.path_deviation_max_m",
              "actuators.energy_j", "reference.jerk_p99_abs", "derived.score"):
        assert k in keys, k
    assert keys["finite"] == "bool" and keys["errors.ay.rms"] == "number"
    assert not any(k.startswith("overrides") or k.endswith(".unit") for k in keys)
    _, m = run_job(prepare_job("tjunction", "kinOLC", 0.5, {}))
    sig = {"ay_ref": [3.0, -4.0]}
    values = case_values(m, sig)
    e = m["errors"]
    assert values["derived.score"] == pytest.approx(
        e["ax"]["rms"] + e["ay"]["rms"] + e["yaw_acc"]["rms"], rel=1e-12)
    assert values["derived.ay_ref_rms"] == pytest.approx(math.sqrt(12.5))
    assert set(values) <= set(keys)


@pytest.mark.parametrize(("key", "direction"), [
    ("errors.ay.rms", "lower"), ("errors.ax.p95_abs", "lower"),
    ("errors.ay.mean", "abs_lower"), ("errors.ay.drift_per_min", "abs_lower"),
    ("errors.yaw_acc.latency_ms", "abs_lower"), ("derived.score", "lower"),
    ("tracking.path_deviation_max_m", "lower"), ("workspace.hull_area_m2", "lower"),
    ("actuators.energy_j", "lower"), ("actuators.energy_net_j", "abs_lower"),
    ("reference.jerk_p99_abs", "both"), ("duration_s", "both"), ("finite", "true_good"),
    ("workspace.exceeds_limit", "false_good"), ("perception.false_cue_rate", "lower"),
    ("perception.jerk_p99", "lower"),
])
def test_each_key_family_has_its_direction(key, direction):
    assert rule_for(key).direction == direction


def test_a_smaller_error_is_never_a_regression():
    assert regressed("errors.ay.rms", 0.01, 0.30, DEFAULT_RTOL) is None
    assert regressed("errors.ay.rms", 0.0, 100.0, 0.0) is None
    assert regressed("derived.score", 0.1, 5.0, 0.0) is None
    assert regressed("errors.ay.mean", 0.05, -0.4, 0.0) is None  # |x| smaller, sign flipped


def test_a_larger_error_regresses_beyond_rtol_only():
    base = 0.30
    assert regressed("errors.ay.rms", base * 1.049, base, 0.05) is None
    why = regressed("errors.ay.rms", base * 1.051, base, 0.05)
    assert why is not None and "errors.ay.rms = 0.3153" in why and "baseline 0.3" in why
    assert "<= 0.315" in why
    assert regressed("errors.ay.rms", base * 1.09, base, 0.10) is None  # looser rtol
    assert regressed("errors.ay.mean", -0.5, 0.4, 0.05) is not None  # |x| grew


def test_the_absolute_floor_keeps_noise_near_zero_out():
    # a standstill error of 1e-6 growing to 0.004 m/s^2: below the 0.005 floor
    assert regressed("errors.ay.rms", 0.004, 1e-6, 0.05) is None
    assert regressed("errors.ay.rms", 0.0051, 0.0, 0.05) is not None
    # latency: one or four 1 ms steps of jitter are under the 5 ms floor, 6 ms is not
    assert regressed("errors.ax.latency_ms", 4.0, 0.0, 0.05) is None
    assert regressed("errors.ax.latency_ms", -6.0, 0.0, 0.05) is not None


def test_inputs_are_flagged_either_way_and_bools_by_their_good_value():
    assert regressed("reference.ay_max_abs", 2.0, 2.5, 0.05) is not None  # smaller: changed
    assert regressed("reference.ay_max_abs", 2.55, 2.5, 0.05) is None
    assert regressed("finite", False, True, 0.05) is not None
    assert regressed("finite", True, False, 0.05) is None
    assert regressed("workspace.exceeds_limit", True, False, 0.05) is not None
    assert regressed("workspace.exceeds_limit", False, True, 0.05) is None
    assert regressed("errors.ay.rms", math.nan, 0.3, 0.05) is not None


def test_expectations_min_max_equals_name_metric_value_and_bound():
    c = _case(**{"errors.ay.rms": Bound(key="errors.ay.rms", max=0.3),
                 "workspace.max_distance_m": Bound(key="workspace.max_distance_m", min=1.0),
                 "finite": Bound(key="finite", equals=True)})
    ok = {"errors.ay.rms": 0.3, "workspace.max_distance_m": 1.0, "finite": True}
    assert check_expectations(c, ok) == []
    bad = check_expectations(c, {"errors.ay.rms": 0.31, "workspace.max_distance_m": 0.5,
                                 "finite": False})
    assert [f.message for f in bad] == ["errors.ay.rms = 0.31 > max 0.3",
                                        "workspace.max_distance_m = 0.5 < min 1",
                                        "finite = false, expected == true"]
    assert check_expectations(c, {**ok, "errors.ay.rms": math.nan})[0].key == "errors.ay.rms"


def test_baseline_comparison_uses_per_key_rtol_and_exclusions():
    c = _case(**{"errors.ax.rms": Bound(key="errors.ax.rms", rtol=0.5),
                 "errors.yaw_acc.rms": Bound(key="errors.yaw_acc.rms", baseline=False)})
    base = {"errors.ax.rms": 1.0, "errors.ay.rms": 1.0, "errors.yaw_acc.rms": 1.0,
            "tracking.path_deviation_max_m": 2.0}
    now = {"errors.ax.rms": 1.4, "errors.ay.rms": 1.06, "errors.yaw_acc.rms": 9.0}
    fails = compare_baseline(c, now, base, 0.05)
    assert [(f.kind, f.key) for f in fails] == [("baseline", "errors.ay.rms"),
                                                ("missing", "tracking.path_deviation_max_m")]


def test_judge_case_compares_only_a_baseline_of_the_same_spec():
    _, m = run_job(prepare_job("horizontal8", "dynCLC", 0.5, {}))
    c = Case(name="c", setup="dynCLC", scenario="horizontal8", duration_s=0.5)
    values = case_values(m, None)
    better = {k: (v * 2 if k == "errors.ay.rms" else v) for k, v in values.items()}
    worse = {k: (v / 2 if k == "errors.ay.rms" else v) for k, v in values.items()}
    assert judge_case(c, m, None, None, {"spec": c.spec(), "values": better}, 0.05).status \
        == "pass"
    v = judge_case(c, m, None, None, {"spec": c.spec(), "values": worse}, 0.05)
    assert v.status == "fail" and [f.key for f in v.failures] == ["errors.ay.rms"]
    other = {**c.spec(), "duration_s": 9.0}
    v = judge_case(c, m, None, None, {"spec": other, "values": worse}, 0.05)
    assert v.status == "pass" and "another spec" in v.notes[0]
    assert judge_case(c, None, None, "boom", None, 0.05).status == "error"


def test_findings_all_and_any_with_factor_and_other_metric():
    values = {"a": {"derived.score": 1.0, "errors.ay.rms": 0.3, "derived.ay_ref_rms": 1.0},
              "b": {"derived.score": 2.0}}
    lt = Check(case="a", metric="derived.score", op="<", other="b")
    ratio = Check(case="a", metric="derived.score", op=">", other="b", factor=0.6)
    works = Check(case="a", metric="errors.ay.rms", op="<", other="a",
                  other_metric="derived.ay_ref_rms", factor=0.25)
    assert evaluate_finding(Finding(id="f", rule="r", mode="all", checks=(lt,)), values)[0]
    ok, texts = evaluate_finding(Finding(id="f", rule="r", mode="all", checks=(lt, ratio)),
                                 values)
    assert not ok and texts[1] == "a:derived.score = 1 > 0.6 x b:derived.score = 1.2: fails"
    assert evaluate_finding(Finding(id="f", rule="r", mode="any", checks=(lt, ratio)),
                            values)[0]
    ok, texts = evaluate_finding(Finding(id="f", rule="r", mode="all", checks=(works,)), values)
    assert not ok and "0.3 < 0.25 x a:derived.ay_ref_rms = 0.25" in texts[0]
    missing = Check(case="c", metric="derived.score", op="<", value=1.0)
    ok, texts = evaluate_finding(Finding(id="f", rule="r", mode="any", checks=(missing,)),
                                 values)
    assert not ok and "value missing" in texts[0]

"""benchmarks/urban_jerk.py --perturb: which runs the robustness check makes."""

from __future__ import annotations

import pytest

from benchmarks.urban_jerk import PERTURB_KEYS, perturbed_params


def test_perturbed_params_move_each_key_by_one_percent_from_the_defaults() -> None:
    runs = perturbed_params({})
    assert runs[0] == {}
    assert len(runs) == 1 + 2 * len(PERTURB_KEYS)
    moved = [(k, v) for r in runs[1:] for k, v in r.items()]
    assert [k for k, _ in moved] == [k for k in PERTURB_KEYS for _ in range(2)]
    # control_default.toml: tau_v 3 s, tau_d 5 s, tilt rate 0.1 rad/s
    assert [v for _, v in moved] == pytest.approx([2.97, 3.03, 4.95, 5.05, 0.099, 0.101])


def test_perturbed_params_start_from_the_given_values_and_keep_the_others() -> None:
    base = {"washout.tau_v_s": 4.0, "pi.ki_ax_1_s": 5.0, "workspace.limit_m": 10.0}
    runs = perturbed_params(base)
    assert runs[0] == base
    assert runs[1]["washout.tau_v_s"] == pytest.approx(3.96)
    assert runs[2]["washout.tau_v_s"] == pytest.approx(4.04)
    assert all(r["pi.ki_ax_1_s"] == 5.0 and r["workspace.limit_m"] == 10.0 for r in runs)
    assert runs[3]["washout.tau_v_s"] == 4.0

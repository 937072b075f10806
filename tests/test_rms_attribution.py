"""benchmarks/rms_attribution.py: the window split of the extra squared error."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.rms_attribution import windows


def _run(t: np.ndarray, e: np.ndarray, speed: float, mis: np.ndarray) -> dict[str, np.ndarray]:
    return {"t": t, "ay": e, "speed": np.full_like(t, speed), "mis": mis}


def test_windows_split_the_extra_squared_error_and_report_gate_and_gain() -> None:
    t = np.arange(0.0, 3.0, 0.01)
    zero = np.zeros_like(t)
    e_after = np.where((t >= 1.0) & (t < 2.0), 2.0, 0.0) + np.where(t >= 2.0, 1.0, 0.0)
    mis = np.where(t >= 2.0, 0.2, 0.0)  # beyond pi.realign_angle_rad (0.1): the gate shut
    before = _run(t, zero, 1.5, zero)
    after = _run(t, e_after, 1.5, mis)
    sched = _run(t, np.where((t >= 1.0) & (t < 2.0), 1.0, 0.0), 1.5, zero)
    rows = windows(before, after, sched, "ay", 3)
    assert [r["t0"] for r in rows] == [0.0, 1.0, 2.0]
    # squared error 4 over window 1 and 1 over window 2: shares 0.8 and 0.2 of the total
    assert [r["share"] for r in rows] == pytest.approx([0.0, 0.8, 0.2])
    assert sum(r["share"] for r in rows) == pytest.approx(1.0)
    assert rows[1]["share_schedule"] == pytest.approx(0.2)
    # 1.5 m/s against pi.ki_full_speed_m_s = 3 m/s: half the gain while the gate is open
    assert rows[0]["ki_factor"] == pytest.approx(0.5)
    assert rows[2]["ki_factor"] == pytest.approx(0.0)
    assert rows[2]["gate_closed_s"] == pytest.approx(1.0, abs=0.011)
    assert rows[0]["gate_closed_s"] == 0.0
    assert rows[1]["rms_after"] == pytest.approx(2.0)
    assert rows[2]["mis_max"] == pytest.approx(0.2)


def test_windows_keep_the_largest_shares_in_time_order() -> None:
    t = np.arange(0.0, 4.0, 0.01)
    zero = np.zeros_like(t)
    e = np.select([t < 1.0, t < 2.0, t < 3.0], [1.0, 3.0, 0.5], 2.0)
    rows = windows(_run(t, zero, 1.0, zero), _run(t, e, 1.0, zero), _run(t, zero, 1.0, zero),
                   "ay", 2)
    assert [r["t0"] for r in rows] == [1.0, 3.0]

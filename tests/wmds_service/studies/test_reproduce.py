"""``wmds reproduce``: the paper's comparison (§4) and the findings this model reproduces."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest


def test_reproduce_findings(tmp_path: Path) -> None:
    """The full paper comparison: report structure, and the findings this model reproduces
    (a regression guard: a change that flips one of them must say so)."""
    from wmds_service.studies.reproduce import reproduce

    res = reproduce(tmp_path, workers=2, progress=False)
    report = json.loads((tmp_path / "report.json").read_text())
    assert len(report["runs"]) == 3 * 4 + 3 * 4
    c_alphas = sorted({r["cornering_stiffness_n_per_rad"] for r in report["runs"]})
    assert c_alphas == pytest.approx([16000.0, 40000.0, 67000.0, 93800.0])
    found = {f["id"]: f["reproduced"] for f in report["findings"]}
    assert found == {
        "closed_loop_beats_open_loop": True,
        "dynamic_beats_kinematic_on_horizontal8": True,
        "kinOLC_drifts_dynCLC_does_not": True,
        "higher_dynamics_raise_errors": True,
        "stiffer_tire_changes_little": True,
        "40kN_works_closed_loop_not_open_loop": True,
        "16kN_fails_even_closed_loop": False,  # see README: this model's dynCLC copes
    }
    assert "| horizontal8 | 67 | dynCLC |" in res["table"]
    for fig in ("fig11_tjunction_cdf.png", "fig12_horizontal8_cdf.png",
                "fig13_kin_vs_dyn_olc.png", "fig14_speed_cdf.png"):
        assert (tmp_path / fig).stat().st_size > 10_000
    assert np.isfinite([r["metrics"]["errors"]["ay"]["rms"] for r in report["runs"]]).all()

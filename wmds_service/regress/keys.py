"""The metric keys a suite may name: the dotted leaves of a run's metrics.json plus the
derived keys. Apart from the suite model and the comparison, so both can use it."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

DERIVED_KEYS = ("derived.score", "derived.ay_ref_rms")
SKIPPED_ROOTS = ("overrides",)  # inputs echoed back, not results


def flatten(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, float | bool]:
    """Numeric and true/false leaves of a metrics document under dotted keys."""
    out: dict[str, float | bool] = {}
    for k, v in metrics.items():
        key = f"{prefix}{k}"
        if not prefix and k in SKIPPED_ROOTS:
            continue
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        elif isinstance(v, list | tuple):
            for i, item in enumerate(v):
                if isinstance(item, bool) or isinstance(item, int | float):
                    out[f"{key}.{i}"] = item if isinstance(item, bool) else float(item)
        elif isinstance(v, bool):
            out[key] = v
        elif isinstance(v, int | float):
            out[key] = float(v)
    return out


def metric_keys() -> dict[str, str]:
    """Valid metric keys -> ``"number"`` or ``"bool"``: the keys of a 10 ms probe run (with a
    workspace limit, so the limit keys appear) and the derived keys."""
    from wmds_service.runner import prepare_job, run_job

    job = prepare_job("standstill", "dynCLC", 0.01, {"workspace.limit_m": 100.0})
    _, metrics = run_job(job)
    keys = {k: "bool" if isinstance(v, bool) else "number"
            for k, v in flatten(metrics).items()}
    keys.update({k: "number" for k in DERIVED_KEYS})
    return keys

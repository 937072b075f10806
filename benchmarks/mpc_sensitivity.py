"""How far the issue #15 targets of the model-predictive MCA move under a negligible change.

    PYTHONPATH=. .venv/bin/python benchmarks/mpc_sensitivity.py [--delta 1e-4]
        [--scenarios a,b] [--limit 10] [--set mca.key=value ...] [--json out.json]

Every SUMO and highway-env scenario (or ``--scenarios``) runs once with the classical MCA and
then with the MPC, with and without preview, at ``mca.w_perceived`` times 1, 1 + delta and
1 - delta (``--set`` adds parameters to every MPC run: a candidate change is judged over the
same draws). A relative change of 1e-4 of one cost weight changes the optimal plan by about as
much, so whatever moves beyond that is the closed loop's own sensitivity, not a better or worse
MCA. Per draw: the target counts of ``wmds compare-cueing`` (with preview >= 30 % lower score,
false-cue seconds not higher; without preview not worse; no run outside the hall) and the score
sums; per scenario: the spread of each variant's score over the draws.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from wmds_service.cli.command import parse_set
from wmds_service.errors import InputError
from wmds_service.runner import prepare_job, run_job
from wmds_service.studies.compare_cueing import (
    SCORE_REDUCTION_TARGET,
    _row,
    default_scenarios,
)


def _run(name: str, params: dict[str, Any], limit_m: float) -> dict[str, Any]:
    _, metrics = run_job(prepare_job(name, "dynCLC", None,
                                     {**params, "workspace.limit_m": limit_m}))
    return _row(metrics, 1.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--delta", type=float, default=1e-4)
    ap.add_argument("--scenarios", default="")
    ap.add_argument("--limit", type=float, default=10.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--json", default="")
    args = ap.parse_args()
    try:
        extra = parse_set(args.set)
    except InputError as exc:
        ap.error(str(exc))
    names = args.scenarios.split(",") if args.scenarios else default_scenarios()
    factors = (1.0, 1.0 + args.delta, 1.0 - args.delta)
    out: dict[str, Any] = {"delta": args.delta, "set": extra, "scenarios": {}}
    counts = [{"30": 0, "cues": 0, "nopreview": 0, "hall": 0, "sum_mpc": 0.0,
               "sum_nopreview": 0.0} for _ in factors]
    for name in names:
        cl = _run(name, {"mca.mode": "classical"}, args.limit)
        runs: dict[str, list[float]] = {"mpc": [], "mpc_nopreview": []}
        for i, fac in enumerate(factors):
            for variant, preview in (("mpc", 1), ("mpc_nopreview", 0)):
                r = _run(name, {"mca.mode": "mpc", "mca.preview": preview,
                                "mca.w_perceived": fac, **extra}, args.limit)
                runs[variant].append(r["score"])
                c = counts[i]
                c["hall"] += not r["exceeds_limit"]
                if preview:
                    c["sum_mpc"] += r["score"]
                    c["30"] += r["score"] <= (1.0 - SCORE_REDUCTION_TARGET) * cl["score"]
                    c["cues"] += r["false_cue_s"] <= cl["false_cue_s"]
                else:
                    c["sum_nopreview"] += r["score"]
                    c["nopreview"] += r["score"] <= cl["score"]
        out["scenarios"][name] = {"classical": cl["score"], **runs}
        spread = "  ".join(
            f"{v} {min(s):.2f}..{max(s):.2f} ({100 * (min(s) / cl['score'] - 1):+.0f}.."
            f"{100 * (max(s) / cl['score'] - 1):+.0f} %)" for v, s in runs.items())
        print(f"{name:20s} classical {cl['score']:.2f}  {spread}", flush=True)
    out["draws"] = [{"w_perceived_factor": f, **c} for f, c in zip(factors, counts, strict=True)]
    n = len(names)
    for d in out["draws"]:
        print(f"w_perceived x {d['w_perceived_factor']:.6g}: with preview >= 30 % lower "
              f"{d['30']}/{n}, false cues not higher {d['cues']}/{n}, without preview not "
              f"worse {d['nopreview']}/{n}, inside the hall {d['hall']}/{2 * n}; score sums "
              f"{d['sum_mpc']:.1f} / {d['sum_nopreview']:.1f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()

"""``wmds reproduce``: the paper's comparison, measured."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser("reproduce", help="reproduce the paper's setup comparison (§4)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--workers", type=int, default=None, help="processes (default: CPUs)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from wmds_service.reproduce import reproduce

    res = reproduce(Path(args.out), workers=args.workers)
    print(res["table"])
    print()
    for f in res["report"]["findings"]:
        print(f"{'reproduced    ' if f['reproduced'] else 'NOT reproduced'}  {f['id']}")
    print(f"wrote {args.out}/report.json, report.md and figures")
    return 0

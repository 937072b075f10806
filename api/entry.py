"""The ``wmds`` console script: the ``wmds_service`` CLI plus ``wmds serve``.

It lives in ``api`` so the layers import only downward: ``api`` adds its ``serve`` subcommand
to the parser that ``wmds_service.cli`` builds.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from wmds_service.cli import build_parser, dispatch


def _cmd_serve(args: argparse.Namespace) -> int:
    from api.cli import run_serve

    return run_serve(args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``wmds``."""
    from api.cli import add_serve_arguments

    parser, sub = build_parser(with_subparsers=True)
    serve = sub.add_parser("serve", help="serve the HTTP/WebSocket API (REST jobs, live streams)")
    add_serve_arguments(serve)
    serve.set_defaults(func=_cmd_serve)
    return dispatch(parser, argv)


if __name__ == "__main__":
    sys.exit(main())

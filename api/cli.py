"""The ``wmds`` console script (``api.cli:main``): every ``wmds_service`` command plus ``serve``.

``serve`` lives here so the layers import only downward: this module takes the command tuple
of :mod:`wmds_service.cli.registry` and appends its own :data:`SERVE`. ``python -m api`` runs
:func:`serve_main`, the ``serve`` command alone.

``serve`` flags: ``--host`` (127.0.0.1), ``--port`` (8000), ``--data-dir`` (./wmds-data),
``--foxglove-port`` (off), ``--insecure``; every other setting comes from ``WMDS_*``
environment variables (:class:`api.settings.Settings`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from wmds_service.cli import registry
from wmds_service.cli.command import Command


def add_serve_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``serve`` flags (defaults come from ``WMDS_*`` environment variables)."""
    parser.add_argument("--host", default=None, help="bind address (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=None, help="port (default 8000)")
    parser.add_argument(
        "--data-dir", default=None, help="job store and artifacts (default ./wmds-data)"
    )
    parser.add_argument(
        "--foxglove-port",
        type=int,
        default=None,
        help="also serve running jobs' channels over the Foxglove WebSocket protocol "
        "(foxglove.sdk.v1) on this port (default: off)",
    )
    parser.add_argument(
        "--insecure",
        action="store_true",
        default=None,
        help="allow a non-loopback address without WMDS_API_KEY",
    )


def run_serve(args: argparse.Namespace) -> int:
    """Run ``serve`` from parsed flags; exit status 2 when the bind is refused."""
    # The server (FastAPI, the job service) is imported here, not at the top: every other
    # command of the console script starts without it (~2 s of imports).
    from api.server import UnsafeBindError, serve

    try:
        serve(
            host=args.host,
            port=args.port,
            data_dir=args.data_dir,
            insecure=args.insecure,
            foxglove_port=args.foxglove_port,
        )
    except UnsafeBindError as error:
        print(f"wmds serve: {error}", file=sys.stderr)
        return 2
    return 0


SERVE = Command(
    name="serve",
    help="serve the HTTP/WebSocket API (REST jobs, live streams)",
    add_arguments=add_serve_arguments,
    run=run_serve,
)
COMMANDS: tuple[Command, ...] = (*registry.COMMANDS, SERVE)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``wmds`` (the console script)."""
    return registry.main(argv, COMMANDS)


def serve_main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m api``: ``serve`` alone."""
    registry.one_blas_thread()
    parser = argparse.ArgumentParser(prog="python -m api", description="Serve the WMDS API.")
    add_serve_arguments(parser)
    return run_serve(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())

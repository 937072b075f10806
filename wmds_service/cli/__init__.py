"""``wmds``: one command line for the whole product, one module per command.

    wmds run --scenario NAME --setup SETUP [--set key=value ...] --out DIR
    wmds scenarios [--json]
    wmds setups
    wmds params
    wmds reproduce --out DIR
    wmds sweep ...            (see ``wmds sweep -h``)
    wmds bench [--json]
    wmds scenarios-report --out DIR
    wmds tune --out DIR
    wmds serve [--host H] [--port P] [--data-dir D] [--insecure]   (registered by api.cli)

Each command module defines ``COMMAND``, a :class:`~wmds_service.cli.command.Command` (name,
help, ``add_arguments(parser)``, ``run(args) -> int``); :data:`wmds_service.cli.registry.COMMANDS`
lists them explicitly, so a module that fails to import fails the whole command line instead of
silently dropping its command. ``api.cli`` adds ``serve`` to that tuple (the layers import only
downward). Command modules import the simulation stack inside ``run``, so ``wmds -h`` is fast.
"""

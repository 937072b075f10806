"""``wmds regress``: regression suites as data (TOML), judged against expectations and a baseline.

- :mod:`.suite`: the suite model, loading and validation (errors name file, line, key, choices)
- :mod:`.compare`: metric keys, expectations, direction-aware baseline comparison, findings
- :mod:`.runner`: running the cases locally (the sweep pool) or through a ``wmds serve``
- :mod:`.junit`, :mod:`.report`: JUnit XML, Markdown report with a plot per failing case
- :mod:`.command`: ``add_arguments(parser)`` and ``run(args) -> int`` for the CLI
"""

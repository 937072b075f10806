"""``python -m wmds_service.cli``: the ``wmds`` commands of this layer (no ``serve``)."""

import sys

from wmds_service.cli.registry import main

sys.exit(main())

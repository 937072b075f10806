"""``python -m api [--host H] [--port P] [--data-dir D] [--insecure]``: serve the API."""

import sys

from api.cli import main

sys.exit(main())

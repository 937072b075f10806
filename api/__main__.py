"""``python -m api [--host H] [--port P] [--data-dir D] [--insecure]``: serve the API."""

import sys

from api.cli import serve_main

sys.exit(serve_main())

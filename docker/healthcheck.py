"""Docker HEALTHCHECK of the WMDS service: exit 0 when GET /healthz answers 200.

The port is the service's own (``WMDS_PORT``, default 8000) on the loopback interface, which
the service listens on in both network modes (bridge: 0.0.0.0, host network: 127.0.0.1).
"""

import os
import sys
import urllib.request

port = os.environ.get("WMDS_PORT", "8000")
try:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=3) as reply:
        sys.exit(0 if reply.status == 200 else 1)
except OSError as exc:
    print(f"healthz on 127.0.0.1:{port}: {exc}", file=sys.stderr)
    sys.exit(1)

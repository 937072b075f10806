"""schemathesis (all checks) against the live OpenAPI schema of a real server, bounded in
examples and time, on loopback only."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import httpx
import pytest

pytestmark = pytest.mark.timeout(240)

API_KEY = "schemathesis-key"

# Two documented exceptions, each scoped as narrowly as the config allows:
# - use_after_free: DELETE /v1/jobs/{id} cancels a job (issue: "DELETE ... (cancel)"); the
#   job stays readable afterwards with status "cancelled", which this check reads as a
#   deleted resource still being served.
# - positive_data_acceptance on POST /v1/jobs: whether a parameter value is acceptable is
#   decided by the parameter loader (physical ranges, cross-field rules) and cannot be
#   written as JSON Schema, so a schema-valid body may get a 422 that names the parameter.
# The upload routes get a real upload's id (a small trajectory CSV), as the artifact route gets
# a real job's: an id that names no upload is a 404 no schema can rule out.
EXCLUDED_CHECKS = "use_after_free"
CONFIG = """\
[[operations]]
include-path = "/v1/jobs"
include-method = "POST"
checks.positive_data_acceptance.expected-statuses = ["2xx", "409", "422", "429"]

[[operations]]
include-path-regex = "^/v1/uploads/."
parameters = {{ "upload_id" = "{upload_id}" }}

[[operations]]
include-path = "/v1/jobs/{{job_id}}/artifacts/{{name}}"
parameters = {{ "job_id" = "{job_id}", "name" = "metrics.json" }}
"""


def test_schemathesis_all_checks(server_factory, h: SimpleNamespace, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    server = server_factory(WMDS_MAX_WORKERS="1", WMDS_API_KEY=API_KEY)
    auth = {"Authorization": f"Bearer {API_KEY}"}
    http = httpx.Client(base_url=server.url, headers=auth, timeout=10)
    done = http.post("/v1/jobs", json=h.SHORT_JOB).json()
    assert h.wait_status(http, done["id"], timeout_s=90)["status"] == "succeeded"
    config = tmp_path / "schemathesis.toml"
    csv = "t_s,ax_m_s2,ay_m_s2,yaw_rate_rad_s\n" + "".join(
        f"{0.1 * k:.1f},0.5,0.2,0.05\n" for k in range(30))
    up = http.post("/v1/uploads", files={"file": ("drive.csv", csv.encode(), "text/csv")})
    assert up.status_code in (200, 201), up.text
    config.write_text(CONFIG.format(job_id=done["id"], upload_id=up.json()["id"]))
    st = Path(sys.executable).with_name("st")
    result = subprocess.run(
        [
            str(st),
            "--config-file",
            str(config),
            "run",
            f"{server.url}/openapi.json",
            "--checks",
            "all",
            "--exclude-checks",
            EXCLUDED_CHECKS,
            "--header",
            f"Authorization: Bearer {API_KEY}",
            "--max-examples",
            "40",
            "--seed",
            "20240601",
            "--workers",
            "1",
            "--request-timeout",
            "10",
            "--max-response-time",
            "5",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=200,
    )
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-6000:]
    cases = re.search(r"(\d+) generated", output)
    assert cases is not None and int(cases.group(1)) >= 100, output[-3000:]
    assert "No issues found" in output or " passed" in output, output[-3000:]
    print(f"\nschemathesis: {cases.group(0)} test cases, all checks green")
    print(output[output.find("Test Phases") :][:800])

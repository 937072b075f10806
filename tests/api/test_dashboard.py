"""The dashboard's files, in process: the page, its script, the plotting library."""

from __future__ import annotations

import re

import pytest

from api.routes import dashboard


@pytest.fixture(scope="module")
def keyed(make_module_client):  # type: ignore[no-untyped-def]
    return make_module_client(api_key="k-1", max_workers=1)


def test_page_loads_without_the_key_and_names_only_local_scripts(keyed) -> None:  # type: ignore[no-untyped-def]
    page = keyed.get("/")
    assert page.status_code == 200
    assert page.headers["content-type"].startswith("text/html")
    assert "script-src 'self'" in page.headers["content-security-policy"]
    sources = re.findall(r'<(?:script|link)[^>]+(?:src|href)="([^"]+)"', page.text)
    assert set(sources) == {"data:,", "/dashboard/dashboard.css", "/vendor/plotly.min.js",
                            "/dashboard/dashboard.js"}
    for src in sources[1:]:
        response = keyed.get(src)
        assert response.status_code == 200, src
    # the API stays behind the key; healthz says so, for the page to ask
    assert keyed.get("/v1/jobs").status_code == 401
    assert keyed.get("/healthz").json()["auth_required"] is True


def test_plotly_comes_from_the_installed_package(keyed) -> None:  # type: ignore[no-untyped-def]
    path = dashboard.plotly_bundle()
    assert path is not None and path.parts[-3:] == ("plotly", "package_data", "plotly.min.js")
    response = keyed.get("/vendor/plotly.min.js")
    assert response.content == path.read_bytes()
    assert response.headers["content-type"].startswith("text/javascript")


def test_unknown_dashboard_file_is_404_naming_the_files(keyed) -> None:  # type: ignore[no-untyped-def]
    response = keyed.get("/dashboard/secret.py")
    assert response.status_code == 404
    assert "dashboard.js" in response.json()["detail"]

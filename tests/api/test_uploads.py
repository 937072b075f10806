"""``/v1/uploads`` against a real server: trajectories, SUMO zips, tire files; jobs on them;
the bad cases (zip rules -> 422 naming the member, size -> 413) leave no files behind."""

from __future__ import annotations

import hashlib
import io
import time
import zipfile
from pathlib import Path
from types import SimpleNamespace

import httpx
import pytest

from wmds_service.scenarios.sumo_generate import generate_scenario

DATA = Path(__file__).resolve().parents[1] / "data"
UPLOAD_LIMIT = 300_000


@pytest.fixture(scope="module")
def server(server_factory):  # noqa: ANN001, ANN201 - conftest fixture
    return server_factory(WMDS_MAX_UPLOAD_BYTES=str(UPLOAD_LIMIT),
                          WMDS_MAX_UNZIPPED_BYTES="2000000")


@pytest.fixture(scope="module")
def client(server) -> httpx.Client:  # noqa: ANN001
    with httpx.Client(base_url=server.url, timeout=60.0) as c:
        yield c


@pytest.fixture(scope="module")
def scenario_zip(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    scn = generate_scenario(tmp_path_factory.mktemp("zipgrid"), network="grid", size=3,
                            seed=5, end_s=40.0, period_s=4.0, tls="all")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in (scn.config, scn.net, scn.routes):
            zf.write(path, f"city/{path.name}")
    return buf.getvalue()


def post_file(client: httpx.Client, name: str, data: bytes) -> httpx.Response:
    return client.post("/v1/uploads", files={"file": (name, data)})


def uploads_dir(server) -> Path:  # noqa: ANN001
    return Path(server.data_dir) / "uploads"


def test_trajectory_upload_dedup_and_job(client: httpx.Client, h: SimpleNamespace) -> None:
    rows = ["t_s,x_m,y_m,yaw_rad,speed_m_s"]
    rows += [f"{0.1 * k:.1f},{0.8 * k:.2f},0,0,8" for k in range(61)]
    data = "\n".join(rows).encode()
    r = post_file(client, "drive.csv", data)
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["id"] == hashlib.sha256(data).hexdigest() and body["created"] is True
    assert body["kind"] == "trajectory" and body["form"] == "pose" and body["samples"] == 61
    again = post_file(client, "copy.csv", data)
    assert again.status_code == 200 and again.json()["created"] is False
    assert again.json()["id"] == body["id"]
    assert client.get(f"/v1/uploads/{body['id']}").json()["samples"] == 61
    job = client.post("/v1/jobs", json={"trajectory": {"upload": body["id"]},
                                        "setup": "dynCLC", "duration_s": 2.0})
    assert job.status_code == 201, job.text
    done = h.wait_status(client, job.json()["id"], timeout_s=240)
    assert done["status"] == "succeeded", done["error"]
    metrics = client.get(f"/v1/jobs/{done['id']}/metrics").json()
    assert metrics["scenario"] == "file:file.csv"


def test_sumo_zip_job_and_maneuver_mining_job(client: httpx.Client, scenario_zip: bytes,
                                              h: SimpleNamespace) -> None:
    r = post_file(client, "grid.zip", scenario_zip)
    assert r.status_code == 201, r.text
    up = r.json()
    assert up["kind"] == "sumo" and up["configs"] == ["city/run.sumocfg"]
    mine = client.post(f"/v1/uploads/{up['id']}/maneuvers", json={"config": "city/run.sumocfg"})
    assert mine.status_code == 201, mine.text
    done = h.wait_status(client, mine.json()["id"], timeout_s=240)
    assert done["status"] == "succeeded", done["error"]
    names = [a["name"] for a in client.get(f"/v1/jobs/{done['id']}/artifacts").json()[
        "artifacts"]]
    assert "maneuvers.json" in names
    rows = client.get(f"/v1/jobs/{done['id']}/artifacts/maneuvers.json").json()
    turn = next(m for m in rows if m["kind"] in ("left-turn", "right-turn"))
    assert set(turn) == {"index", "vehicle", "kind", "begin_s", "end_s", "junction",
                         "signalised"}
    job = client.post("/v1/jobs", json={
        "sumo": {"upload": up["id"], "config": "city/run.sumocfg", "ego": turn["vehicle"],
                 "begin_s": max(0.0, turn["begin_s"] - 2.0), "end_s": turn["end_s"] + 1.0},
        "setup": "dynCLC", "duration_s": 2.0})
    assert job.status_code == 201, job.text
    assert job.json()["spec"]["upload"]["ego"] == turn["vehicle"]
    done = h.wait_status(client, job.json()["id"], timeout_s=300)
    assert done["status"] == "succeeded", done["error"]
    assert client.get(f"/v1/jobs/{done['id']}/metrics").json()["scenario"].startswith(
        "sumocfg:run.sumocfg:")
    # bad references -> 422 naming the field, with the valid configs
    bad = client.post("/v1/jobs", json={"sumo": {"upload": up["id"], "config": "x.sumocfg",
                                                 "ego": "1"}, "setup": "dynCLC"})
    assert bad.status_code == 422
    detail = bad.json()["detail"][0]
    assert detail["field"] == "sumo.config" and detail["choices"] == ["city/run.sumocfg"]
    bad = client.post("/v1/jobs", json={"sumo": {"upload": "0" * 64, "config": "a.sumocfg",
                                                 "ego": "1"}, "setup": "dynCLC"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["field"] == "sumo.upload"
    bad = client.post("/v1/jobs", json={"scenario": "horizontal8", "setup": "dynCLC",
                                        "trajectory": {"upload": up["id"]}})
    assert bad.status_code == 422 and "exactly one of" in bad.text
    bad = client.post("/v1/jobs", json={"trajectory": {"upload": up["id"]}, "setup": "dynCLC"})
    assert bad.status_code == 422 and "not a trajectory" in bad.text
    bad = client.post("/v1/jobs", json={"sumo": {"upload": up["id"], "config":
                                                 "city/run.sumocfg", "ego": "1",
                                                 "begin_s": 30.0, "end_s": 10.0},
                                        "setup": "dynCLC"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["field"] == "sumo.end_s"


def _zip(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


CFG = b'<configuration><input><net-file value="n.net.xml"/></input></configuration>'


@pytest.mark.parametrize(("members", "needle"), [
    ({"run.sumocfg": CFG, "../../evil.xml": b"<a/>"}, "'../../evil.xml': '..'"),
    ({"run.sumocfg": CFG, "/etc/evil.xml": b"<a/>"}, "'/etc/evil.xml': absolute paths"),
    ({"run.sumocfg": CFG, "x.py": b"print(1)"}, "'x.py': not a SUMO/XML input"),
    ({"n.net.xml": b"<net/>"}, "no .sumocfg"),
    ({"run.sumocfg": CFG.replace(b"n.net.xml", b"../n.net.xml")}, "refers outside"),
    ({"run.sumocfg": CFG, "big.xml": b"<a>" + b" " * 3_000_000 + b"</a>"}, "more than"),
])
def test_bad_zips_are_422_naming_member_and_rule(client: httpx.Client, server,  # noqa: ANN001
                                                 members: dict[str, bytes], needle: str
                                                 ) -> None:
    before = sorted(p.name for p in uploads_dir(server).iterdir()) if uploads_dir(
        server).exists() else []
    r = post_file(client, "bad.zip", _zip(members))
    assert r.status_code == 422, r.text
    detail = r.json()["detail"][0]
    assert detail["field"] == "file" and needle in detail["msg"]
    after = sorted(p.name for p in uploads_dir(server).iterdir()) if uploads_dir(
        server).exists() else []
    assert after == before  # no partial upload, no .incoming folder
    assert not (Path(server.data_dir).parent / "evil.xml").exists()


def test_size_limits_upload_413_and_json_body_limit_unchanged(client: httpx.Client,
                                                              server) -> None:  # noqa: ANN001
    r = post_file(client, "big.csv", b"t_s\n" + b"0\n" * (UPLOAD_LIMIT // 2 + 10))
    assert r.status_code == 413
    assert not any(p.name.startswith(".incoming") for p in uploads_dir(server).iterdir())
    r = client.post("/v1/jobs", content=b'{"scenario": "' + b"x" * 100_000 + b'"}',
                    headers={"content-type": "application/json"})
    assert r.status_code == 413


def test_tire_upload_reports_fittyp_and_sets_tire_file(client: httpx.Client, server  # noqa: ANN001
                                                       ) -> None:
    data = (DATA / "MagicFormula61_Parameters.tir").read_bytes()
    r = post_file(client, "mf61.tir", data)
    assert r.status_code == 201 and r.json()["fittyp"] == 61
    tire_id = r.json()["id"]
    r = client.post("/v1/jobs", json={"scenario": "horizontal8", "setup": "dynCLC",
                                      "duration_s": 1.0, "tire": {"upload": tire_id}})
    # the job's tire.file is the stored file (issue #17): accepted, and it runs on it
    assert r.status_code == 201, r.text
    assert r.json()["spec"]["params"]["tire.file"] == str(
        uploads_dir(server).resolve() / tire_id / "file.tir")
    job_id = r.json()["id"]
    for _ in range(600):
        status = client.get(f"/v1/jobs/{job_id}").json()
        if status["status"] in ("succeeded", "failed", "cancelled"):
            break
        time.sleep(0.2)
    assert status["status"] == "succeeded", status
    # a path that is not an upload stays refused (only shipped names or uploaded tires)
    r = client.post("/v1/jobs", json={"scenario": "horizontal8", "setup": "dynCLC",
                                      "params": {"tire.file": "/etc/passwd"}})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "params.tire.file"
    r = client.post("/v1/jobs", json={"scenario": "horizontal8", "setup": "dynCLC",
                                      "tire": {"upload": "f" * 64}})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "tire.upload"

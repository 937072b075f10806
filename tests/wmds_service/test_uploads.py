"""The upload store: content addressing, kinds, zip safety, no partial files on failure."""

from __future__ import annotations

import hashlib
import io
import stat
import zipfile
from pathlib import Path

import pytest

from wmds_service.errors import InputError
from wmds_service.uploads import UploadNotFound, UploadStore, UploadTooLarge

DATA = Path(__file__).resolve().parents[1] / "data"
CFG = (b'<configuration><input><net-file value="net.net.xml"/>'
       b'<route-files value="routes/r.rou.xml"/></input></configuration>')


def make_zip(members: dict[str, bytes], *, symlink: str | None = None) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
        if symlink is not None:
            info = zipfile.ZipInfo(symlink)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            zf.writestr(info, b"/etc/passwd")
    return buf.getvalue()


GOOD = {"run.sumocfg": CFG, "net.net.xml": b"<net/>", "routes/r.rou.xml": b"<routes/>",
        "sub/": b""}


def leftovers(root: Path) -> list[Path]:
    return sorted(root.rglob("*")) if root.exists() else []


def test_zip_is_stored_by_content_and_deduplicated(tmp_path: Path) -> None:
    store = UploadStore(tmp_path / "up")
    data = make_zip({k: v for k, v in GOOD.items() if not k.endswith("/")})
    up, created = store.put("city.zip", [data[:100], data[100:]])
    assert created and up.id == hashlib.sha256(data).hexdigest()
    assert up.kind == "sumo" and up.found == {"configs": ["run.sumocfg"]}
    assert (up.scenario_dir / "routes" / "r.rou.xml").read_bytes() == b"<routes/>"
    again, created = store.put("other-name.zip", io.BytesIO(data))
    assert not created and again.id == up.id and again.filename == "city.zip"
    assert sorted(p.name for p in store.root.iterdir()) == [up.id]
    assert store.sumo_config(up.id, "run.sumocfg") == up.scenario_dir / "run.sumocfg"
    with pytest.raises(InputError, match="'x.sumocfg' is not a .sumocfg") as exc:
        store.sumo_config(up.id, "x.sumocfg")
    assert exc.value.choices == ("run.sumocfg",) and exc.value.field == "sumo.config"
    with pytest.raises(UploadNotFound):
        store.get("0" * 64)
    with pytest.raises(UploadNotFound):
        store.get("../etc")


@pytest.mark.parametrize(("members", "symlink", "match"), [
    ({**GOOD, "../evil.xml": b"<x/>"}, None, r"'\.\./evil\.xml': '\.\.'"),
    ({**GOOD, "a/../../evil.xml": b"<x/>"}, None, r"'a/\.\./\.\./evil\.xml': '\.\.'"),
    ({**GOOD, "/abs/evil.xml": b"<x/>"}, None, r"'/abs/evil\.xml': absolute paths"),
    ({**GOOD, "C:/evil.xml": b"<x/>"}, None, "absolute paths"),
    (GOOD, "link.xml", r"'link\.xml': symbolic links"),
    ({**GOOD, "run.sh": b"rm -rf /"}, None, r"'run\.sh': not a SUMO/XML input"),
    ({**GOOD, "net.net.xml": b"MZ\x90\x00binary"}, None, r"'net\.net\.xml': not XML"),
    ({**GOOD, "bad.add.xml": b"<a><b></a>"}, None, "not well-formed XML"),
    ({**GOOD, "e.add.xml": b'<!DOCTYPE a [<!ENTITY x "y">]><a>&x;</a>'}, None,
     "entity declarations"),
    ({**GOOD, "run.sumocfg": CFG.replace(b"net.net.xml", b"/etc/passwd")}, None,
     r"'run\.sumocfg': <net-file value=\"/etc/passwd\"> refers outside"),
    ({**GOOD, "run.sumocfg": CFG.replace(b"routes/r.rou.xml", b"r.xml,../../x.xml")}, None,
     "refers outside"),
    ({**GOOD, "d.add.xml": b'<additional><e1Detector id="d" file="/tmp/out.xml"/>'
      b"</additional>"}, None, r"<e1Detector file=\"/tmp/out\.xml\"> refers outside"),
    ({"net.net.xml": b"<net/>"}, None, "no .sumocfg"),
    ({f"m{i}.xml": b"<a/>" for i in range(12)}, None, "13 members, more than the 12"),
])
def test_bad_zips_are_refused_naming_member_and_rule_and_leave_nothing(
        tmp_path: Path, members: dict[str, bytes], symlink: str | None, match: str) -> None:
    store = UploadStore(tmp_path / "up", max_members=12)
    if len(members) == 12:
        members = {**members, "run.sumocfg": CFG}
    with pytest.raises(InputError, match=match) as exc:
        store.put("s.zip", [make_zip(members, symlink=symlink)])
    assert exc.value.field == "file"
    assert leftovers(store.root) == []


def test_zip_bomb_stops_at_the_unpacked_limit(tmp_path: Path) -> None:
    store = UploadStore(tmp_path / "up", max_unzipped_bytes=1_000_000)
    bomb = make_zip({**GOOD, "big.xml": b"<a>" + b" " * 5_000_000 + b"</a>"})
    assert len(bomb) < 20_000  # compresses 250:1
    with pytest.raises(InputError, match="more than 1000000 bytes"):
        store.put("bomb.zip", [bomb])
    assert leftovers(store.root) == []
    # a zip whose central directory under-declares the size (100 bytes): refused as corrupt
    lying = bytearray(bomb)
    at = lying.find(b"PK\x01\x02")
    while lying[at + 46:at + 46 + 7] != b"big.xml":
        at = lying.find(b"PK\x01\x02", at + 4)
    lying[at + 24:at + 28] = (100).to_bytes(4, "little")
    assert zipfile.ZipFile(io.BytesIO(bytes(lying))).getinfo("big.xml").file_size == 100
    with pytest.raises(InputError, match="'big.xml': corrupt"):
        UploadStore(tmp_path / "up2", max_unzipped_bytes=1_000_000).put("b.zip", [bytes(lying)])
    assert leftovers(tmp_path / "up2") == []


def test_too_large_upload_and_unknown_kinds_leave_nothing(tmp_path: Path) -> None:
    store = UploadStore(tmp_path / "up", max_bytes=1000)
    with pytest.raises(UploadTooLarge):
        store.put("t.csv", [b"x" * 600, b"y" * 600])
    with pytest.raises(InputError, match=r"unknown file type '\.exe' \(valid: \.csv"):
        store.put("t.exe", [b"x"])
    with pytest.raises(InputError, match="not a zip file"):
        store.put("t.zip", [b"PK not really"])
    assert leftovers(store.root) == []


def test_trajectory_and_tire_uploads_report_what_they_hold(tmp_path: Path) -> None:
    store = UploadStore(tmp_path / "up")
    rows = ["t_s,x_m,y_m,yaw_rad,speed_m_s"]
    rows += [f"{0.1 * k:.1f},{1.0 * k:.1f},0,0,10" for k in range(101)]
    up, _ = store.put("drive.csv", ["\n".join(rows).encode()])
    assert up.kind == "trajectory"
    assert up.found["form"] == "pose" and up.found["samples"] == 101
    assert up.found["duration_s"] == pytest.approx(10.0)
    assert store.trajectory(up.id).read_text().startswith("t_s,")
    with pytest.raises(InputError, match="line 3"):
        store.put("bad.csv", [b"t_s,x_m,y_m,yaw_rad,speed_m_s\n0,0,0,0,1\nnope,1,0,0,1\n"])
    tir, _ = store.put("t.tir", [(DATA / "MagicFormula61_Parameters.tir").read_bytes()])
    assert tir.kind == "tire" and tir.found["fittyp"] == 61
    assert store.tire(tir.id).read_bytes() == (DATA / "MagicFormula61_Parameters.tir").read_bytes()
    with pytest.raises(InputError, match="is a tire upload, not a trajectory"):
        store.trajectory(tir.id)
    # each accessor refuses the other kinds, naming its field and both kinds
    with pytest.raises(InputError, match=r"^tire\.upload: .* is a trajectory upload, not a "
                                         r"\.tir file$"):
        store.tire(up.id)
    with pytest.raises(InputError, match=r"^sumo\.upload: .* is a tire upload, not a SUMO "
                                         r"scenario zip$"):
        store.sumo_config(tir.id, "run.sumocfg")
    with pytest.raises(InputError, match="not a valid .tir file"):
        store.put("x.tir", [b"[MODEL]\nFITTYP = 99\n"])
    assert sorted(p.name for p in store.root.iterdir()) == sorted([up.id, tir.id])

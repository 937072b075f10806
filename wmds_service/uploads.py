"""Uploaded files: trajectories, zipped SUMO scenarios and ``.tir`` tire files, stored by
content.

Layout: ``<root>/<sha256>/`` holds ``meta.json`` (what was found), ``file<.ext>`` (the uploaded
bytes) and for a zip ``scenario/`` (unpacked; the zip is kept so that a job on a Dask worker can
take the upload along, :mod:`wmds_service.scaleout.remote_job`). The id is the SHA-256 of the
uploaded bytes: the same bytes uploaded twice are stored once. An upload is received into a
temporary sibling folder (``<root>/.incoming-*``), checked there and renamed into place only
when every check passed, so a failing upload leaves no files behind.

Kinds, by the file name's extension:

* ``.csv``, ``.mcap``: a trajectory (:mod:`.scenarios.trajectory_file`); found: ``form``
  (``pose`` / ``acceleration``), ``duration_s``, ``samples``.
* ``.zip``: a SUMO scenario; found: ``configs`` (the ``.sumocfg`` members). Rules, each a
  422 naming the member: no absolute paths and no ``..`` (path traversal), no symbolic links,
  at most :data:`MAX_ZIP_MEMBERS` members and :data:`MAX_UNZIPPED_BYTES` unpacked (counted
  while unpacking, not only from the declared sizes: a zip bomb stops there), only SUMO XML
  inputs (:data:`SUMO_SUFFIXES`, each one XML without entity declarations), every file
  reference in them relative and inside the folder (no absolute path or ``..`` in any
  attribute value: SUMO resolves relative names next to the file naming them, so nothing
  outside the upload's folder is read or written), at least one ``.sumocfg``.
* ``.tir``: an ADAMS tire property file (:func:`plant.tire.read_tir`); found: ``fittyp``
  and ``version``.

:class:`UploadTooLarge` (413) is raised when the received bytes pass the store's limit;
everything else wrong is an :class:`~wmds_service.errors.InputError` with field ``file``
(422).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import stat
import tempfile
import xml.etree.ElementTree as ET
import zipfile
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import IO, Any

from wmds_service.errors import InputError

#: Default size limit of one upload (bytes).
MAX_UPLOAD_BYTES = 64 * 1024 * 1024
#: Most members a scenario zip may have.
MAX_ZIP_MEMBERS = 500
#: Most bytes a scenario zip may unpack to.
MAX_UNZIPPED_BYTES = 512 * 1024 * 1024
#: Extensions of the SUMO inputs a scenario zip may hold (all XML).
SUMO_SUFFIXES = (".sumocfg", ".netccfg", ".xml")
KINDS = {".csv": "trajectory", ".mcap": "trajectory", ".zip": "sumo", ".tir": "tire"}
# what each kind is, in the error of a job that names an upload of another kind
KIND_NAMES = {"trajectory": "a trajectory (CSV or MCAP)", "sumo": "a SUMO scenario zip",
              "tire": "a .tir file"}
_SCHEMA_ATTRS = ("}noNamespaceSchemaLocation", "}schemaLocation")
_SUMO_XSD = ("http://sumo.dlr.de/xsd/", "https://sumo.dlr.de/xsd/")
_ID = re.compile(r"^[0-9a-f]{64}$")
_CHUNK = 1 << 20
_FIELD = "file"


class UploadTooLarge(Exception):
    """The upload passed the size limit (HTTP 413)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        super().__init__(f"upload larger than {limit} bytes")


class UploadNotFound(LookupError):
    """No upload with that id (HTTP 404)."""


@dataclass(frozen=True, slots=True)
class Upload:
    """A stored upload: its id, kind, original name, size, what was found, and its folder."""

    id: str
    kind: str
    filename: str
    size_bytes: int
    found: dict[str, Any]
    folder: Path

    @property
    def file(self) -> Path:
        """The uploaded file as it came (a trajectory, a tire file, a scenario zip)."""
        return self.folder / f"file{Path(self.filename).suffix.lower()}"

    @property
    def scenario_dir(self) -> Path:
        """The unpacked folder of a SUMO scenario upload."""
        return self.folder / "scenario"

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "kind": self.kind, "filename": self.filename,
                "size_bytes": self.size_bytes, **self.found}


def _bad(message: str) -> InputError:
    return InputError(_FIELD, message)


def _safe_filename(name: str) -> str:
    base = PurePosixPath(name.replace("\\", "/")).name
    if not base or base in (".", ".."):
        raise _bad(f"upload has no usable file name ({name!r})")
    return base


def _member_parts(name: str) -> list[str]:
    """The path parts of a zip member, or the rule it breaks."""
    if name.startswith(("/", "\\")) or re.match(r"^[A-Za-z]:", name):
        raise _bad(f"zip member '{name}': absolute paths are not allowed")
    parts = [p for p in name.replace("\\", "/").split("/") if p not in ("", ".")]
    if ".." in parts:
        raise _bad(f"zip member '{name}': '..' (a path outside the upload) is not allowed")
    return parts


def _outside(value: str) -> bool:
    for token in re.split(r"[,;\s]+", value):
        if not token:
            continue
        if token.startswith(("/", "\\", "~")) or re.match(r"^[A-Za-z]:[\\/]", token):
            return True
        if ".." in token.replace("\\", "/").split("/"):
            return True
        if re.match(r"^[a-z]+://", token):
            return True
    return False


def _check_xml(member: str, path: Path) -> None:
    head = path.read_bytes()[:4096]
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if not text.startswith(b"<"):
        raise _bad(f"zip member '{member}': not XML (SUMO inputs are XML files)")
    with path.open("rb") as f:
        data = f.read()
    if b"<!ENTITY" in data or b"<!entity" in data:
        raise _bad(f"zip member '{member}': XML entity declarations are not allowed")
    try:
        for _event, el in ET.iterparse(path, events=("start",)):
            for attr, value in el.attrib.items():
                if attr.endswith(_SCHEMA_ATTRS) and value.startswith(_SUMO_XSD):
                    continue  # SUMO maps its own schema URL to the installed copy
                if _outside(value):
                    raise _bad(f"zip member '{member}': <{el.tag} {attr}=\"{value}\"> refers "
                               "outside the upload (only relative paths inside it are "
                               "allowed)")
    except ET.ParseError as exc:
        raise _bad(f"zip member '{member}': not well-formed XML: {exc}") from None


def unpack_scenario(archive: Path, target: Path, *, max_members: int = MAX_ZIP_MEMBERS,
                    max_bytes: int = MAX_UNZIPPED_BYTES) -> list[str]:
    """Check and unpack a scenario zip into ``target`` (module docstring); returns the
    ``.sumocfg`` members (``/``-separated, sorted). Raises :class:`InputError` naming the
    member and the rule; ``target`` may then hold part of the files (the caller removes
    it)."""
    try:
        zf = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, OSError) as exc:
        raise _bad(f"not a zip file ({exc})") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > max_members:
            raise _bad(f"zip has {len(infos)} members, more than the {max_members} allowed")
        declared = 0
        plan: list[tuple[zipfile.ZipInfo, list[str]]] = []
        for info in infos:
            parts = _member_parts(info.filename)
            mode = info.external_attr >> 16
            if stat.S_ISLNK(mode):
                raise _bad(f"zip member '{info.filename}': symbolic links are not allowed")
            if info.flag_bits & 0x1:
                raise _bad(f"zip member '{info.filename}': encrypted members are not allowed")
            if info.is_dir() or not parts:
                continue
            if not parts[-1].lower().endswith(SUMO_SUFFIXES):
                raise _bad(f"zip member '{info.filename}': not a SUMO/XML input (allowed: "
                           f"{', '.join(SUMO_SUFFIXES)})")
            declared += info.file_size
            if declared > max_bytes:
                raise _bad(f"zip unpacks to more than {max_bytes} bytes (at member "
                           f"'{info.filename}')")
            plan.append((info, parts))
        root = target.resolve()
        total = 0
        for info, parts in plan:
            dest = root.joinpath(*parts)
            if root not in dest.resolve().parents:
                raise _bad(f"zip member '{info.filename}': path outside the upload")
            if dest.exists():
                raise _bad(f"zip member '{info.filename}': given twice")
            dest.parent.mkdir(parents=True, exist_ok=True)
            try:
                total = _copy_member(zf, info, dest, total, max_bytes)
            except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError) as exc:
                raise _bad(f"zip member '{info.filename}': corrupt ({exc})") from None
        for info, parts in plan:
            _check_xml(info.filename, root.joinpath(*parts))
    configs = sorted("/".join(p) for _i, p in plan if p[-1].lower().endswith(".sumocfg"))
    if not configs:
        raise _bad("zip holds no .sumocfg (a SUMO configuration naming the net and routes)")
    return configs


def _copy_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, dest: Path, total: int,
                 max_bytes: int) -> int:
    with zf.open(info) as src, dest.open("xb") as out:
        while True:
            chunk = src.read(_CHUNK)
            if not chunk:
                break
            total += len(chunk)
            if total > max_bytes:
                raise _bad(f"zip unpacks to more than {max_bytes} bytes (at member "
                           f"'{info.filename}')")
            out.write(chunk)
    return total


def _inspect(kind: str, folder: Path, stored: Path, max_members: int,
             max_bytes: int) -> dict[str, Any]:
    if kind == "trajectory":
        from wmds_service.scenarios.trajectory_file import describe_trajectory_file

        return describe_trajectory_file(stored)
    if kind == "tire":
        from plant.tire import read_tir

        try:
            params = read_tir(stored)
        except (ValueError, UnicodeDecodeError) as exc:
            raise _bad(f"not a valid .tir file: {exc}") from None
        return {"fittyp": int(params.FITTYP), "version": str(params.version)}
    configs = unpack_scenario(stored, folder / "scenario", max_members=max_members,
                              max_bytes=max_bytes)
    return {"configs": configs}


class UploadStore:
    """Uploads under ``root`` (module docstring).

    Parameters
    ----------
    root : Path
    max_bytes : int
        Size limit of one upload.
    max_members, max_unzipped_bytes : int
        Limits of a scenario zip (:func:`unpack_scenario`).
    """

    def __init__(self, root: Path, max_bytes: int = MAX_UPLOAD_BYTES, *,
                 max_members: int = MAX_ZIP_MEMBERS,
                 max_unzipped_bytes: int = MAX_UNZIPPED_BYTES) -> None:
        self.root = Path(root).resolve()
        self.max_bytes = int(max_bytes)
        self.max_members = int(max_members)
        self.max_unzipped_bytes = int(max_unzipped_bytes)

    def folder(self, upload_id: str) -> Path:
        if not isinstance(upload_id, str) or not _ID.match(upload_id):
            raise UploadNotFound(f"no upload '{upload_id}' (ids are 64 hex digits)")
        return self.root / upload_id

    def get(self, upload_id: str) -> Upload:
        """The stored upload, or :class:`UploadNotFound`."""
        folder = self.folder(upload_id)
        meta = folder / "meta.json"
        if not meta.is_file():
            raise UploadNotFound(f"no upload '{upload_id}'")
        data = json.loads(meta.read_text())
        return Upload(id=data["id"], kind=data["kind"], filename=data["filename"],
                      size_bytes=int(data["size_bytes"]), found=data["found"], folder=folder)

    def put(self, filename: str, chunks: Iterable[bytes] | IO[bytes]) -> tuple[Upload, bool]:
        """Receive, check and store an upload; returns it and whether it was new.

        Raises
        ------
        UploadTooLarge
            More than ``max_bytes`` arrived (nothing is kept).
        InputError
            Field ``file``: unknown kind, or what the checks found (nothing is kept).
        """
        name = _safe_filename(filename)
        suffix = Path(name).suffix.lower()
        kind = KINDS.get(suffix)
        if kind is None:
            raise _bad(f"'{name}': unknown file type '{suffix or '(none)'}' (valid: "
                       f"{', '.join(KINDS)})")
        self.root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".incoming-", dir=self.root))
        try:
            stored = tmp / f"file{suffix}"
            digest = hashlib.sha256()
            size = 0
            source = iter(lambda: chunks.read(_CHUNK), b"") if hasattr(chunks, "read") else chunks
            with stored.open("wb") as out:
                for chunk in source:
                    size += len(chunk)
                    if size > self.max_bytes:
                        raise UploadTooLarge(self.max_bytes)
                    digest.update(chunk)
                    out.write(chunk)
            upload_id = digest.hexdigest()
            final = self.root / upload_id
            if (final / "meta.json").is_file():
                return self.get(upload_id), False
            found = _inspect(kind, tmp, stored, self.max_members, self.max_unzipped_bytes)
            meta = {"id": upload_id, "kind": kind, "filename": name, "size_bytes": size,
                    "found": found}
            (tmp / "meta.json").write_text(json.dumps(meta, indent=1))
            try:
                os.rename(tmp, final)
            except OSError:
                if not (final / "meta.json").is_file():  # not a concurrent twin: report
                    raise
            return self.get(upload_id), True
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)

    def of_kind(self, upload_id: str, kind: str, field: str) -> Upload:
        """Upload ``upload_id``, which must be of ``kind`` (else :class:`InputError` on
        ``field`` naming both kinds)."""
        up = self.get(upload_id)
        if up.kind != kind:
            raise InputError(field, f"upload '{upload_id}' is a {up.kind} upload, not "
                                    f"{KIND_NAMES[kind]}")
        return up

    def sumo_config(self, upload_id: str, config: str) -> Path:
        """The path of ``.sumocfg`` member ``config`` of a SUMO upload (choices listed)."""
        up = self.of_kind(upload_id, "sumo", "sumo.upload")
        configs = list(up.found["configs"])
        if config not in configs:
            raise InputError("sumo.config", f"'{config}' is not a .sumocfg of upload "
                             f"'{upload_id}'", configs)
        return up.scenario_dir.joinpath(*config.split("/"))

    def trajectory(self, upload_id: str) -> Path:
        """The stored file of a trajectory upload."""
        return self.of_kind(upload_id, "trajectory", "trajectory.upload").file

    def tire(self, upload_id: str) -> Path:
        """The stored file of a tire upload."""
        return self.of_kind(upload_id, "tire", "tire.upload").file

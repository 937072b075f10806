"""Reader for ADAMS ``.tir`` tire property files of MF 5.2 / PAC2002 (FITTYP 6).

File syntax accepted
--------------------
* ``[SECTION]`` headers; ``KEY = value`` lines; ``$`` or ``!`` starts a comment line, and a
  ``$`` or ``!`` outside quotes starts a trailing comment after a value;
* values are numbers (``1``, ``-0.5``, ``8.731E-5``, Fortran ``1.0D-3``) or strings, quoted
  (``'meter'``, ``"x"``) or bare (``LEFT``); CRLF, LF or CR line endings;
* a ``{...}`` line opens a table (``[SHAPE]``, load curves); its rows up to the next section
  are ignored.

Keys and defaults (MFeval 4.0 behaviour)
----------------------------------------
A key means the same in any section (MFeval reads the file into one flat structure). Keys the
MF 5.2 equations use become :class:`~plant.tire.TireParameters` fields; a missing scaling factor
is 1 and a missing coefficient 0, as in MFeval; see :mod:`plant.tire.parameters` for the few
other defaults. ``FITTYP`` (6 or 21), ``FNOMIN`` and ``UNLOADED_RADIUS`` are required. Everything
else is kept verbatim in ``TireParameters.extras``.

Unknown keys: in the sections that hold MF 5.2 coefficients (``[DIMENSION]``, ``[VERTICAL]``,
the four ``*_RANGE`` sections, ``[SCALING_COEFFICIENTS]`` and the five ``*_COEFFICIENTS``
sections of forces and moments) a key must be an MF 5.2 key or one of the known keys of the
MF-Tyre family that MF 5.2 does not use (pressure terms, MF 6.1 additions, PAC2002 low-speed
terms: ``KNOWN_UNUSED_KEYS``); any other key there is most likely a typo that would silently
default to 0, so it raises :class:`TirFormatError` (``strict=False`` turns this into a
:class:`TirWarning` and keeps the entry in ``extras``). Keys in other sections (``[MDI_HEADER]``,
``[MODEL]`` switches, ``[TIRE_CONDITIONS]``, turn-slip, inertia, contact-patch ...) are accepted
as they are. ``[UNITS]`` must be SI (meter, newton, radian, second, kg, pascal): nothing is
converted.

Errors name the file, the 1-based line number and the key.
"""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path

from plant.tire._layout import SECTIONS
from plant.tire.parameters import SUPPORTED_FITTYP, TireParameters

__all__ = ["KNOWN_UNUSED_KEYS", "TirFormatError", "TirWarning", "read_tir"]

#: Sections whose keys are checked against the MF 5.2 and known-unused key lists.
CHECKED_SECTIONS: frozenset[str] = frozenset(SECTIONS.values()) - {"MODEL"}

#: Keys of the MF-Tyre / PAC2002 family that MF 5.2 without pressure and turn slip ignores.
KNOWN_UNUSED_KEYS: frozenset[str] = frozenset(
    # [DIMENSION], [VERTICAL] (MF 6.1 / MF-Swift / PAC2002 vertical and loaded-radius model)
    "BOTTOMING_RADIUS DYNAMIC_STIFFNESS DYNAMIC_DAMPING MC_CONTOUR_A MC_CONTOUR_B "
    "Q_RE0 Q_V1 Q_V2 Q_FZ1 Q_FZ2 Q_FZ3 Q_FCX Q_FCY Q_FCY2 Q_CAM Q_CAM1 Q_CAM2 Q_CAM3 "
    "Q_FYS1 Q_FYS2 Q_FYS3 PFZ1 BOTTOM_OFFST BOTTOM_STIFF "
    # [SCALING_COEFFICIENTS] of MF 6.1 / PAC2002 variants
    "LKYC LKZC LMUV LMP LCZ LIP LKG LVXKA "
    # [LONGITUDINAL_COEFFICIENTS]: pressure, camber of combined slip, low-speed damping
    "PPX1 PPX2 PPX3 PPX4 RBX3 PTX4 "
    # [OVERTURNING_COEFFICIENTS]
    "QSX4 QSX5 QSX6 QSX7 QSX8 QSX9 QSX10 QSX11 QSX12 QSX13 QSX14 PPMX1 QPX1 "
    # [LATERAL_COEFFICIENTS]
    "PEY5 PKY4 PKY5 PKY6 PKY7 PPY1 PPY2 PPY3 PPY4 PPY5 RBY4 PTY3 "
    # [ROLLING_COEFFICIENTS]
    "QSY5 QSY6 QSY7 QSY8 "
    # [ALIGNING_COEFFICIENTS]
    "QBZ6 QBZ7 QBZ8 QDZ5 QDZ10 QDZ11 PPZ1 PPZ2 QPZ1 QPZ2".split()
)

_SI_UNITS: dict[str, frozenset[str]] = {
    "LENGTH": frozenset({"meter", "metre", "m"}),
    "FORCE": frozenset({"newton", "n"}),
    "ANGLE": frozenset({"radian", "radians", "rad"}),
    "MASS": frozenset({"kg", "kilogram"}),
    "TIME": frozenset({"second", "sec", "s"}),
    "PRESSURE": frozenset({"pascal", "pa"}),
}
_REQUIRED = ("FITTYP", "FNOMIN", "UNLOADED_RADIUS")
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eEdD][+-]?\d+)?\Z")
_SECTION = re.compile(r"\[\s*([A-Za-z0-9_ ]+?)\s*\]\Z")


class TirFormatError(ValueError):
    """A ``.tir`` file that cannot be read as MF 5.2 (message names file, line and key)."""

    def __init__(self, path: str, line: int | None, key: str | None, message: str) -> None:
        self.path = path
        self.line = line
        self.key = key
        where = path if line is None else f"{path}, line {line}"
        what = "" if key is None else f", key {key}"
        super().__init__(f"{where}{what}: {message}")


class TirWarning(UserWarning):
    """An entry of a ``.tir`` file that ``read_tir(strict=False)`` skipped."""


def _strip_comment(text: str) -> str:
    quote = ""
    for i, char in enumerate(text):
        if quote:
            if char == quote:
                quote = ""
        elif char in "'\"":
            quote = char
        elif char in "$!":
            return text[:i].rstrip()
    return text.rstrip()


def _unquote(value: str) -> str:
    if len(value) >= 2 and value[0] == value[-1] and value[0] in "'\"":
        return value[1:-1]
    return value


def _decode(raw: bytes) -> str:
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def read_tir(path: str | os.PathLike[str], *, strict: bool = True) -> TireParameters:
    """Read an ADAMS ``.tir`` MF 5.2 / PAC2002 (FITTYP 6) tire property file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.tir`` file.
    strict : bool, optional
        If True (default) an unknown key in a coefficient section raises; if False it is
        skipped with a :class:`TirWarning` and kept in ``extras``.

    Returns
    -------
    TireParameters
        The coefficients in SI units (``source`` is ``str(path)``).

    Raises
    ------
    TirFormatError
        Malformed line (not ``KEY = value``, a section header or a comment), non-numeric value
        of a numeric key, a key given twice, unknown key (strict), non-SI unit, missing
        ``FITTYP``/``FNOMIN``/``UNLOADED_RADIUS`` or a FITTYP other than 6 or 21. The message
        names the file, the line number and the key.
    FileNotFoundError
        If ``path`` does not exist.
    """
    name = str(path)
    text = _decode(Path(path).read_bytes())
    values: dict[str, float] = {}
    lines_of: dict[str, int] = {}
    extras: list[tuple[str, str]] = []
    fittyp: int | None = None
    section = ""
    in_table = False

    for number, raw_line in enumerate(text.splitlines(), start=1):
        line = raw_line.strip()
        if not line or line[0] in "$!":
            continue
        if line[0] == "[":
            match = _SECTION.match(_strip_comment(line))
            if match is None:
                raise TirFormatError(name, number, None, f"malformed section header {line!r}")
            section = match.group(1).upper()
            in_table = False
            continue
        if line[0] == "{":
            in_table = True  # table header, e.g. "{radial width}" of [SHAPE]
            continue
        if in_table:
            continue  # table row
        content = _strip_comment(line)
        key_text, equals, value_text = content.partition("=")
        key = key_text.strip()
        if not equals or _KEY.match(key) is None:
            token = content.split()[0] if content.split() else content
            raise TirFormatError(
                name, number, token, f"expected 'KEY = value', got {raw_line.strip()!r}"
            )
        key = key.upper()
        value = value_text.strip()
        if not value:
            raise TirFormatError(name, number, key, "missing value after '='")

        if key == "FITTYP" or key in SECTIONS:
            if _NUMBER.match(value) is None:
                raise TirFormatError(
                    name, number, key, f"non-numeric value {value!r} for a numeric key"
                )
            if key in lines_of:
                raise TirFormatError(
                    name, number, key, f"given twice (first on line {lines_of[key]})"
                )
            lines_of[key] = number
            number_value = float(value.replace("D", "E").replace("d", "e"))
            if key == "FITTYP":
                if number_value not in SUPPORTED_FITTYP:
                    raise TirFormatError(
                        name,
                        number,
                        key,
                        f"unsupported FITTYP {value}: plant.tire implements MF 5.2 / PAC2002 "
                        f"(FITTYP {' or '.join(str(f) for f in SUPPORTED_FITTYP)})",
                    )
                fittyp = int(number_value)
            else:
                values[key] = number_value
            continue

        if section == "UNITS" and key in _SI_UNITS:
            unit = _unquote(value).strip().lower()
            if unit not in _SI_UNITS[key]:
                raise TirFormatError(
                    name, number, key, f"unit {value} is not supported (SI units only)"
                )
        elif section in CHECKED_SECTIONS and key not in KNOWN_UNUSED_KEYS:
            message = f"unknown key in [{section}] (not an MF 5.2 / PAC2002 coefficient)"
            if strict:
                message += "; read_tir(strict=False) skips it"
                raise TirFormatError(name, number, key, message)
            warnings.warn(f"{name}, line {number}, key {key}: {message}", TirWarning, stacklevel=2)
        extras.append((f"{section}.{key}" if section else key, _unquote(value)))

    for key in _REQUIRED:
        if key not in lines_of:
            raise TirFormatError(name, None, key, "required key is missing")
    assert fittyp is not None
    try:
        return TireParameters(FITTYP=fittyp, source=name, extras=tuple(extras), **values)
    except ValueError as error:
        raise TirFormatError(name, None, None, str(error)) from error

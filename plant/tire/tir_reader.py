"""Reader for ADAMS ``.tir`` tire property files: MF 5.2 / PAC2002 and MF-Tyre 6.1 / 6.2.

File syntax accepted
--------------------
* ``[SECTION]`` headers; ``KEY = value`` lines; ``$`` or ``!`` starts a comment line, and a
  ``$`` or ``!`` outside quotes starts a trailing comment after a value;
* values are numbers (``1``, ``-0.5``, ``8.731E-5``, Fortran ``1.0D-3``) or strings, quoted
  (``'meter'``, ``"x"``) or bare (``LEFT``); CRLF, LF or CR line endings;
* a ``{...}`` line opens a table (``[SHAPE]``, load curves); its rows up to the next section
  are ignored.

Versions
--------
``FITTYP`` picks the version: 6 or 21 is MF 5.2 (evaluated by :mod:`plant.tire.mf52`), 61 or
62 is MF-Tyre 6.1 / 6.2 (:mod:`plant.tire.mf6x`); any other value is an error naming the valid
choices. ``TireParameters.version`` says which version a file is, ``.unsupported`` what of its
model is not evaluated (turn slip, Mx, the MF 6.2 vertical model ...).

Keys and defaults (MFeval 4.0 behaviour)
----------------------------------------
A key means the same in any section (MFeval reads the file into one flat structure). Keys the
equations of the file's version use become :class:`~plant.tire.TireParameters` fields; a missing
scaling factor is 1 and a missing coefficient 0, as in MFeval; see :mod:`plant.tire.parameters`
for the few other defaults. ``FITTYP``, ``FNOMIN`` and ``UNLOADED_RADIUS`` are required, and for
MF 6.x also the keys of ``MF6X_REQUIRED`` (pressures, structural stiffnesses, the shape / peak /
stiffness coefficients without which there is no force). An MF 5.2 file's MF 6.x keys (pressure
terms ...) are not evaluated: they stay in ``extras``, as does everything else the version does
not use.

Unknown keys: in the sections that hold coefficients (``[DIMENSION]``, ``[VERTICAL]``, the five
``*_RANGE`` sections, ``[OPERATING_CONDITIONS]``, ``[SCALING_COEFFICIENTS]`` and the five
``*_COEFFICIENTS`` sections of forces and moments) a key must be a coefficient or one of the
known keys of the MF-Tyre family that are not evaluated (``KNOWN_UNUSED_KEYS``); any other key
there is most likely a typo that would silently default to 0, so it raises
:class:`TirFormatError` (``strict=False`` turns this into a :class:`TirWarning` and keeps the
entry in ``extras``). Keys in other sections (``[MDI_HEADER]``, ``[MODEL]`` switches,
``[TIRE_CONDITIONS]``, turn-slip, inertia, contact-patch ...) are accepted as they are.
``[UNITS]`` must be SI (meter, newton, radian, second, kg, pascal): nothing is converted.
Values are checked after reading: ranges (FZMIN <= FZMAX ...), for MF 6.x a positive NOMPRES
and an INFLPRES inside [PRESMIN, PRESMAX].

Errors name the file, the 1-based line number and the key.
"""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path
from typing import Any

from plant.tire._layout import SECTIONS
from plant.tire.parameters import (
    MF6X_FITTYP,
    MF6X_ONLY_FIELDS,
    MF52_FITTYP,
    SUPPORTED_FITTYP,
    VERSION_NAMES,
    TireParameterError,
    TireParameters,
)

__all__ = ["KNOWN_UNUSED_KEYS", "MF6X_REQUIRED", "TirFormatError", "TirWarning", "read_tir"]

#: Sections whose keys are checked against the coefficient and known-unused key lists.
CHECKED_SECTIONS: frozenset[str] = frozenset(
    "DIMENSION VERTICAL LONG_SLIP_RANGE SLIP_ANGLE_RANGE INCLINATION_ANGLE_RANGE "
    "VERTICAL_FORCE_RANGE INFLATION_PRESSURE_RANGE OPERATING_CONDITIONS SCALING_COEFFICIENTS "
    "LONGITUDINAL_COEFFICIENTS OVERTURNING_COEFFICIENTS LATERAL_COEFFICIENTS "
    "ROLLING_COEFFICIENTS ALIGNING_COEFFICIENTS".split()
)

#: Keys an MF 6.1 / 6.2 file must give: the pressures of dpi (4.E2b), the structural
#: stiffnesses of the relaxation lengths sigma = K / C, and the shape, peak and stiffness
#: coefficients whose default 0 would give a tire without longitudinal or lateral force
#: (Cx, mu_x, Kxk of (4.E11)-(4.E15); Cy, mu_y, Kya of (4.E21)-(4.E25), PKY4 being the MF 6.1
#: curvature of Kya that MF 5.2 fixes at 2).
MF6X_REQUIRED: tuple[str, ...] = (
    "INFLPRES", "NOMPRES", "LONGITUDINAL_STIFFNESS", "LATERAL_STIFFNESS",
    "PCX1", "PDX1", "PKX1", "PCY1", "PDY1", "PKY1", "PKY2", "PKY4",
)  # fmt: skip

#: Keys of the MF-Tyre / PAC2002 family that are not evaluated (turn slip, Mx, MF 6.2 vertical
#: model, PAC2002 low-speed terms ...); for an MF 5.2 file also its MF 6.x keys (pressure ...).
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
    "QBZ6 QBZ7 QBZ8 QDZ5 QDZ10 QDZ11 PPZ1 PPZ2 QPZ1 QPZ2 "
    # [OPERATING_CONDITIONS], [INFLATION_PRESSURE_RANGE] of MF 6.x
    "INFLPRES NOMPRES PRESMIN PRESMAX".split()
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
    """A ``.tir`` file that cannot be read (message names file, line and key)."""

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
    """Read an ADAMS ``.tir`` tire property file: MF 5.2 / PAC2002 or MF-Tyre 6.1 / 6.2.

    The version is the file's ``FITTYP`` (6 / 21: MF 5.2, 61: MF 6.1, 62: MF 6.2);
    ``TireParameters.version`` names it and ``TireParameters.unsupported`` lists what of the
    file's model is not evaluated (``describe()`` gives both in one line).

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
        of a numeric key, a key given twice, unknown key (strict), non-SI unit, a missing
        required key (``FITTYP``/``FNOMIN``/``UNLOADED_RADIUS``; for MF 6.x also
        ``MF6X_REQUIRED``), an unknown FITTYP, an invalid value (e.g. FZMIN > FZMAX, an
        INFLPRES outside [PRESMIN, PRESMAX]). The message names the file, the line number and
        the key.
    FileNotFoundError
        If ``path`` does not exist.
    """
    name = str(path)
    text = _decode(Path(path).read_bytes())
    # pass 1: syntax; every KEY = value entry with its line and section
    entries: list[tuple[int, str, str, str]] = []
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
        entries.append((number, section, key, value))

    # the version decides which keys are evaluated
    fittyp: int | None = None
    for number, _, key, value in entries:
        if key == "FITTYP":
            fittyp = _fittyp(name, number, value)
            break
    if fittyp is None:
        raise TirFormatError(name, None, "FITTYP", "required key is missing")
    fields = set(SECTIONS) - {"FITTYP", "ALPHA_STAR"}
    if fittyp in MF52_FITTYP:
        fields -= MF6X_ONLY_FIELDS

    # pass 2: values
    values: dict[str, float] = {}
    lines_of: dict[str, int] = {}
    extras: list[tuple[str, str]] = []
    for number, section, key, value in entries:
        if key == "FITTYP" or key in fields:
            if _NUMBER.match(value) is None:
                raise TirFormatError(
                    name, number, key, f"non-numeric value {value!r} for a numeric key"
                )
            if key in lines_of:
                raise TirFormatError(
                    name, number, key, f"given twice (first on line {lines_of[key]})"
                )
            lines_of[key] = number
            if key != "FITTYP":
                values[key] = float(value.replace("D", "E").replace("d", "e"))
            continue
        if section == "UNITS" and key in _SI_UNITS:
            unit = _unquote(value).strip().lower()
            if unit not in _SI_UNITS[key]:
                raise TirFormatError(
                    name, number, key, f"unit {value} is not supported (SI units only)"
                )
        elif (
            section in CHECKED_SECTIONS and key not in KNOWN_UNUSED_KEYS and key not in SECTIONS
        ):
            message = f"unknown key in [{section}] (not a Magic Formula coefficient)"
            if strict:
                message += "; read_tir(strict=False) skips it"
                raise TirFormatError(name, number, key, message)
            warnings.warn(f"{name}, line {number}, key {key}: {message}", TirWarning, stacklevel=2)
        extras.append((f"{section}.{key}" if section else key, _unquote(value)))

    required = _REQUIRED + (MF6X_REQUIRED if fittyp in MF6X_FITTYP else ())
    for key in required:
        if key not in lines_of:
            raise TirFormatError(
                name, None, key, f"required key is missing ({VERSION_NAMES[fittyp]} needs it)"
            )
    kwargs: dict[str, Any] = dict(values)
    try:
        return TireParameters(FITTYP=fittyp, source=name, extras=tuple(extras), **kwargs)
    except TireParameterError as error:
        line_of_key = lines_of.get(error.key) if error.key is not None else None
        raise TirFormatError(name, line_of_key, error.key, str(error)) from error


def _fittyp(name: str, number: int, value: str) -> int:
    if _NUMBER.match(value) is not None:
        code = float(value.replace("D", "E").replace("d", "e"))
        if code in SUPPORTED_FITTYP:
            return int(code)
    choices = ", ".join(f"{code} ({VERSION_NAMES[code]})" for code in SUPPORTED_FITTYP)
    raise TirFormatError(
        name, number, "FITTYP", f"unsupported FITTYP {value}: plant.tire implements {choices}"
    )

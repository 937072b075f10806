"""ADAMS .tir reader: syntax, defaults, and clear errors for malformed files."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from plant.tire import WMDS_TIRE_FILE, TireParameters, TirFormatError, TirWarning, read_tir

DATA = Path(__file__).resolve().parents[1] / "data"

BASE_TEXT = WMDS_TIRE_FILE.read_text()


def _write(tmp_path: Path, text: str, name: str = "tire.tir", newline: str = "\n") -> Path:
    path = tmp_path / name
    path.write_bytes(text.replace("\n", newline).encode())
    return path


def _replace_line(text: str, key: str, new_line: str) -> tuple[str, int]:
    """Replace the line defining ``key``; return the new text and the 1-based line number."""
    lines = text.splitlines()
    for number, line in enumerate(lines, start=1):
        if re.match(rf"\s*{key}\s*=", line):
            lines[number - 1] = new_line
            return "\n".join(lines) + "\n", number
    raise AssertionError(f"{key} not in text")


def _insert_after(text: str, key: str, new_line: str) -> tuple[str, int]:
    lines = text.splitlines()
    for number, line in enumerate(lines, start=1):
        if re.match(rf"\s*{key}\s*=", line):
            lines.insert(number, new_line)
            return "\n".join(lines) + "\n", number + 1
    raise AssertionError(f"{key} not in text")


def _fields(tire: TireParameters) -> dict[str, object]:
    return {f.name: getattr(tire, f.name) for f in dataclasses.fields(tire) if f.name != "source"}


# --------------------------------------------------------------------------- syntax
def test_crlf_lf_and_cr_line_endings_give_identical_parameters(tmp_path: Path) -> None:
    lf = read_tir(_write(tmp_path, BASE_TEXT, "lf.tir", "\n"))
    crlf = read_tir(_write(tmp_path, BASE_TEXT, "crlf.tir", "\r\n"))
    cr = read_tir(_write(tmp_path, BASE_TEXT, "cr.tir", "\r"))
    assert lf == crlf == cr
    assert _fields(lf) == _fields(crlf) == _fields(cr)
    np.testing.assert_array_equal(lf.as_array(), crlf.as_array())
    assert lf.source.endswith("lf.tir") and crlf.source.endswith("crlf.tir")


def test_reads_shared_crlf_files() -> None:
    mf52 = read_tir(DATA / "MagicFormula52_Parameters.tir")
    assert b"\r\n" in (DATA / "MagicFormula52_Parameters.tir").read_bytes()
    assert (mf52.FNOMIN, mf52.UNLOADED_RADIUS, mf52.PKY1, mf52.QDZ6) == (
        9416.6,
        0.4,
        -29.1,
        -0.0012362,
    )
    assert mf52.PHX2 == -0.0011733  # value followed by a trailing '$' comment
    generic = read_tir(DATA / "Generic_Pac02Tire.tir")  # '!' comment lines, tabs
    assert generic.VERTICAL_STIFFNESS == 1e6 and generic.PTY2 == 2.5
    # keys MF 5.2 does not use are kept verbatim, not lost
    extras = dict(generic.extras)
    assert extras["LONGITUDINAL_COEFFICIENTS.PTX4"] == "0.1"
    assert extras["MODEL.TYRESIDE"] == "LEFT"


def test_comments_quotes_tables_and_number_formats(tmp_path: Path) -> None:
    text = BASE_TEXT.replace(
        "[UNITS]",
        "! a bang comment line\n"
        "[SHAPE]\n{radial width}\n 1.0    0.0\n 1.0    0.4\n 0.9    1.0\n"
        "[UNITS]",
    )
    text, _ = _replace_line(text, "FILE_TYPE", "FILE_TYPE = 'tir $ not a comment' $ a comment")
    text, _ = _replace_line(text, "PKX1", "PKX1=2.0D+1 ! Fortran exponent, bang comment")
    text, _ = _replace_line(text, "PHY2", "  PHY2   =   -6.6688E-5\t$ tab before comment")
    text, _ = _replace_line(text, "TYRESIDE", "TYRESIDE = LEFT")
    tire = read_tir(_write(tmp_path, text))
    assert tire.PKX1 == 20.0 and tire.PHY2 == -6.6688e-5
    extras = dict(tire.extras)
    assert extras["MDI_HEADER.FILE_TYPE"] == "tir $ not a comment"
    assert extras["MODEL.TYRESIDE"] == "LEFT"
    assert not any(key.startswith("SHAPE") for key in extras)  # table rows ignored


def test_missing_coefficients_default_like_mfeval(tmp_path: Path) -> None:
    text = BASE_TEXT
    for key in ("LKY", "LMUX", "PKY3", "QBZ10", "FZMAX", "LONGVL", "VXLOW", "BREFF"):
        text, _ = _replace_line(text, key, "$ removed")
    tire = read_tir(_write(tmp_path, text))
    assert tire.LKY == 1.0 and tire.LMUX == 1.0  # scaling factors: 1
    assert tire.PKY3 == 0.0 and tire.QBZ10 == 0.0 and tire.BREFF == 0.0  # coefficients: 0
    assert tire.FZMAX == np.inf  # missing range: unbounded
    assert (tire.LONGVL, tire.VXLOW) == (16.7, 1.0)  # ADAMS defaults


# --------------------------------------------------------------------------- errors
def test_line_that_is_not_key_value_names_file_line_and_key(tmp_path: Path) -> None:
    text, line = _replace_line(BASE_TEXT, "PKY1", "PKY1   -19.797")
    path = _write(tmp_path, text)
    with pytest.raises(TirFormatError) as error:
        read_tir(path)
    message = str(error.value)
    assert str(path) in message and f"line {line}" in message and "PKY1" in message
    assert (error.value.path, error.value.line, error.value.key) == (str(path), line, "PKY1")


def test_non_numeric_value_names_file_line_and_key(tmp_path: Path) -> None:
    text, line = _replace_line(BASE_TEXT, "QDZ1", "QDZ1 = 0.12x  $ typo")
    path = _write(tmp_path, text)
    with pytest.raises(TirFormatError, match=rf"line {line}, key QDZ1: non-numeric value"):
        read_tir(path)
    text, line = _replace_line(BASE_TEXT, "FNOMIN", "FNOMIN = '4000'")
    with pytest.raises(TirFormatError, match=rf"line {line}, key FNOMIN"):
        read_tir(_write(tmp_path, text))
    text, line = _replace_line(BASE_TEXT, "PCX1", "PCX1 =   $ value forgotten")
    with pytest.raises(TirFormatError, match=rf"line {line}, key PCX1: missing value"):
        read_tir(_write(tmp_path, text))


@pytest.mark.parametrize("fittyp", ["5", "6.5", "'6'", "60", "63", "7"])
def test_unknown_fittyp_is_rejected(tmp_path: Path, fittyp: str) -> None:
    text, line = _replace_line(BASE_TEXT, "FITTYP", f"FITTYP = {fittyp}")
    path = _write(tmp_path, text)
    with pytest.raises(TirFormatError, match=rf"{re.escape(str(path))}, line {line}, key FITTYP"):
        read_tir(path)
    # the message lists the valid choices
    with pytest.raises(TirFormatError, match=r"6 \(MF 5.2 / PAC2002\).*61 \(MF-Tyre 6.1\)"):
        read_tir(path)


def test_missing_required_key(tmp_path: Path) -> None:
    for key in ("FITTYP", "FNOMIN", "UNLOADED_RADIUS"):
        text, _ = _replace_line(BASE_TEXT, key, "$ removed")
        with pytest.raises(TirFormatError, match=rf"key {key}: required key is missing"):
            read_tir(_write(tmp_path, text))


def test_unknown_key_in_coefficient_section(tmp_path: Path) -> None:
    # a typo in a coefficient section would silently default to 0: strict reading rejects it
    text, line = _insert_after(BASE_TEXT, "PKY3", "PKY33 = 0.5")
    path = _write(tmp_path, text)
    with pytest.raises(TirFormatError, match=rf"line {line}, key PKY33: unknown key in \[LATERAL"):
        read_tir(path)
    with pytest.warns(TirWarning, match="PKY33"):
        lenient = read_tir(path, strict=False)
    assert dict(lenient.extras)["LATERAL_COEFFICIENTS.PKY33"] == "0.5"
    np.testing.assert_array_equal(lenient.as_array(), read_tir(WMDS_TIRE_FILE).as_array())


def test_known_unused_and_other_section_keys_are_accepted(tmp_path: Path) -> None:
    text, _ = _insert_after(BASE_TEXT, "PKY3", "PKY4 = 2.0  $ MF 6.1 term, unused by MF 5.2")
    text, _ = _insert_after(text, "QSY4", "QSY7 = 0.85")
    text += "[TURNSLIP_COEFFICIENTS]\nPDXP1 = 0.4\nANYTHING = 'x'\n"
    text, _ = _insert_after(text, "VXLOW", "SOME_SOLVER_SWITCH = 3")
    tire = read_tir(_write(tmp_path, text))
    extras = dict(tire.extras)
    assert extras["LATERAL_COEFFICIENTS.PKY4"] == "2.0"
    assert extras["TURNSLIP_COEFFICIENTS.ANYTHING"] == "x"
    assert extras["MODEL.SOME_SOLVER_SWITCH"] == "3"
    np.testing.assert_array_equal(tire.as_array(), read_tir(WMDS_TIRE_FILE).as_array())


def test_duplicate_key_is_rejected(tmp_path: Path) -> None:
    text, line = _insert_after(BASE_TEXT, "PKY1", "PKY1 = -20.0")
    with pytest.raises(TirFormatError, match=rf"line {line}, key PKY1: given twice"):
        read_tir(_write(tmp_path, text))


def test_non_si_units_are_rejected(tmp_path: Path) -> None:
    text, line = _replace_line(BASE_TEXT, "ANGLE", "ANGLE = 'degree'")
    with pytest.raises(TirFormatError, match=rf"line {line}, key ANGLE: unit"):
        read_tir(_write(tmp_path, text))


def test_malformed_section_header(tmp_path: Path) -> None:
    text = BASE_TEXT.replace("[ROLLING_COEFFICIENTS]", "[ROLLING_COEFFICIENTS")
    with pytest.raises(TirFormatError, match="malformed section header"):
        read_tir(_write(tmp_path, text))


def test_invalid_values_are_reported_with_the_file(tmp_path: Path) -> None:
    text, line = _replace_line(BASE_TEXT, "FZMIN", "FZMIN = 20000.0")
    path = _write(tmp_path, text)
    with pytest.raises(
        TirFormatError, match=rf"{re.escape(str(path))}, line {line}, key FZMIN: FZMIN > FZMAX"
    ):
        read_tir(path)

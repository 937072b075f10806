"""The wheel is the product: built from a copy of the checkout, installed into a fresh venv
outside it, it runs a paper maneuver and a SUMO scenario with every data file it needs.

The fresh venv borrows the third-party dependencies of the running interpreter's venv through
a plain path line in a ``.pth`` file (no download of numpy, numba, SUMO ...). A path line does
not process the ``.pth`` files of the directory it adds, so an editable install of the checkout
living there (setuptools' ``__editable__`` finder) stays inactive; the test asserts that the
packages are imported from the fresh venv and that the checkout is not on ``sys.path``.

The runs use their own numba and traffic caches: the SUMO scenario is really built and run from
the wheel's files (not answered from a cache the checkout filled), and the user's caches get no
entries for a temporary directory.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# what a clean checkout does not hold; everything else is copied to build the wheel from
_NOT_SOURCE = (".git", ".venv", "out", "build", "dist", "*.egg-info", "__pycache__",
               ".mypy_cache", ".pytest_cache", ".ruff_cache", "wmds-data")

# Runs inside the fresh venv: check where things come from, then call the `wmds` console-script
# entry point exactly as the generated script would.
_DRIVER = textwrap.dedent("""
    import json, sys
    from importlib.metadata import distribution
    from pathlib import Path
    venv, checkout = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
    def inside(p, d):
        return Path(p).resolve().is_relative_to(d)
    # the checkout's own folders (its root or a package in it); a venv inside the checkout
    # (make's .venv) lends the dependencies and is not the checkout
    bad = [p for p in sys.path if p and inside(p, checkout)
           and not inside(p, checkout / ".venv")]
    if bad:
        sys.exit(f"checkout on sys.path: {bad}")
    if any("__editable__" in type(f).__module__ for f in sys.meta_path):
        sys.exit("an editable finder is active: " + repr(sys.meta_path))
    dist = distribution("wmds")
    eps = [e for e in dist.entry_points if e.group == "console_scripts" and e.name == "wmds"]
    main = eps[0].load()
    import api, plant, scenarios, wmds_service
    mods = {m.__name__: m.__file__ for m in (api, plant, scenarios, wmds_service)}
    print(json.dumps({"dist": str(dist.locate_file("")), "modules": mods,
                      "entry_point": eps[0].value}))
    sys.stdout.flush()
    sys.argv = ["wmds", *sys.argv[3:]]
    sys.exit(main())
""")


def _site_packages(prefix: Path) -> Path:
    return Path(sysconfig.get_path("purelib", vars={"base": str(prefix),
                                                    "platbase": str(prefix)}))


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv holding the wheel built from a copy of the checkout."""
    base = tmp_path_factory.mktemp("packaging")
    src, wheels, venv = base / "src", base / "wheels", base / "venv"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(*_NOT_SOURCE))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", str(src), "-w", str(wheels)],
        cwd=base, env=env, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    (wheel,) = wheels.glob("wmds-*.whl")

    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   cwd=base, env=env, timeout=60)
    site_dir = _site_packages(venv)
    assert site_dir.is_dir(), site_dir
    deps = Path(sysconfig.get_path("purelib"))  # the running venv: numpy, numba, SUMO, ...
    (site_dir / "_wmds_test_deps.pth").write_text(f"{deps}\n")
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-compile",
         "--target", str(site_dir), str(wheel)],
        cwd=base, env=env, capture_output=True, text=True, timeout=120)
    assert install.returncode == 0, install.stdout + install.stderr
    return venv


def _wmds(venv: Path, *args: str, cwd: Path) -> tuple[dict, subprocess.CompletedProcess]:
    """Run the `wmds` entry point with the venv's interpreter from ``cwd`` (no PYTHONPATH)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["NUMBA_CACHE_DIR"] = str(venv.parent / "numba-cache")  # shared by the runs here
    env["WMDS_CACHE_DIR"] = str(venv.parent / "wmds-cache")
    python = venv / "bin" / "python"
    proc = subprocess.run([str(python), "-c", _DRIVER, str(venv), str(ROOT), *args],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(proc.stdout.splitlines()[0]), proc


def _check_metrics(out: Path, scenario: str) -> None:
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == scenario and metrics["setup"] == "dynCLC"
    assert metrics["finite"] is True
    for axis in ("ax", "ay", "yaw_acc"):
        for key in ("rms", "max_abs", "p95_abs"):
            value = metrics["errors"][axis][key]
            assert isinstance(value, float) and math.isfinite(value), (axis, key, value)


def test_wheel_runs_paper_maneuver_and_sumo_scenario_outside_checkout(
        installed: Path, tmp_path: Path) -> None:
    venv = installed.resolve()
    where, _ = _wmds(venv, "run", "--scenario", "horizontal8", "--setup", "dynCLC",
                     "--duration", "3", "--out", str(tmp_path / "D"), cwd=tmp_path)
    assert where["entry_point"] == "api.cli:main"
    assert Path(where["dist"]).resolve().is_relative_to(venv), where
    for name, file in where["modules"].items():
        assert Path(file).resolve().is_relative_to(venv), (name, file)
    _check_metrics(tmp_path / "D", "horizontal8")
    # the SUMO files (networks, routes, configs) come from the wheel's `scenarios` package
    _wmds(venv, "run", "--scenario", "sumo-right-turn", "--setup", "dynCLC",
          "--out", str(tmp_path / "D2"), cwd=tmp_path)
    _check_metrics(tmp_path / "D2", "sumo-right-turn")


def test_wheel_holds_every_data_file(installed: Path) -> None:
    """Every non-Python file the checkout's packages hold is in the install (no silent gap)."""
    site_dir = _site_packages(installed)
    missing = []
    for package in ("plant", "wmds_service", "api", "scenarios"):
        for path in (ROOT / package).rglob("*"):
            if (path.is_dir() or "__pycache__" in path.parts or path.suffix in (".py", ".pyc")
                    or path.name.startswith(".")):  # repository metadata (.gitattributes)
                continue
            rel = path.relative_to(ROOT)
            if not (site_dir / rel).is_file():
                missing.append(str(rel))
    assert not missing, f"not shipped in the wheel: {missing}"

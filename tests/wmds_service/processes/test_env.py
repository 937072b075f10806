"""The child environment: this tree first on the path, headless, numba cache, extras."""

from __future__ import annotations

import asyncio
import json
import os
from pathlib import Path

import pytest

import wmds_service
from wmds_service.processes import child_env, run_python, start_python
from wmds_service.processes.env import PACKAGE_ROOT

_SHOW = ("import json, os, sys, wmds_service; print(json.dumps({'file': wmds_service.__file__, "
         "'env': {k: os.environ.get(k) for k in sys.argv[1:]}}))")


def test_package_root_is_the_folder_holding_this_wmds_service() -> None:
    assert PACKAGE_ROOT == Path(wmds_service.__file__).resolve().parents[1]


def test_this_tree_comes_first_then_extra_folders_then_the_inherited_path(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(["/inherited/a", "/inherited/b"]))
    env = child_env(extra_path=[Path("/extra")])
    assert env["PYTHONPATH"].split(os.pathsep) == [str(PACKAGE_ROOT), "/extra", "/inherited/a",
                                                   "/inherited/b"]
    monkeypatch.delenv("PYTHONPATH")
    assert child_env()["PYTHONPATH"] == str(PACKAGE_ROOT)  # no empty entry (= the cwd)


def test_children_are_headless_and_unbuffered_unless_the_user_chose(
        monkeypatch: pytest.MonkeyPatch) -> None:
    for key in ("SDL_VIDEODRIVER", "SDL_AUDIODRIVER", "PYTHONUNBUFFERED"):
        monkeypatch.delenv(key, raising=False)
    env = child_env()
    assert (env["SDL_VIDEODRIVER"], env["SDL_AUDIODRIVER"]) == ("dummy", "dummy")
    assert env["PYGAME_HIDE_SUPPORT_PROMPT"] == "1" and env["PYTHONUNBUFFERED"] == "1"
    monkeypatch.setenv("SDL_VIDEODRIVER", "x11")
    monkeypatch.setenv("PYTHONUNBUFFERED", "")
    env = child_env()
    assert env["SDL_VIDEODRIVER"] == "x11" and env["PYTHONUNBUFFERED"] == ""


def test_a_numba_cache_dir_is_given_as_is(monkeypatch: pytest.MonkeyPatch,
                                          tmp_path: Path) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", "/parent/cache")
    env = child_env(numba_cache_dir=tmp_path)
    assert env["NUMBA_CACHE_DIR"] == str(tmp_path)
    assert child_env()["NUMBA_CACHE_DIR"] == "/parent/cache"  # inherited otherwise
    assert os.environ["NUMBA_CACHE_DIR"] == "/parent/cache"  # this process is not changed


def test_extras_win_and_must_be_strings() -> None:
    env = child_env({"SDL_VIDEODRIVER": "offscreen", "WMDS_X": "7"})
    assert env["SDL_VIDEODRIVER"] == "offscreen" and env["WMDS_X"] == "7"
    assert "WMDS_X" not in os.environ
    with pytest.raises(TypeError, match="WMDS_X must be a str, got 7"):
        child_env({"WMDS_X": 7})  # type: ignore[dict-item]


def test_a_child_started_elsewhere_imports_this_tree(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PYTHONPATH", raising=False)  # only child_env puts this tree there
    proc = run_python(["-c", _SHOW, "WMDS_X", "SDL_VIDEODRIVER"], env_extra={"WMDS_X": "a b"},
                      cwd=tmp_path, timeout_s=60)
    assert proc.returncode == 0, proc.stderr
    seen = json.loads(proc.stdout)
    assert Path(seen["file"]).resolve() == Path(wmds_service.__file__).resolve()
    assert seen["env"]["WMDS_X"] == "a b"
    assert seen["env"]["SDL_VIDEODRIVER"] == child_env()["SDL_VIDEODRIVER"]


def test_an_asyncio_child_gets_the_same_environment(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PYTHONPATH", raising=False)
    async def run() -> tuple[int, bytes]:
        proc = await start_python(["-c", _SHOW, "WMDS_X"], env_extra={"WMDS_X": "async"},
                                  stdout=asyncio.subprocess.PIPE, cwd=tmp_path)
        out, _ = await proc.communicate()
        return proc.returncode or 0, out

    code, out = asyncio.run(run())
    seen = json.loads(out)
    assert code == 0 and seen["env"]["WMDS_X"] == "async"
    assert Path(seen["file"]).resolve() == Path(wmds_service.__file__).resolve()


def test_misuse_is_refused() -> None:
    with pytest.raises(TypeError, match="not one string"):
        run_python("-c pass")
    with pytest.raises(TypeError, match="pass env_extra"):
        asyncio.run(start_python(["-c", "pass"], env={}))

"""Fixtures of the regress tests: calling ``wmds regress`` in-process, writing suite files,
and a real ``wmds serve`` subprocess on 127.0.0.1 (with an API key)."""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import SimpleNamespace

import httpx
import pytest

from wmds_service.regress import command

ROOT = Path(__file__).resolve().parents[3]
API_KEY = "regress-test-key-0123456789"


def _regress(capsys: pytest.CaptureFixture[str]) -> Callable[..., SimpleNamespace]:
    def call(*argv: str) -> SimpleNamespace:
        parser = argparse.ArgumentParser()
        command.add_arguments(parser)
        capsys.readouterr()
        rc = command.run(parser.parse_args(list(argv)))
        out = capsys.readouterr()
        return SimpleNamespace(rc=rc, out=out.out, err=out.err)

    return call


@pytest.fixture
def regress(capsys: pytest.CaptureFixture[str]) -> Callable[..., SimpleNamespace]:
    """``regress("--suite", path, ...)`` -> (rc, out, err)."""
    return _regress(capsys)


@pytest.fixture
def write_suite(tmp_path: Path) -> Callable[[str, str], Path]:
    """``write_suite(text, name="s")`` writes ``tmp_path/<name>.toml``."""

    def write(text: str, name: str = "s") -> Path:
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        return path

    return write


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SimpleNamespace]:
    """``python -m api`` on a free loopback port with ``WMDS_API_KEY``, two workers."""
    data = tmp_path_factory.mktemp("regress-server")
    port = _free_port()
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    env.update({"WMDS_API_KEY": API_KEY, "WMDS_MAX_WORKERS": "2"})
    log = (data / "server.log").open("ab")
    proc = subprocess.Popen(
        [sys.executable, "-m", "api", "--host", "127.0.0.1", "--port", str(port),
         "--data-dir", str(data / "data")],
        cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60.0
    while True:
        if proc.poll() is not None:
            pytest.fail(f"server exited: {(data / 'server.log').read_text()[-2000:]}")
        try:
            if httpx.get(f"{url}/healthz", timeout=1.0).status_code == 200:
                break
        except httpx.HTTPError:
            pass
        if time.monotonic() > deadline:
            os.killpg(proc.pid, signal.SIGKILL)
            pytest.fail("server did not come up in 60 s")
        time.sleep(0.1)
    yield SimpleNamespace(url=url, key=API_KEY)
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(15)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)
    log.close()

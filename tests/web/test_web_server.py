"""``path-detail view`` as a subprocess: it serves only its own files (a path-traversal request gets 404), on
127.0.0.1 only, stops on SIGINT with exit 0, and bad input (a port in use, an unreadable model or detail)
exits 2 with one line before anything is served."""

from __future__ import annotations

import http.client
import json
import re
import signal
import socket
import subprocess
import sys
import time

import pytest

from helpers import SAMPLES

VIEW = [sys.executable, "-m", "path_detail.cli.main", "view"]


def start(tmp_path, *args):
    report = tmp_path / "r.json"
    proc = subprocess.Popen([*VIEW, *args, "--report", str(report)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    for line in proc.stdout:
        match = re.search(r"serving (http://127\.0\.0\.1:(\d+)/)", line)
        if match:
            return proc, int(match.group(2)), json.loads(report.read_text())
        assert time.monotonic() < deadline
    proc.wait()
    pytest.fail(f"view exited {proc.returncode} without serving: {proc.stderr.read()}")


def get(port: int, path: str, host: str = "127.0.0.1") -> tuple[int, bytes]:
    conn = http.client.HTTPConnection(host, port, timeout=10)
    conn.putrequest("GET", path, skip_accept_encoding=True)  # the path exactly as given, no normalizing
    conn.endheaders()
    response = conn.getresponse()
    body = response.read()
    conn.close()
    return response.status, body


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    proc, port, report = start(tmp_path_factory.mktemp("view"), str(SAMPLES / "plane.obj"), "--relief-size", "0")
    yield proc, port, report
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def test_serves_its_own_files_and_nothing_else(served):
    _, port, report = served
    assert report["url"] == f"http://127.0.0.1:{port}/" and report["port"] == port
    status, body = get(port, "/")
    assert status == 200 and b'<canvas id="canvas"' in body
    for name in report["files"]:
        assert get(port, f"/{name}?v=1")[0] == 200, name
    manifest = json.loads(get(port, "/scene.json")[1])
    assert manifest["format"] == "path-detail/web"
    for path in ("/../../../../etc/passwd", "/..%2f..%2f..%2fetc%2fpasswd", "/%2e%2e/%2e%2e/etc/passwd",
                 "//etc/passwd", "/static/viewer.js", "/render/web/export.py", "/.git/config", "/nothing.js",
                 "/index.html/", "/..\\..\\etc\\passwd"):
        status, body = get(port, path)
        assert status == 404, path
        assert b"root:" not in body


def test_listens_on_127_0_0_1_only(served):
    _, port, _ = served
    # 127.0.0.2 is the loopback interface too: a server bound to every address would answer there
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection(("127.0.0.2", port), timeout=5).close()
    assert get(port, "/")[0] == 200


def test_sigint_stops_it_with_exit_0(served):
    proc, port, _ = served
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=20) == 0
    err = proc.stderr.read()
    assert "Traceback" not in err and "stopped" in err
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection(("127.0.0.1", port), timeout=5).close()


def _fails(args, tmp_path):
    done = subprocess.run([*VIEW, *args], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "serving" not in done.stdout and "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:")
    return lines[0]


def test_port_in_use_exits_2_before_serving(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        line = _fails([str(SAMPLES / "plane.obj"), "--relief-size", "0", "--port", str(port)], tmp_path)
    assert f"--port {port}" in line


def test_unreadable_model_or_detail_exits_2(tmp_path):
    assert "nothing.obj" in _fails([str(tmp_path / "nothing.obj")], tmp_path)
    bad = tmp_path / "bad.paths.json"
    bad.write_text("{not json")
    assert "bad.paths.json" in _fails([str(SAMPLES / "plane.obj"), "--detail", str(bad)], tmp_path)
    folder = tmp_path / "file"
    folder.write_text("")
    assert "--export" in _fails([str(SAMPLES / "plane.obj"), "--export", str(folder)], tmp_path)

"""The viewer's HTTP server: a fixed map of names to bytes (``export.Site.files``), on 127.0.0.1 only.

``GET /`` is ``index.html``; ``GET /NAME`` (a query string or fragment ignored) is the file ``NAME`` when the
map has it; anything else — other names, folders, ``..``, encoded slashes — is 404. Nothing is read from
disk while serving, so no request can reach a file outside the map. ``HEAD`` is answered like ``GET``
without the body; other methods get 405.
"""

from __future__ import annotations

import http.server
import mimetypes
import threading
from collections.abc import Mapping
from urllib.parse import urlsplit

from path_detail.encode.errors import UsageError

HOST = "127.0.0.1"
TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
         ".json": "application/json", ".bin": "application/octet-stream", ".glb": "model/gltf-binary",
         ".LICENSE": "text/plain; charset=utf-8"}


def content_type(name: str) -> str:
    suffix = name[name.rfind("."):] if "." in name else ""
    return TYPES.get(suffix) or mimetypes.guess_type(name)[0] or "application/octet-stream"


class _Handler(http.server.BaseHTTPRequestHandler):
    files: Mapping[str, bytes] = {}
    server_version = "path-detail-view"
    sys_version = ""

    def _lookup(self) -> tuple[str, bytes] | None:
        path = urlsplit(self.path).path
        name = "index.html" if path == "/" else path[1:] if path.startswith("/") else ""
        if not name or "/" in name or "\\" in name or "%" in name or name.startswith("."):
            return None
        data = self.files.get(name)
        return None if data is None else (name, data)

    def _answer(self, body: bool) -> None:
        found = self._lookup()
        if found is None:
            self.send_error(404, "not one of the viewer's files")
            return
        name, data = found
        self.send_response(200)
        self.send_header("Content-Type", content_type(name))
        self.send_header("Content-Length", str(len(data)))
        self.send_header("Cache-Control", "no-cache")
        self.end_headers()
        if body:
            self.wfile.write(data)

    def do_GET(self) -> None:  # noqa: N802 (the http.server interface)
        self._answer(True)

    def do_HEAD(self) -> None:  # noqa: N802
        self._answer(False)

    def _refuse(self) -> None:
        self.send_error(405, "the viewer's server only reads")

    do_POST = do_PUT = do_DELETE = do_PATCH = _refuse  # noqa: N815

    def log_message(self, format: str, *args: object) -> None:  # quiet: the command prints the URL
        pass


class SiteServer:
    """Serve ``files`` on ``127.0.0.1:port`` (0: a free port). Binding happens here, so a port in use
    raises :class:`UsageError` before anything is served."""

    def __init__(self, files: Mapping[str, bytes], port: int = 0) -> None:
        handler = type("Handler", (_Handler,), {"files": dict(files)})
        try:
            self.httpd = http.server.ThreadingHTTPServer((HOST, port), handler)
        except OSError as exc:
            raise UsageError(f"--port {port}: cannot listen on {HOST}:{port} ({exc.strerror or exc})") from exc
        self.httpd.daemon_threads = True
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        return int(self.httpd.server_address[1])

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}/"

    def serve_forever(self) -> None:
        self.httpd.serve_forever(poll_interval=0.2)

    def start(self) -> SiteServer:
        """Serve from a background thread (tests, embedding)."""
        self._thread = threading.Thread(target=self.serve_forever, daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        if self._thread is not None:
            self.httpd.shutdown()
            self._thread.join()
        self.httpd.server_close()

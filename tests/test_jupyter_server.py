"""A real Jupyter server opens a demo: ``jupyter server`` on a loopback port with a token and
jupytext's contents manager serves demos/jeffery/jeffery.py as a notebook (REST
/api/contents); a session starts a kernel of this Python in the demo's folder
(/api/sessions) and the cells run over the kernel's websocket. The outputs hold the
demo's asserted number (the half turn within 1 % of Jeffery's, coarse), a PNG picture of
the pressure scene and the notebook's progress bar (a widget)."""

from __future__ import annotations

import asyncio
import json
import os
import re
import secrets
import socket
import subprocess
import sys
import time
import urllib.request
import uuid
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
DEMO = "demos/jeffery/jeffery.py"
WIDGET = "application/vnd.jupyter.widget-view+json"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    """REST calls to a Jupyter server at ``base`` with ``token``."""

    def __init__(self, base: str, token: str) -> None:
        self.base, self.token = base, token

    def call(self, method: str, path: str, body: Any = None) -> Any:
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.base + path, data=data, method=method,
                                     headers={"Authorization": f"token {self.token}",
                                              "Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=30) as r:
            text = r.read()
        return json.loads(text) if text else None


def _message(code: str, session: str) -> dict[str, Any]:
    return {"header": {"msg_id": uuid.uuid4().hex, "msg_type": "execute_request",
                       "username": "test", "session": session, "version": "5.3",
                       "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())},
            "parent_header": {}, "metadata": {}, "channel": "shell", "buffers": [],
            "content": {"code": code, "silent": False, "store_history": True,
                        "user_expressions": {}, "allow_stdin": False, "stop_on_error": True}}


async def _execute(url: str, cells: list[str], timeout: float) -> list[dict[str, Any]]:
    """Run ``cells`` on the kernel's websocket ``url``; each cell's iopub outputs."""
    from tornado.websocket import websocket_connect

    ws = await websocket_connect(url)
    session = uuid.uuid4().hex
    outputs: list[dict[str, Any]] = []
    try:
        for code in cells:
            msg = _message(code, session)
            await ws.write_message(json.dumps(msg))
            idle = replied = False
            while not (idle and replied):
                raw = await asyncio.wait_for(ws.read_message(), timeout)
                assert raw is not None, "the kernel's websocket closed"
                m = json.loads(raw)
                if m.get("parent_header", {}).get("msg_id") != msg["header"]["msg_id"]:
                    continue
                kind = m["header"]["msg_type"]
                if m["channel"] == "shell" and kind == "execute_reply":
                    replied = True
                    c = m["content"]
                    assert c["status"] == "ok", f"{c.get('ename')}: {c.get('evalue')}\n{code}"
                elif kind == "status":
                    idle = m["content"]["execution_state"] == "idle"
                elif kind in ("stream", "display_data", "execute_result", "error"):
                    outputs.append(m["content"])
    finally:
        ws.close()
    return outputs


def test_a_jupyter_server_opens_and_runs_the_jeffery_demo(tmp_path: Path):
    pytest.importorskip("jupyter_server")
    pytest.importorskip("jupytext")
    t0 = time.perf_counter()
    port, token = _free_port(), secrets.token_hex(16)
    env = {**os.environ, "FSI_DEMO_COARSE": "1", "FSI_DEMO_OUTPUT": str(tmp_path / "results"),
           "FSI_STATIC_PLOTS": "1", "OMP_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get(
               "PYTHONPATH")])]),
           # the user's Jupyter settings and runtime files stay out of it
           "JUPYTER_CONFIG_DIR": str(tmp_path / "config"),
           "JUPYTER_RUNTIME_DIR": str(tmp_path / "runtime")}
    log = open(tmp_path / "server.log", "w")  # noqa: SIM115 (closed in finally)
    proc = subprocess.Popen(
        [sys.executable, "-m", "jupyter_server", "--ServerApp.ip=127.0.0.1",
         f"--ServerApp.port={port}", "--ServerApp.port_retries=0",
         f"--IdentityProvider.token={token}", "--ServerApp.open_browser=False",
         f"--ServerApp.root_dir={ROOT}", "--ServerApp.allow_root=True",
         "--ServerApp.contents_manager_class=jupytext.TextFileContentsManager"],
        env=env, stdout=log, stderr=subprocess.STDOUT, cwd=tmp_path)
    server = Server(f"http://127.0.0.1:{port}", token)
    try:
        deadline = time.monotonic() + 60
        while True:
            assert proc.poll() is None, (tmp_path / "server.log").read_text()
            try:
                server.call("GET", "/api/status")
                break
            except OSError:
                assert time.monotonic() < deadline, "the server did not answer in 60 s"
                time.sleep(0.3)
        started = time.perf_counter() - t0
        # the .py file, opened as a notebook by jupytext's contents manager
        model = server.call("GET", f"/api/contents/{DEMO}?type=notebook&content=1")
        assert model["type"] == "notebook"
        cells = [c["source"] for c in model["content"]["cells"] if c["cell_type"] == "code"]
        assert len(cells) >= 3 and any("fsi.run_case" in c for c in cells)
        # a kernel of this Python (the server's own ipykernel), in the demo's folder
        sess = server.call("POST", "/api/sessions", {
            "path": DEMO, "type": "notebook", "name": "jeffery.py",
            "kernel": {"name": "python3"}})
        kid = sess["kernel"]["id"]
        ws = f"ws://127.0.0.1:{port}/api/kernels/{kid}/channels?token={token}"
        outputs = asyncio.run(_execute(ws, cells, timeout=300))
        server.call("DELETE", f"/api/sessions/{sess['id']}")
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
    text = "".join(o.get("text", "") for o in outputs)
    data = [o.get("data", {}) for o in outputs]
    m = re.search(r"half turn [\d.]+ s, Jeffery [\d.]+ s, error ([+-][\d.]+) %", text)
    assert m is not None, text
    assert abs(float(m.group(1))) < 1.0  # the demo asserts it too
    assert any("image/png" in d for d in data)  # the pressure scene, static here
    try:
        import ipywidgets  # noqa: F401
    except ImportError:
        pass
    else:
        assert any(WIDGET in d for d in data)  # the run's notebook progress bar
    print(f"server up in {started:.1f} s; whole test {time.perf_counter() - t0:.1f} s")

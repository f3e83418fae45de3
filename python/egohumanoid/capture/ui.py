"""The recording page of ``record human --ui``: a local web page (loopback by default) to prepare,
start, save and discard takes, with the head camera's live frame, the tracking state and QA, and
the takes so far.

Routes: ``GET /`` the page; ``GET /status`` the recorder's state as JSON (refreshed by the
recording loop, never computed from this thread); ``GET /preview.jpg`` the newest camera frame
(204 without one); ``POST /command`` with ``{"cmd": "prepare" | "start" | "save" | "discard" |
"quit"}``. ``prepare`` answers with a readiness check (headset sending, body tracked, hands
tracked, camera running) without starting anything.
"""

from __future__ import annotations

import json
import logging
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

log = logging.getLogger(__name__)

PAGE = """<!doctype html>
<html><head><meta charset="utf-8"><title>egohumanoid record human</title>
<style>body{font-family:sans-serif;margin:1em}button{font-size:1.2em;margin:.2em}
#state{font-weight:bold}.bad{color:#b00}img{max-width:640px;border:1px solid #888}</style></head>
<body><h1>Recording: <span id="state">?</span> <span id="take"></span></h1>
<div><button id="prepare">Prepare</button><button id="start">Start</button>
<button id="save">Save</button><button id="discard">Discard</button></div>
<p id="ready"></p>
<img id="preview" alt="head camera">
<h2>Tracking and QA</h2><pre id="qa"></pre>
<h2>Takes</h2><table id="takes"><thead><tr><th>take</th><th>samples</th><th>s</th><th>Hz</th>
<th>problems</th></tr></thead><tbody></tbody></table>
<script>
async function send(cmd){const r=await fetch('/command',{method:'POST',body:JSON.stringify({cmd})});
 const j=await r.json(); if(j.ready){document.getElementById('ready').textContent=
 Object.entries(j.ready).map(([k,v])=>k+': '+(v?'ok':'NO')).join(', ');} refresh();}
for(const c of ['prepare','start','save','discard']){document.getElementById(c).onclick=()=>send(c);}
async function refresh(){const s=await (await fetch('/status')).json();
 document.getElementById('state').textContent=s.state; document.getElementById('take').textContent=s.take||'';
 const q={body_available:s.body_available,hand_active:s.hand_active,samples:s.samples,
  service_rate_hz:s.service_rate_hz,camera_frames:s.camera_frames,problems:s.problems_so_far};
 document.getElementById('qa').textContent=JSON.stringify(q,null,1);
 const tb=document.querySelector('#takes tbody'); tb.innerHTML='';
 for(const t of s.takes){const tr=document.createElement('tr');
  for(const v of [t.take,t.samples,t.duration_s.toFixed(1),t.service_rate_hz.toFixed(1),t.problems.join(', ')||'none'])
  {const td=document.createElement('td');td.textContent=v;tr.appendChild(td);} tb.appendChild(tr);}
 document.getElementById('preview').src='/preview.jpg?'+Date.now();}
refresh(); setInterval(refresh,500);
</script></body></html>
"""


def _handler(rec):
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, fmt, *args):  # to the project's log, not stderr
            log.debug("ui: " + fmt, *args)

        def _send(self, code: int, body: bytes = b"", ctype: str = "application/json") -> None:
            self.send_response(code)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def do_GET(self):  # noqa: N802 - http.server's name
            path = self.path.split("?")[0]
            if path == "/":
                self._send(200, PAGE.encode(), "text/html; charset=utf-8")
            elif path == "/status":
                self._send(200, json.dumps(rec.status_cache).encode())
            elif path == "/preview.jpg":
                jpg = rec.preview_jpeg()
                self._send(200, jpg, "image/jpeg") if jpg else self._send(204)
            else:
                self._send(404, b'{"error": "no such page"}')

        def do_POST(self):  # noqa: N802
            if self.path != "/command":
                return self._send(404, b'{"error": "no such page"}')
            try:
                n = int(self.headers.get("Content-Length", 0))
                cmd = json.loads(self.rfile.read(n) or b"{}").get("cmd")
            except (ValueError, AttributeError):
                return self._send(400, b'{"error": "send JSON {\\"cmd\\": ...}"}')
            if cmd == "prepare":
                return self._send(200, json.dumps({"ok": True, "ready": rec.readiness()}).encode())
            try:
                rec.commands.put(cmd)
            except ValueError as e:
                return self._send(400, json.dumps({"error": str(e)}).encode())
            self._send(200, b'{"ok": true}')

    return Handler


def serve_ui(rec, host: str = "127.0.0.1", port: int = 8765) -> ThreadingHTTPServer:
    """Serve the page for Recorder ``rec`` on a daemon thread; ``server.shutdown()`` stops it."""
    if host not in ("127.0.0.1", "localhost", "::1"):
        log.warning("the recording page listens on %s: anyone who reaches it can start and discard takes", host)
    server = ThreadingHTTPServer((host, port), _handler(rec))
    threading.Thread(target=server.serve_forever, daemon=True, name="record-ui").start()
    return server

"""The teaching page's web server (aiohttp, in a thread of its own; no rclpy here).

Routes (all JSON but the page itself; with a token every request carries ?token=T or the header
X-Teach-Token: T, else 403):
  GET  /             the page (static/index.html), GET /teach.js its script
  GET  /events       server-sent events: "state" (TeachSession.view, the map grid only when a new
                     map arrived since this client's last one) at every change, at most every
                     `period_s`; EventSource reconnects by itself when the node restarts
  GET  /api/state    the same view once (tests, scripts)
  POST /api/pick     {"leg": 0-3, "x": m}  -> the verifier's word on it (Candidate.to_dict)
  POST /api/keep     {"leg": 0-3}
  POST /api/undo     takes the last pick back
  POST /api/undo_set takes the last completed set back as a demonstration -> {"set", "reason"}
  POST /api/step     sends the set as /footstep_plan when the verifier passes it -> {"sent", "reason"}
  POST /api/reset    the episode ends, abandoned (left out of datasets), and the world restarts
  POST /api/end      the episode ends and is kept
The session is shared with the ROS callbacks under `lock`; `on_step(targets)` publishes a set and
`on_command(name, **fields)` ends the episode ("end" | "reset") or tells the recording that a set
was taken back ("undo_set", set=k). Both are called from the server's thread.
"""

from __future__ import annotations

import asyncio
import hmac
import ipaddress
import json
import threading
from dataclasses import dataclass
from importlib import resources

from aiohttp import web

from gail_footstep.teach.session import TeachSession

LOOPBACK = ("127.0.0.1", "localhost", "::1")


@dataclass(frozen=True)
class WebConfig:
    """Where the page is served."""

    host: str = "127.0.0.1"
    """Address to bind; anything but loopback needs a token [-]."""
    port: int = 8780
    """TCP port (8780: beside the Foxglove server of `gail-footstep viz` on 8765) [-]."""
    token: str = ""
    """Shared secret every request must carry ("" = none; required off loopback) [-]."""
    period_s: float = 0.1
    """Least time between two state events to one client [s wall]."""

    def __post_init__(self) -> None:
        if not 0 <= int(self.port) <= 65535:
            raise ValueError(f"port: must be 0-65535, got {self.port}")
        if not self.is_loopback and not self.token:
            raise ValueError(f"host {self.host!r} is not loopback: a token is required (token:=...)")
        if not self.period_s > 0.0:
            raise ValueError(f"period_s: must be > 0 s, got {self.period_s}")

    def page_url(self, port: int | None = None) -> str:
        """The page's address (with the token when there is one); port: the one bound, when
        config.port is 0 (any free one)."""
        host = self.host if ":" not in self.host else f"[{self.host}]"
        return f"http://{host}:{self.port if port is None else port}/" + (f"?token={self.token}" if self.token else "")

    @property
    def is_loopback(self) -> bool:
        if self.host in LOOPBACK:
            return True
        try:
            return ipaddress.ip_address(self.host).is_loopback
        except ValueError:
            return False


def _static(name: str) -> str:
    return resources.files("gail_footstep.teach").joinpath("static", name).read_text()


class TeachServer:
    """The page and its API over `session` (module doc)."""

    def __init__(self, session: TeachSession, lock: threading.Lock, config: WebConfig, on_step, on_command, log=print):
        self.session, self.lock, self.config = session, lock, config
        self.on_step, self.on_command, self.log = on_step, on_command, log
        self.port = None
        """The bound port once started (config.port 0 picks a free one)."""
        self._loop: asyncio.AbstractEventLoop | None = None
        self._runner: web.AppRunner | None = None
        self._thread: threading.Thread | None = None
        self._stopping: asyncio.Event | None = None

    # ------------------------------------------------------------------ lifecycle
    def start(self, timeout_s: float = 10.0) -> str:
        """Binds and serves in a daemon thread; returns the page's URL (OSError if it cannot bind)."""
        started = threading.Event()
        failure: list[BaseException] = []

        def serve():
            self._loop = asyncio.new_event_loop()
            asyncio.set_event_loop(self._loop)
            try:
                self._loop.run_until_complete(self._bind())
            except BaseException as exc:  # reported to start()
                failure.append(exc)
                started.set()
                return
            started.set()
            self._loop.run_until_complete(self._stopping.wait())
            self._loop.run_until_complete(self._runner.cleanup())
            self._loop.close()

        self._thread = threading.Thread(target=serve, name="teach_web", daemon=True)
        self._thread.start()
        if not started.wait(timeout_s):
            raise OSError(f"the teaching page did not bind {self.config.host}:{self.config.port} in {timeout_s} s")
        if failure:
            raise OSError(f"cannot serve the teaching page on {self.config.host}:{self.config.port}: {failure[0]}")
        return self.url

    @property
    def url(self) -> str:
        return self.config.page_url(self.port)

    def stop(self) -> None:
        if self._loop is not None and self._stopping is not None and self._loop.is_running():
            self._loop.call_soon_threadsafe(self._stopping.set)
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    async def _bind(self) -> None:
        self._stopping = asyncio.Event()
        app = web.Application(middlewares=[self._auth])
        app.add_routes([
            web.get("/", self._page), web.get("/teach.js", self._script), web.get("/events", self._events),
            web.get("/api/state", self._state), web.post("/api/pick", self._pick), web.post("/api/keep", self._keep),
            web.post("/api/undo", self._undo), web.post("/api/undo_set", self._undo_set),
            web.post("/api/step", self._step),
            web.post("/api/reset", self._reset), web.post("/api/end", self._end),
        ])
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.config.host, self.config.port, reuse_address=True)
        await site.start()
        self.port = site._server.sockets[0].getsockname()[1]

    # ------------------------------------------------------------------ handlers
    @web.middleware
    async def _auth(self, request: web.Request, handler):
        token = self.config.token
        if token:
            given = request.query.get("token") or request.headers.get("X-Teach-Token", "")
            if not hmac.compare_digest(given.encode(), token.encode()):
                return web.json_response({"error": "a valid token is required (?token=...)"}, status=403)
        return await handler(request)

    async def _page(self, request):
        return web.Response(text=_static("index.html"), content_type="text/html")

    async def _script(self, request):
        return web.Response(text=_static("teach.js"), content_type="application/javascript")

    def _view(self, with_map: bool) -> dict:
        with self.lock:
            return self.session.view(with_map=with_map)

    async def _state(self, request):
        view = await asyncio.get_running_loop().run_in_executor(None, self._view, True)
        return web.json_response(view)

    async def _events(self, request):
        response = web.StreamResponse(headers={"Content-Type": "text/event-stream", "Cache-Control": "no-cache"})
        await response.prepare(request)
        loop = asyncio.get_running_loop()
        last_version, last_map = None, None
        try:
            while not self._stopping.is_set():
                with self.lock:
                    version = self.session.version
                    stamp = self.session.map[2] if self.session.map is not None else None
                if version != last_version:
                    view = await loop.run_in_executor(None, self._view, stamp != last_map)
                    last_version, last_map = view["version"], stamp if "map" in view else last_map
                    await response.write(f"event: state\ndata: {json.dumps(view)}\n\n".encode())
                await asyncio.sleep(self.config.period_s)
        except (ConnectionResetError, asyncio.CancelledError):
            pass
        return response

    async def _body(self, request) -> dict:
        try:
            body = await request.json()
        except (ValueError, UnicodeDecodeError):
            raise web.HTTPBadRequest(text=json.dumps({"error": "the request body is not JSON"}),
                                     content_type="application/json") from None
        if not isinstance(body, dict):
            raise web.HTTPBadRequest(text=json.dumps({"error": "the request body is not a JSON object"}),
                                     content_type="application/json")
        return body

    @staticmethod
    def _error(message: str, status: int = 400):
        return web.json_response({"error": message}, status=status)

    async def _pick(self, request):
        body = await self._body(request)
        try:
            leg, x = body["leg"], float(body["x"])
            with self.lock:
                cand = self.session.pick(leg, x)
        except (KeyError, TypeError, ValueError) as exc:
            return self._error(f"pick: {exc} (expected {{'leg': 0-3, 'x': metres}})")
        return web.json_response(cand.to_dict())

    async def _keep(self, request):
        body = await self._body(request)
        try:
            with self.lock:
                cand = self.session.keep(body["leg"])
        except (KeyError, TypeError, ValueError) as exc:
            return self._error(f"keep: {exc} (expected {{'leg': 0-3}})")
        return web.json_response(cand.to_dict())

    async def _undo(self, request):
        with self.lock:
            leg = self.session.undo()
        return web.json_response({"leg": leg})

    async def _undo_set(self, request):
        with self.lock:
            j, reason = self.session.undo_set()
        if j is not None:
            self.on_command("undo_set", set=j)
        return web.json_response({"set": j, "reason": reason})

    async def _step(self, request):
        with self.lock:
            targets, reason = self.session.step()
        if targets is not None:
            self.on_step(targets)
            self.log(f"set {len(self.session.sent)} sent")
        else:
            self.log(f"set not sent: {reason}")
        return web.json_response({"sent": targets is not None, "reason": reason})

    async def _reset(self, request):
        self.on_command("reset")
        return web.json_response({"ok": True})

    async def _end(self, request):
        self.on_command("end")
        return web.json_response({"ok": True})

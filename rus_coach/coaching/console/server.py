"""The coaching console's web server: a page and a websocket, served from a thread of the training process.

``ConsoleServer`` binds to ``host:port`` (127.0.0.1 and a free port by default)
and answers only requests that carry its random token (``?token=...``, as
Jupyter does): the page, the rollout's frames and the websocket. The trainer
publishes what the person should see (``publish``: the rollout's ratings and
frames, the correction limits); the person's messages arrive on the websocket,
are checked (``check_message``) and, when valid, queued for the trainer
(``answers``); an invalid one gets an error message back and never reaches it.

Messages from the page (JSON), each with the ``session`` on show:
    {"type": "correct", "t_c": int, "a_c": [6 numbers]}   apply a correction at step t_c
    {"type": "preview", "t_c": int, "a_c": [6 numbers]}   show what it would give, without applying it
    {"type": "undo"}                                      take the session's last correction back
    {"type": "done"}                                      end the session (keep its corrections)
    {"type": "skip"}                                      skip the session (no coach data)
Messages to the page: {"type": "rollout", ...} (``publish``), {"type": "preview", ...} (``send``, its frames
at /preview/K.png), {"type": "idle"}, {"type": "error", "message": str}, {"type": "ack", "kind": str}.
"""

from __future__ import annotations

import asyncio
import json
import math
import queue
import secrets
import threading
from importlib import resources

from aiohttp import WSMsgType, web

MESSAGE_TYPES = ("correct", "preview", "undo", "done", "skip")
"""What the page may send."""


def check_message(raw: str, view: dict | None) -> dict:
    """The page's message ``raw`` as a checked dict, or ``ValueError`` saying what is wrong and what is allowed.

    ``view``: the rollout on show (its ``steps`` and the correction ``limits`` [6][lo, hi]); a correction
    needs one."""
    try:
        message = json.loads(raw)
    except (json.JSONDecodeError, RecursionError):
        raise ValueError(f'not JSON: send {{"type": {" | ".join(MESSAGE_TYPES)}, ...}}') from None
    if not isinstance(message, dict) or message.get("type") not in MESSAGE_TYPES:
        raise ValueError(f"type must be one of {', '.join(MESSAGE_TYPES)}")
    if view is None:
        raise ValueError("no session is waiting for a coach")
    if message.get("session") not in (None, view["session"]):
        raise ValueError(f"session {message.get('session')} is over; the session on show is {view['session']}")
    if message.get("serial") not in (None, view.get("serial")):
        raise ValueError("the rollout on show has changed: look at it again before answering")
    serial = {"serial": view.get("serial")}
    if message["type"] not in ("correct", "preview"):
        return {"type": message["type"], **serial}
    t_c, a_c = message.get("t_c"), message.get("a_c")
    if not (isinstance(t_c, int) and not isinstance(t_c, bool) and 0 <= t_c < view["steps"]):
        raise ValueError(f"t_c={t_c!r}: the correction point must be a step of the rollout, 0..{view['steps'] - 1}")
    if not (isinstance(a_c, list) and len(a_c) == 6 and all(_finite(v) for v in a_c)):
        raise ValueError("a_c must be six finite numbers (x, y, roll, pitch, yaw, fz)")
    names = ("x", "y", "roll", "pitch", "yaw", "fz")
    for name, value, (low, high) in zip(names, a_c, view["limits"]):
        if not low <= value <= high:
            raise ValueError(f"a_c {name}={value}: outside the correction limits [{low}, {high}]")
    if not any(a_c):
        raise ValueError("a_c is all zero: move at least one component, or send done / skip")
    return {"type": message["type"], "t_c": t_c, "a_c": [float(v) for v in a_c], **serial}


def _finite(value) -> bool:
    """A JSON number that is finite as a float (huge integers are not)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


class ConsoleServer:
    """The console's server, running in a daemon thread; ``url`` is what the person opens.

    Args:
        host: the interface to bind (127.0.0.1: this machine only).
        port: the port (0: a free one, see ``port`` after start).
        token: the URL token (default: a fresh random one).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0, token: str | None = None) -> None:
        self.host, self.token = host, token or secrets.token_urlsafe(16)
        self.answers: queue.Queue = queue.Queue()
        """Checked messages for the trainer, in order."""
        self.view: dict | None = None
        self.frames: list[bytes] = []
        self.preview_frames: list[bytes] = []
        self.robot_frames: list[bytes] = []
        """The robot view of the rollout on show (none where offscreen GL is missing)."""
        self._sockets: set = set()
        self._shown: dict = {}  # per page, the view last sent to it
        self.serial = 0
        """Number of the view on show (each ``publish`` a new one)."""
        self._loop = asyncio.new_event_loop()
        started = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._serve, args=(port, started), daemon=True, name="coaching-console")
        self._thread.start()
        started.wait()
        if self._error is not None:
            raise OSError(
                f"the coaching console cannot listen on {host}:{port} (coaching.coach.host / port): {self._error}"
            ) from self._error

    @property
    def url(self) -> str:
        """The page's address, token included."""
        return f"http://{self.host}:{self.port}/?token={self.token}"

    def _serve(self, port: int, started: threading.Event) -> None:
        asyncio.set_event_loop(self._loop)
        app = web.Application()
        app.add_routes(
            [
                web.get("/", self._page),
                web.get("/frame/{index}.png", self._frame),
                web.get("/preview/{index}.png", self._frame),
                web.get("/robot/{index}.png", self._frame),
                web.get("/ws", self._socket),
            ]
        )
        self._runner = web.AppRunner(app, access_log=None)
        try:
            self._loop.run_until_complete(self._runner.setup())
            site = web.TCPSite(self._runner, self.host, port)
            self._loop.run_until_complete(site.start())
            self.port = int(self._runner.addresses[0][1])
        except Exception as error:  # a taken port, an unknown host...: said by the constructor
            self._error = error
            return
        finally:
            started.set()
        self._loop.run_forever()

    def _authorised(self, request: web.Request) -> bool:
        return secrets.compare_digest(request.query.get("token", "").encode(), self.token.encode())

    async def _page(self, request: web.Request) -> web.StreamResponse:
        if not self._authorised(request):
            raise web.HTTPForbidden(text="wrong or missing token: open the URL the training printed")
        page = resources.files("rus_coach.coaching.console").joinpath("page.html").read_text()
        return web.Response(text=page, content_type="text/html")

    async def _frame(self, request: web.Request) -> web.StreamResponse:
        if not self._authorised(request):
            raise web.HTTPForbidden(text="wrong or missing token")
        index = request.match_info["index"]
        frames = {"preview": self.preview_frames, "robot": self.robot_frames}.get(
            request.path.split("/")[1], self.frames
        )
        if not (index.isascii() and index.isdecimal()) or int(index) >= len(frames):
            raise web.HTTPNotFound(text=f"no frame {index}: the rollout has {len(frames)}")
        # the same address shows another rollout's frame later: never cached
        return web.Response(body=frames[int(index)], content_type="image/png", headers={"Cache-Control": "no-store"})

    async def _socket(self, request: web.Request) -> web.StreamResponse:
        if not self._authorised(request):
            raise web.HTTPForbidden(text="wrong or missing token")
        socket = web.WebSocketResponse()
        await socket.prepare(request)
        self._sockets.add(socket)
        try:
            if self.view is not None:
                await self._show(socket, self.view)
            async for message in socket:
                if message.type != WSMsgType.TEXT:
                    continue
                try:
                    checked = check_message(message.data, self.view)
                except ValueError as error:
                    await socket.send_json({"type": "error", "message": str(error)})
                    continue
                self.answers.put(checked)
                await socket.send_json({"type": "ack", "kind": checked["type"]})
        finally:
            self._sockets.discard(socket)
            self._shown.pop(socket, None)
        return socket

    async def _show(self, socket, view: dict) -> None:
        """Send a view to a page once (a page connecting while a view is published would get it twice)."""
        if self._shown.get(socket) is not view:
            self._shown[socket] = view
            await socket.send_json(view)

    def publish(self, view: dict | None, frames: list[bytes] | None = None) -> None:
        """Show ``view`` (None: no session waiting) with its PNG ``frames`` to every open page."""
        self.frames, self.preview_frames = list(frames or []), []
        self.serial += 1
        if view is not None:
            view["serial"] = self.serial  # answers carry it: one to an older view is refused or ignored
        self.view = view
        while not self.answers.empty():  # answers to an older view are void
            self.answers.get_nowait()
        self.send(view if view is not None else {"type": "idle"}, view=view is not None)

    def send(self, message: dict, preview_frames: list[bytes] | None = None, view: bool = False) -> None:
        """Send ``message`` to every open page (with ``preview_frames``: a preview's frames to serve; ``view``:
        it is the view on show, sent once per page)."""
        if preview_frames is not None:
            self.preview_frames = list(preview_frames)

        async def broadcast():
            for socket in list(self._sockets):
                try:
                    if view:
                        await self._show(socket, message)
                    else:
                        await socket.send_json(message)
                except (ConnectionError, RuntimeError):  # a page closed meanwhile: it is dropped, training goes on
                    self._sockets.discard(socket)

        try:
            asyncio.run_coroutine_threadsafe(broadcast(), self._loop).result(timeout=10)
        except TimeoutError:  # a page too slow to take it: the others have it, training goes on
            pass

    def close(self) -> None:
        """Stop serving (the thread ends)."""
        if self._loop.is_running():

            async def shutdown():
                for socket in list(self._sockets):  # open pages first: the runner waits for their connections
                    await socket.close(message=b"training ended")
                await self._runner.cleanup()

            asyncio.run_coroutine_threadsafe(shutdown(), self._loop).result(timeout=30)
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(timeout=10)

"""Where the 3D scene's time goes (``make bench-scene``; not part of the tests).

Starts ``motion-transfer serve`` in a subprocess on 127.0.0.1 (free ports, a temporary data
directory, the 3D scene on), then runs the same interactions three ways in one run:

- **REST** — the same work through the API (``POST /api/plans``, ``POST /api/feasibility``,
  ``GET /api/plans/<id>/csv``): the floor the scene is held against;
- **bare** — a websocket client with no renderer that speaks viser's protocol (msgpack in,
  zstd-compressed msgpack frames out) and presses the scene's own buttons: the server side
  (click sent → last message of the answer received, loopback), its messages and bytes;
- **browser** — Debian chromium (Playwright, SwiftShader WebGL, 1400 × 900, as the browser
  tests): click → the page shows the answer, websocket frames and bytes received, the CPU
  the browser's renderer and GPU processes used during the interaction (a share of one core:
  1.0 = one core busy all along; the renderer's alone beside it), the WebGL frames the page
  drew meanwhile (three.js's own counter, reached through its devtools hook) and the CPU
  per frame; the first change (the first words of the answer: "Planning…", the map's
  progress, "Preparing the CSV…", "Cancelling the … map") by the page's clock, from the
  click reaching the page to the frame after those words appeared (seen at any change of
  the page, however short-lived);
- **frames** — what one frame costs: frames drawn back to back by the page's own renderer
  (each read back), the renderer's and the GPU process's CPU per frame, on the page as
  served and on one forced to multisample (as before its software-WebGL script), under
  variants (robot hidden, unlit, shadow maps off, nothing drawn, pixel ratio 0.5 and 1);
  then a JS profile (CDP) of the renderer's main thread, 10 s idle and during a plan.

The interactions: the first load, **Plan** (a placement that passes, one out of reach), a
replay step, the CSV download, the 10 × 10 map (``--grid``), **Cancel** of a map still
computing (40 × (40 − trial): a new map each trial), a click on a map cell (bare client:
the ``SceneNodeClickMessage`` the page sends), and a demonstration uploaded over REST until
a tab's picker lists it. An
interaction that fails (a timeout, a control missing) is a printed note beside its row and
the run goes on; the figures measured before it are kept. A map over REST warms every
worker before any map is timed (the first map of a fresh server is 5–8 × a later one), so
REST and the scene are compared with warm workers.

Also printed: the first load (websocket bytes and messages, time to the **Plan** button), the
frames the page draws per second while nothing moves with each process's CPU share and the
CPU per frame, the machine's load average before and after. The machine may be shared:
compare figures from one run only, and read them with the load average printed beside them.

Usage::

    .venv/bin/python bench/scene_bench.py [--grid 10] [--trials 3] [--no-browser]
        [--ways REST,bare,browser,frames] [--frames 8]
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import msgspec
import viser
import websockets.sync.client
import zstandard
from viser import _messages as vm

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from app.scene.controllers.replay import PREPARING_CSV  # noqa: E402
from app.scene.headless import CHROMIUM, VIEWPORT, control_row_xpath, launch  # noqa: E402
from planner.data import DEMONSTRATIONS_DIR  # noqa: E402
from planner.demonstration import read_demonstration  # noqa: E402
from planner.feasibility import grid_positions  # noqa: E402

HOST = "127.0.0.1"
QUIET_S = 0.6  # no message for this long after the answer: the answer is complete
UNREACHABLE_XY = (1.08, 0.783)  # out of reach for the first demonstration
TIMEOUT_S = 90.0
# A map big enough to be still computing when Cancel is pressed (the scene goes to 40 × 40;
# a warm 20 × 20 map was done in under 0.5 s, before the press), one row fewer per trial so
# that every trial is a new map.
CANCEL_GRID = 40


def cancel_grid(trial: int) -> tuple[int, int]:
    """The grid (nx, ny) of the ``trial``-th Cancel (from 0)."""
    return CANCEL_GRID, CANCEL_GRID - trial


EDIT_WAIT_S = 5.0
UPLOAD_DIR = DEMONSTRATIONS_DIR / "demo1_soup_can_bowl"
CLK_TCK = os.sysconf("SC_CLK_TCK")


# ----------------------------------------------------------------------------- the server


def free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return int(s.getsockname()[1])


def start_server(port: int, viser_port: int, data_dir: Path) -> subprocess.Popen[bytes]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MOTION_TRANSFER_")}
    # A loaded machine must slow the figures down, not turn them into 503s.
    env.update(PYTHONPATH=str(REPO), MOTION_TRANSFER_PLAN_TIMEOUT_S="600")
    code = (
        "import sys; from app.cli.serve import serve; "
        f"sys.exit(serve(host={HOST!r}, port={port}, viser_port={viser_port}, "
        f"data_dir={str(data_dir)!r}, log_level='warning'))"
    )
    return subprocess.Popen([sys.executable, "-c", code], cwd=REPO, env=env)


def wait_ready(base: str, server: subprocess.Popen[bytes], viser_port: int) -> None:
    deadline = time.monotonic() + 180.0
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise SystemExit(f"server exited with status {server.returncode}")
        try:
            api = httpx.get(f"{base}/api/health", timeout=1.0).status_code == 200
            if api and httpx.get(f"http://{HOST}:{viser_port}/", timeout=1.0).is_success:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.3)
    raise SystemExit("server did not become ready")


# ----------------------------------------------------------------------------- figures


@dataclass
class Figure:
    """One interaction measured one way (times [s], bytes received)."""

    way: str
    action: str
    seconds: list[float] = field(default_factory=list)  # to the answer (REST: the response)
    first_s: list[float] = field(default_factory=list)  # to the first visible change
    messages: list[int] = field(default_factory=list)
    nbytes: list[int] = field(default_factory=list)
    cpu_share: list[float] = field(default_factory=list)  # browser: renderer + GPU
    renderer_share: list[float] = field(default_factory=list)  # browser: renderer alone
    frames: list[int] = field(default_factory=list)  # browser: WebGL frames drawn
    core_s_per_frame: list[float] = field(default_factory=list)  # browser: CPU / frames
    note: str = ""


class NoAnswerError(Exception):
    """One interaction did not give its answer (a timeout, a missing control)."""


class _NotSeenError(NoAnswerError):
    """The first change of an interaction was not seen (its answer may still come)."""


def note(figure: Figure, exc: BaseException) -> None:
    """Record (and print at once) why ``figure`` lacks a trial; the run goes on."""
    lines = str(exc).strip().splitlines()
    what = lines[0] if lines else ""
    # Playwright's timeouts name what they waited for further down.
    what += "".join(f" ({ln.strip(' -')})" for ln in lines[1:] if "waiting for" in ln)[:200]
    text = what if isinstance(exc, NoAnswerError) else f"{type(exc).__name__}: {what}"
    figure.note = text
    print(f"note: {figure.way} / {figure.action}: {text}", flush=True)


def run_steps(figures: list[Figure], steps: list[tuple[Figure, Callable[[Figure], None]]]) -> None:
    """Run each step in order, its figure appended first: a step that raises leaves a note on
    its figure (the trials measured before it stay) and the next step runs."""
    for figure, step in steps:
        figures.append(figure)
        try:
            step(figure)
        except Exception as exc:
            note(figure, exc)


def _med(values: list[float] | list[int], fmt: str) -> str:
    if not values:
        return "—"
    m = statistics.median(values)
    if len(values) == 1:
        return format(m, fmt)
    return f"{format(m, fmt)} ({format(min(values), fmt)}–{format(max(values), fmt)})"


def print_figures(figures: list[Figure], flush: bool = False) -> None:
    head = (
        f"{'action':<28} {'way':<8} {'answer [s]':>20} {'first change [s]':>18} "
        f"{'messages':>10} {'kB':>14} {'CPU share':>16} {'renderer':>6} {'frames':>8} "
        f"{'core-s/frame':>18}"
    )
    print(head)
    print("-" * len(head))
    for f in figures:
        kb = [b / 1000 for b in f.nbytes]
        note = f"  {f.note}" if f.note else ""
        renderer = format(statistics.median(f.renderer_share), ".2f") if f.renderer_share else "—"
        print(
            f"{f.action:<28} {f.way:<8} {_med(f.seconds, '.3f'):>20} "
            f"{_med(f.first_s, '.3f'):>18} {_med(f.messages, '.0f'):>10} "
            f"{_med(kb, '.1f'):>14} {_med(f.cpu_share, '.2f'):>16} {renderer:>6} "
            f"{_med(f.frames, '.0f'):>8} {_med(f.core_s_per_frame, '.3f'):>18}{note}",
            flush=flush,
        )


# ----------------------------------------------------------------------------- REST


def demo_instance() -> tuple[dict[str, Any], dict[str, Any], tuple[float, float, float]]:
    """Demonstration 1's containers and passive pose (what a new tab shows)."""
    import numpy as np

    demo = read_demonstration(DEMONSTRATIONS_DIR / "demo1_soup_can_bowl")
    t = demo.task

    def spec(c: Any) -> dict[str, Any]:
        return {"a": c.a, "b": c.b, "n": c.n, "h": c.h, "wall_m": c.wall_m}

    T = np.asarray(demo.T_world_passive)
    yaw = float(np.arctan2(T[1, 0], T[0, 0]))
    return spec(t.primary), spec(t.passive), (float(T[0, 3]), float(T[1, 3]), yaw)


def rest_figures(base: str, trials: int, grid: int, figures: list[Figure]) -> None:
    primary, passive, (x, y, yaw) = demo_instance()
    with httpx.Client(base_url=base, timeout=TIMEOUT_S) as client:

        def plan(px: float, py: float) -> tuple[float, dict[str, Any], int]:
            body = {
                "demonstration_id": 1,
                "primary": primary,
                "passive": passive,
                "passive_pose": {"x": px, "y": py, "yaw": yaw},
                "method": "cframe",
            }
            t0 = time.perf_counter()
            r = client.post("/api/plans", json=body)
            r.raise_for_status()
            return time.perf_counter() - t0, r.json(), len(r.content)

        def plans(xy: tuple[float, float]) -> Callable[[Figure], None]:
            def step(f: Figure) -> None:
                for _ in range(trials):
                    s, _, n = plan(*xy)
                    f.seconds.append(s)
                    f.nbytes.append(n)
                    f.messages.append(1)

            return step

        def csv(f: Figure) -> None:
            _, doc, _ = plan(x, y)
            for _ in range(trials):
                t0 = time.perf_counter()
                r = client.get(f"/api/plans/{doc['id']}/csv")
                r.raise_for_status()
                f.seconds.append(time.perf_counter() - t0)
                f.nbytes.append(len(r.content))
                f.messages.append(1)

        map_body = {
            "demonstration_id": 1,
            "primary": primary,
            "passive": passive,
            "yaw": yaw,
            "method": "cframe",
            "grid": {"nx": grid, "ny": grid},
        }

        def feasibility(f: Figure) -> None:
            body = map_body
            for _ in range(max(1, trials - 1)):
                t0 = time.perf_counter()
                r = client.post("/api/feasibility", json=body)
                r.raise_for_status()
                f.seconds.append(time.perf_counter() - t0)
                f.nbytes.append(len(r.content))
                f.messages.append(1)

        def upload(f: Figure) -> None:
            for i in range(trials):
                s, n = upload_demonstration(client, f"bench REST upload {i + 1}")
                f.seconds.append(s)
                f.nbytes.append(n)
                f.messages.append(1)

        warm = Figure("REST", "warm-up plan and map")
        try:
            plan(x, y)  # the worker prepares the demonstration once
            # Every worker too (a map's chunks go to all): the first map on a fresh server
            # took 1.1 s, later ones 0.17 s; the scene's maps, measured after, find the
            # workers warm as well, so REST and the scene are compared in the same state.
            client.post("/api/feasibility", json=map_body).raise_for_status()
        except Exception as exc:
            note(warm, exc)
            figures.append(warm)
        if trials == 0:
            return
        run_steps(
            figures,
            [
                (Figure("REST", "plan (passes)"), plans((x, y))),
                (Figure("REST", "plan (unreachable)"), plans(UNREACHABLE_XY)),
                (Figure("REST", "CSV download"), csv),
                (Figure("REST", f"map {grid} × {grid}"), feasibility),
                (Figure("REST", "upload → in a tab"), upload),
            ],
        )


def upload_demonstration(client: httpx.Client, name: str) -> tuple[float, int]:
    """``POST /api/demonstrations`` of demonstration 1's files as ``name``: the response's
    time [s] and bytes."""
    files = {
        part: (f"{part}.csv", (UPLOAD_DIR / f"{part}.csv").read_bytes(), "text/csv")
        for part in ("joint_angles", "object_poses")
    }
    files["task"] = ("task.json", (UPLOAD_DIR / "task.json").read_bytes(), "application/json")
    t0 = time.perf_counter()
    r = client.post("/api/demonstrations", files=files, data={"name": name})
    r.raise_for_status()
    return time.perf_counter() - t0, len(r.content)


# ----------------------------------------------------------------------------- bare client


def decode_frame(raw: bytes) -> list[dict[str, Any]]:
    """The messages of one server frame (viser's wire format: two u64 sizes, the
    zstd-compressed msgpack, raw binary buffers left out)."""
    size = int.from_bytes(raw[0:8], "little")
    compressed = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16 : 16 + compressed], size)
    messages: list[dict[str, Any]] = msgspec.msgpack.decode(inner)["messages"]
    return messages


class BareTab:
    """One tab with no renderer: it reads the panel, presses its buttons, sets its values."""

    def __init__(self, url: str) -> None:
        self.lock = threading.Lock()
        self.frames: list[tuple[float, int, list[dict[str, Any]]]] = []
        self.label_uuid: dict[str, str] = {}
        self.content: dict[str, str] = {}  # markdown uuid → content
        self.owner: dict[str, str] = {}  # scene node name → the scope that sent it
        self.t0 = time.perf_counter()
        self.ws = websockets.sync.client.connect(
            url.replace("http://", "ws://"),
            subprotocols=[websockets.typing.Subprotocol(f"viser-v{viser.__version__}")],
            max_size=None,
            compression=None,
        )
        self.send(
            vm.ViewerCameraMessage(
                wxyz=(1.0, 0.0, 0.0, 0.0),
                position=(2.3, -1.25, 0.95),
                fov=0.8,
                near=0.01,
                far=100.0,
                image_height=900,
                image_width=1400,
                look_at=(0.62, 0.42, -0.12),
                up_direction=(0.0, 0.0, 1.0),
            )
        )
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def send(self, message: vm.Message) -> None:
        self.ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def _read(self) -> None:
        try:
            for raw in self.ws:
                assert isinstance(raw, bytes)
                now = time.perf_counter()
                messages = decode_frame(raw)
                with self.lock:
                    self.frames.append((now, len(raw), messages))
                    for m in messages:
                        self._note(m)
        except websockets.exceptions.ConnectionClosed:
            return

    def _note(self, m: dict[str, Any]) -> None:
        kind = m.get("type", "")
        if kind == "LocalStorageGetItemRequestMessage":  # the page query: none here
            reply = vm.LocalStorageGetItemResponseMessage(
                value=None, error=None, request_uuid=m["request_uuid"]
            )
            threading.Thread(target=self.send, args=(reply,), daemon=True).start()
        if isinstance(m.get("name"), str) and isinstance(m.get("owner"), str):
            self.owner[m["name"]] = m["owner"]
        props = m.get("props")
        if isinstance(props, dict) and "uuid" in m:
            label = props.get("label")
            if isinstance(label, str) and label:
                self.label_uuid.setdefault(label, m["uuid"])
            if "_markdown" in props:
                self.content[m["uuid"]] = str(props["_markdown"])
        if kind == "GuiUpdateMessage" and "_markdown" in m.get("updates", {}):
            self.content[m["uuid"]] = str(m["updates"]["_markdown"])

    def texts(self) -> list[str]:
        with self.lock:
            return list(self.content.values())

    def shows(self, text: str) -> bool:
        return any(text in c for c in self.texts())

    def arrived(self, start: int, text: str) -> bool:
        """Whether a markdown of the panel was set to something with ``text`` in a frame
        from ``start`` on (what the answer to an action must say)."""
        with self.lock:
            frames = self.frames[start:]
        for _, _, messages in frames:
            for m in messages:
                content = m.get("updates", m.get("props", {}))
                if isinstance(content, dict) and text in str(content.get("_markdown", "")):
                    return True
        return False

    def options_with(self, start: int, text: str) -> bool:
        """Whether a dropdown's options were set to include ``text`` from frame ``start`` on."""
        with self.lock:
            frames = self.frames[start:]
        for _, _, messages in frames:
            for m in messages:
                content = m.get("updates", m.get("props", {}))
                if isinstance(content, dict) and text in content.get("options", ()):
                    return True
        return False

    def wait(self, predicate: Callable[[], bool], what: str) -> float:
        deadline = time.monotonic() + TIMEOUT_S
        while not predicate():
            if time.monotonic() > deadline:
                raise NoAnswerError(f"timed out after {TIMEOUT_S:g} s waiting for {what}")
            time.sleep(0.005)
        return time.perf_counter()

    def quiet(self) -> None:
        """Wait until no frame came for :data:`QUIET_S`."""
        while True:
            with self.lock:
                last = self.frames[-1][0] if self.frames else self.t0
            if time.perf_counter() - last > QUIET_S:
                return
            time.sleep(0.05)

    def uuid(self, label: str) -> str:
        if label not in self.label_uuid:
            raise NoAnswerError(f"no control {label!r} in the panel")
        return self.label_uuid[label]

    def click(self, label: str) -> None:
        self.send(vm.GuiUpdateMessage(self.uuid(label), {"value": True}))

    def set_value(self, label: str, value: Any) -> None:
        self.send(vm.GuiUpdateMessage(self.uuid(label), {"value": value}))

    def click_node(self, name: str, instance: int | None = None) -> None:
        """What the page sends for a click on scene node ``name`` (``instance``: of an
        instanced mesh). viser dispatches it only to the scope whose node was clicked: the
        tab's own (``owner``: its client id, as stamped on the node's messages)."""
        if name not in self.owner:
            raise NoAnswerError(f"no scene node {name!r} was sent")
        self.send(
            vm.SceneNodeClickMessage(
                name=name,
                instance_index=instance,
                ray_origin=(0.0, 0.0, 2.0),
                ray_direction=(0.0, 0.0, -1.0),
                screen_pos=(0.5, 0.5),
                modifier=None,
                owner=self.owner[name],
            )
        )

    def edit(self, label: str, value: Any) -> None:
        """Set a control and wait for the tab's answer to it (viser may run the callbacks of
        quick successive messages out of order: an edit still running when **Plan** is
        pressed makes that plan stale). An edit that changes nothing has no answer: after
        :data:`EDIT_WAIT_S` it is taken as done."""
        with self.lock:
            start = len(self.frames)
        self.set_value(label, value)
        deadline = time.monotonic() + EDIT_WAIT_S
        while len(self.frames) == start and time.monotonic() < deadline:
            time.sleep(0.01)
        self.quiet()

    def measure(
        self,
        figure: Figure,
        act: Callable[[], None],
        done: Callable[[int], bool],
        what: str,
        settle: bool = True,
    ) -> None:
        """Run ``act`` (once no frame came for :data:`QUIET_S`, unless not ``settle``);
        figure: to the first frame, to the last frame of the answer (once ``done(start)``:
        see :meth:`arrived`). Raises :class:`NoAnswerError` without an answer."""
        if settle:
            self.quiet()
        with self.lock:
            start = len(self.frames)
        t0 = time.perf_counter()
        act()
        self.wait(lambda: len(self.frames) > start and done(start), what)
        self.quiet()
        with self.lock:
            frames = self.frames[start:]
        figure.first_s.append(frames[0][0] - t0)
        figure.seconds.append(frames[-1][0] - t0)
        figure.messages.append(sum(len(m) for _, _, m in frames))
        figure.nbytes.append(sum(n for _, n, _ in frames))

    def close(self) -> None:
        self.ws.close()


def bare_figures(url: str, api: str, trials: int, grid: int, figures: list[Figure]) -> None:
    _, _, (_, y, _) = demo_instance()
    cells = grid * grid

    def first_load(f: Figure) -> None:
        for _ in range(trials):
            t0 = time.perf_counter()
            tab = BareTab(url)
            try:
                tab.wait(
                    lambda t=tab: "Plan" in t.label_uuid and t.shows("Drag the passive"),
                    "the panel",
                )
                tab.quiet()
                with tab.lock:
                    frames = list(tab.frames)
            finally:
                tab.close()
            f.first_s.append(frames[0][0] - t0)
            f.seconds.append(frames[-1][0] - t0)
            f.messages.append(sum(len(m) for _, _, m in frames))
            f.nbytes.append(sum(n for _, n, _ in frames))

    run_steps(figures, [(Figure("bare", "first load"), first_load)])
    tab = BareTab(url)
    try:
        tab.wait(lambda: tab.shows("Drag the passive"), "the panel")
    except NoAnswerError as exc:
        note(figures[-1], exc)
        tab.close()
        return

    def passes(f: Figure) -> None:
        for _ in range(trials):
            tab.measure(
                f,
                lambda: tab.click("Plan"),
                lambda i: tab.arrived(i, "Planned. "),
                "a plan that passes",
            )
            tab.edit("Passive y [m]", y + 0.005)  # an edit: the next plan is a new one
            tab.edit("Passive y [m]", y)

    def scrub(f: Figure) -> None:
        mark = len(tab.frames)
        tab.click("Plan")
        tab.wait(lambda: tab.arrived(mark, "Planned. ") or tab.arrived(mark, "⚠"), "a plan")
        for i in range(trials):
            tab.measure(
                f,
                lambda s=20 + 15 * i: tab.set_value("Replay step", s),
                lambda i: True,
                "the robot at the step",
            )

    def csv(f: Figure) -> None:
        for _ in range(trials):
            before = _count(tab, "FileTransferStartDownload")
            tab.measure(
                f,
                lambda: tab.click("Download plan CSV"),
                lambda i, b=before: _count(tab, "FileTransferStartDownload") > b,
                "the CSV",
            )

    def fails(f: Figure) -> None:
        tab.edit("Passive x [m]", UNREACHABLE_XY[0])
        for i in range(trials):
            tab.edit("Passive y [m]", UNREACHABLE_XY[1] - 0.005 * (i % 2))
            tab.measure(
                f,
                lambda: tab.click("Plan"),
                lambda i: tab.arrived(i, "does not pass"),
                "a failed plan",
            )

    def feasibility(f: Figure) -> None:
        for _ in range(max(1, trials - 1)):
            set_grid(grid)
            tab.measure(
                f,
                lambda: tab.set_value("Show feasibility map", True),
                lambda i: tab.arrived(i, f"map: {cells} cells."),
                "the map",
            )
            tab.edit("Show feasibility map", False)

    def set_grid(n: int, ny: int | None = None) -> None:
        tab.edit("Map cells x", n)
        tab.edit("Map cells y", n if ny is None else ny)

    def cancel(f: Figure) -> None:
        # A map still computing (a new grid each trial): Cancel is pressed as soon as its
        # progress shows, not once the tab is quiet.
        for i in range(max(1, trials - 1)):
            nx, ny = cancel_grid(i)
            set_grid(nx, ny)
            mark = len(tab.frames)
            tab.set_value("Show feasibility map", True)
            started = f"of {nx * ny} cells…"
            tab.wait(lambda m=mark, t=started: tab.arrived(m, t), "the map started")
            if tab.arrived(mark, f"map: {nx * ny} cells."):
                raise NoAnswerError("the map was done before Cancel was pressed")
            tab.measure(
                f,
                lambda: tab.click("Cancel map"),
                lambda i: tab.arrived(i, "map cancelled"),
                "the map cancelled",
                settle=False,
            )
            tab.edit("Show feasibility map", False)

    def cell_click(f: Figure) -> None:
        # The page sends viser's SceneNodeClickMessage for a click on an instance of the
        # map's instanced mesh; the tab moves the passive to that cell's centre.
        set_grid(grid)
        mark = len(tab.frames)
        tab.set_value("Show feasibility map", True)
        tab.wait(lambda: tab.arrived(mark, f"map: {cells} cells."), "the map")
        positions = grid_positions(grid, grid)
        for i in range(trials):
            cell = (len(positions) // 2 + 3 * i) % len(positions)
            cx, cy = positions[cell]
            tab.measure(
                f,
                lambda c=cell: tab.click_node("/map", c),
                lambda i, cx=cx, cy=cy: tab.arrived(i, f"map cell at ({cx:.3f}, {cy:.3f})"),
                "the passive moved to the cell",
            )
        tab.edit("Show feasibility map", False)

    def upload(f: Figure) -> None:
        with httpx.Client(base_url=api, timeout=TIMEOUT_S) as client:
            for i in range(trials):
                name = f"bench bare upload {i + 1}"
                tab.quiet()
                start = len(tab.frames)
                t0 = time.perf_counter()
                upload_demonstration(client, name)
                f.first_s.append(time.perf_counter() - t0)  # the upload's response
                done = tab.wait(lambda n=name, s=start: tab.options_with(s, n), "the picker")
                f.seconds.append(done - t0)
                tab.quiet()
                with tab.lock:
                    frames = tab.frames[start:]
                f.messages.append(sum(len(m) for _, _, m in frames))
                f.nbytes.append(sum(n for _, n, _ in frames))

    run_steps(
        figures,
        [
            (Figure("bare", "plan (passes)"), passes),
            (Figure("bare", "replay step (scrub)"), scrub),
            (Figure("bare", "CSV download"), csv),
            (Figure("bare", "plan (unreachable)"), fails),
            (Figure("bare", f"map {grid} × {grid}"), feasibility),
            (Figure("bare", f"map cancel ({CANCEL_GRID} × ≤{CANCEL_GRID})"), cancel),
            (Figure("bare", "map cell click"), cell_click),
            (Figure("bare", "upload → in a tab"), upload),
        ],
    )
    tab.close()


def _count(tab: BareTab, kind: str) -> int:
    with tab.lock:
        return sum(m.get("type") == kind for _, _, ms in tab.frames for m in ms)


# ----------------------------------------------------------------------------- browser


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for c in children.get(p, []):
            out.append(c)
            todo.append(c)
    return out


def browser_cpu_s() -> dict[str, float]:
    """CPU seconds so far of this process's chromium renderers and GPU process."""
    out = {"renderer": 0.0, "gpu": 0.0}
    for pid in _descendants(os.getpid()):
        try:
            cmd = (Path(f"/proc/{pid}/cmdline").read_bytes()).decode(errors="replace")
            stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        kind = "renderer" if "--type=renderer" in cmd else "gpu" if "--type=gpu" in cmd else ""
        if kind:
            out[kind] += (int(stat[11]) + int(stat[12])) / CLK_TCK
    return out


@contextmanager
def cpu_window(figure: Figure, frames: Callable[[], int] | None = None) -> Iterator[None]:
    """The renderer + GPU processes' CPU share over the block into ``figure`` (and the
    renderer's alone); with ``frames`` (the page's WebGL frames so far), the frames drawn
    meanwhile and the CPU per frame."""
    n0 = frames() if frames is not None else 0
    c0, t0 = browser_cpu_s(), time.perf_counter()
    yield
    c1, t1 = browser_cpu_s(), time.perf_counter()
    wall = max(t1 - t0, 1e-6)
    used = sum(c1.values()) - sum(c0.values())
    figure.cpu_share.append(used / wall)
    figure.renderer_share.append((c1["renderer"] - c0["renderer"]) / wall)
    if frames is not None:
        drawn = frames() - n0
        figure.frames.append(drawn)
        if drawn > 0:
            figure.core_s_per_frame.append(used / drawn)


# Before the page's own scripts: three.js announces every WebGLRenderer and Scene it makes to
# window.__THREE_DEVTOOLS__ (the devtools extension's hook), which gives the frame count
# (renderer.info.render.frame: one per render() call) and the scene for --ways frames.
THREE_HOOK = """
(() => {
  const seen = { renderers: [], scenes: [] };
  const hook = new EventTarget();
  hook.addEventListener("observe", (event) => {
    const o = event.detail;
    if (o && o.isWebGLRenderer) seen.renderers.push(o);
    else if (o && o.isScene) seen.scenes.push(o);
  });
  window.__THREE_DEVTOOLS__ = hook;
  window.__benchThree = seen;
  window.__benchFrames = () =>
    seen.renderers.reduce((n, r) => n + r.info.render.frame, 0);
})();
"""
# What drawing the page's scene costs, the same way for every variant: frames rendered
# back to back by the page's own renderer, each read back (readPixels waits for the GPU
# process to finish it).
FORCED_FRAMES_JS = """
([n, pixelRatio]) => {
  const r = window.__benchThree.renderers[0];
  const scene = window.__benchLast && window.__benchLast.scene;
  if (!r || !scene) return null;
  const gl = r.getContext();
  const before = r.getPixelRatio();
  if (pixelRatio !== null) r.setPixelRatio(pixelRatio);
  const px = new Uint8Array(4);
  const t0 = performance.now();
  for (let i = 0; i < n; i++) {
    r.render(scene, window.__benchLast.camera);
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
  }
  const ms = (performance.now() - t0) / n;
  r.setPixelRatio(before);
  return { ms: ms, triangles: r.info.render.triangles, calls: r.info.render.calls,
           width: gl.drawingBufferWidth, height: gl.drawingBufferHeight,
           antialias: gl.getContextAttributes().antialias };
}
"""
CAPTURE_SCENE_JS = """
() => {
  const r = window.__benchThree.renderers[0];
  if (!r) return false;
  if (!r.__benchWrapped) {
    const render = r.render.bind(r);
    r.render = (scene, camera) => {
      window.__benchLast = { scene: scene, camera: camera };
      return render(scene, camera);
    };
    r.__benchWrapped = true;
  }
  return true;
}
"""
# Variants of the scene for --ways frames: each returns a function that undoes it.
VARIANTS_JS = {
    "robot hidden": """() => { const hidden = [];
        for (const s of window.__benchThree.scenes) s.traverse((o) => {
          if (o.isMesh && o.visible && o.name === "geometry_0") {
            o.visible = false; hidden.push(o); } });
        window.__benchUndo = () => hidden.forEach((o) => { o.visible = true; });
        return hidden.length; }""",
    "unlit (basic material)": """() => { let Basic = null; const swapped = [];
        for (const s of window.__benchThree.scenes) s.traverse((o) => {
          if (o.material && o.material.isMeshBasicMaterial) Basic = o.material.constructor; });
        if (Basic === null) return 0;
        for (const s of window.__benchThree.scenes) s.traverse((o) => {
          if (o.isMesh && o.material && o.material.isMeshStandardMaterial) {
            const m = o.material; swapped.push([o, m]);
            o.material = new Basic({ color: m.color, transparent: m.transparent,
              opacity: m.opacity, vertexColors: m.vertexColors, side: m.side }); } });
        window.__benchUndo = () => swapped.forEach(([o, m]) => { o.material = m; });
        return swapped.length; }""",
    "shadow maps off": """() => { const r = window.__benchThree.renderers[0];
        const was = r.shadowMap.enabled; r.shadowMap.enabled = false; const flags = [];
        for (const s of window.__benchThree.scenes) s.traverse((o) => { if (o.isMesh) {
          flags.push([o, o.castShadow, o.receiveShadow]); o.castShadow = o.receiveShadow = false;
          if (o.material) o.material.needsUpdate = true; } });
        window.__benchUndo = () => { r.shadowMap.enabled = was;
          flags.forEach(([o, c, rc]) => { o.castShadow = c; o.receiveShadow = rc;
            if (o.material) o.material.needsUpdate = true; }); };
        return flags.length; }""",
    "nothing drawn": """() => { const hidden = [];
        for (const s of window.__benchThree.scenes) for (const c of s.children) {
          if (c.visible && !c.isLight && !c.isCamera) { c.visible = false; hidden.push(c); } }
        window.__benchUndo = () => hidden.forEach((o) => { o.visible = true; });
        return hidden.length; }""",
}
# For the multisampled page (what the scene served before its page script): every WebGL
# context asked with antialias, and getContext made read-only so that the page script's own
# patch (for software renderers) does not take (outside strict mode the assignment is
# ignored).
MULTISAMPLED_JS = """
(() => {
  const getContext = HTMLCanvasElement.prototype.getContext;
  Object.defineProperty(HTMLCanvasElement.prototype, "getContext", {
    configurable: false,
    writable: false,
    value: function (type, attributes) {
      if (type === "webgl2" || type === "webgl") {
        attributes = Object.assign({}, attributes, { antialias: true });
      }
      return getContext.call(this, type, attributes);
    },
  });
})();
"""


class BrowserTab:
    """A chromium tab on the scene, with the websocket frames it received."""

    def __init__(self, context: Any, url: str, init_script: str = "") -> None:
        self.page = context.new_page()
        self.lock = threading.Lock()
        self.frames: list[tuple[float, int]] = []
        self.page.on("websocket", self._on_websocket)
        self.page.add_init_script(THREE_HOOK + init_script)
        self.url = url

    def wait_message(self, start: int) -> None:
        """Until a websocket frame past the first ``start`` arrived."""
        deadline = time.monotonic() + TIMEOUT_S
        while self.mark() <= start:
            if time.monotonic() > deadline:
                raise NoAnswerError(f"no message within {TIMEOUT_S:g} s")
            # Playwright's sync API delivers the websocket events only inside its own calls.
            self.page.wait_for_timeout(5)

    def wait_until(self, predicate: Callable[[], bool], what: str) -> None:
        """Until ``predicate()`` (on what Playwright's events set) holds."""
        deadline = time.monotonic() + TIMEOUT_S
        while not predicate():
            if time.monotonic() > deadline:
                raise NoAnswerError(f"no {what} within {TIMEOUT_S:g} s")
            # Playwright's sync API delivers its events only inside its own calls.
            self.page.wait_for_timeout(5)

    def wait_drawn(self) -> None:
        """Until the page drew a WebGL frame from now on."""
        self.page.wait_for_function(
            "(n) => window.__benchFrames() > n", arg=self.drawn(), polling="raf"
        )

    def drawn(self) -> int:
        """WebGL frames the page has drawn so far (0 before its renderer exists)."""
        return int(self.page.evaluate("() => window.__benchFrames ? window.__benchFrames() : 0"))

    def _on_websocket(self, ws: Any) -> None:
        def received(payload: str | bytes) -> None:
            with self.lock:
                self.frames.append((time.perf_counter(), len(payload)))

        ws.on("framereceived", received)

    def mark(self) -> int:
        with self.lock:
            return len(self.frames)

    def since(self, start: int) -> tuple[int, int]:
        with self.lock:
            frames = self.frames[start:]
        return len(frames), sum(n for _, n in frames)

    def _row(self, label: str) -> Any:
        return self.page.locator(control_row_xpath(label))

    def set_number(self, label: str, value: float) -> None:
        box = self._row(label).locator("input.mantine-NumberInput-input")
        box.fill(f"{value:g}")
        box.press("Enter")

    def button(self, name: str) -> Any:
        return self.page.get_by_role("button", name=name, exact=True)

    def text(self, text: str) -> Any:
        return self.page.get_by_text(text, exact=False).first

    def arm(self, text: str) -> None:
        """From now on, note when ``text`` is on the page (checked at every change of the
        page, so words replaced within one frame are seen too) and when the user's next
        click or key press reached the page: for :meth:`saw`."""
        self.page.evaluate(
            """(text) => {
              window.__benchSeen = window.__benchSeen || {};
              window.__benchSeen[text] = null;
              window.__benchInput = null;
              if (!window.__benchObserver) {
                const input = () => {
                  if (window.__benchInput === null) window.__benchInput = performance.now();
                };
                window.addEventListener("pointerdown", input, true);
                window.addEventListener("keydown", input, true);
                window.__benchObserver = new MutationObserver(() => {
                  const page = document.body.textContent;
                  for (const t in window.__benchSeen) {
                    if (window.__benchSeen[t] === null && page.includes(t)) {
                      const seen = { at: performance.now(), painted: null };
                      window.__benchSeen[t] = seen;
                      // The frame that paints it (rAF runs before that frame's paint).
                      requestAnimationFrame(() => { seen.painted = performance.now(); });
                    }
                  }
                });
                window.__benchObserver.observe(document.body,
                  { subtree: true, childList: true, characterData: true });
              }
            }""",
            text,
        )

    def saw(self, text: str, figure: Figure, timeout_s: float = 3.0) -> float | None:
        """Until ``text`` (armed with :meth:`arm`) was on the page and a frame began after
        it; the time [s] from the click (or key) reaching the page to that frame, by the
        page's clock (what a user waits: not Playwright's checks before it clicks, two
        frames or more). After ``timeout_s`` a note on ``figure`` instead (the page applied
        the next words in the same change: no first change is recorded for this trial).
        Asked after the answer (``measure(page_clock=True)``), the wait is for the frame
        after the words, long past."""
        try:
            self.page.wait_for_function(
                "(t) => window.__benchSeen && window.__benchSeen[t]"
                " && window.__benchSeen[t].painted !== null",
                arg=text,
                polling="raf",
                timeout=timeout_s * 1000,
            )
        except Exception as exc:
            raise _NotSeenError(f"{text!r} was not seen within {timeout_s:g} s") from exc
        ms = self.page.evaluate(
            "(t) => window.__benchInput === null ? null"
            " : window.__benchSeen[t].painted - window.__benchInput",
            text,
        )
        return None if ms is None else float(ms) / 1000

    def settle(self) -> None:
        """Until no websocket frame came for :data:`QUIET_S` and the page drew a frame."""
        while True:
            with self.lock:
                last = self.frames[-1][0] if self.frames else 0.0
            if time.perf_counter() - last > QUIET_S:
                break
            time.sleep(0.05)
        self.page.evaluate("() => new Promise((r) => requestAnimationFrame(() => r(0)))")

    def measure(
        self,
        figure: Figure,
        act: Callable[[], None],
        first: Callable[[], Any] | None,
        done: Callable[[], Any],
        settle: bool = True,
        page_clock: bool = False,
    ) -> None:
        """Run ``act`` (once the page is quiet, unless not ``settle``); figure: to ``first()``
        and ``done()`` returning (each waits for what the page shows) and a frame drawn
        after. A ``first`` that returns seconds (:meth:`saw`: by the page's clock, so it is
        asked after the answer and its wait adds nothing to it) gives the first change
        instead. Raises what ``act`` and ``done`` raise (e.g. Playwright's timeout)."""
        if settle:
            self.settle()
        start = self.mark()
        with cpu_window(figure, self.drawn):
            t0 = time.perf_counter()
            act()
            if first is not None and not page_clock:
                first()
                figure.first_s.append(time.perf_counter() - t0)
            done()
            # The answer drawn: a frame rendered after the last message of it arrived.
            self.page.evaluate("() => new Promise((r) => requestAnimationFrame(() => r(0)))")
            figure.seconds.append(time.perf_counter() - t0)
        if first is not None and page_clock:
            try:
                page_s = first()
                if isinstance(page_s, float):
                    figure.first_s.append(page_s)
            except _NotSeenError as exc:
                note(figure, exc)
        n, b = self.since(start)
        figure.messages.append(n)
        figure.nbytes.append(b)

    def idle(self, extra: dict[str, float], when: str, seconds: float = 5.0) -> None:
        """Frames/s, the renderer's and the GPU process's CPU share and the CPU per frame
        while nothing happens, into ``extra`` (keys ``idle …{when}``)."""
        self.settle()
        n0, c0, t0 = self.drawn(), browser_cpu_s(), time.perf_counter()
        time.sleep(seconds)
        n1, c1, t1 = self.drawn(), browser_cpu_s(), time.perf_counter()
        wall = t1 - t0
        extra[f"idle frames/s{when}"] = (n1 - n0) / wall
        extra[f"idle renderer CPU share{when}"] = (c1["renderer"] - c0["renderer"]) / wall
        extra[f"idle GPU process CPU share{when}"] = (c1["gpu"] - c0["gpu"]) / wall
        if n1 > n0:
            used = sum(c1.values()) - sum(c0.values())
            extra[f"idle core-s per frame{when}"] = used / (n1 - n0)


def browser_figures(
    url: str, api: str, trials: int, grid: int, figures: list[Figure], extra: dict[str, float]
) -> None:
    from playwright.sync_api import sync_playwright

    timeout_ms = TIMEOUT_S * 1000
    cells = grid * grid
    _, _, (_, y, _) = demo_instance()
    with sync_playwright() as pw:
        browser = launch(pw)
        context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
        context.set_default_timeout(timeout_ms)

        def first_load(f: Figure) -> None:
            for _ in range(trials):
                tab = BrowserTab(context, url)
                try:
                    with cpu_window(f, tab.drawn):
                        t0 = time.perf_counter()
                        tab.page.goto(url)
                        tab.button("Plan").wait_for()
                        f.first_s.append(time.perf_counter() - t0)
                        tab.text("Drag the passive").wait_for()
                        tab.settle()
                        f.seconds.append(time.perf_counter() - t0)
                finally:
                    tab.page.close()
                n, b = tab.since(0)
                f.messages.append(n)
                f.nbytes.append(b)

        run_steps(figures, [(Figure("browser", "first load"), first_load)])

        tab = BrowserTab(context, url)
        try:
            tab.page.goto(url)
            tab.button("Plan").wait_for()
            tab.settle()
            tab.idle(extra, "")
        except Exception as exc:
            note(figures[-1], exc)
            browser.close()
            return
        status = tab.page.locator("text=/Planned\\. /")
        box = tab.page.get_by_label("Show feasibility map")

        def passes(f: Figure) -> None:
            for i in range(trials):
                tab.set_number("Passive y [m]", y + 0.005 * (i % 2))
                tab.settle()
                tab.arm("Planning…")
                tab.measure(
                    f,
                    lambda: tab.button("Plan").click(),
                    lambda: tab.saw("Planning…", f),
                    lambda: status.first.wait_for(),
                    page_clock=True,
                )
            tab.idle(extra, " after a plan")

        def scrub(f: Figure) -> None:
            # First change: the step's message arrived; answer: a WebGL frame drawn after it
            # (the robot moved on screen). Not "quiet for QUIET_S": that would add 0.6 s.
            for i in range(trials):
                tab.settle()
                start = tab.mark()
                tab.measure(
                    f,
                    lambda s=20 + 15 * i: tab.set_number("Replay step", s),
                    lambda m=start: tab.wait_message(m),
                    tab.wait_drawn,
                    settle=False,
                )

        def csv(f: Figure) -> None:
            # First change: the note's "Preparing the CSV…"; answer: the download started.
            for _ in range(trials):
                started: list[Any] = []
                tab.page.once("download", started.append)
                tab.arm(PREPARING_CSV)
                tab.measure(
                    f,
                    lambda: tab.button("Download plan CSV").click(),
                    lambda: tab.saw(PREPARING_CSV, f),
                    lambda s=started: tab.wait_until(lambda: bool(s), "the download"),
                    page_clock=True,
                )

        def fails(f: Figure) -> None:
            tab.set_number("Passive x [m]", UNREACHABLE_XY[0])
            for i in range(trials):
                tab.set_number("Passive y [m]", UNREACHABLE_XY[1] - 0.005 * (i % 2))
                tab.settle()
                tab.arm("Planning…")
                tab.measure(
                    f,
                    lambda: tab.button("Plan").click(),
                    lambda: tab.saw("Planning…", f),
                    # The status of this plan: the one before said the same.
                    lambda: tab.page.wait_for_function(
                        "() => !document.body.textContent.includes('Planning…')"
                        " && document.body.textContent.includes('does not pass')",
                        polling="raf",
                    ),
                    page_clock=True,
                )

        def set_grid(n: int, ny: int | None = None) -> None:
            tab.set_number("Map cells x", n)
            tab.set_number("Map cells y", n if ny is None else ny)
            tab.settle()

        def feasibility(f: Figure) -> None:
            tab.page.get_by_text("Feasibility map", exact=True).click()
            for _ in range(max(1, trials - 1)):
                set_grid(grid)
                tab.arm(f"0 of {cells} cells…")
                tab.measure(
                    f,
                    box.check,
                    # The first progress: "Computing the … map: 0 of N cells…", sent before
                    # the map's job starts.
                    lambda: tab.saw(f"0 of {cells} cells…", f),
                    lambda: tab.text(f"map: {cells} cells.").wait_for(),
                    page_clock=True,
                )
                box.uncheck()
            tab.idle(extra, " with the map")

        def cancel(f: Figure) -> None:
            # From the click to the map visibly stopped ("… map cancelled after k of N").
            for i in range(max(1, trials - 1)):
                if box.is_checked():
                    box.uncheck()
                nx, ny = cancel_grid(i)
                set_grid(nx, ny)
                box.check()
                tab.text(f"of {nx * ny} cells…").wait_for()

                def press() -> None:
                    try:
                        tab.button("Cancel map").click(timeout=5000)
                    except Exception as exc:  # disabled: the map was done already
                        raise NoAnswerError("the map was done before Cancel was pressed") from exc

                tab.arm("Cancelling the")
                tab.measure(
                    f,
                    press,
                    # First change: the click's own "Cancelling the … map after k of N
                    # cells…"; answer: the map visibly stopped ("… map cancelled after …").
                    lambda: tab.saw("Cancelling the", f),
                    lambda: tab.text("map cancelled").wait_for(),
                    settle=False,
                    page_clock=True,
                )
                box.uncheck()
            set_grid(grid)

        def upload(f: Figure) -> None:
            # The picker opened, then a demonstration uploaded elsewhere (REST): until the
            # open list shows it (the server looks for new ones every 2 s).
            picker = tab._row("Demonstration").locator("input.mantine-Select-input")
            with httpx.Client(base_url=api, timeout=TIMEOUT_S) as client:
                for i in range(trials):
                    name = f"bench browser upload {i + 1}"
                    picker.click()

                    def send(n: str = name) -> None:
                        upload_demonstration(client, n)

                    tab.measure(
                        f,
                        send,
                        None,
                        lambda n=name: tab.page.get_by_role("option", name=n).wait_for(),
                    )
                    tab.page.keyboard.press("Escape")

        run_steps(
            figures,
            [
                (Figure("browser", "plan (passes)"), passes),
                (Figure("browser", "replay step (scrub)"), scrub),
                (Figure("browser", "CSV download"), csv),
                (Figure("browser", "plan (unreachable)"), fails),
                (Figure("browser", f"map {grid} × {grid}"), feasibility),
                (Figure("browser", f"map cancel ({CANCEL_GRID} × ≤{CANCEL_GRID})"), cancel),
                (Figure("browser", "upload → in a tab"), upload),
            ],
        )
        browser.close()


# ----------------------------------------------------------------------------- frame cost


def profile_summary(profile: dict[str, Any], top: int = 6) -> str:
    """A CDP ``Profiler.stop`` profile in one line: the sampled time, the main thread's idle
    share, then the functions with the most self time (ms)."""
    nodes = {n["id"]: n for n in profile.get("nodes", [])}
    deltas = profile.get("timeDeltas", [])
    self_ms: dict[str, float] = {}
    for node_id, delta in zip(profile.get("samples", []), deltas, strict=False):
        frame = nodes[node_id]["callFrame"]
        where = frame.get("url", "").rsplit("/", 1)[-1][:24]
        name = f"{frame.get('functionName') or '(anonymous)'}@{where}:{frame.get('lineNumber', 0)}"
        if frame.get("functionName", "").startswith("("):
            name = frame["functionName"]
        self_ms[name] = self_ms.get(name, 0.0) + delta / 1000
    total = sum(self_ms.values())
    if total <= 0:
        return "no samples"
    busy = sorted(((v, k) for k, v in self_ms.items() if k != "(idle)"), reverse=True)
    parts = ", ".join(f"{k} {v:.0f}" for v, k in busy[:top])
    return (
        f"{total / 1000:.1f} s sampled, idle {100 * self_ms.get('(idle)', 0.0) / total:.0f} %, "
        f"busy {sum(v for v, _ in busy):.0f} ms: {parts}"
    )


def frame_cost_figures(url: str, frames_n: int, extra: dict[str, float]) -> None:
    """What one frame of the scene costs (--ways frames): on the page as served and on a
    multisampled one (as before the page script), frames rendered back to back by the page's
    renderer under each variant (robot hidden, unlit, shadow maps off, nothing drawn, pixel
    ratio 0.5 and 1); then a JS profile of the renderer's main thread, 10 s idle and during a
    plan. Prints its own table; a variant that fails is a note and the rest goes on."""
    from playwright.sync_api import sync_playwright

    head = (
        f"{'page':<24} {'variant':<24} {'ms/frame':>9} {'renderer':>9} {'GPU proc':>9} "
        f"{'triangles':>10} {'calls':>6} {'buffer':>10} {'MSAA':>5}"
    )
    with sync_playwright() as pw:
        browser = launch(pw)
        context = browser.new_context(viewport=VIEWPORT)
        context.set_default_timeout(TIMEOUT_S * 1000)
        rows: list[str] = []
        for kind, init in (("as served", ""), ("multisampled (before)", MULTISAMPLED_JS)):
            tab = BrowserTab(context, url, init)
            try:
                tab.page.goto(url)
                tab.button("Plan").wait_for()
                tab.settle()
                tab.page.evaluate(CAPTURE_SCENE_JS)
                tab.page.wait_for_function("() => window.__benchLast !== undefined")
                tab.idle(extra, f" ({kind})")
            except Exception as exc:
                rows.append(f"{kind:<24} note: {type(exc).__name__}: {str(exc).splitlines()[0]}")
                tab.page.close()
                continue
            variants: list[tuple[str, str | None, float | None]] = [("—", None, None)]
            variants += [(name, js, None) for name, js in VARIANTS_JS.items()]
            variants += [("pixel ratio 0.5", None, 0.5), ("pixel ratio 1", None, 1.0)]
            for name, js, ratio in variants:
                try:
                    if js is not None:
                        tab.page.evaluate(js)
                    tab.page.evaluate(FORCED_FRAMES_JS, [1, ratio])  # shaders compiled
                    c0 = browser_cpu_s()
                    info = tab.page.evaluate(FORCED_FRAMES_JS, [frames_n, ratio])
                    c1 = browser_cpu_s()
                    if js is not None:
                        tab.page.evaluate("() => window.__benchUndo()")
                    if info is None:
                        raise NoAnswerError("the page's renderer or scene was not found")
                    renderer = (c1["renderer"] - c0["renderer"]) / frames_n
                    gpu = (c1["gpu"] - c0["gpu"]) / frames_n
                    buffer = f"{info['width']}×{info['height']}"
                    rows.append(
                        f"{kind:<24} {name:<24} {info['ms']:>9.0f} {renderer:>9.3f} "
                        f"{gpu:>9.3f} {info['triangles']:>10} {info['calls']:>6} "
                        f"{buffer:>10} {'on' if info['antialias'] else 'off':>5}"
                    )
                except Exception as exc:
                    line = str(exc).splitlines()[0] if str(exc) else ""
                    rows.append(f"{kind:<24} {name:<24} note: {type(exc).__name__}: {line}")
                print(rows[-1], flush=True)
            if kind == "as served":
                try:
                    cdp = context.new_cdp_session(tab.page)
                    cdp.send("Profiler.enable")
                    cdp.send("Profiler.start")
                    time.sleep(10.0)
                    idle = cdp.send("Profiler.stop")["profile"]
                    rows.append(f"JS profile, renderer main thread, idle: {profile_summary(idle)}")
                    cdp.send("Profiler.start")
                    tab.button("Plan").click()
                    tab.page.locator("text=/Planned\\. /").first.wait_for()
                    tab.settle()
                    plan = cdp.send("Profiler.stop")["profile"]
                    rows.append(f"JS profile, renderer main thread, plan: {profile_summary(plan)}")
                except Exception as exc:
                    rows.append(f"JS profile: note: {type(exc).__name__}: {exc}")
                print(rows[-1], flush=True)
            tab.page.close()
        browser.close()
    print()
    print(
        f"Frame cost ({frames_n} frames back to back per row; renderer and GPU process: "
        "CPU seconds per frame)"
    )
    print(head)
    print("-" * len(head))
    for row in rows:
        print(row)


# ----------------------------------------------------------------------------- main


def section(name: str, figures: list[Figure], run: Callable[[], None]) -> None:
    """Run one way's figures; a crash of its own set-up is a printed note, not the end."""
    try:
        run()
    except Exception as exc:
        failed = Figure(name, "(the rest of this way)")
        note(failed, exc)
        figures.append(failed)
    print_figures([f for f in figures if f.way == name], flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, default=10, help="the map's cells per side")
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--no-browser", action="store_true", help="REST and bare client only")
    parser.add_argument(
        "--ways",
        default="REST,bare,browser,frames",
        help="which ways to measure, comma-separated: REST, bare, browser, frames (the cost "
        "of one frame of the page under variants, and a JS profile; default: all four)",
    )
    parser.add_argument(
        "--frames", type=int, default=8, help="frames rendered per row of --ways frames"
    )
    args = parser.parse_args(argv)
    ways = {w.strip().lower() for w in args.ways.split(",")} - (
        {"browser", "frames"} if args.no_browser else set()
    )

    port, viser_port = free_port(), free_port()
    figures: list[Figure] = []
    extra: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="scene-bench-") as tmp:
        server = start_server(port, viser_port, Path(tmp))
        try:
            api = f"http://{HOST}:{port}"
            wait_ready(api, server, viser_port)
            url = f"http://{HOST}:{viser_port}"
            load_before = os.getloadavg()
            print(
                f"load average before: {load_before[0]:.2f} {load_before[1]:.2f} "
                f"{load_before[2]:.2f} on {os.cpu_count()} cores",
                flush=True,
            )
            if "rest" in ways:
                section("REST", figures, lambda: rest_figures(api, args.trials, args.grid, figures))
            else:  # still the warm-up: the workers prepare the demonstration once
                section("REST", figures, lambda: rest_figures(api, 0, args.grid, []))
            if "bare" in ways:
                section(
                    "bare", figures, lambda: bare_figures(url, api, args.trials, args.grid, figures)
                )
            if not ways & {"browser", "frames"}:
                pass
            elif not CHROMIUM.exists():
                print(f"{CHROMIUM} is missing: browser figures skipped")
            else:
                if "browser" in ways:
                    section(
                        "browser",
                        figures,
                        lambda: browser_figures(url, api, args.trials, args.grid, figures, extra),
                    )
                if "frames" in ways:
                    section("frames", figures, lambda: frame_cost_figures(url, args.frames, extra))
        except KeyboardInterrupt:
            print("interrupted: the figures so far", flush=True)
        finally:
            load_after = os.getloadavg()
            server.terminate()
            try:
                server.wait(30)
            except subprocess.TimeoutExpired:
                server.kill()
    # Rows in the order the interactions ran (the bare client's first: it has every one).
    ways_order = ("bare", "browser", "REST", "frames")
    ranked = sorted(figures, key=lambda f: ways_order.index(f.way))
    order = list(dict.fromkeys(f.action for f in ranked))
    within = ("REST", "bare", "browser", "frames")
    figures.sort(key=lambda f: (order.index(f.action), within.index(f.way)))
    print()
    print_figures(figures)
    print()
    for key, value in extra.items():
        print(f"{key}: {value:.2f}")
    print(
        f"load average after: {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}; "
        "median (min–max) of the trials; answer: REST the response, bare the last message "
        "of the answer, browser the page showing it and one frame drawn; first change: bare "
        "the first message, browser the first words of the answer (plans, CSV, map, Cancel: "
        "from the click reaching the page to the frame after those words, by the page's "
        "clock; replay step: its message) (upload: bare the upload's "
        "response; answer: the tab's picker lists it); CPU share: the browser's renderer + "
        "GPU processes' CPU over the interaction's wall time"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

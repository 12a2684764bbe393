"""Live mode: the emulated robot paced to the wall clock in a background thread, bridged to a
real python-can bus (the ``virtual`` interface in the same process, ``socketcan`` on a
machine that has it, any python-can interface) or, on the serial link, to one pty per board,
so that programs nobody here wrote (the ``canopen`` library, ``python -m can.viewer``, a
serial terminal) talk to the boards as to real ones.

::

    robot = EmulatedRobot(links=["can"])
    with robot.serve("can", interface="virtual", channel="robot") as server:
        bus = can.Bus(interface="virtual", channel="robot")   # any client, any thread
        ...
    server.stats                                               # frames, lag, errors

    robot = EmulatedRobot(links=["serial"])
    server = robot.serve("serial", interface=None, pty=True)   # server.ptys: node -> /dev/pts/N
    # another process: can.Bus(interface="serial", channel=server.ptys[1], baudrate=46875)

Warm-up: the first milliseconds after power-on cost many times their length in wall time (the
executor generates code for each new path, the firmware clears its RAM).  So during the first
``warmup_s`` (10 ms) of emulated time after :meth:`start` the boards' frames (the boot-up
messages) are held back and no lag is reported; when it ends, the lag it built up is forgiven
(emulated time is declared to be wall time again) and the held frames go out, stamped in that
mapping.

Pacing: the serving thread keeps emulated time at the wall time elapsed since :meth:`start`,
never ahead: it reads the wall clock, then runs the emulation up to that instant (at most
``max_step_s`` of emulated time per step, so frames from the client are taken in between even
when the emulation is slower than real time).  When emulated time is behind the wall clock by
more than ``lag_warn_s`` the server logs a warning on the ``firmware_emu.live`` logger (once
per episode) and counts it; ``stats.max_lag_s`` is the largest lag seen.  Emulated time is
never skipped to catch up: a slow machine runs the robot in slow motion, exactly.

Frames from the client enter the emulated link at the emulated time the serving thread takes
them from the python-can bus (it first brings emulated time up to the wall clock, then sends
them through the link's host driver: the ISA card's ``IsaBus``, the PC adapter on the CAN
segment, or the board's serial line, routed by node).  While the emulation lags, the frames
the client sent meanwhile are taken together; they then enter spaced as the client sent them
(by the gaps between their python-can timestamps, up to ``max_spacing_s``), not in one burst:
a client's SYNC and RPDO threads, 10 ms apart on the wall clock, stay 10 ms apart for the
boards, as on a real bus, instead of arriving back to back and overrunning a receive object
(an 82527's, which the firmware rightly reports as a link overrun).  Only such a backlog
spaces frames (a frame taken when none waits enters at once), and each enters no earlier than
the one before it; ``stats.spaced_in`` counts those held back (``stats.left_in`` those still
held when the server stopped).

Frames from the boards go out as soon as the emulation has delivered them to the host driver,
stamped with their emulated delivery time mapped onto the wall clock (``time.time()`` at start
+ emulated seconds since start; ``timestamps="emulated"`` keeps plain emulated seconds), so the
gaps between timestamps are the emulated ones exactly, whatever the thread scheduling.

Garbage collection: a full collection walks every object of the robot (its generated code, its
tables) and stops every thread of the process for tens of milliseconds; a client's periodic
threads then send the frames they missed in one burst.  So at the end of the warm-up the server
freezes what is there (``gc.freeze``, undone by :meth:`LiveServer.stop`; ``gc_freeze=False``
leaves the collector alone).

Determinism: everything inside the emulation stays deterministic; what live mode cannot make
so is *when* each client frame enters it -- that is wall time (thread scheduling, the GIL, the
machine's load, the client's own timing).  ``inbound_log`` keeps every frame taken from the
client with its emulated entry time (picoseconds), which is what a co-simulated rerun needs to
reproduce a live session exactly: :func:`replay` sends each frame at its time on a fresh
robot's link and returns the frames the boards sent, the same ones with the same emulated
timestamps (CAN and serial, whose host ends only listen; the ISA driver polls the card, and
in live mode its poll instants follow the serving steps, so an ISA session replays the same
client frames at the same instants but not the same poll grid).  On the pty path, bytes enter
at the serial bridge's next poll (every 1 ms of emulated time).

While serving, only the serving thread touches the emulation: ``robot.run_for`` and friends
refuse, and :meth:`LiveServer.call` runs a function in the serving thread between two steps
(to read or change a board safely).  This module knows nothing of the host's code.
"""

from __future__ import annotations

import gc
import logging
import queue
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field

import can

from .errors import EmulationError
from .scheduler import PS_PER_S

__all__ = ["LiveServer", "LiveStats", "LiveError", "LiveClock", "replay"]

log = logging.getLogger(__name__)

LINKS = ("isa", "can", "serial")
#: the emulated time run between two looks at the serial lines' received frames
_SLICE_PS = PS_PER_S // 2000


class LiveError(EmulationError):
    """Live mode cannot start as asked, or the serving thread stopped on an error."""


@dataclass
class LiveStats:
    """What the serving thread did: frames each way, lag behind the wall clock, errors."""

    frames_in: int = 0  # from the client into the link
    frames_out: int = 0  # from the boards to the client
    rejected_in: int = 0  # client frames the link cannot carry (logged)
    send_errors: int = 0  # frames the python-can bus refused (logged)
    steps: int = 0
    max_lag_s: float = 0.0  # the most emulated time was behind wall time after a step
    lag_warnings: int = 0
    spaced_in: int = 0  # client frames held back to keep their spacing while lagging
    left_in: int = 0  # client frames taken but still held back when the server stopped
    emulated_s: float = 0.0  # emulated seconds served
    wall_s: float = 0.0  # wall seconds served

    @property
    def realtime_factor_needed(self) -> float:
        """Emulated seconds per wall second served (1.0 when the emulation kept up)."""
        return self.emulated_s / self.wall_s if self.wall_s else 0.0


class LiveClock:
    """A ``hostpc.clock.Clock`` in the base of the served timestamps, for host code that
    compares its own times with frames' timestamps: ``time.time()`` (``timestamps="wall"``), or
    the served robot's emulated seconds (``timestamps="emulated"``; read from the serving
    thread's clock, which is paced to the wall clock).  ``sleep`` is a wall-clock sleep."""

    def __init__(self, server: LiveServer):
        self._server = server

    def now(self) -> float:
        if self._server.timestamps == "wall":
            return time.time()
        return self._server.robot.scheduler.now / PS_PER_S

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)

    def sleep_until(self, t: float) -> None:
        self.sleep(t - time.time())


@dataclass
class _Call:
    fn: object
    done: threading.Event = field(default_factory=threading.Event)
    result: object = None
    error: BaseException | None = None


class LiveServer:
    """Serve ``robot`` live on ``link`` (see the module docstring).

    ``interface``/``channel``/``bus_kwargs``: the python-can bus to bridge to (``interface=None``:
    none, e.g. with ``pty=True``).  The ``virtual`` interface is opened with
    ``preserve_timestamps=True`` so clients see the emulated timestamps.  ``pty``: on the serial
    link, a pseudo-terminal per joint board (``ptys``), carrying python-can's ``serial``
    framing.  ``max_step_s``: the most emulated time run between two looks at the client;
    ``idle_wait_s``: how long the thread waits for a client frame when the emulation is up to
    the wall clock; ``lag_warn_s``: the lag that is reported; ``warmup_s``: see the module
    docstring.  ``gil_switch_interval_s``: while serving, ``sys.setswitchinterval`` to this
    (process-wide, restored by :meth:`stop`): a client thread in the same process (the
    ``virtual`` interface) otherwise waits up to Python's default 5 ms for the interpreter each
    time a frame wakes it; 0.0005 makes an SDO round trip on CAN about 2 ms of wall time
    instead of about 6.  ``gc_freeze``: freeze the heap after the warm-up (see the module
    docstring); ``max_spacing_s``: the largest gap between two client frames kept when they
    enter after a lag."""

    def __init__(self, robot, link: str | None = None, interface: str | None = "virtual",
                 channel=None, *, pty: bool = False, timestamps: str = "wall",
                 max_step_s: float = 0.005, idle_wait_s: float = 0.001,
                 lag_warn_s: float = 0.1, warmup_s: float = 0.01, max_spacing_s: float = 1.0,
                 gil_switch_interval_s: float | None = None, gc_freeze: bool = True,
                 bus_kwargs: dict | None = None):
        link = link if link is not None else robot.config.links[0]
        if link not in LINKS:
            raise LiveError(f"serve: link {link!r} must be one of {LINKS}")
        if link not in robot.config.links:
            raise LiveError(f"serve: link {link!r}: the boards do not serve it (robot.links = "
                            f"{list(robot.config.links)})")
        if pty and link != "serial":
            raise LiveError(f"serve: pty=True is the serial link's bridge, not {link!r}'s")
        if pty and interface is not None:
            raise LiveError("serve: pty=True and a python-can interface would both drive the "
                            "boards' serial lines: give interface=None with pty=True")
        if interface is None and not pty:
            raise LiveError("serve: nothing to serve to: give a python-can interface (e.g. "
                            "interface='virtual', channel='robot') or, on serial, pty=True")
        if timestamps not in ("wall", "emulated"):
            raise LiveError(f"serve: timestamps {timestamps!r} must be 'wall' or 'emulated'")
        for name, value in (("max_step_s", max_step_s), ("idle_wait_s", idle_wait_s),
                            ("lag_warn_s", lag_warn_s)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise LiveError(f"serve: {name} {value!r} must be a number of seconds > 0")
        for name, value in (("warmup_s", warmup_s), ("max_spacing_s", max_spacing_s),
                            ("gil_switch_interval_s", gil_switch_interval_s or 0)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
                raise LiveError(f"serve: {name} {value!r} must be a number of seconds >= 0")
        self.robot = robot
        self.link = link
        self.interface = interface
        self.channel = channel if channel is not None else "robot"
        self.timestamps = timestamps
        self.max_step_ps = round(max_step_s * PS_PER_S)
        self.idle_wait_s = float(idle_wait_s)
        self.lag_warn_s = float(lag_warn_s)
        self.warmup_ps = round(warmup_s * PS_PER_S)
        self.max_spacing_s = float(max_spacing_s)
        #: client frames taken, waiting for their entry time: (emulated time in ps, message)
        self._inbound: deque[tuple[int, can.Message]] = deque()
        self.gil_switch_interval_s = gil_switch_interval_s or None
        self.gc_freeze = bool(gc_freeze)
        self._frozen = False
        self._old_switch: float | None = None
        self._held: list[can.Message] | None = None
        self.stats = LiveStats()
        #: (emulated entry time in ps, message) of every frame taken from the client
        self.inbound_log: list[tuple[int, can.Message]] = []
        #: node -> pty device name (``pty=True``)
        self.ptys: dict[int, str] = {}
        self.clock = LiveClock(self)
        self.error: BaseException | None = None
        self._bus_kwargs = dict(bus_kwargs or {})
        self._outside: can.BusABC | None = None
        self._host = None
        self._lines: list = []
        self._bridges: list = []
        self._calls: queue.SimpleQueue[_Call] = queue.SimpleQueue()
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread: threading.Thread | None = None
        self._lagging = False
        self._wall0 = self._epoch0 = 0.0
        self._emu0_ps = 0

    # --- life cycle ------------------------------------------------------------------------
    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def emulated_now_s(self) -> float:
        return self.robot.scheduler.now / PS_PER_S

    def start(self, ready_timeout: float = 30.0, wait: bool = True) -> LiveServer:
        """Start serving; returns once the warm-up is over (the boot-up messages are out and
        emulated time is paced to the wall clock), or at once with ``wait=False`` (for a
        client that waits for the boot-up messages itself)."""
        if self._thread is not None:
            raise LiveError("serve: this server was started already (make a new one)")
        robot = self.robot
        if getattr(robot, "_live", None) is not None:
            raise LiveError("serve: the robot is served live already")
        if self.interface is not None:
            kwargs = dict(self._bus_kwargs)
            if self.interface == "virtual":
                kwargs.setdefault("preserve_timestamps", True)
            try:
                self._outside = can.Bus(interface=self.interface, channel=self.channel,
                                        **kwargs)
            except (can.CanError, ValueError, OSError, ImportError) as exc:
                raise LiveError(f"serve: cannot open python-can interface {self.interface!r} "
                                f"channel {self.channel!r}: {exc}") from None
            self._host = robot.bus(self.link)
            # the serial link: the boards' own lines, drained after each step (the router's
            # co-simulated polling would cost a poll every 50 us of emulated time)
            self._lines = (list(self._host.links.values()) if self.link == "serial"
                           else [self._host])
        if self.link == "serial" and not self._outside:
            from .chip.serial_bridge import SerialBridge

            for node, board in robot.boards.items():
                bridge = SerialBridge(board.chip, url=None, pty=True)
                self._bridges.append(bridge)
                self.ptys[node] = bridge.name
        robot._live = self
        self._anchor()
        if self.gil_switch_interval_s is not None:
            self._old_switch = sys.getswitchinterval()
            sys.setswitchinterval(self.gil_switch_interval_s)
        self._thread = threading.Thread(target=self._serve, name=f"live robot ({self.link})",
                                        daemon=True)
        self._thread.start()
        if not wait:
            return self
        if not self._ready.wait(ready_timeout):
            self.stop()
            raise LiveError(f"serve: the warm-up did not end within {ready_timeout} s")
        if self.error is not None:
            self.stop()  # raises it
        return self

    def stop(self, timeout: float = 5.0) -> LiveStats:
        """Stop the serving thread (the emulation stays where it is), close the python-can bus
        and the ptys, and re-raise an error the thread stopped on (as a :class:`LiveError`)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                raise LiveError(f"serve: the serving thread did not stop within {timeout} s")
        if self._inbound:
            self.stats.left_in = len(self._inbound)
            log.warning("live robot: stopped with %d client frames not yet sent into the %s "
                        "link (held back to keep their spacing)", len(self._inbound), self.link)
        if self._outside is not None:
            self._outside.shutdown()
            self._outside = None
        for bridge in self._bridges:
            bridge.close()
        self._bridges.clear()
        if getattr(self.robot, "_live", None) is self:
            self.robot._live = None
        if self._old_switch is not None:
            sys.setswitchinterval(self._old_switch)
            self._old_switch = None
        if self._frozen:
            gc.unfreeze()
            self._frozen = False
        if self.error is not None:
            err, self.error = self.error, None
            raise LiveError(f"serve: the serving thread stopped on {type(err).__name__}: "
                            f"{err}") from err
        return self.stats

    def __enter__(self) -> LiveServer:
        if self._thread is None:
            self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def call(self, fn, timeout: float = 5.0):
        """Run ``fn()`` in the serving thread between two steps and return what it returns
        (or raise what it raised): the safe way to look into or change the emulation while it
        is served."""
        if not self.running:
            return fn()
        c = _Call(fn)
        self._calls.put(c)
        if not c.done.wait(timeout):
            raise LiveError(f"serve: call({fn!r}) not run within {timeout} s")
        if c.error is not None:
            raise c.error
        return c.result

    # --- the serving thread ----------------------------------------------------------------
    def _anchor(self) -> None:
        """Emulated time now is wall time now (and ``time.time()`` for timestamps)."""
        self._emu0_ps = self.robot.scheduler.now
        self._epoch0 = time.time()
        self._wall0 = time.perf_counter()

    def _warm_up(self) -> None:
        # The first milliseconds after power-on cost far more wall time than later ones (the
        # executor generates code for each new instruction path, the firmware clears its
        # RAM): they run paced as usual (never ahead) but with the boards' frames held back
        # and no lag reported; then the lag they built up is forgiven (the wall origin moves
        # forward) and the held frames go out stamped in that mapping.
        sched = self.robot.scheduler
        end = sched.now + self.warmup_ps
        self._held = []
        try:
            while sched.now < end and not self._stop.is_set():
                self._step()
        finally:
            held, self._held = self._held, None
        self._freeze_heap()
        lag = (time.perf_counter() - self._wall0) - (sched.now - self._emu0_ps) / PS_PER_S
        if lag > 0:
            self._wall0 += lag
            self._epoch0 += lag
        for msg in held:
            self._forward(msg)

    def _freeze_heap(self) -> None:
        # The robot's objects (generated code, tables, the boards) live as long as the server;
        # a full garbage collection walks all of them and stops every thread for tens of ms
        # (40 ms measured with three boards), which starves a client's periodic threads so
        # that they send their missed frames in a burst.  Frozen here (no collection first: it
        # would cost such a pause itself), they are not walked again until stop().
        if self.gc_freeze and not self._frozen:
            gc.freeze()
            self._frozen = True

    def _serve(self) -> None:
        try:
            if self.warmup_ps:
                self._warm_up()
            else:
                self._freeze_heap()
            self._ready.set()
            while not self._stop.is_set():
                self._step()
        except BaseException as exc:  # noqa: BLE001 - reported by stop(), never silent
            self.error = exc
            log.exception("live robot: the serving thread stopped")
        finally:
            self._ready.set()
            self._run_calls()  # nobody waits for ever on a call

    def _wall_target_ps(self) -> int:
        return self._emu0_ps + int((time.perf_counter() - self._wall0) * PS_PER_S)

    def _step(self) -> None:
        sched = self.robot.scheduler
        self._run_calls()
        target = self._wall_target_ps()
        behind = target - sched.now
        if behind <= 0:  # up to the wall clock: wait for the client (or just for time)
            first = self._take_one(self.idle_wait_s)
            self._run_to(self._wall_target_ps())
            if first is not None:
                self._queue_in(first)
        else:
            self._run_to(min(target, sched.now + self.max_step_ps))
        while (msg := self._take_one(0.0)) is not None:
            self._queue_in(msg)
        self._inject_due()
        self.stats.steps += 1
        if self._held is None:
            self._account()

    def _queue_in(self, msg: can.Message) -> None:
        """Give a client frame its entry time: now, or, while the frame before it waits to go
        in (a backlog: the emulation lags), that one's time plus the gap between their
        timestamps (a gap outside 0 .. max_spacing_s counts as none).  Only a backlog spaces
        frames, so a delay never outlives the lag that made it."""
        now = self.robot.scheduler.now
        due = now
        if self._inbound:
            last_due, last = self._inbound[-1]
            gap = msg.timestamp - last.timestamp
            due = max(now, last_due + (round(gap * PS_PER_S)
                                       if 0 <= gap <= self.max_spacing_s else 0))
            if due > now:
                self.stats.spaced_in += 1
        self._inbound.append((due, msg))

    def _inject_due(self) -> None:
        inbound = self._inbound
        now = self.robot.scheduler.now
        while inbound and inbound[0][0] <= now:
            self._inject(inbound.popleft()[1])

    def _run_to(self, target_ps: int) -> None:
        """Run the emulation to ``target_ps``, sending each waiting client frame at its time."""
        sched = self.robot.scheduler
        inbound = self._inbound
        while True:
            self._inject_due()
            if sched.now >= target_ps:
                return
            self._advance(min(target_ps, inbound[0][0]) if inbound else target_ps)

    def _take_one(self, wait_s: float) -> can.Message | None:
        if self._outside is None:
            if wait_s > 0:
                time.sleep(wait_s)
            return None
        return self._outside.recv(wait_s)

    def _inject(self, msg: can.Message) -> None:
        sched = self.robot.scheduler
        try:
            self._host.send(msg)
        except (can.CanError, ValueError, TypeError) as exc:
            self.stats.rejected_in += 1
            log.warning("live robot: a frame from the client cannot go on the %s link: %s (%s)",
                        self.link, msg, exc)
            return
        self.stats.frames_in += 1
        self.inbound_log.append((sched.now, msg))

    def _advance(self, target_ps: int) -> None:
        sched = self.robot.scheduler
        if target_ps <= sched.now:
            return
        if self.link in ("isa", "can") and self._host is not None:
            # the host driver's co-simulated recv runs the emulation and stops at each frame
            # (the ISA driver polling the card in its poll steps, the CAN adapter at the end
            # of each frame), so a frame goes out as soon as the emulation has made it
            while sched.now < target_ps:
                msg = self._host.recv((target_ps - sched.now) / PS_PER_S)
                if msg is not None:
                    self._forward(msg)
        else:
            # the serial lines (or nothing to forward: the ptys are written by their
            # bridges): run in short slices, taking what every line has after each
            while sched.now < target_ps:
                sched.run_until(min(target_ps, sched.now + _SLICE_PS))
                for msg in _drain(self._lines):
                    self._forward(msg)

    def _forward(self, msg: can.Message) -> None:
        if self._held is not None:
            self._held.append(msg)
            return
        if self.timestamps == "wall":
            msg.timestamp = self._epoch0 + msg.timestamp - self._emu0_ps / PS_PER_S
        msg.channel = self.channel
        try:
            self._outside.send(msg)
        except can.CanError as exc:
            self.stats.send_errors += 1
            log.warning("live robot: python-can bus %r refused a frame: %s (%s)", self.channel,
                        msg, exc)
            return
        self.stats.frames_out += 1

    def _account(self) -> None:
        st = self.stats
        st.wall_s = time.perf_counter() - self._wall0
        st.emulated_s = (self.robot.scheduler.now - self._emu0_ps) / PS_PER_S
        lag = st.wall_s - st.emulated_s
        if lag > st.max_lag_s:
            st.max_lag_s = lag
        if lag > self.lag_warn_s and not self._lagging:
            self._lagging = True
            st.lag_warnings += 1
            log.warning("live robot: the emulation is %.0f ms behind the wall clock (it runs "
                        "slower than real time on this machine); emulated time is not skipped",
                        lag * 1e3)
        elif lag < self.lag_warn_s / 2:
            self._lagging = False

    def _run_calls(self) -> None:
        while True:
            try:
                c = self._calls.get_nowait()
            except queue.Empty:
                return
            try:
                c.result = c.fn()
            except BaseException as exc:  # noqa: BLE001 - handed to the caller
                c.error = exc
            c.done.set()


def replay(robot, link: str, inbound_log, until_ps: int) -> list[can.Message]:
    """Co-simulate a live session again: every ``(time_ps, message)`` of ``inbound_log`` (a
    :attr:`LiveServer.inbound_log`) sent at its emulated time on ``robot.bus(link)`` of a
    fresh ``robot`` built as the served one was, the emulation run to ``until_ps``; returns
    the frames the host's side received, stamped with emulated seconds, in order."""
    if link not in ("can", "serial"):
        raise LiveError(f"replay: link {link!r}: only the CAN and serial links replay exactly")
    sched = robot.scheduler
    host = robot.bus(link)
    lines = list(host.links.values()) if link == "serial" else [host]
    got: list[can.Message] = []

    def run_to(t_ps: int) -> None:
        while sched.now < t_ps:
            sched.run_until(min(t_ps, sched.now + _SLICE_PS))
            got.extend(_drain(lines))

    for t_ps, msg in inbound_log:
        run_to(t_ps)
        host.send(msg)
    run_to(until_ps)
    return got


def _drain(lines) -> list[can.Message]:
    """What every line has received, in the order of the frames' emulated times (a frame on
    line 3 may end before one on line 1 in the same slice; equal times by line)."""
    out = []
    for line in lines:
        while (msg := line.recv(0.0)) is not None:
            out.append(msg)
    if len(lines) > 1:
        out.sort(key=lambda m: m.timestamp)
    return out


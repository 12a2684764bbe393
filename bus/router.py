"""Several point-to-point links seen as one CANopen bus: an RPDO or SDO request goes to the
link of the node its COB-ID addresses, every other frame (NMT, SYNC, TIME, any ID outside the
predefined connection set) to every link; what every link receives comes back through one
``recv``.

What it is for: the serial link is one line per board, while CANopen host code (a master, a
conformance suite) wants one bus with every node on it.  The router is co-simulated like the
links under it: ``recv(timeout)`` polls them without waiting and, when none has a frame,
advances emulated time through the ``clock`` it is given (duck-typed: ``now()`` in seconds and
``sleep(seconds)``), never wall time.  It knows nothing of the emulator.

How it waits:

* by default in steps of ``poll_s``: a frame comes back at the first step after it arrived
  (every link can be polled, also one that cannot wake anybody, such as the ISA card's
  driver);
* with ``wake_on_arrival=True`` it arms every link (``link.arm_wakeup(True)``, as
  :class:`~bus.serial_bus.EmulatedSerialBus` has: an armed link stops the emulated clock at the
  instant a frame arrives) and sleeps until the timeout, so a frame comes back at the instant
  it arrived and the emulation runs in long slices in between.  Whoever asks for this must
  make sure that nothing has run far enough past that instant for the host's answer to reach
  it late: ``EmulatedRobot.bus("serial")`` sets the scheduler's lookahead to 9 bit times,
  less than the 9.5 a byte the host sends takes to reach a board's receiver.  (Measured,
  ``tools/bench_cost.py --link serial``: 22 % fewer host instructions per emulated second than
  polling every 50 us.)
"""

from __future__ import annotations

from collections.abc import Mapping

import can

from . import canopen as co

__all__ = ["NodeRouterBus"]

_ADDRESSED = (co.Function.RPDO, co.Function.SDO_RX)


class NodeRouterBus(can.BusABC):
    def __init__(self, links: Mapping[int, can.BusABC], clock, poll_s: float = 50e-6,
                 channel: str = "router", wake_on_arrival: bool = False, **kwargs):
        if not links:
            raise ValueError("NodeRouterBus needs at least one link")
        self.links = dict(links)
        self.clock = clock
        self.poll_s = poll_s
        self.channel_info = f"{channel}: nodes {sorted(self.links)}"
        self.wake_on_arrival = bool(wake_on_arrival)
        if self.wake_on_arrival:
            for node, link in self.links.items():
                if not callable(getattr(link, "arm_wakeup", None)):
                    raise ValueError(f"NodeRouterBus(wake_on_arrival=True): the link of node "
                                     f"{node} ({type(link).__name__}) cannot wake the clock "
                                     "(no arm_wakeup); leave wake_on_arrival off to poll it")
        self.unroutable = 0  # frames for a node with no link
        super().__init__(channel=channel, **kwargs)

    def _targets(self, msg: can.Message) -> list[can.BusABC]:
        try:
            cob = co.parse_cob_id(msg.arbitration_id)
        except co.CanopenFrameError:
            cob = None
        # only what a host addresses to one node in the predefined set (an RPDO, an SDO
        # request) goes to that node's link; everything else (NMT, SYNC, TIME, IDs outside
        # the set, and IDs a node may have been configured to consume instead, e.g. a SYNC
        # moved to 099H by 1005H) reaches every link, as every node sees every frame on a bus
        node = None if cob is None or cob.function not in _ADDRESSED else cob.node_id
        if node is None:
            return list(self.links.values())
        link = self.links.get(node)
        if link is None:
            self.unroutable += 1
            return []
        return [link]

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        for link in self._targets(msg):
            link.send(msg, timeout)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        clock = self.clock
        deadline = None if timeout is None else clock.now() + max(0.0, timeout)
        slept = False
        while True:
            for link in self.links.values():
                msg = link.recv(0.0)
                if msg is not None and self._matches_filters(msg):
                    return msg
            # armed: until a frame wakes it (with none and no timeout, a second at a time)
            step = 1.0 if self.wake_on_arrival else self.poll_s
            if deadline is not None:
                left = deadline - clock.now()
                # a positive timeout always waits at least once: a float wait loop whose
                # ``end - now()`` leaves a rounding residue (1e-16 s) must see time move
                if left <= 0 or (slept and left < 0.5e-12):
                    return None
                step = left if self.wake_on_arrival else min(step, left)
                slept = True
            (self._sleep_armed if self.wake_on_arrival else clock.sleep)(step)

    def _sleep_armed(self, seconds: float) -> None:
        links = self.links.values()
        for link in links:
            link.arm_wakeup(True)
        try:
            self.clock.sleep(seconds)
        finally:
            for link in links:
                link.arm_wakeup(False)

    def _recv_internal(self, timeout):
        return self.recv(timeout), True

    def shutdown(self) -> None:
        for link in self.links.values():
            link.shutdown()
        super().shutdown()

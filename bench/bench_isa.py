"""Cost of the ISA link in wall time: per I/O access, per poll step, per frame sent and
received, and the paper's 10 ms cycle with three boards.

Prints figures; asserts nothing.  The boards are three JointBoards on one scheduler running
``bench/isa_loopback.a96`` (the EXTINT handler echoes every byte), a stand-in for the joint
firmware's link driver.  Each figure is the best of ``--repeat`` runs, timed by this
process's CPU time (the machine is shared; ``--timer wall`` for wall-clock time).

- access: one ``IN`` of the card's summary register with the three boards idle, next to a bare
  ``run_until`` of the same emulated step (the share the scheduler and the boards take); a
  string write, as the port space does it (a ``run_until`` per byte) and as a chain of
  scheduler events (the alternative measured and not taken);
- poll step: a poll interval's delay plus one summary read, next to a bare ``run_until``;
- frame: an RPDO-sized frame (8 data bytes) sent to a board and its echo received, the wall
  time split between ``send`` and ``recv``, next to the boards alone doing the same work (the
  bytes put into the mailbox directly, the echo taken directly);
- sustained: frames per second (emulated and wall) through the link, a frame to each board
  and the three echoes back, over and over;
- cycle: every 10 ms the SYNC token (broadcast port) and an 8-byte RPDO to each of the three
  boards, then the 6 echoes received (3 SYNC, 3 RPDO: as many frames as 2 TPDOs per board);
  the rest of the cycle waited either in ``recv`` polling (a real driver waiting for traffic)
  or by letting the clock run (host code that sleeps until the next cycle), next to the
  boards alone over the same time;
- product: the same cycle with the joint firmware (``firmware_emu.firmware``) on the three
  boards with the plant: SYNC and an RPDO1 to each node, the 6 TPDOs back, the host sleeping
  the rest of the cycle; next to it the same frames written into and read out of the
  mailboxes directly (the firmware issue's path, no ISA link); and SDO round trips (an
  expedited upload of 1000H from each node, request written to response read).

Run:  .venv/bin/python bench/bench_isa.py [--cycles N] [--repeat N] [--poll-us X]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import can  # noqa: E402

from bus.framing import encode  # noqa: E402
from bus.isa import IsaLink  # noqa: E402
from bus.isa_config import IsaConfigError, load_isa_config  # noqa: E402
from firmware_emu.board import paper_robot_boards  # noqa: E402
from tools.cliargs import positive_float, positive_int  # noqa: E402

FIRMWARE = Path(__file__).with_name("isa_loopback.a96")
US = 1_000_000  # ps
MS = 1_000_000_000

#: The timer: this process's CPU time by default (the machine is shared; on an idle machine
#: it equals wall time), wall-clock time with --timer wall.
clock = time.process_time


def rig(poll_us: float):
    boards, _ = paper_robot_boards()
    sched = boards[0].scheduler
    for b in boards:
        b.load_firmware(FIRMWARE)
    sched.run_until(sched.now + 2 * MS)  # reset, code compiled, idle loop reached
    cfg = load_isa_config(overrides={"driver": {"poll_interval_us": poll_us}})
    link = IsaLink(sched, [b.mailbox for b in boards], cfg)
    return sched, boards, link, link.bus()


def best(fn, repeat: int) -> float:
    return min(fn() for _ in range(repeat))


def per_access(poll_us: float, repeat: int, n: int = 2000) -> dict:
    sched, boards, link, bus = rig(poll_us)
    ports = link.ports
    summary = link.config.card_base + 9
    cycle = ports.cycle_ps
    poll = link.config.poll_interval_ps

    def inb():
        t0 = clock()
        for _ in range(n):
            ports.inb(summary)
        return (clock() - t0) / n

    def bare(step):
        def run():
            t0 = clock()
            for _ in range(n):
                sched.run_until(sched.now + step)
            return (clock() - t0) / n
        return run

    def poll_step():
        t0 = clock()
        for _ in range(n):
            ports.delay(poll)
            ports.inb(summary)
        return (clock() - t0) / n

    empty = link.config.card_base + 6  # slot 4's data port: no board, only the bus
    block = bytes(12)

    def outsb_loop():
        t0 = clock()
        for _ in range(n // 12):
            ports.outsb(empty, block)
        return (clock() - t0) / (n // 12 * 12)

    write = link.card.write

    def outsb_events():
        # the alternative not taken: one scheduler event per byte, one run for the string
        t0 = clock()
        for _ in range(n // 12):
            start = ports.now_ps()
            last = start + 12 * cycle

            def step(t, last=last):
                write(empty, 0, t)
                if t < last:
                    sched.at(t + cycle, step, t + cycle)

            sched.at(start + cycle, step, start + cycle)
            sched.run_until(last)
            ports._t = last
        return (clock() - t0) / (n // 12 * 12)

    out = {"outsb": best(outsb_loop, repeat), "outsb_events": best(outsb_events, repeat)}
    out |= {"inb": best(inb, repeat), "bare_cycle": best(bare(cycle), repeat),
           "poll": best(poll_step, repeat), "bare_poll": best(bare(poll + cycle), repeat)}
    bus.shutdown()
    return out


def per_frame(poll_us: float, repeat: int, n: int = 200) -> dict:
    data = bytes(range(1, 9))
    msg = can.Message(arbitration_id=0x201, data=data, is_extended_id=False)
    wire = encode(0x201, data)

    def through_link():
        sched, boards, link, bus = rig(poll_us)
        t_send = t_recv = 0.0
        e0 = sched.now
        for _ in range(n):
            t0 = clock()
            bus.send(msg)
            t1 = clock()
            got = bus.recv(0.005)
            t_recv += clock() - t1
            t_send += t1 - t0
            assert got is not None and bytes(got.data) == data
        span = (sched.now - e0) // n
        bus.shutdown()
        return t_send / n, t_recv / n, span

    sends, recvs, spans = zip(*(through_link() for _ in range(repeat)), strict=True)
    span = spans[0]

    def boards_alone():
        boards, _ = paper_robot_boards()
        sched = boards[0].scheduler
        for b in boards:
            b.load_firmware(FIRMWARE)
        sched.run_until(sched.now + 2 * MS)
        mb = boards[0].mailbox
        t0 = clock()
        for _ in range(n):
            for byte in wire:
                mb.host_write(byte, sched.now)
            sched.run_until(sched.now + span)
            while mb.to_host:
                mb.host_read()
        return (clock() - t0) / n

    return {"send": min(sends), "recv": min(recvs), "span_ps": span, "wire": len(wire),
            "alone": best(boards_alone, repeat)}


def throughput(poll_us: float, repeat: int, rounds: int = 100) -> dict:
    """Frames sustained: an RPDO-sized frame to each of the three boards, then their three
    echoes, over and over."""
    msgs = [can.Message(arbitration_id=0x200 + node, data=bytes(range(8)),
                        is_extended_id=False) for node in (1, 2, 3)]

    def run():
        sched, boards, link, bus = rig(poll_us)
        e0 = sched.now
        t0 = clock()
        for _ in range(rounds):
            for m in msgs:
                bus.send(m)
            for _ in msgs:
                if bus.recv(0.005) is None:
                    raise RuntimeError("an echo did not come back")
        wall = clock() - t0
        emulated = (sched.now - e0) / 1e12
        bus.shutdown()
        return wall, emulated

    wall, emulated = min(run() for _ in range(repeat))
    frames = 6 * rounds  # sent and received
    return {"emulated_fps": frames / emulated, "wall_fps": frames / wall,
            "rtf": emulated / wall}


def per_cycle(poll_us: float, repeat: int, cycles: int) -> dict:
    rpdo = [can.Message(arbitration_id=0x200 + node, data=bytes(range(node, node + 8)),
                        is_extended_id=False) for node in (1, 2, 3)]
    sync = can.Message(arbitration_id=0x080, data=b"", is_extended_id=False)

    def run(wait: str):
        sched, boards, link, bus = rig(poll_us)
        ports = link.ports
        start = sched.now
        link_wall = 0.0
        t_all = clock()
        for k in range(1, cycles + 1):
            t0 = clock()
            bus.send(sync)
            for m in rpdo:
                bus.send(m)
            got = 0
            while got < 6:
                if bus.recv(0.005) is None:
                    raise RuntimeError("an echo did not come back")
                got += 1
            link_wall += clock() - t0
            end = start + k * 10 * MS
            if wait == "recv":
                t0 = clock()
                left = (end - ports.now_ps()) / 1e12
                if bus.recv(left) is not None:
                    raise RuntimeError("unexpected frame")
                link_wall += clock() - t0
            else:
                sched.run_until(end)
        wall = clock() - t_all
        bus.shutdown()
        return wall, link_wall, (sched.now - start) / 1e12

    def alone():
        boards, _ = paper_robot_boards()
        sched = boards[0].scheduler
        for b in boards:
            b.load_firmware(FIRMWARE)
        sched.run_until(sched.now + 2 * MS)
        t0 = clock()
        sched.run_until(sched.now + cycles * 10 * MS)
        return clock() - t0

    out = {}
    for wait in ("sleep", "recv"):
        results = [run(wait) for _ in range(repeat)]
        out[wait] = min(results)
    out["alone"] = best(alone, repeat)
    return out


def joint_rig():
    """The paper's three boards with the joint firmware (firmware_emu.firmware, the lead's)
    and the plant, booted and NMT-started over the direct mailbox path."""
    from firmware_emu.board import JointBoard, load_board_config
    from firmware_emu.firmware import build_joint_firmware
    from firmware_emu.plant import RobotPlant
    from firmware_emu.scheduler import Scheduler

    sched = Scheduler()
    plant = RobotPlant(start_ps=0)
    boards = []
    for node, drive in zip((1, 2, 3), (plant.left, plant.right, plant.z), strict=True):
        cfg = load_board_config(overrides={"dip": {"node_id": node}})
        board = JointBoard(cfg, scheduler=sched, drive=drive, name=f"node{node}")
        board.load_firmware(build_joint_firmware(cfg))
        boards.append(board)
    sched.run_until(20 * MS)
    for b in boards:
        for byte in encode(0x000, b"\x01\x00"):  # NMT start all
            b.mailbox.host_write(byte, sched.now)
    sched.run_until(sched.now + 20 * MS)
    for b in boards:
        while b.mailbox.to_host:
            b.mailbox.host_read()
    return sched, boards


def product(poll_us: float, repeat: int, cycles: int) -> dict:
    """The product's cycle with the joint firmware: SYNC + an RPDO1 to each node every 10 ms,
    the 6 TPDOs back; the host sleeps the rest of the cycle.  Next to it, the same frames put
    into and taken out of the mailboxes directly (no ISA link)."""
    rpdo = [can.Message(arbitration_id=0x200 + node, data=bytes(6), is_extended_id=False)
            for node in (1, 2, 3)]
    sync = can.Message(arbitration_id=0x080, data=b"", is_extended_id=False)

    def over_isa():
        sched, boards = joint_rig()
        cfg = load_isa_config(overrides={"driver": {"poll_interval_us": poll_us}})
        bus = IsaLink(sched, [b.mailbox for b in boards], cfg).bus()
        start = sched.now
        link_wall = 0.0
        got = 0
        t_all = clock()
        for k in range(1, cycles + 1):
            t0 = clock()
            bus.send(sync)
            for m in rpdo:
                bus.send(m)
            n = 0
            while n < 6:
                if bus.recv(0.005) is None:
                    break
                n += 1
            got += n
            link_wall += clock() - t0
            sched.run_until(start + k * 10 * MS)
        wall = clock() - t_all
        bus.shutdown()
        return wall, link_wall, got

    def direct():
        sched, boards = joint_rig()
        start = sched.now
        wires = [encode(0x200 + node, bytes(6)) for node in (1, 2, 3)]
        got = 0
        t0 = clock()
        for k in range(1, cycles + 1):
            for b, wire in zip(boards, wires, strict=True):
                b.mailbox.host_write(0x7C, sched.now)
                for byte in wire:
                    b.mailbox.host_write(byte, sched.now)
            sched.run_until(start + k * 10 * MS)
            for b in boards:
                while b.mailbox.to_host:
                    got += b.mailbox.host_read() == 0x7E
        return clock() - t0, got

    def sdo_round_trips():
        sched, boards = joint_rig()
        cfg = load_isa_config(overrides={"driver": {"poll_interval_us": poll_us}})
        bus = IsaLink(sched, [b.mailbox for b in boards], cfg).bus()
        rtts = []
        t0 = clock()
        for _ in range(10):
            for node in (1, 2, 3):
                t_send = bus.io.now_ps()
                bus.send(can.Message(arbitration_id=0x600 + node, is_extended_id=False,
                                     data=bytes([0x40, 0x00, 0x10, 0, 0, 0, 0, 0])))
                while (m := bus.recv(0.05)) is not None and m.arbitration_id != 0x580 + node:
                    pass
                if m is None:
                    raise RuntimeError(f"no SDO response from node {node}")
                rtts.append(round(m.timestamp * 1e12) - t_send)
        wall = clock() - t0
        bus.shutdown()
        return wall / len(rtts), rtts

    isa = min(over_isa() for _ in range(repeat))
    alone = min(direct() for _ in range(repeat))
    sdo_wall, rtts = min(sdo_round_trips() for _ in range(repeat))
    return {"isa": isa, "direct": alone, "sdo_wall": sdo_wall, "sdo_rtt_ps": rtts}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=positive_int, default=50, help="10 ms cycles per run")
    ap.add_argument("--repeat", type=positive_int, default=3,
                    help="runs per figure (best is shown)")
    ap.add_argument("--poll-us", type=positive_float, default=20.0,
                    help="driver poll interval, us")
    ap.add_argument("--no-joint", action="store_true",
                    help="skip the product cycle with the joint firmware")
    ap.add_argument("--timer", choices=("cpu", "wall"), default="cpu",
                    help="measure this process's CPU time (default) or wall-clock time")
    args = ap.parse_args(argv)
    try:  # a poll interval the driver's config refuses: one line, not a traceback
        load_isa_config(overrides={"driver": {"poll_interval_us": args.poll_us}})
    except IsaConfigError as exc:
        ap.error(str(exc))
    global clock
    clock = time.process_time if args.timer == "cpu" else time.perf_counter
    print(f"timer: {'process CPU time' if args.timer == 'cpu' else 'wall clock'}, best of "
          f"{args.repeat}")

    a = per_access(args.poll_us, args.repeat)
    print(f"access (3 idle boards): IN {a['inb'] * 1e6:.2f} us, of which a bare "
          f"run_until of the 720 ns cycle is {a['bare_cycle'] * 1e6:.2f} us")
    print(f"string write (OUTSB): {a['outsb'] * 1e6:.2f} us per byte as a run_until per "
          f"byte; {a['outsb_events'] * 1e6:.2f} us as a chain of scheduler events")
    print(f"poll step ({args.poll_us:g} us + one IN): {a['poll'] * 1e6:.2f} us, bare "
          f"run_until {a['bare_poll'] * 1e6:.2f} us -> polling alone runs at "
          f"{(args.poll_us * 1e-6 + 0.72e-6) / a['poll']:.1f}x real time")

    f = per_frame(args.poll_us, args.repeat)
    print(f"frame ({f['wire']} wire bytes, 8 data): send {f['send'] * 1e6:.1f} us, "
          f"recv of the echo {f['recv'] * 1e6:.1f} us, over {f['span_ps'] / US:.1f} us "
          f"emulated; the boards alone doing the same: {f['alone'] * 1e6:.1f} us")

    tp = throughput(args.poll_us, args.repeat)
    print(f"sustained (a frame to each board, then the 3 echoes; frames counted both ways): "
          f"{tp['emulated_fps']:.0f} frames per emulated s, {tp['wall_fps']:.0f} frames per "
          f"s of CPU time ({tp['rtf']:.2f}x real time)")

    c = per_cycle(args.poll_us, args.repeat, args.cycles)
    emulated = args.cycles * 0.01
    print(f"10 ms cycle, 3 boards, SYNC + 3 RPDO out, 6 frames back, {args.cycles} cycles:")
    for wait, label in (("sleep", "rest of cycle slept"), ("recv", "rest of cycle in recv")):
        wall, link_wall, emu = c[wait]
        print(f"  {label:22}: {wall / args.cycles * 1e3:.3f} ms per cycle, "
              f"{emu / wall:.1f}x real time; in send/recv {link_wall / args.cycles * 1e3:.3f} "
              f"ms per cycle")
    print(f"  {'boards alone':22}: {c['alone'] / args.cycles * 1e3:.3f} ms per cycle, "
          f"{emulated / c['alone']:.1f}x real time")
    if not args.no_joint:
        p = product(args.poll_us, args.repeat, args.cycles)
        wall, link_wall, got = p["isa"]
        dwall, dgot = p["direct"]
        print(f"the product cycle with the joint firmware (3 boards + plant, SYNC + RPDO1 each "
              f"every 10 ms, 2 TPDOs each back), {args.cycles} cycles:")
        print(f"  over the ISA link : {wall / args.cycles * 1e3:.3f} ms per cycle, "
              f"{emulated / wall:.1f}x real time; in send/recv {link_wall / args.cycles * 1e3:.3f}"
              f" ms per cycle; {got / args.cycles:.1f} TPDOs per cycle")
        print(f"  mailboxes directly: {dwall / args.cycles * 1e3:.3f} ms per cycle, "
              f"{emulated / dwall:.1f}x real time; {dgot / args.cycles:.1f} frames per cycle")
        rtts = p["sdo_rtt_ps"]
        print(f"  SDO upload of 1000H (expedited), request to response over ISA: "
              f"{min(rtts) / US:.0f}-{max(rtts) / US:.0f} us emulated "
              f"(mean {sum(rtts) / len(rtts) / US:.0f} us), {p['sdo_wall'] * 1e3:.2f} ms each")
    return 0


if __name__ == "__main__":
    sys.exit(main())

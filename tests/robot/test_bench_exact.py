"""The speed-ups are exact: the robot benchmark's run (three joint boards, SYNC + RPDO + TPDO
every 10 ms) ends in the same whole state -- every register and memory byte, PC, PSW, state
count, encoder and drive state, every frame the host received with its time -- with idle
skipping off (then no board is ever parked, so no advance is deferred either) and with block
compilation off."""

from __future__ import annotations

from firmware_emu import robot_bench
from firmware_emu.robot import EmulatedRobot


def _run(skip: bool = True, blocks: bool = True,
         count_exits: bool = False) -> robot_bench.RobotBenchResult:
    robot = EmulatedRobot(links=["isa"], stepper_unit=False)
    for board in robot.boards.values():
        board.chip.cpu.blocks = blocks
        board.chip.cpu.flush_code_cache()
    result = robot_bench.run(0.06, skip, "isa", robot=robot, count_exits=count_exits)
    result.deferred = sum(b.chip.deferred_advances for b in robot.boards.values())
    return result


def test_robot_run_is_identical_with_skipping_and_blocks_on_or_off():
    fast = _run()
    no_skip = _run(skip=False)
    no_blocks = _run(blocks=False)
    assert fast.tpdos == 6 * fast.cycles > 0  # the boards really answered every cycle
    assert fast.skipped_fraction > 0.3 and no_skip.skipped_fraction == 0
    assert fast.deferred > 1000 and no_skip.deferred == 0
    assert fast.digest == no_skip.digest == no_blocks.digest
    assert fast.final == no_skip.final == no_blocks.final


def test_counting_the_calls_out_of_the_core_changes_nothing_and_counts_them():
    fast = _run()
    counted = _run(count_exits=True)
    assert counted.digest == fast.digest
    assert fast.exits is None
    for node, (sfr, ext) in counted.exits.items():
        irqs, entries = counted.entries[node]
        assert (irqs, entries) == fast.entries[node]
        # per 1 ms servo tick at least the A/D, HSO and PWM SFRs and the encoder latch; the
        # tick's HSO interrupt and the A/D's are entries into the core
        assert sfr > 4 * 60 and ext > 60 and irqs >= 2 * 60 and entries > irqs

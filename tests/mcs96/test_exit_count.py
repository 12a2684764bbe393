"""The core's profiling counters: entries into the core (run slices, interrupt entries) and the
accesses its instructions make outside it (the SFR window, external devices)."""

from firmware_emu.mcs96 import Cpu, Device

SP_INIT = [0xA1, 0xC0, 0x00, 0x18]  # LD SP,#00C0H


def _cpu_with_device():
    cpu = Cpu(register_fill=0)
    log = []
    cpu.memory.add_device(Device("dev", 0x1C00, 0x1C01, lambda a: log.append(("r", a)) or 7,
                                 lambda a, v: log.append(("w", a, v))))
    prog = SP_INIT + [
        0xB3, 0x01, 0x00, 0x1C, 0x30,  # LDB 30H,1C00H[0]   external device read
        0xC7, 0x01, 0x01, 0x1C, 0x30,  # STB 30H,1C01H[0]   external device write
        0xB0, 0x0A, 0x32,              # LDB 32H,0AH        SFR read
        0xB0, 0x32, 0x04,              # LDB 04H,32H        SFR write
        0xB0, 0x08, 0x34,              # LDB 34H,INT_MASK   held by the core: not an exit
        0xB0, 0x40, 0x36,              # LDB 36H,40H        register file: not an exit
    ]
    halt = 0x2080 + len(prog)
    prog += [0x27, 0xFE]  # SJMP $
    cpu.load(0x2080, bytes(prog))
    return cpu, log, halt


def test_exit_counter_counts_sfr_and_device_accesses_and_nothing_else():
    cpu, log, halt = _cpu_with_device()
    counter = cpu.count_exits()
    cpu.run_until(200)
    assert cpu.pc == halt
    assert log == [("r", 0x1C00), ("w", 0x1C01, 7)]
    assert (counter.sfr, counter.external) == (2, 2)
    assert counter.counts["bus_read8"] == {0x1C00: 1}
    assert counter.counts["bus_write8"] == {0x1C01: 1}
    assert counter.counts["sfr_read8"] == {0x0A: 1}
    assert counter.counts["sfr_write8"] == {0x04: 1}
    assert cpu.read8(0x30) == 7  # the counted access still did its work


def test_a_stopped_counter_counts_no_more_and_the_core_runs_on_unchanged():
    cpu, _log, _halt = _cpu_with_device()
    ref, _, _ = _cpu_with_device()
    counter = cpu.count_exits()
    counter.stop()
    cpu.pc = ref.pc = 0x2084  # run the accesses again
    cpu.run_until(400)
    ref.run_until(400)
    assert (counter.sfr, counter.external) == (0, 0)
    assert (cpu.states, cpu.pc, bytes(cpu.regs)) == (ref.states, ref.pc, bytes(ref.regs))


def test_run_slices_and_interrupts_count_entries_into_the_core():
    cpu = Cpu(register_fill=0)
    # LD SP; LDB INT_MASK,#1; EI; SJMP $   -- the ISR (vector 0) is a plain RET
    cpu.load(0x2080, bytes(SP_INIT + [0xB1, 0x01, 0x08, 0xFB, 0x27, 0xFE]))
    cpu.load(0x3000, bytes([0xF0]))
    cpu.load(0x2000, bytes([0x00, 0x30]))
    slices0, irqs0 = cpu.run_slices, cpu.interrupts
    for t in (100, 200, 300):
        cpu.run_until(t)
    assert (cpu.run_slices - slices0, cpu.interrupts - irqs0) == (3, 0)
    cpu.request_interrupt(0)
    cpu.run_until(400)
    cpu.step()
    assert cpu.interrupts - irqs0 == 1
    assert cpu.run_slices - slices0 == 3 + 1 + 1 + 1  # run_until, the entry, step

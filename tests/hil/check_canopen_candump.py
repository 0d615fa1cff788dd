#!/usr/bin/env python3
"""Independent check of a `candump -L` log of an spb CANopen start-up and run.

Checks, per node: NMT reset communication, boot-up, SDO requests each answered (or aborted
by the master, as after a timeout) before the next and never aborted by the drive, the CiA 301
PDO mapping order of the answered writes (disable, count 0, entries, count,
enable) with the expected entries, the objects that survive NMT reset communication written
(0x200E; 0x60C2 = the SYNC period in ms; 0x604C = 1/6000 in vl), NMT start after the last
SDO; then the SYNC period (median within 10 %, no gap longer than the set-point timeout the
drives were given: 0x200E periods of 0x60C2, or --max-sync-gap-ms), and the PDO lengths and
contents: controlwords, statuswords, mode display, and the mode's own controlword once the
drive is enabled (CiA 402: 0x1F in ip, bit
4 "enable ip mode"; 0x7F in vl, bits 4-6 the ramp generator; 0x0F in csp, no mode bits, with
RPDO1 = controlword + target position 0x607A, 6 bytes), a position target (ip or csp) that
holds the actual position until the drive reports bit 12 ("ip mode active" in ip, "drive
follows the command value" in csp). Exit 0 when
all hold, 1 with one line per failure otherwise. With --released, also the end of the session:
after the last SYNC every node is sent NMT reset communication and boots up, the master
sends that node nothing more, and no node reports an EMCY error (a heartbeat loss) in the
rest of the log. Written from the CiA 301/402 texts, not from
spb's code.
"""
import argparse
import statistics
import sys

EXPECTED_MAPPING = {
    0x1600: (0x1400, 0x200, [0x60400010, 0x60420010, 0x60C10120]),
    0x1A00: (0x1800, 0x180, [0x60410010, 0x60610008]),
    0x1A02: (0x1802, 0x380, [0x60640020, 0x606C0020]),
}
# In csp (mode 8) RPDO1 carries the controlword and the target position 0x607A (CiA 402).
CSP_RPDO = (0x1400, 0x200, [0x60400010, 0x607A0020])
RPDO_LENGTH = {2: 8, 7: 8, 8: 6}
# The state machine's commands (CiA 402), then the words that run each mode.
CONTROLWORDS = {0x0000, 0x0002, 0x0006, 0x0007, 0x000F, 0x0080}
RUN_CONTROLWORD = {7: 0x001F, 2: 0x007F, 8: 0x000F}  # csp: no mode bits
HALT = 0x0100
# RPDOs in enable-operation form without the mode's bits tolerated after the first Operation
# Enabled statusword: the master's exchange may have gone out just before it read that TPDO.
GRACE_RPDOS = 2


def parse(path):
    frames = []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if len(parts) != 3 or "#" not in parts[2]:
                continue
            t = float(parts[0].strip("()"))
            ident, data = parts[2].split("#", 1)
            if data.startswith("R"):
                continue
            frames.append((t, int(ident, 16), bytes.fromhex(data)))
    # With two CPUs the kernel can hand candump frames out of order; the timestamps are not.
    frames.sort(key=lambda f: f[0])
    return frames


def le(b):
    return int.from_bytes(b, "little")


def check_node(frames, node, failures, sync_period_ms):
    def fail(msg):
        failures.append(f"node {node}: {msg}")

    reset = next((i for i, (_, c, d) in enumerate(frames) if c == 0 and d == bytes([0x82, node])), None)
    if reset is None:
        return fail("no NMT reset communication")
    boot = next((i for i in range(reset, len(frames)) if frames[i][1] == 0x700 + node and frames[i][2] == b"\x00"), None)
    if boot is None:
        return fail("no boot-up after NMT reset communication")
    start = next((i for i in range(boot, len(frames)) if frames[i][1] == 0 and frames[i][2] == bytes([0x01, node])), None)
    if start is None:
        return fail("no NMT start")
    # SDO: one transfer at a time. The client's abort ends a transfer (CiA 301: a timed-out
    # request is aborted, then retried); a server that was slow may still answer it after
    # that, so an answer with no transfer open, or an initiate answer naming another object
    # than the open request's, is that late answer: ignored and counted, not matched. A write
    # counts once its own answer (download initiate response, same object) came, and a retry
    # that repeats the write answered just before the abort (answer and abort crossed) once.
    writes = []
    pending = None
    aborted = late = 0
    aborted_objects = set()  # what the master aborted: only those may still be answered late
    retry = False
    for _, cob, d in frames[boot:start]:
        if cob == 0x600 + node:
            if d[0] == 0x80:
                aborted += 1
                aborted_objects.add(d[1:4])
                pending = None
                retry = True
                continue
            if pending is not None:
                fail(f"SDO request {d.hex()} sent before the answer to {pending.hex()}")
            pending = d
        elif cob == 0x580 + node:
            initiate = pending is not None and pending[0] & 0xE0 in (0x20, 0x40)
            names_other = d[0] & 0xE0 in (0x40, 0x60, 0x80) and initiate and d[1:4] != pending[1:4]
            # A drive's abort is its own refusal unless it names what the master had aborted.
            if (pending is None or names_other) and (d[0] != 0x80 or d[1:4] in aborted_objects):
                late += 1
                continue
            if d[0] == 0x80:
                fail(f"SDO abort {le(d[4:8]):08x} for {le(d[1:3]):04x}:{d[3]}")
            elif d[0] == 0x60 and pending[0] & 0xE0 == 0x20 and pending[0] & 0x02:
                size = 4 - ((pending[0] >> 2) & 3) if pending[0] & 1 else 4
                write = (le(pending[1:3]), pending[3], le(pending[4:4 + size]))
                if not (retry and writes and writes[-1] == write):
                    writes.append(write)
            pending = None
            retry = False
    if aborted or late:
        print(f"node {node}: {aborted} SDO transfers aborted by the master, {late} late answers ignored")
    if pending is not None:
        fail("NMT start before the last SDO answer")
    mode = next((v for (i, s, v) in writes if (i, s) == (0x6060, 0)), None)
    for mapping, (comm, base, entries) in EXPECTED_MAPPING.items():
        if mapping == 0x1600 and mode == 8:
            comm, base, entries = CSP_RPDO
        seq = [(i, s, v) for (i, s, v) in writes if i in (mapping, comm)]
        expected = [(comm, 1, 0x80000000 | (base + node)), (mapping, 0, 0)]
        expected += [(mapping, k + 1, e) for k, e in enumerate(entries)]
        expected += [(mapping, 0, len(entries)), (comm, 2, 1), (comm, 1, base + node)]
        if seq != expected:
            fail(f"PDO {mapping:04x} sequence {[(hex(i), s, hex(v)) for i, s, v in seq]} != CiA 301 order")
    if mode not in (2, 7, 8):
        fail(f"mode of operation {mode} written, expected 2 (vl), 7 (ip) or 8 (csp)")
    factor = next((v for (i, s, v) in writes if (i, s) == (0x200E, 0)), None)
    if factor is None:
        fail("0x200E (sync timeout factor) never written: another tool's value would stay")
    period = round(sync_period_ms)
    if (0x60C2, 1, period) not in writes or (0x60C2, 2, 0xFD) not in writes:
        fail(f"0x60C2 not written as {period} x 10^-3 s, the SYNC period")
    # The drive quick-stops after 0x200E interpolation periods (0x60C2) without a set-point.
    timeout_ms = factor * period if factor else None
    if mode == 2 and ((0x604C, 1, 1) not in writes or (0x604C, 2, 6000) not in writes):
        fail("0x604C not written as the shipped 1/6000 in vl")
    return start, mode, timeout_ms


def check_release(frames, nodes, failures):
    last_sync = max((i for i, (_, c, d) in enumerate(frames) if c == 0x080 and len(d) == 0), default=None)
    if last_sync is None:
        return
    tail = frames[last_sync + 1:]
    for n in nodes:
        reset = next((k for k, (_, c, d) in enumerate(tail) if c == 0 and d == bytes([0x82, n])), None)
        if reset is None:
            failures.append(f"node {n}: no NMT reset communication after the last SYNC")
            continue
        after = tail[reset + 1:]
        if not any(c == 0x700 + n and d == b"\x00" for _, c, d in after):
            failures.append(f"node {n}: no boot-up after the NMT reset communication that ended the run")
        if any(c in (0x200 + n, 0x600 + n) or (c == 0 and len(d) == 2 and d[1] in (0, n)) for _, c, d in after):
            failures.append(f"node {n}: the master sent it more after the release")
    for t, c, d in tail:
        if 0x080 < c <= 0x0FF and (c & 0x7F) in nodes and len(d) == 8 and le(d[0:2]) != 0:
            failures.append(f"node {c & 0x7F}: EMCY {le(d[0:2]):04x} after the run ended")
    span = (tail[-1][0] - frames[last_sync][0]) * 1e3 if tail else 0.0
    print(f"release: {len(tail)} frames in the {span:.0f} ms after the last SYNC")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("--nodes", default="3-9")
    ap.add_argument("--sync-period-ms", type=float, default=4.0)
    ap.add_argument("--max-sync-gap-ms", type=float, default=None,
                    help="longest allowed SYNC gap (default: the shortest set-point timeout "
                         "written to a drive, 0x200E x 0x60C2; 100 ms when none was)")
    ap.add_argument("--min-within-1ms", type=float, default=None,
                    help="fraction of SYNC periods that must be within 1 ms of nominal "
                         "(a jitter bound for real-time hosts; not checked by default)")
    ap.add_argument("--released", action="store_true",
                    help="check that the run ended by handing the drives back (see above)")
    args = ap.parse_args()
    lo, hi = (int(x) for x in args.nodes.split("-"))
    nodes = range(lo, hi + 1)
    frames = parse(args.log)
    failures = []
    modes = {}
    timeouts = []
    for n in nodes:
        result = check_node(frames, n, failures, args.sync_period_ms)
        if result is not None:
            modes[n] = result[1]
            if result[2] is not None:
                timeouts.append(result[2])
    max_gap = args.max_sync_gap_ms
    if max_gap is None:
        max_gap = min(timeouts) if timeouts else 100.0
    syncs = [t for t, c, d in frames if c == 0x080 and len(d) == 0]
    if len(syncs) < 100:
        failures.append(f"only {len(syncs)} SYNC frames")
    else:
        gaps = [(b - a) * 1e3 for a, b in zip(syncs, syncs[1:])]
        median = statistics.median(gaps)
        mean = (syncs[-1] - syncs[0]) * 1e3 / (len(syncs) - 1)
        within = sum(1 for g in gaps if abs(g - args.sync_period_ms) <= 1.0) / len(gaps)
        print(f"SYNC: {len(syncs)} frames, period median {median:.3f} ms, mean {mean:.3f} ms, "
              f"{within * 100:.1f} % within 1 ms of {args.sync_period_ms} ms, max {max(gaps):.3f} ms")
        if abs(median - args.sync_period_ms) > 0.1 * args.sync_period_ms:
            failures.append(f"median SYNC period {median:.3f} ms")
        late = sum(1 for g in gaps if g > 1.5 * args.sync_period_ms)
        short = sum(1 for g in gaps if g < 0.5 * args.sync_period_ms)
        # Reported, not judged: how regular the SYNC is depends on the host (a late master
        # sends once and keeps its grid, so a late SYNC is followed by a short gap).
        print(f"SYNC: {late} gaps over 1.5 periods, {short} under 0.5 periods")
        if max(gaps) > max_gap:
            failures.append(f"SYNC gap of {max(gaps):.3f} ms (limit {max_gap:g} ms)")
        if args.min_within_1ms is not None and within < args.min_within_1ms:
            failures.append(f"only {within * 100:.1f} % of SYNC periods within 1 ms")
    if args.released:
        check_release(frames, nodes, failures)
    enabled = {n: False for n in nodes}
    ip_active = {n: False for n in nodes}
    position = {n: None for n in nodes}
    bare = {n: 0 for n in nodes}
    ran = {n: False for n in nodes}
    for t, cob, d in frames:
        n = cob & 0x7F
        if n not in enabled:
            continue
        kind = cob & 0x780
        if kind == 0x200:
            mode = modes.get(n)
            length = RPDO_LENGTH.get(mode, 8)
            cw = le(d[0:2]) if len(d) == length else None
            run = RUN_CONTROLWORD.get(mode)
            if len(d) != length:
                failures.append(f"RPDO of node {n} has {len(d)} bytes")
            elif cw not in CONTROLWORDS and cw not in (run, (run or 0) | HALT):
                failures.append(f"RPDO of node {n}: controlword {cw:04x} (mode {modes.get(n)})")
            elif mode != 8 and not enabled[n] and le(d[2:4]) != 0:
                failures.append(f"node {n}: non-zero vl target before Operation Enabled")
            else:
                ran[n] = ran[n] or cw in (run, (run or 0) | HALT)
                if mode != 8 and enabled[n] and cw in (0x000F, 0x010F):
                    bare[n] += 1
                    if bare[n] == GRACE_RPDOS + 1:
                        failures.append(f"node {n}: enabled but controlword {cw:04x} lacks the mode's bits "
                                        f"({run:04x} expected)")
                target = int.from_bytes(d[2:6] if mode == 8 else d[4:8], "little", signed=True)
                # Bit 12: "ip mode active" in ip, "drive follows the command value" in csp.
                if mode in (7, 8) and not ip_active[n] and position[n] is not None and target != position[n]:
                    failures.append(f"node {n}: position target {target} before statusword bit 12, "
                                    f"position {position[n]}")
        elif kind == 0x180:
            if len(d) != 3:
                failures.append(f"TPDO1 of node {n} has {len(d)} bytes")
                continue
            sw = le(d[0:2])
            if sw & 0x6F == 0x27:
                enabled[n] = True
                if d[2] not in (2, 7, 8):
                    failures.append(f"node {n}: enabled with mode display {d[2]}")
            ip_active[n] = sw & 0x6F == 0x27 and bool(sw & 0x1000)
        elif kind == 0x380:
            if len(d) != 8:
                failures.append(f"TPDO3 of node {n} has {len(d)} bytes")
            else:
                position[n] = int.from_bytes(d[0:4], "little", signed=True)
    for n, e in enabled.items():
        if not e:
            failures.append(f"node {n} never reported Operation Enabled")
        elif not ran[n]:
            failures.append(f"node {n} was never sent its mode's controlword "
                            f"{RUN_CONTROLWORD.get(modes.get(n), 0):04x}")
    for f in failures[:50]:
        print("FAIL", f)
    print(f"{len(frames)} frames checked, {len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

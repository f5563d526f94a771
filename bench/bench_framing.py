"""The host's per-frame decode path at 1 kHz: COBS, the deframer, TELEMETRY decode, SI sample.

The deframer's COBS is the ``cobs`` package's C decoder. Baseline, run alongside it: the
conformance suite's pure-Python COBS decoder (tests/conformance, written from docs/protocol.md),
the same loop the driver ran before. The stream is realistic telemetry: counts, rates and
currents that change every frame, so the number of zero bytes (COBS blocks) varies.

Timings are medians of --rounds rounds over --frames frames each, in microseconds per frame on
a warm cache; in the driver, between two 1 ms reads, the cache is cold and each costs about
three times as much (bench_driver_telemetry.py measures the whole driver).

Oracle (benchcheck.py): the library COBS decodes every frame exactly as the reference does,
and the deframer and decoder give back every frame's message; the speed-up over the
pure-Python COBS fails only below 1x.

    python bench/bench_framing.py [--frames 20000] [--rounds 7] [--quick]
"""
from __future__ import annotations

import argparse
import math
import pathlib
import statistics
import sys
import time

from trident_driver.framing import Deframer, cobs_decode
from trident_driver.messages import Telemetry, decode, encode
from trident_driver.telemetry import to_sample

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'tests' / 'conformance'))
import conformance  # noqa: E402 - the spec-only reference, beside its tests

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402


def telemetry(n: int) -> list[Telemetry]:
    """Return ``n`` TELEMETRY messages of a joint swinging at 2 Hz, 1 ms apart."""
    out = []
    for i in range(n):
        phase = 2.0 * math.pi * 2.0 * i * 1e-3
        out.append(Telemetry(
            fw_time_us=i * 1000, count1=round(300 * math.sin(phase)),
            count2=round(-300 * math.sin(phase)), rate1=7.5 * math.cos(phase),
            rate2=-7.5 * math.cos(phase), current1=0.4 * math.cos(phase), current2=0.1,
            bus_voltage=11.1, duty1=0.3 * math.cos(phase), duty2=0.0, pulse_id=i // 500,
            phase=1 + (i // 100) % 3, flags=0x19))
    return out


def stream(n: int) -> list[bytes]:
    """Return ``n`` TELEMETRY frames of :func:`telemetry`, sequence numbers from 1."""
    return [encode(m, (i + 1) & 0xFFFF) for i, m in enumerate(telemetry(n))]


def per_frame(fn, items: list, rounds: int) -> float:
    """Return the median over ``rounds`` of the time of ``fn`` per item [us]."""
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for item in items:
            fn(item)
        times.append((time.perf_counter() - t0) / len(items) * 1e6)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=20000)
    parser.add_argument('--rounds', type=int, default=7)
    add_quick_flag(parser, '2000 frames, 3 rounds')
    args = parser.parse_args()
    if args.quick:
        args.frames, args.rounds = 2000, 3
    oracle = Oracle('bench_framing')
    frames = stream(args.frames)
    bodies = [f[:-1] for f in frames]
    differ = sum(conformance.cobs_decode(b) != cobs_decode(b) for b in bodies)
    oracle.within('cobs package decodes as the reference COBS', differ, 0, 'frames differ')
    deframer = Deframer()
    fed = [deframer.feed(f) for f in frames]
    packets = [p[0] for p in fed if len(p) == 1]
    messages = [decode(p) for p in packets]
    # the integer fields (float ones travel as binary32) identify each frame
    lost = args.frames - sum(m.count1 == t.count1 and m.fw_time_us == t.fw_time_us
                             and m.pulse_id == t.pulse_id
                             for m, t in zip(messages, telemetry(args.frames), strict=False))
    oracle.within('every frame deframed and decoded to its message', lost, 0, 'frames lost')

    reference = per_frame(conformance.cobs_decode, bodies, args.rounds)
    library = per_frame(cobs_decode, bodies, args.rounds)
    feed = per_frame(Deframer().feed, frames, args.rounds)
    decoded = per_frame(decode, packets, args.rounds)
    sample = per_frame(lambda t: to_sample(t, 910.0, 0.08), messages, args.rounds)
    print(f'{args.frames} TELEMETRY frames ({len(frames[0])} bytes on the wire), median of '
          f'{args.rounds} rounds, us per frame (warm cache)')
    print(f'  COBS decode, pure Python (baseline): {reference:7.2f}')
    print(f'  COBS decode, cobs package (driver):  {library:7.2f}   x{reference / library:.0f}'
          ' faster')
    print(f'  Deframer.feed (COBS + CRC + packet): {feed:7.2f}')
    print(f'  decode (TELEMETRY message):          {decoded:7.2f}')
    print(f'  to_sample (SI units):                {sample:7.2f}')
    total = feed + decoded + sample
    print(f'  decode path per frame:               {total:7.2f}  = {total * 0.1:.1f} % of a core '
          f'at 1 kHz (pure-Python COBS would add {reference - library:.1f} us)')
    oracle.ratio('COBS speed-up over pure Python', reference / library)
    oracle.finish()


if __name__ == '__main__':
    main()

"""oadev (octave τ) on 10⁷ fractional-frequency samples: sensor_orientation.allantools against
allantools, in one Python process, alternating the two within each round; prints each round
and the medians (times in s, ratio = allantools / ours) and, with --json, one JSON line.

Run with a release build (pip install ./crates/so-py, or maturin develop --release):
    python crates/so-py/benches/peer_oadev.py [--n 10000000 | --input FILE.f64] [--rounds 3]
        [--start-with allantools|ours] [--json] [--threads N]

--input reads a raw little-endian f64 record (1 Hz) instead of simulating white noise; it is
how `cargo xtask bench --peers` runs this script (its so-py row, on the allantools row's file,
one round per round of its own, alternating --start-with).
--threads N caps the Rust side's worker threads (RAYON_NUM_THREADS; default: one per core):
--threads 1 compares one core with one core (allantools is single-threaded), the fair figure
on a machine whose other cores are busy.
"""

import argparse
import json
import os
import statistics
import time

import numpy as np


def timed(fn, *args, **kwargs):
    start = time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - start, out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10_000_000)
    parser.add_argument("--input", default=None)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--rate", type=float, default=None)
    parser.add_argument("--start-with", choices=["allantools", "ours"], default="allantools")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args()
    if args.threads is not None:
        # Read by the thread pool when the native module first computes.
        os.environ["RAYON_NUM_THREADS"] = str(args.threads)

    import allantools

    import sensor_orientation.allantools as ours

    if args.input is None:
        y = np.random.default_rng(20261224).standard_normal(args.n)
        rate = args.rate or 100.0
    else:
        y = np.fromfile(args.input, dtype="<f8")
        rate = args.rate or 1.0
    call = {"rate": rate, "data_type": "freq", "taus": "octave"}
    theirs_s, ours_s, ratios = [], [], []
    for k in range(args.rounds):
        # Alternate which goes first, so neither always runs on a warm (or cold) cache.
        order = [("allantools", allantools), ("ours", ours)]
        if (k % 2 == 1) != (args.start_with == "ours"):
            order.reverse()
        times = {}
        for name, module in order:
            times[name], out = timed(module.oadev, y, **call)
            times[name + "_out"] = out
        a, b = times["allantools_out"], times["ours_out"]
        assert np.array_equal(a[3], b[3]), "term counts differ"
        worst = float(np.max(np.abs(b[1] / a[1] - 1.0)))
        assert worst < 1e-10, worst
        theirs_s.append(times["allantools"])
        ours_s.append(times["ours"])
        ratios.append(times["allantools"] / times["ours"])
        print(f"round {k + 1}: allantools {times['allantools']:.3f} s, "
              f"sensor_orientation {times['ours']:.3f} s, ratio {ratios[-1]:.1f}x "
              f"(max rel diff {worst:.1e}, {len(b[0])} taus)")
    summary = {
        "n": len(y),
        "threads": args.threads or os.cpu_count(),
        "taus": "octave",
        "allantools_s": statistics.median(theirs_s),
        "sensor_orientation_s": statistics.median(ours_s),
        "ratio": statistics.median(ratios),
    }
    print(f"median of {args.rounds}: allantools {summary['allantools_s']:.3f} s, "
          f"sensor_orientation {summary['sensor_orientation_s']:.3f} s, "
          f"ratio {summary['ratio']:.1f}x")
    if args.json:
        print(json.dumps(summary))


if __name__ == "__main__":
    main()

"""sensor_orientation.allantools against allantools itself, on seeded data: every function,
both data types, every τ rule; deviations and errors to 1e-10 relative (the same sums in
another order agree to ~1e-14), term counts exactly. The documented differences (Theo1's τ,
TIE rms errors, gradev bounds) are checked as documented."""

import allantools as at
import numpy as np
import pytest

import sensor_orientation as so
import sensor_orientation.allantools as sat

TOL = 1e-10

FUNCTIONS = ["adev", "oadev", "mdev", "tdev", "hdev", "ohdev", "totdev", "mtotdev", "ttotdev",
             "htotdev", "theo1", "mtie", "tierms", "pdev"]

# The O(N·m) Python loops of allantools' total, Theo1 and parabolic estimators: a short record keeps
# them to seconds.
SHORT = {"mtotdev", "ttotdev", "htotdev", "theo1", "pdev"}


def series(data_type, n, seed):
    rng = np.random.default_rng(seed)
    y = rng.standard_normal(n) + 0.02 * np.cumsum(rng.standard_normal(n))
    return y if data_type == "freq" else np.concatenate([[0.0], np.cumsum(y)]) * 1e-9


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)) if len(b) else 0.0


def compare(fn, data, rate, data_type, taus):
    want = getattr(at, fn)(data, rate=rate, data_type=data_type, taus=taus)
    got = getattr(sat, fn)(data, rate=rate, data_type=data_type, taus=taus)
    w_taus, w_devs, w_errs, w_ns = want
    g_taus, g_devs, g_errs, g_ns = got
    assert np.array_equal(g_ns, w_ns), f"{fn} ns {g_ns} vs {w_ns}"
    # Theo1 at m estimates τ = 0.75·m·τ₀ (Stable32); allantools labels it m·τ₀.
    factor = 0.75 if fn == "theo1" else 1.0
    assert rel(g_taus, factor * np.asarray(w_taus)) < 1e-15, fn
    assert rel(g_devs, w_devs) < TOL, f"{fn}: {rel(g_devs, w_devs):.2e}"
    if fn == "tierms":
        # allantools returns zeros (marked wrong in its source); dev/√n here.
        assert np.all(w_errs == 0)
        assert rel(g_errs, g_devs / np.sqrt(g_ns)) < 1e-15
    else:
        assert rel(g_errs, w_errs) < TOL, f"{fn} errs: {rel(g_errs, w_errs):.2e}"
    return len(g_taus)


@pytest.mark.parametrize("fn", FUNCTIONS)
@pytest.mark.parametrize("data_type", ["freq", "phase"])
def test_grids_equal_allantools(fn, data_type):
    n = 300 if fn in SHORT else 5000
    data = series(data_type, n, seed=7)
    checked = 0
    for rate, taus in [(1.0, None), (50.0, "octave"), (2.0, "decade"), (1.0, "log10"),
                       (4.0, np.array([0.25, 0.5, 0.5, 3.0, 10.0, 1e9, 0.1]))]:
        checked += compare(fn, data, rate, data_type, taus)
    assert checked >= 20


@pytest.mark.parametrize("fn", ["oadev", "adev", "mdev", "hdev", "mtie"])
def test_all_taus_on_a_short_record(fn):
    compare(fn, series("freq", 200, seed=3), 10.0, "freq", "all")


def test_defaults_are_allantools(gyro):
    # data_type="phase", rate=1, taus=None (octave), as allantools.
    x = gyro[:3000]
    for fn in ["oadev", "mdev", "totdev"]:
        want, got = getattr(at, fn)(x), getattr(sat, fn)(x)
        assert rel(got[1], want[1]) < TOL and np.array_equal(got[3], want[3])


def test_gradev_on_gapped_phase():
    x = series("phase", 2000, seed=5)
    x[::37] = np.nan
    x[300:320] = np.nan
    want = at.gradev(x, rate=1.0, data_type="phase", taus="octave")
    got = sat.gradev(x, rate=1.0, data_type="phase", taus="octave")
    assert np.array_equal(got[3], want[3])
    assert rel(got[0], want[0]) == 0.0
    assert rel(got[1], want[1]) < TOL
    low, high = got[2]
    assert np.all(low > 0) and np.all(high > 0) and np.all(low < got[1])
    # Without gaps it is oadev.
    clean = series("phase", 2000, seed=5)
    assert rel(sat.gradev(clean)[1], sat.oadev(clean)[1]) < 1e-13


def test_rate_gaps_against_allantools():
    # Rate data with NaN (so av --allow-gaps): the terms whose 2m rates are all present, i.e.
    # the gap-free stretches pooled by term count. Each stretch against allantools' oadev of
    # frequency data, and with leading and trailing gaps only (which allantools trims), the
    # same terms as allantools' gradev of frequency data.
    y = series("freq", 3000, seed=17)
    gappy = y.copy()
    cuts = [0, 1, 2, 700, 1500, 1501, 2999]
    gappy[cuts] = np.nan
    stretches = [y[3:700], y[701:1500], y[1502:2999]]
    ms = [1, 2, 4, 8, 16, 64, 256]
    got = so.avar(gappy, 1.0, taus=ms, noise=0, gaps=True)
    assert np.array_equal(got.m, ms)
    for m, avar, n_terms in zip(got.m, got.avar, got.n_terms):
        total, count = 0.0, 0
        for s in stretches:
            _, dev, _, ns = at.oadev(s, rate=1.0, data_type="freq", taus=[m])
            if len(ns):
                total += dev[0] ** 2 * ns[0]
                count += int(ns[0])
        assert n_terms == count, m
        assert abs(avar / (total / count) - 1.0) < TOL, m
    trimmed = y.copy()
    trimmed[[0, 1, 2, 2999]] = np.nan
    want = at.gradev(trimmed, rate=1.0, data_type="freq", taus="octave")
    got = so.avar(trimmed, 1.0, taus=[int(t) for t in want[0]], noise=0, gaps=True)
    assert np.array_equal(got.n_terms, want[3])
    assert rel(got.adev, want[1]) < TOL


def test_conversions_equal_allantools():
    y = series("freq", 1000, seed=11) + 1e-3
    assert rel(sat.frequency2phase(y, 8.0), at.frequency2phase(y, 8.0)) < 1e-12
    x = series("phase", 1000, seed=12)
    assert rel(sat.phase2frequency(x, 8.0), at.phase2frequency(x, 8.0)) < 1e-15
    assert rel(sat.phase2radians(x, 10e6), at.phase2radians(x, 10e6)) < 1e-15
    f = 10e6 + series("freq", 100, seed=13)
    assert rel(sat.frequency2fractional(f), at.frequency2fractional(f)) < 1e-9
    assert rel(sat.frequency2fractional(f, 10e6), at.frequency2fractional(f, 10e6)) < 1e-9


def test_bad_input_raises_clean_exceptions():
    x = series("freq", 500, seed=1)
    with pytest.raises(so.SensorOrientationError, match="rate"):
        sat.oadev(x, rate=0.0)
    with pytest.raises(so.SensorOrientationError, match="data_type"):
        sat.oadev(x, data_type="frequency")
    with pytest.raises(so.SensorOrientationError, match="taus"):
        sat.oadev(x, taus="weekly")
    with pytest.raises(so.SensorOrientationError, match="one-dimensional"):
        sat.oadev(np.ones((10, 10)))
    bad = x.copy()
    bad[100] = np.nan
    with pytest.raises(so.WaveletError) as e:
        sat.oadev(bad, data_type="freq")
    assert "100" in str(e.value)
    # ValueError: code catching allantools' bad input keeps working.
    with pytest.raises(ValueError):
        sat.adev(bad, data_type="freq")
    with pytest.raises(so.SensorOrientationError, match="noisetype"):
        sat.gradev(x, noisetype="pink")


def test_releases_the_gil():
    # While one thread computes, another keeps running Python: the longest pause of the
    # main thread's loop stays far below the computation's duration (with the GIL held it
    # would be the whole duration).
    import threading
    import time

    x = series("freq", 1_000_000, seed=2)
    # Enough τ for a computation of at least 0.3 s on this build (debug or release).
    ms = np.arange(1, 9) * 100.0
    while True:
        start = time.perf_counter()
        sat.oadev(x, data_type="freq", taus=ms)
        if time.perf_counter() - start > 0.3 or len(ms) > 4000:
            break
        ms = np.arange(1, 2 * len(ms) + 1) * 100.0
    done, span = threading.Event(), []

    def work():
        t = time.perf_counter()
        sat.oadev(x, data_type="freq", taus=ms)
        span.append(time.perf_counter() - t)
        done.set()

    worker = threading.Thread(target=work)
    last, longest = time.perf_counter(), 0.0
    worker.start()
    while not done.is_set():
        now = time.perf_counter()
        longest, last = max(longest, now - last), now
    worker.join()
    assert span[0] > 0.2, f"the computation took {span[0]:.3f} s: too short to tell"
    assert longest < 0.5 * span[0], (longest, span[0])


def test_concurrent_calls_equal_serial():
    from concurrent.futures import ThreadPoolExecutor

    data = [series("freq", 200_000, seed=s) for s in range(4)]
    serial = [sat.oadev(d, data_type="freq")[1] for d in data]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(lambda d: sat.oadev(d, data_type="freq")[1], data))
    for a, b in zip(serial, threaded):
        assert np.array_equal(a, b)


def test_dataset_equals_allantools(tmp_path):
    data = series("phase", 3000, seed=21)
    theirs, ours = at.Dataset(data, rate=10.0, taus="decade"), sat.Dataset(data, rate=10.0, taus="decade")
    for fn in ["oadev", "mdev", "tierms"]:
        want, got = theirs.compute(fn), ours.compute(fn)
        assert np.array_equal(got["stat_n"], want["stat_n"]) and rel(got["stat"], want["stat"]) < TOL
        assert ours.out["stat_id"] == fn
    ours.compute("oadev")
    theirs.compute("oadev")
    ours.write_results(tmp_path / "ours.txt")
    theirs.write_results(tmp_path / "theirs.txt")
    # The same table below the first header line (the generator's name differs).
    assert (tmp_path / "ours.txt").read_text().splitlines()[1:] == \
        (tmp_path / "theirs.txt").read_text().splitlines()[1:]
    ours.set_input(data[:100], rate=1.0)
    assert len(ours.compute("adev")["taus"]) == 6
    with pytest.raises(so.SensorOrientationError, match="function"):
        ours.compute("frequency2phase")

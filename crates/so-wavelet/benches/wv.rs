//! Haar wavelet variance throughput (docs/theory.md §4.6): all default levels of N samples with the
//! in-memory engine vs one plain summation pass over the same slice (the yardstick:
//! ≤ 3×), the streaming accumulator fed in 64 Ki chunks, the robust estimate (with and without
//! its EDF's lag sums), the covariance matrix and the classical-against-robust contamination
//! check.
//!
//! `wv_all_levels/mapped_*` read the same series from a file through a read-only memory map,
//! mapped (with its pages populated) and unmapped in every iteration: the path of `so wv` on
//! a raw f64 file (the page-cache pages are 4 KiB, unlike the anonymous heap's, which the
//! strided pass notices), against one plain sum over the mapped file, the `so stats`-like pass.
//!
//! Default N = 1e7 keeps the run short; `WV_BENCH_N=100000000 cargo bench -p so-wavelet --bench wv`
//! reproduces the 1e8 figure of the report.
//!
//! `WV_CPU_ITERS=k` skips criterion and runs k in-memory estimates (all default levels) and
//! k plain sums back to back, printing the wall time of each per iteration: run it under
//! `/usr/bin/time` (or `perf stat`) to get the CPU time (`WV_CPU_ITERS=0` gives the setup's
//! share), for comparing two versions of the engine. It is no yardstick against the plain
//! sum: the engine's two threads both count (5.8× the sum's CPU time here when 3.0× its
//! wall time).
//!
//! `WV_RATIO_ROUNDS=k` skips criterion and times k rounds of one in-memory estimate and one
//! plain sum back to back (the order alternating), printing each round's ratio and their
//! median: the two timings of a round are taken within a second of each other, so a change
//! in the host's load between criterion's two sample sets (the same estimate's wall time
//! varied by a factor of 2.7 here between windows of one day) does not enter the ratio.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group};
use so_wavelet::wv::{
    IntervalKind, RobustConfig, WvAccumulator, WvConfig, compare_classical_robust, default_levels,
    wavelet_variance, wavelet_variance_into, wv_covariance,
};
use std::hint::black_box;

/// A cheap deterministic AR(1)-like series (no RNG cost in the setup).
fn series(n: usize) -> Vec<f64> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut prev = 0.0;
    (0..n)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            prev = 0.9 * prev + u;
            prev
        })
        .collect()
}

fn bench_n() -> usize {
    std::env::var("WV_BENCH_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000_000)
}

fn all_levels_vs_sum(c: &mut Criterion) {
    let n = bench_n();
    let x = series(n);
    let levels = default_levels(n);
    let mut group = c.benchmark_group("wv_all_levels");
    group.sample_size(10);
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function(BenchmarkId::new("plain_sum", n), |b| {
        b.iter(|| black_box(&x).iter().sum::<f64>())
    });
    let mut acc = WvAccumulator::new(levels).unwrap();
    let mut out = vec![0.0; levels];
    group.bench_function(BenchmarkId::new(format!("wv_J{levels}"), n), |b| {
        b.iter(|| wavelet_variance_into(&mut acc, black_box(&x), &mut out).unwrap())
    });
    let file = MappedSeries::write(&x);
    group.bench_function(BenchmarkId::new("mapped_plain_sum", n), |b| {
        b.iter(|| file.map().samples().iter().sum::<f64>())
    });
    group.bench_function(BenchmarkId::new(format!("mapped_wv_J{levels}"), n), |b| {
        b.iter(|| wavelet_variance_into(&mut acc, file.map().samples(), &mut out).unwrap())
    });
    group.bench_function(
        BenchmarkId::new(format!("wv_streaming_64k_J{levels}"), n),
        |b| {
            b.iter(|| {
                for chunk in x.chunks(1 << 16) {
                    acc.push(black_box(chunk)).unwrap();
                }
                acc.finish_into(&mut out).unwrap()
            })
        },
    );
    group.finish();
}

/// A series written to a raw f64 file under the bench's scratch directory (removed on drop).
struct MappedSeries {
    path: std::path::PathBuf,
}

/// A populated read-only map of a [`MappedSeries`] file.
struct Mapped(memmap2::Mmap);

impl MappedSeries {
    fn write(x: &[f64]) -> Self {
        let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("wv_bench.f64");
        let bytes: Vec<u8> = x.iter().flat_map(|v| v.to_ne_bytes()).collect();
        std::fs::write(&path, bytes).expect("the bench's scratch file is writable");
        MappedSeries { path }
    }

    fn map(&self) -> Mapped {
        let file = std::fs::File::open(&self.path).expect("the scratch file exists");
        // SAFETY: read-only and private; nothing else writes the bench's scratch file.
        let map = unsafe { memmap2::MmapOptions::new().populate().map(&file) }
            .expect("the scratch file maps");
        assert_eq!(map.as_ptr().align_offset(8), 0, "maps start on a page");
        Mapped(map)
    }
}

impl Drop for MappedSeries {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

impl Mapped {
    fn samples(&self) -> &[f64] {
        // SAFETY: page-aligned, a whole number of f64 in this host's byte order (written
        // above); every bit pattern is an f64; the map lives as long as the borrow.
        unsafe { std::slice::from_raw_parts(self.0.as_ptr().cast::<f64>(), self.0.len() / 8) }
    }
}

/// Cost by J (in-memory engine): J ≤ 8 are the fine tile levels, J ≤ 17 add the coarse levels
/// of the same forward pass, J ≥ 18 a second (strided) pass over the slice; `mapped_J` the
/// same from the memory-mapped file.
fn cost_by_levels(c: &mut Criterion) {
    let n = bench_n();
    let x = series(n);
    let mut group = c.benchmark_group("wv_by_levels");
    group.sample_size(10);
    group.throughput(Throughput::Elements(n as u64));
    let file = MappedSeries::write(&x);
    for levels in [1, 8, 17, 18, default_levels(n)] {
        let mut acc = WvAccumulator::new(levels).unwrap();
        let mut out = vec![0.0; levels];
        group.bench_function(BenchmarkId::new("J", levels), |b| {
            b.iter(|| wavelet_variance_into(&mut acc, black_box(&x), &mut out).unwrap())
        });
        // The coarse groups on the file's 4 KiB pages (the map's cost is the same for all J).
        if levels >= 17 {
            group.bench_function(BenchmarkId::new("mapped_J", levels), |b| {
                b.iter(|| wavelet_variance_into(&mut acc, file.map().samples(), &mut out).unwrap())
            });
        }
    }
    group.finish();
}

fn robust_and_covariance(c: &mut Criterion) {
    let n = 1_000_000;
    let x = series(n);
    let mut group = c.benchmark_group("wv_extras_1e6");
    group.sample_size(10);
    let robust = WvConfig {
        robust: Some(RobustConfig::default()),
        ..WvConfig::default()
    };
    group.bench_function("robust_biweight", |b| {
        b.iter(|| wavelet_variance(black_box(&x), &robust).unwrap())
    });
    // The peers' intervals need no lag sums: the difference to the above is the robust EDF's
    // cost (the blocked lag sums of `wv::block_lags`).
    let reference_intervals = WvConfig {
        interval: IntervalKind::Reference,
        ..robust
    };
    group.bench_function("robust_biweight_without_edf", |b| {
        b.iter(|| wavelet_variance(black_box(&x), &reference_intervals).unwrap())
    });
    group.bench_function("covariance", |b| {
        b.iter(|| wv_covariance(black_box(&x), default_levels(n)).unwrap())
    });
    group.bench_function("contamination_check", |b| {
        b.iter(|| {
            compare_classical_robust(
                black_box(&x),
                default_levels(n),
                &RobustConfig::default(),
                0.05,
            )
            .unwrap()
        })
    });
    group.finish();
}

/// The series of the report (N = `WV_BENCH_N`) with an accumulator and output for all its
/// default levels: the set-up of the two modes below.
fn report_setup() -> (Vec<f64>, WvAccumulator, Vec<f64>) {
    let n = bench_n();
    let levels = default_levels(n);
    (
        series(n),
        WvAccumulator::new(levels).unwrap(),
        vec![0.0; levels],
    )
}

/// The `WV_CPU_ITERS` mode (see the module doc).
fn cpu_iterations(iters: usize) {
    let (x, mut acc, mut out) = report_setup();
    let (n, levels) = (x.len(), out.len());
    let start = std::time::Instant::now();
    for _ in 0..iters {
        wavelet_variance_into(&mut acc, black_box(&x), &mut out).unwrap();
    }
    let wv = start.elapsed();
    let start = std::time::Instant::now();
    for _ in 0..iters {
        black_box(black_box(&x).iter().sum::<f64>());
    }
    let sum = start.elapsed();
    let per = |d: std::time::Duration| d.as_secs_f64() * 1e3 / iters.max(1) as f64;
    println!(
        "N = {n}, J = {levels}, {iters} iterations: wv {:.1} ms/iter, plain_sum {:.1} ms/iter (wall)",
        per(wv),
        per(sum)
    );
}

criterion_group!(
    benches,
    all_levels_vs_sum,
    cost_by_levels,
    robust_and_covariance
);

/// The `WV_RATIO_ROUNDS` mode (see the module doc).
fn paired_rounds(rounds: usize) {
    let (x, mut acc, mut out) = report_setup();
    let (n, levels) = (x.len(), out.len());
    let time = |f: &mut dyn FnMut()| {
        let start = std::time::Instant::now();
        f();
        start.elapsed().as_secs_f64() * 1e3
    };
    // One untimed estimate sizes the buffers and faults in their pages.
    wavelet_variance_into(&mut acc, &x, &mut out).unwrap();
    let mut wv = || wavelet_variance_into(&mut acc, black_box(&x), &mut out).unwrap();
    let mut sum = || {
        black_box(black_box(&x).iter().sum::<f64>());
    };
    let mut ratios = Vec::with_capacity(rounds);
    for round in 0..rounds {
        let (t_wv, t_sum) = if round % 2 == 0 {
            let t_wv = time(&mut wv);
            (t_wv, time(&mut sum))
        } else {
            let t_sum = time(&mut sum);
            (time(&mut wv), t_sum)
        };
        ratios.push(t_wv / t_sum);
        println!(
            "round {round}: wv {t_wv:.1} ms, plain_sum {t_sum:.1} ms, ratio {:.2}",
            t_wv / t_sum
        );
    }
    ratios.sort_by(f64::total_cmp);
    if let (Some(lo), Some(hi)) = (ratios.first(), ratios.last()) {
        println!(
            "N = {n}, J = {levels}, {rounds} paired rounds: ratio median {:.2}, min {lo:.2}, max {hi:.2}",
            ratios[ratios.len() / 2]
        );
    }
}

fn main() {
    if let Some(rounds) = std::env::var("WV_RATIO_ROUNDS")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        paired_rounds(rounds);
        return;
    }
    if let Some(iters) = std::env::var("WV_CPU_ITERS")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        cpu_iterations(iters);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}

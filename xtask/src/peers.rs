//! `cargo xtask bench --peers`: `so` side by side with its peers, as a user times them.
//!
//! Every figure is a whole command (process start to exit, the input a raw f64 file already
//! in the page cache): the release `so` binary, and the Python peers (numpy, scipy,
//! allantools, pip-installed into a venv under target/) running the scripts in benches/peers/.
//! Each round runs every row's peer and then its `so` command, one after the other, so that
//! both see the same load of the shared machine; the table gives the medians of the rounds and
//! the load average before and after. R's simts is not installable from this machine's
//! registries: its figures are quoted with their date ([`QUOTED`]).
//!
//! The section is written into docs/benchmarks.md under [`SECTION`]; `cargo xtask bench`
//! keeps it when it rewrites the criterion table above it ([`keep_section`]).
//!
//! Python package: when crates/so-py ships [`SO_PY_HOOK`], the package is built into the venv
//! (`maturin develop --release`) and the script times `sensor_orientation.allantools.oadev`
//! against allantools' `oadev` inside one Python process, on the allantools row's file: per
//! round here one process of `HOOK_ROUNDS` alternating calls of each (the first call of a
//! process, which pays for fresh memory on both sides, is one of them), its medians in its
//! JSON line; the interpreter's start and imports, which dwarf the computation, are in
//! neither figure.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, ensure};

/// Heading of the peers' section of docs/benchmarks.md.
pub const SECTION: &str = "## Side by side with the peers";

/// Rounds of alternating measurements (medians of this many).
const ROUNDS: usize = 3;

/// The so-py package's in-process timing script (see the module doc): `--input FILE
/// --rounds R --start-with allantools|ours --json` prints, last, one JSON line with the
/// medians `allantools_s` and `sensor_orientation_s`.
pub const SO_PY_HOOK: &str = "crates/so-py/benches/peer_oadev.py";

/// Calls of each side per process of the so-py hook.
const HOOK_ROUNDS: &str = "3";

/// A peer figure quoted from elsewhere: (peer, seconds, peak memory, where and when).
pub type Quoted = (&'static str, f64, Option<&'static str>, &'static str);

/// simts figures measured on this machine's setup before R became unavailable (2026-12).
pub const QUOTED: [(&str, Quoted); 3] = [
    (
        "gmwm_1e6",
        (
            "simts `gmwm`",
            3.36,
            None,
            "quoted from 2026-12; simts is not installable here",
        ),
    ),
    (
        "gmwm_1e7",
        (
            "simts `gmwm`",
            17.3,
            Some("4.1 GB"),
            "quoted from 2026-12; simts is not installable here",
        ),
    ),
    (
        "robust_1e6",
        (
            "R `wv::wvar(robust = TRUE)`",
            9.7,
            None,
            "quoted from 2026-12; R is not installable here",
        ),
    ),
];

/// What `so`'s command is compared with.
#[derive(Debug, Clone)]
enum Peer {
    /// A Python script of benches/peers/ on the row's input.
    Python { name: String, script: PathBuf },
    /// The so-py hook: both sides timed inside one Python process ([`SO_PY_HOOK`]).
    InProcess { name: String },
    /// A quoted figure ([`QUOTED`]).
    Quoted(Quoted),
    /// Another `so` command on the same input (the ratio is then "× of it").
    So { name: String, args: Vec<String> },
    /// No peer: the figure stands against its goal alone.
    None,
}

/// One row of the table.
#[derive(Debug, Clone)]
struct Row {
    work: String,
    peer: Peer,
    /// `so`'s arguments, the input file last; empty for the so-py hook.
    so: Vec<String>,
    /// The input file (in the working directory) of the peer.
    input: String,
    goal: String,
}

/// One timed process: wall seconds, and peak resident memory (KB) and CPU seconds (user +
/// system, which the other builders' load moves far less than the wall time) when
/// /usr/bin/time is there.
#[derive(Debug, Clone, Copy)]
struct Timing {
    seconds: f64,
    peak_kb: Option<u64>,
    cpu: Option<f64>,
}

fn time_command(program: &Path, args: &[String], dir: &Path) -> Result<Timing> {
    let gnu_time = Path::new("/usr/bin/time");
    let report = dir.join("time.out");
    let mut command = if gnu_time.exists() {
        let mut c = Command::new(gnu_time);
        c.arg("-f")
            .arg("%M %U %S")
            .arg("-o")
            .arg(&report)
            .arg(program);
        c
    } else {
        Command::new(program)
    };
    let start = Instant::now();
    let output = command
        .args(args)
        .current_dir(dir)
        .output()
        .with_context(|| format!("running {}", program.display()))?;
    let seconds = start.elapsed().as_secs_f64();
    ensure!(
        output.status.success(),
        "{} {} failed: {}",
        program.display(),
        args.join(" "),
        String::from_utf8_lossy(&output.stderr)
    );
    let fields: Vec<f64> = gnu_time
        .exists()
        .then(|| std::fs::read_to_string(&report).ok())
        .flatten()
        .and_then(|t| {
            let last = t.trim().lines().last()?.to_string();
            last.split_whitespace().map(|v| v.parse().ok()).collect()
        })
        .unwrap_or_default();
    let (peak_kb, cpu) = match fields[..] {
        [kb, user, system] => (Some(kb as u64), Some(user + system)),
        _ => (None, None),
    };
    Ok(Timing {
        seconds,
        peak_kb,
        cpu,
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// 1-, 5- and 15-minute load averages.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|t| t.split_whitespace().take(3).collect::<Vec<_>>().join(" / "))
        .unwrap_or_else(|| "unknown".into())
}

/// The venv under target/ with numpy, scipy, allantools and maturin (created on first use),
/// the so-py package built into it (release) when the tree ships [`SO_PY_HOOK`].
fn python(root: &Path, target: &Path) -> Result<PathBuf> {
    let venv = target.join("peers-venv");
    let python = venv.join("bin/python");
    if !python.exists() {
        let ok = Command::new("python3")
            .args(["-m", "venv"])
            .arg(&venv)
            .status()
            .context("python3 -m venv")?
            .success();
        ensure!(ok, "python3 -m venv {} failed", venv.display());
    }
    let packages = ["numpy", "scipy", "allantools", "maturin>=1.9.4,<2"];
    let ok = Command::new(&python)
        .args(["-m", "pip", "install", "-q"])
        .args(packages)
        .status()
        .context("pip install")?
        .success();
    ensure!(ok, "pip install {} failed", packages.join(" "));
    if root.join(SO_PY_HOOK).exists() {
        let bin = venv.join("bin");
        let path = std::env::join_paths(
            std::iter::once(bin.clone()).chain(
                std::env::var_os("PATH")
                    .iter()
                    .flat_map(std::env::split_paths),
            ),
        )?;
        let ok = Command::new(bin.join("maturin"))
            .args(["develop", "--release", "--quiet", "--manifest-path"])
            .arg(root.join("crates/so-py/Cargo.toml"))
            .env("VIRTUAL_ENV", &venv)
            .env("PATH", &path)
            .status()
            .context("maturin develop")?
            .success();
        ensure!(ok, "maturin develop --release (crates/so-py) failed");
    }
    Ok(python)
}

/// `so simulate` into `dir/name` unless it is there already.
fn simulate(so: &Path, dir: &Path, name: &str, model: &str, n: &str, seed: u64) -> Result<()> {
    if dir.join(name).exists() {
        return Ok(());
    }
    let args: Vec<String> = [
        "simulate",
        "-q",
        "--model",
        model,
        "--n",
        n,
        "--seed",
        &seed.to_string(),
        "-o",
        name,
    ]
    .map(String::from)
    .to_vec();
    time_command(so, &args, dir).map(|_| ())
}

/// A CSV with one column per raw f64 file (header ch0, ch1, …), for `so analyze`.
fn columns_csv(dir: &Path, files: &[String], name: &str) -> Result<()> {
    if dir.join(name).exists() {
        return Ok(());
    }
    let columns: Vec<Vec<f64>> = files
        .iter()
        .map(|f| {
            let bytes = std::fs::read(dir.join(f))?;
            Ok(bytes
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                .collect())
        })
        .collect::<Result<_>>()?;
    let mut text = (0..columns.len())
        .map(|c| format!("ch{c}"))
        .collect::<Vec<_>>()
        .join(",");
    text.push('\n');
    for i in 0..columns[0].len() {
        let line: Vec<String> = columns.iter().map(|c| c[i].to_string()).collect();
        text.push_str(&line.join(","));
        text.push('\n');
    }
    std::fs::write(dir.join(name), text)?;
    Ok(())
}

fn quoted(key: &str) -> Peer {
    let (_, q) = QUOTED
        .iter()
        .find(|(k, _)| *k == key)
        .expect("a quoted figure");
    Peer::Quoted(*q)
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

/// The issue table's rows, their inputs simulated into `dir`. `full` adds the six-channel
/// 24 h record (about 1 GB of CSV).
fn rows(root: &Path, so: &Path, dir: &Path, full: bool) -> Result<Vec<Row>> {
    let model = "AR1(0.999,1e-4)+WN(1)";
    simulate(so, dir, "ar1wn_1e6.f64", model, "1e6", 1)?;
    simulate(so, dir, "ar1wn_1e7.f64", model, "1e7", 1)?;
    simulate(so, dir, "wnrw_1e7.f64", "WN(1)+RW(1e-4)", "1e7", 2)?;
    simulate(so, dir, "wnrw_1e8.f64", "WN(1)+RW(1e-4)", "1e8", 3)?;
    let imu = "WN(1e-6)+RW(1e-12)+GM(0.001,1e-9)";
    simulate(so, dir, "day_100hz.f64", imu, "8.64e6", 4)?;
    let six: Vec<String> = (0..6).map(|c| format!("imu{c}_1e6.f64")).collect();
    for (c, f) in six.iter().enumerate() {
        simulate(so, dir, f, imu, "1e6", 10 + c as u64)?;
    }
    columns_csv(dir, &six, "six_1e6.csv")?;
    let peers = root.join("benches/peers");
    let script = |name: &str, file: &str| Peer::Python {
        name: name.to_string(),
        script: peers.join(file),
    };
    let mut rows = vec![
        Row {
            work: "GMWM AR1+WN, N = 10⁶, `so fit --model AR1+WN`".into(),
            peer: quoted("gmwm_1e6"),
            so: strings(&["fit", "-q", "--model", "AR1+WN", "ar1wn_1e6.f64"]),
            input: "ar1wn_1e6.f64".into(),
            goal: "≥ 20×, ≤ 0.17 s".into(),
        },
        Row {
            work: "GMWM AR1+WN, N = 10⁷ (whole command, peak memory)".into(),
            peer: quoted("gmwm_1e7"),
            so: strings(&["fit", "-q", "--model", "AR1+WN", "ar1wn_1e7.f64"]),
            input: "ar1wn_1e7.f64".into(),
            goal: "≥ 20×, ≤ 0.9 s, < 300 MB".into(),
        },
        Row {
            work: "Haar WV, N = 10⁸, default J".into(),
            peer: Peer::So {
                name: "one `so stats` pass".into(),
                args: strings(&["stats", "-q", "wnrw_1e8.f64"]),
            },
            so: strings(&["wv", "-q", "wnrw_1e8.f64"]),
            input: "wnrw_1e8.f64".into(),
            goal: "≤ 3× of a pass".into(),
        },
        Row {
            work: "robust WV, N = 10⁶".into(),
            peer: quoted("robust_1e6"),
            so: strings(&["wv", "-q", "--robust", "ar1wn_1e6.f64"]),
            input: "ar1wn_1e6.f64".into(),
            goal: "≥ 50×, ≤ 0.19 s".into(),
        },
        // The peer's computation: the same estimator with R's intervals (the default η3
        // intervals need the robust ψ-series' lag sums, which R does not compute).
        Row {
            work: "robust WV, N = 10⁶, R's intervals (`--interval reference`)".into(),
            peer: quoted("robust_1e6"),
            so: strings(&[
                "wv",
                "-q",
                "--robust",
                "--interval",
                "reference",
                "ar1wn_1e6.f64",
            ]),
            input: "ar1wn_1e6.f64".into(),
            goal: "(like for like)".into(),
        },
        Row {
            work: "overlapping ADEV octave, N = 10⁷".into(),
            peer: script("allantools `oadev`", "oadev.py"),
            so: strings(&[
                "av",
                "-q",
                "--kind",
                "overlapping",
                "--taus",
                "octave",
                "wnrw_1e7.f64",
            ]),
            input: "wnrw_1e7.f64".into(),
            goal: "≥ 30×".into(),
        },
        Row {
            work: "Welch, N = 10⁷".into(),
            peer: script("scipy `signal.welch`", "welch.py"),
            so: strings(&["psd", "-q", "wnrw_1e7.f64"]),
            input: "wnrw_1e7.f64".into(),
            goal: "kept (31.6×)".into(),
        },
        Row {
            work: "`so analyze`, one channel of a 24 h 100 Hz record (8.64·10⁶)".into(),
            peer: Peer::None,
            so: strings(&[
                "analyze",
                "-q",
                "--fs",
                "100",
                "-o",
                "analyze_day",
                "day_100hz.f64",
            ]),
            input: "day_100hz.f64".into(),
            goal: "≤ 3 s, < 500 MB".into(),
        },
        Row {
            work: "`so analyze`, six channels × 10⁶".into(),
            peer: Peer::None,
            so: strings(&[
                "analyze",
                "-q",
                "--all-columns",
                "-o",
                "analyze_six",
                "six_1e6.csv",
            ]),
            input: "six_1e6.csv".into(),
            goal: "≤ 4 s".into(),
        },
    ];
    if root.join(SO_PY_HOOK).exists() {
        // After the ADEV row it is measured against.
        rows.insert(
            6,
            Row {
                work: "overlapping ADEV octave, N = 10⁷, in one Python process: \
                       `sensor_orientation.allantools.oadev`"
                    .into(),
                peer: Peer::InProcess {
                    name: "allantools `oadev`".into(),
                },
                so: Vec::new(),
                input: "wnrw_1e7.f64".into(),
                goal: "≥ 20×".into(),
            },
        );
    }
    if full {
        let day: Vec<String> = (0..6).map(|c| format!("imu{c}_day.f64")).collect();
        for (c, f) in day.iter().enumerate() {
            simulate(so, dir, f, imu, "8.64e6", 20 + c as u64)?;
        }
        columns_csv(dir, &day, "six_day.csv")?;
        rows.push(Row {
            work: "`so analyze`, six channels of a 24 h 100 Hz record".into(),
            peer: Peer::None,
            so: strings(&[
                "analyze",
                "-q",
                "--all-columns",
                "--fs",
                "100",
                "-o",
                "analyze_six_day",
                "six_day.csv",
            ]),
            input: "six_day.csv".into(),
            goal: "≤ 15 s, < 1 GB".into(),
        });
    }
    Ok(rows)
}

/// Medians of [`ROUNDS`] alternating rounds: (peer, so) per row.
fn measure(
    rows: &[Row],
    so: &Path,
    python: &Path,
    root: &Path,
    dir: &Path,
) -> Result<Vec<(Option<Timing>, Option<Timing>)>> {
    let mut samples: Vec<(Vec<Timing>, Vec<Timing>)> = vec![(Vec::new(), Vec::new()); rows.len()];
    for round in 0..ROUNDS {
        eprintln!("peers: round {} of {ROUNDS}", round + 1);
        for (row, (peer, ours)) in rows.iter().zip(samples.iter_mut()) {
            match &row.peer {
                Peer::Python { script, .. } => peer.push(time_command(
                    python,
                    &[script.display().to_string(), row.input.clone()],
                    dir,
                )?),
                Peer::So { args, .. } => peer.push(time_command(so, args, dir)?),
                Peer::InProcess { .. } => {
                    let first = if round % 2 == 0 { "allantools" } else { "ours" };
                    let (theirs, mine) = in_process(python, root, dir, &row.input, first)?;
                    peer.push(theirs);
                    ours.push(mine);
                    continue;
                }
                Peer::Quoted(_) | Peer::None => {}
            }
            ours.push(time_command(so, &row.so, dir)?);
        }
    }
    let summary = |v: &Vec<Timing>| {
        (!v.is_empty()).then(|| Timing {
            seconds: median(v.iter().map(|t| t.seconds).collect()),
            peak_kb: v.iter().filter_map(|t| t.peak_kb).max(),
            cpu: v
                .iter()
                .map(|t| t.cpu)
                .collect::<Option<Vec<f64>>>()
                .map(median),
        })
    };
    Ok(samples
        .iter()
        .map(|(p, o)| (summary(p), summary(o)))
        .collect())
}

/// One process of the so-py hook: the medians (allantools, sensor_orientation) in seconds
/// from its JSON line.
fn in_process(
    python: &Path,
    root: &Path,
    dir: &Path,
    input: &str,
    first: &str,
) -> Result<(Timing, Timing)> {
    let hook = root.join(SO_PY_HOOK);
    let output = Command::new(python)
        .arg(&hook)
        .args([
            "--input",
            input,
            "--rounds",
            HOOK_ROUNDS,
            "--start-with",
            first,
            "--json",
        ])
        .current_dir(dir)
        .output()
        .with_context(|| format!("running {}", hook.display()))?;
    ensure!(
        output.status.success(),
        "{} failed: {}",
        hook.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    let text = String::from_utf8_lossy(&output.stdout);
    let line = text.lines().last().unwrap_or_default();
    let summary: serde_json::Value =
        serde_json::from_str(line).with_context(|| format!("{SO_PY_HOOK} printed {line:?}"))?;
    let seconds = |key: &str| -> Result<Timing> {
        let seconds = summary[key]
            .as_f64()
            .with_context(|| format!("{SO_PY_HOOK}: no {key} in {line}"))?;
        Ok(Timing {
            seconds,
            peak_kb: None,
            cpu: None,
        })
    };
    Ok((seconds("allantools_s")?, seconds("sensor_orientation_s")?))
}

fn memory(kb: Option<u64>) -> String {
    kb.map_or(String::new(), |k| {
        if k >= 1 << 20 {
            format!(", {:.2} GB", k as f64 / (1u64 << 20) as f64)
        } else {
            format!(", {:.0} MB", k as f64 / 1024.0)
        }
    })
}

/// The section's Markdown.
fn section(
    rows: &[Row],
    figures: &[(Option<Timing>, Option<Timing>)],
    machine: &str,
    loads: (&str, &str),
    when: &str,
) -> String {
    let mut out = format!("{SECTION}\n\n");
    let _ = writeln!(
        out,
        "Generated by `cargo xtask bench --peers` (xtask/src/peers.rs, scripts in benches/peers/) \
         on {when}: whole commands, process start to exit, the release `so` binary and the \
         peers' Python scripts on the same raw f64 files (simulated by `so simulate`, in the page \
         cache); medians of {ROUNDS} rounds, each running a row's peer and then its `so` \
         command (the so-py row alone times both functions inside one Python process, \
         {HOOK_ROUNDS} alternating calls each, first calls included, the median of those per \
         round); peak memory the largest resident set of the rounds, CPU \
         the median user + system time. The machine's 2 cores are shared with other builds: \
         the ratios to the Python peers, measured side by side, compare; the absolute times \
         move with the load, and a quoted figure was measured at another load (its ratio is to \
         this run's wall time).\n"
    );
    let _ = writeln!(
        out,
        "Machine: {machine}. Load average (1 / 5 / 15 min): {} at the start, {} at the end.\n",
        loads.0, loads.1
    );
    let _ = writeln!(out, "| work | peer | `so` | ratio | goal |");
    let _ = writeln!(out, "|---|---|---|---|---|");
    for (row, (peer, ours)) in rows.iter().zip(figures) {
        let ours_text = ours.map_or("–".into(), |t| {
            let cpu = t.cpu.map_or(String::new(), |c| format!(" (CPU {c:.3} s)"));
            format!("{:.3} s{cpu}{}", t.seconds, memory(t.peak_kb))
        });
        let (peer_text, ratio) = match (&row.peer, peer, ours) {
            (Peer::Quoted((name, seconds, mem, note)), _, Some(o)) => (
                format!(
                    "{name}, {seconds} s{} ({note})",
                    mem.map_or(String::new(), |m| format!(", {m}"))
                ),
                format!("{:.1}×", seconds / o.seconds),
            ),
            (Peer::Python { name, .. }, Some(p), Some(o)) => (
                format!("{name}, {:.3} s{}", p.seconds, memory(p.peak_kb)),
                format!("{:.1}×", p.seconds / o.seconds),
            ),
            (Peer::InProcess { name }, Some(p), Some(o)) => (
                format!("{name} in the same process, {:.3} s", p.seconds),
                format!("{:.1}×", p.seconds / o.seconds),
            ),
            (Peer::So { name, .. }, Some(p), Some(o)) => (
                format!("{name}, {:.3} s", p.seconds),
                format!("{:.2}× of it", o.seconds / p.seconds),
            ),
            _ => ("(no peer)".into(), "–".into()),
        };
        let _ = writeln!(
            out,
            "| {} | {peer_text} | {ours_text} | {ratio} | {} |",
            row.work, row.goal
        );
    }
    out
}

/// `text` (docs/benchmarks.md) with its peers' section replaced by `new_section`, or the
/// section appended.
pub fn replace_section(text: &str, new_section: &str) -> String {
    let head = match text.find(SECTION) {
        Some(i) => &text[..i],
        None => text,
    };
    format!("{}\n\n{new_section}", head.trim_end())
}

/// The peers' section of `old` (docs/benchmarks.md before `cargo xtask bench` rewrites it)
/// appended to the freshly generated criterion part `new`.
pub fn keep_section(old: &str, new: &str) -> String {
    match old.find(SECTION) {
        Some(i) => replace_section(new, &old[i..]),
        None => new.to_string(),
    }
}

/// Runs the comparison and writes its section into docs/benchmarks.md.
///
/// # Errors
/// A failing build, venv, pip install, simulation or timed command.
pub fn run(root: &Path, target: &Path, cargo: &str, machine: &str, full: bool) -> Result<()> {
    let built = Command::new(cargo)
        .args(["build", "--release", "-p", "so-cli"])
        .current_dir(root)
        .status()
        .context("cargo build")?
        .success();
    ensure!(built, "cargo build --release -p so-cli failed");
    let so = target.join("release/so");
    let python = python(root, target)?;
    let dir = target.join("peers");
    std::fs::create_dir_all(&dir)?;
    let rows = rows(root, &so, &dir, full)?;
    let start_load = load_average();
    let figures = measure(&rows, &so, &python, root, &dir)?;
    let end_load = load_average();
    let when = Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "an unknown date".into());
    let text = section(&rows, &figures, machine, (&start_load, &end_load), &when);
    let path = root.join("docs/benchmarks.md");
    let old = std::fs::read_to_string(&path).unwrap_or_else(|_| "# Benchmarks\n".into());
    std::fs::write(&path, replace_section(&old, &text))?;
    eprintln!("wrote the peers' section of {}", path.display());
    print!("{text}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_parts_of_the_page_survive_each_writer() {
        let criterion = "# Benchmarks\n\n| a | b |\n";
        let peers = format!("{SECTION}\n\n| x | y |\n");
        let page = replace_section(criterion, &peers);
        assert!(page.starts_with(criterion.trim_end()) && page.ends_with(&peers));
        // `cargo xtask bench` rewrites the criterion part and keeps the peers'.
        let fresh = "# Benchmarks\n\n| a | c |\n";
        let kept = keep_section(&page, fresh);
        assert!(kept.contains("| a | c |") && !kept.contains("| a | b |"));
        assert!(kept.ends_with(&peers));
        // A second peers run replaces its section only.
        let again = replace_section(&kept, &format!("{SECTION}\n\n| x | z |\n"));
        assert!(again.contains("| a | c |") && again.contains("| x | z |"));
        assert!(!again.contains("| x | y |"));
        assert_eq!(keep_section(fresh, fresh), fresh);
    }

    #[test]
    fn quoted_figures_carry_their_date() {
        for (_, (_, seconds, _, note)) in QUOTED {
            assert!(seconds > 0.0 && note.contains("2026-12"));
        }
    }
}

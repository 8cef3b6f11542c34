//! End-to-end checks of the `so` binary: the input layer, the error/exit conventions of docs/cli.md,
//! and the acceptance examples of the command-line contract (docs/cli.md).

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use support::{assert_bad_input, json, ok, scratch_path, so, so_with_stdin};

fn scratch(name: &str) -> PathBuf {
    scratch_path("cli", name)
}

fn write(name: &str, contents: &[u8]) -> String {
    let path = scratch(name);
    std::fs::write(&path, contents).unwrap();
    path.to_string_lossy().into_owned()
}

fn f64_bytes(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

#[test]
fn simulate_writes_reproducible_raw_bytes() {
    let a = scratch("sim_a.f64");
    let b = scratch("sim_b.f64");
    for path in [&a, &b] {
        let out = so(&[
            "simulate",
            "--model",
            "WN(1)+RW(1e-4)",
            "--n",
            "100000",
            "--seed",
            "7",
            "-o",
            path.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let bytes = std::fs::read(&a).unwrap();
    assert_eq!(bytes.len(), 800_000);
    assert_eq!(bytes, std::fs::read(&b).unwrap());
}

#[test]
fn stats_of_a_file_equals_stats_through_stdin() {
    let values: Vec<f64> = (0..5000)
        .map(|i| 1e6 + ((i * 7919) % 1000) as f64 * 1e-3)
        .collect();
    let path = write("stats.f64", &f64_bytes(&values));
    let from_file = json(&so(&["stats", &path, "--json", "--fs", "100"]));
    let from_stdin = json(&so_with_stdin(
        &["stats", "-", "--format", "f64", "--json", "--fs", "100"],
        Some(&f64_bytes(&values)),
    ));
    assert_eq!(from_file, from_stdin);
    assert_eq!(from_file["n"], 5000);
    assert_eq!(from_file["duration_s"], 50.0);
    let mean = values.iter().sum::<f64>() / 5000.0;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 4999.0;
    assert!((from_file["mean"].as_f64().unwrap() - mean).abs() < 1e-9);
    assert!((from_file["std"].as_f64().unwrap() / var.sqrt() - 1.0).abs() < 1e-9);
    for key in ["min", "max", "fs", "warnings"] {
        assert!(from_file.get(key).is_some(), "{key}");
    }
}

#[test]
fn a_large_raw_file_is_read_in_place_with_the_streamed_estimate() {
    // 2^18 + 1000 samples (the in-place threshold of `so wv`): white noise plus a random walk
    // on an offset of 1e3. Through stdin the same bytes go through the streaming
    // accumulator; the two engines sum in different orders, so they agree to rounding (the
    // engines' documented agreement, asserted at 1e-12 in so-wavelet), not bit for bit.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut walk = 1e3;
    let values: Vec<f64> = (0..(1 << 18) + 1000)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            walk += 1e-2 * u;
            walk + u
        })
        .collect();
    let bytes = f64_bytes(&values);
    let path = write("in_place.f64", &bytes);
    let args = ["--json", "--fs", "10"];
    let from_file = json(&so(&[&["wv", path.as_str()], &args[..]].concat()));
    let from_stdin = json(&so_with_stdin(
        &[&["wv", "-", "--format", "f64"], &args[..]].concat(),
        Some(&bytes),
    ));
    for key in ["n", "fs", "alpha", "robust", "warnings"] {
        assert_eq!(from_file[key], from_stdin[key], "{key}");
    }
    let (a, b) = (
        from_file["scales"].as_array().unwrap(),
        from_stdin["scales"].as_array().unwrap(),
    );
    assert_eq!(a.len(), 17);
    assert_eq!(a.len(), b.len());
    for (a, b) in a.iter().zip(b) {
        for key in ["j", "m", "width", "tau", "coefficients"] {
            assert_eq!(a[key], b[key], "{key}");
        }
        for key in ["wv", "ci_low", "ci_high"] {
            let (x, y) = (a[key].as_f64().unwrap(), b[key].as_f64().unwrap());
            assert!(
                (x / y - 1.0).abs() < 1e-12,
                "j {}: {key} {x} vs {y}",
                a["j"]
            );
        }
    }
    // What the estimator refuses is reported as on the streamed path.
    assert_bad_input(&so(&["wv", &path, "--levels", "19"]), "at most 18");
    let mut spiked = values.clone();
    spiked[200_000] = f64::NAN;
    let spiked = write("in_place_nan.f64", &f64_bytes(&spiked));
    assert_bad_input(&so(&["wv", &spiked]), "200000");
}

#[test]
fn discretize_matches_the_closed_forms() {
    let out = json(&so(&[
        "discretize",
        "--model",
        "GM(0.01,2e-3)+RW(1e-6)",
        "--dt",
        "0.01",
        "--json",
    ]));
    assert_eq!(out["states"], serde_json::json!(["GM[0]", "RW[1]"]));
    let phi = out["phi"][0][0].as_f64().unwrap();
    let q = out["q"][0][0].as_f64().unwrap();
    let e = (-1e-4f64).exp();
    assert!((phi / e - 1.0).abs() < 1e-12);
    assert!((q / (-2e-3 * (-2e-4f64).exp_m1()) - 1.0).abs() < 1e-12);
    assert_eq!(out["q"][1][1].as_f64().unwrap(), 1e-6);
    assert_eq!(out["phi"][1][1].as_f64().unwrap(), 1.0);
}

#[test]
fn text_input_with_header_time_column_and_column_choice() {
    let mut csv = String::from("# a comment\ntime,gyro_x,gyro_y\n");
    for i in 0..200 {
        csv.push_str(&format!(
            "{:.2},{},{}\n",
            i as f64 * 0.01,
            i % 7,
            2 * (i % 5)
        ));
    }
    let path = write("imu.csv", csv.as_bytes());
    let out = json(&so(&[
        "stats",
        &path,
        "--time-column",
        "time",
        "--column",
        "gyro_y",
        "--json",
    ]));
    assert!((out["fs"].as_f64().unwrap() - 100.0).abs() < 1e-9);
    assert_eq!(out["n"], 200);
    assert_eq!(out["max"], 8.0);
    // Default column: the first numeric one that is not the time column.
    let out = json(&so(&["stats", &path, "--time-column", "0", "--json"]));
    assert_eq!(out["max"], 6.0);
    // Several channels.
    let out = json(&so(&[
        "stats",
        &path,
        "--time-column",
        "time",
        "--all-columns",
        "--json",
    ]));
    assert_eq!(out["channels"]["gyro_x"]["max"], 6.0);
    assert_eq!(out["channels"]["gyro_y"]["max"], 8.0);
    // Whitespace-separated without header, through stdin, with a unit scale.
    let out = json(&so_with_stdin(
        &["stats", "-", "--column", "1", "--unit-scale", "2", "--json"],
        Some(b"0 1\n1 2\n2 3\n"),
    ));
    assert_eq!(out["max"], 6.0);
}

#[test]
fn gaps_are_errors_unless_allowed() {
    let csv = "t;x\n0;1\n1;2\n2;3\n4;4\n5;5\n";
    let path = write("gaps.csv", csv.as_bytes());
    assert_bad_input(&so(&["stats", &path, "--time-column", "t"]), "line 5");
    let out = json(&so(&[
        "stats",
        &path,
        "--time-column",
        "t",
        "--allow-gaps",
        "--json",
    ]));
    assert_eq!(out["n"], 5);
    assert!(out["warnings"][0].as_str().unwrap().contains("line 5"));
    let backwards = write("backwards.csv", b"t,x\n0,1\n1,2\n0.5,3\n");
    assert_bad_input(
        &so(&["stats", &backwards, "--time-column", "t"]),
        "does not increase",
    );
}

#[test]
fn every_bad_input_is_rejected_with_status_2() {
    assert_bad_input(&so(&["stats", "/nonexistent/x.f64"]), "cannot open");
    let empty = write("empty.f64", b"");
    assert_bad_input(&so(&["stats", &empty]), "no samples");
    let single = write("single.f64", &f64_bytes(&[1.0]));
    assert_bad_input(&so(&["stats", &single]), "single sample");
    let nan = write("nan.f64", &f64_bytes(&[1.0, f64::NAN, 2.0]));
    assert_bad_input(&so(&["stats", &nan]), "sample 1");
    let inf = write("inf.csv", b"x\n1\ninf\n");
    assert_bad_input(&so(&["stats", &inf]), "sample 1");
    let cell = write("cell.csv", b"x,y\n1,2\n3,abc\n");
    assert_bad_input(
        &so(&["stats", &cell, "--column", "y"]),
        "`abc` is not a number",
    );
    let truncated = write("trunc.f64", &[0u8; 20]);
    assert_bad_input(&so(&["stats", &truncated]), "truncated");
    assert_bad_input(
        &so_with_stdin(&["stats", "-", "--format", "f64"], Some(&[0u8; 20])),
        "truncated",
    );
    assert_bad_input(&so_with_stdin(&["stats", "-"], Some(b"")), "no samples");
    let columns = write("cols.csv", b"a,b\n1,2\n3,4\n");
    assert_bad_input(
        &so(&["stats", &columns, "--column", "c"]),
        "unknown column `c`",
    );
    assert_bad_input(
        &so(&["stats", &columns, "--column", "7"]),
        "unknown column `7`",
    );
    let short_row = write("short.csv", b"a,b\n1,2\n3\n");
    assert_bad_input(
        &so(&["stats", &short_row, "--column", "b"]),
        "column 1 is missing",
    );
    let unknown = write("data.xyz", b"1\n2\n");
    assert_bad_input(&so(&["stats", &unknown]), "--format");
    assert_bad_input(&so(&["stats", &columns, "--fs=-3"]), "sample rate");
    assert_bad_input(
        &so(&["stats", &columns, "--unit-scale", "0"]),
        "--unit-scale",
    );
    assert_bad_input(
        &so(&["simulate", "--model", "WN(1)+FOO(2)", "--n", "10"]),
        "FOO(2)",
    );
    assert_bad_input(
        &so(&["simulate", "--model", "GM(-1,1)", "--n", "10"]),
        "beta",
    );
    assert_bad_input(
        &so(&["discretize", "--model", "WN", "--dt", "1"]),
        "no values",
    );
    assert_bad_input(
        &so(&["discretize", "--model", "WN(1)", "--dt", "0"]),
        "--dt",
    );
    // clap's own usage errors keep status 2 and the `error:` prefix.
    let out = so(&["stats"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).starts_with("error:"));
}

#[test]
fn simulate_streams_csv_and_f32_to_stdout() {
    let out = so(&["simulate", "--model", "WN(1)", "--n", "5", "--seed", "1"]);
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "x");
    assert_eq!(lines.len(), 6);
    let out = so(&[
        "simulate", "--model", "WN(1)", "--n", "1e3", "--format", "f32", "-o", "-",
    ]);
    assert_eq!(out.stdout.len(), 4000);
    // A closed pipe downstream is not an error.
    let mut child = Command::new(env!("CARGO_BIN_EXE_so"))
        .args([
            "simulate", "--model", "WN(1)", "--n", "10000000", "--format", "f64",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0));
}

#[test]
fn demo_runs_the_whole_pipeline() {
    let dir = scratch("demo-report");
    let out = json(&so(&[
        "demo",
        "--json",
        "--hours",
        "0.25",
        "-o",
        dir.to_str().unwrap(),
    ]));
    assert_eq!(out["n"], 90000);
    assert_eq!(out["fs"], 100.0);
    assert!(out["analysis"]["channels"]["gyro"]["best"]["model"].is_string());
    for file in [
        "report.md",
        "summary.json",
        "imu.yaml",
        "gyro_wv.svg",
        "gyro_av.svg",
    ] {
        assert!(dir.join(file).exists(), "{file}");
    }
    assert_bad_input(&so(&["demo", "--hours", "0"]), "--hours");
}

fn simulated(name: &str, model: &str, n: &str) -> String {
    let path = scratch(name);
    let out = so(&[
        "simulate",
        "--model",
        model,
        "--n",
        n,
        "--seed",
        "3",
        "-o",
        path.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    path.to_string_lossy().into_owned()
}

#[test]
fn analysis_commands_print_the_cli_md_keys() {
    let path = simulated("analysis.f64", "WN(1)+AR1(0.9,1)", "4096");
    let ac = json(&so(&[
        "ac",
        &path,
        "--max-lag",
        "5",
        "--scale",
        "coeff",
        "--json",
    ]));
    assert_eq!(ac["ac"][0], 1.0);
    assert_eq!(ac["lags"].as_array().unwrap().len(), 6);
    assert!(ac.get("tau").is_some() && ac["scale"] == "coeff");
    let psd = json(&so(&[
        "psd",
        &path,
        "--nperseg",
        "64",
        "--fs",
        "10",
        "--json",
    ]));
    assert_eq!(psd["freq"].as_array().unwrap().len(), 33);
    assert_eq!(psd["freq"][32], 5.0);
    assert_eq!(psd["method"], "welch");
    let wv = json(&so(&["wv", &path, "--json"]));
    let scales = wv["scales"].as_array().unwrap();
    assert_eq!(scales.len(), 11);
    assert_eq!(scales[2]["m"], 4);
    assert_eq!(scales[2]["width"], 8);
    // The streamed (raw file) and in-memory (text) paths agree.
    let text: String = std::iter::once("x".to_string())
        .chain(
            std::fs::read(&path)
                .unwrap()
                .chunks_exact(8)
                .map(|b| f64::from_le_bytes(b.try_into().unwrap()).to_string()),
        )
        .collect::<Vec<_>>()
        .join("\n");
    let text_path = write("analysis.csv", text.as_bytes());
    let from_text = json(&so(&["wv", &text_path, "--json"]));
    for (a, b) in scales.iter().zip(from_text["scales"].as_array().unwrap()) {
        let (a, b) = (a["wv"].as_f64().unwrap(), b["wv"].as_f64().unwrap());
        assert!((a / b - 1.0).abs() < 1e-12, "{a} vs {b}");
    }
    let av = json(&so(&["av", &path, "--json"]));
    let p = &av["points"][0];
    for key in ["m", "tau", "avar", "adev", "edf", "ci_low", "ci_high"] {
        assert!(p.get(key).is_some(), "{key}");
    }
    // AV(m_j) = 2·WV_j for the overlapping estimator (docs/theory.md §0.3).
    let av1 = av["points"][1]["avar"].as_f64().unwrap();
    let wv2 = scales[1]["wv"].as_f64().unwrap();
    assert!((av1 / (2.0 * wv2) - 1.0).abs() < 1e-9);
    assert_bad_input(&so(&["av", &path, "--kind", "fancy"]), "fancy");
    assert_bad_input(
        &so(&["wv", &path, "--robust", "--efficiency", "1.2"]),
        "efficiency",
    );
    assert_bad_input(&so(&["psd", &path, "--noverlap", "300"]), "noverlap");
    assert_bad_input(&so(&["ac", &path, "--max-lag", "4096"]), "max lag");
}

#[test]
fn tilt_demo_reproduces_the_reference_table() {
    let figure = scratch("tilt.svg");
    let out = json(&so(&[
        "demo",
        "tilt",
        "--json",
        "--plot",
        figure.to_str().unwrap(),
    ]));
    let svg = std::fs::read_to_string(&figure).unwrap();
    for text in [
        "±3σ of the filter",
        "truth − estimate δp [m]",
        "truth − estimate ψ [rad]",
        "time [s]",
    ] {
        assert!(svg.contains(text), "{text} not in the tilt figure");
    }
    let prior = out["aided"]["sigma_prior"].as_array().unwrap();
    // docs/theory.md §8.5: σ_δp before a fix 3.0309 m (1 %).
    assert!((prior[0].as_f64().unwrap() / 3.0309 - 1.0).abs() < 0.01);
    assert!((out["unaided"]["max_dv"].as_f64().unwrap() / 7.9043 - 1.0).abs() < 1e-4);
    let models = out["models"].as_array().unwrap();
    assert_eq!(models[0]["consistent"], true);
    assert_eq!(models[1]["consistent"], false);
    // The filter built from GMWM fits of simulated 48-h static records is consistent too
    // (the course's point: the identified model works where white noise alone does not).
    assert!(models[2]["model"].as_str().unwrap().starts_with("GMWM fit"));
    assert_eq!(models[2]["consistent"], true, "{}", models[2]);
}

#[test]
fn fit_and_select_identify_the_simulated_model() {
    let path = simulated("gmwm.f64", "WN(1)+RW(1e-4)+GM(0.05,0.5)", "100000");
    let fit = json(&so(&[
        "fit", &path, "--fs", "10", "--model", "WN+RW+GM", "--kalibr", "--json",
    ]));
    assert_eq!(fit["converged"], true);
    let wn = &fit["components"][0]["params"]["sigma2"];
    // The 95 % sandwich interval should hold the true σ² = 1 (a fixed seed; ~1 in 20 chance of a
    // miss under the theory, checked once for this seed).
    assert!(
        wn["ci_low"].as_f64().unwrap() < 1.0 && 1.0 < wn["ci_high"].as_f64().unwrap(),
        "{wn}"
    );
    assert!(fit["j_test"]["df"].as_u64().unwrap() > 0);
    assert!(fit["kalibr"]["noise_density"].as_f64().unwrap() > 0.0);
    for key in ["model", "objective", "wic", "iterations"] {
        assert!(fit.get(key).is_some(), "{key}");
    }
    let select = json(&so(&[
        "select",
        &path,
        "--fs",
        "10",
        "--candidates",
        "WN+RW;WN+GM;WN+RW+GM",
        "--json",
    ]));
    assert_eq!(select["ranking"][0]["model"], "WN+RW+GM");
    assert_eq!(select["ranking"].as_array().unwrap().len(), 3);
    assert!(select["best"]["components"].is_array());
    assert_bad_input(&so(&["fit", &path, "--model", "WN+RC"]), "RC");
    assert_bad_input(&so(&["fit", &path, "--model", "WN+XYZ"]), "XYZ");
    assert_bad_input(&so(&["select", &path]), "--candidates");
}

#[test]
fn select_replaces_a_gauss_markov_in_its_white_noise_limit_by_its_equivalent() {
    // On this record (seed 3) RW+2*GM fits one GM with a correlation time far below a
    // sample: a white noise in disguise. The ranking lists the equivalent RW+GM+WN (the true
    // structure) instead, with RW+2*GM as the candidate it stands for, and the best fit is
    // that first row, with the row's own WIC.
    let path = simulated("degenerate.f64", "WN(1)+RW(1e-6)+GM(0.01,1e-3)", "200000");
    let select = json(&so(&[
        "select",
        &path,
        "--fs",
        "100",
        "--candidates",
        "RW+2*GM;WN+RW",
        "--json",
    ]));
    let first = &select["ranking"][0];
    assert_eq!(first["model"], "RW+GM+WN", "{select}");
    assert_eq!(first["equivalent"][0]["model"], "RW+2*GM", "{select}");
    let step = first["equivalent"][0]["steps"][0].as_str().unwrap();
    assert!(
        step.contains("not identified") && step.contains("WN("),
        "{step}"
    );
    let best: Vec<&str> = select["best"]["components"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(best, ["RW", "GM", "WN"]);
    assert_eq!(select["best"]["selection"]["wic"], first["wic"]);
    assert_eq!(select["best"]["selection"]["objective"], first["objective"]);
}

/// The number printed after `key ` in `line` (e.g. "WIC 21.5").
fn first_number(line: &str, key: &str) -> f64 {
    let start = line.find(&format!("{key} ")).unwrap() + key.len() + 1;
    line[start..]
        .split([',', ')', ' '])
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// The numbers of a Markdown table row `| a | b | … |` (split on `|`, `[`, `]`, `,`, `..` and
/// spaces; words dropped).
fn row_numbers(line: &str) -> Vec<f64> {
    line.replace("..", " ")
        .split(['|', '[', ']', ',', ' '])
        .filter_map(|word| word.parse::<f64>().ok())
        .collect()
}

/// Printed with 6 significant digits (`output::number`): equal to 5e-6 relative.
fn assert_printed(printed: f64, value: &serde_json::Value, what: &str) {
    let value = value
        .as_f64()
        .unwrap_or_else(|| panic!("{what}: {value} is not a number"));
    assert!(
        (printed - value).abs() <= 5e-6 * value.abs(),
        "{what}: report.md {printed} vs --json {value}"
    );
}

#[test]
fn every_number_of_the_analysis_report_equals_the_commands_json() {
    let path = simulated("report.f64", "WN(1)+RW(1e-4)+GM(0.05,0.5)", "50000");
    let dir = scratch("report-vs-json");
    let max = "WN+RW+GM";
    let run = so(&[
        "analyze",
        &path,
        "--fs",
        "10",
        "--max-model",
        max,
        "-q",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let identify = json(&so(&["identify", &path, "--fs", "10", "--json"]));
    let select = json(&so(&[
        "select",
        &path,
        "--fs",
        "10",
        "--max-model",
        max,
        "--json",
    ]));
    let lines: Vec<&str> = report.lines().collect();
    let section = |title: &str| -> Vec<&str> {
        let start = lines.iter().position(|l| l.starts_with(title)).unwrap();
        lines[start + 1..]
            .iter()
            .skip_while(|l| !l.starts_with('|'))
            .skip(2)
            .take_while(|l| l.starts_with('|'))
            .copied()
            .collect()
    };
    let mut checked = 0;
    // IEEE read-out: value, interval, τ range of every term read out.
    for row in section("### IEEE") {
        let term = row.split('|').nth(1).unwrap().trim();
        let numbers = row_numbers(row);
        if identify[term].is_null() {
            assert!(numbers.is_empty(), "{row}");
            continue;
        }
        let t = &identify[term];
        let expected = [
            &t["value"],
            &t["ci_low"],
            &t["ci_high"],
            &t["tau_range"][0],
            &t["tau_range"][1],
        ];
        assert_eq!(numbers.len(), expected.len(), "{row}");
        for (p, v) in numbers.iter().zip(expected) {
            assert_printed(*p, v, row);
            checked += 1;
        }
    }
    // WIC ranking, in order.
    for (k, row) in section("### WIC ranking").iter().enumerate() {
        let r = &select["ranking"][k];
        assert!(
            row.contains(&format!("`{}`", r["model"].as_str().unwrap())),
            "{row}"
        );
        let numbers = row_numbers(row);
        assert_eq!(numbers[0], (k + 1) as f64);
        assert_printed(numbers[1], &r["wic"], row);
        assert_printed(numbers[2], &r["objective"], row);
        checked += 2;
    }
    // The best fit: every parameter and derived quantity with its interval, and the J-test.
    let best = &select["best"];
    let heading = lines.iter().find(|l| l.starts_with("### Best")).unwrap();
    let structure: String = best["components"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect::<Vec<_>>()
        .join("+");
    assert!(heading.contains(&structure), "{heading} / {structure}");
    assert_printed(
        first_number(heading, "WIC"),
        &best["selection"]["wic"],
        heading,
    );
    for row in section("### Best") {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        if cells[1] == "model" {
            assert_eq!(
                cells[3],
                format!("`{}`", best["model"].as_str().unwrap()),
                "{row}"
            );
            continue;
        }
        let (component, name) = (cells[1], cells[2]);
        let index: usize = component[component.find('[').unwrap() + 1..component.len() - 1]
            .parse()
            .unwrap();
        let c = &best["components"][index];
        assert!(component.starts_with(c["name"].as_str().unwrap()), "{row}");
        let p = if c["params"][name].is_object() {
            &c["params"][name]
        } else {
            &c["derived"][name]
        };
        let numbers = row_numbers(&cells[3..].join("|"));
        for (printed, key) in numbers.iter().zip(["value", "ci_low", "ci_high"]) {
            assert_printed(*printed, &p[key], row);
            checked += 1;
        }
    }
    let j_line = lines.iter().find(|l| l.starts_with("J-test:")).unwrap();
    let j: Vec<f64> = j_line
        .split([' ', ',', ';', '('])
        .filter_map(|w| w.parse().ok())
        .collect();
    assert_printed(j[0], &best["j_test"]["stat"], j_line);
    assert_eq!(j[1], best["j_test"]["df"].as_f64().unwrap());
    assert_printed(j[2], &best["j_test"]["p_value"], j_line);
    assert_eq!(j[3], best["iterations"].as_f64().unwrap());
    assert!(checked > 30, "only {checked} numbers compared");
}

/// A CSV of simulated channels (each `so simulate` of its model, seed 3), with a `time`
/// column k·`dt` first when `dt` is given.
fn simulated_csv(name: &str, channels: &[(&str, &str)], n: &str, dt: Option<f64>) -> PathBuf {
    let columns: Vec<Vec<f64>> = channels
        .iter()
        .map(|(channel, model)| {
            let raw = simulated(&format!("{name}_{channel}.f64"), model, n);
            so_testdata::read_f64(Path::new(&raw))
        })
        .collect();
    let names: Vec<&str> = channels.iter().map(|(c, _)| *c).collect();
    let mut csv = format!(
        "{}{}\n",
        if dt.is_some() { "time," } else { "" },
        names.join(",")
    );
    for k in 0..columns[0].len() {
        let mut row: Vec<String> = dt
            .map(|dt| (k as f64 * dt).to_string())
            .into_iter()
            .collect();
        row.extend(columns.iter().map(|c| c[k].to_string()));
        csv.push_str(&row.join(","));
        csv.push('\n');
    }
    let path = scratch(&format!("{name}.csv"));
    std::fs::write(&path, csv).unwrap();
    path
}

#[test]
fn imu_yaml_has_the_four_kalibr_keys_in_si_and_the_nominal_rate() {
    // A gyro in deg/s and an accelerometer in g, time stamps at 100 Hz (the inferred rate is
    // 100 only to rounding): the yaml has all four keys, converted by --units, and
    // update_rate 100. The accelerometer has no random walk: its key is the stated bound.
    let path = simulated_csv(
        "kalibr",
        &[("gyro_x", "WN(1e-4)+RW(1e-10)"), ("accel_x", "WN(1e-6)")],
        "40000",
        Some(0.01),
    );
    let dir = scratch("kalibr-report");
    let run = so(&[
        "analyze",
        path.to_str().unwrap(),
        "--time-column",
        "time",
        "--all-columns",
        "--max-model",
        "WN+RW",
        "--units",
        "gyro=deg/s,accel=g",
        "-q",
        "-o",
        dir.to_str().unwrap(),
    ]);
    ok(&run);
    let yaml = std::fs::read_to_string(dir.join("imu.yaml")).unwrap();
    let value = |key: &str| -> f64 {
        let line = yaml
            .lines()
            .find(|l| l.starts_with(key))
            .unwrap_or_else(|| panic!("{key}: {yaml}"));
        line[key.len() + 1..].trim().parse().unwrap()
    };
    // N = sqrt(σ²Δt) in SI: sqrt(1e-4 · 0.01) deg/s/√Hz = 1e-3 · π/180 rad/s/√Hz (the fit's
    // σ² has a relative se of about sqrt(2/N) = 0.7 %: 5 % is 7 se).
    let deg = std::f64::consts::PI / 180.0;
    assert!(
        (value("gyroscope_noise_density:") / (1e-3 * deg) - 1.0).abs() < 0.05,
        "{yaml}"
    );
    assert!(
        (value("accelerometer_noise_density:") / (1e-4 * 9.806_65) - 1.0).abs() < 0.05,
        "{yaml}"
    );
    assert!(value("gyroscope_random_walk:") > 0.0 && value("accelerometer_random_walk:") > 0.0);
    assert!(
        yaml.contains("accel_x") && yaml.contains("upper bound"),
        "{yaml}"
    );
    assert!(yaml.contains("update_rate: 100\n"), "{yaml}");
    assert!(yaml.contains("# Units: SI"), "{yaml}");
    assert_bad_input(
        &so(&[
            "analyze",
            path.to_str().unwrap(),
            "--all-columns",
            "--units",
            "accel=deg/s",
            "-o",
            dir.to_str().unwrap(),
        ]),
        "deg/s",
    );
}

#[test]
fn analyze_writes_the_same_bytes_whatever_the_thread_count() {
    // The selection fits candidates in parallel; each fit is seeded and the ranking's order
    // does not depend on completion order, so one and two threads give the same files.
    let path = simulated("threads.f64", "WN(1)+RW(1e-5)+GM(0.02,0.5)", "60000");
    let dir = scratch("threads-report");
    let run = |threads: &str| -> (Vec<u8>, Vec<u8>, Vec<u8>) {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_so"))
            .args([
                "analyze",
                &path,
                "--fs",
                "10",
                "-q",
                "-o",
                dir.to_str().unwrap(),
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        ok(&out);
        let read = |f: &str| std::fs::read(dir.join(f)).unwrap();
        (read("report.md"), read("summary.json"), read("imu.yaml"))
    };
    let one = run("1");
    let two = run("2");
    assert!(
        one == two,
        "report.md, summary.json or imu.yaml differ between 1 and 2 threads"
    );
}

#[test]
fn fit_flags_a_component_the_record_does_not_identify() {
    // A quantization noise fitted beside the white noise of a WN+RW record: its removal
    // changes the WV by less than the fit's band; the text and JSON say so.
    let path = simulated("flag.f64", "WN(1)+RW(1e-4)", "32768");
    let fit = json(&so(&["fit", &path, "--model", "QN+WN+RW", "--json"]));
    let flag = &fit["components"][0]["not_identified"];
    assert_eq!(flag["equivalent_to"], "its absence", "{fit}");
    assert!(flag["ratio"].as_f64().unwrap() < 1.0);
    assert!(fit["components"][1]["not_identified"].is_null(), "{fit}");
    assert!(
        fit["warnings"]
            .to_string()
            .contains("not identified by this record"),
        "{fit}"
    );
}

#[test]
fn analyze_reports_a_channel_without_a_noise_density_instead_of_failing() {
    // A temperature-like random walk beside a gyro: its model has no white part and the IEEE
    // read-out sees no N. The analysis still runs, the channel's yaml comment says why its
    // density is null, and the gyro keys are written.
    let path = simulated_csv(
        "nodensity",
        &[("gyro_x", "WN(1e-4)"), ("temp", "RW(1e-4)")],
        "20000",
        None,
    );
    let dir = scratch("nodensity-report");
    ok(&so(&[
        "analyze",
        path.to_str().unwrap(),
        "--all-columns",
        "--fs",
        "100",
        "--max-model",
        "WN+RW+GM",
        "-q",
        "-o",
        dir.to_str().unwrap(),
    ]));
    let yaml = std::fs::read_to_string(dir.join("imu.yaml")).unwrap();
    assert!(yaml.contains("# temp: noise_density null"), "{yaml}");
    assert!(yaml.contains("no noise density"), "{yaml}");
    assert!(yaml.contains("gyroscope_noise_density: "), "{yaml}");
    assert!(!yaml.contains("gyroscope_noise_density: null"), "{yaml}");
}

#[test]
fn analyze_adds_a_resonator_to_the_default_largest_model_for_a_spectral_line_only() {
    // "line": a resonance at 1.99 Hz of 10 (AR(2), r = 0.968, cos ω = φ₁/(2r)) carrying about
    // 30 % of the variance; "plain": WN+RW, no line (the check's family-wise false alarm is 1 %).
    let path = simulated_csv(
        "resonance",
        &[
            ("line", "WN(1)+AR(0.606,-0.937,0.05)"),
            ("plain", "WN(1)+RW(1e-6)"),
        ],
        "16384",
        None,
    );
    let dir = scratch("resonance-report");
    let run = so(&[
        "analyze",
        path.to_str().unwrap(),
        "--all-columns",
        "--fs",
        "10",
        "-q",
        "--json",
        "-o",
        dir.to_str().unwrap(),
    ]);
    ok(&run);
    let summary_of = |dir: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
    };
    let summary = summary_of(&dir);
    let channels = &summary["channels"];
    assert_eq!(summary["max_model"], "QN+WN+RW+DR+2*GM");
    assert_eq!(channels["line"]["max_model"], "QN+WN+RW+DR+2*GM+AR(2)");
    assert_eq!(channels["plain"]["max_model"], "QN+WN+RW+DR+2*GM");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("AR(2) added for the spectral line at 1.99"),
        "{report}"
    );
    // An explicit largest model is used as given.
    let explicit = so(&[
        "analyze",
        path.to_str().unwrap(),
        "--column",
        "line",
        "--fs",
        "10",
        "--max-model",
        "WN+RW",
        "-q",
        "-o",
        dir.to_str().unwrap(),
    ]);
    ok(&explicit);
    assert_eq!(summary_of(&dir)["channels"]["line"]["max_model"], "WN+RW");
}

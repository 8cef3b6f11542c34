//! The raw and text readers through the public API: values read back exactly, the rate from
//! time stamps, and each kind of bad input as its own error variant.

mod support;

use so_io::{IoError, Options, load, map_f64, stream};

fn scratch(name: &str, bytes: &[u8]) -> String {
    support::scratch("readers", name, bytes)
}

#[test]
fn raw_files_read_back_bit_for_bit_in_chunks() {
    // Values that a decimal round trip would alter, and more than one chunk of them.
    let values: Vec<f64> = (0..so_io::CHUNK + 7)
        .map(|i| (i as f64 * 0.1).sin() / 3.0)
        .collect();
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let path = scratch("rec.f64", &bytes);
    let mut s = stream(&path, &Options::default()).unwrap();
    assert_eq!(s.name, "rec");
    assert_eq!(s.len_hint(), Some(values.len() as u64));
    let (mut all, mut chunk, mut chunks) = (Vec::new(), Vec::new(), 0);
    while s.next_chunk(&mut chunk).unwrap() {
        all.extend_from_slice(&chunk);
        chunks += 1;
    }
    assert_eq!(chunks, 2);
    assert!(
        all.iter()
            .zip(&values)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
    assert_eq!(all.len(), values.len());
    let f32s: Vec<u8> = [1.5f32, -2.25]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let loaded = load(&scratch("rec.f32", &f32s), &Options::default()).unwrap();
    assert_eq!(loaded.channels[0].values, [1.5, -2.25]);
}

#[test]
fn a_plain_raw_file_is_read_in_place_as_load_reads_it() {
    // map_f64 must give the samples `load` gives, bit for bit, NaN included (it checks
    // nothing), and decline every input it cannot read in place, so the caller loads it.
    let values = [0.1, -1e300, f64::NAN, 5e-324, 2.0 / 3.0];
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let path = scratch("plain.f64", &bytes);
    let map = map_f64(&path, &Options::default()).expect("a plain raw file maps");
    assert_eq!(map.name(), "plain");
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(map.samples()), bits(&values));
    let finite = [0.1f64, -1e300, 5e-324];
    let finite_bytes: Vec<u8> = finite.iter().flat_map(|v| v.to_le_bytes()).collect();
    let finite_path = scratch("finite.f64", &finite_bytes);
    let loaded = load(&finite_path, &Options::default()).unwrap();
    let mapped = map_f64(&finite_path, &Options::default()).unwrap();
    assert_eq!(bits(mapped.samples()), bits(&loaded.channels[0].values));
    let scaled = Options {
        unit_scale: 2.0,
        ..Options::default()
    };
    let column = Options {
        columns: vec!["a".into()],
        ..Options::default()
    };
    assert!(map_f64(&path, &scaled).is_none());
    assert!(map_f64(&path, &column).is_none());
    assert!(map_f64("-", &Options::default()).is_none());
    assert!(map_f64(&scratch("plain.f64.gz", &bytes), &Options::default()).is_none());
    let f32s: Vec<u8> = [1.5f32, -2.25]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    assert!(map_f64(&scratch("plain.f32", &f32s), &Options::default()).is_none());
    for (name, bytes) in [
        ("one.f64", &bytes[..8]),
        ("cut.f64", &bytes[..12]),
        ("none.f64", &[][..]),
    ] {
        assert!(
            map_f64(&scratch(name, bytes), &Options::default()).is_none(),
            "{name}"
        );
    }
    assert!(map_f64("/nonexistent/x.f64", &Options::default()).is_none());
}

#[test]
fn bad_raw_input_is_a_typed_error() {
    let truncated = scratch("short.f64", &[0u8; 12]);
    assert!(matches!(
        load(&truncated, &Options::default()),
        Err(IoError::TruncatedFile {
            bytes: 12,
            width: 8,
            ..
        })
    ));
    let empty = scratch("empty.f64", &[]);
    assert!(matches!(
        load(&empty, &Options::default()),
        Err(IoError::NoSamples { .. })
    ));
    let nan: Vec<u8> = [1.0, f64::NAN]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let nan = scratch("nan.f64", &nan);
    assert!(matches!(
        load(&nan, &Options::default()),
        Err(IoError::NonFinite { index: 1, .. })
    ));
    let passed = Options {
        nan_is_gap: true,
        ..Options::default()
    };
    assert!(load(&nan, &passed).unwrap().channels[0].values[1].is_nan());
    let columns = Options {
        columns: vec!["0".into()],
        ..Options::default()
    };
    assert!(matches!(
        load(&nan, &columns),
        Err(IoError::RawHasOneChannel)
    ));
    assert!(matches!(
        load("x.bin", &Options::default()),
        Err(IoError::UnknownFormat { .. })
    ));
    let topic = Options {
        topic: Some("/imu0".into()),
        ..Options::default()
    };
    assert!(matches!(load(&nan, &topic), Err(IoError::NotABag { .. })));
    let scaled = Options {
        unit_scale: 1e40,
        ..Options::default()
    };
    assert!(matches!(
        load(&nan, &scaled),
        Err(IoError::UnitScale { .. })
    ));
}

#[test]
fn text_columns_time_stamps_and_scale() {
    let path = scratch(
        "rec.csv",
        b"# comment\nt;gyro_x;accel_z\n0.0;1;10\n0.5;2;20\n\n1.0;3;30\n",
    );
    let options = Options {
        all_columns: true,
        time_column: Some("t".into()),
        unit_scale: 2.0,
        ..Options::default()
    };
    let loaded = load(&path, &options).unwrap();
    assert_eq!(loaded.fs, 2.0);
    let names: Vec<_> = loaded.channels.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["gyro_x", "accel_z"]);
    assert_eq!(loaded.channels[1].values, [20.0, 40.0, 60.0]);
    let explicit = Options {
        fs: Some(4.0),
        ..options.clone()
    };
    let loaded = load(&path, &explicit).unwrap();
    assert_eq!(loaded.fs, 4.0);
    assert!(
        loaded.warnings[0].contains("overrides the rate 2 Hz"),
        "{:?}",
        loaded.warnings
    );
    assert!(matches!(stream(&path, &options), Err(IoError::OneChannel)));
}

#[test]
fn bad_text_is_a_typed_error_with_its_line() {
    let options = |time: bool, gaps: bool| Options {
        time_column: time.then(|| "0".into()),
        allow_gaps: gaps,
        columns: vec!["1".into()],
        ..Options::default()
    };
    let gap = scratch("gap.csv", b"0,1\n1,2\n2,3\n4,4\n");
    let err = load(&gap, &options(true, false)).unwrap_err();
    assert_eq!(
        err.to_string(),
        "time stamps of 4 samples, median step 1.00000 s: 1 gap(s) with 1 sample(s) missing, at line 4 (2.00000 s); use --allow-gaps to treat the samples as equally spaced at the median step"
    );
    let accepted = load(&gap, &options(true, true)).unwrap();
    assert!(accepted.warnings[0].contains("at line 4 (2.00000 s)"));
    let time = accepted.time.unwrap();
    assert_eq!((time.gaps.count, time.missing, time.fs()), (1, 1, 1.0));
    let back = scratch("back.csv", b"0,1\n1,2\n1,3\n0.5,4\n");
    let err = load(&back, &options(true, true)).unwrap_err();
    assert_eq!(
        err.to_string(),
        "the time stamp does not increase at 2 place(s): 1 duplicated at line 3 (0 s); 1 out of order at line 4 (-0.500000 s)"
    );
    let word = scratch("word.csv", b"0,1\n1,abc\n");
    assert!(matches!(
        load(&word, &options(false, false)),
        Err(IoError::NotANumber {
            line: 2,
            column: 1,
            ..
        })
    ));
    let short = scratch("short.csv", b"0,1\n1\n");
    assert!(matches!(
        load(&short, &options(false, false)),
        Err(IoError::MissingField {
            line: 2,
            fields: 1,
            column: 1
        })
    ));
    let unknown = Options {
        columns: vec!["c".into()],
        ..Options::default()
    };
    let err = load(&scratch("h.csv", b"a,b\n1,2\n"), &unknown).unwrap_err();
    assert_eq!(err.to_string(), "unknown column `c`; available: a, b");
    let one = load(&scratch("one.csv", b"1\n"), &Options::default()).unwrap_err();
    assert!(matches!(one, IoError::SingleSample { .. }));
    let fast = scratch("fast.csv", b"0,1\n1e-13,2\n2e-13,3\n");
    assert!(matches!(
        load(&fast, &options(true, false)),
        Err(IoError::SampleRate { .. })
    ));
}

/// The header of EuRoC MAV and TUM-VI `imu0/data.csv`, with stamps of 19 digits.
const EUROC: &str = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";

#[test]
fn euroc_csv_gives_the_six_channels_their_units_and_the_rate_from_nanoseconds() {
    let mut text = EUROC.to_string();
    for i in 0..400u64 {
        // 200 Hz from a stamp near 1.4e18 ns, where an f64 step would be off by up to 256 ns.
        let t = 1_403_636_579_758_555_392 + i * 5_000_000;
        text += &format!("{t},{},0.1,0.2,9.8,0.0,{}\n", i % 3, 0.5 * i as f64);
    }
    let path = scratch("euroc.csv", text.as_bytes());
    let all = Options {
        all_columns: true,
        ..Options::default()
    };
    let loaded = load(&path, &all).unwrap();
    let names: Vec<_> = loaded.channels.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"
        ]
    );
    let units: Vec<_> = loaded
        .channels
        .iter()
        .map(|c| c.unit.as_deref().unwrap())
        .collect();
    assert_eq!(
        units,
        ["rad/s", "rad/s", "rad/s", "m/s^2", "m/s^2", "m/s^2"]
    );
    // Integer nanoseconds relative to the first stamp: the steps are exact to rounding (as
    // f64 from the 19-digit stamps they would be off by up to 256 ns, 5e-5 of a step).
    let time = loaded.time.unwrap();
    assert!(
        (time.median_step / 5e-3 - 1.0).abs() < 1e-14,
        "{}",
        time.median_step
    );
    assert!(time.jitter_max < 1e-15, "{}", time.jitter_max);
    assert!((loaded.fs / 200.0 - 1.0).abs() < 1e-14, "{}", loaded.fs);
    assert_eq!(loaded.channels[5].values[3], 1.5);
    // Channels by our name or the header's.
    let one = Options {
        columns: vec!["a_RS_S_z".into()],
        ..Options::default()
    };
    let s = stream(&path, &one).unwrap();
    assert_eq!(
        (s.name.as_str(), s.unit.as_deref()),
        ("accel_z", Some("m/s^2"))
    );
    let bad_unit = scratch(
        "euroc_h.csv",
        b"#timestamp [h],w_RS_S_x [rad s^-1]\n1,2\n2,3\n",
    );
    assert!(matches!(
        load(&bad_unit, &Options::default()),
        Err(IoError::TimeUnit { .. })
    ));
}

#[test]
fn long_text_files_parse_in_batches_as_line_by_line() {
    // 21 MB: two blocks of 16 MB, each parsed on all cores, a line cut at the block's end;
    // values, names and the time-derived rate as written, with comments, blank lines and
    // CRLF ends inside; a bad field in either block is the error of its own line, in
    // whichever thread's part it lies.
    let rows = 450_000usize;
    let value = |i: usize, c: usize| ((i * 7 + c) as f64 * 0.37).sin() / 7.0;
    let mut text = String::from("t,a,b\n");
    for i in 0..rows {
        if i % 40_000 == 5 {
            text.push_str("# a comment\n\n");
        }
        let end = if i % 3 == 0 { "\r\n" } else { "\n" };
        text.push_str(&format!(
            "{},{:?},{:?}{end}",
            i as f64 * 0.01,
            value(i, 0),
            value(i, 1)
        ));
    }
    let options = Options {
        all_columns: true,
        time_column: Some("t".into()),
        ..Options::default()
    };
    let loaded = load(&scratch("long.csv", text.as_bytes()), &options).unwrap();
    assert_eq!(loaded.channels.len(), 2);
    assert_eq!(loaded.channels[1].name, "b");
    for (c, channel) in loaded.channels.iter().enumerate() {
        assert_eq!(channel.values.len(), rows);
        assert!((0..rows).all(|i| channel.values[i].to_bits() == value(i, c).to_bits()));
    }
    assert!((loaded.fs - 100.0).abs() < 1e-6, "fs {}", loaded.fs);
    assert!(text.len() > 1 << 24, "{} bytes", text.len());
    for bad_row in [70_000usize, 300_000, 449_000] {
        let broken = text.replacen(&format!("{:?},", value(bad_row, 0)), "x,", 1);
        let line = broken
            .lines()
            .position(|l| l.contains(",x,"))
            .expect("the broken field") as u64
            + 1;
        let error = load(&scratch("broken.csv", broken.as_bytes()), &options).unwrap_err();
        assert!(
            matches!(error, IoError::NotANumber { line: l, column: 1, .. } if l == line),
            "{error:?} (expected line {line})"
        );
    }
}

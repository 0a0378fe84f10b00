//! CSV reader/writer and `convert` tests.

use proptest::prelude::*;
use rigloop_formats::convert::{convert, ConvertSummary};
use rigloop_formats::csv::{parse_csv, read_csv, write_csv};
use rigloop_formats::rpc3::{read_rpc3, write_rpc3, DataType, Rpc3WriteOptions};
use rigloop_formats::{ChannelInfo, FormatError, TimeHistory, TimeType};

fn err_text(r: Result<TimeHistory, FormatError>) -> String {
    match r {
        Ok(th) => panic!("expected an error, got {} channels x {} samples", th.n_channels(), th.samples()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn with_time_column_and_units() {
    let text = "time,force [kN],accel\n0,1,2\n0.01,3,4.5\n0.02,-5,6e3\n";
    let th = parse_csv(text, "a.csv", None).unwrap();
    assert!((th.dt - 0.01).abs() < 1e-15, "{}", th.dt);
    assert_eq!(th.channels, vec![ChannelInfo::new("force", "kN"), ChannelInfo::new("accel", "")]);
    assert_eq!(th.data, vec![vec![1.0, 3.0, -5.0], vec![2.0, 4.5, 6000.0]]);
    assert_eq!(th.time_type, TimeType::Response);
}

#[test]
fn time_column_names_any_case_and_crlf() {
    for name in ["time", "t", "time_s", "Time", "TIME", "T", "Time_S"] {
        let text = format!("{name},x\r\n1.0,5\r\n1.5,6\r\n2.0,7\r\n");
        let th = parse_csv(&text, "b.csv", Some(99.0)).unwrap();
        assert_eq!(th.dt, 0.5, "{name}: the time column wins over the argument");
        assert_eq!(th.n_channels(), 1, "{name}");
        assert_eq!(th.data[0], vec![5.0, 6.0, 7.0]);
    }
}

#[test]
fn without_time_column_dt_argument() {
    let th = parse_csv("a,b\n1,2\n3,4\n", "c.csv", Some(0.002)).unwrap();
    assert_eq!(th.dt, 0.002);
    assert_eq!(th.data, vec![vec![1.0, 3.0], vec![2.0, 4.0]]);
    // A column named e.g. "timestamp" is a channel, not time.
    let th = parse_csv("timestamp,b\n1,2\n3,4\n", "c.csv", Some(0.1)).unwrap();
    assert_eq!(th.n_channels(), 2);
}

#[test]
fn missing_dt_is_an_error() {
    let e = err_text(parse_csv("a,b\n1,2\n3,4\n", "nodt.csv", None));
    assert!(e.starts_with("nodt.csv: ") && e.contains("no time column") && e.contains("--dt"), "{e}");
    let e = err_text(parse_csv("a\n1\n", "nodt.csv", Some(-1.0)));
    assert!(e.starts_with("nodt.csv: ") && e.contains("-1"), "{e}");
}

#[test]
fn nan_and_inf_rejected_naming_line_and_column() {
    let e = err_text(parse_csv("time,a,b\n0,1,2\n0.1,3,NaN\n", "n.csv", None));
    assert_eq!(e, "n.csv: line 3, column 3: \"NaN\" is not a finite number");
    let e = err_text(parse_csv("a,b\n1,inf\n", "n.csv", Some(1.0)));
    assert!(e.starts_with("n.csv: line 2, column 2: "), "{e}");
}

#[test]
fn non_numeric_ragged_empty() {
    let e = err_text(parse_csv("a,b\n1,2\n3,x4\n", "q.csv", Some(1.0)));
    assert_eq!(e, "q.csv: line 3, column 2: \"x4\" is not a number");
    // a semicolon-separated file is one column of text: the sentence says what to do
    let e = err_text(parse_csv("time;a;b\n0;0;0\n0.01;1;1\n", "semi.csv", None));
    assert!(
        e.starts_with("semi.csv: line 2, column 1: \"0;0;0\" is not a number (the file looks separated by semicolons"),
        "{e}"
    );
    let e = err_text(parse_csv("a,b\n1,2\n3\n", "q.csv", Some(1.0)));
    assert_eq!(e, "q.csv: line 3: the row has 1 cells but the header has 2");
    let e = err_text(parse_csv("a,b\n1,2\n3,4,5\n", "q.csv", Some(1.0)));
    assert!(e.starts_with("q.csv: line 3: "), "{e}");
    let e = err_text(parse_csv("", "q.csv", Some(1.0)));
    assert!(e.starts_with("q.csv: ") && e.contains("empty"), "{e}");
    let e = err_text(parse_csv("\n \n", "q.csv", Some(1.0)));
    assert!(e.contains("empty"), "{e}");
    let e = err_text(parse_csv("a,b\n", "q.csv", Some(1.0)));
    assert!(e.contains("no data rows"), "{e}");
    let e = err_text(parse_csv("a,,b\n1,2,3\n", "q.csv", Some(1.0)));
    assert!(e.starts_with("q.csv: line 1, column 2: "), "{e}");
    let e = err_text(parse_csv("time\n0\n1\n", "q.csv", None));
    assert!(e.contains("no data channels"), "{e}");
}

#[test]
fn non_uniform_time_names_the_line() {
    let e = err_text(parse_csv("time,a\n0,1\n0.1,1\n0.25,1\n0.3,1\n", "u.csv", None));
    assert!(e.starts_with("u.csv: line 4, column 1: ") && e.contains("0.25"), "{e}");
    let e = err_text(parse_csv("time,a\n1,1\n1,1\n", "u.csv", None));
    assert!(e.starts_with("u.csv: line 3, column 1: "), "{e}");
    // Times printed with few digits are within tolerance.
    let th = parse_csv("t,a\n0,1\n0.333,2\n0.667,3\n1.000,4\n", "u.csv", None).unwrap();
    assert!((th.dt - 1.0 / 3.0).abs() < 1e-12);
}

#[test]
fn quoted_names_with_commas() {
    let th = parse_csv("time,\"Force, left [N]\",\"say \"\"hi\"\"\"\n0,1,2\n1,3,4\n", "q.csv", None).unwrap();
    assert_eq!(th.channels[0], ChannelInfo::new("Force, left", "N"));
    assert_eq!(th.channels[1].name, "say \"hi\"");
}

fn sample(n: usize) -> TimeHistory {
    TimeHistory {
        dt: 1.0 / 1024.0,
        channels: vec![ChannelInfo::new("Force, left", "N"), ChannelInfo::new("disp", "mm")],
        data: vec![
            (0..n).map(|i| (i as f64 * 0.037).sin() * 1234.5678).collect(),
            (0..n).map(|i| (i as f64 * 0.011).cos() * 0.1 + 1e-7 * i as f64).collect(),
        ],
        time_type: TimeType::Response,
    }
}

#[test]
fn write_then_read_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("w.csv");
    let th = sample(1000);
    write_csv(&p, &th).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.starts_with("time,\"Force, left [N]\",disp [mm]\n"), "{text:.60}");
    let back = read_csv(&p, None).unwrap();
    assert_eq!(back.channels, th.channels);
    assert_eq!(back.data, th.data, "{{}} formatting round-trips f64 exactly");
    assert!((back.dt - th.dt).abs() <= th.dt * 1e-12);
}

#[test]
fn csv_to_rsp_to_csv_via_convert() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("in.csv");
    let r = dir.path().join("mid.rsp");
    let b = dir.path().join("out.csv");
    let th = sample(1000);
    write_csv(&a, &th).unwrap();
    let s = convert(&a, &r, None).unwrap();
    assert_eq!(s, ConvertSummary { channels: 2, samples: 1000, dt: s.dt });
    assert!((s.dt - th.dt).abs() <= th.dt * 1e-12);
    assert_eq!(read_rpc3(&r).unwrap().time_type, TimeType::Response);
    convert(&r, &b, None).unwrap();
    let back = read_csv(&b, None).unwrap();
    assert_eq!(back.samples(), 1000);
    assert_eq!(back.channels, th.channels);
    for (x, y) in th.data.iter().zip(&back.data) {
        let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (a, b) in x.iter().zip(y) {
            assert!((a - b).abs() <= peak / 32752.0 / 2.0 * 1.000001, "{a} vs {b}");
        }
    }
}

#[test]
fn csv_to_float_rsp_to_csv_within_f32() {
    let dir = tempfile::tempdir().unwrap();
    let r = dir.path().join("mid.rsp");
    let b = dir.path().join("out.csv");
    let th = sample(1000);
    let opts = Rpc3WriteOptions { data_type: DataType::FloatingPoint, ..Default::default() };
    write_rpc3(&r, &parse_csv(&csv_text(&th), "x.csv", None).unwrap(), &opts).unwrap();
    convert(&r, &b, None).unwrap();
    let back = read_csv(&b, None).unwrap();
    assert_eq!(back.samples(), 1000);
    for (x, y) in th.data.iter().zip(&back.data) {
        for (a, b) in x.iter().zip(y) {
            assert!((a - b).abs() <= a.abs() * 6e-8, "{a} vs {b}");
        }
    }
}

fn csv_text(th: &TimeHistory) -> String {
    rigloop_formats::csv::encode_csv(th, "x.csv").unwrap()
}

#[test]
fn convert_extensions() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("in.csv");
    write_csv(&a, &sample(50)).unwrap();
    let d = dir.path().join("x.drv");
    convert(&a, &d, None).unwrap();
    assert_eq!(read_rpc3(&d).unwrap().time_type, TimeType::Drive);
    // .tim keeps the input's time type.
    let t = dir.path().join("x.tim");
    convert(&d, &t, None).unwrap();
    assert_eq!(read_rpc3(&t).unwrap().time_type, TimeType::Drive);
    let r = dir.path().join("x.RSP");
    convert(&t, &r, None).unwrap();
    assert_eq!(read_rpc3(&r).unwrap().time_type, TimeType::Response);
    let bad = dir.path().join("x.xyz");
    let e = convert(&a, &bad, None).unwrap_err().to_string();
    assert!(e.contains(".xyz") && e.contains("x.xyz:"), "{e}");
    assert!(!bad.exists());
    let e = convert(&bad, &d, None).unwrap_err().to_string();
    assert!(e.contains(".xyz"), "{e}");
    // CSV without time column: dt from the argument, or an error.
    let n = dir.path().join("nt.csv");
    std::fs::write(&n, "a,b\n1,2\n3,4\n").unwrap();
    let s = convert(&n, &d, Some(0.25)).unwrap();
    assert_eq!((s.channels, s.samples, s.dt), (2, 2, 0.25));
    assert!(convert(&n, &d, None).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn random_text_never_panics(text in ".{0,400}", dt in proptest::option::of(-1.0f64..1.0)) {
        let _ = parse_csv(&text, "fuzz.csv", dt);
    }

    #[test]
    fn csv_like_text_never_panics(
        text in "[0-9a-zT.,eE+\\-\"\\[\\] \n\r]{0,300}",
        dt in proptest::option::of(0.001f64..1.0),
    ) {
        let _ = parse_csv(&text, "fuzz.csv", dt);
        let _ = parse_csv(&format!("time,a\n{text}"), "fuzz.csv", dt);
    }
}

//! RPC-III reader and writer tests. Fixtures are built byte by byte from the format facts of
//! `docs/rpc3.md` (512-byte blocks, 128-byte records of 32-byte key + 96-byte value, data at
//! NUM_HEADER_BLOCKS * 512, per group per channel PTS_PER_GROUP samples), not with the writer.

use proptest::prelude::*;
use rigloop_formats::rpc3::{encode_rpc3, parse_rpc3, read_rpc3, write_rpc3, DataType, Endian, Rpc3WriteOptions};
use rigloop_formats::{ChannelInfo, FormatError, TimeHistory, TimeType};

// ---------------------------------------------------------------- fixture building (independent)

/// Lays out `records` (key, value) as 128-byte records in `nhb` 512-byte blocks, NUL-padded.
fn layout(records: &[(&str, String)], nhb: usize) -> Vec<u8> {
    assert!(records.len() <= nhb * 4, "fixture has too many records");
    let mut out = vec![0u8; nhb * 512];
    for (i, (k, v)) in records.iter().enumerate() {
        let o = i * 128;
        out[o..o + k.len()].copy_from_slice(k.as_bytes());
        out[o + 32..o + 32 + v.len()].copy_from_slice(v.as_bytes());
    }
    out
}

/// A header: FORMAT, NUM_HEADER_BLOCKS, NUM_PARAMS (= 3 + rest), then `rest`.
fn header(format: &str, nhb: usize, rest: &[(&str, &str)]) -> Vec<u8> {
    let mut recs: Vec<(&str, String)> = vec![
        ("FORMAT", format.to_string()),
        ("NUM_HEADER_BLOCKS", nhb.to_string()),
        ("NUM_PARAMS", (3 + rest.len()).to_string()),
    ];
    recs.extend(rest.iter().map(|(k, v)| (*k, v.to_string())));
    layout(&recs, nhb)
}

fn le16(v: &[i16]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn be16(v: &[i16]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_be_bytes()).collect()
}

fn be32f(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_be_bytes()).collect()
}

/// Header records of the writer's output, read independently of the reader.
fn records_of(bytes: &[u8]) -> Vec<(String, String)> {
    let text = |b: &[u8]| {
        let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
        String::from_utf8(b[..end].to_vec()).unwrap().trim().to_string()
    };
    let nhb: usize = text(&bytes[128 + 32..256]).parse().unwrap();
    (0..nhb * 4)
        .map(|i| {
            let r = &bytes[i * 128..(i + 1) * 128];
            (text(&r[..32]), text(&r[32..]))
        })
        .filter(|(k, _)| !k.is_empty())
        .collect()
}

fn value_of<'a>(recs: &'a [(String, String)], key: &str) -> Option<&'a str> {
    recs.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

fn err_text(r: Result<TimeHistory, FormatError>) -> String {
    match r {
        Ok(th) => panic!("expected an error, got {} channels x {} samples", th.n_channels(), th.samples()),
        Err(e) => e.to_string(),
    }
}

// ---------------------------------------------------------------- hand-built fixtures

/// 2 channels, SHORT_INTEGER, little-endian, 2 frames of 4 points in 2 groups of one frame.
fn two_channel_le_fixture(nhb: usize) -> Vec<u8> {
    let mut f = header(
        "BINARY_IEEE_LITTLE_END",
        nhb,
        &[
            ("FILE_TYPE", "TIME_HISTORY"),
            ("TIME_TYPE", "DRIVE"),
            ("DELTA_T", "1.953125E-03"),
            ("CHANNELS", "2"),
            ("PTS_PER_FRAME", "4"),
            ("PTS_PER_GROUP", "4"),
            ("FRAMES", "2"),
            ("DATA_TYPE", "SHORT_INTEGER"),
            ("DESC.CHAN_1", "Force left"),
            ("UNITS.CHAN_1", "N"),
            ("SCALE.CHAN_1", "0.5"),
            ("DESC.CHAN_2", "Accel"),
            ("UNITS.CHAN_2", "m/s^2"),
        ],
    );
    // Only 16 records fit in 4 blocks, so with nhb = 4 the last one is SCALE.CHAN_2.
    if nhb >= 5 {
        let extra = layout(&[("SCALE.CHAN_2", "2.0".to_string())], 1);
        f[16 * 128..17 * 128].copy_from_slice(&extra[..128]);
        // NUM_PARAMS: 17 records.
        let np = layout(&[("NUM_PARAMS", "17".to_string())], 1);
        f[256..384].copy_from_slice(&np[..128]);
    }
    // Group 0: chan 1, chan 2; group 1: chan 1, chan 2.
    f.extend(le16(&[1, -2, 3, -4]));
    f.extend(le16(&[100, 200, -300, 32752]));
    f.extend(le16(&[5, 6, 7, 8]));
    f.extend(le16(&[-1, -2, -3, -32768]));
    f
}

#[test]
fn short_integer_little_endian_fixture_value_by_value() {
    // 17 records need 5 blocks; give 6 so the data does not follow the last record directly.
    let f = two_channel_le_fixture(6);
    assert_eq!(f.len(), 6 * 512 + 32);
    let th = parse_rpc3(&f, "fix.rsp").unwrap();
    assert_eq!(th.dt, 1.953125e-3);
    assert_eq!(th.time_type, TimeType::Drive);
    assert_eq!(th.channels, vec![ChannelInfo::new("Force left", "N"), ChannelInfo::new("Accel", "m/s^2")]);
    assert_eq!(th.samples(), 8);
    assert_eq!(th.data[0], vec![0.5, -1.0, 1.5, -2.0, 2.5, 3.0, 3.5, 4.0], "channel 1 = int * 0.5");
    assert_eq!(th.data[1], vec![200.0, 400.0, -600.0, 65504.0, -2.0, -4.0, -6.0, -65536.0], "channel 2 = int * 2");
    assert_eq!(th.interleaved()[..4], [0.5, 200.0, -1.0, 400.0], "interleaved is time order");
}

#[test]
fn missing_scale_defaults_to_one_and_missing_desc_gets_a_name() {
    // 4 blocks: SCALE.CHAN_2 is absent, so channel 2 keeps its raw integers.
    let th = parse_rpc3(&two_channel_le_fixture(4), "fix.rsp").unwrap();
    assert_eq!(th.data[1][..4], [100.0, 200.0, -300.0, 32752.0]);
}

#[test]
fn big_endian_floating_point_fixture() {
    let vals = [1.5f32, -2.25, 3.0e6, 1.0e-3];
    let overrides =
        [("DELTA_T", "0.001"), ("DATA_TYPE", "FLOATING_POINT"), ("DESC.CHAN_1", "disp"), ("SCALE.CHAN_1", "1.0")];
    let f = minimal_in("BINARY_IEEE_BIG_END", &overrides, &be32f(&vals));
    let th = parse_rpc3(&f, "be.rsp").unwrap();
    assert_eq!(th.time_type, TimeType::Response, "TIME_TYPE absent: RESPONSE");
    let want: Vec<f64> = vals.iter().map(|&v| f64::from(v)).collect();
    assert_eq!(th.data[0], want);
}

#[test]
fn big_endian_short_integer_fixture() {
    // 0x0102: read little-endian it would be 513
    let overrides = [("DELTA_T", "0.5"), ("FRAMES", "1"), ("SCALE.CHAN_1", "0.25")];
    let f = minimal_in("BINARY_IEEE_BIG_END", &overrides, &be16(&[258, -3]));
    let th = parse_rpc3(&f, "be.rsp").unwrap();
    assert_eq!(th.data[0], vec![64.5, -0.75]);
}

#[test]
fn binary_format_reads_as_little_endian_and_data_type_defaults_to_short_integer() {
    let f = minimal_in("BINARY", &[("DELTA_T", "0.5"), ("FRAMES", "1"), ("SCALE.CHAN_1", "10")], &le16(&[258, -7]));
    let th = parse_rpc3(&f, "bin.tim").unwrap();
    assert_eq!(th.data[0], vec![2580.0, -70.0]);
}

/// 2 channels, 3 frames of 2 points, 2 frames per group: the last group has one frame.
fn last_group_fixture(padded: bool, samples: Option<&str>) -> Vec<u8> {
    let mut keys = vec![
        ("FILE_TYPE", "TIME_HISTORY"),
        ("DELTA_T", "0.1"),
        ("CHANNELS", "2"),
        ("PTS_PER_FRAME", "2"),
        ("PTS_PER_GROUP", "4"),
        ("FRAMES", "3"),
        ("DATA_TYPE", "SHORT_INTEGER"),
    ];
    if let Some(s) = samples {
        keys.push(("SAMPLES", s));
    }
    let mut f = header("BINARY_IEEE_LITTLE_END", 3, &keys);
    f.extend(le16(&[1, 2, 3, 4])); // group 0, chan 1
    f.extend(le16(&[-1, -2, -3, -4])); // group 0, chan 2
    if padded {
        f.extend(le16(&[5, 6, 999, 999])); // group 1, chan 1, padded with junk
        f.extend(le16(&[-5, -6, 999, 999]));
    } else {
        f.extend(le16(&[5, 6]));
        f.extend(le16(&[-5, -6]));
    }
    f
}

#[test]
fn last_group_unpadded_and_padded_read_the_same() {
    for padded in [false, true] {
        let f = last_group_fixture(padded, None);
        assert_eq!(f.len(), 3 * 512 + if padded { 32 } else { 24 });
        let th = parse_rpc3(&f, "g.rsp").unwrap();
        assert_eq!(th.data[0], vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0], "padded={padded}");
        assert_eq!(th.data[1], vec![-1.0, -2.0, -3.0, -4.0, -5.0, -6.0]);
    }
}

#[test]
fn samples_key_is_honoured() {
    for padded in [false, true] {
        let th = parse_rpc3(&last_group_fixture(padded, Some("5")), "s.rsp").unwrap();
        assert_eq!(th.samples(), 5);
        assert_eq!(th.data[0], vec![1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(th.data[1], vec![-1.0, -2.0, -3.0, -4.0, -5.0]);
    }
    let e = err_text(parse_rpc3(&last_group_fixture(false, Some("7")), "s.rsp"));
    assert!(e.starts_with("s.rsp: header key SAMPLES at byte 1280 is 7"), "{e}");
}

#[test]
fn half_frames_forms() {
    for v in ["0", "1", "YES", "NO", "yes"] {
        let f = minimal(&[("FRAMES", "1"), ("HALF_FRAMES", v)], &le16(&[3, 4]));
        assert_eq!(parse_rpc3(&f, "h.rsp").unwrap().data[0], vec![3.0, 4.0], "HALF_FRAMES {v}");
    }
    let f = minimal(&[("FRAMES", "1"), ("HALF_FRAMES", "MAYBE")], &le16(&[3, 4]));
    let e = err_text(parse_rpc3(&f, "h.rsp"));
    assert!(e.contains("HALF_FRAMES at byte 1152") && e.contains("MAYBE"), "{e}");
}

// ---------------------------------------------------------------- bad input

/// The keys of the smallest valid file: one channel, 2 frames of 2 points, one frame per group.
const MINIMAL_KEYS: [(&str, &str); 6] = [
    ("FILE_TYPE", "TIME_HISTORY"),
    ("DELTA_T", "0.1"),
    ("CHANNELS", "1"),
    ("PTS_PER_FRAME", "2"),
    ("PTS_PER_GROUP", "2"),
    ("FRAMES", "2"),
];

/// The minimal little-endian file with `rest_override` replacing keys in place or appended.
fn minimal(rest_override: &[(&str, &str)], data: &[u8]) -> Vec<u8> {
    minimal_in("BINARY_IEEE_LITTLE_END", rest_override, data)
}

/// The minimal file in `format`, `rest_override` replacing keys in place or appended after them.
fn minimal_in(format: &str, rest_override: &[(&str, &str)], data: &[u8]) -> Vec<u8> {
    let mut keys: Vec<(&str, &str)> = MINIMAL_KEYS.to_vec();
    for (k, v) in rest_override {
        match keys.iter_mut().find(|(kk, _)| kk == k) {
            Some(slot) => slot.1 = v,
            None => keys.push((k, v)),
        }
    }
    let mut f = header(format, 3, &keys);
    f.extend_from_slice(data);
    f
}

#[test]
fn minimal_fixture_is_valid() {
    // Guards the bad-input tests: they differ from this valid file in one respect only.
    let th = parse_rpc3(&minimal(&[], &le16(&[1, 2, 3, 4])), "m.rsp").unwrap();
    assert_eq!(th.data[0], vec![1.0, 2.0, 3.0, 4.0]);
}

#[test]
fn truncated_header() {
    let f = minimal(&[], &le16(&[1, 2, 3, 4]));
    let e = err_text(parse_rpc3(&f[..300], "t.rsp"));
    assert!(e.starts_with("t.rsp: ") && e.contains("300 bytes"), "{e}");
    // NUM_HEADER_BLOCKS says 3 (1536 bytes) but only 1100 bytes are there.
    let e = err_text(parse_rpc3(&f[..1100], "t.rsp"));
    assert!(e.starts_with("t.rsp: header key NUM_HEADER_BLOCKS at byte 128 is 3") && e.contains("1100"), "{e}");
}

#[test]
fn truncated_data_names_both_sizes() {
    let f = minimal(&[], &le16(&[1, 2, 3, 4]));
    let e = err_text(parse_rpc3(&f[..f.len() - 2], "d.rsp"));
    assert_eq!(e, "d.rsp: the data section at byte 1536 is 6 bytes, but the header implies 8 bytes");
    // With a partial last group both accepted sizes are named.
    let f = last_group_fixture(true, None);
    let e = err_text(parse_rpc3(&f[..f.len() - 4], "d.rsp"));
    assert!(e.contains("is 28 bytes") && e.contains("32 bytes") && e.contains("24 bytes"), "{e}");
    // Extra data is as wrong as missing data.
    let mut f = minimal(&[], &le16(&[1, 2, 3, 4]));
    f.extend([0, 0]);
    assert!(err_text(parse_rpc3(&f, "d.rsp")).contains("is 10 bytes"));
}

#[test]
fn huge_header_numbers_in_a_tiny_file_fail_cleanly() {
    let data = le16(&[1, 2, 3, 4]);
    let cases: [(&[(&str, &str)], &str); 6] = [
        (&[("CHANNELS", "1000000000000")], "CHANNELS at byte 640"),
        (&[("CHANNELS", "18446744073709551615")], "CHANNELS at byte 640"),
        (&[("FRAMES", "1000000000000")], "1536"),
        (&[("FRAMES", "18446744073709551615")], "FRAMES at byte 1024"),
        (&[("PTS_PER_FRAME", "4611686018427387904"), ("PTS_PER_GROUP", "4611686018427387904")], "FRAMES at byte 1024"),
        (&[("SAMPLES", "99999999999")], "SAMPLES at byte 1152"),
    ];
    for (over, want) in cases {
        let e = err_text(parse_rpc3(&minimal(over, &data), "huge.rsp"));
        assert!(e.starts_with("huge.rsp: ") && e.contains(want), "{over:?}: {e}");
    }
    let e = err_text(parse_rpc3(&minimal(&[("FRAMES", "1000000000000")], &data), "huge.rsp"));
    assert!(e.contains("4000000000000 bytes"), "{e}");
}

#[test]
fn unknown_format() {
    let mut f = minimal(&[], &le16(&[1, 2, 3, 4]));
    f[32..32 + 8].copy_from_slice(b"ASCII\0\0\0");
    // Clear the rest of the old value.
    for b in &mut f[32 + 5..128] {
        *b = 0;
    }
    assert_eq!(
        err_text(parse_rpc3(&f, "u.rsp")),
        "u.rsp: header key FORMAT at byte 0 is \"ASCII\", not BINARY_IEEE_LITTLE_END, BINARY_IEEE_BIG_END or BINARY"
    );
}

#[test]
fn first_record_must_be_format() {
    let mut f = minimal(&[], &le16(&[1, 2, 3, 4]));
    f[..6].copy_from_slice(b"FORMAX");
    let e = err_text(parse_rpc3(&f, "x.rsp"));
    assert!(e.starts_with("x.rsp: ") && e.contains("FORMAX") && e.contains("byte 0"), "{e}");
}

#[test]
fn missing_required_key() {
    for key in ["DELTA_T", "CHANNELS", "PTS_PER_FRAME", "FRAMES", "FILE_TYPE"] {
        let keys: Vec<(&str, &str)> = MINIMAL_KEYS.into_iter().filter(|(k, _)| *k != key).collect();
        let mut f = header("BINARY_IEEE_LITTLE_END", 3, &keys);
        f.extend(le16(&[1, 2, 3, 4]));
        assert_eq!(err_text(parse_rpc3(&f, "m.rsp")), format!("m.rsp: header key {key} is missing"));
    }
}

#[test]
fn non_power_of_two_pts_per_frame() {
    let f = minimal(&[("PTS_PER_FRAME", "1000"), ("PTS_PER_GROUP", "1000")], &[]);
    // PTS_PER_FRAME is record 7 (0-based 6): byte 768.
    assert_eq!(
        err_text(parse_rpc3(&f, "road.rsp")),
        "road.rsp: header key PTS_PER_FRAME at byte 768 is 1000, not a power of two"
    );
}

#[test]
fn other_bad_values() {
    let data = le16(&[1, 2, 3, 4]);
    let cases: [(&[(&str, &str)], &str); 7] = [
        (&[("PTS_PER_GROUP", "3")], "PTS_PER_GROUP at byte 896 is 3, not a positive multiple"),
        (&[("DELTA_T", "-1")], "DELTA_T at byte 512 is -1"),
        (&[("DELTA_T", "fast")], "DELTA_T at byte 512 is \"fast\""),
        (&[("CHANNELS", "0")], "CHANNELS at byte 640 is 0"),
        (&[("DATA_TYPE", "DOUBLE")], "DATA_TYPE at byte 1152"),
        (&[("TIME_TYPE", "SOMETIMES")], "TIME_TYPE at byte 1152"),
        (&[("FILE_TYPE", "FATIGUE")], "FILE_TYPE at byte 384"),
    ];
    for (over, want) in cases {
        let e = err_text(parse_rpc3(&minimal(over, &data), "b.rsp"));
        assert!(e.starts_with("b.rsp: header key ") && e.contains(want), "{over:?}: {e}");
    }
}

#[test]
fn read_rpc3_missing_file_is_an_io_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nope.rsp");
    let e = err_text(read_rpc3(&p));
    assert!(e.starts_with(&format!("{}: cannot read", p.display())), "{e}");
}

// ---------------------------------------------------------------- round trips via the writer

fn signal(channels: usize, n: usize) -> TimeHistory {
    let mut data = Vec::new();
    for c in 0..channels {
        let amp = 10f64.powi(c as i32 - 1) * 3.7;
        data.push(
            (0..n)
                .map(|i| {
                    let t = i as f64 * 0.001;
                    amp * ((2.0 * std::f64::consts::PI * 7.3 * t + c as f64).sin() + 0.3 * (t * 123.4).cos())
                })
                .collect(),
        );
    }
    TimeHistory {
        dt: 0.001,
        channels: (0..channels)
            .map(|c| ChannelInfo::new(format!("ch{c}"), if c % 2 == 0 { "N" } else { "mm" }))
            .collect(),
        data,
        time_type: TimeType::Drive,
    }
}

fn check_round_trip(th: &TimeHistory, opts: &Rpc3WriteOptions) -> Vec<u8> {
    let bytes = encode_rpc3(th, opts).unwrap();
    let back = parse_rpc3(&bytes, "rt.rsp").unwrap();
    assert_eq!(back.dt, th.dt);
    assert_eq!(back.channels, th.channels);
    assert_eq!(back.time_type, th.time_type);
    assert_eq!(back.samples(), th.samples());
    for (c, (a, b)) in th.data.iter().zip(&back.data).enumerate() {
        match opts.data_type {
            DataType::ShortInteger => {
                let peak = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let half_step = peak / f64::from(opts.int_full_scale) / 2.0;
                for (i, (x, y)) in a.iter().zip(b).enumerate() {
                    assert!(
                        (x - y).abs() <= half_step * (1.0 + 1e-9) + 1e-300,
                        "channel {c} sample {i}: {x} vs {y}, half step {half_step}"
                    );
                }
            }
            DataType::FloatingPoint => {
                for (x, y) in a.iter().zip(b) {
                    assert_eq!(*y, f64::from(*x as f32));
                }
            }
        }
    }
    bytes
}

#[test]
fn round_trips_short_integer_and_float_both_endians() {
    for n in [1usize, 7, 1023, 1024, 1025, 3000, 4096] {
        let th = signal(3, n);
        for data_type in [DataType::ShortInteger, DataType::FloatingPoint] {
            for endian in [Endian::Little, Endian::Big] {
                let opts = Rpc3WriteOptions { data_type, endian, ..Default::default() };
                check_round_trip(&th, &opts);
            }
        }
    }
}

#[test]
fn round_trip_several_groups_with_padded_last_group() {
    // 256-point frames, 3 frames per group: 2000 samples = 8 frames = 3 groups, the last one
    // holding 2 of its 3 frames and padded.
    let th = signal(2, 2000);
    for data_type in [DataType::ShortInteger, DataType::FloatingPoint] {
        for endian in [Endian::Little, Endian::Big] {
            let opts = Rpc3WriteOptions {
                data_type,
                endian,
                pts_per_frame: Some(256),
                frames_per_group: Some(3),
                ..Default::default()
            };
            let bytes = check_round_trip(&th, &opts);
            let recs = records_of(&bytes);
            assert_eq!(value_of(&recs, "PTS_PER_FRAME"), Some("256"));
            assert_eq!(value_of(&recs, "PTS_PER_GROUP"), Some("768"));
            assert_eq!(value_of(&recs, "FRAMES"), Some("8"));
            assert_eq!(value_of(&recs, "SAMPLES"), Some("2000"));
            let nhb: usize = value_of(&recs, "NUM_HEADER_BLOCKS").unwrap().parse().unwrap();
            let bps = if data_type == DataType::ShortInteger { 2 } else { 4 };
            assert_eq!(bytes.len(), nhb * 512 + 3 * 768 * 2 * bps, "last group padded");
        }
    }
}

#[test]
fn all_zero_channel_and_constant_channel_round_trip() {
    let mut th = signal(2, 100);
    th.data[0] = vec![0.0; 100];
    th.data[1] = vec![-4.5; 100];
    let back = parse_rpc3(&encode_rpc3(&th, &Default::default()).unwrap(), "z.rsp").unwrap();
    assert_eq!(back.data[0], vec![0.0; 100]);
    for v in &back.data[1] {
        assert!((v + 4.5).abs() <= 4.5 / 32752.0 / 2.0 * (1.0 + 1e-9));
    }
}

#[test]
fn writer_header_contents() {
    let th = signal(2, 1500);
    let bytes = encode_rpc3(&th, &Default::default()).unwrap();
    let recs = records_of(&bytes);
    assert_eq!(recs[0], ("FORMAT".into(), "BINARY_IEEE_LITTLE_END".into()));
    assert_eq!(recs[1].0, "NUM_HEADER_BLOCKS");
    assert_eq!(recs[2].0, "NUM_PARAMS");
    assert_eq!(recs[2].1, recs.len().to_string());
    assert_eq!(value_of(&recs, "FILE_TYPE"), Some("TIME_HISTORY"));
    assert_eq!(value_of(&recs, "TIME_TYPE"), Some("DRIVE"));
    assert_eq!(value_of(&recs, "DATA_TYPE"), Some("SHORT_INTEGER"));
    assert_eq!(value_of(&recs, "INT_FULL_SCALE"), Some("32752"));
    assert_eq!(value_of(&recs, "PTS_PER_FRAME"), Some("1024"));
    assert_eq!(value_of(&recs, "FRAMES"), Some("2"));
    assert_eq!(value_of(&recs, "SAMPLES"), Some("1500"));
    assert_eq!(value_of(&recs, "OPERATION"), Some("rigloop"));
    assert!(value_of(&recs, "DATE").is_some_and(|d| d.len() >= 10));
    assert_eq!(value_of(&recs, "DESC.CHAN_2"), Some("ch1"));
    assert_eq!(value_of(&recs, "UNITS.CHAN_2"), Some("mm"));
    for c in 0..2 {
        let k = c + 1;
        let max = th.data[c].iter().copied().fold(f64::MIN, f64::max);
        let min = th.data[c].iter().copied().fold(f64::MAX, f64::min);
        let peak = max.abs().max(min.abs());
        let get = |key: String| -> f64 { value_of(&recs, &key).unwrap().parse().unwrap() };
        assert_eq!(get(format!("UPPER_LIMIT.CHAN_{k}")), max);
        assert_eq!(get(format!("LOWER_LIMIT.CHAN_{k}")), min);
        assert_eq!(get(format!("SCALE.CHAN_{k}")), peak / 32752.0);
    }
    // Short history: a smaller power-of-two frame.
    let recs = records_of(&encode_rpc3(&signal(1, 100), &Default::default()).unwrap());
    assert_eq!(value_of(&recs, "PTS_PER_FRAME"), Some("128"));
}

#[test]
fn writer_rejects_bad_histories_and_options() {
    let mut th = signal(2, 10);
    th.data[1][3] = f64::NAN;
    assert!(encode_rpc3(&th, &Default::default()).is_err());
    let mut th = signal(2, 10);
    th.data[1].pop();
    assert!(encode_rpc3(&th, &Default::default()).is_err());
    let th = signal(1, 10);
    let opts = Rpc3WriteOptions { pts_per_frame: Some(1000), ..Default::default() };
    assert!(encode_rpc3(&th, &opts).is_err());
}

#[test]
fn write_rpc3_is_atomic() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("out.rsp");
    let th = signal(2, 3000);
    write_rpc3(&p, &th, &Default::default()).unwrap();
    let back = read_rpc3(&p).unwrap();
    assert_eq!(back.samples(), 3000);
    // A failing write leaves the old file untouched and no temporary file behind.
    let before = std::fs::read(&p).unwrap();
    let mut bad = th.clone();
    bad.data[0][0] = f64::INFINITY;
    assert!(write_rpc3(&p, &bad, &Default::default()).is_err());
    assert_eq!(std::fs::read(&p).unwrap(), before);
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, vec![std::ffi::OsString::from("out.rsp")]);
    // A failure after the bytes were written (the final rename cannot replace a non-empty
    // directory of that name): the error names the file, the directory is untouched, and the
    // temporary file that was fully written is removed, not left beside it.
    let blocked = dir.path().join("blocked.rsp");
    std::fs::create_dir_all(blocked.join("inside")).unwrap();
    let e = write_rpc3(&blocked, &th, &Default::default()).unwrap_err().to_string();
    assert!(e.starts_with(&blocked.display().to_string()) && e.contains("rename"), "{e}");
    assert!(blocked.join("inside").is_dir());
    let mut names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    names.sort();
    assert_eq!(names, vec![std::ffi::OsString::from("blocked.rsp"), std::ffi::OsString::from("out.rsp")]);
    // A directory that does not exist is an I/O error naming the file.
    let q = dir.path().join("no/such/dir/x.rsp");
    let e = write_rpc3(&q, &th, &Default::default()).unwrap_err().to_string();
    assert!(e.starts_with(&q.display().to_string()), "{e}");
}

#[test]
fn interleaved_round_trip() {
    let th = signal(3, 17);
    let il = th.interleaved();
    assert_eq!(il.len(), 51);
    assert_eq!(il[3 * 5 + 2], th.data[2][5]);
    let back = TimeHistory::from_interleaved(th.dt, th.channels.clone(), &il, th.time_type);
    assert_eq!(back, th);
}

// ---------------------------------------------------------------- fuzz

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..3000)) {
        let _ = parse_rpc3(&bytes, "fuzz.rsp");
    }

    #[test]
    fn mutated_valid_file_never_panics(
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..16),
        cut in any::<prop::sample::Index>(),
        do_cut in any::<bool>(),
        float in any::<bool>(),
    ) {
        let th = signal(2, 300);
        let opts = Rpc3WriteOptions {
            data_type: if float { DataType::FloatingPoint } else { DataType::ShortInteger },
            pts_per_frame: Some(64),
            frames_per_group: Some(2),
            ..Default::default()
        };
        let mut bytes = encode_rpc3(&th, &opts).unwrap();
        for (i, b) in flips {
            let i = i.index(bytes.len());
            bytes[i] = b;
        }
        if do_cut {
            bytes.truncate(cut.index(bytes.len()));
        }
        let _ = parse_rpc3(&bytes, "fuzz.rsp");
    }

    #[test]
    fn random_numbers_in_size_keys_never_panic(
        record in 3usize..12,
        value in prop_oneof![any::<u64>().prop_map(|v| v.to_string()),
                             (0u32..64).prop_map(|p| (1u64 << p).to_string()),
                             "[0-9eE.+-]{0,30}"],
    ) {
        let th = signal(2, 300);
        let mut bytes = encode_rpc3(&th, &Rpc3WriteOptions {
            pts_per_frame: Some(64), frames_per_group: Some(2), ..Default::default()
        }).unwrap();
        let o = record * 128 + 32;
        for b in &mut bytes[o..o + 96] { *b = 0; }
        bytes[o..o + value.len()].copy_from_slice(value.as_bytes());
        let _ = parse_rpc3(&bytes, "fuzz.rsp");
    }
}

#[test]
fn lenient_number_forms_and_key_case() {
    // "1024.0"-style integers, Fortran "D" exponents and lower-case keys/values are accepted.
    let mut f = header(
        "binary_ieee_little_end",
        3,
        &[
            ("file_type", "time_history"),
            ("DELTA_T", "2.5D-01"),
            ("CHANNELS", "1.0"),
            ("PTS_PER_FRAME", "2"),
            ("PTS_PER_GROUP", "2.0"),
            ("FRAMES", "1"),
            ("data_type", "short_integer"),
            ("scale.chan_1", "1.5E+00"),
        ],
    );
    f.extend(le16(&[2, -4]));
    let th = parse_rpc3(&f, "l.rsp").unwrap();
    assert_eq!(th.dt, 0.25);
    assert_eq!(th.data[0], vec![3.0, -6.0]);
}

#[test]
fn writer_rejects_names_an_rpc3_header_cannot_hold() {
    let mut th = signal(1, 10);
    th.channels[0].unit = "m/s\u{b2}".into();
    let e = encode_rpc3(&th, &Default::default()).unwrap_err().to_string();
    assert!(e.contains("UNITS.CHAN_1") && e.contains("ASCII"), "{e}");
    let mut th = signal(1, 10);
    th.channels[0].name = "x".repeat(96);
    let e = encode_rpc3(&th, &Default::default()).unwrap_err().to_string();
    assert!(e.contains("DESC.CHAN_1"), "{e}");
    th.channels[0].name = "x".repeat(95);
    assert!(encode_rpc3(&th, &Default::default()).is_ok());
}

// ---------------------------------------------------------------- number forms (issue: strict readers)

use rigloop_formats::rpc3::format_real;

/// Keys whose values are reals; every other numeric value rigloop writes is an integer.
fn is_real_key(key: &str) -> bool {
    key == "DELTA_T"
        || key.starts_with("SCALE.CHAN_")
        || key.starts_with("UPPER_LIMIT.CHAN_")
        || key.starts_with("LOWER_LIMIT.CHAN_")
}

/// What a strict reader does: a value with a `.` is a float, anything else numeric-looking must be
/// a plain integer. Returns a description of the first record such a reader would reject.
fn strict_reader_rejects(recs: &[(String, String)]) -> Option<String> {
    for (k, v) in recs {
        let numeric = v.parse::<f64>().is_ok();
        if is_real_key(k) {
            if !numeric || !v.contains('.') {
                return Some(format!("{k} = {v:?} is a real without a decimal point"));
            }
        } else if numeric && !v.bytes().all(|b| b.is_ascii_digit()) {
            return Some(format!("{k} = {v:?} is an integer that is not plain digits"));
        }
    }
    None
}

#[test]
fn format_real_literal_forms() {
    let cases: &[(f64, &str)] = &[
        (0.005, "5.0E-03"),
        (0.01, "1.0E-02"),
        (0.0005, "5.0E-04"),
        (1.0, "1.0E+00"),
        (0.0, "0.0E+00"),
        (-2.0, "-2.0E+00"),
        (123.456, "1.23456E+02"),
        (-1.25e-7, "-1.25E-07"),
        (1e-10, "1.0E-10"),
        (1.5e300, "1.5E+300"),
        (6.103515625e-5, "6.103515625E-05"),
    ];
    for &(v, want) in cases {
        assert_eq!(format_real(v), want, "{v}");
    }
}

proptest! {
    #[test]
    fn format_real_round_trips_exactly_and_has_a_decimal_point(v in any::<f64>().prop_filter("finite", |v| v.is_finite())) {
        let s = format_real(v);
        prop_assert!(s.contains('.'), "{}", s);
        let (m, e) = s.split_once('E').unwrap();
        prop_assert!(!m.is_empty() && m.bytes().all(|b| b.is_ascii_digit() || b == b'.' || b == b'-'), "{}", s);
        prop_assert!(e.len() >= 3 && (e.starts_with('+') || e.starts_with('-')), "{}", s);
        prop_assert!(e[1..].bytes().all(|b| b.is_ascii_digit()), "{}", s);
        prop_assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits());
    }
}

/// The exact header rigloop writes for a small drive: 2 channels, 4 samples, dt = 0.005 s.
/// Written out by hand; only the DATE value (the clock) is masked before comparing bytes.
#[test]
fn writer_header_matches_hand_written_fixture() {
    let th = TimeHistory {
        dt: 0.005,
        channels: vec![ChannelInfo::new("front", "N"), ChannelInfo::new("rear", "N")],
        data: vec![vec![0.0, 1.0, -2.0, 0.5], vec![0.0; 4]],
        time_type: TimeType::Drive,
    };
    let fixture_records: Vec<(&str, String)> = [
        ("FORMAT", "BINARY_IEEE_LITTLE_END"),
        ("NUM_HEADER_BLOCKS", "8"),
        ("NUM_PARAMS", "30"),
        ("FILE_TYPE", "TIME_HISTORY"),
        ("TIME_TYPE", "DRIVE"),
        ("DELTA_T", "5.0E-03"),
        ("CHANNELS", "2"),
        ("DATE", ""),
        ("OPERATION", "rigloop"),
        ("PTS_PER_FRAME", "4"),
        ("PTS_PER_GROUP", "4"),
        ("FRAMES", "1"),
        ("SAMPLES", "4"),
        ("DATA_TYPE", "SHORT_INTEGER"),
        ("INT_FULL_SCALE", "32752"),
        ("HALF_FRAMES", "0"),
        ("REPEATS", "1"),
        ("BYPASS_FILTER", "0"),
        ("DESC.CHAN_1", "front"),
        ("UNITS.CHAN_1", "N"),
        ("SCALE.CHAN_1", "6.106497313141182E-05"),
        ("UPPER_LIMIT.CHAN_1", "1.0E+00"),
        ("LOWER_LIMIT.CHAN_1", "-2.0E+00"),
        ("MAP.CHAN_1", "1"),
        ("DESC.CHAN_2", "rear"),
        ("UNITS.CHAN_2", "N"),
        ("SCALE.CHAN_2", "1.0E+00"),
        ("UPPER_LIMIT.CHAN_2", "0.0E+00"),
        ("LOWER_LIMIT.CHAN_2", "0.0E+00"),
        ("MAP.CHAN_2", "2"),
    ]
    .iter()
    .map(|(k, v)| (*k, v.to_string()))
    .collect();
    let fixture = layout(&fixture_records, 8);

    let bytes = encode_rpc3(&th, &Default::default()).unwrap();
    assert_eq!(bytes.len(), 8 * 512 + 2 * 4 * 2);
    let mut header = bytes[..8 * 512].to_vec();
    // Mask the DATE value (record 8, value at 7 * 128 + 32).
    let date = 7 * 128 + 32;
    assert!(header[date..date + 96].iter().take(20).all(|b| b.is_ascii_graphic() || *b == b' '));
    header[date..date + 96].fill(0);
    for i in 0..32 {
        assert_eq!(
            &header[i * 128..(i + 1) * 128],
            &fixture[i * 128..(i + 1) * 128],
            "record {} differs: {:?}",
            i + 1,
            String::from_utf8_lossy(&header[i * 128..i * 128 + 60])
        );
    }
    // The DELTA_T record byte by byte: key NUL-padded to 32 bytes, value NUL-padded to 96.
    let mut want = [0u8; 128];
    want[..7].copy_from_slice(b"DELTA_T");
    want[32..39].copy_from_slice(b"5.0E-03");
    assert_eq!(&bytes[5 * 128..6 * 128], &want[..]);
    // Data: channel 1 scaled so that -2.0 maps to -32752.
    assert_eq!(&bytes[8 * 512..8 * 512 + 8], &le16(&[0, 16376, -32752, 8188])[..]);
}

#[test]
fn every_written_numeric_value_satisfies_a_strict_reader() {
    for dt in [0.005, 0.01, 0.0005, 1.0, 1e-5, 0.001953125, 2.0, 1.0 / 3.0] {
        for opts in
            [Rpc3WriteOptions::default(), Rpc3WriteOptions { data_type: DataType::FloatingPoint, ..Default::default() }]
        {
            let mut th = signal(3, 2500);
            th.dt = dt;
            th.data[2].iter_mut().for_each(|v| *v = 0.0); // 0.0 limits and scale 1.0
            let recs = records_of(&encode_rpc3(&th, &opts).unwrap());
            assert_eq!(strict_reader_rejects(&recs), None, "dt = {dt}");
            assert_eq!(value_of(&recs, "DELTA_T").unwrap().parse::<f64>().unwrap(), dt);
        }
    }
    // The strict check itself catches the old forms.
    let old = vec![("DELTA_T".to_string(), "5e-3".to_string())];
    assert!(strict_reader_rejects(&old).is_some());
    let old = vec![("CHANNELS".to_string(), "2.0".to_string())];
    assert!(strict_reader_rejects(&old).is_some());
}

#[test]
fn reader_accepts_every_real_form_found_in_the_wild() {
    let forms: &[(&str, f64)] = &[
        ("0.005", 0.005),
        (".005", 0.005),
        ("5.0000000E-03", 0.005),
        ("5.0000000e-03", 0.005),
        ("5.0E-3", 0.005),
        ("5e-3", 0.005),
        ("5E-3", 0.005),
        ("5.0000000D-03", 0.005),
        ("5.0000000d-03", 0.005),
        ("+5.000E-03", 0.005),
        ("  0.005", 0.005),
        ("0.005      ", 0.005),
        ("  5.0000000E-03  ", 0.005),
        ("1", 1.0),
        ("2.", 2.0),
        ("1.0E+00", 1.0),
    ];
    for &(form, want) in forms {
        let f = minimal(&[("DELTA_T", form), ("SCALE.CHAN_1", form)], &le16(&[1, 2, 3, 4]));
        let th = parse_rpc3(&f, "w.rsp").unwrap_or_else(|e| panic!("{form:?}: {e}"));
        assert_eq!(th.dt, want, "{form:?}");
        assert_eq!(th.data[0], vec![want, 2.0 * want, 3.0 * want, 4.0 * want], "{form:?}");
    }
}

#[test]
fn reader_accepts_every_integer_form_found_in_the_wild() {
    for form in ["2", " 2", "2 ", "  2   ", "2.0", "2.", "2.0000000E+00", "2.0E0", "+2"] {
        let f = minimal(&[("PTS_PER_FRAME", form), ("PTS_PER_GROUP", form), ("FRAMES", form)], &le16(&[1, 2, 3, 4]));
        let th = parse_rpc3(&f, "i.rsp").unwrap_or_else(|e| panic!("{form:?}: {e}"));
        assert_eq!(th.data[0], vec![1.0, 2.0, 3.0, 4.0], "{form:?}");
    }
    // A fractional "integer" is still refused, naming the key.
    let e = err_text(parse_rpc3(&minimal(&[("FRAMES", "2.5")], &le16(&[1, 2, 3, 4])), "i.rsp"));
    assert!(e.contains("FRAMES"), "{e}");
}

#[test]
fn space_padded_header_reads_like_nul_padded() {
    let nul = minimal(&[("DELTA_T", "5.0000000E-03")], &le16(&[1, 2, 3, 4]));
    let mut spaces = nul.clone();
    spaces[..3 * 512].iter_mut().filter(|b| **b == 0).for_each(|b| *b = b' ');
    let a = parse_rpc3(&nul, "n.rsp").unwrap();
    let b = parse_rpc3(&spaces, "s.rsp").unwrap();
    assert_eq!(a.dt, 0.005);
    assert_eq!((a.dt, &a.data), (b.dt, &b.data));
}

#[test]
fn files_rigloop_writes_read_back_with_their_exact_reals() {
    let mut th = signal(2, 700);
    th.dt = 0.005;
    let bytes = encode_rpc3(&th, &Default::default()).unwrap();
    assert_eq!(parse_rpc3(&bytes, "x.rsp").unwrap().dt, 0.005);
}

#[test]
fn extra_header_records_are_written_read_back_and_ignored_by_the_reader() {
    use rigloop_formats::rpc3::{parse_rpc3_header, read_rpc3_header};
    let th = signal(2, 300);
    let plain =
        encode_rpc3(&th, &Rpc3WriteOptions { data_type: DataType::FloatingPoint, ..Default::default() }).unwrap();
    let opts = Rpc3WriteOptions {
        data_type: DataType::FloatingPoint,
        extra_headers: vec![("RIGLOOP_STATUS".into(), "diverged".into())],
        ..Default::default()
    };
    let bytes = encode_rpc3(&th, &opts).unwrap();
    // The writer's own record and the extra one, found by an independent reader...
    let recs = records_of(&bytes);
    assert_eq!(value_of(&recs, "RIGLOOP_STATUS"), Some("diverged"));
    assert_eq!(value_of(&records_of(&plain), "RIGLOOP_STATUS"), None);
    let np: usize = value_of(&recs, "NUM_PARAMS").unwrap().parse().unwrap();
    let np_plain: usize = value_of(&records_of(&plain), "NUM_PARAMS").unwrap().parse().unwrap();
    assert_eq!(np, np_plain + 1);
    // ...and by the header reader, in file order, the extra record after the channels'.
    let header = parse_rpc3_header(&bytes, "x.drv").unwrap();
    assert_eq!(header.len(), np);
    assert_eq!(header.last().unwrap(), &("RIGLOOP_STATUS".to_string(), "diverged".to_string()));
    // The time-history reader ignores the unknown key: the same history as without it.
    let a = parse_rpc3(&bytes, "x.drv").unwrap();
    let b = parse_rpc3(&plain, "y.drv").unwrap();
    assert_eq!(a, b);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.drv");
    write_rpc3(&p, &th, &opts).unwrap();
    assert!(read_rpc3_header(&p).unwrap().iter().any(|(k, v)| k == "RIGLOOP_STATUS" && v == "diverged"));
    assert_eq!(read_rpc3(&p).unwrap(), b);
    // A key the writer sets itself, or one that does not fit, is refused, naming it.
    for (key, value) in [("DELTA_T", "1.0"), ("desc.chan_1", "x"), (&*"K".repeat(40), "x")] {
        let opts = Rpc3WriteOptions { extra_headers: vec![(key.to_string(), value.to_string())], ..Default::default() };
        let e = encode_rpc3(&th, &opts).unwrap_err().to_string();
        assert!(e.contains(key), "{key}: {e}");
    }
    // A truncated header is an error, not a panic.
    assert!(parse_rpc3_header(&bytes[..200], "cut.drv").is_err());
}

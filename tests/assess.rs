//! `rigloop assess TARGET RESPONSE`: exit 0 when every channel passes, 1 when some fail, 2 with
//! one sentence naming the file and the channel on bad input (docs/cli.md).

use rigloop_formats::rpc3::{write_rpc3, DataType, Rpc3WriteOptions};
use rigloop_formats::{ChannelInfo, TimeHistory, TimeType};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn rigloop() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_rigloop"))
}

/// A deterministic road-like signal: a few sines plus a splitmix-style pseudo-random part.
fn signal(n: usize, dt: f64, seed: u64) -> Vec<f64> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|i| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let r = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            let t = i as f64 * dt;
            (2.0 * std::f64::consts::PI * 1.3 * t).sin()
                + 0.5 * (2.0 * std::f64::consts::PI * 7.1 * t + 0.4).sin()
                + 0.3 * r
        })
        .collect()
}

fn history(dt: f64, names: &[&str], data: Vec<Vec<f64>>) -> TimeHistory {
    TimeHistory {
        dt,
        channels: names.iter().map(|n| ChannelInfo::new(*n, "N")).collect(),
        data,
        time_type: TimeType::Response,
    }
}

fn write(dir: &Path, file: &str, th: &TimeHistory) -> PathBuf {
    let p = dir.join(file);
    let opts = Rpc3WriteOptions { data_type: DataType::FloatingPoint, ..Default::default() };
    write_rpc3(&p, th, &opts).unwrap();
    p
}

fn pair(n: usize, dt: f64) -> Vec<Vec<f64>> {
    vec![signal(n, dt, 1), signal(n, dt, 2).iter().map(|v| 0.2 * v).collect()]
}

fn assess(target: &Path, response: &Path, extra: &[&str]) -> Output {
    Command::new(rigloop()).arg("assess").arg(target).arg(response).args(extra).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("stdout is not one JSON object ({e}): {}", stderr(o)))
}

#[test]
fn identical_files_pass_with_damage_ratio_one() {
    let dir = tempfile::tempdir().unwrap();
    let th = history(0.01, &["z", "zu"], pair(4096, 0.01));
    let t = write(dir.path(), "target.rsp", &th);
    let r = write(dir.path(), "response.rsp", &th);
    let o = assess(&t, &r, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.lines().last().unwrap().starts_with("PASS"), "{text}");
    assert_eq!(text.matches("PASS").count(), 3, "a row per channel and the verdict line: {text}");

    let o = assess(&t, &r, &["--json", "--max-rms-error", "0.001", "--max-psd-error-db", "0.01"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["pass"], true);
    assert_eq!(v["samples"], 4096);
    assert_eq!(v["dt"], 0.01);
    let chans = v["channels"].as_array().unwrap();
    assert_eq!(chans.len(), 2);
    assert_eq!(chans[0]["name"], "z");
    for c in chans {
        let damage = c["figures"]["damage"].as_array().unwrap();
        assert_eq!(damage.len(), 3);
        for d in damage {
            assert_eq!(d["ratio"].as_f64(), Some(1.0), "{d}");
        }
        assert_eq!(c["figures"]["rms_error_percent"].as_f64(), Some(0.0));
        assert_eq!(c["verdict"]["pass"], true);
        // damage x3, rms, psd
        assert_eq!(c["verdict"]["criteria"].as_array().unwrap().len(), 5);
    }
}

#[test]
fn a_response_ten_percent_high_fails_the_damage_band() {
    let dir = tempfile::tempdir().unwrap();
    let data = pair(4096, 0.01);
    let t = write(dir.path(), "target.rsp", &history(0.01, &["z", "zu"], data.clone()));
    // By name in the other order, z scaled by 1.1, zu unchanged.
    let scaled = vec![data[1].clone(), data[0].iter().map(|v| 1.1 * v).collect()];
    let r = write(dir.path(), "response.rsp", &history(0.01, &["ZU", "Z"], scaled));
    let o = assess(&t, &r, &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    let last = text.lines().last().unwrap();
    assert!(last.starts_with("FAIL: 1 of 2") && last.contains("'z'") && last.contains("m=8"), "{text}");

    let o = assess(&t, &r, &["--json"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["pass"], false);
    let z = &v["channels"][0];
    assert_eq!(z["name"], "z");
    assert_eq!(z["verdict"]["pass"], false);
    for (d, m) in z["figures"]["damage"].as_array().unwrap().iter().zip([3, 5, 8]) {
        let want = 1.1f64.powi(m);
        assert!((d["ratio"].as_f64().unwrap() - want).abs() < 1e-4 * want, "{d} vs {want}");
    }
    assert_eq!(v["channels"][1]["verdict"]["pass"], true);
    // A wider band lets it through.
    let o = assess(&t, &r, &["--damage-band", "0.5,2.5"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// Runs assess on a bad pair: exit 2, one sentence naming `file` and `channel`, and with
/// --json the error object.
fn bad(target: &Path, response: &Path, file: &str, channel: &str) -> String {
    let o = assess(target, response, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains(file) && e.contains(&format!("'{channel}'")), "must name {file} and '{channel}': {e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    let o = assess(target, response, &["--json"]);
    assert_eq!(o.status.code(), Some(2));
    let v = json(&o);
    assert_eq!(v["exit_code"], 2);
    assert!(v["message"].as_str().unwrap().contains(file), "{v}");
    e
}

#[test]
fn bad_input_exits_2_naming_the_file_and_the_channel() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let t = write(d, "target.rsp", &history(0.01, &["z", "zu"], pair(2048, 0.01)));

    let r = write(d, "slow.rsp", &history(0.02, &["z", "zu"], pair(2048, 0.02)));
    let e = bad(&t, &r, "slow.rsp", "z");
    assert!(e.contains("0.02") && e.contains("0.01"), "{e}");

    let r = write(d, "short.rsp", &history(0.01, &["z", "zu"], pair(2000, 0.01)));
    let e = bad(&t, &r, "short.rsp", "z");
    assert!(e.contains("2000") && e.contains("2048"), "{e}");

    let r = write(d, "renamed.rsp", &history(0.01, &["z_body", "zu"], pair(2048, 0.01)));
    let e = bad(&t, &r, "renamed.rsp", "z");
    assert!(e.contains("target.rsp") && e.contains("'z_body'"), "names both files' channels: {e}");

    // A NaN: written as a marker value, then patched into the float data section.
    let mut data = pair(2048, 0.01);
    data[1][7] = 12345.5;
    let r = write(d, "nan.rsp", &history(0.01, &["z", "zu"], data));
    let mut bytes = std::fs::read(&r).unwrap();
    let marker = 12345.5f32.to_le_bytes();
    let at = bytes.windows(4).rposition(|w| w == marker).expect("marker");
    bytes[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&r, bytes).unwrap();
    let e = bad(&t, &r, "nan.rsp", "zu");
    assert!(e.contains("sample 7") && e.contains("NaN"), "{e}");

    // In a CSV the reader finds it: line and column, and assess names the column's channel.
    let mut csv = String::from("time,z,zu\n");
    for i in 0..2048 {
        let zu = if i == 9 { "NaN".to_string() } else { format!("{}", (i as f64 * 0.3).sin()) };
        csv += &format!("{},{},{zu}\n", i as f64 * 0.01, (i as f64 * 0.1).sin());
    }
    let r = d.join("nan.csv");
    std::fs::write(&r, csv).unwrap();
    let e = bad(&t, &r, "nan.csv", "zu");
    assert!(e.contains("line 11") && e.contains("column 3"), "{e}");

    let mut data = pair(2048, 0.01);
    data[0] = vec![1.5; 2048];
    let c = write(d, "constant.rsp", &history(0.01, &["z", "zu"], data));
    let e = bad(&c, &t, "constant.rsp", "z");
    assert!(e.contains("constant"), "{e}");
}

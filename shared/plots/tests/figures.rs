//! End-to-end tests of the figures through the public API: every SVG is well formed,
//! carries its labels and survives empty, NaN and non-positive data.
//!
//! Set PLOTS_EXAMPLE_DIR to keep the SVGs for looking at.

use std::path::{Path, PathBuf};

use rigloop_plots::{
    plot_convergence, plot_drive_vs_force, plot_frf, plot_latency, plot_lateness_sweep, plot_overlay, plot_soak,
    PlotError,
};

fn read_svg(path: &Path) -> String {
    let s = std::fs::read_to_string(path).expect("svg written");
    let t = s.trim();
    assert!(t.starts_with("<svg"), "does not start with <svg: {}", &t[..t.len().min(80)]);
    assert!(t.ends_with("</svg>"), "does not end with </svg>");
    assert_eq!(s.matches("<text").count(), s.matches("</text>").count());
    assert!(!s.contains("NaN"), "NaN leaked into the SVG");
    s
}

fn has_line(s: &str) -> bool {
    s.contains("<polyline") || s.contains("<path")
}

/// Keeps example SVGs for looking at when PLOTS_EXAMPLE_DIR is set.
fn out_dir() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = std::env::var_os("PLOTS_EXAMPLE_DIR").map(PathBuf::from).unwrap_or_else(|| tmp.path().to_path_buf());
    std::fs::create_dir_all(&dir).unwrap();
    (tmp, dir)
}

fn channels() -> Vec<String> {
    vec!["fz_front_left".into(), "fx_rear".into(), "my_pitch".into()]
}

#[test]
fn convergence_has_labels_lines_and_tolerance() {
    let (_tmp, dir) = out_dir();
    let path = dir.join("convergence.svg");
    let history: Vec<(u32, Vec<f64>)> = (0..12)
        .map(|i| {
            let k = f64::from(i);
            (i, vec![80.0 * 0.6f64.powf(k), 50.0 * 0.7f64.powf(k), 30.0 * 0.8f64.powf(k) + 1.0])
        })
        .collect();
    let united: Vec<(u32, f64)> =
        history.iter().map(|(i, v)| (*i, (v.iter().map(|e| e * e).sum::<f64>() / 3.0).sqrt())).collect();
    plot_convergence(&path, "Convergence — thesis-4dof-nl", &channels(), &history, &united, 5.0).unwrap();
    let s = read_svg(&path);
    for label in channels().iter().map(String::as_str).chain([
        "iteration",
        "error %",
        "united",
        "tolerance 5%",
        "Convergence — thesis-4dof-nl",
    ]) {
        assert!(s.contains(label), "missing label {label}");
    }
    assert!(has_line(&s));
}

#[test]
fn convergence_empty_nan_and_nonpositive_give_valid_svg() {
    let (_tmp, dir) = out_dir();
    let path = dir.join("convergence_empty.svg");
    plot_convergence(&path, "empty", &[], &[], &[], 5.0).unwrap();
    assert!(read_svg(&path).contains("no data"));

    let path = dir.join("convergence_bad.svg");
    let history = vec![(0, vec![f64::NAN, 0.0]), (1, vec![-3.0, f64::INFINITY])];
    plot_convergence(&path, "bad", &channels(), &history, &[(0, f64::NAN)], f64::NAN).unwrap();
    assert!(read_svg(&path).contains("no data"));

    // A single plottable point still draws (marker), with partial NaNs around it.
    let path = dir.join("convergence_one.svg");
    let history = vec![(3, vec![f64::NAN, 12.0])];
    plot_convergence(&path, "one", &channels(), &history, &[], 0.0).unwrap();
    let s = read_svg(&path);
    assert!(!s.contains("no data"));
    assert!(s.contains("<circle"));
}

fn long_signal(n: usize) -> (Vec<f64>, Vec<f64>) {
    let target: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / 512.0;
            (t * 3.1).sin() * 2.0 + (t * 17.0).sin() * 0.5
        })
        .collect();
    let response: Vec<f64> =
        target.iter().enumerate().map(|(i, v)| v * 0.97 + 0.02 * ((i as f64) * 0.01).cos()).collect();
    (target, response)
}

#[test]
fn overlay_long_signal_is_small_and_labelled() {
    let (_tmp, dir) = out_dir();
    let path = dir.join("overlay.svg");
    let (mut target, response) = long_signal(65_536);
    target[40_000] = 9.0; // a single-sample peak must survive decimation
    plot_overlay(&path, "Overlay — fz_front_left", "fz_front_left", "kN", 1.0 / 512.0, &target, &response).unwrap();
    let s = read_svg(&path);
    assert!(s.len() < 1_000_000, "svg is {} bytes", s.len());
    for label in ["fz_front_left", "kN", "time (s)", "target", "response", "difference"] {
        assert!(s.contains(label), "missing label {label}");
    }
    assert!(has_line(&s));
    // The peak is 9 where everything else stays within ±2.5: the target's line must reach well
    // above the response's (SVG y grows downwards), by about 6.5/5 of the response's height.
    let (target_top, _) = y_extent(&s, TARGET_STROKE);
    let (response_top, response_bottom) = y_extent(&s, RESPONSE_STROKE);
    let gap = response_top - target_top;
    assert!(gap > 0.8 * (response_bottom - response_top), "the peak was lost: {gap} px above the response");
}

/// Stroke colours of an overlay's target and response lines (the first two palette colours).
const TARGET_STROKE: &str = "#1F77B4";
const RESPONSE_STROKE: &str = "#FF7F0E";

/// The smallest and largest y of the data lines drawn in `stroke` (case-insensitive): polylines
/// of more than two points, which leaves out the legend's swatches.
fn y_extent(svg: &str, stroke: &str) -> (f64, f64) {
    let mut ys = Vec::new();
    for line in svg.split("<polyline").skip(1) {
        let line = &line[..line.find("/>").unwrap_or(line.len())];
        if !line.to_ascii_uppercase().contains(&format!("STROKE=\"{}\"", stroke.to_ascii_uppercase())) {
            continue;
        }
        let Some(points) = line.split("points=\"").nth(1).and_then(|p| p.split('"').next()) else { continue };
        let line_ys: Vec<f64> =
            points.split_whitespace().filter_map(|xy| xy.split(',').nth(1)?.parse::<f64>().ok()).collect();
        if line_ys.len() > 2 {
            ys.extend(line_ys);
        }
    }
    assert!(!ys.is_empty(), "no polyline drawn in {stroke}");
    (ys.iter().copied().fold(f64::INFINITY, f64::min), ys.iter().copied().fold(f64::NEG_INFINITY, f64::max))
}

#[test]
fn overlay_empty_nan_and_mismatched_lengths() {
    let (_tmp, dir) = out_dir();
    let path = dir.join("overlay_empty.svg");
    plot_overlay(&path, "empty", "ch", "kN", 0.001, &[], &[]).unwrap();
    assert_eq!(read_svg(&path).matches("no data").count(), 2);

    let path = dir.join("overlay_nan.svg");
    let target = [1.0, f64::NAN, 3.0, 4.0, f64::INFINITY, 2.0];
    let response = [1.0, 2.0, f64::NAN];
    plot_overlay(&path, "nan", "ch", "", f64::NAN, &target, &response).unwrap();
    let s = read_svg(&path);
    assert!(s.contains("sample"));
    assert!(has_line(&s));
    assert!(s.contains("<circle"), "isolated samples are drawn as dots");
}

/// One FRF (output/input pair) as the plot takes it.
struct Frf {
    output: String,
    input: String,
    freq_hz: Vec<f64>,
    magnitude: Vec<f64>,
    phase_deg: Vec<f64>,
    coherence: Vec<f64>,
}

fn example_frf() -> Frf {
    let freq_hz: Vec<f64> = (0..400).map(|i| 0.25 * f64::from(i)).collect();
    let (f0, zeta) = (12.0, 0.08);
    let mut magnitude = Vec::new();
    let mut phase_deg = Vec::new();
    let mut coherence = Vec::new();
    for &f in &freq_hz {
        let r = f / f0;
        let re = 1.0 - r * r;
        let im = 2.0 * zeta * r;
        magnitude.push(2.5 / (re * re + im * im).sqrt());
        phase_deg.push(-im.atan2(re).to_degrees());
        coherence.push(if f < 2.0 { 0.5 + 0.2 * f } else { 0.98 - 0.003 * (f - 40.0).max(0.0) });
    }
    Frf { output: "fz_front_left".into(), input: "act_1".into(), freq_hz, magnitude, phase_deg, coherence }
}

#[test]
fn frf_has_three_panels_and_labels() {
    let (_tmp, dir) = out_dir();
    let path = dir.join("frf.svg");
    let mut f = example_frf();
    f.magnitude[0] = 0.0; // skipped on the log axis
    f.magnitude[5] = -1.0;
    f.phase_deg[7] = f64::NAN;
    plot_frf(
        &path,
        "FRF — fz_front_left / act_1",
        &f.output,
        &f.input,
        &f.freq_hz,
        &f.magnitude,
        &f.phase_deg,
        &f.coherence,
    )
    .unwrap();
    let s = read_svg(&path);
    for label in ["frequency (Hz)", "magnitude", "phase (deg)", "coherence", "fz_front_left", "act_1"] {
        assert!(s.contains(label), "missing label {label}");
    }
    assert!(s.matches("<polyline").count() >= 3);
}

#[test]
fn frf_empty_gives_no_data_panels() {
    let (_tmp, dir) = out_dir();
    let path = dir.join("frf_empty.svg");
    plot_frf(&path, "FRF", "y", "u", &[], &[], &[], &[]).unwrap();
    assert_eq!(read_svg(&path).matches("no data").count(), 3);
    let path = dir.join("frf_bad.svg");
    plot_frf(&path, "FRF", "y", "u", &[1.0, 2.0], &[0.0, -1.0], &[f64::NAN], &[0.5, 0.6]).unwrap();
    let s = read_svg(&path);
    assert_eq!(s.matches("no data").count(), 2, "only coherence is plottable");
}

#[test]
fn drive_vs_force_has_labels() {
    let (_tmp, dir) = out_dir();
    let path = dir.join("drive_vs_force.svg");
    let (force, drive) = long_signal(20_000);
    plot_drive_vs_force(&path, "Drive vs force — act_1", "act_1", "kN", 1.0 / 512.0, &drive, &force).unwrap();
    let s = read_svg(&path);
    for label in ["act_1", "drive", "true force", "force − drive", "time (s)", "kN"] {
        assert!(s.contains(label), "missing label {label}");
    }
    assert!(has_line(&s));
    let path = dir.join("drive_empty.svg");
    plot_drive_vs_force(&path, "", "act_1", "kN", 0.0, &[], &[f64::NAN]).unwrap();
    assert!(read_svg(&path).contains("no data"));
}

fn latency_series() -> Vec<(String, Vec<(f64, f64)>)> {
    let dist = |scale: f64| -> Vec<(f64, f64)> {
        let mut v: Vec<(f64, f64)> = (0..=60)
            .map(|k| {
                let p = 100.0 * (1.0 - 10f64.powf(-f64::from(k) / 12.0));
                (p, scale * (1.0 + 0.3 * f64::from(k)).powf(1.6))
            })
            .collect();
        v.push((100.0, scale * 400.0));
        v
    };
    vec![("loop_step".to_string(), dist(8_000.0)), ("ipc_roundtrip".to_string(), dist(1_500.0))]
}

#[test]
fn latency_has_percentile_ticks_and_legend() {
    let (_tmp, dir) = out_dir();
    let path = dir.join("latency.svg");
    plot_latency(&path, "Latency — loop", &latency_series()).unwrap();
    let s = read_svg(&path);
    for label in ["percentile", "latency (µs)", "50%", "90%", "99%", "99.9%", "99.99%", "loop_step", "ipc_roundtrip"] {
        assert!(s.contains(&format!(">{label}<")) || s.contains(label), "missing label {label}");
    }
    assert!(s.contains("\n99.999%\n"), "five nines in data");
    assert!(!s.contains("\n99.9999%\n"), "axis ends at the data's nines");
    assert!(has_line(&s));
}

#[test]
fn latency_empty_and_bad_values() {
    let (_tmp, dir) = out_dir();
    let path = dir.join("latency_empty.svg");
    plot_latency(&path, "Latency", &[]).unwrap();
    assert!(read_svg(&path).contains("no data"));
    let path = dir.join("latency_bad.svg");
    let bad = vec![("h".to_string(), vec![(f64::NAN, 1.0), (50.0, 0.0), (150.0, 10.0), (-1.0, 5.0), (90.0, -4.0)])];
    plot_latency(&path, "Latency", &bad).unwrap();
    assert!(read_svg(&path).contains("no data"));
}

#[test]
fn write_error_names_the_file() {
    let path = Path::new("/nonexistent-dir-for-rigloop-plots/x.svg");
    let err = plot_latency(path, "t", &latency_series()).unwrap_err();
    assert!(matches!(err, PlotError::Io { .. }));
    assert!(err.to_string().contains("/nonexistent-dir-for-rigloop-plots/x.svg"));
}

#[test]
fn soak_has_both_panels_and_survives_long_and_bad_series() {
    let (_tmp, dir) = out_dir();
    let path = dir.join("soak.svg");
    // a long memory series (decimated) and a short latency one
    let mem: Vec<(f64, f64)> = (0..50_000).map(|i| (i as f64 / 600.0, 20.0 + (i % 7) as f64 * 0.01)).collect();
    let memory = vec![("rigloop-plant".to_string(), mem), ("soak".to_string(), vec![(0.0, 5.0), (80.0, 5.1)])];
    let latency = vec![
        ("p50".to_string(), vec![(1.0, 20_000.0), (2.0, 21_000.0), (3.0, f64::NAN)]),
        ("p99.9".to_string(), vec![(1.0, 90_000.0), (2.0, 0.0), (3.0, 95_000.0)]),
    ];
    plot_soak(&path, "soak — 1 h", &memory, &latency).unwrap();
    let s = read_svg(&path);
    for label in ["resident memory (MiB)", "drive latency (µs)", "rigloop-plant", "soak", "p99.9", "(min)"] {
        assert!(s.contains(label), "missing label {label}");
    }
    assert!(has_line(&s));
    assert!(s.len() < 1_000_000, "decimated: {} bytes", s.len());
    let path = dir.join("soak_empty.svg");
    plot_soak(&path, "soak", &[], &[]).unwrap();
    assert!(read_svg(&path).contains("no data"));
}

#[test]
fn lateness_sweep_has_log_axes_legend_and_skips_bad_points() {
    let (_tmp, dir) = out_dir();
    let path = dir.join("sweep.svg");
    let tail = vec![(0.5, 180_000.0), (4.0, 4_000.0), (128.0, 9_000.0), (f64::NAN, 1.0), (8.0, 0.0)];
    let median = vec![(0.5, 900.0), (4.0, 4_500.0), (128.0, 8_800.0)];
    let lines = vec![
        (0, ("2 kHz p99.9".to_string(), tail, false)),
        (0, ("2 kHz p50".to_string(), median, true)),
        (1, ("10 kHz p99.9".to_string(), vec![(0.1, 60_000.0), (0.8, 1_050.0)], false)),
    ];
    plot_lateness_sweep(&path, "Paced lateness", &lines).unwrap();
    let s = read_svg(&path);
    for label in ["block period (ms)", "paced lateness (µs)", "2 kHz p99.9", "2 kHz p50", "10 kHz p99.9"] {
        assert!(s.contains(label), "missing label {label}");
    }
    assert!(has_line(&s));
    let path = dir.join("sweep_empty.svg");
    plot_lateness_sweep(&path, "Paced lateness", &[]).unwrap();
    assert!(read_svg(&path).contains("no data"));
}

//! Speed check (not a test, nothing asserted): every channel figure and verdict for 4 channels of
//! 2^20 samples, then a 30-line fatigue damage spectrum of one channel, timed separately.
//!
//! The signals are random-phase multisines made deterministically (SplitMix64 phases, a flat
//! amplitude spectrum over 1-100 Hz, one inverse real FFT per signal); each response is its
//! target through a mildly wrong "rig" (a gain ripple of +-10 % over frequency) plus a little
//! noise. Run with `cargo run --release -p rigloop-durability --example speed`.

use std::time::Instant;

use num_complex::Complex;
use realfft::RealFftPlanner;
use rigloop_durability::{
    channel_figures, evaluate, evenly_spaced_levels, fatigue_damage_spectrum, level_crossings, log_spaced_frequencies,
    rainflow, signal_stats, welch_psd, AcceptanceCriteria, FigureSettings, DEFAULT_Q,
};

const N: usize = 1 << 20;
const DT: f64 = 1.0 / 1024.0;
const CHANNELS: usize = 4;
const REPEATS: usize = 5;

struct SplitMix(u64);

impl SplitMix {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Target and response of one channel.
fn channel(seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = SplitMix(seed);
    let mut planner = RealFftPlanner::<f64>::new();
    let inverse = planner.plan_fft_inverse(N);
    let df = 1.0 / (N as f64 * DT);
    let mut spec_t = inverse.make_input_vec();
    let mut spec_y = inverse.make_input_vec();
    for (k, (t, y)) in spec_t.iter_mut().zip(spec_y.iter_mut()).enumerate() {
        let f = k as f64 * df;
        if (1.0..=100.0).contains(&f) {
            let ph = 2.0 * std::f64::consts::PI * rng.uniform();
            let c = Complex::from_polar(1.0, ph);
            *t = c;
            let rig = 1.0 + 0.1 * (f / 7.0 + seed as f64).sin();
            let noise = Complex::from_polar(0.05 * rng.uniform(), 2.0 * std::f64::consts::PI * rng.uniform());
            *y = c * rig + noise;
        }
    }
    let mut t = inverse.make_output_vec();
    let mut y = inverse.make_output_vec();
    inverse.process(&mut spec_t, &mut t).expect("sizes from the plan");
    inverse.process(&mut spec_y, &mut y).expect("sizes from the plan");
    (t, y)
}

fn main() {
    let t0 = Instant::now();
    let channels: Vec<(Vec<f64>, Vec<f64>)> = (0..CHANNELS as u64).map(|s| channel(s + 1)).collect();
    println!("generated {CHANNELS} channels x 2 signals x {N} samples in {:.3} s", t0.elapsed().as_secs_f64());

    let mut settings = FigureSettings::new(DT);
    settings.segment_len = 1024;
    settings.band_edges = vec![1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0];
    settings.psd_range = Some([1.0, 100.0]);
    let criteria = AcceptanceCriteria {
        damage_ratio: Some([0.8, 1.25]),
        slope_bands: Vec::new(),
        max_rms_error_percent: Some(15.0),
        max_psd_error_db: Some(3.0),
        peak_ratio: Some([0.8, 1.25]),
    };

    let mut times = Vec::new();
    let mut last = Vec::new();
    for _ in 0..REPEATS {
        let start = Instant::now();
        last = channels
            .iter()
            .map(|(t, y)| {
                let f = channel_figures(t, y, &settings).expect("valid signals");
                let v = evaluate(&criteria, &f);
                (f, v)
            })
            .collect();
        times.push(start.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    for (i, (f, v)) in last.iter().enumerate() {
        let ratios: Vec<String> = f.damage.iter().map(|d| format!("m{}={:.3}", d.slope, d.ratio)).collect();
        println!(
            "channel {i}: rms error {:.2} %, damage {}, max |PSD error| {:.2} dB at {:.1} Hz, peak ratio {:.3}, r {:.4}: {}",
            f.rms_error_percent,
            ratios.join(" "),
            f.psd_max_abs_error_db,
            f.psd_worst_line.frequency,
            f.peak_ratio,
            f.correlation.unwrap_or(f64::NAN),
            if v.pass { "pass" } else { "fail" }
        );
    }
    println!(
        "all figures + verdicts, {CHANNELS} channels of 2^20 samples: min {:.3} s, median {:.3} s, max {:.3} s over {REPEATS} runs",
        times[0],
        times[REPEATS / 2],
        times[REPEATS - 1]
    );

    // Where the time goes, for one signal of 2^20 samples.
    let x = &channels[0].0;
    let stage = |name: &str, f: &dyn Fn()| {
        let start = Instant::now();
        f();
        println!("  {name}: {:.1} ms", 1e3 * start.elapsed().as_secs_f64());
    };
    println!("one signal of 2^20 samples:");
    stage("rainflow", &|| {
        std::hint::black_box(rainflow(x).expect("valid"));
    });
    stage("Welch PSD (1024-sample segments)", &|| {
        std::hint::black_box(welch_psd(x, DT, 1024).expect("valid"));
    });
    stage("signal stats", &|| {
        std::hint::black_box(signal_stats(x).expect("valid"));
    });
    let levels = evenly_spaced_levels(x, 32).expect("valid");
    stage("32-level crossings", &|| {
        std::hint::black_box(level_crossings(x, &levels).expect("valid"));
    });

    let fns = log_spaced_frequencies(1.0, 100.0, 30).expect("valid range");
    let start = Instant::now();
    let fds = fatigue_damage_spectrum(&channels[0].0, DT, &fns, DEFAULT_Q, 5.0).expect("valid signal");
    let el = start.elapsed().as_secs_f64();
    let peak = fds.damage.iter().cloned().fold(0.0, f64::max);
    println!("FDS, 30 oscillators (1-100 Hz, Q 10, m 5) of one 2^20-sample signal: {el:.3} s (peak damage {peak:.3e})");
}

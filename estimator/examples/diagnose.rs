//! Where does the remaining error sit? Runs a built-in scenario (with `key=value` overrides) on
//! the simulated rig and breaks the final response error and the final drive's error against the
//! true force down by channel, frequency band and time segment of the cycle.
//!
//! `cargo run --release -p rigloop-estimator --example diagnose -- thesis-4dof-nl [key=value ...]`
//! (a path ending in `.toml` runs that scenario file instead of a built-in scenario; `-key`
//! removes a key, e.g. `-iteration.gain`).

#[path = "../tests/common/mod.rs"]
mod common;

use rigloop_estimator::spectrum::CycleFft;
use rigloop_scenario::builtin::load_builtin;
use rigloop_scenario::scenario::{Override, Scenario};

fn energy_split(name: &str, reference: &[f64], actual: &[f64], channels: usize, n: usize, dt: f64) {
    let mut fft = CycleFft::new(n);
    let lines = fft.lines();
    let bands = [(0.0, 2.0), (2.0, 5.0), (5.0, 10.0), (10.0, 20.0), (20.0, 51.0)];
    let tail = [1usize, 5, 20];
    for c in 0..channels {
        let e: Vec<f64> = (0..n).map(|t| reference[t * channels + c] - actual[t * channels + c]).collect();
        let r2: f64 = (0..n).map(|t| reference[t * channels + c].powi(2)).sum();
        let e2: f64 = e.iter().map(|x| x * x).sum();
        let mut spec = vec![num_complex::Complex64::new(0.0, 0.0); lines];
        fft.forward_channel(&e, 1, 0, &mut spec);
        let mut band_e = vec![0.0; bands.len()];
        for (k, s) in spec.iter().enumerate() {
            let f = k as f64 / (n as f64 * dt);
            let w = if k == 0 || (n.is_multiple_of(2) && k == lines - 1) { 1.0 } else { 2.0 };
            for (b, (lo, hi)) in bands.iter().enumerate() {
                if f >= *lo && f < *hi {
                    band_e[b] += w * s.norm_sqr() / n as f64;
                }
            }
        }
        let seg = |a: usize, b: usize| e[a..b].iter().map(|x| x * x).sum::<f64>();
        let ref_peak = (0..n).map(|t| reference[t * channels + c].abs()).fold(0.0, f64::max);
        let act_peak = (0..n).map(|t| actual[t * channels + c].abs()).fold(0.0, f64::max);
        let argmax =
            (0..n).max_by(|a, b| actual[a * channels + c].abs().total_cmp(&actual[b * channels + c].abs())).unwrap();
        print!(
            "{name}[{c}] error {:.3} %  peak ratio {:.2} (at sample {argmax}/{n})  bands",
            100.0 * (e2 / r2).sqrt(),
            act_peak / ref_peak
        );
        for (b, (lo, hi)) in bands.iter().enumerate() {
            print!(" {lo}-{hi}Hz:{:.0}%", 100.0 * band_e[b] / e2);
        }
        let q = n / 20;
        print!(
            " | first5%:{:.0}% middle:{:.0}% last5%:{:.0}%",
            100.0 * seg(0, q) / e2,
            100.0 * seg(q, n - q) / e2,
            100.0 * seg(n - q, n) / e2
        );
        for k in tail {
            print!(" last{k}:{:.0}%", 100.0 * seg(n - k, n) / e2);
        }
        println!("  without last 5: {:.3} %", 100.0 * (seg(0, n - 5) / r2).sqrt());
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().expect("scenario name");
    // `key=value` sets a key, `-key` removes it (so the product default applies).
    let overrides: Vec<Override> = args[1..]
        .iter()
        .map(|a| match a.strip_prefix('-') {
            Some(key) => Override::parse_unset(key).expect("-key"),
            None => Override::parse_set(a).expect("key=value"),
        })
        .collect();
    let s = if name.ends_with(".toml") {
        let text = std::fs::read_to_string(name).expect("scenario file");
        Scenario::from_toml_str(&text, name, &overrides).expect("scenario")
    } else {
        load_builtin(name, &overrides).expect("scenario")
    };
    let r = common::run(&s);
    let (setup, _, truths) = common::prepare_with_truths(&s).unwrap();
    println!(
        "{name}: law {} status {} after {} cycles (best {}), errors {:?}, force errors {:?}",
        r.law.as_str(),
        r.status.as_str(),
        r.iterations,
        r.best_iteration,
        r.error_pct,
        r.force_error_pct
    );
    println!("noise floor {:?}, drive peak ratio {:?}", r.noise_floor_pct, r.drive_peak_ratio);
    let hist: Vec<String> = r.history.iter().map(|h| format!("{:.2}", h.united_error_pct)).collect();
    println!("united error per cycle: {}", hist.join(" "));
    let (n, dt) = (setup.n, setup.dt);
    energy_split("response", &setup.target.values, &r.final_response, setup.n_out, n, dt);
    if let Some(c) = &truths.clean {
        energy_split("clean", c, &r.final_response, setup.n_out, n, dt);
    }
    if let Some(f) = &truths.force {
        energy_split("drive", f, &r.final_drive, setup.n_in, n, dt);
        let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        println!("drive rms {:.1}, force rms {:.1}", rms(&r.final_drive), rms(f));
        let m = setup.n_in;
        let tail = |x: &[f64]| x[x.len() - 4 * m..].iter().map(|v| format!("{v:.0}")).collect::<Vec<_>>().join(" ");
        println!("last 4 drive samples {} / force {}", tail(&r.final_drive), tail(f));
    }
}

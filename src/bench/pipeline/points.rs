//! What the sweep measures, planned before it runs: the options of `bench pipeline`, their
//! parsers, and the paced points in run order (pure functions).

use std::path::PathBuf;

/// The scenario the paced sweep runs: the cubic half car (2 inputs, 4 outputs), the product's
/// default scenario, with `dt`, `block` and `samples` set per point and one drive cycle.
pub const SWEEP_SCENARIO: &str = "thesis-4dof-nl";

/// The model presets of the free-mode part and the built-in scenario that runs each.
pub const FREE_PRESETS: [(&str, &str); 4] = [
    ("sdof", "thesis-1dof-nl-random"),
    ("quarter-car", "thesis-2dof-nl"),
    ("half-car", "thesis-4dof-nl"),
    ("full-car", "full-car-nl"),
];

/// What to measure (the command line of `bench pipeline`).
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Sample rates, Hz.
    pub rates_hz: Vec<f64>,
    /// Block sizes, samples.
    pub blocks: Vec<u32>,
    /// `--rt` settings to run each point with (false, true or both).
    pub rt: Vec<bool>,
    /// Length of one play (drive cycle) of a paced point, seconds.
    pub duration_s: f64,
    /// Samples per cycle of each free-mode run (0: no free-mode part).
    pub free_samples: u64,
    /// Where the results, plots and (with `keep_runs`) the points' run directories go.
    pub out: PathBuf,
    /// Keep every point's run directory under `out/points/`.
    pub keep_runs: bool,
    /// No progress on stderr.
    pub quiet: bool,
    /// First run id (16 hex digits) of the points, for tests that check `/dev/shm`; point `i`
    /// uses `run_id + i`.
    pub run_id: Option<u64>,
}

/// One paced point of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Block size, samples.
    pub block: u32,
    /// Run with `--rt`.
    pub rt: bool,
    /// Samples per play: `duration_s * rate` rounded up to whole blocks (at least two blocks).
    pub samples: u64,
}

impl Point {
    /// The block period, seconds.
    pub fn period_s(&self) -> f64 {
        f64::from(self.block) / self.rate_hz
    }

    /// A file-name-safe label, e.g. `2000hz-b8-rt`.
    pub fn label(&self) -> String {
        format!("{}hz-b{}-{}", fmt_num(self.rate_hz), self.block, if self.rt { "rt" } else { "nort" })
    }

    /// The `rigloop run` arguments of this point (without `--out`, `--json`, `--quiet`).
    pub fn run_args(&self) -> Vec<String> {
        let mut a: Vec<String> =
            ["run", "--scenario", SWEEP_SCENARIO, "--mode", "paced", "--pace", "1", "--wait", "spin"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        for kv in [
            format!("dt={:?}", 1.0 / self.rate_hz),
            format!("block={}", self.block),
            format!("samples={}", self.samples),
            "iteration.max_iterations=1".to_string(),
        ] {
            a.push("--set".into());
            a.push(kv);
        }
        if self.rt {
            a.push("--rt".into());
        }
        a
    }
}

/// A number without a trailing `.0` (`2000`, `2500.5`).
pub(super) fn fmt_num(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{}", x as i64)
    } else {
        format!("{x}")
    }
}

/// The paced points of `opts` in run order (rate, then block, then rt), with the samples per play.
pub fn plan(opts: &SweepOptions) -> Vec<Point> {
    let mut points = Vec::new();
    for &rate_hz in &opts.rates_hz {
        for &block in &opts.blocks {
            let per_play = (opts.duration_s * rate_hz).ceil().max(1.0) as u64;
            let b = u64::from(block);
            let samples = per_play.div_ceil(b).max(2) * b;
            for &rt in &opts.rt {
                points.push(Point { rate_hz, block, rt, samples });
            }
        }
    }
    points
}

/// Parses `--rates` (`1k,2k,5000`, Hz; a `k` suffix is kHz).
pub fn parse_rates(s: &str) -> Result<Vec<f64>, String> {
    parse_list(s, "--rates", "sample rate", |item| {
        let (num, mult) = match item.strip_suffix(['k', 'K']) {
            Some(n) => (n, 1000.0),
            None => (item.strip_suffix("Hz").unwrap_or(item), 1.0),
        };
        let x: f64 = num.trim().parse().map_err(|_| format!("--rates: '{item}' is not a sample rate in Hz"))?;
        let hz = x * mult;
        if !(hz.is_finite() && hz > 0.0 && hz <= 1e6) {
            return Err(format!("--rates: '{item}' must be a rate above 0 and at most 1 MHz"));
        }
        Ok(hz)
    })
}

/// Parses a comma-separated list for `flag` with `item` (blank items skipped); at least one
/// `what` must be given.
fn parse_list<T>(s: &str, flag: &str, what: &str, item: impl Fn(&str) -> Result<T, String>) -> Result<Vec<T>, String> {
    let v = s.split(',').map(str::trim).filter(|i| !i.is_empty()).map(item).collect::<Result<Vec<T>, String>>()?;
    if v.is_empty() {
        return Err(format!("{flag}: give at least one {what}"));
    }
    Ok(v)
}

/// Parses `--blocks` (`1,2,4,8`, samples per block, 1 to 65536).
pub fn parse_blocks(s: &str) -> Result<Vec<u32>, String> {
    parse_list(s, "--blocks", "block size", |item| {
        let b: u32 = item.parse().map_err(|_| format!("--blocks: '{item}' is not a whole number of samples"))?;
        if !(1..=65536).contains(&b) {
            return Err(format!("--blocks: '{item}' must be between 1 and 65536 samples"));
        }
        Ok(b)
    })
}

/// Parses `--rt` (`off`, `on` or `both`).
pub fn parse_rt(s: &str) -> Result<Vec<bool>, String> {
    match s {
        "off" => Ok(vec![false]),
        "on" => Ok(vec![true]),
        "both" => Ok(vec![false, true]),
        _ => Err(format!("--rt: '{s}' must be off, on or both")),
    }
}

//! The scenario's keys as types: one struct per section (`[model]`, `[target]`,
//! `[identification]`, `[iteration]`, ...) with its defaults, the enumerations of their string
//! values, and the restoring-force vocabulary of `iteration.structure` ([`Term`], [`Structure`]).
//! Parsing is strict (unknown keys are refused); value ranges are checked by `validate.rs`.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// How each drive cycle is played.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum CycleKind {
    /// Every cycle starts from rest and is measured once.
    #[default]
    Transient,
    /// Every cycle is played `settle_cycles + 1` times from rest; the last repetition is measured.
    Periodic,
}

/// The whole scenario, as written in a file (defaults applied on deserialisation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Scenario name (reported in summaries and run directory names).
    #[serde(default = "default_name")]
    pub name: String,
    /// One line saying what the scenario is for (shown by `rigloop scenarios`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Sample interval and integration step, in seconds (file targets: taken from the file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// Samples per drive cycle (file targets: taken from the file when omitted).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
    /// Samples per IPC block.
    #[serde(default = "default_block")]
    pub block: usize,
    /// Seed of every random choice in the campaign.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Transient or periodic drive cycles.
    #[serde(default)]
    pub cycle: CycleKind,
    /// Lead-in periods before identification and (periodic cycles) before every measured cycle.
    #[serde(default = "default_settle")]
    pub settle_cycles: u32,
    /// The plant model.
    pub model: ModelSpec,
    /// Where the target response comes from.
    #[serde(default)]
    pub target: TargetSpec,
    /// How the FRF is identified.
    #[serde(default)]
    pub identification: IdentificationSpec,
    /// The drive iteration.
    #[serde(default)]
    pub iteration: IterationSpec,
    /// Real-time hardening of `rigloop run` (`[realtime]`).
    #[serde(default, skip_serializing_if = "crate::realtime::RealtimeSpec::is_default")]
    pub realtime: crate::realtime::RealtimeSpec,
    /// Durability acceptance criteria and the stop on them (`[acceptance]`); without it the
    /// figures are still computed every cycle, held to the default damage band, never stopping.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceptance: Option<crate::acceptance::AcceptanceSpec>,
}

fn default_name() -> String {
    "custom".into()
}
fn default_block() -> usize {
    256
}
fn default_seed() -> u64 {
    1
}
fn default_settle() -> u32 {
    1
}

/// A preset or custom lumped-parameter model (`docs/method.md`, plant models).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// `sdof`, `quarter-car`, `half-car` or `full-car`; absent for a custom model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Overrides of the preset's parameters (`<name>_3` is a cubic coefficient).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub params: BTreeMap<String, f64>,
    /// Custom model: names of the generalised coordinates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dofs: Option<Vec<String>>,
    /// Custom model: diagonal mass/inertia per coordinate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<Vec<f64>>,
    /// Custom model: spring-damper elements.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub element: Vec<ElementSpec>,
    /// Custom model: force inputs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub input: Vec<InputSpec>,
    /// Custom model: measured outputs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub output: Vec<OutputSpec>,
    /// Non-smooth elements (asymmetric or tabulated dampers, bump stops, unilateral contacts,
    /// Bouc-Wen hysteresis) added to a preset or custom model (`docs/scenario.md`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub nonsmooth: Vec<NonSmoothSpec>,
    /// An FMU as the plant (`docs/fmu.md`): the FMI 2.0 file, in place of a preset or a
    /// custom model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fmu: Option<PathBuf>,
    /// FMU plant: the FMU's real inputs that are the drive channels, in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<String>,
    /// FMU plant: the FMU's real outputs that are the response channels, in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outputs: Vec<String>,
    /// FMU plant: start values of the FMU's real parameters.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub parameters: BTreeMap<String, f64>,
    /// FMU plant: which FMI interface to use; absent: the one the FMU offers, Model Exchange
    /// when it offers both.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interface: Option<FmuInterface>,
}

/// The FMI interface an FMU plant is run through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FmuInterface {
    /// Model Exchange: rigloop integrates the FMU's derivatives with its fixed-step RK4 at `dt`.
    ModelExchange,
    /// Co-Simulation: one `fmi2DoStep` of `dt` per sample.
    CoSimulation,
}

/// Kind of a non-smooth element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NonSmoothKind {
    /// A damper with compression and rebound coefficients, or a force-velocity table.
    Damper,
    /// A spring that acts only beyond a gap, on either side.
    BumpStop,
    /// A unilateral spring-damper contact (a tyre that can lift off).
    Contact,
    /// Bouc-Wen hysteresis with its internal state `z`.
    BoucWen,
}

impl NonSmoothKind {
    /// The scenario spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            NonSmoothKind::Damper => "damper",
            NonSmoothKind::BumpStop => "bump-stop",
            NonSmoothKind::Contact => "contact",
            NonSmoothKind::BoucWen => "bouc-wen",
        }
    }
}

/// A non-smooth element along a deflection `d`: `between = ["a", "b"]` (`d = q_a - q_b`),
/// `between = ["a"]` (`d = q_a`) or a `coupling` vector (`d = coupling . q`). Negative `d` is
/// compression, positive `d` rebound (extension). Which keys apply depends on `kind`; the plant
/// refuses a key that does not apply, naming it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NonSmoothSpec {
    /// Element name.
    pub name: String,
    /// `damper`, `bump-stop`, `contact` or `bouc-wen`.
    pub kind: NonSmoothKind,
    /// One or two coordinate names: `d = q_a - q_b` or `d = q_a`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub between: Option<Vec<String>>,
    /// Coupling vector (in place of `between`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling: Option<Vec<f64>>,
    /// Damper: coefficient for `d' < 0` (compression).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c_compression: Option<f64>,
    /// Damper: coefficient for `d' > 0` (rebound).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c_rebound: Option<f64>,
    /// Damper: `[velocity, force]` points, velocity strictly increasing (in place of the
    /// coefficients).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<Vec<[f64; 2]>>,
    /// Bump stop, contact, Bouc-Wen: stiffness.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// Contact: damping.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c: Option<f64>,
    /// Bump stop: free travel in compression before the stop (absent: no stop on that side).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gap_compression: Option<f64>,
    /// Bump stop: free travel in rebound before the stop (absent: no stop on that side).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gap_rebound: Option<f64>,
    /// Contact: the static compressive force carried at `d = 0`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preload: Option<f64>,
    /// Bouc-Wen: share of the elastic part, 0 to 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// Bouc-Wen: `A`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a: Option<f64>,
    /// Bouc-Wen: `beta`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
    /// Bouc-Wen: `gamma`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    /// Bouc-Wen: exponent `n`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n: Option<f64>,
}

/// A spring-damper element: force `k d + k_cubic d^3 + c d'` along `coupling . q`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementSpec {
    /// Element name (a preset parameter prefix).
    pub name: String,
    /// Coupling vector `a_e` (one entry per coordinate).
    pub coupling: Vec<f64>,
    /// Linear stiffness.
    pub k: f64,
    /// Cubic stiffness coefficient.
    #[serde(default)]
    pub k_cubic: f64,
    /// Viscous damping.
    #[serde(default)]
    pub c: f64,
}

/// A force input acting on the coordinates through `vector`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputSpec {
    /// Input name.
    pub name: String,
    /// Input vector `b_j`.
    pub vector: Vec<f64>,
}

/// A measured displacement output `s_i . q`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Output (channel) name.
    pub name: String,
    /// Selection vector `s_i`.
    pub vector: Vec<f64>,
    /// Physical unit.
    #[serde(default = "default_unit")]
    pub unit: String,
}

fn default_unit() -> String {
    "m".into()
}

/// Source of the target responses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum TargetSource {
    /// Drive the model with a known road force and record its response.
    #[default]
    Simulated,
    /// Read measured responses from an RPC-III or CSV file.
    File,
}

/// The target: simulated from a road force, or read from a file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// `simulated` or `file`.
    #[serde(default)]
    pub source: TargetSource,
    /// The file for `source = "file"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<PathBuf>,
    /// Road forces: one per input, or one for all inputs.
    #[serde(default = "default_force")]
    pub force: Vec<ForceSpec>,
    /// Measurement noise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseSpec>,
}

impl Default for TargetSpec {
    fn default() -> Self {
        TargetSpec { source: TargetSource::Simulated, file: None, force: default_force(), noise: None }
    }
}

fn default_force() -> Vec<ForceSpec> {
    vec![ForceSpec { kind: ForceKind::Random, amplitude: 1000.0, band: None, frequency: None }]
}

/// Kind of a simulated road force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ForceKind {
    /// Random-phase multisine, equal amplitude on every line in `band` (no DC, no Nyquist).
    Random,
    /// Linear sweep from `band[0]` to `band[1]` over the cycle.
    Chirp,
    /// A cosine at `frequency`.
    Cosine,
}

/// One road force.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSpec {
    /// `random`, `chirp` or `cosine`.
    pub kind: ForceKind,
    /// Peak value.
    pub amplitude: f64,
    /// Frequency band in Hz (random, chirp); default 0 to Nyquist.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band: Option<[f64; 2]>,
    /// Frequency in Hz (cosine).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency: Option<f64>,
}

/// Where measurement noise is added.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum NoiseOn {
    /// Only the target.
    #[default]
    Target,
    /// The target and every measured response.
    All,
}

/// White Gaussian measurement noise at a signal-to-noise ratio.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// SNR in dB relative to each clean target channel's RMS.
    pub snr_db: f64,
    /// `target` or `all`.
    #[serde(default)]
    pub on: NoiseOn,
}

/// Identification signal kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SignalKind {
    /// Schroeder-phased multisine (low crest factor).
    #[default]
    Schroeder,
    /// Random-phase multisine.
    Multisine,
    /// Linear chirp across the band.
    Chirp,
    /// One-sample pulse.
    Pulse,
    /// Band-limited Gaussian noise.
    Random,
}

/// SIMO (one input at a time) or MIMO (all inputs at once, several realisations).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum IdentMode {
    /// One input at a time.
    #[default]
    Simo,
    /// All inputs at once with independent multisines.
    Mimo,
}

/// FRF identification settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentificationSpec {
    /// Signal kind.
    #[serde(default)]
    pub signal: SignalKind,
    /// Peak per input (pulse: height of the one-sample pulse).
    #[serde(default = "default_ident_amplitude")]
    pub amplitude: f64,
    /// Band in Hz; lines outside it are not inverted. Default 0 to Nyquist.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band: Option<[f64; 2]>,
    /// Measured periods after `settle_cycles` lead-in periods.
    #[serde(default = "default_periods")]
    pub periods: u32,
    /// `simo` or `mimo`.
    #[serde(default)]
    pub mode: IdentMode,
    /// MIMO realisations (at least the number of inputs); default the number of inputs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realisations: Option<u32>,
    /// Lines whose coherence is below this are not inverted.
    #[serde(default)]
    pub min_coherence: f64,
    /// DC offset added to chirp and random signals so the zero-frequency line is identified
    /// (default 5 % of `amplitude`; multisines carry a DC line of their own, pulses cover DC).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dc_offset: Option<f64>,
    /// Samples of one identification period: the FRF's resolution is `1 / (samples * dt)`,
    /// independent of the drive's length (a power of two, at least
    /// [`MIN_IDENTIFICATION_SAMPLES`], at most the drive's samples). Default (`None`): see
    /// [`IdentificationSpec::period_samples`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
}

/// Longest drive cycle whose identification period defaults to the cycle itself: every
/// built-in scenario and every drive up to this length identifies exactly as it always did.
pub const SHORT_DRIVE_SAMPLES: usize = 8192;

/// Rig time one identification period of a long drive lasts at least, by default: the
/// smallest power of two of samples reaching it, a resolution of about 1/32 Hz whatever the
/// sample rate (`docs/method.md` explains the choice).
pub const LONG_DRIVE_IDENTIFICATION_SECONDS: f64 = 32.0;

/// Shortest identification period `identification.samples` accepts.
pub const MIN_IDENTIFICATION_SAMPLES: usize = 64;

impl IdentificationSpec {
    /// The identification period, in samples, for a drive cycle of `drive_samples` samples at
    /// `dt`: `identification.samples` when given; else the cycle itself for a short drive (at
    /// most [`SHORT_DRIVE_SAMPLES`]); else the smallest power of two of samples lasting
    /// [`LONG_DRIVE_IDENTIFICATION_SECONDS`] (at least [`MIN_IDENTIFICATION_SAMPLES`]), or the
    /// cycle itself when that is no shorter. A period shorter than the cycle makes the laws
    /// correct the drive frame by frame.
    pub fn period_samples(&self, drive_samples: usize, dt: f64) -> usize {
        match self.samples {
            Some(s) => s,
            None if drive_samples <= SHORT_DRIVE_SAMPLES => drive_samples,
            None => {
                let wanted = (LONG_DRIVE_IDENTIFICATION_SECONDS / dt).ceil();
                let m = if wanted.is_finite() && wanted < (1u64 << 40) as f64 {
                    (wanted as usize).max(MIN_IDENTIFICATION_SAMPLES).next_power_of_two()
                } else {
                    drive_samples
                };
                m.min(drive_samples)
            }
        }
    }
}

#[cfg(test)]
mod period_tests {
    use super::*;

    #[test]
    fn the_identification_period_is_the_drive_s_up_to_8192_samples_then_32_seconds() {
        let id = IdentificationSpec::default();
        for n in [16, 1000, 4096, 8192] {
            assert_eq!(id.period_samples(n, 0.01), n);
        }
        // 32 s at 100 Hz: 3200 samples, the next power of two 4096
        assert_eq!(id.period_samples(1 << 22, 0.01), 4096);
        assert_eq!(id.period_samples(1 << 20, 0.001), 32768);
        // never longer than the drive itself
        assert_eq!(id.period_samples(10_000, 0.001), 10_000);
        let given = IdentificationSpec { samples: Some(256), ..IdentificationSpec::default() };
        assert_eq!(given.period_samples(1000, 0.01), 256);
    }
}

impl Default for IdentificationSpec {
    fn default() -> Self {
        IdentificationSpec {
            signal: SignalKind::Schroeder,
            amplitude: default_ident_amplitude(),
            band: None,
            periods: default_periods(),
            mode: IdentMode::Simo,
            realisations: None,
            min_coherence: 0.0,
            dc_offset: None,
            samples: None,
        }
    }
}

fn default_ident_amplitude() -> f64 {
    1000.0
}
fn default_periods() -> u32 {
    2
}

/// What a drive cycle over `iteration.drive_limit` becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LimitAction {
    /// The step's gain is halved (up to three times) until the drive fits; when it never does,
    /// the campaign aborts.
    #[default]
    ReduceGain,
    /// Every sample beyond the limit is clipped to it (counted in the summary); never aborts.
    Clip,
}

/// Convergence criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Criterion {
    /// Every channel at or under the tolerance.
    #[default]
    PerChannel,
    /// All channels concatenated into one vector.
    United,
}

impl Criterion {
    /// The contract's spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Criterion::PerChannel => "per-channel",
            Criterion::United => "united",
        }
    }
}

/// The correction law of the drive iteration (`docs/method.md`); each name is one law of the
/// estimator's law planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LawKind {
    /// The thesis' law: the FRF identified once, `D += gain * H+ (T - Y)` line by line.
    FixedFrf,
    /// The fixed FRF with the zero-padded linear-convolution correction on transient cycles
    /// (no end-of-cycle drive pile-up).
    Padded,
    /// The product default: `padded`, noise-aware (aims at a denoised target, stops at the
    /// noise floor), with a line search that backs off when the error grows.
    #[default]
    Auto,
    /// A declared lumped restoring-force model (`iteration.structure`) fitted by least squares
    /// to the played drives and measured responses, and inverted on the target.
    RestoringForce,
}

impl LawKind {
    /// Every law, in the order `rigloop scenarios` documents them.
    pub const ALL: &'static [LawKind] = &[LawKind::FixedFrf, LawKind::Padded, LawKind::Auto, LawKind::RestoringForce];

    /// The scenario spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            LawKind::FixedFrf => "fixed-frf",
            LawKind::Padded => "padded",
            LawKind::Auto => "auto",
            LawKind::RestoringForce => "restoring-force",
        }
    }
}

/// Drive iteration settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IterationSpec {
    /// The correction law.
    #[serde(default)]
    pub law: LawKind,
    /// Correction gain.
    #[serde(default = "default_gain")]
    pub gain: f64,
    /// Gain of the first drive `H+ T`; default `gain`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_gain: Option<f64>,
    /// Tolerance in percent (met at `error <= tolerance`).
    #[serde(default = "default_tolerance")]
    pub tolerance_pct: f64,
    /// `per-channel` or `united`.
    #[serde(default)]
    pub criterion: Criterion,
    /// Maximum drive cycles after identification.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: u32,
    /// Relative Tikhonov regularisation `r` of the pseudo-inverse.
    #[serde(default = "default_regularisation")]
    pub regularisation: f64,
    /// Peak drive per input; a drive over it is never played.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive_limit: Option<Vec<f64>>,
    /// The declared lumped structure of a one-input, one-output rig, for the `restoring-force`
    /// law: a preset name or a list of term names ([`Structure`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub structure: Option<StructureSpec>,
    /// Stop when the criterion error has stagnated over this many cycles (at least 2): the
    /// largest of the last `stagnation_cycles` criterion errors is within
    /// `stagnation_margin_pct` percent of the smallest. `None`: no such stop.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stagnation_cycles: Option<u32>,
    /// The relative margin of the stagnation stop, percent; default
    /// [`DEFAULT_STAGNATION_MARGIN_PCT`]. Used only with `stagnation_cycles`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stagnation_margin_pct: Option<f64>,
    /// A tolerance per output channel, percent, in model output order: when set, a cycle
    /// converges only when every channel's error is at or under its own tolerance (in place of
    /// `tolerance_pct`). `None`: `tolerance_pct` and `criterion` decide.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channel_tolerance_pct: Option<Vec<f64>>,
    /// Transient cycles: every drive played is faded in over its first and out over its last
    /// `taper_s` seconds (a half-cosine), so the rig starts and ends at rest instead of being
    /// kicked by the inverse's end spikes. `None`: played as computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub taper_s: Option<f64>,
    /// A weight per output channel, in model output order: the correction solves the weighted
    /// least-squares problem (a heavier channel is matched more closely where the rig cannot
    /// match all) and the united error is weighted alike. `None`: every channel weighs 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channel_weights: Option<Vec<f64>>,
    /// What a drive cycle over `drive_limit` becomes (`reduce-gain` when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_action: Option<LimitAction>,
}

/// The default `iteration.stagnation_margin_pct`, percent.
pub const DEFAULT_STAGNATION_MARGIN_PCT: f64 = 1.0;

impl IterationSpec {
    /// The stagnation stop, when configured: `(cycles, margin_pct)`.
    pub fn stagnation(&self) -> Option<(u32, f64)> {
        self.stagnation_cycles.map(|n| (n, self.stagnation_margin_pct.unwrap_or(DEFAULT_STAGNATION_MARGIN_PCT)))
    }
}

/// `iteration.structure` as written: a preset name (`"sdof-cubic"`) or a list of term names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum StructureSpec {
    /// A preset: `sdof-linear` or `sdof-cubic`.
    Preset(String),
    /// Term names, see [`Term`].
    Terms(Vec<String>),
}

/// One lumped term of a declared restoring-force model `f = sum theta_j phi_j(y, v, a)` of the
/// measured response `y`, its velocity `v` and acceleration `a`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Term {
    /// `a`: a mass.
    Acceleration,
    /// `v`: a linear damper.
    Velocity,
    /// `y`: a linear spring.
    Displacement,
    /// `y^3`: a cubic spring.
    CubicDisplacement,
    /// `y|y|`: a quadratic spring.
    QuadraticDisplacement,
    /// `v^3`: a cubic damper.
    CubicVelocity,
    /// `v|v|`: a quadratic damper.
    QuadraticVelocity,
    /// `1`: a constant force (preload).
    Constant,
}

impl Term {
    /// Every term, in the order a [`Structure`] holds them.
    pub const ALL: [Term; 8] = [
        Term::Acceleration,
        Term::Velocity,
        Term::Displacement,
        Term::CubicDisplacement,
        Term::QuadraticDisplacement,
        Term::CubicVelocity,
        Term::QuadraticVelocity,
        Term::Constant,
    ];

    /// The scenario spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Term::Acceleration => "a",
            Term::Velocity => "v",
            Term::Displacement => "y",
            Term::CubicDisplacement => "y^3",
            Term::QuadraticDisplacement => "y|y|",
            Term::CubicVelocity => "v^3",
            Term::QuadraticVelocity => "v|v|",
            Term::Constant => "1",
        }
    }

    /// True for the terms linear in the response (`a`, `v`, `y`, `1`): small identification
    /// plays determine these, never a nonlinear one.
    pub fn is_linear(self) -> bool {
        matches!(self, Term::Acceleration | Term::Velocity | Term::Displacement | Term::Constant)
    }
}

/// A declared set of [`Term`]s (a bit set, so laws and planners stay `Copy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Structure {
    bits: u8,
}

impl Structure {
    /// The structure `spec` names, or why not (one sentence for `iteration.structure`).
    pub fn parse(spec: &StructureSpec) -> Result<Structure, String> {
        let names: Vec<&str> = match spec {
            StructureSpec::Preset(p) => match p.as_str() {
                "sdof-linear" => vec!["a", "v", "y"],
                "sdof-cubic" => vec!["a", "v", "y", "y^3"],
                other => {
                    return Err(format!(
                        "unknown preset '{other}' (known: \"sdof-linear\", \"sdof-cubic\", or a list of terms)"
                    ))
                }
            },
            StructureSpec::Terms(t) => t.iter().map(String::as_str).collect(),
        };
        let mut bits = 0u8;
        for name in names {
            let Some(i) = Term::ALL.iter().position(|t| t.as_str() == name) else {
                let known: Vec<&str> = Term::ALL.iter().map(|t| t.as_str()).collect();
                return Err(format!("unknown term '{name}' (known: {})", known.join(", ")));
            };
            if bits & (1 << i) != 0 {
                return Err(format!("term '{name}' is listed twice"));
            }
            bits |= 1 << i;
        }
        if bits == 0 {
            return Err("declares no term".into());
        }
        Ok(Structure { bits })
    }

    /// The declared terms, in [`Term::ALL`] order.
    pub fn terms(self) -> impl Iterator<Item = Term> {
        Term::ALL.into_iter().enumerate().filter(move |(i, _)| self.bits & (1 << i) != 0).map(|(_, t)| t)
    }

    /// How many terms are declared.
    pub fn len(self) -> usize {
        self.bits.count_ones() as usize
    }

    /// True when no term is declared.
    pub fn is_empty(self) -> bool {
        self.bits == 0
    }
}

impl Default for IterationSpec {
    fn default() -> Self {
        IterationSpec {
            law: LawKind::default(),
            gain: default_gain(),
            first_gain: None,
            tolerance_pct: default_tolerance(),
            criterion: Criterion::PerChannel,
            max_iterations: default_max_iterations(),
            regularisation: default_regularisation(),
            drive_limit: None,
            structure: None,
            stagnation_cycles: None,
            stagnation_margin_pct: None,
            channel_tolerance_pct: None,
            taper_s: None,
            limit_action: None,
            channel_weights: None,
        }
    }
}

fn default_gain() -> f64 {
    // The product default law (auto) runs its own line search; a gain below 1 scales its steps.
    1.0
}
fn default_tolerance() -> f64 {
    1.5
}
fn default_max_iterations() -> u32 {
    30
}
fn default_regularisation() -> f64 {
    1.0e-3
}

/// The contract spelling of a signal kind.
pub fn signal_name(s: SignalKind) -> &'static str {
    match s {
        SignalKind::Schroeder => "schroeder",
        SignalKind::Multisine => "multisine",
        SignalKind::Chirp => "chirp",
        SignalKind::Pulse => "pulse",
        SignalKind::Random => "random",
    }
}

//! Scenario files: every key of a rigloop campaign, parsed strictly, validated with one sentence
//! per problem naming the key, and overridable with `--set KEY=VALUE` / `--unset KEY`.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// A scenario error: one sentence naming the file and key.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The text is not valid TOML.
    #[error("{file}: {message}")]
    Syntax {
        /// Where the text came from.
        file: String,
        /// The parser's words, with line and column.
        message: String,
    },
    /// A key is unknown, of the wrong type or has an invalid value.
    #[error("{file}: {key}: {message}")]
    Invalid {
        /// Where the text came from.
        file: String,
        /// The dotted key.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// A `--set`/`--unset` argument is malformed.
    #[error("{0}")]
    Override(String),
    /// The scenario could not be written as TOML (a value TOML cannot hold).
    #[error("the scenario cannot be written as TOML: {0}")]
    Serialise(String),
    /// No built-in scenario of that name.
    #[error("no built-in scenario named '{0}' (rigloop scenarios lists them)")]
    UnknownScenario(String),
    /// The scenario file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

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
        }
    }
}

fn default_ident_amplitude() -> f64 {
    1000.0
}
fn default_periods() -> u32 {
    2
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

    /// The term's value at response `y`, velocity `v`, acceleration `a`.
    pub fn eval(self, y: f64, v: f64, a: f64) -> f64 {
        match self {
            Term::Acceleration => a,
            Term::Velocity => v,
            Term::Displacement => y,
            Term::CubicDisplacement => y * y * y,
            Term::QuadraticDisplacement => y * y.abs(),
            Term::CubicVelocity => v * v * v,
            Term::QuadraticVelocity => v * v.abs(),
            Term::Constant => 1.0,
        }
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

impl Scenario {
    /// Parses scenario text (`file` names it in errors), applies overrides, and validates.
    pub fn from_toml_str(text: &str, file: &str, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
        let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| ScenarioError::Syntax {
            file: file.to_string(),
            message: syntax_message(text, &e),
        })?;
        apply_overrides(&mut table, overrides)?;
        Self::from_table(table, file)
    }

    /// Deserialises an already-parsed table and validates it.
    pub fn from_table(table: toml::Table, file: &str) -> Result<Scenario, ScenarioError> {
        let value = toml::Value::Table(table);
        let scenario: Scenario = serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            let message = inner.message().trim().to_string();
            let mut key = if path == "." || path.is_empty() { "scenario".to_string() } else { path };
            // An unknown field is named by its full dotted key (`iteration.gane`), not its table.
            if let Some(field) = message.strip_prefix("unknown field `").and_then(|m| m.split('`').next()) {
                if key == "scenario" {
                    key = field.to_string();
                } else if !key.ends_with(&format!(".{field}")) {
                    key = format!("{key}.{field}");
                }
            }
            ScenarioError::Invalid { file: file.to_string(), key, message }
        })?;
        scenario.validate(file)?;
        Ok(scenario)
    }

    /// Reads and parses a scenario file.
    pub fn from_file(path: &std::path::Path, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io { file: file.clone(), source })?;
        Self::from_toml_str(&text, &file, overrides)
    }

    /// The scenario as TOML text; [`Scenario::from_toml_str`] reads it back to an equal scenario.
    pub fn to_toml(&self) -> Result<String, ScenarioError> {
        toml::to_string(self).map_err(|e| ScenarioError::Serialise(e.to_string()))
    }

    /// The sample interval; defaults to 0.01 s when neither the file nor a target sets it.
    pub fn dt(&self) -> f64 {
        self.dt.unwrap_or(0.01)
    }

    /// Samples per drive cycle; defaults to 4096.
    pub fn samples(&self) -> usize {
        self.samples.unwrap_or(4096)
    }

    /// Checks value ranges; the model's shape is checked where it is built.
    pub fn validate(&self, file: &str) -> Result<(), ScenarioError> {
        let bad = |key: &str, message: String| {
            Err(ScenarioError::Invalid { file: file.to_string(), key: key.to_string(), message })
        };
        let plain = !self.name.trim().is_empty()
            && self.name != "."
            && self.name != ".."
            && !self.name.chars().any(|c| c == '/' || c == '\\' || c.is_control());
        if !plain {
            return bad(
                "name",
                format!(
                    "must be a non-empty plain file name (no '/', '\\', '..' or control characters): it names the run directory, not {:?}",
                    self.name
                ),
            );
        }
        if let Some(dt) = self.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return bad("dt", format!("must be a positive number of seconds, not {dt}"));
            }
        }
        if let Some(n) = self.samples {
            if n < 16 {
                return bad("samples", format!("must be at least 16, not {n}"));
            }
            if n > 1 << 26 {
                return bad("samples", format!("must be at most {}, not {n}", 1u64 << 26));
            }
        }
        if self.block == 0 || self.block > 1 << 20 {
            return bad("block", format!("must be between 1 and {}, not {}", 1 << 20, self.block));
        }
        if let Some(m) = self.realtime.problem() {
            return bad("realtime.priority", m);
        }
        if self.settle_cycles > 1000 {
            return bad("settle_cycles", format!("must be at most 1000, not {}", self.settle_cycles));
        }
        let nyq = 0.5 / self.dt();
        // A file target's dt and length are known only once the file is read (the loader validates again
        // then); until then bands are not checked against a guessed Nyquist frequency.
        let sampling_known = (self.dt.is_some() && self.samples.is_some()) || self.target.source != TargetSource::File;
        // The spacing of the cycle's frequency lines, 1 / (n dt).
        let df = 1.0 / (self.samples() as f64 * self.dt());
        let check_band = |key: &str, band: &Option<[f64; 2]>| -> Result<(), ScenarioError> {
            if let Some([a, b]) = band {
                if !(a.is_finite() && b.is_finite() && *a >= 0.0 && a < b) {
                    return bad(key, format!("must be [low, high] with 0 <= low < high, not [{a}, {b}]"));
                }
                if !sampling_known {
                    return Ok(());
                }
                if *a >= nyq {
                    return bad(key, format!("starts at {a} Hz, at or above the Nyquist frequency {nyq} Hz"));
                }
                // a sampled signal holds nothing above Nyquist (a relative slack for rounding)
                if *b > nyq * (1.0 + 1e-9) {
                    return bad(
                        key,
                        format!("ends at {b} Hz, above the Nyquist frequency {nyq} Hz of dt = {} s", self.dt()),
                    );
                }
                // the band must hold at least one line k / (n dt), k >= 1, of the cycle
                let first = (a / df).ceil().max(1.0);
                if first * df > b * (1.0 + 1e-9) {
                    return bad(
                        key,
                        format!("holds no frequency line of the cycle: lines are {df} Hz apart (1 / (samples * dt))"),
                    );
                }
            }
            Ok(())
        };
        let id = &self.identification;
        check_band("identification.band", &id.band)?;
        if !(id.amplitude.is_finite() && id.amplitude > 0.0) {
            return bad("identification.amplitude", format!("must be a positive number, not {}", id.amplitude));
        }
        if id.periods == 0 || id.periods > 1000 {
            return bad("identification.periods", format!("must be between 1 and 1000, not {}", id.periods));
        }
        if !(0.0..=1.0).contains(&id.min_coherence) {
            return bad("identification.min_coherence", format!("must be between 0 and 1, not {}", id.min_coherence));
        }
        if let Some(r) = id.realisations {
            if r == 0 || r > 1000 {
                return bad("identification.realisations", format!("must be between 1 and 1000, not {r}"));
            }
        }
        if let Some(o) = id.dc_offset {
            if !o.is_finite() {
                return bad("identification.dc_offset", format!("must be a finite number, not {o}"));
            }
        }
        if id.mode == IdentMode::Mimo && !matches!(id.signal, SignalKind::Multisine | SignalKind::Random) {
            return bad(
                "identification.signal",
                format!(
                    "mode = \"mimo\" needs independent realisations per input: use \"multisine\" or \"random\", not \"{}\"",
                    signal_name(id.signal)
                ),
            );
        }
        for (i, f) in self.target.force.iter().enumerate() {
            let key = format!("target.force[{i}]");
            if !(f.amplitude.is_finite() && f.amplitude > 0.0) {
                return bad(&format!("{key}.amplitude"), format!("must be a positive number, not {}", f.amplitude));
            }
            check_band(&format!("{key}.band"), &f.band)?;
            match f.kind {
                ForceKind::Cosine => match f.frequency {
                    None => return bad(&format!("{key}.frequency"), "is required for kind = \"cosine\"".into()),
                    Some(fr) if !(fr.is_finite() && fr >= 0.0 && fr < nyq) => {
                        return bad(
                            &format!("{key}.frequency"),
                            format!("must be between 0 and the Nyquist frequency {nyq} Hz, not {fr}"),
                        )
                    }
                    _ => {}
                },
                _ => {
                    if f.frequency.is_some() {
                        return bad(&format!("{key}.frequency"), "applies only to kind = \"cosine\"".into());
                    }
                }
            }
        }
        if self.target.source == TargetSource::Simulated && self.target.force.is_empty() {
            return bad("target.force", "needs at least one force for a simulated target".into());
        }
        if self.target.source == TargetSource::File && self.target.file.is_none() {
            return bad("target.file", "is required when target.source = \"file\"".into());
        }
        if let Some(n) = &self.target.noise {
            if !n.snr_db.is_finite() {
                return bad("target.noise.snr_db", format!("must be a finite number of dB, not {}", n.snr_db));
            }
        }
        let it = &self.iteration;
        if !(it.gain.is_finite() && it.gain > 0.0 && it.gain <= 2.0) {
            return bad("iteration.gain", format!("must be in (0, 2], not {}", it.gain));
        }
        if let Some(g) = it.first_gain {
            if !(g.is_finite() && g > 0.0 && g <= 2.0) {
                return bad("iteration.first_gain", format!("must be in (0, 2], not {g}"));
            }
        }
        if !(it.tolerance_pct.is_finite() && it.tolerance_pct > 0.0) {
            return bad(
                "iteration.tolerance_pct",
                format!(
                    "must be a positive percentage (an error of exactly 0 is never reached in floating point), not {}",
                    it.tolerance_pct
                ),
            );
        }
        if it.max_iterations == 0 || it.max_iterations > 100_000 {
            return bad("iteration.max_iterations", format!("must be between 1 and 100000, not {}", it.max_iterations));
        }
        if !(it.regularisation.is_finite() && it.regularisation >= 0.0) {
            return bad(
                "iteration.regularisation",
                format!("must be a non-negative number, not {}", it.regularisation),
            );
        }
        if let Some(l) = &it.drive_limit {
            if let Some(x) = l.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                return bad("iteration.drive_limit", format!("entries must be positive numbers, not {x}"));
            }
        }
        match &it.structure {
            Some(spec) => {
                if let Err(m) = Structure::parse(spec) {
                    return bad("iteration.structure", m);
                }
            }
            None if it.law == LawKind::RestoringForce => {
                return bad(
                    "iteration.structure",
                    "is required by law = \"restoring-force\" (for example \"sdof-cubic\" or [\"a\", \"v\", \"y\", \"y^3\"])"
                        .into(),
                )
            }
            None => {}
        }
        Ok(())
    }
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

fn syntax_message(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("line {line}: {msg}")
        }
        None => msg,
    }
}

/// A `--set KEY=VALUE` or `--unset KEY` argument.
#[derive(Debug, Clone, PartialEq)]
pub enum Override {
    /// Sets a dotted key to a TOML value.
    Set(String, toml::Value),
    /// Removes a dotted key so the default applies.
    Unset(String),
}

impl Override {
    /// Parses `KEY=VALUE` (VALUE in TOML syntax; a bare word is taken as a string).
    pub fn parse_set(arg: &str) -> Result<Override, ScenarioError> {
        let (key, value) =
            arg.split_once('=').ok_or_else(|| ScenarioError::Override(format!("--set {arg}: expected KEY=VALUE")))?;
        let key = key.trim();
        check_key(key, "--set")?;
        let value = value.trim();
        let parsed: Result<toml::Table, _> = format!("v = {value}").parse::<toml::Table>();
        if value.parse::<f64>().is_ok_and(|x| x.is_infinite()) && !value.to_ascii_lowercase().contains("inf") {
            return Err(ScenarioError::Override(format!(
                "--set {key}: {value} is out of the range of a 64-bit floating-point number"
            )));
        }
        let v = match parsed {
            Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(value.to_string())),
            Err(_) if !value.is_empty() && value.chars().all(|c| c.is_ascii_alphanumeric() || "-_./".contains(c)) => {
                toml::Value::String(value.to_string())
            }
            Err(e) => {
                return Err(ScenarioError::Override(format!(
                    "--set {key}: value '{value}' is not valid TOML ({})",
                    e.message().trim()
                )))
            }
        };
        Ok(Override::Set(key.to_string(), v))
    }

    /// Parses `KEY` of `--unset KEY`; the key must be one the schema knows.
    pub fn parse_unset(arg: &str) -> Result<Override, ScenarioError> {
        let key = arg.trim();
        if let Some((k, _)) = key.split_once('=') {
            return Err(ScenarioError::Override(format!(
                "--unset {key}: takes a key only, not KEY=VALUE (to give {} a value use --set {key})",
                k.trim()
            )));
        }
        check_key(key, "--unset")?;
        if !crate::keys::is_known(key) {
            return Err(ScenarioError::Override(format!(
                "--unset {key}: no such scenario key (docs/scenario.md lists them)"
            )));
        }
        Ok(Override::Unset(key.to_string()))
    }
}

fn check_key(key: &str, flag: &str) -> Result<(), ScenarioError> {
    if key.is_empty() || key.split('.').any(|p| p.is_empty()) {
        return Err(ScenarioError::Override(format!("{flag} '{key}': not a dotted key such as iteration.gain")));
    }
    Ok(())
}

/// Applies overrides to a parsed scenario table, creating intermediate tables as needed.
pub fn apply_overrides(table: &mut toml::Table, overrides: &[Override]) -> Result<(), ScenarioError> {
    for o in overrides {
        match o {
            Override::Set(key, value) => {
                let parts: Vec<&str> = key.split('.').collect();
                let mut t = &mut *table;
                for p in &parts[..parts.len() - 1] {
                    let entry = t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
                    t = entry.as_table_mut().ok_or_else(|| {
                        ScenarioError::Override(format!("--set {key}: '{p}' is not a table in this scenario"))
                    })?;
                }
                t.insert(parts[parts.len() - 1].to_string(), value.clone());
            }
            Override::Unset(key) => {
                let parts: Vec<&str> = key.split('.').collect();
                remove_path(table, &parts);
            }
        }
    }
    Ok(())
}

fn remove_path(table: &mut toml::Table, parts: &[&str]) {
    match parts {
        [] => {}
        [last] => {
            table.remove(*last);
        }
        [first, rest @ ..] => {
            if let Some(t) = table.get_mut(*first).and_then(|v| v.as_table_mut()) {
                remove_path(t, rest);
            }
        }
    }
}

//! The dotted keys the scenario schema knows, so that `--unset` of a key that does not exist is
//! refused as `--set` of one is (an unset of a misspelt key would otherwise do nothing, silently).

/// Every dotted key of [`crate::Scenario`] (a test checks this list against the schema).
pub const KEYS: &[&str] = &[
    "name",
    "description",
    "dt",
    "samples",
    "block",
    "seed",
    "cycle",
    "settle_cycles",
    "model",
    "model.preset",
    "model.params",
    "model.dofs",
    "model.mass",
    "model.element",
    "model.input",
    "model.output",
    "target",
    "target.source",
    "target.file",
    "target.force",
    "target.noise",
    "target.noise.snr_db",
    "target.noise.on",
    "identification",
    "identification.signal",
    "identification.amplitude",
    "identification.band",
    "identification.periods",
    "identification.mode",
    "identification.realisations",
    "identification.min_coherence",
    "identification.dc_offset",
    "iteration",
    "iteration.law",
    "iteration.gain",
    "iteration.first_gain",
    "iteration.tolerance_pct",
    "iteration.criterion",
    "iteration.max_iterations",
    "iteration.regularisation",
    "iteration.drive_limit",
    "iteration.structure",
    "acceptance",
    "acceptance.stop",
    "acceptance.slopes",
    "acceptance.damage_ratio",
    "acceptance.max_rms_error_pct",
    "acceptance.max_psd_error_db",
    "acceptance.psd_range",
    "acceptance.peak_ratio",
    "acceptance.segment",
    "acceptance.channel",
];

/// True when `key` is a key of the schema; `model.params.<name>` is one for any name (the
/// preset decides which names it has).
pub fn is_known(key: &str) -> bool {
    KEYS.contains(&key) || key.strip_prefix("model.params.").is_some_and(|p| !p.is_empty() && !p.contains('.'))
}

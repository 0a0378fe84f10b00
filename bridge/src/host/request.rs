//! What a campaign request carries to the rig host and what it answers: the run settings, the
//! bundle of `scenario.toml` and the hand-over files, and the reply (`docs/remote.md`).

use crate::wire::decode_bundle;
use rigloop_launch::{Mode, WaitMode};
use serde::{Deserialize, Serialize};

/// The run settings a campaign request carries (`settings.json` of the bundle).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignSettings {
    /// The workstation's run id: it names the campaign's key expressions.
    pub run_id: u64,
    /// free or paced.
    pub mode: Mode,
    /// Paced mode: multiple of real time.
    pub pace: f64,
    /// spin or event (the plant's wait).
    pub wait: WaitMode,
    /// SCHED_FIFO priority for the plant, if real-time hardening is asked for.
    pub rt_priority: Option<i32>,
    /// An FMU plant: the SHA-256 (hex) of the workstation's copy, which the rig host's copy in
    /// its `--fmu-dir` must match (the scenario names the FMU by file name only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fmu_sha256: Option<String>,
}

/// The answer to a campaign request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignReply {
    /// True when the campaign runs.
    pub ok: bool,
    /// Exit code the workstation should report when refused (2 bad input, 3 otherwise).
    pub code: u8,
    /// The refusal's sentence.
    pub message: String,
}

/// Names of hand-over files a campaign may carry (below `pipeline/`), besides `scenario.toml`.
pub const HANDOVER_FILES: [&str; 5] =
    ["channels.json", "target.f64", "clean_target.f64", "force.f64", "sensor_noise.f64"];

/// A decoded campaign request.
#[derive(Debug)]
pub struct CampaignRequest {
    /// Run settings.
    pub settings: CampaignSettings,
    /// `scenario.toml` and the hand-over files, by name.
    pub files: Vec<(String, Vec<u8>)>,
}

/// Decodes and checks a campaign request bundle; the error is one sentence.
pub fn parse_request(bytes: &[u8]) -> Result<CampaignRequest, String> {
    let files = decode_bundle(bytes).map_err(|e| e.to_string())?;
    let mut settings = None;
    let mut rest = Vec::new();
    for (name, body) in files {
        if name == "settings.json" {
            settings = Some(
                serde_json::from_slice::<CampaignSettings>(&body)
                    .map_err(|e| format!("campaign bundle: settings.json: {e}"))?,
            );
        } else if name == "scenario.toml" || HANDOVER_FILES.iter().any(|f| name == format!("pipeline/{f}")) {
            rest.push((name, body));
        } else {
            return Err(format!("campaign bundle: unexpected file {name:?}"));
        }
    }
    let settings = settings.ok_or("campaign bundle: settings.json is missing")?;
    for needed in ["scenario.toml", "pipeline/channels.json"] {
        if !rest.iter().any(|(n, _)| n == needed) {
            return Err(format!("campaign bundle: {needed} is missing"));
        }
    }
    Ok(CampaignRequest { settings, files: rest })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::encode_bundle;

    #[test]
    fn requests_are_checked() {
        let settings = CampaignSettings {
            run_id: 5,
            mode: Mode::Free,
            pace: 1.0,
            wait: WaitMode::Spin,
            rt_priority: None,
            fmu_sha256: None,
        };
        let s = serde_json::to_vec(&settings).unwrap();
        let ok = encode_bundle(&[
            ("settings.json".into(), s.clone()),
            ("scenario.toml".into(), b"x".to_vec()),
            ("pipeline/channels.json".into(), b"{}".to_vec()),
        ]);
        let r = parse_request(&ok).unwrap();
        assert_eq!(r.settings, settings);
        assert_eq!(r.files.len(), 2);
        let evil = encode_bundle(&[("settings.json".into(), s.clone()), ("../../etc/passwd".into(), vec![])]);
        assert!(parse_request(&evil).unwrap_err().contains("unexpected file"));
        // An FMU is never taken from a workstation, under any name.
        for name in ["car.fmu", "pipeline/car.fmu", "binaries/linux64/car.so"] {
            let sent = encode_bundle(&[
                ("settings.json".into(), s.clone()),
                ("scenario.toml".into(), b"x".to_vec()),
                ("pipeline/channels.json".into(), b"{}".to_vec()),
                (name.into(), b"PK\x03\x04".to_vec()),
            ]);
            assert!(parse_request(&sent).unwrap_err().contains("unexpected file"), "{name}");
        }
        let missing = encode_bundle(&[("settings.json".into(), s)]);
        assert!(parse_request(&missing).unwrap_err().contains("scenario.toml is missing"));
        assert!(parse_request(b"garbage").is_err());
    }
}

//! What the supervisor hands to the pipeline processes besides `scenario.toml`: the rig's
//! channel names and units (`pipeline/channels.json`), the target and, for simulated targets,
//! the truths behind it (`pipeline/*.f64`, little-endian f64, so nothing is rounded), and the
//! sensors' noise levels. The estimator never sees the model; the recorder learns channel names
//! here.

use crate::{read_json, write_json, RunDir, RunDirError};
use rigloop_formats::raw::{read_f64_file, write_f64_file};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// `pipeline/` file of a campaign started `--from` an earlier run: that run's `frf.bin`.
pub const START_FRF: &str = "start_frf.bin";
/// `pipeline/` file of a campaign started `--from` an earlier run: its drive, inputs
/// interleaved, little-endian f64.
pub const START_DRIVE: &str = "start_drive.f64";

/// A channel's name and unit.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChannelLabel {
    /// Name.
    pub name: String,
    /// Physical unit.
    pub unit: String,
}

/// The rig's drive and response channels.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Channels {
    /// Drive channels (the model's inputs).
    pub inputs: Vec<ChannelLabel>,
    /// Response channels (the model's outputs).
    pub outputs: Vec<ChannelLabel>,
}

impl Channels {
    /// The input names.
    pub fn input_names(&self) -> Vec<String> {
        self.inputs.iter().map(|c| c.name.clone()).collect()
    }

    /// The output names.
    pub fn output_names(&self) -> Vec<String> {
        self.outputs.iter().map(|c| c.name.clone()).collect()
    }
}

/// Everything handed over.
#[derive(Debug, Clone, PartialEq)]
pub struct Handover {
    /// The rig's channels.
    pub channels: Channels,
    /// The target: `n` samples, outputs interleaved.
    pub target: Vec<f64>,
    /// The noise-free target (simulated targets only).
    pub clean_target: Option<Vec<f64>>,
    /// The true road force (simulated targets only): `n` samples, inputs interleaved.
    pub force: Option<Vec<f64>>,
    /// Standard deviation per output of the sensors' noise (`noise.on = "all"`).
    pub sensor_sigma: Option<Vec<f64>>,
}

impl RunDir {
    fn handover_path(&self, name: &str) -> PathBuf {
        self.pipeline_dir().join(name)
    }

    /// `pipeline/channels.json`.
    pub fn channels_json(&self) -> PathBuf {
        self.handover_path("channels.json")
    }

    /// Writes the hand-over files.
    pub fn write_handover(&self, h: &Handover) -> crate::Result<()> {
        write_json(&self.channels_json(), &h.channels)?;
        let f64s = |name: &str, v: Option<&[f64]>| -> crate::Result<()> {
            let path = self.handover_path(name);
            match v {
                Some(v) => write_f64_file(&path, v).map_err(|source| RunDirError::Io { op: "write", path, source }),
                None => match std::fs::remove_file(&path) {
                    Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                        Err(RunDirError::Io { op: "remove", path, source: e })
                    }
                    _ => Ok(()),
                },
            }
        };
        f64s("target.f64", Some(&h.target))?;
        f64s("clean_target.f64", h.clean_target.as_deref())?;
        f64s("force.f64", h.force.as_deref())?;
        f64s("sensor_noise.f64", h.sensor_sigma.as_deref())
    }

    /// Reads the rig's channels only (what the recorder needs).
    pub fn read_channels(&self) -> crate::Result<Channels> {
        read_json(&self.channels_json())
    }

    /// Reads the hand-over files, checking that their lengths agree with the channels.
    pub fn read_handover(&self) -> crate::Result<Handover> {
        let channels = self.read_channels()?;
        let read = |name: &str| -> crate::Result<Option<Vec<f64>>> {
            let path = self.handover_path(name);
            if !path.exists() {
                return Ok(None);
            }
            read_f64_file(&path).map(Some).map_err(|source| RunDirError::Io { op: "read", path, source })
        };
        let target = read("target.f64")?.ok_or_else(|| RunDirError::Handover {
            path: self.handover_path("target.f64"),
            message: "the target is missing".into(),
        })?;
        let (clean_target, force) = (read("clean_target.f64")?, read("force.f64")?);
        let sensor_sigma = read("sensor_noise.f64")?;
        let (n_in, n_out) = (channels.inputs.len(), channels.outputs.len());
        let check = |name: &str, len: usize, per: usize| {
            if per == 0 || !len.is_multiple_of(per) {
                return Err(RunDirError::Handover {
                    path: self.handover_path(name),
                    message: format!("{len} values are not whole samples of {per} channels"),
                });
            }
            Ok(())
        };
        check("target.f64", target.len(), n_out)?;
        if let Some(c) = &clean_target {
            check("clean_target.f64", c.len(), n_out)?;
        }
        if let Some(f) = &force {
            check("force.f64", f.len(), n_in)?;
        }
        if let Some(s) = &sensor_sigma {
            if s.len() != n_out {
                return Err(RunDirError::Handover {
                    path: self.handover_path("sensor_noise.f64"),
                    message: format!("{} noise levels for {n_out} outputs", s.len()),
                });
            }
        }
        Ok(Handover { channels, target, clean_target, force, sensor_sigma })
    }

    /// What a campaign started `--from` an earlier run starts from: that run's FRF table
    /// (`pipeline/start_frf.bin`) and drive (`pipeline/start_drive.f64`), each when present.
    pub fn read_start(&self) -> crate::Result<(Option<crate::FrfTable>, Option<Vec<f64>>)> {
        let frf_path = self.handover_path(START_FRF);
        let frf = if frf_path.is_file() {
            let bytes = std::fs::read(&frf_path).map_err(|source| RunDirError::Io {
                op: "read",
                path: frf_path.clone(),
                source,
            })?;
            Some(crate::frf_bin::parse_frf_bin(&bytes, &frf_path)?)
        } else {
            None
        };
        let drive_path = self.handover_path(START_DRIVE);
        let drive = if drive_path.is_file() {
            Some(read_f64_file(&drive_path).map_err(|source| RunDirError::Io {
                op: "read",
                path: drive_path,
                source,
            })?)
        } else {
            None
        };
        Ok((frf, drive))
    }

    /// Writes what a campaign starts from (see [`RunDir::read_start`]): a copy of the earlier
    /// run's `frf.bin`, and the drive.
    pub fn write_start(&self, frf_bin: Option<&std::path::Path>, drive: Option<&[f64]>) -> crate::Result<()> {
        if let Some(src) = frf_bin {
            let to = self.handover_path(START_FRF);
            std::fs::copy(src, &to).map_err(|source| RunDirError::Io { op: "write", path: to, source })?;
        }
        if let Some(d) = drive {
            let to = self.handover_path(START_DRIVE);
            write_f64_file(&to, d).map_err(|source| RunDirError::Io { op: "write", path: to, source })?;
        }
        Ok(())
    }
}

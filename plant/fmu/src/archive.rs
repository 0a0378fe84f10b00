//! The FMU file: a zip archive with `modelDescription.xml` at its root and one shared library
//! per platform under `binaries/<platform>/` (FMI 2.0 names platforms `linux64`, ...; FMI 3.0
//! by platform tuples, `x86_64-linux`, ...). [`Fmu::open`] reads and checks the description
//! without unpacking anything or loading any code; [`Fmu::unpack`] extracts the archive into a
//! private temporary directory (removed when dropped) for the loader.

use crate::description::{DescriptionError, Interface, ModelDescription};
use crate::error::FmuError;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The FMI 2.0 platform directory of the machine rigloop runs on, if FMI 2.0 names one.
pub fn platform() -> Option<&'static str> {
    if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        Some("linux64")
    } else if cfg!(all(target_os = "linux", target_arch = "x86")) {
        Some("linux32")
    } else if cfg!(all(target_os = "macos", target_arch = "x86_64")) {
        Some("darwin64")
    } else {
        None
    }
}

/// The FMI 3.0 platform tuple of the machine rigloop runs on, if FMI 3.0 names one.
pub fn platform3() -> Option<&'static str> {
    if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        Some("x86_64-linux")
    } else if cfg!(all(target_os = "linux", target_arch = "aarch64")) {
        Some("aarch64-linux")
    } else if cfg!(all(target_os = "linux", target_arch = "x86")) {
        Some("x86-linux")
    } else if cfg!(all(target_os = "macos", target_arch = "x86_64")) {
        Some("x86_64-darwin")
    } else if cfg!(all(target_os = "macos", target_arch = "aarch64")) {
        Some("aarch64-darwin")
    } else {
        None
    }
}

/// The binaries directory of this machine for the FMI version of `description`.
pub fn platform_for(description: &ModelDescription) -> Option<&'static str> {
    if description.is_fmi3() {
        platform3()
    } else {
        platform()
    }
}

/// The shared-library suffix of this platform.
fn library_suffix() -> &'static str {
    if cfg!(target_os = "macos") {
        "dylib"
    } else {
        "so"
    }
}

/// An opened FMU: its description read and checked, its archive's entry names listed.
#[derive(Debug, Clone)]
pub struct Fmu {
    path: PathBuf,
    description: ModelDescription,
    entries: Vec<String>,
}

/// An FMU unpacked into a private temporary directory, removed when this is dropped.
#[derive(Debug)]
pub struct Unpacked {
    dir: tempfile::TempDir,
}

impl Unpacked {
    /// The directory the archive was unpacked into.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Fmu {
    /// Opens `path`: a zip archive whose `modelDescription.xml` is an FMI 2.0 or 3.0
    /// description.
    pub fn open(path: &Path) -> Result<Fmu, FmuError> {
        let shown = path.display().to_string();
        if !path.exists() {
            return Err(FmuError::Missing { path: shown });
        }
        let file =
            std::fs::File::open(path).map_err(|e| FmuError::Io { path: shown.clone(), detail: e.to_string() })?;
        let mut zip =
            zip::ZipArchive::new(file).map_err(|e| FmuError::NotZip { path: shown.clone(), detail: e.to_string() })?;
        let entries: Vec<String> = zip.file_names().map(str::to_string).collect();
        let mut text = String::new();
        {
            let mut entry = zip.by_name("modelDescription.xml").map_err(|e| match e {
                zip::result::ZipError::FileNotFound => FmuError::NoDescription { path: shown.clone() },
                e => FmuError::NotZip { path: shown.clone(), detail: e.to_string() },
            })?;
            entry.read_to_string(&mut text).map_err(|e| FmuError::BadDescription {
                path: shown.clone(),
                detail: format!("cannot be read as UTF-8 text: {e}"),
            })?;
        }
        let description = ModelDescription::parse(&text).map_err(|e| match e {
            DescriptionError::Version(version) => FmuError::UnsupportedVersion { path: shown.clone(), version },
            DescriptionError::Invalid(detail) => FmuError::BadDescription { path: shown.clone(), detail },
        })?;
        Ok(Fmu { path: path.to_path_buf(), description, entries })
    }

    /// The FMU's path as opened.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its model description.
    pub fn description(&self) -> &ModelDescription {
        &self.description
    }

    /// The archive entry of the shared library of `interface` for this platform
    /// (`binaries/linux64/<modelIdentifier>.so` for FMI 2.0,
    /// `binaries/x86_64-linux/<modelIdentifier>.so` for FMI 3.0).
    pub fn binary_entry(&self, interface: Interface) -> Result<String, FmuError> {
        let shown = self.path.display().to_string();
        let info = self.description.interface(interface).ok_or_else(|| FmuError::InterfaceNotOffered {
            path: shown.clone(),
            asked: interface.as_str(),
            offered: offered(&self.description),
        })?;
        let Some(platform) = platform_for(&self.description) else {
            let version = if self.description.is_fmi3() { "3.0" } else { "2.0" };
            return Err(FmuError::NoBinary {
                path: shown,
                expected: format!("a binary for a platform FMI {version} names (this one has none)"),
            });
        };
        let entry = format!("binaries/{platform}/{}.{}", info.model_identifier, library_suffix());
        if !self.entries.contains(&entry) {
            return Err(FmuError::NoBinary { path: shown, expected: entry });
        }
        Ok(entry)
    }

    /// Unpacks the whole archive into a new private temporary directory (entries that would
    /// land outside it are refused).
    pub fn unpack(&self) -> Result<Unpacked, FmuError> {
        let shown = self.path.display().to_string();
        let io = |e: std::io::Error| FmuError::Io { path: shown.clone(), detail: e.to_string() };
        let dir = tempfile::Builder::new().prefix("rigloop-fmu-").tempdir().map_err(io)?;
        let file = std::fs::File::open(&self.path).map_err(io)?;
        let mut zip =
            zip::ZipArchive::new(file).map_err(|e| FmuError::NotZip { path: shown.clone(), detail: e.to_string() })?;
        for i in 0..zip.len() {
            let mut entry =
                zip.by_index(i).map_err(|e| FmuError::NotZip { path: shown.clone(), detail: e.to_string() })?;
            let Some(relative) = entry.enclosed_name() else {
                return Err(FmuError::BadDescription {
                    path: shown.clone(),
                    detail: format!("archive entry '{}' would unpack outside the FMU's directory", entry.name()),
                });
            };
            let target = dir.path().join(relative);
            if entry.is_dir() {
                std::fs::create_dir_all(&target).map_err(io)?;
                continue;
            }
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent).map_err(io)?;
            }
            let mut out = std::fs::File::create(&target).map_err(io)?;
            std::io::copy(&mut entry, &mut out).map_err(io)?;
        }
        Ok(Unpacked { dir })
    }
}

/// The interfaces a description offers, in words.
pub(crate) fn offered(d: &ModelDescription) -> String {
    let names: Vec<&str> = d.interfaces().iter().map(|i| i.as_str()).collect();
    names.join(" and ")
}

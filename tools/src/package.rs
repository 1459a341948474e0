//! Writes `.fmu` archives: `modelDescription.xml`, one binary per platform
//! (`binaries/linux64/<modelIdentifier>.so`, `binaries/win64/<modelIdentifier>.dll`),
//! `documentation/index.html` and `documentation/licenses/`, with forward slashes, deflate,
//! no ZIP64.

pub mod elf;
pub mod licenses;

use pendulum_fmu::fmi2::ModelInfo;
use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

/// The FMI platform folder of the binaries a native Linux build produces.
pub const PLATFORM: &str = "linux64";

/// An FMI 2.0 platform this project builds binaries for (FMI 2.0 standard, section 2.1.9).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Platform {
    /// x86-64 Linux, glibc 2.17 or newer.
    Linux64,
    /// x86-64 Windows 10 or newer.
    Win64,
}

impl Platform {
    /// Every platform, in the order their binaries are packaged.
    pub const ALL: [Platform; 2] = [Platform::Linux64, Platform::Win64];

    /// The FMI name, which is also the folder under `binaries/`.
    pub fn name(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
        }
    }

    /// The file extension of the shared library (without the dot).
    pub fn extension(self) -> &'static str {
        match self {
            Platform::Linux64 => "so",
            Platform::Win64 => "dll",
        }
    }

    /// `linux64` or `win64`; anything else is an error listing the names.
    pub fn parse(name: &str) -> Result<Platform, String> {
        Platform::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Platform::ALL.iter().map(|p| p.name()).collect();
                format!("unknown platform {name:?} (known: {})", names.join(", "))
            })
    }

    /// The platform this program runs on, if it is one FMUs carry binaries for.
    pub fn current() -> Option<Platform> {
        if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
            Some(Platform::Linux64)
        } else if cfg!(all(windows, target_arch = "x86_64")) {
            Some(Platform::Win64)
        } else {
            None
        }
    }

    /// The FMI name of the platform this program runs on, also when no FMU of ours has it
    /// (FMI 2.0's names: `darwin64`, `linux32`, ...; `unknown` where FMI 2.0 has none).
    pub fn current_name() -> &'static str {
        match Platform::current() {
            Some(p) => p.name(),
            None if cfg!(all(target_os = "macos", target_arch = "x86_64")) => "darwin64",
            None if cfg!(all(target_os = "linux", target_arch = "x86")) => "linux32",
            None if cfg!(all(windows, target_arch = "x86")) => "win32",
            None => "unknown",
        }
    }

    /// The binary's path inside an FMU.
    pub fn binary_entry(self, model_identifier: &str) -> String {
        format!(
            "binaries/{}/{model_identifier}.{}",
            self.name(),
            self.extension()
        )
    }
}

/// A built shared library and the platform it is for.
#[derive(Clone, Debug)]
pub struct Binary {
    pub platform: Platform,
    pub library: PathBuf,
}

/// The `description` attribute of a model description.
pub fn description_of(info: &ModelInfo) -> String {
    let xml = info.model_description_xml;
    let marker = "description=\"";
    xml.find(marker)
        .and_then(|start| {
            let rest = &xml[start + marker.len()..];
            rest.find('"').map(|end| rest[..end].to_string())
        })
        .unwrap_or_default()
}

/// Writes `<out_dir>/<modelIdentifier>.fmu` with `library` as its linux64 binary; returns its path.
pub fn write_fmu(
    info: &ModelInfo,
    library: &Path,
    out_dir: &Path,
    documentation_html: &str,
) -> io::Result<PathBuf> {
    let binary = Binary {
        platform: Platform::Linux64,
        library: library.to_path_buf(),
    };
    write_fmu_for(info, &[binary], out_dir, documentation_html)
}

/// Writes `<out_dir>/<modelIdentifier>.fmu` with one binary per entry of `binaries`; returns
/// its path.
pub fn write_fmu_for(
    info: &ModelInfo,
    binaries: &[Binary],
    out_dir: &Path,
    documentation_html: &str,
) -> io::Result<PathBuf> {
    std::fs::create_dir_all(out_dir)?;
    let mut entries: Vec<(String, Vec<u8>)> = vec![(
        "modelDescription.xml".to_string(),
        info.model_description_xml.as_bytes().to_vec(),
    )];
    for binary in binaries {
        let bytes = std::fs::read(&binary.library).map_err(|e| {
            io::Error::new(
                e.kind(),
                format!(
                    "cannot read the {} FMU library {}: {e}",
                    binary.platform.name(),
                    binary.library.display()
                ),
            )
        })?;
        entries.push((binary.platform.binary_entry(info.model_identifier), bytes));
    }
    entries.push((
        "documentation/index.html".to_string(),
        documentation_html.as_bytes().to_vec(),
    ));
    let platforms: Vec<Platform> = binaries.iter().map(|b| b.platform).collect();
    for (name, text) in licenses::files(&platforms) {
        entries.push((format!("documentation/licenses/{name}"), text.into_bytes()));
    }
    let path = out_dir.join(format!("{}.fmu", info.model_identifier));
    write_zip(&path, &entries)?;
    Ok(path)
}

fn write_zip(path: &Path, entries: &[(String, Vec<u8>)]) -> io::Result<()> {
    let mut zip = ZipWriter::new(File::create(path)?);
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .large_file(false)
        .unix_permissions(0o644);
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options)
            .map_err(io::Error::other)?;
        zip.write_all(bytes)?;
    }
    zip.finish().map_err(io::Error::other)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn platform_names_are_fmi_names_and_round_trip() {
        for p in Platform::ALL {
            assert_eq!(Platform::parse(p.name()), Ok(p));
        }
        assert_eq!(
            Platform::Win64.binary_entry("M"),
            "binaries/win64/M.dll".to_string()
        );
        let err = Platform::parse("darwin64").unwrap_err();
        assert!(err.contains("linux64, win64"), "{err}");
    }
}

//! The platforms an FMU ships binaries for, and the check that a binary is one of them.
//!
//! The folders under `binaries/`: FMI 2.0's `linux64` (x86-64 Linux, `<modelIdentifier>.so`)
//! and `win64` (x86-64 Windows, `<modelIdentifier>.dll`), and for 64-bit Arm Linux, which FMI
//! 2.0's names do not cover, `aarch64-linux` (FMI 3.0's `<arch>-<os>` tuple, as FMI 2.0.4
//! uses it). A binary is recognised by its header: an ELF64 little-endian shared object with
//! `e_machine` 62 (x86-64) or 183 (AArch64), or a PE image with the DLL flag and machine
//! 0x8664 (x86-64), so that a Windows DLL cannot be packed as a Linux one or the reverse.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

/// A platform of `binaries/<folder>/<modelIdentifier>.<extension>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Platform {
    /// x86-64 Linux (glibc).
    Linux64,
    /// x86-64 Windows.
    Win64,
    /// 64-bit Arm Linux (glibc).
    Aarch64Linux,
}

/// A binary to pack for a platform.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Binary {
    /// The platform the binary is for.
    pub platform: Platform,
    /// The binary's file (renamed to `<modelIdentifier>.<extension>` in the FMU).
    pub path: PathBuf,
}

/// A platform name that is none of [`Platform::ALL`].
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("unknown platform '{0}': expected one of linux64, win64, aarch64-linux")]
pub struct UnknownPlatform(pub String);

impl Platform {
    /// Every platform, in the order the FMU lists them.
    pub const ALL: [Platform; 3] = [Platform::Linux64, Platform::Win64, Platform::Aarch64Linux];

    /// The folder under `binaries/`.
    pub fn folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
            Platform::Aarch64Linux => "aarch64-linux",
        }
    }

    /// The binary's file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Platform::Linux64 | Platform::Aarch64Linux => "so",
            Platform::Win64 => "dll",
        }
    }

    /// The Rust target triple that builds this platform's binary.
    pub fn target_triple(self) -> &'static str {
        match self {
            Platform::Linux64 => "x86_64-unknown-linux-gnu",
            Platform::Win64 => "x86_64-pc-windows-gnu",
            Platform::Aarch64Linux => "aarch64-unknown-linux-gnu",
        }
    }

    /// The file name Cargo gives this crate's library on this platform.
    pub fn library_file_name(self) -> &'static str {
        match self {
            Platform::Linux64 | Platform::Aarch64Linux => "libked_fmu.so",
            Platform::Win64 => "ked_fmu.dll",
        }
    }

    /// The path of this platform's binary inside the FMU.
    pub fn archive_path(self, model_identifier: &str) -> String {
        format!(
            "binaries/{}/{model_identifier}.{}",
            self.folder(),
            self.extension()
        )
    }

    /// The platform whose binary `bytes` are, or what they are instead.
    pub fn of_binary(bytes: &[u8]) -> Result<Platform, String> {
        if bytes.starts_with(b"\x7fELF") {
            return elf_platform(bytes);
        }
        if bytes.starts_with(b"MZ") {
            return pe_platform(bytes);
        }
        Err("neither an ELF nor a PE file".into())
    }
}

fn u16_le(bytes: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(bytes.get(at..at + 2)?.try_into().ok()?))
}

fn u32_le(bytes: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
}

/// ELF header: class at 4 (2 = 64-bit), data at 5 (1 = little-endian), `e_type` at 16
/// (3 = shared object), `e_machine` at 18.
fn elf_platform(bytes: &[u8]) -> Result<Platform, String> {
    let (class, data) = (bytes.get(4), bytes.get(5));
    if class != Some(&2) || data != Some(&1) {
        return Err("an ELF file that is not 64-bit little-endian".into());
    }
    match (u16_le(bytes, 16), u16_le(bytes, 18)) {
        (Some(3), Some(62)) => Ok(Platform::Linux64),
        (Some(3), Some(183)) => Ok(Platform::Aarch64Linux),
        (Some(3), Some(machine)) => Err(format!("an ELF shared object for machine {machine}")),
        (Some(kind), _) => Err(format!("an ELF file of type {kind}, not a shared object")),
        (None, _) => Err("a truncated ELF header".into()),
    }
}

/// PE image: `e_lfanew` at 0x3c points at `PE\0\0`, followed by the machine (u16) and, 18
/// bytes after it, the characteristics (0x2000: DLL).
fn pe_platform(bytes: &[u8]) -> Result<Platform, String> {
    let header = u32_le(bytes, 0x3c).ok_or("a truncated DOS header")? as usize;
    if bytes.get(header..header + 4) != Some(b"PE\0\0") {
        return Err("an MZ file without a PE header".into());
    }
    let machine = u16_le(bytes, header + 4).ok_or("a truncated PE header")?;
    let characteristics = u16_le(bytes, header + 22).ok_or("a truncated PE header")?;
    if characteristics & 0x2000 == 0 {
        return Err("a PE image that is not a DLL".into());
    }
    match machine {
        0x8664 => Ok(Platform::Win64),
        other => Err(format!("a DLL for machine {other:#06x}")),
    }
}

impl fmt::Display for Platform {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.folder())
    }
}

impl FromStr for Platform {
    type Err = UnknownPlatform;

    fn from_str(s: &str) -> Result<Platform, UnknownPlatform> {
        Platform::ALL
            .into_iter()
            .find(|p| p.folder() == s)
            .ok_or_else(|| UnknownPlatform(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 64-byte ELF64 little-endian header of type `kind` for `machine`.
    fn elf_header(kind: u16, machine: u16) -> Vec<u8> {
        let mut h = vec![0u8; 64];
        h[..4].copy_from_slice(b"\x7fELF");
        h[4] = 2;
        h[5] = 1;
        h[6] = 1;
        h[16..18].copy_from_slice(&kind.to_le_bytes());
        h[18..20].copy_from_slice(&machine.to_le_bytes());
        h
    }

    /// DOS header, PE signature at 0x80, machine and characteristics.
    fn pe_header(machine: u16, characteristics: u16) -> Vec<u8> {
        let mut h = vec![0u8; 0x80 + 24];
        h[..2].copy_from_slice(b"MZ");
        h[0x3c..0x40].copy_from_slice(&0x80u32.to_le_bytes());
        h[0x80..0x84].copy_from_slice(b"PE\0\0");
        h[0x84..0x86].copy_from_slice(&machine.to_le_bytes());
        h[0x96..0x98].copy_from_slice(&characteristics.to_le_bytes());
        h
    }

    #[test]
    fn names_folders_and_extensions() {
        for p in Platform::ALL {
            assert_eq!(p.folder().parse::<Platform>(), Ok(p));
            assert_eq!(p.to_string(), p.folder());
        }
        assert_eq!(
            Platform::Aarch64Linux.archive_path("FourBarKED"),
            "binaries/aarch64-linux/FourBarKED.so"
        );
        assert_eq!(
            Platform::Win64.archive_path("FourBarKED"),
            "binaries/win64/FourBarKED.dll"
        );
        let err = "darwin64".parse::<Platform>().unwrap_err();
        assert_eq!(
            err.to_string(),
            "unknown platform 'darwin64': expected one of linux64, win64, aarch64-linux"
        );
    }

    #[test]
    fn recognises_binaries_by_their_headers() {
        assert_eq!(
            Platform::of_binary(&elf_header(3, 62)),
            Ok(Platform::Linux64)
        );
        assert_eq!(
            Platform::of_binary(&elf_header(3, 183)),
            Ok(Platform::Aarch64Linux)
        );
        assert_eq!(
            Platform::of_binary(&pe_header(0x8664, 0x2022)),
            Ok(Platform::Win64)
        );
        assert_eq!(
            Platform::of_binary(&elf_header(2, 62)),
            Err("an ELF file of type 2, not a shared object".into())
        );
        assert_eq!(
            Platform::of_binary(&elf_header(3, 40)),
            Err("an ELF shared object for machine 40".into())
        );
        assert_eq!(
            Platform::of_binary(&pe_header(0x8664, 0x0022)),
            Err("a PE image that is not a DLL".into())
        );
        assert_eq!(
            Platform::of_binary(&pe_header(0xaa64, 0x2022)),
            Err("a DLL for machine 0xaa64".into())
        );
        assert_eq!(
            Platform::of_binary(b"MZ"),
            Err("a truncated DOS header".into())
        );
        assert_eq!(
            Platform::of_binary(b"\x7fELF\x01\x01"),
            Err("an ELF file that is not 64-bit little-endian".into())
        );
        assert_eq!(
            Platform::of_binary(b"#!/bin/sh"),
            Err("neither an ELF nor a PE file".into())
        );
        let built = std::fs::read(std::env::current_exe().unwrap()).unwrap();
        let host = if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
            Some(Platform::Linux64)
        } else if cfg!(all(target_os = "linux", target_arch = "aarch64")) {
            Some(Platform::Aarch64Linux)
        } else {
            None
        };
        if let Some(host) = host {
            // The test executable itself is a position-independent executable: ELF type 3.
            assert_eq!(Platform::of_binary(&built), Ok(host));
        }
    }
}

//! `ked export` with binaries for several platforms: each lands in its FMI 2.0.4 folder
//! (`binaries/linux64`, `binaries/win64`, `binaries/aarch64-linux`) renamed to
//! `<modelIdentifier>.so/.dll`, byte for byte; a binary of another platform, an unknown
//! platform, a platform named twice or without a binary is refused with a message naming it,
//! and no FMU is written.
//!
//! The win64 and aarch64-linux binaries here are stand-ins with the right headers (the real
//! ones are cross-built and run on their emulated platforms by
//! `scripts/export-all-platforms.sh` and `tests/platforms/test_platforms.py`).

mod common;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `ked args...`; returns (success, stderr).
fn ked(args: &[&str]) -> (bool, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_ked"))
        .args(args)
        .output()
        .expect("run ked");
    (
        output.status.success(),
        String::from_utf8(output.stderr).unwrap(),
    )
}

/// A PE header of an x86-64 DLL, padded: what `ked export` checks of a win64 binary.
fn win64_stand_in(dir: &Path) -> PathBuf {
    let mut h = vec![0u8; 0x200];
    h[..2].copy_from_slice(b"MZ");
    h[0x3c..0x40].copy_from_slice(&0x80u32.to_le_bytes());
    h[0x80..0x84].copy_from_slice(b"PE\0\0");
    h[0x84..0x86].copy_from_slice(&0x8664u16.to_le_bytes());
    h[0x96..0x98].copy_from_slice(&0x2022u16.to_le_bytes());
    let path = dir.join("ked_fmu.dll");
    std::fs::write(&path, h).unwrap();
    path
}

/// An ELF64 header of an AArch64 shared object, padded.
fn aarch64_stand_in(dir: &Path) -> PathBuf {
    let mut h = vec![0u8; 0x200];
    h[..4].copy_from_slice(b"\x7fELF");
    h[4] = 2;
    h[5] = 1;
    h[6] = 1;
    h[16..18].copy_from_slice(&3u16.to_le_bytes());
    h[18..20].copy_from_slice(&183u16.to_le_bytes());
    let path = dir.join("libked_fmu_aarch64.so");
    std::fs::write(&path, h).unwrap();
    path
}

/// The FMU as a zip archive.
fn entries(fmu: &Path) -> zip::ZipArchive<std::fs::File> {
    zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap()
}

/// The names under `binaries/` in the archive.
fn binaries_in(archive: &zip::ZipArchive<std::fs::File>) -> Vec<String> {
    archive
        .file_names()
        .map(|n| n.unwrap().into_owned())
        .filter(|n| n.starts_with("binaries/"))
        .collect()
}

fn bytes_of(archive: &mut zip::ZipArchive<std::fs::File>, name: &str) -> Vec<u8> {
    let mut bytes = Vec::new();
    archive
        .by_name(name)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .read_to_end(&mut bytes)
        .unwrap();
    bytes
}

#[test]
fn every_platform_in_its_folder() {
    let dir = common::scratch_folder("every platform");
    let linux = common::library_path();
    let win = win64_stand_in(&dir);
    let arm = aarch64_stand_in(&dir);
    let fmu = dir.join("All.fmu");
    let (ok, err) = ked(&[
        "export",
        "--drive",
        "torque",
        "--platform",
        "linux64,win64,aarch64-linux",
        "--library",
        linux.to_str().unwrap(),
        "--binary",
        &format!("win64={}", win.display()),
        "--binary",
        &format!("aarch64-linux={}", arm.display()),
        "-o",
        fmu.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let mut archive = entries(&fmu);
    let mut binaries = binaries_in(&archive);
    binaries.sort();
    assert_eq!(
        binaries,
        [
            "binaries/aarch64-linux/FourBarKED_Torque.so",
            "binaries/linux64/FourBarKED_Torque.so",
            "binaries/win64/FourBarKED_Torque.dll",
        ]
    );
    for (name, path) in [
        ("binaries/linux64/FourBarKED_Torque.so", &linux),
        ("binaries/win64/FourBarKED_Torque.dll", &win),
        ("binaries/aarch64-linux/FourBarKED_Torque.so", &arm),
    ] {
        assert_eq!(
            bytes_of(&mut archive, name),
            std::fs::read(path).unwrap(),
            "{name}"
        );
        let mode = archive.by_name(name).unwrap().unix_mode().unwrap();
        assert_eq!(mode & 0o777, 0o755, "{name}");
    }

    // Without --platform: linux64 and the platforms given with --binary.
    let fmu = dir.join("Two.fmu");
    let (ok, err) = ked(&[
        "export",
        "--library",
        linux.to_str().unwrap(),
        "--binary",
        &format!("win64={}", win.display()),
        "-o",
        fmu.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let mut binaries = binaries_in(&entries(&fmu));
    binaries.sort();
    assert_eq!(
        binaries,
        [
            "binaries/linux64/FourBarKED.so",
            "binaries/win64/FourBarKED.dll"
        ]
    );

    // One platform alone: the FMU has no linux64 binary.
    let fmu = dir.join("WinOnly.fmu");
    let (ok, err) = ked(&[
        "export",
        "--platform",
        "win64",
        "--binary",
        &format!("win64={}", win.display()),
        "-o",
        fmu.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let binaries = binaries_in(&entries(&fmu));
    assert_eq!(binaries, ["binaries/win64/FourBarKED.dll"]);
}

#[test]
fn wrong_or_missing_binaries_are_refused() {
    let dir = common::scratch_folder("refused");
    let linux = common::library_path();
    let win = win64_stand_in(&dir);
    let fmu = dir.join("x.fmu");
    let out = fmu.to_str().unwrap();
    let refused = |args: &[&str], fragment: &str| {
        let (ok, err) = ked(args);
        assert!(!ok, "{args:?} succeeded");
        assert!(err.contains(fragment), "{args:?}: {err}");
        assert!(!fmu.exists(), "{args:?} wrote the FMU");
    };
    refused(
        &[
            "export",
            "--binary",
            &format!("linux64={}", win.display()),
            "-o",
            out,
        ],
        &format!(
            "{} is not a binary for linux64: it is a binary for win64",
            win.display()
        ),
    );
    refused(
        &[
            "export",
            "--library",
            linux.to_str().unwrap(),
            "--binary",
            &format!("aarch64-linux={}", linux.display()),
            "-o",
            out,
        ],
        &format!(
            "{} is not a binary for aarch64-linux: it is a binary for linux64",
            linux.display()
        ),
    );
    let script = dir.join("script.sh");
    std::fs::write(&script, "#!/bin/sh\n").unwrap();
    refused(
        &[
            "export",
            "--platform",
            "win64",
            "--binary",
            &format!("win64={}", script.display()),
            "-o",
            out,
        ],
        "is not a binary for win64: it is neither an ELF nor a PE file",
    );
    refused(
        &[
            "export",
            "--platform",
            "win64",
            "--binary",
            &format!("win64={}", win.display()),
            "--binary",
            &format!("win64={}", win.display()),
            "-o",
            out,
        ],
        "--binary win64 is given twice",
    );
    refused(
        &["export", "--platform", "darwin64", "-o", out],
        "unknown platform 'darwin64': expected one of linux64, win64, aarch64-linux",
    );
    refused(
        &["export", "--binary", "win64", "-o", out],
        "'win64' is not PLATFORM=FILE",
    );
    refused(
        &[
            "export",
            "--library",
            linux.to_str().unwrap(),
            "--binary",
            &format!("linux64={}", linux.display()),
            "-o",
            out,
        ],
        "--library and --binary linux64=FILE both give the linux64 binary",
    );
    refused(
        &[
            "export",
            "--platform",
            "linux64",
            "--library",
            linux.to_str().unwrap(),
            "--binary",
            &format!("win64={}", win.display()),
            "-o",
            out,
        ],
        "is for a platform not in --platform",
    );
    // No aarch64 binary given, none in this target folder (the test build has none).
    if !PathBuf::from(env!("CARGO_BIN_EXE_ked"))
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("aarch64-unknown-linux-gnu/release/libked_fmu.so")
        .exists()
    {
        refused(
            &[
                "export",
                "--platform",
                "linux64,aarch64-linux",
                "--library",
                linux.to_str().unwrap(),
                "-o",
                out,
            ],
            "no aarch64-linux binary: pass --binary aarch64-linux=FILE",
        );
    }
}

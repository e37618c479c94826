"""Every binary of the multi-platform FMUs, run on its own platform.

Run by scripts/export-all-platforms.sh (with .venv-build), which builds the binaries and the
C driver tests/driver/driver.c for each platform and passes:

- KED_FMU, KED_FMU_TORQUE: the multi-platform FMUs;
- KED_PLATFORMS: the platforms that were built and must be in them (comma-separated);
- KED_DRIVERS: the folder of driver-linux64, driver-aarch64, driver-win64.exe (and, beside
  the latter, the test-only bcryptprimitives.dll stand-in that Wine 8 lacks);
- KED_REFERENCE_LIBRARY: libked_fmu.so of the normal `cargo build --release`;
- KED_GLIBC_BASELINE: the oldest glibc the Linux binaries must load on (2.17).

Each binary runs 1080 steps of 1 ms of both drives (the angle drive at 600 rpm, the torque
drive coasting from 600 rpm under a constant torque) through the driver, natively (linux64),
under qemu-aarch64 (aarch64-linux) or under wine64 (win64); its outputs are compared with
those of the linux64 binary: bit for bit for aarch64-linux (glibc's math functions on both);
for win64 (the one platform whose math library, the Windows C runtime's, is not glibc's: the
outputs first differ, in the last bits, within 30 steps) the largest deviation of any output,
relative to that output's largest magnitude over the run, must stay within WIN64_FACTOR times
what a one-ulp change of the crank speed (up or down, the larger) does to the linux64 run
itself: the model's amplification of a last-bit difference over 1080 steps (measured: 1.8e-10
angle drive, 2.8e-9 torque drive, against 2.1e-10 and 3.9e-9 for the ulp). The linux64
binary (zig, glibc 2.17 baseline) gives bit for bit the outputs of the normal build. Each
Linux binary requires no GLIBC symbol version newer than the baseline, and no binary carries
debug info.
"""

import math
import os
import shutil
import struct
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path, PureWindowsPath

import pytest
from elftools.elf.elffile import ELFFile
from elftools.elf.gnuversions import GNUVerNeedSection

STEPS = 1080
STEP = 1e-3
EVERY = 10
OMEGA = 20.0 * math.pi  # 600 rpm in rad/s
TORQUE = 20.0  # N.m, the torque drive's constant input
WIN64_FACTOR = 4.0

FMUS = {"angle": os.environ.get("KED_FMU"), "torque": os.environ.get("KED_FMU_TORQUE")}
PLATFORMS = [p for p in os.environ.get("KED_PLATFORMS", "").split(",") if p]
DRIVERS = Path(os.environ.get("KED_DRIVERS", "."))
REFERENCE = os.environ.get("KED_REFERENCE_LIBRARY")
BASELINE = tuple(int(x) for x in os.environ.get("KED_GLIBC_BASELINE", "2.17").split("."))

pytestmark = pytest.mark.skipif(
    not (FMUS["angle"] and FMUS["torque"] and PLATFORMS),
    reason="run by scripts/export-all-platforms.sh (KED_FMU, KED_FMU_TORQUE, KED_PLATFORMS)",
)

FOLDERS = {"linux64": "so", "win64": "dll", "aarch64-linux": "so"}


class Fmu:
    """An FMU unpacked into a folder: its GUID, identifier and value references."""

    def __init__(self, path, folder):
        with zipfile.ZipFile(path) as z:
            z.extractall(folder)
            self.names = z.namelist()
        root = ET.parse(folder / "modelDescription.xml").getroot()
        self.folder = folder
        self.guid = root.get("guid")
        self.identifier = root.find("CoSimulation").get("modelIdentifier")
        self.vr = {}
        self.outputs = []
        for v in root.iter("ScalarVariable"):
            self.vr[v.get("name")] = int(v.get("valueReference"))
            if v.get("causality") == "output" and v.find("Real") is not None:
                self.outputs.append(int(v.get("valueReference")))

    def binary(self, platform):
        return self.folder / "binaries" / platform / f"{self.identifier}.{FOLDERS[platform]}"

    def driver_arguments(self, drive, omega):
        vr = self.vr
        if drive == "angle":
            args = ["r", vr["crank.angle"], 0.0, omega, "r", vr["crank.speed"], omega, 0.0]
            args += ["r", vr["crank.acceleration"], 0.0, 0.0]
        else:
            args = ["p", vr["crank.speed0"], omega, "r", vr["crank.torque"], TORQUE, 0.0]
        for o in self.outputs:
            args += ["o", o]
        return [repr(a) if isinstance(a, float) else str(a) for a in args]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return {d: Fmu(p, tmp_path_factory.mktemp(d)) for d, p in FMUS.items()}


def windows_path(path):
    """The path wine64 maps a Unix path to (drive Z: is /)."""
    return str(PureWindowsPath("Z:/", *Path(path).resolve().parts[1:]))


def run_driver(platform, library, fmu, drive, omega=OMEGA):
    """The rows (t, outputs...) the driver prints for `library` on `platform`, the crank at
    `omega` (rad/s)."""
    resources = (fmu.folder / "resources").resolve()
    if platform == "win64":
        uri = "file:///" + windows_path(resources).replace("\\", "/")
        command = [shutil.which("wine64") or "/usr/lib/wine/wine64",
                   str(DRIVERS / "driver-win64.exe"), windows_path(library)]
    else:
        uri = resources.as_uri()
        command = [str(DRIVERS / "driver-linux64"), str(library)]
        if platform == "aarch64-linux":
            command = ["qemu-aarch64", "-L", "/usr/aarch64-linux-gnu",
                       str(DRIVERS / "driver-aarch64"), str(library)]
    command += [uri, fmu.guid, repr(STEP), str(STEPS), str(EVERY)]
    command += fmu.driver_arguments(drive, omega)
    env = dict(os.environ, WINEDEBUG="-all")
    result = subprocess.run(command, capture_output=True, text=True, env=env, timeout=900)
    assert result.returncode == 0, (
        f"{platform} driver exited {result.returncode}: {result.stderr[-2000:]}"
    )
    rows = [[float(x) for x in line.split()] for line in result.stdout.splitlines()]
    assert len(rows) == STEPS // EVERY + 1, result.stdout[-500:]
    assert all(len(r) == len(fmu.outputs) + 1 for r in rows)
    assert all(math.isfinite(x) for r in rows for x in r)
    return rows


_linux64 = {}


def linux64_rows(fmus, drive):
    if drive not in _linux64:
        fmu = fmus[drive]
        _linux64[drive] = run_driver("linux64", fmu.binary("linux64"), fmu, drive)
    return _linux64[drive]


def test_every_built_platform_is_packed(fmus):
    for drive, fmu in fmus.items():
        binaries = sorted(n for n in fmu.names if n.startswith("binaries/"))
        expected = sorted(
            f"binaries/{p}/{fmu.identifier}.{FOLDERS[p]}" for p in PLATFORMS
        )
        assert binaries == expected, drive


@pytest.mark.parametrize("platform", ["linux64", "aarch64-linux"])
def test_glibc_baseline(fmus, platform):
    if platform not in PLATFORMS:
        pytest.skip(f"{platform} was not built")
    for fmu in fmus.values():
        with open(fmu.binary(platform), "rb") as f:
            elf = ELFFile(f)
            versions = set()
            for section in elf.iter_sections():
                if isinstance(section, GNUVerNeedSection):
                    for _, auxiliaries in section.iter_versions():
                        versions.update(a.name for a in auxiliaries)
            assert not any(s.name.startswith(".debug_") for s in elf.iter_sections())
        glibc = {v for v in versions if v.startswith("GLIBC_")}
        assert "GLIBC_2.2.5" in glibc or "GLIBC_2.17" in glibc, versions
        newest = max(tuple(int(x) for x in v[len("GLIBC_"):].split(".")) for v in glibc)
        assert newest <= BASELINE, f"{platform} needs GLIBC_{'.'.join(map(str, newest))}"


def pe_section_names(data):
    """The section names of a PE image (long names from the COFF string table)."""
    header = struct.unpack_from("<I", data, 0x3C)[0]
    assert data[header:header + 4] == b"PE\0\0"
    sections, = struct.unpack_from("<H", data, header + 6)
    symbols, count = struct.unpack_from("<II", data, header + 12)
    optional, = struct.unpack_from("<H", data, header + 20)
    table = header + 24 + optional
    strings = symbols + 18 * count
    names = []
    for i in range(sections):
        raw = data[table + 40 * i:table + 40 * i + 8].rstrip(b"\0")
        if raw.startswith(b"/"):
            start = strings + int(raw[1:])
            raw = data[start:data.index(b"\0", start)]
        names.append(raw.decode())
    return names


def test_win64_carries_no_debug_info(fmus):
    if "win64" not in PLATFORMS:
        pytest.skip("win64 was not built")
    for fmu in fmus.values():
        names = pe_section_names(fmu.binary("win64").read_bytes())
        assert ".text" in names, names
        assert not [n for n in names if n.startswith(".debug")], names


@pytest.mark.parametrize("drive", ["angle", "torque"])
def test_linux64_equals_the_normal_build(fmus, drive):
    assert REFERENCE, "KED_REFERENCE_LIBRARY not given"
    fmu = fmus[drive]
    normal = run_driver("linux64", Path(REFERENCE), fmu, drive)
    assert linux64_rows(fmus, drive) == normal


def largest_deviation(rows, reference):
    """The largest |difference| of each output over the run, relative to its largest
    magnitude in `reference`."""
    worst = 0.0
    for k in range(len(reference[0])):
        scale = max(abs(r[k]) for r in reference)
        if scale == 0.0:
            assert all(r[k] == 0.0 for r in rows)
            continue
        worst = max(worst, max(abs(a[k] - b[k]) for a, b in zip(rows, reference)) / scale)
    return worst


@pytest.mark.parametrize("drive", ["angle", "torque"])
@pytest.mark.parametrize("platform", ["aarch64-linux", "win64"])
def test_outputs_equal_linux64(fmus, platform, drive):
    if platform not in PLATFORMS:
        pytest.skip(f"{platform} was not built")
    fmu = fmus[drive]
    rows = run_driver(platform, fmu.binary(platform), fmu, drive)
    reference = linux64_rows(fmus, drive)
    deviation = largest_deviation(rows, reference)
    print(f"{platform} {drive}: largest relative deviation from linux64 {deviation:.3g}")
    if platform == "aarch64-linux":
        assert rows == reference
    else:
        amplification = max(
            largest_deviation(
                run_driver("linux64", fmu.binary("linux64"), fmu, drive,
                           math.nextafter(OMEGA, direction)),
                reference,
            )
            for direction in (math.inf, -math.inf)
        )
        print(f"  linux64 with the crank speed one ulp up or down: {amplification:.3g}")
        assert 0.0 < amplification < 1e-7
        assert deviation <= WIN64_FACTOR * amplification

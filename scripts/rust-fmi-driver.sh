#!/usr/bin/env bash
# Builds the rust-fmi importer check (tests/importers/rust-fmi: the `fmi` crate loads a packaged
# FMU and replays a scenario of FMI calls; tests/python/test_rust_fmi.py runs it against fmpy).
# The crate's bindings come from bindgen, which needs libclang: Debian's libclang-dev is
# installed if missing (apt-get, through sudo unless root). Fails if it cannot be.
# Usage: scripts/rust-fmi-driver.sh   (prints the driver's path on the last line)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if ! dpkg -s libclang-dev >/dev/null 2>&1; then
  echo "installing Debian's libclang-dev (bindgen of the fmi crate)" >&2
  if [ "$(id -u)" -eq 0 ]; then sudo=(); else sudo=(sudo); fi
  mkdir -p "$root/out"
  if ! { "${sudo[@]}" apt-get update -qq \
      && DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq libclang-dev; } \
      >"$root/out/apt-libclang.log" 2>&1; then
    echo "apt-get install libclang-dev failed (out/apt-libclang.log): the rust-fmi importer check cannot be built" >&2
    exit 1
  fi
fi
target="$root/target/rust-fmi"
CARGO_TARGET_DIR="$target" cargo build --release --locked \
  --manifest-path "$root/tests/importers/rust-fmi/Cargo.toml" >&2
echo "$target/release/ked-rust-fmi-driver"

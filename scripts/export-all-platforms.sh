#!/usr/bin/env bash
# Builds the FMU's binary for every platform this machine can build, tests each on its own
# (emulated) platform, and writes out/FourBarKED.fmu and out/FourBarKED_Torque.fmu with all of
# them:
#   linux64        cargo zigbuild, glibc 2.17 baseline (rustup's toolchain; zig from .venv-build)
#   win64          Debian's rustc with -Zbuild-std and mingw-w64; tested under wine64
#   aarch64-linux  cargo zigbuild with Debian's rustc and -Zbuild-std, glibc 2.17 baseline;
#                  tested under qemu-aarch64
# darwin64 is not shipped: cargo-zigbuild links it, but nothing here can run it.
#
# Usage: scripts/export-all-platforms.sh [--platform linux64,win64,aarch64-linux] [--strict]
#   --platform  the platforms to build (default: all three)
#   --strict    exit nonzero also when a platform cannot be built (default: report it only)
# Installs what it needs (Debian packages with apt-get, ziglang and cargo-zigbuild from
# requirements-build.txt into .venv-build); a platform whose tools cannot be installed or
# whose build fails is reported as not built and left out of the FMUs. Exits nonzero when a
# built binary fails its test (tests/platforms/test_platforms.py), or the export fails.
# Build folders: target/cross-<platform>; work files: out/platforms/.
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

platforms="linux64,win64,aarch64-linux"
strict=0
while [ $# -gt 0 ]; do
  case "$1" in
    --platform) platforms="$2"; shift 2 ;;
    --platform=*) platforms="${1#--platform=}"; shift ;;
    --strict) strict=1; shift ;;
    *) echo "usage: $0 [--platform LIST] [--strict]" >&2; exit 2 ;;
  esac
done
IFS=, read -r -a wanted <<<"$platforms"
for p in "${wanted[@]}"; do
  case "$p" in
    linux64|win64|aarch64-linux) ;;
    darwin64) echo "darwin64: not shipped (cargo-zigbuild can link it, but nothing on this machine can run it to test it)" >&2; exit 2 ;;
    *) echo "unknown platform '$p': expected linux64, win64, aarch64-linux" >&2; exit 2 ;;
  esac
done

baseline=2.17
work="$root/out/platforms"
mkdir -p "$work"
declare -A status   # platform -> "built" or the reason it was not
declare -A binary   # platform -> built library
log() { echo "== $*" >&2; }
elapsed() { echo "$(( $(date +%s) - $1 )) s"; }
start_all=$(date +%s)

# --- tools ------------------------------------------------------------------------------------
# Debian packages each platform needs (gcc for the linux64 driver is on every machine that
# builds Rust; Debian's rustc 1.96 and its std source build std for the cross targets).
declare -A packages=(
  [linux64]="gcc"
  [win64]="rustc-web cargo-web rust-web-src gcc-mingw-w64-x86-64 wine64"
  [aarch64-linux]="rustc-web cargo-web rust-web-src gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user"
)
missing=()
for p in "${wanted[@]}"; do
  for pkg in ${packages[$p]}; do
    dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
  done
done
if [ ${#missing[@]} -gt 0 ]; then
  missing=($(printf '%s\n' "${missing[@]}" | sort -u))
  log "installing Debian packages: ${missing[*]}"
  t=$(date +%s)
  if [ "$(id -u)" -eq 0 ]; then sudo=(); else sudo=(sudo); fi
  { "${sudo[@]}" apt-get update -qq && DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq "${missing[@]}"; } >"$work/apt.log" 2>&1 \
    || echo "apt-get install failed (see $work/apt.log); the platforms that need the missing packages are not built" >&2
  log "apt-get: $(elapsed "$t")"
fi
for p in "${wanted[@]}"; do
  for pkg in ${packages[$p]}; do
    if ! dpkg -s "$pkg" >/dev/null 2>&1; then
      status[$p]="not built: Debian package $pkg could not be installed"
      break
    fi
  done
done

venv="$root/.venv-build"
stamp="$venv/.requirements.sha"
want=$(sha256sum requirements-build.txt | cut -d' ' -f1)
if [ ! -x "$venv/bin/python" ] || [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  log "installing requirements-build.txt into .venv-build"
  t=$(date +%s)
  { [ -x "$venv/bin/python" ] || python3 -m venv "$venv"; } \
    && "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r requirements-build.txt >&2 \
    && echo "$want" >"$stamp"
  log "venv: $(elapsed "$t")"
fi
if [ ! -x "$venv/bin/cargo-zigbuild" ] || [ ! -x "$venv/bin/pytest" ]; then
  echo "cannot install requirements-build.txt into .venv-build: no platform can be built or tested" >&2
  exit 1
fi
export PATH="$venv/bin:$PATH"

# --- builds -----------------------------------------------------------------------------------
# Debian's toolchain, for the targets rustup has no std for here.
debian_cargo=(env PATH="$venv/bin:/usr/bin:$PATH" RUSTC=/usr/bin/rustc CARGO=/usr/bin/cargo
  RUSTC_BOOTSTRAP=1 /usr/bin/cargo)
build() {
  local p=$1 t
  t=$(date +%s)
  log "building $p"
  case "$p" in
    linux64)
      CARGO_TARGET_DIR=target/cross-linux64 cargo zigbuild --release --locked --lib \
        --target "x86_64-unknown-linux-gnu.$baseline" >"$work/build-$p.log" 2>&1 \
        && binary[$p]=target/cross-linux64/x86_64-unknown-linux-gnu/release/libked_fmu.so ;;
    win64)
      CARGO_TARGET_DIR=target/cross-win64 CARGO_TARGET_X86_64_PC_WINDOWS_GNU_LINKER=x86_64-w64-mingw32-gcc \
        "${debian_cargo[@]}" build --release --locked --lib --target x86_64-pc-windows-gnu \
        -Zbuild-std=std,panic_unwind >"$work/build-$p.log" 2>&1 \
        && binary[$p]=target/cross-win64/x86_64-pc-windows-gnu/release/ked_fmu.dll ;;
    aarch64-linux)
      CARGO_TARGET_DIR=target/cross-aarch64 "${debian_cargo[@]}" zigbuild --release --locked --lib \
        --target "aarch64-unknown-linux-gnu.$baseline" -Zbuild-std=std,panic_unwind \
        >"$work/build-$p.log" 2>&1 \
        && binary[$p]=target/cross-aarch64/aarch64-unknown-linux-gnu/release/libked_fmu.so ;;
  esac
  if [ -n "${binary[$p]:-}" ] && [ -f "${binary[$p]}" ]; then
    status[$p]=built
    log "$p built in $(elapsed "$t"): ${binary[$p]} ($(stat -c %s "${binary[$p]}") bytes)"
  else
    unset "binary[$p]"
    status[$p]="not built: the build failed (see $work/build-$p.log)"
    tail -n 20 "$work/build-$p.log" >&2
  fi
}
# The C driver of the tests, per platform (and Wine's missing bcryptprimitives.dll, beside the
# win64 driver only).
driver() {
  local p=$1 src=tests/driver/driver.c flags=(-O2 -Wall -Wextra -std=c99)
  case "$p" in
    linux64) gcc "${flags[@]}" -o "$work/driver-linux64" "$src" -ldl ;;
    aarch64-linux) aarch64-linux-gnu-gcc "${flags[@]}" -o "$work/driver-aarch64" "$src" -ldl ;;
    win64) x86_64-w64-mingw32-gcc "${flags[@]}" -o "$work/driver-win64.exe" "$src" \
      && x86_64-w64-mingw32-gcc -O2 -Wall -shared -o "$work/bcryptprimitives.dll" \
        tests/driver/bcryptprimitives.c -lbcrypt ;;
  esac
}
for p in "${wanted[@]}"; do
  [ -n "${status[$p]:-}" ] && continue
  build "$p"
  if [ "${status[$p]}" = built ] && ! driver "$p" >"$work/driver-$p.log" 2>&1; then
    cat "$work/driver-$p.log" >&2
    status[$p]="built, but its test driver does not compile (see $work/driver-$p.log)"
    unset "binary[$p]"
  fi
done
# The linux64 driver runs every test's reference; without it nothing can be compared.
if [ ! -x "$work/driver-linux64" ]; then
  driver linux64 >"$work/driver-linux64.log" 2>&1 || { cat "$work/driver-linux64.log" >&2; exit 1; }
fi

# --- export and test --------------------------------------------------------------------------
log "building ked and the reference linux64 library (cargo build --release)"
cargo build --release --locked >&2 || exit 1
built=()
args=()
for p in "${wanted[@]}"; do
  if [ -n "${binary[$p]:-}" ]; then
    built+=("$p")
    args+=(--binary "$p=${binary[$p]}")
  fi
done
failed=0
if [ ${#built[@]} -eq 0 ]; then
  echo "no platform could be built: no FMU written" >&2
  failed=1
else
  list=$(IFS=,; echo "${built[*]}")
  mkdir -p out
  target/release/ked export --platform "$list" "${args[@]}" -o out/FourBarKED.fmu || failed=1
  target/release/ked export --drive torque --platform "$list" "${args[@]}" \
    -o out/FourBarKED_Torque.fmu || failed=1
  if [ "$failed" -eq 0 ]; then
    log "testing every binary on its platform (tests/platforms)"
    t=$(date +%s)
    export WINEPREFIX="${WINEPREFIX:-$work/wineprefix}" WINEDEBUG=-all
    KED_FMU="$root/out/FourBarKED.fmu" KED_FMU_TORQUE="$root/out/FourBarKED_Torque.fmu" \
      KED_PLATFORMS="$list" KED_DRIVERS="$work" KED_GLIBC_BASELINE="$baseline" \
      KED_REFERENCE_LIBRARY="$root/target/release/libked_fmu.so" \
      "$venv/bin/python" -m pytest -q -rs -s -p no:cacheprovider tests/platforms || failed=1
    log "tests: $(elapsed "$t")"
  fi
fi

# --- report -----------------------------------------------------------------------------------
echo "== platforms (total $(elapsed "$start_all"))"
for p in "${wanted[@]}"; do
  echo "$p: ${status[$p]}"
done
echo "darwin64: not shipped: cargo-zigbuild can link it, but no macOS and no emulator of it can run here to test it"
unbuilt=0
for p in "${wanted[@]}"; do [ "${status[$p]}" = built ] || unbuilt=1; done
if [ "$failed" -ne 0 ]; then
  echo "FAILED: a built binary failed its test or the export failed" >&2
  exit 1
fi
if [ "$strict" -eq 1 ] && [ "$unbuilt" -eq 1 ]; then
  echo "FAILED (--strict): a platform could not be built" >&2
  exit 1
fi
echo "wrote out/FourBarKED.fmu and out/FourBarKED_Torque.fmu with ${built[*]}"

#!/usr/bin/env bash
# Installs everything Gesticulate needs, idempotently, on Debian 12 (run as root): system
# packages, the Rust toolchain's wasm32 target, wasm-bindgen-cli at the Cargo.lock version and the
# trainer's Python environment. Each step checks first and does nothing when already done, so
# running it again is fast. Sourced by scripts/demo.sh and scripts/test.sh; can be run alone.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

say() { printf '\033[1m[setup]\033[0m %s\n' "$*"; }

# Free space (MiB) on the file system holding the project: a full disk otherwise surfaces as an
# obscure failure deep inside venv, pip or cargo.
free_mib() { df -Pm "$ROOT" | awk 'NR == 2 { print $4 }'; }
need_space() { # need_space MIB WHAT
  local have
  have="$(free_mib)"
  if [ -n "$have" ] && [ "$have" -lt "$1" ]; then
    echo "setup: $2 needs about $(($1 / 1024)) GiB of free disk, but only ${have} MiB are free" \
      "on the file system holding $ROOT; free some space and run again" >&2
    exit 1
  fi
}
if [ "$(free_mib)" -lt 2048 ] 2>/dev/null; then
  say "warning: only $(free_mib) MiB of disk free; builds may fail for want of space"
fi

# --- System packages --------------------------------------------------------------------------
APT_PACKAGES=(
  build-essential pkg-config ca-certificates curl git
  python3 python3-venv python3-dev
  mesa-vulkan-drivers   # lavapipe: headless Vulkan for the wgpu tests
  chromium chromium-driver  # browser tests
  espeak-ng             # synthesised speech for the synthetic corpus and the demo
  lame                  # MP3 encoder: the browser tests make an MP3 from real speech
)
command -v node >/dev/null 2>&1 || APT_PACKAGES+=(nodejs npm)
missing=()
for pkg in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]})); then
  say "installing system packages: ${missing[*]}"
  if [ "$(id -u)" -ne 0 ]; then
    echo "setup: installing packages needs root (run as root or install: ${missing[*]})" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# --- Rust ------------------------------------------------------------------------------------
export PATH="$HOME/.cargo/bin:$PATH"
if ! command -v cargo >/dev/null 2>&1; then
  say "installing the Rust toolchain with rustup"
  curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal \
    --component clippy,rustfmt
fi
if command -v rustup >/dev/null 2>&1; then
  if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
    say "adding the wasm32-unknown-unknown target"
    rustup target add wasm32-unknown-unknown
  fi
  for component in clippy rustfmt; do
    rustup component list --installed | grep -q "^$component" || rustup component add "$component"
  done
fi

# wasm-bindgen-cli must match the wasm-bindgen crate in Cargo.lock exactly.
WBG_VERSION="$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)"
if [ -n "$WBG_VERSION" ]; then
  if [ "$(wasm-bindgen --version 2>/dev/null | awk '{print $2}')" != "$WBG_VERSION" ]; then
    say "installing wasm-bindgen-cli $WBG_VERSION (takes a few minutes once)"
    cargo install wasm-bindgen-cli --version "$WBG_VERSION"
  fi
fi

# --- Trainer's Python environment --------------------------------------------------------------
VENV="$ROOT/trainer/.venv"
STAMP="$VENV/.gesticulate-installed"
WANT="$(sha256sum trainer/pyproject.toml | cut -d' ' -f1)"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$STAMP" 2>/dev/null)" != "$WANT" ]; then
  # torch from PyPI brings its CUDA libraries: about 6 GiB installed.
  need_space 7168 "the trainer's Python environment (torch)"
fi
if [ ! -x "$VENV/bin/pip" ]; then
  say "creating the trainer's virtual environment"
  # pip is bootstrapped in a second step so that its output is kept: venv swallows it. A venv
  # left half made is removed, so the next run starts over instead of finding no pip.
  ENSUREPIP_LOG="$ROOT/trainer/.ensurepip.log"
  if ! python3 -m venv --without-pip "$VENV" >"$ENSUREPIP_LOG" 2>&1 ||
    ! "$VENV/bin/python" -m ensurepip --upgrade --default-pip >>"$ENSUREPIP_LOG" 2>&1; then
    tail -n 30 "$ENSUREPIP_LOG" >&2
    rm -rf "$VENV"
    echo "setup: creating the trainer's virtual environment failed (log above; $(free_mib) MiB" \
      "of disk free)" >&2
    exit 1
  fi
  rm -f "$ENSUREPIP_LOG"
fi
if [ "$(cat "$STAMP" 2>/dev/null)" != "$WANT" ]; then
  say "installing the trainer and its dependencies (torch is large; once)"
  PIP_LOG="$VENV/pip-install.log"
  if ! { "$VENV/bin/pip" install --upgrade pip && "$VENV/bin/pip" install -e "trainer[dev]"; } >"$PIP_LOG" 2>&1; then
    tail -n 30 "$PIP_LOG" >&2
    echo "setup: installing the trainer failed (full log: $PIP_LOG)" >&2
    exit 1
  fi
  echo "$WANT" >"$STAMP"
fi

# --- Browser test tooling (Playwright driving the system Chromium) ----------------------------------
if [ -f web/package.json ]; then
  LOCK_HASH="$(cat web/package.json web/package-lock.json 2>/dev/null | sha256sum | cut -d' ' -f1)"
  if [ "$(cat web/node_modules/.gesticulate-installed 2>/dev/null)" != "$LOCK_HASH" ]; then
    say "installing the web tooling (npm)"
    (cd web && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm install --no-audit --no-fund --silent)
    echo "$LOCK_HASH" >web/node_modules/.gesticulate-installed
  fi
fi

# Headless wgpu uses lavapipe (Vulkan in software) when no GPU is present.
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
LVP_ICD=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
if [ -z "${VK_ICD_FILENAMES:-}" ] && [ -f "$LVP_ICD" ] && ! ls /dev/dri/renderD* >/dev/null 2>&1; then
  export VK_ICD_FILENAMES="$LVP_ICD"
fi
# Mesa's Vulkan loader complains on every start when there is no runtime dir (headless boxes).
if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "$XDG_RUNTIME_DIR" ]; then
  export XDG_RUNTIME_DIR="${TMPDIR:-/tmp}/gesticulate-runtime-$(id -u)"
  mkdir -p -m 700 "$XDG_RUNTIME_DIR"
fi
say "ready"

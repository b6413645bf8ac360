#!/usr/bin/env bash
# Installs everything Gesticulate needs, idempotently, on Debian 12 (run as root): system
# packages, the Rust toolchain's wasm32 target, wasm-bindgen-cli at the Cargo.lock version, the
# shared build caches and the trainer's Python environment. Each step checks first and does nothing when already done, so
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

# --- Caches outside the clone ------------------------------------------------------------------
# What takes long to build and changes rarely lives under GESTICULATE_CACHE (default
# ~/.cache/gesticulate), keyed by what defines it, so that a fresh clone reuses it and a change
# rebuilds it: cargo's target directory by Cargo.lock and the toolchain, the trainer's
# dependencies by their pinned list and the Python version. The two most recent of each are kept.
CACHE="${GESTICULATE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/gesticulate}"
mkdir -p "$CACHE"
prune_cache() { # prune_cache PREFIX KEEP_PATH: keeps KEEP_PATH and the newest other PREFIX*
  local old
  old="$(find "$CACHE" -maxdepth 1 -name "$1*" ! -path "$2" -printf '%T@ %p\n' | sort -rn | tail -n +2 | cut -d' ' -f2-)"
  [ -z "$old" ] || { say "removing old caches: $old"; echo "$old" | xargs rm -rf; }
}

# cargo's target directory: target/ in the clone is a link to the shared one, unless the clone
# already has a directory of its own (which is then used as it is).
if command -v cargo >/dev/null 2>&1; then
  TARGET_KEY="$( (cat Cargo.lock; rustc -vV) | sha256sum | cut -c1-16)"
  SHARED_TARGET="$CACHE/target-$TARGET_KEY"
  if [ -L target ] && [ "$(readlink target)" != "$SHARED_TARGET" ]; then
    rm target
  fi
  if [ ! -e target ]; then
    mkdir -p "$SHARED_TARGET"
    ln -s "$SHARED_TARGET" target
    say "target/ -> $SHARED_TARGET (shared build cache)"
  fi
  [ ! -L target ] || { touch "$SHARED_TARGET"; prune_cache target- "$SHARED_TARGET"; }
fi

# --- Trainer's Python environment --------------------------------------------------------------
# The dependencies (torch: about 6 GiB) are installed once per pinned list into a shared
# environment; the clone's trainer/.venv is a small environment of its own that sees the shared
# packages (a .pth file) and has the trainer installed from this clone (editable).
PYTHON_VERSION="$(python3 -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
# The pinned requirements: [project] dependencies and the dev extra of trainer/pyproject.toml.
REQUIREMENTS="$(python3 -c '
import tomllib
p = tomllib.load(open("trainer/pyproject.toml", "rb"))["project"]
print("\n".join([*p["dependencies"], *p["optional-dependencies"]["dev"]]))')"
DEPS_KEY="$( (echo "$PYTHON_VERSION"; echo "$REQUIREMENTS"; echo "setuptools>=68") | sha256sum | cut -c1-16)"
DEPS_VENV="$CACHE/trainer-deps-$DEPS_KEY"
if [ ! -f "$DEPS_VENV/.complete" ]; then
  need_space 7168 "the trainer's Python dependencies (torch)"
  say "installing the trainer's dependencies into $DEPS_VENV (torch is large; once per pinned list)"
  rm -rf "$DEPS_VENV"
  # pip is bootstrapped in a second step so that its output is kept: venv swallows it.
  LOG="$CACHE/trainer-deps-$DEPS_KEY.log"
  echo "$REQUIREMENTS" >"$CACHE/requirements-$DEPS_KEY.txt"
  if ! { python3 -m venv --without-pip "$DEPS_VENV" &&
    "$DEPS_VENV/bin/python" -m ensurepip --upgrade --default-pip &&
    "$DEPS_VENV/bin/python" -m pip install --upgrade pip "setuptools>=68" &&
    "$DEPS_VENV/bin/python" -m pip install -r "$CACHE/requirements-$DEPS_KEY.txt"; } >"$LOG" 2>&1; then
    tail -n 30 "$LOG" >&2
    rm -rf "$DEPS_VENV"
    echo "setup: installing the trainer's dependencies failed (full log: $LOG; $(free_mib) MiB" \
      "of disk free)" >&2
    exit 1
  fi
  rm -f "$LOG" "$CACHE/requirements-$DEPS_KEY.txt"
  touch "$DEPS_VENV/.complete"
fi
touch "$DEPS_VENV"
prune_cache trainer-deps- "$DEPS_VENV"

VENV="$ROOT/trainer/.venv"
STAMP="$VENV/.gesticulate-installed"
WANT="$DEPS_VENV $(sha256sum trainer/pyproject.toml | cut -d' ' -f1)"
if [ "$(cat "$STAMP" 2>/dev/null)" != "$WANT" ]; then
  say "linking the trainer's environment (trainer/.venv) to its dependencies"
  rm -rf "$VENV"
  python3 -m venv --without-pip "$VENV"
  SITE="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
  DEPS_SITE="$("$DEPS_VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
  echo "$DEPS_SITE" >"$SITE/gesticulate-trainer-deps.pth"
  # pip and setuptools come from the shared environment; the trainer itself from this clone.
  if ! "$VENV/bin/python" -m pip install --quiet --no-deps --no-build-isolation -e trainer \
    >"$CACHE/trainer-link.log" 2>&1; then
    tail -n 30 "$CACHE/trainer-link.log" >&2
    rm -rf "$VENV"
    echo "setup: installing the trainer into trainer/.venv failed" >&2
    exit 1
  fi
  rm -f "$CACHE/trainer-link.log"
  # ruff is a native program; pytest must run on this environment's interpreter.
  ln -sf "$DEPS_VENV/bin/ruff" "$VENV/bin/ruff"
  printf '#!/bin/sh\nexec "$(dirname "$0")/python" -m pytest "$@"\n' >"$VENV/bin/pytest"
  chmod +x "$VENV/bin/pytest"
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

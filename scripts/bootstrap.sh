#!/usr/bin/env bash
# Create or refresh the project's virtual environment: system packages, venv, packages.
# Idempotent: reinstalls only when pyproject.toml changed since the last successful run.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${VENV:-.venv}"
PYTHON="${PYTHON:-python3.11}"

# open3d links against libusb-1.0 (Debian: libusb-1.0-0).
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
  echo "bootstrap: installing libusb-1.0-0 (needed by open3d)"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq libusb-1.0-0 >/dev/null
fi

# the operator page's browser tests drive Debian's Chromium (Playwright never downloads one)
if [ ! -x /usr/bin/chromium ]; then
  echo "bootstrap: installing chromium (the operator page's browser tests)"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq chromium >/dev/null
fi

if [ ! -x "$VENV/bin/python" ]; then
  echo "bootstrap: creating $VENV with $PYTHON"
  "$PYTHON" -m venv "$VENV"
fi

STAMP="$VENV/.hyreach-installed"
WANT="$(sha1sum pyproject.toml | cut -d' ' -f1)"
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ]; then
  echo "bootstrap: installing HyReach and its dependencies into $VENV"
  "$VENV/bin/python" -m pip install -q --upgrade pip
  # torch==2.13.0 resolves to the CPU wheel on this machine's disk (pip's find-links).
  "$VENV/bin/python" -m pip install -q -e ".[dev]"
  echo "$WANT" > "$STAMP"
fi

# numba compiles the kernels on first use and caches them beside their modules: do it now, so
# that no reach waits on it (a cache hit takes a second or two)
"$VENV/bin/python" -m workers.runtime.warmup

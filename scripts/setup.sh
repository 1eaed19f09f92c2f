#!/usr/bin/env bash
# Set up everything the pipeline needs, idempotently:
#   - as root with apt-get: Debian's libllvm19, which Mitsuba's fast CPU variant (llvm_ad_rgb) needs
#     (Debian 12's default LLVM 15 crashes it; without LLVM >= 16 renders fall back to scalar_rgb),
#     and chromium, the browser the report-page tests open (tests/test_report.py);
#   - a virtual environment in .venv with the package and its dev extras (tests, denoiser).
# Re-running it changes nothing that is already in place.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
SYSTEM_PACKAGES=(libllvm19 chromium)

if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null 2>&1; then
  missing=()
  for pkg in "${SYSTEM_PACKAGES[@]}"; do
    dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
  done
  if ((${#missing[@]})); then
    echo "setup: installing ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y --no-install-recommends "${missing[@]}" \
      || { apt-get update && apt-get install -y --no-install-recommends "${missing[@]}"; }
  fi
elif ! ls /usr/lib/*-linux-gnu/libLLVM.so.1[6-9]* /usr/lib/*-linux-gnu/libLLVM-1[6-9]*.so* >/dev/null 2>&1; then
  echo "setup: no libLLVM >= 16 found and not root; renders will use the slower scalar_rgb variant" >&2
fi
if ! command -v chromium >/dev/null 2>&1; then
  echo "setup: no chromium (install it as root: apt-get install chromium); the report-page browser tests will skip" >&2
fi

if [[ ! -x .venv/bin/python ]]; then
  "$PYTHON" -m venv .venv
fi
mkdir -p .venv/log
if ! .venv/bin/python -m pip install --disable-pip-version-check -e ".[dev]" >.venv/log/pip-install.log 2>&1; then
  tail -n 40 .venv/log/pip-install.log >&2
  echo "setup: pip install failed (full log: .venv/log/pip-install.log)" >&2
  exit 1
fi
echo "setup: done ($(.venv/bin/python -c 'import pipeline, mitsuba; print("pipeline", pipeline.__version__, "mitsuba", mitsuba.__version__)'))"

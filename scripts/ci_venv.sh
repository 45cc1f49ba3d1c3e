#!/usr/bin/env bash
# Prints the python of a venv with a requirements file installed, creating it first when
# missing: $TIPSIM_VENV_ROOT (default $HOME/.cache/tipsim-venv)/<hash of the file>, so it is
# built once per set of pins and reused by later runs. Progress goes to stderr.
#
# Usage: scripts/ci_venv.sh [REQUIREMENTS MODULES]: by default scripts/requirements-ci.txt,
# checked by importing `sklearn, numpy` (the metrics check's); scripts/ray_venv.sh passes
# scripts/requirements-ray.txt and `ray`.
set -euo pipefail
cd "$(dirname "$0")/.."
req=${1:-scripts/requirements-ci.txt}
modules=${2:-sklearn, numpy}
key=$(sha256sum "$req" | cut -c1-16)
venv="${TIPSIM_VENV_ROOT:-$HOME/.cache/tipsim-venv}/$key"
if ! "$venv/bin/python" -c "import $modules" 2>/dev/null; then
  echo "creating the venv $venv from $req" >&2
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$req" >&2
fi
echo "$venv/bin/python"

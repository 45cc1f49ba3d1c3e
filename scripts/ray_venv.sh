#!/usr/bin/env bash
# Prints the python of a cached venv with scripts/requirements-ray.txt (Ray) installed, creating
# it first when missing (scripts/ci_venv.sh: keyed by the file's hash, built once). A cold build
# took 37 s here (download and install of ray 2.61.0 and its 17 dependencies).
set -euo pipefail
exec "$(dirname "$0")/ci_venv.sh" scripts/requirements-ray.txt ray

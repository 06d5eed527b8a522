#!/bin/bash
# The README's two install commands, timed, on a fresh clone in a fresh venv (no system site
# packages, no ccache) with the system's Eigen hidden, as .ci/run's wheel job hides it: empty
# read-only tmpfs over Debian's two Eigen directories in a private mount namespace (root; the
# system package stays installed for everyone else). Prints each command's time and how many
# objects it compiled (the second must compile none: the PyPI Eigen headers are copied into the
# build folder, see cmake/flexspaceEigen.cmake). A measurement, never a test.
#
#   sudo bash bench/install_without_system_eigen.sh [SOURCE_REPO]     (default: this checkout)
set -euo pipefail
SRC=${1:-$(cd "$(dirname "$0")/.." && pwd)}
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
git clone -q "$SRC" "$W/src"
python3 -m venv "$W/venv"
W="$W" unshare --mount --propagation private bash -euo pipefail -c '
  mount -t tmpfs -o ro tmpfs /usr/include/eigen3
  mount -t tmpfs -o ro tmpfs /usr/share/eigen3
  [ ! -e /usr/include/eigen3/Eigen/Core ] || { echo "system Eigen still visible" >&2; exit 1; }
  cd "$W/src"
  for what in "." ".[test]"; do
    echo "load before: $(cut -d" " -f1-3 /proc/loadavg)"
    start=$(date +%s.%N)
    env -u CMAKE_CXX_COMPILER_LAUNCHER CCACHE_DISABLE=1 "$W/venv/bin/python" -m pip install -v "$what" >"$W/log" 2>&1 ||
      { cat "$W/log"; exit 1; }
    end=$(date +%s.%N)
    printf "pip install \"%s\": %.0f s, %s objects compiled\n" "$what" "$(echo "$end - $start" | bc)" \
      "$(grep -c "Building CXX object" "$W/log" || true)"
    grep -E "flexspace: Eigen|ninja: no work to do" "$W/log" || true
  done
'

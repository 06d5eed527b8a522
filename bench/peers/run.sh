#!/usr/bin/env bash
# Build and run the peer benchmarks; prints the table with ratios (bench/peers/compare.py).
# Needs: pip install pin mujoco; apt-get install libbenchmark-dev. Optional; never run by CI.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
sp="$(python3 -c 'import site; print(site.getsitepackages()[0])')"
build="${BUILD_DIR:-$here/../../build/peers}"
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMEEL_PREFIX="$sp/cmeel.prefix" -DMUJOCO_DIR="$sp/mujoco" >/dev/null
cmake --build "$build" -j2 --target flexspace_peers
cpu=()
[ -n "${PIN_CPU:-}" ] && cpu=(taskset -c "$PIN_CPU")
"${cpu[@]}" "$build/flexspace_peers" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
  --benchmark_out="$build/peers.json" --benchmark_out_format=json "$@"
python3 "$here/compare.py" "$build/peers.json"

#!/usr/bin/env bash
# Runs one fuzz target: fuzz/run.sh TARGET [RUNS] [extra libFuzzer flags...]
#
#   fuzz/run.sh vehicle_toml 1000000
#
# Needs cargo-fuzz (`cargo install cargo-fuzz`). libFuzzer needs nightly compiler flags;
# RUSTC_BOOTSTRAP=1 lets the stable toolchain accept them. No sanitizer: the code is safe
# Rust and pure-Rust dependencies, so panics, aborts, hangs (-timeout=1 s) and out-of-memory
# are what is looked for, and debug assertions (overflow checks) are on.
#
# The committed seeds in fuzz/corpus/TARGET are read, never written: new inputs go to
# fuzz/work/TARGET and crashes to fuzz/artifacts/TARGET (both ignored by git). To keep an
# input as a seed, minimise the work corpus (cargo fuzz cmin) and copy the few that matter.
set -euo pipefail
cd "$(dirname "$0")"
target=${1:?usage: fuzz/run.sh TARGET [RUNS] [libFuzzer flags...]}
runs=${2:-1000000}
shift $(( $# >= 2 ? 2 : 1 ))
case $target in
  frame_image) max_len=16384 ;;
  results_json | model_json) max_len=8192 ;;
  vehicle_toml | structure_toml | table_toml) max_len=8192 ;;
  *) max_len=4096 ;;
esac
# Text formats get a dictionary of edge-of-range numbers (nan, inf, 1e308, 5e-324, ...).
dict=()
[[ $target == frame_image ]] || dict=(-dict=numbers.dict)
mkdir -p "work/$target" "artifacts/$target"
export RUSTC_BOOTSTRAP=1
exec cargo fuzz run --sanitizer none --debug-assertions "$target" \
  "work/$target" "corpus/$target" -- \
  -runs="$runs" -timeout=1 -max_len="$max_len" -rss_limit_mb=2048 \
  -artifact_prefix="artifacts/$target/" -print_final_stats=1 "${dict[@]}" "$@"

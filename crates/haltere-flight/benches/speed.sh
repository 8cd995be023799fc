#!/usr/bin/env bash
# Speed figures of examples/speed.rs in seconds and, load-independent, in instructions
# (callgrind counts only inside the measure_* functions). Usage, from the workspace root:
#   crates/haltere-flight/benches/speed.sh
# Needs valgrind. Builds the example in release; CARGO_TARGET_DIR is honoured.
set -euo pipefail
target="${CARGO_TARGET_DIR:-target}"
cargo build --release -p haltere-flight --example speed
exe="$target/release/examples/speed"
"$exe" all
count() { # what reps
    local out
    out=$(mktemp)
    valgrind --tool=callgrind --callgrind-out-file="$out" --collect-atstart=no \
        --toggle-collect="*measure_$1*" "$exe" "$1" "$2" >/dev/null 2>&1
    callgrind_annotate "$out" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}'
    rm -f "$out"
}
# Element: 64 phases x 2 wings x 12 elements per repetition.
ir=$(count element 20)
echo "element: $(awk -v ir="$ir" 'BEGIN { printf "%.1f", ir / (20 * 64 * 2 * 12) }') instructions per blade-element evaluation"
ir=$(count scalar 20)
echo "scalar: $(awk -v ir="$ir" 'BEGIN { printf "%.1f", ir / (20 * 64 * 2 * 12) }') instructions per blade-element evaluation (reference kernel)"
ir=$(count simulate 200)
echo "simulate: $(awk -v ir="$ir" 'BEGIN { printf "%.0f", ir / 200 }') instructions per wingbeat"
ir=$(count trim 1)
echo "trim: $(awk -v ir="$ir" 'BEGIN { printf "%.0f", ir / 2 }') instructions per hover trim + full linearization"

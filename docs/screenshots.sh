#!/usr/bin/env bash
# Regenerates the report screenshots in docs/ from a report folder written by
# `haltere reproduce -o OUT`: the summary at the top of index.html, and one Bode figure.
# Needs Debian's chromium. Usage: docs/screenshots.sh OUT
set -euo pipefail
out=$(cd "${1:?usage: docs/screenshots.sh OUT}" && pwd)
docs=$(cd "$(dirname "$0")" && pwd)
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
shot() { # url file width height
  chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --hide-scrollbars --user-data-dir="$profile" --window-size="$3,$4" \
    --screenshot="$2" "$1" 2>/dev/null
}
shot "file://$out/index.html" "$docs/report-summary.png" 1400 860
shot "file://$out/ch3-hover-longitudinal-bode-q-beta.svg" "$docs/report-bode.png" 560 600
echo "wrote $docs/report-summary.png and $docs/report-bode.png"

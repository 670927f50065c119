#!/usr/bin/env bash
# Renders a report.html (from `firebot report`) to a PNG in headless Chromium,
# to check that a real browser draws it: tables, inline SVG plots, no network.
#   scripts/render_report.sh out/report/report.html out/report.png [WIDTH HEIGHT]
# Installs Debian's chromium when it is missing (needs root and the package
# mirror). Not part of CTest: CI has no browser unless this script installs one.
set -euo pipefail
if [[ $# -lt 2 ]]; then
  echo "usage: $0 REPORT.html OUT.png [WIDTH HEIGHT]" >&2
  exit 2
fi
html=$1
png=$2
width=${3:-1400}
height=${4:-3000}
if [[ ! -f $html ]]; then
  echo "error: $html: no such file" >&2
  exit 1
fi
if ! command -v chromium >/dev/null; then
  echo "chromium not found: installing Debian's chromium" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends chromium >/dev/null
fi
mkdir -p "$(dirname "$png")"
url="file://$(realpath "$html")"
png_abs="$(realpath -m "$png")"
# --no-sandbox: we run as root in a container; --disable-gpu: no display.
# A private profile dir keeps runs from touching (or locking) a user profile.
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --user-data-dir="$profile" \
  --screenshot="$png_abs" --window-size="$width,$height" "$url" 2>/dev/null
if [[ ! -s $png_abs ]]; then
  echo "error: chromium wrote no $png" >&2
  exit 1
fi
echo "wrote $png ($width x $height) from $url"

#!/usr/bin/env bash
# Debian's chromium (and a font, for the page's text) for the operator view's
# browser tests; skipped when installed. scripts/test.sh calls it, so CI has
# what tests/web/view_browser_test.sh needs. puppeteer-core comes with
# `npm ci` in web/ (scripts/setup.sh); it never downloads a browser.
set -euo pipefail
PACKAGES=(chromium fonts-liberation)
missing=()
for pkg in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then missing+=("$pkg"); fi
done
if ((${#missing[@]} == 0)); then
  echo "install_browser: ${PACKAGES[*]} already installed"
  exit 0
fi
sudo=()
if [[ $(id -u) -ne 0 ]]; then sudo=(sudo); fi
# No service that a dependency brings (dbus, upower) is started by the
# install: a policy-rc.d that forbids it, where the machine has none.
policy=/usr/sbin/policy-rc.d
if [[ ! -e $policy ]]; then
  printf '#!/bin/sh\n# temporary, from install_browser.sh\nexit 101\n' | "${sudo[@]}" tee "$policy" >/dev/null
  "${sudo[@]}" chmod 0755 "$policy"
  # shellcheck disable=SC2064  # expand now: the trap must remove this exact file
  trap "${sudo[*]} rm -f $policy" EXIT
fi
echo "install_browser: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -q
"${sudo[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"

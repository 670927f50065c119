#!/usr/bin/env bash
# Debian's chromium (and a font, for the page's text) for the operator view's
# browser tests; skipped when installed. scripts/test.sh calls it, so CI has
# what tests/web/view_browser_test.sh needs. puppeteer-core comes with
# `npm ci` in web/ (scripts/setup.sh); it never downloads a browser.
set -euo pipefail
# shellcheck source=../apt_install.sh
source "$(dirname "$0")/../apt_install.sh"
APT_INSTALL_TAG=install_browser apt_install_quietly chromium fonts-liberation

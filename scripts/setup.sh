#!/usr/bin/env bash
# Installs the Debian 12 packages Firebot needs (skipping those already
# installed) and configures + builds the Release tree in build/release.
#   scripts/setup.sh              install + build everything
#   scripts/setup.sh --no-build   install only
#   scripts/setup.sh --target T…  install + build only the targets T… (scripts/test.sh)
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  g++ make cmake ninja-build pkg-config git python3
  libopencv-dev libeigen3-dev libceres-dev libopengv-dev
  nlohmann-json3-dev libcli11-dev catch2 libbenchmark-dev
  python3-torch python3-onnx python3-numpy
  librosbag-storage-dev libsensor-msgs-dev libtf2-msgs-dev libsqlite3-dev
  libcpp-httplib-dev
)
# The operator view's page takes three.js from npm (web/package-lock.json):
# Node.js and npm from Debian where the machine has none.
if ! command -v npm >/dev/null 2>&1; then PACKAGES+=(nodejs npm); fi

missing=()
for pkg in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$pkg")
  fi
done

if ((${#missing[@]} > 0)); then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#PACKAGES[@]} packages already installed"
fi

# three.js for the page, exactly the locked version; again only when the
# lock file changed since the last install.
if [[ ! -f web/node_modules/.package-lock.json || web/package-lock.json -nt web/node_modules/.package-lock.json ]]; then
  echo "setup: npm ci in web/ (three.js for the operator view)"
  (cd web && npm ci --no-audit --no-fund --loglevel=error)
fi

targets=()
case "${1:-}" in
  --no-build) exit 0 ;;
  --target) shift; targets=(--target "$@") ;;
  "") ;;
  *) echo "setup: unknown option '$1' (valid: --no-build, --target T...)" >&2; exit 1 ;;
esac

# Ninja for a new build tree (an existing one keeps its generator): unlike
# make it compiles a target's files while the libraries it links are still
# being built, so both cores stay busy through the library chain.
export CMAKE_GENERATOR=${CMAKE_GENERATOR:-Ninja}
# Unity batches (CMakeLists.txt, FIREBOT_UNITY) for a fresh build; a developer
# who edits one file at a time may reconfigure with -DFIREBOT_UNITY=OFF.
cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release -DFIREBOT_WERROR=ON -DFIREBOT_BUILD_BENCHMARKS=ON -DFIREBOT_UNITY=ON >/dev/null
cmake --build build/release -j"$(nproc)" "${targets[@]}"

# Sourced by the test set-up scripts (tests/slurm/local_slurm.sh,
# tests/web/install_browser.sh): apt_install_quietly PKG… installs the
# packages that are missing, non-interactively, without starting any service
# they bring. Without systemd the postinst scripts fall back to the sysv init
# scripts via invoke-rc.d (munge's would start a system munged that outlives
# the install); a policy-rc.d that exits 101 ("action forbidden") makes
# invoke-rc.d skip every start. Docker images usually ship one, so only a
# temporary one is added, and removed again, where none exists.
# Messages go to stderr, prefixed by $APT_INSTALL_TAG.
apt_install_quietly() {
  local tag=${APT_INSTALL_TAG:-apt_install} missing=() pkg sudo=() policy=/usr/sbin/policy-rc.d added=""
  for pkg in "$@"; do
    if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then missing+=("$pkg"); fi
  done
  if ((${#missing[@]} == 0)); then
    echo "$tag: $* already installed" >&2
    return 0
  fi
  if [[ $(id -u) -ne 0 ]]; then sudo=(sudo); fi
  if [[ ! -e $policy ]]; then
    printf '#!/bin/sh\n# temporary, from tests/apt_install.sh\nexit 101\n' | "${sudo[@]}" tee "$policy" >/dev/null
    "${sudo[@]}" chmod 0755 "$policy"
    added=$policy
  fi
  echo "$tag: installing ${missing[*]}" >&2
  local status=0
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get update -q >&2 &&
    DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}" >&2 ||
    status=$?
  if [[ -n $added ]]; then "${sudo[@]}" rm -f "$added"; fi
  return $status
}

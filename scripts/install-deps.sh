#!/usr/bin/env bash
# Installs every Debian 12 package forceverify needs to build, test and draw its figures.
# Idempotent: skips apt entirely when everything is already installed. Run as root.
set -euo pipefail
PKGS=(
  build-essential cmake ninja-build ccache pkg-config git
  libgtest-dev libgmock-dev libbenchmark-dev
  libeigen3-dev libsqlite3-dev sqlite3 nlohmann-json3-dev libcli11-dev
  libcpp-httplib-dev libfmt-dev libtomlplusplus-dev
  libboost-dev
  gnuplot-nox
  python3 python3-numpy python3-scipy python3-sklearn
)
if [[ "${FV_WITH_BROWSER:-0}" == 1 ]]; then
  PKGS+=(chromium wrk)
  # Node.js may come from another packaging (with npm bundled): only add what is missing.
  command -v node >/dev/null || PKGS+=(nodejs)
  command -v npm >/dev/null || PKGS+=(npm)
fi
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}"
  SUDO=""; [[ $(id -u) == 0 ]] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

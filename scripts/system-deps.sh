#!/usr/bin/env bash
# Install the Debian packages liegeo's 3-D views and browser tests need:
#   gl       Mesa EGL for off-screen pyvista/VTK rendering
#   browser  Debian's Chromium, which the JupyterLab browser tests drive
# Idempotent: installs only what is missing. Without root (and no sudo) it
# prints the apt-get line to run and exits non-zero only if REQUIRED=1.
set -euo pipefail
declare -A pkgs=(
  [gl]="libegl1 libegl-mesa0 libgbm1 libgl1-mesa-dri libglx-mesa0 libxrender1"
  [browser]="chromium fonts-dejavu-core"
)
want=()
for group in "$@"; do want+=(${pkgs[$group]}); done
missing=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -eq 0 ]; then sudo=""; elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then sudo="sudo"; else
  echo "liegeo: missing system packages: ${missing[*]}" >&2
  echo "liegeo: install them with: sudo apt-get install -y ${missing[*]}" >&2
  [ "${REQUIRED:-0}" = 1 ] && exit 1 || exit 0
fi
echo "liegeo: installing system packages: ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null

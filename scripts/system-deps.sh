#!/usr/bin/env bash
# Install the Debian packages liegeo's 3-D views and browser tests need:
#   gl       Mesa EGL for off-screen pyvista/VTK rendering
#   browser  Debian's Chromium, which the JupyterLab browser tests drive
#   npm      the npm client that brings MathJax into the site (`make docs`; the Makefile
#            asks for it only when no `npm` command exists, e.g. Node.js from elsewhere)
# Usage: scripts/system-deps.sh gl [browser] [npm]
# Idempotent: installs only what is missing. Works on a clean Debian 12 as
# root, also when the apt package lists are empty or stale (it refreshes them
# and retries). Without root (and no password-less sudo) it prints the
# apt-get line to run; it then exits non-zero only if REQUIRED=1.
set -euo pipefail
declare -A pkgs=(
  [gl]="libegl1 libegl-mesa0 libgbm1 libgl1-mesa-dri libglx-mesa0 libxrender1"
  [browser]="chromium fonts-dejavu-core"
  [npm]="npm"
)
say() { echo "liegeo: $*" >&2; }
give_up() { say "$1"; [ "${REQUIRED:-0}" = 1 ] && exit 1 || exit 0; }

[ $# -gt 0 ] || { say "usage: $0 {${!pkgs[*]}}..."; exit 2; }
want=()
for group in "$@"; do
  [ -n "${pkgs[$group]+set}" ] || { say "unknown group '$group' (choose from: ${!pkgs[*]})"; exit 2; }
  read -r -a more <<<"${pkgs[$group]}"
  want+=("${more[@]}")
done

installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
missing=()
if command -v dpkg-query >/dev/null; then
  for p in "${want[@]}"; do installed "$p" || missing+=("$p"); done
else
  give_up "not a Debian/Ubuntu system (no dpkg); install the equivalents of: ${want[*]}"
fi
[ ${#missing[@]} -eq 0 ] && exit 0

if [ "$(id -u)" -eq 0 ]; then
  sudo=()
elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then
  sudo=(sudo)
else
  give_up "missing system packages: ${missing[*]}
liegeo: install them with: sudo apt-get update && sudo apt-get install -y ${missing[*]}"
fi

apt=("${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get -q -o DPkg::Lock::Timeout=300)
update() {
  local i
  for i in 1 2 3; do
    "${apt[@]}" update -qq && return 0
    say "apt-get update failed (try $i of 3); retrying in $((i * 5)) s"
    sleep $((i * 5))
  done
  return 1
}
install() { "${apt[@]}" install -y -qq --no-install-recommends "${missing[@]}" >/dev/null; }

say "installing system packages: ${missing[*]}"
# Empty lists (a fresh image) or stale ones (404 on a superseded .deb): refresh, retry once.
update || give_up "apt-get update failed; check the network and run it again"
install || { update && install; } || give_up "apt-get install failed for: ${missing[*]}"

still=()
for p in "${missing[@]}"; do installed "$p" || still+=("$p"); done
[ ${#still[@]} -eq 0 ] || give_up "still missing after apt-get install: ${still[*]}"
if [[ " ${missing[*]} " == *" chromium "* ]] && ! [ -x /usr/bin/chromium ]; then
  give_up "package chromium installed but /usr/bin/chromium is missing"
fi
say "system packages ready"

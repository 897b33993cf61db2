#!/usr/bin/env bash
# Prints the Debian packages that hold the shared libraries the given binaries
# load (ldd), one per line: what the runtime image must install (Dockerfile).
# Exits 1 naming any library no installed package holds.
set -euo pipefail
declare -A libs=()  # the library's real path -> the name ldd gave
for binary in "$@"; do
  for lib in $(ldd "$binary" | awk '/=> \//{print $3}'); do
    libs["$(readlink -f "$lib")"]="$lib"
  done
done
# One dpkg query for them all. usrmerge: dpkg may know a file under /usr or
# without it, so each is asked for in both forms; lines of the answer are
# "package[:arch]: /path".
paths=()
for real in "${!libs[@]}"; do
  paths+=("$real")
  if [[ "$real" == /usr/* ]]; then paths+=("${real#/usr}"); else paths+=("/usr$real"); fi
done
owners=$(dpkg -S "${paths[@]}" 2>/dev/null || true)
status=0
for real in "${!libs[@]}"; do
  bare="${real#/usr}"
  if ! awk -v a="$bare" -v b="/usr$bare" '$NF == a || $NF == b {found = 1}
       END {exit !found}' <<<"$owners"; then
    echo "runtime-packages: no package holds ${libs[$real]}" >&2
    status=1
  fi
done
sed -n 's/^\([^:,]*\)\(:[^:]*\)\?: .*/\1/p' <<<"$owners" | sort -u
exit "$status"

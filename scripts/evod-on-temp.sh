# Sourced by scripts/paths, scripts/clips and scripts/gaitmap: builds evod and
# evo, starts evod on a free loopback port with an embedded SQLite file in
# the folder $out (which the caller made), stops it when the script exits, and
# defines evo() to talk to it and json() to read its answers.
scripts/build --target evod evo >/dev/null
mkfifo "$out/evod.out"
build/server/evod --db "$out/evo.db" --listen 127.0.0.1:0 --insecure-no-auth \
  >"$out/evod.out" 2>"$out/evod.log" &
evod_pid=$!
trap 'kill "$evod_pid" 2>/dev/null; wait "$evod_pid" 2>/dev/null; rm -f "$out/evod.out"' EXIT
exec 3<"$out/evod.out"
read -r ready <&3
exec 3<&-
address="${ready#evod listening on }"
evo() { build/client/evo --server "$address" "$@"; }
# json EXPR: prints the Python expression EXPR of d, the first JSON line on stdin.
json() { /usr/bin/python3 -c "import json,sys; d=json.loads(sys.stdin.readline()); print($1)"; }

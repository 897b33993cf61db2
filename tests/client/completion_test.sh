#!/usr/bin/env bash
# The bash completion (client/cli/evo-completion.bash) against the real evo:
# commands, subcommands and flags complete from what `evo --help` says.
#   completion_test.sh EVO_BINARY COMPLETION_SCRIPT
set -u  # not -e: completion runs in interactive shells, which do not set it
export EVO_COMPLETION_BIN="$1"
# shellcheck source=/dev/null
. "$2"
failures=0
# expect "EXPECTED COMPLETIONS" WORDS...: the last word is the one completed;
# the completions compare as sets.
expect() {
  local expected="$1"
  shift
  COMP_WORDS=("$@")
  COMP_CWORD=$((${#COMP_WORDS[@]} - 1))
  _evo
  local got
  got="$(printf '%s\n' "${COMPREPLY[@]}" | sort | xargs)"
  expected="$(printf '%s\n' $expected | sort | xargs)"
  if [ "$got" != "$expected" ]; then
    echo "FAIL: [$*] completed to [$got], expected [$expected]"
    failures=$((failures + 1))
  else
    echo "ok: [$*] -> [$got]"
  fi
}
expect "population" evo pop
expect "list" evo population l
expect "--species --seed --selection --size --strength --server" evo population create --s
expect "vote" evo --json session vo
expect "--generation" evo session advance 3 --gen
expect "--timeout --token --token-file --tls-ca" evo --t
expect "" evo frobnicate --x
[ "$failures" -eq 0 ] || exit 1

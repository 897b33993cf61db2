# Bash completion for evo: commands, subcommands and each command's flags,
# read from `evo --help` and `evo COMMAND --help` (so it never goes stale).
#
#   . client/cli/evo-completion.bash          # this shell
#   cp client/cli/evo-completion.bash ~/.local/share/bash-completion/completions/evo
#
# $EVO_COMPLETION_BIN names the evo binary to ask (default: the first word of
# the command line, then `evo` on PATH).

# The command paths ("eval", "population create", ...), one a line.
_evo_paths() {
  "$1" --help 2>/dev/null | while read -r line; do
    case "$line" in
      usage:*|Commands:*|Global*|POP*|Exit*|"") continue ;;
    esac
    # "population create --species S ..." -> "population create"
    local path="" word
    for word in $line; do
      case "$word" in
        [a-z]*) path="${path:+$path }$word" ;;
        *) break ;;
      esac
      [ "${path#* }" != "$path" ] && break  # two words at most
    done
    case "$line" in
      "$path"|"$path "[A-Z\[\<+-]*|"$path "[A-Z]*) echo "$path" ;;
    esac
  done
}

_evo() {
  local cur="${COMP_WORDS[COMP_CWORD]}"
  local bin="${EVO_COMPLETION_BIN:-${COMP_WORDS[0]}}"
  command -v "$bin" >/dev/null 2>&1 || bin=evo
  local paths
  paths="$(_evo_paths "$bin")"
  # The words typed so far, without global flags and their values.
  local words=() i=1
  while [ "$i" -lt "$COMP_CWORD" ]; do
    case "${COMP_WORDS[i]}" in
      --server|--token|--token-file|--tls-ca|--timeout) i=$((i + 1)) ;;
      -*) ;;
      *) words+=("${COMP_WORDS[i]}") ;;
    esac
    i=$((i + 1))
  done
  local candidates=""
  if [ "${#words[@]}" -eq 0 ]; then
    candidates="$(echo "$paths" | cut -d' ' -f1 | sort -u)"
    case "$cur" in -*) candidates="--server --token --token-file --tls-ca --json --timeout --version --help" ;; esac
  elif [ "${#words[@]}" -eq 1 ] && echo "$paths" | grep -q "^${words[0]} "; then
    candidates="$(echo "$paths" | sed -n "s/^${words[0]} //p")"
  else
    local path="${words[0]}"
    echo "$paths" | grep -qx "${words[0]} ${words[1]:-}" && path="${words[0]} ${words[1]}"
    # shellcheck disable=SC2086
    candidates="$("$bin" $path --help 2>/dev/null | grep -o -- '--[a-z][a-z-]*' | sort -u)
--server --token --token-file --tls-ca --json --timeout --help"
  fi
  COMPREPLY=()
  local candidate
  for candidate in $candidates; do
    case "$candidate" in "$cur"*) COMPREPLY+=("$candidate") ;; esac
  done
}

complete -F _evo evo

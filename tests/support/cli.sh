# Shared helpers of the command-line test scripts (tests/scripts/*.sh source this file).
#   source "$(dirname "$0")/../support/cli.sh" "$1" "$2"
# with the script's two arguments (the jampack binary and a scratch directory) sets JAMPACK (absolute
# path), DIR and PY (/usr/bin/python3: Debian's, with numpy and matplotlib), empties DIR and
# changes into it. (Sourced without arguments, bash hands it the caller's own "$@": always pass
# the two arguments explicitly.)
failures=0
if [ $# -ge 2 ]; then
  JAMPACK=$(realpath "$1")
  DIR=$2
  PY=/usr/bin/python3
  rm -rf "$DIR"
  mkdir -p "$DIR"
  cd "$DIR" || exit 1
fi

# fail MESSAGE...: count a failure and say why.
fail() { echo "FAIL $*" >&2; failures=$((failures + 1)); }

# expect_failure NAME OUTPUT KEYWORD ARGS...: runs jampack ARGS, which must exit non-zero with
# exactly one "jampack: error: " line on stderr mentioning KEYWORD (case-insensitive; "" = any),
# must not create OUTPUT ("-" = no output to check) and must leave no temporary file behind.
expect_failure() {
  local name=$1 out=$2 keyword=$3
  shift 3
  "$JAMPACK" "$@" > "$name.stdout" 2> "$name.stderr"
  local rc=$?
  local problems=""
  [ "$rc" -ne 0 ] || problems+=" exit status 0;"
  [ "$(wc -l < "$name.stderr")" -eq 1 ] || problems+=" stderr has $(wc -l < "$name.stderr") lines;"
  head -n 1 "$name.stderr" | grep -q '^jampack: error: ' || problems+=" stderr does not start with 'jampack: error: ';"
  [ -z "$keyword" ] || grep -qiF -- "$keyword" "$name.stderr" || problems+=" message does not mention '$keyword';"
  [ "$out" = "-" ] || [ ! -e "$out" ] || problems+=" output $out exists;"
  local tmps
  tmps=$(find . -name '*.tmp.*')
  [ -z "$tmps" ] || problems+=" temporary files left: $tmps;"
  if [ -n "$problems" ]; then
    echo "FAIL $name (jampack $*):$problems" >&2
    sed 's/^/  stderr: /' "$name.stderr" >&2
    failures=$((failures + 1))
  else
    echo "ok   $name: $(cat "$name.stderr")"
  fi
}

# finish: the script's exit status (0 only without failures).
finish() {
  if [ "$failures" -ne 0 ]; then
    echo "$failures failure(s)" >&2
    exit 1
  fi
  echo "all checks passed"
}

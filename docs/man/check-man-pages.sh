#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Renders each manual page given with man --warnings and with groff -ww; any warning or error, or a
# page that is missing or renders nothing, fails the test.
# usage: docs/man/check-man-pages.sh PAGE...
set -uo pipefail
[ $# -gt 0 ] || { echo "no pages given" >&2; exit 1; }
failed=0
errors=$(mktemp)
trap 'rm -f "$errors"' EXIT
for page in "$@"; do
  name=${page##*/}
  if [ ! -s "$page" ]; then
    echo "not ok - $name: missing or empty (build the man_pages target)"
    failed=1
    continue
  fi
  text=$(MANWIDTH=80 LC_ALL=C.UTF-8 man --warnings -E UTF-8 -l "$page" 2>"$errors")
  man_warnings=$(cat "$errors")
  groff_warnings=$(LC_ALL=C.UTF-8 groff -ww -man -z "$page" 2>&1)
  if [ -n "$man_warnings$groff_warnings" ] || ! grep -q '^NAME' <<<"$text"; then
    echo "not ok - $name"
    [ -n "$man_warnings" ] && sed 's/^/#   man: /' <<<"$man_warnings"
    [ -n "$groff_warnings" ] && sed 's/^/#   groff: /' <<<"$groff_warnings"
    grep -q '^NAME' <<<"$text" || echo "#   no NAME section in the rendered page"
    failed=1
  else
    echo "ok - $name renders without warnings ($(wc -l <<<"$text") lines)"
  fi
done
exit $failed

#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Checks or adds the "SPDX-License-Identifier: MIT" line at the top of every source file of the
# checkout, in the file's own comment syntax (after a shebang, or after an scdoc page's title line).
# Data (recordings, fuzz corpora, golden files), prose (Markdown) and licence texts are left alone.
# usage: tools/spdx-headers.sh --check   lists the files that lack the line; exit 1 if any does
#        tools/spdx-headers.sh --fix     adds the line where it is missing
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
tag="SPDX-License-Identifier: MIT"
mode=${1:-}
case "$mode" in
--check | --fix) ;;
*)
  echo "usage: $0 --check | --fix" >&2
  exit 64
  ;;
esac

has_shebang() {
  local first=""
  IFS= read -r first <"$1" || true
  [[ $first == '#!'* ]]
}

# comment_of FILE: sets `leader` to the comment leader for FILE, empty when the file is not source.
comment_of() {
  local file=$1 name=${1##*/}
  leader=""
  case "$file" in
  tests/data/* | */data/* | fuzz/corpus/* | fuzz/dicts/*) return ;;  # data and golden files
  packaging/debian/copyright | packaging/debian/changelog) return ;; # formats without comments
  esac
  case "$name" in
  LICENSE* | COPYING* | *.md | *.json | *.ndjson | *.csv | *.tsv | *.mat | *.svg | *.png) return ;;
  *.c | *.cc | *.cpp | *.cxx | *.h | *.hh | *.hpp) leader="//" ;;
  *.scd) leader=";" ;;
  CMakeLists.txt | *.cmake | *.sh | *.bash | *.py | *.toml | *.yml | *.yaml | *.rules | *.sysusers | \
    *.service | *.socket | *.timer | *.conf | *.in | .gitignore | .clang-format | .clang-tidy | Makefile)
    leader="#"
    ;;
  *)
    # Scripts without an extension (.ci/run, maintainer scripts) are known by their shebang.
    if has_shebang "$file"; then leader="#"; fi
    ;;
  esac
}

# The line goes after a shebang, and after an scdoc page's first line (its title must come first).
insert_after() {
  local file=$1 leader=$2
  if [ "$leader" = ";" ] || has_shebang "$file"; then echo 1; else echo 0; fi
}

missing=()
while IFS= read -r file; do
  [ -f "$file" ] && [ ! -L "$file" ] || continue
  comment_of "$file"
  [ -n "$leader" ] || continue
  mapfile -n 5 -t top <"$file"
  [[ "${top[*]:-}" == *"$tag"* ]] && continue
  missing+=("$file")
  if [ "$mode" = --fix ]; then
    after=$(insert_after "$file" "$leader")
    tmp=$(mktemp)
    awk -v after="$after" -v line="$leader $tag" '
      NR == after + 1 { print line }
      { print }
      END { if (NR < after + 1) print line }' "$file" >"$tmp"
    cat "$tmp" >"$file" # keeps the file's mode
    rm -f "$tmp"
  fi
done < <(git ls-files --cached --others --exclude-standard 2>/dev/null | sort -u)

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
if [ "$mode" = --fix ]; then
  echo "added \"$tag\" to ${#missing[@]} files" >&2
  exit 0
fi
printf '%s\n' "${missing[@]}"
echo "${#missing[@]} source files lack \"$tag\" (tools/spdx-headers.sh --fix adds it)" >&2
exit 1

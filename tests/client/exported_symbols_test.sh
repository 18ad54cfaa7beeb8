#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# libacceld's ABI in step: the symbols the built library exports are exactly those of its version
# script and of the Debian symbols file, each declared in the public header.
# usage: exported_symbols_test.sh LIBRARY SOURCE_DIR
set -euo pipefail
library=$1 source=$2
# Functions (T) with their version; the version node itself is an absolute symbol (A), left out.
exported=$(nm -D --defined-only "$library" | awk '$2 != "A" { print $3 }' | sed 's/@@/@/' | sort)
in_map=$(sed -n 's/^ *\(acceld_[a-z_]*\);$/\1@ACCELD_0/p' "$source/libacceld/libacceld.map" | sort)
in_symbols=$(sed -n 's/^ \(acceld_[a-z_]*@ACCELD_0\) .*/\1/p' "$source/packaging/debian/libacceld0/symbols" | sort)
failed=0
if [ "$exported" = "$in_map" ]; then
  echo "ok - the library exports the version script's $(wc -l <<<"$in_map") functions and nothing else"
else
  echo "not ok - exported and version script differ:"
  diff <(echo "$exported") <(echo "$in_map") | sed 's/^/#   /' || true
  failed=1
fi
if [ "$in_symbols" = "$in_map" ]; then
  echo "ok - packaging/debian/libacceld0/symbols lists the same"
else
  echo "not ok - the symbols file and the version script differ:"
  diff <(echo "$in_symbols") <(echo "$in_map") | sed 's/^/#   /' || true
  failed=1
fi
for f in $(sed 's/@.*//' <<<"$in_map"); do
  if ! grep -qE "[ *]$f\(" "$source/libacceld/include/acceld/acceld.h"; then
    echo "not ok - $f is not declared in acceld/acceld.h"
    failed=1
  fi
done
[ "$failed" -eq 0 ] && echo "ok - each is declared in acceld/acceld.h"
exit "$failed"

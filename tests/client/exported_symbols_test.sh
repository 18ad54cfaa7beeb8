#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# libacceld's ABI in step: the symbols the built library exports are exactly those of its version
# script and of the Debian symbols file, each declared in the public header.
# usage: exported_symbols_test.sh LIBRARY SOURCE_DIR
set -euo pipefail
library=$1 source=$2
# Functions (T) with their version node, and the nodes themselves (absolute symbols, A).
exported=$(nm -D --defined-only "$library" | awk '$2 != "A" { print $3 }' | sed 's/@@/@/' | sort)
exported_nodes=$(nm -D --defined-only "$library" | awk '$2 == "A" { sub(/@.*/, "", $3); print $3 "@" $3 }' | sort)
# The version script: each function under the node that opens with "NAME {".
in_map=$(awk '/^[A-Z][A-Z0-9_.]* *\{/ { node = $1 } /^ *acceld_[a-z_]*;$/ { sub(/^ */, ""); sub(/;$/, ""); print $0 "@" node }' \
  "$source/libacceld/libacceld.map" | sort)
map_nodes=$(awk '/^[A-Z][A-Z0-9_.]* *\{/ { print $1 "@" $1 }' "$source/libacceld/libacceld.map" | sort)
symbols_file="$source/packaging/debian/libacceld0/symbols"
in_symbols=$(sed -n 's/^ \(acceld_[a-z_]*@ACCELD_[0-9.]*\) .*/\1/p' "$symbols_file" | sort)
symbols_nodes=$(sed -n 's/^ \(ACCELD_[0-9.]*@ACCELD_[0-9.]*\) .*/\1/p' "$symbols_file" | sort)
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
if [ "$exported_nodes" = "$map_nodes" ] && [ "$symbols_nodes" = "$map_nodes" ]; then
  echo "ok - the version nodes are the same in the library, the version script and the symbols file"
else
  echo "not ok - version nodes: library [$exported_nodes], script [$map_nodes], symbols file [$symbols_nodes]"
  failed=1
fi
# A node ACCELD_X.Y came with release X.Y.0 (ACCELD_0 with the first, 0.1.0): each symbol says so.
while read -r symbol release; do
  node=${symbol#*@}
  want=$([ "$node" = ACCELD_0 ] && echo 0.1.0 || echo "${node#ACCELD_}.0")
  if [ "$release" != "$want" ]; then
    echo "not ok - $symbol is given release $release in the symbols file; its node came with $want"
    failed=1
  fi
done < <(sed -n 's/^ \([A-Za-z_0-9.]*@ACCELD_[0-9.]*\) \([^ ]*\)$/\1 \2/p' "$symbols_file")
for f in $(sed 's/@.*//' <<<"$in_map"); do
  if ! grep -qE "[ *]$f\(" "$source/libacceld/include/acceld/acceld.h"; then
    echo "not ok - $f is not declared in acceld/acceld.h"
    failed=1
  fi
done
[ "$failed" -eq 0 ] && echo "ok - each is declared in acceld/acceld.h"
exit "$failed"

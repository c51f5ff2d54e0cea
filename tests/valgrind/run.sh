#!/usr/bin/env bash
# Leak and memory-error check of the packed FMUs under valgrind memcheck (issue 9, item 2).
#
#   tests/valgrind/run.sh [cycles] [fmu ...]      default: 10000 cycles of each project FMU
#
# Builds tests/valgrind/cycles.c (gcc), then for each FMU runs `cycles` full life cycles
# (instantiate / setup / init / 10 steps / state get+serialize+deserialize+set+free /
# refused calls / terminate / free) under
#   valgrind --leak-check=full --errors-for-leak-kinds=definite --error-exitcode=1
# Fails on any definite leak, any invalid read/write/free, or any call that returned the wrong
# status. The CI variant (200 cycles) is tests/python/test_valgrind.py.
set -euo pipefail
cd "$(dirname "$0")/../.."
CYCLES=${1:-10000}
shift || true
FMUS=("$@")
[ ${#FMUS[@]} -gt 0 ] || FMUS=(dahlquist rotor pins controller)
FMU_DIR=${FMU_DIR:-target/fmu}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

gcc -O1 -g -Wall -Wextra -o "$WORK/cycles" tests/valgrind/cycles.c -ldl

status=0
for name in "${FMUS[@]}"; do
  fmu="$FMU_DIR/$name.fmu"
  [ -f "$fmu" ] || { echo "$fmu is missing: run cargo xtask pack"; exit 1; }
  mkdir -p "$WORK/$name"
  unzip -q -o "$fmu" -d "$WORK/$name"
  # GUID, binary, default step and the start values that make the FMU move (by name -> vr)
  read -r guid ident step sets < <(python3 tests/valgrind/describe.py "$WORK/$name/modelDescription.xml" "$name")
  so="$WORK/$name/binaries/linux64/$ident.so"
  echo "== $name: $CYCLES cycles under valgrind"
  start=$(date +%s)
  # shellcheck disable=SC2086
  if valgrind --leak-check=full --errors-for-leak-kinds=definite --error-exitcode=1 \
       --log-file="$WORK/$name.valgrind" "$WORK/cycles" "$so" "$guid" "$CYCLES" "$step" $sets \
       > "$WORK/$name.out"; then rc=0; else rc=$?; fi
  end=$(date +%s)
  cat "$WORK/$name.out"
  grep -E "total heap usage|definitely lost|indirectly lost|possibly lost|still reachable|ERROR SUMMARY" \
    "$WORK/$name.valgrind" | sed 's/^==[0-9]*== */   /'
  echo "   exit $rc, $((end - start)) s wall clock"
  if [ "$rc" -ne 0 ]; then head -150 "$WORK/$name.valgrind"; status=1; fi
done
exit $status

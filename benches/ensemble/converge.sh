#!/usr/bin/env bash
# The cost of `pinstudy converge` on the flagship ensemble (issue 27's benchmark): 5 steps
# (4, 2, 1, 0.5, 0.25 ms) x 200 runs x 2 points, 20 s each, on --jobs 2; the target is under
# 10 minutes on 2 cores. Prints the wall and user time and the peak resident memory. Run under
# the shared cargo lock so that no build runs beside it:
#   flock /tmp/build.lock bash benches/ensemble/converge.sh
# shellcheck source=benches/ensemble/prelude.sh
source "$(dirname "$0")/prelude.sh"
steps=4e-3,2e-3,1e-3,5e-4,2.5e-4
/usr/bin/time -f "%e %U %M" -o "$work/time" \
  "$PIN" converge studies/flagship-convergence.toml --steps "$steps" --jobs 2 --out "$work/out" > /dev/null
read -r wall user rss < "$work/time"
echo "| runs | wall s | user s | peak RSS MiB | under 10 min |"
echo "|---|---|---|---|---|"
printf '| %s | %s | %s | %s | %s |\n' 2000 "$wall" "$user" "$((rss / 1024))" \
  "$(awk -v w="$wall" 'BEGIN { print (w < 600) ? "yes" : "no" }')"

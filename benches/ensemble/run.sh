#!/usr/bin/env bash
# Ensemble throughput and memory of the flagship closed loop (issue 13's benchmark): cases per
# core-second of the active-pins case, the wall time of a 1,000-case ensemble on --jobs 2, and
# the peak resident memory of ensembles of 100 and 10,000 cases (a 2 s run-up, to keep the big
# one short: memory per worker depends on the run's length, not on the number of cases).
# Run under the shared cargo lock so that no build runs beside it:
#   flock /tmp/cargo.lock bash benches/ensemble/run.sh
# shellcheck source=benches/ensemble/prelude.sh
source "$(dirname "$0")/prelude.sh"

# The flagship ensemble's closed loop at one point (elastic pins), N samples, stop T, into $work/$3.
make_study() { # N T name
  sed -e "s/^samples = .*/samples = $1/" -e "s/^stop = 20.0/stop = $2/" \
      -e 's#"\.\./target#"'"$PWD"'/target#' \
      -e '/^\[\[sweep.case\]\]/,/^\[sweep.random\]/{/^\[sweep.random\]/!d}' \
      -e '/^\[analysis.divergence\]/,$d' \
      studies/flagship-ensemble.toml > "$work/$3.toml"
}
measure() { # name jobs -> "wall user maxrss_kib"
  /usr/bin/time -f "%e %U %M" -o "$work/$1.time" "$PIN" run "$work/$1.toml" --jobs "$2" --out "$work/$1-out" > /dev/null 2>&1
  cat "$work/$1.time"
}
row() { printf '| %s | %s | %s | %s | %s |\n' "$@"; }

echo "| run | cases | jobs | wall s | user s | cases per core-second | peak RSS MiB |"
echo "|---|---|---|---|---|---|---|"
for spec in "per-core 40 20.0 1" "thousand 1000 20.0 2" "mem-100 100 2.0 2" "mem-10000 10000 2.0 2"; do
  set -- $spec
  make_study "$2" "$3" "$1"
  read -r wall user rss < <(measure "$1" "$4")
  cps=$(python3 -c "print(f'{$2/$user:.2f}')")
  mib=$(python3 -c "print(f'{$rss/1024:.1f}')")
  echo "| $1 (stop $3 s) | $2 | $4 | $wall | $user | $cps | $mib |"
done

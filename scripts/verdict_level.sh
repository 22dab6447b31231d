#!/usr/bin/env bash
# The verdict's false-alarm level and power, measured with `ekfslam mc` on the built-in linear-Gaussian case (where
# the EKF is exact): for each number of runs M, S independent studies (base seeds 1..S) with the filter told the
# true noise, and with every assumed σ scaled by f; prints how many studies each verdict got.
#
#   scripts/verdict_level.sh [EKFSLAM] [STUDIES] [STEPS] [M ...]     e.g. scripts/verdict_level.sh target/release/ekfslam 100 80 50 200
set -euo pipefail
bin=${1:-ekfslam}; studies=${2:-100}; steps=${3:-80}; shift $(( $# > 3 ? 3 : $# )) || true
sizes=("$@"); [ ${#sizes[@]} -gt 0 ] || sizes=(50 200)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
# σ_xy (0.1) and the speed noise α1 (0.04, a variance: scaled by f²) as the filter assumes them.
for f in 1 0.9 1.1; do
  sxy=$(python3 -c "print(0.1*$f)"); a1=$(python3 -c "print(0.04*$f*$f)")
  for m in "${sizes[@]}"; do
    for s in $(seq 1 "$studies"); do
      "$bin" mc linear_gaussian --runs "$m" --seed "$s" --steps "$steps" --no-record --out "$work/o" \
        --set "filter.sigma_xy=$sxy" --set "filter.alphas=[$a1, 0.0, 0.0, 0.0, 0.0, 0.0]" >/dev/null 2>&1 || true
      python3 -c "import json,sys; s=json.load(open('$work/o/mc_summary.json')); print(s['verdict'], *[st['statistic']+':'+st['verdict'] for st in s['statistics']])"
      rm -rf "$work/o"
    done | python3 -c "
import sys, collections
c = collections.Counter(); per = collections.Counter()
for line in sys.stdin:
    v, *rest = line.split(); c[v] += 1
    for r in rest:
        st, vv = r.split(':')
        if vv not in ('consistent', 'no_data'): per[st + ' ' + vv] += 1
print('f = $f, M = $m, $studies studies:', dict(c), '| inconsistent statistics:', dict(per))"
  done
done

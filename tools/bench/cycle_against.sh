#!/bin/sh
# Compares the in-process cycle of this checkout with another build's, in one run:
# alternates the two bench binaries ROUNDS times (default 3) and prints each one's median
# "full in-process cognitive cycle" µs/step and their ratio (this / other).
#   cargo bench -p lida_runtime --bench cycle --no-run   # builds target/release/deps/cycle-*
#   tools/bench/cycle_against.sh /tmp/baseline/cycle-a58068f [THIS_BINARY] [ROUNDS]
set -eu
other=$1
this=${2:-$(ls -t "${CARGO_TARGET_DIR:-target}"/release/deps/cycle-* | grep -v '\.d$' | head -n 1)}
rounds=${3:-3}
cd "$(dirname "$0")/../.."   # the bench reads the configs from the checkout
cycle() { "$1" | sed -n 's/^full in-process cognitive cycle *\([0-9.]*\).*/\1/p'; }
a=""; b=""
i=0
while [ "$i" -lt "$rounds" ]; do
  a="$a $(cycle "$this")"
  b="$b $(cycle "$other")"
  i=$((i + 1))
done
median() { echo "$@" | tr ' ' '\n' | grep . | sort -n | awk '{v[NR]=$1} END {print v[int((NR+1)/2)]}'; }
ma=$(median $a); mb=$(median $b)
echo "this:  $a  (median $ma µs/step)"
echo "other: $b  (median $mb µs/step)"
awk -v a="$ma" -v b="$mb" 'BEGIN { printf "ratio this / other: %.3f (goal ≤ 1.05)\n", a / b }'

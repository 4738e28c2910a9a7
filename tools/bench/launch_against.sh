#!/bin/sh
# Compares launched lockstep of this checkout's `lida` with another build's, in one run:
# alternates `lida bench` of the two binaries ROUNDS times (default 3) and prints each one's
# "cycle / iceoryx2 ring of 9 processes" (the lockstep cycle over the bare ring measured in the
# same bench run, so the machine's drift cancels) and the ratio of their medians (this / other).
#   cargo build --release -p lida                      # builds target/release/lida
#   tools/bench/launch_against.sh /tmp/baseline/lida-a58068f [THIS_BINARY] [ROUNDS]
set -eu
other=$1
this=${2:-${CARGO_TARGET_DIR:-target}/release/lida}
rounds=${3:-3}
cd "$(dirname "$0")/../.."   # the bench reads the configs from the checkout
ring() { "$1" bench | sed -n 's/^cycle \/ iceoryx2 ring of [0-9]* processes *\([0-9.]*\).*/\1/p'; }
a=""; b=""
i=0
while [ "$i" -lt "$rounds" ]; do
  a="$a $(ring "$this")"
  b="$b $(ring "$other")"
  i=$((i + 1))
done
median() { echo "$@" | tr ' ' '\n' | grep . | sort -n | awk '{v[NR]=$1} END {print v[int((NR+1)/2)]}'; }
ma=$(median $a); mb=$(median $b)
echo "this:  $a  (median cycle / ring $ma)"
echo "other: $b  (median cycle / ring $mb)"
awk -v a="$ma" -v b="$mb" 'BEGIN { printf "ratio this / other: %.3f (goal ≤ 1.10)\n", a / b }'

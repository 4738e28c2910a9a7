#!/bin/sh
# Compares this checkout's build with another's (e.g. revision a58068f's), in one run, so the
# machine's drift cancels: alternates the two binaries ROUNDS times (default 3) and prints each
# one's figures, their medians and the ratio of the medians (this / other).
#   cycle:  the in-process cycle, "full in-process cognitive cycle" µs/step of
#           `cargo bench -p lida_runtime --bench cycle` (build with `--no-run`: target/release/deps/cycle-*)
#   launch: launched lockstep, "cycle / iceoryx2 ring of 9 processes" of `lida bench` (the cycle over
#           the bare ring measured in the same bench run; `cargo build --release -p lida`)
# Usage:
#   tools/bench/against.sh cycle  /tmp/baseline/cycle-a58068f [THIS_BINARY] [ROUNDS]
#   tools/bench/against.sh launch /tmp/baseline/lida-a58068f  [THIS_BINARY] [ROUNDS]
# LIDA_BENCH_ARGS is passed to `lida bench` (e.g. "--rounds 3" for fewer launched runs a bench).
set -eu
mode=$1; other=$2
target=${CARGO_TARGET_DIR:-target}
case $mode in
  cycle) default=$(ls -t "$target"/release/deps/cycle-* | grep -v '\.d$' | head -n 1); goal=1.05 ;;
  launch) default=$target/release/lida; goal=1.10 ;;
  *) echo "usage: $0 cycle|launch OTHER_BINARY [THIS_BINARY] [ROUNDS]" >&2; exit 2 ;;
esac
this=${3:-$default}
rounds=${4:-3}
cd "$(dirname "$0")/../.."   # the benches read the configs from the checkout
figure() {
  case $mode in
    cycle) "$1" | sed -n 's/^full in-process cognitive cycle *\([0-9.]*\).*/\1/p' ;;
    launch) "$1" bench ${LIDA_BENCH_ARGS:-} | sed -n 's/^cycle \/ iceoryx2 ring of [0-9]* processes *\([0-9.]*\).*/\1/p' ;;
  esac
}
a=""; b=""
i=0
while [ "$i" -lt "$rounds" ]; do
  a="$a $(figure "$this")"
  b="$b $(figure "$other")"
  i=$((i + 1))
done
median() { echo "$@" | tr ' ' '\n' | grep . | sort -n | awk '{v[NR]=$1} END {print v[int((NR+1)/2)]}'; }
ma=$(median $a); mb=$(median $b)
echo "this:  $a  (median $ma)"
echo "other: $b  (median $mb)"
awk -v a="$ma" -v b="$mb" -v g="$goal" 'BEGIN { printf "ratio this / other: %.3f (goal ≤ %s)\n", a / b, g }'

#!/usr/bin/env bash
# Deterministic counts of the route search, for comparing two builds on a
# machine too noisy to time them: instructions and simulated L1 data misses
# of one-thread `yah localise` runs under cachegrind (about 20 s a run).
#
#   scripts/count_localise.sh BIN [BIN ...] [-- LOCALISE ARGS]
#
# Each BIN is a `yah` binary (e.g. target/release/yah and a copy built from
# another commit). Without LOCALISE ARGS it counts `--features es_s1` and
# `--features bsd_resnet18` on the golden Union Square area. The simulated
# caches are those of the development machine (48 KiB L1, 2 MiB L2); the
# counts do not change with load, so a difference of 1 % is real, but they
# weigh an L2 hit and an instruction alike only by count: time them too
# where the machine allows. Needs valgrind (apt-get install -y valgrind).
set -euo pipefail
SHARED=${YAH_SHARED:-../shared}
GOLDEN=$SHARED/golden/unionsquare5k
command -v valgrind >/dev/null || {
    echo "count_localise: valgrind not found; install it (apt-get install -y valgrind)" >&2
    exit 1
}
[ -f "$GOLDEN/metadata.csv" ] || {
    echo "count_localise: no golden area at $GOLDEN; set YAH_SHARED to the shared folder" >&2
    exit 1
}
bins=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do
    [ -x "$1" ] || { echo "count_localise: $1 is not an executable yah binary" >&2; exit 1; }
    bins+=("$1")
    shift
done
[ ${#bins[@]} -gt 0 ] || { echo "usage: $0 BIN [BIN ...] [-- LOCALISE ARGS]" >&2; exit 2; }
configs=("--features es_s1" "--features bsd_resnet18")
if [ "${1:-}" = "--" ]; then
    shift
    configs=("$*")
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '%16s %14s  %s\n' instructions "L1 misses" binary
for args in "${configs[@]}"; do
    echo "== yah localise $args"
    for b in "${bins[@]}"; do
        # shellcheck disable=SC2086 # the arguments are words on purpose
        RAYON_NUM_THREADS=1 valgrind --tool=cachegrind --cache-sim=yes \
            --D1=49152,12,64 --LL=2097152,16,64 \
            --cachegrind-out-file="$tmp/cg.out" \
            "$b" -q localise --golden "$GOLDEN" $args --out "$tmp/out" 2>"$tmp/log" >/dev/null
        ir=$(awk '/I +refs:/ {print $NF}' "$tmp/log")
        d1=$(awk '/D1  misses:/ {print $4}' "$tmp/log")
        printf '%16s %14s  %s\n' "$ir" "$d1" "$b"
    done
done

#!/usr/bin/env bash
# Ingest benchmark with its anchors, on the same files in the same run:
#   yah's read_extract (`yah -q osm --osm F`: PBF -> typed features),
#   osmium-tool `osmium fileinfo -e` (C++ libosmium, decodes every element),
#   pyosmium with Python handlers (counts elements, reads a tag).
# Files: every .osm.pbf in $YAH_SHARED/osm, and out/bench/large.osm.pbf =
# `osmium cat` of those, each repeated $REPEAT (20) times (~157 MB).
# Prints a Markdown table (best of $RUNS runs; wall and CPU seconds) and
# writes it to out/bench/ingest.md. Needs: osmium-tool (apt-get install -y
# osmium-tool); pyosmium is pip-installed into .venv-bench (benchmark only).
set -euo pipefail
cd "$(dirname "$0")/.."
SHARED=${YAH_SHARED:-../shared}
OUT=out/bench
REPEAT=${REPEAT:-20}
RUNS=${RUNS:-3}
mkdir -p "$OUT"

command -v osmium >/dev/null || { echo "bench_ingest: osmium not found: apt-get install -y osmium-tool" >&2; exit 1; }
command -v /usr/bin/time >/dev/null || { echo "bench_ingest: /usr/bin/time not found: apt-get install -y time" >&2; exit 1; }
if [ ! -x .venv-bench/bin/python ] || ! .venv-bench/bin/python -c 'import osmium' 2>/dev/null; then
  python3 -m venv .venv-bench
  .venv-bench/bin/pip install -q --disable-pip-version-check osmium
fi
cargo build --release --quiet
YAH=target/release/yah

mapfile -t FILES < <(ls "$SHARED"/osm/*.osm.pbf | sort)
LARGE=$OUT/large.osm.pbf
if [ ! -s "$LARGE" ]; then
  args=()
  for f in "${FILES[@]}"; do for _ in $(seq "$REPEAT"); do args+=("$f"); done; done
  osmium cat --no-progress "${args[@]}" -o "$LARGE.part" -f pbf --overwrite
  mv "$LARGE.part" "$LARGE"
fi

cat > "$OUT/pyosmium_handlers.py" <<'PY'
import sys
import osmium

class Count(osmium.SimpleHandler):
    def __init__(self):
        super().__init__()
        self.n = self.w = self.r = self.hw = 0
    def node(self, n):
        self.n += 1
    def way(self, w):
        self.w += 1
        if "highway" in w.tags:
            self.hw += 1
    def relation(self, r):
        self.r += 1

h = Count()
h.apply_file(sys.argv[1])
print(h.n, h.w, h.r, h.hw)
PY

# best_of CMD...: prints "wall cpu" (seconds) of the fastest of $RUNS runs.
best_of() {
  local best_wall="" best_cpu=""
  for _ in $(seq "$RUNS"); do
    local t
    t=$( { /usr/bin/time -f "%e %U %S" "$@" >/dev/null 2>/dev/null; } 2>&1 | tail -1)
    read -r wall user sys <<<"$t"
    local cpu
    cpu=$(echo "$user + $sys" | bc -l)
    if [ -z "$best_wall" ] || (( $(echo "$wall < $best_wall" | bc -l) )); then best_wall=$wall; best_cpu=$cpu; fi
  done
  echo "$best_wall $best_cpu"
}

{
  echo "| file | MB | tool | wall s | CPU s | MB/s (wall) |"
  echo "|---|---:|---|---:|---:|---:|"
  for f in "${FILES[@]}" "$LARGE"; do
    mb=$(echo "$(stat -c %s "$f") / 1000000" | bc -l)
    for tool in yah osmium pyosmium; do
      case $tool in
        yah) cmd=("$YAH" -q osm --osm "$f") ;;
        osmium) cmd=(osmium fileinfo -e "$f") ;;
        pyosmium) cmd=(.venv-bench/bin/python "$OUT/pyosmium_handlers.py" "$f") ;;
      esac
      read -r wall cpu <<<"$(best_of "${cmd[@]}")"
      printf "| %s | %.1f | %s | %.3f | %.3f | %.1f |\n" "$(basename "$f")" "$mb" "$tool" "$wall" "$cpu" \
        "$(echo "$mb / ($wall + 0.0005)" | bc -l)"
    done
  done
  echo
  echo "cores: $(nproc); load average at end: $(cut -d' ' -f1-3 /proc/loadavg); $(date -u +%FT%TZ)"
} | tee "$OUT/ingest.md"

#!/usr/bin/env bash
# The Mapnik anchor of the tiles benchmark (see ../shared/anchors/mapnik/README.md).
#
#   scripts/bench_mapnik.sh [PBF] [N] [SEED]
#
# Writes target/bench-mapnik/: the GeoJSON layers, points.csv (N seeded
# random points on drivable roads, heading along the road, alternating S1/S2)
# and tiles/tile_NNNNN.png (every Mapnik tile; saving is not timed), and
# prints render.py's timing line. `cargo bench --bench tiles` then renders
# the same points with yah, compares its tiles with these (mean per-channel
# difference, S1 and S2), and runs render.py again right after timing yah,
# so that both rates in its table come from one run under one load.
# Needs Debian's mapnik-utils python3-mapnik gdal-bin (apt-get install -y ...).
set -euo pipefail
SHARED=${YAH_SHARED:-../shared}
KIT=$SHARED/anchors/mapnik
PBF=${1:-$SHARED/osm/manhattan_lower_brooklyn.osm.pbf}
N=${2:-1000}
SEED=${3:-42}
W=${BENCH_MAPNIK_DIR:-target/bench-mapnik}
[ -r "$KIT/render.py" ] || { echo "bench_mapnik.sh: no anchor kit at $KIT (set YAH_SHARED)" >&2; exit 1; }
/usr/bin/python3 -c 'import mapnik' 2>/dev/null || {
    echo "bench_mapnik.sh: python3-mapnik missing: apt-get install -y mapnik-utils python3-mapnik gdal-bin" >&2; exit 1; }
mkdir -p "$W/tiles"
"$KIT/prepare.sh" "$PBF" "$W/data"
python3 "$KIT/points.py" "$PBF" "$N" "$SEED" > "$W/points.csv.tmp"
mv "$W/points.csv.tmp" "$W/points.csv"
/usr/bin/python3 "$KIT/render.py" --data "$W/data" --points "$W/points.csv" \
    --out "$W/tiles" --save "$N" | tee "$W/mapnik.txt"

#!/usr/bin/env bash
# Benchmark tessera's periodic 3D Voronoi engine against Debian's voro++ on the same random
# points (100k and 1M, periodic in x, y and z, unit density), in one run:
#   - voro++ -p with minimal output (-c "%i %v") and with face-vertex output
#     (-c "%i %v %n %t %P"); voro++'s CLI is single-threaded and computes full cells either way;
#   - tessera's engine (cells with face polygons extracted, reduced to totals), 1 and 2 threads,
#     file parsing included (core/benches/voronoi3d.rs);
#   - `tessera voronoi` writing every cell's volume, neighbours and face polygons as JSON.
# Every run is repeated REPEAT times (default 3), interleaved, and the best time is kept (the
# fairest figure on a shared machine). Prints times, cells/s and the ratio against voro++
# (engine rows against voro++ %i %v, `tessera voronoi` rows against voro++ with face
# vertices; higher is better for us), then the pa3d timings as 1/h grows.
# Usage: [REPEAT=n] scripts/bench_voropp.sh [N ...]   (default: 100000 1000000)
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v voro++ >/dev/null; then
    echo "installing voro++ (Debian package)"
    if [ "$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq --no-install-recommends voro++ >/dev/null
    else sudo apt-get update -qq && sudo apt-get install -y -qq --no-install-recommends voro++ >/dev/null; fi
fi
cargo build --release -q -p tessera-core --bin tessera
# The bench executable by name from cargo's own report (the test binary of
# core/tests/voronoi3d.rs shares its file-name prefix).
BENCH=$(cargo bench -q -p tessera-core --bench voronoi3d --no-run --message-format=json 2>/dev/null | python3 -c '
import json, sys
for line in sys.stdin:
    m = json.loads(line)
    t = m.get("target", {})
    if m.get("reason") == "compiler-artifact" and m.get("executable") and t.get("name") == "voronoi3d" and "bench" in t.get("kind", []):
        print(m["executable"])')
TESSERA=target/release/tessera
REPEAT=${REPEAT:-3}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { print b - a }'; }
min() { awk -v a="$1" -v b="$2" 'BEGIN { print (a == "" || b < a) ? b : a }'; }
row() { # name seconds base_rate
    local rate; rate=$(awk -v n="$n" -v s="$2" 'BEGIN { print n / s }')
    printf "%-9s %-46s %9.3f %12.0f %8s\n" "$n" "$1" "$2" "$rate" \
        "$(awk -v a="$rate" -v b="$3" 'BEGIN { printf "%.2f", a / b }')"
}

sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(100000 1000000)
echo "best of $REPEAT runs; $(nproc) cores; load average $(cut -d' ' -f1-3 /proc/loadavg)"
printf "%-9s %-46s %9s %12s %8s\n" cells run seconds cells/s ratio
for n in "${sizes[@]}"; do
    l=$(awk -v n="$n" 'BEGIN { printf "%.17g", exp(log(n) / 3) }')
    awk -v n="$n" -v l="$l" 'BEGIN { srand(12345); for (i = 0; i < n; i++)
        printf "%d %.17g %.17g %.17g\n", i, rand() * l, rand() * l, rand() * l }' > "$WORK/voro.txt"
    cut -d' ' -f2- "$WORK/voro.txt" > "$WORK/pts.txt"
    vmin="" vfull="" e1="" e2="" c1="" c2="" j1="" j2="" err=""
    for _ in $(seq "$REPEAT"); do
        t0=$(now); voro++ -p -c "%i %v" 0 "$l" 0 "$l" 0 "$l" "$WORK/voro.txt"; t1=$(now)
        vmin=$(min "$vmin" "$(elapsed "$t0" "$t1")")
        t0=$(now); voro++ -p -c "%i %v %n %t %P" 0 "$l" 0 "$l" 0 "$l" "$WORK/voro.txt"; t1=$(now)
        vfull=$(min "$vfull" "$(elapsed "$t0" "$t1")")
        for t in 1 2; do
            line=$("$BENCH" --points "$WORK/pts.txt" --size "$l" --threads "$t")
            total=$(sed -E 's/.*total_s=([0-9.]+).*/\1/' <<<"$line")
            cells=$(sed -E 's/.*cells_s=([0-9.]+).*/\1/' <<<"$line")
            err=$(sed -E 's/.*volume_err=([^ ]+).*/\1/' <<<"$line")
            t0=$(now); "$TESSERA" voronoi --points "$WORK/pts.txt" --domain "$l,$l,$l" --periodic xyz \
                -o "$WORK/cells.json" --threads "$t" >/dev/null; t1=$(now)
            cli=$(elapsed "$t0" "$t1")
            rm -f "$WORK/cells.json"
            if [ "$t" = 1 ]; then e1=$(min "$e1" "$total"); c1=$(min "$c1" "$cells"); j1=$(min "$j1" "$cli")
            else e2=$(min "$e2" "$total"); c2=$(min "$c2" "$cells"); j2=$(min "$j2" "$cli"); fi
        done
    done
    vsum=$(awk '{ s += $2 } END { printf "%.12g", s }' "$WORK/voro.txt.vol")
    base=$(awk -v n="$n" -v s="$vmin" 'BEGIN { print n / s }')
    basefull=$(awk -v n="$n" -v s="$vfull" 'BEGIN { print n / s }')
    row "voro++ -p, %i %v (volume sum $vsum)" "$vmin" "$base"
    row "voro++ -p, %i %v %n %t %P (face vertices)" "$vfull" "$basefull"
    row "tessera engine, 1 thread, read + cells" "$e1" "$base"
    row "  cells only (volume error $err)" "$c1" "$base"
    row "tessera engine, 2 threads, read + cells" "$e2" "$base"
    row "  cells only" "$c2" "$base"
    row "tessera voronoi -o JSON, 1 thread" "$j1" "$basefull"
    row "tessera voronoi -o JSON, 2 threads" "$j2" "$basefull"
done
"$BENCH" --pa3d

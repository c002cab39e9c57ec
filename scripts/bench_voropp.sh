#!/usr/bin/env bash
# Benchmark tessera's periodic 3D Voronoi engine against Debian's voro++ on the same random
# points (100k and 1M, periodic in x, y and z, unit density), in one run:
#   - voro++ -p with face-vertex output (-c "%i %v %n %t %P"), single-threaded (the CLI has no threads);
#   - voro++ -p with minimal output (-c "%i %v") — the cells are computed in full either way;
#   - tessera's engine (cells with face polygons extracted, reduced to totals), 1 and 2 threads,
#     file parsing included (core/benches/voronoi3d.rs);
#   - `tessera voronoi` writing every cell's volume, neighbours and face polygons as JSON.
# Prints each time and the ratio of cells per second against voro++ (higher is better for us).
# Usage: scripts/bench_voropp.sh [N ...]   (default: 100000 1000000)
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v voro++ >/dev/null; then
    echo "installing voro++ (Debian package)"
    if [ "$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq voro++ >/dev/null
    else sudo apt-get update -qq && sudo apt-get install -y -qq voro++ >/dev/null; fi
fi
cargo build --release -q -p tessera-core --bin tessera
cargo bench -q -p tessera-core --bench voronoi3d --no-run 2>/dev/null
BENCH=$(ls -t target/release/deps/voronoi3d-* | grep -v '\.d$' | head -1)
TESSERA=target/release/tessera
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

now() { date +%s.%N; }
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", a / b }'; }

sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(100000 1000000)
printf "%-9s %-44s %9s %12s %8s\n" cells run seconds cells/s ratio
for n in "${sizes[@]}"; do
    l=$(awk -v n="$n" 'BEGIN { printf "%.17g", exp(log(n) / 3) }')
    awk -v n="$n" -v l="$l" 'BEGIN { srand(12345); for (i = 0; i < n; i++)
        printf "%d %.17g %.17g %.17g\n", i, rand() * l, rand() * l, rand() * l }' > "$WORK/voro.txt"
    cut -d' ' -f2- "$WORK/voro.txt" > "$WORK/pts.txt"

    t0=$(now); voro++ -p -c "%i %v %n %t %P" 0 "$l" 0 "$l" 0 "$l" "$WORK/voro.txt"; t1=$(now)
    voro_full=$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')
    t0=$(now); voro++ -p -c "%i %v" 0 "$l" 0 "$l" 0 "$l" "$WORK/voro.txt"; t1=$(now)
    voro_min=$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')
    vsum=$(awk '{ s += $2 } END { printf "%.12g", s }' "$WORK/voro.txt.vol")
    base=$(awk -v n="$n" -v s="$voro_min" 'BEGIN { print n / s }')
    basefull=$(awk -v n="$n" -v s="$voro_full" 'BEGIN { print n / s }')
    printf "%-9s %-44s %9.3f %12.0f %8s\n" "$n" "voro++ -p, %i %v (volume sum $vsum)" "$voro_min" "$base" 1.00
    printf "%-9s %-44s %9.3f %12.0f %8s\n" "$n" "voro++ -p, %i %v %n %t %P (face vertices)" "$voro_full" "$basefull" 1.00
    for t in 1 2; do
        line=$("$BENCH" --points "$WORK/pts.txt" --size "$l" --threads "$t")
        total=$(sed -E 's/.*total_s=([0-9.]+).*/\1/' <<<"$line")
        cells=$(sed -E 's/.*cells_s=([0-9.]+).*/\1/' <<<"$line")
        err=$(sed -E 's/.*volume_err=([^ ]+).*/\1/' <<<"$line")
        rate=$(awk -v n="$n" -v s="$total" 'BEGIN { print n / s }')
        printf "%-9s %-44s %9.3f %12.0f %8s\n" "$n" "tessera engine, $t thread(s), read+cells" "$total" "$rate" "$(ratio "$rate" "$base")"
        printf "%-9s %-44s %9.3f %12s %8s\n" "$n" "  (cells only; volume error $err)" "$cells" "" ""
        t0=$(now); "$TESSERA" voronoi --points "$WORK/pts.txt" --domain "$l,$l,$l" --periodic xyz \
            -o "$WORK/cells.json" --threads "$t" >/dev/null; t1=$(now)
        cli=$(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')
        rate=$(awk -v n="$n" -v s="$cli" 'BEGIN { print n / s }')
        printf "%-9s %-44s %9.3f %12.0f %8s\n" "$n" "tessera voronoi -o JSON, $t thread(s)" "$cli" "$rate" "$(ratio "$rate" "$basefull")"
        rm -f "$WORK/cells.json"
    done
done
echo "ratios: engine rows against voro++ %i %v; tessera voronoi rows against voro++ with face vertices"
"$BENCH" --pa3d

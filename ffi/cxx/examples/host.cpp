// A small C++ host of Tessera: list the presets, generate an assembly, check every tile
// (closed, manifold, outward), that the volumes fill the domain and that the shape classes
// map their prototype onto every member; the same for every other preset; build a loft from
// control curves of its own, and write both as OBJ through the kernel's exporter.
//
//   host [OUT_DIR] [PRESET]     (default: the current directory, the registry's first preset)
//
// Build line (README, "C++"):
//   cargo build --release -p tessera-cxx
//   g++ -std=c++17 -O2 -I target/cxxbridge ffi/cxx/examples/host.cpp
//       target/release/libtessera_cxx.a -lpthread -ldl -lm -o target/host
#include "rust/cxx.h"  // rust::Error, the exception every failing call throws
#include "tessera-cxx/src/lib.rs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace {

int failures = 0;
int passes = 0;

void expect(bool ok, const std::string &what) {
    std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
    (ok ? passes : failures)++;
}

// Number of `o` lines of an OBJ file (0 if it cannot be read).
std::size_t obj_objects(const std::string &path) {
    std::FILE *f = std::fopen(path.c_str(), "r");
    if (!f) return 0;
    std::size_t count = 0;
    char line[512];
    while (std::fgets(line, sizeof line, f))
        if (line[0] == 'o' && line[1] == ' ') ++count;
    std::fclose(f);
    return count;
}

// Every tile valid, volumes adding up to W*H*T (tilings), triangle data consistent.
void check_assembly(const tessera::Assembly &assembly, const std::string &label) {
    const auto size = assembly.domain();
    double sum = 0.0;
    bool all_valid = true;
    bool arrays_ok = true;
    bool outlines_ok = true;
    for (std::size_t i = 0; i < assembly.tile_count(); ++i) {
        const tessera::MeshCheck check = assembly.tile_check(i);
        all_valid = all_valid && check.closed && check.manifold && check.outward && check.components == 1;
        sum += assembly.tile_volume(i);
        const rust::Vec<double> vertices = assembly.tile_vertices(i);
        const rust::Vec<std::uint32_t> triangles = assembly.tile_triangles(i);
        const rust::Vec<std::int64_t> neighbors = assembly.tile_neighbors(i);
        arrays_ok = arrays_ok && vertices.size() % 3 == 0 && triangles.size() % 3 == 0 &&
                    neighbors.size() == triangles.size() / 3 * 4;
        for (std::uint32_t v : triangles) arrays_ok = arrays_ok && 3 * std::size_t(v) < vertices.size();
        // The outline: mesh edges only, and every edge between two faces (triangles with
        // different neighbours) among them.
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::size_t>> by_edge;
        for (std::size_t t = 0; t + 2 < triangles.size(); t += 3)
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t a = triangles[t + k], b = triangles[t + (k + 1) % 3];
                by_edge[{std::min(a, b), std::max(a, b)}].push_back(t / 3);
            }
        const rust::Vec<std::uint32_t> outline = assembly.tile_feature_edges(i);
        std::set<std::pair<std::uint32_t, std::uint32_t>> drawn;
        for (std::size_t e = 0; e + 1 < outline.size(); e += 2) drawn.insert({outline[e], outline[e + 1]});
        bool tags_drawn = outline.size() % 2 == 0 && drawn.size() == outline.size() / 2 && !drawn.empty();
        for (const auto &edge : drawn) tags_drawn = tags_drawn && by_edge.count(edge) == 1;
        for (const auto &[edge, owners] : by_edge) {
            if (owners.size() != 2) continue;
            const bool differ = !std::equal(&neighbors[4 * owners[0]], &neighbors[4 * owners[0]] + 4,
                                            &neighbors[4 * owners[1]]);
            tags_drawn = tags_drawn && (!differ || drawn.count(edge) == 1);
        }
        outlines_ok = outlines_ok && tags_drawn;
    }
    const double domain = size[0] * size[1] * size[2];
    const double error = std::abs(sum - domain) / domain;
    expect(assembly.tile_count() > 0, label + ": " + std::to_string(assembly.tile_count()) + " tiles");
    expect(all_valid, label + ": every tile closed, manifold, outward, one component");
    expect(arrays_ok, label + ": vertex, triangle and neighbour arrays consistent");
    expect(outlines_ok, label + ": feature edges are mesh edges, every edge between two faces among them");
    if (assembly.tiling()) {
        char line[160];
        std::snprintf(line, sizeof line, "%s: tile volumes sum to W*H*T (relative error %.2e)", label.c_str(), error);
        expect(error <= 1e-9, line);
    }
    // Instancing: every member's centroid is its class's map applied to the prototype's.
    bool maps_ok = true;
    std::size_t members = 0;
    for (const auto &c : assembly.shape_classes()) {
        const auto p = assembly.tile_centroid(c.prototype);
        for (const auto &m : c.members) {
            const auto want = assembly.tile_centroid(m.tile);
            for (int r = 0; r < 3; ++r) {
                const double got = m.matrix[4 * r] * p[0] + m.matrix[4 * r + 1] * p[1] + m.matrix[4 * r + 2] * p[2] +
                                   m.matrix[4 * r + 3];
                maps_ok = maps_ok && std::abs(got - want[r]) <= 1e-7 * (size[0] + size[1] + size[2]);
            }
            ++members;
        }
    }
    expect(maps_ok && members == assembly.tile_count(), label + ": shape classes map prototypes onto every tile");
    const auto grid = assembly.grid();
    expect(assembly.instances().size() == assembly.tile_count() * grid[0] * grid[1],
           label + ": one instance per tile and grid cell");
    const double placed = assembly.volume();
    expect(std::abs(placed - sum * grid[0] * grid[1]) <= 1e-9 * placed, label + ": placed volume = grid x domain");
}

}  // namespace

int main(int argc, char **argv) {
    const std::string out = argc > 1 ? argv[1] : ".";
    try {
        const rust::Vec<tessera::PresetSpec> presets = tessera::presets();
        std::printf("%zu presets:", presets.size());
        for (const auto &p : presets) std::printf(" %s", std::string(p.name).c_str());
        std::printf("\n");
        expect(!presets.empty(), "the registry has presets");

        // A preset with its defaults, except one integer parameter set explicitly.
        const std::string name = argc > 2 ? argv[2] : std::string(presets[0].name);
        std::vector<tessera::Param> params;
        for (const auto &p : presets) {
            if (std::string(p.name) != name) continue;
            for (const auto &spec : p.params)
                if (std::string(spec.key) == "layers") params.push_back({spec.key, spec.default_value});
        }
        rust::Box<tessera::Assembly> assembly =
            tessera::generate(name, rust::Slice<const tessera::Param>(params.data(), params.size()), 2, 2);
        check_assembly(*assembly, name + " 2x2");
        const rust::String report = assembly->report_json();
        expect(std::string(report).find("\"valid\": true") != std::string::npos ||
                   std::string(report).find("\"valid\":true") != std::string::npos,
               name + ": report says valid");
        const std::string obj = out + "/" + name + ".obj";
        assembly->export_to(obj, 0.0);
        expect(obj_objects(obj) == assembly->instances().size(), "wrote " + obj + ", one object per instance");

        // Every preset of the registry, at its defaults.
        for (const auto &p : presets) {
            if (std::string(p.name) == name) continue;
            check_assembly(*tessera::generate(p.name, rust::Slice<const tessera::Param>(), 1, 1), std::string(p.name));
        }

        // Jobs: the same result whatever the number of worker threads; progress reaches 1.
        rust::Box<tessera::Job> one = tessera::new_job(1);
        rust::Box<tessera::Job> two = tessera::new_job(2);
        const rust::Slice<const tessera::Param> none;
        rust::Box<tessera::Assembly> a1 = tessera::generate_job(name, none, 1, 1, *one);
        rust::Box<tessera::Assembly> a2 = tessera::generate_job(name, none, 1, 1, *two);
        bool same = a1->tile_count() == a2->tile_count();
        for (std::size_t i = 0; same && i < a1->tile_count(); ++i) {
            const rust::Vec<double> v1 = a1->tile_vertices(i), v2 = a2->tile_vertices(i);
            same = std::equal(v1.begin(), v1.end(), v2.begin(), v2.end()) &&
                   a1->tile_triangles(i).size() == a2->tile_triangles(i).size();
        }
        expect(same, name + ": identical tiles with 1 and 2 worker threads");
        expect(one->progress() == 1.0 && !one->cancelled(), "a finished job reports progress 1");

        // Control curves of the host's own: two rows of two sites, alternate rows moving
        // half a spacing in opposite directions (the hexagon-quad-hexagon loft).
        const double a = 1.0, h = std::sqrt(3.0) / 2.0;
        std::vector<tessera::Curve> curves;
        for (int row = 0; row < 2; ++row)
            for (int i = 0; i < 2; ++i) {
                const double x = i * a + (row ? a / 2 : 0.0), y = row * h, dx = row ? -a / 2 : a / 2;
                rust::Vec<double> points;
                for (double v : {x, y, 0.0, x + dx, y, 1.0}) points.push_back(v);
                curves.push_back({std::move(points)});
            }
        const tessera::CurveOptions options{0.0, 4, false};
        rust::Box<tessera::Assembly> loft = tessera::from_curves(
            rust::Slice<const tessera::Curve>(curves.data(), curves.size()), 2 * a, 2 * h, 1.0, options, 3, 3);
        check_assembly(*loft, "curves 3x3");
        std::size_t four_valent = 0;
        for (const auto &e : loft->events()) four_valent += e.valence >= 4;
        expect(four_valent > 0, "curves: a 4-valent topology event (the quad layer)");
        loft->export_to(out + "/curves.obj", 0.0);
        expect(obj_objects(out + "/curves.obj") == loft->instances().size(), "wrote " + out + "/curves.obj");
    } catch (const rust::Error &e) {
        std::printf("FAIL unexpected tessera error: %s\n", e.what());
        ++failures;
    }
    std::printf("host: %d passed, %d failed\n", passes, failures);
    return failures == 0 ? 0 : 1;
}

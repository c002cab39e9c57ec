// Shells through the C++ API: the kernel's one `map_assembly`, called from C++, gives the
// CLI's mapped tiles. `OUT_DIR/cli-dome.obj` (written by scripts/sections/60-cxx.sh with
// `tessera generate pa2d --grid 9x2 --shell sphere:radius=3.8,angle=80,tolerance=0.02`) must
// equal the C++ export byte for byte; the meshes are closed with positive volumes adding up
// to the reported volume, their feature edges are edges of the meshes; a bad spec throws the kernel's named error.
//
//   shell OUT_DIR
#include "rust/cxx.h"
#include "tessera-cxx/src/lib.rs.h"
#include "check.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace {

using check::expect;
using check::read;

const char *const SPEC = "sphere:radius=3.8,angle=80,tolerance=0.02";

}  // namespace

int main(int argc, char **argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: shell OUT_DIR\n");
        return 2;
    }
    const std::string out = argv[1];
    try {
        auto assembly = tessera::generate("pa2d", rust::Slice<const tessera::Param>(), 9, 2);
        auto shell = assembly->shell(SPEC);
        expect(shell->tile_count() == 72, "a 9x2 pa2d dome has 72 mapped tiles");
        expect(std::string(shell->spec()) == SPEC, "the spec reads back as written");
        expect(std::string(shell->tile_name(0)) == "tile_0_0_0", "mapped tiles keep the instance names");

        // Every mapped tile closed (each directed edge once, its reverse once), outward.
        double total = 0.0;
        bool closed = true, outward = true, outlined = true;
        for (std::size_t t = 0; t < shell->tile_count(); ++t) {
            auto v = shell->tile_vertices(t);
            auto f = shell->tile_triangles(t);
            std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
            double volume = 0.0;
            for (std::size_t i = 0; i + 2 < f.size(); i += 3) {
                const std::array<std::uint32_t, 3> c{f[i], f[i + 1], f[i + 2]};
                for (int k = 0; k < 3; ++k) {
                    edges[{c[k], c[(k + 1) % 3]}] += 1;
                }
                const double *a = &v[3 * c[0]], *b = &v[3 * c[1]], *d = &v[3 * c[2]];
                volume += (a[0] * (b[1] * d[2] - b[2] * d[1]) - a[1] * (b[0] * d[2] - b[2] * d[0]) +
                           a[2] * (b[0] * d[1] - b[1] * d[0])) /
                          6.0;
            }
            for (const auto &[edge, count] : edges) {
                auto back = edges.find({edge.second, edge.first});
                closed = closed && count == 1 && back != edges.end() && back->second == 1;
            }
            // The outline: sorted pairs (smaller first) that are edges of the mesh, fewer
            // than its edges (the faces' inner triangle edges are not drawn), at least a
            // closed polyhedron's 6.
            auto outline = shell->tile_feature_edges(t);
            bool on_mesh = outline.size() % 2 == 0 && outline.size() / 2 >= 6 && outline.size() / 2 < edges.size() / 2;
            for (std::size_t i = 0; i + 1 < outline.size(); i += 2) {
                on_mesh = on_mesh && outline[i] < outline[i + 1] && edges.count({outline[i], outline[i + 1]}) +
                                                                         edges.count({outline[i + 1], outline[i]}) ==
                                                                     2;
                on_mesh = on_mesh && (i == 0 || std::make_pair(outline[i - 2], outline[i - 1]) <
                                                    std::make_pair(outline[i], outline[i + 1]));
            }
            outlined = outlined && on_mesh;
            outward = outward && volume > 0.0;
            total += volume;
        }
        expect(closed, "every mapped tile is closed");
        expect(outward, "every mapped tile is outward");
        expect(outlined, "every mapped tile's feature edges are sorted edges of its mesh, fewer than its edges");
        expect(std::fabs(total - shell->volume()) <= 1e-9 * total, "the volumes add up to Shell::volume");
        expect(std::string(shell->report_json()).find("\"valid\": true") != std::string::npos,
               "the shell's report is valid");

        const std::string mine = out + "/cxx-dome.obj";
        shell->export_to(mine, 0.0);
        const std::string cli = read(out + "/cli-dome.obj");
        expect(!cli.empty() && read(mine) == cli, "the C++ export equals the CLI's --shell OBJ byte for byte");

        try {
            assembly->shell("cylinder:radius=5,turn=full");
            expect(false, "a full turn the grid does not fit throws");
        } catch (const rust::Error &e) {
            const std::string message = e.what();
            expect(message.find("nx = ") != std::string::npos && message.find("fit") != std::string::npos,
                   "a full turn the grid does not fit names the counts that fit: " + message);
        }
        try {
            shell->tile_feature_edges(shell->tile_count());
            expect(false, "the feature edges of a tile past the mapped ones throw");
        } catch (const rust::Error &e) {
            expect(std::string(e.what()).find("tile 72 is past") != std::string::npos,
                   "a tile past the mapped ones is named: " + std::string(e.what()));
        }
        try {
            assembly->shell("cone:radius=1");
            expect(false, "an unknown kind throws");
        } catch (const rust::Error &e) {
            expect(std::string(e.what()).find("unknown kind") != std::string::npos, "an unknown kind is named");
        }
    } catch (const rust::Error &e) {
        expect(false, std::string("unexpected kernel error: ") + e.what());
    }
    return check::status();
}

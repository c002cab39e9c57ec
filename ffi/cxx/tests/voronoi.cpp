// The C++ API writes the raw 3D Voronoi cells through the kernel's one `write_cells`: for the
// points of examples/points.txt, `write_voronoi_cells` must give the CLI's files
// `OUT_DIR/cli-cells.json` and `OUT_DIR/cli-cells.npz` (written by scripts/sections/60-cxx.sh
// with `tessera voronoi --domain 1,1,1 --periodic xyz`) byte for byte, on 1 and 2 threads; a
// cubic lattice gives 64 cells of the box's volume; bad input throws a message naming it and
// leaves no file.
//
//   voronoi OUT_DIR POINTS.txt
#include "rust/cxx.h"
#include "tessera-cxx/src/lib.rs.h"
#include "check.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

using check::expect;
using check::read;

bool exists(const std::string &path) {
    std::ifstream in(path);
    return in.good();
}

// `x y z` per line; `#` comments.
std::vector<double> parse_points(const std::string &path) {
    std::ifstream in(path);
    std::vector<double> out;
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream row(line);
        double v;
        while (row >> v) out.push_back(v);
    }
    return out;
}

// Whether `call` throws a message containing `word`.
template <typename F>
void expect_error(const std::string &what, F call, const std::string &word) {
    try {
        call();
        expect(false, what + ": no error");
    } catch (const rust::Error &e) {
        std::string message = e.what();
        expect(message.find(word) != std::string::npos, what + ": " + message);
    }
}

}  // namespace

int main(int argc, char **argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: voronoi OUT_DIR POINTS.txt\n");
        return 2;
    }
    const std::string out = argv[1];
    std::vector<double> points = parse_points(argv[2]);
    rust::Slice<const double> slice(points.data(), points.size());
    const std::array<double, 3> unit{1.0, 1.0, 1.0};
    for (std::size_t threads : {1, 2}) {
        auto job = tessera::new_job(threads);
        for (const std::string ext : {".json", ".npz"}) {
            std::string mine = out + "/cxx-" + std::to_string(threads) + ext;
            auto written = tessera::write_voronoi_cells(mine, slice, unit, true, *job);
            expect(written.cells * 3 == points.size(), "cells " + std::to_string(written.cells));
            expect(std::fabs(written.volume - 1.0) < 1e-9, "volume of the cells " + std::to_string(written.volume));
            expect(read(mine) == read(out + "/cli-cells" + ext),
                   ext + " on " + std::to_string(threads) + " threads is the CLI's file byte for byte");
        }
    }
    // A cubic lattice: 64 cubes of 1/64 (the sum says every cell is there once).
    std::vector<double> lattice;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            for (int k = 0; k < 4; ++k)
                for (int c : {i, j, k}) lattice.push_back((c + 0.5) / 4.0);
    auto job = tessera::new_job(0);
    auto cubes = tessera::write_voronoi_cells(out + "/lattice.json", rust::Slice<const double>(lattice.data(), lattice.size()),
                                              unit, true, *job);
    expect(cubes.cells == 64 && std::fabs(cubes.volume - 1.0) < 1e-12, "a 4 x 4 x 4 lattice: 64 cells of volume 1");
    std::string text = read(out + "/lattice.json");
    expect(text.find("\"volume\":0.015625") != std::string::npos, "its cells are cubes of 1/64");

    // Bad input: named, and no file.
    std::vector<double> two{0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
    std::vector<double> odd{0.1, 0.2};
    const std::string bad = out + "/bad.npz";
    expect_error("an unknown extension", [&] { tessera::write_voronoi_cells(out + "/c.txt", slice, unit, true, *job); },
                 ".json");
    expect_error("coordinates not in threes",
                 [&] { tessera::write_voronoi_cells(bad, rust::Slice<const double>(odd.data(), odd.size()), unit, true, *job); },
                 "multiple of 3");
    expect_error("coincident points",
                 [&] { tessera::write_voronoi_cells(bad, rust::Slice<const double>(two.data(), two.size()), unit, true, *job); },
                 "coincide");
    expect_error("a negative box side",
                 [&] { tessera::write_voronoi_cells(bad, slice, std::array<double, 3>{1.0, -1.0, 1.0}, true, *job); }, "H");
    auto cancelled = tessera::new_job(1);
    cancelled->cancel();
    expect_error("a cancelled job", [&] { tessera::write_voronoi_cells(bad, slice, unit, true, *cancelled); }, "cancel");
    expect(!exists(bad) && !exists(out + "/c.txt"), "no file is left by a failed call");

    return check::status();
}

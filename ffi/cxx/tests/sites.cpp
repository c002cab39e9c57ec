// The C++ API reads every kind of sites file the CLI reads, through the kernel's one entry
// point, and gives the same tiles: for each `NAME.json` given, `from_sites_json` must match
// the CLI's output `OUT_DIR/cli-NAME.obj` (written by scripts/sections/60-cxx.sh with
// `tessera generate --sites NAME.json`) byte for byte, and its report's tile volumes.
//
//   sites OUT_DIR SITES.json...
#include "rust/cxx.h"
#include "tessera-cxx/src/lib.rs.h"
#include "check.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

using check::expect;
using check::read;

// The tile volumes of a report JSON (pretty-printed): every `"volume": ` after `"tiles": [`.
std::vector<double> report_volumes(const std::string &json) {
    std::vector<double> out;
    std::size_t at = json.find("\"tiles\": [");
    const std::string key = "\"volume\": ";
    while (at != std::string::npos && (at = json.find(key, at)) != std::string::npos) {
        at += key.size();
        out.push_back(std::strtod(json.c_str() + at, nullptr));
    }
    return out;
}

std::string stem(const std::string &path) {
    std::size_t slash = path.find_last_of('/');
    std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
    return name.substr(0, name.find_last_of('.'));
}

}  // namespace

int main(int argc, char **argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: sites OUT_DIR SITES.json...\n");
        return 2;
    }
    const std::string out = argv[1];
    for (int k = 2; k < argc; ++k) {
        const std::string path = argv[k];
        const std::string name = stem(path);
        try {
            rust::Box<tessera::Assembly> assembly = tessera::from_sites_json(read(path), 1, 1);
            const std::vector<double> cli = report_volumes(read(out + "/cli-" + name + ".json"));
            expect(assembly->tile_count() == cli.size() && !cli.empty(),
                   name + ": " + std::to_string(assembly->tile_count()) + " tiles, as the CLI");
            bool same = assembly->tile_count() == cli.size();
            double sum = 0.0;
            for (std::size_t i = 0; same && i < cli.size(); ++i) {
                same = assembly->tile_volume(i) == cli[i];
                sum += assembly->tile_volume(i);
            }
            const auto size = assembly->domain();
            expect(same, name + ": tile volumes equal the CLI's report");
            expect(std::fabs(sum - size[0] * size[1] * size[2]) < 1e-9 * size[0] * size[1] * size[2],
                   name + ": volumes fill the domain");
            const std::string mine = out + "/cxx-" + name + ".obj";
            assembly->export_to(mine, 0.0);
            expect(read(mine) == read(out + "/cli-" + name + ".obj"), name + ": OBJ bytes equal the CLI's");
            // The job variant gives the same tiles.
            rust::Box<tessera::Job> job = tessera::new_job(2);
            rust::Box<tessera::Assembly> again = tessera::from_sites_json_job(read(path), 1, 1, *job);
            expect(again->report_json() == assembly->report_json() && job->progress() == 1.0,
                   name + ": from_sites_json_job on 2 threads gives the same report, progress 1");
        } catch (const rust::Error &e) {
            expect(false, name + ": " + e.what());
        }
    }
    const long passed = std::count(check::results().begin(), check::results().end(), true);
    const long failed = static_cast<long>(check::results().size()) - passed;
    std::printf("cxx sites: %ld passed, %ld failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}

// The error path of the C++ API: every bad input throws rust::Error whose what() is the
// kernel's message naming the offending item, the process survives, and failed calls leave
// no file behind and the assembly unchanged.
//
//   g++ -std=c++17 -O2 -I target/cxxbridge ffi/cxx/tests/errors.cpp
//       target/release/libtessera_cxx.a -lpthread -ldl -lm -o target/cxx_errors
#include "rust/cxx.h"
#include "tessera-cxx/src/lib.rs.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace {

int passes = 0;
int failures = 0;

// `call` must throw rust::Error whose message contains every string of `needles`.
void expect_error(const std::string &what, const std::function<void()> &call, const std::vector<std::string> &needles) {
    try {
        call();
        std::printf("FAIL %s: no exception\n", what.c_str());
        ++failures;
    } catch (const rust::Error &e) {
        const std::string message = e.what();
        bool ok = !message.empty();
        for (const auto &n : needles) ok = ok && message.find(n) != std::string::npos;
        std::printf("%s %s: \"%s\"\n", ok ? "ok  " : "FAIL", what.c_str(), message.c_str());
        (ok ? passes : failures)++;
    } catch (const std::exception &e) {
        std::printf("FAIL %s: not a rust::Error: %s\n", what.c_str(), e.what());
        ++failures;
    }
}

void expect(bool ok, const std::string &what) {
    std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
    (ok ? passes : failures)++;
}

std::string slurp(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

bool exists(const std::string &path) {
    std::FILE *f = std::fopen(path.c_str(), "r");
    if (f) std::fclose(f);
    return f != nullptr;
}

rust::Vec<double> points(std::initializer_list<double> values) {
    rust::Vec<double> v;
    for (double x : values) v.push_back(x);
    return v;
}

rust::Box<tessera::Assembly> curves(std::vector<tessera::Curve> list) {
    const tessera::CurveOptions options{0.0, 4, false};
    return tessera::from_curves(rust::Slice<const tessera::Curve>(list.data(), list.size()), 2.0, 2.0, 1.0, options,
                                1, 1);
}

rust::Box<tessera::Assembly> preset(const std::string &name, std::vector<tessera::Param> params, std::size_t nx = 1,
                                    std::size_t ny = 1) {
    return tessera::generate(name, rust::Slice<const tessera::Param>(params.data(), params.size()), nx, ny);
}

}  // namespace

int main(int argc, char **argv) {
    const std::string out = argc > 1 ? argv[1] : ".";
    const rust::Vec<tessera::PresetSpec> presets = tessera::presets();
    const tessera::PresetSpec &first = presets[0];
    const std::string name(first.name);
    const double nan = std::numeric_limits<double>::quiet_NaN();

    expect_error("unknown preset", [] { preset("no-such-preset", {}); }, {"no-such-preset", name});
    expect_error("unknown parameter", [&] { preset(name, {{"no_such_key", 1.0}}); }, {"no_such_key", name});
    // Every parameter of the first preset, one past its maximum and NaN.
    for (const auto &p : first.params) {
        const std::string key(p.key);
        if (std::isfinite(p.max))
            expect_error("parameter " + key + " above its maximum", [&] { preset(name, {{p.key, p.max * 2 + 1}}); },
                         {key});
        expect_error("parameter " + key + " = NaN", [&] { preset(name, {{p.key, nan}}); }, {key});
    }
    expect_error("parameter given twice", [&] { preset(name, {{"layers", 4}, {"layers", 5}}); }, {"layers", "twice"});
    expect_error("empty grid", [&] { preset(name, {}, 0, 3); }, {"grid"});
    expect_error("grid past the budget", [&] { preset(name, {}, 100000, 100000); }, {"budget"});

    expect_error("NaN in a curve", [&] {
        curves({{points({0.5, 0.5, 0, 0.5, 0.5, 1})}, {points({1.5, 1.5, 0, nan, 1.5, 1})}});
    }, {"curve 1"});
    expect_error("curve not spanning 0..T", [] {
        curves({{points({0.5, 0.5, 0, 0.5, 0.5, 1})}, {points({1.5, 1.5, 0, 1.5, 1.5, 0.5})}});
    }, {"curve 1"});
    expect_error("curve with a partial point", [] {
        curves({{points({0.5, 0.5, 0, 0.5, 0.5, 1, 0.5})}});
    }, {"curve 0", "triples"});
    expect_error("coincident curves", [] {
        curves({{points({0.5, 0.5, 0, 1.5, 1.5, 1})}, {points({1.5, 1.5, 0, 0.5, 0.5, 1})}});
    }, {"sites 0 and 1 coincide"});
    expect_error("no curves", [] { curves({}); }, {"empty"});
    expect_error("bad domain", [] {
        const tessera::CurveOptions options{0.0, 4, false};
        std::vector<tessera::Curve> none;
        tessera::from_curves(rust::Slice<const tessera::Curve>(none.data(), 0), -1.0, 1.0, 1.0, options, 1, 1);
    }, {"W = -1"});
    expect_error("malformed sites JSON", [] { tessera::from_sites_json("{\"domain\": 3}", 1, 1); }, {"domain"});

    expect_error("too many worker threads", [] { tessera::new_job(5000); }, {"threads = 5000", "1024"});

    rust::Box<tessera::Job> job = tessera::new_job(0);
    job->cancel();
    expect_error("cancelled job", [&] {
        tessera::generate_job(name, rust::Slice<const tessera::Param>(), 1, 1, *job);
    }, {"cancel"});
    expect(job->cancelled(), "a cancelled job stays cancelled");

    rust::Box<tessera::Assembly> assembly = preset(name, {});
    const std::size_t n = assembly->tile_count();
    expect_error("tile index out of range", [&] { assembly->tile_vertices(n); }, {std::to_string(n)});
    expect_error("feature edges of a tile out of range", [&] { assembly->tile_feature_edges(n); },
                 {std::to_string(n)});
    expect_error("grid change past the budget", [&] { assembly->set_grid(1000000, 1000000); }, {"budget"});
    expect(assembly->grid()[0] == 1 && assembly->grid()[1] == 1, "a failed set_grid leaves the grid unchanged");

    const std::string bad_ext = out + "/tiles.xyz";
    expect_error("unknown export extension", [&] { assembly->export_to(bad_ext, 0.0); }, {".xyz"});
    expect(!exists(bad_ext), "no file left by the unknown extension");
    const std::string unwritable = out + "/no/such/dir/tiles.obj";
    expect_error("unwritable export path", [&] { assembly->export_to(unwritable, 0.0); }, {"tiles.obj"});
    expect(!exists(unwritable), "no file left at the unwritable path");
    expect_error("negative clearance", [&] { assembly->export_to(out + "/c.obj", -0.1); }, {"clearance"});
    expect(!exists(out + "/c.obj"), "no file left by the bad clearance");
    expect_error("unknown units", [&] { assembly->export_units(out + "/u.stl", 0.0, "furlong"); },
                 {"furlong", "mm"});
    expect(!exists(out + "/u.stl"), "no file left by the unknown units");

    // Units: STL in millimetres (inches scale by 25.4), 3MF names its unit.
    assembly->export_units(out + "/mm.stl", 0.0, "mm");
    assembly->export_units(out + "/in.stl", 0.0, "in");
    const std::string mm = slurp(out + "/mm.stl"), in = slurp(out + "/in.stl");
    expect(mm.size() == in.size() && mm.size() > 84 + 50, "both STL files hold every triangle");
    bool scaled = true;
    for (std::size_t record = 84; record + 50 <= mm.size(); record += 50) {
        for (std::size_t at = record + 12; at < record + 48; at += 4) {
            float a = 0.0f, b = 0.0f;
            std::memcpy(&a, mm.data() + at, 4);
            std::memcpy(&b, in.data() + at, 4);
            scaled = scaled && std::fabs(b - 25.4f * a) <= 1e-5f * (1.0f + std::fabs(b));
        }
    }
    expect(scaled, "inches are written as 25.4 millimetres per unit");

    // After all that, the library still works.
    expect(preset(name, {})->tile_count() == n, "the library works after the errors");
    std::printf("cxx errors: %d passed, %d failed\n", passes, failures);
    return failures == 0 ? 0 : 1;
}

// What the C++ test programs share: every check printed as it is made (`ok` or `FAIL` and
// what it checks, counted by scripts/sections/60-cxx.sh) and a whole file read as bytes.
#pragma once

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace check {

inline std::vector<bool> &results() {
    static std::vector<bool> all;
    return all;
}

inline void expect(bool ok, const std::string &what) {
    results().push_back(ok);
    std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
}

inline std::string read(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
}

// 0 when every check passed, 1 otherwise.
inline int status() {
    for (bool ok : results())
        if (!ok) return 1;
    return 0;
}

}  // namespace check

# shellcheck shell=bash
# C++: build the static library and generated header of ffi/cxx (`cargo build --release -p
# tessera-cxx`), compile the sample host (ffi/cxx/examples/host.cpp) and the error-path test
# (ffi/cxx/tests/errors.cpp), the sites-file test (ffi/cxx/tests/sites.cpp: the C++ API
# gives the CLI's tiles for tests/data/*.json) and the shell test (ffi/cxx/tests/shell.cpp:
# the CLI's tiles of a dome) and the Voronoi test (ffi/cxx/tests/voronoi.cpp: the CLI's
# cell files of examples/points.txt) with g++ using the README's exact line, and
# run them.
# Cost: the crate's release build (the kernel is shared with the rust section) plus ~20 s.

section_cxx() {
    need_cargo
    if ! command -v g++ >/dev/null 2>&1; then
        say "apt-get install g++"
        if [[ $(id -u) -eq 0 ]]; then apt-get update -qq && apt-get install -y -qq --no-install-recommends g++; else sudo apt-get update -qq && sudo apt-get install -y -qq --no-install-recommends g++; fi
    fi
    say "cargo build --release -p tessera-cxx (and the CLI, the reference of tests/sites)"
    # Two builds: `--bin` would restrict the first one to binaries and skip the static library.
    cargo build --release -p tessera-cxx
    cargo build --release -p tessera-core --bin tessera
    local out status=0 log
    out=$(mktemp -d)
    log=$(mktemp)
    # The CLI's tiles of the shared sites files, which the C++ API must reproduce.
    local sites=(tests/data/skeletons.json tests/data/weave.json tests/data/curves.json tests/data/layers.json) file
    for file in "${sites[@]}"; do
        local stem
        stem=$(basename "$file" .json)
        target/release/tessera generate --sites "$file" -o "$out/cli-$stem.obj" --report "$out/cli-$stem.json" >/dev/null
    done
    # The CLI's mapped tiles of a shell, which the C++ API must reproduce (tests/shell.cpp).
    target/release/tessera generate pa2d --grid 9x2 --shell sphere:radius=3.8,angle=80,tolerance=0.02 \
        -o "$out/cli-dome.obj" >/dev/null
    # The CLI's Voronoi cells of the example points, which the C++ API must reproduce
    # (tests/voronoi.cpp).
    local ext
    for ext in json npz; do
        target/release/tessera voronoi --points examples/points.txt --domain 1,1,1 --periodic xyz \
            -o "$out/cli-cells.$ext" >/dev/null
    done
    for program in examples/host tests/errors tests/sites tests/shell tests/voronoi; do
        local name
        name=$(basename "$program")
        say "g++ ffi/cxx/$program.cpp"
        # The build line documented in README.md ("C++").
        if ! g++ -std=c++17 -O2 -Wall -Wextra -Werror -I target/cxxbridge "ffi/cxx/$program.cpp" \
            target/release/libtessera_cxx.a -lpthread -ldl -lm -o "target/cxx_$name"; then
            echo "FAIL compile ffi/cxx/$program.cpp" | tee -a "$log"
            status=1
            continue
        fi
        say "target/cxx_$name $out"
        local extra=()
        [[ $name == sites ]] && extra=("${sites[@]}")
        [[ $name == voronoi ]] && extra=(examples/points.txt)
        "target/cxx_$name" "$out" "${extra[@]}" 2>&1 | tee -a "$log" || status=1
    done
    local passed failed
    passed=$(grep -c '^ok ' "$log" || true)
    failed=$(grep -c '^FAIL' "$log" || true)
    if [[ $status -ne 0 && $failed -eq 0 ]]; then
        failed=1 # a program died without reporting a failure (crash, abort): count it
    fi
    rm -rf "$out" "$log"
    echo "cxx: ${passed} passed, ${failed} failed"
    return "$status"
}

SECTIONS+=(cxx)

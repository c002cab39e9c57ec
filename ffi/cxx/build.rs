//! Generates the C++ side of the bridge: `target/cxxbridge/tessera-cxx/src/lib.rs.h` (the
//! header plug-in authors include) and its glue, compiled into the static library.

fn main() {
    cxx_build::bridge("src/lib.rs").std("c++17").compile("tessera-cxx-bridge");
    println!("cargo:rerun-if-changed=src/lib.rs");
}

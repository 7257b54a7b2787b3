//! Build script: bakes libtorch's directory into the binaries' rpath, so
//! `yah-train`, the tests and the benches run without LD_LIBRARY_PATH.
//! torch-sys (`links = "tch"`) exports the directory it linked against as
//! `DEP_TCH_LIBTORCH_LIB`; cargo passes it only to crates that depend on
//! torch-sys directly, which is why Cargo.toml lists torch-sys.

fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    if let Ok(lib) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{lib}");
    }
}

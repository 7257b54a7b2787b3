//! Build script:
//!
//! * bakes libtorch's directory into the binaries' rpath, so `yah`, the
//!   tests and the benches run without LD_LIBRARY_PATH. torch-sys
//!   (`links = "tch"`) exports the directory it linked against as
//!   `DEP_TCH_LIBTORCH_LIB`; cargo passes it only to crates that depend on
//!   torch-sys directly, which is why Cargo.toml lists torch-sys;
//! * sets `YAH_SOURCE_DIGEST`, a digest of the sources and the lock file.
//!   Stages that reuse earlier outputs when their inputs are unchanged
//!   (`yah embed`, `yah eval`) count it among the inputs, so a rebuilt yah
//!   with different code recomputes them rather than trusting old results.

use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            collect(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    if let Ok(lib) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{lib}");
    }
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.lock");
    let mut files = vec![PathBuf::from("Cargo.lock")];
    collect(Path::new("src"), &mut files);
    files.sort();
    // `DefaultHasher::new()` has fixed keys: the same sources give the same
    // digest with the same toolchain, which is all a reuse check needs.
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for f in &files {
        f.hash(&mut h);
        std::fs::read(f).unwrap_or_default().hash(&mut h);
    }
    println!("cargo:rustc-env=YAH_SOURCE_DIGEST={:016x}", h.finish());
}

//! Build script: sets `YAH_SOURCE_DIGEST` (`yah::SOURCE_DIGEST`), a
//! digest of the sources of both crates (`src`, `train/src`) and the lock
//! file. Stages that reuse earlier outputs when their inputs are unchanged
//! (`yah embed`, `yah eval`) count it among the inputs, so a rebuilt yah with
//! different code recomputes them rather than trusting old results.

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
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=train/src");
    println!("cargo:rerun-if-changed=Cargo.lock");
    let mut files = vec![PathBuf::from("Cargo.lock")];
    collect(Path::new("src"), &mut files);
    collect(Path::new("train/src"), &mut files);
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

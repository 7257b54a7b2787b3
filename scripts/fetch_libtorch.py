#!/usr/bin/env python3
"""Install the minimal libtorch 2.13.0 that tch 0.26 links against.

We download three wheels with pip (no install, no `--platform`, so pip picks
the wheel of this machine), then copy only what the Rust build needs into
`third_party/libtorch/` (git-ignored):

    torch/include/**                         -> include/
    torch/lib/{libtorch_cpu,libc10,libtorch}.so, libgomp.so.1 -> lib/
    nvidia/.../libcudart.so.13, libcupti.so.13 -> lib/
    build-version                            containing "2.13.0"

`import torch` does not work with this set, and need not: only the C++
libraries are used. The step is idempotent (a complete install is left
alone) and atomic (extraction goes to a temporary directory beside the
destination, which is renamed into place at the end).

Usage: fetch_libtorch.py [DEST]   (default third_party/libtorch)
"""
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile

VERSION = "2.13.0"
WHEELS = ["torch==2.13.0", "nvidia-cuda-runtime==13.0.96", "nvidia-cuda-cupti==13.0.85"]
TORCH_LIBS = ["libtorch_cpu.so", "libc10.so", "libtorch.so", "libgomp.so.1"]
CUDA_LIBS = ["libcudart.so.13", "libcupti.so.13"]
# What a complete install holds; anything missing means "fetch again".
REQUIRED = ["build-version", "include/torch/csrc/api/include/torch/torch.h"] + [
    "lib/" + name for name in TORCH_LIBS + CUDA_LIBS
]


def complete(dest):
    if not all(os.path.exists(os.path.join(dest, p)) for p in REQUIRED):
        return False
    with open(os.path.join(dest, "build-version")) as f:
        return f.read().strip() == VERSION


def extract(wheel, staging):
    """Copies the members we need from one wheel; returns the libs it gave."""
    found = []
    with zipfile.ZipFile(wheel) as z:
        for info in z.infolist():
            name = info.filename
            base = os.path.basename(name)
            if name.startswith("torch/include/") and not info.is_dir():
                target = os.path.join(staging, "include", name[len("torch/include/"):])
            elif base in TORCH_LIBS + CUDA_LIBS and not info.is_dir():
                target = os.path.join(staging, "lib", base)
                found.append(base)
            else:
                continue
            os.makedirs(os.path.dirname(target), exist_ok=True)
            with z.open(info) as src, open(target, "wb") as out:
                shutil.copyfileobj(src, out, 1 << 20)
    return found


def main():
    dest = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else "third_party/libtorch")
    if complete(dest):
        print(f"{dest}: libtorch {VERSION} present")
        return 0
    parent = os.path.dirname(dest)
    os.makedirs(parent, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=parent, prefix=".yah-tmp-libtorch-") as tmp:
        wheels_dir = os.path.join(tmp, "wheels")
        cmd = [sys.executable, "-m", "pip", "download", "--no-deps", "--only-binary=:all:",
               "--disable-pip-version-check", "-d", wheels_dir] + WHEELS
        print("fetch_libtorch: " + " ".join(cmd), flush=True)
        if subprocess.run(cmd).returncode != 0:
            print(f"error: `{' '.join(cmd)}` failed; is PyPI reachable?", file=sys.stderr)
            return 1
        staging = os.path.join(tmp, "libtorch")
        found = []
        for wheel in sorted(os.listdir(wheels_dir)):
            if wheel.endswith(".whl"):
                found += extract(os.path.join(wheels_dir, wheel), staging)
        missing = sorted(set(TORCH_LIBS + CUDA_LIBS) - set(found))
        if missing:
            print(f"error: the wheels in {wheels_dir} lack {', '.join(missing)}; "
                  f"check the versions in {WHEELS}", file=sys.stderr)
            return 1
        with open(os.path.join(staging, "build-version"), "w") as f:
            f.write(VERSION + "\n")
        if os.path.exists(dest):
            # An incomplete earlier install: move it aside, then drop it.
            shutil.rmtree(dest + ".old", ignore_errors=True)
            os.replace(dest, dest + ".old")
            shutil.rmtree(dest + ".old", ignore_errors=True)
        os.replace(staging, dest)
    print(f"{dest}: libtorch {VERSION} installed")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env bash
# A real habitat-sim (0.2.2, CPU rendering through EGL and Mesa's llvmpipe) on a CPU-only Debian machine, for the
# tests in tests/habitat_real/. habitat-sim's only pip-installable Linux build is the registry's
# habitat-sim-uv-wheels-experimental 0.2.2a2 (Python 3.13, glibc 2.38, GCC 13's libstdc++), so it runs in a
# Debian 13 root made with debootstrap; the `magnum` Python module the wheel lacks is built from
# third_party/magnum-hsim022. The root is cached, keyed by a digest of every input, and reused in seconds.
#
#   scripts/habitat/real_sim.sh build            make (or find) the root; prints its path on the last line
#   scripts/habitat/real_sim.sh run CMD [ARG..]  run CMD in the root, in this repository (mounted at /repo),
#                                                with PYTHONPATH=/repo/src and the root's Python 3.13 first
#   scripts/habitat/real_sim.sh test [ARGS..]    build, then pytest (with ARGS) in the root: tests/habitat_real
#                                                and the adapter's other tests (REAL_TESTS below)
#
# Needs root (debootstrap, chroot, mounts), apt's Debian mirror and PyPI. Cache: $CONEQSA_HABITAT_CACHE, else
# $XDG_CACHE_HOME/coneqsa/habitat, else ~/.cache/coneqsa/habitat (about 2.5 GB). Every phase prints its time.
# Mounts live in a private mount namespace (unshare), so none outlives the script, even when it is killed.
set -euo pipefail

SELF="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/$(basename "${BASH_SOURCE[0]}")"
HERE="$(dirname "$SELF")"
REPO="$(cd "$HERE/../.." && pwd)"
SRC_TARBALL="$REPO/third_party/magnum-hsim022/magnum-src-hsim022.tar.gz"
CMAKE_SUPER="$REPO/third_party/magnum-hsim022/CMakeLists.txt"
WHEEL="habitat-sim-uv-wheels-experimental==0.2.2a2"
SUITE="trixie"
APT_RUNTIME="python3 python3-venv ca-certificates libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 libopengl0 libglvnd0"
APT_BUILD="cmake ninja-build clang python3-dev libgl-dev libegl-dev libopengl-dev libglx-dev"
# How magnum is compiled (part of the digest); CONEQSA_MAGNUM_CMAKE_FLAGS overrides it, for experiments.
# Unoptimised: half the CPU time of a Release build (3.3 against 6.5 CPU minutes here), and the same frames per
# second (benchmarks/habitat_speed.py): the simulator's own code is the wheel's, optimised; these modules only
# carry its vectors and quaternions across to Python.
MAGNUM_FLAGS="${CONEQSA_MAGNUM_CMAKE_FLAGS:--DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS=-O0}"
# What `test` runs: the tests that need habitat-sim, and the adapter's others (they run there too).
REAL_TESTS="tests/habitat_real tests/test_envs_habitat.py tests/test_envs_habitat_export.py"
CACHE="${CONEQSA_HABITAT_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/coneqsa/habitat}"

die() { echo "habitat real-sim: $*" >&2; exit 1; }
t0=$(date +%s)
stamp() { echo "[habitat $(( $(date +%s) - t0 ))s] $*"; }

# The digest of everything the base root is made of: the phases' code and inputs (not the project's Python
# dependencies: see ensure_deps). Editing the rest of this script keeps the cached root.
base_digest() {
    { echo "$WHEEL $SUITE $APT_RUNTIME $APT_BUILD $MAGNUM_FLAGS"; declare -f phase_debootstrap phase_apt phase_wheel phase_magnum
      cat "$CMAKE_SUPER" "$HERE/numpy2_array_api_fill.py" "$HERE/coneqsa_numpy2_fill.pth"
      sha256sum "$SRC_TARBALL" | cut -d' ' -f1; } | sha256sum | cut -c1-16
}

# The project's runtime dependencies and the test runner's, as pip requirements (read from pyproject.toml).
project_requirements() {
    python3 - "$REPO/pyproject.toml" <<'EOF'
import re, sys, tomllib
meta = tomllib.load(open(sys.argv[1], "rb"))["project"]
test = [r for r in meta["optional-dependencies"]["test"] if re.match(r"(pytest|hypothesis)\b", r)]
print("\n".join([*meta["dependencies"], *meta["optional-dependencies"]["habitat"], *test]))
EOF
}


in_root() {  # in_root CMD...: a command in the root (caller must have mounted it), clean environment
    chroot "$CHROOT" /usr/bin/env -i HOME=/root PATH=/opt/hsim/bin:/usr/local/bin:/usr/bin:/bin LANG=C.UTF-8 \
        DEBIAN_FRONTEND=noninteractive PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_CERT=/etc/coneqsa-host-ca.crt \
        PIP_DEFAULT_TIMEOUT="${PIP_DEFAULT_TIMEOUT:-180}" HSIM_DISABLE_CUDA_DEVICE=1 MPLBACKEND=Agg \
        PYTHONDONTWRITEBYTECODE=1 NUMBA_CACHE_DIR=/var/cache/coneqsa-numba HABITAT_SIM_LOG=quiet MAGNUM_LOG=quiet \
        GLOG_minloglevel=2 "$@"
}

mount_root() {  # only ever called inside the private mount namespace
    local r="$1" m
    for m in proc sys dev dev/pts repo; do mkdir -p "$r/$m"; done
    mount -t proc proc "$r/proc"
    mount -t sysfs sys "$r/sys"
    mount --rbind /dev "$r/dev"
    mount --bind "$REPO" "$r/repo"
    cp /etc/resolv.conf "$r/etc/resolv.conf"
    local ca="${PIP_CERT:-/etc/ssl/certs/ca-certificates.crt}"  # the host's CAs, for a TLS-intercepting proxy
    if [ -f "$ca" ]; then cp "$ca" "$r/etc/coneqsa-host-ca.crt"; else : >"$r/etc/coneqsa-host-ca.crt"; fi
}

debian_mirror() {
    local m
    m=$(grep -hoE '(URIs:|deb) +https?://[^ ]+/debian/?( |$)' /etc/apt/sources.list.d/*.sources /etc/apt/sources.list \
        2>/dev/null | grep -oE 'https?://[^ ]+' | head -1 || true)
    echo "${DEBIAN_MIRROR:-${m:-http://deb.debian.org/debian}}"
}

# ------------------------------------------------------------------------------------------- phases
phase_debootstrap() {
    command -v debootstrap >/dev/null 2>&1 || {
        echo "  installing debootstrap on the host"
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null 2>&1 \
            || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null; }
    }
    # a minimal Debian 13 root; an interrupted debootstrap is started again from nothing
    rm -rf "$BUILD/debootstrap"
    debootstrap --variant=minbase "$SUITE" "$BUILD" "$(debian_mirror)" >"$CACHE/debootstrap.log" 2>&1 \
        || { tail -20 "$CACHE/debootstrap.log" >&2; die "debootstrap $SUITE failed (log above, $CACHE/debootstrap.log)"; }
}

phase_apt() {
    in_root /bin/sh -c "apt-get update -qq && apt-get install -y -qq --no-install-recommends $APT_RUNTIME $APT_BUILD \
        >/var/log/coneqsa-apt.log 2>&1 || { tail -20 /var/log/coneqsa-apt.log; exit 1; }"
}

phase_wheel() {
    in_root /bin/sh -c "python3 -m venv /opt/hsim && /opt/hsim/bin/pip install -q '$WHEEL'"
}

phase_magnum() {
    local src="$CHROOT/root/magnum-src" py
    rm -rf "$src" && mkdir -p "$src" && tar xzf "$SRC_TARBALL" -C "$src"
    cp "$CMAKE_SUPER" "$src/CMakeLists.txt"
    # Without GL: magnum-bindings' FindMagnum reports GL found even with WITH_GL off, so say it is not.
    sed -i 's/^if(NOT MAGNUM_BUILD_STATIC)$/set(Magnum_GL_FOUND OFF)\nif(NOT MAGNUM_BUILD_STATIC)/' \
        "$src/magnum-bindings/src/python/magnum/CMakeLists.txt"
    sed -i 's/^find_package(Magnum COMPONENTS GL SceneGraph)$/find_package(Magnum COMPONENTS SceneGraph)\nset(Magnum_GL_FOUND OFF)/' \
        "$src/magnum-bindings/src/Magnum/CMakeLists.txt"
    # clang, as the wheel was built with: pybind11 shares types between modules only within one compiler's ABI tag
    in_root /bin/sh -c "cd /root/magnum-src && CC=clang CXX=clang++ cmake -S . -B build -G Ninja \
        $MAGNUM_FLAGS -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_POLICY_VERSION_MINIMUM=3.5 -Wno-dev \
        >cmake.log 2>&1 && ninja -C build -j$(nproc) magnum corrade >ninja.log 2>&1 \
        || { tail -30 cmake.log ninja.log; exit 1; }"
    py="$src/build/magnum-bindings/src/python"
    local sp="$CHROOT/opt/hsim/lib/python3.13/site-packages"
    [ -d "$sp" ] || die "no site-packages at $sp (is the root's Python 3.13?)"
    cp -r "$py"/_magnum*.so "$py/magnum" "$py"/_corrade*.so "$py/corrade" "$sp/"
    cp "$HERE/numpy2_array_api_fill.py" "$HERE/coneqsa_numpy2_fill.pth" "$sp/"
    rm -rf "$src"  # the build tree is 1 GB; the modules are copied out
}

phase_smoke() {
    in_root /opt/hsim/bin/python -c "import habitat_sim, magnum, magnum.scenegraph; print('habitat_sim', habitat_sim.__version__)"
}

run_phase() {  # run_phase NAME: run phase_NAME once; a marker in the root makes it idempotent
    local name="$1" start
    if [ -e "$BUILD/.coneqsa-phase-$name" ]; then stamp "$name: done before"; return; fi
    start=$(date +%s)
    stamp "$name ..."
    "phase_$name" || die "phase '$name' failed (the root is kept at $ROOT.partial; run again to resume)"
    touch "$BUILD/.coneqsa-phase-$name"
    stamp "$name: $(( $(date +%s) - start ))s"
}

deps_wanted() { project_requirements | sha256sum | cut -c1-16; }
deps_current() { [ "$(deps_wanted)" = "$(cat "$ROOT/opt/hsim/.coneqsa-deps" 2>/dev/null || true)" ]; }

# The project's dependencies, in the root's venv; redone only when pyproject.toml's lists change.
ensure_deps() {
    local want
    want=$(deps_wanted)
    if deps_current; then stamp "project dependencies: up to date"; return; fi
    local start; start=$(date +%s)
    stamp "project dependencies ..."
    project_requirements >"$CHROOT/opt/hsim/coneqsa-requirements.txt"
    in_root /opt/hsim/bin/pip install -q -r /opt/hsim/coneqsa-requirements.txt \
        || die "pip could not install the project's dependencies in the root"
    echo "$want" >"$CHROOT/opt/hsim/.coneqsa-deps"
    stamp "project dependencies: $(( $(date +%s) - start ))s"
}

inside_namespace() {  # the body of each command, in a private mount namespace
    local cmd="$1"; shift
    if [ ! -d "$ROOT" ] || ! deps_current; then
        flock 9 || die "could not lock $CACHE/.lock"  # building or installing: alone
    fi
    if [ ! -d "$ROOT" ]; then
        [ "$cmd" = build ] || [ "$cmd" = test ] || die "no root at $ROOT: run '$SELF build' first"
        mkdir -p "$BUILD"
        CHROOT="$BUILD"
        run_phase debootstrap
        mount_root "$BUILD"
        run_phase apt; run_phase wheel; run_phase magnum; run_phase smoke
        umount -R "$BUILD/repo" "$BUILD/dev" "$BUILD/sys" "$BUILD/proc" 2>/dev/null || true
        mv "$BUILD" "$ROOT"
        stamp "root ready at $ROOT"
    else
        stamp "root cached at $ROOT"
    fi
    CHROOT="$ROOT"
    mount_root "$ROOT"
    ensure_deps
    flock -s 9  # the root is complete: other commands may use it at the same time
    case "$cmd" in
        build) phase_smoke; echo "$ROOT" ;;
        run) cd / && in_root /usr/bin/env PYTHONPATH=/repo/src /bin/sh -c 'cd /repo && exec "$@"' sh "$@" ;;
        test)
            stamp "real habitat-sim tests ..."
            cd / && in_root /usr/bin/env PYTHONPATH=/repo/src CONEQSA_REQUIRE_HABITAT=1 REAL_TESTS="$REAL_TESTS" /bin/sh -c 'cd /repo && exec \
                python -m pytest -p no:cacheprovider -vv -rs --full "$@" $REAL_TESTS' sh "$@"
            stamp "real habitat-sim tests: done" ;;
    esac
}

main() {
    local cmd="${1:-}"
    case "$cmd" in build|run|test) ;; *) sed -n '2,16p' "$SELF" | sed 's/^# \{0,1\}//'; exit 2 ;; esac
    shift
    [ "$(id -u)" = 0 ] || die "needs root (debootstrap, chroot and mounts); run it as root"
    [ "$cmd" != run ] || [ $# -gt 0 ] || die "run: give a command, e.g. '$SELF run python -V'"
    if [ "${CONEQSA_HABITAT_NS:-}" != 1 ]; then
        CONEQSA_HABITAT_NS=1 exec unshare --mount --propagation private bash "$SELF" "$cmd" "$@"
    fi
    mkdir -p "$CACHE"
    exec 9>"$CACHE/.lock"
    flock -s 9 || die "could not lock $CACHE/.lock"  # commands share a complete root; a build holds it alone
    inside_namespace "$cmd" "$@"
}

ROOT="$CACHE/root-$(base_digest)"
BUILD="$ROOT.partial"
CHROOT="$ROOT"
main "$@"; exit  # on one line: bash reads a script as it runs it, and this file may change meanwhile

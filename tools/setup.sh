#!/usr/bin/env bash
# One idempotent setup of furuta_ws: system tools, .venv with the pinned ROS 2 Jazzy wheels,
# colcon build of src/ into install/, and the environment script env.sh.
#
#   bash tools/setup.sh            (what `make setup` runs; `make demo` and `make test` run it first)
#
# Re-running is cheap: the install runs only when requirements.txt changed, colcon rebuilds incrementally.
set -euo pipefail

started=$(date +%s.%N)
ws="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$ws/.venv"
cd "$ws"

say() { printf '[setup] %s\n' "$*"; }
phase_started=$started
phase_done() {  # "<what> done in <s>": the time since the previous phase ended
    local now; now=$(date +%s.%N)
    say "$1 done in $(awk -v a="$phase_started" -v b="$now" 'BEGIN { printf "%.1f", b - a }') s"
    phase_started=$now
}
die() { printf '[setup] error: %s\n' "$*" >&2; exit 1; }

is_root() { [ "$(id -u)" = 0 ]; }

apt_updated=0
apt_install() {
    # Install Debian/Ubuntu packages when we may; otherwise say exactly what is missing.
    if ! is_root; then
        die "missing system packages: $*. Run as root, or: sudo apt-get install -y $*"
    fi
    command -v apt-get >/dev/null || die "missing system packages ($*) and no apt-get on this machine"
    if [ "$apt_updated" = 0 ]; then
        say "apt-get update"
        DEBIAN_FRONTEND=noninteractive apt-get update -qq
        apt_updated=1
    fi
    say "apt-get install $*"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}

# --- 1. system tools: CPython 3.11 (the wheels are cp311 only), cmake, make, a C++ compiler ------
python="${FURUTA_PYTHON:-}"
if [ -z "$python" ]; then
    python="$(command -v python3.11 || true)"
fi
if [ -z "$python" ]; then
    apt_install python3.11 python3.11-venv python3.11-dev
    python="$(command -v python3.11)" || die "python3.11 not found after installing it"
fi
"$python" -c 'import sys; assert sys.version_info[:2] == (3, 11), sys.version' \
    || die "$python is not CPython 3.11 (the ROS 2 Jazzy wheels are cp311 only); set FURUTA_PYTHON"
"$python" -c 'import venv, ensurepip' 2>/dev/null || apt_install python3.11-venv
"$python" - <<'EOF' 2>/dev/null || apt_install python3.11-dev
import os, sysconfig
assert os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h"))
EOF
missing=()
command -v cmake >/dev/null || missing+=(cmake)
command -v make >/dev/null || missing+=(make)
command -v c++ >/dev/null || missing+=(g++)
if [ "${#missing[@]}" -gt 0 ]; then
    apt_install "${missing[@]}"
fi

# --- 2. the virtual environment with the pinned wheels -------------------------------------------
if [ ! -x "$venv/bin/python" ]; then
    say "creating $venv"
    "$python" -m venv "$venv"
fi
req_hash="$(sha256sum requirements.txt | cut -d' ' -f1)"
stamp="$venv/.furuta_requirements.sha256"
if [ "$(cat "$stamp" 2>/dev/null || true)" != "$req_hash" ]; then
    # uv (pinned in requirements.txt) fetches, unpacks and compiles the wheels in parallel: 64 s
    # here where pip took 98 s. Copies, not hard links to uv's cache, since step 3 edits files in
    # place. The bytecode is compiled now, as pip does: where PYTHONDONTWRITEBYTECODE is set, every
    # process would otherwise compile every module it imports, each time it starts.
    uv_pin="$(grep -E '^uv==' requirements.txt || true)"
    [ -n "$uv_pin" ] || die "requirements.txt pins no uv (a line uv==<version>)"
    say "pip install $uv_pin, then uv pip install -r requirements.txt"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$uv_pin"
    "$venv/bin/uv" pip install --quiet --python "$venv/bin/python" --link-mode copy --compile-bytecode \
        -r requirements.txt \
        || die "uv pip install -r requirements.txt failed (the output above says which requirement)"
    echo "$req_hash" > "$stamp"
    phase_done "install of requirements.txt"
else
    say "requirements unchanged, install skipped"
fi

# --- 3. repair the wheels' CMake exports -----------------------------------------------------------
# About twenty exported CMake files hard-code the build farm's Python and numpy include paths
# (docs/ros2_from_pip.md); point them at this venv's interpreter so rosidl can build.
"$venv/bin/python" - "$venv" <<'EOF'
import pathlib, sys, sysconfig
import numpy
venv = pathlib.Path(sys.argv[1])
farm_py = "/opt/python/cp311-cp311/include/python3.11"
farm_np = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"
here_py = sysconfig.get_paths()["include"]
here_np = numpy.get_include()
fixed = 0
for path in (venv / "share").glob("*/cmake/*.cmake"):
    text = path.read_text()
    if farm_py in text or farm_np in text:
        path.write_text(text.replace(farm_np, here_np).replace(farm_py, here_py))
        fixed += 1
if fixed:
    print(f"[setup] repaired {fixed} CMake export files")
EOF

# --- 4. colcon build of the workspace into install/ ------------------------------------------------
mkdir -p "$ws/log"
say "colcon build"
(
    export AMENT_PREFIX_PATH="$venv"
    export CMAKE_PREFIX_PATH="$venv"
    export PATH="$venv/bin:$PATH"
    "$venv/bin/colcon" --log-base "$ws/log" build \
        --base-paths "$ws/src" --build-base "$ws/build" --install-base "$ws/install" \
        --merge-install \
        --event-handlers console_cohesion- summary- status- \
        --cmake-args -DBUILD_TESTING=OFF "-DPython3_EXECUTABLE=$venv/bin/python" \
        > "$ws/log/colcon_build.out" 2>&1 \
        || { tail -n 60 "$ws/log/colcon_build.out" >&2; die "colcon build failed (log/colcon_build.out)"; }
)
phase_done "colcon build"

# numba's on-disk cache is keyed by the source file of each compiled function only, so a kernel
# that changed in another module would be served stale: drop the caches of the install tree.
find "$ws/install" \( -name '*.nbi' -o -name '*.nbc' \) -delete 2>/dev/null || true

# --- 5. the reference firmware (COLCON_IGNORE'd): natively for the tests, for the board as shipped --
# The native build is the firmware's logic over a host hardware layer (firmware_sim runs it); the
# board build (Arduino Mega 2560) needs Debian's gcc-avr, avr-libc and arduino-core-avr, and the
# board under simulation (furuta_firmware_avr: that image run by simavr's atmega2560 core) needs
# simavr's library and headers.
firmware="$ws/src/furuta_hw_bridge/firmware"
avr_missing=()
command -v avr-g++ >/dev/null || avr_missing+=(gcc-avr)
[ -f /usr/lib/avr/include/avr/io.h ] || avr_missing+=(avr-libc)
[ -d /usr/share/arduino/hardware/arduino/avr/cores/arduino ] || avr_missing+=(arduino-core-avr)
[ -f /usr/include/simavr/sim_avr.h ] || avr_missing+=(libsimavr-dev)
if [ "${#avr_missing[@]}" -gt 0 ]; then
    apt_install "${avr_missing[@]}"
fi
make -s -C "$firmware" BUILD="$ws/build/firmware" native board simavr > "$ws/log/firmware_build.out" 2>&1 \
    || { tail -n 40 "$ws/log/firmware_build.out" >&2; die "firmware build failed (log/firmware_build.out)"; }
phase_done "firmware build (native, Arduino Mega 2560, the Mega under simavr)"

# --- 6. environment script and the `furuta` command -------------------------------------------------
pyver="$("$venv/bin/python" -c 'import sys; print(f"python{sys.version_info[0]}.{sys.version_info[1]}")')"
cat > "$ws/env.sh" <<EOF
# furuta_ws environment, written by tools/setup.sh. Source it: . env.sh
export FURUTA_WS="$ws"
export VIRTUAL_ENV="$venv"
export PATH="$venv/bin:\$PATH"
export AMENT_PREFIX_PATH="$ws/install:$venv"
export CMAKE_PREFIX_PATH="$ws/install:$venv"
export PYTHONPATH="$ws/install/lib/$pyver/site-packages\${PYTHONPATH:+:\$PYTHONPATH}"
export LD_LIBRARY_PATH="$ws/install/lib:$venv/lib\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
# Fast DDS is the only RMW the wheels ship; discovery stays on this machine (no multicast out).
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# The reference firmware's native build, which firmware_sim runs behind the simulated plant.
export FURUTA_FIRMWARE_HOST="$ws/build/firmware/native/furuta_firmware_host"
# The Mega 2560 image as flashed, and the simavr board that runs it (firmware_sim --simavr).
export FURUTA_FIRMWARE_IMAGE="$ws/build/firmware/mega2560/furuta_firmware.elf"
export FURUTA_FIRMWARE_AVR="$ws/build/firmware/simavr/furuta_firmware_avr"
# A child must re-run the wheels' bootstrapper unless it inherits LD_LIBRARY_PATH as well.
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
EOF
cat > "$venv/bin/furuta" <<EOF
#!/usr/bin/env bash
# The furuta command-line tool (furuta_bench.cli) with the workspace environment.
. "$ws/env.sh"
exec "$venv/bin/python" -m furuta_bench.cli "\$@"
EOF
chmod +x "$venv/bin/furuta"

# fill numba's caches again, so that nodes and runs start without compiling
( . "$ws/env.sh" && "$venv/bin/python" -m furuta_bench.sim.warmup ) || die "kernel warm-up failed"

elapsed=$(awk -v a="$started" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
say "done in ${elapsed} s: . env.sh  (or .venv/bin/furuta --help)"

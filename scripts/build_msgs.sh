#!/usr/bin/env bash
# Builds the f2c_msgs interface package (f2c_msgs/: .msg files, package.xml, CMakeLists.txt) with plain CMake + Ninja
# against the ros-jazzy-* wheels of the active venv and installs it into that venv: the Python module into
# site-packages, the typesupport .so files into $VIRTUAL_ENV/lib (the wheels' .pth puts that on LD_LIBRARY_PATH),
# the .msg files into $VIRTUAL_ENV/share/f2c_msgs/msg/. No colcon, no system ROS.
# Idempotent and fast when nothing changed: a stamp in the venv holds a hash of the f2c_msgs/ sources, this script and
# the installed ros-* wheel versions; it is skipped while that hash is unchanged and the install is there.
# Usage: source scripts/env.sh && bash scripts/build_msgs.sh   (scripts/bootstrap.sh calls it after the pip installs)
# F2C_MSGS_FORCE=1 rebuilds anyway.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ -z "${VIRTUAL_ENV:-}" ] || [ ! -x "$VIRTUAL_ENV/bin/python" ]; then
  echo "[f2c] build_msgs.sh: no venv active (\$VIRTUAL_ENV unset or without bin/python): run 'source scripts/env.sh' first" >&2
  exit 1
fi
venv="$VIRTUAL_ENV"
py="$venv/bin/python"
src="$here/f2c_msgs"
stamp="$venv/.f2c-msgs-built"
build="$venv/build/f2c_msgs"
site="$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"

key="$(
  cd "$here"
  {
    find f2c_msgs -type f -not -name '*.pyc' -print0 | LC_ALL=C sort -z | xargs -0 sha256sum
    sha256sum scripts/build_msgs.sh
    # the generators and message packages it was built against: a changed wheel rebuilds
    (cd "$site" && ls -d ros_*.dist-info 2>/dev/null || true)
  } | sha256sum | cut -d' ' -f1
)"
if [ "${F2C_MSGS_FORCE:-0}" != 1 ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$key" ] \
  && [ -d "$site/f2c_msgs/msg" ] && [ -d "$venv/share/f2c_msgs/msg" ]; then
  exit 0
fi
start=$SECONDS

# --- tools: cmake and ninja from PATH (Debian: /usr/bin); else pip's cmake / ninja packages, pinned to the versions
# this fallback was tested with, installed into the venv; a C/C++ compiler is needed either way
export PATH="$venv/bin:$PATH"
pip() { "$py" -m pip --disable-pip-version-check -q "$@"; }
if ! command -v cmake >/dev/null 2>&1; then
  echo "[f2c] build_msgs.sh: no cmake on PATH: installing pip's cmake==3.31.10 into the venv" >&2
  pip install cmake==3.31.10
fi
if ! command -v ninja >/dev/null 2>&1; then
  echo "[f2c] build_msgs.sh: no ninja on PATH: installing pip's ninja==1.13.2 into the venv" >&2
  pip install ninja==1.13.2
fi
if ! command -v "${CC:-cc}" >/dev/null 2>&1 || ! command -v "${CXX:-c++}" >/dev/null 2>&1; then
  echo "[f2c] build_msgs.sh: no C/C++ compiler (${CC:-cc}, ${CXX:-c++}): install one (Debian: apt-get install g++)" >&2
  exit 1
fi
if ! "$py" -c 'import rosidl_generator_py, catkin_pkg, ament_package' 2>/dev/null \
  || [ ! -d "$venv/share/rosidl_default_generators" ] || [ ! -d "$venv/share/ament_cmake_pytest" ]; then
  echo "[f2c] build_msgs.sh: the ROS build wheels are missing in $venv: run scripts/bootstrap.sh (requirements.txt)" >&2
  exit 1
fi

# --- the message wheels' exported *__rosidl_generator_py targets name the wheel builder's Python and numpy include
# dirs (/opt/python/cp311-cp311/...): point them at this venv's, or CMake's generate step fails with
# "Imported target ... includes non-existent path". Idempotent (a fixed file no longer matches).
"$py" - "$venv/share" <<'EOF'
import pathlib
import re
import sys
import sysconfig

import numpy

py_inc, np_inc = sysconfig.get_paths()["include"], numpy.get_include()
prop = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES ")([^"]*)(")')


def fix(path):
    if pathlib.Path(path).exists():
        return path
    if re.search(r"/include/python3\.\d+$", path):
        return py_inc
    if re.search(r"/numpy/(_core|core)/include$", path):
        return np_inc
    return path


fixed = 0
for f in pathlib.Path(sys.argv[1]).glob("**/*.cmake"):
    text = f.read_text()
    if "INTERFACE_INCLUDE_DIRECTORIES" not in text:
        continue
    new = prop.sub(lambda m: m[1] + ";".join(fix(p) for p in m[2].split(";")) + m[3], text)
    if new != text:
        f.write_text(new)
        fixed += 1
if fixed:
    print(f"[f2c] build_msgs.sh: pointed {fixed} exported CMake target file(s) at this venv's Python/numpy includes",
          file=sys.stderr)
EOF

# --- configure, build, install
echo "[f2c] building f2c_msgs into $venv (build dir $build)" >&2
rm -rf "$build"
mkdir -p "$build"
log="$build/build.log"
run() {
  if ! "$@" >>"$log" 2>&1; then
    tail -n 40 "$log" >&2
    echo "[f2c] build_msgs.sh: failed: $* (full log: $log)" >&2
    exit 1
  fi
}
export AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv"
run cmake -S "$src" -B "$build" -G Ninja \
  -DPython3_EXECUTABLE="$py" -DCMAKE_INSTALL_PREFIX="$venv" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release
run cmake --build "$build" -j "$(nproc)"
run cmake --install "$build"
"$py" -c 'from f2c_msgs.msg import Belief, EpisodeEvent, ViewState' 2>>"$log" \
  || { echo "[f2c] build_msgs.sh: built, but 'import f2c_msgs.msg' fails (log: $log)" >&2; exit 1; }
echo "$key" >"$stamp"
echo "[f2c] f2c_msgs built and installed in $((SECONDS - start)) s" >&2

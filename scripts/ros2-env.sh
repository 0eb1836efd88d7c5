#!/usr/bin/env bash
# Sets up the real ROS 2 Python stack for the rclpy topic-level tests, without a ROS install:
#   1. target/ros2venv: a Python 3.11 venv with the pinned PyPI `ros-*` wheels
#      (ros/tests/peers/ros2-requirements.txt: rclpy, rmw_fastrtps_cpp, the message packages
#      and the rosidl generators);
#      and the examples' plotting packages (ros/examples/requirements.txt: matplotlib);
#   2. the interface packages built with plain cmake (Debian's cmake and g++) against those
#      wheels and installed into the venv prefix: demeter_msgs (msgs/) and the standard
#      packages PyPI has no wheel for (ros/interfaces/*).
# Idempotent: each part is skipped while its inputs are unchanged (stamps in target/ros2-build).
# Prints the venv's python on its last line. Needs python3.11, cmake, g++ (apt-get install
# cmake g++ python3-venv; as root it installs cmake itself when missing).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
venv=$root/target/ros2venv
build=$root/target/ros2-build
req=$root/ros/tests/peers/ros2-requirements.txt
mkdir -p "$build"

log() { printf '[ros2-env] %s\n' "$*" >&2; }
digest() { cat "$@" | sha256sum | cut -d' ' -f1; }

py=${DEMETER_ROS2_BASE_PYTHON:-python3.11}
if ! command -v "$py" >/dev/null; then
  log "no $py (the ros-* wheels are built for CPython 3.11)"
  exit 1
fi

want=$(digest "$req")
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$build/venv.stamp" 2>/dev/null)" != "$want" ]; then
  log "installing the pinned ros-* wheels into $venv"
  rm -rf "$venv" "$build"
  mkdir -p "$build"
  "$py" -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$req"
  echo "$want" > "$build/venv.stamp"
fi

# the examples' plotting (ros/examples/requirements.txt), on top of the pinned ROS stack
ex_req=$root/ros/examples/requirements.txt
want_ex=$(digest "$req" "$ex_req")
if [ "$(cat "$build/examples.stamp" 2>/dev/null)" != "$want_ex" ]; then
  log "installing the examples' packages (matplotlib) into $venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$ex_req"
  echo "$want_ex" > "$build/examples.stamp"
fi

if ! command -v cmake >/dev/null || ! command -v g++ >/dev/null; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    log "installing Debian's cmake and g++"
    apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq cmake g++ >/dev/null
  else
    log "cmake and g++ are needed to build the interface packages (apt-get install cmake g++)"
    exit 1
  fi
fi

# builds and installs one interface package into the venv prefix unless already done
build_pkg() {
  local src=$1 name
  name=$(sed -n 's:.*<name>\(.*\)</name>.*:\1:p' "$src/package.xml" | head -1)
  local want
  want=$(digest "$req" "$root"/msgs/cmake/*.cmake $(find "$src" -type f \( -name '*.msg' -o -name '*.srv' -o -name '*.action' \
    -o -name package.xml -o -name CMakeLists.txt -o -name '*.cmake' \) | sort))
  if [ "$(cat "$build/$name.stamp" 2>/dev/null)" = "$want" ] \
    && [ -d "$venv/share/$name" ]; then
    return
  fi
  log "building $name ($src) into $venv"
  local t0=$SECONDS
  rm -rf "$build/$name"
  (
    export AMENT_PREFIX_PATH=$venv CMAKE_PREFIX_PATH=$venv PATH=$venv/bin:$PATH
    cmake -S "$src" -B "$build/$name" -DCMAKE_INSTALL_PREFIX="$venv" -DCMAKE_BUILD_TYPE=Release \
      -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF >"$build/$name.log" 2>&1 \
      && cmake --build "$build/$name" -j"${DEMETER_ROS2_JOBS:-2}" >>"$build/$name.log" 2>&1 \
      && cmake --install "$build/$name" >>"$build/$name.log" 2>&1
  ) || { tail -40 "$build/$name.log" >&2; log "building $name failed (log: $build/$name.log)"; exit 1; }
  echo "$want" > "$build/$name.stamp"
  log "$name built in $((SECONDS - t0)) s"
}

build_pkg "$root/msgs"
for p in "$root"/ros/interfaces/*/; do
  [ -f "$p/package.xml" ] && build_pkg "${p%/}"
done
echo "$venv/bin/python"

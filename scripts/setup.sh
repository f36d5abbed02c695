#!/usr/bin/env bash
# Create (or refresh) the project-local virtual environment .venv with the pinned dependencies
# and the package installed in editable mode. Safe to run again; quiet when nothing changed.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}

pip_quiet() {  # pip, without this machine's harmless "Location ... is ignored" warnings; fails if pip fails
  local out rc=0
  out=$(.venv/bin/python -m pip --disable-pip-version-check "$@" 2>&1) || rc=$?
  printf '%s\n' "$out" | grep -v "is ignored: it is neither" | grep -v '^$' || true
  return $rc
}

if [ ! -x .venv/bin/python ]; then
  echo "setting up .venv (first run takes a minute)..." >&2
  "$PY" -m venv .venv
fi
stamp=.venv/.requirements.sha
want=$(cat requirements.txt setup.py setup.cfg | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  pip_quiet install --quiet -r requirements.txt
  # --use-pep517: an editable wheel, whose console scripts go to .venv/bin (a legacy `setup.py develop`
  # would follow setup.cfg's [develop] script_dir, meant for colcon, to .venv/lib/mav_replan_ros)
  pip_quiet install --quiet --no-deps --no-build-isolation --use-pep517 -e .
  echo "$want" > "$stamp"
fi

# The ROS interfaces, built with plain cmake into the venv prefix: msg_defs/mav_replan_msgs, and
# msg_defs/tf2_msgs (ROS 2 Jazzy's tf2_msgs, which the PyPI wheels do not provide; the simulator
# publishes /tf with it).
msg_stamp=.venv/.msgs.sha
msg_want=$(cat $(find msg_defs -type f \( -name CMakeLists.txt -o -name package.xml -o -name '*.msg' -o -name '*.srv' -o -name '*.action' \) | sort) "$stamp" | sha256sum | cut -d' ' -f1)
if [ ! -f "$msg_stamp" ] || [ "$(cat "$msg_stamp")" != "$msg_want" ]; then
  command -v g++ >/dev/null || { echo "setup: g++ is required to build the ROS interfaces (apt-get install g++)" >&2; exit 1; }
  echo "building ROS interfaces (about a minute)..." >&2
  venv=$(cd .venv && pwd)
  for pkg in tf2_msgs mav_replan_msgs; do
    build=$(mktemp -d)
    log="$build/build.log"
    if ! (PATH="$venv/bin:$PATH" VIRTUAL_ENV="$venv" cmake -S "msg_defs/$pkg" -B "$build" -DCMAKE_INSTALL_PREFIX="$venv" \
            -DCMAKE_PREFIX_PATH="$venv" -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF \
          && PATH="$venv/bin:$PATH" cmake --build "$build" -j2 && cmake --install "$build") >"$log" 2>&1; then
      tail -30 "$log" >&2
      echo "setup: building the ROS interfaces ($pkg) failed (log above)" >&2
      exit 1
    fi
    rm -rf "$build"
  done
  echo "$msg_want" > "$msg_stamp"
fi

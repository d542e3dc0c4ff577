#!/usr/bin/env bash
# Install the Debian/Ubuntu packages that hybridreg builds and is tested against, if any is
# missing.
# Called by `make setup` on every run, so the "all there" path must stay fast: dpkg-query and
# one python3 start, no network.
#
#   tools/bootstrap.sh [--lint | --fuzz] [VENV_DIR]
#
# --lint also installs clang-format (for `make lint` only; building and testing do not need it).
# --fuzz also installs clang (libFuzzer, for `make fuzz` only; building and testing use gcc).
# PYTHON (default python3) is the interpreter the virtual environment will be made from.
# When VENV_DIR already holds a venv, `python3 -m venv` support is not checked again.
set -euo pipefail

PYTHON="${PYTHON:-python3}"
lint=0
fuzz=0
if [[ "${1:-}" == --lint ]]; then
  lint=1
  shift
elif [[ "${1:-}" == --fuzz ]]; then
  fuzz=1
  shift
fi
VENV_DIR="${1:-}"

if ! command -v dpkg-query >/dev/null 2>&1; then
  echo "bootstrap: not a Debian/Ubuntu system; install Ceres (>= 2.1), Eigen 3, a C++17" \
       "compiler and Python headers yourself." >&2
  exit 0
fi

missing=()

installed() {
  # `dpkg -s` also succeeds for a removed package whose config files remain; "ii" does not.
  [[ "$(dpkg-query -W -f='${db:Status-Abbrev}' "$1" 2>/dev/null)" == ii* ]]
}

# chromium: the tests open the HTML reports in a real (headless) browser. ccache: CMake uses it
# when present, so a rebuild of unchanged C++ (make clean, make wheel) is a cache hit.
for pkg in libceres-dev libeigen3-dev chromium ccache; do
  installed "$pkg" || missing+=("$pkg")
done
# Debian's, so that every developer formats with the same version.
if ((lint)) && ! installed clang-format; then
  missing+=(clang-format)
fi
if ((fuzz)) && ! installed clang; then
  missing+=(clang)
fi

if ! command -v c++ >/dev/null 2>&1 && ! command -v g++ >/dev/null 2>&1; then
  missing+=(build-essential)
fi

python_problem=""
if ! command -v "$PYTHON" >/dev/null 2>&1; then
  missing+=(python3 python3-venv python3-dev)
else
  # Prints "venv" if `python -m venv` cannot bootstrap pip (Debian keeps ensurepip in
  # python3-venv), "dev" if Python.h is missing, and "system" if this is Debian's own python
  # (only then do apt packages fix it; a pyenv/conda python needs its own headers).
  check_venv=1
  [[ -n "$VENV_DIR" && -x "$VENV_DIR/bin/python" ]] && check_venv=0
  python_state="$("$PYTHON" - "$check_venv" <<'EOF'
import os, sys, sysconfig
out = []
if sys.argv[1] == "1":
    try:
        import ensurepip  # noqa: F401
    except ImportError:
        out.append("venv")
if not os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h")):
    out.append("dev")
if sys.base_prefix == "/usr":
    out.append("system")
print(" ".join(out))
EOF
)"
  want=()   # the Debian packages that fix it
  lacks=()  # what is missing, in words
  is_system=0
  for word in $python_state; do
    case "$word" in
      venv) want+=(python3-venv) lacks+=("ensurepip (needed by python -m venv)") ;;
      dev) want+=(python3-dev) lacks+=("the C headers (Python.h)") ;;
      system) is_system=1 ;;
    esac
  done
  if ((${#want[@]})); then
    if ((is_system)); then
      missing+=("${want[@]}")
    else
      python_problem="$(command -v "$PYTHON") is not Debian's python and lacks"
      python_problem+=" $(printf '%s and ' "${lacks[@]}" | sed 's/ and $//'); fix that"
      python_problem+=" installation, or run make with PYTHON=/usr/bin/python3."
    fi
  fi
fi

if [[ -n "$python_problem" ]]; then
  echo "bootstrap: $python_problem" >&2
  exit 1
fi

((${#missing[@]})) || exit 0

if [[ "$(id -u)" -eq 0 ]]; then
  echo "bootstrap: installing ${missing[*]}"
  # Lock::Timeout waits for another apt/dpkg (e.g. unattended-upgrades on a fresh machine)
  # instead of failing at once.
  apt-get -o DPkg::Lock::Timeout=600 update
  DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=600 install -y "${missing[@]}"
else
  {
    echo "bootstrap: hybridreg needs system packages that are not installed: ${missing[*]}"
    echo "Install them, then run make again:"
    echo
    echo "    sudo apt-get update && sudo apt-get install -y ${missing[*]}"
    echo
  } >&2
  exit 1
fi

#!/usr/bin/env bash
# Installs ringseg and everything it needs on a fresh Debian machine with Python 3.11, into the Python
# that runs it (where that Python refuses pip, as Debian's own does by PEP 668, activate a virtual
# environment first: README).
#   bash install.sh            system libraries (libusb for open3d), then the project with its test extras
#   bash install.sh --browser  also Debian's chromium + chromedriver (the viewer's browser tests)
# Needs root (or sudo) for apt-get; skips apt-get when every package is already there.
set -euo pipefail
cd "$(dirname "$0")"
export DEBIAN_FRONTEND=noninteractive PIP_DISABLE_PIP_VERSION_CHECK=1

packages=(libusb-1.0-0 libgl1 libegl1 libgomp1)
if [[ "${1:-}" == "--browser" ]]; then
    packages+=(chromium chromium-driver)
fi

missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
    if command -v apt-get >/dev/null 2>&1; then
        SUDO=""
        [[ $(id -u) -ne 0 ]] && SUDO="sudo"
        echo "install.sh: installing Debian packages: ${missing[*]}"
        $SUDO apt-get update -q
        $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
    else
        echo "install.sh: please install the system packages ${missing[*]} (no apt-get here)" >&2
    fi
fi

python3 -m pip install -q --root-user-action=ignore ".[test]"
# Check what was installed, not the source tree: import from another folder, find the packaged URDF.
(cd / && python3 -c 'import ringseg, twin.robot, pathlib; assert pathlib.Path(twin.robot.PSM_URDF).is_file(); print(f"install.sh: ringseg {ringseg.__version__} installed")')

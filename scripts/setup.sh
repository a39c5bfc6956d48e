#!/usr/bin/env bash
# Install what a fresh Debian/Ubuntu machine lacks for rlops; does nothing when all is there.
#   - a Vulkan driver SAPIEN accepts on CPU-only machines (Mesa lavapipe >= 24.3;
#     Debian 12 ships 22.3, so it comes from bookworm-backports there)
#   - a virtual environment .venv with the project and its dev extras
set -euo pipefail
cd "$(dirname "$0")/.."

MIN_MESA=24.3
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"

mesa_version() { dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null | sed -E 's/^[0-9]+://; s/[^0-9.].*//'; }
mesa_ok() {
    local v; v=$(mesa_version)
    [ -n "$v" ] && [ "$(printf '%s\n%s\n' "$MIN_MESA" "$v" | sort -V | head -1)" = "$MIN_MESA" ] \
        && dpkg-query -W libvulkan1 >/dev/null 2>&1
}

if command -v dpkg-query >/dev/null && ! mesa_ok; then
    echo "[setup] installing Mesa Vulkan (lavapipe >= $MIN_MESA) for SAPIEN"
    . /etc/os-release
    target=()
    if [ "${ID:-}" = debian ] && [ "${VERSION_CODENAME:-}" = bookworm ]; then
        echo "deb http://deb.debian.org/debian bookworm-backports main" \
            | $SUDO tee /etc/apt/sources.list.d/bookworm-backports.list >/dev/null
        target=(-t bookworm-backports)
    fi
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
        "${target[@]}" mesa-vulkan-drivers libvulkan1 libegl1 libgl1 >/dev/null
    mesa_ok || { echo "[setup] Mesa $(mesa_version) is older than $MIN_MESA: SAPIEN will not start" >&2; exit 1; }
fi

PY=${PYTHON:-python3}
stamp=.venv/.rlops-installed
want=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    echo "[setup] installing Python packages into .venv (torch is large: a few minutes)"
    [ -x .venv/bin/python ] || "$PY" -m venv .venv
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q -e ".[dev]"
    # the library is rlops/ alone; the checkout's envs/ and trainers/ are importable in this venv
    echo "$PWD" > "$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/rlops-checkout.pth"
    echo "$want" > "$stamp"
fi

#!/usr/bin/env bash
# Installs every build and test dependency of MeldRT from Debian 12 (bookworm) packages.
# Idempotent: safe to run again; it only installs what is missing.
set -euo pipefail

if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi

if ! command -v apt-get >/dev/null 2>&1; then
  echo "setup.sh: this script needs a Debian 12 system (apt-get not found)." >&2
  echo "On other systems install the packages listed in vcpkg.json with your package manager." >&2
  exit 1
fi

# Mesa 25 (lavapipe with ray tracing) and Catch2 3 come from bookworm-backports.
BACKPORTS=/etc/apt/sources.list.d/meldrt-bookworm-backports.list
if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
  echo "deb http://deb.debian.org/debian bookworm-backports main" | $SUDO tee "$BACKPORTS" >/dev/null
fi

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libvulkan-dev vulkan-validationlayers vulkan-tools glslang-tools spirv-tools
  libglfw3-dev libglm-dev libtinygltf-dev nlohmann-json3-dev
  libopenvdb-dev libboost-iostreams-dev libtbb-dev
  libopenexr-dev openexr openimageio-tools libpng-dev
  libimgui-dev xvfb xauth
  assimp-testmodels assimp-utils gnuplot-nox
  clang libclang-rt-14-dev libstb-dev
)
BACKPORT_PACKAGES=(mesa-vulkan-drivers catch2)

missing=()
for p in "${PACKAGES[@]}" "${BACKPORT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# An old Mesa from plain bookworm (22.3) has no ray tracing in lavapipe: upgrade it.
mesa_ver=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
case "$mesa_ver" in 22.*|"") missing+=(mesa-vulkan-drivers) ;; esac

if [ ${#missing[@]} -gt 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -q --no-install-recommends "${PACKAGES[@]}"
  $SUDO apt-get install -y -q --no-install-recommends -t bookworm-backports "${BACKPORT_PACKAGES[@]}"
fi
echo "setup.sh: dependencies present (mesa-vulkan-drivers $(dpkg-query -W -f='${Version}' mesa-vulkan-drivers))"

# Shared by scripts/windows/*: the cross toolchain, the dependency list and where the built
# dependencies live. Sourced, not run.
MOTUS_WIN_HOST=x86_64-w64-mingw32
MOTUS_WIN_CC=$MOTUS_WIN_HOST-gcc-posix    # the posix thread model: std::thread, std::mutex
MOTUS_WIN_CXX=$MOTUS_WIN_HOST-g++-posix
MOTUS_WIN_TOOLCHAIN=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/toolchain-mingw64.cmake
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo

# Debian packages the cross build and its tests need (installed by scripts/windows/packages).
MOTUS_WIN_PKGS=(g++-mingw-w64-x86-64-posix gcc-mingw-w64-x86-64-posix binutils-mingw-w64-x86-64
  mingw-w64-x86-64-dev dpkg-dev cmake ninja-build make zip wine64
  nlohmann-json3-dev libcli11-dev libspdlog-dev libfmt-dev libglm-dev libeigen3-dev libstb-dev libtinygltf-dev)

# Debian source packages, in build order (scripts/windows/deps has one build_<name> each).
MOTUS_WIN_DEPS=(zlib libsamplerate libsndfile fftw3 portaudio19 glfw3 hidapi openblas ceres-solver)

# The cache is keyed by the compiler: a new MinGW GCC rebuilds everything.
motus_win_gcc_version() { $MOTUS_WIN_CC -dumpfullversion 2>/dev/null || echo none; }
# MOTUS_WIN_CACHE set by the caller wins (a cold build into an empty folder, for timing).
MOTUS_WIN_CACHE_GIVEN=${MOTUS_WIN_CACHE_GIVEN:-${MOTUS_WIN_CACHE:-}}
motus_win_cache() { echo "${MOTUS_WIN_CACHE_GIVEN:-${XDG_CACHE_HOME:-$HOME/.cache}/motus/windows-x64-gcc$(motus_win_gcc_version)}"; }
MOTUS_WIN_CACHE=$(motus_win_cache)
dep_prefix() { echo "$MOTUS_WIN_CACHE/$1-${2//[:~]/_}"; }
# The source versions the configured suites list, highest first. The highest is not always
# fetchable: a mirror may list a security update whose files it does not hold (seen for zlib's
# deb12u1 on bookworm-security), so scripts/windows/deps falls back to the next.
src_versions() { apt-cache showsrc "$1" 2>/dev/null | awk '/^Version:/{print $2}' | sort -Vu -r; }

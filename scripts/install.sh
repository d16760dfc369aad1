#!/usr/bin/env bash
# Installs the C/C++ development files of the ancf-shell library under PREFIX:
#
#   PREFIX/include/ancf_shell.h, ancf_shell_fmi2_types.h, ancf_shell_fmi3_types.h
#                                              the FMI 2.0 and 3.0 prototypes and types
#   PREFIX/lib/libancf_shell.so                             the library (release build)
#   PREFIX/lib/cmake/ancf_shell/ancf_shellConfig.cmake      find_package(ancf_shell): the
#                                                           imported target ancf_shell::ancf_shell
#   PREFIX/lib/cmake/ancf_shell/ancf_shellConfigVersion.cmake
#   PREFIX/lib/pkgconfig/ancf_shell.pc                      pkg-config --cflags --libs ancf_shell
#
#   scripts/install.sh PREFIX
#
# Builds the release library first (cargo build --release -p ancf-shell --lib; CARGO_TARGET_DIR
# is honoured), unless ANCF_SHELL_LIB names an already built libancf_shell.so. The CMake and
# pkg-config files locate the installation relative to themselves, so PREFIX may be moved.
set -euo pipefail
if [ $# -ne 1 ]; then
  echo "usage: scripts/install.sh PREFIX" >&2
  exit 2
fi
root="$(cd "$(dirname "$0")/.." && pwd)"
mkdir -p "$1"
prefix="$(cd "$1" && pwd)"
version="$(sed -n 's/^version = "\(.*\)"$/\1/p' "$root/Cargo.toml" | head -n 1)"

# The library: the given build, or a fresh release build.
library() {
  if [ -n "${ANCF_SHELL_LIB:-}" ]; then
    echo "$ANCF_SHELL_LIB"
    return
  fi
  if ! command -v cargo >/dev/null 2>&1 && [ -f "$HOME/.cargo/env" ]; then
    # shellcheck disable=SC1091
    . "$HOME/.cargo/env"
  fi
  (cd "$root" && cargo build --release -p ancf-shell --lib >&2)
  echo "${CARGO_TARGET_DIR:-$root/target}/release/libancf_shell.so"
}

# find_package(ancf_shell): one imported target.
cmake_config() {
  cat <<'EOF'
# CMake package configuration of the ancf-shell library (written by scripts/install.sh).
#
#   find_package(ancf_shell REQUIRED)
#   target_link_libraries(app PRIVATE ancf_shell::ancf_shell)
#
# The target carries the include directory (ancf_shell.h and its two types headers) and the
# shared library libancf_shell.so, which exports the FMI 2.0 Co-Simulation functions.
get_filename_component(_ancf_shell_prefix "${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)
if(NOT TARGET ancf_shell::ancf_shell)
  add_library(ancf_shell::ancf_shell SHARED IMPORTED)
  set_target_properties(ancf_shell::ancf_shell PROPERTIES
    IMPORTED_LOCATION "${_ancf_shell_prefix}/lib/libancf_shell.so"
    IMPORTED_NO_SONAME TRUE
    INTERFACE_INCLUDE_DIRECTORIES "${_ancf_shell_prefix}/include")
endif()
set(ancf_shell_INCLUDE_DIRS "${_ancf_shell_prefix}/include")
set(ancf_shell_LIBRARIES ancf_shell::ancf_shell)
unset(_ancf_shell_prefix)
EOF
}

# find_package(ancf_shell X.Y): at least X.Y, of the same series (0.x: the same minor version;
# later: the same major version); any version when none is asked for.
cmake_version() {
  echo "# Version of the installed ancf-shell library (written by scripts/install.sh)."
  echo "set(PACKAGE_VERSION \"$version\")"
  cat <<'EOF'
if(PACKAGE_VERSION MATCHES "^0\\.")
  string(REGEX MATCH "^[0-9]+\\.[0-9]+" _ancf_shell_series "${PACKAGE_VERSION}")
  set(_ancf_shell_wanted "${PACKAGE_FIND_VERSION_MAJOR}.${PACKAGE_FIND_VERSION_MINOR}")
else()
  string(REGEX MATCH "^[0-9]+" _ancf_shell_series "${PACKAGE_VERSION}")
  set(_ancf_shell_wanted "${PACKAGE_FIND_VERSION_MAJOR}")
endif()
if("${PACKAGE_FIND_VERSION}" STREQUAL "")
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
elseif(PACKAGE_VERSION VERSION_LESS PACKAGE_FIND_VERSION
       OR NOT _ancf_shell_series VERSION_EQUAL _ancf_shell_wanted)
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
else()
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
  if(PACKAGE_VERSION VERSION_EQUAL PACKAGE_FIND_VERSION)
    set(PACKAGE_VERSION_EXACT TRUE)
  endif()
endif()
unset(_ancf_shell_series)
unset(_ancf_shell_wanted)
EOF
}

# pkg-config: paths relative to the .pc file.
pkg_config() {
  cat <<EOF
prefix=\${pcfiledir}/../..
libdir=\${prefix}/lib
includedir=\${prefix}/include

Name: ancf_shell
Description: Nonlinear ANCF shell finite-element solver, FMI 2.0 Co-Simulation API
Version: $version
Libs: -L\${libdir} -lancf_shell
Cflags: -I\${includedir}
EOF
}

lib="$(library)"
install -d "$prefix/include" "$prefix/lib/cmake/ancf_shell" "$prefix/lib/pkgconfig"
install -m 644 "$root/include/ancf_shell.h" "$root/include/ancf_shell_fmi2_types.h" \
  "$root/include/ancf_shell_fmi3_types.h" "$prefix/include/"
install -m 755 "$lib" "$prefix/lib/libancf_shell.so"
cmake_config >"$prefix/lib/cmake/ancf_shell/ancf_shellConfig.cmake"
cmake_version >"$prefix/lib/cmake/ancf_shell/ancf_shellConfigVersion.cmake"
pkg_config >"$prefix/lib/pkgconfig/ancf_shell.pc"
echo "installed ancf-shell $version into $prefix"

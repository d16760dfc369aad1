# A C++17 program that steps an ancf-shell FMU through the FMI 2.0 API of the installed
# library (scripts/install.sh PREFIX):
#
#   cmake -S examples/cpp -B build -DCMAKE_PREFIX_PATH=PREFIX
#   cmake --build build
#   build/ancf_shell_example UNPACKED_FMU_DIR [STEPS]
cmake_minimum_required(VERSION 3.14)
project(ancf_shell_example LANGUAGES CXX)

find_package(ancf_shell 0.1 REQUIRED)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

add_executable(ancf_shell_example main.cpp)
target_link_libraries(ancf_shell_example PRIVATE ancf_shell::ancf_shell)

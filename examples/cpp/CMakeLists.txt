# A C++ program using the installed hybridreg core:
#   cmake -S examples/cpp -B build/example -DCMAKE_PREFIX_PATH=<hybridreg's install prefix>
#   cmake --build build/example && build/example/register_simulated
cmake_minimum_required(VERSION 3.18)
project(hybridreg_example LANGUAGES CXX)

find_package(hybridreg 0.1 REQUIRED)

add_executable(register_simulated main.cpp)
target_link_libraries(register_simulated PRIVATE hybridreg::core)
target_compile_features(register_simulated PRIVATE cxx_std_17)

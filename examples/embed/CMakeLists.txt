# A program that links slung as a library: configure it with
#   cmake -S examples/embed -B build/embed -DCMAKE_PREFIX_PATH=<slung's install prefix>
cmake_minimum_required(VERSION 3.20)
project(slung_embed LANGUAGES CXX)

find_package(slung 0.2 REQUIRED)
add_executable(embed main.cpp)
target_link_libraries(embed PRIVATE slung::core)

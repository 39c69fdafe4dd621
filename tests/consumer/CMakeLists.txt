# A project outside jampack that uses the installed library (tests/scripts/install_consumer.sh):
#   cmake -S tests/consumer -B B -DCMAKE_PREFIX_PATH=PREFIX && cmake --build B && B/consumer
cmake_minimum_required(VERSION 3.18)
project(jampack_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(jampack 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE jampack::jampack)

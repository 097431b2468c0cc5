# The BehaviorTree.CPP side of benchmarks/tick_vs_btcpp.py: one executable that ticks
# the priority encoding of a synthetic task on percept sets read from a file.
# Configured and built by tick_vs_btcpp.py in a temporary directory:
#   cmake -S benchmarks/btcpp -B BUILD -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=PREFIX
cmake_minimum_required(VERSION 3.16)
project(btcpp_tick CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Threads REQUIRED)  # the static library's config does not look for it
find_package(behaviortree_cpp REQUIRED)  # 4.x: the headers are behaviortree_cpp/, not _v3
add_executable(btcpp_tick btcpp_tick.cpp)
target_link_libraries(btcpp_tick PRIVATE BT::behaviortree_cpp)

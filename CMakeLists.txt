# cdray: the top level only sets up the project and adds cpp/ (see cpp/CMakeLists.txt).
cmake_minimum_required(VERSION 3.15...3.31)
project(cdray LANGUAGES CXX)

add_subdirectory(cpp)

cmake_minimum_required(VERSION 3.22)
project(ibr VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the renderer and the benchmarks are meaningless in Debug.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(IBR_BUILD_TESTS "Build the GoogleTest suites" ON)
option(IBR_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
set(IBR_SANITIZE "" CACHE STRING "Sanitizer to build with: address, thread, undefined or empty")
option(IBR_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; `make fuzz`)" OFF)

# Warnings apply to our targets only (not to generated protobuf code, see proto/).
add_library(ibr_warnings INTERFACE)
target_compile_options(ibr_warnings INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${IBR_WERROR}>:-Werror>)

# The fuzz build: every library with libFuzzer's coverage instrumentation,
# ASan and UBSan (a finding of UBSan aborts, so that libFuzzer keeps it).
if(IBR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "IBR_FUZZ needs clang (CXX=clang++): libFuzzer is clang's")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(IBR_SANITIZE)
  add_compile_options(-fsanitize=${IBR_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${IBR_SANITIZE})
endif()

# Every find_package of the project lives here, so a missing dependency fails in one place.
find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(absl CONFIG REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
find_package(glog CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(OpenMP REQUIRED)
find_package(benchmark CONFIG REQUIRED)
# The viewer's window: GLFW, OpenGL (fixed function, 2.1) and Dear ImGui, whose
# Debian package is a static library with its GLFW and OpenGL 2 backends and
# no CMake config; it uses the system's stb.
find_package(glfw3 3.3 CONFIG REQUIRED)
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL REQUIRED)
find_path(IMGUI_INCLUDE_DIR imgui.h PATH_SUFFIXES imgui REQUIRED)
find_library(IMGUI_LIBRARY imgui REQUIRED)
find_library(STB_LIBRARY stb REQUIRED)
add_library(imgui::imgui STATIC IMPORTED)
set_target_properties(imgui::imgui PROPERTIES
  IMPORTED_LOCATION ${IMGUI_LIBRARY}
  INTERFACE_INCLUDE_DIRECTORIES ${IMGUI_INCLUDE_DIR}
  INTERFACE_LINK_LIBRARIES "${STB_LIBRARY};glfw;OpenGL::GL")
# The tracker's Redis store (Debian's libhiredis-dev ships no imported target).
find_path(HIREDIS_INCLUDE_DIR hiredis/hiredis.h REQUIRED)
find_library(HIREDIS_LIBRARY hiredis REQUIRED)
add_library(hiredis::hiredis UNKNOWN IMPORTED)
set_target_properties(hiredis::hiredis PROPERTIES
  IMPORTED_LOCATION ${HIREDIS_LIBRARY}
  INTERFACE_INCLUDE_DIRECTORIES ${HIREDIS_INCLUDE_DIR})
if(IBR_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
endif()

# Layer order, dependencies pointing down only (docs/architecture.md):
# common -> proto -> scene -> scene/io -> render -> buffer -> tracker -> peer
# -> viewer -> bench -> tools.
add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(scene)
add_subdirectory(render)
add_subdirectory(buffer)
add_subdirectory(tracker)
add_subdirectory(peer)
add_subdirectory(viewer)
add_subdirectory(bench)
add_subdirectory(tools)

if(IBR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(IBR_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

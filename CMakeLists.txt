cmake_minimum_required(VERSION 3.25)
project(shufa VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
add_compile_options(-Wall -Wextra -Wpedantic)
# CI builds with warnings as errors (tools/test.sh), GCC and Clang alike.
option(SHUFA_WERROR "Treat compiler warnings as errors" OFF)
if(SHUFA_WERROR)
  add_compile_options(-Werror)
endif()

# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer (docs/reliability.md,
# tools/test.sh): every target of the tree, gcc or clang. UB aborts instead of printing on.
option(SHUFA_SANITIZE "Build everything with -fsanitize=address,undefined" OFF)
# libFuzzer targets (fuzz/, tools/fuzz.sh); clang only. Implies SHUFA_SANITIZE and adds
# coverage instrumentation to every target so that the fuzzers see the engine's branches.
option(SHUFA_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang++)" OFF)
if(SHUFA_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SHUFA_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++), not "
                        "${CMAKE_CXX_COMPILER_ID}")
  endif()
  set(SHUFA_SANITIZE ON)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(SHUFA_SANITIZE)
  set(SHUFA_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
                            -fno-omit-frame-pointer)
  add_compile_options(${SHUFA_SANITIZER_FLAGS})
  add_link_options(${SHUFA_SANITIZER_FLAGS})
endif()

# imgcodecs only for the tests, which check engine/codec against it: in a program its 139
# shared libraries (GDAL, GDCM) cost about 0.1 s of every start.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc ml imgcodecs)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(TIFF REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(WEBP REQUIRED IMPORTED_TARGET libwebp)
find_package(nlohmann_json 3 REQUIRED)
find_package(Freetype REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# libsvm ships no CMake or pkg-config file in Debian 12.
find_path(LIBSVM_INCLUDE_DIR libsvm/svm.h REQUIRED)
find_library(LIBSVM_LIBRARY svm REQUIRED)

# Ground truth lives in node_modules (npm ci, see tools/install-deps.sh).
set(SHUFA_NODE_MODULES "${CMAKE_SOURCE_DIR}/node_modules" CACHE PATH "npm packages with the ground-truth data")
set(SHUFA_KAI_FONT "/usr/share/fonts/truetype/arphic-gkai00mp/gkai00mp.ttf" CACHE FILEPATH "AR PL KaitiM GB font")

add_subdirectory(engine)
add_subdirectory(tools)
add_subdirectory(server)
add_subdirectory(bench)
if(SHUFA_FUZZ)
  add_subdirectory(fuzz)
endif()

# An installed tree: the programs in bin/, what they read in share/shufa/ (core/resources.hpp
# finds it from bin/../share/shufa or the prefix). The corpus tools also need node_modules/
# there, or $SHUFA_NODE_MODULES.
include(GNUInstallDirs)
install(TARGETS shufa-server shufa shufa-armsim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY web DESTINATION ${CMAKE_INSTALL_DATADIR}/shufa)
install(DIRECTORY assets/arms assets/models assets/styles assets/samples
        DESTINATION ${CMAKE_INSTALL_DATADIR}/shufa/assets)
install(FILES ${CMAKE_BINARY_DIR}/data/stroke-classifier.model
              ${CMAKE_BINARY_DIR}/data/stroke-classifier.bin ${CMAKE_BINARY_DIR}/data/stroke-order.bin
              ${CMAKE_BINARY_DIR}/data/stroke-classifier.json
              ${CMAKE_BINARY_DIR}/data/stroke-dataset.json ${CMAKE_BINARY_DIR}/data/stroke-types.tsv
        DESTINATION ${CMAKE_INSTALL_DATADIR}/shufa/data)

enable_testing()
add_subdirectory(tests)

# Tests mirror engine/ folders; tests/cli runs the real shufa binary.
file(GLOB_RECURSE SHUFA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(shufa_tests ${SHUFA_TEST_SOURCES})
target_include_directories(shufa_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# OpenCV's imgcodecs and libjpeg: the oracles tests/codec checks engine/codec against.
target_link_libraries(shufa_tests PRIVATE shufa_engine shufa_eval shufa_armsim shufa_server_core
                                          opencv_imgcodecs PNG::PNG JPEG::JPEG GTest::gtest
                                          GTest::gtest_main)
target_compile_definitions(shufa_tests PRIVATE
  SHUFA_BINARY="$<TARGET_FILE:shufa>"
  SHUFA_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  SHUFA_ARMSIM_BINARY="$<TARGET_FILE:shufa-armsim>"
  SHUFA_SERVER_BINARY="$<TARGET_FILE:shufa-server>")
add_dependencies(shufa_tests shufa shufa_default_classifier)
add_dependencies(shufa_tests shufa-armsim shufa-server)
include(GoogleTest)
# Instrumented builds run several times slower: their tests get longer limits (a per-test
# TIMEOUT overrides ctest --timeout).
if(SHUFA_SANITIZE OR SHUFA_FUZZ)
  set(SHUFA_TEST_TIMEOUT_S 900)
  set(SHUFA_SCRIPT_TIMEOUT_S 720)
else()
  set(SHUFA_TEST_TIMEOUT_S 300)
  set(SHUFA_SCRIPT_TIMEOUT_S 240)
endif()
gtest_discover_tests(shufa_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${SHUFA_TEST_TIMEOUT_S})

# The web UI in a real browser (Debian's chromium via playwright-core from npm; tests/web).
add_test(NAME WebUi COMMAND node ${CMAKE_SOURCE_DIR}/tests/web/ui_test.mjs
         WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(WebUi PROPERTIES TIMEOUT ${SHUFA_SCRIPT_TIMEOUT_S}
                     ENVIRONMENT "SHUFA_SERVER=$<TARGET_FILE:shufa-server>")

# Every example of docs/api.md, run against a real server (tests/docs).
add_test(NAME ApiDocExamples
         COMMAND bash ${CMAKE_SOURCE_DIR}/tests/docs/api_examples.sh $<TARGET_FILE:shufa-server>
                 ${CMAKE_BINARY_DIR}
         WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(ApiDocExamples PROPERTIES TIMEOUT ${SHUFA_SCRIPT_TIMEOUT_S})

add_test(NAME EngineModuleIncludes
         COMMAND ${CMAKE_COMMAND} -DENGINE_DIR=${CMAKE_SOURCE_DIR}/engine
                 -DSERVER_DIR=${CMAKE_SOURCE_DIR}/server -DGRAPH=${CMAKE_BINARY_DIR}/engine-modules.txt
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/engine_modules.cmake)

add_test(NAME NoSourcePathsCompiledIn
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/no_source_paths.sh ${CMAKE_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR} $<TARGET_FILE:shufa-server> $<TARGET_FILE:shufa>
                 $<TARGET_FILE:shufa-armsim>)

# Committed models match their recorded checksums (assets/models/README.md).
add_test(NAME ModelChecksums COMMAND sha256sum --check --strict assets/models/SHA256SUMS
         WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})

# libFuzzer targets (docs/reliability.md, tools/fuzz.sh). Every target of the tree is built
# with -fsanitize=fuzzer-no-link,address,undefined (root CMakeLists.txt, SHUFA_FUZZ); these
# link libFuzzer's main. Seed corpora: fuzz/corpus/<target>/.
function(shufa_fuzzer name)
  add_executable(${name} ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/server)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  add_dependencies(shufa_fuzzers ${name})
endfunction()
add_custom_target(shufa_fuzzers)

# (a) what an upload goes through: decodeImage, decomposePage, stroke order, features,
# overlay and result.json.
shufa_fuzzer(fuzz_decompose decompose_fuzzer.cpp)
target_link_libraries(fuzz_decompose PRIVATE shufa_engine)

# (b) every gesture file reader, then the skeleton-to-stroke steps.
shufa_fuzzer(fuzz_gesture gesture_fuzzer.cpp)
target_link_libraries(fuzz_gesture PRIVATE shufa_engine)

# (c) controller output: line splitting, responses, status reports, $I answers.
shufa_fuzzer(fuzz_responses responses_fuzzer.cpp)
target_link_libraries(fuzz_responses PRIVATE shufa_engine)

# (d) JSON request bodies: parseUserJson, parseBody, the field readers, job requests, data
# set imports (JSON and libsvm text).
shufa_fuzzer(fuzz_api_json api_json_fuzzer.cpp)
target_link_libraries(fuzz_api_json PRIVATE shufa_server_core)

# (e) the image decoders of engine/codec alone (PNG, JPEG, BMP, TIFF, WebP).
shufa_fuzzer(fuzz_codec codec_fuzzer.cpp)
target_link_libraries(fuzz_codec PRIVATE shufa_engine)

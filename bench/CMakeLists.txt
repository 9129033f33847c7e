add_executable(shufa-tune-decompose tune_decompose.cpp)
target_link_libraries(shufa-tune-decompose PRIVATE shufa_engine)

# Robot control (issue 5): IK throughput, image to joint program, streaming overhead.
add_executable(shufa-bench-control bench_control.cpp)
target_link_libraries(shufa-bench-control PRIVATE shufa_engine shufa_armsim)

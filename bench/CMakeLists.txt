add_executable(shufa-tune-decompose tune_decompose.cpp)
target_link_libraries(shufa-tune-decompose PRIVATE shufa_engine shufa_eval)

# Robot control: IK throughput, image to joint program, streaming overhead.
add_executable(shufa-bench-control bench_control.cpp)
target_link_libraries(shufa-bench-control PRIVATE shufa_engine shufa_eval shufa_armsim)

# Ink fidelity: the paper view of what the robot writes against the input.
add_executable(shufa-bench-ink bench_ink.cpp)
target_link_libraries(shufa-bench-ink PRIVATE shufa_engine shufa_eval)

# The 3D preview: frames per second of the off-screen renderer, latency after a
# camera change.
add_executable(shufa-bench-render bench_render.cpp)
target_link_libraries(shufa-bench-render PRIVATE shufa_engine shufa_eval)

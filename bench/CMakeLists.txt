add_executable(shufa-tune-decompose tune_decompose.cpp)
target_link_libraries(shufa-tune-decompose PRIVATE shufa_engine)

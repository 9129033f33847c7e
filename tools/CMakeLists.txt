file(GLOB SHUFA_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shufa/*.cpp)
add_executable(shufa ${SHUFA_CLI_SOURCES})
target_link_libraries(shufa PRIVATE shufa_engine)

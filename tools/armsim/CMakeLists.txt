# shufa-armsim: the GRBL 1.1 controller simulator (docs/armsim.md). The library serves the
# tests and the server in-process; the executable is the default controller of the server.
add_library(shufa_armsim STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/gcode.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/controller.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/simulator.cpp)
# Users include "armsim/simulator.hpp".
target_include_directories(shufa_armsim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(shufa_armsim PUBLIC shufa_control PRIVATE Threads::Threads)

add_executable(shufa-armsim ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
target_link_libraries(shufa-armsim PRIVATE shufa_armsim)

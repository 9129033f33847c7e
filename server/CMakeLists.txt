# shufa-server (docs/api.md): storage (SQLite + files), the job runner and the routes, over
# the engine; the built-in arm simulator is the default controller.
find_package(SQLite3 REQUIRED)
# cpp-httplib 0.11 in Debian is a compiled library without a CMake package file.
find_path(HTTPLIB_INCLUDE_DIR httplib.h REQUIRED)
find_library(HTTPLIB_LIBRARY cpp-httplib REQUIRED)

file(GLOB SHUFA_STORAGE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/storage/*.cpp)
add_library(shufa_storage STATIC ${SHUFA_STORAGE_SOURCES})
target_include_directories(shufa_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(shufa_storage PUBLIC SQLite::SQLite3 Threads::Threads)

add_library(shufa_server_core STATIC app.cpp connection_threads.cpp http_util.cpp job_runner.cpp
                                     model_trainer.cpp
                                     routes_characters.cpp routes_controller.cpp routes_jobs.cpp
                                     routes_learn.cpp routes_render.cpp routes_styles.cpp
                                     render_worker.cpp requests.cpp)
target_include_directories(shufa_server_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(shufa_server_core SYSTEM PUBLIC ${HTTPLIB_INCLUDE_DIR})
target_link_libraries(shufa_server_core PUBLIC shufa_engine shufa_storage shufa_armsim
                                               ${HTTPLIB_LIBRARY})
target_compile_definitions(shufa_server_core PRIVATE
  SHUFA_VERSION="${PROJECT_VERSION}")

add_executable(shufa-server main.cpp)
target_link_libraries(shufa-server PRIVATE shufa_server_core)

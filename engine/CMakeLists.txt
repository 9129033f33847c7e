# One library, a folder per module (decompose, order, gesture, learn, style, control, corpus,
# eval, math, dispatch, machine, render).
file(GLOB SHUFA_ENGINE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/decompose/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/corpus/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/eval/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/order/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/gesture/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/learn/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/style/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/control/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/dispatch/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/machine/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/render/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/math/*.cpp)
add_library(shufa_engine STATIC ${SHUFA_ENGINE_SOURCES})
# The 3D preview (render/gl_*.cpp): EGL and OpenGL ES 3 through glvnd, Mesa's llvmpipe
# without a GPU (libegl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri).
find_path(EGL_INCLUDE_DIR EGL/egl.h REQUIRED)
find_path(GLES3_INCLUDE_DIR GLES3/gl3.h REQUIRED)
find_library(EGL_LIBRARY EGL REQUIRED)
find_library(GLES_LIBRARY GLESv2 REQUIRED)
target_include_directories(shufa_engine SYSTEM PRIVATE ${EGL_INCLUDE_DIR} ${GLES3_INCLUDE_DIR})
target_include_directories(shufa_engine PUBLIC ${CMAKE_SOURCE_DIR}/engine)
target_include_directories(shufa_engine SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_include_directories(shufa_engine SYSTEM PRIVATE ${LIBSVM_INCLUDE_DIR})
target_link_libraries(shufa_engine PUBLIC ${OpenCV_LIBS} nlohmann_json::nlohmann_json Eigen3::Eigen
                                      PRIVATE Freetype::Freetype Threads::Threads ${LIBSVM_LIBRARY}
                                              ${EGL_LIBRARY} ${GLES_LIBRARY})
target_compile_definitions(shufa_engine PRIVATE
  SHUFA_DEFAULT_NODE_MODULES="${SHUFA_NODE_MODULES}"
  SHUFA_DEFAULT_TYPES_TSV="${CMAKE_BINARY_DIR}/data/stroke-types.tsv"
  SHUFA_DEFAULT_FONT="${SHUFA_KAI_FONT}"
  SHUFA_DEFAULT_ORDER_MODEL="${CMAKE_SOURCE_DIR}/assets/models/stroke-order.yml.gz"
  SHUFA_DEFAULT_CLASSIFIER="${CMAKE_BINARY_DIR}/data/stroke-classifier.model"
  SHUFA_DEFAULT_STYLES_DIR="${CMAKE_SOURCE_DIR}/assets/styles"
  SHUFA_DEFAULT_ARM="${CMAKE_SOURCE_DIR}/assets/arms/paper-4dof.json")
add_dependencies(shufa_engine shufa_stroke_types)

# cnchar-order keeps its table inside minified JavaScript: node exports it as TSV.
add_custom_command(
  OUTPUT ${CMAKE_BINARY_DIR}/data/stroke-types.tsv
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/data
  COMMAND node ${CMAKE_SOURCE_DIR}/tools/export-stroke-types.js ${SHUFA_NODE_MODULES}
          ${CMAKE_BINARY_DIR}/data/stroke-types.tsv
  DEPENDS ${CMAKE_SOURCE_DIR}/tools/export-stroke-types.js ${CMAKE_SOURCE_DIR}/package-lock.json
  COMMENT "Exporting cnchar stroke type names")
add_custom_target(shufa_stroke_types DEPENDS ${CMAKE_BINARY_DIR}/data/stroke-types.tsv)

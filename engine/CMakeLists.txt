# A library per module, as OpenCV's modules: each links only the modules it uses (listed
# here, in the order data flows), and the EngineModuleIncludes test fails when a file of a
# module includes a module it does not list. shufa_engine is the runtime (what the server
# links); corpus and eval (ground truth, scoring, benchmarks, training data) are apart.
add_library(shufa_engine_base INTERFACE)
target_include_directories(shufa_engine_base INTERFACE ${CMAKE_SOURCE_DIR}/engine)
target_include_directories(shufa_engine_base SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(shufa_engine_base INTERFACE opencv_core opencv_imgproc opencv_ml
                                                  nlohmann_json::nlohmann_json
                                                  Eigen3::Eigen Threads::Threads)
set(SHUFA_MODULE_GRAPH "")
# PRIVATE names a module's internal headers (its steps, for its own files and tests): other
# modules may not include them, but for eval, which benchmarks and trains on the steps.
function(shufa_module name)
  cmake_parse_arguments(M "" "" "USES;PRIVATE" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  add_library(shufa_${name} STATIC ${sources})
  set(modules "")
  foreach(used IN LISTS M_USES)
    list(APPEND modules shufa_${used})
  endforeach()
  target_link_libraries(shufa_${name} PUBLIC shufa_engine_base ${modules})
  set(SHUFA_MODULE_GRAPH "${SHUFA_MODULE_GRAPH}${name}:${M_USES}:${M_PRIVATE}\n" PARENT_SCOPE)
endfunction()

shufa_module(core)
shufa_module(math)
shufa_module(gesture USES core)
shufa_module(dispatch)
shufa_module(codec PRIVATE formats.hpp)
shufa_module(decompose USES core codec math PRIVATE steps.hpp geometry.hpp bridge_trees.hpp)
shufa_module(order USES core decompose math PRIVATE boosted_trees.hpp)
shufa_module(learn USES core decompose math PRIVATE rbf_predictor.hpp)
shufa_module(pipeline USES core codec decompose order learn)
shufa_module(style USES core)
shufa_module(control USES core decompose learn style)
shufa_module(render USES control PRIVATE gl_scene.hpp)
shufa_module(machine USES control dispatch)
shufa_module(corpus USES core)
shufa_module(eval USES core codec corpus decompose learn math order style)
# Read by the EngineModuleIncludes test (tests/engine_modules.cmake).
file(WRITE ${CMAKE_BINARY_DIR}/engine-modules.txt "${SHUFA_MODULE_GRAPH}")

add_library(shufa_engine INTERFACE)
target_link_libraries(shufa_engine INTERFACE shufa_core shufa_codec shufa_math shufa_gesture shufa_dispatch
                      shufa_decompose shufa_order shufa_learn shufa_pipeline shufa_style
                      shufa_control shufa_render shufa_machine)

target_include_directories(shufa_learn SYSTEM PRIVATE ${LIBSVM_INCLUDE_DIR})
target_link_libraries(shufa_learn PRIVATE ${LIBSVM_LIBRARY})
target_link_libraries(shufa_corpus PRIVATE Freetype::Freetype)
target_link_libraries(shufa_codec PRIVATE PNG::PNG JPEG::JPEG TIFF::TIFF PkgConfig::WEBP)
# The 3D preview (render/gl_*.cpp): EGL and OpenGL ES 3 through glvnd, Mesa's llvmpipe
# without a GPU (libegl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri).
find_path(EGL_INCLUDE_DIR EGL/egl.h REQUIRED)
find_path(GLES3_INCLUDE_DIR GLES3/gl3.h REQUIRED)
find_library(EGL_LIBRARY EGL REQUIRED)
find_library(GLES_LIBRARY GLESv2 REQUIRED)
target_include_directories(shufa_render SYSTEM PRIVATE ${EGL_INCLUDE_DIR} ${GLES3_INCLUDE_DIR})
target_link_libraries(shufa_render PRIVATE ${EGL_LIBRARY} ${GLES_LIBRARY})

# Shipped files are found at run time (core/resources.hpp): only the install prefix and the
# system font are compiled in. The build tree holds build/share/shufa as an installed tree
# would, its entries links to the source's assets/ and web/, the build's data/ and the npm
# packages.
include(GNUInstallDirs)
target_compile_definitions(shufa_core PRIVATE
  SHUFA_INSTALL_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/shufa")
target_compile_definitions(shufa_corpus PRIVATE SHUFA_DEFAULT_FONT="${SHUFA_KAI_FONT}")
set(SHUFA_BUILD_SHARE ${CMAKE_BINARY_DIR}/share/shufa)
file(MAKE_DIRECTORY ${SHUFA_BUILD_SHARE} ${CMAKE_BINARY_DIR}/data)
foreach(link IN ITEMS "assets=${CMAKE_SOURCE_DIR}/assets" "web=${CMAKE_SOURCE_DIR}/web"
                      "data=${CMAKE_BINARY_DIR}/data" "node_modules=${SHUFA_NODE_MODULES}")
  string(REPLACE "=" ";" parts "${link}")
  list(GET parts 0 name)
  list(GET parts 1 target)
  file(CREATE_LINK ${target} ${SHUFA_BUILD_SHARE}/${name} SYMBOLIC)
endforeach()
add_dependencies(shufa_corpus shufa_stroke_types)

# cnchar-order keeps its table inside minified JavaScript: node exports it as TSV.
add_custom_command(
  OUTPUT ${CMAKE_BINARY_DIR}/data/stroke-types.tsv
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/data
  COMMAND node ${CMAKE_SOURCE_DIR}/tools/export-stroke-types.js ${SHUFA_NODE_MODULES}
          ${CMAKE_BINARY_DIR}/data/stroke-types.tsv
  DEPENDS ${CMAKE_SOURCE_DIR}/tools/export-stroke-types.js ${CMAKE_SOURCE_DIR}/package-lock.json
  COMMENT "Exporting cnchar stroke type names")
add_custom_target(shufa_stroke_types DEPENDS ${CMAKE_BINARY_DIR}/data/stroke-types.tsv)

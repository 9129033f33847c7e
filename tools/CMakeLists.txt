file(GLOB SHUFA_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shufa/*.cpp)
add_executable(shufa ${SHUFA_CLI_SOURCES})
# shufa_storage: `shufa bench pipeline` stores as the server does (a real SQLite data dir).
target_link_libraries(shufa PRIVATE shufa_engine shufa_eval shufa_storage)

# The default stroke classifier, trained from the corpus once per build tree (about 2 minutes
# on 2 cores; decomposed strokes only: medians too would take 8).
# Naming the shufa target in COMMAND builds it first without retraining on every relink;
# a change to the settings below or to the corpus retrains. Delete the model to retrain.
set(SHUFA_CLASSIFIER_ARGS --labels full --top 3500 --c 32 --gamma 16 --sources decomposed
                           --threads 2)
add_custom_command(
  OUTPUT ${CMAKE_BINARY_DIR}/data/stroke-classifier.model
  BYPRODUCTS ${CMAKE_BINARY_DIR}/data/stroke-dataset.json
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/data
  COMMAND shufa train classifier --out ${CMAKE_BINARY_DIR}/data/stroke-classifier.model.tmp
          --report ${CMAKE_BINARY_DIR}/data/stroke-classifier.json
          --dataset ${CMAKE_BINARY_DIR}/data/stroke-dataset.json ${SHUFA_CLASSIFIER_ARGS}
  COMMAND ${CMAKE_COMMAND} -E rename ${CMAKE_BINARY_DIR}/data/stroke-classifier.model.tmp
          ${CMAKE_BINARY_DIR}/data/stroke-classifier.model
  DEPENDS ${CMAKE_SOURCE_DIR}/package-lock.json ${CMAKE_CURRENT_LIST_FILE}
  COMMENT "Training the default stroke classifier from the corpus (a few minutes)"
  VERBATIM)
# The binary forms the programs load (in milliseconds, where the text forms take 60-150 ms):
# the classifier's from the model just trained, the order model's from the committed YAML.
add_custom_command(
  OUTPUT ${CMAKE_BINARY_DIR}/data/stroke-classifier.bin
  COMMAND shufa model convert classifier ${CMAKE_BINARY_DIR}/data/stroke-classifier.model
          --out ${CMAKE_BINARY_DIR}/data/stroke-classifier.bin
  DEPENDS ${CMAKE_BINARY_DIR}/data/stroke-classifier.model
  VERBATIM)
add_custom_command(
  OUTPUT ${CMAKE_BINARY_DIR}/data/stroke-order.bin
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/data
  COMMAND shufa model convert order ${CMAKE_SOURCE_DIR}/assets/models/stroke-order.yml.gz
          --out ${CMAKE_BINARY_DIR}/data/stroke-order.bin
  DEPENDS ${CMAKE_SOURCE_DIR}/assets/models/stroke-order.yml.gz
  VERBATIM)
add_custom_target(shufa_default_classifier ALL
                  DEPENDS ${CMAKE_BINARY_DIR}/data/stroke-classifier.model
                          ${CMAKE_BINARY_DIR}/data/stroke-classifier.bin
                          ${CMAKE_BINARY_DIR}/data/stroke-order.bin)
add_subdirectory(armsim)

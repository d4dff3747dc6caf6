# The hostile-file corpus (issue 26): make_hostile.py writes it at build time into
# ${EMBODY_HOSTILE_CORPUS} (set in tests/CMakeLists.txt), with manifest.json saying what loading
# each file must do. gltf_hostile_test (tests/common) checks the loader against it; the glTF fuzz
# target takes the files as seeds (tests/fuzz/make_seeds.sh). Never committed: a few seconds to make.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_custom_command(
  OUTPUT ${EMBODY_HOSTILE_CORPUS}/manifest.json
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/make_hostile.py ${EMBODY_HOSTILE_CORPUS}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/make_hostile.py
  COMMENT "hostile glTF corpus")
add_custom_target(hostile_corpus ALL DEPENDS ${EMBODY_HOSTILE_CORPUS}/manifest.json)

# The Python module: build/python/jampack/ (the package __init__.py beside _jampack*.so), so
# that PYTHONPATH=build/python makes `import jampack` work. The module links the apps' option
# glue and shared pieces (the object library jampack_apps: apps/generate.cpp, compress.cpp,
# sweep.cpp, ...), so that its keywords become the same library options as the command line's
# flags. (jampack_module.cpp includes pybind11 first, as Python.h asks: no precompiled headers.)
pybind11_add_module(jampack_python MODULE NO_EXTRAS jampack_module.cpp)  # (no LTO: the module is glue)
set(JAMPACK_PYTHON_DIR ${PROJECT_BINARY_DIR}/python CACHE INTERNAL "directory to put on PYTHONPATH")
set_target_properties(jampack_python PROPERTIES OUTPUT_NAME _jampack
  LIBRARY_OUTPUT_DIRECTORY ${JAMPACK_PYTHON_DIR}/jampack)
target_link_libraries(jampack_python PRIVATE jampack_apps)  # (JAMPACK_SOURCE_DIR: report.py of the tree)
target_compile_options(jampack_python PRIVATE -Wall -Wextra ${JAMPACK_WERROR})
# __init__.py copied whenever it changes (not only when the module relinks)
add_custom_command(OUTPUT ${JAMPACK_PYTHON_DIR}/jampack/__init__.py
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/jampack/__init__.py
          ${JAMPACK_PYTHON_DIR}/jampack/__init__.py
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/jampack/__init__.py
  COMMENT "python/jampack/__init__.py -> ${JAMPACK_PYTHON_DIR}/jampack")
add_custom_target(jampack_python_package ALL DEPENDS ${JAMPACK_PYTHON_DIR}/jampack/__init__.py)
add_dependencies(jampack_python jampack_python_package)

# cmake --install: the package into PREFIX/${JAMPACK_PYTHON_INSTALL_DIR}/jampack (Debian's
# python3 has PREFIX/lib/python3.X/dist-packages on sys.path for PREFIX = /usr/local), with
# _install.py naming the installed report.py (written at install time, so --prefix counts).
set(JAMPACK_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "where cmake --install puts the Python package, relative to the prefix")
install(TARGETS jampack_python LIBRARY DESTINATION ${JAMPACK_PYTHON_INSTALL_DIR}/jampack)
install(FILES jampack/__init__.py DESTINATION ${JAMPACK_PYTHON_INSTALL_DIR}/jampack)
install(CODE "file(WRITE \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${JAMPACK_PYTHON_INSTALL_DIR}/jampack/_install.py\"
  \"# written by cmake --install\\nREPORT_SCRIPT = \\\"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/jampack/report.py\\\"\\n\")")

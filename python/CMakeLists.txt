# The Python package's compiled part: hycloth._bindings, a Cython extension over libhycloth that
# cimports petsc4py, built into <build>/python/hycloth/ (the package's pure-Python files stay in
# python/hycloth/; hycloth/__init__.py joins the two directories, see docs/python.md).

# The interpreter must be one that sees petsc4py: the project's venv if set-up made it, else
# Debian's /usr/bin/python3. The python3 first on PATH may be another one (pyenv) without it.
if(NOT Python3_EXECUTABLE)
  if(EXISTS ${CMAKE_BINARY_DIR}/venv/bin/python)
    set(Python3_EXECUTABLE ${CMAKE_BINARY_DIR}/venv/bin/python)
  else()
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_program(CYTHON_EXECUTABLE NAMES cython3 cython REQUIRED)

execute_process(
  COMMAND ${Python3_EXECUTABLE} -c "import petsc4py; print(petsc4py.get_include())"
  OUTPUT_VARIABLE PETSC4PY_INCLUDE_DIR OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE petsc4py_missing)
if(petsc4py_missing)
  message(FATAL_ERROR "${Python3_EXECUTABLE} cannot import petsc4py: install python3-petsc4py (scripts/setup does)")
endif()

set(pyx ${CMAKE_CURRENT_SOURCE_DIR}/hycloth/_bindings.pyx)
set(generated ${CMAKE_CURRENT_BINARY_DIR}/_bindings.c)
add_custom_command(
  OUTPUT ${generated}
  # Debian's Cython imports pythran, which warns about NumPy on every run
  COMMAND ${CMAKE_COMMAND} -E env PYTHONWARNINGS=ignore::FutureWarning
          ${CYTHON_EXECUTABLE} -3 --module-name hycloth._bindings -I ${PETSC4PY_INCLUDE_DIR} -o ${generated} ${pyx}
  DEPENDS ${pyx} ${PROJECT_SOURCE_DIR}/src/hycloth.h
  COMMENT "Cython: hycloth/_bindings.pyx"
  VERBATIM)

Python3_add_library(hycloth_bindings MODULE WITH_SOABI ${generated})
set_target_properties(hycloth_bindings PROPERTIES
  OUTPUT_NAME _bindings
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/hycloth)
target_include_directories(hycloth_bindings PRIVATE ${PETSC4PY_INCLUDE_DIR})
target_link_libraries(hycloth_bindings PRIVATE hycloth)
# Cython's generated C is not ours to keep warning-free; but a declaration in the .pyx that no
# longer matches hycloth.h must stop the build, not crash at run time
target_compile_options(hycloth_bindings PRIVATE -Wno-unused-function -Wno-deprecated-declarations
  -Werror=int-conversion -Werror=incompatible-pointer-types -Werror=implicit-function-declaration)

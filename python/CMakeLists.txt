# The Python package's compiled part: hycloth._bindings, a Cython extension over libhycloth that
# cimports petsc4py, built here (<build>/bindings/) and installed by pip into the package directory
# beside the pure-Python modules of python/hycloth/ (docs/python.md, "Set-up").

# The interpreter must be one that sees petsc4py. Under pip (scikit-build-core) it is the one pip
# installs for; otherwise the project's venv if set-up made it, else Debian's /usr/bin/python3
# (the python3 first on PATH may be another one, pyenv's, without petsc4py).
if(NOT Python3_EXECUTABLE)
  if(EXISTS ${CMAKE_BINARY_DIR}/venv/bin/python)
    set(Python3_EXECUTABLE ${CMAKE_BINARY_DIR}/venv/bin/python)
  else()
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)

# hycloth_python(<var> <code>): runs <code> with the interpreter, as it is and, if that fails,
# with -E. pip's isolated build puts on PYTHONPATH a sitecustomize that hides the environment's
# site-packages, and with them the system's petsc4py and Cython (which must not come from PyPI:
# petsc4py must match the PETSc the library links); -E ignores PYTHONPATH, so the interpreter
# sees the packages of the environment being installed into. <var>: the output; <var>_FLAGS: the
# flags that worked ("" or -E), for running the interpreter again the same way.
function(hycloth_python var code)
  foreach(flags "" "-E")
    execute_process(COMMAND ${Python3_EXECUTABLE} ${flags} -c "${code}"
      OUTPUT_VARIABLE out RESULT_VARIABLE failed ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(NOT failed)
      set(${var} "${out}" PARENT_SCOPE)
      set(${var}_FLAGS ${flags} PARENT_SCOPE)
      return()
    endif()
  endforeach()
  set(${var} "" PARENT_SCOPE)
endfunction()

hycloth_python(PETSC4PY_INCLUDE_DIR "import petsc4py; print(petsc4py.get_include())")
if(NOT PETSC4PY_INCLUDE_DIR)
  message(FATAL_ERROR "${Python3_EXECUTABLE} cannot import petsc4py: install python3-petsc4py (scripts/setup does); "
    "a virtual environment needs --system-site-packages to see it")
endif()
# The Cython that the environment has (Debian's cython3, the one that built its petsc4py), run as
# `python -m cython` the way the query found it
hycloth_python(CYTHON_VERSION "import Cython; print(Cython.__version__)")
if(NOT CYTHON_VERSION)
  message(FATAL_ERROR "${Python3_EXECUTABLE} cannot import Cython: install cython3 (scripts/setup does)")
endif()
message(STATUS "hycloth._bindings: Cython ${CYTHON_VERSION}, petsc4py ${PETSC4PY_INCLUDE_DIR}")

set(pyx ${CMAKE_CURRENT_SOURCE_DIR}/hycloth/_bindings.pyx)
set(generated ${CMAKE_CURRENT_BINARY_DIR}/_bindings.c)
add_custom_command(
  OUTPUT ${generated}
  # Debian's Cython imports pythran, which warns about NumPy on every run (-W: -E drops PYTHONWARNINGS)
  COMMAND ${Python3_EXECUTABLE} ${CYTHON_VERSION_FLAGS} -W ignore::FutureWarning -m cython
          -3 --module-name hycloth._bindings -I ${PETSC4PY_INCLUDE_DIR} -o ${generated} ${pyx}
  DEPENDS ${pyx} ${PROJECT_SOURCE_DIR}/src/hycloth.h
  COMMENT "Cython: hycloth/_bindings.pyx"
  VERBATIM)

Python3_add_library(hycloth_bindings MODULE WITH_SOABI ${generated})
set_target_properties(hycloth_bindings PROPERTIES OUTPUT_NAME _bindings INSTALL_RPATH "$ORIGIN")
target_include_directories(hycloth_bindings PRIVATE ${PETSC4PY_INCLUDE_DIR})
target_link_libraries(hycloth_bindings PRIVATE hycloth)
# Cython's generated C is not ours to keep warning-free; but a declaration in the .pyx that no
# longer matches hycloth.h must stop the build, not crash at run time
target_compile_options(hycloth_bindings PRIVATE -Wno-unused-function -Wno-deprecated-declarations
  -Werror=int-conversion -Werror=incompatible-pointer-types -Werror=implicit-function-declaration)

if(SKBUILD)
  # beside libhycloth.so, which INSTALL_RPATH $ORIGIN finds
  install(TARGETS hycloth_bindings LIBRARY DESTINATION hycloth)
endif()

cmake_minimum_required(VERSION 3.18)
project(hycloth VERSION 0.1 LANGUAGES C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_EXTENSIONS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
option(HYCLOTH_TESTS "Build the C tests (ctest); a wheel's build leaves them out" ON)
# installed copies find PETSc, HDF5 and MPI where they were linked (Debian keeps PETSc in its own
# directory, off the loader's path); each target adds $ORIGIN for its own neighbours below
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH ON)
set(CMAKE_INSTALL_MESSAGE LAZY) # an install names only the files it changed

find_package(PkgConfig REQUIRED)
pkg_check_modules(PETSC REQUIRED IMPORTED_TARGET PETSc)
# Debian's PETSc.pc names neither HDF5 nor MPI: take them on their own
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5-openmpi)
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)
pkg_check_modules(ZLIB REQUIRED IMPORTED_TARGET zlib) # the datasets' checksums (src/io/h5io.c)
find_package(MPI REQUIRED COMPONENTS C)
find_path(METIS_INCLUDE_DIR metis.h REQUIRED)
find_library(METIS_LIBRARY metis REQUIRED)

# one folder per part of the design (docs/method.md, "Where things live")
file(GLOB HYCLOTH_SOURCES CONFIGURE_DEPENDS
  src/options.c src/cloth/*.c src/model/*.c src/parallel/*.c src/effects/*.c src/split/*.c
  src/contact/*.c src/system/*.c src/integrators/*.c src/io/*.c src/self/*.c)
add_library(hycloth SHARED ${HYCLOTH_SOURCES})
target_include_directories(hycloth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src PRIVATE ${METIS_INCLUDE_DIR})
target_link_libraries(hycloth PUBLIC PkgConfig::PETSC MPI::MPI_C PRIVATE PkgConfig::HDF5 PkgConfig::YAML PkgConfig::ZLIB ${METIS_LIBRARY} m)
target_compile_options(hycloth PRIVATE -Wall -Wno-unused-parameter -Werror=implicit-function-declaration)

add_executable(hycloth_exe src/main.c)
set_target_properties(hycloth_exe PROPERTIES OUTPUT_NAME hycloth)
target_link_libraries(hycloth_exe PRIVATE hycloth)

if(HYCLOTH_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# the Python package's extension module (python/CMakeLists.txt), built in <build>/bindings/
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/python/CMakeLists.txt)
  add_subdirectory(python bindings)
endif()

# pip install (scikit-build-core sets SKBUILD): the compiled part goes into the package directory,
# site-packages/hycloth/ (the prefix is the wheel's platlib), beside the pure-Python modules. The
# executable sits in hycloth/bin/, and the `hycloth` console command (hycloth/command.py) execs
# it: a wheel cannot know where pip will put its scripts relative to site-packages (bin/ and
# lib/python3.X/site-packages in a venv, /usr/local/bin and .../dist-packages on Debian), but
# hycloth/bin/ -> hycloth/ is fixed.
if(SKBUILD)
  set_target_properties(hycloth_exe PROPERTIES INSTALL_RPATH "$ORIGIN/..")
  install(TARGETS hycloth LIBRARY DESTINATION hycloth)
  install(TARGETS hycloth_exe RUNTIME DESTINATION hycloth/bin)
  # The editable install (pyproject.toml) installs into a tree that stays, build/python/: every
  # build refreshes it (only what changed, said once), so `ninja -C build` after an edit reaches
  # `import hycloth` as well as build/hycloth
  string(FIND "${SKBUILD_PLATLIB_DIR}" "${CMAKE_BINARY_DIR}/" at)
  if(SKBUILD_STATE STREQUAL "editable" AND at EQUAL 0)
    add_custom_target(hycloth_editable ALL
      COMMAND ${CMAKE_COMMAND} --install ${CMAKE_BINARY_DIR} --prefix ${SKBUILD_PLATLIB_DIR}
      COMMENT "Refreshing the editable install's compiled part in ${SKBUILD_PLATLIB_DIR}/hycloth"
      VERBATIM)
    add_dependencies(hycloth_editable hycloth hycloth_exe hycloth_bindings)
  endif()
endif()

cmake_minimum_required(VERSION 3.18)
project(hycloth VERSION 0.1 LANGUAGES C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_EXTENSIONS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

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
  src/contact/*.c src/system/*.c src/integrators/*.c src/io/*.c)
add_library(hycloth SHARED ${HYCLOTH_SOURCES})
target_include_directories(hycloth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src PRIVATE ${METIS_INCLUDE_DIR})
target_link_libraries(hycloth PUBLIC PkgConfig::PETSC MPI::MPI_C PRIVATE PkgConfig::HDF5 PkgConfig::YAML PkgConfig::ZLIB ${METIS_LIBRARY} m)
target_compile_options(hycloth PRIVATE -Wall -Wno-unused-parameter -Werror=implicit-function-declaration)

add_executable(hycloth_exe src/main.c)
set_target_properties(hycloth_exe PROPERTIES OUTPUT_NAME hycloth)
target_link_libraries(hycloth_exe PRIVATE hycloth)

enable_testing()
add_subdirectory(tests)

# the Python package's extension module (python/CMakeLists.txt)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/python/CMakeLists.txt)
  add_subdirectory(python)
endif()

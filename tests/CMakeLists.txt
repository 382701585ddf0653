# C tests, each run under mpiexec at 1 and 2 ranks
find_program(MPIEXEC_BIN NAMES mpiexec mpirun REQUIRED)

function(hycloth_test name)
  add_executable(test_${name} ${name}.c ${ARGN})
  target_link_libraries(test_${name} PRIVATE hycloth m)
  foreach(n 1 2)
    add_test(NAME ${name}_np${n} COMMAND ${MPIEXEC_BIN} -n ${n} $<TARGET_FILE:test_${name}>)
  endforeach()
endfunction()

# the spring kernels are internal to the library: compile them into the test
hycloth_test(jacobian ${PROJECT_SOURCE_DIR}/src/model/springs.c)
hycloth_test(counts)
hycloth_test(oscillator)
hycloth_test(prealloc)
hycloth_test(mcsor)
hycloth_test(faces)
# the self-collision broad phase is internal too
hycloth_test(hash ${PROJECT_SOURCE_DIR}/src/self/hash.c)
# the self-collision kernels are internal too
hycloth_test(ccd ${PROJECT_SOURCE_DIR}/src/self/ccd.c)

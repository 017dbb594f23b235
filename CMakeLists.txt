cmake_minimum_required(VERSION 3.18)
project(aiactl VERSION 0.1.0 LANGUAGES C)

option(AIACTL_USE_FLOAT "aia_real is float instead of double" OFF)
option(AIACTL_BUILD_TESTS "Build the C tests (ctest)" ON)
option(AIACTL_BUILD_BENCH "Build the C benchmark" ON)
option(AIACTL_PYTHON "Install the shared library into the Python package (scikit-build-core)" OFF)
option(AIACTL_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer (abort on the first report)" OFF)
option(AIACTL_FUZZ "Build the libFuzzer targets of fuzz/ (needs clang; implies coverage instrumentation of the core)" OFF)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

# Strict flags for every target we compile.  -ffp-contract=off keeps results
# identical whether or not the compiler could fuse a multiply-add, so the
# single-run and batch paths (and the host and target builds) agree bit for bit.
set(AIACTL_WARN -Wall -Wextra -Werror -pedantic -ffp-contract=off)

file(GLOB AIACTL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/src/*.c)

# Sanitizers (make test builds build/asan-double and build/asan-float with
# them): every target, the core included.  float-cast-overflow is named
# because GCC's -fsanitize=undefined leaves it out.  No LTO: the sanitizers
# need no cross-file inlining and link faster without it.
set(AIACTL_SANITIZERS "address,undefined,float-cast-overflow" CACHE STRING
    "the -fsanitize= list of AIACTL_SANITIZE")
if(AIACTL_SANITIZE)
  set(AIACTL_SAN_FLAGS -fsanitize=${AIACTL_SANITIZERS} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_compile_options(${AIACTL_SAN_FLAGS} -g)
  add_link_options(${AIACTL_SAN_FLAGS})
  # one batch kernel per variant instead of three ISA clones (the same C
  # source): the sanitized aia_sim.c compiles three times faster
  add_compile_definitions(AIA_NO_CLONES)
endif()
# libFuzzer (make fuzz, clang only): the core is instrumented for coverage,
# each fuzz target links the fuzzer's main.
if(AIACTL_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "AIACTL_FUZZ needs clang (CC=clang)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# The batch kernel in aia_sim.c is vectorised by GCC across runs; turning its
# conditions into selects (if-conversion) needs -fno-trapping-math, which only
# lets the compiler evaluate floating-point operations that may raise an
# exception flag unconditionally: every result is the same IEEE value
# (unlike -ffast-math, which is never used).  The file is also compiled
# without LTO: it needs no cross-file inlining (the controller sample is
# included into it), and its code then no longer depends on the options of
# the final link (with LTO they are merged, -ftrapping-math wins, and an -O2
# link halves the speed of aia_sim_run), and with -fno-semantic-interposition
# (in -fPIC code, calls between its global functions may then be inlined;
# 7 % of aia_sim_run).  All three are value-safe.  See docs/performance.md.
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(
    ${CMAKE_CURRENT_SOURCE_DIR}/core/src/aia_sim.c
    PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-fno-lto;-fno-semantic-interposition")
endif()
if(AIACTL_FUZZ)
  # the batch kernel's lane loops are all integer compares: tracing them
  # (trace-cmp) made the closed-loop target several times slower, for no coverage
  set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/core/src/aia_sim.c APPEND PROPERTY
               COMPILE_OPTIONS "-fno-sanitize-coverage=trace-cmp")
endif()

# Link-time optimisation lets the simulator inline the controller step and the
# plant update across files (the hot loop of every run).
include(CheckIPOSupported)
check_ipo_supported(RESULT AIACTL_IPO OUTPUT _ipo_msg LANGUAGES C)
if(AIACTL_SANITIZE OR AIACTL_FUZZ)
  set(AIACTL_IPO FALSE)
endif()

function(aiactl_target name type)
  add_library(${name} ${type} ${AIACTL_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core/include)
  target_compile_options(${name} PRIVATE ${AIACTL_WARN})
  if(AIACTL_USE_FLOAT)
    target_compile_definitions(${name} PUBLIC AIA_USE_FLOAT=1)
  endif()
  target_link_libraries(${name} PUBLIC m)
  if(AIACTL_IPO)
    set_property(TARGET ${name} PROPERTY INTERPROCEDURAL_OPTIMIZATION TRUE)
  endif()
endfunction()

aiactl_target(aiactl_static STATIC)
set_target_properties(aiactl_static PROPERTIES OUTPUT_NAME aiactl POSITION_INDEPENDENT_CODE ON)
aiactl_target(aiactl SHARED)
set_target_properties(aiactl PROPERTIES OUTPUT_NAME aiactl_core)
if(AIACTL_SANITIZE OR AIACTL_FUZZ)
  # the tests and fuzz targets link the static library: the shared one is not built by default
  set_target_properties(aiactl PROPERTIES EXCLUDE_FROM_ALL TRUE)
endif()

if(AIACTL_PYTHON)
  # scikit-build-core: both precisions of the shared library go inside the
  # package, each with the cffi declarations generated from the public headers
  # by the C preprocessor (so the binding cannot drift from the headers).
  add_library(aiactl_f32 SHARED ${AIACTL_SOURCES})
  target_include_directories(aiactl_f32 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/core/include)
  target_compile_options(aiactl_f32 PRIVATE ${AIACTL_WARN})
  target_compile_definitions(aiactl_f32 PUBLIC AIA_USE_FLOAT=1)
  target_link_libraries(aiactl_f32 PUBLIC m)
  if(AIACTL_IPO)
    set_property(TARGET aiactl_f32 PROPERTY INTERPROCEDURAL_OPTIMIZATION TRUE)
  endif()
  set_target_properties(aiactl_f32 PROPERTIES OUTPUT_NAME aiactl_core_f32)
  set(CDEF_IN ${CMAKE_CURRENT_SOURCE_DIR}/core/cffi/cdef_input.h)
  file(GLOB AIACTL_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/include/aiactl/*.h)
  foreach(prec double float)
    if(prec STREQUAL "float")
      set(defs -DAIA_USE_FLOAT=1)
    else()
      set(defs)
    endif()
    add_custom_command(
      OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/_cdef_${prec}.h
      COMMAND ${CMAKE_C_COMPILER} -E -P -nostdinc
              -I${CMAKE_CURRENT_SOURCE_DIR}/core/cffi/fakeinc
              -I${CMAKE_CURRENT_SOURCE_DIR}/core/include ${defs}
              ${CDEF_IN} -o ${CMAKE_CURRENT_BINARY_DIR}/_cdef_${prec}.h
      DEPENDS ${CDEF_IN} ${AIACTL_HEADERS}
      COMMENT "cffi declarations (${prec}) from the public headers")
  endforeach()
  # cffi's out-of-line ABI module of each cdef (precompiled type tables: no C parsing when the
  # package loads the core or resolves a type); _core.py falls back to the cdef without it
  find_package(Python COMPONENTS Interpreter REQUIRED)
  foreach(prec double float)
    add_custom_command(
      OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/_ffi_${prec}.py
      COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/core/cffi/emit_ffi.py
              ${CMAKE_CURRENT_BINARY_DIR}/_cdef_${prec}.h ${CMAKE_CURRENT_BINARY_DIR}/_ffi_${prec}.py
      DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/_cdef_${prec}.h ${CMAKE_CURRENT_SOURCE_DIR}/core/cffi/emit_ffi.py
      COMMENT "cffi out-of-line module (${prec})")
  endforeach()
  add_custom_target(aiactl_cdefs ALL DEPENDS
    ${CMAKE_CURRENT_BINARY_DIR}/_cdef_double.h ${CMAKE_CURRENT_BINARY_DIR}/_cdef_float.h
    ${CMAKE_CURRENT_BINARY_DIR}/_ffi_double.py ${CMAKE_CURRENT_BINARY_DIR}/_ffi_float.py)
  install(TARGETS aiactl aiactl_f32 LIBRARY DESTINATION aiactl RUNTIME DESTINATION aiactl)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_cdef_double.h ${CMAKE_CURRENT_BINARY_DIR}/_cdef_float.h
                ${CMAKE_CURRENT_BINARY_DIR}/_ffi_double.py ${CMAKE_CURRENT_BINARY_DIR}/_ffi_float.py
          DESTINATION aiactl)
  install(DIRECTORY core/include/aiactl/ DESTINATION aiactl/include/aiactl)
  # the firmware sources `aiactl pil` builds for a target (controller core,
  # wire protocol, link runtime, start-up), so it works from any installation
  install(FILES core/src/aia_controller.c core/src/aia_types.c core/src/aia_fixed.c core/src/aia_link.c
          DESTINATION aiactl/firmware/core)
  install(DIRECTORY core/src/ DESTINATION aiactl/firmware/core FILES_MATCHING PATTERN "*.h")
  install(DIRECTORY embedded/link/ DESTINATION aiactl/firmware/link)
  install(DIRECTORY embedded/startup/ DESTINATION aiactl/firmware/startup)
  # the experiment definitions travel with the package so `aiactl reproduce`
  # works from any installation
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/experiments)
    install(DIRECTORY experiments/ DESTINATION aiactl/experiments)
  endif()
else()
  install(TARGETS aiactl aiactl_static LIBRARY DESTINATION lib ARCHIVE DESTINATION lib)
  install(DIRECTORY core/include/aiactl DESTINATION include)
endif()

if(AIACTL_BUILD_TESTS AND NOT AIACTL_PYTHON)
  enable_testing()
  file(GLOB AIACTL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/tests/test_*.c)
  foreach(src ${AIACTL_TESTS})
    get_filename_component(tname ${src} NAME_WE)
    add_executable(${tname} ${src})
    target_compile_options(${tname} PRIVATE ${AIACTL_WARN})
    target_link_libraries(${tname} PRIVATE aiactl_static)
    add_test(NAME ${tname} COMMAND ${tname})
  endforeach()
endif()

# The fuzz targets of fuzz/: with AIACTL_FUZZ the libFuzzer binaries
# (fuzz_<name>, make fuzz); always (with the tests) a replay binary per
# target that runs every input of the committed corpus fuzz/corpus/<name>
# once, as a ctest (fuzz_replay_<name>): make test replays the corpus in
# every build, sanitized ones included.
if(NOT AIACTL_PYTHON AND (AIACTL_FUZZ OR AIACTL_BUILD_TESTS))
  file(GLOB AIACTL_FUZZERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_*.c)
  foreach(src ${AIACTL_FUZZERS})
    get_filename_component(fname ${src} NAME_WE)
    string(REGEX REPLACE "^fuzz_" "" corpus ${fname})
    if(AIACTL_FUZZ)
      add_executable(${fname} ${src})
      target_compile_options(${fname} PRIVATE ${AIACTL_WARN})
      target_link_libraries(${fname} PRIVATE aiactl_static)
      target_link_options(${fname} PRIVATE -fsanitize=fuzzer)
    endif()
    if(AIACTL_BUILD_TESTS)
      add_executable(${fname}_replay ${src} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/replay.c)
      target_compile_options(${fname}_replay PRIVATE ${AIACTL_WARN})
      target_link_libraries(${fname}_replay PRIVATE aiactl_static)
      if(AIACTL_FUZZ)
        target_link_options(${fname}_replay PRIVATE -fsanitize=fuzzer-no-link)
      endif()
      add_test(NAME fuzz_replay_${corpus}
               COMMAND ${fname}_replay ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${corpus})
    endif()
  endforeach()
endif()

if(AIACTL_BUILD_BENCH AND NOT AIACTL_PYTHON)
  file(GLOB AIACTL_BENCH CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/c/*.c)
  foreach(src ${AIACTL_BENCH})
    get_filename_component(bname ${src} NAME_WE)
    add_executable(${bname} ${src})
    target_compile_options(${bname} PRIVATE ${AIACTL_WARN})
    target_link_libraries(${bname} PRIVATE aiactl_static)
  endforeach()
endif()

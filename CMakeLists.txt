cmake_minimum_required(VERSION 3.18)
project(circlemap VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(CM_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(CM_FUZZ "Build libFuzzer harnesses (needs clang)" OFF)

add_compile_options(-Wall -Wextra)
add_compile_definitions(_DEFAULT_SOURCE)
if(CM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
find_path(JANSSON_INCLUDE_DIR jansson.h REQUIRED)
find_library(JANSSON_LIBRARY jansson REQUIRED)
find_package(Threads REQUIRED)

# core: the numerical pipeline and mesh I/O, one static library built from
# one object library per folder. core/include/ is the library's only public
# include path; each folder sees its own headers and those of the folders it
# names in USES (the include graph is acyclic: base <- mesh <- io, solve <-
# disk <- atlas, which also uses io), so that a layer cannot reach into one above it.
set(CM_CORE_MODULES base mesh io solve disk atlas)
set(CM_CORE_INTERNAL_DIRS)
foreach(m ${CM_CORE_MODULES})
  list(APPEND CM_CORE_INTERNAL_DIRS ${CMAKE_SOURCE_DIR}/core/${m})
endforeach()
set(CM_CORE_OBJECTS)
function(cm_core_module name)
  cmake_parse_arguments(M "" "" "USES" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/core/${name}/*.c ${CMAKE_SOURCE_DIR}/core/${name}/*.cc)
  if(NOT srcs)
    return()
  endif()
  add_library(cm_${name} OBJECT ${srcs})
  set(dirs ${CMAKE_SOURCE_DIR}/core/include ${CMAKE_SOURCE_DIR}/core/${name})
  foreach(u ${M_USES})
    list(APPEND dirs ${CMAKE_SOURCE_DIR}/core/${u})
  endforeach()
  target_include_directories(cm_${name} PRIVATE ${dirs} ${CHOLMOD_INCLUDE_DIR})
  set(CM_CORE_OBJECTS ${CM_CORE_OBJECTS} $<TARGET_OBJECTS:cm_${name}> PARENT_SCOPE)
endfunction()
cm_core_module(base)
cm_core_module(mesh USES base)
cm_core_module(io USES base mesh)
cm_core_module(solve USES base mesh)
cm_core_module(disk USES base mesh solve)
cm_core_module(atlas USES base mesh io solve disk)
add_library(circlemap_core STATIC ${CM_CORE_OBJECTS})
target_include_directories(circlemap_core PUBLIC ${CMAKE_SOURCE_DIR}/core/include)
target_link_libraries(circlemap_core PUBLIC ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY} m Threads::Threads)

# progs: process set-up for the programs' main() (the re-exec for OpenBLAS's
# kernels and huge pages, BLAS and OpenMP threads), not part of the library.
add_library(circlemap_progs STATIC progs/runtime_env.c progs/blas_select.c)
target_include_directories(circlemap_progs PUBLIC ${CMAKE_SOURCE_DIR}/progs)
target_link_libraries(circlemap_progs PUBLIC ${CMAKE_DL_LIBS})

# api: JSON documents (jansson), bytes in and bytes out.
file(GLOB CM_API_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/api/*.c)
if(CM_API_SOURCES)
  add_library(circlemap_api STATIC ${CM_API_SOURCES})
  target_include_directories(circlemap_api PUBLIC ${CMAKE_SOURCE_DIR}/api ${JANSSON_INCLUDE_DIR})
  target_link_libraries(circlemap_api PUBLIC circlemap_core ${JANSSON_LIBRARY})
endif()

add_executable(circlemap cli/main.c)
target_link_libraries(circlemap PRIVATE circlemap_api circlemap_core circlemap_progs)

# circlemapd: the HTTP job service (libmicrohttpd), every server/*.c; the
# Redis store and queue (server/redis_conn.c, store_redis.c) use hiredis.
find_path(MHD_INCLUDE_DIR microhttpd.h)
find_library(MHD_LIBRARY microhttpd)
find_path(HIREDIS_INCLUDE_DIR hiredis/hiredis.h)
find_library(HIREDIS_LIBRARY hiredis)
file(GLOB CM_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/server/*.c)
if(CM_SERVER_SOURCES AND MHD_LIBRARY AND NOT HIREDIS_LIBRARY)
  message(WARNING "libhiredis not found (scripts/install-deps.sh installs libhiredis-dev): circlemapd is not built")
endif()
if(CM_SERVER_SOURCES AND MHD_LIBRARY AND HIREDIS_LIBRARY)
  add_executable(circlemapd ${CM_SERVER_SOURCES})
  target_include_directories(circlemapd PRIVATE ${CMAKE_SOURCE_DIR}/server ${MHD_INCLUDE_DIR} ${HIREDIS_INCLUDE_DIR})
  target_link_libraries(circlemapd PRIVATE circlemap_api circlemap_core circlemap_progs ${MHD_LIBRARY} ${HIREDIS_LIBRARY} Threads::Threads)
endif()

add_executable(make_sample tools/make_sample.c)
target_link_libraries(make_sample PRIVATE m)

add_executable(circlemap_bench bench/bench.c)
target_link_libraries(circlemap_bench PRIVATE circlemap_api circlemap_core circlemap_progs)
# laplacian_floor: the pipeline against one factorization of the mesh's
# cotan Laplacian (bench/laplacian_floor.c; uses core/disk/harmonic.h).
add_executable(laplacian_floor bench/laplacian_floor.c)
target_include_directories(laplacian_floor PRIVATE ${CM_CORE_INTERNAL_DIRS})
target_link_libraries(laplacian_floor PRIVATE circlemap_core circlemap_progs)

enable_testing()
set(CM_SHARED_MESHES "${CMAKE_SOURCE_DIR}/../shared/data/meshes" CACHE PATH "shared mesh set")
set(CM_SHARED_REFERENCE "${CMAKE_SOURCE_DIR}/../shared/data/reference" CACHE PATH "reference values")

# One ctest entry per unit test file: tests/unit/FOLDER/test_<name>.c tests
# core/FOLDER/<name>.c (or api/, server/, progs/). Unit tests see the core's
# internal headers too. A test that needs ../shared exits 77 when it is
# absent, which ctest reports as skipped.
file(GLOB CM_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/unit/*/test_*.c)
foreach(src ${CM_UNIT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} ${CMAKE_SOURCE_DIR}/tests/unit/testlib.c)
  target_include_directories(${name} PRIVATE ${CM_CORE_INTERNAL_DIRS} ${CMAKE_SOURCE_DIR}/tests/unit ${CHOLMOD_INCLUDE_DIR})
  target_link_libraries(${name} PRIVATE circlemap_api circlemap_core circlemap_progs)
  if(name MATCHES "^test_server_(redis|store_redis)" AND HIREDIS_LIBRARY)
    target_link_libraries(${name} PRIVATE ${HIREDIS_LIBRARY} Threads::Threads)
  endif()
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77
    ENVIRONMENT "CM_SHARED_MESHES=${CM_SHARED_MESHES};CM_SHARED_REFERENCE=${CM_SHARED_REFERENCE};CM_CLI=$<TARGET_FILE:circlemap>;CM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endforeach()

# tangents_dump (tests/unit/io/tangents_dump.c): a test-only program for
# tests/cli/test_tangents_reference.sh, which finds it beside $CM_CLI. It
# writes test meshes' corners for the npm MikkTSpace reference and compares
# core/io/tangents.c's tangents with the reference's answer.
add_executable(tangents_dump ${CMAKE_SOURCE_DIR}/tests/unit/io/tangents_dump.c)
target_include_directories(tangents_dump PRIVATE ${CM_CORE_INTERNAL_DIRS})
target_link_libraries(tangents_dump PRIVATE circlemap_core)

# Integration tests: the real daemon on a loopback port, driven with curl.
file(GLOB CM_INTEGRATION_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/integration/test_*.sh)
foreach(src ${CM_INTEGRATION_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME integration_${name} COMMAND bash ${src})
  set_tests_properties(integration_${name} PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
    ENVIRONMENT "CM_SHARED_MESHES=${CM_SHARED_MESHES};CM_DAEMON=$<TARGET_FILE_DIR:circlemap>/circlemapd;CM_CLI=$<TARGET_FILE:circlemap>;CM_MAKE_SAMPLE=$<TARGET_FILE:make_sample>;CM_SOURCE_DIR=${CMAKE_SOURCE_DIR};CM_SANITIZED=$<BOOL:${CM_SANITIZE}>")
endforeach()

# The same integration tests against the Redis store (CM_TEST_STORE=redis:
# lib.sh starts a redis-server of the test's own), but those about the
# HTTP front alone, whose code paths do not touch the store (connections,
# strict parsing, slow clients, TLS, the soak, uploads in memory), those
# that look into the data directory or fill its disk (crash_restart,
# full_disk: test_redis_store.sh does the first against Redis), the daemon's
# flags (config), the deploy files (test_deploy_scaled runs its own Redis),
# and the memory-budget and npm-client
# runs, whose stored results are the same bytes in either store.
# test_cancel, test_drain, test_idempotency and test_ttl each have a check
# that reads the data directory's files; test_redis_store.sh makes those
# checks on the Redis keys.
set(CM_REDIS_SKIP test_connections test_http_strict test_multipart_strict test_slow_clients test_tls
    test_soak test_upload_memory test_crash_restart test_full_disk test_config test_deploy_files
    test_memory_budget test_memory_return test_gltf_clients test_cancel test_drain test_idempotency test_ttl
    test_deploy_scaled)
if(HIREDIS_LIBRARY)
  foreach(src ${CM_INTEGRATION_TESTS})
    get_filename_component(name ${src} NAME_WE)
    if(NOT name IN_LIST CM_REDIS_SKIP AND NOT name MATCHES "^test_redis_")
      add_test(NAME integration_redis_${name} COMMAND bash ${src})
      set_tests_properties(integration_redis_${name} PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
        ENVIRONMENT "CM_TEST_STORE=redis;CM_SHARED_MESHES=${CM_SHARED_MESHES};CM_DAEMON=$<TARGET_FILE_DIR:circlemap>/circlemapd;CM_CLI=$<TARGET_FILE:circlemap>;CM_MAKE_SAMPLE=$<TARGET_FILE:make_sample>;CM_SOURCE_DIR=${CMAKE_SOURCE_DIR};CM_SANITIZED=$<BOOL:${CM_SANITIZE}>")
    endif()
  endforeach()
endif()

# CLI-level tests (shell scripts driving the real binary).
file(GLOB CM_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/cli/test_*.sh)
foreach(src ${CM_CLI_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME cli_${name} COMMAND bash ${src})
  set_tests_properties(cli_${name} PROPERTIES SKIP_RETURN_CODE 77
    ENVIRONMENT "CM_SHARED_MESHES=${CM_SHARED_MESHES};CM_CLI=$<TARGET_FILE:circlemap>;CM_MAKE_SAMPLE=$<TARGET_FILE:make_sample>;CM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endforeach()

if(CM_FUZZ)
  # Instrument the library too, so that the fuzzers see coverage inside it.
  foreach(m ${CM_CORE_MODULES})
    if(TARGET cm_${m})
      target_compile_options(cm_${m} PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
    endif()
  endforeach()
  file(GLOB CM_FUZZERS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/fuzz/fuzz_*.c)
  foreach(src ${CM_FUZZERS})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_include_directories(${name} PRIVATE ${CM_CORE_INTERNAL_DIRS})
    target_link_libraries(${name} PRIVATE circlemap_api circlemap_core)
    if(name STREQUAL "fuzz_http_request")
      # the daemon's handlers behind the HTTP library: every server/*.c but
      # the libmicrohttpd glue and main()
      file(GLOB fuzz_server_sources ${CMAKE_SOURCE_DIR}/server/*.c)
      list(REMOVE_ITEM fuzz_server_sources ${CMAKE_SOURCE_DIR}/server/main.c ${CMAKE_SOURCE_DIR}/server/http.c)
      target_sources(${name} PRIVATE ${fuzz_server_sources})
      target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/server ${HIREDIS_INCLUDE_DIR})
      target_link_libraries(${name} PRIVATE ${HIREDIS_LIBRARY} Threads::Threads)
    endif()
  endforeach()
endif()
